//! The SCARA4 conveyor pick (thesis Examples 4.3 and 4.4) exactly as in the project's fixed
//! benchmark specification `scara4-conveyor.md`: robot `robots/scara4.urdf` with
//! `robots/scara4.drives.toml`, an object on a belt moving along +y at `v_B = 0.2` m/s that
//! crosses `y_det = −0.25` m at `t = 0` at lateral distance `Δx`; the arm starts at rest at
//! `q₀` and must meet the object at the free time `T` with the belt's velocity.
//!
//! Parameters `p = (Δx, y_det)` (m) enter the terminal conditions and the work-space box, so
//! sensitivities with respect to the object's position are available for re-planning.

use bahn_dynamics::DynamicModel;

use crate::error::{OcpError, Result};
use crate::guess::{interpolation_guess, nearest_configuration};
use crate::point::PointTerm;
use crate::spline::{
    Boundary, Duration, JointLimits, Objective, PointConstraint, SplineGrid, SplineProblem,
    SplineSpec,
};

/// Start configuration `q₀` (rad); the tip is at (0.34656, 0.34775) m.
///
/// ```
/// assert_eq!(bahn_ocp::scara4::Q0, [-0.5, 1.0, 1.2, 1.1]);
/// ```
pub const Q0: [f64; 4] = [-0.5, 1.0, 1.2, 1.1];
/// Belt velocity along +y (m/s).
///
/// ```
/// assert_eq!(bahn_ocp::scara4::BELT_VELOCITY, 0.2);
/// ```
pub const BELT_VELOCITY: f64 = 0.2;
/// Detection line `y_det` (m).
///
/// ```
/// assert_eq!(bahn_ocp::scara4::DETECTION_LINE, -0.25);
/// ```
pub const DETECTION_LINE: f64 = -0.25;
/// The grid of lateral distances `Δx` (m) of the benchmark.
///
/// ```
/// assert_eq!(bahn_ocp::scara4::DX_GRID.len(), 9);
/// ```
pub const DX_GRID: [f64; 9] = [0.60, 0.65, 0.70, 0.75, 0.80, 0.85, 0.90, 0.95, 1.00];

/// Which problem of the benchmark.
///
/// ```
/// let v = bahn_ocp::scara4::Variant::Energy { duration: 0.43 };
/// assert!(matches!(v, bahn_ocp::scara4::Variant::Energy { .. }));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Variant {
    /// Minimum time with joint velocity and acceleration limits only (Table 4.1, "acc.").
    Acceleration,
    /// Minimum time with the motor-torque rows added (Table 4.1, "torque").
    Torque,
    /// Minimum pseudo-energy at the fixed duration (s), torque rows included (Table 4.2).
    Energy {
        /// The fixed `T` (s), 1.5 `T_min(Δx)` in the benchmark.
        duration: f64,
    },
}

/// The SCARA4 of the benchmark with its drive data: `scara4.urdf` (from `base_link` to `ee`)
/// and `scara4.drives.toml` in `robots_dir` (the repository's `robots/`).
///
/// ```
/// let robots = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots");
/// let model = bahn_ocp::scara4::model(robots)?;
/// assert_eq!(model.dof(), 4);
/// assert!(bahn_ocp::scara4::model("/nonexistent").is_err());
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn model(robots_dir: impl AsRef<std::path::Path>) -> Result<DynamicModel> {
    let dir = robots_dir.as_ref();
    let mut m = DynamicModel::from_urdf_file(dir.join("scara4.urdf"), "base_link", "ee")?;
    m.load_drive_file(dir.join("scara4.drives.toml"))?;
    Ok(m)
}

/// The benchmark's specification for `Δx` (m) and `variant`; `model` must be the SCARA4 with
/// its drive data ([`model`]).
///
/// # Errors
/// A model without 4 joints ([`OcpError::DimensionMismatch`]). A SCARA4 loaded without
/// `scara4.drives.toml` is not refused, but it is another problem: gear ratio 1, no reflected
/// rotor inertia, the URDF's joint-torque limits as motor limits.
///
/// ```
/// let model = bahn_ocp::scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots"))?;
/// let spec = bahn_ocp::scara4::spec(model, 0.8, bahn_ocp::scara4::Variant::Torque)?;
/// let p = bahn_ocp::SplineProblem::new(spec)?;
/// assert_eq!(bahn_nlp::Problem::num_variables(&p), 69);
/// assert_eq!(bahn_nlp::Problem::num_constraints(&p), 457);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn spec(model: DynamicModel, dx: f64, variant: Variant) -> Result<SplineSpec> {
    if model.dof() != Q0.len() {
        return Err(OcpError::DimensionMismatch {
            what: "scara4::spec model joints (the SCARA4 has 4)",
            expected: Q0.len(),
            got: model.dof(),
        });
    }
    let motor_limits: Vec<f64> = model.drives().iter().map(|d| d.max_motor_torque).collect();
    let mut path = Vec::new();
    if !matches!(variant, Variant::Acceleration) {
        path.push(PointConstraint::symmetric(
            PointTerm::MotorTorque,
            motor_limits,
        ));
    }
    // Work space: x_E − Δx ≤ 0.02 and y_E − y_det ≥ 0 at the check points.
    path.push(PointConstraint::new(
        PointTerm::TipPosition {
            axis: 0,
            parameter: Some(0),
            velocity: 0.0,
        },
        vec![f64::NEG_INFINITY],
        vec![0.02],
    ));
    path.push(PointConstraint::new(
        PointTerm::TipPosition {
            axis: 1,
            parameter: Some(1),
            velocity: 0.0,
        },
        vec![0.0],
        vec![f64::INFINITY],
    ));
    let terminal = vec![
        PointConstraint::equal(
            PointTerm::TipPosition {
                axis: 0,
                parameter: Some(0),
                velocity: 0.0,
            },
            vec![0.0],
        ),
        PointConstraint::equal(
            PointTerm::TipPosition {
                axis: 1,
                parameter: Some(1),
                velocity: BELT_VELOCITY,
            },
            vec![0.0],
        ),
        PointConstraint::equal(PointTerm::TipVelocity { axis: 0 }, vec![0.0]),
        PointConstraint::equal(PointTerm::TipVelocity { axis: 1 }, vec![BELT_VELOCITY]),
        PointConstraint::equal(PointTerm::TipAngularVelocity { axis: 2 }, vec![0.0]),
        PointConstraint::equal(PointTerm::JointAcceleration, vec![0.0; 4]),
    ];
    let (duration, objective) = match variant {
        Variant::Energy { duration } => (Duration::Fixed(duration), Objective::minimum_energy()),
        _ => (
            Duration::Free {
                initial: 1.0,
                lower: 0.05,
                upper: 5.0,
            },
            Objective::minimum_time(),
        ),
    };
    Ok(SplineSpec {
        model,
        grid: SplineGrid {
            degree: 3,
            n_control_points: 20,
            n_check_points: 50,
        },
        duration,
        start: Boundary::Rest(Q0.to_vec()),
        end: Boundary::Free,
        limits: JointLimits {
            position_lower: vec![-1.65; 4],
            position_upper: vec![1.65; 4],
            velocity: vec![2.51, 2.51, 5.81, 5.81],
            acceleration: vec![40.0, 40.0, 80.0, 80.0],
            jerk: Vec::new(),
        },
        path,
        terminal,
        initial: Vec::new(),
        objective,
        parameters: vec![dx, DETECTION_LINE],
        extra_check_points: Vec::new(),
        path_back_off: 0.0,
    })
}

/// The benchmark's cold initial guess for a problem built from [`spec`]: `q_f` nearest to
/// `q₀` reaching the object at `T₀` (1 s, or the fixed duration), smoothstep interpolation on
/// the Greville abscissae, `T = T₀`.
///
/// # Errors
/// A problem without the two parameters `(Δx, y_det)` or of another robot
/// ([`OcpError::DimensionMismatch`]); an unreachable object (from
/// [`crate::nearest_configuration`]).
///
/// ```
/// # let model = bahn_ocp::scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots"))?;
/// let p = bahn_ocp::SplineProblem::new(bahn_ocp::scara4::spec(model, 0.8, bahn_ocp::scara4::Variant::Torque)?)?;
/// let w = bahn_ocp::scara4::initial_guess(&p)?;
/// assert_eq!(p.duration(&w)?, 1.0);
/// let other = bahn_ocp::SplineProblem::new(bahn_ocp::SplineSpec::new(p.spec().model.clone()))?;
/// assert!(bahn_ocp::scara4::initial_guess(&other).is_err()); // no (Δx, y_det)
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn initial_guess(problem: &SplineProblem) -> Result<Vec<f64>> {
    let spec = problem.spec();
    if spec.parameters.len() != 2 {
        return Err(OcpError::DimensionMismatch {
            what: "scara4::initial_guess problem parameters (Δx, y_det)",
            expected: 2,
            got: spec.parameters.len(),
        });
    }
    let t0 = match spec.duration {
        Duration::Fixed(t) => t,
        Duration::Free { initial, .. } => initial,
    };
    let (dx, ydet) = (spec.parameters[0], spec.parameters[1]);
    let qf = nearest_configuration(
        &spec.model,
        &Q0,
        &[(0, dx), (1, ydet + BELT_VELOCITY * t0)],
        &spec.limits.position_lower,
        &spec.limits.position_upper,
    )?;
    let ctrl = interpolation_guess(problem.knots(), &Q0, &qf)?;
    problem.variables_from(&ctrl, t0)
}

/// [`spec`] + [`SplineProblem::new`] + [`initial_guess`] as the problem's initial point.
///
/// ```
/// # let model = bahn_ocp::scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots"))?;
/// let p = bahn_ocp::scara4::problem(model, 0.8, bahn_ocp::scara4::Variant::Acceleration)?;
/// assert_eq!(bahn_nlp::Problem::num_constraints(&p), 257);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn problem(model: DynamicModel, dx: f64, variant: Variant) -> Result<SplineProblem> {
    let mut p = SplineProblem::new(spec(model, dx, variant)?)?;
    let w = initial_guess(&p)?;
    p.set_initial_point(&w)?;
    Ok(p)
}
