//! Property tests over random knot vectors and control points (proptest with a fixed seed, so
//! every run checks the same cases; change the seed locally to explore).

use bahn_bspline::{BSpline, BasisScratch, KnotVector, PowerBasisForm};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// A random valid knot vector: degree 0..=5, clamped or not, interior multiplicities ≤ p.
fn knot_vector() -> impl Strategy<Value = KnotVector> {
    (
        0usize..=5,
        0usize..8,
        any::<bool>(),
        prop::collection::vec(0.01f64..1.0, 0..8),
        -3.0f64..3.0,
        0.2f64..5.0,
    )
        .prop_map(|(p, n_int, clamped, gaps, a, len)| {
            let n_int = n_int.min(gaps.len());
            let mut interior = Vec::new();
            let total: f64 = gaps[..n_int].iter().sum::<f64>() + 1.0;
            let mut acc = 0.0;
            for g in &gaps[..n_int] {
                acc += g;
                let k = a + len * acc / total;
                interior.push(k);
                // Occasionally repeat a knot (up to multiplicity p).
                if p >= 2 && ((g * 100.0) as usize).is_multiple_of(3) {
                    interior.push(k);
                }
            }
            let b = a + len;
            let mut knots = Vec::new();
            if clamped {
                knots.extend(std::iter::repeat_n(a, p + 1));
                knots.extend(&interior);
                knots.extend(std::iter::repeat_n(b, p + 1));
            } else {
                for i in (0..=p).rev() {
                    knots.push(a - 0.3 * i as f64);
                }
                knots.extend(&interior);
                for i in 0..=p {
                    knots.push(b + 0.3 * i as f64);
                }
            }
            KnotVector::new(knots, p).expect("generated knots are valid")
        })
}

fn curve() -> impl Strategy<Value = BSpline> {
    (knot_vector(), 1usize..=3).prop_flat_map(|(kv, dim)| {
        let n = kv.n_control_points() * dim;
        prop::collection::vec(-5.0f64..5.0, n)
            .prop_map(move |ctrl| BSpline::new(kv.clone(), dim, ctrl).unwrap())
    })
}

fn params(kv: &KnotVector, fractions: &[f64]) -> Vec<f64> {
    let (a, b) = kv.domain();
    let mut ts: Vec<f64> = fractions.iter().map(|f| a + (b - a) * f).collect();
    ts.push(a);
    ts.push(b);
    ts
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        rng_seed: RngSeed::Fixed(20261214),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn basis_is_a_nonnegative_partition_of_unity(kv in knot_vector(), f in prop::collection::vec(0.0f64..=1.0, 16)) {
        let p = kv.degree();
        let mut scratch = BasisScratch::new(p);
        let mut n = vec![0.0; p + 1];
        for t in params(&kv, &f) {
            let span = kv.find_span(t).unwrap();
            kv.basis_derivatives(span, t, 0, &mut scratch, &mut n);
            prop_assert!(n.iter().all(|&v| v >= -1e-15), "negative basis value at {t}: {n:?}");
            prop_assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-13);
        }
    }

    #[test]
    fn derivatives_match_central_differences(c in curve(), f in prop::collection::vec(0.02f64..0.98, 8)) {
        let p = c.degree();
        let dim = c.dim();
        let (a, b) = c.domain();
        let h = 1e-6 * (b - a);
        let mut ws = c.workspace();
        let breaks = c.knots().breakpoints();
        for t in params(c.knots(), &f) {
            // Central differences need t ± h inside one knot span (derivatives jump at knots).
            if breaks.iter().any(|&k| (k - t).abs() < 2.0 * h) { continue; }
            let k = p.min(3);
            let mut d = vec![0.0; (k + 1) * dim];
            let mut dp = vec![0.0; (k + 1) * dim];
            let mut dm = vec![0.0; (k + 1) * dim];
            c.derivatives_into(t, k, &mut ws, &mut d).unwrap();
            c.derivatives_into(t + h, k, &mut ws, &mut dp).unwrap();
            c.derivatives_into(t - h, k, &mut ws, &mut dm).unwrap();
            // The derivative curve (2.2.7) against central differences of the curve itself.
            if p >= 1 {
                let derivative = c.derivative_curve();
                let v = derivative.evaluate(t).unwrap();
                for j in 0..dim {
                    let fd = (dp[j] - dm[j]) / (2.0 * h);
                    prop_assert!((fd - v[j]).abs() < 1e-5 * (1.0 + v[j].abs()), "derivative curve at {t}: fd {fd} vs {}", v[j]);
                }
            }
            for order in 1..=k {
                for j in 0..dim {
                    let fd = (dp[(order - 1) * dim + j] - dm[(order - 1) * dim + j]) / (2.0 * h);
                    let exact = d[order * dim + j];
                    let scale = 1.0 + exact.abs() + d[(order - 1) * dim + j].abs() / h * 1e-9;
                    prop_assert!((fd - exact).abs() < 1e-5 * scale,
                        "order {order} at t = {t}: fd {fd} vs {exact}");
                }
            }
        }
    }

    #[test]
    fn de_boor_basis_and_power_forms_agree(c in curve(), f in prop::collection::vec(0.0f64..=1.0, 12)) {
        let dim = c.dim();
        let mut ws = c.workspace();
        let pb = PowerBasisForm::new(&c).unwrap();
        let scale = 1.0 + c.control_points().iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for t in params(c.knots(), &f) {
            let (mut x, mut y, mut z) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
            c.evaluate_into(t, &mut ws, &mut x).unwrap();
            c.de_boor_into(t, &mut ws, &mut y).unwrap();
            pb.evaluate(t, 0, &mut z).unwrap();
            for j in 0..dim {
                prop_assert!((x[j] - y[j]).abs() < 1e-12 * scale);
                prop_assert!((x[j] - z[j]).abs() < 1e-9 * scale, "power form at {t}: {} vs {}", z[j], x[j]);
            }
        }
    }

    #[test]
    fn knot_insertion_and_degree_elevation_keep_the_curve(c in curve(), u in 0.01f64..0.99, f in prop::collection::vec(0.0f64..=1.0, 12)) {
        let (a, b) = c.domain();
        let t_new = a + (b - a) * u;
        let inserted = c.insert_knot(t_new, 1);
        let elevated = c.elevate_degree(1).unwrap();
        let scale = 1.0 + c.control_points().iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for t in params(c.knots(), &f) {
            let q = c.evaluate(t).unwrap();
            if let Ok(ins) = &inserted {
                let qi = ins.evaluate(t).unwrap();
                for j in 0..q.len() { prop_assert!((q[j] - qi[j]).abs() < 1e-12 * scale); }
            }
            let qe = elevated.evaluate(t).unwrap();
            for j in 0..q.len() {
                prop_assert!((q[j] - qe[j]).abs() < 1e-8 * scale, "elevated at {t}: {} vs {}", qe[j], q[j]);
            }
        }
        // Insertion fails only where the knot would exceed multiplicity p + 1.
        if inserted.is_err() {
            prop_assert!(c.knots().multiplicity(t_new) == c.degree() + 1);
        }
    }

    #[test]
    fn control_point_rows_are_the_exact_jacobian(c in curve(), f in prop::collection::vec(0.0f64..=1.0, 6), j_pick in 0usize..100) {
        // q^(k)(t) is linear in the control points: perturbing control point j by e_c changes
        // q^(k)(t) by weight_j e_c exactly.
        let p = c.degree();
        let dim = c.dim();
        let n = c.n_control_points();
        let j = j_pick % n;
        let mut ws = c.workspace();
        let mut moved = c.clone();
        let mut ctrl = c.control_points().to_vec();
        ctrl[j * dim] += 1.0;
        moved.set_control_points(&ctrl).unwrap();
        let mut w = vec![0.0; p + 1];
        for t in params(c.knots(), &f) {
            for k in 0..=p.min(3) {
                let first = c.control_point_row(t, k, &mut ws, &mut w).unwrap();
                let weight = if j >= first && j <= first + p { w[j - first] } else { 0.0 };
                let (q0, q1) = (c.derivatives(t, k).unwrap(), moved.derivatives(t, k).unwrap());
                let change = q1[k * dim] - q0[k * dim];
                prop_assert!((change - weight).abs() < 1e-9 * (1.0 + weight.abs()), "k {k} t {t}: {change} vs {weight}");
            }
        }
    }
}
