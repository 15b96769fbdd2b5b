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
//!   the signal stop and the divergence test.

#![warn(missing_docs)]

pub mod compare;
pub mod observers;
pub mod runs;
pub mod settings;
pub mod table;
pub mod tball;
pub mod tball_methods;
pub mod tuning;
