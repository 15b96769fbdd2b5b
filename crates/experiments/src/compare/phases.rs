//! The phases of a comparison, shared by the unsharded run, its shards and
//! their merge: the choice of every configuration's settings ([`choose`],
//! the grid search or the tuned table), the evaluation runs ([`evaluate`]),
//! the outputs ([`write_outputs`]), and the output folder's staging
//! ([`stage`], [`Staged::install`]).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use motorskill_estimators::learn::MethodParams;
use motorskill_io::install::{FolderLock, install_files};
use motorskill_io::output::write_atomic;
use motorskill_io::signals::Signal;
use motorskill_log::{IterationRecord, read_log};
use motorskill_plot::figures_from_log;
use motorskill_plot::from_log::{GapQuartiles, gap_quartiles};
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{PolicyKind, TaskKind};
use rayon::prelude::*;
use serde_json::json;

use super::folder::{is_compare_output, prepare_out};
use super::log;
use super::plan::Plan;
use crate::runs::{CompareOptions, Config, Outcome, Progress, run_one, run_settings, task_of};
use crate::settings::tuned;
use crate::table::{Row, results_csv, results_md, row_of, tuning_rs};
use crate::tuning::{TUNING_SEED_BASE, Tuned, arms_of, first_points, tune};

/// Writes a comparison's (or a shard's, or a merge's) files with `write`
/// into a staging directory inside `out` (created if missing; removed again,
/// with the staging directory, on failure). The files reach `out` only with
/// [`Staged::install`].
pub(crate) fn stage(
    out: &Path,
    write: impl FnOnce(&Path) -> Result<(Vec<PathBuf>, Summary)>,
) -> Result<Staged> {
    let (created, staging, lock) = prepare_out(out)?;
    // A second signal ends compare at once: the staging folder goes with it,
    // and the output folder if this run created it and it is still empty
    // (registered in `prepare_out` before the locks, so they go first).
    let cleanup = motorskill_io::signals::register_cleanup(staging.path());
    match write(staging.path()) {
        Ok((files, summary)) => Ok(Staged {
            summary,
            files,
            staging,
            cleanup,
            out: out.to_path_buf(),
            _lock: lock,
        }),
        Err(e) => {
            drop(staging);
            drop(lock);
            if created {
                let _ = std::fs::remove_dir(out);
            }
            Err(e)
        }
    }
}

/// What a comparison reports when it is done.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// `results.md`, the markdown table of the results.
    pub markdown: String,
    /// Rollouts of the tuning runs.
    pub tune_rollouts: u64,
    /// Rollouts of the evaluation runs.
    pub eval_rollouts: u64,
    /// Wall-clock time of tuning and evaluation, s.
    pub elapsed_s: f64,
    /// The signal that stopped the comparison, if one did.
    pub interrupted: Option<Signal>,
    /// Configurations finished (every seed ran its whole budget), of
    /// [`Summary::configurations`].
    pub finished: usize,
    /// Configurations compared.
    pub configurations: usize,
}

/// A finished comparison whose files wait in a staging directory inside the
/// output directory (removed when dropped).
#[derive(Debug)]
pub struct Staged {
    /// The report.
    pub summary: Summary,
    files: Vec<PathBuf>,
    staging: tempfile::TempDir,
    cleanup: motorskill_io::signals::CleanupToken,
    out: PathBuf,
    _lock: FolderLock,
}

impl Staged {
    /// Moves every output file from the staging directory into the output
    /// directory. A complete comparison replaces an earlier one as a whole:
    /// the outputs of the earlier run that this one does not write (figures
    /// of a policy not compared now, `.partial` files) are removed. A
    /// comparison stopped by a signal never replaces a file of an earlier
    /// run: what it kept goes beside it as `NAME.partial.EXT`
    /// ([`motorskill_io::output::partial_path`]). Only regular files are renamed
    /// over.
    pub fn install(self) -> Result<()> {
        let partial = self.summary.interrupted.is_some();
        let names: Vec<std::ffi::OsString> = self
            .files
            .iter()
            .map(|f| f.file_name().unwrap_or_default().to_os_string())
            .collect();
        let mut stale = Vec::new();
        if !partial {
            let entries = std::fs::read_dir(&self.out)
                .with_context(|| format!("cannot read output directory {}", self.out.display()))?;
            for e in entries.flatten() {
                let name = e.file_name();
                let s = name.to_string_lossy();
                let old = !s.starts_with('.') && is_compare_output(&s) && !names.contains(&name);
                if old && e.file_type().is_ok_and(|t| t.is_file()) {
                    stale.push(e.path());
                }
            }
        }
        // One step: a destination that cannot be written changes nothing.
        let aside = self.staging.path().join(".replaced");
        install_files(&self.out, &self.files, partial, &stale, &aside)?;
        motorskill_io::signals::forget_cleanup(self.cleanup);
        drop(self.staging);
        Ok(())
    }
}

/// The benchmark task of every (policy, task) pair compared.
pub(crate) type Tasks = [(PolicyKind, TaskKind, BenchmarkTask)];

/// The evaluation runs of a comparison, gathered in the fixed order of
/// (configuration, seed).
pub(crate) struct Evaluation {
    /// Every run with records, named `{policy}/{task}/{method}/seed{n}`.
    runs: Vec<(String, Outcome)>,
    /// The outcomes of each configuration, by seed.
    per_cfg: Vec<Vec<Outcome>>,
    /// Per configuration: every seed ran its whole budget. Only finished
    /// configurations enter the table, the medians and the figures.
    finished: Vec<bool>,
}

/// What the outputs of a comparison are written from.
pub(crate) struct Results<'a> {
    /// σ, step rule and batch of every configuration.
    pub(crate) tuned: &'a [Tuned],
    /// Every evaluation run.
    pub(crate) eval: &'a Evaluation,
    /// Rollouts of the tuning runs.
    pub(crate) tune_rollouts: u64,
    /// Whether the grid search ran to its end.
    pub(crate) tuning_complete: bool,
    /// The signal that stopped the comparison, if one did.
    pub(crate) interrupted: Option<Signal>,
    /// Wall-clock time of tuning and evaluation, s.
    pub(crate) elapsed_s: f64,
}

/// Writes the outputs of a comparison into `staging`: the log, the results
/// table (CSV and markdown), `tuning.rs` when the search was complete, and
/// the figures drawn from the log. The unsharded comparison and
/// `motorskill merge` both write with it, so a merged sweep's files are those of
/// the comparison run in one process.
pub(crate) fn write_outputs(
    opts: &CompareOptions,
    plan: &Plan,
    res: &Results<'_>,
    staging: &Path,
) -> Result<(Vec<PathBuf>, Summary)> {
    let Plan {
        configs,
        tasks,
        tune_budget,
    } = plan;
    let (tuned, eval) = (res.tuned, res.eval);
    let eval_rollouts: u64 = eval.runs.iter().map(|(_, o)| o.rollouts).sum();
    let meta = log::metadata(&log::Metadata {
        opts,
        configs,
        tuned,
        runs: &eval.runs,
        finished: &eval.finished,
        tune_budget: *tune_budget,
        interrupted: res.interrupted,
        tuning_complete: res.tuning_complete,
    });
    let rows: Vec<Row> = configs
        .iter()
        .zip(tuned)
        .zip(&eval.per_cfg)
        .zip(&eval.finished)
        .filter(|(_, done)| **done)
        .map(|(((c, t), o), _)| row_of(*c, t.choice, o))
        .collect();
    let md = results_md(&rows, opts.seeds, opts.rollouts);
    // The metadata record `results`: the totals and the results table.
    let results = json!({
        "tune_rollouts": res.tune_rollouts,
        "eval_rollouts": eval_rollouts,
        "elapsed_s": res.elapsed_s,
        "results_csv": results_csv(&rows),
        "results_md": md,
    });
    let mcap_path = staging.join("compare.mcap");
    log::write_log(
        &mcap_path,
        &meta,
        &results,
        tasks,
        &eval.runs,
        &medians_of(configs, eval),
    )?;
    let mut files = vec![mcap_path.clone()];
    let mut texts = vec![
        ("results.csv", results_csv(&rows)),
        ("results.md", md.clone()),
    ];
    if res.tuning_complete {
        texts.push((
            "tuning.rs",
            tuning_table(opts, configs, tuned, *tune_budget),
        ));
    }
    for (name, text) in texts {
        let p = staging.join(name);
        write_atomic(&p, text.as_bytes())?;
        files.push(p);
    }
    if eval.finished.iter().any(|d| *d) {
        let contents = read_log(&mcap_path)?;
        files.extend(figures_from_log(&contents, staging)?);
    }
    Ok((
        files,
        Summary {
            markdown: md,
            tune_rollouts: res.tune_rollouts,
            eval_rollouts,
            elapsed_s: res.elapsed_s,
            interrupted: res.interrupted,
            finished: eval.finished.iter().filter(|d| **d).count(),
            configurations: configs.len(),
        },
    ))
}

/// The progress bar over every rollout the comparison plans (grid
/// extensions and M are not counted in advance; the bar may overrun a
/// little).
pub(crate) fn progress_for(
    opts: &CompareOptions,
    configs: &[Config],
    tune_budget: usize,
) -> Progress {
    let eval_total = (configs.len() * opts.seeds * opts.rollouts) as u64;
    let tune_points: u64 = arms_of(opts, configs)
        .iter()
        .map(|arm| first_points(opts, arm).len() as u64 + 2)
        .sum();
    let tune_total = tune_points * opts.tune_seeds as u64 * tune_budget as u64;
    Progress::new(eval_total + tune_total)
}

/// σ, step rule and batch of every configuration: the grid search on the
/// tuning seeds, or with `--tune-seeds 0` the tuned table (σ overridden by
/// `--sigma`).
pub(crate) fn choose(
    opts: &CompareOptions,
    tasks: &Tasks,
    configs: &[Config],
    tune_budget: usize,
    progress: &Progress,
) -> Result<Vec<Tuned>> {
    if opts.tune_seeds > 0 {
        return tune(opts, tasks, configs, tune_budget, progress);
    }
    Ok(configs
        .iter()
        .map(|c| {
            let t = tuned(c.policy, c.task, c.method);
            Tuned {
                choice: MethodParams {
                    sigma: opts.sigma.unwrap_or(t.sigma),
                    ..t
                },
                score: f64::NAN,
                tried: Vec::new(),
            }
        })
        .collect())
}

/// Every evaluation run of a comparison, (configuration index, seed), in
/// the fixed order of the results.
pub(crate) fn jobs_of(opts: &CompareOptions, configs: &[Config]) -> Vec<(usize, u64)> {
    (0..configs.len())
        .flat_map(|i| (0..opts.seeds as u64).map(move |s| (i, s)))
        .collect()
}

/// Runs the evaluation `jobs` (configuration index, seed) with their chosen
/// settings (`tuned`, by configuration index), in parallel, gathered in the
/// order of `jobs`.
pub(crate) fn evaluate(
    opts: &CompareOptions,
    tasks: &Tasks,
    configs: &[Config],
    tuned: &[Tuned],
    jobs: &[(usize, u64)],
    progress: &Progress,
) -> Result<Vec<Outcome>> {
    jobs.par_iter()
        .map(|&(i, seed)| {
            let cfg = configs[i];
            let settings = run_settings(opts, cfg, Some(tuned[i].choice), seed, opts.rollouts)?;
            run_one(task_of(tasks, cfg), &settings, progress)
        })
        .collect()
}

impl Evaluation {
    /// The evaluation of every configuration from the outcomes of
    /// [`jobs_of`], in its order.
    pub(crate) fn gather(
        opts: &CompareOptions,
        configs: &[Config],
        outcomes: Vec<Outcome>,
    ) -> Self {
        let jobs = jobs_of(opts, configs);
        let mut runs: Vec<(String, Outcome)> = Vec::with_capacity(jobs.len());
        let mut per_cfg: Vec<Vec<Outcome>> = vec![Vec::new(); configs.len()];
        for (&(i, seed), o) in jobs.iter().zip(outcomes) {
            if !o.records.is_empty() {
                runs.push((format!("{}/seed{seed}", configs[i].name()), o.clone()));
            }
            per_cfg[i].push(o);
        }
        let finished = per_cfg
            .iter()
            .map(|o| o.iter().all(|o| !o.interrupted))
            .collect();
        Evaluation {
            runs,
            per_cfg,
            finished,
        }
    }
}

/// The median curve (gap quartiles over the seeds) of every finished
/// configuration: (name, seeds, points).
fn medians_of(configs: &[Config], eval: &Evaluation) -> Vec<(String, usize, Vec<GapQuartiles>)> {
    configs
        .iter()
        .zip(&eval.per_cfg)
        .zip(&eval.finished)
        .filter(|(_, done)| **done)
        .map(|((c, o), _)| {
            let runs: Vec<(&[IterationRecord], bool)> = o
                .iter()
                .map(|o| (o.records.as_slice(), o.diverged))
                .collect();
            (c.name(), o.len(), gap_quartiles(&runs))
        })
        .collect()
}

/// `tuning.rs`: the tuned table in the format of `crates/sim/src/tuned.rs`.
fn tuning_table(
    opts: &CompareOptions,
    configs: &[Config],
    tuned: &[Tuned],
    tune_budget: usize,
) -> String {
    tuning_rs(
        configs,
        &tuned.iter().map(|t| t.choice).collect::<Vec<_>>(),
        &format!(
            "`motorskill compare` ({} tuning seeds from {TUNING_SEED_BASE}, {tune_budget} rollouts each)",
            opts.tune_seeds
        ),
    )
}
