//! Refinement of the SCARA4 minimum-time plans (motor-torque limits) until they verify:
//! `cargo run --release -p bahn-benches --example refine_profile -- 0.60 0.65 0.70`
//! (the Δx values in m). Solves each plan cold, then `refine_admissible`s it, and prints the
//! raw and refined durations, rounds, iterations and time, with the totals over all Δx.
use bahn_ocp::scara4::{self, Variant};
use bahn_ocp::{RefineSettings, refine_admissible};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = format!("{}/../robots", env!("CARGO_MANIFEST_DIR"));
    let model = scara4::model(&dir).expect("model");
    let (mut rounds, mut its, mut time) = (0, 0, 0.0);
    for dx in args[1..].iter().map(|s| s.parse::<f64>().unwrap()) {
        let p = scara4::problem(model.clone(), dx, Variant::Torque).expect("problem");
        let mut solver = p.solver(Default::default()).expect("solver");
        let r = solver.solve(&p);
        let raw = (r.iterations, r.objective);
        let t = std::time::Instant::now();
        let mut rs = RefineSettings::default();
        if let Some(mu) = std::env::var("BAHN_RMU").ok().and_then(|v| v.parse().ok()) {
            rs.warm_mu = mu;
        }
        let plan = refine_admissible(p, r, &rs).expect("plan");
        let dt = t.elapsed().as_secs_f64();
        println!(
            "dx {dx}: raw {} it T = {:.9}; refined: rounds {} it {} T = {:.9} (+{:.2e}) admissible {} worst {:.2e} in {:.2} s",
            raw.0,
            raw.1,
            plan.rounds,
            plan.total_iterations - raw.0,
            plan.result.objective,
            plan.result.objective / raw.1 - 1.0,
            plan.is_admissible(),
            plan.report.worst().unwrap().worst,
            dt
        );
        let tm = &plan.result.timings;
        println!(
            "  final solve: {} it, total {:.1} ms, callbacks {:.1} ms, linear algebra {:.1} ms, {} check points",
            plan.result.iterations,
            tm.total.as_secs_f64() * 1e3,
            tm.callbacks.as_secs_f64() * 1e3,
            tm.linear_algebra.as_secs_f64() * 1e3,
            plan.problem.check_points().len()
        );
        rounds += plan.rounds;
        its += plan.total_iterations - raw.0;
        time += dt;
    }
    println!("total: rounds {rounds} it {its} time {time:.2} s");
}
