//! Output folders: reuse, failed runs, locks, one-step installs.

#![allow(unused_imports)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Std, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::{self, files_in, motorskill};
use crate::support::*;

#[test]
fn also_seen_compare_out_reuse_does_not_mix_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("cmp");
    std::fs::create_dir(&out_dir).unwrap();
    std::fs::write(out_dir.join("fig2_old_run.svg"), "<svg/>").unwrap();
    let mut args: Vec<&str> = common::SMALL_COMPARE.to_vec();
    let o = out_dir.to_str().unwrap();
    args.extend(["--out", o]);
    let out = run(&args);
    // Either refused in one line, or the old figure is not left among the new.
    if out.status.success() {
        assert!(!out_dir.join("fig2_old_run.svg").exists());
    } else {
        one_line(&out, 2, "compare into a used folder");
    }
}

#[test]
fn also_failed_plot_runs_leave_no_folder() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.mcap");
    std::fs::write(&bad, b"not an mcap file").unwrap();
    let out_dir = dir.path().join("figs").join("deeper");
    error_line(
        &[
            "plot",
            bad.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ],
        "bad.mcap",
    );
    assert!(!dir.path().join("figs").exists());
}

#[test]
fn also_failed_tball_runs_leave_no_folder() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("bad.urdf");
    std::fs::write(&urdf, "<robot").unwrap();
    let out_dir = dir.path().join("tb-out");
    let out = run(&[
        "tball",
        "--urdf",
        urdf.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    one_line(&out, 2, "tball with a bad URDF");
    assert!(!out_dir.exists());
}

// ---- issue 23: --out folders locked, installs in one step ----------------

/// A comparison that runs until stopped, into `out`.
fn long_compare(out: &Path) -> Child {
    spawn(&[
        "compare",
        "--seeds",
        "2",
        "--rollouts",
        "2000000",
        "--tune-seeds",
        "0",
        "--policies",
        "dmp",
        "--tasks",
        "reach",
        "--methods",
        "enac",
        "--out",
        out.to_str().unwrap(),
    ])
}

/// A lock file exists in `dir` (a run holds it).
fn locked(dir: &Path) -> bool {
    dir.is_dir() && files_in(dir).iter().any(|n| n.ends_with(".lock"))
}

/// Runs `args` and expects it to stop at once, in one line, naming the
/// other run.
#[track_caller]
fn refused_while_busy(args: &[&str]) {
    let start = Instant::now();
    let out = run(args);
    assert!(
        start.elapsed() < Duration::from_secs(10),
        "{args:?} did not stop at once"
    );
    let err = one_line(&out, 2, &format!("{args:?} beside a running run"));
    assert!(err.contains("another motorskill run"), "{args:?}: {err}");
}

#[test]
fn i23_out_folders_are_locked_while_a_run_writes_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("cmp");
    let o = d.to_str().unwrap();
    let mut first = long_compare(&d);
    wait_for(|| locked(&d), 30.0);
    // A second comparison, and a learn log onto its log, stop at once.
    let mut second: Vec<&str> = common::SMALL_COMPARE.to_vec();
    second.extend(["--out", o]);
    refused_while_busy(&second);
    let log = d.join("compare.mcap");
    refused_while_busy(&["learn", "--rollouts", "30", "--log", log.to_str().unwrap()]);
    kill(&first, "INT");
    let mut sink = Vec::new();
    first.stdout.take().unwrap().read_to_end(&mut sink).unwrap();
    assert_eq!(first.wait().unwrap().code(), Some(130));
    read_mcap(&d.join("compare.mcap"));
    no_stray_files(&d);

    // Two tball runs into one folder.
    let tb = dir.path().join("tb");
    let mut first = spawn(&["tball", "--rollouts", "3000", "--out", tb.to_str().unwrap()]);
    wait_for(|| locked(&tb), 30.0);
    refused_while_busy(&[
        "tball",
        "--rollouts",
        "15",
        "--batch",
        "15",
        "--out",
        tb.to_str().unwrap(),
    ]);
    kill(&first, "TERM");
    let mut sink = Vec::new();
    first.stdout.take().unwrap().read_to_end(&mut sink).unwrap();
    assert_eq!(first.wait().unwrap().code(), Some(143));
    no_stray_files(&tb);

    // plot: the folder held by another process (this test, through the
    // library's lock, as a plot run holds it).
    let good = dir.path().join("good.mcap");
    good_log(&good);
    let figs = dir.path().join("figs");
    std::fs::create_dir(&figs).unwrap();
    let held = motorskill_io::install::lock_folder(&figs, &[]).unwrap();
    refused_while_busy(&[
        "plot",
        good.to_str().unwrap(),
        "--out",
        figs.to_str().unwrap(),
    ]);
    drop(held);
    let out = run(&[
        "plot",
        good.to_str().unwrap(),
        "--out",
        figs.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    no_stray_files(&figs);
}

#[test]
fn i23_a_failed_compare_install_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("cmp");
    let args = [
        "compare",
        "--seeds",
        "1",
        "--rollouts",
        "300",
        "--tune-seeds",
        "0",
        "--policies",
        "dmp",
        "--tasks",
        "reach",
        "--methods",
        "enac",
        "--out",
        d.to_str().unwrap(),
    ];
    let first = run(&args);
    assert!(first.status.success(), "{}", text(&first.stderr));
    let fig = d.join("fig4_learning_curves.svg");
    std::fs::remove_file(&fig).unwrap();
    std::fs::create_dir(&fig).unwrap();
    let snapshot = |d: &Path| -> Vec<(String, Option<Vec<u8>>)> {
        files_in(d)
            .into_iter()
            .map(|n| {
                let bytes = std::fs::read(d.join(&n)).ok();
                (n, bytes)
            })
            .collect()
    };
    let before = snapshot(&d);
    let out = run(&args);
    let err = one_line(&out, 2, "compare onto a folder where a figure goes");
    assert!(err.contains("fig4_learning_curves.svg"), "{err}");
    assert!(err.contains("nothing in"), "{err}");
    assert_eq!(snapshot(&d), before, "the failed run changed the folder");
}
