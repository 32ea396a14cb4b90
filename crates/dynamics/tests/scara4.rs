//! The drive model on the SCARA4 of the benchmark specification (robots/scara4.urdf +
//! robots/scara4.drives.toml) against a hand-derived planar Lagrange model in absolute link
//! angles θ = S q:
//!
//! `M_θ,jk = Σ_i m_i a_ij a_ik cos(θ_j − θ_k) + δ_jk m_j l_j²/12`,
//! `h_j = Σ_k (Σ_i m_i a_ij a_ik) sin(θ_j − θ_k) θ̇_k²`, with `a_ij = l_j` (j < i), `l_i/2` (j = i),
//!
//! `τ = Sᵀ (M_θ S q̈ + h) + diag(i_g² J_m) q̈ + d ∘ q̇ + c ∘ tanh(q̇ / 0.01)`.

use bahn_dynamics::{DynamicModel, FrictionMode, Workspace};

const L: [f64; 4] = [0.30, 0.30, 0.30, 0.15];
const M: [f64; 4] = [0.8, 0.6, 0.4, 0.2];
const GEAR: [f64; 4] = [50.0, 50.0, 30.0, 30.0];
const ROTOR: [f64; 4] = [3.3e-6, 3.3e-6, 1.5e-6, 1.5e-6];
const DAMPING: [f64; 4] = [0.5, 0.5, 0.2, 0.2];
const COULOMB: [f64; 4] = [0.3, 0.3, 0.1, 0.1];

fn scara() -> DynamicModel {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots");
    let mut model =
        DynamicModel::from_urdf_file(format!("{dir}/scara4.urdf"), "base_link", "ee").unwrap();
    model
        .load_drive_file(format!("{dir}/scara4.drives.toml"))
        .unwrap();
    model
}

fn hand_torques(q: &[f64; 4], qd: &[f64; 4], qdd: &[f64; 4]) -> [f64; 4] {
    let mut theta = [0.0; 4];
    let mut thetad = [0.0; 4];
    let mut thetadd = [0.0; 4];
    let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
    for i in 0..4 {
        a += q[i];
        b += qd[i];
        c += qdd[i];
        theta[i] = a;
        thetad[i] = b;
        thetadd[i] = c;
    }
    let arm = |i: usize, j: usize| -> f64 {
        if j < i {
            L[j]
        } else if j == i {
            L[i] / 2.0
        } else {
            0.0
        }
    };
    let coupling =
        |j: usize, k: usize| -> f64 { (0..4).map(|i| M[i] * arm(i, j) * arm(i, k)).sum() };
    // Generalized forces conjugate to the absolute angles.
    let mut q_theta = [0.0; 4];
    for j in 0..4 {
        let mut v = M[j] * L[j] * L[j] / 12.0 * thetadd[j];
        for k in 0..4 {
            let ajk = coupling(j, k);
            v += ajk * (theta[j] - theta[k]).cos() * thetadd[k]
                + ajk * (theta[j] - theta[k]).sin() * thetad[k].powi(2);
        }
        q_theta[j] = v;
    }
    // τ = Sᵀ Q_θ: joint i moves all links j ≥ i.
    let mut tau = [0.0; 4];
    for i in 0..4 {
        tau[i] = (i..4).map(|j| q_theta[j]).sum::<f64>()
            + GEAR[i] * GEAR[i] * ROTOR[i] * qdd[i]
            + DAMPING[i] * qd[i]
            + COULOMB[i] * (qd[i] / 0.01).tanh();
    }
    tau
}

#[test]
fn joint_and_motor_torques_match_the_hand_derived_model() {
    let model = scara();
    let mut ws = Workspace::new(&model);
    let states: [([f64; 4], [f64; 4], [f64; 4]); 4] = [
        ([-0.5, 1.0, 1.2, 1.1], [0.0; 4], [0.0; 4]),
        (
            [0.3, -0.7, 1.4, -1.2],
            [1.0, -2.0, 0.5, 3.0],
            [10.0, -5.0, 20.0, -30.0],
        ),
        (
            [1.6, 1.6, -1.6, 0.0],
            [-2.5, 2.5, -5.8, 5.8],
            [40.0, 40.0, -80.0, 80.0],
        ),
        (
            [0.0, 0.0, 0.0, 0.0],
            [0.005, -0.003, 0.0, 0.02],
            [1.0, 2.0, 3.0, 4.0],
        ),
    ];
    for (q, qd, qdd) in states {
        let expected = hand_torques(&q, &qd, &qdd);
        let mut tau = [0.0; 4];
        model
            .joint_torques(&mut ws, &q, &qd, &qdd, FrictionMode::Smooth, &mut tau)
            .unwrap();
        let mut mot = [0.0; 4];
        model
            .motor_torques(&mut ws, &q, &qd, &qdd, FrictionMode::Smooth, &mut mot)
            .unwrap();
        for i in 0..4 {
            assert!(
                (tau[i] - expected[i]).abs() < 1e-12 * (1.0 + expected[i].abs()),
                "joint {i}: {} vs {}",
                tau[i],
                expected[i]
            );
            assert!((mot[i] - expected[i] / GEAR[i]).abs() < 1e-12, "motor {i}");
        }
    }
}

#[test]
fn drive_limits_and_reflected_inertia_match_the_specification() {
    let model = scara();
    let max_joint_torque = [16.8, 16.8, 4.26, 4.26];
    let reflected = [8.25e-3, 8.25e-3, 1.35e-3, 1.35e-3];
    for i in 0..4 {
        let d = model.drives()[i];
        assert!((d.max_motor_torque * d.gear_ratio - max_joint_torque[i]).abs() < 1e-12);
        assert!((d.gear_ratio * d.gear_ratio * d.rotor_inertia - reflected[i]).abs() < 1e-15);
        assert_eq!(model.friction()[i].viscous, DAMPING[i]);
        assert_eq!(model.friction()[i].coulomb, COULOMB[i]);
        assert_eq!(model.friction()[i].smoothing, 0.01);
    }
}

#[test]
fn torque_rates_match_time_differences_along_a_trajectory() {
    let model = scara();
    // q(t) = a + b sin(ω t) per joint, with its derivatives.
    let state = |t: f64| {
        let mut x = [[0.0; 4]; 4];
        for i in 0..4 {
            let (a, b, w) = (
                0.2 * i as f64 - 0.3,
                0.4 + 0.1 * i as f64,
                1.5 + 0.5 * i as f64,
            );
            let s = (w * t).sin();
            let c = (w * t).cos();
            x[0][i] = a + b * s;
            x[1][i] = b * w * c;
            x[2][i] = -b * w * w * s;
            x[3][i] = -b * w * w * w * c;
        }
        x
    };
    for &t in &[0.1, 0.7, 1.3] {
        let x = state(t);
        let (mut tau, mut rate) = ([0.0; 4], [0.0; 4]);
        model
            .joint_torque_rates(
                &x[0],
                &x[1],
                &x[2],
                &x[3],
                FrictionMode::Smooth,
                &mut tau,
                &mut rate,
            )
            .unwrap();
        let h = 1e-6;
        let mut ws = Workspace::new(&model);
        let (xp, xm) = (state(t + h), state(t - h));
        let (mut tp, mut tm) = ([0.0; 4], [0.0; 4]);
        model
            .joint_torques(
                &mut ws,
                &xp[0],
                &xp[1],
                &xp[2],
                FrictionMode::Smooth,
                &mut tp,
            )
            .unwrap();
        model
            .joint_torques(
                &mut ws,
                &xm[0],
                &xm[1],
                &xm[2],
                FrictionMode::Smooth,
                &mut tm,
            )
            .unwrap();
        for i in 0..4 {
            let fd = (tp[i] - tm[i]) / (2.0 * h);
            assert!(
                (fd - rate[i]).abs() < 1e-5 * (1.0 + fd.abs()),
                "t {t} joint {i}: fd {fd} vs {}",
                rate[i]
            );
        }
    }
}

#[test]
fn resimulating_planned_torques_with_the_drive_model_tracks_the_plan() {
    use bahn_dynamics::simulate::{Integrator, SampledTorque, SimulationSettings, simulate};
    // A smooth planned motion, its torques from the drive model (exact friction) sampled at
    // 1 kHz, then simulated forward with the same model: the motion must be reproduced up to
    // the error of the linear torque interpolation.
    let model = scara();
    let plan = |t: f64| {
        let mut x = [[0.0; 4]; 3];
        for i in 0..4 {
            let w = 2.0 + i as f64;
            x[0][i] = 0.3 * (w * t).sin();
            x[1][i] = 0.3 * w * (w * t).cos();
            x[2][i] = -0.3 * w * w * (w * t).sin();
        }
        x
    };
    let mut ws = Workspace::new(&model);
    let (mut times, mut torques) = (Vec::new(), Vec::new());
    for k in 0..=500 {
        let t = k as f64 * 1e-3;
        let x = plan(t);
        let mut tau = [0.0; 4];
        model
            .joint_torques(&mut ws, &x[0], &x[1], &x[2], FrictionMode::Smooth, &mut tau)
            .unwrap();
        times.push(t);
        torques.extend_from_slice(&tau);
    }
    let mut input = SampledTorque::new(4, times, torques).unwrap();
    let settings = SimulationSettings {
        duration: 0.5,
        integrator: Integrator::DormandPrince {
            relative: 1e-10,
            absolute: 1e-12,
            max_steps: 1_000_000,
        },
        drives: Some(FrictionMode::Smooth),
    };
    let start = plan(0.0);
    let traj = simulate(&model, &start[0], &start[1], &mut input, &settings).unwrap();
    let end = plan(0.5);
    let error = traj
        .final_positions()
        .iter()
        .zip(&end[0])
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(error < 1e-4, "tracking error {error:e} rad");
}
