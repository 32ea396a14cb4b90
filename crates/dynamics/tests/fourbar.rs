//! Appendix B: a planar four-bar linkage (crank 0.3 m, coupler 1.0 m, rocker 0.8 m, ground
//! 1.0 m) modelled as an open 3R chain plus the loop-closure constraint "tip of the rocker at
//! the ground pivot" (2 equations), swinging under gravity.

use bahn_dynamics::constraints::{ConstrainedSystem, HolonomicConstraints};
use bahn_dynamics::simulate::{Integrator, SimulationSettings, ZeroTorque, simulate_constrained};
use bahn_dynamics::{DynamicModel, RigidInertia, Workspace};
use bahn_kinematics::ChainBuilder;
use nalgebra::{Isometry3, Matrix3, RealField, Vector3};

const A: f64 = 0.3;
const B: f64 = 1.0;
const C: f64 = 0.8;
const D: f64 = 1.0;

struct LoopClosure;

impl HolonomicConstraints for LoopClosure {
    fn count(&self) -> usize {
        2
    }
    fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]) {
        let c = |x: f64| -> T { nalgebra::convert(x) };
        let (t1, t2, t3) = (q[0], q[0] + q[1], q[0] + q[1] + q[2]);
        g[0] = c(A) * t1.cos() + c(B) * t2.cos() + c(C) * t3.cos() - c(D);
        g[1] = c(A) * t1.sin() + c(B) * t2.sin() + c(C) * t3.sin();
    }
}

fn rod(mass: f64, length: f64) -> RigidInertia {
    let i = mass * length * length / 12.0;
    RigidInertia::new(
        mass,
        Vector3::new(length / 2.0, 0.0, 0.0),
        Matrix3::from_diagonal(&Vector3::new(1e-6, i, i)),
    )
    .unwrap()
}

fn model() -> DynamicModel {
    let kin = ChainBuilder::new("four-bar as open chain")
        .revolute("crank", Isometry3::identity(), Vector3::z())
        .revolute("coupler", Isometry3::translation(A, 0.0, 0.0), Vector3::z())
        .revolute("rocker", Isometry3::translation(B, 0.0, 0.0), Vector3::z())
        .build()
        .unwrap();
    let mut model =
        DynamicModel::with_inertias(kin, &[rod(0.5, A), rod(1.0, B), rod(0.8, C)]).unwrap();
    model.set_gravity(Vector3::new(0.0, -9.81, 0.0)).unwrap();
    model
}

/// A consistent state: crank angle q1, the upper assembly branch, crank rate qd1.
fn consistent_state(q1: f64, qd1: f64) -> ([f64; 3], [f64; 3]) {
    let p = (A * q1.cos(), A * q1.sin());
    let (dx, dy) = (D - p.0, -p.1);
    let dist = (dx * dx + dy * dy).sqrt();
    // Intersection of the circles |X − P| = B and |X − G| = C.
    let along = (B * B - C * C + dist * dist) / (2.0 * dist);
    let h = (B * B - along * along).sqrt();
    let (ux, uy) = (dx / dist, dy / dist);
    let x = (p.0 + along * ux - h * uy, p.1 + along * uy + h * ux);
    let theta2 = (x.1 - p.1).atan2(x.0 - p.0);
    let theta3 = (0.0 - x.1).atan2(D - x.0);
    let q = [q1, theta2 - q1, theta3 - theta2];
    // Velocities from A q̇ = 0 with q̇1 given (2×2 solve, Cramer).
    let (s1, s12, s123) = (q[0].sin(), (q[0] + q[1]).sin(), theta3.sin());
    let (c1, c12, c123) = (q[0].cos(), (q[0] + q[1]).cos(), theta3.cos());
    let a = [
        [
            -(A * s1 + B * s12 + C * s123),
            -(B * s12 + C * s123),
            -C * s123,
        ],
        [A * c1 + B * c12 + C * c123, B * c12 + C * c123, C * c123],
    ];
    let (r0, r1) = (-a[0][0] * qd1, -a[1][0] * qd1);
    let det = a[0][1] * a[1][2] - a[0][2] * a[1][1];
    let qd2 = (r0 * a[1][2] - a[0][2] * r1) / det;
    let qd3 = (a[0][1] * r1 - r0 * a[1][1]) / det;
    (q, [qd1, qd2, qd3])
}

fn max_drift(
    system: &ConstrainedSystem<'_, LoopClosure>,
    q0: &[f64; 3],
    qd0: &[f64; 3],
    duration: f64,
) -> (f64, f64) {
    let settings = SimulationSettings {
        duration,
        integrator: Integrator::DormandPrince {
            relative: 1e-9,
            absolute: 1e-11,
            max_steps: 2_000_000,
        },
        drives: None,
    };
    let traj = simulate_constrained(system, q0, qd0, &mut ZeroTorque, &settings).unwrap();
    let model = system.model();
    let mut ws = Workspace::new(model);
    let energy = |ws: &mut Workspace<f64>, q: &[f64], qd: &[f64]| {
        model.kinetic_energy(ws, q, qd).unwrap() + model.potential_energy(ws, q).unwrap()
    };
    let e0 = energy(&mut ws, q0, qd0);
    let (mut drift, mut energy_drift) = (0.0f64, 0.0f64);
    let mut g = [0.0; 2];
    for k in 0..traj.times().len() {
        system.residual(traj.positions(k), &mut g).unwrap();
        drift = drift.max(g[0].abs().max(g[1].abs()));
        energy_drift =
            energy_drift.max((energy(&mut ws, traj.positions(k), traj.velocities(k)) - e0).abs());
    }
    (drift, energy_drift)
}

#[test]
fn constrained_equations_of_motion_hold() {
    let model = model();
    let system = ConstrainedSystem::new(&model, LoopClosure, 0.0, 0.0).unwrap();
    let (q, qd) = consistent_state(1.0, 2.0);
    let mut ws = system.workspace();
    let (mut qdd, mut lambda) = ([0.0; 3], [0.0; 2]);
    system
        .accelerations(&mut ws, &q, &qd, &[0.0; 3], &mut qdd, &mut lambda)
        .unwrap();
    // Top row of (B.1.7): M q̈ + h = τ + Aᵀ λ, with A by central differences of g.
    let mut dws = Workspace::new(&model);
    let mut tau = [0.0; 3];
    model.rnea(&mut dws, &q, &qd, &qdd, &mut tau).unwrap();
    let h = 1e-6;
    let jac = |q: &[f64; 3]| {
        let mut a = [[0.0; 3]; 2];
        for k in 0..3 {
            let (mut qp, mut qm) = (*q, *q);
            qp[k] += h;
            qm[k] -= h;
            let (mut gp, mut gm) = ([0.0; 2], [0.0; 2]);
            LoopClosure.evaluate(&qp, &mut gp);
            LoopClosure.evaluate(&qm, &mut gm);
            for r in 0..2 {
                a[r][k] = (gp[r] - gm[r]) / (2.0 * h);
            }
        }
        a
    };
    let a = jac(&q);
    for i in 0..3 {
        let at_lambda = a[0][i] * lambda[0] + a[1][i] * lambda[1];
        assert!(
            (tau[i] - at_lambda).abs() < 1e-6 * (1.0 + tau[i].abs()),
            "row {i}: {} vs {at_lambda}",
            tau[i]
        );
    }
    // Bottom row: d²g/dt² = A q̈ + Ȧ q̇ = 0, with Ȧ q̇ by differences of A along q̇.
    let (mut qp, mut qm) = (q, q);
    for k in 0..3 {
        qp[k] += 1e-5 * qd[k];
        qm[k] -= 1e-5 * qd[k];
    }
    let (ap, am) = (jac(&qp), jac(&qm));
    for r in 0..2 {
        let adot_qd: f64 = (0..3).map(|k| (ap[r][k] - am[r][k]) / 2e-5 * qd[k]).sum();
        let a_qdd: f64 = (0..3).map(|k| a[r][k] * qdd[k]).sum();
        assert!(
            (a_qdd + adot_qd).abs() < 1e-4,
            "constraint acceleration {r}: {}",
            a_qdd + adot_qd
        );
    }
}

#[test]
fn baumgarte_keeps_the_drift_small_and_ideal_constraints_conserve_energy() {
    let model = model();
    let (q0, qd0) = consistent_state(1.0, 2.0);
    let free = ConstrainedSystem::new(&model, LoopClosure, 0.0, 0.0).unwrap();
    let stabilized = ConstrainedSystem::new(&model, LoopClosure, 10.0, 10.0).unwrap();
    let (drift_free, energy_free) = max_drift(&free, &q0, &qd0, 5.0);
    let (drift_stab, energy_stab) = max_drift(&stabilized, &q0, &qd0, 5.0);
    eprintln!(
        "four-bar over 5 s: drift {drift_free:.2e} m without, {drift_stab:.2e} m with Baumgarte; energy drift {energy_free:.2e} / {energy_stab:.2e} J"
    );
    // The stated bound: with Baumgarte (α = β = 10 1/s) the loop stays closed to 1e-8 m.
    assert!(drift_stab < 1e-8, "drift with Baumgarte {drift_stab:e} m");
    assert!(
        drift_stab <= drift_free,
        "stabilization must not increase the drift"
    );
    // Ideal constraints do no work: the energy of the swinging linkage is conserved.
    assert!(energy_free < 1e-6, "energy drift {energy_free:e} J");
}
