//! `motorskill skill --task FILE.toml`: its input files (the task file, the
//! demonstration CSV, the URDF, `--replay`'s policy.json) of every hostile
//! kind, hostile numbers in the task file and on the command line, outputs
//! that cannot be written, signals, the `--out` folder's lock, and an
//! earlier good `--out` kept by a failed run.
//!
//! What the code does with `--out` after a signal (checked exactly below):
//! a folder the run created holds what was learned (`trajectory.csv`,
//! `policy.json`, `summary.json` under their own names, the summary flagging
//! the stopped seed `interrupted`); a folder holding an earlier run's files
//! keeps them and gets the stopped run's beside them as `NAME.partial.EXT`.

#![allow(unused_imports)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Std, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::{self, files_in, motorskill};
use crate::support::*;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The bundled panda reach task.
fn panda_task() -> PathBuf {
    repo_root().join("tasks/panda_reach.toml")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A copy of tasks/panda_reach.toml in `dir` with absolute URDF and CSV
/// paths (so that it works from anywhere) and `edit` applied to its text.
fn task_copy(dir: &Path, name: &str, edit: impl Fn(&str) -> String) -> PathBuf {
    let text = std::fs::read_to_string(panda_task()).unwrap();
    let urdf = repo_root().join("robots/panda/panda.urdf");
    let csv = repo_root().join("tasks/panda_reach_demo.csv");
    let text = text
        .replace("\"../robots/panda/panda.urdf\"", &format!("{:?}", s(&urdf)))
        .replace("\"panda_reach_demo.csv\"", &format!("{:?}", s(&csv)));
    assert!(text.contains(s(&urdf)) && text.contains(s(&csv)), "{text}");
    let p = dir.join(name);
    std::fs::write(&p, edit(&text)).unwrap();
    p
}

/// `text` with the line starting `key =` replaced by `line`.
fn set_line(text: &str, key: &str, line: &str) -> String {
    let prefix = format!("{key} =");
    assert!(
        text.lines().any(|l| l.starts_with(&prefix)),
        "no {key} in the task"
    );
    text.lines()
        .map(|l| if l.starts_with(&prefix) { line } else { l })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

/// Runs the binary with `args`; fails the test (killing it) if it has not
/// ended within `secs` (a FIFO must not hang a run).
fn run_within(args: &[&str], secs: u64) -> Output {
    let child = Std::new(bin())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(Duration::from_secs(secs)) {
        Ok(out) => out.unwrap(),
        Err(_) => {
            let _ = Std::new("kill").args(["-KILL", &pid.to_string()]).status();
            panic!("{args:?} still running after {secs} s (hangs)");
        }
    }
}

/// Exit 2, one line `error: ...` containing every needle.
#[track_caller]
fn refused(out: &Output, what: &str, needles: &[&str]) -> String {
    let err = one_line(out, 2, what);
    assert!(err.starts_with("error: "), "{what}: {err:?}");
    for n in needles {
        assert!(err.contains(n), "{what}: {err:?} lacks {n:?}");
    }
    err
}

/// A lock file exists in `dir` (a run holds it).
fn locked(dir: &Path) -> bool {
    dir.is_dir() && files_in(dir).iter().any(|n| n.ends_with(".lock"))
}

/// Every file of `dir` with its bytes (None for what is not a file).
fn snapshot(dir: &Path) -> Vec<(String, Option<Vec<u8>>)> {
    files_in(dir)
        .into_iter()
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).ok();
            (n, bytes)
        })
        .collect()
}

/// A finished short run into `out`: the good folder to protect.
fn good_out(out: &Path) {
    let r = run(&[
        "skill",
        "--task",
        s(&panda_task()),
        "--rollouts",
        "30",
        "--out",
        s(out),
    ]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    assert_eq!(
        files_in(out),
        ["policy.json", "summary.json", "trajectory.csv"]
    );
}

const OUT_FILES: [&str; 3] = ["policy.json", "summary.json", "trajectory.csv"];

// ---- input files: FIFO, device, directory, not UTF-8, too large ----------

/// The hostile files, made in `dir`: (path, what the one line says besides
/// the path, if anything in every slot).
fn hostile_files(dir: &Path) -> Vec<(PathBuf, &'static str)> {
    let fifo = dir.join("fifo");
    assert!(Std::new("mkfifo").arg(&fifo).status().unwrap().success());
    let folder = dir.join("folder");
    std::fs::create_dir(&folder).unwrap();
    let latin1 = dir.join("latin1");
    std::fs::write(&latin1, b"t,j\xe9\xff\n0,1\n").unwrap();
    // 17 MiB of zeros (sparse): above the task file's 16 MiB, below the
    // 64 MiB of the CSV, URDF and policy.json, which refuse its contents.
    let big = dir.join("big17");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(17 << 20)
        .unwrap();
    vec![
        (fifo, "not a regular file"),
        (PathBuf::from("/dev/zero"), "not a regular file"),
        (folder, "not a regular file"),
        (latin1, "not UTF-8 text"),
        (big, ""),
    ]
}

/// One input slot: the command line that reads `bad` there.
fn slot_args(dir: &Path, slot: &str, bad: &Path) -> Vec<String> {
    let task = match slot {
        "task" => bad.to_path_buf(),
        "urdf" => task_copy(dir, "u.toml", |t| {
            set_line(t, "urdf", &format!("urdf = {:?}", s(bad)))
        }),
        "csv" => task_copy(dir, "c.toml", |t| {
            set_line(t, "csv", &format!("csv = {:?}", s(bad)))
        }),
        "replay" => panda_task(),
        _ => unreachable!(),
    };
    let mut a = vec![
        "skill".to_string(),
        "--task".into(),
        s(&task).into(),
        "--rollouts".into(),
        "30".into(),
        "--out".into(),
        s(&dir.join("out")).into(),
        "--log".into(),
        s(&dir.join("l.mcap")).into(),
    ];
    if slot == "replay" {
        a.extend(["--replay".into(), s(bad).into()]);
    }
    a
}

#[test]
fn skill_input_files_of_every_hostile_kind_are_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let files = hostile_files(dir.path());
    for slot in ["task", "urdf", "csv", "replay"] {
        for (bad, needle) in &files {
            let args = slot_args(dir.path(), slot, bad);
            let what = format!("{slot} = {}", bad.display());
            let start = Instant::now();
            let out = run_within(&strs(&args), 30);
            let mut needles = vec![s(bad)];
            if !needle.is_empty() {
                needles.push(needle);
            }
            if slot == "task" && bad.ends_with("big17") {
                needles.push("too large");
            }
            if slot == "urdf" {
                needles.push("robot.urdf");
            }
            refused(&out, &what, &needles);
            assert!(
                start.elapsed() < Duration::from_secs(10),
                "{what}: not refused at once"
            );
            assert!(out.stdout.is_empty(), "{what}: {}", text(&out.stdout));
            assert!(!dir.path().join("out").exists(), "{what}: --out created");
            assert!(!dir.path().join("l.mcap").exists(), "{what}: --log written");
        }
    }
    // The FIFO is left a FIFO, nothing else in the folder.
    use std::os::unix::fs::FileTypeExt;
    assert!(
        std::fs::symlink_metadata(dir.path().join("fifo"))
            .unwrap()
            .file_type()
            .is_fifo()
    );
    let mut left = files_in(dir.path());
    left.retain(|n| !["c.toml", "u.toml"].contains(&n.as_str()));
    assert_eq!(left, ["big17", "fifo", "folder", "latin1"]);
}

#[test]
fn skill_inputs_above_their_caps_are_too_large() {
    let dir = tempfile::tempdir().unwrap();
    // 65 MiB of zeros, above every cap of the command.
    let huge = dir.path().join("huge");
    std::fs::File::create(&huge)
        .unwrap()
        .set_len(65 << 20)
        .unwrap();
    for slot in ["task", "urdf", "csv", "replay"] {
        let args = slot_args(dir.path(), slot, &huge);
        let out = run_within(&strs(&args), 30);
        refused(&out, &format!("{slot}: 65 MiB"), &[s(&huge), "too large"]);
        assert!(!dir.path().join("out").exists());
        assert!(!dir.path().join("l.mcap").exists());
    }
}

/// The panda URDF padded by a comment to 17 MiB: well formed, a working
/// robot, above the README's URDF cap of 16 MiB.
#[test]
fn skill_a_17_mib_urdf_is_refused_as_too_large() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo_root().join("robots/panda/panda.urdf")).unwrap();
    let padded = dir.path().join("padded.urdf");
    std::fs::write(
        &padded,
        text.replace(
            "</robot>",
            &format!("<!--{}--></robot>", "x".repeat(17 << 20)),
        ),
    )
    .unwrap();
    let task = task_copy(dir.path(), "t.toml", |t| {
        set_line(t, "urdf", &format!("urdf = {:?}", s(&padded)))
    });
    let out = run_within(&["skill", "--task", s(&task), "--rollouts", "30"], 60);
    refused(&out, "17 MiB URDF", &[s(&padded), "too large"]);
}

#[test]
fn skill_a_deeply_nested_urdf_is_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let deep = dir.path().join("deep.urdf");
    std::fs::write(
        &deep,
        format!(
            "<robot>{}{}</robot>",
            "<a>".repeat(50_000),
            "</a>".repeat(50_000)
        ),
    )
    .unwrap();
    let task = task_copy(dir.path(), "t.toml", |t| {
        set_line(t, "urdf", &format!("urdf = {:?}", s(&deep)))
    });
    let out = run_within(&["skill", "--task", s(&task), "--rollouts", "30"], 60);
    refused(&out, "deep URDF", &["nested deeper"]);
}

// ---- hostile numbers ------------------------------------------------------

/// An edit of the task file's text.
type Edit = Box<dyn Fn(&str) -> String>;

fn append(extra: &'static str) -> Edit {
    Box::new(move |t| format!("{t}\n{extra}\n"))
}

#[test]
fn skill_hostile_numbers_in_the_task_file_are_one_line_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    let log = dir.path().join("l.mcap");
    let cases: Vec<(Edit, &[&str])> = vec![
        (
            Box::new(|t| set_line(t, "rollouts", "rollouts = 1e30")),
            &["`learn.rollouts`", "invalid type"],
        ),
        (
            Box::new(|t| set_line(t, "rollouts", "rollouts = 100000000")),
            &["`learn.rollouts`", "100000000"],
        ),
        (
            Box::new(|t| set_line(t, "seed", "seed = 0\nbasis = 1000")),
            &["`learn.basis`", "1000"],
        ),
        (
            Box::new(|t| set_line(t, "seed", "seed = 0\nseeds = 100000000")),
            &["`learn.seeds`"],
        ),
        (append("[sim]\npolicy_dt = 1e-9"), &["`sim.policy_dt`"]),
        (
            // Both steps tiny: the motion's step count is capped.
            append("[sim]\npolicy_dt = 1e-6\nphysics_dt = 1e-6"),
            &["`sim.policy_dt`", "steps"],
        ),
        (
            Box::new(|t| set_line(t, "weight", "weight = nan")),
            &["`objective[0].weight`", "NaN"],
        ),
        (
            Box::new(|t| set_line(t, "target", "target = [inf, 0, 0]")),
            &["`objective[0].target`", "not finite"],
        ),
        (append("[sim]\nduration = 1e9"), &["`sim.duration`", "3600"]),
        (append("[sim]\nduration = -inf"), &["`sim.duration`"]),
    ];
    for (k, (edit, needles)) in cases.iter().enumerate() {
        let task = task_copy(dir.path(), &format!("t{k}.toml"), edit);
        let tname = task.to_str().unwrap().to_string();
        let start = Instant::now();
        let out = run_within(
            &[
                "skill",
                "--task",
                &tname,
                "--out",
                s(&out_dir),
                "--log",
                s(&log),
            ],
            30,
        );
        let mut all = vec![tname.as_str()];
        all.extend(needles.iter());
        refused(&out, &format!("case {k}"), &all);
        assert!(start.elapsed() < Duration::from_secs(5), "case {k}: slow");
        assert!(!out_dir.exists(), "case {k}: --out created");
        assert!(!log.exists(), "case {k}: --log written");
    }
    no_stray_files(dir.path());
}

#[test]
fn skill_hostile_numbers_on_the_command_line_are_one_line_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    let log = dir.path().join("l.mcap");
    let task = panda_task();
    let cases: &[(&[&str], &str)] = &[
        (&["--seeds", "0"], "--seeds"),
        (&["--seeds", "1001"], "--seeds"),
        (&["--rollouts", "0"], "--rollouts"),
        (&["--rollouts", "100000000"], "--rollouts"),
        (&["--rollouts", "18446744073709551616"], "--rollouts"),
        (
            &["--seed", "18446744073709551615", "--seeds", "2"],
            "--seed",
        ),
        (&["--seed", "-1"], "'-1'"),
        (&["--rollouts", "-5"], "'-5'"),
        (&["--threads", "1000000"], "threads"),
    ];
    for (extra, needle) in cases {
        let mut args = vec![
            "skill",
            "--task",
            s(&task),
            "--out",
            s(&out_dir),
            "--log",
            s(&log),
        ];
        args.extend(extra.iter());
        let start = Instant::now();
        let out = run_within(&args, 30);
        refused(&out, &format!("{extra:?}"), &[needle]);
        assert!(start.elapsed() < Duration::from_secs(5), "{extra:?}: slow");
        assert!(!out_dir.exists(), "{extra:?}: --out created");
        assert!(!log.exists(), "{extra:?}: --log written");
    }
}

#[test]
fn skill_negative_counts_name_their_option() {
    let task = panda_task();
    for flag in ["--seed", "--rollouts", "--seeds"] {
        let out = run(&["skill", "--task", s(&task), flag, "-1"]);
        refused(&out, &format!("{flag} -1"), &[flag]);
    }
}

// ---- outputs ---------------------------------------------------------------

#[test]
fn skill_out_on_a_regular_file_or_a_device_is_refused_and_left_alone() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("notes.txt");
    std::fs::write(&file, b"keep me\n").unwrap();
    let task = panda_task();
    for target in [s(&file), "/dev/null"] {
        let out = run(&[
            "skill",
            "--task",
            s(&task),
            "--rollouts",
            "30",
            "--out",
            target,
        ]);
        refused(&out, &format!("--out {target}"), &[target]);
    }
    assert_eq!(std::fs::read(&file).unwrap(), b"keep me\n");
    assert!(
        std::fs::symlink_metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
    assert_eq!(files_in(dir.path()), ["notes.txt"]);
}

#[test]
fn skill_log_into_a_missing_folder_is_one_line_and_creates_no_out() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("missing").join("l.mcap");
    let out_dir = dir.path().join("out");
    let out = run(&[
        "skill",
        "--task",
        s(&panda_task()),
        "--rollouts",
        "30",
        "--out",
        s(&out_dir),
        "--log",
        s(&log),
    ]);
    let err = refused(&out, "--log missing/l.mcap", &[s(&log)]);
    assert!(!err.contains(".motorskill"), "{err}");
    assert!(!out_dir.exists(), "the failed run left its --out folder");
    assert_eq!(files_in(dir.path()), Vec::<String>::new());
}

#[test]
fn skill_log_dash_into_a_closed_pipe_is_a_quiet_141() {
    // As `skill --log - | head -c 10`.
    let mut child = spawn(&[
        "skill",
        "--task",
        s(&panda_task()),
        "--rollouts",
        "3000",
        "--log",
        "-",
    ]);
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
fn skill_log_dash_writes_a_whole_mcap_on_stdout() {
    let out = run(&[
        "skill",
        "--task",
        s(&panda_task()),
        "--rollouts",
        "30",
        "--log",
        "-",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        out.stdout.ends_with(b"\x89MCAP0\r\n"),
        "stdout ends with {:?}",
        text(&out.stdout[out.stdout.len().saturating_sub(40)..])
    );
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("stdout.mcap");
    std::fs::write(&f, &out.stdout).unwrap();
    read_mcap(&f);
    // And --json beside --log - is refused, as learn's.
    let both = run(&[
        "skill",
        "--task",
        s(&panda_task()),
        "--rollouts",
        "30",
        "--log",
        "-",
        "--json",
    ]);
    refused(&both, "--log - --json", &["stdout"]);
}

#[test]
fn skill_closed_or_full_stdout() {
    let task = panda_task();
    let args = ["skill", "--task", s(&task), "--rollouts", "30", "--json"];
    let mut child = Std::new(bin())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(141), "{}", text(&out.stderr));
    assert!(out.stderr.is_empty(), "{}", text(&out.stderr));
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = Std::new(bin()).args(args).stdout(full).output().unwrap();
    let err = one_line(&out, 2, "skill --json > /dev/full");
    assert!(err.contains("No space left"), "{err}");
}

#[test]
fn skill_a_full_disk_is_one_line_and_leaves_nothing() {
    let Some(disk) = FullDisk::mount() else {
        eprintln!("skipped: cannot mount a tmpfs here (needs root)");
        return;
    };
    let d = disk.path();
    let task = panda_task();
    let log = d.join("l.mcap");
    let out = run(&[
        "skill",
        "--task",
        s(&task),
        "--rollouts",
        "30",
        "--log",
        s(&log),
    ]);
    let err = refused(
        &out,
        "--log on a full disk",
        &["No space left on device", s(&log)],
    );
    assert!(!err.contains(".motorskill"), "{err}");
    let out_dir = d.join("o");
    let out = run(&[
        "skill",
        "--task",
        s(&task),
        "--rollouts",
        "30",
        "--out",
        s(&out_dir),
    ]);
    let err = refused(&out, "--out on a full disk", &["No space left on device"]);
    assert!(!err.contains(".motorskill"), "{err}");
    assert_eq!(files_in(d), ["filler"], "nothing left behind");
}

#[test]
fn skill_a_full_disk_under_out_names_the_file() {
    let Some(disk) = FullDisk::mount() else {
        eprintln!("skipped: cannot mount a tmpfs here (needs root)");
        return;
    };
    let out_dir = disk.path().join("o");
    let out = run(&[
        "skill",
        "--task",
        s(&panda_task()),
        "--rollouts",
        "30",
        "--out",
        s(&out_dir),
    ]);
    refused(
        &out,
        "--out on a full disk",
        &["No space left on device", s(&out_dir)],
    );
}

// ---- signals -----------------------------------------------------------------

/// A long run (`--rollouts 1000000`) into `out` and `log`, stopped by
/// `signal` once it learns; returns its output with stdout read.
fn signalled_skill(out: &Path, log: &Path, signal: &str) -> Output {
    let mut child = spawn(&[
        "skill",
        "--task",
        s(&panda_task()),
        "--rollouts",
        "1000000",
        "--out",
        s(out),
        "--log",
        s(log),
        "--json",
    ]);
    wait_for(|| locked(out), 30.0);
    assert!(locked(out), "the run did not start");
    std::thread::sleep(Duration::from_millis(1000));
    kill(&child, signal);
    let mut stdout = Vec::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_end(&mut stdout)
        .unwrap();
    let o = child.wait_with_output().unwrap();
    Output { stdout, ..o }
}

fn signal_skill(signal: &str, code: i32) {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("o");
    let logs = dir.path().join("logs");
    std::fs::create_dir(&logs).unwrap();
    let log = logs.join("l.mcap");
    let out = signalled_skill(&out_dir, &log, signal);
    let err = one_line(&out, code, &format!("skill, SIG{signal}"));
    assert!(err.contains(&format!("SIG{signal}")), "{err}");
    // stdout: the summary of what was learned, the seed flagged.
    let printed: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("stdout {e}: {}", text(&out.stdout)));
    assert_eq!(printed["seeds"][0]["interrupted"], true, "{printed}");
    let used = printed["seeds"][0]["rollouts"].as_u64().unwrap();
    assert!(used > 0 && used < 1_000_000, "{used} rollouts");
    // --out: the folder the run created holds what was learned, under the
    // files' own names, and nothing else.
    assert_eq!(files_in(&out_dir), OUT_FILES, "{:?}", files_in(&out_dir));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary, printed, "summary.json is what was printed");
    // trajectory.csv: the controlled joints, one row per policy step.
    let csv = std::fs::read_to_string(out_dir.join("trajectory.csv")).unwrap();
    let joints: Vec<&str> = summary["robot"]["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j.as_str().unwrap())
        .collect();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), format!("t,{}", joints.join(",")));
    let rows: Vec<&str> = lines.collect();
    assert!(rows.len() > 10, "{} rows", rows.len());
    for r in &rows {
        let cells: Vec<f64> = r.split(',').map(|c| c.parse().unwrap()).collect();
        assert_eq!(cells.len(), joints.len() + 1, "{r}");
        assert!(cells.iter().all(|c| c.is_finite()), "{r}");
    }
    // policy.json replays to the same final motion and trajectory.
    let replay_dir = dir.path().join("replay");
    let replay = run(&[
        "skill",
        "--task",
        s(&panda_task()),
        "--replay",
        s(&out_dir.join("policy.json")),
        "--out",
        s(&replay_dir),
        "--json",
    ]);
    assert!(replay.status.success(), "{}", text(&replay.stderr));
    let replayed: serde_json::Value = serde_json::from_slice(&replay.stdout).unwrap();
    assert_eq!(replayed["final"], summary["final"], "replay differs");
    assert_eq!(
        std::fs::read_to_string(replay_dir.join("trajectory.csv")).unwrap(),
        csv,
        "the replayed trajectory differs"
    );
    // --log: finished, the summary as results, the seed flagged.
    let (messages, results) = read_mcap(&log);
    assert!(messages > 0);
    assert_eq!(results["seeds"][0]["interrupted"], true, "{results}");
    assert_eq!(files_in(&logs), ["l.mcap"], "no temp file");
}

#[test]
fn skill_sigint_keeps_what_was_learned() {
    signal_skill("INT", 130);
}

#[test]
fn skill_sigterm_keeps_what_was_learned() {
    signal_skill("TERM", 143);
}

#[test]
fn skill_interrupted_beside_a_good_out_keeps_it() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("o");
    good_out(&out_dir);
    let before = snapshot(&out_dir);
    let log = dir.path().join("l.mcap");
    let out = signalled_skill(&out_dir, &log, "TERM");
    one_line(&out, 143, "skill into a good --out, SIGTERM");
    let after = snapshot(&out_dir);
    for (name, bytes) in &before {
        let now = after.iter().find(|(n, _)| n == name).map(|(_, b)| b);
        assert_eq!(now, Some(bytes), "{name} was replaced");
    }
    assert_eq!(
        files_in(&out_dir),
        [
            "policy.json",
            "policy.partial.json",
            "summary.json",
            "summary.partial.json",
            "trajectory.csv",
            "trajectory.partial.csv"
        ]
    );
    let partial: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("summary.partial.json")).unwrap())
            .unwrap();
    assert_eq!(partial["seeds"][0]["interrupted"], true);
    read_mcap(&log);
}

// ---- the --out folder's lock -------------------------------------------------

#[test]
fn skill_a_second_run_into_a_busy_out_is_refused_and_the_first_completes() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("o");
    let task = panda_task();
    // About 4 s of learning.
    let first = spawn(&[
        "skill",
        "--task",
        s(&task),
        "--rollouts",
        "4000",
        "--out",
        s(&out_dir),
        "--json",
    ]);
    wait_for(|| locked(&out_dir), 30.0);
    assert!(locked(&out_dir), "the first run did not start");
    let start = Instant::now();
    let second = run(&[
        "skill",
        "--task",
        s(&task),
        "--rollouts",
        "30",
        "--out",
        s(&out_dir),
    ]);
    assert!(start.elapsed() < Duration::from_secs(5), "not at once");
    refused(
        &second,
        "second skill into a busy --out",
        &["another motorskill run", s(&out_dir)],
    );
    let out = first.wait_with_output().unwrap();
    assert!(out.status.success(), "first: {}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["seeds"][0]["rollouts"], 4000, "{v}");
    assert_eq!(files_in(&out_dir), OUT_FILES);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary, v);
}

/// A panda reach task whose demonstration is 600 000 rows (24 MB): its
/// loading takes about a second.
fn slow_loading_task(dir: &Path) -> PathBuf {
    let demo = std::fs::read_to_string(repo_root().join("tasks/panda_reach_demo.csv")).unwrap();
    let mut lines = demo.lines();
    let header = lines.next().unwrap();
    let last = demo.lines().last().unwrap();
    let posture = &last[last.find(',').unwrap()..];
    let mut csv = String::with_capacity(30 << 20);
    csv.push_str(header);
    csv.push('\n');
    for k in 0..600_000u32 {
        csv.push_str(&format!("{}", f64::from(k) * 0.001));
        csv.push_str(posture);
        csv.push('\n');
    }
    let csv_path = dir.join("slow_demo.csv");
    std::fs::write(&csv_path, csv).unwrap();
    task_copy(dir, "slow.toml", |t| {
        set_line(t, "csv", &format!("csv = {:?}", s(&csv_path)))
    })
}

#[test]
fn skill_runs_started_together_into_a_new_out_one_completes() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("o");
    let slow = slow_loading_task(dir.path());
    let late = spawn(&[
        "skill",
        "--task",
        s(&slow),
        "--rollouts",
        "30",
        "--out",
        s(&out_dir),
    ]);
    std::thread::sleep(Duration::from_millis(200));
    let early = spawn(&[
        "skill",
        "--task",
        s(&panda_task()),
        "--rollouts",
        "4000",
        "--out",
        s(&out_dir),
    ]);
    let late = late.wait_with_output().unwrap();
    refused(
        &late,
        "the run that found the folder locked",
        &["another motorskill run"],
    );
    let early = early.wait_with_output().unwrap();
    assert!(
        early.status.success(),
        "the run holding the lock: {}",
        text(&early.stderr)
    );
    assert_eq!(files_in(&out_dir), OUT_FILES);
}

// ---- failed runs beside a good --out -----------------------------------------

#[test]
fn skill_a_failed_run_keeps_an_earlier_good_out() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("o");
    good_out(&out_dir);
    // A policy of another robot, and a file that is no policy.
    let ur5 = dir.path().join("ur5");
    let r = run(&[
        "skill",
        "--task",
        s(&repo_root().join("tasks/ur5_reach.toml")),
        "--rollouts",
        "30",
        "--out",
        s(&ur5),
    ]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    let other = ur5.join("policy.json");
    let not_policy = out_dir.join("summary.json");
    let task = panda_task();
    let missing_log = dir.path().join("missing").join("l.mcap");
    let before = snapshot(&out_dir);
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--replay", s(&other)], "not a policy of this task"),
        (vec!["--replay", s(&not_policy)], "summary.json"),
        // Fails after the folder is locked.
        (vec!["--log", s(&missing_log)], "l.mcap"),
    ];
    for (extra, needle) in &cases {
        let mut args = vec!["skill", "--task", s(&task), "--out", s(&out_dir)];
        args.extend(extra.iter());
        let out = run(&args);
        refused(&out, &format!("{extra:?}"), &[needle]);
        assert_eq!(snapshot(&out_dir), before, "{extra:?} changed the folder");
        no_stray_files(&out_dir);
    }
    // Fails when installing: a folder stands where policy.json goes.
    std::fs::remove_file(out_dir.join("policy.json")).unwrap();
    std::fs::create_dir(out_dir.join("policy.json")).unwrap();
    let before = snapshot(&out_dir);
    let out = run(&[
        "skill",
        "--task",
        s(&task),
        "--rollouts",
        "60",
        "--out",
        s(&out_dir),
    ]);
    refused(&out, "policy.json a folder", &["policy.json", "nothing in"]);
    assert_eq!(snapshot(&out_dir), before, "the failed install changed it");
    no_stray_files(&out_dir);
}

#[test]
fn skill_a_failed_run_leaves_a_dangling_symlink_out_alone() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("o");
    std::os::unix::fs::symlink("nowhere", &link).unwrap();
    let out = run(&[
        "skill",
        "--task",
        s(&panda_task()),
        "--rollouts",
        "30",
        "--out",
        s(&link),
    ]);
    // Following the link and creating the folder would do too.
    if !out.status.success() {
        refused(&out, "--out a dangling symlink", &[s(&link)]);
    }
    let m = std::fs::symlink_metadata(&link).expect("the symbolic link was removed");
    assert!(m.file_type().is_symlink());
}
