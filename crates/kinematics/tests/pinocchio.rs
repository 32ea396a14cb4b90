//! FK, geometric Jacobian and J̇ against Pinocchio 4.1.0 reference values (tests/data/*.json).

mod common;

use bahn_kinematics::Workspace;
use common::*;
use serde_json::Value;

fn data(name: &str) -> Value {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(format!("{name}.json"));
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn vec_of(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}
fn mat_of(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(vec_of).collect()
}

/// Returns the worst (pose, Jacobian, J̇) deviations over all samples.
fn compare(robot: &str) -> (f64, f64, f64) {
    let d = data(robot);
    let file = d["robot"].as_str().unwrap();
    let tip = d["tip_frame"].as_str().unwrap();
    let m = load(file, tip);
    let order: Vec<String> = d["joint_order"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect();
    let names: Vec<String> = m.joints().iter().map(|j| j.name.clone()).collect();
    assert_eq!(names, order, "{robot}: joint order");
    let mut ws = Workspace::new(&m);
    let (mut e_pose, mut e_jac, mut e_jd) = (0.0f64, 0.0f64, 0.0f64);
    for s in d["samples"].as_array().unwrap() {
        let q = vec_of(&s["q"]);
        let qd = vec_of(&s["qd"]);
        m.motion(&mut ws, &[&q, &qd]).unwrap();
        let pose = ws.tip_pose();
        let p = vec_of(&s["tip_position"]);
        let r = mat_of(&s["tip_rotation"]);
        for i in 0..3 {
            e_pose = e_pose.max((pose.position[i] - p[i]).abs());
            for j in 0..3 {
                e_pose = e_pose.max((pose.rotation[(i, j)] - r[i][j]).abs());
            }
        }
        let jl = mat_of(&s["jacobian_linear"]);
        let ja = mat_of(&s["jacobian_angular"]);
        let jdl = mat_of(&s["jacobian_dot_linear"]);
        let jda = mat_of(&s["jacobian_dot_angular"]);
        let jac = ws.jacobian();
        let jd = ws.jacobian_derivative(1).unwrap();
        for i in 0..3 {
            for j in 0..m.dof() {
                e_jac = e_jac.max((jac[(i, j)] - ja[i][j]).abs());
                e_jac = e_jac.max((jac[(i + 3, j)] - jl[i][j]).abs());
                e_jd = e_jd.max((jd[(i, j)] - jda[i][j]).abs());
                e_jd = e_jd.max((jd[(i + 3, j)] - jdl[i][j]).abs());
            }
        }
    }
    eprintln!("{robot}: max |Δpose| = {e_pose:.2e}, |ΔJ| = {e_jac:.2e}, |ΔJ̇| = {e_jd:.2e}");
    (e_pose, e_jac, e_jd)
}

/// Jacobians and J̇ agree with Pinocchio to ~1e-15; this is the required tolerance.
const TOL: f64 = 1e-9;
/// The stored tip poses are NOT consistent with the stored q at 1e-9: they deviate from the
/// exact FK by up to ~1.6e-5, while Pinocchio's own Jacobians in the same files (which depend on
/// the same tip position) agree with ours to 1e-15. `reference_tip_pose_is_inconsistent` shows
/// the inconsistency inside the files. Poses are therefore checked to this looser bound.
const POSE_TOL: f64 = 5e-5;

/// For a first joint whose axis is the base z axis through the origin (Panda, UR5e), the
/// reference's own Jacobian column 1 must be (−p_y, p_x, 0) of the tip position p. In the stored
/// data it is not, at the 1e-7..1e-6 level: the tip poses were not computed at the stored q.
#[test]
fn reference_tip_pose_is_inconsistent() {
    for robot in ["panda", "ur5e"] {
        let d = data(robot);
        let mut worst = 0.0f64;
        for s in d["samples"].as_array().unwrap() {
            let p = vec_of(&s["tip_position"]);
            let jl = mat_of(&s["jacobian_linear"]);
            worst = worst
                .max((jl[0][0] + p[1]).abs())
                .max((jl[1][0] - p[0]).abs());
        }
        eprintln!("{robot}: reference-internal |J_col1 - z × p| = {worst:.1e}");
        assert!(
            worst > 1e-7,
            "{robot}: the reference became consistent ({worst:e}); tighten POSE_TOL"
        );
    }
}

#[test]
fn panda_matches_pinocchio() {
    let (a, b, c) = compare("panda");
    assert!(a < POSE_TOL && b < TOL && c < TOL, "{a:e} {b:e} {c:e}");
}
#[test]
fn ur5e_matches_pinocchio() {
    let (a, b, c) = compare("ur5e");
    assert!(a < POSE_TOL && b < TOL && c < TOL, "{a:e} {b:e} {c:e}");
}
#[test]
fn iiwa14_matches_pinocchio() {
    let (a, b, c) = compare("iiwa14");
    assert!(a < POSE_TOL && b < TOL && c < TOL, "{a:e} {b:e} {c:e}");
}
#[test]
fn tx90l_matches_pinocchio() {
    let (a, b, c) = compare("tx90l");
    assert!(a < POSE_TOL && b < TOL && c < TOL, "{a:e} {b:e} {c:e}");
}
#[test]
fn tx90l_on_rail_matches_pinocchio() {
    let (a, b, c) = compare("tx90l_on_rail");
    assert!(a < POSE_TOL && b < TOL && c < TOL, "{a:e} {b:e} {c:e}");
}
