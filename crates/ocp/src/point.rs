//! Functions of the robot's state at one instant — the rows a transcription imposes at check
//! points and at the boundaries — and their exact derivatives.
//!
//! A [`PointTerm`] is evaluated on the *spline point* `z = (q, q', q'', T)`, the joint
//! positions and their first two derivatives with respect to normalized time `τ = t/T`, and
//! the duration `T`; the physical rates are `q̇ = q'/T` and `q̈ = q''/T²`. Because a B-spline
//! makes `z` linear in the control points (and `T` is a variable itself), exact derivatives with
//! respect to the decision variables follow from the derivatives with respect to `z` by a
//! linear chain rule. Those are computed by the structure of the terms in the physical
//! variables `(q, q̇, q̈)`, then chained to `z`: torques by the adjoint RNEA (the Hessian
//! forward over reverse with `Dual64`), tip positions by the kinematic Jacobian and its
//! analytic Hessian, tip velocities by num-dual (`DualSVec64<NZ>` first order,
//! `Dual2SVec64<n>` over `q` for the Hessian), `NZ = 3n + 1`.

use std::cell::RefCell;

use bahn_dynamics::{DynamicModel, FrictionMode};
use nalgebra::RealField;
use num_dual::{Dual2_64, Dual2SVec64, Dual64, DualSVec64};

use crate::duals::{jacobian_rows, seed1};
#[cfg(test)]
use crate::duals::{seed2, weighted_hessian};
use crate::error::{OcpError, Result};

/// Largest number of joints the transcriptions are compiled for.
///
/// ```
/// assert!(bahn_ocp::MAX_DOF >= 7);
/// ```
pub const MAX_DOF: usize = 8;

/// A function of the state `(q, q̇, q̈)` at one instant `t`, in SI units.
///
/// ```
/// use bahn_ocp::PointTerm;
/// assert_eq!(PointTerm::MotorTorque.num_outputs(4), 4);
/// assert_eq!(PointTerm::TipPosition { axis: 0, parameter: None, velocity: 0.0 }.num_outputs(4), 1);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum PointTerm {
    /// `q` (rad or m), one output per joint.
    JointPosition,
    /// `q̇`, one output per joint.
    JointVelocity,
    /// `q̈`, one output per joint.
    JointAcceleration,
    /// Joint torques `τ = M q̈ + C q̇ + g + diag(i² J_m) q̈ + τ_f(q̇)` (N m) with smooth friction,
    /// one output per joint.
    JointTorque,
    /// Motor torques `τ / (i η)` (N m, motor side), one output per joint.
    MotorTorque,
    /// One coordinate of the tip position minus a target moving with constant velocity:
    /// `r_axis(q) − p[parameter] − velocity · t` (m). With `parameter: None` the target's
    /// position at `t = 0` is zero (put a constant into the bounds instead).
    TipPosition {
        /// 0 = x, 1 = y, 2 = z (base frame).
        axis: usize,
        /// Problem parameter giving the target's coordinate at `t = 0`.
        parameter: Option<usize>,
        /// The target's velocity along `axis` (m/s).
        velocity: f64,
    },
    /// One coordinate of the tip's linear velocity `(J_v q̇)_axis` (m/s).
    TipVelocity {
        /// 0 = x, 1 = y, 2 = z (base frame).
        axis: usize,
    },
    /// One coordinate of the tip's angular velocity `(J_ω q̇)_axis` (rad/s).
    TipAngularVelocity {
        /// 0 = x, 1 = y, 2 = z (base frame).
        axis: usize,
    },
}

impl PointTerm {
    /// Number of outputs for a robot with `dof` joints.
    ///
    /// ```
    /// assert_eq!(bahn_ocp::PointTerm::JointVelocity.num_outputs(6), 6);
    /// ```
    pub fn num_outputs(&self, dof: usize) -> usize {
        match self {
            PointTerm::JointPosition
            | PointTerm::JointVelocity
            | PointTerm::JointAcceleration
            | PointTerm::JointTorque
            | PointTerm::MotorTorque => dof,
            _ => 1,
        }
    }

    /// The parameter the term reads (with `∂/∂p = −1`), if any.
    ///
    /// ```
    /// use bahn_ocp::PointTerm;
    /// assert_eq!(PointTerm::TipPosition { axis: 1, parameter: Some(0), velocity: 0.2 }.parameter(), Some(0));
    /// assert_eq!(PointTerm::MotorTorque.parameter(), None);
    /// ```
    pub fn parameter(&self) -> Option<usize> {
        match self {
            PointTerm::TipPosition { parameter, .. } => *parameter,
            _ => None,
        }
    }

    fn uses_velocity_kinematics(&self) -> bool {
        matches!(
            self,
            PointTerm::TipVelocity { .. } | PointTerm::TipAngularVelocity { .. }
        )
    }

    fn uses_kinematics(&self) -> bool {
        matches!(
            self,
            PointTerm::TipPosition { .. }
                | PointTerm::TipVelocity { .. }
                | PointTerm::TipAngularVelocity { .. }
        )
    }

    pub(crate) fn validate(&self, model: &DynamicModel, n_params: usize) -> Result<()> {
        match self {
            PointTerm::TipPosition {
                axis,
                parameter,
                velocity,
                ..
            } => {
                check_axis(*axis)?;
                if !velocity.is_finite() {
                    return Err(OcpError::InvalidValue {
                        what: "TipPosition velocity",
                        index: *axis,
                        value: *velocity,
                    });
                }
                if let Some(k) = parameter
                    && *k >= n_params
                {
                    return Err(OcpError::ParameterIndex {
                        index: *k,
                        count: n_params,
                    });
                }
            }
            PointTerm::TipVelocity { axis } | PointTerm::TipAngularVelocity { axis } => {
                check_axis(*axis)?
            }
            PointTerm::MotorTorque => {
                for (j, d) in model.drives().iter().enumerate() {
                    if !(d.gear_ratio * d.efficiency).is_finite()
                        || d.gear_ratio * d.efficiency == 0.0
                    {
                        return Err(OcpError::MissingDriveLimit { joint: j });
                    }
                }
            }
            _ => {}
        }
        Ok(())
    }
}

fn check_axis(axis: usize) -> Result<()> {
    if axis > 2 {
        return Err(OcpError::InvalidValue {
            what: "axis (0 = x, 1 = y, 2 = z)",
            index: axis,
            value: axis as f64,
        });
    }
    Ok(())
}

/// Scratch of one scalar type: workspaces of the lower crates and state buffers.
struct Context<S: RealField + Copy> {
    kin: bahn_kinematics::Workspace<S>,
    dynw: bahn_dynamics::Workspace<S>,
    q: Vec<S>,
    qd: Vec<S>,
    qdd: Vec<S>,
}

impl<S: RealField + Copy> Context<S> {
    fn new(model: &DynamicModel) -> Self {
        let n = model.dof();
        Self {
            kin: bahn_kinematics::Workspace::new(model.kinematics()),
            dynw: bahn_dynamics::Workspace::new(model),
            q: vec![S::zero(); n],
            qd: vec![S::zero(); n],
            qdd: vec![S::zero(); n],
        }
    }
}

/// Evaluates `terms` at the spline point `z = (q, q', q'', T)` and normalized time `tau`.
fn eval_terms<S: RealField + Copy>(
    model: &DynamicModel,
    ctx: &mut Context<S>,
    z: &[S],
    tau: f64,
    p: &[f64],
    terms: &[PointTerm],
    out: &mut [S],
) -> Result<()> {
    let n = model.dof();
    let t_dur = z[3 * n];
    let inv_t = S::one() / t_dur;
    let inv_t2 = inv_t * inv_t;
    for i in 0..n {
        ctx.q[i] = z[i];
        ctx.qd[i] = z[n + i] * inv_t;
        ctx.qdd[i] = z[2 * n + i] * inv_t2;
    }
    if terms.iter().any(PointTerm::uses_kinematics) {
        model
            .kinematics()
            .forward_kinematics(&mut ctx.kin, &ctx.q)?;
    }
    let mut o = 0;
    for term in terms {
        match term {
            PointTerm::JointPosition => out[o..o + n].copy_from_slice(&ctx.q),
            PointTerm::JointVelocity => out[o..o + n].copy_from_slice(&ctx.qd),
            PointTerm::JointAcceleration => out[o..o + n].copy_from_slice(&ctx.qdd),
            PointTerm::JointTorque => model.joint_torques(
                &mut ctx.dynw,
                &ctx.q,
                &ctx.qd,
                &ctx.qdd,
                FrictionMode::Smooth,
                &mut out[o..o + n],
            )?,
            PointTerm::MotorTorque => model.motor_torques(
                &mut ctx.dynw,
                &ctx.q,
                &ctx.qd,
                &ctx.qdd,
                FrictionMode::Smooth,
                &mut out[o..o + n],
            )?,
            PointTerm::TipPosition {
                axis,
                parameter,
                velocity,
            } => {
                let r = ctx.kin.tip_pose().position[*axis];
                let offset = parameter.map_or(0.0, |k| p[k]);
                let t: S = t_dur * nalgebra::convert::<f64, S>(tau * velocity);
                out[o] = r - nalgebra::convert::<f64, S>(offset) - t;
            }
            PointTerm::TipVelocity { axis } | PointTerm::TipAngularVelocity { axis } => {
                let row = if matches!(term, PointTerm::TipVelocity { .. }) {
                    3 + axis
                } else {
                    *axis
                };
                let jac = ctx.kin.jacobian();
                let mut v = S::zero();
                for i in 0..n {
                    v += jac[(row, i)] * ctx.qd[i];
                }
                out[o] = v;
            }
        }
        o += term.num_outputs(n);
    }
    Ok(())
}

/// Object-safe derivative evaluation on spline points, so that problems need not carry the
/// compile-time dimension `NZ = 3n + 1` in their type.
pub(crate) trait PointDerivatives {
    /// Values of `terms` at `z` (length `3n + 1`).
    fn values(
        &self,
        model: &DynamicModel,
        z: &[f64],
        tau: f64,
        p: &[f64],
        terms: &[PointTerm],
        out: &mut [f64],
    ) -> Result<()>;
    /// Dense Jacobian `∂out/∂z`, row-major `m × (3n+1)`.
    fn jacobian(
        &self,
        model: &DynamicModel,
        z: &[f64],
        tau: f64,
        p: &[f64],
        terms: &[PointTerm],
        jac: &mut [f64],
    ) -> Result<()>;
    /// Gradient of `Σ weights_o out_o` w.r.t. `z` (length `3n + 1`): the product of the
    /// Jacobian's transpose with `weights`, with one adjoint pass for all torque rows.
    #[allow(clippy::too_many_arguments)]
    fn weighted_gradient(
        &self,
        model: &DynamicModel,
        z: &[f64],
        tau: f64,
        p: &[f64],
        terms: &[PointTerm],
        weights: &[f64],
        grad: &mut [f64],
    ) -> Result<()>;
    /// Dense symmetric Hessian of `Σ weights_o out_o` w.r.t. `z`, row-major `(3n+1)²`.
    fn hessian(
        &self,
        model: &DynamicModel,
        z: &[f64],
        tau: f64,
        p: &[f64],
        terms: &[PointTerm],
        weights: &[f64],
        hess: &mut [f64],
    ) -> Result<()>;
}

/// The weights of `Σ w_o out_o` sorted by how the terms depend on `x = (q, q̇, q̈)`: joint
/// values (linear) added to `gx` (length `3n`, zeroed first), torque rows as the RNEA's `λ`
/// (motor torques divided by `i η`; zeroed first); returns whether tip positions, torques
/// and tip velocities carry weight.
fn linear_weights(
    model: &DynamicModel,
    terms: &[PointTerm],
    weights: &[f64],
    gx: &mut [f64],
    lambda: &mut [f64],
) -> (bool, bool, bool) {
    let n = model.dof();
    gx.fill(0.0);
    lambda.fill(0.0);
    let (mut any_tip, mut any_torque, mut any_tipvel) = (false, false, false);
    let mut o = 0;
    for term in terms {
        let k = term.num_outputs(n);
        let w = &weights[o..o + k];
        o += k;
        if w.iter().all(|&x| x == 0.0) {
            continue;
        }
        match term {
            PointTerm::JointPosition => gx[..n].iter_mut().zip(w).for_each(|(g, &x)| *g += x),
            PointTerm::JointVelocity => gx[n..2 * n].iter_mut().zip(w).for_each(|(g, &x)| *g += x),
            PointTerm::JointAcceleration => {
                gx[2 * n..].iter_mut().zip(w).for_each(|(g, &x)| *g += x)
            }
            PointTerm::JointTorque => {
                any_torque = true;
                lambda.iter_mut().zip(w).for_each(|(l, &x)| *l += x);
            }
            PointTerm::MotorTorque => {
                any_torque = true;
                for ((l, &x), d) in lambda.iter_mut().zip(w).zip(model.drives()) {
                    *l += x / (d.gear_ratio * d.efficiency);
                }
            }
            PointTerm::TipPosition { .. } => any_tip = true,
            PointTerm::TipVelocity { .. } | PointTerm::TipAngularVelocity { .. } => {
                any_tipvel = true
            }
        }
    }
    (any_tip, any_torque, any_tipvel)
}

/// Buffers of the adjoint RNEA passes: `f64` gradient, then `Dual64` per direction.
#[derive(Debug)]
pub(crate) struct AdjointScratch {
    ws: bahn_dynamics::Workspace<f64>,
    wsd: bahn_dynamics::Workspace<Dual64>,
    /// `(q, q̇, q̈)` and the weights `λ` as duals, and the dual gradient `(gq, gq̇, gq̈)`.
    x: [Vec<Dual64>; 3],
    lambda: Vec<Dual64>,
    g: [Vec<Dual64>; 3],
    gf: [Vec<f64>; 3],
    qd: Vec<f64>,
    qdd: Vec<f64>,
    /// Torque-row weights and gradients (`n × n`, row-major) for the Jacobian.
    rows_w: Vec<f64>,
    rows_g: [Vec<f64>; 3],
    /// The first joint is cyclic ([`first_joint_cyclic`]): the torques do not depend on its
    /// angle, and its Hessian direction is skipped.
    first_cyclic: bool,
    /// `D_{b,k} = Σ_i λ_i ∂M_ib/∂q_k` (row-major `n × n`; zero in a cyclic column).
    dm: Vec<f64>,
}

/// Whether the torques of `model` do not depend on its first joint's angle: the joint is
/// revolute about an axis parallel to gravity (or there is no gravity), so turning it turns
/// the whole fixed-base chain about that axis, which changes neither the mass matrix nor the
/// Coriolis, gravity, friction or drive terms.
pub(crate) fn first_joint_cyclic(model: &DynamicModel) -> bool {
    let Some(j) = model.kinematics().joints().first() else {
        return false;
    };
    let g = model.gravity();
    let axis = j.origin.rotation * j.axis;
    !j.kind.is_prismatic() && axis.cross(&g).norm() <= 1e-12 * g.norm()
}

/// `τ_f,i(q̇)` of joint `i` with its first and second derivative (smooth friction), and the
/// reflected rotor inertia `i² J_m` (N m s²/rad).
pub(crate) fn drive_terms(model: &DynamicModel, i: usize, qd: f64) -> (Dual2_64, f64) {
    let d = &model.drives()[i];
    let f = model.friction()[i].torque(Dual2_64::from_re(qd).derivative(), FrictionMode::Smooth);
    (f, d.gear_ratio * d.gear_ratio * d.rotor_inertia)
}

impl AdjointScratch {
    /// Sets `q̇ = q'/T`, `q̈ = q''/T²` from the spline point; returns `1/T`.
    fn set_rates(&mut self, z: &[f64]) -> f64 {
        let n = self.qd.len();
        let inv_t = 1.0 / z[3 * n];
        for i in 0..n {
            self.qd[i] = z[n + i] * inv_t;
            self.qdd[i] = z[2 * n + i] * inv_t * inv_t;
        }
        inv_t
    }

    pub(crate) fn new(model: &DynamicModel) -> Self {
        let n = model.dof();
        let zd = || vec![Dual64::from(0.0); n];
        Self {
            ws: bahn_dynamics::Workspace::new(model),
            wsd: bahn_dynamics::Workspace::new(model),
            x: [zd(), zd(), zd()],
            lambda: zd(),
            g: [zd(), zd(), zd()],
            gf: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            qd: vec![0.0; n],
            qdd: vec![0.0; n],
            rows_w: vec![0.0; n * n],
            rows_g: [vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]],
            first_cyclic: first_joint_cyclic(model),
            dm: vec![0.0; n * n],
        }
    }
}

/// Scratch of the structured Hessian: the analytic tip-position Hessian, a second-order pass
/// over `q` (tip velocities), the adjoint RNEA for the torques, and the physical gradient and
/// Hessian before the chain rule to `z`.
struct SecondOrder<const N: usize> {
    /// Forward kinematics in `f64` and the `n × n` tip-position Hessian.
    tip: (bahn_kinematics::Workspace<f64>, Vec<f64>),
    /// The kinematic Jacobian `J(q)` on `Dual2SVec64<n>` over `q`.
    over_q: Context<Dual2SVec64<N>>,
    /// The adjoint RNEA in `f64` (gradient of `λᵀτ`) and on `Dual64` (forward over reverse:
    /// one Hessian column per seeded direction of `(q, q̇)`).
    adjoint: AdjointScratch,
    /// Torque weights `λ_i` (joint side).
    lambda: Vec<f64>,
    /// Gradient and Hessian (row-major `3n × 3n`) of the weighted sum in `x = (q, q̇, q̈)`.
    gx: Vec<f64>,
    hx: Vec<f64>,
}

struct Evaluator<const N: usize, const NZ: usize> {
    f64s: RefCell<(Context<f64>, Vec<f64>)>,
    first: RefCell<(Context<DualSVec64<NZ>>, Vec<DualSVec64<NZ>>)>,
    second: RefCell<SecondOrder<N>>,
    #[cfg(test)]
    full: RefCell<(Context<Dual2SVec64<NZ>>, Vec<Dual2SVec64<NZ>>)>,
}

impl<const N: usize, const NZ: usize> Evaluator<N, NZ> {
    fn new(model: &DynamicModel, max_outputs: usize) -> Self {
        debug_assert!(NZ == 3 * N + 1 && model.dof() == N);
        Self {
            f64s: RefCell::new((Context::new(model), vec![0.0; max_outputs])),
            first: RefCell::new((
                Context::new(model),
                vec![DualSVec64::from_re(0.0); max_outputs],
            )),
            second: RefCell::new(SecondOrder {
                tip: (
                    bahn_kinematics::Workspace::new(model.kinematics()),
                    vec![0.0; N * N],
                ),
                over_q: Context::new(model),
                adjoint: AdjointScratch::new(model),
                lambda: vec![0.0; N],
                gx: vec![0.0; 3 * N],
                hx: vec![0.0; 9 * N * N],
            }),
            #[cfg(test)]
            full: RefCell::new((
                Context::new(model),
                vec![Dual2SVec64::from_re(0.0); max_outputs],
            )),
        }
    }

    /// One first-order dual pass (`DualSVec64<NZ>`) through `terms` at `z`, its outputs
    /// handed to `read` (the path of the tip velocities, whose structure is not exploited).
    fn first_order_outputs(
        &self,
        model: &DynamicModel,
        z: &[f64],
        tau: f64,
        p: &[f64],
        terms: &[PointTerm],
        read: impl FnOnce(&[DualSVec64<NZ>]),
    ) -> Result<()> {
        let m = total_outputs(terms, model.dof());
        let mut guard = self.first.borrow_mut();
        let (ctx, out) = &mut *guard;
        let zd: [DualSVec64<NZ>; NZ] = seed1(z);
        eval_terms(model, ctx, &zd, tau, p, terms, &mut out[..m])?;
        read(&out[..m]);
        Ok(())
    }

    /// The Hessian by one pass of `Dual2SVec64<NZ>` through all terms (the reference the
    /// structured evaluation is tested against).
    #[cfg(test)]
    #[allow(clippy::too_many_arguments)]
    fn hessian_full(
        &self,
        model: &DynamicModel,
        z: &[f64],
        tau: f64,
        p: &[f64],
        terms: &[PointTerm],
        weights: &[f64],
        hess: &mut [f64],
    ) -> Result<()> {
        let m = total_outputs(terms, model.dof());
        let mut guard = self.full.borrow_mut();
        let (ctx, out) = &mut *guard;
        let zd: [Dual2SVec64<NZ>; NZ] = seed2(z);
        eval_terms(model, ctx, &zd, tau, p, terms, &mut out[..m])?;
        weighted_hessian(&out[..m], weights, hess);
        Ok(())
    }
}

fn total_outputs(terms: &[PointTerm], n: usize) -> usize {
    terms.iter().map(|t| t.num_outputs(n)).sum()
}

/// The Jacobian `∂out/∂z` (row-major `m × (3n+1)`) of terms without tip velocities, by their
/// structure: joint values are linear in `x = (q, q̇, q̈)`; every torque row is one adjoint RNEA
/// pass (`λ = e_i`, scaled by `1/(i η)` for motor torques) plus the drive terms; tip positions
/// take the Jacobian's linear rows (and `−τ v` on `T` from the moving target). Then the chain
/// rule of `q̇ = q'/T`, `q̈ = q''/T²`.
#[allow(clippy::too_many_arguments)]
fn structured_jacobian(
    model: &DynamicModel,
    z: &[f64],
    tau: f64,
    terms: &[PointTerm],
    a: &mut AdjointScratch,
    kin: &mut bahn_kinematics::Workspace<f64>,
    jac: &mut [f64],
) -> Result<()> {
    let n = model.dof();
    let nz = 3 * n + 1;
    let inv_t = a.set_rates(z);
    let inv_t2 = inv_t * inv_t;
    jac.fill(0.0);
    if terms.iter().any(PointTerm::uses_kinematics) {
        model.kinematics().forward_kinematics(kin, &z[..n])?;
    }
    let mut o = 0;
    for term in terms {
        match term {
            PointTerm::JointPosition => {
                for i in 0..n {
                    jac[(o + i) * nz + i] = 1.0;
                }
            }
            PointTerm::JointVelocity => {
                for i in 0..n {
                    jac[(o + i) * nz + n + i] = inv_t;
                    jac[(o + i) * nz + 3 * n] = -a.qd[i] * inv_t;
                }
            }
            PointTerm::JointAcceleration => {
                for i in 0..n {
                    jac[(o + i) * nz + 2 * n + i] = inv_t2;
                    jac[(o + i) * nz + 3 * n] = -2.0 * a.qdd[i] * inv_t;
                }
            }
            PointTerm::JointTorque | PointTerm::MotorTorque => {
                // One RNEA, one adjoint sweep per row (weights e_i, or e_i / (i η)).
                let scale = |i: usize| {
                    let d = &model.drives()[i];
                    if matches!(term, PointTerm::MotorTorque) {
                        1.0 / (d.gear_ratio * d.efficiency)
                    } else {
                        1.0
                    }
                };
                a.rows_w.fill(0.0);
                for i in 0..n {
                    a.rows_w[i * n + i] = scale(i);
                }
                let [gq_all, gqd_all, gqdd_all] = &mut a.rows_g;
                model.rnea_adjoint_rows(
                    &mut a.ws,
                    &z[..n],
                    &a.qd,
                    &a.qdd,
                    &a.rows_w,
                    gq_all,
                    gqd_all,
                    gqdd_all,
                )?;
                for i in 0..n {
                    let (f, reflected) = drive_terms(model, i, a.qd[i]);
                    let rows = i * n..(i + 1) * n;
                    let (gq, gqd, gqdd) = (
                        &gq_all[rows.clone()],
                        &mut gqd_all[rows.clone()],
                        &mut gqdd_all[rows],
                    );
                    gqd[i] += scale(i) * f.v1;
                    gqdd[i] += scale(i) * reflected;
                    let row = &mut jac[(o + i) * nz..(o + i + 1) * nz];
                    let mut dt = 0.0;
                    for k in 0..n {
                        row[k] = gq[k];
                        row[n + k] = gqd[k] * inv_t;
                        row[2 * n + k] = gqdd[k] * inv_t2;
                        dt += gqd[k] * a.qd[k] + 2.0 * gqdd[k] * a.qdd[k];
                    }
                    row[3 * n] = -dt * inv_t;
                }
            }
            PointTerm::TipPosition { axis, velocity, .. } => {
                let j = kin.jacobian();
                for k in 0..n {
                    jac[o * nz + k] = j[(3 + axis, k)];
                }
                jac[o * nz + 3 * n] = -tau * velocity;
            }
            PointTerm::TipVelocity { .. } | PointTerm::TipAngularVelocity { .. } => {
                unreachable!("tip velocities take the dual-number path")
            }
        }
        o += term.num_outputs(n);
    }
    Ok(())
}

/// Gradient and Hessian of `λᵀτ(q, q̇, q̈)` (joint torques with reflected rotor inertia and
/// smooth friction) in `x = (q, q̇, q̈)`, added to `gx` and `hx` (row-major `3n × 3n`), from the
/// spline point `z = (q, q', q'', T)`:
///
/// * the gradient by the adjoint RNEA (the value part of the first dual pass below, else an
///   `f64` pass), plus `λ_i i_i² J_m,i` on `q̈_i` and `λ_i τ_f,i'(q̇_i)` on `q̇_i`, when `gx`
///   is given;
/// * the Hessian column of each direction of `q` by the adjoint RNEA on `Dual64` seeded
///   along it (forward over reverse), mirrored for the `(q, q̇)` and `(q, q̈)` blocks;
/// * the `(q̇, q̇)` block (it does not depend on `q̇`) from the Christoffel form of the
///   velocity terms: `D_jk + D_kj − E_jk` with `D_jk = Σ_i λ_i ∂M_ij/∂q_k` from the `(q̈, q)`
///   columns above and `E_jk = Σ_i λ_i ∂M_jk/∂q_i` from one `Dual64` CRBA along `λ`; the
///   `(q̈, q̈)` and `(q̇, q̈)` blocks are zero (`τ` is linear in `q̈` with no `q̇ q̈` products),
///   and friction adds `λ_i τ_f,i''(q̇_i)` on the diagonal.
pub(crate) fn torque_hessian(
    model: &DynamicModel,
    z: &[f64],
    lambda: &[f64],
    a: &mut AdjointScratch,
    gx: Option<&mut [f64]>,
    hx: &mut [f64],
) -> Result<()> {
    let n = model.dof();
    let nx = 3 * n;
    a.set_rates(z);
    let first_dir = usize::from(a.first_cyclic);
    // the gradient: the value part of the dual passes below, or an f64 pass when there are none
    if gx.is_some() && first_dir >= n {
        let [gq, gqd, gqdd] = &mut a.gf;
        model.rnea_adjoint(&mut a.ws, &z[..n], &a.qd, &a.qdd, lambda, gq, gqd, gqdd)?;
    }
    for i in 0..n {
        hx[(n + i) * nx + n + i] += lambda[i] * drive_terms(model, i, a.qd[i]).0.v2;
    }
    for i in 0..n {
        a.x[0][i] = Dual64::from(z[i]);
        a.x[1][i] = Dual64::from(a.qd[i]);
        a.x[2][i] = Dual64::from(a.qdd[i]);
        a.lambda[i] = Dual64::from(lambda[i]);
    }
    // Columns of the q directions: (q, q) averaged with the mirror pass, (q̇, q) and (q̈, q)
    // with their mirrors directly; none for a cyclic first joint (its column is zero).
    for dir in first_dir..n {
        a.x[0][dir].eps = 1.0;
        let [gq, gqd, gqdd] = &mut a.g;
        model.rnea_adjoint(
            &mut a.wsd, &a.x[0], &a.x[1], &a.x[2], &a.lambda, gq, gqd, gqdd,
        )?;
        a.x[0][dir].eps = 0.0;
        if dir == first_dir {
            for blk in 0..3 {
                for b in 0..n {
                    a.gf[blk][b] = a.g[blk][b].re;
                }
            }
        }
        for b in 0..n {
            let v = a.g[0][b].eps;
            let w = if b == dir { 1.0 } else { 0.5 };
            hx[b * nx + dir] += w * v;
            if b != dir {
                hx[dir * nx + b] += w * v;
            }
        }
        for blk in 1..3 {
            for b in 0..n {
                let v = a.g[blk][b].eps;
                hx[(blk * n + b) * nx + dir] += v;
                hx[dir * nx + blk * n + b] += v;
            }
        }
        // D_{b,dir} = Σ_i λ_i ∂M_ib/∂q_dir, the (q̈, q) column
        for b in 0..n {
            a.dm[b * n + dir] = a.g[2][b].eps;
        }
    }
    // The (q̇, q̇) block of the rigid bodies, by the Christoffel form of the velocity terms
    // (C(q, q̇) q̇ = Σ Γ_ijk q̇_j q̇_k, Γ_ijk = ½ (∂_k M_ij + ∂_j M_ik − ∂_i M_jk)):
    // A_jk = Σ_i λ_i (∂_k M_ij + ∂_j M_ik − ∂_i M_jk) = D_jk + D_kj − E_jk, with D from the
    // passes above and E_jk = Σ_i λ_i ∂_i M_jk the derivative of M along λ (one dual CRBA).
    for i in 0..n {
        a.x[0][i].eps = lambda[i];
    }
    let mass = model.mass_matrix(&mut a.wsd, &a.x[0])?;
    for j in 0..n {
        for k in 0..n {
            hx[(n + j) * nx + n + k] += a.dm[j * n + k] + a.dm[k * n + j] - mass[(j, k)].eps;
        }
    }
    for i in 0..n {
        a.x[0][i].eps = 0.0;
    }
    if let Some(gx) = gx {
        let [gq, gqd, gqdd] = &a.gf;
        for i in 0..n {
            let (f, reflected) = drive_terms(model, i, a.qd[i]);
            gx[i] += gq[i];
            gx[n + i] += gqd[i] + lambda[i] * f.v1;
            gx[2 * n + i] += gqdd[i] + lambda[i] * reflected;
        }
    }
    Ok(())
}

impl<const N: usize, const NZ: usize> PointDerivatives for Evaluator<N, NZ> {
    fn values(
        &self,
        model: &DynamicModel,
        z: &[f64],
        tau: f64,
        p: &[f64],
        terms: &[PointTerm],
        out: &mut [f64],
    ) -> Result<()> {
        let mut guard = self.f64s.borrow_mut();
        let (ctx, _) = &mut *guard;
        eval_terms(model, ctx, z, tau, p, terms, out)
    }

    fn jacobian(
        &self,
        model: &DynamicModel,
        z: &[f64],
        tau: f64,
        p: &[f64],
        terms: &[PointTerm],
        jac: &mut [f64],
    ) -> Result<()> {
        let m = total_outputs(terms, model.dof());
        if terms.iter().any(PointTerm::uses_velocity_kinematics) {
            // Tip velocities J(q) q̇ (terminal sites only): one first-order dual pass.
            return self
                .first_order_outputs(model, z, tau, p, terms, |out| jacobian_rows(out, jac));
        }
        let mut guard = self.second.borrow_mut();
        let s = &mut *guard;
        structured_jacobian(
            model,
            z,
            tau,
            terms,
            &mut s.adjoint,
            &mut s.tip.0,
            &mut jac[..m * NZ],
        )
    }

    /// `Σ w_o ∇_z out_o` in the physical variables `x = (q, q̇, q̈)` by the structure of the
    /// terms (as in [`Evaluator::hessian`]: torques by one adjoint RNEA with the weights as
    /// `λ`, tip positions by the Jacobian's rows), then by the chain rule to `z`; with tip
    /// velocities (terminal sites only) the weighted rows of the dual-number Jacobian.
    fn weighted_gradient(
        &self,
        model: &DynamicModel,
        z: &[f64],
        tau: f64,
        p: &[f64],
        terms: &[PointTerm],
        weights: &[f64],
        grad: &mut [f64],
    ) -> Result<()> {
        let n = N;
        grad[..NZ].fill(0.0);
        if terms.iter().any(PointTerm::uses_velocity_kinematics) {
            return self.first_order_outputs(model, z, tau, p, terms, |out| {
                for (o, &w) in out.iter().zip(weights) {
                    if let (Some(d), true) = (&o.eps.0, w != 0.0) {
                        for (g, &x) in grad.iter_mut().zip(d.iter()) {
                            *g += w * x;
                        }
                    }
                }
            });
        }
        let mut guard = self.second.borrow_mut();
        let s = &mut *guard;
        let inv_t = 1.0 / z[3 * n];
        let mut dt = 0.0;
        let (any_tip, any_torque, _) =
            linear_weights(model, terms, weights, &mut s.gx, &mut s.lambda);
        if any_tip {
            // r(q) − target(T): the Jacobian's linear rows, the target's term in T
            let kin = &mut s.tip.0;
            model.kinematics().forward_kinematics(kin, &z[..n])?;
            let jac = kin.jacobian();
            let mut o = 0;
            for term in terms {
                if let PointTerm::TipPosition { axis, velocity, .. } = term {
                    for a in 0..n {
                        s.gx[a] += weights[o] * jac[(3 + axis, a)];
                    }
                    dt -= weights[o] * tau * velocity;
                }
                o += term.num_outputs(n);
            }
        }
        if any_torque {
            let a = &mut s.adjoint;
            a.set_rates(z);
            let [gq, gqd, gqdd] = &mut a.gf;
            model.rnea_adjoint(&mut a.ws, &z[..n], &a.qd, &a.qdd, &s.lambda, gq, gqd, gqdd)?;
            for i in 0..n {
                let (f, reflected) = drive_terms(model, i, a.qd[i]);
                s.gx[i] += gq[i];
                s.gx[n + i] += gqd[i] + s.lambda[i] * f.v1;
                s.gx[2 * n + i] += gqdd[i] + s.lambda[i] * reflected;
            }
        }
        // chain rule: q̇ = q'/T, q̈ = q''/T²
        let inv_t2 = inv_t * inv_t;
        for i in 0..n {
            let (qd, qdd) = (z[n + i] * inv_t, z[2 * n + i] * inv_t2);
            grad[i] = s.gx[i];
            grad[n + i] = s.gx[n + i] * inv_t;
            grad[2 * n + i] = s.gx[2 * n + i] * inv_t2;
            dt -= (s.gx[n + i] * qd + 2.0 * s.gx[2 * n + i] * qdd) * inv_t;
        }
        grad[3 * n] = dt;
        Ok(())
    }

    /// The Hessian of `L = Σ w_o out_o` by the structure of the terms, in the physical
    /// variables `x = (q, q̇, q̈)`, then by the chain rule of `q̇ = q'/T`, `q̈ = q''/T²` to `z`:
    ///
    /// * joint positions, velocities, accelerations are linear in `x` (gradient only);
    /// * tip positions depend on `q` only (`Dual2SVec64<n>`; the target term is linear in `T`);
    /// * torques `τ = M(q) q̈ + h(q, q̇)` by [`torque_hessian`] (forward over reverse along
    ///   each `q` direction, the `(q̇, q̇)` block from the Christoffel form);
    /// * tip velocities `J(q) q̇` are linear in `q̇`: the weighted Jacobian columns `c_i(q)` on
    ///   one `Dual2SVec64<n>` pass over `q` give every block (`(q̇, q̇)` is zero).
    fn hessian(
        &self,
        model: &DynamicModel,
        z: &[f64],
        _tau: f64,
        _p: &[f64],
        terms: &[PointTerm],
        weights: &[f64],
        hess: &mut [f64],
    ) -> Result<()> {
        let n = N;
        let nx = 3 * n;
        let mut guard = self.second.borrow_mut();
        let s = &mut *guard;
        s.hx.fill(0.0);
        let t_dur = z[3 * n];
        let inv_t = 1.0 / t_dur;
        let inv_t2 = inv_t * inv_t;
        let (any_tip, any_torque, any_tipvel) =
            linear_weights(model, terms, weights, &mut s.gx, &mut s.lambda);
        // Tip positions: functions of q, with the Jacobian's linear rows as gradient and the
        // analytic kinematic Hessian (the moving target's term is linear in T).
        if any_tip {
            let (kin, hq) = &mut s.tip;
            model.kinematics().forward_kinematics(kin, &z[..n])?;
            let mut wv = nalgebra::Vector3::zeros();
            let mut o = 0;
            for term in terms {
                if let PointTerm::TipPosition { axis, .. } = term {
                    wv[*axis] += weights[o];
                }
                o += term.num_outputs(n);
            }
            kin.tip_position_hessian(&wv, hq)?;
            let jac = kin.jacobian();
            for a in 0..n {
                s.gx[a] += wv.x * jac[(3, a)] + wv.y * jac[(4, a)] + wv.z * jac[(5, a)];
                for b in 0..n {
                    s.hx[a * nx + b] += hq[a * n + b];
                }
            }
        }
        if any_torque {
            torque_hessian(
                model,
                z,
                &s.lambda,
                &mut s.adjoint,
                Some(&mut s.gx),
                &mut s.hx,
            )?;
        }
        // Tip velocities J(q) q̇ (terminal sites only): with `c_i(q) = Σ_o w_o J_{r_o i}(q)`
        // (one `Dual2SVec64<n>` pass over q) the weighted sum is `Σ_i c_i q̇_i`, linear in q̇:
        // gradient `(Σ_i q̇_i ∇c_i, c)`, Hessian blocks `Σ_i q̇_i ∇²c_i` (q, q), `∇c_i`
        // (q, q̇_i), none (q̇, q̇).
        if any_tipvel {
            let ctx = &mut s.over_q;
            for i in 0..n {
                ctx.q[i] = Dual2SVec64::from_re(z[i]).derivative(i);
            }
            model
                .kinematics()
                .forward_kinematics(&mut ctx.kin, &ctx.q)?;
            let mut row_weights = [0.0; 6];
            let mut o = 0;
            for term in terms {
                match term {
                    PointTerm::TipVelocity { axis } => row_weights[3 + axis] += weights[o],
                    PointTerm::TipAngularVelocity { axis } => row_weights[*axis] += weights[o],
                    _ => {}
                }
                o += term.num_outputs(n);
            }
            let jac = ctx.kin.jacobian();
            for i in 0..n {
                let mut c = Dual2SVec64::<N>::from_re(0.0);
                for (row, &wr) in row_weights.iter().enumerate() {
                    if wr != 0.0 {
                        c += jac[(row, i)] * wr;
                    }
                }
                let qd = z[n + i] * inv_t;
                s.gx[n + i] += c.re;
                if let Some(g) = &c.v1.0 {
                    for a in 0..n {
                        s.gx[a] += qd * g[a];
                        s.hx[a * nx + n + i] += g[a];
                        s.hx[(n + i) * nx + a] += g[a];
                    }
                }
                if let Some(h) = &c.v2.0 {
                    for a in 0..n {
                        for b in 0..n {
                            s.hx[a * nx + b] += qd * h[(a, b)];
                        }
                    }
                }
            }
        }
        // Chain rule to z = (q, q', q'', T): x = φ(z) with scale s_a = ∂x_a/∂z_a and
        // c_a = ∂x_a/∂T; H_z = Jφᵀ H_x Jφ + Σ_a (∂L/∂x_a) ∇²φ_a.
        let scale = |a: usize| {
            if a < n {
                1.0
            } else if a < 2 * n {
                inv_t
            } else {
                inv_t2
            }
        };
        let xv = |a: usize| {
            if a < n {
                0.0
            } else if a < 2 * n {
                z[a] * inv_t
            } else {
                z[a] * inv_t2
            }
        };
        let cvec = |a: usize| {
            if a < n {
                0.0
            } else if a < 2 * n {
                -xv(a) * inv_t
            } else {
                -2.0 * xv(a) * inv_t
            }
        };
        let mut htt = 0.0;
        for a in 0..nx {
            let (sa, ca) = (scale(a), cvec(a));
            let row = &s.hx[a * nx..(a + 1) * nx];
            let mut hc = 0.0;
            for b in 0..nx {
                hess[a * NZ + b] = sa * scale(b) * row[b];
                hc += row[b] * cvec(b);
            }
            let extra = if a < n {
                0.0
            } else if a < 2 * n {
                -s.gx[a] * inv_t2
            } else {
                -2.0 * s.gx[a] * inv_t2 * inv_t
            };
            let hat = sa * hc + extra;
            hess[a * NZ + nx] = hat;
            hess[nx * NZ + a] = hat;
            htt += ca * hc;
            if a >= 2 * n {
                htt += 6.0 * s.gx[a] * xv(a) * inv_t2;
            } else if a >= n {
                htt += 2.0 * s.gx[a] * xv(a) * inv_t2;
            }
        }
        hess[nx * NZ + nx] = htt;
        Ok(())
    }
}

/// A derivative evaluator for `model` (dimension `3n + 1` chosen at run time).
pub(crate) fn evaluator(
    model: &DynamicModel,
    max_outputs: usize,
) -> Result<Box<dyn PointDerivatives>> {
    let n = model.dof();
    let m = max_outputs.max(1);
    Ok(match n {
        1 => Box::new(Evaluator::<1, 4>::new(model, m)),
        2 => Box::new(Evaluator::<2, 7>::new(model, m)),
        3 => Box::new(Evaluator::<3, 10>::new(model, m)),
        4 => Box::new(Evaluator::<4, 13>::new(model, m)),
        5 => Box::new(Evaluator::<5, 16>::new(model, m)),
        6 => Box::new(Evaluator::<6, 19>::new(model, m)),
        7 => Box::new(Evaluator::<7, 22>::new(model, m)),
        8 => Box::new(Evaluator::<8, 25>::new(model, m)),
        _ => {
            return Err(OcpError::UnsupportedDof {
                dof: n,
                max: MAX_DOF,
            });
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scara() -> DynamicModel {
        crate::scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots")).unwrap()
    }

    fn all_terms() -> Vec<PointTerm> {
        vec![
            PointTerm::JointPosition,
            PointTerm::JointVelocity,
            PointTerm::JointAcceleration,
            PointTerm::JointTorque,
            PointTerm::MotorTorque,
            PointTerm::TipPosition {
                axis: 0,
                parameter: Some(0),
                velocity: 0.0,
            },
            PointTerm::TipPosition {
                axis: 1,
                parameter: None,
                velocity: 0.2,
            },
            PointTerm::TipPosition {
                axis: 2,
                parameter: None,
                velocity: 0.0,
            },
            PointTerm::TipVelocity { axis: 0 },
            PointTerm::TipVelocity { axis: 2 },
            PointTerm::TipAngularVelocity { axis: 2 },
        ]
    }

    /// The structured Hessian equals one `Dual2SVec64<3n+1>` pass and central differences of
    /// the (independent, first-order) Jacobian, for every term alone and all together, on the
    /// SCARA4 (with its drives; R-R-P-R) and the UR5e (6R, default drives).
    #[test]
    fn structured_hessian_matches_full_duals_and_finite_differences() {
        check_structured::<4, 13>(&scara());
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/ur5e.urdf");
        let ur5e = DynamicModel::from_urdf_file(path, "world", "tool0").unwrap();
        check_structured::<6, 19>(&ur5e);
    }

    /// The same on arms whose first joint is not cyclic (horizontal, prismatic, or without
    /// gravity: cyclic again), or alone (n = 1: with a vertical axis no dual pass at all).
    #[test]
    fn structured_hessian_on_other_first_joints() {
        use bahn_dynamics::RigidInertia;
        use bahn_kinematics::ChainBuilder;
        use nalgebra::{Isometry3, Matrix3, Vector3};
        let arm = |prismatic: bool, axis: Vector3<f64>, two: bool| {
            let b = ChainBuilder::new("base");
            let b = if prismatic {
                b.prismatic("j1", Isometry3::identity(), axis)
            } else {
                b.revolute("j1", Isometry3::identity(), axis)
            };
            let b = if two {
                b.revolute("j2", Isometry3::translation(0.4, 0.0, 0.0), Vector3::y())
            } else {
                b
            };
            let link = RigidInertia::new(
                1.0,
                Vector3::new(0.2, 0.05, 0.0),
                Matrix3::from_diagonal_element(0.01),
            )
            .unwrap();
            let links = if two { vec![link, link] } else { vec![link] };
            DynamicModel::with_inertias(b.build().unwrap(), &links).unwrap()
        };
        check_structured::<1, 4>(&arm(false, Vector3::z(), false));
        check_structured::<1, 4>(&arm(false, Vector3::y(), false));
        check_structured::<2, 7>(&arm(false, Vector3::y(), true));
        check_structured::<2, 7>(&arm(true, Vector3::x(), true));
        let mut weightless = arm(false, Vector3::y(), true);
        weightless.set_gravity(Vector3::zeros()).unwrap();
        assert!(first_joint_cyclic(&weightless));
        check_structured::<2, 7>(&weightless);
    }

    fn check_structured<const N: usize, const NZ: usize>(model: &DynamicModel) {
        let model = model.clone();
        let terms = all_terms();
        let m = total_outputs(&terms, N);
        let ev = Evaluator::<N, NZ>::new(&model, m);
        let z: Vec<f64> = (0..NZ)
            .map(|k| 0.3 * ((k as f64) * 1.3).sin() + if k == NZ - 1 { 0.9 } else { 0.1 })
            .collect();
        let p = [0.8, -0.25];
        let tau = 0.37;
        let mut cases: Vec<Vec<PointTerm>> = terms.iter().map(|t| vec![t.clone()]).collect();
        cases.push(terms.clone());
        // All terms but the tip velocities: the structured Jacobian over several terms.
        cases.push(
            terms
                .iter()
                .filter(|t| !t.uses_velocity_kinematics())
                .cloned()
                .collect(),
        );
        for case in &cases {
            let mc = total_outputs(case, N);
            let w: Vec<f64> = (0..mc).map(|k| ((k as f64) * 0.71 + 0.2).cos()).collect();
            let (mut h, mut href) = (vec![0.0; NZ * NZ], vec![0.0; NZ * NZ]);
            ev.hessian(&model, &z, tau, &p, case, &w, &mut h).unwrap();
            ev.hessian_full(&model, &z, tau, &p, case, &w, &mut href)
                .unwrap();
            let scale = href.iter().fold(1.0f64, |a, b| a.max(b.abs()));
            for k in 0..NZ * NZ {
                assert!(
                    (h[k] - href[k]).abs() < 1e-10 * scale,
                    "{case:?} entry {k}: {} vs {}",
                    h[k],
                    href[k]
                );
                assert_eq!(h[k], h[(k % NZ) * NZ + k / NZ], "symmetry");
            }
            // The structured Jacobian against one first-order dual pass through all terms.
            let mut jac = vec![0.0; mc * NZ];
            ev.jacobian(&model, &z, tau, &p, case, &mut jac).unwrap();
            let jref = {
                let mut guard = ev.first.borrow_mut();
                let (ctx, out) = &mut *guard;
                let zd: [DualSVec64<NZ>; NZ] = seed1(&z);
                eval_terms(&model, ctx, &zd, tau, &p, case, &mut out[..mc]).unwrap();
                let mut j = vec![0.0; mc * NZ];
                jacobian_rows(&out[..mc], &mut j);
                j
            };
            for k in 0..mc * NZ {
                assert!(
                    (jac[k] - jref[k]).abs() < 1e-11 * (1.0 + jref[k].abs()),
                    "{case:?} Jacobian entry {k}: {} vs {}",
                    jac[k],
                    jref[k]
                );
            }
            // Central differences of ∇(wᵀ out) from the Jacobian.
            let grad = |zz: &[f64]| {
                let mut jac = vec![0.0; mc * NZ];
                ev.jacobian(&model, zz, tau, &p, case, &mut jac).unwrap();
                (0..NZ)
                    .map(|c| (0..mc).map(|r| w[r] * jac[r * NZ + c]).sum::<f64>())
                    .collect::<Vec<f64>>()
            };
            let step = 1e-6;
            for c in 0..NZ {
                let (mut zp, mut zm) = (z.clone(), z.clone());
                zp[c] += step;
                zm[c] -= step;
                let (gp, gm) = (grad(&zp), grad(&zm));
                for r in 0..NZ {
                    let fd = (gp[r] - gm[r]) / (2.0 * step);
                    assert!(
                        (fd - h[r * NZ + c]).abs() < 1e-5 * scale,
                        "{case:?} ({r}, {c}): fd {fd} vs {}",
                        h[r * NZ + c]
                    );
                }
            }
        }
    }

    /// Zero weights give a zero Hessian (the passes are skipped).
    #[test]
    fn zero_weights_give_zero_hessian() {
        let model = scara();
        let terms = all_terms();
        let m = total_outputs(&terms, 4);
        let ev = Evaluator::<4, 13>::new(&model, m);
        let z: Vec<f64> = (0..13).map(|k| 0.1 + 0.05 * k as f64).collect();
        let mut h = vec![1.0; 169];
        ev.hessian(
            &model,
            &z,
            0.5,
            &[0.8, -0.25],
            &terms,
            &vec![0.0; m],
            &mut h,
        )
        .unwrap();
        assert!(h.iter().all(|&x| x == 0.0));
    }
}
