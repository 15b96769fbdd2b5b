//! `motorskill plot FILE.mcap [--out DIR]`: the figures of an existing log
//! (which figures: [`crate::plot::from_log`]).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::plot::plot_log;

/// Arguments of `motorskill plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The MCAP log written by `motorskill learn --log` or `motorskill compare`.
    pub file: PathBuf,
    /// Output directory (created if missing).
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
}

/// Runs `motorskill plot`.
pub fn run(args: &PlotArgs) -> Result<()> {
    let files = plot_log(&args.file, &args.out)?;
    for f in files {
        eprintln!("wrote {}", f.display());
    }
    Ok(())
}
