//! Helpers shared by the end-to-end checks. Each test file compiles this
//! module on its own, so a helper one file does not use is not dead code.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

use assert_cmd::Command;

/// The `motorskill` binary (crates/cli), built with this test binary's
/// profile.
///
/// Cargo has no stable way for a package to depend on another package's
/// binary (artifact dependencies are unstable), and `CARGO_BIN_EXE_<name>`
/// and assert_cmd's `Command::cargo_bin` only know the binaries of the
/// package under test. So: `CARGO_BIN_EXE_motorskill` from the environment if
/// set (a binary built elsewhere), else `cargo build --workspace --bin
/// motorskill --examples` once per test process, into the target directory
/// this test binary lives in (`<target>/<profile>/deps/`), with the same
/// profile (release when debug assertions are off, dev otherwise) and
/// `--locked` under CI.
///
/// `--workspace --examples` resolves features as `cargo test --workspace`
/// does (every member, dev-dependencies on), so after that command the build
/// is a no-op (under a second). `-p motorskill-cli` resolved features for the
/// CLI alone and rebuilt most of the dependency tree (about 5 minutes of a CI
/// run, 2026-12-22); `--workspace --bin motorskill` alone, without
/// dev-dependencies, still rebuilt the experiments and the CLI.
pub fn motorskill() -> Command {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    Command::new(BIN.get_or_init(|| {
        std::env::var_os("CARGO_BIN_EXE_motorskill").map_or_else(build_motorskill, PathBuf::from)
    }))
}

/// Builds `motorskill` as described at [`motorskill`]; returns its path.
fn build_motorskill() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let target = exe
        .parent()
        .and_then(Path::parent)
        .and_then(Path::parent)
        .unwrap_or_else(|| panic!("{} is not in <target>/<profile>/deps/", exe.display()));
    let (profile, profile_dir) = if cfg!(debug_assertions) {
        ("dev", "debug")
    } else {
        ("release", "release")
    };
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut build = std::process::Command::new(cargo);
    build
        .args(["build", "--workspace", "--bin", "motorskill", "--examples"])
        .args(["--profile", profile])
        .arg("--manifest-path")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/../Cargo.toml"))
        .arg("--target-dir")
        .arg(target);
    if std::env::var_os("CI").is_some() {
        build.arg("--locked");
    }
    let out = build.output().unwrap();
    assert!(
        out.status.success(),
        "building motorskill failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bin = target
        .join(profile_dir)
        .join(format!("motorskill{}", std::env::consts::EXE_SUFFIX));
    assert!(bin.is_file(), "cargo built no {}", bin.display());
    bin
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

/// The cells, trimmed, of the row starting with `row` of the markdown table
/// whose header starts with `header` in the repository file `file`
/// (README.md, BENCHMARKS.md, …; indentation ignored). Panics naming the
/// file if there is no such table or row.
pub fn doc_table_row(file: &str, header: &str, row: &str) -> Vec<String> {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    let found = text
        .lines()
        .map(str::trim_start)
        .skip_while(|l| !l.starts_with(header))
        .take_while(|l| l.starts_with('|'))
        .find(|l| l.starts_with(row))
        .unwrap_or_else(|| panic!("{file} has no row {row:?} in a table {header:?}"));
    found
        .trim()
        .trim_matches('|')
        .split('|')
        .map(|c| c.trim().to_string())
        .collect()
}
