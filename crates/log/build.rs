//! Build script of the `motorskill-log` crate: records the git revision of the
//! source tree as `MOTORSKILL_REVISION` (written into the run logs'
//! metadata).
//!
//! The revision is `git rev-parse --short=12 HEAD`, with `-dirty` appended
//! when `git status --porcelain` lists any change; `unknown` when git or the
//! repository is absent (e.g. a build from a source archive). Setting
//! `MOTORSKILL_REVISION` in the build's environment overrides it. The script
//! reruns when `HEAD` or the branch it points to moves; the `-dirty` mark is
//! that of the last run of the script.

use std::path::{Path, PathBuf};
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=MOTORSKILL_REVISION");
    let manifest_dir = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let revision = match std::env::var("MOTORSKILL_REVISION") {
        Ok(r) if !r.trim().is_empty() => r.trim().to_string(),
        _ => git_revision(&manifest_dir).unwrap_or_else(|| "unknown".to_string()),
    };
    watch_head(&manifest_dir);
    println!("cargo:rustc-env=MOTORSKILL_REVISION={revision}");
}

/// The output of `git args…` run in `dir`, trimmed; `None` if git is absent
/// or fails.
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .args(args)
        .current_dir(dir)
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    Some(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The short commit hash of `HEAD`, `-dirty` appended if the tree has changes.
fn git_revision(dir: &Path) -> Option<String> {
    let hash = git(dir, &["rev-parse", "--short=12", "HEAD"])?;
    if hash.is_empty() {
        return None;
    }
    let dirty = git(dir, &["status", "--porcelain"]).is_some_and(|s| !s.is_empty());
    Some(if dirty { format!("{hash}-dirty") } else { hash })
}

/// `cargo:rerun-if-changed` on the repository's `HEAD` and on the ref it
/// points to (loose or packed), where they exist.
fn watch_head(dir: &Path) {
    let Some(git_dir) = git(dir, &["rev-parse", "--absolute-git-dir"]).map(PathBuf::from) else {
        return;
    };
    let head = git_dir.join("HEAD");
    if !head.exists() {
        return;
    }
    println!("cargo:rerun-if-changed={}", head.display());
    let Ok(text) = std::fs::read_to_string(&head) else {
        return;
    };
    let Some(reference) = text.trim().strip_prefix("ref:").map(str::trim) else {
        return;
    };
    // Branch refs live in the common directory (the same as the git
    // directory except in a linked worktree).
    let common = git(dir, &["rev-parse", "--git-common-dir"])
        .map(|c| {
            let c = PathBuf::from(c);
            if c.is_absolute() { c } else { dir.join(c) }
        })
        .unwrap_or_else(|| git_dir.clone());
    for base in [&git_dir, &common] {
        let loose = base.join(reference);
        if loose.exists() {
            println!("cargo:rerun-if-changed={}", loose.display());
        }
    }
    let packed = common.join("packed-refs");
    if packed.exists() {
        println!("cargo:rerun-if-changed={}", packed.display());
    }
}
