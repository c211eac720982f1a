#!/usr/bin/env python3
"""MuJoCo's forward kinematics of an MJCF model, for handplan's MJCF reader to be checked against.

    python3 tools/mjcf_fk.py model.xml [COUNT] [SEED]

Loads the model with MuJoCo (without its mesh files, which do not move a body's frame: a model
copied without them, as some packages ship the Menagerie's, still loads), draws COUNT (default 1000) joint vectors (each hinge uniform in its
range, or in [-pi, pi] when it has none; seeded), runs mj_kinematics on each, and prints one JSON
object: the hinge names in qpos order, the geoms left (body, type, size), and per sample the joint
vector and every named body's world position and orientation (w, x, y, z quaternion), and for the
first 100 samples every geom's.
"""

import json
import sys

import mujoco
import numpy as np

path = sys.argv[1]
count = int(sys.argv[2]) if len(sys.argv) > 2 else 1000
seed = int(sys.argv[3]) if len(sys.argv) > 3 else 1

spec = mujoco.MjSpec.from_file(path)
for geom in [g for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH]:
    spec.delete(geom)
for mesh in list(spec.meshes):
    spec.delete(mesh)
# A body whose mass came from its meshes alone, or whose inertia is not physical (the Allegro
# URDF's link_3.0), must still compile: no body's frame depends on it.
spec.compiler.boundmass = 1e-6
spec.compiler.boundinertia = 1e-12
spec.compiler.balanceinertia = True
model = spec.compile()
data = mujoco.MjData(model)
rng = np.random.default_rng(seed)
hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
if len(hinges) != model.njnt:
    sys.exit("the model has joints other than hinges")
names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in hinges]
bodies = [(b, mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)) for b in range(1, model.nbody)]
# The geoms left (the meshes are deleted above): body, type name and size; their poses at the
# first GEOM_SAMPLES samples.
GEOM_SAMPLES = 100
# (handplan reads a hand's geoms: not the world body's, nor planes, height fields or SDFs.)
passed_over = {mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_HFIELD, mujoco.mjtGeom.mjGEOM_SDF}
kept = [g for g in range(model.ngeom)
        if model.geom_bodyid[g] != 0 and mujoco.mjtGeom(model.geom_type[g]) not in passed_over]
geoms = [{
    "body": mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]),
    "type": mujoco.mjtGeom(model.geom_type[g]).name.removeprefix("mjGEOM_").lower(),
    "size": [float(v) for v in model.geom_size[g]],
} for g in kept]
samples = []
for k in range(count):
    q = np.zeros(model.nq)
    for j in hinges:
        lo, hi = model.jnt_range[j] if model.jnt_limited[j] else (-np.pi, np.pi)
        q[model.jnt_qposadr[j]] = rng.uniform(lo, hi)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    sample = {
        "q": [float(q[model.jnt_qposadr[j]]) for j in hinges],
        "bodies": {name: [*map(float, data.xpos[b]), *map(float, data.xquat[b])]
                   for b, name in bodies if name},
    }
    if k < GEOM_SAMPLES:
        poses = []
        for g in kept:
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, data.geom_xmat[g])
            poses.append([*map(float, data.geom_xpos[g]), *map(float, quat)])
        sample["geoms"] = poses
    samples.append(sample)
json.dump({"joints": names, "geoms": geoms, "samples": samples}, sys.stdout)
sys.stdout.write("\n")
