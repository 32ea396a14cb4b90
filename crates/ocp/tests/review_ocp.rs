//! Review of the spline accessors, rest boundaries, the refinement's stopping, trajectory
//! sampling and the guesses: each test fails on the code before its fix (see the commit).

use bahn_dynamics::{DynamicModel, Workspace};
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

/// `q̇, q̈, q⃛` against central differences of the sampled `q, q̇, q̈`, joint and motor torques
/// against bahn-dynamics' RNEA with the drive terms added here, and against the problem's own
/// motor-torque rows at the check points.
#[test]
fn trajectory_samples_are_consistent() {
    let (p, r) = solved_scara4();
    let traj = p.trajectory(&r.w).unwrap();
    let t_end = traj.duration();
    let model = p.spec().model.clone();
    let mut ws = Workspace::new(&model);
    for j in 0..17 {
        // mid-span instants: the cubic's jerk is constant there
        let t = (j as f64 + 0.37) / 17.0 * t_end;
        let s = traj.sample(t).unwrap();
        let h = 1e-4 * t_end / 17.0;
        let (a, b) = (traj.sample(t - h).unwrap(), traj.sample(t + h).unwrap());
        for i in 0..4 {
            let cd = |f: fn(&TrajectorySample) -> &Vec<f64>| (f(&b)[i] - f(&a)[i]) / (2.0 * h);
            let check = |x: f64, y: f64, what: &str| {
                assert!(
                    (x - y).abs() <= 1e-6 * x.abs().max(1.0),
                    "{what} {j} {i}: {x} vs {y}"
                );
            };
            check(s.velocity[i], cd(|x| &x.position), "q̇");
            check(s.acceleration[i], cd(|x| &x.velocity), "q̈");
            check(s.jerk[i], cd(|x| &x.acceleration), "q⃛");
        }
        let mut rnea = [0.0; 4];
        model
            .rnea(
                &mut ws,
                &s.position,
                &s.velocity,
                &s.acceleration,
                &mut rnea,
            )
            .unwrap();
        let (tau, mot) = (
            traj.joint_torques(t).unwrap(),
            traj.motor_torques(t).unwrap(),
        );
        for i in 0..4 {
            let d = &model.drives()[i];
            let f = &model.friction()[i];
            let want = rnea[i]
                + d.gear_ratio * d.gear_ratio * d.rotor_inertia * s.acceleration[i]
                + f.viscous * s.velocity[i]
                + f.coulomb * (s.velocity[i] / f.smoothing).tanh();
            assert!(
                (tau[i] - want).abs() <= 1e-12 * want.abs().max(1.0),
                "τ {j} {i}"
            );
            assert!(
                (mot[i] - tau[i] / d.gear_ratio).abs() <= 1e-14,
                "M_mot {j} {i}"
            );
        }
    }
    // the optimizer's motor-torque rows are the trajectory's motor torques at the check points
    let mut g = vec![0.0; p.num_constraints()];
    p.constraints(&r.w, &p.spec().parameters, &mut g);
    let (_, first, count) = p
        .row_blocks()
        .into_iter()
        .find(|b| b.0.contains("MotorTorque"))
        .unwrap();
    assert_eq!(count, 200);
    for (j, &tau) in p.check_points().iter().enumerate() {
        let m = traj.motor_torques(tau * t_end).unwrap();
        for i in 0..4 {
            let row = g[first + 4 * j + i];
            assert!(
                (row - m[i]).abs() <= 1e-12,
                "check point {j} joint {i}: {row} vs {}",
                m[i]
            );
        }
    }
}

/// Instants outside `[0, T]` (beyond `SAMPLE_TIME_TOLERANCE · T`) and NaN are errors with the
/// value, never a panic; the ends are valid, and so are instants within the tolerance of them
/// (the rounding of a `t += dt` loop), sampled at the end.
#[test]
fn trajectory_rejects_bad_instants() {
    let (p, r) = solved_scara4();
    let traj = p.trajectory(&r.w).unwrap();
    let t_end = traj.duration();
    let tol = bahn_ocp::SAMPLE_TIME_TOLERANCE;
    for t in [
        f64::NAN,
        -2.0 * tol * t_end,
        t_end * (1.0 + 2.0 * tol),
        f64::INFINITY,
        f64::NEG_INFINITY,
    ] {
        for e in [
            traj.sample(t).unwrap_err(),
            traj.joint_torques(t).unwrap_err(),
            traj.motor_torques(t).unwrap_err(),
        ] {
            assert!(
                matches!(e, OcpError::TimeOutOfRange { t: value, duration } if value.to_bits() == t.to_bits() && duration == t_end),
                "{t}: {e}"
            );
        }
    }
    let end = traj.sample(t_end).unwrap();
    assert_eq!(end.time, t_end);
    // within the tolerance: the ends themselves
    let dt = t_end / 1000.0;
    let t_loop = (0..1000).fold(0.0, |t, _| t + dt);
    assert_ne!(t_loop, t_end); // the loop's rounding misses T
    for (t, at) in [
        (t_loop, t_end),
        (t_end * (1.0 + 0.5 * tol), t_end),
        (-0.5 * tol * t_end, 0.0),
    ] {
        let x = traj.sample(t).unwrap();
        assert_eq!(x.time, at);
        assert_eq!(x.position, traj.sample(at).unwrap().position);
        assert!(traj.joint_torques(t).is_ok() && traj.motor_torques(t).is_ok());
    }
    assert!(end.acceleration.iter().all(|a| a.abs() < 1e-8)); // q̈(T) = 0, a terminal row
    assert!(traj.sample(0.0).unwrap().velocity.iter().all(|v| *v == 0.0));
}

/// A spline on another domain was reported with the value of its right end even when the
/// left one was the offending end.
#[test]
fn trajectory_names_the_offending_domain_end() {
    use bahn_bspline::{BSpline, KnotVector};
    let s = BSpline::new(
        KnotVector::open_uniform_on(1, 2, -1.0, 1.0).unwrap(),
        4,
        vec![0.0; 8],
    )
    .unwrap();
    let e = Trajectory::new(scara(), s, 1.0).unwrap_err();
    assert!(
        matches!(e, OcpError::InvalidValue { index: 0, value, .. } if value == -1.0),
        "{e}"
    );
    let s = BSpline::new(
        KnotVector::open_uniform_on(1, 2, 0.0, 2.0).unwrap(),
        4,
        vec![0.0; 8],
    )
    .unwrap();
    let e = Trajectory::new(scara(), s, 1.0).unwrap_err();
    assert!(
        matches!(e, OcpError::InvalidValue { index: 1, value, .. } if value == 2.0),
        "{e}"
    );
}

/// Bad numbers for the nearest configuration are named with their value (a NaN `q₀` was
/// reported as "did not converge" with a primal infeasibility of 0).
#[test]
fn nearest_configuration_names_bad_numbers() {
    let model = scara();
    let (lo, hi) = ([-1.65; 4], [1.65; 4]);
    let q0 = scara4::Q0;
    let named = |r: Result<Vec<f64>>, what: &str, index: usize, nan: bool| match r {
        Err(OcpError::InvalidValue {
            what: w,
            index: i,
            value,
        }) => {
            assert!(
                w.contains(what) && i == index && value.is_nan() == nan,
                "{w} {i} {value}"
            )
        }
        other => panic!("{what}: {other:?}"),
    };
    let mut q = q0;
    q[2] = f64::NAN;
    named(
        nearest_configuration(&model, &q, &[(0, 0.8)], &lo, &hi),
        "q0",
        2,
        true,
    );
    named(
        nearest_configuration(&model, &q0, &[(0, 0.8), (1, f64::INFINITY)], &lo, &hi),
        "target",
        1,
        false,
    );
    let mut l = lo;
    l[3] = 2.0;
    named(
        nearest_configuration(&model, &q0, &[(0, 0.8)], &l, &hi),
        "bounds",
        3,
        false,
    );
    // the good case still solves
    let q = nearest_configuration(&model, &q0, &[(0, 0.8)], &lo, &hi).unwrap();
    let tip = model.kinematics().tip_pose(&q).unwrap().position;
    assert!((tip.x - 0.8).abs() < 1e-8);
}

/// `ur5e::spec` built a specification of 6-joint positions for any model (the error came
/// later, from `SplineProblem::new`, about a "start position").
#[test]
fn ur5e_spec_needs_the_ur5e() {
    let e = ur5e::spec(scara(), 20, true).unwrap_err();
    assert!(
        matches!(
            e,
            OcpError::DimensionMismatch {
                expected: 6,
                got: 4,
                ..
            }
        ),
        "{e}"
    );
    let path = format!("{}/ur5e.urdf", robots());
    let ur5e_model = DynamicModel::from_urdf_file(path, "world", "tool0").unwrap();
    let spec = ur5e::spec(ur5e_model, 20, true).unwrap();
    assert_eq!(spec.start, Boundary::Rest(ur5e::Q_A.to_vec()));
    assert_eq!(spec.end, Boundary::Rest(ur5e::Q_B.to_vec()));
    assert_eq!(spec.limits.acceleration, vec![ur5e::ACCELERATION_LIMIT; 6]);
    assert_eq!(spec.limits.jerk, vec![ur5e::JERK_LIMIT; 6]);
}

/// `scara4::initial_guess` indexed the problem's parameters: a problem without `(Δx, y_det)`
/// panicked. `scara4::spec` built a 4-joint specification for any model.
#[test]
fn scara4_helpers_need_their_problem() {
    let plain = SplineProblem::new(SplineSpec::new(scara())).unwrap();
    let e = scara4::initial_guess(&plain).unwrap_err();
    assert!(
        matches!(
            e,
            OcpError::DimensionMismatch {
                expected: 2,
                got: 0,
                ..
            }
        ),
        "{e}"
    );
    let path = format!("{}/ur5e.urdf", robots());
    let ur5e_model = DynamicModel::from_urdf_file(path, "world", "tool0").unwrap();
    let e = scara4::spec(ur5e_model, 0.8, Variant::Torque).unwrap_err();
    assert!(
        matches!(
            e,
            OcpError::DimensionMismatch {
                expected: 4,
                got: 6,
                ..
            }
        ),
        "{e}"
    );
    // the benchmark's own problem keeps its guess
    let p = scara4::problem(scara(), 0.8, Variant::Torque).unwrap();
    let mut w = vec![0.0; p.num_variables()];
    p.initial_point(&mut w);
    assert_eq!(scara4::initial_guess(&p).unwrap(), w);
}

/// A single-shooting start with a NaN was accepted (the solve then began from NaN); the
/// spline and state-space problems refuse it.
#[test]
fn single_shooting_start_must_be_finite() {
    let path = format!("{}/furuta.urdf", robots());
    let model = DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip").unwrap();
    let mut p = furuta::boundary_value_problem(model).unwrap();
    let mut a = vec![0.0; 10];
    a[7] = f64::NAN;
    let e = p.set_initial_point(&a).unwrap_err();
    assert!(
        matches!(e, OcpError::InvalidValue { index: 7, value, .. } if value.is_nan()),
        "{e}"
    );
    a[7] = 0.1;
    p.set_initial_point(&a).unwrap();
    let mut w = vec![0.0; 10];
    p.initial_point(&mut w);
    assert_eq!(w, a);
}
