#!/usr/bin/env python3
"""Peer of the bahn-nlp HS071 benchmark: CasADi + Ipopt (the stack the thesis used) solving
Hock–Schittkowski problem 71 from the standard start point, with exact Hessians, tolerance
1e-8. Prints the best wall time per solve (problem built once, solved repeatedly) and the
iteration count.

Usage: python3 benches/peers/casadi_ipopt_hs071.py   (needs casadi from PyPI)
"""
import sys
import timeit

try:
    import casadi as ca
except ImportError as err:  # pragma: no cover
    print(f"casadi peer skipped: {err}")
    sys.exit(0)

x = ca.SX.sym("x", 4)
f = x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]
g = ca.vertcat(x[0] * x[1] * x[2] * x[3], ca.sumsqr(x))
options = {"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-8, "ipopt.sb": "yes"}
solver = ca.nlpsol("hs071", "ipopt", {"x": x, "f": f, "g": g}, options)
args = dict(x0=[1, 5, 5, 1], lbx=1, ubx=5, lbg=[25, 40], ubg=[ca.inf, 40])

result = solver(**args)
stats = solver.stats()
assert stats["success"], stats["return_status"]
reps = 50
best = min(timeit.repeat(lambda: solver(**args), number=reps, repeat=5)) / reps
print(
    f"casadi+ipopt hs071: {best * 1e6:.0f} us per solve, {stats['iter_count']} iterations, "
    f"f* = {float(result['f']):.10f}"
)
