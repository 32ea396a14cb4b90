//! Review tests: RNEA, CRBA and ABA agree on a chain with prismatic joints on tilted axes
//! under gravity in a skew direction; gravity torques are the gradient of the potential energy
//! and the kinetic energy obeys the power balance.

use bahn_dynamics::{AbaWorkspace, DynamicModel, RigidInertia, Workspace};
use bahn_kinematics::ChainBuilder;
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

/// P – R – P – R with tilted axes and full inertias, under gravity in a skew direction.
fn mixed_chain() -> DynamicModel {
    let o = |x: f64, y: f64, z: f64, r: f64, p: f64, w: f64| {
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(r, p, w),
        )
    };
    let kin = ChainBuilder::new("mixed")
        .prismatic(
            "j1",
            o(0.1, -0.2, 0.3, 0.3, -0.1, 0.2),
            Vector3::new(0.3, -0.2, 1.0).normalize(),
        )
        .revolute(
            "j2",
            o(0.2, 0.0, 0.1, 0.0, 0.4, 0.0),
            Vector3::new(1.0, 0.3, 0.0).normalize(),
        )
        .prismatic(
            "j3",
            o(0.0, 0.3, 0.0, 0.5, -0.2, 0.1),
            Vector3::new(0.0, -1.0, 0.2).normalize(),
        )
        .revolute("j4", o(0.1, 0.1, 0.2, -0.3, 0.0, 0.6), -Vector3::z())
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
    let mut model = DynamicModel::with_inertias(kin, &bodies).unwrap();
    model.set_gravity(Vector3::new(2.0, -3.0, -8.5)).unwrap();
    model
}

fn state(n: usize, seed: f64) -> [Vec<f64>; 3] {
    let f = |k: usize, a: f64, s: f64| a * ((k as f64 + 1.0) * s + seed).sin();
    [
        (0..n).map(|k| f(k, 1.2, 0.9)).collect(),
        (0..n).map(|k| f(k, 2.0, 1.7)).collect(),
        (0..n).map(|k| f(k, 4.0, 2.3)).collect(),
    ]
}

#[test]
fn review_rnea_crba_aba_agree_with_prismatic_joints_and_tilted_gravity() {
    let model = mixed_chain();
    let n = model.dof();
    let mut ws = Workspace::new(&model);
    let mut aba = AbaWorkspace::new(&model);
    for s in 0..10 {
        let [q, qd, qdd] = state(n, 0.37 * s as f64);
        let (mut tau, mut bias) = (vec![0.0; n], vec![0.0; n]);
        model.rnea(&mut ws, &q, &qd, &qdd, &mut tau).unwrap();
        model.bias_torques(&mut ws, &q, &qd, &mut bias).unwrap();
        let m = model.mass_matrix(&mut ws, &q).unwrap().clone();
        for i in 0..n {
            let mq: f64 = (0..n).map(|j| m[(i, j)] * qdd[j]).sum();
            assert!((mq + bias[i] - tau[i]).abs() < 1e-12 * (1.0 + tau[i].abs()));
        }
        let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
        model
            .forward_dynamics(&mut ws, &q, &qd, &tau, &mut a)
            .unwrap();
        model
            .forward_dynamics_aba(&mut aba, &q, &qd, &tau, &mut b)
            .unwrap();
        for i in 0..n {
            assert!(
                (a[i] - qdd[i]).abs() < 1e-9 * (1.0 + qdd[i].abs()),
                "crba {i}"
            );
            assert!(
                (b[i] - qdd[i]).abs() < 1e-9 * (1.0 + qdd[i].abs()),
                "aba {i}: {} vs {}",
                b[i],
                qdd[i]
            );
        }
    }
}

/// The gravity torques are the gradient of the potential energy, and the kinetic energy
/// changes at the rate of the power of the non-gravitational torques: independent checks of
/// the gravity and velocity terms (central differences).
#[test]
fn review_gravity_is_potential_gradient_and_power_balance_holds() {
    let model = mixed_chain();
    let n = model.dof();
    let mut ws = Workspace::new(&model);
    let [q, qd, qdd] = state(n, 0.8);
    let mut g = vec![0.0; n];
    model.gravity_torques(&mut ws, &q, &mut g).unwrap();
    let h = 1e-6;
    for k in 0..n {
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[k] += h;
        qm[k] -= h;
        let fd = (model.potential_energy(&mut ws, &qp).unwrap()
            - model.potential_energy(&mut ws, &qm).unwrap())
            / (2.0 * h);
        assert!(
            (fd - g[k]).abs() < 1e-7 * (1.0 + g[k].abs()),
            "joint {k}: {fd} vs {}",
            g[k]
        );
    }
    // d/dt T = q̇ᵀ (τ − g) along q(t) = q + t q̇ + t²/2 q̈.
    let mut tau = vec![0.0; n];
    model.rnea(&mut ws, &q, &qd, &qdd, &mut tau).unwrap();
    let power: f64 = (0..n).map(|i| qd[i] * (tau[i] - g[i])).sum();
    let at = |t: f64, ws: &mut Workspace<f64>| {
        let qt: Vec<f64> = (0..n)
            .map(|i| q[i] + t * qd[i] + 0.5 * t * t * qdd[i])
            .collect();
        let vt: Vec<f64> = (0..n).map(|i| qd[i] + t * qdd[i]).collect();
        model.kinetic_energy(ws, &qt, &vt).unwrap()
    };
    let fd = (at(h, &mut ws) - at(-h, &mut ws)) / (2.0 * h);
    assert!(
        (fd - power).abs() < 1e-6 * (1.0 + power.abs()),
        "{fd} vs {power}"
    );
}

/// The adjoint RNEA gradient under skew gravity on the P-R-P-R chain against central
/// differences of `λᵀτ`.
#[test]
fn review_adjoint_gradient_under_skew_gravity_matches_central_differences() {
    let model = mixed_chain();
    let n = model.dof();
    let mut ws = Workspace::new(&model);
    let [q, qd, qdd] = state(n, 1.3);
    let lambda: Vec<f64> = (0..n).map(|i| 0.3 + 0.7 * (i as f64 * 1.9).cos()).collect();
    let (mut gq, mut gqd, mut gqdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    model
        .rnea_adjoint(
            &mut ws, &q, &qd, &qdd, &lambda, &mut gq, &mut gqd, &mut gqdd,
        )
        .unwrap();
    let f = |q: &[f64], qd: &[f64], qdd: &[f64], ws: &mut Workspace<f64>| {
        let mut tau = vec![0.0; n];
        model.rnea(ws, q, qd, qdd, &mut tau).unwrap();
        tau.iter().zip(&lambda).map(|(t, l)| t * l).sum::<f64>()
    };
    let h = 1e-6;
    for k in 0..n {
        for (which, grad) in [(0, &gq), (1, &gqd), (2, &gqdd)] {
            let mut x = [q.clone(), qd.clone(), qdd.clone()];
            x[which][k] += h;
            let fp = f(&x[0], &x[1], &x[2], &mut ws);
            x[which][k] -= 2.0 * h;
            let fm = f(&x[0], &x[1], &x[2], &mut ws);
            let fd = (fp - fm) / (2.0 * h);
            assert!(
                (fd - grad[k]).abs() < 1e-6 * (1.0 + fd.abs()),
                "argument {which} joint {k}: {fd} vs {}",
                grad[k]
            );
        }
    }
}
