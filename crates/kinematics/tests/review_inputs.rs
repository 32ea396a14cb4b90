//! Review: bad input through the public API gives a `KinematicsError`, never a panic and
//! never a silently non-finite model.

use bahn_kinematics::velocity::*;
use bahn_kinematics::*;
use nalgebra::{
    DMatrix, DVector, Isometry3, Translation3, UnitQuaternion, Vector3, dmatrix, dvector,
};

fn no_panic<R>(what: &str, f: impl FnOnce() -> R + std::panic::UnwindSafe) -> R {
    match std::panic::catch_unwind(f) {
        Ok(r) => r,
        Err(_) => panic!("{what} panicked"),
    }
}

#[test]
fn clik_with_mismatched_feedforward_is_an_error() {
    let r = no_panic("clik", || {
        clik(
            &dmatrix![1.0f64, 0.0],
            &dvector![0.0, 1.0],
            &dvector![0.1],
            10.0,
        )
    });
    assert!(
        matches!(
            r,
            Err(KinematicsError::DimensionMismatch {
                expected: 1,
                got: 2,
                ..
            })
        ),
        "{r:?}"
    );
}

#[test]
fn reduced_gradient_with_short_gradient_is_an_error() {
    let j = dmatrix![1.0f64, 1.0, 0.5];
    let r = no_panic("reduced_gradient", || {
        reduced_gradient(&j, &dvector![0.0], &[1, 2], &dvector![1.0], 1.0)
    });
    assert!(
        matches!(
            r,
            Err(KinematicsError::DimensionMismatch {
                what: "gradient",
                expected: 3,
                got: 1
            })
        ),
        "{r:?}"
    );
}

#[test]
fn joint_limit_index_with_short_limits_is_an_error() {
    let r = no_panic("joint_limit_index", || {
        joint_limit_index(&[0.1, 0.2], &[-1.0], &[1.0, 1.0])
    });
    assert!(
        matches!(
            r,
            Err(KinematicsError::DimensionMismatch {
                what: "lower",
                expected: 2,
                got: 1
            })
        ),
        "{r:?}"
    );
    let (h, g) = joint_limit_index(&[0.5], &[-1.0], &[1.0]).unwrap();
    assert!((h + 0.03125).abs() < 1e-15 && (g[0] + 0.125).abs() < 1e-15);
}

#[test]
fn non_finite_tip_rotation_is_an_error() {
    // A NaN twist angle α in the last DH row ends up in the tip transform.
    let e = ChainBuilder::new("r")
        .revolute_dh("j1", 0.5, 0.0, 0.0, 0.0)
        .revolute_dh("j2", 0.5, f64::NAN, 0.0, 0.0)
        .build();
    assert!(matches!(e, Err(KinematicsError::NonFinite { .. })), "{e:?}");
    // The same through an explicit tool transform.
    let bad = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.1),
        UnitQuaternion::from_euler_angles(0.0, f64::INFINITY, 0.0),
    );
    let e = ChainBuilder::new("r")
        .revolute("j1", Isometry3::identity(), Vector3::z())
        .tip(bad)
        .build();
    match e {
        Err(KinematicsError::NonFinite { element, .. }) => assert!(element.contains("tip")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn malformed_urdf_never_panics() {
    let head = r#"<robot name="r"><link name="a"/><link name="b"/>"#;
    let cases = [
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><origin xyz="1 2"/><limit lower="0" upper="1" velocity="1" effort="1"/></joint>"#,
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><origin xyz="1 2 3 4"/><limit lower="0" upper="1" velocity="1" effort="1"/></joint>"#,
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><origin rpy="a b c"/><limit lower="0" upper="1" velocity="1" effort="1"/></joint>"#,
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz=""/><limit lower="0" upper="1" velocity="1" effort="1"/></joint>"#,
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="1e400 0 0"/><limit lower="0" upper="1" velocity="1" effort="1"/></joint>"#,
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="1e-200 0 0"/><limit lower="0" upper="1" velocity="1" effort="1"/></joint>"#,
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><limit lower="nan" upper="1" velocity="1" effort="1"/></joint>"#,
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><limit lower="0" upper="1" velocity="-inf" effort="1"/></joint>"#,
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><dynamics damping="nan"/><limit lower="0" upper="1" velocity="1" effort="1"/></joint>"#,
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint>"#,
        r#"<joint name="j" type="revolute"><parent link="a"/></joint>"#,
        r#"<joint name="j" type="screw"><parent link="a"/><child link="b"/></joint>"#,
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><origin xyz="inf 0 0"/><limit lower="0" upper="1" velocity="1" effort="1"/></joint>"#,
    ];
    for (i, c) in cases.iter().enumerate() {
        let urdf = format!("{head}{c}</robot>");
        let r = no_panic(&format!("case {i}"), || {
            KinematicModel::from_urdf_str(&urdf, "a", "b")
        });
        if let Ok(m) = &r {
            // Whatever is accepted must be finite and usable.
            let p = m.tip_pose(&vec![0.3; m.dof()]).unwrap();
            assert!(
                p.position
                    .iter()
                    .chain(p.rotation.iter())
                    .all(|x: &f64| x.is_finite()),
                "case {i} accepted with a non-finite pose: {c}"
            );
        }
        eprintln!("case {i}: {:?}", r.as_ref().map(|m| m.dof()));
    }
    // Inertial values.
    for inertial in [
        r#"<inertial><mass value="nan"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>"#,
        r#"<inertial><origin rpy="0 nan 0"/><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>"#,
        r#"<inertial><mass value="-1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>"#,
    ] {
        let urdf = format!(
            r#"<robot name="r"><link name="a"/><link name="b">{inertial}</link>
            <joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint></robot>"#
        );
        let r = no_panic("inertial", || {
            KinematicModel::from_urdf_str(&urdf, "a", "b")
        });
        assert!(r.is_err(), "{inertial}: {r:?}");
    }
}

#[test]
fn velocity_schemes_with_wrong_sizes_are_errors() {
    let j = DMatrix::<f64>::from_row_slice(2, 3, &[1.0, 0.0, 1.0, 0.0, 1.0, 1.0]);
    let v = DVector::from_vec(vec![1.0, 0.0]);
    let bad3 = DVector::from_vec(vec![1.0, 0.0, 0.0, 0.0]);
    assert!(no_panic("dls", || damped_least_squares(&j, &bad3, 0.1)).is_err());
    assert!(no_panic("wpi", || weighted_pseudo_inverse(&j, &bad3, &v)).is_err());
    assert!(no_panic("pg", || projected_gradient(&j, &v, &bad3, 1.0)).is_err());
    assert!(no_panic("jsd", || jsd(&j, &v, &[5], &DVector::from_vec(vec![0.0]))).is_err());
    assert!(no_panic("jsd qr", || jsd(&j, &v, &[2], &bad3)).is_err());
    assert!(
        no_panic("ext", || extended_jacobian(
            &j,
            &v,
            &DMatrix::zeros(2, 3),
            &v
        ))
        .is_err()
    );
}

#[test]
fn manipulability_of_an_invalid_task_is_an_error() {
    let m = ChainBuilder::new("2r")
        .revolute_dh("j1", 1.0, 0.0, 0.0, 0.0)
        .revolute_dh("j2", 1.0, 0.0, 0.0, 0.0)
        .build()
        .unwrap();
    let mut ws = Workspace::<f64>::new(&m);
    let task = Task::PositionAxis {
        tool_axis: Vector3::zeros(),
    };
    let r = m.manipulability(&mut ws, &task, &[0.3, 0.5]);
    assert!(
        matches!(
            r,
            Err(KinematicsError::InvalidArgument {
                what: "tool_axis",
                ..
            })
        ),
        "{r:?}"
    );
    let r = m.nullspace_basis(&mut ws, &task, &NullspaceBasis::CrossProduct, &[0.3, 0.5]);
    assert!(r.is_err(), "{r:?}");
}
