//! Re-planning the SCARA4 conveyor pick with parametric sensitivities (thesis Section 2.1.3,
//! applied as in its Table 4.3): the object's position Δx on the belt moves from its nominal
//! 0.80 m, and iterative+ (Algorithm 2) starts from the nominal plan instead of a new solve.
//! Its answer must be admissible and equal the optimum of a fresh solve at the perturbed Δx,
//! or be reported as a failure; the re-planning entry point then falls back to a warm exact
//! solve.

use bahn_dynamics::DynamicModel;
use bahn_nlp::sensitivity::{
    ApproximationStatus, DEFAULT_ORDER, Method, Sensitivity, SensitivityError, SensitivitySettings,
};
use bahn_nlp::{Problem, Settings, SolveStatus};
use bahn_ocp::SplineProblem;
use bahn_ocp::scara4::{self, Variant};

fn model() -> DynamicModel {
    scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots")).unwrap()
}

const PERTURBED: [f64; 8] = [0.76, 0.78, 0.79, 0.795, 0.805, 0.81, 0.82, 0.84];

/// The optimal objective of a fresh cold solve of the problem built at `dx`.
fn fresh_optimum(dx: f64, variant: Variant) -> f64 {
    let fresh = scara4::problem(model(), dx, variant).unwrap();
    let r = fresh.solver(Settings::default()).unwrap().solve(&fresh);
    assert_eq!(r.status, SolveStatus::Solved, "reference at Δx = {dx}");
    r.objective
}

/// The nominal problem (Δx = 0.80), its solve with `tol` and the sensitivities at it.
fn nominal(variant: Variant, tol: f64) -> (SplineProblem, Vec<f64>, bahn_nlp::Solver) {
    let p = scara4::problem(model(), 0.80, variant).unwrap();
    let p_nom = p.spec().parameters.clone();
    let settings = Settings {
        tol,
        ..Settings::default()
    };
    let solver = p.solver(settings).unwrap();
    (p, p_nom, solver)
}

/// iterative+ at every perturbed Δx: the number that succeed and match the fresh optimum
/// (1e-6 relative), the number reported as failures, and a log line per case. A success
/// that is inadmissible or another optimum fails the test.
fn replan(variant: Variant, tol: f64) -> (usize, usize, Vec<String>) {
    let (p, p_nom, mut solver) = nominal(variant, tol);
    let nom = solver.solve(&p);
    assert_eq!(nom.status, SolveStatus::Solved);
    let mut s = Sensitivity::new(&p, &p_nom, &nom, SensitivitySettings::default()).unwrap();
    let mut a = s.new_approximation();
    let (mut ok, mut failed, mut log) = (0, 0, Vec::new());
    for dx in PERTURBED {
        let p_pert = [dx, p_nom[1]];
        s.iterative_plus(&p, &p_pert, &mut a).unwrap();
        // a call stops within its factorization budget (degenerate minimum-time plans
        // took up to 45 factorizations before the budget): that of the Newton-type steps,
        // and for a second attempt from the directional homotopy (`IterativeStart::Auto`)
        // that of its paths, bounded through their pieces
        let d = SensitivitySettings::default();
        let budget =
            d.max_factorizations + (d.max_factorizations + 2 * d.max_pieces) * (d.max_iter + 1);
        assert!(a.factorizations <= budget, "{}", a.factorizations);
        if a.homotopy_pieces == 0 && !a.is_success() {
            assert!(a.factorizations <= d.max_factorizations);
        }
        if a.is_success() {
            assert!(a.admissible && a.status == ApproximationStatus::Converged);
            let (j, j_ref) = (p.objective(&a.w, &p_pert), fresh_optimum(dx, variant));
            assert!(
                (j - j_ref).abs() <= 1e-6 * j_ref.abs(),
                "Δx {dx}: J {j} vs a fresh solve {j_ref}"
            );
            ok += 1;
            log.push(format!(
                "Δx {dx}: J {j:.9} vs fresh {j_ref:.9} ({:.1e} relative), {} iterations, {} active-set changes, {} factorizations, {} homotopy pieces",
                (j - j_ref).abs() / j_ref.abs(),
                a.iterations,
                a.active_set_changes,
                a.factorizations,
                a.homotopy_pieces
            ));
        } else {
            failed += 1;
            log.push(format!(
                "Δx {dx}: reported {:?} after {} iterations",
                a.status, a.iterations
            ));
        }
    }
    println!("{variant:?}:\n{}", log.join("\n"));
    (ok, failed, log)
}

#[test]
fn iterative_plus_replans_the_minimum_energy_plan() {
    // measured: all 8 perturbations (Δx 0.76 … 0.84) succeed, within 3e-9 relative of a
    // fresh solve, in 3 to 11 iterations with 0 to 2 active-set changes
    let (ok, _, log) = replan(Variant::Energy { duration: 0.5 }, Settings::default().tol);
    assert!(ok >= 7, "{ok}/8:\n{}", log.join("\n"));
}

#[test]
fn minimum_time_plans_with_acceleration_limits_replan_at_every_offset() {
    // With the default tolerance the nominal interior-point solution leaves dozens of rows
    // with slack × multiplier ≈ μ. Acceleration rows with large multipliers and gradients
    // (∝ 1/T²) are judged by their slack and multiplier scaled to a unit gradient, which
    // counts them active, strongly (measured: 55 active rows, none weakly; with the absolute
    // slack alone `new` reported SOSC or LICQ violated, and with the scaled slack but
    // absolute multipliers 25 of them were weakly active). Measured: all 8 offsets
    // Δx 0.76 … 0.84 m re-plan, within 4.6e-7 of a fresh solve (`replan` checks each);
    // 0.76 only by the second attempt from the directional homotopy
    // (`IterativeStart::Auto`), after the Newton-type steps from the first-order estimate
    // ran out of factorizations. Before that second attempt 6 of 8 re-planned.
    let (p, p_nom, mut solver) = nominal(Variant::Acceleration, Settings::default().tol);
    let nom = solver.solve(&p);
    assert_eq!(nom.status, SolveStatus::Solved);
    let s = Sensitivity::new(&p, &p_nom, &nom, SensitivitySettings::default()).unwrap();
    assert!(s.active_set().licq_and_sosc);
    let (ok, _, log) = replan(Variant::Acceleration, Settings::default().tol);
    assert!(ok >= 7, "{}", log.join("\n"));
    // With motor-torque limits the reduced Hessian at the active set is indefinite: the
    // sensitivities do not exist and this is reported, not guessed.
    let (p, p_nom, mut solver) = nominal(Variant::Torque, Settings::default().tol);
    let nom = solver.solve(&p);
    assert_eq!(nom.status, SolveStatus::Solved);
    let e = Sensitivity::new(&p, &p_nom, &nom, SensitivitySettings::default()).unwrap_err();
    assert!(
        matches!(
            e,
            SensitivityError::SoscViolated { .. } | SensitivityError::LicqViolated { .. }
        ),
        "{e}"
    );
    // From a tight nominal solve too (measured: 8 of 8; before the second attempt from the
    // path, 6).
    let (ok, _, log) = replan(Variant::Acceleration, 1e-10);
    assert!(ok >= 7, "{}", log.join("\n"));
    // The re-planning entry point answers every case, iterative+ where it succeeds, else a
    // warm-started exact solve (measured: iterative+ at all 8). Admissibility at 1e-7
    // relative: the interior-point solution may exceed its relaxed bounds by its primal
    // residual (at Δx = 0.76 by 1.1e-6 on an 80 rad/s² row, 1.4e-8 relative), which the
    // default 1e-8 reports as inadmissible.
    let (p, p_nom, mut solver) = nominal(Variant::Acceleration, 1e-10);
    let nom = solver.solve(&p);
    let settings = SensitivitySettings {
        feasibility_tol: 1e-7,
        ..SensitivitySettings::default()
    };
    let mut s = Sensitivity::new(&p, &p_nom, &nom, settings).unwrap();
    let mut a = s.new_approximation();
    let mut by_iterative_plus = 0;
    for dx in PERTURBED {
        let p_pert = [dx, p_nom[1]];
        s.approximate(&p, &p_pert, &DEFAULT_ORDER, Some(&mut solver), &mut a)
            .unwrap();
        assert!(
            a.is_success() && a.admissible,
            "Δx {dx}: {:?} {:?}, violation {:e} at row {:?}",
            a.method,
            a.status,
            a.max_violation,
            a.worst_row
        );
        let (j, j_ref) = (
            p.objective(&a.w, &p_pert),
            fresh_optimum(dx, Variant::Acceleration),
        );
        assert!(
            (j - j_ref).abs() <= 1e-6 * j_ref,
            "Δx {dx}: T {j} vs {j_ref}"
        );
        if a.method == Method::IterativePlus {
            by_iterative_plus += 1;
        }
    }
    assert!(by_iterative_plus >= 7, "{by_iterative_plus} of 8");
}

/// The minimum-time plan with motor-torque limits from a tight nominal solve (1e-12; at the
/// default 1e-8 the slacks and multipliers of active and inactive rows overlap, and `new`
/// reports SOSC violated, as asserted above) is a vertex: as many independent rows are
/// active as there are variables (69), and its admissible range in Δx is about a
/// millimetre wide. Past it the active set changes at every few tenths of a millimetre (the
/// directional homotopy crosses 57 vertices to Δx = 0.78 m): a row that binds is spanned
/// by the active ones and enters in exchange for one of them, and a row that leaves opens
/// an edge without curvature (a linear objective), along which the plan moves to the next
/// vertex. iterative+ therefore starts from the end of that path (`IterativeStart::Auto`)
/// and corrects it by quadratic models solved the same way.
#[test]
fn the_minimum_time_torque_plan_is_a_vertex_and_replans_along_the_homotopy() {
    let (p, p_nom, mut solver) = nominal(Variant::Torque, 1e-12);
    let nom = solver.solve(&p);
    assert_eq!(nom.status, SolveStatus::Solved);
    let mut s = Sensitivity::new(&p, &p_nom, &nom, SensitivitySettings::default()).unwrap();
    let report = s.active_set();
    let active = report.rows.iter().filter(|r| r.is_active()).count();
    assert!(report.licq_and_sosc);
    assert_eq!(active, p.num_variables(), "a vertex");
    let range = s.admissible_ranges()[0];
    // measured: [0.79986, 0.80060] m, limited by an acceleration and a torque row
    assert!(range.lower > 0.799 && range.upper < 0.801, "{range:?}");
    let mut a = s.new_approximation();
    let (mut matched, mut log) = (0, Vec::new());
    // measured: 8 of 10 within 6e-7 of a fresh solve (Δx 0.78 … 0.82, 1 to 3 corrector
    // steps after 2 to 57 pieces); at 0.84 a certified local optimum 3.0e-5 above the
    // fresh solve's, which a warm-started solve from it keeps; 0.76 reported as
    // SingularKkt. From the first-order estimate 2 of them converged (0.801 and 0.805).
    for dx in [
        0.76, 0.78, 0.79, 0.795, 0.799, 0.801, 0.805, 0.81, 0.82, 0.84,
    ] {
        let p_pert = [dx, p_nom[1]];
        s.iterative_plus(&p, &p_pert, &mut a).unwrap();
        log.push(format!(
            "Δx {dx}: {:?}, {} iterations, {} homotopy pieces, {} factorizations",
            a.status, a.iterations, a.homotopy_pieces, a.factorizations
        ));
        if !a.is_success() {
            // a failure's certificate is that of the point it returns (a path that stops
            // leaves the iterate where the linearization put it: evaluated again)
            let mut g = vec![0.0; p.num_constraints()];
            p.constraints(&a.w, &p_pert, &mut g);
            let d = g
                .iter()
                .zip(&a.constraint_values)
                .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
            assert!(d <= 1e-12, "Δx {dx}: certificate off by {d:e}");
            continue;
        }
        assert!(a.admissible && a.status == ApproximationStatus::Converged);
        assert!(a.homotopy_pieces > 0, "Δx {dx}: started from the path");
        let (t, t_ref) = (
            p.objective(&a.w, &p_pert),
            fresh_optimum(dx, Variant::Torque),
        );
        if (t - t_ref).abs() <= 1e-6 * t_ref {
            matched += 1;
            continue;
        }
        // another local optimum: a vertex (as many rows at their bounds as variables) whose
        // multipliers are all strictly of their sign satisfies the first-order sufficient
        // conditions of a strict local minimum (every feasible direction raises the
        // Lagrangian at first order); multipliers measured against the rows' gradients
        let (nv, mc) = (p.num_variables(), p.num_constraints());
        let (mut gl, mut gu) = (vec![0.0; mc], vec![0.0; mc]);
        let (mut wl, mut wu) = (vec![0.0; nv], vec![0.0; nv]);
        p.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
        let structure = p.jacobian_structure();
        let mut jv = vec![0.0; structure.len()];
        p.jacobian_values(&a.w, &p_pert, &mut jv);
        let mut gnorm = vec![0.0_f64; mc];
        for (&(r, _), v) in structure.iter().zip(&jv) {
            gnorm[r] = gnorm[r].max(v.abs());
        }
        let at = |v: f64, b: f64| b.is_finite() && (v - b).abs() <= 1e-7 * (1.0 + b.abs());
        let (mut binding, mut weakest) = (0, f64::INFINITY);
        for (i, &g) in a.constraint_values.iter().enumerate() {
            let (lower, upper) = (at(g, gl[i]), at(g, gu[i]));
            if lower && upper {
                // an equality row: binding, either sign
                binding += 1;
            } else if lower || upper {
                binding += 1;
                // λ ≤ 0 at a lower bound, ≥ 0 at an upper one (of the sign, strictly)
                let signed = if upper { a.lambda[i] } else { -a.lambda[i] };
                weakest = weakest.min(signed * gnorm[i].max(1.0));
            }
        }
        for j in 0..nv {
            if at(a.w[j], wl[j]) || at(a.w[j], wu[j]) {
                binding += 1;
                weakest = weakest.min(a.z_lower[j].max(a.z_upper[j]));
            }
        }
        assert_eq!(binding, p.num_variables(), "Δx {dx}: a vertex");
        assert!(
            weakest > 1e-6,
            "Δx {dx}: weakest scaled multiplier {weakest:e}"
        );
        log.push(format!("  another local optimum: T {t} vs fresh {t_ref}"));
    }
    println!("{}", log.join("\n"));
    assert!(matched >= 7, "{}", log.join("\n"));
}

/// The refined TX90L minimum-energy plan of duration `duration` whose joint torques bind,
/// with its nominal tip target (the parameters).
fn tx90l_plan(duration: f64) -> (bahn_ocp::AdmissiblePlan<SplineProblem>, Vec<f64>) {
    use bahn_ocp::{
        Boundary, Duration, JointLimits, Objective, PointConstraint, PointTerm, RefineSettings,
        SplineGrid, SplineSpec, interpolation_guess, nearest_configuration, refine_admissible,
    };
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/tx90l.urdf");
    let model = DynamicModel::from_urdf_file(urdf, "base_link", "tool0").unwrap();
    let n = model.dof();
    let joints = model.kinematics().joints().to_vec();
    let lo: Vec<f64> = joints.iter().map(|j| j.limits.lower).collect();
    let hi: Vec<f64> = joints.iter().map(|j| j.limits.upper).collect();
    let effort: Vec<f64> = joints.iter().map(|j| j.limits.effort).collect();
    let q0 = vec![0.0, 0.3, 1.2, 0.0, 0.5, 0.0];
    let target = model
        .kinematics()
        .tip_pose(&[1.5, -0.4, 1.9, 1.0, -0.8, 1.5])
        .unwrap()
        .position;
    let p_nom = vec![target.x, target.y, target.z];
    let tip = |axis| {
        PointConstraint::equal(
            PointTerm::TipPosition {
                axis,
                parameter: Some(axis),
                velocity: 0.0,
            },
            vec![0.0],
        )
    };
    let spec = SplineSpec {
        grid: SplineGrid {
            degree: 3,
            n_control_points: 14,
            n_check_points: 40,
        },
        duration: Duration::Fixed(duration),
        start: Boundary::Rest(q0.clone()),
        end: Boundary::Free,
        limits: JointLimits {
            position_lower: lo.clone(),
            position_upper: hi.clone(),
            velocity: joints.iter().map(|j| j.limits.velocity).collect(),
            acceleration: vec![40.0; n],
            jerk: vec![600.0; n],
        },
        path: vec![PointConstraint::symmetric(PointTerm::JointTorque, effort)],
        terminal: vec![
            tip(0),
            tip(1),
            tip(2),
            PointConstraint::equal(PointTerm::JointVelocity, vec![0.0; n]),
            PointConstraint::equal(PointTerm::JointAcceleration, vec![0.0; n]),
        ],
        objective: Objective::minimum_energy(),
        parameters: p_nom.clone(),
        ..SplineSpec::new(model.clone())
    };
    let mut problem = SplineProblem::new(spec).unwrap();
    let end = [(0, p_nom[0]), (1, p_nom[1]), (2, p_nom[2])];
    let q_end = nearest_configuration(&model, &q0, &end, &lo, &hi).unwrap();
    let guess = interpolation_guess(problem.knots(), &q0, &q_end).unwrap();
    let w0 = problem.variables_from(&guess, duration).unwrap();
    problem.set_initial_point(&w0).unwrap();
    let result = problem.solver(Settings::default()).unwrap().solve(&problem);
    assert_eq!(result.status, SolveStatus::Solved);
    let plan = refine_admissible(problem, result, &RefineSettings::default()).unwrap();
    assert!(plan.is_admissible());
    (plan, p_nom)
}

/// `Sensitivity::new` on a refined TX90L minimum-energy plan whose motor torques bind (found by
/// a usability review): the factorization without pivoting gave one positive pivot more than
/// there are variables, and the error said "SOSC violated: 0 negative and 0 zero
/// eigenvalue(s)". A reported SOSC failure must name a negative or zero eigenvalue; this one is
/// `InaccurateInertia` now (or, should the factorization become accurate here, a success or
/// another honest error) when dependent rows are kept; by default they leave the active set
/// and the plan re-plans by iterative+.
#[test]
fn a_binding_torque_plan_errs_honestly_or_replans_without_its_dependent_rows() {
    let (plan, p_nom) = tx90l_plan(1.5);
    // the old check alone (`dependent_tol` 0): an honest error
    let strict = SensitivitySettings {
        dependent_tol: 0.0,
        ..SensitivitySettings::default()
    };
    match Sensitivity::new(&plan.problem, &p_nom, &plan.result, strict) {
        Err(SensitivityError::SoscViolated { negative, zero }) => {
            assert!(
                negative + zero > 0,
                "SOSC violated with 0 negative and 0 zero"
            )
        }
        Err(SensitivityError::InaccurateInertia {
            positive,
            variables,
            zero,
            ..
        }) => assert!(positive > variables && zero == 0),
        Err(e) => println!("Sensitivity::new: {e}"),
        Ok(_) => println!("Sensitivity::new: ok"),
    }
    // by default the check point rows that their neighbours span (a row between two
    // close check points is nearly their interpolation) leave the nominal active set,
    // and the plan re-plans (measured: row 589 removed; 15 of 18 offsets of ±3, ±10,
    // ±30 mm per axis converged from the first-order estimate, each within 4.8e-9 of a
    // fresh solve, all 18 with the second attempt from the directional path; the last two
    // below only with the backtracking of iterative+, counted in `Approximation::backtracks`)
    let mut s = Sensitivity::new(
        &plan.problem,
        &p_nom,
        &plan.result,
        SensitivitySettings::default(),
    )
    .unwrap();
    assert!(!s.active_set().dependent.is_empty());
    let mut problem = plan.problem;
    // (axis, offset, whether the step is halved on the way: measured 0, 0, 4, 4, 14 halvings)
    for (axis, d, halved) in [
        (0, -0.003, false),
        (1, 0.003, false),
        (2, 0.01, true),
        (1, -0.03, true),
        (2, 0.03, true),
    ] {
        let mut p = p_nom.clone();
        p[axis] += d;
        let mut a = s.new_approximation();
        s.iterative_plus(&problem, &p, &mut a).unwrap();
        assert_eq!(a.status, ApproximationStatus::Converged, "axis {axis}, {d}");
        assert!(a.admissible);
        assert_eq!(
            a.backtracks > 0,
            halved,
            "axis {axis}, {d}: {} halvings",
            a.backtracks
        );
        problem.set_parameters(&p).unwrap();
        problem.set_initial_point(&plan.result.w).unwrap();
        let tight = Settings {
            tol: 1e-10,
            ..Settings::default()
        };
        let fresh = problem.solver(tight).unwrap().solve(&problem);
        assert_eq!(fresh.status, SolveStatus::Solved);
        let j = problem.objective(&a.w, &p);
        assert!(
            (j - fresh.objective).abs() <= 1e-7 * fresh.objective.abs(),
            "axis {axis}, {d}: {j} against {}",
            fresh.objective
        );
        problem.set_parameters(&p_nom).unwrap();
    }
}

/// The same TX90L plan with T = 1.0 s, where the torques bind so long that iterative+ from
/// the first-order estimate failed at every offset (`FactorizationLimit`). Its second
/// attempt from the directional homotopy (`IterativeStart::Auto`) re-plans them: measured
/// 16 of the 18 offsets of ±3, ±10, ±30 mm per axis, each within 1e-6 of a warm exact solve
/// to 1e-10 (14–67 ms; 2 reported as `SingularKkt`). At T = 1.5 s and 2 s all 18 (15 before).
#[test]
fn a_long_binding_torque_plan_replans_from_the_path() {
    let (plan, p_nom) = tx90l_plan(1.0);
    let mut s = Sensitivity::new(
        &plan.problem,
        &p_nom,
        &plan.result,
        SensitivitySettings::default(),
    )
    .unwrap();
    let mut a = s.new_approximation();
    let (mut matched, mut log) = (0, Vec::new());
    let tight = Settings {
        tol: 1e-10,
        ..Settings::default()
    };
    for axis in 0..3 {
        for d in [-0.03, -0.01, -0.003, 0.003, 0.01, 0.03] {
            let mut p = p_nom.clone();
            p[axis] += d;
            s.iterative_plus(&plan.problem, &p, &mut a).unwrap();
            log.push(format!(
                "axis {axis}, {d}: {:?}, {} homotopy pieces",
                a.status, a.homotopy_pieces
            ));
            if !a.is_success() {
                continue;
            }
            let mut warm = plan.problem.solver(tight.clone()).unwrap();
            warm.set_parameters(&p).unwrap();
            let start = bahn_nlp::WarmStart::from_result(&plan.result, Some(1e-4));
            let r = warm.solve_warm(&plan.problem, &start).unwrap();
            assert_eq!(r.status, SolveStatus::Solved, "axis {axis}, {d}");
            let j = plan.problem.objective(&a.w, &p);
            assert!(
                (j - r.objective).abs() <= 1e-6 * r.objective,
                "axis {axis}, {d}: {j} against {}",
                r.objective
            );
            matched += 1;
        }
    }
    assert!(matched >= 14, "{matched} of 18:\n{}", log.join("\n"));
}
