//! State-space models `ẋ = f(x, u)` for the shooting and collocation transcriptions, written
//! once generically over the scalar so that num-dual gives their exact derivatives.

use bahn_dynamics::{DynamicModel, FrictionMode, Workspace};
use nalgebra::RealField;
use num_dual::{Dual64, HyperDual64};

use crate::duals::{
    hessian_by_pairs_where, jacobian_by_columns_where, output_hessians_by_pairs_where,
};
use crate::error::{OcpError, Result};
use crate::robot_derivatives::RobotDerivatives;

/// A continuous-time model `ẋ = f(x, u)` (SI units), generic over the scalar type.
///
/// ```
/// use bahn_ocp::StateSpace;
/// use nalgebra::RealField;
/// /// A double integrator: x = (position, velocity), u = force per mass.
/// struct DoubleIntegrator;
/// impl StateSpace for DoubleIntegrator {
///     type Scratch<S: RealField + Copy> = ();
///     fn num_states(&self) -> usize { 2 }
///     fn num_inputs(&self) -> usize { 1 }
///     fn scratch<S: RealField + Copy>(&self) -> Self::Scratch<S> {}
///     fn rhs<S: RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xdot: &mut [S]) {
///         xdot[0] = x[1];
///         xdot[1] = u[0];
///     }
/// }
/// let mut xdot = [0.0; 2];
/// DoubleIntegrator.rhs(&mut (), &[1.0, 2.0], &[3.0], &mut xdot);
/// assert_eq!(xdot, [2.0, 3.0]);
/// ```
pub trait StateSpace {
    /// Per-scalar-type scratch (workspaces of the lower crates).
    type Scratch<S: RealField + Copy>;
    /// Number of states `n_x`.
    fn num_states(&self) -> usize;
    /// Number of inputs `n_u`.
    fn num_inputs(&self) -> usize;
    /// A fresh scratch for scalar type `S`.
    fn scratch<S: RealField + Copy>(&self) -> Self::Scratch<S>;
    /// Writes `f(x, u)` to `xdot`. Must not allocate.
    fn rhs<S: RealField + Copy>(
        &self,
        scratch: &mut Self::Scratch<S>,
        x: &[S],
        u: &[S],
        xdot: &mut [S],
    );
    /// The states `f` does not depend on (default: none), e.g. the angle of a robot's first
    /// joint when its axis is vertical. The transcriptions skip their dual passes (their
    /// Jacobian columns of `f` and Hessian rows are zero), and check the claim numerically
    /// at construction ([`check_structure`]).
    ///
    /// ```
    /// # use bahn_ocp::StateSpace;
    /// # use nalgebra::RealField;
    /// struct Wheel; // x = (angle, rate): the rate does not depend on the angle
    /// impl StateSpace for Wheel {
    ///     type Scratch<S: RealField + Copy> = ();
    ///     fn num_states(&self) -> usize { 2 }
    ///     fn num_inputs(&self) -> usize { 1 }
    ///     fn scratch<S: RealField + Copy>(&self) {}
    ///     fn rhs<S: RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) {
    ///         xd[0] = x[1];
    ///         xd[1] = u[0] - x[1] * x[1].abs();
    ///     }
    ///     fn cyclic_states(&self) -> Vec<usize> { vec![0] }
    /// }
    /// assert_eq!(Wheel.cyclic_states(), vec![0]);
    /// assert!(bahn_ocp::check_structure(&Wheel).is_ok());
    /// ```
    fn cyclic_states(&self) -> Vec<usize> {
        Vec::new()
    }
    /// `Some(states)` when `f` is affine in `u`, `f = a(x) + B(x) u`, with the gain `B`
    /// depending on `states` only (default `None`: no such claim). Robot dynamics are
    /// affine in the joint torques with the gain `M(q)⁻¹` of the positions. The second
    /// derivatives of `f` in `(u, u)` and in `(x_i, u)` for the other states vanish and are
    /// skipped (checked numerically at construction, [`check_structure`]).
    ///
    /// ```
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// use bahn_ocp::StateSpace;
    /// let furuta = bahn_ocp::RobotStateSpace::new(model, vec![0])?;
    /// assert_eq!(furuta.input_gain_states(), Some(vec![0, 1])); // (q₁, q₂)
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    fn input_gain_states(&self) -> Option<Vec<usize>> {
        None
    }
    /// Whether the model computes `f`'s derivatives itself, [`StateSpace::rhs_jacobian`] and
    /// [`StateSpace::rhs_hessian`] (default `false`: the transcriptions take dual passes
    /// through [`StateSpace::rhs`]). They serve wherever derivatives of `f` at single points
    /// are combined by the chain rule (collocation nodes, the RK4 stages of single and
    /// multiple shooting) and are checked against the dual passes at construction
    /// ([`check_structure`]). [`RobotStateSpace`] provides them from the inverse dynamics.
    ///
    /// ```
    /// # use bahn_ocp::StateSpace;
    /// # use nalgebra::RealField;
    /// struct Spring; // ẍ = −x³ + u, with its derivatives by hand
    /// impl StateSpace for Spring {
    ///     type Scratch<S: RealField + Copy> = ();
    ///     fn num_states(&self) -> usize { 2 }
    ///     fn num_inputs(&self) -> usize { 1 }
    ///     fn scratch<S: RealField + Copy>(&self) {}
    ///     fn rhs<S: RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) {
    ///         xd[0] = x[1];
    ///         xd[1] = u[0] - x[0] * x[0] * x[0];
    ///     }
    ///     fn provides_derivatives(&self) -> bool { true }
    ///     fn rhs_jacobian(&self, _: &mut (), x: &[f64], u: &[f64], xd: &mut [f64], jac: &mut [f64]) {
    ///         xd[0] = x[1];
    ///         xd[1] = u[0] - x[0].powi(3);
    ///         jac[..6].copy_from_slice(&[0.0, 1.0, 0.0, -3.0 * x[0] * x[0], 0.0, 1.0]);
    ///     }
    ///     fn rhs_hessian(&self, _: &mut (), x: &[f64], _: &[f64], w: &[f64], h: &mut [f64]) {
    ///         h[..9].fill(0.0);
    ///         h[0] = -6.0 * x[0] * w[1];
    ///     }
    /// }
    /// assert!(bahn_ocp::check_structure(&Spring).is_ok());
    /// ```
    fn provides_derivatives(&self) -> bool {
        false
    }
    /// `f(x, u)` into `xdot` and `∂f/∂(x, u)` into `jac` (row-major `n_x × (n_x + n_u)`), for
    /// a model that [provides its derivatives](StateSpace::provides_derivatives). The
    /// default writes NaN. Should not allocate after its first call with a scratch.
    ///
    /// ```
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// use bahn_ocp::StateSpace;
    /// let furuta = bahn_ocp::RobotStateSpace::new(model, vec![0])?;
    /// let mut s = furuta.scratch::<f64>();
    /// let (mut xd, mut jac) = ([0.0; 4], [0.0; 20]);
    /// furuta.rhs_jacobian(&mut s, &[0.0, 0.5, 1.0, 0.0], &[0.1], &mut xd, &mut jac);
    /// assert_eq!(jac[2], 1.0); // ∂q̇₁/∂q̇₁ (row 0, column 2)
    /// assert!(jac[2 * 5 + 4] > 0.0); // the torque speeds the arm up
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    fn rhs_jacobian(
        &self,
        scratch: &mut Self::Scratch<f64>,
        x: &[f64],
        u: &[f64],
        xdot: &mut [f64],
        jac: &mut [f64],
    ) {
        let _ = (scratch, x, u);
        xdot.fill(f64::NAN);
        jac.fill(f64::NAN);
    }
    /// `∇²(weightsᵀ f)(x, u)` into `hess` (row-major `(n_x + n_u)²`, symmetric), for a model
    /// that [provides its derivatives](StateSpace::provides_derivatives). The default writes
    /// NaN. Should not allocate after its first call with a scratch.
    ///
    /// ```
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// use bahn_ocp::StateSpace;
    /// let furuta = bahn_ocp::RobotStateSpace::new(model, vec![0])?;
    /// let mut s = furuta.scratch::<f64>();
    /// let mut h = [0.0; 25];
    /// furuta.rhs_hessian(&mut s, &[0.0, 0.5, 1.0, 0.0], &[0.1], &[0.0, 0.0, 0.0, 1.0], &mut h);
    /// assert_eq!(h[4 * 5 + 4], 0.0); // affine in the torque
    /// assert!(h[5 + 1] != 0.0); // the pendulum's angle enters nonlinearly
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    fn rhs_hessian(
        &self,
        scratch: &mut Self::Scratch<f64>,
        x: &[f64],
        u: &[f64],
        weights: &[f64],
        hess: &mut [f64],
    ) {
        let _ = (scratch, x, u, weights);
        hess.fill(f64::NAN);
    }
    /// A hint for a model that [provides its derivatives](StateSpace::provides_derivatives)
    /// and keeps results of recent points in its scratch: the transcription will come back to
    /// up to `points` recent points (a simulation's stage points, whose Hessians follow their
    /// Jacobians in reverse order). The default ignores it; [`RobotStateSpace`] keeps up to
    /// that many points' first-order results (within 1 MB).
    ///
    /// ```
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// use bahn_ocp::StateSpace;
    /// let furuta = bahn_ocp::RobotStateSpace::new(model, vec![0])?;
    /// let mut s = furuta.scratch::<f64>();
    /// furuta.reserve_points(&mut s, 4000); // single shooting over 1000 RK4 steps
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    fn reserve_points(&self, scratch: &mut Self::Scratch<f64>, points: usize) {
        let _ = (scratch, points);
    }
}

/// Checks the structure a model claims ([`StateSpace::cyclic_states`],
/// [`StateSpace::input_gain_states`]) at three pseudo-random points in `[−0.5, 0.5]` where
/// `f` is finite (of twelve tried), within
/// `1e-9 (1 + |f|)`: `f` unchanged when a cyclic state moves by 0.7; for an input-affine
/// model zero second differences in `u` (step 0.5), and the differences `f(x, u + e_j) −
/// f(x, u)` unchanged when a state outside the gain's moves by 0.7. For a model that
/// [provides its derivatives](StateSpace::provides_derivatives), its `f`, Jacobian and
/// Hessian (of pseudo-random weights) equal the dual passes through [`StateSpace::rhs`]
/// within `1e-8 (1 + max |·|)`. A wrong claim would give wrong derivatives, so the
/// transcriptions refuse it.
///
/// # Errors
/// [`OcpError::InvalidSetting`] naming the claim; a state index out of range.
///
/// ```
/// # use bahn_ocp::StateSpace;
/// # use nalgebra::RealField;
/// struct Liar; // claims that ẋ = sin x does not depend on x
/// impl StateSpace for Liar {
///     type Scratch<S: RealField + Copy> = ();
///     fn num_states(&self) -> usize { 1 }
///     fn num_inputs(&self) -> usize { 1 }
///     fn scratch<S: RealField + Copy>(&self) {}
///     fn rhs<S: RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) { xd[0] = x[0].sin() + u[0]; }
///     fn cyclic_states(&self) -> Vec<usize> { vec![0] }
/// }
/// assert!(bahn_ocp::check_structure(&Liar).is_err());
/// struct Bilinear; // ẋ = x u is affine in u, but its gain x depends on the state
/// impl StateSpace for Bilinear {
///     type Scratch<S: RealField + Copy> = ();
///     fn num_states(&self) -> usize { 1 }
///     fn num_inputs(&self) -> usize { 1 }
///     fn scratch<S: RealField + Copy>(&self) {}
///     fn rhs<S: RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) { xd[0] = x[0] * u[0]; }
///     fn input_gain_states(&self) -> Option<Vec<usize>> { Some(vec![]) }
/// }
/// let e = bahn_ocp::check_structure(&Bilinear).unwrap_err();
/// assert!(e.to_string().contains("input gain depends"), "{e}");
/// ```
pub fn check_structure<M: StateSpace>(m: &M) -> Result<()> {
    let (nx, nu) = (m.num_states(), m.num_inputs());
    let cyclic = m.cyclic_states();
    let gain = m.input_gain_states();
    for (what, list) in [
        ("cyclic state (out of range or repeated)", Some(&cyclic)),
        ("input gain state (out of range or repeated)", gain.as_ref()),
    ] {
        for (k, &i) in list.into_iter().flatten().enumerate() {
            if i >= nx || list.is_some_and(|l| l[..k].contains(&i)) {
                return Err(OcpError::InvalidValue {
                    what,
                    index: k,
                    value: i as f64,
                });
            }
        }
    }
    let exact = m.provides_derivatives();
    if cyclic.is_empty() && gain.is_none() && !exact {
        return Ok(());
    }
    let nz = nx + nu;
    let mut dual = PointDerivatives::dual(m);
    let mut own = m.scratch::<f64>();
    let (mut fd, mut jd, mut je) = (vec![0.0; nx], vec![0.0; nx * nz], vec![0.0; nx * nz]);
    let (mut hd, mut he) = (vec![0.0; nz * nz], vec![0.0; nz * nz]);
    let mut sc = m.scratch::<f64>();
    let (mut f0, mut f1, mut f2) = (vec![0.0; nx], vec![0.0; nx], vec![0.0; nx]);
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let close = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 1e-9 * (1.0 + x.abs()))
    };
    let mut checked = 0;
    for _ in 0..12 {
        if checked == 3 {
            break;
        }
        let x: Vec<f64> = (0..nx).map(|_| rnd()).collect();
        let u: Vec<f64> = (0..nu).map(|_| rnd()).collect();
        m.rhs(&mut sc, &x, &u, &mut f0);
        if f0.iter().any(|v| !v.is_finite()) {
            // outside the model's domain: another point
            continue;
        }
        checked += 1;
        for &i in &cyclic {
            let mut xs = x.clone();
            xs[i] += 0.7;
            m.rhs(&mut sc, &xs, &u, &mut f1);
            if !close(&f0, &f1) {
                return Err(OcpError::InvalidSetting {
                    name: "cyclic_states",
                    value: i as f64,
                    reason: "f depends on this state",
                });
            }
        }
        if let Some(gain) = &gain {
            for j in 0..nu {
                let (mut up, mut um) = (u.clone(), u.clone());
                up[j] += 0.5;
                um[j] -= 0.5;
                m.rhs(&mut sc, &x, &up, &mut f1);
                m.rhs(&mut sc, &x, &um, &mut f2);
                let mid: Vec<f64> = f1.iter().zip(&f2).map(|(a, b)| 0.5 * (a + b)).collect();
                if !close(&f0, &mid) {
                    return Err(OcpError::InvalidSetting {
                        name: "input_gain_states",
                        value: j as f64,
                        reason: "f is not affine in this input",
                    });
                }
                // the gain column f(x, u + e_j/2) − f(x, u), at x and with a state moved
                let col0: Vec<f64> = f1.iter().zip(&f0).map(|(a, b)| a - b).collect();
                for i in (0..nx).filter(|i| !gain.contains(i)) {
                    let mut xs = x.clone();
                    xs[i] += 0.7;
                    m.rhs(&mut sc, &xs, &up, &mut f1);
                    m.rhs(&mut sc, &xs, &u, &mut f2);
                    let col: Vec<f64> = f1.iter().zip(&f2).map(|(a, b)| a - b).collect();
                    if !close(&col0, &col) {
                        return Err(OcpError::InvalidSetting {
                            name: "input_gain_states",
                            value: i as f64,
                            reason: "the input gain depends on this state",
                        });
                    }
                }
            }
        }
        if exact {
            let z: Vec<f64> = x.iter().chain(&u).copied().collect();
            let w: Vec<f64> = (0..nx).map(|_| rnd()).collect();
            dual.jacobian(m, &z, &mut fd, &mut jd);
            m.rhs_jacobian(&mut own, &x, &u, &mut f1, &mut je);
            dual.hessian(m, &z, &w, &mut hd);
            m.rhs_hessian(&mut own, &x, &u, &w, &mut he);
            for (name, a, b) in [
                ("rhs_jacobian (f)", &fd, &f1),
                ("rhs_jacobian", &jd, &je),
                ("rhs_hessian", &hd, &he),
            ] {
                let scale = 1.0 + a.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
                let dev =
                    a.iter()
                        .zip(b.iter())
                        .map(|(p, q)| (p - q).abs())
                        .fold(
                            0.0_f64,
                            |s, v| if v.is_nan() { f64::INFINITY } else { s.max(v) },
                        );
                if dev > 1e-8 * scale {
                    return Err(OcpError::InvalidSetting {
                        name,
                        value: dev,
                        reason: "differs from the dual passes through rhs (largest deviation)",
                    });
                }
            }
        }
    }
    if checked < 3 {
        return Err(OcpError::InvalidSetting {
            name: "cyclic_states / input_gain_states",
            value: checked as f64,
            reason: "f is not finite at enough sample points (of 12 in [-0.5, 0.5]) to check the claims",
        });
    }
    Ok(())
}

/// A robot as a state-space model: `x = (q, q̇)`, `u` the joint torques of the actuated joints
/// (N m; the others are passive, torque 0), `ẋ = (q̇, q̈)` with `q̈` from
/// [`DynamicModel::forward_dynamics_with_drives`] (smooth friction).
///
/// ```
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// let sys = bahn_ocp::RobotStateSpace::new(model, vec![0])?; // joint 1 driven, joint 2 passive
/// use bahn_ocp::StateSpace;
/// assert_eq!((sys.num_states(), sys.num_inputs()), (4, 1));
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
#[derive(Clone, Debug)]
pub struct RobotStateSpace {
    model: DynamicModel,
    actuated: Vec<usize>,
}

impl RobotStateSpace {
    /// `actuated` lists the driven joints in input order.
    ///
    /// # Errors
    /// A joint index out of range or listed twice.
    ///
    /// ```
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// assert!(bahn_ocp::RobotStateSpace::new(model, vec![2]).is_err());
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn new(model: DynamicModel, actuated: Vec<usize>) -> Result<Self> {
        for (k, &j) in actuated.iter().enumerate() {
            if j >= model.dof() || actuated[..k].contains(&j) {
                return Err(OcpError::InvalidValue {
                    what: "actuated joint (out of range or repeated)",
                    index: k,
                    value: j as f64,
                });
            }
        }
        Ok(Self { model, actuated })
    }

    /// The buffers of the exact derivatives in `s`, made at their first use and again when
    /// the scratch was used with another system or the model changed (its cache of
    /// first-order results must not serve another model).
    fn derivatives<'s>(&self, s: &'s mut RobotScratch<f64>) -> &'s mut RobotDerivatives {
        let fresh = || Box::new(RobotDerivatives::new(&self.model, &self.actuated));
        let ours = s
            .derivatives
            .as_ref()
            .is_some_and(|d| d.belongs_to(&self.model, &self.actuated));
        if !ours {
            s.derivatives = Some(fresh());
        }
        s.derivatives.get_or_insert_with(fresh)
    }

    /// The robot model.
    ///
    /// ```
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let sys = bahn_ocp::RobotStateSpace::new(model, vec![0])?;
    /// assert_eq!(sys.model().dof(), 2);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn model(&self) -> &DynamicModel {
        &self.model
    }

    /// The driven joints, in input order.
    ///
    /// ```
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let sys = bahn_ocp::RobotStateSpace::new(model, vec![0])?;
    /// assert_eq!(sys.actuated(), &[0]);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn actuated(&self) -> &[usize] {
        &self.actuated
    }
}

/// Scratch of [`RobotStateSpace`].
#[derive(Debug)]
pub struct RobotScratch<S: RealField + Copy> {
    ws: Workspace<S>,
    tau: Vec<S>,
    /// Buffers of the exact derivatives ([`StateSpace::rhs_jacobian`]), made at their first
    /// use (only scratches in `f64` use them).
    derivatives: Option<Box<RobotDerivatives>>,
}

impl StateSpace for RobotStateSpace {
    type Scratch<S: RealField + Copy> = RobotScratch<S>;

    /// The first joint's angle when the joint is revolute about an axis parallel to gravity
    /// (or there is no gravity): turning it turns the whole fixed-base chain about that
    /// axis, which changes neither the mass matrix nor the Coriolis, gravity, friction or
    /// drive terms.
    fn cyclic_states(&self) -> Vec<usize> {
        if crate::point::first_joint_cyclic(&self.model) {
            vec![0]
        } else {
            Vec::new()
        }
    }

    /// Forward dynamics are affine in the joint torques, `q̈ = M(q)⁻¹(τ − h(q, q̇))`, with the
    /// gain `M(q)⁻¹` of the positions (the reflected drive inertia is constant).
    fn input_gain_states(&self) -> Option<Vec<usize>> {
        Some((0..self.model.dof()).collect())
    }

    fn num_states(&self) -> usize {
        2 * self.model.dof()
    }

    fn num_inputs(&self) -> usize {
        self.actuated.len()
    }

    fn scratch<S: RealField + Copy>(&self) -> RobotScratch<S> {
        RobotScratch {
            ws: Workspace::new(&self.model),
            tau: vec![S::zero(); self.model.dof()],
            derivatives: None,
        }
    }

    /// The forward dynamics' derivatives from the inverse dynamics (adjoint RNEA, implicit
    /// function theorem; see the crate's `robot_derivatives` module).
    fn provides_derivatives(&self) -> bool {
        true
    }

    fn rhs_jacobian(
        &self,
        s: &mut RobotScratch<f64>,
        x: &[f64],
        u: &[f64],
        xdot: &mut [f64],
        jac: &mut [f64],
    ) {
        self.derivatives(s)
            .jacobian(&self.model, &self.actuated, x, u, xdot, jac);
    }

    fn rhs_hessian(
        &self,
        s: &mut RobotScratch<f64>,
        x: &[f64],
        u: &[f64],
        weights: &[f64],
        hess: &mut [f64],
    ) {
        self.derivatives(s)
            .hessian(&self.model, &self.actuated, x, u, weights, hess);
    }

    fn reserve_points(&self, s: &mut RobotScratch<f64>, points: usize) {
        self.derivatives(s).reserve(points);
    }

    fn rhs<S: RealField + Copy>(&self, s: &mut RobotScratch<S>, x: &[S], u: &[S], xdot: &mut [S]) {
        let n = self.model.dof();
        s.tau.fill(S::zero());
        for (k, &j) in self.actuated.iter().enumerate() {
            s.tau[j] = u[k];
        }
        xdot[..n].copy_from_slice(&x[n..2 * n]);
        let (q, qd) = x.split_at(n);
        if self
            .model
            .forward_dynamics_with_drives(
                &mut s.ws,
                q,
                &qd[..n],
                &s.tau,
                FrictionMode::Smooth,
                &mut xdot[n..2 * n],
            )
            .is_err()
        {
            // Dimensions are fixed at construction; a failure means a singular mass matrix
            // or a non-finite state (NaN output either way).
            let nan: S = nalgebra::convert(f64::NAN);
            xdot.fill(nan);
        }
    }
}

/// Whether the pair `(a, b)` of `z = (x, u)` can have a nonzero second derivative of `f`:
/// neither argument is skipped (cyclic), and for an input-affine model (`gain`: the states
/// its gain depends on) not two inputs, nor an input and a state outside the gain's.
pub(crate) fn second_order_pair(
    skip: &[bool],
    gain: Option<&[bool]>,
    nx: usize,
    a: usize,
    b: usize,
) -> bool {
    let (a, b) = (a.min(b), a.max(b));
    let affine_zero = gain.is_some_and(|g| b >= nx && (a >= nx || !g[a]));
    !(skip[a] || skip[b] || affine_zero)
}

/// The dual passes of `f`'s derivatives at one point under the model's structure claims:
/// Jacobian columns (the non-cyclic arguments) and Hessian pairs ([`second_order_pair`]).
/// A model that [provides its derivatives](StateSpace::provides_derivatives) counts as one
/// pass for each.
pub(crate) fn point_passes<M: StateSpace>(m: &M) -> (usize, usize) {
    if m.provides_derivatives() {
        return (1, 1);
    }
    let (nx, nz) = (m.num_states(), m.num_states() + m.num_inputs());
    let cyclic = m.cyclic_states();
    let skip: Vec<bool> = (0..nz).map(|i| cyclic.contains(&i)).collect();
    let gain: Option<Vec<bool>> = m
        .input_gain_states()
        .map(|g| (0..nx).map(|i| g.contains(&i)).collect());
    let pairs = (0..nz)
        .flat_map(|a| (a..nz).map(move |b| (a, b)))
        .filter(|&(a, b)| second_order_pair(&skip, gain.as_deref(), nx, a, b))
        .count();
    (skip.iter().filter(|s| !**s).count(), pairs)
}

/// Exact derivatives of `f` at single points `z = (x, u)`: the Jacobian `∂f/∂z` by `nz`
/// passes of `Dual64` and the Hessian of a weighted sum `∇²(wᵀf)` by `nz (nz + 1) / 2` passes
/// of `HyperDual64` (`nz = nx + nu`). The building block of the structured derivatives of
/// the transcriptions (collocation nodes, single-shooting RK4 stages), which combine such
/// point derivatives by the chain rule instead of passing duals through a whole block.
pub(crate) struct PointDerivatives<M: StateSpace> {
    nx: usize,
    nz: usize,
    /// Arguments `f` does not read ([`StateSpace::cyclic_states`]): no passes, zero
    /// derivatives; `f` affine in `u` with a gain of the states marked in `gain`
    /// ([`StateSpace::input_gain_states`]): no `(u, u)` pairs nor `(x_i, u)` of the others.
    skip: Vec<bool>,
    gain: Option<Vec<bool>>,
    model1: M::Scratch<Dual64>,
    model2: M::Scratch<HyperDual64>,
    z1: Vec<Dual64>,
    out1: Vec<Dual64>,
    z2: Vec<HyperDual64>,
    out2: Vec<HyperDual64>,
    /// The model's own derivatives ([`StateSpace::provides_derivatives`]) in place of the
    /// dual passes, with their scratch and a unit weight vector.
    exact: Option<M::Scratch<f64>>,
    unit: Vec<f64>,
}

impl<M: StateSpace> PointDerivatives<M> {
    pub(crate) fn new(m: &M) -> Self {
        let mut d = Self::dual(m);
        if m.provides_derivatives() {
            d.exact = Some(m.scratch());
        }
        d
    }

    /// Passes [`StateSpace::reserve_points`] to the model's own derivatives (if used).
    pub(crate) fn reserve(&mut self, m: &M, points: usize) {
        if let Some(s) = &mut self.exact {
            m.reserve_points(s, points);
        }
    }

    /// Dual passes only, also for a model that provides its derivatives (to check them).
    pub(crate) fn dual(m: &M) -> Self {
        let (nx, nz) = (m.num_states(), m.num_states() + m.num_inputs());
        let mut skip = vec![false; nz];
        for i in m.cyclic_states() {
            if i < nx {
                skip[i] = true;
            }
        }
        if skip.iter().all(|&s| s) {
            // f reads nothing: one pass anyway for its value
            skip[0] = false;
        }
        Self {
            nx,
            nz,
            skip,
            gain: m
                .input_gain_states()
                .map(|g| (0..nx).map(|i| g.contains(&i)).collect()),
            model1: m.scratch(),
            model2: m.scratch(),
            z1: vec![Dual64::from(0.0); nz],
            out1: vec![Dual64::from(0.0); nx],
            z2: vec![HyperDual64::from(0.0); nz],
            out2: vec![HyperDual64::from(0.0); nx],
            exact: None,
            unit: vec![0.0; nx],
        }
    }

    /// `∂f/∂z` at `z` into `jac` (row-major `nx × nz`) and `f(z)` into `value`.
    pub(crate) fn jacobian(&mut self, m: &M, z: &[f64], value: &mut [f64], jac: &mut [f64]) {
        let (nx, nz) = (self.nx, self.nz);
        if let Some(s) = &mut self.exact {
            m.rhs_jacobian(s, &z[..nx], &z[nx..nz], value, &mut jac[..nx * nz]);
            return;
        }
        for (d, &v) in self.z1.iter_mut().zip(z) {
            *d = Dual64::from(v);
        }
        let (model, skip) = (&mut self.model1, &self.skip);
        for r in 0..nx {
            for (a, _) in skip.iter().enumerate().filter(|(_, s)| **s) {
                jac[r * nz + a] = 0.0;
            }
        }
        jacobian_by_columns_where(
            &mut self.z1[..],
            &mut self.out1,
            jac,
            |a| !skip[a],
            |z, o| m.rhs(model, &z[..nx], &z[nx..nz], o),
        );
        for (v, o) in value.iter_mut().zip(&self.out1) {
            *v = o.re;
        }
    }

    /// `∇²(weightsᵀ f)` at `z` into `hess` (row-major `nz × nz`).
    pub(crate) fn hessian(&mut self, m: &M, z: &[f64], weights: &[f64], hess: &mut [f64]) {
        let (nx, nz) = (self.nx, self.nz);
        if let Some(s) = &mut self.exact {
            m.rhs_hessian(
                s,
                &z[..nx],
                &z[nx..nz],
                &weights[..nx],
                &mut hess[..nz * nz],
            );
            return;
        }
        for (d, &v) in self.z2.iter_mut().zip(z) {
            *d = HyperDual64::from(v);
        }
        let (model, skip, gain) = (&mut self.model2, &self.skip, self.gain.as_deref());
        let pair = |a: usize, b: usize| second_order_pair(skip, gain, nx, a, b);
        hessian_by_pairs_where(
            &mut self.z2[..],
            &mut self.out2,
            weights,
            hess,
            pair,
            |z, o| m.rhs(model, &z[..nx], &z[nx..nz], o),
        );
    }
}

impl<M: StateSpace> PointDerivatives<M> {
    /// The Hessian of every output of `f` at `z` (`nx` row-major `nz × nz` blocks) by the
    /// same `nz (nz + 1) / 2` hyper-dual passes as [`PointDerivatives::hessian`].
    pub(crate) fn output_hessians(&mut self, m: &M, z: &[f64], hess: &mut [f64]) {
        let (nx, nz) = (self.nx, self.nz);
        if let Some(s) = &mut self.exact {
            let nn = nz * nz;
            for o in 0..nx {
                self.unit.fill(0.0);
                self.unit[o] = 1.0;
                m.rhs_hessian(
                    s,
                    &z[..nx],
                    &z[nx..nz],
                    &self.unit,
                    &mut hess[o * nn..(o + 1) * nn],
                );
            }
            return;
        }
        for (d, &v) in self.z2.iter_mut().zip(z) {
            *d = HyperDual64::from(v);
        }
        let (model, skip, gain) = (&mut self.model2, &self.skip, self.gain.as_deref());
        let pair = |a: usize, b: usize| second_order_pair(skip, gain, nx, a, b);
        output_hessians_by_pairs_where(&mut self.z2[..], &mut self.out2, hess, pair, |z, o| {
            m.rhs(model, &z[..nx], &z[nx..nz], o)
        });
    }
}

/// One cached point of [`CachedPoints`]: `z`, and `f(z)` with its Jacobian and output
/// Hessians once computed (the buffers are allocated once).
struct CachedPoint {
    z: Vec<f64>,
    f: Vec<f64>,
    jac: Vec<f64>,
    has_jac: bool,
    hess: Vec<f64>,
    has_hess: bool,
}

/// [`PointDerivatives`] with a cache of the last few points (exact equality of `z`):
/// collocation evaluates `f`'s derivatives at each node for the interval on either side,
/// and with the cache a node shared by two consecutive intervals costs one set of dual
/// passes. Hessians are cached per output, so that the two intervals' different weights
/// combine the same blocks.
pub(crate) struct CachedPoints<M: StateSpace> {
    nx: usize,
    nz: usize,
    point: PointDerivatives<M>,
    slots: Vec<CachedPoint>,
    next: usize,
}

impl<M: StateSpace> CachedPoints<M> {
    /// A cache of `slots` (at least one) points.
    pub(crate) fn new(m: &M, slots: usize) -> Self {
        let (nx, nz) = (m.num_states(), m.num_states() + m.num_inputs());
        Self {
            nx,
            nz,
            point: PointDerivatives::new(m),
            slots: (0..slots.max(1))
                .map(|_| CachedPoint {
                    z: Vec::with_capacity(nz),
                    f: vec![0.0; nx],
                    jac: vec![0.0; nx * nz],
                    has_jac: false,
                    hess: vec![0.0; nx * nz * nz],
                    has_hess: false,
                })
                .collect(),
            next: 0,
        }
    }

    /// The slot of `z`: a cached one, else the oldest, emptied and keyed to `z`.
    fn slot(&mut self, z: &[f64]) -> usize {
        if let Some(i) = self.slots.iter().position(|s| s.z == z) {
            return i;
        }
        let i = self.next;
        self.next = (self.next + 1) % self.slots.len();
        let s = &mut self.slots[i];
        s.z.clear();
        s.z.extend_from_slice(z);
        s.has_jac = false;
        s.has_hess = false;
        i
    }

    /// `f(z)` into `value` and `∂f/∂z` (row-major `nx × nz`) into `jac`.
    pub(crate) fn jacobian(&mut self, m: &M, z: &[f64], value: &mut [f64], jac: &mut [f64]) {
        let i = self.slot(z);
        let s = &mut self.slots[i];
        if !s.has_jac {
            self.point.jacobian(m, z, &mut s.f, &mut s.jac);
            s.has_jac = true;
        }
        value.copy_from_slice(&s.f);
        jac[..s.jac.len()].copy_from_slice(&s.jac);
    }

    /// `∇²(weightsᵀ f)` at `z` into `hess` (row-major `nz × nz`) from the cached output
    /// Hessians.
    pub(crate) fn hessian(&mut self, m: &M, z: &[f64], weights: &[f64], hess: &mut [f64]) {
        let i = self.slot(z);
        let (nx, nn) = (self.nx, self.nz * self.nz);
        let s = &mut self.slots[i];
        if !s.has_hess {
            self.point.output_hessians(m, z, &mut s.hess);
            s.has_hess = true;
        }
        hess[..nn].fill(0.0);
        for (o, &w) in weights.iter().enumerate().take(nx) {
            if w != 0.0 {
                for (v, &b) in hess[..nn].iter_mut().zip(&s.hess[o * nn..(o + 1) * nn]) {
                    *v += w * b;
                }
            }
        }
    }
}

/// Buffers of the classic fourth-order Runge–Kutta method.
pub(crate) struct Rk4<M: StateSpace, S: RealField + Copy> {
    pub(crate) model: M::Scratch<S>,
    k: [Vec<S>; 4],
    xt: Vec<S>,
    pub(crate) x: Vec<S>,
}

impl<M: StateSpace, S: RealField + Copy> Rk4<M, S> {
    pub(crate) fn new(m: &M) -> Self {
        let nx = m.num_states();
        let z = || vec![S::zero(); nx];
        Self {
            model: m.scratch(),
            k: [z(), z(), z(), z()],
            xt: z(),
            x: z(),
        }
    }

    /// One RK4 step of size `h` from `self.x` with the input `u` held constant.
    pub(crate) fn step(&mut self, m: &M, u: &[S], h: S) {
        self.step_varying(m, u, u, u, h);
    }

    /// One RK4 step of size `h` with the input given at the step's start, middle and end.
    pub(crate) fn step_varying(&mut self, m: &M, u0: &[S], um: &[S], u1: &[S], h: S) {
        let half: S = nalgebra::convert(0.5);
        let sixth: S = nalgebra::convert(1.0 / 6.0);
        let two: S = nalgebra::convert(2.0);
        let nx = self.x.len();
        let [k1, k2, k3, k4] = &mut self.k;
        m.rhs(&mut self.model, &self.x, u0, k1);
        for i in 0..nx {
            self.xt[i] = self.x[i] + half * h * k1[i];
        }
        m.rhs(&mut self.model, &self.xt, um, k2);
        for i in 0..nx {
            self.xt[i] = self.x[i] + half * h * k2[i];
        }
        m.rhs(&mut self.model, &self.xt, um, k3);
        for i in 0..nx {
            self.xt[i] = self.x[i] + h * k3[i];
        }
        m.rhs(&mut self.model, &self.xt, u1, k4);
        for i in 0..nx {
            self.x[i] += sixth * h * (k1[i] + two * (k2[i] + k3[i]) + k4[i]);
        }
    }
}

impl<M: StateSpace> Rk4<M, f64> {
    /// One RK4 step of size `h` with the input `input(t, u)` taken at the instants `at` (the
    /// step's start, middle and end) into the buffers `u`.
    pub(crate) fn step_sampled(
        &mut self,
        m: &M,
        h: f64,
        at: [f64; 3],
        u: &mut [Vec<f64>; 3],
        mut input: impl FnMut(f64, &mut [f64]),
    ) {
        for (&t, b) in at.iter().zip(u.iter_mut()) {
            input(t, b);
        }
        let [u0, um, u1] = &*u;
        self.step_varying(m, u0, um, u1, h);
    }
}

/// Models and random numbers shared by the unit tests of the transcriptions.
#[cfg(test)]
pub(crate) mod test_models {
    use super::StateSpace;
    use nalgebra::RealField;

    /// A nonlinear two-state, one-input model with curvature in every argument.
    pub(crate) struct Wobbly;
    impl StateSpace for Wobbly {
        type Scratch<S: RealField + Copy> = ();
        fn num_states(&self) -> usize {
            2
        }
        fn num_inputs(&self) -> usize {
            1
        }
        fn scratch<S: RealField + Copy>(&self) {}
        fn rhs<S: RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) {
            let c = |v: f64| -> S { nalgebra::convert(v) };
            xd[0] = x[1] + c(0.3) * x[0] * u[0];
            xd[1] = -x[0].sin() + u[0] * x[0].cos() - c(0.1) * x[1] * x[1] * x[1] + u[0] * u[0];
        }
    }

    /// Asserts `|a_k − b_k| ≤ rel · max(floor, maxₖ |b_k|)` for every entry of two row-major
    /// matrices with `cols` columns, naming `what` and the failing entry.
    pub(crate) fn assert_matches(
        what: &str,
        a: &[f64],
        b: &[f64],
        cols: usize,
        rel: f64,
        floor: f64,
    ) {
        assert_eq!(a.len(), b.len(), "{what}: lengths");
        let scale = b.iter().fold(floor, |m, x| m.max(x.abs()));
        for k in 0..a.len() {
            assert!(
                (a[k] - b[k]).abs() <= rel * scale,
                "{what} entry ({}, {}): {} vs {}",
                k / cols,
                k % cols,
                a[k],
                b[k]
            );
        }
    }

    /// A uniform number in [−1, 1) from a linear congruential `seed` (advanced).
    pub(crate) fn uniform(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}
