//! Review tests: a NaN or infinite input of a dynamics function is an error that names the
//! argument, the entry and the value (`DynamicsError::NonFinite`), never `Ok` with NaN in the
//! result nor a misleading error (a mass matrix "not positive definite" for a NaN angle).
//! The finite calls give the values the functions gave before the check was added.

use bahn_bspline::{BSpline, KnotVector};
use bahn_dynamics::constraints::{ConstrainedSystem, HolonomicConstraints};
use bahn_dynamics::simulate::{Integrator, SimulationSettings, simulate};
use bahn_dynamics::{AbaWorkspace, DynamicModel, DynamicsError, FrictionMode, Result, Workspace};
use nalgebra::RealField;
use num_dual::Dual64;

fn robots() -> String {
    format!("{}/../../robots", env!("CARGO_MANIFEST_DIR"))
}

/// The 7-joint KUKA iiwa14 of the review's repro.
fn iiwa() -> DynamicModel {
    DynamicModel::from_urdf_file(format!("{}/iiwa14.urdf", robots()), "base", "iiwa_link_ee")
        .unwrap()
}

/// The SCARA4 with its drive data (gears, rotor inertias, friction).
fn scara() -> DynamicModel {
    let mut m =
        DynamicModel::from_urdf_file(format!("{}/scara4.urdf", robots()), "base_link", "ee")
            .unwrap();
    m.load_drive_file(format!("{}/scara4.drives.toml", robots()))
        .unwrap();
    m
}

const Q: [f64; 7] = [0.1, -0.4, 0.3, 1.2, -0.7, 0.5, 0.2];
const QD: [f64; 7] = [0.3, -0.2, 0.5, 0.1, -0.4, 0.6, -0.1];
const QDD: [f64; 7] = [1.0, -0.5, 0.2, 0.8, -1.1, 0.4, 0.3];
const TAU: [f64; 7] = [1.0, 2.0, 3.0, -1.0, 0.5, 0.2, -0.3];
const LAMBDA: [f64; 7] = [0.5, -1.0, 0.3, 0.2, 0.7, -0.4, 1.1];

const SQ: [f64; 4] = [-0.5, 1.0, 1.2, 1.1];
const SQD: [f64; 4] = [1.0, -0.5, 0.2, 0.003];
const SQDD: [f64; 4] = [10.0, 5.0, -20.0, 3.0];
const SQDDD: [f64; 4] = [-4.0, 2.0, 7.0, 1.5];
const STAU: [f64; 4] = [2.0, -1.0, 0.3, 0.05];

const BAD: [f64; 3] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];

/// Calls `call` with every entry of every argument replaced by NaN, +∞ and −∞ in turn and
/// checks that the error names that argument, entry and value; returns the finite call's
/// result.
fn rejects_each_entry(
    function: &str,
    args: &[(&'static str, &[f64])],
    call: impl Fn(&[Vec<f64>]) -> Result<Vec<f64>>,
) -> Vec<f64> {
    let base: Vec<Vec<f64>> = args.iter().map(|(_, v)| v.to_vec()).collect();
    for (a, &(what, values)) in args.iter().enumerate() {
        for index in 0..values.len() {
            for bad in BAD {
                let mut v = base.clone();
                v[a][index] = bad;
                match call(&v) {
                    Err(DynamicsError::NonFinite {
                        what: w,
                        index: i,
                        value,
                    }) if w == what
                        && i == index
                        && (value == bad || (value.is_nan() && bad.is_nan())) => {}
                    other => panic!("{function}: {what}[{index}] = {bad} gave {other:?}"),
                }
            }
        }
    }
    call(&base).unwrap_or_else(|e| panic!("{function}: the finite call failed: {e}"))
}

/// `got` equals the value computed before the finite-input check was added (to 1e-12
/// relative; the check changes no arithmetic, so the values agree to the bit here).
fn assert_unchanged(function: &str, got: &[f64], before: &[f64]) {
    assert_eq!(got.len(), before.len(), "{function}");
    for (k, (g, b)) in got.iter().zip(before).enumerate() {
        assert!(
            (g - b).abs() <= 1e-12 * b.abs().max(1.0),
            "{function}[{k}]: {g} != {b} (before)"
        );
    }
}

/// Values of the finite calls below, computed with the code before the check was added.
mod before {
    include!("data/non_finite_reference.rs");
}

#[test]
fn rnea_rejects_non_finite_q_qd_qdd() {
    let m = iiwa();
    let mut ws = Workspace::new(&m);
    let out = rejects_each_entry("rnea", &[("q", &Q), ("qd", &QD), ("qdd", &QDD)], |a| {
        let mut tau = vec![0.0; 7];
        m.rnea(&mut ws.clone(), &a[0], &a[1], &a[2], &mut tau)?;
        Ok(tau)
    });
    assert_unchanged("rnea", &out, &before::RNEA);
    // the review's repro, verbatim
    let (z, mut t) = ([0.0; 7], [0.0; 7]);
    let mut q = [0.1; 7];
    q[2] = f64::NAN;
    assert!(matches!(
        m.rnea(&mut ws, &q, &z, &z, &mut t),
        Err(DynamicsError::NonFinite {
            what: "q",
            index: 2,
            ..
        })
    ));
    assert!(matches!(
        m.rnea(&mut ws, &z, &z, &[f64::INFINITY; 7], &mut t),
        Err(DynamicsError::NonFinite { what: "qdd", index: 0, value }) if value == f64::INFINITY
    ));
}

#[test]
fn gravity_torques_reject_non_finite_q_and_are_the_gradient_of_the_potential_energy() {
    let m = iiwa();
    let ws = Workspace::new(&m);
    let g = rejects_each_entry("gravity_torques", &[("q", &Q)], |a| {
        let mut g = vec![0.0; 7];
        m.gravity_torques(&mut ws.clone(), &a[0], &mut g)?;
        Ok(g)
    });
    assert_unchanged("gravity_torques", &g, &before::GRAVITY);
    // independent check: g = ∂V/∂q by central differences of the potential energy
    let mut ws = ws;
    let h = 1e-6;
    for i in 0..7 {
        let (mut qp, mut qm) = (Q, Q);
        qp[i] += h;
        qm[i] -= h;
        let dv = (m.potential_energy(&mut ws, &qp).unwrap()
            - m.potential_energy(&mut ws, &qm).unwrap())
            / (2.0 * h);
        assert!(
            (dv - g[i]).abs() < 1e-6 * g[i].abs().max(1.0),
            "{i}: {dv} vs {}",
            g[i]
        );
    }
}

#[test]
fn bias_torques_reject_non_finite_q_qd() {
    let m = iiwa();
    let ws = Workspace::new(&m);
    let out = rejects_each_entry("bias_torques", &[("q", &Q), ("qd", &QD)], |a| {
        let mut b = vec![0.0; 7];
        m.bias_torques(&mut ws.clone(), &a[0], &a[1], &mut b)?;
        Ok(b)
    });
    assert_unchanged("bias_torques", &out, &before::BIAS);
}

#[test]
fn mass_matrix_product_rejects_non_finite_q_v() {
    let m = iiwa();
    let ws = Workspace::new(&m);
    let out = rejects_each_entry("mass_matrix_product", &[("q", &Q), ("v", &QDD)], |a| {
        let mut mv = vec![0.0; 7];
        m.mass_matrix_product(&mut ws.clone(), &a[0], &a[1], &mut mv)?;
        Ok(mv)
    });
    assert_unchanged("mass_matrix_product", &out, &before::MASS_PRODUCT);
}

#[test]
fn mass_matrix_rejects_non_finite_q() {
    let m = iiwa();
    let ws = Workspace::new(&m);
    let out = rejects_each_entry("mass_matrix", &[("q", &Q)], |a| {
        Ok(m.mass_matrix(&mut ws.clone(), &a[0])?.as_slice().to_vec())
    });
    assert_unchanged("mass_matrix", &out, &before::MASS);
}

#[test]
fn forward_dynamics_rejects_non_finite_q_qd_tau_instead_of_blaming_the_mass_matrix() {
    let m = iiwa();
    let ws = Workspace::new(&m);
    let out = rejects_each_entry(
        "forward_dynamics",
        &[("q", &Q), ("qd", &QD), ("tau", &TAU)],
        |a| {
            let mut qdd = vec![0.0; 7];
            m.forward_dynamics(&mut ws.clone(), &a[0], &a[1], &a[2], &mut qdd)?;
            Ok(qdd)
        },
    );
    assert_unchanged("forward_dynamics", &out, &before::FORWARD);
}

#[test]
fn forward_dynamics_aba_rejects_non_finite_q_qd_tau() {
    let m = iiwa();
    let ws = AbaWorkspace::new(&m);
    let out = rejects_each_entry(
        "forward_dynamics_aba",
        &[("q", &Q), ("qd", &QD), ("tau", &TAU)],
        |a| {
            let mut qdd = vec![0.0; 7];
            m.forward_dynamics_aba(&mut ws.clone(), &a[0], &a[1], &a[2], &mut qdd)?;
            Ok(qdd)
        },
    );
    assert_unchanged("forward_dynamics_aba", &out, &before::FORWARD_ABA);
}

#[test]
fn coriolis_matrix_rejects_non_finite_q_qd() {
    let m = iiwa();
    let out = rejects_each_entry("coriolis_matrix", &[("q", &Q), ("qd", &QD)], |a| {
        Ok(m.coriolis_matrix(&a[0], &a[1])?.as_slice().to_vec())
    });
    assert_unchanged("coriolis_matrix", &out, &before::CORIOLIS);
}

#[test]
fn energies_reject_non_finite_q_qd() {
    let m = iiwa();
    let ws = Workspace::new(&m);
    let ke = rejects_each_entry("kinetic_energy", &[("q", &Q), ("qd", &QD)], |a| {
        Ok(vec![m.kinetic_energy(&mut ws.clone(), &a[0], &a[1])?])
    });
    assert_unchanged("kinetic_energy", &ke, &[before::KINETIC]);
    let pe = rejects_each_entry("potential_energy", &[("q", &Q)], |a| {
        Ok(vec![m.potential_energy(&mut ws.clone(), &a[0])?])
    });
    assert_unchanged("potential_energy", &pe, &[before::POTENTIAL]);
}

#[test]
fn rnea_adjoint_rejects_non_finite_state_and_weights() {
    let m = iiwa();
    let ws = Workspace::new(&m);
    let out = rejects_each_entry(
        "rnea_adjoint",
        &[("q", &Q), ("qd", &QD), ("qdd", &QDD), ("lambda", &LAMBDA)],
        |a| {
            let (mut gq, mut gqd, mut gqdd) = (vec![0.0; 7], vec![0.0; 7], vec![0.0; 7]);
            m.rnea_adjoint(
                &mut ws.clone(),
                &a[0],
                &a[1],
                &a[2],
                &a[3],
                &mut gq,
                &mut gqd,
                &mut gqdd,
            )?;
            Ok([gq, gqd, gqdd].concat())
        },
    );
    assert_unchanged("rnea_adjoint", &out, &before::ADJOINT);
    let weights: Vec<f64> = LAMBDA.iter().chain(&TAU).copied().collect();
    let rows = rejects_each_entry(
        "rnea_adjoint_rows",
        &[("q", &Q), ("qd", &QD), ("qdd", &QDD), ("weights", &weights)],
        |a| {
            let (mut gq, mut gqd, mut gqdd) = (vec![0.0; 14], vec![0.0; 14], vec![0.0; 14]);
            m.rnea_adjoint_rows(
                &mut ws.clone(),
                &a[0],
                &a[1],
                &a[2],
                &a[3],
                &mut gq,
                &mut gqd,
                &mut gqdd,
            )?;
            Ok([gq, gqd, gqdd].concat())
        },
    );
    assert_unchanged("rnea_adjoint_rows", &rows, &before::ADJOINT_ROWS);
}

/// Dual numbers (as bahn-ocp passes them): a non-finite value part is rejected with that
/// value; the derivative parts are not inputs of the check, and a finite dual call still
/// gives the f64 values.
#[test]
fn dual_number_inputs_are_checked_by_their_value() {
    let m = iiwa();
    let mut ws = Workspace::<Dual64>::new(&m);
    let dual = |x: &[f64]| -> Vec<Dual64> { x.iter().map(|&v| Dual64::new(v, 1.0)).collect() };
    let (q, qd, qdd) = (dual(&Q), dual(&QD), dual(&QDD));
    let mut tau = vec![Dual64::from(0.0); 7];
    for bad in BAD {
        let mut qb = q.clone();
        qb[4] = Dual64::new(bad, 1.0);
        match m.rnea(&mut ws, &qb, &qd, &qdd, &mut tau) {
            Err(DynamicsError::NonFinite {
                what: "q",
                index: 4,
                value,
            }) if value == bad || (value.is_nan() && bad.is_nan()) => {}
            other => panic!("{bad}: {other:?}"),
        }
        let mut lb = dual(&LAMBDA);
        lb[6] = Dual64::new(bad, 0.0);
        let mut g = [
            vec![Dual64::from(0.0); 7],
            vec![Dual64::from(0.0); 7],
            vec![Dual64::from(0.0); 7],
        ];
        let [gq, gqd, gqdd] = &mut g;
        assert!(matches!(
            m.rnea_adjoint(&mut ws, &q, &qd, &qdd, &lb, gq, gqd, gqdd),
            Err(DynamicsError::NonFinite {
                what: "lambda",
                index: 6,
                ..
            })
        ));
    }
    m.rnea(&mut ws, &q, &qd, &qdd, &mut tau).unwrap();
    let re: Vec<f64> = tau.iter().map(|t| t.re).collect();
    assert_unchanged("rnea (dual)", &re, &before::RNEA);
}

#[test]
fn friction_torques_reject_non_finite_qd() {
    let m = scara();
    for (mode, reference) in [
        (FrictionMode::Smooth, &before::FRICTION_SMOOTH),
        (FrictionMode::Exact, &before::FRICTION_EXACT),
    ] {
        let out = rejects_each_entry("friction_torques", &[("qd", &SQD)], |a| {
            let mut f = vec![0.0; 4];
            m.friction_torques(&a[0], mode, &mut f)?;
            Ok(f)
        });
        assert_unchanged("friction_torques", &out, reference);
    }
}

#[test]
fn joint_and_motor_torques_reject_non_finite_q_qd_qdd() {
    let m = scara();
    let ws = Workspace::new(&m);
    let args: [(&'static str, &[f64]); 3] = [("q", &SQ), ("qd", &SQD), ("qdd", &SQDD)];
    let tau = rejects_each_entry("joint_torques", &args, |a| {
        let mut t = vec![0.0; 4];
        m.joint_torques(
            &mut ws.clone(),
            &a[0],
            &a[1],
            &a[2],
            FrictionMode::Smooth,
            &mut t,
        )?;
        Ok(t)
    });
    assert_unchanged("joint_torques", &tau, &before::JOINT_TORQUES);
    let mot = rejects_each_entry("motor_torques", &args, |a| {
        let mut t = vec![0.0; 4];
        m.motor_torques(
            &mut ws.clone(),
            &a[0],
            &a[1],
            &a[2],
            FrictionMode::Exact,
            &mut t,
        )?;
        Ok(t)
    });
    assert_unchanged("motor_torques", &mot, &before::MOTOR_TORQUES);
}

#[test]
fn forward_dynamics_with_drives_rejects_non_finite_q_qd_tau() {
    let m = scara();
    let ws = Workspace::new(&m);
    let out = rejects_each_entry(
        "forward_dynamics_with_drives",
        &[("q", &SQ), ("qd", &SQD), ("tau", &STAU)],
        |a| {
            let mut qdd = vec![0.0; 4];
            m.forward_dynamics_with_drives(
                &mut ws.clone(),
                &a[0],
                &a[1],
                &a[2],
                FrictionMode::Smooth,
                &mut qdd,
            )?;
            Ok(qdd)
        },
    );
    assert_unchanged(
        "forward_dynamics_with_drives",
        &out,
        &before::FORWARD_DRIVES,
    );
}

#[test]
fn joint_torque_rates_reject_non_finite_q_qd_qdd_qddd() {
    let m = scara();
    let out = rejects_each_entry(
        "joint_torque_rates",
        &[("q", &SQ), ("qd", &SQD), ("qdd", &SQDD), ("qddd", &SQDDD)],
        |a| {
            let (mut tau, mut rate) = (vec![0.0; 4], vec![0.0; 4]);
            m.joint_torque_rates(
                &a[0],
                &a[1],
                &a[2],
                &a[3],
                FrictionMode::Smooth,
                &mut tau,
                &mut rate,
            )?;
            Ok([tau, rate].concat())
        },
    );
    assert_unchanged("joint_torque_rates", &out, &before::TORQUE_RATES);
}

#[test]
fn motor_torques_along_rejects_non_finite_times() {
    let m = scara();
    let knots = KnotVector::open_uniform_on(3, 4, 0.0, 1.0).unwrap();
    let ctrl = [0.0, 0.1, 0.5, 0.7]
        .iter()
        .enumerate()
        .flat_map(|(k, &v)| [v, -v, 0.5 * v + 0.1 * k as f64, v * v])
        .collect();
    let q = BSpline::new(knots, 4, ctrl).unwrap();
    let out = rejects_each_entry(
        "motor_torques_along",
        &[("times", &[0.0, 0.25, 0.6, 1.0])],
        |a| m.motor_torques_along(&q, &a[0], FrictionMode::Smooth),
    );
    assert_unchanged("motor_torques_along", &out, &before::MOTOR_TORQUES_ALONG);
}

/// One nonlinear constraint on the iiwa's first three joints.
struct Tie;

impl HolonomicConstraints for Tie {
    fn count(&self) -> usize {
        1
    }
    fn evaluate<T: RealField + Copy>(&self, q: &[T], g: &mut [T]) {
        g[0] = q[0].sin() + q[1] * q[2] - nalgebra::convert(0.1);
    }
}

#[test]
fn constrained_system_rejects_non_finite_q_qd_tau() {
    let m = iiwa();
    let system = ConstrainedSystem::new(&m, Tie, 2.0, 3.0).unwrap();
    let g = rejects_each_entry("residual", &[("q", &Q)], |a| {
        let mut g = vec![0.0];
        system.residual(&a[0], &mut g)?;
        Ok(g)
    });
    assert_unchanged("residual", &g, &before::RESIDUAL);
    let out = rejects_each_entry(
        "accelerations",
        &[("q", &Q), ("qd", &QD), ("tau", &TAU)],
        |a| {
            let (mut qdd, mut lambda) = (vec![0.0; 7], vec![0.0]);
            let mut ws = system.workspace();
            system.accelerations(&mut ws, &a[0], &a[1], &a[2], &mut qdd, &mut lambda)?;
            Ok([qdd, lambda].concat())
        },
    );
    assert_unchanged("accelerations", &out, &before::CONSTRAINED);
}

/// A finite torque so large that the state overflows within the first RK4 step: the
/// simulation stops with the non-finite state named, not with a mass matrix that is "not
/// positive definite" at a NaN configuration.
#[test]
fn a_simulation_whose_state_overflows_says_so() {
    let m = scara();
    let settings = SimulationSettings {
        duration: 0.01,
        integrator: Integrator::Rk4 { step: 1e-3 },
        drives: None,
    };
    let mut input = |_t: f64, _q: &[f64], _qd: &[f64], tau: &mut [f64]| tau.fill(1e308);
    match simulate(&m, &[0.1; 4], &[0.0; 4], &mut input, &settings) {
        Err(DynamicsError::IntegrationFailed { t, reason, partial }) => {
            assert!(reason.contains("is not finite"), "{reason}");
            assert_eq!((t, partial.times().len()), (0.0, 1));
        }
        other => panic!("{other:?}"),
    }
    // the initial state was checked already
    assert!(matches!(
        simulate(
            &m,
            &[0.1, f64::NAN, 0.0, 0.0],
            &[0.0; 4],
            &mut input,
            &settings
        ),
        Err(DynamicsError::NonFinite {
            what: "q0",
            index: 1,
            ..
        })
    ));
}

/// Prints the reference values (run on the code before the check with
/// `cargo test --release -p bahn-dynamics --test review_non_finite -- --ignored --nocapture`).
#[test]
#[ignore]
fn print_reference_values() {
    let (m, s) = (iiwa(), scara());
    let mut ws = Workspace::new(&m);
    let mut sws = Workspace::new(&s);
    let p = |name: &str, v: &[f64]| println!("pub const {name}: [f64; {}] = {v:?};", v.len());
    let mut t = vec![0.0; 7];
    m.rnea(&mut ws, &Q, &QD, &QDD, &mut t).unwrap();
    p("RNEA", &t);
    m.gravity_torques(&mut ws, &Q, &mut t).unwrap();
    p("GRAVITY", &t);
    m.bias_torques(&mut ws, &Q, &QD, &mut t).unwrap();
    p("BIAS", &t);
    m.mass_matrix_product(&mut ws, &Q, &QDD, &mut t).unwrap();
    p("MASS_PRODUCT", &t);
    p("MASS", m.mass_matrix(&mut ws, &Q).unwrap().as_slice());
    m.forward_dynamics(&mut ws, &Q, &QD, &TAU, &mut t).unwrap();
    p("FORWARD", &t);
    m.forward_dynamics_aba(&mut AbaWorkspace::new(&m), &Q, &QD, &TAU, &mut t)
        .unwrap();
    p("FORWARD_ABA", &t);
    p("CORIOLIS", m.coriolis_matrix(&Q, &QD).unwrap().as_slice());
    println!(
        "pub const KINETIC: f64 = {:?};",
        m.kinetic_energy(&mut ws, &Q, &QD).unwrap()
    );
    println!(
        "pub const POTENTIAL: f64 = {:?};",
        m.potential_energy(&mut ws, &Q).unwrap()
    );
    let (mut gq, mut gqd, mut gqdd) = (vec![0.0; 7], vec![0.0; 7], vec![0.0; 7]);
    m.rnea_adjoint(
        &mut ws, &Q, &QD, &QDD, &LAMBDA, &mut gq, &mut gqd, &mut gqdd,
    )
    .unwrap();
    p("ADJOINT", &[gq, gqd, gqdd].concat());
    let weights: Vec<f64> = LAMBDA.iter().chain(&TAU).copied().collect();
    let (mut gq, mut gqd, mut gqdd) = (vec![0.0; 14], vec![0.0; 14], vec![0.0; 14]);
    m.rnea_adjoint_rows(
        &mut ws, &Q, &QD, &QDD, &weights, &mut gq, &mut gqd, &mut gqdd,
    )
    .unwrap();
    p("ADJOINT_ROWS", &[gq, gqd, gqdd].concat());
    let mut f = vec![0.0; 4];
    s.friction_torques(&SQD, FrictionMode::Smooth, &mut f)
        .unwrap();
    p("FRICTION_SMOOTH", &f);
    s.friction_torques(&SQD, FrictionMode::Exact, &mut f)
        .unwrap();
    p("FRICTION_EXACT", &f);
    s.joint_torques(&mut sws, &SQ, &SQD, &SQDD, FrictionMode::Smooth, &mut f)
        .unwrap();
    p("JOINT_TORQUES", &f);
    s.motor_torques(&mut sws, &SQ, &SQD, &SQDD, FrictionMode::Exact, &mut f)
        .unwrap();
    p("MOTOR_TORQUES", &f);
    s.forward_dynamics_with_drives(&mut sws, &SQ, &SQD, &STAU, FrictionMode::Smooth, &mut f)
        .unwrap();
    p("FORWARD_DRIVES", &f);
    let (mut tau, mut rate) = (vec![0.0; 4], vec![0.0; 4]);
    s.joint_torque_rates(
        &SQ,
        &SQD,
        &SQDD,
        &SQDDD,
        FrictionMode::Smooth,
        &mut tau,
        &mut rate,
    )
    .unwrap();
    p("TORQUE_RATES", &[tau, rate].concat());
    let knots = KnotVector::open_uniform_on(3, 4, 0.0, 1.0).unwrap();
    let ctrl = [0.0, 0.1, 0.5, 0.7]
        .iter()
        .enumerate()
        .flat_map(|(k, &v)| [v, -v, 0.5 * v + 0.1 * k as f64, v * v])
        .collect();
    let spline = BSpline::new(knots, 4, ctrl).unwrap();
    p(
        "MOTOR_TORQUES_ALONG",
        &s.motor_torques_along(&spline, &[0.0, 0.25, 0.6, 1.0], FrictionMode::Smooth)
            .unwrap(),
    );
    let system = ConstrainedSystem::new(&m, Tie, 2.0, 3.0).unwrap();
    let mut g = vec![0.0];
    system.residual(&Q, &mut g).unwrap();
    p("RESIDUAL", &g);
    let (mut qdd, mut lambda) = (vec![0.0; 7], vec![0.0]);
    system
        .accelerations(
            &mut system.workspace(),
            &Q,
            &QD,
            &TAU,
            &mut qdd,
            &mut lambda,
        )
        .unwrap();
    p("CONSTRAINED", &[qdd, lambda].concat());
}
