//! bahn-dynamics benchmarks: RNEA and CRBA for the UR5e (6 DOF) and the Panda (7 DOF), and
//! RNEA with exact first derivatives w.r.t. (q, q̇, q̈) through num-dual (one pass with a
//! 3n-direction dual vector). Peer: `benches/peers/pinocchio_dynamics.py`.

use bahn_dynamics::{AbaWorkspace, DynamicModel, InertiaCheck, Workspace};
use bahn_kinematics::KinematicModel;
use criterion::{Criterion, criterion_group, criterion_main};
use num_dual::DualSVec64;
use std::hint::black_box;

fn robot(name: &str, root: &str, tip: &str) -> DynamicModel {
    let path = format!("{}/../robots/{name}.urdf", env!("CARGO_MANIFEST_DIR"));
    let kin = KinematicModel::from_urdf_file(path, root, tip).expect("robot loads");
    DynamicModel::with_check(kin, InertiaCheck::SemiDefinite).expect("valid model")
}

/// The state the peer script uses too: q_i = 0.1 (i + 1), q̇_i = 0.2, q̈_i = −0.3.
fn state(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    (
        (0..n).map(|i| 0.1 * (i + 1) as f64).collect(),
        vec![0.2; n],
        vec![-0.3; n],
    )
}

fn derivative_bench<const D: usize>(c: &mut Criterion, label: &str, model: &DynamicModel) {
    let n = model.dof();
    let (q, qd, qdd) = state(n);
    let seed = |values: &[f64], offset: usize| -> Vec<DualSVec64<D>> {
        values
            .iter()
            .enumerate()
            .map(|(i, &v)| DualSVec64::<D>::from(v).derivative(offset + i))
            .collect()
    };
    let (qx, qdx, qddx) = (seed(&q, 0), seed(&qd, n), seed(&qdd, 2 * n));
    let mut ws = Workspace::<DualSVec64<D>>::new(model);
    let mut tau = vec![DualSVec64::<D>::from(0.0); n];
    c.bench_function(
        &format!("dynamics/{label} rnea + d/d(q, qd, qdd) (num-dual)"),
        |b| {
            b.iter(|| {
                model
                    .rnea(&mut ws, black_box(&qx), &qdx, &qddx, &mut tau)
                    .expect("sizes match");
                black_box(&tau);
            })
        },
    );
}

fn bench(c: &mut Criterion) {
    let ur5e = robot("ur5e", "world", "tool0");
    let panda = robot("panda", "base", "fer_link8");
    for (label, model) in [("ur5e", &ur5e), ("panda", &panda)] {
        let n = model.dof();
        let (q, qd, qdd) = state(n);
        let mut ws = Workspace::<f64>::new(model);
        let mut tau = vec![0.0; n];
        c.bench_function(&format!("dynamics/{label} rnea"), |b| {
            b.iter(|| {
                model
                    .rnea(&mut ws, black_box(&q), &qd, &qdd, &mut tau)
                    .expect("sizes match");
                black_box(&tau);
            })
        });
        // The gradient of λᵀτ in (q, q̇, q̈) by the adjoint sweep (compare with "rnea" and with
        // the forward-mode "rnea + d_d(q, qd, qdd) (num-dual)" of all 3n directions).
        let lambda = vec![0.7; n];
        let (mut gq, mut gqd, mut gqdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        c.bench_function(
            &format!("dynamics/{label} rnea adjoint (gradient of λᵀτ)"),
            |b| {
                b.iter(|| {
                    model
                        .rnea_adjoint(
                            &mut ws,
                            black_box(&q),
                            &qd,
                            &qdd,
                            &lambda,
                            &mut gq,
                            &mut gqd,
                            &mut gqdd,
                        )
                        .expect("sizes match");
                    black_box((&gq, &gqd, &gqdd));
                })
            },
        );
        c.bench_function(&format!("dynamics/{label} crba"), |b| {
            b.iter(|| {
                black_box(
                    model
                        .mass_matrix(&mut ws, black_box(&q))
                        .expect("sizes match"),
                );
            })
        });
        let torque = vec![1.0; n];
        let mut qdd_out = vec![0.0; n];
        c.bench_function(
            &format!("dynamics/{label} forward dynamics (crba + cholesky)"),
            |b| {
                b.iter(|| {
                    model
                        .forward_dynamics(&mut ws, black_box(&q), &qd, &torque, &mut qdd_out)
                        .expect("sizes match");
                    black_box(&qdd_out);
                })
            },
        );
        let mut aba = AbaWorkspace::<f64>::new(model);
        c.bench_function(&format!("dynamics/{label} forward dynamics (aba)"), |b| {
            b.iter(|| {
                model
                    .forward_dynamics_aba(&mut aba, black_box(&q), &qd, &torque, &mut qdd_out)
                    .expect("sizes match");
                black_box(&qdd_out);
            })
        });
    }
    derivative_bench::<18>(c, "ur5e", &ur5e);
    derivative_bench::<21>(c, "panda", &panda);
}

criterion_group!(benches, bench);
criterion_main!(benches);
