//! A state-space solution between its nodes, and its verification on a fine grid.
//!
//! [`StateSpaceProblem::trajectory`] gives the trajectory the transcription itself describes:
//!
//! * multiple shooting: the input held on each interval, the state by the transcription's RK4
//!   steps from the interval's node (a last, shorter step to reach `t`);
//! * trapezoidal collocation: the input linear between nodes, the state the quadratic whose
//!   rate is linear between `f_k` and `f_{k+1}` (it ends at `x_{k+1}` exactly when the defect
//!   is zero);
//! * Hermite–Simpson: the input linear, the state the cubic Hermite interpolant of
//!   `(x_k, f_k)` and `(x_{k+1}, f_{k+1})` (its midpoint is the rule's `x_c`).
//!
//! [`verify_state_space`] checks such a solution where the transcription does not: the state
//! bounds between the nodes, the input bounds on the grid, the dynamics (on every interval the
//! model integrated from the node with the same input by RK4 on a finer grid, against the
//! trajectory), and the terminal conditions of the open-loop re-simulation from `x(0)`.
//! [`verify_single_shooting`] does the same for a [`SingleShootingProblem`] (its input is a
//! function of `t`, its state the simulation from `x(0)`).

use std::cell::RefCell;

use crate::error::{OcpError, Result};
use crate::shooting::{StateSpaceProblem, StateTranscription};
use crate::single::SingleShootingProblem;
use crate::statespace::{Rk4, RobotStateSpace, StateSpace};
use crate::verify::{Tracker, VerificationReport, VerifySettings, relative_excess};

/// The trajectory of a [`StateSpaceProblem`]'s variables `w` at any `t ∈ [0, T]` (see the
/// module documentation for the interpolation of each transcription).
///
/// ```
/// # use bahn_ocp::*;
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// let p = furuta::swing_up(model, furuta::StateTranscriptionChoice::MultipleShooting)?;
/// let mut w = vec![0.0; bahn_nlp::Problem::num_variables(&p)];
/// bahn_nlp::Problem::initial_point(&p, &mut w);
/// let traj = p.trajectory(&w)?;
/// let (mut x, mut u) = (vec![0.0; 4], vec![0.0; 1]);
/// traj.sample(0.0, &mut x, &mut u)?;
/// assert_eq!(x, vec![0.0, std::f64::consts::PI, 0.0, 0.0]); // hanging at rest
/// assert!(traj.sample(traj.duration() + 1.0, &mut x, &mut u).is_err());
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub struct StateTrajectory<'a, M: StateSpace + 'static> {
    problem: &'a StateSpaceProblem<M>,
    w: Vec<f64>,
    duration: f64,
    scratch: RefCell<SampleScratch<M>>,
}

/// Buffers of [`StateTrajectory::sample`]: the integrator, the rates and the inputs at the
/// interval's ends.
struct SampleScratch<M: StateSpace> {
    rk: Rk4<M, f64>,
    f0: Vec<f64>,
    f1: Vec<f64>,
    ua: Vec<f64>,
    ub: Vec<f64>,
}

impl<M: StateSpace + 'static> std::fmt::Debug for StateTrajectory<'_, M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StateTrajectory")
            .field("duration", &self.duration)
            .finish()
    }
}

impl<M: StateSpace + 'static> StateSpaceProblem<M> {
    /// The trajectory of the variables `w` (for example a solution) between the nodes.
    ///
    /// # Errors
    /// `w` of the wrong length or not finite; a duration that is not positive.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let p = furuta::swing_up(model, furuta::StateTranscriptionChoice::Collocation)?;
    /// assert!(p.trajectory(&[0.0; 3]).is_err());
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn trajectory(&self, w: &[f64]) -> Result<StateTrajectory<'_, M>> {
        let n = bahn_nlp::Problem::num_variables(self);
        if w.len() != n {
            return Err(OcpError::DimensionMismatch {
                what: "variables",
                expected: n,
                got: w.len(),
            });
        }
        if let Some((i, v)) = w.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(OcpError::InvalidValue {
                what: "variables",
                index: i,
                value: *v,
            });
        }
        let duration = self.duration(w);
        if !(duration > 0.0) {
            return Err(OcpError::InvalidValue {
                what: "duration (s)",
                index: 0,
                value: duration,
            });
        }
        let m = &self.spec().model;
        let nx = m.num_states();
        Ok(StateTrajectory {
            problem: self,
            w: w.to_vec(),
            duration,
            scratch: RefCell::new(SampleScratch {
                rk: Rk4::new(m),
                f0: vec![0.0; nx],
                f1: vec![0.0; nx],
                ua: vec![0.0; m.num_inputs()],
                ub: vec![0.0; m.num_inputs()],
            }),
        })
    }
}

impl<M: StateSpace + 'static> StateTrajectory<'_, M> {
    /// The duration `T` (s).
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let p = furuta::swing_up(model, furuta::StateTranscriptionChoice::HermiteSimpson)?;
    /// let mut w = vec![0.0; bahn_nlp::Problem::num_variables(&p)];
    /// bahn_nlp::Problem::initial_point(&p, &mut w);
    /// assert_eq!(p.trajectory(&w)?.duration(), 2.6);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The interval `k` of `t` (`[t_k, t_{k+1})`, the last one closed) and the time `s` since
    /// its start node; a `t` within a few ulps of a node is that node (`k h / h` can round
    /// below `k`).
    fn locate(&self, t: f64) -> (usize, f64, f64) {
        let n = self.problem.spec().intervals;
        let h = self.duration / n as f64;
        let r = t / h;
        let nearest = r.round();
        let k = if (r - nearest).abs() <= 8.0 * f64::EPSILON * nearest.max(1.0) {
            nearest
        } else {
            r.floor()
        };
        let k = (k.max(0.0) as usize).min(n - 1);
        (k, (t - k as f64 * h).max(0.0), h)
    }

    /// The input at `t` of interval `k` (`s` after its start; `h` its length).
    fn input_into(&self, k: usize, s: f64, h: f64, u: &mut [f64]) {
        let p = self.problem;
        for (j, uj) in u.iter_mut().enumerate() {
            let a = self.w[p.input_index(k, j)];
            *uj = if p.spec().transcription.is_collocation() {
                let b = self.w[p.input_index(k + 1, j)];
                a + (b - a) * (s / h)
            } else {
                a
            };
        }
    }

    /// The state `x` and input `u` at `t ∈ [0, T]` (s).
    ///
    /// # Errors
    /// `t` outside `[0, T]` (beyond [`crate::SAMPLE_TIME_TOLERANCE`]) or not finite
    /// ([`OcpError::TimeOutOfRange`]); `x` or `u` of the
    /// wrong length.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let p = furuta::swing_up(model, furuta::StateTranscriptionChoice::HermiteSimpson)?;
    /// let mut w = vec![0.0; bahn_nlp::Problem::num_variables(&p)];
    /// bahn_nlp::Problem::initial_point(&p, &mut w);
    /// let traj = p.trajectory(&w)?;
    /// let (mut x, mut u) = (vec![0.0; 4], vec![0.0; 1]);
    /// assert!(traj.sample(1.0, &mut x, &mut u[..0]).is_err());
    /// traj.sample(2.6, &mut x, &mut u)?;
    /// assert!((x[1] - w[p.state_index(100, 1)]).abs() < 1e-12); // the last node
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn sample(&self, t: f64, x: &mut [f64], u: &mut [f64]) -> Result<()> {
        let p = self.problem;
        let m = &p.spec().model;
        let (nx, nu) = (m.num_states(), m.num_inputs());
        let t = crate::trajectory::sample_time(t, self.duration)?;
        for (what, got, expected) in [("x", x.len(), nx), ("u", u.len(), nu)] {
            if got != expected {
                return Err(OcpError::DimensionMismatch {
                    what,
                    expected,
                    got,
                });
            }
        }
        let (k, s, h) = self.locate(t);
        self.input_into(k, s, h, u);
        let mut guard = self.scratch.borrow_mut();
        let sc = &mut *guard;
        let xk = |i: usize| self.w[p.state_index(k, i)];
        let xk1 = |i: usize| self.w[p.state_index(k + 1, i)];
        match p.spec().transcription {
            StateTranscription::MultipleShooting { substeps } => {
                let hs = h / substeps as f64;
                for i in 0..nx {
                    sc.rk.x[i] = xk(i);
                }
                let mut left = s;
                while left > 0.0 {
                    let step = if left > hs * (1.0 + 1e-12) { hs } else { left };
                    sc.rk.step(m, u, step);
                    left -= step;
                }
                x.copy_from_slice(&sc.rk.x);
            }
            StateTranscription::Trapezoidal | StateTranscription::HermiteSimpson => {
                self.input_into(k, 0.0, h, &mut sc.ua);
                self.input_into(k, h, h, &mut sc.ub);
                for i in 0..nx {
                    sc.rk.x[i] = xk(i);
                }
                m.rhs(&mut sc.rk.model, &sc.rk.x, &sc.ua, &mut sc.f0);
                for i in 0..nx {
                    sc.rk.x[i] = xk1(i);
                }
                m.rhs(&mut sc.rk.model, &sc.rk.x, &sc.ub, &mut sc.f1);
                let sig = s / h;
                for i in 0..nx {
                    x[i] = if p.spec().transcription == StateTranscription::Trapezoidal {
                        xk(i) + sc.f0[i] * s + 0.5 * s * sig * (sc.f1[i] - sc.f0[i])
                    } else {
                        let (s2, s3) = (sig * sig, sig * sig * sig);
                        (2.0 * s3 - 3.0 * s2 + 1.0) * xk(i)
                            + (s3 - 2.0 * s2 + sig) * h * sc.f0[i]
                            + (3.0 * s2 - 2.0 * s3) * xk1(i)
                            + (s3 - s2) * h * sc.f1[i]
                    };
                }
            }
        }
        Ok(())
    }
}

/// A robot plan at one instant ([`StateTrajectory::robot_sample`]): joint positions (rad or
/// m), velocities, accelerations from the forward dynamics, the drive torques at the joints
/// (N m or N; 0 at passive joints) and the motor-side torques, joint torque / (gear ratio ·
/// efficiency).
///
/// ```
/// let s = bahn_ocp::RobotStateSample::default();
/// assert!(s.position.is_empty());
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobotStateSample {
    /// Time (s).
    pub time: f64,
    /// Joint positions.
    pub position: Vec<f64>,
    /// Joint velocities.
    pub velocity: Vec<f64>,
    /// Joint accelerations (the forward dynamics at the state and input).
    pub acceleration: Vec<f64>,
    /// Drive torques at the joints (the input on the actuated joints, 0 elsewhere).
    pub joint_torques: Vec<f64>,
    /// Motor-side torques: joint torque / (gear ratio · efficiency).
    pub motor_torques: Vec<f64>,
}

impl StateTrajectory<'_, RobotStateSpace> {
    /// The robot's joint positions, velocities, accelerations and torques at `t ∈ [0, T]` (s)
    /// on the trajectory [`StateTrajectory::sample`] describes (the state `x = (q, q̇)`, the
    /// input `u` the torques of the actuated joints). The acceleration is the forward dynamics
    /// at that state and input, consistent with the torques; between the nodes it differs from
    /// the derivative of the sampled velocity by the transcription's error (for the Furuta
    /// swing-up at most 1.2e-7 relative with multiple shooting, 3.0e-4 with Hermite–Simpson, at
    /// four instants).
    ///
    /// # Errors
    /// `t` outside `[0, T]` or not finite; forward dynamics that are not finite there (a
    /// singular mass matrix).
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let p = furuta::swing_up(model, furuta::StateTranscriptionChoice::MultipleShooting)?;
    /// let r = bahn_nlp::Solver::new(&p, Default::default())?.solve(&p);
    /// let s = p.trajectory(&r.w)?.robot_sample(1.3)?;
    /// assert_eq!(s.joint_torques[1], 0.0); // the pendulum joint is passive
    /// assert!(s.joint_torques[0].abs() <= 0.4 + 1e-9); // the arm's input limit
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn robot_sample(&self, t: f64) -> Result<RobotStateSample> {
        let sys = &self.problem.spec().model;
        let model = sys.model();
        let n = model.dof();
        let (mut x, mut u) = (vec![0.0; 2 * n], vec![0.0; sys.actuated().len()]);
        self.sample(t, &mut x, &mut u)?;
        let mut xd = vec![0.0; 2 * n];
        sys.rhs(&mut self.scratch.borrow_mut().rk.model, &x, &u, &mut xd);
        if let Some(i) = xd.iter().position(|v| !v.is_finite()) {
            return Err(OcpError::InvalidValue {
                what: "forward dynamics at the sample not finite (singular mass matrix or state)",
                index: i,
                value: xd[i],
            });
        }
        let mut joint_torques = vec![0.0; n];
        for (k, &j) in sys.actuated().iter().enumerate() {
            joint_torques[j] = u[k];
        }
        let motor_torques = joint_torques
            .iter()
            .zip(model.drives())
            .map(|(tau, d)| tau / (d.gear_ratio * d.efficiency))
            .collect();
        Ok(RobotStateSample {
            time: t,
            position: x[..n].to_vec(),
            velocity: x[n..].to_vec(),
            acceleration: xd[n..].to_vec(),
            joint_torques,
            motor_torques,
        })
    }
}

/// Checks a [`StateSpaceProblem`] solution `w` on `settings.grid_points` uniform instants
/// (and at every node) and reports the largest value per kind:
///
/// * `state` — state bounds on the trajectory ([`StateTrajectory`]), relative as in
///   [`crate::verify`];
/// * `input` — input bounds;
/// * `dynamics` — on every interval, the model integrated from the interval's node with the
///   same input by RK4 on a grid at least 8 times finer than the transcription's (and than the
///   verification grid), against the trajectory inside the interval and against the next node
///   at its end: `|x_i − x̃_i| / max(1, |x̃_i|)`, the transcription's integration error plus the
///   defect the solver left;
/// * `terminal` — each terminal condition `x_i(T) = v` on the open-loop re-simulation from
///   `x(0)` with that fine integrator, `|x̃_i(T) − v| / max(1, |v|)` (an unstable system
///   amplifies the integration error here).
///
/// The solution is admissible when every value is at most `settings.tolerance`.
///
/// # Errors
/// `w` of the wrong length or not finite; fewer than 2 grid points.
///
/// ```
/// # use bahn_ocp::*;
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// let p = furuta::swing_up(model, furuta::StateTranscriptionChoice::MultipleShooting)?;
/// let mut w = vec![0.0; bahn_nlp::Problem::num_variables(&p)];
/// bahn_nlp::Problem::initial_point(&p, &mut w); // u = 0: it stays hanging (q₂ = π)
/// let r = verify_state_space(&p, &w, &VerifySettings::default())?;
/// assert!(!r.admissible);
/// let terminal = r.violations.iter().find(|v| v.kind == "terminal").unwrap();
/// assert!((terminal.worst - std::f64::consts::PI).abs() < 1e-9); // |π − 0|/max(1, 0)
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn verify_state_space<M: StateSpace + 'static>(
    problem: &StateSpaceProblem<M>,
    w: &[f64],
    settings: &VerifySettings,
) -> Result<VerificationReport> {
    settings.validate()?;
    let traj = problem.trajectory(w)?;
    let spec = problem.spec();
    let m = &spec.model;
    let (nx, nu, n) = (m.num_states(), m.num_inputs(), spec.intervals);
    let t_end = traj.duration();
    let h = t_end / n as f64;
    let (mut x, mut u) = (vec![0.0; nx], vec![0.0; nu]);
    // either side of a bound may be given alone (an empty side is unbounded)
    let side = |v: &[f64], i: usize, inf: f64| v.get(i).copied().unwrap_or(inf);
    let bounded = |lo: &[f64], hi: &[f64]| !lo.is_empty() || !hi.is_empty();
    let mut state =
        bounded(&spec.state_lower, &spec.state_upper).then(|| Tracker::new("state".into()));
    let mut input =
        bounded(&spec.input_lower, &spec.input_upper).then(|| Tracker::new("input".into()));
    let mut check_bounds = |t: f64, x: &[f64], u: &[f64]| {
        if let Some(tr) = state.as_mut() {
            for i in 0..nx {
                let (lo, hi) = (
                    side(&spec.state_lower, i, f64::NEG_INFINITY),
                    side(&spec.state_upper, i, f64::INFINITY),
                );
                tr.update(relative_excess(x[i], lo, hi), t, i);
            }
        }
        if let Some(tr) = input.as_mut() {
            for j in 0..nu {
                let (lo, hi) = (
                    side(&spec.input_lower, j, f64::NEG_INFINITY),
                    side(&spec.input_upper, j, f64::INFINITY),
                );
                tr.update(relative_excess(u[j], lo, hi), t, j);
            }
        }
    };
    for g in 0..settings.grid_points {
        let t = t_end * g as f64 / (settings.grid_points - 1) as f64;
        traj.sample(t, &mut x, &mut u)?;
        check_bounds(t, &x, &u);
    }
    // the nodes themselves (the grid need not contain them)
    for k in 0..=n {
        let t = (k as f64 * h).min(t_end);
        traj.sample(t, &mut x, &mut u)?;
        check_bounds(t, &x, &u);
    }
    // the fine integrator: steps per interval
    let own = match spec.transcription {
        StateTranscription::MultipleShooting { substeps } => substeps,
        _ => 1,
    };
    let per_grid = (settings.grid_points - 1).div_ceil(n);
    let fine = 8 * own.max(per_grid);
    let hf = h / fine as f64;
    let mut dynamics = Tracker::new("dynamics".into());
    let mut rk = Rk4::<M, f64>::new(m);
    let mut open = Rk4::<M, f64>::new(m);
    let mut us = [vec![0.0; nu], vec![0.0; nu], vec![0.0; nu]];
    for i in 0..nx {
        open.x[i] = w[problem.state_index(0, i)];
    }
    // multiple shooting: the transcription's own steps from the node, advanced along the
    // fine grid (what `sample` computes inside the interval, without integrating from the node
    // at every instant)
    let mut own_rk = Rk4::<M, f64>::new(m);
    let mut part = Rk4::<M, f64>::new(m);
    let hs = h / own as f64;
    for k in 0..n {
        for i in 0..nx {
            rk.x[i] = w[problem.state_index(k, i)];
            own_rk.x[i] = rk.x[i];
        }
        let mut own_steps = 0;
        for j in 1..=fine {
            let (s0, s1) = ((j - 1) as f64 * hf, j as f64 * hf);
            rk.step_sampled(m, hf, [s0, 0.5 * (s0 + s1), s1], &mut us, |s, u| {
                traj.input_into(k, s, h, u)
            });
            let [u0, um, u1] = &us;
            open.step_varying(m, u0, um, u1, hf);
            let t = (k as f64 * h + s1).min(t_end);
            if j == fine {
                // the interval ends at the next node: its defect counts
                for (i, xi) in x.iter_mut().enumerate() {
                    *xi = w[problem.state_index(k + 1, i)];
                }
            } else if spec.transcription.is_collocation() {
                traj.sample(t, &mut x, &mut u)?;
            } else {
                traj.input_into(k, 0.0, h, &mut u);
                let whole = ((s1 / hs) * (1.0 + 1e-12)).floor() as usize;
                while own_steps < whole.min(own) {
                    own_rk.step(m, &u, hs);
                    own_steps += 1;
                }
                let left = s1 - own_steps as f64 * hs;
                if left > 1e-12 * h {
                    part.x.copy_from_slice(&own_rk.x);
                    part.step(m, &u, left);
                    x.copy_from_slice(&part.x);
                } else {
                    x.copy_from_slice(&own_rk.x);
                }
            }
            for i in 0..nx {
                let e = (x[i] - rk.x[i]).abs() / rk.x[i].abs().max(1.0);
                dynamics.update(e, t, i);
            }
        }
    }
    let mut violations: Vec<_> = [state, input].into_iter().flatten().map(|t| t.v).collect();
    violations.push(dynamics.v);
    Ok(report(
        violations,
        &spec.terminal_state,
        &open.x,
        t_end,
        settings,
    ))
}

/// Checks a [`SingleShootingProblem`] solution `a` on `settings.grid_points` uniform instants
/// and reports the largest value per kind (admissible when each is at most
/// `settings.tolerance`):
///
/// * `input` — the input limits on the grid (the problem imposes them at its check points
///   only), relative as in [`crate::verify`];
/// * `dynamics` — after every RK4 step of the transcription, its state against RK4 with at
///   least 8 steps per step on the same input, `|x_i − x̃_i| / max(1, |x̃_i|)`;
/// * `terminal` — each terminal condition `x_i(T) = v` on that finer simulation,
///   `|x̃_i(T) − v| / max(1, |v|)`.
///
/// # Errors
/// `a` of the wrong length or not finite; fewer than 2 grid points.
///
/// ```
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// use bahn_ocp::{VerifySettings, verify_single_shooting};
/// let p = bahn_ocp::furuta::boundary_value_problem(model)?;
/// let mut a = [0.0; 10];
/// a[0] = 0.3; // 0.3 (1 − cos 2πt/T) peaks at 0.6, above the limit 0.4
/// let r = verify_single_shooting(&p, &a, &VerifySettings::default())?;
/// let input = r.violations.iter().find(|v| v.kind == "input").unwrap();
/// assert!((input.worst - 0.5).abs() < 1e-5); // (0.6 − 0.4)/0.4
/// assert!((input.time - 1.3).abs() < 0.01);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn verify_single_shooting<M: StateSpace + 'static>(
    problem: &SingleShootingProblem<M>,
    a: &[f64],
    settings: &VerifySettings,
) -> Result<VerificationReport> {
    settings.validate()?;
    let spec = problem.spec();
    let m = &spec.model;
    let (nx, nu, nb) = (m.num_states(), m.num_inputs(), spec.basis.len());
    let mut u = vec![0.0; nu];
    problem.input(a, 0.0, &mut u)?; // checks the lengths
    if let Some((i, v)) = a.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(OcpError::InvalidValue {
            what: "coefficients",
            index: i,
            value: *v,
        });
    }
    let t_end = spec.duration;
    let mut phi = vec![0.0; nb];
    let mut violations = Vec::new();
    if !spec.input_lower.is_empty() {
        let mut input = Tracker::new("input".into());
        for g in 0..settings.grid_points {
            let t = t_end * g as f64 / (settings.grid_points - 1) as f64;
            problem.input_with(a, t, &mut phi, &mut u);
            for j in 0..nu {
                let e = relative_excess(u[j], spec.input_lower[j], spec.input_upper[j]);
                input.update(e, t, j);
            }
        }
        violations.push(input.v);
    }
    let steps = spec.steps;
    let h = t_end / steps as f64;
    let fine = 8 * (settings.grid_points - 1).div_ceil(steps).max(1);
    let hf = h / fine as f64;
    let (mut coarse, mut refined) = (Rk4::<M, f64>::new(m), Rk4::<M, f64>::new(m));
    coarse.x.copy_from_slice(&spec.initial_state);
    refined.x.copy_from_slice(&spec.initial_state);
    let mut us = [vec![0.0; nu], vec![0.0; nu], vec![0.0; nu]];
    let mut input_at = |t: f64, u: &mut [f64]| problem.input_with(a, t.min(t_end), &mut phi, u);
    let mut dynamics = Tracker::new("dynamics".into());
    for i in 0..steps {
        let t0 = i as f64 * h;
        coarse.step_sampled(m, h, [t0, t0 + 0.5 * h, t0 + h], &mut us, &mut input_at);
        for j in 0..fine {
            let s0 = t0 + j as f64 * hf;
            refined.step_sampled(m, hf, [s0, s0 + 0.5 * hf, s0 + hf], &mut us, &mut input_at);
        }
        let t = (t0 + h).min(t_end);
        for q in 0..nx {
            let e = (coarse.x[q] - refined.x[q]).abs() / refined.x[q].abs().max(1.0);
            dynamics.update(e, t, q);
        }
    }
    violations.push(dynamics.v);
    Ok(report(
        violations,
        &spec.terminal_state,
        &refined.x,
        t_end,
        settings,
    ))
}

/// The verifier's measure of a terminal condition `x_i(T) = v` missed: `|x − v| / max(1, |v|)`.
fn terminal_excess(x: f64, v: f64) -> f64 {
    (x - v).abs() / v.abs().max(1.0)
}

/// The largest [`terminal_excess`] of the end state `x` over `terminal_state` (−∞ without
/// terminal conditions).
pub(crate) fn terminal_miss(terminal_state: &[(usize, f64)], x: &[f64]) -> f64 {
    terminal_state
        .iter()
        .map(|&(i, v)| terminal_excess(x[i], v))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The report: `violations` and, with terminal conditions, the `terminal` kind of the
/// re-simulated end state `x_end`; admissible when every value is within the tolerance.
fn report(
    mut violations: Vec<crate::Violation>,
    terminal_state: &[(usize, f64)],
    x_end: &[f64],
    t_end: f64,
    settings: &VerifySettings,
) -> VerificationReport {
    if !terminal_state.is_empty() {
        let mut terminal = Tracker::new("terminal".into());
        for &(i, v) in terminal_state {
            terminal.update(terminal_excess(x_end[i], v), t_end, i);
        }
        violations.push(terminal.v);
    }
    let admissible = violations.iter().all(|v| v.worst <= settings.tolerance);
    VerificationReport {
        violations,
        admissible,
        grid_points: settings.grid_points,
    }
}
