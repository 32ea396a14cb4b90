//! bahn-ocp benchmarks: the SCARA4 conveyor minimum-time solve (Δx = 0.80, motor-torque
//! variant, cold start from the specification's initial guess) and the evaluation of all
//! derivatives of that problem at one point (f, ∇f, g, the sparse Jacobian and the Hessian of
//! the Lagrangian); the solve also with the published inertia correction as a baseline in the
//! same run. Peer: `benches/peers/casadi_scara4.py` (CasADi + Ipopt on the identical
//! formulation).

use bahn_dynamics::DynamicModel;
use bahn_nlp::{Problem, Settings};
use bahn_ocp::furuta::{self, StateTranscriptionChoice};
use bahn_ocp::scara4::{self, Variant};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn model() -> DynamicModel {
    scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../robots")).expect("SCARA4 model")
}

fn benches(c: &mut Criterion) {
    for (variant, label) in [(Variant::Acceleration, "acc"), (Variant::Torque, "torque")] {
        let p = scara4::problem(model(), 0.8, variant).expect("problem");
        let mut group = c.benchmark_group("ocp");
        group.sample_size(10);
        group.bench_function(format!("scara4 min-time {label} dx=0.80 solve"), |b| {
            b.iter(|| {
                let mut solver = p.solver(Settings::default()).expect("solver");
                black_box(solver.solve(&p).objective)
            })
        });
        // Baseline in the same run: the published inertia correction (δ_w = 0 tried first in
        // every iteration).
        let published = Settings {
            skip_unperturbed_trial: false,
            ..Settings::default()
        };
        group.bench_function(
            format!("scara4 min-time {label} dx=0.80 solve, published inertia correction"),
            |b| {
                b.iter(|| {
                    let mut solver = p.solver(published.clone()).expect("solver");
                    black_box(solver.solve(&p).objective)
                })
            },
        );
        group.finish();
        let (n, m) = (p.num_variables(), p.num_constraints());
        let mut w = vec![0.0; n];
        p.initial_point(&mut w);
        let params = p.spec().parameters.clone();
        let (mut grad, mut g) = (vec![0.0; n], vec![0.0; m]);
        let mut jac = vec![0.0; p.jacobian_structure().len()];
        let mut hess = vec![0.0; p.hessian_structure().len()];
        let lambda = vec![0.5; m];
        c.bench_function(&format!("ocp/scara4 {label} hessian at one point"), |b| {
            b.iter(|| {
                p.hessian_values(&w, &params, 1.0, &lambda, &mut hess);
                black_box(hess[0])
            })
        });
        c.bench_function(&format!("ocp/scara4 {label} jacobian at one point"), |b| {
            b.iter(|| {
                p.jacobian_values(&w, &params, &mut jac);
                black_box(jac[0])
            })
        });
        c.bench_function(
            &format!("ocp/scara4 {label} all derivatives at one point"),
            |b| {
                b.iter(|| {
                    let f = p.objective(&w, &params);
                    p.gradient(&w, &params, &mut grad);
                    p.constraints(&w, &params, &mut g);
                    p.jacobian_values(&w, &params, &mut jac);
                    p.hessian_values(&w, &params, 1.0, &lambda, &mut hess);
                    black_box((f, hess[0]))
                })
            },
        );
    }
}

fn furuta(c: &mut Criterion) {
    let path = format!("{}/../robots/furuta.urdf", env!("CARGO_MANIFEST_DIR"));
    let model = DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip").expect("robot");
    let p = furuta::swing_up(model, StateTranscriptionChoice::MultipleShooting).expect("problem");
    let (n, m) = (p.num_variables(), p.num_constraints());
    let mut w = vec![0.0; n];
    p.initial_point(&mut w);
    for (k, x) in w.iter_mut().enumerate() {
        *x += 0.01 * ((k as f64) * 0.7).sin();
    }
    let mut hess = vec![0.0; p.hessian_structure().len()];
    let lambda = vec![0.5; m];
    c.bench_function("ocp/furuta multiple shooting hessian at one point", |b| {
        b.iter(|| {
            p.hessian_values(&w, &[], 1.0, &lambda, &mut hess);
            black_box(hess[0])
        })
    });
}

criterion_group!(ocp, benches, furuta);
criterion_main!(ocp);
