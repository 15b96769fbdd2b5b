//! The skill of a task file, built and checked ([`Skill::load`]), learned seed by seed
//! ([`Skill::learn_seed`]) and reported ([`Skill::summary`], [`trajectory_csv`]).

use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use motorskill_estimators::learn::{
    IterationInfo, LearnConfig, Method, MethodKind, MethodParams, Observer, Problem, Space, learn,
};
use motorskill_sim::chain::{
    Chain, ChainSim, ChainSimConfig, HitSpec, Motion, ToolGeometry, Unused,
};
use motorskill_sim::skill_task::{Objective, SkillOutcome, SkillPolicy, SkillTask};
use nalgebra::Vector3;
use serde_json::{Value, json};

use super::task::{Geometry, ObjectiveSpec, TaskFile, TaskFileError};
use crate::observers::{InterruptObserver, ProgressObserver};
use crate::tball_methods::{MethodFlags, build, resolve};

/// Most controlled joints of a chain (the mass matrix costs N³ per physics step).
pub const MAX_JOINTS: usize = 100;
/// Most policy steps of a motion.
pub const MAX_STEPS: usize = 100_000;
/// Most physics steps per policy step.
pub const MAX_SUBSTEPS: usize = 1000;

/// Largest `policy.json` read by `--replay` (bytes).
pub const MAX_POLICY_BYTES: u64 = 64 << 20;

/// σ0 of the methods that explore in parameter space when the task file gives none, in
/// the scaled coordinates of [`Skill::make_method`] (rad/s² RMS of the accelerations a
/// unit perturbation causes; goals 0.1 rad per unit). The T-ball's 2 wanders on a reach:
/// over 5 seeds × 500 rollouts of pibb on tasks/panda_reach.toml and tasks/ur5_reach.toml
/// the median final errors were 6.0 and 12.4 mm at σ0 = 2, 4.4 and 4.9 mm at 1, 2.5 and
/// 1.3 mm at 0.5, 1.7 and 1.9 mm at 0.25 (2026-12-24, `crates/experiments/tests/skill_tasks.rs`).
pub const DEFAULT_PARAMETER_SIGMA: f64 = 0.5;

/// Restitution of the ball–tool contact of a `hit` (the T-ball's ball and bat, docs/definition.md §5).
pub const HIT_RESTITUTION: f64 = 0.55;
/// Friction of the ball–tool contact of a `hit` (the mean of the T-ball's ball 0.5 and bat 0.4).
pub const HIT_FRICTION: f64 = 0.45;

/// The arm's collision shapes but one that is the declared tool shape itself (the same
/// geometry at the same place on the tool's body, as when a task declares the URDF's bat):
/// two coincident colliders would strike the ball twice.
fn without_tool_shape(
    shapes: &[motorskill_sim::chain::LinkShape],
    chain: &Chain,
    tool: ToolGeometry,
    pose: &nalgebra::Isometry3<f64>,
) -> Vec<motorskill_sim::chain::LinkShape> {
    use motorskill_sim::chain::LinkGeometry;
    let declared = chain.tool_offset * pose;
    let near = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs());
    shapes
        .iter()
        .filter(|s| {
            let same_geometry = match (&s.geometry, tool) {
                (
                    LinkGeometry::Cylinder { radius, length },
                    ToolGeometry::Cylinder {
                        radius: r,
                        length: l,
                    },
                ) => near(*radius, r) && near(*length, l),
                (LinkGeometry::Sphere(a), ToolGeometry::Sphere { radius }) => near(*a, radius),
                (LinkGeometry::Box(a), ToolGeometry::Box { size }) => {
                    a.iter().zip(size).all(|(a, b)| near(*a, b))
                }
                _ => false,
            };
            let same_place = (s.pose.translation.vector - declared.translation.vector).norm()
                < 1e-9
                && s.pose.rotation.angle_to(&declared.rotation) < 1e-9;
            !(s.body == chain.dof() && same_geometry && same_place)
        })
        .cloned()
        .collect()
}

/// What the command line overrides in the task file's `[learn]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// `--method`.
    pub method: Option<MethodKind>,
    /// `--rollouts`.
    pub rollouts: Option<u64>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--seeds`.
    pub seeds: Option<u64>,
}

/// A task file made ready to learn: the chain, the demonstration, the DMPs and the
/// method's settings.
#[derive(Debug)]
pub struct Skill {
    /// The task file.
    pub file: TaskFile,
    /// The URDF's text (attached to the log).
    pub urdf: String,
    /// The task of the learning loop.
    pub task: SkillTask,
    /// The method's settings (the task file's, over the T-ball table's defaults).
    pub method: MethodParams,
    /// Rollouts per seed.
    pub rollouts: u64,
    /// The seeds, in order.
    pub seeds: Vec<u64>,
    /// The URDF's collision shapes of the simulated links that the simulation does not use,
    /// each with the link and the reason (all of them in a task without contact).
    pub unused_shapes: Vec<Unused>,
}

/// One seed's learning run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SeedResult {
    /// The seed.
    pub seed: u64,
    /// The final θ.
    pub theta: Vec<f64>,
    /// Rollouts used.
    pub rollouts: u64,
    /// Updates made.
    pub iterations: u64,
    /// Whether a signal stopped it.
    pub stopped: bool,
    /// (rollouts, noise-free return) at every update.
    pub curve: Vec<(u64, f64)>,
    /// (rollouts, the first objective's noise-free value in its unit) at every update.
    pub objective_curve: Vec<(u64, f64)>,
}

fn io_error(file: &TaskFile, key: &str, path: &Path, e: impl std::fmt::Display) -> TaskFileError {
    file.error_at(key, format!("{}: {e}", path.display()))
}

impl Skill {
    /// Reads the task file and everything it names, and checks them against each other:
    /// the chain base → tool, the demonstration's joints, the objectives' times and
    /// targets, the method. Every problem is one line naming the file and the key or line.
    pub fn load(path: &Path, overrides: &Overrides) -> Result<Self, TaskFileError> {
        let file = TaskFile::load(path)?;
        let robot = &file.robot;
        // The URDF's own problems (not a regular file, too large, not UTF-8, nested
        // too deep for the parser's stack, too many elements) named through the task
        // file's key: the pre-scan `motorskill tball --urdf` uses.
        // A task file's URDF is a regular file (a FIFO named there would block the run).
        match std::fs::metadata(&robot.urdf) {
            Ok(m) if !m.is_file() => {
                return Err(io_error(
                    &file,
                    "robot.urdf",
                    &robot.urdf,
                    "not a regular file",
                ));
            }
            Err(e) => {
                return Err(io_error(
                    &file,
                    "robot.urdf",
                    &robot.urdf,
                    format!("cannot read: {e}"),
                ));
            }
            Ok(_) => {}
        }
        let urdf = motorskill_io::urdf_guard::read_urdf(&robot.urdf)
            .map_err(|e| file.error_at("robot.urdf", format!("{e:#}")))?;
        let chain =
            Chain::from_urdf_str(&urdf, robot.base.as_deref(), &robot.tool).map_err(|e| {
                let key = match &e {
                    motorskill_sim::chain::ChainError::UnknownLink { role: "base", .. } => {
                        "robot.base"
                    }
                    motorskill_sim::chain::ChainError::UnknownLink { .. }
                    | motorskill_sim::chain::ChainError::NotBelow { .. } => "robot.tool",
                    _ => "robot.urdf",
                };
                io_error(&file, key, &robot.urdf, e)
            })?;
        let names = chain.joint_names();
        let demo = file.demonstration(&names)?;
        let sim_cfg = &file.sim;
        let duration = match sim_cfg.duration {
            Some(d) if d + 1e-9 < demo.length() => {
                return Err(file.error_at(
                    "sim.duration",
                    format!(
                        "{d} s is shorter than the demonstration's {} s",
                        demo.length()
                    ),
                ));
            }
            d => d,
        };
        // Bounds before anything is sized by them.
        let length = duration.unwrap_or(demo.length());
        let rows = (length / sim_cfg.policy_dt).round() + 1.0;
        if rows > MAX_STEPS as f64 {
            return Err(file.error_at(
                "sim.policy_dt",
                format!(
                    "{length} s at {} s per step is {rows} steps, above the limit of {MAX_STEPS}",
                    sim_cfg.policy_dt
                ),
            ));
        }
        if sim_cfg.substeps() > MAX_SUBSTEPS {
            return Err(file.error_at(
                "sim.physics_dt",
                format!(
                    "{} physics steps per policy step, above the limit of {MAX_SUBSTEPS}",
                    sim_cfg.substeps()
                ),
            ));
        }
        if chain.dof() > MAX_JOINTS {
            return Err(io_error(
                &file,
                "robot.tool",
                &robot.urdf,
                format!(
                    "{} controlled joints between the base and the tool, above the limit of {MAX_JOINTS}",
                    chain.dof()
                ),
            ));
        }
        let resampled = demo.resample(sim_cfg.policy_dt, duration);
        let steps = resampled.q.len();
        let end_time = (steps - 1) as f64 * sim_cfg.policy_dt;
        for (j, joint) in chain.joints.iter().enumerate() {
            let q0 = resampled.q[0][j];
            if q0 < joint.lower || q0 > joint.upper {
                return Err(file.error_at(
                    "demo",
                    format!(
                        "the demonstration starts joint `{}` at {q0}, outside its URDF limits [{}, {}]",
                        joint.name, joint.lower, joint.upper
                    ),
                ));
            }
        }
        let tool_point = Vector3::from(robot.tool_point);
        // The arm's collision shapes take part where the task has contact (a hit).
        let has_contact = file
            .objectives
            .iter()
            .any(|o| matches!(o, ObjectiveSpec::Hit { .. }));
        let urdf_dir = robot.urdf.parent().unwrap_or(Path::new("."));
        let (link_shapes, unused_shapes) = if has_contact {
            chain.collision_shapes(&urdf, urdf_dir)
        } else {
            let (shapes, mut unused) = chain.collision_shapes(&urdf, urdf_dir);
            unused.extend(shapes.into_iter().map(|s| Unused {
                link: s.link,
                shape: s.source,
                reason: "the task has no contact".into(),
            }));
            (Vec::new(), unused)
        };
        let (origin, bound) = chain.reach_bound(&tool_point);
        let mut objectives = Vec::new();
        for (i, o) in file.objectives.iter().enumerate() {
            let key = format!("objective[{i}]");
            let step_of = |at: Option<f64>| -> Result<usize, TaskFileError> {
                match at {
                    None => Ok(steps - 1),
                    Some(t) if t <= end_time + 1e-9 => {
                        Ok(((t / sim_cfg.policy_dt).round() as usize).min(steps - 1))
                    }
                    Some(t) => Err(file.error_at(
                        &format!("{key}.at"),
                        format!("{t} s is after the motion's end at {end_time} s"),
                    )),
                }
            };
            let check_target = |target: &[f64; 3]| -> Result<Vector3<f64>, TaskFileError> {
                let t = Vector3::from(*target);
                let d = (t - origin).norm();
                if d > bound {
                    return Err(file.error_at(
                        &format!("{key}.target"),
                        format!("out of reach: {d:.3} m from the first joint, the chain reaches at most {bound:.3} m"),
                    ));
                }
                Ok(t)
            };
            objectives.push(match o {
                ObjectiveSpec::Reach {
                    target,
                    at,
                    tolerance,
                    weight,
                } => Objective::Reach {
                    target: check_target(target)?,
                    step: step_of(*at)?,
                    tolerance: *tolerance,
                    weight: *weight,
                },
                ObjectiveSpec::Via {
                    target,
                    at,
                    tolerance,
                    weight,
                } => Objective::Via {
                    target: check_target(target)?,
                    step: step_of(Some(*at))?,
                    tolerance: *tolerance,
                    weight: *weight,
                },
                ObjectiveSpec::Acceleration { weight } => {
                    Objective::Acceleration { weight: *weight }
                }
                ObjectiveSpec::Effort { weight } => Objective::Effort { weight: *weight },
                ObjectiveSpec::Jerk { weight } => Objective::Jerk { weight: *weight },
                ObjectiveSpec::Hit {
                    ball,
                    ball_radius,
                    ball_mass,
                    direction,
                    target,
                    weight,
                } => {
                    if objectives.iter().any(|o: &Objective| o.kind() == "hit") {
                        return Err(file.error_at(
                            &format!("{key}.kind"),
                            "a task has one ball: at most one `hit`",
                        ));
                    }
                    let Some(shape) = &file.robot.tool_shape else {
                        return Err(file
                            .error_at("robot.tool_shape", "`hit` needs the tool's contact shape"));
                    };
                    check_target(ball).map_err(|_| {
                        file.error_at(&format!("{key}.ball"), "out of reach of the chain's tool")
                    })?;
                    let geometry = match shape.geometry {
                        Geometry::Cylinder { radius, length } => {
                            ToolGeometry::Cylinder { radius, length }
                        }
                        Geometry::Box { size } => ToolGeometry::Box { size },
                        Geometry::Sphere { radius } => ToolGeometry::Sphere { radius },
                    };
                    let [x, y, z] = shape.origin;
                    let [r, p, w] = shape.rpy;
                    let pose = nalgebra::Isometry3::from_parts(
                        nalgebra::Translation3::new(x, y, z),
                        nalgebra::UnitQuaternion::from_euler_angles(r, p, w),
                    );
                    Objective::Hit {
                        spec: HitSpec {
                            ball: Vector3::from(*ball),
                            radius: *ball_radius,
                            mass: *ball_mass,
                            restitution: HIT_RESTITUTION,
                            friction: HIT_FRICTION,
                            ground_z: 0.0,
                            links: without_tool_shape(&link_shapes, &chain, geometry, &pose),
                            direction: Vector3::from(*direction),
                            target: target.map(Vector3::from),
                            geometry,
                            pose,
                        },
                        weight: *weight,
                    }
                }
            });
        }
        let config = ChainSimConfig {
            policy_dt: sim_cfg.policy_dt,
            substeps: sim_cfg.substeps(),
            gravity: sim_cfg.gravity,
            omega: sim_cfg.omega,
            zeta: sim_cfg.zeta,
            damping: sim_cfg.damping,
        };
        let sim = ChainSim::new(chain, config).map_err(|e| file.error_at("sim", e.to_string()))?;
        let motion = Motion {
            q: resampled.q,
            qd: resampled.qd,
            qdd: resampled.qdd,
        };
        let learn_goals = file.learn_goals();
        let task = SkillTask::new(
            sim,
            &motion,
            tool_point,
            objectives,
            file.learn.basis,
            learn_goals,
        )
        .map_err(|e| file.error_at("demo", e.to_string()))?;
        let kind = overrides.method.unwrap_or(file.learn.method);
        let sigma = file.learn.sigma.or_else(|| {
            (kind.info().space == Space::Parameters).then_some(DEFAULT_PARAMETER_SIGMA)
        });
        let method = resolve(&MethodFlags {
            method: Some(kind),
            sigma,
            ..MethodFlags::default()
        })
        .map_err(|e| file.error_at("learn.method", format!("{e:#}")))?;
        if learn_goals && method.info().space != Space::Parameters {
            return Err(file.error_at(
                "learn.goals",
                format!(
                    "{kind} explores the actions, which do not inform the goals: set `goals = false` or take a method that explores the parameters (pibb, cmaes, ...)"
                ),
            ));
        }
        let flag =
            |name: &str, message: String| TaskFileError::new(&file.path, None, Some(name), message);
        let rollouts = overrides.rollouts.unwrap_or(file.learn.rollouts);
        if let Some(r) = overrides.rollouts
            && !(1..=super::task::MAX_ROLLOUTS).contains(&r)
        {
            return Err(flag(
                "--rollouts",
                format!("{r}: must be in 1..={}", super::task::MAX_ROLLOUTS),
            ));
        }
        let seeds = overrides.seeds.unwrap_or(file.learn.seeds);
        if let Some(n) = overrides.seeds
            && !(1..=super::task::MAX_SEEDS).contains(&n)
        {
            return Err(flag(
                "--seeds",
                format!("{n}: must be in 1..={}", super::task::MAX_SEEDS),
            ));
        }
        let first = overrides.seed.unwrap_or(file.learn.seed);
        if first.checked_add(seeds).is_none() {
            let message = format!("{first} + {seeds} seeds passes the largest seed");
            return Err(match overrides.seed {
                Some(_) => flag("--seed", message),
                None => file.error_at("learn.seed", message),
            });
        }
        let skill = Self {
            urdf,
            task,
            method,
            rollouts,
            seeds: (first..first + seeds).collect(),
            unused_shapes,
            file,
        };
        skill
            .make_method()?
            .check(&Problem {
                num_params: motorskill_estimators::learn::Task::num_params(&skill.task),
                num_steps: motorskill_estimators::learn::Task::num_steps(&skill.task),
                blocks: Some(&skill.blocks()),
            })
            .map_err(|e| skill.file.error_at("learn.method", e.to_string()))?;
        if let Some(batch) = skill.method.batch
            && rollouts < batch as u64
        {
            return Err(skill.file.error_at(
                "learn.rollouts",
                format!("{rollouts} rollouts do not cover one update of {batch}"),
            ));
        }
        Ok(skill)
    }

    fn blocks(&self) -> Vec<usize> {
        let n = self.task.sim().chain().dof();
        if self.task.learns_goals() {
            vec![motorskill_estimators::learn::Task::num_params(&self.task)]
        } else {
            vec![self.task.basis(); n]
        }
    }

    /// A fresh method of the settings (the parameter-space methods in scaled
    /// coordinates: weights by their RMS effect on the accelerations, goals by 0.1 rad).
    pub fn make_method(&self) -> Result<Box<dyn Method>, TaskFileError> {
        let scales = self.task.param_scales(&self.task.weight_scales());
        build(&self.method, &self.blocks(), &scales)
            .map_err(|e| self.file.error_at("learn.method", format!("{e:#}")))
    }

    /// Learns from the imitation with `seed`, observers attached (the log's), stopping
    /// at a signal.
    pub fn learn_seed(
        &self,
        seed: u64,
        extra: &mut [&mut dyn Observer],
        interrupt: &Arc<AtomicBool>,
    ) -> anyhow::Result<SeedResult> {
        let mut method = self.make_method()?;
        let config = LearnConfig::default()
            .budget(self.rollouts as usize)
            .seed(seed);
        let mut progress = ProgressObserver::new(self.rollouts, &format!("skill seed {seed}"));
        let mut stop = InterruptObserver(Arc::clone(interrupt));
        let mut curve = Vec::new();
        let mut objective_curve = Vec::new();
        let mut record = |info: &IterationInfo<'_>| {
            curve.push((info.rollouts, info.noise_free_return));
            let first = info.extras.iter().find(|(n, _)| *n == "objective0");
            objective_curve.push((info.rollouts, first.map_or(f64::NAN, |e| e.1)));
            ControlFlow::Continue(())
        };
        let mut observers: Vec<&mut dyn Observer> = vec![&mut progress, &mut stop, &mut record];
        for o in extra.iter_mut() {
            observers.push(&mut **o);
        }
        let r = learn(&self.task, method.as_mut(), &config, &mut observers)?;
        drop(observers);
        progress.finish();
        Ok(SeedResult {
            seed,
            theta: r.theta,
            rollouts: r.rollouts,
            iterations: r.iterations,
            stopped: r.stopped,
            curve,
            objective_curve,
        })
    }

    /// The noise-free motion of θ, simulated and scored.
    pub fn outcome(&self, theta: &[f64]) -> anyhow::Result<SkillOutcome> {
        Ok(self.task.swing(theta)?)
    }

    /// The JSON of one outcome: every objective's value in its unit, the limits' ratios.
    pub fn outcome_json(&self, o: &SkillOutcome) -> Value {
        let objectives: Vec<Value> = self
            .task
            .objectives()
            .iter()
            .zip(&o.values)
            .map(|(obj, v)| json!({ "kind": obj.kind(), "weight": obj.weight(), obj.unit(): v }))
            .collect();
        let ball = o.ball.as_ref().map(|b| {
            json!({
                "hit": b.hit, "contact_time_s": b.contact_time, "distance_m": b.distance,
                "landing": b.landing, "miss_m": b.miss,
                "release_velocity": b.release.map(|(_, v)| v),
            })
        });
        json!({
            "objectives": objectives,
            "ball": ball,
            "return": o.ret,
            "speed_ratio": o.episode.speed_ratio,
            "effort_ratio": o.episode.effort_ratio,
            "effort_demand_ratio": o.episode.effort_demand,
            "speed_clamped_steps": o.episode.speed_clamps,
            "stopped_steps": o.episode.stop_steps,
            "diverged_at_s": o.episode.diverged_at,
        })
    }

    /// The summary of a run: the task, the imitation, each seed's final motion, and over
    /// the seeds the median of each objective's value.
    pub fn summary(
        &self,
        results: &[(SeedResult, SkillOutcome)],
        imitation: &SkillOutcome,
        elapsed: f64,
    ) -> Value {
        let chain = self.task.sim().chain();
        let seeds: Vec<Value> = results
            .iter()
            .map(|(r, o)| {
                json!({
                    "seed": r.seed, "rollouts": r.rollouts, "iterations": r.iterations,
                    "interrupted": r.stopped, "final": self.outcome_json(o),
                })
            })
            .collect();
        let medians: Vec<Value> = self
            .task
            .objectives()
            .iter()
            .enumerate()
            .map(|(i, obj)| {
                let mut v: Vec<f64> = results.iter().map(|(_, o)| o.values[i]).collect();
                v.sort_by(f64::total_cmp);
                json!({ "kind": obj.kind(), obj.unit(): motorskill_sim::results::quantile(&v, 0.5) })
            })
            .collect();
        json!({
            "command": "skill",
            "task": self.file.path.display().to_string(),
            "robot": {
                "urdf": self.file.robot.urdf.display().to_string(),
                "base": chain.base, "tool": chain.tool, "joints": chain.joint_names(),
                "unused": {
                    "links": chain.unused_links,
                    "collision_shapes": self.unused_shapes.iter().map(|u| json!({"link": u.link, "shape": u.shape, "reason": u.reason})).collect::<Vec<_>>(),
                },
            },
            "method": self.method.method.name(),
            "learn_goals": self.task.learns_goals(),
            "rollouts": self.rollouts,
            "imitation": self.outcome_json(imitation),
            "final": results.first().map(|(_, o)| self.outcome_json(o)),
            "median": medians,
            "seeds": seeds,
            "interrupted": results.iter().any(|(r, _)| r.stopped),
            "elapsed_s": elapsed,
        })
    }

    /// The policy of θ, for `policy.json`.
    pub fn policy(&self, theta: &[f64]) -> SkillPolicy {
        self.task.policy(theta)
    }

    /// θ of a `policy.json`, checked against the task.
    pub fn replay_theta(&self, path: &Path) -> Result<Vec<f64>, TaskFileError> {
        let text = super::task::read_text(path, MAX_POLICY_BYTES)?;
        let policy: SkillPolicy = serde_json::from_str(&text)
            .map_err(|e| TaskFileError::new(path, Some(e.line()), None, e.to_string()))?;
        self.task.theta_of(&policy).map_err(|e| {
            TaskFileError::new(path, None, None, format!("not a policy of this task: {e}"))
        })
    }
}

/// `trajectory.csv` of an outcome: `t` then the controlled joints' URDF names, one row per
/// policy step of the simulated (noise-free) motion.
pub fn trajectory_csv(names: &[String], o: &SkillOutcome, dt: f64) -> String {
    let mut s = String::from("t");
    for n in names {
        s.push(',');
        s.push_str(n);
    }
    s.push('\n');
    for (k, q) in o.episode.q.iter().enumerate() {
        let _ = write!(s, "{}", k as f64 * dt);
        for v in q {
            let _ = write!(s, ",{v}");
        }
        s.push('\n');
    }
    s
}

/// The files `--out DIR` holds.
pub fn out_files(dir: &Path) -> [PathBuf; 3] {
    [
        dir.join("trajectory.csv"),
        dir.join("policy.json"),
        dir.join("summary.json"),
    ]
}
