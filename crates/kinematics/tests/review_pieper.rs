//! Review: the closed-form spherical-wrist IK at a shoulder singularity (wrist centre on
//! axis 1, where q1 is free): the pose is reachable, so it must not be reported unreachable.

use bahn_kinematics::{ChainBuilder, KinematicModel};
use std::f64::consts::{FRAC_PI_2, PI};

fn puma() -> KinematicModel {
    ChainBuilder::new("puma")
        .revolute_dh("j1", 0.0, FRAC_PI_2, 0.5, 0.0)
        .revolute_dh("j2", 0.4, 0.0, 0.0, 0.0)
        .revolute_dh("j3", 0.0, FRAC_PI_2, 0.0, 0.0)
        .revolute_dh("j4", 0.0, -FRAC_PI_2, 0.4, 0.0)
        .revolute_dh("j5", 0.0, FRAC_PI_2, 0.0, 0.0)
        .revolute_dh("j6", 0.0, 0.0, 0.1, 0.0)
        .build()
        .unwrap()
}

#[test]
fn shoulder_singular_pose_is_solved() {
    let m = puma();
    // q3 = 3π/2 − 2 q2 folds the forearm back over the base: wrist centre on axis 1.
    let q2 = PI / 3.0;
    let q = [0.3, q2, 1.5 * PI - 2.0 * q2, 0.2, 0.7, -0.1];
    let mut ws = bahn_kinematics::Workspace::<f64>::new(&m);
    m.forward_kinematics(&mut ws, &q).unwrap();
    let pw = ws.joint_origin(4).unwrap();
    assert!(
        pw.x.hypot(pw.y) < 1e-12,
        "wrist centre {pw:?} not on axis 1"
    );
    let target = ws.tip_pose();
    let sols = m.spherical_wrist_ik(&target);
    let sols = match sols {
        Ok(s) => s,
        Err(e) => panic!("reachable shoulder-singular pose reported as: {e}"),
    };
    assert!(!sols.is_empty());
    for s in &sols {
        let p = m.tip_pose(s).unwrap();
        let e = (p.position - target.position)
            .amax()
            .max((p.rotation - target.rotation).amax());
        assert!(e < 1e-9, "branch {s:?}: {e:e}");
    }
    eprintln!("{} branches at the shoulder singularity", sols.len());
}
