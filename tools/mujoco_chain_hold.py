#!/usr/bin/env python3
"""Replay a chain plan (`handplan.chain-plan/1`, written by `handplan grasp`) in MuJoCo on the
hand's own model: is the ball really held?

    handplan grasp examples/hands/allegro_hand/allegro.toml --ball-radius-mm 30 \
        --ball-at-mm 50,10,45 -o plan.json --mjcf model.xml
    python3 tools/mujoco_chain_hold.py model.xml plan.json [--palm up|down|sideways]

The model is the hand's MJCF (`handplan grasp --mjcf` writes the model it planned with, a URDF's
included: its collision meshes as the convex hulls handplan checked, inline, which is what MuJoCo
collides with too), and each finger's semi-ball is added as a sphere on its tip body where the
model has none there. The hand's geoms collide with the ball only (their clearance
from each other is handplan's check); the ball, a free body of the plan's radius, mass and
friction, collides with them all.

Every joint of the plan gets a position actuator following the plan's joints, linearly
interpolated between samples, at a 1 ms step (a finger's: kp `--kp` N m/rad, kv `--kv` N m s/rad;
a wrist's or a finger's the plan leaves out: 500 and 5, held; an armature of 1e-4 kg m^2 on the
hinges). The ball's place is its planned centre in the palm, wherever the palm is. The ball is held at its planned pose (its free joint reset
every step) until the end of `grasp`, then let go. The grip: each finger pushes its semi-ball
towards the ball's planned centre with `--grip-force` N times its share (the plan's
`grasp.grip_shares`, balanced so that the grip does not push the ball), as the joint torque J^T f
at the semi-ball's centre, ramped in over the last 20% of `grasp`, held through `hold`, ramped out
over the first 20% of `return`.

Gravity: with `--palm up` it points against the plan's `palm_normal` (the ball lies over the
palm), `down` along it (it must be held against falling out), `sideways` across. Prints one JSON report: held (the ball within 10 mm of its planned centre throughout
`hold` and within 5 mm at its end), the largest and final offsets (mm; the final one also in the
palm frame) and the ball's turn (deg) from its release to the end of `hold`. MuJoCo's contacts
are set as handplan-sim's MJCF export sets them (elliptic cones, impratio 10, 20 noslip
iterations, solref 0.004): with its default soft friction a held ball creeps out at ~8 mm/s.
"""

import argparse
import json
import math
import sys

import mujoco
import numpy as np


# The servo of a joint no grasping finger moves (a wrist, a finger left out): stiff enough that
# the palm does not yield under the grip and the ball's weight.
FROZEN_KP, FROZEN_KV = 500.0, 5.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("model")
    parser.add_argument("plan")
    parser.add_argument("--palm", choices=["up", "down", "sideways"], default="up")
    parser.add_argument("--grip-force", type=float, default=2.0)
    parser.add_argument("--kp", type=float, default=5.0)
    parser.add_argument("--kv", type=float, default=0.05)
    parser.add_argument("--debug", action="store_true", help="contacts and servo errors on stderr")
    parser.add_argument("--gravity", type=float, default=9.81, help="m/s^2 (0: the grip alone)")
    args = parser.parse_args()
    with open(args.plan) as f:
        plan = json.load(f)
    if plan.get("format") not in ("handplan.chain-plan/1", "handplan.chain-plan/2"):
        sys.exit(f"{args.plan}: format is {plan.get('format')!r}; give a handplan.chain-plan/2 (or /1) file")

    spec = mujoco.MjSpec.from_file(args.model)
    spec.compiler.boundmass = 1e-6
    spec.compiler.boundinertia = 1e-12
    spec.compiler.balanceinertia = True
    spec.option.timestep = 0.001
    # The servos' damping is stiff against the light links: integrated implicitly.
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # As handplan-sim's MJCF export: MuJoCo's soft friction lets a held ball creep under a
    # steady load; elliptic cones, impratio and noslip iterations hold it as Coulomb would.
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10
    spec.option.noslip_iterations = 20
    ball = plan["ball"]
    mu = ball["friction"]
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = 1, 0
        geom.friction = [mu, 0.005, 0.0001]
        geom.solref = [0.004, 1]
    for finger in plan["fingers"]:
        body = spec.body(finger["tip_body"])
        point = np.array(finger["tip_point_m"])
        r = finger["tip_radius_m"]
        have = any(
            g.type == mujoco.mjtGeom.mjGEOM_SPHERE
            and np.linalg.norm(np.array(g.pos) - point) < 1e-6
            and abs(g.size[0] - r) < 1e-6
            for g in body.geoms
        )
        if not have:
            tip = body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0], pos=point)
            tip.contype, tip.conaffinity = 1, 0
            tip.friction = [mu, 0.005, 0.0001]
            tip.solref = [0.004, 1]
        body.add_site(name=f"tip_{finger['name']}", pos=point)
    for joint in spec.joints:
        if joint.type == mujoco.mjtJoint.mjJNT_HINGE:
            joint.armature = max(joint.armature, 1e-4)
    names = plan["joint_names"]
    finger_joints = {j for f in plan["fingers"] for j in f["joints"]}
    for name in names:
        act = spec.add_actuator(name=f"servo_{name}", target=name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        if name in finger_joints:
            act.set_to_position(kp=args.kp, kv=args.kv)
        else:
            # A wrist or a finger the plan leaves out: held where the plan puts it.
            act.set_to_position(kp=FROZEN_KP, kv=FROZEN_KV)
    palm_name = plan["palm_body"]
    world_ball = spec.worldbody.add_body(name="ball")
    world_ball.add_freejoint(name="ball_free")
    ball_geom = world_ball.add_geom(
        type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[ball["radius_m"], 0, 0], mass=ball["mass_kg"]
    )
    ball_geom.contype, ball_geom.conaffinity = 1, 1
    ball_geom.friction = [mu, 0.005, 0.0001]
    ball_geom.condim = 3
    ball_geom.solref = [0.004, 1]
    model = spec.compile()
    data = mujoco.MjData(model)

    joint_ids = [model.joint(n).id for n in names]
    qadr = [model.jnt_qposadr[j] for j in joint_ids]
    dofadr = [model.jnt_dofadr[j] for j in joint_ids]
    actuators = [model.actuator(f"servo_{n}").id for n in names]
    samples = plan["samples"]
    times = np.array([s["t"] for s in samples])
    qs = np.array([s["q_rad"] for s in samples])

    def plan_q(t):
        k = int(np.searchsorted(times, t, side="right")) - 1
        k = max(0, min(k, len(times) - 2))
        s = (t - times[k]) / (times[k + 1] - times[k])
        s = min(max(s, 0.0), 1.0)
        return qs[k] + (qs[k + 1] - qs[k]) * s

    data.qpos[qadr] = qs[0]
    mujoco.mj_forward(model, data)
    palm = model.body(palm_name).id
    world_from_palm_r = data.xmat[palm].reshape(3, 3).copy()
    world_from_palm_p = data.xpos[palm].copy()
    center_palm = np.array(ball["center_m"])
    center_world = world_from_palm_p + world_from_palm_r @ center_palm
    toward_palm = -(world_from_palm_r @ np.array(plan["palm_normal"]))
    if args.palm == "up":
        g = toward_palm
    elif args.palm == "down":
        g = -toward_palm
    else:
        other = np.array([1.0, 0.0, 0.0]) if abs(toward_palm[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        g = np.cross(toward_palm, other)
        g /= np.linalg.norm(g)
    model.opt.gravity[:] = args.gravity * g

    phases = {p["name"]: (p["start_s"], p["end_s"]) for p in plan["phases"]}
    grasp0, grasp1 = phases["grasp"]
    hold0, hold1 = phases["hold"]
    ret0, ret1 = phases["return"]
    # A plan that turns the ball (version 2) is watched from the start of its turn, and must end
    # within 1 deg of the turned orientation, as handplan-sim's rapier replay asks.
    planned_turn = plan.get("turn")
    watch0 = phases["turn"][0] if planned_turn and "turn" in phases else hold0
    shares = plan["grasp"].get("grip_shares") or [1.0] * len(plan["fingers"])
    sites = [model.site(f"tip_{f['name']}").id for f in plan["fingers"]]
    ball_q = model.jnt_qposadr[model.joint("ball_free").id]
    ball_v = model.jnt_dofadr[model.joint("ball_free").id]

    def support():
        data.qpos[ball_q : ball_q + 3] = center_world
        data.qpos[ball_q + 3 : ball_q + 7] = [1, 0, 0, 0]
        data.qvel[ball_v : ball_v + 6] = 0

    def grip_level(t):
        ramp_in = grasp1 - 0.2 * (grasp1 - grasp0)
        ramp_out = ret0 + 0.2 * (ret1 - ret0)
        if t < ramp_in or t > ramp_out:
            return 0.0
        if t < grasp1:
            return (t - ramp_in) / (grasp1 - ramp_in)
        if t <= ret0:
            return 1.0
        return 1.0 - (t - ret0) / (ramp_out - ret0)

    jacp = np.zeros((3, model.nv))
    max_offset, final_offset, turn = 0.0, None, 0.0
    offset_at_end = np.zeros(3)
    held, why = True, ""
    quat_at_release = quat_at_end = None
    t = 0.0
    steps = int(round(times[-1] / model.opt.timestep))
    for _ in range(steps):
        t = data.time
        data.ctrl[actuators] = plan_q(t)
        data.qfrc_applied[:] = 0
        level = grip_level(t) * args.grip_force
        if level > 0:
            for site, share in zip(sites, shares):
                tip = data.site_xpos[site]
                inward = center_world - tip
                inward /= np.linalg.norm(inward)
                mujoco.mj_jacSite(model, data, jacp, None, site)
                data.qfrc_applied[:] += jacp.T @ (level * share * inward)
        if t < grasp1:
            support()
        mujoco.mj_step(model, data)
        if not np.all(np.isfinite(data.qpos)) or data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            held, why = False, f"the simulation diverged at t = {data.time:.3f} s (lower --kp)"
            break
        if args.debug and abs(data.time - round(data.time * 10) / 10) < 0.0005 and data.time >= grasp0:
            err = np.abs(data.qpos[qadr] - data.ctrl[actuators]).max()
            off = world_from_palm_r.T @ (data.qpos[ball_q : ball_q + 3] - center_world)
            print(f"t={data.time:.2f} servo err {err:.4f} rad, ball off {np.round(off * 1e3, 2)} mm", file=sys.stderr)
            for i in range(data.ncon):
                c = data.contact[i]
                f6 = np.zeros(6)
                mujoco.mj_contactForce(model, data, i, f6)
                b1, b2 = model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]
                print(f"   {model.body(b1).name} - {model.body(b2).name}: depth {-c.dist * 1e3:.2f} mm, normal {f6[0]:.2f} N, tangential {np.linalg.norm(f6[1:3]):.2f} N", file=sys.stderr)
        # Where the ball should be: its planned place in the palm, wherever the palm is now.
        palm_r = data.xmat[palm].reshape(3, 3)
        center_now = data.xpos[palm] + palm_r @ center_palm
        if grasp1 <= data.time <= hold1:
            offset = np.linalg.norm(data.qpos[ball_q : ball_q + 3] - center_now)
            if quat_at_release is None:
                quat_at_release = data.qpos[ball_q + 3 : ball_q + 7].copy()
            if data.time >= watch0:
                max_offset = max(max_offset, offset)
                if offset > 0.010 and held:
                    held, why = False, f"the ball left its place by {offset * 1e3:.1f} mm at t = {data.time:.3f} s"
            final_offset = offset
            offset_at_end = palm_r.T @ (data.qpos[ball_q : ball_q + 3] - center_now)
            quat_at_end = data.qpos[ball_q + 3 : ball_q + 7].copy()
            q = data.qpos[ball_q + 3 : ball_q + 7]
            dot = abs(float(np.dot(q, quat_at_release)))
            turn = max(turn, math.degrees(2 * math.acos(min(1.0, dot))))
    if held and final_offset is None:
        held, why = False, "the plan has no hold"
    if held and final_offset > 0.005:
        held, why = False, f"the ball ended the hold {final_offset * 1e3:.1f} mm off its place"
    turn_error = None
    if planned_turn and quat_at_release is not None:
        axis = world_from_palm_r @ np.array(planned_turn["axis"], dtype=float)
        half = 0.5 * planned_turn["angle_rad"]
        wanted = np.concatenate([[math.cos(half)], math.sin(half) * axis])
        inverse, moved = np.zeros(4), np.zeros(4)
        mujoco.mju_negQuat(inverse, quat_at_release)
        mujoco.mju_mulQuat(moved, quat_at_end, inverse)
        dot = abs(float(np.dot(moved / np.linalg.norm(moved), wanted)))
        turn_error = math.degrees(2 * math.acos(min(1.0, dot)))
        if held and turn_error > 1.0:
            held, why = False, f"the ball ended {turn_error:.2f} deg from the turned orientation the plan asks for (tolerance 1 deg)"
    print(
        json.dumps(
            {
                "held": held,
                "why": why,
                "palm": args.palm,
                "max_offset_mm": max_offset * 1e3,
                "final_offset_mm": (final_offset or 0.0) * 1e3,
                "turn_deg": turn,
                "turn_error_deg": turn_error,
                "final_offset_palm_mm": (offset_at_end * 1e3).tolist(),
                "gravity_palm": (world_from_palm_r.T @ g).tolist(),
                "grip_force_n": args.grip_force,
            }
        )
    )


if __name__ == "__main__":
    main()
