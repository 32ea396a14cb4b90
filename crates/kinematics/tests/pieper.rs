//! Closed-form spherical-wrist IK (Pieper) for the Stäubli TX90L: round trips of every branch
//! over random poses, and the generating configuration is among the branches.

mod common;

use bahn_kinematics::{KinematicsError, wrap_angle};
use common::*;

#[test]
fn tx90l_all_branches_round_trip() {
    let m = load("tx90l.urdf", "tool0");
    let mut rng = Rng(19);
    let lo = m.lower_limits();
    let hi = m.upper_limits();
    let (mut total, mut eight, mut worst) = (0usize, 0usize, 0.0f64);
    for _ in 0..500 {
        let q: Vec<f64> = (0..6)
            .map(|i| rng.uniform(lo[i].max(-3.1), hi[i].min(3.1)))
            .collect();
        let target = m.tip_pose(&q).unwrap();
        let sols = m.spherical_wrist_ik(&target).unwrap();
        assert!(sols.len() <= 8);
        if sols.len() == 8 {
            eight += 1;
        }
        let mut found = false;
        for s in &sols {
            total += 1;
            let p = m.tip_pose(s).unwrap();
            let e = (p.position - target.position)
                .amax()
                .max((p.rotation - target.rotation).amax());
            worst = worst.max(e);
            assert!(e < 1e-9, "branch {s:?}: {e:e}");
            if s.iter()
                .zip(&q)
                .all(|(a, b)| wrap_angle(a - b).abs() < 1e-7)
            {
                found = true;
            }
        }
        assert!(
            found,
            "generating q {q:?} not among {} branches",
            sols.len()
        );
    }
    eprintln!(
        "TX90L: {total} branches over 500 poses, {eight} poses with 8 branches, worst error {worst:.1e}"
    );
    assert!(eight > 400);
}

#[test]
fn wrong_structure_and_unreachable_are_errors() {
    let ur5e = load("ur5e.urdf", "tool0"); // no spherical wrist
    let target = ur5e.tip_pose(&[0.0; 6]).unwrap();
    assert!(matches!(
        ur5e.spherical_wrist_ik(&target),
        Err(KinematicsError::InvalidArgument { .. })
    ));
    let m = load("tx90l.urdf", "tool0");
    let mut far = m.tip_pose(&[0.0; 6]).unwrap();
    far.position.x = 5.0;
    assert!(matches!(
        m.spherical_wrist_ik(&far),
        Err(KinematicsError::Unreachable { .. })
    ));
}
