//! `motorskill plot FILE.mcap [--out DIR]`: the figures of an existing log.
//!
//! * A `compare` log (runs `{policy}/{task}/{estimator}/seed{n}`, see
//!   `motorskill_experiments::compare`) gives Fig. 4 (`fig4_learning_curves`: median
//!   normalised gap against rollouts, log-log, inter-quartile band, one panel
//!   per (representation, task), the paper's five methods), beside it
//!   `fig4b_parameter_space` (the same for cmaes, pibb, power and pgpe, with
//!   the paper's eNAC as the reference) when the log has them, and Figs. 2/3 (`fig2_reach_{dmp,spline}`,
//!   `fig3_via_{dmp,spline}`: position, velocity and acceleration of θ0, the
//!   analytic optimum, the exact θ*, the best learned run and fd's
//!   median-seed run).
//! * A `learn` log (one run, the plain topics) gives `learn_curve` (gap, or
//!   the return where the gap is unknown, against rollouts) and
//!   `learn_movement` (the learned movement, with θ0, the analytic optimum and
//!   θ* when the log's configuration names a benchmark).
//!
//! Each figure is written as SVG and PNG, atomically.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use motorskill_estimators::learn::MethodKind;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};

use super::figures::{learning_curves, movement_plot, xy_plot};
use super::series::{Axes, MovementSeries, Panel, Series};
use motorskill_log::{IterationRecord, LogContents, RunContents, TrajectoryRecord, read_log};
use motorskill_sim::results::DIVERGED_GAP;
use motorskill_sim::results::quantile;

/// Reads the log `file` and writes its figures into `out` (created if
/// missing); returns their paths (see the [module documentation](self)).
pub fn plot_log(file: &Path, out: &Path) -> Result<Vec<PathBuf>> {
    let contents = read_log(file)?;
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    figures_from_log(&contents, out).with_context(|| format!("cannot plot {}", file.display()))
}

/// One learning run of a compare log.
struct CompareRun<'a> {
    policy: &'a str,
    task: &'a str,
    estimator: &'a str,
    seed: u64,
    run: &'a RunContents,
    diverged: bool,
}

impl CompareRun<'_> {
    fn final_gap(&self) -> f64 {
        if self.diverged {
            return f64::INFINITY;
        }
        self.run.iterations.last().map_or(f64::INFINITY, |r| r.gap)
    }
}

/// Writes the figures of a log into `dir` and returns their paths (see the
/// [module documentation](self)).
pub fn figures_from_log(contents: &LogContents, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut runs = Vec::new();
    for (name, run) in &contents.runs {
        let parts: Vec<&str> = name.split('/').collect();
        // A run a signal stopped (an unfinished configuration of an
        // interrupted comparison) is in the log but in no figure.
        let stopped = contents.config["runs"][name.as_str()]["interrupted"].as_bool() == Some(true);
        if let [policy, task, estimator, seed] = parts[..]
            && let Some(seed) = seed.strip_prefix("seed").and_then(|s| s.parse().ok())
            && !stopped
        {
            let diverged = contents.config["runs"][name.as_str()]["diverged"]
                .as_bool()
                .unwrap_or_else(|| {
                    run.iterations
                        .last()
                        .is_none_or(|r| !(r.gap.is_finite() && r.gap <= DIVERGED_GAP))
                });
            runs.push(CompareRun {
                policy,
                task,
                estimator,
                seed,
                run,
                diverged,
            });
        }
    }
    if !runs.is_empty() {
        return compare_figures(contents, &runs, dir);
    }
    match contents.main_run() {
        Some(run) if !run.iterations.is_empty() || run.trajectory.is_some() => {
            learn_figures(contents, run, dir)
        }
        _ => bail!("the log holds no learning run (neither a learn nor a compare log)"),
    }
}

/// Panel order of Fig. 4: (a) spline reach, (b) dmp reach, (c) spline via, (d) dmp via.
const PANELS: [(&str, &str); 4] = [
    ("spline", "reach"),
    ("dmp", "reach"),
    ("spline", "via"),
    ("dmp", "via"),
];

fn compare_figures(
    contents: &LogContents,
    runs: &[CompareRun<'_>],
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let methods = methods_of(contents, runs);
    // The runs of each panel (policy, task) that has any.
    let by_panel: Vec<(&str, &str, Vec<&CompareRun<'_>>)> = PANELS
        .iter()
        .map(|&(p, t)| {
            let here = runs
                .iter()
                .filter(|r| r.policy == p && r.task == t)
                .collect();
            (p, t, here)
        })
        .filter(|(_, _, here): &(_, _, Vec<_>)| !here.is_empty())
        .collect();
    // Fig. 4 holds the paper's five; the parameter-space methods get their
    // own figure beside it, with the paper's eNAC as the reference.
    let is_paper = |m: &str| m.parse::<MethodKind>().is_ok_and(MethodKind::is_paper);
    let paper: Vec<&String> = methods.iter().filter(|m| is_paper(m)).collect();
    let mut others: Vec<&String> = methods.iter().filter(|m| !is_paper(m)).collect();
    let panels_of = |chosen: &[&String]| -> Vec<Panel> {
        by_panel
            .iter()
            .map(|(p, t, here)| {
                let mut series = Vec::new();
                for e in chosen {
                    let mut of_e: Vec<&CompareRun<'_>> = here
                        .iter()
                        .copied()
                        .filter(|r| r.estimator == e.as_str())
                        .collect();
                    if of_e.is_empty() {
                        continue;
                    }
                    of_e.sort_by_key(|r| r.seed);
                    series.push(median_series(e, &of_e));
                }
                Panel {
                    title: format!("{p}, {t}"),
                    series,
                }
            })
            .collect()
    };
    if !paper.is_empty() {
        files.extend(learning_curves(
            &dir.join("fig4_learning_curves"),
            "Fig. 4: median normalised gap (band: inter-quartile range)",
            &panels_of(&paper),
        )?);
    }
    if !others.is_empty() {
        if let Some(enac) = paper.iter().find(|m| m.as_str() == "enac") {
            others.push(enac);
        }
        files.extend(learning_curves(
            &dir.join("fig4b_parameter_space"),
            "Parameter-space methods beside the paper's eNAC: median normalised gap (band: IQR)",
            &panels_of(&others),
        )?);
    }

    for &(p, t, ref here) in &by_panel {
        files.extend(movement_figure(contents, dir, p, t, here)?);
    }
    Ok(files)
}

/// The methods of a compare log, in the order of its configuration, else
/// by name (logs written before the parameter-space methods name them
/// `estimators`).
fn methods_of(contents: &LogContents, runs: &[CompareRun<'_>]) -> Vec<String> {
    let listed = if contents.config["methods"].is_array() {
        &contents.config["methods"]
    } else {
        &contents.config["estimators"]
    };
    let mut methods: Vec<String> = listed
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    for r in runs {
        if !methods.iter().any(|e| e == r.estimator) {
            methods.push(r.estimator.to_string());
        }
    }
    methods
}

/// Fig. 2 or 3 of one panel (policy `p`, task `t`): the reference movements,
/// the best learned run and the median-seed finite-difference run.
fn movement_figure(
    contents: &LogContents,
    dir: &Path,
    p: &str,
    t: &str,
    here: &[&CompareRun<'_>],
) -> Result<Vec<PathBuf>> {
    let mut curves = Vec::new();
    let reference = |what: &str| {
        contents
            .run(&format!("{p}/{t}/{what}"))
            .and_then(|r| r.trajectory.as_ref())
    };
    for (what, label) in [
        ("initial", "initial θ0"),
        ("analytic", "analytic optimum"),
        ("optimum", "exact θ*"),
    ] {
        if let Some(tr) = reference(what) {
            curves.push(movement_series(label, tr));
        }
    }
    // Best learned: lowest final gap among the non-fd runs.
    let best = here
        .iter()
        .filter(|r| r.estimator != "fd" && !r.diverged && r.run.trajectory.is_some())
        .min_by(|a, b| a.final_gap().total_cmp(&b.final_gap()));
    if let (Some(b), Some(tr)) = (best, best.and_then(|b| b.run.trajectory.as_ref())) {
        curves.push(movement_series(
            &format!(
                "best learned ({}, seed {}, gap {:.1e})",
                b.estimator,
                b.seed,
                b.final_gap()
            ),
            tr,
        ));
    }
    // Finite differences: the median-seed run (lower median).
    let mut fd: Vec<&CompareRun<'_>> = here
        .iter()
        .copied()
        .filter(|r| r.estimator == "fd")
        .collect();
    fd.sort_by(|a, b| {
        a.final_gap()
            .total_cmp(&b.final_gap())
            .then(a.seed.cmp(&b.seed))
    });
    if let Some(m) = fd.get((fd.len().max(1) - 1) / 2)
        && let Some(tr) = m.run.trajectory.as_ref()
    {
        curves.push(movement_series(
            &format!(
                "finite differences (median seed {}, gap {:.1e})",
                m.seed,
                m.final_gap()
            ),
            tr,
        ));
    }
    let (fig, task_title) = if t == "via" {
        ("fig3", "via point")
    } else {
        ("fig2", "reach")
    };
    let repr = if p == "dmp" {
        "motor primitive"
    } else {
        "splines"
    };
    Ok(movement_plot(
        &dir.join(format!("{fig}_{t}_{p}")),
        &format!(
            "{}: {task_title} task, {repr}",
            if fig == "fig3" { "Fig. 3" } else { "Fig. 2" }
        ),
        &curves,
    )?)
}

/// Median and inter-quartile band over seeds at every update; updates after a
/// run diverged count as +∞.
fn median_series(name: &str, runs: &[&CompareRun<'_>]) -> Series {
    let runs: Vec<(&[IterationRecord], bool)> = runs
        .iter()
        .map(|r| (r.run.iterations.as_slice(), r.diverged))
        .collect();
    let points = gap_quartiles(&runs);
    let xs = points.iter().map(|p| p.rollouts as f64).collect();
    let med = points.iter().map(|p| p.median).collect();
    let lo = points.iter().map(|p| p.q25).collect();
    let hi = points.iter().map(|p| p.q75).collect();
    Series::new(name, xs, med).with_band(lo, hi)
}

/// One point of a median learning curve over seeds (Fig. 4; also the
/// `/median/...` channels of a compare log).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapQuartiles {
    /// Update index (iteration) of the point.
    pub iteration: u64,
    /// Rollouts used by then (of the longest run).
    pub rollouts: u64,
    /// Lower quartile of the gap.
    pub q25: f64,
    /// Median of the gap.
    pub median: f64,
    /// Upper quartile of the gap.
    pub q75: f64,
    /// Runs that count as +∞ at this point (diverged, or ended before it).
    pub failed: usize,
}

/// Median and quartiles of the normalised gap over runs `(iterations,
/// diverged)` at every update of the longest run, in rollout order. A run
/// counts as +∞ where it has no record, at its last record if it diverged,
/// and where its gap is NaN.
pub fn gap_quartiles(runs: &[(&[IterationRecord], bool)]) -> Vec<GapQuartiles> {
    let n_iter = runs.iter().map(|r| r.0.len()).max().unwrap_or(0);
    let Some(longest) = runs.iter().find(|r| r.0.len() == n_iter).map(|r| r.0) else {
        return Vec::new();
    };
    // Rollouts of every update, from the longest run.
    let mut x: BTreeMap<u64, (u64, Vec<f64>)> = BTreeMap::new();
    for (i, rec) in longest.iter().enumerate() {
        let vals: Vec<f64> = runs
            .iter()
            .map(|&(iterations, diverged)| match iterations.get(i) {
                Some(it) if !(diverged && i + 1 == iterations.len()) => {
                    if it.gap.is_nan() {
                        f64::INFINITY
                    } else {
                        it.gap
                    }
                }
                _ => f64::INFINITY,
            })
            .collect();
        x.insert(rec.rollouts, (i as u64, vals));
    }
    x.into_iter()
        .map(|(rollouts, (iteration, mut v))| {
            v.sort_by(f64::total_cmp);
            GapQuartiles {
                iteration,
                rollouts,
                q25: quantile(&v, 0.25),
                median: quantile(&v, 0.5),
                q75: quantile(&v, 0.75),
                failed: v.iter().filter(|g| g.is_infinite()).count(),
            }
        })
        .collect()
}

fn movement_series(name: &str, tr: &TrajectoryRecord) -> MovementSeries {
    MovementSeries {
        name: name.to_string(),
        t: tr.t.clone(),
        q: tr.q.clone(),
        qd: tr.qd.clone(),
        qdd: tr.qdd.clone(),
    }
}

fn learn_figures(contents: &LogContents, run: &RunContents, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let policy: Option<PolicyKind> = contents.config["policy"]
        .as_str()
        .and_then(|s| s.parse().ok());
    let task: Option<TaskKind> = contents.config["task"]
        .as_str()
        .and_then(|s| s.parse().ok());
    let estimator = contents.config["estimator"].as_str().unwrap_or("learned");
    let what = match (policy, task) {
        (Some(p), Some(t)) => format!("{estimator}, {p}, {t}"),
        _ => estimator.to_string(),
    };
    if !run.iterations.is_empty() {
        let x: Vec<f64> = run.iterations.iter().map(|r| r.rollouts as f64).collect();
        let has_gap = run.iterations.iter().any(|r| r.gap.is_finite());
        let (y, label, y_log): (Vec<f64>, &str, bool) = if has_gap {
            (
                run.iterations.iter().map(|r| r.gap).collect(),
                "normalised gap",
                true,
            )
        } else {
            (
                run.iterations.iter().map(|r| r.noise_free_return).collect(),
                "noise-free return",
                false,
            )
        };
        files.extend(xy_plot(
            &dir.join("learn_curve"),
            &format!("Learning curve ({what})"),
            &Axes {
                x_label: "rollouts".into(),
                y_label: label.into(),
                x_log: true,
                y_log,
            },
            &[Series::new(estimator, x, y)],
        )?);
    }
    let mut curves = Vec::new();
    if let (Some(p), Some(t)) = (policy, task) {
        let bench = Benchmark::new(p, t)?;
        let opt = bench.optimum()?;
        curves.push(movement_series(
            "initial θ0",
            &TrajectoryRecord::from_movement(&bench.movement(&opt.theta0)?),
        ));
        curves.push(movement_series(
            "analytic optimum",
            &TrajectoryRecord::from_movement(&bench.analytic_movement()),
        ));
        curves.push(movement_series(
            "exact θ*",
            &TrajectoryRecord::from_movement(&bench.movement(&opt.theta_star)?),
        ));
    }
    if let Some(tr) = &run.trajectory {
        curves.push(movement_series(&format!("learned ({estimator})"), tr));
    }
    if run.trajectory.is_some() {
        files.extend(movement_plot(
            &dir.join("learn_movement"),
            &format!("Movement ({what})"),
            &curves,
        )?);
    }
    if files.is_empty() {
        bail!("the log's run has neither iterations nor a trajectory");
    }
    Ok(files)
}
