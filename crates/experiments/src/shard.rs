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
use std::str::FromStr;

use serde::{Deserialize, Serialize};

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

/// Checks that a sweep of `units` work units can be split into `shard.count`
/// shares that each hold at least one unit.
pub fn check_count(shard: Shard, units: usize, what: &str) -> anyhow::Result<()> {
    if shard.count > units {
        anyhow::bail!(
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
