//! Sensitivities of a nonlinear parametric problem with an active nonlinear
//! inequality, an equality and an active variable bound, checked against
//! central finite differences of exact solves; approximations checked against
//! fresh exact solves at p_pert.

#[path = "common/fd_sensitivity.rs"]
mod fd_sensitivity;

use bahn_nlp::SolveResult;
use bahn_nlp::dual::num_dual::DualNum;
use bahn_nlp::dual::{BlockProblem, ParametricBlock};
use bahn_nlp::sensitivity::{
    ApproximationStatus, IterativeStart, RowState, Sensitivity, SensitivitySettings,
};

struct Obj;
impl ParametricBlock<3, 2> for Obj {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 3], p: &[T; 2], o: &mut [T]) {
        let a = w[0] - p[0] * 2.0;
        let b = w[1] - p[1];
        let c = w[2] - 1.0;
        o[0] = a * a + b * b + c * c + w[0] * w[1] * 0.1;
    }
}
struct Con;
impl ParametricBlock<3, 2> for Con {
    fn num_outputs(&self) -> usize {
        2
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 3], p: &[T; 2], o: &mut [T]) {
        o[0] = w[0] * w[0] + w[1] * w[1] + w[2] * w[2] - p[0]; // ≤ 2
        o[1] = w[0] - w[1] + p[1] * w[2]; // = 0.2
    }
}

fn problem() -> BlockProblem {
    let mut bp = BlockProblem::new(3, 2);
    bp.set_bounds(2, f64::NEG_INFINITY, 0.5).unwrap();
    bp.add_parametric_objective::<_, 3, 2, 5>(Obj, [0, 1, 2], [0, 1])
        .unwrap();
    bp.add_parametric_constraint::<_, 3, 2, 5>(
        Con,
        [0, 1, 2],
        [0, 1],
        &[f64::NEG_INFINITY, 0.2],
        &[2.0, 0.2],
    )
    .unwrap();
    bp
}

fn exact(bp: &BlockProblem, p: &[f64]) -> SolveResult {
    fd_sensitivity::exact_at(bp, p, 1e-11)
}

const P_NOM: [f64; 2] = [1.0, 0.5];

#[test]
fn active_set_has_inequality_equality_and_bound() {
    let bp = problem();
    let s = Sensitivity::new(
        &bp,
        &P_NOM,
        &exact(&bp, &P_NOM),
        SensitivitySettings::default(),
    )
    .unwrap();
    let r = s.active_set();
    assert_eq!(
        r.rows,
        vec![RowState::Upper, RowState::Equality, RowState::Upper],
        "{r:?}"
    );
    assert_eq!(r.bound_variables, vec![2]);
    assert!(r.strict_complementarity && r.licq_and_sosc);
}

#[test]
fn sensitivities_match_finite_differences_of_exact_solves() {
    let bp = problem();
    let s = Sensitivity::new(
        &bp,
        &P_NOM,
        &exact(&bp, &P_NOM),
        SensitivitySettings::default(),
    )
    .unwrap();
    fd_sensitivity::assert_sensitivities_match_central_differences(
        &s,
        |p| exact(&bp, p),
        &P_NOM,
        1e-4,
        1e-5,
    );
}

#[test]
fn predictor_error_is_second_order_and_iterative_plus_is_exact() {
    let bp = problem();
    let mut s = Sensitivity::new(
        &bp,
        &P_NOM,
        &exact(&bp, &P_NOM),
        SensitivitySettings::default(),
    )
    .unwrap();
    let mut a = s.new_approximation();
    let mut errs = vec![];
    for t in [0.02, 0.01] {
        let pp = [P_NOM[0] + t, P_NOM[1] - 0.5 * t];
        let e = exact(&bp, &pp);
        s.first_order(&bp, &pp, &mut a).unwrap();
        let err = (0..3).fold(0.0_f64, |m, i| m.max((a.w[i] - e.w[i]).abs()));
        errs.push(err);
        // the nonlinear constraint is violated at second order: inadmissible
        assert!(a.max_violation > 0.0);
        s.iterative_plus(&bp, &pp, &mut a).unwrap();
        assert_eq!(a.status, ApproximationStatus::Converged);
        assert!(a.is_success());
        for i in 0..3 {
            assert!((a.w[i] - e.w[i]).abs() < 1e-8, "{:?} vs {:?}", a.w, e.w);
        }
        assert!(
            (bp_objective(&bp, &a.w, &pp) - e.objective).abs() < 1e-9 * (1.0 + e.objective.abs())
        );
    }
    // halving Δp divides the predictor error by ≈ 4
    let ratio = errs[0] / errs[1];
    assert!(ratio > 3.5 && ratio < 4.5, "errors {errs:?}");
}

fn bp_objective(bp: &BlockProblem, w: &[f64], p: &[f64]) -> f64 {
    use bahn_nlp::Problem;
    bp.objective(w, p)
}

#[test]
fn large_perturbations_change_the_active_set() {
    // Perturbations that change the active set (the bound w2 ≤ 0.5 or the
    // sphere leaves it): iterative+ must find the exact solution's point.
    let bp = problem();
    let mut s = Sensitivity::new(
        &bp,
        &P_NOM,
        &exact(&bp, &P_NOM),
        SensitivitySettings::default(),
    )
    .unwrap();
    let mut a = s.new_approximation();
    for pp in [[0.2, 0.5], [1.0, -1.0], [3.0, 2.0], [-1.0, 0.0]] {
        let e = exact(&bp, &pp);
        s.iterative_plus(&bp, &pp, &mut a).unwrap();
        println!(
            "{pp:?}: {:?} w {:?} exact {:?} changes {}",
            a.status, a.w, e.w, a.active_set_changes
        );
        assert!(a.is_success(), "{pp:?}: {a:?}");
        assert!(a.active_set_changes >= 1, "{pp:?}");
        for i in 0..3 {
            assert!(
                (a.w[i] - e.w[i]).abs() < 1e-7,
                "{pp:?}: {:?} vs {:?}",
                a.w,
                e.w
            );
        }
    }
}

/// `f = ½(2 + p) w₀² + ½(1 + 2p) w₁² + ½ p w₀ w₁ − w₀ − 2 w₁`: a quadratic whose
/// Hessian depends on p, so the KKT residual at p_pert is linear in w with a
/// matrix other than the frozen (nominal) one.
struct ParamQuadratic;
impl ParametricBlock<2, 1> for ParamQuadratic {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 2], p: &[T; 1], o: &mut [T]) {
        let half = 0.5;
        o[0] = (p[0] + 2.0) * w[0] * w[0] * half
            + (p[0] * 2.0 + 1.0) * w[1] * w[1] * half
            + p[0] * w[0] * w[1] * half
            - w[0]
            - w[1] * 2.0;
    }
}

#[test]
fn secant_updates_end_a_linear_residual_in_two_n_steps() {
    // On a linear residual F(x) = A x − b, Broyden's method from any initial
    // matrix ends at the solution in at most 2n steps (Gay 1979), n = 2 here;
    // the plain frozen-matrix iteration contracts by ρ(I − M⁻¹A) ≈ 0.1 per step.
    let mut bp = BlockProblem::new(2, 1);
    bp.add_parametric_objective::<_, 2, 1, 3>(ParamQuadratic, [0, 1], [0])
        .unwrap();
    let nominal = exact(&bp, &[1.0]);
    let p = 1.3;
    // closed form: H(p) w = (1, 2)
    let (a, b, c) = (p + 2.0, 2.0 * p + 1.0, 0.5 * p);
    let det = a * b - c * c;
    let w_exact = [(b - 2.0 * c) / det, (2.0 * a - c) / det];
    let mut iterations = vec![];
    for memory in [0, 8] {
        let settings = SensitivitySettings {
            broyden_memory: memory,
            kkt_tol: 1e-12,
            ..Default::default()
        };
        let mut s = Sensitivity::new(&bp, &[1.0], &nominal, settings).unwrap();
        let mut a = s.new_approximation();
        s.iterative(&bp, &[p], &mut a).unwrap();
        assert_eq!(a.status, ApproximationStatus::Converged, "memory {memory}");
        for i in 0..2 {
            assert!(
                (a.w[i] - w_exact[i]).abs() < 1e-11,
                "{:?} vs {w_exact:?}",
                a.w
            );
        }
        iterations.push(a.iterations);
    }
    println!("iterations without / with secant updates: {iterations:?}");
    assert!(iterations[0] >= 8, "{iterations:?}");
    assert!(iterations[1] <= 4, "{iterations:?}");
}

#[test]
fn secant_updates_speed_up_the_frozen_iteration() {
    // The frozen matrix holds the nominal Hessian and Jacobian, so the plain
    // Newton-type iteration converges linearly; the good-Broyden updates
    // (`broyden_memory`) must reach the same exact point in fewer iterations.
    let bp = problem();
    let nominal = exact(&bp, &P_NOM);
    let mut iterations = vec![];
    for memory in [0, 8] {
        let settings = SensitivitySettings {
            broyden_memory: memory,
            kkt_tol: 1e-11,
            ..Default::default()
        };
        let mut s = Sensitivity::new(&bp, &P_NOM, &nominal, settings).unwrap();
        let mut a = s.new_approximation();
        let mut total = 0;
        for t in [0.1, 0.2, 0.3] {
            let pp = [P_NOM[0] + t, P_NOM[1] - 0.5 * t];
            let e = exact(&bp, &pp);
            s.iterative(&bp, &pp, &mut a).unwrap();
            assert_eq!(
                a.status,
                ApproximationStatus::Converged,
                "memory {memory}, t {t}"
            );
            for i in 0..3 {
                assert!((a.w[i] - e.w[i]).abs() < 1e-8, "{:?} vs {:?}", a.w, e.w);
            }
            total += a.iterations;
        }
        iterations.push(total);
    }
    println!("iterations without / with secant updates: {iterations:?}");
    assert!(iterations[1] < iterations[0], "{iterations:?}");
}

#[test]
fn factorization_limit_stops_a_call_and_is_a_failure() {
    // The large perturbations change the active set and need refactorizations; with a
    // budget of one the calls that need more stop early, reported as failures. (The budget
    // is that of the Newton-type steps from the first-order estimate; the second attempt of
    // `IterativeStart::Auto` from the directional homotopy is bounded through its pieces.)
    let bp = problem();
    let nominal = exact(&bp, &P_NOM);
    let settings = SensitivitySettings {
        max_factorizations: 1,
        iterative_start: IterativeStart::FirstOrder,
        ..Default::default()
    };
    let mut s = Sensitivity::new(&bp, &P_NOM, &nominal, settings).unwrap();
    let mut a = s.new_approximation();
    let mut limited = 0;
    for pp in [[0.2, 0.5], [1.0, -1.0], [3.0, 2.0], [-1.0, 0.0]] {
        s.iterative_plus(&bp, &pp, &mut a).unwrap();
        assert!(a.factorizations <= 1, "{pp:?}: {a:?}");
        if a.status == ApproximationStatus::FactorizationLimit {
            assert!(!a.is_success(), "{pp:?}: {a:?}");
            limited += 1;
        }
    }
    assert!(limited >= 1);
    let bad = SensitivitySettings {
        max_factorizations: 0,
        ..Default::default()
    };
    assert!(bad.validate().is_err());
}
