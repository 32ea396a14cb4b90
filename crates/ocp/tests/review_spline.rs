//! Review of the B-spline collocation path: derivatives with every constraint kind at once
//! (parameters included), the verifier's limit kinds and edge cases, trajectory sampling, and
//! input validation.

use bahn_dynamics::DynamicModel;
use bahn_nlp::Problem;
use bahn_nlp::dual::num_dual::DualNum;
use bahn_ocp::scara4;
use bahn_ocp::*;

fn scara() -> DynamicModel {
    scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots")).unwrap()
}

#[derive(Debug)]
struct SoftAbs;
impl CostFunction for SoftAbs {
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T {
        y.iter()
            .fold(T::zero(), |s, &v| s + (v * v + T::from(0.1)).sqrt())
    }
}

fn tip(axis: usize, parameter: Option<usize>, velocity: f64) -> PointTerm {
    PointTerm::TipPosition {
        axis,
        parameter,
        velocity,
    }
}

/// Every constraint kind and every objective term at once.
fn everything(degree: usize, duration: Duration, start: Boundary) -> SplineSpec {
    let model = scara();
    let motor: Vec<f64> = model.drives().iter().map(|d| d.max_motor_torque).collect();
    let initial = if matches!(start, Boundary::Free) {
        vec![
            PointConstraint::equal(PointTerm::JointPosition, scara4::Q0.to_vec()),
            PointConstraint::equal(PointTerm::JointVelocity, vec![0.0; 4]),
        ]
    } else {
        Vec::new()
    };
    SplineSpec {
        grid: SplineGrid {
            degree,
            n_control_points: 9,
            n_check_points: 5,
        },
        duration,
        start,
        end: Boundary::Free,
        limits: JointLimits {
            position_lower: vec![-1.65; 4],
            position_upper: vec![1.65; 4],
            velocity: vec![2.5, 2.5, 5.8, 5.8],
            acceleration: vec![40.0, 40.0, 80.0, 80.0],
            jerk: vec![900.0; 4],
        },
        path: vec![
            PointConstraint::symmetric(PointTerm::MotorTorque, motor),
            PointConstraint::symmetric(PointTerm::JointTorque, vec![50.0; 4]),
            PointConstraint::new(tip(0, Some(0), 0.0), vec![f64::NEG_INFINITY], vec![0.02]),
            PointConstraint::new(tip(1, Some(1), 0.1), vec![0.0], vec![f64::INFINITY]),
            PointConstraint::symmetric(PointTerm::TipVelocity { axis: 0 }, vec![3.0]),
        ],
        terminal: vec![
            PointConstraint::equal(tip(0, Some(0), 0.0), vec![0.0]),
            PointConstraint::equal(tip(1, Some(1), 0.2), vec![0.0]),
            PointConstraint::equal(PointTerm::TipVelocity { axis: 1 }, vec![0.2]),
            PointConstraint::equal(PointTerm::TipAngularVelocity { axis: 2 }, vec![0.0]),
            PointConstraint::equal(PointTerm::JointAcceleration, vec![0.0; 4]),
        ],
        initial,
        objective: Objective {
            time: 1.0,
            pseudo_energy: 1e-2,
            integral: vec![CostTerm::new(PointTerm::JointTorque, vec![1e-3; 4])],
            terminal: vec![
                CostTerm::new(PointTerm::JointPosition, vec![0.1; 4]).with_target(vec![0.2; 4]),
            ],
            custom_integral: vec![CustomCost::new(vec![PointTerm::MotorTorque], SoftAbs)],
            custom_terminal: vec![CustomCost::new(
                vec![PointTerm::TipVelocity { axis: 0 }, PointTerm::JointVelocity],
                SoftAbs,
            )],
            quadrature_nodes: 2,
        },
        parameters: vec![0.8, -0.25],
        extra_check_points: vec![0.33, 0.71],
        path_back_off: 0.0,
        model,
    }
}

/// A non-optimal point away from rest (no velocity near the steep smooth Coulomb sign).
fn point(p: &SplineProblem) -> Vec<f64> {
    let mut w = vec![0.0; p.num_variables()];
    p.initial_point(&mut w);
    for (k, x) in w.iter_mut().enumerate() {
        *x += 0.3 * ((k as f64) * 0.77 + 0.3).sin();
    }
    if let Some(t) = p.duration_index() {
        w[t] = 0.7;
    }
    w
}

fn check_all(spec: SplineSpec, label: &str) {
    let p = SplineProblem::new(spec).unwrap();
    let w = point(&p);
    let params = p.spec().parameters.clone();
    let lambda: Vec<f64> = (0..p.num_constraints())
        .map(|k| ((k as f64) * 0.37).cos())
        .collect();
    let opts = bahn_nlp::check::CheckOptions {
        lambda: Some(lambda.clone()),
        tol: 1e-4,
        sigma: 0.7,
        ..Default::default()
    };
    let report = bahn_nlp::check::check_derivatives(&p, &w, &params, &opts).unwrap();
    assert!(report.passed(), "{label}: {report:#?}");
    assert!(report.compared > 1000, "{label}: {report:?}");

    // Jᵀ v without the Jacobian equals the Jacobian's transpose times v.
    let js = p.jacobian_structure();
    let mut jv = vec![0.0; js.len()];
    p.jacobian_values(&w, &params, &mut jv);
    let mut jt = vec![0.0; p.num_variables()];
    for (k, &(r, c)) in js.iter().enumerate() {
        jt[c] += jv[k] * lambda[r];
    }
    let mut out = vec![0.0; p.num_variables()];
    assert!(p.jacobian_transpose_product(&w, &params, &lambda, &mut out));
    for c in 0..out.len() {
        assert!(
            (out[c] - jt[c]).abs() <= 1e-10 * (1.0 + jt[c].abs()),
            "{label}: Jᵀv[{c}] {} vs {}",
            out[c],
            jt[c]
        );
    }

    // Parametric derivatives against central differences in p.
    let ps = p.constraint_parameter_jacobian_structure().unwrap();
    let mut pv = vec![0.0; ps.len()];
    p.constraint_parameter_jacobian_values(&w, &params, &mut pv)
        .unwrap();
    let m = p.num_constraints();
    let mut dense = vec![0.0; m * params.len()];
    for (k, &(r, c)) in ps.iter().enumerate() {
        dense[r * params.len() + c] += pv[k];
    }
    let h = 1e-6;
    for c in 0..params.len() {
        let (mut pp, mut pm) = (params.clone(), params.clone());
        pp[c] += h;
        pm[c] -= h;
        let (mut gp, mut gm) = (vec![0.0; m], vec![0.0; m]);
        p.constraints(&w, &pp, &mut gp);
        p.constraints(&w, &pm, &mut gm);
        for r in 0..m {
            let fd = (gp[r] - gm[r]) / (2.0 * h);
            assert!(
                (fd - dense[r * params.len() + c]).abs() < 1e-6,
                "{label}: ∂g{r}/∂p{c}: fd {fd} vs {}",
                dense[r * params.len() + c]
            );
        }
        // The objective does not depend on p, and neither does ∇_w(λᵀg) (no mixed Hessian).
        assert_eq!(p.objective(&w, &pp), p.objective(&w, &pm), "{label}");
        let (mut jp, mut jm) = (vec![0.0; js.len()], vec![0.0; js.len()]);
        p.jacobian_values(&w, &pp, &mut jp);
        p.jacobian_values(&w, &pm, &mut jm);
        for k in 0..js.len() {
            assert!((jp[k] - jm[k]).abs() < 1e-9, "{label}: mixed Hessian entry");
        }
    }
    assert!(p.lagrangian_mixed_hessian_structure().unwrap().is_empty());
}

#[test]
fn derivatives_with_every_constraint_and_cost_kind() {
    let free = Duration::Free {
        initial: 0.7,
        lower: 0.05,
        upper: 5.0,
    };
    let rest = Boundary::Rest(scara4::Q0.to_vec());
    check_all(everything(3, free.clone(), rest.clone()), "p=3 free T rest");
    check_all(
        everything(3, Duration::Fixed(0.7), rest.clone()),
        "p=3 fixed T rest",
    );
    check_all(
        everything(3, free.clone(), Boundary::Free),
        "p=3 free start",
    );
    check_all(everything(4, free.clone(), rest.clone()), "p=4");
    check_all(everything(5, Duration::Fixed(0.7), Boundary::Free), "p=5");
}

/// A slow rest-to-rest specification: the smoothstep guess on `T = 10 s` is well inside
/// every limit.
fn slow_spec(limits: JointLimits, degree: usize) -> SplineSpec {
    SplineSpec {
        grid: SplineGrid {
            degree,
            n_control_points: 12,
            n_check_points: 10,
        },
        duration: Duration::Fixed(10.0),
        start: Boundary::Rest(vec![0.0; 4]),
        end: Boundary::Rest(vec![0.5, -0.3, 0.02, 0.4]),
        limits,
        ..SplineSpec::new(scara())
    }
}

/// The problem of [`slow_spec`].
fn slow(limits: JointLimits, degree: usize) -> SplineProblem {
    SplineProblem::new(slow_spec(limits, degree)).unwrap()
}

fn guess(p: &SplineProblem) -> Vec<f64> {
    let mut w = vec![0.0; p.num_variables()];
    p.initial_point(&mut w);
    w
}

/// An infinite kinematic limit ("no limit on this joint", accepted by the specification)
/// must not make the verifier report an infinite violation: `(|x| − ∞)/∞` is NaN.
#[test]
fn infinite_kinematic_limits_verify() {
    let inf = f64::INFINITY;
    let p = slow(
        JointLimits {
            velocity: vec![2.0, inf, inf, inf],
            acceleration: vec![inf, 20.0, inf, inf],
            jerk: vec![inf, inf, inf, 100.0],
            ..Default::default()
        },
        3,
    );
    let r = verify(&p, &guess(&p), &VerifySettings::default()).unwrap();
    for v in &r.violations {
        assert!(v.worst.is_finite() && v.worst < -0.5, "{v:?}");
    }
    assert!(r.admissible, "{r:?}");
}

/// A limit of an order above the degree cannot be imposed by the control points (a degree-2
/// spline's jerk is a Dirac pulse at the knots); it must be rejected, not dropped silently
/// while the verifier (which sees a zero jerk) calls the plan admissible.
#[test]
fn limits_above_the_degree_are_rejected() {
    let spec = |degree: usize, limits: JointLimits| slow_spec(limits, degree);
    let jerk = JointLimits {
        jerk: vec![1e-6; 4],
        ..Default::default()
    };
    let e = SplineProblem::new(spec(2, jerk.clone())).unwrap_err();
    assert!(
        matches!(e, OcpError::InvalidSetting { name: "jerk", .. }),
        "{e}"
    );
    let acc = JointLimits {
        acceleration: vec![1e-6; 4],
        ..Default::default()
    };
    let e = SplineProblem::new(spec(1, acc)).unwrap_err();
    assert!(
        matches!(
            e,
            OcpError::InvalidSetting {
                name: "acceleration",
                ..
            }
        ),
        "{e}"
    );
    // at the degree itself the limit is a convex-hull row and stays accepted
    assert!(SplineProblem::new(spec(3, jerk)).is_ok());
}

/// Bad values the specification let through.
#[test]
fn inconsistent_specifications_are_rejected() {
    let base = || SplineSpec {
        start: Boundary::Rest(vec![0.0; 4]),
        end: Boundary::Rest(vec![0.5; 4]),
        ..SplineSpec::new(scara())
    };
    let bad = |spec: SplineSpec| SplineProblem::new(spec).unwrap_err();
    // a rest position outside the position limits (the fixed control points carry no bounds)
    let e = bad(SplineSpec {
        limits: JointLimits {
            position_lower: vec![-1.0; 4],
            position_upper: vec![0.4; 4],
            ..Default::default()
        },
        ..base()
    });
    assert!(
        matches!(e, OcpError::InvalidValue { index: 0, value, .. } if value == 0.5),
        "{e}"
    );
    // infinite duration bounds / guess
    let e = bad(SplineSpec {
        duration: Duration::Free {
            initial: f64::INFINITY,
            lower: f64::INFINITY,
            upper: f64::INFINITY,
        },
        ..base()
    });
    assert!(
        matches!(
            e,
            OcpError::InvalidSetting {
                name: "Duration::Free lower",
                ..
            }
        ),
        "{e}"
    );
    // position bounds that exclude everything
    let e = bad(SplineSpec {
        limits: JointLimits {
            position_lower: vec![-1.0, f64::INFINITY, -1.0, -1.0],
            ..Default::default()
        },
        ..base()
    });
    assert!(matches!(e, OcpError::InvalidValue { index: 1, .. }), "{e}");
    let e = bad(SplineSpec {
        limits: JointLimits {
            position_upper: vec![1.0, 1.0, f64::NEG_INFINITY, 1.0],
            ..Default::default()
        },
        ..base()
    });
    assert!(matches!(e, OcpError::InvalidValue { index: 2, .. }), "{e}");
    // a row bound pair that no value satisfies (+∞ ≤ g ≤ +∞)
    let e = bad(SplineSpec {
        path: vec![PointConstraint::new(
            PointTerm::JointVelocity,
            vec![0.0, f64::INFINITY, 0.0, 0.0],
            vec![1.0, f64::INFINITY, 1.0, 1.0],
        )],
        ..base()
    });
    assert!(
        matches!(&e, OcpError::Constraint { list: "path", position: 0, source, .. }
            if matches!(**source, OcpError::InvalidValue { index: 1, .. })),
        "{e}"
    );
}

/// `sample_into` with short buffers is an error, not a panic.
#[test]
fn sample_into_checks_its_buffers() {
    let p = slow(JointLimits::default(), 3);
    let traj = p.trajectory(&guess(&p)).unwrap();
    let mut ws = traj.spline().workspace();
    let mut x = TrajectorySample::zeros(4);
    let mut short = vec![0.0; 8];
    assert!(matches!(
        traj.sample_into(1.0, &mut ws, &mut short, &mut x),
        Err(OcpError::DimensionMismatch { .. })
    ));
    let mut buf = vec![0.0; 16];
    let mut small = TrajectorySample::zeros(2);
    assert!(matches!(
        traj.sample_into(1.0, &mut ws, &mut buf, &mut small),
        Err(OcpError::DimensionMismatch { .. })
    ));
}

/// q̇, q̈, q⃛ are the time derivatives of q, q̇, q̈ (central differences), at the ends too;
/// samples outside [0, T] are errors; the torques are the model's inverse dynamics.
#[test]
fn trajectory_rates_are_time_derivatives() {
    let p = slow(JointLimits::default(), 5);
    let mut w = guess(&p);
    for (k, x) in w.iter_mut().enumerate() {
        *x += 0.05 * (k as f64 * 0.9).sin();
    }
    let traj = p.trajectory(&w).unwrap();
    let t_end = traj.duration();
    let h = 1e-5;
    for &t in &[h, 0.37, 2.5, 5.0, 9.1, t_end - h] {
        let (a, b, c) = (
            traj.sample(t - h).unwrap(),
            traj.sample(t).unwrap(),
            traj.sample(t + h).unwrap(),
        );
        for i in 0..4 {
            let fd = |f: &dyn Fn(&TrajectorySample) -> f64| (f(&c) - f(&a)) / (2.0 * h);
            let v = fd(&|s| s.position[i]);
            let acc = fd(&|s| s.velocity[i]);
            let j = fd(&|s| s.acceleration[i]);
            assert!(
                (v - b.velocity[i]).abs() < 1e-7,
                "t {t}: q̇ {v} vs {}",
                b.velocity[i]
            );
            assert!((acc - b.acceleration[i]).abs() < 1e-7, "t {t}: q̈");
            assert!(
                (j - b.jerk[i]).abs() < 1e-6,
                "t {t}: q⃛ {j} vs {}",
                b.jerk[i]
            );
        }
    }
    let end = traj.sample(t_end).unwrap();
    assert_eq!(end.position, p.control_points(&w).unwrap()[44..48].to_vec());
    assert!(end.velocity.iter().all(|v| v.abs() < 1e-12), "{end:?}");
    assert!(traj.sample(t_end * (1.0 + 1e-6)).is_err());
    assert!(traj.sample(-1e-6).is_err());
    // within SAMPLE_TIME_TOLERANCE of an end: that end
    assert_eq!(traj.sample(-1e-300).unwrap().time, 0.0);
    assert!(traj.sample(f64::NAN).is_err());
    let model = &p.spec().model;
    let mut ws = bahn_dynamics::Workspace::new(model);
    let x = traj.sample(3.3).unwrap();
    let mut tau = vec![0.0; 4];
    model
        .joint_torques(
            &mut ws,
            &x.position,
            &x.velocity,
            &x.acceleration,
            bahn_dynamics::FrictionMode::Smooth,
            &mut tau,
        )
        .unwrap();
    assert_eq!(traj.joint_torques(3.3).unwrap(), tau);
}

/// Degrees 1 and 2 (no limits above the degree): the same derivative checks. A rest
/// boundary needs degree 2 at least, so degree 1 starts free (with the initial rows).
#[test]
fn derivatives_at_low_degrees() {
    for degree in [1, 2] {
        let start = if degree == 1 {
            Boundary::Free
        } else {
            Boundary::Rest(scara4::Q0.to_vec())
        };
        let mut spec = everything(
            degree,
            Duration::Free {
                initial: 0.7,
                lower: 0.05,
                upper: 5.0,
            },
            start,
        );
        spec.limits.jerk.clear();
        if degree == 1 {
            spec.limits.acceleration.clear();
        }
        check_all(spec, &format!("p={degree}"));
    }
}

/// Non-finite objective weights are rejected with the value (they made every objective NaN).
#[test]
fn non_finite_objective_weights_are_rejected() {
    for (time, pseudo_energy) in [
        (f64::NAN, 0.0),
        (f64::INFINITY, 0.0),
        (1.0, f64::NAN),
        (1.0, -1.0),
    ] {
        let e = SplineProblem::new(SplineSpec {
            objective: Objective {
                time,
                pseudo_energy,
                ..Objective::default()
            },
            ..SplineSpec::new(scara())
        })
        .unwrap_err();
        assert!(
            matches!(e, OcpError::InvalidSetting { name, .. } if name.starts_with("objective")),
            "{time} {pseudo_energy}: {e}"
        );
    }
}

/// `interpolation_guess` with configurations of different lengths is an error (it indexed out
/// of range).
#[test]
fn interpolation_guess_checks_its_configurations() {
    let kv = bahn_bspline::KnotVector::open_uniform(3, 8).unwrap();
    assert!(matches!(
        interpolation_guess(&kv, &[0.0; 4], &[1.0; 3]),
        Err(OcpError::DimensionMismatch {
            expected: 4,
            got: 3,
            ..
        })
    ));
    assert!(matches!(
        interpolation_guess(&kv, &[0.0, f64::NAN], &[1.0; 2]),
        Err(OcpError::InvalidValue { index: 1, .. })
    ));
    let g = interpolation_guess(&kv, &[0.0; 2], &[1.0, -1.0]).unwrap();
    assert_eq!((g[0], g[14], g[15]), (0.0, 1.0, -1.0));
}

/// `variables_from` refuses a non-finite or non-positive free duration (a NaN guess passed).
#[test]
fn variables_from_checks_the_duration() {
    let p = SplineProblem::new(SplineSpec::new(scara())).unwrap();
    let ctrl = vec![0.1; 80];
    for t in [f64::NAN, 0.0, -1.0, f64::INFINITY] {
        assert!(
            matches!(
                p.variables_from(&ctrl, t),
                Err(OcpError::InvalidSetting {
                    name: "duration",
                    ..
                })
            ),
            "{t}"
        );
    }
    assert_eq!(
        p.duration(&p.variables_from(&ctrl, 0.4).unwrap()).unwrap(),
        0.4
    );
    // a fixed duration ignores the argument
    let fixed = SplineProblem::new(SplineSpec {
        duration: Duration::Fixed(2.0),
        ..SplineSpec::new(scara())
    })
    .unwrap();
    assert_eq!(
        fixed
            .duration(&fixed.variables_from(&ctrl, f64::NAN).unwrap())
            .unwrap(),
        2.0
    );
}

/// An extra check point at the instant of another check point (uniform or extra) is
/// rejected: it would only repeat that point's rows, linearly dependent constraints that
/// break LICQ for the sensitivities. Distinct extra points are accepted.
#[test]
fn repeated_check_points_are_rejected() {
    let spec = |extra: Vec<f64>| SplineSpec {
        grid: SplineGrid {
            degree: 3,
            n_control_points: 12,
            n_check_points: 5, // τ = 0, 0.25, 0.5, 0.75, 1
        },
        extra_check_points: extra,
        ..SplineSpec::new(scara())
    };
    for (extra, bad) in [
        (vec![0.5], 0),
        (vec![0.3, 1.0], 1),
        (vec![0.3, 0.6, 0.3], 2),
        (vec![0.3, 0.3 + 1e-13], 1),
    ] {
        let e = SplineProblem::new(spec(extra.clone())).unwrap_err();
        assert!(
            matches!(e, OcpError::InvalidValue { index, .. } if index == bad),
            "{extra:?}: {e}"
        );
    }
    let p = SplineProblem::new(spec(vec![0.3, 0.6, 0.3 + 1e-9])).unwrap();
    assert_eq!(p.check_points().len(), 8);
}
