//! Usability review: the velocity-level, redundancy and orientation helpers refuse NaN and
//! infinite input with an error instead of hanging, panicking or returning NaN.

use bahn_kinematics::velocity::*;
use bahn_kinematics::*;
use nalgebra::{DMatrix, DVector, Vector3, dmatrix, dvector};
use std::time::Duration;

/// Runs `f` on a thread and fails the test if it panics or does not return within 10 s
/// (nalgebra's SVD never terminates on a NaN matrix).
fn bounded<R: Send + 'static>(what: &str, f: impl FnOnce() -> R + Send + 'static) -> R {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)));
    });
    match rx.recv_timeout(Duration::from_secs(10)) {
        Ok(Ok(r)) => r,
        Ok(Err(_)) => panic!("{what} panicked"),
        Err(_) => panic!("{what} did not return within 10 s"),
    }
}

fn entry(e: &KinematicsError) -> (&'static str, usize, Option<usize>) {
    match e {
        KinematicsError::NonFiniteInput {
            what,
            index,
            column,
            ..
        } => (what, *index, *column),
        other => panic!("expected NonFiniteInput, got {other:?}"),
    }
}

fn j() -> DMatrix<f64> {
    dmatrix![1.0, 0.0, 1.0; 0.0, 1.0, 1.0]
}

fn j_nan() -> DMatrix<f64> {
    dmatrix![1.0, f64::NAN, 1.0; 0.0, 1.0, 1.0]
}

#[test]
fn damped_least_squares_with_nan_jacobian_returns() {
    let r = bounded("damped_least_squares", || {
        damped_least_squares(&j_nan(), &dvector![1.0, 1.0], 1e-3)
    });
    let e = r.unwrap_err();
    assert_eq!(entry(&e), ("J", 0, Some(1)));
    assert_eq!(e.to_string(), "J[(0, 1)] = NaN is not finite");
    let r = bounded("damped_least_squares", || {
        damped_least_squares(&j(), &dvector![1.0, 1.0], f64::INFINITY)
    });
    assert!(
        matches!(
            r,
            Err(KinematicsError::InvalidArgument { what: "alpha", .. })
        ),
        "{r:?}"
    );
}

#[test]
fn pseudo_inverse_and_regular_sets_with_nan_jacobian_do_not_panic() {
    let r = bounded("pseudo_inverse", || {
        pseudo_inverse(&j_nan(), &dvector![1.0, 1.0])
    });
    assert_eq!(entry(&r.unwrap_err()), ("J", 0, Some(1)));
    let r = bounded("jsd_regular_sets", || jsd_regular_sets(&j_nan(), 1e-9));
    assert_eq!(entry(&r.unwrap_err()), ("J", 0, Some(1)));
    assert_eq!(jsd_regular_sets(&j(), 1e-9).unwrap().len(), 3);
}

#[test]
fn velocity_schemes_reject_non_finite_vectors_and_scalars() {
    let nan = f64::NAN;
    let v = dvector![1.0, 1.0];
    let bad_v = dvector![1.0, nan];
    let e = pseudo_inverse(&j(), &bad_v).unwrap_err();
    assert_eq!(entry(&e), ("task velocity", 1, None));
    let e = clik(&j(), &v, &dvector![nan, 0.0], 1.0).unwrap_err();
    assert_eq!(entry(&e), ("task error", 0, None));
    let r = clik(&j(), &v, &dvector![0.0, 0.0], nan);
    assert!(
        matches!(
            r,
            Err(KinematicsError::InvalidArgument { what: "gain", .. })
        ),
        "{r:?}"
    );
    let e = extended_jacobian(&j(), &v, &dmatrix![nan, 0.0, 0.0], &dvector![0.0]).unwrap_err();
    assert_eq!(entry(&e), ("G", 0, Some(0)));
    let e = extended_jacobian(&j(), &v, &dmatrix![1.0, 0.0, 0.0], &dvector![nan]).unwrap_err();
    assert_eq!(entry(&e), ("extra right-hand side", 0, None));
    let e = projected_gradient(&j(), &v, &dvector![0.0, nan, 0.0], 1.0).unwrap_err();
    assert_eq!(entry(&e), ("gradient", 1, None));
    let r = projected_gradient(&j(), &v, &dvector![0.0, 0.0, 0.0], nan);
    assert!(
        matches!(r, Err(KinematicsError::InvalidArgument { what: "k", .. })),
        "{r:?}"
    );
    let e = jsd(&j(), &v, &[2], &dvector![nan]).unwrap_err();
    assert_eq!(entry(&e), ("q̇_r", 0, None));
    let e = reduced_gradient(&j(), &v, &[2], &dvector![0.0, 0.0, nan], 1.0).unwrap_err();
    assert_eq!(entry(&e), ("gradient", 2, None));
    let e = weighted_pseudo_inverse(&j(), &dvector![1.0, 1.0, 1.0], &bad_v).unwrap_err();
    assert_eq!(entry(&e), ("task velocity", 1, None));
    // Valid input: unchanged results.
    let qd = jsd(&j(), &v, &[2], &dvector![0.5]).unwrap();
    assert_eq!(qd.as_slice(), &[0.5, 0.5, 0.5]);
}

#[test]
fn joint_limit_index_rejects_nan() {
    let e = joint_limit_index(&[0.0, f64::NAN], &[-1.0, -1.0], &[1.0, 1.0]).unwrap_err();
    assert_eq!(entry(&e), ("q", 1, None));
    let e = joint_limit_index(&[0.0], &[f64::NAN], &[1.0]).unwrap_err();
    assert_eq!(entry(&e), ("lower", 0, None));
    // Infinite limits still mean "no limit".
    let (h, g) = joint_limit_index(&[0.3], &[f64::NEG_INFINITY], &[f64::INFINITY]).unwrap();
    assert_eq!((h, g[0]), (0.0, 0.0));
}

#[test]
fn angle_rates_reject_nan() {
    let s = RotationSequence::new([Axis::Z, Axis::Y, Axis::X], AxesFrame::Moving).unwrap();
    let e = s
        .angle_rates(&[0.0, f64::NAN, 0.2], &Vector3::x(), 1e-9)
        .unwrap_err();
    assert_eq!(entry(&e), ("angles", 1, None));
    let e = s
        .angle_rates(
            &[0.0, 0.1, 0.2],
            &Vector3::new(0.0, 0.0, f64::INFINITY),
            1e-9,
        )
        .unwrap_err();
    assert_eq!(entry(&e), ("omega", 2, None));
    // A NaN tolerance used to switch the singularity test off (rates ~1e16 at gimbal lock).
    let lock = [0.0, std::f64::consts::FRAC_PI_2, 0.2];
    let r = s.angle_rates(&lock, &Vector3::x(), f64::NAN);
    assert!(
        matches!(r, Err(KinematicsError::InvalidArgument { what: "tol", .. })),
        "{r:?}"
    );
}

#[test]
fn redundancy_resolution_rejects_non_finite_levels() {
    let m = ChainBuilder::new("3r")
        .revolute_dh("j1", 1.0, 0.0, 0.0, 0.0)
        .revolute_dh("j2", 1.0, 0.0, 0.0, 0.0)
        .revolute_dh("j3", 0.5, 0.0, 0.0, 0.0)
        .build()
        .unwrap();
    let mut ws = Workspace::<f64>::new(&m);
    let q = dvector![0.1, 0.7, -0.4];
    let zero2 = dvector![0.0, 0.0];
    let nan2 = dvector![0.0, f64::NAN];
    let e = m
        .jsd_motion(
            &mut ws,
            &Task::PlanarPosition,
            &[2],
            &q,
            &[zero2.clone(), nan2.clone()],
            &[dvector![0.3], dvector![0.0]],
        )
        .unwrap_err();
    assert_eq!(entry(&e), ("v[1]", 1, None));
    assert_eq!(e.to_string(), "v[1][1] = NaN is not finite");
    let e = m
        .jsd_motion(
            &mut ws,
            &Task::PlanarPosition,
            &[2],
            &q,
            std::slice::from_ref(&zero2),
            &[dvector![f64::NAN]],
        )
        .unwrap_err();
    assert_eq!(entry(&e), ("qr[0]", 0, None));
    let basis = NullspaceBasis::CrossProduct;
    let e = m
        .gna_motion(
            &mut ws,
            &Task::PlanarPosition,
            &basis,
            &q,
            &[nan2],
            &[dvector![0.3]],
        )
        .unwrap_err();
    assert_eq!(entry(&e), ("v[0]", 1, None));
    let e = m
        .gna_motion(
            &mut ws,
            &Task::PlanarPosition,
            &basis,
            &q,
            std::slice::from_ref(&zero2),
            &[DVector::from_element(1, f64::INFINITY)],
        )
        .unwrap_err();
    assert_eq!(entry(&e), ("gamma[0]", 0, None));
    let bad_q = dvector![0.1, f64::NAN, -0.4];
    let e = m
        .gna_motion(
            &mut ws,
            &Task::PlanarPosition,
            &basis,
            &bad_q,
            &[zero2],
            &[dvector![0.3]],
        )
        .unwrap_err();
    assert_eq!(entry(&e), ("q", 1, None));
}
