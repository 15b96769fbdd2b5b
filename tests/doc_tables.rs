//! The README.md and BENCHMARKS.md tables against live output: `optimum`'s
//! values and noise-free conditioning, `accuracy`'s estimate errors.

mod common;

use common::{doc_table_row, json_out};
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

/// The values README.md states are what `optimum` prints, to 1e-9 relative, on
/// any machine that runs the tests.
#[test]
fn optimum_values_match_readme() {
    for (p, t) in [
        ("dmp", "reach"),
        ("dmp", "via"),
        ("spline", "reach"),
        ("spline", "via"),
    ] {
        let nums: Vec<f64> = doc_table_row(
            "README.md",
            "| policy | task | J(θ0)",
            &format!("| {p} | {t} | "),
        )
        .iter()
        .skip(2)
        .map(|x| x.parse().unwrap())
        .collect();
        let (j0, js) = (nums[0], nums[1]);
        let v = json_out(&["optimum", "--policy", p, "--task", t, "--json"]);
        let (a, b) = (v["j0"].as_f64().unwrap(), v["j_star"].as_f64().unwrap());
        assert!(
            ((a - j0) / j0).abs() < 1e-9,
            "{p} {t}: J(θ0) {a} vs README {j0}"
        );
        assert!(
            ((b - js) / js).abs() < 1e-9,
            "{p} {t}: J(θ*) {b} vs README {js}"
        );
        assert!(b > a, "{p} {t}: the optimum must beat θ0");
        assert_eq!(v["theta_star"].as_array().unwrap().len(), 10);
        // Two runs agree bit for bit.
        let again = json_out(&["optimum", "--policy", p, "--task", t, "--json"]);
        assert_eq!(v, again);
    }
}

/// BENCHMARKS.md's noise-free table (§1) is what `optimum --json` computes:
/// condition numbers to the printed 3 digits, update counts exactly; and on
/// DMP reach the natural metric wins clearly only below gap 1e-2.
#[test]
fn noise_free_table_matches_benchmarks() {
    for (p, t) in [
        ("dmp", "reach"),
        ("dmp", "via"),
        ("spline", "reach"),
        ("spline", "via"),
    ] {
        let cells = doc_table_row(
            "BENCHMARKS.md",
            "| benchmark | κ(A)",
            &format!("| {p} / {t} | "),
        );
        let v = json_out(&["optimum", "--policy", p, "--task", t, "--json"]);
        let c = &v["conditioning"];
        assert_eq!(c["thresholds"], serde_json::json!([1e-2, 1e-3]));
        for (i, m) in ["vanilla", "natural"].iter().enumerate() {
            let kappa = c[m]["condition"].as_f64().unwrap();
            assert_eq!(
                cells[1 + i],
                format!("{kappa:.2e}"),
                "{p} {t} {m} condition"
            );
            let n: Vec<u64> = c[m]["updates_to_gap"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_u64().unwrap())
                .collect();
            assert_eq!(
                cells[3 + i],
                format!("{} / {}", n[0], n[1]),
                "{p} {t} {m} updates"
            );
            let share: f64 = c[m]["gap_share"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .sum();
            assert!(
                (share - 1.0).abs() < 1e-9,
                "{p} {t} {m}: shares sum to {share}"
            );
        }
    }
    let v = json_out(&["optimum", "--policy", "dmp", "--task", "reach", "--json"]);
    let n = |m: &str, i: usize| v["conditioning"][m]["updates_to_gap"][i].as_u64().unwrap();
    assert!(n("natural", 0) >= n("vanilla", 0));
    assert!(10 * n("natural", 1) < n("vanilla", 1));
}

/// BENCHMARKS.md §1's table of estimate errors is what the command prints
/// at its defaults (to the printed digits), and errors fall with M.
#[test]
fn errors_match_benchmarks_and_fall_with_the_batch_size() {
    for (p, t) in [
        ("dmp", "reach"),
        ("dmp", "via"),
        ("spline", "reach"),
        ("spline", "via"),
    ] {
        let v = json_out(&[
            "accuracy", "--policy", p, "--task", t, "--batch", "15,1500", "--json",
        ]);
        assert_eq!(v["rows"].as_array().unwrap().len(), 8);
        let cells = doc_table_row(
            "BENCHMARKS.md",
            "| benchmark | REINFORCE, M = 15",
            &format!("| {p} / {t} | "),
        );
        let printed = |x: f64, cell: &str| {
            let digits = cell.split('.').nth(1).map_or(0, str::len);
            format!("{x:.digits$}")
        };
        for (i, (est, m)) in [
            ("reinforce", 15),
            ("enac", 15),
            ("reinforce", 1500),
            ("enac", 1500),
        ]
        .iter()
        .enumerate()
        {
            let e = error_of(&v, est, *m);
            assert_eq!(
                printed(e, &cells[1 + i]),
                cells[1 + i],
                "{p} {t} {est} M = {m}"
            );
        }
        for est in ["reinforce", "gpomdp", "enac", "enac-tv"] {
            assert!(
                error_of(&v, est, 1500) < error_of(&v, est, 15),
                "{p} {t} {est}: error does not fall with M"
            );
        }
    }
}
