//! The error type of this crate.

use thiserror::Error;

/// Everything that can go wrong when building a dynamic model or running its algorithms.
///
/// ```
/// use bahn_dynamics::DynamicsError;
/// let e = DynamicsError::DimensionMismatch { what: "q", expected: 6, got: 5 };
/// assert_eq!(e.to_string(), "q: expected 6 values, got 5");
/// ```
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DynamicsError {
    /// The kinematic layer reported an error (URDF, chain).
    #[error(transparent)]
    Kinematics(#[from] bahn_kinematics::KinematicsError),
    /// A link's mass properties are not physical.
    #[error("link '{link}': {reason}")]
    InvalidInertia {
        /// The link (or "payload").
        link: String,
        /// What is wrong, with the offending values.
        reason: String,
    },
    /// An argument vector has the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    DimensionMismatch {
        /// Which argument.
        what: &'static str,
        /// Expected length (usually the number of joints).
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A value is NaN or infinite.
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        /// Which argument.
        what: &'static str,
        /// Index of the value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The mass matrix is not positive definite at this configuration (a massless chain end
    /// or a model error).
    #[error("the mass matrix is not positive definite at this configuration")]
    MassMatrixNotPositiveDefinite,
    /// A solve with the mass matrix's factor was asked for, but the workspace holds no factor
    /// of its current mass matrix (no forward dynamics since the mass matrix was computed).
    #[error("no Cholesky factor of the current mass matrix: run the forward dynamics first")]
    NoMassFactor,
    /// An argument is outside its admissible range.
    #[error("invalid argument `{name}` = {value}: {reason}")]
    InvalidArgument {
        /// Argument name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// A drive-data file could not be read or parsed (the message has line and column).
    #[error("drive data {source_name}: {message}")]
    DriveFile {
        /// The file (or "string").
        source_name: String,
        /// What went wrong, with its position in the file.
        message: String,
    },
    /// A drive-data entry names a joint the chain does not have.
    #[error("drive data names joint '{joint}', which is not a movable joint of the chain")]
    UnknownJoint {
        /// The name given.
        joint: String,
    },
    /// Drive or friction parameters that are not admissible.
    #[error("joint '{joint}': {reason}")]
    InvalidDrive {
        /// The joint.
        joint: String,
        /// What is wrong, with the value.
        reason: String,
    },
    /// A B-spline trajectory could not be evaluated.
    #[error(transparent)]
    Trajectory(#[from] bahn_bspline::BsplineError),
    /// A simulation stopped before the end of its span: the adaptive integrator could not
    /// keep its error below the tolerance, the torque input gave a non-finite torque, the
    /// state became non-finite, or the dynamics failed at a state reached (e.g. a mass
    /// matrix that is not positive definite). Nothing computed is lost: `partial` is the
    /// trajectory up to the last accepted step, at `t`.
    #[error("integration failed at t = {t} s: {reason}")]
    IntegrationFailed {
        /// Time reached (s): the last accepted step, where `partial` ends.
        t: f64,
        /// Why, with the message of the underlying error where there is one.
        reason: String,
        /// The trajectory from t = 0 up to `t`.
        partial: Box<crate::simulate::Trajectory>,
    },
}

/// Result alias of this crate.
///
/// ```
/// fn check() -> bahn_dynamics::Result<()> { Ok(()) }
/// assert!(check().is_ok());
/// ```
pub type Result<T> = std::result::Result<T, DynamicsError>;
