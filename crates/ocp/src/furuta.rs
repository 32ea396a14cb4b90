//! The rotary (Furuta) pendulum swing-up (thesis Section 4.1 and Example 4.2) exactly as in
//! the benchmark specification `furuta-swingup.md`: `robots/furuta.urdf`, joint 1 driven by a
//! direct drive with `|u| ≤ 0.4` N m, joint 2 passive; from hanging at rest `q = (0, π)` to
//! upright at rest `q₂(T) = 0`, `q̇(T) = 0` in `T = 2.6` s, `q₁(T)` free. State
//! `x = (q₁, q₂, q̇₁, q̇₂)`.
//!
//! * [`boundary_value_problem`] — task 1, single shooting with the 10-term cosine series,
//!   `min Σ a²`, RK4 with 1000 steps, `|u| ≤ 0.4` at 500 instants.
//! * [`boundary_value_problem_bspline`] — task 1 with the thesis' alternative input, a cubic
//!   B-spline with 6 control points, `u(0) = u(T) = 0` exactly (the 4 inner coefficients are
//!   the variables), started from [`bspline_start`].
//! * [`swing_up`] — task 2, `min ∫u² dt` by multiple shooting, `N = 100`, RK4 with 4
//!   sub-steps, `u = 0` on the first and the last interval; or by trapezoidal or
//!   Hermite–Simpson collocation on the same grid.
//! * [`swing_up_with_running_cost`] — beyond the specification, task 2 with a running cost
//!   `∫L(x, u) dt` added (a quadrature state).

use bahn_dynamics::DynamicModel;

use bahn_nlp::Problem;

use crate::error::{OcpError, Result};
use crate::running::{RunningCost, WithRunningCost};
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
    bvp_with_basis(model, InputBasis::CosineSeries { terms: 10 })
}

/// The boundary value problem of task 1 with the input `basis`.
fn bvp_with_basis(
    model: DynamicModel,
    basis: InputBasis,
) -> Result<SingleShootingProblem<RobotStateSpace>> {
    let mut spec = SingleShootingSpec::new(system(model)?, basis, DURATION, 1000);
    spec.initial_state = initial_state();
    spec.terminal_state = terminal_state();
    spec.input_lower = vec![-INPUT_LIMIT];
    spec.input_upper = vec![INPUT_LIMIT];
    spec.check_points = 500;
    SingleShootingProblem::new(spec)
}

/// Task 1 with a B-spline input (thesis 4.1, "Discussion"): a clamped cubic B-spline with 6
/// control points over `t/T`, the end ones fixed at 0 (so `u(0) = u(T) = 0` exactly),
/// `min Σ c²` over the 4 inner coefficients, RK4 with 1000 steps, `|u| ≤ 0.4` at 500 instants.
/// From `c = 0` the solver does not find a swing-up with so few coefficients (nor from a
/// least-squares fit of the cosine-series solution); it starts from [`bspline_start`].
///
/// ```
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// let p = bahn_ocp::furuta::boundary_value_problem_bspline(model)?;
/// assert_eq!(bahn_nlp::Problem::num_variables(&p), 4);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn boundary_value_problem_bspline(
    model: DynamicModel,
) -> Result<SingleShootingProblem<RobotStateSpace>> {
    let basis = InputBasis::BSpline {
        degree: 3,
        control_points: 6,
        zero_at_ends: true,
    };
    let mut p = bvp_with_basis(model, basis)?;
    p.set_initial_point(&bspline_start(4))?;
    Ok(p)
}

/// The start of [`boundary_value_problem_bspline`]: `n` coefficients of alternating sign at
/// the input limit, `(0.4, −0.4, 0.4, …)` — a pumping input that pushes the arm one way and
/// then the other.
///
/// ```
/// assert_eq!(bahn_ocp::furuta::bspline_start(3), vec![0.4, -0.4, 0.4]);
/// ```
pub fn bspline_start(n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| {
            if k % 2 == 0 {
                INPUT_LIMIT
            } else {
                -INPUT_LIMIT
            }
        })
        .collect()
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
    swing_up_on_grid(model, choice, 100)
}

/// [`swing_up`] on `intervals` intervals instead of the specification's 100 (the zero inputs
/// at the first and the last interval or node), e.g. to watch a collocation converge.
///
/// ```
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// use bahn_ocp::furuta::{swing_up_on_grid, StateTranscriptionChoice};
/// let p = swing_up_on_grid(model, StateTranscriptionChoice::HermiteSimpson, 40)?;
/// assert_eq!(bahn_nlp::Problem::num_variables(&p), 41 * 5);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn swing_up_on_grid(
    model: DynamicModel,
    choice: StateTranscriptionChoice,
    intervals: usize,
) -> Result<StateSpaceProblem<RobotStateSpace>> {
    StateSpaceProblem::new(swing_up_spec(
        model,
        choice,
        intervals,
        Duration::Fixed(DURATION),
    )?)
}

/// Bounds of the free duration of [`time_weighted_swing_up`] (s).
pub const FREE_DURATION_BOUNDS: (f64, f64) = (0.5, 5.0);

/// Beyond the specification: the swing-up of [`swing_up`] with a free duration
/// `T ∈ [0.5, 5] s` ([`FREE_DURATION_BOUNDS`]) and the objective `∫u² dt + time_weight · T`
/// (N² m² s, so `time_weight` is in N² m²), the same boundary conditions, limits and grid;
/// the initial point is the fixed-duration one with `T = 2.6 s` (a solution of [`swing_up`]
/// with `T` appended is a better start, see [`StateSpaceProblem::set_initial_point`]).
/// Larger weights give faster, harder swing-ups; with the weight 0.03 and multiple shooting,
/// started from the fixed-duration solution, `T ≈ 1.127 s`, as CasADi + Ipopt find
/// (`benches/peers/casadi_furuta.py`, task 3).
///
/// ```
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// use bahn_ocp::furuta::{time_weighted_swing_up, StateTranscriptionChoice};
/// let p = time_weighted_swing_up(model, StateTranscriptionChoice::HermiteSimpson, 0.03)?;
/// assert_eq!(bahn_nlp::Problem::num_variables(&p), 101 * 5 + 1); // the nodes and T
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn time_weighted_swing_up(
    model: DynamicModel,
    choice: StateTranscriptionChoice,
    time_weight: f64,
) -> Result<StateSpaceProblem<RobotStateSpace>> {
    let (lower, upper) = FREE_DURATION_BOUNDS;
    let duration = Duration::Free {
        initial: DURATION,
        lower,
        upper,
    };
    let mut spec = swing_up_spec(model, choice, 100, duration)?;
    spec.time_weight = time_weight;
    StateSpaceProblem::new(spec)
}

/// Beyond the specification: the swing-up of [`swing_up`] with a running cost added,
/// `∫u² dt + ∫L(x, u) dt`, by the quadrature state of [`WithRunningCost`] (state 4, `ℓ(0) = 0`,
/// unbounded; the objective's `ℓ(T)` a Mayer term), e.g. to penalize the arm's speed. The
/// boundary conditions, limits and grid are the specification's.
///
/// ```
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// use bahn_ocp::furuta::{swing_up_with_running_cost, StateTranscriptionChoice};
/// use nalgebra::RealField;
/// struct ArmSpeed; // 0.01 q̇₁² (the weight in N² m² s²/rad²)
/// impl bahn_ocp::RunningCost for ArmSpeed {
///     fn eval<S: RealField + Copy>(&self, x: &[S], _: &[S]) -> S { x[2] * x[2] * nalgebra::convert(0.01) }
/// }
/// let p = swing_up_with_running_cost(model, StateTranscriptionChoice::HermiteSimpson, ArmSpeed)?;
/// assert_eq!(bahn_nlp::Problem::num_variables(&p), 101 * 6); // (q, q̇, ℓ, u) at the nodes
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn swing_up_with_running_cost<L: RunningCost + 'static>(
    model: DynamicModel,
    choice: StateTranscriptionChoice,
    cost: L,
) -> Result<StateSpaceProblem<WithRunningCost<RobotStateSpace, L>>> {
    let StateSpaceSpec {
        model,
        transcription,
        intervals,
        duration,
        initial_state,
        terminal_state,
        state_lower,
        state_upper,
        input_lower,
        input_upper,
        zero_inputs,
        ..
    } = swing_up_spec(model, choice, 100, Duration::Fixed(DURATION))?;
    let model = WithRunningCost::new(model, cost);
    let mut spec = StateSpaceSpec::new(model, transcription, intervals, duration);
    spec.initial_state = spec.model.initial_state(&initial_state);
    spec.terminal_state = terminal_state;
    spec.state_lower = state_lower.into_iter().chain([f64::NEG_INFINITY]).collect();
    spec.state_upper = state_upper.into_iter().chain([f64::INFINITY]).collect();
    spec.input_lower = input_lower;
    spec.input_upper = input_upper;
    spec.zero_inputs = zero_inputs;
    spec.terminal_function = Some(spec.model.objective());
    StateSpaceProblem::new(spec)
}

/// The specification of [`swing_up_on_grid`] with the given duration.
fn swing_up_spec(
    model: DynamicModel,
    choice: StateTranscriptionChoice,
    intervals: usize,
    duration: Duration,
) -> Result<StateSpaceSpec<RobotStateSpace>> {
    let n = intervals;
    let (transcription, zero) = match choice {
        StateTranscriptionChoice::MultipleShooting => (
            StateTranscription::MultipleShooting { substeps: 4 },
            vec![0, n.saturating_sub(1)],
        ),
        StateTranscriptionChoice::Collocation => (StateTranscription::Trapezoidal, vec![0, n]),
        StateTranscriptionChoice::HermiteSimpson => {
            (StateTranscription::HermiteSimpson, vec![0, n])
        }
    };
    let mut spec = StateSpaceSpec::new(system(model)?, transcription, n, duration);
    spec.initial_state = initial_state();
    spec.terminal_state = terminal_state();
    spec.state_lower = vec![-20.0, -10.0, -30.0, -40.0];
    spec.state_upper = vec![20.0, 10.0, 30.0, 40.0];
    spec.input_lower = vec![-INPUT_LIMIT];
    spec.input_upper = vec![INPUT_LIMIT];
    spec.zero_inputs = zero;
    Ok(spec)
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
    /// Hermite–Simpson collocation on the same grid (input at the nodes, linear between them,
    /// zero at both ends).
    HermiteSimpson,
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
    resimulate_with(sys, u.len(), substeps, |k, _| u[k])
}

/// Re-simulates the input of a collocation solution: values `u[k]` at the `N + 1` nodes,
/// linear between them, RK4 with `substeps` steps per interval (the input at each step's
/// start, middle and end), from the specification's start; returns `x(T)`.
///
/// ```
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// let sys = bahn_ocp::furuta::system(model)?;
/// let x = bahn_ocp::furuta::resimulate_linear(&sys, &[0.0; 11], 40);
/// assert!((x[1] - std::f64::consts::PI).abs() < 1e-12);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn resimulate_linear(sys: &RobotStateSpace, u: &[f64], substeps: usize) -> Vec<f64> {
    let n = u.len().saturating_sub(1);
    resimulate_with(sys, n, substeps, |k, s| u[k] + (u[k + 1] - u[k]) * s)
}

/// Re-simulates the input of a solution `w` of [`swing_up`] or [`swing_up_on_grid`] as the
/// transcription defines it (piecewise constant for multiple shooting, linear between the
/// nodes for collocation) with `substeps` RK4 steps per interval; returns `x(T)`.
///
/// # Errors
/// `w` not of `problem`'s length (`bahn_nlp::Problem::num_variables`) or `sys` without the
/// pendulum's 4 states and 1 input ([`OcpError::DimensionMismatch`]).
///
/// ```
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// use bahn_ocp::furuta::{self, StateTranscriptionChoice};
/// let p = furuta::swing_up_on_grid(model.clone(), StateTranscriptionChoice::HermiteSimpson, 10)?;
/// let w = vec![0.0; bahn_nlp::Problem::num_variables(&p)];
/// let sys = furuta::system(model)?;
/// let x = furuta::resimulate_solution(&sys, &p, &w, 4)?;
/// assert!((x[1] - std::f64::consts::PI).abs() < 1e-12); // zero input: hangs at rest
/// let short = furuta::resimulate_solution(&sys, &p, &w[1..], 4);
/// assert!(matches!(short, Err(bahn_ocp::OcpError::DimensionMismatch { .. })));
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn resimulate_solution(
    sys: &RobotStateSpace,
    problem: &StateSpaceProblem<RobotStateSpace>,
    w: &[f64],
    substeps: usize,
) -> Result<Vec<f64>> {
    let spec = problem.spec();
    for (what, expected, got) in [
        (
            "resimulate_solution w (the problem's variables)",
            problem.num_variables(),
            w.len(),
        ),
        (
            "resimulate_solution sys states (the pendulum's 4)",
            initial_state().len(),
            sys.num_states(),
        ),
        (
            "resimulate_solution problem inputs (the pendulum's 1)",
            1,
            spec.model.num_inputs(),
        ),
    ] {
        if expected != got {
            return Err(OcpError::DimensionMismatch {
                what,
                expected,
                got,
            });
        }
    }
    let n = spec.intervals;
    Ok(if spec.transcription.is_collocation() {
        let u: Vec<f64> = (0..=n).map(|k| w[problem.input_index(k, 0)]).collect();
        resimulate_linear(sys, &u, substeps)
    } else {
        let u: Vec<f64> = (0..n).map(|k| w[problem.input_index(k, 0)]).collect();
        resimulate(sys, &u, substeps)
    })
}

/// RK4 over `intervals` equal intervals of `T` with `substeps` steps each; `input(k, s)` is the
/// input in interval `k` at the fraction `s ∈ [0, 1]` of it.
fn resimulate_with<F: Fn(usize, f64) -> f64>(
    sys: &RobotStateSpace,
    intervals: usize,
    substeps: usize,
    input: F,
) -> Vec<f64> {
    let mut rk = Rk4::<RobotStateSpace, f64>::new(sys);
    rk.x.copy_from_slice(&initial_state());
    let ns = substeps.max(1);
    let h = DURATION / (intervals.max(1) * ns) as f64;
    for k in 0..intervals {
        for i in 0..ns {
            let s = |d: f64| (i as f64 + d) / ns as f64;
            let (u0, um, u1) = (input(k, s(0.0)), input(k, s(0.5)), input(k, s(1.0)));
            rk.step_varying(sys, &[u0], &[um], &[u1], h);
        }
    }
    rk.x.clone()
}
