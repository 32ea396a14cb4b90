//! The error type of this crate.

use thiserror::Error;

/// Everything that can go wrong when building a model or evaluating kinematics.
///
/// Every variant names the joint, link or element at fault, so that the message alone
/// locates the problem.
///
/// ```
/// use bahn_kinematics::{KinematicModel, KinematicsError};
/// let err = KinematicModel::from_urdf_str("<robot name='r'><link name='a'/></robot>", "a", "b")
///     .unwrap_err();
/// assert!(matches!(err, KinematicsError::UnknownLink { .. }));
/// assert!(err.to_string().contains("'b'"));
/// ```
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum KinematicsError {
    /// The URDF text could not be parsed (malformed XML or a missing required attribute).
    #[error("URDF {origin} could not be parsed: {message}")]
    UrdfParse {
        /// Where the text came from: `file '<path>'` for
        /// [`KinematicModel::from_urdf_file`](crate::KinematicModel::from_urdf_file), `string`
        /// for [`KinematicModel::from_urdf_str`](crate::KinematicModel::from_urdf_str).
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// The URDF file could not be read.
    #[error("URDF file '{path}' could not be read: {message}")]
    Io {
        /// The path given.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// A link name (base, tip, or a joint's parent/child) does not exist.
    #[error("unknown link '{link}' ({context})")]
    UnknownLink {
        /// The missing link.
        link: String,
        /// Where it was referenced.
        context: String,
    },
    /// A frame name asked for does not exist in the chain.
    #[error("unknown frame '{frame}'")]
    UnknownFrame {
        /// The frame name asked for.
        frame: String,
    },
    /// Two links or two joints share a name.
    #[error("duplicate {kind} name '{name}'")]
    DuplicateName {
        /// "link" or "joint".
        kind: &'static str,
        /// The duplicated name.
        name: String,
    },
    /// A link has more than one parent joint, or the joints form a cycle.
    #[error("link '{link}' is not in a tree: {reason}")]
    NotATree {
        /// The link where the problem was found.
        link: String,
        /// What is wrong.
        reason: String,
    },
    /// The tip link is not below the base link in the kinematic tree.
    #[error("tip link '{tip}' is not a descendant of base link '{base}'")]
    NoChain {
        /// Base link name.
        base: String,
        /// Tip link name.
        tip: String,
    },
    /// A joint type this serial-chain model cannot represent lies in the chain.
    #[error(
        "joint '{joint}' of type {kind} in the chain is not supported (only revolute, continuous, prismatic and fixed)"
    )]
    UnsupportedJoint {
        /// The joint name.
        joint: String,
        /// Its type.
        kind: String,
    },
    /// A mimic joint lies in the chain.
    #[error(
        "joint '{joint}' in the chain mimics joint '{mimicked}': mimic joints are not supported"
    )]
    MimicJoint {
        /// The joint name.
        joint: String,
        /// The joint it mimics.
        mimicked: String,
    },
    /// A number in the description is NaN or infinite where a finite value is required.
    #[error("non-finite number in {element}: {field} = {value}")]
    NonFinite {
        /// The element, e.g. "joint 'j1' origin".
        element: String,
        /// The attribute or field.
        field: String,
        /// The value read.
        value: f64,
    },
    /// An input argument (a joint coordinate or one of its time derivatives, a vector or a
    /// matrix entry) is NaN or infinite. For a dual number its real part is meant.
    ///
    /// ```
    /// use bahn_kinematics::{ChainBuilder, KinematicsError, Workspace};
    /// let m = ChainBuilder::new("r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).build()?;
    /// let mut ws = Workspace::<f64>::new(&m);
    /// let err = m.motion(&mut ws, &[&[0.0], &[f64::NAN]]).unwrap_err();
    /// assert!(matches!(err, KinematicsError::NonFiniteInput { what: "q_dot", index: 0, .. }));
    /// assert_eq!(err.to_string(), "q_dot[0] = NaN is not finite");
    /// # Ok::<(), KinematicsError>(())
    /// ```
    #[error("{what}{} = {value} is not finite", entry_suffix(*.index, *.column))]
    NonFiniteInput {
        /// The argument, e.g. "q", "q_dot", "J".
        what: &'static str,
        /// Index of the entry in a slice or vector; the row for a matrix.
        index: usize,
        /// The column for a matrix, `None` for a slice or vector.
        column: Option<usize>,
        /// The value (the real part for dual numbers).
        value: f64,
    },
    /// A joint axis has zero length.
    #[error("joint '{joint}' has a zero axis")]
    ZeroAxis {
        /// The joint name.
        joint: String,
    },
    /// Joint limits are inconsistent (lower > upper, or negative velocity/effort).
    #[error("joint '{joint}' has invalid limits: {reason}")]
    InvalidLimits {
        /// The joint name.
        joint: String,
        /// What is wrong.
        reason: String,
    },
    /// A slice or matrix passed in has the wrong size.
    #[error("{what} has length {got}, expected {expected}")]
    DimensionMismatch {
        /// What was passed, e.g. "q".
        what: &'static str,
        /// The size required.
        expected: usize,
        /// The size passed.
        got: usize,
    },
    /// An argument is outside its valid range.
    #[error("invalid argument {what}: {reason}")]
    InvalidArgument {
        /// The argument.
        what: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A linear system is (numerically) singular: a kinematic or algorithmic singularity.
    #[error("{what} is singular: smallest singular value {sigma_min:e} below {threshold:e}")]
    Singular {
        /// The matrix, e.g. "J Jᵀ" or "J_nr".
        what: &'static str,
        /// Its smallest singular value.
        sigma_min: f64,
        /// The threshold used.
        threshold: f64,
    },
    /// A pose cannot be reached by a closed-form inverse kinematics.
    #[error("pose unreachable: {reason}")]
    Unreachable {
        /// Why.
        reason: String,
    },
}

/// `[i]` for a vector entry, `[(i, j)]` (nalgebra's indexing) for a matrix entry.
fn entry_suffix(index: usize, column: Option<usize>) -> String {
    match column {
        None => format!("[{index}]"),
        Some(c) => format!("[({index}, {c})]"),
    }
}

/// Shorthand for results of this crate.
///
/// ```
/// fn ok() -> bahn_kinematics::Result<()> { Ok(()) }
/// assert!(ok().is_ok());
/// ```
pub type Result<T> = std::result::Result<T, KinematicsError>;
