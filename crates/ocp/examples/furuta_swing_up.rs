//! Furuta pendulum swing-up (thesis 4.1, Example 4.2): the boundary value problem by single
//! shooting (cosine series and 6-point B-spline input) and the minimum-∫u² swing-up by
//! multiple shooting and by trapezoidal and Hermite–Simpson collocation; then, beyond the
//! specification, every plan refined until the verifier passes (or reported not admissible),
//! each swing-up with a running cost on the arm's speed, and with a free duration and
//! `∫u² dt + 0.03 T`.
//!
//! `cargo run --release -p bahn-ocp --example furuta_swing_up`

use bahn_dynamics::DynamicModel;
use bahn_nlp::{Settings, Solver};
use bahn_ocp::furuta::{self, StateTranscriptionChoice};
use bahn_ocp::{
    AdmissiblePlan, RefineSettings, RobotStateSpace, RunningCost, SingleShootingProblem,
    VerificationReport, VerifySettings, refine_admissible_single_shooting,
    refine_admissible_state_space, verify_single_shooting, verify_state_space,
};
use nalgebra::RealField;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    let model = DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    let verbose = std::env::args().any(|a| a == "-v");
    let settings = Settings {
        print_log: verbose,
        ..Settings::default()
    };

    let p = furuta::boundary_value_problem(model.clone())?;
    let r = Solver::new(&p, settings.clone())?.solve(&p);
    let x = p.terminal_state(&r.w)?;
    println!(
        "task 1 (single shooting): {:?}, Σa² = {:.10}, {} iterations, {:.1} ms, q1(T) = {:.4}, x(T) = {x:?}",
        r.status,
        r.objective,
        r.iterations,
        r.timings.total.as_secs_f64() * 1e3,
        x[0]
    );
    println!("  {}", verified(&p, &r.w)?);
    refined_single(p, r)?;
    let p = furuta::boundary_value_problem_bspline(model.clone())?;
    let r = Solver::new(&p, settings.clone())?.solve(&p);
    let x = p.terminal_state(&r.w)?;
    println!(
        "task 1 (single shooting, 6-point B-spline from {:?}): {:?}, Σc² = {:.10}, {} iterations, {:.1} ms, q1(T) = {:.4}, c = {:?}",
        furuta::bspline_start(4),
        r.status,
        r.objective,
        r.iterations,
        r.timings.total.as_secs_f64() * 1e3,
        x[0],
        r.w
    );
    println!("  {}", verified(&p, &r.w)?);
    refined_single(p, r)?;
    let sys = furuta::system(model.clone())?;
    for choice in [
        StateTranscriptionChoice::MultipleShooting,
        StateTranscriptionChoice::Collocation,
        StateTranscriptionChoice::HermiteSimpson,
    ] {
        let p = furuta::swing_up(model.clone(), choice)?;
        let r = Solver::new(&p, settings.clone())?.solve(&p);
        let fine = furuta::resimulate_solution(&sys, &p, &r.w, 40)?;
        println!(
            "task 2 ({choice:?}): {:?}, ∫u² = {:.10}, {} iterations, {:.1} ms, q1(T) = {:.4}, fine re-simulation q2(T) = {:.2e}",
            r.status,
            r.objective,
            r.iterations,
            r.timings.total.as_secs_f64() * 1e3,
            r.w[p.state_index(100, 0)],
            fine[1]
        );
        // between the nodes: bounds on a fine grid, the integration error on every interval
        // and the open-loop re-simulation's terminal conditions
        let v = verify_state_space(&p, &r.w, &VerifySettings::default())?;
        println!("  {}", report(&v));
        // refined until the verifier passes (more RK4 steps, more intervals, a tighter solve)
        let plan = refine_admissible_state_space(p, r.clone(), &RefineSettings::default())?;
        let p = furuta::swing_up(model.clone(), choice)?;
        print_refined(&plan);
        // beyond the specification: a running cost on the arm's speed, ∫u² + 0.01 q̇₁² dt
        let q = furuta::swing_up_with_running_cost(model.clone(), choice, ArmSpeed)?;
        let rq = Solver::new(&q, settings.clone())?.solve(&q);
        let peak = |w: &[f64], idx: &dyn Fn(usize) -> usize| {
            (0..=100).map(|k| w[idx(k)].abs()).fold(0.0, f64::max)
        };
        println!(
            "task 2 + ∫0.01 q̇₁² dt ({choice:?}): {:?}, objective = {:.10}, {} iterations, {:.1} ms, largest |q̇₁| at the nodes {:.3} rad/s (task 2: {:.3})",
            rq.status,
            rq.objective,
            rq.iterations,
            rq.timings.total.as_secs_f64() * 1e3,
            peak(&rq.w, &|k| q.state_index(k, 2)),
            peak(&r.w, &|k| p.state_index(k, 2)),
        );
        // verified (not refined): beyond the specification, shown for their objectives
        println!(
            "  {}",
            report(&verify_state_space(&q, &rq.w, &VerifySettings::default())?)
        );
        // beyond the specification: a free duration, ∫u² dt + 0.03 T, from this solution
        let mut free = furuta::time_weighted_swing_up(model.clone(), choice, 0.03)?;
        let mut w0 = r.w.clone();
        w0.push(furuta::DURATION);
        free.set_initial_point(&w0)?;
        let rf = Solver::new(&free, settings.clone())?.solve(&free);
        println!(
            "task 3 ({choice:?}, free T): {:?}, ∫u² + 0.03 T = {:.10}, T = {:.6} s, {} iterations, {:.1} ms",
            rf.status,
            rf.objective,
            rf.w[rf.w.len() - 1],
            rf.iterations,
            rf.timings.total.as_secs_f64() * 1e3,
        );
        println!(
            "  {}",
            report(&verify_state_space(
                &free,
                &rf.w,
                &VerifySettings::default()
            )?)
        );
    }
    Ok(())
}

/// Refines a single-shooting solution until its verifier passes, and prints the rounds.
fn refined_single(
    p: SingleShootingProblem<RobotStateSpace>,
    r: bahn_nlp::SolveResult,
) -> bahn_ocp::Result<()> {
    let plan = refine_admissible_single_shooting(p, r, &RefineSettings::default())?;
    print_refined(&plan);
    Ok(())
}

/// A refined plan: admissible or not, the work, each round and the final report.
fn print_refined<P>(plan: &AdmissiblePlan<P>) {
    println!(
        "  refined: admissible {}, {} rounds, {} iterations, {:.0} ms, objective {:.10}",
        plan.is_admissible(),
        plan.rounds,
        plan.total_iterations,
        plan.solve_time * 1e3,
        plan.result.objective
    );
    for round in &plan.history {
        println!(
            "    {:?} after {} {:.1e}: {} iterations, {:?}",
            round.change, round.worst.kind, round.worst.worst, round.iterations, round.status
        );
    }
    println!("    {}", report(&plan.report));
}

/// The single-shooting verifier's report of `w` on the default grid, on one line.
fn verified(p: &SingleShootingProblem<RobotStateSpace>, w: &[f64]) -> bahn_ocp::Result<String> {
    Ok(report(&verify_single_shooting(
        p,
        w,
        &VerifySettings::default(),
    )?))
}

/// The verifier's largest value per kind, on one line.
fn report(v: &VerificationReport) -> String {
    let kinds: Vec<String> = v
        .violations
        .iter()
        .map(|x| format!("{} {:.1e}", x.kind, x.worst))
        .collect();
    format!("verified on {} points: {}", v.grid_points, kinds.join(", "))
}

/// `0.01 q̇₁²` (the weight in N² m² s²/rad², so that `L` is in N² m² like `u²`): the arm's speed, penalized.
struct ArmSpeed;
impl RunningCost for ArmSpeed {
    fn eval<S: RealField + Copy>(&self, x: &[S], _: &[S]) -> S {
        x[2] * x[2] * nalgebra::convert(0.01)
    }
    fn reads_states(&self) -> Option<Vec<usize>> {
        Some(vec![2]) // not the arm angle: it stays cyclic
    }
}
