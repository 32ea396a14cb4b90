//! # bahn-nlp
//!
//! A primal-dual interior-point solver for nonlinear programs
//!
//! ```text
//! min f(w, p)  s.t.  w_l ≤ w ≤ w_u,  g_l ≤ g(w, p) ≤ g_u
//! ```
//!
//! following the filter line-search method of Wächter & Biegler (2006), the
//! algorithm behind Ipopt, on a sparse LDLᵀ KKT core built on faer.
//!
//! * [`Problem`] — the problem trait (bounds, f, ∇f, g, sparse Jacobian, sparse
//!   lower-triangular Hessian of the Lagrangian, optional parametric derivatives).
//! * [`Solver`] — built once per problem structure (patterns, symbolic
//!   factorization, storage), then [`Solver::solve`] / [`Solver::solve_warm`].
//! * [`Settings`] (defaults + validation), [`SolveStatus`] (outcome) apart from
//!   [`NlpError`] (hard errors), [`SolveResult`] (best iterate, multipliers,
//!   residuals, timings).
//! * [`kkt`] — the KKT core (also for the sensitivity layer), [`dual`] — exact
//!   derivative blocks with num-dual and a block-sparse problem, [`check`] — a
//!   finite-difference derivative checker.
//!
//! ```
//! use bahn_nlp::dual::{BlockProblem, DenseBlock, num_dual::DualNum};
//! use bahn_nlp::{Settings, SolveStatus, Solver};
//!
//! // HS071: min x0 x3 (x0 + x1 + x2) + x2  s.t.  x0 x1 x2 x3 ≥ 25, Σ xᵢ² = 40, 1 ≤ x ≤ 5
//! struct Objective;
//! impl DenseBlock<4> for Objective {
//!     fn num_outputs(&self) -> usize { 1 }
//!     fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 4], _: &[f64], o: &mut [T]) {
//!         o[0] = x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2];
//!     }
//! }
//! struct Constraints;
//! impl DenseBlock<4> for Constraints {
//!     fn num_outputs(&self) -> usize { 2 }
//!     fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 4], _: &[f64], o: &mut [T]) {
//!         o[0] = x[0] * x[1] * x[2] * x[3];
//!         o[1] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3];
//!     }
//! }
//! let mut p = BlockProblem::new(4, 0);
//! for i in 0..4 { p.set_bounds(i, 1.0, 5.0).unwrap(); }
//! p.set_initial_point(&[1.0, 5.0, 5.0, 1.0]).unwrap();
//! p.add_objective(Objective, [0, 1, 2, 3]).unwrap();
//! p.add_constraint(Constraints, [0, 1, 2, 3], &[25.0, 40.0], &[f64::INFINITY, 40.0]).unwrap();
//!
//! let mut solver = Solver::new(&p, Settings::default()).unwrap();
//! let r = solver.solve(&p);
//! assert_eq!(r.status, SolveStatus::Solved);
//! assert!((r.objective - 17.0140173).abs() < 1e-6);
//! assert!(r.iterations <= 8);
//! ```
#![deny(missing_docs)]

pub mod check;
pub mod dual;
mod error;
mod ipm;
pub mod kkt;
mod problem;
pub mod sensitivity;
mod settings;

pub use error::{Callback, NlpError, SolveStatus};
pub use ipm::{IterationLog, Residuals, SolveResult, Solver, Timings, WarmStart};
pub use problem::Problem;
pub use settings::{BarrierStrategy, LinearSolver, Settings};

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
