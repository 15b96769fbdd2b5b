//! Inputs: counts, sizes and floats from options and files, checked before
//! anything is allocated; URDFs; usage errors.

#![allow(unused_imports)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Std, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::{self, files_in, motorskill};
use crate::support::*;

// ---- rows 3 and 4: counts and input sizes, checked before allocation -----

const HUGE_COUNTS: &[(&[&str], &str)] = &[
    (
        &["learn", "--rollouts", "1000000000", "--batch", "1000000000"],
        "batch",
    ),
    (
        &[
            "learn",
            "--rollouts",
            "18446744073709551615",
            "--batch",
            "18446744073709551615",
        ],
        "batch",
    ),
    (&["learn", "--rollouts", "1000000000000"], "rollouts"),
    (
        &["learn", "--batch", "100000", "--rollouts", "100000"],
        "MB",
    ),
    (&["learn", "--threads", "1000000"], "threads"),
    (
        &["accuracy", "--seeds", "1", "--batch", "1000000000000"],
        "batch",
    ),
    (
        &[
            "accuracy",
            "--seeds",
            "1",
            "--batch",
            "1000000000",
            "--threads",
            "1",
        ],
        "batch",
    ),
    (&["accuracy", "--seeds", "1000000000"], "seeds"),
    (&["accuracy", "--threads", "100000"], "threads"),
    (
        &[
            "tball",
            "--rollouts",
            "1000000000000",
            "--batch",
            "1000000000000",
        ],
        "rollouts",
    ),
    (
        &["tball", "--batch", "100000", "--rollouts", "100000"],
        "MB",
    ),
    (&["tball", "--seeds", "1000000000"], "seeds"),
    (
        &["tball", "--rollouts", "1000000", "--seeds", "10000"],
        "updates",
    ),
    (&["tball", "--threads", "100000"], "threads"),
    (
        &["tball", "--seed", "18446744073709551615", "--seeds", "2"],
        "seed",
    ),
    (
        &["compare", "--out", COMPARE_OUT, "--seeds", "1000000000"],
        "seeds",
    ),
    (
        &[
            "compare",
            "--out",
            COMPARE_OUT,
            "--tune-seeds",
            "1000000000",
        ],
        "tune-seeds",
    ),
    (
        &[
            "compare",
            "--out",
            COMPARE_OUT,
            "--rollouts",
            "1000000000000",
        ],
        "rollouts",
    ),
    (
        &[
            "compare",
            "--out",
            COMPARE_OUT,
            "--tune-rollouts",
            "1000000",
        ],
        "MB",
    ),
    (
        &[
            "compare",
            "--out",
            COMPARE_OUT,
            "--rollouts",
            "100000",
            "--batch",
            "100000",
        ],
        "MB",
    ),
    (
        &["compare", "--out", COMPARE_OUT, "--batch", "1000000000"],
        "batch",
    ),
    (
        &["compare", "--out", COMPARE_OUT, "--threads", "100000"],
        "threads",
    ),
];

/// The `--out` of the refused comparisons above: never created.
const COMPARE_OUT: &str = "/nonexistent-compare-dir";

#[test]
fn rows3_4_counts_are_refused_in_one_line() {
    for (args, needle) in HUGE_COUNTS {
        let start = Instant::now();
        error_line(args, needle);
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "{args:?} was not refused at once"
        );
    }
    assert!(!Path::new(COMPARE_OUT).exists());
}

/// Runs `motorskill ARGS` with 4 GB of address space.
fn limited(args: &[&str]) -> Output {
    let script = "ulimit -v 4000000; exec \"$0\" \"$@\"";
    Std::new("sh")
        .arg("-c")
        .arg(script)
        .arg(bin())
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn rows3_4_hold_under_ulimit_v() {
    for (args, needle) in HUGE_COUNTS {
        let out = limited(args);
        let err = one_line(&out, 2, &format!("ulimit -v: {args:?}"));
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    for args in [
        &["learn", "--config", "/dev/zero"][..],
        &["estimate", "--estimator", "enac", "--input", "/dev/zero"][..],
        &[
            "rollout",
            "--policy",
            "dmp",
            "--task",
            "reach",
            "--theta",
            "/dev/zero",
            "--out",
            "/dev/null",
        ][..],
        &["plot", "/dev/zero", "--out", "/nonexistent-plot-dir"][..],
    ] {
        let out = limited(args);
        let err = one_line(&out, 2, &format!("ulimit -v: {args:?}"));
        assert!(err.contains("too large"), "{args:?}: {err}");
    }
    assert!(!Path::new("/nonexistent-plot-dir").exists());
}

#[test]
fn row4_input_files_have_size_limits() {
    error_line(&["learn", "--config", "/dev/zero"], "too large");
    error_line(
        &["estimate", "--estimator", "enac", "--input", "/dev/zero"],
        "too large",
    );
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.toml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(2 << 20).unwrap();
    error_line(&["learn", "--config", big.to_str().unwrap()], "too large");
}

// ---- row 5: a URDF nested 50 000 deep ------------------------------------

#[test]
fn row5_deep_urdf_is_refused_by_the_pre_scan() {
    let deep = format!(
        "<robot>{}{}</robot>",
        "<a>".repeat(50_000),
        "</a>".repeat(50_000)
    );
    let start = Instant::now();
    let err = motorskill_cli::urdf_guard::check_urdf_text(&deep, "deep.urdf").unwrap_err();
    assert!(err.to_string().contains("nested deeper"), "{err}");
    assert!(start.elapsed() < Duration::from_secs(1));
}

#[test]
fn row5_tball_refuses_a_deep_urdf() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("deep.urdf");
    std::fs::write(
        &p,
        format!(
            "<robot>{}{}</robot>",
            "<a>".repeat(50_000),
            "</a>".repeat(50_000)
        ),
    )
    .unwrap();
    error_line(
        &["tball", "--urdf", p.to_str().unwrap(), "--rollouts", "15"],
        "nested deeper",
    );
}

// ---- row 9: silent inf/NaN ----------------------------------------------

#[test]
fn row9_non_finite_rollouts_are_errors_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("r.csv");
    let c = csv.to_str().unwrap();
    for sigma in ["1e308", "1e200", "1e7"] {
        error_line(
            &[
                "rollout", "--policy", "dmp", "--task", "via", "--sigma", sigma, "--out", c,
            ],
            "sigma",
        );
    }
    let theta = dir.path().join("theta.json");
    std::fs::write(&theta, format!("[{}]", ["1e308"; 10].join(","))).unwrap();
    error_line(
        &[
            "rollout",
            "--policy",
            "dmp",
            "--task",
            "via",
            "--theta",
            theta.to_str().unwrap(),
            "--out",
            c,
        ],
        "θ[0]",
    );
    // Large but accepted θ whose rollout leaves the finite numbers.
    let big = format!("[{}]", ["1e12"; 10].join(","));
    let out = run(&[
        "rollout", "--policy", "dmp", "--task", "via", "--theta", &big, "--out", c,
    ]);
    if !out.status.success() {
        let err = one_line(&out, 2, "rollout with θ = 1e12");
        assert!(err.contains("diverged"), "{err}");
    }
    let out = run(&[
        "rollout", "--policy", "dmp", "--task", "via", "--sigma", "1e6", "--out", c,
    ]);
    if !out.status.success() {
        one_line(&out, 2, "rollout with σ = 1e6");
    } else {
        let csv_text = std::fs::read_to_string(&csv).unwrap();
        assert!(!csv_text.contains("inf") && !csv_text.contains("NaN"));
    }
    std::fs::remove_file(&csv).ok();
    no_stray_files(dir.path());
}

#[test]
fn row9_a_diverging_learn_run_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("d.mcap");
    let err = error_line(
        &[
            "learn",
            "--sigma",
            "1",
            "--rollouts",
            "300",
            "--log",
            log.to_str().unwrap(),
            "--json",
        ],
        "diverged",
    );
    assert!(err.contains("log written to"), "{err}");
    let (_, results) = read_mcap(&log);
    assert_eq!(results["diverged"], true);
}

// ---- row 10: one-line usage errors --------------------------------------

#[test]
fn row10_usage_errors_are_one_line() {
    for (args, needle) in [
        (&["learn", "--policy", "foo"][..], "--policy"),
        (&["learn", "--seed", "-1"][..], "--seed"),
        (
            &["learn", "--rollouts", "18446744073709551616"][..],
            "--rollouts",
        ),
        (&["optimum"][..], "--policy"),
        (
            &[
                "estimate",
                "--estimator",
                "enac",
                "--input",
                "x",
                "--pinv",
                "1e-6",
                "--tikhonov",
                "1e-3",
            ][..],
            "cannot be used with",
        ),
        (&["frob"][..], "frob"),
        (&[][..], "needs a command"),
        (&["learn", "--bogus"][..], "--bogus"),
    ] {
        let err = error_line(args, needle);
        assert!(err.contains("--help"), "{args:?}: {err}");
    }
    let help = run(&["--help"]);
    assert!(help.status.success());
    assert!(text(&help.stdout).contains("Usage"));
}

#[test]
fn also_step_kl_needs_a_natural_estimator() {
    for est in ["reinforce", "gpomdp"] {
        error_line(
            &[
                "learn",
                "--estimator",
                est,
                "--step",
                "kl",
                "--step-size",
                "0.1",
            ],
            "enac",
        );
        error_line(&["learn", "--estimator", est, "--step", "kl"], "enac");
    }
}

#[test]
fn also_estimate_regularization_is_for_solving_estimators() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("b.json");
    std::fs::write(
        &f,
        r#"{"rollouts": [{"scores": [[1.0, 0.0]], "rewards": [-1.0]}]}"#,
    )
    .unwrap();
    for est in ["reinforce", "gpomdp"] {
        error_line(
            &[
                "estimate",
                "--estimator",
                est,
                "--input",
                f.to_str().unwrap(),
                "--tikhonov",
                "1e-3",
            ],
            "tikhonov",
        );
        error_line(
            &[
                "estimate",
                "--estimator",
                est,
                "--input",
                f.to_str().unwrap(),
                "--pinv",
                "1e-3",
            ],
            "pinv",
        );
    }
}

#[test]
fn also_tball_fixed_step_needs_a_step_size() {
    error_line(
        &[
            "tball",
            "--method",
            "enac",
            "--step",
            "fixed",
            "--rollouts",
            "15",
        ],
        "step-size",
    );
}

#[test]
fn also_theta_inline_or_file() {
    let optimum = run(&["optimum", "--policy", "dmp", "--task", "reach", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&optimum.stdout).unwrap();
    let inline = v["theta_star"].to_string();
    let out = run(&[
        "rollout", "--policy", "dmp", "--task", "reach", "--theta", &inline, "--out", "-",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("opt.json");
    std::fs::write(&f, &optimum.stdout).unwrap();
    let file = run(&[
        "rollout",
        "--policy",
        "dmp",
        "--task",
        "reach",
        "--theta",
        f.to_str().unwrap(),
        "--out",
        "-",
    ]);
    assert!(file.status.success());
    assert_eq!(out.stdout, file.stdout);
    error_line(
        &[
            "rollout", "--policy", "dmp", "--task", "reach", "--theta", "[1, 2", "--out", "-",
        ],
        "--theta",
    );
}

#[test]
fn also_toml_errors_name_line_and_key_and_long_values_are_cut() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("c.toml");
    std::fs::write(&f, "seed = 1\nbatch = \"many\"\n").unwrap();
    let err = error_line(
        &["learn", "--config", f.to_str().unwrap()],
        "line 2, key batch",
    );
    assert!(err.len() < 300, "{err}");
    std::fs::write(&f, "seed = 1\n\nbogus = 3\n").unwrap();
    error_line(
        &["learn", "--config", f.to_str().unwrap()],
        "line 3, key bogus",
    );
    let long = "x".repeat(500_000);
    std::fs::write(&f, format!("estimator = \"{long}\"\n")).unwrap();
    let out = run(&["learn", "--config", f.to_str().unwrap()]);
    let err = one_line(&out, 2, "500 kB value");
    assert!(err.len() < 1000, "{} bytes", err.len());
    let arg = "y".repeat(100_000);
    let out = run(&["learn", "--estimator", &arg]);
    let err = one_line(&out, 2, "100 kB flag");
    assert!(err.len() < 1000, "{} bytes", err.len());
}

// ---- issue 23: URDF values, sizes, shapes, pipes ------------------------

/// The bundled arm with `edit` applied to its text, written into `dir`.
fn arm_copy(dir: &Path, name: &str, edit: impl Fn(&str) -> String) -> PathBuf {
    let text = std::fs::read_to_string(repo_root().join("robots/arm7.urdf")).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, edit(&text)).unwrap();
    p
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `text` with the first `<limit …>` of a revolute joint given `limits`.
fn with_limits(text: &str, limits: &str) -> String {
    let start = text.find("<limit lower=").unwrap();
    let end = start + text[start..].find("effort=").unwrap();
    format!("{}<limit {limits} {}", &text[..start], &text[end..])
}

/// An edit of the URDF text.
type Edit = Box<dyn Fn(&str) -> String>;

#[test]
fn i23_urdf_values_are_checked_with_the_element_named() {
    let dir = tempfile::tempdir().unwrap();
    // (edit, what the one line names)
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|t| with_limits(t, "lower=\"-1e308\" upper=\"1e308\"")),
            "<limit lower> is -1e308",
        ),
        (
            Box::new(|t| with_limits(t, "lower=\"-inf\" upper=\"inf\"")),
            "<limit lower> is -inf",
        ),
        (
            Box::new(|t| with_limits(t, "lower=\"NaN\" upper=\"1\"")),
            "<limit lower> is NaN",
        ),
        (
            Box::new(|t| {
                // The bat's cylinder (the last cylinder of the file).
                let i = t.rfind("<cylinder radius=\"").unwrap() + 18;
                let j = i + t[i..].find('"').unwrap();
                format!("{}NaN{}", &t[..i], &t[j..])
            }),
            "link bat_link <collision> 0 <cylinder radius> is NaN",
        ),
        (
            Box::new(|t| t.replacen("<mass value=\"", "<mass value=\"-", 2)),
            "<mass value> is -",
        ),
    ];
    for (k, (edit, needle)) in cases.iter().enumerate() {
        let p = arm_copy(dir.path(), &format!("arm{k}.urdf"), edit);
        let err = error_line(
            &["tball", "--rollouts", "30", "--urdf", p.to_str().unwrap()],
            needle,
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// A rollouts file of two rollouts of one `k`-entry score row, and a
/// perturbations file of two `k`-entry rows.
fn wide_batches(dir: &Path, k: usize) -> (PathBuf, PathBuf) {
    let row = format!("[{}]", vec!["0.5"; k].join(","));
    let rollouts = dir.join("wide.json");
    std::fs::write(
        &rollouts,
        format!(
            r#"{{"rollouts": [{{"scores": [{row}], "rewards": [1.0]}}, {{"scores": [{row}], "rewards": [2.0]}}]}}"#
        ),
    )
    .unwrap();
    let perturbations = dir.join("wide-fd.json");
    std::fs::write(
        &perturbations,
        format!(r#"{{"perturbations": [{row}, {row}], "returns": [1.0, 2.0]}}"#),
    )
    .unwrap();
    (rollouts, perturbations)
}

#[test]
fn i23_sizes_derived_from_small_inputs_are_checked_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let (k_json, fd_json) = wide_batches(dir.path(), 40_000);
    let (k, fd) = (k_json.to_str().unwrap(), fd_json.to_str().unwrap());
    // 30 000 boxes on one link: a 2 MB URDF.
    let boxes = arm_copy(dir.path(), "boxes.urdf", |t| {
        let extra = "<collision><geometry><box size=\"0.01 0.01 0.01\"/></geometry></collision>"
            .repeat(30_000);
        t.replacen("</link>", &format!("{extra}</link>"), 1)
    });
    let cases: &[(&[&str], &str)] = &[
        (
            &["estimate", "--estimator", "reinforce", "--input", k],
            "4096 unknowns",
        ),
        (
            &["estimate", "--estimator", "gpomdp", "--input", k],
            "4096 unknowns",
        ),
        (
            &[
                "estimate",
                "--estimator",
                "enac",
                "--input",
                k,
                "--tikhonov",
                "1e-3",
            ],
            "4096 unknowns",
        ),
        (
            &[
                "estimate",
                "--estimator",
                "enac",
                "--input",
                k,
                "--pinv",
                "1e-6",
            ],
            "4096 unknowns",
        ),
        (
            &["estimate", "--estimator", "enac-tv", "--input", k],
            "4096 unknowns",
        ),
        (
            &[
                "estimate",
                "--estimator",
                "fd",
                "--input",
                fd,
                "--tikhonov",
                "1e-3",
            ],
            "4096 unknowns",
        ),
        (
            &[
                "tball",
                "--rollouts",
                "30",
                "--urdf",
                boxes.to_str().unwrap(),
            ],
            "above the limit of 1024",
        ),
    ];
    for (args, needle) in cases {
        let out = limited(args);
        let err = one_line(&out, 2, &format!("ulimit -v: {args:?}"));
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn i23_urdf_shapes_and_links_are_capped_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let boxes = arm_copy(dir.path(), "boxes.urdf", |t| {
        let extra = "<collision><geometry><box size=\"0.01 0.01 0.01\"/></geometry></collision>"
            .repeat(8_000);
        t.replacen("</link>", &format!("{extra}</link>"), 1)
    });
    let links = arm_copy(dir.path(), "links.urdf", |t| {
        let extra: String = (0..300)
            .map(|i| format!("<link name=\"extra{i}\"/>"))
            .collect();
        t.replacen("</robot>", &format!("{extra}</robot>"), 1)
    });
    for (p, needle) in [
        (
            &boxes,
            "<collision> and <visual> elements, above the limit of 1024",
        ),
        (&links, "<link> elements, above the limit of 256"),
    ] {
        let start = Instant::now();
        error_line(
            &["tball", "--rollouts", "30", "--urdf", p.to_str().unwrap()],
            needle,
        );
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "not refused at once"
        );
    }
}

#[test]
fn i23_a_urdf_from_a_pipe_or_fifo_is_read_once() {
    let text = std::fs::read(repo_root().join("robots/arm7.urdf")).unwrap();
    let tiny = ["tball", "--rollouts", "15", "--batch", "15", "--json"];
    // A pipe as /dev/stdin.
    let mut child = Std::new(bin())
        .args(tiny)
        .args(["--urdf", "/dev/stdin"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    {
        use std::io::Write as _;
        let mut stdin = child.stdin.take().unwrap();
        stdin.write_all(&text).unwrap();
    }
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "stdin: {}", text_of(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["final_distance"].is_number(), "{v}");
    // A FIFO, written once by another thread.
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("arm.urdf");
    assert!(Std::new("mkfifo").arg(&fifo).status().unwrap().success());
    let writer = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::write(&fifo, text).unwrap())
    };
    let out = Std::new(bin())
        .args(tiny)
        .args(["--urdf", fifo.to_str().unwrap()])
        .output()
        .unwrap();
    writer.join().unwrap();
    assert!(out.status.success(), "FIFO: {}", text_of(&out.stderr));
}

fn text_of(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

// ---- issue 23: logs that plot must refuse or draw with finite axes -------

#[test]
fn i23_plot_of_a_trajectory_at_1e308_ends_with_finite_axes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.mcap");
    let mut log = motorskill_log::RunLog::create(&path, &serde_json::json!({}), "0").unwrap();
    let n = 50;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
    let q: Vec<f64> = (0..n)
        .map(|k| if k % 2 == 0 { -1e308 } else { 1e308 })
        .collect();
    let mut q2 = q.clone();
    q2[3] = 0.5;
    log.log_trajectory(&motorskill_log::TrajectoryRecord {
        t,
        q: q2,
        qd: q.clone(),
        qdd: q,
    })
    .unwrap();
    log.finish().unwrap();
    let out = dir.path().join("figs");
    let start = Instant::now();
    let result = Std::new(bin())
        .args([
            "plot",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(start.elapsed() < Duration::from_secs(30), "plot hung");
    if !result.status.success() {
        one_line(&result, 2, "plot of ±1e308");
    }
}

#[test]
fn i23_a_log_whose_records_decode_to_gigabytes_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bomb.mcap");
    {
        let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .create(file)
            .unwrap();
        let schema = w
            .add_schema("motorskill.IterationRecord", "jsonschema", b"{}")
            .unwrap();
        let ch = w
            .add_channel(schema, "/learning/iteration", "json", &Default::default())
            .unwrap();
        // θ of 8 million zeros per record (16 MB of JSON, 64 MB decoded),
        // 20 records: 1.3 GB decoded from a file of a few hundred kB.
        let zeros = vec!["0"; 8 << 20].join(",");
        let data =
            format!(r#"{{"iteration":0,"rollouts":0,"steps":0,"theta":[{zeros}]}}"#).into_bytes();
        for k in 0..20u64 {
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: k as u32,
                    log_time: k,
                    publish_time: k,
                },
                &data,
            )
            .unwrap();
        }
        w.finish().unwrap();
    }
    assert!(
        std::fs::metadata(&path).unwrap().len() < 2 << 20,
        "a small file"
    );
    let out = limited(&[
        "plot",
        path.to_str().unwrap(),
        "--out",
        dir.path().join("figs").to_str().unwrap(),
    ]);
    let err = one_line(&out, 2, "plot of a decompression bomb");
    assert!(err.contains("once decoded"), "{err}");
}
