//! `motorskill learn`, `optimum` and `rollout` from the outside: results,
//! reproducibility, MCAP logs (also after Ctrl-C) and bad input.

use std::collections::BTreeMap;
use std::path::Path;

mod common;

use common::{fails_with, files_in, interrupted_after, json_out, motorskill};

#[test]
fn learn_is_identical_for_any_thread_count() {
    for est in ["enac", "gpomdp", "fd", "enac-tv"] {
        let base = [
            "learn",
            "--estimator",
            est,
            "--rollouts",
            "300",
            "--seed",
            "7",
            "--json",
        ];
        let mut one: Vec<&str> = base.to_vec();
        one.extend(["--threads", "1"]);
        let mut two: Vec<&str> = base.to_vec();
        two.extend(["--threads", "2"]);
        let (a, b) = (json_out(&one), json_out(&two));
        for key in ["final_gap", "final_return", "rollouts", "theta"] {
            assert_eq!(
                a[key], b[key],
                "{est}: {key} differs between 1 and 2 threads"
            );
        }
    }
}

/// `--tv-segments` (Section 4.3.2): one segment per step is the literal
/// enac-tv run, bit for bit; fewer segments learn too; also from TOML.
#[test]
fn learn_enac_tv_with_time_segments() {
    let run = |extra: &[&str]| {
        let mut args = vec![
            "learn",
            "--estimator",
            "enac-tv",
            "--rollouts",
            "150",
            "--json",
        ];
        args.extend_from_slice(extra);
        json_out(&args)
    };
    let literal = run(&[]);
    let same = run(&["--tv-segments", "201"]);
    let fewer = run(&["--tv-segments", "20"]);
    for key in ["final_gap", "final_return", "rollouts", "theta"] {
        assert_eq!(literal[key], same[key], "{key}");
    }
    assert_ne!(literal["theta"], fewer["theta"]);
    assert!(fewer["final_gap"].as_f64().unwrap().is_finite());
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("tv.toml");
    std::fs::write(
        &cfg,
        "estimator = \"enac-tv\"\ntv_segments = 20\nrollouts = 150\n",
    )
    .unwrap();
    let from_file = json_out(&["learn", "--config", cfg.to_str().unwrap(), "--json"]);
    assert_eq!(from_file["theta"], fewer["theta"]);
}

#[test]
fn learn_config_file_and_flags() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("run.toml");
    std::fs::write(
        &cfg,
        "policy = \"spline\"\ntask = \"via\"\nestimator = \"enac\"\nrollouts = 60\nsigma = 0.1\n",
    )
    .unwrap();
    let v = json_out(&["learn", "--config", cfg.to_str().unwrap(), "--json"]);
    assert_eq!(v["policy"], "spline");
    assert_eq!(v["task"], "via");
    assert_eq!(v["rollouts"], 60);
    // A flag wins over the file.
    let v = json_out(&[
        "learn",
        "--config",
        cfg.to_str().unwrap(),
        "--rollouts",
        "30",
        "--json",
    ]);
    assert_eq!(v["rollouts"], 30);
}

/// Per topic: (schema name, schema encoding, message encoding, message count).
type Channels = BTreeMap<String, (String, String, String, u64)>;

/// Reads an MCAP file with the mcap crate: its channels and its metadata.
fn inspect(path: &Path) -> (Channels, BTreeMap<String, String>) {
    let bytes = std::fs::read(path).unwrap();
    let mut channels = BTreeMap::new();
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let schema = msg
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        let e = channels.entry(msg.channel.topic.clone()).or_insert((
            schema.name.clone(),
            schema.encoding.clone(),
            msg.channel.message_encoding.clone(),
            0,
        ));
        e.3 += 1;
        let _: serde_json::Value = serde_json::from_slice(&msg.data).expect("JSON message");
    }
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("finished file has a summary");
    let mut meta = BTreeMap::new();
    for idx in &summary.metadata_indexes {
        let m = mcap::read::metadata(&bytes, idx).unwrap();
        meta.extend(m.metadata);
    }
    (channels, meta)
}

/// Every message of an MCAP file in file order: (topic, log time).
fn message_times(path: &Path) -> Vec<(String, u64)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (m.channel.topic.clone(), m.log_time)
        })
        .collect()
}

#[test]
fn learn_log_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.mcap");
    let v = json_out(&[
        "learn",
        "--rollouts",
        "150",
        "--batch",
        "15",
        "--log",
        log.to_str().unwrap(),
        "--json",
    ]);
    let iterations = v["iterations"].as_u64().unwrap();
    assert_eq!(iterations, 10);
    let (channels, meta) = inspect(&log);
    for (topic, (schema, enc, menc, _)) in &channels {
        assert_eq!(enc, "jsonschema", "{topic}");
        assert_eq!(menc, "json", "{topic}");
        assert!(!schema.is_empty());
    }
    assert_eq!(
        channels["/learning/iteration"].3,
        iterations + 1,
        "one record per update plus the start"
    );
    assert_eq!(channels["/learning/rollout"].3, iterations + 1);
    assert_eq!(
        channels["/trajectory"].3, 201,
        "the final movement, one message per step"
    );
    // Two clocks: iteration m at m s, the movement from 2 s after the last
    // iteration; the file is in log-time order.
    let times = message_times(&log);
    let backward = times.windows(2).filter(|w| w[1].1 < w[0].1).count();
    assert_eq!(backward, 0, "messages written in log-time order");
    let of = |topic: &str| -> Vec<u64> {
        times
            .iter()
            .filter(|(t, _)| t == topic)
            .map(|m| m.1)
            .collect()
    };
    let s = 1_000_000_000;
    let expected: Vec<u64> = (0..=iterations).map(|m| m * s).collect();
    assert_eq!(of("/learning/iteration"), expected);
    assert_eq!(of("/learning/rollout"), expected);
    let trajectory = of("/trajectory");
    assert_eq!(trajectory[0], (iterations + 2) * s, "movement clock start");
    let end = (iterations + 4) * s;
    assert!(trajectory[200].abs_diff(end) < 1000, "t = 2 s at {end} ns");
    let config: serde_json::Value = serde_json::from_str(&meta["config"]).unwrap();
    assert_eq!(config["settings"]["rollouts"], 150);
    assert_eq!(config["settings"]["method"], "enac");
    assert!(meta["version"].starts_with(env!("CARGO_PKG_VERSION")));
    assert_eq!(files_in(dir.path()), vec!["run.mcap".to_string()]);
}

#[cfg(unix)]
#[test]
fn interrupted_learn_keeps_a_finished_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("long.mcap");
    let out = interrupted_after(
        &[
            "learn",
            "--estimator",
            "enac-tv",
            "--rollouts",
            "100000000",
            "--log",
            log.to_str().unwrap(),
            "--json",
        ],
        1500,
    );
    assert_eq!(
        out.status.code(),
        Some(130),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["interrupted"], true);
    let iterations = v["iterations"].as_u64().unwrap();
    assert!(iterations >= 1);
    let (channels, _) = inspect(&log);
    assert_eq!(channels["/learning/iteration"].3, iterations + 1);
    assert!(channels.contains_key("/trajectory"));
    assert_eq!(
        files_in(dir.path()),
        vec!["long.mcap".to_string()],
        "no temporary file left"
    );
}

/// `--log` onto a full disk (a 4 KiB tmpfs, mounted only where the tests
/// may mount one, i.e. as root; skipped elsewhere): one line naming the
/// cause, exit code 2, nothing on stdout, no file left on the disk.
#[cfg(target_os = "linux")]
#[test]
fn learn_log_on_a_full_disk_fails_cleanly() {
    use std::process::Command as Std;
    /// Unmounts on drop, also when an assertion fails.
    struct Mount<'a>(&'a Path);
    impl Drop for Mount<'_> {
        fn drop(&mut self) {
            let _ = Std::new("umount").arg(self.0).status();
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full");
    std::fs::create_dir(&full).unwrap();
    let mounted = Std::new("mount")
        .args(["-t", "tmpfs", "-o", "size=4k", "tmpfs"])
        .arg(&full)
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("skipped: cannot mount a tmpfs here (needs root)");
        return;
    }
    let _mount = Mount(&full);
    let log = full.join("x.mcap");
    fails_with(
        &["learn", "--rollouts", "150", "--log", log.to_str().unwrap()],
        "No space left on device",
    );
    assert_eq!(files_in(&full), Vec::<String>::new(), "no stray file");
}

#[test]
fn rollout_writes_csv() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.csv");
    let theta = dir.path().join("theta.json");
    let opt = json_out(&["optimum", "--policy", "spline", "--task", "reach", "--json"]);
    std::fs::write(&theta, opt.to_string()).unwrap();
    motorskill()
        .args([
            "rollout",
            "--policy",
            "spline",
            "--task",
            "reach",
            "--theta",
            theta.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .assert()
        .success();
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("k,t,q,qd,qdd,reward"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 201);
    let total: f64 = rows.iter().map(|r| r[5]).sum();
    let j_star = opt["j_star"].as_f64().unwrap();
    assert!(
        ((total - j_star) / j_star).abs() < 1e-12,
        "return of θ* {total} vs J(θ*) {j_star}"
    );
    // Seeded exploration is reproducible.
    let a = dir.path().join("a.csv");
    let b = dir.path().join("b.csv");
    for p in [&a, &b] {
        motorskill()
            .args([
                "rollout",
                "--policy",
                "dmp",
                "--task",
                "via",
                "--sigma",
                "2",
                "--seed",
                "4",
                "--out",
                p.to_str().unwrap(),
            ])
            .assert()
            .success();
    }
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn bad_input_is_one_line_exit_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |name: &str| d.join(name).to_str().unwrap().to_string();
    std::fs::write(d.join("short.json"), "[1, 2, 3]").unwrap();
    std::fs::write(d.join("nan.json"), "[0,0,0,0,0,0,0,0,0,\"x\"]").unwrap();
    std::fs::write(d.join("broken.json"), "{\"theta\": [1, 2").unwrap();
    std::fs::write(d.join("unknown.toml"), "sigmaa = 1\n").unwrap();
    std::fs::write(d.join("wrongtype.toml"), "sigma = \"big\"\n").unwrap();
    let before = files_in(d);
    let (out, nowhere) = (p("o.csv"), format!("{}/no/such/dir", d.display()));
    // `rollout` of DMP reach with `extra` options, writing `o.csv`.
    let rollout = |extra: &[&str]| -> Vec<String> {
        let mut a = vec!["rollout", "--policy", "dmp", "--task", "reach"];
        a.extend_from_slice(extra);
        if !extra.contains(&"--out") {
            a.extend(["--out", out.as_str()]);
        }
        a.into_iter().map(String::from).collect()
    };
    let plain = |a: &[&str]| -> Vec<String> { a.iter().map(|x| x.to_string()).collect() };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            plain(&["optimum", "--policy", "dmpp", "--task", "reach"]),
            "unknown policy",
        ),
        (
            plain(&["optimum", "--policy", "dmp", "--task", "jump"]),
            "unknown task",
        ),
        (
            rollout(&["--theta", &p("short.json")]),
            "theta has length 3, expected 10",
        ),
        (rollout(&["--theta", &p("nan.json")]), "not a number"),
        (rollout(&["--theta", &p("broken.json")]), "not valid JSON"),
        (rollout(&["--theta", &p("missing.json")]), "cannot read"),
        (rollout(&["--sigma", "0"]), "sigma"),
        (rollout(&["--sigma=-1"]), "sigma"),
        (rollout(&["--sigma", "-1"]), "invalid sigma"),
        (rollout(&["--rho", "-2"]), "needs --sigma"),
        (
            rollout(&["--out", &format!("{nowhere}/o.csv")]),
            "cannot write",
        ),
        (plain(&["learn", "--rollouts", "0"]), "at least 1"),
        (plain(&["learn", "--batch", "5"]), "needs at least 11"),
        (plain(&["learn", "--sigma", "nan"]), "sigma"),
        (plain(&["learn", "--estimator", "sgd"]), "unknown method"),
        (
            plain(&["learn", "--estimator", "fd", "--step", "kl"]),
            "fixed learning rate",
        ),
        (
            plain(&["learn", "--config", &p("unknown.toml")]),
            "unknown field `sigmaa`",
        ),
        (
            plain(&["learn", "--config", &p("wrongtype.toml")]),
            "invalid type",
        ),
        (
            plain(&["learn", "--log", &format!("{nowhere}/x.mcap")]),
            "cannot create log",
        ),
        (
            plain(&["learn", "--log", d.to_str().unwrap()]),
            "is a directory",
        ),
        (plain(&["learn", "--rollouts=-3"]), "invalid value"),
        (plain(&["learn", "--tv-segments", "5"]), "only enac-tv"),
        (
            plain(&["learn", "--estimator", "enac-tv", "--tv-segments", "0"]),
            "tv-segments",
        ),
        (plain(&["learn", "--rollouts", "-3"]), "invalid value"),
        (
            plain(&["learn", "--estimator", "reinforce", "--step", "kl"]),
            "fixed learning rate",
        ),
        // Options a method does not take, σ0 ≤ 0, a population beyond the budget.
        (
            plain(&["learn", "--method", "cmaes", "--step-size", "0.1"]),
            "cmaes does not take it",
        ),
        (
            plain(&["learn", "--method", "pibb", "--rho", "0.5"]),
            "pibb does not take it",
        ),
        (
            plain(&["learn", "--method", "enac", "--fd-delta", "0.5"]),
            "enac does not take it",
        ),
        (
            plain(&["learn", "--method", "cmaes", "--sigma", "0"]),
            "sigma",
        ),
        (
            plain(&["learn", "--method", "power", "--sigma=-1"]),
            "sigma",
        ),
        (
            plain(&[
                "learn",
                "--method",
                "cmaes",
                "--batch",
                "2000",
                "--rollouts",
                "1000",
            ]),
            "do not cover one update of 2000",
        ),
        (
            plain(&[
                "learn",
                "--method",
                "pgpe",
                "--step",
                "kl",
                "--step-size",
                "1",
            ]),
            "fixed learning rate",
        ),
        (
            plain(&["learn", "--step-size", "-0.5"]),
            "invalid step-size",
        ),
        (
            plain(&["learn", "--method", "more", "--step", "fixed"]),
            "more does not take it",
        ),
        (
            plain(&["learn", "--method", "more", "--batch", "1"]),
            "population",
        ),
    ];
    for (args, needle) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        fails_with(&args, needle);
    }
    assert_eq!(files_in(d), before, "bad input left files behind");
}
