//! `motorskill estimate`: one policy-gradient estimate from a rollout batch
//! file (docs/definition.md §3.1).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use motorskill_estimators::batch_file::{BatchFile, read_batch_file};
use motorskill_estimators::{
    EnacTv, Estimate, EstimatorKind, FiniteDifference, GradientEstimator, Regularization,
};

/// Arguments of `motorskill estimate`.
#[derive(Debug, Args)]
pub struct EstimateArgs {
    /// Estimator: fd, reinforce, gpomdp, enac or enac-tv.
    #[arg(long)]
    pub estimator: EstimatorKind,
    /// Batch file (JSON, docs/definition.md §3.1): `{"rollouts": [...]}`, or
    /// `{"perturbations": [...], "returns": [...]}` for fd.
    #[arg(long)]
    pub input: PathBuf,
    /// Print `{"estimator": NAME, "gradient": [...]}` as JSON.
    #[arg(long)]
    pub json: bool,
    /// Tikhonov regularisation λ added to the averaged Fisher matrix
    /// (fd, enac, enac-tv).
    #[arg(
        long,
        value_name = "LAMBDA",
        conflicts_with = "pinv",
        allow_negative_numbers = true
    )]
    pub tikhonov: Option<f64>,
    /// Pseudo-inverse with relative cut-off RCOND (fd, enac, enac-tv).
    #[arg(long, value_name = "RCOND", allow_negative_numbers = true)]
    pub pinv: Option<f64>,
    /// enac-tv only: N piecewise-constant time-variant baselines instead of
    /// one per step (Section 4.3.2).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub tv_segments: Option<usize>,
}

/// Runs `motorskill estimate`.
pub fn run(args: &EstimateArgs) -> Result<()> {
    let reg = match (args.tikhonov, args.pinv) {
        (Some(lambda), _) => Regularization::Tikhonov { lambda },
        (None, Some(rcond)) => Regularization::PseudoInverse { rcond },
        (None, None) => Regularization::None,
    };
    if args.tv_segments.is_some() && args.estimator != EstimatorKind::EnacTv {
        bail!(
            "--tv-segments is for enac-tv only (time-variant baselines), not {}",
            args.estimator
        );
    }
    let file = read_batch_file(&args.input)
        .with_context(|| format!("reading {}", args.input.display()))?;
    let kind = args.estimator;
    let est = match (kind, file, args.tv_segments) {
        (EstimatorKind::Fd, BatchFile::Perturbations(p), _) => FiniteDifference::new()
            .regularization(reg)
            .estimate_fd(&p.perturbations, &p.returns),
        (EstimatorKind::Fd, BatchFile::Rollouts(_), _) => {
            bail!("estimator fd needs a perturbations file ({{\"perturbations\": ..., \"returns\": ...}}, docs/definition.md §3.1)")
        }
        (k, BatchFile::Perturbations(_), _) => {
            bail!("estimator {k} needs a rollouts file ({{\"rollouts\": [...]}}, docs/definition.md §3.1)")
        }
        (EstimatorKind::EnacTv, BatchFile::Rollouts(batch), Some(n)) => {
            EnacTv::new()
                .regularization(reg)
                .time_segments(n)
                .estimate(&batch)
        }
        (k, BatchFile::Rollouts(batch), _) => k.build_with(reg).estimate(&batch),
    }
    .with_context(|| format!("estimator {kind}"))?;
    if args.json {
        let out = serde_json::json!({ "estimator": kind.name(), "gradient": est.gradient });
        println!("{}", serde_json::to_string(&out)?);
    } else {
        print_text(kind, &est);
    }
    Ok(())
}

fn print_text(kind: EstimatorKind, est: &Estimate) {
    let what = if est.natural {
        "natural gradient"
    } else {
        "gradient"
    };
    println!("estimator: {kind} ({} rollouts)", est.num_rollouts);
    println!("{what}:");
    for (h, g) in est.gradient.iter().enumerate() {
        println!("  [{h}] {g:.10e}");
    }
    println!("mean return: {:.10e}", est.mean_return);
    if let Some(j0) = est.j0 {
        println!("J0: {j0:.10e}");
    }
    if let Some(c) = est.condition_number {
        println!("condition number: {c:.3e}");
    }
}
