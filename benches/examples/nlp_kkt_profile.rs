//! Per-iteration linear-algebra cost of the interior-point solver on the SCARA4 conveyor
//! minimum-time problem (Δx = 0.80), acceleration and motor-torque variants: full solves
//! (`SolveResult::timings.linear_algebra` / iterations) and, on the solver's own KKT pattern
//! (primal variables plus one slack per inequality row), the cost of one
//! assemble + factor + refined solve.
//!
//! `CARGO_BUILD_JOBS=1 cargo run --release -p bahn-benches --example nlp_kkt_profile [-- reps]`
//! (with `NLP_KKT_PROFILE_LOG=1` also the iteration logs).

use bahn_dynamics::DynamicModel;
use bahn_nlp::kkt::{KktBackend, KktSystem};
use bahn_nlp::{Problem, Settings};
use bahn_ocp::SplineProblem;
use bahn_ocp::scara4::{self, Variant};
use std::hint::black_box;
use std::time::{Duration, Instant};

fn model() -> DynamicModel {
    scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../robots")).expect("SCARA4 model")
}

/// The KKT system the solver builds for `p`, assembled at the initial point with a unit
/// barrier diagonal.
fn kkt_at_start(p: &SplineProblem) -> KktSystem {
    let (n, m) = (p.num_variables(), p.num_constraints());
    let mut wl = vec![f64::NEG_INFINITY; n];
    let mut wu = vec![f64::INFINITY; n];
    let mut gl = vec![f64::NEG_INFINITY; m];
    let mut gu = vec![f64::INFINITY; m];
    p.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
    let slack: Vec<usize> = (0..m).filter(|&i| gl[i] != gu[i]).collect();
    let nt = n + slack.len();
    let mut jac_s = p.jacobian_structure();
    let nnz_j = jac_s.len();
    for (k, &i) in slack.iter().enumerate() {
        jac_s.push((i, n + k));
    }
    let hess_s = p.hessian_structure();
    let params = p.spec().parameters.clone();
    let mut w = vec![0.0; n];
    p.initial_point(&mut w);
    let mut jac = vec![-1.0; jac_s.len()];
    p.jacobian_values(&w, &params, &mut jac[..nnz_j]);
    let mut hess = vec![0.0; hess_s.len()];
    p.hessian_values(&w, &params, 1.0, &vec![0.1; m], &mut hess);
    let mut kkt = KktSystem::new(nt, m, &hess_s, &jac_s, KktBackend::Sparse).expect("kkt");
    kkt.assemble(&hess, &jac, &vec![1.0; nt]);
    kkt
}

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("reps"))
        .unwrap_or(5);
    for (variant, label) in [(Variant::Acceleration, "acc"), (Variant::Torque, "torque")] {
        let p = scara4::problem(model(), 0.8, variant).expect("problem");
        let mut best = Duration::MAX;
        let mut iters = 0;
        let mut obj = 0.0;
        for _ in 0..reps {
            let mut solver = p.solver(Settings::default()).expect("solver");
            let r = solver.solve(&p);
            iters = r.iterations;
            obj = r.objective;
            best = best.min(r.timings.linear_algebra);
            if std::env::var_os("NLP_KKT_PROFILE_LOG").is_some() {
                for l in solver.iteration_log() {
                    println!(
                        "{label} {:3} {:+.10e} {:.3e} {:.3e} {:6.2} {:.4} {:.4} {} {}",
                        l.iter,
                        l.objective,
                        l.inf_pr,
                        l.inf_du,
                        l.lg_rg,
                        l.alpha_du,
                        l.alpha_pr,
                        l.ls,
                        l.tag
                    );
                }
            }
        }
        let mut kkt = kkt_at_start(&p);
        let dim = kkt.dim();
        let mut rhs = vec![0.0; dim];
        let k_reps = 200;
        let mut inertia = kkt.factor(1e-4, 0.0);
        let t = Instant::now();
        for _ in 0..k_reps {
            inertia = kkt.factor(1e-4, 0.0);
            rhs.iter_mut()
                .enumerate()
                .for_each(|(i, v)| *v = (i % 7) as f64 - 3.0);
            black_box(kkt.solve(&mut rhs, 10));
        }
        let per_factor = t.elapsed() / k_reps as u32;
        println!(
            "{label:>6}: n {} m {} kkt dim {dim} nnz(K) {}: {iters} iterations, objective {obj:.6}, \
             linear algebra {:.2} ms total, {:.3} ms/iteration (best of {reps}); \
             one factor+solve {:.3} ms, inertia {inertia:?}",
            p.num_variables(),
            p.num_constraints(),
            kkt.nnz(),
            best.as_secs_f64() * 1e3,
            best.as_secs_f64() * 1e3 / iters.max(1) as f64,
            per_factor.as_secs_f64() * 1e3,
        );
    }
}
