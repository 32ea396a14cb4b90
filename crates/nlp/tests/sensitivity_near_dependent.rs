//! iterative+ with nearly dependent rows entering the active set together: a quadratic
//! y(s) = w0 + w1 s + w2 s² pulled towards the parabola 4 p s (1 − s) (peak p at s = ½), under
//! the ceiling y(s_k) ≤ 1 at clustered sample points (as refined check points cluster around
//! a peak of a trajectory's torque). Raising p above 1 violates the ceiling at the whole
//! cluster at once; their gradients (1, s_k, s_k²) are nearly parallel. Taking all of them
//! into the active set asks y = 1 at three points 1e-3 apart, which pins the parabola to
//! y ≡ 1 through a nearly singular matrix; iterative+ keeps the most violated row and
//! defers the ones its gradient nearly spans (`SensitivitySettings::licq_tol`), then adds
//! back whatever is still violated.

use bahn_nlp::sensitivity::{ApproximationStatus, Sensitivity, SensitivitySettings};
use bahn_nlp::{NlpError, Problem, Settings, SolveResult, SolveStatus, Solver};

struct Ceiling {
    s: Vec<f64>,
}

impl Ceiling {
    fn target(p: f64) -> [f64; 3] {
        [0.0, 4.0 * p, -4.0 * p]
    }
}

impl Problem for Ceiling {
    fn num_variables(&self) -> usize {
        3
    }
    fn num_constraints(&self) -> usize {
        self.s.len()
    }
    fn num_parameters(&self) -> usize {
        1
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.fill(f64::NEG_INFINITY);
        wu.fill(f64::INFINITY);
        gl.fill(f64::NEG_INFINITY);
        gu.fill(1.0);
    }
    fn initial_point(&self, w: &mut [f64]) {
        w.fill(0.0);
    }
    fn objective(&self, w: &[f64], p: &[f64]) -> f64 {
        let t = Self::target(p[0]);
        (0..3).map(|i| (w[i] - t[i]).powi(2)).sum()
    }
    fn gradient(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        let t = Self::target(p[0]);
        for i in 0..3 {
            g[i] = 2.0 * (w[i] - t[i]);
        }
    }
    fn constraints(&self, w: &[f64], _p: &[f64], g: &mut [f64]) {
        for (gk, &s) in g.iter_mut().zip(&self.s) {
            *gk = w[0] + w[1] * s + w[2] * s * s;
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.s.len())
            .flat_map(|k| [(k, 0), (k, 1), (k, 2)])
            .collect()
    }
    fn jacobian_values(&self, _w: &[f64], _p: &[f64], v: &mut [f64]) {
        for (k, &s) in self.s.iter().enumerate() {
            v[3 * k..3 * k + 3].copy_from_slice(&[1.0, s, s * s]);
        }
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 1), (2, 2)]
    }
    fn hessian_values(&self, _w: &[f64], _p: &[f64], sigma: f64, _l: &[f64], v: &mut [f64]) {
        v.fill(2.0 * sigma);
    }
    fn objective_parameter_gradient(
        &self,
        w: &[f64],
        p: &[f64],
        out: &mut [f64],
    ) -> Result<(), NlpError> {
        // ∂f/∂p = Σ −2 (w_i − t_i) ∂t_i/∂p with ∂t/∂p = (0, 4, −4)
        let t = Self::target(p[0]);
        out[0] = -2.0 * (w[1] - t[1]) * 4.0 + 2.0 * (w[2] - t[2]) * 4.0;
        Ok(())
    }
    fn constraint_parameter_jacobian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> {
        Ok(vec![])
    }
    fn constraint_parameter_jacobian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        _values: &mut [f64],
    ) -> Result<(), NlpError> {
        Ok(())
    }
    fn lagrangian_mixed_hessian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> {
        Ok(vec![(1, 0), (2, 0)])
    }
    fn lagrangian_mixed_hessian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        sigma: f64,
        _lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), NlpError> {
        // ∂²f/∂w∂p = −2 ∂t/∂p
        values[0] = -8.0 * sigma;
        values[1] = 8.0 * sigma;
        Ok(())
    }
}

fn solve(problem: &Ceiling, p: f64, tol: f64) -> SolveResult {
    let mut solver = Solver::new(
        problem,
        Settings {
            tol,
            ..Settings::default()
        },
    )
    .unwrap();
    solver.set_parameters(&[p]).unwrap();
    let r = solver.solve(problem);
    assert_eq!(r.status, SolveStatus::Solved, "exact solve at p = {p}");
    r
}

#[test]
fn clustered_rows_entering_together_are_deferred_not_pinned() {
    let problem = Ceiling {
        s: vec![0.2, 0.498, 0.499, 0.5, 0.501, 0.502, 0.8],
    };
    // nominal: the target's peak 0.9 is below the ceiling, nothing active
    let nominal = solve(&problem, 0.9, 1e-10);
    let mut sens =
        Sensitivity::new(&problem, &[0.9], &nominal, SensitivitySettings::default()).unwrap();
    assert!(sens.active_set().rows.iter().all(|r| !r.is_active()));
    for p in [1.2, 1.5, 2.0, 3.0] {
        let mut a = sens.new_approximation();
        sens.iterative_plus(&problem, &[p], &mut a).unwrap();
        let exact = solve(&problem, p, 1e-11);
        assert_eq!(a.status, ApproximationStatus::Converged, "p = {p}: {a:?}");
        assert!(a.admissible && a.max_violation <= 1e-8, "p = {p}: {a:?}");
        let f = problem.objective(&a.w, &[p]);
        assert!(
            (f - exact.objective).abs() <= 1e-8 * (1.0 + exact.objective.abs()),
            "p = {p}: objective {f} against the exact {}",
            exact.objective
        );
        for i in 0..3 {
            assert!(
                (a.w[i] - exact.w[i]).abs() < 1e-6,
                "p = {p}: w {:?} against {:?}",
                a.w,
                exact.w
            );
        }
        // the deferral happened, and cost no numeric refactorization (rank-revealing on
        // the border of the nominal factorization)
        assert!(a.licq_removed > 0, "p = {p}: {a:?}");
        assert_eq!(a.factorizations, 0, "p = {p}: {a:?}");
    }
}

/// `licq_tol` is validated like the other tolerances.
#[test]
fn licq_tol_must_be_positive_and_finite() {
    for bad in [0.0, -1e-2, f64::NAN, f64::INFINITY] {
        let s = SensitivitySettings {
            licq_tol: bad,
            ..SensitivitySettings::default()
        };
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("licq_tol"), "{e}");
    }
}
