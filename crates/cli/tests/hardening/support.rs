//! Helpers of the hardening tests: running the binary, checking one-line
//! errors and exit codes, signals, stray files, reading logs back.

use std::path::{Path, PathBuf};
use std::process::{Child, Command as Std, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::{files_in, motorskill};

pub(crate) fn bin() -> PathBuf {
    assert_cmd::cargo::cargo_bin("motorskill")
}

pub(crate) fn run(args: &[&str]) -> Output {
    motorskill().args(args).output().unwrap()
}

pub(crate) fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Exit `code`, exactly one line on stderr, no panic.
#[track_caller]
pub(crate) fn one_line(out: &Output, code: i32, what: &str) -> String {
    let err = text(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(code),
        "{what}: exit {:?}, stderr {err:?}",
        out.status
    );
    assert!(!err.contains("panicked"), "{what}: panic: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{what}: not one line: {err:?}"
    );
    err
}

/// A usage or runtime error: exit 2, one line starting with `error: `.
#[track_caller]
pub(crate) fn error_line(args: &[&str], needle: &str) -> String {
    let out = run(args);
    let err = one_line(&out, 2, &format!("{args:?}"));
    assert!(err.starts_with("error: "), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: {err:?} lacks {needle:?}");
    err
}

/// No hidden temporary or lock file (or folder) in `dir`.
#[track_caller]
pub(crate) fn no_stray_files(dir: &Path) {
    for name in files_in(dir) {
        assert!(
            !(name.starts_with('.') && (name.ends_with(".tmp") || name.ends_with(".lock")))
                && !name.starts_with(".motorskill"),
            "stray file {name} in {}",
            dir.display()
        );
    }
}

pub(crate) fn spawn(args: &[&str]) -> Child {
    Std::new(bin())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

pub(crate) fn kill(child: &Child, signal: &str) {
    let ok = Std::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// Waits for `path` to exist (a run has started writing), at most `secs`.
pub(crate) fn wait_for(cond: impl Fn() -> bool, secs: f64) {
    let start = Instant::now();
    while !cond() && start.elapsed().as_secs_f64() < secs {
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A hidden temporary file exists in `dir` (a run is writing).
pub(crate) fn writing(dir: &Path) -> bool {
    files_in(dir).iter().any(|n| n.ends_with(".tmp"))
}

/// Reads a log back with the mcap crate: (messages, has the results record).
pub(crate) fn read_mcap(path: &Path) -> (usize, serde_json::Value) {
    let bytes = std::fs::read(path).unwrap();
    let mut n = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        m.unwrap();
        n += 1;
    }
    let contents = motorskill_log::read_log(path).unwrap();
    (n, contents.results)
}

/// A good log to protect: a short finished learn run.
pub(crate) fn good_log(path: &Path) -> Vec<u8> {
    let out = run(&["learn", "--rollouts", "30", "--log", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    std::fs::read(path).unwrap()
}

pub(crate) const LONG_LEARN: &[&str] = &["learn", "--rollouts", "100000000", "--json"];

pub(crate) fn long_learn_with(log: &Path) -> Vec<String> {
    let mut a: Vec<String> = LONG_LEARN.iter().map(|s| s.to_string()).collect();
    a.extend(["--log".into(), log.to_str().unwrap().into()]);
    a
}

pub(crate) fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// A 256 kB tmpfs filled to the last byte, or `None` where it cannot be
/// mounted (not root, no mount namespace): unmounted when dropped.
pub(crate) struct FullDisk {
    dir: tempfile::TempDir,
}

impl FullDisk {
    pub(crate) fn mount() -> Option<Self> {
        let dir = tempfile::tempdir().ok()?;
        let ok = Std::new("mount")
            .args(["-t", "tmpfs", "-o", "size=256k", "tmpfs"])
            .arg(dir.path())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            return None;
        }
        let disk = FullDisk { dir };
        // Fill it: one file of zeros until the disk refuses.
        let mut f = std::fs::File::create(disk.dir.path().join("filler")).unwrap();
        let block = vec![0u8; 4096];
        use std::io::Write as _;
        while f.write_all(&block).is_ok() {}
        Some(disk)
    }

    pub(crate) fn path(&self) -> &Path {
        self.dir.path()
    }
}

impl Drop for FullDisk {
    fn drop(&mut self) {
        let _ = Std::new("umount").arg(self.dir.path()).status();
    }
}
