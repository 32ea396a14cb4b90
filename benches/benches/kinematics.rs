//! Kinematics benchmarks: FK + geometric Jacobian (and J̇) for the 7-DOF Panda and the 6-DOF
//! UR5e; one JSD and one GNA jounce-level solve.

use std::hint::black_box;
use std::path::Path;

use bahn_kinematics::nalgebra::DVector;
use bahn_kinematics::{KinematicModel, NullspaceBasis, Task, Workspace};
use criterion::{Criterion, criterion_group, criterion_main};

fn load(file: &str, base: &str, tip: &str) -> KinematicModel {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../robots")
        .join(file);
    KinematicModel::from_urdf_file(p, base, tip).expect("robot loads")
}

fn fk(c: &mut Criterion) {
    for (name, m, q) in [
        (
            "panda",
            load("panda.urdf", "base", "fer_link8"),
            vec![0.1, -0.3, 0.2, -1.8, 0.3, 1.5, 0.4],
        ),
        (
            "ur5e",
            load("ur5e.urdf", "world", "tool0"),
            vec![0.1, -1.2, 1.3, -0.4, 0.8, 0.2],
        ),
    ] {
        let mut ws = Workspace::<f64>::new(&m);
        let qd: Vec<f64> = (0..m.dof()).map(|i| 0.3 - 0.1 * i as f64).collect();
        c.bench_function(&format!("fk+jacobian/{name}"), |b| {
            b.iter(|| {
                m.forward_kinematics(&mut ws, black_box(&q)).unwrap();
                black_box(ws.jacobian()[(3, 0)])
            })
        });
        c.bench_function(&format!("fk+jacobian+jdot/{name}"), |b| {
            b.iter(|| {
                m.motion(&mut ws, &[black_box(&q), black_box(&qd)]).unwrap();
                black_box(ws.jacobian_derivative(1).unwrap()[(3, 0)])
            })
        });
        let qdd: Vec<f64> = qd.iter().map(|x| -x).collect();
        let qddd: Vec<f64> = qd.iter().map(|x| 0.5 * x).collect();
        c.bench_function(&format!("fk+jacobian..jdddot/{name}"), |b| {
            b.iter(|| {
                m.motion(&mut ws, &[black_box(&q), &qd, &qdd, &qddd])
                    .unwrap();
                black_box(ws.jacobian_derivative(3).unwrap()[(3, 0)])
            })
        });
    }
}

fn jounce(c: &mut Criterion) {
    let m = load("panda.urdf", "base", "fer_link8");
    let mut ws = Workspace::<f64>::new(&m);
    let q = DVector::from_vec(vec![0.1, -0.3, 0.2, -1.8, 0.3, 1.5, 0.4]);
    let v: Vec<DVector<f64>> = (0..4)
        .map(|k| DVector::from_fn(6, |i, _| 0.1 * (i as f64 + 1.0) / (k as f64 + 1.0)))
        .collect();
    let u: Vec<DVector<f64>> = (0..4)
        .map(|k| DVector::from_element(1, 0.2 / (k as f64 + 1.0)))
        .collect();
    c.bench_function("jsd-jounce/panda", |b| {
        b.iter(|| {
            black_box(
                m.jsd_motion(&mut ws, &Task::Pose, &[2], &q, &v, &u)
                    .unwrap(),
            )
        })
    });
    c.bench_function("gna-jounce/panda-cross-product", |b| {
        b.iter(|| {
            black_box(
                m.gna_motion(
                    &mut ws,
                    &Task::Pose,
                    &NullspaceBasis::CrossProduct,
                    &q,
                    &v,
                    &u,
                )
                .unwrap(),
            )
        })
    });
    c.bench_function("gna-jounce/panda-partition", |b| {
        b.iter(|| {
            black_box(
                m.gna_motion(
                    &mut ws,
                    &Task::Pose,
                    &NullspaceBasis::Partition(vec![2]),
                    &q,
                    &v,
                    &u,
                )
                .unwrap(),
            )
        })
    });
}

criterion_group!(benches, fk, jounce);
criterion_main!(benches);
