//! `motorskill merge SHARD_DIR... --out DIR`: the shards of one sharded
//! run joined into the outputs of the unsharded command: of `compare
//! --shard K/N` ([`motorskill_experiments::compare::merge`]) the results
//! table, tuning table, figures and log; of `tball --shard K/N`
//! ([`motorskill_experiments::tball_shard::merge`]) the curves and the
//! summary; of `skill --shard K/N` ([`motorskill_experiments::skill::output::merge`])
//! the `--out` files.

use anyhow::{Result, bail};

use motorskill_experiments::compare::{self, MergeOptions};
use motorskill_experiments::shard::{ShardDir, read_manifest};
use motorskill_experiments::tball_shard;

/// Arguments of `motorskill merge`, declared once in [`MergeOptions`].
pub type MergeArgs = MergeOptions;

/// Runs `motorskill merge`: the checks, the files in `--out`, then what
/// the unsharded command prints on stdout.
pub fn run(args: &MergeArgs) -> Result<()> {
    let read: Vec<ShardDir> = args
        .shards
        .iter()
        .map(|d| read_manifest(d, &["compare.mcap", "compare.partial.mcap"]))
        .collect::<Result<_>>()?;
    match read[0].manifest.command.as_str() {
        "compare" => merge_compare(args, &read),
        "tball" => {
            let m = tball_shard::merge(&read, &args.out)?;
            if m.json {
                motorskill_io::stdio::outln(&m.summary.to_string())?;
            } else {
                motorskill_io::stdio::outln(&m.line)?;
            }
            motorskill_io::stdio::err(&format!(
                "merge: {} shards, {} seeds of tball into {}",
                read.len(),
                m.seeds,
                args.out.display()
            ));
            Ok(())
        }
        "skill" => {
            let m = motorskill_experiments::skill::output::merge(&read, &args.out)?;
            if m.json {
                motorskill_io::stdio::outln(&m.summary.to_string())?;
            }
            motorskill_io::stdio::err(&format!(
                "merge: {} shards, {} seeds of skill into {}",
                read.len(),
                m.seeds,
                args.out.display()
            ));
            Ok(())
        }
        other => bail!(
            "shard {} is a shard of `{other}`: merge joins shards of compare, tball and skill",
            read[0].dir.display()
        ),
    }
}

fn merge_compare(args: &MergeArgs, read: &[ShardDir]) -> Result<()> {
    let staged = compare::merge_read(args, read)?;
    let s = staged.summary.clone();
    staged.install()?;
    motorskill_io::stdio::out(&s.markdown)?;
    motorskill_io::stdio::err(&format!(
        "merge: {} shards, {} configurations, {} rollouts ({} tuning, {} evaluation) into {}",
        args.shards.len(),
        s.configurations,
        s.tune_rollouts + s.eval_rollouts,
        s.tune_rollouts,
        s.eval_rollouts,
        args.out.display()
    ));
    Ok(())
}
