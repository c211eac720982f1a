#!/usr/bin/env python3
"""Write a synthetic but plausible handplan.plan/1 JSON, for testing the viewer
without the Rust tool.

Four fingers sit on a circle of radius 0.05 m around the palm centre (azimuths
180, 60, 0, -60 deg; thumb first), each base frame's x axis pointing radially
outward and z along palm +z. Joints move with minimum-jerk blends from the
initial pose (0, pi/2, 0, 0) to a pre-grasp pose, close on a 0.035 m ball at
(0, 0, 0.09), lift it 1 cm during "operate", and open back to the initial pose.
The grasp poses come from a small planar IK grid search with the distal
coupling t4 = coupling * t3, so tips really touch the ball surface.

    python3 make_plan.py OUT.json [--duration 4] [--rate 100]
                         [--no-checks] [--interference]

--duration 20 --rate 1000 gives the "big" 20,001-sample plan.
"""

import argparse
import json
import math

A2, A3, A4 = 0.054, 0.0384, 0.0267
TIP_R = 0.012
LINK_R = 0.01
COUPLING = 2.0 / 3.0
BASE_RADIUS = 0.05
BALL_R = 0.035
BALL_C = (0.0, 0.0, 0.09)
LIFT = 0.01
NAMES = ["thumb", "index", "middle", "ring"]
AZIMUTHS_DEG = [180.0, 60.0, 0.0, -60.0]
Q0 = (0.0, math.pi / 2, 0.0, 0.0)


def base_matrix(az):
    c, s = math.cos(az), math.sin(az)
    # Columns: x radial outward, y = z cross x, z = palm z.
    return [[c, -s, 0.0, BASE_RADIUS * c],
            [s, c, 0.0, BASE_RADIUS * s],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0]]


def fk_base(q):
    """Joint points O1..O4 in the base frame (same formula as the viewer)."""
    t1 = q[0]
    pts = [(0.0, 0.0, 0.0)]
    phi = 0.0
    for a, dq in zip((A2, A3, A4), q[1:]):
        phi += dq
        u = (math.cos(phi) * math.cos(t1), math.cos(phi) * math.sin(t1), math.sin(phi))
        p = pts[-1]
        pts.append((p[0] + a * u[0], p[1] + a * u[1], p[2] + a * u[2]))
    return pts


def to_palm(m, p):
    return [m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3] for r in range(3)]


def seg_point_dist(a, b, p):
    ab = [b[i] - a[i] for i in range(3)]
    ap = [p[i] - a[i] for i in range(3)]
    L = sum(x * x for x in ab)
    t = 0.0 if L == 0 else max(0.0, min(1.0, sum(ab[i] * ap[i] for i in range(3)) / L))
    c = [a[i] + t * ab[i] for i in range(3)]
    return math.dist(c, p)


def solve_planar(target_x, target_z, ball_x, ball_z):
    """Grid-search (t2, t3) with t1 = 0, t4 = coupling * t3 for the tip centre
    nearest (target_x, target_z) in the base xz plane, rejecting poses whose
    links cut into the ball."""
    best = None
    ball = (ball_x, 0.0, ball_z)
    for i in range(0, 241):
        t2 = 0.3 + i * (2.4 / 240)
        for j in range(0, 181):
            t3 = j * (1.7 / 180)
            q = (0.0, t2, t3, COUPLING * t3)
            pts = fk_base(q)
            tip = pts[3]
            err = math.hypot(tip[0] - target_x, tip[2] - target_z)
            if best is not None and err >= best[0]:
                continue
            if any(seg_point_dist(pts[k], pts[k + 1], ball) < BALL_R + LINK_R - 1e-3 for k in range(2)):
                continue
            best = (err, q)
    return best[1]


def grasp_pose(lift, extra):
    """Tip centre on a ray 15 deg below the ball's equator, `extra` metres
    beyond touching. In base coordinates the ball centre is at x = -BASE_RADIUS."""
    beta = math.radians(15.0)
    d = BALL_R + TIP_R + extra
    bx, bz = -BASE_RADIUS, BALL_C[2] + lift
    return solve_planar(bx + d * math.cos(beta), bz - d * math.sin(beta), bx, bz)


def min_jerk(s):
    s = max(0.0, min(1.0, s))
    return s * s * s * (10 - 15 * s + 6 * s * s)


def lerp(a, b, f):
    return [x + (y - x) * f for x, y in zip(a, b)]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("--duration", type=float, default=4.0, help="plan length in s (default 4)")
    ap.add_argument("--rate", type=float, default=100.0, help="sample rate in Hz (default 100)")
    ap.add_argument("--no-checks", action="store_true", help="omit the checks object")
    ap.add_argument("--interference", action="store_true", help="add an interference entry")
    args = ap.parse_args()

    D = args.duration
    n = int(round(D * args.rate)) + 1
    phases = [("approach", 0.0, 0.25 * D), ("grasp", 0.25 * D, 0.5 * D),
              ("operate", 0.5 * D, 0.75 * D), ("return", 0.75 * D, D)]

    q_pre = grasp_pose(0.0, 0.025)
    q_con = grasp_pose(0.0, 0.0)
    q_lift = grasp_pose(LIFT, 0.0)
    mats = [base_matrix(math.radians(a)) for a in AZIMUTHS_DEG]
    # Each finger gets a little abduction so the pose is not perfectly symmetric.
    spread = [0.0, 0.06, 0.0, -0.06]

    def joints_at(t, k):
        q0 = list(Q0)
        pre = list(q_pre); pre[0] = spread[k]
        con = list(q_con); con[0] = spread[k]
        lift = list(q_lift); lift[0] = spread[k]
        if t < phases[0][2]:
            return lerp(q0, pre, min_jerk(t / phases[0][2]))
        if t < phases[1][2]:
            return lerp(pre, con, min_jerk((t - phases[1][1]) / (phases[1][2] - phases[1][1])))
        if t < phases[2][2]:
            s = (t - phases[2][1]) / (phases[2][2] - phases[2][1])
            return lerp(con, lift, math.sin(math.pi * s))
        s = (t - phases[3][1]) / (phases[3][2] - phases[3][1])
        if s < 0.5:
            return lerp(con, pre, min_jerk(2 * s))
        return lerp(pre, q0, min_jerk(2 * s - 1))

    def ball_z(t):
        if phases[2][1] <= t < phases[2][2]:
            s = (t - phases[2][1]) / (phases[2][2] - phases[2][1])
            return BALL_C[2] + LIFT * math.sin(math.pi * s)
        return BALL_C[2]

    def ball_yaw(t):
        # A small twist during operate, so the object marker visibly moves.
        if phases[2][1] <= t < phases[2][2]:
            s = (t - phases[2][1]) / (phases[2][2] - phases[2][1])
            return 0.4 * math.sin(math.pi * s)
        return 0.0

    r6 = lambda x: round(x, 6)
    samples = []
    tips_all = []
    for i in range(n):
        t = i / args.rate
        fingers = []
        tips = []
        for k in range(4):
            q = joints_at(t, k)
            tip = to_palm(mats[k], fk_base(q)[3])
            tips.append(tip)
            fingers.append({"joints_rad": [r6(x) for x in q], "tip_m": [r6(x) for x in tip]})
        tips_all.append(tips)
        c, s = math.cos(ball_yaw(t)), math.sin(ball_yaw(t))
        pose = [[r6(c), r6(-s), 0.0, 0.0], [r6(s), r6(c), 0.0, 0.0], [0.0, 0.0, 1.0, r6(ball_z(t))], [0.0, 0.0, 0.0, 1.0]]
        samples.append({"t": r6(t), "fingers": fingers, "object_pose": pose})

    def contact_point(q, k, lift):
        tip = to_palm(mats[k], fk_base(q)[3])
        c = (BALL_C[0], BALL_C[1], BALL_C[2] + lift)
        d = [tip[i] - c[i] for i in range(3)]
        L = math.sqrt(sum(x * x for x in d))
        return [r6(c[i] + BALL_R * d[i] / L) for i in range(3)]

    def with_spread(q, k):
        q = list(q); q[0] = spread[k]
        return q

    contacts = [contact_point(with_spread(q_con, k), k, 0.0) for k in range(4)]
    pregrasp = [[r6(x) for x in to_palm(mats[k], fk_base(with_spread(q_pre, k))[3])] for k in range(4)]

    plan = {
        "format": "handplan.plan/1",
        "generator": "tools/viewer-test/make_plan.py (synthetic)",
        "hand": {
            "name": "bh4",
            "palm": {"shape": "box", "half_extents_m": [0.07, 0.07, 0.012], "center_m": [0.0, 0.0, -0.012]},
            "fingers": [{
                "name": NAMES[k],
                "link_lengths_m": [A2, A3, A4],
                "tip_radius_m": TIP_R,
                "coupling": COUPLING,
                "joint_ranges_rad": [[-0.6, 0.6], [0.2, 2.8], [0.0, 1.7], [0.0, 1.2]],
                "palm_from_base": [[r6(x) for x in row] for row in mats[k]],
                "link_radii_m": [LINK_R, LINK_R, LINK_R],
            } for k in range(4)],
        },
        "object": {"shape": "sphere", "radius_m": BALL_R, "center_m": list(BALL_C)},
        "grasp": {"type": {"id": 13, "name": "precision sphere"}},
        "contacts_m": contacts,
        "pregrasp_m": pregrasp,
        "operation": {"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, LIFT], [0, 0, 0, 1]]},
        "phases": [{"name": a, "start_s": r6(b), "end_s": r6(c)} for a, b, c in phases],
        "rate_hz": args.rate,
        "samples": samples,
    }

    if not args.no_checks:
        # Closest pair: the two neighbouring fingertips (index, middle), over time.
        best = None
        for i, tips in enumerate(tips_all):
            d = math.dist(tips[1], tips[2]) - 2 * TIP_R
            if best is None or d < best[0]:
                best = (d, i)
        d, i = best
        t_best = i / args.rate
        phase = next((p[0] for p in phases if p[1] <= t_best < p[2]), phases[-1][0])
        checks = {
            "clean": not args.interference,
            "min_clearance_m": r6(d),
            "pairs": [{"a": "index.tip", "b": "middle.tip", "min_distance_m": r6(d), "t": r6(t_best), "phase": phase},
                      {"a": "thumb.link3", "b": "object", "min_distance_m": 0.006, "t": r6(0.45 * D), "phase": "grasp"}],
            "interference": [],
            "physics": {"held": True, "verdict": "held: object stays within 1.0 mm of its planned path (synthetic)"},
            "x_future_field": {"ignored": True},
        }
        if args.interference:
            checks["interference"].append({"a": "ring.link4", "b": "object", "depth_m": 0.0012,
                                           "t": r6(0.55 * D), "phase": "operate"})
        plan["checks"] = checks

    with open(args.out, "w") as f:
        json.dump(plan, f, separators=(",", ":"))


if __name__ == "__main__":
    main()
