//! Solver settings with the published Wächter–Biegler defaults.

use crate::NlpError;

/// Barrier parameter strategy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BarrierStrategy {
    /// Fiacco–McCormick: keep μ fixed until the barrier problem is solved to
    /// `κ_ε μ`, then decrease it superlinearly.
    Monotone,
    /// Adaptive (LOQO-style centrality rule with a monotone safeguard): μ is set
    /// every iteration from the average complementarity, σ μ_avg with
    /// σ = 0.1 min(0.05 (1 − ξ)/ξ, 2)³ and ξ = min(s_i z_i)/μ_avg; falls back to the
    /// monotone mode when the KKT error stops decreasing.
    Adaptive,
}

/// Which linear solver path the KKT core uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinearSolver {
    /// Dense LDLᵀ up to `dense_threshold` rows, sparse faer LDLᵀ above.
    Auto,
    /// Always dense (small problems only).
    Dense,
    /// Always the sparse faer LDLᵀ.
    Sparse,
    /// Slack condensation ([`crate::kkt::KktBackend::Condensed`]): inequality rows and
    /// their slacks eliminated, the reduced system factorized; for problems with few
    /// variables and many inequality rows (e.g. B-spline trajectory problems). Opt-in: the
    /// reduced matrix is ill-conditioned near solutions with many active rows (see the
    /// backend's documentation).
    Condensed,
}

/// Solver settings. Build with [`Settings::default`] and change fields; the solver
/// calls [`Settings::validate`].
///
/// ```
/// let mut s = bahn_nlp::Settings::default();
/// s.tol = 1e-10;
/// s.max_iter = 200;
/// assert!(s.validate().is_ok());
/// s.tol = -1.0;
/// assert!(s.validate().is_err());
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Tolerance on the scaled KKT error E₀ (default 1e-8).
    pub tol: f64,
    /// Acceptable tolerance (default 1e-6).
    pub acceptable_tol: f64,
    /// Consecutive iterations at the acceptable level before stopping (default 15).
    pub acceptable_iter: usize,
    /// Absolute tolerance on the unscaled constraint violation, measured against the
    /// original (unrelaxed) bounds of g and w; required for both
    /// [`SolveStatus::Solved`](crate::SolveStatus::Solved) and
    /// [`SolveStatus::SolvedToAcceptableLevel`](crate::SolveStatus::SolvedToAcceptableLevel).
    /// The solver's internal bound relaxation (1e-8 relative) is capped at half of it
    /// (default 1e-4).
    pub constr_viol_tol: f64,
    /// Maximum iterations (default 3000).
    pub max_iter: usize,
    /// Maximum wall time in seconds (default ∞).
    pub max_wall_time: f64,
    /// Initial barrier parameter μ₀ (default 0.1).
    pub mu_init: f64,
    /// Barrier strategy (default monotone).
    pub barrier: BarrierStrategy,
    /// κ_ε (default 10).
    pub barrier_tol_factor: f64,
    /// κ_μ (default 0.2).
    pub mu_linear_decrease: f64,
    /// θ_μ (default 1.5).
    pub mu_superlinear_power: f64,
    /// τ_min (default 0.99).
    pub tau_min: f64,
    /// κ₁ bound push (default 0.01).
    pub bound_push: f64,
    /// κ₂ bound fraction (default 0.01).
    pub bound_frac: f64,
    /// Initial bound multipliers of a cold start (default 1).
    pub bound_mult_init: f64,
    /// Bound push κ₁ and fraction κ₂ of a primal-dual warm start (multipliers given to
    /// [`crate::Solver::solve_warm`]; default 1e-3, as Ipopt's `warm_start_bound_push`):
    /// used instead of `bound_push` and `bound_frac`. The multipliers of such a start are
    /// the given ones (a slack's from its row's λ), and μ/gap for a bound without one.
    pub warm_start_bound_push: f64,
    /// Skip the least-squares multiplier estimate above this size (default 1000).
    pub constr_mult_init_max: f64,
    /// Gradient-based scaling: scale f and gᵢ so that the start gradients have ∞-norm ≤ this (default 100; 0 disables).
    pub nlp_scaling_max_gradient: f64,
    /// Objective scaling factor applied on top of the gradient scaling (default 1).
    pub obj_scaling_factor: f64,
    /// Maximum second-order corrections per iteration (default 4).
    pub max_soc: usize,
    /// Iterative refinement steps on each KKT solve (default up to 10).
    pub max_refinement_steps: usize,
    /// Inertia correction: after an iteration that needed a primal regularization δ_w > 0,
    /// start the next one at `δ_w/3` instead of first factorizing without any, for as long as
    /// that first trial is at least 1e-8 (so the regularization decays by 3 per iteration
    /// before δ_w = 0 is tried again; default `true`). On problems whose Hessian stays
    /// indefinite far from the solution this saves one factorization per iteration; `false`
    /// is the published Algorithm IC (every iteration tries δ_w = 0 first).
    pub skip_unperturbed_trial: bool,
    /// Linear solver path.
    pub linear_solver: LinearSolver,
    /// KKT dimension up to which the `Auto` linear solver uses the dense path (default 60).
    pub dense_threshold: usize,
    /// Print the Ipopt-style iteration log to stdout.
    pub print_log: bool,
    /// Maximum restoration-phase iterations per call (default 200).
    pub max_restoration_iter: usize,
    /// Iterates with ‖w‖∞ above this at a feasible point are reported as
    /// [`SolveStatus::Unbounded`](crate::SolveStatus::Unbounded) (default 1e15; the
    /// Hessian regularization limits a step to about 1e13 per iteration).
    pub diverging_iterates_tol: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            tol: 1e-8,
            acceptable_tol: 1e-6,
            acceptable_iter: 15,
            constr_viol_tol: 1e-4,
            max_iter: 3000,
            max_wall_time: f64::INFINITY,
            mu_init: 0.1,
            barrier: BarrierStrategy::Monotone,
            barrier_tol_factor: 10.0,
            mu_linear_decrease: 0.2,
            mu_superlinear_power: 1.5,
            tau_min: 0.99,
            bound_push: 0.01,
            bound_frac: 0.01,
            bound_mult_init: 1.0,
            warm_start_bound_push: 1e-3,
            constr_mult_init_max: 1e3,
            nlp_scaling_max_gradient: 100.0,
            obj_scaling_factor: 1.0,
            max_soc: 4,
            max_refinement_steps: 10,
            skip_unperturbed_trial: true,
            linear_solver: LinearSolver::Auto,
            dense_threshold: 60,
            print_log: false,
            max_restoration_iter: 200,
            diverging_iterates_tol: 1e15,
        }
    }
}

impl Settings {
    /// Checks every setting; the error names the offending one and its value. Tolerances,
    /// `mu_init`, `barrier_tol_factor`, `bound_mult_init` and `obj_scaling_factor` must be
    /// finite; ∞ is allowed where it means "no limit" (`max_wall_time`,
    /// `constr_viol_tol`, `constr_mult_init_max`, `diverging_iterates_tol`,
    /// `nlp_scaling_max_gradient`).
    ///
    /// ```
    /// let s = bahn_nlp::Settings { mu_init: 0.0, ..Default::default() };
    /// assert!(s.validate().unwrap_err().to_string().contains("mu_init"));
    /// let s = bahn_nlp::Settings { tol: f64::INFINITY, ..Default::default() };
    /// assert!(s.validate().unwrap_err().to_string().contains("tol"));
    /// let s = bahn_nlp::Settings { warm_start_bound_push: 0.0, ..Default::default() };
    /// assert!(s.validate().unwrap_err().to_string().contains("warm_start_bound_push"));
    /// ```
    pub fn validate(&self) -> Result<(), NlpError> {
        let pos = |name: &'static str, v: f64| {
            if v.is_nan() || v <= 0.0 {
                Err(NlpError::InvalidSetting {
                    name,
                    value: v,
                    reason: "must be > 0",
                })
            } else {
                Ok(())
            }
        };
        let unit = |name: &'static str, v: f64| {
            if v.is_nan() || v <= 0.0 || v >= 1.0 {
                Err(NlpError::InvalidSetting {
                    name,
                    value: v,
                    reason: "must be in (0, 1)",
                })
            } else {
                Ok(())
            }
        };
        // > 0 and finite: ∞ would make every point optimal (tolerances), hang the barrier
        // update (μ₀ = ∞) or turn the start into NaN (multipliers, objective scale)
        let finite_pos = |name: &'static str, v: f64| {
            if v.is_finite() {
                pos(name, v)
            } else {
                Err(NlpError::InvalidSetting {
                    name,
                    value: v,
                    reason: "must be finite and > 0",
                })
            }
        };
        finite_pos("tol", self.tol)?;
        finite_pos("acceptable_tol", self.acceptable_tol)?;
        pos("constr_viol_tol", self.constr_viol_tol)?;
        pos("max_wall_time", self.max_wall_time)?;
        finite_pos("mu_init", self.mu_init)?;
        finite_pos("barrier_tol_factor", self.barrier_tol_factor)?;
        unit("mu_linear_decrease", self.mu_linear_decrease)?;
        let pw = self.mu_superlinear_power;
        if pw.is_nan() || pw <= 1.0 || pw >= 2.0 {
            return Err(NlpError::InvalidSetting {
                name: "mu_superlinear_power",
                value: self.mu_superlinear_power,
                reason: "must be in (1, 2)",
            });
        }
        unit("tau_min", self.tau_min)?;
        unit("bound_push", self.bound_push)?;
        if self.bound_frac.is_nan() || self.bound_frac <= 0.0 || self.bound_frac > 0.5 {
            return Err(NlpError::InvalidSetting {
                name: "bound_frac",
                value: self.bound_frac,
                reason: "must be in (0, 0.5]",
            });
        }
        finite_pos("bound_mult_init", self.bound_mult_init)?;
        if !(self.warm_start_bound_push > 0.0 && self.warm_start_bound_push <= 0.5) {
            return Err(NlpError::InvalidSetting {
                name: "warm_start_bound_push",
                value: self.warm_start_bound_push,
                reason: "must be in (0, 0.5]",
            });
        }
        pos("constr_mult_init_max", self.constr_mult_init_max)?;
        finite_pos("obj_scaling_factor", self.obj_scaling_factor)?;
        pos("diverging_iterates_tol", self.diverging_iterates_tol)?;
        if self.nlp_scaling_max_gradient.is_nan() || self.nlp_scaling_max_gradient < 0.0 {
            return Err(NlpError::InvalidSetting {
                name: "nlp_scaling_max_gradient",
                value: self.nlp_scaling_max_gradient,
                reason: "must be >= 0",
            });
        }
        if self.max_iter == 0 {
            return Err(NlpError::InvalidSetting {
                name: "max_iter",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        Ok(())
    }
}
