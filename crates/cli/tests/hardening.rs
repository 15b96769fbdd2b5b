//! Issue 13 as a test table: every reproducer row and every "also seen"
//! item, run against the binary. What each case must show: one line on
//! stderr and exit code 2 (129/130/143 for signals, 141 quietly for a closed
//! stdout), no panic, no stray temporary file or folder, devices and
//! symbolic links untouched, an existing log intact after a failed or
//! interrupted run.
//!
//! `learn`, `tball` and `compare` are also stopped by SIGTERM mid-run:
//! each leaves a finished MCAP (read back by the mcap crate) and no
//! temporary file.

#![cfg(unix)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Std, Output, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::{files_in, motorskill};

fn bin() -> PathBuf {
    assert_cmd::cargo::cargo_bin("motorskill")
}

fn run(args: &[&str]) -> Output {
    motorskill().args(args).output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Exit `code`, exactly one line on stderr, no panic.
#[track_caller]
fn one_line(out: &Output, code: i32, what: &str) -> String {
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
fn error_line(args: &[&str], needle: &str) -> String {
    let out = run(args);
    let err = one_line(&out, 2, &format!("{args:?}"));
    assert!(err.starts_with("error: "), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: {err:?} lacks {needle:?}");
    err
}

/// No hidden temporary or lock file (or folder) in `dir`.
#[track_caller]
fn no_stray_files(dir: &Path) {
    for name in files_in(dir) {
        assert!(
            !(name.starts_with('.') && (name.ends_with(".tmp") || name.ends_with(".lock")))
                && !name.starts_with(".motorskill"),
            "stray file {name} in {}",
            dir.display()
        );
    }
}

fn spawn(args: &[&str]) -> Child {
    Std::new(bin())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn kill(child: &Child, signal: &str) {
    let ok = Std::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// Waits for `path` to exist (a run has started writing), at most `secs`.
fn wait_for(cond: impl Fn() -> bool, secs: f64) {
    let start = Instant::now();
    while !cond() && start.elapsed().as_secs_f64() < secs {
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A hidden temporary file exists in `dir` (a run is writing).
fn writing(dir: &Path) -> bool {
    files_in(dir).iter().any(|n| n.ends_with(".tmp"))
}

/// Reads a log back with the mcap crate: (messages, has the results record).
fn read_mcap(path: &Path) -> (usize, serde_json::Value) {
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
fn good_log(path: &Path) -> Vec<u8> {
    let out = run(&["learn", "--rollouts", "30", "--log", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    std::fs::read(path).unwrap()
}

const LONG_LEARN: &[&str] = &["learn", "--rollouts", "100000000", "--json"];

fn long_learn_with(log: &Path) -> Vec<String> {
    let mut a: Vec<String> = LONG_LEARN.iter().map(|s| s.to_string()).collect();
    a.extend(["--log".into(), log.to_str().unwrap().into()]);
    a
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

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

// ---- rows 3 and 4: counts and input sizes, checked before allocation -----

const HUGE_COUNTS: &[(&[&str], &str)] = &[
    (
        &["learn", "--rollouts", "1000000000", "--batch", "1000000000"],
        "batch",
    ),
    (
        &[
            "learn",
            "--rollouts",
            "18446744073709551615",
            "--batch",
            "18446744073709551615",
        ],
        "batch",
    ),
    (&["learn", "--rollouts", "1000000000000"], "rollouts"),
    (
        &["learn", "--batch", "100000", "--rollouts", "100000"],
        "MB",
    ),
    (&["learn", "--threads", "1000000"], "threads"),
    (
        &["accuracy", "--seeds", "1", "--batch", "1000000000000"],
        "batch",
    ),
    (
        &[
            "accuracy",
            "--seeds",
            "1",
            "--batch",
            "1000000000",
            "--threads",
            "1",
        ],
        "batch",
    ),
    (&["accuracy", "--seeds", "1000000000"], "seeds"),
    (&["accuracy", "--threads", "100000"], "threads"),
    (
        &[
            "tball",
            "--rollouts",
            "1000000000000",
            "--batch",
            "1000000000000",
        ],
        "rollouts",
    ),
    (
        &["tball", "--batch", "100000", "--rollouts", "100000"],
        "MB",
    ),
    (&["tball", "--seeds", "1000000000"], "seeds"),
    (
        &["tball", "--rollouts", "1000000", "--seeds", "10000"],
        "updates",
    ),
    (&["tball", "--threads", "100000"], "threads"),
    (
        &["tball", "--seed", "18446744073709551615", "--seeds", "2"],
        "seed",
    ),
    (
        &["compare", "--out", COMPARE_OUT, "--seeds", "1000000000"],
        "seeds",
    ),
    (
        &[
            "compare",
            "--out",
            COMPARE_OUT,
            "--tune-seeds",
            "1000000000",
        ],
        "tune-seeds",
    ),
    (
        &[
            "compare",
            "--out",
            COMPARE_OUT,
            "--rollouts",
            "1000000000000",
        ],
        "rollouts",
    ),
    (
        &[
            "compare",
            "--out",
            COMPARE_OUT,
            "--tune-rollouts",
            "1000000",
        ],
        "MB",
    ),
    (
        &[
            "compare",
            "--out",
            COMPARE_OUT,
            "--rollouts",
            "100000",
            "--batch",
            "100000",
        ],
        "MB",
    ),
    (
        &["compare", "--out", COMPARE_OUT, "--batch", "1000000000"],
        "batch",
    ),
    (
        &["compare", "--out", COMPARE_OUT, "--threads", "100000"],
        "threads",
    ),
];

/// The `--out` of the refused comparisons above: never created.
const COMPARE_OUT: &str = "/nonexistent-compare-dir";

#[test]
fn rows3_4_counts_are_refused_in_one_line() {
    for (args, needle) in HUGE_COUNTS {
        let start = Instant::now();
        error_line(args, needle);
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "{args:?} was not refused at once"
        );
    }
    assert!(!Path::new(COMPARE_OUT).exists());
}

/// Runs `motorskill ARGS` with 4 GB of address space.
fn limited(args: &[&str]) -> Output {
    let script = "ulimit -v 4000000; exec \"$0\" \"$@\"";
    Std::new("sh")
        .arg("-c")
        .arg(script)
        .arg(bin())
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn rows3_4_hold_under_ulimit_v() {
    for (args, needle) in HUGE_COUNTS {
        let out = limited(args);
        let err = one_line(&out, 2, &format!("ulimit -v: {args:?}"));
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    for args in [
        &["learn", "--config", "/dev/zero"][..],
        &["estimate", "--estimator", "enac", "--input", "/dev/zero"][..],
        &[
            "rollout",
            "--policy",
            "dmp",
            "--task",
            "reach",
            "--theta",
            "/dev/zero",
            "--out",
            "/dev/null",
        ][..],
        &["plot", "/dev/zero", "--out", "/nonexistent-plot-dir"][..],
    ] {
        let out = limited(args);
        let err = one_line(&out, 2, &format!("ulimit -v: {args:?}"));
        assert!(err.contains("too large"), "{args:?}: {err}");
    }
    assert!(!Path::new("/nonexistent-plot-dir").exists());
}

#[test]
fn row4_input_files_have_size_limits() {
    error_line(&["learn", "--config", "/dev/zero"], "too large");
    error_line(
        &["estimate", "--estimator", "enac", "--input", "/dev/zero"],
        "too large",
    );
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.toml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(2 << 20).unwrap();
    error_line(&["learn", "--config", big.to_str().unwrap()], "too large");
}

// ---- row 5: a URDF nested 50 000 deep ------------------------------------

#[test]
fn row5_deep_urdf_is_refused_by_the_pre_scan() {
    let deep = format!(
        "<robot>{}{}</robot>",
        "<a>".repeat(50_000),
        "</a>".repeat(50_000)
    );
    let start = Instant::now();
    let err = motorskill_cli::urdf_guard::check_urdf_text(&deep, "deep.urdf").unwrap_err();
    assert!(err.to_string().contains("nested deeper"), "{err}");
    assert!(start.elapsed() < Duration::from_secs(1));
}

#[test]
fn row5_tball_refuses_a_deep_urdf() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("deep.urdf");
    std::fs::write(
        &p,
        format!(
            "<robot>{}{}</robot>",
            "<a>".repeat(50_000),
            "</a>".repeat(50_000)
        ),
    )
    .unwrap();
    error_line(
        &["tball", "--urdf", p.to_str().unwrap(), "--rollouts", "15"],
        "nested deeper",
    );
}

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

// ---- row 9: silent inf/NaN ----------------------------------------------

#[test]
fn row9_non_finite_rollouts_are_errors_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("r.csv");
    let c = csv.to_str().unwrap();
    for sigma in ["1e308", "1e200", "1e7"] {
        error_line(
            &[
                "rollout", "--policy", "dmp", "--task", "via", "--sigma", sigma, "--out", c,
            ],
            "sigma",
        );
    }
    let theta = dir.path().join("theta.json");
    std::fs::write(&theta, format!("[{}]", ["1e308"; 10].join(","))).unwrap();
    error_line(
        &[
            "rollout",
            "--policy",
            "dmp",
            "--task",
            "via",
            "--theta",
            theta.to_str().unwrap(),
            "--out",
            c,
        ],
        "θ[0]",
    );
    // Large but accepted θ whose rollout leaves the finite numbers.
    let big = format!("[{}]", ["1e12"; 10].join(","));
    let out = run(&[
        "rollout", "--policy", "dmp", "--task", "via", "--theta", &big, "--out", c,
    ]);
    if !out.status.success() {
        let err = one_line(&out, 2, "rollout with θ = 1e12");
        assert!(err.contains("diverged"), "{err}");
    }
    let out = run(&[
        "rollout", "--policy", "dmp", "--task", "via", "--sigma", "1e6", "--out", c,
    ]);
    if !out.status.success() {
        one_line(&out, 2, "rollout with σ = 1e6");
    } else {
        let csv_text = std::fs::read_to_string(&csv).unwrap();
        assert!(!csv_text.contains("inf") && !csv_text.contains("NaN"));
    }
    std::fs::remove_file(&csv).ok();
    no_stray_files(dir.path());
}

#[test]
fn row9_a_diverging_learn_run_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("d.mcap");
    let err = error_line(
        &[
            "learn",
            "--sigma",
            "1",
            "--rollouts",
            "300",
            "--log",
            log.to_str().unwrap(),
            "--json",
        ],
        "diverged",
    );
    assert!(err.contains("log written to"), "{err}");
    let (_, results) = read_mcap(&log);
    assert_eq!(results["diverged"], true);
}

// ---- row 10: one-line usage errors --------------------------------------

#[test]
fn row10_usage_errors_are_one_line() {
    for (args, needle) in [
        (&["learn", "--policy", "foo"][..], "--policy"),
        (&["learn", "--seed", "-1"][..], "--seed"),
        (
            &["learn", "--rollouts", "18446744073709551616"][..],
            "--rollouts",
        ),
        (&["optimum"][..], "--policy"),
        (
            &[
                "estimate",
                "--estimator",
                "enac",
                "--input",
                "x",
                "--pinv",
                "1e-6",
                "--tikhonov",
                "1e-3",
            ][..],
            "cannot be used with",
        ),
        (&["frob"][..], "frob"),
        (&[][..], "needs a command"),
        (&["learn", "--bogus"][..], "--bogus"),
    ] {
        let err = error_line(args, needle);
        assert!(err.contains("--help"), "{args:?}: {err}");
    }
    let help = run(&["--help"]);
    assert!(help.status.success());
    assert!(text(&help.stdout).contains("Usage"));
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
fn also_step_kl_needs_a_natural_estimator() {
    for est in ["reinforce", "gpomdp"] {
        error_line(
            &[
                "learn",
                "--estimator",
                est,
                "--step",
                "kl",
                "--step-size",
                "0.1",
            ],
            "enac",
        );
        error_line(&["learn", "--estimator", est, "--step", "kl"], "enac");
    }
}

#[test]
fn also_estimate_regularization_is_for_solving_estimators() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("b.json");
    std::fs::write(
        &f,
        r#"{"rollouts": [{"scores": [[1.0, 0.0]], "rewards": [-1.0]}]}"#,
    )
    .unwrap();
    for est in ["reinforce", "gpomdp"] {
        error_line(
            &[
                "estimate",
                "--estimator",
                est,
                "--input",
                f.to_str().unwrap(),
                "--tikhonov",
                "1e-3",
            ],
            "tikhonov",
        );
        error_line(
            &[
                "estimate",
                "--estimator",
                est,
                "--input",
                f.to_str().unwrap(),
                "--pinv",
                "1e-3",
            ],
            "pinv",
        );
    }
}

#[test]
fn also_tball_fixed_step_needs_a_step_size() {
    error_line(
        &[
            "tball",
            "--method",
            "enac",
            "--step",
            "fixed",
            "--rollouts",
            "15",
        ],
        "step-size",
    );
}

#[test]
fn also_theta_inline_or_file() {
    let optimum = run(&["optimum", "--policy", "dmp", "--task", "reach", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&optimum.stdout).unwrap();
    let inline = v["theta_star"].to_string();
    let out = run(&[
        "rollout", "--policy", "dmp", "--task", "reach", "--theta", &inline, "--out", "-",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("opt.json");
    std::fs::write(&f, &optimum.stdout).unwrap();
    let file = run(&[
        "rollout",
        "--policy",
        "dmp",
        "--task",
        "reach",
        "--theta",
        f.to_str().unwrap(),
        "--out",
        "-",
    ]);
    assert!(file.status.success());
    assert_eq!(out.stdout, file.stdout);
    error_line(
        &[
            "rollout", "--policy", "dmp", "--task", "reach", "--theta", "[1, 2", "--out", "-",
        ],
        "--theta",
    );
}

#[test]
fn also_toml_errors_name_line_and_key_and_long_values_are_cut() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("c.toml");
    std::fs::write(&f, "seed = 1\nbatch = \"many\"\n").unwrap();
    let err = error_line(
        &["learn", "--config", f.to_str().unwrap()],
        "line 2, key batch",
    );
    assert!(err.len() < 300, "{err}");
    std::fs::write(&f, "seed = 1\n\nbogus = 3\n").unwrap();
    error_line(
        &["learn", "--config", f.to_str().unwrap()],
        "line 3, key bogus",
    );
    let long = "x".repeat(500_000);
    std::fs::write(&f, format!("estimator = \"{long}\"\n")).unwrap();
    let out = run(&["learn", "--config", f.to_str().unwrap()]);
    let err = one_line(&out, 2, "500 kB value");
    assert!(err.len() < 1000, "{} bytes", err.len());
    let arg = "y".repeat(100_000);
    let out = run(&["learn", "--estimator", &arg]);
    let err = one_line(&out, 2, "100 kB flag");
    assert!(err.len() < 1000, "{} bytes", err.len());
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
