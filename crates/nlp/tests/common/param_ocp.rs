//! A scalable sparse parametric problem: the pendulum OCP of `ocp.rs`
//! (θ̈ = −p1 sin θ + u, explicit Euler, N stages, horizon T, |u| ≤ u_max) moved
//! from rest at θ = 0 to rest at θ = p0, minimizing ∫ u² + 0.1 θ̇² dt. Parameters:
//! p0 the target angle, p1 the gravity factor. Exact parametric derivatives from
//! num-dual blocks.
#![allow(dead_code)]

use bahn_nlp::dual::num_dual::DualNum;
use bahn_nlp::dual::{BlockProblem, DenseBlock, ParametricBlock};

struct StageCost {
    h: f64,
}
impl DenseBlock<3> for StageCost {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 3], _p: &[f64], out: &mut [T]) {
        out[0] = (x[2] * x[2] + x[1] * x[1] * 0.1) * self.h;
    }
}

struct Dynamics {
    h: f64,
}
impl ParametricBlock<5, 1> for Dynamics {
    fn num_outputs(&self) -> usize {
        2
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 5], p: &[T; 1], out: &mut [T]) {
        // x = (θ_k, ω_k, u_k, θ_{k+1}, ω_{k+1})
        out[0] = x[3] - x[0] - x[1] * self.h;
        out[1] = x[4] - x[1] - (x[2] - p[0] * x[0].sin()) * self.h;
    }
}

struct Target;
impl ParametricBlock<1, 1> for Target {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 1], p: &[T; 1], out: &mut [T]) {
        out[0] = x[0] - p[0];
    }
}

/// Nominal parameters (target angle, gravity factor).
pub const P_NOM: [f64; 2] = [1.0, 1.0];

/// Variables (θ_k, ω_k, u_k) for k < N, then (θ_N, ω_N): n = 3N + 2, m = 2N + 1.
pub fn pendulum(n_stages: usize, horizon: f64, u_max: f64) -> BlockProblem {
    let h = horizon / n_stages as f64;
    let n = 3 * n_stages + 2;
    let mut bp = BlockProblem::new(n, 2);
    let idx = |k: usize, j: usize| 3 * k + j;
    let mut w0 = vec![0.0; n];
    for k in 0..=n_stages {
        w0[idx(k, 0)] = k as f64 / n_stages as f64;
        if k < n_stages {
            bp.set_bounds(idx(k, 2), -u_max, u_max).unwrap();
        }
    }
    bp.set_bounds(idx(0, 0), 0.0, 0.0).unwrap();
    bp.set_bounds(idx(0, 1), 0.0, 0.0).unwrap();
    bp.set_bounds(idx(n_stages, 1), 0.0, 0.0).unwrap();
    bp.set_initial_point(&w0).unwrap();
    for k in 0..n_stages {
        bp.add_objective(StageCost { h }, [idx(k, 0), idx(k, 1), idx(k, 2)])
            .unwrap();
        bp.add_parametric_constraint::<_, 5, 1, 6>(
            Dynamics { h },
            [
                idx(k, 0),
                idx(k, 1),
                idx(k, 2),
                idx(k + 1, 0),
                idx(k + 1, 1),
            ],
            [1],
            &[0.0, 0.0],
            &[0.0, 0.0],
        )
        .unwrap();
    }
    bp.add_parametric_constraint::<_, 1, 1, 2>(Target, [idx(n_stages, 0)], [0], &[0.0], &[0.0])
        .unwrap();
    bp
}

/// Number of control bounds active in `w` (within `tol`).
pub fn active_controls(w: &[f64], n_stages: usize, u_max: f64, tol: f64) -> usize {
    (0..n_stages)
        .filter(|&k| u_max - w[3 * k + 2].abs() <= tol)
        .count()
}
