//! The rigid-body algorithms allocate nothing once their workspace is made (documented in
//! `docs/architecture.md`): RNEA, gravity and bias torques, M·v, the CRBA, forward dynamics
//! (CRBA + Cholesky, and the ABA), the adjoint RNEA, and with drives the joint and motor
//! torques, friction and forward dynamics; on `f64` and on `Dual64` (what exact derivatives
//! run through). For the SCARA4 with its drive data and the 6-joint UR5e. Counted by the
//! global allocator of `allocation-counter` (the calling thread only).

#[path = "../../bspline/tests/common/allocations.rs"]
mod allocation_count;
use allocation_count::allocations;
use bahn_dynamics::{AbaWorkspace, DynamicModel, FrictionMode, Workspace};
use num_dual::Dual64;

fn robots() -> &'static str {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots")
}

fn models() -> Vec<(&'static str, DynamicModel)> {
    let mut scara =
        DynamicModel::from_urdf_file(format!("{}/scara4.urdf", robots()), "base_link", "ee")
            .unwrap();
    scara
        .load_drive_file(format!("{}/scara4.drives.toml", robots()))
        .unwrap();
    let ur5e =
        DynamicModel::from_urdf_file(format!("{}/ur5e.urdf", robots()), "base_link", "tool0")
            .unwrap();
    vec![("SCARA4", scara), ("UR5e", ur5e)]
}

/// Joint values of one kind (`k` = 0, 1, 2 for q, q̇, q̈) on `n` joints.
fn joints(n: usize, k: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 0.2 * (k + 1) as f64 * ((i + 2 * k) as f64).sin())
        .collect()
}

#[test]
fn the_rigid_body_algorithms_do_not_allocate_on_f64() {
    for (name, model) in models() {
        let n = model.dof();
        let (q, qd, qdd) = (joints(n, 0), joints(n, 1), joints(n, 2));
        let mut ws = Workspace::<f64>::new(&model);
        let mut aba = AbaWorkspace::<f64>::new(&model);
        let (mut out, mut out2, mut out3) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let lambda = joints(n, 3);
        let drives = !model.drives().is_empty();
        let mut run = || {
            model.rnea(&mut ws, &q, &qd, &qdd, &mut out).unwrap();
            model.gravity_torques(&mut ws, &q, &mut out).unwrap();
            model.bias_torques(&mut ws, &q, &qd, &mut out).unwrap();
            model
                .mass_matrix_product(&mut ws, &q, &qd, &mut out)
                .unwrap();
            std::hint::black_box(model.mass_matrix(&mut ws, &q).unwrap());
            model
                .forward_dynamics(&mut ws, &q, &qd, &qdd, &mut out)
                .unwrap();
            model
                .forward_dynamics_aba(&mut aba, &q, &qd, &qdd, &mut out)
                .unwrap();
            model
                .rnea_adjoint(
                    &mut ws, &q, &qd, &qdd, &lambda, &mut out, &mut out2, &mut out3,
                )
                .unwrap();
            if drives {
                let mode = FrictionMode::Smooth;
                model.friction_torques(&qd, mode, &mut out).unwrap();
                model
                    .joint_torques(&mut ws, &q, &qd, &qdd, mode, &mut out)
                    .unwrap();
                model
                    .motor_torques(&mut ws, &q, &qd, &qdd, mode, &mut out)
                    .unwrap();
                model
                    .forward_dynamics_with_drives(&mut ws, &q, &qd, &qdd, mode, &mut out)
                    .unwrap();
            }
        };
        run();
        let count = allocations(&mut run);
        assert_eq!(count, 0, "{name}: {count} allocations");
    }
}

#[test]
fn the_rnea_and_its_adjoint_do_not_allocate_on_dual_numbers() {
    for (name, model) in models() {
        let n = model.dof();
        let seed = |v: Vec<f64>| -> Vec<Dual64> {
            v.into_iter()
                .enumerate()
                .map(|(i, x)| Dual64::new(x, (i as f64).cos()))
                .collect()
        };
        let (q, qd, qdd) = (seed(joints(n, 0)), seed(joints(n, 1)), seed(joints(n, 2)));
        let lambda = seed(joints(n, 3));
        let mut ws = Workspace::<Dual64>::new(&model);
        let zero = Dual64::from_re(0.0);
        let (mut out, mut out2, mut out3) = (vec![zero; n], vec![zero; n], vec![zero; n]);
        let mut run = || {
            model.rnea(&mut ws, &q, &qd, &qdd, &mut out).unwrap();
            model
                .rnea_adjoint(
                    &mut ws, &q, &qd, &qdd, &lambda, &mut out, &mut out2, &mut out3,
                )
                .unwrap();
            model
                .motor_torques(&mut ws, &q, &qd, &qdd, FrictionMode::Smooth, &mut out)
                .unwrap();
        };
        run();
        let count = allocations(&mut run);
        assert_eq!(count, 0, "{name}: {count} allocations");
    }
}
