//! The motorskill command line as a library.
//!
//! * [`commands`]: one module per command (clap arguments, wiring, printing);
//!   the `motorskill` binary (`src/main.rs`) only parses and dispatches;
//! * [`urdf_guard`]: the URDF pre-scan (from `motorskill-io`, where the skill
//!   runner's library uses it too).
//!
//! The libraries it wires together live in crates of their own: the
//! experiments and the settings of a run (`motorskill-experiments`), the MCAP
//! run log (`motorskill-log`), the figures (`motorskill-plot`), and files,
//! signals and limits (`motorskill-io`).
//!
//! Commands use the library modules; the library modules never use
//! commands.

#![warn(missing_docs)]

pub mod commands;
pub use motorskill_io::urdf_guard;
