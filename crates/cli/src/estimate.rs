//! `motorskill estimate`: placeholder until the estimators land.

use anyhow::{Result, bail};
use clap::Args;

/// Arguments of `motorskill estimate`.
#[derive(Debug, Args)]
pub struct EstimateArgs {}

/// Runs `motorskill estimate`.
pub fn run(_args: &EstimateArgs) -> Result<()> {
    bail!("estimate is not implemented yet")
}
