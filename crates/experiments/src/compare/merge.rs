//! `motorskill merge`: the shards of one comparison (`compare --shard K/N`,
//! see [`shard`](super::shard)) joined into the outputs of the unsharded
//! `compare`: the same `results.csv`, `results.md`, `tuning.rs` and figures,
//! byte for byte, and one `compare.mcap` with every run's channels once, in
//! log-time order. The outputs are written by the code that writes them
//! for the unsharded comparison ([`write_outputs`](super::write_outputs)),
//! from the exact results the shards kept.
//!
//! Before anything is written the merge checks that its shards are one
//! sweep: every folder holds a finished shard's manifest and data (size
//! and CRC-32 as the manifest says), all were written by this version with
//! the same options (apart from each shard's `--out`, `--threads` and
//! `--shard`), every shard 0 … N−1 is there exactly once, and each holds
//! the units the sweep's plan gives it. Any other set is refused in one line
//! naming the missing, duplicated or mismatched shard.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use motorskill_io::limits::{read_limited, read_text_limited};
use serde_json::Value;

use super::shard::{Manifest, ShardData, Unit, shares};
use super::{Evaluation, Plan, Results, Staged, choose, jobs_of, prepare, stage, write_outputs};
use crate::runs::{CompareOptions, Outcome, Progress};
use crate::shard::{DATA, FORMAT, MANIFEST};
use crate::tuning::Tuned;

/// Largest manifest read.
const MAX_MANIFEST_BYTES: u64 = 64 << 20;
/// Largest data file read.
const MAX_DATA_BYTES: u64 = 16 << 30;

/// What to merge: the options of `motorskill merge`.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct MergeOptions {
    /// The shards' output folders (`compare --shard K/N --out DIR`), all N
    /// of one sweep, in any order.
    #[cfg_attr(feature = "clap", arg(required = true, value_name = "SHARD_DIR"))]
    pub shards: Vec<PathBuf>,
    /// Output directory of the merged comparison (created if missing; as
    /// `compare --out`).
    #[cfg_attr(feature = "clap", arg(long))]
    pub out: PathBuf,
}

/// One shard read back: its folder, manifest and exact results.
struct Read {
    dir: PathBuf,
    manifest: Manifest,
}

/// Checks the shards (see the module's documentation) and writes the merged
/// comparison into a staging directory inside `opts.out`; nothing is
/// written if a check fails. [`Staged::install`] moves the files into place.
pub fn merge(opts: &MergeOptions) -> Result<Staged> {
    let read: Vec<Read> = opts
        .shards
        .iter()
        .map(|d| read_manifest(d))
        .collect::<Result<_>>()?;
    let first = &read[0];
    for r in &read[1..] {
        same_sweep(first, r)?;
    }
    let count = first.manifest.shard.count;
    let mut by_index: Vec<Option<&Read>> = vec![None; count];
    for r in &read {
        let k = r.manifest.shard.index;
        if let Some(other) = by_index[k] {
            bail!(
                "shard {} is given twice: {} and {}",
                r.manifest.shard,
                other.dir.display(),
                r.dir.display()
            );
        }
        by_index[k] = Some(r);
    }
    let missing: Vec<String> = (0..count)
        .filter(|k| by_index[*k].is_none())
        .map(|k| k.to_string())
        .collect();
    if !missing.is_empty() {
        bail!(
            "incomplete sweep: shard{} {} of {count} missing (run them, then merge all {count})",
            if missing.len() == 1 { "" } else { "s" },
            missing.join(", "),
        );
    }
    for r in &read {
        if opts.out.exists() && same_dir(&opts.out, &r.dir) {
            bail!(
                "cannot merge into {}: it is shard {}'s folder; choose a new folder",
                opts.out.display(),
                r.manifest.shard
            );
        }
    }
    let sweep = CompareOptions {
        out: opts.out.clone(),
        threads: 0,
        shard: None,
        ..first.manifest.options.clone()
    };
    let plan = prepare(&sweep)
        .with_context(|| format!("invalid options in shard {}", first.dir.display()))?;
    let planned = shares(&sweep, &plan, count);
    let mut tuned: Vec<Option<Tuned>> = vec![None; plan.configs.len()];
    let mut outcomes: Vec<Option<Outcome>> = vec![None; plan.configs.len() * sweep.seeds];
    for (k, r) in by_index.iter().flatten().enumerate() {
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
        tune_rollouts: read.iter().map(|r| r.manifest.tune_rollouts).sum(),
        tuning_complete: true,
        interrupted: None,
        elapsed_s: read.iter().map(|r| r.manifest.elapsed_s).sum(),
    };
    stage(&sweep.out, |staging| {
        write_outputs(&sweep, &plan, &results, staging)
    })
}

/// Reads a shard folder's manifest.
fn read_manifest(dir: &Path) -> Result<Read> {
    let shown = dir.display();
    if !dir.is_dir() {
        bail!("cannot read shard {shown}: not a folder");
    }
    let path = dir.join(MANIFEST);
    if !path.exists() {
        if dir.join("compare.partial.mcap").exists() || dir.join("compare.mcap").exists() {
            bail!(
                "shard {shown} did not finish (no {MANIFEST}; a stopped shard keeps only its log): run it again"
            );
        }
        bail!("{shown} is not a shard's folder: it holds no {MANIFEST}");
    }
    let text = read_text_limited(&path, MAX_MANIFEST_BYTES, "shard manifest")?;
    let manifest: Manifest = serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("invalid shard manifest {}: {e}", path.display()))?;
    if manifest.format != FORMAT {
        bail!(
            "invalid shard manifest {}: format `{}`, expected `{FORMAT}`",
            path.display(),
            manifest.format
        );
    }
    if manifest.command != "compare" {
        bail!(
            "shard {shown} is a shard of `{}`: merge joins compare shards",
            manifest.command
        );
    }
    let s = manifest.shard;
    if s.count == 0 || s.index >= s.count {
        bail!("invalid shard manifest {}: shard {s}", path.display());
    }
    Ok(Read {
        dir: dir.to_path_buf(),
        manifest,
    })
}

/// Refuses a shard of another sweep than `first`'s: another version, shard
/// count or option.
fn same_sweep(first: &Read, r: &Read) -> Result<()> {
    let (a, b) = (&first.manifest, &r.manifest);
    let foreign = |what: String| -> Result<()> {
        bail!(
            "shard {} is from another sweep than {}: {what}",
            r.dir.display(),
            first.dir.display()
        )
    };
    if a.version != b.version {
        return foreign(format!(
            "written by motorskill {}, not {}",
            b.version, a.version
        ));
    }
    if a.shard.count != b.shard.count {
        return foreign(format!(
            "it is shard {} of {}, not of {}",
            b.shard.index, b.shard.count, a.shard.count
        ));
    }
    let sweep = |o: &CompareOptions| -> Result<serde_json::Map<String, Value>> {
        let mut v = match serde_json::to_value(o)? {
            Value::Object(m) => m,
            _ => serde_json::Map::new(),
        };
        for own in ["out", "threads", "shard"] {
            v.remove(own);
        }
        Ok(v)
    };
    let (va, vb) = (sweep(&a.options)?, sweep(&b.options)?);
    let mut keys: Vec<&String> = va.keys().chain(vb.keys()).collect();
    keys.sort();
    keys.dedup();
    for k in keys {
        let (x, y) = (va.get(k), vb.get(k));
        if x != y {
            let show = |v: Option<&Value>| v.map_or("unset".to_string(), Value::to_string);
            return foreign(format!(
                "--{} is {} there, {} here",
                k.replace('_', "-"),
                show(y),
                show(x)
            ));
        }
    }
    Ok(())
}

/// Reads and checks a shard's data file.
fn read_data(r: &Read) -> Result<ShardData> {
    let path = r.dir.join(DATA);
    let damaged = |why: &str| {
        anyhow::anyhow!(
            "shard {} is damaged: {} {why}; run the shard again",
            r.dir.display(),
            path.display()
        )
    };
    if !path.exists() {
        return Err(damaged("is missing"));
    }
    let bytes = read_limited(&path, MAX_DATA_BYTES, "shard data")?;
    if bytes.len() as u64 != r.manifest.data_bytes {
        return Err(damaged(&format!(
            "has {} bytes, its manifest says {}",
            bytes.len(),
            r.manifest.data_bytes
        )));
    }
    if crc32fast::hash(&bytes) != r.manifest.data_crc32 {
        return Err(damaged("does not match its manifest's CRC-32"));
    }
    postcard::from_bytes(&bytes).map_err(|e| damaged(&format!("cannot be decoded ({e})")))
}

/// Puts a shard's tuning results and run outcomes in their places; refuses
/// data that does not hold exactly the shard's units.
fn fill(
    sweep: &CompareOptions,
    plan: &Plan,
    units: &[Unit],
    r: &Read,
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

/// Whether two paths name the same folder.
fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}
