//! Structural properties of the dynamics, on the UR5e and the Panda at seeded random states:
//! RNEA = M q̈ + bias, M symmetric positive definite, Ṁ − 2C skew-symmetric (Ṁ by central
//! differences), C q̇ = bias − g, forward dynamics inverts RNEA, exact (num-dual) derivatives of
//! RNEA against finite differences, payload folding, energy conservation in simulation.

use bahn_dynamics::simulate::{Integrator, SimulationSettings, ZeroTorque, simulate};
use bahn_dynamics::{DynamicModel, InertiaCheck, RigidInertia, Workspace};
use bahn_kinematics::KinematicModel;
use nalgebra::{DMatrix, Matrix3, Vector3};
use num_dual::Dual64;

fn robot(name: &str) -> DynamicModel {
    let (root, tip) = match name {
        "ur5e" => ("world", "tool0"),
        "panda" => ("base", "fer_link8"),
        _ => unreachable!(),
    };
    let path = format!("{}/../../robots/{name}.urdf", env!("CARGO_MANIFEST_DIR"));
    let kin = KinematicModel::from_urdf_file(path, root, tip).unwrap();
    DynamicModel::with_check(kin, InertiaCheck::SemiDefinite).unwrap()
}

/// A small deterministic generator (xorshift64*), so every run checks the same states.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * x
    }
    fn vec(&mut self, n: usize, a: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(-a, a)).collect()
    }
}

fn mass(model: &DynamicModel, q: &[f64]) -> DMatrix<f64> {
    let mut ws = Workspace::new(model);
    model.mass_matrix(&mut ws, q).unwrap().clone()
}

#[test]
fn rnea_is_mass_matrix_times_acceleration_plus_bias_and_m_is_spd() {
    let mut rng = Rng(0x5eed_0001);
    for name in ["ur5e", "panda"] {
        let model = robot(name);
        let n = model.dof();
        let mut ws = Workspace::new(&model);
        for _ in 0..50 {
            let (q, qd, qdd) = (rng.vec(n, 3.0), rng.vec(n, 2.0), rng.vec(n, 5.0));
            let mut tau = vec![0.0; n];
            let mut bias = vec![0.0; n];
            model.rnea(&mut ws, &q, &qd, &qdd, &mut tau).unwrap();
            model.bias_torques(&mut ws, &q, &qd, &mut bias).unwrap();
            let m = mass(&model, &q);
            let mut worst = 0.0f64;
            for i in 0..n {
                let mq: f64 = (0..n).map(|j| m[(i, j)] * qdd[j]).sum();
                worst = worst.max((mq + bias[i] - tau[i]).abs() / (1.0 + tau[i].abs()));
            }
            assert!(worst < 1e-12, "{name}: RNEA vs M q̈ + bias {worst:e}");
            assert!((&m - m.transpose()).abs().max() < 1e-14 * m.abs().max());
            let eig = m.clone().symmetric_eigenvalues();
            assert!(
                eig.iter().all(|&l| l > 0.0),
                "{name}: M not positive definite: {eig}"
            );
            // Forward dynamics inverts RNEA.
            let mut back = vec![0.0; n];
            model
                .forward_dynamics(&mut ws, &q, &qd, &tau, &mut back)
                .unwrap();
            for i in 0..n {
                assert!(
                    (back[i] - qdd[i]).abs() < 1e-8 * (1.0 + qdd[i].abs()),
                    "{name}: forward dynamics {i}"
                );
            }
        }
    }
}

#[test]
fn coriolis_matrix_is_consistent_and_mdot_minus_2c_is_skew() {
    let mut rng = Rng(0x5eed_0002);
    for name in ["ur5e", "panda"] {
        let model = robot(name);
        let n = model.dof();
        let mut ws = Workspace::new(&model);
        for _ in 0..10 {
            let (q, qd) = (rng.vec(n, 3.0), rng.vec(n, 2.0));
            let c = model.coriolis_matrix(&q, &qd).unwrap();
            // C q̇ = bias − gravity.
            let (mut bias, mut g) = (vec![0.0; n], vec![0.0; n]);
            model.bias_torques(&mut ws, &q, &qd, &mut bias).unwrap();
            model.gravity_torques(&mut ws, &q, &mut g).unwrap();
            for i in 0..n {
                let cq: f64 = (0..n).map(|j| c[(i, j)] * qd[j]).sum();
                assert!(
                    (cq - (bias[i] - g[i])).abs() < 1e-10 * (1.0 + bias[i].abs()),
                    "{name}: C q̇ row {i}"
                );
            }
            // Ṁ along q̇ by central differences.
            let h = 1e-6;
            let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
            let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - h * b).collect();
            let mdot = (mass(&model, &qp) - mass(&model, &qm)) / (2.0 * h);
            let n_mat = &mdot - &c * 2.0;
            let skew = (&n_mat + n_mat.transpose()).abs().max();
            assert!(
                skew < 1e-7 * (1.0 + mdot.abs().max()),
                "{name}: Ṁ − 2C not skew ({skew:e})"
            );
        }
    }
}

#[test]
fn dual_number_derivatives_of_rnea_match_finite_differences() {
    let mut rng = Rng(0x5eed_0003);
    let model = robot("panda");
    let n = model.dof();
    let mut ws_dual = Workspace::<Dual64>::new(&model);
    let mut ws = Workspace::new(&model);
    let (q, qd, qdd) = (rng.vec(n, 2.0), rng.vec(n, 1.5), rng.vec(n, 3.0));
    for k in 0..n {
        // ∂τ/∂q_k exactly.
        let qk: Vec<Dual64> = (0..n)
            .map(|i| {
                if i == k {
                    Dual64::new(q[i], 1.0)
                } else {
                    Dual64::from(q[i])
                }
            })
            .collect();
        let qdk: Vec<Dual64> = qd.iter().map(|&x| Dual64::from(x)).collect();
        let qddk: Vec<Dual64> = qdd.iter().map(|&x| Dual64::from(x)).collect();
        let mut tau = vec![Dual64::from(0.0); n];
        model
            .rnea(&mut ws_dual, &qk, &qdk, &qddk, &mut tau)
            .unwrap();
        let h = 1e-6;
        let (mut tp, mut tm) = (vec![0.0; n], vec![0.0; n]);
        let mut qp = q.clone();
        qp[k] += h;
        model.rnea(&mut ws, &qp, &qd, &qdd, &mut tp).unwrap();
        qp[k] -= 2.0 * h;
        model.rnea(&mut ws, &qp, &qd, &qdd, &mut tm).unwrap();
        let mut plain = vec![0.0; n];
        model.rnea(&mut ws, &q, &qd, &qdd, &mut plain).unwrap();
        for i in 0..n {
            let fd = (tp[i] - tm[i]) / (2.0 * h);
            assert!(
                (fd - tau[i].eps).abs() < 1e-6 * (1.0 + fd.abs()),
                "∂τ{i}/∂q{k}: fd {fd} vs {}",
                tau[i].eps
            );
            assert!(
                (tau[i].re - plain[i]).abs() < 1e-12,
                "the real part is the plain RNEA"
            );
        }
    }
}

#[test]
fn payload_equals_heavier_last_link_and_can_be_changed() {
    let mut model = robot("ur5e");
    let n = model.dof();
    let q = [0.3, -1.0, 1.2, -0.4, 0.9, 0.2];
    let mut ws = Workspace::new(&model);
    let mut g0 = vec![0.0; n];
    model.gravity_torques(&mut ws, &q, &mut g0).unwrap();
    let payload = RigidInertia::new(
        3.0,
        Vector3::new(0.0, 0.0, 0.1),
        Matrix3::from_diagonal_element(0.01),
    )
    .unwrap();
    model.set_payload(Some(payload));
    let mut g1 = vec![0.0; n];
    model.gravity_torques(&mut ws, &q, &mut g1).unwrap();
    // Independent check: the payload's gravity torque is Jᵀ_com (−m g) at its centre of mass,
    // with the COM Jacobian by central differences of the COM position (tip pose · com).
    let com_world = |q: &[f64]| -> Vector3<f64> {
        let pose = model.kinematics().tip_pose(q).unwrap().to_isometry();
        (pose * nalgebra::Point3::from(payload.com())).coords
    };
    let h = 1e-6;
    for i in 0..n {
        let (mut qp, mut qm) = (q, q);
        qp[i] += h;
        qm[i] -= h;
        let dc = (com_world(&qp) - com_world(&qm)) / (2.0 * h);
        let expected = -dc.dot(&(model.gravity() * payload.mass()));
        assert!(
            (g1[i] - g0[i] - expected).abs() < 1e-6,
            "joint {i}: {} vs {expected}",
            g1[i] - g0[i]
        );
    }
    model.set_payload(None);
    let mut g2 = vec![0.0; n];
    model.gravity_torques(&mut ws, &q, &mut g2).unwrap();
    assert_eq!(g0, g2);
}

#[test]
fn free_motion_conserves_energy() {
    let mut rng = Rng(0x5eed_0004);
    for name in ["ur5e", "panda"] {
        let model = robot(name);
        let n = model.dof();
        let (q0, qd0) = (rng.vec(n, 1.5), rng.vec(n, 1.0));
        let settings = SimulationSettings {
            duration: 2.0,
            integrator: Integrator::DormandPrince {
                relative: 1e-11,
                absolute: 1e-12,
                max_steps: 2_000_000,
            },
            drives: None,
        };
        let traj = simulate(&model, &q0, &qd0, &mut ZeroTorque, &settings).unwrap();
        let mut ws = Workspace::new(&model);
        let energy = |ws: &mut Workspace<f64>, q: &[f64], qd: &[f64]| {
            model.kinetic_energy(ws, q, qd).unwrap() + model.potential_energy(ws, q).unwrap()
        };
        let e0 = energy(&mut ws, &q0, &qd0);
        let kinetic0 = model.kinetic_energy(&mut ws, &q0, &qd0).unwrap();
        let mut worst = 0.0f64;
        for k in 0..traj.times().len() {
            let e = energy(&mut ws, traj.positions(k), traj.velocities(k));
            worst = worst.max((e - e0).abs());
        }
        // Relative to the energy exchanged (the kinetic energy scale), not to an arbitrary
        // potential-energy datum.
        let scale = kinetic0.max(1.0);
        eprintln!(
            "{name}: {} steps, worst energy drift {:.2e} J (scale {scale:.2} J)",
            traj.times().len(),
            worst
        );
        assert!(worst / scale < 1e-6, "{name}: energy drift {worst:e} J");
        assert!((traj.times().last().unwrap() - 2.0).abs() < 1e-12);
    }
}

#[test]
fn rk4_converges_with_fourth_order() {
    // A double pendulum (two 1 kg links of 0.5 m swinging about y): smooth, slow dynamics, so
    // the asymptotic error regime is reached at moderate steps.
    let kin = bahn_kinematics::ChainBuilder::new("double pendulum")
        .revolute("j1", nalgebra::Isometry3::identity(), Vector3::y())
        .revolute(
            "j2",
            nalgebra::Isometry3::translation(0.5, 0.0, 0.0),
            Vector3::y(),
        )
        .build()
        .unwrap();
    let link = RigidInertia::new(
        1.0,
        Vector3::new(0.25, 0.0, 0.0),
        Matrix3::from_diagonal(&Vector3::new(1e-4, 0.021, 0.021)),
    )
    .unwrap();
    let model = DynamicModel::with_inertias(kin, &[link, link]).unwrap();
    let (q0, qd0) = ([0.3, -0.5], [0.0, 1.0]);
    let final_q = |integrator: Integrator| {
        let s = SimulationSettings {
            duration: 1.0,
            integrator,
            drives: None,
        };
        simulate(&model, &q0, &qd0, &mut ZeroTorque, &s)
            .unwrap()
            .final_positions()
            .to_vec()
    };
    let reference = final_q(Integrator::DormandPrince {
        relative: 1e-13,
        absolute: 1e-14,
        max_steps: 1_000_000,
    });
    let err = |step: f64| {
        let x = final_q(Integrator::Rk4 { step });
        x.iter()
            .zip(&reference)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
    };
    let (e1, e2) = (err(1e-2), err(5e-3));
    let order = (e1 / e2).log2();
    assert!(
        order > 3.8 && order < 4.2,
        "observed order {order} ({e1:e}, {e2:e})"
    );
}

#[test]
fn bad_input_is_reported() {
    let model = robot("ur5e");
    let mut ws = Workspace::new(&model);
    let mut tau = vec![0.0; 6];
    assert!(
        model
            .rnea(&mut ws, &[0.0; 5], &[0.0; 6], &[0.0; 6], &mut tau)
            .is_err()
    );
    let panda = robot("panda");
    let mut wrong = Workspace::new(&panda);
    assert!(
        model
            .rnea(&mut wrong, &[0.0; 6], &[0.0; 6], &[0.0; 6], &mut tau)
            .is_err()
    );
    // Strict checking names the Panda link that breaks the triangle inequality.
    let path = format!("{}/../../robots/panda.urdf", env!("CARGO_MANIFEST_DIR"));
    let err = DynamicModel::from_urdf_file(path, "base", "fer_link8").unwrap_err();
    assert!(err.to_string().contains("fer_link4"), "{err}");
    assert!(RigidInertia::new(0.0, Vector3::zeros(), Matrix3::identity()).is_err());
    assert!(RigidInertia::new(1.0, Vector3::zeros(), -Matrix3::identity()).is_err());
    let mut asym = Matrix3::identity();
    asym[(0, 1)] = 0.1;
    assert!(RigidInertia::new(1.0, Vector3::zeros(), asym).is_err());
    assert!(RigidInertia::new(1.0, Vector3::new(f64::NAN, 0.0, 0.0), Matrix3::identity()).is_err());
}

#[test]
fn articulated_body_algorithm_agrees_with_cholesky_forward_dynamics() {
    use bahn_dynamics::AbaWorkspace;
    let mut rng = Rng(0x5eed_0005);
    for name in ["ur5e", "panda"] {
        let model = robot(name);
        let n = model.dof();
        let mut ws = Workspace::new(&model);
        let mut aba = AbaWorkspace::new(&model);
        for _ in 0..20 {
            let (q, qd, tau) = (rng.vec(n, 3.0), rng.vec(n, 2.0), rng.vec(n, 20.0));
            let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
            model
                .forward_dynamics(&mut ws, &q, &qd, &tau, &mut a)
                .unwrap();
            model
                .forward_dynamics_aba(&mut aba, &q, &qd, &tau, &mut b)
                .unwrap();
            for i in 0..n {
                assert!(
                    (a[i] - b[i]).abs() < 1e-8 * (1.0 + a[i].abs()),
                    "{name} joint {i}: {} vs {}",
                    a[i],
                    b[i]
                );
            }
        }
    }
}

/// Smooth Coulomb friction stays finite (value and exact derivatives) at speeds far beyond
/// the smoothing width, where num-dual's tanh = sinh/cosh alone would overflow to NaN.
#[test]
fn smooth_friction_is_finite_at_high_speed() {
    use bahn_dynamics::{Friction, FrictionMode};
    use num_dual::Dual2_64;
    let f = Friction {
        viscous: 0.5,
        coulomb: 0.3,
        static_friction: 0.3,
        smoothing: 0.01,
        ..Default::default()
    };
    for v in [-50.0, -7.2, 7.2, 50.0, 1e3] {
        let x = Dual2_64::from_re(v).derivative();
        let t = f.torque(x, FrictionMode::Smooth);
        assert!(
            t.re.is_finite() && t.v1.is_finite() && t.v2.is_finite(),
            "{v}: {t:?}"
        );
        // Far from zero: viscous slope only, Coulomb level saturated.
        assert!((t.v1 - 0.5).abs() < 1e-12 && t.v2.abs() < 1e-12);
        assert!((t.re - (0.5 * v + 0.3 * v.signum())).abs() < 1e-12);
    }
    // Near zero the smooth sign still has its slope 1/ε.
    let t = f.torque(Dual2_64::from_re(0.0).derivative(), FrictionMode::Smooth);
    assert!((t.v1 - (0.5 + 0.3 / 0.01)).abs() < 1e-9);
}
