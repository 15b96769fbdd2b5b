//! What a comparison is made of ([`Plan`]), checked before any work or
//! output: the options, every configuration's settings and budgets, and the
//! memory its kept records take.

use anyhow::Context as _;
use anyhow::{Result, bail};
use motorskill_estimators::learn::{DEFAULT_BATCH, Problem, Task, rollout_rng};
use motorskill_io::limits::{
    MAX_BATCH, MAX_ROLLOUTS, MAX_SEEDS, MAX_SIGMA, MAX_SIZE, MIN_POSITIVE, check_batch_memory,
    check_count, check_range, check_threads, effective_threads,
};
use motorskill_log::IterationRecord;
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};

use crate::runs::{CompareOptions, Config, run_settings, task_of};
use crate::settings::{DEFAULT_ROLLOUTS, LearnSettings};
use crate::tuning::{TUNING_SEED_BASE, arms_of, first_points};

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

/// What a comparison is made of, checked before any work or output: the
/// configurations in their fixed order, the benchmark task of every
/// (policy, task) pair and the tuning budget.
pub(crate) struct Plan {
    pub(crate) configs: Vec<Config>,
    pub(crate) tasks: Vec<(PolicyKind, TaskKind, BenchmarkTask)>,
    pub(crate) tune_budget: usize,
}

/// Checks the options and every configuration's settings and budgets, and
/// builds the [`Plan`].
pub(crate) fn prepare(opts: &CompareOptions) -> Result<Plan> {
    validate(opts)?;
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
    Ok(Plan {
        configs,
        tasks,
        tune_budget,
    })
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
