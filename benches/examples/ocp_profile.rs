//! Profiling driver for the SCARA4 derivative callbacks:
//! `cargo run --release -p bahn-benches --example ocp_profile -- hessian 2000`
//! (`hessian`, `jacobian` or `solve` of SCARA4 — a third argument `acc` or `energy` picks
//! that variant instead of the torque one — `furuta-hessian`, `furuta-jacobian` or
//! `furuta-solve` of the multiple-shooting swing-up, and a repeat count). Prints the mean time
//! per call. Environment: `BAHN_LINEAR_SOLVER=condensed|sparse` picks the KKT path,
//! `BAHN_SKIP_UNPERTURBED=0` the published inertia correction (δ_w = 0 tried first in every
//! iteration), `BAHN_BARRIER=adaptive` the adaptive barrier strategy, `BAHN_LOG=1` the solver's
//! iteration log.

use bahn_dynamics::DynamicModel;
use bahn_nlp::{Problem, Settings};
use bahn_ocp::scara4::{self, Variant};
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map_or("hessian", String::as_str).to_string();
    let reps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let dir = format!("{}/../robots", env!("CARGO_MANIFEST_DIR"));
    let model = scara4::model(&dir).expect("SCARA4 model");
    if what.starts_with("furuta") {
        furuta(&what, reps, &dir);
        return;
    }
    let variant = match args.get(3).map(String::as_str) {
        Some("acc") => Variant::Acceleration,
        Some("energy") => Variant::Energy { duration: 0.43 },
        _ => Variant::Torque,
    };
    let p = scara4::problem(model, 0.8, variant).expect("problem");
    let (n, m) = (p.num_variables(), p.num_constraints());
    let mut w = vec![0.0; n];
    p.initial_point(&mut w);
    let params = p.spec().parameters.clone();
    let mut jac = vec![0.0; p.jacobian_structure().len()];
    let mut hess = vec![0.0; p.hessian_structure().len()];
    let lambda = vec![0.5; m];
    let start = Instant::now();
    for _ in 0..reps {
        match what.as_str() {
            "jacobian" => p.jacobian_values(&w, &params, &mut jac),
            "solve" => {
                let mut solver = p.solver(settings()).expect("solver");
                let s = solver.solve(&p);
                if reps == 1 {
                    println!(
                        "{:?} after {} iterations ({} factorizations), T = {}, linear algebra {:.1} ms",
                        s.status,
                        s.iterations,
                        s.factorizations,
                        s.objective,
                        s.timings.linear_algebra.as_secs_f64() * 1e3
                    );
                }
                black_box(s.objective);
            }
            _ => p.hessian_values(&w, &params, 1.0, &lambda, &mut hess),
        }
        black_box((&jac, &hess));
    }
    let dt = start.elapsed().as_secs_f64() / reps as f64;
    println!("{what}: {:.3} µs per call", dt * 1e6);
}

fn furuta(what: &str, reps: usize, dir: &str) {
    use bahn_ocp::furuta::{self, StateTranscriptionChoice};
    let model =
        DynamicModel::from_urdf_file(format!("{dir}/furuta.urdf"), "base_link", "pendulum_tip")
            .expect("robot");
    let p = furuta::swing_up(model, StateTranscriptionChoice::MultipleShooting).expect("problem");
    let (n, m) = (p.num_variables(), p.num_constraints());
    let mut w = vec![0.0; n];
    p.initial_point(&mut w);
    for (k, x) in w.iter_mut().enumerate() {
        *x += 0.01 * ((k as f64) * 0.7).sin();
    }
    let mut jac = vec![0.0; p.jacobian_structure().len()];
    let mut hess = vec![0.0; p.hessian_structure().len()];
    let lambda = vec![0.5; m];
    let start = Instant::now();
    for _ in 0..reps {
        match what {
            "furuta-jacobian" => p.jacobian_values(&w, &[], &mut jac),
            "furuta-solve" => {
                let mut solver = bahn_nlp::Solver::new(&p, settings()).expect("solver");
                let s = solver.solve(&p);
                if reps == 1 {
                    println!(
                        "{:?} after {} iterations, J = {}",
                        s.status, s.iterations, s.objective
                    );
                }
            }
            _ => p.hessian_values(&w, &[], 1.0, &lambda, &mut hess),
        }
        black_box((&jac, &hess));
    }
    let dt = start.elapsed().as_secs_f64() / reps as f64;
    println!("{what}: {:.3} µs per call", dt * 1e6);
}

/// Default settings; `BAHN_LINEAR_SOLVER=condensed` (or `sparse`) picks the KKT backend.
fn settings() -> Settings {
    let linear_solver = match std::env::var("BAHN_LINEAR_SOLVER").as_deref() {
        Ok("condensed") => bahn_nlp::LinearSolver::Condensed,
        Ok("sparse") => bahn_nlp::LinearSolver::Sparse,
        _ => bahn_nlp::LinearSolver::Auto,
    };
    let barrier = match std::env::var("BAHN_BARRIER").as_deref() {
        Ok("adaptive") => bahn_nlp::BarrierStrategy::Adaptive,
        _ => bahn_nlp::BarrierStrategy::Monotone,
    };
    Settings {
        linear_solver,
        barrier,
        skip_unperturbed_trial: std::env::var("BAHN_SKIP_UNPERTURBED").as_deref() != Ok("0"),
        print_log: std::env::var("BAHN_LOG").is_ok(),
        ..Settings::default()
    }
}
