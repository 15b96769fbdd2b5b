//! Signals: SIGINT, SIGTERM, SIGHUP on the long commands, a second signal,
//! SIGKILL, blocked calls.

#![allow(unused_imports)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Std, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::{self, files_in, motorskill};
use crate::support::*;

// ---- rows 6 and 7: signals ----------------------------------------------

fn signal_learn(signal: &str, code: i32) {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("t.mcap");
    let mut child = spawn(&strs(&long_learn_with(&log)));
    wait_for(|| writing(dir.path()), 20.0);
    std::thread::sleep(Duration::from_millis(300));
    kill(&child, signal);
    let mut stdout = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut stdout)
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let out = Output {
        stdout: stdout.into_bytes(),
        ..out
    };
    let err = one_line(&out, code, &format!("learn, {signal}"));
    assert!(err.contains(&format!("SIG{signal}")), "{err}");
    assert!(err.contains("log written to"), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["interrupted"], true);
    let (messages, results) = read_mcap(&log);
    assert!(messages > 0);
    assert_eq!(results["interrupted"], true);
    assert_eq!(files_in(dir.path()), ["t.mcap"], "no temp file");
}

#[test]
fn row7_sigterm_on_learn_keeps_a_finished_log() {
    signal_learn("TERM", 143);
}

#[test]
fn row7_sighup_on_learn_keeps_a_finished_log() {
    signal_learn("HUP", 129);
}

#[test]
fn row7_sigint_on_learn_keeps_a_finished_log() {
    signal_learn("INT", 130);
}

#[test]
fn signals_a_second_signal_exits_at_once_without_temp_files() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("t.mcap");
    let old = good_log(&log);
    // Updates of 20 000 rollouts: the first signal waits for one.
    let mut child = spawn(&[
        "learn",
        "--estimator",
        "enac-tv",
        "--batch",
        "20000",
        "--rollouts",
        "1000000",
        "--log",
        log.to_str().unwrap(),
    ]);
    wait_for(|| writing(dir.path()), 20.0);
    kill(&child, "TERM");
    std::thread::sleep(Duration::from_millis(100));
    kill(&child, "INT");
    let start = Instant::now();
    let status = child.wait().unwrap();
    assert!(start.elapsed() < Duration::from_secs(3));
    assert_eq!(status.code(), Some(143), "the first signal's code");
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert_eq!(std::fs::read(&log).unwrap(), old, "the old log is intact");
    assert_eq!(files_in(dir.path()), ["t.mcap"]);
}

#[test]
fn signals_after_sigkill_the_old_file_is_intact() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("t.mcap");
    let old = good_log(&log);
    let mut child = spawn(&strs(&long_learn_with(&log)));
    wait_for(|| writing(dir.path()), 20.0);
    std::thread::sleep(Duration::from_millis(200));
    kill(&child, "KILL");
    child.wait().unwrap();
    assert_eq!(std::fs::read(&log).unwrap(), old);
    // A later run is not blocked by the dead run's lock file.
    good_log(&log);
}

#[test]
fn signals_short_commands_exit_at_once_with_the_signal_code() {
    // `rollout` into a FIFO nobody reads blocks in open(); a signal ends it.
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    assert!(Std::new("mkfifo").arg(&fifo).status().unwrap().success());
    let child = spawn(&[
        "rollout",
        "--policy",
        "dmp",
        "--task",
        "reach",
        "--out",
        fifo.to_str().unwrap(),
    ]);
    std::thread::sleep(Duration::from_millis(500));
    kill(&child, "TERM");
    let out = child.wait_with_output().unwrap();
    one_line(&out, 143, "rollout blocked on a FIFO, SIGTERM");
}

#[test]
fn row6_tball_tiny_physics_dt_is_refused() {
    error_line(
        &["tball", "--rollouts", "30", "--physics-dt", "1e-300"],
        "physics",
    );
}

#[test]
fn row7_sigterm_on_tball_keeps_a_finished_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("tb.mcap");
    let child = spawn(&[
        "tball",
        "--rollouts",
        "3000",
        "--log",
        log.to_str().unwrap(),
        "--json",
    ]);
    wait_for(|| writing(dir.path()), 30.0);
    std::thread::sleep(Duration::from_millis(1500));
    kill(&child, "TERM");
    let out = child.wait_with_output().unwrap();
    one_line(&out, 143, "tball, SIGTERM");
    read_mcap(&log);
    assert_eq!(files_in(dir.path()), ["tb.mcap"]);
}

#[test]
fn row7_sigterm_on_accuracy_prints_the_finished_batch_sizes() {
    let args = |batch: &'static str| -> Vec<&'static str> {
        vec![
            "accuracy",
            "--policy",
            "dmp",
            "--task",
            "reach",
            "--seeds",
            "10000",
            "--threads",
            "1",
            "--batch",
            batch,
        ]
    };
    // The signal comes after twice the time M = 15 takes alone (measured
    // first); M = 10⁴ takes hundreds of times longer.
    let first = Instant::now();
    assert!(run(&args("15")).status.success());
    let first = first.elapsed();
    let child = spawn(&args("15,10000"));
    std::thread::sleep(first * 2 + Duration::from_millis(300));
    kill(&child, "TERM");
    let out = child.wait_with_output().unwrap();
    let err = one_line(&out, 143, "accuracy, SIGTERM");
    assert!(err.contains("of 2 batch sizes"), "{err}");
    let table = text(&out.stdout);
    assert!(table.contains("| M | estimator"), "{table}");
    assert!(table.contains("| 15 | enac |"), "{table}");
    assert!(!table.contains("| 10000 |"), "{table}");
}

// ---- row 8: compare and Ctrl-C --------------------------------------------

#[test]
fn row8_sigterm_on_compare_keeps_finished_cells() {
    let dir = tempfile::tempdir().unwrap();
    // One thread runs the nine configurations in order, one seed each. The
    // signal comes after half the wall time of the whole comparison
    // (measured first, on this machine, now), so some are finished and some
    // are not.
    let methods = "enac,fd,reinforce,gpomdp,enac-tv,cmaes,pibb,power,pgpe";
    let args = |out: &Path| -> Vec<String> {
        [
            "compare",
            "--seeds",
            "1",
            "--rollouts",
            "30000",
            "--tune-seeds",
            "0",
            "--policies",
            "dmp",
            "--tasks",
            "reach",
            "--threads",
            "1",
            "--methods",
            methods,
            "--out",
            out.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec()
    };
    let whole = Instant::now();
    let out = Std::new(bin())
        .args(args(&dir.path().join("whole")))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let whole = whole.elapsed();

    let out_dir = dir.path().join("cmp");
    let child = Std::new(bin())
        .args(args(&out_dir))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(whole / 2);
    kill(&child, "TERM");
    let out = child.wait_with_output().unwrap();
    let err = one_line(&out, 143, "compare, SIGTERM");
    assert!(err.contains("configurations finished"), "{err}");
    for name in files_in(&out_dir) {
        assert!(!name.starts_with('.'), "stray {name}");
    }
    let (_, results) = read_mcap(&out_dir.join("compare.mcap"));
    assert!(results.is_object(), "no results record");
    let contents = motorskill_log::read_log(out_dir.join("compare.mcap")).unwrap();
    assert_eq!(contents.config["interrupted"], "SIGTERM");
    let finished: Vec<String> = contents.config["finished"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    assert!(
        !finished.is_empty() && finished.len() < 9,
        "finished {finished:?} (the whole comparison took {whole:?})"
    );
    // The table holds exactly the finished configurations.
    let csv = std::fs::read_to_string(out_dir.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + finished.len(), "{csv}");
    for f in &finished {
        let method = f.rsplit('/').next().unwrap();
        assert!(
            csv.lines().any(|l| l.split(',').any(|c| c == method)),
            "{f} not in {csv}"
        );
    }
    // The search was skipped (--tune-seeds 0), so it is complete: tuning.rs
    // is kept; figures only of finished configurations.
    assert!(out_dir.join("tuning.rs").exists());
    // One thread keeps the order: eNAC, the first, is among the finished.
    assert_eq!(finished[0], "dmp/reach/enac");
    assert!(out_dir.join("fig4_learning_curves.svg").exists());
}

#[test]
fn compare_interrupted_beside_a_finished_one_keeps_the_finished_one() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("cmp");
    let o = out_dir.to_str().unwrap();
    let mut args: Vec<&str> = common::SMALL_COMPARE.to_vec();
    args.extend(["--out", o]);
    let first = run(&args);
    assert!(first.status.success(), "{}", text(&first.stderr));
    let before = std::fs::read(out_dir.join("results.csv")).unwrap();
    let child = spawn(&[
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
        o,
    ]);
    std::thread::sleep(Duration::from_millis(1000));
    kill(&child, "INT");
    let out = child.wait_with_output().unwrap();
    one_line(&out, 130, "compare, SIGINT");
    assert_eq!(std::fs::read(out_dir.join("results.csv")).unwrap(), before);
    read_mcap(&out_dir.join("compare.mcap"));
    read_mcap(&out_dir.join("compare.partial.mcap"));
    for name in files_in(&out_dir) {
        assert!(!name.starts_with('.'), "stray {name}");
    }
}

#[test]
fn compare_second_signal_exits_at_once_and_leaves_no_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("cmp");
    let child = spawn(&[
        "compare",
        "--seeds",
        "3",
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
        out_dir.to_str().unwrap(),
    ]);
    wait_for(|| out_dir.exists(), 20.0);
    std::thread::sleep(Duration::from_millis(300));
    kill(&child, "HUP");
    kill(&child, "TERM");
    let out = child.wait_with_output().unwrap();
    let err = one_line(&out, 129, "compare, SIGHUP then SIGTERM");
    assert!(err.contains("twice"), "{err}");
    assert!(!out_dir.exists(), "{:?}", files_in(&out_dir));
}

#[test]
fn also_log_finished_only_with_log() {
    let mut child = spawn(LONG_LEARN);
    std::thread::sleep(Duration::from_millis(1000));
    kill(&child, "INT");
    let mut sink = Vec::new();
    child.stdout.take().unwrap().read_to_end(&mut sink).unwrap();
    let out = child.wait_with_output().unwrap();
    let err = one_line(&out, 130, "learn without --log, SIGINT");
    assert!(!err.contains("log"), "{err}");
}

// ---- issue 23: tball's --out and flags after a signal; blocked opens ------

#[test]
fn i23_an_interrupted_tball_keeps_the_earlier_out_folder() {
    let dir = tempfile::tempdir().unwrap();
    let tb = dir.path().join("tb");
    let o = tb.to_str().unwrap();
    let first = run(&["tball", "--rollouts", "15", "--batch", "15", "--out", o]);
    assert!(first.status.success(), "{}", text(&first.stderr));
    let names = files_in(&tb);
    let before: Vec<Vec<u8>> = names
        .iter()
        .map(|n| std::fs::read(tb.join(n)).unwrap())
        .collect();
    let child = spawn(&["tball", "--rollouts", "3000", "--out", o]);
    wait_for(|| files_in(&tb).iter().any(|n| n.ends_with(".lock")), 30.0);
    std::thread::sleep(Duration::from_millis(1500));
    kill(&child, "TERM");
    let out = child.wait_with_output().unwrap();
    one_line(&out, 143, "tball --out, SIGTERM");
    for (n, b) in names.iter().zip(&before) {
        assert_eq!(&std::fs::read(tb.join(n)).unwrap(), b, "{n} was replaced");
    }
    assert!(
        tb.join("tball_curve.partial.csv").is_file(),
        "{:?}",
        files_in(&tb)
    );
    no_stray_files(&tb);
}

#[test]
fn i23_an_interrupted_multi_seed_tball_says_so_at_the_top() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("x.mcap");
    let child = spawn(&[
        "tball",
        "--seeds",
        "20",
        "--rollouts",
        "30",
        "--batch",
        "15",
        "--json",
        "--log",
        log.to_str().unwrap(),
    ]);
    wait_for(|| writing(dir.path()), 30.0);
    std::thread::sleep(Duration::from_millis(1500));
    kill(&child, "INT");
    let out = child.wait_with_output().unwrap();
    one_line(&out, 130, "tball --seeds 20, SIGINT");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["interrupted"], true, "{v}");
    let (_, results) = read_mcap(&log);
    assert_eq!(results["interrupted"], true);
}

#[test]
fn i23_the_first_sigint_stops_a_run_blocked_on_a_fifo_log() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("log.fifo");
    assert!(Std::new("mkfifo").arg(&fifo).status().unwrap().success());
    let child = spawn(&[
        "learn",
        "--rollouts",
        "300",
        "--log",
        fifo.to_str().unwrap(),
    ]);
    std::thread::sleep(Duration::from_millis(500));
    kill(&child, "INT");
    let start = Instant::now();
    let out = child.wait_with_output().unwrap();
    assert!(start.elapsed() < Duration::from_secs(5), "kept running");
    one_line(&out, 130, "learn --log FIFO, SIGINT");
    assert_eq!(files_in(dir.path()), ["log.fifo"]);
}
