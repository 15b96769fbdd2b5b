//! The output folder of a comparison: what it may hold, and the staging
//! directory and lock a run writes under.

use std::path::Path;

use anyhow::{Context, Result, bail};
use motorskill_io::install::{FolderLock, lock_folder};

/// Stems of the figures a comparison draws ([`figures_from_log`]), each
/// written as `.svg` and `.png`.
const FIGURE_STEMS: [&str; 6] = [
    "fig2_reach_dmp",
    "fig2_reach_spline",
    "fig3_via_dmp",
    "fig3_via_spline",
    "fig4_learning_curves",
    "fig4b_parameter_space",
];

/// Names of the files a comparison writes into `--out` (besides the
/// figures of [`FIGURE_STEMS`]).
/// A shard (`--shard K/N`) writes the log and its manifest and data.
pub(super) const OUTPUT_FILES: [&str; 6] = [
    "compare.mcap",
    "results.csv",
    "results.md",
    "tuning.rs",
    crate::shard::MANIFEST,
    crate::shard::DATA,
];

/// Whether `name` is a file a comparison writes into `--out`: an output,
/// its `NAME.partial.EXT` of an interrupted run, or a hidden file or
/// folder the program left after SIGKILL (`.motorskill-*`).
pub(super) fn is_compare_output(name: &str) -> bool {
    if name.starts_with(".motorskill-") {
        return true;
    }
    let plain = name.replacen(".partial.", ".", 1);
    OUTPUT_FILES.contains(&plain.as_str())
        || FIGURE_STEMS.iter().any(|stem| {
            plain
                .strip_prefix(stem)
                .is_some_and(|ext| ext == ".svg" || ext == ".png")
        })
}

/// The entries of an existing `--out` that a comparison did not write
/// (sorted), which it refuses to mix its figures with.
fn foreign_entries(dir: &Path) -> Result<Vec<String>> {
    let mut foreign = Vec::new();
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read output directory {}", dir.display()))?;
    for e in entries {
        let e = e.with_context(|| format!("cannot read output directory {}", dir.display()))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if !is_compare_output(&name) {
            foreign.push(name);
        }
    }
    foreign.sort();
    Ok(foreign)
}

/// Creates `dir` if missing and returns a staging directory inside it. An
/// existing `dir` may hold only what an earlier comparison wrote (it is
/// replaced as a whole by a finished run, see [`Staged::install`]):
/// anything else is refused, so figures of different runs never mix.
pub(super) fn prepare_out(dir: &Path) -> Result<(bool, tempfile::TempDir, FolderLock)> {
    let created = !dir.exists();
    if !created {
        if !dir.is_dir() {
            bail!(
                "cannot use output directory {}: it exists and is not a directory",
                dir.display()
            );
        }
        let foreign = foreign_entries(dir)?;
        if let Some(first) = foreign.first() {
            let more = match foreign.len() {
                1 => String::new(),
                n => format!(" and {} more", n - 1),
            };
            bail!(
                "output directory {} holds files compare does not write ({first}{more}); choose an empty or new folder",
                dir.display()
            );
        }
    }
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    if created {
        motorskill_io::signals::register_empty_dir_cleanup(dir);
    }
    // The folder and its log, locked for the whole run (a second compare,
    // or `learn --log DIR/compare.mcap`, stops at once).
    let staging = lock_folder(dir, &OUTPUT_FILES).and_then(|lock| {
        tempfile::Builder::new()
            .prefix(".motorskill-compare-")
            .tempdir_in(dir)
            .map(|s| (s, lock))
            .map_err(|e| {
                anyhow::anyhow!(
                    "cannot write to output directory {}: {}",
                    dir.display(),
                    motorskill_io::output::io_reason(&e)
                )
            })
    });
    match staging {
        Ok((s, lock)) => Ok((created, s, lock)),
        Err(e) => {
            if created {
                let _ = std::fs::remove_dir(dir);
            }
            Err(e)
        }
    }
}
