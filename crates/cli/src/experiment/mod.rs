//! The experiments of the paper as library logic, driven by the commands:
//!
//! * [`compare`]: the comparison of Section 5.1 (Figs. 2–4), with a single
//!   run in [`runs`], its grid search in [`tuning`] and its results tables in
//!   [`table`];
//! * [`tball`]: the T-ball robot experiment of Section 5.2.

pub mod compare;
pub mod runs;
pub mod table;
pub mod tball;
pub mod tball_methods;
pub mod tuning;
