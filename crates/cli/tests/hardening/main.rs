//! The hardening tests: issues 13 and 23 as test tables, every reproducer
//! row and every "also seen" item run against the binary, one module per
//! class. What each case must show: one line on stderr and exit code 2
//! (129/130/143 for signals, 141 quietly for a closed stdout or pipe), no
//! panic, no stray temporary file or folder, devices and symbolic links
//! untouched, an existing log or output folder intact after a failed or
//! interrupted run.
//!
//! `learn`, `tball` and `compare` are also stopped by SIGTERM mid-run:
//! each leaves a finished MCAP (read back by the mcap crate) and no
//! temporary file.
//!
//! One test binary (one link of the workspace, cheaper on CI than one per
//! module) sharing `tests/common` with the other test files.

#![cfg(unix)]

#[path = "../common/mod.rs"]
mod common;

mod folders;
mod inputs;
mod outputs;
mod signals;
mod skill;
mod support;
