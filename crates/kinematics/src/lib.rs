//! Kinematics of serial robots for trajectory planning (thesis Chapter 3).
//!
//! * [`KinematicModel`]: an immutable serial chain read from URDF
//!   ([`KinematicModel::from_urdf_file`]) or built with [`ChainBuilder`] (DH, modified DH,
//!   generic joint transforms).
//! * [`Workspace`]: reusable storage; [`KinematicModel::forward_kinematics`] computes poses
//!   and the geometric Jacobian, [`KinematicModel::motion`] also its time derivatives up to
//!   `J⃛` and the tip twist derivatives up to `V⃛`, exactly and without allocation.
//!
//! Twists and Jacobian rows are ordered `(ω, v)` (thesis (3.2.3)), in base-frame axes, at the
//! tip origin. All algorithms are generic over `T: nalgebra::RealField + Copy`, so dual
//! numbers (num-dual) differentiate through them.
//!
//! ```
//! use bahn_kinematics::{ChainBuilder, Workspace};
//! let model = ChainBuilder::new("planar2")
//!     .revolute_dh("j1", 0.5, 0.0, 0.0, 0.0)
//!     .revolute_dh("j2", 0.5, 0.0, 0.0, 0.0)
//!     .build()?;
//! let mut ws = Workspace::<f64>::new(&model);
//! model.motion(&mut ws, &[&[0.3, 0.4], &[1.0, -1.0]])?;
//! let v = ws.tip_twist()?;
//! assert!((v[2] - 0.0).abs() < 1e-15); // ω_z = q̇1 + q̇2
//! # Ok::<(), bahn_kinematics::KinematicsError>(())
//! ```
#![deny(missing_docs)]
// `!(x > 0.0)` is used on purpose: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod analysis;
mod error;
mod ik;
mod kinematics;
mod linalg;
mod model;
mod orientation;
mod pieper;
mod redundancy;
mod task;
mod urdf;
pub mod velocity;

pub use analysis::PlanarBoundary;
pub use error::{KinematicsError, Result};
pub use ik::{IkReport, IkSettings, ROTATION_TOLERANCE, planar_3r_ik};
pub use kinematics::{MAX_ORDER, Pose, Workspace};
pub use model::{
    ChainBuilder, Frame, Inertial, Joint, JointDynamics, JointKind, JointLimits, KinematicModel,
};
/// The nalgebra version this crate's API uses (re-exported so callers match it).
pub use nalgebra;
pub use orientation::{
    AxesFrame, Axis, RotationSequence, SequenceAngles, matrix_from_quaternion, orientation_error,
    quaternion_from_matrix,
};
pub use redundancy::NullspaceBasis;
pub use task::{Task, wrap_angle};

#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
