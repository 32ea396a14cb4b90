//! Review: velocity-level schemes on rank-deficient systems report `Singular` instead of
//! returning round-off amplified solutions.

use bahn_kinematics::KinematicsError;
use bahn_kinematics::velocity::*;
use nalgebra::{dmatrix, dvector};

#[test]
fn undamped_least_squares_on_a_redundant_jacobian_is_singular() {
    // JᵀJ of a 2 × 3 Jacobian has rank 2; with α = 0 its last Cholesky pivot is round-off.
    let mut returned = 0;
    let mut x = 0x1234_5678_9abc_def0u64;
    let mut u = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..2000 {
        let (a, b) = (u() * 2.0 - 1.0, u() * 2.0 - 1.0);
        let j = dmatrix![a, b, 0.5 * a - b; b, a, a + b];
        match damped_least_squares(&j, &dvector![1.0, 0.5], 0.0) {
            Err(KinematicsError::Singular { .. }) => {}
            Ok(qd) => {
                if returned == 0 {
                    eprintln!("J = {j}, α = 0: returned {qd} instead of Singular");
                }
                returned += 1;
            }
            Err(e) => panic!("{e}"),
        }
    }
    assert_eq!(
        returned, 0,
        "{returned} of 2000 rank-deficient systems returned a solution"
    );
    // With damping the same system is well posed and close to the minimum-norm solution.
    let qd = damped_least_squares(&dmatrix![0.1, 0.3], &dvector![1.0], 1e-9).unwrap();
    let pinv = pseudo_inverse(&dmatrix![0.1, 0.3], &dvector![1.0]).unwrap();
    assert!((qd - pinv).amax() < 1e-5);
}

#[test]
fn schemes_at_real_kinematic_singularities_are_singular() {
    use bahn_kinematics::{ChainBuilder, Task, Workspace};
    // Stretched planar 2R arm, and a 3R arm with joints 2 and 3 stretched: J has rank 1 resp. 2
    // in exact arithmetic, but is computed with round-off.
    let two = ChainBuilder::new("2r")
        .revolute_dh("j1", 1.0, 0.0, 0.0, 0.0)
        .revolute_dh("j2", 0.7, 0.0, 0.0, 0.0)
        .build()
        .unwrap();
    let three = ChainBuilder::new("3r")
        .revolute_dh("j1", 0.9, 0.0, 0.0, 0.0)
        .revolute_dh("j2", 0.7, 0.0, 0.0, 0.0)
        .revolute_dh("j3", 0.3, 0.0, 0.0, 0.0)
        .build()
        .unwrap();
    let mut bad = Vec::new();
    for (m, task) in [(&two, Task::PlanarPosition), (&three, Task::PlanarPose)] {
        let mut ws = Workspace::<f64>::new(m);
        for k in 0..200 {
            let q1 = -3.0 + 0.03 * k as f64;
            let mut q = vec![q1, 0.0, 0.0];
            q.truncate(m.dof());
            m.forward_kinematics(&mut ws, &q).unwrap();
            let j = task.jacobian(&ws.tip_pose(), ws.jacobian());
            let v = nalgebra::DVector::from_element(task.dim(), 1.0);
            if let Ok(qd) = pseudo_inverse(&j, &v) {
                bad.push(("pseudo_inverse", m.dof(), q1, qd.amax()));
            }
            let w = nalgebra::DVector::from_element(m.dof(), 1.0);
            if let Ok(qd) = weighted_pseudo_inverse(&j, &w, &v) {
                bad.push(("weighted_pseudo_inverse", m.dof(), q1, qd.amax()));
            }
        }
    }
    if let Some(b) = bad.first() {
        eprintln!("first: {b:?}");
    }
    let worst = bad.iter().map(|b| b.3).fold(0.0, f64::max);
    assert!(
        bad.is_empty(),
        "{} singular systems solved, largest |q̇| = {worst:e}",
        bad.len()
    );
}
