//! `motorskill accuracy`: how close one estimate of each likelihood-ratio
//! estimator comes to the exact gradient at θ0, by rollouts per estimate
//! ([`motorskill_sim::accuracy`]).

use std::fmt::Write as _;

use anyhow::{Result, bail};
use clap::Args;
use motorskill_sim::accuracy::accuracy_until;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};

use crate::observers::interrupt_flag;
use crate::settings::{parse_policy, parse_task};
use motorskill_io::limits::{
    MAX_BATCH, MAX_LIST, MAX_SEEDS, MAX_SIGMA, MIN_POSITIVE, check_batch_memory, check_count,
    check_range, check_threads, effective_threads,
};
use motorskill_io::signals::Interrupted;
use motorskill_io::stdio::out;
use motorskill_io::util::init_threads;

/// Arguments of `motorskill accuracy`. It writes no file: SIGINT, SIGTERM
/// or SIGHUP end it at once with exit code 130, 143 or 129.
#[derive(Debug, Args)]
pub struct AccuracyArgs {
    /// Movement representation: dmp or spline.
    #[arg(long, value_parser = parse_policy, default_value = "dmp")]
    pub policy: PolicyKind,
    /// Task: reach (Eq. 51) or via (Eq. 52).
    #[arg(long, value_parser = parse_task, default_value = "reach")]
    pub task: TaskKind,
    /// White exploration σ on the accelerations.
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    pub sigma: f64,
    /// Rollouts per estimate M (comma-separated; each at least K + 1 = 11
    /// and at most 100000, the batches held at once within 1 GiB).
    #[arg(long, value_delimiter = ',', default_values_t = [15, 150, 1500], allow_hyphen_values = true)]
    pub batch: Vec<usize>,
    /// Also measure eNAC-tv with N piecewise-constant time-variant baselines
    /// instead of one per step (Section 4.3.2), shown as `enac-tv/N`.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub tv_segments: Option<usize>,
    /// Seeds per batch size (0, 1, …; at most 100000); the table shows medians.
    #[arg(long, default_value_t = 11, allow_negative_numbers = true)]
    pub seeds: u64,
    /// Worker threads, 0 = all cores, at most 256 (results do not depend on it).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub threads: usize,
    /// Print one JSON object {"policy", "task", "sigma", "seeds", "rows"}.
    #[arg(long)]
    pub json: bool,
}

/// Runs `motorskill accuracy`.
pub fn run(args: &AccuracyArgs) -> Result<()> {
    if args.batch.is_empty() {
        bail!("no batch sizes given");
    }
    if args.batch.len() > MAX_LIST {
        bail!(
            "invalid option batch: {} batch sizes, the limit is {MAX_LIST}",
            args.batch.len()
        );
    }
    check_count("seeds", args.seeds, 1, MAX_SEEDS)?;
    check_threads(args.threads)?;
    check_range("sigma", args.sigma, MIN_POSITIVE, MAX_SIGMA)?;
    let bench = Benchmark::new(args.policy, args.task)?;
    let in_flight = effective_threads(args.threads).min(args.seeds);
    for &m in &args.batch {
        check_count("batch", m as u64, 1, MAX_BATCH)?;
        check_batch_memory(
            "batch",
            m as u64,
            in_flight,
            bench.num_steps(),
            bench.num_params(),
        )?;
    }
    init_threads(args.threads);
    // A signal stops at the next rollout; the batch sizes finished are printed.
    let interrupt = interrupt_flag();
    let (rows, stopped) = accuracy_until(
        &bench,
        args.sigma,
        &args.batch,
        args.seeds,
        args.tv_segments,
        &interrupt,
    )?;
    let mut text = String::new();
    if args.json {
        let v = serde_json::json!({
            "policy": args.policy.name(),
            "task": args.task.name(),
            "sigma": args.sigma,
            "seeds": args.seeds,
            "rows": rows,
        });
        writeln!(text, "{v}")?;
    } else {
        writeln!(
            text,
            "{} {}, σ = {}, at θ0: median over {} seeds of one estimate's error against the exact \
             gradient (reinforce, gpomdp) or exact natural gradient (enac, enac-tv, enac-tv/N)",
            args.policy, args.task, args.sigma, args.seeds
        )?;
        writeln!(text)?;
        writeln!(text, "| M | estimator | relative error | cosine |")?;
        writeln!(text, "|---:|---|---:|---:|")?;
        for r in &rows {
            writeln!(
                text,
                "| {} | {} | {:.3} | {:.3} |",
                r.batch, r.estimator, r.relative_error, r.cosine
            )?;
        }
    }
    out(&text)?;
    if stopped && let Some(signal) = motorskill_io::signals::received() {
        let done = rows
            .iter()
            .map(|r| r.batch)
            .collect::<std::collections::BTreeSet<_>>();
        return Err(Interrupted {
            signal,
            message: format!("printed {} of {} batch sizes", done.len(), args.batch.len()),
        }
        .into());
    }
    Ok(())
}
