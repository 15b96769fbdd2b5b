//! The motorskill command line as a library.
//!
//! * [`commands`]: one module per command (clap arguments, wiring, printing);
//!   the `motorskill` binary (`src/main.rs`) only parses and dispatches;
//! * [`experiment`]: the compare experiment of Section 5.1 with its tuning
//!   grid search and results tables, and the T-ball experiment of Section 5.2;
//! * [`settings`]: the settings of a learning run (one type for flags and
//!   TOML) resolved against the tuned defaults; [`observers`]: progress bar
//!   and the signal stop; [`urdf_guard`]: the URDF pre-scan.
//!
//! The libraries it wires together live in crates of their own: the MCAP
//! run log (`motorskill-log`), the figures (`motorskill-plot`), and files,
//! signals and limits (`motorskill-io`).
//!
//! Commands use the library modules; the library modules never use
//! commands.

#![warn(missing_docs)]

pub mod commands;
pub mod experiment;
pub mod observers;
pub mod settings;
pub mod urdf_guard;
