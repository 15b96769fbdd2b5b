//! The comparison of Section 5.1 (Figs. 2–4), run by `motorskill compare`.
//!
//! Every method of `--methods` learns both tasks (reach, Eq. 51; via point,
//! Eq. 52) with both representations (DMP, splines), each from `--seeds`
//! seeds (0, 1, …) with a budget of `--rollouts` rollouts: by default the
//! paper's five estimators (`fd`, `reinforce`, `gpomdp`, `enac`, `enac-tv`,
//! Fig. 4) and the parameter-space methods that followed them (`cmaes`,
//! `pibb`, `power`, `pgpe`, their own figure beside Fig. 4).
//!
//! # Tuning
//! The paper chose each learning rate "manually … to maximize the performance
//! while not destabilizing the gradient descent", and "all other settings were
//! optimized in order to make each of these algorithms as good as possible"
//! (Section 5.1). Here a built-in grid search does it, per (policy, task,
//! method), on tuning seeds 1000, 1001, … that are disjoint from the
//! evaluation seeds, over
//!
//! * the exploration σ ∈ [`SIGMA_GRID`](crate::tuning::SIGMA_GRID) (unless `--sigma` fixes it; `fd` does
//!   not explore and keeps the first);
//! * the step rule: a fixed learning rate α for every method that has one
//!   (Eq. 11, Table 1; for eNAC θ ← θ + αw, Table 5; pgpe), and for the
//!   natural estimators also the KL bound ε of Eq. 35;
//! * its size: α on 10⁻⁷ … 10⁻¹ by decades, ε on 0.1 … 100 by decades; where
//!   the best decade lies on an edge, the grid is extended by one decade
//!   beyond it (up to three times, within 10⁻¹⁰ … 10² for α and 10⁻³ … 10⁶
//!   for ε); then the two neighbours 3·10^(k−1) and 3·10^k of the best
//!   decade 10^k are tried;
//! * for the parameter-space methods (cmaes, pibb, power, pgpe, more) only the
//!   initial exploration σ0, on the same kind of line: 10⁻² … 10 by decades,
//!   extended within 10⁻⁵ … 10³, then refined (pgpe's learning rate is
//!   dimensionless and stays at its default);
//! * last, the rollouts per update M of every method that takes it besides
//!   σ0: the winner is tried again with M ∈ {30, 60} (the paper's five) or
//!   M ∈ {8, 16} (pgpe, default 4), see
//!   [`batch_grid`](crate::tuning::batch_grid); a larger M wins only with a
//!   strictly better score (unless `--batch` fixes M).
//!
//! The score of a point is the median over the tuning seeds of log₁₀ of the
//! final gap at the tuning budget (`--tune-rollouts`, default the 1000
//! rollouts of `learn`, whose defaults this search sets); lower is better. A
//! point that diverges on any tuning seed (non-finite parameters or return,
//! or a gap above
//! [`DIVERGED_GAP`](motorskill_sim::results::DIVERGED_GAP)) fails outright. Ties go to the earlier σ
//! of the grid, then the rule listed first, then the smaller size.
//!
//! # Outputs (into `--out DIR`)
//! `results.csv`, `results.md` (also printed on stdout), `compare.mcap` (the
//! full log: metadata `config` with the whole comparison's settings, tuning
//! and per-run outcome; runs `{policy}/{task}/{method}/seed{n}` with the
//! iteration channel and the final movement; the median curve over the seeds
//! of each configuration, `/median/{policy}/{task}/{method}`
//! ([`MedianRecord`]: median and quartiles of the gap, the points of Fig. 4);
//! runs `{policy}/{task}/{initial,analytic,optimum}` with the reference
//! movements; written in log-time order, learning records first, movements
//! after them on the movement clock, see the [`log`](motorskill_log) module),
//! `tuning.rs` (the tuned table in the format
//! of `crates/sim/src/tuned.rs`), and the figures
//! `fig4_learning_curves` (the paper's five), `fig4b_parameter_space` (the
//! parameter-space methods with eNAC), `fig2_reach_{dmp,spline}` and
//! `fig3_via_{dmp,spline}` (SVG and PNG), drawn from the log by
//! [`motorskill_plot::figures_from_log`], exactly as `motorskill plot` does.
//! Everything is written into a hidden staging directory inside `DIR` and
//! moved into place only when complete. `DIR` must be new, empty, or hold
//! an earlier comparison's outputs, which a complete run replaces as a
//! whole (so figures of different runs never mix); a run stopped by a
//! signal keeps its finished configurations beside them as
//! `NAME.partial.EXT` (see [`run`]).
//!
//! # Reproducibility
//! Runs are spread over threads with rayon; every run is seeded, and results
//! are gathered in a fixed order, so all outputs are the same for any
//! `--threads`.
//!
//! A single run is in [`runs`](crate::runs), the grid search in
//! [`tuning`](crate::tuning), the results table and `tuning.rs` in
//! [`table`](crate::table).

mod folder;
mod log;

pub use log::{MEDIAN_TOPIC_PREFIX, MedianRecord};

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use motorskill_estimators::learn::{DEFAULT_BATCH, MethodParams, Problem, Task, rollout_rng};
use motorskill_io::install::{FolderLock, install_files};
use motorskill_io::limits::{
    MAX_BATCH, MAX_ROLLOUTS, MAX_SEEDS, MAX_SIGMA, MAX_SIZE, MIN_POSITIVE, check_batch_memory,
    check_count, check_range, check_threads, effective_threads,
};
use motorskill_io::output::write_atomic;
use motorskill_io::signals::Signal;
use motorskill_log::{IterationRecord, read_log};
use motorskill_plot::figures_from_log;
use motorskill_plot::from_log::{GapQuartiles, gap_quartiles};
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};
use rayon::prelude::*;
use serde_json::json;

pub use crate::runs::{CompareOptions, Config};
use crate::runs::{Outcome, Progress, run_one, run_settings, task_of};
use crate::settings::{DEFAULT_ROLLOUTS, LearnSettings, tuned};
use crate::table::{Row, results_csv, results_md, row_of, tuning_rs};
use crate::tuning::{TUNING_SEED_BASE, Tuned, arms_of, first_points, tune};
use folder::{is_compare_output, prepare_out};

/// Memory a comparison may spend on the iteration records it keeps (every
/// update of every run, for the table, the medians and the log).
const RECORD_MEMORY_BYTES: u64 = 2 << 30;

/// Refuses a comparison whose kept records (`records` updates of
/// `params` parameters) would need more than [`RECORD_MEMORY_BYTES`].
fn check_records(records: u64, params: usize) -> Result<()> {
    // The record, its θ, and room for a growing vector's doubling.
    let per = (std::mem::size_of::<IterationRecord>() + 8 * params) as u64 * 2;
    let need = records.saturating_mul(per);
    if need > RECORD_MEMORY_BYTES {
        bail!(
            "invalid options: compare keeps every update of every run, {records} updates need about {} MB, above the limit of {} MB (use fewer --rollouts, --seeds, --tune-seeds or methods)",
            need >> 20,
            RECORD_MEMORY_BYTES >> 20
        );
    }
    Ok(())
}

/// Checks the arguments before any work or output.
fn validate(opts: &CompareOptions) -> Result<()> {
    if opts.seeds == 0 {
        bail!("invalid --seeds 0: need at least one seed");
    }
    if opts.rollouts == 0 {
        bail!("invalid --rollouts 0: need a budget of at least one update");
    }
    if opts.tune_rollouts == Some(0) {
        bail!("invalid --tune-rollouts 0: need a budget of at least one update");
    }
    let batch = opts.batch.unwrap_or(DEFAULT_BATCH) as u64;
    check_count("batch", batch, 1, MAX_BATCH)?;
    check_count("rollouts", opts.rollouts as u64, 1, MAX_ROLLOUTS)?;
    if let Some(r) = opts.tune_rollouts {
        check_count("tune-rollouts", r as u64, 1, MAX_ROLLOUTS)?;
    }
    check_count("tune-seeds", opts.tune_seeds as u64, 0, MAX_SEEDS)?;
    if let Some(s) = opts.sigma {
        check_range("sigma", s, MIN_POSITIVE, MAX_SIGMA)?;
    }
    if let Some(d) = opts.fd_delta {
        check_range("fd-delta", d, MIN_POSITIVE, MAX_SIZE)?;
    }
    check_threads(opts.threads)?;
    if opts.policies.is_empty() || opts.tasks.is_empty() || opts.methods.is_empty() {
        bail!("nothing to compare: --policies, --tasks and --methods must not be empty");
    }
    if opts.seeds as u64 > TUNING_SEED_BASE {
        bail!(
            "invalid --seeds {}: at most {TUNING_SEED_BASE} (tuning seeds start there)",
            opts.seeds
        );
    }
    Ok(())
}

/// Runs the comparison: checks the options, tunes, evaluates and writes
/// every output into a staging directory inside `out` (created if missing;
/// removed again, with the staging directory, on failure). The files reach
/// `out` only with [`Staged::install`].
///
/// After SIGINT, SIGTERM or SIGHUP ([`motorskill_io::signals`], graceful mode from
/// the start) every run stops at its next update and no new run starts; the
/// comparison then writes what is finished: the configurations whose every
/// seed ran its whole budget (table, figures), the log with every run done
/// so far (a stopped run flagged `interrupted` in the metadata `runs`), and
/// `tuning.rs` only if the search itself was complete.
/// [`Summary::interrupted`] names the signal.
pub fn run(opts: &CompareOptions) -> Result<Staged> {
    motorskill_io::signals::graceful();
    validate(opts)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .context("cannot start the worker threads")?;
    // Configurations in a fixed order; settings checked before any output.
    let mut configs = Vec::new();
    for &policy in &opts.policies {
        for &task in &opts.tasks {
            for &method in &opts.methods {
                let c = Config {
                    policy,
                    task,
                    method,
                };
                if !configs.contains(&c) {
                    configs.push(c);
                }
            }
        }
    }
    let tune_budget = opts.tune_rollouts.unwrap_or(DEFAULT_ROLLOUTS);
    for c in &configs {
        run_settings(opts, *c, None, 0, opts.rollouts)?.learn_config()?;
        run_settings(opts, *c, None, 0, tune_budget)?.learn_config()?;
    }
    let mut tasks = Vec::new();
    for &p in &opts.policies {
        for &t in &opts.tasks {
            if !tasks.iter().any(|(pp, tt, _)| *pp == p && *tt == t) {
                tasks.push((p, t, BenchmarkTask::new(Benchmark::new(p, t)?)?));
            }
        }
    }
    // Budget checks that depend on the task (M versus K, budget versus M).
    // And the memory the kept records take: every update of every run.
    let mut records = 0u64;
    let mut params = 0;
    for c in &configs {
        let task = task_of(&tasks, *c);
        params = params.max(task.num_params());
        let mut per_update = [0u64; 2];
        for (m, budget) in per_update.iter_mut().zip([opts.rollouts, tune_budget]) {
            let s = run_settings(opts, *c, None, 0, budget)?;
            *m = check_run(&s, task).with_context(|| c.name())? as u64;
            // Every thread holds one batch at a time.
            check_batch_memory(
                "batch",
                *m,
                effective_threads(opts.threads),
                task.num_steps(),
                task.num_params(),
            )?;
        }
        records = records.saturating_add(
            (opts.seeds as u64).saturating_mul(opts.rollouts as u64 / per_update[0] + 1),
        );
        let points: u64 = arms_of(opts, &[*c])
            .iter()
            .map(|arm| first_points(opts, arm).len() as u64 + 2)
            .sum();
        records = records.saturating_add(
            points
                .saturating_mul(opts.tune_seeds as u64)
                .saturating_mul(tune_budget as u64 / per_update[1] + 1),
        );
    }
    check_records(records, params)?;
    let (created, staging, lock) = prepare_out(&opts.out)?;
    // A second signal ends compare at once: the staging folder goes with it,
    // and the output folder if this run created it and it is still empty
    // (registered in `prepare_out` before the locks, so they go first).
    let cleanup = motorskill_io::signals::register_cleanup(staging.path());
    let result = pool.install(|| compare_into(opts, &configs, &tasks, tune_budget, staging.path()));
    match result {
        Ok((files, summary)) => Ok(Staged {
            summary,
            files,
            staging,
            cleanup,
            out: opts.out.clone(),
            _lock: lock,
        }),
        Err(e) => {
            drop(staging);
            drop(lock);
            if created {
                let _ = std::fs::remove_dir(&opts.out);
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
type Tasks = [(PolicyKind, TaskKind, BenchmarkTask)];

/// The evaluation runs of a comparison, gathered in the fixed order of
/// (configuration, seed).
struct Evaluation {
    /// Every run with records, named `{policy}/{task}/{method}/seed{n}`.
    runs: Vec<(String, Outcome)>,
    /// The outcomes of each configuration, by seed.
    per_cfg: Vec<Vec<Outcome>>,
    /// Per configuration: every seed ran its whole budget. Only finished
    /// configurations enter the table, the medians and the figures.
    finished: Vec<bool>,
}

/// Does the comparison, writing every output file into `staging`; returns
/// their paths and the summary.
fn compare_into(
    opts: &CompareOptions,
    configs: &[Config],
    tasks: &Tasks,
    tune_budget: usize,
    staging: &Path,
) -> Result<(Vec<PathBuf>, Summary)> {
    let start = Instant::now();
    let progress = progress_for(opts, configs, tune_budget);
    progress.bar.set_message("tuning");
    let tuned = choose(opts, tasks, configs, tune_budget, &progress)?;
    let tune_rollouts = progress.done.load(Ordering::Relaxed);
    // A signal during the search leaves it incomplete: no `tuning.rs`, and
    // no evaluation run starts.
    let tuning_complete = motorskill_io::signals::received().is_none();
    progress.bar.set_message("comparing");
    let eval = evaluate(opts, tasks, configs, &tuned, &progress)?;
    progress.bar.finish_and_clear();
    let eval_rollouts: u64 = eval.runs.iter().map(|(_, o)| o.rollouts).sum();
    let elapsed = start.elapsed().as_secs_f64();
    let interrupted = motorskill_io::signals::received();
    let meta = log::metadata(&log::Metadata {
        opts,
        configs,
        tuned: &tuned,
        runs: &eval.runs,
        finished: &eval.finished,
        tune_budget,
        interrupted,
        tuning_complete,
    });
    let rows: Vec<Row> = configs
        .iter()
        .zip(&tuned)
        .zip(&eval.per_cfg)
        .zip(&eval.finished)
        .filter(|(_, done)| **done)
        .map(|(((c, t), o), _)| row_of(*c, t.choice, o))
        .collect();
    let md = results_md(&rows, opts.seeds, opts.rollouts);
    // The metadata record `results`: the totals and the results table.
    let results = json!({
        "tune_rollouts": tune_rollouts,
        "eval_rollouts": eval_rollouts,
        "elapsed_s": elapsed,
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
        &medians_of(configs, &eval),
    )?;
    let mut files = vec![mcap_path.clone()];
    let mut texts = vec![
        ("results.csv", results_csv(&rows)),
        ("results.md", md.clone()),
    ];
    if tuning_complete {
        texts.push((
            "tuning.rs",
            tuning_table(opts, configs, &tuned, tune_budget),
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
            tune_rollouts,
            eval_rollouts,
            elapsed_s: elapsed,
            interrupted,
            finished: eval.finished.iter().filter(|d| **d).count(),
            configurations: configs.len(),
        },
    ))
}

/// The progress bar over every rollout the comparison plans (grid
/// extensions and M are not counted in advance; the bar may overrun a
/// little).
fn progress_for(opts: &CompareOptions, configs: &[Config], tune_budget: usize) -> Progress {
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
fn choose(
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

/// Runs every (configuration, seed) with its chosen settings, in parallel,
/// gathered in a fixed order.
fn evaluate(
    opts: &CompareOptions,
    tasks: &Tasks,
    configs: &[Config],
    tuned: &[Tuned],
    progress: &Progress,
) -> Result<Evaluation> {
    let jobs: Vec<(usize, u64)> = (0..configs.len())
        .flat_map(|i| (0..opts.seeds as u64).map(move |s| (i, s)))
        .collect();
    let outcomes: Vec<Result<Outcome>> = jobs
        .par_iter()
        .map(|&(i, seed)| {
            let cfg = configs[i];
            let settings = run_settings(opts, cfg, Some(tuned[i].choice), seed, opts.rollouts)?;
            run_one(task_of(tasks, cfg), &settings, progress)
        })
        .collect();
    let mut runs: Vec<(String, Outcome)> = Vec::with_capacity(jobs.len());
    let mut per_cfg: Vec<Vec<Outcome>> = vec![Vec::new(); configs.len()];
    for (&(i, seed), o) in jobs.iter().zip(outcomes) {
        let o = o?;
        if !o.records.is_empty() {
            runs.push((format!("{}/seed{seed}", configs[i].name()), o.clone()));
        }
        per_cfg[i].push(o);
    }
    let finished = per_cfg
        .iter()
        .map(|o| o.iter().all(|o| !o.interrupted))
        .collect();
    Ok(Evaluation {
        runs,
        per_cfg,
        finished,
    })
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

/// The checks `learn` makes before its first rollout: the method's options
/// against the task, and the budget against its first update (asked of the
/// method as the loop asks it).
fn check_run(settings: &LearnSettings, task: &BenchmarkTask) -> Result<usize> {
    let mut method = settings.method(Some(task.num_steps()))?;
    method.check(&Problem {
        num_params: task.num_params(),
        num_steps: task.num_steps(),
        blocks: None,
    })?;
    let budget = settings.learn_config()?.budget;
    if budget == 0 {
        bail!("invalid option rollouts (budget): must be at least 1 rollout");
    }
    let mut rng = rollout_rng(0, 1, u32::MAX);
    let m = method
        .request(&task.initial_theta(), &mut rng)?
        .rollouts(task.num_params());
    if budget < m {
        bail!("invalid option rollouts (budget): {budget} rollouts do not cover one update of {m}");
    }
    Ok(m)
}
