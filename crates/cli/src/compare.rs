//! Placeholder: this command is being written.

use anyhow::{Result, bail};
use clap::Args;

/// Arguments (not yet defined).
#[derive(Debug, Args)]
pub struct CompareArgs {}

/// Runs the command.
pub fn run(_args: &CompareArgs) -> Result<()> {
    bail!("this command is not implemented yet")
}
