//! Refinement of state-space plans until the verifier passes: closed forms on the double
//! integrator, and the Furuta swing-up against CasADi + Ipopt on the refined transcription
//! (`benches/peers/casadi_furuta.py --refined`).

use bahn_dynamics::DynamicModel;
use bahn_nlp::{Settings, SolveStatus, Solver};
use bahn_ocp::furuta::{self, StateTranscriptionChoice};
use bahn_ocp::*;

fn furuta_model() -> DynamicModel {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip").unwrap()
}

#[derive(Clone, Debug)]
struct DoubleIntegrator;

impl StateSpace for DoubleIntegrator {
    type Scratch<S: nalgebra::RealField + Copy> = ();
    fn num_states(&self) -> usize {
        2
    }
    fn num_inputs(&self) -> usize {
        1
    }
    fn scratch<S: nalgebra::RealField + Copy>(&self) {}
    fn rhs<S: nalgebra::RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) {
        xd[0] = x[1];
        xd[1] = u[0];
    }
}

fn settings(tolerance: f64) -> RefineSettings {
    RefineSettings {
        verify: VerifySettings {
            tolerance,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// Minimum `∫u² dt` from `(0, 2)` to `(0, −2)` in 1 s under `x₁ ≤ 0.45`: the unconstrained
/// optimum (`u = −4`) peaks at 0.5, so the bound is touched at `t = 0.5`, between the nodes for
/// odd `N`. Closed form: the cubic with `x(0.5) = 0.45`, `ẋ(0.5) = 0` on each half,
/// `u = −5.2 + 4.8 t`, `J = 2 ∫₀^½ u² dt = 16.48`.
fn touch_spec(transcription: StateTranscription, n: usize) -> StateSpaceSpec<DoubleIntegrator> {
    let mut spec = StateSpaceSpec::new(DoubleIntegrator, transcription, n, Duration::Fixed(1.0));
    spec.initial_state = vec![0.0, 2.0];
    spec.terminal_state = vec![(0, 0.0), (1, -2.0)];
    spec.state_upper = vec![0.45, f64::INFINITY];
    spec.input_weight = 1.0;
    spec
}

#[test]
fn state_bound_between_the_nodes_doubles_the_intervals() {
    for transcription in [
        StateTranscription::MultipleShooting { substeps: 1 },
        StateTranscription::HermiteSimpson,
    ] {
        // the unrefined plan exceeds the bound between the nodes by about 1 %
        let p = StateSpaceProblem::new(touch_spec(transcription, 7)).unwrap();
        let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
        assert_eq!(r.status, SolveStatus::Solved);
        let raw = verify_state_space(&p, &r.w, &Default::default()).unwrap();
        let state = raw.violations.iter().find(|v| v.kind == "state").unwrap();
        assert!(
            state.worst > 1e-3 && (state.time - 0.5).abs() < 0.05,
            "{state:?}"
        );

        let plan = refine_admissible_state_space(p, r, &settings(1e-6)).unwrap();
        assert!(plan.is_admissible(), "{transcription:?}: {:?}", plan.report);
        assert_eq!(plan.rounds, plan.history.len());
        assert!(plan.rounds >= 1);
        assert!(matches!(
            plan.history[0].change,
            Refinement::Intervals { from: 7, to: 14 }
        ));
        assert_eq!(plan.history[0].worst.kind, "state");
        let n = plan.problem.spec().intervals;
        assert!(n >= 14 && n.is_multiple_of(7));
        // the refined objective approaches the closed form (second order in h)
        let h = 1.0 / n as f64;
        let e = (plan.result.objective - 16.48).abs();
        assert!(
            e < 5.0 * h * h,
            "{transcription:?}: J = {}",
            plan.result.objective
        );
        assert!(plan.total_iterations > plan.history.iter().map(|r| r.iterations).sum());
    }
}

#[test]
fn collocation_integration_error_doubles_the_intervals() {
    // trapezoidal collocation is second order; rest to rest 0 → 1 in T, minimum ∫u² dt + w T
    // has J = 12/T³ + w T, optimal at T = (36/w)^(1/4) (2 s for w = 2.25). The free-T case
    // also fixes u(0) = 0, which every refinement must keep.
    for free in [false, true] {
        let duration = if free {
            Duration::Free {
                initial: 1.0,
                lower: 0.1,
                upper: 10.0,
            }
        } else {
            Duration::Fixed(1.0)
        };
        let mut spec = StateSpaceSpec::new(
            DoubleIntegrator,
            StateTranscription::Trapezoidal,
            5,
            duration,
        );
        spec.initial_state = vec![0.0, 0.0];
        spec.terminal_state = vec![(0, 1.0), (1, 0.0)];
        spec.input_weight = 1.0;
        if free {
            spec.zero_inputs = vec![0];
            spec.time_weight = 2.25;
        }
        let plan = solve_admissible_state_space(spec.clone(), None, &settings(1e-4)).unwrap();
        assert!(plan.is_admissible(), "{:?}", plan.report);
        let dynamics = plan.report.violations.iter().find(|v| v.kind == "dynamics");
        assert!(dynamics.unwrap().worst <= 1e-4);
        let mut n = 5;
        for round in &plan.history {
            assert_eq!(round.change, Refinement::Intervals { from: n, to: 2 * n });
            assert_eq!(round.status, SolveStatus::Solved);
            n *= 2;
        }
        assert!(n >= 20, "refined to {n} intervals only");
        assert_eq!(plan.problem.spec().intervals, n);
        // the chain of warm re-solves ends where a cold solve on the final grid does
        spec.intervals = n;
        let direct = StateSpaceProblem::new(spec).unwrap();
        let cold = Solver::new(&direct, Settings::default())
            .unwrap()
            .solve(&direct);
        let j = plan.result.objective;
        assert!(
            (j - cold.objective).abs() <= 1e-8 * j,
            "{j} vs {}",
            cold.objective
        );
        let w = &plan.result.w;
        if free {
            assert_eq!(plan.problem.spec().zero_inputs, vec![0]);
            assert!(w[plan.problem.input_index(0, 0)].abs() < 1e-12);
            let t = w[w.len() - 1];
            assert!((t - 2.0).abs() < 0.05, "T = {t}");
        } else {
            // the quadratic state of the trapezoidal rule misses the cubic optimum by O(h²)
            assert!((j - 12.0).abs() < 0.05, "J = {j}");
        }
    }
}

#[test]
fn refinement_stops_at_the_caps_and_reports_the_plan_inadmissible() {
    let spec = touch_spec(StateTranscription::MultipleShooting { substeps: 1 }, 7);
    let capped = RefineSettings {
        max_intervals: 10,
        ..settings(1e-6)
    };
    let plan = solve_admissible_state_space(spec.clone(), None, &capped).unwrap();
    assert_eq!(plan.result.status, SolveStatus::Solved);
    assert!(!plan.is_admissible() && plan.rounds == 0);
    assert_eq!(plan.report.worst().unwrap().kind, "state");
    let rounds = RefineSettings {
        max_rounds: 0,
        ..settings(1e-6)
    };
    let plan = solve_admissible_state_space(spec.clone(), None, &rounds).unwrap();
    assert!(!plan.is_admissible() && plan.history.is_empty());
    for bad in [
        RefineSettings {
            max_substeps: 0,
            ..Default::default()
        },
        RefineSettings {
            max_intervals: 0,
            ..Default::default()
        },
        RefineSettings {
            warm_mu: -1.0,
            ..Default::default()
        },
    ] {
        let e = solve_admissible_state_space(spec.clone(), None, &bad).unwrap_err();
        assert!(matches!(e, OcpError::InvalidSetting { .. }), "{e}");
    }
    // check instants outside [0, T] are refused, naming the offending one
    let mut single = SingleShootingSpec::new(
        DoubleIntegrator,
        InputBasis::CosineSeries { terms: 2 },
        1.0,
        20,
    );
    (single.input_lower, single.input_upper, single.check_points) = (vec![-3.0], vec![3.0], 2);
    single.extra_check_points = vec![0.5, 1.5];
    let e = SingleShootingProblem::new(single).unwrap_err();
    assert!(
        matches!(e, OcpError::InvalidValue { index: 1, value, .. } if value == 1.5),
        "{e}"
    );
    // a failed solve is verified and returned as such, unrefined
    let p = StateSpaceProblem::new(spec).unwrap();
    let one = Settings {
        max_iter: 1,
        ..Default::default()
    };
    let r = Solver::new(&p, one).unwrap().solve(&p);
    assert_ne!(r.status, SolveStatus::Solved);
    let plan = refine_admissible_state_space(p, r, &settings(1e-6)).unwrap();
    assert!(!plan.is_admissible() && plan.rounds == 0);
}

fn refined_reference() -> serde_json::Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../benches/peers/reference/furuta_casadi_refined.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The specification's multiple-shooting swing-up (4 RK4 steps per interval) misses the upright
/// in the open loop by 0.04 rad/s; the refinement integrates more finely and tightens the solver
/// until it hits it within 1e-6, and ends at CasADi + Ipopt's solution of the refined
/// transcription (128 steps, tol 1e-10).
#[test]
fn furuta_multiple_shooting_refines_to_an_admissible_swing_up() {
    let p = furuta::swing_up(furuta_model(), StateTranscriptionChoice::MultipleShooting).unwrap();
    let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
    let plan = refine_admissible_state_space(p, r, &RefineSettings::default()).unwrap();
    assert!(plan.is_admissible(), "{:?}", plan.report);
    let terminal = plan
        .report
        .violations
        .iter()
        .find(|v| v.kind == "terminal")
        .unwrap();
    assert!(terminal.worst <= 1e-6);
    // finer steps first, on the same variables; a tightened solve once finer steps stall
    assert_eq!(
        plan.history[0].change,
        Refinement::Substeps { from: 4, to: 8 }
    );
    assert!(
        plan.history
            .iter()
            .any(|r| matches!(r.change, Refinement::Tolerance { .. }))
    );
    assert!(plan.history.iter().all(|r| r.status == SolveStatus::Solved));
    assert_eq!(plan.problem.spec().intervals, 100);
    let StateTranscription::MultipleShooting { substeps } = plan.problem.spec().transcription
    else {
        panic!("transcription changed");
    };
    assert_eq!(substeps, 128);
    let rr = &refined_reference()["task2_refined"];
    assert_eq!(rr["substeps"].as_u64(), Some(128));
    let j_ref = rr["objective_int_u2"].as_f64().unwrap();
    let j = plan.result.objective;
    assert!((j - j_ref).abs() <= 1e-9 * j_ref, "{j} vs {j_ref}");
    let u_ref: Vec<f64> = serde_json::from_value(rr["u"].clone()).unwrap();
    for (k, &uk) in u_ref.iter().enumerate() {
        let u = plan.result.w[plan.problem.input_index(k, 0)];
        assert!((u - uk).abs() < 1e-8, "u[{k}] {u} vs {uk}");
    }
    // the warm re-solves on the same variables are short
    let same_rows: usize = plan
        .history
        .iter()
        .filter(|r| !matches!(r.change, Refinement::Intervals { .. }))
        .map(|r| r.iterations)
        .sum();
    assert!(same_rows <= 20, "{:?}", plan.history);
}

/// The boundary value problem by single shooting (1000 RK4 steps) misses the admissibility
/// test by its integration error (1.6e-6 with the cosine series, 2.1e-6 with the B-spline);
/// one round with 2000 steps passes it, and the cosine plan equals CasADi + Ipopt on 2000
/// steps. Input limits checked at two instants only are refined by check points.
#[test]
fn furuta_single_shooting_refines_to_admissible_plans() {
    let j_ref = refined_reference()["task1_refined"]["objective_sum_a2"]
        .as_f64()
        .unwrap();
    for (k, p) in [
        furuta::boundary_value_problem(furuta_model()).unwrap(),
        furuta::boundary_value_problem_bspline(furuta_model()).unwrap(),
    ]
    .into_iter()
    .enumerate()
    {
        let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
        let raw = verify_single_shooting(&p, &r.w, &Default::default()).unwrap();
        assert!(!raw.admissible);
        let plan = refine_admissible_single_shooting(p, r, &RefineSettings::default()).unwrap();
        assert!(plan.is_admissible(), "{:?}", plan.report);
        assert_eq!(
            plan.history.iter().map(|r| r.change).collect::<Vec<_>>(),
            vec![Refinement::Substeps {
                from: 1000,
                to: 2000
            }]
        );
        assert!(plan.history[0].iterations <= 5);
        if k == 0 {
            let j = plan.result.objective;
            assert!((j - j_ref).abs() <= 1e-9 * j_ref, "{j} vs {j_ref}");
        }
    }
    // the limits are not active at the optimum (|u| ≤ 0.32); at ±0.3, checked at the two ends
    // only, u exceeds them between
    let mut spec = furuta::boundary_value_problem(furuta_model())
        .unwrap()
        .spec()
        .clone();
    spec.check_points = 2;
    (spec.input_lower, spec.input_upper) = (vec![-0.3], vec![0.3]);
    let plan = solve_admissible_single_shooting(spec, None, &RefineSettings::default()).unwrap();
    assert!(plan.is_admissible(), "{:?}", plan.report);
    assert!(matches!(
        plan.history[0].change,
        Refinement::CheckPoints { from: 2, .. }
    ));
    let input = plan.report.violations.iter().find(|v| v.kind == "input");
    assert!(input.unwrap().worst <= 1e-6);
    // the same optimum as with the specification's 500 check points (and 2000 steps) when the
    // limit is active at few instants
    let last = plan.problem.spec();
    assert_eq!(last.check_points, 2);
    assert!(
        last.extra_check_points.len() < 100,
        "{:?}",
        last.extra_check_points
    );
    let mut dense = last.clone();
    (dense.check_points, dense.extra_check_points) = (500, Vec::new());
    let p500 = SingleShootingProblem::new(dense).unwrap();
    let r500 = Solver::new(&p500, Settings::default())
        .unwrap()
        .solve(&p500);
    let (j, j500) = (plan.result.objective, r500.objective);
    // 500 uniform points check less than the refined plan's limits on 1000: a lower optimum
    // (0.058039 against 0.058042)
    assert!(
        j500 <= j * (1.0 + 1e-9) && j - j500 <= 1e-4 * j500,
        "{j} vs {j500}"
    );
}

#[test]
fn a_failed_round_keeps_the_solved_plan_and_mismatched_results_are_refused() {
    let p = StateSpaceProblem::new(touch_spec(
        StateTranscription::MultipleShooting { substeps: 1 },
        7,
    ))
    .unwrap();
    let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
    let (w, j) = (r.w.clone(), r.objective);
    let one = RefineSettings {
        solver: Settings {
            max_iter: 1,
            ..Default::default()
        },
        ..settings(1e-6)
    };
    let plan = refine_admissible_state_space(p, r.clone(), &one).unwrap();
    assert!(!plan.is_admissible());
    assert_eq!(plan.rounds, 1);
    assert_ne!(plan.history[0].status, SolveStatus::Solved);
    assert!(plan.history[0].cold_retry);
    assert_eq!(plan.result.status, SolveStatus::Solved);
    assert_eq!((plan.result.w.clone(), plan.result.objective), (w, j));
    assert_eq!(plan.problem.spec().intervals, 7);
    // a result of another problem (one more row) is refused, not indexed out of range
    let mut other = touch_spec(StateTranscription::MultipleShooting { substeps: 1 }, 7);
    other.zero_inputs = vec![6];
    let q = StateSpaceProblem::new(other).unwrap();
    let e = refine_admissible_state_space(q, r, &settings(1e-6)).unwrap_err();
    assert!(
        matches!(
            e,
            OcpError::DimensionMismatch {
                what: "result.lambda",
                ..
            }
        ),
        "{e}"
    );
}

/// The verifier compares every shooting interval's end with the next node: a plan whose nodes
/// do not connect (a defect the solver left, or a hand-made point) is not admissible.
#[test]
fn disconnected_shooting_nodes_fail_the_verifier() {
    for substeps in [1, 3] {
        let p = StateSpaceProblem::new(touch_spec(
            StateTranscription::MultipleShooting { substeps },
            10,
        ))
        .unwrap();
        let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
        let ok = verify_state_space(&p, &r.w, &Default::default()).unwrap();
        let dynamics = |rep: &VerificationReport| {
            rep.violations
                .iter()
                .find(|v| v.kind == "dynamics")
                .unwrap()
                .clone()
        };
        assert!(dynamics(&ok).worst < 1e-9, "{:?}", dynamics(&ok));
        for k in [5, 10] {
            let mut w = r.w.clone();
            w[p.state_index(k, 1)] += 1e-3;
            let bad = verify_state_space(&p, &w, &Default::default()).unwrap();
            let d = dynamics(&bad);
            // the last node too (no interval starts there); at least the gap, relative
            assert!(d.worst > 4e-4, "node {k}: {d:?}");
            // at the end of the interval into the node or of the one out of it
            let (a, b) = (k as f64 / 10.0, (k + 1) as f64 / 10.0);
            assert!(d.time > a - 1e-9 && d.time < b + 1e-9, "node {k}: {d:?}");
            assert!(!bad.admissible);
        }
    }
}
/// From a loose solver tolerance (1e-4) the defects and the integration error take turns as
/// the larger source of the miss: multiple shooting alternates finer steps and tightening
/// (a tightening that did not halve the miss is tried again once finer steps have) and ends
/// admissible; Hermite–Simpson, whose `dynamics` value at the interval ends is its defect,
/// tightens instead of doubling beyond its cap.
#[test]
fn loose_solves_are_tightened_when_their_defects_dominate() {
    let loose = Settings {
        tol: 1e-4,
        constr_viol_tol: 1e-4,
        ..Default::default()
    };
    let tightenings = |h: &[RefineRound]| {
        h.iter()
            .filter(|r| matches!(r.change, Refinement::Tolerance { .. }))
            .count()
    };
    for (choice, cap) in [
        (StateTranscriptionChoice::MultipleShooting, 3200),
        (StateTranscriptionChoice::HermiteSimpson, 800),
    ] {
        let p = furuta::swing_up(furuta_model(), choice).unwrap();
        let r = Solver::new(&p, loose.clone()).unwrap().solve(&p);
        let s = RefineSettings {
            solver: loose.clone(),
            max_intervals: cap,
            ..Default::default()
        };
        let plan = refine_admissible_state_space(p, r, &s).unwrap();
        assert!(plan.history.iter().all(|r| r.status == SolveStatus::Solved));
        if choice == StateTranscriptionChoice::MultipleShooting {
            assert!(plan.is_admissible(), "{:?}", plan.history);
            assert!(tightenings(&plan.history) >= 3, "{:?}", plan.history);
        } else {
            assert_eq!(plan.problem.spec().intervals, 800);
            assert!(tightenings(&plan.history) >= 1, "{:?}", plan.history);
        }
    }
}

/// An input excess left by a loose solve at instants that are checked already: the refinement
/// tightens the solve instead of stopping, and goes on with the integration error
/// (reviewer's case: cosine series of 4 terms, limits [−3, 2.6] on 334 check points, tol 1e-3).
#[test]
fn single_shooting_input_excess_at_checked_instants_tightens() {
    let mut s = SingleShootingSpec::new(
        DoubleIntegrator,
        InputBasis::CosineSeries { terms: 4 },
        1.0,
        10,
    );
    s.initial_state = vec![0.0, 0.0];
    s.terminal_state = vec![(1, 2.0)];
    (s.input_lower, s.input_upper, s.check_points) = (vec![-3.0], vec![2.6], 334);
    let loose = Settings {
        tol: 1e-3,
        constr_viol_tol: 1e-3,
        ..Default::default()
    };
    let p = SingleShootingProblem::new(s).unwrap();
    let r = Solver::new(&p, loose.clone()).unwrap().solve(&p);
    let settings = RefineSettings {
        solver: loose,
        ..Default::default()
    };
    let plan = refine_admissible_single_shooting(p, r, &settings).unwrap();
    assert!(plan.is_admissible(), "{:?} {:?}", plan.history, plan.report);
    let kinds = |f: fn(&Refinement) -> bool| plan.history.iter().filter(|r| f(&r.change)).count();
    assert!(kinds(|c| matches!(c, Refinement::Tolerance { .. })) >= 1);
    assert!(kinds(|c| matches!(c, Refinement::Substeps { .. })) >= 1);
}
