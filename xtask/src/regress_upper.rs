//! Regression cases of the layers above bahn-bspline: bahn-nlp and bahn-dynamics.

use crate::regress::{Row, err, numbers, same_len, worse};
use bahn_dynamics::simulate::{Integrator, SimulationSettings, ZeroTorque, simulate};
use bahn_dynamics::{DynamicModel, InertiaCheck, RigidInertia, Workspace};
use bahn_kinematics::{ChainBuilder, KinematicModel};
use bahn_nlp::dual::{BlockProblem, DenseBlock, num_dual::DualNum};
use bahn_nlp::{Settings, SolveStatus, Solver};
use nalgebra::{Isometry3, Matrix3, Vector3};

/// Thesis example (2.1.28): min (w0+1)² + (w1−2)² s.t. −w0 + p ≤ 0, 2w0 + w1 − 6 ≤ 0.
struct ThesisObjective;
impl DenseBlock<2> for ThesisObjective {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 2], _: &[f64], o: &mut [T]) {
        o[0] = (w[0] + 1.0) * (w[0] + 1.0) + (w[1] - 2.0) * (w[1] - 2.0);
    }
}
struct ThesisConstraints;
impl DenseBlock<2> for ThesisConstraints {
    fn num_outputs(&self) -> usize {
        2
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 2], p: &[f64], o: &mut [T]) {
        o[0] = -w[0] + p[0];
        o[1] = w[0] * 2.0 + w[1] - 6.0;
    }
}

/// The thesis' parametric example at p = 2.5: published w = (2.5, 1), λ = (11, 2).
pub fn nlp_thesis_example() -> Result<Vec<Row>, String> {
    let mut problem = BlockProblem::new(2, 1);
    problem
        .add_objective(ThesisObjective, [0, 1])
        .map_err(err)?;
    problem
        .add_constraint(
            ThesisConstraints,
            [0, 1],
            &[f64::NEG_INFINITY; 2],
            &[0.0; 2],
        )
        .map_err(err)?;
    let mut solver = Solver::new(&problem, Settings::default()).map_err(err)?;
    solver.set_parameters(&[2.5]).map_err(err)?;
    let r = solver.solve(&problem);
    if r.status != SolveStatus::Solved {
        return Err(format!("thesis example not solved: {:?}", r.status));
    }
    let case = "nlp/thesis-2.1.28";
    Ok(vec![
        Row::new(case, "w1* at p = 2.5", r.w[0], 2.5, 1e-7),
        Row::new(case, "w2* at p = 2.5", r.w[1], 1.0, 1e-7),
        Row::new(case, "lambda1* at p = 2.5", r.lambda[0], 11.0, 1e-6),
        Row::new(case, "lambda2* at p = 2.5", r.lambda[1], 2.0, 1e-6),
    ])
}

/// Hock–Schittkowski 71: min x1 x4 (x1 + x2 + x3) + x3 s.t. x1x2x3x4 ≥ 25, Σx² = 40, 1 ≤ x ≤ 5.
struct Hs071Objective;
impl DenseBlock<4> for Hs071Objective {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 4], _: &[f64], o: &mut [T]) {
        o[0] = x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2];
    }
}
struct Hs071Constraints;
impl DenseBlock<4> for Hs071Constraints {
    fn num_outputs(&self) -> usize {
        2
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 4], _: &[f64], o: &mut [T]) {
        o[0] = x[0] * x[1] * x[2] * x[3];
        o[1] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3];
    }
}

/// HS071 from the standard start (1, 5, 5, 1): published optimum 17.0140173 (Hock &
/// Schittkowski 1981; the criterion is 1e-6 relative), reached by Ipopt in 8
/// iterations.
pub fn nlp_hs071() -> Result<Vec<Row>, String> {
    let mut problem = BlockProblem::new(4, 0);
    for i in 0..4 {
        problem.set_bounds(i, 1.0, 5.0).map_err(err)?;
    }
    problem
        .set_initial_point(&[1.0, 5.0, 5.0, 1.0])
        .map_err(err)?;
    problem
        .add_objective(Hs071Objective, [0, 1, 2, 3])
        .map_err(err)?;
    problem
        .add_constraint(
            Hs071Constraints,
            [0, 1, 2, 3],
            &[25.0, 40.0],
            &[f64::INFINITY, 40.0],
        )
        .map_err(err)?;
    let mut solver = Solver::new(&problem, Settings::default()).map_err(err)?;
    let r = solver.solve(&problem);
    if r.status != SolveStatus::Solved {
        return Err(format!("HS071 not solved: {:?}", r.status));
    }
    Ok(vec![
        Row::new(
            "nlp/hs071",
            "optimal objective",
            r.objective,
            17.0140173,
            1e-6 * 17.0140173,
        ),
        Row::new(
            "nlp/hs071",
            "iterations (Ipopt: 8)",
            r.iterations as f64,
            8.0,
            0.0,
        ),
    ])
}

/// RNEA and CRBA of the Panda against Pinocchio 4.1.0 (the reference data the dynamics tests
/// use), worst relative deviation over its 10 samples.
pub fn dynamics_pinocchio_panda() -> Result<Vec<Row>, String> {
    let text = include_str!("../../crates/dynamics/tests/data/panda.json");
    let reference: serde_json::Value = serde_json::from_str(text).map_err(err)?;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots/panda.urdf");
    let kin = KinematicModel::from_urdf_file(path, "base", "fer_link8").map_err(err)?;
    let model = DynamicModel::with_check(kin, InertiaCheck::SemiDefinite).map_err(err)?;
    let mut ws = Workspace::new(&model);
    let (mut worst_rnea, mut worst_mass) = (0.0f64, 0.0f64);
    let samples = panda_samples(&reference)?;
    for s in samples {
        let (q, qd, qdd) = (
            numbers(&s["q"], "q")?,
            numbers(&s["qd"], "qd")?,
            numbers(&s["qdd"], "qdd")?,
        );
        let mut tau = vec![0.0; model.dof()];
        model.rnea(&mut ws, &q, &qd, &qdd, &mut tau).map_err(err)?;
        let expected = numbers(&s["tau_rnea"], "tau_rnea")?;
        same_len("Panda RNEA", tau.len(), expected.len())?;
        let scale = 1.0 + expected.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (a, b) in tau.iter().zip(&expected) {
            worst_rnea = worse(worst_rnea, (a - b).abs() / scale);
        }
        let m = model.mass_matrix(&mut ws, &q).map_err(err)?;
        let rows = s["mass_matrix"].as_array().ok_or("no mass matrix")?;
        same_len("Panda mass matrix rows", m.nrows(), rows.len())?;
        for (i, row) in rows.iter().enumerate() {
            let row = numbers(row, "mass_matrix")?;
            same_len("Panda mass matrix columns", m.ncols(), row.len())?;
            for (j, v) in row.iter().enumerate() {
                worst_mass = worse(worst_mass, (m[(i, j)] - v).abs() / (1.0 + v.abs()));
            }
        }
    }
    Ok(vec![
        Row::new(
            "dynamics/pinocchio",
            "Panda RNEA: worst rel. deviation",
            worst_rnea,
            0.0,
            1e-9,
        ),
        Row::new(
            "dynamics/pinocchio",
            "Panda CRBA: worst rel. deviation",
            worst_mass,
            0.0,
            1e-9,
        ),
    ])
}

/// A physical pendulum (1 kg, centre of mass 0.4 m from the pivot, I_c = 0.02 kg m²) released
/// at θ0 = 0.01 rad: the time of its first zero crossing is a quarter of the period
/// 2π √(I_pivot / (m g l)) · (1 + θ0²/16 + O(θ0⁴)).
pub fn dynamics_pendulum_period() -> Result<Vec<Row>, String> {
    let kin = ChainBuilder::new("pendulum")
        .revolute("pivot", Isometry3::identity(), Vector3::y())
        .build()
        .map_err(err)?;
    let (m, l, ic) = (1.0, 0.4, 0.02);
    let bob = RigidInertia::new(
        m,
        Vector3::new(0.0, 0.0, -l),
        Matrix3::from_diagonal_element(ic),
    )
    .map_err(err)?;
    let model = DynamicModel::with_inertias(kin, &[bob]).map_err(err)?;
    let settings = SimulationSettings {
        duration: 0.5,
        integrator: Integrator::Rk4 { step: 1e-5 },
        drives: None,
    };
    let traj = simulate(&model, &[0.01], &[0.0], &mut ZeroTorque, &settings).map_err(err)?;
    let times = traj.times();
    let mut crossing = f64::NAN;
    for k in 1..times.len() {
        let (a, b) = (traj.positions(k - 1)[0], traj.positions(k)[0]);
        if a > 0.0 && b <= 0.0 {
            crossing = times[k - 1] + (times[k] - times[k - 1]) * a / (a - b);
            break;
        }
    }
    let theta0: f64 = 0.01;
    let period = 2.0
        * std::f64::consts::PI
        * ((ic + m * l * l) / (m * 9.81 * l)).sqrt()
        * (1.0 + theta0 * theta0 / 16.0);
    Ok(vec![Row::new(
        "dynamics/pendulum",
        "first zero crossing = T/4 [s]",
        crossing,
        period / 4.0,
        1e-8 * period,
    )])
}

/// The SCARA4 end effector at the benchmark's initial configuration q0 = (−0.5, 1.0, 1.2, 1.1):
/// the specification gives (0.34656, 0.34775) m (5 digits).
pub fn kinematics_scara4_tip() -> Result<Vec<Row>, String> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots/scara4.urdf");
    let model = KinematicModel::from_urdf_file(path, "base_link", "ee").map_err(err)?;
    let pose = model
        .tip_pose(&[-0.5, 1.0, 1.2, 1.1])
        .map_err(err)?
        .to_isometry();
    let p = pose.translation.vector;
    Ok(vec![
        Row::new(
            "kinematics/scara4",
            "EE x at q0 [m] (spec, 5 digits)",
            p.x,
            0.34656,
            5e-6,
        ),
        Row::new(
            "kinematics/scara4",
            "EE y at q0 [m] (spec, 5 digits)",
            p.y,
            0.34775,
            5e-6,
        ),
    ])
}

/// The Panda's geometric Jacobian against Pinocchio 4.1.0 (rows (ω, v) here; the reference
/// stores linear and angular rows separately), worst absolute deviation over 10 samples.
pub fn kinematics_pinocchio_panda() -> Result<Vec<Row>, String> {
    let text = include_str!("../../crates/dynamics/tests/data/panda.json");
    let reference: serde_json::Value = serde_json::from_str(text).map_err(err)?;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots/panda.urdf");
    let model = KinematicModel::from_urdf_file(path, "base", "fer_link8").map_err(err)?;
    let mut ws = bahn_kinematics::Workspace::new(&model);
    let mut worst = 0.0f64;
    for s in panda_samples(&reference)? {
        model
            .forward_kinematics(&mut ws, &numbers(&s["q"], "q")?)
            .map_err(err)?;
        let j = ws.jacobian();
        for (offset, key) in [(3, "jacobian_linear"), (0, "jacobian_angular")] {
            let rows = s[key].as_array().ok_or("no jacobian")?;
            same_len(key, 3, rows.len())?;
            for (r, row) in rows.iter().enumerate() {
                let row = numbers(row, key)?;
                same_len(key, j.ncols(), row.len())?;
                for (c, v) in row.iter().enumerate() {
                    worst = worse(worst, (j[(offset + r, c)] - v).abs());
                }
            }
        }
    }
    Ok(vec![Row::new(
        "kinematics/pinocchio",
        "Panda geometric J: worst abs. deviation",
        worst,
        0.0,
        1e-9,
    )])
}

/// The samples of the Panda reference data: an error when there are none (every worst
/// deviation would stay 0).
fn panda_samples(reference: &serde_json::Value) -> Result<&Vec<serde_json::Value>, String> {
    match reference["samples"].as_array() {
        Some(samples) if !samples.is_empty() => Ok(samples),
        _ => Err("the Panda reference data has no samples".into()),
    }
}
