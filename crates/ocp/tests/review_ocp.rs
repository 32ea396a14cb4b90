//! Review of the spline accessors, rest boundaries, the refinement's stopping, trajectory
//! sampling and the guesses: each test fails on the code before its fix (see the commit).

use bahn_dynamics::DynamicModel;
use bahn_nlp::{Problem, Settings, SolveStatus};
use bahn_ocp::furuta::{self, StateTranscriptionChoice};
use bahn_ocp::scara4::{self, Variant};
use bahn_ocp::*;

fn robots() -> &'static str {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots")
}

fn scara() -> DynamicModel {
    scara4::model(robots()).unwrap()
}

fn rest_to_rest(degree: usize) -> SplineSpec {
    SplineSpec {
        grid: SplineGrid {
            degree,
            n_control_points: 10,
            n_check_points: 10,
        },
        start: Boundary::Rest(vec![0.0; 4]),
        end: Boundary::Rest(vec![0.5, -0.3, 0.2, 0.1]),
        limits: JointLimits {
            velocity: vec![2.0; 4],
            ..Default::default()
        },
        ..SplineSpec::new(scara())
    }
}

/// `duration(&w)` indexed `w` without a check: a short vector panicked (free `T`), and for a
/// fixed `T` any vector was accepted.
#[test]
fn duration_checks_the_variables() {
    let free = SplineProblem::new(rest_to_rest(3)).unwrap();
    let n = free.num_variables();
    for w in [vec![], vec![1.0; n - 1], vec![1.0; n + 1]] {
        let e = free.duration(&w).unwrap_err();
        assert!(
            matches!(e, OcpError::DimensionMismatch { what: "w", expected, got } if expected == n && got == w.len()),
            "{e}"
        );
    }
    let mut w = vec![0.0; n];
    free.initial_point(&mut w);
    assert_eq!(free.duration(&w).unwrap(), 1.0);
    let fixed = SplineProblem::new(SplineSpec {
        duration: Duration::Fixed(2.5),
        ..rest_to_rest(3)
    })
    .unwrap();
    assert!(fixed.duration(&[0.0; 3]).is_err());
    let w = vec![0.0; fixed.num_variables()];
    assert_eq!(fixed.duration(&w).unwrap(), 2.5);
    // the sibling accessors taking variables refuse a short vector as well
    assert!(free.control_points(&[]).is_err() && free.trajectory(&[0.0; 2]).is_err());
}

/// A rest boundary at degree 1 fixed `q` alone: the plan started (and ended) with a jump in
/// the velocity while the specification said "at rest". It is rejected now; from degree 2 it
/// fixes `q` and `q̇ = 0`.
#[test]
fn rest_boundaries_need_degree_two() {
    for (start, end) in [
        (Boundary::Rest(vec![0.0; 4]), Boundary::Free),
        (Boundary::Free, Boundary::Rest(vec![0.0; 4])),
    ] {
        let spec = SplineSpec {
            start,
            end,
            ..rest_to_rest(1)
        };
        let e = SplineProblem::new(spec).unwrap_err();
        assert!(
            matches!(e, OcpError::InvalidSetting { name: "degree", value, .. } if value == 1.0),
            "{e}"
        );
    }
    // degree 2: the solved rest-to-rest plan starts and ends at rest
    let p = SplineProblem::new(rest_to_rest(2)).unwrap();
    let r = p.solver(Settings::default()).unwrap().solve(&p);
    assert_eq!(r.status, SolveStatus::Solved);
    let traj = p.trajectory(&r.w).unwrap();
    for t in [0.0, traj.duration()] {
        let s = traj.sample(t).unwrap();
        assert!(s.velocity.iter().all(|v| v.abs() < 1e-12), "{s:?}");
    }
    assert_eq!(traj.sample(0.0).unwrap().position, vec![0.0; 4]);
    // a degree-1 plan with its start imposed by rows instead stays possible
    let spec = SplineSpec {
        start: Boundary::Free,
        end: Boundary::Free,
        initial: vec![PointConstraint::equal(
            PointTerm::JointPosition,
            vec![0.0; 4],
        )],
        terminal: vec![PointConstraint::equal(
            PointTerm::JointPosition,
            vec![0.5, -0.3, 0.2, 0.1],
        )],
        ..rest_to_rest(1)
    };
    assert!(SplineProblem::new(spec).is_ok());
}

fn solved_scara4() -> (SplineProblem, bahn_nlp::SolveResult) {
    let p = scara4::problem(scara(), 0.8, Variant::Torque).unwrap();
    let r = p.solver(Settings::default()).unwrap().solve(&p);
    assert_eq!(r.status, SolveStatus::Solved);
    (p, r)
}

/// With a tolerance below what the solver leaves in the terminal rows (here 0), check points
/// cannot make the plan admissible; the loop re-solved round after round while a path limit
/// was exceeded as well (all `max_rounds`). It stops at once now and says why.
#[test]
fn refinement_stops_when_check_points_cannot_help() {
    let (p, r) = solved_scara4();
    let strict = VerifySettings {
        tolerance: 0.0,
        ..Default::default()
    };
    let report = verify(&p, &r.w, &strict).unwrap();
    let exceeded = |path: bool| {
        report
            .violations
            .iter()
            .any(|v| v.kind.starts_with("path ") == path && v.worst > 0.0)
    };
    assert!(exceeded(true) && exceeded(false), "{report:?}"); // both kinds present
    let settings = RefineSettings {
        verify: strict,
        max_rounds: 3,
        ..Default::default()
    };
    let plan = refine_admissible(p, r, &settings).unwrap();
    assert!(!plan.is_admissible() && !plan.report.admissible);
    assert_eq!(plan.rounds, 0, "{:?}", plan.history);
    match &plan.stop {
        RefineStop::NoRemedy(v) => {
            assert!(!v.kind.starts_with("path ") && v.worst > 0.0, "{v:?}");
            assert!(plan.report.violations.contains(v));
        }
        other => panic!("stopped by {other:?}"),
    }
}

/// Every way the refinement ends is reported, and `Verified` exactly for an admissible plan.
#[test]
fn refinement_reports_why_it_stopped() {
    let (p, r) = solved_scara4();
    let run = |settings: RefineSettings| {
        refine_admissible(
            SplineProblem::new(p.spec().clone()).unwrap(),
            r.clone(),
            &settings,
        )
        .unwrap()
    };
    let plan = run(RefineSettings::default());
    assert!(plan.is_admissible() && plan.rounds >= 2);
    assert_eq!(plan.stop, RefineStop::Verified);
    let plan = run(RefineSettings {
        max_rounds: 1,
        ..Default::default()
    });
    assert!(!plan.is_admissible() && plan.rounds == 1);
    assert_eq!(plan.stop, RefineStop::RoundLimit);
    let plan = run(RefineSettings {
        refine: false,
        ..Default::default()
    });
    assert!(!plan.is_admissible() && plan.rounds == 0);
    assert_eq!(plan.stop, RefineStop::Disabled);
    let plan = run(RefineSettings {
        solver: Settings {
            max_iter: 1,
            ..Default::default()
        },
        ..Default::default()
    });
    assert!(!plan.is_admissible() && plan.rounds == 1);
    assert_eq!(plan.stop, RefineStop::ResolveFailed);
    let unsolved = bahn_nlp::SolveResult {
        status: SolveStatus::MaxIterations,
        ..r.clone()
    };
    let plan = refine_admissible(
        SplineProblem::new(p.spec().clone()).unwrap(),
        unsolved,
        &Default::default(),
    )
    .unwrap();
    assert!(!plan.is_admissible() && plan.rounds == 0);
    assert_eq!(plan.stop, RefineStop::NotSolved);
    // a state-space plan whose remedies are capped: multiple shooting at the caps already
    let path = format!("{}/furuta.urdf", robots());
    let model = DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip").unwrap();
    let spec = furuta::swing_up(model, StateTranscriptionChoice::MultipleShooting)
        .unwrap()
        .spec()
        .clone();
    let capped = RefineSettings {
        max_substeps: 4,
        max_intervals: 100,
        ..Default::default()
    };
    let plan = solve_admissible_state_space(spec, None, &capped).unwrap();
    assert!(!plan.is_admissible() && plan.rounds == 0);
    assert!(
        matches!(plan.stop, RefineStop::NoRemedy(ref v) if v.worst > 1e-6),
        "{:?}",
        plan.stop
    );
}
