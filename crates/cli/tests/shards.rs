//! Sharded sweeps end to end: `compare --shard K/N` as separate processes,
//! `motorskill merge` of them against the unsharded `compare`, the merge's
//! refusals, and the Slurm job-array script (`motorskill slurm`), run on a
//! Slurm cluster when one answers (`.ci/run` starts a single-node one).

use std::path::{Path, PathBuf};
use std::process::Command as Std;
use std::time::{Duration, Instant};

mod common;

use common::{fails_with, files_in, interrupted_after, succeeds};

/// A small sweep of four configurations (one DMP panel of two tasks, a
/// paper method and a parameter-space method), tuned on two seeds.
const SWEEP: &[&str] = &[
    "--policies",
    "dmp",
    "--tasks",
    "reach,via",
    "--methods",
    "enac,pibb",
    "--seeds",
    "2",
    "--rollouts",
    "300",
    "--tune-seeds",
    "2",
    "--tune-rollouts",
    "200",
];

/// `compare` with the sweep's options, `extra` replacing those it names.
fn compare(out: &Path, extra: &[&str]) {
    let mut args = vec!["compare"];
    for pair in SWEEP.chunks(2) {
        if !extra.contains(&pair[0]) {
            args.extend_from_slice(pair);
        }
    }
    args.extend_from_slice(extra);
    args.extend(["--out", out.to_str().unwrap()]);
    succeeds(&args);
}

/// Runs shards 0..n of the sweep one after another into `dir/shard-K`.
fn shards(dir: &Path, n: usize, extra: &[&str]) -> Vec<PathBuf> {
    (0..n)
        .map(|k| {
            let out = dir.join(format!("shard-{k}"));
            let shard = format!("{k}/{n}");
            let mut e = extra.to_vec();
            e.extend(["--shard", &shard]);
            compare(&out, &e);
            out
        })
        .collect()
}

fn merge(shards: &[PathBuf], out: &Path) -> std::process::Output {
    let mut args: Vec<String> = vec!["merge".into()];
    args.extend(shards.iter().map(|s| s.display().to_string()));
    args.extend(["--out".into(), out.display().to_string()]);
    succeeds(&args)
}

/// Every file the unsharded run wrote, byte for byte in the merged folder
/// (the log apart, which [`same_log`] compares message by message).
fn same_outputs(full: &Path, merged: &Path) {
    assert_eq!(files_in(full), files_in(merged));
    for name in files_in(full) {
        if name == "compare.mcap" {
            continue;
        }
        let (a, b) = (
            std::fs::read(full.join(&name)).unwrap(),
            std::fs::read(merged.join(&name)).unwrap(),
        );
        assert!(
            a == b,
            "{name} differs between the unsharded and the merged run"
        );
    }
    same_log(&full.join("compare.mcap"), &merged.join("compare.mcap"));
}

/// The messages of a log: (topic, log time, data), in file order.
fn messages(path: &Path) -> Vec<(String, u64, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (m.channel.topic.clone(), m.log_time, m.data.to_vec())
        })
        .collect()
}

/// The merged log holds every message of the unsharded one once, in the
/// same (log-time) order; the metadata `config` differs only in the
/// options' `out` and the merge's total time.
fn same_log(full: &Path, merged: &Path) {
    let (a, b) = (messages(full), messages(merged));
    assert!(!a.is_empty());
    assert_eq!(a.len(), b.len(), "as many messages");
    assert!(a == b, "the same messages in the same order");
    assert!(b.windows(2).all(|w| w[0].1 <= w[1].1), "in log-time order");
    let runs = b
        .iter()
        .filter(|m| m.0.ends_with("/learning/iteration") && m.1 == 0)
        .count();
    assert_eq!(runs, 4 * 2, "every run's channel once");
}

#[test]
fn four_shards_merge_into_the_unsharded_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full");
    compare(&full, &[]);
    let parts = shards(dir.path(), 4, &[]);
    for (k, p) in parts.iter().enumerate() {
        assert_eq!(
            files_in(p),
            ["compare.mcap", "shard.bin", "shard.json"],
            "shard {k}"
        );
        let m: serde_json::Value =
            serde_json::from_slice(&std::fs::read(p.join("shard.json")).unwrap()).unwrap();
        assert_eq!(m["shard"]["index"], k);
        assert_eq!(
            m["units"].as_array().unwrap().len(),
            1,
            "one configuration each"
        );
    }
    // In any order of the folders.
    let mut shuffled = parts.clone();
    shuffled.reverse();
    let merged = dir.path().join("merged");
    let out = merge(&shuffled, &merged);
    assert_eq!(
        std::fs::read(full.join("results.md")).unwrap(),
        out.stdout,
        "merge prints the table as compare does"
    );
    same_outputs(&full, &merged);

    // Re-running a finished shard changes nothing the merge writes.
    let before = std::fs::read(parts[2].join("shard.bin")).unwrap();
    compare(&parts[2], &["--shard", "2/4"]);
    assert_eq!(std::fs::read(parts[2].join("shard.bin")).unwrap(), before);
    let again = dir.path().join("again");
    merge(&parts, &again);
    same_outputs(&full, &again);
}

#[test]
fn untuned_sweeps_shard_by_run() {
    // With --tune-seeds 0 a unit is one (configuration, seed) run: 8 here.
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full");
    compare(&full, &["--tune-seeds", "0"]);
    let parts = shards(dir.path(), 3, &["--tune-seeds", "0"]);
    let units: usize = parts
        .iter()
        .map(|p| {
            let m: serde_json::Value =
                serde_json::from_slice(&std::fs::read(p.join("shard.json")).unwrap()).unwrap();
            m["units"].as_array().unwrap().len()
        })
        .sum();
    assert_eq!(units, 8);
    let merged = dir.path().join("merged");
    merge(&parts, &merged);
    same_outputs(&full, &merged);
}

#[test]
fn merge_refuses_a_set_that_is_not_one_whole_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let parts = shards(dir.path(), 4, &[]);
    let out = dir.path().join("merged");
    let o = out.to_str().unwrap();
    let p: Vec<&str> = parts.iter().map(|p| p.to_str().unwrap()).collect();
    // A missing shard.
    fails_with(
        &["merge", p[0], p[1], p[3], "--out", o],
        "shard 2 of 4 missing",
    );
    // A duplicated one.
    fails_with(
        &["merge", p[0], p[1], p[2], p[3], p[1], "--out", o],
        "shard 1/4 is given twice",
    );
    // A foreign one: shard 2 of a sweep with other seeds.
    let foreign = dir.path().join("foreign");
    compare(&foreign, &["--shard", "2/4", "--seeds", "3"]);
    fails_with(
        &[
            "merge",
            p[0],
            p[1],
            foreign.to_str().unwrap(),
            p[3],
            "--out",
            o,
        ],
        "is from another sweep",
    );
    fails_with(
        &[
            "merge",
            p[0],
            p[1],
            foreign.to_str().unwrap(),
            p[3],
            "--out",
            o,
        ],
        "--seeds is 3 there, 2 here",
    );
    // A folder that is no shard, an unsharded run's, a damaged shard.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    fails_with(
        &["merge", p[0], empty.to_str().unwrap(), "--out", o],
        "is not a shard's folder",
    );
    let damaged = dir.path().join("damaged");
    std::fs::create_dir(&damaged).unwrap();
    for f in files_in(&parts[2]) {
        std::fs::copy(parts[2].join(&f), damaged.join(&f)).unwrap();
    }
    let mut data = std::fs::read(damaged.join("shard.bin")).unwrap();
    let mid = data.len() / 2;
    data[mid] ^= 1;
    std::fs::write(damaged.join("shard.bin"), data).unwrap();
    fails_with(
        &[
            "merge",
            p[0],
            p[1],
            damaged.to_str().unwrap(),
            p[3],
            "--out",
            o,
        ],
        "does not match its manifest's CRC-32",
    );
    // A device in place of the data is read no further than the manifest says.
    let device = dir.path().join("device");
    std::fs::create_dir(&device).unwrap();
    std::fs::copy(parts[2].join("shard.json"), device.join("shard.json")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", device.join("shard.bin")).unwrap();
    fails_with(
        &[
            "merge",
            p[0],
            p[1],
            device.to_str().unwrap(),
            p[3],
            "--out",
            o,
        ],
        "is damaged",
    );
    // Into a shard's own folder.
    fails_with(
        &["merge", p[0], p[1], p[2], p[3], "--out", p[0]],
        "it is shard 0/4's folder",
    );
    // Nothing was written by any of them.
    assert!(!out.exists(), "a refused merge writes nothing");
    // The shard count is checked before any work.
    fails_with(
        &[
            "compare",
            "--policies",
            "dmp",
            "--tasks",
            "reach",
            "--methods",
            "enac",
            "--shard",
            "1/2",
            "--out",
            o,
        ],
        "this sweep has 1 work units",
    );
    fails_with(
        &["compare", "--shard", "4/4", "--out", o],
        "invalid shard `4/4`",
    );
    assert!(!out.exists());
}

#[test]
fn a_shard_stopped_by_a_signal_leaves_no_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("stopped");
    let o = out.to_str().unwrap();
    // A long shard, stopped by SIGINT.
    let stopped = interrupted_after(
        &[
            "compare",
            "--policies",
            "dmp",
            "--tasks",
            "reach",
            "--methods",
            "enac,pibb",
            "--rollouts",
            "2000000",
            "--tune-seeds",
            "0",
            "--seeds",
            "2",
            "--shard",
            "1/2",
            "--out",
            o,
        ],
        1500,
    );
    assert_eq!(
        stopped.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&stopped.stderr)
    );
    let names = files_in(&out);
    assert!(names.contains(&"compare.mcap".to_string()), "{names:?}");
    assert!(!names.iter().any(|n| n.starts_with("shard.")), "{names:?}");
    let merged = dir.path().join("merged");
    fails_with(
        &["merge", o, "--out", merged.to_str().unwrap()],
        "did not finish",
    );
    assert!(!merged.exists());
}

#[test]
fn a_stopped_shard_is_named_and_runs_again() {
    let dir = tempfile::tempdir().unwrap();
    let parts = shards(dir.path(), 2, &[]);
    // A shard folder left by a stopped shard holds its log but no manifest.
    let stopped = dir.path().join("stopped");
    std::fs::create_dir(&stopped).unwrap();
    std::fs::copy(
        parts[1].join("compare.mcap"),
        stopped.join("compare.partial.mcap"),
    )
    .unwrap();
    let o = dir.path().join("merged");
    fails_with(
        &[
            "merge",
            parts[0].to_str().unwrap(),
            stopped.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
        ],
        "did not finish",
    );
    // Run again into the same folder, it finishes and merges.
    compare(&stopped, &["--shard", "1/2"]);
    merge(&[parts[0].clone(), stopped], &o);
    assert!(o.join("results.csv").is_file());
}

/// `motorskill slurm` with the sweep's options and `n` shards into `dir`.
fn slurm_script(dir: &Path, n: usize, job_name: &str) -> String {
    let mut args: Vec<String> = vec![
        "slurm".into(),
        "--shards".into(),
        n.to_string(),
        "--out".into(),
        dir.display().to_string(),
        "--cpus-per-task".into(),
        "1".into(),
        "--job-name".into(),
        job_name.into(),
        "--".into(),
        "compare".into(),
    ];
    args.extend(SWEEP.iter().map(|s| s.to_string()));
    String::from_utf8(succeeds(&args).stdout).unwrap()
}

#[test]
fn slurm_prints_an_array_script_with_a_dependent_merge() {
    let dir = tempfile::tempdir().unwrap();
    let s = slurm_script(dir.path(), 4, "sweep");
    assert!(s.starts_with("#!/bin/bash\n"));
    assert!(s.contains("#SBATCH --array=0-3\n"), "{s}");
    assert!(s.contains("#SBATCH --cpus-per-task=1\n"));
    assert!(s.contains("--dependency=\"afterok:${SLURM_ARRAY_JOB_ID}\""));
    assert!(s.contains("--shard \"$k/4\""));
    assert!(s.contains(" merge "));
    // The script is valid bash.
    let status = Std::new("bash").args(["-n", "-c", &s]).status().unwrap();
    assert!(status.success());
    let d = dir.path().to_str().unwrap();
    fails_with(
        &["slurm", "--shards", "0", "--out", d, "--", "compare"],
        "shards",
    );
    fails_with(
        &["slurm", "--shards", "2", "--out", d, "--", "learn"],
        "cannot shard `learn`",
    );
    fails_with(
        &[
            "slurm", "--shards", "2", "--out", d, "--", "compare", "--out", "x",
        ],
        "invalid option --out after --",
    );
    fails_with(
        &[
            "slurm", "--shards", "2", "--out", d, "--", "compare", "--seeds", "x",
        ],
        "invalid compare options after --",
    );
    fails_with(
        &[
            "slurm",
            "--shards",
            "3",
            "--out",
            d,
            "--",
            "compare",
            "--policies",
            "dmp",
            "--tasks",
            "reach",
            "--methods",
            "enac,pibb",
        ],
        "at most 2 shards",
    );
}

/// Whether a Slurm cluster answers here (`sinfo` lists a node that is up).
fn slurm_up() -> Result<(), String> {
    let out = Std::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .map_err(|e| format!("no sinfo ({e})"))?;
    let states = String::from_utf8_lossy(&out.stdout).to_string();
    if !out.status.success() {
        return Err(format!(
            "sinfo failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    if !states
        .lines()
        .any(|l| l.starts_with("idle") || l.starts_with("mix") || l.starts_with("alloc"))
    {
        return Err(format!("no node is up ({})", states.trim()));
    }
    Ok(())
}

#[test]
fn slurm_runs_the_array_and_the_merge() {
    if let Err(why) = slurm_up() {
        // `.ci/run` sets this where it started Slurm: there the test must run.
        assert!(
            std::env::var_os("MOTORSKILL_REQUIRE_SLURM").is_none(),
            "Slurm was started for this run but does not answer: {why}"
        );
        eprintln!(
            "SKIPPED slurm_runs_the_array_and_the_merge: Slurm is not running here: {why} (.ci/run starts it with .ci/slurm-up)"
        );
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let sweep = dir.path().join("sweep");
    let job = format!("motorskill-test-{}", std::process::id());
    let script = dir.path().join("sweep.sh");
    std::fs::write(&script, slurm_script(&sweep, 4, &job)).unwrap();
    let submit = Std::new("sbatch")
        .arg("--parsable")
        .arg(&script)
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(
        submit.status.success(),
        "sbatch: {}",
        String::from_utf8_lossy(&submit.stderr)
    );
    // Wait for the array and the merge it submits.
    let names = format!("{job},{job}-merge");
    let start = Instant::now();
    loop {
        std::thread::sleep(Duration::from_secs(2));
        let q = Std::new("squeue")
            .args(["-h", "-n", &names])
            .output()
            .unwrap();
        let pending = String::from_utf8_lossy(&q.stdout).trim().to_string();
        if q.status.success() && pending.is_empty() && start.elapsed() > Duration::from_secs(3) {
            break;
        }
        if start.elapsed() > Duration::from_secs(900) {
            let _ = Std::new("scancel").args(["-n", &job]).status();
            let _ = Std::new("scancel")
                .args(["-n", &format!("{job}-merge")])
                .status();
            panic!("the Slurm jobs did not finish in 15 minutes: {pending}");
        }
    }
    let merged = sweep.join("merged");
    let logs: Vec<String> = files_in(dir.path())
        .into_iter()
        .filter(|f| f.starts_with("slurm-"))
        .map(|f| {
            format!(
                "{f}: {}",
                std::fs::read_to_string(dir.path().join(&f)).unwrap_or_default()
            )
        })
        .collect();
    assert!(
        merged.join("results.csv").is_file(),
        "the merge job wrote no results; job outputs: {logs:?}"
    );
    assert_eq!(logs.len(), 5, "four shards and the merge: {logs:?}");
    let full = dir.path().join("full");
    compare(&full, &[]);
    same_outputs(&full, &merged);
    eprintln!(
        "slurm_runs_the_array_and_the_merge: ran 4 array tasks and the merge on Slurm in {:.0} s",
        start.elapsed().as_secs_f64()
    );
}

#[test]
fn merge_help_and_slurm_help_name_their_arguments() {
    let h = String::from_utf8(succeeds(["merge", "--help"]).stdout).unwrap();
    assert!(h.contains("SHARD_DIR") && h.contains("--out"));
    let h = String::from_utf8(succeeds(["slurm", "--help"]).stdout).unwrap();
    assert!(h.contains("--shards") && h.contains("--cpus-per-task"));
}

/// A small T-ball run: three seeds of two updates.
const TBALL: &[&str] = &[
    "tball",
    "--rollouts",
    "30",
    "--batch",
    "15",
    "--seeds",
    "3",
    "--json",
];

fn tball(extra: &[&str]) -> serde_json::Value {
    let mut args = TBALL.to_vec();
    args.extend_from_slice(extra);
    let mut v: serde_json::Value = serde_json::from_slice(&succeeds(&args).stdout).unwrap();
    // The one number that differs between runs.
    assert!(v["elapsed_s"].as_f64().unwrap() > 0.0);
    v.as_object_mut().unwrap().remove("elapsed_s");
    v
}

#[test]
fn tball_shards_merge_into_the_unsharded_curves_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full");
    let summary = tball(&["--out", full.to_str().unwrap()]);
    let parts: Vec<PathBuf> = (0..2)
        .map(|k| dir.path().join(format!("shard-{k}")))
        .collect();
    for (k, p) in parts.iter().enumerate() {
        let shard = format!("{k}/2");
        let own = tball(&["--shard", &shard, "--out", p.to_str().unwrap()]);
        // Seeds 0 and 2 in shard 0, seed 1 in shard 1.
        let seeds = if k == 0 { 2 } else { 1 };
        assert_eq!(
            own["seeds"].as_array().map_or(1, Vec::len),
            seeds,
            "shard {k}"
        );
        assert_eq!(files_in(p), ["shard.bin", "shard.json"]);
    }
    let merged = dir.path().join("merged");
    let out = merge(&parts, &merged);
    let mut got: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    got.as_object_mut().unwrap().remove("elapsed_s");
    assert_eq!(got, summary, "the merged summary is the unsharded one");
    assert_eq!(files_in(&full), files_in(&merged));
    for name in files_in(&full) {
        assert!(
            std::fs::read(full.join(&name)).unwrap() == std::fs::read(merged.join(&name)).unwrap(),
            "{name} differs"
        );
    }
    // Refusals: a compare shard beside them, a missing one, bad shards.
    let cmp = dir.path().join("compare-shard");
    compare(&cmp, &["--shard", "0/4"]);
    let o = dir.path().join("refused");
    let os = o.to_str().unwrap();
    let (p0, p1) = (parts[0].to_str().unwrap(), parts[1].to_str().unwrap());
    fails_with(
        &["merge", p0, cmp.to_str().unwrap(), "--out", os],
        "a shard of compare, not of tball",
    );
    fails_with(&["merge", p1, "--out", os], "shard 0 of 2 missing");
    fails_with(
        &["tball", "--seeds", "3", "--shard", "0/2"],
        "writes its results into --out",
    );
    fails_with(
        &["tball", "--seeds", "2", "--shard", "2/3", "--out", os],
        "this sweep has 2 work units",
    );
    assert!(!o.exists());
    let d = dir.path().to_str().unwrap();
    fails_with(
        &[
            "slurm", "--shards", "2", "--out", d, "--", "tball", "--log", "x.mcap",
        ],
        "invalid option --log after --",
    );
    fails_with(
        &[
            "slurm", "--shards", "4", "--out", d, "--", "tball", "--seeds", "3",
        ],
        "at most 3 shards",
    );
    let s = String::from_utf8(
        succeeds([
            "slurm", "--shards", "3", "--out", d, "--", "tball", "--seeds", "10",
        ])
        .stdout,
    )
    .unwrap();
    assert!(s.contains("#SBATCH --job-name=motorskill-tball\n"), "{s}");
    assert!(s.contains(" tball --seeds 10 --threads "), "{s}");
}
