//! Errors of the transcriptions.

use thiserror::Error;

/// Hard errors: invalid input or a failed lower layer. Solver outcomes (infeasible, not
/// converged, limits exceeded after refinement) are reported in the result types instead.
///
/// ```
/// let e = bahn_ocp::OcpError::InvalidSetting { name: "n_control_points", value: 2.0, reason: "must be > degree" };
/// assert!(e.to_string().contains("n_control_points"));
/// ```
#[derive(Debug, Error, Clone, PartialEq)]
pub enum OcpError {
    /// A setting is out of range.
    #[error("invalid setting {name} = {value}: {reason}")]
    InvalidSetting {
        /// Setting name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A vector has the wrong length.
    #[error("{what}: expected length {expected}, got {got}")]
    DimensionMismatch {
        /// What was passed.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A number is not finite or a bound pair is inverted.
    #[error("{what}[{index}]: invalid value {value}")]
    InvalidValue {
        /// What was passed.
        what: &'static str,
        /// Index of the offending entry.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A constraint of a specification's list (`path`, `terminal`, `initial`) is malformed:
    /// which one, its term, and what is wrong with it (`source`: a bound, a length, a term
    /// the model cannot evaluate).
    ///
    /// ```
    /// use bahn_ocp::OcpError;
    /// let e = OcpError::Constraint {
    ///     list: "path",
    ///     position: 0,
    ///     term: "JointTorque".into(),
    ///     source: Box::new(OcpError::InvalidValue { what: "constraint lower bound (above the upper bound)", index: 2, value: 320.0 }),
    /// };
    /// assert!(e.to_string().starts_with("path constraint 0 (JointTorque): constraint lower bound"));
    /// ```
    #[error("{list} constraint {position} ({term}): {source}")]
    Constraint {
        /// The list of the specification: `"path"`, `"terminal"` or `"initial"`.
        list: &'static str,
        /// Position of the constraint in its list.
        position: usize,
        /// Its term (`Debug` form).
        term: String,
        /// What is wrong with it.
        #[source]
        source: Box<OcpError>,
    },
    /// A result marked solved that does not satisfy the problem it was passed with: a row
    /// (constraint `< m`, variable bound `m + j`) violated by far more than a solve of that
    /// problem leaves (`100 · constr_viol_tol`) — a result of another problem of the same
    /// shape, or of other parameters.
    ///
    /// ```
    /// let e = bahn_ocp::OcpError::ResultNotOfProblem { row: 7, violation: 0.3 };
    /// assert!(e.to_string().contains("row 7"));
    /// ```
    #[error(
        "the result is marked solved but violates row {row} of this problem by {violation}: it is no solution of this problem (a result of another problem, or of other parameters?)"
    )]
    ResultNotOfProblem {
        /// The violated row (constraint `< m`, variable bound `m + j`).
        row: usize,
        /// By how much (the constraint's unit).
        violation: f64,
    },
    /// A time outside the motion's duration (a sample of a trajectory, an input or a state).
    ///
    /// ```
    /// let e = bahn_ocp::OcpError::TimeOutOfRange { t: 2.0, duration: 1.5 };
    /// assert_eq!(e.to_string(), "time t = 2 s is outside the motion's [0, T] = [0, 1.5] s");
    /// ```
    #[error("time t = {t} s is outside the motion's [0, T] = [0, {duration}] s")]
    TimeOutOfRange {
        /// The time asked for (s).
        t: f64,
        /// The motion's duration `T` (s).
        duration: f64,
    },
    /// A joint limit read from the robot model cannot be used (e.g. a URDF velocity limit of 0).
    ///
    /// ```
    /// let e = bahn_ocp::OcpError::JointLimit { joint: "j2".into(), limit: "velocity", value: 0.0, reason: "must be > 0" };
    /// assert_eq!(e.to_string(), "joint 'j2': velocity limit 0 from the model: must be > 0");
    /// ```
    #[error("joint '{joint}': {limit} limit {value} from the model: {reason}")]
    JointLimit {
        /// The joint's name.
        joint: String,
        /// Which limit ("velocity", ...).
        limit: &'static str,
        /// The value read.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// The robot has more joints than the transcription supports.
    #[error("{dof} joints: the transcriptions support 1..={max} joints")]
    UnsupportedDof {
        /// Joints of the model.
        dof: usize,
        /// Supported maximum.
        max: usize,
    },
    /// A parameter index is out of range.
    #[error("parameter index {index} out of range (the problem has {count} parameters)")]
    ParameterIndex {
        /// Offending index.
        index: usize,
        /// Number of parameters.
        count: usize,
    },
    /// A motor-torque constraint on a joint without drive data (or without a motor-torque limit).
    #[error("joint {joint}: motor-torque limit requested but the drive has no finite limit")]
    MissingDriveLimit {
        /// Joint index.
        joint: usize,
    },
    /// From bahn-bspline.
    #[error(transparent)]
    Bspline(#[from] bahn_bspline::BsplineError),
    /// From bahn-nlp.
    #[error(transparent)]
    Nlp(#[from] bahn_nlp::NlpError),
    /// From bahn-kinematics.
    #[error(transparent)]
    Kinematics(#[from] bahn_kinematics::KinematicsError),
    /// From bahn-dynamics.
    #[error(transparent)]
    Dynamics(#[from] bahn_dynamics::DynamicsError),
}

/// Result alias.
pub type Result<T> = std::result::Result<T, OcpError>;
