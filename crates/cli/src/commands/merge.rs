//! `motorskill merge SHARD_DIR... --out DIR`: the shards of one sharded
//! comparison (`compare --shard K/N`) joined into the outputs of the
//! unsharded `compare`; the checks and the outputs are described in
//! [`motorskill_experiments::compare::merge`].

use anyhow::Result;

use motorskill_experiments::compare::{self, MergeOptions};

/// Arguments of `motorskill merge`, declared once in [`MergeOptions`].
pub type MergeArgs = MergeOptions;

/// Runs `motorskill merge`: the checks, the files in `--out`, then
/// `results.md` on stdout.
pub fn run(args: &MergeArgs) -> Result<()> {
    let staged = compare::merge(args)?;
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
