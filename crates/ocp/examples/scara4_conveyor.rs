//! The SCARA4 conveyor pick (thesis Examples 4.3/4.4): minimum time with acceleration limits,
//! with motor-torque limits, and minimum energy, for one `Δx` (m, first argument, default 0.8).
//!
//! `cargo run --release -p bahn-ocp --example scara4_conveyor -- 0.8`

use bahn_nlp::Settings;
use bahn_ocp::scara4::{self, Variant};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dx: f64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(0.8);
    let verbose = std::env::args().any(|a| a == "-v");
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots");
    let model = scara4::model(dir)?;
    let mut t_min = 0.0;
    for variant in [
        Variant::Acceleration,
        Variant::Torque,
        Variant::Energy { duration: 0.0 },
    ] {
        let variant = match variant {
            Variant::Energy { .. } => Variant::Energy {
                duration: 1.5 * t_min,
            },
            v => v,
        };
        let p = scara4::problem(model.clone(), dx, variant)?;
        let settings = Settings {
            print_log: verbose,
            ..Settings::default()
        };
        let mut solver = p.solver(settings)?;
        let r = solver.solve(&p);
        if variant == Variant::Torque {
            t_min = r.objective;
        }
        println!(
            "{variant:?}: status {:?}, objective {:.6}, {} iterations, {:.2} ms (callbacks {:.2} ms, linear algebra {:.2} ms)",
            r.status,
            r.objective,
            r.iterations,
            r.timings.total.as_secs_f64() * 1e3,
            r.timings.callbacks.as_secs_f64() * 1e3,
            r.timings.linear_algebra.as_secs_f64() * 1e3
        );
        let report = bahn_ocp::verify(&p, &r.w, &Default::default())?;
        for v in &report.violations {
            println!(
                "    {:<60} {:+.3e} at t = {:.4} s (index {})",
                v.kind, v.worst, v.time, v.index
            );
        }
        // Refine the solved plan until it verifies (no new solve from the default barrier).
        let (raw_iterations, raw_time) = (r.iterations, r.timings.total.as_secs_f64());
        let plan = bahn_ocp::refine_admissible(p, r, &Default::default())?;
        println!(
            "  refined: admissible {}, objective {:.6}, {} rounds, {} check points, {} more iterations, {:.1} ms more, worst {:+.2e}",
            plan.is_admissible(),
            plan.result.objective,
            plan.rounds,
            plan.problem.check_points().len(),
            plan.total_iterations - raw_iterations,
            (plan.solve_time - raw_time) * 1e3,
            plan.report.worst().map_or(0.0, |v| v.worst)
        );
        for (k, round) in plan.history.iter().enumerate() {
            println!(
                "    round {}: worst {} {:+.2e}, {:?}, {} iterations, {:?}, objective {:.6}",
                k + 1,
                round.worst.kind,
                round.worst.worst,
                round.change,
                round.iterations,
                round.status,
                round.objective
            );
        }
    }
    Ok(())
}
