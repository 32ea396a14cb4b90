//! The worked problems against their specifications, written out here independently of the
//! crate from `shared/reference/scara4-conveyor.md` and `furuta-swingup.md`: the robots'
//! dynamics by hand (planar rods, Lagrange), the B-spline basis by Cox–de Boor on the
//! specified knot vector, every row, bound, variable and the initial guess as the
//! specification states them.

use bahn_nlp::Problem;
use bahn_ocp::furuta::{self, StateTranscriptionChoice};
use bahn_ocp::scara4::{self, Variant};
use bahn_ocp::*;

fn robots() -> &'static str {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots")
}

// ---------------------------------------------------------------- SCARA4, as specified
const L: [f64; 4] = [0.30, 0.30, 0.30, 0.15];
const MASS: [f64; 4] = [0.8, 0.6, 0.4, 0.2];
const GEAR: [f64; 4] = [50.0, 50.0, 30.0, 30.0];
const ROTOR: [f64; 4] = [3.3e-6, 3.3e-6, 1.5e-6, 1.5e-6];
const VISCOUS: [f64; 4] = [0.5, 0.5, 0.2, 0.2];
const COULOMB: [f64; 4] = [0.3, 0.3, 0.1, 0.1];
const MOTOR_LIMIT: [f64; 4] = [0.336, 0.336, 0.142, 0.142];
const QD_MAX: [f64; 4] = [2.51, 2.51, 5.81, 5.81];
const QDD_MAX: [f64; 4] = [40.0, 40.0, 80.0, 80.0];
const Q0: [f64; 4] = [-0.5, 1.0, 1.2, 1.1];
const V_B: f64 = 0.2;
const Y_DET: f64 = -0.25;
const NCP: usize = 20;

/// `(0,0,0, 0, 1/17, …, 16/17, 1, 1,1,1)`.
fn spec_knots() -> Vec<f64> {
    let mut u = vec![0.0; 3];
    u.extend((0..17).map(|j| j as f64 / 17.0));
    u.push(1.0);
    u.extend([1.0; 3]);
    u
}

/// Cox–de Boor: the `n` basis functions of degree `p` on `u` at `t` (the last non-empty span
/// closed at its right end).
fn basis(u: &[f64], p: usize, n: usize, t: f64) -> Vec<f64> {
    let m = u.len() - 1;
    let last = (0..m).rev().find(|&i| u[i] < u[i + 1]).unwrap();
    let mut b: Vec<f64> = (0..m)
        .map(|i| {
            let inside = u[i] <= t && t < u[i + 1];
            f64::from(inside || (i == last && t == u[i + 1]))
        })
        .collect();
    for d in 1..=p {
        b = (0..m - d)
            .map(|k| {
                let mut v = 0.0;
                if u[k + d] > u[k] {
                    v += (t - u[k]) / (u[k + d] - u[k]) * b[k];
                }
                if u[k + d + 1] > u[k + 1] {
                    v += (u[k + d + 1] - t) / (u[k + d + 1] - u[k + 1]) * b[k + 1];
                }
                v
            })
            .collect();
    }
    b.truncate(n);
    b
}

fn absolute(q: &[f64]) -> [f64; 4] {
    let mut th = [0.0; 4];
    let mut acc = 0.0;
    for i in 0..4 {
        acc += q[i];
        th[i] = acc;
    }
    th
}

fn tip(q: &[f64]) -> (f64, f64) {
    let th = absolute(q);
    (0..4).fold((0.0, 0.0), |(x, y), i| {
        (x + L[i] * th[i].cos(), y + L[i] * th[i].sin())
    })
}

fn tip_velocity(q: &[f64], qd: &[f64]) -> (f64, f64) {
    let (th, thd) = (absolute(q), absolute(qd));
    (0..4).fold((0.0, 0.0), |(x, y), i| {
        (
            x - L[i] * th[i].sin() * thd[i],
            y + L[i] * th[i].cos() * thd[i],
        )
    })
}

/// Joint torques of the specification: uniform rods in absolute angles (Lagrange), reflected
/// rotor inertia, viscous and smoothed Coulomb friction.
fn joint_torque(q: &[f64], qd: &[f64], qdd: &[f64]) -> [f64; 4] {
    let (th, thd, thdd) = (absolute(q), absolute(qd), absolute(qdd));
    // a[i][j]: the lever of link j's angle on the COM of link i
    let lever = |i: usize, j: usize| match j.cmp(&i) {
        std::cmp::Ordering::Less => L[j],
        std::cmp::Ordering::Equal => L[i] / 2.0,
        std::cmp::Ordering::Greater => 0.0,
    };
    let mu = |j: usize, k: usize| {
        (0..4)
            .map(|i| MASS[i] * lever(i, j) * lever(i, k))
            .sum::<f64>()
    };
    let mut tau_th = [0.0; 4];
    for j in 0..4 {
        tau_th[j] = MASS[j] * L[j] * L[j] / 12.0 * thdd[j];
        for k in 0..4 {
            let d = th[j] - th[k];
            tau_th[j] += mu(j, k) * (d.cos() * thdd[k] + d.sin() * thd[k] * thd[k]);
        }
    }
    let mut tau = [0.0; 4];
    for i in 0..4 {
        tau[i] = (i..4).map(|j| tau_th[j]).sum::<f64>()
            + GEAR[i] * GEAR[i] * ROTOR[i] * qdd[i]
            + VISCOUS[i] * qd[i]
            + COULOMB[i] * (qd[i] / 0.01).tanh();
    }
    tau
}

/// The rows of problem (4.2.4) as the specification lists them: `(value, lower, upper)`.
fn spec_rows(p_ctrl: &[[f64; 4]], t: f64, dx: f64, torque: bool) -> Vec<(f64, f64, f64)> {
    let u = spec_knots();
    let q: Vec<[f64; 4]> = (0..NCP - 1)
        .map(|k| {
            std::array::from_fn(|i| 3.0 * (p_ctrl[k + 1][i] - p_ctrl[k][i]) / (u[k + 4] - u[k + 1]))
        })
        .collect();
    let a: Vec<[f64; 4]> = (0..NCP - 2)
        .map(|k| std::array::from_fn(|i| 2.0 * (q[k + 1][i] - q[k][i]) / (u[k + 4] - u[k + 2])))
        .collect();
    let inf = f64::INFINITY;
    let mut rows = Vec::new();
    for qk in &q {
        for i in 0..4 {
            rows.push((qk[i] / t, -QD_MAX[i], QD_MAX[i]));
        }
    }
    for ak in &a {
        for i in 0..4 {
            rows.push((ak[i] / (t * t), -QDD_MAX[i], QDD_MAX[i]));
        }
    }
    let state = |tau: f64| {
        let (b0, b1, b2) = (
            basis(&u, 3, NCP, tau),
            basis(&u[1..u.len() - 1], 2, NCP - 1, tau),
            basis(&u[2..u.len() - 2], 1, NCP - 2, tau),
        );
        let pos: [f64; 4] = std::array::from_fn(|i| (0..NCP).map(|k| b0[k] * p_ctrl[k][i]).sum());
        let vel: [f64; 4] =
            std::array::from_fn(|i| (0..NCP - 1).map(|k| b1[k] * q[k][i]).sum::<f64>() / t);
        let acc: [f64; 4] =
            std::array::from_fn(|i| (0..NCP - 2).map(|k| b2[k] * a[k][i]).sum::<f64>() / (t * t));
        (pos, vel, acc)
    };
    let checks: Vec<f64> = (0..50).map(|j| j as f64 / 49.0).collect();
    if torque {
        for &tau in &checks {
            let (pos, vel, acc) = state(tau);
            let m = joint_torque(&pos, &vel, &acc);
            for i in 0..4 {
                rows.push((m[i] / GEAR[i], -MOTOR_LIMIT[i], MOTOR_LIMIT[i]));
            }
        }
    }
    for &tau in &checks {
        rows.push((tip(&state(tau).0).0 - dx, -inf, 0.02)); // x_E ≤ Δx + 0.02
    }
    for &tau in &checks {
        rows.push((tip(&state(tau).0).1 - Y_DET, 0.0, inf)); // y_E ≥ y_det
    }
    let (pos, vel, acc) = state(1.0);
    let (x, y) = tip(&pos);
    let (xd, yd) = tip_velocity(&pos, &vel);
    rows.push((x - dx, 0.0, 0.0));
    rows.push((y - Y_DET - V_B * t, 0.0, 0.0));
    rows.push((xd, 0.0, 0.0));
    rows.push((yd, V_B, V_B));
    rows.push((vel.iter().sum(), 0.0, 0.0));
    for ai in acc {
        rows.push((ai, 0.0, 0.0));
    }
    rows
}

/// `P_:,0..3 = q₀`, then `w` column-major with the joint fastest.
fn spec_control_points(w: &[f64]) -> Vec<[f64; 4]> {
    (0..NCP)
        .map(|k| {
            if k < 3 {
                Q0
            } else {
                std::array::from_fn(|i| w[(k - 3) * 4 + i])
            }
        })
        .collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    a == b || (a - b).abs() <= tol * a.abs().max(b.abs()).max(1.0)
}

#[test]
fn scara4_robot_is_the_specified_one() {
    let model = scara4::model(robots()).unwrap();
    let drives = model.drives();
    for i in 0..4 {
        assert_eq!(drives[i].gear_ratio, GEAR[i]);
        assert_eq!(drives[i].rotor_inertia, ROTOR[i]);
        assert_eq!(drives[i].max_motor_torque, MOTOR_LIMIT[i]);
    }
    let mut ws = bahn_dynamics::Workspace::new(&model);
    let mut tau = [0.0; 4];
    for k in 0..20 {
        let f = |s: f64| -> [f64; 4] {
            std::array::from_fn(|i| s * ((k * 4 + i) as f64 * 0.91 + s).sin())
        };
        let (q, qd, qdd) = (f(1.3), f(2.1), f(17.0));
        model
            .joint_torques(
                &mut ws,
                &q,
                &qd,
                &qdd,
                bahn_dynamics::FrictionMode::Smooth,
                &mut tau,
            )
            .unwrap();
        let hand = joint_torque(&q, &qd, &qdd);
        for i in 0..4 {
            assert!(
                close(tau[i], hand[i], 1e-12),
                "{k} {i}: {} vs {}",
                tau[i],
                hand[i]
            );
        }
        let p = model.kinematics().tip_pose(&q).unwrap().position;
        let (x, y) = tip(&q);
        assert!(close(p.x, x, 1e-14) && close(p.y, y, 1e-14) && p.z.abs() < 1e-14);
    }
}

#[test]
fn scara4_transcription_is_the_specified_one() {
    let model = scara4::model(robots()).unwrap();
    for variant in [
        Variant::Acceleration,
        Variant::Torque,
        Variant::Energy { duration: 0.43 },
    ] {
        let dx = 0.75;
        let p = scara4::problem(model.clone(), dx, variant).unwrap();
        let free = !matches!(variant, Variant::Energy { .. });
        let torque = !matches!(variant, Variant::Acceleration);
        // knots, check points, variables and their bounds
        assert_eq!(p.knots().knots(), &spec_knots()[..]);
        let checks: Vec<f64> = (0..50).map(|j| j as f64 / 49.0).collect();
        assert_eq!(p.check_points(), &checks[..]);
        let nv = if free { 69 } else { 68 };
        assert_eq!(p.num_variables(), nv);
        assert_eq!(p.duration_index(), free.then_some(68));
        for k in 0..NCP {
            for i in 0..4 {
                let expected = (k >= 3).then(|| (k - 3) * 4 + i);
                assert_eq!(p.control_point_index(k, i), expected, "P[{i}][{k}]");
            }
        }
        let m = p.num_constraints();
        let (mut wl, mut wu, mut gl, mut gu) =
            (vec![0.0; nv], vec![0.0; nv], vec![0.0; m], vec![0.0; m]);
        p.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
        for v in 0..68 {
            assert_eq!((wl[v], wu[v]), (-1.65, 1.65));
        }
        if free {
            assert_eq!((wl[68], wu[68]), (0.05, 5.0));
        }
        // the cold initial guess
        let mut w = vec![0.0; nv];
        p.initial_point(&mut w);
        let t0 = if free { w[68] } else { 0.43 };
        assert_eq!(t0, if free { 1.0 } else { 0.43 });
        let qf: [f64; 4] = std::array::from_fn(|i| w[16 * 4 + i]); // P_:,19, ξ = 1
        let (x, y) = tip(&qf);
        assert!((x - dx).abs() < 1e-9 && (y - (Y_DET + V_B * t0)).abs() < 1e-9);
        // nearest to q₀: q_f − q₀ lies in the row space of the tip Jacobian (no bound active)
        assert!(qf.iter().all(|x| x.abs() < 1.65));
        let jac = {
            let h = 1e-6;
            let col = |i: usize| {
                let (mut a, mut b) = (qf, qf);
                a[i] += h;
                b[i] -= h;
                let ((xa, ya), (xb, yb)) = (tip(&a), tip(&b));
                [(xa - xb) / (2.0 * h), (ya - yb) / (2.0 * h)]
            };
            [col(0), col(1), col(2), col(3)]
        };
        let d: Vec<f64> = (0..4).map(|i| qf[i] - Q0[i]).collect();
        // project d onto span{J_x, J_y} (Gram matrix 2 × 2)
        let g = |r: usize, s: usize| (0..4).map(|i| jac[i][r] * jac[i][s]).sum::<f64>();
        let b = |r: usize| (0..4).map(|i| jac[i][r] * d[i]).sum::<f64>();
        let det = g(0, 0) * g(1, 1) - g(0, 1) * g(0, 1);
        let c0 = (g(1, 1) * b(0) - g(0, 1) * b(1)) / det;
        let c1 = (g(0, 0) * b(1) - g(0, 1) * b(0)) / det;
        let off = (0..4)
            .map(|i| (d[i] - c0 * jac[i][0] - c1 * jac[i][1]).abs())
            .fold(0.0, f64::max);
        assert!(off < 1e-6, "q_f is not the nearest configuration: {off}");
        let u = spec_knots();
        for k in 3..NCP {
            let xi = (u[k + 1] + u[k + 2] + u[k + 3]) / 3.0;
            let s = 3.0 * xi * xi - 2.0 * xi * xi * xi;
            for i in 0..4 {
                let want = Q0[i] + (qf[i] - Q0[i]) * s;
                assert!((w[(k - 3) * 4 + i] - want).abs() < 1e-12, "P[{i}][{k}]");
            }
        }
        // every row, value and bounds, at the guess and away from it
        for shift in [0.0, 0.05] {
            let mut w = w.clone();
            for (k, x) in w.iter_mut().enumerate().take(68) {
                *x += shift * ((k as f64) * 0.7).sin();
            }
            if free {
                w[68] = 0.6;
            }
            let t = if free { w[68] } else { 0.43 };
            let want = spec_rows(&spec_control_points(&w), t, dx, torque);
            assert_eq!(m, want.len());
            let mut g = vec![0.0; m];
            p.constraints(&w, &[dx, Y_DET], &mut g);
            for (r, &(v, lo, hi)) in want.iter().enumerate() {
                assert!(close(g[r], v, 1e-10), "row {r}: {} vs {v}", g[r]);
                assert_eq!((gl[r], gu[r]), (lo, hi), "bounds of row {r}");
            }
            // objective: T, or Σ (Q_ik / T)² in rad²/s²
            let f = p.objective(&w, &[dx, Y_DET]);
            let want_f = if free {
                t
            } else {
                want[..76].iter().map(|r| r.0 * r.0).sum()
            };
            assert!(close(f, want_f, 1e-12), "objective {f} vs {want_f}");
        }
    }
}

// ---------------------------------------------------------------- Furuta, as specified
const L1: f64 = 0.20;
const M1: f64 = 0.30;
const L2: f64 = 0.30;
const M2: f64 = 0.10;
const B1: f64 = 5e-3;
const B2: f64 = 5e-4;
const T_END: f64 = 2.6;

/// `ẋ = f(x, u)` of the rotary pendulum: Lagrange for the two uniform rods (arm about the
/// vertical axis, pendulum about the arm), viscous friction, input on joint 1.
fn furuta_rhs(x: &[f64], u: f64) -> [f64; 4] {
    let alpha = M1 * L1 * L1 / 3.0 + M2 * L1 * L1;
    let beta = M2 * L2 * L2 / 3.0;
    let gamma = M2 * L1 * L2 / 2.0;
    let delta = M2 * 9.81 * L2 / 2.0;
    let (s, c) = x[1].sin_cos();
    let (qd1, qd2) = (x[2], x[3]);
    let m = [[alpha + beta * s * s, -gamma * c], [-gamma * c, beta]];
    let h = [
        2.0 * beta * s * c * qd1 * qd2 + gamma * s * qd2 * qd2 + B1 * qd1 - u,
        -beta * s * c * qd1 * qd1 - delta * s + B2 * qd2,
    ];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    [
        qd1,
        qd2,
        (-h[0] * m[1][1] + h[1] * m[0][1]) / det,
        (-h[1] * m[0][0] + h[0] * m[1][0]) / det,
    ]
}

fn rk4(x: [f64; 4], h: f64, u: [f64; 3]) -> [f64; 4] {
    let add =
        |a: [f64; 4], b: [f64; 4], s: f64| -> [f64; 4] { std::array::from_fn(|i| a[i] + s * b[i]) };
    let k1 = furuta_rhs(&x, u[0]);
    let k2 = furuta_rhs(&add(x, k1, h / 2.0), u[1]);
    let k3 = furuta_rhs(&add(x, k2, h / 2.0), u[1]);
    let k4 = furuta_rhs(&add(x, k3, h), u[2]);
    std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

fn furuta_model() -> bahn_dynamics::DynamicModel {
    let path = format!("{}/furuta.urdf", robots());
    bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip").unwrap()
}

#[test]
fn furuta_robot_is_the_specified_one() {
    let sys = furuta::system(furuta_model()).unwrap();
    // a direct drive on joint 1 (gear 1, no rotor), joint 2 passive
    let d = &sys.model().drives()[0];
    assert_eq!(
        (d.gear_ratio, d.rotor_inertia, d.efficiency),
        (1.0, 0.0, 1.0)
    );
    assert_eq!(sys.actuated(), &[0]);
    let mut scratch = StateSpace::scratch::<f64>(&sys);
    let mut xd = [0.0; 4];
    for k in 0..20 {
        let x: Vec<f64> = (0..4)
            .map(|i| 2.0 * ((k * 4 + i) as f64 * 1.37).sin())
            .collect();
        let u = 0.3 * (k as f64).cos();
        sys.rhs(&mut scratch, &x, &[u], &mut xd);
        let hand = furuta_rhs(&x, u);
        for i in 0..4 {
            assert!(
                close(xd[i], hand[i], 1e-12),
                "{k} {i}: {} vs {}",
                xd[i],
                hand[i]
            );
        }
    }
}

#[test]
fn furuta_boundary_value_problem_is_the_specified_one() {
    let p = furuta::boundary_value_problem(furuta_model()).unwrap();
    assert_eq!((p.num_variables(), p.num_constraints()), (10, 503));
    let mut a0 = vec![1.0; 10];
    p.initial_point(&mut a0);
    assert_eq!(a0, vec![0.0; 10]);
    let (mut wl, mut wu, mut gl, mut gu) =
        (vec![0.0; 10], vec![0.0; 10], vec![0.0; 503], vec![0.0; 503]);
    p.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
    let a: Vec<f64> = (0..10).map(|k| 0.05 * ((k as f64) * 1.3).sin()).collect();
    let u = |t: f64| -> f64 {
        (0..10)
            .map(|k| a[k] * (1.0 - (2.0 * std::f64::consts::PI * (k + 1) as f64 * t / T_END).cos()))
            .sum()
    };
    let mut g = vec![0.0; 503];
    p.constraints(&a, &[], &mut g);
    // q₂(T) = 0, q̇(T) = 0 after RK4 with 1000 steps, u at the stage times
    let h = T_END / 1000.0;
    let mut x = [0.0, std::f64::consts::PI, 0.0, 0.0];
    for k in 0..1000 {
        let t = k as f64 * h;
        x = rk4(x, h, [u(t), u(t + h / 2.0), u(t + h)]);
    }
    for r in 0..3 {
        assert!(
            close(g[r], x[r + 1], 1e-9),
            "terminal {r}: {} vs {}",
            g[r],
            x[r + 1]
        );
        assert_eq!((gl[r], gu[r]), (0.0, 0.0));
    }
    // |u| ≤ 0.4 at t_j = j T / 499
    for j in 0..500 {
        let t = j as f64 * T_END / 499.0;
        assert!(
            close(g[3 + j], u(t), 1e-12),
            "check {j}: {} vs {}",
            g[3 + j],
            u(t)
        );
        assert_eq!((gl[3 + j], gu[3 + j]), (-0.4, 0.4));
    }
    // min Σ a_k²
    let f = p.objective(&a, &[]);
    assert!(close(f, a.iter().map(|x| x * x).sum(), 1e-14));
    // the B-spline input: 6 cubic control points on open-uniform knots, the end ones 0
    let q = furuta::boundary_value_problem_bspline(furuta_model()).unwrap();
    assert_eq!((q.num_variables(), q.num_constraints()), (4, 503));
    let c = [0.1, -0.2, 0.15, 0.05];
    let mut g = vec![0.0; 503];
    q.constraints(&c, &[], &mut g);
    let knots = [0.0, 0.0, 0.0, 0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0, 1.0, 1.0, 1.0];
    for j in 0..500 {
        let b = basis(&knots, 3, 6, j as f64 / 499.0);
        let want: f64 = (0..4).map(|k| c[k] * b[k + 1]).sum();
        assert!(
            close(g[3 + j], want, 1e-12),
            "B-spline check {j}: {} vs {want}",
            g[3 + j]
        );
    }
    assert!(g[3].abs() < 1e-15 && g[502].abs() < 1e-15); // u(0) = u(T) = 0
}

#[test]
fn furuta_swing_up_is_the_specified_one() {
    let p = furuta::swing_up(furuta_model(), StateTranscriptionChoice::MultipleShooting).unwrap();
    let (nv, m) = (p.num_variables(), p.num_constraints());
    assert_eq!(nv, 504); // (x_0, u_0, …, x_99, u_99, x_100)
    for k in 0..100 {
        assert_eq!(p.state_index(k, 0), 5 * k);
        assert_eq!(p.input_index(k, 0), 5 * k + 4);
    }
    assert_eq!(p.state_index(100, 3), 503);
    // the initial guess: q₂ linear in time from π to 0, all else 0
    let mut w = vec![1.0; nv];
    p.initial_point(&mut w);
    for k in 0..=100 {
        let want = [
            0.0,
            std::f64::consts::PI * (1.0 - k as f64 / 100.0),
            0.0,
            0.0,
        ];
        for i in 0..4 {
            assert!(
                (w[p.state_index(k, i)] - want[i]).abs() < 1e-15,
                "x[{k}][{i}]"
            );
        }
        if k < 100 {
            assert_eq!(w[p.input_index(k, 0)], 0.0);
        }
    }
    // bounds: the state boxes and |u| ≤ 0.4; u = 0 on the first and the last interval
    let (mut wl, mut wu, mut gl, mut gu) =
        (vec![0.0; nv], vec![0.0; nv], vec![0.0; m], vec![0.0; m]);
    p.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
    let boxes = [20.0, 10.0, 30.0, 40.0];
    for k in 1..=100 {
        for i in 0..4 {
            let v = p.state_index(k, i);
            assert!(wl[v] >= -boxes[i] && wu[v] <= boxes[i], "x[{k}][{i}] box");
            assert!(wl[v] <= -boxes[i] || k == 0, "x[{k}][{i}] lower");
        }
    }
    let mut w: Vec<f64> = (0..nv).map(|k| 0.3 * ((k as f64) * 0.61).sin()).collect();
    let mut g = vec![0.0; m];
    p.constraints(&w, &[], &mut g);
    let zero_at = |k: usize| {
        let v = p.input_index(k, 0);
        let fixed_by_bounds = wl[v] == 0.0 && wu[v] == 0.0;
        // or a linear row u_k = 0: the input's value appears among the rows with bounds 0
        fixed_by_bounds || (0..m).any(|r| g[r] == w[v] && gl[r] == 0.0 && gu[r] == 0.0)
    };
    assert!(zero_at(0) && zero_at(99));
    for k in 1..99 {
        let v = p.input_index(k, 0);
        assert_eq!((wl[v], wu[v]), (-0.4, 0.4), "u[{k}]");
    }
    // the objective h Σ u_k² and the defects of RK4 with 4 sub-steps per interval
    let h = T_END / 100.0;
    let f = p.objective(&w, &[]);
    let want: f64 = (0..100).map(|k| h * w[p.input_index(k, 0)].powi(2)).sum();
    assert!(close(f, want, 1e-13), "{f} vs {want}");
    for v in w.iter_mut() {
        *v *= 0.5;
    }
    p.constraints(&w, &[], &mut g);
    for k in 0..100 {
        let mut x: [f64; 4] = std::array::from_fn(|i| w[p.state_index(k, i)]);
        let uk = w[p.input_index(k, 0)];
        for _ in 0..4 {
            x = rk4(x, h / 4.0, [uk; 3]);
        }
        for i in 0..4 {
            let d = x[i] - w[p.state_index(k + 1, i)];
            let r = g[4 * k + i];
            assert!(close(r.abs(), d.abs(), 1e-9), "defect {k} {i}: {r} vs {d}");
            assert_eq!((gl[4 * k + i], gu[4 * k + i]), (0.0, 0.0));
        }
    }
    // x(0) = (0, π, 0, 0) and q₂(T) = 0, q̇(T) = 0, with q₁(T) free
    let x0 = [0.0, std::f64::consts::PI, 0.0, 0.0];
    let rows_of = |v: usize| (400..m).filter(|&r| g[r] == w[v]).collect::<Vec<_>>();
    for i in 0..4 {
        let v = p.state_index(0, i);
        let fixed = (wl[v] == x0[i] && wu[v] == x0[i])
            || rows_of(v).iter().any(|&r| gl[r] == x0[i] && gu[r] == x0[i]);
        assert!(fixed, "x_0[{i}]");
    }
    for i in 1..4 {
        let v = p.state_index(100, i);
        assert!(
            rows_of(v).iter().any(|&r| gl[r] == 0.0 && gu[r] == 0.0),
            "x_N[{i}]"
        );
    }
    assert!(rows_of(p.state_index(100, 0)).is_empty(), "q₁(T) is free");
}
