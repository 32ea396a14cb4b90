//! Forward dynamics by the articulated-body algorithm (Featherstone), in the joint-axis
//! aligned body frames of the model. An O(n) alternative to CRBA + Cholesky; see the
//! benchmark for which is faster at a given number of joints.

use crate::algorithms::Workspace;
use crate::error::{DynamicsError, Result};
use crate::model::DynamicModel;
use nalgebra::{Matrix3, Matrix6, RealField, Vector6};

/// Reusable storage of [`DynamicModel::forward_dynamics_aba`].
///
/// ```
/// # use bahn_dynamics::{AbaWorkspace, DynamicModel};
/// # use bahn_kinematics::ChainBuilder;
/// # use nalgebra::{Isometry3, Vector3};
/// # let model = DynamicModel::new(ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?)?;
/// let ws = AbaWorkspace::<f64>::new(&model);
/// # Ok::<(), bahn_dynamics::DynamicsError>(())
/// ```
#[derive(Debug, Clone)]
pub struct AbaWorkspace<T: RealField + Copy> {
    kinematics: Workspace<T>,
    /// Motion transforms parent → body.
    x: Vec<Matrix6<T>>,
    v: Vec<Vector6<T>>,
    c: Vec<Vector6<T>>,
    inertia: Vec<Matrix6<T>>,
    bias: Vec<Vector6<T>>,
    u_vec: Vec<Vector6<T>>,
    d: Vec<T>,
    u: Vec<T>,
}

impl<T: RealField + Copy> AbaWorkspace<T> {
    /// Storage for `model`.
    ///
    /// ```
    /// # use bahn_dynamics::{AbaWorkspace, DynamicModel};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Vector3};
    /// # let model = DynamicModel::new(ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?)?;
    /// let _ws = AbaWorkspace::<f64>::new(&model);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn new(model: &DynamicModel) -> Self {
        let n = model.dof();
        Self {
            kinematics: Workspace::new(model),
            x: vec![Matrix6::zeros(); n],
            v: vec![Vector6::zeros(); n],
            c: vec![Vector6::zeros(); n],
            inertia: vec![Matrix6::zeros(); n],
            bias: vec![Vector6::zeros(); n],
            u_vec: vec![Vector6::zeros(); n],
            d: vec![T::zero(); n],
            u: vec![T::zero(); n],
        }
    }
}

/// Motion cross product `v ×ₘ w` for spatial vectors (angular; linear).
fn cross_motion<T: RealField + Copy>(v: &Vector6<T>, w: &Vector6<T>) -> Vector6<T> {
    let (o, l) = (
        v.fixed_rows::<3>(0).into_owned(),
        v.fixed_rows::<3>(3).into_owned(),
    );
    let (wo, wl) = (
        w.fixed_rows::<3>(0).into_owned(),
        w.fixed_rows::<3>(3).into_owned(),
    );
    let a = o.cross(&wo);
    let b = o.cross(&wl) + l.cross(&wo);
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// Force cross product `v ×* f` for a motion `v` and a force `f = (moment; force)`.
fn cross_force<T: RealField + Copy>(v: &Vector6<T>, f: &Vector6<T>) -> Vector6<T> {
    let (o, l) = (
        v.fixed_rows::<3>(0).into_owned(),
        v.fixed_rows::<3>(3).into_owned(),
    );
    let (n, fl) = (
        f.fixed_rows::<3>(0).into_owned(),
        f.fixed_rows::<3>(3).into_owned(),
    );
    let a = o.cross(&n) + l.cross(&fl);
    let b = o.cross(&fl);
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

impl DynamicModel {
    /// Forward dynamics `q̈ = M(q)⁻¹ (τ − C(q, q̇) q̇ − g(q))` by the articulated-body algorithm
    /// (rigid bodies and payload, like [`DynamicModel::forward_dynamics`]).
    ///
    /// # Errors
    /// Wrong slice lengths ([`DynamicsError::DimensionMismatch`]); a NaN or infinite entry of
    /// `q`, `qd` or `tau` ([`DynamicsError::NonFinite`], naming the argument and the entry; of
    /// a dual number: its value part); and [`DynamicsError::MassMatrixNotPositiveDefinite`]
    /// when an articulated inertia about a joint axis is not positive (a massless chain end,
    /// where `M(q)` is singular).
    ///
    /// ```
    /// # use bahn_dynamics::{AbaWorkspace, DynamicModel, RigidInertia, Workspace};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-6))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let mut ws = AbaWorkspace::new(&model);
    /// let mut qdd = [0.0f64];
    /// model.forward_dynamics_aba(&mut ws, &[0.0], &[0.0], &[0.0], &mut qdd)?;
    /// assert!((qdd[0] - 9.81 * 0.5 / (0.25 + 1e-6)).abs() < 1e-9);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn forward_dynamics_aba<T: RealField + Copy>(
        &self,
        ws: &mut AbaWorkspace<T>,
        q: &[T],
        qd: &[T],
        tau: &[T],
        qdd: &mut [T],
    ) -> Result<()> {
        let n = self.dof();
        self.prepare(
            &mut ws.kinematics,
            &[
                ("q", q.len()),
                ("qd", qd.len()),
                ("tau", tau.len()),
                ("qdd", qdd.len()),
            ],
            &[("q", q), ("qd", qd), ("tau", tau)],
            q,
        )?;
        let k = &ws.kinematics;
        let z = T::zero();
        // Pass 1: velocities, velocity-product accelerations, rigid-body inertias and biases.
        for i in 0..n {
            let (r, p) = (k.rotation(i), k.position(i));
            let rt = r.transpose();
            let mut x = Matrix6::zeros();
            x.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
            x.fixed_view_mut::<3, 3>(3, 3).copy_from(&rt);
            x.fixed_view_mut::<3, 3>(3, 0)
                .copy_from(&(-(rt * p.cross_matrix())));
            let s_qd = if self.joints[i].prismatic {
                Vector6::new(z, z, z, z, z, qd[i])
            } else {
                Vector6::new(z, z, qd[i], z, z, z)
            };
            let v_parent = if i == 0 {
                Vector6::zeros()
            } else {
                ws.v[i - 1]
            };
            let v = x * v_parent + s_qd;
            ws.c[i] = cross_motion(&v, &s_qd);
            let (m, h, inertia) = k.body(i);
            let hx = h.cross_matrix();
            let mut spatial = Matrix6::zeros();
            spatial.fixed_view_mut::<3, 3>(0, 0).copy_from(&inertia);
            spatial.fixed_view_mut::<3, 3>(0, 3).copy_from(&hx);
            spatial
                .fixed_view_mut::<3, 3>(3, 0)
                .copy_from(&hx.transpose());
            spatial
                .fixed_view_mut::<3, 3>(3, 3)
                .copy_from(&(Matrix3::identity() * m));
            ws.bias[i] = cross_force(&v, &(spatial * v));
            ws.inertia[i] = spatial;
            ws.v[i] = v;
            ws.x[i] = x;
        }
        // Pass 2: articulated inertias, tip to base.
        for i in (0..n).rev() {
            let axis = if self.joints[i].prismatic { 5 } else { 2 };
            let u_vec = ws.inertia[i].column(axis).into_owned();
            let d = u_vec[axis];
            if !(d > T::zero()) {
                // The articulated inertia about the joint axis vanishes (a massless chain
                // end): M(q) is singular, as the Cholesky path reports.
                return Err(DynamicsError::MassMatrixNotPositiveDefinite);
            }
            let u = tau[i] - ws.bias[i][axis];
            ws.u_vec[i] = u_vec;
            ws.d[i] = d;
            ws.u[i] = u;
            if i > 0 {
                let ia = ws.inertia[i] - u_vec * u_vec.transpose() / d;
                let pa = ws.bias[i] + ia * ws.c[i] + u_vec * (u / d);
                let xt = ws.x[i].transpose();
                ws.inertia[i - 1] += xt * ia * ws.x[i];
                ws.bias[i - 1] += xt * pa;
            }
        }
        // Pass 3: accelerations, base to tip; the base accelerates against gravity.
        let g = ws.kinematics.gravity();
        let mut a_parent = Vector6::new(z, z, z, -g.x, -g.y, -g.z);
        for i in 0..n {
            let axis = if self.joints[i].prismatic { 5 } else { 2 };
            let a_prime = ws.x[i] * a_parent + ws.c[i];
            let value = (ws.u[i] - ws.u_vec[i].dot(&a_prime)) / ws.d[i];
            qdd[i] = value;
            let mut a = a_prime;
            a[axis] += value;
            a_parent = a;
        }
        Ok(())
    }
}
