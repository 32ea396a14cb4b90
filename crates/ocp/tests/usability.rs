//! Usability findings of a new user writing programs from the documentation alone: each test
//! fails on the code before its fix (see the commit).

use bahn_dynamics::DynamicModel;
use bahn_nlp::Problem;
use bahn_ocp::furuta::{self, StateTranscriptionChoice};
use bahn_ocp::*;

fn robots() -> &'static str {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots")
}

fn furuta_model() -> DynamicModel {
    DynamicModel::from_urdf_file(
        format!("{}/furuta.urdf", robots()),
        "base_link",
        "pendulum_tip",
    )
    .unwrap()
}

fn no_panic<R>(what: &str, f: impl FnOnce() -> R) -> R {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(_) => panic!("{what} panicked"),
    }
}

/// `terminal_state` indexed the coefficients without a check: a short vector panicked.
#[test]
fn terminal_state_rejects_a_short_vector() {
    let p = furuta::boundary_value_problem(furuta_model()).unwrap();
    let n = p.num_variables();
    let short = vec![0.0; n - 1];
    let e = no_panic("terminal_state", || p.terminal_state(&short)).unwrap_err();
    assert_eq!(
        e,
        OcpError::DimensionMismatch {
            what: "coefficients",
            expected: n,
            got: n - 1
        }
    );
    assert!(p.terminal_state(&vec![0.0; n + 1]).is_err());
    // hanging at rest with zero input stays there
    let x = p.terminal_state(&vec![0.0; n]).unwrap();
    assert!((x[1] - std::f64::consts::PI).abs() < 1e-12, "{x:?}");
}

/// `furuta::resimulate_solution` indexed `w` without a check: a short vector panicked.
#[test]
fn resimulate_solution_rejects_a_short_vector() {
    let model = furuta_model();
    let sys = furuta::system(model.clone()).unwrap();
    for choice in [
        StateTranscriptionChoice::MultipleShooting,
        StateTranscriptionChoice::HermiteSimpson,
    ] {
        let p = furuta::swing_up_on_grid(model.clone(), choice, 10).unwrap();
        let n = p.num_variables();
        let short = vec![0.0; n / 2];
        let e = no_panic("resimulate_solution", || {
            furuta::resimulate_solution(&sys, &p, &short, 4)
        })
        .unwrap_err();
        assert!(
            matches!(e, OcpError::DimensionMismatch { expected, got, .. } if expected == n && got == n / 2),
            "{e:?}"
        );
        let x = furuta::resimulate_solution(&sys, &p, &vec![0.0; n], 4).unwrap();
        assert!((x[1] - std::f64::consts::PI).abs() < 1e-12, "{x:?}");
    }
}

fn scara() -> DynamicModel {
    bahn_ocp::scara4::model(robots()).unwrap()
}

/// Out-of-range sample times were reported as `sample time (outside [0, T])[0]: invalid value
/// 2` (an index `[0]` that means nothing, and no `T`): now the time and the valid range in s.
#[test]
fn sample_time_errors_name_the_time_and_the_range() {
    let p = SplineProblem::new(SplineSpec {
        duration: Duration::Fixed(1.5),
        ..SplineSpec::new(scara())
    })
    .unwrap();
    let mut w = vec![0.0; p.num_variables()];
    p.initial_point(&mut w);
    let traj = p.trajectory(&w).unwrap();
    for t in [2.0, -0.5, f64::NAN] {
        let e = traj.sample(t).unwrap_err();
        assert!(
            matches!(e, OcpError::TimeOutOfRange { t: et, duration } if et.to_bits() == t.to_bits() && duration == 1.5),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            format!("time t = {t} s is outside the motion's [0, T] = [0, 1.5] s")
        );
        assert!(!e.to_string().contains("[0]:"), "{e}");
        assert!(traj.joint_torques(t).is_err() && traj.motor_torques(t).is_err());
    }
    traj.sample(1.5).unwrap();
    // the state-space trajectory and the single-shooting input say the same
    let model = furuta_model();
    let ms = furuta::swing_up_on_grid(
        model.clone(),
        StateTranscriptionChoice::MultipleShooting,
        10,
    )
    .unwrap();
    let w = vec![0.0; ms.num_variables()];
    let st = ms.trajectory(&w).unwrap();
    let (mut x, mut u) = (vec![0.0; 4], vec![0.0; 1]);
    let e = st.sample(3.0, &mut x, &mut u).unwrap_err();
    assert_eq!(
        e.to_string(),
        "time t = 3 s is outside the motion's [0, T] = [0, 2.6] s"
    );
    let ss = furuta::boundary_value_problem(model).unwrap();
    let a = vec![0.0; ss.num_variables()];
    let e = ss.input(&a, -1.0, &mut u).unwrap_err();
    assert_eq!(
        e,
        OcpError::TimeOutOfRange {
            t: -1.0,
            duration: 2.6
        }
    );
    assert!(matches!(
        ss.state(&a, 2.7, &mut x),
        Err(OcpError::TimeOutOfRange { .. })
    ));
    // a few ulps past T (the end of a `t += dt` loop) is the end, for all three
    let past = 2.6 * (1.0 + 1e-12);
    let mut x_end = vec![0.0; 4];
    ss.state(&a, 2.6, &mut x_end).unwrap();
    ss.state(&a, past, &mut x).unwrap();
    assert_eq!(x, x_end);
    ss.input(&a, past, &mut u).unwrap();
    st.sample(past, &mut x, &mut u).unwrap();
    traj.sample(1.5 * (1.0 + 1e-12)).unwrap();
}

/// `Duration::Free` errors all reported `invalid setting duration = <initial>` whichever
/// bound was wrong (and the state-space transcriptions `duration = NaN`): now the bound and
/// its value.
#[test]
fn free_duration_errors_name_the_bound_and_its_value() {
    let free = |initial, lower, upper| Duration::Free {
        initial,
        lower,
        upper,
    };
    let cases = [
        // min > max
        (free(1.0, 2.0, 0.5), "Duration::Free upper", 0.5),
        // negative or zero lower bound
        (free(1.0, -0.1, 5.0), "Duration::Free lower", -0.1),
        (free(1.0, 0.0, 5.0), "Duration::Free lower", 0.0),
        // NaN in each place
        (free(1.0, f64::NAN, 5.0), "Duration::Free lower", f64::NAN),
        (free(1.0, 0.1, f64::NAN), "Duration::Free upper", f64::NAN),
        (free(f64::NAN, 0.1, 5.0), "Duration::Free initial", f64::NAN),
        // initial outside the bounds
        (free(7.0, 0.1, 5.0), "Duration::Free initial", 7.0),
    ];
    for (duration, bound, value) in cases {
        let spline = SplineProblem::new(SplineSpec {
            duration: duration.clone(),
            ..SplineSpec::new(scara())
        })
        .unwrap_err();
        let mut spec = furuta::swing_up_on_grid(
            furuta_model(),
            StateTranscriptionChoice::MultipleShooting,
            10,
        )
        .unwrap()
        .spec()
        .clone();
        spec.duration = duration.clone();
        let shooting = StateSpaceProblem::new(spec).unwrap_err();
        for e in [spline, shooting] {
            match &e {
                OcpError::InvalidSetting { name, value: v, .. } => {
                    assert_eq!(*name, bound, "{duration:?}: {e}");
                    assert_eq!(v.to_bits(), value.to_bits(), "{duration:?}: {e}");
                }
                other => panic!("{duration:?}: {other:?}"),
            }
            assert!(
                e.to_string()
                    .starts_with(&format!("invalid setting {bound} = {value}")),
                "{e}"
            );
        }
    }
    // an unbounded upper bound is allowed
    SplineProblem::new(SplineSpec {
        duration: free(1.0, 0.1, f64::INFINITY),
        ..SplineSpec::new(scara())
    })
    .unwrap();
}

/// `PointConstraint::symmetric` with a negative limit reported `invalid value 150` for the
/// −150 passed (the negated lower bound): now the limit as written.
#[test]
fn a_negative_symmetric_limit_is_reported_as_written() {
    let mut limit = vec![150.0; 4];
    limit[2] = -150.0;
    let e = SplineProblem::new(SplineSpec {
        path: vec![PointConstraint::symmetric(PointTerm::JointTorque, limit)],
        ..SplineSpec::new(scara())
    })
    .unwrap_err();
    let OcpError::Constraint {
        list: "path",
        position: 0,
        source,
        ..
    } = &e
    else {
        panic!("{e:?}")
    };
    match &**source {
        OcpError::InvalidValue { what, index, value } => {
            assert_eq!((*index, *value), (2, -150.0), "{e}");
            assert!(what.contains("symmetric"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().ends_with("[2]: invalid value -150"), "{e}");
    // the message names the constraint: its list, position and term
    assert!(
        e.to_string()
            .starts_with("path constraint 0 (JointTorque): "),
        "{e}"
    );
    // an inverted general pair names the lower bound, a NaN the NaN
    let inverted = |lower: Vec<f64>, upper: Vec<f64>| match SplineProblem::new(SplineSpec {
        terminal: vec![PointConstraint::new(PointTerm::JointPosition, lower, upper)],
        ..SplineSpec::new(scara())
    })
    .unwrap_err()
    {
        OcpError::Constraint {
            list: "terminal",
            source,
            ..
        } => *source,
        e => panic!("{e:?}"),
    };
    assert!(matches!(
        inverted(vec![0.0, 0.0, 0.5, 0.0], vec![1.0, 1.0, 0.2, 1.0]),
        OcpError::InvalidValue { index: 2, value, .. } if value == 0.5
    ));
    assert!(matches!(
        inverted(vec![0.0; 4], vec![1.0, f64::NAN, 1.0, 1.0]),
        OcpError::InvalidValue {
            what: "constraint upper bound (NaN)",
            index: 1,
            ..
        }
    ));
    assert!(matches!(
        inverted(vec![0.0; 4], vec![1.0, 1.0, 1.0, f64::NEG_INFINITY]),
        OcpError::InvalidValue { index: 3, value, .. } if value == f64::NEG_INFINITY
    ));
}

/// `n_check_points: 0` was accepted with path constraints, which were then never imposed
/// (the plan ignored the torque limit without a word). Without path constraints, or with
/// `extra_check_points` to impose them at, 0 stays legitimate.
#[test]
fn zero_check_points_are_rejected_only_with_path_constraints() {
    let grid = SplineGrid {
        n_check_points: 0,
        ..Default::default()
    };
    let torque = PointConstraint::symmetric(PointTerm::JointTorque, vec![10.0; 4]);
    let e = SplineProblem::new(SplineSpec {
        grid: grid.clone(),
        path: vec![torque.clone()],
        ..SplineSpec::new(scara())
    })
    .unwrap_err();
    assert!(
        matches!(e, OcpError::InvalidSetting { name: "n_check_points", value, .. } if value == 0.0),
        "{e:?}"
    );
    assert!(e.to_string().contains("path constraints"), "{e}");
    // no path constraints: nothing to check, no rows
    let p = SplineProblem::new(SplineSpec {
        grid: grid.clone(),
        ..SplineSpec::new(scara())
    })
    .unwrap();
    assert!(p.check_points().is_empty());
    // path constraints at the given instants only
    let p = SplineProblem::new(SplineSpec {
        grid,
        path: vec![torque],
        extra_check_points: vec![0.25, 0.75],
        ..SplineSpec::new(scara())
    })
    .unwrap();
    assert_eq!(p.check_points(), &[0.25, 0.75]);
    assert_eq!(p.num_constraints(), 2 * 4);
}

/// The URDF's position, velocity and effort limits had to be copied into `JointLimits` by
/// hand; `JointLimits::from_model` reads the first two (the efforts are joint-torque rows).
#[test]
fn joint_limits_from_the_urdf_model() {
    let urdf = format!("{}/ur5e.urdf", robots());
    let model = DynamicModel::from_urdf_file(&urdf, "world", "tool0").unwrap();
    let robot = model.kinematics();
    let limits = JointLimits::from_model(robot).unwrap();
    let pi = std::f64::consts::PI;
    assert_eq!(limits.velocity, vec![pi; 6]);
    assert_eq!(limits.position_bounds(0), (-2.0 * pi, 2.0 * pi));
    assert_eq!(limits.position_bounds(2), (-pi, pi));
    assert!(limits.acceleration.is_empty() && limits.jerk.is_empty());
    assert_eq!(
        robot.effort_limits(),
        vec![150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
    );
    // the worked UR5e problem reads its limits the same way
    let spec = bahn_ocp::ur5e::spec(model.clone(), 20, true).unwrap();
    assert_eq!(
        spec.limits,
        JointLimits {
            acceleration: vec![10.0; 6],
            jerk: vec![100.0; 6],
            ..limits
        }
    );
    assert_eq!(spec.path[0].upper, robot.effort_limits());
    // continuous joints and joints without <limit>: no limit (±∞), accepted by the problem
    let chain = |limit: &str| {
        format!(
            r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
            <joint name="spin" type="continuous"><parent link="a"/><child link="b"/>
            <axis xyz="0 0 1"/><limit effort="5" velocity="2"/></joint>
            <joint name="lift" type="prismatic"><parent link="b"/><child link="c"/>
            <axis xyz="0 0 1"/>{limit}</joint></robot>"#
        )
    };
    let free = bahn_kinematics::KinematicModel::from_urdf_str(&chain(""), "a", "c").unwrap();
    let l = JointLimits::from_model(&free).unwrap();
    let inf = f64::INFINITY;
    assert_eq!(l.position_bounds(0), (-inf, inf));
    assert_eq!(l.position_bounds(1), (-inf, inf));
    assert_eq!(l.velocity, vec![2.0, inf]);
    // velocity="0" on a limited joint: the joint could not move; an error naming it
    let zero = chain(r#"<limit lower="0" upper="0.5" velocity="0" effort="10"/>"#);
    let stuck = bahn_kinematics::KinematicModel::from_urdf_str(&zero, "a", "c").unwrap();
    let e = JointLimits::from_model(&stuck).unwrap_err();
    assert!(
        matches!(&e, OcpError::JointLimit { joint, limit: "velocity", value, .. } if joint == "lift" && *value == 0.0),
        "{e:?}"
    );
    assert!(
        e.to_string().starts_with("joint 'lift': velocity limit 0"),
        "{e}"
    );
}

fn slow_joint(velocity: f64, duration: Duration, objective: Objective) -> SplineSpec {
    SplineSpec {
        grid: SplineGrid {
            n_control_points: 10,
            n_check_points: 10,
            ..Default::default()
        },
        duration,
        start: Boundary::Rest(vec![0.0; 4]),
        end: Boundary::Rest(vec![1.0, 0.0, 0.0, 0.0]),
        limits: JointLimits {
            velocity: vec![velocity; 4], // rad/s
            ..Default::default()
        },
        objective,
        ..SplineSpec::new(scara())
    }
}

/// `SplineSpec::new` caps a free `T` at 10 s without saying so: a plan whose `T` stopped at
/// its cap looked like any other. `duration_at_upper_bound` tells.
#[test]
fn a_duration_at_its_cap_is_flagged() {
    let default_cap = SplineSpec::new(scara()).duration;
    assert_eq!(
        default_cap,
        Duration::Free {
            initial: 1.0,
            lower: 0.05,
            upper: 10.0
        }
    );
    let solve = |spec: SplineSpec| {
        let p = SplineProblem::new(spec).unwrap();
        let r = p.solver(bahn_nlp::Settings::default()).unwrap().solve(&p);
        (p, r)
    };
    // minimum energy prefers slow motions: T ends at the (default) cap
    let (p, r) = solve(slow_joint(
        2.0,
        default_cap.clone(),
        Objective::minimum_energy(),
    ));
    assert_eq!(r.status, bahn_nlp::SolveStatus::Solved);
    assert!(p.duration(&r.w).unwrap() > 10.0 - 1e-5);
    assert!(p.duration_at_upper_bound(&r.w).unwrap());
    // minimum time needing T > 10 s (1 rad at ≤ 0.05 rad/s takes more than 20 s): no
    // solution within the cap
    let (p, r) = solve(slow_joint(0.05, default_cap, Objective::minimum_time()));
    assert_ne!(r.status, bahn_nlp::SolveStatus::Solved);
    // the last iterate points at the cap
    assert!(
        p.duration_at_upper_bound(&r.w).unwrap(),
        "{:?}",
        p.duration(&r.w)
    );
    // with a cap it does not reach, it solves and is not flagged
    let (p, r) = solve(slow_joint(
        0.05,
        Duration::Free {
            initial: 25.0,
            lower: 0.05,
            upper: 60.0,
        },
        Objective::minimum_time(),
    ));
    assert_eq!(r.status, bahn_nlp::SolveStatus::Solved);
    let t = p.duration(&r.w).unwrap();
    assert!(t > 20.0 && t < 60.0, "{t}");
    assert!(!p.duration_at_upper_bound(&r.w).unwrap());
    // a fixed duration is never "at its cap"; a wrong-length w is an error
    let fixed = SplineProblem::new(slow_joint(
        0.05,
        Duration::Fixed(30.0),
        Objective::minimum_energy(),
    ))
    .unwrap();
    let w = vec![0.0; fixed.num_variables()];
    assert!(!fixed.duration_at_upper_bound(&w).unwrap());
    assert!(fixed.duration_at_upper_bound(&w[1..]).is_err());
}

/// A result of another problem of the same shape (another end pose) handed to
/// The SCARA4 moving its first joint from rest at 0 to rest at `end` (rad), with velocity
/// and acceleration limits only (the rest as `SplineSpec::new` sets it).
fn scara_rest_to_rest(end: f64) -> SplineProblem {
    SplineProblem::new(SplineSpec {
        start: Boundary::Rest(vec![0.0; 4]),
        end: Boundary::Rest(vec![end, 0.0, 0.0, 0.0]),
        limits: JointLimits {
            velocity: vec![2.0; 4],
            acceleration: vec![20.0; 4],
            ..Default::default()
        },
        ..SplineSpec::new(scara())
    })
    .unwrap()
}

/// `refine_admissible` was verified and "refined" with a misleading stop reason (`NoRemedy`,
/// a jerk excess no check point could remove, in the review): now an error naming the
/// violated row. The problem's own result still refines.
#[test]
fn a_result_of_another_problem_is_refused() {
    let problem = scara_rest_to_rest;
    let a = problem(0.5);
    let r = a.solver(bahn_nlp::Settings::default()).unwrap().solve(&a);
    assert_eq!(r.status, bahn_nlp::SolveStatus::Solved);
    let e = refine_admissible(problem(0.8), r.clone(), &RefineSettings::default()).unwrap_err();
    match e {
        OcpError::ResultNotOfProblem { row, violation } => {
            let b = problem(0.8);
            assert!(row < b.num_constraints() + b.num_variables());
            assert!(violation > 100.0 * 1e-4, "{violation}");
        }
        other => panic!("{other:?}"),
    }
    assert!(
        refine_admissible(a, r, &RefineSettings::default())
            .unwrap()
            .is_admissible()
    );
}

/// `VerifySettings::tolerance` accepted any value (found by a review): at 0.5 a 46 % torque
/// excess was "admissible". Now every verifier, and the refinements through it, refuse a
/// tolerance outside `[0, MAX_VERIFY_TOLERANCE]`, NaN included.
#[test]
fn a_verifier_tolerance_that_would_hide_excesses_is_refused() {
    let make = || scara_rest_to_rest(0.5);
    let problem = make();
    let r = problem
        .solver(bahn_nlp::Settings::default())
        .unwrap()
        .solve(&problem);
    let shooting =
        furuta::swing_up(furuta_model(), StateTranscriptionChoice::MultipleShooting).unwrap();
    let mut w0 = vec![0.0; shooting.num_variables()];
    shooting.initial_point(&mut w0);
    for tolerance in [0.5, 0.0100001, -1e-9, f64::NAN, f64::INFINITY] {
        let settings = VerifySettings {
            tolerance,
            ..Default::default()
        };
        let named = |e: OcpError| {
            assert!(
                matches!(
                    e,
                    OcpError::InvalidSetting {
                        name: "tolerance",
                        ..
                    }
                ),
                "{tolerance}: {e}"
            )
        };
        named(verify(&problem, &r.w, &settings).unwrap_err());
        named(verify_state_space(&shooting, &w0, &settings).unwrap_err());
        let refine = RefineSettings {
            verify: settings,
            ..Default::default()
        };
        named(refine_admissible(make(), r.clone(), &refine).unwrap_err());
    }
    // the loosest accepted one and the strictest
    for tolerance in [MAX_VERIFY_TOLERANCE, 0.0] {
        let settings = VerifySettings {
            tolerance,
            ..Default::default()
        };
        assert!(verify(&problem, &r.w, &settings).is_ok());
    }
}
