//! `motorskill tball`: the robot experiment of Section 5.2 in simulation.
//! Imitation of a demonstrated swing, then any learning method (`--method`;
//! by default PI^BB, the paper's eNAC with a block-diagonal Fisher matrix
//! with `--method enac`) until the ball flies far.
//! The experiment's pieces are in [`motorskill_experiments::tball`].

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
pub use motorskill_estimators::learn::StepKind;
use motorskill_estimators::learn::{LearnConfig, Method, MethodKind, MethodParams, Problem, Task};
use motorskill_primitives::rollout::NoiseSharing;
use motorskill_sim::tball::{ARM7_URDF, ArmDynamicsKind, TballConfig, TballSim};
use motorskill_sim::tball_task::{JointScales, TballNoise, TballTask};

use motorskill_experiments::observers::interrupt_flag;
use motorskill_experiments::settings::{MethodParser, step_parser};
use motorskill_experiments::shard::Shard;
use motorskill_experiments::tball::{
    Imitation, SeedReport, SeedRun, install_curves, run_seed, seed_curves, summary_line,
    summary_of, write_swing_scenes,
};
use motorskill_experiments::tball_file::TballDefinition;
use motorskill_experiments::tball_methods::{MethodFlags, build, dof_weight_scales, resolve};
use motorskill_experiments::tball_shard::{seeds_of, write_shard};
use motorskill_io::limits::{
    MAX_BATCH, MAX_SIGMA, MAX_SIZE, MIN_POSITIVE, check_batch_memory, check_count, check_range,
    check_threads,
};
use motorskill_io::output::check_writable;
use motorskill_io::signals::Interrupted;
use motorskill_io::util::init_threads;
use motorskill_log::RunLog;

/// Arguments of `motorskill tball`.
#[derive(Debug, Clone, Args, serde::Serialize)]
pub struct TballArgs {
    /// The T-ball as a task file (docs/skill.md): the arm's URDF and bat link, the
    /// ball on its tee, Eq. 53's weights, the demonstration and the learning run's
    /// defaults; motorskill tball takes a `hit` along +x and an `acceleration` cost
    /// [default: the bundled tasks/tball.toml, the paper's T-ball].
    #[arg(long, value_name = "FILE.toml")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub task: Option<PathBuf>,
    /// Learning rollouts (trials) after imitation [default: the task file's
    /// `learn.rollouts`, 300 in tasks/tball.toml].
    #[arg(long, allow_negative_numbers = true)]
    pub rollouts: Option<usize>,
    /// Learning method, one of the catalog's (listed with `--help`; those
    /// that explore in parameter space perturb the DMP weights in per-DOF
    /// scaled coordinates, see `motorskill_experiments::tball_methods`)
    /// [default: pibb, which beats the paper's enac here: BENCHMARKS.md §2].
    #[arg(long, value_parser = MethodParser, value_name = "METHOD")]
    pub method: Option<MethodKind>,
    /// Rollouts per update (eNAC at least 11: one block of 10 weights + J0;
    /// the population or samples per update of the parameter-space methods)
    /// [default: 15 for the action-space methods; fd K + 1; the others their
    /// own].
    #[arg(long, allow_negative_numbers = true)]
    pub batch: Option<usize>,
    /// Exploration: σ on the joint accelerations (rad/s², one shared draw
    /// for all joints) for the action-space methods; the initial σ0 of the
    /// weight perturbations, in rad/s² RMS of the accelerations they cause,
    /// for the parameter-space methods; the perturbation size δ (same units)
    /// for fd [default: the T-ball table, motorskill_sim::tuned::TBALL: 10
    /// for the action-space methods; fd 20; pibb 2; the others 5].
    #[arg(long, allow_negative_numbers = true)]
    pub sigma: Option<f64>,
    /// Update rule: kl (½ΔθᵀFΔθ = ε, Eq. 35; enac, enac-tv) or fixed
    /// (θ ← θ + αw, Table 5; fd, reinforce, gpomdp, pgpe too) [default: kl
    /// for enac and enac-tv, fixed for the others that take one].
    #[arg(long, value_parser = step_parser())]
    pub step: Option<StepKind>,
    /// enac, enac-tv: how the step shrinks with the estimate's noise: snr
    /// (each DOF's step times (1 − 1/z)₊, z its regression's F statistic) or
    /// none (the plain step of Eq. 35) [default: snr for enac with its KL
    /// step, else none].
    #[arg(long, value_enum)]
    pub step_shrink: Option<StepShrink>,
    /// Action-space methods: exploration noise across the joints: shared
    /// (one draw for all, the paper's) or independent (one per joint)
    /// [default: shared].
    #[arg(long, value_enum)]
    pub noise: Option<NoiseArg>,
    /// Action-space methods: per-joint scales of σ: equal, or demo (each
    /// joint's RMS demonstrated acceleration over the joints' quadratic
    /// mean) [default: equal].
    #[arg(long, value_enum)]
    pub joint_scales: Option<ScalesArg>,
    /// enac, enac-tv: double the batch after an update whose median
    /// statistic z over the DOFs is below this (0 = never) [default: 0].
    #[arg(long, allow_negative_numbers = true)]
    pub grow_below: Option<f64>,
    /// enac with --grow-below: largest batch [default: 60].
    #[arg(long, allow_negative_numbers = true)]
    pub batch_max: Option<usize>,
    /// KL bound ε (kl) or learning rate α (fixed) of each step [default per
    /// method: enac, enac-tv ε = 0.5; reinforce, gpomdp α = 3e-3; fd α =
    /// 0.1; pgpe α = 1; --step fixed on enac needs it].
    #[arg(long, allow_negative_numbers = true)]
    pub step_size: Option<f64>,
    /// Seed of every random stream (the first seed with --seeds) [default: the
    /// task file's `learn.seed`, 0 in tasks/tball.toml].
    #[arg(long, allow_negative_numbers = true)]
    pub seed: Option<u64>,
    /// Learn from this many seeds (seed, seed+1, ...) and report the median
    /// distance curve [default: the task file's `learn.seeds`, 1 in tasks/tball.toml].
    #[arg(long, allow_negative_numbers = true)]
    pub seeds: Option<usize>,
    /// Write the noise-free distance and return against rollouts (median
    /// and inter-quartile range over the seeds) as tball_curve.{svg,png}
    /// (distance), tball_return.{svg,png} (return) and tball_curve.csv (both)
    /// into DIR.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads, 0 = all cores (results do not depend on it).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub threads: usize,
    /// The arm's URDF, overriding the task file's `robot.urdf` (default: the
    /// bundled robots/arm7.urdf).
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// Physics time step in seconds (at most 1/240).
    #[arg(long, allow_negative_numbers = true)]
    pub physics_dt: Option<f64>,
    /// Substeps per physics step, of rapier's solver and of our arm dynamics
    /// alike (accuracy against speed) [default: 4].
    #[arg(long, allow_negative_numbers = true)]
    pub solver_iterations: Option<usize>,
    /// What moves the arm outside the 0.3 m contact window around the ball:
    /// our f64 chain dynamics (about four times faster) or rapier's multibody
    /// throughout [default: native].
    #[arg(long, value_enum)]
    pub arm_dynamics: Option<ArmDynamicsArg>,
    /// Write an MCAP log: learning channels, and the imitated and the final swing (of the first seed) as a Foxglove 3-D scene.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Print one JSON summary object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Run only shard K of N of the seeds (K from 0; the seeds dealt
    /// round-robin) and write its results for `motorskill merge` into --out
    /// instead of the curves.
    #[arg(long, value_name = "K/N")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
}

/// `--step-shrink`: how the step shrinks with the estimate's noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StepShrink {
    /// The plain step (every KL step moves by ε).
    None,
    /// Each DOF's step times (1 − 1/z)₊ (James–Stein).
    Snr,
}

/// `--noise`: how the joints share their exploration draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseArg {
    /// One draw per step for all joints (the paper's).
    Shared,
    /// One draw per step and joint.
    Independent,
}

/// `--arm-dynamics`: what moves the arm away from the ball and the joint limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ArmDynamicsArg {
    /// Our dynamics of the chain; rapier's multibody near the ball or a joint limit.
    Native,
    /// rapier's multibody throughout.
    Rapier,
}

/// `--joint-scales`: how σ is spread over the joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScalesArg {
    /// The same σ for every joint.
    Equal,
    /// σ in proportion to each joint's demonstrated acceleration.
    Demo,
}

impl TballArgs {
    /// `--rollouts` (after [`resolve_task`], the task file's where not given).
    pub fn rollouts(&self) -> usize {
        self.rollouts.unwrap_or(300)
    }

    /// `--seed` (after [`resolve_task`], the task file's where not given).
    pub fn seed(&self) -> u64 {
        self.seed.unwrap_or(0)
    }

    /// `--seeds` (after [`resolve_task`], the task file's where not given).
    pub fn seeds(&self) -> usize {
        self.seeds.unwrap_or(1)
    }
}

/// The task file's T-ball and the arguments with its `[learn]` where the command line
/// gives none.
pub fn resolve_task(args: &TballArgs) -> Result<(TballArgs, TballDefinition)> {
    let def = TballDefinition::load(args.task.as_deref())?;
    let mut args = args.clone();
    let l = &def.learn;
    args.method = args.method.or(Some(l.method));
    let count = |v: u64, name: &str| {
        usize::try_from(v).with_context(|| format!("invalid {name} {v} in the task file"))
    };
    if args.rollouts.is_none() {
        args.rollouts = Some(count(l.rollouts, "learn.rollouts")?);
    }
    args.seed = args.seed.or(Some(l.seed));
    if args.seeds.is_none() {
        args.seeds = Some(count(l.seeds, "learn.seeds")?);
    }
    Ok((args, def))
}

/// Builds the simulator from the arguments and the task file.
pub fn build_sim(args: &TballArgs, def: &TballDefinition) -> Result<TballSim> {
    build_sim_from(args, def, None)
}

fn build_sim_from(
    args: &TballArgs,
    def: &TballDefinition,
    initial: Option<[f64; motorskill_sim::tball::NUM_JOINTS]>,
) -> Result<TballSim> {
    let mut config = def.configure(TballConfig::default());
    if initial.is_some() {
        config.initial_configuration = initial;
    }
    if let Some(dt) = args.physics_dt {
        config.physics_dt = dt;
    }
    if let Some(n) = args.solver_iterations {
        config.solver_iterations = n;
    }
    if let Some(kind) = args.arm_dynamics {
        config.arm_dynamics = match kind {
            ArmDynamicsArg::Native => ArmDynamicsKind::Native,
            ArmDynamicsArg::Rapier => ArmDynamicsKind::Rapier,
        };
    }
    let sim = match args.urdf.as_ref().or(def.urdf.as_ref()) {
        // Read once (a pipe or FIFO can be read only once), size, nesting
        // and counts checked before the XML parser sees it.
        Some(path) => {
            let text = crate::urdf_guard::read_urdf(path)?;
            TballSim::from_urdf_str(&text, config)
                .with_context(|| format!("URDF {}", path.display()))?
                .with_urdf_path(path)
        }
        None => TballSim::from_urdf_str(ARM7_URDF, config)?,
    };
    Ok(sim)
}

/// Runs `motorskill tball`. An `--out` folder this run creates is removed
/// again if the run fails (it is kept, with what was learned, after a
/// signal).
pub fn run(args: &TballArgs) -> Result<()> {
    // Set once this run has made the --out folder and holds its lock: only then is the
    // folder this run's to take back (not one another run made, nor a symlink).
    let mut created = None;
    let result = run_tball(args, &mut created);
    if let (Err(e), Some(dir)) = (&result, created)
        && !e.chain().any(|c| c.is::<Interrupted>())
    {
        let _ = std::fs::remove_dir_all(dir);
    }
    result
}

/// Most T-ball rollouts per seed (about 3.5 h of physics per seed).
pub const MAX_TBALL_ROLLOUTS: u64 = 1_000_000;
/// Most seeds of one `tball` run.
pub const MAX_TBALL_SEEDS: u64 = 10_000;
/// Most updates kept over all seeds (each keeps its distance and summary
/// entries, about 100 bytes).
pub const MAX_TBALL_UPDATES: u64 = 10_000_000;

/// The limits of `tball`'s counts and numbers, checked before anything is
/// allocated.
fn check_counts(args: &TballArgs) -> Result<()> {
    if args.rollouts() == 0 {
        bail!("invalid --rollouts 0: at least one rollout is needed");
    }
    if args.seeds() == 0 {
        bail!("invalid --seeds 0: at least one seed is needed");
    }
    check_count("rollouts", args.rollouts() as u64, 1, MAX_TBALL_ROLLOUTS)?;
    if let Some(b) = args.batch {
        check_count("batch", b as u64, 1, MAX_BATCH)?;
    }
    if let Some(b) = args.batch_max {
        check_count("batch-max", b as u64, 1, MAX_BATCH)?;
    }
    check_count("seeds", args.seeds() as u64, 1, MAX_TBALL_SEEDS)?;
    check_threads(args.threads)?;
    if let Some(sigma) = args.sigma {
        check_range("sigma", sigma, MIN_POSITIVE, MAX_SIGMA)?;
    }
    if let Some(a) = args.step_size {
        check_range("step-size", a, MIN_POSITIVE, MAX_SIZE)?;
    }
    if let Some(g) = args.grow_below {
        check_range("grow-below", g, 0.0, MAX_SIZE)?;
    }
    if args.seed().checked_add(args.seeds() as u64).is_none() {
        bail!(
            "invalid option seed: {} + {} seeds passes the largest seed {}",
            args.seed(),
            args.seeds(),
            u64::MAX
        );
    }
    // Without --batch: the smallest default batch (PoWER's 2 new rollouts).
    let batch = args.batch.unwrap_or(2).max(1);
    let updates = (args.seeds() as u64) * (args.rollouts() as u64 / batch as u64 + 1);
    if updates > MAX_TBALL_UPDATES {
        bail!(
            "invalid options: {} seeds × {} rollouts make {updates} updates of {batch}, above the limit of {MAX_TBALL_UPDATES}",
            args.seeds(),
            args.rollouts(),
        );
    }
    Ok(())
}

/// The method's settings resolved from the flags (through the catalog).
fn resolve_method(args: &TballArgs) -> Result<MethodParams> {
    resolve(&MethodFlags {
        method: args.method,
        batch: args.batch,
        sigma: args.sigma,
        step: args.step,
        step_size: args.step_size,
        snr_step: args.step_shrink.map(|s| s == StepShrink::Snr),
        action_noise: if args.noise.is_some() {
            Some("noise")
        } else if args.joint_scales.is_some() {
            Some("joint-scales")
        } else {
            None
        },
        grow_below: args.grow_below,
        batch_max: args.batch_max,
    })
}

/// The T-ball task of the flags: the simulation, and how the exploration
/// noise is shared over and scaled between the joints.
fn build_task(args: &TballArgs, def: &TballDefinition) -> Result<TballTask> {
    let mut sim = build_sim(args, def)?;
    let demo = def.demonstration(&sim)?;
    // Episodes start at rest where the demonstration starts.
    if demo.q[0] != sim.initial_configuration() {
        sim = build_sim_from(args, def, Some(demo.q[0]))?;
    }
    let (c1, c2) = def.weights;
    Ok(TballTask::from_demonstration(sim, demo)?
        .with_weights(c1, c2)
        .with_noise(TballNoise {
            sharing: match args.noise.unwrap_or(NoiseArg::Shared) {
                NoiseArg::Shared => NoiseSharing::Shared,
                NoiseArg::Independent => NoiseSharing::Independent,
            },
            scales: match args.joint_scales.unwrap_or(ScalesArg::Equal) {
                ScalesArg::Equal => JointScales::Equal,
                ScalesArg::Demo => JointScales::Demo,
            },
        }))
}

/// Checks the method against the task before any output: the memory of
/// its largest batch, its options, and a budget that covers one update.
fn check_method(
    args: &TballArgs,
    resolved: &MethodParams,
    task: &TballTask,
    blocks: &[usize],
    method: &dyn Method,
) -> Result<()> {
    // One batch of the largest M at a time (its rollouts run in parallel).
    check_batch_memory(
        "batch",
        resolved
            .batch
            .unwrap_or(task.num_params() + 1)
            .max(resolved.options.batch_growth.map_or(0, |g| g.max)) as u64,
        1,
        task.num_steps(),
        task.num_params(),
    )?;
    method.check(&Problem {
        num_params: task.num_params(),
        num_steps: task.num_steps(),
        blocks: Some(blocks),
    })?;
    if let Some(batch) = resolved.batch
        && args.rollouts() < batch
    {
        bail!(
            "invalid option rollouts (budget): {} rollouts do not cover one update of {batch}",
            args.rollouts(),
        );
    }
    Ok(())
}

/// The log's configuration record: the flags and what they resolved to.
fn settings_json(args: &TballArgs, resolved: &MethodParams, task: &TballTask) -> serde_json::Value {
    let config = task.sim().config();
    serde_json::json!({
        "command": "tball",
        "args": args,
        "settings": {
            "rollouts": args.rollouts(), "seed": args.seed(), "seeds": args.seeds(),
            "method": resolved.to_json(),
            "noise": args.noise.unwrap_or(NoiseArg::Shared), "joint_scales": args.joint_scales.unwrap_or(ScalesArg::Equal),
            "joint_sigma_scales": task.joint_scales(),
            "urdf": args.urdf.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "bundled robots/arm7.urdf".into()),
            "physics_dt": config.physics_dt,
            "solver_iterations": config.solver_iterations,
            "arm_dynamics": config.arm_dynamics,
            "contact_window": config.contact_window,
            "policy_dt": config.policy_dt,
        }
    })
}

/// Learns from `--seed` on, one seed after another, until every seed ran
/// or a signal stopped one (the last run then holds its partial updates).
fn run_seeds(
    args: &TballArgs,
    offsets: &[usize],
    task: &TballTask,
    make_method: &dyn Fn() -> Result<Box<dyn Method>>,
    mut log: Option<&mut RunLog>,
    interrupt: &Arc<AtomicBool>,
) -> Result<Vec<SeedRun>> {
    let base = LearnConfig::default()
        .budget(args.rollouts())
        .seed(args.seed());
    let mut runs = Vec::new();
    for &i in offsets {
        let seed = args.seed() + i as u64;
        let mut method = make_method()?;
        // Each seed's records after the previous seed's: the log stays in
        // time order.
        if let Some(l) = log.as_deref_mut() {
            l.continue_learning_clock();
        }
        let run_name = if args.seeds() == 1 {
            String::new()
        } else {
            format!("seed{seed}")
        };
        let r = run_seed(
            task,
            method.as_mut(),
            &base.seed(seed),
            SeedReport {
                // The per-update echo is progress: on a terminal only.
                quiet: args.json || !std::io::stderr().is_terminal(),
                run_name: &run_name,
            },
            log.as_deref_mut(),
            interrupt,
        )?;
        let stop = r.interrupted;
        runs.push(r);
        if stop {
            break;
        }
    }
    Ok(runs)
}

/// The summary on standard output: JSON, or one line. Through `stdio`: a
/// closed stdout ends quietly (141), a full one in one line.
fn print_summary(
    args: &TballArgs,
    summary: &serde_json::Value,
    imitation: &Imitation,
    method: MethodKind,
    seeds_run: usize,
    elapsed: f64,
) -> Result<()> {
    if args.json {
        motorskill_io::stdio::outln(&summary.to_string())?;
    } else {
        motorskill_io::stdio::outln(&summary_line(
            summary,
            imitation,
            method.name(),
            seeds_run,
            elapsed,
        ))?;
    }
    Ok(())
}

fn run_tball(args: &TballArgs, created: &mut Option<PathBuf>) -> Result<()> {
    let (resolved_args, def) = resolve_task(args)?;
    let args = &resolved_args;
    check_counts(args)?;
    // The seeds (offsets from --seed) this process runs: all, or its shard's.
    let offsets = match args.shard {
        Some(shard) => {
            if args.out.is_none() {
                bail!("invalid --shard {shard}: a shard writes its results into --out DIR");
            }
            seeds_of(shard, args.seeds(), args.rollouts())?
        }
        None => (0..args.seeds()).collect(),
    };
    let resolved = resolve_method(args)?;
    // The folder locked for the whole run: a second run into it stops at once.
    let _folder_lock = match &args.out {
        Some(dir) => {
            let (lock, made) = motorskill_io::install::make_and_lock(dir)?;
            if made {
                *created = Some(dir.clone());
            }
            check_writable(&dir.join("tball_curve.csv"))?;
            Some(lock)
        }
        None => None,
    };
    let task = build_task(args, &def)?;
    // eNAC with a block-diagonal Fisher matrix, one block per DOF, each fitted
    // to its own return (Section 5.2); the per-DOF returns travel in the batch.
    // The parameter-space methods explore the weights in per-DOF scaled
    // coordinates (motorskill_experiments::tball_methods).
    let blocks = task.blocks().unwrap_or_else(|| vec![task.num_params()]);
    let scales = dof_weight_scales(&task);
    let make_method = || build(&resolved, &blocks, &scales);
    check_method(args, &resolved, &task, &blocks, make_method()?.as_ref())?;
    let settings = settings_json(args, &resolved, &task);
    // Before the log, which records the pool's size.
    init_threads(args.threads);
    let mut log = match &args.log {
        Some(path) => Some(RunLog::create(path, &settings, env!("CARGO_PKG_VERSION"))?),
        None => None,
    };
    let start = Instant::now();
    let imitation = Imitation::of(&task.swing(task.imitation_theta(), false)?);
    let interrupt = interrupt_flag();
    let runs = run_seeds(
        args,
        &offsets,
        &task,
        &make_method,
        log.as_mut(),
        &interrupt,
    )?;
    let elapsed = start.elapsed().as_secs_f64();
    let (distance, ret) = seed_curves(&runs);
    let interrupted = runs.iter().any(|r| r.interrupted);
    if let (Some(dir), Some(shard)) = (&args.out, args.shard) {
        // A stopped shard writes nothing there: the merge finds no manifest.
        if !interrupted {
            write_shard(
                dir,
                shard,
                args,
                &runs,
                &imitation,
                resolved.method.name(),
                elapsed,
            )?;
        }
    } else if let Some(dir) = &args.out {
        install_curves(
            dir,
            &distance,
            &ret,
            runs.len(),
            resolved.method.name(),
            interrupted,
        )?;
    }
    let summary = summary_of(&runs, &distance, &imitation, elapsed, interrupted);
    let mut written = None;
    if let Some(mut l) = log {
        // The scenes after all learning records, so the log stays in time
        // order: the imitated swing and the first seed's final swing.
        if let Some(first) = runs.first() {
            let seed = (runs.len() > 1 || args.seeds() > 1)
                .then(|| first.summary["seed"].as_u64())
                .flatten();
            write_swing_scenes(&mut l, &task, &first.theta, seed)?;
        }
        l.set_results(&summary);
        l.finish_in_place()?;
        written = l.written().map(std::path::Path::to_path_buf);
    }
    print_summary(
        args,
        &summary,
        &imitation,
        resolved.method,
        runs.len(),
        elapsed,
    )?;
    if interrupted
        && interrupt.load(Ordering::SeqCst)
        && let Some(signal) = motorskill_io::signals::received()
    {
        let log_note = match &args.log {
            Some(_) => written
                .map(|p| format!("; log written to {}", p.display()))
                .unwrap_or_default(),
            None => String::new(),
        };
        return Err(Interrupted {
            signal,
            message: format!(
                "kept the updates of {} of {} seeds, the last one stopped early{log_note}",
                runs.len(),
                offsets.len()
            ),
        }
        .into());
    }
    Ok(())
}
