//! UR5e rest-to-rest minimum time: kinematic limits only for N_CP = 10, 20, 40 against the
//! exact jerk-limited optimum of Ruckig (`benches/peers/reference/ur5e_ruckig.json`), then
//! with the URDF's joint-torque limits added.
//!
//! `cargo run --release -p bahn-ocp --example ur5e_point_to_point`

use bahn_dynamics::DynamicModel;
use bahn_ocp::{RefineSettings, solve_admissible, ur5e};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let model = DynamicModel::from_urdf_file(format!("{root}/robots/ur5e.urdf"), "world", "tool0")?;
    let reference: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(format!(
        "{root}/benches/peers/reference/ur5e_ruckig.json"
    ))?)?;
    let t_ruckig = reference["duration_s"].as_f64().ok_or("no duration")?;
    println!("Ruckig (exact, jerk-limited): T = {t_ruckig:.6} s");
    for (ncp, torque) in [(10, false), (20, false), (40, false), (20, true)] {
        let plan = solve_admissible(
            ur5e::spec(model.clone(), ncp, torque)?,
            None,
            &RefineSettings::default(),
        )?;
        let t = plan.result.objective;
        println!(
            "N_CP = {ncp:2}{}: T = {t:.6} s (+{:.2} % over Ruckig), {:?}, admissible {}, {} iterations, {} rounds, {:.1} ms, worst {:+.2e}",
            if torque { " + torque" } else { "" },
            100.0 * (t / t_ruckig - 1.0),
            plan.result.status,
            plan.is_admissible(),
            plan.total_iterations,
            plan.rounds,
            plan.solve_time * 1e3,
            plan.report.worst().map_or(0.0, |v| v.worst)
        );
    }
    Ok(())
}
