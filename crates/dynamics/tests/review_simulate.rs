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
    match &r {
        Err(DynamicsError::IntegrationFailed { reason, .. }) => {
            assert_eq!(reason, "the torque input gave NaN")
        }
        other => panic!("{:?}", other.as_ref().map(|t| t.final_positions().to_vec())),
    }
    let settings = SimulationSettings {
        integrator: Integrator::default(),
        ..settings
    };
    let r = simulate(&model, &[0.0; 4], &[0.0; 4], &mut input, &settings);
    assert!(matches!(r, Err(DynamicsError::IntegrationFailed { .. })));
}

/// A simulation that stops keeps what it computed: the failure carries the trajectory up to
/// the last accepted step, equal to the same steps of a run that does not fail.
#[test]
fn review_a_stopped_simulation_keeps_its_trajectory() {
    let model = scara();
    let mut failing = |t: f64, _q: &[f64], _qd: &[f64], tau: &mut [f64]| {
        tau.fill(if t > 0.095 { f64::NAN } else { 0.1 });
    };
    let mut steady = |_t: f64, _q: &[f64], _qd: &[f64], tau: &mut [f64]| tau.fill(0.1);
    let settings = SimulationSettings {
        duration: 0.1,
        integrator: Integrator::Rk4 { step: 0.01 },
        drives: None,
    };
    let q0 = [0.1, -0.2, 0.0, 0.3];
    let full = simulate(&model, &q0, &[0.0; 4], &mut steady, &settings).unwrap();
    let Err(DynamicsError::IntegrationFailed { t, partial, .. }) =
        simulate(&model, &q0, &[0.0; 4], &mut failing, &settings)
    else {
        panic!("the NaN torque must stop the simulation");
    };
    // the last step (from 0.09 s) evaluates the input at 0.095 and 0.1 s: 0.09 s is kept
    assert_eq!(partial.times().len(), 10);
    assert!((t - 0.09).abs() < 1e-12, "t = {t}");
    assert_eq!(partial.times(), &full.times()[..10]);
    for k in 0..10 {
        assert_eq!(partial.positions(k), full.positions(k));
        assert_eq!(partial.velocities(k), full.velocities(k));
    }
    assert!(full.positions(9).iter().any(|v| (v - 0.0).abs() > 1e-6));
    // the adaptive integrator keeps its accepted steps too
    let adaptive = SimulationSettings {
        integrator: Integrator::default(),
        ..settings
    };
    let Err(DynamicsError::IntegrationFailed { t, partial, .. }) =
        simulate(&model, &q0, &[0.0; 4], &mut failing, &adaptive)
    else {
        panic!("the NaN torque must stop the adaptive simulation");
    };
    assert!(
        partial.times().len() > 1 && t <= 0.095 && t > 0.0,
        "t = {t}"
    );
    assert_eq!(*partial.times().last().unwrap(), t);
}

/// An RK4 step far too small for the duration is a settings error, not an endless loop that
/// stores every step.
#[test]
fn review_rk4_with_absurdly_many_steps_is_an_error() {
    let model = scara();
    let settings = SimulationSettings {
        duration: 1.0,
        integrator: Integrator::Rk4 { step: 1e-30 },
        drives: None,
    };
    let r = simulate(
        &model,
        &[0.0; 4],
        &[0.0; 4],
        &mut |_t: f64, _q: &[f64], _qd: &[f64], tau: &mut [f64]| tau.fill(0.0),
        &settings,
    );
    assert!(
        matches!(r, Err(DynamicsError::InvalidArgument { name: "step", .. })),
        "{r:?}"
    );
}
