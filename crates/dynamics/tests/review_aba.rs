//! Review test: the articulated-body algorithm on a singular mass matrix.

use bahn_dynamics::{AbaWorkspace, DynamicModel, DynamicsError, Workspace};
use bahn_kinematics::ChainBuilder;
use nalgebra::{Isometry3, Vector3};

/// A massless chain end makes the mass matrix singular: the articulated-body algorithm must
/// report it as the Cholesky path does, not return infinite or NaN accelerations.
#[test]
fn review_aba_reports_a_singular_articulated_inertia() {
    let kin = ChainBuilder::new("massless tip")
        .revolute("j1", Isometry3::identity(), Vector3::z())
        .revolute("j2", Isometry3::translation(0.3, 0.0, 0.0), Vector3::z())
        .build()
        .unwrap();
    let mut model = DynamicModel::new(kin).unwrap(); // no inertials: massless
    model.set_gravity(Vector3::zeros()).unwrap();
    let mut ws = Workspace::new(&model);
    let mut qdd = [0.0; 2];
    assert_eq!(
        model.forward_dynamics(&mut ws, &[0.1, 0.2], &[0.0; 2], &[1.0, 0.0], &mut qdd),
        Err(DynamicsError::MassMatrixNotPositiveDefinite)
    );
    let mut aba = AbaWorkspace::new(&model);
    let r = model.forward_dynamics_aba(&mut aba, &[0.1, 0.2], &[0.0; 2], &[1.0, 0.0], &mut qdd);
    assert_eq!(
        r,
        Err(DynamicsError::MassMatrixNotPositiveDefinite),
        "qdd = {qdd:?}"
    );
}
