//! Review test: argument checks of the constrained dynamics.

use bahn_dynamics::constraints::{ConstrainedSystem, HolonomicConstraints};
use bahn_dynamics::{DynamicModel, DynamicsError};
use nalgebra::RealField;

fn robots() -> String {
    format!("{}/../../robots", env!("CARGO_MANIFEST_DIR"))
}

fn scara() -> DynamicModel {
    DynamicModel::from_urdf_file(format!("{}/scara4.urdf", robots()), "base_link", "ee").unwrap()
}

struct Pinned;
impl HolonomicConstraints for Pinned {
    fn count(&self) -> usize {
        1
    }
    fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]) {
        g[0] = q[0];
    }
}

/// A torque vector of the wrong length is an error of the constrained dynamics, not a panic.
#[test]
fn review_constrained_accelerations_check_the_torque_length() {
    let model = scara();
    let system = ConstrainedSystem::new(&model, Pinned, 0.0, 0.0).unwrap();
    let mut ws = system.workspace();
    let (mut qdd, mut lambda) = ([0.0; 4], [0.0]);
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        system.accelerations(
            &mut ws,
            &[0.0; 4],
            &[0.0; 4],
            &[0.0; 3],
            &mut qdd,
            &mut lambda,
        )
    }));
    assert!(
        matches!(
            r,
            Ok(Err(DynamicsError::DimensionMismatch {
                what: "tau",
                expected: 4,
                got: 3
            }))
        ),
        "{r:?}"
    );
    // A workspace of a system with other constraints is an error too.
    struct Two;
    impl HolonomicConstraints for Two {
        fn count(&self) -> usize {
            2
        }
        fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]) {
            g[0] = q[0];
            g[1] = q[1];
        }
    }
    let two = ConstrainedSystem::new(&model, Two, 0.0, 0.0).unwrap();
    let mut lambda2 = [0.0; 2];
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        two.accelerations(
            &mut ws,
            &[0.0; 4],
            &[0.0; 4],
            &[0.0; 4],
            &mut qdd,
            &mut lambda2,
        )
    }));
    assert!(
        matches!(r, Ok(Err(DynamicsError::DimensionMismatch { .. }))),
        "{r:?}"
    );
}
