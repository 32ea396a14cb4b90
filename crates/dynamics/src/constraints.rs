//! Systems with holonomic constraints `g(q) = 0` (thesis Appendix B.1): the equations of
//! motion (B.1.7)
//!
//! `[M  −Aᵀ; A  0] (q̈; λ) = (τ − h; −Ȧ q̇ − 2α ġ − β² g)`,   `A = ∂g/∂q`,
//!
//! solved as in (B.1.8)–(B.1.9) with one Cholesky factorization of `M` reused for all solves:
//! `λ = (A M⁻¹ Aᵀ)⁻¹ (−Ȧq̇ − 2αġ − β²g − A M⁻¹ (τ − h))`, `q̈ = M⁻¹ (τ − h + Aᵀ λ)`. The terms
//! with α, β are Baumgarte's stabilization of the constraint drift (α = β = 0 switches it
//! off). The constraint function is written once, generically over the scalar type; its
//! Jacobian `A` and the term `Ȧ q̇ = q̇ᵀ ∇²g q̇` come exactly from dual and hyper-dual numbers.
//!
//! ```
//! use bahn_dynamics::constraints::{ConstrainedSystem, HolonomicConstraints};
//! use bahn_dynamics::{DynamicModel, RigidInertia};
//! use bahn_kinematics::ChainBuilder;
//! use nalgebra::{Isometry3, Matrix3, RealField, Vector3};
//!
//! /// A point mass on a revolute arm whose angle is pinned to zero: g(q) = q.
//! struct Pinned;
//! impl HolonomicConstraints for Pinned {
//!     fn count(&self) -> usize { 1 }
//!     fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]) { g[0] = q[0]; }
//! }
//! let kin = ChainBuilder::new("arm").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
//! let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
//! let model = DynamicModel::with_inertias(kin, &[bob])?;
//! let system = ConstrainedSystem::new(&model, Pinned, 0.0, 0.0)?;
//! let mut ws = system.workspace();
//! let (mut qdd, mut lambda) = ([0.0], [0.0]);
//! system.accelerations(&mut ws, &[0.0], &[0.0], &[0.0], &mut qdd, &mut lambda)?;
//! assert!(qdd[0].abs() < 1e-12);               // the constraint holds the arm
//! assert!((lambda[0] + 0.5 * 9.81).abs() < 1e-9); // by the torque that rnea needs, −m g l
//! # Ok::<(), bahn_dynamics::DynamicsError>(())
//! ```

use crate::algorithms::{Workspace, check_args, check_finite};
use crate::error::{DynamicsError, Result};
use crate::model::DynamicModel;
use nalgebra::{DMatrix, DVector, RealField};
use num_dual::{Dual64, HyperDual64};

/// Holonomic constraints `g(q) = 0` of `count()` equations on the joint coordinates.
///
/// Implement [`HolonomicConstraints::evaluate`] generically over the scalar: the derivatives
/// the constrained equations of motion need are obtained from it exactly.
///
/// ```
/// # use bahn_dynamics::constraints::*;
/// # use bahn_dynamics::{DynamicModel, RigidInertia};
/// # use bahn_kinematics::ChainBuilder;
/// # use nalgebra::{Isometry3, Matrix3, RealField, Vector3};
/// # struct Pinned;
/// # impl HolonomicConstraints for Pinned { fn count(&self) -> usize { 1 } fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]) { g[0] = q[0]; } }
/// # let kin = ChainBuilder::new("a").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
/// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
/// # let model = DynamicModel::with_inertias(kin, &[bob])?;
/// let mut g = [0.0];
/// Pinned.evaluate(&[0.25], &mut g);
/// assert_eq!((Pinned.count(), g[0]), (1, 0.25));
/// # Ok::<(), bahn_dynamics::DynamicsError>(())
/// ```
pub trait HolonomicConstraints {
    /// Number of constraint equations `m`.
    fn count(&self) -> usize;
    /// Writes `g(q)` (`m` values) to `g`.
    fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]);
}

/// A dynamic model with holonomic constraints and Baumgarte stabilization.
///
/// The constraints must be independent (`A` of full row rank) at the configurations visited;
/// otherwise [`ConstrainedSystem::accelerations`] reports a singular constraint matrix.
///
/// ```
/// # use bahn_dynamics::constraints::*;
/// # use bahn_dynamics::{DynamicModel, RigidInertia};
/// # use bahn_kinematics::ChainBuilder;
/// # use nalgebra::{Isometry3, Matrix3, RealField, Vector3};
/// # struct Pinned;
/// # impl HolonomicConstraints for Pinned { fn count(&self) -> usize { 1 } fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]) { g[0] = q[0]; } }
/// # let kin = ChainBuilder::new("a").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
/// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
/// # let model = DynamicModel::with_inertias(kin, &[bob])?;
/// let system = ConstrainedSystem::new(&model, Pinned, 1.0, 1.0)?;
/// assert_eq!(system.model().dof(), 1);
/// # Ok::<(), bahn_dynamics::DynamicsError>(())
/// ```
pub struct ConstrainedSystem<'a, C: HolonomicConstraints> {
    model: &'a DynamicModel,
    constraints: C,
    alpha: f64,
    beta: f64,
}

/// Scratch memory of [`ConstrainedSystem::accelerations`].
///
/// ```
/// # use bahn_dynamics::constraints::*;
/// # use bahn_dynamics::DynamicModel;
/// # use bahn_kinematics::ChainBuilder;
/// # use nalgebra::{Isometry3, RealField, Vector3};
/// # struct Pinned;
/// # impl HolonomicConstraints for Pinned { fn count(&self) -> usize { 1 } fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]) { g[0] = q[0]; } }
/// # let model = DynamicModel::new(ChainBuilder::new("a").revolute("j", Isometry3::identity(), Vector3::y()).build()?)?;
/// let system = ConstrainedSystem::new(&model, Pinned, 5.0, 5.0)?;
/// let ws = system.workspace();
/// # Ok::<(), bahn_dynamics::DynamicsError>(())
/// ```
pub struct ConstraintWorkspace {
    dynamics: Workspace<f64>,
    jacobian: DMatrix<f64>,
    g: Vec<f64>,
    dual_q: Vec<Dual64>,
    dual_g: Vec<Dual64>,
    hyper_q: Vec<HyperDual64>,
    hyper_g: Vec<HyperDual64>,
    minv_at: DMatrix<f64>,
    schur: DMatrix<f64>,
    mass_factor: DMatrix<f64>,
    schur_factor: DMatrix<f64>,
    rhs: DVector<f64>,
    forces: DVector<f64>,
}

impl<'a, C: HolonomicConstraints> ConstrainedSystem<'a, C> {
    /// A constrained system with Baumgarte parameters `alpha, beta ≥ 0` (1/s); `2α ġ + β² g`
    /// is added to the constraint acceleration.
    ///
    /// ```
    /// # use bahn_dynamics::constraints::*;
    /// # use bahn_dynamics::DynamicModel;
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, RealField, Vector3};
    /// # struct Pinned;
    /// # impl HolonomicConstraints for Pinned { fn count(&self) -> usize { 1 } fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]) { g[0] = q[0]; } }
    /// # let model = DynamicModel::new(ChainBuilder::new("a").revolute("j", Isometry3::identity(), Vector3::y()).build()?)?;
    /// assert!(ConstrainedSystem::new(&model, Pinned, -1.0, 0.0).is_err());
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn new(model: &'a DynamicModel, constraints: C, alpha: f64, beta: f64) -> Result<Self> {
        for (name, value) in [("alpha", alpha), ("beta", beta)] {
            if !(value >= 0.0 && value.is_finite()) {
                return Err(DynamicsError::InvalidArgument {
                    name,
                    value,
                    reason: "Baumgarte parameters must be finite and >= 0 (1/s)",
                });
            }
        }
        if constraints.count() == 0 || constraints.count() > model.dof() {
            return Err(DynamicsError::InvalidArgument {
                name: "constraint count",
                value: constraints.count() as f64,
                reason: "need 1 <= m <= number of joints independent constraints",
            });
        }
        Ok(Self {
            model,
            constraints,
            alpha,
            beta,
        })
    }

    /// The dynamic model.
    ///
    /// ```
    /// # use bahn_dynamics::constraints::*;
    /// # use bahn_dynamics::{DynamicModel, RigidInertia};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, RealField, Vector3};
    /// # struct Pinned;
    /// # impl HolonomicConstraints for Pinned { fn count(&self) -> usize { 1 } fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]) { g[0] = q[0]; } }
    /// # let kin = ChainBuilder::new("a").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let system = ConstrainedSystem::new(&model, Pinned, 0.0, 0.0)?;
    /// assert_eq!(system.model().dof(), 1);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn model(&self) -> &DynamicModel {
        self.model
    }

    /// Scratch memory sized for this system.
    ///
    /// ```
    /// # use bahn_dynamics::constraints::*;
    /// # use bahn_dynamics::{DynamicModel, RigidInertia};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, RealField, Vector3};
    /// # struct Pinned;
    /// # impl HolonomicConstraints for Pinned { fn count(&self) -> usize { 1 } fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]) { g[0] = q[0]; } }
    /// # let kin = ChainBuilder::new("a").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let system = ConstrainedSystem::new(&model, Pinned, 0.0, 0.0)?;
    /// let _ws = system.workspace();
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn workspace(&self) -> ConstraintWorkspace {
        let (n, m) = (self.model.dof(), self.constraints.count());
        ConstraintWorkspace {
            dynamics: Workspace::new(self.model),
            jacobian: DMatrix::zeros(m, n),
            g: vec![0.0; m],
            dual_q: vec![Dual64::from(0.0); n],
            dual_g: vec![Dual64::from(0.0); m],
            hyper_q: vec![HyperDual64::from(0.0); n],
            hyper_g: vec![HyperDual64::from(0.0); m],
            minv_at: DMatrix::zeros(n, m),
            schur: DMatrix::zeros(m, m),
            mass_factor: DMatrix::zeros(n, n),
            schur_factor: DMatrix::zeros(m, m),
            rhs: DVector::zeros(n),
            forces: DVector::zeros(m),
        }
    }

    /// The constraint residual `g(q)` (e.g. to monitor drift).
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for `q` without one value per joint or `g` without
    /// one per constraint; [`DynamicsError::NonFinite`] for a NaN or infinite entry of `q`,
    /// naming the entry.
    ///
    /// ```
    /// # use bahn_dynamics::constraints::*;
    /// # use bahn_dynamics::{DynamicModel, RigidInertia};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, RealField, Vector3};
    /// # struct Pinned;
    /// # impl HolonomicConstraints for Pinned { fn count(&self) -> usize { 1 } fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]) { g[0] = q[0]; } }
    /// # let kin = ChainBuilder::new("a").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let system = ConstrainedSystem::new(&model, Pinned, 0.0, 0.0)?;
    /// let mut g = [0.0];
    /// system.residual(&[1e-3], &mut g)?;
    /// assert_eq!(g, [1e-3]);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn residual(&self, q: &[f64], g: &mut [f64]) -> Result<()> {
        let m = self.constraints.count();
        if q.len() != self.model.dof() || g.len() != m {
            return Err(DynamicsError::DimensionMismatch {
                what: "q or g",
                expected: self.model.dof(),
                got: q.len(),
            });
        }
        check_finite(&[("q", q)])?;
        self.constraints.evaluate(q, g);
        Ok(())
    }

    /// Accelerations `q̈` and constraint forces `λ` (generalized, `A^T λ` acts on the joints)
    /// at state `(q, q̇)` under joint torques `τ`.
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints (or a workspace of another model) (`lambda`: one per constraint);
    /// [`DynamicsError::NonFinite`] for a NaN or infinite entry of `q`, `qd` or `tau`, naming
    /// the argument and the entry; [`DynamicsError::MassMatrixNotPositiveDefinite`], and
    /// [`DynamicsError::InvalidArgument`] for dependent constraints.
    ///
    /// ```
    /// # use bahn_dynamics::constraints::*;
    /// # use bahn_dynamics::{DynamicModel, RigidInertia};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, RealField, Vector3};
    /// # struct Pinned;
    /// # impl HolonomicConstraints for Pinned { fn count(&self) -> usize { 1 } fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]) { g[0] = q[0]; } }
    /// # let kin = ChainBuilder::new("a").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let system = ConstrainedSystem::new(&model, Pinned, 0.0, 0.0)?;
    /// let mut ws = system.workspace();
    /// let (mut qdd, mut lambda) = ([0.0], [0.0]);
    /// system.accelerations(&mut ws, &[0.0], &[0.0], &[1.0], &mut qdd, &mut lambda)?;
    /// assert!(qdd[0].abs() < 1e-12 && lambda[0] < 0.0);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn accelerations(
        &self,
        ws: &mut ConstraintWorkspace,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        qdd: &mut [f64],
        lambda: &mut [f64],
    ) -> Result<()> {
        let (n, m) = (self.model.dof(), self.constraints.count());
        for (what, expected, got) in [
            ("lambda", m, lambda.len()),
            ("tau", n, tau.len()),
            ("constraint workspace (constraints)", m, ws.g.len()),
            ("constraint workspace (joints)", n, ws.dual_q.len()),
        ] {
            if got != expected {
                return Err(DynamicsError::DimensionMismatch {
                    what,
                    expected,
                    got,
                });
            }
        }
        check_args(
            self.model,
            &mut ws.dynamics,
            &[("q", q.len()), ("qd", qd.len()), ("qdd", qdd.len())],
        )?;
        check_finite(&[("q", q), ("qd", qd), ("tau", tau)])?;
        // τ − h (bias by RNEA), and M into the dynamics workspace.
        self.model.bias_unchecked(&mut ws.dynamics, q, qd, qdd);
        for i in 0..n {
            qdd[i] = tau[i] - qdd[i];
        }
        self.model.crba_unchecked(&mut ws.dynamics, q);
        // g, A = ∂g/∂q column by column (dual numbers).
        self.constraints.evaluate(q, &mut ws.g);
        for k in 0..n {
            for i in 0..n {
                ws.dual_q[i] = Dual64::new(q[i], if i == k { 1.0 } else { 0.0 });
            }
            self.constraints.evaluate(&ws.dual_q, &mut ws.dual_g);
            for r in 0..m {
                ws.jacobian[(r, k)] = ws.dual_g[r].eps;
            }
        }
        // Ȧ q̇ = q̇ᵀ ∇²g q̇: hyper-dual numbers with both infinitesimal directions along q̇.
        for i in 0..n {
            ws.hyper_q[i] = HyperDual64::new(q[i], qd[i], qd[i], 0.0);
        }
        self.constraints.evaluate(&ws.hyper_q, &mut ws.hyper_g);
        // Right-hand side of the constraint rows: −Ȧq̇ − 2α ġ − β² g, with ġ = A q̇.
        for r in 0..m {
            let gdot: f64 = (0..n).map(|k| ws.jacobian[(r, k)] * qd[k]).sum();
            ws.forces[r] =
                -ws.hyper_g[r].eps1eps2 - 2.0 * self.alpha * gdot - self.beta * self.beta * ws.g[r];
        }
        // One Cholesky factorization of M for the solves of (B.1.8)–(B.1.9); the factor buffers
        // are moved in and out, so nothing is allocated.
        let mut factor = std::mem::replace(&mut ws.mass_factor, DMatrix::zeros(0, 0));
        factor.copy_from(ws.dynamics.mass_matrix());
        let Some(chol) = nalgebra::linalg::Cholesky::new(factor) else {
            ws.mass_factor = DMatrix::zeros(n, n);
            return Err(DynamicsError::MassMatrixNotPositiveDefinite);
        };
        ws.minv_at.copy_from(&ws.jacobian.transpose());
        chol.solve_mut(&mut ws.minv_at);
        ws.rhs.copy_from_slice(qdd);
        chol.solve_mut(&mut ws.rhs);
        // Schur complement A M⁻¹ Aᵀ and λ.
        ws.schur.gemm(1.0, &ws.jacobian, &ws.minv_at, 0.0);
        for r in 0..m {
            let a_minv_f: f64 = (0..n).map(|k| ws.jacobian[(r, k)] * ws.rhs[k]).sum();
            ws.forces[r] -= a_minv_f;
        }
        ws.mass_factor = chol.unpack();
        let mut factor = std::mem::replace(&mut ws.schur_factor, DMatrix::zeros(0, 0));
        factor.copy_from(&ws.schur);
        let Some(schur) = nalgebra::linalg::Cholesky::new(factor) else {
            ws.schur_factor = DMatrix::zeros(m, m);
            return Err(DynamicsError::InvalidArgument {
                name: "constraint Jacobian",
                value: 0.0,
                reason: "A M^-1 A^T is singular: the constraints are dependent at this configuration",
            });
        };
        schur.solve_mut(&mut ws.forces);
        ws.schur_factor = schur.unpack();
        lambda.copy_from_slice(ws.forces.as_slice());
        // q̈ = M⁻¹(τ − h) + M⁻¹Aᵀ λ.
        for i in 0..n {
            qdd[i] = ws.rhs[i] + (0..m).map(|r| ws.minv_at[(i, r)] * lambda[r]).sum::<f64>();
        }
        Ok(())
    }
}

impl ConstraintWorkspace {
    /// Number of constraint equations served.
    pub(crate) fn g_len(&self) -> usize {
        self.g.len()
    }
}
