//! `motorskill accuracy`: each estimator's error against the exact gradient.

mod common;

use common::{fails_with, json_out};
use serde_json::Value;

/// Relative error of `estimator` at batch size `m` in an `accuracy --json`
/// summary.
fn error_of(v: &Value, estimator: &str, m: u64) -> f64 {
    v["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["estimator"] == estimator && r["batch"] == m)
        .unwrap_or_else(|| panic!("no row for {estimator} at M = {m}"))["relative_error"]
        .as_f64()
        .unwrap()
}

/// `--tv-segments S` (one segment per step) is the literal Table 6 row, bit
/// for bit; fewer segments give their own row.
#[test]
fn time_segments_add_a_row_and_s_segments_are_the_literal_table() {
    let run = |segments: &str| {
        json_out(&[
            "accuracy",
            "--batch",
            "15",
            "--seeds",
            "3",
            "--tv-segments",
            segments,
            "--json",
        ])
    };
    let v = run("201");
    assert_eq!(error_of(&v, "enac-tv/201", 15), error_of(&v, "enac-tv", 15));
    let v = run("20");
    assert!(error_of(&v, "enac-tv/20", 15).is_finite());
    assert_eq!(v["rows"].as_array().unwrap().len(), 5);
}

#[test]
fn same_result_for_any_thread_count() {
    let run = |threads: &str| {
        json_out(&[
            "accuracy",
            "--batch",
            "15,40",
            "--seeds",
            "6",
            "--threads",
            threads,
            "--json",
        ])
    };
    assert_eq!(run("1"), run("2"));
}

#[test]
fn bad_input_is_one_line_exit_2() {
    fails_with(&["accuracy", "--batch", "5"], "enac needs at least 11");
    fails_with(&["accuracy", "--seeds", "0"], "at least 1");
    fails_with(&["accuracy", "--sigma", "nan"], "sigma");
    fails_with(&["accuracy", "--sigma=-1"], "sigma");
    fails_with(&["accuracy", "--batch=-3"], "invalid value");
    fails_with(&["accuracy", "--policy", "arm"], "unknown policy");
    fails_with(&["accuracy", "--tv-segments", "0"], "time segments");
    fails_with(&["accuracy", "--tv-segments", "202"], "1..=S");
}
