//! A 6-DOF point-to-point minimum-time motion of the UR5e (`robots/ur5e.urdf`), rest to rest
//! between [`Q_A`] and [`Q_B`]: velocity and effort limits from the URDF, acceleration
//! 10 rad/s² and jerk 100 rad/s³ on every joint (chosen for this example). With kinematic
//! limits only, the exact time-optimal jerk-limited motion is known (Ruckig; peer script
//! `benches/peers/ruckig_point_to_point.py`), which measures how conservative the convex-hull B-spline
//! limits are.

use bahn_dynamics::DynamicModel;

use crate::error::{OcpError, Result};
use crate::point::PointTerm;
use crate::spline::{
    Boundary, Duration, JointLimits, Objective, PointConstraint, SplineGrid, SplineSpec,
};

/// Start configuration (rad).
///
/// ```
/// assert_eq!(bahn_ocp::ur5e::Q_A.len(), 6);
/// ```
pub const Q_A: [f64; 6] = [0.0, -1.8, 1.6, -1.4, -1.57, 0.0];
/// Goal configuration (rad).
///
/// ```
/// assert_eq!(bahn_ocp::ur5e::Q_B[0], 2.0);
/// ```
pub const Q_B: [f64; 6] = [2.0, -1.0, 0.6, -2.2, -0.8, 1.5];
/// Acceleration limit of every joint (rad/s²).
///
/// ```
/// assert_eq!(bahn_ocp::ur5e::ACCELERATION_LIMIT, 10.0);
/// ```
pub const ACCELERATION_LIMIT: f64 = 10.0;
/// Jerk limit of every joint (rad/s³).
///
/// ```
/// assert_eq!(bahn_ocp::ur5e::JERK_LIMIT, 100.0);
/// ```
pub const JERK_LIMIT: f64 = 100.0;

/// The specification with `n_control_points` per joint; `with_torque` adds the joint-torque
/// limits `|τ| ≤ effort` of the URDF at the check points. `model` is the UR5e
/// (`world` → `tool0`); its position and velocity limits come from the URDF too.
///
/// # Errors
/// A model without 6 joints ([`OcpError::DimensionMismatch`]); a velocity limit of 0 (from
/// [`JointLimits::from_model`]).
///
/// ```
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/ur5e.urdf");
/// let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "world", "tool0")?;
/// let spec = bahn_ocp::ur5e::spec(model, 20, false)?;
/// let p = bahn_ocp::SplineProblem::new(spec)?;
/// assert_eq!(bahn_nlp::Problem::num_variables(&p), 6 * 14 + 1);
/// let scara = bahn_ocp::scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots"))?;
/// assert!(bahn_ocp::ur5e::spec(scara, 20, false).is_err());
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn spec(model: DynamicModel, n_control_points: usize, with_torque: bool) -> Result<SplineSpec> {
    if model.dof() != Q_A.len() {
        return Err(OcpError::DimensionMismatch {
            what: "ur5e::spec model joints (the UR5e has 6)",
            expected: Q_A.len(),
            got: model.dof(),
        });
    }
    let n = model.dof();
    let limits = JointLimits {
        acceleration: vec![ACCELERATION_LIMIT; n],
        jerk: vec![JERK_LIMIT; n],
        ..JointLimits::from_model(model.kinematics())?
    };
    let mut path = Vec::new();
    if with_torque {
        let effort = model.kinematics().effort_limits();
        path.push(PointConstraint::symmetric(PointTerm::JointTorque, effort));
    }
    Ok(SplineSpec {
        model,
        grid: SplineGrid {
            degree: 3,
            n_control_points,
            n_check_points: 50,
        },
        duration: Duration::Free {
            initial: 2.0,
            lower: 0.05,
            upper: 20.0,
        },
        start: Boundary::Rest(Q_A.to_vec()),
        end: Boundary::Rest(Q_B.to_vec()),
        limits,
        path,
        terminal: Vec::new(),
        initial: Vec::new(),
        objective: Objective::minimum_time(),
        parameters: Vec::new(),
        extra_check_points: Vec::new(),
        path_back_off: 0.0,
    })
}
