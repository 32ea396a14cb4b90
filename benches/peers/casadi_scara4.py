#!/usr/bin/env python3
"""Peer of the SCARA4 conveyor benchmark (../shared/reference/scara4-conveyor.md, thesis
Ex. 4.3, problem (4.2.4)): the same B-spline transcription in CasADi (SX) + Ipopt, exact
Hessian, tolerance 1e-8, cold start as prescribed. Written independently of the Rust code so
that its optima can serve as a reference.

Variants (all keep the q-box, the velocity and acceleration control-point rows, the work-space
rows and the terminal rows):
  accel   min T, NO torque rows. The 200 torque rows are DROPPED (not kept with infinite
          bounds), so this variant has 257 rows: 76 vel + 72 acc + 50 x_E + 50 y_E + 9 terminal.
  torque  min T, all 457 rows (motor torques tau/i_g, two-sided bounds).
  energy  T fixed to 1.5 * T_min(dx) of the torque variant (68 variables), objective
          sum_ik (Q_ik / T)^2, all 457 rows.

Row order inside each block: time/control-point index outer, joint index fastest (the order of
w). Terminal block: x_E, y_E, xdot_E, ydot_E, sum_i qdot_i, qddot_1..4 (all at tau = 1).

Dynamics written by hand: for a planar chain of uniform rods in absolute angles
theta = S q (S lower-triangular ones), with a_ij = l_j (j < i), l_i/2 (j = i), 0 (j > i) and
mu_jk = sum_i m_i a_ij a_ik, the Lagrange equations are
  tau_theta_j = sum_k mu_jk [cos(th_j - th_k) thdd_k + sin(th_j - th_k) thd_k^2] + I_j thdd_j,
I_j = m_j l_j^2/12; joint torques tau = S^T tau_theta + i_g^2 J_m qdd + d qd + c tanh(qd/0.01).
The script cross-checks this against a symbolic Lagrange derivation (CasADi AD) at random
states.

Verifier: 1000 uniform tau in [0, 1]; reports max_i |value_i|/limit_i - 1 for qdot, qddot and
the motor torques (positive = exceeded), and max(x_E - x_max), max(y_det - y_E) in metres.

Usage: python3 benches/peers/casadi_scara4.py          (dx = 0.80, three variants, timed)
       python3 benches/peers/casadi_scara4.py --all    (full grid; rewrites
                                                        benches/peers/reference/scara4_casadi.json)
"""
import json
import os
import sys
import time
import timeit

try:
    import casadi as ca
    import numpy as np
except ImportError as err:  # pragma: no cover
    print(f"casadi scara4 peer skipped: {err}")
    sys.exit(0)

# ---------------------------------------------------------------- robot
L = np.array([0.30, 0.30, 0.30, 0.15])
MASS = np.array([0.8, 0.6, 0.4, 0.2])
I_G = np.array([50.0, 50.0, 30.0, 30.0])
J_M = np.array([3.3e-6, 3.3e-6, 1.5e-6, 1.5e-6])
J_REFL = I_G**2 * J_M
D_VISC = np.array([0.5, 0.5, 0.2, 0.2])
C_COUL = np.array([0.3, 0.3, 0.1, 0.1])
MMOT_MAX = np.array([0.336, 0.336, 0.142, 0.142])
Q_MAX = 1.65
QD_MAX = np.array([2.51, 2.51, 5.81, 5.81])
QDD_MAX = np.array([40.0, 40.0, 80.0, 80.0])
Q0 = np.array([-0.5, 1.0, 1.2, 1.1])
V_B = 0.2
Y_DET = -0.25
N = 4

A_COEF = np.zeros((N, N))  # a_ij: lever of link j's angle on COM i
for i in range(N):
    for j in range(i):
        A_COEF[i, j] = L[j]
    A_COEF[i, i] = L[i] / 2
MU = np.einsum("i,ij,ik->jk", MASS, A_COEF, A_COEF)
I_COM = MASS * L**2 / 12


def theta(q):
    th, acc = [], 0
    for i in range(N):
        acc = acc + q[i]
        th.append(acc)
    return th


def ee_pos(q, lib=ca):
    th = theta(q)
    x = sum(L[i] * lib.cos(th[i]) for i in range(N))
    y = sum(L[i] * lib.sin(th[i]) for i in range(N))
    return x, y


def ee_vel(q, qd):
    th, thd = theta(q), theta(qd)
    xd = sum(-L[i] * ca.sin(th[i]) * thd[i] for i in range(N))
    yd = sum(L[i] * ca.cos(th[i]) * thd[i] for i in range(N))
    return xd, yd


def joint_torque(q, qd, qdd, lib=ca):
    """Hand-written inverse dynamics tau = M q'' + C q' + d q' + c tanh(q'/0.01)."""
    th, thd, thdd = theta(q), theta(qd), theta(qdd)
    tau_th = []
    for j in range(N):
        s = I_COM[j] * thdd[j]
        for k in range(N):
            s = s + MU[j, k] * (lib.cos(th[j] - th[k]) * thdd[k] + lib.sin(th[j] - th[k]) * thd[k] ** 2)
        tau_th.append(s)
    tau = []
    for i in range(N):  # S^T: joint i moves links i..N-1
        t = sum(tau_th[j] for j in range(i, N))
        t = t + J_REFL[i] * qdd[i] + D_VISC[i] * qd[i] + C_COUL[i] * lib.tanh(qd[i] / 0.01)
        tau.append(t)
    return tau


def check_dynamics():
    """Compare with Lagrange's equations derived by CasADi AD from the kinetic energy."""
    q, qd, qdd = ca.SX.sym("q", N), ca.SX.sym("qd", N), ca.SX.sym("qdd", N)
    th, thd = theta(q), theta(qd)
    ekin = 0
    for i in range(N):
        vx = sum(-A_COEF[i, j] * ca.sin(th[j]) * thd[j] for j in range(N))
        vy = sum(A_COEF[i, j] * ca.cos(th[j]) * thd[j] for j in range(N))
        ekin += 0.5 * MASS[i] * (vx**2 + vy**2) + 0.5 * I_COM[i] * thd[i] ** 2
        ekin += 0.5 * J_REFL[i] * qd[i] ** 2
    dT_dqd = ca.gradient(ekin, qd)
    ddt = ca.jtimes(dT_dqd, q, qd) + ca.jtimes(dT_dqd, qd, qdd)
    tau_lag = ddt - ca.gradient(ekin, q) + D_VISC * qd + C_COUL * ca.tanh(qd / 0.01)
    tau_hand = ca.vertcat(*joint_torque(q, qd, qdd))
    fun = ca.Function("chk", [q, qd, qdd], [tau_lag - tau_hand])
    rng = np.random.default_rng(1)
    for _ in range(20):
        err = np.abs(np.array(fun(rng.normal(size=N), 3 * rng.normal(size=N), 30 * rng.normal(size=N))))
        assert err.max() < 1e-12, err


# ---------------------------------------------------------------- B-spline transcription
NCP, DEG, NCH, NVER = 20, 3, 50, 1000
KNOTS = np.concatenate([[0.0] * 3, np.linspace(0.0, 1.0, 18), [1.0] * 3])  # 24 knots
assert len(KNOTS) == 24


def basis(knots, p, n, tau):
    """Cox-de Boor: matrix (len(tau), n) of N_{k,p}(tau); tau = 1 uses the last span."""
    tau = np.atleast_1d(np.asarray(tau, float))
    out = np.zeros((len(tau), n))
    for r, t in enumerate(tau):
        b = np.zeros(len(knots) - 1)
        span = np.searchsorted(knots, t, side="right") - 1
        span = min(span, len(knots) - p - 2)
        while knots[span] == knots[span + 1]:
            span -= 1
        b[span] = 1.0
        for d in range(1, p + 1):
            nb = np.zeros(len(knots) - 1 - d)
            for k in range(len(nb)):
                v = 0.0
                if knots[k + d] > knots[k]:
                    v += (t - knots[k]) / (knots[k + d] - knots[k]) * b[k]
                if knots[k + d + 1] > knots[k + 1]:
                    v += (knots[k + d + 1] - t) / (knots[k + d + 1] - knots[k + 1]) * b[k + 1]
                nb[k] = v
            b = nb
        out[r] = b[:n]
    return out


U = KNOTS
DQ = np.array([3.0 / (U[k + 4] - U[k + 1]) for k in range(NCP - 1)])  # Q_k = DQ_k (P_{k+1}-P_k)
DA = np.array([2.0 / (U[k + 4] - U[k + 2]) for k in range(NCP - 2)])  # A_k = DA_k (Q_{k+1}-Q_k)
GREVILLE = np.array([(U[k + 1] + U[k + 2] + U[k + 3]) / 3 for k in range(NCP)])
TAU_CH = np.arange(NCH) / (NCH - 1)
B0 = basis(U, 3, NCP, TAU_CH)
B1 = basis(U[1:-1], 2, NCP - 1, TAU_CH)
B2 = basis(U[2:-2], 1, NCP - 2, TAU_CH)


def deriv_cps(P, lib=np):
    """P: (N, 20) -> Q (N, 19), A (N, 18) (derivatives w.r.t. tau)."""
    Q = (P[:, 1:] - P[:, :-1]) * DQ[None, :] if lib is np else ca.horzcat(
        *[DQ[k] * (P[:, k + 1] - P[:, k]) for k in range(NCP - 1)])
    A = (Q[:, 1:] - Q[:, :-1]) * DA[None, :] if lib is np else ca.horzcat(
        *[DA[k] * (Q[:, k + 1] - Q[:, k]) for k in range(NCP - 2)])
    return Q, A


def full_P(wP, lib=np):
    """Decision part (68 values, joint fastest) -> P (N, 20) with P[:, 0:3] = q0."""
    if lib is np:
        return np.hstack([np.tile(Q0[:, None], (1, 3)), np.asarray(wP).reshape(NCP - 3, N).T])
    return ca.horzcat(ca.DM(np.tile(Q0[:, None], (1, 3))), ca.reshape(wP, N, NCP - 3))


def build(dx, variant, T_fixed=None):
    """Returns (solver, args, meta) for one case."""
    wP = ca.SX.sym("wP", N * (NCP - 3))
    if variant == "energy":
        T = ca.DM(T_fixed)
        w = wP
    else:
        Tsym = ca.SX.sym("T")
        T = Tsym
        w = ca.vertcat(wP, Tsym)
    P = full_P(wP, ca)
    Q, A = deriv_cps(P, ca)
    g, lbg, ubg = [], [], []
    # velocity control points
    for k in range(NCP - 1):
        for i in range(N):
            g.append(Q[i, k] / T); lbg.append(-QD_MAX[i]); ubg.append(QD_MAX[i])
    for k in range(NCP - 2):
        for i in range(N):
            g.append(A[i, k] / T**2); lbg.append(-QDD_MAX[i]); ubg.append(QDD_MAX[i])
    qs, qds, qdds = [], [], []
    for j in range(NCH):
        qs.append([sum(B0[j, k] * P[i, k] for k in range(NCP) if B0[j, k] != 0) for i in range(N)])
        qds.append([sum(B1[j, k] * Q[i, k] for k in range(NCP - 1) if B1[j, k] != 0) / T for i in range(N)])
        qdds.append([sum(B2[j, k] * A[i, k] for k in range(NCP - 2) if B2[j, k] != 0) / T**2 for i in range(N)])
    if variant != "accel":
        for j in range(NCH):
            tau = joint_torque(qs[j], qds[j], qdds[j])
            for i in range(N):
                g.append(tau[i] / I_G[i]); lbg.append(-MMOT_MAX[i]); ubg.append(MMOT_MAX[i])
    xmax = dx + 0.02
    pos = [ee_pos(qs[j]) for j in range(NCH)]
    for j in range(NCH):
        g.append(pos[j][0]); lbg.append(-ca.inf); ubg.append(xmax)
    for j in range(NCH):
        g.append(pos[j][1]); lbg.append(Y_DET); ubg.append(ca.inf)
    qT = [P[i, NCP - 1] for i in range(N)]
    qdT = [Q[i, NCP - 2] / T for i in range(N)]
    qddT = [A[i, NCP - 3] / T**2 for i in range(N)]
    xT, yT = ee_pos(qT)
    xdT, ydT = ee_vel(qT, qdT)
    term = [xT - dx, yT - (Y_DET + V_B * T), xdT, ydT - V_B, sum(qdT)] + qddT
    for e in term:
        g.append(e); lbg.append(0.0); ubg.append(0.0)
    g = ca.vertcat(*g)
    if variant == "energy":
        f = ca.sumsqr(Q / T)
    else:
        f = Tsym
    nlp = {"x": w, "f": f, "g": g}
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-8, "ipopt.sb": "yes",
            "ipopt.max_iter": 3000, "record_time": True}
    solver = ca.nlpsol(f"scara4_{variant}", "ipopt", nlp, opts)
    # cold initial guess
    T0 = 1.0 if variant != "energy" else T_fixed
    qf = ik(dx, Y_DET + V_B * T0)
    s = 3 * GREVILLE**2 - 2 * GREVILLE**3
    P0 = Q0[:, None] + (qf - Q0)[:, None] * s[None, :]
    x0 = list(P0[:, 3:].T.reshape(-1))
    lbx = [-Q_MAX] * len(x0)
    ubx = [Q_MAX] * len(x0)
    if variant != "energy":
        x0 += [T0]; lbx += [0.05]; ubx += [5.0]
    args = dict(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    meta = dict(nlp=nlp, n_rows=int(g.shape[0]), n_vars=int(w.shape[0]), qf=qf)
    return solver, args, meta


_IK = {}


def ik(x, y):
    if "s" not in _IK:
        q = ca.SX.sym("q", N)
        tgt = ca.SX.sym("tgt", 2)
        ex, ey = ee_pos(q)
        _IK["s"] = ca.nlpsol("ik", "ipopt", {"x": q, "p": tgt, "f": ca.sumsqr(q - Q0),
                                             "g": ca.vertcat(ex, ey) - tgt},
                             {"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-12,
                              "ipopt.sb": "yes"})
    r = _IK["s"](x0=Q0, p=[x, y], lbx=-Q_MAX, ubx=Q_MAX, lbg=0, ubg=0)
    assert _IK["s"].stats()["success"], _IK["s"].stats()["return_status"]
    return np.array(r["x"]).ravel()


# ---------------------------------------------------------------- verifier
TAU_V = np.linspace(0.0, 1.0, NVER)
V0 = basis(U, 3, NCP, TAU_V)
V1 = basis(U[1:-1], 2, NCP - 1, TAU_V)
V2 = basis(U[2:-2], 1, NCP - 2, TAU_V)


def verify(dx, wP, T):
    P = full_P(wP)
    Q, A = deriv_cps(P)
    q = V0 @ P.T
    qd = V1 @ Q.T / T
    qdd = V2 @ A.T / T**2
    tau = np.array(joint_torque(q.T, qd.T, qdd.T, lib=np)).T
    x, y = ee_pos(q.T, lib=np)
    return {
        "q": float(np.max(np.abs(q) / Q_MAX - 1)),
        "qd": float(np.max(np.abs(qd) / QD_MAX - 1)),
        "qdd": float(np.max(np.abs(qdd) / QDD_MAX - 1)),
        "mmot": float(np.max(np.abs(tau / I_G) / MMOT_MAX - 1)),
        "x_E_minus_xmax_m": float(np.max(x - (dx + 0.02))),
        "ydet_minus_y_E_m": float(np.max(Y_DET - y)),
        "terminal_pos_err_m": float(np.hypot(x[-1] - dx, y[-1] - (Y_DET + V_B * T))),
    }


def solve_case(dx, variant, T_fixed=None, reps=3):
    solver, args, meta = build(dx, variant, T_fixed)
    best, res, st = np.inf, None, None
    for _ in range(reps):
        r = solver(**args)
        s = solver.stats()
        best = min(best, s["t_wall_total"])
        res, st = r, s
    w = np.array(res["x"]).ravel()
    T = T_fixed if variant == "energy" else float(w[-1])
    wP = w[: N * (NCP - 3)]
    out = {
        "dx": dx, "variant": variant, "T": T,
        "J_E": float(res["f"]) if variant == "energy" else None,
        "iterations": int(st["iter_count"]), "status": st["return_status"],
        "success": bool(st["success"]), "solve_time_s": float(best),
        "n_vars": meta["n_vars"], "n_rows": meta["n_rows"],
        "q_f_guess": meta["qf"].tolist(),
        "w": w.tolist(), "max_violation": verify(dx, wP, T),
        "ipopt_callback_time_per_call_s": {
            k[7:]: st[k] / st["n_call_" + k[7:]] for k in st
            if k.startswith("t_wall_nlp") and st.get("n_call_" + k[7:], 0) > 0},
    }
    return out, solver, args, meta, res


def time_derivatives(meta, res):
    nlp = meta["nlp"]
    w, f, g = nlp["x"], nlp["f"], nlp["g"]
    lam = ca.SX.sym("lam", g.shape[0])
    sigma = ca.SX.sym("sigma")
    lag = sigma * f + ca.dot(lam, g)
    hess = ca.tril(ca.hessian(lag, w)[0])
    fun = ca.Function("derivs", [w, lam, sigma],
                      [f, ca.gradient(f, w), g, ca.jacobian(g, w), hess])
    x, l = res["x"], res["lam_g"]
    reps = 200
    best = min(timeit.repeat(lambda: fun(x, l, 1.0), number=reps, repeat=5)) / reps
    jac = ca.jacobian(g, w)
    return best, int(jac.nnz()), int(hess.nnz())


def line(c):
    v = c["max_violation"]
    val = f"J_E = {c['J_E']:.10f}" if c["variant"] == "energy" else f"T = {c['T']:.10f}"
    return (f"casadi+ipopt scara4 dx={c['dx']:.2f} {c['variant']:6s}: {val}, {c['iterations']} it, "
            f"{c['solve_time_s'] * 1e3:.1f} ms, {c['status']}, viol mmot {v['mmot']:+.4f} "
            f"qd {v['qd']:+.2e} qdd {v['qdd']:+.2e} x {v['x_E_minus_xmax_m']:+.1e} y {v['ydet_minus_y_E_m']:+.1e}")


def main():
    check_dynamics()
    full = "--all" in sys.argv
    grid = [round(0.60 + 0.05 * k, 2) for k in range(9)] if full else [0.80]
    cases, deriv = [], None
    for dx in grid:
        acc, *_ = solve_case(dx, "accel")
        print(line(acc), flush=True)
        tor, _, _, meta, res = solve_case(dx, "torque")
        print(line(tor), flush=True)
        if abs(dx - 0.80) < 1e-12:
            t, nnzj, nnzh = time_derivatives(meta, res)
            deriv = {"dx": 0.80, "variant": "torque", "time_per_call_s": t,
                     "outputs": "f, grad f, g, jac g, tril(hess L)", "jac_nnz": nnzj, "hess_nnz": nnzh}
            cb = tor["ipopt_callback_time_per_call_s"]
            print("casadi scara4 callbacks inside ipopt (us per call): "
                  + ", ".join(f"{k} {v * 1e6:.1f}" for k, v in sorted(cb.items())), flush=True)
            print(f"casadi scara4 derivatives (f, grad f, g, jac g [{nnzj} nnz], hess L "
                  f"[{nnzh} nnz, lower]) at dx=0.80 torque: {t * 1e6:.1f} us per call", flush=True)
        en, *_ = solve_case(dx, "energy", T_fixed=1.5 * tor["T"])
        print(line(en), flush=True)
        cases += [acc, tor, en]
    if full:
        path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "reference", "scara4_casadi.json")
        os.makedirs(os.path.dirname(path), exist_ok=True)
        doc = {
            "spec": "../shared/reference/scara4-conveyor.md",
            "producer": "benches/peers/casadi_scara4.py --all",
            "casadi": ca.__version__, "ipopt_tol": 1e-8,
            "w_layout": "vec(P[:, 3:20]) column-major, joint fastest (68), then T (absent for energy)",
            "row_order": "vel (k outer, joint fastest) 76, acc 72, torque (check point outer, joint fastest) "
                         "200 [dropped in accel: 257 rows], x_E 50, y_E 50, terminal 9 "
                         "(x_E-dx, y_E-(y_det+v_B T), xdot_E, ydot_E-v_B, sum qdot, qddot_1..4)",
            "energy_T": "1.5 * T of the torque variant at the same dx",
            "violation_def": "max over 1000 uniform tau of max_i |v_i|/limit_i - 1 (q, qd, qdd, mmot); "
                             "work space in metres",
            "derivative_eval": deriv, "cases": cases,
        }
        with open(path, "w") as fh:
            json.dump(doc, fh, indent=1)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
