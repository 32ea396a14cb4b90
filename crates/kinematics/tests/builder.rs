//! The builder API (DH, modified DH, generic transforms) against the URDF descriptions of the
//! same robots.

mod common;

use bahn_kinematics::{ChainBuilder, KinematicsError, Workspace};
use common::*;
use nalgebra::{Isometry3, Matrix3, Vector3};
use std::f64::consts::FRAC_PI_2;

#[test]
fn panda_modified_dh_matches_urdf() {
    // Franka's published modified-DH (Craig) parameters; the URDF is built from them.
    let dh = ChainBuilder::new("panda-mdh")
        .revolute_mdh("j1", 0.0, 0.0, 0.333, 0.0)
        .revolute_mdh("j2", 0.0, -FRAC_PI_2, 0.0, 0.0)
        .revolute_mdh("j3", 0.0, FRAC_PI_2, 0.316, 0.0)
        .revolute_mdh("j4", 0.0825, FRAC_PI_2, 0.0, 0.0)
        .revolute_mdh("j5", -0.0825, -FRAC_PI_2, 0.384, 0.0)
        .revolute_mdh("j6", 0.0, FRAC_PI_2, 0.0, 0.0)
        .revolute_mdh("j7", 0.088, FRAC_PI_2, 0.0, 0.0)
        .tip(Isometry3::translation(0.0, 0.0, 0.107))
        .build()
        .unwrap();
    let urdf = load("panda.urdf", "fer_link8");
    let mut rng = Rng(4);
    for _ in 0..50 {
        let q: Vec<f64> = (0..7).map(|_| rng.uniform(-2.5, 2.5)).collect();
        let a = dh.tip_pose(&q).unwrap();
        let b = urdf.tip_pose(&q).unwrap();
        assert!((a.position - b.position).amax() < 1e-12);
        assert!((a.rotation - b.rotation).amax() < 1e-12);
    }
}

#[test]
fn ur5e_standard_dh_matches_urdf() {
    // Universal Robots' published DH parameters of the UR5e. The DH base frame is the URDF
    // `base_link` turned by π about z (ROS convention), tool0 is the DH flange frame.
    let a = [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0];
    let d = [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996];
    let alpha = [FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, -FRAC_PI_2, 0.0];
    let mut b = ChainBuilder::new("ur5e-dh");
    for i in 0..6 {
        b = b.revolute_dh(&format!("j{}", i + 1), a[i], alpha[i], d[i], 0.0);
    }
    let dh = b.build().unwrap();
    let urdf = load("ur5e.urdf", "tool0");
    let rz = Matrix3::new(-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0);
    let mut rng = Rng(6);
    for _ in 0..50 {
        let q: Vec<f64> = (0..6).map(|_| rng.uniform(-3.0, 3.0)).collect();
        let pd = dh.tip_pose(&q).unwrap();
        let pu = urdf.tip_pose(&q).unwrap();
        assert!(
            (rz * pd.position - pu.position).amax() < 1e-9,
            "{} vs {}",
            rz * pd.position,
            pu.position
        );
        assert!((rz * pd.rotation - pu.rotation).amax() < 1e-9);
    }
}

#[test]
fn prismatic_dh_and_generic_joints() {
    // Cartesian x–y gantry with a revolute wrist from generic transforms, vs closed form.
    let m = ChainBuilder::new("gantry")
        .prismatic("x", Isometry3::identity(), Vector3::x())
        .prismatic("y", Isometry3::translation(0.0, 0.0, 0.1), Vector3::y())
        .revolute("c", Isometry3::identity(), Vector3::z())
        .tip(Isometry3::translation(0.2, 0.0, 0.0))
        .build()
        .unwrap();
    let p = m.tip_pose(&[0.3, -0.4, FRAC_PI_2]).unwrap().position;
    assert!((p - Vector3::new(0.3, -0.2, 0.1)).amax() < 1e-15);
    // Prismatic DH: d = q + d0 along z.
    let m = ChainBuilder::new("lift")
        .prismatic_dh("z", 0.5, 0.0, 0.0, 0.1)
        .build()
        .unwrap();
    let mut ws = Workspace::<f64>::new(&m);
    m.forward_kinematics(&mut ws, &[0.2]).unwrap();
    assert!((ws.tip_pose().position - Vector3::new(0.5, 0.0, 0.3)).amax() < 1e-15);
    assert_eq!(ws.jacobian()[(5, 0)], 1.0);
}

#[test]
fn builder_errors_name_the_joint() {
    let e = ChainBuilder::new("r")
        .revolute("good", Isometry3::identity(), Vector3::z())
        .revolute(
            "bad",
            Isometry3::translation(f64::NAN, 0.0, 0.0),
            Vector3::z(),
        )
        .build()
        .unwrap_err();
    assert!(
        matches!(&e, KinematicsError::NonFinite { element, .. } if element.contains("bad")),
        "{e}"
    );
    let e = ChainBuilder::new("r")
        .revolute("j", Isometry3::identity(), Vector3::z())
        .limits(1.0, -1.0, 1.0, 1.0)
        .build()
        .unwrap_err();
    assert!(matches!(e, KinematicsError::InvalidLimits { .. }));
    let e = ChainBuilder::new("r")
        .revolute("j", Isometry3::identity(), Vector3::z())
        .revolute("j", Isometry3::identity(), Vector3::z())
        .build()
        .unwrap_err();
    assert!(matches!(
        e,
        KinematicsError::DuplicateName { kind: "joint", .. }
    ));
    let m = ChainBuilder::new("r")
        .revolute("j", Isometry3::identity(), Vector3::z())
        .build()
        .unwrap();
    let mut ws = Workspace::<f64>::new(&m);
    assert!(matches!(
        m.forward_kinematics(&mut ws, &[0.0, 1.0]),
        Err(KinematicsError::DimensionMismatch {
            what: "q",
            expected: 1,
            got: 2
        })
    ));
}
