//! One module per `motorskill` command: its clap arguments, the wiring of
//! the library (experiments, run log, plots, settings) and what it prints.
//! Commands do not use one another.

pub mod compare;
