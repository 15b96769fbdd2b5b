//! `motorskill compare`: the comparison of Section 5.1 (Figs. 2–4); the
//! experiment itself, its tuning and outputs are described in
//! [`crate::experiment::compare`].

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use motorskill_estimators::EstimatorKind;
use motorskill_sim::benchmark::{PolicyKind, TaskKind};

use crate::experiment::compare::{self, CompareOptions};
use crate::settings::{parse_policy, parse_task};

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

impl CompareArgs {
    /// The experiment's options.
    pub fn options(&self) -> CompareOptions {
        CompareOptions {
            out: self.out.clone(),
            seeds: self.seeds,
            rollouts: self.rollouts,
            batch: self.batch,
            sigma: self.sigma,
            rho: self.rho,
            fd_delta: self.fd_delta,
            pegasus: self.pegasus,
            threads: self.threads,
            policies: self.policies.clone(),
            tasks: self.tasks.clone(),
            estimators: self.estimators.clone(),
            tune_seeds: self.tune_seeds,
            tune_rollouts: self.tune_rollouts,
        }
    }
}

/// Runs `motorskill compare`: the comparison, its report (the rollout rate
/// on stderr, `results.md` on stdout), then the files into `--out`.
pub fn run(args: &CompareArgs) -> Result<()> {
    let staged = compare::run(&args.options())?;
    let s = &staged.summary;
    let total = s.tune_rollouts + s.eval_rollouts;
    eprintln!(
        "compare: {total} rollouts ({} tuning, {} evaluation) in {:.1} s: {:.0} rollouts/s",
        s.tune_rollouts,
        s.eval_rollouts,
        s.elapsed_s,
        total as f64 / s.elapsed_s.max(1e-9)
    );
    print!("{}", s.markdown);
    staged.install()
}
