//! `motorskill compare`: the comparison of Section 5.1 (Figs. 2–4); the
//! experiment itself, its tuning and outputs are described in
//! [`crate::experiment::compare`].

use anyhow::Result;

use crate::experiment::compare::{self, CompareOptions};
use motorskill_io::signals::Interrupted;

/// Arguments of `motorskill compare`: the experiment's options, declared
/// once in [`CompareOptions`].
pub type CompareArgs = CompareOptions;

/// Runs `motorskill compare`: the comparison, its report (the rollout rate
/// on stderr, `results.md` on stdout) and the files in `--out`; after a
/// signal, what was finished and [`Interrupted`].
pub fn run(args: &CompareArgs) -> Result<()> {
    let staged = compare::run(args)?;
    let s = staged.summary.clone();
    // The files first: a closed stdout must not cost the results.
    staged.install()?;
    motorskill_io::stdio::out(&s.markdown)?;
    if let Some(signal) = s.interrupted {
        // An interrupted comparison reports in its one error line.
        return Err(Interrupted {
            signal,
            message: format!(
                "kept {} of {} configurations finished and the log of every run so far in {}",
                s.finished,
                s.configurations,
                args.out.display()
            ),
        }
        .into());
    }
    let total = s.tune_rollouts + s.eval_rollouts;
    motorskill_io::stdio::err(&format!(
        "compare: {total} rollouts ({} tuning, {} evaluation) in {:.1} s: {:.0} rollouts/s",
        s.tune_rollouts,
        s.eval_rollouts,
        s.elapsed_s,
        total as f64 / s.elapsed_s.max(1e-9)
    ));
    Ok(())
}
