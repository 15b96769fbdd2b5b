//! The learning loop of Table 1, in the problem / solver / executor split of
//! argmin: a [`Task`] yields rollouts, a [`Method`] turns a batch of them
//! into the next θ, and [`learn`] drives any method on any task, calling
//! [`Observer`]s attached from outside (progress bars, MCAP logs, the
//! [`Convergence`] test of Table 1 line 4).
//!
//! The paper's five estimators run as [`PolicyGradient`] (REINFORCE,
//! G(PO)MDP, eNAC, eNAC-tv with their step rule) and [`FdMethod`] (finite
//! differences); a user's own method implements [`Method`] and runs on the
//! same loop.
//!
//! # Reproducibility
//! Rollouts of one update run in parallel (rayon). The random stream of rollout
//! `m` of iteration `i` is ChaCha8 seeded with `seed` on stream
//! `(i << 32) | m` (with PEGASUS, Section 5.1, `i = 0` for every iteration, so
//! each update reuses the same random numbers); the method's own draws
//! ([`Method::request`]: perturbations, population samples) use stream
//! `(i << 32) | 0xFFFF_FFFF`. Results are gathered in rollout order, so they
//! are bit-identical for any number of threads.
//!
//! # Example
//! ```
//! use motorskill_estimators::learn::{LearnConfig, PolicyGradient, learn};
//! use motorskill_estimators::{Enac, StepRule};
//! # use motorskill_estimators::learn::{Sample, Task, TaskError};
//! # use motorskill_primitives::exploration::Exploration;
//! # use rand_chacha::ChaCha8Rng;
//! # use rand_distr::{Distribution, StandardNormal};
//! # /// J(θ) = −‖θ − 1‖², one step, action u = θ + ε.
//! # struct Bowl;
//! # impl Task for Bowl {
//! #     fn num_params(&self) -> usize { 2 }
//! #     fn num_steps(&self) -> usize { 1 }
//! #     fn initial_theta(&self) -> Vec<f64> { vec![0.0; 2] }
//! #     fn explore(&self, th: &[f64], ex: &Exploration, rng: &mut ChaCha8Rng) -> Result<Sample, TaskError> {
//! #         let s = ex.sigma();
//! #         let e: Vec<f64> = th.iter().map(|_| s * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, rng)).collect();
//! #         let u: Vec<f64> = th.iter().zip(&e).map(|(t, e)| t + e).collect();
//! #         Ok(Sample { scores: e.iter().map(|e| e / (s * s)).collect(),
//! #             rewards: vec![-u.iter().map(|u| (u - 1.0).powi(2)).sum::<f64>()], ..Sample::default() })
//! #     }
//! #     fn evaluate(&self, th: &[f64]) -> Result<(f64, u64), TaskError> {
//! #         Ok((-th.iter().map(|t| (t - 1.0).powi(2)).sum::<f64>(), 1))
//! #     }
//! # }
//! let mut enac = PolicyGradient::new(Enac::new(), Exploration::white(0.3)?)
//!     .rollouts(10)
//!     .step(StepRule::Fixed { alpha: 2.0 });
//! let config = LearnConfig::default().budget(1000).seed(7);
//! let result = learn(&Bowl, &mut enac, &config, &mut [])?;
//! assert_eq!(result.rollouts, 1000);
//! assert!(result.final_return > -1e-2, "from J(θ0) = -2");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod catalog;
pub mod cmaes;
mod finite_difference;
mod method;
pub mod more;
pub mod pgpe;
pub mod pibb;
mod policy_gradient;
pub mod power;
pub mod reps;
mod schedule;
mod search;
mod task;

use std::ops::ControlFlow;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use thiserror::Error;

pub use catalog::{
    CATALOG, DEFAULT_BATCH, MethodInfo, MethodKind, MethodOptions, MethodParams, Opt, ParamsError,
    ParseMethodKindError, ParseStepKindError, Space, StepKind, Tune, method_names,
};
pub use finite_difference::FdMethod;
pub use method::{Batch, InvalidOption, Method, Problem, Request, Update};
pub use policy_gradient::PolicyGradient;
pub use schedule::{BatchGrowth, FisherShrinkage, Reuse, S2_MEMORY, SigmaAnneal, SnrStep, Trigger};
pub use task::{Extras, Sample, Task, TaskError};

use crate::linalg::norm2;
use crate::{Convergence, EstimatorError, RolloutBatch};

/// Errors of a learning run.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum LearnError {
    /// A task failed.
    #[error(transparent)]
    Task(TaskError),
    /// The method failed (an estimate or a step).
    #[error("iteration {iteration}: {source}")]
    Method {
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
    /// An option of the method or the loop is invalid.
    #[error(transparent)]
    InvalidOption(#[from] InvalidOption),
}

/// Options of the loop itself (Table 1): the budget, the seed of every
/// random stream, PEGASUS. Everything a method alone uses belongs to the
/// method.
///
/// # Example
/// ```
/// use motorskill_estimators::learn::LearnConfig;
/// let config = LearnConfig::default().budget(10_000).seed(3);
/// assert_eq!(config.budget, 10_000);
/// assert!(!config.pegasus);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LearnConfig {
    /// Rollout budget: learning stops before exceeding it.
    pub budget: usize,
    /// Seed of every random stream.
    pub seed: u64,
    /// Reuse the same random numbers every iteration (PEGASUS, Section 5.1).
    pub pegasus: bool,
}

impl Default for LearnConfig {
    /// 1000 rollouts, seed 0, no PEGASUS.
    fn default() -> Self {
        Self {
            budget: 1000,
            seed: 0,
            pegasus: false,
        }
    }
}

impl LearnConfig {
    /// The rollout budget.
    #[must_use]
    pub fn budget(mut self, budget: usize) -> Self {
        self.budget = budget;
        self
    }

    /// The seed of every random stream.
    #[must_use]
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// PEGASUS: the same random numbers every iteration (Section 5.1).
    #[must_use]
    pub fn pegasus(mut self, on: bool) -> Self {
        self.pegasus = on;
        self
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
    /// Normalised gap (docs/definition.md §2.4), where known.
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
    /// Called after every update (and once for the initial θ);
    /// `ControlFlow::Break` stops the run, keeping what was done.
    fn observe(&mut self, info: &IterationInfo<'_>) -> ControlFlow<()>;
}

impl<F: FnMut(&IterationInfo<'_>) -> ControlFlow<()>> Observer for F {
    fn observe(&mut self, info: &IterationInfo<'_>) -> ControlFlow<()> {
        self(info)
    }
}

/// Table 1 line 4 as an observer: stops the run once the test is met on
/// the step norm ‖Δθ‖ and the mean return of the update's rollouts.
impl Observer for Convergence {
    fn observe(&mut self, info: &IterationInfo<'_>) -> ControlFlow<()> {
        if info.iteration == 0 || info.rollout_returns.is_empty() {
            return ControlFlow::Continue(());
        }
        let mean = info.rollout_returns.iter().sum::<f64>() / info.rollout_returns.len() as f64;
        if self.observe_norm(info.step_size, mean) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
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

/// The rollouts one request asked for, run in parallel and gathered in
/// rollout order, with the simulation steps they cost.
enum Gathered {
    Explored,
    Evaluated {
        offsets: Vec<f64>,
        returns: Vec<f64>,
    },
}

/// Runs the learning loop of Table 1: `method` on `task` within the budget of
/// `config`, calling every observer after each update. Rollouts are counted
/// here, not by the method.
pub fn learn(
    task: &dyn Task,
    method: &mut dyn Method,
    config: &LearnConfig,
    observers: &mut [&mut dyn Observer],
) -> Result<LearnResult, LearnError> {
    let k = task.num_params();
    let s = task.num_steps();
    let mut theta = task.initial_theta();
    let stream = |i: u64| if config.pegasus { 0 } else { i };
    let mut pending = Some(first_request(task, method, config, &theta, stream(1))?);
    let (mut j, mut steps, mut extras) = task
        .evaluate_with_extras(&theta)
        .map_err(LearnError::Task)?;
    let mut rollouts: u64 = 0;
    let mut history = vec![IterationSummary {
        iteration: 0,
        rollouts: 0,
        noise_free_return: j,
        gap: task.gap(j),
    }];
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
    let mut stopped = notify(observers, &initial);
    let mut batch = RolloutBatch::new(k, s);
    let mut iteration: u64 = 0;
    while !stopped {
        let next = iteration + 1;
        let stream_iter = stream(next);
        let request = match pending.take() {
            Some(r) => r,
            None => self::request(method, &theta, config.seed, stream_iter, next, k)?,
        };
        let n = request.rollouts(k);
        if rollouts + n as u64 > config.budget as u64 {
            break;
        }
        iteration = next;
        let (gathered, cost) =
            run_request(task, &theta, request, config.seed, stream_iter, &mut batch).map_err(
                |e| match e {
                    RunError::Task(t) => LearnError::Task(t),
                    RunError::Diverged => LearnError::Diverged { iteration },
                    RunError::Batch(source) => LearnError::Method { iteration, source },
                },
            )?;
        let (view, returns): (Batch<'_>, &[f64]) = match &gathered {
            Gathered::Explored => (Batch::Explored(&batch), batch.returns()),
            Gathered::Evaluated { offsets, returns } => {
                (Batch::Evaluated { offsets, returns }, returns)
            }
        };
        let update = apply_update(method, &mut theta, view, iteration)?;
        rollouts += n as u64;
        if theta.iter().any(|t| !t.is_finite()) {
            return Err(LearnError::Diverged { iteration });
        }
        let (jn, c, ex) = task
            .evaluate_with_extras(&theta)
            .map_err(LearnError::Task)?;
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
            gradient_norm: update.gradient_norm,
            step_size: norm2(&update.delta),
            theta: &theta,
            rollout_returns: returns,
            extras: &extras,
        };
        stopped = notify(observers, &info);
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

/// The checks before the first rollout (a budget of at least one update, the
/// method against the task) and the method's first request.
fn first_request(
    task: &dyn Task,
    method: &mut dyn Method,
    config: &LearnConfig,
    theta: &[f64],
    stream_iter: u64,
) -> Result<Request, LearnError> {
    let k = task.num_params();
    if config.budget == 0 {
        return Err(InvalidOption {
            name: "rollouts (budget)",
            reason: "must be at least 1 rollout".into(),
        }
        .into());
    }
    let blocks = task.blocks();
    method.check(&Problem {
        num_params: k,
        num_steps: task.num_steps(),
        blocks: blocks.as_deref(),
    })?;
    let first = request(method, theta, config.seed, stream_iter, 1, k)?;
    let n = first.rollouts(k);
    if n > config.budget {
        return Err(InvalidOption {
            name: "rollouts (budget)",
            reason: format!("{} rollouts do not cover one update of {n}", config.budget),
        }
        .into());
    }
    Ok(first)
}

/// Shows `info` to every observer (all of them, even after one asks to
/// stop); true if any asked to stop.
fn notify(observers: &mut [&mut dyn Observer], info: &IterationInfo<'_>) -> bool {
    let mut stop = false;
    for o in observers.iter_mut() {
        if o.observe(info).is_break() {
            stop = true;
        }
    }
    stop
}

/// The method's update of θ from the batch, applied: θ ← θ + Δθ.
fn apply_update(
    method: &mut dyn Method,
    theta: &mut [f64],
    view: Batch<'_>,
    iteration: u64,
) -> Result<Update, LearnError> {
    let k = theta.len();
    let update = method
        .update(theta, view)
        .map_err(|source| LearnError::Method { iteration, source })?;
    if update.delta.len() != k {
        return Err(LearnError::Method {
            iteration,
            source: EstimatorError::LengthMismatch {
                what: "parameter change",
                expected: k,
                found: update.delta.len(),
            },
        });
    }
    for (t, d) in theta.iter_mut().zip(&update.delta) {
        *t += d;
    }
    Ok(update)
}

/// The method's request for update `iteration`, drawn from its own stream.
fn request(
    method: &mut dyn Method,
    theta: &[f64],
    seed: u64,
    stream_iter: u64,
    iteration: u64,
    k: usize,
) -> Result<Request, LearnError> {
    let mut rng = rollout_rng(seed, stream_iter, u32::MAX);
    let request = method
        .request(theta, &mut rng)
        .map_err(|source| LearnError::Method { iteration, source })?;
    if request.rollouts(k) == 0 {
        return Err(InvalidOption {
            name: "batch (rollouts per update)",
            reason: format!("{} asked for no rollouts", method.name()),
        }
        .into());
    }
    Ok(request)
}

enum RunError {
    Task(TaskError),
    Diverged,
    Batch(EstimatorError),
}

/// Runs the rollouts of `request` in parallel, one random stream each, and
/// gathers them in rollout order: explored rollouts into `batch`, evaluated
/// ones into the returned returns.
fn run_request(
    task: &dyn Task,
    theta: &[f64],
    request: Request,
    seed: u64,
    stream_iter: u64,
    batch: &mut RolloutBatch,
) -> Result<(Gathered, u64), RunError> {
    let k = theta.len();
    match request {
        Request::Explore {
            exploration,
            rollouts,
        } => {
            let samples: Vec<Result<Sample, TaskError>> = (0..rollouts)
                .into_par_iter()
                .map(|m| {
                    let mut rng = rollout_rng(seed, stream_iter, m as u32);
                    task.explore(theta, &exploration, &mut rng)
                })
                .collect();
            batch.clear();
            let mut cost = 0;
            for sample in samples {
                let sample = sample.map_err(RunError::Task)?;
                if sample.rewards.iter().any(|r| !r.is_finite()) {
                    return Err(RunError::Diverged);
                }
                batch
                    .push(&sample.scores, &sample.rewards, None)
                    .map_err(RunError::Batch)?;
                if !sample.block_returns.is_empty() {
                    batch
                        .push_block_returns(&sample.block_returns)
                        .map_err(RunError::Batch)?;
                }
                cost += sample.sim_steps;
            }
            Ok((Gathered::Explored, cost))
        }
        Request::Evaluate { offsets } => {
            if offsets.len() % k.max(1) != 0 {
                return Err(RunError::Batch(EstimatorError::LengthMismatch {
                    what: "perturbations",
                    expected: (offsets.len() / k.max(1) + 1) * k,
                    found: offsets.len(),
                }));
            }
            let evals: Vec<Result<(f64, u64), TaskError>> = offsets
                .par_chunks(k.max(1))
                .map(|d| {
                    let th: Vec<f64> = theta.iter().zip(d).map(|(a, b)| a + b).collect();
                    task.evaluate(&th)
                })
                .collect();
            let mut returns = Vec::with_capacity(evals.len());
            let mut cost = 0;
            for e in evals {
                let (r, c) = e.map_err(RunError::Task)?;
                if !r.is_finite() {
                    return Err(RunError::Diverged);
                }
                returns.push(r);
                cost += c;
            }
            Ok((Gathered::Evaluated { offsets, returns }, cost))
        }
    }
}
