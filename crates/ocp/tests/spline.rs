//! The B-spline transcription's building blocks against independent computations, and its
//! input validation.

use bahn_bspline::{BSpline, KnotVector};
use bahn_dynamics::DynamicModel;
use bahn_nlp::Problem;
use bahn_ocp::*;

fn scara() -> DynamicModel {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    DynamicModel::from_urdf_file(path, "base_link", "ee").unwrap()
}

/// The velocity/acceleration/jerk rows at T = 1 equal the control points of bahn-bspline's
/// derivative curves (2.2.7).
#[test]
fn derivative_rows_are_the_derivative_control_points() {
    let spec = SplineSpec {
        duration: Duration::Fixed(1.0),
        limits: JointLimits {
            velocity: vec![1.0; 4],
            acceleration: vec![1.0; 4],
            jerk: vec![1.0; 4],
            ..Default::default()
        },
        ..SplineSpec::new(scara())
    };
    let p = SplineProblem::new(spec).unwrap();
    let w: Vec<f64> = (0..p.num_variables())
        .map(|k| ((k * 7 % 11) as f64 * 0.3).sin())
        .collect();
    let mut g = vec![0.0; p.num_constraints()];
    p.constraints(&w, &[], &mut g);
    let curve = BSpline::new(
        KnotVector::open_uniform(3, 20).unwrap(),
        4,
        p.control_points(&w).unwrap(),
    )
    .unwrap();
    let mut row = 0;
    for k in 1..=3 {
        let d = curve.derivative_curve_of_order(k);
        for (a, b) in g[row..row + d.control_points().len()]
            .iter()
            .zip(d.control_points())
        {
            assert!(
                (a - b).abs() < 1e-12 * (1.0 + b.abs()),
                "order {k}: {a} vs {b}"
            );
        }
        row += d.control_points().len();
    }
    assert_eq!(row, p.num_constraints());
}

/// T scales the rows as 1/T^k.
#[test]
fn rows_scale_with_the_duration() {
    let limits = JointLimits {
        velocity: vec![1.0; 4],
        acceleration: vec![1.0; 4],
        ..Default::default()
    };
    let make = |t: f64| {
        SplineProblem::new(SplineSpec {
            duration: Duration::Fixed(t),
            limits: limits.clone(),
            ..SplineSpec::new(scara())
        })
        .unwrap()
    };
    let (a, b) = (make(1.0), make(2.0));
    let w: Vec<f64> = (0..a.num_variables())
        .map(|k| (k as f64 * 0.1).cos())
        .collect();
    let (mut ga, mut gb) = (
        vec![0.0; a.num_constraints()],
        vec![0.0; b.num_constraints()],
    );
    a.constraints(&w, &[], &mut ga);
    b.constraints(&w, &[], &mut gb);
    for r in 0..76 {
        assert!((ga[r] - 2.0 * gb[r]).abs() < 1e-12);
    }
    for r in 76..148 {
        assert!((ga[r] - 4.0 * gb[r]).abs() < 1e-12);
    }
}

#[test]
fn bad_input_is_rejected_with_the_value() {
    let bad = |spec: SplineSpec| SplineProblem::new(spec).unwrap_err();
    assert!(matches!(
        bad(SplineSpec {
            duration: Duration::Fixed(-1.0),
            ..SplineSpec::new(scara())
        }),
        OcpError::InvalidSetting {
            name: "duration",
            ..
        }
    ));
    assert!(matches!(
        bad(SplineSpec {
            start: Boundary::Rest(vec![0.0; 3]),
            ..SplineSpec::new(scara())
        }),
        OcpError::DimensionMismatch {
            expected: 4,
            got: 3,
            ..
        }
    ));
    assert!(matches!(
        bad(SplineSpec {
            limits: JointLimits {
                velocity: vec![1.0, -1.0, 1.0, 1.0],
                ..Default::default()
            },
            ..SplineSpec::new(scara())
        }),
        OcpError::InvalidValue { index: 1, .. }
    ));
    let term = PointTerm::TipPosition {
        axis: 0,
        parameter: Some(3),
        velocity: 0.0,
    };
    assert!(matches!(
        bad(SplineSpec {
            path: vec![PointConstraint::new(term, vec![0.0], vec![1.0])],
            ..SplineSpec::new(scara())
        }),
        OcpError::Constraint { list: "path", source, .. }
            if *source == OcpError::ParameterIndex { index: 3, count: 0 }
    ));
    assert!(matches!(
        bad(SplineSpec {
            path: vec![PointConstraint::new(
                PointTerm::JointVelocity,
                vec![1.0; 4],
                vec![0.0; 4]
            )],
            ..SplineSpec::new(scara())
        }),
        OcpError::Constraint { source, .. } if matches!(*source, OcpError::InvalidValue { .. })
    ));
    assert!(matches!(
        bad(SplineSpec { extra_check_points: vec![1.5], ..SplineSpec::new(scara()) }),
        OcpError::InvalidValue { value, .. } if value == 1.5
    ));
    assert!(matches!(
        bad(SplineSpec { path_back_off: -1e-6, ..SplineSpec::new(scara()) }),
        OcpError::InvalidValue { value, .. } if value == -1e-6
    ));
}

/// `path_back_off` tightens the path rows' inequality bounds on the verifier's relative scale
/// (a symmetric limit by `δ L`, a general bound by `δ max(1, |b|)`) and keeps equality rows.
#[test]
fn path_back_off_tightens_inequality_path_rows_only() {
    let delta = 1e-3;
    let path = vec![
        PointConstraint::new(PointTerm::JointVelocity, vec![-2.0; 4], vec![2.0; 4]),
        PointConstraint::new(
            PointTerm::JointVelocity,
            vec![-f64::INFINITY; 4],
            vec![0.5; 4],
        ),
        PointConstraint::new(PointTerm::JointVelocity, vec![0.0; 4], vec![0.0; 4]),
    ];
    let bounds = |back_off: f64| {
        let spec = SplineSpec {
            path: path.clone(),
            path_back_off: back_off,
            ..SplineSpec::new(scara())
        };
        let p = SplineProblem::new(spec).unwrap();
        let (mut wl, mut wu) = (vec![0.0; p.num_variables()], vec![0.0; p.num_variables()]);
        let (mut gl, mut gu) = (
            vec![0.0; p.num_constraints()],
            vec![0.0; p.num_constraints()],
        );
        p.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
        (gl, gu)
    };
    let (gl0, gu0) = bounds(0.0);
    let (gl, gu) = bounds(delta);
    let mut seen = [false; 3];
    for k in 0..gl0.len() {
        let (lo, hi) = (gl0[k], gu0[k]);
        if lo == -2.0 && hi == 2.0 {
            assert_eq!((gl[k], gu[k]), (-2.0 * (1.0 - delta), 2.0 * (1.0 - delta)));
            seen[0] = true;
        } else if hi == 0.5 {
            assert_eq!((gl[k], gu[k]), (lo, 0.5 - delta));
            seen[1] = true;
        } else if lo == 0.0 && hi == 0.0 {
            assert_eq!((gl[k], gu[k]), (0.0, 0.0));
            seen[2] = true;
        }
    }
    assert_eq!(seen, [true; 3]);
}

/// An infeasible task is reported as a failed solve and never verified as admissible.
#[test]
fn infeasible_task_is_not_admissible() {
    // 1 rad in at most 0.1 s with |q̇| ≤ 1 rad/s is impossible.
    let spec = SplineSpec {
        duration: Duration::Free {
            initial: 0.1,
            lower: 0.05,
            upper: 0.1,
        },
        start: Boundary::Rest(vec![0.0; 4]),
        end: Boundary::Rest(vec![1.0, 0.0, 0.0, 0.0]),
        limits: JointLimits {
            velocity: vec![1.0; 4],
            ..Default::default()
        },
        ..SplineSpec::new(scara())
    };
    let plan = solve_admissible(spec, None, &RefineSettings::default()).unwrap();
    assert!(!plan.is_admissible());
    assert_ne!(plan.result.status, bahn_nlp::SolveStatus::Solved);
}
