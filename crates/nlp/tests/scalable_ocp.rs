//! The scalable sparse problem (discretized optimal control) for N = 50, 200, 1000.

#[path = "common/ocp.rs"]
mod ocp;

use bahn_nlp::{Problem, Settings, SolveStatus, Solver};

fn solve(n: usize) -> bahn_nlp::SolveResult {
    let p = ocp::pendulum(n);
    let mut s = Solver::new(&p, Settings::default()).unwrap();
    let r = s.solve(&p);
    println!(
        "N = {n}: {:?} in {} iterations, f = {}, {:?}",
        r.status, r.iterations, r.objective, r.timings
    );
    r
}

#[test]
fn pendulum_ocp_solves_for_growing_n() {
    let mut objectives = vec![];
    for n in [50, 200, 1000] {
        let r = solve(n);
        assert_eq!(r.status, SolveStatus::Solved, "N = {n}");
        assert!(
            r.residuals.primal_infeasibility < 1e-6,
            "N = {n}: {:?}",
            r.residuals
        );
        assert!(
            r.residuals.dual_infeasibility < 1e-5,
            "N = {n}: {:?}",
            r.residuals
        );
        assert!(r.iterations < 60, "N = {n}: {} iterations", r.iterations);
        // the final state is reached and the control bounds hold
        let w = &r.w;
        assert!((w[3 * n] - 1.0).abs() < 1e-6 && w[3 * n + 1].abs() < 1e-6);
        for k in 0..n {
            assert!(w[3 * k + 2].abs() <= 1.5 + 1e-6);
        }
        objectives.push(r.objective);
    }
    // Euler discretization converges: the objectives approach a limit (first order).
    let d1 = (objectives[0] - objectives[1]).abs();
    let d2 = (objectives[1] - objectives[2]).abs();
    assert!(d2 < d1, "objectives {objectives:?} do not converge with N");
}

#[test]
fn pendulum_ocp_is_sparse() {
    let p = ocp::pendulum(1000);
    let nnz_h = p.hessian_structure().len();
    let nnz_j = p.jacobian_structure().len();
    // block structure: O(N) nonzeros, far from n²
    assert!(nnz_h < 30 * 1000 && nnz_j < 12 * 1000);
}
