//! Outputs: devices, symbolic links, FIFOs, stdout that is closed or full,
//! logs kept after failed runs, locks on one file, names in messages.

#![allow(unused_imports)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Std, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::{self, files_in, motorskill};
use crate::support::*;

// ---- row 1: outputs on devices and symbolic links ------------------------

#[test]
fn row1_devices_are_written_directly_and_stay_devices() {
    use std::os::unix::fs::FileTypeExt;
    let out = run(&[
        "rollout",
        "--policy",
        "dmp",
        "--task",
        "via",
        "--out",
        "/dev/null",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let full = run(&[
        "rollout",
        "--policy",
        "dmp",
        "--task",
        "via",
        "--out",
        "/dev/full",
    ]);
    let err = one_line(&full, 2, "rollout --out /dev/full");
    assert!(err.contains("No space left"), "{err}");
    let log = run(&["learn", "--rollouts", "30", "--log", "/dev/null"]);
    assert!(log.status.success(), "{}", text(&log.stderr));
    for dev in ["/dev/null", "/dev/full"] {
        let m = std::fs::symlink_metadata(dev).unwrap();
        assert!(
            m.file_type().is_char_device(),
            "{dev} is no longer a device"
        );
    }
}

#[test]
fn row1_dash_writes_stdout() {
    let out = run(&[
        "rollout", "--policy", "dmp", "--task", "reach", "--out", "-",
    ]);
    assert!(out.status.success());
    assert!(text(&out.stdout).starts_with("k,t,q,qd,qdd,reward\n"));
    let log = run(&["learn", "--rollouts", "30", "--log", "-"]);
    assert!(log.status.success(), "{}", text(&log.stderr));
    let mut found = 0;
    for m in mcap::MessageStream::new(&log.stdout).unwrap() {
        m.unwrap();
        found += 1;
    }
    assert!(found > 0, "an MCAP stream on stdout");
}

#[test]
fn row1_symlinks_are_followed_not_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("real.mcap");
    std::fs::write(&real, b"old").unwrap();
    let link = dir.path().join("link.mcap");
    std::os::unix::fs::symlink("real.mcap", &link).unwrap();
    let out = run(&["learn", "--rollouts", "30", "--log", link.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    read_mcap(&real);
    let csv_link = dir.path().join("r.csv");
    std::os::unix::fs::symlink("r-real.csv", &csv_link).unwrap();
    let out = run(&[
        "rollout",
        "--policy",
        "dmp",
        "--task",
        "reach",
        "--out",
        csv_link.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "dangling link: {}", text(&out.stderr));
    assert!(dir.path().join("r-real.csv").is_file());
    assert!(
        std::fs::symlink_metadata(&csv_link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    no_stray_files(dir.path());
}

#[test]
fn row1_a_fifo_is_written_directly() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    assert!(Std::new("mkfifo").arg(&fifo).status().unwrap().success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut s = String::new();
            std::fs::File::open(&fifo)
                .unwrap()
                .read_to_string(&mut s)
                .unwrap();
            s
        })
    };
    let out = run(&[
        "rollout",
        "--policy",
        "dmp",
        "--task",
        "reach",
        "--out",
        fifo.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(reader.join().unwrap().starts_with("k,t,q"));
    use std::os::unix::fs::FileTypeExt;
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
}

// ---- row 2: stdout or stderr that cannot be written -----------------------

fn to_dev_full(args: &[&str]) -> Output {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    Std::new(bin()).args(args).stdout(full).output().unwrap()
}

fn to_closed_pipe(args: &[&str]) -> Output {
    let mut child = Std::new(bin())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    child.wait_with_output().unwrap()
}

const PRINTERS: &[&[&str]] = &[
    &["optimum", "--policy", "dmp", "--task", "reach", "--json"],
    &["optimum", "--policy", "dmp", "--task", "reach"],
    &["learn", "--rollouts", "30", "--json"],
    &["accuracy", "--batch", "15", "--seeds", "1", "--json"],
    &["tball", "--rollouts", "15", "--batch", "15", "--json"],
];

#[test]
fn row2_compare_into_a_closed_or_full_stdout_keeps_its_files() {
    let dir = tempfile::tempdir().unwrap();
    for (name, full) in [("closed", false), ("full", true)] {
        let out_dir = dir.path().join(name);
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
            out_dir.to_str().unwrap(),
        ];
        if full {
            let err = one_line(&to_dev_full(&args), 2, "compare > /dev/full");
            assert!(err.contains("No space left"), "{err}");
        } else {
            let out = to_closed_pipe(&args);
            assert_eq!(out.status.code(), Some(141), "{}", text(&out.stderr));
        }
        read_mcap(&out_dir.join("compare.mcap"));
        assert!(files_in(&out_dir).iter().all(|n| !n.starts_with('.')));
    }
}

#[test]
fn row2_full_stdout_is_one_line_and_exit_2() {
    for args in PRINTERS {
        let out = to_dev_full(args);
        let err = one_line(&out, 2, &format!("{args:?} > /dev/full"));
        assert!(err.contains("No space left"), "{err}");
    }
}

#[test]
fn row2_closed_stdout_is_a_quiet_exit() {
    for args in PRINTERS {
        let out = to_closed_pipe(args);
        assert_eq!(
            out.status.code(),
            Some(141),
            "{args:?}: {}",
            text(&out.stderr)
        );
        assert!(out.stderr.is_empty(), "{args:?}: {}", text(&out.stderr));
    }
    let help = to_dev_full(&["--help"]);
    one_line(&help, 2, "--help > /dev/full");
}

#[test]
fn row2_full_stderr_is_no_panic() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("r.csv");
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = Std::new(bin())
        .args([
            "rollout",
            "--policy",
            "dmp",
            "--task",
            "via",
            "--out",
            csv.to_str().unwrap(),
        ])
        .stderr(full)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(csv.is_file());
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = Std::new(bin())
        .args(["learn", "--policy", "foo"])
        .stderr(full)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

// ---- also seen -----------------------------------------------------------

#[test]
fn also_interrupted_or_failed_runs_keep_the_old_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("t.mcap");
    let old = good_log(&log);
    // A diverging run: the old log stays, the partial one goes beside it.
    let err = error_line(
        &[
            "learn",
            "--sigma",
            "1",
            "--rollouts",
            "300",
            "--log",
            log.to_str().unwrap(),
        ],
        "diverged",
    );
    assert!(err.contains("t.partial.mcap"), "{err}");
    assert_eq!(std::fs::read(&log).unwrap(), old);
    read_mcap(&dir.path().join("t.partial.mcap"));
    // An interrupted run too.
    std::fs::remove_file(dir.path().join("t.partial.mcap")).unwrap();
    let mut child = spawn(&strs(&long_learn_with(&log)));
    wait_for(|| writing(dir.path()), 20.0);
    std::thread::sleep(Duration::from_millis(300));
    kill(&child, "INT");
    let mut sink = Vec::new();
    child.stdout.take().unwrap().read_to_end(&mut sink).unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    assert_eq!(std::fs::read(&log).unwrap(), old);
    let (_, results) = read_mcap(&dir.path().join("t.partial.mcap"));
    assert_eq!(results["interrupted"], true);
    assert_eq!(files_in(dir.path()), ["t.mcap", "t.partial.mcap"]);
}

#[test]
fn also_modes_are_kept_and_hard_links_replaced_under_this_name_only() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("t.mcap");
    std::fs::write(&log, b"old").unwrap();
    std::fs::set_permissions(&log, std::fs::Permissions::from_mode(0o600)).unwrap();
    let other = dir.path().join("other-name");
    std::fs::hard_link(&log, &other).unwrap();
    good_log(&log);
    let mode = std::fs::metadata(&log).unwrap().permissions().mode();
    assert_eq!(mode & 0o777, 0o600);
    read_mcap(&log);
    assert_eq!(
        std::fs::read(&other).unwrap(),
        b"old",
        "the other name keeps the old contents"
    );
}

#[test]
fn also_two_runs_on_one_log_the_second_fails_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("t.mcap");
    let mut first = spawn(&strs(&long_learn_with(&log)));
    wait_for(|| writing(dir.path()), 20.0);
    let start = Instant::now();
    let second = run(&["learn", "--rollouts", "30", "--log", log.to_str().unwrap()]);
    assert!(start.elapsed() < Duration::from_secs(5));
    let err = one_line(&second, 2, "second run");
    assert!(err.contains("another motorskill run"), "{err}");
    kill(&first, "INT");
    let mut sink = Vec::new();
    first.stdout.take().unwrap().read_to_end(&mut sink).unwrap();
    assert_eq!(first.wait().unwrap().code(), Some(130));
    read_mcap(&log);
    assert_eq!(files_in(dir.path()), ["t.mcap"]);
}

#[test]
fn also_messages_never_show_temp_names_and_long_names_work() {
    let dir = tempfile::tempdir().unwrap();
    let name = format!("{}.mcap", "n".repeat(245));
    let log = dir.path().join(&name);
    good_log(&log);
    let csv = dir.path().join(format!("{}.csv", "c".repeat(250)));
    let out = run(&[
        "rollout",
        "--policy",
        "dmp",
        "--task",
        "reach",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    no_stray_files(dir.path());
    // A directory that cannot be written: the message names the target only.
    let missing = dir.path().join("missing").join("t.mcap");
    let err = error_line(
        &[
            "learn",
            "--rollouts",
            "30",
            "--log",
            missing.to_str().unwrap(),
        ],
        "t.mcap",
    );
    assert!(!err.contains(".motorskill-"), "{err}");
    let err = error_line(
        &[
            "rollout",
            "--policy",
            "dmp",
            "--task",
            "reach",
            "--out",
            "/dev/full",
        ],
        "/dev/full",
    );
    assert!(!err.contains(".motorskill-"), "{err}");
}

#[test]
fn also_progress_only_on_a_terminal() {
    let out = run(&["learn", "--rollouts", "300"]);
    assert!(out.status.success());
    assert!(out.stderr.is_empty(), "{}", text(&out.stderr));
}

#[test]
fn also_tball_progress_only_on_a_terminal() {
    let out = run(&["tball", "--rollouts", "15", "--batch", "15"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(
        err.trim_end().lines().count() <= 1,
        "progress on a non-terminal: {err}"
    );
}

// ---- issue 23: closed pipes, full disks, names in messages ----------------

#[test]
fn i23_a_closed_pipe_on_log_dash_is_a_quiet_141() {
    let mut child = spawn(&["learn", "--rollouts", "3000", "--log", "-"]);
    let mut head = [0u8; 10];
    child
        .stdout
        .as_mut()
        .unwrap()
        .read_exact(&mut head)
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(141), "{}", text(&out.stderr));
    assert!(out.stderr.is_empty(), "{}", text(&out.stderr));
}

#[test]
fn i23_a_full_disk_keeps_the_os_reason_and_user_facing_names() {
    let Some(disk) = FullDisk::mount() else {
        eprintln!("skipped: cannot mount a tmpfs here (needs root)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("good.mcap");
    good_log(&log);
    let d = disk.path();
    let s = |p: PathBuf| p.to_str().unwrap().to_string();
    let cases: Vec<Vec<String>> = vec![
        vec![
            "learn".into(),
            "--rollouts".into(),
            "300".into(),
            "--log".into(),
            s(d.join("l.mcap")),
        ],
        vec![
            "rollout".into(),
            "--policy".into(),
            "dmp".into(),
            "--task".into(),
            "reach".into(),
            "--out".into(),
            s(d.join("r.csv")),
        ],
        vec![
            "plot".into(),
            s(log.clone()),
            "--out".into(),
            s(d.join("figs")),
        ],
        vec![
            "compare".into(),
            "--seeds".into(),
            "1".into(),
            "--rollouts".into(),
            "300".into(),
            "--tune-seeds".into(),
            "0".into(),
            "--policies".into(),
            "dmp".into(),
            "--tasks".into(),
            "reach".into(),
            "--methods".into(),
            "enac".into(),
            "--out".into(),
            s(d.join("cmp")),
        ],
        vec![
            "tball".into(),
            "--rollouts".into(),
            "15".into(),
            "--batch".into(),
            "15".into(),
            "--out".into(),
            s(d.join("tb")),
        ],
    ];
    for args in &cases {
        let args = strs(args);
        let out = run(&args);
        let err = one_line(&out, 2, &format!("{args:?} on a full disk"));
        assert!(err.contains("No space left on device"), "{args:?}: {err}");
        assert!(
            !err.contains(".motorskill") && !err.contains(" at path "),
            "{args:?}: a hidden name in {err}"
        );
    }
    assert_eq!(files_in(d), ["filler"], "nothing left behind");
}
