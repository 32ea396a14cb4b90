//! Exact derivatives against finite differences: J vs FK (in q), J̇, J̈, J⃛ and the tip twist
//! derivatives vs central differences in time along smooth joint trajectories; J vs num-dual.

mod common;

use bahn_kinematics::{KinematicModel, Workspace};
use common::*;
use nalgebra::{Matrix3, Vector3};
use num_dual::Dual64;

fn robots() -> Vec<(&'static str, KinematicModel)> {
    vec![
        ("panda", load("panda.urdf", "fer_link8")),
        ("ur5e", load("ur5e.urdf", "tool0")),
        ("iiwa14", load("iiwa14.urdf", "iiwa_link_ee")),
        ("tx90l_on_rail", load("tx90l_on_rail.urdf", "tool0")),
        ("scara4", load("scara4.urdf", "ee")),
        ("furuta", load("furuta.urdf", "pendulum_tip")),
    ]
}

/// Angular-velocity vector of dR/dx Rᵀ (the axial vector of a skew matrix).
fn axial(w: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        w[(2, 1)] - w[(1, 2)],
        w[(0, 2)] - w[(2, 0)],
        w[(1, 0)] - w[(0, 1)],
    ) * 0.5
}

#[test]
fn jacobian_matches_central_differences_of_fk() {
    let mut rng = Rng(11);
    let h = 1e-6;
    for (name, m) in robots() {
        let mut ws = Workspace::new(&m);
        let mut worst = 0.0f64;
        for _ in 0..20 {
            let q: Vec<f64> = (0..m.dof()).map(|_| rng.uniform(-2.0, 2.0)).collect();
            m.forward_kinematics(&mut ws, &q).unwrap();
            let jac = ws.jacobian().clone();
            let r0 = ws.tip_pose().rotation;
            for j in 0..m.dof() {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[j] += h;
                qm[j] -= h;
                let pp = m.tip_pose(&qp).unwrap();
                let pm = m.tip_pose(&qm).unwrap();
                let dv = (pp.position - pm.position) / (2.0 * h);
                let dw = axial(&((pp.rotation - pm.rotation) / (2.0 * h) * r0.transpose()));
                for i in 0..3 {
                    worst = worst.max((jac[(i, j)] - dw[i]).abs());
                    worst = worst.max((jac[(i + 3, j)] - dv[i]).abs());
                }
            }
        }
        eprintln!("{name}: |J - FD| = {worst:.2e}");
        assert!(worst < 1e-8, "{name}: {worst:e}");
    }
}

#[test]
fn jacobian_matches_dual_numbers() {
    let mut rng = Rng(5);
    for (name, m) in robots() {
        let mut ws = Workspace::<Dual64>::new(&m);
        let mut wsf = Workspace::<f64>::new(&m);
        let q: Vec<f64> = (0..m.dof()).map(|_| rng.uniform(-2.0, 2.0)).collect();
        m.forward_kinematics(&mut wsf, &q).unwrap();
        for j in 0..m.dof() {
            let qd: Vec<Dual64> = q
                .iter()
                .enumerate()
                .map(|(i, &x)| Dual64::new(x, if i == j { 1.0 } else { 0.0 }))
                .collect();
            m.forward_kinematics(&mut ws, &qd).unwrap();
            let p = ws.tip_pose().position;
            for i in 0..3 {
                let d = p[i].eps - wsf.jacobian()[(i + 3, j)];
                assert!(d.abs() < 1e-13, "{name} joint {j}: {d:e}");
                assert!((p[i].re - wsf.tip_pose().position[i]).abs() < 1e-15);
            }
        }
    }
}

/// Central difference in time of a quantity computed at order `k - 1`, compared with the
/// analytic order-`k` value.
#[test]
fn jacobian_time_derivatives_match_finite_differences() {
    let mut rng = Rng(23);
    let h = 1e-5;
    for (name, m) in robots() {
        let n = m.dof();
        let mut ws = Workspace::new(&m);
        let mut worst = [0.0f64; 4];
        for _ in 0..5 {
            let tr = Traj::random(n, &mut rng);
            let t = rng.uniform(0.0, 3.0);
            for k in 1..=3 {
                let at = |t: f64, ws: &mut Workspace<f64>, order: usize| {
                    let d = tr.upto(order, t);
                    let refs: Vec<&[f64]> = d.iter().map(|v| v.as_slice()).collect();
                    m.motion(ws, &refs).unwrap();
                };
                at(t + h, &mut ws, k - 1);
                let jp = ws.jacobian_derivative(k - 1).unwrap().clone();
                at(t - h, &mut ws, k - 1);
                let jm = ws.jacobian_derivative(k - 1).unwrap().clone();
                at(t, &mut ws, k);
                let ja = ws.jacobian_derivative(k).unwrap().clone();
                let fd = (jp - jm) / (2.0 * h);
                let scale = 1.0 + ja.amax();
                worst[k] = worst[k].max((ja - fd).amax() / scale);
            }
        }
        eprintln!(
            "{name}: rel |J^(k) - FD| for k = 1..3: {:.1e} {:.1e} {:.1e}",
            worst[1], worst[2], worst[3]
        );
        for k in 1..=3 {
            assert!(worst[k] < 1e-7, "{name} k={k}: {:e}", worst[k]);
        }
    }
}

#[test]
fn tip_twist_derivatives_match_finite_differences() {
    let mut rng = Rng(99);
    let h = 1e-5;
    for (name, m) in robots() {
        let n = m.dof();
        let mut ws = Workspace::new(&m);
        let mut worst = [0.0f64; 5];
        for _ in 0..5 {
            let tr = Traj::random(n, &mut rng);
            let t = rng.uniform(0.0, 3.0);
            let eval = |t: f64, ws: &mut Workspace<f64>, order: usize| {
                let d = tr.upto(order, t);
                let refs: Vec<&[f64]> = d.iter().map(|v| v.as_slice()).collect();
                m.motion(ws, &refs).unwrap();
            };
            // V = J q̇ and v = d/dt of the FK position; ω from d/dt of R.
            eval(t, &mut ws, 1);
            let v0 = ws.tip_twist().unwrap();
            let jq = ws.jacobian() * nalgebra::DVector::from_vec(tr.d(1, t));
            worst[0] = worst[0].max((v0 - jq).amax());
            eval(t + h, &mut ws, 0);
            let (pp, rp) = (ws.tip_pose().position, ws.tip_pose().rotation);
            eval(t - h, &mut ws, 0);
            let (pm, rm) = (ws.tip_pose().position, ws.tip_pose().rotation);
            eval(t, &mut ws, 0);
            let r0 = ws.tip_pose().rotation;
            let w = axial(&((rp - rm) / (2.0 * h) * r0.transpose()));
            let v = (pp - pm) / (2.0 * h);
            let fd0 = nalgebra::Vector6::new(w.x, w.y, w.z, v.x, v.y, v.z);
            worst[0] = worst[0].max((v0 - fd0).amax() / (1.0 + v0.amax()));
            for k in 1..=3 {
                eval(t + h, &mut ws, k);
                let a = ws.tip_twist_derivative(k - 1).unwrap();
                eval(t - h, &mut ws, k);
                let b = ws.tip_twist_derivative(k - 1).unwrap();
                eval(t, &mut ws, k + 1);
                let an = ws.tip_twist_derivative(k).unwrap();
                let fd = (a - b) / (2.0 * h);
                worst[k] = worst[k].max((an - fd).amax() / (1.0 + an.amax()));
            }
        }
        eprintln!(
            "{name}: rel |V^(k) - FD| k = 0..3: {:.1e} {:.1e} {:.1e} {:.1e}",
            worst[0], worst[1], worst[2], worst[3]
        );
        for k in 0..=3 {
            assert!(worst[k] < 1e-7, "{name} k={k}: {:e}", worst[k]);
        }
    }
}

#[test]
fn frames_follow_the_chain() {
    // Every frame pose equals the tip pose of a model cut at that link.
    let m = load("ur5e.urdf", "tool0");
    let root = root_link("ur5e.urdf");
    let mut ws = Workspace::new(&m);
    let q = [0.1, -0.7, 1.2, 0.3, -0.4, 0.9];
    m.forward_kinematics(&mut ws, &q).unwrap();
    for (fi, f) in m.frames().iter().enumerate() {
        if f.body == 0 {
            continue;
        }
        let cut = KinematicModel::from_urdf_file(robot_path("ur5e.urdf"), &root, &f.name).unwrap();
        let pc = cut.tip_pose(&q[..cut.dof()]).unwrap();
        let pf = m.frame_pose(&ws, fi).unwrap();
        assert!((pc.position - pf.position).amax() < 1e-14, "{}", f.name);
        assert!((pc.rotation - pf.rotation).amax() < 1e-14, "{}", f.name);
    }
    let tip = m.frame_pose(&ws, m.frame_index("tool0").unwrap()).unwrap();
    assert!((tip.position - ws.tip_pose().position).amax() < 1e-15);
}

#[test]
fn scara4_matches_closed_form() {
    // r_E = Σ l_i (cos θ_i, sin θ_i), θ_i = q_1 + … + q_i (thesis Example 3.x).
    let m = load("scara4.urdf", "ee");
    let l = [0.3, 0.3, 0.3, 0.15];
    let q = [-0.5, 1.0, 1.2, 1.1];
    let p = m.tip_pose(&q).unwrap().position;
    let (mut x, mut y, mut th) = (0.0, 0.0, 0.0);
    for i in 0..4 {
        th += q[i];
        x += l[i] * f64::cos(th);
        y += l[i] * f64::sin(th);
    }
    assert!((p.x - x).abs() < 1e-15 && (p.y - y).abs() < 1e-15 && p.z.abs() < 1e-15);
    // The benchmark spec quotes EE (0.34656, 0.34775) for q0.
    assert!((p.x - 0.34656).abs() < 1e-5 && (p.y - 0.34775).abs() < 1e-5);
}

#[test]
fn furuta_geometry() {
    let m = load("furuta.urdf", "pendulum_tip");
    // q2 = 0 upright: tip at (L1, 0, L2); q2 = π hanging: (L1, 0, −L2).
    let p = m.tip_pose(&[0.0, 0.0]).unwrap().position;
    assert!((p - Vector3::new(0.2, 0.0, 0.3)).amax() < 1e-15);
    let p = m
        .tip_pose(&[std::f64::consts::FRAC_PI_2, std::f64::consts::PI])
        .unwrap()
        .position;
    assert!((p - Vector3::new(0.0, 0.2, -0.3)).amax() < 1e-14);
    assert_eq!(m.joints()[0].dynamics.damping, 0.005);
    assert_eq!(m.joints()[1].limits.velocity, 40.0);
}

#[test]
fn manipulability_gradient_matches_dual_numbers() {
    // The whole manipulability computation runs on Dual64: its ε-part along e_k must equal the
    // analytic gradient component.
    use bahn_kinematics::Task;
    let m = load("panda.urdf", "fer_link8");
    let mut ws = Workspace::<f64>::new(&m);
    let mut wsd = Workspace::<Dual64>::new(&m);
    let q = [0.3, -0.5, 0.4, -1.9, 0.2, 1.4, -0.3];
    let (w, g) = m.manipulability_gradient(&mut ws, &Task::Pose, &q).unwrap();
    for k in 0..7 {
        let qd: Vec<Dual64> = (0..7)
            .map(|i| Dual64::new(q[i], if i == k { 1.0 } else { 0.0 }))
            .collect();
        let wd = m.manipulability(&mut wsd, &Task::Pose, &qd).unwrap();
        assert!((wd.re - w).abs() < 1e-15);
        assert!(
            (wd.eps - g[k]).abs() < 1e-12 * (1.0 + g.amax()),
            "{k}: {} vs {}",
            wd.eps,
            g[k]
        );
    }
}

#[test]
fn jacobian_derivative_runs_on_dual_numbers() {
    // J̇ is linear in q̇: with q̇ = e_k it is ∂J/∂q_k, which dual numbers give directly.
    let m = load("ur5e.urdf", "tool0");
    let mut ws = Workspace::<f64>::new(&m);
    let mut wsd = Workspace::<Dual64>::new(&m);
    let q = [0.2, -1.1, 1.4, -0.3, 0.7, 0.1];
    for k in 0..6 {
        let mut e = [0.0; 6];
        e[k] = 1.0;
        m.motion(&mut ws, &[&q, &e]).unwrap();
        let qd: Vec<Dual64> = (0..6).map(|i| Dual64::new(q[i], e[i])).collect();
        m.forward_kinematics(&mut wsd, &qd).unwrap();
        let jd = ws.jacobian_derivative(1).unwrap();
        for r in 0..6 {
            for c in 0..6 {
                let d = wsd.jacobian()[(r, c)].eps - jd[(r, c)];
                assert!(d.abs() < 1e-13, "k={k} ({r},{c}): {d:e}");
            }
        }
    }
}

/// The tip-position Hessian `J_ω,lo × J_v,hi` against central differences of the Jacobian's
/// linear rows (independent of the formula), on robots with revolute and prismatic joints.
#[test]
fn tip_position_hessian_matches_central_differences_of_the_jacobian() {
    let mut rng = Rng(23);
    let h = 1e-6;
    for (name, m) in robots() {
        let n = m.dof();
        let mut ws = Workspace::new(&m);
        let mut wsp = Workspace::new(&m);
        let mut hess = vec![0.0; n * n];
        for _ in 0..10 {
            let q: Vec<f64> = (0..n).map(|_| rng.uniform(-2.0, 2.0)).collect();
            let w = Vector3::new(
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
            );
            m.forward_kinematics(&mut ws, &q).unwrap();
            ws.tip_position_hessian(&w, &mut hess).unwrap();
            for b in 0..n {
                let mut qp = q.clone();
                qp[b] += h;
                m.forward_kinematics(&mut wsp, &qp).unwrap();
                let jp = wsp.jacobian().clone();
                qp[b] -= 2.0 * h;
                m.forward_kinematics(&mut wsp, &qp).unwrap();
                let jm = wsp.jacobian().clone();
                for a in 0..n {
                    let fd: f64 = (0..3)
                        .map(|k| w[k] * (jp[(3 + k, a)] - jm[(3 + k, a)]) / (2.0 * h))
                        .sum();
                    assert!(
                        (fd - hess[a * n + b]).abs() < 1e-6 * (1.0 + fd.abs()),
                        "{name}: H[{a}][{b}] {} vs fd {fd}",
                        hess[a * n + b]
                    );
                }
            }
        }
        assert!(
            ws.tip_position_hessian(&Vector3::x(), &mut vec![0.0; n])
                .is_err()
                || n == 1
        );
    }
}
