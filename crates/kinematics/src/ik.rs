//! Position-level inverse kinematics: closed form for the planar 3R arm and the iterative
//! Newton / damped-least-squares scheme (thesis Algorithm 3) with joint limits and multiple
//! starts.

use nalgebra::{DMatrix, DVector};

use crate::analysis::SplitMix;
use crate::error::{KinematicsError, Result};
use crate::kinematics::{Pose, Workspace};
use crate::linalg::{check_finite_slice, spd_solve};
use crate::model::KinematicModel;
use crate::task::Task;

/// Closed-form IK of the planar 3R arm (link lengths `l`, joint axes along z, EE at the tip of
/// link 3) for EE position `(x, y)` and angle `phi`: both elbow branches
/// (`β = ±arccos((l1² + l² − l2²) / (2 l1 l))`), `[elbow-up, elbow-down]`.
///
/// ```
/// let sols = bahn_kinematics::planar_3r_ik([1.0, 1.0, 0.5], 1.2, 0.8, 0.3).unwrap();
/// for q in sols {
///     let (t1, t2, t3) = (q[0], q[0] + q[1], q[0] + q[1] + q[2]);
///     let x = t1.cos() + t2.cos() + 0.5 * t3.cos();
///     assert!((x - 1.2).abs() < 1e-12 && (t3 - 0.3).abs() < 1e-12);
/// }
/// ```
pub fn planar_3r_ik(l: [f64; 3], x: f64, y: f64, phi: f64) -> Result<[[f64; 3]; 2]> {
    if l.iter().any(|v| !(v.is_finite() && *v > 0.0)) || ![x, y, phi].iter().all(|v| v.is_finite())
    {
        return Err(KinematicsError::InvalidArgument {
            what: "planar_3r_ik",
            reason: format!(
                "lengths must be positive and finite, pose finite: l = {l:?}, pose = ({x}, {y}, {phi})"
            ),
        });
    }
    let xg = x - l[2] * phi.cos();
    let yg = y - l[2] * phi.sin();
    let d2 = xg * xg + yg * yg;
    let d = d2.sqrt();
    let cb = (l[0] * l[0] + d2 - l[1] * l[1]) / (2.0 * l[0] * d);
    if !(cb.abs() <= 1.0) || d == 0.0 {
        return Err(KinematicsError::Unreachable {
            reason: format!(
                "wrist point ({xg:.6}, {yg:.6}) at distance {d:.6} outside [|l1 − l2|, l1 + l2] = [{}, {}]",
                (l[0] - l[1]).abs(),
                l[0] + l[1]
            ),
        });
    }
    let alpha = yg.atan2(xg);
    let beta = cb.acos();
    let mut out = [[0.0; 3]; 2];
    for (k, s) in [1.0, -1.0].iter().enumerate() {
        let q1 = alpha + s * beta;
        let q2 = (yg - l[0] * q1.sin()).atan2(xg - l[0] * q1.cos()) - q1;
        let q2 = crate::task::wrap_angle(q2);
        let q3 = crate::task::wrap_angle(phi - q1 - q2);
        out[k] = [q1, q2, q3];
    }
    Ok(out)
}

/// Settings of the iterative IK.
///
/// ```
/// let s = bahn_kinematics::IkSettings::default();
/// assert!(s.tolerance > 0.0 && s.max_starts >= 1);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct IkSettings {
    /// Iterations per start.
    pub max_iterations: usize,
    /// Convergence: ‖task residual‖∞ below this (see [`IkReport::error`]).
    pub tolerance: f64,
    /// Initial Levenberg–Marquardt damping λ (adapted: ÷10 on success, ×10 on failure).
    pub damping: f64,
    /// Number of starts (the first is the given `q0`, the others random within the limits).
    pub max_starts: usize,
    /// Largest joint step per iteration (∞-norm).
    pub max_step: f64,
    /// Seed of the random restarts.
    pub seed: u64,
}

impl Default for IkSettings {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            tolerance: 1e-10,
            damping: 1e-3,
            max_starts: 50,
            max_step: 0.5,
            seed: 1,
        }
    }
}

/// Outcome of the iterative IK (a solve that ran; hard errors are `Err`).
///
/// ```
/// use bahn_kinematics::{ChainBuilder, IkSettings, Task};
/// let m = ChainBuilder::new("2r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0)
///     .revolute_dh("j2", 1.0, 0.0, 0.0, 0.0).build().unwrap();
/// let target = m.tip_pose(&[0.3, 0.9]).unwrap();
/// let r = m.inverse_kinematics(&Task::PlanarPosition, &target, &[0.0, 0.5], &IkSettings::default()).unwrap();
/// assert!(r.converged && r.error < 1e-10);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct IkReport {
    /// Best joint vector found.
    pub q: Vec<f64>,
    /// True if the tolerance was reached.
    pub converged: bool,
    /// Total iterations over all starts.
    pub iterations: usize,
    /// Starts used.
    pub starts: usize,
    /// Final ‖task residual‖∞: the task error with its orientation part measured by the
    /// rotation angle ϑ (`u ϑ` instead of the `u sin ϑ` of (3.5.6), which also vanishes at
    /// ϑ = π) and, for [`Task::PositionAxis`], by the angle between the tool axes.
    pub error: f64,
}

impl KinematicModel {
    /// Iterative IK (Algorithm 3): Newton steps on the task error (orientation error (3.5.6)),
    /// solved as damped least squares `Δq = Jᵀ(JJᵀ + λI)⁻¹ e` with adaptive λ, clamped to the
    /// joint limits; restarts from random configurations until converged or `max_starts`.
    /// Steps are accepted and convergence is judged on the task residual of
    /// [`IkReport::error`], so an orientation (or tool axis) turned by π, where (3.5.6)
    /// vanishes, is not taken for a solution.
    ///
    /// # Errors
    /// [`KinematicsError::DimensionMismatch`] for a wrong `q0` length;
    /// [`KinematicsError::NonFiniteInput`] for a NaN or infinite entry of `q0`;
    /// [`KinematicsError::InvalidArgument`] for an invalid task or settings, for a
    /// non-finite `desired` pose, and — for the tasks that prescribe an orientation
    /// ([`Task::Pose`], [`Task::PlanarPose`], [`Task::PositionAxis`]) — for a desired rotation
    /// that is not a rotation matrix: `‖RᵀR − I‖_F` above [`ROTATION_TOLERANCE`] or
    /// `det R < 0` (the message gives both). [`Task::Position`] and
    /// [`Task::PlanarPosition`] ignore the rotation.
    ///
    /// ```
    /// use bahn_kinematics::{ChainBuilder, IkSettings, Task};
    /// let m = ChainBuilder::new("2r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0)
    ///     .revolute_dh("j2", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut far = m.tip_pose(&[0.0, 0.0]).unwrap();
    /// far.position.x = 3.0; // out of reach
    /// let r = m.inverse_kinematics(&Task::PlanarPosition, &far, &[0.1, 0.1], &IkSettings::default()).unwrap();
    /// assert!(!r.converged);
    /// ```
    pub fn inverse_kinematics(
        &self,
        task: &Task,
        desired: &Pose<f64>,
        q0: &[f64],
        settings: &IkSettings,
    ) -> Result<IkReport> {
        self.check_len("q0", q0.len())?;
        task.validate()?;
        check_finite_slice("q0", q0)?;
        check_pose_finite(desired)?;
        if task.uses_orientation() {
            check_rotation(&desired.rotation)?;
        }
        if !(settings.tolerance > 0.0)
            || settings.max_starts == 0
            || !(settings.damping >= 0.0)
            || !(settings.max_step > 0.0)
        {
            return Err(KinematicsError::InvalidArgument {
                what: "settings",
                reason: format!(
                    "tolerance > 0, max_starts ≥ 1, damping ≥ 0 and max_step > 0 required: {settings:?}"
                ),
            });
        }
        let n = self.dof();
        let mut ws = Workspace::<f64>::new(self);
        let mut rng = SplitMix(settings.seed);
        let mut best = IkReport {
            q: q0.to_vec(),
            converged: false,
            iterations: 0,
            starts: 0,
            error: f64::INFINITY,
        };
        let mut q = q0.to_vec();
        for start in 0..settings.max_starts {
            if start > 0 {
                self.random_configuration(&mut rng, &mut q);
            }
            self.clamp(&mut q)?;
            best.starts = start + 1;
            let mut lambda = settings.damping;
            self.forward_kinematics(&mut ws, &q)?;
            let mut e = task.error(&ws.tip_pose(), desired);
            let mut res = residual(task, &ws.tip_pose(), desired, &e);
            let mut err = inf_norm(&res);
            for _ in 0..settings.max_iterations {
                if err < settings.tolerance {
                    break;
                }
                best.iterations += 1;
                let jt = task.jacobian(&ws.tip_pose(), ws.jacobian());
                let mut accepted = false;
                for _ in 0..8 {
                    let dq = match self.limited_step(&jt, &e, &q, lambda) {
                        Some(dq) => dq,
                        None => {
                            lambda = (lambda * 10.0).max(1e-6);
                            continue;
                        }
                    };
                    let scale = (settings.max_step / dq.amax()).min(1.0);
                    let mut qn: Vec<f64> = (0..n).map(|i| q[i] + scale * dq[i]).collect();
                    self.clamp(&mut qn)?;
                    self.forward_kinematics(&mut ws, &qn)?;
                    let en = task.error(&ws.tip_pose(), desired);
                    let rn = residual(task, &ws.tip_pose(), desired, &en);
                    if rn.norm() < res.norm() {
                        q = qn;
                        e = en;
                        res = rn;
                        err = inf_norm(&res);
                        lambda = (lambda * 0.1).max(1e-12);
                        accepted = true;
                        break;
                    }
                    lambda = (lambda * 10.0).max(1e-6);
                }
                if !accepted {
                    self.forward_kinematics(&mut ws, &q)?;
                    break;
                }
            }
            if err < best.error {
                best.error = err;
                best.q = q.clone();
            }
            if err < settings.tolerance {
                best.converged = true;
                break;
            }
        }
        Ok(best)
    }

    /// Damped least-squares step with an active set: joints at a limit whose step would push
    /// outward are frozen (their column removed) and the step recomputed.
    fn limited_step(
        &self,
        jt: &DMatrix<f64>,
        e: &DVector<f64>,
        q: &[f64],
        lambda: f64,
    ) -> Option<DVector<f64>> {
        let (m, n) = jt.shape();
        let mut j = jt.clone();
        let mut frozen = vec![false; n];
        for _ in 0..=n {
            let mm = &j * j.transpose() + DMatrix::identity(m, m) * lambda;
            let rhs = DMatrix::from_column_slice(m, 1, e.as_slice());
            let x = spd_solve("J Jᵀ + λI", &mm, &rhs, 0.0).ok()?;
            let dq = j.transpose() * DVector::from_column_slice(x.as_slice());
            let mut changed = false;
            for i in 0..n {
                let l = &self.joints[i].limits;
                let at_lo = q[i] <= l.lower + 1e-12 && dq[i] < 0.0;
                let at_hi = q[i] >= l.upper - 1e-12 && dq[i] > 0.0;
                if !frozen[i] && (at_lo || at_hi) {
                    frozen[i] = true;
                    j.column_mut(i).fill(0.0);
                    changed = true;
                }
            }
            if !changed {
                return Some(dq);
            }
        }
        None
    }

    /// Clamps `q` (rad or m, one entry per joint) into the position limits.
    ///
    /// # Errors
    /// `q` not of length [`KinematicModel::dof`] ([`KinematicsError::DimensionMismatch`]) or
    /// with a NaN or infinite entry ([`KinematicsError::NonFiniteInput`], naming the entry);
    /// `q` is left unchanged then.
    ///
    /// ```
    /// use bahn_kinematics::KinematicsError;
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0)
    ///     .limits(-1.0, 1.0, 1.0, 1.0).build().unwrap();
    /// let mut q = [2.0];
    /// m.clamp(&mut q)?;
    /// assert_eq!(q[0], 1.0);
    /// assert!(matches!(m.clamp(&mut [0.0, 0.0]), Err(KinematicsError::DimensionMismatch { .. })));
    /// assert_eq!(m.clamp(&mut [f64::NAN]).unwrap_err().to_string(), "q[0] = NaN is not finite");
    /// # Ok::<(), KinematicsError>(())
    /// ```
    pub fn clamp(&self, q: &mut [f64]) -> Result<()> {
        self.check_len("q", q.len())?;
        check_finite_slice("q", q)?;
        for (qi, j) in q.iter_mut().zip(&self.joints) {
            *qi = qi.clamp(j.limits.lower, j.limits.upper);
        }
        Ok(())
    }
}

/// Largest deviation `‖RᵀR − I‖_F` (Frobenius norm) from orthonormality accepted in a desired
/// rotation by [`KinematicModel::inverse_kinematics`] and
/// [`KinematicModel::spherical_wrist_ik`]; a rotation from forward kinematics deviates by
/// ~1e-15, one rounded to 7 significant digits by ~1e-7.
///
/// ```
/// assert_eq!(bahn_kinematics::ROTATION_TOLERANCE, 1e-6);
/// ```
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// `InvalidArgument` if `r` is not a rotation matrix: `‖RᵀR − I‖_F > ROTATION_TOLERANCE` or
/// `det R ≤ 0` (an orthonormal matrix with determinant −1 is a reflection). `r` must be finite.
pub(crate) fn check_rotation(r: &nalgebra::Matrix3<f64>) -> Result<()> {
    let dev = (r.transpose() * r - nalgebra::Matrix3::identity()).norm();
    let det = r.determinant();
    if dev > ROTATION_TOLERANCE || !(det > 0.0) {
        return Err(KinematicsError::InvalidArgument {
            what: "desired rotation",
            reason: format!(
                "not a rotation matrix: ‖RᵀR − I‖_F = {dev:e} (tolerance {ROTATION_TOLERANCE:e}), det R = {det}"
            ),
        });
    }
    Ok(())
}

/// `InvalidArgument` naming the first non-finite entry of a pose.
pub(crate) fn check_pose_finite(p: &Pose<f64>) -> Result<()> {
    let bad = p
        .position
        .iter()
        .map(|x| ("position", *x))
        .chain(p.rotation.iter().map(|x| ("rotation", *x)))
        .find(|(_, x)| !x.is_finite());
    match bad {
        Some((part, x)) => Err(KinematicsError::InvalidArgument {
            what: "desired pose",
            reason: format!("{part} has the non-finite entry {x}"),
        }),
        None => Ok(()),
    }
}

/// ‖x‖∞, infinite if an entry is not finite (nalgebra's `amax` skips NaN).
fn inf_norm(x: &DVector<f64>) -> f64 {
    if x.iter().all(|v| v.is_finite()) {
        x.amax()
    } else {
        f64::INFINITY
    }
}

/// The task error `e` with its orientation part rescaled from `u sin ϑ` to `u ϑ` (ϑ ∈ [0, π],
/// from the sine and the cosine, so zero only at the desired orientation): the measure of
/// progress and convergence of the iterative IK.
fn residual(
    task: &Task,
    actual: &Pose<f64>,
    desired: &Pose<f64>,
    e: &DVector<f64>,
) -> DVector<f64> {
    let (k, cos) = match task {
        Task::Pose => (
            3,
            0.5 * ((actual.rotation.transpose() * desired.rotation).trace() - 1.0),
        ),
        Task::PositionAxis { tool_axis } => {
            let a = tool_axis.normalize();
            (2, (actual.rotation * a).dot(&(desired.rotation * a)))
        }
        _ => return e.clone(),
    };
    let mut r = e.clone();
    let sin = e.rows(0, k).norm();
    let angle = sin.atan2(cos);
    if sin > 0.0 {
        r.rows_mut(0, k).scale_mut(angle / sin);
    } else {
        r[0] = angle; // ϑ = 0 or π, direction undefined
    }
    r
}
