//! Rigid-body dynamics of serial robots (see the crate README; thesis (4.2.1f), (5.2.2i), Appendix B).
//!
//! * [`DynamicModel`]: a kinematic chain ([`bahn_kinematics::KinematicModel`]) with validated
//!   mass properties, gravity and a changeable tip payload.
//! * Inverse dynamics by the recursive Newton–Euler algorithm ([`DynamicModel::rnea`]), gravity
//!   and bias torques, the mass matrix by the composite-rigid-body algorithm
//!   ([`DynamicModel::mass_matrix`]), the Coriolis matrix with `Ṁ − 2C` skew-symmetric,
//!   forward dynamics through a Cholesky factorization of `M`, kinetic and potential energy.
//! * [`drives`]: gear ratios, reflected rotor inertia, motor torques and limits, viscous,
//!   Coulomb and Stribeck friction, and the TOML drive-data file beside a URDF.
//! * [`constraints`]: systems with holonomic constraints (Appendix B, (B.1.7)–(B.1.9)) with
//!   Baumgarte stabilization.
//! * [`simulate`]: fixed-step RK4 and adaptive Dormand–Prince integration of the equations of
//!   motion under a torque input.
//!
//! All algorithms take the model and a reusable [`Workspace`] and are generic over
//! `T: nalgebra::RealField + Copy`, so num-dual numbers give exact derivatives of torques.
//! Units: SI (m, kg, s, rad, N, N m).
//!
//! Bad input is an error, never a result full of NaN: an argument of the wrong length is a
//! [`DynamicsError::DimensionMismatch`], and a NaN or infinite entry of a joint-space input
//! (`q`, `qd`, `qdd`, `tau`, weights, times; of a dual number its value part) is a
//! [`DynamicsError::NonFinite`] that names the argument, the entry and the value — checked
//! once at each public entry point, before the algorithm runs.
//!
//! ```
//! use bahn_dynamics::{DynamicModel, Workspace};
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/ur5e.urdf");
//! let model = DynamicModel::from_urdf_file(path, "base_link", "tool0")?;
//! let mut ws = Workspace::new(&model);
//! let q = [0.1, -1.2, 1.0, -0.5, 1.5, 0.0];
//! let mut tau = [0.0f64; 6];
//! model.rnea(&mut ws, &q, &[0.0; 6], &[0.0; 6], &mut tau)?;
//! assert!(tau[1].abs() > 1.0); // the shoulder holds the arm against gravity
//! # Ok::<(), bahn_dynamics::DynamicsError>(())
//! ```
#![deny(missing_docs)]

mod aba;
mod adjoint;
mod algorithms;
pub mod constraints;
pub mod drives;
mod error;
mod model;
pub mod simulate;

pub use aba::AbaWorkspace;
pub use algorithms::Workspace;
pub use drives::{Drive, Friction, FrictionMode, LimitKind, LimitViolation};
pub use error::{DynamicsError, Result};
pub use model::{DynamicModel, InertiaCheck, RigidInertia};

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctest;
