#!/usr/bin/env python3
"""Learns a 7-DOF arm movement in MuJoCo from Python with motorskill.

The arm of the T-ball task, robots/arm7.urdf, is loaded by MuJoCo's Python package
(its URDF importer, as tests/mujoco_crosscheck.py loads it), with a position servo on
every joint (kp, kv per joint) and gravity compensation. The movement is a
``motorskill.Dmp`` per joint (7 DOFs sharing one phase, 5 weights each) that starts
and ends at the rest pose; the skill is to bring the hand through a via point in
space half-way through the movement (the 7-DOF analogue of the paper's via-point
benchmark, Section 5.1). The cost is computed from MuJoCo's state: the distance of
the hand to the via point at t = 0.5 s, plus a small penalty on the joint speeds at
the end. The weights are learned by motorskill's CMA-ES through ``Optimizer``'s
ask/tell.

Prints the learning curve (cost and via-point distance of the mean every few
generations) and exits non-zero unless the via-point distance of the learned
movement is at most 1/5 of the initial one (CLAIM).

Run: `pip install ./crates/python mujoco` then `python3 crates/python/examples/mujoco_via_point.py`.
"""

import os
import sys
import time

import numpy as np

try:
    import mujoco
except ImportError as e:  # pragma: no cover - environment problem
    print(f"mujoco_via_point: needs `pip install mujoco` ({e})", file=sys.stderr)
    sys.exit(2)

import motorskill as ms

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
URDF = os.path.join(ROOT, "robots", "arm7.urdf")
REST = np.array([0.0, 0.4, 0.0, 1.0, 0.0, 0.0, 0.0])
# The via point: where the hand is at this pose (so it is reachable).
VIA_POSE = REST + np.array([0.6, 0.5, 0.3, -0.6, 0.0, 0.3, 0.0])
KP = np.array([300.0, 300.0, 150.0, 150.0, 20.0, 20.0, 20.0])
KV = KP / 10.0
DT = 0.01  # DMP step
SUBSTEPS = 5  # MuJoCo steps per DMP step (2 ms)
VIA_TIME = 0.5
GENERATIONS = 40
CLAIM = 5.0  # the via-point distance falls at least 5-fold


def load():
    spec = mujoco.MjSpec.from_file(URDF)
    spec.compiler.discardvisual = True
    spec.compiler.fusestatic = True
    spec.option.timestep = DT / SUBSTEPS
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for body in spec.bodies:
        body.gravcomp = 1.0
    for joint, kp, kv in zip(spec.joints, KP, KV):
        act = spec.add_actuator()
        act.name = joint.name
        act.target = joint.name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=kp, kv=kv)
    model = spec.compile()
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    return model


MODEL = load()
DATA = mujoco.MjData(MODEL)
HAND = mujoco.mj_name2id(MODEL, mujoco.mjtObj.mjOBJ_BODY, "hand_link")


def hand_at(q):
    DATA.qpos[:] = q
    mujoco.mj_kinematics(MODEL, DATA)
    return DATA.xpos[HAND].copy()


VIA = hand_at(VIA_POSE)


def simulate(q_des):
    """Tracks the desired joint trajectory (S, 7) in MuJoCo; returns the cost
    and the hand's distance to the via point at VIA_TIME."""
    mujoco.mj_resetData(MODEL, DATA)
    DATA.qpos[:] = REST
    mujoco.mj_forward(MODEL, DATA)
    k_via = int(round(VIA_TIME / DT))
    dist = None
    for k in range(len(q_des)):
        if k == k_via:
            dist = float(np.linalg.norm(DATA.xpos[HAND] - VIA))
        DATA.ctrl[:] = q_des[k]
        mujoco.mj_step(MODEL, DATA, nstep=SUBSTEPS)
    return dist + 0.01 * float(np.sum(DATA.qvel**2)), dist


def main():
    t0 = time.perf_counter()
    dmp = ms.Dmp(REST, REST, n_basis=5, duration=1.0, dt=DT)
    opt = ms.Optimizer("cmaes", np.zeros(dmp.num_params), 30.0, seed=1, popsize=12)
    _, d0 = simulate(dmp.rollout()["q"])
    print(f"arm7 in MuJoCo {mujoco.__version__}: {dmp.num_params} DMP weights (7 DOFs x 5), "
          f"CMA-ES population {opt.popsize}; via point {np.round(VIA, 3)} m")
    print("generation  rollouts  mean cost  via distance (m)")
    print(f"{0:10d}  {0:8d}  {simulate(dmp.rollout()['q'])[0]:9.4f}  {d0:.4f}")
    for g in range(1, GENERATIONS + 1):
        X = opt.ask()
        trajectories = dmp.rollouts(X)["q"]  # (popsize, S, 7), in parallel in Rust
        opt.tell(X, [simulate(q)[0] for q in trajectories])
        if g % 5 == 0:
            cost, dist = simulate(dmp.rollout(opt.mean)["q"])
            print(f"{g:10d}  {opt.evaluations:8d}  {cost:9.4f}  {dist:.4f}")
    _, d_final = simulate(dmp.rollout(opt.mean)["q"])
    print(f"via distance {d0:.4f} m -> {d_final:.4f} m ({d0 / d_final:.1f}x smaller, claimed >= {CLAIM:g}x) "
          f"in {opt.evaluations} rollouts, {time.perf_counter() - t0:.1f} s")
    if not d_final * CLAIM <= d0:
        print("mujoco_via_point: FAILED to improve by the claimed amount", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
