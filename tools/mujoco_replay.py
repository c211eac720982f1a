#!/usr/bin/env python3
"""Replay a handplan plan in MuJoCo: the cross-check of handplan-sim (rapier).

    pip install -r tools/requirements-mujoco.txt
    cargo run --release -p handplan-sim --example export_demo -- plan.json model.xml rapier.json
    python3 tools/mujoco_replay.py model.xml plan.json [--until operate|return] [--compare rapier.json]

The model is handplan-sim's MJCF export (world frame = palm frame, gravity along palm +z: the palm
faces down). The plan is `serde_json::to_string(&plan)`: samples[].t, samples[].fingers[].joints_rad,
samples[].object_pose (row-major 4x4, palm frame), phases[], contacts_m[].

As in handplan-sim: the position actuators of theta1..theta3 follow the plan's joints, linearly
interpolated between samples, at a 1 ms step (theta4 follows theta3 through the model's equality);
the damping gets the plan's joint rates as feedforward (as handplan-sim's velocity targets);
the ball is held at its planned pose by a kinematic support (its free joint reset every step) until
the end of `grasp`, then released (the body is named `ball` whatever the object's shape). The grip:
every grasping finger pushes its semi-ball along the object's inward surface normal at its planned
tip (on a ball: towards the planned centre), `--grip-force` N on average, shared so that the grip does not push the ball
sideways (the joint torque J^T f, applied at the tip site), ramped
in over the last 20% of `grasp`, held through `operate`, ramped out over the first 20% of `return`.
Prints one JSON report on stdout: held (and why not), the
final and largest position error (mm), the rotation achieved over `operate`, per-finger grip
normal / friction force medians over the last 80% of `grasp` and `operate`, and every
finger-finger or finger-palm contact pair.

A plan of a hand on an arm (handplan.plan/3, `arm` and `world`) is replayed as handplan-sim does
it, in the palm's frame: the model's world boxes are mocap bodies moved along the inverse of the
palm's path (the arm's forward kinematics from `arm.model`), gravity is gravity less the palm's
acceleration, the ball is supported where it rests in the world until the grasp closes, it must
stay held until the end of `lower`, and the report adds `placement_error_mm` (the ball's centre
from `arm.place_m` when the hand has let it go and backed off, the end of `release`; more than
2 mm fails) and `placement_error_at_end_mm` (at the last step: the ball left on the table rolls
on, condim 3 has no rolling resistance).
"""

import argparse
import json
import math
import sys
import time

import mujoco
import numpy as np

PHASES = ("approach", "grasp", "operate", "return")
RELEASE_SHARE = 0.3
GRIP_RAMP_SHARE = 0.2


def upgrade(plan):
    """A handplan.plan/1 plan given the phase kinds, holding sets, contact spans and grip
    schedule that handplan derives for it (handplan::plan::Plan::upgrade)."""
    if plan.get("format") != "handplan.plan/1":
        return plan
    grasping = [c is not None for c in plan["contacts_m"]]
    for p in plan["phases"]:
        p["kind"] = p["name"] if p["name"] in PHASES else "approach"
        p["holding"] = [False] * len(grasping) if p["kind"] in ("approach", "grasp") else list(grasping)
    g = next(p for p in plan["phases"] if p["kind"] == "grasp")
    r = next(p for p in plan["phases"] if p["kind"] == "return")
    on = [1.0 if x else 0.0 for x in grasping]
    off = [0.0] * len(grasping)
    plan["grip"] = {"force_n": plan.get("grip", {}).get("force_n", 1.0), "keys": [
        {"t": g["end_s"] - GRIP_RAMP_SHARE * (g["end_s"] - g["start_s"]), "weights": off},
        {"t": g["end_s"], "weights": on},
        {"t": r["start_s"], "weights": on},
        {"t": r["start_s"] + GRIP_RAMP_SHARE * (r["end_s"] - r["start_s"]), "weights": off},
    ]}
    plan["format"] = "handplan.plan/2"
    return plan


PLACE_TOLERANCE_MM = 2.0


def dh_frames(model, q):
    """World poses (4x4) of an arm's frames: base, links 1-6, tool (handplan's `Arm::frames`;
    standard DH, link i = Rz(q_i + offset) Tz(d) Tx(a) Rx(alpha))."""
    out = [np.array(model["world_from_base"], dtype=float)]
    for link, qi in zip(model["links"], q):
        th = qi + link.get("offset_rad", 0.0)
        ct, st = math.cos(th), math.sin(th)
        ca, sa = math.cos(link["alpha_rad"]), math.sin(link["alpha_rad"])
        step = np.array([
            [ct, -st * ca, st * sa, link["a_m"] * ct],
            [st, ct * ca, -ct * sa, link["a_m"] * st],
            [0.0, sa, ca, link["d_m"]],
            [0.0, 0.0, 0.0, 1.0],
        ])
        out.append(out[-1] @ step)
    out.append(out[-1] @ np.array(model["flange_from_tool"], dtype=float))
    return out


def arm_joints_at(samples, times, t):
    """The arm's joints at t, linear between samples (None without an arm)."""
    k = int(np.searchsorted(times, t, side="right"))
    a, b = samples[max(k - 1, 0)], samples[min(k, len(samples) - 1)]
    if a.get("arm_rad") is None or b.get("arm_rad") is None:
        return None
    w = 0.0 if b["t"] <= a["t"] else min(max((t - a["t"]) / (b["t"] - a["t"]), 0.0), 1.0)
    return [x + w * (y - x) for x, y in zip(a["arm_rad"], b["arm_rad"])]


class ArmFrame:
    """A hand on an arm replayed in the palm's frame: where the real world is in the model's
    frame at t (`sim_from_world`), and the acceleration every body feels there."""

    def __init__(self, plan):
        self.plan = plan
        self.samples = plan["samples"]
        self.times = np.array([s["t"] for s in self.samples])
        self.model = plan["arm"]["model"]
        self.h = 1.0 / plan["rate_hz"]

    def palm(self, t):
        return dh_frames(self.model, arm_joints_at(self.samples, self.times, t))[7]

    def sim_from_world(self, t):
        # The model's world frame is the palm's.
        return np.linalg.inv(self.palm(t))

    def gravity(self, t, g=9.81):
        """Gravity less the palm's acceleration (over one plan period), in the model's frame."""
        p = [self.palm(t + d)[:3, 3] for d in (-self.h, 0.0, self.h)]
        acceleration = (p[2] - 2.0 * p[1] + p[0]) / (self.h * self.h)
        return self.sim_from_world(t)[:3, :3] @ (np.array([0.0, 0.0, -g]) - acceleration)


def phase_span(plan, kind):
    """From the first phase of `kind` to the last; `operate` spans the whole manipulation (every
    stroke and re-placement of a gait), as in handplan-sim."""
    kinds = ("operate", "replace") if kind == "operate" else (kind,)
    spans = [(p["start_s"], p["end_s"]) for p in plan["phases"] if p["kind"] in kinds]
    if not spans:
        raise SystemExit(f"the plan has no `{kind}` phase")
    return spans[0][0], spans[-1][1]


def holding_at(plan, t):
    """Which fingers hold the ball at t, by the phase that holds t."""
    phases = plan["phases"]
    for p in phases:
        if p["start_s"] <= t < p["end_s"]:
            return p["holding"]
    return phases[-1]["holding"]


def grip_weights_at(plan, t):
    """The grip schedule's weights at t (linear between keys, held outside)."""
    keys = plan["grip"]["keys"]
    n = len(plan["hand"]["fingers"])
    if not keys:
        return [0.0] * n
    k = int(np.searchsorted([key["t"] for key in keys], t, side="right"))
    if k == 0:
        return list(keys[0]["weights"])
    if k >= len(keys):
        return list(keys[-1]["weights"])
    a, b = keys[k - 1], keys[k]
    w = min(max((t - a["t"]) / max(b["t"] - a["t"], 1e-12), 0.0), 1.0)
    return [x + (y - x) * w for x, y in zip(a["weights"], b["weights"])]


def joints_at(samples, times, t):
    k = int(np.searchsorted(times, t, side="right"))
    if k == 0:
        return [f["joints_rad"] for f in samples[0]["fingers"]]
    if k >= len(samples):
        return [f["joints_rad"] for f in samples[-1]["fingers"]]
    a, b = samples[k - 1], samples[k]
    w = min(max((t - a["t"]) / (b["t"] - a["t"]), 0.0), 1.0)
    return [
        [qa + w * (qb - qa) for qa, qb in zip(fa["joints_rad"], fb["joints_rad"])]
        for fa, fb in zip(a["fingers"], b["fingers"])
    ]


def pose_parts(rows):
    m = np.array(rows, dtype=float)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, m[:3, :3].flatten())
    return quat, m[:3, 3].copy()


def own_rotation(obj):
    """The object's own orientation R0 = Rz(yaw) Ry(pitch) Rx(roll) (identity for the ball)."""
    roll, pitch, yaw = obj.get("rpy_rad", [0.0, 0.0, 0.0])
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def local_distance_normal(obj, p):
    """Signed distance and outward normal (object frame) of the point p (object frame), as
    handplan's `Object::signed_distance` and `outward_normal`."""
    shape = obj["shape"]
    if shape == "sphere":
        n = float(np.linalg.norm(p))
        return n - obj["radius_m"], (p / n if n > 0 else np.array([0.0, 0.0, 1.0]))
    if shape == "cylinder":
        rho = math.hypot(p[0], p[1])
        radial = np.array([p[0] / rho, p[1] / rho, 0.0]) if rho > 0 else np.array([1.0, 0.0, 0.0])
        axial = np.array([0.0, 0.0, math.copysign(1.0, p[2])])
        dr, dz = rho - obj["radius_m"], abs(p[2]) - obj["length_m"] / 2.0
        d = math.hypot(max(dr, 0.0), max(dz, 0.0)) + min(max(dr, dz), 0.0)
        if dr > 0 and dz > 0:
            v = dr * radial + dz * axial
            return d, v / np.linalg.norm(v)
        return d, (radial if dr >= dz else axial)
    half = np.array(obj["size_m"], dtype=float) / 2.0
    q = np.abs(p) - half
    sign = np.where(p >= 0, 1.0, -1.0)
    d = float(np.linalg.norm(np.maximum(q, 0.0))) + min(float(q.max()), 0.0)
    if q.max() > 0:
        v = np.maximum(q, 0.0) * sign
        return d, v / np.linalg.norm(v)
    axis = int(np.argmax(q))
    n = np.zeros(3)
    n[axis] = sign[axis]
    return d, n


def surface_distance_normal(obj, rotation, position, point):
    """Distance and outward normal (palm frame) of `point` from the object whose body frame (the
    plan's object_pose) is at `rotation` (3x3), `position`; the object's own R0 on top of it."""
    r = rotation @ own_rotation(obj)
    d, n = local_distance_normal(obj, r.T @ (np.asarray(point, dtype=float) - position))
    return d, r @ n


def quat_angle_deg(q):
    return math.degrees(2.0 * math.acos(min(1.0, abs(float(q[0])))))


def quat_between(qa, qb):
    """The rotation taking orientation qa to qb: qb * qa^-1."""
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, qa)
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, qb, inv)
    return out


def rates_at(samples, times, t):
    """The plan's joint rates at t: the slope of the segment holding t (as joint_rates_at)."""
    k = int(np.searchsorted(times, t, side="right"))
    if k == 0 or k >= len(samples):
        return [[0.0] * 4 for _ in samples[0]["fingers"]]
    a, b = samples[k - 1], samples[k]
    dt = b["t"] - a["t"]
    return [
        [(qb - qa) / dt for qa, qb in zip(fa["joints_rad"], fb["joints_rad"])]
        for fa, fb in zip(a["fingers"], b["fingers"])
    ]


def balanced_grip(inward, targets):
    """Each finger's share of the grip (as handplan::grasp::grip::balanced_grip): the closest to
    its target such that the weighted inward normals sum to zero in the palm's x-y plane, never
    negative, summing to the targets' sum. `inward`: unit inward normals, zero for a finger that
    does not press."""
    u = np.array(inward, dtype=float)
    w = np.array([t if (np.any(v) and t > 0.0) else 0.0 for v, t in zip(u, targets)])
    wanted = float(w.sum())
    if wanted <= 0.0:
        return [0.0] * len(inward)
    pressing = w > 0.0
    n = u[pressing, :2].T
    nnt = n @ n.T
    nnt += np.eye(2) * 1e-9 * max(np.trace(nnt), 1e-12)
    lam = np.linalg.solve(nnt, n @ w[pressing])
    shares = np.where(pressing, np.maximum(w - u[:, :2] @ lam, 0.0), 0.0)
    total = shares.sum()
    if total > 0:
        shares *= wanted / total
    return [float(x) for x in shares]


def grip_directions(samples, times, t, obj):
    """Per finger: the inward surface normal at the planned tip (on the ball: the unit vector
    from the planned tip towards the planned ball centre)."""
    k = min(max(int(np.searchsorted(times, t, side="right")), 1), len(samples)) - 1
    s = samples[k]
    pose = np.array(s["object_pose"], dtype=float)
    centre = pose[:3, 3]
    out = []
    for f in s["fingers"]:
        tip = np.array(f["tip_m"], dtype=float)
        if obj["shape"] != "sphere":
            out.append(-surface_distance_normal(obj, pose[:3, :3], centre, tip)[1])
            continue
        d = centre - tip
        n = float(np.linalg.norm(d))
        out.append(d / n if n > 0 else np.zeros(3))
    return out


def replay(model_path, plan, until="operate", fall_mm=20.0, contact_tol_mm=4.0, final_tol_mm=1.0, final_tol_deg=1.0, grip_force=1.0):
    started = time.perf_counter()
    model = mujoco.MjModel.from_xml_path(model_path)
    data = mujoco.MjData(model)
    dt = model.opt.timestep
    samples = plan["samples"]
    times = np.array([s["t"] for s in samples])
    # The model's name of each finger (handplan-sim's MJCF export writes XML-safe, unique
    # names, finger by finger in the hand's order): read off its theta1 joints, in order.
    fingers = [
        name[: -len("_theta1")]
        for name in (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or "" for j in range(model.njnt))
        if name.endswith("_theta1")
    ]
    if len(fingers) != len(plan["hand"]["fingers"]):
        raise SystemExit(
            f"the model has {len(fingers)} fingers (theta1 joints), the plan {len(plan['hand']['fingers'])}"
        )
    couplings = [f["coupling"] for f in plan["hand"]["fingers"]]
    tip_r = [f["tip_radius_m"] for f in plan["hand"]["fingers"]]
    obj = plan["object"]
    plan = upgrade(plan)
    grasping = [any(p["holding"][i] for p in plan["phases"]) for i in range(len(plan["hand"]["fingers"]))]
    grasp_start, grasp_end = phase_span(plan, "grasp")
    operate_start, operate_end = phase_span(plan, "operate")
    end_time = min(phase_span(plan, until)[1], samples[-1]["t"])
    arm = ArmFrame(plan) if plan.get("arm") else None
    # On an arm the ball is held from the grasp to the end of the lower.
    held_end = next((p["end_s"] for p in plan["phases"] if p["name"] == "lower"), operate_end) if arm else operate_end
    boxes = []
    if arm:
        for b in plan.get("world", []):
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "world_" + b["name"])
            if body < 0 or model.body_mocapid[body] < 0:
                raise SystemExit(f"the model has no mocap body world_{b['name']} for the plan's box")
            pose = np.eye(4)
            pose[:3, 3] = b["center_m"]
            boxes.append((int(model.body_mocapid[body]), pose))

    jid = {}
    for i, n in enumerate(fingers):
        for j in range(4):
            jid[(i, j)] = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{n}_theta{j + 1}")]
    act = {}
    for i, n in enumerate(fingers):
        for j in range(3):
            act[(i, j)] = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{n}_theta{j + 1}")
    ball_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "ball")
    ball_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "ball")
    ball_qadr = model.jnt_qposadr[model.body_jntadr[ball_body]]
    ball_vadr = model.jnt_dofadr[model.body_jntadr[ball_body]]
    tip_site = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{n}_tip") for n in fingers]
    palm_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "palm")
    tip_body = [int(model.site_bodyid[s]) for s in tip_site]
    # Velocity feedforward, as handplan-sim's motors: the joint damping b acts on the velocity
    # error, tau = kp (q* - q) + b (q*' - q'), so b q*' is added to the actuators' kp (q* - q) - b q'.
    dof = {}
    for i, n in enumerate(fingers):
        for j in range(4):
            dof[(i, j)] = model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{n}_theta{j + 1}")]

    def geom_owner(g):
        """('ball'|'palm'|finger index, name) of a geom."""
        if g == ball_geom:
            return "ball", "ball"
        if g == palm_geom:
            return "palm", "palm"
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        if name.startswith("world_"):
            return "world", name[len("world_"):]
        for i, n in enumerate(fingers):
            if name.startswith(n + "_"):
                return i, n + "/" + name[len(n) + 1:]
        return None, name

    # Initial state: the plan's first sample, theta4 = coupling * theta3.
    q0 = [f["joints_rad"] for f in samples[0]["fingers"]]
    for i in range(len(fingers)):
        for j in range(4):
            data.qpos[jid[(i, j)]] = q0[i][2] * couplings[i] if j == 3 else q0[i][j]
    ball_q0, ball_p0 = pose_parts(samples[0]["object_pose"])
    # On an arm: where the ball rests in the world (the palm at the first sample, its pose there).
    ball_in_world = arm.palm(samples[0]["t"]) @ np.array(samples[0]["object_pose"], dtype=float) if arm else None
    frame = {"sim_from_world": arm.sim_from_world(samples[0]["t"]) if arm else np.eye(4)}

    def move_world(t):
        """The boxes where the arm's palm puts them relative to the palm, gravity less its
        acceleration (a hand on an arm only)."""
        s = arm.sim_from_world(t)
        frame["sim_from_world"] = s
        for mocap, pose in boxes:
            q, p = pose_parts((s @ pose).tolist())
            data.mocap_pos[mocap] = p
            data.mocap_quat[mocap] = q
        model.opt.gravity[:] = arm.gravity(t)

    def hold_ball():
        if arm:
            q, p = pose_parts((frame["sim_from_world"] @ ball_in_world).tolist())
        else:
            q, p = ball_q0, ball_p0
        data.qpos[ball_qadr:ball_qadr + 3] = p
        data.qpos[ball_qadr + 3:ball_qadr + 7] = q
        data.qvel[ball_vadr:ball_vadr + 6] = 0.0

    if arm:
        move_world(samples[0]["t"])

    hold_ball()
    mujoco.mj_forward(model, data)

    n_steps = int(round((end_time - samples[0]["t"]) / dt))
    next_sample = 1
    per_step = []  # (t, normal[finger], friction[finger])
    interference = {}
    max_pos_err = 0.0
    max_gap = -math.inf
    fallen_at = None
    gap_failure = None
    final_err_mm = float("nan")
    final_rot_deg = float("nan")
    op_start_pose = op_end_pose = None
    force6 = np.zeros(6)
    # On an arm: the ball's distance (mm) from the place point when the release ends.
    released_by = next((p["end_s"] for p in plan["phases"] if p["name"] == "release"), None) if arm else None
    placed_at = None
    for step in range(1, n_steps + 1):
        t = samples[0]["t"] + step * dt
        target = joints_at(samples, times, t)
        for i in range(len(fingers)):
            for j in range(3):
                data.ctrl[act[(i, j)]] = target[i][j]
        data.qfrc_applied[:] = 0.0
        rates = rates_at(samples, times, t)
        for i in range(len(fingers)):
            for j in range(4):
                rate = couplings[i] * rates[i][2] if j == 3 else rates[i][j]
                data.qfrc_applied[dof[(i, j)]] += model.dof_damping[dof[(i, j)]] * rate
        weights = grip_weights_at(plan, t)
        if any(w > 0.0 for w in weights) and grip_force > 0.0:
            directions = [d if weights[i] > 0.0 else np.zeros(3) for i, d in enumerate(grip_directions(samples, times, t, obj))]
            shares = balanced_grip(directions, weights)
            for i in range(len(fingers)):
                if shares[i] > 0.0:
                    force = grip_force * shares[i] * directions[i]
                    mujoco.mj_applyFT(model, data, force, np.zeros(3), data.site_xpos[tip_site[i]].copy(), tip_body[i], data.qfrc_applied)
        if arm:
            move_world(t)
        supported = t <= grasp_end + 1e-12
        if supported:
            hold_ball()
        mujoco.mj_step(model, data)
        if supported:
            hold_ball()
            mujoco.mj_forward(model, data)

        normal = [0.0] * len(fingers)
        friction = [0.0] * len(fingers)
        for c in range(data.ncon):
            con = data.contact[c]
            (o1, n1), (o2, n2) = geom_owner(con.geom1), geom_owner(con.geom2)
            mujoco.mj_contactForce(model, data, c, force6)
            if "ball" in (o1, o2):
                other = o2 if o1 == "ball" else o1
                if isinstance(other, int):
                    normal[other] += float(force6[0])
                    friction[other] += float(np.linalg.norm(force6[1:3]))
                continue
            kind = None
            if isinstance(o1, int) and isinstance(o2, int) and o1 != o2:
                kind = "finger-finger"
            elif "palm" in (o1, o2) and (isinstance(o1, int) or isinstance(o2, int)):
                kind = "finger-palm"
            elif "world" in (o1, o2) and (isinstance(o1, int) or isinstance(o2, int)):
                kind = "finger-world"
            if kind and con.dist < 0.0:
                pair = tuple(sorted((n1, n2)))
                rec = interference.setdefault(pair, {"kind": kind, "pair": list(pair), "first_s": t, "last_s": t, "max_depth_mm": 0.0, "steps": 0})
                rec["last_s"] = t
                rec["steps"] += 1
                rec["max_depth_mm"] = max(rec["max_depth_mm"], -con.dist * 1e3)
        if grasp_start < t <= operate_end + 1e-9:
            per_step.append((t, normal, friction))

        ball_p = data.xpos[ball_body].copy()
        ball_q = data.xquat[ball_body].copy()
        while next_sample < len(samples) and samples[next_sample]["t"] <= t + 0.5 * dt:
            s = samples[next_sample]
            next_sample += 1
            pq, pp = pose_parts(s["object_pose"])
            err = float(np.linalg.norm(ball_p - pp))
            if grasp_start - 1e-9 <= s["t"] <= held_end + 1e-9:
                max_pos_err = max(max_pos_err, err)
                if not supported:
                    if err * 1e3 > fall_mm and fallen_at is None:
                        fallen_at = s["t"]
                    holding = holding_at(plan, s["t"])
                    for i in range(len(fingers)):
                        if not holding[i]:
                            continue
                        body_rotation = data.xmat[ball_body].reshape(3, 3)
                        gap = surface_distance_normal(obj, body_rotation, ball_p, data.site_xpos[tip_site[i]])[0] - tip_r[i]
                        max_gap = max(max_gap, gap)
                        if gap * 1e3 > contact_tol_mm and gap_failure is None:
                            gap_failure = (s["t"], fingers[i], gap)
            if abs(s["t"] - operate_start) < 0.5 / plan["rate_hz"]:
                op_start_pose = (ball_q, ball_p, pq, pp)
            if abs(s["t"] - operate_end) < 0.5 / plan["rate_hz"]:
                op_end_pose = (ball_q, ball_p, pq, pp)
                final_err_mm = err * 1e3
                final_rot_deg = quat_angle_deg(quat_between(pq, ball_q))
        if arm and placed_at is None and released_by is not None and t >= released_by - 1e-12:
            ball_sim = np.eye(4)
            ball_sim[:3, 3] = ball_p
            placed_at = float(np.linalg.norm((np.linalg.inv(frame["sim_from_world"]) @ ball_sim)[:3, 3] - np.array(plan["arm"]["place_m"]))) * 1e3
        if not np.all(np.isfinite(ball_p)):
            raise SystemExit(f"diverged at t = {t}")

    failures = []
    if end_time + 1e-9 < operate_end:
        failures.append("stopped before the end of operate")
    if fallen_at is not None:
        failures.append(f"the ball fell at t = {fallen_at:.3f} s")
    if gap_failure is not None:
        failures.append(f"{gap_failure[1]}'s tip left the ball: {gap_failure[2] * 1e3:.1f} mm at t = {gap_failure[0]:.3f} s")
    if math.isfinite(final_err_mm) and final_err_mm > final_tol_mm:
        failures.append(f"the ball ends operate {final_err_mm:.2f} mm from its planned position")
    if math.isfinite(final_rot_deg) and final_rot_deg > final_tol_deg:
        failures.append(f"the ball ends the operation {final_rot_deg:.2f} deg from its planned orientation")
    if not math.isfinite(final_err_mm):
        failures.append("no step reached the end of operate")
    placement_at_end_mm = None
    if arm and end_time + 1e-9 >= held_end:
        ball_sim = np.eye(4)
        ball_sim[:3, :3] = data.xmat[ball_body].reshape(3, 3)
        ball_sim[:3, 3] = data.xpos[ball_body]
        in_world = np.linalg.inv(frame["sim_from_world"]) @ ball_sim
        placement_at_end_mm = float(np.linalg.norm(in_world[:3, 3] - np.array(plan["arm"]["place_m"]))) * 1e3
        if placed_at is None:
            failures.append("the replay ended before the hand had let the ball go (the end of `release`)")
        elif placed_at > PLACE_TOLERANCE_MM:
            failures.append(f"the ball is put down {placed_at:.1f} mm from the place point")

    forces = []
    for name, (a, b) in (("grasp", (grasp_start, grasp_end)), ("operate", (operate_start, operate_end))):
        lo = a + 0.2 * (b - a)
        window = [x for x in per_step if lo <= x[0] <= b + 1e-9]
        rows = []
        for i, n in enumerate(fingers):
            nv = [w[1][i] for w in window]
            fv = [w[2][i] for w in window]
            rows.append({
                "finger": n,
                "grasping": grasping[i],
                "normal_n": float(np.median(nv)) if nv else 0.0,
                "friction_n": float(np.median(fv)) if fv else 0.0,
                "contact_share": (sum(1 for v in nv if v > 0) / len(nv)) if nv else 0.0,
            })
        forces.append({"phase": name, "fingers": rows})

    rotation = None
    if op_start_pose and op_end_pose:
        qa, pa, pqa, ppa = op_start_pose
        qb, pb, pqb, ppb = op_end_pose
        commanded = quat_angle_deg(quat_between(pqa, pqb))
        achieved = quat_angle_deg(quat_between(qa, qb))
        rotation = {
            "commanded_deg": commanded,
            "achieved_deg": achieved,
            "gap_deg": commanded - achieved,
            "commanded_translation_mm": float(np.linalg.norm(ppb - ppa)) * 1e3,
            "achieved_translation_mm": float(np.linalg.norm(pb - pa)) * 1e3,
        }
    wall = time.perf_counter() - started
    return {
        "engine": f"mujoco {mujoco.__version__}",
        "held": not failures,
        "held_failures": failures,
        "final_position_error_mm": final_err_mm,
        "final_rotation_error_deg": final_rot_deg,
        "max_position_error_mm": max_pos_err * 1e3,
        "max_tip_gap_mm": max_gap * 1e3 if math.isfinite(max_gap) else None,
        "forces": forces,
        "rotation": rotation,
        "interference": list(interference.values()),
        "wall_time_s": wall,
        "simulated_s": n_steps * dt,
        "placement_error_mm": placed_at,
        "placement_error_at_end_mm": placement_at_end_mm,
    }


def compare(mj, rapier):
    """What agrees and what does not, with the issue's tolerances (pose: 3 mm, grip: 30%)."""
    out = {"held": {"mujoco": mj["held"], "rapier": rapier["held"], "agree": mj["held"] == rapier["held"]}}
    a, b = mj.get("final_rotation_error_deg"), rapier.get("final_rotation_error_deg")
    if a is not None and b is not None:
        out["final_rotation_error_deg"] = {"mujoco": a, "rapier": b, "difference": abs(a - b), "agree": abs(a - b) <= 2.0}
    a, b = mj["final_position_error_mm"], rapier["final_position_error_mm"]
    out["final_position_error_mm"] = {"mujoco": a, "rapier": b, "difference": abs(a - b), "agree": abs(a - b) <= 3.0}
    grips = []
    rf = {f["finger"]: f for f in next(p for p in rapier["forces"] if p["phase"] == "operate")["fingers"]}
    for f in next(p for p in mj["forces"] if p["phase"] == "operate")["fingers"]:
        r = rf.get(f["finger"])
        if not r or not f["grasping"]:
            continue
        ref = max(abs(r["normal_n"]), 1e-9)
        rel = abs(f["normal_n"] - r["normal_n"]) / ref
        grips.append({"finger": f["finger"], "mujoco_n": f["normal_n"], "rapier_n": r["normal_n"], "relative_difference": rel, "agree": rel <= 0.3})
    out["operate_grip_normal"] = grips
    if mj.get("rotation") and rapier.get("rotation"):
        out["achieved_rotation_deg"] = {"mujoco": mj["rotation"]["achieved_deg"], "rapier": rapier["rotation"]["achieved_deg"], "commanded": mj["rotation"]["commanded_deg"]}
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("model", help="MJCF from handplan-sim's export")
    ap.add_argument("plan", help="plan JSON")
    ap.add_argument("--until", default="operate", choices=PHASES)
    ap.add_argument("--compare", help="rapier SimReport JSON to compare with")
    ap.add_argument("--grip-force", type=float, default=None, help="mean grip force of a pressing finger (N); default: the plan's grip.force_n")
    args = ap.parse_args()
    with open(args.plan) as fh:
        plan = json.load(fh)
    grip = args.grip_force if args.grip_force is not None else upgrade(plan)["grip"]["force_n"]
    if not (math.isfinite(grip) and grip >= 0.0):
        raise SystemExit(f"--grip-force {grip}: must be finite and >= 0 (N)")
    report = replay(args.model, plan, until=args.until, grip_force=grip)
    if args.compare:
        with open(args.compare) as fh:
            report["comparison"] = compare(report, json.load(fh))
    json.dump(report, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
