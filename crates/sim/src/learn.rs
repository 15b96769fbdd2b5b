//! The learning loop of Table 1, in the problem / solver / executor split of
//! argmin: a [`Task`] yields rollouts for θ, an estimator
//! ([`motorskill_estimators`]) turns a batch into a gradient, a
//! [`StepRule`] steps θ, and [`learn`] drives it, calling [`Observer`]s
//! attached from outside (progress bars, MCAP logs).
//!
//! # Reproducibility
//! Rollouts of one update run in parallel (rayon). The random stream of rollout
//! `m` of iteration `i` is ChaCha8 seeded with `seed` on stream
//! `(i << 32) | m` (with PEGASUS, Section 5.1, `i = 0` for every iteration, so
//! each update reuses the same random numbers); finite-difference perturbations
//! use stream `(i << 32) | 0xFFFF_FFFF`. Results are gathered in rollout order,
//! so they are bit-identical for any number of threads.

use std::ops::ControlFlow;

use motorskill_estimators::{
    EstimatorError, EstimatorKind, FdReference, FiniteDifference, GradientEstimator,
    Regularization, RolloutBatch, StepRule, spsa,
};
use motorskill_primitives::exploration::Exploration;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use thiserror::Error;

use crate::benchmark::{Benchmark, Optimum, TaskError};

/// Named extra measurements of a noise-free evaluation (e.g. `("distance", 5.2)`).
pub type Extras = Vec<(&'static str, f64)>;

/// One exploratory rollout as the learning loop sees it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sample {
    /// Scores ψ_k, step-major (S × K).
    pub scores: Vec<f64>,
    /// Rewards r_k (S).
    pub rewards: Vec<f64>,
    /// Per-block returns (one per DOF block) for tasks with per-DOF rewards
    /// (Eq. 53); empty otherwise.
    pub block_returns: Vec<f64>,
    /// Simulation steps this rollout cost (policy steps, plus physics steps
    /// for simulated tasks).
    pub sim_steps: u64,
}

/// A task the learning loop can drive.
pub trait Task: Sync {
    /// Number of parameters K.
    fn num_params(&self) -> usize;
    /// Number of steps S of a rollout.
    fn num_steps(&self) -> usize;
    /// Initial parameters θ0.
    fn initial_theta(&self) -> Vec<f64>;
    /// Runs one exploratory rollout.
    fn explore(
        &self,
        theta: &[f64],
        exploration: &Exploration,
        rng: &mut ChaCha8Rng,
    ) -> Result<Sample, TaskError>;
    /// Noise-free return J(θ) and the simulation steps it cost.
    fn evaluate(&self, theta: &[f64]) -> Result<(f64, u64), TaskError>;
    /// Noise-free return, simulation steps and named extra measurements (e.g.
    /// the T-ball distance) of θ. Defaults to [`Task::evaluate`] with none.
    fn evaluate_with_extras(&self, theta: &[f64]) -> Result<(f64, u64, Extras), TaskError> {
        let (j, steps) = self.evaluate(theta)?;
        Ok((j, steps, Vec::new()))
    }
    /// Normalised gap of a noise-free return, where the optimum is known.
    fn gap(&self, _noise_free_return: f64) -> Option<f64> {
        None
    }
    /// Sizes of the per-DOF blocks whose returns [`Sample::block_returns`]
    /// carries (block-diagonal Fisher, Section 5.2); `None` for one block.
    fn blocks(&self) -> Option<Vec<usize>> {
        None
    }
}

/// A 1-DOF benchmark with its optimum, as a [`Task`].
#[derive(Debug, Clone)]
pub struct BenchmarkTask {
    bench: Benchmark,
    optimum: Optimum,
}

impl BenchmarkTask {
    /// Wraps a benchmark and computes its optimum.
    pub fn new(bench: Benchmark) -> Result<Self, TaskError> {
        let optimum = bench.optimum()?;
        Ok(Self { bench, optimum })
    }

    /// The benchmark.
    pub fn benchmark(&self) -> &Benchmark {
        &self.bench
    }

    /// Its optimum.
    pub fn optimum(&self) -> &Optimum {
        &self.optimum
    }
}

impl Task for BenchmarkTask {
    fn num_params(&self) -> usize {
        self.bench.num_params()
    }
    fn num_steps(&self) -> usize {
        self.bench.num_steps()
    }
    fn initial_theta(&self) -> Vec<f64> {
        self.bench.theta0().to_vec()
    }
    fn explore(
        &self,
        theta: &[f64],
        exploration: &Exploration,
        rng: &mut ChaCha8Rng,
    ) -> Result<Sample, TaskError> {
        let mut out = motorskill_primitives::rollout::Rollout::default();
        self.bench
            .rollout(theta, Some((exploration, rng)), &mut out)?;
        Ok(Sample {
            sim_steps: out.len() as u64,
            scores: out.scores,
            rewards: out.rewards,
            block_returns: Vec::new(),
        })
    }
    fn evaluate(&self, theta: &[f64]) -> Result<(f64, u64), TaskError> {
        Ok((
            self.bench.noise_free_return(theta)?,
            self.bench.num_steps() as u64,
        ))
    }
    fn gap(&self, j: f64) -> Option<f64> {
        Some(self.bench.gap(j, &self.optimum))
    }
}

/// Errors of a learning run.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LearnError {
    /// A task failed.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// An estimator or step rule failed.
    #[error("iteration {iteration}: {source}")]
    Estimator {
        /// Iteration at which it failed.
        iteration: u64,
        /// The cause.
        source: EstimatorError,
    },
    /// The parameters or the return left the finite numbers: the step is too large.
    #[error(
        "learning diverged at iteration {iteration} (non-finite parameters or return); use a smaller step size"
    )]
    Diverged {
        /// The iteration.
        iteration: u64,
    },
    /// An option is invalid.
    #[error("invalid option {name}: {reason}")]
    InvalidOption {
        /// Option name as on the command line.
        name: &'static str,
        /// Why.
        reason: String,
    },
}

/// Options of a learning run (Table 1).
#[derive(Debug, Clone, PartialEq)]
pub struct LearnConfig {
    /// The estimator.
    pub estimator: EstimatorKind,
    /// Rollouts per update M.
    pub rollouts_per_update: usize,
    /// Rollout budget: learning stops before exceeding it.
    pub budget: usize,
    /// Exploration noise (σ, ρ) on the accelerations (Eq. 10).
    pub exploration: Exploration,
    /// Update rule.
    pub step: StepRule,
    /// Seed of every random stream.
    pub seed: u64,
    /// Reuse the same random numbers every iteration (PEGASUS, Section 5.1).
    pub pegasus: bool,
    /// Perturbation size δ of `fd` (SPSA ±δ on every parameter).
    pub fd_delta: f64,
    /// Regularisation of the Fisher (eNAC) or perturbation (fd) solve. For
    /// `fd`, `None` means the pseudo-inverse (rcond 1e-10): random SPSA sign
    /// designs can be rank deficient, and the minimum-norm solution is then the
    /// natural reading of Eq. 13.
    pub regularization: Regularization,
    /// `enac-tv` only: N piecewise-constant time-variant baselines instead of
    /// one per step (Section 4.3.2, [`motorskill_estimators::EnacTv::time_segments`]);
    /// `None` is the literal Table 6.
    pub tv_segments: Option<usize>,
}

impl LearnConfig {
    /// Checks the options against a task.
    pub fn validate(&self, task: &dyn Task) -> Result<(), LearnError> {
        if self.budget == 0 {
            return Err(LearnError::InvalidOption {
                name: "rollouts (budget)",
                reason: "must be at least 1 rollout".into(),
            });
        }
        if self.rollouts_per_update == 0 {
            return Err(LearnError::InvalidOption {
                name: "batch (rollouts per update)",
                reason: "must be at least 1".into(),
            });
        }
        let need = self.estimator_impl(task).min_rollouts(task.num_params());
        if self.rollouts_per_update < need {
            return Err(LearnError::InvalidOption {
                name: "batch (rollouts per update)",
                reason: format!(
                    "{} needs at least {need} rollouts per update for {} parameters, got {}",
                    self.estimator,
                    task.num_params(),
                    self.rollouts_per_update
                ),
            });
        }
        if self.budget < self.rollouts_per_update {
            return Err(LearnError::InvalidOption {
                name: "rollouts (budget)",
                reason: format!(
                    "{} rollouts do not cover one update of {}",
                    self.budget, self.rollouts_per_update
                ),
            });
        }
        if self.estimator == EstimatorKind::Fd {
            if !(self.fd_delta.is_finite() && self.fd_delta > 0.0) {
                return Err(LearnError::InvalidOption {
                    name: "fd-delta",
                    reason: format!("must be finite and > 0, got {}", self.fd_delta),
                });
            }
            if matches!(self.step, StepRule::NaturalKl { .. }) {
                return Err(LearnError::InvalidOption {
                    name: "step",
                    reason: "fd has no Fisher matrix; use a fixed learning rate".into(),
                });
            }
        }
        if let Err(e) = self.step.step_direction(&[0.0], None)
            && !matches!(e, EstimatorError::MissingFisher)
        {
            return Err(LearnError::InvalidOption {
                name: "step",
                reason: e.to_string(),
            });
        }
        self.regularization
            .validate()
            .map_err(|e| LearnError::InvalidOption {
                name: "regularization",
                reason: e.to_string(),
            })?;
        if let Some(n) = self.tv_segments {
            if self.estimator != EstimatorKind::EnacTv {
                return Err(LearnError::InvalidOption {
                    name: "tv-segments",
                    reason: format!(
                        "only enac-tv has time-variant baselines, not {}",
                        self.estimator
                    ),
                });
            }
            if !(1..=task.num_steps()).contains(&n) {
                return Err(LearnError::InvalidOption {
                    name: "tv-segments",
                    reason: format!(
                        "must lie in 1..={} (the steps of an episode), got {n}",
                        task.num_steps()
                    ),
                });
            }
        }
        Ok(())
    }

    fn estimator_impl(&self, task: &dyn Task) -> Box<dyn GradientEstimator + Send + Sync> {
        match (self.estimator, task.blocks(), self.tv_segments) {
            (EstimatorKind::Enac, Some(blocks), _) => Box::new(
                motorskill_estimators::Enac::new()
                    .regularization(self.regularization)
                    .block_diagonal(blocks),
            ),
            (EstimatorKind::EnacTv, blocks, Some(n)) => {
                let tv = motorskill_estimators::EnacTv::new()
                    .regularization(self.regularization)
                    .time_segments(n);
                Box::new(match blocks {
                    Some(b) => tv.block_diagonal(b),
                    None => tv,
                })
            }
            (kind, _, _) => kind.build_with(self.regularization),
        }
    }
}

/// What an observer sees after every update (and once before the first).
#[derive(Debug, Clone, Copy)]
pub struct IterationInfo<'a> {
    /// Update index (0 = the initial parameters).
    pub iteration: u64,
    /// Learning rollouts used so far.
    pub rollouts: u64,
    /// Simulation steps used so far (learning and evaluation).
    pub steps: u64,
    /// Noise-free return J(θ).
    pub noise_free_return: f64,
    /// Normalised gap (SPEC 2.4), where known.
    pub gap: Option<f64>,
    /// Norm of the gradient estimate of this update (0 at iteration 0).
    pub gradient_norm: f64,
    /// Norm of the parameter change Δθ (0 at iteration 0).
    pub step_size: f64,
    /// Parameters after the update.
    pub theta: &'a [f64],
    /// Returns of this update's rollouts.
    pub rollout_returns: &'a [f64],
    /// Named extra measurements of the noise-free θ (see [`Task::evaluate_with_extras`]).
    pub extras: &'a [(&'static str, f64)],
}

/// Attached to a run from outside: progress, logs, early stopping.
pub trait Observer {
    /// Called after every update; `ControlFlow::Break` stops the run (keeping
    /// what was done).
    fn observe(&mut self, info: &IterationInfo<'_>) -> ControlFlow<()>;
}

impl<F: FnMut(&IterationInfo<'_>) -> ControlFlow<()>> Observer for F {
    fn observe(&mut self, info: &IterationInfo<'_>) -> ControlFlow<()> {
        self(info)
    }
}

/// One update, as kept in the history of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct IterationSummary {
    /// Update index.
    pub iteration: u64,
    /// Learning rollouts used so far.
    pub rollouts: u64,
    /// Noise-free return.
    pub noise_free_return: f64,
    /// Normalised gap.
    pub gap: Option<f64>,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnResult {
    /// Final parameters.
    pub theta: Vec<f64>,
    /// Noise-free return of the final parameters.
    pub final_return: f64,
    /// Its normalised gap, where known.
    pub final_gap: Option<f64>,
    /// Learning rollouts used.
    pub rollouts: u64,
    /// Simulation steps used (learning and evaluation).
    pub steps: u64,
    /// Updates made.
    pub iterations: u64,
    /// Whether an observer stopped the run early.
    pub stopped: bool,
    /// One entry per update (and the start).
    pub history: Vec<IterationSummary>,
}

/// The random stream of rollout `m` of `iteration`.
pub fn rollout_rng(seed: u64, iteration: u64, m: u32) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream((iteration << 32) | u64::from(m));
    rng
}

/// Runs the learning loop of Table 1 on `task`.
pub fn learn(
    task: &dyn Task,
    config: &LearnConfig,
    observers: &mut [&mut dyn Observer],
) -> Result<LearnResult, LearnError> {
    config.validate(task)?;
    let estimator = config.estimator_impl(task);
    let k = task.num_params();
    let s = task.num_steps();
    let m_per = config.rollouts_per_update;
    let mut theta = task.initial_theta();
    let (mut j, mut steps, mut extras) = task.evaluate_with_extras(&theta)?;
    let mut rollouts: u64 = 0;
    let mut history = vec![IterationSummary {
        iteration: 0,
        rollouts: 0,
        noise_free_return: j,
        gap: task.gap(j),
    }];
    let mut stopped = false;
    let initial = IterationInfo {
        iteration: 0,
        rollouts: 0,
        steps,
        noise_free_return: j,
        gap: task.gap(j),
        gradient_norm: 0.0,
        step_size: 0.0,
        theta: &theta,
        rollout_returns: &[],
        extras: &extras,
    };
    for o in observers.iter_mut() {
        if o.observe(&initial).is_break() {
            stopped = true;
        }
    }
    let mut batch = RolloutBatch::with_capacity(k, s, m_per);
    let mut iteration: u64 = 0;
    while !stopped && rollouts + m_per as u64 <= config.budget as u64 {
        iteration += 1;
        let stream_iter = if config.pegasus { 0 } else { iteration };
        let est_err = |source| LearnError::Estimator { iteration, source };
        let (estimate, returns, cost) = if config.estimator == EstimatorKind::Fd {
            // Table 2: perturb θ at the start of each episode, no exploration
            // during it (Section 5.1); SPSA ±δ with the unperturbed run first.
            let mut prng = rollout_rng(config.seed, stream_iter, u32::MAX);
            let pert = spsa(
                k,
                config.fd_delta,
                m_per - 1,
                FdReference::Forward,
                &mut prng,
            )
            .map_err(est_err)?;
            let evals: Vec<Result<(f64, u64), TaskError>> = pert
                .par_chunks(k)
                .map(|d| {
                    let th: Vec<f64> = theta.iter().zip(d).map(|(a, b)| a + b).collect();
                    task.evaluate(&th)
                })
                .collect();
            let mut returns = Vec::with_capacity(m_per);
            let mut cost = 0;
            for e in evals {
                let (r, c) = e?;
                returns.push(r);
                cost += c;
            }
            let reg = match config.regularization {
                Regularization::None => Regularization::PseudoInverse { rcond: 1e-10 },
                other => other,
            };
            let fd = FiniteDifference::new().regularization(reg);
            let est = fd.estimate_fd(&pert, &returns).map_err(est_err)?;
            (est, returns, cost)
        } else {
            let samples: Vec<Result<Sample, TaskError>> = (0..m_per)
                .into_par_iter()
                .map(|m| {
                    let mut rng = rollout_rng(config.seed, stream_iter, m as u32);
                    task.explore(&theta, &config.exploration, &mut rng)
                })
                .collect();
            batch.clear();
            let mut block_returns = Vec::new();
            let mut cost = 0;
            for sample in samples {
                let sample = sample?;
                if sample.rewards.iter().any(|r| !r.is_finite()) {
                    return Err(LearnError::Diverged { iteration });
                }
                batch
                    .push(&sample.scores, &sample.rewards, None)
                    .map_err(est_err)?;
                block_returns.extend_from_slice(&sample.block_returns);
                cost += sample.sim_steps;
            }
            let est = match (config.estimator, task.blocks()) {
                (EstimatorKind::Enac, Some(blocks)) if !block_returns.is_empty() => {
                    motorskill_estimators::Enac::new()
                        .regularization(config.regularization)
                        .block_diagonal(blocks)
                        .estimate_block_returns(&batch, &block_returns)
                        .map_err(est_err)?
                }
                _ => estimator.estimate(&batch).map_err(est_err)?,
            };
            (est, batch.returns().to_vec(), cost)
        };
        let delta = config.step.step(&estimate).map_err(est_err)?;
        for (t, d) in theta.iter_mut().zip(&delta) {
            *t += d;
        }
        rollouts += m_per as u64;
        if theta.iter().any(|t| !t.is_finite()) {
            return Err(LearnError::Diverged { iteration });
        }
        let (jn, c, ex) = task.evaluate_with_extras(&theta)?;
        if !jn.is_finite() {
            return Err(LearnError::Diverged { iteration });
        }
        j = jn;
        extras = ex;
        steps += cost + c;
        let gap = task.gap(j);
        history.push(IterationSummary {
            iteration,
            rollouts,
            noise_free_return: j,
            gap,
        });
        let info = IterationInfo {
            iteration,
            rollouts,
            steps,
            noise_free_return: j,
            gap,
            gradient_norm: norm(&estimate.gradient),
            step_size: norm(&delta),
            theta: &theta,
            rollout_returns: &returns,
            extras: &extras,
        };
        for o in observers.iter_mut() {
            if o.observe(&info).is_break() {
                stopped = true;
            }
        }
    }
    Ok(LearnResult {
        final_return: j,
        final_gap: task.gap(j),
        theta,
        rollouts,
        steps,
        iterations: iteration,
        stopped,
        history,
    })
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}
