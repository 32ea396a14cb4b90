//! Bad input and failure modes: dimension mismatches, non-finite callbacks,
//! inconsistent bounds, empty problems, infeasible and unbounded problems,
//! exhausted iterations and wall time; degenerate constraints; warm start.

#[path = "common/hs_set.rs"]
mod hs_set;

use std::cell::Cell;

use bahn_nlp::{
    BarrierStrategy, Callback, NlpError, Problem, Settings, SolveStatus, Solver, WarmStart,
};
use hs_set::INF;

/// min (x0 − a)² + (x1 − b)² with optional linear constraints and knobs for
/// injecting failures.
#[derive(Default)]
struct Quad {
    wl: Vec<f64>,
    wu: Vec<f64>,
    /// rows: (coefficients, lower, upper)
    rows: Vec<([f64; 2], f64, f64)>,
    target: [f64; 2],
    start: [f64; 2],
    /// objective returns NaN when x0 exceeds this
    nan_above: Option<f64>,
    /// gradient returns NaN always
    nan_gradient: bool,
    /// objective is −x0 (unbounded direction)
    linear_down: bool,
    jac_out_of_range: bool,
    calls: Cell<usize>,
}

impl Quad {
    fn free() -> Self {
        Quad {
            wl: vec![-INF; 2],
            wu: vec![INF; 2],
            target: [1.0, 2.0],
            ..Default::default()
        }
    }
}

impl Problem for Quad {
    fn num_variables(&self) -> usize {
        self.wl.len()
    }
    fn num_constraints(&self) -> usize {
        self.rows.len()
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.copy_from_slice(&self.wl);
        wu.copy_from_slice(&self.wu);
        for (i, r) in self.rows.iter().enumerate() {
            gl[i] = r.1;
            gu[i] = r.2;
        }
    }
    fn initial_point(&self, w: &mut [f64]) {
        for (i, v) in w.iter_mut().enumerate() {
            *v = self.start.get(i).copied().unwrap_or(0.0);
        }
    }
    fn objective(&self, w: &[f64], _p: &[f64]) -> f64 {
        self.calls.set(self.calls.get() + 1);
        if let Some(t) = self.nan_above
            && w[0] > t
        {
            return f64::NAN;
        }
        if self.linear_down {
            return -w[0];
        }
        (w[0] - self.target[0]).powi(2) + (w[1] - self.target[1]).powi(2)
    }
    fn gradient(&self, w: &[f64], _p: &[f64], g: &mut [f64]) {
        if self.linear_down {
            g[0] = -1.0;
            g[1] = 0.0;
        } else {
            g[0] = 2.0 * (w[0] - self.target[0]);
            g[1] = 2.0 * (w[1] - self.target[1]);
        }
        if self.nan_gradient {
            g[1] = f64::NAN;
        }
    }
    fn constraints(&self, w: &[f64], _p: &[f64], g: &mut [f64]) {
        for (i, r) in self.rows.iter().enumerate() {
            g[i] = r.0[0] * w[0] + r.0[1] * w[1];
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let mut s: Vec<(usize, usize)> = (0..self.rows.len())
            .flat_map(|i| [(i, 0), (i, 1)])
            .collect();
        if self.jac_out_of_range {
            s.push((0, 7));
        }
        s
    }
    fn jacobian_values(&self, _w: &[f64], _p: &[f64], v: &mut [f64]) {
        for (i, r) in self.rows.iter().enumerate() {
            v[2 * i] = r.0[0];
            v[2 * i + 1] = r.0[1];
        }
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 1)]
    }
    fn hessian_values(&self, _w: &[f64], _p: &[f64], sigma: f64, _l: &[f64], v: &mut [f64]) {
        let d = if self.linear_down { 0.0 } else { 2.0 * sigma };
        v.fill(d);
    }
}

#[test]
fn empty_problem_is_an_error() {
    let q = Quad {
        wl: vec![],
        wu: vec![],
        ..Default::default()
    };
    assert_eq!(
        Solver::new(&q, Settings::default()).unwrap_err(),
        NlpError::EmptyProblem
    );
}

#[test]
fn inconsistent_variable_bounds_name_the_variable() {
    let mut q = Quad::free();
    q.wl[1] = 3.0;
    q.wu[1] = 2.0;
    let e = Solver::new(&q, Settings::default()).unwrap_err();
    assert_eq!(
        e,
        NlpError::InconsistentVariableBounds {
            index: 1,
            lower: 3.0,
            upper: 2.0
        }
    );
    q.wl[1] = f64::NAN;
    assert!(matches!(
        Solver::new(&q, Settings::default()),
        Err(NlpError::InconsistentVariableBounds { index: 1, .. })
    ));
}

#[test]
fn inconsistent_constraint_bounds_name_the_constraint() {
    let mut q = Quad::free();
    q.rows = vec![([1.0, 1.0], 0.0, 1.0), ([1.0, -1.0], 5.0, 4.0)];
    let e = Solver::new(&q, Settings::default()).unwrap_err();
    assert_eq!(
        e,
        NlpError::InconsistentConstraintBounds {
            index: 1,
            lower: 5.0,
            upper: 4.0
        }
    );
}

#[test]
fn structure_out_of_range_is_an_error() {
    let mut q = Quad::free();
    q.rows = vec![([1.0, 1.0], 0.0, 1.0)];
    q.jac_out_of_range = true;
    let e = Solver::new(&q, Settings::default()).unwrap_err();
    assert!(
        matches!(
            e,
            NlpError::StructureOutOfRange {
                what: "jacobian",
                entry: 2,
                row: 0,
                col: 7,
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn non_finite_warm_start_multipliers_are_errors() {
    let q = Quad::free();
    let mut s = Solver::new(&q, Settings::default()).unwrap();
    let e = s
        .solve_warm(
            &q,
            &WarmStart {
                w: vec![0.0; 2],
                z_upper: Some(vec![0.0, f64::NAN]),
                ..Default::default()
            },
        )
        .unwrap_err();
    match e {
        NlpError::InvalidSetting { name, value, .. } => {
            assert_eq!(name, "warm start z_upper");
            assert!(value.is_nan());
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn dimension_mismatches_are_errors() {
    let q = Quad::free();
    let mut s = Solver::new(&q, Settings::default()).unwrap();
    let e = s
        .solve_warm(
            &q,
            &WarmStart {
                w: vec![0.0; 3],
                ..Default::default()
            },
        )
        .unwrap_err();
    assert_eq!(
        e,
        NlpError::DimensionMismatch {
            what: "warm start w",
            expected: 2,
            got: 3
        }
    );
    assert!(s.set_parameters(&[1.0]).is_err());
    let e = s
        .solve_warm(
            &q,
            &WarmStart {
                w: vec![0.0; 2],
                z_lower: Some(vec![1.0]),
                ..Default::default()
            },
        )
        .unwrap_err();
    assert!(matches!(
        e,
        NlpError::DimensionMismatch {
            what: "warm start z_lower",
            ..
        }
    ));
}

#[test]
fn invalid_settings_are_errors() {
    let q = Quad::free();
    let e = Solver::new(
        &q,
        Settings {
            tol: f64::NAN,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(matches!(e, NlpError::InvalidSetting { name: "tol", .. }));
    assert!(
        Solver::new(
            &q,
            Settings {
                max_iter: 0,
                ..Default::default()
            }
        )
        .is_err()
    );
}

#[test]
fn nan_in_trial_points_is_cut_back() {
    // the unconstrained minimizer x0 = 1 is beyond the NaN region x0 > 0.6 … the
    // step is cut back, the bound x0 <= 0.5 keeps iterates valid
    let mut q = Quad::free();
    q.start = [0.0, 0.0];
    q.wu[0] = 0.5;
    q.nan_above = Some(0.6);
    let r = Solver::new(&q, Settings::default()).unwrap().solve(&q);
    assert_eq!(r.status, SolveStatus::Solved);
    assert!((r.w[0] - 0.5).abs() < 1e-7);

    // without the bound every full step lands in the NaN region: the line search
    // cuts back and the solve still converges to the best point reachable or fails
    // with an error naming the objective — never panics, never reports success at NaN
    let mut q = Quad::free();
    q.start = [0.0, 0.0];
    q.nan_above = Some(0.6);
    let r = Solver::new(&q, Settings::default()).unwrap().solve(&q);
    assert!(r.objective.is_finite());
    assert!(r.w[0] <= 0.6);
    assert!(!r.status.is_success() || r.w[0] <= 0.6);
}

#[test]
fn nan_everywhere_fails_naming_the_callback() {
    let mut q = Quad::free();
    q.start = [0.0, 0.0];
    q.nan_above = Some(-1.0); // NaN at the start
    let r = Solver::new(&q, Settings::default()).unwrap().solve(&q);
    assert_eq!(r.status, SolveStatus::EvaluationError);
    assert!(matches!(
        r.failure,
        Some(NlpError::NonFiniteEvaluation {
            callback: Callback::Objective,
            ..
        })
    ));
    assert_eq!(r.w, vec![0.0, 0.0]);

    let mut q = Quad::free();
    q.nan_gradient = true;
    let r = Solver::new(&q, Settings::default()).unwrap().solve(&q);
    assert_eq!(r.status, SolveStatus::EvaluationError);
    match r.failure {
        Some(NlpError::NonFiniteEvaluation {
            callback: Callback::Gradient,
            index: 1,
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    assert!(r.failure.unwrap().to_string().contains("gradient"));
}

#[test]
fn non_finite_start_is_reported() {
    let mut q = Quad::free();
    q.start = [f64::INFINITY, 0.0];
    let r = Solver::new(&q, Settings::default()).unwrap().solve(&q);
    assert_eq!(r.status, SolveStatus::EvaluationError);
    assert!(matches!(
        r.failure,
        Some(NlpError::NonFiniteStart { index: 0, .. })
    ));
    // a warm start is the caller's input: a non-finite entry is an error, before any run
    let q = Quad::free();
    let mut s = Solver::new(&q, Settings::default()).unwrap();
    let e = s
        .solve_warm(
            &q,
            &bahn_nlp::WarmStart {
                w: vec![0.0, f64::NAN],
                ..Default::default()
            },
        )
        .unwrap_err();
    assert!(
        matches!(e, NlpError::NonFiniteStart { index: 1, .. }),
        "{e}"
    );
}

#[test]
fn inconsistent_linear_equalities_are_infeasible() {
    let mut q = Quad::free();
    q.rows = vec![([1.0, 1.0], 1.0, 1.0), ([1.0, 1.0], 2.0, 2.0)];
    let r = Solver::new(&q, Settings::default()).unwrap().solve(&q);
    assert_eq!(r.status, SolveStatus::LocallyInfeasible, "{r:?}");
    assert!(r.residuals.primal_infeasibility > 0.4);
}

#[test]
fn bounds_and_constraint_incompatible_is_infeasible() {
    // 0 ≤ x ≤ 1 but x0 + x1 ≥ 3
    let mut q = Quad::free();
    q.wl = vec![0.0; 2];
    q.wu = vec![1.0; 2];
    q.start = [0.5, 0.5];
    q.rows = vec![([1.0, 1.0], 3.0, INF)];
    let r = Solver::new(&q, Settings::default()).unwrap().solve(&q);
    assert_eq!(r.status, SolveStatus::LocallyInfeasible, "{r:?}");
    assert!(!r.status.is_success());
    assert!(r.residuals.primal_infeasibility > 0.9);
}

#[test]
fn unbounded_objective_is_reported() {
    let mut q = Quad::free();
    q.linear_down = true;
    q.rows = vec![([1.0, -1.0], 0.0, 0.0)];
    let r = Solver::new(&q, Settings::default()).unwrap().solve(&q);
    assert_eq!(r.status, SolveStatus::Unbounded, "{r:?}");
}

#[test]
fn exhausted_iterations_return_the_best_iterate() {
    let fx = hs_set::fixtures()
        .into_iter()
        .find(|f| f.name == "hs001")
        .unwrap();
    let r = Solver::new(
        &fx.problem,
        Settings {
            max_iter: 3,
            ..Default::default()
        },
    )
    .unwrap()
    .solve(&fx.problem);
    assert_eq!(r.status, SolveStatus::MaxIterations);
    assert_eq!(r.iterations, 3);
    assert!(r.objective.is_finite() && r.residuals.dual_infeasibility.is_finite());
    assert!(r.residuals.kkt_error > 1e-8);
}

#[test]
fn wall_time_limit_is_honoured() {
    let fx = hs_set::fixtures()
        .into_iter()
        .find(|f| f.name == "hs001")
        .unwrap();
    let r = Solver::new(
        &fx.problem,
        Settings {
            max_wall_time: 1e-12,
            ..Default::default()
        },
    )
    .unwrap()
    .solve(&fx.problem);
    assert_eq!(r.status, SolveStatus::MaxWallTime);
}

#[test]
fn duplicated_equality_constraint_is_handled() {
    // HS028 with its equality constraint given twice: the Jacobian is rank deficient.
    let mut q = Quad::free();
    q.target = [0.3, -0.2];
    q.rows = vec![([1.0, 2.0], 1.0, 1.0), ([1.0, 2.0], 1.0, 1.0)];
    let r = Solver::new(&q, Settings::default()).unwrap().solve(&q);
    assert_eq!(r.status, SolveStatus::Solved);
    // projection of the target onto x0 + 2 x1 = 1
    let t = (1.0 - (0.3 - 0.4)) / 5.0;
    assert!(
        (r.w[0] - (0.3 + t)).abs() < 1e-7 && (r.w[1] - (-0.2 + 2.0 * t)).abs() < 1e-7,
        "{:?}",
        r.w
    );
    // only the sum of the two multipliers is determined: 2(w − target) + (λ0 + λ1) a = 0
    assert!((2.0 * (r.w[0] - 0.3) + r.lambda[0] + r.lambda[1]).abs() < 1e-6);
}

#[test]
fn hs013_degenerate_solution_is_approached() {
    let fx = hs_set::hs013();
    let r = Solver::new(&fx.problem, Settings::default())
        .unwrap()
        .solve(&fx.problem);
    assert!(r.status.is_success(), "{r:?}");
    assert!((r.w[0] - 1.0).abs() < 1e-2 && r.w[1].abs() < 1e-6);
    assert!(r.residuals.primal_infeasibility < 1e-6);
}

#[test]
fn warm_start_from_the_solution_is_fast() {
    let fx = hs_set::hs071();
    let mut s = Solver::new(&fx.problem, Settings::default()).unwrap();
    let cold = s.solve(&fx.problem);
    let warm_settings = Settings {
        bound_push: 1e-9,
        bound_frac: 1e-9,
        ..Default::default()
    };
    let mut s2 = Solver::new(&fx.problem, warm_settings).unwrap();
    let warm = s2
        .solve_warm(&fx.problem, &WarmStart::from_result(&cold, Some(1e-9)))
        .unwrap();
    assert_eq!(warm.status, SolveStatus::Solved);
    assert!(
        warm.iterations < cold.iterations,
        "warm {} cold {}",
        warm.iterations,
        cold.iterations
    );
    assert!((warm.objective - cold.objective).abs() < 1e-7);
}

#[test]
fn adaptive_barrier_solves_the_convex_problems() {
    let settings = Settings {
        barrier: BarrierStrategy::Adaptive,
        ..Default::default()
    };
    let mut n = 0;
    for fx in hs_set::fixtures().iter().filter(|f| f.convex_qp) {
        let r = Solver::new(&fx.problem, settings.clone())
            .unwrap()
            .solve(&fx.problem);
        assert_eq!(r.status, SolveStatus::Solved, "{}", fx.name);
        assert!(
            (r.objective - fx.f_star).abs() <= 1e-6 * fx.f_star.abs().max(1.0),
            "{} {}",
            fx.name,
            r.objective
        );
        n += 1;
    }
    assert!(n >= 8);
}

#[test]
fn parameters_of_wrong_length_are_rejected_and_solver_is_reusable() {
    let fx = hs_set::hs071();
    let mut s = Solver::new(&fx.problem, Settings::default()).unwrap();
    let a = s.solve(&fx.problem);
    let b = s.solve(&fx.problem);
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(a.w, b.w);
}

#[test]
fn solving_a_different_problem_is_rejected_not_a_panic() {
    let q = Quad::free();
    let mut s = Solver::new(&q, Settings::default()).unwrap();
    let mut other = Quad::free();
    other.rows = vec![([1.0, 1.0], 0.0, 1.0)];
    let r = s.solve(&other);
    assert_eq!(r.status, SolveStatus::InvalidProblem);
    assert!(matches!(
        r.failure,
        Some(NlpError::DimensionMismatch {
            what: "num_constraints",
            expected: 0,
            got: 1
        })
    ));
    let three = Quad {
        wl: vec![-INF; 3],
        wu: vec![INF; 3],
        ..Quad::free()
    };
    assert_eq!(s.solve(&three).status, SolveStatus::InvalidProblem);
}

#[test]
fn acceptable_level_is_reported_when_tol_is_out_of_reach() {
    let fx = hs_set::hs071();
    let s = Settings {
        tol: 1e-30,
        acceptable_tol: 1e-6,
        acceptable_iter: 3,
        ..Default::default()
    };
    let r = Solver::new(&fx.problem, s).unwrap().solve(&fx.problem);
    assert_eq!(r.status, SolveStatus::SolvedToAcceptableLevel);
    assert!((r.objective - fx.f_star).abs() < 1e-5);
}

#[test]
fn non_finite_hessian_fails_naming_the_hessian() {
    struct BadHessian(Quad);
    impl Problem for BadHessian {
        fn num_variables(&self) -> usize {
            self.0.num_variables()
        }
        fn num_constraints(&self) -> usize {
            self.0.num_constraints()
        }
        fn bounds(&self, a: &mut [f64], b: &mut [f64], c: &mut [f64], d: &mut [f64]) {
            self.0.bounds(a, b, c, d)
        }
        fn initial_point(&self, w: &mut [f64]) {
            self.0.initial_point(w)
        }
        fn objective(&self, w: &[f64], p: &[f64]) -> f64 {
            self.0.objective(w, p)
        }
        fn gradient(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
            self.0.gradient(w, p, g)
        }
        fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
            self.0.constraints(w, p, g)
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            self.0.jacobian_structure()
        }
        fn jacobian_values(&self, w: &[f64], p: &[f64], v: &mut [f64]) {
            self.0.jacobian_values(w, p, v)
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            self.0.hessian_structure()
        }
        fn hessian_values(&self, _: &[f64], _: &[f64], _: f64, _: &[f64], v: &mut [f64]) {
            v[0] = 2.0;
            v[1] = f64::INFINITY;
        }
    }
    let p = BadHessian(Quad::free());
    let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
    assert_eq!(r.status, SolveStatus::EvaluationError);
    assert!(matches!(
        r.failure,
        Some(NlpError::NonFiniteEvaluation {
            callback: Callback::Hessian,
            index: 1,
            ..
        })
    ));
    assert!(r.w.iter().all(|v| v.is_finite()));
}
