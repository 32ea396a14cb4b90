//! Review tests: drive data and motor-limit checks.

use bahn_dynamics::{DynamicModel, DynamicsError, FrictionMode};

fn robots() -> String {
    format!("{}/../../robots", env!("CARGO_MANIFEST_DIR"))
}

fn scara() -> DynamicModel {
    DynamicModel::from_urdf_file(format!("{}/scara4.urdf", robots()), "base_link", "ee").unwrap()
}

/// Lowering the Coulomb level in a drive file without a static level must not leave the old
/// Coulomb level behind as a Stribeck peak ("keep no Stribeck peak when F_c changes").
#[test]
fn review_lowering_coulomb_in_drive_file_adds_no_stribeck_peak() {
    let mut model = scara();
    assert_eq!(model.friction()[0].coulomb, 0.3);
    assert_eq!(model.friction()[0].static_friction, 0.3);
    model
        .apply_drive_data("[[joint]]\nname = \"joint1\"\ncoulomb = 0.1\n", "inline")
        .unwrap();
    let f = model.friction()[0];
    assert_eq!(f.coulomb, 0.1);
    assert_eq!(f.static_friction, 0.1, "a Stribeck peak appeared: {f:?}");
    // Near rest the friction is the Coulomb level, not the old one.
    assert!((f.torque(1e-3f64, FrictionMode::Exact) - (0.5e-3 + 0.1)).abs() < 1e-12);
    // An explicit Stribeck peak is kept when the Coulomb level changes below it.
    model
        .apply_drive_data(
            "[[joint]]\nname = \"joint2\"\ncoulomb = 0.2\nstatic_friction = 0.6\n",
            "inline",
        )
        .unwrap();
    model
        .apply_drive_data("[[joint]]\nname = \"joint2\"\ncoulomb = 0.25\n", "inline")
        .unwrap();
    assert_eq!(model.friction()[1].static_friction, 0.6);
    // Raising the Coulomb level above a former static level lifts it along.
    model
        .apply_drive_data("[[joint]]\nname = \"joint2\"\ncoulomb = 0.7\n", "inline")
        .unwrap();
    assert_eq!(model.friction()[1].static_friction, 0.7);
}

/// A drive file that changes the gear ratio or efficiency without motor limits keeps the
/// joint-side limits (the URDF's effort 16.8 N m and velocity 2.51 rad/s of joint 1), and
/// explicit motor limits are taken as given.
#[test]
fn a_new_gear_ratio_without_motor_limits_keeps_the_joint_side_limits() {
    let mut model = scara();
    assert_eq!(model.drives()[0].max_motor_torque, 16.8);
    assert_eq!(model.drives()[0].max_motor_speed, 2.51);
    model
        .apply_drive_data(
            "[[joint]]\nname = \"joint1\"\ngear_ratio = 50.0\n",
            "inline",
        )
        .unwrap();
    let d = model.drives()[0];
    assert!((d.max_motor_torque - 0.336).abs() < 1e-12, "{d:?}");
    assert!((d.max_motor_speed - 125.5).abs() < 1e-12, "{d:?}");
    // on the joint side: 2.51 rad/s and 16.8 N m (motor torque τ / (i η)) are at the limits,
    // 1 % more is not
    let at = |scale: f64| {
        model
            .motor_limit_violations(
                &[2.51 * scale, 0.0, 0.0, 0.0],
                &[scale * 16.8 / 50.0, 0.0, 0.0, 0.0],
            )
            .unwrap()
    };
    assert!(at(1.0 - 1e-12).is_empty(), "{:?}", at(1.0));
    assert_eq!(at(1.01).len(), 2, "{:?}", at(1.01));
    // a lower efficiency later: the same joint-side torque limit, the motor's is higher
    model
        .apply_drive_data("[[joint]]\nname = \"joint1\"\nefficiency = 0.8\n", "inline")
        .unwrap();
    let d = model.drives()[0];
    assert!((d.max_motor_torque - 16.8 / 40.0).abs() < 1e-12, "{d:?}");
    assert!((d.max_motor_speed - 125.5).abs() < 1e-12, "{d:?}");
    // explicit motor limits are taken as they are
    model
        .apply_drive_data(
            "[[joint]]\nname = \"joint2\"\ngear_ratio = 10.0\nmax_motor_torque = 2.0\nmax_motor_speed = 30.0\n",
            "inline",
        )
        .unwrap();
    let d = model.drives()[1];
    assert_eq!((d.max_motor_torque, d.max_motor_speed), (2.0, 30.0));
    // an infinite joint-side limit stays infinite
    let mut free = scara();
    let mut drives = free.drives().to_vec();
    drives[2].max_motor_torque = f64::INFINITY;
    free.set_drives(drives).unwrap();
    free.apply_drive_data("[[joint]]\nname = \"joint3\"\ngear_ratio = 4.0\n", "inline")
        .unwrap();
    assert_eq!(free.drives()[2].max_motor_torque, f64::INFINITY);
}

/// A NaN motor speed or torque is not an admissible state.
#[test]
fn review_limit_check_rejects_non_finite_values() {
    let model = scara();
    let err = model
        .motor_limit_violations(&[0.0, f64::NAN, 0.0, 0.0], &[0.0; 4])
        .unwrap_err();
    assert!(
        matches!(
            err,
            DynamicsError::NonFinite {
                what: "qd",
                index: 1,
                ..
            }
        ),
        "{err}"
    );
    let err = model
        .motor_limit_violations(&[0.0; 4], &[0.0, 0.0, 0.0, f64::NAN])
        .unwrap_err();
    assert!(
        matches!(err, DynamicsError::NonFinite { index: 3, .. }),
        "{err}"
    );
    // Infinite values are errors too (an infinite limit would hide them).
    let mut drives = model.drives().to_vec();
    drives[0].max_motor_speed = 10.0;
    let mut limited = model.clone();
    limited.set_drives(drives).unwrap();
    assert!(
        limited
            .motor_limit_violations(&[f64::INFINITY, 0.0, 0.0, 0.0], &[0.0; 4])
            .is_err()
    );
}

/// A URDF `effort="0"` is a zero limit (an unactuated joint, as bahn-kinematics reads it and
/// its README says), not an unlimited drive: before, `DynamicModel::new` made it
/// `max_motor_torque = ∞` and `motor_limit_violations` passed 50 N m on that joint. A missing
/// `<limit>` stays unlimited. The Furuta pendulum's passive joint is such a joint.
#[test]
fn a_zero_urdf_effort_is_an_unactuated_joint() {
    let urdf = r#"<robot name="r">
      <link name="base"/>
      <link name="l1"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>
        <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <link name="l2"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>
        <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/>
        <axis xyz="0 0 1"/></joint>
      <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
        <origin xyz="1 0 0"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="0" velocity="2"/></joint>
    </robot>"#;
    let k = bahn_kinematics::KinematicModel::from_urdf_str(urdf, "base", "l2").unwrap();
    assert_eq!(k.joints()[1].limits.effort, 0.0);
    let m = DynamicModel::new(k).unwrap();
    assert_eq!(m.drives()[0].max_motor_torque, f64::INFINITY); // no <limit>
    assert_eq!(m.drives()[1].max_motor_torque, 0.0);
    assert_eq!(m.drives()[1].max_motor_speed, 2.0);
    let v = m.motor_limit_violations(&[0.0, 0.0], &[5.0, 50.0]).unwrap();
    assert_eq!(v.len(), 1, "{v:?}");
    assert_eq!(v[0].joint, 1);
    // the drives validate (a zero limit is allowed), also after a drive file
    let mut m2 = m.clone();
    m2.set_drives(m.drives().to_vec()).unwrap();
    m2.apply_drive_data("[[joint]]\nname = \"j2\"\ngear_ratio = 10.0\n", "inline")
        .unwrap();
    assert_eq!(m2.drives()[1].max_motor_torque, 0.0);
    // the Furuta pendulum's pendulum joint (URDF effort 0) is unactuated
    let furuta =
        DynamicModel::from_urdf_file(format!("{}/furuta.urdf", robots()), "base_link", "pendulum")
            .unwrap();
    assert_eq!(furuta.drives()[1].max_motor_torque, 0.0);
}
