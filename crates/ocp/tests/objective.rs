//! Integral (Lagrange) and terminal (Mayer) cost terms of the B-spline transcription: exact
//! derivatives against central differences, the quadrature against an independent fine
//! Simpson rule on the sampled trajectory, a closed-form optimum, and bad input.

use bahn_dynamics::DynamicModel;
use bahn_nlp::dual::num_dual::DualNum;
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

/// `∫₀ᵀ g(τ(t)) dt` of a trajectory's joint torques by composite Simpson on 20 000 intervals.
fn torque_integral_simpson(traj: &Trajectory, g: impl Fn(&[f64]) -> f64) -> f64 {
    let (k, t_end) = (20_000, traj.duration());
    let h = t_end / k as f64;
    let f = |t: f64| g(&traj.joint_torques(t).unwrap());
    let mut s = f(0.0) + f(t_end);
    for j in 1..k {
        s += if j % 2 == 1 { 4.0 } else { 2.0 } * f(j as f64 * h);
    }
    s * h / 3.0
}

/// `∫₀ᵀ Σ τ_i² dt` of a trajectory (fine Simpson rule).
fn torque_squared_simpson(traj: &Trajectory) -> f64 {
    torque_integral_simpson(traj, |tau| tau.iter().map(|x| x * x).sum())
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
        ..Objective::default()
    }
}

/// The task with a free end (so that the Mayer terms are not constant) and a free `T`.
fn free_task(objective: Objective) -> SplineProblem {
    let base = task(
        objective,
        Duration::Free {
            initial: 0.6,
            lower: 0.1,
            upper: 5.0,
        },
    );
    SplineProblem::new(SplineSpec {
        end: Boundary::Free,
        ..base.spec().clone()
    })
    .unwrap()
}

/// The initial point of `p`, perturbed so that no term is at a special value.
fn perturbed_start(p: &SplineProblem) -> Vec<f64> {
    let mut w = vec![0.0; p.num_variables()];
    p.initial_point(&mut w);
    for (k, x) in w.iter_mut().enumerate() {
        *x += 0.05 * ((k as f64) * 0.61).sin();
    }
    w
}

/// Gradient, Jacobian and Hessian of `p` at `w` against central differences, with and
/// without constraint multipliers.
fn assert_derivatives_match_finite_differences(p: &SplineProblem, w: &[f64]) {
    for (sigma, lambda) in [(1.0, 0.0), (0.7, 0.3)] {
        let opts = bahn_nlp::check::CheckOptions {
            lambda: Some(vec![lambda; p.num_constraints()]),
            sigma,
            tol: 1e-5,
            ..Default::default()
        };
        let report = bahn_nlp::check::check_derivatives(p, w, &[], &opts).unwrap();
        assert!(report.compared > 3000, "{report:?}");
        assert!(report.passed(), "σ = {sigma}: {report:?}");
    }
}

#[test]
fn cost_term_derivatives_match_finite_differences() {
    // path constraints as well
    let p = free_task(mixed_objective());
    assert_derivatives_match_finite_differences(&p, &perturbed_start(&p));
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
    let t_end = 1.5 * fastest.duration(&r.w).unwrap();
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

/// `Σ w (y − target)²` written as a user cost: must reproduce the built-in least squares.
#[derive(Debug)]
struct WeightedSquares {
    weights: Vec<f64>,
    target: Vec<f64>,
}

impl CostFunction for WeightedSquares {
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T {
        y.iter()
            .zip(self.weights.iter().zip(&self.target))
            .fold(T::zero(), |s, (&v, (&w, &t))| s + (v - t) * (v - t) * w)
    }
}

/// A non-quadratic cost: `Σ a_o log cosh(y_o)` plus a coupling `b y₀² y₁`.
#[derive(Debug)]
struct LogCoshCoupled {
    scale: Vec<f64>,
    coupling: f64,
}

impl CostFunction for LogCoshCoupled {
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T {
        let s = y
            .iter()
            .zip(&self.scale)
            .fold(T::zero(), |s, (&v, &a)| s + v.cosh().ln() * a);
        s + y[0] * y[0] * y[1] * self.coupling
    }
}

/// The custom form of a list of least-squares cost terms (stacked outputs of their terms).
fn as_custom(list: &[CostTerm]) -> CustomCost {
    CustomCost::new(
        list.iter().map(|c| c.term.clone()).collect(),
        WeightedSquares {
            weights: list.iter().flat_map(|c| c.weights.clone()).collect(),
            target: list.iter().flat_map(|c| c.target.clone()).collect(),
        },
    )
}

/// The dense lower Hessian of `p` at `w` (duplicates summed).
fn dense_hessian(p: &SplineProblem, w: &[f64], sigma: f64, lambda: &[f64]) -> Vec<f64> {
    let n = p.num_variables();
    let s = p.hessian_structure();
    let mut v = vec![0.0; s.len()];
    p.hessian_values(w, &[], sigma, lambda, &mut v);
    let mut h = vec![0.0; n * n];
    for (&(r, c), &x) in s.iter().zip(&v) {
        let (r, c) = if r >= c { (r, c) } else { (c, r) };
        h[r * n + c] += x;
    }
    h
}

#[test]
fn custom_least_squares_reproduce_the_built_in_cost_terms() {
    let builtin = mixed_objective();
    let custom = Objective {
        integral: Vec::new(),
        terminal: Vec::new(),
        custom_integral: vec![as_custom(&builtin.integral)],
        custom_terminal: vec![as_custom(&builtin.terminal)],
        ..builtin.clone()
    };
    let (a, b) = (free_task(builtin), free_task(custom));
    assert_eq!(a.num_variables(), b.num_variables());
    let w = perturbed_start(&a);
    let (fa, fb) = (a.objective(&w, &[]), b.objective(&w, &[]));
    assert!(fa > 1e-3 && (fa - fb).abs() <= 1e-12 * fa, "{fa} vs {fb}");
    let n = a.num_variables();
    let (mut ga, mut gb) = (vec![0.0; n], vec![0.0; n]);
    a.gradient(&w, &[], &mut ga);
    b.gradient(&w, &[], &mut gb);
    let gmax = ga.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for k in 0..n {
        assert!(
            (ga[k] - gb[k]).abs() <= 1e-11 * gmax,
            "∂/∂w{k}: {} vs {}",
            ga[k],
            gb[k]
        );
    }
    let lambda = vec![0.3; a.num_constraints()];
    let (ha, hb) = (
        dense_hessian(&a, &w, 0.7, &lambda),
        dense_hessian(&b, &w, 0.7, &lambda),
    );
    let hmax = ha.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for k in 0..n * n {
        assert!(
            (ha[k] - hb[k]).abs() <= 1e-10 * hmax,
            "entry {k}: {} vs {}",
            ha[k],
            hb[k]
        );
    }
}

/// Custom Lagrange and Mayer terms next to built-in ones.
fn non_quadratic_objective() -> Objective {
    Objective {
        time: 0.2,
        integral: vec![CostTerm::new(PointTerm::JointVelocity, vec![0.1; 4])],
        terminal: vec![CostTerm::new(PointTerm::JointPosition, vec![0.5; 4])],
        custom_integral: vec![CustomCost::new(
            vec![PointTerm::JointTorque],
            LogCoshCoupled {
                scale: vec![0.5, 1.0, 2.0, 0.3],
                coupling: 0.1,
            },
        )],
        custom_terminal: vec![CustomCost::new(
            vec![
                PointTerm::TipPosition {
                    axis: 0,
                    parameter: None,
                    velocity: 0.0,
                },
                PointTerm::JointVelocity,
            ],
            LogCoshCoupled {
                scale: vec![3.0, 0.2, 0.2, 0.2, 0.2],
                coupling: -0.5,
            },
        )],
        ..Objective::default()
    }
}

#[test]
fn custom_cost_derivatives_match_finite_differences() {
    let p = free_task(non_quadratic_objective());
    assert_derivatives_match_finite_differences(&p, &perturbed_start(&p));
}

/// A solve with a user-written Lagrange term `∫ Σ log cosh(τ_i) dt`: it converges, and its
/// objective equals an independent fine Simpson rule of the integrand on the trajectory, and
/// its plan is no worse on that cost than the `∫τᵀτ` plan.
#[test]
fn custom_integral_solve_matches_a_fine_simpson_rule() {
    let scale = vec![1.0, 2.0, 4.0, 8.0];
    let objective = Objective {
        custom_integral: vec![CustomCost::new(
            vec![PointTerm::JointTorque],
            LogCoshCoupled {
                scale: scale.clone(),
                coupling: 0.0,
            },
        )],
        // 6 nodes per span: with the default 3 the quadrature of this optimum is 2.6e-5 off
        // the fine Simpson rule (a torque is not a polynomial in time)
        quadrature_nodes: 6,
        ..Objective::default()
    };
    let p = task_with(scara_viscous_only(), objective, Duration::Fixed(0.9));
    let mut solver = p.solver(Settings::default()).unwrap();
    let r = solver.solve(&p);
    assert_eq!(r.status, SolveStatus::Solved);
    let traj = p.trajectory(&r.w).unwrap();
    let reference = torque_integral_simpson(&traj, |tau| {
        tau.iter().zip(&scale).map(|(x, a)| a * x.cosh().ln()).sum()
    });
    assert!(reference > 1e-3, "{reference}");
    assert!(
        (r.objective - reference).abs() < 1e-6 * reference,
        "{} vs {reference}",
        r.objective
    );
    // the optimum of the custom cost is no worse on it than the ∫τᵀτ plan
    let q = task_with(
        scara_viscous_only(),
        Objective::minimum_torque_squared(4),
        Duration::Fixed(0.9),
    );
    let rq = q.solver(Settings::default()).unwrap().solve(&q);
    assert_eq!(rq.status, SolveStatus::Solved);
    assert!(
        r.objective <= p.objective(&rq.w, &[]) + 1e-9,
        "{} vs {}",
        r.objective,
        p.objective(&rq.w, &[])
    );
}

#[test]
fn bad_custom_costs_are_rejected() {
    let with = |c: CustomCost| {
        SplineProblem::new(SplineSpec {
            objective: Objective {
                custom_terminal: vec![c],
                ..Objective::default()
            },
            parameters: vec![0.0],
            ..SplineSpec::new(scara())
        })
    };
    let sq = || WeightedSquares {
        weights: vec![1.0],
        target: vec![0.0],
    };
    let e = with(CustomCost::new(
        vec![PointTerm::TipPosition {
            axis: 0,
            parameter: Some(0),
            velocity: 0.0,
        }],
        sq(),
    ))
    .unwrap_err();
    assert!(
        matches!(e, OcpError::InvalidSetting { name, .. } if name.contains("custom cost term parameter")),
        "{e}"
    );
    let e = with(CustomCost::new(vec![], sq())).unwrap_err();
    assert!(
        matches!(e, OcpError::InvalidSetting { value, .. } if value == 0.0),
        "{e}"
    );
    // 8 × 4 torques = MAX_COST_INPUTS inputs are accepted, 9 × 4 are not
    assert!(with(CustomCost::new(vec![PointTerm::JointTorque; 8], sq())).is_ok());
    let e = with(CustomCost::new(vec![PointTerm::JointTorque; 9], sq())).unwrap_err();
    assert!(
        matches!(e, OcpError::InvalidSetting { value, .. } if value == 36.0),
        "{e}"
    );
}
