//! The verifier's promise, checked on a grid 100× finer than its own: a plan it reports
//! admissible keeps every limit within the tolerance between its 1000 instants too. Motor
//! torques of a cubic B-spline plan have corners at the knots (q̈ is piecewise linear), where
//! their maxima sit; a uniform grid misses them (the refined SCARA4 minimum-energy plan was
//! over its motor-torque limit by 3.1e-3 at the first interior knot, t = T/17).

use bahn_ocp::scara4::{self, Variant};
use bahn_ocp::{RefineSettings, VerifySettings, refine_admissible, verify};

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
            "Δx {dx} {variant:?}: admissible on the verifier's instants, not on 100 000: {:?}",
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
            "Δx {dx} {variant:?}: motor torque over its limit by {worst_torque:e}"
        );
        // the verifier's own figure is the fine grid's, to the search precision
        let (own, finer) = (plan.report.worst().unwrap(), fine.worst().unwrap());
        assert!(
            (own.worst - finer.worst).abs() <= 1e-7,
            "Δx {dx} {variant:?}: worst {} ({}) against {} ({}) on the fine grid",
            own.worst,
            own.kind,
            finer.worst,
            finer.kind
        );
    }
}
