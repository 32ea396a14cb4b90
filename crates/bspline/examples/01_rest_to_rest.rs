//! Worked example 1: a rest-to-rest joint motion as a constrained B-spline fit.
//!
//! A joint moves from 0 to 1 rad in 2 s, at rest at both ends (zero velocity and
//! acceleration), passing near two way-points. The curve is a cubic B-spline with 8 control
//! points fitted by constrained least squares (thesis (2.2.11)); the table lists position,
//! velocity, acceleration and jerk, and the arc length of the joint path.
//!
//! Run: `cargo run --release -p bahn-bspline --example 01_rest_to_rest`

use bahn_bspline::{ArcLength, BsplineError, ConstrainedApproximation, KnotVector};

fn main() -> Result<(), BsplineError> {
    let duration = 2.0; // s
    let knots = KnotVector::open_uniform_on(3, 8, 0.0, duration)?;
    let mut fit = ConstrainedApproximation::new(knots, 1)?;
    fit.constrain(0.0, &[0.0])?.constrain(duration, &[1.0])?;
    for order in 1..=2 {
        fit.constrain_derivative(0.0, order, &[0.0])?;
        fit.constrain_derivative(duration, order, &[0.0])?;
    }
    fit.fit(0.6, &[0.15])?.fit(1.4, &[0.85])?;
    let q = fit.solve()?;

    println!(
        "{:>6} {:>10} {:>11} {:>12} {:>12}",
        "t [s]", "q [rad]", "q' [rad/s]", "q'' [rad/s²]", "q''' [rad/s³]"
    );
    let mut ws = q.workspace();
    let mut out = [0.0; 4];
    for i in 0..=10 {
        let t = duration * i as f64 / 10.0;
        q.derivatives_into(t, 3, &mut ws, &mut out)?;
        println!(
            "{t:>6.2} {:>10.5} {:>11.5} {:>12.5} {:>12.5}",
            out[0], out[1], out[2], out[3]
        );
    }
    // For a scalar curve the arc length is the total variation: 1 rad for a monotone motion.
    let length = ArcLength::new(&q, 1e-12)?.total();
    println!("\npath length {length:.6} rad (1 rad if the motion is monotone)");
    Ok(())
}
