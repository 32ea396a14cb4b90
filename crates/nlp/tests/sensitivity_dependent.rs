//! Nominal active sets whose gradients are linearly dependent (review findings on the removal
//! of dependent rows in `Sensitivity::new`): which of two dependent rows leaves, admissible
//! ranges at a removed row, and a nearly dependent row whose multiplier cannot be carried
//! over. Each result is checked against the KKT conditions or a fresh exact solve.

use bahn_nlp::sensitivity::{
    ApproximationStatus, RangeLimit, Sensitivity, SensitivityError, SensitivitySettings,
};
use bahn_nlp::{Problem, Settings, SolveResult, Solver};

#[path = "common/row_problem.rs"]
mod row_problem;
use row_problem::Gen;

fn exact(pr: &Gen, p: f64) -> SolveResult {
    let st = Settings {
        tol: 1e-11,
        ..Settings::default()
    };
    let mut s = Solver::new(pr, st).unwrap();
    s.set_parameters(&[p]).unwrap();
    let r = s.solve(pr);
    assert!(r.status.is_success(), "p = {p}: {:?}", r.status);
    r
}

const INF: f64 = f64::INFINITY;

/// stationarity ‖∇f + Jᵀλ + z_u − z_l‖∞ at (w, λ, z)
fn stationarity(pr: &Gen, p: f64, w: &[f64], l: &[f64], zl: &[f64], zu: &[f64]) -> f64 {
    let n = pr.n;
    let mut g = vec![0.0; n];
    pr.gradient(w, &[p], &mut g);
    let mut jv = vec![0.0; n * pr.m()];
    pr.jacobian_values(w, &[p], &mut jv);
    for i in 0..pr.m() {
        for j in 0..n {
            g[j] += jv[i * n + j] * l[i];
        }
    }
    for j in 0..n {
        g[j] += zu[j] - zl[j];
    }
    g.iter().fold(0.0_f64, |a, v| a.max(v.abs()))
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
}

/// iterative+ converged, admissibly, to the exact solution `e` (1e-7).
fn assert_converged_to(a: &bahn_nlp::sensitivity::Approximation, e: &SolveResult, case: &str) {
    assert_eq!(a.status, ApproximationStatus::Converged, "{case}");
    assert!(a.admissible, "{case}");
    assert!(
        max_diff(&a.w, &e.w) < 1e-7,
        "{case}: {:?} vs {:?}",
        a.w,
        e.w
    );
}

/// `x ≤ 1` and `−2x ≤ −2` (antiparallel gradients of the same constraint, both active
/// at x = 1) with the objective pulling x to −1: ν_a − 2ν_b = −2 splits the multiplier in
/// many valid ways. The row that carries the stationarity must be kept: sorted by |ν| alone,
/// ν_a = 3 or 10 kept row a, whose carried-over multiplier turned negative (an error).
#[test]
fn antiparallel_rows_keep_the_one_that_carries_the_stationarity() {
    let pr = Gen::new(2, vec![-1.0, 0.0])
        .row(vec![1.0, 0.0], 0.0, 0.0, vec![0.0; 2], -INF, 1.0)
        .row(vec![-2.0, 0.0], 0.0, 0.0, vec![0.0; 2], -INF, -2.0);
    let mut r = exact(&Gen::new(2, vec![1.0, 0.0]), 0.0);
    r.w = vec![1.0, 0.0];
    r.constraint_values = vec![1.0, -2.0];
    for nu_a in [0.5, 1.9, 3.0, 10.0] {
        r.lambda = vec![nu_a, 1.0 + nu_a / 2.0];
        assert!(stationarity(&pr, 0.0, &r.w, &r.lambda, &r.z_lower, &r.z_upper) < 1e-14);
        let mut s = Sensitivity::new(&pr, &[0.0], &r, SensitivitySettings::default())
            .unwrap_or_else(|e| panic!("ν_a = {nu_a}: {e}"));
        assert_eq!(s.active_set().dependent, vec![0], "ν_a = {nu_a}");
        let mut a = s.new_approximation();
        s.first_order(&pr, &[0.0], &mut a).unwrap();
        let st = stationarity(&pr, 0.0, &a.w, &a.lambda, &a.z_lower, &a.z_upper);
        assert!(st < 1e-12 && a.lambda[1] > 0.0, "ν_a = {nu_a}: {a:?}");
        s.iterative_plus(&pr, &[0.0], &mut a).unwrap();
        assert_eq!(a.status, ApproximationStatus::Converged, "ν_a = {nu_a}");
        assert!(max_diff(&a.w, &[1.0, 0.0]) < 1e-9, "{:?}", a.w);
    }
}

/// An exactly feasible nominal point (slack 0) with `0.3x + 0.6y ≤ 0.9p` three times
/// `0.1x + 0.2y ≤ 0.3p`: one copy leaves the active set, sitting on its bound with a rate
/// at the rounding level. It must not close the admissible range at p_nom (it did: [1, 1],
/// both ends "row 1 becomes active"), where the active set holds up to p = 3.
#[test]
fn a_removed_row_at_its_bound_leaves_the_admissible_range_open() {
    let pr = Gen::new(2, vec![3.0, 3.0])
        .row(vec![0.1, 0.2], -0.3, 0.0, vec![0.0; 2], -INF, 0.0)
        .row(vec![0.3, 0.6], -0.9, 0.0, vec![0.0; 2], -INF, 0.0);
    let mut r = exact(&pr, 1.0);
    r.w = vec![1.8, 0.6];
    let mut g = vec![0.0; 2];
    pr.constraints(&r.w, &[1.0], &mut g);
    r.constraint_values = g;
    r.lambda = vec![9.0, 1.0];
    let mut s = Sensitivity::new(&pr, &[1.0], &r, SensitivitySettings::default()).unwrap();
    assert_eq!(s.active_set().dependent.len(), 1);
    let range = s.admissible_ranges().remove(0);
    assert!(range.lower == f64::NEG_INFINITY, "{range:?}");
    assert!((range.upper - 3.0).abs() < 1e-9, "{range:?}");
    assert!(
        matches!(range.upper_limit, RangeLimit::MultiplierZero { .. }),
        "{range:?}"
    );
    let mut a = s.new_approximation();
    s.iterative_plus(&pr, &[1.5], &mut a).unwrap();
    assert_eq!(a.status, ApproximationStatus::Converged);
    assert!(max_diff(&a.w, &exact(&pr, 1.5).w) < 1e-7, "{:?}", a.w);
}

/// Three rows with a unique multiplier on each (ν ≈ 2/3), the third nearly in the span of
/// the other two (its part outside it ε ≈ 1e-7 of its norm, within `dependent_tol`): its
/// multiplier cannot be carried over without leaving the point non-stationary by about
/// ε·ν (1.3e-7 with the rows removed, and dλ/dp wrong). Such a removal is refused; the
/// factorization's own verdict stands.
#[test]
fn a_nearly_dependent_row_with_a_real_multiplier_is_not_removed() {
    for eps in [1e-7, 5e-7, 1e-6] {
        let pr = Gen::new(3, vec![0.0, 3.0, 1.5 * eps])
            .row(vec![-1.0, 1.0, 0.0], -1.0, 0.0, vec![0.0; 3], -INF, 0.0)
            .row(vec![1.0, 1.0, 0.0], -1.0, 0.0, vec![0.0; 3], -INF, 0.0)
            .row(vec![0.0, 1.0, eps], -1.0, 0.0, vec![0.0; 3], -INF, 0.0);
        let r = exact(&pr, 1.0);
        match Sensitivity::new(&pr, &[1.0], &r, SensitivitySettings::default()) {
            Err(SensitivityError::LicqViolated { .. }) => {}
            Err(e) => panic!("ε = {eps}: {e}"),
            Ok(mut s) => {
                assert!(s.active_set().dependent.is_empty(), "ε = {eps}");
                let mut a = s.new_approximation();
                s.first_order(&pr, &[1.0], &mut a).unwrap();
                let st = stationarity(&pr, 1.0, &a.w, &a.lambda, &a.z_lower, &a.z_upper);
                assert!(st < 1e-9, "ε = {eps}: {st}");
                // dλ/dp of the unique multipliers: (−1/2, −1/2, 0)
                let dl = s.dlambda_dp(0);
                assert!(max_diff(&dl[..3], &[-0.5, -0.5, 0.0]) < 1e-3, "{dl:?}");
            }
        }
    }
}

/// Twins: `x + y ≤ p` and `x + y + ½ q ‖w − (½, ½)‖² ≤ p`, both active at p = 1 with the
/// same gradient, with the multiplier split between them by hand so that either row is
/// the one kept. Away from p = 1 the curved row binds for q > 0 and the straight one for
/// q < 0. When the kept twin is the wrong one, the removed row becomes violated and is
/// nearly spanned by its twin: deferring it again and again ended at the iteration limit
/// (MaxIterations at 2 of these 4 cases); it now swaps in for the twin (the ratio test of a
/// dual active-set step).
#[test]
fn a_removed_twin_swaps_in_for_the_kept_one_when_it_binds() {
    // with the border (the default) and without (every change refactorized, rows added
    // one by one when the factorization fails)
    let no_border = SensitivitySettings {
        max_low_rank_rows: 0,
        ..SensitivitySettings::default()
    };
    // with six inactive rows more, the working matrix holds the active rows only, and the
    // twin enters as a lone border column: its pivot is rounding noise of either sign (its
    // gradient is its twin's at the nominal point); with a positive one it passed every
    // relative test of the border and the step went through a singular matrix (measured:
    // at q = 1, split 0.7, p = 1.1 `FactorizationLimit` after 4 halvings, 0.9 and 1.01
    // `SingularKkt` with ν up to 1e30)
    let cases = [(1.0, 0.3), (1.0, 0.7), (-0.5, 0.9), (-0.5, 0.1)]
        .into_iter()
        .flat_map(|c| [(c, SensitivitySettings::default()), (c, no_border)])
        .flat_map(|c| [(c, 0), (c, 6)]);
    for (((q, split), settings), inactive) in cases {
        let pr = row_problem::twins(q, inactive);
        let mut r = exact(&pr, 1.0);
        let total = r.lambda[0] + r.lambda[1];
        r.lambda[0] = split * total;
        r.lambda[1] = (1.0 - split) * total;
        let mut s = Sensitivity::new(&pr, &[1.0], &r, settings).unwrap();
        // the row with the smaller share leaves
        let removed = if split > 0.5 { 1 } else { 0 };
        assert_eq!(
            s.active_set().dependent,
            vec![removed],
            "q {q}, split {split}"
        );
        for p in [1.1, 0.9, 1.01, 1.3] {
            let e = exact(&pr, p);
            let mut a = s.new_approximation();
            s.iterative_plus(&pr, &[p], &mut a).unwrap();
            assert_eq!(
                a.status,
                ApproximationStatus::Converged,
                "q {q}, split {split}, {inactive} inactive rows, p {p}"
            );
            assert!(a.admissible);
            assert!(max_diff(&a.w, &e.w) < 1e-7, "{:?} vs {:?}", a.w, e.w);
            let st = stationarity(&pr, p, &a.w, &a.lambda, &a.z_lower, &a.z_upper);
            assert!(st < 1e-8, "q {q}, split {split}, p {p}: {st}");
            // the carry-over at the iterate keeps the point stationary: no halving
            assert_eq!(
                a.backtracks, 0,
                "q {q}, split {split}, {inactive} inactive rows, p {p}"
            );
            // the binding twin carries the multiplier
            let binding = if q > 0.0 { 1 } else { 0 };
            assert!(a.lambda[binding] > 1.0, "{:?}", a.lambda);
            assert!(a.lambda[1 - binding].abs() < 1e-8, "{:?}", a.lambda);
        }
    }
}

/// A: `x ≤ 0` with a large multiplier (100), B: `k (y − p) ≤ 0` with `ν_B k = 0.5`, a share
/// below the 1 % of the scaled-slack rule (found by a review). At p = 1.6 B leaves (y =
/// 1.5); keeping it gives y = 1.6 with `ν_B k = −0.1`, i.e. ν_B = −1e-9 at k = 1e8, inside
/// an absolute multiplier tolerance: first order, iterative and iterative+ all reported that
/// point as a success. Every row's multiplier is now judged times `max(1, ‖∇c‖∞)`.
#[test]
fn a_small_share_row_with_a_large_gradient_has_its_multiplier_judged_scaled() {
    for k in [1.0, 1e8] {
        let pr = Gen::new(2, vec![100.0, 1.5])
            .row(vec![1.0, 0.0], 0.0, 0.0, vec![0.0; 2], -INF, 0.0)
            .row(vec![0.0, k], -k, 0.0, vec![0.0; 2], -INF, 0.0);
        // the exact nominal point (an interior-point solution leaves B a slack of k μ/0.5,
        // which the absolute slack rule calls inactive)
        let mut r = exact(&pr, 1.0);
        r.w = vec![0.0, 1.0];
        r.constraint_values = vec![0.0, 0.0];
        r.lambda = vec![100.0, 0.5 / k];
        let mut s = Sensitivity::new(&pr, &[1.0], &r, SensitivitySettings::default()).unwrap();
        assert!(s.active_set().weakly_active.is_empty(), "k {k:e}");
        let e = exact(&pr, 1.6);
        let mut a = s.new_approximation();
        s.first_order(&pr, &[1.6], &mut a).unwrap();
        assert_eq!(
            a.status,
            ApproximationStatus::EstimateWrongActiveSet,
            "k {k:e}"
        );
        s.iterative(&pr, &[1.6], &mut a).unwrap();
        assert_eq!(
            a.status,
            ApproximationStatus::ConvergedWrongActiveSet,
            "k {k:e}"
        );
        s.iterative_plus(&pr, &[1.6], &mut a).unwrap();
        assert_eq!(a.status, ApproximationStatus::Converged, "k {k:e}");
        assert!(
            max_diff(&a.w, &e.w) < 1e-7,
            "k {k:e}: {:?} vs {:?}",
            a.w,
            e.w
        );
    }
}

/// A vertex: `x ≤ 1` and `y ≤ 1` both active at (1, 1), the objective pulling beyond both
/// corners' sides, and `x + y + ½q‖w − (1, 1)‖² ≤ p` inactive at p = 2.5. Below p = 2 the
/// third row binds; its gradient at the vertex is `∇c_x + ∇c_y`, spanned exactly by the
/// active rows, so it can only enter if one of them leaves: the one whose multiplier the
/// dual ratio test zeroes first (ν_j / α_j, here α = (1, 1): the smaller multiplier). It
/// was deferred until it was overdue, entered, and the matrix was singular.
#[test]
fn a_row_spanned_by_the_active_rows_at_a_vertex_enters_by_an_exchange() {
    let no_border = SensitivitySettings {
        max_low_rank_rows: 0,
        ..SensitivitySettings::default()
    };
    // (objective target, row that stays, row that leaves on the linear row; with curvature
    // both may leave at p = 1.5)
    for (t, stays, leaves) in [(vec![3.0, 2.0], 0, 1), (vec![2.0, 3.0], 1, 0)] {
        for q in [0.0, 0.5] {
            for settings in [SensitivitySettings::default(), no_border] {
                let pr = row_problem::vertex(t.clone(), q);
                let nom = exact(&pr, 2.5);
                let mut s = Sensitivity::new(&pr, &[2.5], &nom, settings).unwrap();
                assert_eq!(
                    s.active_set().rows.iter().filter(|r| r.is_active()).count(),
                    2
                );
                for p in [1.9, 1.5] {
                    let e = exact(&pr, p);
                    let mut a = s.new_approximation();
                    s.iterative_plus(&pr, &[p], &mut a).unwrap();
                    let case = format!(
                        "t {t:?}, q {q}, border {}, p {p}",
                        settings.max_low_rank_rows
                    );
                    assert_converged_to(&a, &e, &case);
                    let st = stationarity(&pr, p, &a.w, &a.lambda, &a.z_lower, &a.z_upper);
                    assert!(st < 1e-8, "{case}: {st}");
                    assert!(
                        max_diff(&a.lambda, &e.lambda) < 1e-6,
                        "{case}: {:?}",
                        a.lambda
                    );
                    if q == 0.0 {
                        // the ratio test's choice
                        assert!(a.lambda[stays] > 0.1 && a.lambda[2] > 0.1, "{case}");
                        assert!(a.lambda[leaves].abs() < 1e-8, "{case}: {:?}", a.lambda);
                    }
                }
            }
        }
    }
}

/// The twins of the swap test with the second row multiplied by k (a constraint in other
/// units; found by a review). At k = 1e6 the nominal factorization's pivot of the dependent
/// row is rounding noise of the size of `k²` (2e-4), which the zero-pivot test against the
/// row's entries (1e-13 · k) missed: `new` reported LICQ to hold with both rows active and
/// dν/dp = (2.5e6, −2.5) (the sum `dν₀/dp + k dν₁/dp`, −0.5, is all that is determined), and
/// iterative+ at p = 0.9 halved its step 8 times. The test against the terms the elimination
/// subtracts (`a²/h`) finds the dependency.
#[test]
fn a_scaled_twin_is_found_dependent_at_the_nominal_point() {
    for k in [1.0, 1e3, 1e6] {
        for (q, split) in [(1.0, 0.3), (1.0, 0.7), (-0.5, 0.9), (-0.5, 0.1)] {
            let pr = Gen::new(2, vec![2.0, 2.0])
                .row(vec![1.0, 1.0], -1.0, 0.0, vec![0.0; 2], -INF, 0.0)
                .row(vec![k, k], -k, q * k, vec![0.5, 0.5], -INF, 0.0);
            let mut r = exact(&pr, 1.0);
            let total = r.lambda[0] + k * r.lambda[1];
            r.lambda[0] = split * total;
            r.lambda[1] = (1.0 - split) * total / k;
            let mut s = Sensitivity::new(&pr, &[1.0], &r, SensitivitySettings::default()).unwrap();
            let case = format!("k {k:e}, q {q}, split {split}");
            let report = s.active_set();
            assert!(!report.licq_and_sosc, "{case}");
            // the row with the smaller share |ν| ‖∇c‖ leaves
            let removed = if split > 0.5 { 1 } else { 0 };
            assert_eq!(report.dependent, vec![removed], "{case}");
            // on w = (t, t) with the kept row binding, ν k = (2 − t)/(1 + q'(t − ½)) and
            // dt/dp = ½ at t = ½: d(ν₀ + k ν₁)/dp = −½ − ¾ q', q' the kept row's curvature
            let q_kept = if removed == 1 { 0.0 } else { q };
            let dnu = s.dlambda_dp(0);
            let expected = -0.5 - 0.75 * q_kept;
            assert!(
                (dnu[0] + k * dnu[1] - expected).abs() < 1e-6,
                "{case}: {dnu:?}"
            );
            for p in [1.1, 0.9, 1.01, 1.3] {
                let e = exact(&pr, p);
                let mut a = s.new_approximation();
                s.iterative_plus(&pr, &[p], &mut a).unwrap();
                assert_converged_to(&a, &e, &format!("{case}, p {p}"));
                assert_eq!(a.backtracks, 0, "{case}, p {p}");
            }
        }
    }
}

/// `x ≤ 0` and `x + εy ≤ 0`, both active at the vertex (0, 0) with multipliers (1, 1), the
/// objective ½h₁(x − 2/h₁)² + ½(y − ε − p)² (found by a review). The gradients are
/// independent (1e-4 … 1e-2 apart, 100× `dependent_tol` and more), but with a small h₁ the
/// second row's pivot ε² is small against the 1/h₁ its elimination subtracts, and the
/// cancellation test called it zero: `new` reported `SoscViolated` (0 negative, 1 zero) for
/// a point without a null space. Gram–Schmidt now judges such rows; independent, they keep
/// the factorization without that test. On the vertex w stays, and ν₂ = (ε + p − y)/ε:
/// dν/dp = (−1/ε, 1/ε).
#[test]
fn independent_rows_with_a_small_hessian_entry_keep_their_sensitivities() {
    for (h1, eps) in [(1e-2, 1e-4), (1e-6, 1e-4), (1e-8, 1e-3), (1e-10, 1e-2)] {
        let mut pr = Gen::new(2, vec![2.0 / h1, eps])
            .row(vec![1.0, 0.0], 0.0, 0.0, vec![0.0; 2], -INF, 0.0)
            .row(vec![1.0, eps], 0.0, 0.0, vec![0.0; 2], -INF, 0.0);
        pr.h = vec![h1, 1.0];
        pr.tp = vec![0.0, 1.0];
        let mut r = exact(&Gen::new(2, vec![0.0; 2]), 0.0);
        r.w = vec![0.0, 0.0];
        r.constraint_values = vec![0.0, 0.0];
        r.lambda = vec![1.0, 1.0];
        let case = format!("h1 {h1:e}, ε {eps:e}");
        let s = Sensitivity::new(&pr, &[0.0], &r, SensitivitySettings::default())
            .unwrap_or_else(|e| panic!("{case}: {e:?}"));
        assert!(s.active_set().licq_and_sosc, "{case}");
        assert!(s.active_set().dependent.is_empty(), "{case}");
        let (dw, dnu) = (s.dw_dp(0), s.dlambda_dp(0));
        assert!(dw.iter().all(|v| v.abs() < 1e-6), "{case}: {dw:?}");
        // the pivot is accurate to about 3 digits at h1 = 1e-6 (ε² against 1/h1)
        for (got, want) in dnu.iter().zip([-1.0 / eps, 1.0 / eps]) {
            assert!((got - want).abs() <= 1e-2 * want.abs(), "{case}: {dnu:?}");
        }
    }
}

/// `x ≤ 1` active at p = 0 (target (3, 2)), and `x + δy + δp ≤ 1 + 2.5δ`, which binds at
/// p = 1 in its place (found by a review). Its gradient lies a fraction δ outside the
/// active row's direction: independent (δ above `dependent_tol`), but its border pivot
/// δ²/ρ was below the pivot floor of 1e-8·‖∇c‖²/ρ for δ < 7e-5, also when it entered
/// overdue, and iterative+ deferred it at every step until `MaxIterations`.
#[test]
fn a_row_nearly_parallel_to_an_active_one_enters_through_the_border() {
    let no_border = SensitivitySettings {
        max_low_rank_rows: 0,
        ..SensitivitySettings::default()
    };
    for delta in [1e-3, 1e-4, 5e-5, 2e-5, 1e-5, 3e-6] {
        for settings in [SensitivitySettings::default(), no_border] {
            let pr = Gen::new(2, vec![3.0, 2.0])
                .row(vec![1.0, 0.0], 0.0, 0.0, vec![0.0; 2], -INF, 1.0)
                .row(
                    vec![1.0, delta],
                    delta,
                    0.0,
                    vec![0.0; 2],
                    -INF,
                    1.0 + 2.5 * delta,
                );
            let nom = exact(&pr, 0.0);
            let mut s = Sensitivity::new(&pr, &[0.0], &nom, settings).unwrap();
            let e = exact(&pr, 1.0);
            let mut a = s.new_approximation();
            s.iterative_plus(&pr, &[1.0], &mut a).unwrap();
            let case = format!("δ {delta:e}, border {}", settings.max_low_rank_rows);
            assert_converged_to(&a, &e, &case);
        }
    }
}

/// The rows of the test above with only `x ≤ 0` active at p = −1 and `x + εy + εp ≤ 0`
/// binding for p > 0, re-planned without the border (every change refactorized). The
/// working matrix with both rows is regular, but with the cancellation test its second
/// row's pivot counted as zero: each factorization failed and iterative+ ended at
/// `FactorizationLimit` (h₁ = 1e-6 and 1e-8). The test now applies to the nominal
/// factorization only, whose zero pivots Gram–Schmidt judges.
#[test]
fn rows_with_a_small_hessian_entry_replan_without_the_border() {
    let no_border = SensitivitySettings {
        max_low_rank_rows: 0,
        ..SensitivitySettings::default()
    };
    for (h1, eps) in [(1e-2, 1e-4), (1e-6, 1e-4), (1e-8, 1e-3)] {
        let mut pr = Gen::new(2, vec![2.0 / h1, 0.5])
            .row(vec![1.0, 0.0], 0.0, 0.0, vec![0.0; 2], -INF, 0.0)
            .row(vec![1.0, eps], eps, 0.0, vec![0.0; 2], -INF, 0.0);
        pr.h = vec![h1, 1.0];
        let nom = exact(&pr, -1.0);
        let mut s = Sensitivity::new(&pr, &[-1.0], &nom, no_border).unwrap();
        for p in [0.5, 1.0] {
            let e = exact(&pr, p);
            let mut a = s.new_approximation();
            s.iterative_plus(&pr, &[p], &mut a).unwrap();
            assert_converged_to(&a, &e, &format!("h1 {h1:e}, ε {eps:e}, p {p}"));
        }
    }
}
