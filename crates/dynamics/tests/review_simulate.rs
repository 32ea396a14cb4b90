//! Review tests: bad torque inputs of the simulation.

use bahn_dynamics::simulate::{Integrator, SampledTorque, SimulationSettings, simulate};
use bahn_dynamics::{DynamicModel, DynamicsError};

fn robots() -> String {
    format!("{}/../../robots", env!("CARGO_MANIFEST_DIR"))
}

fn scara() -> DynamicModel {
    DynamicModel::from_urdf_file(format!("{}/scara4.urdf", robots()), "base_link", "ee").unwrap()
}

/// Re-simulating sampled torques of another robot (wrong number of joints) is an error,
/// not a panic inside the integrator.
#[test]
fn review_simulate_rejects_sampled_torques_of_wrong_dof() {
    let model = scara();
    let mut input = SampledTorque::new(2, vec![0.0, 1.0], vec![0.0; 4]).unwrap();
    let settings = SimulationSettings {
        duration: 0.1,
        integrator: Integrator::Rk4 { step: 0.01 },
        drives: None,
    };
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        simulate(&model, &[0.0; 4], &[0.0; 4], &mut input, &settings)
    }));
    assert!(
        matches!(
            r,
            Ok(Err(DynamicsError::DimensionMismatch {
                expected: 4,
                got: 2,
                ..
            }))
        ),
        "{r:?}"
    );
}

/// A torque input that produces NaN (here only in the last RK4 step) makes the integration
/// fail with an error that says so, instead of returning a trajectory that ends in NaN.
#[test]
fn review_rk4_reports_a_non_finite_state() {
    let model = scara();
    let mut input = |t: f64, _q: &[f64], _qd: &[f64], tau: &mut [f64]| {
        tau.fill(if t > 0.095 { f64::NAN } else { 0.0 });
    };
    let settings = SimulationSettings {
        duration: 0.1,
        integrator: Integrator::Rk4 { step: 0.01 },
        drives: None,
    };
    let r = simulate(&model, &[0.0; 4], &[0.0; 4], &mut input, &settings);
    assert!(
        matches!(
            r,
            Err(DynamicsError::IntegrationFailed {
                reason: "the torque input gave NaN",
                ..
            })
        ),
        "{:?}",
        r.map(|t| t.final_positions().to_vec())
    );
    let settings = SimulationSettings {
        integrator: Integrator::default(),
        ..settings
    };
    let r = simulate(&model, &[0.0; 4], &[0.0; 4], &mut input, &settings);
    assert!(matches!(r, Err(DynamicsError::IntegrationFailed { .. })));
}
