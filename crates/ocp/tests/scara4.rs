//! The SCARA4 conveyor benchmark against the independent CasADi + Ipopt implementation of the
//! same specification (`benches/peers/casadi_scara4.py`, reference JSON in
//! `benches/peers/reference/scara4_casadi.json`).

use bahn_dynamics::DynamicModel;
use bahn_nlp::{Problem, Settings, SolveStatus};
use bahn_ocp::scara4::{self, Variant};

fn model() -> DynamicModel {
    scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots")).unwrap()
}

fn reference() -> serde_json::Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../benches/peers/reference/scara4_casadi.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn case<'a>(r: &'a serde_json::Value, dx: f64, variant: &str) -> &'a serde_json::Value {
    r["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| (c["dx"].as_f64().unwrap() - dx).abs() < 1e-9 && c["variant"] == variant)
        .unwrap()
}

#[test]
fn derivatives_match_finite_differences() {
    let p = scara4::problem(model(), 0.8, Variant::Torque).unwrap();
    let mut w = vec![0.0; p.num_variables()];
    p.initial_point(&mut w);
    // Move away from the symmetric guess so that no derivative vanishes by accident.
    for (k, x) in w.iter_mut().enumerate() {
        *x += 0.01 * ((k as f64) * 0.7).sin();
    }
    let lambda: Vec<f64> = (0..p.num_constraints())
        .map(|k| ((k as f64) * 0.37).cos())
        .collect();
    // Tolerance 1e-4 relative: central differences with step 1e-6 meet the steep smooth
    // Coulomb sign tanh(q̇/0.01) near rest (third derivatives ~1e6); typical errors are 1e-8.
    let opts = bahn_nlp::check::CheckOptions {
        lambda: Some(lambda),
        tol: 1e-4,
        ..Default::default()
    };
    let report = bahn_nlp::check::check_derivatives(&p, &w, &[0.8, -0.25], &opts).unwrap();
    assert!(report.compared > 5000, "{report:?}");
    assert!(report.passed(), "{report:?}");
}

#[test]
fn initial_guess_matches_the_reference() {
    let r = reference();
    let c = case(&r, 0.8, "torque");
    let p = scara4::problem(model(), 0.8, Variant::Torque).unwrap();
    let mut w = vec![0.0; p.num_variables()];
    p.initial_point(&mut w);
    let qf: Vec<f64> = c["q_f_guess"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let ctrl = p.control_points(&w).unwrap();
    for i in 0..4 {
        assert!(
            (ctrl[19 * 4 + i] - qf[i]).abs() < 1e-7,
            "joint {i}: {} vs {}",
            ctrl[76 + i],
            qf[i]
        );
    }
}

#[test]
fn minimum_time_torque_matches_casadi_at_dx_080() {
    let r = reference();
    let c = case(&r, 0.8, "torque");
    let p = scara4::problem(model(), 0.8, Variant::Torque).unwrap();
    let mut solver = p.solver(Settings::default()).unwrap();
    let res = solver.solve(&p);
    assert_eq!(res.status, SolveStatus::Solved);
    let t_ref = c["T"].as_f64().unwrap();
    println!(
        "T = {} (CasADi {t_ref}), {} iterations (CasADi {})",
        res.objective, res.iterations, c["iterations"]
    );
    assert!(
        (res.objective - t_ref).abs() < 1e-6 * t_ref,
        "T = {} vs {t_ref}",
        res.objective
    );

    // The verifier's motor-torque figure against an independent evaluation along the
    // trajectory and against CasADi's figure for the same optimum (torques exceed the limit
    // between check points).
    let report = bahn_ocp::verify(&p, &res.w, &Default::default()).unwrap();
    assert!(!report.admissible);
    let v = report
        .violations
        .iter()
        .find(|v| v.kind.contains("MotorTorque"))
        .unwrap();
    let traj = p.trajectory(&res.w).unwrap();
    let limits: Vec<f64> = p
        .spec()
        .model
        .drives()
        .iter()
        .map(|d| d.max_motor_torque)
        .collect();
    let worst_on = |taus: &mut dyn Iterator<Item = f64>| {
        let mut worst = f64::NEG_INFINITY;
        for tau in taus {
            let t = (traj.duration() * tau).min(traj.duration());
            let m = traj.motor_torques(t).unwrap();
            for i in 0..4 {
                worst = worst.max(m[i].abs() / limits[i] - 1.0);
            }
        }
        worst
    };
    // CasADi's figure is taken on 1000 uniform instants; the verifier also checks the knots
    // and locates the maxima between its instants, so it sees at least as much, and what a
    // 100 000-point grid with the knots sees
    let worst = worst_on(&mut (0..1000).map(|k| k as f64 / 999.0));
    let knots = p.knots().breakpoints();
    let fine = worst_on(
        &mut (0..100_000)
            .map(|k| k as f64 / 99_999.0)
            .chain(knots.iter().copied()),
    );
    assert!(v.worst >= worst - 1e-12, "{} vs {worst}", v.worst);
    assert!(
        (v.worst - fine).abs() < 1e-7,
        "{} vs {fine} on the fine grid",
        v.worst
    );
    let casadi = c["max_violation"]["mmot"].as_f64().unwrap();
    assert!((worst - casadi).abs() < 1e-4, "{worst} vs CasADi {casadi}");
    assert!(worst > 1e-3); // the gap the refinement closes
}

#[test]
fn refinement_makes_the_energy_plan_admissible() {
    let r = reference();
    let c = case(&r, 0.8, "energy");
    let t = c["T"].as_f64().unwrap();
    let p = scara4::problem(model(), 0.8, Variant::Energy { duration: t }).unwrap();
    let plan = bahn_ocp::solve_admissible(p.spec().clone(), None, &Default::default()).unwrap();
    assert!(plan.is_admissible(), "{:?}", plan.report.worst());
    assert!(plan.rounds >= 1 && plan.problem.check_points().len() > 50);
    // Admissibility costs a little energy, not much.
    let je = c["J_E"].as_f64().unwrap();
    assert!(plan.result.objective >= je - 1e-6 && plan.result.objective < 1.01 * je);
    // Refinement off: the same verifier reports the violation instead of hiding it.
    let off = bahn_ocp::RefineSettings {
        refine: false,
        ..Default::default()
    };
    let raw = bahn_ocp::solve_admissible(p.spec().clone(), None, &off).unwrap();
    assert!(!raw.is_admissible() && raw.report.worst().unwrap().worst > 1e-2);
}

#[test]
fn refine_admissible_continues_from_the_solved_plan() {
    let r = reference();
    let t = case(&r, 0.8, "energy")["T"].as_f64().unwrap();
    let p = scara4::problem(model(), 0.8, Variant::Energy { duration: t }).unwrap();
    let solved = p.solver(Settings::default()).unwrap().solve(&p);
    assert_eq!(solved.status, SolveStatus::Solved);
    let raw = bahn_ocp::verify(&p, &solved.w, &Default::default()).unwrap();
    let (nch, raw_iterations) = (p.check_points().len(), solved.iterations);
    let settings = bahn_ocp::RefineSettings::default();
    let plan = bahn_ocp::refine_admissible(p, solved, &settings).unwrap();
    assert!(plan.is_admissible(), "{:?}", plan.report.worst());
    // The history accounts for every round, check point and iteration.
    let h = &plan.history;
    assert!(!h.is_empty() && h.len() == plan.rounds);
    assert_eq!(h[0].worst, raw.worst().unwrap().clone()); // the first round starts from the raw plan
    assert!(
        h.iter()
            .all(|r| r.worst.worst > settings.verify.tolerance && !r.cold_retry)
    );
    let added: usize = h.iter().map(|r| added_check_points(&r.change)).sum();
    assert_eq!(plan.problem.check_points().len(), nch + added);
    let its: usize = h.iter().map(|r| r.iterations).sum();
    assert_eq!(plan.total_iterations, raw_iterations + its);
    assert_eq!(h.last().unwrap().objective, plan.result.objective);
    // An admissible plan is returned as it is: nothing is solved again.
    let again_iterations = plan.result.iterations;
    let again = bahn_ocp::refine_admissible(plan.problem, plan.result, &settings).unwrap();
    assert!(again.is_admissible() && again.history.is_empty());
    assert_eq!(again.total_iterations, again_iterations);
    // Bad settings are an error naming the field.
    let bad = bahn_ocp::RefineSettings {
        warm_mu: 0.0,
        ..Default::default()
    };
    let e = bahn_ocp::refine_admissible(again.problem, again.result, &bad).unwrap_err();
    assert!(e.to_string().contains("warm_mu"), "{e}");
}

#[test]
fn a_failed_refinement_round_keeps_the_solved_plan() {
    let r = reference();
    let t = case(&r, 0.8, "energy")["T"].as_f64().unwrap();
    let p = scara4::problem(model(), 0.8, Variant::Energy { duration: t }).unwrap();
    let solved = p.solver(Settings::default()).unwrap().solve(&p);
    let (w, j, nch) = (solved.w.clone(), solved.objective, p.check_points().len());
    // one iteration per re-solve cannot converge
    let settings = bahn_ocp::RefineSettings {
        solver: Settings {
            max_iter: 1,
            ..Default::default()
        },
        ..Default::default()
    };
    let plan = bahn_ocp::refine_admissible(p, solved, &settings).unwrap();
    assert!(!plan.is_admissible());
    assert_eq!(plan.rounds, 1);
    let failed = &plan.history[0];
    assert_ne!(failed.status, SolveStatus::Solved);
    assert!(failed.cold_retry && added_check_points(&failed.change) > 0);
    // the returned plan is the solved one, with its problem
    assert_eq!(plan.result.status, SolveStatus::Solved);
    assert_eq!((plan.result.w.clone(), plan.result.objective), (w, j));
    assert_eq!(plan.problem.check_points().len(), nch);
    // a result of another problem (more check points, more rows) is refused, not indexed
    let mut spec = plan.problem.spec().clone();
    spec.extra_check_points.extend([0.1, 0.2]);
    let other = bahn_ocp::SplineProblem::new(spec).unwrap();
    let e = bahn_ocp::refine_admissible(other, plan.result, &Default::default()).unwrap_err();
    assert!(
        matches!(
            e,
            bahn_ocp::OcpError::DimensionMismatch {
                what: "result.lambda",
                ..
            }
        ),
        "{e}"
    );
}

/// `Jᵀ v` formed from the Jacobian's entries.
fn jacobian_transpose_from_entries(
    p: &impl Problem,
    w: &[f64],
    params: &[f64],
    v: &[f64],
) -> Vec<f64> {
    let s = p.jacobian_structure();
    let mut vals = vec![0.0; s.len()];
    p.jacobian_values(w, params, &mut vals);
    let mut out = vec![0.0; p.num_variables()];
    for (&(r, c), &x) in s.iter().zip(&vals) {
        out[c] += x * v[r];
    }
    out
}

#[test]
fn jacobian_transpose_product_equals_the_jacobian_entries() {
    // Torque and motor-torque rows (adjoint path), tip positions with the conveyor parameter,
    // terminal tip velocities (dual path), box rows, free T; and the UR5e with torque limits.
    let ur5e = {
        let robots = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots");
        let m =
            DynamicModel::from_urdf_file(format!("{robots}/ur5e.urdf"), "world", "tool0").unwrap();
        bahn_ocp::SplineProblem::new(bahn_ocp::ur5e::spec(m, 20, true).unwrap()).unwrap()
    };
    let cases = [
        scara4::problem(model(), 0.8, Variant::Torque).unwrap(),
        scara4::problem(model(), 0.8, Variant::Energy { duration: 0.5 }).unwrap(),
        ur5e,
    ];
    for p in &cases {
        let params = p.spec().parameters.clone();
        let mut w = vec![0.0; p.num_variables()];
        p.initial_point(&mut w);
        for (k, x) in w.iter_mut().enumerate() {
            *x += 0.01 * ((k as f64) * 0.7).sin();
        }
        let v: Vec<f64> = (0..p.num_constraints())
            .map(|k| ((k as f64) * 0.37).cos())
            .collect();
        let reference = jacobian_transpose_from_entries(p, &w, &params, &v);
        let mut out = vec![f64::NAN; p.num_variables()];
        assert!(p.jacobian_transpose_product(&w, &params, &v, &mut out));
        let scale = reference.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
        for (k, (a, b)) in out.iter().zip(&reference).enumerate() {
            assert!(
                (a - b).abs() <= 1e-12 * scale,
                "variable {k}: {a} vs {b} (scale {scale})"
            );
        }
    }
}

/// Check points a spline refinement round added.
fn added_check_points(change: &bahn_ocp::Refinement) -> usize {
    match *change {
        bahn_ocp::Refinement::CheckPoints { from, to } => to - from,
        other => panic!("a spline round adds check points, not {other:?}"),
    }
}
