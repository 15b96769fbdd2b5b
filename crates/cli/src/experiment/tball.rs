//! The T-ball experiment of Section 5.2 (`motorskill tball`): one eNAC run
//! per seed from the imitated swing, keeping the best swing, and the median
//! distance curve over the seeds.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::sync::Arc;

use anyhow::{Context, Result};
use motorskill_estimators::learn::{IterationInfo, LearnConfig, Method, Observer, learn};
use motorskill_sim::tball::DEFAULT_URDF;
use motorskill_sim::tball_task::TballTask;

use crate::log::foxglove::{SwingScene, write_swing_scene};
use crate::log::{LogObserver, RunLog};
use crate::observers::{InterruptObserver, ProgressObserver};
use crate::output::write_atomic;
use crate::plot::{Axes, Series, xy_plot};

/// Keeps the θ with the longest noise-free distance seen.
pub struct BestSwing {
    /// The best θ so far (empty before the first update).
    pub theta: Vec<f64>,
    /// Its noise-free distance, m.
    pub distance: f64,
    /// (rollouts, noise-free distance) at every update.
    pub curve: Vec<(u64, f64)>,
}

impl BestSwing {
    /// Nothing seen yet.
    pub fn new() -> Self {
        BestSwing {
            theta: Vec::new(),
            distance: f64::NEG_INFINITY,
            curve: Vec::new(),
        }
    }
}

impl Default for BestSwing {
    fn default() -> Self {
        Self::new()
    }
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

/// The named extra scalar of an update (NaN if absent).
pub fn extra(info: &IterationInfo<'_>, name: &str) -> f64 {
    info.extras
        .iter()
        .find(|(n, _)| *n == name)
        .map(|e| e.1)
        .unwrap_or(f64::NAN)
}

/// The outcome of one seed.
pub struct SeedRun {
    /// The JSON summary of the seed.
    pub summary: serde_json::Value,
    /// (rollouts, noise-free distance) at every update.
    pub curve: Vec<(u64, f64)>,
    /// Whether the run was stopped early.
    pub interrupted: bool,
    /// The final θ (whose swing the summary reports as `final_distance`).
    pub theta: Vec<f64>,
}

/// How one seed's run reports: to the log, to stderr.
#[derive(Debug, Clone, Copy)]
pub struct SeedReport<'a> {
    /// No per-update echo on stderr.
    pub quiet: bool,
    /// The log's run (`""` for a single seed).
    pub run_name: &'a str,
}

/// One learning run (one seed) of `method` from the imitation, keeping the
/// best swing, its updates logged to `log` (the 3-D scenes are written by
/// [`write_swing_scenes`] once all seeds have learned). Unless
/// `report.quiet`, every update is echoed on stderr.
pub fn run_seed(
    task: &TballTask,
    method: &mut dyn Method,
    config: &LearnConfig,
    report: SeedReport<'_>,
    log: Option<&mut RunLog>,
    interrupt: &Arc<std::sync::atomic::AtomicBool>,
) -> Result<SeedRun> {
    let SeedReport { quiet, run_name } = report;
    let label = format!("tball seed {}", config.seed);
    let mut progress = ProgressObserver::new(config.budget as u64, &label);
    let mut stop = InterruptObserver(Arc::clone(interrupt));
    let mut best = BestSwing::new();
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
        let mut log_obs = log.map(|l| {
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
        let r = learn(task, method, config, &mut observers);
        (r, log_obs.and_then(|o| o.error))
    };
    progress.finish();
    if let Some(e) = log_error {
        return Err(e).context("writing the MCAP log failed");
    }
    let result = result?;
    let final_swing = task.swing(&result.theta, false)?;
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
        theta: result.theta,
    })
}

/// Name and media type of the URDF attached to a T-ball log.
pub fn urdf_attachment(task: &TballTask) -> (String, &'static str) {
    let name = task
        .sim()
        .urdf_path()
        .and_then(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| DEFAULT_URDF.to_string());
    (name, "application/xml")
}

/// Gap (s) on the movement clock between the landing of the imitated ball
/// and the start of the learned swing (rounded up to a whole second).
pub const SWING_GAP_S: f64 = 1.0;

/// Writes the T-ball scene of a log: the URDF as an attachment, then on
/// `/tf`, `/scene`, `/joint_states` and `/joint_states/desired`
/// ([`crate::log::foxglove::swing`]) the imitated swing from 0 s of the
/// movement clock and the learned swing `learned_theta` (the final θ of the
/// first seed, whose distance the summary reports as `final_distance`) from the
/// next whole second at least [`SWING_GAP_S`] after the imitated ball
/// landed. Each swing runs the whole episode and then the ball's flight
/// until it lands. Returns the movement-clock start (s) of the learned
/// swing.
pub fn write_swing_scenes(
    log: &mut RunLog,
    task: &TballTask,
    learned_theta: &[f64],
) -> Result<f64> {
    let (name, media_type) = urdf_attachment(task);
    log.attach(&name, media_type, task.sim().urdf().as_bytes())?;
    let imitated = task.swing(task.imitation_theta(), true)?;
    let mut start = 0.0;
    if let Some(rec) = &imitated.episode.recording {
        let how = SwingScene {
            label: "imitated",
            start,
        };
        let end = write_swing_scene(log, rec, &how)?;
        start = (end + SWING_GAP_S).ceil();
    }
    let learned = task.swing(learned_theta, true)?;
    if let Some(rec) = &learned.episode.recording {
        let how = SwingScene {
            label: "learned",
            start,
        };
        write_swing_scene(log, rec, &how)?;
    }
    Ok(start)
}

/// Median, min and max of the noise-free distance over seeds at each rollout count.
pub fn median_curve(runs: &[SeedRun]) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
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

/// Writes `tball_curve.csv` and the figure `tball_curve` (SVG and PNG) into
/// `dir`: the median distance against rollouts with its min-to-max band.
pub fn write_curve(
    dir: &std::path::Path,
    xs: &[f64],
    med: &[f64],
    lo: &[f64],
    hi: &[f64],
    seeds: usize,
) -> Result<()> {
    let mut csv = String::from("rollouts,median_distance,min_distance,max_distance\n");
    for i in 0..xs.len() {
        writeln!(csv, "{},{},{},{}", xs[i], med[i], lo[i], hi[i])?;
    }
    write_atomic(&dir.join("tball_curve.csv"), csv.as_bytes())?;
    let series = Series::new(
        format!("median of {seeds} seeds"),
        xs.to_vec(),
        med.to_vec(),
    )
    .with_band(lo.to_vec(), hi.to_vec());
    xy_plot(
        &dir.join("tball_curve"),
        "T-ball: noise-free distance during eNAC learning (band: min to max over seeds)",
        &Axes {
            x_label: "rollouts".into(),
            y_label: "distance p_x (m)".into(),
            x_log: false,
            y_log: false,
        },
        &[series],
    )?;
    Ok(())
}
