//! Review tests of `Sensitivity::approximate`, the QP model and the certificates of the iterative schemes.

use bahn_nlp::Problem;
use bahn_nlp::dual::num_dual::DualNum;
use bahn_nlp::dual::{BlockProblem, ParametricBlock};
use bahn_nlp::sensitivity::{
    ApproximationStatus, DEFAULT_ORDER, Method, SecondOrder, Sensitivity, SensitivityError,
    SensitivitySettings,
};
use bahn_nlp::{Settings, SolveResult, Solver};

#[path = "common/lq.rs"]
mod lq;
use lq::Lq;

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
        wl: vec![f64::NEG_INFINITY; 2],
        wu: vec![f64::INFINITY; 2],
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

struct Linear;
impl ParametricBlock<2, 1> for Linear {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 2], p: &[T; 1], o: &mut [T]) {
        o[0] = -(p[0] * w[0]);
    }
}
struct Circle;
impl ParametricBlock<2, 1> for Circle {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 2], _: &[T; 1], o: &mut [T]) {
        o[0] = w[0] * w[0] + w[1] * w[1];
    }
}

/// `min −p w0` on the circle `w0² + w1² = 1`: at p > 0 the minimum is (1, 0) with
/// λ = p/2 (∇²L = 2λ I = p I, positive definite), at p < 0 the point (1, 0) is the
/// maximum (λ = p/2 < 0, ∇²L = p I negative definite) and (−1, 0) the minimum.
fn circle() -> BlockProblem {
    let mut bp = BlockProblem::new(2, 1);
    bp.set_initial_point(&[0.8, 0.1]).unwrap();
    bp.add_parametric_objective::<_, 2, 1, 3>(Linear, [0, 1], [0])
        .unwrap();
    bp.add_parametric_constraint::<_, 2, 1, 3>(Circle, [0, 1], [0], &[1.0], &[1.0])
        .unwrap();
    bp
}

/// From p = 1 to p = −1 the first-order estimate (w = (1, 0), λ = −1/2: dw/dp = 0,
/// dλ/dp = 1/2) is exactly the KKT point (1, 0) at p = −1 — the maximum of the objective
/// on the circle. The iterative schemes converge there at once; their free check uses the
/// nominal matrix (positive definite), the exact one finds ∇²L = −I on the tangent. Old
/// code: `NotPositiveDefinite { exact: true }` with status `Converged` and `is_success()`,
/// so `approximate` returned the maximum as the re-plan.
#[test]
fn exact_second_order_check_failure_is_not_a_success() {
    let bp = circle();
    let nom = exact(&bp, &[1.0]);
    assert!((nom.w[0] - 1.0).abs() < 1e-8 && (nom.lambda[0] - 0.5).abs() < 1e-8);
    let settings = SensitivitySettings {
        exact_second_order_check: true,
        ..Default::default()
    };
    let mut s = Sensitivity::new(&bp, &[1.0], &nom, settings).unwrap();
    let mut a = s.new_approximation();
    for method in [Method::Iterative, Method::IterativePlus] {
        match method {
            Method::Iterative => s.iterative(&bp, &[-1.0], &mut a).unwrap(),
            _ => s.iterative_plus(&bp, &[-1.0], &mut a).unwrap(),
        }
        assert!((a.w[0] - 1.0).abs() < 1e-9 && (a.lambda[0] + 0.5).abs() < 1e-9);
        assert_eq!(
            a.second_order,
            SecondOrder::NotPositiveDefinite { exact: true }
        );
        assert_eq!(a.status, ApproximationStatus::NotAMinimum, "{method:?}");
        assert!(a.admissible && !a.is_success(), "{method:?}");
    }
    // approximate goes on to the exact solve
    let mut solver = Solver::new(&bp, Settings::default()).unwrap();
    s.approximate(
        &bp,
        &[-1.0],
        &[Method::IterativePlus, Method::ExactWarm],
        Some(&mut solver),
        &mut a,
    )
    .unwrap();
    // (the interior-point method certifies first-order conditions only: from the
    // nominal point it may end at either KKT point)
    assert_eq!(a.method, Method::ExactWarm, "{:?}", a.status);
    // without the exact check the same point is reported as the free check sees it
    let mut s = Sensitivity::new(&bp, &[1.0], &nom, SensitivitySettings::default()).unwrap();
    s.iterative_plus(&bp, &[-1.0], &mut a).unwrap();
    assert_eq!(
        a.second_order,
        SecondOrder::PositiveDefinite { exact: false }
    );
    // a perturbation that keeps the minimum still passes the exact check
    let mut s = Sensitivity::new(&bp, &[1.0], &nom, settings).unwrap();
    s.iterative_plus(&bp, &[2.0], &mut a).unwrap();
    assert!(a.is_success(), "{:?}", a.status);
    assert_eq!(
        a.second_order,
        SecondOrder::PositiveDefinite { exact: true }
    );
}

const K: f64 = 1e300;

struct SteepLinear;
impl ParametricBlock<2, 2> for SteepLinear {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 2], p: &[T; 2], o: &mut [T]) {
        o[0] = -(((p[0] - p[1]) * K + 1.0) * w[0]);
    }
}
struct Circle2;
impl ParametricBlock<2, 2> for Circle2 {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 2], _: &[T; 2], o: &mut [T]) {
        o[0] = w[0] * w[0] + w[1] * w[1];
    }
}

/// `min −(1 + K (p0 − p1)) w0` on the circle `w0² + w1² = 1` (K = 1e300): at p = (0, 0)
/// and at every p with p0 = p1 the solution is w = (1, 0), λ = 1/2; dw/dp = 0 and
/// dλ/dp = (K/2, −K/2).
fn steep_circle() -> BlockProblem {
    let mut bp = BlockProblem::new(2, 2);
    bp.set_initial_point(&[0.8, 0.1]).unwrap();
    bp.add_parametric_objective::<_, 2, 2, 4>(SteepLinear, [0, 1], [0, 1])
        .unwrap();
    bp.add_parametric_constraint::<_, 2, 2, 4>(Circle2, [0, 1], [0, 1], &[1.0], &[1.0])
        .unwrap();
    bp
}

/// At p = (1e10, 1e10) the first-order estimate's multiplier is ½ + ∞ − ∞ = NaN, on an
/// equality row: its sign check passes (an equality has none), and the stationarity
/// `max |∇f + Jᵀλ|` skipped the NaN entries (0). Old code: the first-order estimate and
/// iterative (converged at once: residual 0) were both `is_success()` with λ = NaN.
#[test]
fn a_nan_multiplier_on_an_equality_row_is_never_a_success() {
    let bp = steep_circle();
    let nom = exact(&bp, &[0.0, 0.0]);
    let mut s = Sensitivity::new(&bp, &[0.0, 0.0], &nom, SensitivitySettings::default()).unwrap();
    assert!((s.dlambda_dp(0)[0] - K / 2.0).abs() < 1e-6 * K);
    let mut a = s.new_approximation();
    let pp = [1e10, 1e10];
    for method in [
        Method::FirstOrder,
        Method::Directional,
        Method::Iterative,
        Method::IterativePlus,
    ] {
        match method {
            Method::FirstOrder => s.first_order(&bp, &pp, &mut a),
            Method::Directional => s.directional(&bp, &pp, &mut a),
            Method::Iterative => s.iterative(&bp, &pp, &mut a),
            _ => s.iterative_plus(&bp, &pp, &mut a),
        }
        .unwrap();
        assert!(
            !a.is_success() || a.lambda.iter().all(|v| v.is_finite()),
            "{method:?}: {:?} λ {:?}",
            a.status,
            a.lambda
        );
        if matches!(method, Method::FirstOrder | Method::Iterative) {
            // (the directional path's w is NaN too: a failed evaluation of g)
            assert!(a.lambda[0].is_nan() && a.w[0] == 1.0, "{method:?}: {a:?}");
            assert_eq!(a.status, ApproximationStatus::NonFiniteResult, "{method:?}");
            assert_eq!(a.stationarity, f64::INFINITY);
        }
    }
    // the default order falls back to the exact solve
    let mut solver = Solver::new(&bp, Settings::default()).unwrap();
    s.approximate(&bp, &pp, &DEFAULT_ORDER, Some(&mut solver), &mut a)
        .unwrap();
    assert!(a.is_success() && a.method == Method::ExactWarm, "{a:?}");
    assert!((a.w[0] - 1.0).abs() < 1e-6 && (a.lambda[0] - 0.5).abs() < 1e-6);
}

struct LogBarrier;
impl ParametricBlock<1, 1> for LogBarrier {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 1], p: &[T; 1], o: &mut [T]) {
        // defined for w < 3 only: NaN (value and derivatives) beyond
        let d = w[0] - p[0];
        o[0] = d * d - (-w[0] + 3.0).sqrt();
    }
}

/// `min (w − p)² − √(3 − w)`, unconstrained: the objective and its gradient are NaN for
/// w > 3. The first-order estimate at p = 4 lies there. Old code: the certificate did not
/// check the gradient it evaluated, `max |∇f|` skipped the NaN (stationarity 0), and the
/// estimate (no constraint to violate) was `is_success()`.
#[test]
fn a_nan_gradient_at_the_estimate_is_an_evaluation_error() {
    let mut bp = BlockProblem::new(1, 1);
    bp.add_parametric_objective::<_, 1, 1, 2>(LogBarrier, [0], [0])
        .unwrap();
    let nom = exact(&bp, &[0.0]);
    let mut s = Sensitivity::new(&bp, &[0.0], &nom, SensitivitySettings::default()).unwrap();
    let mut a = s.new_approximation();
    for method in [Method::FirstOrder, Method::Directional, Method::Qp] {
        match method {
            Method::FirstOrder => s.first_order(&bp, &[4.0], &mut a),
            Method::Directional => s.directional(&bp, &[4.0], &mut a),
            _ => s.qp(&bp, &[4.0], &mut a),
        }
        .unwrap();
        assert!(a.w[0] > 3.0, "{method:?}: {:?}", a.w);
        assert_eq!(a.status, ApproximationStatus::EvaluationError, "{method:?}");
        assert!(!a.is_success() && a.stationarity == f64::INFINITY);
    }
    // iterative+ starts there too and reports the failed evaluation as before
    s.iterative_plus(&bp, &[4.0], &mut a).unwrap();
    assert_eq!(a.status, ApproximationStatus::EvaluationError);
    // a perturbation inside the domain is unaffected
    s.iterative_plus(&bp, &[0.5], &mut a).unwrap();
    assert!(a.is_success(), "{:?}", a.status);
}

struct HugeLinear;
impl ParametricBlock<2, 1> for HugeLinear {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 2], p: &[T; 1], o: &mut [T]) {
        o[0] = -((p[0] * 1e308 + 1.0) * w[0]);
    }
}

/// `min −(1 + 1e308 p) w0` on the circle of radius 0.1: dλ/dp = 1e308/(2 · 0.1) = 5e308
/// overflows. Old code: `Sensitivity::new` succeeded with dλ/dp = ∞ (and every estimate
/// built on it); now a `NonFinite` error naming the sensitivity.
#[test]
fn sensitivities_beyond_the_range_of_f64_are_an_error() {
    let mut bp = BlockProblem::new(2, 1);
    bp.set_initial_point(&[0.08, 0.01]).unwrap();
    bp.add_parametric_objective::<_, 2, 1, 3>(HugeLinear, [0, 1], [0])
        .unwrap();
    bp.add_parametric_constraint::<_, 2, 1, 3>(Circle, [0, 1], [0], &[0.01], &[0.01])
        .unwrap();
    let nom = exact(&bp, &[0.0]);
    assert!((nom.w[0] - 0.1).abs() < 1e-8 && (nom.lambda[0] - 5.0).abs() < 1e-6);
    let e = Sensitivity::new(&bp, &[0.0], &nom, SensitivitySettings::default()).unwrap_err();
    assert!(
        matches!(e, SensitivityError::NonFinite { what, .. } if what.starts_with("d")),
        "{e:?}"
    );
}
