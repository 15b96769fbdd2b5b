//! `motorskill learn`: one learning run of Table 1 on a 1-DOF benchmark.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use motorskill_estimators::learn::{LearnResult, Observer, Problem, Task, learn};
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};

use crate::log::{LogObserver, RunLog, TrajectoryRecord};
use crate::observers::{InterruptObserver, ProgressObserver, interrupt_flag};
use crate::settings::LearnSettings;
use crate::util::init_threads;

/// Arguments of `motorskill learn`. Every option of [`LearnSettings`] may
/// also be set in a TOML file (`--config`); flags win over the file, the
/// file over the tuned defaults.
#[derive(Debug, Args)]
pub struct LearnArgs {
    /// The run's settings (flags and TOML keys alike).
    #[command(flatten)]
    pub settings: LearnSettings,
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

/// Resolves flags and config file into settings (every field set).
pub fn resolve_settings(args: &LearnArgs) -> Result<LearnSettings> {
    let base = match &args.config {
        Some(path) => LearnSettings::from_toml_file(path)?,
        None => LearnSettings::default(),
    };
    base.overlay(&args.settings).resolve()
}

/// Runs `motorskill learn`.
pub fn run(args: &LearnArgs) -> Result<()> {
    let settings = resolve_settings(args)?;
    let config = settings.learn_config()?;
    let (policy, task_kind) = (
        settings.policy.unwrap_or(PolicyKind::Dmp),
        settings.task.unwrap_or(TaskKind::Reach),
    );
    let estimator = settings.estimator_kind()?;
    let bench = Benchmark::new(policy, task_kind)?;
    let task = BenchmarkTask::new(bench)?;
    let mut method = settings.method(Some(task.num_steps()))?;
    method.check(&Problem {
        num_params: task.num_params(),
        num_steps: task.num_steps(),
        blocks: None,
    })?;
    if config.budget == 0 {
        bail!("invalid option rollouts (budget): must be at least 1 rollout");
    }
    if config.budget < method_rollouts(&settings) {
        bail!(
            "invalid option rollouts (budget): {} rollouts do not cover one update of {}",
            config.budget,
            method_rollouts(&settings)
        );
    }
    let resolved = serde_json::to_value(&settings)?;
    // Before the log, which records the pool's size.
    init_threads(settings.threads.unwrap_or(0));
    let mut log = match &args.log {
        Some(path) => Some(RunLog::create(
            path,
            &serde_json::json!({ "command": "learn", "settings": resolved }),
            env!("CARGO_PKG_VERSION"),
        )?),
        None => None,
    };
    let interrupt = interrupt_flag();
    let label = format!("{policy} {task_kind} {estimator}");
    let mut progress = ProgressObserver::new(config.budget as u64, &label);
    let mut stop = InterruptObserver(Arc::clone(&interrupt));
    let start = Instant::now();
    let (result, log_error) = {
        let mut log_obs = log.as_mut().map(|l| LogObserver::new(l, ""));
        let mut observers: Vec<&mut dyn Observer> = vec![&mut progress, &mut stop];
        if let Some(o) = log_obs.as_mut() {
            observers.push(o);
        }
        let r = learn(&task, method.as_mut(), &config, &mut observers);
        (r, log_obs.and_then(|o| o.error))
    };
    progress.finish();
    let elapsed = start.elapsed().as_secs_f64();
    if let Some(e) = log_error {
        return Err(e).context("writing the MCAP log failed");
    }
    let result: LearnResult = result?;
    let summary = serde_json::json!({
        "policy": policy.name(),
        "task": task_kind.name(),
        "estimator": estimator.name(),
        "final_gap": result.final_gap,
        "final_return": result.final_return,
        "rollouts": result.rollouts,
        "iterations": result.iterations,
        "steps": result.steps,
        "interrupted": result.stopped,
        "elapsed_s": elapsed,
        "theta": result.theta,
    });
    if let Some(mut l) = log {
        let m = task.benchmark().movement(&result.theta)?;
        l.log_trajectory(&TrajectoryRecord {
            t: m.t,
            q: m.q,
            qd: m.qd,
            qdd: m.qdd,
        })?;
        l.set_results(&summary);
        l.finish()?;
    }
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

/// Rollouts per update of resolved settings.
fn method_rollouts(settings: &LearnSettings) -> usize {
    settings
        .batch
        .unwrap_or(motorskill_sim::tuned::DEFAULT_BATCH)
}
