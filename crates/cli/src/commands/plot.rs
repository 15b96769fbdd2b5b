//! `motorskill plot FILE.mcap [--out DIR]`: the figures of an existing log
//! (which figures: [`motorskill_plot::from_log`]).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use motorskill_io::stdio;
use motorskill_log::read_log;
use motorskill_plot::figures_from_log;

/// Arguments of `motorskill plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The MCAP log written by `motorskill learn --log` or `motorskill compare`.
    pub file: PathBuf,
    /// Output directory (created if missing; removed again if the run fails
    /// after creating it).
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
}

/// Runs `motorskill plot`: reads the log first, then creates the output
/// directory; a failure after that removes what this run created.
pub fn run(args: &PlotArgs) -> Result<()> {
    let contents = read_log(&args.file)?;
    let created = create_dirs(&args.out)?;
    let result = figures_from_log(&contents, &args.out)
        .with_context(|| format!("cannot plot {}", args.file.display()));
    let files = match result {
        Ok(f) => f,
        Err(e) => {
            if let Some(top) = created.first() {
                let _ = std::fs::remove_dir_all(top);
            }
            return Err(e);
        }
    };
    for f in files {
        stdio::err(&format!("wrote {}", f.display()));
    }
    Ok(())
}

/// Creates `dir` and its missing parents; returns the ones created, the
/// outermost first.
fn create_dirs(dir: &std::path::Path) -> Result<Vec<PathBuf>> {
    let mut missing = Vec::new();
    let mut d = Some(dir);
    while let Some(p) = d {
        if p.as_os_str().is_empty() || p.exists() {
            break;
        }
        missing.push(p.to_path_buf());
        d = p.parent();
    }
    missing.reverse();
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    Ok(missing)
}
