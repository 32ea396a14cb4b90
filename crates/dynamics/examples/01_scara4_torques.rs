//! Worked example 1: joint and motor torques of the SCARA4 along a planned motion.
//!
//! The SCARA4 of the conveyor benchmark (robots/scara4.urdf with robots/scara4.drives.toml)
//! moves from its initial configuration q0 towards a pick pose along a rest-to-rest cubic in
//! 1 s. The table lists the motor torque of every joint and the share of its limit at 11
//! instants; the largest share says whether the drives can follow the motion at those
//! instants (a check on 11 samples, not bahn-ocp's verification between them).
//!
//! Run: `cargo run --release -p bahn-dynamics --example 01_scara4_torques`

use bahn_bspline::{BSpline, KnotVector};
use bahn_dynamics::{DynamicModel, FrictionMode};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let robots = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots");
    let mut model =
        DynamicModel::from_urdf_file(format!("{robots}/scara4.urdf"), "base_link", "ee")?;
    model.load_drive_file(format!("{robots}/scara4.drives.toml"))?;

    let q0 = [-0.5, 1.0, 1.2, 1.1];
    let q1 = [0.3, 0.6, 0.9, -0.4];
    // A cubic Bézier with doubled end points: rest at both ends.
    let knots = KnotVector::open_uniform_on(3, 4, 0.0, 1.0)?;
    let ctrl: Vec<f64> = [q0, q0, q1, q1].iter().flatten().copied().collect();
    let trajectory = BSpline::new(knots, 4, ctrl)?;

    let times: Vec<f64> = (0..=10).map(|i| i as f64 / 10.0).collect();
    let torques = model.motor_torques_along(&trajectory, &times, FrictionMode::Smooth)?;
    println!(
        "{:>5} {:>28}   {:>28}",
        "t [s]", "motor torque [N m]", "share of limit [%]"
    );
    let mut worst = 0.0f64;
    for (k, t) in times.iter().enumerate() {
        let row = &torques[k * 4..(k + 1) * 4];
        let share: Vec<f64> = row
            .iter()
            .zip(model.drives())
            .map(|(m, d)| 100.0 * m.abs() / d.max_motor_torque)
            .collect();
        worst = share.iter().fold(worst, |w, s| w.max(*s));
        println!(
            "{t:>5.2} {:>6.3} {:>6.3} {:>6.3} {:>6.3}   {:>6.1} {:>6.1} {:>6.1} {:>6.1}",
            row[0], row[1], row[2], row[3], share[0], share[1], share[2], share[3]
        );
    }
    println!(
        "\nlargest share of a motor torque limit at these instants: {worst:.1} % ({})",
        if worst <= 100.0 {
            "within the limits"
        } else {
            "too fast"
        }
    );
    Ok(())
}
