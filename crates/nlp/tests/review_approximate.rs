//! Review tests of `Sensitivity::approximate`, the QP model and the certificates of the iterative schemes.

use bahn_nlp::Problem;
use bahn_nlp::sensitivity::{Sensitivity, SensitivitySettings};
use bahn_nlp::{Settings, SolveResult, Solver};

/// `min Σᵢ qᵢ (wᵢ − tᵢ − eᵢ p₀)²` s.t. `gl ≤ A w + b p₀ ≤ gu` (one parameter, no bounds).
#[derive(Clone)]
struct Lq {
    q: Vec<f64>,
    t: Vec<f64>,
    e: Vec<f64>,
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
    gl: Vec<f64>,
    gu: Vec<f64>,
}

impl Problem for Lq {
    fn num_variables(&self) -> usize {
        self.q.len()
    }
    fn num_constraints(&self) -> usize {
        self.a.len()
    }
    fn num_parameters(&self) -> usize {
        1
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.fill(f64::NEG_INFINITY);
        wu.fill(f64::INFINITY);
        gl.copy_from_slice(&self.gl);
        gu.copy_from_slice(&self.gu);
    }
    fn initial_point(&self, w: &mut [f64]) {
        w.fill(0.0);
    }
    fn objective(&self, w: &[f64], p: &[f64]) -> f64 {
        (0..w.len())
            .map(|i| self.q[i] * (w[i] - self.t[i] - self.e[i] * p[0]).powi(2))
            .sum()
    }
    fn gradient(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        for i in 0..w.len() {
            g[i] = 2.0 * self.q[i] * (w[i] - self.t[i] - self.e[i] * p[0]);
        }
    }
    fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        for (r, row) in self.a.iter().enumerate() {
            g[r] = row.iter().zip(w).map(|(a, x)| a * x).sum::<f64>() + self.b[r] * p[0];
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.a.len())
            .flat_map(|r| (0..self.q.len()).map(move |c| (r, c)))
            .collect()
    }
    fn jacobian_values(&self, _w: &[f64], _p: &[f64], v: &mut [f64]) {
        let n = self.q.len();
        for (r, row) in self.a.iter().enumerate() {
            v[r * n..(r + 1) * n].copy_from_slice(row);
        }
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.q.len()).map(|i| (i, i)).collect()
    }
    fn hessian_values(&self, _w: &[f64], _p: &[f64], s: f64, _l: &[f64], v: &mut [f64]) {
        for i in 0..self.q.len() {
            v[i] = 2.0 * s * self.q[i];
        }
    }
    fn objective_parameter_gradient(
        &self,
        w: &[f64],
        p: &[f64],
        out: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        out[0] = (0..w.len())
            .map(|i| -2.0 * self.q[i] * self.e[i] * (w[i] - self.t[i] - self.e[i] * p[0]))
            .sum();
        Ok(())
    }
    fn constraint_parameter_jacobian_structure(
        &self,
    ) -> Result<Vec<(usize, usize)>, bahn_nlp::NlpError> {
        Ok((0..self.a.len()).map(|r| (r, 0)).collect())
    }
    fn constraint_parameter_jacobian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        v: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        v.copy_from_slice(&self.b);
        Ok(())
    }
    fn lagrangian_mixed_hessian_structure(
        &self,
    ) -> Result<Vec<(usize, usize)>, bahn_nlp::NlpError> {
        Ok((0..self.q.len()).map(|i| (i, 0)).collect())
    }
    fn lagrangian_mixed_hessian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        s: f64,
        _l: &[f64],
        v: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        for i in 0..self.q.len() {
            v[i] = -2.0 * s * self.q[i] * self.e[i];
        }
        Ok(())
    }
}

fn exact<P: Problem>(problem: &P, p: &[f64]) -> SolveResult {
    let mut s = Solver::new(
        problem,
        Settings {
            tol: 1e-12,
            ..Default::default()
        },
    )
    .unwrap();
    s.set_parameters(p).unwrap();
    let r = s.solve(problem);
    assert!(r.status.is_success(), "{p:?}: {:?}", r.status);
    r
}

/// `min 1e300 w0² + w1²` s.t. `1e-5 (w1 − p) = 0`: an equality row whose gradient is
/// tiny against the Hessian, so that the convexity check's scale
/// `(1 + max|H|)/max|A_eᵀA_e|` overflows. H is positive definite: the model is convex.
fn tiny_equality_row() -> Lq {
    Lq {
        q: vec![1e300, 1.0],
        t: vec![0.0, 0.0],
        e: vec![0.0, 0.0],
        a: vec![vec![0.0, 1e-5]],
        b: vec![-1e-5],
        gl: vec![0.0],
        gu: vec![0.0],
    }
}

/// ρ = 0 · ∞ was NaN: every entry of `H + ρ A_eᵀA_e` NaN, its eigenvalues NaN, and a
/// positive definite H reported as `QpNotConvex { eigenvalue: NaN }` — a false claim.
/// Old code: the `qp` call returned that error. Now the check passes at ρ = 0 (clarabel
/// then fails on the 1e300 scaling, honestly reported as a failed QP).
#[test]
fn qp_convexity_check_of_a_positive_definite_hessian_with_a_tiny_equality_row() {
    let lq = tiny_equality_row();
    let nom = exact(&lq, &[1.0]);
    let mut s = Sensitivity::new(&lq, &[1.0], &nom, SensitivitySettings::default()).unwrap();
    let mut a = s.new_approximation();
    s.qp(&lq, &[1.5], &mut a).unwrap();
    // judged convex at ρ = 0 (2 within rounding of 2e300: the eigenvalue found is ≈ 0)
    let l = s.qp_min_eigenvalue().unwrap();
    assert!(l.is_finite() && l >= -1e-10 * 2e300, "{l}");
    assert!(
        !a.is_success() || (a.w[0].abs() < 1e-9 && (a.w[1] - 1.5).abs() < 1e-9),
        "{a:?}"
    );
}
