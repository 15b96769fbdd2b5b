//! Helpers shared by the command-line tests.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::Path;
use std::process::Output;

use assert_cmd::Command;

/// The `motorskill` binary of this build.
pub fn motorskill() -> Command {
    Command::cargo_bin("motorskill").unwrap()
}

/// Runs `motorskill` with `args` and expects success (the failure message
/// shows stderr); returns the output.
pub fn succeeds<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let args: Vec<S> = args.into_iter().collect();
    let out = motorskill().args(&args).output().unwrap();
    assert!(
        out.status.success(),
        "{:?}: {}",
        args.iter().map(|a| a.as_ref()).collect::<Vec<_>>(),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Runs `args`, expects success, parses stdout as one JSON value.
pub fn json_out(args: &[&str]) -> serde_json::Value {
    serde_json::from_slice(&succeeds(args).stdout).unwrap()
}

/// Runs `args` and expects exit code 2 with one error line mentioning `needle`
/// and nothing on stdout.
pub fn fails_with(args: &[&str], needle: &str) {
    let out = motorskill().args(args).output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{args:?} should fail with exit code 2"
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("error: "), "{args:?}: stderr {err:?}");
    assert!(
        err.contains(needle),
        "{args:?}: stderr {err:?} lacks {needle:?}"
    );
    assert!(out.stdout.is_empty(), "{args:?} printed to stdout");
    if !err.contains("Usage:") && !err.contains("For more information") {
        assert_eq!(
            err.trim_end().lines().count(),
            1,
            "{args:?}: not one line: {err:?}"
        );
    }
}

/// The names of the entries of `dir`, sorted.
pub fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A small, fast comparison: one panel, two seeds, a short budget.
pub const SMALL_COMPARE: &[&str] = &[
    "compare",
    "--seeds",
    "2",
    "--rollouts",
    "300",
    "--tune-seeds",
    "1",
    "--tune-rollouts",
    "200",
    "--policies",
    "dmp",
    "--tasks",
    "reach",
];

/// Runs `motorskill ARGS`, sends it SIGINT (as Ctrl-C does) after `millis`
/// ms and waits for it.
pub fn interrupted_after(args: &[&str], millis: u64) -> Output {
    use std::process::{Command as Std, Stdio};
    let child = Std::new(assert_cmd::cargo::cargo_bin("motorskill"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(millis));
    let status = Std::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    child.wait_with_output().unwrap()
}
