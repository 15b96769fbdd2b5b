//! One module per `motorskill` command: its clap arguments, the wiring of
//! the library (experiments, run log, plots, settings) and what it prints.
//! Commands do not use one another, except that `slurm` parses the options
//! of the commands it shards (`compare`, `tball`, `skill`) as they will, and
//! resolves `tball`'s task file as `tball` does.

pub mod accuracy;
pub mod compare;
pub mod estimate;
pub mod learn;
pub mod merge;
pub mod optimum;
pub mod plot;
pub mod rollout;
pub mod skill;
pub mod slurm;
pub mod tball;
