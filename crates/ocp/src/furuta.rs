//! The rotary (Furuta) pendulum swing-up (thesis Section 4.1 and Example 4.2) exactly as in
//! the benchmark specification `furuta-swingup.md`: `robots/furuta.urdf`, joint 1 driven by a
//! direct drive with `|u| ≤ 0.4` N m, joint 2 passive; from hanging at rest `q = (0, π)` to
//! upright at rest `q₂(T) = 0`, `q̇(T) = 0` in `T = 2.6` s, `q₁(T)` free. State
//! `x = (q₁, q₂, q̇₁, q̇₂)`.
//!
//! * [`boundary_value_problem`] — task 1, single shooting with the 10-term cosine series,
//!   `min Σ a²`, RK4 with 1000 steps, `|u| ≤ 0.4` at 500 instants.
//! * [`swing_up`] — task 2, `min ∫u² dt` by multiple shooting, `N = 100`, RK4 with 4
//!   sub-steps, `u = 0` on the first and the last interval.

use bahn_dynamics::DynamicModel;

use crate::error::Result;
use crate::shooting::{StateSpaceProblem, StateSpaceSpec, StateTranscription};
use crate::single::{InputBasis, SingleShootingProblem, SingleShootingSpec};
use crate::spline::Duration;
use crate::statespace::{Rk4, RobotStateSpace, StateSpace};

/// The swing-up duration (s).
///
/// ```
/// assert_eq!(bahn_ocp::furuta::DURATION, 2.6);
/// ```
pub const DURATION: f64 = 2.6;
/// The input limit (N m).
///
/// ```
/// assert_eq!(bahn_ocp::furuta::INPUT_LIMIT, 0.4);
/// ```
pub const INPUT_LIMIT: f64 = 0.4;

/// The pendulum as a state-space model (joint 1 driven). `model` is `robots/furuta.urdf`
/// from `base_link` to `pendulum_tip`.
///
/// ```
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// let sys = bahn_ocp::furuta::system(model)?;
/// assert_eq!(bahn_ocp::StateSpace::num_states(&sys), 4);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn system(model: DynamicModel) -> Result<RobotStateSpace> {
    RobotStateSpace::new(model, vec![0])
}

fn initial_state() -> Vec<f64> {
    vec![0.0, std::f64::consts::PI, 0.0, 0.0]
}

fn terminal_state() -> Vec<(usize, f64)> {
    vec![(1, 0.0), (2, 0.0), (3, 0.0)]
}

/// Task 1: the boundary value problem by single shooting (cosine series, `a = 0` start).
///
/// ```
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// let p = bahn_ocp::furuta::boundary_value_problem(model)?;
/// assert_eq!(bahn_nlp::Problem::num_variables(&p), 10);
/// assert_eq!(bahn_nlp::Problem::num_constraints(&p), 3 + 500);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn boundary_value_problem(
    model: DynamicModel,
) -> Result<SingleShootingProblem<RobotStateSpace>> {
    let mut spec = SingleShootingSpec::new(
        system(model)?,
        InputBasis::CosineSeries { terms: 10 },
        DURATION,
        1000,
    );
    spec.initial_state = initial_state();
    spec.terminal_state = terminal_state();
    spec.input_lower = vec![-INPUT_LIMIT];
    spec.input_upper = vec![INPUT_LIMIT];
    spec.check_points = 500;
    SingleShootingProblem::new(spec)
}

/// Task 2: minimum `∫u² dt` by multiple shooting with the specification's initial guess
/// (`q₂` linear from π to 0, all else 0).
///
/// ```
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// let p = bahn_ocp::furuta::swing_up(model, StateTranscriptionChoice::default())?;
/// # use bahn_ocp::furuta::StateTranscriptionChoice;
/// assert_eq!(bahn_nlp::Problem::num_variables(&p), 100 * 5 + 4);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn swing_up(
    model: DynamicModel,
    choice: StateTranscriptionChoice,
) -> Result<StateSpaceProblem<RobotStateSpace>> {
    let (transcription, zero) = match choice {
        StateTranscriptionChoice::MultipleShooting => (
            StateTranscription::MultipleShooting { substeps: 4 },
            vec![0, 99],
        ),
        StateTranscriptionChoice::Collocation => (StateTranscription::Trapezoidal, vec![0, 100]),
    };
    let mut spec = StateSpaceSpec::new(
        system(model)?,
        transcription,
        100,
        Duration::Fixed(DURATION),
    );
    spec.initial_state = initial_state();
    spec.terminal_state = terminal_state();
    spec.state_lower = vec![-20.0, -10.0, -30.0, -40.0];
    spec.state_upper = vec![20.0, 10.0, 30.0, 40.0];
    spec.input_lower = vec![-INPUT_LIMIT];
    spec.input_upper = vec![INPUT_LIMIT];
    spec.zero_inputs = zero;
    StateSpaceProblem::new(spec)
}

/// Transcription of [`swing_up`].
///
/// ```
/// assert_eq!(bahn_ocp::furuta::StateTranscriptionChoice::default(), bahn_ocp::furuta::StateTranscriptionChoice::MultipleShooting);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StateTranscriptionChoice {
    /// The specification's: multiple shooting, N = 100, RK4 with 4 sub-steps.
    #[default]
    MultipleShooting,
    /// Trapezoidal collocation on the same grid (input at the nodes, zero at both ends).
    Collocation,
}

/// Re-simulates piecewise-constant inputs `u[k]` on `N` equal intervals over `T` with RK4 and
/// `substeps` steps per interval, from the specification's start; returns `x(T)`.
///
/// ```
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// let sys = bahn_ocp::furuta::system(model)?;
/// let x = bahn_ocp::furuta::resimulate(&sys, &[0.0; 10], 40);
/// assert!((x[1] - std::f64::consts::PI).abs() < 1e-12); // hanging at rest stays
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn resimulate(sys: &RobotStateSpace, u: &[f64], substeps: usize) -> Vec<f64> {
    let mut rk = Rk4::<RobotStateSpace, f64>::new(sys);
    rk.x.copy_from_slice(&initial_state());
    let h = DURATION / (u.len() * substeps.max(1)) as f64;
    for &uk in u {
        for _ in 0..substeps.max(1) {
            rk.step(sys, &[uk], h);
        }
    }
    let _ = sys.num_states();
    rk.x.clone()
}
