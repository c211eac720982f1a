#!/usr/bin/env python3
"""Where MuJoCo puts the collision meshes of an MJCF model, for handplan's convex hulls of them
to be checked against.

    python3 tools/mujoco_hulls.py model.xml [SEED]

Loads the model with its collision meshes' files (or inline meshes; visual meshes are left
out), draws one joint vector (each hinge uniform
in its range, or in [-pi, pi] when it has none; seeded), runs mj_kinematics, and prints one JSON
object: the hinge names and values, and for every colliding mesh geom (contype or conaffinity not
0) its body's name and its mesh's vertices in the world frame (MuJoCo re-centres a mesh's
vertices on its inertial frame and moves the geom's frame to match: the world positions are the
model's own).
"""

import json
import sys

import mujoco
import numpy as np

path = sys.argv[1]
seed = int(sys.argv[2]) if len(sys.argv) > 2 else 1
spec = mujoco.MjSpec.from_file(path)
# Visual meshes do not collide (and a model may be carried without their files): left out.
for geom in [g for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH
             and g.contype == 0 and g.conaffinity == 0]:
    spec.delete(geom)
used = {g.meshname for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH}
for mesh in [m for m in spec.meshes if m.name not in used]:
    spec.delete(mesh)
spec.compiler.boundmass = 1e-6
spec.compiler.boundinertia = 1e-12
spec.compiler.balanceinertia = True
model = spec.compile()
data = mujoco.MjData(model)
rng = np.random.default_rng(seed)
hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
q = np.zeros(model.nq)
for j in hinges:
    lo, hi = model.jnt_range[j] if model.jnt_limited[j] else (-np.pi, np.pi)
    q[model.jnt_qposadr[j]] = rng.uniform(lo, hi)
data.qpos[:] = q
mujoco.mj_kinematics(model, data)
geoms = []
for g in range(model.ngeom):
    if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH:
        continue
    if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
        continue
    mesh = model.geom_dataid[g]
    start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
    local = model.mesh_vert[start:start + count]
    world = local @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
    geoms.append({
        "body": mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]),
        "vertices": world.tolist(),
    })
json.dump({
    "joints": [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in hinges],
    "q": [float(q[model.jnt_qposadr[j]]) for j in hinges],
    "geoms": geoms,
}, sys.stdout)
sys.stdout.write("\n")
