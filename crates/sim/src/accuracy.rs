//! How close one estimate of each likelihood-ratio estimator comes to the
//! exact gradient, as a function of the rollouts per estimate M.
//!
//! Every benchmark's noise-free return is an exact quadratic
//! ([`Benchmark::quadratic`]), and with white exploration the expected return
//! differs from it by a constant, so the exact policy gradient at θ is
//! `∇J = 2(b − Aθ)` and the exact natural gradient (Eq. 35) is
//! `F⁻¹∇J = σ²G⁻¹∇J` ([`Benchmark::exploration_metric`]). [`accuracy`]
//! draws batches of M rollouts at θ0 and compares the 'vanilla' estimates
//! (`reinforce`, Table 3; `gpomdp`, Table 4) with `∇J` and the natural ones
//! (`enac`, Table 5; `enac-tv`, Table 6) with `F⁻¹∇J`: this measures the
//! variance part of what each estimator costs, which the noise-free analysis
//! of [`crate::conditioning`] leaves out.

use motorskill_estimators::{
    EnacTv, EstimatorError, EstimatorKind, GradientEstimator, Regularization, RolloutBatch,
};
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::rollout::Rollout;
use nalgebra::{DMatrix, DVector};
use std::sync::atomic::{AtomicBool, Ordering};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use thiserror::Error;

use crate::benchmark::{Benchmark, TaskError};

/// A boxed estimator of any kind.
type Boxed = Box<dyn GradientEstimator + Send + Sync>;

/// The estimators [`accuracy`] measures, in the paper's order.
pub const ESTIMATORS: [EstimatorKind; 4] = [
    EstimatorKind::Reinforce,
    EstimatorKind::Gpomdp,
    EstimatorKind::Enac,
    EstimatorKind::EnacTv,
];

/// One estimator at one batch size: medians over the seeds.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AccuracyRow {
    /// Rollouts per estimate M.
    pub batch: usize,
    /// Estimator name (`enac-tv/N` for eNAC-tv with N time segments).
    pub estimator: String,
    /// Median of ‖ĝ − g‖/‖g‖, g the exact (natural) gradient.
    pub relative_error: f64,
    /// Median cosine between ĝ and g.
    pub cosine: f64,
}

/// Why [`accuracy`] cannot run.
#[derive(Debug, Error)]
pub enum AccuracyError {
    /// A batch size below an estimator's minimum.
    #[error(
        "batch size {batch} is too small: {estimator} needs at least {min} rollouts per estimate"
    )]
    BatchTooSmall {
        /// The batch size given.
        batch: usize,
        /// The estimator that needs more.
        estimator: String,
        /// Its minimum.
        min: usize,
    },
    /// No seeds.
    #[error("the number of seeds must be at least 1")]
    NoSeeds,
    /// The task failed.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// An estimator failed.
    #[error(transparent)]
    Estimator(#[from] EstimatorError),
    /// The stop flag of [`accuracy_until`] was set (internal: never
    /// returned, the rows finished so far are).
    #[error("stopped")]
    Stopped,
}

/// The exact policy gradient `∇J(θ) = 2(b − Aθ)` of a benchmark.
pub fn exact_gradient(bench: &Benchmark, theta: &[f64]) -> Result<Vec<f64>, TaskError> {
    let q = bench.quadratic()?;
    let a = DMatrix::from_column_slice(q.k, q.k, &q.a);
    let g = (DVector::from_column_slice(&q.b) - a * DVector::from_column_slice(theta)) * 2.0;
    Ok(g.as_slice().to_vec())
}

/// The exact natural gradient `F⁻¹∇J = σ²G⁻¹∇J` for white exploration σ.
pub fn exact_natural_gradient(
    bench: &Benchmark,
    theta: &[f64],
    sigma: f64,
) -> Result<Vec<f64>, TaskError> {
    let k = bench.num_params();
    let g = DMatrix::from_column_slice(k, k, &bench.exploration_metric());
    let chol = g.cholesky().ok_or(TaskError::SingularMetric)?;
    let w = chol.solve(&DVector::from_vec(exact_gradient(bench, theta)?)) * (sigma * sigma);
    Ok(w.as_slice().to_vec())
}

/// Medians over `seeds` seeds (0, 1, …) of each estimator's error at θ0 with
/// white exploration `sigma`, for each batch size. Seed s draws its batch of
/// size M from `ChaCha8Rng::seed_from_u64(s)`; all estimators see the same
/// batch. Rows: batch sizes in the given order, estimators as
/// [`ESTIMATORS`], then, with `tv_segments` = Some(N), eNAC-tv with N time
/// segments ([`EnacTv::time_segments`], Section 4.3.2) as `enac-tv/N`. The
/// result does not depend on the number of threads.
pub fn accuracy(
    bench: &Benchmark,
    sigma: f64,
    batches: &[usize],
    seeds: u64,
    tv_segments: Option<usize>,
) -> Result<Vec<AccuracyRow>, AccuracyError> {
    let never = AtomicBool::new(false);
    accuracy_until(bench, sigma, batches, seeds, tv_segments, &never).map(|(rows, _)| rows)
}

/// [`accuracy`] that stops at the next rollout once `stop` is set (a
/// signal, in the command line): the rows of the batch sizes finished
/// before it, and whether it stopped. The rows it returns are those
/// [`accuracy`] returns first, bit for bit.
pub fn accuracy_until(
    bench: &Benchmark,
    sigma: f64,
    batches: &[usize],
    seeds: u64,
    tv_segments: Option<usize>,
    stop: &AtomicBool,
) -> Result<(Vec<AccuracyRow>, bool), AccuracyError> {
    if seeds == 0 {
        return Err(AccuracyError::NoSeeds);
    }
    let k = bench.num_params();
    // (name, compared with the natural gradient, estimator)
    let mut estimators: Vec<(String, bool, Boxed)> = ESTIMATORS
        .iter()
        .map(|e| {
            let natural = matches!(e, EstimatorKind::Enac | EstimatorKind::EnacTv);
            (
                e.name().to_string(),
                natural,
                e.build_with(Regularization::None),
            )
        })
        .collect();
    if let Some(n) = tv_segments {
        estimators.push((
            format!("enac-tv/{n}"),
            true,
            Box::new(EnacTv::new().time_segments(n)),
        ));
    }
    for &batch in batches {
        for (name, _, est) in &estimators {
            let min = est.min_rollouts(k);
            if batch < min {
                return Err(AccuracyError::BatchTooSmall {
                    batch,
                    estimator: name.clone(),
                    min,
                });
            }
        }
    }
    let exploration = Exploration::white(sigma).map_err(TaskError::from)?;
    let theta = bench.theta0().to_vec();
    let vanilla = DVector::from_vec(exact_gradient(bench, &theta)?);
    let natural = DVector::from_vec(exact_natural_gradient(bench, &theta, sigma)?);
    let mut rows = Vec::new();
    for &batch in batches {
        // Per seed: (relative error, cosine) of every estimator.
        let per_seed: Result<Vec<Vec<(f64, f64)>>, AccuracyError> = (0..seeds)
            .into_par_iter()
            .map(|seed| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let mut data = RolloutBatch::new(k, bench.num_steps());
                let mut out = Rollout::default();
                for _ in 0..batch {
                    if stop.load(Ordering::Relaxed) {
                        return Err(AccuracyError::Stopped);
                    }
                    bench.rollout(&theta, Some((&exploration, &mut rng)), &mut out)?;
                    data.push(&out.scores, &out.rewards, None)?;
                }
                estimators
                    .iter()
                    .map(|(_, is_natural, est)| {
                        let exact = if *is_natural { &natural } else { &vanilla };
                        let e = DVector::from_vec(est.estimate(&data)?.gradient);
                        Ok((
                            (&e - exact).norm() / exact.norm(),
                            e.dot(exact) / (e.norm() * exact.norm()),
                        ))
                    })
                    .collect()
            })
            .collect::<Result<_, AccuracyError>>();
        let per_seed = match per_seed {
            Err(AccuracyError::Stopped) => return Ok((rows, true)),
            r => r?,
        };
        for (i, (name, _, _)) in estimators.iter().enumerate() {
            let mut err: Vec<f64> = per_seed.iter().map(|s| s[i].0).collect();
            let mut cos: Vec<f64> = per_seed.iter().map(|s| s[i].1).collect();
            rows.push(AccuracyRow {
                batch,
                estimator: name.clone(),
                relative_error: median(&mut err),
                cosine: median(&mut cos),
            });
        }
    }
    Ok((rows, false))
}

/// Median (mean of the middle two for an even count).
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
