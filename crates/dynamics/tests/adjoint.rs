//! The adjoint RNEA (`rnea_adjoint`) against central differences of `λᵀ τ` and against
//! forward-mode dual numbers, and forward over reverse (dual numbers through the adjoint)
//! against second-order dual numbers through the RNEA, on URDF robots and on a hand-built
//! chain that mixes revolute and prismatic joints on tilted axes.

use bahn_dynamics::{DynamicModel, InertiaCheck, RigidInertia, Workspace};
use bahn_kinematics::{ChainBuilder, KinematicModel};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use num_dual::{Dual2SVec64, Dual64};

fn urdf(name: &str, root: &str, tip: &str) -> DynamicModel {
    let path = format!("{}/../../robots/{name}.urdf", env!("CARGO_MANIFEST_DIR"));
    let kin = KinematicModel::from_urdf_file(path, root, tip).unwrap();
    DynamicModel::with_check(kin, InertiaCheck::SemiDefinite).unwrap()
}

/// R – P – R – P with tilted axes, offsets and full inertias.
fn mixed_chain() -> DynamicModel {
    let o = |x: f64, y: f64, z: f64, r: f64, p: f64, w: f64| {
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(r, p, w),
        )
    };
    let kin = ChainBuilder::new("mixed")
        .revolute(
            "j1",
            o(0.0, 0.0, 0.3, 0.1, 0.0, 0.2),
            Vector3::new(0.1, 0.2, 1.0).normalize(),
        )
        .prismatic(
            "j2",
            o(0.2, 0.0, 0.1, 0.0, 0.4, 0.0),
            Vector3::new(1.0, 0.3, 0.0).normalize(),
        )
        .revolute(
            "j3",
            o(0.0, 0.3, 0.0, 0.5, -0.2, 0.1),
            Vector3::new(0.0, 1.0, 0.2).normalize(),
        )
        .prismatic("j4", o(0.1, 0.1, 0.2, -0.3, 0.0, 0.6), Vector3::z())
        .build()
        .unwrap();
    let body = |m: f64, c: [f64; 3], d: [f64; 3]| {
        let i = Matrix3::new(d[0], 0.01, -0.02, 0.01, d[1], 0.015, -0.02, 0.015, d[2]);
        RigidInertia::new(m, Vector3::from(c), i).unwrap()
    };
    let bodies = [
        body(3.0, [0.1, 0.0, 0.05], [0.2, 0.25, 0.3]),
        body(2.0, [0.0, 0.12, -0.03], [0.15, 0.1, 0.2]),
        body(1.5, [0.05, -0.04, 0.1], [0.1, 0.12, 0.09]),
        body(0.7, [0.02, 0.03, 0.04], [0.05, 0.06, 0.07]),
    ];
    DynamicModel::with_inertias(kin, &bodies).unwrap()
}

fn models() -> Vec<(&'static str, DynamicModel)> {
    vec![
        ("panda", urdf("panda", "base", "fer_link8")),
        ("ur5e", urdf("ur5e", "world", "tool0")),
        (
            "tx90l_on_rail",
            urdf("tx90l_on_rail", "rail_base", "flange"),
        ),
        ("mixed R-P-R-P", mixed_chain()),
    ]
}

fn state(n: usize, seed: f64) -> [Vec<f64>; 4] {
    let f = |k: usize, a: f64, s: f64| a * ((k as f64 + 1.0) * s + seed).sin();
    [
        (0..n).map(|k| f(k, 1.5, 0.9)).collect(),
        (0..n).map(|k| f(k, 2.0, 1.7)).collect(),
        (0..n).map(|k| f(k, 4.0, 2.3)).collect(),
        (0..n).map(|k| f(k, 1.0, 0.4) + 0.2).collect(),
    ]
}

fn weighted(model: &DynamicModel, q: &[f64], qd: &[f64], qdd: &[f64], l: &[f64]) -> f64 {
    let mut ws = Workspace::new(model);
    let mut tau = vec![0.0; model.dof()];
    model.rnea(&mut ws, q, qd, qdd, &mut tau).unwrap();
    tau.iter().zip(l).map(|(t, l)| t * l).sum()
}

#[test]
fn adjoint_gradient_matches_central_differences_and_forward_duals() {
    for (name, model) in models() {
        let n = model.dof();
        let [q, qd, qdd, l] = state(n, 0.3);
        let mut ws = Workspace::new(&model);
        let mut g = vec![vec![0.0; n]; 3];
        let [gq, gqd, gqdd] = &mut g[..] else {
            unreachable!()
        };
        model
            .rnea_adjoint(&mut ws, &q, &qd, &qdd, &l, gq, gqd, gqdd)
            .unwrap();
        let x = [q.clone(), qd.clone(), qdd.clone()];
        let mut wsd = Workspace::<Dual64>::new(&model);
        for block in 0..3 {
            for k in 0..n {
                // Central difference (independent of any derivative code).
                let h = 1e-6;
                let mut xp = x.clone();
                xp[block][k] += h;
                let fp = weighted(&model, &xp[0], &xp[1], &xp[2], &l);
                xp[block][k] -= 2.0 * h;
                let fm = weighted(&model, &xp[0], &xp[1], &xp[2], &l);
                let fd = (fp - fm) / (2.0 * h);
                assert!(
                    (fd - g[block][k]).abs() < 1e-6 * (1.0 + fd.abs()),
                    "{name}: block {block} joint {k}: fd {fd} vs adjoint {}",
                    g[block][k]
                );
                // Forward-mode dual number (exact).
                let seed = |b: usize| -> Vec<Dual64> {
                    (0..n)
                        .map(|i| Dual64::new(x[b][i], if b == block && i == k { 1.0 } else { 0.0 }))
                        .collect()
                };
                let mut tau = vec![Dual64::from(0.0); n];
                model
                    .rnea(&mut wsd, &seed(0), &seed(1), &seed(2), &mut tau)
                    .unwrap();
                let exact: f64 = tau.iter().zip(&l).map(|(t, l)| t.eps * l).sum();
                assert!(
                    (exact - g[block][k]).abs() < 1e-10 * (1.0 + exact.abs()),
                    "{name}: block {block} joint {k}: dual {exact} vs adjoint {}",
                    g[block][k]
                );
            }
        }
    }
}

/// Forward over reverse: the adjoint run on dual numbers seeded along `(q, q̇)_a` gives column
/// `a` of the Hessian of `λᵀτ`; compared with one pass of second-order duals through the RNEA.
#[test]
fn forward_over_reverse_hessian_matches_second_order_duals() {
    for (name, model) in models() {
        let n = model.dof();
        let [q, qd, qdd, l] = state(n, 1.1);
        // Reference: second-order duals over (q, q̇) at fixed q̈.
        let nx = 2 * n;
        let h_ref = match nx {
            8 => reference_hessian::<8>(&model, &q, &qd, &qdd, &l),
            12 => reference_hessian::<12>(&model, &q, &qd, &qdd, &l),
            14 => reference_hessian::<14>(&model, &q, &qd, &qdd, &l),
            _ => unreachable!(),
        };
        // Forward over reverse.
        let mut wsd = Workspace::<Dual64>::new(&model);
        let ld: Vec<Dual64> = l.iter().map(|&x| Dual64::from(x)).collect();
        let mut g = vec![vec![Dual64::from(0.0); n]; 3];
        for a in 0..nx {
            let seed = |x: &[f64], off: usize| -> Vec<Dual64> {
                (0..n)
                    .map(|i| Dual64::new(x[i], if off + i == a { 1.0 } else { 0.0 }))
                    .collect()
            };
            let qdd_d: Vec<Dual64> = qdd.iter().map(|&x| Dual64::from(x)).collect();
            let [gq, gqd, gqdd] = &mut g[..] else {
                unreachable!()
            };
            model
                .rnea_adjoint(
                    &mut wsd,
                    &seed(&q, 0),
                    &seed(&qd, n),
                    &qdd_d,
                    &ld,
                    gq,
                    gqd,
                    gqdd,
                )
                .unwrap();
            for b in 0..nx {
                let got = if b < n { g[0][b].eps } else { g[1][b - n].eps };
                let want = h_ref[b * nx + a];
                assert!(
                    (got - want).abs() < 1e-9 * (1.0 + want.abs()),
                    "{name}: H[{b}][{a}] {got} vs {want}"
                );
            }
            // (q̈, ·) rows: ∂(M(q) λ)/∂x_a, compared with central differences of M(q) λ.
            if a < n {
                let h = 1e-6;
                let mut ws = Workspace::new(&model);
                let (mut mp, mut mm) = (vec![0.0; n], vec![0.0; n]);
                let mut qp = q.clone();
                qp[a] += h;
                model
                    .mass_matrix_product(&mut ws, &qp, &l, &mut mp)
                    .unwrap();
                qp[a] -= 2.0 * h;
                model
                    .mass_matrix_product(&mut ws, &qp, &l, &mut mm)
                    .unwrap();
                for k in 0..n {
                    let fd = (mp[k] - mm[k]) / (2.0 * h);
                    assert!(
                        (fd - g[2][k].eps).abs() < 1e-6 * (1.0 + fd.abs()),
                        "{name}: ∂(Mλ)_{k}/∂q_{a}: fd {fd} vs {}",
                        g[2][k].eps
                    );
                }
            } else {
                for k in 0..n {
                    assert!(
                        g[2][k].eps.abs() < 1e-10,
                        "{name}: M λ does not depend on q̇"
                    );
                }
            }
        }
    }
}

/// Row-major Hessian of `λᵀτ` w.r.t. `(q, q̇)` by one `Dual2SVec64<NX>` pass through the RNEA.
fn reference_hessian<const NX: usize>(
    model: &DynamicModel,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    l: &[f64],
) -> Vec<f64> {
    let n = model.dof();
    let mut ws = Workspace::<Dual2SVec64<NX>>::new(model);
    let qv: Vec<_> = (0..n)
        .map(|i| Dual2SVec64::<NX>::from_re(q[i]).derivative(i))
        .collect();
    let qdv: Vec<_> = (0..n)
        .map(|i| Dual2SVec64::<NX>::from_re(qd[i]).derivative(n + i))
        .collect();
    let qddv: Vec<_> = qdd.iter().map(|&x| Dual2SVec64::<NX>::from_re(x)).collect();
    let mut tau = vec![Dual2SVec64::<NX>::from_re(0.0); n];
    model.rnea(&mut ws, &qv, &qdv, &qddv, &mut tau).unwrap();
    let mut acc = Dual2SVec64::<NX>::from_re(0.0);
    for (t, &li) in tau.iter().zip(l) {
        acc += *t * li;
    }
    let h = acc.v2.0.unwrap();
    (0..NX * NX).map(|k| h[(k / NX, k % NX)]).collect()
}

#[test]
fn adjoint_rejects_wrong_lengths() {
    let model = mixed_chain();
    let mut ws = Workspace::new(&model);
    let v = vec![0.0; 4];
    let mut g = vec![vec![0.0; 4]; 2];
    let mut short = vec![0.0; 3];
    let [a, b] = &mut g[..] else { unreachable!() };
    let e = model
        .rnea_adjoint(&mut ws, &v, &v, &v, &v, a, b, &mut short)
        .unwrap_err();
    assert!(e.to_string().contains("gqdd"), "{e}");
}

/// One forward pass and several sweeps equal one `rnea_adjoint` call per weight vector.
#[test]
fn adjoint_rows_equal_single_calls() {
    for (name, model) in models() {
        let n = model.dof();
        let [q, qd, qdd, _] = state(n, 0.7);
        let weights: Vec<f64> = (0..n * n).map(|k| ((k as f64) * 0.37).sin()).collect();
        let mut ws = Workspace::new(&model);
        let mut rows = vec![vec![0.0; n * n]; 3];
        let [gq, gqd, gqdd] = &mut rows[..] else {
            unreachable!()
        };
        model
            .rnea_adjoint_rows(&mut ws, &q, &qd, &qdd, &weights, gq, gqd, gqdd)
            .unwrap();
        for r in 0..n {
            let mut g = vec![vec![0.0; n]; 3];
            let [a, b, c] = &mut g[..] else {
                unreachable!()
            };
            model
                .rnea_adjoint(
                    &mut ws,
                    &q,
                    &qd,
                    &qdd,
                    &weights[r * n..(r + 1) * n],
                    a,
                    b,
                    c,
                )
                .unwrap();
            for blk in 0..3 {
                for k in 0..n {
                    assert_eq!(
                        rows[blk][r * n + k],
                        g[blk][k],
                        "{name}: row {r} block {blk}"
                    );
                }
            }
        }
        let [gq, gqd, gqdd] = &mut rows[..] else {
            unreachable!()
        };
        let e = model
            .rnea_adjoint_rows(&mut ws, &q, &qd, &qdd, &weights[..n + 1], gq, gqd, gqdd)
            .unwrap_err();
        assert!(e.to_string().contains("weights"), "{e}");
    }
}
