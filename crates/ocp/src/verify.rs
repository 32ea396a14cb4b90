//! Admissibility you can trust: check every limit of a [`SplineProblem`] solution on a fine
//! grid — between the check points too — and refine the check points until the limits hold.
//!
//! Torque and work-space rows are imposed at check points only; between them a limit can be
//! exceeded by a few percent (on the SCARA4 benchmark grid up to 2.5 % in the minimum-time
//! and 4.7 % in the minimum-energy plans). [`verify`] samples the
//! trajectory on `grid_points` uniform instants and at the spline's interior knots (torques
//! have corners there, so their maxima sit on them), locates the path rows' maxima between the
//! instants (golden-section search where a grid maximum comes within 5 % of its limit), and
//! reports the largest violation per constraint kind; [`solve_admissible`] adds check points where a limit is exceeded and
//! re-solves warm until [`verify`] passes (or the round limit is reached, reported as such).
//!
//! Violations are relative: `(|x| − L)/L` for a symmetric limit `L`, and
//! `excess / max(1, |bound|)` for general bounds (so work-space bounds in metres are checked
//! to about 1 µm). Positive values are violations; the plan is admissible when every value is
//! at most `tolerance`.

use bahn_nlp::{Problem, Settings, SolveResult, SolveStatus, WarmStart};

use crate::error::{OcpError, Result};
use crate::spline::{SplineProblem, SplineSpec};
use crate::trajectory::Trajectory;

/// Grid and tolerance of the verifier.
///
/// ```
/// let s = bahn_ocp::VerifySettings::default();
/// assert_eq!((s.grid_points, s.tolerance), (1000, 1e-6));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct VerifySettings {
    /// Uniform instants `t_k = k T/(grid_points − 1)` (default 1000, at least 2); the
    /// verifier adds the spline's interior knots and the located maxima between instants.
    pub grid_points: usize,
    /// Largest accepted relative violation (default 1e-6; at most
    /// [`MAX_VERIFY_TOLERANCE`], since a plan passed as admissible must hold its limits).
    pub tolerance: f64,
}

/// The loosest [`VerifySettings::tolerance`] accepted: 1 % of a limit. A looser one would
/// call, e.g., a 46 % torque excess admissible at 0.5.
///
/// ```
/// use bahn_ocp::{MAX_VERIFY_TOLERANCE, VerifySettings};
/// let loosest = VerifySettings { tolerance: MAX_VERIFY_TOLERANCE, ..Default::default() };
/// assert!(loosest.validate().is_ok());
/// ```
pub const MAX_VERIFY_TOLERANCE: f64 = 1e-2;

impl VerifySettings {
    /// Checks the settings: at least two grid points, a tolerance in
    /// `[0, MAX_VERIFY_TOLERANCE]`.
    ///
    /// ```
    /// use bahn_ocp::VerifySettings;
    /// assert!(VerifySettings::default().validate().is_ok());
    /// let loose = VerifySettings { tolerance: 0.5, ..Default::default() };
    /// assert!(loose.validate().unwrap_err().to_string().contains("tolerance"));
    /// ```
    pub fn validate(&self) -> Result<()> {
        if self.grid_points < 2 {
            return Err(OcpError::InvalidSetting {
                name: "grid_points",
                value: self.grid_points as f64,
                reason: "must be at least 2",
            });
        }
        if !(0.0..=MAX_VERIFY_TOLERANCE).contains(&self.tolerance) {
            return Err(OcpError::InvalidSetting {
                name: "tolerance",
                value: self.tolerance,
                reason: "must be in [0, 0.01] (MAX_VERIFY_TOLERANCE)",
            });
        }
        Ok(())
    }
}

impl Default for VerifySettings {
    fn default() -> Self {
        Self {
            grid_points: 1000,
            tolerance: 1e-6,
        }
    }
}

/// The largest violation of one constraint kind on the grid.
///
/// ```
/// let v = bahn_ocp::Violation { kind: "velocity".into(), worst: -0.1, time: 0.0, index: 0 };
/// assert!(v.worst < 0.0); // 10 % below the limit
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    /// `position`, `velocity`, `acceleration`, `jerk`, `path <term>`, `terminal <term>` or
    /// `initial <term>`.
    pub kind: String,
    /// Largest relative violation (positive: exceeded; negative: the margin).
    pub worst: f64,
    /// Where it occurs (s).
    pub time: f64,
    /// Joint or output index.
    pub index: usize,
}

/// The verifier's result.
///
/// ```
/// let r = bahn_ocp::VerificationReport { violations: vec![], admissible: true, grid_points: 1000 };
/// assert!(r.worst().is_none());
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct VerificationReport {
    /// One entry per constraint kind present.
    pub violations: Vec<Violation>,
    /// Every violation ≤ tolerance.
    pub admissible: bool,
    /// Grid size used.
    pub grid_points: usize,
}

impl VerificationReport {
    /// The kind with the largest violation.
    ///
    /// ```
    /// use bahn_ocp::{VerificationReport, Violation};
    /// let v = |k: &str, w| Violation { kind: k.into(), worst: w, time: 0.0, index: 0 };
    /// let r = VerificationReport { violations: vec![v("a", -0.1), v("b", 0.02)], admissible: false, grid_points: 10 };
    /// assert_eq!(r.worst().unwrap().kind, "b");
    /// ```
    pub fn worst(&self) -> Option<&Violation> {
        self.violations
            .iter()
            .max_by(|a, b| a.worst.total_cmp(&b.worst))
    }
}

pub(crate) fn relative_excess(x: f64, lo: f64, hi: f64) -> f64 {
    if lo == -hi && hi.is_finite() && hi > 0.0 {
        return (x.abs() - hi) / hi;
    }
    let mut e = f64::NEG_INFINITY;
    if hi.is_finite() {
        e = e.max((x - hi) / hi.abs().max(1.0));
    }
    if lo.is_finite() {
        e = e.max((lo - x) / lo.abs().max(1.0));
    }
    e
}

/// The largest violation of one kind seen so far.
pub(crate) struct Tracker {
    pub(crate) v: Violation,
}

impl Tracker {
    pub(crate) fn new(kind: String) -> Self {
        Self {
            v: Violation {
                kind,
                worst: f64::NEG_INFINITY,
                time: 0.0,
                index: 0,
            },
        }
    }
    pub(crate) fn update(&mut self, e: f64, time: f64, index: usize) {
        if e > self.v.worst || e.is_nan() {
            self.v.worst = if e.is_nan() { f64::INFINITY } else { e };
            self.v.time = time;
            self.v.index = index;
        }
    }
}

/// Path-constraint violation profiles on the verifier's instants: `path[c][k]` = the largest
/// relative violation of path constraint `c` at instant `taus[k]` (the uniform grid and the
/// knots, increasing); `peaks`: the maxima located between instants, `(τ, violation,
/// curvature)` (the curvature `−e''(τ) ≥ 0` of the relative violation, per τ², estimated by a
/// central difference over a quarter grid step).
struct Profiles {
    taus: Vec<f64>,
    path: Vec<Vec<f64>>,
    peaks: Vec<(f64, f64, f64)>,
    /// Per instant: a knot.
    knots: Vec<bool>,
}

/// A refinement round that adds check points also adds every knot where a path row is
/// within this (relative) of its limit: torque maxima sit at the knots' corners, and the
/// next solve moves a maximum from a pinned knot to its neighbours.
const KNOT_MARGIN: f64 = 0.01;

/// The check points around a sharp peak are at most this much denser than half a grid step.
const LATTICE_MAX_REFINE: f64 = 8.0;

/// Golden-section steps of the search for a maximum between two grid instants (the bracket
/// of two grid spacings shrinks to 0.618³⁰ ≈ 5e-7 of it).
const PEAK_SEARCH_STEPS: usize = 30;

/// A grid maximum of a path row at least this close to its limit (relative) is located
/// precisely between its neighbours; farther ones cannot reach the limit between them.
const PEAK_SEARCH_MARGIN: f64 = 0.05;

/// `z = (q, q', q'', T)`, the spline point of the physical sample at duration `t_dur`.
fn spline_point(sample: &crate::trajectory::TrajectorySample, t_dur: f64, z: &mut [f64]) {
    let n = sample.position.len();
    for i in 0..n {
        z[i] = sample.position[i];
        z[n + i] = sample.velocity[i] * t_dur;
        z[2 * n + i] = sample.acceleration[i] * t_dur * t_dur;
    }
    z[3 * n] = t_dur;
}

/// The verifier's instants: `grid_points` uniform ones and the spline's interior knots (where
/// the highest derivative jumps and torques have corners, so that their maxima can sit there),
/// increasing, with a flag for the knots.
fn verifier_instants(problem: &SplineProblem, grid_points: usize) -> Vec<(f64, bool)> {
    let mut taus: Vec<(f64, bool)> = (0..grid_points)
        .map(|k| (k as f64 / (grid_points - 1) as f64, false))
        .collect();
    for b in problem.knots().breakpoints() {
        if b > 0.0 && b < 1.0 {
            taus.push((b, true));
        }
    }
    taus.sort_by(|a, b| a.0.total_cmp(&b.0));
    // an instant within 1e-12 of another is the same one (a knot on the grid stays a knot)
    let mut out: Vec<(f64, bool)> = Vec::with_capacity(taus.len());
    for (tau, knot) in taus {
        match out.last_mut() {
            Some(last) if tau - last.0 <= 1e-12 => last.1 |= knot,
            _ => out.push((tau, knot)),
        }
    }
    out
}

fn evaluate(
    problem: &SplineProblem,
    w: &[f64],
    settings: &VerifySettings,
) -> Result<(VerificationReport, Profiles)> {
    settings.validate()?;
    let spec = problem.spec();
    let traj = problem.trajectory(w)?;
    let n = spec.model.dof();
    let t_dur = traj.duration();
    let lim = &spec.limits;
    let mut trackers: Vec<Tracker> = Vec::new();
    let kin_names = ["velocity", "acceleration", "jerk"];
    let has_pos = !lim.position_lower.is_empty() || !lim.position_upper.is_empty();
    if has_pos {
        trackers.push(Tracker::new("position".into()));
    }
    for (k, name) in kin_names.iter().enumerate() {
        if !lim.of_order(k + 1).is_empty() {
            trackers.push(Tracker::new((*name).into()));
        }
    }
    let n_kin = trackers.len();
    for c in &spec.path {
        trackers.push(Tracker::new(format!("path {:?}", c.term)));
    }
    let mut ws = traj.spline().workspace();
    let mut buf = vec![0.0; 4 * n];
    let mut sample = crate::trajectory::TrajectorySample::zeros(n);
    let mut z = vec![0.0; 3 * n + 1];
    let m_max = spec
        .path
        .iter()
        .chain(&spec.terminal)
        .chain(&spec.initial)
        .map(|c| c.term.num_outputs(n))
        .max()
        .unwrap_or(0);
    let mut out = vec![0.0; m_max];
    let instants = verifier_instants(problem, settings.grid_points);
    let mut profiles = Profiles {
        taus: Vec::with_capacity(instants.len()),
        path: vec![Vec::with_capacity(instants.len()); spec.path.len()],
        peaks: Vec::new(),
        knots: instants.iter().map(|&(_, knot)| knot).collect(),
    };
    // per path constraint: its rows' violations at every instant (row-major by instant)
    let mut row_profiles: Vec<Vec<f64>> = spec
        .path
        .iter()
        .map(|c| Vec::with_capacity(c.term.num_outputs(n) * instants.len()))
        .collect();
    for &(tau, _) in &instants {
        let t = tau * t_dur;
        traj.sample_into(t, &mut ws, &mut buf, &mut sample)?;
        profiles.taus.push(tau);
        let mut ti = 0;
        if has_pos {
            for i in 0..n {
                let (lo, hi) = lim.position_bounds(i);
                trackers[ti].update(relative_excess(sample.position[i], lo, hi), t, i);
            }
            ti += 1;
        }
        for order in 1..=3 {
            let l = lim.of_order(order);
            if l.is_empty() {
                continue;
            }
            let x = match order {
                1 => &sample.velocity,
                2 => &sample.acceleration,
                _ => &sample.jerk,
            };
            for i in 0..n {
                // (|x| − L)/L; an infinite limit is no limit (not NaN)
                trackers[ti].update(relative_excess(x[i], -l[i], l[i]), t, i);
            }
            ti += 1;
        }
        spline_point(&sample, t_dur, &mut z);
        for (c, con) in spec.path.iter().enumerate() {
            let m = con.term.num_outputs(n);
            problem.point_values(&z, tau, std::slice::from_ref(&con.term), &mut out[..m])?;
            let mut worst = f64::NEG_INFINITY;
            for r in 0..m {
                let e = relative_excess(out[r], con.lower[r], con.upper[r]);
                trackers[n_kin + c].update(e, t, r);
                worst = worst.max(e);
                row_profiles[c].push(e);
            }
            profiles.path[c].push(worst);
        }
    }
    // Maxima between the instants: the rows are smooth between knots (all knots are
    // instants), so a maximum at an instant that is not a knot lies within its neighbours;
    // a golden-section search locates it.
    let mut at = |tau: f64, c: usize, r: usize| -> Result<f64> {
        traj.sample_into(tau * t_dur, &mut ws, &mut buf, &mut sample)?;
        spline_point(&sample, t_dur, &mut z);
        let con = &spec.path[c];
        let m = con.term.num_outputs(n);
        problem.point_values(&z, tau, std::slice::from_ref(&con.term), &mut out[..m])?;
        Ok(relative_excess(out[r], con.lower[r], con.upper[r]))
    };
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    for (c, con) in spec.path.iter().enumerate() {
        let m = con.term.num_outputs(n);
        let e = |k: usize, r: usize| row_profiles[c][k * m + r];
        for r in 0..m {
            for k in 1..instants.len().saturating_sub(1) {
                let ek = e(k, r);
                if instants[k].1
                    || !(ek >= e(k - 1, r) && ek >= e(k + 1, r))
                    || ek < -PEAK_SEARCH_MARGIN
                {
                    continue;
                }
                let (mut a, mut b) = (instants[k - 1].0, instants[k + 1].0);
                let mut x1 = b - ratio * (b - a);
                let mut x2 = a + ratio * (b - a);
                let (mut f1, mut f2) = (at(x1, c, r)?, at(x2, c, r)?);
                for _ in 0..PEAK_SEARCH_STEPS {
                    if f1 >= f2 {
                        b = x2;
                        (x2, f2) = (x1, f1);
                        x1 = b - ratio * (b - a);
                        f1 = at(x1, c, r)?;
                    } else {
                        a = x1;
                        (x1, f1) = (x2, f2);
                        x2 = a + ratio * (b - a);
                        f2 = at(x2, c, r)?;
                    }
                }
                let (tau_peak, e_peak) = if f1 >= f2 { (x1, f1) } else { (x2, f2) };
                if e_peak > ek || e_peak.is_nan() {
                    trackers[n_kin + c].update(e_peak, tau_peak * t_dur, r);
                    let d = 0.25 / (settings.grid_points - 1) as f64;
                    let fm = at((tau_peak - d).max(0.0), c, r)?;
                    let fp = at((tau_peak + d).min(1.0), c, r)?;
                    let curvature = ((2.0 * e_peak - fm - fp) / (d * d)).max(0.0);
                    profiles.peaks.push((tau_peak, e_peak, curvature));
                }
            }
        }
    }
    // Boundary rows at their instants.
    for (tau, list, name) in [
        (1.0, &spec.terminal, "terminal"),
        (0.0, &spec.initial, "initial"),
    ] {
        if list.is_empty() {
            continue;
        }
        let t = tau * t_dur;
        traj.sample_into(t, &mut ws, &mut buf, &mut sample)?;
        spline_point(&sample, t_dur, &mut z);
        for con in list.iter() {
            let m = con.term.num_outputs(n);
            problem.point_values(&z, tau, std::slice::from_ref(&con.term), &mut out[..m])?;
            let mut tr = Tracker::new(format!("{name} {:?}", con.term));
            for r in 0..m {
                tr.update(relative_excess(out[r], con.lower[r], con.upper[r]), t, r);
            }
            trackers.push(tr);
        }
    }
    let violations: Vec<Violation> = trackers.into_iter().map(|t| t.v).collect();
    let admissible = violations.iter().all(|v| v.worst <= settings.tolerance);
    Ok((
        VerificationReport {
            violations,
            admissible,
            grid_points: settings.grid_points,
        },
        profiles,
    ))
}

/// Checks every limit of `problem` at the solution `w` on the fine grid. Rows that read
/// parameters are evaluated at the problem's nominal ones (`problem.spec().parameters`, which
/// [`SplineProblem::solver`] sets); a plan solved at other parameter values is checked against
/// a problem built with them.
///
/// ```
/// # use bahn_ocp::*;
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
/// let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
/// let spec = SplineSpec {
///     duration: Duration::Fixed(1.0),
///     start: Boundary::Rest(vec![0.0; 4]),
///     end: Boundary::Rest(vec![1.0, 0.0, 0.0, 0.0]),
///     limits: JointLimits { velocity: vec![1.0; 4], ..Default::default() },
///     ..SplineSpec::new(model)
/// };
/// let p = SplineProblem::new(spec)?;
/// let mut w = vec![0.0; bahn_nlp::Problem::num_variables(&p)];
/// bahn_nlp::Problem::initial_point(&p, &mut w); // smoothstep: peak speed 1.5 rad/s
/// let r = verify(&p, &w, &VerifySettings::default())?;
/// assert!(!r.admissible);
/// assert!((r.worst().unwrap().worst - 0.5).abs() < 0.05);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn verify(
    problem: &SplineProblem,
    w: &[f64],
    settings: &VerifySettings,
) -> Result<VerificationReport> {
    Ok(evaluate(problem, w, settings)?.0)
}

/// Settings of [`solve_admissible`] and [`refine_admissible`].
///
/// ```
/// let s = bahn_ocp::RefineSettings::default();
/// assert_eq!(s.max_rounds, 12);
/// assert!(s.refine);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct RefineSettings {
    /// The verifier's grid and tolerance.
    pub verify: VerifySettings,
    /// Add check points and re-solve when the verifier fails (default true). With `false`
    /// the plan is still verified and reported as not admissible when it fails.
    pub refine: bool,
    /// Re-solves at most (default 12).
    pub max_rounds: usize,
    /// Solver settings for every solve.
    pub solver: Settings,
    /// Barrier parameter of the warm re-solves (default 1e-8; on the SCARA4 minimum-time grid,
    /// before the zero-pivot fix of the same session, 659 refinement iterations against 825
    /// at 1e-7, 1146 at 1e-6 and 1381 at 1e-5; 663 with it).
    pub warm_mu: f64,
    /// Relative back-off of the path rows' bounds once a spline plan is refined
    /// ([`SplineSpec::path_back_off`], default 1e-5; 0 imposes the true limits): a saturated
    /// row bulges between its check points, and each re-solve moves the largest bulge
    /// elsewhere; backed off, bulges up to this size stay within the true limit (the
    /// objective pays about as much, relative). The verifier checks the true limits.
    pub back_off: f64,
    /// State-space plans ([`crate::refine_admissible_state_space`]): at most this many RK4
    /// steps per multiple-shooting interval (default 128).
    pub max_substeps: usize,
    /// State-space plans: at most this many intervals (default 3200).
    pub max_intervals: usize,
}

impl Default for RefineSettings {
    fn default() -> Self {
        Self {
            verify: VerifySettings::default(),
            refine: true,
            max_rounds: 12,
            solver: Settings::default(),
            warm_mu: 1e-8,
            back_off: 1e-5,
            max_substeps: 128,
            max_intervals: 3200,
        }
    }
}

impl RefineSettings {
    pub(crate) fn validate(&self) -> Result<()> {
        let bad = |name, value, reason| {
            Err(OcpError::InvalidSetting {
                name,
                value,
                reason,
            })
        };
        if !(self.warm_mu > 0.0 && self.warm_mu.is_finite()) {
            return bad("warm_mu", self.warm_mu, "must be positive and finite");
        }
        if !(0.0..0.1).contains(&self.back_off) {
            return bad("back_off", self.back_off, "must be in [0, 0.1)");
        }
        if self.max_substeps == 0 {
            return bad("max_substeps", 0.0, "must be ≥ 1");
        }
        if self.max_intervals == 0 {
            return bad("max_intervals", 0.0, "must be ≥ 1");
        }
        Ok(())
    }
}

/// What one refinement round changed: [`refine_admissible`] adds check points,
/// [`crate::refine_admissible_state_space`] and [`crate::refine_admissible_single_shooting`]
/// refine the transcription or the solve.
///
/// ```
/// let c = bahn_ocp::Refinement::Substeps { from: 4, to: 8 };
/// assert!(matches!(c, bahn_ocp::Refinement::Substeps { to: 8, .. }));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Refinement {
    /// RK4 steps per multiple-shooting interval, or single shooting's RK4 steps in all.
    Substeps {
        /// Before the round.
        from: usize,
        /// After the round.
        to: usize,
    },
    /// Number of intervals `N`.
    Intervals {
        /// Before the round.
        from: usize,
        /// After the round.
        to: usize,
    },
    /// Check points (a spline plan's, or single shooting's input check instants), counted with
    /// the extra ones: the old ones stay, new ones are added where the limits are exceeded.
    CheckPoints {
        /// Before the round.
        from: usize,
        /// After the round.
        to: usize,
    },
    /// The solver's tolerances ([`bahn_nlp::Settings::tol`] and
    /// [`bahn_nlp::Settings::constr_viol_tol`]), a hundredfold tighter: the defects left
    /// within the solver's tolerance, amplified along an unstable open loop, miss the terminal
    /// conditions (the transcription itself is accurate enough).
    Tolerance {
        /// `tol` before the round.
        from: f64,
        /// `tol` after the round.
        to: f64,
    },
}

/// One refinement round of [`refine_admissible`], [`crate::refine_admissible_state_space`] or
/// [`crate::refine_admissible_single_shooting`]: what started it, what it changed and what its
/// re-solve did.
///
/// ```
/// use bahn_ocp::{RefineRound, Refinement, Violation};
/// let r = RefineRound {
///     worst: Violation { kind: "path MotorTorque".into(), worst: 0.02, time: 0.1, index: 1 },
///     change: Refinement::CheckPoints { from: 40, to: 52 },
///     iterations: 30, status: bahn_nlp::SolveStatus::Solved, objective: 0.29, cold_retry: false,
/// };
/// assert!(r.worst.worst > 0.0); // a round starts from a violated plan
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct RefineRound {
    /// The largest violation of the plan before the round.
    pub worst: Violation,
    /// What the round changed.
    pub change: Refinement,
    /// Solver iterations of the round (both attempts when it retried).
    pub iterations: usize,
    /// Status of the round's final solve.
    pub status: SolveStatus,
    /// Objective after the round.
    pub objective: f64,
    /// The warm re-solve failed and the round retried from the same primal point with fresh
    /// multipliers and the default barrier.
    pub cold_retry: bool,
}

/// Why the refinement of [`refine_admissible`], [`crate::refine_admissible_state_space`] or
/// [`crate::refine_admissible_single_shooting`] stopped ([`AdmissiblePlan::stop`]).
///
/// ```
/// use bahn_ocp::{RefineStop, Violation};
/// let v = Violation { kind: "terminal TipVelocity { axis: 0 }".into(), worst: 3e-6, time: 0.4, index: 0 };
/// let stop = RefineStop::NoRemedy(v);
/// assert!(matches!(stop, RefineStop::NoRemedy(ref v) if v.kind.starts_with("terminal")));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum RefineStop {
    /// The plan is solved and passed the verifier: admissible.
    Verified,
    /// The solve handed in (or the first solve) is not [`SolveStatus::Solved`]: verified
    /// only, nothing refined.
    NotSolved,
    /// [`RefineSettings::refine`] is off: verified only.
    Disabled,
    /// [`RefineSettings::max_rounds`] re-solves were spent.
    RoundLimit,
    /// The last round's re-solve failed; the plan is the last solved one (the failed round last
    /// in [`AdmissiblePlan::history`]).
    ResolveFailed,
    /// No change within the settings addresses this violation, so no further round can make
    /// the plan admissible: for a spline plan a violated limit that check points do not
    /// impose (a terminal or initial row, or a convex-hull joint limit the solver leaves
    /// exceeded by its residual), or a path limit exceeded only at instants that are check
    /// points already; for a state-space plan a violation whose remedies have reached the
    /// caps ([`RefineSettings::max_substeps`], [`RefineSettings::max_intervals`], the
    /// tightest solver tolerance) or that none of them addresses.
    NoRemedy(Violation),
}

/// A solved and verified plan: `P` is the final problem, a [`SplineProblem`] (the default,
/// from [`solve_admissible`] and [`refine_admissible`]), a [`crate::StateSpaceProblem`] or a
/// [`crate::SingleShootingProblem`].
#[derive(Debug)]
pub struct AdmissiblePlan<P = SplineProblem> {
    /// The final problem (with the refined check points or transcription; after a failed
    /// round, the one before it).
    pub problem: P,
    /// The final solve (after a failed round, the last solved one).
    pub result: SolveResult,
    /// The verifier's report on the final solution.
    pub report: VerificationReport,
    /// Why the refinement stopped ([`RefineStop::Verified`] exactly when the plan is
    /// admissible).
    pub stop: RefineStop,
    /// Refinement rounds (re-solves after the first solve).
    pub rounds: usize,
    /// One entry per refinement round, in order.
    pub history: Vec<RefineRound>,
    /// Solver iterations summed over all solves, the first one included.
    pub total_iterations: usize,
    /// Wall time of all solves (s), the first one included.
    pub solve_time: f64,
}

impl<P> AdmissiblePlan<P> {
    /// Solved and verified: the only state in which a plan may be used as admissible.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let spec = SplineSpec { start: Boundary::Rest(vec![0.0; 4]), end: Boundary::Rest(vec![0.3; 4]),
    ///     limits: JointLimits { velocity: vec![1.0; 4], ..Default::default() }, ..SplineSpec::new(model) };
    /// let plan = solve_admissible(spec, None, &RefineSettings::default())?;
    /// assert!(plan.is_admissible());
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn is_admissible(&self) -> bool {
        matches!(self.result.status, SolveStatus::Solved) && self.report.admissible
    }
}

impl AdmissiblePlan<SplineProblem> {
    /// The planned trajectory.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let spec = SplineSpec { start: Boundary::Rest(vec![0.0; 4]), end: Boundary::Rest(vec![0.3; 4]),
    ///     limits: JointLimits { velocity: vec![1.0; 4], ..Default::default() }, ..SplineSpec::new(model) };
    /// let plan = solve_admissible(spec, None, &RefineSettings::default())?;
    /// assert!(plan.trajectory()?.duration() >= 0.3);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn trajectory(&self) -> Result<Trajectory> {
        self.problem.trajectory(&self.result.w)
    }
}

/// New check points for a violation profile: in every violated arc (consecutive grid
/// instants above `tol`) its largest violation, both ends and every fourth instant between —
/// a plan moved to satisfy one point tends to bulge at its neighbours.
pub(crate) fn violated_points(taus: &[f64], profile: &[f64], tol: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < profile.len() {
        if profile[k] <= tol {
            k += 1;
            continue;
        }
        let start = k;
        let mut best = k;
        while k < profile.len() && profile[k] > tol {
            if profile[k] > profile[best] {
                best = k;
            }
            k += 1;
        }
        let end = k - 1;
        out.push(taus[best]);
        for e in
            (start..=end).filter(|&e| e != best && (e == start || e == end || (e - start) % 4 == 0))
        {
            out.push(taus[e]);
        }
    }
    out
}

/// Solves `spec` (from `initial` variables, or the problem's own initial point), then
/// [`refine_admissible`]: verifies the solution and, while limits are exceeded between check
/// points, adds check points and re-solves warm. The result says honestly whether the plan
/// is admissible ([`AdmissiblePlan::is_admissible`]); a failed solve is returned as such.
///
/// # Errors
/// Invalid specification or settings.
///
/// ```
/// # use bahn_ocp::*;
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
/// let spec = SplineSpec { start: Boundary::Rest(vec![0.0; 4]), end: Boundary::Rest(vec![0.3; 4]),
///     limits: JointLimits { velocity: vec![1.0; 4], ..Default::default() }, ..SplineSpec::new(model) };
/// let plan = solve_admissible(spec, None, &RefineSettings::default())?;
/// assert_eq!(plan.rounds, 0); // convex-hull limits need no refinement
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn solve_admissible(
    spec: SplineSpec,
    initial: Option<&[f64]>,
    settings: &RefineSettings,
) -> Result<AdmissiblePlan> {
    settings.validate()?;
    solve_and_refine(SplineProblem::new(spec)?, initial, settings)
}

/// Verifies a solution of `problem` and refines it until it is admissible on the verifier's
/// grid: while a path limit is exceeded between check points, adds check points at the
/// violated arcs' maxima, ends and every fourth grid instant between, around the located
/// maxima (as dense as their curvature asks for bulges within [`RefineSettings::back_off`]),
/// backs the path rows' bounds off by that much ([`SplineSpec::path_back_off`]; the verifier
/// checks the true limits, the objective pays about as much), and re-solves warm
/// from the previous primal-dual solution (barrier [`RefineSettings::warm_mu`]), its
/// multipliers carried to the old rows (new rows start at 0). Use it on a plan you have
/// already solved: handing its variables to [`solve_admissible`] as a start would solve it
/// again from the default barrier, which costs a full solve and may end at another local
/// optimum. A `result` that is not [`SolveStatus::Solved`] is verified and returned
/// unrefined. Stops when the plan verifies,
/// a re-solve fails (the last solved plan is returned, the failed round last in
/// [`AdmissiblePlan::history`]), a violation remains that check points cannot address (a
/// terminal or initial row, a convex-hull joint limit exceeded by the solver's residual, a path
/// limit exceeded only at check points): then before spending a round on it, or after
/// [`RefineSettings::max_rounds`]; [`AdmissiblePlan::is_admissible`] tells whether the plan
/// passed, [`AdmissiblePlan::stop`] why the loop ended ([`RefineStop`]) and
/// [`AdmissiblePlan::history`] what each round did.
///
/// # Errors
/// Invalid settings, a refined problem that cannot be built, or a `result` marked solved that
/// does not satisfy `problem`'s constraints ([`OcpError::ResultNotOfProblem`]: a result of
/// another problem of the same shape, or of other parameters).
///
/// ```
/// # use bahn_ocp::*;
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
/// let spec = SplineSpec { start: Boundary::Rest(vec![0.0; 4]), end: Boundary::Rest(vec![0.3; 4]),
///     limits: JointLimits { velocity: vec![1.0; 4], ..Default::default() }, ..SplineSpec::new(model) };
/// let problem = SplineProblem::new(spec)?;
/// let result = problem.solver(Default::default())?.solve(&problem);
/// let plan = refine_admissible(problem, result, &RefineSettings::default())?;
/// assert!(plan.is_admissible() && plan.history.is_empty());
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn refine_admissible(
    problem: SplineProblem,
    result: SolveResult,
    settings: &RefineSettings,
) -> Result<AdmissiblePlan> {
    refine_plan(problem, result, settings)
}

impl Refinable for SplineProblem {
    /// New check points (τ) where path limits are exceeded.
    type Findings = Vec<f64>;

    fn verify_plan(
        &self,
        w: &[f64],
        settings: &RefineSettings,
    ) -> Result<(VerificationReport, Vec<f64>)> {
        let (report, profiles) = evaluate(self, w, &settings.verify)?;
        let mut added: Vec<f64> = Vec::new();
        if !report.admissible {
            let h = 0.5 / (settings.verify.grid_points - 1) as f64;
            let peaks = profiles
                .peaks
                .iter()
                .filter(|&&(_, e, _)| !(e <= settings.verify.tolerance))
                .flat_map(|&(tau, _, _)| [tau, tau - h, tau + h])
                .filter(|&tau| tau > 0.0 && tau < 1.0);
            for prof in &profiles.path {
                let near_knots = (0..prof.len())
                    .filter(|&k| profiles.knots[k] && !(prof[k] < -KNOT_MARGIN))
                    .map(|k| profiles.taus[k]);
                for tau in violated_points(&profiles.taus, prof, settings.verify.tolerance)
                    .into_iter()
                    .chain(peaks.clone())
                    .chain(near_knots)
                {
                    let known = self
                        .check_points()
                        .iter()
                        .chain(&added)
                        .any(|&c: &f64| (c - tau).abs() < 1e-12);
                    if !known {
                        added.push(tau);
                    }
                }
            }
            // Around a sharp peak, check points as dense as its curvature asks: a row that is
            // saturated there bulges between its check points by about κ s²/8 (spacing s),
            // and each re-solve slides the peak into the widest gap; at s = √(8 δ/κ) the
            // bulges stay within the back-off δ.
            let delta = settings.back_off.max(settings.verify.tolerance);
            for &(tau, e, kappa) in &profiles.peaks {
                if e <= settings.verify.tolerance || !(kappa > 0.0) {
                    continue;
                }
                let s = (8.0 * delta / kappa).sqrt().max(h / LATTICE_MAX_REFINE);
                if s >= h {
                    continue;
                }
                let n = (2.0 * h / s).floor() as usize;
                for j in 1..=n {
                    for t in [tau - j as f64 * s, tau + j as f64 * s] {
                        let near = self
                            .check_points()
                            .iter()
                            .chain(&added)
                            .any(|&c: &f64| (c - t).abs() < 0.25 * s);
                        if t > 0.0 && t < 1.0 && !near {
                            added.push(t);
                        }
                    }
                }
            }
        }
        Ok((report, added))
    }

    fn next_change(
        &self,
        _w: &[f64],
        (report, added): (&VerificationReport, &Vec<f64>),
        settings: &RefineSettings,
        _tol: f64,
        _history: &[RefineRound],
    ) -> std::result::Result<Refinement, Violation> {
        // A violation that check points cannot address (a boundary row, a convex-hull limit
        // exceeded by the solver's residual) leaves the plan inadmissible whatever the path
        // rows do: re-solving with more check points would spend the rounds for nothing.
        let tol = settings.verify.tolerance;
        let unaddressed = report
            .violations
            .iter()
            .filter(|v| !v.kind.starts_with("path ") && v.worst > tol)
            .max_by(|a, b| a.worst.total_cmp(&b.worst));
        if let Some(v) = unaddressed {
            return Err(v.clone());
        }
        if added.is_empty() {
            // every violated instant is a check point already: the excess is the solver's
            return Err(largest_violation(report));
        }
        let from = self.check_points().len();
        Ok(Refinement::CheckPoints {
            from,
            to: from + added.len(),
        })
    }

    fn set_start(&mut self, w: &[f64]) -> Result<()> {
        self.set_initial_point(w)
    }

    fn new_solver(&self, settings: Settings) -> Result<bahn_nlp::Solver> {
        self.solver(settings)
    }

    fn refined(
        &self,
        _change: Refinement,
        added: &Vec<f64>,
        result: &SolveResult,
        settings: &RefineSettings,
    ) -> Result<(Self, WarmStart)> {
        let mut spec = self.spec().clone();
        let old_nch = self.check_points().len();
        spec.extra_check_points.extend_from_slice(added);
        spec.path_back_off = spec.path_back_off.max(settings.back_off);
        let next = SplineProblem::new(spec)?;
        let lambda = map_multipliers(self, &next, &result.lambda, old_nch);
        let warm = WarmStart {
            lambda: Some(lambda),
            ..WarmStart::from_result(result, Some(settings.warm_mu))
        };
        Ok((next, warm))
    }
}

/// A problem whose plans [`refine_plan`] can refine.
pub(crate) trait Refinable: Problem + Sized {
    /// What the verifier found besides its report that the refinement uses (new check
    /// points).
    type Findings;
    /// The verifier's report on `w`, and its findings.
    fn verify_plan(
        &self,
        w: &[f64],
        settings: &RefineSettings,
    ) -> Result<(VerificationReport, Self::Findings)>;
    /// The change for the inadmissible `report` on `w` (solved with the solver tolerance
    /// `tol`, after `history`), or the violation that no change within the settings' caps
    /// addresses.
    fn next_change(
        &self,
        w: &[f64],
        found: (&VerificationReport, &Self::Findings),
        settings: &RefineSettings,
        tol: f64,
        history: &[RefineRound],
    ) -> std::result::Result<Refinement, Violation>;
    /// The problem's own `set_initial_point`.
    fn set_start(&mut self, w: &[f64]) -> Result<()>;
    /// A solver for the problem (with its parameters, if it has any).
    fn new_solver(&self, settings: Settings) -> Result<bahn_nlp::Solver> {
        Ok(bahn_nlp::Solver::new(self, settings)?)
    }
    /// The refined problem and the start of its re-solve from `result`.
    fn refined(
        &self,
        change: Refinement,
        found: &Self::Findings,
        result: &SolveResult,
        settings: &RefineSettings,
    ) -> Result<(Self, WarmStart)>;
}

/// Solves `problem` (from `initial`, or its own initial point) with the settings' solver, then
/// [`refine_plan`].
pub(crate) fn solve_and_refine<P: Refinable>(
    mut problem: P,
    initial: Option<&[f64]>,
    settings: &RefineSettings,
) -> Result<AdmissiblePlan<P>> {
    // (the callers check the settings before they build the problem)
    if let Some(w0) = initial {
        problem.set_start(w0)?;
    }
    let result = problem.new_solver(settings.solver.clone())?.solve(&problem);
    refine_plan(problem, result, settings)
}

/// The refinement loop of [`refine_admissible`], [`crate::refine_admissible_state_space`] and
/// [`crate::refine_admissible_single_shooting`].
pub(crate) fn refine_plan<P: Refinable>(
    mut problem: P,
    mut result: SolveResult,
    settings: &RefineSettings,
) -> Result<AdmissiblePlan<P>> {
    settings.validate()?;
    check_result(&problem, &result, settings.solver.constr_viol_tol)?;
    let mut total_iterations = result.iterations;
    let mut solve_time = result.timings.total.as_secs_f64();
    let mut history = Vec::new();
    let mut solver_settings = settings.solver.clone();
    let (report, stop) = loop {
        let (report, found) = problem.verify_plan(&result.w, settings)?;
        let stop = if result.status != SolveStatus::Solved {
            RefineStop::NotSolved
        } else if report.admissible {
            RefineStop::Verified
        } else if !settings.refine {
            RefineStop::Disabled
        } else if history.len() >= settings.max_rounds {
            RefineStop::RoundLimit
        } else {
            match problem.next_change(
                &result.w,
                (&report, &found),
                settings,
                solver_settings.tol,
                &history,
            ) {
                Ok(change) => {
                    let worst = largest_violation(&report);
                    if let Refinement::Tolerance { to, .. } = change {
                        solver_settings.tol = to;
                        solver_settings.constr_viol_tol = solver_settings.constr_viol_tol.min(to);
                    }
                    let (next, warm) = problem.refined(change, &found, &result, settings)?;
                    let (next_result, iterations, time, cold_retry) =
                        warm_resolve(&next, &warm, || next.new_solver(solver_settings.clone()))?;
                    solve_time += time;
                    total_iterations += iterations;
                    history.push(RefineRound {
                        worst,
                        change,
                        iterations,
                        status: next_result.status,
                        objective: next_result.objective,
                        cold_retry,
                    });
                    if next_result.status != SolveStatus::Solved {
                        // nothing computed is lost: the last solved plan, with the failed
                        // round in the history
                        break (report, RefineStop::ResolveFailed);
                    }
                    problem = next;
                    result = next_result;
                    continue;
                }
                Err(v) => RefineStop::NoRemedy(v),
            }
        };
        break (report, stop);
    };
    Ok(AdmissiblePlan {
        problem,
        result,
        report,
        stop,
        rounds: history.len(),
        history,
        total_iterations,
        solve_time,
    })
}

/// The largest violation of an inadmissible report (a report without any is admissible, so
/// the placeholder never shows).
pub(crate) fn largest_violation(report: &VerificationReport) -> Violation {
    report.worst().cloned().unwrap_or_else(|| Violation {
        kind: "none".into(),
        worst: f64::NEG_INFINITY,
        time: 0.0,
        index: 0,
    })
}

/// `result` has the sizes of `problem`'s variables and rows (a result of another problem is an
/// error, not an index out of range), and a result marked solved satisfies `problem`'s
/// constraints and bounds at its parameters within `100 · constr_viol_tol` (a result of
/// another problem of the same shape, or of other parameters, is an error too, not a plan to
/// refine).
pub(crate) fn check_result<P: Problem>(
    problem: &P,
    result: &SolveResult,
    constr_viol_tol: f64,
) -> Result<()> {
    check_result_sizes(problem, result)?;
    if result.status != SolveStatus::Solved {
        return Ok(());
    }
    let (n, m) = (problem.num_variables(), problem.num_constraints());
    let (mut wl, mut wu, mut gl, mut gu) = (vec![0.0; n], vec![0.0; n], vec![0.0; m], vec![0.0; m]);
    problem.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
    let mut p = vec![0.0; problem.num_parameters()];
    problem.nominal_parameters(&mut p);
    let mut g = vec![0.0; m];
    problem.constraints(&result.w, &p, &mut g);
    let rows = (0..m)
        .map(|r| (r, (gl[r] - g[r]).max(g[r] - gu[r])))
        .chain((0..n).map(|j| (m + j, (wl[j] - result.w[j]).max(result.w[j] - wu[j]))));
    let limit = 100.0 * constr_viol_tol;
    for (row, violation) in rows {
        if !(violation <= limit) {
            return Err(OcpError::ResultNotOfProblem { row, violation });
        }
    }
    Ok(())
}

/// The size checks of [`check_result`].
fn check_result_sizes<P: Problem>(problem: &P, result: &SolveResult) -> Result<()> {
    for (what, got, expected) in [
        ("result.w", result.w.len(), problem.num_variables()),
        (
            "result.lambda",
            result.lambda.len(),
            problem.num_constraints(),
        ),
    ] {
        if got != expected {
            return Err(OcpError::DimensionMismatch {
                what,
                expected,
                got,
            });
        }
    }
    Ok(())
}

/// The re-solve of a refinement round: from `warm`, and when that fails once more from its
/// primal point with fresh multipliers and the default barrier (a warm start can stall near the
/// old active set). Returns the result, the iterations and wall time (s) of both attempts, and
/// whether the retry ran. `solver` makes a solver for `problem`.
pub(crate) fn warm_resolve<P: Problem>(
    problem: &P,
    warm: &WarmStart,
    mut solver: impl FnMut() -> Result<bahn_nlp::Solver>,
) -> Result<(SolveResult, usize, f64, bool)> {
    let mut result = solver()?.solve_warm(problem, warm)?;
    let mut iterations = result.iterations;
    let mut time = result.timings.total.as_secs_f64();
    let retry = result.status != SolveStatus::Solved;
    if retry {
        let cold = WarmStart {
            w: warm.w.clone(),
            ..Default::default()
        };
        result = solver()?.solve_warm(problem, &cold)?;
        iterations += result.iterations;
        time += result.timings.total.as_secs_f64();
    }
    Ok((result, iterations, time, retry))
}

/// Multipliers of `old` carried to `new`, which has the same rows plus extra check points
/// appended to every path constraint's block (new rows get 0).
fn map_multipliers(
    old: &SplineProblem,
    new: &SplineProblem,
    lambda: &[f64],
    old_nch: usize,
) -> Vec<f64> {
    let mut out = vec![0.0; new.num_constraints()];
    let ob = old.row_blocks();
    let nb = new.row_blocks();
    let new_nch = new.check_points().len();
    for ((name, o0, oc), (_, n0, _)) in ob.iter().zip(&nb) {
        if name.starts_with("path ") {
            // Block = check point major, outputs fastest; the old points come first.
            let m = oc / old_nch.max(1);
            let _ = new_nch;
            out[*n0..*n0 + old_nch * m].copy_from_slice(&lambda[*o0..*o0 + old_nch * m]);
        } else {
            out[*n0..*n0 + oc].copy_from_slice(&lambda[*o0..*o0 + oc]);
        }
    }
    out
}
