//! Review tests of the sensitivity layer: independent certificates of every
//! "success", finite differences of tight re-solves, state between calls, bad input.

#[path = "common/fd_sensitivity.rs"]
mod fd_sensitivity;

use bahn_nlp::Problem;
use bahn_nlp::dual::num_dual::DualNum;
use bahn_nlp::dual::{BlockProblem, ParametricBlock};
use bahn_nlp::sensitivity::{
    Approximation, ApproximationStatus, Method, SecondOrder, Sensitivity, SensitivitySettings,
};
use bahn_nlp::{Settings, SolveResult, Solver};

struct Obj;
impl ParametricBlock<3, 2> for Obj {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 3], p: &[T; 2], o: &mut [T]) {
        let a = w[0] - p[0];
        let b = w[1] - p[1];
        let c = w[2] - 1.0;
        o[0] = a * a + b * b + c * c + w[0] * w[2] * 0.3;
    }
}
struct Con;
impl ParametricBlock<3, 2> for Con {
    fn num_outputs(&self) -> usize {
        2
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 3], p: &[T; 2], o: &mut [T]) {
        // 0.2 ≤ w0² + w1² − 0.5 p1 ≤ 1.5
        o[0] = w[0] * w[0] + w[1] * w[1] - p[1] * 0.5;
        // −0.3 ≤ w0 − w2 + p1 w1 ≤ 0.4
        o[1] = w[0] - w[2] + p[1] * w[1];
    }
}

/// A nonlinear problem with two two-sided constraints and bounds `w1 ∈ [−0.5, 0.8]`,
/// `w2 ≥ 0`.
fn problem() -> BlockProblem {
    let mut bp = BlockProblem::new(3, 2);
    bp.set_bounds(1, -0.5, 0.8).unwrap();
    bp.set_bounds(2, 0.0, f64::INFINITY).unwrap();
    bp.add_parametric_objective::<_, 3, 2, 5>(Obj, [0, 1, 2], [0, 1])
        .unwrap();
    bp.add_parametric_constraint::<_, 3, 2, 5>(Con, [0, 1, 2], [0, 1], &[0.2, -0.3], &[1.5, 0.4])
        .unwrap();
    bp
}

fn exact<P: Problem>(bp: &P, p: &[f64]) -> SolveResult {
    fd_sensitivity::exact_at(bp, p, 1e-12)
}

/// An independent KKT check of a reported success: feasibility, stationarity,
/// multiplier signs and complementarity, from the problem's callbacks.
fn check_kkt<P: Problem>(bp: &P, p: &[f64], a: &Approximation, tol: f64) -> Result<(), String> {
    let (n, m) = (bp.num_variables(), bp.num_constraints());
    let (mut wl, mut wu, mut gl, mut gu) = (vec![0.0; n], vec![0.0; n], vec![0.0; m], vec![0.0; m]);
    bp.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
    let mut g = vec![0.0; m];
    bp.constraints(&a.w, p, &mut g);
    let ft = |b: f64| 1e-8 * (1.0 + b.abs());
    for i in 0..m {
        if g[i] > gu[i] + ft(gu[i]) || g[i] < gl[i] - ft(gl[i]) {
            return Err(format!("g{i} = {} outside [{}, {}]", g[i], gl[i], gu[i]));
        }
        if a.lambda[i] > tol && (gu[i] - g[i]).abs() > 1e-6 {
            return Err(format!(
                "λ{i} = {} > 0 but g{i} = {} < {}",
                a.lambda[i], g[i], gu[i]
            ));
        }
        if a.lambda[i] < -tol && (g[i] - gl[i]).abs() > 1e-6 {
            return Err(format!(
                "λ{i} = {} < 0 but g{i} = {} > {}",
                a.lambda[i], g[i], gl[i]
            ));
        }
    }
    for j in 0..n {
        if a.w[j] > wu[j] + ft(wu[j]) || a.w[j] < wl[j] - ft(wl[j]) {
            return Err(format!("w{j} = {} outside [{}, {}]", a.w[j], wl[j], wu[j]));
        }
        if a.z_lower[j] < 0.0 || a.z_upper[j] < 0.0 {
            return Err(format!("negative bound multiplier at w{j}"));
        }
        if a.z_lower[j] > tol && (a.w[j] - wl[j]).abs() > 1e-6 {
            return Err(format!("z_l{j} = {} but w{j} = {}", a.z_lower[j], a.w[j]));
        }
        if a.z_upper[j] > tol && (wu[j] - a.w[j]).abs() > 1e-6 {
            return Err(format!("z_u{j} = {} but w{j} = {}", a.z_upper[j], a.w[j]));
        }
    }
    let mut grad = vec![0.0; n];
    bp.gradient(&a.w, p, &mut grad);
    let js = bp.jacobian_structure();
    let mut jv = vec![0.0; js.len()];
    bp.jacobian_values(&a.w, p, &mut jv);
    for (k, &(r, c)) in js.iter().enumerate() {
        grad[c] += jv[k] * a.lambda[r];
    }
    for j in 0..n {
        grad[j] += a.z_upper[j] - a.z_lower[j];
    }
    let st = grad.iter().fold(0.0_f64, |x, v| x.max(v.abs()));
    if st > tol {
        return Err(format!("stationarity {st:e}"));
    }
    Ok(())
}

/// dw/dp and dλ/dp against central differences of tight re-solves (two
/// parameters, one only in the objective); then a sweep of large perturbations in
/// both parameters on one `Sensitivity`: every success of the iterative schemes
/// passes an independent KKT check and matches the exact solve.
#[test]
fn derivatives_and_a_sweep_of_large_perturbations() {
    let bp = problem();
    let p0 = [0.6, 0.3];
    let nom = exact(&bp, &p0);
    let mut s = Sensitivity::new(&bp, &p0, &nom, SensitivitySettings::default()).unwrap();
    fd_sensitivity::assert_sensitivities_match_central_differences(
        &s,
        |p| exact(&bp, p),
        &p0,
        1e-5,
        1e-6,
    );
    let mut a = s.new_approximation();
    // the same with the exact second-order check, for successes at another local minimum
    let certified = SensitivitySettings {
        exact_second_order_check: true,
        ..SensitivitySettings::default()
    };
    let mut s2 = Sensitivity::new(&bp, &p0, &nom, certified).unwrap();
    let mut a2 = s2.new_approximation();
    let (mut successes, mut elsewhere) = (0, 0);
    for k in 0..60 {
        let t = k as f64 * 0.37;
        let pp = [p0[0] + 1.5 * t.sin(), p0[1] + 1.2 * (1.3 * t).cos() - 1.2];
        for method in [Method::Iterative, Method::IterativePlus] {
            run(&mut s, &bp, method, &pp, &mut a).unwrap();
            if !a.is_success() {
                continue;
            }
            successes += 1;
            check_kkt(&bp, &pp, &a, 1e-7).unwrap_or_else(|e| panic!("{k} {method:?}: {e}"));
            let e = exact(&bp, &pp);
            let d = (0..3).fold(0.0_f64, |x, i| x.max((a.w[i] - e.w[i]).abs()));
            if d < 1e-6 {
                continue;
            }
            // the feasible set (an annulus) is not convex: a success away from the exact
            // solve (from the problem's start) must be a certified local minimum, its
            // reduced Hessian positive definite at the point itself
            run(&mut s2, &bp, method, &pp, &mut a2).unwrap();
            assert!(
                a2.is_success()
                    && a2.second_order == SecondOrder::PositiveDefinite { exact: true }
                    && (0..3).all(|i| (a2.w[i] - a.w[i]).abs() < 1e-9),
                "{k} {pp:?} {method:?}: |w − w_exact| = {d:e}, {:?} {:?}",
                a2.status,
                a2.second_order
            );
            elsewhere += 1;
        }
    }
    // measured: 1 (k = 28, iterative+ from the directional homotopy after the first-order
    // start failed, at a minimum other than the exact solve's)
    assert!(
        successes >= 30 && elsewhere <= 2,
        "{successes}, {elsewhere}"
    );
}

#[path = "common/lq.rs"]
mod lq;
use lq::Lq;

const INF: f64 = f64::INFINITY;

/// `min 1000 (w0 − 1)² + (w1 − p)²` s.t. `w0 ≤ 0`, `w1 ≤ 0`: λ0 = 2000, λ1 = 2p.
fn big_and_small_multiplier() -> Lq {
    Lq {
        q: vec![1000.0, 1.0],
        t: vec![1.0, 0.0],
        e: vec![0.0, 1.0],
        a: vec![vec![1.0, 0.0], vec![0.0, 1.0]],
        b: vec![0.0, 0.0],
        gl: vec![-INF, -INF],
        gu: vec![0.0, 0.0],
        wl: vec![-INF, -INF],
        wu: vec![INF, INF],
    }
}

/// Just past the end of the admissible range the multiplier of `w1 ≤ 0` is −2e-6:
/// beyond the certificate's sign tolerance (1e-8) but within the relative drop
/// tolerance `multiplier_tol · (1 + ‖ν‖∞)` (2e-5). iterative+ must drop the row
/// (the exact solution has it inactive), not stop with ConvergedWrongActiveSet.
#[test]
fn iterative_plus_drops_a_wrong_sign_multiplier_below_the_relative_tolerance() {
    let lq = big_and_small_multiplier();
    let nom = exact(&lq, &[1.0]);
    let mut s = Sensitivity::new(&lq, &[1.0], &nom, SensitivitySettings::default()).unwrap();
    let mut a = s.new_approximation();
    let pp = [-1e-6];
    s.iterative_plus(&lq, &pp, &mut a).unwrap();
    assert!(a.is_success(), "{:?} λ {:?}", a.status, a.lambda);
    check_kkt(&lq, &pp, &a, 1e-7).unwrap();
    assert!(
        (a.w[1] + 1e-6).abs() < 1e-12 && a.lambda[1] == 0.0,
        "{:?}",
        a.w
    );
}

/// A buffer whose bound-multiplier or constraint-value vectors have the wrong
/// length (the fields are public) is a clear error, not an index panic.
#[test]
fn approximation_buffer_of_the_wrong_size_is_an_error() {
    let bp = problem();
    let p0 = [0.6, 0.3];
    let mut s =
        Sensitivity::new(&bp, &p0, &exact(&bp, &p0), SensitivitySettings::default()).unwrap();
    for k in 0..3 {
        let mut a = s.new_approximation();
        match k {
            0 => a.z_upper.pop(),
            1 => a.z_lower.pop(),
            _ => a.constraint_values.pop(),
        };
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            s.first_order(&bp, &p0, &mut a)
        }));
        match r {
            Ok(Err(bahn_nlp::sensitivity::SensitivityError::DimensionMismatch { .. })) => {}
            Ok(other) => panic!("buffer {k}: {other:?}"),
            Err(_) => panic!("buffer {k}: panicked"),
        }
    }
}

/// `min (w0 − p)²` s.t. `0 ≤ w0 ≤ 5e-7` (a narrow band, as a constraint row or as
/// variable bounds). At p = −1 the solution is the lower end, multiplier −2; the
/// upper end is within the activity tolerance too, so the state must follow the
/// multiplier's sign.
fn narrow_band(as_bound: bool) -> Lq {
    let (gl, gu, wl, wu) = if as_bound {
        (vec![], vec![], vec![0.0], vec![5e-7])
    } else {
        (vec![0.0], vec![5e-7], vec![-INF], vec![INF])
    };
    Lq {
        q: vec![1.0],
        t: vec![0.0],
        e: vec![1.0],
        a: if as_bound { vec![] } else { vec![vec![1.0]] },
        b: if as_bound { vec![] } else { vec![0.0] },
        gl,
        gu,
        wl,
        wu,
    }
}

#[test]
fn narrow_two_sided_row_takes_the_side_of_its_multiplier() {
    use bahn_nlp::sensitivity::RowState;
    for as_bound in [false, true] {
        let lq = narrow_band(as_bound);
        let nom = exact(&lq, &[-1.0]);
        let mut s = Sensitivity::new(&lq, &[-1.0], &nom, SensitivitySettings::default()).unwrap();
        assert_eq!(
            s.active_set().rows,
            vec![RowState::Lower],
            "bound {as_bound}"
        );
        let mut a = s.new_approximation();
        // zero perturbation: Algorithm 1 returns the nominal solution
        s.iterative(&lq, &[-1.0], &mut a).unwrap();
        assert!(a.is_success(), "bound {as_bound}: {:?}", a.status);
        check_kkt(&lq, &[-1.0], &a, 1e-7).unwrap();
        assert!(a.w[0].abs() < 2e-8, "{:?}", a.w);
        // and the directional method follows the lower end
        s.directional(&lq, &[-1.5], &mut a).unwrap();
        assert!(
            a.is_success(),
            "bound {as_bound}: {:?} w {:?}",
            a.status,
            a.w
        );
        assert!(a.w[0].abs() < 2e-8, "{:?}", a.w);
    }
}

/// `min (w0 − p)²` s.t. `w0 ≤ 0` at p = 0 with the exact (active-set solver's)
/// solution w0 = 0, λ = 0: weakly active, dλ/dp = 2. The active set is kept for
/// every p ≥ 0, so the range is [0, ∞): the zero multiplier limits only the
/// side on which it turns negative.
#[test]
fn admissible_range_of_an_exactly_zero_multiplier_is_one_sided() {
    use bahn_nlp::sensitivity::RangeLimit;
    for upper in [true, false] {
        // upper: min (w0 − p)², w0 ≤ 0 (λ = 2p); else min (w0 + p)², w0 ≥ 0 (λ = −2p)
        let sign = if upper { 1.0 } else { -1.0 };
        let lq = Lq {
            q: vec![1.0],
            t: vec![0.0],
            e: vec![sign],
            a: vec![vec![1.0]],
            b: vec![0.0],
            gl: vec![if upper { -INF } else { 0.0 }],
            gu: vec![if upper { 0.0 } else { INF }],
            wl: vec![-INF],
            wu: vec![INF],
        };
        let mut nom = exact(&lq, &[0.0]);
        nom.w[0] = 0.0;
        nom.lambda[0] = 0.0;
        let mut s = Sensitivity::new(&lq, &[0.0], &nom, SensitivitySettings::default()).unwrap();
        assert_eq!(s.active_set().weakly_active, vec![0]);
        assert!((s.dlambda_dp(0)[0] - 2.0 * sign).abs() < 1e-12);
        let r = s.admissible_ranges()[0];
        assert_eq!(r.lower, 0.0, "{r:?}");
        assert_eq!(
            r.lower_limit,
            RangeLimit::MultiplierZero { row: 0 },
            "{r:?}"
        );
        assert_eq!(r.upper, INF, "{r:?}");
        assert_eq!(r.upper_limit, RangeLimit::Unbounded, "{r:?}");
        // the exact solutions agree: active (λ = 2p > 0) above, inactive below
        let e = exact(&lq, &[0.5]);
        assert!((e.lambda[0] - sign).abs() < 1e-6);
        let e = exact(&lq, &[-0.5]);
        assert!(e.lambda[0].abs() < 1e-6 && (e.w[0] + 0.5 * sign).abs() < 1e-6);
    }
}

fn all_methods() -> [Method; 5] {
    [
        Method::FirstOrder,
        Method::Directional,
        Method::Qp,
        Method::Iterative,
        Method::IterativePlus,
    ]
}

fn run<P: Problem>(
    s: &mut Sensitivity,
    problem: &P,
    method: Method,
    p: &[f64],
    a: &mut Approximation,
) -> Result<(), bahn_nlp::sensitivity::SensitivityError> {
    match method {
        Method::FirstOrder => s.first_order(problem, p, a),
        Method::Directional => s.directional(problem, p, a),
        Method::Qp => s.qp(problem, p, a),
        Method::Iterative => s.iterative(problem, p, a),
        Method::IterativePlus => s.iterative_plus(problem, p, a),
        Method::ExactWarm => unreachable!(),
    }
}

/// `min (w0 − 2)² + (w1 − p)²` s.t. `w0 − p ≥ 0`, `w0 + w1 ≤ 3`, `w0 ≤ 1.5`: for
/// p > 1.5 the rows `w0 ≥ p` and `w0 ≤ 1.5` cannot both hold.
#[test]
fn infeasible_perturbation_is_never_a_success() {
    let lq = Lq {
        q: vec![1.0, 1.0],
        t: vec![2.0, 0.0],
        e: vec![0.0, 1.0],
        a: vec![vec![1.0, 0.0], vec![1.0, 1.0]],
        b: vec![-1.0, 0.0],
        gl: vec![0.0, -INF],
        gu: vec![INF, 3.0],
        wl: vec![-INF, -INF],
        wu: vec![1.5, INF],
    };
    let nom = exact(&lq, &[1.0]);
    let mut s = Sensitivity::new(&lq, &[1.0], &nom, SensitivitySettings::default()).unwrap();
    let mut a = s.new_approximation();
    for pp in [1.6, 2.0, 3.0, 10.0] {
        for method in all_methods() {
            run(&mut s, &lq, method, &[pp], &mut a).unwrap();
            assert!(
                !a.is_success(),
                "p {pp} {method:?}: {:?} w {:?}",
                a.status,
                a.w
            );
        }
        let order = [
            Method::FirstOrder,
            Method::Directional,
            Method::Qp,
            Method::Iterative,
            Method::IterativePlus,
        ];
        s.approximate(&lq, &[pp], &order, None, &mut a).unwrap();
        assert!(!a.is_success());
    }
    // and feasible ones are, each certified by an independent check
    for pp in [1.0, 1.2, 1.4, 0.0, -2.0] {
        let e = exact(&lq, &[pp]);
        for method in [Method::Qp, Method::IterativePlus, Method::Directional] {
            run(&mut s, &lq, method, &[pp], &mut a).unwrap();
            assert!(a.is_success(), "p {pp} {method:?}: {:?}", a.status);
            check_kkt(&lq, &[pp], &a, 1e-6).unwrap_or_else(|e| panic!("p {pp} {method:?}: {e}"));
            for i in 0..2 {
                assert!(
                    (a.w[i] - e.w[i]).abs() < 1e-6,
                    "{method:?} {:?} {:?}",
                    a.w,
                    e.w
                );
            }
        }
    }
}

/// One `Sensitivity` used for many perturbations and methods in a row gives the
/// results of a fresh one for each call (no state leaks between calls).
#[test]
fn reuse_gives_the_results_of_a_fresh_sensitivity() {
    let bp = problem();
    let p0 = [0.6, 0.3];
    let nom = exact(&bp, &p0);
    let settings = SensitivitySettings::default();
    let mut s = Sensitivity::new(&bp, &p0, &nom, settings).unwrap();
    let mut a = s.new_approximation();
    let mut b = s.new_approximation();
    let mut k = 0;
    for step in 0..40 {
        let t = step as f64 * 0.61;
        let pp = [p0[0] + 0.4 * t.sin(), p0[1] + 0.3 * (1.7 * t).cos() - 0.3];
        for method in all_methods() {
            k += 1;
            // scramble the state with an unrelated call first
            if k % 3 == 0 {
                let _ = s.admissible_ranges();
            }
            run(&mut s, &bp, method, &pp, &mut a).unwrap();
            let mut f = Sensitivity::new(&bp, &p0, &nom, settings).unwrap();
            run(&mut f, &bp, method, &pp, &mut b).unwrap();
            assert_eq!(a.status, b.status, "{step} {method:?} {pp:?}");
            assert_eq!(a.admissible, b.admissible, "{step} {method:?}");
            for i in 0..3 {
                assert!(
                    (a.w[i] - b.w[i]).abs() <= 1e-12 * (1.0 + b.w[i].abs()),
                    "{step} {method:?}: {:?} vs fresh {:?}",
                    a.w,
                    b.w
                );
            }
            if a.is_success() && method != Method::FirstOrder {
                check_kkt(
                    &bp,
                    &pp,
                    &a,
                    if method == Method::IterativePlus {
                        1e-7
                    } else {
                        INF
                    },
                )
                .unwrap_or_else(|e| {
                    if matches!(method, Method::Iterative | Method::IterativePlus) {
                        panic!("{step} {method:?}: {e}")
                    }
                });
            }
        }
    }
}

/// Every setting variant (sparse backend, exact Newton, no border, no secant
/// memory, exact second-order check) certifies only true KKT points, and they
/// agree with tight exact solves.
#[test]
fn setting_variants_certify_only_kkt_points() {
    let bp = problem();
    let p0 = [0.6, 0.3];
    let nom = exact(&bp, &p0);
    let d = SensitivitySettings::default();
    let variants = [
        d,
        SensitivitySettings {
            dense_threshold: 0,
            ..d
        },
        SensitivitySettings {
            frozen_matrix: false,
            ..d
        },
        SensitivitySettings {
            max_low_rank_rows: 0,
            broyden_memory: 0,
            ..d
        },
        SensitivitySettings {
            exact_second_order_check: true,
            max_factorizations: 100,
            ..d
        },
    ];
    let mut successes = vec![0; variants.len()];
    for (v, settings) in variants.iter().enumerate() {
        let mut s = Sensitivity::new(&bp, &p0, &nom, *settings).unwrap();
        let mut a = s.new_approximation();
        for step in 0..30 {
            let t = step as f64 * 0.43;
            let pp = [p0[0] + 0.5 * t.sin(), p0[1] + 0.4 * (1.3 * t).cos() - 0.4];
            for method in [Method::Iterative, Method::IterativePlus] {
                run(&mut s, &bp, method, &pp, &mut a).unwrap();
                if !a.is_success() {
                    continue;
                }
                successes[v] += 1;
                check_kkt(&bp, &pp, &a, 1e-7)
                    .unwrap_or_else(|e| panic!("variant {v} {step} {method:?}: {e}"));
                let e = exact(&bp, &pp);
                let dw = (0..3).fold(0.0_f64, |x, i| x.max((a.w[i] - e.w[i]).abs()));
                assert!(
                    dw < 1e-6,
                    "variant {v} {step} {method:?}: {:?} vs {:?}",
                    a.w,
                    e.w
                );
            }
        }
    }
    eprintln!("successes per variant {successes:?}");
    assert!(
        successes.iter().all(|&k| k >= successes[0] / 2 && k > 0),
        "{successes:?}"
    );
}

/// A weakly active row at p_nom from the interior-point solver (slack and
/// multiplier both small): every method answers both sides and zero.
#[test]
fn weakly_active_at_the_nominal_solution_both_directions() {
    // min (w0 − p)² + (w1 − p)² s.t. w0 ≤ 0 and the bound w1 ≤ 0 at p = 0: both
    // weakly active
    let lq = Lq {
        q: vec![1.0, 1.0],
        t: vec![0.0, 0.0],
        e: vec![1.0, 1.0],
        a: vec![vec![1.0, 0.0]],
        b: vec![0.0],
        gl: vec![-INF],
        gu: vec![0.0],
        wl: vec![-INF, -INF],
        wu: vec![INF, 0.0],
    };
    let nom = exact(&lq, &[0.0]);
    let mut s = Sensitivity::new(&lq, &[0.0], &nom, SensitivitySettings::default()).unwrap();
    eprintln!("{:?} w {:?}", s.active_set(), nom.w);
    assert!(!s.active_set().strict_complementarity);
    let mut a = s.new_approximation();
    for pp in [0.0, 0.1, -0.1, 1.0, -1.0] {
        let e = exact(&lq, &[pp]);
        for method in [Method::IterativePlus, Method::Directional, Method::Qp] {
            run(&mut s, &lq, method, &[pp], &mut a).unwrap();
            assert!(a.is_success(), "p {pp} {method:?}: {:?}", a.status);
            let tol = if method == Method::IterativePlus {
                1e-7
            } else {
                1e-5
            };
            check_kkt(&lq, &[pp], &a, tol).unwrap_or_else(|e| panic!("p {pp} {method:?}: {e}"));
            for i in 0..2 {
                assert!(
                    (a.w[i] - e.w[i]).abs() < 1e-5,
                    "{method:?} {:?} {:?}",
                    a.w,
                    e.w
                );
            }
        }
    }
    let r = s.admissible_ranges()[0];
    assert!(r.lower <= 0.0 && r.upper >= 0.0, "{r:?}");
}

/// `approximate` whose methods are all skipped (no solver for ExactWarm, a
/// nonconvex QP model, an empty order) must not leave an earlier success in the
/// buffer: it would be reported as the answer for the new p_pert.
#[test]
fn approximate_with_every_method_skipped_is_not_a_success() {
    let lq = big_and_small_multiplier();
    let nom = exact(&lq, &[1.0]);
    let mut s = Sensitivity::new(&lq, &[1.0], &nom, SensitivitySettings::default()).unwrap();
    let mut a = s.new_approximation();
    let orders: [&[Method]; 2] = [&[Method::ExactWarm], &[]];
    for order in orders {
        s.iterative_plus(&lq, &[0.5], &mut a).unwrap();
        assert!(a.is_success());
        s.approximate(&lq, &[-3.0], order, None, &mut a).unwrap();
        assert!(
            !a.is_success(),
            "{order:?}: stale {:?} w {:?}",
            a.status,
            a.w
        );
        assert_eq!(a.status, ApproximationStatus::NotAttempted);
    }
}

/// Random strictly convex QPs with parametric linear term and right-hand sides
/// (several active-set changes along Δp): the directional method is exact there
/// (module documentation), so its result must match a tight exact solve.
#[test]
fn directional_is_exact_on_random_parametric_qps() {
    let mut state: u64 = 0x5eed_1234_abcd;
    let mut rnd = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let (n, m) = (5, 7);
    let (mut cases, mut exact_ok, mut changes, mut singular) = (0, 0, 0, 0);
    let mut failures = vec![];
    while cases < 100 {
        let lq = Lq {
            q: (0..n).map(|_| 1.0 + rnd().abs()).collect(),
            t: (0..n).map(|_| rnd()).collect(),
            e: (0..n).map(|_| 2.0 * rnd()).collect(),
            a: (0..m).map(|_| (0..n).map(|_| rnd()).collect()).collect(),
            b: (0..m).map(|_| rnd()).collect(),
            gl: (0..m)
                .map(|r| if r % 3 == 0 { -1.0 - rnd().abs() } else { -INF })
                .collect(),
            gu: (0..m).map(|_| 0.5 + 0.5 * rnd().abs()).collect(),
            wl: (0..n)
                .map(|j| if j % 2 == 0 { -1.0 } else { -INF })
                .collect(),
            wu: (0..n).map(|j| if j == 1 { 0.7 } else { INF }).collect(),
        };
        let settings = Settings {
            tol: 1e-12,
            ..Default::default()
        };
        let solve = |p: f64| -> SolveResult {
            let mut sv = Solver::new(&lq, settings.clone()).unwrap();
            sv.set_parameters(&[p]).unwrap();
            sv.solve(&lq)
        };
        let (nom, ex) = (solve(0.0), solve(1.5));
        if !nom.status.is_success() || !ex.status.is_success() {
            continue;
        }
        let Ok(mut s) = Sensitivity::new(&lq, &[0.0], &nom, SensitivitySettings::default()) else {
            continue;
        };
        cases += 1;
        let mut a = s.new_approximation();
        s.directional(&lq, &[1.5], &mut a).unwrap();
        let d = (0..n).fold(0.0_f64, |x, i| x.max((a.w[i] - ex.w[i]).abs()));
        if a.is_success() && d < 1e-6 {
            exact_ok += 1;
            changes += a.active_set_changes;
            check_kkt(&lq, &[1.5], &a, 1e-6)
                .unwrap_or_else(|e| panic!("case {cases}: directional success but {e}"));
        } else if a.status == ApproximationStatus::SingularKkt {
            // a path through a vertex (n active rows) that needs one row more: the
            // method does not exchange rows there (documented limitation)
            singular += 1;
        } else {
            failures.push(format!(
                "case {cases}: {:?} admissible {} |w − w_exact| {d:e} changes {}",
                a.status, a.admissible, a.active_set_changes
            ));
        }
    }
    assert!(changes >= 100, "too few active-set changes: {changes}");
    assert!(failures.is_empty(), "{failures:#?}");
    assert!(
        exact_ok + singular == cases && singular <= 5,
        "{singular} singular"
    );
}
