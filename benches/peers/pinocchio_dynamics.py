#!/usr/bin/env python3
"""Peer of benches/benches/dynamics.rs: Pinocchio (C++, called from Python) RNEA and CRBA for
the UR5e and the Panda from robots/, at the state the Rust benchmark uses
(q_i = 0.1 (i + 1), qd_i = 0.2, qdd_i = -0.3).

The Python call overhead is estimated by the same call on a one-joint model (whose C++ work is
negligible) and subtracted; both the raw and the corrected figures are printed.

Usage: python3 benches/peers/pinocchio_dynamics.py [robots_dir]   (needs `pin` from PyPI)
"""
import pathlib
import sys
import timeit

try:
    import numpy as np
    import pinocchio as pin
except ImportError as err:  # pragma: no cover
    print(f"pinocchio peer skipped: {err}")
    sys.exit(0)

robots = (
    pathlib.Path(sys.argv[1])
    if len(sys.argv) > 1
    else pathlib.Path(__file__).resolve().parents[2] / "robots"
)


def best(fn, number=20000):
    return min(timeit.repeat(fn, number=number, repeat=7)) / number


def one_joint_model():
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j")
    model.appendBodyToJoint(joint, pin.Inertia.Random(), pin.SE3.Identity())
    return model


tiny = one_joint_model()
tiny_data = tiny.createData()
z = np.zeros(1)
overhead = {
    "rnea": best(lambda: pin.rnea(tiny, tiny_data, z, z, z)),
    "crba": best(lambda: pin.crba(tiny, tiny_data, z)),
}
print(
    "pinocchio call overhead (one-joint model): "
    + ", ".join(f"{k} {v * 1e9:.0f} ns" for k, v in overhead.items())
)
for name in ["ur5e", "panda"]:
    path = robots / f"{name}.urdf"
    if not path.exists():
        print(f"pinocchio peer: {path.name} not in {robots}, skipped")
        continue
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    n = model.nv
    q = 0.1 * np.arange(1, n + 1)
    qd = np.full(n, 0.2)
    qdd = np.full(n, -0.3)
    for algo, fn in [
        ("rnea", lambda: pin.rnea(model, data, q, qd, qdd)),
        ("crba", lambda: pin.crba(model, data, q)),
    ]:
        raw = best(fn)
        print(
            f"pinocchio {name} ({n} dof) {algo}: {raw * 1e9:.0f} ns per call, "
            f"{(raw - overhead[algo]) * 1e9:.0f} ns without call overhead"
        )
