//! A scalable sparse problem: a discretized optimal-control problem (pendulum,
//! θ̈ = −sin θ + u, explicit Euler, N stages) moved from rest at θ = 0 to rest at
//! θ = 1 in T = 3 with |u| ≤ 1.5, minimizing ∫ u² + 0.1 θ̇² dt. Built from
//! num-dual blocks: one objective block and one dynamics block per stage.
#![allow(dead_code)]

use bahn_nlp::dual::num_dual::DualNum;
use bahn_nlp::dual::{BlockProblem, DenseBlock};

struct StageCost {
    h: f64,
}
impl DenseBlock<3> for StageCost {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 3], _p: &[f64], out: &mut [T]) {
        // x = (θ_k, ω_k, u_k)
        out[0] = (x[2] * x[2] + x[1] * x[1] * 0.1) * self.h;
    }
}

struct Dynamics {
    h: f64,
}
impl DenseBlock<5> for Dynamics {
    fn num_outputs(&self) -> usize {
        2
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 5], _p: &[f64], out: &mut [T]) {
        // x = (θ_k, ω_k, u_k, θ_{k+1}, ω_{k+1})
        out[0] = x[3] - x[0] - x[1] * self.h;
        out[1] = x[4] - x[1] - (x[2] - x[0].sin()) * self.h;
    }
}

/// Variables: (θ_k, ω_k, u_k) for k < N, then (θ_N, ω_N). n = 3N + 2, m = 2N.
pub fn pendulum(n_stages: usize) -> BlockProblem {
    let h = 3.0 / n_stages as f64;
    let n = 3 * n_stages + 2;
    let mut bp = BlockProblem::new(n, 0);
    let idx = |k: usize, j: usize| 3 * k + j;
    let mut w0 = vec![0.0; n];
    for k in 0..=n_stages {
        let t = k as f64 / n_stages as f64;
        w0[idx(k, 0)] = t;
        if k < n_stages {
            bp.set_bounds(idx(k, 2), -1.5, 1.5).unwrap();
            w0[idx(k, 2)] = 0.5;
        }
    }
    // boundary conditions as fixed bounds on the states
    bp.set_bounds(idx(0, 0), 0.0, 0.0).unwrap();
    bp.set_bounds(idx(0, 1), 0.0, 0.0).unwrap();
    bp.set_bounds(idx(n_stages, 0), 1.0, 1.0).unwrap();
    bp.set_bounds(idx(n_stages, 1), 0.0, 0.0).unwrap();
    bp.set_initial_point(&w0).unwrap();
    for k in 0..n_stages {
        bp.add_objective(StageCost { h }, [idx(k, 0), idx(k, 1), idx(k, 2)])
            .unwrap();
        bp.add_constraint(
            Dynamics { h },
            [
                idx(k, 0),
                idx(k, 1),
                idx(k, 2),
                idx(k + 1, 0),
                idx(k + 1, 1),
            ],
            &[0.0, 0.0],
            &[0.0, 0.0],
        )
        .unwrap();
    }
    bp
}
