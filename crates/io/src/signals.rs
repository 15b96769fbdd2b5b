//! SIGINT, SIGTERM and SIGHUP, handled alike: the exit code of the signal
//! (130, 143, 129), a graceful stop for long commands and an immediate,
//! clean exit otherwise.
//!
//! [`install`] (called once by `main`) starts a thread that waits for the
//! three signals ([`signal_hook::iterator::Signals`], so nothing runs inside
//! a signal handler). What a signal does depends on the mode:
//!
//! * by default (short commands: `optimum`, `rollout`, `estimate`, `plot`)
//!   the first signal removes every registered temporary file
//!   ([`register_cleanup`]) and exits at once with 128 + the signal number;
//! * after [`graceful`] (long commands: `learn`, `tball`, `compare`,
//!   `accuracy`) the first signal only sets the flag ([`received`],
//!   [`interrupt_flag`]); the command stops at the next rollout boundary,
//!   finishes its log, keeps what was done and returns [`Interrupted`], which
//!   `main` turns into one line on stderr and the signal's exit code. A
//!   second signal exits at once, as in the default mode (still without
//!   temporary files).
//!
//! SIGKILL cannot be handled: it may leave a hidden `.motorskill-*.tmp` file
//! (and a stale `.motorskill-*.lock`, which locks nothing) beside the
//! output; the previous output file itself is never touched before the new
//! one is complete (see [`crate::output`]).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};

/// One of the three signals the program handles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// SIGINT (Ctrl-C): exit code 130.
    Int,
    /// SIGTERM (`kill`, `timeout`, systemd, `docker stop`): exit code 143.
    Term,
    /// SIGHUP (the terminal closed): exit code 129.
    Hup,
}

impl Signal {
    /// The signal number.
    pub fn number(self) -> i32 {
        match self {
            Signal::Int => SIGINT,
            Signal::Term => SIGTERM,
            Signal::Hup => SIGHUP,
        }
    }

    /// The signal of a number, if it is one of the three.
    pub fn from_number(n: i32) -> Option<Self> {
        match n {
            SIGINT => Some(Signal::Int),
            SIGTERM => Some(Signal::Term),
            SIGHUP => Some(Signal::Hup),
            _ => None,
        }
    }

    /// `SIGINT`, `SIGTERM` or `SIGHUP`.
    pub fn name(self) -> &'static str {
        match self {
            Signal::Int => "SIGINT",
            Signal::Term => "SIGTERM",
            Signal::Hup => "SIGHUP",
        }
    }

    /// The conventional exit code, 128 + the signal number.
    pub fn exit_code(self) -> u8 {
        // 128 + 2, 15 or 1: always fits.
        (128 + self.number()) as u8
    }
}

impl std::fmt::Display for Signal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A command stopped by a signal after keeping what it had done; `main`
/// prints `message` as one line and exits with [`Signal::exit_code`].
#[derive(Debug, thiserror::Error)]
#[error("interrupted by {signal}: {message}")]
pub struct Interrupted {
    /// The (first) signal received.
    pub signal: Signal,
    /// What was kept, e.g. "kept 12 updates; log written to run.mcap".
    pub message: String,
}

/// The first signal received (0: none).
static RECEIVED: AtomicI32 = AtomicI32::new(0);
/// Whether the running command stops gracefully on the first signal.
static GRACEFUL: AtomicBool = AtomicBool::new(false);
static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
static INSTALLED: OnceLock<()> = OnceLock::new();

fn flag() -> &'static Arc<AtomicBool> {
    FLAG.get_or_init(|| Arc::new(AtomicBool::new(false)))
}

/// Starts the signal thread (idempotent). If the handlers cannot be
/// installed the signals keep their default action (the process dies; the
/// previous output files are still intact).
pub fn install() {
    INSTALLED.get_or_init(|| {
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
            return;
        };
        let spawned = std::thread::Builder::new()
            .name("motorskill-signals".into())
            .spawn(move || {
                for n in signals.forever() {
                    let Some(signal) = Signal::from_number(n) else {
                        continue;
                    };
                    let first = RECEIVED
                        .compare_exchange(0, n, Ordering::SeqCst, Ordering::SeqCst)
                        .is_ok();
                    flag().store(true, Ordering::SeqCst);
                    if first && GRACEFUL.load(Ordering::SeqCst) {
                        continue;
                    }
                    exit_now(signal, first);
                }
            });
        let _ = spawned;
    });
}

/// Switches to the graceful mode of long commands: the first signal only
/// sets the flag, a second one exits at once.
pub fn graceful() {
    install();
    GRACEFUL.store(true, Ordering::SeqCst);
}

/// The first signal received so far, if any.
pub fn received() -> Option<Signal> {
    Signal::from_number(RECEIVED.load(Ordering::SeqCst))
}

/// A flag set by the first signal (for the command line's interrupt observer).
pub fn interrupt_flag() -> Arc<AtomicBool> {
    Arc::clone(flag())
}

/// `Err(Interrupted)` with `message` if a signal was received.
pub fn check(message: impl FnOnce() -> String) -> Result<(), Interrupted> {
    match received() {
        Some(signal) => Err(Interrupted {
            signal,
            message: message(),
        }),
        None => Ok(()),
    }
}

/// Removes the registered files and ends the process with the exit code of
/// the first signal received, without unwinding (a second signal, or the
/// first outside the graceful mode).
fn exit_now(signal: Signal, first: bool) -> ! {
    let signal = received().unwrap_or(signal);
    {
        let mut registry = registry();
        // Newest first: a staging folder before the folder it lies in.
        for (_, path, kind) in registry.paths.drain(..).rev() {
            match kind {
                Kind::Tree if path.is_dir() => {
                    let _ = std::fs::remove_dir_all(&path);
                }
                Kind::Tree => {
                    let _ = std::fs::remove_file(&path);
                }
                Kind::EmptyDir => {
                    let _ = std::fs::remove_dir(&path);
                }
            }
        }
    }
    let what = if first {
        "stopped"
    } else {
        "signal received twice: stopped at once"
    };
    let line = format!(
        "error: interrupted by {signal}: {what}; no partial output kept (earlier files are intact)\n"
    );
    // Straight to file descriptor 2, bypassing the lock of `std::io::Stderr`
    // (the main thread may hold it); errors cannot be reported anywhere.
    raw_stderr(line.as_bytes());
    signal_hook::low_level::exit(i32::from(signal.exit_code()))
}

#[cfg(unix)]
fn raw_stderr(bytes: &[u8]) {
    use std::os::fd::FromRawFd;
    // SAFETY: fd 2 stays open for the life of the process; ManuallyDrop
    // keeps this File from closing it.
    let mut f = std::mem::ManuallyDrop::new(unsafe { std::fs::File::from_raw_fd(2) });
    let _ = f.write_all(bytes);
}

#[cfg(not(unix))]
fn raw_stderr(bytes: &[u8]) {
    let _ = std::io::stderr().write_all(bytes);
}

/// The files to remove on an immediate exit.
#[derive(Default)]
pub struct Registry {
    paths: Vec<(u64, PathBuf, Kind)>,
}

/// How a registered path is removed.
#[derive(Debug, Clone, Copy)]
enum Kind {
    /// A file, or a folder with its contents.
    Tree,
    /// A folder, only if it is empty.
    EmptyDir,
}

impl Registry {
    /// Forgets the file of `token` (it was renamed into place or removed).
    pub fn forget(&mut self, token: CleanupToken) {
        self.paths.retain(|(id, _, _)| *id != token.0);
    }
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry { paths: Vec::new() });
static NEXT_TOKEN: AtomicU64 = AtomicU64::new(1);

/// The registry, locked. Hold it across a rename that consumes a registered
/// file, so an immediate exit sees the file either before or after.
pub fn registry() -> MutexGuard<'static, Registry> {
    REGISTRY.lock().unwrap_or_else(|e| e.into_inner())
}

/// Handle of a registered file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CleanupToken(u64);

/// Registers a file (a temporary file or a lock file) or a temporary
/// folder (removed with its contents) to remove if the process exits at
/// once on a signal.
pub fn register_cleanup(path: &Path) -> CleanupToken {
    register(path, Kind::Tree)
}

/// Registers a folder the command created, removed on an immediate exit
/// only if it is still empty.
pub fn register_empty_dir_cleanup(path: &Path) -> CleanupToken {
    register(path, Kind::EmptyDir)
}

fn register(path: &Path, kind: Kind) -> CleanupToken {
    let id = NEXT_TOKEN.fetch_add(1, Ordering::Relaxed);
    registry().paths.push((id, path.to_path_buf(), kind));
    CleanupToken(id)
}

/// Forgets a registered file.
pub fn forget_cleanup(token: CleanupToken) {
    registry().forget(token);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_codes_are_128_plus_the_number() {
        assert_eq!(Signal::Int.exit_code(), 130);
        assert_eq!(Signal::Term.exit_code(), 143);
        assert_eq!(Signal::Hup.exit_code(), 129);
        for s in [Signal::Int, Signal::Term, Signal::Hup] {
            assert_eq!(Signal::from_number(s.number()), Some(s));
        }
    }

    #[test]
    fn registered_files_can_be_forgotten() {
        let t = register_cleanup(Path::new("/nonexistent/a"));
        assert!(registry().paths.iter().any(|(id, _, _)| *id == t.0));
        forget_cleanup(t);
        assert!(!registry().paths.iter().any(|(id, _, _)| *id == t.0));
    }
}
