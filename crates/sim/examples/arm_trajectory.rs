//! Simulates the T-ball arm alone (no ball) from a given state under a
//! prescribed joint-torque profile and prints the joint trajectory as JSON on stdout, for
//! cross-checking the dynamics against another simulator (`tests/mujoco_crosscheck.py`).
//!
//! ```text
//! cargo run -p motorskill-sim --example arm_trajectory -- \
//!     --q0 0.3,1.2,0.2,1.0,0.1,-0.3,0.05 --qd0 0,0,0,0,0,0,0 --duration 0.5 \
//!     --physics-dt 0.0025 --solver-iterations 4 --gravity 1 \
//!     --amp 1,1,0.5,0.5,0.01,0.01,0.01 --freq 2,3,4,5,6,7,8 --phase 0,0,0,0,0,0,0
//! ```
//!
//! Options (lists have 7 comma-separated numbers, one per joint, shoulder to wrist):
//! * `--q0`, `--qd0`: initial joint angles (rad) and velocities (rad/s); default: the
//!   demonstration's start pose, at rest;
//! * `--duration S`: simulated time (s), rounded to whole physics steps; default 0.5;
//! * `--physics-dt`, `--solver-iterations`, `--damping`: [`TballConfig`] fields (default:
//!   the sim's defaults);
//! * `--gravity 0|1`: whether the links feel gravity (default 1, as in the episodes; 0:
//!   weightless links);
//! * `--limits 0|1`: whether the URDF's position and velocity limits are enforced as in
//!   the episodes (hard stops and the speed clamp after each physics step; default 1);
//! * `--arm-dynamics native|rapier`: our chain dynamics (the default) or rapier's
//!   multibody throughout;
//! * torque of joint j at step k, held over the step: `offset_j + amp_j sin(2 pi freq_j t_k +
//!   phase_j)` (N m, Hz, rad) from `--offset`, `--amp`, `--freq`, `--phase` (default 0:
//!   free motion);
//! * `--every N`: print every N-th sample (default 1).
//!
//! Output: `{"joint_names", "physics_dt", "solver_iterations", "gravity", "damping",
//! "armature", "t", "q", "qd"}` with `gravity` the acceleration the links feel (m/s^2).

use std::fmt::Write as _;

use motorskill_sim::tball::{ARM7_URDF, ArmMotion, NUM_JOINTS, TballConfig, TballSim};

type Joints = [f64; NUM_JOINTS];

struct Args {
    config: TballConfig,
    q0: Option<Joints>,
    qd0: Joints,
    duration: f64,
    gravity: bool,
    limits: bool,
    amp: Joints,
    freq: Joints,
    phase: Joints,
    offset: Joints,
    every: usize,
}

fn parse_list(name: &str, text: &str) -> Result<Joints, String> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("--{name} {text}: {e}"))?;
    values
        .try_into()
        .map_err(|v: Vec<f64>| format!("--{name} needs {NUM_JOINTS} numbers, got {}", v.len()))
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        config: TballConfig::default(),
        q0: None,
        qd0: [0.0; NUM_JOINTS],
        duration: 0.5,
        gravity: true,
        limits: true,
        amp: [0.0; NUM_JOINTS],
        freq: [0.0; NUM_JOINTS],
        phase: [0.0; NUM_JOINTS],
        offset: [0.0; NUM_JOINTS],
        every: 1,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let name = flag
            .strip_prefix("--")
            .ok_or_else(|| format!("unexpected argument {flag}"))?
            .to_string();
        let value = it.next().ok_or_else(|| format!("--{name} needs a value"))?;
        let number = || {
            value
                .parse::<f64>()
                .map_err(|e| format!("--{name} {value}: {e}"))
        };
        match name.as_str() {
            "q0" => args.q0 = Some(parse_list(&name, &value)?),
            "qd0" => args.qd0 = parse_list(&name, &value)?,
            "amp" => args.amp = parse_list(&name, &value)?,
            "freq" => args.freq = parse_list(&name, &value)?,
            "phase" => args.phase = parse_list(&name, &value)?,
            "offset" => args.offset = parse_list(&name, &value)?,
            "duration" => args.duration = number()?,
            "physics-dt" => args.config.physics_dt = number()?,
            "damping" => args.config.joint_damping = number()?,
            "solver-iterations" => {
                args.config.solver_iterations = value
                    .parse()
                    .map_err(|e| format!("--{name} {value}: {e}"))?
            }
            "arm-dynamics" => {
                args.config.arm_dynamics = match value.as_str() {
                    "native" => motorskill_sim::tball::ArmDynamicsKind::Native,
                    "rapier" => motorskill_sim::tball::ArmDynamicsKind::Rapier,
                    _ => return Err(format!("--{name} {value}: native or rapier")),
                }
            }
            "gravity" => args.gravity = number()? != 0.0,
            "limits" => args.limits = number()? != 0.0,
            "every" => {
                args.every = value
                    .parse::<usize>()
                    .map_err(|e| format!("--{name} {value}: {e}"))?
                    .max(1)
            }
            _ => return Err(format!("unknown option --{name}")),
        }
    }
    // The policy step only has to be a multiple of the physics step here.
    let substeps = (0.01 / args.config.physics_dt).round().max(1.0);
    args.config.policy_dt = substeps * args.config.physics_dt;
    if !(args.duration.is_finite() && args.duration > 0.0 && args.duration <= 10.0) {
        return Err(format!("--duration {} must be in (0, 10] s", args.duration));
    }
    Ok(args)
}

fn push_row(out: &mut String, row: &Joints) {
    out.push('[');
    for (j, v) in row.iter().enumerate() {
        if j > 0 {
            out.push(',');
        }
        let _ = write!(out, "{v}");
    }
    out.push(']');
}

fn push_rows<'a>(out: &mut String, rows: impl Iterator<Item = &'a Joints>) {
    out.push('[');
    for (k, row) in rows.enumerate() {
        if k > 0 {
            out.push(',');
        }
        push_row(out, row);
    }
    out.push(']');
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("arm_trajectory: {e}");
            std::process::exit(2);
        }
    };
    let sim = match TballSim::from_urdf_str(ARM7_URDF, args.config.clone()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("arm_trajectory: {e}");
            std::process::exit(2);
        }
    };
    let cfg = sim.config();
    let motion = ArmMotion {
        q0: args.q0.unwrap_or(sim.initial_configuration()),
        qd0: args.qd0,
        steps: (args.duration / cfg.physics_dt).round() as usize,
        gravity: args.gravity,
        joint_limits: args.limits,
    };
    let torque = |_k: usize, t: f64, _q: &Joints, _qd: &Joints| -> Joints {
        std::array::from_fn(|j| {
            args.offset[j]
                + args.amp[j]
                    * (2.0 * std::f64::consts::PI * args.freq[j] * t + args.phase[j]).sin()
        })
    };
    let traj = match sim.arm_motion(&motion, torque) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("arm_trajectory: {e}");
            std::process::exit(1);
        }
    };
    let (damping, armature) = sim.joint_damping_and_armature();
    let keep = |k: &usize| k.is_multiple_of(args.every) || *k + 1 == traj.times.len();
    let mut out = String::new();
    out.push_str("{\"joint_names\":[");
    for (j, name) in sim.joint_names().iter().enumerate() {
        if j > 0 {
            out.push(',');
        }
        let _ = write!(out, "\"{name}\"");
    }
    let _ = write!(
        out,
        "],\"physics_dt\":{},\"solver_iterations\":{},\"gravity\":{},\"damping\":",
        cfg.physics_dt,
        cfg.solver_iterations,
        if args.gravity { cfg.gravity } else { 0.0 }
    );
    push_row(&mut out, &damping);
    out.push_str(",\"armature\":");
    push_row(&mut out, &armature);
    out.push_str(",\"t\":[");
    for (n, k) in (0..traj.times.len()).filter(keep).enumerate() {
        if n > 0 {
            out.push(',');
        }
        let _ = write!(out, "{}", traj.times[k]);
    }
    out.push_str("],\"q\":");
    push_rows(&mut out, (0..traj.q.len()).filter(keep).map(|k| &traj.q[k]));
    out.push_str(",\"qd\":");
    push_rows(
        &mut out,
        (0..traj.qd.len()).filter(keep).map(|k| &traj.qd[k]),
    );
    out.push('}');
    println!("{out}");
}
