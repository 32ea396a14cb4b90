#!/usr/bin/env python3
"""Peer of the bahn-kinematics FK + Jacobian benchmark: Pinocchio (C++, called from Python)
computing forward kinematics and the tip Jacobian (`computeFrameJacobian`, which runs FK
first) for the Panda and the UR5e from robots/. Python call overhead is included, so this is an
upper bound for Pinocchio itself.

Usage: python3 benches/peers/pinocchio_kinematics.py   (needs `pin` from PyPI)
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

robots = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parents[2] / "robots"
for name, tips in [("panda", ["fer_link8", "panda_link8"]), ("ur5e", ["tool0", "wrist_3_link"])]:
    path = robots / f"{name}.urdf"
    if not path.exists():
        print(f"pinocchio peer: {path.name} not in robots/, skipped")
        continue
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    frame = next((model.getFrameId(t) for t in tips if model.existFrame(t)), model.nframes - 1)
    q = pin.neutral(model) + 0.3
    number = 20000
    fk_j = lambda: pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
    best = min(timeit.repeat(fk_j, number=number, repeat=5)) / number
    print(f"pinocchio {name} ({model.nq} dof): FK + tip Jacobian {best * 1e9:.0f} ns per call")
