//! `motorskill estimate` on small batch files (docs/definition.md §3.1).

use std::path::PathBuf;

mod common;

use common::{fails_with, json_out, motorskill};

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Three rollouts, K = 1, S = 1, returns exactly R = 2 T + 5.
const LINEAR: &str = r#"{"rollouts": [
  {"scores": [[-1.0]], "rewards": [3.0]},
  {"scores": [[0.5]], "rewards": [6.0]},
  {"scores": [[2.0]], "rewards": [9.0]}
]}"#;

#[test]
fn enac_json_recovers_the_linear_return() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(&dir, "b.json", LINEAR);
    let v = json_out(&[
        "estimate",
        "--estimator",
        "enac",
        "--input",
        f.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["estimator"], "enac");
    let g = v["gradient"].as_array().unwrap();
    assert_eq!(g.len(), 1);
    assert!((g[0].as_f64().unwrap() - 2.0).abs() < 1e-12);
    assert_eq!(v.as_object().unwrap().len(), 2);
}

/// `--tv-segments S` is the literal enac-tv; fewer need enac-tv.
#[test]
fn enac_tv_time_segments() {
    let dir = tempfile::tempdir().unwrap();
    // Four rollouts, K = 1, S = 3.
    let f = write(
        &dir,
        "tv.json",
        r#"{"rollouts": [
  {"scores": [[1.0], [0.5], [-0.2]], "rewards": [1.0, 2.0, 0.5]},
  {"scores": [[-0.5], [0.3], [0.9]], "rewards": [0.2, 1.5, 2.5]},
  {"scores": [[0.2], [-1.0], [0.4]], "rewards": [0.7, 0.1, 1.0]},
  {"scores": [[0.8], [0.6], [-0.7]], "rewards": [1.2, 2.2, 0.3]}
]}"#,
    );
    let f = f.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["estimate", "--estimator", "enac-tv", "--input", f, "--json"];
        args.extend_from_slice(extra);
        json_out(&args)
    };
    assert_eq!(run(&[]), run(&["--tv-segments", "3"]));
    assert_ne!(run(&[]), run(&["--tv-segments", "1"]));
    fails_with(
        &[
            "estimate",
            "--estimator",
            "enac",
            "--input",
            f,
            "--tv-segments",
            "2",
        ],
        "enac-tv only",
    );
    fails_with(
        &[
            "estimate",
            "--estimator",
            "enac-tv",
            "--input",
            f,
            "--tv-segments",
            "4",
        ],
        "time segments",
    );
}

#[test]
fn every_likelihood_ratio_estimator_runs_and_text_output_is_readable() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(&dir, "b.json", LINEAR);
    for name in ["reinforce", "gpomdp", "enac", "enac-tv"] {
        let v = json_out(&[
            "estimate",
            "--estimator",
            name,
            "--input",
            f.to_str().unwrap(),
            "--json",
        ]);
        assert_eq!(v["estimator"], name);
        assert!(v["gradient"][0].as_f64().unwrap().is_finite());
    }
    let out = motorskill()
        .args([
            "estimate",
            "--estimator",
            "reinforce",
            "--input",
            f.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("estimator: reinforce (3 rollouts)"), "{text}");
    assert!(text.contains("gradient:"), "{text}");
}

#[test]
fn fd_reads_a_perturbation_file() {
    let dir = tempfile::tempdir().unwrap();
    // J = 3 Δθ0 − Δθ1 + 7, central Kiefer–Wolfowitz design.
    let f = write(
        &dir,
        "fd.json",
        r#"{"perturbations": [[0.1, 0], [-0.1, 0], [0, 0.1], [0, -0.1]], "returns": [7.3, 6.7, 6.9, 7.1]}"#,
    );
    let v = json_out(&[
        "estimate",
        "--estimator",
        "fd",
        "--input",
        f.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["estimator"], "fd");
    let g: Vec<f64> = v["gradient"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        (g[0] - 3.0).abs() < 1e-9 && (g[1] + 1.0).abs() < 1e-9,
        "{g:?}"
    );
}

#[test]
fn bad_inputs_are_one_line_errors_with_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str, text: &str| write(&dir, name, text).to_str().unwrap().to_string();
    // (estimator, batch file contents, what the error must say)
    let cases = [
        (
            "reinforce",
            r#"{"rollouts": [{"scores": [[1, 2], [3]], "rewards": [1, 2]}]}"#,
            "rollout 0, step 1",
        ),
        (
            "gpomdp",
            r#"{"rollouts": [{"scores": [[1]], "rewards": [1]}, {"scores": [[1], [2]], "rewards": [1, 2]}]}"#,
            "rollout 1 has 2 rewards",
        ),
        (
            "enac",
            r#"{"rollouts": [{"scores": [[NaN]], "rewards": [1]}]}"#,
            "docs/definition.md §3.1",
        ),
        (
            "enac",
            r#"{"rollouts": [{"scores": [[1e999]], "rewards": [1]}]}"#,
            "docs/definition.md §3.1",
        ),
        (
            "enac",
            r#"{"rollouts": [{"scores": [[1]], "rewards": [1], "reward": [2]}]}"#,
            "unknown field `reward`",
        ),
        (
            "enac",
            r#"{"rollouts": [{"scores": [[1]]}]}"#,
            "missing field `rewards`",
        ),
        ("enac", r#"{"data": []}"#, "expected key `rollouts`"),
        ("enac", "rollouts: 3", "docs/definition.md §3.1"),
        // Wrong file kind for the estimator.
        (
            "enac",
            r#"{"perturbations": [[0.1], [0.2]], "returns": [1, 2]}"#,
            "rollouts file",
        ),
    ];
    for (i, (estimator, text, needle)) in cases.iter().enumerate() {
        let file = p(&format!("case{i}.json"), text);
        fails_with(
            &["estimate", "--estimator", estimator, "--input", &file],
            needle,
        );
    }
    // Two rollouts, two parameters: eNAC needs three without regularisation.
    let few = p(
        "few.json",
        r#"{"rollouts": [{"scores": [[1, 0]], "rewards": [1]}, {"scores": [[0, 1]], "rewards": [2]}]}"#,
    );
    fails_with(
        &["estimate", "--estimator", "enac", "--input", &few],
        "needs at least 3 rollouts",
    );
    let v = json_out(&[
        "estimate",
        "--estimator",
        "enac",
        "--input",
        &few,
        "--tikhonov",
        "0.1",
        "--json",
    ]);
    assert!(v["gradient"][0].as_f64().unwrap().is_finite());
    fails_with(
        &["estimate", "--estimator", "fd", "--input", &few],
        "perturbations file",
    );
    let missing_file = dir.path().join("nope.json");
    fails_with(
        &[
            "estimate",
            "--estimator",
            "enac",
            "--input",
            missing_file.to_str().unwrap(),
        ],
        "cannot read batch file",
    );
}

#[test]
fn unknown_estimator_is_a_usage_error() {
    let out = motorskill()
        .args(["estimate", "--estimator", "natural", "--input", "x.json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown estimator `natural`"));
}
