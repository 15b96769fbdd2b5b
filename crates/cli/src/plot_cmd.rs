//! Placeholder: this command is being written.

use anyhow::{Result, bail};
use clap::Args;

/// Arguments (not yet defined).
#[derive(Debug, Args)]
pub struct PlotArgs {}

/// Runs the command.
pub fn run(_args: &PlotArgs) -> Result<()> {
    bail!("this command is not implemented yet")
}
