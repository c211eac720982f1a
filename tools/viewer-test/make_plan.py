#!/usr/bin/env python3
"""Write a synthetic but plausible handplan.plan/1 JSON (or, with --gait, a
handplan.plan/2 finger gait), for testing the viewer without the Rust tool.

Four fingers sit on a circle of radius 0.05 m around the palm centre (azimuths
180, 60, 0, -60 deg; thumb first), each base frame's x axis pointing radially
outward and z along palm +z. Joints move with minimum-jerk blends from the
initial pose (0, pi/2, 0, 0) to a pre-grasp pose, close on a 0.035 m ball at
(0, 0, 0.09), lift it 1 cm during "operate", and open back to the initial pose.
The grasp poses come from a small planar IK grid search with the distal
coupling t4 = coupling * t3, so tips really touch the ball surface.

    python3 make_plan.py OUT.json [--duration 4] [--rate 100]
                         [--no-checks] [--interference] [--hand-name NAME]
    python3 make_plan.py OUT.json --gait [--strokes 7] [--duration S] [--rate 100]

--duration 20 --rate 1000 gives the "big" 20,001-sample plan.

--gait writes a handplan.plan/2 finger gait on the same hand and ball:
approach, grasp, then strokes "operate 1".."operate N" (the ball turns about
palm z; every finger's abduction follows it) with a round of re-placements
between two strokes ("re-place thumb", ..., "re-place ring": the finger
unloads, lifts to its pre-grasp distance, swings back and touches down while
the others hold). Phases carry kind, holding, finger and note; the plan has
contact_spans and grip keys derived as the Rust side derives them
(Plan::derive_schedule), and a grasp.quality object. Its natural length is
43.5 s for 7 strokes; --duration scales it.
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


def r6(x):
    return round(x, 6)


def hand_json(name, mats):
    return {
        "name": name,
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
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("--duration", type=float, default=None,
                    help="plan length in s (default 4; a gait's natural length with --gait)")
    ap.add_argument("--rate", type=float, default=100.0, help="sample rate in Hz (default 100)")
    ap.add_argument("--no-checks", action="store_true", help="omit the checks object")
    ap.add_argument("--interference", action="store_true", help="add an interference entry")
    ap.add_argument("--hand-name", default="bh4", help="hand.name (default bh4)")
    ap.add_argument("--gait", action="store_true", help="a handplan.plan/2 finger gait (see above)")
    ap.add_argument("--strokes", type=int, default=7, help="operate strokes of the gait (default 7)")
    args = ap.parse_args()
    if args.strokes < 1:
        ap.error("--strokes must be at least 1")
    plan = gait_plan(args) if args.gait else four_phase_plan(args)
    with open(args.out, "w") as f:
        json.dump(plan, f, separators=(",", ":"))


def four_phase_plan(args):
    D = 4.0 if args.duration is None else args.duration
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
        "hand": hand_json(args.hand_name, mats),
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
    return plan

# --- The gait (--gait) ---------------------------------------------------------

# Natural phase lengths (s) and the shares of a re-placement, as the Rust side
# has them (plan/schedule.rs: REPLACE_PARTS, GRIP_RAMP_SHARE, RELEASE_SHARE).
GAIT_TIMES = {"approach": 2.0, "grasp": 1.5, "operate": 2.0, "replace": 1.0, "return": 2.0}
REPLACE_PARTS = [0.15, 0.2, 0.3, 0.2, 0.15]
GRIP_RAMP_SHARE = 0.2
RELEASE_SHARE = 0.3
STROKE_YAW = 0.12       # rad the ball turns about palm z in one stroke
STROKE_ABDUCTION = 0.1  # rad every finger's theta1 follows it by


def gait_phases(strokes, scale):
    """[(name, kind, finger or None, start, end)] of a gait with `strokes` strokes."""
    program = [("approach", "approach", None), ("grasp", "grasp", None)]
    for i in range(strokes):
        if i:
            program += [(f"re-place {n}", "replace", n) for n in NAMES]
        program.append((f"operate {i + 1}", "operate", None))
    program.append(("return", "return", None))
    out, t = [], 0.0
    for name, kind, finger in program:
        d = GAIT_TIMES[kind] * scale
        out.append((name, kind, finger, t, t + d))
        t += d
    return out


def gait_keyframes(phases, k, poses):
    """Finger k's joint keyframes [(t, q)]: min-jerk between consecutive ones."""
    q0, pre, con = poses
    def at(a, da):
        q = list(a)
        q[0] += da
        return q
    off = 0.0  # theta1 the strokes have added since the finger last touched down
    keys = [(0.0, list(q0))]
    for name, kind, finger, t0, t1 in phases:
        d = t1 - t0
        if kind == "approach":
            keys.append((t1, at(pre, 0.0)))
        elif kind == "grasp":
            keys.append((t1, at(con, 0.0)))
        elif kind == "operate":
            off += STROKE_ABDUCTION
            keys.append((t1, at(con, off)))
        elif kind == "replace" and finger == NAMES[k]:
            u, l, tr, to, _ = REPLACE_PARTS
            keys.append((t0 + u * d, at(con, off)))
            keys.append((t0 + (u + l) * d, at(pre, off)))
            off = 0.0
            keys.append((t0 + (u + l + tr) * d, at(pre, off)))
            keys.append((t0 + (u + l + tr + to) * d, at(con, off)))
            keys.append((t1, at(con, off)))
        elif kind == "return":
            keys.append((t0 + RELEASE_SHARE * d, at(pre, off)))
            keys.append((t1, list(q0)))
    return keys


def keyframe_at(keys, t):
    for (ta, a), (tb, b) in zip(keys, keys[1:]):
        if t < tb:
            return lerp(a, b, min_jerk((t - ta) / (tb - ta)) if tb > ta else 1.0)
    return list(keys[-1][1])


def gait_schedule(phases):
    """holding per phase, contact_spans and grip keys, as Plan::derive_schedule."""
    on = [1.0] * 4
    grasp = next(p for p in phases if p[1] == "grasp")
    back = next(p for p in phases if p[1] == "return")
    holding = []
    for name, kind, finger, t0, t1 in phases:
        if kind in ("approach", "grasp"):
            holding.append([False] * 4)
        elif kind == "replace":
            holding.append([n != finger for n in NAMES])
        else:
            holding.append([True] * 4)
    spans = [[[grasp[3], 0.0]] for _ in NAMES]
    keys = [(grasp[4] - GRIP_RAMP_SHARE * (grasp[4] - grasp[3]), [0.0] * 4), (grasp[4], on)]
    u, l, tr, to, _ = REPLACE_PARTS
    for name, kind, finger, t0, t1 in phases:
        if kind != "replace":
            continue
        f = NAMES.index(finger)
        d = t1 - t0
        unloaded, touching, loading = t0 + u * d, t0 + (u + l + tr) * d, t0 + (u + l + tr + to) * d
        spans[f][-1][1] = unloaded
        spans[f].append([touching, 0.0])
        off = list(on)
        off[f] = 0.0
        keys += [(t0, on), (unloaded, off), (loading, off), (t1, on)]
    release_end = back[3] + RELEASE_SHARE * (back[4] - back[3])
    for sp in spans:
        sp[-1][1] = release_end
    keys += [(back[3], on), (back[3] + GRIP_RAMP_SHARE * (back[4] - back[3]), [0.0] * 4)]
    spans = [[[r6(a), r6(b)] for a, b in sp] for sp in spans]
    return holding, spans, [{"t": r6(t), "weights": list(w)} for t, w in keys]


def phase_note(kind, finger, name, strokes):
    if kind == "replace":
        k = NAMES.index(finger)
        return (f"{finger} lifted: its contact rolled {math.degrees(STROKE_ABDUCTION * 1.3):.1f} deg towards "
                f"the rim; the other three hold the ball (epsilon_l1 without it {0.011 + 0.004 * k:.4f}); "
                f"it lands back at its grasp contact")
    if kind == "operate" and name != "operate 1":
        return f"stroke {name.split()[-1]} of {strokes}: the ball turns {math.degrees(STROKE_YAW):.1f} deg about palm z"
    return ""


def gait_plan(args):
    natural = gait_phases(args.strokes, 1.0)[-1][4]
    scale = 1.0 if args.duration is None else args.duration / natural
    phases = gait_phases(args.strokes, scale)
    D = phases[-1][4]
    n = int(round(D * args.rate)) + 1
    mats = [base_matrix(math.radians(a)) for a in AZIMUTHS_DEG]
    spread = [0.0, 0.06, 0.0, -0.06]
    poses = []
    for k in range(4):
        pre = list(grasp_pose(0.0, 0.025)); pre[0] = spread[k]
        con = list(grasp_pose(0.0, 0.0)); con[0] = spread[k]
        poses.append((list(Q0), pre, con))
    keys = [gait_keyframes(phases, k, poses[k]) for k in range(4)]
    yaw_keys = [(0.0, [0.0])]
    yaw = 0.0
    for name, kind, finger, t0, t1 in phases:
        if kind == "operate":
            yaw_keys.append((t0, [yaw]))
            yaw += STROKE_YAW
            yaw_keys.append((t1, [yaw]))
    yaw_keys.append((D, [yaw]))

    samples = []
    tips_all = []
    for i in range(n):
        t = min(i / args.rate, D)
        fingers, tips = [], []
        for k in range(4):
            q = keyframe_at(keys[k], t)
            tip = to_palm(mats[k], fk_base(q)[3])
            tips.append(tip)
            fingers.append({"joints_rad": [r6(x) for x in q], "tip_m": [r6(x) for x in tip]})
        tips_all.append(tips)
        a = keyframe_at(yaw_keys, t)[0]
        c, s = math.cos(a), math.sin(a)
        pose = [[r6(c), r6(-s), 0.0, 0.0], [r6(s), r6(c), 0.0, 0.0], [0.0, 0.0, 1.0, BALL_C[2]], [0.0, 0.0, 0.0, 1.0]]
        samples.append({"t": r6(t), "fingers": fingers, "object_pose": pose})

    holding, spans, grip_keys = gait_schedule(phases)
    phase_json = []
    for (name, kind, finger, t0, t1), hold in zip(phases, holding):
        p = {"name": name, "start_s": r6(t0), "end_s": r6(t1), "kind": kind, "holding": hold}
        if finger:
            p["finger"] = finger
        note = phase_note(kind, finger, name, args.strokes)
        if note:
            p["note"] = note
        phase_json.append(p)

    def contact(k):
        tip = to_palm(mats[k], fk_base(poses[k][2])[3])
        d = [tip[i] - BALL_C[i] for i in range(3)]
        L = math.sqrt(sum(x * x for x in d))
        return [r6(BALL_C[i] + BALL_R * d[i] / L) for i in range(3)]

    plan = {
        "format": "handplan.plan/2",
        "generator": "tools/viewer-test/make_plan.py --gait (synthetic)",
        "hand": hand_json(args.hand_name, mats),
        "object": {"shape": "sphere", "radius_m": BALL_R, "center_m": list(BALL_C)},
        "grasp": {
            # As the Rust side writes it (GraspChoice: id and name at the top).
            "id": 13, "name": "precision sphere", "chosen_by": "given", "fingers": list(NAMES),
            "quality": {
                "epsilon_l1": 0.0412, "volume_l1": 2.31e-7, "force_closure": True,
                "holding_alpha": 2.37, "least_friction": 0.31,
                "normal_forces_n": [1.84, 0.92, 1.07, 0.71], "gravity_in_palm": [0.0, 0.0, -9.81],
            },
        },
        "contacts_m": [contact(k) for k in range(4)],
        "pregrasp_m": [[r6(x) for x in to_palm(mats[k], fk_base(poses[k][1])[3])] for k in range(4)],
        "operation": {"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
                      "rotation_xyz_rad": [0.0, 0.0, r6(yaw)]},
        "phases": phase_json,
        "contact_spans": spans,
        "grip": {"force_n": 1.5, "keys": grip_keys},
        "rate_hz": args.rate,
        "samples": samples,
    }
    if not args.no_checks:
        best = min((math.dist(tips[1], tips[2]) - 2 * TIP_R, i) for i, tips in enumerate(tips_all))
        d, i = best
        t_best = r6(samples[i]["t"])
        phase = next((p[0] for p in phases if p[3] <= t_best < p[4]), phases[-1][0])
        plan["checks"] = {
            "clean": True,
            "min_clearance_m": r6(d),
            "pairs": [{"a": "index.tip", "b": "middle.tip", "min_distance_m": r6(d), "t": t_best, "phase": phase}],
            "interference": [],
            "max_contact_depth_m": 0.0,
            "replanning": [
                "gait: the grasp turns the ball 12.0 deg per stroke before a finger reaches its rim (reach map)",
                f"gait: {args.strokes} strokes for {math.degrees(yaw):.1f} deg, re-placing thumb, index, middle, ring",
                "re-place middle before ring: rejected, ring's lift passes 1.2 mm from middle.link4",
            ],
            "physics": {"held": True, "verdict": "held: object stays within 1.0 mm of its planned path (synthetic)"},
        }
    return plan


if __name__ == "__main__":
    main()
