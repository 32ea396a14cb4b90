//! The primal-dual interior-point method with a filter line search
//! (Wächter & Biegler 2006).

use std::time::{Duration, Instant};

use crate::kkt::{KktBackend, KktSystem};
use crate::{BarrierStrategy, Callback, LinearSolver, NlpError, Problem, Settings, SolveStatus};

const KAPPA_D: f64 = 1e-5;
const KAPPA_SIGMA: f64 = 1e10;
const GAMMA_THETA: f64 = 1e-5;
const GAMMA_PHI: f64 = 1e-8;
const DELTA_SWITCH: f64 = 1.0;
const S_THETA: f64 = 1.1;
const S_PHI: f64 = 2.3;
const ETA_PHI: f64 = 1e-4;
const GAMMA_ALPHA: f64 = 0.05;
const KAPPA_SOC: f64 = 0.99;
const DELTA_W0: f64 = 1e-4;
const DELTA_W_MIN: f64 = 1e-20;
const DELTA_W_MAX: f64 = 1e40;
/// Smallest first trial δ_w for which the unperturbed factorization is skipped
/// ([`Settings::skip_unperturbed_trial`]).
const DELTA_W_SKIP_MIN: f64 = 1e-8;
const KAPPA_W_MINUS: f64 = 1.0 / 3.0;
const KAPPA_W_PLUS: f64 = 8.0;
const KAPPA_W_PLUS_BAR: f64 = 100.0;
const DELTA_C_BAR: f64 = 1e-8;
const KAPPA_C: f64 = 0.25;
const BOUND_RELAX: f64 = 1e-8;
const S_MAX: f64 = 100.0;

/// Final residuals of a solve, on the unscaled problem unless noted.
///
/// ```
/// let r = bahn_nlp::Residuals::default();
/// assert_eq!(r.primal_infeasibility, 0.0);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Residuals {
    /// ‖max(g_l − g, 0, g − g_u)‖∞ and bound violation of w.
    pub primal_infeasibility: f64,
    /// ‖∇f + ∇gᵀλ − z_l + z_u‖∞.
    pub dual_infeasibility: f64,
    /// Largest complementarity product of bounds and multipliers.
    pub complementarity: f64,
    /// The scaled overall KKT error E₀ used for termination.
    pub kkt_error: f64,
}

/// Wall time split of a solve.
///
/// ```
/// let t = bahn_nlp::Timings::default();
/// assert_eq!(t.total, std::time::Duration::ZERO);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timings {
    /// Whole solve.
    pub total: Duration,
    /// In the problem's callbacks.
    pub callbacks: Duration,
    /// In KKT assembly, factorization and solves.
    pub linear_algebra: Duration,
}

/// A primal-dual start point for [`Solver::solve_warm`].
///
/// ```
/// let ws = bahn_nlp::WarmStart { w: vec![1.0, 2.0], ..Default::default() };
/// assert!(ws.lambda.is_none());
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WarmStart {
    /// Primal start (length n).
    pub w: Vec<f64>,
    /// Constraint multipliers (length m), e.g. from a previous [`SolveResult`].
    pub lambda: Option<Vec<f64>>,
    /// Lower-bound multipliers (length n).
    pub z_lower: Option<Vec<f64>>,
    /// Upper-bound multipliers (length n).
    pub z_upper: Option<Vec<f64>>,
    /// Initial barrier parameter (default: the settings' `mu_init`).
    pub mu: Option<f64>,
}

impl WarmStart {
    /// The primal-dual point of a solve (variables, constraint and bound multipliers) with
    /// the initial barrier `mu` (`None`: the settings' `mu_init`), e.g. to re-solve after
    /// [`Solver::set_parameters`].
    ///
    /// ```
    /// # use bahn_nlp::{Problem, Solver, Settings, WarmStart};
    /// # struct P;
    /// # impl Problem for P {
    /// #  fn num_variables(&self) -> usize { 1 } fn num_constraints(&self) -> usize { 0 }
    /// #  fn bounds(&self, wl: &mut [f64], wu: &mut [f64], _: &mut [f64], _: &mut [f64]) { wl[0] = 1.0; wu[0] = f64::INFINITY }
    /// #  fn initial_point(&self, w: &mut [f64]) { w[0] = 3.0 }
    /// #  fn objective(&self, w: &[f64], _: &[f64]) -> f64 { w[0] * w[0] }
    /// #  fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) { g[0] = 2.0 * w[0] }
    /// #  fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    /// #  fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0)] }
    /// #  fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v[0] = 2.0 * s }
    /// # }
    /// let mut s = Solver::new(&P, Settings::default()).unwrap();
    /// let first = s.solve(&P);
    /// let again = s.solve_warm(&P, &WarmStart::from_result(&first, Some(1e-9))).unwrap();
    /// assert!(again.iterations <= 2 && (again.w[0] - 1.0).abs() < 1e-7);
    /// ```
    pub fn from_result(result: &SolveResult, mu: Option<f64>) -> Self {
        WarmStart {
            w: result.w.clone(),
            lambda: Some(result.lambda.clone()),
            z_lower: Some(result.z_lower.clone()),
            z_upper: Some(result.z_upper.clone()),
            mu,
        }
    }
}

/// The outcome of a solve: status, best iterate and its residuals, statistics.
/// Multipliers follow the convention `L = f + λᵀg − z_lᵀ(w − w_l) − z_uᵀ(w_u − w)`.
///
/// ```
/// # use bahn_nlp::{Problem, Solver, Settings};
/// # struct P;
/// # impl Problem for P {
/// #  fn num_variables(&self) -> usize { 1 } fn num_constraints(&self) -> usize { 0 }
/// #  fn bounds(&self, wl: &mut [f64], wu: &mut [f64], _: &mut [f64], _: &mut [f64]) { wl[0] = 1.0; wu[0] = f64::INFINITY }
/// #  fn initial_point(&self, w: &mut [f64]) { w[0] = 3.0 }
/// #  fn objective(&self, w: &[f64], _: &[f64]) -> f64 { w[0] * w[0] }
/// #  fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) { g[0] = 2.0 * w[0] }
/// #  fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
/// #  fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
/// #  fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
/// #  fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0)] }
/// #  fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v[0] = 2.0 * s }
/// # }
/// let r = Solver::new(&P, Settings::default()).unwrap().solve(&P);
/// assert!((r.w[0] - 1.0).abs() < 1e-7);
/// assert!((r.z_lower[0] - 2.0).abs() < 1e-6); // ∇f = z_l at the active bound
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct SolveResult {
    /// Outcome.
    pub status: SolveStatus,
    /// Best (last accepted) primal iterate.
    pub w: Vec<f64>,
    /// Constraint multipliers.
    pub lambda: Vec<f64>,
    /// Lower-bound multipliers.
    pub z_lower: Vec<f64>,
    /// Upper-bound multipliers.
    pub z_upper: Vec<f64>,
    /// Objective at `w`.
    pub objective: f64,
    /// g(w).
    pub constraint_values: Vec<f64>,
    /// Iterations taken.
    pub iterations: usize,
    /// Final residuals.
    pub residuals: Residuals,
    /// Final barrier parameter.
    pub mu: f64,
    /// Time split.
    pub timings: Timings,
    /// KKT factorizations (calls of the linear solver), the trials of the inertia correction
    /// included; a sparse zero-pivot re-check on the conservative ordering counts as one.
    pub factorizations: usize,
    /// Set when the status is [`SolveStatus::EvaluationError`] (names the callback).
    pub failure: Option<NlpError>,
}

/// One row of the iteration log.
///
/// ```
/// let row = bahn_nlp::IterationLog::default();
/// assert_eq!(row.iter, 0);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IterationLog {
    /// Iteration number.
    pub iter: usize,
    /// Unscaled objective.
    pub objective: f64,
    /// Scaled constraint violation ‖c‖∞.
    pub inf_pr: f64,
    /// Scaled dual infeasibility ‖∇L‖∞.
    pub inf_du: f64,
    /// log10 μ.
    pub lg_mu: f64,
    /// ‖d‖∞ of the primal step.
    pub d_norm: f64,
    /// log10 δ_w (or −∞).
    pub lg_rg: f64,
    /// Dual step size.
    pub alpha_du: f64,
    /// Primal step size.
    pub alpha_pr: f64,
    /// Line-search trials.
    pub ls: usize,
    /// `'r'` restoration, `'s'` second-order correction, `'f'`/`'h'` step type, `' '`.
    pub tag: char,
}

/// The interior-point solver. Built once per problem structure: sparsity patterns,
/// the KKT symbolic factorization and all iteration storage are allocated in
/// [`Solver::new`]; [`Solver::solve`] and [`Solver::solve_warm`] reuse them.
///
/// ```
/// use bahn_nlp::{Problem, Solver, Settings};
/// struct Rosenbrock;
/// impl Problem for Rosenbrock {
///     fn num_variables(&self) -> usize { 2 }
///     fn num_constraints(&self) -> usize { 0 }
///     fn bounds(&self, wl: &mut [f64], wu: &mut [f64], _: &mut [f64], _: &mut [f64]) {
///         wl.fill(f64::NEG_INFINITY); wu.fill(f64::INFINITY);
///     }
///     fn initial_point(&self, w: &mut [f64]) { w[0] = -1.2; w[1] = 1.0; }
///     fn objective(&self, w: &[f64], _: &[f64]) -> f64 { 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2) }
///     fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) {
///         g[0] = -400.0 * w[0] * (w[1] - w[0] * w[0]) - 2.0 * (1.0 - w[0]);
///         g[1] = 200.0 * (w[1] - w[0] * w[0]);
///     }
///     fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
///     fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
///     fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
///     fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0), (1, 0), (1, 1)] }
///     fn hessian_values(&self, w: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) {
///         v[0] = s * (1200.0 * w[0] * w[0] - 400.0 * w[1] + 2.0);
///         v[1] = s * (-400.0 * w[0]);
///         v[2] = s * 200.0;
///     }
/// }
/// let mut solver = Solver::new(&Rosenbrock, Settings::default()).unwrap();
/// let r = solver.solve(&Rosenbrock);
/// assert_eq!(r.status, bahn_nlp::SolveStatus::Solved);
/// assert!((r.w[0] - 1.0).abs() < 1e-6);
/// ```
pub struct Solver {
    settings: Settings,
    n: usize,
    m: usize,
    np: usize,
    nt: usize,
    params: Vec<f64>,
    wl: Vec<f64>,
    wu: Vec<f64>,
    gl: Vec<f64>,
    gu: Vec<f64>,
    slack_of: Vec<usize>,
    slack_con: Vec<usize>,
    nnz_j: usize,
    nnz_h: usize,
    kkt: KktSystem,
    log: Vec<IterationLog>,
    // scaled internal bounds
    yl: Vec<f64>,
    yu: Vec<f64>,
    has_l: Vec<bool>,
    has_u: Vec<bool>,
    df: f64,
    dc: Vec<f64>,
    // iterate and trial storage
    y: Vec<f64>,
    lam: Vec<f64>,
    zl: Vec<f64>,
    zu: Vec<f64>,
    grad: Vec<f64>,
    c: Vec<f64>,
    jac_rows: Vec<usize>,
    jac: Vec<f64>,
    hess: Vec<f64>,
    lam_user: Vec<f64>,
    sigma: Vec<f64>,
    rhs: Vec<f64>,
    dx: Vec<f64>,
    dzl: Vec<f64>,
    dzu: Vec<f64>,
    yt: Vec<f64>,
    ct: Vec<f64>,
    csoc: Vec<f64>,
    dsoc: Vec<f64>,
    yr: Vec<f64>,
    gtmp: Vec<f64>,
    /// The current point's ∇f and Jacobian while they are evaluated at a trial point.
    grad_bak: Vec<f64>,
    jac_bak: Vec<f64>,
    filter: Vec<(f64, f64)>,
    t_cb: Duration,
    t_la: Duration,
    /// KKT factorizations of the current solve.
    n_factor: usize,
}

impl core::fmt::Debug for Solver {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Solver")
            .field("n", &self.n)
            .field("m", &self.m)
            .field("kkt", &self.kkt)
            .finish()
    }
}

fn first_non_finite(v: &[f64]) -> Option<usize> {
    v.iter().position(|x| !x.is_finite())
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |a, x| a.max(x.abs()))
}

enum Eval {
    Ok,
    Bad(Callback, usize),
}

impl Solver {
    /// Validates the problem (dimensions, bounds, structures) and the settings and
    /// builds the solver: patterns, KKT symbolic factorization, storage.
    ///
    /// ```
    /// # use bahn_nlp::{Problem, Solver, Settings, NlpError};
    /// struct Empty;
    /// impl Problem for Empty {
    ///     fn num_variables(&self) -> usize { 0 }
    ///     fn num_constraints(&self) -> usize { 0 }
    ///     fn bounds(&self, _: &mut [f64], _: &mut [f64], _: &mut [f64], _: &mut [f64]) {}
    ///     fn initial_point(&self, _: &mut [f64]) {}
    ///     fn objective(&self, _: &[f64], _: &[f64]) -> f64 { 0.0 }
    ///     fn gradient(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    ///     fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    ///     fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    ///     fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    ///     fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    ///     fn hessian_values(&self, _: &[f64], _: &[f64], _: f64, _: &[f64], _: &mut [f64]) {}
    /// }
    /// assert_eq!(Solver::new(&Empty, Settings::default()).unwrap_err(), NlpError::EmptyProblem);
    /// ```
    pub fn new<P: Problem + ?Sized>(problem: &P, settings: Settings) -> Result<Self, NlpError> {
        settings.validate()?;
        let n = problem.num_variables();
        let m = problem.num_constraints();
        let np = problem.num_parameters();
        let mut params = vec![0.0; np];
        problem.nominal_parameters(&mut params);
        if let Some(&bad) = params.iter().find(|v| !v.is_finite()) {
            return Err(NlpError::InvalidSetting {
                name: "nominal parameters",
                value: bad,
                reason: "must be finite",
            });
        }
        if n == 0 {
            return Err(NlpError::EmptyProblem);
        }
        let mut wl = vec![f64::NEG_INFINITY; n];
        let mut wu = vec![f64::INFINITY; n];
        let mut gl = vec![f64::NEG_INFINITY; m];
        let mut gu = vec![f64::INFINITY; m];
        problem.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
        for i in 0..n {
            if wl[i].is_nan()
                || wu[i].is_nan()
                || wl[i] > wu[i]
                || wl[i] == f64::INFINITY
                || wu[i] == f64::NEG_INFINITY
            {
                return Err(NlpError::InconsistentVariableBounds {
                    index: i,
                    lower: wl[i],
                    upper: wu[i],
                });
            }
        }
        for i in 0..m {
            if gl[i].is_nan()
                || gu[i].is_nan()
                || gl[i] > gu[i]
                || gl[i] == f64::INFINITY
                || gu[i] == f64::NEG_INFINITY
            {
                return Err(NlpError::InconsistentConstraintBounds {
                    index: i,
                    lower: gl[i],
                    upper: gu[i],
                });
            }
        }
        let jac_s = problem.jacobian_structure();
        let hess_s = problem.hessian_structure();
        let mut slack_of = vec![usize::MAX; m];
        let mut slack_con = vec![];
        for i in 0..m {
            if gl[i] != gu[i] {
                slack_of[i] = n + slack_con.len();
                slack_con.push(i);
            }
        }
        let nt = n + slack_con.len();
        let mut jac_full = jac_s.clone();
        for (k, &i) in slack_con.iter().enumerate() {
            jac_full.push((i, n + k));
        }
        let backend = match settings.linear_solver {
            LinearSolver::Dense => KktBackend::Dense,
            LinearSolver::Sparse => KktBackend::Sparse,
            LinearSolver::Condensed => KktBackend::Condensed,
            LinearSolver::Auto => {
                if nt + m <= settings.dense_threshold {
                    KktBackend::Dense
                } else {
                    KktBackend::Sparse
                }
            }
        };
        let kkt = KktSystem::new(nt, m, &hess_s, &jac_full, backend)?;
        let nnz_j = jac_s.len();
        let nnz_h = hess_s.len();
        let mut jac = vec![0.0; nnz_j + slack_con.len()];
        for k in 0..slack_con.len() {
            jac[nnz_j + k] = -1.0;
        }
        let settings_max_iter_cap = settings.max_iter.min(1000) + 1;
        Ok(Solver {
            settings,
            n,
            m,
            np,
            nt,
            params,
            wl,
            wu,
            gl,
            gu,
            slack_of,
            slack_con,
            nnz_j,
            nnz_h,
            kkt,
            log: Vec::with_capacity(settings_max_iter_cap),
            yl: vec![0.0; nt],
            yu: vec![0.0; nt],
            has_l: vec![false; nt],
            has_u: vec![false; nt],
            df: 1.0,
            dc: vec![1.0; m],
            y: vec![0.0; nt],
            lam: vec![0.0; m],
            zl: vec![0.0; nt],
            zu: vec![0.0; nt],
            grad: vec![0.0; nt],
            c: vec![0.0; m],
            jac_rows: jac_s.iter().map(|&(r, _)| r).collect(),
            jac,
            hess: vec![0.0; nnz_h],
            lam_user: vec![0.0; m],
            sigma: vec![0.0; nt],
            rhs: vec![0.0; nt + m],
            dx: vec![0.0; nt + m],
            dzl: vec![0.0; nt],
            dzu: vec![0.0; nt],
            yt: vec![0.0; nt],
            ct: vec![0.0; m],
            csoc: vec![0.0; m],
            dsoc: vec![0.0; nt + m],
            yr: vec![0.0; nt],
            gtmp: vec![0.0; m],
            grad_bak: vec![0.0; nt],
            jac_bak: vec![0.0; nnz_j + nt - n],
            filter: Vec::with_capacity(256),
            t_cb: Duration::ZERO,
            t_la: Duration::ZERO,
            n_factor: 0,
        })
    }

    /// Sets the parameters `p` passed to every callback. A wrong length or a non-finite
    /// entry is an error (and leaves the parameters unchanged).
    ///
    /// ```
    /// # use bahn_nlp::{Problem, Solver, Settings};
    /// # struct P;
    /// # impl Problem for P {
    /// #  fn num_variables(&self) -> usize { 1 } fn num_constraints(&self) -> usize { 0 }
    /// #  fn num_parameters(&self) -> usize { 1 }
    /// #  fn bounds(&self, wl: &mut [f64], wu: &mut [f64], _: &mut [f64], _: &mut [f64]) { wl[0] = f64::NEG_INFINITY; wu[0] = f64::INFINITY }
    /// #  fn initial_point(&self, w: &mut [f64]) { w[0] = 0.0 }
    /// #  fn objective(&self, w: &[f64], p: &[f64]) -> f64 { (w[0] - p[0]).powi(2) }
    /// #  fn gradient(&self, w: &[f64], p: &[f64], g: &mut [f64]) { g[0] = 2.0 * (w[0] - p[0]) }
    /// #  fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    /// #  fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0)] }
    /// #  fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v[0] = 2.0 * s }
    /// # }
    /// let mut s = Solver::new(&P, Settings::default()).unwrap();
    /// s.set_parameters(&[3.0]).unwrap();
    /// assert!((s.solve(&P).w[0] - 3.0).abs() < 1e-8);
    /// assert!(s.set_parameters(&[1.0, 2.0]).is_err());
    /// assert!(s.set_parameters(&[f64::NAN]).is_err());
    /// ```
    pub fn set_parameters(&mut self, p: &[f64]) -> Result<(), NlpError> {
        if p.len() != self.np {
            return Err(NlpError::DimensionMismatch {
                what: "parameters",
                expected: self.np,
                got: p.len(),
            });
        }
        if let Some(&bad) = p.iter().find(|v| !v.is_finite()) {
            return Err(NlpError::InvalidSetting {
                name: "parameters",
                value: bad,
                reason: "must be finite",
            });
        }
        self.params.copy_from_slice(p);
        Ok(())
    }

    /// The iteration log of the last solve (also printed when `print_log` is set).
    ///
    /// ```
    /// # use bahn_nlp::{Problem, Solver, Settings};
    /// # struct P;
    /// # impl Problem for P {
    /// #  fn num_variables(&self) -> usize { 1 } fn num_constraints(&self) -> usize { 0 }
    /// #  fn bounds(&self, wl: &mut [f64], wu: &mut [f64], _: &mut [f64], _: &mut [f64]) { wl[0] = f64::NEG_INFINITY; wu[0] = f64::INFINITY }
    /// #  fn initial_point(&self, w: &mut [f64]) { w[0] = 1.0 }
    /// #  fn objective(&self, w: &[f64], _: &[f64]) -> f64 { w[0] * w[0] }
    /// #  fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) { g[0] = 2.0 * w[0] }
    /// #  fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    /// #  fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0)] }
    /// #  fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v[0] = 2.0 * s }
    /// # }
    /// let mut s = Solver::new(&P, Settings::default()).unwrap();
    /// let r = s.solve(&P);
    /// assert_eq!(s.iteration_log().len(), r.iterations + 1);
    /// ```
    pub fn iteration_log(&self) -> &[IterationLog] {
        &self.log
    }

    /// Solves from the problem's initial point.
    ///
    /// ```
    /// # use bahn_nlp::{Problem, Solver, Settings, SolveStatus};
    /// # struct P;
    /// # impl Problem for P {
    /// #  fn num_variables(&self) -> usize { 1 } fn num_constraints(&self) -> usize { 0 }
    /// #  fn bounds(&self, wl: &mut [f64], wu: &mut [f64], _: &mut [f64], _: &mut [f64]) { wl[0] = 0.0; wu[0] = f64::INFINITY }
    /// #  fn initial_point(&self, w: &mut [f64]) { w[0] = 1.0 }
    /// #  fn objective(&self, w: &[f64], _: &[f64]) -> f64 { -w[0] }
    /// #  fn gradient(&self, _: &[f64], _: &[f64], g: &mut [f64]) { g[0] = -1.0 }
    /// #  fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    /// #  fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    /// #  fn hessian_values(&self, _: &[f64], _: &[f64], _: f64, _: &[f64], _: &mut [f64]) {}
    /// # }
    /// let r = Solver::new(&P, Settings::default()).unwrap().solve(&P);
    /// assert_eq!(r.status, SolveStatus::Unbounded);
    /// ```
    pub fn solve<P: Problem + ?Sized>(&mut self, problem: &P) -> SolveResult {
        let mut w0 = vec![0.0; problem.num_variables()];
        problem.initial_point(&mut w0);
        let ws = WarmStart {
            w: w0,
            ..Default::default()
        };
        self.run(problem, &ws)
    }

    /// Solves from a given primal-dual point (re-planning). With multipliers given
    /// (a primal-dual warm start) the point is kept within
    /// [`Settings::warm_start_bound_push`] of its bounds, a slack's multipliers come from
    /// its row's λ (λ = z_u − z_l) and bounds without a multiplier start at μ/gap; with
    /// `w` alone it is pushed inside like a cold start. Start `mu` small (e.g. 1e-4 …
    /// 1e-8) to stay near a previous solution. Dimension errors, a non-finite
    /// `w` and non-finite multipliers are errors, returned before any iteration.
    ///
    /// ```
    /// # use bahn_nlp::{Problem, Solver, Settings, WarmStart};
    /// # struct P;
    /// # impl Problem for P {
    /// #  fn num_variables(&self) -> usize { 1 } fn num_constraints(&self) -> usize { 0 }
    /// #  fn bounds(&self, wl: &mut [f64], wu: &mut [f64], _: &mut [f64], _: &mut [f64]) { wl[0] = f64::NEG_INFINITY; wu[0] = f64::INFINITY }
    /// #  fn initial_point(&self, w: &mut [f64]) { w[0] = 10.0 }
    /// #  fn objective(&self, w: &[f64], _: &[f64]) -> f64 { (w[0] - 1.0).powi(2) }
    /// #  fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) { g[0] = 2.0 * (w[0] - 1.0) }
    /// #  fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    /// #  fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0)] }
    /// #  fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v[0] = 2.0 * s }
    /// # }
    /// let mut s = Solver::new(&P, Settings::default()).unwrap();
    /// let r = s.solve_warm(&P, &WarmStart { w: vec![1.0], ..Default::default() }).unwrap();
    /// assert_eq!(r.iterations, 0);
    /// assert!(s.solve_warm(&P, &WarmStart { w: vec![1.0, 2.0], ..Default::default() }).is_err());
    /// ```
    pub fn solve_warm<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        start: &WarmStart,
    ) -> Result<SolveResult, NlpError> {
        let chk = |what: &'static str, len: usize, want: usize| {
            if len != want {
                Err(NlpError::DimensionMismatch {
                    what,
                    expected: want,
                    got: len,
                })
            } else {
                Ok(())
            }
        };
        chk("warm start w", start.w.len(), self.n)?;
        if let Some(l) = &start.lambda {
            chk("warm start lambda", l.len(), self.m)?;
        }
        if let Some(z) = &start.z_lower {
            chk("warm start z_lower", z.len(), self.n)?;
        }
        if let Some(z) = &start.z_upper {
            chk("warm start z_upper", z.len(), self.n)?;
        }
        if let Some(mu) = start.mu
            && !(mu.is_finite() && mu > 0.0)
        {
            // (μ = ∞ would hang the barrier update)
            return Err(NlpError::InvalidSetting {
                name: "warm start mu",
                value: mu,
                reason: "must be finite and > 0",
            });
        }
        if let Some(index) = start.w.iter().position(|x| !x.is_finite()) {
            // bad input, like non-finite multipliers (the problem's own initial point is
            // judged in the run: an evaluation error of its callback)
            return Err(NlpError::NonFiniteStart {
                index,
                value: start.w[index],
            });
        }
        for (name, v) in [
            ("warm start lambda", &start.lambda),
            ("warm start z_lower", &start.z_lower),
            ("warm start z_upper", &start.z_upper),
        ] {
            if let Some(&bad) = v.iter().flatten().find(|x| !x.is_finite()) {
                return Err(NlpError::InvalidSetting {
                    name,
                    value: bad,
                    reason: "multipliers must be finite",
                });
            }
        }
        Ok(self.run(problem, start))
    }

    // ----- callback wrappers (scaled, internal variables) -----

    fn eval_f<P: Problem + ?Sized>(&mut self, p: &P, y: &[f64]) -> f64 {
        let t = Instant::now();
        let f = p.objective(&y[..self.n], &self.params);
        self.t_cb += t.elapsed();
        f
    }

    /// c(y) scaled into `out`, unscaled g into `self.gtmp`.
    fn eval_c<P: Problem + ?Sized>(&mut self, p: &P, y: &[f64], which_trial: bool) -> Eval {
        if self.m == 0 {
            return Eval::Ok;
        }
        let t = Instant::now();
        p.constraints(&y[..self.n], &self.params, &mut self.gtmp);
        self.t_cb += t.elapsed();
        if let Some(i) = first_non_finite(&self.gtmp) {
            return Eval::Bad(Callback::Constraints, i);
        }
        let out = if which_trial {
            &mut self.ct
        } else {
            &mut self.c
        };
        for i in 0..self.m {
            let s = self.slack_of[i];
            out[i] = self.dc[i] * self.gtmp[i]
                - if s == usize::MAX {
                    self.dc[i] * self.gl[i]
                } else {
                    y[s]
                };
        }
        Eval::Ok
    }

    fn eval_grad_jac<P: Problem + ?Sized>(&mut self, p: &P) -> Eval {
        let t = Instant::now();
        let n = self.n;
        p.gradient(&self.y[..n], &self.params, &mut self.grad[..n]);
        p.jacobian_values(&self.y[..n], &self.params, &mut self.jac[..self.nnz_j]);
        self.t_cb += t.elapsed();
        if let Some(i) = first_non_finite(&self.grad[..n]) {
            return Eval::Bad(Callback::Gradient, i);
        }
        if let Some(i) = first_non_finite(&self.jac[..self.nnz_j]) {
            return Eval::Bad(Callback::Jacobian, i);
        }
        for v in &mut self.grad[..n] {
            *v *= self.df;
        }
        for k in 0..self.nnz_j {
            self.jac[k] *= self.dc[self.jac_rows[k]];
        }
        Eval::Ok
    }

    /// ∇f and the Jacobian at the trial point `yt` (into `grad`, `jac`: the accepted step
    /// needs them). On a non-finite value the current point's are put back and the failure
    /// returned, so that the line search cuts the step back.
    fn grad_jac_at_trial<P: Problem + ?Sized>(&mut self, p: &P) -> Option<(Callback, usize)> {
        self.grad_bak.copy_from_slice(&self.grad);
        self.jac_bak.copy_from_slice(&self.jac);
        core::mem::swap(&mut self.y, &mut self.yt);
        let e = self.eval_grad_jac(p);
        core::mem::swap(&mut self.y, &mut self.yt);
        match e {
            Eval::Ok => None,
            Eval::Bad(cb, i) => {
                self.grad.copy_from_slice(&self.grad_bak);
                self.jac.copy_from_slice(&self.jac_bak);
                Some((cb, i))
            }
        }
    }

    fn eval_hess<P: Problem + ?Sized>(&mut self, p: &P) -> Eval {
        for i in 0..self.m {
            self.lam_user[i] = self.lam[i] * self.dc[i];
        }
        let t = Instant::now();
        p.hessian_values(
            &self.y[..self.n],
            &self.params,
            self.df,
            &self.lam_user,
            &mut self.hess,
        );
        self.t_cb += t.elapsed();
        if let Some(i) = first_non_finite(&self.hess) {
            return Eval::Bad(Callback::Hessian, i);
        }
        Eval::Ok
    }

    // ----- barrier quantities -----

    fn barrier_phi(&self, y: &[f64], f_scaled: f64, mu: f64) -> f64 {
        let mut phi = f_scaled;
        for i in 0..self.nt {
            if self.has_l[i] {
                phi -= mu * (y[i] - self.yl[i]).ln();
                if !self.has_u[i] {
                    phi += KAPPA_D * mu * (y[i] - self.yl[i]);
                }
            }
            if self.has_u[i] {
                phi -= mu * (self.yu[i] - y[i]).ln();
                if !self.has_l[i] {
                    phi += KAPPA_D * mu * (self.yu[i] - y[i]);
                }
            }
        }
        phi
    }

    fn theta(c: &[f64]) -> f64 {
        c.iter().map(|v| v.abs()).sum()
    }

    /// ∇φ_μ(y) into `out` (length nt).
    fn barrier_grad(&self, mu: f64, out: &mut [f64]) {
        for i in 0..self.nt {
            let mut g = self.grad[i];
            if self.has_l[i] {
                g -= mu / (self.y[i] - self.yl[i]);
                if !self.has_u[i] {
                    g += KAPPA_D * mu;
                }
            }
            if self.has_u[i] {
                g += mu / (self.yu[i] - self.y[i]);
                if !self.has_l[i] {
                    g -= KAPPA_D * mu;
                }
            }
            out[i] = g;
        }
    }

    /// Jᵀλ added into `out` (length nt).
    fn add_jt_times(&self, lam: &[f64], out: &mut [f64], jac_struct: &[(usize, usize)]) {
        for (k, &(r, c)) in jac_struct.iter().enumerate() {
            out[c] += self.jac[k] * lam[r];
        }
    }

    /// Scaled optimality errors (dual, primal, complementarity(μ)) and E_μ.
    fn errors(
        &self,
        mu: f64,
        jac_struct: &[(usize, usize)],
        dual_buf: &mut [f64],
    ) -> (f64, f64, f64, f64) {
        dual_buf.copy_from_slice(&self.grad);
        self.add_jt_times(&self.lam, dual_buf, jac_struct);
        let mut compl: f64 = 0.0;
        let mut zsum = 0.0;
        let mut nz = 0usize;
        for i in 0..self.nt {
            if self.has_l[i] {
                dual_buf[i] -= self.zl[i];
                compl = compl.max(((self.y[i] - self.yl[i]) * self.zl[i] - mu).abs());
                zsum += self.zl[i].abs();
                nz += 1;
            }
            if self.has_u[i] {
                dual_buf[i] += self.zu[i];
                compl = compl.max(((self.yu[i] - self.y[i]) * self.zu[i] - mu).abs());
                zsum += self.zu[i].abs();
                nz += 1;
            }
        }
        let dual = inf_norm(dual_buf);
        let primal = inf_norm(&self.c);
        let lsum: f64 = self.lam.iter().map(|v| v.abs()).sum();
        let sd = (S_MAX.max((lsum + zsum) / ((self.m + nz).max(1) as f64))) / S_MAX;
        let sc = (S_MAX.max(zsum / (nz.max(1) as f64))) / S_MAX;
        let e = (dual / sd).max(primal).max(compl / sc);
        (dual, primal, compl, e)
    }

    /// Constraint violation of the current iterate in the unscaled problem: the residuals
    /// `|g − s|` and the distance of g (inequality rows) and w from their original,
    /// unrelaxed bounds. Compared with `constr_viol_tol` for termination.
    fn unscaled_violation(&self) -> f64 {
        let mut v: f64 = 0.0;
        for i in 0..self.m {
            v = v.max((self.c[i] / self.dc[i]).abs());
            let s = self.slack_of[i];
            if s != usize::MAX {
                let g = (self.c[i] + self.y[s]) / self.dc[i];
                v = v.max(self.gl[i] - g).max(g - self.gu[i]);
            }
        }
        for i in 0..self.n {
            v = v.max(self.wl[i] - self.y[i]).max(self.y[i] - self.wu[i]);
        }
        v
    }

    fn frac_to_boundary(&self, tau: f64, dy: &[f64]) -> f64 {
        let mut a: f64 = 1.0;
        for i in 0..self.nt {
            if self.has_l[i] && dy[i] < 0.0 {
                a = a.min(-tau * (self.y[i] - self.yl[i]) / dy[i]);
            }
            if self.has_u[i] && dy[i] > 0.0 {
                a = a.min(tau * (self.yu[i] - self.y[i]) / dy[i]);
            }
        }
        a
    }

    fn frac_to_boundary_z(&self, tau: f64) -> f64 {
        let mut a: f64 = 1.0;
        for i in 0..self.nt {
            if self.has_l[i] && self.dzl[i] < 0.0 {
                a = a.min(-tau * self.zl[i] / self.dzl[i]);
            }
            if self.has_u[i] && self.dzu[i] < 0.0 {
                a = a.min(-tau * self.zu[i] / self.dzu[i]);
            }
        }
        a
    }

    fn acceptable_to_filter(&self, theta: f64, phi: f64) -> bool {
        self.filter.iter().all(|&(ft, fp)| theta < ft || phi < fp)
    }

    /// One numeric factorization of the KKT matrix with the regularization (δ_w, δ_c), counted.
    fn factor_kkt(&mut self, delta_w: f64, delta_c: f64) -> crate::kkt::Inertia {
        self.n_factor += 1;
        self.kkt.factor(delta_w, delta_c)
    }

    /// Factorizes with inertia correction (Wächter–Biegler Algorithm IC, with the skip of
    /// [`Settings::skip_unperturbed_trial`]). Returns the δ_w used, or `None` when the
    /// correction failed.
    fn factor_with_correction(
        &mut self,
        mu: f64,
        delta_w_last: &mut f64,
        skip_unperturbed: bool,
    ) -> Option<f64> {
        let (nt, m) = (self.nt, self.m);
        let mut delta_c = 0.0;
        // After iterations that needed δ_w, `skip_unperturbed` goes straight to the loop's
        // first trial κ⁻ δ_w^last (the matrix without δ_w has at most as many positive
        // eigenvalues, so it would most likely be rejected), as long as that trial is at
        // least `DELTA_W_SKIP_MIN`; below, the unperturbed matrix is tried first again.
        let skip = skip_unperturbed && KAPPA_W_MINUS * *delta_w_last >= DELTA_W_SKIP_MIN;
        if !skip {
            let inertia = self.factor_kkt(0.0, 0.0);
            if inertia.is_correct(nt, m) {
                return Some(0.0);
            }
            if inertia.zero > 0 {
                delta_c = DELTA_C_BAR * mu.powf(KAPPA_C);
                // Singular but possibly only rank-deficient constraints: try δ_c alone.
                let i2 = self.factor_kkt(0.0, delta_c);
                if i2.is_correct(nt, m) {
                    return Some(0.0);
                }
            }
        }
        let mut dw = if *delta_w_last == 0.0 {
            DELTA_W0
        } else {
            DELTA_W_MIN.max(KAPPA_W_MINUS * *delta_w_last)
        };
        loop {
            let i = self.factor_kkt(dw, delta_c);
            if i.is_correct(nt, m) {
                *delta_w_last = dw;
                return Some(dw);
            }
            if i.zero > 0 && delta_c == 0.0 {
                // singular: retry the same δ_w with δ_c (a rank-deficient Jacobian would
                // otherwise push δ_w up by κ⁺ in every iteration that skips the unperturbed
                // trial, which is where δ_c is found on the published path)
                delta_c = DELTA_C_BAR * mu.powf(KAPPA_C);
                continue;
            }
            dw *= if *delta_w_last == 0.0 {
                KAPPA_W_PLUS_BAR
            } else {
                KAPPA_W_PLUS
            };
            if dw > DELTA_W_MAX {
                return None;
            }
        }
    }

    fn assemble_newton(&mut self) {
        for i in 0..self.nt {
            let mut s = 0.0;
            if self.has_l[i] {
                s += self.zl[i] / (self.y[i] - self.yl[i]);
            }
            if self.has_u[i] {
                s += self.zu[i] / (self.yu[i] - self.y[i]);
            }
            self.sigma[i] = s;
        }
        self.kkt.assemble(&self.hess, &self.jac, &self.sigma);
    }

    fn compute_dz(&mut self, mu: f64) {
        for i in 0..self.nt {
            let d = self.dx[i];
            if self.has_l[i] {
                let s = self.y[i] - self.yl[i];
                self.dzl[i] = (mu - self.zl[i] * d) / s - self.zl[i];
            } else {
                self.dzl[i] = 0.0;
            }
            if self.has_u[i] {
                let s = self.yu[i] - self.y[i];
                self.dzu[i] = (mu + self.zu[i] * d) / s - self.zu[i];
            } else {
                self.dzu[i] = 0.0;
            }
        }
    }

    fn user_multipliers(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let lam = (0..self.m)
            .map(|i| self.lam[i] * self.dc[i] / self.df)
            .collect();
        let zl = (0..self.n)
            .map(|i| {
                if self.has_l[i] {
                    self.zl[i] / self.df
                } else {
                    0.0
                }
            })
            .collect();
        let zu = (0..self.n)
            .map(|i| {
                if self.has_u[i] {
                    self.zu[i] / self.df
                } else {
                    0.0
                }
            })
            .collect();
        (lam, zl, zu)
    }

    fn unscaled_residuals<P: Problem + ?Sized>(
        &mut self,
        p: &P,
        kkt_error: f64,
    ) -> (Residuals, f64, Vec<f64>) {
        let n = self.n;
        let w = self.y[..n].to_vec();
        let t = Instant::now();
        let f = p.objective(&w, &self.params);
        let mut g = vec![0.0; self.m];
        p.constraints(&w, &self.params, &mut g);
        let mut grad = vec![0.0; n];
        p.gradient(&w, &self.params, &mut grad);
        let js = p.jacobian_structure();
        let mut jv = vec![0.0; js.len()];
        p.jacobian_values(&w, &self.params, &mut jv);
        self.t_cb += t.elapsed();
        let (lam, zl, zu) = self.user_multipliers();
        let mut pinf: f64 = 0.0;
        for i in 0..self.m {
            pinf = pinf.max(self.gl[i] - g[i]).max(g[i] - self.gu[i]);
        }
        for i in 0..n {
            pinf = pinf.max(self.wl[i] - w[i]).max(w[i] - self.wu[i]);
        }
        let mut r = grad.clone();
        for (k, &(row, col)) in js.iter().enumerate() {
            r[col] += jv[k] * lam[row];
        }
        let mut compl: f64 = 0.0;
        for i in 0..n {
            r[i] += zu[i] - zl[i];
            if self.wl[i].is_finite() {
                compl = compl.max(((w[i] - self.wl[i]) * zl[i]).abs());
            }
            if self.wu[i].is_finite() {
                compl = compl.max(((self.wu[i] - w[i]) * zu[i]).abs());
            }
        }
        for i in 0..self.m {
            let l = lam[i];
            if self.gl[i] != self.gu[i] {
                if l < 0.0 && self.gl[i].is_finite() {
                    compl = compl.max(((g[i] - self.gl[i]) * l).abs());
                }
                if l > 0.0 && self.gu[i].is_finite() {
                    compl = compl.max(((self.gu[i] - g[i]) * l).abs());
                }
            }
        }
        let res = Residuals {
            primal_infeasibility: pinf.max(0.0),
            dual_infeasibility: inf_norm(&r),
            complementarity: compl,
            kkt_error,
        };
        (res, f, g)
    }

    /// Ends the solve after a non-finite callback value: status `EvaluationError` with an
    /// error that names the callback, the entry and the iteration.
    fn fail_evaluation<P: Problem + ?Sized>(
        &mut self,
        p: &P,
        callback: Callback,
        index: usize,
        iteration: usize,
        mu: f64,
        kkt_error: f64,
        start: Instant,
    ) -> SolveResult {
        self.finish(
            p,
            SolveStatus::EvaluationError,
            iteration,
            mu,
            kkt_error,
            start,
            Some(NlpError::NonFiniteEvaluation {
                callback,
                index,
                iteration,
            }),
        )
    }

    fn finish<P: Problem + ?Sized>(
        &mut self,
        p: &P,
        status: SolveStatus,
        iterations: usize,
        mu: f64,
        kkt_error: f64,
        start: Instant,
        failure: Option<NlpError>,
    ) -> SolveResult {
        let (residuals, objective, g) = self.unscaled_residuals(p, kkt_error);
        let (lambda, z_lower, z_upper) = self.user_multipliers();
        SolveResult {
            status,
            w: self.y[..self.n].to_vec(),
            lambda,
            z_lower,
            z_upper,
            objective,
            constraint_values: g,
            iterations,
            residuals,
            mu,
            timings: Timings {
                total: start.elapsed(),
                callbacks: self.t_cb,
                linear_algebra: self.t_la,
            },
            factorizations: self.n_factor,
            failure,
        }
    }

    fn print_row(&self, row: &IterationLog) {
        if !self.settings.print_log {
            return;
        }
        if row.iter.is_multiple_of(10) {
            println!(
                "iter    objective    inf_pr   inf_du lg(mu)  ||d||  lg(rg) alpha_du alpha_pr  ls"
            );
        }
        let rg = if row.lg_rg.is_finite() {
            format!("{:5.1}", row.lg_rg)
        } else {
            "   - ".to_string()
        };
        println!(
            "{:4}{}{} {} {} {:5.1} {} {} {} {}{} {:2}",
            row.iter,
            if row.tag == 'r' { 'r' } else { ' ' },
            sci(row.objective, 7),
            sci(row.inf_pr, 2),
            sci(row.inf_du, 2),
            row.lg_mu,
            sci(row.d_norm, 2),
            rg,
            sci(row.alpha_du, 2),
            sci(row.alpha_pr, 2),
            if row.tag == 's' || row.tag == 'f' || row.tag == 'h' {
                row.tag
            } else {
                ' '
            },
            row.ls
        );
    }

    /// The problem must have the dimensions and structure sizes the solver was built for.
    fn structure_mismatch<P: Problem + ?Sized>(&self, p: &P) -> Option<NlpError> {
        let checks = [
            ("num_variables", self.n, p.num_variables()),
            ("num_constraints", self.m, p.num_constraints()),
            ("num_parameters", self.np, p.num_parameters()),
            (
                "jacobian_structure",
                self.nnz_j,
                p.jacobian_structure().len(),
            ),
            ("hessian_structure", self.nnz_h, p.hessian_structure().len()),
        ];
        checks
            .iter()
            .find(|c| c.1 != c.2)
            .map(|c| NlpError::DimensionMismatch {
                what: c.0,
                expected: c.1,
                got: c.2,
            })
    }

    fn run<P: Problem + ?Sized>(&mut self, p: &P, ws: &WarmStart) -> SolveResult {
        let start = Instant::now();
        if let Some(e) = self.structure_mismatch(p) {
            return SolveResult {
                status: SolveStatus::InvalidProblem,
                w: ws.w.clone(),
                lambda: vec![0.0; self.m],
                z_lower: vec![0.0; self.n],
                z_upper: vec![0.0; self.n],
                objective: f64::NAN,
                constraint_values: vec![f64::NAN; self.m],
                iterations: 0,
                residuals: Residuals {
                    primal_infeasibility: f64::INFINITY,
                    dual_infeasibility: f64::INFINITY,
                    complementarity: f64::INFINITY,
                    kkt_error: f64::INFINITY,
                },
                mu: 0.0,
                timings: Timings {
                    total: start.elapsed(),
                    ..Default::default()
                },
                factorizations: 0,
                failure: Some(e),
            };
        }
        self.t_cb = Duration::ZERO;
        self.t_la = Duration::ZERO;
        self.n_factor = 0;
        self.log.clear();
        self.filter.clear();
        let st = self.settings.clone();
        let (n, m, nt) = (self.n, self.m, self.nt);
        let jac_struct: Vec<(usize, usize)> = {
            let mut js = p.jacobian_structure();
            for (k, &i) in self.slack_con.iter().enumerate() {
                js.push((i, n + k));
            }
            js
        };
        // --- start point ---
        for i in 0..n {
            if !ws.w[i].is_finite() {
                self.y[..n].copy_from_slice(&ws.w);
                return self.finish(
                    p,
                    SolveStatus::EvaluationError,
                    0,
                    st.mu_init,
                    f64::INFINITY,
                    start,
                    Some(NlpError::NonFiniteStart {
                        index: i,
                        value: ws.w[i],
                    }),
                );
            }
        }
        // gradient-based scaling at the user start point
        self.y[..n].copy_from_slice(&ws.w);
        for (i, v) in self.y[..n].iter_mut().enumerate() {
            *v = v.clamp(self.wl[i], self.wu[i]);
        }
        self.df = 1.0;
        self.dc.fill(1.0);
        let mut mu = ws.mu.unwrap_or(st.mu_init);
        if let Eval::Bad(cb, idx) = self.eval_grad_jac(p) {
            return self.fail_evaluation(p, cb, idx, 0, mu, f64::INFINITY, start);
        }
        if st.nlp_scaling_max_gradient > 0.0 {
            let gmax = inf_norm(&self.grad[..n]);
            if gmax > st.nlp_scaling_max_gradient {
                self.df = st.nlp_scaling_max_gradient / gmax;
            }
            let mut rowmax = vec![0.0_f64; m];
            for (k, &(r, _)) in jac_struct.iter().take(self.nnz_j).enumerate() {
                rowmax[r] = rowmax[r].max(self.jac[k].abs());
            }
            for i in 0..m {
                if rowmax[i] > st.nlp_scaling_max_gradient {
                    self.dc[i] = st.nlp_scaling_max_gradient / rowmax[i];
                }
            }
        }
        self.df *= st.obj_scaling_factor;
        for v in &mut self.grad[..n] {
            *v *= self.df;
        }
        for k in 0..self.nnz_j {
            self.jac[k] *= self.dc[jac_struct[k].0];
        }
        // internal bounds (relaxed as in Ipopt, by at most half of constr_viol_tol in the
        // unscaled problem — `unscale` is the factor to it — so that a converged iterate
        // is within constr_viol_tol of the original bounds)
        let relax = |b: f64, sign: f64, unscale: f64| {
            b + sign * (BOUND_RELAX * b.abs().max(1.0)).min(0.5 * st.constr_viol_tol / unscale)
        };
        for i in 0..n {
            self.has_l[i] = self.wl[i].is_finite();
            self.has_u[i] = self.wu[i].is_finite();
            self.yl[i] = if self.has_l[i] {
                relax(self.wl[i], -1.0, 1.0)
            } else {
                f64::NEG_INFINITY
            };
            self.yu[i] = if self.has_u[i] {
                relax(self.wu[i], 1.0, 1.0)
            } else {
                f64::INFINITY
            };
        }
        for (k, &i) in self.slack_con.iter().enumerate() {
            let j = n + k;
            self.has_l[j] = self.gl[i].is_finite();
            self.has_u[j] = self.gu[i].is_finite();
            self.yl[j] = if self.has_l[j] {
                relax(self.dc[i] * self.gl[i], -1.0, 1.0 / self.dc[i])
            } else {
                f64::NEG_INFINITY
            };
            self.yu[j] = if self.has_u[j] {
                relax(self.dc[i] * self.gu[i], 1.0, 1.0 / self.dc[i])
            } else {
                f64::INFINITY
            };
        }
        // push the start point into the interior; a primal-dual warm start (multipliers
        // given) keeps its active bounds close with the smaller warm-start push
        let warm = ws.lambda.is_some() || ws.z_lower.is_some() || ws.z_upper.is_some();
        let (kpush, kfrac) = if warm {
            (st.warm_start_bound_push, st.warm_start_bound_push)
        } else {
            (st.bound_push, st.bound_frac)
        };
        let push = |x: f64, l: f64, u: f64, hl: bool, hu: bool| -> f64 {
            match (hl, hu) {
                (true, true) => {
                    let pl = (kpush * l.abs().max(1.0)).min(kfrac * (u - l));
                    let pu = (kpush * u.abs().max(1.0)).min(kfrac * (u - l));
                    x.max(l + pl).min(u - pu)
                }
                (true, false) => x.max(l + kpush * l.abs().max(1.0)),
                (false, true) => x.min(u - kpush * u.abs().max(1.0)),
                (false, false) => x,
            }
        };
        for i in 0..n {
            self.y[i] = push(
                self.y[i],
                self.yl[i],
                self.yu[i],
                self.has_l[i],
                self.has_u[i],
            );
        }
        // evaluate at the pushed point
        let mut f;
        let y0 = self.y.clone();
        f = self.df * self.eval_f(p, &y0);
        if !f.is_finite() {
            return self.fail_evaluation(p, Callback::Objective, 0, 0, mu, f64::INFINITY, start);
        }
        // slacks from g(x0)
        if m > 0 {
            let t = Instant::now();
            p.constraints(&y0[..n], &self.params, &mut self.gtmp);
            self.t_cb += t.elapsed();
            if let Some(i) = first_non_finite(&self.gtmp) {
                return self.fail_evaluation(
                    p,
                    Callback::Constraints,
                    i,
                    0,
                    mu,
                    f64::INFINITY,
                    start,
                );
            }
            for (k, &i) in self.slack_con.iter().enumerate() {
                let j = n + k;
                self.y[j] = push(
                    self.dc[i] * self.gtmp[i],
                    self.yl[j],
                    self.yu[j],
                    self.has_l[j],
                    self.has_u[j],
                );
            }
        }
        let y0 = self.y.clone();
        // g(x0) was checked finite above; this only forms the scaled residual c(y0)
        let _ = self.eval_c(p, &y0, false);
        if let Eval::Bad(cb, idx) = self.eval_grad_jac(p) {
            return self.fail_evaluation(p, cb, idx, 0, mu, f64::INFINITY, start);
        }
        // bound multipliers. Cold: `bound_mult_init`. Warm: the given ones (a slack's
        // from its row's λ = z_u − z_l), and μ/gap — on the central path — for a bound
        // without one (inactive, or a row new to the problem).
        for i in 0..nt {
            let (zli, zui) = if i < n {
                let get = |z: &Option<Vec<f64>>| z.as_ref().and_then(|z| z.get(i)).copied();
                (get(&ws.z_lower), get(&ws.z_upper))
            } else {
                let row = self.slack_con[i - n];
                // λ in the slack's scale (the internal λ is l·df/dc; `init` applies df)
                let lam = ws.lambda.as_ref().map(|l| l[row] / self.dc[row]);
                (lam.map(|v| (-v).max(0.0)), lam.map(|v| v.max(0.0)))
            };
            let init = |z: Option<f64>, gap: f64| match z.map(|v| v * self.df) {
                Some(v) if v > 0.0 => v,
                _ if warm => mu / gap.max(f64::MIN_POSITIVE),
                _ => st.bound_mult_init,
            };
            self.zl[i] = if self.has_l[i] {
                init(zli, self.y[i] - self.yl[i])
            } else {
                0.0
            };
            self.zu[i] = if self.has_u[i] {
                init(zui, self.yu[i] - self.y[i])
            } else {
                0.0
            };
        }
        // constraint multipliers
        self.lam.fill(0.0);
        if let Some(l) = &ws.lambda {
            for i in 0..m {
                self.lam[i] = l[i] * self.df / self.dc[i];
            }
        } else if m > 0 {
            let t = Instant::now();
            let zeros = vec![0.0; self.nnz_h];
            let ones = vec![1.0; nt];
            self.kkt.assemble(&zeros, &self.jac, &ones);
            let inertia = self.factor_kkt(0.0, 0.0);
            if inertia.is_correct(nt, m) {
                for i in 0..nt {
                    self.rhs[i] = -(self.grad[i] - self.zl[i] + self.zu[i]);
                }
                self.rhs[nt..].fill(0.0);
                let mut rhs = core::mem::take(&mut self.rhs);
                self.kkt.solve(&mut rhs, st.max_refinement_steps);
                if inf_norm(&rhs[nt..]) <= st.constr_mult_init_max {
                    self.lam.copy_from_slice(&rhs[nt..]);
                }
                self.rhs = rhs;
            }
            self.t_la += t.elapsed();
        }

        let mut dual_buf = vec![0.0; nt];
        let theta0 = Self::theta(&self.c);
        let theta_max = 1e4 * theta0.max(1.0);
        let theta_min = 1e-4 * theta0.max(1.0);
        let mut delta_w_last = 0.0;
        let mut acceptable_count = 0usize;
        let mut iter = 0usize;
        let mut row = IterationLog {
            tag: ' ',
            lg_rg: f64::NEG_INFINITY,
            ..Default::default()
        };
        let mut adaptive = st.barrier == BarrierStrategy::Adaptive;
        let mut best_e = f64::INFINITY;
        let mut no_progress = 0usize;
        loop {
            // --- errors and termination ---
            let (dual, primal, _c0, e0) = self.errors(0.0, &jac_struct, &mut dual_buf);
            row.iter = iter;
            row.objective = f / self.df;
            row.inf_pr = primal;
            row.inf_du = dual;
            row.lg_mu = mu.log10();
            self.log.push(row);
            self.print_row(&row);
            let unscaled_viol = self.unscaled_violation();
            if e0 <= st.tol && unscaled_viol <= st.constr_viol_tol {
                return self.finish(p, SolveStatus::Solved, iter, mu, e0, start, None);
            }
            // an acceptable point is as feasible as a solved one: only the KKT error is looser
            if e0 <= st.acceptable_tol && unscaled_viol <= st.constr_viol_tol {
                acceptable_count += 1;
                if acceptable_count >= st.acceptable_iter {
                    return self.finish(
                        p,
                        SolveStatus::SolvedToAcceptableLevel,
                        iter,
                        mu,
                        e0,
                        start,
                        None,
                    );
                }
            } else {
                acceptable_count = 0;
            }
            // unbounded on the feasible set only: at an infeasible point a plunging
            // objective says nothing about the problem (the iteration goes on)
            if unscaled_viol <= st.constr_viol_tol
                && ((f / self.df) < -1e20 || inf_norm(&self.y[..n]) > st.diverging_iterates_tol)
            {
                return self.finish(p, SolveStatus::Unbounded, iter, mu, e0, start, None);
            }
            if iter >= st.max_iter {
                return self.finish(p, SolveStatus::MaxIterations, iter, mu, e0, start, None);
            }
            if start.elapsed().as_secs_f64() > st.max_wall_time {
                return self.finish(p, SolveStatus::MaxWallTime, iter, mu, e0, start, None);
            }
            // --- barrier update ---
            if adaptive {
                if e0 < 0.999 * best_e {
                    best_e = e0;
                    no_progress = 0;
                } else {
                    no_progress += 1;
                }
                if no_progress >= 5 {
                    adaptive = false; // fall back to monotone mode
                    self.filter.clear();
                } else {
                    let mut sum = 0.0;
                    let mut cnt = 0usize;
                    let mut minp = f64::INFINITY;
                    for i in 0..nt {
                        if self.has_l[i] {
                            let v = (self.y[i] - self.yl[i]) * self.zl[i];
                            sum += v;
                            cnt += 1;
                            minp = minp.min(v);
                        }
                        if self.has_u[i] {
                            let v = (self.yu[i] - self.y[i]) * self.zu[i];
                            sum += v;
                            cnt += 1;
                            minp = minp.min(v);
                        }
                    }
                    if cnt > 0 {
                        let avg = sum / cnt as f64;
                        let xi = (minp / avg).clamp(1e-12, 1.0);
                        let sig = 0.1 * (0.05 * (1.0 - xi) / xi).min(2.0).powi(3);
                        let new_mu = (sig * avg).clamp(st.tol / 10.0, 1e5);
                        if new_mu != mu {
                            mu = new_mu;
                            self.filter.clear();
                        }
                    }
                }
            }
            if !adaptive {
                loop {
                    let (_, _, _, emu) = self.errors(mu, &jac_struct, &mut dual_buf);
                    if emu <= st.barrier_tol_factor * mu && mu > st.tol / 10.0 {
                        let new_mu = (st.tol / 10.0).max(
                            (st.mu_linear_decrease * mu).min(mu.powf(st.mu_superlinear_power)),
                        );
                        mu = new_mu;
                        self.filter.clear();
                        if iter > 0 || mu <= st.tol / 10.0 {
                            break;
                        }
                    } else {
                        break;
                    }
                }
            }
            let tau = st.tau_min.max(1.0 - mu);
            // --- Newton step ---
            if let Eval::Bad(cb, idx) = self.eval_hess(p) {
                return self.fail_evaluation(p, cb, idx, iter, mu, e0, start);
            }
            let t = Instant::now();
            self.assemble_newton();
            let dw = self.factor_with_correction(mu, &mut delta_w_last, st.skip_unperturbed_trial);
            let Some(dw) = dw else {
                self.t_la += t.elapsed();
                return self.finish(p, SolveStatus::NumericalError, iter, mu, e0, start, None);
            };
            let mut gphi = core::mem::take(&mut dual_buf);
            self.barrier_grad(mu, &mut gphi);
            let mut rhs = core::mem::take(&mut self.rhs);
            rhs[..nt].copy_from_slice(&gphi[..nt]);
            self.add_jt_times(&self.lam, &mut rhs[..nt], &jac_struct);
            for i in 0..nt {
                rhs[i] = -rhs[i];
            }
            for i in 0..m {
                rhs[nt + i] = -self.c[i];
            }
            self.dx.copy_from_slice(&rhs);
            let mut dx = core::mem::take(&mut self.dx);
            self.kkt.solve(&mut dx, st.max_refinement_steps);
            self.dx = dx;
            self.t_la += t.elapsed();
            self.compute_dz(mu);
            let alpha_max = self.frac_to_boundary(tau, &self.dx[..nt]);
            let alpha_z = self.frac_to_boundary_z(tau);
            row.d_norm = inf_norm(&self.dx[..nt]);
            row.lg_rg = if dw > 0.0 {
                dw.log10()
            } else {
                f64::NEG_INFINITY
            };
            // --- line search ---
            let theta = Self::theta(&self.c);
            let phi = self.barrier_phi(&self.y, f, mu);
            let mut gphi_d = 0.0;
            for i in 0..nt {
                gphi_d += gphi[i] * self.dx[i];
            }
            dual_buf = gphi;
            // A tiny step is accepted without line search only at a feasible point: at an
            // infeasible one it means the Newton step cannot reduce the violation (e.g. a
            // zero Jacobian row; δ_c turns c into a huge Δλ), which the line search and the
            // restoration phase (local infeasibility) must decide.
            let tiny = unscaled_viol <= st.constr_viol_tol
                && (0..nt)
                    .all(|i| self.dx[i].abs() / (1.0 + self.y[i].abs()) < 10.0 * f64::EPSILON);
            let alpha_min = if gphi_d < 0.0 {
                let a1 = GAMMA_PHI * theta / (-gphi_d);
                if theta <= theta_min {
                    GAMMA_THETA
                        .min(a1)
                        .min(DELTA_SWITCH * theta.powf(S_THETA) / (-gphi_d).powf(S_PHI))
                } else {
                    GAMMA_THETA.min(a1)
                }
            } else {
                GAMMA_THETA
            } * GAMMA_ALPHA;
            let mut alpha = alpha_max;
            let mut ls = 0usize;
            let mut accepted = false;
            let mut f_type = false;
            let mut ft = f;
            let mut last_bad: Option<(Callback, usize)> = None;
            let mut any_finite = false;
            let mut tag = ' ';
            let mut alpha_pr_used = alpha_max;
            if tiny {
                for i in 0..nt {
                    self.yt[i] = self.y[i] + alpha * self.dx[i];
                }
                let yt = std::mem::take(&mut self.yt);
                ft = self.df * self.eval_f(p, &yt);
                let ok = ft.is_finite() && matches!(self.eval_c(p, &yt, true), Eval::Ok);
                self.yt = yt;
                if ok && self.grad_jac_at_trial(p).is_none() {
                    accepted = true;
                    f_type = true;
                }
            }
            while !accepted && alpha >= alpha_min {
                ls += 1;
                for i in 0..nt {
                    self.yt[i] = self.y[i] + alpha * self.dx[i];
                }
                let yt = std::mem::take(&mut self.yt);
                ft = self.df * self.eval_f(p, &yt);
                let ce = if ft.is_finite() {
                    self.eval_c(p, &yt, true)
                } else {
                    Eval::Bad(Callback::Objective, 0)
                };
                self.yt = yt;
                if let Eval::Bad(cb, idx) = ce {
                    last_bad = Some((cb, idx));
                    alpha *= 0.5;
                    continue;
                }
                any_finite = true;
                let theta_t = Self::theta(&self.ct);
                let phi_t = self.barrier_phi(&self.yt, ft, mu);
                let (ok, ftype) = self.check_acceptance(
                    theta, phi, theta_t, phi_t, alpha, gphi_d, theta_min, theta_max,
                );
                if ok {
                    if let Some(bad) = self.grad_jac_at_trial(p) {
                        // acceptable, but the derivatives fail there: cut back
                        last_bad = Some(bad);
                        alpha *= 0.5;
                        continue;
                    }
                    accepted = true;
                    f_type = ftype;
                    alpha_pr_used = alpha;
                    break;
                }
                // second-order correction on the first trial when θ did not decrease
                if alpha == alpha_max && theta_t >= theta && st.max_soc > 0 && m > 0 {
                    let mut theta_old = theta;
                    let mut theta_soc = theta_t;
                    for i in 0..m {
                        self.csoc[i] = alpha * self.c[i] + self.ct[i];
                    }
                    let mut k = 0;
                    while k < st.max_soc && theta_soc <= KAPPA_SOC * theta_old.max(theta_soc) {
                        k += 1;
                        let t = Instant::now();
                        self.dsoc[..nt].copy_from_slice(&rhs[..nt]);
                        for i in 0..m {
                            self.dsoc[nt + i] = -self.csoc[i];
                        }
                        let mut ds = core::mem::take(&mut self.dsoc);
                        self.kkt.solve(&mut ds, st.max_refinement_steps);
                        self.t_la += t.elapsed();
                        let a_soc = self.frac_to_boundary(tau, &ds[..nt]);
                        for i in 0..nt {
                            self.yt[i] = self.y[i] + a_soc * ds[i];
                        }
                        let yt = std::mem::take(&mut self.yt);
                        let fs = self.df * self.eval_f(p, &yt);
                        let ce = if fs.is_finite() {
                            self.eval_c(p, &yt, true)
                        } else {
                            Eval::Bad(Callback::Objective, 0)
                        };
                        self.yt = yt;
                        if matches!(ce, Eval::Bad(..)) {
                            self.dsoc = ds;
                            break;
                        }
                        let th_s = Self::theta(&self.ct);
                        let ph_s = self.barrier_phi(&self.yt, fs, mu);
                        let (ok, ftype) = self.check_acceptance(
                            theta, phi, th_s, ph_s, alpha, gphi_d, theta_min, theta_max,
                        );
                        if ok && self.grad_jac_at_trial(p).is_none() {
                            // the accepted step is the SOC step
                            self.dx[..nt].copy_from_slice(&ds[..nt]);
                            self.dx[nt..].copy_from_slice(&ds[nt..]);
                            self.dsoc = ds;
                            self.compute_dz(mu);
                            accepted = true;
                            f_type = ftype;
                            ft = fs;
                            alpha_pr_used = 1.0;
                            alpha = a_soc;
                            tag = 's';
                            break;
                        }
                        self.dsoc = ds;
                        theta_old = theta_soc;
                        theta_soc = th_s;
                        for i in 0..m {
                            self.csoc[i] = a_soc * self.csoc[i] + self.ct[i];
                        }
                    }
                    if accepted {
                        break;
                    }
                }
                alpha *= 0.5;
            }
            self.rhs = rhs;
            if !accepted {
                if let Some((cb, idx)) = last_bad
                    && !any_finite
                {
                    // every trial step, cut back to α_min, hit a non-finite value
                    return self.fail_evaluation(p, cb, idx, iter, mu, e0, start);
                }
                // --- feasibility restoration ---
                tag = 'r';
                match self.restoration(p, mu, tau, theta_max, start) {
                    RestOutcome::Ok(fnew) => {
                        f = fnew;
                        // reset multipliers
                        for i in 0..nt {
                            if self.has_l[i] {
                                self.zl[i] = self.zl[i]
                                    .min(1e3)
                                    .max(mu / (self.y[i] - self.yl[i]) * 1e-2);
                            }
                            if self.has_u[i] {
                                self.zu[i] = self.zu[i]
                                    .min(1e3)
                                    .max(mu / (self.yu[i] - self.y[i]) * 1e-2);
                            }
                        }
                        self.lam.fill(0.0);
                        if let Eval::Bad(cb, idx) = self.eval_grad_jac(p) {
                            return self.fail_evaluation(p, cb, idx, iter, mu, e0, start);
                        }
                        self.lsq_multipliers();
                        self.filter
                            .push((theta * (1.0 - GAMMA_THETA), phi - GAMMA_PHI * theta));
                        row.alpha_du = 0.0;
                        row.alpha_pr = 0.0;
                        row.ls = ls;
                        row.tag = tag;
                        iter += 1;
                        continue;
                    }
                    RestOutcome::Infeasible => {
                        return self.finish(
                            p,
                            SolveStatus::LocallyInfeasible,
                            iter,
                            mu,
                            e0,
                            start,
                            None,
                        );
                    }
                    RestOutcome::OutOfTime => {
                        return self.finish(p, SolveStatus::MaxWallTime, iter, mu, e0, start, None);
                    }
                    RestOutcome::Failed => {
                        return self.finish(
                            p,
                            SolveStatus::RestorationFailed,
                            iter,
                            mu,
                            e0,
                            start,
                            None,
                        );
                    }
                }
            }
            // --- accept the step ---
            if !f_type {
                self.filter
                    .push((theta * (1.0 - GAMMA_THETA), phi - GAMMA_PHI * theta));
            }
            let alpha_y = if tag == 's' { alpha } else { alpha_pr_used };
            for i in 0..nt {
                self.y[i] += alpha_y * self.dx[i];
            }
            for i in 0..m {
                self.lam[i] += alpha_y * self.dx[nt + i];
            }
            let az = if tag == 's' {
                self.frac_to_boundary_z(tau)
            } else {
                alpha_z
            };
            for i in 0..nt {
                if self.has_l[i] {
                    self.zl[i] += az * self.dzl[i];
                    let s = self.y[i] - self.yl[i];
                    self.zl[i] = self.zl[i]
                        .min(KAPPA_SIGMA * mu / s)
                        .max(mu / (KAPPA_SIGMA * s));
                }
                if self.has_u[i] {
                    self.zu[i] += az * self.dzu[i];
                    let s = self.yu[i] - self.y[i];
                    self.zu[i] = self.zu[i]
                        .min(KAPPA_SIGMA * mu / s)
                        .max(mu / (KAPPA_SIGMA * s));
                }
            }
            f = ft;
            core::mem::swap(&mut self.c, &mut self.ct);
            // (∇f and the Jacobian at the new point were evaluated when it was accepted)
            row.alpha_du = az;
            row.alpha_pr = alpha_y;
            row.ls = ls.max(1);
            row.tag = if tag == ' ' {
                if f_type { 'f' } else { 'h' }
            } else {
                tag
            };
            iter += 1;
        }
    }

    /// Least-squares estimate of λ for the current z (skipped when too large).
    fn lsq_multipliers(&mut self) {
        let (nt, m) = (self.nt, self.m);
        if m == 0 {
            return;
        }
        let t = Instant::now();
        let zeros = vec![0.0; self.nnz_h];
        let ones = vec![1.0; nt];
        self.kkt.assemble(&zeros, &self.jac, &ones);
        if self.factor_kkt(0.0, 0.0).is_correct(nt, m) {
            let mut rhs = core::mem::take(&mut self.rhs);
            for i in 0..nt {
                rhs[i] = -(self.grad[i] - self.zl[i] + self.zu[i]);
            }
            rhs[nt..].fill(0.0);
            self.kkt.solve(&mut rhs, self.settings.max_refinement_steps);
            if inf_norm(&rhs[nt..]) <= self.settings.constr_mult_init_max {
                self.lam.copy_from_slice(&rhs[nt..]);
            }
            self.rhs = rhs;
        }
        self.t_la += t.elapsed();
    }

    #[allow(clippy::too_many_arguments)]
    fn check_acceptance(
        &self,
        theta: f64,
        phi: f64,
        theta_t: f64,
        phi_t: f64,
        alpha: f64,
        gphi_d: f64,
        theta_min: f64,
        theta_max: f64,
    ) -> (bool, bool) {
        if !(theta_t.is_finite() && phi_t.is_finite()) || theta_t > theta_max {
            return (false, false);
        }
        if !self.acceptable_to_filter(theta_t, phi_t) {
            return (false, false);
        }
        let switching = gphi_d < 0.0
            && alpha * (-gphi_d).powf(S_PHI) > DELTA_SWITCH * theta.powf(S_THETA)
            && theta <= theta_min;
        if switching {
            let armijo = phi_t <= phi + ETA_PHI * alpha * gphi_d + 10.0 * f64::EPSILON * phi.abs();
            return (armijo, true);
        }
        let ok = theta_t <= (1.0 - GAMMA_THETA) * theta || phi_t <= phi - GAMMA_PHI * theta;
        (ok, false)
    }

    /// Feasibility restoration: damped Gauss–Newton (Levenberg–Marquardt) steps on
    /// ½‖c(y)‖² + ζ/2 ‖D_R (y − y_R)‖² − μ_R Σ ln(bounds), ζ = √μ, with the proximity
    /// centre y_R moved to each accepted point and μ_R decreased geometrically,
    /// until a point acceptable to the filter with θ ≤ 0.9 θ_R is found. Stagnation
    /// of θ > 0 (relative decrease < 1e-4 over 10 steps, or no descent) is reported
    /// as local infeasibility; running out of `max_restoration_iter` before either is a
    /// failure of the phase, not infeasibility. `max_wall_time` (counted from `start`, the
    /// solve's start) is checked before every step.
    fn restoration<P: Problem + ?Sized>(
        &mut self,
        p: &P,
        mu: f64,
        tau: f64,
        theta_max: f64,
        start: Instant,
    ) -> RestOutcome {
        let (nt, m) = (self.nt, self.m);
        if m == 0 {
            return RestOutcome::Failed;
        }
        let theta_r = Self::theta(&self.c);
        self.yr.copy_from_slice(&self.y);
        let mut mu_r = mu.max(theta_r.min(1.0) * 1e-2).max(1e-9);
        let zeta = mu.sqrt();
        let mut hist: Vec<f64> = Vec::new();
        let zeros = vec![0.0; self.nnz_h];
        for _k in 0..self.settings.max_restoration_iter {
            if start.elapsed().as_secs_f64() > self.settings.max_wall_time {
                return RestOutcome::OutOfTime;
            }
            // Gauss–Newton system: [ζ D_R² + Σ_p, Jᵀ; J, −I]
            for i in 0..nt {
                let dr = 1.0 / self.yr[i].abs().max(1.0);
                let mut s = zeta * dr * dr;
                let mut g = zeta * dr * dr * (self.y[i] - self.yr[i]);
                if self.has_l[i] {
                    let sl = self.y[i] - self.yl[i];
                    s += mu_r / (sl * sl);
                    g -= mu_r / sl;
                }
                if self.has_u[i] {
                    let su = self.yu[i] - self.y[i];
                    s += mu_r / (su * su);
                    g += mu_r / su;
                }
                self.sigma[i] = s;
                self.rhs[i] = -g;
            }
            for i in 0..m {
                self.rhs[nt + i] = -self.c[i];
            }
            let t = Instant::now();
            self.kkt.assemble(&zeros, &self.jac, &self.sigma);
            let inertia = self.factor_kkt(0.0, 1.0);
            if !inertia.is_correct(nt, m) {
                self.t_la += t.elapsed();
                return RestOutcome::Failed;
            }
            let mut d = core::mem::take(&mut self.rhs);
            self.kkt.solve(&mut d, self.settings.max_refinement_steps);
            self.t_la += t.elapsed();
            let alpha_max = self.frac_to_boundary(tau.max(0.99), &d[..nt]);
            // merit: ½‖c‖² (+ proximal and barrier terms)
            let merit = |s: &Self, y: &[f64], c: &[f64]| -> f64 {
                let mut v = 0.5 * c.iter().map(|x| x * x).sum::<f64>();
                for i in 0..nt {
                    let dr = 1.0 / s.yr[i].abs().max(1.0);
                    v += 0.5 * zeta * (dr * (y[i] - s.yr[i])).powi(2);
                    if s.has_l[i] {
                        v -= mu_r * (y[i] - s.yl[i]).ln();
                    }
                    if s.has_u[i] {
                        v -= mu_r * (s.yu[i] - y[i]).ln();
                    }
                }
                v
            };
            let m0 = merit(self, &self.y, &self.c);
            let mut alpha = alpha_max;
            let mut accepted = false;
            let mut ft = 0.0;
            for _ls in 0..40 {
                for i in 0..nt {
                    self.yt[i] = self.y[i] + alpha * d[i];
                }
                let yt = std::mem::take(&mut self.yt);
                ft = self.df * self.eval_f(p, &yt);
                let ce = self.eval_c(p, &yt, true);
                self.yt = yt;
                if ft.is_finite() && matches!(ce, Eval::Ok) {
                    let mt = merit(self, &self.yt, &self.ct);
                    if mt < m0 {
                        accepted = true;
                        break;
                    }
                }
                alpha *= 0.5;
            }
            self.rhs = d;
            if !accepted {
                // stationary for the merit function: check infeasibility
                let th = Self::theta(&self.c);
                return if th > 1e-6 {
                    RestOutcome::Infeasible
                } else {
                    RestOutcome::Failed
                };
            }
            self.y.copy_from_slice(&self.yt);
            // proximal point / Levenberg–Marquardt: re-centre the proximity term
            self.yr.copy_from_slice(&self.y);
            core::mem::swap(&mut self.c, &mut self.ct);
            if let Eval::Bad(..) = self.eval_grad_jac(p) {
                return RestOutcome::Failed;
            }
            let th = Self::theta(&self.c);
            let phi = self.barrier_phi(&self.y, ft, mu);
            if th <= 0.9 * theta_r && th <= theta_max && self.acceptable_to_filter(th, phi) {
                return RestOutcome::Ok(ft);
            }
            hist.push(th);
            let k = hist.len();
            if k >= 10 && th > 1e-6 && hist[k - 10] - th <= 1e-4 * hist[k - 10] {
                return RestOutcome::Infeasible;
            }
            mu_r = (mu_r * 0.2).max(1e-12);
        }
        // out of iterations while θ still decreased (the stagnation test above did not
        // fire): no evidence of infeasibility
        RestOutcome::Failed
    }
}

/// Ipopt-style scientific notation: `1.7014017e+01`.
fn sci(v: f64, digits: usize) -> String {
    let s = format!("{v:.digits$e}");
    match s.split_once('e') {
        Some((m, e)) => {
            let (sign, e) = if let Some(e) = e.strip_prefix('-') {
                ('-', e)
            } else {
                ('+', e)
            };
            format!("{m:>w$}e{sign}{e:0>2}", w = digits + 3)
        }
        None => s,
    }
}

enum RestOutcome {
    Ok(f64),
    Infeasible,
    Failed,
    /// `max_wall_time` ran out during the phase.
    OutOfTime,
}
