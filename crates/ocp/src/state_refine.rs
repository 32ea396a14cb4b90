//! State-space plans you can trust: verify a [`StateSpaceProblem`] solution with
//! [`verify_state_space`] and refine the transcription until it passes.
//!
//! A state-space transcription is exact only at its nodes and only up to its integration
//! error. [`verify_state_space`] measures both on a fine grid; [`refine_admissible_state_space`]
//! acts on what it finds, one change per round, and re-solves:
//!
//! * `state` exceeded between the nodes: twice the intervals (the bounds then hold at the new
//!   nodes);
//! * `dynamics` exceeded (the integration error on an interval plus, at its end, the defect the
//!   solver left): when the largest defect is at least half of it, the solver's tolerances a
//!   hundredfold tighter (down to 1e-13); else multiple shooting takes twice the RK4 steps per
//!   interval (up to [`RefineSettings::max_substeps`], then twice the intervals), collocation
//!   twice the intervals;
//! * only `terminal` exceeded (the open-loop re-simulation misses the terminal conditions): the
//!   miss is the amplification of either the defects or the integration error. Multiple
//!   shooting tells them apart by its own open loop (its RK4 steps from the first node), which
//!   misses by the defects' part alone; collocation by the largest defect against half the
//!   `dynamics` value. Defects: a tighter solve; integration error: as for `dynamics`. When the
//!   last tightening round did not halve the miss, tightening waits until a later round has
//!   halved it; a finer integration that did not halve it is followed by a tightening.
//!
//! The re-solves start warm. With more RK4 steps or a tighter tolerance, the variables and rows
//! stay the same and the previous primal-dual solution carries over at the barrier
//! [`RefineSettings::warm_mu`]. With twice the intervals, the start is the previous trajectory
//! sampled at the new nodes ([`StateSpaceProblem::trajectory`]: states, inputs and the
//! duration) and its multipliers carried to the new rows (a defect's multiplier approximates
//! the costate at its interval's end). A warm re-solve that fails is retried once from the same
//! primal point with fresh multipliers and the default barrier; when that fails too, the last
//! solved plan is returned with the failed round last in its history.
//!
//! Inputs that the specification fixes to zero stay zero: a shooting interval's two halves, a
//! collocation node and, between two such nodes, the new node. The input bounds cannot be
//! exceeded between the nodes (held or linear inputs within box bounds), so an `input`
//! violation is the solver's and is reported, not refined.
//!
//! On an unstable system the open-loop test is demanding: the Furuta swing-up by multiple
//! shooting reaches it (128 RK4 steps per interval, tolerance 1e-10), Hermite–Simpson ends at
//! 3200 intervals with a miss of 7.9e-5 (4.5e-5 at 12800) and trapezoidal collocation with one
//! of about 6, both reported as not admissible.

use bahn_nlp::{Problem, SolveResult, WarmStart};

use crate::error::Result;
use crate::shooting::{StateSpaceProblem, StateSpaceSpec, StateTranscription};
use crate::single::{SingleShootingProblem, SingleShootingSpec};
use crate::state_trajectory::{terminal_miss, verify_single_shooting, verify_state_space};
use crate::statespace::{Rk4, StateSpace};
use crate::verify::{
    AdmissiblePlan, Refinable, RefineRound, RefineSettings, Refinement, VerificationReport,
    Violation, largest_violation, refine_plan, relative_excess, solve_and_refine, violated_points,
};

/// The tightest solver tolerance a [`Refinement::Tolerance`] round asks for.
const MIN_TOL: f64 = 1e-13;

/// Solves `spec` (from `initial` variables, or the problem's own initial point), then
/// [`refine_admissible_state_space`]. The result says honestly whether the plan is admissible
/// ([`AdmissiblePlan::is_admissible`]); a failed solve is returned as such.
///
/// # Errors
/// Invalid specification or settings.
///
/// ```
/// # use bahn_ocp::*;
/// # #[derive(Clone, Debug)] struct DoubleIntegrator;
/// # impl StateSpace for DoubleIntegrator {
/// #     type Scratch<S: nalgebra::RealField + Copy> = ();
/// #     fn num_states(&self) -> usize { 2 }
/// #     fn num_inputs(&self) -> usize { 1 }
/// #     fn scratch<S: nalgebra::RealField + Copy>(&self) {}
/// #     fn rhs<S: nalgebra::RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) { xd[0] = x[1]; xd[1] = u[0]; }
/// # }
/// // trapezoidal collocation is second order: at N = 5 its input, re-simulated, misses x(1) = 1
/// // by 3.7 %; refined to 160 intervals, by 3.9e-5
/// let mut spec = StateSpaceSpec::new(DoubleIntegrator, StateTranscription::Trapezoidal, 5, Duration::Fixed(1.0));
/// spec.initial_state = vec![0.0, 0.0];
/// spec.terminal_state = vec![(0, 1.0), (1, 0.0)];
/// spec.input_weight = 1.0;
/// let settings = RefineSettings { verify: VerifySettings { tolerance: 1e-4, ..Default::default() }, ..Default::default() };
/// let plan = solve_admissible_state_space(spec, None, &settings)?;
/// assert!(plan.is_admissible());
/// assert!(plan.problem.spec().intervals > 5);
/// assert!(matches!(plan.history[0].change, Refinement::Intervals { from: 5, to: 10 }));
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn solve_admissible_state_space<M: StateSpace + Clone + 'static>(
    spec: StateSpaceSpec<M>,
    initial: Option<&[f64]>,
    settings: &RefineSettings,
) -> Result<AdmissiblePlan<StateSpaceProblem<M>>> {
    settings.validate()?;
    solve_and_refine(StateSpaceProblem::new(spec)?, initial, settings)
}

/// Verifies a solution of `problem` ([`verify_state_space`]) and refines the transcription
/// until the verifier passes (see the module documentation of `state_refine` for the rule of
/// each round, in the crate README): more RK4 steps per multiple-shooting interval, or twice
/// the intervals, each followed by a re-solve. A `result` that is not [`bahn_nlp::SolveStatus::Solved`]
/// is verified and returned unrefined. Stops when the plan verifies, when only an `input`
/// violation is left (no refinement addresses it), when the next change would exceed
/// [`RefineSettings::max_substeps`] and [`RefineSettings::max_intervals`], or after
/// [`RefineSettings::max_rounds`]. When a re-solve fails, the last solved plan is returned
/// (nothing computed is lost) with the failed round as the last entry of
/// [`AdmissiblePlan::history`]. [`AdmissiblePlan::is_admissible`] tells whether the
/// plan passed, and the history what each round did. With [`RefineSettings::refine`] `false`
/// the plan is only verified.
///
/// The rounds of a failed re-solve are counted in [`AdmissiblePlan::rounds`]; the plan's
/// `problem` and `result` are then those before it.
///
/// # Errors
/// Invalid settings; a solution the verifier cannot read; a refined problem that cannot be
/// built.
///
/// ```
/// # use bahn_ocp::*;
/// # #[derive(Clone, Debug)] struct DoubleIntegrator;
/// # impl StateSpace for DoubleIntegrator {
/// #     type Scratch<S: nalgebra::RealField + Copy> = ();
/// #     fn num_states(&self) -> usize { 2 }
/// #     fn num_inputs(&self) -> usize { 1 }
/// #     fn scratch<S: nalgebra::RealField + Copy>(&self) {}
/// #     fn rhs<S: nalgebra::RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) { xd[0] = x[1]; xd[1] = u[0]; }
/// # }
/// let mut spec = StateSpaceSpec::new(DoubleIntegrator, StateTranscription::Trapezoidal, 5, Duration::Fixed(1.0));
/// spec.initial_state = vec![0.0, 0.0];
/// spec.terminal_state = vec![(0, 1.0), (1, 0.0)];
/// spec.input_weight = 1.0;
/// let problem = StateSpaceProblem::new(spec)?;
/// let result = bahn_nlp::Solver::new(&problem, Default::default())?.solve(&problem);
/// let only_verify = RefineSettings { refine: false, ..Default::default() };
/// let plan = refine_admissible_state_space(problem, result, &only_verify)?;
/// assert!(!plan.is_admissible() && plan.history.is_empty());
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn refine_admissible_state_space<M: StateSpace + Clone + 'static>(
    problem: StateSpaceProblem<M>,
    result: SolveResult,
    settings: &RefineSettings,
) -> Result<AdmissiblePlan<StateSpaceProblem<M>>> {
    refine_plan(problem, result, settings)
}

/// The largest value of `kind` in `report` (−∞ when absent).
fn worst_of(report: &VerificationReport, kind: &str) -> f64 {
    report
        .violations
        .iter()
        .find(|v| v.kind == kind)
        .map_or(f64::NEG_INFINITY, |v| v.worst)
}

/// The tightening round after a solve with tolerance `tol` (`None` at [`MIN_TOL`]).
fn tighter(tol: f64) -> Option<Refinement> {
    (tol > MIN_TOL).then(|| Refinement::Tolerance {
        from: tol,
        to: (tol * 1e-2).max(MIN_TOL),
    })
}

/// The change for an open-loop terminal miss `miss` that is all that is left: `tighter` when
/// the defects (the solver's residuals) are its larger source (`defects_first`), else `finer`;
/// but the last tightening round in `history`, when it did not halve the miss, rules
/// tightening out until a later round halves it, and a last round of finer integration that
/// did not halve it is followed by a tightening.
fn terminal_change(
    defects_first: bool,
    tighter: Option<Refinement>,
    finer: Option<Refinement>,
    history: &[RefineRound],
    miss: f64,
) -> Option<Refinement> {
    let after = |i: usize| match history.get(i + 1) {
        Some(r) if r.worst.kind == "terminal" => r.worst.worst,
        Some(_) => f64::NEG_INFINITY,
        None => miss,
    };
    let stalled = |i: usize| {
        let r = &history[i];
        r.worst.kind == "terminal" && after(i) > 0.5 * r.worst.worst
    };
    let is_tightening = |r: &RefineRound| matches!(r.change, Refinement::Tolerance { .. });
    // the ban holds until a later round halves the miss (the defects may dominate again)
    let tightening_stalled = history
        .iter()
        .rposition(is_tightening)
        .is_some_and(|i| stalled(i) && (i + 1..history.len()).all(stalled));
    let integration_stalled = history
        .last()
        .is_some_and(|r| !is_tightening(r) && stalled(history.len() - 1));
    if !tightening_stalled && (defects_first || integration_stalled) {
        tighter.or(finer)
    } else {
        finer
    }
}

impl<M: StateSpace + Clone + 'static> Refinable for StateSpaceProblem<M> {
    type Findings = ();

    fn verify_plan(
        &self,
        w: &[f64],
        settings: &RefineSettings,
    ) -> Result<(VerificationReport, ())> {
        Ok((verify_state_space(self, w, &settings.verify)?, ()))
    }

    fn set_start(&mut self, w: &[f64]) -> Result<()> {
        self.set_initial_point(w)
    }

    fn next_change(
        &self,
        w: &[f64],
        (report, _): (&VerificationReport, &()),
        settings: &RefineSettings,
        tol: f64,
        history: &[RefineRound],
    ) -> std::result::Result<Refinement, Violation> {
        next_refinement(self, w, report, settings, tol, history)
            .ok_or_else(|| largest_violation(report))
    }

    fn refined(
        &self,
        change: Refinement,
        _: &(),
        result: &SolveResult,
        settings: &RefineSettings,
    ) -> Result<(Self, WarmStart)> {
        let mut spec = self.spec().clone();
        // same variables and rows: the whole primal-dual point carries over
        let same_rows = || WarmStart::from_result(result, Some(settings.warm_mu));
        Ok(match change {
            Refinement::Substeps { to, .. } => {
                spec.transcription = StateTranscription::MultipleShooting { substeps: to };
                (StateSpaceProblem::new(spec)?, same_rows())
            }
            Refinement::Intervals { to, .. } => {
                spec.zero_inputs = doubled_zero_inputs(&spec);
                spec.intervals = to;
                let next = StateSpaceProblem::new(spec)?;
                let warm = WarmStart {
                    w: resampled(self, &next, &result.w)?,
                    lambda: Some(doubled_multipliers(self, &next, &result.lambda)),
                    mu: Some(settings.warm_mu),
                    ..Default::default()
                };
                (next, warm)
            }
            Refinement::Tolerance { .. } | Refinement::CheckPoints { .. } => {
                (StateSpaceProblem::new(spec)?, same_rows())
            }
        })
    }
}

impl<M: StateSpace + Clone + 'static> Refinable for SingleShootingProblem<M> {
    /// New input check instants (s) where the limits are exceeded.
    type Findings = Vec<f64>;

    fn verify_plan(
        &self,
        a: &[f64],
        settings: &RefineSettings,
    ) -> Result<(VerificationReport, Vec<f64>)> {
        let report = verify_single_shooting(self, a, &settings.verify)?;
        let input = worst_of(&report, "input") > settings.verify.tolerance;
        let added = if input {
            new_check_points(self, a, settings)
        } else {
            Vec::new()
        };
        Ok((report, added))
    }

    fn set_start(&mut self, a: &[f64]) -> Result<()> {
        self.set_initial_point(a)
    }

    fn next_change(
        &self,
        a: &[f64],
        (report, added): (&VerificationReport, &Vec<f64>),
        settings: &RefineSettings,
        tol: f64,
        history: &[RefineRound],
    ) -> std::result::Result<Refinement, Violation> {
        next_single_refinement(self, a, report, added, settings, tol, history)
            .ok_or_else(|| largest_violation(report))
    }

    fn refined(
        &self,
        change: Refinement,
        added: &Vec<f64>,
        result: &SolveResult,
        settings: &RefineSettings,
    ) -> Result<(Self, WarmStart)> {
        let mut spec = self.spec().clone();
        let mut warm = WarmStart::from_result(result, Some(settings.warm_mu));
        match change {
            Refinement::Substeps { to, .. } => spec.steps = to,
            Refinement::CheckPoints { .. } => {
                // rows: the terminal conditions, then (check point, input), the new check
                // points last (their multipliers start at 0)
                let nu = spec.model.num_inputs();
                let mut lambda = result.lambda.clone();
                lambda.resize(lambda.len() + added.len() * nu, 0.0);
                warm.lambda = Some(lambda);
                spec.extra_check_points.extend_from_slice(added);
            }
            Refinement::Intervals { .. } | Refinement::Tolerance { .. } => {}
        }
        Ok((SingleShootingProblem::new(spec)?, warm))
    }
}

/// The change for an inadmissible single-shooting plan `a`, `None` when none within the
/// settings' caps addresses its violations.
fn next_single_refinement<M: StateSpace + Clone + 'static>(
    problem: &SingleShootingProblem<M>,
    a: &[f64],
    report: &VerificationReport,
    added: &[f64],
    settings: &RefineSettings,
    tol: f64,
    history: &[RefineRound],
) -> Option<Refinement> {
    let spec = problem.spec();
    let worst = |kind: &str| worst_of(report, kind);
    let exceeded = |kind: &str| worst(kind) > settings.verify.tolerance;
    if exceeded("input") {
        let from = spec.check_points + spec.extra_check_points.len();
        let added = added.len();
        if added > 0 && from + added <= settings.max_intervals {
            return Some(Refinement::CheckPoints {
                from,
                to: from + added,
            });
        }
        // every violated instant is checked already: the excess is the solver's
        if added == 0
            && let Some(t) = tighter(tol)
        {
            return Some(t);
        }
    }
    let steps = spec.steps;
    let cap = settings.max_intervals.saturating_mul(settings.max_substeps);
    let finer = (steps.saturating_mul(2) <= cap).then_some(Refinement::Substeps {
        from: steps,
        to: 2 * steps,
    });
    if exceeded("dynamics") {
        return finer;
    }
    if !exceeded("terminal") {
        return None;
    }
    // the transcription's own x(T) misses by the solver's residual alone (`a` is this
    // problem's solution, of its length, so `terminal_state` does not fail)
    let own_miss = terminal_miss(&spec.terminal_state, &problem.terminal_state(a).ok()?);
    let defects_first = own_miss >= 0.5 * worst("terminal");
    terminal_change(
        defects_first,
        tighter(tol),
        finer,
        history,
        worst("terminal"),
    )
}

/// New input check instants for the coefficients `a` (s): in every arc of the verifier's grid
/// where a limit is exceeded, its largest excess, both ends and every fourth instant between
/// (as the spline refinement), without the instants already checked.
fn new_check_points<M: StateSpace + 'static>(
    problem: &SingleShootingProblem<M>,
    a: &[f64],
    settings: &RefineSettings,
) -> Vec<f64> {
    let spec = problem.spec();
    let nu = spec.model.num_inputs();
    let g = settings.verify.grid_points.max(2);
    let t_end = spec.duration;
    let times: Vec<f64> = (0..g).map(|k| t_end * k as f64 / (g - 1) as f64).collect();
    let mut u = vec![0.0; nu];
    let profile: Vec<f64> = times
        .iter()
        .map(|&t| {
            if problem.input(a, t, &mut u).is_err() {
                return f64::NEG_INFINITY;
            }
            (0..nu)
                .map(|j| relative_excess(u[j], spec.input_lower[j], spec.input_upper[j]))
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    let c = spec.check_points.max(2);
    let known = |t: f64| {
        (0..c).any(|j| (t_end * j as f64 / (c - 1) as f64 - t).abs() < 1e-12)
            || spec
                .extra_check_points
                .iter()
                .any(|&e| (e - t).abs() < 1e-12)
    };
    violated_points(&times, &profile, settings.verify.tolerance)
        .into_iter()
        .filter(|&t| !known(t))
        .collect()
}

/// [`solve_admissible_state_space`] for single shooting: solves `spec` (from `initial`
/// coefficients, or the problem's own initial point), then
/// [`refine_admissible_single_shooting`].
///
/// # Errors
/// Invalid specification or settings.
///
/// ```
/// # use bahn_ocp::*;
/// # #[derive(Clone, Debug)] struct DoubleIntegrator;
/// # impl StateSpace for DoubleIntegrator {
/// #     type Scratch<S: nalgebra::RealField + Copy> = ();
/// #     fn num_states(&self) -> usize { 2 }
/// #     fn num_inputs(&self) -> usize { 1 }
/// #     fn scratch<S: nalgebra::RealField + Copy>(&self) {}
/// #     fn rhs<S: nalgebra::RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) { xd[0] = x[1]; xd[1] = u[0]; }
/// # }
/// // u = a (1 − cos 2πt) reaches x(1) = (a/2, a); 10 RK4 steps integrate it to 1.7e-5, 40 to 7e-8
/// let mut spec = SingleShootingSpec::new(DoubleIntegrator, InputBasis::CosineSeries { terms: 1 }, 1.0, 10);
/// spec.initial_state = vec![0.0, 0.0];
/// spec.terminal_state = vec![(1, 2.0)];
/// let plan = solve_admissible_single_shooting(spec, None, &RefineSettings::default())?;
/// assert!(plan.is_admissible());
/// assert_eq!(plan.history[0].change, Refinement::Substeps { from: 10, to: 20 });
/// assert!((plan.result.w[0] - 2.0).abs() < 1e-6);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn solve_admissible_single_shooting<M: StateSpace + Clone + 'static>(
    spec: SingleShootingSpec<M>,
    initial: Option<&[f64]>,
    settings: &RefineSettings,
) -> Result<AdmissiblePlan<SingleShootingProblem<M>>> {
    settings.validate()?;
    solve_and_refine(SingleShootingProblem::new(spec)?, initial, settings)
}

/// [`refine_admissible_state_space`] for single shooting: verifies a solution with
/// [`verify_single_shooting`] and refines until it passes, one change per round. Input limits
/// exceeded between the check points: check instants added at each violated arc's largest
/// excess, its ends and every fourth grid instant between
/// ([`SingleShootingSpec::extra_check_points`], [`Refinement::CheckPoints`]; at most
/// [`RefineSettings::max_intervals`] check points), or a tighter solve when every violated
/// instant is checked already (the excess is the solver's; beyond the cap the other kinds are
/// refined as if the input limits held); integration error: twice the RK4 steps (at most `max_intervals · max_substeps`); an open-loop terminal
/// miss: a hundredfold tighter solve when the problem's own `x(T)` misses by at least half of
/// it, else more steps (with the stall rules of the state-space refinement). The coefficients
/// stay the variables, so every re-solve starts from the previous primal-dual solution
/// (multipliers of new check points 0).
///
/// # Errors
/// Invalid settings; a solution the verifier cannot read; a refined problem that cannot be
/// built.
///
/// ```
/// # use bahn_ocp::*;
/// # #[derive(Clone, Debug)] struct DoubleIntegrator;
/// # impl StateSpace for DoubleIntegrator {
/// #     type Scratch<S: nalgebra::RealField + Copy> = ();
/// #     fn num_states(&self) -> usize { 2 }
/// #     fn num_inputs(&self) -> usize { 1 }
/// #     fn scratch<S: nalgebra::RealField + Copy>(&self) {}
/// #     fn rhs<S: nalgebra::RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) { xd[0] = x[1]; xd[1] = u[0]; }
/// # }
/// // |u(t)| ≤ 3 checked at t = 0, 1 only: the optimum without limits, u = 2 − cos 2πt − cos 4πt,
/// // peaks at 3.125 in between
/// let mut spec = SingleShootingSpec::new(DoubleIntegrator, InputBasis::CosineSeries { terms: 2 }, 1.0, 200);
/// spec.initial_state = vec![0.0, 0.0];
/// spec.terminal_state = vec![(1, 2.0)];
/// (spec.input_lower, spec.input_upper, spec.check_points) = (vec![-3.0], vec![3.0], 2);
/// let problem = SingleShootingProblem::new(spec)?;
/// let result = bahn_nlp::Solver::new(&problem, Default::default())?.solve(&problem);
/// let plan = refine_admissible_single_shooting(problem, result, &RefineSettings::default())?;
/// assert!(plan.is_admissible());
/// assert!(matches!(plan.history[0].change, Refinement::CheckPoints { from: 2, .. }));
/// assert!(!plan.problem.spec().extra_check_points.is_empty());
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn refine_admissible_single_shooting<M: StateSpace + Clone + 'static>(
    problem: SingleShootingProblem<M>,
    result: SolveResult,
    settings: &RefineSettings,
) -> Result<AdmissiblePlan<SingleShootingProblem<M>>> {
    refine_plan(problem, result, settings)
}

/// The change for the violations of `report` on `problem`'s solution `w` (see the module
/// documentation), `None` when no change within the settings' caps can address them. `tol` is
/// the solver tolerance of the solve that gave `w`, `history` the rounds that led to it.
fn next_refinement<M: StateSpace + 'static>(
    problem: &StateSpaceProblem<M>,
    w: &[f64],
    report: &VerificationReport,
    settings: &RefineSettings,
    tol: f64,
    history: &[RefineRound],
) -> Option<Refinement> {
    let spec = problem.spec();
    let worst = |kind: &str| worst_of(report, kind);
    let exceeded = |kind: &str| worst(kind) > settings.verify.tolerance;
    let n = spec.intervals;
    let intervals = (n.saturating_mul(2) <= settings.max_intervals)
        .then_some(Refinement::Intervals { from: n, to: 2 * n });
    if exceeded("state") {
        return intervals;
    }
    let finer = match spec.transcription {
        StateTranscription::MultipleShooting { substeps } => (substeps.saturating_mul(2)
            <= settings.max_substeps)
            .then_some(Refinement::Substeps {
                from: substeps,
                to: 2 * substeps,
            })
            .or(intervals),
        StateTranscription::Trapezoidal | StateTranscription::HermiteSimpson => intervals,
    };
    // the `dynamics` value at an interval's end includes the defect the solver left
    // (evaluated only when a kind it decides is exceeded)
    let defect = || largest_defect(problem, w);
    if exceeded("dynamics") {
        return if defect() >= 0.5 * worst("dynamics") {
            tighter(tol).or(finer)
        } else {
            finer
        };
    }
    if !exceeded("terminal") {
        return None;
    }
    // Only the open-loop terminal miss is left: the amplification of the defects the solver
    // leaves (tighten it) or of the integration error (integrate more finely). Multiple
    // shooting tells them apart by its own open loop, which misses by the defects' part
    // alone; collocation by the larger of the two sources, both amplified alike.
    let defects_first = match spec.transcription {
        StateTranscription::MultipleShooting { .. } => {
            own_terminal_miss(problem, w) >= 0.5 * worst("terminal")
        }
        _ => defect() >= 0.5 * worst("dynamics"),
    };
    terminal_change(
        defects_first,
        tighter(tol),
        finer,
        history,
        worst("terminal"),
    )
}

/// The largest defect residual of `w`, `|d_i| / max(1, |x_{k+1,i}|)` over the intervals `k`
/// (the measure of the verifier's `dynamics` kind).
fn largest_defect<M: StateSpace + 'static>(problem: &StateSpaceProblem<M>, w: &[f64]) -> f64 {
    let spec = problem.spec();
    let nx = spec.model.num_states();
    let mut c = vec![0.0; problem.num_constraints()];
    problem.constraints(w, &[], &mut c);
    let mut worst = f64::NEG_INFINITY;
    for k in 0..spec.intervals {
        for i in 0..nx {
            let scale = w[problem.state_index(k + 1, i)].abs().max(1.0);
            worst = worst.max(c[k * nx + i].abs() / scale);
        }
    }
    worst
}

/// The largest terminal miss of multiple shooting's own open loop: the held inputs of `w`
/// integrated from its first node with the transcription's RK4 steps, measured as the
/// verifier's `terminal` kind.
fn own_terminal_miss<M: StateSpace + 'static>(problem: &StateSpaceProblem<M>, w: &[f64]) -> f64 {
    let spec = problem.spec();
    let m = &spec.model;
    let StateTranscription::MultipleShooting { substeps } = spec.transcription else {
        return f64::NEG_INFINITY;
    };
    let n = spec.intervals;
    let h = problem.duration(w) / (n * substeps) as f64;
    let mut rk = Rk4::<M, f64>::new(m);
    let mut u = vec![0.0; m.num_inputs()];
    for i in 0..m.num_states() {
        rk.x[i] = w[problem.state_index(0, i)];
    }
    for k in 0..n {
        for (j, uj) in u.iter_mut().enumerate() {
            *uj = w[problem.input_index(k, j)];
        }
        for _ in 0..substeps {
            rk.step(m, &u, h);
        }
    }
    terminal_miss(&spec.terminal_state, &rk.x)
}

/// Multipliers of `next` (`old`'s specification on twice the intervals) from `old`'s
/// `lambda`. A defect row's multiplier approximates the costate at its interval's end: the
/// second half of an old interval keeps it, the first half takes the mean with the interval
/// before. The initial and terminal rows keep theirs. A zero-input row's multiplier is the
/// input's share of `∫` terms proportional to the interval length: half of the old one on each
/// half of a shooting interval, half at a collocation node; a new collocation node between two
/// zero nodes takes the mean of their halves.
fn doubled_multipliers<M: StateSpace + 'static>(
    old: &StateSpaceProblem<M>,
    next: &StateSpaceProblem<M>,
    lambda: &[f64],
) -> Vec<f64> {
    let (os, ns) = (old.spec(), next.spec());
    let (nx, nu) = (os.model.num_states(), os.model.num_inputs());
    let n_old = os.intervals;
    let mut out = vec![0.0; next.num_constraints()];
    for k in 0..n_old {
        for i in 0..nx {
            let this = lambda[k * nx + i];
            let before = if k > 0 {
                lambda[(k - 1) * nx + i]
            } else {
                this
            };
            out[2 * k * nx + i] = 0.5 * (this + before);
            out[(2 * k + 1) * nx + i] = this;
        }
    }
    let fixed = os.initial_state.len() + os.terminal_state.len();
    let (o0, n0) = (n_old * nx, 2 * n_old * nx);
    out[n0..n0 + fixed].copy_from_slice(&lambda[o0..o0 + fixed]);
    // the multiplier of old zero input `k`, input `j`: the sum over its rows (a duplicate
    // entry splits it between them; the doubled list has each entry once)
    let old_zero = |k: usize, j: usize| -> Option<f64> {
        let rows = os.zero_inputs.iter().enumerate().filter(|&(_, &z)| z == k);
        rows.map(|(p, _)| lambda[o0 + fixed + p * nu + j])
            .reduce(|a, b| a + b)
    };
    let collocation = os.transcription.is_collocation();
    for (r, &k) in ns.zero_inputs.iter().enumerate() {
        for j in 0..nu {
            let src = if collocation && k % 2 == 1 {
                [old_zero(k / 2, j), old_zero(k / 2 + 1, j)]
            } else {
                [old_zero(k / 2, j), None]
            };
            let found: Vec<f64> = src.into_iter().flatten().collect();
            out[n0 + fixed + r * nu + j] =
                0.5 * found.iter().sum::<f64>() / found.len().max(1) as f64;
        }
    }
    out
}

/// `spec.zero_inputs` on twice the intervals: a shooting interval `k` becomes `2k, 2k + 1`; a
/// collocation node `k` becomes `2k`, and the new node `2k + 1` between two zero nodes
/// `k, k + 1` is zero too (the linear input between them is).
fn doubled_zero_inputs<M>(spec: &StateSpaceSpec<M>) -> Vec<usize> {
    let zero = &spec.zero_inputs;
    let mut out = Vec::with_capacity(2 * zero.len());
    if spec.transcription.is_collocation() {
        for &k in zero {
            out.push(2 * k);
            if zero.contains(&(k + 1)) {
                out.push(2 * k + 1);
            }
        }
    } else {
        for &k in zero {
            out.extend([2 * k, 2 * k + 1]);
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// Variables of `next` (the same specification on more intervals) from the trajectory of
/// `old`'s variables `w`: states and inputs at `next`'s nodes, and the duration.
fn resampled<M: StateSpace + 'static>(
    old: &StateSpaceProblem<M>,
    next: &StateSpaceProblem<M>,
    w: &[f64],
) -> Result<Vec<f64>> {
    let traj = old.trajectory(w)?;
    let t_end = traj.duration();
    let spec = next.spec();
    let (nx, nu, n) = (
        spec.model.num_states(),
        spec.model.num_inputs(),
        spec.intervals,
    );
    let mut out = vec![0.0; next.num_variables()];
    let (mut x, mut u) = (vec![0.0; nx], vec![0.0; nu]);
    let inputs_at_last = spec.transcription.is_collocation();
    for k in 0..=n {
        let t = (t_end * k as f64 / n as f64).min(t_end);
        traj.sample(t, &mut x, &mut u)?;
        for (i, &v) in x.iter().enumerate() {
            out[next.state_index(k, i)] = v;
        }
        if k < n || inputs_at_last {
            for (j, &v) in u.iter().enumerate() {
                out[next.input_index(k, j)] = v;
            }
        }
    }
    if let Some(t) = next.duration_variable() {
        out[t] = t_end;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spline::Duration;
    use bahn_nlp::{SolveStatus, Solver};
    use nalgebra::RealField;

    #[derive(Clone, Debug)]
    struct DoubleIntegrator;

    impl StateSpace for DoubleIntegrator {
        type Scratch<S: RealField + Copy> = ();
        fn num_states(&self) -> usize {
            2
        }
        fn num_inputs(&self) -> usize {
            1
        }
        fn scratch<S: RealField + Copy>(&self) {}
        fn rhs<S: RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) {
            xd[0] = x[1];
            xd[1] = u[0];
        }
    }

    /// Rest to rest 0 → 1 in 1 s (or free `T` with a time weight), minimum `∫u² dt`.
    fn spec(
        transcription: StateTranscription,
        n: usize,
        zero: Vec<usize>,
        free: bool,
    ) -> StateSpaceSpec<DoubleIntegrator> {
        let duration = if free {
            Duration::Free {
                initial: 1.5,
                lower: 0.1,
                upper: 10.0,
            }
        } else {
            Duration::Fixed(1.0)
        };
        let mut s = StateSpaceSpec::new(DoubleIntegrator, transcription, n, duration);
        s.initial_state = vec![0.0, 0.0];
        s.terminal_state = vec![(0, 1.0), (1, 0.0)];
        s.zero_inputs = zero;
        s.input_weight = 1.0;
        s.time_weight = if free { 2.25 } else { 0.0 };
        s
    }

    fn solve(
        s: StateSpaceSpec<DoubleIntegrator>,
    ) -> (StateSpaceProblem<DoubleIntegrator>, SolveResult) {
        let p = StateSpaceProblem::new(s).unwrap();
        let tight = bahn_nlp::Settings {
            tol: 1e-12,
            ..Default::default()
        };
        let r = Solver::new(&p, tight).unwrap().solve(&p);
        assert_eq!(r.status, SolveStatus::Solved);
        (p, r)
    }

    const MS: StateTranscription = StateTranscription::MultipleShooting { substeps: 2 };

    #[test]
    fn zero_inputs_follow_the_doubled_grid() {
        let z = |t, zero: Vec<usize>| doubled_zero_inputs(&spec(t, 10, zero, false));
        // shooting intervals split in two
        assert_eq!(z(MS, vec![9, 0]), vec![0, 1, 18, 19]);
        // collocation nodes keep their place; a new node between two zero nodes is zero
        let hs = StateTranscription::HermiteSimpson;
        assert_eq!(z(hs, vec![10, 0]), vec![0, 20]);
        assert_eq!(z(hs, vec![0, 1, 5]), vec![0, 1, 2, 10]);
    }

    #[test]
    fn resampled_variables_follow_the_old_trajectory() {
        for (t, free) in [
            (MS, false),
            (MS, true),
            (StateTranscription::Trapezoidal, false),
            (StateTranscription::HermiteSimpson, true),
        ] {
            let (old, r) = solve(spec(t, 5, vec![], free));
            let next = StateSpaceProblem::new(spec(t, 10, vec![], free)).unwrap();
            let w = resampled(&old, &next, &r.w).unwrap();
            let traj = old.trajectory(&r.w).unwrap();
            let t_end = traj.duration();
            let (mut x, mut u) = (vec![0.0; 2], vec![0.0; 1]);
            for k in 0..=10 {
                traj.sample(t_end * k as f64 / 10.0, &mut x, &mut u)
                    .unwrap();
                for i in 0..2 {
                    let v = w[next.state_index(k, i)];
                    assert!((v - x[i]).abs() < 1e-12, "{t:?} node {k}: {v} vs {}", x[i]);
                    if k % 2 == 0 {
                        let node = r.w[old.state_index(k / 2, i)];
                        assert!((v - node).abs() < 1e-12, "{t:?} node {k}: {v} vs {node}");
                    }
                }
                if k < 10 || t.is_collocation() {
                    let v = w[next.input_index(k, 0)];
                    let expect = if t.is_collocation() {
                        u[0]
                    } else {
                        r.w[old.input_index(k / 2, 0)]
                    };
                    assert!(
                        (v - expect).abs() < 1e-12,
                        "{t:?} input {k}: {v} vs {expect}"
                    );
                }
            }
            if free {
                assert_eq!(w[w.len() - 1], r.w[r.w.len() - 1]);
            }
        }
    }

    /// The carried multipliers against those of a solve on the doubled grid: the costate is
    /// linear in `t` (`λ̇ = −∂H/∂x`), so the mean of two neighbours is its midpoint value.
    #[test]
    fn doubled_multipliers_approximate_the_refined_solution() {
        for (t, zero, zero2) in [
            (MS, vec![0, 19], vec![0, 1, 38, 39]),
            // a duplicate entry splits its multiplier between its rows
            (MS, vec![0, 19, 0], vec![0, 1, 38, 39]),
            (
                StateTranscription::HermiteSimpson,
                vec![0, 1, 20],
                vec![0, 1, 2, 40],
            ),
            (StateTranscription::Trapezoidal, vec![0, 20], vec![0, 40]),
        ] {
            let (old, r) = solve(spec(t, 20, zero, false));
            let (next, r2) = solve(spec(t, 40, zero2, false));
            let mapped = doubled_multipliers(&old, &next, &r.lambda);
            assert_eq!(mapped.len(), r2.lambda.len());
            let scale = r2.lambda.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            let nd = 40 * 2;
            let blocks = [
                ("defects", 0, nd),
                ("initial and terminal", nd, nd + 4),
                ("zero inputs", nd + 4, mapped.len()),
            ];
            for (what, a, b) in blocks {
                let worst = (a..b)
                    .map(|i| (mapped[i] - r2.lambda[i]).abs())
                    .fold(0.0, f64::max);
                // Zero-input rows: O(h) multipliers, compared on their own scale and coarsely
                // (a new collocation node between two zero nodes is interior, its neighbour at
                // the end is not: 0.25 against 0.37 for Hermite–Simpson). The discrete
                // costates themselves differ by up to 8 % between the two grids.
                let (s, within) = if what == "zero inputs" {
                    let s = (a..b).map(|i| r2.lambda[i].abs()).fold(0.0, f64::max);
                    (s, 0.4)
                } else {
                    (scale, 0.1)
                };
                assert!(worst <= within * s, "{t:?} {what}: {worst} of {s}");
            }
        }
    }
}
