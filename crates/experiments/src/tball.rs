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
use motorskill_sim::tball_task::{SwingResult, TballTask};

use crate::observers::{InterruptObserver, ProgressObserver};
use motorskill_io::output::write_atomic;
use motorskill_log::foxglove::{SwingScene, write_swing_scene};
use motorskill_log::{LogObserver, RunLog};
use motorskill_plot::{Axes, Series, xy_plot};
use motorskill_sim::results::quantile;

/// Keeps the θ with the longest noise-free distance seen.
pub struct BestSwing {
    /// The best θ so far (empty before the first update).
    pub theta: Vec<f64>,
    /// Its noise-free distance, m.
    pub distance: f64,
    /// (rollouts, noise-free distance) at every update.
    pub curve: Vec<(u64, f64)>,
    /// (rollouts, noise-free return) at every update.
    pub return_curve: Vec<(u64, f64)>,
}

impl BestSwing {
    /// Nothing seen yet.
    pub fn new() -> Self {
        BestSwing {
            theta: Vec::new(),
            distance: f64::NEG_INFINITY,
            curve: Vec::new(),
            return_curve: Vec::new(),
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
        self.return_curve
            .push((info.rollouts, info.noise_free_return));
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
    /// Its scalars.
    pub outcome: SeedOutcome,
    /// (rollouts, noise-free distance) at every update.
    pub curve: Vec<(u64, f64)>,
    /// (rollouts, noise-free return) at every update.
    pub return_curve: Vec<(u64, f64)>,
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
            motorskill_io::stdio::err(&format!(
                "seed {:3}  rollouts {:4}  distance {:6.2} m  return {:10.2}",
                config.seed,
                info.rollouts,
                extra(info, "distance"),
                info.noise_free_return
            ));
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
        let guarded = crate::tball_methods::MissOnDivergence(task);
        let r = learn(&guarded, method, config, &mut observers);
        (r, log_obs.and_then(|o| o.error))
    };
    progress.finish();
    if let Some(e) = log_error {
        return Err(e).context("writing the MCAP log failed");
    }
    let result = result?;
    // A final swing whose physics diverges is a miss (distance 0), as during
    // learning ([`Episode::diverged_at`](motorskill_sim::tball::Episode::diverged_at)).
    let s = task.swing(&result.theta, false)?;
    let e = &s.episode;
    let diverged = e.diverged_at.is_some();
    let outcome = SeedOutcome {
        seed: config.seed,
        final_distance: e.distance,
        final_hit: e.hit,
        best_distance: best.distance,
        final_return: result.final_return,
        rollouts: result.rollouts,
        iterations: result.iterations,
        steps: result.steps,
        tracking_rms: e.tracking_rms,
        tracking_max: e.tracking_max,
        speed_ratio: e.speed_ratio,
        effort_ratio: e.effort_ratio,
        effort_demand: e.effort_demand,
        position_excess: e.position_excess,
        interrupted: result.stopped,
        final_diverged: diverged,
    };
    Ok(SeedRun::new(
        outcome,
        best.curve,
        best.return_curve,
        result.theta,
    ))
}

/// The scalars of one seed's outcome, exactly (a shard keeps them, see
/// [`tball_shard`](crate::tball_shard)); [`SeedRun::summary`] is their JSON
/// with the curve and θ.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SeedOutcome {
    /// The seed.
    pub seed: u64,
    /// Noise-free distance of the final θ, m (0 if its swing diverged).
    pub final_distance: f64,
    /// Whether the final swing hit the ball.
    pub final_hit: bool,
    /// Longest noise-free distance seen, m.
    pub best_distance: f64,
    /// Noise-free return of the final θ.
    pub final_return: f64,
    /// Learning rollouts.
    pub rollouts: u64,
    /// Updates.
    pub iterations: u64,
    /// Simulation steps.
    pub steps: u64,
    /// RMS tracking error of the final swing, rad.
    pub tracking_rms: f64,
    /// Largest tracking error of the final swing, rad.
    pub tracking_max: f64,
    /// Largest joint speed of the final swing over its limit (≤ 1: enforced).
    pub speed_ratio: f64,
    /// Largest applied joint torque of the final swing over its effort limit, gravity
    /// compensation included (≤ 1: enforced).
    #[serde(default)]
    pub effort_ratio: f64,
    /// Largest torque the controller demanded in the final swing over the effort limit
    /// (before the clamp).
    #[serde(default)]
    pub effort_demand: f64,
    /// Largest excursion of a joint of the final swing beyond its position limit, rad.
    #[serde(default)]
    pub position_excess: f64,
    /// Whether a signal stopped the seed.
    pub interrupted: bool,
    /// Whether the final swing's physics diverged.
    pub final_diverged: bool,
}

impl SeedRun {
    /// The run of `outcome`, with its curves and final θ.
    pub fn new(
        outcome: SeedOutcome,
        curve: Vec<(u64, f64)>,
        return_curve: Vec<(u64, f64)>,
        theta: Vec<f64>,
    ) -> Self {
        let o = &outcome;
        let mut summary = serde_json::json!({
            "seed": o.seed,
            "final_distance": o.final_distance,
            "final_hit": o.final_hit,
            "best_distance": o.best_distance,
            "final_return": o.final_return,
            "rollouts": o.rollouts,
            "iterations": o.iterations,
            "steps": o.steps,
            "tracking_rms": o.tracking_rms,
            "tracking_max": o.tracking_max,
            "speed_ratio": o.speed_ratio,
            "effort_ratio": o.effort_ratio,
            "effort_demand": o.effort_demand,
            "position_excess": o.position_excess,
            "interrupted": o.interrupted,
            "distance_curve": curve.iter().map(|(r, d)| serde_json::json!([r, d])).collect::<Vec<_>>(),
            "theta": theta,
        });
        if o.final_diverged {
            summary["final_diverged"] = serde_json::json!(true);
        }
        SeedRun {
            interrupted: o.interrupted,
            summary,
            outcome,
            curve,
            return_curve,
            theta,
        }
    }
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
/// ([`motorskill_log::foxglove::swing`]) the imitated swing from 0 s of the
/// movement clock (with the URDF on `/robot_description`) and the learned
/// swing `learned_theta` (the final θ of the
/// first seed, whose distance the summary reports as `final_distance`) from the
/// next whole second at least [`SWING_GAP_S`] after the imitated ball
/// landed. Each swing runs the whole episode and then the ball's flight
/// until it lands. Returns the movement-clock start (s) of the learned
/// swing.
///
/// The learned swing is labelled `final` (`final, seed S` when the log holds
/// several seeds, `seed` set): it is the final θ, not the best one seen.
pub fn write_swing_scenes(
    log: &mut RunLog,
    task: &TballTask,
    learned_theta: &[f64],
    seed: Option<u64>,
) -> Result<f64> {
    let (name, media_type) = urdf_attachment(task);
    log.attach(&name, media_type, task.sim().urdf().as_bytes())?;
    let imitated = task.swing(task.imitation_theta(), true)?;
    let mut start = 0.0;
    if let Some(rec) = &imitated.episode.recording {
        let how = SwingScene {
            label: "imitated",
            start,
            urdf: Some(task.sim().urdf()),
        };
        let end = write_swing_scene(log, rec, &how)?;
        start = (end + SWING_GAP_S).ceil();
    }
    let learned = task.swing(learned_theta, true)?;
    if let Some(rec) = &learned.episode.recording {
        let label = match seed {
            Some(seed) => format!("final, seed {seed}"),
            None => "final".to_string(),
        };
        let how = SwingScene {
            label: &label,
            start,
            urdf: None,
        };
        write_swing_scene(log, rec, &how)?;
    }
    Ok(start)
}

/// The imitated swing's outcome, as the summary reports it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Imitation {
    /// Noise-free distance, m.
    pub distance: f64,
    /// Whether it hit the ball.
    pub hit: bool,
    /// RMS tracking error, rad.
    pub tracking_rms: f64,
    /// Largest tracking error, rad.
    pub tracking_max: f64,
}

impl Imitation {
    /// The outcome of the imitated swing `swing`.
    pub fn of(swing: &SwingResult) -> Self {
        Imitation {
            distance: swing.episode.distance,
            hit: swing.episode.hit,
            tracking_rms: swing.episode.tracking_rms,
            tracking_max: swing.episode.tracking_max,
        }
    }
}

/// The summary of a whole run: one seed's own, or every seed's with the
/// median curve; then the imitation's swing, the time and whether a signal
/// stopped the run as a whole (each seed has its own flag).
pub fn summary_of(
    runs: &[SeedRun],
    distance: &QuartileCurve,
    imitation: &Imitation,
    elapsed: f64,
    interrupted: bool,
) -> serde_json::Value {
    let mut summary = if runs.len() == 1 {
        runs[0].summary.clone()
    } else {
        serde_json::json!({
            "seeds": runs.iter().map(|r| r.summary.clone()).collect::<Vec<_>>(),
            "median_curve": distance.x.iter().zip(&distance.median).map(|(x, y)| serde_json::json!([x, y])).collect::<Vec<_>>(),
            "final_distance": distance.median.last().copied().unwrap_or(f64::NAN),
            "rollouts": runs[0].summary["rollouts"].clone(),
        })
    };
    summary["imitation_distance"] = serde_json::json!(imitation.distance);
    summary["imitation_hit"] = serde_json::json!(imitation.hit);
    summary["imitation_tracking_rms"] = serde_json::json!(imitation.tracking_rms);
    summary["imitation_tracking_max"] = serde_json::json!(imitation.tracking_max);
    summary["elapsed_s"] = serde_json::json!(elapsed);
    summary["interrupted"] = serde_json::json!(interrupted);
    summary
}

/// The one-line summary `tball` prints without `--json`.
pub fn summary_line(
    summary: &serde_json::Value,
    imitation: &Imitation,
    method: &str,
    seeds_run: usize,
    elapsed: f64,
) -> String {
    format!(
        "imitation: {:.2} m ({}); after {} rollouts of {}: {:.2} m{} ({elapsed:.1} s)",
        imitation.distance,
        if imitation.hit { "hit" } else { "missed" },
        summary["rollouts"],
        method,
        summary["final_distance"].as_f64().unwrap_or(f64::NAN),
        if seeds_run > 1 {
            format!(" (median of {seeds_run} seeds)")
        } else {
            String::new()
        },
    )
}

/// Writes the curves ([`write_curves`]) into a staging folder inside `dir`
/// and moves them into place in one step
/// ([`install_files`](motorskill_io::install::install_files)); an
/// interrupted run (`partial`) keeps the files of an earlier run and writes
/// its own beside them as `NAME.partial.EXT`.
pub fn install_curves(
    dir: &std::path::Path,
    distance: &QuartileCurve,
    ret: &QuartileCurve,
    seeds: usize,
    method: &str,
    partial: bool,
) -> Result<()> {
    install_with(dir, partial, |staging| {
        write_curves(staging, distance, ret, seeds, method)
    })
}

/// Runs `write` on a staging folder inside `dir`, then moves the files it
/// wrote into `dir` in one step (beside earlier ones as `.partial` with
/// `partial`).
pub fn install_with(
    dir: &std::path::Path,
    partial: bool,
    write: impl FnOnce(&std::path::Path) -> Result<()>,
) -> Result<()> {
    let staging = tempfile::Builder::new()
        .prefix(".motorskill-tball-")
        .tempdir_in(dir)
        .map_err(|e| {
            anyhow::anyhow!(
                "cannot write to output directory {}: {}",
                dir.display(),
                motorskill_io::output::io_reason(&e)
            )
        })?;
    let token = motorskill_io::signals::register_cleanup(staging.path());
    let result = (|| -> Result<()> {
        write(staging.path())?;
        let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(staging.path())?
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        motorskill_io::install::install_files(
            dir,
            &files,
            partial,
            &[],
            &staging.path().join(".replaced"),
        )
    })();
    motorskill_io::signals::forget_cleanup(token);
    result
}

/// Median and quartiles over the seeds of one quantity at each rollout
/// count (as far as every seed's curve reaches).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct QuartileCurve {
    /// Rollouts.
    pub x: Vec<f64>,
    /// Median over the seeds.
    pub median: Vec<f64>,
    /// First quartile (25 %, linear interpolation).
    pub q1: Vec<f64>,
    /// Third quartile (75 %).
    pub q3: Vec<f64>,
}

impl QuartileCurve {
    /// Median and quartiles of `curves` (one (rollouts, value) curve per
    /// seed) point by point; the x values are the first curve's.
    pub fn of(curves: &[&[(u64, f64)]]) -> Self {
        let n = curves.iter().map(|c| c.len()).min().unwrap_or(0);
        let mut out = QuartileCurve::default();
        for i in 0..n {
            let mut v: Vec<f64> = curves.iter().map(|c| c[i].1).collect();
            v.sort_by(f64::total_cmp);
            out.x.push(curves[0][i].0 as f64);
            out.median.push(quantile(&v, 0.5));
            out.q1.push(quantile(&v, 0.25));
            out.q3.push(quantile(&v, 0.75));
        }
        out
    }

    /// The median as a plot series with the inter-quartile band.
    pub fn series(&self, name: impl Into<String>) -> Series {
        Series::new(name, self.x.clone(), self.median.clone())
            .with_band(self.q1.clone(), self.q3.clone())
    }
}

/// The distance and return curves of the seeds: median and quartiles.
pub fn seed_curves(runs: &[SeedRun]) -> (QuartileCurve, QuartileCurve) {
    let d: Vec<&[(u64, f64)]> = runs.iter().map(|r| r.curve.as_slice()).collect();
    let j: Vec<&[(u64, f64)]> = runs.iter().map(|r| r.return_curve.as_slice()).collect();
    (QuartileCurve::of(&d), QuartileCurve::of(&j))
}

/// Writes `tball_curve.csv` and the figures `tball_curve` (distance) and
/// `tball_return` (return; SVG and PNG each) into `dir`: the median over the
/// seeds against rollouts with its inter-quartile band.
pub fn write_curves(
    dir: &std::path::Path,
    distance: &QuartileCurve,
    ret: &QuartileCurve,
    seeds: usize,
    method: &str,
) -> Result<()> {
    let mut csv = String::from(
        "rollouts,median_distance,q1_distance,q3_distance,median_return,q1_return,q3_return\n",
    );
    for i in 0..distance.x.len().min(ret.x.len()) {
        writeln!(
            csv,
            "{},{},{},{},{},{},{}",
            distance.x[i],
            distance.median[i],
            distance.q1[i],
            distance.q3[i],
            ret.median[i],
            ret.q1[i],
            ret.q3[i]
        )?;
    }
    write_atomic(&dir.join("tball_curve.csv"), csv.as_bytes())?;
    let name = format!("median of {seeds} seeds");
    let band = if seeds > 1 { ", band: IQR" } else { "" };
    for (stem, what, y_label, curve) in [
        ("tball_curve", "distance", "distance p_x (m)", distance),
        (
            "tball_return",
            "return",
            "return (Eq. 53, mean over DOFs)",
            ret,
        ),
    ] {
        xy_plot(
            &dir.join(stem),
            &format!("T-ball {what} ({method}{band})"),
            &Axes {
                x_label: "rollouts".into(),
                y_label: y_label.into(),
                x_log: false,
                y_log: false,
            },
            &[curve.series(name.clone())],
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_band_is_the_inter_quartile_range() {
        // Five seeds with values 1..=5 at both points (in scrambled order).
        let seeds: Vec<Vec<(u64, f64)>> = [3.0, 1.0, 5.0, 2.0, 4.0]
            .iter()
            .map(|&v| vec![(15, v), (30, 10.0 * v)])
            .collect();
        let refs: Vec<&[(u64, f64)]> = seeds.iter().map(|c| c.as_slice()).collect();
        let q = QuartileCurve::of(&refs);
        assert_eq!(q.x, [15.0, 30.0]);
        assert_eq!(q.median, [3.0, 30.0]);
        assert_eq!(q.q1, [2.0, 20.0]);
        assert_eq!(q.q3, [4.0, 40.0]);
        let s = q.series("m");
        let band = s.band.unwrap();
        assert_eq!((band.lower, band.upper), (q.q1.clone(), q.q3.clone()));
    }

    /// A swing that diverges is a miss in the final evaluation and in the log's scenes
    /// (issue #20: the final swing of `--log` was re-simulated with recording, diverged
    /// after the hit the unrecorded run had scored, and the error ended the run, exit 2):
    /// the scenes are written, the swing's distance is 0 and its extras say `diverged`.
    #[test]
    fn a_diverging_final_swing_is_a_logged_miss() {
        use motorskill_estimators::learn::Task as _;
        use motorskill_sim::tball::{ARM7_URDF, TballConfig, TballSim};
        let sim = TballSim::from_urdf_str(ARM7_URDF, TballConfig::default()).unwrap();
        let task = TballTask::new(sim).unwrap().with_divergence_after(300);
        let theta = task.imitation_theta().to_vec();
        let s = task.swing(&theta, true).unwrap();
        assert_eq!(s.episode.distance, 0.0);
        assert!(s.episode.diverged_at.is_some());
        let (_, _, extras) = task.evaluate_with_extras(&theta).unwrap();
        assert!(extras.contains(&("diverged", 1.0)), "{extras:?}");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.mcap");
        let mut log = RunLog::create(&path, &serde_json::json!({"command": "test"}), "0").unwrap();
        write_swing_scenes(&mut log, &task, &theta, None).unwrap();
        log.finish().unwrap();
        assert!(std::fs::metadata(&path).unwrap().len() > 0);
    }

    #[test]
    fn the_curves_are_written_as_csv_and_figures() {
        let dir = tempfile::tempdir().unwrap();
        let c = QuartileCurve {
            x: vec![15.0, 30.0],
            median: vec![1.0, 2.0],
            q1: vec![0.5, 1.5],
            q3: vec![1.5, 2.5],
        };
        write_curves(dir.path(), &c, &c, 4, "enac").unwrap();
        for f in [
            "tball_curve.csv",
            "tball_curve.svg",
            "tball_curve.png",
            "tball_return.svg",
            "tball_return.png",
        ] {
            let len = std::fs::metadata(dir.path().join(f)).unwrap().len();
            assert!(len > 0, "{f} empty");
        }
        let csv = std::fs::read_to_string(dir.path().join("tball_curve.csv")).unwrap();
        assert!(csv.starts_with("rollouts,median_distance,q1_distance,q3_distance,"));
        assert_eq!(csv.lines().nth(2).unwrap(), "30,2,1.5,2.5,2,1.5,2.5");
    }
}
