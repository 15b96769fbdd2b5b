//! Sweeps split over several processes: `--shard K/N` ([`Shard`]) selects
//! the K-th of N shares of a sweep's work units, balanced in rollouts
//! ([`plan`]); each shard writes its results into its own folder, with a
//! manifest ([`MANIFEST`]) that `motorskill merge` checks before it joins the
//! shards into the outputs of the unsharded command.
//!
//! The shards are plain processes: nothing here schedules them. A cluster's
//! scheduler runs them (see [`slurm`](crate::slurm) for a Slurm job array),
//! or a shell runs them one after another.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use anyhow::{Context, Result, bail};
use motorskill_io::limits::{read_limited, read_text_limited};
use motorskill_io::output::write_atomic;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The manifest a finished shard writes into its folder: the sweep's
/// options, its share and its units (JSON). A shard stopped by a signal
/// writes none (its log goes beside an earlier one as `.partial`), so the
/// merge cannot mistake it for a finished one.
pub const MANIFEST: &str = "shard.json";

/// The exact results a finished shard writes beside its manifest (binary,
/// [postcard](https://docs.rs/postcard): every `f64` bit for bit, which JSON
/// cannot promise for ±∞ and NaN).
pub const DATA: &str = "shard.bin";

/// The format name in every manifest.
pub const FORMAT: &str = "motorskill-shard/1";

/// Most shards of one sweep.
pub const MAX_SHARDS: usize = 100_000;

/// One share of a sweep: shard `index` (0-based, `K`) of `count` (`N`),
/// written `K/N` on the command line (`--shard 0/4` … `--shard 3/4`; a
/// Slurm array task passes `$SLURM_ARRAY_TASK_ID/N`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// K, from 0.
    pub index: usize,
    /// N, at least 1.
    pub count: usize,
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A `--shard` value that is not `K/N` with 0 ≤ K < N ≤ [`MAX_SHARDS`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "invalid shard `{0}`: expected K/N with 0 <= K < N <= {MAX_SHARDS} (e.g. 0/4; K counts from 0)"
)]
pub struct ParseShardError(String);

impl FromStr for Shard {
    type Err = ParseShardError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = || ParseShardError(s.to_string());
        let (k, n) = s.split_once('/').ok_or_else(err)?;
        let digits = |t: &str| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit());
        if !digits(k) || !digits(n) {
            return Err(err());
        }
        let index: usize = k.parse().map_err(|_| err())?;
        let count: usize = n.parse().map_err(|_| err())?;
        if count == 0 || count > MAX_SHARDS || index >= count {
            return Err(err());
        }
        Ok(Shard { index, count })
    }
}

/// Splits work units of the given costs (rollouts) into `count` shares,
/// balanced in cost: the longest-processing-time rule (each unit, most
/// costly first, to the share with the least cost so far; ties to the
/// earlier unit and the lower share). Deterministic: every shard and the
/// merge compute the same plan from the same options. Each share lists its
/// units in their original order.
pub fn plan(costs: &[u64], count: usize) -> Vec<Vec<usize>> {
    let mut order: Vec<usize> = (0..costs.len()).collect();
    // Stable: equal costs keep the units' order.
    order.sort_by(|a, b| costs[*b].cmp(&costs[*a]));
    let mut load = vec![0u64; count];
    let mut shares = vec![Vec::new(); count];
    for u in order {
        let (k, _) = load
            .iter()
            .enumerate()
            .min_by_key(|(k, l)| (**l, *k))
            .expect("at least one shard");
        load[k] = load[k].saturating_add(costs[u]);
        shares[k].push(u);
    }
    for s in &mut shares {
        s.sort_unstable();
    }
    shares
}

/// Largest manifest read.
const MAX_MANIFEST_BYTES: u64 = 64 << 20;
/// Largest data file read.
const MAX_DATA_BYTES: u64 = 16 << 30;

/// The manifest of a finished shard ([`MANIFEST`], JSON).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: String,
    /// The sharded command (`compare`, `tball`).
    pub command: String,
    /// The motorskill version that wrote it.
    pub version: String,
    /// Its share.
    pub shard: Shard,
    /// The command's options (those a shard keeps for itself, such as
    /// `out`, `threads` and `shard`, aside, the sweep's).
    pub options: Value,
    /// Its units' names, in order.
    pub units: Vec<String>,
    /// The command's totals (e.g. rollouts).
    pub totals: Value,
    /// Its wall-clock time, s.
    pub elapsed_s: f64,
    /// Size of [`DATA`].
    pub data_bytes: u64,
    /// CRC-32 of [`DATA`].
    pub data_crc32: u32,
}

/// One finished shard's folder and manifest.
#[derive(Debug, Clone)]
pub struct ShardDir {
    /// The folder.
    pub dir: PathBuf,
    /// Its manifest.
    pub manifest: Manifest,
}

impl Manifest {
    /// The manifest of a shard of `command` written by this version (the
    /// data's size and CRC-32 are filled in by [`write_shard`]).
    pub fn new(
        command: &str,
        shard: Shard,
        options: &impl Serialize,
        units: Vec<String>,
        totals: Value,
        elapsed_s: f64,
    ) -> Result<Self> {
        Ok(Manifest {
            format: FORMAT.to_string(),
            command: command.to_string(),
            version: env!("CARGO_PKG_VERSION").to_string(),
            shard,
            options: serde_json::to_value(options)?,
            units,
            totals,
            elapsed_s,
            data_bytes: 0,
            data_crc32: 0,
        })
    }
}

/// Writes a finished shard's [`DATA`] (`data`, postcard) and [`MANIFEST`]
/// (`manifest` with the data's size and CRC-32) into `dir`; returns both
/// paths.
pub fn write_shard(
    dir: &Path,
    mut manifest: Manifest,
    data: &impl Serialize,
) -> Result<Vec<PathBuf>> {
    let bytes = postcard::to_stdvec(data).context("cannot encode the shard's results")?;
    manifest.data_bytes = bytes.len() as u64;
    manifest.data_crc32 = crc32fast::hash(&bytes);
    let data_path = dir.join(DATA);
    write_atomic(&data_path, &bytes)?;
    let manifest_path = dir.join(MANIFEST);
    let text = serde_json::to_string_pretty(&manifest)? + "\n";
    write_atomic(&manifest_path, text.as_bytes())?;
    Ok(vec![data_path, manifest_path])
}

/// Reads a shard folder's manifest. `logs` are the files a stopped shard of
/// the command may leave (a folder with one of them and no manifest is a
/// shard that did not finish).
pub fn read_manifest(dir: &Path, logs: &[&str]) -> Result<ShardDir> {
    let shown = dir.display();
    if !dir.is_dir() {
        bail!("cannot read shard {shown}: not a folder");
    }
    let path = dir.join(MANIFEST);
    if !path.exists() {
        if logs.iter().any(|l| dir.join(l).exists()) {
            bail!(
                "shard {shown} did not finish (no {MANIFEST}; a stopped shard keeps only its log): run it again"
            );
        }
        bail!(
            "{shown} is not a shard's folder: it holds no {MANIFEST} (a shard stopped by a signal writes none: run it again)"
        );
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
    let s = manifest.shard;
    if s.count == 0 || s.count > MAX_SHARDS || s.index >= s.count {
        bail!("invalid shard manifest {}: shard {s}", path.display());
    }
    Ok(ShardDir {
        dir: dir.to_path_buf(),
        manifest,
    })
}

/// Checks that `shards` are one whole sweep: one command, version, shard
/// count and options (the keys `own` aside: each shard's own), every shard
/// 0 … N−1 exactly once. Returns them by index.
pub fn check_set<'a>(shards: &'a [ShardDir], own: &[&str]) -> Result<Vec<&'a ShardDir>> {
    let first = shards.first().context("no shard to merge")?;
    for r in &shards[1..] {
        same_sweep(first, r, own)?;
    }
    let count = first.manifest.shard.count;
    let mut by_index: Vec<Option<&ShardDir>> = vec![None; count];
    for r in shards {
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
    Ok(by_index.into_iter().flatten().collect())
}

/// Refuses a shard of another sweep than `first`'s: another command,
/// version, shard count or option.
fn same_sweep(first: &ShardDir, r: &ShardDir, own: &[&str]) -> Result<()> {
    let (a, b) = (&first.manifest, &r.manifest);
    let foreign = |what: String| -> Result<()> {
        bail!(
            "shard {} is from another sweep than {}: {what}",
            r.dir.display(),
            first.dir.display()
        )
    };
    if a.command != b.command {
        return foreign(format!("a shard of {}, not of {}", b.command, a.command));
    }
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
    let sweep = |o: &Value| -> serde_json::Map<String, Value> {
        let mut v = o.as_object().cloned().unwrap_or_default();
        for k in own {
            v.remove(*k);
        }
        v
    };
    let (va, vb) = (sweep(&a.options), sweep(&b.options));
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

/// Reads and checks a shard's [`DATA`] (size and CRC-32 as its manifest
/// says), decoded.
pub fn read_data<T: DeserializeOwned>(r: &ShardDir) -> Result<T> {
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
    // Never more than the manifest says (a device or a FIFO in its place
    // is read only that far).
    let bytes = read_limited(
        &path,
        r.manifest.data_bytes.min(MAX_DATA_BYTES),
        "shard data",
    )
    .map_err(|e| damaged(&format!("cannot be read as its manifest says ({e})")))?;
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

/// Refuses to merge into one of the shards' own folders.
pub fn check_out(out: &Path, shards: &[ShardDir]) -> Result<()> {
    for r in shards {
        if out.exists()
            && let (Ok(x), Ok(y)) = (out.canonicalize(), r.dir.canonicalize())
            && x == y
        {
            bail!(
                "cannot merge into {}: it is shard {}'s folder; choose a new folder",
                out.display(),
                r.manifest.shard
            );
        }
    }
    Ok(())
}

/// Checks that a sweep of `units` work units can be split into `shard.count`
/// shares that each hold at least one unit.
pub fn check_count(shard: Shard, units: usize, what: &str) -> Result<()> {
    if shard.count > units {
        bail!(
            "invalid --shard {shard}: this sweep has {units} work units ({what}), so at most {units} shards",
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_k_of_n() {
        assert_eq!("2/4".parse::<Shard>(), Ok(Shard { index: 2, count: 4 }));
        assert_eq!(
            "0/1".parse::<Shard>().map(|s| s.to_string()),
            Ok("0/1".into())
        );
        for bad in [
            "4/4", "1/0", "-1/4", "1", "a/b", "1/4/2", " 1/4", "+1/4", "0/100001", "",
        ] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn plan_balances_and_covers_every_unit_once() {
        let costs = [10, 1, 7, 3, 3, 9, 2, 8];
        let shares = plan(&costs, 3);
        let mut all: Vec<usize> = shares.concat();
        all.sort_unstable();
        assert_eq!(all, (0..costs.len()).collect::<Vec<_>>());
        let loads: Vec<u64> = shares
            .iter()
            .map(|s| s.iter().map(|&u| costs[u]).sum())
            .collect();
        // 43 in total: 10+3+1, 9+3+2, 8+7.
        assert_eq!(loads, vec![14, 14, 15]);
        assert_eq!(plan(&costs, 3), shares, "deterministic");
        assert_eq!(plan(&[5, 5, 5, 5], 2), vec![vec![0, 2], vec![1, 3]]);
    }
}
