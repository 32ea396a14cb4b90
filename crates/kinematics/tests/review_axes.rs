//! Review: arbitrary joint axes (URDF `<axis>`) against an independent forward kinematics
//! `T = Π origin_i · exp(axis_i q_i)` built with nalgebra's own axis–angle rotation.

use bahn_kinematics::{KinematicModel, Workspace};
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

fn urdf_with_axis(axis: [f64; 3], kind: &str) -> String {
    format!(
        r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="j1" type="{kind}"><parent link="a"/><child link="b"/>
          <origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 0.5"/><axis xyz="{} {} {}"/>
          <limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
        <joint name="j2" type="revolute"><parent link="b"/><child link="c"/>
          <origin xyz="0.4 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
          <limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
        </robot>"#,
        axis[0], axis[1], axis[2]
    )
}

fn reference_tip(axis: [f64; 3], prismatic: bool, q: &[f64; 2]) -> Isometry3<f64> {
    let o1 = Isometry3::from_parts(
        Translation3::new(0.1, 0.2, 0.3),
        UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5),
    );
    let a = Unit::new_normalize(Vector3::from(axis));
    let m1 = if prismatic {
        Isometry3::from_parts(
            Translation3::from(a.into_inner() * q[0]),
            UnitQuaternion::identity(),
        )
    } else {
        Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&a, q[0]),
        )
    };
    let o2 = Isometry3::translation(0.4, 0.0, 0.0);
    let m2 = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), q[1]),
    );
    o1 * m1 * o2 * m2
}

#[test]
fn axes_close_to_minus_z_are_exact() {
    let mut worst = 0.0f64;
    for axis in [
        [1e-7, 0.0, -1.0],
        [0.0, 3e-8, -1.0],
        [1e-9, -1e-9, -1.0],
        [2e-6, 1e-6, -1.0],
        [1e-7, 0.0, 1.0],
        [0.3, -0.4, 0.5],
    ] {
        for kind in ["revolute", "prismatic"] {
            let m = KinematicModel::from_urdf_str(&urdf_with_axis(axis, kind), "a", "c").unwrap();
            let mut ws = Workspace::<f64>::new(&m);
            for q in [[0.7, -0.4], [-2.0, 1.3]] {
                m.forward_kinematics(&mut ws, &q).unwrap();
                let t = reference_tip(axis, kind == "prismatic", &q);
                let p = ws.tip_pose();
                let dr = (p.rotation - t.rotation.to_rotation_matrix().into_inner()).amax();
                let dp = (p.position - t.translation.vector).amax();
                let a = Unit::new_normalize(Vector3::from(axis));
                let z_ref = UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5) * a.into_inner();
                let dz = (ws.joint_axis(0).unwrap() - z_ref).amax();
                worst = worst.max(dr).max(dp).max(dz);
                assert!(
                    dr < 1e-13 && dp < 1e-13 && dz < 1e-13,
                    "axis {axis:?} {kind} q {q:?}: |ΔR| = {dr:e}, |Δp| = {dp:e}, |Δz| = {dz:e}"
                );
            }
        }
    }
    eprintln!("worst deviation from the independent FK: {worst:.1e}");
}
