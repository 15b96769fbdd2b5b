//! `motorskill merge`: the shards of one comparison (`compare --shard K/N`,
//! see the `shard` module) joined into the outputs of the unsharded
//! `compare`: the same `results.csv`, `results.md`, `tuning.rs` and figures,
//! byte for byte, and one `compare.mcap` with every run's channels once, in
//! log-time order. The outputs are written by the code that writes them
//! for the unsharded comparison (`write_outputs`),
//! from the exact results the shards kept.
//!
//! Before anything is written the merge checks that its shards are one
//! sweep: every folder holds a finished shard's manifest and data (size
//! and CRC-32 as the manifest says), all were written by this version with
//! the same options (apart from each shard's `--out`, `--threads` and
//! `--shard`), every shard 0 … N−1 is there exactly once, and each holds
//! the units the sweep's plan gives it. Any other set is refused in one line
//! naming the missing, duplicated or mismatched shard.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};

use super::phases::{Evaluation, Results, Staged, choose, jobs_of, stage, write_outputs};
use super::plan::{Plan, prepare};
use super::shard::{ShardData, Unit, shares};
use crate::runs::{CompareOptions, Outcome, Progress};
use crate::shard::{ShardDir, check_out, check_set, read_data, read_manifest};
use crate::tuning::Tuned;

/// What to merge: the options of `motorskill merge`.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct MergeOptions {
    /// The shards' output folders (`compare --shard K/N --out DIR`, or
    /// `tball --shard K/N --out DIR`), all N of one sweep, in any order.
    #[cfg_attr(feature = "clap", arg(required = true, value_name = "SHARD_DIR"))]
    pub shards: Vec<PathBuf>,
    /// Output directory of the merged run (created if missing; as the
    /// command's own `--out`).
    #[cfg_attr(feature = "clap", arg(long))]
    pub out: PathBuf,
}

/// Checks the shards (see the module's documentation) and writes the merged
/// comparison into a staging directory inside `opts.out`; nothing is
/// written if a check fails. [`Staged::install`] moves the files into place.
pub fn merge(opts: &MergeOptions) -> Result<Staged> {
    let read: Vec<ShardDir> = opts
        .shards
        .iter()
        .map(|d| read_manifest(d, &["compare.mcap", "compare.partial.mcap"]))
        .collect::<Result<_>>()?;
    merge_read(opts, &read)
}

/// [`merge`] of shards whose manifests are read.
pub fn merge_read(opts: &MergeOptions, read: &[ShardDir]) -> Result<Staged> {
    for r in read {
        if r.manifest.command != "compare" {
            bail!(
                "shard {} is a shard of `{}`, not of compare",
                r.dir.display(),
                r.manifest.command
            );
        }
    }
    let by_index = check_set(read, &["out", "threads", "shard"])?;
    check_out(&opts.out, read)?;
    let first = by_index[0];
    let count = first.manifest.shard.count;
    let options: CompareOptions = serde_json::from_value(first.manifest.options.clone())
        .map_err(|e| anyhow::anyhow!("invalid shard manifest in {}: {e}", first.dir.display()))?;
    let sweep = CompareOptions {
        out: opts.out.clone(),
        threads: 0,
        shard: None,
        ..options
    };
    let plan = prepare(&sweep)
        .with_context(|| format!("invalid options in shard {}", first.dir.display()))?;
    let planned = shares(&sweep, &plan, count);
    let mut tuned: Vec<Option<Tuned>> = vec![None; plan.configs.len()];
    let mut outcomes: Vec<Option<Outcome>> = vec![None; plan.configs.len() * sweep.seeds];
    for (k, r) in by_index.iter().enumerate() {
        let names: Vec<String> = planned[k].iter().map(|u| u.name(&plan.configs)).collect();
        if names != r.manifest.units {
            bail!(
                "shard {} in {} holds other units than its options give it: not written by this version of motorskill?",
                r.manifest.shard,
                r.dir.display()
            );
        }
        let data = read_data(r)?;
        fill(
            &sweep,
            &plan,
            &planned[k],
            r,
            data,
            &mut tuned,
            &mut outcomes,
        )?;
    }
    let tuned: Vec<Tuned> = if sweep.tune_seeds > 0 {
        tuned
            .into_iter()
            .map(|t| t.expect("checked by fill"))
            .collect()
    } else {
        let quiet = Progress::new(0);
        choose(&sweep, &plan.tasks, &plan.configs, plan.tune_budget, &quiet)?
    };
    let outcomes: Vec<Outcome> = outcomes
        .into_iter()
        .map(|o| o.expect("checked by fill"))
        .collect();
    let eval = Evaluation::gather(&sweep, &plan.configs, outcomes);
    let results = Results {
        tuned: &tuned,
        eval: &eval,
        tune_rollouts: read
            .iter()
            .map(|r| r.manifest.totals["tune_rollouts"].as_u64().unwrap_or(0))
            .sum(),
        tuning_complete: true,
        interrupted: None,
        elapsed_s: read.iter().map(|r| r.manifest.elapsed_s).sum(),
    };
    stage(&sweep.out, |staging| {
        write_outputs(&sweep, &plan, &results, staging)
    })
}

/// Puts a shard's tuning results and run outcomes in their places; refuses
/// data that does not hold exactly the shard's units.
fn fill(
    sweep: &CompareOptions,
    plan: &Plan,
    units: &[Unit],
    r: &ShardDir,
    data: ShardData,
    tuned: &mut [Option<Tuned>],
    outcomes: &mut [Option<Outcome>],
) -> Result<()> {
    let bad = || {
        anyhow::anyhow!(
            "shard {} is damaged: its data does not hold its units; run the shard again",
            r.dir.display()
        )
    };
    let mut want_tuned: Vec<usize> = Vec::new();
    let mut want_runs: Vec<(usize, u64)> = Vec::new();
    for u in units {
        match *u {
            Unit::Config(i) => {
                want_tuned.push(i);
                want_runs.extend((0..sweep.seeds as u64).map(|s| (i, s)));
            }
            Unit::Run(i, s) => want_runs.push((i, s)),
        }
    }
    let got_tuned: Vec<usize> = data.tuned.iter().map(|t| t.config).collect();
    let got_runs: Vec<(usize, u64)> = data.runs.iter().map(|d| (d.config, d.seed)).collect();
    if got_tuned != want_tuned || got_runs != want_runs {
        return Err(bad());
    }
    for t in &data.tuned {
        tuned[t.config] = Some(t.tuned(plan.configs[t.config].method));
    }
    let jobs = jobs_of(sweep, &plan.configs);
    for d in &data.runs {
        let at = jobs
            .iter()
            .position(|j| *j == (d.config, d.seed))
            .ok_or_else(bad)?;
        outcomes[at] = Some(d.outcome());
    }
    Ok(())
}
