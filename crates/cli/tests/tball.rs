//! `motorskill tball` from the outside: a short run with its Foxglove log, and
//! bad input (URDF problems, time step, counts).

use std::path::Path;

mod common;

use common::{fails_with, json_out, motorskill};

const URDF: &str = include_str!("../../../robots/arm7.urdf");

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn short_tball_run_logs_a_foxglove_scene() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("tball.mcap");
    let v = json_out(&[
        "tball",
        "--rollouts",
        "15",
        "--batch",
        "15",
        "--log",
        log.to_str().unwrap(),
        "--json",
    ]);
    for key in ["imitation_distance", "final_distance", "rollouts"] {
        assert!(v[key].is_number(), "summary lacks {key}");
    }
    assert_eq!(v["rollouts"], 15);
    let bytes = std::fs::read(&log).unwrap();
    let mut schemas = std::collections::BTreeMap::new();
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let schema = msg.channel.schema.as_ref().expect("schema");
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(msg.channel.message_encoding, "json");
        *schemas
            .entry((msg.channel.topic.clone(), schema.name.clone()))
            .or_insert(0u64) += 1;
    }
    let has = |topic: &str, schema: &str| schemas.keys().any(|(t, s)| t == topic && s == schema);
    assert!(has("/tf", "foxglove.FrameTransforms"), "{schemas:?}");
    assert!(has("/scene", "foxglove.SceneUpdate"), "{schemas:?}");
    assert!(schemas.keys().any(|(t, _)| t == "/joint_states"));
    assert!(schemas.keys().any(|(t, _)| t == "/learning/iteration"));
}

#[test]
fn bad_tball_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let truncated = write(d, "truncated.urdf", &URDF[..URDF.len() / 2]);
    let six = write(
        d,
        "six.urdf",
        &URDF.replace(
            r#"<joint name="wrist_deviation" type="revolute">"#,
            r#"<joint name="wrist_deviation" type="fixed">"#,
        ),
    );
    let nobat = write(d, "nobat.urdf", &URDF.replace("bat_link", "stick_link"));
    fails_with(
        &["tball", "--urdf", &format!("{}/missing.urdf", d.display())],
        "cannot read URDF",
    );
    let missing = motorskill()
        .args(["tball", "--urdf", &format!("{}/missing.urdf", d.display())])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(err.matches("os error").count(), 1, "reason repeated: {err}");
    fails_with(&["tball", "--urdf", &truncated], "URDF");
    fails_with(&["tball", "--urdf", &six], "revolute");
    fails_with(&["tball", "--urdf", &nobat], "bat");
    fails_with(&["tball", "--physics-dt=-0.001"], "physics_dt");
    fails_with(&["tball", "--physics-dt", "0"], "physics_dt");
    fails_with(&["tball", "--physics-dt", "0.01"], "physics_dt");
    fails_with(&["tball", "--rollouts", "0"], "rollouts");
    fails_with(
        &["tball", "--method", "enac", "--batch", "5"],
        "needs at least 11",
    );
    fails_with(&["tball", "--sigma", "0"], "sigma");
    fails_with(&["tball", "--solver-iterations", "0"], "solver_iterations");
    fails_with(
        &["tball", "--log", &format!("{}/no/dir/t.mcap", d.display())],
        "cannot create log",
    );
}

/// `tball --method M` runs every method of the loop on the 70 weights (one
/// update each, the smallest budget that covers it) and names it in the
/// settings of its log.
#[test]
fn every_method_runs_on_the_tball() {
    for (method, rollouts) in [
        ("fd", "71"),
        ("reinforce", "15"),
        ("gpomdp", "15"),
        ("enac", "15"),
        ("enac-tv", "15"),
        ("cmaes", "16"),
        ("pibb", "10"),
        ("power", "2"),
        ("pgpe", "4"),
        ("more", "15"),
    ] {
        let v = json_out(&[
            "tball",
            "--method",
            method,
            "--rollouts",
            rollouts,
            "--json",
        ]);
        assert_eq!(v["rollouts"].to_string(), rollouts, "{method}");
        assert_eq!(v["iterations"], 1, "{method}");
        assert!(v["final_distance"].is_number(), "{method}");
        assert_eq!(v["theta"].as_array().unwrap().len(), 70, "{method}");
    }
}

/// Options a method does not take are one-line errors (exit 2).
#[test]
fn options_a_method_does_not_take_are_refused() {
    for (args, needle) in [
        (
            &["--method", "cmaes", "--step", "fixed"][..],
            "invalid option step",
        ),
        (&["--method", "pibb", "--step-size", "0.1"], "step-size"),
        (&["--method", "power", "--noise", "independent"], "noise"),
        (
            &["--method", "pgpe", "--joint-scales", "demo"],
            "joint-scales",
        ),
        (&["--method", "pgpe", "--step", "kl"], "fixed learning rate"),
        (
            &["--method", "reinforce", "--step", "kl"],
            "fixed learning rate",
        ),
        (
            &["--method", "gpomdp", "--step-shrink", "none"],
            "step-shrink",
        ),
        (
            &["--method", "reinforce", "--grow-below", "2"],
            "grow-below",
        ),
        (&["--method", "fd", "--batch-max", "90"], "batch-max"),
        (
            &["--method", "cmaes", "--step-shrink", "snr"],
            "step-shrink",
        ),
        (&["--method", "enac-tv", "--step", "fixed"], "step-size"),
        (&["--method", "cmaes", "--sigma", "-1"], "sigma"),
        (&["--method", "nes"], "unknown method"),
    ] {
        let mut all = vec!["tball", "--rollouts", "30"];
        all.extend_from_slice(args);
        fails_with(&all, needle);
    }
}

/// The T-ball as a task file: the bundled tasks/tball.toml is the default, a copy of it
/// gives the same run, a moved tee another one, and what the paper's simulator cannot do
/// (another direction, another tool) is refused naming the key.
#[test]
fn tball_runs_its_task_file() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let task = std::fs::read_to_string(root.join("tasks/tball.toml")).unwrap();
    let task = task
        .replace(
            "\"../robots/arm7.urdf\"",
            &format!("\"{}\"", root.join("robots/arm7.urdf").display()),
        )
        .replace(
            "\"tball_demo.csv\"",
            &format!("\"{}\"", root.join("tasks/tball_demo.csv").display()),
        );
    let dir = tempfile::tempdir().unwrap();
    let without_time = |mut v: serde_json::Value| {
        v.as_object_mut().unwrap().remove("elapsed_s");
        v
    };
    let default = without_time(json_out(&["tball", "--rollouts", "15", "--json"]));
    let copy = write(dir.path(), "copy.toml", &task);
    let same = without_time(json_out(&[
        "tball",
        "--task",
        &copy,
        "--rollouts",
        "15",
        "--json",
    ]));
    assert_eq!(default, same);
    let moved = write(
        dir.path(),
        "moved.toml",
        &task.replace("ball = [0.0, 1.05, 0.78]", "ball = [0.05, 1.05, 0.78]"),
    );
    let other = without_time(json_out(&[
        "tball",
        "--task",
        &moved,
        "--rollouts",
        "15",
        "--json",
    ]));
    assert_ne!(default["final_distance"], other["final_distance"]);
    for (name, from, to, want) in [
        (
            "direction.toml",
            "direction = [1.0, 0.0, 0.0]",
            "direction = [0.0, 1.0, 0.0]",
            "`objective[0].direction`: motorskill tball measures the distance along +x",
        ),
        (
            "tool.toml",
            "tool = \"bat_link\"",
            "tool = \"hand_link\"",
            "`robot.tool`: motorskill tball swings the URDF's bat link `bat_link`, not `hand_link`",
        ),
        (
            "via.toml",
            "kind = \"acceleration\"",
            "kind = \"via\"\ntarget = [0.0, 0.5, 1.0]\nat = 0.5",
            "`objective[1].kind`: motorskill tball takes a `hit` and an `acceleration` cost",
        ),
    ] {
        let path = write(dir.path(), name, &task.replace(from, to));
        fails_with(&["tball", "--task", &path], want);
    }
}

/// A failed run takes back only an --out folder it made itself: a dangling symbolic link
/// given as --out stays, and so does a folder it did not make.
#[test]
fn a_failed_tball_run_removes_only_its_own_folder() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("o");
    std::os::unix::fs::symlink(dir.path().join("nowhere"), &link).unwrap();
    let missing_log = dir.path().join("no/such/folder/t.mcap");
    let out = motorskill()
        .args(["tball", "--rollouts", "15", "--out"])
        .arg(&link)
        .arg("--log")
        .arg(&missing_log)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    // A new folder of its own is taken back after a later failure (the log's folder
    // is missing), an existing one is kept.
    let fresh = dir.path().join("fresh");
    let out = motorskill()
        .args(["tball", "--rollouts", "15", "--out"])
        .arg(&fresh)
        .arg("--log")
        .arg(&missing_log)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(!fresh.exists(), "the folder this run made is taken back");
    let kept = dir.path().join("kept");
    std::fs::create_dir(&kept).unwrap();
    let out = motorskill()
        .args(["tball", "--rollouts", "15", "--out"])
        .arg(&kept)
        .arg("--log")
        .arg(&missing_log)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(kept.is_dir(), "a folder the run did not make is kept");
}
