//! Derivative checker: central finite differences against the gradient, Jacobian
//! and Hessian a [`Problem`] provides, reporting the worst entries with indices.
//! A user tool — the solver itself uses only the provided exact derivatives.

use crate::{NlpError, Problem};

/// Which derivative an entry belongs to.
///
/// ```
/// use bahn_nlp::check::DerivativeKind;
/// assert_ne!(DerivativeKind::Gradient, DerivativeKind::Hessian);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DerivativeKind {
    /// ∇f (row 0, column = variable).
    Gradient,
    /// ∂g/∂w (row = constraint, column = variable).
    Jacobian,
    /// Lower triangle of ∇²L (row ≥ column).
    Hessian,
}

/// One compared entry.
///
/// ```
/// # use bahn_nlp::check::{DerivativeEntry, DerivativeKind};
/// let e = DerivativeEntry { kind: DerivativeKind::Jacobian, row: 1, col: 2, provided: 1.0, finite_difference: 1.5, error: 0.5, in_structure: true };
/// assert!(e.error > 0.0);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DerivativeEntry {
    /// Derivative.
    pub kind: DerivativeKind,
    /// Row index.
    pub row: usize,
    /// Column index.
    pub col: usize,
    /// Value the problem provides (0 if outside the structure).
    pub provided: f64,
    /// Central finite-difference estimate.
    pub finite_difference: f64,
    /// |provided − fd| / max(1, |fd|).
    pub error: f64,
    /// Whether the entry is in the declared sparsity structure.
    pub in_structure: bool,
}

/// Options for [`check_derivatives`].
///
/// ```
/// let o = bahn_nlp::check::CheckOptions::default();
/// assert_eq!(o.worst, 10);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct CheckOptions {
    /// Relative perturbation (default 1e-6; the step is `h · max(1, |wⱼ|)`).
    pub step: f64,
    /// Entries with `error` above this count as mismatches (default 1e-4).
    pub tol: f64,
    /// Number of worst entries reported (default 10).
    pub worst: usize,
    /// Multipliers for the Hessian check (default all ones), length m.
    pub lambda: Option<Vec<f64>>,
    /// Objective factor σ for the Hessian check (default 1).
    pub sigma: f64,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            step: 1e-6,
            tol: 1e-4,
            worst: 10,
            lambda: None,
            sigma: 1.0,
        }
    }
}

/// Result of [`check_derivatives`].
///
/// ```
/// let r = bahn_nlp::check::DerivativeReport::default();
/// assert!(r.passed());
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DerivativeReport {
    /// The worst entries over all three derivatives, largest error first.
    pub worst: Vec<DerivativeEntry>,
    /// Number of entries above the tolerance.
    pub mismatches: usize,
    /// Number of entries compared.
    pub compared: usize,
}

impl DerivativeReport {
    /// `true` when no entry exceeds the tolerance.
    ///
    /// ```
    /// assert!(bahn_nlp::check::DerivativeReport::default().passed());
    /// ```
    pub fn passed(&self) -> bool {
        self.mismatches == 0
    }
}

/// Compares the provided gradient, Jacobian and Hessian of the Lagrangian with
/// central differences at `w` (dense: 2n objective/constraint/gradient evaluations;
/// meant for checking a problem, not for the hot path). Entries outside the declared
/// structure are compared too (provided value 0), so a missing structure entry shows up.
/// A point, parameter, multiplier or option that is not finite (a step that is not
/// positive, a NaN tolerance) is an [`NlpError::InvalidSetting`] naming it.
///
/// ```
/// use bahn_nlp::{Problem, check::{check_derivatives, CheckOptions}};
/// struct Wrong;
/// impl Problem for Wrong {
///     fn num_variables(&self) -> usize { 2 }
///     fn num_constraints(&self) -> usize { 0 }
///     fn bounds(&self, _: &mut [f64], _: &mut [f64], _: &mut [f64], _: &mut [f64]) {}
///     fn initial_point(&self, w: &mut [f64]) { w.fill(1.0) }
///     fn objective(&self, w: &[f64], _: &[f64]) -> f64 { w[0] * w[1] }
///     fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) { g[0] = w[1]; g[1] = 2.0 * w[0]; } // wrong
///     fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
///     fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
///     fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
///     fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(1, 0)] }
///     fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v[0] = s }
/// }
/// let r = check_derivatives(&Wrong, &[1.0, 3.0], &[], &CheckOptions::default()).unwrap();
/// assert!(!r.passed());
/// let e = r.worst[0];
/// assert_eq!((e.row, e.col), (0, 1)); // ∂f/∂w1 is wrong
/// ```
pub fn check_derivatives<P: Problem + ?Sized>(
    problem: &P,
    w: &[f64],
    params: &[f64],
    options: &CheckOptions,
) -> Result<DerivativeReport, NlpError> {
    let n = problem.num_variables();
    let m = problem.num_constraints();
    if w.len() != n {
        return Err(NlpError::DimensionMismatch {
            what: "check point w",
            expected: n,
            got: w.len(),
        });
    }
    if params.len() != problem.num_parameters() {
        return Err(NlpError::DimensionMismatch {
            what: "parameters",
            expected: problem.num_parameters(),
            got: params.len(),
        });
    }
    // a NaN tolerance would pass every entry (`error > NaN` is false), a zero or NaN step
    // would make every difference quotient NaN
    let bad = |name: &'static str, value: f64, reason: &'static str| {
        Err(NlpError::InvalidSetting {
            name,
            value,
            reason,
        })
    };
    if !(options.step.is_finite() && options.step > 0.0) {
        return bad("check step", options.step, "must be positive and finite");
    }
    if !(options.tol >= 0.0) {
        return bad("check tol", options.tol, "must be non-negative (not NaN)");
    }
    if !options.sigma.is_finite() {
        return bad("check sigma", options.sigma, "must be finite");
    }
    for (name, v) in [("check point w", w), ("parameters", params)] {
        if let Some(&x) = v.iter().find(|x| !x.is_finite()) {
            return bad(name, x, "must be finite");
        }
    }
    if let Some(&x) = options.lambda.iter().flatten().find(|x| !x.is_finite()) {
        return bad("check lambda", x, "must be finite");
    }
    let lambda = match &options.lambda {
        Some(l) if l.len() != m => {
            return Err(NlpError::DimensionMismatch {
                what: "check lambda",
                expected: m,
                got: l.len(),
            });
        }
        Some(l) => l.clone(),
        None => vec![1.0; m],
    };
    let js = problem.jacobian_structure();
    let hs = problem.hessian_structure();
    crate::problem::check_structure("jacobian", &js, m, n)?;
    crate::problem::check_structure("hessian", &hs, n, n)?;
    // provided values, dense
    let mut grad = vec![0.0; n];
    problem.gradient(w, params, &mut grad);
    let mut jv = vec![0.0; js.len()];
    problem.jacobian_values(w, params, &mut jv);
    let mut jac = vec![0.0; m * n];
    let mut jac_in = vec![false; m * n];
    for (k, &(r, c)) in js.iter().enumerate() {
        jac[r * n + c] += jv[k];
        jac_in[r * n + c] = true;
    }
    let mut hv = vec![0.0; hs.len()];
    problem.hessian_values(w, params, options.sigma, &lambda, &mut hv);
    let mut hess = vec![0.0; n * n];
    let mut hess_in = vec![false; n * n];
    for (k, &(r, c)) in hs.iter().enumerate() {
        let (r, c) = if r >= c { (r, c) } else { (c, r) };
        hess[r * n + c] += hv[k];
        hess_in[r * n + c] = true;
    }
    let mut entries = vec![];
    let mut push = |kind, row, col, provided: f64, fd: f64, in_structure| {
        let error = (provided - fd).abs() / fd.abs().max(1.0);
        entries.push(DerivativeEntry {
            kind,
            row,
            col,
            provided,
            finite_difference: fd,
            error: if error.is_nan() { f64::INFINITY } else { error },
            in_structure,
        });
    };
    let mut wp = w.to_vec();
    let mut gp = vec![0.0; m];
    let mut gm = vec![0.0; m];
    let mut grad_p = vec![0.0; n];
    let mut grad_m = vec![0.0; n];
    let mut jp = vec![0.0; js.len()];
    let lagr_grad = |wv: &[f64], gout: &mut [f64], jbuf: &mut [f64]| {
        problem.gradient(wv, params, gout);
        for v in gout.iter_mut() {
            *v *= options.sigma;
        }
        problem.jacobian_values(wv, params, jbuf);
        for (k, &(r, c)) in js.iter().enumerate() {
            gout[c] += lambda[r] * jbuf[k];
        }
    };
    for j in 0..n {
        let h = options.step * w[j].abs().max(1.0);
        wp[j] = w[j] + h;
        let fp = problem.objective(&wp, params);
        problem.constraints(&wp, params, &mut gp);
        lagr_grad(&wp, &mut grad_p, &mut jp);
        wp[j] = w[j] - h;
        let fm = problem.objective(&wp, params);
        problem.constraints(&wp, params, &mut gm);
        lagr_grad(&wp, &mut grad_m, &mut jp);
        wp[j] = w[j];
        push(
            DerivativeKind::Gradient,
            0,
            j,
            grad[j],
            (fp - fm) / (2.0 * h),
            true,
        );
        for i in 0..m {
            push(
                DerivativeKind::Jacobian,
                i,
                j,
                jac[i * n + j],
                (gp[i] - gm[i]) / (2.0 * h),
                jac_in[i * n + j],
            );
        }
        for i in j..n {
            push(
                DerivativeKind::Hessian,
                i,
                j,
                hess[i * n + j],
                (grad_p[i] - grad_m[i]) / (2.0 * h),
                hess_in[i * n + j],
            );
        }
    }
    let compared = entries.len();
    let mismatches = entries.iter().filter(|e| e.error > options.tol).count();
    entries.sort_by(|a, b| b.error.total_cmp(&a.error));
    entries.truncate(options.worst);
    Ok(DerivativeReport {
        worst: entries,
        mismatches,
        compared,
    })
}
