//! `motorskill plot` on logs written by `compare` and on hand-written logs.

mod common;

use common::{fails_with, files_in, succeeds};
use motorskill_log::{IterationRecord, RunLog, TrajectoryRecord};

#[test]
fn plot_reproduces_the_compare_figures() {
    let dir = tempfile::tempdir().unwrap();
    let cmp = dir.path().join("cmp");
    succeeds([
        "compare",
        "--seeds",
        "2",
        "--rollouts",
        "200",
        "--tune-seeds",
        "0",
        "--tasks",
        "via",
        "--estimators",
        "fd,enac",
        "--out",
        cmp.to_str().unwrap(),
    ]);
    let replot = dir.path().join("replot");
    let log = cmp.join("compare.mcap");
    succeeds([
        "plot",
        log.to_str().unwrap(),
        "--out",
        replot.to_str().unwrap(),
    ]);
    let names = files_in(&replot);
    assert_eq!(
        names,
        [
            "fig3_via_dmp.png",
            "fig3_via_dmp.svg",
            "fig3_via_spline.png",
            "fig3_via_spline.svg",
            "fig4_learning_curves.png",
            "fig4_learning_curves.svg",
        ]
    );
    // Drawn from the same log, the SVGs are the same files.
    for n in names.iter().filter(|n| n.ends_with(".svg")) {
        assert_eq!(
            std::fs::read(cmp.join(n)).unwrap(),
            std::fs::read(replot.join(n)).unwrap(),
            "{n}"
        );
    }
    let fig3 = std::fs::read_to_string(replot.join("fig3_via_dmp.svg")).unwrap();
    for label in [
        "initial θ0",
        "analytic optimum",
        "exact θ*",
        "best learned (enac",
        "finite differences",
    ] {
        assert!(fig3.contains(label), "fig3 lacks {label}");
    }
}

#[test]
fn plot_draws_a_learn_log() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("learn.mcap");
    let config = serde_json::json!({"policy": "dmp", "task": "reach", "estimator": "enac"});
    let mut log = RunLog::create(&path, &config, "test").unwrap();
    for m in 0..10u64 {
        log.log_iteration(&IterationRecord {
            iteration: m,
            rollouts: 20 * m,
            steps: 0,
            noise_free_return: -1.0,
            gap: 0.5f64.powi(m as i32),
            gradient_norm: 1.0,
            step_size: 1.0,
            theta: vec![0.0; 10],
            extras: Default::default(),
        })
        .unwrap();
    }
    let t: Vec<f64> = (0..201).map(|k| k as f64 * 0.01).collect();
    log.log_trajectory(&TrajectoryRecord {
        q: t.iter().map(|t| t.min(1.0)).collect(),
        qd: vec![0.0; 201],
        qdd: vec![0.0; 201],
        t,
    })
    .unwrap();
    log.finish().unwrap();
    let out = dir.path().join("figs");
    succeeds([
        "plot",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        files_in(&out),
        [
            "learn_curve.png",
            "learn_curve.svg",
            "learn_movement.png",
            "learn_movement.svg"
        ]
    );
    let svg = std::fs::read_to_string(out.join("learn_movement.svg")).unwrap();
    assert!(svg.contains("analytic optimum") && svg.contains("learned (enac)"));
}

#[test]
fn missing_or_malformed_logs_fail_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.mcap");
    fails_with(&["plot", missing.to_str().unwrap()], "missing.mcap");
    let bad = dir.path().join("bad.mcap");
    std::fs::write(&bad, b"this is not an mcap file").unwrap();
    fails_with(
        &[
            "plot",
            bad.to_str().unwrap(),
            "--out",
            dir.path().to_str().unwrap(),
        ],
        "bad.mcap",
    );
    let empty = dir.path().join("empty.mcap");
    RunLog::create(&empty, &serde_json::json!({}), "t")
        .unwrap()
        .finish()
        .unwrap();
    fails_with(
        &[
            "plot",
            empty.to_str().unwrap(),
            "--out",
            dir.path().to_str().unwrap(),
        ],
        "no learning run",
    );
}
