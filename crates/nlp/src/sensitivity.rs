//! Parametric sensitivities and fast admissible re-solves (thesis Section 2.1.3).
//!
//! After one exact solve of `min f(w, p) s.t. w_l ≤ w ≤ w_u, g_l ≤ g(w, p) ≤ g_u`
//! at `p_nom`, a [`Sensitivity`] identifies the active set, factors the KKT matrix
//! of the active constraints once and approximates the solution at `p_pert`:
//!
//! * [`Sensitivity::first_order`] — the tangential predictor (2.1.11)–(2.1.12)
//!   `ŵ = w* + (dw*/dp) Δp`, `λ̂ₐ = λₐ* + (dλₐ*/dp) Δp` (inactive multipliers 0) with
//!   the nominal active set fixed. This is what sIpopt computes; it is kept as the
//!   baseline and is *not* admissible in general (see [`Approximation::max_violation`]).
//! * [`Sensitivity::directional`] — (2.1.17)–(2.1.19): the predictor followed
//!   piecewise along `Δp`; at each boundary of the admissible range the blocking
//!   constraint is added to (or the multiplier that reaches zero is dropped from)
//!   the active set, the sensitivities are recomputed on the same factorization
//!   pattern and the path continues. It works on linearized constraints, so it is
//!   exact for QPs with parametric right-hand sides and first-order accurate
//!   otherwise. At a vertex (as many independent active rows as variables, the
//!   structure of minimum-time plans) a blocking row is spanned by the active ones and
//!   enters in exchange for the row the dual ratio test picks, and a multiplier that
//!   reaches zero opens an edge: with positive curvature along it the row just leaves,
//!   without (a linear objective) the path moves along the edge, at the same parameter,
//!   to the next vertex (a primal pivot, as in a parametric LP). The exchange's bordered
//!   matrix is factored with 2 × 2 pivots where neither of its two columns can go first.
//! * [`Sensitivity::qp`] — (2.1.24)–(2.1.26): the quadratic model with the
//!   Hessian of the Lagrangian and the linearized constraints at the nominal
//!   solution (with the parametric terms), solved with clarabel; exact for QPs
//!   with parametric right-hand sides whatever the active-set changes,
//!   second-order accurate otherwise. Only for a convex model (the Hessian
//!   positive semidefinite on the null space of the equality rows, checked once
//!   with a dense eigenvalue computation), else
//!   [`SensitivityError::QpNotConvex`] with the offending eigenvalue; an
//!   infeasible model is [`ApproximationStatus::QpInfeasible`], never a success.
//! * [`Sensitivity::iterative`] — Algorithm 1: Newton iterations on the KKT
//!   conditions of the nominal active set at `p_pert`, re-evaluating `f`, `g` and
//!   their derivatives; this is Newton's method on the residual ρ(w, λ, p) of
//!   (2.1.23) restricted to the fixed active set (the min-function of an active
//!   inequality is `−g`, of an inactive one `λ`).
//! * [`Sensitivity::iterative_plus`] — Algorithm 2: the same iteration, but the
//!   active set is updated at every iterate from the constraint *functions*
//!   (violated inequalities are added) and the multipliers (active inequalities
//!   whose multiplier has the wrong sign are dropped). Added rows that make the
//!   active Jacobian rank deficient (LICQ) are removed again, in priority order;
//!   a removed row that stays violated and whose gradient is parallel to an active
//!   row's swaps in for that twin instead (see
//!   [`SensitivitySettings::dependent_tol`]), and one that the active rows span exactly
//!   (a vertex, as on minimum-time plans or linear rows) enters in exchange for the row
//!   whose multiplier the dual ratio test zeroes first (at most 1e-10 of its gradient's
//!   norm outside their span); at a vertex the rows that bind enter at once by such
//!   exchanges, and a row that leaves onto an edge without curvature is replaced by the
//!   row that blocks along the edge. Where it starts is [`IterativeStart`]: from a
//!   vertex (whose admissible range is tiny and whose active set changes at every
//!   breakpoint) at the end of the directional path, whose error iterative+ then corrects
//!   with quadratic models at the iterate solved by the same path (sequential quadratic
//!   programming steps); elsewhere from the first-order estimate, and from the path only
//!   when that fails. The result is certified: [`ApproximationStatus::Converged`] only when the
//!   KKT residual is below tolerance *and* every constraint holds within
//!   [`SensitivitySettings::feasibility_tol`]; never an inadmissible success.
//!   Both iterative schemes end with a second-order check ([`SecondOrder`]); with
//!   [`SensitivitySettings::exact_second_order_check`] a KKT point that fails it is
//!   [`ApproximationStatus::NotAMinimum`], not a success. A point or multiplier that
//!   is not finite is never a success ([`ApproximationStatus::NonFiniteResult`]).
//!   Their Newton-type steps use the nominal Hessian and the nominal
//!   factorization (kept from [`Sensitivity::new`]); an active-set change of a
//!   few rows borders a held factorization (a Schur complement: one back-solve
//!   per changed row, see [`SensitivitySettings::max_low_rank_rows`]), a larger
//!   one costs one refactorization with the Jacobian at the iterate (of a matrix of
//!   only the active rows when few rows are active, which first defers added rows
//!   nearly spanned by the others, see [`SensitivitySettings::licq_tol`]); the linear
//!   solves are not refined (convergence is decided on the nonlinear residual).
//!   Steps between two changes of that matrix are good-Broyden corrections of
//!   it (see [`SensitivitySettings::broyden_memory`]). A step after which the KKT
//!   residual (of the active set updated there) exceeds 100 times the residual before
//!   it is halved, from the iterate and active set it started from, up to four
//!   times (one evaluation each, no factorization, counted in
//!   [`Approximation::backtracks`]; a step out of the functions' domain is halved
//!   the same way): from a far first-order
//!   estimate a full step that adds rows can overshoot into a region where many
//!   more rows are violated and the iteration never recovers (on a TX90L
//!   minimum-energy plan, target offsets of ±1 and ±3 cm per axis at T = 1.5 and
//!   2 s: 19 instead of 14 of 24 re-plans converge).
//! * [`Sensitivity::admissible_ranges`] — (2.1.13)–(2.1.16): per parameter, the
//!   interval in which the active set of the first-order estimate does not change,
//!   with the constraint or multiplier that limits each end.
//!
//! # Rows
//! Constraint rows `0..m` are the problem's constraints; after them come one row
//! per variable with a finite bound (`w_j` with bounds `[w_l, w_u]`). A row's
//! multiplier ν follows `L = f + Σ νᵣ cᵣ`: for constraint rows ν = λ, for a bound
//! row ν = z_u − z_l (the solver's convention `L = f + λᵀg − z_lᵀ(w − w_l) −
//! z_uᵀ(w_u − w)`). ν ≥ 0 at an upper bound, ν ≤ 0 at a lower bound.
//!
//! # Active-set rule
//! A row is active at its upper bound when `u − c ≤ active_tol · (1 + |u|)`
//! (at its lower bound likewise; within both, a band narrower than the
//! tolerance, at the side its multiplier's sign gives), and always when `l = u`
//! (equality). A row that carries a large share of the stationarity — `|ν| g`
//! more than 1 % of the largest row's, `g = max(1, ‖∇c‖∞)` at the nominal point — is
//! judged by its slack scaled to a unit gradient instead: `u − c ≤ active_tol ·
//! (g + |u|)`. Every multiplier tolerance below (weak activity, the signs of the
//! certificate and of the estimates, the drops of iterative+) applies to a row's
//! multiplier times its g, the multiplier of the row scaled to a unit gradient,
//! whatever its share: a constraint multiplied by 1e8 has multipliers 1e8 times
//! smaller, and a wrong sign of −1e-9 went unseen (a review found first order,
//! iterative and iterative+ reporting such a point as a success). An interior-point solution leaves an active row a slack of about
//! μ/ν, and a constraint multiplied by a factor k has k times that slack (its
//! multiplier is ν/k), so the absolute rule alone called an active constraint
//! written in other units inactive and dropped its multiplier (measured: the
//! thesis example with g1 multiplied by 1e4 … 1e8). Rows with small shares keep
//! the absolute rule (see `SCALED_SLACK_SHARE` in the source for the case that
//! decided it). An active
//! inequality row with `|ν| ≤ multiplier_tol · (1 + ‖ν‖∞)` is *weakly active*:
//! strict complementarity fails there, it is kept in the active set and reported
//! in [`ActiveSetReport::weakly_active`]. An interior-point solution of a
//! degenerate problem leaves such a row with slack and multiplier both of order
//! √μ; a row with a slack within `√active_tol` by the rule above and
//! `|ν| ≤ √multiplier_tol · (1 + ‖ν‖∞)` is therefore reported as weakly active
//! too (its state follows the slack rule above). iterative+ resolves either
//! choice at `p_pert`.
//!
//! # Existence of sensitivities
//! The KKT matrix `[H Jₐᵀ; Jₐ 0]` is factorized with LDLᵀ (the crate's
//! [`KktSystem`], one symbolic analysis for every active set) and its inertia
//! checked: `(n, |a| + inactive, 0)` holds exactly when LICQ holds and the reduced
//! Hessian is positive definite (the second-order sufficient condition, SOSC). A
//! singular matrix is re-factorized with a large primal shift to tell a rank
//! deficient active Jacobian (LICQ fails) from a singular reduced Hessian.
//! When LICQ fails, or the factorization is too inaccurate to tell
//! ([`SensitivityError::InaccurateInertia`], a nearly singular matrix), the
//! active inequality rows whose gradients the others span are taken out of the
//! active set ([`SensitivitySettings::dependent_tol`], reported in
//! [`ActiveSetReport::dependent`]) and the matrix is factored again; the errors
//! remain for what this does not cure.
//! Active bound rows get an extra primal diagonal ρ (exactly compensated in
//! their multiplier), which keeps the pivots of fixed variables non-zero. The
//! LDLᵀ does not pivot; when a zero pivot remains (a variable with a zero Hessian
//! diagonal eliminated before its constraint rows, e.g. a final state fixed by an
//! equality), the matrix is factored with a primal shift `δ = 1e-8 ρ` and every
//! solve is refined against the unshifted matrix (static pivoting plus iterative
//! refinement), so the sensitivities stay exact.
//!
//! ```
//! use bahn_nlp::sensitivity::{Sensitivity, SensitivitySettings};
//! use bahn_nlp::{Problem, Settings, Solver, NlpError};
//! // Thesis example (2.1.28): min (w0 + 1)² + (w1 − 2)²  s.t. −w0 + p ≤ 0, 2 w0 + w1 − 6 ≤ 0
//! struct T;
//! impl Problem for T {
//!     fn num_variables(&self) -> usize { 2 }
//!     fn num_constraints(&self) -> usize { 2 }
//!     fn num_parameters(&self) -> usize { 1 }
//!     fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
//!         wl.fill(f64::NEG_INFINITY); wu.fill(f64::INFINITY); gl.fill(f64::NEG_INFINITY); gu.fill(0.0);
//!     }
//!     fn initial_point(&self, w: &mut [f64]) { w.fill(0.0) }
//!     fn objective(&self, w: &[f64], _: &[f64]) -> f64 { (w[0] + 1.0).powi(2) + (w[1] - 2.0).powi(2) }
//!     fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) { g[0] = 2.0 * (w[0] + 1.0); g[1] = 2.0 * (w[1] - 2.0) }
//!     fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) { g[0] = -w[0] + p[0]; g[1] = 2.0 * w[0] + w[1] - 6.0 }
//!     fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0), (1, 0), (1, 1)] }
//!     fn jacobian_values(&self, _: &[f64], _: &[f64], v: &mut [f64]) { v.copy_from_slice(&[-1.0, 2.0, 1.0]) }
//!     fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0), (1, 1)] }
//!     fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v.fill(2.0 * s) }
//!     fn objective_parameter_gradient(&self, _: &[f64], _: &[f64], o: &mut [f64]) -> Result<(), NlpError> { o[0] = 0.0; Ok(()) }
//!     fn constraint_parameter_jacobian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> { Ok(vec![(0, 0)]) }
//!     fn constraint_parameter_jacobian_values(&self, _: &[f64], _: &[f64], v: &mut [f64]) -> Result<(), NlpError> { v[0] = 1.0; Ok(()) }
//!     fn lagrangian_mixed_hessian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> { Ok(vec![]) }
//!     fn lagrangian_mixed_hessian_values(&self, _: &[f64], _: &[f64], _: f64, _: &[f64], _: &mut [f64]) -> Result<(), NlpError> { Ok(()) }
//! }
//! let mut solver = Solver::new(&T, Settings::default()).unwrap();
//! solver.set_parameters(&[1.0]).unwrap();
//! let nominal = solver.solve(&T);
//! let mut s = Sensitivity::new(&T, &[1.0], &nominal, SensitivitySettings::default()).unwrap();
//! assert!((s.dw_dp(0)[0] - 1.0).abs() < 1e-9 && s.dw_dp(0)[1].abs() < 1e-9);
//! let mut a = s.new_approximation();
//! s.first_order(&T, &[2.5], &mut a).unwrap();
//! assert!(!a.admissible); // (2.5, 2) violates g2
//! s.iterative_plus(&T, &[2.5], &mut a).unwrap();
//! assert!(a.is_success() && a.admissible);
//! assert!((a.w[0] - 2.5).abs() < 1e-9 && (a.w[1] - 1.0).abs() < 1e-9);
//! assert!((a.lambda[0] - 11.0).abs() < 1e-8 && (a.lambda[1] - 2.0).abs() < 1e-8);
//! ```

use crate::kkt::{KktBackend, KktSystem};
use crate::{NlpError, Problem, SolveResult, SolveStatus};

mod qp;
pub use qp::QP_MAX_VARIABLES;

/// Hard errors of the sensitivity layer.
///
/// ```
/// use bahn_nlp::sensitivity::SensitivityError;
/// let e = SensitivityError::LicqViolated { rows: vec![1, 3] };
/// assert!(e.to_string().contains("[1, 3]"));
/// ```
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SensitivityError {
    /// A problem-level error, e.g. a missing parametric derivative.
    #[error(transparent)]
    Nlp(#[from] NlpError),
    /// The nominal result is not a successful solve.
    #[error("the nominal solve did not succeed (status {status:?}); sensitivities need a solution")]
    NotASolution {
        /// The status of the nominal solve.
        status: SolveStatus,
    },
    /// The nominal result is not a KKT point of the problem at `p_nom` (e.g. it was solved
    /// at other parameters, or is a result of another problem of the same size): the
    /// stationarity `‖∇f + Jᵀν‖∞` or the bound violation, both relative to the size of
    /// the terms they compare (see [`NOMINAL_KKT_TOL`]), exceeds the tolerance.
    #[error(
        "the nominal result is not a KKT point at p_nom: relative stationarity {stationarity:e}, relative violation {violation:e} (tolerance {NOMINAL_KKT_TOL:e})"
    )]
    NotAKktPoint {
        /// `‖∇f + Jᵀν‖∞ / (1 + max(‖∇f‖∞, max_j Σ_r |J_rj ν_r|))`.
        stationarity: f64,
        /// Largest bound violation of a row over `1 + |bound|`.
        violation: f64,
    },
    /// A slice has the wrong length.
    #[error("dimension mismatch in {what}: expected {expected}, got {got}")]
    DimensionMismatch {
        /// What has the wrong size.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A non-finite input or derivative value.
    #[error("{what} entry {index} is not finite ({value})")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
        /// First offending entry.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The gradients of the active rows are linearly dependent at the nominal
    /// solution: the sensitivities do not exist. `rows` are the active rows
    /// (constraint indices `< m`, bound rows `m + k`).
    #[error(
        "LICQ violated at the nominal solution: active rows {rows:?} have linearly dependent gradients"
    )]
    LicqViolated {
        /// The active rows.
        rows: Vec<usize>,
    },
    /// The reduced Hessian is not positive definite on the null space of the
    /// active Jacobian (SOSC fails): the sensitivities do not exist.
    #[error(
        "second-order sufficient condition violated: the reduced Hessian has {negative} negative and {zero} zero eigenvalue(s)"
    )]
    SoscViolated {
        /// Negative eigenvalues of the reduced Hessian.
        negative: usize,
        /// Zero eigenvalues (singular reduced Hessian).
        zero: usize,
    },
    /// The KKT matrix of the active set at the nominal solution factored with more positive
    /// pivots than there are variables. Exact arithmetic excludes that (with independent
    /// active rows the matrix has at most `n` positive eigenvalues, and dependent rows were
    /// ruled out by the shifted factorization), so the factorization — which does not pivot
    /// — lost its accuracy: nearly dependent active rows, or rows much larger than others.
    /// Whether SOSC holds cannot be told; the sensitivities are not computed.
    #[error(
        "the KKT matrix at the nominal solution factored with inertia ({positive}, {negative}, {zero}) where a minimum with independent active rows has ({variables}, {rows}, 0): more positive pivots than variables, impossible in exact arithmetic — the factorization is too inaccurate here (nearly dependent or badly scaled active rows), so neither SOSC nor the sensitivities can be established"
    )]
    InaccurateInertia {
        /// Positive pivots found.
        positive: usize,
        /// Negative pivots found.
        negative: usize,
        /// Zero pivots found.
        zero: usize,
        /// Number of variables `n` (the positive pivots of a minimum).
        variables: usize,
        /// Rows of the factored matrix (the negative pivots of a minimum).
        rows: usize,
    },
    /// The QP model of [`Sensitivity::qp`] is not convex: the Hessian of the
    /// Lagrangian is not positive semidefinite on the null space of the
    /// equality rows. `eigenvalue` is the smallest eigenvalue of
    /// `H + ρ A_eᵀ A_e` at the largest ρ tried (it tends to the smallest
    /// eigenvalue of the reduced Hessian).
    #[error(
        "the QP model is not convex: the Hessian of the Lagrangian has the eigenvalue {eigenvalue:e} on the null space of the equality constraints"
    )]
    QpNotConvex {
        /// The offending (negative) eigenvalue.
        eigenvalue: f64,
    },
    /// The QP convexity check is dense: refused for more than `limit` variables.
    #[error(
        "the QP approximation's dense convexity check is limited to {limit} variables, the problem has {n}"
    )]
    QpTooLarge {
        /// Number of variables.
        n: usize,
        /// [`QP_MAX_VARIABLES`].
        limit: usize,
    },
    /// The QP model could not be set up: clarabel rejected its data, or the
    /// convexity check could not be made (its eigenvalues did not converge, or the
    /// matrix `H + ρ A_eᵀ A_e` has non-finite entries: equality rows whose gradients
    /// are tiny against the Hessian make ρ overflow). A property of the method on this
    /// problem, not of the caller's input: [`Sensitivity::approximate`] goes on with
    /// the next method.
    #[error("QP approximation: {reason}")]
    QpSetup {
        /// clarabel's message.
        reason: String,
    },
    /// A setting out of range.
    #[error("invalid sensitivity setting {name} = {value}: {reason}")]
    InvalidSetting {
        /// Setting name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
}

/// The tolerance of [`Sensitivity::new`]'s check that the nominal result is a KKT point at
/// `p_nom` ([`SensitivityError::NotAKktPoint`]): loose enough for any solve the solver reports
/// as a success, tight enough to catch a result of other parameters.
///
/// ```
/// assert!(bahn_nlp::sensitivity::NOMINAL_KKT_TOL < 1e-3);
/// ```
pub const NOMINAL_KKT_TOL: f64 = 1e-4;

/// Settings of the sensitivity layer, with defaults.
///
/// ```
/// let s = bahn_nlp::sensitivity::SensitivitySettings::default();
/// assert!(s.validate().is_ok());
/// let bad = bahn_nlp::sensitivity::SensitivitySettings { max_iter: 0, ..s };
/// assert!(bad.validate().is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensitivitySettings {
    /// A row is active when its slack is `≤ active_tol · (1 + |bound|)`, or
    /// `≤ active_tol · (g + |bound|)` with `g = max(1, ‖∇c‖∞)` at the nominal point for
    /// a row that carries a large share of the stationarity (default 1e-6; see the
    /// module's active-set rule).
    pub active_tol: f64,
    /// Relative multiplier threshold for weak activity and for dropping rows with
    /// a wrong-sign multiplier (default 1e-8), applied to the multiplier times
    /// `g = max(1, ‖∇c‖∞)` at the nominal point (see the module documentation).
    pub multiplier_tol: f64,
    /// Admissibility: every row within `feasibility_tol · (1 + |bound|)` of its
    /// bounds (default 1e-8, the interior-point solver's bound relaxation).
    pub feasibility_tol: f64,
    /// Active-set updates of iterative+: of the violated rows one step adds, the most
    /// violated enters (unless its gradient is linearly dependent on the active
    /// rows', the LICQ handling); each further one is deferred to a later step when
    /// the part of its gradient that the rows before it do not span, measured in the
    /// metric of the Newton-type matrix, is below this fraction of the whole (its
    /// pivot in the bordered matrix against its diagonal, a Gram–Schmidt step;
    /// default 1e-2, an angle of about 0.1 rad). Nearly dependent rows entering
    /// together pin the solution through a nearly singular matrix: on the SCARA4
    /// minimum-energy re-plan from a refined plan, three motor-torque rows at check
    /// points 1–2 ms apart (fractions 2e-5 and 2e-4) gave a first step of 1.1 rad, and
    /// iterative+ failed at 16 of 20 offsets Δx ∈ [0.70, 0.90] m; with the deferral it
    /// converges at all of them. A row deferred at two consecutive steps that is still
    /// violated enters at the next one (the most violated such row per step).
    pub licq_tol: f64,
    /// Nominal active rows whose gradients the other active rows span: when the
    /// nominal KKT matrix fails its inertia check because the active gradients are
    /// (nearly) linearly dependent ([`SensitivityError::LicqViolated`], or
    /// [`SensitivityError::InaccurateInertia`] from a nearly singular matrix), an
    /// active inequality row is taken out of the nominal active set (reported in
    /// [`ActiveSetReport::dependent`]) when the part of its gradient that the rows
    /// before it do not span is at most this fraction of the gradient (Euclidean,
    /// equality rows first, then by decreasing share `|ν| ‖∇c‖` of the stationarity);
    /// its multiplier is carried over to the kept rows (refused, and the error stands,
    /// when a kept multiplier would change sign or the point would become less
    /// stationary than `kkt_tol` allows). The sensitivities are then those of the
    /// reduced active set (exact where the removed rows stay dependent, e.g. duplicated
    /// rows), and the iterative schemes add a removed row back when it is violated; a
    /// removed row that should replace its kept twin (the same gradient at the nominal
    /// point but another curvature, binding after the perturbation) swaps in for it in
    /// iterative+ (the twin leaves, its multiplier carried over), as does any row deferred
    /// and still violated whose nominal gradient is parallel to an active row's to within
    /// this fraction. Default
    /// 1e-6: refined robot plans put check points so close around a torque peak that
    /// the middle row of three is their interpolation (fractions 7e-9 … 5e-8 on a TX90L
    /// minimum-energy plan, against 1e-3 … 0.3 for the others). 0: never (the error as
    /// it is, and no swaps).
    pub dependent_tol: f64,
    /// Convergence of the iterative schemes: KKT residual ∞-norm (default 1e-8, the
    /// interior-point solver's `tol`). At this tolerance the iterative+ re-plans of the
    /// benchmarks are at least as close to a tight exact solve as the warm-started
    /// interior-point solve at its default tolerance (the benchmark's `|w − w_ref|`: 1.1e-7
    /// against 9.3e-6 and 2.3e-5 on the pendulum, 4.2e-9 against 5.3e-9 on the SCARA4 plan).
    pub kkt_tol: f64,
    /// Newton iterations of the iterative schemes (default 25).
    pub max_iter: usize,
    /// Active-set changes allowed in iterative+ before it reports cycling (default 50): in
    /// the Newton-type steps from the first-order estimate, and four times as many in the
    /// corrector steps from the directional homotopy (whose paths are bounded by
    /// `max_pieces`).
    pub max_active_set_changes: usize,
    /// Pieces of a directional homotopy path (default 200: the SCARA4 motor-torque
    /// minimum-time plan, a vertex, crosses 57 and 68 vertices from Δx = 0.80 m to 0.78
    /// and 0.76 m, the pendulum OCP 17 breakpoints).
    pub max_pieces: usize,
    /// Iterative refinement steps per KKT solve (default 2).
    pub max_refinement: usize,
    /// Dense KKT backend up to this dimension `n + rows`, sparse above (default 40).
    pub dense_threshold: usize,
    /// Iterative schemes: Newton-type steps on the KKT matrix at the nominal
    /// solution (no Hessian evaluations; active-set changes bordered or
    /// refactorized, see `max_low_rank_rows`), switching to exact Newton when
    /// the residual does not halve (default `true`); `false`: exact Newton from
    /// the start.
    pub frozen_matrix: bool,
    /// Active-set changes of the frozen-matrix iteration handled by bordering
    /// a held factorization (the nominal one, or the working one of the same
    /// call) instead of a numeric refactorization, up to this many border
    /// columns (one per changed row, two for a dropped bound row; default 8;
    /// 0: always refactorize). The bordered matrix is exact (a Schur
    /// complement, with its inertia checked from the small dense border
    /// block); it costs one back-solve per column, all new columns and the
    /// step's right-hand side in one multi-column solve, where a
    /// refactorization costs several back-solves on the benchmarked problems.
    /// Bordering the nominal factorization keeps the nominal Jacobian in the
    /// unchanged rows, which may cost a Newton-type step more.
    pub max_low_rank_rows: usize,
    /// Frozen-matrix steps of the iterative schemes between two changes of the
    /// Newton-type matrix are corrected by good-Broyden (secant) updates of its
    /// inverse, up to this many stored steps (default 8; 0: plain frozen-matrix
    /// steps). The frozen matrix holds the nominal Hessian, so plain steps
    /// converge linearly; the secant updates make the convergence superlinear
    /// (Dennis–Moré) at one dot product and one update of a vector of length
    /// `n + rows` per stored step, without Hessian evaluations.
    pub broyden_memory: usize,
    /// Numeric factorizations one call of an iterative scheme may make (default 8; the
    /// retries with a primal shift count): past it the call stops with
    /// [`ApproximationStatus::FactorizationLimit`], so that a failing re-plan hands over
    /// to the next method of [`Sensitivity::approximate`] early. The benchmarked
    /// successful re-plans need 0–2; on degenerate minimum-time plans, where dropped rows
    /// leave directions without curvature and the LICQ handling re-adds rows one
    /// factorization at a time, failing calls took up to 45 factorize steps (81 ms on the
    /// SCARA4 plan), now 4–8 (4–14 ms). It bounds the Newton-type steps from the
    /// first-order estimate; a directional homotopy path (the start and the corrector of
    /// iterative+ from the path, see [`IterativeStart`]) may make `max_factorizations` and
    /// two per piece more (an exchange or a pivot and the next piece's matrix).
    pub max_factorizations: usize,
    /// Second-order check of the iterative schemes with the Hessian at the
    /// returned point (one Hessian evaluation and factorization more; default
    /// `false`: the inertia of the last Newton-type matrix, see [`SecondOrder`]).
    /// A converged point that fails it is [`ApproximationStatus::NotAMinimum`] (a
    /// saddle point or maximum on its active set), one whose Hessian is not finite
    /// [`ApproximationStatus::EvaluationError`]: neither is a success.
    pub exact_second_order_check: bool,
    /// Where iterative+ starts (default [`IterativeStart::Auto`]).
    pub iterative_start: IterativeStart,
    /// Initial barrier parameter of [`Sensitivity::exact_warm`] (default 1e-4: 9–10
    /// iterations on the benchmarked re-plans, against 12–15 from the cold `mu_init` 0.1
    /// and 8–12 at 1e-5 … 1e-6).
    pub exact_warm_mu: f64,
}

/// The starting point of iterative+ ([`SensitivitySettings::iterative_start`]).
///
/// ```
/// use bahn_nlp::sensitivity::{IterativeStart, SensitivitySettings};
/// let s = SensitivitySettings { iterative_start: IterativeStart::Directional, ..Default::default() };
/// assert_ne!(s.iterative_start, SensitivitySettings::default().iterative_start);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IterativeStart {
    /// The first-order estimate with the nominal active set (Algorithm 2 as published).
    FirstOrder,
    /// The end of the directional homotopy ([`Sensitivity::directional`]) with its
    /// active set, or the first-order estimate when the path does not reach `p_pert`.
    /// Each piece costs a bordered solve or a factorization, so this pays where the
    /// active set changes many times over the perturbation: at a vertex.
    Directional,
    /// `Directional` when the nominal solution is a vertex (as many active rows as
    /// variables, independent: the minimum-time plans with motor-torque limits, whose
    /// admissible range is about a millimetre and whose perturbed active sets differ in
    /// many rows); else `FirstOrder`, and when that call fails, again from the end of the
    /// directional homotopy (the failed result stands when the path does not reach
    /// `p_pert`).
    Auto,
}

impl Default for SensitivitySettings {
    fn default() -> Self {
        SensitivitySettings {
            active_tol: 1e-6,
            multiplier_tol: 1e-8,
            feasibility_tol: 1e-8,
            licq_tol: 1e-2,
            dependent_tol: 1e-6,
            kkt_tol: 1e-8,
            max_iter: 25,
            max_active_set_changes: 50,
            max_pieces: 200,
            max_refinement: 2,
            dense_threshold: 40,
            frozen_matrix: true,
            max_low_rank_rows: 8,
            broyden_memory: 8,
            max_factorizations: 8,
            exact_second_order_check: false,
            iterative_start: IterativeStart::Auto,
            exact_warm_mu: 1e-4,
        }
    }
}

impl SensitivitySettings {
    /// Checks the ranges (positive finite tolerances, non-zero iteration limits).
    ///
    /// ```
    /// let s = bahn_nlp::sensitivity::SensitivitySettings { kkt_tol: -1.0, ..Default::default() };
    /// assert!(s.validate().unwrap_err().to_string().contains("kkt_tol"));
    /// let s = bahn_nlp::sensitivity::SensitivitySettings { exact_warm_mu: 0.0, ..Default::default() };
    /// assert!(s.validate().unwrap_err().to_string().contains("exact_warm_mu"));
    /// ```
    pub fn validate(&self) -> Result<(), SensitivityError> {
        for (name, v) in [
            ("active_tol", self.active_tol),
            ("multiplier_tol", self.multiplier_tol),
            ("feasibility_tol", self.feasibility_tol),
            ("licq_tol", self.licq_tol),
            ("kkt_tol", self.kkt_tol),
            ("exact_warm_mu", self.exact_warm_mu),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SensitivityError::InvalidSetting {
                    name,
                    value: v,
                    reason: "must be positive and finite",
                });
            }
        }
        if !(self.dependent_tol.is_finite() && (0.0..1.0).contains(&self.dependent_tol)) {
            return Err(SensitivityError::InvalidSetting {
                name: "dependent_tol",
                value: self.dependent_tol,
                reason: "must be in [0, 1)",
            });
        }
        for (name, v) in [
            ("max_iter", self.max_iter),
            ("max_active_set_changes", self.max_active_set_changes),
            ("max_pieces", self.max_pieces),
            ("max_factorizations", self.max_factorizations),
        ] {
            if v == 0 {
                return Err(SensitivityError::InvalidSetting {
                    name,
                    value: 0.0,
                    reason: "must be at least 1",
                });
            }
        }
        Ok(())
    }
}

/// State of one row in an active set.
///
/// ```
/// use bahn_nlp::sensitivity::RowState;
/// assert!(RowState::Upper.is_active() && !RowState::Inactive.is_active());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RowState {
    /// Not in the active set (multiplier 0).
    Inactive,
    /// Active at its lower bound (multiplier ≤ 0).
    Lower,
    /// Active at its upper bound (multiplier ≥ 0).
    Upper,
    /// Equality row (always active).
    Equality,
}

impl RowState {
    /// `true` unless [`RowState::Inactive`].
    ///
    /// ```
    /// assert!(bahn_nlp::sensitivity::RowState::Equality.is_active());
    /// ```
    pub fn is_active(self) -> bool {
        self != RowState::Inactive
    }
}

/// The active set identified at the nominal solution.
///
/// ```
/// let r = bahn_nlp::sensitivity::ActiveSetReport::default();
/// assert!(r.strict_complementarity && r.dependent.is_empty());
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct ActiveSetReport {
    /// State of every row (constraints `0..m`, then bound rows).
    pub rows: Vec<RowState>,
    /// Variable of each bound row (`rows[m + k]` bounds `w[bound_variables[k]]`).
    pub bound_variables: Vec<usize>,
    /// Active inequality rows with a (numerically) zero multiplier.
    pub weakly_active: Vec<usize>,
    /// `true` when no active inequality is weakly active.
    pub strict_complementarity: bool,
    /// Inertia check of the active KKT matrix passed (LICQ and SOSC hold); `false`
    /// when it passed only after taking out [`ActiveSetReport::dependent`] rows.
    pub licq_and_sosc: bool,
    /// Active rows taken out of the nominal active set because their gradients are
    /// linearly dependent on the other active rows' (see
    /// [`SensitivitySettings::dependent_tol`]); their state in `rows` is `Inactive`.
    pub dependent: Vec<usize>,
}

impl Default for ActiveSetReport {
    fn default() -> Self {
        ActiveSetReport {
            rows: vec![],
            bound_variables: vec![],
            weakly_active: vec![],
            strict_complementarity: true,
            licq_and_sosc: true,
            dependent: vec![],
        }
    }
}

/// Which method produced an [`Approximation`].
///
/// ```
/// use bahn_nlp::sensitivity::Method;
/// assert_ne!(Method::FirstOrder, Method::IterativePlus);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Tangential predictor with the nominal active set (sIpopt-like baseline).
    FirstOrder,
    /// Piecewise (homotopy) directional sensitivities.
    Directional,
    /// The QP approximation (2.1.24)–(2.1.26), solved with clarabel.
    Qp,
    /// Algorithm 1: Newton with the nominal active set.
    Iterative,
    /// Algorithm 2: Newton with active-set updates.
    IterativePlus,
    /// A warm-started exact solve (fallback of [`Sensitivity::approximate`]).
    ExactWarm,
}

/// Outcome of an approximation (apart from hard errors).
///
/// ```
/// use bahn_nlp::sensitivity::ApproximationStatus;
/// assert_ne!(ApproximationStatus::Converged, ApproximationStatus::MaxIterations);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ApproximationStatus {
    /// An estimate without iterations (first-order, directional): see `admissible`.
    Estimate,
    /// A first-order or directional estimate whose multipliers of the active rows do not
    /// all have the sign of an optimum (beyond `multiplier_tol`): `p_pert` lies outside
    /// the admissible range of that active set, so the point may be feasible but it does
    /// not approximate the optimum. Never a success.
    EstimateWrongActiveSet,
    /// An iterative scheme converged: KKT residual ≤ `kkt_tol`, and for
    /// iterative+ every row admissible with consistent multiplier signs. With
    /// [`SensitivitySettings::exact_second_order_check`] the exact check passed too
    /// (else [`ApproximationStatus::NotAMinimum`]).
    Converged,
    /// An iterative scheme converged to an admissible KKT point with consistent
    /// multiplier signs, but the exact second-order check
    /// ([`SensitivitySettings::exact_second_order_check`]) found the KKT matrix of its
    /// active set with the wrong inertia ([`SecondOrder::NotPositiveDefinite`] with
    /// `exact: true`): the reduced Hessian of the Lagrangian at the point is not
    /// positive definite (a saddle point or a maximum on the active set), or the active
    /// rows are dependent there. Not a certified local minimum, never a success.
    NotAMinimum,
    /// The iterative scheme converged for its (fixed) active set, but the point
    /// violates a constraint outside it or has a wrong-sign multiplier.
    ConvergedWrongActiveSet,
    /// Iteration limit reached.
    MaxIterations,
    /// Too many active-set changes (cycling) or homotopy pieces.
    ActiveSetLimit,
    /// The KKT matrix of the current active set is singular or has the wrong inertia.
    SingularKkt,
    /// An iterative scheme needed more numeric factorizations than
    /// [`SensitivitySettings::max_factorizations`].
    FactorizationLimit,
    /// A callback returned non-finite values (also the Hessian of the exact
    /// second-order check: the check could not be made).
    EvaluationError,
    /// The method produced a non-finite primal point or multiplier (an overflow,
    /// e.g. a large `Δp` against large sensitivities, `∞ − ∞` in the first-order
    /// estimate). Never a success.
    NonFiniteResult,
    /// The exact fallback solve failed.
    ExactSolveFailed,
    /// clarabel found the linearized constraints of the QP model infeasible.
    QpInfeasible,
    /// clarabel did not solve the QP model (iteration limit, numerical error,
    /// dual infeasibility).
    QpFailed,
    /// [`Sensitivity::approximate`] ran no method: every entry of its order was
    /// skipped (an empty order, [`Method::ExactWarm`] without a solver, a QP model
    /// that is not convex or too large). The buffer holds no result.
    NotAttempted,
}

/// The second-order check at the end of the iterative schemes: the inertia of
/// the KKT matrix `[H Jₐᵀ; Jₐ 0]` of the final active set is `(n, rows, 0)`
/// exactly when the reduced Hessian on the null space of the final active rows
/// is positive definite (with LICQ). By default the matrix of the last
/// Newton-type step is used (free: it was factored, or bordered with the
/// inertia of its border checked, anyway; its Hessian is the nominal one, or
/// the one at the previous iterate); with
/// [`SensitivitySettings::exact_second_order_check`] the Hessian of the
/// Lagrangian is evaluated at the returned point and the matrix refactored
/// (one Hessian evaluation and one factorization more).
///
/// ```
/// use bahn_nlp::sensitivity::SecondOrder;
/// assert_ne!(SecondOrder::NotChecked, SecondOrder::PositiveDefinite { exact: true });
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SecondOrder {
    /// Not checked: not an iterative scheme, or not converged.
    NotChecked,
    /// The reduced Hessian is positive definite (a strict local minimum when
    /// `exact`).
    PositiveDefinite {
        /// The Hessian at the returned point was used.
        exact: bool,
    },
    /// The KKT matrix has the wrong inertia: the reduced Hessian is not positive
    /// definite (or the final active rows are dependent).
    NotPositiveDefinite {
        /// The Hessian at the returned point was used.
        exact: bool,
    },
}

/// An approximate solution at `p_pert`, with its certificate. Buffers are
/// allocated once ([`Sensitivity::new_approximation`]) and reused.
///
/// ```
/// let a = bahn_nlp::sensitivity::Approximation::new(2, 1);
/// assert_eq!(a.w.len(), 2);
/// assert!(!a.is_success());
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Approximation {
    /// Method that produced it.
    pub method: Method,
    /// Outcome.
    pub status: ApproximationStatus,
    /// Primal point.
    pub w: Vec<f64>,
    /// Constraint multipliers.
    pub lambda: Vec<f64>,
    /// Lower-bound multipliers (≥ 0).
    pub z_lower: Vec<f64>,
    /// Upper-bound multipliers (≥ 0).
    pub z_upper: Vec<f64>,
    /// g(w, p_pert), evaluated with the constraint functions.
    pub constraint_values: Vec<f64>,
    /// Largest violation of a variable or constraint bound at `w`.
    pub max_violation: f64,
    /// Row (constraint `< m`, bound row `m + k`) with the largest violation.
    pub worst_row: Option<usize>,
    /// Every row within `feasibility_tol · (1 + |bound|)` of its bounds: the
    /// point satisfies every constraint.
    pub admissible: bool,
    /// ∞-norm of ∇f + Jᵀλ − z_l + z_u at `(w, p_pert)` (∞ when a term is not
    /// finite).
    pub stationarity: f64,
    /// Newton iterations (or homotopy pieces for the directional method): the steps
    /// taken; a step halved by the backtracking of the iterative schemes counts once, its
    /// halvings are in [`Approximation::backtracks`].
    pub iterations: usize,
    /// Halvings of a step by the backtracking of the iterative schemes (a step after which
    /// the KKT residual grew more than a hundredfold, or that left the functions' domain);
    /// each costs an evaluation of the functions and no factorization. 0 for the other
    /// methods.
    pub backtracks: usize,
    /// Active-set changes made (for iterative+ started from the directional homotopy,
    /// those of the path included).
    pub active_set_changes: usize,
    /// Pieces of the directional homotopy: of [`Sensitivity::directional`], or the path
    /// iterative+ started from ([`IterativeStart`]); 0 when it started from the
    /// first-order estimate, and for the other methods.
    pub homotopy_pieces: usize,
    /// Rows removed from the active set because their gradients were linearly
    /// dependent on the others (LICQ handling of iterative+).
    pub licq_removed: usize,
    /// KKT factorizations done by this call (0 when the nominal one was reused).
    pub factorizations: usize,
    /// KKT back-solves done by this call (including refinement).
    pub solves: usize,
    /// Second-order check of the iterative schemes (see [`SecondOrder`]).
    pub second_order: SecondOrder,
    /// Set by [`Sensitivity::approximate`]: the last method of its order that could
    /// not run on this problem and was skipped, with the reason
    /// ([`SensitivityError::QpNotConvex`], [`SensitivityError::QpTooLarge`],
    /// [`SensitivityError::QpSetup`]); `None` when no method was skipped for such a
    /// reason. The other fields describe the last method that ran.
    pub skipped: Option<(Method, SensitivityError)>,
}

impl Approximation {
    /// Empty buffers for `n` variables and `m` constraints.
    ///
    /// ```
    /// let a = bahn_nlp::sensitivity::Approximation::new(3, 0);
    /// assert_eq!(a.z_lower.len(), 3);
    /// ```
    pub fn new(n: usize, m: usize) -> Self {
        Approximation {
            method: Method::FirstOrder,
            status: ApproximationStatus::Estimate,
            w: vec![0.0; n],
            lambda: vec![0.0; m],
            z_lower: vec![0.0; n],
            z_upper: vec![0.0; n],
            constraint_values: vec![0.0; m],
            max_violation: f64::INFINITY,
            worst_row: None,
            admissible: false,
            stationarity: f64::INFINITY,
            iterations: 0,
            backtracks: 0,
            active_set_changes: 0,
            homotopy_pieces: 0,
            licq_removed: 0,
            factorizations: 0,
            solves: 0,
            second_order: SecondOrder::NotChecked,
            skipped: None,
        }
    }

    /// `true` when the point is admissible, the method ended normally
    /// ([`ApproximationStatus::Estimate`] or [`ApproximationStatus::Converged`]) and
    /// no second-order check failed ([`SecondOrder::NotPositiveDefinite`]). An
    /// inadmissible point is never a success, nor a KKT point that is not a
    /// certified minimum ([`ApproximationStatus::NotAMinimum`]).
    ///
    /// ```
    /// let mut a = bahn_nlp::sensitivity::Approximation::new(1, 0);
    /// a.status = bahn_nlp::sensitivity::ApproximationStatus::Converged;
    /// assert!(!a.is_success()); // not admissible
    /// a.admissible = true;
    /// assert!(a.is_success());
    /// a.status = bahn_nlp::sensitivity::ApproximationStatus::NotAMinimum;
    /// assert!(!a.is_success()); // a KKT point, but not a certified minimum
    /// ```
    pub fn is_success(&self) -> bool {
        self.admissible
            && matches!(
                self.status,
                ApproximationStatus::Estimate | ApproximationStatus::Converged
            )
            && !matches!(self.second_order, SecondOrder::NotPositiveDefinite { .. })
    }
}

impl Approximation {
    /// This approximation as the result of a solve of `problem` at `p` (the `p_pert` it was
    /// computed for), for code that continues from a solve: a warm start
    /// ([`WarmStart::from_result`](crate::WarmStart::from_result)), or bahn-ocp's
    /// refinement, which adds check points and re-solves warm from the multipliers instead
    /// of solving the perturbed problem again. `Some` only for a certified KKT point: a
    /// success ([`Approximation::is_success`]) of an iterative scheme or the exact fallback
    /// ([`ApproximationStatus::Converged`]); its status is then
    /// [`SolveStatus::Solved`]. `None` for an estimate (first
    /// order, directional, QP: admissible, but not stationary to a tolerance) or a failure —
    /// solve from the estimate's point instead. The residuals are the certificate's: primal
    /// infeasibility `max_violation`, dual infeasibility `stationarity`, and the largest
    /// slack × multiplier product over the bounded rows and variables (`kkt_error` the
    /// largest of the three); `mu` is 0 (complementarity holds exactly on the active set),
    /// the timings are zero, and the objective is evaluated.
    ///
    /// ```
    /// # include!("sensitivity/doc_thesis.rs");
    /// # fn main() {
    /// use bahn_nlp::{SolveStatus, WarmStart};
    /// let (t, mut solver, mut s) = nominal();
    /// let mut a = s.new_approximation();
    /// s.iterative_plus(&t, &[2.5], &mut a).unwrap();
    /// let r = a.to_solve_result(&t, &[2.5]).unwrap();
    /// assert_eq!(r.status, SolveStatus::Solved);
    /// assert!((r.objective - 13.25).abs() < 1e-9); // (2.5 + 1)² + (1 − 2)²
    /// // a solve warm-started from it at p = 2.5 has nothing left to do
    /// solver.set_parameters(&[2.5]).unwrap();
    /// let again = solver.solve_warm(&t, &WarmStart::from_result(&r, Some(1e-9))).unwrap();
    /// assert!(again.status.is_success() && (again.w[1] - 1.0).abs() < 1e-7);
    /// // the first-order estimate is no KKT point there
    /// s.first_order(&t, &[2.5], &mut a).unwrap();
    /// assert!(a.to_solve_result(&t, &[2.5]).is_none());
    /// # }
    /// ```
    pub fn to_solve_result<P: Problem + ?Sized>(
        &self,
        problem: &P,
        p: &[f64],
    ) -> Option<SolveResult> {
        let (n, m) = (problem.num_variables(), problem.num_constraints());
        let sizes_ok = self.w.len() == n
            && self.lambda.len() == m
            && self.z_lower.len() == n
            && self.z_upper.len() == n
            && self.constraint_values.len() == m
            && p.len() == problem.num_parameters();
        if !(sizes_ok && self.is_success() && self.status == ApproximationStatus::Converged) {
            return None;
        }
        let objective = problem.objective(&self.w, p);
        if !objective.is_finite() {
            return None;
        }
        let (mut wl, mut wu, mut gl, mut gu) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; m], vec![0.0; m]);
        problem.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
        // |slack · multiplier| of every finite bound (a constraint row's multiplier by its side)
        let product = |slack: f64, mult: f64| {
            if slack.is_finite() {
                (slack * mult).abs()
            } else {
                0.0
            }
        };
        let mut complementarity = 0.0_f64;
        for j in 0..n {
            complementarity = complementarity
                .max(product(self.w[j] - wl[j], self.z_lower[j]))
                .max(product(wu[j] - self.w[j], self.z_upper[j]));
        }
        for r in 0..m {
            let (g, l) = (self.constraint_values[r], self.lambda[r]);
            if gl[r] != gu[r] {
                complementarity = complementarity
                    .max(product(g - gl[r], l.min(0.0)))
                    .max(product(gu[r] - g, l.max(0.0)));
            }
        }
        let residuals = crate::Residuals {
            primal_infeasibility: self.max_violation,
            dual_infeasibility: self.stationarity,
            complementarity,
            kkt_error: self
                .max_violation
                .max(self.stationarity)
                .max(complementarity),
        };
        Some(SolveResult {
            status: SolveStatus::Solved,
            w: self.w.clone(),
            lambda: self.lambda.clone(),
            z_lower: self.z_lower.clone(),
            z_upper: self.z_upper.clone(),
            objective,
            constraint_values: self.constraint_values.clone(),
            iterations: self.iterations,
            residuals,
            mu: 0.0,
            timings: crate::Timings::default(),
            factorizations: self.factorizations,
            failure: None,
        })
    }
}

/// One end of an admissible parameter range and what limits it.
///
/// ```
/// use bahn_nlp::sensitivity::RangeLimit;
/// assert_ne!(RangeLimit::Unbounded, RangeLimit::MultiplierZero { row: 0 });
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RangeLimit {
    /// No row limits this end.
    Unbounded,
    /// An inactive row (constraint `< m`, bound row `m + k`) reaches its bound.
    BecomesActive {
        /// The row.
        row: usize,
        /// `true`: the upper bound, `false`: the lower bound.
        upper: bool,
    },
    /// The multiplier of an active inequality row reaches zero.
    MultiplierZero {
        /// The row.
        row: usize,
    },
}

/// Admissible range (2.1.13)–(2.1.16) of one parameter, the others at nominal.
///
/// ```
/// use bahn_nlp::sensitivity::{AdmissibleRange, RangeLimit};
/// let r = AdmissibleRange { parameter: 0, lower: -1.0, upper: 2.0,
///     lower_limit: RangeLimit::MultiplierZero { row: 0 },
///     upper_limit: RangeLimit::BecomesActive { row: 1, upper: true } };
/// assert!(r.upper > r.lower);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdmissibleRange {
    /// Parameter index.
    pub parameter: usize,
    /// Smallest parameter value with the nominal active set.
    pub lower: f64,
    /// Largest parameter value with the nominal active set.
    pub upper: f64,
    /// What limits `lower`.
    pub lower_limit: RangeLimit,
    /// What limits `upper`.
    pub upper_limit: RangeLimit,
}

/// Sensitivities at a nominal solution and the approximation methods. See the
/// [module documentation](self).
///
/// ```
/// # use bahn_nlp::sensitivity::{Sensitivity, SensitivitySettings};
/// # use bahn_nlp::{Problem, Settings, Solver};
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
/// // P has no parametric derivatives: a clear error.
/// let r = Solver::new(&P, Settings::default()).unwrap().solve(&P);
/// let e = Sensitivity::new(&P, &[0.0], &r, SensitivitySettings::default()).unwrap_err();
/// assert!(e.to_string().contains("∂g/∂p"));
/// ```
#[derive(Debug)]
pub struct Sensitivity {
    settings: SensitivitySettings,
    n: usize,
    m: usize,
    np: usize,
    lo: Vec<f64>,
    up: Vec<f64>,
    bvar: Vec<usize>,
    nnz_j: usize,
    jstruct: Vec<(usize, usize)>,
    hstruct: Vec<(usize, usize)>,
    dgdp_struct: Vec<(usize, usize)>,
    mixed_struct: Vec<(usize, usize)>,
    /// Jacobian entries by constraint row: `jrow_ent[jrow_ptr[r]..jrow_ptr[r + 1]]`.
    jrow_ptr: Vec<usize>,
    jrow_ent: Vec<usize>,
    /// The nominal factorization ([`NOMINAL`], kept) and the working one ([`WORK`]).
    fac: [Factor; 2],
    /// The factorization the solves use.
    cur: usize,
    /// Active-set changes relative to `fac[border.base]` (iterative schemes).
    border: Border,
    // nominal data
    p0: Vec<f64>,
    w0: Vec<f64>,
    nu0: Vec<f64>,
    c0: Vec<f64>,
    state0: Vec<RowState>,
    jv0: Vec<f64>,
    hv0: Vec<f64>,
    dgdp0: Vec<f64>,
    mixed0: Vec<f64>,
    dw: Vec<f64>,
    dnu: Vec<f64>,
    report: ActiveSetReport,
    // workspace
    w: Vec<f64>,
    nu: Vec<f64>,
    c: Vec<f64>,
    grad: Vec<f64>,
    jv: Vec<f64>,
    hv: Vec<f64>,
    pdiag: Vec<f64>,
    rhs: Vec<f64>,
    state: Vec<RowState>,
    added: Vec<usize>,
    /// iterative+: the rows this step dropped, with their state and multiplier before.
    dropped: Vec<(usize, RowState, f64)>,
    /// Scratch row list of `exchange_surplus_added`.
    surplus: Vec<usize>,
    /// The directions of a homotopy path (`path_run`): of the stationarity (length n)
    /// and of the row values (all rows).
    path_s: Vec<f64>,
    path_r: Vec<f64>,
    /// The path's matrices hold the Hessian and Jacobian at the iterate (`hv`, `jv`): the
    /// nominal factorization is not used, and `frozen_matrix` keeps `hv`.
    matrix_at_iterate: bool,
    /// Scratch of the LICQ handling of iterative+.
    licq: LicqScratch,
    /// iterative+: the step at which each row was last deferred by the active-set update
    /// (see [`SensitivitySettings::licq_tol`]; `usize::MAX`: not in this call), the
    /// number of consecutive steps it was deferred at until then, and the running step.
    deferred_at: Vec<usize>,
    deferred_runs: Vec<usize>,
    /// iterative+: per row, whether it swapped in for a twin during this call
    /// (`swap_dependent_added`; its border columns are pivoted after the drops).
    swapped_in: Vec<bool>,
    /// Per row, the factor its multiplier is multiplied by before every multiplier
    /// tolerance: `max(1, ‖∇c‖∞)` at the nominal point (1 for bound rows; see the
    /// module's active-set rule).
    nu_scale: Vec<f64>,
    /// Whether any `nu_scale` is not 1 (else the multiplier tolerances take the
    /// multipliers as they are, without the products).
    any_scaled: bool,
    /// iterative+: rows deferred during this call (`record_deferral`); no twin can
    /// swap in before the first.
    deferrals: usize,
    step: usize,
    dp: Vec<f64>,
    dc: Vec<f64>,
    r0: Vec<f64>,
    kx: Vec<f64>,
    corr: Vec<f64>,
    rho: f64,
    /// Good-Broyden memory of the iterative schemes: the steps `s_0 … s_{k−1}` taken
    /// with the current Newton-type matrix (column after column, length `n + rows`),
    /// their squared norms, and `k`.
    secant_steps: Vec<f64>,
    secant_norm2: Vec<f64>,
    secant_k: usize,
    /// The iterative schemes' last step for backtracking: the iterate it started from
    /// (`w`, `ν`, active set) and the step `(Δw, Δν)` (length `n + rows`).
    back_w: Vec<f64>,
    back_nu: Vec<f64>,
    back_state: Vec<RowState>,
    back_step: Vec<f64>,
    /// Factorizations allowed in the running call (`usize::MAX` outside the iterative
    /// schemes), and whether a factorization was refused for it.
    factor_budget: usize,
    budget_hit: bool,
    n_factor: usize,
    n_solve: usize,
    /// The QP model (built and checked on the first [`Sensitivity::qp`] call).
    qp: Option<Result<qp::QpModel, SensitivityError>>,
    /// Stationarity and violation of the current (w, ν, c, jv, grad), when the
    /// iterative schemes computed them already (reused by the certificate).
    cached_stat: Option<f64>,
    cached_viol: Option<(f64, Option<usize>, bool)>,
    /// The problem forms `Jᵀν` without its Jacobian
    /// ([`Problem::jacobian_transpose_product`]): the iterative schemes then evaluate the
    /// Jacobian only for the steps that need its entries.
    transpose_product: bool,
    /// The working factorization holds only its active rows ([`Compact`], rebuilt for
    /// every new active set, or taken from [`Sensitivity::work_pool`]) instead of every row: when the nominal active rows are at
    /// most a quarter of all rows (robot plans with many check points), where the full
    /// pattern's factorization costs far more than the symbolic analysis of the small one.
    compact_work: bool,
    /// Compact working matrices built for earlier active sets (at most [`WORK_POOL`], the
    /// most recent last), reused when an active set returns: no symbolic analysis, no
    /// allocation.
    work_pool: Vec<(KktSystem, Compact)>,
}

/// Index of the nominal factorization in `Sensitivity::fac` (made in
/// [`Sensitivity::new`], never overwritten).
const NOMINAL: usize = 0;
/// Index of the working factorization (other active sets, exact Newton).
const WORK: usize = 1;

/// A factored KKT matrix `[H + D_ρ Jₐᵀ; Jₐ −I_inactive]` of one active pattern.
#[derive(Debug)]
struct Factor {
    kkt: KktSystem,
    /// Primal shift of the factorization (static pivoting), 0 when none.
    delta_w: f64,
    /// Rows active in the factored matrix.
    active: Vec<bool>,
    /// The factorization has the correct inertia and may be used: always for
    /// the nominal one; for the working one only within the call that made it
    /// with the frozen (nominal) Hessian.
    valid: bool,
    /// `Some`: the matrix holds only the rows active in `active` (the nominal
    /// factorization: its active set never changes), the inactive ones are solved
    /// outside it (multiplier step minus the right-hand side). `None`: every row,
    /// a pattern for any active set.
    compact: Option<Compact>,
}

/// The rows of a [`Factor`] that holds only its active rows.
#[derive(Debug)]
struct Compact {
    /// Row (of all rows) of each row of the factored matrix.
    rows: Vec<usize>,
    /// Index in the Jacobian values (bound rows included) of each Jacobian entry of
    /// the factored matrix, and those values.
    entries: Vec<usize>,
    jv: Vec<f64>,
    /// Columns of the factored dimension (the border's capacity plus one).
    x: Vec<f64>,
}

impl Compact {
    /// Column `slot` of `x` ← the factored rows of the full-length `full`.
    fn gather(&mut self, full: &[f64], n: usize, slot: usize) {
        let dc = n + self.rows.len();
        let xc = &mut self.x[slot * dc..(slot + 1) * dc];
        xc[..n].copy_from_slice(&full[..n]);
        for (k, &r) in self.rows.iter().enumerate() {
            xc[n + k] = full[n + r];
        }
    }

    /// The full-length `full` ← column `slot` of `x`, the other rows inactive
    /// (`−1` on the diagonal: minus their right-hand side).
    fn scatter(&self, full: &mut [f64], n: usize, slot: usize) {
        let dc = n + self.rows.len();
        let xc = &self.x[slot * dc..(slot + 1) * dc];
        for v in &mut full[n..] {
            *v = -*v;
        }
        full[..n].copy_from_slice(&xc[..n]);
        for (k, &r) in self.rows.iter().enumerate() {
            full[n + r] = xc[n + k];
        }
    }
}

impl Factor {
    /// Assembles the matrix from the Hessian values `hv`, the Jacobian values `jv` of all
    /// rows (bound rows included) and the primal diagonal `pdiag` (a compact matrix
    /// takes the entries of its rows).
    fn assemble(&mut self, hv: &[f64], jv: &[f64], pdiag: &[f64]) {
        match &mut self.compact {
            None => self.kkt.assemble(hv, jv, pdiag),
            Some(c) => {
                for (v, &e) in c.jv.iter_mut().zip(&c.entries) {
                    *v = jv[e];
                }
                self.kkt.assemble(hv, &c.jv, pdiag);
            }
        }
    }

    /// Rows of the factored matrix (all `rows`, or the compact ones).
    fn factored_rows(&self, rows: usize) -> usize {
        self.compact.as_ref().map_or(rows, |c| c.rows.len())
    }

    /// Full-length `x` ← K⁻¹ x, unrefined; `false` without a usable factorization.
    fn solve_unrefined(&mut self, x: &mut [f64], n: usize) -> bool {
        self.solve_unrefined_columns(x, n, 1)
    }

    /// [`Factor::solve_unrefined`] for `ncols` full-length columns of `x`.
    fn solve_unrefined_columns(&mut self, x: &mut [f64], n: usize, ncols: usize) -> bool {
        let Factor { kkt, compact, .. } = self;
        match compact {
            None => kkt.solve_unrefined_columns(x, ncols),
            Some(c) => {
                let (dim, dc) = (x.len() / ncols.max(1), n + c.rows.len());
                for k in 0..ncols {
                    c.gather(&x[k * dim..(k + 1) * dim], n, k);
                }
                if !kkt.solve_unrefined_columns(&mut c.x[..ncols * dc], ncols) {
                    return false;
                }
                for k in 0..ncols {
                    c.scatter(&mut x[k * dim..(k + 1) * dim], n, k);
                }
                true
            }
        }
    }
}

/// The curvature `dᵀHd` of the Hessian (`structure`, lower-triangle `values`) along `d`,
/// less `1e-10 · max(1, ‖H‖max) · ‖d‖²`: positive when the edge `d` has curvature beyond
/// rounding.
fn edge_curvature(structure: &[(usize, usize)], values: &[f64], d: &[f64]) -> f64 {
    let (mut curv, mut hmax) = (0.0, 0.0_f64);
    for (&(r, c), &h) in structure.iter().zip(values) {
        hmax = hmax.max(h.abs());
        curv += if r == c {
            h * d[r] * d[r]
        } else {
            2.0 * h * d[r] * d[c]
        };
    }
    let dd: f64 = d.iter().map(|x| x * x).sum();
    curv - 1e-10 * hmax.max(1.0) * dd
}

/// The outcome of `Sensitivity::vertex_primal_pivot`.
enum Pivot {
    /// This row entered.
    Done(usize),
    /// The edge has curvature: the drop stands (curvature checked first).
    NotNeeded,
    /// No matrix or no blocking row: the drop stands.
    Failed,
}

/// Where `Sensitivity::newton` starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Start {
    /// The first-order estimate.
    FirstOrder,
    /// The end of the directional homotopy (the first-order estimate when the path does
    /// not reach `p_pert`).
    Path,
    /// The end of the directional homotopy, after a call from the first-order estimate
    /// failed ([`IterativeStart::Auto`]); when the path does not reach `p_pert`, the
    /// failed call's result stands.
    PathAfterFailure,
}

/// The outcome of one step of the path corrector (`Sensitivity::path_step`).
enum PathStep {
    /// The next step follows.
    Continue,
    /// The call ends with this status, the functions evaluated at the point.
    Done(ApproximationStatus),
    /// The call ends with this status after a path moved the point (not evaluated there).
    Stopped(ApproximationStatus),
}

/// What a border column of [`Border`] does to the base matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum BorderKind {
    /// An inactive row of the base becomes active: the column is the row's
    /// gradient, its unknown the row's multiplier step.
    Add,
    /// An active row of the base becomes inactive: the column `e_{n+r}` fixes
    /// the row's multiplier step to 0, its unknown absorbs the row's equation.
    Drop,
    /// A dropped bound row's primal diagonal ρ is removed: column `e_j`,
    /// diagonal `1/ρ`.
    Rho,
}

/// iterative+: a violated row deferred at this many consecutive steps (nearly
/// dependent on the active rows, see [`SensitivitySettings::licq_tol`]) enters at the
/// next one without the deferral test (the most violated such row; one per step). 1
/// let a row the active rows nearly span enter too early on the SCARA4 re-plan (18 of
/// 21 offsets), 2 and more converge at all 21; without this rule a row that stays
/// violated was deferred until the iteration limit.
const DEFERRALS_BEFORE_ENTRY: usize = 2;

/// iterative+: a row's gradient counts as spanned exactly by the active rows' (a vertex, or
/// linear rows: [`Sensitivity::exchange_dependent_added`]) when the part outside their span
/// is at most this fraction of its norm. Rows that are only nearly spanned, as check points
/// close together on refined robot plans are (7e-9 … 5e-8), must stay above it.
const EXACT_DEPENDENCE: f64 = 1e-10;

/// The border's pivot of an added row is rounding noise, its gradient spanned by the base's
/// active rows, when it is below this fraction of `‖∇c‖²/ρ` (ρ = 1 + the nominal Hessian's
/// largest entry), the size of the pivot of a row at a right angle to them in a Hessian of
/// that size. A lone column's pivot is its own diagonal, which the relative tests cannot
/// judge. The pivot of a row whose gradient lies a fraction δ outside the span is about
/// δ²‖∇c‖²/ρ, so rows independent to δ below 1e-4 are deferred too; the row that enters
/// overdue by the deferral rule ([`DEFERRALS_BEFORE_ENTRY`]) is exempt. Without the
/// exemption (a review found) such a row, independent to δ = 3e-6 … 5e-5 and nearly
/// parallel to an active one, was deferred at every step until `MaxIterations`; a floor
/// of 1e-12 instead, the square of the default `dependent_tol`, lost two perturbations of
/// hs118 (vertex solutions, `FactorizationLimit`).
const PIVOT_FLOOR: f64 = 1e-8;

/// Backtracking of the iterative schemes: a step after which the KKT residual exceeds this
/// multiple of the residual before it is halved (on the TX90L re-plans of the module
/// documentation: 19 of 24 converge with 100 or 1000, 18 with 10 or 3, whose extra
/// backtracks also slow down re-plans that converge anyway; 14 without backtracking).
const BACKTRACK_GROWTH: f64 = 100.0;

/// Halvings of one step at most.
const MAX_BACKTRACKS: usize = 4;

/// Compact working matrices kept for earlier active sets ([`Sensitivity::work_pool`]): a
/// re-plan that meets an active set one of the last calls built a matrix for reuses it
/// instead of a new symbolic analysis (which allocates).
const WORK_POOL: usize = 8;

/// Bound on the dense Gram–Schmidt work (rows × variables × basis size, in multiply-adds)
/// of the removal of dependent nominal active rows ([`SensitivitySettings::dependent_tol`]):
/// about a second at most; larger problems keep their LICQ error.
///
/// ```
/// // a 2000-variable plan with 1000 active rows stays within it (1000 · 2000 · 1000)
/// assert!(2e9 <= bahn_nlp::sensitivity::DEPENDENT_ROWS_MAX_WORK);
/// ```
pub const DEPENDENT_ROWS_MAX_WORK: f64 = 2e9;

/// The backtracking of the iterative schemes: the fraction of the last step taken, the
/// halvings of that step and of the whole call.
struct Backtracking {
    alpha: f64,
    this_step: usize,
    total: usize,
}

impl Backtracking {
    fn new() -> Self {
        Backtracking {
            alpha: 1.0,
            this_step: 0,
            total: 0,
        }
    }

    /// Halves the step once more; `false` (nothing changed) after [`MAX_BACKTRACKS`]
    /// halvings of this step.
    fn halve(&mut self) -> bool {
        if self.this_step >= MAX_BACKTRACKS {
            return false;
        }
        self.this_step += 1;
        self.total += 1;
        self.alpha *= 0.5;
        true
    }

    /// The step is taken: the next one starts in full.
    fn accept(&mut self) {
        self.alpha = 1.0;
        self.this_step = 0;
    }
}

/// Outcome of [`Border::factor_g`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum GFactor {
    /// `G` has the inertia that gives `K` the correct one.
    Regular,
    /// The added row of this column is linearly dependent on the rows ordered
    /// before it (to the pivot tolerance); it may be taken out and `G` factored again.
    Dependent(usize),
    /// Another pivot failed.
    Failed,
}

/// Active-set changes applied to a held factorization by bordering (a Schur
/// complement) instead of a refactorization. The Newton-type matrix of the
/// changed active set `K` is the Schur complement of the bordered matrix
/// `M = [K_b V; Vᵀ C]` (`K_b` the factored base, one column of `V` per
/// change): `K x = b` is solved by `x₀ = K_b⁻¹ b`, `G t = Vᵀ x₀ − β`,
/// `x = x₀ − Z t` with `Z = K_b⁻¹ V` (one multi-column solve per change) and
/// `G = Vᵀ Z − C` (q × q, factored densely). The inertia of `K` follows from
/// Haynsworth's additivity, `In(M) = In(K_b) + In(−G)`: `K` has the correct
/// inertia exactly when `G` has one positive eigenvalue per added row and one
/// negative per dropped row (and ρ column), which the dense LDLᵀ of `G`
/// (additions first) checks.
#[derive(Debug)]
struct Border {
    /// The factorization bordered.
    base: usize,
    /// Columns in use (0: no border).
    q: usize,
    /// Capacity in columns ([`SensitivitySettings::max_low_rank_rows`]).
    cap: usize,
    /// Capacity of one column of `V` (largest row gradient).
    vcap: usize,
    rows: Vec<usize>,
    kinds: Vec<BorderKind>,
    /// Per column: the priority of an added row that the LICQ handling may take out
    /// again (its violation; larger first), `+∞` for the columns that must stay.
    prio: Vec<f64>,
    /// Per column: an added row that is deferred when nearly dependent (the
    /// `licq_tol` test); not for the one previously deferred row that enters now.
    soft: Vec<bool>,
    /// Per column: an added row that replaced a dropped one it nearly depends on
    /// (`Sensitivity::swap_dependent_added`), pivoted after the drops, where it is
    /// independent of the rows before it.
    late: Vec<bool>,
    vlen: Vec<usize>,
    vidx: Vec<usize>,
    vval: Vec<f64>,
    /// `Z = K_b⁻¹ V`, column after column (length of a column: n + rows).
    z: Vec<f64>,
    /// `G` and, in place, its LDLᵀ in the order `order` (q × q, column-major).
    g: Vec<f64>,
    ldl: Vec<f64>,
    order: Vec<usize>,
    /// [`Border::factor_g_pivoted`]: per position of `order`, 1 for a 1 × 1 pivot, 2 for
    /// the first of a 2 × 2 one (0 for its second), and whether that factorization is the
    /// one in `ldl`.
    blocks: Vec<u8>,
    pivoted: bool,
    /// Right-hand side of each column's row (`β`), the border unknowns `t` and
    /// scratch.
    beta: Vec<f64>,
    t: Vec<f64>,
    tmp: Vec<f64>,
    /// Column `q` of `z` holds `K_b⁻¹ b` of the next step's right-hand side,
    /// solved together with the new columns by [`Sensitivity::border_setup`].
    presolved: bool,
}

impl Border {
    fn new(cap: usize, vcap: usize, dim: usize) -> Self {
        Border {
            base: NOMINAL,
            q: 0,
            cap,
            vcap,
            rows: vec![0; cap],
            kinds: vec![BorderKind::Add; cap],
            prio: vec![f64::INFINITY; cap],
            soft: vec![false; cap],
            late: vec![false; cap],
            vlen: vec![0; cap],
            vidx: vec![0; cap * vcap],
            vval: vec![0.0; cap * vcap],
            // one column more: the step's right-hand side rides along
            z: vec![0.0; (cap + 1) * dim],
            g: vec![0.0; cap * cap],
            ldl: vec![0.0; cap * cap],
            order: vec![0; cap],
            blocks: vec![1; cap],
            pivoted: false,
            beta: vec![0.0; cap],
            t: vec![0.0; cap],
            tmp: vec![0.0; cap],
            presolved: false,
        }
    }

    /// Vᵀ x for column `c`.
    fn vdot(&self, c: usize, x: &[f64]) -> f64 {
        let o = c * self.vcap;
        (0..self.vlen[c])
            .map(|k| self.vval[o + k] * x[self.vidx[o + k]])
            .sum()
    }

    /// Moves column `from` to `to` (dropping the one at `to`).
    fn move_column(&mut self, from: usize, to: usize, dim: usize) {
        self.rows[to] = self.rows[from];
        self.kinds[to] = self.kinds[from];
        self.prio[to] = self.prio[from];
        self.soft[to] = self.soft[from];
        self.late[to] = self.late[from];
        self.vlen[to] = self.vlen[from];
        let (vc, o_to, o_from) = (self.vcap, to * self.vcap, from * self.vcap);
        self.vidx.copy_within(o_from..o_from + vc, o_to);
        self.vval.copy_within(o_from..o_from + vc, o_to);
        self.z.copy_within(from * dim..(from + 1) * dim, to * dim);
    }

    /// Removes column `c`, the later columns and the presolved right-hand side
    /// column (at `q`) moving up by one.
    fn remove_column(&mut self, c: usize, dim: usize) {
        for j in c + 1..self.q {
            self.move_column(j, j - 1, dim);
        }
        let q = self.q;
        self.z.copy_within(q * dim..(q + 1) * dim, (q - 1) * dim);
        self.q -= 1;
    }

    /// G = Vᵀ Z − C and its LDLᵀ without pivoting, additions first (those that
    /// must stay, then the others by decreasing priority), then the other columns, then
    /// the additions that replace a dropped row (`late`).
    /// A zero pivot, or one with the sign that gives `K` the wrong inertia, ends it:
    /// [`GFactor::Dependent`] for an added row of finite priority (its gradient
    /// depends on the rows before it in the metric of the base factorization: a
    /// Gram–Schmidt step), and, for a soft column, also when its pivot is below
    /// `licq_tol` times its diagonal (deferred); [`GFactor::Failed`] otherwise.
    fn factor_g(&mut self, rho: f64, dim: usize, licq_tol: f64) -> GFactor {
        let q = self.q;
        self.pivoted = false;
        for j in 0..q {
            for i in 0..=j {
                let mut v = self.vdot(i, &self.z[j * dim..(j + 1) * dim]);
                if i == j && self.kinds[i] == BorderKind::Rho {
                    v -= 1.0 / rho;
                }
                self.g[i + j * q] = v;
                self.g[j + i * q] = v;
            }
        }
        let mut k = 0;
        for c in 0..q {
            if self.kinds[c] == BorderKind::Add && !self.late[c] {
                self.order[k] = c;
                k += 1;
            }
        }
        // stable: the columns that must stay first, then by decreasing priority
        let prio = &self.prio;
        self.order[..k].sort_by(|&a, &b| prio[b].total_cmp(&prio[a]));
        for c in 0..q {
            if self.kinds[c] != BorderKind::Add {
                self.order[k] = c;
                k += 1;
            }
        }
        for c in 0..q {
            if self.kinds[c] == BorderKind::Add && self.late[c] {
                self.order[k] = c;
                k += 1;
            }
        }
        let gmax = (0..q).fold(0.0_f64, |a, i| a.max(self.g[i + i * q].abs()));
        for j in 0..q {
            for i in 0..q {
                self.ldl[i + j * q] = self.g[self.order[i] + self.order[j] * q];
            }
        }
        for j in 0..q {
            let d = self.ldl[j + j * q];
            let positive = self.kinds[self.order[j]] == BorderKind::Add;
            let c = self.order[j];
            // a row the LICQ handling may take out; a soft one also when the part of its
            // gradient the rows before it leave (the pivot) is small against its own
            // diagonal: it is deferred to a later step
            let removable = positive && self.prio[c].is_finite();
            if removable && self.soft[c] && d.is_finite() && d <= licq_tol * self.g[c + c * q] {
                return GFactor::Dependent(c);
            }
            // the scale of a pivot of an independent row: its gradient's squared norm over
            // the Hessian's largest entry (the first pivot is its own diagonal, which the
            // tests above cannot judge); not for the overdue row (`prio` f64::MAX)
            let floor = if positive && self.prio[c] != f64::MAX {
                let o = c * self.vcap;
                let a2: f64 = self.vval[o..o + self.vlen[c]].iter().map(|v| v * v).sum();
                PIVOT_FLOOR * a2 / rho
            } else {
                0.0
            };
            if !d.is_finite()
                || d.abs() <= 1e-10 * gmax
                || (positive && d <= floor)
                || (d > 0.0) != positive
            {
                return if removable && d.is_finite() {
                    GFactor::Dependent(c)
                } else {
                    GFactor::Failed
                };
            }
            for i in j + 1..q {
                self.ldl[i + j * q] /= d;
            }
            for c in j + 1..q {
                let f = self.ldl[c + j * q] * d;
                for i in c..q {
                    self.ldl[i + c * q] -= self.ldl[i + j * q] * f;
                }
            }
        }
        GFactor::Regular
    }

    /// The symmetric indefinite LDLᵀ of `G` with Bunch–Kaufman pivoting (1 × 1 and
    /// 2 × 2 pivots, growth factor α = (1 + √17)/8), for the exchanges at a vertex, where
    /// the ordered [`Border::factor_g`] fails whichever column goes first: the added row
    /// alone makes the active rows dependent (a zero pivot), and the dropped row alone
    /// leaves an edge without positive curvature (a pivot of the wrong sign), while the
    /// exchange together has the correct inertia. `true` when `G` has one positive
    /// eigenvalue per added row and one negative per dropped row (and ρ column), none
    /// of them negligible (Haynsworth's additivity then gives `K` the correct inertia);
    /// [`Border::solve_g`] uses it afterwards. `G` must be filled by `factor_g`.
    fn factor_g_pivoted(&mut self) -> bool {
        let q = self.q;
        let alpha = (1.0 + 17f64.sqrt()) / 8.0;
        let a = &mut self.ldl;
        a[..q * q].copy_from_slice(&self.g[..q * q]);
        for (k, o) in self.order[..q].iter_mut().enumerate() {
            *o = k;
        }
        let gmax = (0..q * q).fold(0.0_f64, |m, i| m.max(a[i].abs()));
        // swaps positions i and j (rows of the computed columns before `k` too)
        fn swap(a: &mut [f64], order: &mut [usize], q: usize, i: usize, j: usize) {
            if i == j {
                return;
            }
            order.swap(i, j);
            for c in 0..q {
                a.swap(i + c * q, j + c * q);
            }
            for r in 0..q {
                a.swap(r + i * q, r + j * q);
            }
        }
        let (mut pos, mut neg) = (0, 0);
        let mut k = 0;
        while k < q {
            let akk = a[k + k * q].abs();
            let (mut r, mut colmax) = (k, 0.0_f64);
            for i in k + 1..q {
                if a[i + k * q].abs() > colmax {
                    colmax = a[i + k * q].abs();
                    r = i;
                }
            }
            let two = if akk >= alpha * colmax || colmax == 0.0 {
                false
            } else {
                let rowmax = (k..q)
                    .filter(|&j| j != r)
                    .fold(0.0_f64, |m, j| m.max(a[r + j * q].abs()));
                if akk * rowmax >= alpha * colmax * colmax {
                    false
                } else if a[r + r * q].abs() >= alpha * rowmax {
                    swap(a, &mut self.order, q, k, r);
                    false
                } else {
                    swap(a, &mut self.order, q, k + 1, r);
                    true
                }
            };
            if !two {
                let d = a[k + k * q];
                if !(d.abs() > 1e-10 * gmax) {
                    return false;
                }
                if d > 0.0 {
                    pos += 1;
                } else {
                    neg += 1;
                }
                for i in k + 1..q {
                    a[i + k * q] /= d;
                }
                for j in k + 1..q {
                    let f = a[j + k * q] * d;
                    for i in k + 1..q {
                        a[i + j * q] -= a[i + k * q] * f;
                    }
                }
                self.blocks[k] = 1;
                k += 1;
            } else {
                let (d11, d21, d22) = (a[k + k * q], a[k + 1 + k * q], a[k + 1 + (k + 1) * q]);
                let det = d11 * d22 - d21 * d21;
                if !(det.abs() > 1e-20 * gmax * gmax) {
                    return false;
                }
                if det < 0.0 {
                    pos += 1;
                    neg += 1;
                } else if d11 + d22 > 0.0 {
                    pos += 2;
                } else {
                    neg += 2;
                }
                // L = C D⁻¹ for the rows below the block, S ← S − C D⁻¹ Cᵀ
                for i in k + 2..q {
                    let (c1, c2) = (a[i + k * q], a[i + (k + 1) * q]);
                    a[i + k * q] = (d22 * c1 - d21 * c2) / det;
                    a[i + (k + 1) * q] = (d11 * c2 - d21 * c1) / det;
                }
                for j in k + 2..q {
                    let (c1, c2) = (
                        a[j + k * q] * d11 + a[j + (k + 1) * q] * d21,
                        a[j + k * q] * d21 + a[j + (k + 1) * q] * d22,
                    );
                    for i in k + 2..q {
                        a[i + j * q] -= a[i + k * q] * c1 + a[i + (k + 1) * q] * c2;
                    }
                }
                self.blocks[k] = 2;
                self.blocks[k + 1] = 0;
                k += 2;
            }
        }
        let adds = (0..q).filter(|&c| self.kinds[c] == BorderKind::Add).count();
        self.pivoted = pos == adds && neg == q - adds;
        self.pivoted
    }

    /// t ← G⁻¹ t with the LDLᵀ of [`Border::factor_g`] (or of
    /// [`Border::factor_g_pivoted`]).
    fn solve_g(&mut self) {
        let q = self.q;
        if self.pivoted {
            let a = &self.ldl;
            for k in 0..q {
                self.tmp[k] = self.t[self.order[k]];
            }
            // L y = t (unit lower, 2 × 2 blocks with their two columns)
            let mut k = 0;
            while k < q {
                let w = if self.blocks[k] == 2 { 2 } else { 1 };
                for c in k..k + w {
                    let v = self.tmp[c];
                    for i in k + w..q {
                        self.tmp[i] -= a[i + c * q] * v;
                    }
                }
                k += w;
            }
            // D z = y
            let mut k = 0;
            while k < q {
                if self.blocks[k] == 2 {
                    let (d11, d21, d22) = (a[k + k * q], a[k + 1 + k * q], a[k + 1 + (k + 1) * q]);
                    let det = d11 * d22 - d21 * d21;
                    let (y1, y2) = (self.tmp[k], self.tmp[k + 1]);
                    self.tmp[k] = (d22 * y1 - d21 * y2) / det;
                    self.tmp[k + 1] = (d11 * y2 - d21 * y1) / det;
                    k += 2;
                } else {
                    self.tmp[k] /= a[k + k * q];
                    k += 1;
                }
            }
            // Lᵀ x = z
            let mut k = q;
            while k > 0 {
                let w = if k >= 2 && self.blocks[k - 2] == 2 {
                    2
                } else {
                    1
                };
                let start = k - w;
                for c in start..k {
                    let mut v = self.tmp[c];
                    for i in k..q {
                        v -= a[i + c * q] * self.tmp[i];
                    }
                    self.tmp[c] = v;
                }
                k = start;
            }
            for k in 0..q {
                self.t[self.order[k]] = self.tmp[k];
            }
            return;
        }
        for k in 0..q {
            self.tmp[k] = self.t[self.order[k]];
        }
        for j in 0..q {
            let v = self.tmp[j];
            for i in j + 1..q {
                self.tmp[i] -= self.ldl[i + j * q] * v;
            }
        }
        for j in 0..q {
            self.tmp[j] /= self.ldl[j + j * q];
        }
        for j in (0..q).rev() {
            let mut v = self.tmp[j];
            for i in j + 1..q {
                v -= self.ldl[i + j * q] * self.tmp[i];
            }
            self.tmp[j] = v;
        }
        for k in 0..q {
            self.t[self.order[k]] = self.tmp[k];
        }
    }

    /// Moves the right-hand sides of the border rows out of `x` into `beta`
    /// (the base matrix sees 0 there).
    fn take_rows(&mut self, x: &mut [f64], n: usize) {
        for c in 0..self.q {
            let r = self.rows[c];
            self.beta[c] = match self.kinds[c] {
                BorderKind::Add => x[n + r],
                BorderKind::Drop | BorderKind::Rho => 0.0,
            };
            if self.kinds[c] != BorderKind::Rho {
                x[n + r] = 0.0;
            }
        }
    }
}

/// `max(start, maxᵢ |vᵢ|)`, ignoring NaN like `f64::max` (a branch on `>`
/// instead of `f64::max`'s NaN handling, which serializes the loop).
fn max_abs(start: f64, v: &[f64]) -> f64 {
    let mut m = start;
    for &x in v {
        let a = x.abs();
        if a > m {
            m = a;
        }
    }
    m
}

/// The share `|ν| max(1, ‖∇c‖∞)` of the stationarity, relative to the largest row's, from
/// which a row's slack is judged scaled to a unit gradient in the active-set rule (see the
/// module documentation). Rows with smaller shares keep the absolute rule: on a refined
/// TX90L minimum-energy plan a torque row with slack 2.3e-4 N m and multiplier −4.3e-6
/// (share 1e-4 of the largest, slack × multiplier ≈ μ) counted active under the scaled rule,
/// and iterative+ then re-planned 3 instead of 15 of 18 offsets.
const SCALED_SLACK_SHARE: f64 = 1e-2;

/// Gram–Schmidt on row gradients of length `n`, each projection done twice (Kahan–Parlett):
/// an orthonormal basis `q` (row after row) of the accepted gradients and the columns of
/// the triangular `R` (accepted gradient s = Σ_{j ≤ s} R[s][j] q_j), packed. The buffers
/// keep their capacity across [`GramSchmidt::clear`], so that the LICQ handling of the
/// iterative schemes does not allocate once they are sized.
#[derive(Debug, Default)]
struct GramSchmidt {
    n: usize,
    q: Vec<f64>,
    /// Column s of `R` at `s(s+1)/2 ..`, `s + 1` entries.
    r: Vec<f64>,
    /// The coefficients on the basis of the last projected vector (`Qv` before
    /// [`GramSchmidt::project`]).
    coef: Vec<f64>,
    len: usize,
}

impl GramSchmidt {
    /// Empties the basis for gradients of length `n`, keeping the buffers.
    fn clear(&mut self, n: usize) {
        self.n = n;
        self.q.clear();
        self.r.clear();
        self.len = 0;
    }

    /// Projects `v` on the complement of the basis' span in place; its coefficients on the
    /// basis are [`GramSchmidt::coefficients`] afterwards. Returns the norms of `v` before
    /// and after.
    fn project(&mut self, v: &mut [f64]) -> (f64, f64) {
        let norm0 = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        self.coef.clear();
        self.coef.resize(self.len, 0.0);
        for _ in 0..2 {
            for (j, qj) in self.q.chunks_exact(self.n).enumerate() {
                let d: f64 = qj.iter().zip(v.iter()).map(|(a, b)| a * b).sum();
                self.coef[j] += d;
                for (x, a) in v.iter_mut().zip(qj) {
                    *x -= d * a;
                }
            }
        }
        let norm1 = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        (norm0, norm1)
    }

    /// The coefficients on the basis of the vector last passed to [`GramSchmidt::project`].
    fn coefficients(&self) -> &[f64] {
        &self.coef
    }

    /// Accepts the gradient that [`GramSchmidt::project`] left as `v` (norm `norm1 > 0`)
    /// as the next basis vector.
    fn accept(&mut self, v: &[f64], norm1: f64) {
        self.r.extend_from_slice(&self.coef);
        self.r.push(norm1);
        self.q.extend(v.iter().map(|x| x / norm1));
        self.len += 1;
    }

    /// `γ ← R⁻¹ γ`: the coefficients on the accepted gradients of the vector whose
    /// coefficients on the basis are `γ` (least squares for a vector outside their span).
    fn solve_r(&self, gamma: &mut [f64]) {
        for s in (0..self.len).rev() {
            let col = &self.r[s * (s + 1) / 2..][..s + 1];
            gamma[s] /= col[s];
            let b = gamma[s];
            for j in 0..s {
                gamma[j] -= col[j] * b;
            }
        }
    }
}

/// Scratch of the LICQ handling of iterative+ (the screen of added rows, the twin swap and
/// the vertex exchange), sized on first use and kept across calls.
#[derive(Debug, Default)]
struct LicqScratch {
    gs: GramSchmidt,
    /// Gradients of length `n`.
    v: Vec<f64>,
    gr: Vec<f64>,
    gj: Vec<f64>,
    hr: Vec<f64>,
    hj: Vec<f64>,
    /// Row lists.
    rows: Vec<usize>,
    basis: Vec<usize>,
    /// Coefficients on the accepted gradients.
    alpha: Vec<f64>,
}

impl LicqScratch {
    /// Sizes the gradient buffers for `n` variables and empties the basis.
    fn reset(&mut self, n: usize) {
        for b in [
            &mut self.v,
            &mut self.gr,
            &mut self.gj,
            &mut self.hr,
            &mut self.hj,
        ] {
            b.resize(n, 0.0);
        }
        self.gs.clear(n);
        self.rows.clear();
        self.basis.clear();
    }
}

/// Records that row `r` is deferred at `step` (the LICQ handling of iterative+):
/// consecutive deferrals are counted in `runs` for the entry rule
/// ([`DEFERRALS_BEFORE_ENTRY`]), and `at` is read by the swap of twins
/// (`Sensitivity::swap_dependent_added`).
fn record_deferral(at: &mut [usize], runs: &mut [usize], step: usize, r: usize) {
    let again = at[r] != usize::MAX && at[r] + 1 == step;
    runs[r] = if again { runs[r] + 1 } else { 1 };
    at[r] = step;
}

/// `tol · (1 + |b|)`: the slack (or violation) tolerance of a row with bound `b`.
fn slack_tol(tol: f64, b: f64) -> f64 {
    tol * (1.0 + b.abs())
}

fn check_finite(what: &'static str, v: &[f64]) -> Result<(), SensitivityError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(SensitivityError::NonFinite {
            what,
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}

impl Sensitivity {
    /// Identifies the active set at the nominal solution `nominal` (a successful
    /// solve of `problem` at `p_nom`), factors the active KKT matrix, checks LICQ
    /// and SOSC, and computes dw*/dp and dν*/dp for all parameters (one
    /// factorization, np right-hand sides). Needs the problem's parametric
    /// derivatives (else [`NlpError::MissingDerivative`]); sensitivities beyond the
    /// range of f64 are a [`SensitivityError::NonFinite`] naming them.
    ///
    /// ```
    /// # use bahn_nlp::sensitivity::{Sensitivity, SensitivitySettings, SensitivityError};
    /// # use bahn_nlp::{Problem, Settings, Solver, SolveStatus};
    /// # struct P;
    /// # impl Problem for P {
    /// #  fn num_variables(&self) -> usize { 1 } fn num_constraints(&self) -> usize { 0 }
    /// #  fn bounds(&self, wl: &mut [f64], wu: &mut [f64], _: &mut [f64], _: &mut [f64]) { wl[0] = f64::NEG_INFINITY; wu[0] = f64::INFINITY }
    /// #  fn initial_point(&self, w: &mut [f64]) { w[0] = 0.0 }
    /// #  fn objective(&self, w: &[f64], _: &[f64]) -> f64 { w[0] * w[0] }
    /// #  fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) { g[0] = 2.0 * w[0] }
    /// #  fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    /// #  fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0)] }
    /// #  fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v[0] = 2.0 * s }
    /// # }
    /// let mut r = Solver::new(&P, Settings::default()).unwrap().solve(&P);
    /// r.status = SolveStatus::MaxIterations;
    /// let e = Sensitivity::new(&P, &[], &r, SensitivitySettings::default()).unwrap_err();
    /// assert!(matches!(e, SensitivityError::NotASolution { .. }));
    /// ```
    pub fn new<P: Problem + ?Sized>(
        problem: &P,
        p_nom: &[f64],
        nominal: &SolveResult,
        settings: SensitivitySettings,
    ) -> Result<Self, SensitivityError> {
        settings.validate()?;
        if !nominal.status.is_success() {
            return Err(SensitivityError::NotASolution {
                status: nominal.status,
            });
        }
        let n = problem.num_variables();
        let m = problem.num_constraints();
        let np = problem.num_parameters();
        let chk = |what, got: usize, expected: usize| {
            if got != expected {
                Err(SensitivityError::DimensionMismatch {
                    what,
                    expected,
                    got,
                })
            } else {
                Ok(())
            }
        };
        chk("p_nom", p_nom.len(), np)?;
        chk("nominal w", nominal.w.len(), n)?;
        chk("nominal lambda", nominal.lambda.len(), m)?;
        chk("nominal z_lower", nominal.z_lower.len(), n)?;
        chk("nominal z_upper", nominal.z_upper.len(), n)?;
        check_finite("p_nom", p_nom)?;
        check_finite("nominal w", &nominal.w)?;
        check_finite("nominal lambda", &nominal.lambda)?;
        // Parametric derivative structures (clear error when missing).
        let dgdp_struct = problem.constraint_parameter_jacobian_structure()?;
        let mixed_struct = problem.lagrangian_mixed_hessian_structure()?;
        {
            let mut t = vec![0.0; np];
            problem.objective_parameter_gradient(&nominal.w, p_nom, &mut t)?;
        }
        crate::problem::check_structure("∂g/∂p", &dgdp_struct, m, np)?;
        crate::problem::check_structure("∂²L/∂w∂p", &mixed_struct, n, np)?;
        let mut wl = vec![0.0; n];
        let mut wu = vec![0.0; n];
        let mut gl = vec![0.0; m];
        let mut gu = vec![0.0; m];
        problem.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
        let mut lo = gl;
        let mut up = gu;
        let mut bvar = vec![];
        for j in 0..n {
            if wl[j].is_finite() || wu[j].is_finite() {
                bvar.push(j);
                lo.push(wl[j]);
                up.push(wu[j]);
            }
        }
        let nb = bvar.len();
        let rows = m + nb;
        let mut jac_struct = problem.jacobian_structure();
        let nnz_j = jac_struct.len();
        for (k, &j) in bvar.iter().enumerate() {
            jac_struct.push((m + k, j));
        }
        let hess_struct = problem.hessian_structure();
        let backend = if n + rows <= settings.dense_threshold {
            KktBackend::Dense
        } else {
            KktBackend::Sparse
        };
        let new_factor_with = |n: usize,
                               rows: usize,
                               hess: &[(usize, usize)],
                               jac: &[(usize, usize)],
                               backend: KktBackend|
         -> Result<Factor, SensitivityError> {
            Ok(Factor {
                // without the cancellation test, which is the nominal factorization's
                // only (see `build_compact`)
                kkt: KktSystem::new(n, rows, hess, jac, backend)?,
                delta_w: 0.0,
                active: vec![false; rows],
                valid: false,
                compact: None,
            })
        };
        let new_factor = || new_factor_with(n, rows, &hess_struct, &jac_struct, backend);
        // the nominal factorization's matrix is made below, once its active rows are known
        let mut nominal_placeholder = new_factor_with(0, 0, &[], &[], KktBackend::Dense)?;
        nominal_placeholder.active = vec![false; rows];
        let fac = [nominal_placeholder, new_factor()?];
        let mut jrow_ptr = vec![0usize; m + 1];
        for &(r, _) in &jac_struct[..nnz_j] {
            jrow_ptr[r + 1] += 1;
        }
        for r in 0..m {
            jrow_ptr[r + 1] += jrow_ptr[r];
        }
        let mut jrow_ent = vec![0usize; nnz_j];
        {
            let mut next = jrow_ptr.clone();
            for (k, &(r, _)) in jac_struct[..nnz_j].iter().enumerate() {
                jrow_ent[next[r]] = k;
                next[r] += 1;
            }
        }
        let vcap = (0..m)
            .map(|r| jrow_ptr[r + 1] - jrow_ptr[r])
            .max()
            .unwrap_or(0)
            .max(1);
        let border = Border::new(settings.max_low_rank_rows, vcap, n + rows);
        let nnz_h = hess_struct.len();
        let mut jv = vec![0.0; nnz_j + nb];
        jv[nnz_j..].fill(1.0);
        let mut s = Sensitivity {
            settings,
            n,
            m,
            np,
            lo,
            up,
            bvar,
            nnz_j,
            jstruct: jac_struct[..nnz_j].to_vec(),
            hstruct: hess_struct.clone(),
            hv0: vec![0.0; nnz_h],
            hv: vec![0.0; nnz_h],
            dgdp0: vec![0.0; dgdp_struct.len()],
            dgdp_struct,
            mixed0: vec![0.0; mixed_struct.len()],
            mixed_struct,
            jrow_ptr,
            jrow_ent,
            fac,
            cur: NOMINAL,
            border,
            p0: p_nom.to_vec(),
            w0: nominal.w.clone(),
            nu0: vec![0.0; rows],
            c0: vec![0.0; rows],
            state0: vec![RowState::Inactive; rows],
            jv0: jv.clone(),
            dw: vec![0.0; n * np],
            dnu: vec![0.0; rows * np],
            report: ActiveSetReport::default(),
            w: vec![0.0; n],
            nu: vec![0.0; rows],
            c: vec![0.0; rows],
            grad: vec![0.0; n],
            jv,
            pdiag: vec![0.0; n],
            rhs: vec![0.0; n + rows],
            state: vec![RowState::Inactive; rows],
            added: Vec::with_capacity(rows),
            dropped: Vec::with_capacity(rows),
            surplus: Vec::with_capacity(rows),
            path_s: vec![0.0; n],
            path_r: vec![0.0; rows],
            matrix_at_iterate: false,
            licq: LicqScratch::default(),
            deferred_at: vec![usize::MAX; rows],
            deferred_runs: vec![0; rows],
            swapped_in: vec![false; rows],
            nu_scale: vec![1.0; rows],
            any_scaled: false,
            deferrals: 0,
            step: 0,
            dp: vec![0.0; np],
            dc: vec![0.0; rows],
            r0: vec![0.0; n + rows],
            kx: vec![0.0; n + rows],
            corr: vec![0.0; n + rows],
            rho: 1.0,
            secant_steps: vec![0.0; settings.broyden_memory * (n + rows)],
            secant_norm2: vec![0.0; settings.broyden_memory],
            secant_k: 0,
            back_w: vec![0.0; n],
            back_nu: vec![0.0; rows],
            back_state: vec![RowState::Inactive; rows],
            back_step: vec![0.0; n + rows],
            factor_budget: usize::MAX,
            budget_hit: false,
            n_factor: 0,
            n_solve: 0,
            qp: None,
            cached_stat: None,
            cached_viol: None,
            transpose_product: false,
            compact_work: false,
            work_pool: Vec::with_capacity(WORK_POOL + 1),
        };
        // Nominal multipliers per row.
        s.nu0[..m].copy_from_slice(&nominal.lambda);
        for (k, &j) in s.bvar.iter().enumerate() {
            s.nu0[m + k] = nominal.z_upper[j] - nominal.z_lower[j];
        }
        check_finite("nominal bound multipliers", &s.nu0)?;
        // Nominal evaluations.
        let w0 = s.w0.clone();
        s.eval_rows(problem, &w0, p_nom, true)?;
        s.c0.copy_from_slice(&s.c);
        s.jv0.copy_from_slice(&s.jv);
        problem.hessian_values(&w0, p_nom, 1.0, &s.nu0[..m], &mut s.hv0);
        check_finite("Hessian at the nominal solution", &s.hv0)?;
        problem.constraint_parameter_jacobian_values(&w0, p_nom, &mut s.dgdp0)?;
        check_finite("∂g/∂p", &s.dgdp0)?;
        problem.lagrangian_mixed_hessian_values(&w0, p_nom, 1.0, &s.nu0[..m], &mut s.mixed0)?;
        check_finite("∂²L/∂w∂p", &s.mixed0)?;
        s.rho = 1.0 + s.hv0.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        s.check_nominal_kkt(problem, p_nom)?;
        // Active set.
        // a row that carries a large share of the stationarity is judged by its slack
        // scaled to a unit gradient (a constraint multiplied by a large factor keeps its
        // classification), the others by the absolute slack; every row's multiplier by the
        // multiplier of the scaled row
        let share_max = (0..rows).fold(0.0_f64, |a, r| a.max(s.nu0[r].abs() * s.row_scale(r)));
        let share_tol = SCALED_SLACK_SHARE * share_max;
        let mut slack_scale = vec![1.0; rows];
        for r in 0..rows {
            let row_scale = s.row_scale(r);
            s.nu_scale[r] = row_scale;
            slack_scale[r] = if s.nu0[r].abs() * row_scale > share_tol {
                row_scale
            } else {
                1.0
            };
        }
        s.any_scaled = s.nu_scale.iter().any(|&sc| sc != 1.0);
        let numax = s.scaled_numax(&s.nu0);
        let mut weak = vec![];
        for r in 0..rows {
            let (l, u, c) = (s.lo[r], s.up[r], s.c0[r]);
            let scale = slack_scale[r];
            let nu_r = s.nu0[r] * s.nu_scale[r];
            let active_slack = |tol: f64, b: f64| tol * (scale + b.abs());
            let at_upper = u.is_finite() && u - c <= active_slack(settings.active_tol, u);
            let at_lower = l.is_finite() && c - l <= active_slack(settings.active_tol, l);
            s.state0[r] = if l == u {
                RowState::Equality
            } else if at_upper && at_lower {
                // a band narrower than the tolerance: the multiplier's sign tells the side
                if s.nu0[r] < 0.0 {
                    RowState::Lower
                } else {
                    RowState::Upper
                }
            } else if at_upper {
                RowState::Upper
            } else if at_lower {
                RowState::Lower
            } else {
                RowState::Inactive
            };
            // degenerate rows: active with a zero multiplier, or (an interior-point
            // solution of a degenerate problem) slack and multiplier both of the
            // order √μ
            let slack = (u - c).min(c - l);
            let near = l != u
                && slack
                    <= active_slack(
                        settings.active_tol.sqrt(),
                        if u - c < c - l { u } else { l },
                    )
                && nu_r.abs() <= settings.multiplier_tol.sqrt() * (1.0 + numax);
            if (matches!(s.state0[r], RowState::Upper | RowState::Lower)
                && nu_r.abs() <= settings.multiplier_tol * (1.0 + numax))
                || near
            {
                weak.push(r);
            }
            if !s.state0[r].is_active() {
                s.nu0[r] = 0.0;
            }
        }
        s.report = ActiveSetReport {
            rows: s.state0.clone(),
            bound_variables: s.bvar.clone(),
            strict_complementarity: weak.is_empty(),
            weakly_active: weak,
            licq_and_sosc: false,
            dependent: vec![],
        };
        // Is Jᵀν available without the Jacobian? (probed at the nominal point)
        s.transpose_product =
            problem.jacobian_transpose_product(&w0, p_nom, &s.nu0[..m], &mut s.corr[..n]);
        // Factor the nominal active KKT matrix and check the inertia; rows whose gradients
        // the other active rows span are taken out of the active set when that fails
        // (`dependent_tol`).
        let nominal_active = s.state0.iter().filter(|st| st.is_active()).count();
        s.compact_work = 4 * nominal_active <= rows;
        s.build_nominal_factor(&hess_struct, &jac_struct)?;
        s.state.copy_from_slice(&s.state0);
        let first = s.factor_nominal();
        // rank-deficient active rows are taken out; a zero pivot reported as SOSC can be the
        // cancellation test's verdict on a small but accurate pivot (a small Hessian diagonal
        // makes the terms its elimination subtracts large; a review found this), so those
        // rows are judged by Gram–Schmidt too
        let diagnose = s.settings.dependent_tol > 0.0
            && match &first {
                Err(SensitivityError::LicqViolated { .. })
                | Err(SensitivityError::InaccurateInertia { .. }) => true,
                Err(SensitivityError::SoscViolated { zero, .. }) => *zero > 0,
                _ => false,
            };
        match first {
            Ok(()) => s.report.licq_and_sosc = true,
            Err(e) if diagnose => {
                let classes = s.dependent_active_rows();
                let independent = classes.as_ref().is_some_and(|(_, d, _)| d.is_empty());
                let removed = match classes {
                    Some(c) => s.remove_dependent_rows(problem, p_nom, c)?,
                    None => vec![],
                };
                if !removed.is_empty() {
                    s.build_nominal_factor(&hess_struct, &jac_struct)?;
                    s.state.copy_from_slice(&s.state0);
                    s.factor_nominal()?;
                    // LICQ holds for the reduced active set only
                    s.report.licq_and_sosc = false;
                    s.report.dependent = removed;
                } else if independent
                    && matches!(e, SensitivityError::SoscViolated { .. })
                    && s.factor_nominal_without_cancellation_test()
                {
                    // independent rows (to `dependent_tol`): the factorization without the
                    // cancellation test decides
                    s.report.licq_and_sosc = true;
                } else {
                    return Err(e);
                }
            }
            Err(e) => return Err(e),
        }
        // Sensitivities, one right-hand side per parameter.
        for j in 0..np {
            s.dp.fill(0.0);
            s.dp[j] = 1.0;
            s.directional_rhs();
            s.solve_rhs();
            s.dw[j * n..(j + 1) * n].copy_from_slice(&s.rhs[..n]);
            s.dnu[j * rows..(j + 1) * rows].copy_from_slice(&s.rhs[n..]);
        }
        // sensitivities beyond the range of f64 (a huge ∂²L/∂w∂p against a small
        // constraint gradient, say) would turn every estimate into ∞ − ∞
        check_finite("dw/dp", &s.dw)?;
        check_finite("dν/dp", &s.dnu)?;
        Ok(s)
    }

    /// Makes the nominal factorization's matrix for the nominal active rows `state0` (it
    /// holds only them: the iterative schemes border changes onto it; other active sets
    /// use `WORK`).
    fn build_nominal_factor(
        &mut self,
        hess_struct: &[(usize, usize)],
        jac_struct: &[(usize, usize)],
    ) -> Result<(), SensitivityError> {
        let active: Vec<bool> = self.state0.iter().map(|s| s.is_active()).collect();
        self.fac[NOMINAL].delta_w = 0.0;
        self.build_compact(NOMINAL, &active, hess_struct, jac_struct)
    }

    /// Makes factorization `i` a matrix of the rows `active` only ([`Compact`]), with the
    /// Jacobian structure `jac_struct` (bound rows included) and `hess_struct`.
    fn build_compact(
        &mut self,
        i: usize,
        active: &[bool],
        hess_struct: &[(usize, usize)],
        jac_struct: &[(usize, usize)],
    ) -> Result<(), SensitivityError> {
        let (n, rows) = (self.n, self.rows());
        let act: Vec<usize> = (0..rows).filter(|&r| active[r]).collect();
        let mut index = vec![usize::MAX; rows];
        for (k, &r) in act.iter().enumerate() {
            index[r] = k;
        }
        let mut cjac = Vec::new();
        let mut entries = Vec::new();
        for (e, &(r, c)) in jac_struct.iter().enumerate() {
            if index[r] != usize::MAX {
                cjac.push((index[r], c));
                entries.push(e);
            }
        }
        let backend = if n + act.len() <= self.settings.dense_threshold {
            KktBackend::Dense
        } else {
            KktBackend::Sparse
        };
        let dc = n + act.len();
        let x_len = (self.settings.max_low_rank_rows + 1) * dc;
        let mut kkt = KktSystem::new(n, act.len(), hess_struct, &cjac, backend)?;
        // the nominal factorization counts a constraint pivot small against the terms its
        // elimination subtracts as zero, and Gram–Schmidt then judges the rows (`new`);
        // in the working matrices such a pivot of regular rows (a small Hessian diagonal)
        // failed every refactorization, and their dependent rows are the LICQ handling's
        kkt.set_cancellation_test(i == NOMINAL);
        let f = &mut self.fac[i];
        let old_kkt = core::mem::replace(&mut f.kkt, kkt);
        // (the primal shift stays: the last matrix's is the next one's first guess)
        f.valid = false;
        f.active.copy_from_slice(active);
        let old = f.compact.replace(Compact {
            rows: act,
            jv: vec![0.0; entries.len()],
            entries,
            x: vec![0.0; x_len],
        });
        if let (WORK, Some(old)) = (i, old) {
            if self.work_pool.len() == WORK_POOL {
                self.work_pool.remove(0);
            }
            self.work_pool.push((old_kkt, old));
        }
        Ok(())
    }

    /// The working factorization holds only the active rows of `state` (taken from the
    /// pool or rebuilt when they changed) when [`Sensitivity::compact_work`]; `false` if it could not be made.
    fn compact_work_pattern(&mut self) -> bool {
        let count = self.state.iter().filter(|st| st.is_active()).count();
        let state = &self.state;
        let fits =
            |c: &Compact| c.rows.len() == count && c.rows.iter().all(|&r| state[r].is_active());
        if self.fac[WORK].compact.as_ref().is_some_and(fits) {
            return true;
        }
        if let Some(k) = self.work_pool.iter().position(|(_, c)| fits(c)) {
            // an earlier active set's matrix: swapped in, the current one pooled
            let (kkt, c) = self.work_pool.remove(k);
            let f = &mut self.fac[WORK];
            let old_kkt = core::mem::replace(&mut f.kkt, kkt);
            if let Some(old) = f.compact.replace(c) {
                self.work_pool.push((old_kkt, old));
            }
            // (`set_pattern`, the only caller, writes `active` next)
            f.valid = false;
            return true;
        }
        let active: Vec<bool> = self.state.iter().map(|s| s.is_active()).collect();
        let mut jac = self.jstruct.clone();
        jac.extend(self.bvar.iter().enumerate().map(|(k, &j)| (self.m + k, j)));
        let hess = core::mem::take(&mut self.hstruct);
        let ok = self.build_compact(WORK, &active, &hess, &jac).is_ok();
        self.hstruct = hess;
        ok
    }

    /// `max(1, ‖∇c_r‖∞)` at the nominal point: the factor that scales row `r` to a unit
    /// gradient in the active-set rule when its gradient is larger (1 for bound rows).
    fn row_scale(&self, r: usize) -> f64 {
        if r < self.m {
            self.jrow_ent[self.jrow_ptr[r]..self.jrow_ptr[r + 1]]
                .iter()
                .fold(1.0_f64, |a, &e| a.max(self.jv0[e].abs()))
        } else {
            1.0
        }
    }

    /// The gradient of row `r` (dense, length `n`) from the Jacobian values `jv`; a bound
    /// row's is a unit vector.
    fn row_gradient(&self, r: usize, jv: &[f64], v: &mut [f64]) {
        v.fill(0.0);
        if r < self.m {
            for &e in &self.jrow_ent[self.jrow_ptr[r]..self.jrow_ptr[r + 1]] {
                v[self.jstruct[e].1] += jv[e];
            }
        } else {
            v[self.bvar[r - self.m]] = 1.0;
        }
    }

    /// The Gram–Schmidt classification of the nominal active rows that
    /// [`Sensitivity::remove_dependent_rows`] acts on: the equality rows first, then the
    /// inequality rows by decreasing share `|ν| ‖∇c‖` of the stationarity; a row whose
    /// gradient the rows before it span to [`SensitivitySettings::dependent_tol`] is
    /// dependent. The kept and the dependent rows and the basis of the kept ones; `None`
    /// when the dense work would exceed [`DEPENDENT_ROWS_MAX_WORK`] or an equality row is
    /// dependent.
    fn dependent_active_rows(&self) -> Option<(Vec<usize>, Vec<usize>, GramSchmidt)> {
        let (n, rows) = (self.n, self.rows());
        let mut order: Vec<usize> = (0..rows).filter(|&r| self.state0[r].is_active()).collect();
        let work = order.len() as f64 * n as f64 * order.len().min(n) as f64;
        if work > DEPENDENT_ROWS_MAX_WORK {
            return None;
        }
        let is_eq = |st: RowState| st == RowState::Equality;
        let gradient = |r: usize, v: &mut [f64]| self.row_gradient(r, &self.jv0, v);
        // a row's share of the stationarity: |ν| ‖∇c‖ (scale-invariant)
        let mut v = vec![0.0; n];
        let mut share = vec![0.0; rows];
        for &r in &order {
            gradient(r, &mut v);
            share[r] = self.nu0[r].abs() * v.iter().map(|x| x * x).sum::<f64>().sqrt();
        }
        order.sort_by(|&a, &b| {
            is_eq(self.state0[b])
                .cmp(&is_eq(self.state0[a]))
                .then(share[b].total_cmp(&share[a]))
                .then(a.cmp(&b))
        });
        let tol = self.settings.dependent_tol;
        let mut gs = GramSchmidt::default();
        gs.clear(n);
        let mut kept: Vec<usize> = Vec::new();
        let mut removed: Vec<usize> = Vec::new();
        for &r in &order {
            gradient(r, &mut v);
            let (norm0, norm1) = gs.project(&mut v);
            if norm1 <= tol * norm0 || norm0 == 0.0 {
                if is_eq(self.state0[r]) {
                    return None;
                }
                removed.push(r);
                continue;
            }
            gs.accept(&v, norm1);
            kept.push(r);
        }
        Some((kept, removed, gs))
    }

    /// Takes the dependent rows of the Gram–Schmidt classification `(kept, removed, basis)`
    /// of [`Sensitivity::dependent_active_rows`] (the one with the smaller share of
    /// dependent rows is the one found dependent) out of the nominal active set, after the
    /// nominal factorization failed: their multipliers are carried over to the kept rows
    /// by least squares (`ν_S += R⁻¹Qᵀ Σ_D ν_d ∇c_d`), which keeps the nominal point
    /// stationary, and the Lagrangian's nominal Hessians are evaluated again with them.
    /// Returns the removed rows; none (and nothing changed) when none is dependent, when
    /// a kept multiplier would get the wrong sign, or when the carried-over multipliers
    /// leave the point less stationary than `kkt_tol` allows (the removed part of a nearly
    /// dependent gradient).
    fn remove_dependent_rows<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        p_nom: &[f64],
        (kept, mut removed, mut gs): (Vec<usize>, Vec<usize>, GramSchmidt),
    ) -> Result<Vec<usize>, SensitivityError> {
        if removed.is_empty() {
            return Ok(vec![]);
        }
        let (n, m, rows) = (self.n, self.m, self.rows());
        let gradient = |r: usize, v: &mut [f64]| self.row_gradient(r, &self.jv0, v);
        let mut v = vec![0.0; n];
        // t = Σ_D ν_d ∇c_d, β = R⁻¹ Q t
        let mut t = vec![0.0; n];
        for &r in &removed {
            gradient(r, &mut v);
            for (a, b) in t.iter_mut().zip(&v) {
                *a += self.nu0[r] * b;
            }
        }
        gs.project(&mut t);
        let mut beta = gs.coefficients().to_vec();
        gs.solve_r(&mut beta);
        let mut nu = self.nu0.clone();
        for (&r, &b) in kept.iter().zip(&beta) {
            nu[r] += b;
        }
        for &r in &removed {
            nu[r] = 0.0;
        }
        // the kept multipliers keep the signs of an optimum (the certificate's absolute
        // tolerance, as `multiplier_signs_ok`), and the point stays as stationary as it was
        let mtol = self.settings.multiplier_tol;
        let signs_ok = kept.iter().all(|&r| match self.state0[r] {
            RowState::Upper => nu[r] * self.nu_scale[r] >= -mtol,
            RowState::Lower => nu[r] * self.nu_scale[r] <= mtol,
            _ => true,
        });
        if !signs_ok || nu.iter().any(|v| !v.is_finite()) {
            return Ok(vec![]);
        }
        let mut grad = vec![0.0; n];
        problem.gradient(&self.w0, p_nom, &mut grad);
        let stationarity = |nu: &[f64], v: &mut [f64]| -> f64 {
            let mut g = grad.clone();
            for r in (0..rows).filter(|&r| nu[r] != 0.0) {
                gradient(r, v);
                for (a, b) in g.iter_mut().zip(v.iter()) {
                    *a += nu[r] * b;
                }
            }
            max_abs(0.0, &g)
        };
        let before = stationarity(&self.nu0, &mut v);
        let after = stationarity(&nu, &mut v);
        if !(after <= before + self.settings.kkt_tol * (1.0 + max_abs(0.0, &grad))) {
            return Ok(vec![]);
        }
        let numax = self.scaled_numax(&nu);
        self.nu0 = nu;
        for &r in &removed {
            self.state0[r] = RowState::Inactive;
        }
        let w0 = core::mem::take(&mut self.w0);
        problem.hessian_values(&w0, p_nom, 1.0, &self.nu0[..m], &mut self.hv0);
        let mixed = problem.lagrangian_mixed_hessian_values(
            &w0,
            p_nom,
            1.0,
            &self.nu0[..m],
            &mut self.mixed0,
        );
        self.w0 = w0;
        mixed?;
        check_finite("Hessian at the nominal solution", &self.hv0)?;
        check_finite("∂²L/∂w∂p", &self.mixed0)?;
        self.rho = 1.0 + self.hv0.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        removed.sort_unstable();
        self.report.rows.copy_from_slice(&self.state0);
        // weak activity of the kept rows with their new multipliers (the rule of `new`)
        let weak = &mut self.report.weakly_active;
        weak.retain(|r| removed.binary_search(r).is_err());
        for &r in &kept {
            if matches!(self.state0[r], RowState::Upper | RowState::Lower)
                && (self.nu0[r] * self.nu_scale[r]).abs()
                    <= self.settings.multiplier_tol * (1.0 + numax)
                && !weak.contains(&r)
            {
                weak.push(r);
            }
        }
        weak.sort_unstable();
        self.report.strict_complementarity = self.report.weakly_active.is_empty();
        Ok(removed)
    }

    /// [`SensitivityError::NotAKktPoint`] unless the nominal point (`w0`, `nu0`, with `c`,
    /// `jv` evaluated there) is stationary and feasible to [`NOMINAL_KKT_TOL`], each relative
    /// to the size of its terms.
    fn check_nominal_kkt<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        p_nom: &[f64],
    ) -> Result<(), SensitivityError> {
        let (n, m) = (self.n, self.m);
        problem.gradient(&self.w0, p_nom, &mut self.grad);
        check_finite("gradient at the nominal solution", &self.grad)?;
        self.nu.copy_from_slice(&self.nu0);
        let stat = self.stationarity();
        // the size of the terms: |∇f| and Σ_r |J_rj ν_r| per variable (in rhs[..n], scratch)
        let mut scale = max_abs(0.0, &self.grad);
        self.rhs[..n].fill(0.0);
        for (&(r, c), &v) in self.jstruct.iter().zip(&self.jv[..self.nnz_j]) {
            self.rhs[c] += (v * self.nu[r]).abs();
        }
        for (k, &j) in self.bvar.iter().enumerate() {
            self.rhs[j] += self.nu[m + k].abs();
        }
        scale = max_abs(scale, &self.rhs[..n]);
        let stationarity = stat / (1.0 + scale);
        let mut violation = 0.0_f64;
        for r in 0..self.rows() {
            let (l, u, c) = (self.lo[r], self.up[r], self.c[r]);
            violation = violation
                .max((l - c) / (1.0 + l.abs()))
                .max((c - u) / (1.0 + u.abs()));
        }
        if !(stationarity <= NOMINAL_KKT_TOL && violation <= NOMINAL_KKT_TOL) {
            return Err(SensitivityError::NotAKktPoint {
                stationarity,
                violation,
            });
        }
        Ok(())
    }

    /// Number of rows (constraints plus bound rows).
    fn rows(&self) -> usize {
        self.lo.len()
    }

    /// Evaluates the row values c (and the Jacobian values when `jac`) at (w, p).
    fn eval_rows<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        w: &[f64],
        p: &[f64],
        jac: bool,
    ) -> Result<(), SensitivityError> {
        let m = self.m;
        problem.constraints(w, p, &mut self.c[..m]);
        for (k, &j) in self.bvar.iter().enumerate() {
            self.c[m + k] = w[j];
        }
        check_finite("constraint values", &self.c)?;
        if jac {
            problem.jacobian_values(w, p, &mut self.jv[..self.nnz_j]);
            check_finite("Jacobian values", &self.jv)?;
        }
        Ok(())
    }

    /// Sets the pattern of factorization `i` from `state`, the primal diagonal ρ
    /// at active bound rows.
    fn set_pattern(&mut self, i: usize) {
        if i == WORK && self.compact_work && !self.compact_work_pattern() {
            self.fac[WORK].valid = false;
        }
        self.pdiag.fill(0.0);
        let f = &mut self.fac[i];
        for r in 0..self.lo.len() {
            f.active[r] = self.state[r].is_active();
            if r >= self.m && f.active[r] {
                self.pdiag[self.bvar[r - self.m]] = self.rho;
            }
        }
        if f.compact.is_none() {
            // Length always matches.
            let _ = f.kkt.set_active_rows(&f.active);
        }
    }

    /// Factors the assembled matrix `i`: first unshifted; a zero pivot (the LDLᵀ
    /// does not pivot, so e.g. a variable with a zero Hessian diagonal
    /// eliminated before its constraint rows) is retried with a tiny primal
    /// shift δ, whose effect [`Sensitivity::solve_rhs`] removes by iterative
    /// refinement against the unshifted matrix. `true` when the inertia is
    /// `(n, rows, 0)`. The solves use `i` afterwards, without a border.
    fn factor_assembled(&mut self, i: usize) -> bool {
        let (n, rows) = (self.n, self.fac[i].factored_rows(self.rows()));
        self.border.q = 0;
        self.cur = i;
        let d = 1e-8 * self.rho;
        // inside an iterative scheme (a budget is set) nobody reads the inertia of a
        // failed factorization: no refactorization to restore it
        let diagnose = self.factor_budget == usize::MAX;
        self.fac[i].valid = false;
        let prev = self.fac[i].delta_w;
        if prev > 0.0 {
            // the last matrix needed the shift: try it first (same pattern)
            if !self.count_factorization() {
                return false;
            }
            if self.fac[i].kkt.factor(prev, 0.0).is_correct(n, rows) {
                return true;
            }
        }
        self.fac[i].delta_w = 0.0;
        if !self.count_factorization() {
            return false;
        }
        let inertia = self.fac[i].kkt.factor(0.0, 0.0);
        if inertia.is_correct(n, rows) {
            return true;
        }
        if inertia.zero > 0 {
            if !self.count_factorization() {
                return false;
            }
            let f = &mut self.fac[i];
            if f.kkt.factor(d, 0.0).is_correct(n, rows) {
                f.delta_w = d;
                return true;
            }
            if diagnose {
                // restore the unshifted inertia for the diagnosis
                f.kkt.factor(0.0, 0.0);
            }
        }
        false
    }

    /// Counts one numeric factorization; `false` (and `budget_hit`) when the budget of the
    /// running iterative call is spent.
    fn count_factorization(&mut self) -> bool {
        if self.n_factor >= self.factor_budget {
            self.budget_hit = true;
            return false;
        }
        self.n_factor += 1;
        true
    }

    /// Assembles and factors the KKT matrix `i` at the nominal point with
    /// `state`; `true` when the inertia is correct.
    fn factor_at_nominal(&mut self, i: usize) -> bool {
        self.set_pattern(i);
        self.fac[i].assemble(&self.hv0, &self.jv0, &self.pdiag);
        self.factor_assembled(i)
    }

    fn factor_nominal(&mut self) -> Result<(), SensitivityError> {
        if self.factor_at_nominal(NOMINAL) {
            self.fac[NOMINAL].valid = true;
            // a starting guess for the working matrix's shift
            self.fac[WORK].delta_w = self.fac[NOMINAL].delta_w;
            return Ok(());
        }
        let frows = self.fac[NOMINAL].factored_rows(self.rows());
        let kkt = &mut self.fac[NOMINAL].kkt;
        let inertia = kkt.inertia();
        // Tell LICQ from SOSC: with a large primal shift H + δI is definite, so the
        // matrix is singular only if the active Jacobian is rank deficient.
        let hnorm = self.rho * (1.0 + self.n as f64);
        let big = kkt.factor(hnorm, 0.0);
        if !big.is_correct(self.n, frows) {
            let rows = (0..self.rows())
                .filter(|&r| self.state[r].is_active())
                .collect();
            return Err(SensitivityError::LicqViolated { rows });
        }
        let zero = inertia.zero;
        if zero == 0 && inertia.positive > self.n {
            return Err(SensitivityError::InaccurateInertia {
                positive: inertia.positive,
                negative: inertia.negative,
                zero,
                variables: self.n,
                rows: frows,
            });
        }
        let negative = (inertia.negative + zero).saturating_sub(frows);
        Err(SensitivityError::SoscViolated {
            negative: if zero > 0 { 0 } else { negative },
            zero,
        })
    }

    /// The nominal factorization again without the cancellation test (a constraint pivot
    /// small against the terms its elimination subtracts stands): for active rows that
    /// Gram–Schmidt found independent. `true` with the correct inertia; the test is on
    /// again afterwards.
    fn factor_nominal_without_cancellation_test(&mut self) -> bool {
        self.fac[NOMINAL].kkt.set_cancellation_test(false);
        self.state.copy_from_slice(&self.state0);
        let ok = self.factor_nominal().is_ok();
        self.fac[NOMINAL].kkt.set_cancellation_test(true);
        ok
    }

    /// rhs = −[∂²L/∂w∂p Δp; ∂cₐ/∂p Δp] at the nominal point (inactive rows 0).
    fn directional_rhs(&mut self) {
        self.parametric_directions();
        self.path_rhs();
    }

    /// The directions of the parametric path at the nominal point: `path_s ← ∂²L/∂w∂p Δp`
    /// and `path_r ← ∂c/∂p Δp` (every row).
    fn parametric_directions(&mut self) {
        self.path_s.fill(0.0);
        for (k, &(r, c)) in self.mixed_struct.iter().enumerate() {
            self.path_s[r] += self.mixed0[k] * self.dp[c];
        }
        self.path_r.fill(0.0);
        for (k, &(r, c)) in self.dgdp_struct.iter().enumerate() {
            self.path_r[r] += self.dgdp0[k] * self.dp[c];
        }
    }

    /// rhs ← −[path_s; path_r at the active rows] (0 at the inactive ones): the right-hand
    /// side of a piece of `path_run`.
    fn path_rhs(&mut self) {
        let n = self.n;
        for (v, &d) in self.rhs[..n].iter_mut().zip(&self.path_s) {
            *v = -d;
        }
        for r in 0..self.lo.len() {
            self.rhs[n + r] = if self.state[r].is_active() {
                -self.path_r[r]
            } else {
                0.0
            };
        }
    }

    /// Solves in place with the current factorization and undoes the ρ shift of
    /// the bound rows in their multipliers.
    fn solve_rhs(&mut self) -> f64 {
        self.solve_rhs_refined(true)
    }

    /// [`Sensitivity::solve_rhs`]; `refine = false` skips iterative refinement
    /// (also the refinement against the unshifted matrix after a primal shift):
    /// for the Newton-type steps of the iterative schemes, whose convergence is
    /// decided on the nonlinear residual, an inexact linear solve is only a
    /// slightly different Newton-type matrix. With a border (iterative schemes
    /// only) the solve is the bordered one, unrefined.
    fn solve_rhs_refined(&mut self, refine: bool) -> f64 {
        let n = self.n;
        let m = self.m;
        // the ρ correction needs the bound rows' right-hand sides
        for k in 0..self.bvar.len() {
            self.dc[m + k] = self.rhs[n + m + k];
        }
        let mut x = core::mem::take(&mut self.rhs);
        let res = if self.border.q > 0 {
            self.border_solve(&mut x)
        } else if refine {
            self.raw_solve(&mut x)
        } else {
            self.n_solve += 1;
            if self.fac[self.cur].solve_unrefined(&mut x, n) {
                0.0
            } else {
                f64::INFINITY
            }
        };
        self.rhs = x;
        let active = &self.fac[self.cur].active;
        for k in 0..self.bvar.len() {
            if active[m + k] {
                self.rhs[n + m + k] += self.rho * self.dc[m + k];
            }
        }
        res
    }

    /// x ← K⁻¹ x with the current factorization (no ρ correction); with a
    /// primal shift, refined against the unshifted matrix.
    fn raw_solve(&mut self, x_full: &mut [f64]) -> f64 {
        let n = self.n;
        self.n_solve += 1;
        let f = &mut self.fac[self.cur];
        let delta_w = f.delta_w;
        let Factor { kkt, compact, .. } = f;
        let x: &mut [f64] = match compact {
            Some(c) => {
                c.gather(x_full, n, 0);
                let dc = n + c.rows.len();
                &mut c.x[..dc]
            }
            None => &mut *x_full,
        };
        let dim = x.len();
        let (r0, kx, corr) = (
            &mut self.r0[..dim],
            &mut self.kx[..dim],
            &mut self.corr[..dim],
        );
        if delta_w > 0.0 {
            r0.copy_from_slice(x);
        }
        // with the shift, the refinement below (against the unshifted matrix)
        // replaces the refinement against the shifted one
        let inner = if delta_w > 0.0 {
            0
        } else {
            self.settings.max_refinement
        };
        let mut res = kkt.solve(x, inner);
        if delta_w > 0.0 {
            // refinement against the unshifted matrix K = K_δ − δ [I 0; 0 0]
            let bnorm = r0.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            let mut prev = f64::INFINITY;
            for _ in 0..30 {
                kkt.multiply(x, kx);
                for i in 0..n {
                    kx[i] -= delta_w * x[i];
                }
                res = 0.0;
                for i in 0..dim {
                    corr[i] = r0[i] - kx[i];
                    res = res.max(corr[i].abs());
                }
                // converged, or stalled at the rounding level
                if res <= 1e-14 * (1.0 + bnorm) || res > 0.5 * prev {
                    break;
                }
                prev = res;
                self.n_solve += 1;
                kkt.solve(corr, 0);
                for i in 0..dim {
                    x[i] += corr[i];
                }
            }
        }
        // (a failed factorization returns ∞ and leaves the right-hand side, as the full
        // matrix does; a NaN solution is passed on)
        if let Some(c) = compact
            && res != f64::INFINITY
        {
            c.scatter(x_full, n, 0);
        }
        res
    }

    /// Number of border columns that give the active set `state` from the
    /// pattern of factorization `i` (`usize::MAX` beyond the capacity).
    fn border_columns(&self, i: usize) -> usize {
        let active = &self.fac[i].active;
        let mut q = 0;
        for r in 0..self.lo.len() {
            let now = self.state[r].is_active();
            if now != active[r] {
                q += if !now && r >= self.m { 2 } else { 1 };
                if q > self.border.cap {
                    return usize::MAX;
                }
            }
        }
        q
    }

    /// Borders factorization `base` to the active set `state` (see [`Border`]):
    /// keeps the columns of an existing border of the same base that still
    /// apply, solves for the new ones in one multi-column solve and factors `G`.
    /// Added rows get the gradient at the current iterate (`jv`). With `licq`
    /// (iterative+), a row of this step's additions (`added`) whose gradient
    /// depends on the rows kept before it is taken out again (inactive, counted in
    /// `licq`) and `G` factored again: the rows are kept by decreasing violation,
    /// rank-revealing on the small dense `G` without a numeric refactorization.
    /// `false` when too many rows differ or the bordered matrix has the wrong
    /// inertia otherwise (the caller refactorizes); the solves use the border
    /// afterwards when `true`.
    fn border_setup(&mut self, base: usize, mut licq: Option<&mut usize>) -> bool {
        let (n, m, rows) = (self.n, self.m, self.rows());
        let dim = n + rows;
        let b = &mut self.border;
        if b.base != base {
            b.q = 0;
            b.base = base;
        }
        let active = &self.fac[base].active;
        // keep the columns that still apply
        let mut k = 0;
        for c in 0..b.q {
            let r = b.rows[c];
            if self.state[r].is_active() != active[r] {
                if k != c {
                    b.move_column(c, k, dim);
                }
                k += 1;
            }
        }
        b.q = k;
        let kept = k;
        // columns kept from earlier steps stay (their rows were accepted then)
        b.prio[..kept].fill(f64::INFINITY);
        b.soft[..kept].fill(false);
        // new columns
        for r in 0..rows {
            let now = self.state[r].is_active();
            if now == active[r] || b.rows[..kept].contains(&r) {
                continue;
            }
            let kinds: &[BorderKind] = if now {
                &[BorderKind::Add]
            } else if r >= m {
                &[BorderKind::Drop, BorderKind::Rho]
            } else {
                &[BorderKind::Drop]
            };
            for &kind in kinds {
                if b.q == b.cap {
                    b.q = 0;
                    return false;
                }
                let c = b.q;
                b.rows[c] = r;
                b.kinds[c] = kind;
                let late = kind == BorderKind::Add && self.swapped_in[r];
                b.late[c] = late;
                let removable =
                    kind == BorderKind::Add && licq.is_some() && !late && self.added.contains(&r);
                b.prio[c] = if removable {
                    (self.c[r] - self.up[r]).max(self.lo[r] - self.c[r])
                } else {
                    f64::INFINITY
                };
                b.soft[c] = removable;
                let o = c * b.vcap;
                match kind {
                    BorderKind::Add if r < m => {
                        let ents = &self.jrow_ent[self.jrow_ptr[r]..self.jrow_ptr[r + 1]];
                        for (l, &e) in ents.iter().enumerate() {
                            b.vidx[o + l] = self.jstruct[e].1;
                            b.vval[o + l] = self.jv[e];
                        }
                        b.vlen[c] = ents.len();
                    }
                    BorderKind::Add | BorderKind::Rho => {
                        b.vidx[o] = self.bvar[r - m];
                        b.vval[o] = 1.0;
                        b.vlen[c] = 1;
                    }
                    BorderKind::Drop => {
                        b.vidx[o] = n + r;
                        b.vval[o] = 1.0;
                        b.vlen[c] = 1;
                    }
                }
                let zc = &mut b.z[c * dim..(c + 1) * dim];
                zc.fill(0.0);
                for l in 0..b.vlen[c] {
                    zc[b.vidx[o + l]] += b.vval[o + l];
                }
                b.q += 1;
            }
        }
        // the step's right-hand side rides along with the new columns
        let q = b.q;
        let mut z = core::mem::take(&mut b.z);
        let col = &mut z[q * dim..(q + 1) * dim];
        col.copy_from_slice(&self.rhs);
        b.take_rows(col, n);
        b.z = z;
        let f = &mut self.fac[base];
        if !f.solve_unrefined_columns(&mut b.z[kept * dim..(q + 1) * dim], n, q + 1 - kept) {
            b.q = 0;
            return false;
        }
        self.n_solve += q + 1 - kept;
        // the most violated of the rows deferred at the last DEFERRALS_BEFORE_ENTRY steps
        // enters without the deferral test (first among the new ones), so that a row the
        // active rows nearly span, and that stays violated, is not deferred for ever
        let mut hard: Option<usize> = None;
        for c in kept..q {
            let r = b.rows[c];
            if b.soft[c]
                && self.deferred_at[r] != usize::MAX
                && self.deferred_at[r] + 1 == self.step
                && self.deferred_runs[r] >= DEFERRALS_BEFORE_ENTRY
                && hard.is_none_or(|h| b.prio[c] > b.prio[h])
            {
                hard = Some(c);
            }
        }
        if let Some(h) = hard {
            b.soft[h] = false;
            b.prio[h] = f64::MAX;
        }
        loop {
            match b.factor_g(self.rho, dim, self.settings.licq_tol) {
                GFactor::Regular => break,
                GFactor::Dependent(c) if licq.is_some() => {
                    let r = b.rows[c];
                    b.remove_column(c, dim);
                    self.state[r] = RowState::Inactive;
                    self.nu[r] = 0.0;
                    self.added.retain(|&a| a != r);
                    record_deferral(&mut self.deferred_at, &mut self.deferred_runs, self.step, r);
                    self.deferrals += 1;
                    if let Some(count) = licq.as_deref_mut() {
                        *count += 1;
                    }
                }
                // an exchange at a vertex: neither of its columns can go first
                _ if b.late[..b.q].iter().any(|&l| l) && b.factor_g_pivoted() => break,
                _ => {
                    b.q = 0;
                    return false;
                }
            }
        }
        b.presolved = true;
        self.cur = base;
        true
    }

    /// The bordered solve of [`Border`] in place (unrefined); x holds the
    /// right-hand side of the changed active set (0 at inactive rows). The
    /// base solve was done by [`Sensitivity::border_setup`] when `presolved`
    /// (x is then the same right-hand side).
    fn border_solve(&mut self, x: &mut [f64]) -> f64 {
        let n = self.n;
        let dim = x.len();
        let b = &mut self.border;
        b.take_rows(x, n);
        if b.presolved {
            b.presolved = false;
            x.copy_from_slice(&b.z[b.q * dim..(b.q + 1) * dim]);
        } else {
            self.n_solve += 1;
            if !self.fac[b.base].solve_unrefined(x, n) {
                return f64::INFINITY;
            }
        }
        for c in 0..b.q {
            b.t[c] = b.vdot(c, x) - b.beta[c];
        }
        b.solve_g();
        for c in 0..b.q {
            let t = b.t[c];
            let z = &b.z[c * dim..(c + 1) * dim];
            for (xi, zi) in x.iter_mut().zip(z) {
                *xi -= zi * t;
            }
        }
        for c in 0..b.q {
            let r = b.rows[c];
            match b.kinds[c] {
                BorderKind::Add => x[n + r] = b.t[c],
                BorderKind::Drop => x[n + r] = 0.0,
                BorderKind::Rho => {}
            }
        }
        0.0
    }

    /// The active-set report of the nominal solution.
    ///
    /// ```
    /// # // see the module example for a full problem
    /// let r = bahn_nlp::sensitivity::ActiveSetReport::default();
    /// assert!(r.weakly_active.is_empty());
    /// ```
    pub fn active_set(&self) -> &ActiveSetReport {
        &self.report
    }

    /// dw*/dp_j (length n).
    ///
    /// ```
    /// # include!("sensitivity/doc_thesis.rs");
    /// # fn main() {
    /// let (_, _, s) = nominal(); // the thesis example (2.1.28) at p = 1
    /// assert!((s.dw_dp(0)[0] - 1.0).abs() < 1e-9 && s.dw_dp(0)[1].abs() < 1e-9); // (1, 0)
    /// # }
    /// ```
    pub fn dw_dp(&self, j: usize) -> &[f64] {
        &self.dw[j * self.n..(j + 1) * self.n]
    }

    /// dλ*/dp_j for the constraint rows (length m; zero for inactive rows).
    ///
    /// ```
    /// # include!("sensitivity/doc_thesis.rs");
    /// # fn main() {
    /// let (_, _, s) = nominal(); // the thesis example (2.1.28) at p = 1
    /// assert!((s.dlambda_dp(0)[0] - 2.0).abs() < 1e-9 && s.dlambda_dp(0)[1].abs() < 1e-9);
    /// # }
    /// ```
    pub fn dlambda_dp(&self, j: usize) -> &[f64] {
        let rows = self.rows();
        &self.dnu[j * rows..j * rows + self.m]
    }

    /// A buffer for the approximation methods (allocated once).
    ///
    /// ```
    /// # include!("sensitivity/doc_thesis.rs");
    /// # fn main() {
    /// let (_, _, s) = nominal();
    /// let a = s.new_approximation();
    /// assert_eq!((a.w.len(), a.lambda.len()), (2, 2));
    /// # }
    /// ```
    pub fn new_approximation(&self) -> Approximation {
        Approximation::new(self.n, self.m)
    }

    fn check_p(&mut self, p_pert: &[f64], out: &Approximation) -> Result<(), SensitivityError> {
        if p_pert.len() != self.np {
            return Err(SensitivityError::DimensionMismatch {
                what: "p_pert",
                expected: self.np,
                got: p_pert.len(),
            });
        }
        check_finite("p_pert", p_pert)?;
        // every buffer the certificate writes (the fields are public)
        for (what, got, expected) in [
            ("approximation buffer (w)", out.w.len(), self.n),
            ("approximation buffer (lambda)", out.lambda.len(), self.m),
            ("approximation buffer (z_lower)", out.z_lower.len(), self.n),
            ("approximation buffer (z_upper)", out.z_upper.len(), self.n),
            (
                "approximation buffer (constraint_values)",
                out.constraint_values.len(),
                self.m,
            ),
        ] {
            if got != expected {
                return Err(SensitivityError::DimensionMismatch {
                    what,
                    expected,
                    got,
                });
            }
        }
        for j in 0..self.np {
            self.dp[j] = p_pert[j] - self.p0[j];
        }
        self.n_factor = 0;
        self.n_solve = 0;
        Ok(())
    }

    /// Writes w, multipliers, g, the violation and stationarity of (self.w,
    /// self.nu) at p into `out` (re-evaluates the functions).
    fn certify<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        p: &[f64],
        out: &mut Approximation,
    ) -> Result<(), SensitivityError> {
        self.certify_with(problem, p, out, false)
    }

    /// `evaluated`: c, jv and grad are already those of (self.w, p).
    fn certify_with<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        p: &[f64],
        out: &mut Approximation,
        evaluated: bool,
    ) -> Result<(), SensitivityError> {
        let (n, m) = (self.n, self.m);
        out.second_order = SecondOrder::NotChecked;
        out.factorizations = self.n_factor;
        out.solves = self.n_solve;
        if !evaluated {
            let w = core::mem::take(&mut self.w);
            // the Jacobian only when Jᵀν is not available without it
            let r = self.eval_rows(problem, &w, p, !self.transpose_product);
            self.w = w;
            if r.is_err() {
                out.status = ApproximationStatus::EvaluationError;
                out.admissible = false;
                return Ok(());
            }
            problem.gradient(&self.w, p, &mut self.grad);
        }
        out.w.copy_from_slice(&self.w);
        out.lambda.copy_from_slice(&self.nu[..m]);
        out.z_lower.fill(0.0);
        out.z_upper.fill(0.0);
        for (k, &j) in self.bvar.iter().enumerate() {
            let v = self.nu[m + k];
            if v >= 0.0 {
                out.z_upper[j] = v;
            } else {
                out.z_lower[j] = -v;
            }
        }
        out.constraint_values.copy_from_slice(&self.c[..m]);
        let cached = if evaluated {
            (self.cached_viol.take(), self.cached_stat.take())
        } else {
            (None, None)
        };
        let (viol, worst, ok) = cached.0.unwrap_or_else(|| self.violation());
        out.max_violation = viol;
        out.worst_row = worst;
        out.admissible = ok;
        out.stationarity = match cached.1 {
            Some(v) => v,
            None if self.transpose_product => match self.stationarity_by_product(problem, p) {
                None => {
                    // the product was available at the nominal point but not now
                    problem.jacobian_values(&self.w, p, &mut self.jv[..self.nnz_j]);
                    if self.jv.iter().any(|x| !x.is_finite()) {
                        out.status = ApproximationStatus::EvaluationError;
                        out.admissible = false;
                        return Ok(());
                    }
                    self.stationarity()
                }
                Some(v) => {
                    if self.corr[..n].iter().any(|x| !x.is_finite()) {
                        // as a non-finite Jacobian entry: a failed evaluation
                        out.status = ApproximationStatus::EvaluationError;
                        out.admissible = false;
                        return Ok(());
                    }
                    v
                }
            },
            None => self.stationarity(),
        };
        // `max_abs` skips NaN: a NaN gradient entry or multiplier would leave a small
        // stationarity and pass the sign checks of equality rows
        if self.grad.iter().any(|v| !v.is_finite()) {
            out.status = ApproximationStatus::EvaluationError;
            out.admissible = false;
            out.stationarity = f64::INFINITY;
        } else if !self.primal_dual_finite() {
            out.status = ApproximationStatus::NonFiniteResult;
            out.stationarity = f64::INFINITY;
        }
        Ok(())
    }

    /// Every entry of the current point `w` and multipliers `nu` is finite.
    fn primal_dual_finite(&self) -> bool {
        self.w.iter().chain(&self.nu).all(|v| v.is_finite())
    }

    /// Largest absolute bound violation over all rows, its row, and whether every
    /// row is within `feasibility_tol · (1 + |bound|)`.
    fn violation(&self) -> (f64, Option<usize>, bool) {
        let mut viol = 0.0;
        let mut worst = None;
        let mut ok = true;
        let tol = self.settings.feasibility_tol;
        for r in 0..self.rows() {
            let (l, u, c) = (self.lo[r], self.up[r], self.c[r]);
            let v = (l - c).max(c - u);
            if v > viol || v.is_nan() {
                viol = if v.is_nan() { f64::INFINITY } else { v };
                worst = Some(r);
            }
            if v.is_nan() || l - c > slack_tol(tol, l) || c - u > slack_tol(tol, u) {
                ok = false;
            }
        }
        (viol, worst, ok)
    }

    /// [`Sensitivity::stationarity`] with `Jᵀν` from
    /// [`Problem::jacobian_transpose_product`] (into `corr[..n]`) instead of jv; `None`
    /// when the problem does not provide the product (the caller uses the Jacobian).
    fn stationarity_by_product<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        p: &[f64],
    ) -> Option<f64> {
        let (n, m) = (self.n, self.m);
        if !problem.jacobian_transpose_product(&self.w, p, &self.nu[..m], &mut self.corr[..n]) {
            return None;
        }
        for j in 0..n {
            self.rhs[j] = self.grad[j] + self.corr[j];
        }
        for (k, &j) in self.bvar.iter().enumerate() {
            self.rhs[j] += self.nu[m + k];
        }
        Some(max_abs(0.0, &self.rhs[..n]))
    }

    /// ‖∇f + Jᵀν‖∞ with the current grad, jv, nu (rhs[..n] as scratch).
    fn stationarity(&mut self) -> f64 {
        let n = self.n;
        let m = self.m;
        self.rhs[..n].copy_from_slice(&self.grad);
        for (&(r, c), &v) in self.jstruct.iter().zip(&self.jv[..self.nnz_j]) {
            self.rhs[c] += v * self.nu[r];
        }
        for (k, &j) in self.bvar.iter().enumerate() {
            self.rhs[j] += self.nu[m + k];
        }
        max_abs(0.0, &self.rhs[..n])
    }
}

impl Sensitivity {
    /// The first-order estimate (2.1.11)–(2.1.12) with the nominal active set
    /// fixed (the sIpopt-like baseline). The constraint functions are evaluated at
    /// the estimate to report [`Approximation::admissible`] and the violation.
    ///
    /// ```
    /// # include!("sensitivity/doc_thesis.rs");
    /// # fn main() {
    /// let (t, _, mut s) = nominal();
    /// let mut a = s.new_approximation();
    /// s.first_order(&t, &[2.5], &mut a).unwrap();
    /// assert!((a.w[0] - 2.5).abs() < 1e-6 && (a.w[1] - 2.0).abs() < 1e-6);
    /// assert!(!a.admissible && (a.max_violation - 1.0).abs() < 1e-6); // g2 = 1 > 0
    /// # }
    /// ```
    pub fn first_order<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        p_pert: &[f64],
        out: &mut Approximation,
    ) -> Result<(), SensitivityError> {
        self.check_p(p_pert, out)?;
        self.predict();
        out.method = Method::FirstOrder;
        out.status = ApproximationStatus::Estimate;
        out.iterations = 0;
        out.backtracks = 0;
        out.active_set_changes = 0;
        out.homotopy_pieces = 0;
        out.licq_removed = 0;
        self.certify(problem, p_pert, out)?;
        self.check_estimate_signs(&self.state0, out);
        Ok(())
    }

    /// An [`ApproximationStatus::Estimate`] whose active multipliers in `nu` have the
    /// wrong sign for the active set `state` becomes
    /// [`ApproximationStatus::EstimateWrongActiveSet`].
    fn check_estimate_signs(&self, state: &[RowState], out: &mut Approximation) {
        if out.status == ApproximationStatus::Estimate && !self.multiplier_signs_ok(state) {
            out.status = ApproximationStatus::EstimateWrongActiveSet;
        }
    }

    /// Every active row's multiplier in `nu` has the sign of an optimum for `state`
    /// (within `multiplier_tol`, of the multiplier times its `nu_scale`): `≥` at upper
    /// bounds, `≤` at lower bounds.
    fn multiplier_signs_ok(&self, state: &[RowState]) -> bool {
        let tol = self.settings.multiplier_tol;
        if !self.any_scaled {
            return state.iter().zip(&self.nu).all(|(st, &v)| match st {
                RowState::Upper => v >= -tol,
                RowState::Lower => v <= tol,
                _ => true,
            });
        }
        state
            .iter()
            .zip(&self.nu)
            .zip(&self.nu_scale)
            .all(|((st, &v), &sc)| match st {
                RowState::Upper => v * sc >= -tol,
                RowState::Lower => v * sc <= tol,
                _ => true,
            })
    }

    /// `max_r |ν_r| nu_scale_r`: the largest multiplier as the multiplier tolerances see
    /// it.
    #[inline]
    fn scaled_numax(&self, nu: &[f64]) -> f64 {
        if !self.any_scaled {
            return max_abs(0.0, nu);
        }
        nu.iter()
            .zip(&self.nu_scale)
            .fold(0.0_f64, |a, (v, sc)| a.max((v * sc).abs()))
    }

    /// (w, ν) ← the first-order estimate for the current Δp.
    fn predict(&mut self) {
        let (n, rows) = (self.n, self.rows());
        self.w.copy_from_slice(&self.w0);
        self.nu.copy_from_slice(&self.nu0);
        for j in 0..self.np {
            let d = self.dp[j];
            if d == 0.0 {
                continue;
            }
            for i in 0..n {
                self.w[i] += self.dw[j * n + i] * d;
            }
            for r in 0..rows {
                self.nu[r] += self.dnu[j * rows + r] * d;
            }
        }
    }

    /// Admissible ranges (2.1.13)–(2.1.16): for each parameter alone, the interval
    /// of values in which the first-order estimate keeps the nominal active set
    /// (inactive rows stay within their bounds, active multipliers keep their
    /// sign), and the row that limits each end.
    ///
    /// ```
    /// # include!("sensitivity/doc_thesis.rs");
    /// # fn main() {
    /// let (_, _, mut s) = nominal();
    /// let r = &s.admissible_ranges()[0]; // λ1 reaches 0 below, g2 becomes active above
    /// assert!((r.lower + 1.0).abs() < 1e-6 && (r.upper - 2.0).abs() < 1e-6);
    /// # }
    /// ```
    pub fn admissible_ranges(&mut self) -> Vec<AdmissibleRange> {
        let (n, rows) = (self.n, self.rows());
        let mut out = Vec::with_capacity(self.np);
        for j in 0..self.np {
            self.dp.fill(0.0);
            self.dp[j] = 1.0;
            // dc/dp_j = J dw/dp_j + ∂c/∂p_j for every row, at the nominal point
            let dwj = &self.dw[j * n..(j + 1) * n];
            self.dc.fill(0.0);
            for k in 0..self.nnz_j {
                let (r, c) = self.jstruct[k];
                self.dc[r] += self.jv0[k] * dwj[c];
            }
            for (k, &v) in self.bvar.iter().enumerate() {
                self.dc[self.m + k] = dwj[v];
            }
            for (k, &(r, c)) in self.dgdp_struct.iter().enumerate() {
                if c == j {
                    self.dc[r] += self.dgdp0[k];
                }
            }
            let (mut lo_d, mut up_d) = (f64::NEG_INFINITY, f64::INFINITY);
            let (mut lo_l, mut up_l) = (RangeLimit::Unbounded, RangeLimit::Unbounded);
            // a rate at the rounding level of the largest one is none (e.g. a row removed
            // as dependent that stays on its bound with the row kept for it)
            let eps = 1e-14 * (1.0 + max_abs(0.0, &self.dc));
            for r in 0..rows {
                match self.state0[r] {
                    RowState::Inactive => {
                        let d = self.dc[r];
                        if d.abs() <= eps {
                            continue;
                        }
                        for (b, upper) in [(self.up[r], true), (self.lo[r], false)] {
                            if !b.is_finite() {
                                continue;
                            }
                            // the side of p_nom on which the row moves toward the bound
                            // (also for a row at its bound, t = 0)
                            let t = (b - self.c0[r]) / d;
                            if (d > 0.0) == upper {
                                if t.max(0.0) < up_d {
                                    up_d = t.max(0.0);
                                    up_l = RangeLimit::BecomesActive { row: r, upper };
                                }
                            } else if t.min(0.0) > lo_d {
                                lo_d = t.min(0.0);
                                lo_l = RangeLimit::BecomesActive { row: r, upper };
                            }
                        }
                    }
                    RowState::Upper | RowState::Lower => {
                        let d = self.dnu[j * rows + r];
                        if d == 0.0 {
                            continue;
                        }
                        // the multiplier turns to the wrong sign on one side only: above
                        // p_nom when it decreases at an upper bound (increases at a lower
                        // one). A zero (weakly active) multiplier limits that side at
                        // p_nom, not both; one of the wrong sign within the tolerance too.
                        let t = -self.nu0[r] / d;
                        if (self.state0[r] == RowState::Upper) == (d < 0.0) {
                            let t = t.max(0.0);
                            if t < up_d {
                                up_d = t;
                                up_l = RangeLimit::MultiplierZero { row: r };
                            }
                        } else {
                            let t = t.min(0.0);
                            if t > lo_d {
                                lo_d = t;
                                lo_l = RangeLimit::MultiplierZero { row: r };
                            }
                        }
                    }
                    RowState::Equality => {}
                }
            }
            out.push(AdmissibleRange {
                parameter: j,
                lower: self.p0[j] + lo_d,
                upper: self.p0[j] + up_d,
                lower_limit: lo_l,
                upper_limit: up_l,
            });
        }
        out
    }

    /// Directional sensitivities (2.1.17)–(2.1.19) followed piecewise from
    /// `p_nom` to `p_pert`: on each piece the sensitivities of the current active
    /// set along Δp (at the nominal derivatives, on the same factorization
    /// pattern); at the first row that becomes active or multiplier that reaches
    /// zero the active set changes and the next piece starts. At most
    /// `max_pieces` pieces ([`ApproximationStatus::ActiveSetLimit`] beyond).
    ///
    /// ```
    /// # include!("sensitivity/doc_thesis.rs");
    /// # fn main() {
    /// let (t, _, mut s) = nominal();
    /// let mut a = s.new_approximation();
    /// s.directional(&t, &[2.5], &mut a).unwrap(); // g2 joins the active set at p = 2
    /// assert!(a.admissible && (a.w[0] - 2.5).abs() < 1e-6 && (a.w[1] - 1.0).abs() < 1e-6);
    /// assert!((a.lambda[0] - 11.0).abs() < 1e-5 && (a.lambda[1] - 2.0).abs() < 1e-5);
    /// # }
    /// ```
    pub fn directional<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        p_pert: &[f64],
        out: &mut Approximation,
    ) -> Result<(), SensitivityError> {
        self.check_p(p_pert, out)?;
        out.method = Method::Directional;
        out.licq_removed = 0;
        out.backtracks = 0;
        let (status, pieces, changes) = self.homotopy();
        out.status = status;
        out.active_set_changes = changes;
        out.iterations = pieces;
        out.homotopy_pieces = pieces;
        self.certify(problem, p_pert, out)?;
        self.check_estimate_signs(&self.state, out);
        Ok(())
    }

    /// The path of [`Sensitivity::directional`] from the nominal solution to `dp` (set
    /// by `check_p`): leaves `w`, `nu`, `state` at its end (the linearized row values in
    /// `c`) and returns the status ([`ApproximationStatus::Estimate`] when the path
    /// reached `p_pert`), the pieces and the active-set changes. The Newton-type
    /// matrices are the nominal one, bordered with the changed rows or refactorized
    /// (`frozen_matrix`, with the nominal Jacobian).
    ///
    /// At a vertex (as many independent active rows as variables, as on minimum-time
    /// plans) a blocking row is spanned by the active ones: it enters in exchange for the
    /// row the dual ratio test picks ([`Sensitivity::exchange_row`]); and a row whose
    /// multiplier reaches zero there opens an edge, along which the solution moves, at the
    /// same parameter, to the next vertex when the edge has no positive curvature
    /// ([`Sensitivity::vertex_primal_pivot`]). Without these the path ended at the first
    /// breakpoint of such plans ([`ApproximationStatus::SingularKkt`]).
    fn homotopy(&mut self) -> (ApproximationStatus, usize, usize) {
        self.w.copy_from_slice(&self.w0);
        self.nu.copy_from_slice(&self.nu0);
        self.state.copy_from_slice(&self.state0);
        // the matrices of the path: the nominal Hessian and Jacobian (`frozen_matrix`
        // reads jv, the pivots hv)
        self.jv.copy_from_slice(&self.jv0);
        self.hv.copy_from_slice(&self.hv0);
        self.matrix_at_iterate = false;
        self.parametric_directions();
        // linearized row values along the path, in self.c (start: nominal)
        self.c.copy_from_slice(&self.c0);
        self.path_run()
    }

    /// The homotopy loop of [`Sensitivity::homotopy`] and of the path corrector
    /// ([`Sensitivity::path_step`]): from `w`, `nu`, `state` and the linearized row values
    /// in `c` (feasible, the active ones at their bounds), the KKT point of the quadratic
    /// model whose stationarity moves by `path_s` and whose rows move by `path_r` over
    /// τ ∈ [0, 1], with the matrices of `hv`, `jv` (at the nominal point, or with
    /// `matrix_at_iterate` at the iterate).
    fn path_run(&mut self) -> (ApproximationStatus, usize, usize) {
        // a path's factorizations are bounded through its pieces: `max_factorizations`
        // and two per piece (an exchange or a pivot and the next piece's matrix)
        let budget = self.factor_budget;
        self.factor_budget = self.n_factor.saturating_add(
            self.settings
                .max_factorizations
                .saturating_add(self.settings.max_pieces.saturating_mul(2)),
        );
        let result = self.path_loop();
        self.factor_budget = budget;
        result
    }

    /// The loop of [`Sensitivity::path_run`].
    fn path_loop(&mut self) -> (ApproximationStatus, usize, usize) {
        let (n, m, rows) = (self.n, self.m, self.rows());
        self.border.q = 0;
        self.fac[WORK].valid = false;
        self.cur = NOMINAL;
        self.added.clear();
        self.swapped_in.fill(false);
        let mut cl = core::mem::take(&mut self.c);
        let mut t = 0.0;
        let mut pieces = 0;
        let mut changes = 0;
        let mut status = ApproximationStatus::Estimate;
        let mut last_row = usize::MAX;
        // the state of `last_row` before its change
        let mut last_state = RowState::Inactive;
        // the row an exchange or a pivot took out, and its state before (not re-added at
        // that bound on the next piece)
        let mut left_row = usize::MAX;
        let mut left_state = RowState::Inactive;
        let mut unused = 0;
        while t < 1.0 {
            if pieces >= self.settings.max_pieces {
                status = ApproximationStatus::ActiveSetLimit;
                break;
            }
            pieces += 1;
            let active_rows = (0..rows).filter(|&r| self.state[r].is_active()).count();
            let just_added = last_row != usize::MAX
                && last_state == RowState::Inactive
                && matches!(self.state[last_row], RowState::Upper | RowState::Lower);
            let just_dropped = last_row != usize::MAX
                && matches!(last_state, RowState::Upper | RowState::Lower)
                && self.state[last_row] == RowState::Inactive
                && active_rows + 1 == n;
            let mut pivoted = false;
            let mut ok = if just_added && active_rows > n {
                // more active rows than variables: the row just added is spanned
                false
            } else if just_dropped {
                // the row just dropped left a vertex: the curvature of the edge it opens
                // decides before any matrix (a primal shift of a zero pivot hides a zero
                // curvature), and without curvature the plan pivots to the next vertex
                let j = last_row;
                match self.vertex_primal_pivot(j, last_state, &mut cl, true) {
                    Pivot::Done(b) => {
                        left_row = j;
                        left_state = last_state;
                        last_row = b;
                        last_state = RowState::Inactive;
                        changes += 1;
                        pivoted = true;
                        self.path_rhs();
                        self.frozen_matrix(false, &mut unused)
                    }
                    Pivot::NotNeeded => {
                        self.path_rhs();
                        self.frozen_matrix(false, &mut unused)
                    }
                    Pivot::Failed => false,
                }
            } else {
                self.path_rhs();
                self.frozen_matrix(false, &mut unused)
            };
            if !ok && just_added {
                // the row just added is spanned by the active ones (a vertex): it
                // enters in exchange for the row the dual ratio test picks
                let r = last_row;
                let sigma = if self.state[r] == RowState::Upper {
                    1.0
                } else {
                    -1.0
                };
                let before = self.state[r];
                self.state[r] = RowState::Inactive;
                let mut sc = core::mem::take(&mut self.licq);
                // at a vertex the matrix of the last piece (without r) gives the
                // coefficients by one solve
                let leaving = if active_rows > n {
                    self.exchange_row_by_solve(r, sigma, &mut sc)
                } else {
                    self.exchange_row(r, sigma, &mut sc)
                };
                self.licq = sc;
                match leaving {
                    Some(j) => {
                        // its border column is pivoted after the drop
                        self.swapped_in[r] = true;
                        left_row = j;
                        left_state = if cl[j] >= self.up[j] {
                            RowState::Upper
                        } else {
                            RowState::Lower
                        };
                        changes += 1;
                        self.path_rhs();
                        ok = self.frozen_matrix(false, &mut unused);
                    }
                    None => self.state[r] = before,
                }
            } else if !ok && just_dropped && !pivoted {
                // the matrix without the row just dropped has the wrong inertia: the edge
                // has negative curvature along the way (a primal pivot as above)
                let j = last_row;
                if let Pivot::Done(b) = self.vertex_primal_pivot(j, last_state, &mut cl, false) {
                    left_row = j;
                    left_state = last_state;
                    last_row = b;
                    last_state = RowState::Inactive;
                    changes += 1;
                    self.path_rhs();
                    ok = self.frozen_matrix(false, &mut unused);
                }
            }
            if !ok {
                status = ApproximationStatus::SingularKkt;
                break;
            }
            self.solve_rhs();
            // dc along the piece for every row
            self.dc.fill(0.0);
            for k in 0..self.nnz_j {
                let (r, c) = self.jstruct[k];
                self.dc[r] += self.jv[k] * self.rhs[c];
            }
            for (k, &v) in self.bvar.iter().enumerate() {
                self.dc[m + k] = self.rhs[v];
            }
            for (d, &v) in self.dc.iter_mut().zip(&self.path_r) {
                *d += v;
            }
            // longest step τ ≤ 1 − t on this piece
            let mut tau = 1.0 - t;
            let mut block: Option<(usize, RowState)> = None;
            let eps = 1e-14;
            for r in 0..rows {
                // the row changed last is not changed back at once (anti-cycling): a
                // row just added keeps its multiplier, a row just dropped (or exchanged
                // out) is not re-added at the bound it left; its other bound still
                // blocks (a two-sided row crossing its band)
                let left = if r == last_row {
                    last_state
                } else if r == left_row {
                    left_state
                } else {
                    RowState::Inactive
                };
                match self.state[r] {
                    RowState::Inactive => {
                        let d = self.dc[r];
                        if d > eps && self.up[r].is_finite() && left != RowState::Upper {
                            let s = ((self.up[r] - cl[r]) / d).max(0.0);
                            if s < tau {
                                tau = s;
                                block = Some((r, RowState::Upper));
                            }
                        } else if d < -eps && self.lo[r].is_finite() && left != RowState::Lower {
                            let s = ((self.lo[r] - cl[r]) / d).max(0.0);
                            if s < tau {
                                tau = s;
                                block = Some((r, RowState::Lower));
                            }
                        }
                    }
                    RowState::Upper | RowState::Lower if r != last_row => {
                        let d = self.rhs[n + r];
                        let v = self.nu[r];
                        let toward_zero = (self.state[r] == RowState::Upper && d < -eps)
                            || (self.state[r] == RowState::Lower && d > eps);
                        if toward_zero {
                            let s = (-v / d).max(0.0);
                            if s < tau {
                                tau = s;
                                block = Some((r, RowState::Inactive));
                            }
                        }
                    }
                    RowState::Upper | RowState::Lower | RowState::Equality => {}
                }
            }
            for i in 0..n {
                self.w[i] += tau * self.rhs[i];
            }
            for r in 0..rows {
                if self.state[r].is_active() {
                    self.nu[r] += tau * self.rhs[n + r];
                }
                cl[r] += tau * self.dc[r];
            }
            t += tau;
            match block {
                Some((r, st)) => {
                    last_state = self.state[r];
                    self.state[r] = st;
                    if st == RowState::Inactive {
                        self.nu[r] = 0.0;
                    } else {
                        cl[r] = if st == RowState::Upper {
                            self.up[r]
                        } else {
                            self.lo[r]
                        };
                    }
                    last_row = r;
                    left_row = usize::MAX;
                    changes += 1;
                }
                None => break,
            }
        }
        self.c = cl;
        (status, pieces, changes)
    }

    /// One step of the path corrector of iterative+ (started from the end of the
    /// directional homotopy, [`IterativeStart`]): evaluates the functions, the Jacobian
    /// and the gradient at the iterate; ends the call when the KKT residual of the active
    /// set is within `kkt_tol` and the point is admissible with consistent multiplier
    /// signs ([`ApproximationStatus::Converged`]); else evaluates the Hessian and moves to
    /// the KKT point of the quadratic model at the iterate (its linearized rows), found by
    /// the homotopy from the iterate's active set ([`Sensitivity::path_run`]): a
    /// sequential quadratic programming step whose subproblem is solved by the exchanges
    /// and pivots of the path. Where Newton-type steps with the active-set rules of
    /// Algorithm 2 zigzag between vertices (the minimum-time plans), the model's solution
    /// takes the active set of the next iterate at once.
    fn path_step<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        p_pert: &[f64],
        iters: &mut usize,
        changes: &mut usize,
    ) -> PathStep {
        let (n, rows) = (self.n, self.rows());
        let w = core::mem::take(&mut self.w);
        let ev = self.eval_rows(problem, &w, p_pert, true);
        self.w = w;
        if ev.is_err() {
            return PathStep::Done(ApproximationStatus::EvaluationError);
        }
        problem.gradient(&self.w, p_pert, &mut self.grad);
        let stat = self.stationarity();
        // (a NaN stationarity stays NaN: not masked by the rows' residuals)
        let mut res = stat;
        let rows_res = self.active_row_residual();
        if rows_res > res {
            res = rows_res;
        }
        if !res.is_finite() || self.grad.iter().any(|v| !v.is_finite()) {
            return PathStep::Done(ApproximationStatus::EvaluationError);
        }
        self.cached_stat = Some(stat);
        if res <= self.settings.kkt_tol {
            let viol = self.violation();
            self.cached_viol = Some(viol);
            if viol.2 && self.multiplier_signs_ok(&self.state) {
                return PathStep::Done(ApproximationStatus::Converged);
            }
        }
        if *iters >= self.settings.max_iter {
            return PathStep::Done(ApproximationStatus::MaxIterations);
        }
        problem.hessian_values(&self.w, p_pert, 1.0, &self.nu[..self.m], &mut self.hv);
        if self.hv.iter().any(|v| !v.is_finite()) {
            return PathStep::Done(ApproximationStatus::EvaluationError);
        }
        *iters += 1;
        // the model's path: from the stationarity −J_Aᵀν (the iterate optimal) to ∇f, and
        // from the rows' values clamped to their bounds (the active ones at them) to c
        self.path_s.copy_from_slice(&self.rhs[..n]);
        for r in 0..rows {
            let start = match self.state[r] {
                RowState::Upper => self.up[r],
                RowState::Lower | RowState::Equality => self.lo[r],
                RowState::Inactive => self.c[r].min(self.up[r]).max(self.lo[r]),
            };
            self.path_r[r] = self.c[r] - start;
            self.c[r] = start;
        }
        self.matrix_at_iterate = true;
        let (st, _, ch) = self.path_run();
        self.matrix_at_iterate = false;
        *changes += ch;
        // the path moved the iterate: what was evaluated above is not that of the point
        self.cached_stat = None;
        self.cached_viol = None;
        if st != ApproximationStatus::Estimate {
            return PathStep::Stopped(st);
        }
        if *changes > self.settings.max_active_set_changes.saturating_mul(4) {
            return PathStep::Stopped(ApproximationStatus::ActiveSetLimit);
        }
        PathStep::Continue
    }

    /// `max |c_r − b_r|` over the active rows at their bounds (NaN entries skipped).
    fn active_row_residual(&self) -> f64 {
        let mut res = 0.0;
        for r in 0..self.rows() {
            let a = match self.state[r] {
                RowState::Upper => (self.c[r] - self.up[r]).abs(),
                RowState::Lower | RowState::Equality => (self.c[r] - self.lo[r]).abs(),
                RowState::Inactive => 0.0,
            };
            if a > res {
                res = a;
            }
        }
        res
    }

    /// The nominal active set is a vertex: as many active rows as variables (independent,
    /// as `new` checked LICQ).
    fn nominal_is_vertex(&self) -> bool {
        self.state0.iter().filter(|s| s.is_active()).count() == self.n
    }

    /// `dc ← J d` for every row (bound rows included), with the Jacobian in `jv`.
    fn rows_along(&mut self, d: &[f64]) {
        let m = self.m;
        self.dc.fill(0.0);
        for k in 0..self.nnz_j {
            let (r, c) = self.jstruct[k];
            self.dc[r] += self.jv[k] * d[c];
        }
        for (k, &v) in self.bvar.iter().enumerate() {
            self.dc[m + k] = d[v];
        }
    }

    /// The primal ratio test along an edge: of the inactive rows other than `j`, with values
    /// `values` and rates `dc`, the one that reaches a bound first, its side and the step.
    fn first_blocking_row(&self, j: usize, values: &[f64]) -> Option<(usize, RowState, f64)> {
        let eps = 1e-14;
        let mut best: Option<(usize, RowState, f64)> = None;
        for r in 0..self.rows() {
            if r == j || self.state[r].is_active() {
                continue;
            }
            let dr = self.dc[r];
            let cand = if dr > eps && self.up[r].is_finite() {
                Some((RowState::Upper, ((self.up[r] - values[r]) / dr).max(0.0)))
            } else if dr < -eps && self.lo[r].is_finite() {
                Some((RowState::Lower, ((self.lo[r] - values[r]) / dr).max(0.0)))
            } else {
                None
            };
            if let Some((st, step)) = cand
                && best.is_none_or(|(_, _, b)| step < b)
            {
                best = Some((r, st, step));
            }
        }
        best
    }

    /// The primal pivot of the directional homotopy: row `j` (state `j_state` before its
    /// multiplier reached zero) leaves a vertex (as many independent active rows as
    /// variables) and the edge it opens has no positive curvature (the matrix without it
    /// has the wrong inertia), so the linearized solution moves along that edge, at the
    /// same parameter, to the first row that blocks (ratio test on the linearized rows
    /// `cl`), which enters. Along the edge the quadratic model does not increase: its slope
    /// is 0 (ν_j = 0) and its curvature not positive. The multipliers then follow from the
    /// stationarity of the linearization at the new vertex. Returns the entering row;
    /// `None` (row `j` inactive, as after the drop) without a matrix or a blocking row.
    fn vertex_primal_pivot(
        &mut self,
        j: usize,
        j_state: RowState,
        cl: &mut [f64],
        check_curvature: bool,
    ) -> Pivot {
        let (n, rows) = (self.n, self.rows());
        let mut unused = 0;
        // the edge: every other active row's linearization kept, row j into its interior
        self.state[j] = j_state;
        let sigma = if j_state == RowState::Upper {
            1.0
        } else {
            -1.0
        };
        self.rhs.fill(0.0);
        self.rhs[n + j] = -sigma;
        if !self.frozen_matrix(false, &mut unused) {
            self.state[j] = RowState::Inactive;
            return Pivot::Failed;
        }
        self.solve_rhs();
        let mut sc = core::mem::take(&mut self.licq);
        sc.reset(n);
        let d = &mut sc.v;
        d.copy_from_slice(&self.rhs[..n]);
        if check_curvature && edge_curvature(&self.hstruct, &self.hv, d) > 0.0 {
            self.licq = sc;
            self.state[j] = RowState::Inactive;
            return Pivot::NotNeeded;
        }
        self.rows_along(d);
        let best = self.first_blocking_row(j, cl);
        self.state[j] = RowState::Inactive;
        let Some((b, b_state, step)) = best else {
            self.licq = sc;
            return Pivot::Failed;
        };
        let d = &sc.v;
        for i in 0..n {
            self.w[i] += step * d[i];
        }
        for r in 0..rows {
            cl[r] += step * self.dc[r];
        }
        // −step·H d: the stationarity that the multipliers of the new vertex take up
        self.rhs.fill(0.0);
        for (k, &(r, c)) in self.hstruct.iter().enumerate() {
            let h = self.hv[k];
            self.rhs[r] -= step * h * d[c];
            if r != c {
                self.rhs[c] -= step * h * d[r];
            }
        }
        self.licq = sc;
        self.nu[j] = 0.0;
        self.state[b] = b_state;
        self.nu[b] = 0.0;
        // b replaces j: its border column is pivoted after the drop
        self.swapped_in[b] = true;
        cl[b] = if b_state == RowState::Upper {
            self.up[b]
        } else {
            self.lo[b]
        };
        if !self.frozen_matrix(false, &mut unused) {
            return Pivot::Done(b);
        }
        self.solve_rhs();
        for r in 0..rows {
            if self.state[r].is_active() {
                self.nu[r] += self.rhs[n + r];
            }
        }
        Pivot::Done(b)
    }

    /// Algorithm 1 (`iterative`): Newton iterations on the KKT conditions of the
    /// nominal active set at `p_pert`, started from the first-order estimate,
    /// with the constraint functions and derivatives re-evaluated at each
    /// iterate. [`ApproximationStatus::Converged`] when the KKT residual of that
    /// active set is below `kkt_tol` and the point is admissible with consistent
    /// multiplier signs; [`ApproximationStatus::ConvergedWrongActiveSet`] when
    /// the residual is small but a row outside the active set is violated (or a
    /// multiplier has the wrong sign).
    ///
    /// ```
    /// # include!("sensitivity/doc_thesis.rs");
    /// # fn main() {
    /// let (t, _, mut s) = nominal();
    /// let mut a = s.new_approximation();
    /// s.iterative(&t, &[2.5], &mut a).unwrap(); // keeps g2 inactive: (2.5, 2) violates it
    /// assert!(!a.is_success() && !a.admissible && (a.w[1] - 2.0).abs() < 1e-8);
    /// # }
    /// ```
    pub fn iterative<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        p_pert: &[f64],
        out: &mut Approximation,
    ) -> Result<(), SensitivityError> {
        self.newton(problem, p_pert, out, false, Start::FirstOrder)
    }

    /// Algorithm 2 (`iterative+`): Newton iterations at `p_pert` with active-set
    /// updates from the constraint functions and the multipliers, LICQ handling
    /// (rows whose gradients are dependent on the active ones are removed, in
    /// priority order: equalities and nominally active rows first, then added
    /// rows by decreasing violation) and a certified result. See the
    /// [module documentation](self).
    ///
    /// ```
    /// # include!("sensitivity/doc_thesis.rs");
    /// # fn main() {
    /// let (t, _, mut s) = nominal();
    /// let mut a = s.new_approximation();
    /// s.iterative_plus(&t, &[2.5], &mut a).unwrap(); // adds g2 on the way
    /// assert!(a.is_success() && (a.w[0] - 2.5).abs() < 1e-9 && (a.w[1] - 1.0).abs() < 1e-9);
    /// assert!(a.active_set_changes >= 1);
    /// # }
    /// ```
    pub fn iterative_plus<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        p_pert: &[f64],
        out: &mut Approximation,
    ) -> Result<(), SensitivityError> {
        let start = match self.settings.iterative_start {
            IterativeStart::FirstOrder => Start::FirstOrder,
            IterativeStart::Directional => Start::Path,
            IterativeStart::Auto if self.nominal_is_vertex() => Start::Path,
            IterativeStart::Auto => Start::FirstOrder,
        };
        self.newton(problem, p_pert, out, true, start)?;
        if self.settings.iterative_start == IterativeStart::Auto
            && start == Start::FirstOrder
            && !out.is_success()
        {
            // the active set changed more than the Newton-type steps could follow
            self.newton(problem, p_pert, out, true, Start::PathAfterFailure)?;
        }
        Ok(())
    }

    /// Assembles and factors the working matrix at the current iterate (hv, jv
    /// current) with `state`.
    fn factor_current(&mut self) -> bool {
        self.set_pattern(WORK);
        self.fac[WORK].assemble(&self.hv, &self.jv, &self.pdiag);
        self.factor_assembled(WORK)
    }

    /// The Newton-type matrix of the frozen iteration for `state`: the nominal
    /// factorization when `state` is the nominal active set; the working one
    /// when it was factored for `state` in this call; else the nominal or
    /// working factorization bordered with the changed rows (whichever needs
    /// fewer columns, at most [`SensitivitySettings::max_low_rank_rows`]); else
    /// a refactorization of the working matrix with the nominal Hessian and the
    /// Jacobian at the iterate (with the LICQ handling of iterative+). `false`
    /// when no matrix with the correct inertia was found.
    fn frozen_matrix(&mut self, update: bool, removed: &mut usize) -> bool {
        let rows = self.rows();
        if update && self.vertex_edge_pivot(true) {
            // a drop at a vertex onto an edge without curvature: a pivot instead
            self.dropped.clear();
        }
        let same =
            |f: &Factor, st: &[RowState]| (0..rows).all(|r| f.active[r] == st[r].is_active());
        let bases: &[usize] = if self.matrix_at_iterate {
            &[WORK]
        } else {
            &[WORK, NOMINAL]
        };
        for &i in bases {
            if self.fac[i].valid && same(&self.fac[i], &self.state) {
                self.cur = i;
                self.border.q = 0;
                return true;
            }
        }
        if self.border.cap > 0 {
            let q0 = if self.matrix_at_iterate {
                usize::MAX
            } else {
                self.border_columns(NOMINAL)
            };
            let qw = if self.fac[WORK].valid {
                self.border_columns(WORK)
            } else {
                usize::MAX
            };
            // prefer the working matrix (its Jacobian is closer) on a tie
            let base = if qw <= q0 { WORK } else { NOMINAL };
            let licq = if update { Some(&mut *removed) } else { None };
            if q0.min(qw) != usize::MAX && self.border_setup(base, licq) {
                return true;
            }
        }
        if !self.matrix_at_iterate {
            self.hv.copy_from_slice(&self.hv0);
        }
        if update && self.compact_work && !self.added.is_empty() {
            self.screen_added(removed);
        }
        let mut ok = self.factor_current();
        if !ok && update && !self.added.is_empty() {
            ok = self.licq_fix(removed);
        }
        if !ok && update && self.vertex_edge_pivot(false) {
            // the matrix of the pivoted active set (which keeps the working matrix's
            // validity to itself: this one failed)
            self.dropped.clear();
            return self.frozen_matrix(update, removed);
        }
        self.fac[WORK].valid = ok;
        ok
    }

    /// iterative+: the matrix failed after this step dropped rows at a vertex (as many
    /// independent active rows as variables), or (`regular`, before any matrix is tried)
    /// one row dropped there opens an edge without curvature (`dᵀHd` with the Newton-type
    /// matrix's Hessian; the primal shift of a zero pivot, in a factorization or in the
    /// border's base, hides it, and the step along the edge was of the size of 1/δ): the
    /// Newton-type step along that edge is undefined. The row with the most
    /// negative scaled multiplier leaves alone (the other dropped rows are restored with
    /// their multipliers, for later steps); when that leaves one row fewer than
    /// variables, the inactive row that first blocks along the edge (the linearization at
    /// the iterate, ratio test) enters in its place: a primal pivot, as in
    /// [`Sensitivity::vertex_primal_pivot`] of the directional homotopy, without the
    /// move (the next Newton-type step makes it). When rows were also added, the
    /// restored rows make room for them by the dual exchange
    /// ([`Sensitivity::exchange_surplus_added`]). Returns whether the active set changed
    /// (the caller builds the matrix again).
    fn vertex_edge_pivot(&mut self, regular: bool) -> bool {
        let (n, rows) = (self.n, self.rows());
        if self.dropped.is_empty() || (regular && self.dropped.len() > 1) {
            return false;
        }
        let active = (0..rows).filter(|&r| self.state[r].is_active()).count();
        // (the LICQ handling may have deferred added rows again)
        let added = self
            .added
            .iter()
            .filter(|&&r| self.state[r].is_active())
            .count();
        let before = active + self.dropped.len() - added;
        if before != n || active >= n || (regular && active + 1 != n) {
            return false;
        }
        // the row that leaves: the most negative multiplier (scaled, with its side)
        let side = |st: RowState| if st == RowState::Upper { 1.0 } else { -1.0 };
        let mut k_out = 0;
        let mut worst = f64::INFINITY;
        for (k, &(r, st, nu)) in self.dropped.iter().enumerate() {
            let v = side(st) * nu * self.nu_scale[r];
            if v < worst {
                worst = v;
                k_out = k;
            }
        }
        let (j, j_state, _) = self.dropped[k_out];
        for (k, &(r, st, nu)) in self.dropped.iter().enumerate() {
            if k != k_out {
                self.state[r] = st;
                self.nu[r] = nu;
            }
        }
        let active = active + self.dropped.len() - 1;
        if active > n {
            // rows were added too: they enter by exchanges
            if !self.exchange_surplus_added() {
                self.undo_restored(k_out);
                return false;
            }
            self.refresh_step_rhs();
            return true;
        }
        if active == n {
            self.refresh_step_rhs();
            return true;
        }
        // the edge: orthogonal to the other active gradients, row j into its interior
        let mut sc = core::mem::take(&mut self.licq);
        sc.reset(n);
        let mut independent = true;
        for r in 0..rows {
            if self.state[r].is_active() {
                self.row_gradient(r, &self.jv, &mut sc.v);
                let (n0, n1) = sc.gs.project(&mut sc.v);
                if n1 > EXACT_DEPENDENCE * n0 {
                    sc.gs.accept(&sc.v, n1);
                } else {
                    independent = false;
                }
            }
        }
        self.row_gradient(j, &self.jv, &mut sc.v);
        let g = sc.gs.project(&mut sc.v);
        let d = &mut sc.v;
        // ∇c_j·d = ‖d‖² for the projected gradient d: scale so that row j moves by −σ
        let dd: f64 = d.iter().map(|x| x * x).sum();
        if !independent || !(g.1 > EXACT_DEPENDENCE * g.0) || !(dd > 0.0) {
            self.licq = sc;
            self.undo_restored(k_out);
            return false;
        }
        let scale = -side(j_state) / dd;
        for x in d.iter_mut() {
            *x *= scale;
        }
        if regular {
            // the matrix was factored (a primal shift hides a zero curvature): the
            // curvature along the edge decides, dᵀHd against the Hessian's scale
            // the Hessian of the Newton-type matrix
            let hv = if self.matrix_at_iterate {
                &self.hv
            } else {
                &self.hv0
            };
            if edge_curvature(&self.hstruct, hv, d) > 0.0 {
                self.licq = sc;
                return false;
            }
        }
        // J d at the iterate, every row
        self.rows_along(d);
        self.licq = sc;
        let best = self.first_blocking_row(j, &self.c);
        let Some((b, b_state, _)) = best else {
            self.undo_restored(k_out);
            return false;
        };
        self.state[b] = b_state;
        self.nu[b] = 0.0;
        // b replaces j: its border column is pivoted after the drop
        self.swapped_in[b] = true;
        self.refresh_step_rhs();
        true
    }

    /// Takes the dropped rows that [`Sensitivity::vertex_edge_pivot`] restored (all but
    /// `k_out`) out again: a pivot that does not happen leaves the step's drops as they were.
    fn undo_restored(&mut self, k_out: usize) {
        for k in 0..self.dropped.len() {
            if k != k_out {
                let r = self.dropped[k].0;
                self.state[r] = RowState::Inactive;
                self.nu[r] = 0.0;
            }
        }
    }

    /// The Newton-type step's right-hand side `−[∇f + Jᵀν; cₐ − bₐ]` again, after the
    /// active set or the multipliers changed in the middle of a step (the gradient and
    /// the Jacobian are those of the iterate).
    fn refresh_step_rhs(&mut self) {
        let n = self.n;
        self.stationarity();
        for v in &mut self.rhs[..n] {
            *v = -*v;
        }
        self.step_rows_rhs();
    }

    /// The LICQ handling of a refactorization with a compact working matrix (few active
    /// rows): the rows this step added are taken by decreasing violation, and one whose
    /// gradient (at the iterate) the active rows and the added ones before it span to
    /// within [`SensitivitySettings::licq_tol`] (its squared remaining part against its
    /// squared norm, Gram–Schmidt) is deferred to a later step, as in the border
    /// (`border_setup`), including its rule for rows deferred at consecutive steps. The
    /// non-pivoting factorization's zero-pivot test alone misses such nearly dependent
    /// rows, and the step through them is huge.
    fn screen_added(&mut self, removed: &mut usize) {
        let (n, rows) = (self.n, self.rows());
        let mut sc = core::mem::take(&mut self.licq);
        sc.reset(n);
        for r in 0..rows {
            if self.state[r].is_active() && !self.added.contains(&r) {
                self.row_gradient(r, &self.jv, &mut sc.v);
                let (n0, n1) = sc.gs.project(&mut sc.v);
                if n1 > 1e-12 * n0 && n1 > 0.0 {
                    sc.gs.accept(&sc.v, n1);
                }
            }
        }
        let mut added = core::mem::take(&mut self.added);
        let viol = |s: &Self, r: usize| (s.c[r] - s.up[r]).max(s.lo[r] - s.c[r]);
        added.sort_unstable_by(|&a, &b| viol(self, b).total_cmp(&viol(self, a)));
        for (k, &r) in added.iter().enumerate() {
            self.row_gradient(r, &self.jv, &mut sc.v);
            let (n0, n1) = sc.gs.project(&mut sc.v);
            let overdue = self.deferred_at[r] != usize::MAX
                && self.deferred_at[r] + 1 == self.step
                && self.deferred_runs[r] >= DEFERRALS_BEFORE_ENTRY;
            // licq_tol bounds the squared remaining part against the squared norm
            if k > 0 && !overdue && !(n1 * n1 > self.settings.licq_tol * (n0 * n0)) {
                self.state[r] = RowState::Inactive;
                self.nu[r] = 0.0;
                record_deferral(&mut self.deferred_at, &mut self.deferred_runs, self.step, r);
                self.deferrals += 1;
                *removed += 1;
                continue;
            }
            if n1 > 0.0 {
                sc.gs.accept(&sc.v, n1);
            }
            sc.rows.push(r);
        }
        // the kept rows, in the screen's order, in the list's buffer
        added.clear();
        added.extend_from_slice(&sc.rows);
        self.added = added;
        self.licq = sc;
    }

    fn newton<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        p_pert: &[f64],
        out: &mut Approximation,
        update: bool,
        start: Start,
    ) -> Result<(), SensitivityError> {
        // start: the first-order estimate, or the end of the directional homotopy
        if start == Start::PathAfterFailure {
            // p_pert checked by the failed call, whose counters go on
            let (st, pieces, ch) = self.homotopy();
            if st != ApproximationStatus::Estimate {
                // `out` keeps the failed call's result; the path's work is counted
                out.factorizations = self.n_factor;
                out.solves = self.n_solve;
                return Ok(());
            }
            out.homotopy_pieces = pieces;
            out.active_set_changes = ch;
        } else {
            self.check_p(p_pert, out)?;
            out.homotopy_pieces = 0;
            out.active_set_changes = 0;
            if start == Start::Path {
                let (st, pieces, ch) = self.homotopy();
                if st == ApproximationStatus::Estimate {
                    out.homotopy_pieces = pieces;
                    out.active_set_changes = ch;
                }
            }
        }
        let path_changes = out.active_set_changes;
        if out.homotopy_pieces == 0 {
            self.predict();
            self.state.copy_from_slice(&self.state0);
        }
        // from the path's end the corrector is a sequence of quadratic models solved by
        // the homotopy (`path_step`), not the Newton-type steps below
        let path_mode = out.homotopy_pieces > 0;
        self.matrix_at_iterate = false;
        out.method = if update {
            Method::IterativePlus
        } else {
            Method::Iterative
        };
        let (n, m, rows) = (self.n, self.m, self.rows());
        let tol = self.settings.kkt_tol;
        let ftol = self.settings.feasibility_tol;

        let mut changes = 0;
        let mut removed = 0;
        let mut status = ApproximationStatus::MaxIterations;
        let mut iters = 0;

        // Newton-type iteration on the factorization at the nominal point (no
        // Hessian evaluations; active-set changes bordered or refactorized, see
        // `frozen_matrix`); switches to exact Newton (re-evaluated Hessian and
        // Jacobian) when the residual does not contract by half.
        let mut exact = !self.settings.frozen_matrix;
        // nothing of an earlier call is reused but the nominal factorization
        self.border.q = 0;
        self.secant_k = 0;
        self.deferred_at.fill(usize::MAX);
        self.deferred_runs.fill(0);
        self.swapped_in.fill(false);
        self.deferrals = 0;
        self.step = 0;
        self.factor_budget = self
            .n_factor
            .saturating_add(self.settings.max_factorizations);
        self.budget_hit = false;
        self.fac[WORK].valid = false;
        self.cur = NOMINAL;
        let mut res_prev = f64::INFINITY;
        let mut bt = Backtracking::new();
        let mut have_matrix = false; // a matrix for `state` is set up
        let mut jv_current = false; // jv holds the Jacobian at the iterate
        let mut evaluated;
        // iterative+: drop rows with the certificate's sign tolerance (see below)
        let mut strict_signs = false;
        loop {
            self.step += 1;
            evaluated = false;
            self.cached_stat = None;
            self.cached_viol = None;
            if path_mode {
                match self.path_step(problem, p_pert, &mut iters, &mut changes) {
                    PathStep::Continue => continue,
                    PathStep::Done(st) => {
                        status = st;
                        evaluated = st != ApproximationStatus::EvaluationError;
                        jv_current = evaluated;
                        break;
                    }
                    PathStep::Stopped(st) => {
                        // the certificate evaluates at the returned point
                        status = st;
                        evaluated = false;
                        jv_current = false;
                        break;
                    }
                }
            }
            // evaluate at the iterate (c, jv, grad; hv below); jv and grad are
            // checked through the stationarity below (a non-finite entry makes
            // it non-finite), not by passes of their own
            let w = core::mem::take(&mut self.w);
            let ev = self.eval_rows(problem, &w, p_pert, false);
            self.w = w;
            if ev.is_err() {
                // a step out of the functions' domain: halved like a growing residual
                if iters > 0 && bt.halve() {
                    self.backtrack(bt.alpha);
                    continue;
                }
                status = ApproximationStatus::EvaluationError;
                break;
            }
            problem.gradient(&self.w, p_pert, &mut self.grad);
            evaluated = true;
            let changes_before = changes;
            // active-set update (iterative+)
            let mut changed = false;
            self.added.clear();
            self.dropped.clear();
            if update {
                let numax = self.scaled_numax(&self.nu);
                // relative to the multipliers' size (noise of the iterates), or the
                // certificate's own absolute tolerance once a converged point failed it
                // (multipliers times their `nu_scale`)
                let mtol = if strict_signs {
                    self.settings.multiplier_tol
                } else {
                    self.settings.multiplier_tol * (1.0 + numax)
                };
                for r in 0..rows {
                    match self.state[r] {
                        RowState::Inactive => {
                            if self.c[r] > self.up[r] + slack_tol(ftol, self.up[r]) {
                                self.state[r] = RowState::Upper;
                                self.added.push(r);
                            } else if self.c[r] < self.lo[r] - slack_tol(ftol, self.lo[r]) {
                                self.state[r] = RowState::Lower;
                                self.added.push(r);
                            }
                        }
                        RowState::Upper if self.nu[r] * self.nu_scale[r] < -mtol => {
                            self.dropped.push((r, RowState::Upper, self.nu[r]));
                            self.state[r] = RowState::Inactive;
                            self.nu[r] = 0.0;
                            changed = true;
                        }
                        RowState::Lower if self.nu[r] * self.nu_scale[r] > mtol => {
                            self.dropped.push((r, RowState::Lower, self.nu[r]));
                            self.state[r] = RowState::Inactive;
                            self.nu[r] = 0.0;
                            changed = true;
                        }
                        _ => {}
                    }
                }
                if !self.added.is_empty() {
                    changed = true;
                }
                if changed {
                    changes += 1;
                    if changes > self.settings.max_active_set_changes {
                        status = ApproximationStatus::ActiveSetLimit;
                        // the residual is not computed yet: the certificate evaluates
                        evaluated = false;
                        break;
                    }
                }
            }
            // residual of the current active set: ∇f + Jᵀν from the Jacobian's entries
            // when this step needs them (a new matrix), else from Jᵀν directly
            let by_product = if self.transpose_product && !(exact || changed || !have_matrix) {
                self.stationarity_by_product(problem, p_pert)
            } else {
                None
            };
            let stat = match by_product {
                Some(v) => {
                    jv_current = false;
                    v
                }
                None => {
                    problem.jacobian_values(&self.w, p_pert, &mut self.jv[..self.nnz_j]);
                    jv_current = true;
                    // a twin swap needs the gradients at the iterate (a new matrix: `changed`)
                    // (more active rows than variables: the added rows enter by exchanges;
                    // else a twin swap or a vertex exchange of a row deferred before)
                    if update
                        && !self.added.is_empty()
                        && !self.exchange_surplus_added()
                        && self.deferrals > 0
                        && !self.swap_dependent_added()
                    {
                        self.exchange_dependent_added();
                    }
                    self.stationarity()
                }
            };
            // a non-finite jv (Jᵀν) or grad entry makes an entry of ∇f + Jᵀν, hence
            // the sum, non-finite (`max_abs` ignores NaN)
            let sum: f64 = self.rhs[..n].iter().sum();
            let jac_finite = if jv_current {
                self.jv.iter().all(|v| v.is_finite())
            } else {
                self.corr[..n].iter().all(|v| v.is_finite())
            };
            if !sum.is_finite() && (!jac_finite || self.grad.iter().any(|v| !v.is_finite())) {
                if iters > 0 && bt.halve() {
                    changes = changes_before;
                    self.backtrack(bt.alpha);
                    continue;
                }
                // as a failed evaluation before: the certificate re-evaluates
                status = ApproximationStatus::EvaluationError;
                evaluated = false;
                break;
            }
            self.cached_stat = Some(stat);
            let mut res = stat;
            let rows_res = self.active_row_residual();
            if rows_res > res {
                res = rows_res;
            }
            // globalization: a step that multiplies the residual by more than
            // BACKTRACK_GROWTH is halved (from the iterate it started from, with its
            // active set), up to MAX_BACKTRACKS times
            if iters > 0
                && res > tol
                && res_prev.is_finite()
                && !(res <= BACKTRACK_GROWTH * res_prev)
                && bt.halve()
            {
                changes = changes_before;
                self.backtrack(bt.alpha);
                continue;
            }
            bt.accept();
            if !changed && res <= tol {
                let viol = self.violation();
                self.cached_viol = Some(viol);
                let feasible = viol.2;
                let signs_ok = self.multiplier_signs_ok(&self.state);
                if update && !signs_ok && !strict_signs {
                    // a multiplier has the wrong sign beyond the certificate's tolerance
                    // but within the relative drop tolerance: drop its row (at the same
                    // point, re-evaluated) and go on instead of failing
                    strict_signs = true;
                    continue;
                }
                status = if feasible && signs_ok {
                    ApproximationStatus::Converged
                } else {
                    ApproximationStatus::ConvergedWrongActiveSet
                };
                break;
            }
            if iters >= self.settings.max_iter {
                break;
            }
            iters += 1;
            if !exact && !changed && res > 0.5 * res_prev {
                exact = true;
            }
            res_prev = res;
            // Newton(-type) step: [H Jₐᵀ; Jₐ 0] [Δw; Δν] = −[∇f + Jᵀν; cₐ − bₐ]
            if exact {
                problem.hessian_values(&self.w, p_pert, 1.0, &self.nu[..m], &mut self.hv);
                if self.hv.iter().any(|v| !v.is_finite()) {
                    status = ApproximationStatus::EvaluationError;
                    break;
                }
            }
            // right-hand side −[∇f + Jᵀν; cₐ − bₐ] (the stationarity is still in
            // rhs[..n] from the residual above), before the matrix: a border
            // solves it along with its new columns
            for v in &mut self.rhs[..n] {
                *v = -*v;
            }
            self.step_rows_rhs();
            let removed_before = removed;
            let mut ok = true;
            // this step's matrix is the previous step's (the secant memory holds)
            let same_matrix = !exact && !changed && have_matrix;
            if (exact || changed || !have_matrix) && !jv_current {
                // exact Newton from this step on: the matrix needs the Jacobian
                problem.jacobian_values(&self.w, p_pert, &mut self.jv[..self.nnz_j]);
                jv_current = true;
                if self.jv.iter().any(|v| !v.is_finite()) {
                    status = ApproximationStatus::EvaluationError;
                    evaluated = false;
                    break;
                }
            }
            if exact {
                ok = self.factor_current();
                if !ok && update && !self.added.is_empty() {
                    ok = self.licq_fix(&mut removed);
                }
                have_matrix = false;
            } else if changed || !have_matrix {
                ok = self.frozen_matrix(update, &mut removed);
                have_matrix = ok;
            }
            if !ok {
                status = ApproximationStatus::SingularKkt;
                break;
            }
            if removed != removed_before {
                // the LICQ handling took rows out again
                self.step_rows_rhs();
            }
            self.solve_rhs_refined(false);
            if !exact {
                self.secant_step(same_matrix);
            }
            self.back_w.copy_from_slice(&self.w);
            self.back_nu.copy_from_slice(&self.nu);
            self.back_state.copy_from_slice(&self.state);
            self.back_step.copy_from_slice(&self.rhs);
            for i in 0..n {
                self.w[i] += self.rhs[i];
            }
            for r in 0..rows {
                self.nu[r] = if self.state[r].is_active() {
                    self.nu[r] + self.rhs[n + r]
                } else {
                    0.0
                };
            }
        }
        self.factor_budget = usize::MAX;
        if self.budget_hit && status != ApproximationStatus::Converged {
            status = ApproximationStatus::FactorizationLimit;
        }
        // second-order check of the final active set
        let mut second = SecondOrder::NotChecked;
        if status == ApproximationStatus::Converged && !self.primal_dual_finite() {
            // ν (or w) overflowed on the way: the residual's `max_abs` skips NaN, so
            // this is no KKT point whatever the residual said
            status = ApproximationStatus::NonFiniteResult;
        }
        if status == ApproximationStatus::Converged {
            if self.settings.exact_second_order_check {
                if !jv_current {
                    problem.jacobian_values(&self.w, p_pert, &mut self.jv[..self.nnz_j]);
                }
                problem.hessian_values(&self.w, p_pert, 1.0, &self.nu[..m], &mut self.hv);
                if self.hv.iter().chain(&self.jv).all(|v| v.is_finite()) {
                    // c, jv are those of the returned point (evaluated above)
                    let pd = self.factor_current();
                    second = if pd {
                        SecondOrder::PositiveDefinite { exact: true }
                    } else {
                        // a KKT point, but not a certified minimum: a saddle point or a
                        // maximum on the active set (or dependent active rows there)
                        status = ApproximationStatus::NotAMinimum;
                        SecondOrder::NotPositiveDefinite { exact: true }
                    };
                } else {
                    // the requested check cannot be made
                    status = ApproximationStatus::EvaluationError;
                }
            } else {
                // the matrix of the last step (or the nominal one) belongs to
                // the final active set: steps are taken only with the correct
                // inertia (a factorization's, or a border's from its `G`)
                second = SecondOrder::PositiveDefinite { exact: false };
            }
        }
        out.status = status;
        out.iterations = iters;
        out.backtracks = bt.total;
        out.active_set_changes = changes + path_changes;
        out.licq_removed = removed;
        self.certify_with(problem, p_pert, out, evaluated)?;
        out.second_order = second;
        if out.status == ApproximationStatus::Converged && !out.admissible {
            out.status = ApproximationStatus::ConvergedWrongActiveSet;
        }
        Ok(())
    }

    /// The iterate `alpha` of the way along the last step from where it started, with
    /// that point's active set (backtracking of the iterative schemes). The evaluation
    /// it replaces does not count as a step of the deferral rule, and the secant memory,
    /// which holds steps taken in full, restarts.
    fn backtrack(&mut self, alpha: f64) {
        let (n, rows) = (self.n, self.rows());
        self.state.copy_from_slice(&self.back_state);
        for i in 0..n {
            self.w[i] = self.back_w[i] + alpha * self.back_step[i];
        }
        for r in 0..rows {
            self.nu[r] = if self.state[r].is_active() {
                self.back_nu[r] + alpha * self.back_step[n + r]
            } else {
                0.0
            };
        }
        self.step -= 1;
        self.secant_k = 0;
    }

    /// Turns the frozen-matrix step `z = −M⁻¹ F` in `rhs` into the good-Broyden step
    /// of the secant memory (Kelley's limited-memory form, with `M` as the initial
    /// inverse): `z ← z + s_{j+1} (s_jᵀ z)/‖s_j‖²` for the stored steps, then
    /// `s_k = z / (1 − s_{k−1}ᵀ z/‖s_{k−1}‖²)`; stores the step taken. The memory
    /// restarts with this step when the matrix is new (`same_matrix = false`), the
    /// memory is full, or the update is ill-conditioned (the denominator below
    /// 0.1 in magnitude).
    fn secant_step(&mut self, same_matrix: bool) {
        let cap = self.settings.broyden_memory;
        if cap == 0 {
            return;
        }
        let (n, rows) = (self.n, self.lo.len());
        let dim = n + rows;
        // the multipliers of inactive rows are not unknowns of the step
        for r in 0..rows {
            if !self.state[r].is_active() {
                self.rhs[n + r] = 0.0;
            }
        }
        let dot = |a: &[f64], b: &[f64]| -> f64 { a.iter().zip(b).map(|(x, y)| x * y).sum() };
        let k = if same_matrix && self.secant_k < cap {
            self.secant_k
        } else {
            0
        };
        let z = &mut self.rhs[..dim];
        let (mem, norm2) = (&mut self.secant_steps, &self.secant_norm2);
        let (stored, slot) = mem.split_at_mut(k * dim);
        let slot = &mut slot[..dim];
        slot.copy_from_slice(z);
        let mut restart = k == 0;
        if k > 0 {
            for j in 0..k - 1 {
                let c = dot(&stored[j * dim..(j + 1) * dim], slot) / norm2[j];
                let next = &stored[(j + 1) * dim..(j + 2) * dim];
                for (v, &s) in slot.iter_mut().zip(next) {
                    *v += c * s;
                }
            }
            let d = 1.0 - dot(&stored[(k - 1) * dim..k * dim], slot) / norm2[k - 1];
            if d.is_finite() && d.abs() >= 0.1 {
                for v in slot.iter_mut() {
                    *v /= d;
                }
                z.copy_from_slice(slot);
            } else {
                restart = true;
            }
        }
        let (first, _) = mem.split_at_mut(dim);
        let s = if restart {
            first.copy_from_slice(z);
            0
        } else {
            k
        };
        let norm = dot(z, z);
        if norm > 0.0 && norm.is_finite() {
            self.secant_norm2[s] = norm;
            self.secant_k = s + 1;
        } else {
            self.secant_k = 0;
        }
    }

    /// rhs[n..] ← the row residuals `bₐ − cₐ` of the active rows (0 elsewhere).
    fn step_rows_rhs(&mut self) {
        let n = self.n;
        for r in 0..self.lo.len() {
            self.rhs[n + r] = match self.state[r] {
                RowState::Upper => self.up[r] - self.c[r],
                RowState::Lower | RowState::Equality => self.lo[r] - self.c[r],
                RowState::Inactive => 0.0,
            };
        }
    }

    /// iterative+: the most violated of this step's added rows that was deferred at the
    /// step before (the candidate of a twin swap or an exchange).
    fn redeferred_candidate(&self) -> Option<usize> {
        let step = self.step;
        let viol = |r: usize| (self.c[r] - self.up[r]).max(self.lo[r] - self.c[r]);
        self.added
            .iter()
            .copied()
            .filter(|&r| self.deferred_at[r] != usize::MAX && self.deferred_at[r] + 1 == step)
            .max_by(|&a, &b| viol(a).total_cmp(&viol(b)))
    }

    /// iterative+: a row that is violated again right after it was deferred, and whose
    /// gradient at the nominal point is parallel to an active inequality row's with a
    /// nonzero multiplier (its twin: the part of `∇c_r` off the direction of `∇c_j` at most
    /// [`SensitivitySettings::dependent_tol`] of its norm), replaces that row: the twin
    /// leaves, and `ν_r = ν_j (∇c_j·∇c_r)/‖∇c_r‖²` at the iterate (the least-squares
    /// carry-over of `ν_j ∇c_j`, exact where the gradients are parallel there too) when
    /// `ν_r` has the sign of the side r enters at — the ratio test of a dual active-set
    /// step (Goldfarb–Idnani) for one dependent row. A row removed from the nominal active
    /// set as its twin's duplicate ([`ActiveSetReport::dependent`]) that binds after the
    /// perturbation (other curvature) was deferred again and again until the iteration
    /// limit. Rows that only several active rows span together (a check point between two
    /// close ones), and twins of equality rows or of rows with a zero multiplier, keep the
    /// deferral: swapping a row for one of several spanning neighbours by the general
    /// ratio test cost the refined SCARA4 plan one of its ten test re-plans and the TX90L
    /// plan one of its five (a row spanned exactly, as at a vertex, enters by
    /// [`Sensitivity::exchange_dependent_added`]). One swap per step (the most violated candidate), after the
    /// Jacobian at the iterate is evaluated. Returns whether a row swapped.
    fn swap_dependent_added(&mut self) -> bool {
        if self.settings.dependent_tol == 0.0 {
            return false;
        }
        let n = self.n;
        let Some(r) = self.redeferred_candidate() else {
            return false;
        };
        let mut sc = core::mem::take(&mut self.licq);
        sc.reset(n);
        let (gr, gj, hr, hj) = (&mut sc.gr, &mut sc.gj, &mut sc.hr, &mut sc.hj);
        self.row_gradient(r, &self.jv0, gr);
        // the gradient at the iterate, for the carry-over
        self.row_gradient(r, &self.jv, hr);
        let mr: f64 = hr.iter().map(|x| x * x).sum();
        let twin = if mr > 0.0 {
            self.find_twin(r, mr, gr, gj, hr, hj)
        } else {
            None
        };
        self.licq = sc;
        let Some((j, nu_r)) = twin else {
            return false;
        };
        self.nu[j] = 0.0;
        self.state[j] = RowState::Inactive;
        self.nu[r] = nu_r;
        self.swapped_in[r] = true;
        true
    }

    /// The active inequality row whose nominal gradient is parallel to row `r`'s (`gr`,
    /// squared norm `nr` computed here) to `dependent_tol`, and the multiplier `r` takes
    /// over from it at the iterate (`hr`, squared norm `mr`), when both signs allow: the
    /// search of [`Sensitivity::swap_dependent_added`]. `gj`, `hj` are scratch.
    fn find_twin(
        &self,
        r: usize,
        mr: f64,
        gr: &[f64],
        gj: &mut [f64],
        hr: &[f64],
        hj: &mut [f64],
    ) -> Option<(usize, f64)> {
        let tol = self.settings.dependent_tol;
        let rows = self.rows();
        let nr: f64 = gr.iter().map(|x| x * x).sum();
        let sigma = if self.c[r] > self.up[r] { 1.0 } else { -1.0 };
        for j in 0..rows {
            let side = match self.state[j] {
                RowState::Upper => 1.0,
                RowState::Lower => -1.0,
                _ => continue,
            };
            if self.added.contains(&j) {
                continue;
            }
            self.row_gradient(j, &self.jv0, gj);
            let nj: f64 = gj.iter().map(|x| x * x).sum();
            let d: f64 = gr.iter().zip(gj.iter()).map(|(a, b)| a * b).sum();
            // ‖∇c_r − α ∇c_j‖² = ‖∇c_r‖² − d²/‖∇c_j‖², α = d/‖∇c_j‖²
            if !(nj > 0.0 && nr - d * d / nj <= tol * tol * nr) {
                continue;
            }
            self.row_gradient(j, &self.jv, hj);
            let e: f64 = hr.iter().zip(hj.iter()).map(|(a, b)| a * b).sum();
            let nu_r = self.nu[j] * e / mr;
            // r enters at its violated side and j leaves: both multipliers of their sides
            if sigma * nu_r > 0.0 && side * self.nu[j] > 0.0 {
                return Some((j, nu_r));
            }
        }
        None
    }

    /// iterative+: the general form of [`Sensitivity::swap_dependent_added`] for a row that
    /// is violated again right after it was deferred and whose gradient at the iterate the
    /// active rows span exactly, `∇c_r = Σ_j α_j ∇c_j` (the part outside their span at most
    /// [`EXACT_DEPENDENCE`] of its norm: a vertex, where as many independent rows are active
    /// as there are variables, or linear rows). It enters at the side it violates, with
    /// the multiplier θ that the ratio test of a dual active-set step (Goldfarb–Idnani)
    /// allows: the active multipliers move as `ν_j − θ α_j`, which keeps `∇f + Jᵀν`, until
    /// the first inequality multiplier reaches zero; that row leaves. Without it a row at a
    /// vertex is deferred until it is overdue, enters, and the matrix is singular. Rows
    /// that several active rows only nearly span (check points close together on a refined
    /// plan, fractions 7e-9 … 5e-8 of the norm outside the span) keep the deferral: an
    /// exchange for one of the spanning neighbours lost re-plans there. `false` (nothing
    /// changed) without a candidate, when the dense work would exceed
    /// [`DEPENDENT_ROWS_MAX_WORK`], or when no inequality multiplier blocks (the entering
    /// row and the active ones cannot all hold: a locally infeasible linearization).
    fn exchange_dependent_added(&mut self) -> bool {
        let Some(r) = self.redeferred_candidate() else {
            return false;
        };
        let sigma = if self.c[r] > self.up[r] { 1.0 } else { -1.0 };
        let mut sc = core::mem::take(&mut self.licq);
        let done = self.exchange_row(r, sigma, &mut sc).is_some();
        self.licq = sc;
        if done {
            self.swapped_in[r] = true;
        }
        done
    }

    /// iterative+: when this step's additions make more rows active than there are
    /// variables (a vertex, as after the directional homotopy or at a minimum-time plan),
    /// the added rows enter at once by the dual exchange of
    /// [`Sensitivity::exchange_dependent_added`], most violated first, as long as the
    /// active rows outnumber the variables; an added row that no exchange admits stays for
    /// the LICQ handling of the factorization. Returns whether a row was exchanged.
    fn exchange_surplus_added(&mut self) -> bool {
        let (n, rows) = (self.n, self.rows());
        let mut active = (0..rows).filter(|&r| self.state[r].is_active()).count();
        if active <= n {
            return false;
        }
        let mut added = core::mem::take(&mut self.added);
        let viol = |s: &Self, r: usize| (s.c[r] - s.up[r]).max(s.lo[r] - s.c[r]);
        added.sort_unstable_by(|&a, &b| viol(self, b).total_cmp(&viol(self, a)));
        let mut sc = core::mem::take(&mut self.licq);
        // the other added rows, which take no part in the exchange's basis, in a buffer of
        // its own (sized in `new`: no allocation)
        let mut others = core::mem::take(&mut self.surplus);
        let mut any = false;
        let mut k = 0;
        while k < added.len() && active > n {
            let r = added[k];
            let sigma = if self.c[r] > self.up[r] { 1.0 } else { -1.0 };
            others.clear();
            others.extend(added.iter().copied().filter(|&a| a != r));
            self.added = others;
            let exchanged = self.exchange_row(r, sigma, &mut sc).is_some();
            others = core::mem::take(&mut self.added);
            if exchanged {
                self.swapped_in[r] = true;
                added.remove(k);
                active -= 1;
                any = true;
            } else {
                k += 1;
            }
        }
        self.surplus = others;
        self.licq = sc;
        self.added = added;
        any
    }

    /// The dual exchange of [`Sensitivity::exchange_dependent_added`] for row `r` entering
    /// at side `sigma` (+1 upper, −1 lower), in the scratch `sc`, with the Jacobian in `jv`
    /// (at the iterate, or the nominal one on the directional homotopy); the rows of
    /// `added` do not take part. Returns the row
    /// that left (`r` active with its multiplier, the leaving row inactive), `None` with
    /// nothing changed.
    fn exchange_row(&mut self, r: usize, sigma: f64, sc: &mut LicqScratch) -> Option<usize> {
        let (n, rows) = (self.n, self.rows());
        sc.reset(n);
        sc.rows.extend(
            (0..rows).filter(|&j| j != r && self.state[j].is_active() && !self.added.contains(&j)),
        );
        let k = sc.rows.len();
        if k == 0 || k as f64 * n as f64 * k.min(n) as f64 > DEPENDENT_ROWS_MAX_WORK {
            return None;
        }
        let jv = &self.jv;
        for &j in &sc.rows {
            self.row_gradient(j, jv, &mut sc.v);
            let (norm0, norm1) = sc.gs.project(&mut sc.v);
            if norm1 > EXACT_DEPENDENCE * norm0 {
                sc.gs.accept(&sc.v, norm1);
                sc.basis.push(j);
            }
        }
        self.row_gradient(r, jv, &mut sc.v);
        let (norm0, norm1) = sc.gs.project(&mut sc.v);
        if !(norm0 > 0.0 && norm1 <= EXACT_DEPENDENCE * norm0) {
            return None;
        }
        sc.alpha.clear();
        sc.alpha.extend_from_slice(sc.gs.coefficients());
        sc.gs.solve_r(&mut sc.alpha);
        self.apply_exchange(r, sigma, sc)
    }

    /// The exchange at a vertex of the directional homotopy: the row `r` entering at side
    /// `sigma` is spanned by the active rows (there are more of them with it than
    /// variables), and its coefficients on them solve `J_Aᵀ α = ∇c_r`, which the current
    /// matrix (that of the active set without `r`) gives with one solve:
    /// `K [x; α] = [∇c_r; 0]` has `x = 0` at a vertex. Replaces the Gram–Schmidt
    /// projection of [`Sensitivity::exchange_row`] (O(n³) per exchange; 38 % of a SCARA4
    /// minimum-time re-plan) by a solve; then the same ratio test.
    fn exchange_row_by_solve(
        &mut self,
        r: usize,
        sigma: f64,
        sc: &mut LicqScratch,
    ) -> Option<usize> {
        let (n, rows) = (self.n, self.rows());
        sc.reset(n);
        self.rhs.fill(0.0);
        self.row_gradient(r, &self.jv, &mut sc.v);
        self.rhs[..n].copy_from_slice(&sc.v);
        self.solve_rhs();
        sc.alpha.clear();
        for j in 0..rows {
            if j != r && self.state[j].is_active() {
                sc.basis.push(j);
                sc.alpha.push(self.rhs[n + j]);
            }
        }
        self.apply_exchange(r, sigma, sc)
    }

    /// The dual ratio test and update of an exchange: row `r` enters at side `sigma`, the
    /// active rows `sc.basis` with coefficients `sc.alpha` (`∇c_r = Σ α_j ∇c_j`) move their
    /// multipliers as `ν_j − σ t α_j`, and the first inequality row whose multiplier
    /// reaches zero leaves. Returns it; `None` (nothing changed) when none blocks.
    fn apply_exchange(&mut self, r: usize, sigma: f64, sc: &LicqScratch) -> Option<usize> {
        let (basis, alpha) = (&sc.basis, &sc.alpha);
        // ratio test: ν_j − σ t α_j keeps the sign of row j's side for t below ν_j / (σ α_j)
        let mut leave: Option<(usize, f64)> = None;
        for (i, &j) in basis.iter().enumerate() {
            let side = match self.state[j] {
                RowState::Upper => 1.0,
                RowState::Lower => -1.0,
                _ => continue,
            };
            let a = sigma * alpha[i];
            if side * a > 0.0 {
                let t = (self.nu[j] / a).max(0.0);
                if leave.is_none_or(|(_, tl)| t < tl) {
                    leave = Some((i, t));
                }
            }
        }
        let (l, t) = leave?;
        if !(t.is_finite() && alpha.iter().all(|a| a.is_finite())) {
            return None;
        }
        for (i, &j) in basis.iter().enumerate() {
            self.nu[j] -= sigma * t * alpha[i];
        }
        let j = basis[l];
        self.nu[j] = 0.0;
        self.state[j] = RowState::Inactive;
        self.state[r] = if sigma > 0.0 {
            RowState::Upper
        } else {
            RowState::Lower
        };
        self.nu[r] = sigma * t;
        Some(j)
    }

    /// LICQ handling after a failed factorization with newly added rows: factors
    /// the matrix without them, then borders it with them, keeping them by
    /// decreasing violation as long as their gradients are independent (the
    /// rank-revealing [`Sensitivity::border_setup`], no further factorization).
    /// When more rows were added than a border holds, re-adds them one by one by
    /// decreasing violation, refactorizing each time and keeping only those that
    /// leave the matrix regular; a lone added row is deferred at once (the failed
    /// factorization was the one with it: two factorizations fewer, which let a twin
    /// without the border converge within the budget). `true` when the final matrix is
    /// regular.
    fn licq_fix(&mut self, removed: &mut usize) -> bool {
        let mut added = core::mem::take(&mut self.added);
        for &r in &added {
            self.state[r] = RowState::Inactive;
        }
        let side = |s: &Self, r: usize| {
            if s.c[r] > s.up[r] {
                RowState::Upper
            } else {
                RowState::Lower
            }
        };
        let mut ok = self.factor_current();
        if ok && self.border.cap > 0 {
            self.fac[WORK].valid = true;
            for &r in &added {
                self.state[r] = side(self, r);
            }
            self.added = added;
            if self.border_columns(WORK) != usize::MAX && self.border_setup(WORK, Some(removed)) {
                return true;
            }
            // too many rows for a border: one by one below (on the same factorization)
            added = core::mem::take(&mut self.added);
            for &r in &added {
                self.state[r] = RowState::Inactive;
            }
            self.border.q = 0;
            self.cur = WORK;
        }
        let viol = |s: &Self, r: usize| (s.c[r] - s.up[r]).max(s.lo[r] - s.c[r]);
        added.sort_unstable_by(|&a, &b| viol(self, b).total_cmp(&viol(self, a)));
        if ok && added.len() == 1 {
            // the failed factorization had this row alone added: re-adding it would fail
            // the same way, and the matrix without it is factored
            let r = added[0];
            self.nu[r] = 0.0;
            record_deferral(&mut self.deferred_at, &mut self.deferred_runs, self.step, r);
            self.deferrals += 1;
            *removed += 1;
            // the list's buffer back, empty
            added.clear();
            self.added = added;
            return true;
        }
        for &r in &added {
            if !ok {
                break;
            }
            self.state[r] = side(self, r);
            if !self.factor_current() {
                self.state[r] = RowState::Inactive;
                self.nu[r] = 0.0;
                record_deferral(&mut self.deferred_at, &mut self.deferred_runs, self.step, r);
                self.deferrals += 1;
                *removed += 1;
                ok = self.factor_current();
            }
        }
        self.added = added;
        ok
    }
}

/// The default method order of [`Sensitivity::approximate`]: the first-order
/// estimate if it succeeds (admissible, and its active multipliers keep their signs: `p_pert`
/// within the admissible range of the nominal active set), else iterative+, else a
/// warm-started exact solve.
///
/// ```
/// assert_eq!(bahn_nlp::sensitivity::DEFAULT_ORDER.len(), 3);
/// ```
pub const DEFAULT_ORDER: [Method; 3] =
    [Method::FirstOrder, Method::IterativePlus, Method::ExactWarm];

impl Sensitivity {
    /// Tries the methods in `order` and stops at the first successful (admissible)
    /// result; [`Approximation::method`] says which one produced it. A
    /// [`Method::ExactWarm`] entry solves the problem at `p_pert` with `solver`,
    /// warm-started from the nominal primal-dual solution (skipped when `solver`
    /// is `None`); a [`Method::Qp`] entry whose model cannot be used
    /// ([`SensitivityError::QpNotConvex`], [`SensitivityError::QpTooLarge`],
    /// [`SensitivityError::QpSetup`]: properties of the method on this problem) is
    /// skipped the same way, with the error in [`Approximation::skipped`]. Errors of
    /// the caller's input (a `p_pert` or buffer of the wrong length, a non-finite
    /// `p_pert`, a `solver` of another problem) are returned. When no method
    /// succeeds, `out` holds the last attempt that ran and
    /// [`Approximation::is_success`] is `false`; when every method was skipped, its
    /// status is [`ApproximationStatus::NotAttempted`]. This is the call for re-planning.
    /// The sensitivity methods other than the QP do not allocate once a first call has
    /// sized their scratch (storage is made in [`Sensitivity::new`] and
    /// [`Sensitivity::new_approximation`], the LICQ handling's on first use), except
    /// for a compact working matrix of an active set none of the last 8 had
    /// (its symbolic analysis); the QP method builds a clarabel problem, and the exact
    /// fallback allocates its warm start and result like any solve.
    ///
    /// ```
    /// # include!("sensitivity/doc_thesis.rs");
    /// # fn main() {
    /// use bahn_nlp::sensitivity::{Method, DEFAULT_ORDER};
    /// let (t, mut solver, mut s) = nominal();
    /// let mut a = s.new_approximation();
    /// s.approximate(&t, &[2.5], &DEFAULT_ORDER, Some(&mut solver), &mut a).unwrap();
    /// // the first-order estimate is inadmissible there; iterative+ answers
    /// assert!(a.is_success() && a.method == Method::IterativePlus);
    /// # }
    /// ```
    pub fn approximate<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        p_pert: &[f64],
        order: &[Method],
        mut solver: Option<&mut crate::Solver>,
        out: &mut Approximation,
    ) -> Result<(), SensitivityError> {
        self.check_p(p_pert, out)?;
        // until a method runs, the buffer holds no result (not an earlier call's)
        out.status = ApproximationStatus::NotAttempted;
        out.admissible = false;
        out.max_violation = f64::INFINITY;
        out.worst_row = None;
        out.stationarity = f64::INFINITY;
        out.second_order = SecondOrder::NotChecked;
        out.skipped = None;
        for &method in order {
            match method {
                Method::FirstOrder => self.first_order(problem, p_pert, out)?,
                Method::Directional => self.directional(problem, p_pert, out)?,
                Method::Qp => match self.qp(problem, p_pert, out) {
                    Ok(()) => {}
                    // a model clarabel cannot take (a property of the method on this
                    // problem, not of the caller's input): try the next method; `out`
                    // keeps the previous attempt, `skipped` says why
                    Err(
                        e @ (SensitivityError::QpNotConvex { .. }
                        | SensitivityError::QpTooLarge { .. }
                        | SensitivityError::QpSetup { .. }),
                    ) => {
                        out.skipped = Some((Method::Qp, e));
                        continue;
                    }
                    Err(e) => return Err(e),
                },
                Method::Iterative => self.iterative(problem, p_pert, out)?,
                Method::IterativePlus => self.iterative_plus(problem, p_pert, out)?,
                Method::ExactWarm => match solver.as_deref_mut() {
                    Some(s) => self.exact_warm(problem, p_pert, s, out)?,
                    None => continue,
                },
            }
            if out.is_success() {
                return Ok(());
            }
        }
        Ok(())
    }

    /// A warm-started exact solve at `p_pert` from the nominal primal-dual solution
    /// (barrier [`SensitivitySettings::exact_warm_mu`]), certified like the other methods.
    /// It sets `solver`'s parameters to `p_pert` and leaves them there: call
    /// [`Solver::set_parameters`](crate::Solver::set_parameters) before using `solver` for
    /// another parameter vector.
    ///
    /// ```
    /// # include!("sensitivity/doc_thesis.rs");
    /// # fn main() {
    /// let (t, mut solver, mut s) = nominal();
    /// let mut a = s.new_approximation();
    /// s.exact_warm(&t, &[2.5], &mut solver, &mut a).unwrap();
    /// assert!(a.is_success() && (a.w[0] - 2.5).abs() < 1e-7 && (a.w[1] - 1.0).abs() < 1e-7);
    /// # }
    /// ```
    pub fn exact_warm<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        p_pert: &[f64],
        solver: &mut crate::Solver,
        out: &mut Approximation,
    ) -> Result<(), SensitivityError> {
        self.check_p(p_pert, out)?;
        let (n, m) = (self.n, self.m);
        solver.set_parameters(p_pert)?;
        let mut zl = vec![0.0; n];
        let mut zu = vec![0.0; n];
        for (k, &j) in self.bvar.iter().enumerate() {
            let v = self.nu0[m + k];
            if v >= 0.0 {
                zu[j] = v;
            } else {
                zl[j] = -v;
            }
        }
        let start = crate::WarmStart {
            w: self.w0.clone(),
            lambda: Some(self.nu0[..m].to_vec()),
            z_lower: Some(zl),
            z_upper: Some(zu),
            mu: Some(self.settings.exact_warm_mu),
        };
        let r = solver.solve_warm(problem, &start)?;
        self.w.copy_from_slice(&r.w);
        self.nu[..m].copy_from_slice(&r.lambda);
        for (k, &j) in self.bvar.iter().enumerate() {
            self.nu[m + k] = r.z_upper[j] - r.z_lower[j];
        }
        out.method = Method::ExactWarm;
        out.homotopy_pieces = 0;
        out.status = if r.status.is_success() {
            ApproximationStatus::Converged
        } else {
            ApproximationStatus::ExactSolveFailed
        };
        out.iterations = r.iterations;
        out.backtracks = 0;
        out.active_set_changes = 0;
        out.licq_removed = 0;
        self.certify(problem, p_pert, out)
    }
}
