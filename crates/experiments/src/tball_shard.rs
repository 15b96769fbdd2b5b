//! `tball --shard K/N`: one share of a T-ball run's seeds, and the merge of
//! the shards (`motorskill merge`) into the unsharded run's curves
//! (`tball_curve.csv`, `tball_curve.{svg,png}`, `tball_return.{svg,png}`)
//! and summary.
//!
//! A unit is one seed (`--seed`, `--seed`+1, …; all cost `--rollouts`, so
//! the shares are the seeds dealt round-robin). A finished shard writes
//! `shard.json` and `shard.bin` ([`crate::shard`]) into its `--out`: every
//! seed's outcome, curves and final θ, exactly, the imitation's outcome and
//! the method's name. A shard's `--log` holds its own seeds; the merge joins
//! results and curves, not logs (the seeds of an unsharded log follow each
//! other on one learning clock, so a shard cannot write its part of it).

use std::path::Path;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::shard::{Manifest, Shard, ShardDir, check_count, check_out, check_set, plan, read_data};
use crate::tball::{
    Imitation, SeedOutcome, SeedRun, install_curves, install_with, seed_curves, summary_line,
    summary_of,
};

/// The options a shard keeps for itself: they may differ between the
/// shards of one sweep.
pub const OWN_OPTIONS: [&str; 4] = ["out", "threads", "shard", "log"];

/// The seed offsets (0 … seeds−1, from `--seed`) of shard `shard` of a run
/// of `seeds` seeds of `rollouts` rollouts.
pub fn seeds_of(shard: Shard, seeds: usize, rollouts: usize) -> Result<Vec<usize>> {
    check_count(shard, seeds, "one per seed")?;
    Ok(plan(&vec![rollouts as u64; seeds], shard.count)[shard.index].clone())
}

/// One seed of a shard, exactly.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct SeedData {
    outcome: SeedOutcome,
    curve: Vec<(u64, f64)>,
    return_curve: Vec<(u64, f64)>,
    theta: Vec<f64>,
}

/// The exact results of a T-ball shard (`shard.bin`).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct TballData {
    method: String,
    imitation: Imitation,
    seeds: Vec<SeedData>,
}

/// Writes a finished shard's files into `dir` in one step: its `options`
/// (the `tball` arguments), its seeds' runs, the imitation and the method.
pub fn write_shard(
    dir: &Path,
    shard: Shard,
    options: &impl Serialize,
    runs: &[SeedRun],
    imitation: &Imitation,
    method: &str,
    elapsed_s: f64,
) -> Result<()> {
    let data = TballData {
        method: method.to_string(),
        imitation: *imitation,
        seeds: runs
            .iter()
            .map(|r| SeedData {
                outcome: r.outcome.clone(),
                curve: r.curve.clone(),
                return_curve: r.return_curve.clone(),
                theta: r.theta.clone(),
            })
            .collect(),
    };
    let seeds: Vec<u64> = runs.iter().map(|r| r.outcome.seed).collect();
    let rollouts: u64 = runs.iter().map(|r| r.outcome.rollouts).sum();
    install_seed_shard(
        dir, "tball", shard, options, &seeds, rollouts, elapsed_s, &data,
    )
}

/// Writes a finished shard of a run dealt by seed (`tball`, `skill`) into `dir` in one
/// step: the manifest of `command` with units `seed{n}` and the rollouts run as its
/// totals, and `data` as `shard.bin`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn install_seed_shard(
    dir: &Path,
    command: &str,
    shard: Shard,
    options: &impl Serialize,
    seeds: &[u64],
    rollouts: u64,
    elapsed_s: f64,
    data: &impl Serialize,
) -> Result<()> {
    let units = seeds.iter().map(|s| format!("seed{s}")).collect();
    let manifest = Manifest::new(
        command,
        shard,
        options,
        units,
        json!({ "rollouts": rollouts }),
        elapsed_s,
    )?;
    install_with(dir, false, |staging| {
        crate::shard::write_shard(staging, manifest, data).map(|_| ())
    })
}

/// The merged T-ball run: its summary (JSON, as `tball --json` prints it)
/// and its line (as `tball` prints it), and whether `--json` was asked.
#[derive(Debug, Clone)]
pub struct Merged {
    /// The summary.
    pub summary: serde_json::Value,
    /// The one-line summary.
    pub line: String,
    /// Whether the sweep asked for `--json`.
    pub json: bool,
    /// Seeds merged.
    pub seeds: usize,
}

/// Checks T-ball shards (one sweep, every shard once, the plan's seeds,
/// intact data) and writes the curves of the whole run into `out`
/// (created if missing); nothing is written if a check fails.
pub fn merge(read: &[ShardDir], out: &Path) -> Result<Merged> {
    let by_index = check_set(read, &OWN_OPTIONS)?;
    check_out(out, read)?;
    let first = by_index[0];
    let o = &first.manifest.options;
    let number = |key: &str| {
        o[key].as_u64().with_context(|| {
            format!(
                "invalid shard manifest in {}: no {key}",
                first.dir.display()
            )
        })
    };
    let (seed, seeds, rollouts) = (
        number("seed")?,
        number("seeds")? as usize,
        number("rollouts")?,
    );
    let json = o["json"].as_bool().unwrap_or(false);
    // Before anything is sized by the options: the shards hold every seed.
    let held: usize = by_index.iter().map(|r| r.manifest.units.len()).sum();
    if held != seeds {
        bail!(
            "the shards hold {held} seeds, their options ask for {seeds}: shards of different runs?"
        );
    }
    let count = first.manifest.shard.count;
    let mut runs: Vec<Option<SeedRun>> = (0..seeds).map(|_| None).collect();
    let mut common: Option<(String, Imitation)> = None;
    for (k, r) in by_index.iter().enumerate() {
        let shard = Shard { index: k, count };
        let offsets = seeds_of(shard, seeds, rollouts as usize)?;
        let names: Vec<String> = offsets
            .iter()
            .map(|i| format!("seed{}", seed + *i as u64))
            .collect();
        if names != r.manifest.units {
            bail!(
                "shard {shard} in {} holds other seeds than its options give it: not written by this version of motorskill?",
                r.dir.display()
            );
        }
        let data: TballData = read_data(r)?;
        let got: Vec<String> = data
            .seeds
            .iter()
            .map(|s| format!("seed{}", s.outcome.seed))
            .collect();
        if got != names {
            bail!(
                "shard {} is damaged: its data does not hold its seeds; run the shard again",
                r.dir.display()
            );
        }
        match &common {
            None => common = Some((data.method.clone(), data.imitation)),
            Some((m, i)) if *m == data.method && *i == data.imitation => {}
            Some(_) => bail!(
                "shard {} is from another sweep than {}: another method or imitation",
                r.dir.display(),
                first.dir.display()
            ),
        }
        for (i, s) in offsets.into_iter().zip(data.seeds) {
            runs[i] = Some(SeedRun::new(s.outcome, s.curve, s.return_curve, s.theta));
        }
    }
    let runs: Vec<SeedRun> = runs
        .into_iter()
        .map(|r| r.expect("every seed checked"))
        .collect();
    let (method, imitation) = common.expect("at least one shard");
    let elapsed: f64 = read.iter().map(|r| r.manifest.elapsed_s).sum();
    let (distance, ret) = seed_curves(&runs);
    let created = !out.exists();
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    let written = motorskill_io::install::lock_folder(out, &[])
        .and_then(|_lock| install_curves(out, &distance, &ret, runs.len(), &method, false));
    if let Err(e) = written {
        if created {
            let _ = std::fs::remove_dir_all(out);
        }
        return Err(e);
    }
    let summary = summary_of(&runs, &distance, &imitation, elapsed, false);
    let line = summary_line(&summary, &imitation, &method, runs.len(), elapsed);
    Ok(Merged {
        summary,
        line,
        json,
        seeds: runs.len(),
    })
}
