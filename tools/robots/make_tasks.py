#!/usr/bin/env python3
"""Writes the demonstrations and task files under tasks/ for the vendored
robots (robots/panda, robots/ur5) and prints the checks behind them.

    python3 tools/robots/make_tasks.py        # needs numpy only

Reach demos: a minimum-jerk (quintic, zero velocity and acceleration at both
ends) joint motion, 1.5 s sampled every 0.01 s. The reach target is
FK(q_end + s*dq) for a fixed joint-offset direction dq, s chosen by bisection
so that the target lies TARGET_DIST from the demo's end point.

Hit demo (Panda): a horizontal forehand-like sweep through three keyframes
(backswing, contact, follow-through) joined by quintic Hermite segments with
zero acceleration at every keyframe, zero velocity at the ends and the
minimum-jerk peak velocity at contact. The ball is put 2 cm below the bat's
sweet spot at the contact instant (rounded to 0.1 mm).
"""
import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import fk  # noqa: E402

ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
TASKS = os.path.join(ROOT, "tasks")
DT = 0.01
TARGET_DIST = 0.14


def r(x):
    return repr(float(x))


def vec(v):
    return "[" + ", ".join(r(x) for x in v) + "]"


def min_jerk(q0, q1, T, n):
    t = np.arange(n) * DT
    s = t / T
    b = 10 * s**3 - 15 * s**4 + 6 * s**5
    return t, q0[None, :] + (q1 - q0)[None, :] * b[:, None]


def hermite5(p0, v0, p1, v1, d, t):
    """Quintic with zero acceleration at both ends, t in [0, d]."""
    s = t / d
    V0, V1, D = v0 * d, v1 * d, p1 - p0
    # p(s) = p0 + V0 s + a3 s^3 + a4 s^4 + a5 s^5 (p''(0) = 0)
    A = np.array([[1, 1, 1], [3, 4, 5], [6, 12, 20]], dtype=float)
    rhs = np.stack([D - V0, V1 - V0, np.zeros_like(D)])
    a3, a4, a5 = np.linalg.solve(A, rhs)
    return p0 + V0 * s[:, None] + a3 * s[:, None] ** 3 + a4 * s[:, None] ** 4 + a5 * s[:, None] ** 5


def write_csv(path, names, t, Q):
    with open(path, "w") as f:
        f.write(",".join(["t"] + names) + "\n")
        for i in range(len(t)):
            f.write(",".join([repr(i / 100)] + [r(v) for v in Q[i]]) + "\n")


def check_demo(name, joints, Q, frac, margin):
    lo = np.array([j.limit["lower"] for j in joints])
    hi = np.array([j.limit["upper"] for j in joints])
    vl = np.array([j.limit["velocity"] for j in joints])
    qd = np.gradient(Q, DT, axis=0)
    peak = np.abs(qd).max(axis=0)
    m = np.minimum(Q.min(axis=0) - lo, hi - Q.max(axis=0))
    print(f"{name}: min position margin per joint {np.round(m, 3).tolist()} rad")
    print(f"{name}: peak speed / limit per joint {np.round(peak / vl, 3).tolist()}")
    assert (m >= margin).all(), "position margin"
    assert (peak <= frac * vl + 1e-9).all(), "speed limit"


def reach(name, urdf_rel, tool, tool_point, q_start, q_end, dq):
    robot = fk.Robot(os.path.join(ROOT, urdf_rel))
    joints = robot.active(tool)
    names = [j.name for j in joints]
    q_start, q_end, dq = map(np.array, (q_start, q_end, dq))
    n = 151
    t, Q = min_jerk(q_start, q_end, 1.5, n)
    check_demo(name + " reach demo", joints, Q, 0.5, 0.2)
    p_start = robot.point(q_start, tool, tool_point)
    p_end = robot.point(q_end, tool, tool_point)

    def dist(s):
        return float(np.linalg.norm(robot.point(q_end + s * dq, tool, tool_point) - p_end))

    lo_s, hi_s = 0.0, 1.0
    assert dist(hi_s) > TARGET_DIST
    for _ in range(60):
        mid = 0.5 * (lo_s + hi_s)
        lo_s, hi_s = (mid, hi_s) if dist(mid) < TARGET_DIST else (lo_s, mid)
    s = round(0.5 * (lo_s + hi_s), 4)
    q_tgt = q_end + s * dq
    lo = np.array([j.limit["lower"] for j in joints])
    hi = np.array([j.limit["upper"] for j in joints])
    assert ((q_tgt - lo) >= 0.2).all() and ((hi - q_tgt) >= 0.2).all()
    target = robot.point(q_tgt, tool, tool_point)
    d = float(np.linalg.norm(target - p_end))
    assert 0.10 <= d <= 0.20
    print(f"{name}: joints {names}")
    print(f"{name}: demo start point {vec(p_start)}")
    print(f"{name}: demo end point   {vec(p_end)}")
    print(f"{name}: target = FK(q_end + {vec(s * dq)}) = {vec(target)}")
    print(f"{name}: |target - end| = {d:.4f} m")
    write_csv(os.path.join(TASKS, f"{name}_reach_demo.csv"), names, t, Q)
    urdf_from_task = os.path.relpath(os.path.join(ROOT, urdf_rel), TASKS)
    with open(os.path.join(TASKS, f"{name}_reach.toml"), "w") as f:
        f.write(f"""# {name}: move the tool point from the end of a min-jerk demonstration to a point {d * 100:.1f} cm away
[robot]
urdf = "{urdf_from_task}"
tool = "{tool}"
tool_point = {vec(tool_point)}   # in the tool link frame
# base = "{robot.root}"        # default: the URDF's root

[demo]
csv = "{name}_reach_demo.csv"

[[objective]]
kind = "reach"
target = {vec(target)}   # metres, in the base link frame; FK(q_end + dq), dq = {vec(s * dq)}
weight = 1000.0

[learn]
method = "pibb"
rollouts = 500
seed = 0
""")
    return robot


def seg_point_dist(a, b, p):
    ab = b - a
    u = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0)
    return float(np.linalg.norm(a + u * ab - p)), u


def hit_panda():
    name = "panda"
    urdf_rel = "robots/panda/panda.urdf"
    tool = "panda_hand"
    tcp = np.array([0.0, 0.0, 0.1034])          # between the fingertips
    radius, length = 0.03, 0.5
    origin = np.array([0.0, 0.0, 0.3])          # bat from z=0.05 to z=0.55
    sweet = 0.8                                  # fraction of the length from the handle
    robot = fk.Robot(os.path.join(ROOT, urdf_rel))
    joints = robot.active(tool)
    names = [j.name for j in joints]
    # contact posture: bat pointing 45 deg down and radially out, toward -y
    qc = np.array([-math.pi / 2, -0.25, 0.0, -2.0, 0.0, 2.5, 0.785])
    back = qc + np.array([-0.5, -0.1, -0.5, 0.1, 0.0, 0.15, 0.0])
    thru = qc + np.array([0.5, -0.1, 0.5, 0.1, 0.0, -0.15, 0.0])
    T, tc = 1.5, 0.75
    vc = 1.875 * (thru - back) / T              # min-jerk-like peak speed at contact
    n = 151
    t = np.arange(n) * DT
    Q = np.zeros((n, 7))
    a = t <= tc + 1e-12
    Q[a] = hermite5(back, np.zeros(7), qc, vc, tc, t[a])
    Q[~a] = hermite5(qc, vc, thru, np.zeros(7), T - tc, t[~a] - tc)
    check_demo(name + " hit demo", joints, Q, 0.6, 0.2)
    ic = int(round(tc / DT))

    def bat(q):
        Tm = robot.fk(q, tool)
        R, p = Tm[:3, :3], Tm[:3, 3]
        zb = R[:, 2]
        c = R @ origin + p
        return c - 0.5 * length * zb, c + 0.5 * length * zb

    a0, b0 = bat(Q[ic])
    sweet_pt = a0 + sweet * (b0 - a0)
    ball = np.round(sweet_pt + np.array([0.0, 0.0, -0.02]), 4) + 0.0  # 0.1 mm grid, no -0.0
    # closest approach over the demo, with a fine resampling around contact
    best = (1e9, None, None)
    for i in range(n):
        a_i, b_i = bat(Q[i])
        d, u = seg_point_dist(a_i, b_i, ball)
        if d < best[0]:
            best = (d, i, u)
    d, i, u = best
    q_prev, q_next = Q[max(i - 1, 0)], Q[min(i + 1, n - 1)]
    pa, pb_ = bat(q_prev), bat(q_next)
    v = ((pb_[0] + u * (pb_[1] - pb_[0])) - (pa[0] + u * (pa[1] - pa[0]))) / (2 * DT)
    vdir = v / np.linalg.norm(v)
    direction = np.array([1.0, 0.0, 0.0])
    ang = math.degrees(math.acos(float(np.dot(vdir, direction))))
    print(f"{name} hit: joints {names}")
    print(f"{name} hit: bat axis at contact (t={tc}) from {vec(a0)} to {vec(b0)}")
    print(f"{name} hit: ball centre {vec(ball)}")
    print(f"{name} hit: closest approach axis-segment to ball centre {d:.4f} m at t={i * DT:.2f} s, "
          f"{u:.3f} of the bat length")
    print(f"{name} hit: bat speed there {np.linalg.norm(v):.3f} m/s, direction {vec(vdir)}, "
          f"{ang:.1f} deg from {vec(direction)}")
    tcp_ball = float(np.linalg.norm(robot.point(Q[ic], tool, tcp) - ball))
    print(f"{name} hit: tool point to ball at contact {tcp_ball:.3f} m")
    write_csv(os.path.join(TASKS, f"{name}_hit_demo.csv"), names, t, Q)
    with open(os.path.join(TASKS, f"{name}_hit.toml"), "w") as f:
        f.write(f"""# panda: forehand-like horizontal swing of a bat held in the gripper, hitting a ball off a tee along +x
[robot]
urdf = "../{urdf_rel}"
tool = "{tool}"
tool_point = {vec(tcp)}   # between the fingertips (panda_hand_tcp)
# base = "{robot.root}"        # default: the URDF's root

[robot.tool_shape]
kind = "cylinder"
radius = {r(radius)}
length = {r(length)}
origin = {vec(origin)}   # centre, tool link frame: the bat runs from z=0.05 to z=0.55
rpy = [0.0, 0.0, 0.0]       # cylinder axis = the hand's z

[demo]
csv = "{name}_hit_demo.csv"

[[objective]]
kind = "hit"
ball = {vec(ball)}   # ball centre on the tee, base frame; the demo's bat axis passes {d * 100:.1f} cm from it at t={i * DT:.2f} s
ball_radius = 0.037
ball_mass = 0.145
direction = {vec(direction)}
weight = 1000.0

[[objective]]
kind = "acceleration"
weight = 1.0

[learn]
method = "pibb"
rollouts = 500
seed = 0
""")


def main():
    os.makedirs(TASKS, exist_ok=True)
    reach("panda", "robots/panda/panda.urdf", "panda_hand", [0.0, 0.0, 0.1034],
          [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
          [0.5, -0.35, 0.2, -2.1, 0.15, 1.85, 0.9],
          [0.3, 0.3, 0.0, 0.3, 0.0, 0.0, 0.0])
    print()
    reach("ur5", "robots/ur5/ur5.urdf", "tool0", [0.0, 0.0, 0.0],
          [0.0, -1.4, 1.4, -1.571, -1.571, 0.0],
          [0.7, -1.75, 1.9, -1.75, -1.571, 0.4],
          [0.3, 0.3, -0.3, 0.0, 0.0, 0.0])
    print()
    hit_panda()


if __name__ == "__main__":
    main()
