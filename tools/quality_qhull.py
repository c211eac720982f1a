#!/usr/bin/env python3
"""Qhull's epsilon and volume of wrench sets: the cross-check of handplan's grasp-quality hull.

    pip install -r tools/requirements-quality.txt
    python3 tools/quality_qhull.py cases.json > qhull.json

cases.json is {"cases": [{"points": [[fx, fy, fz, tx, ty, tz], ...], ...}, ...]} (the primitive
wrenches of an L1 GWS, or the Minkowski-sum points of an L-infinity one; other keys, such as
handplan's own "epsilon" and "volume", are ignored: the Rust test compares).
Prints {"results": [{"epsilon": e, "volume": v, "degenerate": bool}, ...]}, in case order.

Qhull (scipy.spatial.ConvexHull with its default options, "Qx" in 6-D, and "Qt") writes each
facet as `normal . x + offset <= 0` inside, so the signed distance of the origin from a facet is
-offset and GraspIt!'s / handplan's epsilon is min(-equations[:, -1]). A set Qhull cannot hull
(a flat initial simplex: fewer than six dimensions) counts as degenerate: epsilon 0, volume 0,
as in handplan.

The crates/handplan/tests/quality_qhull.rs test writes cases.json, runs this, and compares.
"""

import json
import sys

import numpy as np
from scipy.spatial import ConvexHull, QhullError


def measure(points):
    array = np.asarray(points, dtype=float)
    try:
        hull = ConvexHull(array)
    except (QhullError, ValueError):
        return {"epsilon": 0.0, "volume": 0.0, "degenerate": True}
    return {
        "epsilon": float(np.min(-hull.equations[:, -1])),
        "volume": float(hull.volume),
        "degenerate": False,
    }


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    with open(sys.argv[1], encoding="utf-8") as f:
        cases = json.load(f)["cases"]
    json.dump({"results": [measure(c["points"]) for c in cases]}, sys.stdout)


if __name__ == "__main__":
    main()
