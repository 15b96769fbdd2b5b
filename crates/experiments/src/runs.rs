//! One learning run of the comparison: the options of the whole comparison,
//! a configuration, the σ, step rule and size chosen for it, the run's
//! settings and outcome, and the shared rollout progress bar.

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use motorskill_estimators::learn::{
    IterationInfo, LearnError, MethodKind, MethodParams, Opt, learn,
};
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{PolicyKind, TaskKind};

use crate::settings::LearnSettings;
#[cfg(feature = "clap")]
use crate::settings::{MethodParser, parse_policy, parse_task};
use motorskill_log::IterationRecord;
use motorskill_sim::results::DIVERGED_GAP;

/// What to compare and how: the options of `motorskill compare`, declared
/// once for the command line (clap, with the feature `clap`) and the log's configuration record
/// (serde).
///
/// A shard's manifest holds these options (serde), and `motorskill merge`
/// reads them back to check that its shards belong to one sweep.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[serde(deny_unknown_fields)]
pub struct CompareOptions {
    /// Output directory (created if missing).
    #[cfg_attr(feature = "clap", arg(long))]
    pub out: PathBuf,
    /// Evaluation seeds per configuration (seeds 0..S).
    #[cfg_attr(
        feature = "clap",
        arg(long, default_value_t = 10, allow_negative_numbers = true)
    )]
    pub seeds: usize,
    /// Rollout budget of every run.
    #[cfg_attr(
        feature = "clap",
        arg(long, default_value_t = 10_000, allow_negative_numbers = true)
    )]
    pub rollouts: usize,
    /// Rollouts per update M (default: as `learn`).
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    pub batch: Option<usize>,
    /// Exploration σ on the accelerations [default: the tuning searches 1,
    /// 0.3 and 0.1 per estimator; with --tune-seeds 0, the tuned table].
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    pub sigma: Option<f64>,
    /// Exploration correlation ρ ∈ [0, 1) (default 0, white noise).
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    pub rho: Option<f64>,
    /// Perturbation size δ of fd (default: as `learn`).
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    pub fd_delta: Option<f64>,
    /// Reuse the same random numbers every update (PEGASUS, Section 5.1).
    #[cfg_attr(feature = "clap", arg(long))]
    pub pegasus: bool,
    /// Worker threads (0 = all cores). Does not change results.
    #[cfg_attr(
        feature = "clap",
        arg(long, default_value_t = 0, allow_negative_numbers = true)
    )]
    pub threads: usize,
    /// Representations to compare (comma-separated).
    #[cfg_attr(feature = "clap", arg(long, value_delimiter = ',', value_parser = parse_policy, default_values = ["dmp", "spline"]))]
    pub policies: Vec<PolicyKind>,
    /// Tasks to compare (comma-separated).
    #[cfg_attr(feature = "clap", arg(long, value_delimiter = ',', value_parser = parse_task, default_values = ["reach", "via"]))]
    pub tasks: Vec<TaskKind>,
    /// Methods to compare (comma-separated): by default every method of the
    /// catalog, the paper's five (Fig. 4) and the parameter-space methods
    /// (their own figure).
    #[cfg_attr(feature = "clap", arg(long, alias = "estimators", value_delimiter = ',', value_parser = MethodParser,
          default_values_t = MethodKind::ALL.to_vec()))]
    pub methods: Vec<MethodKind>,
    /// Tuning seeds of the step-size grid search (seeds 1000..1000+N); 0
    /// skips the search and uses the built-in tuned table of `learn`.
    #[cfg_attr(
        feature = "clap",
        arg(long, default_value_t = 10, allow_negative_numbers = true)
    )]
    pub tune_seeds: usize,
    /// Rollout budget of the tuning runs [default: 1000, the budget of `learn`,
    /// whose defaults this search sets]. The score is the final gap at it.
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    pub tune_rollouts: Option<usize>,
    /// Run only shard K of N of the work units (K from 0; a unit is a
    /// configuration with its tuning and seeds, or with --tune-seeds 0 one
    /// seed of a configuration), balanced in rollouts, and write its
    /// results for `motorskill merge` into --out.
    #[cfg_attr(feature = "clap", arg(long, value_name = "K/N"))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<crate::shard::Shard>,
}

/// One configuration: a representation, a task and a method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Config {
    /// Movement representation.
    pub policy: PolicyKind,
    /// Task.
    pub task: TaskKind,
    /// Method.
    pub method: MethodKind,
}

impl Config {
    /// `{policy}/{task}/{estimator}`, the prefix of its runs' names.
    pub fn name(&self) -> String {
        format!("{}/{}/{}", self.policy, self.task, self.method)
    }
}

/// The outcome of one learning run.
#[derive(Debug, Clone)]
pub(super) struct Outcome {
    /// Iteration records (with θ), iteration 0 first.
    pub(super) records: Vec<IterationRecord>,
    /// Whether it diverged.
    pub(super) diverged: bool,
    /// Learning rollouts used.
    pub(super) rollouts: u64,
    /// Whether a signal stopped it before its budget
    /// ([`motorskill_io::signals::received`]); such a run is not part of any
    /// result.
    pub(super) interrupted: bool,
}

impl Outcome {
    /// The gap after the last update (+∞ when diverged).
    pub(super) fn final_gap(&self) -> f64 {
        if self.diverged {
            return f64::INFINITY;
        }
        self.records.last().map_or(f64::INFINITY, |r| r.gap)
    }
}

/// Resolved settings of one run.
pub(super) fn run_settings(
    opts: &CompareOptions,
    cfg: Config,
    choice: Option<MethodParams>,
    seed: u64,
    budget: usize,
) -> Result<LearnSettings> {
    let takes = |o: Opt| cfg.method.takes(o);
    let partial = LearnSettings {
        policy: Some(cfg.policy),
        task: Some(cfg.task),
        method: Some(cfg.method.name().to_string()),
        // A choice without M means the method's own default, never the
        // tuned table's M (which this search writes).
        batch: choice
            .and_then(|c| c.batch)
            .or(opts.batch)
            .or(choice.and(cfg.method.info().default_batch)),
        rollouts: Some(budget),
        sigma: choice.map(|c| c.sigma).or(opts.sigma),
        rho: opts.rho.filter(|_| takes(Opt::ActionNoise)),
        step: choice.and_then(|c| c.step_kind()),
        step_size: choice.and_then(|c| c.step_size()),
        seed: Some(seed),
        pegasus: takes(Opt::Pegasus).then_some(opts.pegasus),
        fd_delta: opts.fd_delta.filter(|_| takes(Opt::FdDelta)),
        ..LearnSettings::default()
    };
    partial
        .resolve()
        .with_context(|| format!("invalid settings for {}", cfg.name()))
}

/// Runs one learning run, collecting its iteration records. After a
/// signal (SIGINT, SIGTERM, SIGHUP; [`motorskill_io::signals`]) it stops at the next
/// update, or does not start, and says so in [`Outcome::interrupted`].
pub(super) fn run_one(
    task: &BenchmarkTask,
    settings: &LearnSettings,
    progress: &Progress,
) -> Result<Outcome> {
    let config = settings.learn_config()?;
    if motorskill_io::signals::received().is_some() {
        progress.add(config.budget as u64);
        return Ok(Outcome {
            records: Vec::new(),
            diverged: false,
            rollouts: 0,
            interrupted: true,
        });
    }
    let mut method = settings.method(Some(motorskill_estimators::learn::Task::num_steps(task)))?;
    let mut records: Vec<IterationRecord> = Vec::new();
    let mut blown_up = false;
    let mut stopped = false;
    let mut last_rollouts = 0;
    let mut observer = |info: &IterationInfo<'_>| {
        let record = IterationRecord::from_info(info);
        let gap = record.gap;
        records.push(record);
        progress.add(info.rollouts - last_rollouts);
        last_rollouts = info.rollouts;
        if !(gap.is_finite() && gap <= DIVERGED_GAP) {
            blown_up = true;
            return ControlFlow::Break(());
        }
        if motorskill_io::signals::received().is_some() {
            stopped = true;
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    };
    let result = learn(task, method.as_mut(), &config, &mut [&mut observer]);
    let diverged = match result {
        Ok(_) => blown_up,
        Err(LearnError::Diverged { .. }) => true,
        Err(e) => {
            return Err(e).context(format!(
                "{} seed {}",
                settings.method.as_deref().unwrap_or("enac"),
                config.seed
            ));
        }
    };
    progress.add(config.budget as u64 - last_rollouts);
    Ok(Outcome {
        rollouts: records.last().map_or(0, |r| r.rollouts),
        records,
        diverged,
        interrupted: stopped && !diverged,
    })
}

/// A thread-safe rollout counter with an optional progress bar.
pub(super) struct Progress {
    pub(super) bar: ProgressBar,
    pub(super) done: AtomicU64,
}

impl Progress {
    pub(super) fn new(total: u64) -> Self {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "{msg:>10} [{elapsed_precise}] {wide_bar} {percent:>3}% ({eta} left)",
        ) {
            bar.set_style(style);
        }
        Progress {
            bar,
            done: AtomicU64::new(0),
        }
    }
    pub(super) fn add(&self, n: u64) {
        self.done.fetch_add(n, Ordering::Relaxed);
        self.bar.inc(n);
    }
}

pub(super) fn task_of(
    tasks: &[(PolicyKind, TaskKind, BenchmarkTask)],
    cfg: Config,
) -> &BenchmarkTask {
    tasks
        .iter()
        .find(|(p, t, _)| *p == cfg.policy && *t == cfg.task)
        .map(|x| &x.2)
        .expect("every configuration's task is built")
}
