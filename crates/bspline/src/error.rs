//! The error type of this crate.

use thiserror::Error;

/// Everything that can go wrong when building or evaluating a B-spline.
///
/// Every variant carries the offending value so that the message alone
/// locates the problem.
///
/// ```
/// use bahn_bspline::{BsplineError, KnotVector};
/// let err = KnotVector::new(vec![0.0, 0.0, 1.0, 0.5, 1.0, 1.0], 1).unwrap_err();
/// assert!(matches!(err, BsplineError::DecreasingKnots { index: 3, .. }));
/// ```
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BsplineError {
    /// A knot is smaller than its predecessor.
    #[error("knots must be non-decreasing: knot[{index}] = {value} < knot[{}] = {previous}", index - 1)]
    DecreasingKnots {
        /// Index of the offending knot.
        index: usize,
        /// Its value.
        value: f64,
        /// The value of the knot before it.
        previous: f64,
    },
    /// A knot value occurs more than `degree + 1` times.
    #[error(
        "knot {value} (first at index {index}) has multiplicity {multiplicity}, more than degree + 1 = {max}"
    )]
    MultiplicityTooHigh {
        /// Index of the first occurrence.
        index: usize,
        /// The knot value.
        value: f64,
        /// How often it occurs.
        multiplicity: usize,
        /// The maximum allowed, degree + 1.
        max: usize,
    },
    /// Fewer control points (or knots) than the degree requires.
    #[error("degree {degree} needs at least {needed} control points, got {got}")]
    TooFewControlPoints {
        /// The degree of the curve.
        degree: usize,
        /// Minimum number of control points, degree + 1.
        needed: usize,
        /// The number given.
        got: usize,
    },
    /// A knot, control point, parameter or data value is NaN or infinite.
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        /// Which input holds the value (e.g. "knot", "control point coordinate").
        what: &'static str,
        /// Its index in that input.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The curve's parameter domain [a, b] is empty (a = b).
    #[error("the parameter domain [{a}, {b}] is empty")]
    EmptyDomain {
        /// Lower end a.
        a: f64,
        /// Upper end b.
        b: f64,
    },
    /// A parameter lies outside the domain [a, b]. Parameters are never clamped.
    #[error("parameter t = {t} lies outside the domain [{a}, {b}]")]
    ParameterOutOfDomain {
        /// The parameter.
        t: f64,
        /// Lower end of the domain.
        a: f64,
        /// Upper end of the domain.
        b: f64,
    },
    /// The number of control-point coordinates does not match `n_control_points * dim`.
    #[error("{what}: expected {expected} values, got {got}")]
    DimensionMismatch {
        /// Which argument has the wrong size.
        what: &'static str,
        /// Size expected.
        expected: usize,
        /// Size given.
        got: usize,
    },
    /// The dimension (number of columns) of a curve is zero.
    #[error("a curve needs at least one coordinate (dim >= 1)")]
    ZeroDimension,
    /// An argument is outside its admissible range (tolerance, time, count ...).
    #[error("invalid argument `{name}` = {value}: {reason}")]
    InvalidArgument {
        /// Name of the argument.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is required of it.
        reason: &'static str,
    },
    /// A constrained approximation has more equality constraints than unknowns.
    #[error(
        "{constraints} equality constraints per coordinate but only {control_points} control points"
    )]
    TooManyConstraints {
        /// Number of equality constraints.
        constraints: usize,
        /// Number of control points.
        control_points: usize,
    },
    /// The KKT system of a constrained approximation is (numerically) singular.
    #[error(
        "the approximation problem is rank-deficient: the data do not determine all {control_points} \
         control points (or the constraints are dependent); smallest/largest pivot ratio {ratio:e}"
    )]
    RankDeficient {
        /// Number of control points.
        control_points: usize,
        /// Smallest over largest absolute pivot of the factorization.
        ratio: f64,
    },
    /// Adaptive quadrature did not reach its tolerance.
    #[error(
        "arc length quadrature did not reach tolerance {tolerance:e} on [{t0}, {t1}] (estimated error {error:e})"
    )]
    QuadratureFailed {
        /// Start of the interval.
        t0: f64,
        /// End of the interval.
        t1: f64,
        /// Requested tolerance.
        tolerance: f64,
        /// Error estimate reached.
        error: f64,
    },
}

/// Result alias of this crate.
///
/// ```
/// fn degree() -> bahn_bspline::Result<usize> { Ok(bahn_bspline::KnotVector::open_uniform(3, 4)?.degree()) }
/// assert_eq!(degree().unwrap(), 3);
/// ```
pub type Result<T> = std::result::Result<T, BsplineError>;
