//! Review tests: discontinuous curves (interior knots of multiplicity p + 1), degree 0,
//! unclamped knot vectors, against an independent Cox–de Boor recursion.

use bahn_bspline::{
    ArcLength, BSpline, BsplineError, ConstrainedApproximation, KnotVector, PowerBasisForm,
    TimeScaled,
};

/// N_{j,p}(t) by the plain recursive definition (2.2.2), right-continuous, with the last
/// non-empty span closed at b.
fn naive_basis(knots: &[f64], j: usize, p: usize, t: f64, b: f64) -> f64 {
    if p == 0 {
        let (l, r) = (knots[j], knots[j + 1]);
        let inside = if t == b {
            l < r && r == b
        } else {
            l <= t && t < r
        };
        return if inside { 1.0 } else { 0.0 };
    }
    let mut v = 0.0;
    let d1 = knots[j + p] - knots[j];
    if d1 > 0.0 {
        v += (t - knots[j]) / d1 * naive_basis(knots, j, p - 1, t, b);
    }
    let d2 = knots[j + p + 1] - knots[j + 1];
    if d2 > 0.0 {
        v += (knots[j + p + 1] - t) / d2 * naive_basis(knots, j + 1, p - 1, t, b);
    }
    v
}

fn naive_eval(c: &BSpline, t: f64) -> Vec<f64> {
    let kv = c.knots();
    let (_, b) = kv.domain();
    let mut out = vec![0.0; c.dim()];
    for j in 0..c.n_control_points() {
        let n = naive_basis(kv.knots(), j, kv.degree(), t, b);
        for (o, d) in out.iter_mut().zip(c.control_point(j).unwrap()) {
            *o += n * d;
        }
    }
    out
}

fn cases() -> Vec<BSpline> {
    let mk = |knots: Vec<f64>, p: usize, dim: usize| {
        let kv = KnotVector::new(knots, p).unwrap();
        let n = kv.n_control_points() * dim;
        let ctrl = (0..n)
            .map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.3 + (i as f64).sin())
            .collect();
        BSpline::new(kv, dim, ctrl).unwrap()
    };
    vec![
        // cubic, clamped, interior knot of multiplicity p + 1 = 4 (a jump)
        mk(
            vec![0., 0., 0., 0., 0.4, 0.4, 0.4, 0.4, 1., 1., 1., 1.],
            3,
            2,
        ),
        // quadratic, unclamped, multiplicity p + 1 inside the domain
        mk(vec![-1., -0.5, 0., 0.3, 0.3, 0.3, 0.8, 1.2, 1.5, 2.0], 2, 1),
        // degree 0, unclamped
        mk(vec![0., 0.2, 0.5, 0.7, 1.0], 0, 3),
        // degree 1 with a repeated knot (a kink-free jump)
        mk(vec![0., 0., 0.5, 0.5, 1., 1.], 1, 2),
        // degree 5 clamped with a double and a sextuple knot
        mk(
            vec![
                0., 0., 0., 0., 0., 0., 0.2, 0.2, 0.6, 0.6, 0.6, 0.6, 0.6, 0.6, 1., 1., 1., 1., 1.,
                1.,
            ],
            5,
            1,
        ),
    ]
}

fn grid(c: &BSpline) -> Vec<f64> {
    let (a, b) = c.domain();
    let mut ts: Vec<f64> = (0..=97).map(|i| a + (b - a) * i as f64 / 97.0).collect();
    ts.extend(c.knots().breakpoints());
    ts
}

#[test]
fn review_values_match_naive_cox_de_boor_including_knots_and_right_end() {
    for c in cases() {
        let mut ws = c.workspace();
        for t in grid(&c) {
            let want = naive_eval(&c, t);
            let got = c.evaluate(t).unwrap();
            let mut db = vec![0.0; c.dim()];
            c.de_boor_into(t, &mut ws, &mut db).unwrap();
            let pb = PowerBasisForm::new(&c).unwrap();
            let mut pv = vec![0.0; c.dim()];
            pb.evaluate(t, 0, &mut pv).unwrap();
            for d in 0..c.dim() {
                assert!(
                    (got[d] - want[d]).abs() < 1e-12,
                    "p {} t {t}: {} vs {}",
                    c.degree(),
                    got[d],
                    want[d]
                );
                assert!(
                    (db[d] - want[d]).abs() < 1e-12,
                    "de Boor p {} t {t}",
                    c.degree()
                );
                assert!(
                    (pv[d] - want[d]).abs() < 1e-10,
                    "power p {} t {t}",
                    c.degree()
                );
            }
        }
    }
}

#[test]
fn review_derivative_curves_elevation_and_insertion_of_discontinuous_curves() {
    for c in cases() {
        let p = c.degree();
        let k = p.min(3);
        let ders: Vec<BSpline> = (0..=k).map(|i| c.derivative_curve_of_order(i)).collect();
        let e = c.elevate_degree(2).unwrap();
        let (a, b) = c.domain();
        let u = a + 0.613 * (b - a);
        let ins = c.insert_knot(u, 2.min(p + 1)).unwrap();
        for t in grid(&c) {
            let direct = c.derivatives(t, k).unwrap();
            let el = e.derivatives(t, k).unwrap();
            let id = ins.derivatives(t, k).unwrap();
            for i in 0..=k {
                let dc = ders[i].evaluate(t).unwrap();
                for d in 0..c.dim() {
                    let r = direct[i * c.dim() + d];
                    let tol = 1e-8 * (1.0 + r.abs());
                    assert!(
                        (dc[d] - r).abs() < tol,
                        "p {p} order {i} t {t}: curve {} vs {r}",
                        dc[d]
                    );
                    assert!(
                        (el[i * c.dim() + d] - r).abs() < tol,
                        "elevated p {p} order {i} t {t}"
                    );
                    assert!(
                        (id[i * c.dim() + d] - r).abs() < tol,
                        "inserted p {p} order {i} t {t}"
                    );
                }
            }
        }
    }
}

#[test]
fn review_arc_length_of_a_back_and_forth_line_and_of_a_jump() {
    // q(t) = (t − 0.4)² on [0, 1]: the point moves back and forth along a line, speed |2(t − 0.4)|
    // with a kink inside the single span. Length 0.4² + 0.6² = 0.52.
    let kv = KnotVector::open_uniform(2, 3).unwrap();
    let c = BSpline::new(kv, 1, vec![0.16, -0.24, 0.36]).unwrap();
    assert!((c.evaluate(0.0).unwrap()[0] - 0.16).abs() < 1e-15);
    let l = ArcLength::new(&c, 1e-12).unwrap();
    assert!((l.total() - 0.52).abs() < 1e-11, "{}", l.total());
    assert!((l.length_at(0.4).unwrap() - 0.16).abs() < 1e-11);
    // A discontinuous curve: the length is that of its two pieces.
    let all = cases();
    let c = &all[3];
    let l = ArcLength::new(c, 1e-12).unwrap();
    let piece = |i: usize, j: usize| {
        let (p, q) = (c.control_point(i).unwrap(), c.control_point(j).unwrap());
        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
    };
    assert!((l.total() - piece(0, 1) - piece(2, 3)).abs() < 1e-12);
}

#[test]
fn review_constraints_at_a_discontinuity_hold_from_the_right() {
    let kv = KnotVector::new(vec![0., 0., 0., 0.5, 0.5, 0.5, 1., 1., 1.], 2).unwrap();
    let mut fit = ConstrainedApproximation::new(kv, 1).unwrap();
    for i in 0..=20 {
        let t = i as f64 / 20.0;
        fit.fit(t, &[t * t]).unwrap();
    }
    fit.constrain(0.5, &[3.0])
        .unwrap()
        .constrain_derivative(0.5, 1, &[-1.0])
        .unwrap();
    let c = fit.solve().unwrap();
    let d = c.derivatives(0.5, 1).unwrap();
    assert!(
        (d[0] - 3.0).abs() < 1e-12 && (d[1] + 1.0).abs() < 1e-11,
        "{d:?}"
    );
}

/// An absurd derivative order (e.g. an underflowed `order − 1`) is an error or gives the
/// zero derivative, never an overflow panic or an endless loop; orders above p are zero
/// everywhere without growing the workspace.
#[test]
fn review_absurd_derivative_orders_are_errors_not_panics() {
    let all = cases();
    let c = &all[0]; // cubic, dim 2
    let mut ws = c.workspace();
    for k in [usize::MAX, usize::MAX / 2] {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let mut ws = c.workspace();
            [
                c.derivatives_into(0.5, k, &mut ws, &mut [0.0; 4]),
                c.derivatives(0.5, k).map(|_| ()),
                c.evaluate_grid_into(&[0.5], k, &mut ws, &mut [0.0; 4]),
                c.control_point_rows(0.5, k, &mut ws, &mut [0.0; 8])
                    .map(|_| ()),
            ]
        }));
        let r = r.unwrap_or_else(|_| panic!("k = {k}: panic"));
        for e in r {
            assert!(
                matches!(
                    e,
                    Err(BsplineError::InvalidArgument {
                        name: "derivative order k",
                        ..
                    })
                ),
                "k = {k}: {e:?}"
            );
        }
        let mut w = [1.0; 4];
        assert_eq!(c.control_point_row(0.5, k, &mut ws, &mut w), Ok(4));
        assert_eq!(w, [0.0; 4]);
        let pb = PowerBasisForm::new(c).unwrap();
        let mut v = [1.0; 2];
        pb.evaluate(0.5, k, &mut v).unwrap();
        assert_eq!(v, [0.0; 2]);
        let ts = TimeScaled::new(c, 1.0).unwrap();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let mut ws = c.workspace();
            (
                ts.at_time_into(0.5, k, &mut ws, &mut [0.0; 4], &mut [0.0; 4])
                    .is_err(),
                ts.at_normalized_into(0.5, k, &mut ws, &mut [0.0; 4], &mut [0.0; 4])
                    .is_err(),
            )
        }));
        assert!(matches!(r, Ok((true, true))), "k = {k}: {r:?}");
        let mut fit = ConstrainedApproximation::new(c.knots().clone(), 2).unwrap();
        fit.constrain_derivative(0.5, k, &[0.0, 0.0]).unwrap();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| fit.solve()));
        assert!(
            matches!(r, Ok(Err(BsplineError::RankDeficient { .. }))),
            "k = {k}: {r:?}"
        );
    }
    // Orders 4..=9 of a cubic are zero, written into the caller's buffer.
    let mut out = [1.0; 20];
    c.derivatives_into(0.3, 9, &mut ws, &mut out).unwrap();
    assert!(out[8..].iter().all(|&v| v == 0.0) && out[6..8].iter().any(|&v| v != 0.0));
    let mut rows = [1.0; 40];
    c.control_point_rows(0.3, 9, &mut ws, &mut rows).unwrap();
    assert!(rows[16..].iter().all(|&v| v == 0.0) && rows[12..16].iter().any(|&v| v != 0.0));
}

/// An absurd degree is "too few control points", not a misleading multiplicity error
/// ("more than degree + 1 = 0", from a wrapped `degree + 1`) or an overflow panic.
#[test]
fn review_absurd_degree_is_too_few_control_points() {
    let r = std::panic::catch_unwind(|| {
        (
            KnotVector::new(vec![0.0, 0.0, 1.0, 1.0], usize::MAX),
            KnotVector::open_uniform(usize::MAX, 4),
        )
    });
    let (a, b) = r.expect("no panic");
    assert!(
        matches!(
            a,
            Err(BsplineError::TooFewControlPoints {
                degree: usize::MAX,
                ..
            })
        ),
        "{a:?}"
    );
    assert!(
        matches!(
            b,
            Err(BsplineError::TooFewControlPoints {
                degree: usize::MAX,
                ..
            })
        ),
        "{b:?}"
    );
}
