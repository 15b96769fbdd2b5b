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
//! # Shards
//! With `--shard K/N` ([`CompareOptions::shard`]) the process runs only its
//! share of the work units, balanced in rollouts, and writes what
//! [`merge`] needs into `--out`; the merge writes the outputs above, byte for
//! byte those of the unsharded run, with the code that writes them here
//! (docs/definition.md §8; the share and its files: the `shard` module).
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
mod merge;
mod phases;
mod plan;
mod shard;

pub use log::{MEDIAN_TOPIC_PREFIX, MedianRecord};
pub use merge::{MergeOptions, merge, merge_read};
pub use phases::{Staged, Summary};
pub use shard::check_shards;

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

use anyhow::{Context, Result};

pub use crate::runs::{CompareOptions, Config};
use phases::{Evaluation, Results, choose, evaluate, jobs_of, progress_for, stage, write_outputs};
use plan::{Plan, prepare};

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
    let plan = prepare(opts)?;
    let share = match opts.shard {
        Some(s) => Some(shard::Share::of(opts, &plan, s)?),
        None => None,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .context("cannot start the worker threads")?;
    stage(&opts.out, |staging| {
        pool.install(|| match &share {
            None => compare_into(opts, &plan, staging),
            Some(share) => shard::run_share(opts, &plan, share, staging),
        })
    })
}

/// Does the comparison, writing every output file into `staging`; returns
/// their paths and the summary.
fn compare_into(
    opts: &CompareOptions,
    plan: &Plan,
    staging: &Path,
) -> Result<(Vec<PathBuf>, Summary)> {
    let Plan {
        configs,
        tasks,
        tune_budget,
    } = plan;
    let start = Instant::now();
    let progress = progress_for(opts, configs, *tune_budget);
    progress.bar.set_message("tuning");
    let tuned = choose(opts, tasks, configs, *tune_budget, &progress)?;
    let tune_rollouts = progress.done.load(Ordering::Relaxed);
    // A signal during the search leaves it incomplete: no `tuning.rs`, and
    // no evaluation run starts.
    let tuning_complete = motorskill_io::signals::received().is_none();
    progress.bar.set_message("comparing");
    let outcomes = evaluate(
        opts,
        tasks,
        configs,
        &tuned,
        &jobs_of(opts, configs),
        &progress,
    )?;
    progress.bar.finish_and_clear();
    let eval = Evaluation::gather(opts, configs, outcomes);
    write_outputs(
        opts,
        plan,
        &Results {
            tuned: &tuned,
            eval: &eval,
            tune_rollouts,
            tuning_complete,
            interrupted: motorskill_io::signals::received(),
            elapsed_s: start.elapsed().as_secs_f64(),
        },
        staging,
    )
}
