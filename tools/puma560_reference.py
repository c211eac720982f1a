#!/usr/bin/env python3
"""Reference values for handplan's PUMA560 (crates/handplan/tests/data/puma560_rtb.json).

    pip install roboticstoolbox-python==1.5.0
    python3 tools/puma560_reference.py > crates/handplan/tests/data/puma560_rtb.json

Peter Corke's Robotics Toolbox for Python, `rtb.models.DH.Puma560()` (standard DH, the
toolbox's own joint limits, no base or tool transform): the flange pose of the named postures
qz, qr, qs, qn and of 200 random postures within the joint limits, and for 300 flange poses
(forward kinematics of random postures within the limits) `ikine_a` in each of its eight
configurations (l/r shoulder, u/d elbow, n/f wrist); a configuration that does not reach the
pose is null. Seeded: the file is reproducible.
"""

import json
import sys

import numpy as np
import roboticstoolbox as rtb

robot = rtb.models.DH.Puma560()
rng = np.random.default_rng(1)
lo, hi = robot.qlim[0], robot.qlim[1]


def pose(q):
    return robot.fkine(q).A.tolist()


out = {
    "made_by": f"roboticstoolbox-python {rtb.__version__}, rtb.models.DH.Puma560(), "
    "tools/puma560_reference.py (numpy default_rng(1))",
    "named": {name: {"q": getattr(robot, name).tolist(), "pose": pose(getattr(robot, name))}
              for name in ["qz", "qr", "qs", "qn"]},
    "fk": [],
    "ik": [],
}
for _ in range(200):
    q = rng.uniform(lo, hi)
    out["fk"].append({"q": q.tolist(), "pose": pose(q)})
configs = [s + e + w for s in "lr" for e in "ud" for w in "nf"]
for _ in range(300):
    q = rng.uniform(lo, hi)
    T = robot.fkine(q)
    solutions = {}
    for config in configs:
        sol = robot.ikine_a(T, config)
        solutions[config] = sol.q.tolist() if sol.success else None
    out["ik"].append({"from_q": q.tolist(), "pose": T.A.tolist(), "solutions": solutions})
json.dump(out, sys.stdout)
sys.stdout.write("\n")
