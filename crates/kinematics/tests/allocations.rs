//! Forward kinematics and the motion recursion allocate nothing once their `Workspace` is
//! made (documented in `docs/architecture.md`): poses, the geometric Jacobian and its time
//! derivatives up to J⃛ with the tip twist's, for the 7-joint Panda and the 6-joint UR5e
//! from their URDFs. Counted by the global allocator of `allocation-counter` (the calling
//! thread only).

#[path = "../../bspline/tests/common/allocations.rs"]
mod allocation_count;
use allocation_count::allocations;
use bahn_kinematics::{KinematicModel, Workspace};

#[test]
fn forward_kinematics_and_motion_do_not_allocate() {
    let robots = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots");
    for (file, base, tip) in [
        ("panda.urdf", "base", "fer_link8"),
        ("ur5e.urdf", "base_link", "tool0"),
    ] {
        let model = KinematicModel::from_urdf_file(format!("{robots}/{file}"), base, tip).unwrap();
        let n = model.dof();
        let mut ws = Workspace::<f64>::new(&model);
        let d: Vec<Vec<f64>> = (0..5)
            .map(|k| {
                (0..n)
                    .map(|i| 0.1 * (k + 1) as f64 * ((i + k) as f64).cos())
                    .collect()
            })
            .collect();
        let mut run = || {
            model.forward_kinematics(&mut ws, &d[0]).unwrap();
            std::hint::black_box(ws.tip_pose());
            for order in 1..=5 {
                let derivs: [&[f64]; 5] = [&d[0], &d[1], &d[2], &d[3], &d[4]];
                model.motion(&mut ws, &derivs[..order]).unwrap();
                if order >= 2 {
                    // the twist needs q̇
                    std::hint::black_box(ws.tip_twist().unwrap());
                }
            }
        };
        run();
        let count = allocations(&mut run);
        assert_eq!(count, 0, "{file}: {count} allocations");
    }
}
