//! Simulation of the equations of motion `M(q) q̈ + C(q, q̇) q̇ + g(q) = τ` under a torque input:
//! fixed-step classical Runge–Kutta (RK4) and the adaptive embedded Dormand–Prince 5(4) method.
//!
//! ```
//! use bahn_dynamics::simulate::{simulate, Integrator, SimulationSettings, ZeroTorque};
//! use bahn_dynamics::{DynamicModel, RigidInertia};
//! use bahn_kinematics::ChainBuilder;
//! use nalgebra::{Isometry3, Matrix3, Vector3};
//! // A pendulum released horizontally swings down.
//! let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
//! let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
//! let model = DynamicModel::with_inertias(kin, &[bob])?;
//! let settings = SimulationSettings { duration: 0.2, integrator: Integrator::Rk4 { step: 1e-3 }, drives: None };
//! let traj = simulate(&model, &[0.0], &[0.0], &mut ZeroTorque, &settings)?;
//! assert!(traj.final_positions()[0] > 0.0);
//! # Ok::<(), bahn_dynamics::DynamicsError>(())
//! ```

use crate::algorithms::{Workspace, check_finite};
use crate::constraints::{ConstrainedSystem, ConstraintWorkspace, HolonomicConstraints};
use crate::drives::FrictionMode;
use crate::error::{DynamicsError, Result};
use crate::model::DynamicModel;

/// A joint torque input `τ(t, q, q̇)` (N m / N).
///
/// Closures `FnMut(t, q, q̇, τ)` implement it.
///
/// ```
/// use bahn_dynamics::simulate::TorqueInput;
/// let mut damping = |_t: f64, _q: &[f64], qd: &[f64], tau: &mut [f64]| {
///     for (t, v) in tau.iter_mut().zip(qd) { *t = -0.1 * v; }
/// };
/// let mut tau = [0.0];
/// damping.torque(0.0, &[0.0], &[2.0], &mut tau);
/// assert_eq!(tau, [-0.2]);
/// ```
pub trait TorqueInput {
    /// Writes the torques at time `t` (s) and state `(q, q̇)` to `tau`.
    fn torque(&mut self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]);

    /// The number of joints the input is made for, if it knows (the simulation checks it
    /// against the model); `None` (the default) for inputs that fill any `tau`.
    ///
    /// ```
    /// use bahn_dynamics::simulate::{SampledTorque, TorqueInput, ZeroTorque};
    /// assert_eq!(ZeroTorque.dof(), None);
    /// assert_eq!(SampledTorque::new(2, vec![0.0], vec![1.0, 2.0])?.dof(), Some(2));
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    fn dof(&self) -> Option<usize> {
        None
    }
}

impl<F: FnMut(f64, &[f64], &[f64], &mut [f64])> TorqueInput for F {
    fn torque(&mut self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) {
        self(t, q, qd, tau)
    }
}

/// No input: the free motion of the robot under gravity.
///
/// ```
/// use bahn_dynamics::simulate::{TorqueInput, ZeroTorque};
/// let mut tau = [1.0, 2.0];
/// ZeroTorque.torque(0.0, &[0.0; 2], &[0.0; 2], &mut tau);
/// assert_eq!(tau, [0.0, 0.0]);
/// ```
#[derive(Debug, Clone, Copy, Default)]
pub struct ZeroTorque;

impl TorqueInput for ZeroTorque {
    fn torque(&mut self, _t: f64, _q: &[f64], _qd: &[f64], tau: &mut [f64]) {
        tau.fill(0.0);
    }
}

/// A torque trajectory sampled at increasing times, linearly interpolated, held constant
/// before the first and after the last sample (e.g. the planned torques of an optimal
/// trajectory, to re-simulate it).
///
/// ```
/// use bahn_dynamics::simulate::{SampledTorque, TorqueInput};
/// let mut input = SampledTorque::new(1, vec![0.0, 1.0], vec![0.0, 2.0])?;
/// let mut tau = [0.0];
/// input.torque(0.25, &[0.0], &[0.0], &mut tau);
/// assert_eq!(tau, [0.5]);
/// # Ok::<(), bahn_dynamics::DynamicsError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SampledTorque {
    dof: usize,
    times: Vec<f64>,
    torques: Vec<f64>,
}

impl SampledTorque {
    /// Samples `torques` (row-major, `times.len() × dof`) at strictly increasing `times` (s).
    ///
    /// ```
    /// use bahn_dynamics::simulate::SampledTorque;
    /// assert!(SampledTorque::new(1, vec![1.0, 0.0], vec![0.0, 0.0]).is_err());
    /// ```
    pub fn new(dof: usize, times: Vec<f64>, torques: Vec<f64>) -> Result<Self> {
        if times.is_empty() || torques.len() != times.len() * dof {
            return Err(DynamicsError::DimensionMismatch {
                what: "sampled torques (times × dof)",
                expected: times.len().max(1) * dof,
                got: torques.len(),
            });
        }
        for (i, w) in times.windows(2).enumerate() {
            if !(w[1] > w[0]) {
                return Err(DynamicsError::InvalidArgument {
                    name: "sample time",
                    value: w[1],
                    reason: if i == usize::MAX {
                        ""
                    } else {
                        "sample times must increase strictly"
                    },
                });
            }
        }
        check_finite(&[("sample time", &times), ("sampled torque", &torques)])?;
        Ok(Self {
            dof,
            times,
            torques,
        })
    }
}

impl TorqueInput for SampledTorque {
    fn dof(&self) -> Option<usize> {
        Some(self.dof)
    }

    fn torque(&mut self, t: f64, _q: &[f64], _qd: &[f64], tau: &mut [f64]) {
        let n = self.dof;
        let k = self.times.partition_point(|&s| s <= t);
        if k == 0 {
            tau.copy_from_slice(&self.torques[..n]);
        } else if k == self.times.len() {
            tau.copy_from_slice(&self.torques[(k - 1) * n..k * n]);
        } else {
            let (t0, t1) = (self.times[k - 1], self.times[k]);
            let w = (t - t0) / (t1 - t0);
            for i in 0..n {
                tau[i] = (1.0 - w) * self.torques[(k - 1) * n + i] + w * self.torques[k * n + i];
            }
        }
    }
}

/// The time integration method.
///
/// ```
/// use bahn_dynamics::simulate::Integrator;
/// let i = Integrator::default();
/// assert!(matches!(i, Integrator::DormandPrince { .. }));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Classical fourth-order Runge–Kutta with a fixed step (s).
    Rk4 {
        /// Step size (s).
        step: f64,
    },
    /// Adaptive Dormand–Prince 5(4) with error control per component
    /// `|e_i| ≤ absolute + relative · |y_i|`.
    DormandPrince {
        /// Relative tolerance.
        relative: f64,
        /// Absolute tolerance (rad, rad/s, m, m/s).
        absolute: f64,
        /// Maximum number of steps (accepted and rejected).
        max_steps: usize,
    },
}

impl Default for Integrator {
    fn default() -> Self {
        Integrator::DormandPrince {
            relative: 1e-8,
            absolute: 1e-10,
            max_steps: 1_000_000,
        }
    }
}

/// Settings of [`simulate`].
///
/// ```
/// use bahn_dynamics::simulate::SimulationSettings;
/// let s = SimulationSettings { duration: 2.0, ..Default::default() };
/// assert_eq!(s.duration, 2.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulationSettings {
    /// Simulated time span (s), starting at t = 0.
    pub duration: f64,
    /// Integration method.
    pub integrator: Integrator,
    /// `None`: rigid bodies only. `Some(mode)`: include the drive trains (reflected rotor
    /// inertia) and joint friction in that mode (use [`FrictionMode::Exact`] to check a plan
    /// that was optimized with the smooth model).
    pub drives: Option<FrictionMode>,
}

impl Default for SimulationSettings {
    fn default() -> Self {
        Self {
            duration: 1.0,
            integrator: Integrator::default(),
            drives: None,
        }
    }
}

/// The simulated motion: the state after every integration step (and at t = 0).
///
/// ```
/// # use bahn_dynamics::simulate::*;
/// # use bahn_dynamics::{DynamicModel, RigidInertia};
/// # use bahn_kinematics::ChainBuilder;
/// # use nalgebra::{Isometry3, Matrix3, Vector3};
/// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
/// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
/// # let model = DynamicModel::with_inertias(kin, &[bob])?;
/// let settings = SimulationSettings { duration: 0.1, integrator: Integrator::Rk4 { step: 0.01 }, drives: None };
/// let traj = simulate(&model, &[0.0], &[0.0], &mut ZeroTorque, &settings)?;
/// assert_eq!(traj.times().len(), 11);
/// assert!((traj.times()[10] - 0.1).abs() < 1e-12);
/// # Ok::<(), bahn_dynamics::DynamicsError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    dof: usize,
    times: Vec<f64>,
    positions: Vec<f64>,
    velocities: Vec<f64>,
}

impl Trajectory {
    /// Sample times (s).
    ///
    /// ```
    /// # use bahn_dynamics::simulate::*;
    /// # use bahn_dynamics::{DynamicModel, RigidInertia};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let s = SimulationSettings { duration: 0.1, integrator: Integrator::Rk4 { step: 0.05 }, drives: None };
    /// let traj = simulate(&model, &[0.0], &[1.0], &mut ZeroTorque, &s)?;
    /// assert_eq!(traj.times(), &[0.0, 0.05, 0.1]);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Joint positions at sample `k`.
    ///
    /// ```
    /// # use bahn_dynamics::simulate::*;
    /// # use bahn_dynamics::{DynamicModel, RigidInertia};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let s = SimulationSettings { duration: 0.1, integrator: Integrator::Rk4 { step: 0.05 }, drives: None };
    /// let traj = simulate(&model, &[0.0], &[1.0], &mut ZeroTorque, &s)?;
    /// assert_eq!(traj.positions(0), &[0.0]);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn positions(&self, k: usize) -> &[f64] {
        &self.positions[k * self.dof..(k + 1) * self.dof]
    }

    /// Joint velocities at sample `k`.
    ///
    /// ```
    /// # use bahn_dynamics::simulate::*;
    /// # use bahn_dynamics::{DynamicModel, RigidInertia};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let s = SimulationSettings { duration: 0.1, integrator: Integrator::Rk4 { step: 0.05 }, drives: None };
    /// let traj = simulate(&model, &[0.0], &[1.0], &mut ZeroTorque, &s)?;
    /// assert_eq!(traj.velocities(0), &[1.0]);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn velocities(&self, k: usize) -> &[f64] {
        &self.velocities[k * self.dof..(k + 1) * self.dof]
    }

    /// Joint positions at the end.
    ///
    /// ```
    /// # use bahn_dynamics::simulate::*;
    /// # use bahn_dynamics::{DynamicModel, RigidInertia};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let s = SimulationSettings { duration: 0.1, integrator: Integrator::Rk4 { step: 0.05 }, drives: None };
    /// let traj = simulate(&model, &[0.0], &[1.0], &mut ZeroTorque, &s)?;
    /// assert!(traj.final_positions()[0] > 0.0);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn final_positions(&self) -> &[f64] {
        self.positions(self.times.len() - 1)
    }

    /// Joint velocities at the end.
    ///
    /// ```
    /// # use bahn_dynamics::simulate::*;
    /// # use bahn_dynamics::{DynamicModel, RigidInertia};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
    /// # let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let s = SimulationSettings { duration: 0.1, integrator: Integrator::Rk4 { step: 0.05 }, drives: None };
    /// let traj = simulate(&model, &[0.0], &[1.0], &mut ZeroTorque, &s)?;
    /// assert_eq!(traj.final_velocities().len(), 1);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn final_velocities(&self) -> &[f64] {
        self.velocities(self.times.len() - 1)
    }

    fn push(&mut self, t: f64, y: &[f64]) {
        self.times.push(t);
        self.positions.extend_from_slice(&y[..self.dof]);
        self.velocities.extend_from_slice(&y[self.dof..]);
    }
}

/// Accelerations `q̈(t, q, q̇)` of a mechanical system: what the integrators need.
trait Accelerations {
    fn accelerations(&mut self, t: f64, q: &[f64], qd: &[f64], qdd: &mut [f64]) -> Result<()>;
}

/// A free (unconstrained) robot under a torque input.
struct Free<'a, I: TorqueInput> {
    model: &'a DynamicModel,
    drives: Option<FrictionMode>,
    ws: Workspace<f64>,
    input: &'a mut I,
    tau: Vec<f64>,
}

/// Checks that a torque input gave finite torques at time `t`.
fn check_torques(t: f64, tau: &[f64]) -> Result<()> {
    match tau.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(stopped(
            t,
            if tau[index].is_nan() {
                "the torque input gave NaN"
            } else {
                "the torque input gave an infinite torque"
            },
        )),
        None => Ok(()),
    }
}

/// An [`DynamicsError::IntegrationFailed`] without its trajectory, which [`integrate`]
/// attaches.
fn stopped(t: f64, reason: &str) -> DynamicsError {
    DynamicsError::IntegrationFailed {
        t,
        reason: reason.to_string(),
        partial: Box::new(Trajectory {
            dof: 0,
            times: Vec::new(),
            positions: Vec::new(),
            velocities: Vec::new(),
        }),
    }
}

impl<I: TorqueInput> Accelerations for Free<'_, I> {
    fn accelerations(&mut self, t: f64, q: &[f64], qd: &[f64], qdd: &mut [f64]) -> Result<()> {
        self.input.torque(t, q, qd, &mut self.tau);
        check_torques(t, &self.tau)?;
        match self.drives {
            None => self
                .model
                .forward_dynamics(&mut self.ws, q, qd, &self.tau, qdd),
            Some(mode) => {
                self.model
                    .forward_dynamics_with_drives(&mut self.ws, q, qd, &self.tau, mode, qdd)
            }
        }
    }
}

/// A robot with holonomic constraints under a torque input.
struct Constrained<'a, 's, C: HolonomicConstraints, I: TorqueInput> {
    system: &'s ConstrainedSystem<'a, C>,
    ws: ConstraintWorkspace,
    input: &'s mut I,
    tau: Vec<f64>,
    lambda: Vec<f64>,
}

impl<C: HolonomicConstraints, I: TorqueInput> Accelerations for Constrained<'_, '_, C, I> {
    fn accelerations(&mut self, t: f64, q: &[f64], qd: &[f64], qdd: &mut [f64]) -> Result<()> {
        self.input.torque(t, q, qd, &mut self.tau);
        check_torques(t, &self.tau)?;
        self.system
            .accelerations(&mut self.ws, q, qd, &self.tau, qdd, &mut self.lambda)
    }
}

/// The first-order right-hand side `ẏ = (q̇, q̈)`.
fn rhs<A: Accelerations>(sys: &mut A, t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
    let n = y.len() / 2;
    let (q, qd) = y.split_at(n);
    dy[..n].copy_from_slice(qd);
    sys.accelerations(t, q, qd, &mut dy[n..])
}

fn check_initial_state<I: TorqueInput>(
    n: usize,
    q0: &[f64],
    qd0: &[f64],
    input: &I,
    settings: &SimulationSettings,
) -> Result<()> {
    if let Some(got) = input.dof().filter(|&d| d != n) {
        return Err(DynamicsError::DimensionMismatch {
            what: "torque input (joints)",
            expected: n,
            got,
        });
    }
    for (what, v) in [("q0", q0), ("qd0", qd0)] {
        if v.len() != n {
            return Err(DynamicsError::DimensionMismatch {
                what,
                expected: n,
                got: v.len(),
            });
        }
        check_finite(&[(what, v)])?;
    }
    if !(settings.duration > 0.0 && settings.duration.is_finite()) {
        return Err(DynamicsError::InvalidArgument {
            name: "duration",
            value: settings.duration,
            reason: "the simulated time span must be finite and positive (s)",
        });
    }
    Ok(())
}

fn integrate<A: Accelerations>(
    sys: &mut A,
    q0: &[f64],
    qd0: &[f64],
    settings: &SimulationSettings,
) -> Result<Trajectory> {
    let n = q0.len();
    let mut y: Vec<f64> = q0.iter().chain(qd0).copied().collect();
    let mut traj = Trajectory {
        dof: n,
        times: Vec::new(),
        positions: Vec::new(),
        velocities: Vec::new(),
    };
    traj.push(0.0, &y);
    let run = match settings.integrator {
        Integrator::Rk4 { step } => rk4(sys, &mut y, settings.duration, step, &mut traj),
        Integrator::DormandPrince {
            relative,
            absolute,
            max_steps,
        } => dormand_prince(
            sys,
            &mut y,
            settings.duration,
            relative,
            absolute,
            max_steps,
            &mut traj,
        ),
    };
    match run {
        Ok(()) => Ok(traj),
        // invalid settings: found before the first step
        Err(e @ DynamicsError::InvalidArgument { .. }) => Err(e),
        // anything else stopped the integration: keep what it computed
        Err(e) => {
            let reached = traj.times.last().copied().unwrap_or(0.0);
            let (t, reason) = match e {
                DynamicsError::IntegrationFailed { t, reason, .. } => (t.min(reached), reason),
                other => (reached, other.to_string()),
            };
            Err(DynamicsError::IntegrationFailed {
                t,
                reason,
                partial: Box::new(traj),
            })
        }
    }
}

/// Integrates the motion of a constrained system (see [`crate::constraints`]) from a
/// consistent initial state `(q0, q̇0)` (`g(q0) = 0`, `A(q0) q̇0 = 0`) at t = 0. Rigid-body
/// dynamics only: `settings.drives` must be `None`.
///
/// # Errors
/// Those of [`simulate`], and [`DynamicsError::InvalidArgument`] for `settings.drives` set.
///
/// ```
/// # use bahn_dynamics::constraints::*;
/// # use bahn_dynamics::simulate::*;
/// # use bahn_dynamics::{DynamicModel, RigidInertia};
/// # use bahn_kinematics::ChainBuilder;
/// # use nalgebra::{Isometry3, Matrix3, RealField, Vector3};
/// # struct Pinned;
/// # impl HolonomicConstraints for Pinned { fn count(&self) -> usize { 1 } fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]) { g[0] = q[0]; } }
/// # let kin = ChainBuilder::new("a").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
/// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
/// # let model = DynamicModel::with_inertias(kin, &[bob])?;
/// let system = ConstrainedSystem::new(&model, Pinned, 10.0, 10.0)?;
/// let settings = SimulationSettings { duration: 0.5, ..Default::default() };
/// let traj = simulate_constrained(&system, &[0.0], &[0.0], &mut ZeroTorque, &settings)?;
/// assert!(traj.final_positions()[0].abs() < 1e-9); // stays pinned
/// # Ok::<(), bahn_dynamics::DynamicsError>(())
/// ```
pub fn simulate_constrained<C: HolonomicConstraints, I: TorqueInput>(
    system: &ConstrainedSystem<'_, C>,
    q0: &[f64],
    qd0: &[f64],
    input: &mut I,
    settings: &SimulationSettings,
) -> Result<Trajectory> {
    let n = system.model().dof();
    check_initial_state(n, q0, qd0, input, settings)?;
    if settings.drives.is_some() {
        return Err(DynamicsError::InvalidArgument {
            name: "drives",
            value: 1.0,
            reason: "constrained systems are simulated with rigid-body dynamics only (drives: None)",
        });
    }
    let m = system.workspace().g_len();
    let mut sys = Constrained {
        system,
        ws: system.workspace(),
        input,
        tau: vec![0.0; n],
        lambda: vec![0.0; m],
    };
    integrate(&mut sys, q0, qd0, settings)
}

/// Integrates the equations of motion from `(q0, q̇0)` at t = 0 over `settings.duration`.
///
/// # Errors
/// Wrong lengths (also a [`SampledTorque`] for another number of joints), a NaN or infinite
/// entry of the initial state ([`DynamicsError::NonFinite`] naming `q0` or `qd0` and the
/// entry), invalid settings, a torque input that gives NaN or infinite torques, a state that
/// becomes NaN or infinite (the dynamics reject it with its argument and entry, with either
/// integrator), a mass matrix that is not positive definite, and (Dormand–Prince) a step size
/// that collapses or too many steps.
/// Once the integration has started, every failure is a
/// [`DynamicsError::IntegrationFailed`] that carries the trajectory up to the last accepted
/// step (`partial`), so nothing computed is lost.
///
/// ```
/// # use bahn_dynamics::simulate::*;
/// # use bahn_dynamics::{DynamicModel, RigidInertia};
/// # use bahn_kinematics::ChainBuilder;
/// # use nalgebra::{Isometry3, Matrix3, Vector3};
/// # let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
/// # let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
/// # let model = DynamicModel::with_inertias(kin, &[bob])?;
/// let bad = SimulationSettings { duration: -1.0, ..Default::default() };
/// assert!(simulate(&model, &[0.0], &[0.0], &mut ZeroTorque, &bad).is_err());
/// # Ok::<(), bahn_dynamics::DynamicsError>(())
/// ```
pub fn simulate<I: TorqueInput>(
    model: &DynamicModel,
    q0: &[f64],
    qd0: &[f64],
    input: &mut I,
    settings: &SimulationSettings,
) -> Result<Trajectory> {
    let n = model.dof();
    check_initial_state(n, q0, qd0, input, settings)?;
    let mut sys = Free {
        model,
        drives: settings.drives,
        ws: Workspace::new(model),
        input,
        tau: vec![0.0; n],
    };
    integrate(&mut sys, q0, qd0, settings)
}

/// Most RK4 steps of one simulation: every step is stored in the trajectory (2n values).
const MAX_RK4_STEPS: f64 = 1e8;

fn rk4<A: Accelerations>(
    sys: &mut A,
    y: &mut [f64],
    duration: f64,
    step: f64,
    traj: &mut Trajectory,
) -> Result<()> {
    if !(step > 0.0 && step.is_finite()) {
        return Err(DynamicsError::InvalidArgument {
            name: "step",
            value: step,
            reason: "the RK4 step must be finite and positive (s)",
        });
    }
    let steps = (duration / step).ceil().max(1.0);
    if steps > MAX_RK4_STEPS {
        return Err(DynamicsError::InvalidArgument {
            name: "step",
            value: step,
            reason: "more than 1e8 RK4 steps over the duration (the trajectory would hold every one)",
        });
    }
    let steps = steps as usize;
    let h = duration / steps as f64;
    let m = y.len();
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; m],
        vec![0.0; m],
        vec![0.0; m],
        vec![0.0; m],
        vec![0.0; m],
    );
    for s in 0..steps {
        let t = s as f64 * h;
        rhs(sys, t, y, &mut k1)?;
        for i in 0..m {
            tmp[i] = y[i] + 0.5 * h * k1[i];
        }
        rhs(sys, t + 0.5 * h, &tmp, &mut k2)?;
        for i in 0..m {
            tmp[i] = y[i] + 0.5 * h * k2[i];
        }
        rhs(sys, t + 0.5 * h, &tmp, &mut k3)?;
        for i in 0..m {
            tmp[i] = y[i] + h * k3[i];
        }
        rhs(sys, t + h, &tmp, &mut k4)?;
        for i in 0..m {
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        traj.push((s + 1) as f64 * h, y);
    }
    Ok(())
}

// Dormand–Prince 5(4) tableau.
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Fifth-order weights (= last row of A: first same as last).
const B5: [f64; 7] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
    0.0,
];
/// Embedded fourth-order weights.
const B4: [f64; 7] = [
    5179.0 / 57600.0,
    0.0,
    7571.0 / 16695.0,
    393.0 / 640.0,
    -92097.0 / 339200.0,
    187.0 / 2100.0,
    1.0 / 40.0,
];

fn dormand_prince<A: Accelerations>(
    sys: &mut A,
    y: &mut [f64],
    duration: f64,
    relative: f64,
    absolute: f64,
    max_steps: usize,
    traj: &mut Trajectory,
) -> Result<()> {
    if !(relative > 0.0 && absolute > 0.0 && relative.is_finite() && absolute.is_finite()) {
        return Err(DynamicsError::InvalidArgument {
            name: "tolerance",
            value: relative.min(absolute),
            reason: "tolerances must be finite and positive",
        });
    }
    let m = y.len();
    let mut k = vec![vec![0.0; m]; 7];
    let (mut stage, mut y_new) = (vec![0.0; m], vec![0.0; m]);
    let mut t = 0.0;
    rhs(sys, t, y, &mut k[0])?;
    let mut h = (duration * 1e-3).min(1e-2);
    let mut steps = 0;
    while t < duration {
        if steps >= max_steps {
            return Err(stopped(t, "maximum number of steps reached"));
        }
        steps += 1;
        let last = t + h >= duration;
        if last {
            h = duration - t;
        }
        for s in 1..7 {
            for i in 0..m {
                let mut acc = y[i];
                for j in 0..s {
                    acc += h * A[s][j] * k[j][i];
                }
                stage[i] = acc;
            }
            rhs(sys, t + C[s] * h, &stage, &mut k[s])?;
        }
        // Stage 7 was evaluated at y_new (FSAL): stage holds y + h Σ A[6][j] k_j.
        y_new.copy_from_slice(&stage);
        let mut err = 0.0;
        for i in 0..m {
            let mut e = 0.0;
            for j in 0..7 {
                e += (B5[j] - B4[j]) * k[j][i];
            }
            let scale = absolute + relative * y[i].abs().max(y_new[i].abs());
            err += (h * e / scale).powi(2);
        }
        let err = (err / m as f64).sqrt();
        if !err.is_finite() {
            return Err(stopped(t, "non-finite state"));
        }
        if err <= 1.0 {
            t = if last { duration } else { t + h };
            y.copy_from_slice(&y_new);
            let (first, rest) = k.split_at_mut(1);
            first[0].copy_from_slice(&rest[5]);
            traj.push(t, y);
        }
        let factor = if err == 0.0 {
            5.0
        } else {
            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
        };
        h *= factor;
        if h < 1e-14 * duration.max(1.0) && t < duration {
            return Err(stopped(t, "step size underflow"));
        }
    }
    Ok(())
}
