//! Worked example 1: the 7-joint Panda arm moves its tip along a straight line with a fixed
//! orientation, its one redundant degree of freedom resolved by generalized nullspace
//! augmentation (GNA, thesis Section 3.5) at jerk level.
//!
//! 1. Forward kinematics at a start configuration gives the start pose; the goal pose is the
//!    same orientation 0.2 m along y and 0.1 m lower.
//! 2. Iterative inverse kinematics finds one configuration at the goal (for reference).
//! 3. Along the line, the tip follows `p(t) = p₀ + s(t) (p₁ − p₀)` with the rest-to-rest
//!    quintic `s(t)` over `T = 1 s`. The task velocity and its first two derivatives are
//!    exact, and `gna_motion` turns them into `q̇`, `q̈`, `q⃛`. The joints are integrated
//!    with third-order Taylor steps of 1 ms. This runs twice: with no self-motion
//!    (`γ = 0`, the minimum-norm motion) and with a constant self-motion `γ = 3`. Both
//!    keep the tip on the line, but the joints take different paths.
//!
//! `cargo run --release -p bahn-kinematics --example 01_panda_line_gna`

use bahn_kinematics::nalgebra::{DVector, Vector3};
use bahn_kinematics::{IkSettings, KinematicModel, NullspaceBasis, Pose, Task, Workspace};

/// The rest-to-rest quintic `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵` on `τ = t/T` and its first three
/// time derivatives.
fn quintic(t: f64, duration: f64) -> [f64; 4] {
    let tau = (t / duration).clamp(0.0, 1.0);
    let (t2, t3) = (tau * tau, tau * tau * tau);
    [
        t3 * (10.0 - 15.0 * tau + 6.0 * t2),
        30.0 * t2 * (1.0 - tau) * (1.0 - tau) / duration,
        60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / duration.powi(2),
        60.0 * (1.0 - 6.0 * tau + 6.0 * t2) / duration.powi(3),
    ]
}

/// The task velocity `V = (ω, v)` and its derivatives up to `V̈` at `t` (ω = 0: the
/// orientation is held).
fn task_levels(t: f64, duration: f64, d: &Vector3<f64>) -> Vec<DVector<f64>> {
    let s = quintic(t, duration);
    (1..4)
        .map(|k| {
            let v = d * s[k];
            DVector::from_vec(vec![0.0, 0.0, 0.0, v.x, v.y, v.z])
        })
        .collect()
}

struct Run {
    q: Vec<f64>,
    line_deviation: f64,
    orientation_drift: f64,
    travel: Vec<f64>,
}

/// Integrates the GNA motion from `q0` with the constant nullspace weight `gamma`.
fn follow_line(
    panda: &KinematicModel,
    q0: &[f64],
    start: &Pose<f64>,
    goal: &Pose<f64>,
    duration: f64,
    gamma: f64,
) -> bahn_kinematics::Result<Run> {
    let mut ws = Workspace::<f64>::new(panda);
    let d = goal.position - start.position;
    let steps = 1000;
    let dt = duration / steps as f64;
    let mut q = DVector::from_column_slice(q0);
    let gammas = [
        DVector::from_element(1, gamma),
        DVector::zeros(1),
        DVector::zeros(1),
    ];
    let (mut line_deviation, mut orientation_drift) = (0.0_f64, 0.0_f64);
    let mut travel = vec![0.0; q0.len()];
    for k in 0..steps {
        let t = k as f64 * dt;
        let levels = task_levels(t, duration, &d);
        let m = panda.gna_motion(
            &mut ws,
            &Task::Pose,
            &NullspaceBasis::CrossProduct,
            &q,
            &levels,
            &gammas,
        )?;
        let step = &m[0] * dt + &m[1] * (dt * dt / 2.0) + &m[2] * (dt * dt * dt / 6.0);
        for (tr, s) in travel.iter_mut().zip(step.iter()) {
            *tr += s.abs();
        }
        q += step;
        // distance of the tip from where the line says it should be at t + dt
        let pose = panda.tip_pose(q.as_slice())?;
        let s = quintic(t + dt, duration)[0];
        line_deviation = line_deviation.max((pose.position - (start.position + d * s)).norm());
        orientation_drift = orientation_drift.max((pose.rotation - start.rotation).amax());
    }
    Ok(Run {
        q: q.as_slice().to_vec(),
        line_deviation,
        orientation_drift,
        travel,
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/panda.urdf");
    let panda = KinematicModel::from_urdf_file(path, "base", "fer_link8")?;
    let q0 = [0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8];
    let start = panda.tip_pose(&q0)?;
    let mut goal = start;
    goal.position += Vector3::new(0.0, 0.2, -0.1);
    println!(
        "Panda, {} joints; start tip at {:.4?} m, goal 0.2 m along y and 0.1 m lower",
        panda.dof(),
        start.position.as_slice()
    );

    // Inverse kinematics of the goal pose from the start configuration.
    let ik = panda.inverse_kinematics(&Task::Pose, &goal, &q0, &IkSettings::default())?;
    println!(
        "IK to the goal: converged {}, {} iterations from {} start(s), residual {:.1e}\n  q = {:.4?}",
        ik.converged, ik.iterations, ik.starts, ik.error, ik.q
    );
    if !ik.converged {
        return Err("the goal pose is not reachable from this start".into());
    }

    // The straight line, twice: minimum-norm motion and a constant self-motion.
    let duration = 1.0;
    let (lower, upper) = (panda.lower_limits(), panda.upper_limits());
    for gamma in [0.0, 3.0] {
        let run = follow_line(&panda, &q0, &start, &goal, duration, gamma)?;
        let end = panda.tip_pose(&run.q)?;
        let margin = run
            .q
            .iter()
            .zip(lower.iter().zip(&upper))
            .map(|(q, (l, u))| (q - l).min(u - q))
            .fold(f64::INFINITY, f64::min);
        println!(
            "\nline in T = {duration} s by GNA at jerk level, nullspace weight γ = {gamma}:\n  \
             largest distance from the line {:.1e} m, orientation drift {:.1e}, \
             goal missed by {:.1e} m\n  joint travel (rad) {:.3?}\n  final q {:.4?}, \
             smallest joint-limit margin {:.3} rad",
            run.line_deviation,
            run.orientation_drift,
            (end.position - goal.position).norm(),
            run.travel,
            run.q,
            margin
        );
        if run.line_deviation > 1e-5 {
            return Err(format!("the tip left the line by {:.1e} m", run.line_deviation).into());
        }
    }
    Ok(())
}
