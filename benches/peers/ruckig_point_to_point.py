#!/usr/bin/env python3
"""Exact time-optimal peer for the rest-to-rest point-to-point motions of `cargo xtask regress`:
Ruckig (offline calculation, jerk-limited, time / phase synchronization) and an independent
closed-form 1-DOF S-curve cross-check.

Motions (zero velocity and acceleration at both ends; the same limits on every joint unless a
list is given):
- ur5e: q_a = (0, -1.8, 1.6, -1.4, -1.57, 0) -> q_b = (2, -1, 0.6, -2.2, -0.8, 1.5) rad;
  |qd| <= pi rad/s (robots/ur5e.urdf), |qdd| <= 10 rad/s^2, |qddd| <= 100 rad/s^3.
- iiwa14: q_a = (0, 0.5, 0, -1.2, 0, 0.8, 0) -> q_b = (1.6, -0.4, 0.9, -0.3, -0.8, 1.6, 1.2)
  rad; |qd| <= the velocity limits of robots/iiwa14.urdf (85, 85, 100, 75, 130, 135, 135
  deg/s), |qdd| <= 15 rad/s^2, |qddd| <= 600 rad/s^3 (acceleration ramps of 25 ms).

Closed form (rest-to-rest, symmetric 7-segment profile, distance D, limits V, A, J): the time
to accelerate from rest to a peak velocity v is t_a(v) = v/A + A/J if v >= A^2/J (acceleration
limit reached) else 2 sqrt(v/J); accelerating and braking cover v * t_a(v). If
D >= V t_a(V) the cruise phase at V lasts D/V - t_a(V), so T = D/V + t_a(V); otherwise the peak
v_p < V solves v_p t_a(v_p) = D (a quadratic if A is reached, v_p = (J D^2/4)^(1/3) if not) and
T = 2 t_a(v_p). The multi-DOF time-synchronized duration is the max of the per-joint times
(rest-to-rest: slower joints can always be stretched, no blocked intervals).

With --write, writes benches/peers/reference/<motion>_ruckig.json for every motion (only with
ruckig installed: the committed references hold Ruckig's figures, which `cargo xtask regress`
requires). Without it (the mode `cargo xtask bench` runs), compares the figures with the
committed references and exits 1 on a mismatch beyond 1e-9 s, leaving the files untouched;
without ruckig only the closed form is compared.

Usage: python3 benches/peers/ruckig_point_to_point.py [--write]   (optionally with ruckig from
PyPI)
"""
import json
import math
import os
import sys

MOTIONS = {
    "ur5e": {
        "q_a": [0.0, -1.8, 1.6, -1.4, -1.57, 0.0],
        "q_b": [2.0, -1.0, 0.6, -2.2, -0.8, 1.5],
        "max_velocity": [math.pi] * 6,
        "max_acceleration": [10.0] * 6,
        "max_jerk": [100.0] * 6,
    },
    "iiwa14": {
        "q_a": [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0],
        "q_b": [1.6, -0.4, 0.9, -0.3, -0.8, 1.6, 1.2],
        # robots/iiwa14.urdf, as written there (85, 85, 100, 75, 130, 135, 135 deg/s)
        "max_velocity": [1.4835298641951802, 1.4835298641951802, 1.7453292519943295,
                         1.3089969389957472, 2.2689280275926285, 2.356194490192345,
                         2.356194490192345],
        "max_acceleration": [15.0] * 7,
        "max_jerk": [600.0] * 7,
    },
}


def accel_time(v, a, j):
    return v / a + a / j if v >= a * a / j else 2.0 * math.sqrt(v / j)


def s_curve_time(dist, v, a, j):
    """Returns (T, case) of the time-optimal rest-to-rest jerk-limited profile."""
    d = abs(dist)
    if d == 0.0:
        return 0.0, "zero"
    ta = accel_time(v, a, j)
    if d >= v * ta:
        return d / v + ta, "v_max reached" + (", a_max reached" if v >= a * a / j else ", a_max not reached")
    # peak velocity below V; try with the acceleration limit reached
    # v^2/a + v a/j - d = 0
    vp = 0.5 * a * (-a / j + math.sqrt((a / j) ** 2 + 4.0 * d / a))
    if vp >= a * a / j:
        return 2.0 * accel_time(vp, a, j), "v_max not reached, a_max reached"
    vp = (j * d * d / 4.0) ** (1.0 / 3.0)  # 2 vp sqrt(vp/j) = d
    return 2.0 * accel_time(vp, a, j), "v_max not reached, a_max not reached"


def motion(name, m):
    """Plans motion `name`; writes or compares its reference."""
    Q_A, Q_B = m["q_a"], m["q_b"]
    V_MAX, A_MAX, J_MAX = m["max_velocity"], m["max_acceleration"], m["max_jerk"]
    dof = len(Q_A)
    closed = [s_curve_time(b - a, v, am, jm) for a, b, v, am, jm in zip(Q_A, Q_B, V_MAX, A_MAX, J_MAX)]
    t_closed = [t for t, _ in closed]
    out = {
        "producer": "benches/peers/ruckig_point_to_point.py",
        "q_a": Q_A, "q_b": Q_B, "v_a": [0.0] * dof, "v_b": [0.0] * dof, "a_a": [0.0] * dof, "a_b": [0.0] * dof,
        "max_velocity": V_MAX, "max_acceleration": A_MAX, "max_jerk": J_MAX,
        "closed_form_per_joint_s": t_closed,
        "closed_form_cases": [c for _, c in closed],
        "closed_form_duration_s": max(t_closed),
    }
    try:
        import ruckig
        from ruckig import InputParameter, Result, Ruckig, Synchronization, Trajectory
    except ImportError as err:
        ruckig = None
        print(f"ruckig not available ({err}): closed form only")
    if ruckig is not None:
        out["ruckig_version"] = getattr(ruckig, "__version__", "?")
        for sync_name, sync in (("time", Synchronization.Time), ("phase", Synchronization.Phase)):
            inp = InputParameter(dof)
            inp.current_position, inp.target_position = Q_A, Q_B
            inp.current_velocity = inp.target_velocity = [0.0] * dof
            inp.current_acceleration = inp.target_acceleration = [0.0] * dof
            inp.max_velocity, inp.max_acceleration, inp.max_jerk = V_MAX, A_MAX, J_MAX
            inp.synchronization = sync
            traj = Trajectory(dof)
            res = Ruckig(dof).calculate(inp, traj)
            assert res in (Result.Working, Result.Finished), res
            out[f"ruckig_{sync_name}_sync_duration_s"] = traj.duration
            out["ruckig_independent_min_durations_s"] = list(traj.independent_min_durations)
        mins = out["ruckig_independent_min_durations_s"]
        for i, (tc, tr) in enumerate(zip(t_closed, mins)):
            assert abs(tc - tr) <= 1e-9, (i, tc, tr)
        assert abs(max(t_closed) - out["ruckig_time_sync_duration_s"]) <= 1e-9
        out["duration_s"] = out["ruckig_time_sync_duration_s"]
        print(f"ruckig {out['ruckig_version']} {name}: duration {out['duration_s']:.12f} s "
              f"(phase sync {out['ruckig_phase_sync_duration_s']:.12f} s); per-joint minimum "
              + ", ".join(f"{t:.9f}" for t in mins) + " s; closed form agrees to 1e-9")
    else:
        out["duration_s"] = out["closed_form_duration_s"]
        print(f"closed-form {name} (ruckig missing): duration {out['duration_s']:.12f} s; per joint "
              + ", ".join(f"{t:.9f}" for t in t_closed) + " s")
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "reference", f"{name}_ruckig.json")
    if "--write" in sys.argv:
        if ruckig is None:
            sys.exit("--write needs ruckig (pip install ruckig): the reference holds its figures")
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "w") as fh:
            json.dump(out, fh, indent=1)
        print(f"wrote {path}")
        return
    if not os.path.exists(path):
        sys.exit(f"no committed {path}; run with --write (needs ruckig) to create it")
    with open(path) as fh:
        committed = json.load(fh)
    keys = ["closed_form_duration_s", "ruckig_time_sync_duration_s", "ruckig_phase_sync_duration_s"]
    bad = [k for k in keys if k in out and abs(out[k] - committed.get(k, math.inf)) > 1e-9]
    bad += [k for k in ("q_a", "q_b", "max_velocity", "max_acceleration", "max_jerk")
            if out[k] != committed.get(k)]
    if bad:
        sys.exit(f"differs from the committed {path} in {bad}; rerun with --write to update it")
    print(f"agrees with the committed {path} (not rewritten)")


def main():
    for name, m in MOTIONS.items():
        motion(name, m)


if __name__ == "__main__":
    main()
