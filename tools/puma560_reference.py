#!/usr/bin/env python3
"""Reference values for handplan's PUMA560 (crates/handplan/tests/data/puma560_rtb.json).

    pip install roboticstoolbox-python==1.5.0
    python3 tools/puma560_reference.py > crates/handplan/tests/data/puma560_rtb.json
    python3 tools/puma560_reference.py --ik-only 10000 --seed 2    # the live CI cross-check

Peter Corke's Robotics Toolbox for Python, `rtb.models.DH.Puma560()` (standard DH, the
toolbox's own joint limits, no base or tool transform): the flange pose of the named postures
qz, qr, qs, qn and of 200 random postures within the joint limits, and for 300 flange poses
(forward kinematics of random postures within the limits) `ikine_a` in each of its eight
configurations (l/r shoulder, u/d elbow, n/f wrist); a configuration that does not reach the
pose is null. Seeded: the file is reproducible. With `--ik-only N [--seed S]`: only `ik`, for N
flange poses (the live cross-check of `crates/handplan/tests/puma560.rs`, too large to keep).
"""

import json
import sys

import numpy as np
import roboticstoolbox as rtb

robot = rtb.models.DH.Puma560()
ik_only = int(sys.argv[sys.argv.index("--ik-only") + 1]) if "--ik-only" in sys.argv else None
seed = int(sys.argv[sys.argv.index("--seed") + 1]) if "--seed" in sys.argv else 1
rng = np.random.default_rng(seed)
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
for _ in range(0 if ik_only else 200):
    q = rng.uniform(lo, hi)
    out["fk"].append({"q": q.tolist(), "pose": pose(q)})
configs = [s + e + w for s in "lr" for e in "ud" for w in "nf"]
for _ in range(ik_only or 300):
    q = rng.uniform(lo, hi)
    T = robot.fkine(q)
    solutions = {}
    for config in configs:
        sol = robot.ikine_a(T, config)
        solutions[config] = sol.q.tolist() if sol.success else None
    out["ik"].append({"from_q": q.tolist(), "pose": T.A.tolist(), "solutions": solutions})
json.dump(out, sys.stdout)
sys.stdout.write("\n")
