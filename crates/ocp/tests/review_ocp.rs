//! Review of the spline accessors, rest boundaries, the refinement's stopping, trajectory
//! sampling and the guesses: each test fails on the code before its fix (see the commit).

use bahn_dynamics::DynamicModel;
use bahn_nlp::{Problem, Settings, SolveStatus};
use bahn_ocp::scara4;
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
