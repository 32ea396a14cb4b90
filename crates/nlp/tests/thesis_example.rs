//! The thesis example (2.1.28): minimize (w1+1)² + (w2−2)² s.t. −w1 + p ≤ 0,
//! 2w1 + w2 − 6 ≤ 0, solved for two parameter values through `set_parameters`.

use bahn_nlp::{Problem, Settings, SolveStatus, Solver};

struct Thesis;

impl Problem for Thesis {
    fn num_variables(&self) -> usize {
        2
    }
    fn num_constraints(&self) -> usize {
        2
    }
    fn num_parameters(&self) -> usize {
        1
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.fill(f64::NEG_INFINITY);
        wu.fill(f64::INFINITY);
        gl.fill(f64::NEG_INFINITY);
        gu.fill(0.0);
    }
    fn initial_point(&self, w: &mut [f64]) {
        w.fill(0.0);
    }
    fn objective(&self, w: &[f64], _p: &[f64]) -> f64 {
        (w[0] + 1.0).powi(2) + (w[1] - 2.0).powi(2)
    }
    fn gradient(&self, w: &[f64], _p: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * (w[0] + 1.0);
        g[1] = 2.0 * (w[1] - 2.0);
    }
    fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        g[0] = -w[0] + p[0];
        g[1] = 2.0 * w[0] + w[1] - 6.0;
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 0), (1, 1)]
    }
    fn jacobian_values(&self, _w: &[f64], _p: &[f64], v: &mut [f64]) {
        v.copy_from_slice(&[-1.0, 2.0, 1.0]);
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 1)]
    }
    fn hessian_values(&self, _w: &[f64], _p: &[f64], sigma: f64, _l: &[f64], v: &mut [f64]) {
        v.fill(2.0 * sigma);
    }
}

fn check(p: f64, w: [f64; 2], lambda: [f64; 2]) {
    for ls in [
        bahn_nlp::LinearSolver::Dense,
        bahn_nlp::LinearSolver::Sparse,
        bahn_nlp::LinearSolver::Condensed,
    ] {
        let settings = Settings {
            linear_solver: ls,
            ..Default::default()
        };
        let mut solver = Solver::new(&Thesis, settings).unwrap();
        solver.set_parameters(&[p]).unwrap();
        let r = solver.solve(&Thesis);
        assert_eq!(r.status, SolveStatus::Solved, "p = {p} {ls:?}");
        for i in 0..2 {
            assert!((r.w[i] - w[i]).abs() < 1e-7, "p = {p}: w = {:?}", r.w);
            assert!(
                (r.lambda[i] - lambda[i]).abs() < 1e-6,
                "p = {p}: lambda = {:?}",
                r.lambda
            );
        }
    }
}

#[test]
fn thesis_example_p_1() {
    check(1.0, [1.0, 2.0], [4.0, 0.0]);
}

#[test]
fn thesis_example_p_2_5() {
    check(2.5, [2.5, 1.0], [11.0, 2.0]);
}

#[test]
fn thesis_example_missing_parameter_derivatives_are_errors() {
    let mut out = [0.0];
    let e = Thesis
        .objective_parameter_gradient(&[0.0, 0.0], &[1.0], &mut out)
        .unwrap_err();
    assert!(e.to_string().contains("∂f/∂p"));
}

#[test]
fn thesis_example_replanning_with_warm_start() {
    let mut solver = Solver::new(&Thesis, Settings::default()).unwrap();
    solver.set_parameters(&[1.0]).unwrap();
    let first = solver.solve(&Thesis);
    solver.set_parameters(&[2.5]).unwrap();
    let ws = bahn_nlp::WarmStart {
        w: first.w.clone(),
        lambda: Some(first.lambda.clone()),
        ..Default::default()
    };
    let second = solver.solve_warm(&Thesis, &ws).unwrap();
    assert_eq!(second.status, SolveStatus::Solved);
    assert!((second.w[0] - 2.5).abs() < 1e-7 && (second.w[1] - 1.0).abs() < 1e-7);
    assert!((second.lambda[0] - 11.0).abs() < 1e-6 && (second.lambda[1] - 2.0).abs() < 1e-6);
}

#[test]
fn iteration_log_has_ipopt_columns() {
    let mut solver = Solver::new(&Thesis, Settings::default()).unwrap();
    solver.set_parameters(&[1.0]).unwrap();
    let r = solver.solve(&Thesis);
    let log = solver.iteration_log();
    assert_eq!(log.len(), r.iterations + 1);
    assert_eq!(log[0].iter, 0);
    let last = log.last().unwrap();
    assert!(last.inf_pr < 1e-8 && last.inf_du < 1e-6);
    assert!(
        log[1..]
            .iter()
            .all(|row| row.alpha_pr > 0.0 && row.alpha_pr <= 1.0 && row.ls >= 1)
    );
    // μ never increases in the monotone mode
    assert!(log.windows(2).all(|w| w[1].lg_mu <= w[0].lg_mu));
}
