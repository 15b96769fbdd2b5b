//! `motorskill learn`: one learning run of Table 1 on a 1-DOF benchmark.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};
use motorskill_sim::learn::{BenchmarkTask, LearnResult, Observer, learn};

use crate::log::{LogObserver, RunLog, TrajectoryRecord};
use crate::observers::{InterruptObserver, ProgressObserver, interrupt_flag};
use crate::settings::{PartialSettings, RunSettings, StepKind, parse_policy, parse_task};
use crate::util::init_threads;

/// Arguments of `motorskill learn`. Every option may also be set in a TOML
/// file (`--config`); flags win over the file, the file over the tuned
/// defaults.
#[derive(Debug, Args)]
pub struct LearnArgs {
    /// Movement representation: dmp or spline [default: dmp].
    #[arg(long, value_parser = parse_policy)]
    pub policy: Option<PolicyKind>,
    /// Task: reach (Eq. 51) or via (Eq. 52) [default: reach].
    #[arg(long, value_parser = parse_task)]
    pub task: Option<TaskKind>,
    /// Estimator: fd, reinforce, gpomdp, enac, enac-tv [default: enac].
    #[arg(long)]
    pub estimator: Option<String>,
    /// Rollouts per update M [default: 15].
    #[arg(long, allow_negative_numbers = true)]
    pub batch: Option<usize>,
    /// Rollout budget: total learning rollouts [default: 1000].
    #[arg(long, allow_negative_numbers = true)]
    pub rollouts: Option<usize>,
    /// Exploration standard deviation σ on the accelerations [default: tuned by
    /// compare].
    #[arg(long, allow_negative_numbers = true)]
    pub sigma: Option<f64>,
    /// Exploration correlation ρ ∈ [0, 1) between steps [default: 0, white].
    #[arg(long, allow_negative_numbers = true)]
    pub rho: Option<f64>,
    /// Update rule: fixed (Δθ = α g; for enac/enac-tv θ ← θ + αw) or kl
    /// (½ΔθᵀFΔθ = ε, Eq. 35; natural estimators only) [default: tuned by
    /// compare].
    #[arg(long, value_enum)]
    pub step: Option<StepKind>,
    /// Learning rate α (fixed) or KL bound ε (kl) [default: tuned by compare].
    #[arg(long, allow_negative_numbers = true)]
    pub step_size: Option<f64>,
    /// Seed of every random stream [default: 0].
    #[arg(long, allow_negative_numbers = true)]
    pub seed: Option<u64>,
    /// Reuse the same random numbers every update (PEGASUS, Section 5.1).
    #[arg(long)]
    pub pegasus: bool,
    /// fd perturbation size δ [default: 1 for dmp, 0.01 for spline].
    #[arg(long, allow_negative_numbers = true)]
    pub fd_delta: Option<f64>,
    /// Tikhonov λ for the Fisher solve [default: 0, the literal tables].
    #[arg(long, allow_negative_numbers = true)]
    pub ridge: Option<f64>,
    /// enac-tv only: N piecewise-constant time-variant baselines instead of
    /// one per step (Section 4.3.2) [default: one per step, the literal
    /// Table 6].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub tv_segments: Option<usize>,
    /// Worker threads, 0 = all cores (results do not depend on it) [default: 0].
    #[arg(long, allow_negative_numbers = true)]
    pub threads: Option<usize>,
    /// TOML file with any of the options above (keys as the flags, with `_`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write an MCAP log (iterations, rollouts, final trajectory) to FILE.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Print one JSON summary object on stdout.
    #[arg(long)]
    pub json: bool,
}

impl LearnArgs {
    fn partial(&self) -> PartialSettings {
        PartialSettings {
            policy: self.policy,
            task: self.task,
            estimator: self.estimator.clone(),
            batch: self.batch,
            rollouts: self.rollouts,
            sigma: self.sigma,
            rho: self.rho,
            step: self.step,
            step_size: self.step_size,
            seed: self.seed,
            pegasus: self.pegasus.then_some(true),
            fd_delta: self.fd_delta,
            ridge: self.ridge,
            tv_segments: self.tv_segments,
            threads: self.threads,
        }
    }
}

/// Resolves flags and config file into settings.
pub fn resolve_settings(args: &LearnArgs) -> Result<RunSettings> {
    let base = match &args.config {
        Some(path) => PartialSettings::from_toml_file(path)?,
        None => PartialSettings::default(),
    };
    RunSettings::resolve(&base.overlay(&args.partial()))
}

/// Runs `motorskill learn`.
pub fn run(args: &LearnArgs) -> Result<()> {
    let settings = resolve_settings(args)?;
    let config = settings.learn_config()?;
    let bench = Benchmark::new(settings.policy, settings.task)?;
    let task = BenchmarkTask::new(bench)?;
    config.validate(&task)?;
    let resolved = serde_json::to_value(&settings)?;
    let mut log = match &args.log {
        Some(path) => Some(RunLog::create(
            path,
            &serde_json::json!({ "command": "learn", "settings": resolved }),
            env!("CARGO_PKG_VERSION"),
        )?),
        None => None,
    };
    init_threads(settings.threads);
    let interrupt = interrupt_flag();
    let label = format!(
        "{} {} {}",
        settings.policy, settings.task, settings.estimator
    );
    let mut progress = ProgressObserver::new(settings.rollouts as u64, &label);
    let mut stop = InterruptObserver(Arc::clone(&interrupt));
    let start = Instant::now();
    let (result, log_error) = {
        let mut log_obs = log.as_mut().map(|l| LogObserver::new(l, ""));
        let mut observers: Vec<&mut dyn Observer> = vec![&mut progress, &mut stop];
        if let Some(o) = log_obs.as_mut() {
            observers.push(o);
        }
        let r = learn(&task, &config, &mut observers);
        (r, log_obs.and_then(|o| o.error))
    };
    progress.finish();
    let elapsed = start.elapsed().as_secs_f64();
    if let Some(e) = log_error {
        return Err(e).context("writing the MCAP log failed");
    }
    let result: LearnResult = result?;
    if let Some(mut l) = log {
        let m = task.benchmark().movement(&result.theta)?;
        l.log_trajectory(&TrajectoryRecord {
            t: m.t,
            q: m.q,
            qd: m.qd,
            qdd: m.qdd,
        })?;
        l.finish()?;
    }
    let summary = serde_json::json!({
        "policy": settings.policy.name(),
        "task": settings.task.name(),
        "estimator": settings.estimator,
        "final_gap": result.final_gap,
        "final_return": result.final_return,
        "rollouts": result.rollouts,
        "iterations": result.iterations,
        "steps": result.steps,
        "interrupted": result.stopped,
        "elapsed_s": elapsed,
        "theta": result.theta,
    });
    if args.json {
        println!("{summary}");
    } else {
        println!(
            "{label}: final gap {:.4e}, return {:.6}, {} rollouts in {} updates ({elapsed:.2} s)",
            result.final_gap.unwrap_or(f64::NAN),
            result.final_return,
            result.rollouts,
            result.iterations
        );
        let th: Vec<String> = result.theta.iter().map(|v| format!("{v:.6}")).collect();
        println!("θ = [{}]", th.join(", "));
    }
    if result.stopped && interrupt.load(Ordering::SeqCst) {
        eprintln!(
            "interrupted: kept {} updates; log finished",
            result.iterations
        );
        std::process::exit(130);
    }
    Ok(())
}
