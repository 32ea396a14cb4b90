//! Parametric sensitivities on the thesis example (2.1.28), every number checked
//! against a fresh exact solve (and finite differences of exact solves).

#[path = "common/thesis.rs"]
mod thesis;

use bahn_nlp::sensitivity::{
    Approximation, ApproximationStatus, RangeLimit, RowState, Sensitivity, SensitivityError,
    SensitivitySettings,
};
use bahn_nlp::{Settings, SolveResult, Solver};
use thesis::Thesis;

fn exact(problem: &Thesis, p: f64) -> SolveResult {
    let mut s = Solver::new(problem, Settings::default()).unwrap();
    s.set_parameters(&[p]).unwrap();
    let r = s.solve(problem);
    assert!(r.status.is_success(), "p = {p}: {:?}", r.status);
    r
}

fn sens(problem: &Thesis, p: f64) -> Sensitivity {
    Sensitivity::new(
        problem,
        &[p],
        &exact(problem, p),
        SensitivitySettings::default(),
    )
    .unwrap()
}

fn assert_matches_exact(a: &Approximation, e: &SolveResult, tol: f64) {
    for i in 0..a.w.len() {
        assert!(
            (a.w[i] - e.w[i]).abs() < tol,
            "{:?}: w {:?} vs {:?}",
            a.method,
            a.w,
            e.w
        );
    }
    for i in 0..a.lambda.len() {
        assert!(
            (a.lambda[i] - e.lambda[i]).abs() < 1e3 * tol,
            "{:?}: λ {:?} vs {:?}",
            a.method,
            a.lambda,
            e.lambda
        );
    }
}

#[test]
fn nominal_active_set_and_first_order_sensitivities() {
    let mut s = sens(&Thesis::default(), 1.0);
    let r = s.active_set();
    assert_eq!(r.rows, vec![RowState::Upper, RowState::Inactive]);
    assert!(r.strict_complementarity && r.licq_and_sosc && r.weakly_active.is_empty());
    // finite differences of exact solves (active set unchanged near p = 1)
    let h = 1e-3;
    let (ep, em) = (
        exact(&Thesis::default(), 1.0 + h),
        exact(&Thesis::default(), 1.0 - h),
    );
    for i in 0..2 {
        let fd_w = (ep.w[i] - em.w[i]) / (2.0 * h);
        let fd_l = (ep.lambda[i] - em.lambda[i]) / (2.0 * h);
        assert!(
            (s.dw_dp(0)[i] - fd_w).abs() < 1e-5,
            "dw/dp {:?} vs fd {fd_w}",
            s.dw_dp(0)
        );
        assert!(
            (s.dlambda_dp(0)[i] - fd_l).abs() < 1e-4,
            "dλ/dp {:?} vs fd {fd_l}",
            s.dlambda_dp(0)
        );
    }
    // the published values
    assert!((s.dw_dp(0)[0] - 1.0).abs() < 1e-9 && s.dw_dp(0)[1].abs() < 1e-9);
    assert!((s.dlambda_dp(0)[0] - 2.0).abs() < 1e-8 && s.dlambda_dp(0)[1] == 0.0);
    let _ = &mut s;
}

#[test]
fn admissible_range_is_minus_one_to_two() {
    let mut s = sens(&Thesis::default(), 1.0);
    let r = s.admissible_ranges();
    assert_eq!(r.len(), 1);
    assert!((r[0].lower + 1.0).abs() < 1e-7, "{r:?}");
    assert!((r[0].upper - 2.0).abs() < 1e-7, "{r:?}");
    assert_eq!(r[0].lower_limit, RangeLimit::MultiplierZero { row: 0 });
    assert_eq!(
        r[0].upper_limit,
        RangeLimit::BecomesActive {
            row: 1,
            upper: true
        }
    );
    // independent check: just inside the range the exact active set is the
    // nominal one, just outside it is not
    let inside = exact(&Thesis::default(), 1.99);
    assert!(inside.lambda[1].abs() < 1e-6 && inside.constraint_values[1] < -1e-3);
    let outside = exact(&Thesis::default(), 2.01);
    assert!(outside.lambda[1] > 1e-3);
    let below = exact(&Thesis::default(), -1.01);
    assert!(below.lambda[0].abs() < 1e-6);
}

#[test]
fn within_the_range_every_method_is_exact() {
    let pr = Thesis::default();
    let mut s = sens(&pr, 1.0);
    let e = exact(&pr, 1.7);
    let mut a = s.new_approximation();
    s.first_order(&pr, &[1.7], &mut a).unwrap();
    assert!(a.is_success());
    assert_matches_exact(&a, &e, 1e-7);
    s.directional(&pr, &[1.7], &mut a).unwrap();
    assert!(a.is_success());
    assert_matches_exact(&a, &e, 1e-7);
    s.iterative(&pr, &[1.7], &mut a).unwrap();
    assert_eq!(a.status, ApproximationStatus::Converged);
    assert_matches_exact(&a, &e, 1e-7);
    s.iterative_plus(&pr, &[1.7], &mut a).unwrap();
    assert_eq!(a.status, ApproximationStatus::Converged);
    assert_matches_exact(&a, &e, 1e-7);
}

#[test]
fn p_pert_2_5_only_active_set_aware_methods_are_admissible() {
    let pr = Thesis::default();
    let mut s = sens(&pr, 1.0);
    let e = exact(&pr, 2.5);
    assert!((e.w[0] - 2.5).abs() < 1e-7 && (e.w[1] - 1.0).abs() < 1e-7);
    let mut a = s.new_approximation();
    // first-order (sIpopt-like): (2.5, 2), g2 = 1 > 0
    s.first_order(&pr, &[2.5], &mut a).unwrap();
    assert!(!a.admissible && !a.is_success());
    assert!(
        (a.w[0] - 2.5).abs() < 1e-7 && (a.w[1] - 2.0).abs() < 1e-7,
        "{:?}",
        a.w
    );
    assert!((a.max_violation - 1.0).abs() < 1e-7 && a.worst_row == Some(1));
    // Algorithm 1: the fixed active set cannot see g2
    s.iterative(&pr, &[2.5], &mut a).unwrap();
    assert_eq!(a.status, ApproximationStatus::ConvergedWrongActiveSet);
    assert!(!a.admissible && (a.max_violation - 1.0).abs() < 1e-7);
    // directional: exact for this QP
    s.directional(&pr, &[2.5], &mut a).unwrap();
    assert!(a.is_success(), "{a:?}");
    assert_eq!(a.active_set_changes, 1);
    assert_matches_exact(&a, &e, 1e-7);
    // iterative+: exact, admissible, certified
    s.iterative_plus(&pr, &[2.5], &mut a).unwrap();
    assert_eq!(a.status, ApproximationStatus::Converged);
    assert!(a.is_success() && a.max_violation <= 1e-8 && a.stationarity < 1e-9);
    assert!(a.active_set_changes >= 1);
    assert_matches_exact(&a, &e, 1e-7);
    // straight after `new`: with low-rank updates on, g2 is added by a low-rank
    // update of the nominal factorization; off (default), by one refactorization
    for (max_low_rank_rows, factorizations) in [(4, 0), (0, 1)] {
        let settings = SensitivitySettings {
            max_low_rank_rows,
            ..Default::default()
        };
        let mut s2 = Sensitivity::new(&pr, &[1.0], &exact(&pr, 1.0), settings).unwrap();
        let mut b = s2.new_approximation();
        s2.iterative_plus(&pr, &[2.5], &mut b).unwrap();
        assert!(b.is_success());
        assert_eq!(b.factorizations, factorizations);
        assert_matches_exact(&b, &e, 1e-7);
    }
    assert!((a.lambda[0] - 11.0).abs() < 1e-7 && (a.lambda[1] - 2.0).abs() < 1e-7);
}

#[test]
fn multiplier_sign_change_drops_the_constraint() {
    // p = −2 < −1: λ1 would turn negative, g1 becomes inactive, w = (−1, 2)
    let pr = Thesis::default();
    let mut s = sens(&pr, 1.0);
    let e = exact(&pr, -2.0);
    let mut a = s.new_approximation();
    s.first_order(&pr, &[-2.0], &mut a).unwrap();
    assert!(a.lambda[0] < 0.0); // wrong sign, although admissible
    // feasible but not an approximation of the optimum: no success
    assert!(a.admissible);
    assert_eq!(a.status, ApproximationStatus::EstimateWrongActiveSet);
    assert!(!a.is_success());
    // so the entry point goes on to iterative+, which finds the optimum
    let order = bahn_nlp::sensitivity::DEFAULT_ORDER;
    s.approximate(&pr, &[-2.0], &order, None, &mut a).unwrap();
    assert_eq!(a.method, bahn_nlp::sensitivity::Method::IterativePlus);
    assert!(a.is_success());
    assert_matches_exact(&a, &e, 1e-7);
    s.iterative_plus(&pr, &[-2.0], &mut a).unwrap();
    assert_eq!(a.status, ApproximationStatus::Converged);
    assert_matches_exact(&a, &e, 1e-7);
    assert!(a.lambda[0].abs() < 1e-12);
    s.directional(&pr, &[-2.0], &mut a).unwrap();
    assert!(a.is_success());
    assert_matches_exact(&a, &e, 1e-7);
}

#[test]
fn a_constraint_in_other_units_keeps_its_active_set() {
    // g1 multiplied by k: the interior-point solution leaves it a slack of about k μ/λ
    // (5e-6 at k = 1e4, 0.06 at k = 1e8), which an absolute slack rule called inactive
    // (its multiplier dropped, dw/dp = 0); the rule scales a row to a unit gradient
    for k in [1e4, 1e6, 1e8] {
        let pr = Thesis {
            g1_scale: Some(k),
            ..Thesis::default()
        };
        let nominal = exact(&pr, 1.0);
        assert!(
            -nominal.constraint_values[0] > 1e-6,
            "k = {k:e}: {nominal:?}"
        );
        let mut s = sens(&pr, 1.0);
        assert_eq!(
            s.active_set().rows,
            vec![RowState::Upper, RowState::Inactive],
            "k = {k:e}"
        );
        assert!(s.active_set().licq_and_sosc);
        // strongly active: its multiplier is judged as that of the scaled row (λ1 k = 4)
        assert!(
            s.active_set().strict_complementarity && s.active_set().weakly_active.is_empty(),
            "k = {k:e}: {:?}",
            s.active_set()
        );
        assert!(
            (s.dw_dp(0)[0] - 1.0).abs() < 1e-7 && s.dw_dp(0)[1].abs() < 1e-7,
            "k = {k:e}: {:?}",
            s.dw_dp(0)
        );
        // dλ1/dp = 2/k (the multiplier of k g1 is λ1/k)
        assert!((s.dlambda_dp(0)[0] * k - 2.0).abs() < 1e-6, "k = {k:e}");
        let r = s.admissible_ranges();
        assert!((r[0].upper - 2.0).abs() < 1e-6, "k = {k:e}: {r:?}");
        let mut a = s.new_approximation();
        s.iterative_plus(&pr, &[2.5], &mut a).unwrap();
        assert_eq!(a.status, ApproximationStatus::Converged, "k = {k:e}");
        assert!(
            (a.w[0] - 2.5).abs() < 1e-7 && (a.w[1] - 1.0).abs() < 1e-7,
            "{:?}",
            a.w
        );
        assert!(
            (a.lambda[0] * k - 11.0).abs() < 1e-6,
            "k = {k:e}: {:?}",
            a.lambda
        );
        // below the range λ1 turns negative (λ1 k = −1 at p = −1.5, a few 1e-9 unscaled):
        // its sign is checked as the scaled row's, so g1 leaves and w = (−1, 2)
        s.iterative_plus(&pr, &[-1.5], &mut a).unwrap();
        assert_eq!(a.status, ApproximationStatus::Converged, "k = {k:e}");
        assert!(
            (a.w[0] + 1.0).abs() < 1e-7 && (a.w[1] - 2.0).abs() < 1e-7,
            "{:?}",
            a.w
        );
        assert_eq!(a.lambda[0], 0.0);
        s.iterative(&pr, &[-1.5], &mut a).unwrap();
        assert_eq!(
            a.status,
            ApproximationStatus::ConvergedWrongActiveSet,
            "k = {k:e}"
        );
        s.first_order(&pr, &[-1.5], &mut a).unwrap();
        assert_eq!(
            a.status,
            ApproximationStatus::EstimateWrongActiveSet,
            "k = {k:e}"
        );
        assert!(!a.is_success());
    }
}

#[test]
fn licq_violated_after_active_set_change_is_handled() {
    // g2 duplicated: at p = 2.5 both copies become active together, their
    // gradients are parallel; iterative+ keeps one (documented priority).
    let pr = Thesis {
        dup_g2: true,
        ..Thesis::default()
    };
    let mut s = sens(&pr, 1.0);
    let e = exact(&Thesis::default(), 2.5);
    let mut a = s.new_approximation();
    s.iterative_plus(&pr, &[2.5], &mut a).unwrap();
    assert_eq!(a.status, ApproximationStatus::Converged, "{a:?}");
    assert!(a.admissible && a.licq_removed == 1);
    assert!(
        (a.w[0] - e.w[0]).abs() < 1e-7 && (a.w[1] - e.w[1]).abs() < 1e-7,
        "{a:?}"
    );
    // the kept multipliers represent λ2 of the original problem
    assert!(
        (a.lambda[1] + 2.0 * a.lambda[2] - 2.0).abs() < 1e-7,
        "{:?}",
        a.lambda
    );
}

#[test]
fn licq_violated_at_the_nominal_solution_is_an_error_or_the_dependent_row_goes() {
    // g1 duplicated (2 g1 ≤ 0): both copies are active at p = 1 with parallel gradients
    let pr = Thesis {
        dup_g1: true,
        ..Thesis::default()
    };
    let r = exact(&pr, 1.0);
    let strict = SensitivitySettings {
        dependent_tol: 0.0,
        ..SensitivitySettings::default()
    };
    match Sensitivity::new(&pr, &[1.0], &r, strict) {
        Err(SensitivityError::LicqViolated { rows }) => assert_eq!(rows, vec![0, 2]),
        other => panic!("expected a LICQ error, got {other:?}"),
    }
    // by default the copy with the smaller multiplier leaves the active set, its
    // multiplier carried over to the other: the sensitivities are the original problem's
    let mut s = Sensitivity::new(&pr, &[1.0], &r, SensitivitySettings::default()).unwrap();
    let report = s.active_set().clone();
    assert_eq!(report.dependent.len(), 1, "{report:?}");
    let (gone, kept) = if report.dependent[0] == 0 {
        (0, 2)
    } else {
        (2, 0)
    };
    assert!(!report.licq_and_sosc);
    assert_eq!(report.rows[gone], RowState::Inactive);
    assert_eq!(report.rows[kept], RowState::Upper);
    // row 2 is 2·g1: its multiplier is half of g1's (dλ1/dp = 2 in the thesis)
    let scale = if kept == 0 { 1.0 } else { 2.0 };
    let dw = s.dw_dp(0).to_vec();
    assert!((dw[0] - 1.0).abs() < 1e-9 && dw[1].abs() < 1e-9, "{dw:?}");
    assert!((scale * s.dlambda_dp(0)[kept] - 2.0).abs() < 1e-9);
    assert_eq!(s.dlambda_dp(0)[gone], 0.0);
    // inside the admissible range the first-order estimate is the optimum
    let mut a = s.new_approximation();
    s.first_order(&pr, &[1.5], &mut a).unwrap();
    assert!(a.admissible, "{a:?}");
    assert!(
        (a.w[0] - 1.5).abs() < 1e-7 && (a.w[1] - 2.0).abs() < 1e-7,
        "{a:?}"
    );
    // across the active-set change iterative+ reaches the original problem's optimum
    // (2.5, 1) with λ1 = 11 shared by the copies (λ_g1 + 2 λ_dup = 11), λ2 = 2
    s.iterative_plus(&pr, &[2.5], &mut a).unwrap();
    assert_eq!(a.status, ApproximationStatus::Converged, "{a:?}");
    assert!(a.admissible);
    let e = exact(&Thesis::default(), 2.5);
    assert!(
        (a.w[0] - e.w[0]).abs() < 1e-7 && (a.w[1] - e.w[1]).abs() < 1e-7,
        "{a:?}"
    );
    assert!(
        (a.lambda[0] + 2.0 * a.lambda[2] - 11.0).abs() < 1e-6,
        "{:?}",
        a.lambda
    );
    assert!((a.lambda[1] - 2.0).abs() < 1e-6, "{:?}", a.lambda);
}

#[test]
fn bad_input_gives_clear_errors() {
    let pr = Thesis::default();
    let mut s = sens(&pr, 1.0);
    let mut a = s.new_approximation();
    let e = s.first_order(&pr, &[1.0, 2.0], &mut a).unwrap_err();
    assert!(e.to_string().contains("p_pert") && e.to_string().contains("expected 1, got 2"));
    let e = s.iterative_plus(&pr, &[f64::NAN], &mut a).unwrap_err();
    assert!(e.to_string().contains("p_pert entry 0"), "{e}");
    let mut small = Approximation::new(1, 2);
    assert!(s.directional(&pr, &[2.0], &mut small).is_err());
    // wrong p_nom length
    let r = exact(&pr, 1.0);
    assert!(Sensitivity::new(&pr, &[], &r, SensitivitySettings::default()).is_err());
    // a solution of p = 1 given as the nominal solution of p = 1.5 (g1 = −w1 + p = 0.5 > 0)
    let e = Sensitivity::new(&pr, &[1.5], &r, SensitivitySettings::default()).unwrap_err();
    match e {
        SensitivityError::NotAKktPoint { violation, .. } => {
            assert!((violation - 0.5).abs() < 1e-6, "{e}")
        }
        other => panic!("{other}"),
    }
    // and a multiplier that does not balance the gradient (λ1 = 5 instead of 4)
    let wrong = SolveResult {
        lambda: vec![5.0, 0.0],
        ..exact(&pr, 1.0)
    };
    let e = Sensitivity::new(&pr, &[1.0], &wrong, SensitivitySettings::default()).unwrap_err();
    assert!(
        matches!(e, SensitivityError::NotAKktPoint { stationarity, .. } if stationarity > 0.1),
        "{e}"
    );
}

#[test]
fn entry_point_reports_which_method_answered() {
    use bahn_nlp::sensitivity::{DEFAULT_ORDER, Method};
    let pr = Thesis::default();
    let mut s = sens(&pr, 1.0);
    let mut solver = Solver::new(&pr, Settings::default()).unwrap();
    let mut a = s.new_approximation();
    // inside the admissible range the first-order estimate is admissible
    s.approximate(&pr, &[1.5], &DEFAULT_ORDER, Some(&mut solver), &mut a)
        .unwrap();
    assert!(a.is_success() && a.method == Method::FirstOrder);
    // at 2.5 it is not: iterative+ answers
    s.approximate(&pr, &[2.5], &DEFAULT_ORDER, Some(&mut solver), &mut a)
        .unwrap();
    assert!(a.is_success() && a.method == Method::IterativePlus);
    // with only the fixed-active-set methods, the exact fallback answers
    s.approximate(
        &pr,
        &[2.5],
        &[Method::FirstOrder, Method::Iterative, Method::ExactWarm],
        Some(&mut solver),
        &mut a,
    )
    .unwrap();
    assert!(a.is_success() && a.method == Method::ExactWarm, "{a:?}");
    assert_matches_exact(&a, &exact(&pr, 2.5), 1e-7);
    // without a solver and without iterative+: an honest failure
    s.approximate(
        &pr,
        &[2.5],
        &[Method::FirstOrder, Method::Iterative],
        None,
        &mut a,
    )
    .unwrap();
    assert!(!a.is_success() && !a.admissible);
}

#[test]
fn weakly_active_constraint_is_reported_and_handled() {
    // p = 2: w = (2, 2), g2 = 0 with λ2 = 0 — strict complementarity fails.
    let pr = Thesis::default();
    let e2 = exact(&pr, 2.0);
    // the interior-point solution leaves slack and multiplier of g2 both ~√μ
    assert!(e2.constraint_values[1] > -1e-3 && e2.lambda[1] < 1e-3);
    let mut s = sens(&pr, 2.0);
    let r = s.active_set().clone();
    assert_eq!(r.weakly_active, vec![1], "{r:?}");
    assert!(!r.strict_complementarity && r.licq_and_sosc);
    let mut a = s.new_approximation();
    // on both sides iterative+ finds the exact solution (g2 kept, or dropped
    // when its multiplier turns negative)
    for p in [2.5, 1.5] {
        s.iterative_plus(&pr, &[p], &mut a).unwrap();
        assert_eq!(a.status, ApproximationStatus::Converged, "p = {p}: {a:?}");
        assert_matches_exact(&a, &exact(&pr, p), 1e-7);
    }
}

#[test]
fn qp_approximation_is_exact_across_the_active_set_change() {
    use bahn_nlp::sensitivity::Method;
    let pr = Thesis::default();
    let mut s = sens(&pr, 1.0);
    let mut a = s.new_approximation();
    for p in [2.5, 1.5, -2.0, 4.0] {
        let e = exact(&pr, p);
        s.qp(&pr, &[p], &mut a).unwrap();
        assert_eq!(a.method, Method::Qp);
        assert_eq!(a.status, ApproximationStatus::Estimate, "{p}: {a:?}");
        assert!(a.is_success(), "{p}: {a:?}");
        assert_matches_exact(&a, &e, 1e-7);
    }
    // H = 2 I: the convexity check's smallest eigenvalue
    assert!((s.qp_min_eigenvalue().unwrap() - 2.0).abs() < 1e-12);
    // the thesis' numbers at 2.5
    s.qp(&pr, &[2.5], &mut a).unwrap();
    assert!((a.w[0] - 2.5).abs() < 1e-7 && (a.w[1] - 1.0).abs() < 1e-7);
    assert!((a.lambda[0] - 11.0).abs() < 1e-6 && (a.lambda[1] - 2.0).abs() < 1e-6);
    assert!(a.admissible && a.max_violation <= 1e-8);
    // selectable in the entry point
    let order = [Method::FirstOrder, Method::Qp];
    s.approximate(&pr, &[2.5], &order, None, &mut a).unwrap();
    assert!(a.is_success() && a.method == Method::Qp);
}

/// A problem with an indefinite Hessian: min −(w0 − p)² + w1² s.t. −1 ≤ w0 ≤ 1
/// (a two-sided constraint row). At p = 0.2 the solution is w = (−1, 0); SOSC
/// holds there (the active row fixes w0), but the QP model is not convex.
struct Concave;
impl bahn_nlp::Problem for Concave {
    fn num_variables(&self) -> usize {
        2
    }
    fn num_constraints(&self) -> usize {
        1
    }
    fn num_parameters(&self) -> usize {
        1
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.fill(f64::NEG_INFINITY);
        wu.fill(f64::INFINITY);
        gl[0] = -1.0;
        gu[0] = 1.0;
    }
    fn initial_point(&self, w: &mut [f64]) {
        w[0] = -0.5;
        w[1] = 0.3;
    }
    fn objective(&self, w: &[f64], p: &[f64]) -> f64 {
        -(w[0] - p[0]).powi(2) + w[1] * w[1]
    }
    fn gradient(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        g[0] = -2.0 * (w[0] - p[0]);
        g[1] = 2.0 * w[1];
    }
    fn constraints(&self, w: &[f64], _p: &[f64], g: &mut [f64]) {
        g[0] = w[0];
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0)]
    }
    fn jacobian_values(&self, _w: &[f64], _p: &[f64], v: &mut [f64]) {
        v[0] = 1.0;
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 1)]
    }
    fn hessian_values(&self, _w: &[f64], _p: &[f64], s: f64, _l: &[f64], v: &mut [f64]) {
        v[0] = -2.0 * s;
        v[1] = 2.0 * s;
    }
    fn objective_parameter_gradient(
        &self,
        w: &[f64],
        p: &[f64],
        o: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        o[0] = 2.0 * (w[0] - p[0]);
        Ok(())
    }
    fn constraint_parameter_jacobian_structure(
        &self,
    ) -> Result<Vec<(usize, usize)>, bahn_nlp::NlpError> {
        Ok(vec![])
    }
    fn constraint_parameter_jacobian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        _v: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        Ok(())
    }
    fn lagrangian_mixed_hessian_structure(
        &self,
    ) -> Result<Vec<(usize, usize)>, bahn_nlp::NlpError> {
        Ok(vec![(0, 0)])
    }
    fn lagrangian_mixed_hessian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        s: f64,
        _l: &[f64],
        v: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        v[0] = 2.0 * s;
        Ok(())
    }
}

#[test]
fn nonconvex_qp_model_is_a_clear_error_with_the_eigenvalue() {
    use bahn_nlp::sensitivity::Method;
    let pr = Concave;
    let mut solver = Solver::new(&pr, Settings::default()).unwrap();
    solver.set_parameters(&[0.2]).unwrap();
    let nom = solver.solve(&pr);
    assert!(
        nom.status.is_success() && (nom.w[0] + 1.0).abs() < 1e-6,
        "{nom:?}"
    );
    let mut s = Sensitivity::new(&pr, &[0.2], &nom, SensitivitySettings::default()).unwrap();
    let mut a = s.new_approximation();
    match s.qp(&pr, &[0.3], &mut a) {
        Err(SensitivityError::QpNotConvex { eigenvalue }) => {
            assert!((eigenvalue + 2.0).abs() < 1e-9, "{eigenvalue}")
        }
        other => panic!("expected QpNotConvex, got {other:?}"),
    }
    // the entry point skips it and iterative+ answers
    let order = [Method::Qp, Method::IterativePlus];
    s.approximate(&pr, &[0.3], &order, None, &mut a).unwrap();
    assert!(a.is_success() && a.method == Method::IterativePlus, "{a:?}");
    // within the KKT tolerance of the exact point
    let tol = SensitivitySettings::default().kkt_tol;
    assert!((a.w[0] + 1.0).abs() < 10.0 * tol, "{}", a.w[0] + 1.0);
}

/// The thesis example with the extra bound w0 ≤ 1: for p > 1 the constraint
/// −w0 + p ≤ 0 and the bound contradict each other (the problem and its QP model
/// are infeasible).
struct Boxed;
impl bahn_nlp::Problem for Boxed {
    fn num_variables(&self) -> usize {
        2
    }
    fn num_constraints(&self) -> usize {
        1
    }
    fn num_parameters(&self) -> usize {
        1
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.fill(f64::NEG_INFINITY);
        wu[0] = 1.0;
        wu[1] = f64::INFINITY;
        gl[0] = f64::NEG_INFINITY;
        gu[0] = 0.0;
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
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0)]
    }
    fn jacobian_values(&self, _w: &[f64], _p: &[f64], v: &mut [f64]) {
        v[0] = -1.0;
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 1)]
    }
    fn hessian_values(&self, _w: &[f64], _p: &[f64], s: f64, _l: &[f64], v: &mut [f64]) {
        v.fill(2.0 * s);
    }
    fn objective_parameter_gradient(
        &self,
        _w: &[f64],
        _p: &[f64],
        o: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        o[0] = 0.0;
        Ok(())
    }
    fn constraint_parameter_jacobian_structure(
        &self,
    ) -> Result<Vec<(usize, usize)>, bahn_nlp::NlpError> {
        Ok(vec![(0, 0)])
    }
    fn constraint_parameter_jacobian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        v: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        v[0] = 1.0;
        Ok(())
    }
    fn lagrangian_mixed_hessian_structure(
        &self,
    ) -> Result<Vec<(usize, usize)>, bahn_nlp::NlpError> {
        Ok(vec![])
    }
    fn lagrangian_mixed_hessian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        _s: f64,
        _l: &[f64],
        _v: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        Ok(())
    }
}

#[test]
fn infeasible_qp_model_is_reported_not_a_success() {
    let pr = Boxed;
    let mut solver = Solver::new(&pr, Settings::default()).unwrap();
    solver.set_parameters(&[0.5]).unwrap();
    let nom = solver.solve(&pr);
    assert!(nom.status.is_success());
    let mut s = Sensitivity::new(&pr, &[0.5], &nom, SensitivitySettings::default()).unwrap();
    let mut a = s.new_approximation();
    // below 1 the model is feasible (and exact)
    s.qp(&pr, &[0.9], &mut a).unwrap();
    assert!(a.is_success() && (a.w[0] - 0.9).abs() < 1e-7, "{a:?}");
    // p = 2: w0 ≥ 2 and w0 ≤ 1
    s.qp(&pr, &[2.0], &mut a).unwrap();
    assert_eq!(a.status, ApproximationStatus::QpInfeasible, "{a:?}");
    assert!(!a.is_success());
}

/// f = ½ (1 − p) w0² + ½ w1², unconstrained: w = 0 is stationary for every p,
/// a minimum for p < 1 and a saddle for p > 1.
struct Saddle;
impl bahn_nlp::Problem for Saddle {
    fn num_variables(&self) -> usize {
        2
    }
    fn num_constraints(&self) -> usize {
        0
    }
    fn num_parameters(&self) -> usize {
        1
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], _gl: &mut [f64], _gu: &mut [f64]) {
        wl.fill(f64::NEG_INFINITY);
        wu.fill(f64::INFINITY);
    }
    fn initial_point(&self, w: &mut [f64]) {
        w.fill(0.5);
    }
    fn objective(&self, w: &[f64], p: &[f64]) -> f64 {
        0.5 * (1.0 - p[0]) * w[0] * w[0] + 0.5 * w[1] * w[1]
    }
    fn gradient(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        g[0] = (1.0 - p[0]) * w[0];
        g[1] = w[1];
    }
    fn constraints(&self, _w: &[f64], _p: &[f64], _g: &mut [f64]) {}
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![]
    }
    fn jacobian_values(&self, _w: &[f64], _p: &[f64], _v: &mut [f64]) {}
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 1)]
    }
    fn hessian_values(&self, _w: &[f64], p: &[f64], s: f64, _l: &[f64], v: &mut [f64]) {
        v[0] = s * (1.0 - p[0]);
        v[1] = s;
    }
    fn objective_parameter_gradient(
        &self,
        w: &[f64],
        _p: &[f64],
        o: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        o[0] = -0.5 * w[0] * w[0];
        Ok(())
    }
    fn constraint_parameter_jacobian_structure(
        &self,
    ) -> Result<Vec<(usize, usize)>, bahn_nlp::NlpError> {
        Ok(vec![])
    }
    fn constraint_parameter_jacobian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        _v: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        Ok(())
    }
    fn lagrangian_mixed_hessian_structure(
        &self,
    ) -> Result<Vec<(usize, usize)>, bahn_nlp::NlpError> {
        Ok(vec![(0, 0)])
    }
    fn lagrangian_mixed_hessian_values(
        &self,
        w: &[f64],
        _p: &[f64],
        s: f64,
        _l: &[f64],
        v: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        v[0] = -s * w[0];
        Ok(())
    }
}

#[test]
fn second_order_check_of_the_iterative_schemes() {
    use bahn_nlp::sensitivity::SecondOrder;
    // thesis example: the final active set {g1, g2} has a positive definite
    // reduced Hessian, checked on the matrix of the last step for free
    let pr = Thesis::default();
    let mut s = sens(&pr, 1.0);
    let mut a = s.new_approximation();
    s.iterative_plus(&pr, &[2.5], &mut a).unwrap();
    assert_eq!(
        a.second_order,
        SecondOrder::PositiveDefinite { exact: false }
    );
    let f = a.factorizations;
    let exact_check = SensitivitySettings {
        exact_second_order_check: true,
        ..Default::default()
    };
    let mut s = Sensitivity::new(&pr, &[1.0], &exact(&pr, 1.0), exact_check).unwrap();
    s.iterative_plus(&pr, &[2.5], &mut a).unwrap();
    assert_eq!(
        a.second_order,
        SecondOrder::PositiveDefinite { exact: true }
    );
    assert_eq!(a.factorizations, f + 1);
    // estimates are not checked
    s.first_order(&pr, &[2.5], &mut a).unwrap();
    assert_eq!(a.second_order, SecondOrder::NotChecked);
    // a stationary point that is a saddle at p_pert: the frozen (nominal)
    // matrix cannot see it, the exact check does
    let sp = Saddle;
    let mut solver = Solver::new(&sp, Settings::default()).unwrap();
    solver.set_parameters(&[0.0]).unwrap();
    let nom = solver.solve(&sp);
    assert!(nom.status.is_success());
    // (a saddle is no certified minimum: with the exact check, not a success)
    for (settings, expected, status) in [
        (
            SensitivitySettings::default(),
            SecondOrder::PositiveDefinite { exact: false },
            ApproximationStatus::Converged,
        ),
        (
            exact_check,
            SecondOrder::NotPositiveDefinite { exact: true },
            ApproximationStatus::NotAMinimum,
        ),
    ] {
        let mut s = Sensitivity::new(&sp, &[0.0], &nom, settings).unwrap();
        let mut a = s.new_approximation();
        s.iterative_plus(&sp, &[2.0], &mut a).unwrap();
        assert_eq!(a.status, status, "{a:?}");
        assert_eq!(a.second_order, expected);
        assert_eq!(a.is_success(), status == ApproximationStatus::Converged);
    }
}

#[test]
fn qp_without_any_rows() {
    // Saddle has no constraints and no bounds: the QP model has no rows
    let sp = Saddle;
    let mut solver = Solver::new(&sp, Settings::default()).unwrap();
    solver.set_parameters(&[0.0]).unwrap();
    let nom = solver.solve(&sp);
    let mut s = Sensitivity::new(&sp, &[0.0], &nom, SensitivitySettings::default()).unwrap();
    let mut a = s.new_approximation();
    s.qp(&sp, &[0.5], &mut a).unwrap();
    assert!(
        a.is_success() && a.w.iter().all(|v| v.abs() < 1e-8),
        "{a:?}"
    );
    // the model is built at p_nom (H = I): convex, whatever p_pert
    assert!((s.qp_min_eigenvalue().unwrap() - 1.0).abs() < 1e-12);
}
