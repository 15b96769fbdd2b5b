//! `motorskill compare` end to end on a small comparison.

use std::collections::BTreeMap;
use std::path::Path;

mod common;

use common::{SMALL_COMPARE, fails_with, files_in, motorskill, succeeds};

/// A small, fast comparison (see [`SMALL_COMPARE`]).
const SMALL: &[&str] = SMALL_COMPARE;

fn run_small(out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = SMALL.to_vec();
    args.extend(["--out", out.to_str().unwrap()]);
    args.extend_from_slice(extra);
    succeeds(&args)
}

#[test]
fn small_compare_writes_every_output() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("new/out");
    let out = run_small(&out_dir, &[]);
    let names = files_in(&out_dir);
    assert_eq!(
        names,
        [
            "compare.mcap",
            "fig2_reach_dmp.png",
            "fig2_reach_dmp.svg",
            "fig4_learning_curves.png",
            "fig4_learning_curves.svg",
            "fig4b_parameter_space.png",
            "fig4b_parameter_space.svg",
            "results.csv",
            "results.md",
            "tuning.rs",
        ]
    );

    let csv = std::fs::read_to_string(out_dir.join("results.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "policy,task,method,sigma,step_rule,step_size,batch,rollouts_to_gap_1e-2,rollouts_to_gap_1e-3,\
         final_gap_median,final_gap_q25,final_gap_q75,diverged,seeds"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let methods: Vec<&str> = rows.iter().map(|r| r[2]).collect();
    assert_eq!(
        methods,
        [
            "fd",
            "reinforce",
            "gpomdp",
            "enac",
            "enac-tv",
            "cmaes",
            "pibb",
            "power",
            "pgpe",
            "more",
            "reps"
        ]
    );
    for r in &rows {
        assert_eq!(r.len(), 14);
        assert_eq!((r[0], r[1], r[13]), ("dmp", "reach", "2"));
        let sigma: f64 = r[3].parse().unwrap();
        let parameter_space = ["cmaes", "pibb", "power", "pgpe", "more", "reps"].contains(&r[2]);
        if r[2] == "fd" {
            assert_eq!(sigma, 1.0, "fd does not explore: σ is not searched");
        } else if parameter_space {
            assert!(sigma > 0.0, "{r:?}");
        } else {
            assert!([1.0, 0.3, 0.1].contains(&sigma), "{r:?}");
        }
        if r[2].starts_with("enac") {
            assert!(["alpha", "epsilon"].contains(&r[4]), "{r:?}");
        } else if parameter_space {
            assert_eq!(
                (r[4], r[5]),
                ("none", ""),
                "{r:?}: σ0 is their only tuned setting"
            );
        } else {
            assert_eq!(r[4], "alpha");
        }
        if r[4] != "none" {
            let step: f64 = r[5].parse().unwrap();
            assert!(step > 0.0);
        }
        let batches: &[usize] = match r[2] {
            "pgpe" => &[8, 16],
            "cmaes" | "pibb" | "power" | "more" | "reps" => &[],
            _ => &[30, 60],
        };
        assert!(
            r[6].is_empty() || batches.contains(&r[6].parse::<usize>().unwrap()),
            "{r:?}"
        );
        let (q25, med, q75): (f64, f64, f64) = (
            r[10].parse().unwrap(),
            r[9].parse().unwrap(),
            r[11].parse().unwrap(),
        );
        assert!(q25 <= med && med <= q75, "{r:?}");
        let diverged: usize = r[12].parse().unwrap();
        assert!(diverged <= 2);
        if diverged == 0 {
            // 300 rollouts with a tuned step improve on θ0.
            assert!(med < 1.0, "{r:?}");
        }
    }

    // The markdown table is printed and written.
    let md = std::fs::read_to_string(out_dir.join("results.md")).unwrap();
    assert_eq!(String::from_utf8_lossy(&out.stdout), md);
    assert!(md.contains("| dmp | reach | enac | "));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("rollouts/s"), "{stderr}");

    // tuning.rs has one row per configuration, with the CSV's step sizes.
    let tuning = std::fs::read_to_string(out_dir.join("tuning.rs")).unwrap();
    // It is in the format of the typed table `motorskill_sim::tuned::TUNED`.
    assert!(tuning.contains("pub const TUNED: &[Tuned] = &["));
    for r in &rows {
        let step = match r[4] {
            "alpha" => format!("alpha({})", r[5]),
            "epsilon" => format!("epsilon({})", r[5]),
            _ => "None".into(),
        };
        let batch = if r[6].is_empty() {
            "None".into()
        } else {
            format!("Some({})", r[6])
        };
        let row = format!(
            "    row(Dmp, Reach, \"{}\", {}, {step}, {batch}),",
            r[2], r[3]
        );
        assert!(tuning.contains(&row), "{row} not in {tuning}");
    }
    // No staging directory or temporary file is left.
    assert!(!names.iter().any(|n| n.starts_with('.')));

    check_log(&out_dir.join("compare.mcap"), &rows);
}

/// The compare log: in log-time order (learning records, then every
/// movement on the movement clock), with one median channel per
/// configuration whose last point is the table's median final gap; the
/// reader still sees the per-run records only.
fn check_log(path: &Path, rows: &[Vec<&str>]) {
    let bytes = std::fs::read(path).unwrap();
    let mut times: Vec<(String, u64)> = Vec::new();
    let mut last_median: BTreeMap<String, serde_json::Value> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.clone();
        if topic.starts_with("/median/") {
            assert_eq!(
                m.channel.schema.as_ref().unwrap().name,
                "motorskill.MedianRecord"
            );
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            assert_eq!(m.log_time, v["iteration"].as_u64().unwrap() * 1_000_000_000);
            last_median.insert(topic.clone(), v);
        }
        times.push((topic, m.log_time));
    }
    let backward = times.windows(2).filter(|w| w[1].1 < w[0].1).count();
    assert_eq!(backward, 0, "messages written in log-time order");
    let learning_end = times
        .iter()
        .filter(|(t, _)| t.ends_with("/learning/iteration") || t.starts_with("/median/"))
        .map(|m| m.1)
        .max()
        .unwrap();
    let movement_start = times
        .iter()
        .filter(|(t, _)| t.ends_with("/trajectory"))
        .map(|m| m.1)
        .min()
        .unwrap();
    assert_eq!(movement_start, learning_end + 2_000_000_000);
    assert_eq!(last_median.len(), rows.len());
    for r in rows {
        let v = &last_median[&format!("/median/{}/{}/{}", r[0], r[1], r[2])];
        assert_eq!(v["seeds"], 2);
        let table: f64 = r[9].parse().unwrap();
        match v["gap"].as_f64() {
            Some(gap) => assert_eq!(gap, table, "{r:?}"),
            None => assert!(table.is_infinite(), "{r:?}"),
        }
        if let (Some(gap), Some(lg)) = (v["gap"].as_f64(), v["log10_gap"].as_f64()) {
            assert!((gap.log10() - lg).abs() < 1e-12);
        }
    }
    let contents = motorskill_log::read_log(path).unwrap();
    assert!(contents.runs.keys().all(|r| !r.starts_with("median")));
    assert_eq!(contents.runs.len(), 3 + 2 * rows.len());
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    let base = ["--methods", "gpomdp,enac,cmaes,pibb,power,pgpe"];
    run_small(&a, &[&base[..], &["--threads", "1"]].concat());
    run_small(&b, &[&base[..], &["--threads", "2"]].concat());
    for f in ["results.csv", "tuning.rs"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn bad_input_is_a_one_line_error_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    fails_with(&["compare", "--seeds", "0", "--out", o], "--seeds");
    fails_with(&["compare", "--rollouts", "0", "--out", o], "--rollouts");
    fails_with(
        &["compare", "--rollouts", "5", "--batch", "20", "--out", o],
        "budget",
    );
    fails_with(&["compare", "--sigma=-1", "--out", o], "invalid sigma");
    fails_with(&["compare", "--sigma", "-0.5", "--out", o], "invalid sigma");
    // Usage errors come from clap (exit code 2, with a usage hint).
    let bad = motorskill()
        .args(["compare", "--methods", "sgd", "--out", o])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("sgd"));
    assert!(!out.exists(), "no output directory for bad arguments");

    // An output path that is a file cannot be a directory.
    let file = dir.path().join("file");
    std::fs::write(&file, b"x").unwrap();
    let mut args = SMALL.to_vec();
    args.extend(["--out", file.to_str().unwrap()]);
    fails_with(&args, "output directory");
    assert_eq!(std::fs::read(&file).unwrap(), b"x");

    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let ro = dir.path().join("ro");
        std::fs::create_dir(&ro).unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
        // Root ignores directory permissions; only check when they apply.
        if std::fs::write(ro.join("probe"), b"x").is_err() {
            let mut args = SMALL.to_vec();
            let target = ro.join("out");
            args.extend(["--out", target.to_str().unwrap()]);
            fails_with(&args, "output directory");
            assert_eq!(std::fs::read_dir(&ro).unwrap().count(), 0);
        }
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
}
