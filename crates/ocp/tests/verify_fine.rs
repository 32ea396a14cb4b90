//! The verifier's promise, checked on a grid 100× finer than its own: a plan it reports
//! admissible keeps every limit within the tolerance between its 1000 instants too. Motor
//! torques of a cubic B-spline plan have corners at the knots (q̈ is piecewise linear), where
//! their maxima sit; a uniform grid misses them (the refined SCARA4 minimum-energy plan was
//! over its motor-torque limit by 3.1e-3 at the first interior knot, t = T/17).

use bahn_ocp::scara4::{self, Variant};
use bahn_ocp::{AdmissiblePlan, RefineSettings, VerifySettings, refine_admissible, verify};

#[test]
fn admissible_scara4_plans_hold_on_a_hundredfold_finer_grid() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots");
    let model = scara4::model(dir).unwrap();
    for (dx, variant) in [
        (0.8, Variant::Energy { duration: 0.5 }),
        (0.8, Variant::Torque),
        (0.7, Variant::Energy { duration: 0.5 }),
    ] {
        let problem = scara4::problem(model.clone(), dx, variant).unwrap();
        let result = problem.solver(Default::default()).unwrap().solve(&problem);
        let plan = refine_admissible(problem, result, &RefineSettings::default()).unwrap();
        assert!(
            plan.is_admissible(),
            "Δx {dx} {variant:?}: {:?}",
            plan.report.worst()
        );
        fine_check(&plan, &model, &format!("Δx {dx} {variant:?}"));
    }
}

/// The refined `plan` holds on 100 000 uniform instants (the verifier's own search there),
/// and, independently of the verifier, its motor torques on 100 000 instants and every knot.
fn fine_check(plan: &AdmissiblePlan, model: &bahn_dynamics::DynamicModel, label: &str) {
    let fine = verify(
        &plan.problem,
        &plan.result.w,
        &VerifySettings {
            grid_points: 100_000,
            tolerance: 1e-6,
        },
    )
    .unwrap();
    assert!(
        fine.admissible,
        "{label}: admissible on the verifier's instants, not on 100 000: {:?}",
        fine.worst()
    );
    // independently of the verifier: the trajectory's motor torques on 100 000 uniform
    // instants and at every knot, against the drives' limits
    let traj = plan.problem.trajectory(&plan.result.w).unwrap();
    let t_dur = traj.duration();
    let limits: Vec<f64> = model.drives().iter().map(|d| d.max_motor_torque).collect();
    let knots = plan.problem.knots().breakpoints();
    let mut worst_torque = f64::NEG_INFINITY;
    for tau in (0..100_000)
        .map(|k| k as f64 / 99_999.0)
        .chain(knots.iter().copied())
    {
        for (tm, l) in traj.motor_torques(tau * t_dur).unwrap().iter().zip(&limits) {
            worst_torque = worst_torque.max(tm.abs() / l - 1.0);
        }
    }
    assert!(
        worst_torque <= 1e-6,
        "{label}: motor torque over its limit by {worst_torque:e}"
    );
    // the verifier's own figure is the fine grid's, to the search precision
    let (own, finer) = (plan.report.worst().unwrap(), fine.worst().unwrap());
    assert!(
        (own.worst - finer.worst).abs() <= 1e-7,
        "{label}: worst {} ({}) against {} ({}) on the fine grid",
        own.worst,
        own.kind,
        finer.worst,
        finer.kind
    );
}

/// The minimum-time plan with motor-torque limits at Δx = 0.75 m stalled: joint 3's torque
/// has one sharp peak near τ = 0.93 (curvature ≈ 4.9e3 relative per τ²), saturated, and each
/// re-solve slid it into the widest gap between its check points, 1e-5 … 3e-4 over the limit
/// through all 12 rounds. With check points as dense as the peak's curvature asks and the
/// bounds backed off by 1e-5 it verifies in 3 rounds.
#[test]
fn stalled_scara4_minimum_time_plan_refines_to_admissible_within_the_default_rounds() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots");
    let model = scara4::model(dir).unwrap();
    let problem = scara4::problem(model.clone(), 0.75, Variant::Torque).unwrap();
    let result = problem.solver(Default::default()).unwrap().solve(&problem);
    let raw = result.objective;
    let settings = RefineSettings::default();
    let plan = refine_admissible(problem, result, &settings).unwrap();
    assert!(
        plan.is_admissible() && plan.rounds <= settings.max_rounds,
        "{} rounds, {:?}: {:?}",
        plan.rounds,
        plan.stop,
        plan.report.worst()
    );
    assert_eq!(plan.problem.spec().path_back_off, settings.back_off);
    // closing the 1 % overshoot costs a few 1e-4 of T, the back-off about 1e-5 more
    assert!(plan.result.objective >= raw && plan.result.objective <= raw * (1.0 + 1e-3));
    fine_check(&plan, &model, "Δx 0.75 Torque");
}
