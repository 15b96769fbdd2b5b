#!/usr/bin/env python3
"""Cross-checks the chain dynamics of `motorskill_sim::chain` against MuJoCo.

For the three URDFs the chain simulates (robots/panda/panda.urdf to `panda_hand`, the
fingers held fixed; robots/ur5/ur5.urdf `world` to `tool0`; robots/arm7.urdf to
`bat_link`), our dynamics at given states come from the example `chain_dynamics`
(`cargo run --example chain_dynamics`, or the binary named by CHAIN_DYNAMICS_BIN), and
MuJoCo loads the same URDF through its URDF importer, from a temporary copy edited so:

* every `<collision>` and `<visual>` element is removed: the dynamics do not need them,
  MuJoCo then needs no mesh files (no `meshdir`), and no geom can lend a link an
  inertia (a link with `<inertial>` mass 0, such as Panda's `panda_link8` or UR5's
  `ee_link`, stays a massless frame, as in our model);
* a `<mujoco><compiler fusestatic="false" balanceinertia="false" boundmass="0"
  boundinertia="0" discardvisual="true"/></mujoco>` element is prepended: every link stays
  a body (the tool link among them, for its pose) and no inertia is altered;
* Panda's finger joints (`panda_finger_joint1`, and `panda_finger_joint2` that mimics it)
  become fixed joints at the same origin: our chain holds the fingers at their zero
  position (the lower limit, 0 m), so in both models they are rigid parts of the hand.

Joint damping, armature and friction loss are set to 0, gravity to (0, 0, -9.81), and
joint limits are disabled (the free motion below may run into them; a stop is not the
dynamics checked). Joints are mapped by name (`jnt_dofadr`).

Checks, per robot:

* masses: the mass MuJoCo gives each group of bodies welded to a joint's body
  (`body_weldid`) equals our body's mass for that joint (relative 1e-12); their sum
  is printed;
* at STATES random states inside the limits (seeded): (a) M(q) against `mj_fullM`,
  relative Frobenius error <= 1e-9; (b) h(q, q') = C q' + g against `qfrc_bias`, and (c)
  the inverse dynamics tau(q, q', q'') against `mj_inverse`'s `qfrc_inverse`, both
  relative to max(|tau|, 1 N m), <= 1e-9; (d) the tool link's 4x4 pose against the
  MuJoCo body's `xpos`/`xmat`, max abs <= 1e-9;
* (e) free motion for 0.5 s under zero torque with gravity, from rest and from a moving
  state: our semi-implicit Euler (the integration of `ChainSim::episode`, without its
  limits) at 1e-4 s and 2e-4 s, Richardson-extrapolated 2 q(1e-4) - q(2e-4) (which
  cancels the integrator's first-order error), against MuJoCo's RK4 at 2.5e-5 s: max
  |dq| <= 1e-3 rad. The unextrapolated error at 1e-4 s is printed too. What is left
  after the extrapolation is the integrator's second-order error, not the model's: for
  Panda from rest (the largest, a 3.1 rad fall) it is 4.2e-4, 1.1e-4, 2.7e-5 rad with
  the steps 1e-4, 5e-5, 2.5e-5 s (a quarter per halving; MuJoCo's reference moves by
  3e-13 rad at 1.25e-5 s).

MuJoCo imports UR5's root link `world` as its world body, so both bases are at the
identity; the other roots (`panda_link0`, arm7's `base_link`) become a body fixed at
the origin.

`--time`: times MuJoCo's `mj_step` for the Panda instead (the same import, and the
default one with static bodies fused; contacts and joint limits disabled, as in the
substep our bench times; Euler, dt = 0.0025 s, damping 0; a C loop `mj_step(nstep=400)`,
best of 6), printing microseconds per step, to compare with
`cargo bench -p motorskill-sim --bench chain_step` (`chain_step/substep`).

Exits 0 with "N passed, 0 failed" or non-zero with the failing checks.
Needs `pip install mujoco numpy`; run from anywhere: `python3 tests/mujoco_chain_crosscheck.py`.
"""

import json
import math
import os
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

try:
    import mujoco
    import numpy as np
except ImportError as e:  # pragma: no cover - environment problem
    print(f"mujoco_chain_crosscheck: needs `pip install mujoco numpy` ({e})", file=sys.stderr)
    sys.exit(2)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GRAVITY = 9.81
STATES = 6
SEED = 20261224
EXACT_TOL = 1e-9
MASS_TOL = 1e-12
DURATION = 0.5
SMALL_DT = 1e-4
REF_DT = 2.5e-5
MOTION_TOL = 1e-3
TIME_DT = 0.0025

# (name, URDF, base, tool, joints made fixed in MuJoCo's copy)
ROBOTS = [
    ("panda", "robots/panda/panda.urdf", None, "panda_hand",
     ("panda_finger_joint1", "panda_finger_joint2")),
    ("ur5", "robots/ur5/ur5.urdf", None, "tool0", ()),
    ("arm7", "robots/arm7.urdf", None, "bat_link", ()),
]
SPEED = 1.0  # joint speeds of the random states: uniform in +-SPEED rad/s


def chain_command():
    """The example's binary (CHAIN_DYNAMICS_BIN) or `cargo run` of it (no `-p`: selecting
    the package alone resolves dependency features apart and rebuilds the tree)."""
    binary = os.environ.get("CHAIN_DYNAMICS_BIN")
    if binary:
        return [binary]
    return ["cargo", "run", "--quiet", "--locked", "--example", "chain_dynamics", "--"]


def run_chain(request):
    cmd = chain_command()
    out = subprocess.run(cmd, cwd=ROOT, input=json.dumps(request), check=False,
                         capture_output=True, text=True)
    if out.returncode != 0:
        print(out.stderr, file=sys.stderr)
        raise SystemExit(f"mujoco_chain_crosscheck: the example failed: {' '.join(cmd)}")
    return json.loads(out.stdout)


def mujoco_urdf(path, fixed, fusestatic=False):
    """The URDF text MuJoCo loads: no collision or visual elements, `fixed` joints fixed,
    a <mujoco> compiler element first."""
    root = ET.parse(path).getroot()
    for link in root.findall("link"):
        for tag in ("collision", "visual"):
            for e in link.findall(tag):
                link.remove(e)
    names = {j.get("name") for j in root.findall("joint")}
    for name in fixed:
        if name not in names:
            raise SystemExit(f"mujoco_chain_crosscheck: {path} has no joint {name}")
    for j in root.findall("joint"):
        if j.get("name") in fixed:
            j.set("type", "fixed")
            for tag in ("mimic", "axis", "limit", "dynamics", "safety_controller"):
                for e in j.findall(tag):
                    j.remove(e)
    mj = ET.Element("mujoco")
    ET.SubElement(mj, "compiler", {
        "discardvisual": "true", "fusestatic": "true" if fusestatic else "false", "balanceinertia": "false",
        "boundmass": "0", "boundinertia": "0"})
    root.insert(0, mj)
    return ET.tostring(root, encoding="unicode")


def load_mujoco(path, fixed, fusestatic=False):
    # A temporary copy anywhere: no element left refers to a file.
    with tempfile.TemporaryDirectory() as tmp:
        copy = os.path.join(tmp, os.path.basename(path))
        with open(copy, "w", encoding="utf-8") as f:
            f.write(mujoco_urdf(path, fixed, fusestatic))
        model = mujoco.MjModel.from_xml_path(copy)
    model.dof_damping[:] = 0.0
    model.dof_armature[:] = 0.0
    model.dof_frictionloss[:] = 0.0
    model.opt.gravity[:] = [0.0, 0.0, -GRAVITY]
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
    return model


def full_mass(model, data):
    dense = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, dense)  # MuJoCo >= 3.3
    except TypeError:
        mujoco.mj_fullM(model, dense, data.qM)
    return dense


def dof_map(model, names):
    """For each of our joints (by name), MuJoCo's dof index."""
    idx = []
    for name in names:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            raise SystemExit(f"mujoco_chain_crosscheck: MuJoCo has no joint {name}")
        idx.append(int(model.jnt_dofadr[j]))
    if len(set(idx)) != len(idx) or model.nv != len(idx):
        raise SystemExit(f"mujoco_chain_crosscheck: MuJoCo has {model.nv} dofs, we {len(idx)}")
    return np.array(idx)


def limits(path, names):
    root = ET.parse(path).getroot()
    out = []
    for name in names:
        j = next(j for j in root.findall("joint") if j.get("name") == name)
        lim = j.find("limit")
        lo, hi = float(lim.get("lower")), float(lim.get("upper"))
        out.append((lo, hi))
    return np.array(out)


def mujoco_free_motion(model, q0, qd0, idx):
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.timestep = REF_DT
    data = mujoco.MjData(model)
    data.qpos[idx] = q0
    data.qvel[idx] = qd0
    sub = int(round(2 * SMALL_DT / REF_DT))
    steps = int(round(DURATION / (2 * SMALL_DT)))
    q = np.empty((steps + 1, len(idx)))
    q[0] = data.qpos[idx]
    for k in range(steps):
        mujoco.mj_step(model, data, nstep=sub)
        q[k + 1] = data.qpos[idx]
    return q


def time_panda(fusestatic):
    """Microseconds per mj_step of the Panda (wall, CPU of the thread)."""
    name, urdf, _, _, fixed = ROBOTS[0]
    model = load_mujoco(os.path.join(ROOT, urdf), fixed, fusestatic)
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    model.opt.timestep = TIME_DT
    data = mujoco.MjData(model)
    n = 400  # 1 s, as the chain_step bench's episode
    best_wall, best_cpu = math.inf, math.inf
    for rep in range(7):
        mujoco.mj_resetData(model, data)
        data.qpos[:] = [0.3, -0.5, 0.2, -2.0, 0.4, 1.6, 0.7]
        data.qvel[:] = [0.5, -0.3, 0.4, 0.2, -0.6, 0.3, 0.8]
        mujoco.mj_forward(model, data)
        data.qfrc_applied[:] = data.qfrc_bias  # held: the arm moves slowly, inside its limits
        wall, cpu = time.perf_counter(), time.thread_time()
        mujoco.mj_step(model, data, nstep=n)
        if rep > 0:  # the first is a warm-up
            best_cpu = min(best_cpu, (time.thread_time() - cpu) / n)
            best_wall = min(best_wall, (time.perf_counter() - wall) / n)
    what = "static bodies fused" if fusestatic else "every link a body, as checked"
    print(f"MuJoCo {mujoco.__version__} mj_step, {name} ({what}: nv = {model.nv}, "
          f"nbody = {model.nbody}; Euler, dt = {TIME_DT} s, contacts and limits disabled, "
          "no damping), "
          f"best of 6 x {n} steps: {best_wall * 1e6:.2f} us wall, {best_cpu * 1e6:.2f} us CPU "
          "of the thread")


def main():
    if "--time" in sys.argv[1:]:
        time_panda(fusestatic=False)
        time_panda(fusestatic=True)
        return 0
    passed, failed = 0, []

    def check(ok, what):
        nonlocal passed
        if ok:
            passed += 1
        else:
            failed.append(what)
        print(("ok   " if ok else "FAIL ") + what)

    print(f"mujoco {mujoco.__version__}, numpy {np.__version__}")
    rng = np.random.default_rng(SEED)
    for name, urdf, base, tool, fixed in ROBOTS:
        path = os.path.join(ROOT, urdf)
        names = run_chain({"urdf": path, "tool": tool, "base": base})["joint_names"]
        model = load_mujoco(path, fixed)
        idx = dof_map(model, names)
        n = len(names)
        lim = limits(path, names)
        margin = 0.05 * (lim[:, 1] - lim[:, 0])
        states = []
        for _ in range(STATES):
            q = rng.uniform(lim[:, 0] + margin, lim[:, 1] - margin)
            states.append({"q": q.tolist(), "qd": rng.uniform(-SPEED, SPEED, n).tolist(),
                           "qdd": rng.uniform(-2.0, 2.0, n).tolist()})
        ours = run_chain({"urdf": path, "tool": tool, "base": base, "gravity": GRAVITY,
                          "queries": states})

        # Masses: each joint's body against MuJoCo's bodies welded to it.
        data = mujoco.MjData(model)
        mj_masses = []
        for jname in names:
            body = model.jnt_bodyid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, jname)]
            weld = model.body_weldid[body]
            mj_masses.append(float(model.body_mass[model.body_weldid == weld].sum()))
        our_masses = np.array(ours["body_masses"])
        moving = float(model.body_mass[model.body_weldid != 0].sum())
        err = np.abs(our_masses - mj_masses).max() / our_masses.max()
        check(err <= MASS_TOL and abs(moving - our_masses.sum()) <= MASS_TOL * moving,
              f"{name}: body masses, ours {our_masses.sum():.6f} kg in {n} bodies, MuJoCo's "
              f"moving bodies {moving:.6f} kg (max per-body relative error {err:.1e})")

        tool_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tool)
        if tool_id < 0:
            raise SystemExit(f"mujoco_chain_crosscheck: MuJoCo has no body {tool}")
        errs = {"mass": [], "bias": [], "inverse": [], "pose": []}
        for state, res in zip(states, ours["queries"]):
            data.qpos[idx] = state["q"]
            data.qvel[idx] = state["qd"]
            mujoco.mj_forward(model, data)
            m_mj = full_mass(model, data)[np.ix_(idx, idx)]
            m_ours = np.array(res["mass"]).reshape(n, n)
            errs["mass"].append(np.linalg.norm(m_ours - m_mj) / np.linalg.norm(m_mj))
            bias_mj = data.qfrc_bias[idx]
            errs["bias"].append(np.abs(np.array(res["bias"]) - bias_mj).max()
                                / max(np.abs(bias_mj).max(), 1.0))
            data.qacc[idx] = state["qdd"]
            mujoco.mj_inverse(model, data)
            inv_mj = data.qfrc_inverse[idx]
            errs["inverse"].append(np.abs(np.array(res["inverse"]) - inv_mj).max()
                                   / max(np.abs(inv_mj).max(), 1.0))
            pose_mj = np.eye(4)
            pose_mj[:3, :3] = data.xmat[tool_id].reshape(3, 3)
            pose_mj[:3, 3] = data.xpos[tool_id]
            errs["pose"].append(np.abs(np.array(res["tool_pose"]).reshape(4, 4) - pose_mj).max())
        labels = {
            "mass": "(a) M(q) vs mj_fullM, relative Frobenius error",
            "bias": "(b) h(q, q') vs qfrc_bias, error / max(|h|, 1)",
            "inverse": "(c) tau(q, q', q'') vs mj_inverse, error / max(|tau|, 1)",
            "pose": f"(d) pose of {tool} vs MuJoCo's body, max abs error",
        }
        for key, label in labels.items():
            e = max(errs[key])
            check(e <= EXACT_TOL, f"{name}: {label}, max over {STATES} states {e:.1e} "
                  f"<= {EXACT_TOL:.0e}")

        # (e) Free motion under gravity, zero torque: from rest at state 0, moving from 1.
        steps = int(round(DURATION / SMALL_DT))
        for label, st, moving_state in (("from rest", states[0], False),
                                        ("moving", states[1], True)):
            qd0 = st["qd"] if moving_state else [0.0] * n
            runs = {}
            for h, k in ((SMALL_DT, steps), (2 * SMALL_DT, steps // 2)):
                sim = {"q0": st["q"], "qd0": qd0, "dt": h, "steps": k, "damping": 0.0}
                runs[h] = np.array(run_chain({"urdf": path, "tool": tool, "base": base,
                                              "gravity": GRAVITY, "simulate": sim})
                                   ["simulate"]["q"])
            ref = mujoco_free_motion(model, st["q"], qd0, idx)
            extrapolated = 2.0 * runs[SMALL_DT][::2] - runs[2 * SMALL_DT]
            e_model = np.abs(extrapolated - ref).max(axis=0)
            e_small = np.abs(runs[SMALL_DT][::2] - ref).max()
            travel = np.abs(ref - ref[0]).max()
            per_joint = " ".join(f"{v:.1e}" for v in e_model)
            check(e_model.max() <= MOTION_TOL,
                  f"{name}: (e) free motion {label} {DURATION} s (travel {travel:.2f} rad): "
                  f"2 q(1e-4) - q(2e-4) vs MuJoCo RK4 {REF_DT} s max |dq| = {e_model.max():.1e} "
                  f"rad <= {MOTION_TOL:.0e} (per joint {per_joint}; at 1e-4 s alone "
                  f"{e_small:.1e})")

    if failed:
        print("mujoco_chain_crosscheck: MISMATCH between the chain dynamics and MuJoCo:",
              file=sys.stderr)
        for f in failed:
            print("  " + f, file=sys.stderr)
    print(f"{passed} passed, {len(failed)} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
