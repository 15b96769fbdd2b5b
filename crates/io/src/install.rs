//! Output folders: locked while a run writes into them ([`lock_folder`]),
//! and filled in one step from a staging folder ([`install_files`]) so a
//! failed run changes nothing in them.
//!
//! `compare --out`, `tball --out` and `plot --out` write several files into
//! one folder. Each run first takes the folder's lock (a file lock, as
//! [`crate::output`] takes for one output file) and the lock of each file it
//! names in advance (`compare.mcap`, so `learn --log D/compare.mcap` and
//! `compare --out D` exclude each other): a second run into the same folder
//! stops at once with one line. The files are written into a hidden staging
//! folder inside the output folder and moved into place only when all are
//! complete: every destination is checked first (a folder where a file goes
//! refuses the whole install), the files they replace are moved aside, and a
//! rename that still fails puts everything back.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};

use crate::output::{PathLock, io_reason, partial_path};

/// The locks of one output folder, held until dropped.
#[derive(Debug)]
pub struct FolderLock {
    _locks: Vec<PathLock>,
}

/// Makes the output folder `dir` if it is missing (its parents too) and locks it
/// ([`lock_folder`]); the flag says whether this call made it: only then is the folder
/// the caller's to remove again after a failure. `create_dir` (not `_all`) decides, so
/// two runs starting into the same new folder cannot both take it for their own, and a
/// dangling symbolic link is an error, never a folder to remove.
pub fn make_and_lock(dir: &Path) -> Result<(FolderLock, bool)> {
    let cannot = |e: &std::io::Error| {
        anyhow::anyhow!(
            "cannot create output directory {}: {}",
            dir.display(),
            crate::output::io_reason(e)
        )
    };
    let made = match std::fs::create_dir(dir) {
        Ok(()) => true,
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => false,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
                std::fs::create_dir_all(parent).map_err(|e| cannot(&e))?;
            }
            match std::fs::create_dir(dir) {
                Ok(()) => true,
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => false,
                Err(e) => return Err(cannot(&e)),
            }
        }
        Err(e) => return Err(cannot(&e)),
    };
    if !dir.is_dir() {
        anyhow::bail!(
            "cannot create output directory {}: not a directory",
            dir.display()
        );
    }
    Ok((lock_folder(dir, &[])?, made))
}

/// Locks writing into `dir` (an existing folder) and writing each of
/// `names` in it; fails at once, in one line, if another motorskill run
/// holds one of them.
pub fn lock_folder(dir: &Path, names: &[&str]) -> Result<FolderLock> {
    let mut locks = vec![PathLock::acquire(&dir.join(".motorskill-folder"), dir)?];
    for name in names {
        let path = dir.join(name);
        locks.push(PathLock::acquire(&path, &path)?);
    }
    Ok(FolderLock { _locks: locks })
}

/// Moves `files` (complete, in a staging folder on the same file system)
/// into `out` under their file names, as one step: after a failure `out` is
/// as it was. `stale` lists files of `out` to remove with the install (an
/// earlier run's outputs this one does not replace). With `partial`, a
/// file that exists in `out` is kept and the new one goes beside it as
/// `NAME.partial.EXT` ([`partial_path`]). Only regular files are replaced;
/// `aside` (a new folder inside the staging folder) holds the replaced
/// files until the install is done.
///
/// An immediate exit on a second signal waits for the install to finish
/// (it holds the [signal registry](crate::signals::registry)), so it never
/// sees half an install.
pub fn install_files(
    out: &Path,
    files: &[PathBuf],
    partial: bool,
    stale: &[PathBuf],
    aside: &Path,
) -> Result<()> {
    // 1. Every destination, checked before anything moves.
    let mut plan = Vec::with_capacity(files.len());
    for f in files {
        let name = f.file_name().unwrap_or_default();
        let mut dest = out.join(name);
        if partial && std::fs::symlink_metadata(&dest).is_ok() {
            dest = partial_path(&dest);
        }
        if let Ok(m) = std::fs::symlink_metadata(&dest)
            && !m.is_file()
        {
            bail!(
                "cannot write {}: it exists and is not a regular file; nothing in {} was changed",
                dest.display(),
                out.display()
            );
        }
        plan.push((f.clone(), dest));
    }
    let _registry = crate::signals::registry();
    std::fs::create_dir_all(aside)
        .map_err(|e| anyhow::anyhow!("cannot write to {}: {}", out.display(), io_reason(&e)))?;
    // 2. Aside: the files replaced or removed; 3. the new files in place.
    let mut moved_aside: Vec<(PathBuf, PathBuf)> = Vec::new();
    let mut placed: Vec<PathBuf> = Vec::new();
    let replaced = plan
        .iter()
        .map(|(_, d)| d)
        .filter(|d| std::fs::symlink_metadata(d).is_ok());
    let mut failure = None;
    for (i, old) in stale.iter().chain(replaced).enumerate() {
        let to = aside.join(format!("{i}"));
        if let Err(e) = std::fs::rename(old, &to) {
            failure = Some(format!(
                "cannot replace {}: {}",
                old.display(),
                io_reason(&e)
            ));
            break;
        }
        moved_aside.push((old.clone(), to));
    }
    if failure.is_none() {
        for (src, dest) in &plan {
            if let Err(e) = std::fs::rename(src, dest) {
                failure = Some(format!(
                    "cannot write {}: {}",
                    dest.display(),
                    io_reason(&e)
                ));
                break;
            }
            placed.push(dest.clone());
        }
    }
    if let Some(message) = failure {
        // Put everything back.
        for d in placed.iter().rev() {
            let _ = std::fs::remove_file(d);
        }
        for (old, to) in moved_aside.iter().rev() {
            let _ = std::fs::rename(to, old);
        }
        bail!("{message}; nothing in {} was changed", out.display());
    }
    let _ = std::fs::remove_dir_all(aside);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_at_a_destination_changes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path();
        std::fs::write(out.join("a.csv"), "old a").unwrap();
        std::fs::create_dir(out.join("b.svg")).unwrap();
        std::fs::write(out.join("stale.png"), "stale").unwrap();
        let staging = tempfile::tempdir_in(out).unwrap();
        let files: Vec<PathBuf> = ["a.csv", "b.svg"]
            .iter()
            .map(|n| {
                let p = staging.path().join(n);
                std::fs::write(&p, "new").unwrap();
                p
            })
            .collect();
        let aside = staging.path().join(".replaced");
        let err = install_files(out, &files, false, &[out.join("stale.png")], &aside)
            .unwrap_err()
            .to_string();
        assert!(err.contains("b.svg") && err.contains("nothing"), "{err}");
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "old a");
        assert!(out.join("stale.png").exists());
        std::fs::remove_dir(out.join("b.svg")).unwrap();
        install_files(out, &files, false, &[out.join("stale.png")], &aside).unwrap();
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "new");
        assert!(!out.join("stale.png").exists());
    }

    #[test]
    fn partial_installs_go_beside_and_locks_exclude() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path();
        std::fs::write(out.join("a.csv"), "old").unwrap();
        let staging = tempfile::tempdir_in(out).unwrap();
        let f = staging.path().join("a.csv");
        std::fs::write(&f, "part").unwrap();
        install_files(out, &[f], true, &[], &staging.path().join(".r")).unwrap();
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "old");
        assert_eq!(
            std::fs::read_to_string(out.join("a.partial.csv")).unwrap(),
            "part"
        );
        let held = lock_folder(out, &["x.mcap"]).unwrap();
        let err = lock_folder(out, &[]).unwrap_err().to_string();
        assert!(err.contains("another motorskill run"), "{err}");
        let err = PathLock::acquire(&out.join("x.mcap"), Path::new("x.mcap"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("another motorskill run"), "{err}");
        drop(held);
        lock_folder(out, &["x.mcap"]).unwrap();
    }
}
