//! Review: the iterative IK must not report success when the orientation (or tool axis) is
//! turned by π — the orientation error (3.5.6) `u sin ϑ` vanishes there — and it rejects
//! non-finite input instead of running on it.

mod common;

use bahn_kinematics::*;
use common::*;
use nalgebra::{Isometry3, Vector3};

/// Rotation angle between two rotation matrices (from sine and cosine: exact near 0 and π).
fn angle_between(a: &nalgebra::Matrix3<f64>, b: &nalgebra::Matrix3<f64>) -> f64 {
    let c = ((a.transpose() * b).trace() - 1.0) / 2.0;
    orientation_error(a, b).norm().atan2(c)
}

#[test]
fn pose_ik_does_not_converge_onto_a_half_turn() {
    let m = load("panda.urdf", "fer_link8");
    let q_true = [0.1, -0.3, 0.2, -1.8, 0.3, 1.5, -1.0];
    let target = m.tip_pose(&q_true).unwrap();
    // Joint 7 turned by π: same tip position, orientation off by π about the flange axis.
    let mut q0 = q_true;
    q0[6] += std::f64::consts::PI;
    let p0 = m.tip_pose(&q0).unwrap();
    assert!((p0.position - target.position).amax() < 1e-12);
    assert!((angle_between(&p0.rotation, &target.rotation) - std::f64::consts::PI).abs() < 1e-9);

    // One start: it cannot get away from the half turn, so it must not claim success.
    let one = IkSettings {
        max_starts: 1,
        ..Default::default()
    };
    let r = m
        .inverse_kinematics(&Task::Pose, &target, &q0, &one)
        .unwrap();
    let p = m.tip_pose(&r.q).unwrap();
    let ang = angle_between(&p.rotation, &target.rotation);
    eprintln!(
        "one start: converged = {}, error = {:e}, true angle = {ang:e}",
        r.converged, r.error
    );
    assert!(
        !r.converged || ang < 1e-8,
        "converged with an orientation {ang} rad off"
    );
    assert!(
        r.converged || r.error > 1.0,
        "reported error {:e} hides the half turn",
        r.error
    );

    // Multiple starts find the real solution.
    let r = m
        .inverse_kinematics(&Task::Pose, &target, &q0, &IkSettings::default())
        .unwrap();
    let p = m.tip_pose(&r.q).unwrap();
    let ang = angle_between(&p.rotation, &target.rotation);
    assert!(r.converged, "{r:?}");
    assert!(
        ang < 1e-8 && (p.position - target.position).amax() < 1e-8,
        "angle {ang:e}"
    );
}

#[test]
fn pose_ik_escapes_from_near_a_half_turn() {
    let m = load("panda.urdf", "fer_link8");
    let q_true = [0.1, -0.3, 0.2, -1.8, 0.3, 1.5, -1.0];
    let target = m.tip_pose(&q_true).unwrap();
    let mut q0 = q_true;
    q0[6] += std::f64::consts::PI - 1e-3;
    let one = IkSettings {
        max_starts: 1,
        ..Default::default()
    };
    let r = m
        .inverse_kinematics(&Task::Pose, &target, &q0, &one)
        .unwrap();
    let p = m.tip_pose(&r.q).unwrap();
    let ang = angle_between(&p.rotation, &target.rotation);
    eprintln!(
        "near half turn: converged = {}, iterations = {}, angle = {ang:e}",
        r.converged, r.iterations
    );
    assert!(r.converged && ang < 1e-8, "{r:?}, angle {ang:e}");
}

#[test]
fn tool_axis_ik_does_not_converge_onto_the_reversed_axis() {
    // Tip at the intersection of both joint axes: the tip position never changes, joint 2
    // turns the tool axis z.
    let m = ChainBuilder::new("wrist")
        .revolute("j1", Isometry3::identity(), Vector3::z())
        .revolute("j2", Isometry3::identity(), Vector3::x())
        .build()
        .unwrap();
    let task = Task::PositionAxis {
        tool_axis: Vector3::z(),
    };
    let target = m.tip_pose(&[0.3, 0.2]).unwrap();
    let q0 = [0.3, 0.2 + std::f64::consts::PI];
    let one = IkSettings {
        max_starts: 1,
        ..Default::default()
    };
    let r = m.inverse_kinematics(&task, &target, &q0, &one).unwrap();
    let a = m.tip_pose(&r.q).unwrap().rotation * Vector3::z();
    let ad = target.rotation * Vector3::z();
    let ang = a.angle(&ad);
    eprintln!(
        "tool axis: converged = {}, error = {:e}, angle = {ang:e}",
        r.converged, r.error
    );
    assert!(
        !r.converged || ang < 1e-8,
        "converged with the tool axis {ang} rad off"
    );
    let r = m
        .inverse_kinematics(&task, &target, &q0, &IkSettings::default())
        .unwrap();
    let a = m.tip_pose(&r.q).unwrap().rotation * Vector3::z();
    assert!(r.converged && a.angle(&ad) < 1e-8, "{r:?}");
}

#[test]
fn ik_rejects_non_finite_input() {
    let m = load("panda.urdf", "fer_link8");
    let q = [0.1, -0.3, 0.2, -1.8, 0.3, 1.5, -1.0];
    let mut target = m.tip_pose(&q).unwrap();
    target.position.y = f64::NAN;
    let e = m
        .inverse_kinematics(&Task::Pose, &target, &q, &IkSettings::default())
        .unwrap_err();
    assert!(e.to_string().contains("NaN"), "{e}");
    let target = m.tip_pose(&q).unwrap();
    let mut q0 = q;
    q0[3] = f64::INFINITY;
    let e = m
        .inverse_kinematics(&Task::Pose, &target, &q0, &IkSettings::default())
        .unwrap_err();
    assert!(e.to_string().contains("inf"), "{e}");
}

#[test]
fn spherical_wrist_ik_rejects_non_finite_pose() {
    let m = load("tx90l.urdf", "tool0");
    let mut target = m.tip_pose(&[0.1, 0.2, 0.3, 0.4, 0.5, 0.6]).unwrap();
    target.rotation[(0, 1)] = f64::NAN;
    let r = m.spherical_wrist_ik(&target);
    assert!(
        matches!(r, Err(KinematicsError::InvalidArgument { .. })),
        "{r:?}"
    );
}
