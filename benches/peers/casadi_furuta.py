#!/usr/bin/env python3
"""Peer of the Furuta (rotary) pendulum swing-up benchmark
(../shared/reference/furuta-swingup.md, thesis Sec. 4.1 and Ex. 4.2) in CasADi + Ipopt
(exact Hessian, tol 1e-8).

Model (derived by hand, cross-checked against CasADi AD of the Lagrangian built from the
thin-rod kinetic energy T_rod = m/6 (|v_a|^2 + v_a.v_b + |v_b|^2), v_a, v_b the end velocities):
arm frame e1 = (cos q1, sin q1, 0), e2 = (-sin q1, cos q1, 0); a pendulum point at distance s
from the pivot is p = L1 e1 + s (-sin q2 e2 + cos q2 e_z) (q2 = 0 up, rotation about e1), so
  |p'|^2 = s^2 sin^2 q2 qd1^2 + (L1 qd1 - s cos q2 qd2)^2 + s^2 sin^2 q2 qd2^2 ... (exactly:
  s^2 sin^2 q2 qd1^2 + L1^2 qd1^2 - 2 L1 s cos q2 qd1 qd2 + s^2 qd2^2).
Integrating over both rods (arm: m1 L1^2/3 about z, i.e. m l^2/12 + m (l/2)^2):
  T = 1/2 [(alpha + beta sin^2 q2) qd1^2 - 2 gamma cos q2 qd1 qd2 + beta qd2^2],
  V = delta cos q2,
with alpha = m1 L1^2/3 + m2 L1^2, beta = m2 L2^2/3, gamma = m2 L1 L2/2, delta = m2 g L2/2.
Lagrange:
  (alpha + beta s2^2) qdd1 - gamma c2 qdd2 + 2 beta s2 c2 qd1 qd2 + gamma s2 qd2^2 = u - b1 qd1
  -gamma c2 qdd1 + beta qdd2 - beta s2 c2 qd1^2 - delta s2                      = -b2 qd2
(s2 = sin q2, c2 = cos q2). Energy T + V is conserved for u = b = 0: checked by a 2 s RK4
simulation with 20000 steps (relative drift asserted < 1e-8).

Task 1 (BVP, single shooting): u(t) = sum_{k=1..10} a_k (1 - cos(2 pi k t / T)), T = 2.6,
RK4 with 1000 steps (u evaluated at the stage times), min sum a_k^2 s.t. q2(T) = 0,
qd1(T) = qd2(T) = 0, |u(t_j)| <= 0.4 at t_j = j T / 499, j = 0..499 (linear rows in a), a0 = 0.
Task 2 (min int u^2 dt, multiple shooting): N = 100, h = T/N, u piecewise constant with
u_0 = u_99 = 0, RK4 with 4 sub-steps per interval, objective sum h u_k^2, state boxes
|q1| <= 20, |q2| <= 10, |qd1| <= 30, |qd2| <= 40, |u| <= 0.4; w = (x_0, u_0, x_1, u_1, ...,
x_99, u_99, x_100), x = (q1, q2, qd1, qd2); initial guess q2 linear pi -> 0 at the nodes,
other states 0, u = 0.
Both re-simulate the optimal input with a 10x finer RK4 and report the terminal error.

Usage: python3 benches/peers/casadi_furuta.py           (solve, check, print)
       python3 benches/peers/casadi_furuta.py --write   (also rewrite
                                                         benches/peers/reference/furuta_casadi.json;
                                                         without the flag the committed reference,
                                                         which holds timings, stays untouched)
       python3 benches/peers/casadi_furuta.py --refined [--write]
                                                        (task 1 with 2000 RK4 steps; task 2 with
                                                         128 sub-steps and tol 1e-10 from task 2's
                                                         solution: the plans of bahn's
                                                         refinement; --write
                                                         stores reference/furuta_casadi_refined.json)
"""
import json
import math
import os
import sys
import time

try:
    import casadi as ca
    import numpy as np
except ImportError as err:  # pragma: no cover
    print(f"casadi furuta peer skipped: {err}")
    sys.exit(0)

L1, M1, L2, M2, G = 0.20, 0.30, 0.30, 0.10, 9.81
B1, B2 = 5e-3, 5e-4
U_MAX = 0.4
T_END = 2.6
X0 = [0.0, math.pi, 0.0, 0.0]
ALPHA = M1 * L1**2 / 3 + M2 * L1**2
BETA = M2 * L2**2 / 3
GAMMA = M2 * L1 * L2 / 2
DELTA = M2 * G * L2 / 2
OPTS = {"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-8, "ipopt.sb": "yes",
        "ipopt.max_iter": 3000, "record_time": True}


def rhs_hand(x, u, b1=B1, b2=B2):
    q2, qd1, qd2 = x[1], x[2], x[3]
    s, c = ca.sin(q2), ca.cos(q2)
    M = ca.vertcat(ca.horzcat(ALPHA + BETA * s**2, -GAMMA * c), ca.horzcat(-GAMMA * c, BETA))
    h = ca.vertcat(2 * BETA * s * c * qd1 * qd2 + GAMMA * s * qd2**2 + b1 * qd1 - u,
                   -BETA * s * c * qd1**2 - DELTA * s + b2 * qd2)
    qdd = ca.solve(M, -h)
    return ca.vertcat(qd1, qd2, qdd)


def energy(x):
    q2, qd1, qd2 = x[1], x[2], x[3]
    s, c = ca.sin(q2), ca.cos(q2)
    return 0.5 * ((ALPHA + BETA * s**2) * qd1**2 - 2 * GAMMA * c * qd1 * qd2 + BETA * qd2**2) + DELTA * c


def check_model():
    """Lagrange by CasADi AD from positions; compare with the hand model; energy drift."""
    q, qd, qdd = ca.SX.sym("q", 2), ca.SX.sym("qd", 2), ca.SX.sym("qdd", 2)
    e1 = ca.vertcat(ca.cos(q[0]), ca.sin(q[0]), 0)
    e2 = ca.vertcat(-ca.sin(q[0]), ca.cos(q[0]), 0)
    ez = ca.DM([0, 0, 1])

    def vel(p):
        return ca.jtimes(p, q, qd)

    a_tip = L1 * e1
    p_top = a_tip + L2 * (-ca.sin(q[1]) * e2 + ca.cos(q[1]) * ez)
    ekin = M1 / 6 * ca.sumsqr(vel(a_tip))  # arm from the origin (v = 0) to its tip
    va, vb = vel(a_tip), vel(p_top)
    ekin += M2 / 6 * (ca.sumsqr(va) + ca.dot(va, vb) + ca.sumsqr(vb))
    epot = M2 * G * (a_tip[2] + p_top[2]) / 2
    lag = ekin - epot
    dl = ca.gradient(lag, qd)
    lhs = ca.jtimes(dl, q, qd) + ca.jtimes(dl, qd, qdd) - ca.gradient(lag, q)
    u = ca.SX.sym("u")
    x = ca.vertcat(q, qd)
    res = lhs - ca.vertcat(u - B1 * qd[0], -B2 * qd[1])
    qdd_hand = rhs_hand(x, u)[2:]
    chk = ca.Function("chk", [q, qd, u], [ca.substitute(res, qdd, qdd_hand),
                                          ekin + epot - energy(x)])
    rng = np.random.default_rng(3)
    for _ in range(20):
        r, de = chk(rng.normal(size=2) * 2, rng.normal(size=2) * 3, rng.normal())
        assert np.abs(np.array(r)).max() < 1e-12 and abs(float(de)) < 1e-14, (r, de)
    # energy conservation, u = 0, no friction
    xs = ca.SX.sym("x", 4)
    f0 = ca.Function("f0", [xs], [rhs_hand(xs, 0, 0.0, 0.0)])
    n, tf = 20000, 2.0
    step = ca.Function("st", [xs], [rk4(lambda z: f0(z), xs, tf / n)])
    xe = ca.DM([0.3, 0.5, 2.0, 1.0])
    e0 = float(ca.Function("e", [xs], [energy(xs)])(xe))
    xe_end = step.fold(n)(xe)
    drift = abs(float(ca.Function("e", [xs], [energy(xs)])(xe_end)) - e0) / abs(e0)
    assert drift < 1e-8, drift
    return drift


def best_of_3(solver, **args):
    """Three solves from the same start: the last result, its stats and the fastest wall time."""
    best = math.inf
    for _ in range(3):
        r = solver(**args)
        st = solver.stats()
        best = min(best, st["t_wall_total"])
    return r, st, best


def rk4(f, x, h):
    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


XS, US = ca.SX.sym("x", 4), ca.SX.sym("u")
F = ca.Function("f", [XS, US], [rhs_hand(XS, US)])


def rk4_u(x, h, u0, um, u1):
    k1 = F(x, u0)
    k2 = F(x + h / 2 * k1, um)
    k3 = F(x + h / 2 * k2, um)
    k4 = F(x + h * k3, u1)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


# ---------------------------------------------------------------- task 1
NA = 10


def u_series(a, t):
    return sum(a[k] * (1 - np.cos(2 * np.pi * (k + 1) * t / T_END)) for k in range(NA))


def simulate_series(nsteps):
    """Function a -> x(T) with RK4 of nsteps steps and continuous u(t)."""
    a = ca.SX.sym("a", NA)
    x, t = ca.SX.sym("x", 4), ca.SX.sym("t")
    h = T_END / nsteps

    def u(tt):
        return sum(a[k] * (1 - ca.cos(2 * ca.pi * (k + 1) * tt / T_END)) for k in range(NA))

    step = ca.Function("step", [x, t, a], [rk4_u(x, h, u(t), u(t + h / 2), u(t + h)), t + h])
    xm, tm, am = ca.MX.sym("x", 4), ca.MX.sym("t"), ca.MX.sym("a", NA)
    body = ca.Function("body", [ca.vertcat(xm, tm), am], [ca.vertcat(*step(xm, tm, am))])
    run = body.fold(nsteps)
    z = run(ca.vertcat(ca.DM(X0), 0), am)
    return ca.Function("sim", [am], [z[:4]])


def task1(nsteps=1000):
    sim = simulate_series(nsteps)
    a = ca.MX.sym("a", NA)
    xT = sim(a)
    tj = np.arange(500) * T_END / 499
    Umat = np.array([[1 - math.cos(2 * math.pi * (k + 1) * t / T_END) for k in range(NA)] for t in tj])
    g = ca.vertcat(xT[1], xT[2], xT[3], ca.mtimes(ca.DM(Umat), a))
    lbg = [0, 0, 0] + [-U_MAX] * 500
    ubg = [0, 0, 0] + [U_MAX] * 500
    solver = ca.nlpsol("furuta_bvp", "ipopt", {"x": a, "f": ca.sumsqr(a), "g": g}, OPTS)
    r, st, best = best_of_3(solver, x0=np.zeros(NA), lbg=lbg, ubg=ubg)
    av = np.array(r["x"]).ravel()
    x_c = np.array(sim(av)).ravel()
    x_f = np.array(simulate_series(10000)(av)).ravel()
    tv = np.linspace(0, T_END, 5001)
    return {
        "objective_sum_a2": float(r["f"]), "iterations": int(st["iter_count"]),
        "status": st["return_status"], "success": bool(st["success"]), "solve_time_s": best,
        "a": av.tolist(), "x_T_rk4_1000": x_c.tolist(), "q1_T": float(x_c[0]),
        "x_T_rk4_10000": x_f.tolist(),
        "terminal_error_fine": float(np.linalg.norm(x_f[1:] - [0, 0, 0])),
        "fine_minus_coarse_x_T": (x_f - x_c).tolist(),
        "max_abs_u_5001pts": float(np.max(np.abs(u_series(av, tv)))),
        "int_u2_dt_5001pts": float(np.trapezoid(u_series(av, tv) ** 2, tv)),
    }


# ---------------------------------------------------- task 1 with a B-spline input
DEG, NCP = 3, 6
NB = NCP - 2  # u(0) = u(T) = 0: the end control points are 0


def bspline_inner(tau):
    """Inner cubic B-spline basis functions (open-uniform knots on [0, 1], NCP functions,
    the first and last dropped) at tau, by the Cox-de Boor recursion."""
    inner = NCP - DEG - 1
    knots = [0.0] * (DEG + 1) + [(i + 1) / (inner + 1) for i in range(inner)] + [1.0] * (DEG + 1)
    tau = min(max(tau, 0.0), 1.0)
    # degree 0 (the last non-empty span is closed at tau = 1)
    nb = [1.0 if (knots[i] <= tau < knots[i + 1]) or (tau == 1.0 and knots[i] < knots[i + 1] == 1.0)
          else 0.0 for i in range(len(knots) - 1)]
    for d in range(1, DEG + 1):
        nxt = []
        for i in range(len(knots) - 1 - d):
            v = 0.0
            if knots[i + d] > knots[i]:
                v += (tau - knots[i]) / (knots[i + d] - knots[i]) * nb[i]
            if knots[i + d + 1] > knots[i + 1]:
                v += (knots[i + d + 1] - tau) / (knots[i + d + 1] - knots[i + 1]) * nb[i + 1]
            nxt.append(v)
        nb = nxt
    return nb[1:NCP - 1]


def simulate_bspline(nsteps):
    """Function a -> x(T) for the inner B-spline coefficients, RK4 with nsteps steps, u at
    each step's start, middle and end."""
    h = T_END / nsteps
    x, a = ca.SX.sym("x", 4), ca.SX.sym("a", NB)
    ph = ca.SX.sym("phi", 3 * NB)
    u0, um, u1 = (ca.dot(ph[i * NB:(i + 1) * NB], a) for i in range(3))
    step = ca.Function("step", [x, ph, a], [rk4_u(x, h, u0, um, u1)])
    phis = np.array([[*bspline_inner(k / nsteps), *bspline_inner((k + 0.5) / nsteps),
                      *bspline_inner((k + 1) / nsteps)] for k in range(nsteps)]).T
    run = step.fold(nsteps)
    am = ca.MX.sym("a", NB)
    return ca.Function("sim", [am], [run(ca.DM(X0), ca.DM(phis), ca.repmat(am, 1, nsteps))])


def task1_bspline():
    sim = simulate_bspline(1000)
    a = ca.MX.sym("a", NB)
    xT = sim(a)
    tj = np.arange(500) / 499
    Umat = np.array([bspline_inner(t) for t in tj])
    g = ca.vertcat(xT[1], xT[2], xT[3], ca.mtimes(ca.DM(Umat), a))
    lbg = [0, 0, 0] + [-U_MAX] * 500
    ubg = [0, 0, 0] + [U_MAX] * 500
    solver = ca.nlpsol("furuta_bvp_bspline", "ipopt", {"x": a, "f": ca.sumsqr(a), "g": g}, OPTS)
    x0 = [U_MAX * (-1) ** k for k in range(NB)]  # alternating signs at the input limit
    r, st, best = best_of_3(solver, x0=x0, lbg=lbg, ubg=ubg)
    av = np.array(r["x"]).ravel()
    x_c = np.array(sim(av)).ravel()
    x_f = np.array(simulate_bspline(10000)(av)).ravel()
    tv = np.linspace(0, 1, 5001)
    uv = np.array([bspline_inner(t) for t in tv]) @ av
    return {
        "basis": f"cubic B-spline, {NCP} control points (open uniform), the end ones 0",
        "initial_guess": x0,
        "objective_sum_c2": float(r["f"]), "iterations": int(st["iter_count"]),
        "status": st["return_status"], "success": bool(st["success"]), "solve_time_s": best,
        "c": av.tolist(), "x_T_rk4_1000": x_c.tolist(), "q1_T": float(x_c[0]),
        "x_T_rk4_10000": x_f.tolist(),
        "terminal_error_fine": float(np.linalg.norm(x_f[1:] - [0, 0, 0])),
        "max_abs_u_5001pts": float(np.max(np.abs(uv))),
    }


# ---------------------------------------------------------------- task 2
N_MS, N_SUB = 100, 4


def interval_fun(nsub):
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u")
    h = T_END / N_MS / nsub
    z = x
    for _ in range(nsub):
        z = rk4_u(z, h, u, u, u)
    return ca.Function("phi", [x, u], [z])


def ms_variables():
    """The multiple-shooting variables (x_0, u_0, ..., x_99, u_99, x_100), their bounds (x_0
    fixed, the state boxes, u = 0 on the first and the last interval) and the specification's
    initial guess (q2 linear from pi to 0, the rest 0)."""
    X = [ca.SX.sym(f"x{k}", 4) for k in range(N_MS + 1)]
    U = [ca.SX.sym(f"u{k}") for k in range(N_MS)]
    w, lbw, ubw, w0 = [], [], [], []
    xb = [20.0, 10.0, 30.0, 40.0]
    for k in range(N_MS + 1):
        w.append(X[k])
        if k == 0:
            lbw += X0; ubw += X0
        else:
            lbw += [-v for v in xb]; ubw += xb
        w0 += [0.0, math.pi * (1 - k / N_MS), 0.0, 0.0]
        if k < N_MS:
            w.append(U[k])
            ub = 0.0 if k in (0, N_MS - 1) else U_MAX
            lbw.append(-ub); ubw.append(ub); w0.append(0.0)
    return X, U, w, lbw, ubw, w0


def task2():
    phi = interval_fun(N_SUB)
    h = T_END / N_MS
    X, U, w, lbw, ubw, w0 = ms_variables()
    g = [phi(X[k], U[k]) - X[k + 1] for k in range(N_MS)]
    g.append(X[N_MS][1:])
    g = ca.vertcat(*g)
    f = h * ca.sumsqr(ca.vertcat(*U))
    solver = ca.nlpsol("furuta_ms", "ipopt", {"x": ca.vertcat(*w), "f": f, "g": g}, OPTS)
    r, st, best = best_of_3(solver, x0=w0, lbx=lbw, ubx=ubw, lbg=0, ubg=0)
    wv = np.array(r["x"]).ravel()
    idx_u = [k * 5 + 4 for k in range(N_MS)]
    uv = wv[idx_u]
    xT = wv[-4:]
    fine = interval_fun(N_SUB * 10)
    x = np.array(X0)
    for k in range(N_MS):
        x = np.array(fine(x, uv[k])).ravel()
    return {
        "objective_int_u2": float(r["f"]), "iterations": int(st["iter_count"]),
        "status": st["return_status"], "success": bool(st["success"]), "solve_time_s": best,
        "u": uv.tolist(), "x_T": xT.tolist(), "q1_T": float(xT[0]),
        "x_T_fine_rk4_40sub": x.tolist(),
        "terminal_error_fine": float(np.linalg.norm(x[1:])),
        "fine_minus_nodes_x_T": (x - xT).tolist(),
        "max_abs_u": float(np.max(np.abs(uv))),
        "w_layout": "(x_0, u_0, x_1, u_1, ..., x_99, u_99, x_100), x = (q1, q2, qd1, qd2)",
        "w": wv.tolist(),
    }


# ------------------------------------- task 2 refined (beyond the specification)
REFINED_SUB = 128
REFINED_TOL = 1e-10


def task2_refined(r2):
    """Task 2 with REFINED_SUB RK4 sub-steps per interval and Ipopt tol REFINED_TOL, started
    from task 2's solution: the plan bahn's state-space refinement ends at (the same variables;
    the interval function stays one call per interval in an MX graph)."""
    phi = interval_fun(REFINED_SUB)
    h = T_END / N_MS
    X = [ca.MX.sym(f"x{k}", 4) for k in range(N_MS + 1)]
    U = [ca.MX.sym(f"u{k}") for k in range(N_MS)]
    w = []
    for k in range(N_MS + 1):
        w.append(X[k])
        if k < N_MS:
            w.append(U[k])
    _, _, _, lbw, ubw, _ = ms_variables()
    g = [phi(X[k], U[k]) - X[k + 1] for k in range(N_MS)]
    g.append(X[N_MS][1:])
    g = ca.vertcat(*g)
    f = h * ca.sumsqr(ca.vertcat(*U))
    opts = dict(OPTS, **{"ipopt.tol": REFINED_TOL})
    solver = ca.nlpsol("furuta_ms_refined", "ipopt", {"x": ca.vertcat(*w), "f": f, "g": g}, opts)
    r = solver(x0=r2["w"], lbx=lbw, ubx=ubw, lbg=0, ubg=0)
    st = solver.stats()
    wv = np.array(r["x"]).ravel()
    return {
        "objective_int_u2": float(r["f"]), "substeps": REFINED_SUB, "ipopt_tol": REFINED_TOL,
        "iterations": int(st["iter_count"]), "status": st["return_status"],
        "success": bool(st["success"]), "solve_time_s": st["t_wall_total"],
        "start": "task 2's solution",
        "u": wv[[k * 5 + 4 for k in range(N_MS)]].tolist(),
    }


# ---------------------------------------------------- task 3 (beyond the specification)
T_WEIGHT = 0.03
T_BOUNDS = (0.5, 5.0)


def task3(r2):
    """Task 2 with a free duration: min int u^2 dt + T_WEIGHT T over T in T_BOUNDS, the same
    multiple shooting (h = T/N, RK4 with N_SUB sub-steps), started from task 2's solution with
    T = 2.6 s (the variables (w, T))."""
    x, u, tt = ca.SX.sym("x", 4), ca.SX.sym("u"), ca.SX.sym("T")
    h = tt / N_MS / N_SUB
    z = x
    for _ in range(N_SUB):
        z = rk4_u(z, h, u, u, u)
    phi = ca.Function("phi_t", [x, u, tt], [z])
    X, U, w, lbw, ubw, _ = ms_variables()
    T = ca.SX.sym("T")
    w.append(T)
    lbw.append(T_BOUNDS[0]); ubw.append(T_BOUNDS[1])
    g = [phi(X[k], U[k], T) - X[k + 1] for k in range(N_MS)]
    g.append(X[N_MS][1:])
    g = ca.vertcat(*g)
    f = T / N_MS * ca.sumsqr(ca.vertcat(*U)) + T_WEIGHT * T
    solver = ca.nlpsol("furuta_ms_free_t", "ipopt", {"x": ca.vertcat(*w), "f": f, "g": g}, OPTS)
    w0 = list(r2["w"]) + [T_END]
    r, st, best = best_of_3(solver, x0=w0, lbx=lbw, ubx=ubw, lbg=0, ubg=0)
    wv = np.array(r["x"]).ravel()
    return {
        "objective": float(r["f"]), "duration_T": float(wv[-1]), "time_weight": T_WEIGHT,
        "duration_bounds": list(T_BOUNDS), "iterations": int(st["iter_count"]),
        "status": st["return_status"], "success": bool(st["success"]), "solve_time_s": best,
        "start": "task 2's solution with T = 2.6 s",
        "u": wv[[k * 5 + 4 for k in range(N_MS)]].tolist(),
    }


def main_refined():
    """`--refined`: task 1 with 2000 RK4 steps, task 2, then task 2 refined; `--write`
    stores task 1's and the refined task 2's results in reference/furuta_casadi_refined.json."""
    r1 = task1(2000)
    print(f"casadi+ipopt furuta bvp (10 cos terms, 2000 RK4 steps): sum a^2 = "
          f"{r1['objective_sum_a2']:.12f}, {r1['iterations']} it, {r1['status']}", flush=True)
    r1["rk4_steps"] = 2000
    r2 = task2()
    rr = task2_refined(r2)
    print(f"casadi+ipopt furuta min-torque refined (MS N=100, {REFINED_SUB} sub-steps, tol "
          f"{REFINED_TOL:g}): int u^2 = {rr['objective_int_u2']:.12f}, {rr['iterations']} it, "
          f"{rr['solve_time_s']:.1f} s, {rr['status']}", flush=True)
    if "--write" in sys.argv:
        path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "reference",
                            "furuta_casadi_refined.json")
        doc = {"spec": "../shared/reference/furuta-swingup.md",
               "producer": "benches/peers/casadi_furuta.py --refined", "casadi": ca.__version__,
               "task1_refined": r1, "task2_refined": rr}
        with open(path, "w") as fh:
            json.dump(doc, fh, indent=1)
        print(f"wrote {path}")


def main():
    if "--refined" in sys.argv:
        main_refined()
        return
    t0 = time.perf_counter()
    drift = check_model()
    print(f"furuta model: hand EOM == AD Lagrange; energy drift (2 s, RK4 20000 steps) {drift:.2e}")
    r1 = task1()
    print(f"casadi+ipopt furuta bvp (10 cos terms): sum a^2 = {r1['objective_sum_a2']:.10f}, "
          f"{r1['iterations']} it, {r1['solve_time_s'] * 1e3:.1f} ms, {r1['status']}, "
          f"q1(T) = {r1['q1_T']:.6f}, fine re-sim terminal error {r1['terminal_error_fine']:.2e}, "
          f"max|u| {r1['max_abs_u_5001pts']:.4f}", flush=True)
    r1b = task1_bspline()
    print(f"casadi+ipopt furuta bvp (B-spline, {NCP} control points): sum c^2 = "
          f"{r1b['objective_sum_c2']:.10f}, {r1b['iterations']} it, {r1b['solve_time_s'] * 1e3:.1f} ms, "
          f"{r1b['status']}, q1(T) = {r1b['q1_T']:.6f}, fine re-sim terminal error "
          f"{r1b['terminal_error_fine']:.2e}, max|u| {r1b['max_abs_u_5001pts']:.4f}", flush=True)
    r2 = task2()
    print(f"casadi+ipopt furuta min-torque (MS N=100): int u^2 = {r2['objective_int_u2']:.10f}, "
          f"{r2['iterations']} it, {r2['solve_time_s'] * 1e3:.1f} ms, {r2['status']}, "
          f"q1(T) = {r2['q1_T']:.6f}, fine re-sim terminal error {r2['terminal_error_fine']:.2e}, "
          f"max|u| {r2['max_abs_u']:.4f}", flush=True)
    r3 = task3(r2)
    print(f"casadi+ipopt furuta time-weighted (MS N=100, free T): int u^2 + {T_WEIGHT} T = "
          f"{r3['objective']:.10f}, T = {r3['duration_T']:.6f}, {r3['iterations']} it, "
          f"{r3['solve_time_s'] * 1e3:.1f} ms, {r3['status']}", flush=True)
    doc = {"spec": "../shared/reference/furuta-swingup.md", "producer": "benches/peers/casadi_furuta.py",
           "casadi": ca.__version__, "ipopt_tol": 1e-8, "energy_drift_check": drift,
           "params": {"L1": L1, "m1": M1, "L2": L2, "m2": M2, "g": G, "b1": B1, "b2": B2,
                      "u_max": U_MAX, "T": T_END},
           "task1_bvp_cosine_single_shooting": r1, "task1_bvp_bspline6_single_shooting": r1b,
           "task2_min_torque_multiple_shooting": r2,
           "task3_time_weighted_multiple_shooting": r3}
    if "--write" in sys.argv:
        path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "reference", "furuta_casadi.json")
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "w") as fh:
            json.dump(doc, fh, indent=1)
        print(f"wrote {path}")
    print(f"furuta peer total {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
