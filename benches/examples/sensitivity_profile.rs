//! A loop of one sensitivity method on the parametric pendulum OCP, for profiling
//! (`perf record`): the nominal solve and `Sensitivity::new` once, then the method
//! `reps` times at p = (1, 1) → (1.05, 1), with the mean time per call and the
//! certified result of the last call (stationarity, largest violation, counters).
//!
//! `cargo run --release -p bahn-benches --example sensitivity_profile -- [N] [reps] [method]`
//! (method: `iterative+` (default), `iterative`, `first-order`, `exact-warm`; the
//! environment variable `BAHN_KKT_TOL` overrides `SensitivitySettings::kkt_tol`).

#[path = "../../crates/nlp/tests/common/param_ocp.rs"]
mod param_ocp;

use bahn_nlp::sensitivity::{Sensitivity, SensitivitySettings};
use bahn_nlp::{Settings, Solver};
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map_or(200, |s| s.parse().expect("N"));
    let reps: usize = args.next().map_or(10_000, |s| s.parse().expect("reps"));
    let method = args.next().unwrap_or_else(|| "iterative+".into());
    let mut settings = SensitivitySettings::default();
    if let Ok(tol) = std::env::var("BAHN_KKT_TOL") {
        settings.kkt_tol = tol.parse().expect("BAHN_KKT_TOL");
    }
    let problem = param_ocp::pendulum(n, 2.0, 1.0);
    let mut solver = Solver::new(&problem, Settings::default()).expect("solver");
    solver.set_parameters(&param_ocp::P_NOM).expect("p_nom");
    let nom = solver.solve(&problem);
    assert!(nom.status.is_success(), "nominal solve: {:?}", nom.status);
    let mut s = Sensitivity::new(&problem, &param_ocp::P_NOM, &nom, settings).expect("sensitivity");
    let p_pert = [1.05, 1.0];
    let mut a = s.new_approximation();
    let t = Instant::now();
    for _ in 0..reps {
        match method.as_str() {
            "iterative+" => s.iterative_plus(&problem, &p_pert, &mut a),
            "iterative" => s.iterative(&problem, &p_pert, &mut a),
            "first-order" => s.first_order(&problem, &p_pert, &mut a),
            "exact-warm" => s.exact_warm(&problem, &p_pert, &mut solver, &mut a),
            other => panic!("unknown method {other}"),
        }
        .expect("approximation");
        black_box(&a);
    }
    let per = t.elapsed().as_secs_f64() / reps as f64;
    println!(
        "{method} N={n}: {:.2} µs per call; {:?}, admissible {}, stationarity {:.1e}, max violation {:.1e}, iterations {}, active-set changes {}, factorizations {}, solves {}",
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
