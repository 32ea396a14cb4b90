//! Task selection: which components of the end-effector motion a task prescribes, with the
//! matching task Jacobian rows and task errors.

use nalgebra::{DMatrix, DVector, Matrix6xX, RealField, Vector3, Vector6};

use crate::error::{KinematicsError, Result};
use crate::kinematics::Pose;
use crate::orientation::orientation_error;

/// A task: the end-effector quantities to be prescribed.
///
/// Task vectors are ordered as listed per variant. The twist order is `(ω, v)` (3.2.3).
///
/// ```
/// use bahn_kinematics::Task;
/// assert_eq!(Task::Pose.dim(), 6);
/// assert_eq!(Task::PositionAxis { tool_axis: nalgebra::Vector3::z() }.dim(), 5);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Task {
    /// Full pose: `(ω, v)`, 6 rows.
    Pose,
    /// Position only: `v`, 3 rows.
    Position,
    /// Planar position: `(v_x, v_y)`, 2 rows.
    PlanarPosition,
    /// Planar pose: `(v_x, v_y, ω_z)`, 3 rows.
    PlanarPose,
    /// Position and tool-axis direction (free rotation about the tool axis): the two angular
    /// components perpendicular to the tool axis, then `v`; 5 rows. `tool_axis` is given in the
    /// tip frame (e.g. `z`).
    PositionAxis {
        /// Tool axis in tip-frame coordinates.
        tool_axis: Vector3<f64>,
    },
}

/// Rows of the twist used by the simple tasks.
fn rows(task: &Task) -> &'static [usize] {
    match task {
        Task::Pose => &[0, 1, 2, 3, 4, 5],
        Task::Position => &[3, 4, 5],
        Task::PlanarPosition => &[3, 4],
        Task::PlanarPose => &[3, 4, 2],
        Task::PositionAxis { .. } => &[],
    }
}

/// Two unit vectors completing `a` to an orthonormal basis.
fn perpendicular_pair(a: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = a.normalize();
    let t = if a.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let b1 = a.cross(&t).normalize();
    let b2 = a.cross(&b1);
    (b1, b2)
}

impl Task {
    /// Number of task coordinates m.
    ///
    /// ```
    /// assert_eq!(bahn_kinematics::Task::PlanarPose.dim(), 3);
    /// ```
    pub fn dim(&self) -> usize {
        match self {
            Task::PositionAxis { .. } => 5,
            t => rows(t).len(),
        }
    }

    /// True for the tasks that prescribe (part of) the orientation: [`Task::Pose`],
    /// [`Task::PlanarPose`] and [`Task::PositionAxis`].
    ///
    /// ```
    /// use bahn_kinematics::Task;
    /// assert!(Task::Pose.uses_orientation() && !Task::Position.uses_orientation());
    /// ```
    pub fn uses_orientation(&self) -> bool {
        matches!(
            self,
            Task::Pose | Task::PlanarPose | Task::PositionAxis { .. }
        )
    }

    /// Validates the task (a non-zero, finite tool axis). The other methods of `Task` do not
    /// check: with an invalid tool axis their results are NaN. The model's algorithms that
    /// take a task validate it.
    ///
    /// ```
    /// let t = bahn_kinematics::Task::PositionAxis { tool_axis: nalgebra::Vector3::zeros() };
    /// assert!(t.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<()> {
        if let Task::PositionAxis { tool_axis } = self
            && (!(tool_axis.norm() > 1e-12) || tool_axis.iter().any(|x| !x.is_finite()))
        {
            return Err(KinematicsError::InvalidArgument {
                what: "tool_axis",
                reason: format!("must be finite and non-zero, got {tool_axis:?}"),
            });
        }
        Ok(())
    }

    /// Selection matrix `S` (m × 6) with task velocity `S(pose) V`; for
    /// [`Task::PositionAxis`] its angular rows are the two directions perpendicular to the
    /// current tool axis.
    ///
    /// ```
    /// use bahn_kinematics::{Pose, Task};
    /// let s = Task::PlanarPosition.selection(&Pose::<f64>::identity());
    /// assert_eq!(s[(0, 3)], 1.0);
    /// ```
    pub fn selection<T: RealField + Copy>(&self, pose: &Pose<T>) -> DMatrix<T> {
        let m = self.dim();
        let mut s = DMatrix::zeros(m, 6);
        match self {
            Task::PositionAxis { tool_axis } => {
                let (u1, u2) = perpendicular_pair(tool_axis);
                let b1 = pose.rotation * u1.cast::<T>();
                let b2 = pose.rotation * u2.cast::<T>();
                for k in 0..3 {
                    s[(0, k)] = b1[k];
                    s[(1, k)] = b2[k];
                    s[(2 + k, 3 + k)] = T::one();
                }
            }
            t => {
                for (r, &col) in rows(t).iter().enumerate() {
                    s[(r, col)] = T::one();
                }
            }
        }
        s
    }

    /// Task Jacobian `S J` (m × n).
    ///
    /// ```
    /// use bahn_kinematics::{ChainBuilder, Task, Workspace};
    /// let m = ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = Workspace::<f64>::new(&m);
    /// m.forward_kinematics(&mut ws, &[0.0]).unwrap();
    /// let jt = Task::PlanarPosition.jacobian(&ws.tip_pose(), ws.jacobian());
    /// assert!((jt[(1, 0)] - 1.0).abs() < 1e-15);
    /// ```
    pub fn jacobian<T: RealField + Copy>(&self, pose: &Pose<T>, jac: &Matrix6xX<T>) -> DMatrix<T> {
        let n = jac.ncols();
        match self {
            Task::PositionAxis { .. } => self.selection(pose) * jac,
            t => {
                let r = rows(t);
                DMatrix::from_fn(r.len(), n, |i, j| jac[(r[i], j)])
            }
        }
    }

    /// Task components of a twist (or twist derivative) `V = (ω, v)`.
    ///
    /// ```
    /// use bahn_kinematics::{Pose, Task};
    /// let v = nalgebra::Vector6::new(0.0, 0.0, 3.0, 1.0, 2.0, 0.0);
    /// let t = Task::PlanarPose.project(&Pose::<f64>::identity(), &v);
    /// assert_eq!(t.as_slice(), &[1.0, 2.0, 3.0]);
    /// ```
    pub fn project<T: RealField + Copy>(&self, pose: &Pose<T>, twist: &Vector6<T>) -> DVector<T> {
        match self {
            Task::PositionAxis { .. } => self.selection(pose) * twist,
            t => {
                let r = rows(t);
                DVector::from_fn(r.len(), |i, _| twist[r[i]])
            }
        }
    }

    /// Task error from the actual to the desired pose (zero when the task is fulfilled):
    /// position difference; orientation error (3.5.6) for [`Task::Pose`]; wrapped angle
    /// difference about z for [`Task::PlanarPose`]; for [`Task::PositionAxis`] the rotation
    /// `a × a_d` bringing the actual tool axis to the desired one, in the two perpendicular
    /// directions.
    ///
    /// ```
    /// use bahn_kinematics::{Pose, Task};
    /// let mut d = Pose::<f64>::identity();
    /// d.position.x = 0.5;
    /// let e = Task::Position.error(&Pose::identity(), &d);
    /// assert_eq!(e.as_slice(), &[0.5, 0.0, 0.0]);
    /// ```
    pub fn error<T: RealField + Copy>(&self, actual: &Pose<T>, desired: &Pose<T>) -> DVector<T> {
        let dp = desired.position - actual.position;
        match self {
            Task::Pose => {
                let er = orientation_error(&actual.rotation, &desired.rotation);
                DVector::from_vec(vec![er.x, er.y, er.z, dp.x, dp.y, dp.z])
            }
            Task::Position => DVector::from_vec(vec![dp.x, dp.y, dp.z]),
            Task::PlanarPosition => DVector::from_vec(vec![dp.x, dp.y]),
            Task::PlanarPose => {
                let phi = actual.rotation[(1, 0)].atan2(actual.rotation[(0, 0)]);
                let phid = desired.rotation[(1, 0)].atan2(desired.rotation[(0, 0)]);
                DVector::from_vec(vec![dp.x, dp.y, wrap_angle(phid - phi)])
            }
            Task::PositionAxis { tool_axis } => {
                let a_l = tool_axis.normalize().cast::<T>();
                let a = actual.rotation * a_l;
                let ad = desired.rotation * a_l;
                let e = a.cross(&ad);
                let s = self.selection(actual);
                DVector::from_vec(vec![
                    s[(0, 0)] * e.x + s[(0, 1)] * e.y + s[(0, 2)] * e.z,
                    s[(1, 0)] * e.x + s[(1, 1)] * e.y + s[(1, 2)] * e.z,
                    dp.x,
                    dp.y,
                    dp.z,
                ])
            }
        }
    }
}

/// Wraps an angle to (−π, π].
///
/// ```
/// assert!((bahn_kinematics::wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
/// ```
pub fn wrap_angle<T: RealField + Copy>(a: T) -> T {
    let two_pi = T::two_pi();
    let mut x = a % two_pi;
    if x > T::pi() {
        x -= two_pi;
    } else if x <= -T::pi() {
        x += two_pi;
    }
    x
}
