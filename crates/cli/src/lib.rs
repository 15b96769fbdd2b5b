//! The motorskill command line as a library: each command's arguments and
//! `run` function, plus the MCAP run log, plots and settings they share.
//! The `motorskill` binary (`src/main.rs`) only parses and dispatches.

pub mod compare;
pub mod estimate;
pub mod foxglove;
pub mod learn;
pub mod mcaplog;
pub mod optimum;
pub mod output;
pub mod plot_cmd;
pub mod plots;
pub mod rollout;
pub mod settings;
pub mod tball_cmd;
pub mod tuning;
