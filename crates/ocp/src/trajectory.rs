//! A planned joint trajectory: a B-spline over normalized time with its duration, sampled in
//! physical time.

use bahn_bspline::BSpline;
use bahn_dynamics::{DynamicModel, FrictionMode};

use crate::error::{OcpError, Result};

/// Relative tolerance of the sample times of trajectories, inputs and states: a time within
/// `SAMPLE_TIME_TOLERANCE · T` outside `[0, T]` is taken as the nearer end, so that a loop
/// `t += dt` whose rounding ends a few ulps past `T` still samples the end (1e-9: about 10⁶
/// such steps of accumulated rounding); farther outside is [`OcpError::TimeOutOfRange`].
///
/// ```
/// # use bahn_bspline::{BSpline, KnotVector};
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
/// # let s = BSpline::new(KnotVector::open_uniform(1, 2)?, 4, vec![0.0; 8])?;
/// let traj = bahn_ocp::Trajectory::new(model, s, 0.3)?;
/// let t_end = (0..3).fold(0.0, |t, _| t + 0.1); // 0.30000000000000004
/// assert_eq!(traj.sample(t_end)?.time, 0.3);
/// assert!(traj.sample(0.3 * (1.0 + 1e-6)).is_err());
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub const SAMPLE_TIME_TOLERANCE: f64 = 1e-9;

/// `t` in `[0, duration]` (s), within [`SAMPLE_TIME_TOLERANCE`] taken as the nearer end;
/// else (or NaN) [`OcpError::TimeOutOfRange`].
pub(crate) fn sample_time(t: f64, duration: f64) -> Result<f64> {
    let slack = SAMPLE_TIME_TOLERANCE * duration;
    if (-slack..=duration + slack).contains(&t) {
        Ok(t.clamp(0.0, duration))
    } else {
        Err(OcpError::TimeOutOfRange { t, duration })
    }
}

/// The state of the robot at one instant: `q`, `q̇`, `q̈`, `q⃛` (SI units).
///
/// ```
/// let s = bahn_ocp::TrajectorySample::zeros(2);
/// assert_eq!(s.velocity, vec![0.0, 0.0]);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectorySample {
    /// Time (s).
    pub time: f64,
    /// Joint positions.
    pub position: Vec<f64>,
    /// Joint velocities.
    pub velocity: Vec<f64>,
    /// Joint accelerations.
    pub acceleration: Vec<f64>,
    /// Joint jerks.
    pub jerk: Vec<f64>,
}

impl TrajectorySample {
    /// All zeros for `n` joints at `t = 0`.
    ///
    /// ```
    /// assert_eq!(bahn_ocp::TrajectorySample::zeros(3).position.len(), 3);
    /// ```
    pub fn zeros(n: usize) -> Self {
        Self {
            time: 0.0,
            position: vec![0.0; n],
            velocity: vec![0.0; n],
            acceleration: vec![0.0; n],
            jerk: vec![0.0; n],
        }
    }
}

/// A joint trajectory `q(t) = s(t/T)` with a B-spline `s` on `[0, 1]` and duration `T`, and
/// the robot model to compute torques along it.
///
/// ```
/// use bahn_bspline::{BSpline, KnotVector};
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
/// let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
/// // Joint 1 moves linearly from 0 to 1 rad in 2 s; the others rest.
/// let ctrl = vec![0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
/// let s = BSpline::new(KnotVector::open_uniform(1, 2)?, 4, ctrl)?;
/// let traj = bahn_ocp::Trajectory::new(model, s, 2.0)?;
/// let x = traj.sample(1.0)?;
/// assert!((x.position[0] - 0.5).abs() < 1e-15 && (x.velocity[0] - 0.5).abs() < 1e-15);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Trajectory {
    model: DynamicModel,
    spline: BSpline,
    duration: f64,
}

impl Trajectory {
    /// A trajectory from a spline on `[0, 1]` with `dim = model.dof()` and a duration `T > 0`.
    ///
    /// # Errors
    /// Wrong spline dimension; a domain other than `[0, 1]` ([`OcpError::InvalidValue`] with
    /// the offending end, index 0 or 1); `T` not finite and positive.
    ///
    /// ```
    /// use bahn_bspline::{BSpline, KnotVector};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let s = BSpline::new(KnotVector::open_uniform(1, 2)?, 4, vec![0.0; 8])?;
    /// assert!(bahn_ocp::Trajectory::new(model, s, -1.0).is_err());
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn new(model: DynamicModel, spline: BSpline, duration: f64) -> Result<Self> {
        if spline.dim() != model.dof() {
            return Err(OcpError::DimensionMismatch {
                what: "trajectory spline dimension",
                expected: model.dof(),
                got: spline.dim(),
            });
        }
        let (a, b) = spline.domain();
        for (index, (end, want)) in [(a, 0.0), (b, 1.0)].into_iter().enumerate() {
            if end != want {
                return Err(OcpError::InvalidValue {
                    what: "trajectory spline domain end (must be [0, 1])",
                    index,
                    value: end,
                });
            }
        }
        if !(duration > 0.0) || !duration.is_finite() {
            return Err(OcpError::InvalidSetting {
                name: "duration",
                value: duration,
                reason: "must be finite and > 0",
            });
        }
        Ok(Self {
            model,
            spline,
            duration,
        })
    }

    /// Duration `T` (s).
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// # let s = BSpline::new(KnotVector::open_uniform(1, 2)?, 4, vec![0.0; 8])?;
    /// let traj = bahn_ocp::Trajectory::new(model, s, 1.5)?;
    /// assert_eq!(traj.duration(), 1.5);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The spline over normalized time `τ ∈ [0, 1]`.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// # let s = BSpline::new(KnotVector::open_uniform(1, 2)?, 4, vec![0.0; 8])?;
    /// let traj = bahn_ocp::Trajectory::new(model, s, 1.5)?;
    /// assert_eq!(traj.spline().degree(), 1);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn spline(&self) -> &BSpline {
        &self.spline
    }

    /// The robot model.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// # let s = BSpline::new(KnotVector::open_uniform(1, 2)?, 4, vec![0.0; 8])?;
    /// let traj = bahn_ocp::Trajectory::new(model, s, 1.5)?;
    /// assert_eq!(traj.model().dof(), 4);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn model(&self) -> &DynamicModel {
        &self.model
    }

    /// `q, q̇, q̈, q⃛` at time `t ∈ [0, T]` (s).
    ///
    /// # Errors
    /// `t` outside `[0, T]` (beyond [`SAMPLE_TIME_TOLERANCE`]) or NaN
    /// ([`OcpError::TimeOutOfRange`] with `t` and `T`).
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// # let s = BSpline::new(KnotVector::open_uniform(1, 2)?, 4, vec![0.0; 8])?;
    /// let traj = bahn_ocp::Trajectory::new(model, s, 1.5)?;
    /// assert!(traj.sample(2.0).is_err());
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn sample(&self, t: f64) -> Result<TrajectorySample> {
        let mut out = TrajectorySample::zeros(self.model.dof());
        let mut ws = self.spline.workspace();
        let mut buf = vec![0.0; 4 * self.model.dof()];
        self.sample_into(t, &mut ws, &mut buf, &mut out)?;
        Ok(out)
    }

    /// Allocation-free [`Trajectory::sample`]: `ws` from `spline().workspace()`, `buf` of
    /// length at least `4 n`, `out` with `n` joints.
    ///
    /// # Errors
    /// `t` outside `[0, T]` (beyond [`SAMPLE_TIME_TOLERANCE`]) or NaN ([`OcpError::TimeOutOfRange`]), a short `buf` or an `out` of another size
    /// ([`OcpError::DimensionMismatch`]).
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// # let s = BSpline::new(KnotVector::open_uniform(1, 2)?, 4, vec![0.0; 8])?;
    /// let traj = bahn_ocp::Trajectory::new(model, s, 1.5)?;
    /// let (mut ws, mut buf) = (traj.spline().workspace(), vec![0.0; 16]);
    /// let mut x = bahn_ocp::TrajectorySample::zeros(4);
    /// traj.sample_into(0.75, &mut ws, &mut buf, &mut x)?;
    /// assert_eq!(x.time, 0.75);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn sample_into(
        &self,
        t: f64,
        ws: &mut bahn_bspline::Workspace,
        buf: &mut [f64],
        out: &mut TrajectorySample,
    ) -> Result<()> {
        let n = self.model.dof();
        for (what, got, expected) in [
            ("sample buffer", buf.len(), 4 * n),
            ("sample position", out.position.len(), n),
            ("sample velocity", out.velocity.len(), n),
            ("sample acceleration", out.acceleration.len(), n),
            ("sample jerk", out.jerk.len(), n),
        ] {
            if got < expected || (what != "sample buffer" && got != expected) {
                return Err(OcpError::DimensionMismatch {
                    what,
                    expected,
                    got,
                });
            }
        }
        let t = sample_time(t, self.duration)?;
        let tau = (t / self.duration).min(1.0);
        self.spline
            .derivatives_into(tau, 3, ws, &mut buf[..4 * n])?;
        let inv = 1.0 / self.duration;
        for i in 0..n {
            out.position[i] = buf[i];
            out.velocity[i] = buf[n + i] * inv;
            out.acceleration[i] = buf[2 * n + i] * inv * inv;
            out.jerk[i] = buf[3 * n + i] * inv * inv * inv;
        }
        out.time = t;
        Ok(())
    }

    /// Joint torques (N m) at `t` with the drive model and smooth friction, as optimized.
    ///
    /// # Errors
    /// `t` outside `[0, T]` or NaN.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// # let s = BSpline::new(KnotVector::open_uniform(1, 2)?, 4, vec![0.0; 8])?;
    /// let traj = bahn_ocp::Trajectory::new(model, s, 1.5)?;
    /// assert_eq!(traj.joint_torques(0.5)?, vec![0.0; 4]); // at rest, gravity along the joint axes
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn joint_torques(&self, t: f64) -> Result<Vec<f64>> {
        let x = self.sample(t)?;
        let mut ws = bahn_dynamics::Workspace::new(&self.model);
        let mut tau = vec![0.0; self.model.dof()];
        self.model.joint_torques(
            &mut ws,
            &x.position,
            &x.velocity,
            &x.acceleration,
            FrictionMode::Smooth,
            &mut tau,
        )?;
        Ok(tau)
    }

    /// Motor torques (N m, motor side) at `t`, smooth friction.
    ///
    /// # Errors
    /// `t` outside `[0, T]` or NaN.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// # let s = BSpline::new(KnotVector::open_uniform(1, 2)?, 4, vec![0.0; 8])?;
    /// let traj = bahn_ocp::Trajectory::new(model, s, 1.5)?;
    /// assert_eq!(traj.motor_torques(0.5)?.len(), 4);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn motor_torques(&self, t: f64) -> Result<Vec<f64>> {
        let x = self.sample(t)?;
        let mut ws = bahn_dynamics::Workspace::new(&self.model);
        let mut tau = vec![0.0; self.model.dof()];
        self.model.motor_torques(
            &mut ws,
            &x.position,
            &x.velocity,
            &x.acceleration,
            FrictionMode::Smooth,
            &mut tau,
        )?;
        Ok(tau)
    }
}
