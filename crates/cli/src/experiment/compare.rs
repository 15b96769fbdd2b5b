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
//! * the exploration σ ∈ [`SIGMA_GRID`](super::tuning::SIGMA_GRID) (unless `--sigma` fixes it; `fd` does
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
//!   [`batch_grid`](super::tuning::batch_grid); a larger M wins only with a
//!   strictly better score (unless `--batch` fixes M).
//!
//! The score of a point is the median over the tuning seeds of log₁₀ of the
//! final gap at the tuning budget (`--tune-rollouts`, default the 1000
//! rollouts of `learn`, whose defaults this search sets); lower is better. A
//! point that diverges on any tuning seed (non-finite parameters or return,
//! or a gap above [`DIVERGED_GAP`]) fails outright. Ties go to the earlier σ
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
//! A single run is in [`runs`](super::runs), the grid search in
//! [`tuning`](super::tuning), the results table and `tuning.rs` in
//! [`table`](super::table).

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use motorskill_estimators::learn::{Problem, Task, rollout_rng};
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};
use rayon::prelude::*;
use serde::Serialize;
use serde_json::{Value, json};

pub use super::runs::{Choice, CompareOptions, Config};
use super::runs::{Outcome, Progress, run_one, run_settings, task_of};
use super::table::{Row, results_csv, results_md, row_of, tuning_rs};
use super::tuning::{TUNING_SEED_BASE, Tuned, arms_of, first_points, tune};
use crate::settings::{DEFAULT_ROLLOUTS, LearnSettings, tuned};
use motorskill_io::limits::{
    MAX_BATCH, MAX_ROLLOUTS, MAX_SEEDS, MAX_SIGMA, MAX_SIZE, MIN_POSITIVE, check_batch_memory,
    check_count, check_range, check_threads, effective_threads,
};
use motorskill_io::output::write_atomic;
use motorskill_log::{ChannelId, IterationRecord, LogMessage, RunLog, TrajectoryRecord, read_log};
use motorskill_plot::figures_from_log;
use motorskill_plot::from_log::{GapQuartiles, gap_quartiles};
use motorskill_sim::results::DIVERGED_GAP;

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
            log10_rollouts: (p.rollouts as f64).log10(),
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
                "log10_rollouts": number("log10 of rollouts"),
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
fn write_log(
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
    let batch = opts.batch.unwrap_or(motorskill_sim::tuned::DEFAULT_BATCH) as u64;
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

/// Stems of the figures a comparison draws ([`figures_from_log`]), each
/// written as `.svg` and `.png`.
const FIGURE_STEMS: [&str; 6] = [
    "fig2_reach_dmp",
    "fig2_reach_spline",
    "fig3_via_dmp",
    "fig3_via_spline",
    "fig4_learning_curves",
    "fig4b_parameter_space",
];

/// Names of the files a comparison writes into `--out` (besides the
/// figures of [`FIGURE_STEMS`]).
const OUTPUT_FILES: [&str; 4] = ["compare.mcap", "results.csv", "results.md", "tuning.rs"];

/// Whether `name` is a file a comparison writes into `--out`: an output,
/// its `NAME.partial.EXT` of an interrupted run, or a hidden file or
/// folder the program left after SIGKILL (`.motorskill-*`).
fn is_compare_output(name: &str) -> bool {
    if name.starts_with(".motorskill-") {
        return true;
    }
    let plain = name.replacen(".partial.", ".", 1);
    OUTPUT_FILES.contains(&plain.as_str())
        || FIGURE_STEMS.iter().any(|stem| {
            plain
                .strip_prefix(stem)
                .is_some_and(|ext| ext == ".svg" || ext == ".png")
        })
}

/// The entries of an existing `--out` that a comparison did not write
/// (sorted), which it refuses to mix its figures with.
fn foreign_entries(dir: &Path) -> Result<Vec<String>> {
    let mut foreign = Vec::new();
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read output directory {}", dir.display()))?;
    for e in entries {
        let e = e.with_context(|| format!("cannot read output directory {}", dir.display()))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if !is_compare_output(&name) {
            foreign.push(name);
        }
    }
    foreign.sort();
    Ok(foreign)
}

/// Creates `dir` if missing and returns a staging directory inside it. An
/// existing `dir` may hold only what an earlier comparison wrote (it is
/// replaced as a whole by a finished run, see [`Staged::install`]):
/// anything else is refused, so figures of different runs never mix.
fn prepare_out(dir: &Path) -> Result<(bool, tempfile::TempDir)> {
    let created = !dir.exists();
    if !created {
        if !dir.is_dir() {
            bail!(
                "cannot use output directory {}: it exists and is not a directory",
                dir.display()
            );
        }
        let foreign = foreign_entries(dir)?;
        if let Some(first) = foreign.first() {
            let more = match foreign.len() {
                1 => String::new(),
                n => format!(" and {} more", n - 1),
            };
            bail!(
                "output directory {} holds files compare does not write ({first}{more}); choose an empty or new folder",
                dir.display()
            );
        }
    }
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    let staging = tempfile::Builder::new()
        .prefix(".motorskill-compare-")
        .tempdir_in(dir)
        .with_context(|| format!("cannot write to output directory {}", dir.display()));
    match staging {
        Ok(s) => Ok((created, s)),
        Err(e) => {
            if created {
                let _ = std::fs::remove_dir(dir);
            }
            Err(e)
        }
    }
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
    let (created, staging) = prepare_out(&opts.out)?;
    // A second signal ends compare at once: the staging folder goes with it,
    // and the output folder if this run created it and it is still empty.
    if created {
        motorskill_io::signals::register_empty_dir_cleanup(&opts.out);
    }
    let cleanup = motorskill_io::signals::register_cleanup(staging.path());
    let result = pool.install(|| compare_into(opts, &configs, &tasks, tune_budget, staging.path()));
    match result {
        Ok((files, summary)) => Ok(Staged {
            summary,
            files,
            staging,
            cleanup,
            out: opts.out.clone(),
        }),
        Err(e) => {
            drop(staging);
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
    pub interrupted: Option<motorskill_io::signals::Signal>,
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
        if !partial {
            let entries = std::fs::read_dir(&self.out)
                .with_context(|| format!("cannot read output directory {}", self.out.display()))?;
            for e in entries.flatten() {
                let name = e.file_name();
                let s = name.to_string_lossy();
                let stale = !s.starts_with('.') && is_compare_output(&s) && !names.contains(&name);
                if stale && e.file_type().is_ok_and(|t| t.is_file()) {
                    std::fs::remove_file(e.path())
                        .with_context(|| format!("cannot remove {}", e.path().display()))?;
                }
            }
        }
        for (f, name) in self.files.iter().zip(&names) {
            let mut dest = self.out.join(name);
            if partial && dest.exists() {
                dest = motorskill_io::output::partial_path(&dest);
            }
            if let Ok(m) = std::fs::symlink_metadata(&dest)
                && !m.is_file()
            {
                bail!("cannot write {}: not a regular file", dest.display());
            }
            std::fs::rename(f, &dest)
                .with_context(|| format!("cannot write {}", dest.display()))?;
        }
        motorskill_io::signals::forget_cleanup(self.cleanup);
        drop(self.staging);
        Ok(())
    }
}

/// Does the comparison, writing every output file into `staging`; returns
/// their paths and the summary.
fn compare_into(
    opts: &CompareOptions,
    configs: &[Config],
    tasks: &[(PolicyKind, TaskKind, BenchmarkTask)],
    tune_budget: usize,
    staging: &Path,
) -> Result<(Vec<PathBuf>, Summary)> {
    let start = Instant::now();
    let eval_total = (configs.len() * opts.seeds * opts.rollouts) as u64;
    let mut tune_points = 0u64;
    for arm in arms_of(opts, configs) {
        tune_points += first_points(opts, &arm).len() as u64 + 2;
        // Grid extensions and M are not counted in advance; the bar may overrun a little.
    }
    let tune_total = tune_points * opts.tune_seeds as u64 * tune_budget as u64;
    let progress = Progress::new(eval_total + tune_total);

    // Step sizes.
    progress.bar.set_message("tuning");
    let tuned: Vec<Tuned> = if opts.tune_seeds > 0 {
        tune(opts, tasks, configs, tune_budget, &progress)?
    } else {
        configs
            .iter()
            .map(|c| {
                let t = tuned(c.policy, c.task, c.method);
                Tuned {
                    choice: Choice {
                        sigma: opts.sigma.unwrap_or(t.sigma),
                        step: t.step,
                        step_size: t.step_size,
                        batch: t.batch,
                    },
                    score: f64::NAN,
                    tried: Vec::new(),
                }
            })
            .collect()
    };
    let tune_rollouts = progress.done.load(Ordering::Relaxed);
    // A signal during the search leaves it incomplete: no `tuning.rs`, and
    // no evaluation run starts.
    let tuning_complete = motorskill_io::signals::received().is_none();

    // Evaluation runs.
    progress.bar.set_message("comparing");
    let jobs: Vec<(usize, u64)> = (0..configs.len())
        .flat_map(|i| (0..opts.seeds as u64).map(move |s| (i, s)))
        .collect();
    let outcomes: Vec<Result<Outcome>> = jobs
        .par_iter()
        .map(|&(i, seed)| {
            let cfg = configs[i];
            let settings = run_settings(opts, cfg, Some(tuned[i].choice), seed, opts.rollouts)?;
            run_one(task_of(tasks, cfg), &settings, &progress)
        })
        .collect();
    progress.bar.finish_and_clear();
    let mut runs: Vec<(String, Outcome)> = Vec::with_capacity(jobs.len());
    let mut per_cfg: Vec<Vec<Outcome>> = vec![Vec::new(); configs.len()];
    for (&(i, seed), o) in jobs.iter().zip(outcomes) {
        let o = o?;
        if !o.records.is_empty() {
            runs.push((format!("{}/seed{seed}", configs[i].name()), o.clone()));
        }
        per_cfg[i].push(o);
    }
    let eval_rollouts: u64 = runs.iter().map(|(_, o)| o.rollouts).sum();
    let elapsed = start.elapsed().as_secs_f64();
    let interrupted = motorskill_io::signals::received();
    // A configuration is finished when every seed ran its whole budget; only
    // finished ones enter the table, the medians and the figures.
    let finished: Vec<bool> = per_cfg
        .iter()
        .map(|o| o.iter().all(|o| !o.interrupted))
        .collect();

    let rows: Vec<Row> = configs
        .iter()
        .zip(&tuned)
        .zip(&per_cfg)
        .zip(&finished)
        .filter(|(_, done)| **done)
        .map(|(((c, t), o), _)| row_of(*c, t.choice, o))
        .collect();

    // Metadata: the whole comparison.
    let settings_json: serde_json::Map<String, Value> = configs
        .iter()
        .zip(&tuned)
        .map(|(c, t)| {
            let s = run_settings(opts, *c, Some(t.choice), 0, opts.rollouts)
                .map(|s| serde_json::to_value(s).unwrap_or(Value::Null))
                .unwrap_or(Value::Null);
            (c.name(), s)
        })
        .collect();
    let tuning_json: Vec<Value> = configs
        .iter()
        .zip(&tuned)
        .map(|(c, t)| {
            json!({
                "policy": c.policy, "task": c.task, "method": c.method.name(),
                "sigma": t.choice.sigma, "step": t.choice.step,
                "step_size": t.choice.step_size, "batch": t.choice.batch, "score": t.score,
                "grid": t.tried.iter()
                    .map(|(k, s)| json!([k.sigma, k.step, k.step_size, k.batch, s]))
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
    let meta = json!({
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
        "finished": configs.iter().zip(&finished)
            .filter(|(_, d)| **d).map(|(c, _)| c.name()).collect::<Vec<_>>(),
    });

    let medians: Vec<(String, usize, Vec<GapQuartiles>)> = configs
        .iter()
        .zip(&per_cfg)
        .zip(&finished)
        .filter(|(_, done)| **done)
        .map(|((c, o), _)| {
            let runs: Vec<(&[IterationRecord], bool)> = o
                .iter()
                .map(|o| (o.records.as_slice(), o.diverged))
                .collect();
            (c.name(), o.len(), gap_quartiles(&runs))
        })
        .collect();

    let mut files = Vec::new();
    let mcap_path = staging.join("compare.mcap");
    let md = results_md(&rows, opts.seeds, opts.rollouts);
    // The metadata record `results`: the totals and the results table.
    let results = json!({
        "tune_rollouts": tune_rollouts,
        "eval_rollouts": eval_rollouts,
        "elapsed_s": elapsed,
        "results_csv": results_csv(&rows),
        "results_md": md,
    });
    write_log(&mcap_path, &meta, &results, tasks, &runs, &medians)?;
    files.push(mcap_path.clone());
    let mut texts = vec![
        ("results.csv", results_csv(&rows)),
        ("results.md", md.clone()),
    ];
    if tuning_complete {
        texts.push((
            "tuning.rs",
            tuning_rs(
                configs,
                &tuned.iter().map(|t| t.choice).collect::<Vec<_>>(),
                &format!(
                    "`motorskill compare` ({} tuning seeds from {TUNING_SEED_BASE}, {tune_budget} rollouts each)",
                    opts.tune_seeds
                ),
            ),
        ));
    }
    for (name, text) in texts {
        let p = staging.join(name);
        write_atomic(&p, text.as_bytes())?;
        files.push(p);
    }
    if finished.iter().any(|d| *d) {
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
            finished: finished.iter().filter(|d| **d).count(),
            configurations: configs.len(),
        },
    ))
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
