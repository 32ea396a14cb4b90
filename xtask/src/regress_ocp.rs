//! Regression cases of bahn-ocp: the SCARA4 conveyor benchmark against the independent
//! CasADi-and-Ipopt implementation of the same specification, and the UR5e and iiwa14
//! point-to-point motions against the exact jerk-limited optimum of Ruckig.

use bahn_dynamics::DynamicModel;
use bahn_ocp::scara4::{self, Variant};
use bahn_ocp::{RefineSettings, refine_admissible, solve_admissible, ur5e};
use serde_json::json;

use crate::regress::Row;

fn root() -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/..").to_string()
}

fn reference(name: &str) -> Result<serde_json::Value, String> {
    let path = format!("{}/benches/peers/reference/{name}", root());
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{path}: {e}"))?;
    serde_json::from_str(&text).map_err(|e| format!("{path}: {e}"))
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// The peer's entry `v` (`what` names it): an error unless the peer recorded a successful
/// solve, so that a figure of a failed peer run is never a reference.
fn peer<'a>(v: &'a serde_json::Value, what: &str) -> Result<&'a serde_json::Value, String> {
    match v["success"].as_bool() {
        Some(true) => Ok(v),
        Some(false) => Err(format!(
            "the peer's {what} did not succeed (status {}): no reference",
            v["status"]
        )),
        None => Err(format!("the peer's {what} records no `success`")),
    }
}

/// An error unless the reference's `key` holds `expected` (to 1e-12): the peer must have
/// solved the problem the row solves.
fn same_data(reference: &serde_json::Value, key: &str, expected: &[f64]) -> Result<(), String> {
    let got = crate::regress::numbers(&reference[key], key)?;
    if got.len() == expected.len()
        && got
            .iter()
            .zip(expected)
            .all(|(a, b)| (a - b).abs() <= 1e-12 * (1.0 + b.abs()))
    {
        Ok(())
    } else {
        Err(format!(
            "the reference's {key} {got:?} is not the problem's {expected:?}"
        ))
    }
}

/// Every Δx of the grid: minimum time with acceleration bounds, with motor-torque bounds, and
/// minimum energy at CasADi's 1.5 T_min; the raw optimum against CasADi (T within 1e-4 s, the
/// spread of local optima the specification states; J_E within 1e-6 relative), then the
/// refined plan, which must be verified admissible (violation ≤ 1e-6 on 1000 points).
pub fn scara4_conveyor() -> Result<Vec<Row>, String> {
    let reference = reference("scara4_casadi.json")?;
    let cases = reference["cases"].as_array().ok_or("no cases")?;
    let matches = |c: &serde_json::Value, dx: f64, variant: &str| {
        c["dx"].as_f64().is_some_and(|x| (x - dx).abs() < 1e-9) && c["variant"] == variant
    };
    let find = |dx: f64, variant: &str| -> Result<&serde_json::Value, String> {
        let c = cases
            .iter()
            .find(|c| matches(c, dx, variant))
            .ok_or_else(|| format!("no reference for dx {dx} {variant}"))?;
        peer(c, &format!("case dx {dx} {variant}"))
    };
    // Every reference case is run: a case whose Δx left the grid is no silent skip.
    let keys = ["accel", "torque", "energy"];
    let unrun: Vec<String> = cases
        .iter()
        .filter(|c| {
            !scara4::DX_GRID
                .iter()
                .any(|&dx| keys.iter().any(|k| matches(c, dx, k)))
        })
        .map(|c| format!("dx {} {}", c["dx"], c["variant"]))
        .collect();
    if !unrun.is_empty() {
        return Err(format!(
            "reference cases without a row: {}",
            unrun.join(", ")
        ));
    }
    let dir = format!("{}/robots", root());
    let model = scara4::model(&dir).map_err(err)?;
    let mut rows = Vec::new();
    for dx in scara4::DX_GRID {
        for (variant, name, key) in [
            (Variant::Acceleration, "min_time_acc", "accel"),
            (Variant::Torque, "min_time", "torque"),
            (Variant::Energy { duration: 0.0 }, "min_energy", "energy"),
        ] {
            // The energy variant at CasADi's fixed duration (1.5 of its T_min), so that J_E
            // compares although the nonconvex min-time problems may end ~1e-5 s apart.
            let c = find(dx, key)?;
            let variant = match variant {
                Variant::Energy { .. } => Variant::Energy {
                    duration: c["T"].as_f64().ok_or("T")?,
                },
                v => v,
            };
            let p = scara4::problem(model.clone(), dx, variant).map_err(err)?;
            let mut solver = p.solver(Default::default()).map_err(err)?;
            let r = solver.solve(&p);
            let report = bahn_ocp::verify(&p, &r.w, &Default::default()).map_err(err)?;
            let (figure, value, refv) = if key == "energy" {
                (
                    "J_E (rad²/s²) vs CasADi",
                    r.objective,
                    c["J_E"].as_f64().ok_or("J_E")?,
                )
            } else {
                ("T (s) vs CasADi", r.objective, c["T"].as_f64().ok_or("T")?)
            };
            let ok = r.status == bahn_nlp::SolveStatus::Solved;
            let worst = report.worst().map_or(0.0, |v| v.worst);
            rows.push(
                Row::new(
                    format!("scara4_{name}_dx{dx:.2}"),
                    figure,
                    if ok { value } else { f64::NAN },
                    refv,
                    // Same start, but the problem is nonconvex: local optima ~1e-4 s apart
                    // (spec); energies compare at the same fixed T.
                    if key == "energy" {
                        1e-6 * refv.abs()
                    } else {
                        1e-4
                    },
                )
                .with_details(json!({
                    "status": format!("{:?}", r.status), "iterations": r.iterations,
                    "solve_time_s": r.timings.total.as_secs_f64(),
                    "casadi_iterations": c["iterations"], "casadi_solve_time_s": c["solve_time_s"],
                    "verifier_worst_violation": worst,
                    "verifier_worst_kind": report.worst().map(|v| v.kind.clone()),
                })),
            );
            if key == "accel" {
                continue;
            }
            // The refined plan: admissible on the 1000-point grid, objective barely worse.
            let raw_objective = r.objective;
            let (raw_iterations, raw_time) = (r.iterations, r.timings.total.as_secs_f64());
            let plan = refine_admissible(p, r, &RefineSettings::default()).map_err(err)?;
            let worst = plan.report.worst().map_or(f64::INFINITY, |v| v.worst);
            let counted = plan.is_admissible();
            // ... and barely worse: closing the torque overshoot between the check points
            // (≤ 4.7 %, spec) costs at most 4.9e-4 (T) and 9.7e-4 (J_E) relative against CasADi;
            // 5e-3 rejects a refinement that gives the optimum away.
            rows.push(
                Row::new(
                    format!("scara4_{name}_dx{dx:.2}_refined"),
                    if key == "energy" {
                        "J_E of the admissible refined plan vs CasADi"
                    } else {
                        "T (s) of the admissible refined plan vs CasADi"
                    },
                    if counted {
                        plan.result.objective
                    } else {
                        f64::NAN
                    },
                    refv,
                    5e-3 * refv.abs(),
                )
                .with_details(json!({
                    "raw_objective": raw_objective, "rounds": plan.rounds,
                    "admissible": plan.is_admissible(),
                })),
            );
            rows.push(
                Row::new(
                    format!("scara4_{name}_dx{dx:.2}_admissible"),
                    "verifier violation (rel.) of the refined plan",
                    if counted { worst.max(0.0) } else { f64::NAN },
                    0.0,
                    1e-6,
                )
                .with_details(json!({
                    "admissible": plan.is_admissible(),
                    "objective": plan.result.objective, "raw_objective": raw_objective,
                    "raw_worst_violation": report.worst().map(|v| v.worst),
                    "rounds": plan.rounds, "check_points": plan.problem.check_points().len(),
                    "refine_iterations": plan.total_iterations - raw_iterations,
                    "refine_solve_time_s": plan.solve_time - raw_time,
                })),
            );
        }
    }
    Ok(rows)
}

/// Kinematic limits only for N_CP = 10, 20, 40 against Ruckig's exact optimum (the B-spline
/// with convex-hull limits is conservative: T ≥ T_Ruckig, the gap shrinking with N_CP, ≤ 5 %
/// at 20), then N_CP = 20 with the URDF's joint-torque limits added; and a row that the
/// kinematic gap shrinks from N_CP = 10 to 20 to 40 (the "shrinking with N_CP").
pub fn ur5e_point_to_point() -> Result<Vec<Row>, String> {
    let model =
        DynamicModel::from_urdf_file(format!("{}/robots/ur5e.urdf", root()), "world", "tool0")
            .map_err(err)?;
    point_to_point(
        "ur5e",
        |ncp, torque| ur5e::spec(model.clone(), ncp, torque).map_err(err),
        &[
            (10, false, 0.10),
            (20, false, 0.05),
            (40, false, 0.02),
            (20, true, 0.05),
        ],
    )
}

/// Start and goal of the iiwa14 joint move (rad): every joint moves, joint 1 at its velocity
/// limit for most of the motion.
const IIWA14_Q_A: [f64; 7] = [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0];
const IIWA14_Q_B: [f64; 7] = [1.6, -0.4, 0.9, -0.3, -0.8, 1.6, 1.2];
/// Acceleration and jerk limits of the iiwa14 move (rad/s², rad/s³): acceleration ramps of
/// 25 ms, short against T ≈ 1.2 s, so that the spline needs many control points.
const IIWA14_ACCELERATION: f64 = 15.0;
const IIWA14_JERK: f64 = 600.0;

/// The iiwa14 (`robots/iiwa14.urdf`, velocity limits from the file, [`IIWA14_ACCELERATION`]
/// and [`IIWA14_JERK`] on every joint) rest to rest between [`IIWA14_Q_A`] and
/// [`IIWA14_Q_B`] with kinematic limits only, against Ruckig's exact optimum for
/// N_CP = 10, 20, 40 (the figures the bahn-ocp README quotes for short ramps: measured
/// 25.6 / 5.1 / 0.66 %), and the gap shrinking with N_CP.
pub fn iiwa14_point_to_point() -> Result<Vec<Row>, String> {
    use bahn_ocp::{Boundary, Duration, JointLimits, Objective, SplineGrid, SplineSpec};
    let model = DynamicModel::from_urdf_file(
        format!("{}/robots/iiwa14.urdf", root()),
        "base",
        "iiwa_link_ee",
    )
    .map_err(err)?;
    let n = model.dof();
    let spec = |ncp: usize, _torque: bool| -> Result<SplineSpec, String> {
        Ok(SplineSpec {
            grid: SplineGrid {
                degree: 3,
                n_control_points: ncp,
                n_check_points: 50,
            },
            duration: Duration::Free {
                initial: 2.0,
                lower: 0.05,
                upper: 20.0,
            },
            start: Boundary::Rest(IIWA14_Q_A.to_vec()),
            end: Boundary::Rest(IIWA14_Q_B.to_vec()),
            limits: JointLimits {
                acceleration: vec![IIWA14_ACCELERATION; n],
                jerk: vec![IIWA14_JERK; n],
                ..JointLimits::from_model(model.kinematics()).map_err(err)?
            },
            objective: Objective::minimum_time(),
            ..SplineSpec::new(model.clone())
        })
    };
    point_to_point(
        "iiwa14",
        spec,
        &[(10, false, 0.30), (20, false, 0.06), (40, false, 0.01)],
    )
}

/// Rows of a rest-to-rest minimum-time motion of `robot` against Ruckig's exact optimum in
/// `benches/peers/reference/<robot>_ruckig.json` (produced by
/// `benches/peers/ruckig_point_to_point.py`): per `(N_CP, torque limits, tolerance)` the gap
/// `T / T_Ruckig − 1` of the admissible plan (NaN, a failure, if it is not admissible or below
/// the exact optimum), and the row that the kinematic gaps shrink with N_CP. `spec(N_CP,
/// torque)` makes the problem; the reference must hold its end points and limits.
fn point_to_point(
    robot: &str,
    spec: impl Fn(usize, bool) -> Result<bahn_ocp::SplineSpec, String>,
    cases: &[(usize, bool, f64)],
) -> Result<Vec<Row>, String> {
    let reference = reference(&format!("{robot}_ruckig.json"))?;
    let t_ruckig = reference["duration_s"].as_f64().ok_or("duration_s")?;
    // Ruckig's duration is a reference only for the motion it planned: the same end points
    // at rest and the same velocity, acceleration and jerk limits as the spline problem.
    let first = spec(cases[0].0, false)?;
    for (key, boundary) in [("q_a", &first.start), ("q_b", &first.end)] {
        match boundary {
            bahn_ocp::Boundary::Rest(q) => same_data(&reference, key, q)?,
            bahn_ocp::Boundary::Free => return Err(format!("the {robot} {key} is not at rest")),
        }
    }
    let zero = vec![0.0; first.model.dof()];
    for key in ["v_a", "v_b", "a_a", "a_b"] {
        same_data(&reference, key, &zero)?;
    }
    same_data(&reference, "max_velocity", &first.limits.velocity)?;
    same_data(&reference, "max_acceleration", &first.limits.acceleration)?;
    same_data(&reference, "max_jerk", &first.limits.jerk)?;
    let mut rows = Vec::new();
    let mut kinematic_gaps = Vec::new();
    for &(ncp, torque, tol) in cases {
        let plan =
            solve_admissible(spec(ncp, torque)?, None, &RefineSettings::default()).map_err(err)?;
        let t = plan.result.objective;
        // The gap must be non-negative (Ruckig is exact) and within the tolerance.
        let gap = t / t_ruckig - 1.0;
        let value = if plan.is_admissible() && gap >= -1e-9 {
            gap
        } else {
            f64::NAN
        };
        if !torque {
            kinematic_gaps.push(value);
        }
        rows.push(
            Row::new(
                format!(
                    "{robot}_p2p_{}ncp{ncp}",
                    if torque { "torque_" } else { "" }
                ),
                "T / T_Ruckig − 1",
                value,
                0.0,
                tol,
            )
            .with_details(json!({
                "T": t, "T_ruckig": t_ruckig, "iterations": plan.total_iterations,
                "solve_time_s": plan.solve_time, "rounds": plan.rounds,
                "verifier_worst_violation": plan.report.worst().map(|v| v.worst),
            })),
        );
    }
    let ncps: Vec<usize> = cases.iter().filter(|c| !c.1).map(|c| c.0).collect();
    rows.push(gap_shrink_row(robot, &ncps, &kinematic_gaps));
    Ok(rows)
}

/// The row "the gap shrinks with N_CP": the largest growth of the gap from one N_CP to the
/// next (0 when it shrinks at every step; NaN, a failure, when a gap is missing or NaN).
fn gap_shrink_row(robot: &str, ncps: &[usize], gaps: &[f64]) -> Row {
    let growth = if gaps.len() < 2 || gaps.iter().any(|g| !g.is_finite()) {
        f64::NAN
    } else {
        gaps.windows(2).fold(0.0_f64, |acc, w| acc.max(w[1] - w[0]))
    };
    Row::new(
        format!("{robot}_p2p_gap_shrinks"),
        "max growth of T / T_Ruckig − 1 from one N_CP to the next",
        growth,
        0.0,
        0.0,
    )
    .with_details(json!({ "ncp": ncps, "gaps": gaps }))
}

/// The Furuta swing-up (thesis 4.1 and Example 4.2) against CasADi + Ipopt on the same
/// specification: task 1 by single shooting with the cosine series (Σa²) and with the 6-point
/// B-spline (Σc², from the same alternating-sign start), task 2 by multiple shooting
/// (∫u² dt), all within 1e-6 relative; task 2 by trapezoidal and Hermite–Simpson collocation
/// on the same grid (other discretizations: within 2 % and 1 % of the shooting optimum); and
/// Hermite–Simpson at N = 400, whose input re-simulated with a 40× finer RK4 must end within
/// 0.05 rad of the upright (fourth-order convergence; trapezoidal collocation does not get
/// there, see the details of its row).
pub fn furuta_swing_up() -> Result<Vec<Row>, String> {
    use bahn_nlp::{Settings, SolveStatus, Solver};
    use bahn_ocp::furuta::{self, StateTranscriptionChoice};
    let reference_refined = reference("furuta_casadi_refined.json")?;
    let reference = reference("furuta_casadi.json")?;
    let model = DynamicModel::from_urdf_file(
        format!("{}/robots/furuta.urdf", root()),
        "base_link",
        "pendulum_tip",
    )
    .map_err(err)?;
    let sys = furuta::system(model.clone()).map_err(err)?;
    let mut rows = Vec::new();

    // Task 1, cosine series and 6-point B-spline input, each against CasADi from the same start.
    for (problem, key, name, what, objective_key) in [
        (
            furuta::boundary_value_problem(model.clone()).map_err(err)?,
            "task1_bvp_cosine_single_shooting",
            "furuta_bvp_single_shooting",
            "Σa² vs CasADi",
            "objective_sum_a2",
        ),
        (
            furuta::boundary_value_problem_bspline(model.clone()).map_err(err)?,
            "task1_bvp_bspline6_single_shooting",
            "furuta_bvp_bspline6_single_shooting",
            "Σc² vs CasADi",
            "objective_sum_c2",
        ),
    ] {
        let t1 = peer(&reference[key], key)?;
        let r = Solver::new(&problem, Settings::default())
            .map_err(err)?
            .solve(&problem);
        let cosine = key == "task1_bvp_cosine_single_shooting";
        let x = problem.terminal_state(&r.w).map_err(err)?;
        let report =
            bahn_ocp::verify_single_shooting(&problem, &r.w, &Default::default()).map_err(err)?;
        let j_ref = t1[objective_key].as_f64().ok_or(objective_key)?;
        rows.push(
            Row::new(
                name,
                what,
                if r.status == SolveStatus::Solved {
                    r.objective
                } else {
                    f64::NAN
                },
                j_ref,
                1e-6 * j_ref,
            )
            .with_details(json!({
                "status": format!("{:?}", r.status), "iterations": r.iterations,
                "solve_time_s": r.timings.total.as_secs_f64(), "q1_T": x[0],
                "terminal_residual": x[1].abs().max(x[2].abs()).max(x[3].abs()),
                "coefficients": r.w,
                "casadi_iterations": t1["iterations"], "casadi_solve_time_s": t1["solve_time_s"],
                "verifier": verifier_details(&report),
            })),
        );
        // refined until the verifier passes (twice the RK4 steps); the cosine plan against
        // CasADi + Ipopt on 2000 steps
        let plan = bahn_ocp::refine_admissible_single_shooting(problem, r, &Default::default())
            .map_err(err)?;
        let details = refined_details(&plan, plan.problem.spec().steps);
        let value = if plan.is_admissible() {
            plan.result.objective
        } else {
            f64::NAN
        };
        if cosine {
            let t1r = peer(&reference_refined["task1_refined"], "task1_refined")?;
            let j_r = t1r["objective_sum_a2"].as_f64().ok_or("refined Σa²")?;
            let mut details = details;
            details["casadi_rk4_steps"] = t1r["rk4_steps"].clone();
            details["casadi_iterations"] = t1r["iterations"].clone();
            rows.push(
                Row::new(
                    "furuta_bvp_single_shooting_refined",
                    "Σa² of the admissible refined plan vs CasADi (2000 RK4 steps)",
                    value,
                    j_r,
                    1e-9 * j_r,
                )
                .with_details(details),
            );
        } else {
            // no peer run on the refined grid: against the unrefined optimum (the 2000-step
            // optimum differs by the integration error, 3e-8 relative)
            rows.push(
                Row::new(
                    "furuta_bvp_bspline6_single_shooting_refined",
                    "Σc² of the admissible refined plan vs CasADi (1000 RK4 steps)",
                    value,
                    j_ref,
                    1e-6 * j_ref,
                )
                .with_details(details),
            );
        }
    }

    let t2 = peer(
        &reference["task2_min_torque_multiple_shooting"],
        "task2_min_torque_multiple_shooting",
    )?;
    let j_ref = t2["objective_int_u2"].as_f64().ok_or("objective_int_u2")?;
    let mut j_ms = f64::NAN;
    for (choice, name, tol) in [
        (
            StateTranscriptionChoice::MultipleShooting,
            "furuta_swing_up_multiple_shooting",
            1e-6,
        ),
        (
            StateTranscriptionChoice::Collocation,
            "furuta_swing_up_trapezoidal_collocation",
            0.02,
        ),
        (
            StateTranscriptionChoice::HermiteSimpson,
            "furuta_swing_up_hermite_simpson_collocation",
            0.01,
        ),
    ] {
        let p = furuta::swing_up(model.clone(), choice).map_err(err)?;
        let r = Solver::new(&p, Settings::default()).map_err(err)?.solve(&p);
        let fine = furuta::resimulate_solution(&sys, &p, &r.w, 40).map_err(err)?;
        let report = bahn_ocp::verify_state_space(&p, &r.w, &Default::default()).map_err(err)?;
        if choice == StateTranscriptionChoice::MultipleShooting {
            j_ms = r.objective;
        }
        rows.push(
            Row::new(
                name,
                "∫u² dt vs CasADi multiple shooting",
                if r.status == SolveStatus::Solved {
                    r.objective
                } else {
                    f64::NAN
                },
                j_ref,
                tol * j_ref,
            )
            .with_details(json!({
                "status": format!("{:?}", r.status), "iterations": r.iterations,
                "solve_time_s": r.timings.total.as_secs_f64(),
                "q1_T": r.w[p.state_index(100, 0)],
                "fine_resimulation_q2_T": fine[1],
                "casadi_iterations": t2["iterations"], "casadi_solve_time_s": t2["solve_time_s"],
                "multiple_shooting_objective": j_ms,
                "verifier": verifier_details(&report),
            })),
        );
        // Refined until the verifier passes (bahn_ocp::refine_admissible_state_space):
        // multiple shooting reaches it, against CasADi + Ipopt on the refined transcription;
        // Hermite–Simpson ends at the interval cap with its open-loop terminal miss (the
        // unstable upright amplifies its integration error), reported as not admissible.
        if choice == StateTranscriptionChoice::Collocation {
            continue;
        }
        let plan =
            bahn_ocp::refine_admissible_state_space(p, r, &Default::default()).map_err(err)?;
        let terminal = plan
            .report
            .violations
            .iter()
            .find(|v| v.kind == "terminal")
            .map_or(f64::NAN, |v| v.worst);
        let mut details = refined_details(&plan, plan.problem.spec().intervals);
        details["transcription"] = json!(format!("{:?}", plan.problem.spec().transcription));
        let row = if choice == StateTranscriptionChoice::MultipleShooting {
            let rr = peer(&reference_refined["task2_refined"], "task2_refined")?;
            let j_rr = rr["objective_int_u2"].as_f64().ok_or("refined objective")?;
            let mut details = details;
            details["casadi_iterations"] = rr["iterations"].clone();
            details["casadi_solve_time_s"] = rr["solve_time_s"].clone();
            details["casadi_substeps"] = rr["substeps"].clone();
            Row::new(
                "furuta_swing_up_multiple_shooting_refined",
                "∫u² dt of the admissible refined plan vs CasADi (128 RK4 steps, tol 1e-10)",
                if plan.is_admissible() {
                    plan.result.objective
                } else {
                    f64::NAN
                },
                j_rr,
                1e-9 * j_rr,
            )
            .with_details(details)
        } else {
            Row::new(
                "furuta_swing_up_hermite_simpson_refined",
                "open-loop terminal miss after refinement to 3200 intervals (not admissible)",
                terminal,
                0.0,
                1e-3,
            )
            .with_details(details)
        };
        rows.push(row);
    }

    // Beyond the specification: a free duration with the objective ∫u² dt + 0.03 T, from the
    // fixed-duration solution (multiple shooting), against CasADi + Ipopt from the same start.
    let t3 = peer(
        &reference["task3_time_weighted_multiple_shooting"],
        "task3_time_weighted_multiple_shooting",
    )?;
    let j3 = t3["objective"].as_f64().ok_or("task 3 objective")?;
    let weight = t3["time_weight"].as_f64().ok_or("task 3 time_weight")?;
    if weight != 0.03 {
        return Err(format!(
            "furuta_casadi.json: task 3 has the time weight {weight}, the row is for 0.03"
        ));
    }
    let fixed =
        furuta::swing_up(model.clone(), StateTranscriptionChoice::MultipleShooting).map_err(err)?;
    let start = Solver::new(&fixed, Settings::default())
        .map_err(err)?
        .solve(&fixed);
    let mut p = furuta::time_weighted_swing_up(
        model.clone(),
        StateTranscriptionChoice::MultipleShooting,
        weight,
    )
    .map_err(err)?;
    if start.status != SolveStatus::Solved {
        return Err(format!(
            "the fixed-duration start of the time-weighted swing-up: {:?}",
            start.status
        ));
    }
    let mut w0 = start.w.clone();
    w0.push(furuta::DURATION);
    p.set_initial_point(&w0).map_err(err)?;
    let r = Solver::new(&p, Settings::default()).map_err(err)?.solve(&p);
    rows.push(
        Row::new(
            "furuta_time_weighted_multiple_shooting",
            "∫u² dt + 0.03 T (free T) vs CasADi",
            if r.status == SolveStatus::Solved {
                r.objective
            } else {
                f64::NAN
            },
            j3,
            1e-6 * j3,
        )
        .with_details(json!({
            "status": format!("{:?}", r.status), "iterations": r.iterations,
            "solve_time_s": r.timings.total.as_secs_f64(), "duration_T": r.w[r.w.len() - 1],
            "casadi_duration_T": t3["duration_T"], "casadi_iterations": t3["iterations"],
            "casadi_solve_time_s": t3["solve_time_s"],
            "verifier": verifier_details(
                &bahn_ocp::verify_state_space(&p, &r.w, &Default::default()).map_err(err)?
            ),
        })),
    );

    // Hermite–Simpson on a finer grid: the re-simulated input reaches the upright.
    let n = 400;
    let p = furuta::swing_up_on_grid(model.clone(), StateTranscriptionChoice::HermiteSimpson, n)
        .map_err(err)?;
    let r = Solver::new(&p, Settings::default()).map_err(err)?.solve(&p);
    let fine = furuta::resimulate_solution(&sys, &p, &r.w, 40).map_err(err)?;
    rows.push(
        Row::new(
            "furuta_swing_up_hermite_simpson_n400_resimulated",
            "|q2(T)| of the input re-simulated with 40× finer RK4 (rad)",
            if r.status == SolveStatus::Solved {
                fine[1].abs()
            } else {
                f64::NAN
            },
            0.0,
            0.05,
        )
        .with_details(json!({
            "status": format!("{:?}", r.status), "iterations": r.iterations,
            "solve_time_s": r.timings.total.as_secs_f64(), "objective_int_u2": r.objective,
            "fine_resimulation_x_T": fine,
            "verifier": verifier_details(
                &bahn_ocp::verify_state_space(&p, &r.w, &Default::default()).map_err(err)?
            ),
        })),
    );
    Ok(rows)
}

/// A refined plan in a row's details: admissible, the rounds (each change and what started it),
/// the work, `size` (intervals or RK4 steps of the final problem), the objective and the final
/// verifier report.
fn refined_details<P>(plan: &bahn_ocp::AdmissiblePlan<P>, size: usize) -> serde_json::Value {
    let history: Vec<String> = plan
        .history
        .iter()
        .map(|h| {
            format!(
                "{:?} after {} {:.1e}",
                h.change, h.worst.kind, h.worst.worst
            )
        })
        .collect();
    json!({
        "admissible": plan.is_admissible(), "rounds": plan.rounds, "history": history,
        "total_iterations": plan.total_iterations, "solve_time_s": plan.solve_time,
        "size": size, "objective": plan.result.objective,
        "verifier": verifier_details(&plan.report),
    })
}

/// A verifier report in a row's details: the largest value per kind, the worst kind and its
/// value (a state-space or single-shooting solution: integration error and open-loop terminal
/// miss included, see `bahn_ocp::verify_state_space`).
fn verifier_details(report: &bahn_ocp::VerificationReport) -> serde_json::Value {
    let per_kind: serde_json::Map<String, serde_json::Value> = report
        .violations
        .iter()
        .map(|v| (v.kind.clone(), json!(v.worst)))
        .collect();
    json!({
        "per_kind": per_kind,
        "worst_kind": report.worst().map(|v| v.kind.clone()),
        "worst_violation": report.worst().map(|v| v.worst),
        "admissible": report.admissible,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_peer_run_is_no_reference() {
        let ok = json!({ "success": true, "status": "Solve_Succeeded", "T": 1.0 });
        let failed = json!({ "success": false, "status": "Infeasible_Problem_Detected" });
        assert!(peer(&ok, "ok").is_ok());
        assert!(peer(&failed, "failed").is_err());
        assert!(peer(&json!({ "T": 1.0 }), "unmarked").is_err());
    }

    #[test]
    fn the_peer_must_have_solved_the_same_problem() {
        let r = json!({ "q_b": [2.0, -1.0] });
        assert!(same_data(&r, "q_b", &[2.0, -1.0]).is_ok());
        assert!(same_data(&r, "q_b", &[2.05, -1.0]).is_err());
        assert!(same_data(&r, "q_b", &[2.0]).is_err());
        assert!(same_data(&r, "q_a", &[2.0, -1.0]).is_err());
    }

    #[test]
    fn the_gap_row_fails_unless_the_gap_shrinks() {
        let row = |gaps: &[f64]| gap_shrink_row("ur5e", &[10, 20, 40], gaps);
        assert!(row(&[0.057, 0.009, 0.002]).pass());
        assert_eq!(row(&[0.057, 0.009, 0.002]).case, "ur5e_p2p_gap_shrinks");
        assert!(!row(&[0.057, 0.009, 0.0091]).pass());
        assert!(!row(&[0.009, 0.057, 0.002]).pass());
        assert!(!row(&[0.057, f64::NAN, 0.002]).pass());
        assert!(!row(&[0.057]).pass());
    }
}
