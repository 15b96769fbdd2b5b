//! `motorskill tball`: the robot experiment of Section 5.2 in simulation.
//! Imitation of a demonstrated swing, then eNAC with a block-diagonal Fisher
//! matrix until the ball flies far.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use motorskill_estimators::{EstimatorKind, Regularization, StepRule};
use motorskill_primitives::exploration::Exploration;
use motorskill_sim::learn::{IterationInfo, LearnConfig, Observer, learn};
use motorskill_sim::tball::{ARM7_URDF, TballConfig, TballSim};
use motorskill_sim::tball_task::TballTask;

use crate::log::foxglove::write_swing_scene;
use crate::log::{LogObserver, RunLog};
use crate::observers::{InterruptObserver, ProgressObserver, interrupt_flag};
use crate::settings::StepKind;
use crate::util::init_threads;

/// Arguments of `motorskill tball`.
#[derive(Debug, Args)]
pub struct TballArgs {
    /// Learning rollouts (trials) after imitation.
    #[arg(long, default_value_t = 300, allow_negative_numbers = true)]
    pub rollouts: usize,
    /// Rollouts per eNAC update (at least 11: one block of 10 weights + J0).
    #[arg(long, default_value_t = 15, allow_negative_numbers = true)]
    pub batch: usize,
    /// Exploration σ on the joint accelerations (rad/s²), one shared draw for all joints.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub sigma: f64,
    /// Update rule: kl (½ΔθᵀFΔθ = ε, Eq. 35) or fixed (θ ← θ + αw, Table 5).
    #[arg(long, value_enum, default_value_t = StepKind::Kl)]
    pub step: StepKind,
    /// KL bound ε (kl) or learning rate α (fixed) of each natural-gradient step.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub step_size: f64,
    /// Seed of every random stream (the first seed with --seeds).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub seed: u64,
    /// Learn from this many seeds (seed, seed+1, ...) and report the median
    /// distance curve.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seeds: usize,
    /// Write the distance-against-rollouts curve (median and range over the
    /// seeds) as tball_curve.{svg,png,csv} into DIR.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads, 0 = all cores (results do not depend on it).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub threads: usize,
    /// The arm's URDF (default: the bundled robots/arm7.urdf).
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// Physics time step in seconds (at most 1/240).
    #[arg(long, allow_negative_numbers = true)]
    pub physics_dt: Option<f64>,
    /// Rapier solver iterations per physics step (rapier's substeps; accuracy
    /// against speed) [default: 4].
    #[arg(long, allow_negative_numbers = true)]
    pub solver_iterations: Option<usize>,
    /// Write an MCAP log: learning channels, and the best swing as a Foxglove 3-D scene.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Print one JSON summary object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Keeps the θ with the longest noise-free distance seen.
struct BestSwing {
    theta: Vec<f64>,
    distance: f64,
    curve: Vec<(u64, f64)>,
}

impl Observer for BestSwing {
    fn observe(&mut self, info: &IterationInfo<'_>) -> ControlFlow<()> {
        let d = extra(info, "distance");
        self.curve.push((info.rollouts, d));
        if d > self.distance || self.theta.is_empty() {
            self.distance = d;
            self.theta = info.theta.to_vec();
        }
        ControlFlow::Continue(())
    }
}

fn extra(info: &IterationInfo<'_>, name: &str) -> f64 {
    info.extras
        .iter()
        .find(|(n, _)| *n == name)
        .map(|e| e.1)
        .unwrap_or(f64::NAN)
}

/// Builds the simulator from the arguments.
pub fn build_sim(args: &TballArgs) -> Result<TballSim> {
    let mut config = TballConfig::default();
    if let Some(dt) = args.physics_dt {
        config.physics_dt = dt;
    }
    if let Some(n) = args.solver_iterations {
        config.solver_iterations = n;
    }
    let sim = match &args.urdf {
        Some(path) => TballSim::from_urdf_file(path, config)?,
        None => TballSim::from_urdf_str(ARM7_URDF, config)?,
    };
    Ok(sim)
}

/// The outcome of one seed.
struct SeedRun {
    summary: serde_json::Value,
    curve: Vec<(u64, f64)>,
    interrupted: bool,
}

/// Runs `motorskill tball`.
pub fn run(args: &TballArgs) -> Result<()> {
    if args.rollouts == 0 {
        bail!("invalid --rollouts 0: at least one rollout is needed");
    }
    if args.seeds == 0 {
        bail!("invalid --seeds 0: at least one seed is needed");
    }
    if !(args.step_size.is_finite() && args.step_size > 0.0) {
        bail!(
            "invalid --step-size {}: must be finite and > 0",
            args.step_size
        );
    }
    let exploration = Exploration::white(args.sigma).context("invalid --sigma")?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create output directory {}", dir.display()))?;
        crate::output::check_writable(&dir.join("tball_curve.csv"))?;
    }
    let sim = build_sim(args)?;
    let task = TballTask::new(sim)?;
    let base = LearnConfig {
        estimator: EstimatorKind::Enac,
        rollouts_per_update: args.batch,
        budget: args.rollouts,
        exploration,
        step: match args.step {
            StepKind::Kl => StepRule::NaturalKl {
                epsilon: args.step_size,
            },
            StepKind::Fixed => StepRule::Fixed {
                alpha: args.step_size,
            },
        },
        seed: args.seed,
        pegasus: false,
        fd_delta: 1.0,
        regularization: Regularization::None,
        tv_segments: None,
    };
    base.validate(&task)?;
    let settings = serde_json::json!({
        "command": "tball",
        "settings": {
            "rollouts": args.rollouts, "batch": args.batch, "sigma": args.sigma,
            "step": args.step.name(), "step_size": args.step_size, "seed": args.seed, "seeds": args.seeds,
            "estimator": "enac (block-diagonal Fisher, one block per DOF)",
            "urdf": args.urdf.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "bundled robots/arm7.urdf".into()),
            "physics_dt": task.sim().config().physics_dt,
            "solver_iterations": task.sim().config().solver_iterations,
            "policy_dt": task.sim().config().policy_dt,
        }
    });
    let mut log = match &args.log {
        Some(path) => Some(RunLog::create(path, &settings, env!("CARGO_PKG_VERSION"))?),
        None => None,
    };
    init_threads(args.threads);
    let start = Instant::now();
    let imitation = task.swing(task.imitation_theta(), false)?;
    let interrupt = interrupt_flag();
    let mut runs = Vec::new();
    for i in 0..args.seeds {
        let seed = args.seed + i as u64;
        let config = LearnConfig {
            seed,
            ..base.clone()
        };
        let run_name = if args.seeds == 1 {
            String::new()
        } else {
            format!("seed{seed}")
        };
        let r = run_seed(&task, &config, args, &run_name, log.as_mut(), &interrupt)?;
        let stop = r.interrupted;
        runs.push(r);
        if stop {
            break;
        }
    }
    if let Some(l) = log {
        l.finish()?;
    }
    let elapsed = start.elapsed().as_secs_f64();
    let (xs, med, lo, hi) = median_curve(&runs);
    if let Some(dir) = &args.out {
        write_curve(dir, &xs, &med, &lo, &hi, runs.len())?;
    }
    let interrupted = runs.iter().any(|r| r.interrupted);
    let mut summary = if runs.len() == 1 {
        runs[0].summary.clone()
    } else {
        serde_json::json!({
            "seeds": runs.iter().map(|r| r.summary.clone()).collect::<Vec<_>>(),
            "median_curve": xs.iter().zip(&med).map(|(x, y)| serde_json::json!([x, y])).collect::<Vec<_>>(),
            "final_distance": med.last().copied().unwrap_or(f64::NAN),
            "rollouts": runs[0].summary["rollouts"].clone(),
        })
    };
    summary["imitation_distance"] = serde_json::json!(imitation.episode.distance);
    summary["imitation_hit"] = serde_json::json!(imitation.episode.hit);
    summary["imitation_tracking_rms"] = serde_json::json!(imitation.episode.tracking_rms);
    summary["imitation_tracking_max"] = serde_json::json!(imitation.episode.tracking_max);
    summary["elapsed_s"] = serde_json::json!(elapsed);
    if args.json {
        println!("{summary}");
    } else {
        println!(
            "imitation: {:.2} m ({}); after {} rollouts of eNAC: {:.2} m{} ({elapsed:.1} s)",
            imitation.episode.distance,
            if imitation.episode.hit {
                "hit"
            } else {
                "missed"
            },
            summary["rollouts"],
            summary["final_distance"].as_f64().unwrap_or(f64::NAN),
            if runs.len() > 1 {
                format!(" (median of {} seeds)", runs.len())
            } else {
                String::new()
            },
        );
    }
    if interrupted && interrupt.load(Ordering::SeqCst) {
        eprintln!("interrupted: kept what was learned; log finished");
        std::process::exit(130);
    }
    Ok(())
}

/// One learning run (one seed): eNAC from the imitation, best swing logged.
fn run_seed(
    task: &TballTask,
    config: &LearnConfig,
    args: &TballArgs,
    run_name: &str,
    mut log: Option<&mut RunLog>,
    interrupt: &Arc<std::sync::atomic::AtomicBool>,
) -> Result<SeedRun> {
    let label = format!("tball seed {}", config.seed);
    let mut progress = ProgressObserver::new(args.rollouts as u64, &label);
    let mut stop = InterruptObserver(Arc::clone(interrupt));
    let mut best = BestSwing {
        theta: Vec::new(),
        distance: f64::NEG_INFINITY,
        curve: Vec::new(),
    };
    let quiet = args.json;
    let mut echo = |info: &IterationInfo<'_>| {
        if !quiet {
            eprintln!(
                "seed {:3}  rollouts {:4}  distance {:6.2} m  return {:10.2}",
                config.seed,
                info.rollouts,
                extra(info, "distance"),
                info.noise_free_return
            );
        }
        ControlFlow::Continue(())
    };
    let (result, log_error) = {
        let mut log_obs = log.as_deref_mut().map(|l| {
            LogObserver::new(l, run_name).with_extras(|info| {
                info.extras
                    .iter()
                    .map(|(n, v)| (n.to_string(), *v))
                    .collect::<BTreeMap<_, _>>()
            })
        });
        let mut observers: Vec<&mut dyn Observer> =
            vec![&mut progress, &mut stop, &mut best, &mut echo];
        if let Some(o) = log_obs.as_mut() {
            observers.push(o);
        }
        let r = learn(task, config, &mut observers);
        (r, log_obs.and_then(|o| o.error))
    };
    progress.finish();
    if let Some(e) = log_error {
        return Err(e).context("writing the MCAP log failed");
    }
    let result = result?;
    let final_swing = task.swing(&result.theta, false)?;
    // The 3-D scene of the best swing, once (first seed) per log.
    if let Some(l) = log
        && (run_name.is_empty() || run_name == format!("seed{}", args.seed))
    {
        let best_swing = task.swing(&best.theta, true)?;
        if let Some(rec) = &best_swing.episode.recording {
            write_swing_scene(l, rec)?;
        }
    }
    let summary = serde_json::json!({
        "seed": config.seed,
        "final_distance": final_swing.episode.distance,
        "final_hit": final_swing.episode.hit,
        "best_distance": best.distance,
        "final_return": result.final_return,
        "rollouts": result.rollouts,
        "iterations": result.iterations,
        "steps": result.steps,
        "tracking_rms": final_swing.episode.tracking_rms,
        "tracking_max": final_swing.episode.tracking_max,
        "interrupted": result.stopped,
        "distance_curve": best.curve.iter().map(|(r, d)| serde_json::json!([r, d])).collect::<Vec<_>>(),
        "theta": result.theta,
    });
    Ok(SeedRun {
        summary,
        curve: best.curve,
        interrupted: result.stopped,
    })
}

/// Median, min and max of the noise-free distance over seeds at each rollout count.
fn median_curve(runs: &[SeedRun]) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = runs.iter().map(|r| r.curve.len()).min().unwrap_or(0);
    let (mut xs, mut med, mut lo, mut hi) = (vec![], vec![], vec![], vec![]);
    for i in 0..n {
        let mut v: Vec<f64> = runs.iter().map(|r| r.curve[i].1).collect();
        v.sort_by(f64::total_cmp);
        let m = if v.len() % 2 == 1 {
            v[v.len() / 2]
        } else {
            0.5 * (v[v.len() / 2 - 1] + v[v.len() / 2])
        };
        xs.push(runs[0].curve[i].0 as f64);
        med.push(m);
        lo.push(v[0]);
        hi.push(v[v.len() - 1]);
    }
    (xs, med, lo, hi)
}

fn write_curve(
    dir: &std::path::Path,
    xs: &[f64],
    med: &[f64],
    lo: &[f64],
    hi: &[f64],
    seeds: usize,
) -> Result<()> {
    use std::fmt::Write as _;
    let mut csv = String::from("rollouts,median_distance,min_distance,max_distance\n");
    for i in 0..xs.len() {
        writeln!(csv, "{},{},{},{}", xs[i], med[i], lo[i], hi[i])?;
    }
    crate::output::write_atomic(&dir.join("tball_curve.csv"), csv.as_bytes())?;
    let series = crate::plot::Series::new(
        format!("median of {seeds} seeds"),
        xs.to_vec(),
        med.to_vec(),
    )
    .with_band(lo.to_vec(), hi.to_vec());
    crate::plot::xy_plot(
        &dir.join("tball_curve"),
        "T-ball: noise-free distance during eNAC learning (band: min to max over seeds)",
        &crate::plot::Axes {
            x_label: "rollouts".into(),
            y_label: "distance p_x (m)".into(),
            x_log: false,
            y_log: false,
        },
        &[series],
    )?;
    Ok(())
}
