//! The grid search of `motorskill compare` (see "Tuning" in
//! [`compare`](super::compare)): per configuration, each exploration σ and
//! step rule, decades of the step size, extensions beyond an edge, then the
//! two half-decade neighbours of the best decade, scored on the tuning seeds.

use anyhow::Result;
use motorskill_estimators::EstimatorKind;
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{PolicyKind, TaskKind};
use rayon::prelude::*;

use super::runs::{
    Choice, CompareOptions, Config, Outcome, Progress, run_one, run_settings, task_of,
};
use crate::settings::{StepKind, step_kinds};
use crate::util::quantile;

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

/// The step-size grid of the first stage (exact decimal values).
pub fn coarse_grid(step: StepKind) -> Vec<f64> {
    let exps = match step {
        StepKind::Fixed => -7..=-1,
        StepKind::Kl => -1..=2,
    };
    exps.map(|e| format!("1e{e}").parse().unwrap_or(f64::NAN))
        .collect()
}

/// Hard limits (decade exponents) of the grid of a step rule.
pub fn grid_limits(step: StepKind) -> (i32, i32) {
    match step {
        StepKind::Fixed => (-10, 2),
        StepKind::Kl => (-3, 6),
    }
}

/// The next decade beyond the grid's edge if the best of `tried` (finite
/// score) lies on that edge, within [`grid_limits`].
pub fn extension(step: StepKind, tried: &[(f64, f64)]) -> Option<f64> {
    let (best, score) = best_of(tried);
    if !score.is_finite() {
        return None;
    }
    let exp = |x: f64| x.log10().round() as i32;
    let lo = tried.iter().map(|t| exp(t.0)).min()?;
    let hi = tried.iter().map(|t| exp(t.0)).max()?;
    let (min, max) = grid_limits(step);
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
/// One line of the search: a configuration with one exploration σ and one
/// of its step rules.
pub(super) type Arm = (Config, f64, StepKind);

/// Evaluates grid points (arm, step size) on the tuning seeds, in parallel.
pub(super) fn evaluate_grid(
    opts: &CompareOptions,
    tasks: &[(PolicyKind, TaskKind, BenchmarkTask)],
    points: &[(Arm, f64)],
    budget: usize,
    progress: &Progress,
) -> Result<Vec<f64>> {
    let jobs: Vec<(usize, u64)> = (0..points.len())
        .flat_map(|i| (0..opts.tune_seeds as u64).map(move |s| (i, TUNING_SEED_BASE + s)))
        .collect();
    let outcomes: Vec<Result<Outcome>> = jobs
        .par_iter()
        .map(|&(i, seed)| {
            let ((cfg, sigma, step), step_size) = points[i];
            let task = task_of(tasks, cfg);
            let choice = Choice {
                sigma,
                step,
                step_size,
            };
            let settings = run_settings(opts, cfg, Some(choice), seed, budget)?;
            run_one(task, &settings, progress)
        })
        .collect();
    let mut per_point: Vec<Vec<Outcome>> = vec![Vec::new(); points.len()];
    for (&(i, _), o) in jobs.iter().zip(outcomes) {
        per_point[i].push(o?);
    }
    Ok(per_point.iter().map(|o| grid_score(o)).collect())
}
/// The exploration σ values the search tries: `--sigma` if given, else
/// [`SIGMA_GRID`]; only the first for `fd`, whose rollouts do not explore
/// (Section 5.1).
pub(super) fn sigma_grid(opts: &CompareOptions, estimator: EstimatorKind) -> Vec<f64> {
    match opts.sigma {
        Some(s) => vec![s],
        None if estimator == EstimatorKind::Fd => SIGMA_GRID[..1].to_vec(),
        None => SIGMA_GRID.to_vec(),
    }
}

/// Every (configuration, σ, step rule) the search tries, in a fixed order.
pub(super) fn arms_of(opts: &CompareOptions, configs: &[Config]) -> Vec<Arm> {
    let mut arms = Vec::new();
    for c in configs {
        for sigma in sigma_grid(opts, c.estimator) {
            for &step in step_kinds(c.estimator) {
                arms.push((*c, sigma, step));
            }
        }
    }
    arms
}

/// The two-stage grid search of every configuration, over each σ and each
/// of its step rules; the best (σ, rule, size) wins (ties: the σ listed first
/// in [`SIGMA_GRID`], then the rule listed first by
/// [`crate::settings::step_kinds`], then the smaller size).
pub(super) fn tune(
    opts: &CompareOptions,
    tasks: &[(PolicyKind, TaskKind, BenchmarkTask)],
    configs: &[Config],
    budget: usize,
    progress: &Progress,
) -> Result<Vec<Tuned>> {
    let arms = arms_of(opts, configs);
    // Stage 1: decades.
    let mut points = Vec::new();
    for a in &arms {
        for x in coarse_grid(a.2) {
            points.push((*a, x));
        }
    }
    let scores = evaluate_grid(opts, tasks, &points, budget, progress)?;
    let mut tried: Vec<Vec<(f64, f64)>> = vec![Vec::new(); arms.len()];
    let record = |tried: &mut Vec<Vec<(f64, f64)>>, points: &[(Arm, f64)], scores: &[f64]| {
        for ((a, x), s) in points.iter().zip(scores) {
            let i = arms.iter().position(|b| b == a).unwrap_or(0);
            tried[i].push((*x, *s));
        }
    };
    record(&mut tried, &points, &scores);
    // Stage 1b: while the best decade is at an edge of the grid, extend the
    // grid by one decade beyond that edge (within hard limits).
    for _ in 0..MAX_EXTENSIONS {
        let mut more = Vec::new();
        for (a, t) in arms.iter().zip(&tried) {
            if let Some(x) = extension(a.2, t) {
                more.push((*a, x));
            }
        }
        if more.is_empty() {
            break;
        }
        let scores = evaluate_grid(opts, tasks, &more, budget, progress)?;
        record(&mut tried, &more, &scores);
    }
    // Stage 2: the half-decade neighbours of each best decade.
    let mut points2 = Vec::new();
    for (a, t) in arms.iter().zip(&tried) {
        let (best, _) = best_of(t);
        for x in refine(best) {
            points2.push((*a, x));
        }
    }
    let scores2 = evaluate_grid(opts, tasks, &points2, budget, progress)?;
    record(&mut tried, &points2, &scores2);
    Ok(configs
        .iter()
        .map(|c| {
            let mut out: Option<Tuned> = None;
            let mut all = Vec::new();
            for (a, t) in arms.iter().zip(&tried).filter(|(a, _)| a.0 == *c) {
                let (step_size, score) = best_of(t);
                let choice = |step_size| Choice {
                    sigma: a.1,
                    step: a.2,
                    step_size,
                };
                let mut pts: Vec<(Choice, f64)> = t.iter().map(|&(x, s)| (choice(x), s)).collect();
                pts.sort_by(|p, q| p.0.step_size.total_cmp(&q.0.step_size));
                all.extend(pts);
                if out.as_ref().is_none_or(|o| score < o.score) {
                    out = Some(Tuned {
                        choice: choice(step_size),
                        score,
                        tried: Vec::new(),
                    });
                }
            }
            let mut out = out.expect("every configuration has a step rule");
            out.tried = all;
            out
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn grids_are_exact_decimals() {
        assert_eq!(coarse_grid(StepKind::Kl), vec![0.1, 1.0, 10.0, 100.0]);
        assert_eq!(coarse_grid(StepKind::Fixed).len(), 7);
        assert_eq!(coarse_grid(StepKind::Fixed)[0], 1e-7);
        assert_eq!(refine(1e-3), vec![3e-4, 3e-3]);
        assert_eq!(refine(100.0), vec![30.0, 300.0]);
    }

    #[test]
    fn grid_extends_beyond_an_edge_only() {
        let t = [(0.1, 1.0), (1.0, 0.5), (10.0, 0.2), (100.0, 0.1)];
        assert_eq!(extension(StepKind::Kl, &t), Some(1000.0));
        let t = [(0.1, 1.0), (1.0, 0.0), (10.0, 0.2)];
        assert_eq!(extension(StepKind::Kl, &t), None);
        let t = [(1e-3, -1.0), (1e-2, 0.2)];
        assert_eq!(extension(StepKind::Kl, &t), None, "at the hard limit");
        let t = [(1e-7, -1.0), (1e-6, 0.2)];
        assert_eq!(extension(StepKind::Fixed, &t), Some(1e-8));
        let t = [(1e-7, f64::INFINITY), (1e-6, f64::INFINITY)];
        assert_eq!(extension(StepKind::Fixed, &t), None);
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
