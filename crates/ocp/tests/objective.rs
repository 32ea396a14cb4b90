//! Integral (Lagrange) and terminal (Mayer) cost terms of the B-spline transcription: exact
//! derivatives against central differences, the quadrature against an independent fine
//! Simpson rule on the sampled trajectory, a closed-form optimum, and bad input.

use bahn_dynamics::DynamicModel;
use bahn_nlp::{Problem, Settings, SolveStatus};
use bahn_ocp::scara4::{self, Variant};
use bahn_ocp::*;

fn scara() -> DynamicModel {
    scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots")).unwrap()
}

/// A rest-to-rest SCARA4 task with the conveyor specification's joint and motor-torque limits
/// and `objective`.
fn task(objective: Objective, duration: Duration) -> SplineProblem {
    task_with(scara(), objective, duration)
}

fn task_with(model: DynamicModel, objective: Objective, duration: Duration) -> SplineProblem {
    let base = scara4::spec(model, 0.8, Variant::Torque).unwrap();
    let spec = SplineSpec {
        objective,
        duration,
        end: Boundary::Rest(vec![1.0, -0.8, 0.3, 0.05]),
        terminal: Vec::new(),
        parameters: Vec::new(),
        path: base
            .path
            .into_iter()
            .filter(|c| c.term.parameter().is_none())
            .collect(),
        ..base
    };
    SplineProblem::new(spec).unwrap()
}

/// `∫₀ᵀ Σ τ_i² dt` of a trajectory by composite Simpson on 20 000 intervals.
fn torque_squared_simpson(traj: &Trajectory) -> f64 {
    let (k, t_end) = (20_000, traj.duration());
    let h = t_end / k as f64;
    let f = |t: f64| {
        traj.joint_torques(t)
            .unwrap()
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
    };
    let mut s = f(0.0) + f(t_end);
    for j in 1..k {
        s += if j % 2 == 1 { 4.0 } else { 2.0 } * f(j as f64 * h);
    }
    s * h / 3.0
}

fn mixed_objective() -> Objective {
    Objective {
        time: 0.3,
        pseudo_energy: 1e-3,
        integral: vec![
            CostTerm::new(PointTerm::JointTorque, vec![1e-3, 2e-3, 1e-2, 3e-2]),
            CostTerm::new(
                PointTerm::TipPosition {
                    axis: 1,
                    parameter: None,
                    velocity: 0.0,
                },
                vec![0.5],
            )
            .with_target(vec![0.1]),
        ],
        terminal: vec![
            CostTerm::new(PointTerm::JointVelocity, vec![0.2; 4])
                .with_target(vec![0.1, -0.1, 0.0, 0.2]),
            CostTerm::new(
                PointTerm::TipPosition {
                    axis: 0,
                    parameter: None,
                    velocity: 0.0,
                },
                vec![3.0],
            )
            .with_target(vec![0.4]),
        ],
        quadrature_nodes: 3,
    }
}

#[test]
fn cost_term_derivatives_match_finite_differences() {
    // Free end (so that the Mayer terms are not constant), free T, path constraints as well.
    let base = task(
        mixed_objective(),
        Duration::Free {
            initial: 0.6,
            lower: 0.1,
            upper: 5.0,
        },
    );
    let spec = SplineSpec {
        end: Boundary::Free,
        ..base.spec().clone()
    };
    let p = SplineProblem::new(spec).unwrap();
    let mut w = vec![0.0; p.num_variables()];
    p.initial_point(&mut w);
    for (k, x) in w.iter_mut().enumerate() {
        *x += 0.05 * ((k as f64) * 0.61).sin();
    }
    for (sigma, lambda) in [(1.0, 0.0), (0.7, 0.3)] {
        let opts = bahn_nlp::check::CheckOptions {
            lambda: Some(vec![lambda; p.num_constraints()]),
            sigma,
            tol: 1e-5,
            ..Default::default()
        };
        let report = bahn_nlp::check::check_derivatives(&p, &w, &[], &opts).unwrap();
        assert!(report.compared > 3000, "{report:?}");
        assert!(report.passed(), "σ = {sigma}: {report:?}");
    }
}

/// The SCARA4 without Coulomb friction: its smooth sign `tanh(q̇/ε)` with `ε = 0.01 rad/s`
/// makes the torque jump within a few milliseconds wherever a joint velocity changes sign, which
/// no fixed quadrature resolves (nor needs to, for an objective).
fn scara_viscous_only() -> DynamicModel {
    let mut m = scara();
    let friction = m
        .friction()
        .iter()
        .map(|f| bahn_dynamics::Friction {
            coulomb: 0.0,
            static_friction: 0.0,
            ..*f
        })
        .collect();
    m.set_friction(friction).unwrap();
    m
}

#[test]
fn torque_integral_matches_a_fine_simpson_rule() {
    let task = |o, d| task_with(scara_viscous_only(), o, d);
    let p = task(Objective::minimum_torque_squared(4), Duration::Fixed(0.7));
    let mut w = vec![0.0; p.num_variables()];
    p.initial_point(&mut w);
    for (k, x) in w.iter_mut().enumerate() {
        *x += 0.1 * ((k as f64) * 1.3).cos();
    }
    let reference = torque_squared_simpson(&p.trajectory(&w).unwrap());
    let value = p.objective(&w, &[]);
    assert!(reference > 1.0, "{reference}");
    assert!(
        (value - reference).abs() < 1e-6 * reference,
        "{value} vs {reference}"
    );
    // One node per span is the midpoint rule: visibly less accurate, so the check can fail.
    let coarse = task(
        Objective {
            quadrature_nodes: 1,
            ..Objective::minimum_torque_squared(4)
        },
        Duration::Fixed(0.7),
    );
    let rough = coarse.objective(&w, &[]);
    assert!(
        (rough - reference).abs() > 1e-5 * reference,
        "{rough} vs {reference}"
    );
}

/// `min ∫₀ᵀ q̈² dt + w (q(T) − g)²` with `q(0) = q̇(0) = 0` and a free end: the optimum is the
/// cubic `q = a t² + b t³` with `q̈(T) = 0` and `q⃛(T) = w (q(T) − g)`, i.e.
/// `b = −w g / (6 + 2 w T³)`, `a = −3 b T`, `q(T) = g w T³ / (3 + w T³)`, `J = 12 b² T³ + w (q(T) − g)²`.
/// Cubics lie in the spline space and the integrand is quadratic per span, so the transcription
/// must reproduce it exactly.
#[test]
fn lagrange_plus_mayer_matches_the_closed_form() {
    let (t_end, wt) = (1.3, 10.0);
    let goal = [0.5, -0.2, 0.3, 0.1];
    let spec = SplineSpec {
        duration: Duration::Fixed(t_end),
        initial: vec![
            PointConstraint::equal(PointTerm::JointPosition, vec![0.0; 4]),
            PointConstraint::equal(PointTerm::JointVelocity, vec![0.0; 4]),
        ],
        objective: Objective {
            integral: vec![CostTerm::new(PointTerm::JointAcceleration, vec![1.0; 4])],
            terminal: vec![
                CostTerm::new(PointTerm::JointPosition, vec![wt; 4]).with_target(goal.to_vec()),
            ],
            quadrature_nodes: 2,
            ..Objective::default()
        },
        grid: SplineGrid {
            n_control_points: 8,
            n_check_points: 0,
            ..SplineGrid::default()
        },
        ..SplineSpec::new(scara())
    };
    let p = SplineProblem::new(spec).unwrap();
    let mut solver = p.solver(Settings::default()).unwrap();
    let r = solver.solve(&p);
    assert_eq!(r.status, SolveStatus::Solved);
    let traj = p.trajectory(&r.w).unwrap();
    let end = traj.sample(t_end).unwrap();
    let mut j_expected = 0.0;
    for (i, &g) in goal.iter().enumerate() {
        let b = -wt * g / (6.0 + 2.0 * wt * t_end.powi(3));
        let q_end = g * wt * t_end.powi(3) / (3.0 + wt * t_end.powi(3));
        assert!(
            (end.position[i] - q_end).abs() < 1e-7,
            "joint {i}: {} vs {q_end}",
            end.position[i]
        );
        j_expected += 12.0 * b * b * t_end.powi(3) + wt * (q_end - g).powi(2);
    }
    assert!(
        (r.objective - j_expected).abs() < 1e-7 * j_expected,
        "{} vs {j_expected}",
        r.objective
    );
}

#[test]
fn minimum_torque_squared_beats_the_pseudo_energy_plan_on_its_own_measure() {
    // At 1.5 times the minimum time, as in the thesis' energy examples.
    let fastest = task(
        Objective::minimum_time(),
        Duration::Free {
            initial: 1.0,
            lower: 0.05,
            upper: 5.0,
        },
    );
    let r = fastest.solver(Settings::default()).unwrap().solve(&fastest);
    assert_eq!(r.status, SolveStatus::Solved);
    let t_end = 1.5 * fastest.duration(&r.w);
    let mut results = Vec::new();
    for objective in [
        Objective::minimum_torque_squared(4),
        Objective::minimum_energy(),
    ] {
        let p = task(objective, Duration::Fixed(t_end));
        let mut solver = p.solver(Settings::default()).unwrap();
        let r = solver.solve(&p);
        assert_eq!(r.status, SolveStatus::Solved);
        results.push(torque_squared_simpson(&p.trajectory(&r.w).unwrap()));
    }
    // The plan optimizing ∫τᵀτ dt must be at least as good on it (and here clearly better).
    assert!(results[0] < 0.99 * results[1], "{results:?}");
}

#[test]
fn bad_cost_terms_are_rejected_with_the_value() {
    let with = |c: CostTerm, nodes: usize| {
        SplineProblem::new(SplineSpec {
            objective: Objective {
                integral: vec![c],
                quadrature_nodes: nodes,
                ..Objective::default()
            },
            parameters: vec![0.0],
            ..SplineSpec::new(scara())
        })
    };
    let e = with(
        CostTerm::new(PointTerm::JointTorque, vec![1.0, -2.0, 1.0, 1.0]),
        3,
    )
    .unwrap_err();
    assert!(
        matches!(e, OcpError::InvalidValue { index: 1, value, .. } if value == -2.0),
        "{e}"
    );
    let e = with(CostTerm::new(PointTerm::JointTorque, vec![1.0; 3]), 3).unwrap_err();
    assert!(e.to_string().contains("cost weights"), "{e}");
    let e = with(CostTerm::new(PointTerm::JointTorque, vec![1.0; 4]), 0).unwrap_err();
    assert!(
        matches!(
            e,
            OcpError::InvalidSetting {
                name: "quadrature_nodes",
                ..
            }
        ),
        "{e}"
    );
    let e = with(
        CostTerm::new(
            PointTerm::TipPosition {
                axis: 0,
                parameter: Some(0),
                velocity: 0.0,
            },
            vec![1.0],
        ),
        3,
    )
    .unwrap_err();
    assert!(e.to_string().contains("parameter"), "{e}");
    let e = with(
        CostTerm::new(PointTerm::JointPosition, vec![1.0; 4]).with_target(vec![f64::NAN; 4]),
        3,
    )
    .unwrap_err();
    assert!(e.to_string().contains("cost target"), "{e}");
}
