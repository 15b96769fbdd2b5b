#!/usr/bin/env python3
"""Cross-checks tools/robots/fk.py against pybullet (and, if installed,
yourdfpy, which computes in float64) on random joint vectors.

    /tmp/rv/bin/pip install pybullet numpy yourdfpy
    /tmp/rv/bin/python tools/robots/crosscheck_pybullet.py robots/panda/panda.urdf panda_hand 0 0 0.1034
    /tmp/rv/bin/python tools/robots/crosscheck_pybullet.py robots/ur5/ur5.urdf tool0 0 0 0

Prints the largest distance (m) between the tool points over the poses.
"""
import os
import sys

import numpy as np
import pybullet as pb

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fk  # noqa: E402


def quat_matrix(qx, qy, qz, qw):
    return np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
    ])


def main():
    urdf, tool = sys.argv[1], sys.argv[2]
    point = np.array([float(v) for v in sys.argv[3:6]]) if len(sys.argv) >= 6 else np.zeros(3)
    npose = int(sys.argv[6]) if len(sys.argv) >= 7 else 20
    robot = fk.Robot(urdf)
    active = robot.active(tool)
    cid = pb.connect(pb.DIRECT)
    body = pb.loadURDF(os.path.abspath(urdf), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE)
    index = {}
    for i in range(pb.getNumJoints(body)):
        info = pb.getJointInfo(body, i)
        index[info[1].decode()] = i
        if info[12].decode() == tool:
            tool_index = i
    # base link frame = base inertial frame * inverse(local inertial frame)
    bpos, born = pb.getBasePositionAndOrientation(body)
    lpos, lorn = pb.getDynamicsInfo(body, -1)[3:5]
    ipos, iorn = pb.invertTransform(lpos, lorn)
    fpos, forn = pb.multiplyTransforms(bpos, born, ipos, iorn)
    Rb, pbase = quat_matrix(*forn), np.array(fpos)
    try:
        import yourdfpy
        ydf = yourdfpy.URDF.load(urdf, load_meshes=False, build_collision_scene_graph=False,
                                 load_collision_meshes=False)
    except ImportError:
        ydf = None
    rng = np.random.default_rng(0)
    worst = 0.0
    worst_y = 0.0
    for _ in range(npose):
        q = []
        for j in active:
            lo, hi = j.limit["lower"], j.limit["upper"]
            q.append(rng.uniform(lo, hi))
            pb.resetJointState(body, index[j.name], q[-1])
        st = pb.getLinkState(body, tool_index, computeForwardKinematics=True)
        R = quat_matrix(*st[5])
        pw = R @ point + np.array(st[4])
        p_pb = Rb.T @ (pw - pbase)
        p_fk = robot.point(q, tool, point)
        worst = max(worst, float(np.linalg.norm(p_pb - p_fk)))
        if ydf is not None:
            ydf.update_cfg({j.name: v for j, v in zip(active, q)})
            T = ydf.get_transform(frame_to=tool, frame_from=robot.root)
            p_y = T[:3, :3] @ point + T[:3, 3]
            worst_y = max(worst_y, float(np.linalg.norm(p_y - p_fk)))
    pb.disconnect(cid)
    print(f"{urdf} tool={tool} point={point.tolist()} poses={npose} "
          f"max |fk.py - pybullet| = {worst:.3e} m")
    if ydf is not None:
        print(f"{urdf} tool={tool} max |fk.py - yourdfpy| = {worst_y:.3e} m")


if __name__ == "__main__":
    main()
