//! What a skill run writes: `--out DIR` (trajectory.csv, policy.json, summary.json and
//! with several seeds the return curve), the log's motions on the user's robot, and the
//! shards of `--shard K/N` with their merge.
//!
//! A shard unit is one seed (every seed costs the same rollouts, so the shares are the
//! seeds dealt round-robin, as `tball`'s). A shard keeps each of its seeds' final θ,
//! curve and counts exactly (`shard.bin`); the merge simulates the final motions again
//! from θ (deterministic) and writes the files the unsharded run writes, with the same
//! code.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result, bail};
use motorskill_plot::{Axes, xy_plot};
use motorskill_sim::skill_task::SkillOutcome;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::run::{SeedResult, Skill, trajectory_csv};
pub use super::scene::log_motions;
use crate::shard::{Shard, ShardDir, check_count, check_out, check_set, plan, read_data};
use crate::tball::{QuartileCurve, install_with};

/// The options a skill shard keeps for itself.
pub const OWN_OPTIONS: [&str; 4] = ["out", "threads", "shard", "log"];

/// The seeds of shard `shard` of `skill`'s seeds.
pub fn seeds_of(shard: Shard, skill: &Skill) -> Result<Vec<u64>> {
    check_count(shard, skill.seeds.len(), "one per seed")?;
    let share = &plan(&vec![skill.rollouts; skill.seeds.len()], shard.count)[shard.index];
    Ok(share.iter().map(|&i| skill.seeds[i]).collect())
}

/// Writes the `--out` files in one step: `trajectory.csv` and `policy.json` of the first
/// seed's final motion, `summary.json`, and with several seeds `skill_curve.csv` and
/// the figures `skill_return` and `skill_objective` (`.svg`, `.png`).
pub fn write_outputs(
    dir: &Path,
    skill: &Skill,
    results: &[(SeedResult, SkillOutcome)],
    summary: &Value,
    partial: bool,
) -> Result<()> {
    let Some((first, outcome)) = results.first() else {
        bail!("no seed ran")
    };
    let names = skill.task.sim().chain().joint_names();
    let dt = skill.task.sim().config().policy_dt;
    let trajectory = trajectory_csv(&names, outcome, dt);
    let policy = serde_json::to_string_pretty(&skill.policy(&first.theta))? + "\n";
    let summary_text = serde_json::to_string_pretty(summary)? + "\n";
    install_with(dir, partial, |staging| {
        for (name, text) in [
            ("trajectory.csv", &trajectory),
            ("policy.json", &policy),
            ("summary.json", &summary_text),
        ] {
            std::fs::write(staging.join(name), text).map_err(|e| {
                anyhow::anyhow!(
                    "cannot write {}: {}",
                    dir.join(name).display(),
                    motorskill_io::output::io_reason(&e)
                )
            })?;
        }
        if results.len() > 1 && results.iter().all(|(r, _)| !r.curve.is_empty()) {
            write_curves(staging, skill, results)?;
        }
        Ok(())
    })
}

/// `skill_curve.csv` and the figures `skill_return` and `skill_objective` (SVG and PNG
/// each) in `dir`: over the seeds, the median and quartiles of the noise-free return and
/// of the first objective's value against rollouts.
fn write_curves(dir: &Path, skill: &Skill, results: &[(SeedResult, SkillOutcome)]) -> Result<()> {
    let of = |f: &dyn Fn(&SeedResult) -> &[(u64, f64)]| {
        let curves: Vec<&[(u64, f64)]> = results.iter().map(|(r, _)| f(r)).collect();
        QuartileCurve::of(&curves)
    };
    let ret = of(&|r| r.curve.as_slice());
    let obj = of(&|r| r.objective_curve.as_slice());
    let first = &skill.task.objectives()[0];
    let column = format!("{}_{}", first.kind(), first.unit());
    let mut csv = format!(
        "rollouts,median_return,q1_return,q3_return,median_{column},q1_{column},q3_{column}\n"
    );
    for i in 0..ret.x.len().min(obj.x.len()) {
        writeln!(
            csv,
            "{},{},{},{},{},{},{}",
            ret.x[i], ret.median[i], ret.q1[i], ret.q3[i], obj.median[i], obj.q1[i], obj.q3[i]
        )?;
    }
    std::fs::write(dir.join("skill_curve.csv"), csv)
        .with_context(|| "cannot write skill_curve.csv".to_string())?;
    let title = |what: &str| {
        format!(
            "{} {what} ({}, band: IQR)",
            skill.file.path.display(),
            skill.method.method.name()
        )
    };
    let name = format!("median of {} seeds", results.len());
    for (stem, what, y_label, curve) in [
        ("skill_return", "return", "return".to_string(), &ret),
        (
            "skill_objective",
            first.kind(),
            format!("{} {}", first.kind(), first.unit()),
            &obj,
        ),
    ] {
        xy_plot(
            &dir.join(stem),
            &title(what),
            &Axes {
                x_label: "rollouts".into(),
                y_label,
                x_log: false,
                y_log: false,
            },
            &[curve.series(name.clone())],
        )?;
    }
    Ok(())
}

/// The exact results of a skill shard (`shard.bin`).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct SkillData {
    method: String,
    imitation_theta: Vec<f64>,
    seeds: Vec<SeedResult>,
}

/// Writes a finished shard's files into `dir` in one step.
pub fn write_shard(
    dir: &Path,
    shard: Shard,
    options: &impl Serialize,
    skill: &Skill,
    results: &[SeedResult],
    elapsed_s: f64,
) -> Result<()> {
    let data = SkillData {
        method: skill.method.method.name().to_string(),
        imitation_theta: skill.task.imitation_theta().to_vec(),
        seeds: results.to_vec(),
    };
    let seeds: Vec<u64> = results.iter().map(|r| r.seed).collect();
    let rollouts: u64 = results.iter().map(|r| r.rollouts).sum();
    crate::tball_shard::install_seed_shard(
        dir, "skill", shard, options, &seeds, rollouts, elapsed_s, &data,
    )
}

/// The merged skill run: its summary, and whether the sweep asked for `--json`.
#[derive(Debug, Clone)]
pub struct Merged {
    /// The summary (as `skill --json` prints it).
    pub summary: Value,
    /// Whether the sweep asked for `--json`.
    pub json: bool,
    /// Seeds merged.
    pub seeds: usize,
}

/// Checks skill shards (one sweep, every shard once, the plan's seeds, intact data),
/// loads their task file again (it must give the same imitation) and writes the
/// unsharded run's `--out` files into `out`; nothing is written if a check fails.
pub fn merge(read: &[ShardDir], out: &Path) -> Result<Merged> {
    let by_index = check_set(read, &OWN_OPTIONS)?;
    check_out(out, read)?;
    let first = by_index[0];
    let o = &first.manifest.options;
    let task = o["task"]
        .as_str()
        .with_context(|| format!("invalid shard manifest in {}: no task", first.dir.display()))?;
    let get = |k: &str| o[k].as_u64();
    let overrides = super::run::Overrides {
        method: o["method"]
            .as_str()
            .map(str::parse)
            .transpose()
            .map_err(|e| anyhow::anyhow!("{e}"))?,
        rollouts: get("rollouts"),
        seed: get("seed"),
        seeds: get("seeds"),
    };
    let skill = Skill::load(Path::new(task), &overrides)
        .with_context(|| format!("the shards' task file {task} (merge reads it again)"))?;
    let held: usize = by_index.iter().map(|r| r.manifest.units.len()).sum();
    if held != skill.seeds.len() {
        bail!(
            "the shards hold {held} seeds, their options ask for {}: shards of different runs?",
            skill.seeds.len()
        );
    }
    let count = first.manifest.shard.count;
    let mut results: Vec<Option<SeedResult>> = vec![None; skill.seeds.len()];
    for (k, r) in by_index.iter().enumerate() {
        let shard = Shard { index: k, count };
        let seeds = seeds_of(shard, &skill)?;
        let names: Vec<String> = seeds.iter().map(|s| format!("seed{s}")).collect();
        if names != r.manifest.units {
            bail!(
                "shard {shard} in {} holds other seeds than its options give it",
                r.dir.display()
            );
        }
        let data: SkillData = read_data(r)?;
        if data.seeds.iter().map(|s| s.seed).ne(seeds.iter().copied()) {
            bail!(
                "shard {} is damaged: its data does not hold its seeds; run the shard again",
                r.dir.display()
            );
        }
        if data.method != skill.method.method.name()
            || data.imitation_theta != skill.task.imitation_theta()
        {
            bail!(
                "shard {} is from another sweep than its task file gives now (another method, or the task file or its demonstration changed)",
                r.dir.display()
            );
        }
        for s in data.seeds {
            let i = skill
                .seeds
                .iter()
                .position(|x| *x == s.seed)
                .expect("checked above");
            results[i] = Some(s);
        }
    }
    let results: Vec<SeedResult> = results
        .into_iter()
        .map(|r| r.expect("every seed checked"))
        .collect();
    let imitation = skill.outcome(skill.task.imitation_theta())?;
    let pairs = results
        .into_iter()
        .map(|r| skill.outcome(&r.theta).map(|o| (r, o)))
        .collect::<Result<Vec<_>>>()?;
    let elapsed: f64 = read.iter().map(|r| r.manifest.elapsed_s).sum();
    let summary = skill.summary(&pairs, &imitation, elapsed);
    let created = !out.exists();
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    let written = motorskill_io::install::lock_folder(out, &[])
        .and_then(|_lock| write_outputs(out, &skill, &pairs, &summary, false));
    if let Err(e) = written {
        if created {
            let _ = std::fs::remove_dir_all(out);
        }
        return Err(e);
    }
    Ok(Merged {
        summary,
        json: o["json"].as_bool().unwrap_or(false),
        seeds: pairs.len(),
    })
}
