//! Recursive Newton–Euler inverse dynamics, the composite-rigid-body mass matrix, the
//! Coriolis matrix, forward dynamics and energies.

use crate::error::{DynamicsError, Result};
use crate::model::DynamicModel;
use nalgebra::{ComplexField, DMatrix, DVector, Matrix3, RealField, Vector3};
use num_dual::Dual64;

/// Reusable storage for the algorithms of one model and one scalar type.
///
/// ```
/// use bahn_dynamics::{DynamicModel, Workspace};
/// # use bahn_kinematics::ChainBuilder;
/// # use nalgebra::{Isometry3, Vector3};
/// # let model = DynamicModel::new(ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?)?;
/// let ws: Workspace<f64> = Workspace::new(&model);
/// assert_eq!(ws.dof(), 1);
/// # Ok::<(), bahn_dynamics::DynamicsError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Workspace<T: RealField + Copy> {
    /// Rotation of body i+1 relative to body i (its parent).
    pub(crate) rot: Vec<Matrix3<T>>,
    /// Origin of body i+1 in body i.
    pub(crate) pos: Vec<Vector3<T>>,
    pub(crate) force: Vec<Vector3<T>>,
    pub(crate) torque: Vec<Vector3<T>>,
    /// The last RNEA's body velocities, accelerations and linear accelerations (body frames),
    /// the parent's angular velocity in body i's frame, and the acceleration of body i's origin
    /// in the parent frame — kept for the adjoint pass.
    pub(crate) omega: Vec<Vector3<T>>,
    pub(crate) domega: Vec<Vector3<T>>,
    pub(crate) acc: Vec<Vector3<T>>,
    pub(crate) omega_in: Vec<Vector3<T>>,
    pub(crate) acc_origin: Vec<Vector3<T>>,
    /// Adjoint buffers of the adjoint RNEA.
    pub(crate) bar: Vec<[Vector3<T>; 5]>,
    /// Composite inertias (mass, first moment, inertia about the body origin).
    comp_mass: Vec<T>,
    comp_h: Vec<Vector3<T>>,
    comp_i: Vec<Matrix3<T>>,
    /// Mass matrix (n×n) of the last CRBA.
    mass: DMatrix<T>,
    /// The model's constants converted to `T` once (re-converted when the model changes).
    pub(crate) consts: Constants<T>,
    /// Cholesky factor storage for forward dynamics.
    factor: DMatrix<T>,
    /// `factor` is the Cholesky factor of `mass` (set by a successful forward dynamics, reset
    /// whenever `mass` changes).
    factored: bool,
    pub(crate) rhs: DVector<T>,
}

impl<T: RealField + Copy> Workspace<T> {
    /// Storage for `model`.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, Workspace};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Vector3};
    /// # let model = DynamicModel::new(ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?)?;
    /// let ws = Workspace::<f64>::new(&model);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn new(model: &DynamicModel) -> Self {
        let n = model.dof();
        let z = Vector3::zeros();
        Self {
            rot: vec![Matrix3::identity(); n],
            pos: vec![z; n],
            force: vec![z; n],
            torque: vec![z; n],
            omega: vec![z; n],
            domega: vec![z; n],
            acc: vec![z; n],
            omega_in: vec![z; n],
            acc_origin: vec![z; n],
            bar: vec![[z; 5]; n],
            comp_mass: vec![T::zero(); n],
            comp_h: vec![z; n],
            comp_i: vec![Matrix3::zeros(); n],
            mass: DMatrix::zeros(n, n),
            consts: Constants::new(model),
            factor: DMatrix::zeros(n, n),
            factored: false,
            rhs: DVector::zeros(n),
        }
    }

    /// Number of joints served.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, Workspace};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Vector3};
    /// # let model = DynamicModel::new(ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?)?;
    /// assert_eq!(Workspace::<f64>::new(&model).dof(), 1);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn dof(&self) -> usize {
        self.rot.len()
    }

    /// The mass matrix computed by the last [`DynamicModel::mass_matrix`] call.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, Workspace};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Vector3};
    /// # let model = DynamicModel::new(ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?)?;
    /// let ws = Workspace::<f64>::new(&model);
    /// assert_eq!(ws.mass_matrix().nrows(), 1);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn mass_matrix(&self) -> &DMatrix<T> {
        &self.mass
    }

    /// Solves `M X = B` in place (`B` with `n` rows, any number of columns) with the Cholesky
    /// factor of the mass matrix that the last forward dynamics
    /// ([`DynamicModel::forward_dynamics`], [`DynamicModel::forward_dynamics_with_drives`])
    /// computed — `M` as [`Workspace::mass_matrix`] returns it, with the drives' reflected
    /// inertias where they were included — without factorizing again.
    ///
    /// # Errors
    /// [`DynamicsError::NoMassFactor`] when no factor of the current mass matrix is held
    /// (no forward dynamics yet, or the mass matrix was recomputed since);
    /// [`DynamicsError::DimensionMismatch`] for `B` without `n` rows.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, Workspace};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let model = DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let mut ws = Workspace::new(&model);
    /// let mut b = nalgebra::DMatrix::<f64>::identity(4, 4);
    /// assert!(ws.solve_with_mass_factor(&mut b).is_err()); // nothing factored yet
    /// let mut qdd = [0.0; 4];
    /// model.forward_dynamics(&mut ws, &[0.1, 0.2, 0.3, 0.4], &[0.0; 4], &[1.0; 4], &mut qdd)?;
    /// ws.solve_with_mass_factor(&mut b)?; // M⁻¹
    /// let eye = ws.mass_matrix() * &b;
    /// assert!((eye - nalgebra::DMatrix::<f64>::identity(4, 4)).amax() < 1e-12);
    /// model.mass_matrix(&mut ws, &[0.5; 4])?; // a new mass matrix: the factor is stale
    /// assert!(ws.solve_with_mass_factor(&mut b).is_err());
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn solve_with_mass_factor(&self, b: &mut DMatrix<T>) -> Result<()> {
        if !self.factored {
            return Err(DynamicsError::NoMassFactor);
        }
        if b.nrows() != self.dof() {
            return Err(DynamicsError::DimensionMismatch {
                what: "B (rows)",
                expected: self.dof(),
                got: b.nrows(),
            });
        }
        // L Lᵀ X = B: forward, then backward substitution (the factor's diagonal is > 0)
        self.factor.solve_lower_triangular_mut(b);
        self.factor.tr_solve_lower_triangular_mut(b);
        Ok(())
    }

    /// Rotation of body `i + 1` in body `i` after the last placement.
    pub(crate) fn rotation(&self, i: usize) -> Matrix3<T> {
        self.rot[i]
    }

    /// Origin of body `i + 1` in body `i` after the last placement.
    pub(crate) fn position(&self, i: usize) -> Vector3<T> {
        self.pos[i]
    }

    /// Mass properties of body `i` (aligned frame): mass, first moment, inertia about origin.
    pub(crate) fn body(&self, i: usize) -> (T, Vector3<T>, Matrix3<T>) {
        (
            self.consts.mass[i],
            self.consts.first_moment[i],
            self.consts.inertia[i],
        )
    }

    /// Gravity in the base frame.
    pub(crate) fn gravity(&self) -> Vector3<T> {
        self.consts.gravity
    }

    /// Adds `diag(values)` to the stored mass matrix (reflected rotor inertias).
    /// Adds the reflected rotor inertias `i² J_m` of `drives` to the mass matrix's diagonal.
    pub(crate) fn add_reflected_inertia(&mut self, drives: &[crate::Drive]) {
        self.factored = false;
        for (i, d) in drives.iter().enumerate() {
            self.mass[(i, i)] += c::<T>(d.gear_ratio * d.gear_ratio * d.rotor_inertia);
        }
    }
}

/// Model constants in the workspace's scalar type.
#[derive(Debug, Clone)]
pub(crate) struct Constants<T: RealField + Copy> {
    stamp: u64,
    pub(crate) rotation: Vec<Matrix3<T>>,
    position: Vec<Vector3<T>>,
    pub(crate) mass: Vec<T>,
    pub(crate) first_moment: Vec<Vector3<T>>,
    pub(crate) inertia: Vec<Matrix3<T>>,
    gravity: Vector3<T>,
}

impl<T: RealField + Copy> Constants<T> {
    fn new(model: &DynamicModel) -> Self {
        Self {
            stamp: model.stamp,
            rotation: model.joints.iter().map(|j| m3(&j.rotation)).collect(),
            position: model.joints.iter().map(|j| v3(&j.position)).collect(),
            mass: model.bodies.iter().map(|b| c(b.mass)).collect(),
            first_moment: model.bodies.iter().map(|b| v3(&b.first_moment)).collect(),
            inertia: model.bodies.iter().map(|b| m3(&b.inertia)).collect(),
            gravity: v3(&model.gravity),
        }
    }
}

#[inline]
fn c<T: RealField + Copy>(x: f64) -> T {
    nalgebra::convert(x)
}

#[inline]
fn v3<T: RealField + Copy>(v: &Vector3<f64>) -> Vector3<T> {
    Vector3::new(c(v.x), c(v.y), c(v.z))
}

#[inline]
fn m3<T: RealField + Copy>(m: &Matrix3<f64>) -> Matrix3<T> {
    m.map(|x| c(x))
}

/// `a · Rz(q)`: the first two columns of `a` rotated by `q`, the third kept.
#[inline]
fn times_rot_z<T: RealField + Copy>(a: &Matrix3<T>, q: T) -> Matrix3<T> {
    let (sin, cos) = q.sin_cos();
    let (c0, c1) = (a.column(0).into_owned(), a.column(1).into_owned());
    Matrix3::from_columns(&[
        c0 * cos + c1 * sin,
        c1 * cos - c0 * sin,
        a.column(2).into_owned(),
    ])
}

/// `v × (0, 0, a)`.
#[inline]
fn cross_z<T: RealField + Copy>(v: &Vector3<T>, a: T) -> Vector3<T> {
    Vector3::new(v.y * a, -(v.x * a), T::zero())
}

/// `v + (0, 0, a)`.
#[inline]
fn plus_z<T: RealField + Copy>(mut v: Vector3<T>, a: T) -> Vector3<T> {
    v.z += a;
    v
}

/// Checks argument lengths and brings the workspace's constants up to date with the model.
pub(crate) fn check_args<T: RealField + Copy>(
    model: &DynamicModel,
    ws: &mut Workspace<T>,
    args: &[(&'static str, usize)],
) -> Result<()> {
    let n = model.dof();
    if ws.dof() != n {
        return Err(DynamicsError::DimensionMismatch {
            what: "workspace",
            expected: n,
            got: ws.dof(),
        });
    }
    for &(what, got) in args {
        if got != n {
            return Err(DynamicsError::DimensionMismatch {
                what,
                expected: n,
                got,
            });
        }
    }
    if ws.consts.stamp != model.stamp {
        ws.consts = Constants::new(model);
    }
    Ok(())
}

/// Checks that the named inputs hold finite values only: the first NaN or infinite entry is a
/// [`DynamicsError::NonFinite`] naming the argument, the entry and its value. Dual numbers
/// are checked by their value part (`ComplexField::is_finite`), and the error carries that
/// value. One pass over the inputs: for the public entry points, not the algorithms' loops.
pub(crate) fn check_finite<T: RealField + Copy>(args: &[(&'static str, &[T])]) -> Result<()> {
    for &(what, values) in args {
        if let Some(index) = values.iter().position(|v| !ComplexField::is_finite(v)) {
            return Err(DynamicsError::NonFinite {
                what,
                index,
                value: nalgebra::try_convert::<T, f64>(values[index]).unwrap_or(f64::NAN),
            });
        }
    }
    Ok(())
}

impl DynamicModel {
    /// Checks argument lengths and that the inputs `finite` are finite, syncs the workspace's
    /// constants and places the joints at `q`.
    pub(crate) fn prepare<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        args: &[(&'static str, usize)],
        finite: &[(&'static str, &[T])],
        q: &[T],
    ) -> Result<()> {
        check_args(self, ws, args)?;
        check_finite(finite)?;
        self.place(ws, q);
        Ok(())
    }

    /// Joint transforms of the current configuration into the workspace.
    fn place<T: RealField + Copy>(&self, ws: &mut Workspace<T>, q: &[T]) {
        let k = &ws.consts;
        for i in 0..self.joints.len() {
            let (r0, p0) = (&k.rotation[i], k.position[i]);
            if self.joints[i].prismatic {
                ws.rot[i] = *r0;
                ws.pos[i] = p0 + r0.column(2) * q[i];
            } else {
                ws.rot[i] = times_rot_z(r0, q[i]);
                ws.pos[i] = p0;
            }
        }
    }

    /// Recursive Newton–Euler inverse dynamics: the joint forces/torques
    /// `τ = M(q) q̈ + C(q, q̇) q̇ + g(q)` (N m for revolute, N for prismatic joints) of the rigid
    /// bodies and payload, without friction or drives. Written to `tau`; no allocation.
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints (or a workspace of another model); [`DynamicsError::NonFinite`] for a NaN or
    /// infinite entry of `q`, `qd` or `qdd` (of a dual number: its value part), naming the
    /// argument and the entry.
    ///
    /// ```
    /// use bahn_dynamics::{DynamicModel, RigidInertia, Workspace};
    /// use bahn_kinematics::ChainBuilder;
    /// use nalgebra::{Isometry3, Matrix3, Vector3};
    /// // Pendulum about y with a 1 kg point-like mass 0.5 m out on x, held horizontal:
    /// // the gravity torque is m g l = 4.905 N m.
    /// let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-6))?;
    /// let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let mut ws = Workspace::<f64>::new(&model);
    /// let mut tau = [0.0f64];
    /// model.rnea(&mut ws, &[0.0], &[0.0], &[0.0], &mut tau)?;
    /// assert!((tau[0] + 4.905).abs() < 1e-12); // torque about +y that holds the mass up
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn rnea<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        tau: &mut [T],
    ) -> Result<()> {
        check_args(
            self,
            ws,
            &[
                ("q", q.len()),
                ("qd", qd.len()),
                ("qdd", qdd.len()),
                ("tau", tau.len()),
            ],
        )?;
        check_finite(&[("q", q), ("qd", qd), ("qdd", qdd)])?;
        self.rnea_unchecked(ws, q, qd, qdd, tau, true);
        Ok(())
    }

    /// RNEA core; `with_gravity = false` drops the gravity term.
    pub(crate) fn rnea_unchecked<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        tau: &mut [T],
        with_gravity: bool,
    ) {
        let n = self.dof();
        self.place(ws, q);
        let two: T = c(2.0);
        // Base: at rest, accelerating upwards against gravity.
        let mut omega_p = Vector3::<T>::zeros();
        let mut domega_p = Vector3::<T>::zeros();
        let mut acc_p = if with_gravity {
            -ws.consts.gravity
        } else {
            Vector3::zeros()
        };
        for i in 0..n {
            // Joint axis = local z (aligned frames).
            let rt = ws.rot[i].transpose();
            let p = ws.pos[i];
            let acc_origin = acc_p + domega_p.cross(&p) + omega_p.cross(&omega_p.cross(&p));
            let omega_in = rt * omega_p;
            let (omega, domega, acc) = if self.joints[i].prismatic {
                let omega = omega_in;
                let acc = plus_z(rt * acc_origin + cross_z(&omega, qd[i] * two), qdd[i]);
                (omega, rt * domega_p, acc)
            } else {
                let omega = plus_z(omega_in, qd[i]);
                let domega = plus_z(rt * domega_p + cross_z(&omega_in, qd[i]), qdd[i]);
                (omega, domega, rt * acc_origin)
            };
            let (m, h, inertia) = (
                ws.consts.mass[i],
                ws.consts.first_moment[i],
                ws.consts.inertia[i],
            );
            ws.omega[i] = omega;
            ws.domega[i] = domega;
            ws.acc[i] = acc;
            ws.omega_in[i] = omega_in;
            ws.acc_origin[i] = acc_origin;
            ws.force[i] = acc * m + domega.cross(&h) + omega.cross(&omega.cross(&h));
            ws.torque[i] = inertia * domega + omega.cross(&(inertia * omega)) + h.cross(&acc);
            omega_p = omega;
            domega_p = domega;
            acc_p = acc;
        }
        for i in (0..n).rev() {
            if i + 1 < n {
                let f_child = ws.rot[i + 1] * ws.force[i + 1];
                let n_child = ws.rot[i + 1] * ws.torque[i + 1] + ws.pos[i + 1].cross(&f_child);
                ws.force[i] += f_child;
                ws.torque[i] += n_child;
            }
            tau[i] = if self.joints[i].prismatic {
                ws.force[i].z
            } else {
                ws.torque[i].z
            };
        }
    }

    /// Gravity torques `g(q)` (RNEA with `q̇ = q̈ = 0`).
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints (or a workspace of another model); [`DynamicsError::NonFinite`] for a NaN or
    /// infinite entry of `q` (of a dual number: its value part), naming the argument and the
    /// entry.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, RigidInertia, Workspace};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-6))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let mut ws = Workspace::<f64>::new(&model);
    /// let mut g = [0.0];
    /// model.gravity_torques(&mut ws, &[std::f64::consts::FRAC_PI_2], &mut g)?; // hanging down
    /// assert!(g[0].abs() < 1e-12);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn gravity_torques<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        g: &mut [T],
    ) -> Result<()> {
        check_args(self, ws, &[("q", q.len()), ("g", g.len())])?;
        check_finite(&[("q", q)])?;
        let mut zero = std::mem::take(&mut ws.rhs);
        zero.fill(T::zero());
        self.rnea_unchecked(ws, q, zero.as_slice(), zero.as_slice(), g, true);
        ws.rhs = zero;
        Ok(())
    }

    /// The bias (nonlinear-effects) torques `C(q, q̇) q̇ + g(q)` (RNEA with `q̈ = 0`).
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints (or a workspace of another model); [`DynamicsError::NonFinite`] for a NaN or
    /// infinite entry of `q` or `qd` (of a dual number: its value part), naming the argument
    /// and the entry.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, RigidInertia, Workspace};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-6))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let mut ws = Workspace::<f64>::new(&model);
    /// let (mut b, mut g) = ([0.0f64], [0.0f64]);
    /// model.bias_torques(&mut ws, &[0.3], &[2.0], &mut b)?;
    /// model.gravity_torques(&mut ws, &[0.3], &mut g)?;
    /// assert!((b[0] - g[0]).abs() < 1e-12); // one joint: no Coriolis/centrifugal torque
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn bias_torques<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        out: &mut [T],
    ) -> Result<()> {
        check_args(
            self,
            ws,
            &[("q", q.len()), ("qd", qd.len()), ("out", out.len())],
        )?;
        check_finite(&[("q", q), ("qd", qd)])?;
        self.bias_unchecked(ws, q, qd, out);
        Ok(())
    }

    /// The bias torques without argument checks (RNEA with `q̈ = 0`; places the joints at `q`).
    pub(crate) fn bias_unchecked<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        out: &mut [T],
    ) {
        let mut zero = std::mem::take(&mut ws.rhs);
        zero.fill(T::zero());
        self.rnea_unchecked(ws, q, qd, zero.as_slice(), out, true);
        ws.rhs = zero;
    }

    /// The product `M(q) v` of the mass matrix with a vector (RNEA without gravity at
    /// `q̇ = 0`, `q̈ = v`; no mass matrix is formed). Generic over the scalar, so its
    /// derivatives with respect to `q` follow by automatic differentiation.
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints (or a workspace of another model); [`DynamicsError::NonFinite`] for a NaN or
    /// infinite entry of `q` or `v` (of a dual number: its value part), naming the argument and
    /// the entry.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, RigidInertia, Workspace};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-6))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let mut ws = Workspace::<f64>::new(&model);
    /// let mut out = [0.0];
    /// model.mass_matrix_product(&mut ws, &[0.1], &[2.0], &mut out)?;
    /// assert!((out[0] - 2.0 * (0.25 + 1e-6)).abs() < 1e-12); // 2 (m l² + I_yy)
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn mass_matrix_product<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        v: &[T],
        out: &mut [T],
    ) -> Result<()> {
        check_args(
            self,
            ws,
            &[("q", q.len()), ("v", v.len()), ("out", out.len())],
        )?;
        check_finite(&[("q", q), ("v", v)])?;
        let mut zero = std::mem::take(&mut ws.rhs);
        zero.fill(T::zero());
        self.rnea_unchecked(ws, q, zero.as_slice(), v, out, false);
        ws.rhs = zero;
        Ok(())
    }

    /// The joint-space mass matrix `M(q)` by the composite-rigid-body algorithm, stored in the
    /// workspace ([`Workspace::mass_matrix`]) and returned by reference.
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints (or a workspace of another model); [`DynamicsError::NonFinite`] for a NaN or
    /// infinite entry of `q` (of a dual number: its value part), naming the argument and the
    /// entry.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, RigidInertia, Workspace};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-6))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let mut ws = Workspace::<f64>::new(&model);
    /// let m = model.mass_matrix(&mut ws, &[0.1])?;
    /// assert!((m[(0, 0)] - (0.25 + 1e-6)).abs() < 1e-12); // m l² + I_yy
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn mass_matrix<'w, T: RealField + Copy>(
        &self,
        ws: &'w mut Workspace<T>,
        q: &[T],
    ) -> Result<&'w DMatrix<T>> {
        check_args(self, ws, &[("q", q.len())])?;
        check_finite(&[("q", q)])?;
        self.crba_unchecked(ws, q);
        Ok(&ws.mass)
    }

    pub(crate) fn crba_unchecked<T: RealField + Copy>(&self, ws: &mut Workspace<T>, q: &[T]) {
        self.place(ws, q);
        self.crba_placed(ws);
    }

    /// The CRBA on the joint placements already in `ws` (from an RNEA pass at the same `q`,
    /// which saves the second evaluation of the joint rotations in the forward dynamics).
    pub(crate) fn crba_placed<T: RealField + Copy>(&self, ws: &mut Workspace<T>) {
        let n = self.dof();
        ws.factored = false;
        ws.comp_mass.copy_from_slice(&ws.consts.mass);
        ws.comp_h.copy_from_slice(&ws.consts.first_moment);
        ws.comp_i.copy_from_slice(&ws.consts.inertia);
        // Composite inertias, tip to base: body i's composite expressed in body i − 1. With
        // h' = R h, the inertia about the parent origin is
        // R I Rᵀ − (h'pᵀ + p h'ᵀ − 2 (h'·p) 1) − m (p pᵀ − (p·p) 1)   (ã b̃ = b aᵀ − (a·b) 1).
        for i in (1..n).rev() {
            let r = ws.rot[i];
            let p = ws.pos[i];
            let m = ws.comp_mass[i];
            let h = r * ws.comp_h[i];
            let mut inertia = r * ws.comp_i[i] * r.transpose()
                - (h * p.transpose() + p * h.transpose())
                - p * p.transpose() * m;
            let diag = h.dot(&p) * c::<T>(2.0) + p.dot(&p) * m;
            for d in 0..3 {
                inertia[(d, d)] += diag;
            }
            ws.comp_mass[i - 1] += m;
            ws.comp_h[i - 1] += h + p * m;
            ws.comp_i[i - 1] += inertia;
        }
        for i in 0..n {
            let (m, h, inertia) = (ws.comp_mass[i], ws.comp_h[i], ws.comp_i[i]);
            // Spatial force F = Ic_i S_i in body i (moment about the origin; force), S_i = e_z
            // (revolute: (e_z; 0), prismatic: (0; e_z)).
            let (mut moment, mut force) = if self.joints[i].prismatic {
                (
                    Vector3::new(h.y, -h.x, T::zero()),
                    Vector3::new(T::zero(), T::zero(), m),
                )
            } else {
                (
                    inertia.column(2).into_owned(),
                    Vector3::new(-h.y, h.x, T::zero()),
                )
            };
            ws.mass[(i, i)] = if self.joints[i].prismatic {
                force.z
            } else {
                moment.z
            };
            for j in (1..=i).rev() {
                // Express in body j − 1 (the parent of body j).
                let r = ws.rot[j];
                force = r * force;
                moment = r * moment + ws.pos[j].cross(&force);
                let value = if self.joints[j - 1].prismatic {
                    force.z
                } else {
                    moment.z
                };
                ws.mass[(i, j - 1)] = value;
                ws.mass[(j - 1, i)] = value;
            }
        }
    }

    /// Forward dynamics `q̈ = M(q)⁻¹ (τ − C(q, q̇) q̇ − g(q))` by a Cholesky factorization of
    /// the mass matrix (reusing the workspace's storage; no allocation).
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints (or a workspace of another model); [`DynamicsError::NonFinite`] for a NaN or
    /// infinite entry of `q`, `qd` or `tau` (of a dual number: its value part), naming the
    /// argument and the entry (checked first, so a NaN is never reported as a singular mass
    /// matrix); [`DynamicsError::MassMatrixNotPositiveDefinite`] when `M(q)` is not positive
    /// definite.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, RigidInertia, Workspace};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-6))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let mut ws = Workspace::<f64>::new(&model);
    /// let mut qdd = [0.0f64];
    /// model.forward_dynamics(&mut ws, &[0.0], &[0.0], &[0.0], &mut qdd)?;
    /// // Released horizontally, the pendulum starts to fall: q̈ = g l / (l² + I/m).
    /// assert!((qdd[0] - 9.81 * 0.5 / (0.25 + 1e-6)).abs() < 1e-9);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn forward_dynamics<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        tau: &[T],
        qdd: &mut [T],
    ) -> Result<()> {
        check_args(
            self,
            ws,
            &[
                ("q", q.len()),
                ("qd", qd.len()),
                ("tau", tau.len()),
                ("qdd", qdd.len()),
            ],
        )?;
        check_finite(&[("q", q), ("qd", qd), ("tau", tau)])?;
        self.bias_unchecked(ws, q, qd, qdd);
        for i in 0..qdd.len() {
            qdd[i] = tau[i] - qdd[i];
        }
        // the RNEA of the bias torques placed the joints at q
        self.crba_placed(ws);
        self.solve_mass(ws, qdd)
    }

    /// Solves `M x = b` in place with the mass matrix currently in the workspace; the factor
    /// lives in its own buffer, so [`Workspace::mass_matrix`] still returns `M`.
    pub(crate) fn solve_mass<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        b: &mut [T],
    ) -> Result<()> {
        let mut factor = std::mem::replace(&mut ws.factor, DMatrix::zeros(0, 0));
        factor.copy_from(&ws.mass);
        match nalgebra::linalg::Cholesky::new(factor) {
            Some(chol) => {
                ws.rhs.copy_from_slice(b);
                chol.solve_mut(&mut ws.rhs);
                b.copy_from_slice(ws.rhs.as_slice());
                ws.factor = chol.unpack();
                ws.factored = true;
                Ok(())
            }
            None => {
                let n = self.dof();
                ws.factor = DMatrix::zeros(n, n);
                Err(DynamicsError::MassMatrixNotPositiveDefinite)
            }
        }
    }

    /// The Coriolis matrix `C(q, q̇)` from the Christoffel symbols of the mass matrix,
    /// `C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k`, so that `C(q, q̇) q̇` is the
    /// Coriolis/centrifugal torque and `Ṁ − 2C` is skew-symmetric. The partial derivatives of `M`
    /// are exact (forward-mode dual numbers through the CRBA, one pass per joint).
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints; [`DynamicsError::NonFinite`] for a NaN or infinite entry of `q` or `qd`, naming
    /// the argument and the entry.
    ///
    /// ```
    /// # use bahn_dynamics::DynamicModel;
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Vector3};
    /// # let kin = ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?;
    /// # let model = DynamicModel::new(kin)?;
    /// let c = model.coriolis_matrix(&[0.2], &[1.0])?;
    /// assert_eq!(c.nrows(), 1);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn coriolis_matrix(&self, q: &[f64], qd: &[f64]) -> Result<DMatrix<f64>> {
        let n = self.dof();
        let mut ws = Workspace::<Dual64>::new(self);
        check_args(self, &mut ws, &[("q", q.len()), ("qd", qd.len())])?;
        check_finite(&[("q", q), ("qd", qd)])?;
        // dm[k] = ∂M/∂q_k.
        let mut dm = Vec::with_capacity(n);
        let mut qdual: Vec<Dual64> = q.iter().map(|&x| Dual64::from(x)).collect();
        for k in 0..n {
            qdual[k] = Dual64::new(q[k], 1.0);
            self.crba_unchecked(&mut ws, &qdual);
            dm.push(ws.mass.map(|x| x.eps));
            qdual[k] = Dual64::from(q[k]);
        }
        let mut cm = DMatrix::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                let mut sum = 0.0;
                for k in 0..n {
                    sum += 0.5 * (dm[k][(i, j)] + dm[j][(i, k)] - dm[i][(j, k)]) * qd[k];
                }
                cm[(i, j)] = sum;
            }
        }
        Ok(cm)
    }

    /// Kinetic energy `½ q̇ᵀ M(q) q̇` (J).
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints (or a workspace of another model); [`DynamicsError::NonFinite`] for a NaN or
    /// infinite entry of `q` or `qd` (of a dual number: its value part), naming the argument
    /// and the entry.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, RigidInertia, Workspace};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-6))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let mut ws = Workspace::<f64>::new(&model);
    /// let e = model.kinetic_energy(&mut ws, &[0.0], &[2.0])?;
    /// assert!((e - 0.5 * (0.25 + 1e-6) * 4.0).abs() < 1e-12);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn kinetic_energy<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
    ) -> Result<T> {
        check_args(self, ws, &[("q", q.len()), ("qd", qd.len())])?;
        check_finite(&[("q", q), ("qd", qd)])?;
        self.crba_unchecked(ws, q);
        let n = self.dof();
        let mut e = T::zero();
        for i in 0..n {
            for j in 0..n {
                e += ws.mass[(i, j)] * qd[i] * qd[j];
            }
        }
        Ok(e * c::<T>(0.5))
    }

    /// Potential energy of gravity `−gᵀ Σ_b m_b c_b` (J, zero at the base origin).
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints (or a workspace of another model); [`DynamicsError::NonFinite`] for a NaN or
    /// infinite entry of `q` (of a dual number: its value part), naming the argument and the
    /// entry.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, RigidInertia, Workspace};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-6))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let mut ws = Workspace::<f64>::new(&model);
    /// // Rotating by −π/2 about y lifts the mass to z = 0.5 m.
    /// let u = model.potential_energy(&mut ws, &[-std::f64::consts::FRAC_PI_2])?;
    /// assert!((u - 9.81 * 0.5).abs() < 1e-12);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn potential_energy<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
    ) -> Result<T> {
        check_args(self, ws, &[("q", q.len())])?;
        check_finite(&[("q", q)])?;
        self.place(ws, q);
        let g = ws.consts.gravity;
        let mut rot = Matrix3::<T>::identity();
        let mut pos = Vector3::<T>::zeros();
        let mut moment = Vector3::<T>::zeros();
        for i in 0..self.dof() {
            pos += rot * ws.pos[i];
            rot *= ws.rot[i];
            moment += pos * ws.consts.mass[i] + rot * ws.consts.first_moment[i];
        }
        Ok(-g.dot(&moment))
    }
}
