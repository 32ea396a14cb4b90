//! Re-planning the SCARA4 conveyor pick with parametric sensitivities (thesis Sections 2.1.3
//! and 4.2, Tables 4.4/4.5): one exact, refined minimum-energy plan at the nominal offset
//! Δx = 0.80 m (T = 0.5 s), then, for every offset of a grid, the fast approximation of
//! `Sensitivity::approximate` (first order if admissible, else iterative+, else a warm exact
//! solve), compared with a fresh exact solve of the same transcription at that offset: which
//! method answered, its time against the exact solve's, the relative cost increase, and
//! whether the re-planned trajectory passes the fine-grid verifier (1000 points, also between
//! the check points, where the sensitivities certify nothing).
//!
//! `cargo run --release -p bahn-ocp --example scara4_replan -- [half-width] [step] [variant]`
//! (the grid Δx = 0.80 ± half-width in steps of `step`, default ± 0.10 m in 0.02 m steps;
//! `variant` `energy` (default), or `time` for the minimum-time plan with motor-torque
//! limits and `time-acc` for the one with acceleration limits). A minimum-time plan is solved
//! to 1e-12 at the nominal offset and not refined there: its degenerate solution (a linear
//! objective) needs the tight solve for its active set, a vertex, and iterative+ re-plans it
//! from the end of the directional path across the vertices (`IterativeStart`); the
//! re-planned trajectories exceed the motor torques between the check points (by 2.7e-3 of
//! the limit, as the nominal plan does) and are refined at their offset, warm from the
//! re-plan.

use std::time::Instant;

use bahn_nlp::sensitivity::{DEFAULT_ORDER, Method, Sensitivity, SensitivitySettings};
use bahn_nlp::{Settings, SolveStatus};
use bahn_ocp::scara4::{self, Variant};
use bahn_ocp::{
    RefineSettings, SplineProblem, VerifySettings, refine_admissible, solve_admissible, verify,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let half_width: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(0.10);
    let step: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(0.02);
    if !(half_width >= 0.0 && step > 0.0) {
        return Err(
            format!("need half-width ≥ 0 and step > 0, got {half_width} and {step}").into(),
        );
    }
    let variant = match args.next().as_deref() {
        None | Some("energy") => Variant::Energy { duration: 0.5 },
        Some("time") => Variant::Torque,
        Some("time-acc") => Variant::Acceleration,
        Some(other) => {
            return Err(format!("variant: energy, time or time-acc, got {other}").into());
        }
    };
    let min_time = !matches!(variant, Variant::Energy { .. });
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots");
    let model = scara4::model(dir)?;
    let dx_nom = 0.80;

    // The nominal plan: solved, then (minimum energy) refined until it verifies on the fine
    // grid. The re-planning works on that transcription (its check points included).
    let nominal = scara4::problem(model, dx_nom, variant)?;
    let (mut problem, nominal_result, rounds) = if min_time {
        // not refined: on the refined transcription (198 check points, clustered around
        // the torque peaks) iterative+ re-planned none of the offsets, and every re-plan
        // fell back to the warm exact solve
        let tight = Settings {
            tol: 1e-12,
            ..Settings::default()
        };
        let result = nominal.solver(tight)?.solve(&nominal);
        if result.status != SolveStatus::Solved {
            return Err(format!("the nominal solve: {:?}", result.status).into());
        }
        (nominal, result, 0)
    } else {
        let result = nominal.solver(Settings::default())?.solve(&nominal);
        let plan = refine_admissible(nominal, result, &RefineSettings::default())?;
        if !plan.is_admissible() {
            return Err(format!(
                "the nominal plan is not admissible: {:?}",
                plan.report.worst()
            )
            .into());
        }
        (plan.problem, plan.result, plan.rounds)
    };
    let p_nom = problem.spec().parameters.clone();
    println!(
        "nominal Δx = {dx_nom:.2} m: {} = {:.6}, {rounds} refinement rounds, {} check points",
        if min_time { "T" } else { "J_E" },
        nominal_result.objective,
        problem.check_points().len()
    );
    let t0 = Instant::now();
    let mut sens = Sensitivity::new(
        &problem,
        &p_nom,
        &nominal_result,
        SensitivitySettings::default(),
    )?;
    if min_time {
        let active = sens
            .active_set()
            .rows
            .iter()
            .filter(|r| r.is_active())
            .count();
        println!(
            "{active} active rows for {} variables (a vertex: {})",
            bahn_nlp::Problem::num_variables(&problem),
            active == bahn_nlp::Problem::num_variables(&problem)
        );
    }
    println!(
        "sensitivities at the nominal solution: {:.2} ms (once)\n",
        t0.elapsed().as_secs_f64() * 1e3
    );

    let mut exact_solver = problem.solver(Settings::default())?;
    let mut warm_solver = problem.solver(Settings::default())?;
    let mut approx = sens.new_approximation();
    println!(
        "{:>6} {:>12} {:>10} {:>10} {:>8} {:>11} {:>10} {:>10}",
        "Δx/m", "method", "t_approx", "t_exact", "ratio", "ΔJ_rel", "NLP adm.", "fine grid"
    );
    let steps = (half_width / step + 1e-9).floor() as i64;
    let (mut fast, mut total, mut ratios) = (0, 0, Vec::new());
    let mut refined_late = Vec::new();
    for k in -steps..=steps {
        let dx = dx_nom + k as f64 * step;
        let mut p = p_nom.clone();
        p[0] = dx;
        // the approximation (the planner's re-planning call)
        let t = Instant::now();
        sens.approximate(
            &problem,
            &p,
            &DEFAULT_ORDER,
            Some(&mut warm_solver),
            &mut approx,
        )?;
        let t_approx = t.elapsed().as_secs_f64();
        // a fresh exact solve of the same transcription at p, from the problem's start point
        exact_solver.set_parameters(&p)?;
        let t = Instant::now();
        let exact = exact_solver.solve(&problem);
        let t_exact = t.elapsed().as_secs_f64();
        total += 1;
        if !approx.is_success() {
            println!(
                "{dx:>6.2} {:>12} {:>10} {:>10.2} {:>8} {:>11} {:>10} {:>10}",
                "failed",
                format!("{:.3}", t_approx * 1e3),
                t_exact * 1e3,
                "-",
                format!("{:?}", approx.status),
                "-",
                "-"
            );
            continue;
        }
        let d_j = if exact.status == SolveStatus::Solved {
            let j_approx = bahn_nlp::Problem::objective(&problem, &approx.w, &p);
            format!("{:+.2e}", j_approx / exact.objective - 1.0)
        } else {
            format!("exact {:?}", exact.status)
        };
        // the re-planned trajectory on the fine grid, at the new offset
        problem.set_parameters(&p)?;
        let report = verify(&problem, &approx.w, &VerifySettings::default())?;
        let fine = if report.admissible {
            "yes".to_string()
        } else {
            // limits exceeded between the check points: refine at this offset (new check
            // points where the limits are exceeded). A converged re-plan is a KKT point of this
            // transcription: the refinement starts from it, warm from its multipliers; an
            // estimate (first order) is solved from its point first.
            let t = Instant::now();
            let settings = RefineSettings::default();
            let refined = match approx.to_solve_result(&problem, &p) {
                Some(start) => refine_admissible(
                    SplineProblem::new(problem.spec().clone())?,
                    start,
                    &settings,
                )?,
                None => solve_admissible(problem.spec().clone(), Some(&approx.w), &settings)?,
            };
            refined_late.push(format!(
                "Δx = {dx:.2} m: fine grid exceeded by {:+.1e} ({}); refined: admissible {}, {} rounds, {:.1} ms, J {:+.2e} relative to the unrefined exact solve",
                report.worst().map_or(f64::NAN, |v| v.worst),
                report.worst().map_or(String::new(), |v| v.kind.to_string()),
                refined.is_admissible(),
                refined.rounds,
                t.elapsed().as_secs_f64() * 1e3,
                refined.result.objective / exact.objective - 1.0
            ));
            "no, refined".to_string()
        };
        problem.set_parameters(&p_nom)?;
        if approx.method != Method::ExactWarm {
            fast += 1;
            ratios.push(t_exact / t_approx);
        }
        println!(
            "{dx:>6.2} {:>12} {:>10.3} {:>10.2} {:>7.1}× {:>11} {:>10} {:>10}",
            format!("{:?}", approx.method),
            t_approx * 1e3,
            t_exact * 1e3,
            t_exact / t_approx,
            d_j,
            approx.admissible,
            fine
        );
    }
    for line in &refined_late {
        println!("{line}");
    }
    ratios.sort_by(f64::total_cmp);
    let median = ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN);
    println!(
        "\n{fast} of {total} offsets re-planned without a new solve (first order, directional, QP \
         or iterative+); median speed-up over a fresh exact solve {median:.1}× (times in ms; one \
         run, not a benchmark: see `cargo xtask bench` for paired timings)"
    );
    Ok(())
}
