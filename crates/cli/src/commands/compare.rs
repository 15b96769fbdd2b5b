//! `motorskill compare`: the comparison of Section 5.1 (Figs. 2–4); the
//! experiment itself, its tuning and outputs are described in
//! [`crate::experiment::compare`].

use anyhow::Result;

use crate::experiment::compare::{self, CompareOptions};

/// Arguments of `motorskill compare`: the experiment's options, declared
/// once in [`CompareOptions`].
pub type CompareArgs = CompareOptions;

/// Runs `motorskill compare`: the comparison, its report (the rollout rate
/// on stderr, `results.md` on stdout), then the files into `--out`.
pub fn run(args: &CompareArgs) -> Result<()> {
    let staged = compare::run(args)?;
    let s = &staged.summary;
    let total = s.tune_rollouts + s.eval_rollouts;
    eprintln!(
        "compare: {total} rollouts ({} tuning, {} evaluation) in {:.1} s: {:.0} rollouts/s",
        s.tune_rollouts,
        s.eval_rollouts,
        s.elapsed_s,
        total as f64 / s.elapsed_s.max(1e-9)
    );
    print!("{}", s.markdown);
    staged.install()
}
