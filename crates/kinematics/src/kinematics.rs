//! Forward kinematics, geometric Jacobian and their time derivatives.
//!
//! All quantities are expressed in the base frame. Twists are ordered `(ω, v)` as in the
//! thesis (3.2.3); Jacobian rows likewise: rows 0..3 angular, rows 3..6 linear, both at the
//! tip origin.
//!
//! Time derivatives are exact: every vector fixed in a body `b` obeys `ẋ = ω_b × x`, so its
//! k-th derivative follows from the Leibniz rule
//! `x⁽ᵏ⁺¹⁾ = Σ_m C(k, m) ω_b⁽ᵐ⁾ × x⁽ᵏ⁻ᵐ⁾`; angular velocities add along the chain,
//! `ω_i = ω_{i-1} + z_i q̇_i`. One forward recursion gives `J⁽ᵏ⁾` and the tip twist derivatives.

use nalgebra::{Matrix3, Matrix6xX, RealField, Vector3, Vector6};

use crate::error::{KinematicsError, Result};
use crate::linalg::check_finite_slice;
use crate::model::KinematicModel;

/// Highest order of joint-trajectory derivative accepted (`q⁽⁴⁾`, jounce).
///
/// ```
/// assert_eq!(bahn_kinematics::MAX_ORDER, 4);
/// ```
pub const MAX_ORDER: usize = 4;

const BINOM: [[f64; 5]; 5] = [
    [1.0, 0.0, 0.0, 0.0, 0.0],
    [1.0, 1.0, 0.0, 0.0, 0.0],
    [1.0, 2.0, 1.0, 0.0, 0.0],
    [1.0, 3.0, 3.0, 1.0, 0.0],
    [1.0, 4.0, 6.0, 4.0, 1.0],
];

#[inline]
pub(crate) fn c<T: RealField + Copy>(x: f64) -> T {
    nalgebra::convert(x)
}

/// A pose: rotation matrix (columns = frame axes in base coordinates) and position.
///
/// ```
/// let p = bahn_kinematics::Pose::<f64>::identity();
/// assert_eq!(p.position.norm(), 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose<T: RealField + Copy> {
    /// Rotation matrix R (frame axes resolved in the base frame).
    pub rotation: Matrix3<T>,
    /// Origin position in the base frame.
    pub position: Vector3<T>,
}

impl<T: RealField + Copy> Pose<T> {
    /// The identity pose.
    ///
    /// ```
    /// let p = bahn_kinematics::Pose::<f64>::identity();
    /// assert_eq!(p.rotation, nalgebra::Matrix3::identity());
    /// ```
    pub fn identity() -> Self {
        Self {
            rotation: Matrix3::identity(),
            position: Vector3::zeros(),
        }
    }

    /// Converts to an `f64` nalgebra isometry (real parts only for dual numbers is not
    /// possible generically, so this is only for `f64`).
    ///
    /// ```
    /// let p = bahn_kinematics::Pose::<f64>::identity();
    /// assert_eq!(p.to_isometry(), nalgebra::Isometry3::identity());
    /// ```
    pub fn to_isometry(&self) -> nalgebra::Isometry3<T> {
        let r = nalgebra::Rotation3::from_matrix_unchecked(self.rotation);
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::from(self.position),
            nalgebra::UnitQuaternion::from_rotation_matrix(&r),
        )
    }
}

type Derivs<T> = [Vector3<T>; MAX_ORDER + 1];

fn zero_derivs<T: RealField + Copy>() -> Derivs<T> {
    [Vector3::zeros(); MAX_ORDER + 1]
}

/// Reusable scratch and result storage for the kinematics algorithms of one model.
///
/// Create once with [`Workspace::new`]; [`KinematicModel::forward_kinematics`] and
/// [`KinematicModel::motion`] then run without allocating.
///
/// ```
/// use bahn_kinematics::{ChainBuilder, Workspace};
/// let m = ChainBuilder::new("r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).build().unwrap();
/// let mut ws = Workspace::<f64>::new(&m);
/// m.forward_kinematics(&mut ws, &[0.0]).unwrap();
/// assert!((ws.tip_pose().position.x - 1.0).abs() < 1e-15);
/// ```
#[derive(Debug, Clone)]
pub struct Workspace<T: RealField + Copy> {
    n: usize,
    /// Internal body rotations (z = joint axis), index 0 = base.
    rot: Vec<Matrix3<T>>,
    /// Body origins and their time derivatives.
    org: Vec<Derivs<T>>,
    /// Body angular velocities and their time derivatives.
    omega: Vec<Derivs<T>>,
    /// Joint axes (base frame) and derivatives.
    axis: Vec<Derivs<T>>,
    /// Joint anchors (joint-frame origins) and derivatives.
    anchor: Vec<Derivs<T>>,
    tip_rot: Matrix3<T>,
    tip_pos: Derivs<T>,
    jac: [Matrix6xX<T>; MAX_ORDER],
    order: usize,
}

impl<T: RealField + Copy> Workspace<T> {
    /// Allocates a workspace for `model`.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// let ws = bahn_kinematics::Workspace::<f64>::new(&m);
    /// assert_eq!(ws.dof(), 1);
    /// ```
    pub fn new(model: &KinematicModel) -> Self {
        let n = model.dof();
        Self {
            n,
            rot: vec![Matrix3::identity(); n + 1],
            org: vec![zero_derivs(); n + 1],
            omega: vec![zero_derivs(); n + 1],
            axis: vec![zero_derivs(); n],
            anchor: vec![zero_derivs(); n],
            tip_rot: Matrix3::identity(),
            tip_pos: zero_derivs(),
            jac: std::array::from_fn(|_| Matrix6xX::zeros(n)),
            order: 0,
        }
    }

    /// Number of joints this workspace was made for.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// assert_eq!(bahn_kinematics::Workspace::<f64>::new(&m).dof(), 1);
    /// ```
    pub fn dof(&self) -> usize {
        self.n
    }

    /// Tip pose from the last evaluation.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = bahn_kinematics::Workspace::<f64>::new(&m);
    /// m.forward_kinematics(&mut ws, &[std::f64::consts::FRAC_PI_2]).unwrap();
    /// assert!((ws.tip_pose().position.y - 1.0).abs() < 1e-15);
    /// ```
    pub fn tip_pose(&self) -> Pose<T> {
        Pose {
            rotation: self.tip_rot,
            position: self.tip_pos[0],
        }
    }

    /// Tip position and its time derivatives: `k = 0` position, `k = 1` velocity, …, up to the
    /// order of the last [`KinematicModel::motion`] call.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = bahn_kinematics::Workspace::<f64>::new(&m);
    /// m.motion(&mut ws, &[&[0.0], &[2.0]]).unwrap();
    /// assert!((ws.tip_position_derivative(1).unwrap().y - 2.0).abs() < 1e-15);
    /// ```
    pub fn tip_position_derivative(&self, k: usize) -> Result<Vector3<T>> {
        self.check_order(k, 0)?;
        Ok(self.tip_pos[k])
    }

    /// Geometric Jacobian `J` (6 × n, rows `(ω; v)`) from the last evaluation.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = bahn_kinematics::Workspace::<f64>::new(&m);
    /// m.forward_kinematics(&mut ws, &[0.0]).unwrap();
    /// assert_eq!(ws.jacobian()[(2, 0)], 1.0); // ω_z
    /// assert!((ws.jacobian()[(4, 0)] - 1.0).abs() < 1e-15); // v_y
    /// ```
    pub fn jacobian(&self) -> &Matrix6xX<T> {
        &self.jac[0]
    }

    /// The Hessian of `wᵀ r(q)`, a weighted sum of the tip position's coordinates (base frame),
    /// from the last evaluation's Jacobian: `∂²r/∂q_a∂q_b = J_ω,lo × J_v,hi` with
    /// `lo = min(a, b)`, `hi = max(a, b)` — moving joint `lo` rotates everything after it, and the
    /// angular column of a prismatic joint is zero. Written row-major `n × n` into `out`
    /// (units: those of `w` times m per rad², m/rad or 0 per m²). No allocation.
    ///
    /// # Errors
    /// [`KinematicsError::DimensionMismatch`] when `out` is not `n²` long;
    /// [`KinematicsError::NonFiniteInput`] when `w` has a NaN or infinite entry.
    ///
    /// ```
    /// // Planar 2R arm with unit links: r_x = cos q1 + cos(q1 + q2), so ∂²r_x/∂q1² = −r_x.
    /// let m = bahn_kinematics::ChainBuilder::new("r")
    ///     .revolute_dh("j1", 1.0, 0.0, 0.0, 0.0)
    ///     .revolute_dh("j2", 1.0, 0.0, 0.0, 0.0)
    ///     .build()?;
    /// let mut ws = bahn_kinematics::Workspace::<f64>::new(&m);
    /// m.forward_kinematics(&mut ws, &[0.3, 0.4])?;
    /// let mut h = [0.0; 4];
    /// ws.tip_position_hessian(&nalgebra::Vector3::x(), &mut h)?;
    /// assert!((h[0] + (0.3f64.cos() + 0.7f64.cos())).abs() < 1e-12);
    /// assert!((h[3] + 0.7f64.cos()).abs() < 1e-12 && h[1] == h[2]);
    /// # Ok::<(), bahn_kinematics::KinematicsError>(())
    /// ```
    pub fn tip_position_hessian(&self, w: &Vector3<T>, out: &mut [T]) -> Result<()> {
        let j = &self.jac[0];
        let n = j.ncols();
        if out.len() != n * n {
            return Err(KinematicsError::DimensionMismatch {
                what: "tip position Hessian",
                expected: n * n,
                got: out.len(),
            });
        }
        check_finite_slice("w", w.as_slice())?;
        for hi in 0..n {
            let v = Vector3::new(j[(3, hi)], j[(4, hi)], j[(5, hi)]);
            for lo in 0..=hi {
                let om = Vector3::new(j[(0, lo)], j[(1, lo)], j[(2, lo)]);
                let h = w.dot(&om.cross(&v));
                out[lo * n + hi] = h;
                out[hi * n + lo] = h;
            }
        }
        Ok(())
    }

    /// k-th time derivative of the Jacobian, `k = 0..=3`, available up to the order of the last
    /// [`KinematicModel::motion`] call (which needs `q⁽ᵏ⁾`).
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = bahn_kinematics::Workspace::<f64>::new(&m);
    /// m.motion(&mut ws, &[&[0.0], &[1.0]]).unwrap();
    /// // d/dt of (v_x column) = d/dt(-sin q) = -cos q q̇
    /// assert!((ws.jacobian_derivative(1).unwrap()[(3, 0)] + 1.0).abs() < 1e-15);
    /// assert!(ws.jacobian_derivative(2).is_err());
    /// ```
    pub fn jacobian_derivative(&self, k: usize) -> Result<&Matrix6xX<T>> {
        if k >= MAX_ORDER {
            return Err(KinematicsError::InvalidArgument {
                what: "k",
                reason: format!("Jacobian derivatives are available up to order 3, asked for {k}"),
            });
        }
        self.check_order(k, 0)?;
        Ok(&self.jac[k])
    }

    /// k-th time derivative of the tip twist `V = (ω, v)`, `k = 0..=3`; needs `q⁽ᵏ⁺¹⁾` in the
    /// last [`KinematicModel::motion`] call.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = bahn_kinematics::Workspace::<f64>::new(&m);
    /// m.motion(&mut ws, &[&[0.0], &[1.0], &[0.0]]).unwrap();
    /// let a = ws.tip_twist_derivative(1).unwrap();
    /// assert!((a[3] + 1.0).abs() < 1e-15); // centripetal acceleration −q̇² l along x
    /// ```
    pub fn tip_twist_derivative(&self, k: usize) -> Result<Vector6<T>> {
        if k >= MAX_ORDER {
            return Err(KinematicsError::InvalidArgument {
                what: "k",
                reason: format!("twist derivatives are available up to order 3, asked for {k}"),
            });
        }
        self.check_order(k, 1)?;
        let w = self.omega[self.n][k];
        let v = self.tip_pos[k + 1];
        Ok(Vector6::new(w.x, w.y, w.z, v.x, v.y, v.z))
    }

    /// Tip twist `V = (ω, v)` (needs `q̇` in the last [`KinematicModel::motion`] call).
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = bahn_kinematics::Workspace::<f64>::new(&m);
    /// m.motion(&mut ws, &[&[0.0], &[3.0]]).unwrap();
    /// assert_eq!(ws.tip_twist().unwrap()[2], 3.0);
    /// ```
    pub fn tip_twist(&self) -> Result<Vector6<T>> {
        self.tip_twist_derivative(0)
    }

    /// Joint axis `i` (unit, base frame) from the last evaluation.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = bahn_kinematics::Workspace::<f64>::new(&m);
    /// m.forward_kinematics(&mut ws, &[0.0]).unwrap();
    /// assert_eq!(ws.joint_axis(0).unwrap(), nalgebra::Vector3::z());
    /// assert!(ws.joint_axis(1).is_err());
    /// ```
    pub fn joint_axis(&self, i: usize) -> Result<Vector3<T>> {
        self.check_joint(i)?;
        Ok(self.axis[i][0])
    }

    fn check_joint(&self, i: usize) -> Result<()> {
        if i >= self.n {
            return Err(KinematicsError::InvalidArgument {
                what: "joint index",
                reason: format!("{i} out of range (model has {} joints)", self.n),
            });
        }
        Ok(())
    }

    /// Origin of joint frame `i` (a point on the axis) in the base frame.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = bahn_kinematics::Workspace::<f64>::new(&m);
    /// m.forward_kinematics(&mut ws, &[0.0]).unwrap();
    /// assert_eq!(ws.joint_origin(0).unwrap(), nalgebra::Vector3::zeros());
    /// ```
    pub fn joint_origin(&self, i: usize) -> Result<Vector3<T>> {
        self.check_joint(i)?;
        Ok(self.anchor[i][0])
    }

    fn check_order(&self, k: usize, extra: usize) -> Result<()> {
        if k + extra > self.order {
            return Err(KinematicsError::InvalidArgument {
                what: "k",
                reason: format!(
                    "derivative order {k} needs joint derivatives up to order {}, the last evaluation had {}",
                    k + extra,
                    self.order
                ),
            });
        }
        Ok(())
    }
}

impl KinematicModel {
    fn check_ws<T: RealField + Copy>(&self, ws: &Workspace<T>) -> Result<()> {
        if ws.n != self.dof() {
            return Err(KinematicsError::DimensionMismatch {
                what: "workspace",
                expected: self.dof(),
                got: ws.n,
            });
        }
        Ok(())
    }

    /// Forward kinematics: poses of all bodies and the tip, joint axes, and the geometric
    /// Jacobian (in `ws`). Does not allocate.
    ///
    /// # Errors
    /// [`KinematicsError::DimensionMismatch`] for a workspace of another model or a `q` of the
    /// wrong length; [`KinematicsError::NonFiniteInput`] naming the first NaN or infinite
    /// entry of `q` (its real part, for dual numbers). On error `ws` is left unchanged.
    ///
    /// ```
    /// use bahn_kinematics::{ChainBuilder, Workspace};
    /// let m = ChainBuilder::new("2r")
    ///     .revolute_dh("j1", 1.0, 0.0, 0.0, 0.0)
    ///     .revolute_dh("j2", 1.0, 0.0, 0.0, 0.0)
    ///     .build().unwrap();
    /// let mut ws = Workspace::<f64>::new(&m);
    /// m.forward_kinematics(&mut ws, &[0.0, std::f64::consts::FRAC_PI_2]).unwrap();
    /// let p = ws.tip_pose().position;
    /// assert!((p.x - 1.0).abs() < 1e-15 && (p.y - 1.0).abs() < 1e-15);
    /// ```
    pub fn forward_kinematics<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
    ) -> Result<()> {
        self.check_ws(ws)?;
        self.check_len("q", q.len())?;
        check_finite_slice("q", q)?;
        self.fk_pass(ws, q);
        ws.order = 0;
        Ok(())
    }

    fn fk_pass<T: RealField + Copy>(&self, ws: &mut Workspace<T>, q: &[T]) {
        let n = self.dof();
        for i in 0..n {
            let st = &self.steps[i];
            let rp = ws.rot[i];
            let op = ws.org[i][0];
            let anchor = op + rp * st.trans.cast::<T>();
            let r = rp * st.rot.cast::<T>();
            let z = r.column(2).into_owned();
            ws.axis[i][0] = z;
            ws.anchor[i][0] = anchor;
            if st.prismatic {
                ws.rot[i + 1] = r;
                ws.org[i + 1][0] = anchor + z * q[i];
            } else {
                let (s, co) = q[i].sin_cos();
                let c0 = r.column(0).into_owned();
                let c1 = r.column(1).into_owned();
                let mut rn = r;
                rn.set_column(0, &(c0 * co + c1 * s));
                rn.set_column(1, &(c1 * co - c0 * s));
                ws.rot[i + 1] = rn;
                ws.org[i + 1][0] = anchor;
            }
        }
        let rn = ws.rot[n];
        ws.tip_rot = rn * self.tip_step.rot.cast::<T>();
        ws.tip_pos[0] = ws.org[n][0] + rn * self.tip_step.trans.cast::<T>();
        let pe = ws.tip_pos[0];
        let jac = &mut ws.jac[0];
        for i in 0..n {
            let z = ws.axis[i][0];
            if self.steps[i].prismatic {
                jac.fixed_view_mut::<3, 1>(0, i).fill(T::zero());
                jac.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
            } else {
                let v = z.cross(&(pe - ws.anchor[i][0]));
                jac.fixed_view_mut::<3, 1>(0, i).copy_from(&z);
                jac.fixed_view_mut::<3, 1>(3, i).copy_from(&v);
            }
        }
    }

    /// Forward kinematics along a joint trajectory: `derivs = [q, q̇, q̈, q⃛, q⁗]` (any prefix
    /// of length 1..=5). Computes everything [`KinematicModel::forward_kinematics`] does plus
    /// `J⁽ᵏ⁾` for `k < derivs.len()` (up to `J⃛`) and the tip twist derivatives `V⁽ᵏ⁾` for
    /// `k < derivs.len() - 1`, all analytically. Does not allocate.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidArgument`] for no or more than five slices;
    /// [`KinematicsError::DimensionMismatch`] for a workspace of another model or a slice of
    /// the wrong length; [`KinematicsError::NonFiniteInput`] naming the slice (`q`, `q_dot`,
    /// `q_ddot`, `q_dddot`, `q_ddddot`) and index of the first NaN or infinite entry (its real
    /// part, for dual numbers). On error `ws` is left unchanged.
    ///
    /// ```
    /// use bahn_kinematics::{ChainBuilder, Workspace};
    /// let m = ChainBuilder::new("1r").revolute_dh("j1", 2.0, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = Workspace::<f64>::new(&m);
    /// m.motion(&mut ws, &[&[0.0], &[1.0], &[0.0]]).unwrap();
    /// let jd = ws.jacobian_derivative(1).unwrap();
    /// // J̇ q̇ is the centripetal acceleration −l q̇² along x.
    /// assert!((jd[(3, 0)] * 1.0 + 2.0).abs() < 1e-14);
    /// ```
    pub fn motion<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        derivs: &[&[T]],
    ) -> Result<()> {
        self.check_ws(ws)?;
        if derivs.is_empty() || derivs.len() > MAX_ORDER + 1 {
            return Err(KinematicsError::InvalidArgument {
                what: "derivs",
                reason: format!(
                    "expected 1..=5 joint derivative slices, got {}",
                    derivs.len()
                ),
            });
        }
        const NAMES: [&str; 5] = ["q", "q_dot", "q_ddot", "q_dddot", "q_ddddot"];
        for (k, d) in derivs.iter().enumerate() {
            self.check_len(NAMES[k], d.len())?;
            check_finite_slice(NAMES[k], d)?;
        }
        self.fk_pass(ws, derivs[0]);
        let order = derivs.len() - 1;
        ws.order = order;
        match order {
            1 => self.derivative_pass::<T, 1>(ws, derivs),
            2 => self.derivative_pass::<T, 2>(ws, derivs),
            3 => self.derivative_pass::<T, 3>(ws, derivs),
            4 => self.derivative_pass::<T, 4>(ws, derivs),
            _ => {}
        }
        Ok(())
    }

    /// The derivative recursion for a fixed order `K` (loops unrolled, updates in place).
    fn derivative_pass<T: RealField + Copy, const K: usize>(
        &self,
        ws: &mut Workspace<T>,
        derivs: &[&[T]],
    ) {
        let n = self.dof();
        let b = |k: usize, m: usize| -> T { c(BINOM[k][m]) };
        for i in 0..n {
            let (w_lo, w_hi) = ws.omega.split_at_mut(i + 1);
            let wb = &w_lo[i];
            let wc = &mut w_hi[0];
            let (o_lo, o_hi) = ws.org.split_at_mut(i + 1);
            let ob = &o_lo[i];
            let oc = &mut o_hi[0];
            let z = &mut ws.axis[i];
            let anchor = &mut ws.anchor[i];
            // Anchor offset from the body origin, fixed in body i.
            let mut d = zero_derivs::<T>();
            d[0] = anchor[0] - ob[0];
            for k in 0..K {
                let mut dk = wb[0].cross(&d[k]);
                let mut zk = wb[0].cross(&z[k]);
                for m in 1..=k {
                    dk += wb[m].cross(&d[k - m]) * b(k, m);
                    zk += wb[m].cross(&z[k - m]) * b(k, m);
                }
                d[k + 1] = dk;
                z[k + 1] = zk;
            }
            for k in 1..=K {
                anchor[k] = ob[k] + d[k];
            }
            if self.steps[i].prismatic {
                wc[..K].copy_from_slice(&wb[..K]);
                for k in 1..=K {
                    let mut s = anchor[k];
                    for m in 0..=k {
                        s += z[m] * (derivs[k - m][i] * b(k, m));
                    }
                    oc[k] = s;
                }
            } else {
                for k in 0..K {
                    let mut s = wb[k];
                    for m in 0..=k {
                        s += z[m] * (derivs[k - m + 1][i] * b(k, m));
                    }
                    wc[k] = s;
                }
                oc[1..=K].copy_from_slice(&anchor[1..=K]);
            }
        }
        // Tip offset fixed in body n.
        let wn = &ws.omega[n];
        let on = &ws.org[n];
        let mut e = zero_derivs::<T>();
        e[0] = ws.tip_pos[0] - on[0];
        for k in 0..K {
            let mut ek = wn[0].cross(&e[k]);
            for m in 1..=k {
                ek += wn[m].cross(&e[k - m]) * b(k, m);
            }
            e[k + 1] = ek;
        }
        for k in 1..=K {
            ws.tip_pos[k] = on[k] + e[k];
        }
        // Jacobian derivatives.
        for k in 1..=K.min(MAX_ORDER - 1) {
            let jac = &mut ws.jac[k];
            for i in 0..n {
                let z = &ws.axis[i];
                if self.steps[i].prismatic {
                    jac.fixed_view_mut::<3, 1>(0, i).fill(T::zero());
                    jac.fixed_view_mut::<3, 1>(3, i).copy_from(&z[k]);
                } else {
                    let a = &ws.anchor[i];
                    let mut v = z[0].cross(&(ws.tip_pos[k] - a[k]));
                    for m in 1..=k {
                        v += z[m].cross(&(ws.tip_pos[k - m] - a[k - m])) * b(k, m);
                    }
                    jac.fixed_view_mut::<3, 1>(0, i).copy_from(&z[k]);
                    jac.fixed_view_mut::<3, 1>(3, i).copy_from(&v);
                }
            }
        }
    }

    /// Pose of frame `frame` (an index into [`KinematicModel::frames`]) from the last
    /// evaluation in `ws`.
    ///
    /// ```
    /// use bahn_kinematics::{ChainBuilder, Workspace};
    /// let m = ChainBuilder::new("2r")
    ///     .revolute_dh("j1", 1.0, 0.0, 0.0, 0.0)
    ///     .revolute_dh("j2", 1.0, 0.0, 0.0, 0.0)
    ///     .build().unwrap();
    /// let mut ws = Workspace::<f64>::new(&m);
    /// m.forward_kinematics(&mut ws, &[0.0, 0.0]).unwrap();
    /// let f = m.frame_index("link2").unwrap();
    /// assert!((m.frame_pose(&ws, f).unwrap().position.x - 1.0).abs() < 1e-15);
    /// ```
    pub fn frame_pose<T: RealField + Copy>(
        &self,
        ws: &Workspace<T>,
        frame: usize,
    ) -> Result<Pose<T>> {
        self.check_ws(ws)?;
        let f = self
            .frames
            .get(frame)
            .ok_or_else(|| KinematicsError::InvalidArgument {
                what: "frame",
                reason: format!(
                    "index {frame} out of range (model has {} frames)",
                    self.frames.len()
                ),
            })?;
        let p = &self.body_p[f.body];
        let rb = ws.rot[f.body] * p.transpose().cast::<T>();
        let off_r = f
            .offset
            .rotation
            .to_rotation_matrix()
            .into_inner()
            .cast::<T>();
        let off_t = f.offset.translation.vector.cast::<T>();
        Ok(Pose {
            rotation: rb * off_r,
            position: ws.org[f.body][0] + rb * off_t,
        })
    }

    /// Convenience: tip pose for `q` (allocates a workspace; use
    /// [`KinematicModel::forward_kinematics`] in loops).
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// assert!((m.tip_pose(&[0.0f64]).unwrap().position.x - 1.0).abs() < 1e-15);
    /// ```
    pub fn tip_pose<T: RealField + Copy>(&self, q: &[T]) -> Result<Pose<T>> {
        let mut ws = Workspace::new(self);
        self.forward_kinematics(&mut ws, q)?;
        Ok(ws.tip_pose())
    }
}
