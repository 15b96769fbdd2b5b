//! `motorskill learn`: one learning run of Table 1 on a 1-DOF benchmark.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use motorskill_estimators::learn::{
    LearnConfig, LearnResult, Method, Observer, Problem, Task, learn,
};
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};

use motorskill_experiments::observers::{
    DivergenceObserver, InterruptObserver, ProgressObserver, interrupt_flag,
};
use motorskill_experiments::settings::LearnSettings;
use motorskill_io::limits::{
    MAX_BATCH, MAX_SIGMA, MAX_SIZE, MIN_POSITIVE, check_batch_memory, check_budget, check_count,
    check_range, check_threads,
};
use motorskill_io::signals::{self, Interrupted};
use motorskill_io::stdio::outln;
use motorskill_io::util::init_threads;
use motorskill_log::{LogObserver, RunLog, TrajectoryRecord};

/// Arguments of `motorskill learn`. Every option of [`LearnSettings`] may
/// also be set in a TOML file (`--config`); flags win over the file, the
/// file over the tuned defaults.
///
/// SIGINT, SIGTERM or SIGHUP stop the run after the current update: the
/// summary is printed, the log finished (beside an existing file, as
/// `NAME.partial.mcap`) and the exit code is 130, 143 or 129; a second
/// signal exits at once. A run whose gap passes compare's divergence limit
/// (10⁶) stops with an error (exit code 2).
#[derive(Debug, Args)]
pub struct LearnArgs {
    /// The run's settings (flags and TOML keys alike).
    #[command(flatten)]
    pub settings: LearnSettings,
    /// TOML file with any of the options above (keys as the flags, with `_`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write an MCAP log (iterations, rollouts, final trajectory) to FILE
    /// (`-` for stdout; a device or FIFO is written directly; an existing
    /// file is replaced only by a complete run, an interrupted or failed run
    /// writes FILE's stem + `.partial.mcap` beside it).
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

/// Checks settings (the flags, then the resolved ones) against the limits of
/// [`motorskill_io::limits`], before anything is allocated.
pub fn check_settings(settings: &LearnSettings) -> Result<()> {
    let batch = settings
        .batch
        .unwrap_or(motorskill_sim::tuned::DEFAULT_BATCH) as u64;
    check_count("batch", batch, 1, MAX_BATCH)?;
    if let Some(r) = settings.rollouts {
        check_budget("rollouts (budget)", r as u64, batch)?;
    }
    check_threads(settings.threads.unwrap_or(0))?;
    if let Some(s) = settings.sigma {
        check_range("sigma", s, MIN_POSITIVE, MAX_SIGMA)?;
    }
    if let Some(a) = settings.step_size {
        check_range("step-size", a, MIN_POSITIVE, MAX_SIZE)?;
    }
    if let Some(d) = settings.fd_delta {
        check_range("fd-delta", d, MIN_POSITIVE, MAX_SIZE)?;
    }
    if let Some(r) = settings.ridge {
        check_range("ridge", r, 0.0, MAX_SIZE)?;
    }
    Ok(())
}

/// Runs `motorskill learn`.
pub fn run(args: &LearnArgs) -> Result<()> {
    // Graceful from the start: a signal stops the run at the next update.
    let interrupt = interrupt_flag();
    // The flags' limits first: an absurd flag is named before the file's
    // settings or the tuned defaults are looked at.
    check_settings(&args.settings)?;
    let settings = resolve_settings(args)?;
    check_settings(&settings)?;
    let config = settings.learn_config()?;
    let (policy, task_kind) = (
        settings.policy.unwrap_or(PolicyKind::Dmp),
        settings.task.unwrap_or(TaskKind::Reach),
    );
    let estimator = settings.estimator_kind()?;
    let bench = Benchmark::new(policy, task_kind)?;
    let task = BenchmarkTask::new(bench)?;
    let mut method = checked_method(&settings, &task, &config)?;
    let log_to_stdout = args.log.as_deref() == Some(std::path::Path::new("-"));
    if log_to_stdout && args.json {
        bail!("--log - and --json would both write to stdout; give the log a file name");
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
    let label = format!("{policy} {task_kind} {estimator}");
    let mut progress = ProgressObserver::new(config.budget as u64, &label);
    let mut stop = InterruptObserver(Arc::clone(&interrupt));
    let mut divergence = DivergenceObserver::new();
    let start = Instant::now();
    let (result, log_error) = {
        let mut log_obs = log.as_mut().map(|l| LogObserver::new(l, ""));
        let mut observers: Vec<&mut dyn Observer> = vec![&mut progress, &mut divergence, &mut stop];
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
    // A loop error (non-finite θ or return) drops the log: kept as partial.
    let result: LearnResult = result?;
    let signal = signals::received().filter(|_| result.stopped);
    let diverged = divergence.diverged;
    let summary = serde_json::json!({
        "policy": policy.name(),
        "task": task_kind.name(),
        "estimator": estimator.name(),
        "final_gap": result.final_gap,
        "final_return": result.final_return,
        "rollouts": result.rollouts,
        "iterations": result.iterations,
        "steps": result.steps,
        "interrupted": signal.is_some(),
        "diverged": diverged.is_some(),
        "elapsed_s": elapsed,
        "theta": result.theta,
    });
    let written = match log {
        Some(l) => {
            let partial = signal.is_some() || diverged.is_some();
            Some(finish_log(l, &task, &result, &summary, partial)?)
        }
        None => None,
    };
    let log_note = match &written {
        Some(p) => format!("; log written to {}", p.display()),
        None => String::new(),
    };
    if let Some(d) = diverged {
        let at = match d.gap {
            Some(g) => format!("gap {g:.3e}"),
            None => format!("return {:.3e}", d.noise_free_return),
        };
        bail!(
            "learning diverged at update {} after {} rollouts ({at}, limit gap {:e}); use a smaller step size or sigma{log_note}",
            d.iteration,
            d.rollouts,
            motorskill_sim::results::DIVERGED_GAP
        );
    }
    print_summary(args, &summary, &result, &label, elapsed, log_to_stdout)?;
    if let Some(signal) = signal {
        return Err(Interrupted {
            signal,
            message: format!("kept {} updates{log_note}", result.iterations),
        }
        .into());
    }
    Ok(())
}

/// The method of the settings, checked against the task: its options, the
/// memory of one batch, and a budget that covers one update.
fn checked_method(
    settings: &LearnSettings,
    task: &BenchmarkTask,
    config: &LearnConfig,
) -> Result<Box<dyn Method>> {
    check_batch_memory(
        "batch",
        method_rollouts(settings) as u64,
        1,
        task.num_steps(),
        task.num_params(),
    )?;
    let method = settings.method(Some(task.num_steps()))?;
    method.check(&Problem {
        num_params: task.num_params(),
        num_steps: task.num_steps(),
        blocks: None,
    })?;
    if config.budget == 0 {
        bail!("invalid option rollouts (budget): must be at least 1 rollout");
    }
    if config.budget < method_rollouts(settings) {
        bail!(
            "invalid option rollouts (budget): {} rollouts do not cover one update of {}",
            config.budget,
            method_rollouts(settings)
        );
    }
    Ok(method)
}

/// Closes the log: the final movement (when θ is finite), the summary as
/// its results; partial after a signal or a divergence.
fn finish_log(
    mut l: RunLog,
    task: &BenchmarkTask,
    result: &LearnResult,
    summary: &serde_json::Value,
    partial: bool,
) -> Result<PathBuf> {
    if result.theta.iter().all(|t| t.is_finite())
        && let Ok(m) = task.benchmark().movement(&result.theta)
    {
        l.log_trajectory(&TrajectoryRecord {
            t: m.t,
            q: m.q,
            qd: m.qd,
            qdd: m.qdd,
        })?;
    }
    l.set_results(summary);
    Ok(l.finish_as(partial)?)
}

/// The summary on standard output: JSON, or the result in words (on
/// stderr when the MCAP stream owns stdout).
fn print_summary(
    args: &LearnArgs,
    summary: &serde_json::Value,
    result: &LearnResult,
    label: &str,
    elapsed: f64,
    log_to_stdout: bool,
) -> Result<()> {
    if args.json {
        outln(&summary.to_string())?;
    } else {
        let th: Vec<String> = result.theta.iter().map(|v| format!("{v:.6}")).collect();
        let text = format!(
            "{label}: final gap {:.4e}, return {:.6}, {} rollouts in {} updates ({elapsed:.2} s)\nθ = [{}]",
            result.final_gap.unwrap_or(f64::NAN),
            result.final_return,
            result.rollouts,
            result.iterations,
            th.join(", ")
        );
        if log_to_stdout {
            // The MCAP stream owns stdout.
            motorskill_io::stdio::err(&text);
        } else {
            outln(&text)?;
        }
    }
    Ok(())
}

/// Rollouts per update of resolved settings.
fn method_rollouts(settings: &LearnSettings) -> usize {
    settings
        .batch
        .unwrap_or(motorskill_sim::tuned::DEFAULT_BATCH)
}
