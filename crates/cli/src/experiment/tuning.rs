//! The grid search of `motorskill compare` (see "Tuning" in
//! [`compare`](super::compare)): per configuration, each exploration σ and
//! step rule, decades of the step size, extensions beyond an edge, then the
//! two half-decade neighbours of the best decade, scored on the tuning seeds.

use anyhow::Result;
use motorskill_estimators::EstimatorKind;
use motorskill_estimators::learn::MethodKind;
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{PolicyKind, TaskKind};
use rayon::prelude::*;

use super::runs::{
    Choice, CompareOptions, Config, Outcome, Progress, run_one, run_settings, task_of,
};
use crate::settings::{StepKind, step_kinds};
use motorskill_sim::results::quantile;

/// First tuning seed; evaluation seeds are 0, 1, …, so they never meet.
pub const TUNING_SEED_BASE: u64 = 1000;
/// Exploration σ values tried by the search when `--sigma` is not given (the
/// paper tuned "all other settings" per algorithm, Section 5.1); the first is
/// the untuned default.
pub const SIGMA_GRID: [f64; 3] = [1.0, 0.3, 0.1];
/// Floor of the gap inside the tuning score's logarithm.
const SCORE_FLOOR: f64 = 1e-15;

/// Decades the grid may be extended by, beyond either edge, in total.
const MAX_EXTENSIONS: usize = 3;

/// Rollouts per update M tried in the third stage beside the paper's
/// default M = 15 (2× and 4×).
pub const BATCH_GRID: [usize; 2] = [30, 60];

/// The M of the third stage for a method: [`BATCH_GRID`] for the paper's
/// five, 2× and 4× its default of 4 for pgpe; none for cmaes, pibb and power,
/// whose only tuned setting is σ0.
pub fn batch_grid(method: MethodKind) -> Vec<usize> {
    match method {
        MethodKind::Paper(_) => BATCH_GRID.to_vec(),
        MethodKind::Pgpe => vec![8, 16],
        MethodKind::Cmaes | MethodKind::Pibb | MethodKind::Power | MethodKind::More => Vec::new(),
    }
}

/// The step rules the search tunes a method with: those of
/// [`step_kinds`] for the paper's methods; none for the parameter-space
/// methods, whose line is σ0 (pgpe's learning rate is dimensionless, Sehnke
/// et al.'s normalised update, and stays at its default).
pub fn tuned_rules(method: MethodKind) -> &'static [StepKind] {
    if method.is_paper() {
        step_kinds(method)
    } else {
        &[]
    }
}

/// The quantity a line of the search varies: the step size of a step rule
/// (at a fixed σ), or, for the methods without a step rule (cmaes, pibb,
/// power), the initial exploration σ0 itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// α (fixed) or ε (KL) of the rule.
    Step(StepKind),
    /// The initial exploration σ0 in parameter space.
    Sigma0,
}

/// The grid of the first stage (exact decimal values).
pub fn coarse_grid(axis: Axis) -> Vec<f64> {
    let exps = match axis {
        Axis::Step(StepKind::Fixed) => -7..=-1,
        Axis::Step(StepKind::Kl) => -1..=2,
        Axis::Sigma0 => -2..=1,
    };
    exps.map(|e| format!("1e{e}").parse().unwrap_or(f64::NAN))
        .collect()
}

/// Hard limits (decade exponents) of the grid of an axis.
pub fn grid_limits(axis: Axis) -> (i32, i32) {
    match axis {
        Axis::Step(StepKind::Fixed) => (-10, 2),
        Axis::Step(StepKind::Kl) => (-3, 6),
        Axis::Sigma0 => (-5, 3),
    }
}

/// The next decade beyond the grid's edge if the best of `tried` (finite
/// score) lies on that edge, within [`grid_limits`].
pub fn extension(axis: Axis, tried: &[(f64, f64)]) -> Option<f64> {
    let (best, score) = best_of(tried);
    if !score.is_finite() {
        return None;
    }
    let exp = |x: f64| x.log10().round() as i32;
    let lo = tried.iter().map(|t| exp(t.0)).min()?;
    let hi = tried.iter().map(|t| exp(t.0)).max()?;
    let (min, max) = grid_limits(axis);
    let e = exp(best);
    let next = if e == hi && hi < max {
        hi + 1
    } else if e == lo && lo > min {
        lo - 1
    } else {
        return None;
    };
    format!("1e{next}").parse().ok()
}

/// The two refinements 3·10^(k−1) and 3·10^k around 10^k.
pub fn refine(best: f64) -> Vec<f64> {
    let k = best.log10().round() as i32;
    [k - 1, k]
        .iter()
        .map(|e| format!("3e{e}").parse().unwrap_or(f64::NAN))
        .collect()
}

/// A tuned exploration σ, step rule and size with its score.
#[derive(Debug, Clone)]
pub(super) struct Tuned {
    /// The winner.
    pub(super) choice: Choice,
    /// Its score.
    pub(super) score: f64,
    /// Every grid point tried: (choice, score).
    pub(super) tried: Vec<(Choice, f64)>,
}

/// Median of the tuning scores of one grid point (+∞ if any run diverged).
pub(super) fn grid_score(outcomes: &[Outcome]) -> f64 {
    if outcomes.iter().any(|o| o.diverged) {
        return f64::INFINITY;
    }
    let mut s: Vec<f64> = outcomes.iter().map(Outcome::score).collect();
    s.sort_by(f64::total_cmp);
    quantile(&s, 0.5)
}

impl Outcome {
    /// Tuning score: log₁₀ of the final gap at the tuning budget (the
    /// performance a user of `learn` gets at that budget); +∞ when diverged.
    fn score(&self) -> f64 {
        if self.diverged || self.records.is_empty() {
            return f64::INFINITY;
        }
        self.final_gap().max(SCORE_FLOOR).log10()
    }
}

/// Best (lowest score, then smallest step) of the grid points.
pub fn best_of(tried: &[(f64, f64)]) -> (f64, f64) {
    let mut best = tried[0];
    for &(x, s) in &tried[1..] {
        if s < best.1 || (s == best.1 && x < best.0) {
            best = (x, s);
        }
    }
    best
}
/// One line of the search: a configuration, with one exploration σ and one
/// of its step rules (the line varies the step size), or, for a method
/// without a step rule, the line of its σ0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Arm {
    /// The configuration.
    pub(super) cfg: Config,
    /// σ of the line (unused on the σ0 axis).
    pub(super) sigma: f64,
    /// What the line varies.
    pub(super) axis: Axis,
}

impl Arm {
    /// The choice at `x` on this line, with M = `batch` (`None`: default).
    pub(super) fn choice(&self, x: f64, batch: Option<usize>) -> Choice {
        match self.axis {
            Axis::Step(step) => Choice {
                sigma: self.sigma,
                step: Some(step),
                step_size: Some(x),
                batch,
            },
            Axis::Sigma0 => Choice {
                sigma: x,
                step: None,
                step_size: None,
                batch,
            },
        }
    }
}

/// Evaluates choices on the tuning seeds, in parallel.
pub(super) fn evaluate_grid(
    opts: &CompareOptions,
    tasks: &[(PolicyKind, TaskKind, BenchmarkTask)],
    points: &[(Config, Choice)],
    budget: usize,
    progress: &Progress,
) -> Result<Vec<f64>> {
    let jobs: Vec<(usize, u64)> = (0..points.len())
        .flat_map(|i| (0..opts.tune_seeds as u64).map(move |s| (i, TUNING_SEED_BASE + s)))
        .collect();
    let outcomes: Vec<Result<Outcome>> = jobs
        .par_iter()
        .map(|&(i, seed)| {
            let (cfg, choice) = points[i];
            let settings = run_settings(opts, cfg, Some(choice), seed, budget)?;
            run_one(task_of(tasks, cfg), &settings, progress)
        })
        .collect();
    let mut per_point: Vec<Vec<Outcome>> = vec![Vec::new(); points.len()];
    for (&(i, _), o) in jobs.iter().zip(outcomes) {
        per_point[i].push(o?);
    }
    Ok(per_point.iter().map(|o| grid_score(o)).collect())
}

/// The exploration σ values the search tries for a method with a step
/// rule: `--sigma` if given, else [`SIGMA_GRID`]; only the first for `fd`,
/// whose rollouts do not explore (Section 5.1).
pub(super) fn sigma_grid(opts: &CompareOptions, method: MethodKind) -> Vec<f64> {
    match opts.sigma {
        Some(s) => vec![s],
        None if method == MethodKind::Paper(EstimatorKind::Fd) => SIGMA_GRID[..1].to_vec(),
        None => SIGMA_GRID.to_vec(),
    }
}

/// Every line of the search, in a fixed order: per configuration, each σ
/// and step rule, or the σ0 line of a method without a step rule.
pub(super) fn arms_of(opts: &CompareOptions, configs: &[Config]) -> Vec<Arm> {
    let mut arms = Vec::new();
    for c in configs {
        let rules = tuned_rules(c.method);
        if rules.is_empty() {
            arms.push(Arm {
                cfg: *c,
                sigma: f64::NAN,
                axis: Axis::Sigma0,
            });
            continue;
        }
        for sigma in sigma_grid(opts, c.method) {
            for &step in rules {
                arms.push(Arm {
                    cfg: *c,
                    sigma,
                    axis: Axis::Step(step),
                });
            }
        }
    }
    arms
}

/// The first-stage points of the lines: the coarse grid, or `--sigma` alone
/// on a σ0 line.
pub(super) fn first_points(opts: &CompareOptions, arm: &Arm) -> Vec<f64> {
    match (arm.axis, opts.sigma) {
        (Axis::Sigma0, Some(s)) => vec![s],
        (axis, _) => coarse_grid(axis),
    }
}

/// The three-stage grid search of every configuration. Stage 1: each line's
/// decades (extended beyond an edge that holds the best, within
/// [`grid_limits`]); stage 2: the half-decade neighbours of each line's best
/// decade; the best (σ, rule, size) or σ0 wins (ties: the σ listed first in
/// [`SIGMA_GRID`], then the rule listed first by
/// [`crate::settings::step_kinds`], then the smaller size). Stage 3, without
/// `--batch`: the winner with each M of [`batch_grid`]; a larger M wins
/// only with a strictly better score.
pub(super) fn tune(
    opts: &CompareOptions,
    tasks: &[(PolicyKind, TaskKind, BenchmarkTask)],
    configs: &[Config],
    budget: usize,
    progress: &Progress,
) -> Result<Vec<Tuned>> {
    let arms = arms_of(opts, configs);
    let fixed_sigma = |a: &Arm| a.axis == Axis::Sigma0 && opts.sigma.is_some();
    // Stage 1: decades.
    let mut points: Vec<(usize, f64)> = Vec::new();
    for (i, a) in arms.iter().enumerate() {
        points.extend(first_points(opts, a).into_iter().map(|x| (i, x)));
    }
    let mut tried: Vec<Vec<(f64, f64)>> = vec![Vec::new(); arms.len()];
    let run = |points: &[(usize, f64)], tried: &mut Vec<Vec<(f64, f64)>>| -> Result<()> {
        let grid: Vec<(Config, Choice)> = points
            .iter()
            .map(|&(i, x)| (arms[i].cfg, arms[i].choice(x, opts.batch)))
            .collect();
        let scores = evaluate_grid(opts, tasks, &grid, budget, progress)?;
        for (&(i, x), s) in points.iter().zip(scores) {
            tried[i].push((x, s));
        }
        Ok(())
    };
    run(&points, &mut tried)?;
    // Stage 1b: while the best decade is at an edge of the grid, extend the
    // grid by one decade beyond that edge (within hard limits).
    for _ in 0..MAX_EXTENSIONS {
        let more: Vec<(usize, f64)> = arms
            .iter()
            .enumerate()
            .filter(|(_, a)| !fixed_sigma(a))
            .filter_map(|(i, a)| extension(a.axis, &tried[i]).map(|x| (i, x)))
            .collect();
        if more.is_empty() {
            break;
        }
        run(&more, &mut tried)?;
    }
    // Stage 2: the half-decade neighbours of each best decade.
    let mut points2 = Vec::new();
    for (i, _) in arms.iter().enumerate().filter(|(_, a)| !fixed_sigma(a)) {
        let (best, _) = best_of(&tried[i]);
        points2.extend(refine(best).into_iter().map(|x| (i, x)));
    }
    run(&points2, &mut tried)?;
    let mut out: Vec<Tuned> = configs
        .iter()
        .map(|c| {
            let mut out: Option<Tuned> = None;
            let mut all = Vec::new();
            for (a, t) in arms.iter().zip(&tried).filter(|(a, _)| a.cfg == *c) {
                let (x, score) = best_of(t);
                let mut pts: Vec<(Choice, f64)> = t
                    .iter()
                    .map(|&(x, s)| (a.choice(x, opts.batch), s))
                    .collect();
                pts.sort_by(|p, q| {
                    p.0.step_size
                        .unwrap_or(p.0.sigma)
                        .total_cmp(&q.0.step_size.unwrap_or(q.0.sigma))
                });
                all.extend(pts);
                if out.as_ref().is_none_or(|o| score < o.score) {
                    out = Some(Tuned {
                        choice: a.choice(x, opts.batch),
                        score,
                        tried: Vec::new(),
                    });
                }
            }
            let mut out = out.expect("every configuration has a line");
            out.tried = all;
            out
        })
        .collect();
    // Stage 3: M.
    if opts.batch.is_none() {
        let mut points3: Vec<(usize, Config, Choice)> = Vec::new();
        for (i, (c, t)) in configs.iter().zip(&out).enumerate() {
            if !t.score.is_finite() {
                continue;
            }
            for m in batch_grid(c.method) {
                points3.push((
                    i,
                    *c,
                    Choice {
                        batch: Some(m),
                        ..t.choice
                    },
                ));
            }
        }
        let grid: Vec<(Config, Choice)> = points3.iter().map(|p| (p.1, p.2)).collect();
        let scores = evaluate_grid(opts, tasks, &grid, budget, progress)?;
        for ((i, _, choice), score) in points3.into_iter().zip(scores) {
            let t = &mut out[i];
            t.tried.push((choice, score));
            if score < t.score {
                t.choice = choice;
                t.score = score;
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn grids_are_exact_decimals() {
        assert_eq!(
            coarse_grid(Axis::Step(StepKind::Kl)),
            vec![0.1, 1.0, 10.0, 100.0]
        );
        assert_eq!(coarse_grid(Axis::Step(StepKind::Fixed)).len(), 7);
        assert_eq!(coarse_grid(Axis::Step(StepKind::Fixed))[0], 1e-7);
        assert_eq!(coarse_grid(Axis::Sigma0), vec![0.01, 0.1, 1.0, 10.0]);
        assert_eq!(refine(1e-3), vec![3e-4, 3e-3]);
        assert_eq!(refine(100.0), vec![30.0, 300.0]);
    }

    #[test]
    fn grid_extends_beyond_an_edge_only() {
        let t = [(0.1, 1.0), (1.0, 0.5), (10.0, 0.2), (100.0, 0.1)];
        assert_eq!(extension(Axis::Step(StepKind::Kl), &t), Some(1000.0));
        let t = [(0.1, 1.0), (1.0, 0.0), (10.0, 0.2)];
        assert_eq!(extension(Axis::Step(StepKind::Kl), &t), None);
        let t = [(1e-3, -1.0), (1e-2, 0.2)];
        assert_eq!(
            extension(Axis::Step(StepKind::Kl), &t),
            None,
            "at the hard limit"
        );
        let t = [(1e-7, -1.0), (1e-6, 0.2)];
        assert_eq!(extension(Axis::Step(StepKind::Fixed), &t), Some(1e-8));
        let t = [(1e-7, f64::INFINITY), (1e-6, f64::INFINITY)];
        assert_eq!(extension(Axis::Step(StepKind::Fixed), &t), None);
    }

    #[test]
    fn best_prefers_low_score_then_small_step() {
        let t = [
            (1.0, 2.0),
            (0.1, -1.0),
            (10.0, -1.0),
            (100.0, f64::INFINITY),
        ];
        assert_eq!(best_of(&t), (0.1, -1.0));
    }
}
