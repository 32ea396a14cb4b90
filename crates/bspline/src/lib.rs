//! B-spline curves as optimal trajectory planning uses them (A. Reiter, *Optimal Path and
//! Trajectory Planning for Serial Robots*, 2020, Section 2.2 and Appendix A).
//!
//! * [`KnotVector`]: validated knots, span search, Cox–de Boor basis functions (2.2.2) and
//!   their derivatives, computing only the `p + 1` non-zero ones.
//! * [`BSpline`]: curves in `R^dim` (control points row-major), evaluation by basis functions
//!   or de Boor, derivatives w.r.t. the parameter of any order (direct, or as derivative curves
//!   (2.2.7)), sparse rows of the derivatives w.r.t. the control points (2.2.10), knot insertion
//!   and degree elevation.
//! * [`PowerBasisForm`]: the per-interval matrix form (2.2.3)–(2.2.5) and its derivatives (2.2.8).
//! * [`ConstrainedApproximation`]: least-squares fitting with equality constraints (2.2.11),
//!   interpolation as a special case.
//! * [`TimeScaled`]: a curve over `τ ∈ [0, 1]` used as a trajectory over `t = τ T`, with the
//!   derivatives w.r.t. the duration `T` (free terminal time).
//! * [`ArcLength`] and [`arc_length_parameterization`]: arc length by adaptive Gauss–Legendre
//!   quadrature and its inverse as a B-spline (Algorithm 4, QP (A.1.2)).
//!
//! Hot-path methods (`*_into`) take a caller-owned [`Workspace`] and output slices and do not
//! allocate. Parameters outside the domain are errors, never clamped.
//!
//! ```
//! use bahn_bspline::{BSpline, KnotVector};
//! // A cubic joint trajectory with 6 control points for 2 joints, over t in [0, 2] s.
//! let knots = KnotVector::open_uniform_on(3, 6, 0.0, 2.0)?;
//! let ctrl = vec![0.0, 0.0,  0.0, 0.0,  0.5, 1.0,  1.0, 1.5,  1.5, 2.0,  1.5, 2.0];
//! let q = BSpline::new(knots, 2, ctrl)?;
//! let mut ws = q.workspace();
//! let mut out = [0.0; 8]; // q, q', q'', q''' for both joints
//! q.derivatives_into(1.0, 3, &mut ws, &mut out)?;
//! assert!(out[2].abs() > 0.0); // joint 1 moves at t = 1 s
//! # Ok::<(), bahn_bspline::BsplineError>(())
//! ```
#![deny(missing_docs)]

mod approx;
mod arclength;
mod curve;
mod elevate;
mod error;
mod knots;
mod power;
mod timescale;

pub use approx::{ConstrainedApproximation, interpolate};
pub use arclength::{ArcLength, ArcLengthSettings, arc_length_parameterization, gauss_legendre};
pub use curve::{BSpline, Workspace};
pub use error::{BsplineError, Result};
pub use knots::{BasisScratch, KnotVector};
pub use power::{PowerBasisForm, differentiation_matrix};
pub use timescale::TimeScaled;

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctest;
