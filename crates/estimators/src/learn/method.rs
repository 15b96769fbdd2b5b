//! The learning-method trait: what a method asks of each rollout, and how it
//! turns a batch into the next θ (the "solver" of argmin's split).

use motorskill_primitives::exploration::Exploration;
use rand_chacha::ChaCha8Rng;

use crate::{EstimatorError, RolloutBatch};

/// The shape of the problem a method is run on, as [`Method::check`] sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Problem<'a> {
    /// Number of parameters K.
    pub num_params: usize,
    /// Steps S of a rollout.
    pub num_steps: usize,
    /// Sizes of the task's per-DOF blocks, if it has them ([`Task::blocks`](super::Task::blocks)).
    pub blocks: Option<&'a [usize]>,
}

/// The rollouts a method asks for in one update.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// `rollouts` rollouts at the current θ with exploration on the actions
    /// (Eq. 10); the method gets them back as [`Batch::Explored`].
    Explore {
        /// Exploration noise on the accelerations.
        exploration: Exploration,
        /// How many rollouts (M).
        rollouts: usize,
    },
    /// Noise-free evaluations of perturbed parameters θ + Δθ_i, no noise on
    /// the actions (finite differences, Table 2; exploration in parameter
    /// space). `offsets` holds the Δθ_i row-major (n × K); the method gets
    /// them back with their returns as [`Batch::Evaluated`].
    Evaluate {
        /// The perturbations Δθ_i, n × K row-major.
        offsets: Vec<f64>,
    },
}

impl Request {
    /// Rollouts this request costs, for `num_params` parameters.
    #[must_use]
    pub fn rollouts(&self, num_params: usize) -> usize {
        match self {
            Request::Explore { rollouts, .. } => *rollouts,
            Request::Evaluate { offsets } => offsets.len() / num_params.max(1),
        }
    }
}

/// The rollouts of one update, as the loop hands them to [`Method::update`].
#[derive(Debug, Clone, Copy)]
pub enum Batch<'a> {
    /// The answer to [`Request::Explore`]: scores, rewards and (for tasks with
    /// per-DOF rewards) per-block returns of every rollout, in rollout order.
    Explored(&'a RolloutBatch),
    /// The answer to [`Request::Evaluate`]: the perturbations as requested and
    /// the noise-free return J(θ + Δθ_i) of each.
    Evaluated {
        /// The perturbations Δθ_i, n × K row-major.
        offsets: &'a [f64],
        /// Their returns.
        returns: &'a [f64],
    },
}

impl Batch<'_> {
    /// The return of every rollout of the batch.
    #[must_use]
    pub fn returns(&self) -> &[f64] {
        match self {
            Batch::Explored(b) => b.returns(),
            Batch::Evaluated { returns, .. } => returns,
        }
    }
}

/// What a method made of a batch.
#[derive(Debug, Clone, PartialEq)]
pub struct Update {
    /// The parameter change Δθ (θ ← θ + Δθ).
    pub delta: Vec<f64>,
    /// Norm of the gradient estimate behind it (0 for methods without one).
    pub gradient_norm: f64,
}

/// An option of a method that does not fit the problem.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid option {name}: {reason}")]
pub struct InvalidOption {
    /// Option name as on the command line.
    pub name: &'static str,
    /// Why.
    pub reason: String,
}

/// A learning method: the paper's estimators with their step rules, or any
/// other episodic method (a user's own included).
///
/// A method owns what it needs (its estimator, step rule, exploration and
/// state); the loop ([`learn`](super::learn)) owns the rollouts, random
/// streams, budget, threads and observers. Each update the loop calls
/// [`request`](Self::request), runs the requested rollouts in parallel with
/// one random stream per rollout, and calls [`update`](Self::update) with
/// them in rollout order. The loop checks the budget after the request: a
/// request whose rollouts no longer fit the budget ends the run without an
/// update, so `request` should leave the method's state as `update` expects
/// to find it (sample in `request`, adapt in `update`).
///
/// # Example
/// A method of one's own: hill climbing on noise-free returns of ±δ
/// perturbations of one random coordinate.
/// ```
/// use motorskill_estimators::learn::{Batch, InvalidOption, Method, Problem, Request, Update};
/// use motorskill_estimators::EstimatorError;
/// use rand::RngExt;
/// use rand_chacha::ChaCha8Rng;
///
/// struct Coordinate { delta: f64 }
///
/// impl Method for Coordinate {
///     fn name(&self) -> String { "coordinate".into() }
///     fn check(&self, _: &Problem<'_>) -> Result<(), InvalidOption> { Ok(()) }
///     fn request(&mut self, theta: &[f64], rng: &mut ChaCha8Rng) -> Result<Request, EstimatorError> {
///         let i = rng.random_range(0..theta.len());
///         let mut offsets = vec![0.0; 2 * theta.len()];
///         offsets[i] = self.delta;
///         offsets[theta.len() + i] = -self.delta;
///         Ok(Request::Evaluate { offsets })
///     }
///     fn update(&mut self, theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError> {
///         let Batch::Evaluated { offsets, returns } = batch else { unreachable!() };
///         let best = if returns[0] >= returns[1] { 0 } else { 1 };
///         let k = theta.len();
///         Ok(Update { delta: offsets[best * k..(best + 1) * k].to_vec(), gradient_norm: 0.0 })
///     }
/// }
/// # let _ = Coordinate { delta: 0.1 };
/// ```
pub trait Method: Send {
    /// The method's name, as in logs and errors.
    fn name(&self) -> String;

    /// Checks the method's options against the problem before the first
    /// update (e.g. enough rollouts per update for K parameters).
    fn check(&self, problem: &Problem<'_>) -> Result<(), InvalidOption>;

    /// The rollouts of the next update at `theta`. `rng` is the update's own
    /// stream (for perturbations, population samples, …).
    fn request(&mut self, theta: &[f64], rng: &mut ChaCha8Rng) -> Result<Request, EstimatorError>;

    /// Turns the requested rollouts into the next step.
    fn update(&mut self, theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError>;
}

impl<M: Method + ?Sized> Method for Box<M> {
    fn name(&self) -> String {
        (**self).name()
    }
    fn check(&self, problem: &Problem<'_>) -> Result<(), InvalidOption> {
        (**self).check(problem)
    }
    fn request(&mut self, theta: &[f64], rng: &mut ChaCha8Rng) -> Result<Request, EstimatorError> {
        (**self).request(theta, rng)
    }
    fn update(&mut self, theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError> {
        (**self).update(theta, batch)
    }
}
