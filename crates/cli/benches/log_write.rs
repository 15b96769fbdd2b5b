//! The cost of the MCAP log (`--log`) against the learning it records.
//!
//! Run: `cargo bench -p motorskill-cli --bench log_write` (the `learn/…`
//! runs with `LOG_WRITE_ROLLOUTS=100000` for the 10⁵-rollout run).
//!
//! * `learn/plain` and `learn/logged`: one `motorskill learn` run with the
//!   defaults (DMP reach, eNAC, M = 15, 1000 rollouts, 66 updates plus the
//!   start; `LOG_WRITE_ROLLOUTS` sets another budget), without and with a [`LogObserver`] writing to a log in a
//!   temporary directory (creation, every iteration and rollout record, the
//!   final movement and the finish with its fsync included). Their
//!   difference over `learn/plain` is the share of a run's time that the log
//!   costs.
//! * `write/iteration`: writing one iteration record and one rollout record
//!   (what the observer does per update) to an open log, the per-iteration
//!   cost alone.
//! * `write/run_log`: the whole log of a default run (67 updates, the final
//!   movement, creation and finish) without the learning.
//! * `write/create_finish`: creating and finishing an empty log, the fixed
//!   cost of a log (temporary file, header and metadata; summary, fsync and
//!   rename).

use std::collections::BTreeMap;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use motorskill_cli::settings::LearnSettings;
use motorskill_estimators::learn::{Observer, Task, learn};
use motorskill_log::{IterationRecord, LogObserver, RunLog, TrajectoryRecord};
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};

/// Rollouts of one run: the default budget of `learn`, or the environment
/// variable `LOG_WRITE_ROLLOUTS` (e.g. 100000 for the long run).
fn rollouts() -> usize {
    std::env::var("LOG_WRITE_ROLLOUTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000)
}

fn settings() -> LearnSettings {
    LearnSettings {
        rollouts: Some(rollouts()),
        seed: Some(0),
        ..LearnSettings::default()
    }
    .resolve()
    .expect("default settings")
}

/// One learning run; with `log`, logged as `motorskill learn --log` does.
fn run(task: &BenchmarkTask, settings: &LearnSettings, log: Option<&std::path::Path>) -> f64 {
    let config = settings.learn_config().expect("config");
    let mut method = settings.method(Some(task.num_steps())).expect("method");
    let mut log = log.map(|p| {
        RunLog::create(p, &serde_json::json!({ "command": "bench" }), "bench").expect("log")
    });
    let result = {
        let mut obs = log.as_mut().map(|l| LogObserver::new(l, ""));
        let mut observers: Vec<&mut dyn Observer> = Vec::new();
        if let Some(o) = obs.as_mut() {
            observers.push(o);
        }
        learn(task, method.as_mut(), &config, &mut observers).expect("learn")
    };
    if let Some(mut l) = log {
        let m = task.benchmark().movement(&result.theta).expect("movement");
        l.log_trajectory(&TrajectoryRecord::from_movement(&m))
            .expect("trajectory");
        l.finish().expect("finish");
    }
    result.final_return
}

fn bench(c: &mut Criterion) {
    let task = BenchmarkTask::new(Benchmark::new(PolicyKind::Dmp, TaskKind::Reach).unwrap())
        .expect("task");
    let settings = settings();
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = dir.path().join("bench.mcap");

    let mut g = c.benchmark_group("learn");
    g.sample_size(10);
    g.bench_function("plain", |b| {
        b.iter(|| black_box(run(&task, &settings, None)))
    });
    g.bench_function("logged", |b| {
        b.iter(|| black_box(run(&task, &settings, Some(&path))))
    });
    g.finish();

    // One update's records: 10 parameters, 15 rollout returns.
    let record = IterationRecord {
        iteration: 0,
        rollouts: 15,
        steps: 15 * 201,
        noise_free_return: -123.456_789,
        gap: 0.123_456_789,
        gradient_norm: 12.345_678,
        step_size: 0.1,
        theta: (0..10).map(|k| 1.0 / (k as f64 + 3.0)).collect(),
        extras: BTreeMap::new(),
    };
    let returns: Vec<f64> = (0..15).map(|k| -100.0 - k as f64 / 7.0).collect();
    let mut log = RunLog::create(
        dir.path().join("write.mcap"),
        &serde_json::json!({}),
        "bench",
    )
    .expect("log");
    let mut iteration = 0u64;
    c.bench_function("write/iteration", |b| {
        b.iter(|| {
            let rec = IterationRecord {
                iteration,
                ..record.clone()
            };
            log.log_iteration(&rec).expect("write");
            log.log_rollout_returns(iteration, &returns).expect("write");
            iteration += 1;
        })
    });
    log.finish().expect("finish");

    // The whole log of a default run without the learning: 67 updates, the
    // final movement, creation and finish.
    let whole = dir.path().join("whole.mcap");
    let m = task.benchmark().movement(&record.theta).expect("movement");
    let movement = TrajectoryRecord::from_movement(&m);
    c.bench_function("write/run_log", |b| {
        b.iter(|| {
            let mut log = RunLog::create(&whole, &serde_json::json!({}), "bench").expect("log");
            for i in 0..67 {
                let rec = IterationRecord {
                    iteration: i,
                    ..record.clone()
                };
                log.log_iteration(&rec).expect("write");
                log.log_rollout_returns(i, &returns).expect("write");
            }
            log.log_trajectory(&movement).expect("write");
            log.finish().expect("finish")
        })
    });

    // The fixed cost of a log: creation (temporary file, header, metadata)
    // and finish (summary, fsync, rename), with no messages.
    let empty = dir.path().join("empty.mcap");
    c.bench_function("write/create_finish", |b| {
        b.iter(|| {
            RunLog::create(&empty, &serde_json::json!({}), "bench")
                .expect("log")
                .finish()
                .expect("finish")
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
