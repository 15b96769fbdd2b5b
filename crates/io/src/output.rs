//! Output files, written so that a good file is never lost.
//!
//! [`OutputFile::create`] resolves the target first ([`resolve_target`]):
//!
//! * `-` is standard output, written directly;
//! * a character or block device, a FIFO or a socket (`/dev/null`,
//!   `/dev/stdout`, a named pipe) is opened and written directly: it is
//!   never replaced by a regular file;
//! * a symbolic link is followed (up to 40 links, also a dangling one) and
//!   its final target is written as below; the link itself stays;
//! * a regular file (or a new name) is written to a hidden temporary file
//!   `.motorskill-*.tmp` in the target's directory and renamed over the
//!   target only when complete ([`OutputFile::commit`]), with the mode (and,
//!   as root, the owner) of the file it replaces; a new file gets mode
//!   0666 less the umask. A hard-linked target is replaced under this name
//!   only: its other names keep the previous contents.
//!
//! A failed or interrupted run never replaces an existing file: it either
//! leaves nothing (dropping an [`OutputFile`] removes its temporary file) or,
//! for a run log that keeps what was done, writes the partial file beside
//! the existing one as `NAME.partial.EXT` ([`OutputFile::commit_partial`],
//! [`partial_path`]); a partial run without an existing file writes to the
//! target itself.
//!
//! While a regular target is being written it is locked
//! ([`std::fs::File::try_lock`] on `.motorskill-HASH.lock` beside it,
//! removed afterwards): a second run writing the same path fails at once
//! with one line. After SIGKILL the previous file is intact; a hidden
//! `.motorskill-*.tmp` and a stale lock file (which locks nothing) may
//! remain.
//!
//! Temporary and lock names have a fixed length, so any legal file name
//! works, and error messages name the target, never these files.

use std::fs::{File, Metadata, OpenOptions};
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, Result, bail};

use crate::signals::{CleanupToken, forget_cleanup, register_cleanup, registry};

/// The reason of an I/O error without any path in it (e.g. "No space left
/// on device (os error 28)"), so messages never show temporary names.
pub fn io_reason(e: &std::io::Error) -> String {
    match e.raw_os_error() {
        Some(code) => std::io::Error::from_raw_os_error(code).to_string(),
        None => std::io::Error::from(e.kind()).to_string(),
    }
}

/// What an output path refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TargetKind {
    /// `-`: standard output.
    Stdout,
    /// A device, FIFO or socket: written directly.
    Special,
    /// A regular file, or a name that does not exist yet.
    Regular,
}

/// A resolved output path.
#[derive(Debug, Clone)]
pub struct Target {
    /// What it is.
    pub kind: TargetKind,
    /// The path as given.
    pub requested: PathBuf,
    /// The path written: symbolic links followed.
    pub path: PathBuf,
    /// The existing regular file's metadata, if there is one.
    pub existing: Option<Metadata>,
}

/// Resolves an output path: `-`, a special file, or a regular file
/// (symbolic links followed). Fails for a directory, a missing parent
/// directory or a loop of links.
pub fn resolve_target(path: &Path) -> Result<Target> {
    let requested = path.to_path_buf();
    if path.as_os_str() == "-" {
        return Ok(Target {
            kind: TargetKind::Stdout,
            path: requested.clone(),
            requested,
            existing: None,
        });
    }
    if path.as_os_str().is_empty() {
        bail!("the output path is empty");
    }
    let mut current = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&current) {
            Ok(_) if current.starts_with("/proc") || current.starts_with("/dev/fd") => {
                // /dev/stdout, /proc/self/fd/N: the open file of a descriptor,
                // written through the descriptor, never replaced.
                return Ok(Target {
                    kind: TargetKind::Special,
                    path: requested.clone(),
                    requested,
                    existing: None,
                });
            }
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&current).map_err(|e| {
                    anyhow::anyhow!("cannot read link {}: {}", current.display(), io_reason(&e))
                })?;
                current = if link.is_absolute() {
                    link
                } else {
                    parent_dir(&current).join(link)
                };
            }
            Ok(m) if m.is_dir() => bail!("{} is a directory", path.display()),
            Ok(m) if m.is_file() => {
                return Ok(Target {
                    kind: TargetKind::Regular,
                    requested,
                    path: current,
                    existing: Some(m),
                });
            }
            Ok(_) => {
                return Ok(Target {
                    kind: TargetKind::Special,
                    requested,
                    path: current,
                    existing: None,
                });
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let dir = parent_dir(&current);
                if current.file_name().is_none() {
                    bail!("{} has no file name", path.display());
                }
                if !dir.is_dir() {
                    bail!(
                        "cannot write {}: directory {} does not exist",
                        path.display(),
                        dir.display()
                    );
                }
                return Ok(Target {
                    kind: TargetKind::Regular,
                    requested,
                    path: current,
                    existing: None,
                });
            }
            Err(e) => bail!("cannot write {}: {}", path.display(), io_reason(&e)),
        }
    }
    bail!(
        "cannot write {}: too many levels of symbolic links",
        path.display()
    )
}

/// The directory of `path` (`.` for a bare name).
pub fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Where a partial run writes beside an existing `path`:
/// `NAME.partial.EXT` (`run.mcap` → `run.partial.mcap`), the name shortened
/// to stay within 255 bytes.
pub fn partial_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let (stem, ext) = match name.rfind('.') {
        Some(i) if i > 0 => (&name[..i], &name[i..]),
        _ => (name.as_str(), ""),
    };
    const MARK: &str = ".partial";
    let mut stem = stem.to_string();
    while stem.len() + MARK.len() + ext.len() > 255 && !stem.is_empty() {
        stem.pop();
    }
    path.with_file_name(format!("{stem}{MARK}{ext}"))
}

/// A unique, fixed-length hidden name in `dir`.
fn temp_name(dir: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    dir.join(format!(
        ".motorskill-{:x}-{n:x}-{nanos:08x}.tmp",
        std::process::id()
    ))
}

/// FNV-1a, 64 bits: a stable hash of a file name for its lock file.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// An exclusive lock on writing one path, held until dropped.
#[derive(Debug)]
pub struct PathLock {
    file: Option<File>,
    path: PathBuf,
    token: CleanupToken,
}

impl PathLock {
    /// Locks writing `target` (a resolved regular path): fails at once if
    /// another run holds the lock.
    pub fn acquire(target: &Path, shown: &Path) -> Result<Self> {
        let dir = parent_dir(target);
        let name = target.file_name().unwrap_or_default();
        let lock_path = dir.join(format!(
            ".motorskill-{:016x}.lock",
            fnv1a(name.as_encoded_bytes())
        ));
        for _ in 0..20 {
            let token = register_cleanup(&lock_path);
            let file = match OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&lock_path)
            {
                Ok(f) => f,
                Err(e) => {
                    forget_cleanup(token);
                    bail!("cannot write {}: {}", shown.display(), io_reason(&e));
                }
            };
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    forget_cleanup(token);
                    bail!(
                        "{} is being written by another motorskill run; wait for it or choose another path",
                        shown.display()
                    );
                }
                Err(std::fs::TryLockError::Error(e)) => {
                    forget_cleanup(token);
                    bail!("cannot lock {}: {}", shown.display(), io_reason(&e));
                }
            }
            // The holder before us may have removed the file after we opened
            // it: then we locked an orphan and must try again.
            if same_file(&file, &lock_path) {
                return Ok(Self {
                    file: Some(file),
                    path: lock_path,
                    token,
                });
            }
            forget_cleanup(token);
        }
        bail!(
            "cannot lock {}: the lock file keeps changing",
            shown.display()
        )
    }
}

#[cfg(unix)]
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_file: &File, path: &Path) -> bool {
    path.exists()
}

impl Drop for PathLock {
    fn drop(&mut self) {
        let mut reg = registry();
        // Remove while still locked, then unlock by closing.
        let _ = std::fs::remove_file(&self.path);
        reg.forget(self.token);
        drop(self.file.take());
    }
}

enum Sink {
    Stdout(std::io::Stdout),
    Direct(File),
    Temp {
        file: File,
        path: PathBuf,
        token: CleanupToken,
    },
    Done,
}

/// An output being written (see the [module](self) docs): write to it, then
/// [`commit`](OutputFile::commit) it; dropped without a commit it leaves
/// the target as it was.
pub struct OutputFile {
    sink: Sink,
    target: Target,
    /// Bytes written (the stream position of a sink that cannot seek).
    position: u64,
    _lock: Option<PathLock>,
}

impl std::fmt::Debug for OutputFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OutputFile")
            .field("target", &self.target.requested)
            .finish_non_exhaustive()
    }
}

impl OutputFile {
    /// Opens an output: standard output, a special file directly, or a
    /// locked temporary file beside a regular target.
    pub fn create(path: &Path) -> Result<Self> {
        let target = resolve_target(path)?;
        let shown = target.requested.clone();
        let (sink, lock) = match target.kind {
            TargetKind::Stdout => (Sink::Stdout(std::io::stdout()), None),
            TargetKind::Special => {
                let file = OpenOptions::new()
                    .write(true)
                    .open(&target.path)
                    .map_err(|e| {
                        anyhow::anyhow!("cannot write {}: {}", shown.display(), io_reason(&e))
                    })?;
                (Sink::Direct(file), None)
            }
            TargetKind::Regular => {
                let lock = PathLock::acquire(&target.path, &shown)?;
                let dir = parent_dir(&target.path);
                let (file, path, token) = create_temp(dir, &shown)?;
                if let Some(m) = &target.existing {
                    keep_metadata(&file, m);
                }
                (Sink::Temp { file, path, token }, Some(lock))
            }
        };
        Ok(Self {
            sink,
            target,
            position: 0,
            _lock: lock,
        })
    }

    /// The resolved target.
    pub fn target(&self) -> &Target {
        &self.target
    }

    /// Whether the output can seek (a regular file); MCAP is written
    /// without seeking otherwise.
    pub fn can_seek(&self) -> bool {
        matches!(self.sink, Sink::Temp { .. })
    }

    /// The file being written, if it is one.
    pub fn file(&self) -> Option<&File> {
        match &self.sink {
            Sink::Direct(f) | Sink::Temp { file: f, .. } => Some(f),
            _ => None,
        }
    }

    /// Finishes a complete output: flushes it and, for a regular target,
    /// syncs the temporary file and renames it over the target. Returns the
    /// path written (as given).
    pub fn commit(self) -> Result<PathBuf> {
        self.finish(false)
    }

    /// Finishes a partial output (an interrupted or failed run that keeps
    /// what it did): like [`commit`](Self::commit), but if a regular file
    /// exists at the target it is kept and the output goes to
    /// [`partial_path`] beside it. Returns the path written.
    pub fn commit_partial(self) -> Result<PathBuf> {
        self.finish(true)
    }

    fn finish(mut self, partial: bool) -> Result<PathBuf> {
        let shown = self.target.requested.clone();
        let werr = |e: std::io::Error| write_error(&shown, &e);
        match std::mem::replace(&mut self.sink, Sink::Done) {
            Sink::Stdout(mut s) => {
                s.flush().map_err(werr)?;
                Ok(shown)
            }
            Sink::Direct(mut f) => {
                f.flush().map_err(werr)?;
                Ok(shown)
            }
            Sink::Temp { file, path, token } => {
                let result = (|| -> Result<PathBuf> {
                    file.sync_all().map_err(werr)?;
                    drop(file);
                    let exists = std::fs::symlink_metadata(&self.target.path).is_ok();
                    let (dest, shown_dest) = if partial && exists {
                        (
                            partial_path(&self.target.path),
                            partial_path(&self.target.requested),
                        )
                    } else {
                        (self.target.path.clone(), shown.clone())
                    };
                    let mut reg = registry();
                    std::fs::rename(&path, &dest).map_err(werr)?;
                    reg.forget(token);
                    drop(reg);
                    if let Ok(d) = File::open(parent_dir(&dest)) {
                        let _ = d.sync_all();
                    }
                    Ok(shown_dest)
                })();
                if result.is_err() {
                    let mut reg = registry();
                    let _ = std::fs::remove_file(&path);
                    reg.forget(token);
                }
                result
            }
            Sink::Done => Ok(shown),
        }
    }
}

/// The error of a failed write to `shown`: a closed pipe is
/// [`StdoutError::Closed`](crate::stdio::StdoutError) (a quiet exit), any
/// other error one line naming `shown` and the reason.
pub fn write_error(shown: &Path, e: &std::io::Error) -> anyhow::Error {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        anyhow::Error::new(crate::stdio::StdoutError::Closed)
    } else {
        anyhow::anyhow!("cannot write {}: {}", shown.display(), io_reason(e))
    }
}

fn create_temp(dir: &Path, shown: &Path) -> Result<(File, PathBuf, CleanupToken)> {
    for _ in 0..100 {
        let path = temp_name(dir);
        let token = register_cleanup(&path);
        let mut options = OpenOptions::new();
        options.write(true).read(true).create_new(true);
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt;
            options.mode(0o666);
        }
        match options.open(&path) {
            Ok(f) => return Ok((f, path, token)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => forget_cleanup(token),
            Err(e) => {
                forget_cleanup(token);
                bail!("cannot write {}: {}", shown.display(), io_reason(&e));
            }
        }
    }
    bail!("cannot write {}: no free temporary name", shown.display())
}

/// Gives the new file the mode and (best effort, as root) owner of the file
/// it replaces.
fn keep_metadata(file: &File, existing: &Metadata) {
    #[cfg(unix)]
    {
        use std::os::unix::fs::{MetadataExt, PermissionsExt};
        let _ = std::os::unix::fs::fchown(file, Some(existing.uid()), Some(existing.gid()));
        let _ = file.set_permissions(std::fs::Permissions::from_mode(existing.mode() & 0o7777));
    }
    #[cfg(not(unix))]
    {
        let _ = file.set_permissions(existing.permissions());
    }
}

impl Write for OutputFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = match &mut self.sink {
            Sink::Stdout(s) => s.write(buf)?,
            Sink::Direct(f) | Sink::Temp { file: f, .. } => f.write(buf)?,
            Sink::Done => return Err(std::io::Error::other("output already finished")),
        };
        self.position += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.sink {
            Sink::Stdout(s) => s.flush(),
            Sink::Direct(f) | Sink::Temp { file: f, .. } => f.flush(),
            Sink::Done => Ok(()),
        }
    }
}

impl Seek for OutputFile {
    /// A regular file seeks; other outputs only report their position.
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        match (&mut self.sink, pos) {
            (Sink::Temp { file, .. }, pos) => {
                let p = file.seek(pos)?;
                self.position = p;
                Ok(p)
            }
            (_, SeekFrom::Current(0)) => Ok(self.position),
            _ => Err(std::io::Error::new(
                std::io::ErrorKind::Unsupported,
                "the output cannot seek",
            )),
        }
    }
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        if let Sink::Temp { path, token, .. } = std::mem::replace(&mut self.sink, Sink::Done) {
            let mut reg = registry();
            let _ = std::fs::remove_file(&path);
            reg.forget(token);
        }
    }
}

/// Checks that `path` can be written (it resolves to `-`, a special file or
/// a regular file in a writable directory), before any work starts.
pub fn check_writable(path: &Path) -> Result<()> {
    let target = resolve_target(path)?;
    if target.kind == TargetKind::Regular {
        let (file, tmp, token) = create_temp(parent_dir(&target.path), path)?;
        drop(file);
        let mut reg = registry();
        let _ = std::fs::remove_file(&tmp);
        reg.forget(token);
    }
    Ok(())
}

/// Writes `contents` to `path` as a complete output (see the
/// [module](self) docs: atomically for a regular file, directly for `-` or
/// a special file).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let mut out = OutputFile::create(path)?;
    out.write_all(contents).map_err(|e| write_error(path, &e))?;
    out.commit().map(|_| ())
}

/// [`write_atomic`] with a context naming what is written.
pub fn write_output(path: &Path, contents: &[u8], what: &str) -> Result<()> {
    write_atomic(path, contents).with_context(|| format!("writing {what}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partial_names_stay_within_255_bytes() {
        assert_eq!(
            partial_path(Path::new("d/run.mcap")),
            Path::new("d/run.partial.mcap")
        );
        assert_eq!(partial_path(Path::new("noext")), Path::new("noext.partial"));
        let long = format!("{}.mcap", "x".repeat(250));
        let p = partial_path(Path::new(&long));
        let n = p.file_name().unwrap().len();
        assert_eq!(n, 255);
        assert!(p.to_string_lossy().ends_with(".partial.mcap"));
    }

    #[test]
    fn a_dropped_output_leaves_the_old_file_and_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.txt");
        std::fs::write(&p, "old").unwrap();
        {
            let mut o = OutputFile::create(&p).unwrap();
            o.write_all(b"new").unwrap();
        }
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }

    #[test]
    fn a_second_writer_of_one_path_fails_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.txt");
        let a = OutputFile::create(&p).unwrap();
        let err = OutputFile::create(&p).unwrap_err().to_string();
        assert!(err.contains("another motorskill run"), "{err}");
        drop(a);
        let b = OutputFile::create(&p).unwrap();
        b.commit().unwrap();
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn symlinks_are_followed_and_modes_kept() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.txt");
        std::fs::write(&real, "old").unwrap();
        std::fs::set_permissions(&real, std::fs::Permissions::from_mode(0o600)).unwrap();
        let link = dir.path().join("link.txt");
        std::os::unix::fs::symlink("real.txt", &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read_to_string(&real).unwrap(), "new");
        let mode = std::fs::metadata(&real).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o600);
        write_atomic(Path::new("/dev/null"), b"discarded").unwrap();
    }

    #[test]
    fn partial_outputs_go_beside_an_existing_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run.mcap");
        let mut o = OutputFile::create(&p).unwrap();
        o.write_all(b"first").unwrap();
        assert_eq!(o.commit_partial().unwrap(), p, "no file yet: the target");
        let mut o = OutputFile::create(&p).unwrap();
        o.write_all(b"second").unwrap();
        let beside = o.commit_partial().unwrap();
        assert_eq!(beside, dir.path().join("run.partial.mcap"));
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "first");
        assert_eq!(std::fs::read_to_string(&beside).unwrap(), "second");
    }
}
