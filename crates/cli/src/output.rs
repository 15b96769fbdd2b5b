//! Writing output files atomically: a temporary file in the target's
//! directory, renamed into place only when complete.

use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result};

/// Checks that `path`'s directory exists and is writable, before any work starts.
pub fn check_writable(path: &Path) -> Result<()> {
    let dir = parent_dir(path);
    let probe = tempfile::Builder::new()
        .prefix(".motorskill-probe")
        .tempfile_in(dir)
        .with_context(|| format!("cannot write to {}", path.display()))?;
    drop(probe);
    Ok(())
}

fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Writes `contents` to `path` atomically.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let dir = parent_dir(path);
    let mut tmp = tempfile::Builder::new()
        .prefix(".motorskill")
        .suffix(".tmp")
        .tempfile_in(dir)
        .with_context(|| format!("cannot write to {}", path.display()))?;
    tmp.write_all(contents)
        .with_context(|| format!("cannot write {}", path.display()))?;
    // tempfile creates 0600 files; output files are ordinary documents.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .ok();
    }
    tmp.as_file().sync_all().ok();
    tmp.persist(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}
