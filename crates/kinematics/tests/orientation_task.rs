//! Orientation representations, orientation error, task selection, manipulability gradient,
//! work-space sampling.

mod common;

use bahn_kinematics::*;
use common::*;
use nalgebra::{Matrix3, Rotation3, Vector3};

fn random_rotation(rng: &mut Rng) -> Matrix3<f64> {
    let axis = Vector3::new(
        rng.uniform(-1.0, 1.0),
        rng.uniform(-1.0, 1.0),
        rng.uniform(-1.0, 1.0),
    );
    Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), rng.uniform(-3.1, 3.1))
        .into_inner()
}

#[test]
fn all_24_sequences_round_trip_and_rates() {
    let mut rng = Rng(3);
    let mut count = 0;
    for frame in [AxesFrame::Moving, AxesFrame::Fixed] {
        for s in RotationSequence::all(frame) {
            count += 1;
            for _ in 0..50 {
                let r = random_rotation(&mut rng);
                let a = s.from_matrix(&r, 1e-9);
                assert!(!a.singular);
                let back = s.to_matrix(&a.angles);
                assert!((back - r).amax() < 1e-12, "{s:?}: {:e}", (back - r).amax());
                // angles → matrix → angles
                let ang = [
                    rng.uniform(-3.0, 3.0),
                    if s.is_proper_euler() {
                        rng.uniform(0.2, 2.9)
                    } else {
                        rng.uniform(-1.4, 1.4)
                    },
                    rng.uniform(-3.0, 3.0),
                ];
                let a2 = s.from_matrix(&s.to_matrix(&ang), 1e-9).angles;
                for k in 0..3 {
                    assert!((a2[k] - ang[k]).abs() < 1e-10, "{s:?} {ang:?} {a2:?}");
                }
                // ω = E φ̇ against d/dt R Rᵀ by central differences.
                let rates = [
                    rng.uniform(-1.0, 1.0),
                    rng.uniform(-1.0, 1.0),
                    rng.uniform(-1.0, 1.0),
                ];
                let h = 1e-6;
                let rp = s.to_matrix(&[
                    ang[0] + h * rates[0],
                    ang[1] + h * rates[1],
                    ang[2] + h * rates[2],
                ]);
                let rm = s.to_matrix(&[
                    ang[0] - h * rates[0],
                    ang[1] - h * rates[1],
                    ang[2] - h * rates[2],
                ]);
                let w = (rp - rm) / (2.0 * h) * s.to_matrix(&ang).transpose();
                let wfd = Vector3::new(
                    w[(2, 1)] - w[(1, 2)],
                    w[(0, 2)] - w[(2, 0)],
                    w[(1, 0)] - w[(0, 1)],
                ) * 0.5;
                let wan = s.angular_velocity(&ang, &rates);
                assert!((wan - wfd).amax() < 1e-8, "{s:?}");
                let back = s.angle_rates(&ang, &wan, 1e-9).unwrap();
                for k in 0..3 {
                    assert!((back[k] - rates[k]).abs() < 1e-9);
                }
            }
            // Singularity: middle angle at the singular value.
            let mid = if s.is_proper_euler() {
                0.0
            } else {
                std::f64::consts::FRAC_PI_2
            };
            let r = s.to_matrix(&[0.4, mid, -0.2]);
            let a = s.from_matrix(&r, 1e-8);
            assert!(a.singular, "{s:?}");
            assert!((s.to_matrix(&a.angles) - r).amax() < 1e-7, "{s:?}");
            assert!(
                s.angle_rates(&[0.4, mid, -0.2], &Vector3::x(), 1e-9)
                    .is_err()
            );
        }
    }
    assert_eq!(count, 24);
}

#[test]
fn quaternion_round_trip() {
    let mut rng = Rng(8);
    for _ in 0..100 {
        let r = random_rotation(&mut rng);
        let q = quaternion_from_matrix(&r);
        assert!((matrix_from_quaternion(&q) - r).amax() < 1e-14);
    }
}

#[test]
fn orientation_error_is_axis_times_sine() {
    let mut rng = Rng(4);
    for _ in 0..100 {
        let r = random_rotation(&mut rng);
        let axis = nalgebra::Unit::new_normalize(Vector3::new(
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
        ));
        let th = rng.uniform(-1.5, 1.5);
        let rd = Rotation3::from_axis_angle(&axis, th).into_inner() * r;
        let e = orientation_error(&r, &rd);
        assert!((e - axis.into_inner() * th.sin()).amax() < 1e-14);
    }
}

#[test]
fn task_jacobians_match_finite_differences_of_task_errors() {
    // d/dq of the task error at the desired pose = −J_task (the error is desired − actual).
    // Planar tasks belong to planar robots (φ is the integral of ω_z only there).
    let panda = load("panda.urdf", "fer_link8");
    let scara = load("scara4.urdf", "ee");
    let mut rng = Rng(12);
    let tasks = [
        (&panda, Task::Pose),
        (&panda, Task::Position),
        (&scara, Task::PlanarPosition),
        (&scara, Task::PlanarPose),
        (
            &panda,
            Task::PositionAxis {
                tool_axis: Vector3::z(),
            },
        ),
        (
            &panda,
            Task::PositionAxis {
                tool_axis: Vector3::new(1.0, 1.0, 0.0),
            },
        ),
    ];
    for (m, task) in tasks {
        let mut ws = Workspace::<f64>::new(m);
        let q: Vec<f64> = (0..m.dof()).map(|_| rng.uniform(-1.5, 1.5)).collect();
        m.forward_kinematics(&mut ws, &q).unwrap();
        let pose = ws.tip_pose();
        let jt = task.jacobian(&pose, ws.jacobian());
        assert_eq!(jt.nrows(), task.dim());
        let h = 1e-6;
        for j in 0..m.dof() {
            let mut qp = q.clone();
            qp[j] += h;
            let mut qm = q.clone();
            qm[j] -= h;
            let ep = task.error(&m.tip_pose(&qp).unwrap(), &pose);
            let em = task.error(&m.tip_pose(&qm).unwrap(), &pose);
            let fd = (ep - em) / (2.0 * h);
            for i in 0..task.dim() {
                assert!(
                    (fd[i] + jt[(i, j)]).abs() < 1e-8,
                    "{task:?} row {i} col {j}: {} vs {}",
                    fd[i],
                    -jt[(i, j)]
                );
            }
        }
        assert!(task.error(&pose, &pose).amax() < 1e-15);
    }
}

#[test]
fn manipulability_gradient_matches_finite_differences() {
    for (file, tip, task) in [
        ("panda.urdf", "fer_link8", Task::Pose),
        ("ur5e.urdf", "tool0", Task::Position),
        ("scara4.urdf", "ee", Task::PlanarPosition),
    ] {
        let m = load(file, tip);
        let mut ws = Workspace::<f64>::new(&m);
        let mut rng = Rng(21);
        for _ in 0..5 {
            let q: Vec<f64> = (0..m.dof()).map(|_| rng.uniform(-1.5, 1.5)).collect();
            let (w, g) = m.manipulability_gradient(&mut ws, &task, &q).unwrap();
            assert!(w > 0.0);
            let h = 1e-6;
            for k in 0..m.dof() {
                let mut qp = q.clone();
                qp[k] += h;
                let mut qm = q.clone();
                qm[k] -= h;
                let fd = (m.manipulability(&mut ws, &task, &qp).unwrap()
                    - m.manipulability(&mut ws, &task, &qm).unwrap())
                    / (2.0 * h);
                assert!(
                    (fd - g[k]).abs() < 1e-7 * (1.0 + g.amax()),
                    "{file} {k}: {fd} vs {}",
                    g[k]
                );
            }
        }
    }
}

#[test]
fn scara4_reachable_and_dexterous_work_space() {
    // Thesis Example 3.4 (joint limits neglected): r_out = Σ l = 1.05; dexterous radius
    // = l1 + l2 + l3 − l4 = 0.75 (the EE must reach a point from every direction).
    let m = ChainBuilder::new("scara4-free")
        .revolute_dh("j1", 0.3, 0.0, 0.0, 0.0)
        .revolute_dh("j2", 0.3, 0.0, 0.0, 0.0)
        .revolute_dh("j3", 0.3, 0.0, 0.0, 0.0)
        .revolute_dh("j4", 0.15, 0.0, 0.0, 0.0)
        .build()
        .unwrap();
    let b = m.planar_workspace_boundary(400_000, 8, 0.05, 8, 3).unwrap();
    for (s, r) in b.reachable_radius.iter().enumerate() {
        assert!(*r <= 1.05 + 1e-12 && *r > 1.0, "sector {s}: {r}");
    }
    for (s, r) in b.dexterous_radius.iter().enumerate() {
        assert!((*r - 0.75).abs() < 0.08, "sector {s}: dexterous radius {r}");
    }
    let pts = m.sample_workspace(1000, 5).unwrap();
    assert!(pts.iter().all(|p| p.norm() <= 1.05 + 1e-12));
}
