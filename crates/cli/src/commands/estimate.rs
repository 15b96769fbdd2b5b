//! `motorskill estimate`: one policy-gradient estimate from a rollout batch
//! file (docs/definition.md §3.1).

use std::path::PathBuf;

use std::fmt::Write as _;

use anyhow::{Context, Result, bail};
use clap::Args;
use motorskill_estimators::batch_file::{BatchFile, parse_batch_file};
use motorskill_estimators::{
    EnacTv, Estimate, EstimatorKind, FiniteDifference, GradientEstimator, Regularization,
};

use motorskill_io::limits::{
    MAX_BATCH_FILE_BYTES, MAX_SIZE, MIN_POSITIVE, check_range, read_text_limited,
};
use motorskill_io::stdio::out;

/// Arguments of `motorskill estimate`.
#[derive(Debug, Args)]
pub struct EstimateArgs {
    /// Estimator: fd, reinforce, gpomdp, enac or enac-tv.
    #[arg(long)]
    pub estimator: EstimatorKind,
    /// Batch file (JSON, docs/definition.md §3.1, at most 256 MiB):
    /// `{"rollouts": [...]}`, or `{"perturbations": [...], "returns": [...]}`
    /// for fd.
    #[arg(long)]
    pub input: PathBuf,
    /// Print `{"estimator": NAME, "gradient": [...]}` as JSON.
    #[arg(long)]
    pub json: bool,
    /// Tikhonov regularisation λ ∈ [0, 1e12] added to the averaged Fisher
    /// matrix (fd, enac, enac-tv; reinforce and gpomdp have none).
    #[arg(
        long,
        value_name = "LAMBDA",
        conflicts_with = "pinv",
        allow_negative_numbers = true
    )]
    pub tikhonov: Option<f64>,
    /// Pseudo-inverse with relative cut-off RCOND ∈ (0, 1) (fd, enac,
    /// enac-tv; reinforce and gpomdp have none).
    #[arg(long, value_name = "RCOND", allow_negative_numbers = true)]
    pub pinv: Option<f64>,
    /// enac-tv only: N piecewise-constant time-variant baselines instead of
    /// one per step (Section 4.3.2).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub tv_segments: Option<usize>,
}

/// Runs `motorskill estimate`.
pub fn run(args: &EstimateArgs) -> Result<()> {
    if let Some(l) = args.tikhonov {
        check_range("tikhonov", l, 0.0, MAX_SIZE)?;
    }
    if let Some(r) = args.pinv {
        check_range("pinv", r, MIN_POSITIVE, 1.0 - f64::EPSILON)?;
    }
    if (args.tikhonov.is_some() || args.pinv.is_some())
        && matches!(
            args.estimator,
            EstimatorKind::Reinforce | EstimatorKind::Gpomdp
        )
    {
        bail!(
            "--{} is for fd, enac and enac-tv: {} solves no linear system",
            if args.tikhonov.is_some() {
                "tikhonov"
            } else {
                "pinv"
            },
            args.estimator
        );
    }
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
    let text = read_text_limited(&args.input, MAX_BATCH_FILE_BYTES, "batch file")?;
    let file =
        parse_batch_file(&text).with_context(|| format!("reading {}", args.input.display()))?;
    drop(text);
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
    if est.gradient.iter().any(|g| !g.is_finite()) {
        bail!("estimator {kind}: the estimate is not finite (the batch's values are too large)");
    }
    if args.json {
        let v = serde_json::json!({ "estimator": kind.name(), "gradient": est.gradient });
        out(&format!("{}\n", serde_json::to_string(&v)?))?;
    } else {
        out(&text_of(kind, &est)?)?;
    }
    Ok(())
}

fn text_of(kind: EstimatorKind, est: &Estimate) -> Result<String> {
    let mut s = String::new();
    let what = if est.natural {
        "natural gradient"
    } else {
        "gradient"
    };
    writeln!(s, "estimator: {kind} ({} rollouts)", est.num_rollouts)?;
    writeln!(s, "{what}:")?;
    for (h, g) in est.gradient.iter().enumerate() {
        writeln!(s, "  [{h}] {g:.10e}")?;
    }
    writeln!(s, "mean return: {:.10e}", est.mean_return)?;
    if let Some(j0) = est.j0 {
        writeln!(s, "J0: {j0:.10e}")?;
    }
    if let Some(c) = est.condition_number {
        writeln!(s, "condition number: {c:.3e}")?;
    }
    Ok(s)
}
