//! Re-planning from an admissible plan: the nominal SCARA4 minimum-energy plan (Δx = 0.80 m,
//! T = 0.5 s) refined until it verifies (its check points clustered around the motor-torque
//! peaks), then iterative+ at offsets Δx ∈ [0.70, 0.90] m. Rows of neighbouring check points
//! enter the active set together there; taken in at once they pinned the first step (1.1
//! rad) and iterative+ failed at 9 of these 10 offsets (now at none) (see
//! `SensitivitySettings::licq_tol`). And `bahn_nlp::Solver::new` solves a problem at its
//! specified parameters (`Problem::nominal_parameters`), not at zeros.

use bahn_nlp::sensitivity::{Sensitivity, SensitivitySettings};
use bahn_nlp::{Problem, Settings, SolveStatus, Solver};
use bahn_ocp::scara4::{self, Variant};
use bahn_ocp::{RefineSettings, VerifySettings, refine_admissible, verify};

fn robots() -> &'static str {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots")
}

/// The nominal SCARA4 minimum-energy plan (Δx = 0.80 m, T = 0.5 s) refined until it verifies,
/// its parameters and the sensitivities at it.
fn refined_nominal() -> (bahn_ocp::SplineProblem, Vec<f64>, Sensitivity) {
    let model = scara4::model(robots()).unwrap();
    let nominal = scara4::problem(model, 0.80, Variant::Energy { duration: 0.5 }).unwrap();
    let result = nominal.solver(Settings::default()).unwrap().solve(&nominal);
    let plan = refine_admissible(nominal, result, &RefineSettings::default()).unwrap();
    assert!(plan.is_admissible() && plan.rounds >= 1);
    let p_nom = plan.problem.spec().parameters.clone();
    let sens = Sensitivity::new(
        &plan.problem,
        &p_nom,
        &plan.result,
        SensitivitySettings::default(),
    )
    .unwrap();
    (plan.problem, p_nom, sens)
}

#[test]
fn iterative_plus_replans_the_refined_minimum_energy_plan() {
    let (mut problem, p_nom, mut sens) = refined_nominal();
    let mut a = sens.new_approximation();
    let mut exact_solver = problem.solver(Settings::default()).unwrap();
    let mut log = Vec::new();
    let mut ok = 0;
    for k in [-5, -4, -3, -2, -1, 1, 2, 3, 4, 5] {
        let dx = 0.80 + 0.02 * f64::from(k);
        let p = [dx, p_nom[1]];
        sens.iterative_plus(&problem, &p, &mut a).unwrap();
        exact_solver.set_parameters(&p).unwrap();
        let exact = exact_solver.solve(&problem);
        assert_eq!(exact.status, SolveStatus::Solved, "Δx {dx}");
        let j = problem.objective(&a.w, &p);
        log.push(format!(
            "Δx {dx:.2}: {:?}, {} iterations, {} changes, {} deferred/removed, {} factorizations, J {j:.9} vs {:.9}",
            a.status, a.iterations, a.active_set_changes, a.licq_removed, a.factorizations, exact.objective
        ));
        if !a.is_success() {
            // an honest failure (the re-planning entry point then solves warm)
            assert!(
                !a.admissible || a.status != bahn_nlp::sensitivity::ApproximationStatus::Converged
            );
            continue;
        }
        ok += 1;
        assert!(a.admissible, "{}", log.join("\n"));
        assert!(
            (j - exact.objective).abs() <= 1e-7 * exact.objective,
            "{}",
            log.join("\n")
        );
        // the re-planned trajectory at the new offset meets its terminal conditions
        // (the fine-grid limits between check points may need a refinement round)
        problem.set_parameters(&p).unwrap();
        let report = verify(&problem, &a.w, &VerifySettings::default()).unwrap();
        for v in report
            .violations
            .iter()
            .filter(|v| v.kind.starts_with("terminal"))
        {
            assert!(v.worst <= 1e-6, "Δx {dx}: {v:?}");
        }
        problem.set_parameters(&p_nom).unwrap();
    }
    println!("{}", log.join("\n"));
    // measured: 10 of 10 since refactorizations screen the rows they add for near
    // dependence (8 of 10 before, Δx 0.74 and 0.90 ending FactorizationLimit; before the
    // deferral of nearly dependent rows 1 of 10)
    assert!(ok >= 10, "{ok} of 10:\n{}", log.join("\n"));
}

#[test]
fn a_solver_built_for_a_spline_problem_starts_at_its_parameters() {
    let model = scara4::model(robots()).unwrap();
    let problem = scara4::problem(model, 0.80, Variant::Torque).unwrap();
    let direct = Solver::new(&problem, Settings::default())
        .unwrap()
        .solve(&problem);
    let through = problem.solver(Settings::default()).unwrap().solve(&problem);
    assert_eq!(direct.status, SolveStatus::Solved);
    assert_eq!(direct.objective, through.objective);
    assert!(
        (direct.objective - 0.286385114).abs() < 1e-8,
        "{}",
        direct.objective
    );
}

/// A re-plan that exceeds its limits between the check points is refined from the re-plan
/// itself (`Approximation::to_solve_result`): new check points, re-solved warm from its
/// multipliers. That ends at the plan of the refinement from a solve started at the re-plan's
/// point (`solve_admissible(spec, Some(&w))`, the route before), with fewer interior-point
/// iterations (measured at Δx = 0.88 m: 40 → 15 ms in the `scara4_replan` example).
#[test]
fn a_replan_over_its_limits_is_refined_from_itself() {
    let settings = RefineSettings::default();
    let (mut problem, p_nom, mut sens) = refined_nominal();
    let mut a = sens.new_approximation();
    let p = [0.88, p_nom[1]];
    sens.iterative_plus(&problem, &p, &mut a).unwrap();
    assert!(a.is_success(), "{:?}", a.status);
    problem.set_parameters(&p).unwrap();
    let report = verify(&problem, &a.w, &VerifySettings::default()).unwrap();
    // the case this test is about: admissible at the check points, not between them
    assert!(!report.admissible, "{:?}", report.worst());
    let start = a
        .to_solve_result(&problem, &p)
        .expect("a converged re-plan");
    let rebuilt = bahn_ocp::SplineProblem::new(problem.spec().clone()).unwrap();
    let from_replan = refine_admissible(rebuilt, start, &settings).unwrap();
    let from_point =
        bahn_ocp::solve_admissible(problem.spec().clone(), Some(&a.w), &settings).unwrap();
    assert!(from_replan.is_admissible() && from_point.is_admissible());
    let (j1, j2) = (from_replan.result.objective, from_point.result.objective);
    assert!((j1 - j2).abs() <= 1e-7 * j2, "{j1} vs {j2}");
    // interior-point iterations: the refinement rounds only, against a solve plus rounds
    // (measured: 6 in one round, against 29 in a solve and one round)
    let resolved: usize = from_replan.history.iter().map(|r| r.iterations).sum();
    assert!(
        resolved < from_point.total_iterations,
        "{resolved} vs {}",
        from_point.total_iterations
    );
}
