#!/usr/bin/env python3
"""Forward kinematics of a URDF model by Pinocchio: the cross-check of handplan's URDF reader.

    pip install -r tools/requirements-urdf.txt
    python3 tools/urdf_fk.py < request.json

The request (JSON on stdin): {"urdf": PATH, "frames": [link names], "postures": [{joint name:
value (rad)}, ...]}; every joint of the model is given a value (mimic joints too, so that how
Pinocchio treats <mimic> does not matter). Prints, as JSON, per posture the world position (m)
of every frame's origin (the link frame, Pinocchio's BODY frame).
"""

import json
import sys

import numpy as np
import pinocchio as pin


def main():
    request = json.load(sys.stdin)
    model = pin.buildModelFromUrdf(request["urdf"])
    data = model.createData()
    frames = [model.getFrameId(name, pin.FrameType.BODY) for name in request["frames"]]
    for name, fid in zip(request["frames"], frames):
        if fid >= model.nframes:
            raise SystemExit(f"no link frame named {name!r} in the model")
    out = []
    for posture in request["postures"]:
        q = pin.neutral(model)
        for j in range(1, model.njoints):
            name = model.names[j]
            if name not in posture:
                raise SystemExit(f"the posture gives no value for joint {name!r}")
            q[model.joints[j].idx_q] = posture[name]
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        out.append([data.oMf[fid].translation.tolist() for fid in frames])
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
