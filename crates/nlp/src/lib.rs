//! bahn-nlp
#![deny(missing_docs)]
pub mod dual;
mod error;
mod ipm;
pub mod kkt;
mod problem;
mod settings;
pub use error::{Callback, NlpError, SolveStatus};
pub use ipm::{IterationLog, Residuals, SolveResult, Solver, Timings, WarmStart};
pub use problem::Problem;
pub use settings::{BarrierStrategy, LinearSolver, Settings};
