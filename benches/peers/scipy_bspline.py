#!/usr/bin/env python3
"""SciPy peer of benches/benches/bspline.rs: the same degree-3 curve with 20 control points and
4 columns, value plus first three derivatives, timed per parameter (a) one parameter per call
and (b) vectorized over 1000 parameters. Prints nanoseconds per parameter.

Usage: python3 benches/peers/scipy_bspline.py   (needs numpy and scipy)
"""
import sys
import timeit

try:
    import numpy as np
    from scipy.interpolate import BSpline
except ImportError as err:  # pragma: no cover
    print(f"scipy peer skipped: {err}")
    sys.exit(0)

p, n = 3, 20
interior = [i / (n - p) for i in range(1, n - p)]
knots = np.array([0.0] * (p + 1) + interior + [1.0] * (p + 1))
ctrl = np.array([((i * 37 % 11) - 5.0) * 0.1 for i in range(80)]).reshape(n, 4)
spline = BSpline(knots, ctrl, p, extrapolate=False)
ts = np.linspace(0.0, 1.0, 1000)


def scalar():
    for t in ts:
        for nu in range(4):
            spline(t, nu)


def vectorized():
    for nu in range(4):
        spline(ts, nu)


for name, fn in [("scalar (one parameter per call)", scalar), ("vectorized over 1000", vectorized)]:
    reps = 5 if fn is scalar else 200
    best = min(timeit.repeat(fn, number=reps, repeat=5)) / reps
    print(f"scipy {name}: value+3 derivatives {best / len(ts) * 1e9:.0f} ns per parameter")
