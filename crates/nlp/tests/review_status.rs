//! Review findings on status honesty and input validation of the solver: each test
//! failed before its fix.

use std::sync::mpsc;
use std::time::Duration;

use bahn_nlp::dual::{BlockProblem, DenseBlock, num_dual::DualNum};
use bahn_nlp::{NlpError, Settings, SolveStatus, Solver, WarmStart};

macro_rules! block {
    ($name:ident, $n:expr, $m:expr, |$x:ident, $o:ident| $body:block) => {
        struct $name;
        impl DenseBlock<$n> for $name {
            fn num_outputs(&self) -> usize {
                $m
            }
            fn eval<T: DualNum<Primitive = f64> + Copy>(
                &self,
                $x: &[T; $n],
                _: &[f64],
                $o: &mut [T],
            ) $body
        }
    };
}

block!(Target, 2, 1, |x, o| {
    o[0] = (x[0] - 1.0) * (x[0] - 1.0) + (x[1] - 2.0) * (x[1] - 2.0);
});
block!(SumSq, 2, 1, |x, o| {
    o[0] = x[0] * x[0] + x[1] * x[1];
});
block!(Constant, 2, 1, |x, o| {
    o[0] = x[0] * 0.0 + 0.1;
});
block!(ZeroRow, 2, 1, |x, o| {
    o[0] = x[0] * 0.0;
});
block!(Steep, 2, 1, |x, o| {
    o[0] = x[0] * 1e8;
});
block!(WbConstraints, 3, 2, |x, o| {
    o[0] = x[0] * x[0] - x[1] - 1.0;
    o[1] = x[0] - x[2] - 0.5;
});
block!(WbObjective, 3, 1, |x, o| {
    o[0] = x[0];
});

/// min (x−1)² + (y−2)² s.t. `row` = 0.
fn with_equality<B: DenseBlock<2> + 'static>(row: B) -> BlockProblem {
    let mut p = BlockProblem::new(2, 0);
    p.add_objective(Target, [0, 1]).unwrap();
    p.add_constraint(row, [0, 1], &[0.0], &[0.0]).unwrap();
    p
}

/// Runs `f` on a thread; panics if it does not finish within `secs` (a hang).
fn within<T: Send + 'static>(secs: u64, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(secs))
        .expect("the call did not return (hang)")
}

#[test]
fn acceptable_level_never_reports_an_infeasible_point() {
    // 0·x + 0.1 = 0 has no solution; with a loose acceptable_tol the scaled KKT error
    // (0.1) is "acceptable", but the violation 0.1 is far above constr_viol_tol.
    let p = with_equality(Constant);
    let s = Settings {
        acceptable_tol: 0.2,
        max_iter: 100,
        ..Default::default()
    };
    let r = Solver::new(&p, s).unwrap().solve(&p);
    assert!(r.residuals.primal_infeasibility > 0.09, "{:?}", r.residuals);
    assert!(!r.status.is_success(), "{:?} at violation 0.1", r.status);
}

#[test]
fn a_large_variable_bound_is_honoured_within_constr_viol_tol() {
    // min x² + y² s.t. x ≥ 1e5: the internal bound relaxation 1e-8·|x_L| = 1e-3
    // exceeded constr_viol_tol = 1e-4, and the result was Solved at x = 1e5 − 1e-3.
    let mut p = BlockProblem::new(2, 0);
    p.set_bounds(0, 1e5, f64::INFINITY).unwrap();
    p.set_initial_point(&[2e5, 0.0]).unwrap();
    p.add_objective(SumSq, [0, 1]).unwrap();
    let s = Settings::default();
    let tol = s.constr_viol_tol;
    let r = Solver::new(&p, s).unwrap().solve(&p);
    assert_eq!(r.status, SolveStatus::Solved);
    assert!(
        r.w[0] >= 1e5 - tol,
        "x = {} violates x ≥ 1e5 by {}",
        r.w[0],
        1e5 - r.w[0]
    );
    assert!(r.residuals.primal_infeasibility <= tol, "{:?}", r.residuals);
}

#[test]
fn a_large_constraint_bound_is_honoured_within_constr_viol_tol() {
    // min x² + y² s.t. 1e8 x ≥ 1e8: the slack's relaxation was 1e-8·1e8 = 1 in g, and
    // the result was Solved with g = 1e8 − 0.87.
    let mut p = BlockProblem::new(2, 0);
    p.set_initial_point(&[2.0, 0.0]).unwrap();
    p.add_objective(SumSq, [0, 1]).unwrap();
    p.add_constraint(Steep, [0, 1], &[1e8], &[f64::INFINITY])
        .unwrap();
    let s = Settings::default();
    let tol = s.constr_viol_tol;
    let r = Solver::new(&p, s).unwrap().solve(&p);
    assert!(r.status.is_success(), "{:?}", r.status);
    let viol = 1e8 - r.constraint_values[0];
    assert!(viol <= tol, "g violates its bound by {viol} > {tol}");
    assert!(r.residuals.primal_infeasibility <= tol, "{:?}", r.residuals);
}

#[test]
fn an_infinite_warm_start_mu_is_an_error_not_a_hang() {
    let r = within(20, || {
        let p = with_equality(ZeroRow);
        let mut s = Solver::new(&p, Settings::default()).unwrap();
        s.solve_warm(
            &p,
            &WarmStart {
                w: vec![1.0, 1.0],
                mu: Some(f64::INFINITY),
                ..Default::default()
            },
        )
        .map(|r| r.status)
    });
    assert!(
        matches!(
            r,
            Err(NlpError::InvalidSetting {
                name: "warm start mu",
                ..
            })
        ),
        "{r:?}"
    );
}

#[test]
fn non_finite_settings_are_rejected_by_name() {
    let inf = f64::INFINITY;
    let cases: [(&str, Settings); 6] = [
        (
            "mu_init",
            Settings {
                mu_init: inf,
                ..Default::default()
            },
        ),
        (
            "tol",
            Settings {
                tol: inf,
                ..Default::default()
            },
        ),
        (
            "acceptable_tol",
            Settings {
                acceptable_tol: inf,
                ..Default::default()
            },
        ),
        (
            "bound_mult_init",
            Settings {
                bound_mult_init: inf,
                ..Default::default()
            },
        ),
        (
            "obj_scaling_factor",
            Settings {
                obj_scaling_factor: inf,
                ..Default::default()
            },
        ),
        (
            "barrier_tol_factor",
            Settings {
                barrier_tol_factor: inf,
                ..Default::default()
            },
        ),
    ];
    for (name, s) in cases {
        match s.validate() {
            Err(NlpError::InvalidSetting {
                name: got, value, ..
            }) => {
                assert_eq!(got, name);
                assert_eq!(value, inf);
            }
            other => panic!("{name} = ∞ accepted: {other:?}"),
        }
    }
    // ∞ stays valid where it means "no limit"
    let s = Settings {
        max_wall_time: inf,
        constr_mult_init_max: inf,
        diverging_iterates_tol: inf,
        nlp_scaling_max_gradient: inf,
        ..Default::default()
    };
    assert!(s.validate().is_ok());
}

#[test]
fn non_finite_parameters_are_rejected() {
    let p = with_equality(ZeroRow);
    let mut p1 = BlockProblem::new(2, 1);
    p1.add_objective(Target, [0, 1]).unwrap();
    let mut s = Solver::new(&p1, Settings::default()).unwrap();
    let e = s.set_parameters(&[f64::NAN]).unwrap_err();
    assert!(e.to_string().contains("parameter"), "{e}");
    assert!(Solver::new(&p, Settings::default()).is_ok());
}

#[test]
fn a_zero_constraint_row_with_nonzero_bound_is_locally_infeasible() {
    // 0·x = 1: each Newton step is zero in w (Δλ = c/δ_c is huge); the "tiny step" rule
    // accepted it 3000 times and the solve ended in MaxIterations with λ ≈ −8e11.
    let mut p = BlockProblem::new(2, 0);
    p.add_objective(Target, [0, 1]).unwrap();
    p.add_constraint(ZeroRow, [0, 1], &[1.0], &[1.0]).unwrap();
    let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
    assert_eq!(r.status, SolveStatus::LocallyInfeasible, "{r:?}");
    assert!(r.iterations < 50, "{} iterations", r.iterations);
}

#[test]
fn the_restoration_iteration_limit_is_not_reported_as_infeasibility() {
    // Wächter & Biegler's example (feasible: solved in 20 iterations with the default
    // 200 restoration iterations). With 1 restoration iteration the phase stops early,
    // which proves nothing about feasibility: it must not say LocallyInfeasible.
    let mut p = BlockProblem::new(3, 0);
    p.set_bounds(1, 0.0, f64::INFINITY).unwrap();
    p.set_bounds(2, 0.0, f64::INFINITY).unwrap();
    p.set_initial_point(&[-2.0, 1.0, 1.0]).unwrap();
    p.add_objective(WbObjective, [0, 1, 2]).unwrap();
    p.add_constraint(WbConstraints, [0, 1, 2], &[0.0, 0.0], &[0.0, 0.0])
        .unwrap();
    let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
    assert_eq!(r.status, SolveStatus::Solved);
    let s = Settings {
        max_restoration_iter: 1,
        ..Default::default()
    };
    let r = Solver::new(&p, s).unwrap().solve(&p);
    assert_eq!(r.status, SolveStatus::RestorationFailed, "{r:?}");
}

/// min x⁴/4 − x from x = 3, whose gradient is NaN on (2, 2.1); the first Newton step
/// lands at x = 2.037 (objective finite there).
struct NanGradientBand;

impl bahn_nlp::Problem for NanGradientBand {
    fn num_variables(&self) -> usize {
        1
    }
    fn num_constraints(&self) -> usize {
        0
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], _: &mut [f64], _: &mut [f64]) {
        wl[0] = f64::NEG_INFINITY;
        wu[0] = f64::INFINITY;
    }
    fn initial_point(&self, w: &mut [f64]) {
        w[0] = 3.0;
    }
    fn objective(&self, w: &[f64], _: &[f64]) -> f64 {
        w[0].powi(4) / 4.0 - w[0]
    }
    fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) {
        g[0] = if w[0] > 2.0 && w[0] < 2.1 {
            f64::NAN
        } else {
            w[0].powi(3) - 1.0
        };
    }
    fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![]
    }
    fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0)]
    }
    fn hessian_values(&self, w: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) {
        v[0] = s * 3.0 * w[0] * w[0];
    }
}

#[test]
fn a_non_finite_gradient_at_the_trial_point_cuts_the_step_back() {
    // Problem's documentation: "A callback signals a failed evaluation by returning a
    // non-finite value; the solver then cuts the step back". For ∇f the solve ended with
    // EvaluationError at iteration 0, returning the point x = 2.037 where ∇f is NaN.
    let s = Settings {
        nlp_scaling_max_gradient: 0.0,
        ..Default::default()
    };
    let r = Solver::new(&NanGradientBand, s)
        .unwrap()
        .solve(&NanGradientBand);
    assert_eq!(r.status, SolveStatus::Solved, "{r:?}");
    assert!((r.w[0] - 1.0).abs() < 1e-7, "{:?}", r.w);
}

block!(Downhill, 2, 1, |x, o| {
    o[0] = -x[0] * x[0] * x[0] * x[0];
});
block!(NegativeSquare, 2, 1, |x, o| {
    o[0] = x[1] * x[1] + 1.0;
});

/// An objective that decreases without bound while the constraints cannot be met is not
/// `Unbounded` ("on the feasible set"): min −x⁴ s.t. y² + 1 = 0 has no feasible point.
#[test]
fn an_objective_below_minus_1e20_at_an_infeasible_point_is_not_unbounded() {
    let (status, residuals) = within(20, || {
        let mut p = BlockProblem::new(2, 0);
        p.add_objective(Downhill, [0, 1]).unwrap();
        p.add_constraint(NegativeSquare, [0, 1], &[0.0], &[0.0])
            .unwrap();
        p.set_initial_point(&[10.0, 1.0]).unwrap();
        let settings = Settings {
            max_iter: 200,
            ..Settings::default()
        };
        let r = Solver::new(&p, settings).unwrap().solve(&p);
        (r.status, r.residuals)
    });
    assert!(!status.is_success(), "{status:?}");
    assert_ne!(status, SolveStatus::Unbounded, "{residuals:?}");
}

block!(SlowConstant, 2, 1, |x, o| {
    // a slow model evaluation (2 ms per call)
    std::thread::sleep(Duration::from_millis(2));
    o[0] = x[0] * 0.0 + 0.1;
});

/// `max_wall_time` holds inside feasibility restoration too: 0·x + 0.1 = 0 with slow
/// callbacks enters restoration, whose stagnation test needs at least ten steps (each with
/// several 2 ms evaluations); with a 40 ms budget the solve stops with MaxWallTime instead
/// of finishing the phase first.
#[test]
fn restoration_honours_the_wall_time_limit() {
    let p = with_equality(SlowConstant);
    let s = Settings {
        max_wall_time: 0.04,
        ..Default::default()
    };
    let t = std::time::Instant::now();
    let r = Solver::new(&p, s).unwrap().solve(&p);
    let elapsed = t.elapsed().as_secs_f64();
    assert_eq!(r.status, SolveStatus::MaxWallTime, "after {elapsed} s");
}
