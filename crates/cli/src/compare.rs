//! `motorskill compare`: the comparison of Section 5.1 (Figs. 2–4).
//!
//! Five estimators (`fd`, `reinforce`, `gpomdp`, `enac`, `enac-tv`) learn
//! both tasks (reach, Eq. 51; via point, Eq. 52) with both representations
//! (DMP, splines), each from `--seeds` seeds (0, 1, …) with a budget of
//! `--rollouts` rollouts.
//!
//! # Tuning
//! The paper chose each learning rate "manually … to maximize the performance
//! while not destabilizing the gradient descent", and "all other settings were
//! optimized in order to make each of these algorithms as good as possible"
//! (Section 5.1). Here a built-in grid search does it, per (policy, task,
//! estimator), on tuning seeds 1000, 1001, … that are disjoint from the
//! evaluation seeds, over
//!
//! * the exploration σ ∈ [`SIGMA_GRID`] (unless `--sigma` fixes it; `fd` does
//!   not explore and keeps the first);
//! * the step rule: a fixed learning rate α for every estimator (Eq. 11,
//!   Table 1; for eNAC θ ← θ + αw, Table 5), and for the natural estimators
//!   also the KL bound ε of Eq. 35;
//! * its size: α on 10⁻⁷ … 10⁻¹ by decades, ε on 0.1 … 100 by decades; where
//!   the best decade lies on an edge, the grid is extended by one decade
//!   beyond it (up to three times, within 10⁻¹⁰ … 10² for α and 10⁻³ … 10⁶
//!   for ε); then the two neighbours 3·10^(k−1) and 3·10^k of the best
//!   decade 10^k are tried.
//!
//! The score of a point is the median over the tuning seeds of log₁₀ of the
//! final gap at the tuning budget (`--tune-rollouts`, default the 1000
//! rollouts of `learn`, whose defaults this search sets); lower is better. A
//! point that diverges on any tuning seed (non-finite parameters or return,
//! or a gap above [`DIVERGED_GAP`]) fails outright. Ties go to the earlier σ
//! of the grid, then the rule listed first, then the smaller size.
//!
//! # Outputs (into `--out DIR`)
//! `results.csv`, `results.md` (also printed on stdout), `compare.mcap` (the
//! full log: metadata `config` with the whole comparison's settings, tuning
//! and per-run outcome; runs `{policy}/{task}/{estimator}/seed{n}` with the
//! iteration channel and the final movement; runs
//! `{policy}/{task}/{initial,analytic,optimum}` with the reference movements),
//! `tuning.rs` (the tuned table in the format
//! of `crates/cli/src/tuning.rs`), and the figures
//! `fig4_learning_curves`, `fig2_reach_{dmp,spline}` and
//! `fig3_via_{dmp,spline}` (SVG and PNG), drawn from the log by
//! [`crate::plot::figures_from_log`], exactly as `motorskill plot` does.
//! Everything is written into a hidden staging directory inside `DIR` and
//! moved into place only when complete.
//!
//! # Reproducibility
//! Runs are spread over threads with rayon; every run is seeded, and results
//! are gathered in a fixed order, so all outputs are the same for any
//! `--threads`.

use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use motorskill_estimators::EstimatorKind;
use motorskill_sim::benchmark::{Benchmark, Movement, PolicyKind, TaskKind};
use motorskill_sim::learn::{BenchmarkTask, IterationInfo, LearnError, learn};
use rayon::prelude::*;
use serde_json::{Value, json};

use crate::constants::{DIVERGED_GAP, THRESHOLDS};
use crate::log::{IterationRecord, RunLog, TrajectoryRecord};
use crate::output::write_atomic;
use crate::settings::{PartialSettings, RunSettings, StepKind, parse_policy, parse_task};
use crate::util::quantile;

/// First tuning seed; evaluation seeds are 0, 1, …, so they never meet.
pub const TUNING_SEED_BASE: u64 = 1000;
/// Exploration σ values tried by the search when `--sigma` is not given (the
/// paper tuned "all other settings" per algorithm, Section 5.1); the first is
/// the untuned default.
pub const SIGMA_GRID: [f64; 3] = [1.0, 0.3, 0.1];
/// Floor of the gap inside the tuning score's logarithm.
const SCORE_FLOOR: f64 = 1e-15;

/// Arguments of `motorskill compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Evaluation seeds per configuration (seeds 0..S).
    #[arg(long, default_value_t = 10, allow_negative_numbers = true)]
    pub seeds: usize,
    /// Rollout budget of every run.
    #[arg(long, default_value_t = 10_000, allow_negative_numbers = true)]
    pub rollouts: usize,
    /// Rollouts per update M (default: as `learn`).
    #[arg(long, allow_negative_numbers = true)]
    pub batch: Option<usize>,
    /// Exploration σ on the accelerations [default: the tuning searches 1,
    /// 0.3 and 0.1 per estimator; with --tune-seeds 0, the tuned table].
    #[arg(long, allow_negative_numbers = true)]
    pub sigma: Option<f64>,
    /// Exploration correlation ρ ∈ [0, 1) (default 0, white noise).
    #[arg(long, allow_negative_numbers = true)]
    pub rho: Option<f64>,
    /// Perturbation size δ of fd (default: as `learn`).
    #[arg(long, allow_negative_numbers = true)]
    pub fd_delta: Option<f64>,
    /// Reuse the same random numbers every update (PEGASUS, Section 5.1).
    #[arg(long)]
    pub pegasus: bool,
    /// Worker threads (0 = all cores). Does not change results.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub threads: usize,
    /// Representations to compare (comma-separated).
    #[arg(long, value_delimiter = ',', value_parser = parse_policy, default_values = ["dmp", "spline"])]
    pub policies: Vec<PolicyKind>,
    /// Tasks to compare (comma-separated).
    #[arg(long, value_delimiter = ',', value_parser = parse_task, default_values = ["reach", "via"])]
    pub tasks: Vec<TaskKind>,
    /// Estimators to compare (comma-separated).
    #[arg(long, value_delimiter = ',', value_parser = parse_estimator,
          default_values = ["fd", "reinforce", "gpomdp", "enac", "enac-tv"])]
    pub estimators: Vec<EstimatorKind>,
    /// Tuning seeds of the step-size grid search (seeds 1000..1000+N); 0
    /// skips the search and uses the built-in tuned table of `learn`.
    #[arg(long, default_value_t = 10, allow_negative_numbers = true)]
    pub tune_seeds: usize,
    /// Rollout budget of the tuning runs [default: 1000, the budget of `learn`,
    /// whose defaults this search sets]. The score is the final gap at it.
    #[arg(long, allow_negative_numbers = true)]
    pub tune_rollouts: Option<usize>,
}

fn parse_estimator(s: &str) -> Result<EstimatorKind, String> {
    s.parse()
        .map_err(|e: motorskill_estimators::ParseEstimatorKindError| e.to_string())
}

/// One configuration: a representation, a task and an estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Config {
    policy: PolicyKind,
    task: TaskKind,
    estimator: EstimatorKind,
}

impl Config {
    fn name(&self) -> String {
        format!("{}/{}/{}", self.policy, self.task, self.estimator)
    }
}

/// The outcome of one learning run.
#[derive(Debug, Clone)]
struct Outcome {
    /// Iteration records (with θ), iteration 0 first.
    records: Vec<IterationRecord>,
    /// Whether it diverged.
    diverged: bool,
    /// Learning rollouts used.
    rollouts: u64,
}

impl Outcome {
    fn final_gap(&self) -> f64 {
        if self.diverged {
            return f64::INFINITY;
        }
        self.records.last().map_or(f64::INFINITY, |r| r.gap)
    }

    /// Tuning score: log₁₀ of the final gap at the tuning budget (the
    /// performance a user of `learn` gets at that budget); +∞ when diverged.
    fn score(&self) -> f64 {
        if self.diverged || self.records.is_empty() {
            return f64::INFINITY;
        }
        self.final_gap().max(SCORE_FLOOR).log10()
    }
}

/// Resolved settings of one run.
fn run_settings(
    args: &CompareArgs,
    cfg: Config,
    choice: Option<Choice>,
    seed: u64,
    budget: usize,
) -> Result<RunSettings> {
    let partial = PartialSettings {
        policy: Some(cfg.policy),
        task: Some(cfg.task),
        estimator: Some(cfg.estimator.name().to_string()),
        batch: args.batch,
        rollouts: Some(budget),
        sigma: choice.map(|c| c.sigma).or(args.sigma),
        rho: args.rho,
        step: choice.map(|c| c.step),
        step_size: choice.map(|c| c.step_size),
        seed: Some(seed),
        pegasus: Some(args.pegasus),
        fd_delta: args.fd_delta,
        ..PartialSettings::default()
    };
    RunSettings::resolve(&partial).with_context(|| format!("invalid settings for {}", cfg.name()))
}

/// Runs one learning run, collecting its iteration records.
fn run_one(task: &BenchmarkTask, settings: &RunSettings, progress: &Progress) -> Result<Outcome> {
    let config = settings.learn_config()?;
    let mut records: Vec<IterationRecord> = Vec::new();
    let mut blown_up = false;
    let mut last_rollouts = 0;
    let mut observer = |info: &IterationInfo<'_>| {
        let gap = info.gap.unwrap_or(f64::NAN);
        records.push(IterationRecord {
            iteration: info.iteration,
            rollouts: info.rollouts,
            steps: info.steps,
            noise_free_return: info.noise_free_return,
            gap,
            gradient_norm: info.gradient_norm,
            step_size: info.step_size,
            theta: info.theta.to_vec(),
            extras: Default::default(),
        });
        progress.add(info.rollouts - last_rollouts);
        last_rollouts = info.rollouts;
        if !(gap.is_finite() && gap <= DIVERGED_GAP) {
            blown_up = true;
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    };
    let result = learn(task, &config, &mut [&mut observer]);
    let diverged = match result {
        Ok(_) => blown_up,
        Err(LearnError::Diverged { .. }) => true,
        Err(e) => return Err(e).context(format!("{} seed {}", settings.estimator, settings.seed)),
    };
    progress.add(settings.rollouts as u64 - last_rollouts);
    Ok(Outcome {
        rollouts: records.last().map_or(0, |r| r.rollouts),
        records,
        diverged,
    })
}

/// A thread-safe rollout counter with an optional progress bar.
struct Progress {
    bar: ProgressBar,
    done: AtomicU64,
}

impl Progress {
    fn new(total: u64) -> Self {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "{msg:>10} [{elapsed_precise}] {wide_bar} {percent:>3}% ({eta} left)",
        ) {
            bar.set_style(style);
        }
        Progress {
            bar,
            done: AtomicU64::new(0),
        }
    }
    fn add(&self, n: u64) {
        self.done.fetch_add(n, Ordering::Relaxed);
        self.bar.inc(n);
    }
}

/// The step-size grid of the first stage (exact decimal values).
fn coarse_grid(step: StepKind) -> Vec<f64> {
    let exps = match step {
        StepKind::Fixed => -7..=-1,
        StepKind::Kl => -1..=2,
    };
    exps.map(|e| format!("1e{e}").parse().unwrap_or(f64::NAN))
        .collect()
}

/// Decades the grid may be extended by, beyond either edge, in total.
const MAX_EXTENSIONS: usize = 3;

/// Hard limits (decade exponents) of the grid of a step rule.
fn grid_limits(step: StepKind) -> (i32, i32) {
    match step {
        StepKind::Fixed => (-10, 2),
        StepKind::Kl => (-3, 6),
    }
}

/// The next decade beyond the grid's edge if the best of `tried` (finite
/// score) lies on that edge, within [`grid_limits`].
fn extension(step: StepKind, tried: &[(f64, f64)]) -> Option<f64> {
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
fn refine(best: f64) -> Vec<f64> {
    let k = best.log10().round() as i32;
    [k - 1, k]
        .iter()
        .map(|e| format!("3e{e}").parse().unwrap_or(f64::NAN))
        .collect()
}

/// A tuned exploration σ, step rule and size with its score.
#[derive(Debug, Clone)]
struct Tuned {
    choice: Choice,
    score: f64,
    /// Every grid point tried: (choice, score).
    tried: Vec<(Choice, f64)>,
}

/// What the search chooses for a configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Choice {
    /// Exploration σ.
    sigma: f64,
    /// Update rule.
    step: StepKind,
    /// α or ε.
    step_size: f64,
}

/// Median of the tuning scores of one grid point (+∞ if any run diverged).
fn grid_score(outcomes: &[Outcome]) -> f64 {
    if outcomes.iter().any(|o| o.diverged) {
        return f64::INFINITY;
    }
    let mut s: Vec<f64> = outcomes.iter().map(Outcome::score).collect();
    s.sort_by(f64::total_cmp);
    quantile(&s, 0.5)
}

/// Best (lowest score, then smallest step) of the grid points.
fn best_of(tried: &[(f64, f64)]) -> (f64, f64) {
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
type Arm = (Config, f64, StepKind);

/// Evaluates grid points (arm, step size) on the tuning seeds, in parallel.
fn evaluate_grid(
    args: &CompareArgs,
    tasks: &[(PolicyKind, TaskKind, BenchmarkTask)],
    points: &[(Arm, f64)],
    budget: usize,
    progress: &Progress,
) -> Result<Vec<f64>> {
    let jobs: Vec<(usize, u64)> = (0..points.len())
        .flat_map(|i| (0..args.tune_seeds as u64).map(move |s| (i, TUNING_SEED_BASE + s)))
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
            let settings = run_settings(args, cfg, Some(choice), seed, budget)?;
            run_one(task, &settings, progress)
        })
        .collect();
    let mut per_point: Vec<Vec<Outcome>> = vec![Vec::new(); points.len()];
    for (&(i, _), o) in jobs.iter().zip(outcomes) {
        per_point[i].push(o?);
    }
    Ok(per_point.iter().map(|o| grid_score(o)).collect())
}

fn task_of(tasks: &[(PolicyKind, TaskKind, BenchmarkTask)], cfg: Config) -> &BenchmarkTask {
    tasks
        .iter()
        .find(|(p, t, _)| *p == cfg.policy && *t == cfg.task)
        .map(|x| &x.2)
        .expect("every configuration's task is built")
}

/// The exploration σ values the search tries: `--sigma` if given, else
/// [`SIGMA_GRID`]; only the first for `fd`, whose rollouts do not explore
/// (Section 5.1).
fn sigma_grid(args: &CompareArgs, estimator: EstimatorKind) -> Vec<f64> {
    match args.sigma {
        Some(s) => vec![s],
        None if estimator == EstimatorKind::Fd => SIGMA_GRID[..1].to_vec(),
        None => SIGMA_GRID.to_vec(),
    }
}

/// Every (configuration, σ, step rule) the search tries, in a fixed order.
fn arms_of(args: &CompareArgs, configs: &[Config]) -> Vec<Arm> {
    let mut arms = Vec::new();
    for c in configs {
        for sigma in sigma_grid(args, c.estimator) {
            for &step in crate::settings::step_kinds(c.estimator) {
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
fn tune(
    args: &CompareArgs,
    tasks: &[(PolicyKind, TaskKind, BenchmarkTask)],
    configs: &[Config],
    budget: usize,
    progress: &Progress,
) -> Result<Vec<Tuned>> {
    let arms = arms_of(args, configs);
    // Stage 1: decades.
    let mut points = Vec::new();
    for a in &arms {
        for x in coarse_grid(a.2) {
            points.push((*a, x));
        }
    }
    let scores = evaluate_grid(args, tasks, &points, budget, progress)?;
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
        let scores = evaluate_grid(args, tasks, &more, budget, progress)?;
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
    let scores2 = evaluate_grid(args, tasks, &points2, budget, progress)?;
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

/// Rollouts at which the gap first reaches `threshold` (+∞ if never).
fn rollouts_to(o: &Outcome, threshold: f64) -> f64 {
    o.records
        .iter()
        .find(|r| r.gap <= threshold)
        .map_or(f64::INFINITY, |r| r.rollouts as f64)
}

/// One row of the results table.
#[derive(Debug, Clone)]
struct Row {
    cfg: Config,
    choice: Choice,
    to: [f64; 2],
    final_gap: [f64; 3],
    diverged: usize,
    seeds: usize,
}

fn row_of(cfg: Config, choice: Choice, outcomes: &[Outcome]) -> Row {
    let to = THRESHOLDS.map(|thr| {
        let mut v: Vec<f64> = outcomes.iter().map(|o| rollouts_to(o, thr)).collect();
        v.sort_by(f64::total_cmp);
        quantile(&v, 0.5)
    });
    let mut finals: Vec<f64> = outcomes.iter().map(Outcome::final_gap).collect();
    finals.sort_by(f64::total_cmp);
    Row {
        cfg,
        choice,
        to,
        final_gap: [0.5, 0.25, 0.75].map(|q| quantile(&finals, q)),
        diverged: outcomes.iter().filter(|o| o.diverged).count(),
        seeds: outcomes.len(),
    }
}

fn step_label(step: StepKind) -> &'static str {
    match step {
        StepKind::Fixed => "alpha",
        StepKind::Kl => "epsilon",
    }
}

/// `results.csv`.
fn results_csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "policy,task,estimator,sigma,step_rule,step_size,rollouts_to_gap_1e-2,rollouts_to_gap_1e-3,\
         final_gap_median,final_gap_q25,final_gap_q75,diverged,seeds\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{:?},{},{:?},{},{},{:e},{:e},{:e},{},{}",
            r.cfg.policy,
            r.cfg.task,
            r.cfg.estimator,
            r.choice.sigma,
            step_label(r.choice.step),
            r.choice.step_size,
            r.to[0],
            r.to[1],
            r.final_gap[0],
            r.final_gap[1],
            r.final_gap[2],
            r.diverged,
            r.seeds
        );
    }
    s
}

fn fmt_rollouts(x: f64) -> String {
    if x.is_finite() {
        format!("{}", x.round() as u64)
    } else {
        "not reached".into()
    }
}

fn fmt_gap(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2e}")
    } else {
        "diverged".into()
    }
}

/// `results.md`: a markdown table.
fn results_md(rows: &[Row], seeds: usize, budget: usize) -> String {
    let mut s = format!(
        "Median over {seeds} seeds, budget {budget} rollouts; \"not reached\": the median run \
         (unreached counted as +∞) does not reach the gap.\n\n"
    );
    s.push_str(
        "| policy | task | estimator | σ | step size | rollouts to gap ≤ 1e-2 | rollouts to gap ≤ 1e-3 \
         | final gap (median) | final gap (IQR) | diverged |\n",
    );
    s.push_str("|---|---|---|---:|---|---:|---:|---:|---|---:|\n");
    for r in rows {
        let step = match r.choice.step {
            StepKind::Fixed => format!("α = {:?}", r.choice.step_size),
            StepKind::Kl => format!("ε = {:?}", r.choice.step_size),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:?} | {} | {} | {} | {} | {} – {} | {}/{} |",
            r.cfg.policy,
            r.cfg.task,
            r.cfg.estimator,
            r.choice.sigma,
            step,
            fmt_rollouts(r.to[0]),
            fmt_rollouts(r.to[1]),
            fmt_gap(r.final_gap[0]),
            fmt_gap(r.final_gap[1]),
            fmt_gap(r.final_gap[2]),
            r.diverged,
            r.seeds
        );
    }
    s
}

/// `tuning.rs`: the tuned table in the format of `crates/cli/src/tuning.rs`.
fn tuning_rs(configs: &[Config], tuned: &[Choice], note: &str) -> String {
    let mut s = String::from(
        "//! Exploration σ, step rules and sizes chosen by `motorskill compare`'s grid\n\
         //! search at the defaults (policy, task, estimator, σ, step rule, step\n\
         //! size). Regenerate with\n\
         //! `motorskill compare --out DIR` and copy `DIR/tuning.rs` here.\n",
    );
    let _ = writeln!(s, "//!\n//! Generated by {note}.");
    s.push_str(
        "\n/// (policy, task, estimator, σ, step rule, step size): α for `fixed`\n\
         /// steps, ε for `kl` steps.\n\
         pub const TUNED: &[(&str, &str, &str, f64, &str, f64)] = &[\n",
    );
    for (c, k) in configs.iter().zip(tuned) {
        let _ = writeln!(
            s,
            "    (\"{}\", \"{}\", \"{}\", {:?}, \"{}\", {:?}),",
            c.policy,
            c.task,
            c.estimator,
            k.sigma,
            k.step.name(),
            k.step_size
        );
    }
    s.push_str("];\n");
    s
}

fn trajectory_of(m: &Movement) -> TrajectoryRecord {
    TrajectoryRecord {
        t: m.t.clone(),
        q: m.q.clone(),
        qd: m.qd.clone(),
        qdd: m.qdd.clone(),
    }
}

/// Writes `compare.mcap`: the metadata (`config`) holds the whole
/// comparison's settings, the tuning and the per-run outcome; run
/// `{policy}/{task}/{estimator}/seed{n}` holds the iteration channel and the
/// final noise-free movement (not for diverged runs); runs
/// `{policy}/{task}/{initial,analytic,optimum}` hold the movements of θ0, of
/// the paper's analytic optimum and of the exact θ*.
fn write_log(
    path: &Path,
    meta: &Value,
    tasks: &[(PolicyKind, TaskKind, BenchmarkTask)],
    runs: &[(String, Outcome)],
) -> Result<()> {
    let mut log = RunLog::create(path, meta, env!("CARGO_PKG_VERSION"))?;
    for (p, t, task) in tasks {
        let bench = task.benchmark();
        let opt = task.optimum();
        let prefix = format!("{p}/{t}");
        log.log_trajectory_in(
            &format!("{prefix}/initial"),
            &trajectory_of(&bench.movement(&opt.theta0)?),
        )?;
        log.log_trajectory_in(
            &format!("{prefix}/analytic"),
            &trajectory_of(&bench.analytic_movement()),
        )?;
        log.log_trajectory_in(
            &format!("{prefix}/optimum"),
            &trajectory_of(&bench.movement(&opt.theta_star)?),
        )?;
    }
    for (name, o) in runs {
        for r in &o.records {
            log.log_iteration_in(name, r)?;
        }
        let (p, t) = name_policy_task(name);
        if !o.diverged
            && let Some(last) = o.records.last()
            && let Some((_, _, task)) = tasks
                .iter()
                .find(|(pp, tt, _)| pp.name() == p && tt.name() == t)
        {
            let m = task.benchmark().movement(&last.theta)?;
            log.log_trajectory_in(name, &trajectory_of(&m))?;
        }
    }
    log.finish()?;
    Ok(())
}

fn name_policy_task(name: &str) -> (&str, &str) {
    let mut it = name.split('/');
    (it.next().unwrap_or(""), it.next().unwrap_or(""))
}

/// Checks the arguments before any work or output.
fn validate(args: &CompareArgs) -> Result<()> {
    if args.seeds == 0 {
        bail!("invalid --seeds 0: need at least one seed");
    }
    if args.rollouts == 0 {
        bail!("invalid --rollouts 0: need a budget of at least one update");
    }
    if args.tune_rollouts == Some(0) {
        bail!("invalid --tune-rollouts 0: need a budget of at least one update");
    }
    if args.policies.is_empty() || args.tasks.is_empty() || args.estimators.is_empty() {
        bail!("nothing to compare: --policies, --tasks and --estimators must not be empty");
    }
    if args.seeds as u64 > TUNING_SEED_BASE {
        bail!(
            "invalid --seeds {}: at most {TUNING_SEED_BASE} (tuning seeds start there)",
            args.seeds
        );
    }
    Ok(())
}

/// Creates `dir` if missing and returns a staging directory inside it.
fn prepare_out(dir: &Path) -> Result<(bool, tempfile::TempDir)> {
    let created = !dir.exists();
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    let staging = tempfile::Builder::new()
        .prefix(".motorskill-compare-")
        .tempdir_in(dir)
        .with_context(|| format!("cannot write to output directory {}", dir.display()));
    match staging {
        Ok(s) => Ok((created, s)),
        Err(e) => {
            if created {
                let _ = std::fs::remove_dir(dir);
            }
            Err(e)
        }
    }
}

/// Runs `motorskill compare`.
pub fn run(args: &CompareArgs) -> Result<()> {
    validate(args)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .context("cannot start the worker threads")?;
    // Configurations in a fixed order; settings checked before any output.
    let mut configs = Vec::new();
    for &policy in &args.policies {
        for &task in &args.tasks {
            for &estimator in &args.estimators {
                let c = Config {
                    policy,
                    task,
                    estimator,
                };
                if !configs.contains(&c) {
                    configs.push(c);
                }
            }
        }
    }
    let tune_budget = args
        .tune_rollouts
        .unwrap_or(crate::settings::DEFAULT_ROLLOUTS);
    for c in &configs {
        run_settings(args, *c, None, 0, args.rollouts)?.learn_config()?;
        run_settings(args, *c, None, 0, tune_budget)?.learn_config()?;
    }
    let mut tasks = Vec::new();
    for &p in &args.policies {
        for &t in &args.tasks {
            if !tasks.iter().any(|(pp, tt, _)| *pp == p && *tt == t) {
                tasks.push((p, t, BenchmarkTask::new(Benchmark::new(p, t)?)?));
            }
        }
    }
    // Budget checks that depend on the task (M versus K, budget versus M).
    for c in &configs {
        let task = task_of(&tasks, *c);
        for budget in [args.rollouts, tune_budget] {
            let s = run_settings(args, *c, None, 0, budget)?;
            s.learn_config()?.validate(task).with_context(|| c.name())?;
        }
    }
    let (created, staging) = prepare_out(&args.out)?;
    let result = pool.install(|| compare_into(args, &configs, &tasks, tune_budget, staging.path()));
    match result {
        Ok(files) => {
            for f in files {
                let dest = args.out.join(f.file_name().unwrap_or_default());
                std::fs::rename(&f, &dest)
                    .with_context(|| format!("cannot write {}", dest.display()))?;
            }
            Ok(())
        }
        Err(e) => {
            drop(staging);
            if created {
                let _ = std::fs::remove_dir(&args.out);
            }
            Err(e)
        }
    }
}

/// Does the comparison, writing every output file into `staging`; returns
/// their paths.
fn compare_into(
    args: &CompareArgs,
    configs: &[Config],
    tasks: &[(PolicyKind, TaskKind, BenchmarkTask)],
    tune_budget: usize,
    staging: &Path,
) -> Result<Vec<PathBuf>> {
    let start = Instant::now();
    let eval_total = (configs.len() * args.seeds * args.rollouts) as u64;
    let mut tune_points = 0u64;
    for (_, _, step) in arms_of(args, configs) {
        tune_points += coarse_grid(step).len() as u64 + 2;
        // Grid extensions are not counted in advance; the bar may overrun a little.
    }
    let tune_total = tune_points * args.tune_seeds as u64 * tune_budget as u64;
    let progress = Progress::new(eval_total + tune_total);

    // Step sizes.
    progress.bar.set_message("tuning");
    let tuned: Vec<Tuned> = if args.tune_seeds > 0 {
        tune(args, tasks, configs, tune_budget, &progress)?
    } else {
        configs
            .iter()
            .map(|c| {
                let t = crate::settings::tuned(c.policy, c.task, c.estimator);
                Tuned {
                    choice: Choice {
                        sigma: args.sigma.unwrap_or(t.sigma),
                        step: t.step,
                        step_size: t.step_size,
                    },
                    score: f64::NAN,
                    tried: Vec::new(),
                }
            })
            .collect()
    };
    let tune_rollouts = progress.done.load(Ordering::Relaxed);

    // Evaluation runs.
    progress.bar.set_message("comparing");
    let jobs: Vec<(usize, u64)> = (0..configs.len())
        .flat_map(|i| (0..args.seeds as u64).map(move |s| (i, s)))
        .collect();
    let outcomes: Vec<Result<Outcome>> = jobs
        .par_iter()
        .map(|&(i, seed)| {
            let cfg = configs[i];
            let settings = run_settings(args, cfg, Some(tuned[i].choice), seed, args.rollouts)?;
            run_one(task_of(tasks, cfg), &settings, &progress)
        })
        .collect();
    progress.bar.finish_and_clear();
    let mut runs: Vec<(String, Outcome)> = Vec::with_capacity(jobs.len());
    let mut per_cfg: Vec<Vec<Outcome>> = vec![Vec::new(); configs.len()];
    for (&(i, seed), o) in jobs.iter().zip(outcomes) {
        let o = o?;
        runs.push((format!("{}/seed{seed}", configs[i].name()), o.clone()));
        per_cfg[i].push(o);
    }
    let eval_rollouts: u64 = runs.iter().map(|(_, o)| o.rollouts).sum();
    let elapsed = start.elapsed().as_secs_f64();

    let rows: Vec<Row> = configs
        .iter()
        .zip(&tuned)
        .zip(&per_cfg)
        .map(|((c, t), o)| row_of(*c, t.choice, o))
        .collect();

    // Metadata: the whole comparison.
    let settings_json: serde_json::Map<String, Value> = configs
        .iter()
        .zip(&tuned)
        .map(|(c, t)| {
            let s = run_settings(args, *c, Some(t.choice), 0, args.rollouts)
                .map(|s| serde_json::to_value(s).unwrap_or(Value::Null))
                .unwrap_or(Value::Null);
            (c.name(), s)
        })
        .collect();
    let tuning_json: Vec<Value> = configs
        .iter()
        .zip(&tuned)
        .map(|(c, t)| {
            json!({
                "policy": c.policy, "task": c.task, "estimator": c.estimator.name(),
                "sigma": t.choice.sigma, "step": t.choice.step,
                "step_size": t.choice.step_size, "score": t.score,
                "grid": t.tried.iter()
                    .map(|(k, s)| json!([k.sigma, k.step, k.step_size, s]))
                    .collect::<Vec<_>>(),
            })
        })
        .collect();
    let runs_json: serde_json::Map<String, Value> = runs
        .iter()
        .map(|(n, o)| {
            (
                n.clone(),
                json!({ "diverged": o.diverged, "final_gap": o.final_gap() }),
            )
        })
        .collect();
    let meta = json!({
        "command": "compare",
        "policies": args.policies,
        "tasks": args.tasks,
        "estimators": args.estimators.iter().map(|e| e.name()).collect::<Vec<_>>(),
        "seeds": (0..args.seeds as u64).collect::<Vec<_>>(),
        "rollouts": args.rollouts,
        "tuning": {
            "seeds": (0..args.tune_seeds as u64).map(|s| TUNING_SEED_BASE + s).collect::<Vec<_>>(),
            "rollouts": tune_budget,
            "score": "median over tuning seeds of log10 of the final gap at the tuning budget; any divergence fails",
            "diverged_gap": DIVERGED_GAP,
            "results": tuning_json,
        },
        "settings": settings_json,
        "runs": runs_json,
    });

    let mut files = Vec::new();
    let mcap_path = staging.join("compare.mcap");
    write_log(&mcap_path, &meta, tasks, &runs)?;
    files.push(mcap_path.clone());
    let md = results_md(&rows, args.seeds, args.rollouts);
    for (name, text) in [
        ("results.csv", results_csv(&rows)),
        ("results.md", md.clone()),
        (
            "tuning.rs",
            tuning_rs(
                configs,
                &tuned.iter().map(|t| t.choice).collect::<Vec<_>>(),
                &format!(
                    "`motorskill compare` ({} tuning seeds from {TUNING_SEED_BASE}, {tune_budget} rollouts each)",
                    args.tune_seeds
                ),
            ),
        ),
    ] {
        let p = staging.join(name);
        write_atomic(&p, text.as_bytes())?;
        files.push(p);
    }
    let contents = crate::log::read_log(&mcap_path)?;
    files.extend(crate::plot::figures_from_log(&contents, staging)?);

    let total = tune_rollouts + eval_rollouts;
    eprintln!(
        "compare: {total} rollouts ({tune_rollouts} tuning, {eval_rollouts} evaluation) in {elapsed:.1} s: {:.0} rollouts/s",
        total as f64 / elapsed.max(1e-9)
    );
    print!("{md}");
    Ok(files)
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
