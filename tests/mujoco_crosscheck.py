#!/usr/bin/env python3
"""Cross-checks the rapier arm of the T-ball task (paper Section 5.2) against MuJoCo.

The same robots/arm7.urdf is loaded by MuJoCo (its URDF importer, as is: 7 hinge
joints, 6.06 kg of moving links, the bat fused into the hand) and simulated by both arm
dynamics of the episodes, ours (`--arm-dynamics native`, away from the ball and the
joint limits) and rapier's multibody (`--arm-dynamics rapier`, which takes over near
them), through `cargo run --example arm_trajectory`, with
the joint damping and armature read back from rapier, the same gravity, the same
zero-order-hold joint torques (held over each rapier physics step) and no contacts
and no joint limits in either (`--limits 0`; inside the limits rapier's limit
constraints are inactive anyway, but free motion under gravity soon reaches some
limit, and a limit impact is a contact model, not the dynamics checked here).

For every case (free motion from several states with zero torque, with gravity, as the
episodes' links feel it since issue #20, and with weightless links; motion under
sinusoidal torques) the
reference is MuJoCo's RK4 at 2.5e-5 s. Both time steppings are first order (semi-implicit
Euler substeps, implicit damping; rapier also linearises the Coriolis term implicitly),
so a trajectory is q(h) = q + C h + O(h^2) with h = physics_dt:

1. model: the Richardson extrapolation 2 q(1e-4 s) - q(2e-4 s), which cancels the
   first-order term of the integrator and of the torque's zero-order hold, against
   the reference under the continuous torque profile (held per 2.5e-5 s only):
   max |dq| <= 1e-3 rad over 0.5 s (`SMALL_STEP_TOL`). This is the check of the
   dynamics (masses, inertias, joint frames, damping, gravity, Coriolis terms).
2. small step: each engine at 1e-4 s against the reference with the same zero-order hold.
   Its error is the integrator's: asserted first order (the error at 2e-4 s is
   `FIRST_ORDER` = 1.6-2.4 times the error at 1e-4 s); below 1e-3 rad for all but the
   fastest cases (printed).
3. episode step: each engine at the episodes' 0.0025 s (and 0.00125 s) against the
   reference with that hold: first order again, and bounded by the first-order
   prediction from the small step, e(0.0025) <= 1.3 * 25 * e(1e-4 s) (`PREDICTION_SLACK`).

Before the fix in `TballSim` (rapier3d-urdf / parry gave the hand link, whose smallest
principal moment is a double one, its moments about the wrong axes) check 1 failed by
1e-2 to 8e-2 rad whatever the step.

Finally it times MuJoCo's step for the arm plus a ball on a tee (Euler, 0.0025 s,
contacts on, C loop `mj_step(nstep=...)`), to compare with our criterion bench
(`cargo bench -p motorskill-sim --bench tball_episode`).

Exits 0 with "N passed, 0 failed" or non-zero with the failing checks.
Needs `pip install mujoco numpy`; run from anywhere: `python3 tests/mujoco_crosscheck.py`
(set ARM_TRAJECTORY_BIN to an already built example binary to skip `cargo run`).
"""

import json
import math
import os
import subprocess
import sys
import time

try:
    import mujoco
    import numpy as np
except ImportError as e:  # pragma: no cover - environment problem
    print(f"mujoco_crosscheck: needs `pip install mujoco numpy` ({e})", file=sys.stderr)
    sys.exit(2)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
URDF = os.path.join(ROOT, "robots", "arm7.urdf")
DURATION = 0.5
SMALL_DT = 1e-4
DEFAULT_DT = 0.0025
REF_DT = 2.5e-5
SMALL_STEP_TOL = 1e-3
FIRST_ORDER = (1.6, 2.4)
PREDICTION_SLACK = 1.3
# Both arm dynamics of the episodes (`--arm-dynamics`): ours, which moves the arm away from
# the ball and the joint limits, and rapier's multibody, which takes over near them.
ENGINES = ("native", "rapier")

# Initial states (rad, rad/s) and torque profiles. Amplitudes are in N m; the wrist's
# are small because its links are light.
POSE_A = [0.3, 0.6, 0.2, 0.9, 0.1, -0.3, 0.05]
POSE_B = [-0.8, -0.4, -0.5, 1.6, -0.6, 0.4, -0.2]
POSE_C = [1.2, 1.5, 0.8, 1.2, 0.5, -0.6, 0.1]
ZERO = [0.0] * 7
CASES = [
    {"name": "free_gravity_rest_A", "q0": POSE_A, "qd0": ZERO, "gravity": 1},
    {"name": "free_gravity_moving_B", "q0": POSE_B, "qd0": [1.0, 0.5, -0.8, -0.5, 1.0, -0.5, 0.3],
     "gravity": 1},
    {"name": "free_compensated_spin_C", "q0": POSE_C, "qd0": [3.0, -1.0, 1.0, 0.8, -1.5, 1.0, 0.3],
     "gravity": 0},
    {"name": "sines_gravity_A", "q0": POSE_A, "qd0": ZERO, "gravity": 1,
     "amp": [2.0, 3.0, 0.8, 1.5, 0.02, 0.04, 0.03], "freq": [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0],
     "phase": [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]},
    {"name": "sines_compensated_C", "q0": POSE_C, "qd0": [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
     "gravity": 0, "amp": [3.0, 2.0, 0.5, 1.5, 0.02, 0.03, 0.02],
     "freq": [2.0, 1.0, 3.0, 1.5, 4.0, 2.5, 5.0], "phase": [0.3, 0.0, 2.0, 1.0, 0.0, 0.7, 1.1]},
]


def fmt_list(v):
    return ",".join(repr(float(x)) for x in v)


def rapier_command():
    """`cargo run` of the example (the dev profile CI builds for the tests; its dependencies, rapier among them, are optimised), or the binary named by ARM_TRAJECTORY_BIN.

    No `-p motorskill-sim`: selecting the package alone resolves the dependencies' features
    apart from the workspace's and rebuilds rapier and everything under it a second time
    (about 2 GB more in the target directory); without it the tests' build is reused."""
    binary = os.environ.get("ARM_TRAJECTORY_BIN")
    if binary:
        return [binary]
    return ["cargo", "run", "--quiet", "--locked", "--example", "arm_trajectory", "--"]


def run_rapier(case, physics_dt, engine, solver_iterations=4):
    cmd = rapier_command() + [
           "--q0", fmt_list(case["q0"]), "--qd0", fmt_list(case["qd0"]),
           "--duration", repr(DURATION), "--physics-dt", repr(physics_dt),
           "--solver-iterations", str(solver_iterations), "--gravity", str(case["gravity"]),
           "--limits", "0", "--arm-dynamics", engine]
    for key in ("amp", "freq", "phase"):
        if key in case:
            cmd += ["--" + key, fmt_list(case[key])]
    out = subprocess.run(cmd, cwd=ROOT, check=False, capture_output=True, text=True)
    if out.returncode != 0:
        print(out.stderr, file=sys.stderr)
        raise SystemExit(f"mujoco_crosscheck: the rapier example failed: {' '.join(cmd)}")
    data = json.loads(out.stdout)
    for key in ("t", "q", "qd", "damping", "armature"):
        data[key] = np.asarray(data[key], dtype=float)
    return data


def load_mujoco(rapier, integrator, timestep):
    """The URDF as MuJoCo imports it, with rapier's damping, armature and gravity."""
    spec = mujoco.MjSpec.from_file(URDF)
    spec.compiler.discardvisual = True
    spec.compiler.fusestatic = True
    model = spec.compile()
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(model.njnt)]
    if names != rapier["joint_names"]:
        raise SystemExit(f"mujoco_crosscheck: joint order differs: {names} vs {rapier['joint_names']}")
    model.dof_damping[:] = rapier["damping"]
    model.dof_armature[:] = rapier["armature"]
    model.dof_frictionloss[:] = 0.0
    model.opt.gravity[:] = [0.0, 0.0, -rapier["gravity"]]
    model.opt.timestep = timestep
    model.opt.integrator = integrator
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
    return model


def torque(case, t):
    amp = case.get("amp", ZERO)
    freq = case.get("freq", ZERO)
    phase = case.get("phase", ZERO)
    return np.array([a * math.sin(2.0 * math.pi * f * t + p) for a, f, p in zip(amp, freq, phase)])


def run_mujoco(case, rapier, integrator, timestep, hold_dt):
    """q(t) at multiples of hold_dt, torque held over each hold_dt interval."""
    model = load_mujoco(rapier, integrator, timestep)
    data = mujoco.MjData(model)
    data.qpos[:] = case["q0"]
    data.qvel[:] = case["qd0"]
    mujoco.mj_forward(model, data)
    sub = int(round(hold_dt / timestep))
    assert abs(sub * timestep - hold_dt) < 1e-12 * max(1.0, hold_dt / timestep)
    steps = int(round(DURATION / hold_dt))
    q = np.empty((steps + 1, 7))
    q[0] = data.qpos
    for k in range(steps):
        data.qfrc_applied[:] = torque(case, k * hold_dt)
        mujoco.mj_step(model, data, nstep=sub)
        q[k + 1] = data.qpos
    return q, model


def sample(traj, every):
    return traj[::every]


def time_mujoco_arm_and_ball():
    """Mean wall time of one MuJoCo step (arm + ball on a tee, contacts on)."""
    spec = mujoco.MjSpec.from_file(URDF)
    spec.compiler.discardvisual = True
    spec.option.timestep = DEFAULT_DT
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    for g in spec.geoms:
        g.contype, g.conaffinity = 1, 2  # arm and base: collide with the ball only
    ball = spec.worldbody.add_body(name="ball", pos=[0.0, 1.05, 0.78])
    ball.add_freejoint()
    ball.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.037, 0, 0], mass=0.145,
                  contype=2, conaffinity=1 | 4)
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.012, 0.37, 0],
                            pos=[0.0, 1.05, 0.37], contype=4, conaffinity=2)
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:7] = POSE_A
    mujoco.mj_forward(model, data)
    data.qfrc_applied[:7] = [2.0, 3.0, 1.0, 1.0, 0.05, 0.05, 0.05]
    mujoco.mj_step(model, data, nstep=200)  # warm up
    best_wall, best_cpu = math.inf, math.inf
    n = 2000
    for _ in range(5):
        mujoco.mj_resetData(model, data)
        data.qpos[:7] = POSE_A
        mujoco.mj_forward(model, data)
        wall, cpu = time.perf_counter(), time.thread_time()
        mujoco.mj_step(model, data, nstep=n)
        best_cpu = min(best_cpu, (time.thread_time() - cpu) / n)
        best_wall = min(best_wall, (time.perf_counter() - wall) / n)
    return best_wall, best_cpu, model.nv


def main():
    passed, failed = 0, []

    def check(ok, what):
        nonlocal passed
        if ok:
            passed += 1
        else:
            failed.append(what)
        print(("ok   " if ok else "FAIL ") + what)

    print(f"mujoco {mujoco.__version__}, numpy {np.__version__}")
    rk4 = mujoco.mjtIntegrator.mjINT_RK4
    rows = []
    steps = (SMALL_DT, 2 * SMALL_DT, DEFAULT_DT / 2, DEFAULT_DT)
    for case in CASES:
        refs, cont = {}, None
        for engine in ENGINES:
            name = f"{case['name']} [{engine}]"
            runs = {h: run_rapier(case, h, engine) for h in steps}
            r_small = runs[SMALL_DT]
            if any(not np.allclose(r["damping"], r_small["damping"]) for r in runs.values()):
                raise SystemExit("mujoco_crosscheck: damping differs between runs")
            # References (the same for both engines): RK4 at 2.5e-5 s with the torque held
            # per physics step of the run compared, and with the torque held per 2.5e-5 s
            # only (continuous profile).
            if cont is None:
                refs = {h: run_mujoco(case, r_small, rk4, REF_DT, h)[0] for h in steps}
                cont, _ = run_mujoco(case, r_small, rk4, REF_DT, REF_DT)
            err = {h: np.abs(r["q"] - refs[h]).max(axis=0) for h, r in runs.items()}
            every = int(round(2 * SMALL_DT / REF_DT))
            extrapolated = 2.0 * r_small["q"][::2] - runs[2 * SMALL_DT]["q"]
            e_model = np.abs(extrapolated - cont[::every]).max(axis=0)
            travel = np.abs(cont - cont[0]).max()
            e1, e2 = err[SMALL_DT].max(), err[2 * SMALL_DT].max()
            eh, ed = err[DEFAULT_DT / 2].max(), err[DEFAULT_DT].max()
            prediction = PREDICTION_SLACK * (DEFAULT_DT / SMALL_DT) * e1
            rows.append((name, travel, e_model.max(), e1, e2, eh, ed, prediction))
            per_joint = " ".join(f"{v:.1e}" for v in e_model)
            check(e_model.max() <= SMALL_STEP_TOL,
                  f"{name}: model, extrapolated vs MuJoCo: max |dq| = {e_model.max():.2e} rad "
                  f"<= {SMALL_STEP_TOL:.0e} (per joint {per_joint})")
            lo, hi = FIRST_ORDER
            check(lo <= e2 / e1 <= hi,
                  f"{name}: small step first order: {e2:.2e} at {2 * SMALL_DT} s / {e1:.2e} at "
                  f"{SMALL_DT} s = {e2 / e1:.2f} in [{lo}, {hi}]")
            check(lo <= ed / eh <= hi,
                  f"{name}: episode step first order: {ed:.2e} at {DEFAULT_DT} s / {eh:.2e} at "
                  f"{DEFAULT_DT / 2} s = {ed / eh:.2f} in [{lo}, {hi}]")
            check(ed <= prediction,
                  f"{name}: episode step error {ed:.2e} rad <= first-order prediction "
                  f"{PREDICTION_SLACK} * {DEFAULT_DT / SMALL_DT:.0f} * {e1:.2e} = {prediction:.2e}")

    print()
    print("| case [arm dynamics] | max travel (rad) | model: extrapolated vs MuJoCo | 1e-4 s "
          "| 2e-4 s | 0.00125 s | 0.0025 s | bound at 0.0025 s |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, travel, m, e1, e2, eh, ed, pred in rows:
        print(f"| {name} | {travel:.3f} | {m:.2e} | {e1:.2e} | {e2:.2e} | {eh:.2e} | {ed:.2e} "
              f"| {pred:.2e} |")
    print()
    wall, cpu, nv = time_mujoco_arm_and_ball()
    print(f"MuJoCo {mujoco.__version__} step, arm + ball on a tee (nv = {nv}, Euler, "
          f"dt = {DEFAULT_DT} s, contacts on, best of 5 x 2000 steps): {wall * 1e6:.2f} us wall, "
          f"{cpu * 1e6:.2f} us CPU of the thread")
    print()
    if failed:
        print("mujoco_crosscheck: MISMATCH between rapier and MuJoCo:", file=sys.stderr)
        for f in failed:
            print("  " + f, file=sys.stderr)
    print(f"{passed} passed, {len(failed)} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
