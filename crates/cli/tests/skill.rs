//! `motorskill skill --task FILE.toml` end to end: the reach skill learned on the
//! shipped arms (Franka Panda, UR5) through the command line, its `--out` files
//! checked against the chain's forward kinematics, `--replay`, the overrides of
//! the task file's `[learn]`, the refusals of bad task files (one line, nothing
//! written), shards and their merge, the Slurm script, the MCAP log and the
//! independence of the results from the thread count.

use std::path::{Path, PathBuf};

use motorskill_sim::chain::Chain;
use serde_json::Value;

mod common;

use common::{fails_with, files_in, motorskill, succeeds};

/// The workspace's root (tests run in crates/cli).
fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// A shipped task file, by absolute path.
fn task(name: &str) -> PathBuf {
    repo().join("tasks").join(name)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs `args`, expects exit code 2, nothing on stdout and one line on stderr
/// starting with `error: ` that contains every needle (a needle `a|b` is met by
/// either `a` or `b`); returns the line.
fn refused(args: &[&str], needles: &[&str]) -> String {
    let out = motorskill().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{args:?}: stderr {err:?}");
    assert!(out.stdout.is_empty(), "{args:?} printed to stdout");
    assert!(err.starts_with("error: "), "{args:?}: stderr {err:?}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line: {err:?}"
    );
    for needle in needles {
        assert!(
            needle.split('|').any(|n| err.contains(n)),
            "{args:?}: stderr {err:?} lacks {needle:?}"
        );
    }
    err
}

/// A task file's TOML.
fn task_toml(path: &Path) -> toml::Value {
    toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn point(v: &toml::Value) -> [f64; 3] {
    let a = v.as_array().unwrap();
    assert_eq!(a.len(), 3);
    [0, 1, 2].map(|i| a[i].as_float().unwrap())
}

/// The rows of a trajectory.csv: header, then the numbers of every row.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect::<Vec<_>>();
    let rows = lines
        .map(|l| {
            let row: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            assert_eq!(row.len(), header.len(), "{}: row {l:?}", path.display());
            row
        })
        .collect();
    (header, rows)
}

/// The reach must-show of one robot's shipped task: 5 seeds through the CLI.
fn reach_must_show(robot: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let task_path = task(&format!("{robot}_reach.toml"));
    let summary: Value = serde_json::from_slice(
        &succeeds([
            "skill",
            "--task",
            s(&task_path),
            "--seeds",
            "5",
            "--json",
            "--out",
            s(&out),
        ])
        .stdout,
    )
    .unwrap();
    assert_eq!(summary, {
        let mut on_disk = read_json(&out.join("summary.json"));
        on_disk["elapsed_s"] = summary["elapsed_s"].clone();
        on_disk
    });

    // The learned motion reaches; the imitation does not; the limits hold.
    let median = summary["median"][0]["error_m"].as_f64().unwrap();
    assert!(median <= 0.01, "{robot}: median final error {median} m");
    let imitation = summary["imitation"]["objectives"][0]["error_m"]
        .as_f64()
        .unwrap();
    assert!(imitation >= 0.10, "{robot}: imitation error {imitation} m");
    let seeds = summary["seeds"].as_array().unwrap();
    assert_eq!(seeds.len(), 5);
    for (i, seed) in seeds.iter().enumerate() {
        assert_eq!(seed["seed"], i as u64);
        for ratio in ["speed_ratio", "effort_ratio"] {
            let r = seed["final"][ratio].as_f64().unwrap();
            assert!(r <= 1.0, "{robot}: seed {i}: {ratio} {r}");
        }
    }
    assert_eq!(summary["final"], seeds[0]["final"]);

    // trajectory.csv: t, then the chain's joints, one row per 0.01 s over the
    // demonstration's length.
    let joints: Vec<String> = summary["robot"]["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j.as_str().unwrap().to_string())
        .collect();
    assert_eq!(joints.len(), if robot == "panda" { 7 } else { 6 });
    let (header, rows) = read_csv(&out.join("trajectory.csv"));
    assert_eq!(header[0], "t");
    assert_eq!(header[1..], joints[..]);
    let (_, demo) = read_csv(&task_path.with_file_name(format!("{robot}_reach_demo.csv")));
    let length = demo.last().unwrap()[0] - demo[0][0];
    assert_eq!(rows.len(), (length / 0.01).round() as usize + 1);
    for (k, row) in rows.iter().enumerate() {
        assert!(
            (row[0] - k as f64 * 0.01).abs() < 1e-9,
            "{robot}: row {k} at t = {}",
            row[0]
        );
    }

    // Its last row through the chain's forward kinematics: at the target, and
    // exactly the summary's error.
    let file = task_toml(&task_path);
    let target = point(&file["objective"][0]["target"]);
    let tool_point = point(&file["robot"]["tool_point"]);
    let tool = file["robot"]["tool"].as_str().unwrap();
    assert_eq!(summary["robot"]["tool"], tool);
    let urdf_path = task_path
        .parent()
        .unwrap()
        .join(file["robot"]["urdf"].as_str().unwrap());
    let urdf = std::fs::read_to_string(urdf_path).unwrap();
    let chain = Chain::from_urdf_str(&urdf, None, tool).unwrap();
    assert_eq!(chain.joint_names(), joints);
    let q = &rows.last().unwrap()[1..];
    let fk = chain.tool_point(q, &tool_point.into());
    let d =
        ((fk[0] - target[0]).powi(2) + (fk[1] - target[1]).powi(2) + (fk[2] - target[2]).powi(2))
            .sqrt();
    assert!(d <= 0.01, "{robot}: the last row is {d} m from the target");
    let reported = summary["final"]["objectives"][0]["error_m"]
        .as_f64()
        .unwrap();
    assert!(
        (d - reported).abs() <= 1e-9,
        "{robot}: FK of the last row is {d} m from the target, the summary says {reported}"
    );

    // Several seeds: the return curve too.
    let names = files_in(&out);
    for f in [
        "policy.json",
        "skill_curve.csv",
        "skill_objective.png",
        "skill_objective.svg",
        "skill_return.png",
        "skill_return.svg",
        "summary.json",
        "trajectory.csv",
    ] {
        assert!(names.contains(&f.to_string()), "{robot}: {names:?}");
    }
}

#[test]
fn panda_reach_learns_through_the_cli() {
    reach_must_show("panda");
}

#[test]
fn ur5_reach_learns_through_the_cli() {
    reach_must_show("ur5");
}

/// Learns `task_path` with `rollouts` into `out`; returns the summary.
fn learn(task_path: &Path, rollouts: &str, out: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "skill",
        "--task",
        s(task_path),
        "--rollouts",
        rollouts,
        "--json",
        "--out",
        s(out),
    ];
    args.extend_from_slice(extra);
    serde_json::from_slice(&succeeds(&args).stdout).unwrap()
}

#[test]
fn replay_gives_the_learned_motion_and_refuses_foreign_or_damaged_policies() {
    let dir = tempfile::tempdir().unwrap();
    let panda = task("panda_reach.toml");
    let out = dir.path().join("panda");
    let learned = learn(&panda, "100", &out, &[]);
    let policy = out.join("policy.json");
    let replayed: Value = serde_json::from_slice(
        &succeeds([
            "skill",
            "--task",
            s(&panda),
            "--replay",
            s(&policy),
            "--json",
        ])
        .stdout,
    )
    .unwrap();
    assert_eq!(replayed["final"], learned["final"]);
    assert_eq!(replayed["imitation"], learned["imitation"]);
    assert_ne!(
        learned["final"], learned["imitation"],
        "learning changed it"
    );

    // The UR5's policy on the Panda's task.
    let ur5_out = dir.path().join("ur5");
    learn(&task("ur5_reach.toml"), "10", &ur5_out, &[]);
    let foreign = ur5_out.join("policy.json");
    refused(
        &["skill", "--task", s(&panda), "--replay", s(&foreign)],
        &[s(&foreign)],
    );

    // Not JSON.
    let broken = dir.path().join("broken.json");
    let text = std::fs::read_to_string(&policy).unwrap();
    std::fs::write(&broken, &text[..text.len() / 2]).unwrap();
    refused(
        &["skill", "--task", s(&panda), "--replay", s(&broken)],
        &[s(&broken)],
    );

    // A weight that is a string.
    let mut p: Value = serde_json::from_str(&text).unwrap();
    assert!(p["weights"][0].is_number(), "weights: {}", p["weights"]);
    p["weights"][0] = Value::from("x");
    let stringly = dir.path().join("stringly.json");
    std::fs::write(&stringly, serde_json::to_string_pretty(&p).unwrap()).unwrap();
    refused(
        &["skill", "--task", s(&panda), "--replay", s(&stringly)],
        &[s(&stringly)],
    );
}

#[test]
fn the_command_line_overrides_the_learn_table() {
    let dir = tempfile::tempdir().unwrap();
    let panda = task("panda_reach.toml");
    let summary = learn(
        &panda,
        "50",
        &dir.path().join("out"),
        &["--seed", "3", "--method", "cmaes"],
    );
    assert_eq!(summary["rollouts"], 50);
    assert_eq!(summary["method"], "cmaes");
    assert_eq!(summary["seeds"].as_array().unwrap().len(), 1);
    assert_eq!(summary["seeds"][0]["seed"], 3);
    let used = summary["seeds"][0]["rollouts"].as_u64().unwrap();
    assert!(used > 0 && used <= 50, "{used} rollouts used");

    // enac explores the actions: no goals to learn with it.
    refused(
        &["skill", "--task", s(&panda), "--method", "enac"],
        &[s(&panda), "`learn.goals`"],
    );
}

/// The 1-based line of the first line of `text` that starts with `prefix`.
fn line_of(text: &str, prefix: &str) -> usize {
    text.lines().position(|l| l.starts_with(prefix)).unwrap() + 1
}

#[test]
fn bad_task_files_are_refused_in_one_line_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let shipped = std::fs::read_to_string(task("panda_reach.toml")).unwrap();
    let demo = std::fs::read_to_string(task("panda_reach_demo.csv")).unwrap();
    let urdf = repo().join("robots/panda/panda.urdf");
    // The shipped task with an absolute URDF path and the CSV next to it.
    let base = shipped
        .lines()
        .map(|l| {
            if l.starts_with("urdf = ") {
                format!("urdf = {:?}", s(&urdf))
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n";
    assert!(base.contains("csv = \"panda_reach_demo.csv\""));
    let replace = |from: &str, to: &str| {
        assert!(base.contains(from), "{from:?}");
        base.replacen(from, to, 1)
    };
    let mut demo_lines: Vec<String> = demo.lines().map(str::to_string).collect();

    struct Case {
        name: &'static str,
        task: String,
        csv: String,
        /// Besides the file: what the line must name.
        needles: Vec<String>,
        /// The file the line must name: the task file (false) or the CSV (true).
        names_csv: bool,
    }
    let case = |name, task: String, needles: Vec<String>| Case {
        name,
        task,
        csv: demo.clone(),
        needles,
        names_csv: false,
    };
    let mut cases = Vec::new();

    let t = replace("tool = \"panda_hand\"", "tool = \"panda_hand\"\ntol = 1");
    let l = line_of(&t, "tol = ");
    cases.push(case(
        "unknown_key",
        t,
        vec![format!("line {l}:"), "`robot.tol`".into()],
    ));

    let t = replace("weight = 1000.0", "weight = \"x\"");
    let l = line_of(&t, "weight = ");
    cases.push(case(
        "wrong_type",
        t,
        vec![format!("line {l}:"), "`objective[0].weight`".into()],
    ));

    let t = replace("tool = \"panda_hand\"", "tool = \"panda_gripper_tip\"");
    cases.push(case(
        "missing_tool_link",
        t,
        vec!["`robot.tool`".into(), "panda_gripper_tip".into()],
    ));

    let t = replace("target = [", "target = [5.0, 0.0, 0.0] # [");
    let l = line_of(&t, "target = ");
    cases.push(case(
        "target_out_of_reach",
        t,
        vec![format!("line {l}:"), "`objective[0].target`".into()],
    ));

    let bad_urdf = dir.path().join("not_xml.urdf");
    std::fs::write(&bad_urdf, "this is not XML {\n").unwrap();
    let t = replace(
        &format!("urdf = {:?}", s(&urdf)),
        &format!("urdf = {:?}", s(&bad_urdf)),
    );
    cases.push(case(
        "urdf_not_xml",
        t,
        vec!["`robot.urdf`".into(), s(&bad_urdf).into()],
    ));

    let t = replace(
        "tool = \"panda_hand\"",
        "tool = \"panda_link3\"\nbase = \"panda_hand\"",
    );
    cases.push(case(
        "base_not_above_tool",
        t,
        vec!["`robot.tool`|`robot.base`".into(), "panda_link3".into()],
    ));

    // The CSV's problems: the line names the CSV.
    let header = demo_lines[0].clone();
    let cut: Vec<&str> = header.split(',').collect();
    let missing = demo_lines
        .iter()
        .map(|l| {
            l.split(',')
                .take(cut.len() - 1)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect::<Vec<_>>()
        .join("\n");
    cases.push(Case {
        name: "csv_missing_joint",
        task: base.clone(),
        csv: missing + "\n",
        needles: vec!["missing column".into(), "`panda_joint7`".into()],
        names_csv: true,
    });

    let mut swapped = demo_lines.clone();
    swapped.swap(3, 4); // lines 4 and 5: line 5's time is before line 4's
    cases.push(Case {
        name: "csv_unsorted",
        task: base.clone(),
        csv: swapped.join("\n") + "\n",
        needles: vec!["line 5:".into()],
        names_csv: true,
    });

    let mut cells: Vec<String> = demo_lines[6].split(',').map(str::to_string).collect();
    cells[3] = "inf".into(); // line 7, column 4: panda_joint3
    demo_lines[6] = cells.join(",");
    cases.push(Case {
        name: "csv_not_finite",
        task: base.clone(),
        csv: demo_lines.join("\n") + "\n",
        needles: vec!["line 7:".into(), "column 4".into(), "`panda_joint3`".into()],
        names_csv: true,
    });

    for c in &cases {
        let folder = dir.path().join(c.name);
        std::fs::create_dir(&folder).unwrap();
        let task_path = folder.join("task.toml");
        let csv_path = folder.join("panda_reach_demo.csv");
        std::fs::write(&task_path, &c.task).unwrap();
        std::fs::write(&csv_path, &c.csv).unwrap();
        let out = folder.join("out");
        let log = folder.join("run.mcap");
        let file = if c.names_csv { &csv_path } else { &task_path };
        let mut needles = vec![format!("error: {}: ", s(file))];
        needles.extend(c.needles.iter().cloned());
        let needles: Vec<&str> = needles.iter().map(String::as_str).collect();
        let line = refused(
            &[
                "skill",
                "--task",
                s(&task_path),
                "--out",
                s(&out),
                "--log",
                s(&log),
            ],
            &needles,
        );
        assert!(!out.exists(), "{}: {line}: --out written", c.name);
        assert!(!log.exists(), "{}: {line}: --log written", c.name);
    }

    // A task file that is a directory.
    let folder = dir.path().join("a_dir.toml");
    std::fs::create_dir(&folder).unwrap();
    let out = dir.path().join("dir_out");
    let log = dir.path().join("dir.mcap");
    refused(
        &[
            "skill",
            "--task",
            s(&folder),
            "--out",
            s(&out),
            "--log",
            s(&log),
        ],
        &[&format!("error: {}: ", s(&folder)), "not a regular file"],
    );
    assert!(!out.exists() && !log.exists());

    // The sound version of the same files runs (the failures are the edits').
    let ok = dir.path().join("ok");
    std::fs::create_dir(&ok).unwrap();
    std::fs::write(ok.join("task.toml"), &base).unwrap();
    std::fs::write(ok.join("panda_reach_demo.csv"), &demo).unwrap();
    succeeds([
        "skill",
        "--task",
        s(&ok.join("task.toml")),
        "--rollouts",
        "10",
    ]);
}

const SHARDED: &[&str] = &["--seeds", "4", "--rollouts", "100"];

fn skill_into(out: &Path, extra: &[&str]) {
    let panda = task("panda_reach.toml");
    let mut args = vec!["skill", "--task", s(&panda)];
    args.extend_from_slice(SHARDED);
    args.extend_from_slice(extra);
    args.extend(["--out", s(out)]);
    succeeds(&args);
}

#[test]
fn shards_merge_into_the_unsharded_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("A");
    skill_into(&full, &[]);
    let parts: Vec<PathBuf> = (0..2)
        .map(|k| {
            let p = dir.path().join(format!("S{k}"));
            skill_into(&p, &["--shard", &format!("{k}/2")]);
            p
        })
        .collect();
    let merged = dir.path().join("M");
    succeeds(["merge", s(&parts[0]), s(&parts[1]), "--out", s(&merged)]);
    assert_eq!(files_in(&full), files_in(&merged));
    for name in ["trajectory.csv", "policy.json", "skill_curve.csv"] {
        assert!(
            std::fs::read(full.join(name)).unwrap() == std::fs::read(merged.join(name)).unwrap(),
            "{name} differs between the unsharded and the merged run"
        );
    }
    let (mut a, mut m) = (
        read_json(&full.join("summary.json")),
        read_json(&merged.join("summary.json")),
    );
    a.as_object_mut().unwrap().remove("elapsed_s").unwrap();
    m.as_object_mut().unwrap().remove("elapsed_s").unwrap();
    assert_eq!(a, m);

    // One shard missing.
    let again = dir.path().join("M2");
    refused(
        &["merge", s(&parts[0]), "--out", s(&again)],
        &["shard 1 of 2"],
    );
    assert!(!again.exists());

    // A shard writes into --out.
    let panda = task("panda_reach.toml");
    fails_with(&["skill", "--task", s(&panda), "--shard", "0/2"], "--out");
}

#[test]
fn merge_finds_a_relative_task_file_from_another_directory() {
    let dir = tempfile::tempdir().unwrap();
    let parts: Vec<PathBuf> = (0..2)
        .map(|k| {
            let p = dir.path().join(format!("S{k}"));
            let out = motorskill()
                .current_dir(repo())
                .args([
                    "skill",
                    "--task",
                    "tasks/panda_reach.toml",
                    "--seeds",
                    "2",
                    "--rollouts",
                    "20",
                    "--shard",
                    &format!("{k}/2"),
                    "--out",
                    s(&p),
                ])
                .output()
                .unwrap();
            assert!(out.status.success());
            p
        })
        .collect();
    let merged = dir.path().join("M");
    let out = motorskill()
        .current_dir(dir.path())
        .args(["merge", s(&parts[0]), s(&parts[1]), "--out", s(&merged)])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(merged.join("trajectory.csv").exists());
}

#[test]
fn slurm_writes_a_job_array_of_skill_shards() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let run = |task: &str| {
        motorskill()
            .current_dir(repo())
            .args([
                "slurm",
                "--shards",
                "2",
                "--out",
                s(&out),
                "--",
                "skill",
                "--task",
                task,
                "--seeds",
                "2",
            ])
            .output()
            .unwrap()
    };
    let o = run("tasks/panda_reach.toml");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let script = String::from_utf8(o.stdout).unwrap();
    assert!(script.contains("--array=0-1"), "{script}");
    assert!(script.contains("skill --task"), "{script}");
    assert!(script.contains("merge"), "{script}");

    let o = run("nonexistent.toml");
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stdout.is_empty());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with("error: ") && err.contains("nonexistent.toml"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}

#[test]
fn slurm_script_names_the_task_file_wherever_it_is_submitted() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let o = motorskill()
        .current_dir(repo())
        .args([
            "slurm",
            "--shards",
            "2",
            "--out",
            s(&out),
            "--",
            "skill",
            "--task",
            "tasks/panda_reach.toml",
            "--seeds",
            "2",
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    let script = String::from_utf8(o.stdout).unwrap();
    let absolute = task("panda_reach.toml");
    assert!(
        script.contains(&format!("--task {}", s(&absolute)))
            || script.contains(&format!("--chdir={}", s(&repo()))),
        "{script}"
    );
}

#[test]
fn the_log_holds_the_robot_and_its_motions() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("skill.mcap");
    let panda = task("panda_reach.toml");
    succeeds([
        "skill",
        "--task",
        s(&panda),
        "--rollouts",
        "20",
        "--log",
        s(&log),
    ]);
    let bytes = std::fs::read(&log).unwrap();
    let urdf = std::fs::read(repo().join("robots/panda/panda.urdf")).unwrap();

    let index = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary section");
    let attachments: Vec<_> = index
        .attachment_indexes
        .iter()
        .map(|i| mcap::read::attachment(&bytes, i).unwrap())
        .collect();
    let names: Vec<&str> = attachments.iter().map(|a| a.name.as_str()).collect();
    let a = attachments
        .iter()
        .find(|a| a.name == "panda.urdf")
        .unwrap_or_else(|| panic!("no panda.urdf attachment: {names:?}"));
    assert_eq!(&a.data[..], &urdf[..]);

    let joints: Vec<String> = (1..=7).map(|i| format!("panda_joint{i}")).collect();
    let mut topics = std::collections::BTreeMap::<String, usize>::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        *topics.entry(m.channel.topic.clone()).or_default() += 1;
        let json: Value = serde_json::from_slice(&m.data).unwrap();
        match m.channel.topic.as_str() {
            "/joint_states" => {
                let names: Vec<&str> = json["joints"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|j| j["name"].as_str().unwrap())
                    .collect();
                assert_eq!(names, joints);
            }
            "/robot_description" => {
                assert_eq!(json["data"].as_str().unwrap().as_bytes(), &urdf[..]);
            }
            _ => {}
        }
    }
    for topic in ["/joint_states", "/tf", "/robot_description"] {
        assert!(topics.contains_key(topic), "{topic} missing: {topics:?}");
    }
    // The imitated and the final motion: 151 states each.
    assert_eq!(topics["/joint_states"], 2 * 151);
    assert_eq!(topics["/tf"], 2 * 151);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let panda = task("panda_reach.toml");
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    learn(&panda, "200", &one, &["--threads", "1"]);
    learn(&panda, "200", &two, &["--threads", "2"]);
    for name in ["trajectory.csv", "policy.json"] {
        assert!(
            std::fs::read(one.join(name)).unwrap() == std::fs::read(two.join(name)).unwrap(),
            "{name} differs between --threads 1 and --threads 2"
        );
    }
}

#[test]
fn zero_seeds_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let panda = task("panda_reach.toml");
    let log = dir.path().join("run.mcap");
    refused(
        &["skill", "--task", s(&panda), "--seeds", "0", "--json"],
        &["--seeds"],
    );
    let out = dir.path().join("out");
    refused(
        &[
            "skill",
            "--task",
            s(&panda),
            "--seeds",
            "0",
            "--out",
            s(&out),
            "--log",
            s(&log),
        ],
        &["--seeds"],
    );
    assert!(!out.exists(), "--out written");
    assert!(!log.exists(), "--log written");
}
