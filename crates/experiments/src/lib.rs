//! The experiments of the paper as library logic, driven by the `motorskill`
//! commands and usable without them:
//!
//! * [`compare`]: the comparison of Section 5.1 (Figs. 2–4), with a single
//!   run in [`runs`], its grid search in [`tuning`] and its results tables in
//!   [`table`];
//! * [`tball`]: the T-ball robot experiment of Section 5.2, with the
//!   learning methods on the T-ball and their adapters in [`tball_methods`];
//! * [`settings`]: the settings of a learning run (one type for flags and
//!   TOML) resolved against the tuned defaults; [`observers`]: progress bar,
//!   the signal stop and the divergence test;
//! * [`shard`]: sweeps split over processes (`--shard K/N`), joined again by
//!   [`compare::merge`] and [`tball_shard::merge`]; [`slurm`]: the Slurm job-array script that runs
//!   the shards of a sweep and their merge on a cluster.

#![warn(missing_docs)]

pub mod compare;
pub mod observers;
pub mod runs;
pub mod settings;
pub mod shard;
pub mod skill;
pub mod slurm;
pub mod table;
pub mod tball;
pub mod tball_file;
pub mod tball_methods;
pub mod tball_shard;
pub mod tuning;
