//! Usability review: non-finite joint inputs, non-orthonormal IK targets, URDF parse errors
//! naming the file, and the URDF joint-limit convention.

mod common;

use bahn_kinematics::*;
use common::load;
use nalgebra::{Matrix3, Rotation3, Vector3};
use num_dual::Dual64;

fn no_panic<R>(what: &str, f: impl FnOnce() -> R + std::panic::UnwindSafe) -> R {
    match std::panic::catch_unwind(f) {
        Ok(r) => r,
        Err(_) => panic!("{what} panicked"),
    }
}

fn non_finite(e: &KinematicsError) -> (&'static str, usize) {
    match e {
        KinematicsError::NonFiniteInput { what, index, .. } => (what, *index),
        other => panic!("expected NonFiniteInput, got {other:?}"),
    }
}

#[test]
fn forward_kinematics_rejects_nan_q() {
    let m = load("ur5e.urdf", "tool0");
    let mut ws = Workspace::<f64>::new(&m);
    let e = m.forward_kinematics(&mut ws, &[f64::NAN; 6]).unwrap_err();
    assert_eq!(non_finite(&e), ("q", 0));
    assert_eq!(e.to_string(), "q[0] = NaN is not finite");
    let mut q = [0.1; 6];
    q[4] = f64::NEG_INFINITY;
    let e = m.forward_kinematics(&mut ws, &q).unwrap_err();
    assert_eq!(non_finite(&e), ("q", 4));
    assert!(e.to_string().contains("-inf"), "{e}");
    let e = m.tip_pose(&q).unwrap_err();
    assert_eq!(non_finite(&e), ("q", 4));
    // Valid input is unchanged.
    m.forward_kinematics(&mut ws, &[0.1; 6]).unwrap();
    assert!(ws.jacobian().iter().all(|x| x.is_finite()));
}

#[test]
fn motion_rejects_non_finite_derivatives_by_name() {
    let m = load("panda.urdf", "fer_link8");
    let mut ws = Workspace::<f64>::new(&m);
    let q = [0.1, -0.3, 0.2, -1.8, 0.3, 1.5, 0.4];
    let ok = [0.2; 7];
    let names = ["q", "q_dot", "q_ddot", "q_dddot", "q_ddddot"];
    for (k, name) in names.iter().enumerate() {
        let mut bad = ok;
        bad[6 - k] = f64::NAN;
        let mut derivs: Vec<&[f64]> = vec![&q, &ok, &ok, &ok, &ok];
        derivs[k] = &bad;
        let e = m.motion(&mut ws, &derivs).unwrap_err();
        assert_eq!(non_finite(&e), (*name, 6 - k), "{e}");
    }
}

#[test]
fn dual_number_kinematics_checks_the_real_part() {
    let m = load("panda.urdf", "fer_link8");
    let mut ws = Workspace::<Dual64>::new(&m);
    let mut q: Vec<Dual64> = [0.1, -0.3, 0.2, -1.8, 0.3, 1.5, 0.4]
        .iter()
        .map(|&x| Dual64::from(x))
        .collect();
    q[2] = Dual64::new(f64::INFINITY, 1.0);
    let e = m.forward_kinematics(&mut ws, &q).unwrap_err();
    assert_eq!(non_finite(&e), ("q", 2));
    assert!(e.to_string().contains("inf"), "{e}");
    q[2] = Dual64::new(0.2, 1.0);
    m.forward_kinematics(&mut ws, &q).unwrap();
}

#[test]
fn model_level_functions_reject_non_finite_q() {
    let m = load("panda.urdf", "fer_link8");
    let mut ws = Workspace::<f64>::new(&m);
    let mut q = [0.1, -0.3, 0.2, -1.8, 0.3, 1.5, 0.4];
    q[1] = f64::NAN;
    let e = m.manipulability(&mut ws, &Task::Pose, &q).unwrap_err();
    assert_eq!(non_finite(&e), ("q", 1));
    let e = m
        .manipulability_gradient(&mut ws, &Task::Position, &q)
        .unwrap_err();
    assert_eq!(non_finite(&e), ("q", 1));
    let e = m
        .nullspace_basis(&mut ws, &Task::Pose, &NullspaceBasis::CrossProduct, &q)
        .unwrap_err();
    assert_eq!(non_finite(&e), ("q", 1));
}

#[test]
fn tip_position_hessian_rejects_non_finite_weights() {
    let m = load("panda.urdf", "fer_link8");
    let mut ws = Workspace::<f64>::new(&m);
    m.forward_kinematics(&mut ws, &[0.1, -0.3, 0.2, -1.8, 0.3, 1.5, 0.4])
        .unwrap();
    let mut h = [0.0; 49];
    let e = ws
        .tip_position_hessian(&Vector3::new(1.0, f64::NAN, 0.0), &mut h)
        .unwrap_err();
    assert_eq!(non_finite(&e), ("w", 1));
}

fn panda_target() -> (KinematicModel, Pose<f64>, [f64; 7]) {
    let m = load("panda.urdf", "fer_link8");
    let q = [0.1, -0.3, 0.2, -1.8, 0.3, 1.5, 0.4];
    let target = m.tip_pose(&q).unwrap();
    (m, target, q)
}

#[test]
fn ik_rejects_a_scaled_rotation() {
    let (m, mut target, q) = panda_target();
    target.rotation *= 2.0;
    let q0 = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
    let settings = IkSettings {
        max_starts: 3,
        ..Default::default()
    };
    for task in [
        Task::Pose,
        Task::PlanarPose,
        Task::PositionAxis {
            tool_axis: Vector3::z(),
        },
    ] {
        let e = m
            .inverse_kinematics(&task, &target, &q0, &settings)
            .unwrap_err();
        match &e {
            KinematicsError::InvalidArgument { what, reason } => {
                assert_eq!(*what, "desired rotation");
                // ‖4I − I‖_F = 3√3
                assert!(reason.contains("5.196"), "{e}");
            }
            other => panic!("{task:?}: {other:?}"),
        }
    }
    // Position tasks ignore the rotation.
    let r = m
        .inverse_kinematics(&Task::Position, &target, &q, &settings)
        .unwrap();
    assert!(r.converged);
}

#[test]
fn ik_rejects_a_reflection_and_accepts_small_rounding() {
    let (m, target, q) = panda_target();
    let mut mirrored = target;
    mirrored
        .rotation
        .set_column(2, &(-target.rotation.column(2)));
    let e = m
        .inverse_kinematics(&Task::Pose, &mirrored, &q, &IkSettings::default())
        .unwrap_err();
    assert!(e.to_string().contains("det R = -0.9999"), "{e}");
    // A rotation rounded to 7 decimals is accepted (‖RᵀR − I‖ ≈ 1e-7).
    let mut rounded = target;
    rounded.rotation = rounded.rotation.map(|x| (x * 1e7).round() / 1e7);
    let dev = (rounded.rotation.transpose() * rounded.rotation - Matrix3::identity()).norm();
    assert!(dev < ROTATION_TOLERANCE && dev > 0.0, "{dev}");
    m.inverse_kinematics(&Task::Pose, &rounded, &q, &IkSettings::default())
        .unwrap();
}

#[test]
fn spherical_wrist_ik_rejects_a_non_rotation() {
    let m = load("tx90l.urdf", "tool0");
    let mut target = m.tip_pose(&[0.1, 0.2, 0.3, 0.4, 0.5, 0.6]).unwrap();
    assert!(m.spherical_wrist_ik(&target).is_ok());
    target.rotation = Rotation3::from_euler_angles(0.1, 0.2, 0.3).into_inner() * 1.5;
    let e = m.spherical_wrist_ik(&target).unwrap_err();
    assert!(
        matches!(
            &e,
            KinematicsError::InvalidArgument {
                what: "desired rotation",
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn urdf_parse_error_names_the_file() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml");
    let e = no_panic("from_urdf_file", || {
        KinematicModel::from_urdf_file(path, "a", "b")
    })
    .unwrap_err();
    assert!(
        matches!(&e, KinematicsError::UrdfParse { origin, .. } if origin.contains(path)),
        "{e:?}"
    );
    assert!(e.to_string().contains(path), "{e}");
    let e = KinematicModel::from_urdf_str("not xml", "a", "b").unwrap_err();
    assert!(
        e.to_string().starts_with("URDF string could not be parsed"),
        "{e}"
    );
}

fn one_joint(robot_attrs: &str, joint_type: &str, limit: &str) -> JointLimits {
    let urdf = format!(
        r#"<robot name="r" {robot_attrs}><link name="a"/><link name="b"/>
        <joint name="j" type="{joint_type}"><parent link="a"/><child link="b"/>
        <axis xyz="0 0 1"/>{limit}</joint></robot>"#
    );
    KinematicModel::from_urdf_str(&urdf, "a", "b")
        .unwrap()
        .joints()[0]
        .limits
}

#[test]
fn urdf_limit_convention() {
    let inf = f64::INFINITY;
    // Missing or all-zero <limit>: unlimited.
    for limit in [
        "",
        r#"<limit lower="0" upper="0" velocity="0" effort="0"/>"#,
    ] {
        for t in ["revolute", "prismatic", "continuous"] {
            assert_eq!(
                one_joint("", t, limit),
                JointLimits::unlimited(),
                "{t} {limit}"
            );
        }
    }
    // lower = upper = 0 with a velocity or effort: the spec's [0, 0] range.
    let l = one_joint("", "revolute", r#"<limit effort="30" velocity="1"/>"#);
    assert_eq!(
        (l.lower, l.upper, l.velocity, l.effort),
        (0.0, 0.0, 1.0, 30.0)
    );
    // A zero effort next to a velocity is a zero effort limit (unactuated joint).
    let l = one_joint(
        "",
        "revolute",
        r#"<limit lower="-1" upper="1" velocity="2" effort="0"/>"#,
    );
    assert_eq!(
        (l.lower, l.upper, l.velocity, l.effort),
        (-1.0, 1.0, 2.0, 0.0)
    );
    // Continuous joints have no position limits.
    let l = one_joint(
        "",
        "continuous",
        r#"<limit lower="-1" upper="1" velocity="2" effort="3"/>"#,
    );
    assert_eq!(
        (l.lower, l.upper, l.velocity, l.effort),
        (-inf, inf, 2.0, 3.0)
    );
    // URDF 1.2: omitted attributes mean no limit.
    let l = one_joint(r#"version="1.2""#, "revolute", r#"<limit velocity="2"/>"#);
    assert_eq!(
        (l.lower, l.upper, l.velocity, l.effort),
        (-inf, inf, 2.0, inf)
    );
}

#[test]
fn robots_limits_are_read_literally() {
    // None of the shipped robots relies on the all-zero rule.
    for (file, tip) in [
        ("panda.urdf", "fer_link8"),
        ("ur5e.urdf", "tool0"),
        ("iiwa14.urdf", "iiwa_link_ee"),
        ("tx90l.urdf", "tool0"),
        ("furuta.urdf", "pendulum"),
    ] {
        let m = load(file, tip);
        for j in m.joints() {
            let l = &j.limits;
            assert!(
                l.velocity.is_finite() && l.effort.is_finite(),
                "{file} {}",
                j.name
            );
        }
    }
    let furuta = load("furuta.urdf", "pendulum");
    assert_eq!(furuta.joints().last().unwrap().limits.effort, 0.0);
}

#[test]
fn clamp_rejects_a_wrong_length_and_non_finite_q() {
    let m = load("ur5e.urdf", "tool0");
    // too short: an error, not a partial clamp (the old signature clamped the first entries)
    let mut short = [10.0; 5];
    let e = no_panic("clamp", move || m.clamp(&mut short).map(|_| short))
        .expect_err("a 5-vector for 6 joints");
    assert!(
        matches!(
            e,
            KinematicsError::DimensionMismatch {
                what: "q",
                expected: 6,
                got: 5
            }
        ),
        "{e:?}"
    );
    let m = load("ur5e.urdf", "tool0");
    let mut q = [0.1; 6];
    q[2] = f64::NAN;
    let e = m.clamp(&mut q).unwrap_err();
    assert_eq!(non_finite(&e), ("q", 2));
    assert!(q[2].is_nan() && q[0] == 0.1, "left unchanged: {q:?}");
    let mut q = [100.0; 6];
    m.clamp(&mut q).unwrap();
    assert_eq!(q.to_vec(), m.upper_limits());
}
