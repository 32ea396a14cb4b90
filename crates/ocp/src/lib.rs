//! # bahn-ocp
//!
//! Optimal-control transcriptions for serial robots: a robot (from bahn-dynamics), a task and
//! its limits become a [`bahn_nlp::Problem`] with exact sparse first and second derivatives.
//!
//! * [`SplineProblem`] — B-spline collocation (thesis (4.2.4)): control points and the
//!   duration as variables, convex-hull limits on `q, q̇, q̈, q⃛`, [`PointTerm`] rows (torques,
//!   motor torques, work space, boundary conditions) at check points, minimum time and
//!   pseudo-energy objectives, parameters for re-planning.
//! * [`Trajectory`] — the result, sampled at any `t`, with torques.
//! * [`verify`] — checks every limit on a fine grid, between check points too;
//!   [`refine_admissible`] refines a solved plan's check points until it is admissible, and
//!   [`solve_admissible`] solves and refines; [`verify_state_space`] and
//!   [`refine_admissible_state_space`] do the same for state-space plans (more RK4 steps, more
//!   intervals, a tighter solve).
//!
//! ```
//! use bahn_ocp::*;
//! # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
//! let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
//! // Rest to rest, joint 1 turns by 1 rad, minimum time under velocity and acceleration limits.
//! let spec = SplineSpec {
//!     start: Boundary::Rest(vec![0.0; 4]),
//!     end: Boundary::Rest(vec![1.0, 0.0, 0.0, 0.0]),
//!     limits: JointLimits { velocity: vec![2.0; 4], acceleration: vec![20.0; 4], ..Default::default() },
//!     ..SplineSpec::new(model)
//! };
//! let problem = SplineProblem::new(spec)?;
//! let mut solver = bahn_nlp::Solver::new(&problem, bahn_nlp::Settings::default())?;
//! let r = solver.solve(&problem);
//! assert_eq!(r.status, bahn_nlp::SolveStatus::Solved);
//! // Bang-bang lower bound: 1 rad at 2 rad/s with 20 rad/s² ramps takes 0.6 s.
//! assert!(r.objective > 0.6 && r.objective < 0.7);
//! # Ok::<(), bahn_ocp::OcpError>(())
//! ```
#![deny(missing_docs)]

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

mod duals;
mod error;
pub mod furuta;
mod guess;
mod pattern;
pub mod point;
mod robot_derivatives;
mod running;
pub mod scara4;
mod shooting;
mod single;
mod spline;
mod state_refine;
mod state_trajectory;
mod statespace;
mod trajectory;
pub mod ur5e;
mod verify;

pub use error::{OcpError, Result};
pub use guess::{interpolation_guess, nearest_configuration};
pub use point::{MAX_DOF, PointTerm};
pub use running::{RunningCost, RunningScratch, WithRunningCost};
pub use shooting::{StateSpaceProblem, StateSpaceSpec, StateTranscription, TerminalFunction};
pub use single::{InputBasis, SingleShootingProblem, SingleShootingSpec};
pub use spline::{
    Boundary, CostFunction, CostTerm, CustomCost, Duration, JointLimits, MAX_COST_INPUTS,
    Objective, PointConstraint, SplineGrid, SplineProblem, SplineSpec,
};
pub use state_refine::{
    refine_admissible_single_shooting, refine_admissible_state_space,
    solve_admissible_single_shooting, solve_admissible_state_space,
};
pub use state_trajectory::{
    RobotStateSample, StateTrajectory, verify_single_shooting, verify_state_space,
};
pub use statespace::{RobotScratch, RobotStateSpace, StateSpace, check_structure};
pub use trajectory::{SAMPLE_TIME_TOLERANCE, Trajectory, TrajectorySample};
pub use verify::{
    AdmissiblePlan, MAX_VERIFY_TOLERANCE, RefineRound, RefineSettings, RefineStop, Refinement,
    VerificationReport, VerifySettings, Violation, refine_admissible, solve_admissible, verify,
};
