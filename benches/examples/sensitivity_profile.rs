//! A loop of one sensitivity method for profiling (`perf record`): the nominal solve and
//! `Sensitivity::new` once, then the method `reps` times, with the mean time per call and the
//! certified result of the last call (stationarity, largest violation, counters). Problems:
//! the thesis example (2.1.28) at p = 1 → 2.5 (`thesis`), the parametric pendulum OCP with N
//! stages at p = (1, 1) → (1.05, 1), or (`scara`) the
//! SCARA4 conveyor pick's minimum-energy plan (T = 0.5 s) at Δx = 0.80 → 0.78 m.
//!
//! `cargo run --release -p bahn-benches --example sensitivity_profile -- [N|scara|thesis] [reps] [method]`
//! (method: `iterative+` (default), `iterative`, `first-order`, `exact-warm`; the
//! environment variables `BAHN_KKT_TOL`, `BAHN_LOW_RANK` and `BAHN_BROYDEN` override
//! `SensitivitySettings::kkt_tol`, `max_low_rank_rows` and `broyden_memory`, and `BAHN_DX`
//! the SCARA4 re-plan's Δx (default 0.78 m)).

#[path = "../../crates/nlp/tests/common/param_ocp.rs"]
mod param_ocp;
#[path = "../../crates/nlp/tests/common/thesis.rs"]
mod thesis;

use bahn_nlp::sensitivity::{Sensitivity, SensitivitySettings};
use bahn_nlp::{Problem, Settings, Solver};
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let which = args.next().unwrap_or_else(|| "200".into());
    let reps: usize = args.next().map_or(10_000, |s| s.parse().expect("reps"));
    let method = args.next().unwrap_or_else(|| "iterative+".into());
    if which == "thesis" {
        run(
            &thesis::Thesis::default(),
            &[1.0],
            &[2.5],
            &which,
            reps,
            &method,
        );
    } else if which == "scara" {
        let model = bahn_ocp::scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../robots"))
            .expect("SCARA4 model");
        let variant = bahn_ocp::scara4::Variant::Energy { duration: 0.5 };
        let problem = bahn_ocp::scara4::problem(model, 0.80, variant).expect("problem");
        let p_nom = problem.spec().parameters.clone();
        let p_pert = [
            std::env::var("BAHN_DX").map_or(0.78, |s| s.parse().unwrap()),
            p_nom[1],
        ];
        run(&problem, &p_nom, &p_pert, &which, reps, &method);
    } else {
        let n: usize = which.parse().expect("N or scara");
        let problem = param_ocp::pendulum(n, 2.0, 1.0);
        run(
            &problem,
            &param_ocp::P_NOM,
            &[
                std::env::var("BAHN_P").map_or(1.05, |s| s.parse().unwrap()),
                1.0,
            ],
            &which,
            reps,
            &method,
        );
    }
}

fn run<P: Problem>(
    problem: &P,
    p_nom: &[f64],
    p_pert: &[f64],
    which: &str,
    reps: usize,
    method: &str,
) {
    let mut settings = SensitivitySettings::default();
    if let Ok(tol) = std::env::var("BAHN_KKT_TOL") {
        settings.kkt_tol = tol.parse().expect("BAHN_KKT_TOL");
    }
    if let Ok(k) = std::env::var("BAHN_LOW_RANK") {
        settings.max_low_rank_rows = k.parse().expect("BAHN_LOW_RANK");
    }
    if let Ok(k) = std::env::var("BAHN_BROYDEN") {
        settings.broyden_memory = k.parse().expect("BAHN_BROYDEN");
    }
    let mut solver = Solver::new(problem, Settings::default()).expect("solver");
    solver.set_parameters(p_nom).expect("p_nom");
    let nom = solver.solve(problem);
    assert!(nom.status.is_success(), "nominal solve: {:?}", nom.status);
    let mut s = Sensitivity::new(problem, p_nom, &nom, settings).expect("sensitivity");
    let report = s.active_set();
    println!(
        "{which}: {} variables, {} rows (constraints and bounds), {} active at the nominal solution",
        problem.num_variables(),
        report.rows.len(),
        report.rows.iter().filter(|r| r.is_active()).count()
    );
    let mut a = s.new_approximation();
    let t = Instant::now();
    for _ in 0..reps {
        match method {
            "iterative+" => s.iterative_plus(problem, p_pert, &mut a),
            "iterative" => s.iterative(problem, p_pert, &mut a),
            "first-order" => s.first_order(problem, p_pert, &mut a),
            "exact-warm" => s.exact_warm(problem, p_pert, &mut solver, &mut a),
            other => panic!("unknown method {other}"),
        }
        .expect("approximation");
        black_box(&a);
    }
    let per = t.elapsed().as_secs_f64() / reps as f64;
    println!(
        "{method} {which}: {:.2} µs per call; {:?}, admissible {}, stationarity {:.1e}, max violation {:.1e}, iterations {}, active-set changes {}, factorizations {}, solves {}",
        per * 1e6,
        a.status,
        a.admissible,
        a.stationarity,
        a.max_violation,
        a.iterations,
        a.active_set_changes,
        a.factorizations,
        a.solves,
    );
}
