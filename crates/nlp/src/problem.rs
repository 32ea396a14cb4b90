//! The problem trait, in the spirit of Ipopt's TNLP.

use crate::NlpError;

/// A nonlinear program
///
/// min f(w, p) s.t. w_l ≤ w ≤ w_u, g_l ≤ g(w, p) ≤ g_u
///
/// with n variables `w`, m constraints (equality where `g_l = g_u`), and np
/// parameters `p` that the solver passes through (see
/// [`Solver::set_parameters`](crate::Solver::set_parameters)). Infinite bounds are
/// written as `±f64::INFINITY`.
///
/// Sparsity structures are queried once when the [`Solver`](crate::Solver) is built;
/// values are written per call into slices ordered like the structure. Duplicate
/// structure entries are summed. The Hessian of the Lagrangian
/// `σ ∇²f + Σ λᵢ ∇²gᵢ` is given by its lower triangle (`row ≥ col`; an entry with
/// `row < col` is mirrored). A callback signals a failed evaluation by returning a
/// non-finite value; the solver then cuts the step back.
///
/// ```
/// use bahn_nlp::{Problem, Solver, Settings};
/// /// min (w0 - 1)² + (w1 - 2)²  s.t.  w0 + w1 = 1
/// struct P;
/// impl Problem for P {
///     fn num_variables(&self) -> usize { 2 }
///     fn num_constraints(&self) -> usize { 1 }
///     fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
///         wl.fill(f64::NEG_INFINITY); wu.fill(f64::INFINITY); gl[0] = 1.0; gu[0] = 1.0;
///     }
///     fn initial_point(&self, w: &mut [f64]) { w.fill(0.0); }
///     fn objective(&self, w: &[f64], _p: &[f64]) -> f64 { (w[0] - 1.0).powi(2) + (w[1] - 2.0).powi(2) }
///     fn gradient(&self, w: &[f64], _p: &[f64], g: &mut [f64]) { g[0] = 2.0 * (w[0] - 1.0); g[1] = 2.0 * (w[1] - 2.0); }
///     fn constraints(&self, w: &[f64], _p: &[f64], g: &mut [f64]) { g[0] = w[0] + w[1]; }
///     fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0), (0, 1)] }
///     fn jacobian_values(&self, _w: &[f64], _p: &[f64], v: &mut [f64]) { v.fill(1.0); }
///     fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0), (1, 1)] }
///     fn hessian_values(&self, _w: &[f64], _p: &[f64], sigma: f64, _l: &[f64], v: &mut [f64]) { v.fill(2.0 * sigma); }
/// }
/// let mut solver = Solver::new(&P, Settings::default()).unwrap();
/// let r = solver.solve(&P);
/// assert!(r.status.is_success());
/// assert!((r.w[0] - 0.0).abs() < 1e-7 && (r.w[1] - 1.0).abs() < 1e-7);
/// ```
pub trait Problem {
    /// Number of variables n.
    fn num_variables(&self) -> usize;
    /// Number of constraints m.
    fn num_constraints(&self) -> usize;
    /// Number of parameters np (default 0).
    fn num_parameters(&self) -> usize {
        0
    }
    /// Writes the problem's nominal parameters (length np), the values a new
    /// [`Solver`](crate::Solver) starts with until
    /// [`Solver::set_parameters`](crate::Solver::set_parameters) changes them. Default: zeros;
    /// a problem that knows its own parameter values (a task's target, say) writes them, so
    /// that a solver built for it solves the problem as specified.
    fn nominal_parameters(&self, p: &mut [f64]) {
        p.fill(0.0);
    }
    /// Writes the variable bounds `wl, wu` (length n) and constraint bounds `gl, gu` (length m).
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]);
    /// Writes the start point (length n).
    fn initial_point(&self, w: &mut [f64]);
    /// Objective value f(w, p).
    fn objective(&self, w: &[f64], p: &[f64]) -> f64;
    /// Objective gradient ∇_w f (length n).
    fn gradient(&self, w: &[f64], p: &[f64], grad: &mut [f64]);
    /// Constraint values g(w, p) (length m).
    fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]);
    /// Jacobian structure: `(constraint row, variable column)` pairs.
    fn jacobian_structure(&self) -> Vec<(usize, usize)>;
    /// Jacobian values in the order of [`Problem::jacobian_structure`].
    fn jacobian_values(&self, w: &[f64], p: &[f64], values: &mut [f64]);
    /// Lower-triangular structure of the Hessian of the Lagrangian: `(row, col)` with `row ≥ col`.
    fn hessian_structure(&self) -> Vec<(usize, usize)>;
    /// Values of `σ ∇²f + Σ λᵢ ∇²gᵢ` in the order of [`Problem::hessian_structure`].
    fn hessian_values(&self, w: &[f64], p: &[f64], sigma: f64, lambda: &[f64], values: &mut [f64]);

    /// `out ← J(w, p)ᵀ v` (length n) for row weights `v` (length m, e.g. multipliers), when
    /// the problem forms it more cheaply than its Jacobian (an adjoint pass); returns `true`
    /// then. Optional: the default returns `false` and leaves `out` alone, and callers use
    /// [`Problem::jacobian_values`] (the sensitivity iterations evaluate the Jacobian only
    /// where they need its entries when this is provided).
    ///
    /// ```
    /// # use bahn_nlp::Problem;
    /// # struct P;
    /// # impl Problem for P {
    /// #  fn num_variables(&self) -> usize { 1 } fn num_constraints(&self) -> usize { 0 }
    /// #  fn bounds(&self, _: &mut [f64], _: &mut [f64], _: &mut [f64], _: &mut [f64]) {}
    /// #  fn initial_point(&self, w: &mut [f64]) { w[0] = 0.0 }
    /// #  fn objective(&self, w: &[f64], _: &[f64]) -> f64 { w[0] * w[0] }
    /// #  fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) { g[0] = 2.0 * w[0] }
    /// #  fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    /// #  fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0)] }
    /// #  fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v[0] = 2.0 * s }
    /// # }
    /// let mut out = [7.0];
    /// assert!(!P.jacobian_transpose_product(&[0.0], &[], &[], &mut out));
    /// assert_eq!(out, [7.0]);
    /// ```
    fn jacobian_transpose_product(&self, w: &[f64], p: &[f64], v: &[f64], out: &mut [f64]) -> bool {
        let _ = (w, p, v, out);
        false
    }

    /// ∂f/∂p (length np). Optional; the default reports [`NlpError::MissingDerivative`].
    ///
    /// ```
    /// # use bahn_nlp::{Problem, NlpError};
    /// # struct P;
    /// # impl Problem for P {
    /// #  fn num_variables(&self) -> usize { 1 } fn num_constraints(&self) -> usize { 0 }
    /// #  fn bounds(&self, _: &mut [f64], _: &mut [f64], _: &mut [f64], _: &mut [f64]) {}
    /// #  fn initial_point(&self, w: &mut [f64]) { w[0] = 0.0 }
    /// #  fn objective(&self, w: &[f64], _: &[f64]) -> f64 { w[0] * w[0] }
    /// #  fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) { g[0] = 2.0 * w[0] }
    /// #  fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    /// #  fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0)] }
    /// #  fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v[0] = 2.0 * s }
    /// # }
    /// let mut out = [];
    /// assert!(matches!(P.objective_parameter_gradient(&[0.0], &[], &mut out),
    ///                  Err(NlpError::MissingDerivative { .. })));
    /// ```
    fn objective_parameter_gradient(
        &self,
        w: &[f64],
        p: &[f64],
        out: &mut [f64],
    ) -> Result<(), NlpError> {
        let _ = (w, p, out);
        Err(NlpError::MissingDerivative {
            what: "∂f/∂p (objective_parameter_gradient)",
        })
    }
    /// Structure of ∂g/∂p: `(constraint row, parameter column)` pairs. Optional.
    ///
    /// ```
    /// # use bahn_nlp::{Problem, NlpError};
    /// # struct P;
    /// # impl Problem for P {
    /// #  fn num_variables(&self) -> usize { 1 } fn num_constraints(&self) -> usize { 0 }
    /// #  fn bounds(&self, _: &mut [f64], _: &mut [f64], _: &mut [f64], _: &mut [f64]) {}
    /// #  fn initial_point(&self, w: &mut [f64]) { w[0] = 0.0 }
    /// #  fn objective(&self, w: &[f64], _: &[f64]) -> f64 { w[0] * w[0] }
    /// #  fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) { g[0] = 2.0 * w[0] }
    /// #  fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    /// #  fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0)] }
    /// #  fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v[0] = 2.0 * s }
    /// # }
    /// assert!(P.constraint_parameter_jacobian_structure().is_err());
    /// ```
    fn constraint_parameter_jacobian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> {
        Err(NlpError::MissingDerivative {
            what: "∂g/∂p (constraint_parameter_jacobian_structure)",
        })
    }
    /// Values of ∂g/∂p in the order of its structure. Optional.
    ///
    /// ```
    /// # use bahn_nlp::{Problem, NlpError};
    /// # struct P;
    /// # impl Problem for P {
    /// #  fn num_variables(&self) -> usize { 1 } fn num_constraints(&self) -> usize { 0 }
    /// #  fn bounds(&self, _: &mut [f64], _: &mut [f64], _: &mut [f64], _: &mut [f64]) {}
    /// #  fn initial_point(&self, w: &mut [f64]) { w[0] = 0.0 }
    /// #  fn objective(&self, w: &[f64], _: &[f64]) -> f64 { w[0] * w[0] }
    /// #  fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) { g[0] = 2.0 * w[0] }
    /// #  fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    /// #  fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0)] }
    /// #  fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v[0] = 2.0 * s }
    /// # }
    /// assert!(P.constraint_parameter_jacobian_values(&[0.0], &[], &mut []).is_err());
    /// ```
    fn constraint_parameter_jacobian_values(
        &self,
        w: &[f64],
        p: &[f64],
        values: &mut [f64],
    ) -> Result<(), NlpError> {
        let _ = (w, p, values);
        Err(NlpError::MissingDerivative {
            what: "∂g/∂p (constraint_parameter_jacobian_values)",
        })
    }
    /// Structure of ∂²L/∂w∂p: `(variable row, parameter column)` pairs. Optional.
    ///
    /// ```
    /// # use bahn_nlp::{Problem, NlpError};
    /// # struct P;
    /// # impl Problem for P {
    /// #  fn num_variables(&self) -> usize { 1 } fn num_constraints(&self) -> usize { 0 }
    /// #  fn bounds(&self, _: &mut [f64], _: &mut [f64], _: &mut [f64], _: &mut [f64]) {}
    /// #  fn initial_point(&self, w: &mut [f64]) { w[0] = 0.0 }
    /// #  fn objective(&self, w: &[f64], _: &[f64]) -> f64 { w[0] * w[0] }
    /// #  fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) { g[0] = 2.0 * w[0] }
    /// #  fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    /// #  fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0)] }
    /// #  fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v[0] = 2.0 * s }
    /// # }
    /// assert!(P.lagrangian_mixed_hessian_structure().is_err());
    /// ```
    fn lagrangian_mixed_hessian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> {
        Err(NlpError::MissingDerivative {
            what: "∂²L/∂w∂p (lagrangian_mixed_hessian_structure)",
        })
    }
    /// Values of `σ ∂²f/∂w∂p + Σ λᵢ ∂²gᵢ/∂w∂p`. Optional.
    ///
    /// ```
    /// # use bahn_nlp::{Problem, NlpError};
    /// # struct P;
    /// # impl Problem for P {
    /// #  fn num_variables(&self) -> usize { 1 } fn num_constraints(&self) -> usize { 0 }
    /// #  fn bounds(&self, _: &mut [f64], _: &mut [f64], _: &mut [f64], _: &mut [f64]) {}
    /// #  fn initial_point(&self, w: &mut [f64]) { w[0] = 0.0 }
    /// #  fn objective(&self, w: &[f64], _: &[f64]) -> f64 { w[0] * w[0] }
    /// #  fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) { g[0] = 2.0 * w[0] }
    /// #  fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
    /// #  fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    /// #  fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0)] }
    /// #  fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v[0] = 2.0 * s }
    /// # }
    /// assert!(P.lagrangian_mixed_hessian_values(&[0.0], &[], 1.0, &[], &mut []).is_err());
    /// ```
    fn lagrangian_mixed_hessian_values(
        &self,
        w: &[f64],
        p: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), NlpError> {
        let _ = (w, p, sigma, lambda, values);
        Err(NlpError::MissingDerivative {
            what: "∂²L/∂w∂p (lagrangian_mixed_hessian_values)",
        })
    }
}

/// Checks that every `(row, col)` entry of a sparsity structure lies inside an
/// `nrows × ncols` matrix; the error names the structure and the first offending entry.
pub(crate) fn check_structure(
    what: &'static str,
    entries: &[(usize, usize)],
    nrows: usize,
    ncols: usize,
) -> Result<(), NlpError> {
    match entries.iter().position(|&(r, c)| r >= nrows || c >= ncols) {
        Some(entry) => Err(NlpError::StructureOutOfRange {
            what,
            entry,
            row: entries[entry].0,
            col: entries[entry].1,
            nrows,
            ncols,
        }),
        None => Ok(()),
    }
}
