//! `compare --shard K/N`: one share of a comparison's work units, run in
//! its own process, and the files it leaves for `motorskill merge`.
//!
//! # Work units
//! With tuning (`--tune-seeds` > 0) a unit is one configuration: its grid
//! search on the tuning seeds and then its evaluation seeds. The search of a
//! configuration depends only on that configuration (every grid point is
//! scored on its own, the extensions and refinements follow from its own
//! scores), and its evaluation needs its winner, so the two phases stay in
//! one process and no shard waits for another: one job array, then the
//! merge. Without tuning (`--tune-seeds 0`, the tuned table) a unit is one
//! (configuration, seed) run. Units are shared out by their planned
//! rollouts ([`plan`](crate::shard::plan)).
//!
//! # Files (into `--out DIR`)
//! A finished shard writes `shard.json` (the options, its share, its units,
//! its totals and the data file's size and CRC-32), `shard.bin` (every tuning
//! result and run outcome, exactly) and `compare.mcap` (its own runs'
//! channels, with the metadata `config` of its configurations and `shard`).
//! A shard stopped by a signal writes only its log (as
//! `compare.partial.mcap` beside an earlier one) and no manifest: run it
//! again. Re-running a finished shard writes the same files again.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

use anyhow::{Result, bail};
use motorskill_estimators::learn::{MethodKind, MethodParams, StepKind};
use motorskill_log::IterationRecord;
use serde::{Deserialize, Serialize};
use serde_json::json;

use super::log;
use super::phases::{Summary, choose, evaluate};
use super::plan::{Plan, prepare};
use crate::runs::{CompareOptions, Config, Outcome, Progress};
use crate::shard::{Manifest, Shard, check_count, write_shard};
use crate::tuning::{Tuned, arms_of, batch_grid, first_points, tune};

/// Checks that the comparison `opts` can be split into `count` shards
/// (its options valid, at least one work unit per shard), as each shard
/// and the merge will check it.
pub fn check_shards(opts: &CompareOptions, count: usize) -> Result<()> {
    let plan = prepare(opts)?;
    Share::of(opts, &plan, Shard { index: 0, count })?;
    Ok(())
}

/// One work unit of a comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Unit {
    /// A configuration (by index): its grid search and every seed.
    Config(usize),
    /// One seed of a configuration (by index), with `--tune-seeds 0`.
    Run(usize, u64),
}

impl Unit {
    /// `{policy}/{task}/{method}`, or with `/seed{n}` for a run.
    pub(super) fn name(self, configs: &[Config]) -> String {
        match self {
            Unit::Config(i) => configs[i].name(),
            Unit::Run(i, s) => format!("{}/seed{s}", configs[i].name()),
        }
    }
}

/// Every work unit of a comparison, in order, with its planned rollouts.
pub(super) fn units(opts: &CompareOptions, plan: &Plan) -> Vec<(Unit, u64)> {
    let seeds = opts.seeds as u64;
    let eval = opts.rollouts as u64;
    if opts.tune_seeds == 0 {
        return (0..plan.configs.len())
            .flat_map(|i| (0..seeds).map(move |s| (Unit::Run(i, s), eval)))
            .collect();
    }
    let per_point = opts.tune_seeds as u64 * plan.tune_budget as u64;
    plan.configs
        .iter()
        .enumerate()
        .map(|(i, c)| {
            // The first stage and the refinements of every line, and the
            // batch grid (the extensions are not known in advance).
            let mut points: u64 = arms_of(opts, &[*c])
                .iter()
                .map(|arm| first_points(opts, arm).len() as u64 + 2)
                .sum();
            if opts.batch.is_none() {
                points += batch_grid(c.method).len() as u64;
            }
            let cost = points
                .saturating_mul(per_point)
                .saturating_add(seeds.saturating_mul(eval));
            (Unit::Config(i), cost)
        })
        .collect()
}

/// The units of every share of a comparison split into `count` shards.
pub(super) fn shares(opts: &CompareOptions, plan: &Plan, count: usize) -> Vec<Vec<Unit>> {
    let units = units(opts, plan);
    let costs: Vec<u64> = units.iter().map(|u| u.1).collect();
    crate::shard::plan(&costs, count)
        .into_iter()
        .map(|s| s.into_iter().map(|u| units[u].0).collect())
        .collect()
}

/// This process's share of a comparison.
#[derive(Debug, Clone)]
pub(crate) struct Share {
    shard: Shard,
    units: Vec<Unit>,
    rollouts: u64,
}

impl Share {
    /// Shard `shard` of the comparison `plan`; refuses more shards than
    /// units.
    pub(crate) fn of(opts: &CompareOptions, plan: &Plan, shard: Shard) -> Result<Self> {
        let all = units(opts, plan);
        let what = if opts.tune_seeds == 0 {
            "one per configuration and seed"
        } else {
            "one per configuration"
        };
        check_count(shard, all.len(), what)?;
        let costs: Vec<u64> = all.iter().map(|u| u.1).collect();
        let mine = &crate::shard::plan(&costs, shard.count)[shard.index];
        Ok(Share {
            shard,
            units: mine.iter().map(|&u| all[u].0).collect(),
            rollouts: mine.iter().map(|&u| all[u].1).sum(),
        })
    }
}

/// Runs a share: the grid search of its configurations, its evaluation runs,
/// and its files (see the module's documentation) in `staging`.
pub(crate) fn run_share(
    opts: &CompareOptions,
    plan: &Plan,
    share: &Share,
    staging: &Path,
) -> Result<(Vec<PathBuf>, Summary)> {
    let start = Instant::now();
    // The configurations this share touches (global indices, in order) and
    // its evaluation jobs (global configuration index, seed).
    let mut cfgs: Vec<usize> = Vec::new();
    let mut jobs: Vec<(usize, u64)> = Vec::new();
    for u in &share.units {
        match *u {
            Unit::Config(i) => {
                cfgs.push(i);
                jobs.extend((0..opts.seeds as u64).map(|s| (i, s)));
            }
            Unit::Run(i, s) => {
                if !cfgs.contains(&i) {
                    cfgs.push(i);
                }
                jobs.push((i, s));
            }
        }
    }
    let configs: Vec<Config> = cfgs.iter().map(|&i| plan.configs[i]).collect();
    let local = |i: usize| {
        cfgs.iter()
            .position(|&c| c == i)
            .expect("own configuration")
    };
    let local_jobs: Vec<(usize, u64)> = jobs.iter().map(|&(i, s)| (local(i), s)).collect();
    let progress = Progress::new(share.rollouts);
    progress.bar.set_message("tuning");
    let tuned = if opts.tune_seeds > 0 {
        tune(opts, &plan.tasks, &configs, plan.tune_budget, &progress)?
    } else {
        choose(opts, &plan.tasks, &configs, plan.tune_budget, &progress)?
    };
    let tune_rollouts = progress.done.load(Ordering::Relaxed);
    let tuning_complete = motorskill_io::signals::received().is_none();
    progress.bar.set_message("comparing");
    let outcomes = evaluate(opts, &plan.tasks, &configs, &tuned, &local_jobs, &progress)?;
    progress.bar.finish_and_clear();
    let interrupted = motorskill_io::signals::received();
    let elapsed_s = start.elapsed().as_secs_f64();
    let runs: Vec<(String, Outcome)> = local_jobs
        .iter()
        .zip(&outcomes)
        .filter(|(_, o)| !o.records.is_empty())
        .map(|(&(i, s), o)| (format!("{}/seed{s}", configs[i].name()), o.clone()))
        .collect();
    let eval_rollouts: u64 = outcomes.iter().map(|o| o.rollouts).sum();
    let names: Vec<String> = share.units.iter().map(|u| u.name(&plan.configs)).collect();
    // The shard's own log: its runs, its configurations' settings and tuning.
    let finished: Vec<bool> = (0..configs.len())
        .map(|c| {
            local_jobs
                .iter()
                .zip(&outcomes)
                .all(|(j, o)| j.0 != c || !o.interrupted)
        })
        .collect();
    let mut meta = log::metadata(&log::Metadata {
        opts,
        configs: &configs,
        tuned: &tuned,
        runs: &runs,
        finished: &finished,
        tune_budget: plan.tune_budget,
        interrupted,
        tuning_complete,
    });
    meta["shard"] =
        json!({ "index": share.shard.index, "count": share.shard.count, "units": names });
    let results = json!({
        "tune_rollouts": tune_rollouts,
        "eval_rollouts": eval_rollouts,
        "elapsed_s": elapsed_s,
    });
    let mcap = staging.join("compare.mcap");
    log::write_log(&mcap, &meta, &results, &plan.tasks, &runs, &[])?;
    let mut files = vec![mcap];
    let complete = interrupted.is_none() && outcomes.iter().all(|o| !o.interrupted);
    if complete {
        let data = ShardData {
            tuned: if opts.tune_seeds > 0 {
                cfgs.iter()
                    .zip(&tuned)
                    .map(|(&i, t)| TunedData::of(i, t))
                    .collect::<Result<_>>()?
            } else {
                Vec::new()
            },
            runs: jobs
                .iter()
                .zip(&outcomes)
                .map(|(&(i, s), o)| RunData::of(i, s, o))
                .collect(),
        };
        let manifest = Manifest::new(
            "compare",
            share.shard,
            opts,
            names.clone(),
            json!({ "tune_rollouts": tune_rollouts, "eval_rollouts": eval_rollouts }),
            elapsed_s,
        )?;
        files.extend(write_shard(staging, manifest, &data)?);
    }
    let mut md = format!(
        "shard {} of the comparison: {} of its work units; join the shards with `motorskill merge`\n\n| unit | runs | median final gap |\n|---|---|---|\n",
        share.shard,
        names.len(),
    );
    for (u, name) in share.units.iter().zip(&names) {
        let mut finals: Vec<f64> = jobs
            .iter()
            .zip(&outcomes)
            .filter(|((i, s), _)| match *u {
                Unit::Config(c) => *i == c,
                Unit::Run(c, seed) => *i == c && *s == seed,
            })
            .map(|(_, o)| o.final_gap())
            .collect();
        finals.sort_by(f64::total_cmp);
        let median = motorskill_sim::results::quantile(&finals, 0.5);
        let _ = writeln!(md, "| {name} | {} | {median:.3e} |", finals.len());
    }
    Ok((
        files,
        Summary {
            markdown: md,
            tune_rollouts,
            eval_rollouts,
            elapsed_s,
            interrupted,
            finished: finished.iter().filter(|d| **d).count(),
            configurations: configs.len(),
        },
    ))
}

/// The exact results of a shard (`shard.bin`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct ShardData {
    /// The grid search of each of its configurations (with tuning).
    pub(super) tuned: Vec<TunedData>,
    /// Every evaluation run.
    pub(super) runs: Vec<RunData>,
}

/// A method's tuned σ, step rule and batch.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub(super) struct ChoiceData {
    sigma: f64,
    step: Option<(StepKind, f64)>,
    batch: Option<usize>,
}

impl ChoiceData {
    /// The data of a grid point; refuses one the search cannot have made
    /// (it carries only σ, a step rule and M).
    fn of(p: &MethodParams) -> Result<Self> {
        let d = ChoiceData {
            sigma: p.sigma,
            step: p.step_kind().zip(p.step_size()),
            batch: p.batch,
        };
        if d.params(p.method) != *p {
            bail!("internal: {p:?} is not a grid point of the search");
        }
        Ok(d)
    }

    /// The grid point, as the search builds it.
    pub(super) fn params(self, method: MethodKind) -> MethodParams {
        let mut p = MethodParams::new(method, self.sigma);
        if let Some((kind, size)) = self.step {
            p = p.with_step(kind.rule(size));
        }
        p.batch = self.batch;
        p
    }
}

/// The grid search of one configuration.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct TunedData {
    /// The configuration's index.
    pub(super) config: usize,
    choice: ChoiceData,
    score: f64,
    tried: Vec<(ChoiceData, f64)>,
}

impl TunedData {
    fn of(config: usize, t: &Tuned) -> Result<Self> {
        Ok(TunedData {
            config,
            choice: ChoiceData::of(&t.choice)?,
            score: t.score,
            tried: t
                .tried
                .iter()
                .map(|(p, s)| Ok((ChoiceData::of(p)?, *s)))
                .collect::<Result<_>>()?,
        })
    }

    /// The search's result for `method`.
    pub(super) fn tuned(&self, method: MethodKind) -> Tuned {
        Tuned {
            choice: self.choice.params(method),
            score: self.score,
            tried: self
                .tried
                .iter()
                .map(|(c, s)| (c.params(method), *s))
                .collect(),
        }
    }
}

/// One evaluation run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct RunData {
    /// The configuration's index.
    pub(super) config: usize,
    /// The seed.
    pub(super) seed: u64,
    records: Vec<RecordData>,
    diverged: bool,
    rollouts: u64,
}

impl RunData {
    fn of(config: usize, seed: u64, o: &Outcome) -> Self {
        RunData {
            config,
            seed,
            records: o.records.iter().map(RecordData::of).collect(),
            diverged: o.diverged,
            rollouts: o.rollouts,
        }
    }

    /// The run's outcome (a shard's runs all ran their whole budget).
    pub(super) fn outcome(&self) -> Outcome {
        Outcome {
            records: self.records.iter().map(RecordData::record).collect(),
            diverged: self.diverged,
            rollouts: self.rollouts,
            interrupted: false,
        }
    }
}

/// An [`IterationRecord`] with every field, finite or not (the record's
/// own serde form leaves non-finite numbers out, for JSON).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct RecordData {
    iteration: u64,
    rollouts: u64,
    steps: u64,
    noise_free_return: f64,
    gap: f64,
    gradient_norm: f64,
    step_size: f64,
    theta: Vec<f64>,
    extras: Vec<(String, f64)>,
}

impl RecordData {
    fn of(r: &IterationRecord) -> Self {
        let IterationRecord {
            iteration,
            rollouts,
            steps,
            noise_free_return,
            gap,
            gradient_norm,
            step_size,
            theta,
            extras,
        } = r;
        RecordData {
            iteration: *iteration,
            rollouts: *rollouts,
            steps: *steps,
            noise_free_return: *noise_free_return,
            gap: *gap,
            gradient_norm: *gradient_norm,
            step_size: *step_size,
            theta: theta.clone(),
            extras: extras.iter().map(|(k, v)| (k.clone(), *v)).collect(),
        }
    }

    fn record(&self) -> IterationRecord {
        IterationRecord {
            iteration: self.iteration,
            rollouts: self.rollouts,
            steps: self.steps,
            noise_free_return: self.noise_free_return,
            gap: self.gap,
            gradient_norm: self.gradient_norm,
            step_size: self.step_size,
            theta: self.theta.clone(),
            extras: self.extras.iter().cloned().collect(),
        }
    }
}
