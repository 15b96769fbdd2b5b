//! The comparison's run log `compare.mcap`: its metadata, the median
//! curves ([`MedianRecord`]) and the order its messages are written in.

use std::path::Path;

use anyhow::Result;
use motorskill_log::{ChannelId, IterationRecord, LogMessage, RunLog, TrajectoryRecord};
use motorskill_plot::from_log::GapQuartiles;
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{PolicyKind, TaskKind};
use serde::Serialize;
use serde_json::{Value, json};

use motorskill_io::signals::Signal;
use motorskill_sim::results::DIVERGED_GAP;

use crate::runs::{CompareOptions, Config, Outcome, run_settings};
use crate::tuning::{TUNING_SEED_BASE, Tuned};

/// What the metadata record `config` of a comparison is made of.
pub(super) struct Metadata<'a> {
    pub opts: &'a CompareOptions,
    pub configs: &'a [Config],
    pub tuned: &'a [Tuned],
    pub runs: &'a [(String, Outcome)],
    pub finished: &'a [bool],
    pub tune_budget: usize,
    pub interrupted: Option<Signal>,
    pub tuning_complete: bool,
}

/// The metadata record `config`: the whole comparison's options, each
/// configuration's settings, the tuning with its grid, and every run's
/// outcome.
pub(super) fn metadata(m: &Metadata<'_>) -> Value {
    let Metadata {
        opts,
        configs,
        tuned,
        runs,
        finished,
        tune_budget,
        interrupted,
        tuning_complete,
    } = *m;
    let settings_json: serde_json::Map<String, Value> = configs
        .iter()
        .zip(tuned)
        .map(|(c, t)| {
            let s = run_settings(opts, *c, Some(t.choice), 0, opts.rollouts)
                .map(|s| serde_json::to_value(s).unwrap_or(Value::Null))
                .unwrap_or(Value::Null);
            (c.name(), s)
        })
        .collect();
    let tuning_json: Vec<Value> = configs
        .iter()
        .zip(tuned)
        .map(|(c, t)| {
            json!({
                "policy": c.policy, "task": c.task, "method": c.method.name(),
                "sigma": t.choice.sigma, "step": t.choice.step_kind(),
                "step_size": t.choice.step_size(), "batch": t.choice.batch, "score": t.score,
                "grid": t.tried.iter()
                    .map(|(k, s)| json!([k.sigma, k.step_kind(), k.step_size(), k.batch, s]))
                    .collect::<Vec<_>>(),
            })
        })
        .collect();
    let runs_json: serde_json::Map<String, Value> = runs
        .iter()
        .map(|(n, o)| {
            (
                n.clone(),
                json!({
                    "diverged": o.diverged,
                    "final_gap": o.final_gap(),
                    "interrupted": o.interrupted,
                }),
            )
        })
        .collect();
    json!({
        "command": "compare",
        "options": opts,
        "policies": opts.policies,
        "tasks": opts.tasks,
        "methods": opts.methods.iter().map(|e| e.name()).collect::<Vec<_>>(),
        "seeds": (0..opts.seeds as u64).collect::<Vec<_>>(),
        "rollouts": opts.rollouts,
        "tuning": {
            "seeds": (0..opts.tune_seeds as u64).map(|s| TUNING_SEED_BASE + s).collect::<Vec<_>>(),
            "rollouts": tune_budget,
            "score": "median over tuning seeds of log10 of the final gap at the tuning budget; any divergence fails",
            "diverged_gap": DIVERGED_GAP,
            "results": tuning_json,
        },
        "settings": settings_json,
        "runs": runs_json,
        "interrupted": interrupted.map(|s| s.name()),
        "tuning_complete": tuning_complete,
        "finished": configs.iter().zip(finished)
            .filter(|(_, d)| **d).map(|(c, _)| c.name()).collect::<Vec<_>>(),
    })
}

/// Topic prefix of the median learning curves of a compare log:
/// `/median/{policy}/{task}/{method}`, one [`MedianRecord`] per update.
pub const MEDIAN_TOPIC_PREFIX: &str = "/median";

/// One point of the median learning curve of a configuration over its
/// seeds (the curve of Fig. 4), the message of
/// `/median/{policy}/{task}/{method}`, logged at `iteration × 1 s` like
/// the runs' iteration records. A value that is not finite (a quantile
/// touching a diverged run, log₁₀ of 0 rollouts) is left out of the message,
/// as in the standard records (see [`records`](motorskill_log::records)).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MedianRecord {
    /// Update index.
    pub iteration: u64,
    /// Rollouts used by then.
    pub rollouts: u64,
    /// Seeds of the configuration.
    pub seeds: usize,
    /// Seeds counted as +∞ here (diverged, or ended earlier).
    pub failed: usize,
    /// Median over the seeds of the normalised gap.
    #[serde(skip_serializing_if = "non_finite")]
    pub gap: f64,
    /// Lower quartile of the gap.
    #[serde(skip_serializing_if = "non_finite")]
    pub gap_q25: f64,
    /// Upper quartile of the gap.
    #[serde(skip_serializing_if = "non_finite")]
    pub gap_q75: f64,
    /// log₁₀ of `rollouts`, for a log-log plot.
    #[serde(skip_serializing_if = "non_finite")]
    pub log10_rollouts: f64,
    /// log₁₀ of `gap`.
    #[serde(skip_serializing_if = "non_finite")]
    pub log10_gap: f64,
    /// log₁₀ of `gap_q25`.
    #[serde(skip_serializing_if = "non_finite")]
    pub log10_gap_q25: f64,
    /// log₁₀ of `gap_q75`.
    #[serde(skip_serializing_if = "non_finite")]
    pub log10_gap_q75: f64,
}

fn non_finite(x: &f64) -> bool {
    !x.is_finite()
}

impl MedianRecord {
    fn new(seeds: usize, p: &GapQuartiles) -> Self {
        MedianRecord {
            iteration: p.iteration,
            rollouts: p.rollouts,
            seeds,
            failed: p.failed,
            gap: p.median,
            gap_q25: p.q25,
            gap_q75: p.q75,
            // At iteration 0 (no rollouts yet) the point sits at 1 rollout,
            // where a logarithmic axis starts.
            log10_rollouts: (p.rollouts.max(1) as f64).log10(),
            log10_gap: p.median.log10(),
            log10_gap_q25: p.q25.log10(),
            log10_gap_q75: p.q75.log10(),
        }
    }
}

impl LogMessage for MedianRecord {
    const SCHEMA_NAME: &'static str = "motorskill.MedianRecord";
    fn json_schema() -> Value {
        let count = |d: &str| json!({ "type": "integer", "minimum": 0, "description": d });
        let number = |d: &str| json!({ "type": "number", "description": d });
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "Median and quartiles over the seeds of the normalised gap at one update",
            "type": "object",
            "properties": {
                "iteration": count("Update index"),
                "rollouts": count("Rollouts used by then"),
                "seeds": count("Seeds of the configuration"),
                "failed": count("Seeds counted as +inf here (diverged or ended)"),
                "gap": number("Median of the normalised gap (absent when infinite)"),
                "gap_q25": number("Lower quartile of the gap"),
                "gap_q75": number("Upper quartile of the gap"),
                "log10_rollouts": number("log10 of rollouts (of 1 at iteration 0, where no rollout is used yet)"),
                "log10_gap": number("log10 of the median gap"),
                "log10_gap_q25": number("log10 of the lower quartile"),
                "log10_gap_q75": number("log10 of the upper quartile")
            },
            "required": ["iteration", "rollouts", "seeds", "failed"]
        })
    }
}

/// Writes `compare.mcap`: the metadata (`config`) holds the whole
/// comparison's settings, the tuning and the per-run outcome, the metadata
/// `results` the totals and the results table (`results`); run
/// `{policy}/{task}/{method}/seed{n}` holds the iteration channel and the
/// final noise-free movement (not for diverged runs);
/// `/median/{policy}/{task}/{method}` the median curve over the seeds
/// (`medians`: configuration name, seeds, points); runs
/// `{policy}/{task}/{initial,analytic,optimum}` hold the movements of θ0, of
/// the paper's analytic optimum and of the exact θ*.
///
/// Messages are written in log-time order: every run's (and median's)
/// record of update 0, then of update 1, …, then all movements together on
/// the movement clock, step by step.
pub(super) fn write_log(
    path: &Path,
    meta: &Value,
    results: &Value,
    tasks: &[(PolicyKind, TaskKind, BenchmarkTask)],
    runs: &[(String, Outcome)],
    medians: &[(String, usize, Vec<GapQuartiles>)],
) -> Result<()> {
    let mut log = RunLog::create(path, meta, env!("CARGO_PKG_VERSION"))?;
    log.set_results(results);
    // Learning clock: (iteration, order) → what to write there.
    enum Entry<'a> {
        Run(&'a str, &'a IterationRecord),
        Median(ChannelId, MedianRecord),
    }
    let mut entries: Vec<(u64, Entry<'_>)> = Vec::new();
    for (name, o) in runs {
        entries.extend(o.records.iter().map(|r| (r.iteration, Entry::Run(name, r))));
    }
    for (name, seeds, points) in medians {
        let ch = log.add_channel_for::<MedianRecord>(&format!("{MEDIAN_TOPIC_PREFIX}/{name}"))?;
        entries.extend(
            points
                .iter()
                .map(|p| (p.iteration, Entry::Median(ch, MedianRecord::new(*seeds, p)))),
        );
    }
    // Stable: within an update, runs in order, then the medians.
    entries.sort_by_key(|e| e.0);
    for (iteration, entry) in &entries {
        match entry {
            Entry::Run(name, r) => log.log_iteration_in(name, r)?,
            Entry::Median(ch, m) => log.write_learning(*ch, *iteration, m)?,
        }
    }
    // Movement clock: every movement from its start, interleaved.
    let mut movements: Vec<(String, TrajectoryRecord)> = Vec::new();
    for (p, t, task) in tasks {
        let bench = task.benchmark();
        let opt = task.optimum();
        let prefix = format!("{p}/{t}");
        movements.push((
            format!("{prefix}/initial"),
            TrajectoryRecord::from_movement(&bench.movement(&opt.theta0)?),
        ));
        movements.push((
            format!("{prefix}/analytic"),
            TrajectoryRecord::from_movement(&bench.analytic_movement()),
        ));
        movements.push((
            format!("{prefix}/optimum"),
            TrajectoryRecord::from_movement(&bench.movement(&opt.theta_star)?),
        ));
    }
    for (name, o) in runs {
        let (p, t) = name_policy_task(name);
        if !o.diverged
            && let Some(last) = o.records.last()
            && let Some((_, _, task)) = tasks
                .iter()
                .find(|(pp, tt, _)| pp.name() == p && tt.name() == t)
        {
            let m = task.benchmark().movement(&last.theta)?;
            movements.push((name.clone(), TrajectoryRecord::from_movement(&m)));
        }
    }
    let movements: Vec<(&str, &TrajectoryRecord)> =
        movements.iter().map(|(n, m)| (n.as_str(), m)).collect();
    log.log_trajectories_in(&movements)?;
    log.finish()?;
    Ok(())
}

fn name_policy_task(name: &str) -> (&str, &str) {
    let mut it = name.split('/');
    (it.next().unwrap_or(""), it.next().unwrap_or(""))
}
