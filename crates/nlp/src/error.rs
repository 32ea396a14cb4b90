//! Hard errors ([`NlpError`]) and the solve outcome ([`SolveStatus`]).

/// The user callback that produced a non-finite value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Callback {
    /// [`Problem::objective`](crate::Problem::objective).
    Objective,
    /// [`Problem::gradient`](crate::Problem::gradient).
    Gradient,
    /// [`Problem::constraints`](crate::Problem::constraints).
    Constraints,
    /// [`Problem::jacobian_values`](crate::Problem::jacobian_values).
    Jacobian,
    /// [`Problem::hessian_values`](crate::Problem::hessian_values).
    Hessian,
}

impl core::fmt::Display for Callback {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Callback::Objective => "objective",
            Callback::Gradient => "gradient",
            Callback::Constraints => "constraints",
            Callback::Jacobian => "jacobian_values",
            Callback::Hessian => "hessian_values",
        })
    }
}

/// Hard errors: invalid problem data or settings, a callback that keeps returning
/// non-finite values, a derivative the problem does not provide.
///
/// ```
/// use bahn_nlp::NlpError;
/// let e = NlpError::InconsistentVariableBounds { index: 2, lower: 1.0, upper: 0.0 };
/// assert!(e.to_string().contains("variable 2"));
/// ```
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NlpError {
    /// The problem has no variables.
    #[error("empty problem: the problem has no variables")]
    EmptyProblem,
    /// A slice or structure has the wrong length.
    #[error("dimension mismatch in {what}: expected {expected}, got {got}")]
    DimensionMismatch {
        /// What has the wrong size.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A sparsity structure entry is out of range.
    #[error("{what} entry {entry} = ({row}, {col}) is out of range ({nrows} x {ncols})")]
    StructureOutOfRange {
        /// `"jacobian"`, `"hessian"`, ...
        what: &'static str,
        /// Position in the structure list.
        entry: usize,
        /// Row index given.
        row: usize,
        /// Column index given.
        col: usize,
        /// Number of rows allowed.
        nrows: usize,
        /// Number of columns allowed.
        ncols: usize,
    },
    /// Variable bounds with `lower > upper` or NaN.
    #[error("inconsistent bounds on variable {index}: lower {lower} > upper {upper} (or NaN)")]
    InconsistentVariableBounds {
        /// Variable index.
        index: usize,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// Constraint bounds with `lower > upper` or NaN.
    #[error("inconsistent bounds on constraint {index}: lower {lower} > upper {upper} (or NaN)")]
    InconsistentConstraintBounds {
        /// Constraint index.
        index: usize,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// A non-finite start value.
    #[error("start point entry {index} is not finite ({value})")]
    NonFiniteStart {
        /// Variable index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A setting out of range.
    #[error("invalid setting {name} = {value}: {reason}")]
    InvalidSetting {
        /// Setting name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// A callback returned NaN or ∞ and the step could not be cut back to avoid it.
    #[error(
        "callback {callback} returned a non-finite value (entry {index}) at iteration {iteration}"
    )]
    NonFiniteEvaluation {
        /// Which callback.
        callback: Callback,
        /// First non-finite entry.
        index: usize,
        /// Iteration number.
        iteration: usize,
    },
    /// The problem does not implement a derivative that was requested.
    #[error("the problem does not provide {what}")]
    MissingDerivative {
        /// The derivative, e.g. `"∂f/∂p"`.
        what: &'static str,
    },
    /// The KKT matrix could not be factorized (structural problem).
    #[error("KKT factorization failed: {0}")]
    Factorization(String),
}

/// The outcome of a solve. Separate from [`NlpError`]: a solve that ran returns a
/// status together with its best iterate.
///
/// ```
/// use bahn_nlp::SolveStatus;
/// assert!(SolveStatus::Solved.is_success());
/// assert!(!SolveStatus::LocallyInfeasible.is_success());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveStatus {
    /// Converged to the requested tolerance.
    Solved,
    /// Converged to the acceptable tolerance only.
    SolvedToAcceptableLevel,
    /// Converged to a stationary point of the constraint violation with violation > 0.
    LocallyInfeasible,
    /// The objective decreases without bound (or the iterates diverge) on the feasible set.
    Unbounded,
    /// The iteration limit was reached.
    MaxIterations,
    /// The wall-time limit was reached.
    MaxWallTime,
    /// The line search and restoration phase failed to make progress.
    RestorationFailed,
    /// A callback returned non-finite values; see [`SolveResult::failure`](crate::SolveResult::failure).
    EvaluationError,
    /// The linear algebra failed (inertia correction exhausted).
    NumericalError,
    /// The problem passed to [`Solver::solve`](crate::Solver::solve) does not match
    /// the structure the solver was built for; see [`SolveResult::failure`](crate::SolveResult::failure).
    InvalidProblem,
}

impl SolveStatus {
    /// `true` for [`SolveStatus::Solved`] and [`SolveStatus::SolvedToAcceptableLevel`].
    ///
    /// ```
    /// assert!(bahn_nlp::SolveStatus::SolvedToAcceptableLevel.is_success());
    /// ```
    pub fn is_success(self) -> bool {
        matches!(
            self,
            SolveStatus::Solved | SolveStatus::SolvedToAcceptableLevel
        )
    }
}
