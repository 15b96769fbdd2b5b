//! Tests of the run log: writing, reading back, runs, non-finite values and
//! the robustness guarantees of [`RunLog`].

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::{Value, json};

use super::channels::NS_PER_S;
use super::*;

fn sample_iteration(m: u64) -> IterationRecord {
    IterationRecord {
        iteration: m,
        rollouts: 10 * m,
        steps: 2010 * m,
        noise_free_return: -100.0 / (m as f64 + 1.0),
        gap: 1.0 / (m as f64 + 1.0),
        gradient_norm: 3.5,
        step_size: 0.1,
        theta: vec![0.5 * m as f64, -1.0],
        extras: BTreeMap::new(),
    }
}

fn sample_trajectory(n: usize) -> TrajectoryRecord {
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
    TrajectoryRecord {
        q: t.iter().map(|t| t * t).collect(),
        qd: t.iter().map(|t| 2.0 * t).collect(),
        qdd: vec![2.0; n],
        t,
    }
}

fn config() -> Value {
    json!({ "estimator": "enac", "seed": 7, "rollouts": 10 })
}

fn write_sample(path: &Path) {
    let mut log = RunLog::create(path, &config(), "0.1.0-test").unwrap();
    for m in 0..5 {
        log.log_iteration(&sample_iteration(m)).unwrap();
        log.log_rollout_returns(m, &[1.0, 2.0, m as f64]).unwrap();
    }
    log.log_trajectory(&sample_trajectory(7)).unwrap();
    assert_eq!(log.path(), path);
    log.finish().unwrap();
}

#[test]
fn log_is_valid_mcap_with_json_schemas_and_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    write_sample(&path);
    let bytes = std::fs::read(&path).unwrap();

    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    assert_eq!(summary.channels.len(), 3);
    for channel in summary.channels.values() {
        let schema = channel.schema.as_ref().expect("schema");
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(channel.message_encoding, "json");
        let parsed: Value = serde_json::from_slice(&schema.data).unwrap();
        assert_eq!(parsed["title"], Value::String(schema.name.clone()));
    }
    let stats = summary.stats.expect("statistics");
    assert_eq!(stats.message_count, 5 + 5 + 7);
    assert_eq!(stats.metadata_count, 1);
    let mut counts = BTreeMap::new();
    for (id, count) in &stats.channel_message_counts {
        counts.insert(summary.channels[id].topic.clone(), *count);
    }
    assert_eq!(counts["/learning/iteration"], 5);
    assert_eq!(counts["/learning/rollout"], 5);
    assert_eq!(counts["/trajectory"], 7);
    assert_eq!(summary.metadata_indexes.len(), 1);
    let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(meta.name, "config");
    assert_eq!(meta.metadata["version"], "0.1.0-test");
    let cfg: Value = serde_json::from_str(&meta.metadata["config"]).unwrap();
    assert_eq!(cfg, config());

    // Simulated clocks: iterations at m seconds, the trajectory at t after them.
    let mut iteration_times = Vec::new();
    let mut trajectory_times = Vec::new();
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        match msg.channel.topic.as_str() {
            "/learning/iteration" => iteration_times.push(msg.log_time),
            "/trajectory" => trajectory_times.push(msg.log_time),
            _ => {}
        }
    }
    assert_eq!(
        iteration_times,
        (0..5).map(|m| m * NS_PER_S).collect::<Vec<_>>()
    );
    // The movement clock starts 2 s after the last iteration (4 s).
    assert_eq!(trajectory_times[3], 6 * NS_PER_S + 30_000_000);

    // No temporary file left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("run.mcap")]);
}

#[test]
fn read_log_returns_typed_records() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    write_sample(&path);
    let contents = read_log(&path).unwrap();
    assert_eq!(contents.config, config());
    assert_eq!(contents.version, "0.1.0-test");
    let run = contents.main_run().unwrap();
    assert_eq!(
        run.iterations,
        (0..5).map(sample_iteration).collect::<Vec<_>>()
    );
    assert_eq!(run.rollouts.len(), 5);
    assert_eq!(run.rollouts[4].returns, vec![1.0, 2.0, 4.0]);
    assert_eq!(run.trajectory.as_ref(), Some(&sample_trajectory(7)));
    assert_eq!(contents.message_counts["/trajectory"], 7);
}

#[test]
fn runs_are_separated_by_topic_prefix() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("multi.mcap");
    let mut log = RunLog::create(&path, &config(), "v").unwrap();
    log.log_iteration_in("spline/reach/fd", &sample_iteration(0))
        .unwrap();
    log.log_iteration_in("spline/reach/enac", &sample_iteration(0))
        .unwrap();
    log.log_iteration_in("spline/reach/enac", &sample_iteration(1))
        .unwrap();
    log.log_joint_state(&JointStateRecord {
        t: 0.0,
        positions: vec![0.0, 0.0],
    })
    .unwrap();
    log.log_joint_state_in(
        "tball",
        &JointStateRecord {
            t: 0.5,
            positions: vec![0.1, 0.2],
        },
    )
    .unwrap();
    log.finish().unwrap();
    let contents = read_log(&path).unwrap();
    assert_eq!(contents.runs.len(), 4);
    assert_eq!(contents.run("").unwrap().joint_states.len(), 1);
    assert_eq!(contents.run("spline/reach/fd").unwrap().iterations.len(), 1);
    assert_eq!(
        contents.run("/spline/reach/enac").unwrap().iterations.len(),
        2
    );
    assert_eq!(
        contents.run("tball").unwrap().joint_states[0].positions,
        vec![0.1, 0.2]
    );
    assert!(contents.main_run().unwrap().iterations.is_empty());
    assert_eq!(
        contents.message_counts["/spline/reach/enac/learning/iteration"],
        2
    );
}

#[test]
fn non_finite_values_round_trip_as_nan() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.mcap");
    let mut log = RunLog::create(&path, &config(), "v").unwrap();
    let mut rec = sample_iteration(2);
    rec.gap = f64::NAN;
    rec.theta = vec![f64::INFINITY, 1.0];
    rec.extras.insert("distance".into(), 4.5);
    log.log_iteration(&rec).unwrap();
    log.finish().unwrap();
    let contents = read_log(&path).unwrap();
    let back = &contents.main_run().unwrap().iterations[0];
    assert!(back.gap.is_nan());
    // An array with a non-finite entry is left out as a whole: read back empty.
    assert!(back.theta.is_empty());
    assert_eq!(back.extras["distance"], 4.5);
    // In the message the non-finite numbers are left out, not `null`.
    let bytes = std::fs::read(&path).unwrap();
    let msg = mcap::MessageStream::new(&bytes)
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    let v: Value = serde_json::from_slice(&msg.data).unwrap();
    assert!(v.get("gap").is_none() && v.get("theta").is_none(), "{v}");
    assert_eq!(v["extras"]["distance"], 4.5);
    assert!(!String::from_utf8_lossy(&msg.data).contains("null"));
}

#[test]
fn logs_with_null_numbers_still_read_as_nan() {
    // Older logs wrote non-finite numbers as `null`.
    let old = r#"{"iteration":1,"rollouts":2,"steps":3,"noise_free_return":null,"gap":null,
        "gradient_norm":1.0,"step_size":null,"theta":[null,1.0],"extras":{"distance":null}}"#;
    let rec: IterationRecord = serde_json::from_str(old).unwrap();
    assert!(rec.noise_free_return.is_nan() && rec.gap.is_nan() && rec.step_size.is_nan());
    assert!(rec.theta[0].is_nan());
    assert_eq!(rec.theta[1], 1.0);
    assert!(rec.extras["distance"].is_nan());
    // And absent fields read as NaN (or empty).
    let new: IterationRecord =
        serde_json::from_str(r#"{"iteration":1,"rollouts":2,"steps":3}"#).unwrap();
    assert!(new.noise_free_return.is_nan() && new.gap.is_nan());
    assert!(new.theta.is_empty() && new.extras.is_empty());
}

#[test]
fn metadata_describes_the_run_and_its_results() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("meta.mcap");
    let mut log = RunLog::create(&path, &config(), "9.9.9").unwrap();
    log.set_results(&serde_json::json!({ "final_gap": 0.5 }));
    log.finish().unwrap();
    let contents = read_log(&path).unwrap();
    assert_eq!(contents.config, config());
    assert_eq!(contents.version, "9.9.9");
    assert_eq!(contents.results["final_gap"], 0.5);
    let meta = &contents.metadata["config"];
    assert_eq!(meta["revision"], crate::channels::PROGRAM_REVISION);
    let args: Vec<String> = serde_json::from_str(&meta["command_line"]).unwrap();
    assert!(!args.is_empty());
    assert!(meta["start_time"].ends_with('Z') && meta["start_time"].len() == 20);
    assert!(meta["threads"].parse::<usize>().unwrap() >= 1);
    assert!(contents.metadata["results"]["end_time"].ends_with('Z'));

    // Without results: no record, `Value::Null`.
    let plain = dir.path().join("plain.mcap");
    RunLog::create(&plain, &config(), "v")
        .unwrap()
        .finish()
        .unwrap();
    let contents = read_log(&plain).unwrap();
    assert_eq!(contents.results, Value::Null);
    assert!(!contents.metadata.contains_key("results"));
}

#[test]
fn dropped_log_is_finished_and_readable() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dropped.mcap");
    {
        let mut log = RunLog::create(&path, &config(), "v").unwrap();
        for m in 0..3 {
            log.log_iteration(&sample_iteration(m)).unwrap();
        }
        assert!(!path.exists(), "final file appears only when finished");
    }
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    assert_eq!(summary.stats.unwrap().message_count, 3);
    // Chunk CRCs are valid too.
    let strict = mcap::read::Options::ValidateChunkCrcs.into();
    let stream = mcap::MessageStream::new_with_options(&bytes, strict).unwrap();
    assert_eq!(stream.collect::<Result<Vec<_>, _>>().unwrap().len(), 3);
    let contents = read_log(&path).unwrap();
    assert_eq!(contents.main_run().unwrap().iterations.len(), 3);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn log_survives_a_panic_in_the_learning_loop() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("panic.mcap");
    let p = path.clone();
    let result = std::panic::catch_unwind(move || {
        let mut log = RunLog::create(&p, &config(), "v").unwrap();
        log.log_iteration(&sample_iteration(0)).unwrap();
        panic!("learning failed");
    });
    assert!(result.is_err());
    let contents = read_log(&path).unwrap();
    assert_eq!(contents.main_run().unwrap().iterations.len(), 1);
}

#[test]
fn unwritable_path_fails_at_creation_without_files() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no/such/dir/run.mcap");
    let err = RunLog::create(&missing, &config(), "v").unwrap_err();
    assert!(matches!(err, LogError::Create { .. }), "{err}");
    assert!(err.to_string().contains("run.mcap"), "{err}");

    let err = RunLog::create(dir.path(), &config(), "v").unwrap_err();
    assert!(matches!(err, LogError::Create { .. }), "{err}");

    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let ro = dir.path().join("ro");
        std::fs::create_dir(&ro).unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
        // Root ignores directory permissions; only check when they apply.
        let probe = ro.join("probe");
        if std::fs::write(&probe, b"x").is_err() {
            let err = RunLog::create(ro.join("run.mcap"), &config(), "v").unwrap_err();
            assert!(matches!(err, LogError::Create { .. }), "{err}");
            assert_eq!(std::fs::read_dir(&ro).unwrap().count(), 0);
        } else {
            std::fs::remove_file(&probe).unwrap();
        }
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    // Nothing was created anywhere in the test directory.
    let entries: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n != "ro")
        .collect();
    assert!(entries.is_empty(), "{entries:?}");
}

#[test]
fn writes_after_finish_and_foreign_channels_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.mcap");
    let mut log = RunLog::create(&path, &config(), "v").unwrap();
    let err = log.write(ChannelId(999), 0, &1.0).unwrap_err();
    assert!(matches!(err, LogError::UnknownChannel { id: 999 }));
    let ch = log
        .add_channel("/custom", "custom.Number", r#"{"type":"number"}"#)
        .unwrap();
    log.write_at(ch, 1.5, &2.0).unwrap();
    log.finish_in_place().unwrap();
    let err = log.write(ch, 0, &1.0).unwrap_err();
    assert!(matches!(err, LogError::Finished { .. }));
    assert!(matches!(
        log.finish_in_place(),
        Err(LogError::Finished { .. })
    ));
    drop(log);
    let contents = read_log(&path).unwrap();
    assert_eq!(contents.message_counts["/custom"], 1);
    assert!(contents.runs.is_empty());
}

#[test]
fn seconds_to_ns_clamps() {
    assert_eq!(seconds_to_ns(1.25), 1_250_000_000);
    assert_eq!(seconds_to_ns(-3.0), 0);
    assert_eq!(seconds_to_ns(f64::NAN), 0);
    assert_eq!(seconds_to_ns(f64::INFINITY), u64::MAX);
}
