//! Inverse kinematics: closed-form round trips, iterative success rates, velocity-level
//! schemes, JSD algorithmic singularities (thesis Example 3.13).

mod common;

use bahn_kinematics::velocity::*;
use bahn_kinematics::*;
use common::*;
use nalgebra::{DMatrix, DVector};

#[test]
fn planar_3r_both_branches_round_trip() {
    let l = [0.5, 0.4, 0.2];
    let m = ChainBuilder::new("3r")
        .revolute_dh("j1", l[0], 0.0, 0.0, 0.0)
        .revolute_dh("j2", l[1], 0.0, 0.0, 0.0)
        .revolute_dh("j3", l[2], 0.0, 0.0, 0.0)
        .build()
        .unwrap();
    let mut rng = Rng(2);
    let mut n = 0;
    for _ in 0..1000 {
        let q: Vec<f64> = (0..3).map(|_| rng.uniform(-3.0, 3.0)).collect();
        let p = m.tip_pose(&q).unwrap();
        let phi = p.rotation[(1, 0)].atan2(p.rotation[(0, 0)]);
        let sols = match planar_3r_ik(l, p.position.x, p.position.y, phi) {
            Ok(s) => s,
            Err(_) => continue, // boundary round-off
        };
        n += 1;
        for s in sols {
            let ps = m.tip_pose(&s).unwrap();
            assert!((ps.position - p.position).amax() < 1e-12);
            assert!((ps.rotation - p.rotation).amax() < 1e-12);
        }
        // The two branches differ unless at the boundary.
        assert!((sols[0][1] + sols[1][1]).abs() < 1e-9 || (sols[0][1] - sols[1][1]).abs() > 0.0);
    }
    assert!(n > 990);
    assert!(matches!(
        planar_3r_ik(l, 2.0, 0.0, 0.0),
        Err(KinematicsError::Unreachable { .. })
    ));
}

fn success_rate(file: &str, tip: &str, trials: usize) -> f64 {
    let m = load(file, tip);
    let mut rng = Rng(77);
    let lo = m.lower_limits();
    let hi = m.upper_limits();
    let settings = IkSettings::default();
    let mut ok = 0;
    let mut worst_iters = 0;
    for _ in 0..trials {
        let q: Vec<f64> = (0..m.dof()).map(|i| rng.uniform(lo[i], hi[i])).collect();
        let target = m.tip_pose(&q).unwrap();
        let q0: Vec<f64> = (0..m.dof()).map(|i| 0.5 * (lo[i] + hi[i])).collect();
        let r = m
            .inverse_kinematics(&Task::Pose, &target, &q0, &settings)
            .unwrap();
        if r.converged {
            ok += 1;
            let p = m.tip_pose(&r.q).unwrap();
            assert!((p.position - target.position).amax() < 1e-9);
            assert!((p.rotation - target.rotation).amax() < 1e-9);
            assert!(
                r.q.iter()
                    .enumerate()
                    .all(|(i, x)| *x >= lo[i] && *x <= hi[i])
            );
        }
        worst_iters = worst_iters.max(r.iterations);
    }
    let rate = ok as f64 / trials as f64;
    eprintln!(
        "{file}: IK success rate {ok}/{trials} = {:.1} %, worst iterations {worst_iters}",
        100.0 * rate
    );
    rate
}

#[test]
fn iterative_ik_success_rate_ur5e() {
    // Measured (seeded): 1000/1000.
    assert!(success_rate("ur5e.urdf", "tool0", 1000) >= 0.999);
}

#[test]
fn iterative_ik_success_rate_panda() {
    // Measured (seeded): 999/1000.
    assert!(success_rate("panda.urdf", "fer_link8", 1000) >= 0.995);
}

#[test]
fn velocity_level_schemes_track_the_task() {
    let m = load("panda.urdf", "fer_link8");
    let mut ws = Workspace::<f64>::new(&m);
    let mut rng = Rng(31);
    for _ in 0..10 {
        let q: Vec<f64> = (0..7).map(|_| rng.uniform(-1.2, 1.2)).collect();
        let mut q = q;
        q[3] = -1.5;
        m.forward_kinematics(&mut ws, &q).unwrap();
        let j = Task::Pose.jacobian(&ws.tip_pose(), ws.jacobian());
        let v = DVector::from_fn(6, |_, _| rng.uniform(-1.0, 1.0));
        let check = |qd: &DVector<f64>, tol: f64| {
            assert!((&j * qd - &v).amax() < tol, "{:e}", (&j * qd - &v).amax())
        };
        let pinv = pseudo_inverse(&j, &v).unwrap();
        check(&pinv, 1e-12);
        let wts = DVector::from_fn(7, |i, _| 1.0 + i as f64);
        let wp = weighted_pseudo_inverse(&j, &wts, &v).unwrap();
        check(&wp, 1e-12);
        // Weighted norm is minimal: adding a nullspace vector increases it.
        let a = m
            .nullspace_basis(&mut ws, &Task::Pose, &NullspaceBasis::CrossProduct, &q)
            .unwrap();
        let wn = |x: &DVector<f64>| {
            x.iter()
                .zip(wts.iter())
                .map(|(a, b)| a * a * b)
                .sum::<f64>()
        };
        for s in [-1e-3, 1e-3] {
            assert!(wn(&(&wp + a.column(0) * s)) > wn(&wp));
        }
        // DLS tends to the minimum-norm solution as α → 0, with residual O(α).
        let dls = damped_least_squares(&j, &v, 1e-8).unwrap();
        check(&dls, 1e-5);
        assert!((&dls - &pinv).amax() < 1e-4, "{:e}", (&dls - &pinv).amax());
        let dls_big = damped_least_squares(&j, &v, 1e-2).unwrap();
        assert!((&j * &dls_big - &v).norm() > (&j * &dls - &v).norm());
        // Projected gradient: tracks the task and climbs H (first-order).
        let (_, g) = joint_limit_index(&q, &m.lower_limits(), &m.upper_limits()).unwrap();
        let pg = projected_gradient(&j, &v, &g, 1.0).unwrap();
        check(&pg, 1e-11);
        assert!(g.dot(&(&pg - &pinv)) >= -1e-12);
        // Reduced gradient and JSD.
        let rg = reduced_gradient(&j, &v, &[2], &g, 1.0).unwrap();
        check(&rg, 1e-11);
        let js = jsd(&j, &v, &[2], &DVector::from_element(1, 0.3)).unwrap();
        check(&js, 1e-11);
        assert_eq!(js[2], 0.3);
        // Extended Jacobian: the extra row fixes q̇_3 + q̇_5 = 0.1.
        let mut grow = DMatrix::zeros(1, 7);
        grow[(0, 2)] = 1.0;
        grow[(0, 4)] = 1.0;
        let ej = extended_jacobian(&j, &v, &grow, &DVector::from_element(1, 0.1)).unwrap();
        check(&ej, 1e-11);
        assert!((ej[2] + ej[4] - 0.1).abs() < 1e-12);
        // CLIK with zero error reduces to the pseudo-inverse.
        let cl = clik(&j, &v, &DVector::zeros(6), 10.0).unwrap();
        assert!((cl - &pinv).amax() < 1e-14);
    }
}

#[test]
fn clik_integration_converges_to_the_path() {
    // Start off the path; CLIK with gain K pulls the EE onto it.
    let m = load("scara4.urdf", "ee");
    let mut ws = Workspace::<f64>::new(&m);
    let mut q = DVector::from_vec(vec![-0.5, 1.0, 1.2, 1.1]);
    let target = m.tip_pose(&[-0.4, 0.9, 1.1, 1.0]).unwrap();
    let dt = 1e-3;
    for _ in 0..3000 {
        m.forward_kinematics(&mut ws, q.as_slice()).unwrap();
        let j = Task::PlanarPosition.jacobian(&ws.tip_pose(), ws.jacobian());
        let e = Task::PlanarPosition.error(&ws.tip_pose(), &target);
        let qd = clik(&j, &DVector::zeros(2), &e, 5.0).unwrap();
        q += qd * dt;
    }
    let e = Task::PlanarPosition.error(&m.tip_pose(q.as_slice()).unwrap(), &target);
    assert!(e.amax() < 1e-5, "{e}");
}

#[test]
fn example_3_13_jsd_algorithmic_singularities() {
    // SCARA4, planar pose task (x, y, φ), r = 1. Column i of J is (1, −(y_E − y_i), x_E − x_i)
    // (rows ω_z, v_x, v_y reordered), so det J_nr = 0 exactly when the three non-redundant joint
    // positions are collinear.
    let m = load("scara4.urdf", "ee");
    let mut ws = Workspace::<f64>::new(&m);
    // (a) q3 = 0: joints 2, 3, 4 are collinear, so q_r = q1 (J_nr = columns 2, 3, 4) is the
    // singular choice. (The extracted thesis text of Example 3.13 attributes the configuration
    // to "q3 = 0" but names q_r = q1 and q4 as the regular choices; that set is what (b) gives.)
    let q = [0.4, 0.8, 0.0, -0.6];
    m.forward_kinematics(&mut ws, &q).unwrap();
    let j = Task::PlanarPose.jacobian(&ws.tip_pose(), ws.jacobian());
    assert_eq!(
        jsd_regular_sets(&j, 1e-9).unwrap(),
        vec![vec![1], vec![2], vec![3]]
    );
    // (b) Folded: l1 = l2 = l3, q2 = q3 = 2π/3 puts joint 4 over joint 1; then columns 1 and 4
    // coincide and only q_r = q1 or q_r = q4 leave a regular J_nr (the thesis' statement).
    let third = 2.0 * std::f64::consts::FRAC_PI_3;
    let q = [0.4, third, third, -0.6];
    m.forward_kinematics(&mut ws, &q).unwrap();
    let j = Task::PlanarPose.jacobian(&ws.tip_pose(), ws.jacobian());
    assert_eq!(jsd_regular_sets(&j, 1e-9).unwrap(), vec![vec![0], vec![3]]);
    // JSD with q_r = q2 there reports the singularity with its smallest singular value.
    let e = jsd(&j, &DVector::zeros(3), &[1], &DVector::zeros(1)).unwrap_err();
    match e {
        KinematicsError::Singular {
            what, sigma_min, ..
        } => {
            assert_eq!(what, "J_nr");
            assert!(sigma_min < 1e-12);
        }
        other => panic!("{other}"),
    }
    // Away from q3 = 0 every choice is regular.
    m.forward_kinematics(&mut ws, &[0.4, 0.8, 0.5, -0.6])
        .unwrap();
    let j = Task::PlanarPose.jacobian(&ws.tip_pose(), ws.jacobian());
    assert_eq!(jsd_regular_sets(&j, 1e-9).unwrap().len(), 4);
}

#[test]
fn singular_jacobian_is_an_error_with_sigma_min() {
    let m = load("scara4.urdf", "ee");
    let mut ws = Workspace::<f64>::new(&m);
    m.forward_kinematics(&mut ws, &[0.0, 0.0, 0.0, 0.0])
        .unwrap(); // stretched
    let j = Task::PlanarPosition.jacobian(&ws.tip_pose(), ws.jacobian());
    let e = pseudo_inverse(&j, &DVector::from_vec(vec![1.0, 0.0])).unwrap_err();
    assert!(matches!(e, KinematicsError::Singular { .. }), "{e}");
    assert!(e.to_string().contains("smallest singular value"));
}

#[test]
fn position_and_tool_axis_task_on_the_rail_robot() {
    // Thesis Example 5.2: TX90L on a linear rail, 5-DOF task (position + tool axis, free
    // rotation about the tool axis), 2 redundant DOF.
    let m = load("tx90l_on_rail.urdf", "tool0");
    let task = Task::PositionAxis {
        tool_axis: nalgebra::Vector3::z(),
    };
    let lo = m.lower_limits();
    let hi = m.upper_limits();
    let mut rng = Rng(41);
    let mut ok = 0;
    for _ in 0..200 {
        let q: Vec<f64> = (0..7).map(|i| rng.uniform(lo[i], hi[i])).collect();
        let target = m.tip_pose(&q).unwrap();
        let q0: Vec<f64> = (0..7).map(|i| 0.5 * (lo[i] + hi[i])).collect();
        let r = m
            .inverse_kinematics(&task, &target, &q0, &IkSettings::default())
            .unwrap();
        if r.converged {
            ok += 1;
            let p = m.tip_pose(&r.q).unwrap();
            assert!((p.position - target.position).amax() < 1e-9);
            // The tool axis matches; the rotation about it is free.
            assert!((p.rotation.column(2) - target.rotation.column(2)).amax() < 1e-9);
        }
    }
    eprintln!("tx90l_on_rail position + tool axis: {ok}/200");
    assert!(ok >= 199);
}

#[test]
fn joint_limit_index_gradient_matches_finite_differences() {
    let m = load("panda.urdf", "fer_link8");
    let (lo, hi) = (m.lower_limits(), m.upper_limits());
    let mut rng = Rng(50);
    let q: Vec<f64> = (0..7).map(|i| rng.uniform(lo[i], hi[i])).collect();
    let (_, g) = joint_limit_index(&q, &lo, &hi).unwrap();
    let h = 1e-6;
    for k in 0..7 {
        let mut qp = q.clone();
        qp[k] += h;
        let mut qm = q.clone();
        qm[k] -= h;
        let fd = (joint_limit_index(&qp, &lo, &hi).unwrap().0
            - joint_limit_index(&qm, &lo, &hi).unwrap().0)
            / (2.0 * h);
        assert!((fd - g[k]).abs() < 1e-8, "{k}: {fd} vs {}", g[k]);
    }
}
