//! Functions of the robot's state at one instant — the rows a transcription imposes at check
//! points and at the boundaries — and their exact derivatives.
//!
//! A [`PointTerm`] is evaluated on the *spline point* `z = (q, q', q'', T)`, the joint
//! positions and their first two derivatives with respect to normalized time `τ = t/T`, and
//! the duration `T`; the physical rates are `q̇ = q'/T` and `q̈ = q''/T²`. Because a B-spline
//! makes `z` linear in the control points (and `T` is a variable itself), exact derivatives with
//! respect to the decision variables follow from the derivatives with respect to `z` by a
//! linear chain rule. Those are computed with num-dual on the generic kinematics and dynamics
//! of the lower crates: first order with `DualSVec64<NZ>`, the Hessian of a weighted sum of
//! outputs with `Dual2SVec64<NZ>`, `NZ = 3n + 1`.

use std::cell::RefCell;

use bahn_dynamics::{DynamicModel, FrictionMode};
use nalgebra::RealField;
use num_dual::{Dual2SVec64, DualSVec64};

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

struct Evaluator<const NZ: usize> {
    f64s: RefCell<(Context<f64>, Vec<f64>)>,
    first: RefCell<(Context<DualSVec64<NZ>>, Vec<DualSVec64<NZ>>)>,
    second: RefCell<(Context<Dual2SVec64<NZ>>, Vec<Dual2SVec64<NZ>>)>,
}

impl<const NZ: usize> Evaluator<NZ> {
    fn new(model: &DynamicModel, max_outputs: usize) -> Self {
        Self {
            f64s: RefCell::new((Context::new(model), vec![0.0; max_outputs])),
            first: RefCell::new((
                Context::new(model),
                vec![DualSVec64::from_re(0.0); max_outputs],
            )),
            second: RefCell::new((
                Context::new(model),
                vec![Dual2SVec64::from_re(0.0); max_outputs],
            )),
        }
    }
}

fn total_outputs(terms: &[PointTerm], n: usize) -> usize {
    terms.iter().map(|t| t.num_outputs(n)).sum()
}

impl<const NZ: usize> PointDerivatives for Evaluator<NZ> {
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
        let mut guard = self.first.borrow_mut();
        let (ctx, out) = &mut *guard;
        let zd: [DualSVec64<NZ>; NZ] =
            core::array::from_fn(|i| DualSVec64::from_re(z[i]).derivative(i));
        eval_terms(model, ctx, &zd, tau, p, terms, &mut out[..m])?;
        for (r, o) in out[..m].iter().enumerate() {
            let row = &mut jac[r * NZ..(r + 1) * NZ];
            match &o.eps.0 {
                Some(v) => row.copy_from_slice(v.as_slice()),
                None => row.fill(0.0),
            }
        }
        Ok(())
    }

    fn hessian(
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
        let mut guard = self.second.borrow_mut();
        let (ctx, out) = &mut *guard;
        let zd: [Dual2SVec64<NZ>; NZ] =
            core::array::from_fn(|i| Dual2SVec64::from_re(z[i]).derivative(i));
        eval_terms(model, ctx, &zd, tau, p, terms, &mut out[..m])?;
        let mut acc = Dual2SVec64::<NZ>::from_re(0.0);
        for (o, &w) in out[..m].iter().zip(weights) {
            if w != 0.0 {
                acc += *o * w;
            }
        }
        match &acc.v2.0 {
            Some(h) => {
                for r in 0..NZ {
                    for c in 0..NZ {
                        hess[r * NZ + c] = h[(r, c)];
                    }
                }
            }
            None => hess[..NZ * NZ].fill(0.0),
        }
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
        1 => Box::new(Evaluator::<4>::new(model, m)),
        2 => Box::new(Evaluator::<7>::new(model, m)),
        3 => Box::new(Evaluator::<10>::new(model, m)),
        4 => Box::new(Evaluator::<13>::new(model, m)),
        5 => Box::new(Evaluator::<16>::new(model, m)),
        6 => Box::new(Evaluator::<19>::new(model, m)),
        7 => Box::new(Evaluator::<22>::new(model, m)),
        8 => Box::new(Evaluator::<25>::new(model, m)),
        _ => {
            return Err(OcpError::UnsupportedDof {
                dof: n,
                max: MAX_DOF,
            });
        }
    })
}
