//! `motorskill tball`: the robot experiment of Section 5.2 in simulation.
//! Imitation of a demonstrated swing, then eNAC with a block-diagonal Fisher
//! matrix until the ball flies far.
//! The experiment's pieces are in [`crate::experiment::tball`].

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use motorskill_estimators::learn::{LearnConfig, Method, PolicyGradient, Problem, Task};
use motorskill_estimators::{Enac, StepRule};
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::rollout::NoiseSharing;
use motorskill_sim::tball::{ARM7_URDF, TballConfig, TballSim};
use motorskill_sim::tball_task::{JointScales, TballNoise, TballTask};

use crate::experiment::tball::{
    SeedReport, median_curve, run_seed, write_curve, write_swing_scenes,
};
use crate::experiment::tball_method::{Growth, StepShrink, TballEnac};
use crate::limits::{
    MAX_BATCH, MAX_SIGMA, MAX_SIZE, MIN_POSITIVE, check_batch_memory, check_count, check_range,
    check_threads,
};
use crate::log::RunLog;
use crate::observers::interrupt_flag;
use crate::output::check_writable;
use crate::settings::StepKind;
use crate::signals::Interrupted;
use crate::util::init_threads;

/// Arguments of `motorskill tball`.
#[derive(Debug, Args, serde::Serialize)]
pub struct TballArgs {
    /// Learning rollouts (trials) after imitation.
    #[arg(long, default_value_t = 300, allow_negative_numbers = true)]
    pub rollouts: usize,
    /// Rollouts per eNAC update (at least 11: one block of 10 weights + J0).
    #[arg(long, default_value_t = 15, allow_negative_numbers = true)]
    pub batch: usize,
    /// Exploration σ on the joint accelerations (rad/s²), one shared draw for all joints.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub sigma: f64,
    /// Update rule: kl (½ΔθᵀFΔθ = ε, Eq. 35) or fixed (θ ← θ + αw, Table 5).
    #[arg(long, value_enum, default_value_t = StepKind::Kl)]
    pub step: StepKind,
    /// How the KL step shrinks with the estimate's noise: snr (each DOF's
    /// step times (1 − 1/z)₊, z its regression's F statistic) or none (the
    /// plain step of Eq. 35).
    #[arg(long, value_enum, default_value_t = StepShrink::Snr)]
    pub step_shrink: StepShrink,
    /// Exploration noise across the joints: shared (one draw for all, the
    /// paper's) or independent (one per joint).
    #[arg(long, value_enum, default_value_t = NoiseArg::Shared)]
    pub noise: NoiseArg,
    /// Per-joint scales of σ: equal, or demo (each joint's RMS demonstrated
    /// acceleration over the joints' quadratic mean).
    #[arg(long, value_enum, default_value_t = ScalesArg::Equal)]
    pub joint_scales: ScalesArg,
    /// Double the batch after an update whose median statistic z is below
    /// this (0 = never).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub grow_below: f64,
    /// Largest batch with --grow-below.
    #[arg(long, default_value_t = 60, allow_negative_numbers = true)]
    pub batch_max: usize,
    /// KL bound ε (kl) or learning rate α (fixed) of each natural-gradient
    /// step [default: ε = 0.5 with kl; --step fixed needs it].
    #[arg(long, allow_negative_numbers = true)]
    pub step_size: Option<f64>,
    /// Seed of every random stream (the first seed with --seeds).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub seed: u64,
    /// Learn from this many seeds (seed, seed+1, ...) and report the median
    /// distance curve.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seeds: usize,
    /// Write the distance-against-rollouts curve (median and range over the
    /// seeds) as tball_curve.{svg,png,csv} into DIR.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads, 0 = all cores (results do not depend on it).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub threads: usize,
    /// The arm's URDF (default: the bundled robots/arm7.urdf).
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// Physics time step in seconds (at most 1/240).
    #[arg(long, allow_negative_numbers = true)]
    pub physics_dt: Option<f64>,
    /// Rapier solver iterations per physics step (rapier's substeps; accuracy
    /// against speed) [default: 4].
    #[arg(long, allow_negative_numbers = true)]
    pub solver_iterations: Option<usize>,
    /// Write an MCAP log: learning channels, and the best swing as a Foxglove 3-D scene.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Print one JSON summary object on stdout.
    #[arg(long)]
    pub json: bool,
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

/// `--joint-scales`: how σ is spread over the joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScalesArg {
    /// The same σ for every joint.
    Equal,
    /// σ in proportion to each joint's demonstrated acceleration.
    Demo,
}

/// Builds the simulator from the arguments.
pub fn build_sim(args: &TballArgs) -> Result<TballSim> {
    let mut config = TballConfig::default();
    if let Some(dt) = args.physics_dt {
        config.physics_dt = dt;
    }
    if let Some(n) = args.solver_iterations {
        config.solver_iterations = n;
    }
    let sim = match &args.urdf {
        // Size and nesting checked before the XML parser sees it.
        Some(path) => {
            crate::urdf_guard::read_urdf(path)?;
            TballSim::from_urdf_file(path, config)?
        }
        None => TballSim::from_urdf_str(ARM7_URDF, config)?,
    };
    Ok(sim)
}

/// Runs `motorskill tball`. An `--out` folder this run creates is removed
/// again if the run fails (it is kept, with what was learned, after a
/// signal).
pub fn run(args: &TballArgs) -> Result<()> {
    let created = args.out.as_ref().filter(|d| !d.exists());
    let result = run_tball(args);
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
    if args.rollouts == 0 {
        bail!("invalid --rollouts 0: at least one rollout is needed");
    }
    if args.seeds == 0 {
        bail!("invalid --seeds 0: at least one seed is needed");
    }
    check_count("rollouts", args.rollouts as u64, 1, MAX_TBALL_ROLLOUTS)?;
    check_count("batch", args.batch as u64, 1, MAX_BATCH)?;
    check_count("batch-max", args.batch_max as u64, 1, MAX_BATCH)?;
    check_count("seeds", args.seeds as u64, 1, MAX_TBALL_SEEDS)?;
    check_threads(args.threads)?;
    check_range("sigma", args.sigma, MIN_POSITIVE, MAX_SIGMA)?;
    if let Some(a) = args.step_size {
        check_range("step-size", a, MIN_POSITIVE, MAX_SIZE)?;
    }
    check_range("grow-below", args.grow_below, 0.0, MAX_SIZE)?;
    if args.seed.checked_add(args.seeds as u64).is_none() {
        bail!(
            "invalid option seed: {} + {} seeds passes the largest seed {}",
            args.seed,
            args.seeds,
            u64::MAX
        );
    }
    let updates = (args.seeds as u64) * (args.rollouts as u64 / args.batch.max(1) as u64 + 1);
    if updates > MAX_TBALL_UPDATES {
        bail!(
            "invalid options: {} seeds × {} rollouts make {updates} updates of {}, above the limit of {MAX_TBALL_UPDATES}",
            args.seeds,
            args.rollouts,
            args.batch
        );
    }
    Ok(())
}

fn run_tball(args: &TballArgs) -> Result<()> {
    check_counts(args)?;
    let step_size = match (args.step, args.step_size) {
        (_, Some(x)) => x,
        (StepKind::Kl, None) => 0.5,
        (StepKind::Fixed, None) => bail!(
            "--step fixed needs a --step-size (a learning rate α; the default 0.5 is the KL bound of --step kl)"
        ),
    };
    if !(step_size.is_finite() && step_size > 0.0) {
        bail!("invalid --step-size {step_size}: must be finite and > 0");
    }
    let exploration = Exploration::white(args.sigma).context("invalid --sigma")?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create output directory {}", dir.display()))?;
        check_writable(&dir.join("tball_curve.csv"))?;
    }
    let sim = build_sim(args)?;
    let task = TballTask::new(sim)?.with_noise(TballNoise {
        sharing: match args.noise {
            NoiseArg::Shared => NoiseSharing::Shared,
            NoiseArg::Independent => NoiseSharing::Independent,
        },
        scales: match args.joint_scales {
            ScalesArg::Equal => JointScales::Equal,
            ScalesArg::Demo => JointScales::Demo,
        },
    });
    let step = match args.step {
        StepKind::Kl => StepRule::NaturalKl { epsilon: step_size },
        StepKind::Fixed => StepRule::Fixed { alpha: step_size },
    };
    let blocks = task.blocks().unwrap_or_else(|| vec![task.num_params()]);
    // eNAC with a block-diagonal Fisher matrix, one block per DOF, each fitted
    // to its own return (Section 5.2); the per-DOF returns travel in the batch.
    // The KL rule runs the T-ball learner (eNAC, block-diagonal Fisher, step
    // shrunk by the estimate's noise); the fixed rate the plain Table 5 eNAC.
    let make_method = || -> Box<dyn Method> {
        match args.step {
            StepKind::Kl => Box::new(
                TballEnac::new(blocks.clone(), exploration, args.batch, step_size)
                    .shrink(args.step_shrink)
                    .growth((args.grow_below > 0.0).then_some(Growth {
                        threshold: args.grow_below,
                        max: args.batch_max,
                    })),
            ),
            StepKind::Fixed => Box::new(
                PolicyGradient::new(Enac::new().block_diagonal(blocks.clone()), exploration)
                    .rollouts(args.batch)
                    .step(step),
            ),
        }
    };
    // One batch of the largest M at a time (its rollouts run in parallel).
    check_batch_memory(
        "batch",
        args.batch.max(args.batch_max) as u64,
        1,
        task.num_steps(),
        task.num_params(),
    )?;
    let method = make_method();
    method.check(&Problem {
        num_params: task.num_params(),
        num_steps: task.num_steps(),
        blocks: Some(&blocks),
    })?;
    if args.rollouts < args.batch {
        bail!(
            "invalid option rollouts (budget): {} rollouts do not cover one update of {}",
            args.rollouts,
            args.batch
        );
    }
    let base = LearnConfig::default().budget(args.rollouts).seed(args.seed);
    let settings = serde_json::json!({
        "command": "tball",
        "args": args,
        "settings": {
            "rollouts": args.rollouts, "batch": args.batch, "sigma": args.sigma,
            "step": args.step.name(), "step_size": step_size, "seed": args.seed, "seeds": args.seeds,
            "estimator": "enac (block-diagonal Fisher, one block per DOF)",
            "step_shrink": args.step_shrink, "noise": args.noise, "joint_scales": args.joint_scales,
            "joint_sigma_scales": task.joint_scales(),
            "grow_below": args.grow_below, "batch_max": args.batch_max,
            "urdf": args.urdf.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "bundled robots/arm7.urdf".into()),
            "physics_dt": task.sim().config().physics_dt,
            "solver_iterations": task.sim().config().solver_iterations,
            "policy_dt": task.sim().config().policy_dt,
        }
    });
    // Before the log, which records the pool's size.
    init_threads(args.threads);
    let mut log = match &args.log {
        Some(path) => Some(RunLog::create(path, &settings, env!("CARGO_PKG_VERSION"))?),
        None => None,
    };
    let start = Instant::now();
    let imitation = task.swing(task.imitation_theta(), false)?;
    let interrupt = interrupt_flag();
    let mut runs = Vec::new();
    for i in 0..args.seeds {
        let seed = args.seed + i as u64;
        let config = base.seed(seed);
        let mut method = make_method();
        let run_name = if args.seeds == 1 {
            String::new()
        } else {
            format!("seed{seed}")
        };
        let r = run_seed(
            &task,
            method.as_mut(),
            &config,
            SeedReport {
                // The per-update echo is progress: on a terminal only.
                quiet: args.json || !std::io::stderr().is_terminal(),
                run_name: &run_name,
            },
            log.as_mut(),
            &interrupt,
        )?;
        let stop = r.interrupted;
        runs.push(r);
        if stop {
            break;
        }
    }
    let elapsed = start.elapsed().as_secs_f64();
    let (xs, med, lo, hi) = median_curve(&runs);
    if let Some(dir) = &args.out {
        write_curve(dir, &xs, &med, &lo, &hi, runs.len())?;
    }
    let interrupted = runs.iter().any(|r| r.interrupted);
    let mut summary = if runs.len() == 1 {
        runs[0].summary.clone()
    } else {
        serde_json::json!({
            "seeds": runs.iter().map(|r| r.summary.clone()).collect::<Vec<_>>(),
            "median_curve": xs.iter().zip(&med).map(|(x, y)| serde_json::json!([x, y])).collect::<Vec<_>>(),
            "final_distance": med.last().copied().unwrap_or(f64::NAN),
            "rollouts": runs[0].summary["rollouts"].clone(),
        })
    };
    summary["imitation_distance"] = serde_json::json!(imitation.episode.distance);
    summary["imitation_hit"] = serde_json::json!(imitation.episode.hit);
    summary["imitation_tracking_rms"] = serde_json::json!(imitation.episode.tracking_rms);
    summary["imitation_tracking_max"] = serde_json::json!(imitation.episode.tracking_max);
    summary["elapsed_s"] = serde_json::json!(elapsed);
    let mut written = None;
    if let Some(mut l) = log {
        // The scenes after all learning records, so the log stays in time
        // order: the imitated swing and the first seed's final swing.
        if let Some(first) = runs.first() {
            write_swing_scenes(&mut l, &task, &first.theta)?;
        }
        l.set_results(&summary);
        l.finish_in_place()?;
        written = l.written().map(std::path::Path::to_path_buf);
    }
    if args.json {
        println!("{summary}");
    } else {
        println!(
            "imitation: {:.2} m ({}); after {} rollouts of eNAC: {:.2} m{} ({elapsed:.1} s)",
            imitation.episode.distance,
            if imitation.episode.hit {
                "hit"
            } else {
                "missed"
            },
            summary["rollouts"],
            summary["final_distance"].as_f64().unwrap_or(f64::NAN),
            if runs.len() > 1 {
                format!(" (median of {} seeds)", runs.len())
            } else {
                String::new()
            },
        );
    }
    if interrupted
        && interrupt.load(Ordering::SeqCst)
        && let Some(signal) = crate::signals::received()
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
                args.seeds
            ),
        }
        .into());
    }
    Ok(())
}
