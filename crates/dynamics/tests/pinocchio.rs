//! RNEA, CRBA, gravity and bias torques against Pinocchio 4.1.0 reference values (copied from
//! the project's shared reference data into `tests/data/`), 10 random states per robot.

use bahn_dynamics::{DynamicModel, InertiaCheck, Workspace};
use bahn_kinematics::KinematicModel;
use serde_json::Value;

/// (robot, root link); the tip link comes from the reference file.
const ROBOTS: [(&str, &str); 5] = [
    ("ur5e", "world"),
    ("panda", "base"),
    ("iiwa14", "base"),
    ("tx90l", "base_link"),
    ("tx90l_on_rail", "rail_base"),
];

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(floats).collect()
}

/// max |a − b| / (1 + max |b|).
fn rel_dev(a: &[f64], b: &[f64]) -> f64 {
    let scale = 1.0 + b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

#[test]
fn dynamics_match_pinocchio() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");
    let robots = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots");
    for (robot, root) in ROBOTS {
        let text = std::fs::read_to_string(format!("{dir}/{robot}.json")).unwrap();
        let reference: Value = serde_json::from_str(&text).unwrap();
        let tip = reference["tip_frame"].as_str().unwrap();
        let kin =
            KinematicModel::from_urdf_file(format!("{robots}/{robot}.urdf"), root, tip).unwrap();
        // Vendor inertials are not all physical (the Panda's link4); Pinocchio accepts them.
        let mut model = DynamicModel::with_check(kin, InertiaCheck::SemiDefinite).unwrap();
        let g = floats(&reference["gravity"]);
        model
            .set_gravity(nalgebra::Vector3::new(g[0], g[1], g[2]))
            .unwrap();
        let names: Vec<String> = model
            .kinematics()
            .joints()
            .iter()
            .map(|j| j.name.clone())
            .collect();
        let order: Vec<String> = reference["joint_order"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect();
        assert_eq!(names, order, "{robot}: joint order");
        let n = model.dof();
        let mut ws = Workspace::new(&model);
        let mut worst = [0.0f64; 4];
        for sample in reference["samples"].as_array().unwrap() {
            let (q, qd, qdd) = (
                floats(&sample["q"]),
                floats(&sample["qd"]),
                floats(&sample["qdd"]),
            );
            let mut tau = vec![0.0; n];
            model.rnea(&mut ws, &q, &qd, &qdd, &mut tau).unwrap();
            worst[0] = worst[0].max(rel_dev(&tau, &floats(&sample["tau_rnea"])));
            let mut grav = vec![0.0; n];
            model.gravity_torques(&mut ws, &q, &mut grav).unwrap();
            worst[1] = worst[1].max(rel_dev(&grav, &floats(&sample["gravity"])));
            let mut bias = vec![0.0; n];
            model.bias_torques(&mut ws, &q, &qd, &mut bias).unwrap();
            worst[2] = worst[2].max(rel_dev(&bias, &floats(&sample["nonlinear_effects"])));
            let m = model.mass_matrix(&mut ws, &q).unwrap().clone();
            let m_ref = matrix(&sample["mass_matrix"]);
            let flat: Vec<f64> = (0..n)
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .map(|(i, j)| m[(i, j)])
                .collect();
            let flat_ref: Vec<f64> = m_ref.iter().flatten().copied().collect();
            worst[3] = worst[3].max(rel_dev(&flat, &flat_ref));
        }
        eprintln!(
            "{robot}: worst relative deviation rnea {:.1e} gravity {:.1e} bias {:.1e} mass {:.1e}",
            worst[0], worst[1], worst[2], worst[3]
        );
        for (what, w) in ["rnea", "gravity", "bias", "mass matrix"].iter().zip(worst) {
            assert!(w < 1e-9, "{robot} {what}: relative deviation {w:e}");
        }
    }
}
