//! `motorskill skill --task FILE.toml`: a skill on the user's own robot (any URDF chain),
//! imitated from a demonstration and learned against the task file's objectives
//! (docs/skill.md). The pieces are in [`motorskill_experiments::skill`].

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use motorskill_estimators::learn::{MethodKind, Observer};
use motorskill_experiments::observers::interrupt_flag;
use motorskill_experiments::settings::MethodParser;
use motorskill_experiments::shard::Shard;
use motorskill_experiments::skill::output::{log_motions, seeds_of, write_outputs, write_shard};
use motorskill_experiments::skill::run::{Overrides, SeedResult, Skill};
use motorskill_io::limits::check_threads;
use motorskill_io::signals::Interrupted;
use motorskill_io::util::init_threads;
use motorskill_log::{LogObserver, RunLog};

/// Arguments of `motorskill skill`.
#[derive(Debug, Clone, Args, serde::Serialize)]
pub struct SkillArgs {
    /// The task file (TOML): robot (URDF, tool link), demonstration, objectives, learning
    /// (docs/skill.md).
    #[arg(long, value_name = "FILE.toml")]
    pub task: PathBuf,
    /// Learning method, overriding the task file's `learn.method`; with learnable goals
    /// (the default for a reach or via) one that explores the parameters [default: the
    /// file's, else pibb].
    #[arg(long, value_parser = MethodParser, value_name = "METHOD")]
    pub method: Option<MethodKind>,
    /// Learning rollouts per seed, overriding `learn.rollouts` [default: the file's, else 500].
    #[arg(long, allow_negative_numbers = true)]
    pub rollouts: Option<u64>,
    /// The first seed, overriding `learn.seed` [default: the file's, else 0].
    #[arg(long, allow_negative_numbers = true)]
    pub seed: Option<u64>,
    /// Learn from this many seeds (seed, seed+1, ...), overriding `learn.seeds`; the
    /// summary gives each seed and the median of each objective [default: the file's, else 1].
    #[arg(long, allow_negative_numbers = true)]
    pub seeds: Option<u64>,
    /// Do not learn: simulate the primitives of a policy.json written by an earlier run's
    /// --out (the same summary as that run's final motion).
    #[arg(long, value_name = "policy.json")]
    pub replay: Option<PathBuf>,
    /// Write trajectory.csv (t, then the controlled joints' URDF names; the first seed's
    /// final motion as simulated), policy.json (its primitives, for --replay),
    /// summary.json and, with several seeds, skill_curve.csv, skill_return.{svg,png} and
    /// skill_objective.{svg,png} (median and IQR of the return and of the first
    /// objective) into DIR.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Write an MCAP log: the learning channels, the URDF (attached and on
    /// /robot_description), and the imitated and the final motion on /joint_states and /tf.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Print one JSON summary object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Worker threads, 0 = all cores (results do not depend on it).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub threads: usize,
    /// Run only shard K of N of the seeds (K from 0) and write its results for
    /// `motorskill merge` into --out.
    #[arg(long, value_name = "K/N")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
}

/// Runs `motorskill skill`. An `--out` folder this run creates is removed again if the
/// run fails (kept, with what was learned, after a signal).
pub fn run(args: &SkillArgs) -> Result<()> {
    // Set once this run has made the --out folder and holds its lock: only then is the
    // folder this run's to take back (not one another run made, nor a symlink).
    let mut created = None;
    let result = run_skill(args, &mut created);
    if let (Err(e), Some(dir)) = (&result, created)
        && !e.chain().any(|c| c.is::<Interrupted>())
    {
        let _ = std::fs::remove_dir_all(dir);
    }
    result
}

fn one_line(args: &SkillArgs, summary: &serde_json::Value, elapsed: f64) -> String {
    let value = |o: &serde_json::Value| {
        o["objectives"]
            .as_array()
            .map(|objs| {
                objs.iter()
                    .map(|obj| {
                        let kind = obj["kind"].as_str().unwrap_or("?");
                        let (unit, v) = obj
                            .as_object()
                            .and_then(|m| m.iter().find(|(k, _)| *k != "kind" && *k != "weight"))
                            .map(|(k, v)| (k.clone(), v.as_f64().unwrap_or(f64::NAN)))
                            .unwrap_or_default();
                        format!("{kind} {unit} {v:.4}")
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default()
    };
    let what = if args.replay.is_some() {
        "replayed"
    } else {
        "final"
    };
    format!(
        "skill {}: imitation {}; {what} {} (speed_ratio {:.3}, effort_ratio {:.3}) in {elapsed:.1} s",
        summary["task"].as_str().unwrap_or(""),
        value(&summary["imitation"]),
        value(&summary["final"]),
        summary["final"]["speed_ratio"].as_f64().unwrap_or(f64::NAN),
        summary["final"]["effort_ratio"]
            .as_f64()
            .unwrap_or(f64::NAN),
    )
}

fn run_skill(args: &SkillArgs, created: &mut Option<PathBuf>) -> Result<()> {
    check_threads(args.threads)?;
    let log_to_stdout = args.log.as_deref() == Some(std::path::Path::new("-"));
    if log_to_stdout && args.json {
        bail!("--log - and --json would both write to stdout; give the log a file name");
    }
    if args.replay.is_some() && (args.shard.is_some() || args.seeds.is_some()) {
        bail!("invalid options: --replay simulates one policy; it takes no --shard or --seeds");
    }
    if let Some(shard) = args.shard
        && args.out.is_none()
    {
        bail!("invalid --shard {shard}: a shard writes its results into --out DIR");
    }
    let overrides = Overrides {
        method: args.method,
        rollouts: args.rollouts,
        seed: args.seed,
        seeds: args.seeds,
    };
    let skill = Skill::load(&args.task, &overrides)?;
    let replay = match &args.replay {
        Some(p) => Some(skill.replay_theta(p)?),
        None => None,
    };
    let seeds: Vec<u64> = match args.shard {
        Some(shard) => seeds_of(shard, &skill)?,
        None => skill.seeds.clone(),
    };
    let _folder_lock = match &args.out {
        Some(dir) => {
            let (lock, made) = motorskill_io::install::make_and_lock(dir)?;
            if made {
                *created = Some(dir.clone());
            }
            Some(lock)
        }
        None => None,
    };
    init_threads(args.threads);
    let settings =
        serde_json::json!({ "command": "skill", "args": args, "method": skill.method.to_json() });
    let mut log = match &args.log {
        Some(path) => Some(RunLog::create(path, &settings, env!("CARGO_PKG_VERSION"))?),
        None => None,
    };
    let start = Instant::now();
    let imitation = skill.outcome(skill.task.imitation_theta())?;
    let interrupt = interrupt_flag();
    let mut results: Vec<SeedResult> = Vec::new();
    match &replay {
        Some(theta) => results.push(SeedResult {
            seed: skill.seeds[0],
            theta: theta.clone(),
            rollouts: 0,
            iterations: 0,
            stopped: false,
            curve: Vec::new(),
            objective_curve: Vec::new(),
        }),
        None => {
            for &seed in &seeds {
                if let Some(l) = log.as_mut() {
                    l.continue_learning_clock();
                }
                let run_name = if skill.seeds.len() == 1 {
                    String::new()
                } else {
                    format!("seed{seed}")
                };
                let (r, log_error) = {
                    let mut log_obs = log.as_mut().map(|l| {
                        LogObserver::new(l, &run_name).with_extras(|info| {
                            info.extras
                                .iter()
                                .map(|(n, v)| (n.to_string(), *v))
                                .collect()
                        })
                    });
                    let mut extra: Vec<&mut dyn Observer> = Vec::new();
                    if let Some(o) = log_obs.as_mut() {
                        extra.push(o);
                    }
                    let r = skill.learn_seed(seed, &mut extra, &interrupt);
                    (r, log_obs.and_then(|o| o.error))
                };
                if let Some(e) = log_error {
                    return Err(e).context("writing the MCAP log failed");
                }
                let r = r?;
                let stop = r.stopped;
                results.push(r);
                if stop {
                    break;
                }
            }
        }
    }
    let outcomes = results
        .iter()
        .map(|r| skill.outcome(&r.theta))
        .collect::<Result<Vec<_>>>()?;
    let elapsed = start.elapsed().as_secs_f64();
    let interrupted = results.iter().any(|r| r.stopped);
    let pairs: Vec<_> = results.iter().cloned().zip(outcomes).collect();
    let summary = skill.summary(&pairs, &imitation, elapsed);
    match (&args.out, args.shard) {
        // A stopped shard writes nothing there: the merge finds no manifest.
        (Some(dir), Some(shard)) if !interrupted => {
            // The merge reads the task file again, from wherever it runs.
            let task = std::path::absolute(&args.task)
                .with_context(|| format!("invalid --task {}", args.task.display()))?;
            let options = SkillArgs {
                task,
                ..args.clone()
            };
            write_shard(dir, shard, &options, &skill, &results, elapsed)?;
        }
        (Some(dir), None) => write_outputs(dir, &skill, &pairs, &summary, interrupted)?,
        _ => {}
    }
    let mut written = None;
    if let Some(mut l) = log {
        if let Some((_, first)) = pairs.first() {
            log_motions(&mut l, &skill, &imitation, first, pairs[0].0.seed)?;
        }
        l.set_results(&summary);
        l.finish_in_place()?;
        written = l.written().map(std::path::Path::to_path_buf);
    }
    if args.json {
        motorskill_io::stdio::outln(&summary.to_string())?;
    } else if log_to_stdout {
        // stdout holds the log.
        motorskill_io::stdio::err(&one_line(args, &summary, elapsed));
    } else {
        motorskill_io::stdio::outln(&one_line(args, &summary, elapsed))?;
    }
    if interrupted
        && interrupt.load(Ordering::SeqCst)
        && let Some(signal) = motorskill_io::signals::received()
    {
        return Err(Interrupted {
            signal,
            message: format!(
                "kept the updates of {} of {} seeds, the last one stopped early{}",
                results.len(),
                seeds.len(),
                written
                    .map(|p| format!("; log written to {}", p.display()))
                    .unwrap_or_default()
            ),
        }
        .into());
    }
    Ok(())
}
