// The thesis example (2.1.28) for the documentation examples of this module:
// min (w0 + 1)² + (w1 − 2)²  s.t. −w0 + p ≤ 0, 2 w0 + w1 − 6 ≤ 0, solved at p = 1
// (w = (1, 2), λ = (4, 0)); `nominal()` returns the problem, its solver and the
// sensitivity at p = 1. Included by the doctests (not part of the library).
use bahn_nlp::sensitivity::{Sensitivity, SensitivitySettings};
use bahn_nlp::{NlpError, Problem, Settings, Solver};
struct T;
impl Problem for T {
    fn num_variables(&self) -> usize { 2 }
    fn num_constraints(&self) -> usize { 2 }
    fn num_parameters(&self) -> usize { 1 }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.fill(f64::NEG_INFINITY); wu.fill(f64::INFINITY); gl.fill(f64::NEG_INFINITY); gu.fill(0.0);
    }
    fn initial_point(&self, w: &mut [f64]) { w.fill(0.0) }
    fn objective(&self, w: &[f64], _: &[f64]) -> f64 { (w[0] + 1.0).powi(2) + (w[1] - 2.0).powi(2) }
    fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) { g[0] = 2.0 * (w[0] + 1.0); g[1] = 2.0 * (w[1] - 2.0) }
    fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) { g[0] = -w[0] + p[0]; g[1] = 2.0 * w[0] + w[1] - 6.0 }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0), (1, 0), (1, 1)] }
    fn jacobian_values(&self, _: &[f64], _: &[f64], v: &mut [f64]) { v.copy_from_slice(&[-1.0, 2.0, 1.0]) }
    fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0), (1, 1)] }
    fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) { v.fill(2.0 * s) }
    fn objective_parameter_gradient(&self, _: &[f64], _: &[f64], o: &mut [f64]) -> Result<(), NlpError> { o[0] = 0.0; Ok(()) }
    fn constraint_parameter_jacobian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> { Ok(vec![(0, 0)]) }
    fn constraint_parameter_jacobian_values(&self, _: &[f64], _: &[f64], v: &mut [f64]) -> Result<(), NlpError> { v[0] = 1.0; Ok(()) }
    fn lagrangian_mixed_hessian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> { Ok(vec![]) }
    fn lagrangian_mixed_hessian_values(&self, _: &[f64], _: &[f64], _: f64, _: &[f64], _: &mut [f64]) -> Result<(), NlpError> { Ok(()) }
}
fn nominal() -> (T, Solver, Sensitivity) {
    let mut solver = Solver::new(&T, Settings::default()).unwrap();
    solver.set_parameters(&[1.0]).unwrap();
    let r = solver.solve(&T);
    let s = Sensitivity::new(&T, &[1.0], &r, SensitivitySettings::default()).unwrap();
    (T, solver, s)
}
