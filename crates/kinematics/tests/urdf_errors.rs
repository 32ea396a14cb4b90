//! Every malformed-URDF case returns its named error.

mod common;

use bahn_kinematics::{JointKind, KinematicModel, KinematicsError};

fn chain(joint_type: &str, extra: &str) -> String {
    format!(
        r#"<robot name="r">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
  <joint name="j2" type="{joint_type}"><parent link="b"/><child link="c"/>
    <axis xyz="1 0 0"/>{extra}</joint>
</robot>"#
    )
}

fn err(urdf: &str) -> KinematicsError {
    KinematicModel::from_urdf_str(urdf, "a", "c").unwrap_err()
}

#[test]
fn valid_chain_reads() {
    let m = KinematicModel::from_urdf_str(
        &chain("prismatic", r#"<limit lower="0" upper="2" velocity="1" effort="5"/><dynamics damping="0.4" friction="0.2"/>"#),
        "a",
        "c",
    )
    .unwrap();
    assert_eq!(m.dof(), 2);
    assert_eq!(m.joints()[1].kind, JointKind::Prismatic);
    assert_eq!(m.joints()[1].dynamics.damping, 0.4);
    assert_eq!(m.joints()[1].dynamics.friction, 0.2);
    assert_eq!(m.joints()[1].limits.upper, 2.0);
}

#[test]
fn malformed_xml() {
    let e = err("<robot name='r'><link name='a'></robot>");
    assert!(matches!(e, KinematicsError::UrdfParse { .. }), "{e}");
}

#[test]
fn missing_links() {
    let e = KinematicModel::from_urdf_str(&chain("fixed", ""), "a", "zz").unwrap_err();
    assert!(
        matches!(&e, KinematicsError::UnknownLink { link, .. } if link == "zz"),
        "{e}"
    );
    let bad = chain("fixed", "").replace(r#"<child link="c"/>"#, r#"<child link="ghost"/>"#);
    let e = err(&bad);
    assert!(
        e.to_string().contains("ghost") && e.to_string().contains("j2"),
        "{e}"
    );
}

#[test]
fn unsupported_joint_types() {
    for t in ["floating", "planar"] {
        let e = err(&chain(t, ""));
        assert!(
            matches!(&e, KinematicsError::UnsupportedJoint { joint, kind } if joint == "j2" && kind == t),
            "{e}"
        );
    }
}

#[test]
fn mimic_joint() {
    let e = err(&chain(
        "revolute",
        r#"<limit lower="-1" upper="1" velocity="1" effort="1"/><mimic joint="j1" multiplier="2"/>"#,
    ));
    assert!(
        matches!(&e, KinematicsError::MimicJoint { joint, mimicked } if joint == "j2" && mimicked == "j1"),
        "{e}"
    );
}

#[test]
fn cycle_and_two_parents() {
    let cyc = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="fixed"><parent link="b"/><child link="c"/></joint>
      <joint name="j2" type="fixed"><parent link="c"/><child link="b"/></joint></robot>"#;
    let e = err(cyc);
    assert!(matches!(e, KinematicsError::NotATree { .. }), "{e}");
    let two = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="fixed"><parent link="a"/><child link="c"/></joint>
      <joint name="j2" type="fixed"><parent link="b"/><child link="c"/></joint></robot>"#;
    let e = err(two);
    assert!(
        matches!(&e, KinematicsError::NotATree { link, .. } if link == "c"),
        "{e}"
    );
}

#[test]
fn not_a_chain() {
    // c is not below b.
    let e = KinematicModel::from_urdf_str(&chain("fixed", ""), "c", "a").unwrap_err();
    assert!(matches!(e, KinematicsError::NoChain { .. }), "{e}");
}

#[test]
fn non_finite_numbers() {
    let bad = chain("fixed", "").replace(r#"xyz="0 0 1""#, r#"xyz="0 inf 1""#);
    let e = err(&bad);
    assert!(
        matches!(&e, KinematicsError::NonFinite { element, .. } if element.contains("j1")),
        "{e}"
    );
    let bad = chain(
        "revolute",
        r#"<limit lower="-1" upper="1" velocity="1" effort="1"/>"#,
    )
    .replace(r#"<axis xyz="1 0 0"/>"#, r#"<axis xyz="1 NaN 0"/>"#);
    let e = err(&bad);
    assert!(e.to_string().contains("j2"), "{e}");
    let bad = chain("fixed", "").replace(
        r#"<link name="b"/>"#,
        r#"<link name="b"><inertial><mass value="inf"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>"#,
    );
    let e = err(&bad);
    assert!(
        matches!(&e, KinematicsError::NonFinite { element, .. } if element.contains("'b'")),
        "{e}"
    );
}

#[test]
fn zero_axis_and_bad_limits() {
    let bad = chain(
        "revolute",
        r#"<limit lower="-1" upper="1" velocity="1" effort="1"/>"#,
    )
    .replace(r#"<axis xyz="1 0 0"/>"#, r#"<axis xyz="0 0 0"/>"#);
    assert!(matches!(err(&bad), KinematicsError::ZeroAxis { joint } if joint == "j2"));
    let bad = chain(
        "revolute",
        r#"<limit lower="2" upper="1" velocity="1" effort="1"/>"#,
    );
    let e = err(&bad);
    assert!(
        matches!(&e, KinematicsError::InvalidLimits { joint, .. } if joint == "j2")
            || matches!(e, KinematicsError::UrdfParse { .. }),
        "{e}"
    );
}

#[test]
fn duplicate_names() {
    let bad =
        chain("fixed", "").replace(r#"<link name="c"/>"#, r#"<link name="c"/><link name="a"/>"#);
    assert!(matches!(
        err(&bad),
        KinematicsError::DuplicateName { kind: "link", .. }
    ));
}

#[test]
fn missing_limit_means_unlimited_and_continuous_is_unbounded() {
    let m = KinematicModel::from_urdf_str(&chain("revolute", ""), "a", "c").unwrap();
    assert!(!m.joints()[1].limits.is_bounded());
    let m = KinematicModel::from_urdf_str(
        &chain("continuous", r#"<limit velocity="3" effort="1"/>"#),
        "a",
        "c",
    )
    .unwrap();
    assert!(!m.joints()[1].limits.is_bounded());
    assert_eq!(m.joints()[1].limits.velocity, 3.0);
}

#[test]
fn robots_directory_loads() {
    for (f, tip, dof) in [
        ("panda.urdf", "fer_link8", 7),
        ("ur5e.urdf", "tool0", 6),
        ("iiwa14.urdf", "iiwa_link_ee", 7),
        ("tx90l.urdf", "tool0", 6),
        ("tx90l_on_rail.urdf", "tool0", 7),
        ("scara4.urdf", "ee", 4),
        ("furuta.urdf", "pendulum_tip", 2),
    ] {
        let m = common::load(f, tip);
        assert_eq!(m.dof(), dof, "{f}");
        // Inertials travel with the frames for the dynamics layer.
        assert!(m.frames().iter().any(|fr| fr.inertial.is_some()), "{f}");
    }
}
