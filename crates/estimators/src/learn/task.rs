//! What the loop asks of a task: exploratory rollouts and noise-free
//! evaluations (the "problem" of argmin's problem / solver / executor split).

use motorskill_primitives::PrimitiveError;
use motorskill_primitives::exploration::Exploration;
use rand_chacha::ChaCha8Rng;

/// The boxed error a [`TaskError`] carries.
type BoxedError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Any error a task reports. The loop passes it on as
/// [`LearnError::Task`](super::LearnError::Task); a caller can tell a diverged
/// simulation (a property of the θ tried, which an experiment may score as a
/// failure) from every other error by the variant. Both show and chain the
/// task's own error. Strings, boxed errors and [`PrimitiveError`] convert
/// into [`TaskError::Failed`] with `?` and `.into()`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TaskError {
    /// The task's simulation produced a non-finite state.
    #[error(transparent)]
    Diverged {
        /// The simulator's error.
        source: BoxedError,
    },
    /// Any other failure (a bad θ, a bad σ, …).
    #[error(transparent)]
    Failed {
        /// The task's error.
        source: BoxedError,
    },
}

impl TaskError {
    /// A diverged simulation, `source` the simulator's error.
    pub fn diverged(source: impl Into<BoxedError>) -> Self {
        Self::Diverged {
            source: source.into(),
        }
    }

    /// Any other failure.
    pub fn failed(source: impl Into<BoxedError>) -> Self {
        Self::Failed {
            source: source.into(),
        }
    }

    /// Whether this is [`TaskError::Diverged`].
    pub fn is_diverged(&self) -> bool {
        matches!(self, Self::Diverged { .. })
    }
}

impl From<BoxedError> for TaskError {
    fn from(source: BoxedError) -> Self {
        Self::Failed { source }
    }
}

impl From<&str> for TaskError {
    fn from(message: &str) -> Self {
        Self::failed(message)
    }
}

impl From<String> for TaskError {
    fn from(message: String) -> Self {
        Self::failed(message)
    }
}

impl From<PrimitiveError> for TaskError {
    fn from(e: PrimitiveError) -> Self {
        Self::failed(e)
    }
}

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
    /// (Eq. 53); empty otherwise. They travel in the batch
    /// ([`RolloutBatch::block_returns`](crate::RolloutBatch::block_returns)).
    pub block_returns: Vec<f64>,
    /// Simulation steps this rollout cost (policy steps, plus physics steps
    /// for simulated tasks).
    pub sim_steps: u64,
}

/// A task the learning loop can drive: a policy with K parameters on an
/// episode of S steps.
///
/// `Sync` because the loop runs the rollouts of one update in parallel.
pub trait Task: Sync {
    /// Number of parameters K.
    fn num_params(&self) -> usize;
    /// Number of steps S of a rollout.
    fn num_steps(&self) -> usize;
    /// Initial parameters θ0.
    fn initial_theta(&self) -> Vec<f64>;
    /// Runs one rollout at θ with exploration on the actions (Eq. 10), drawing
    /// its noise from `rng`.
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
    /// Normalised gap of a noise-free return (docs/definition.md §2.4), where
    /// the optimum is known.
    fn gap(&self, _noise_free_return: f64) -> Option<f64> {
        None
    }
    /// Sizes of the per-DOF blocks whose returns [`Sample::block_returns`]
    /// carries (block-diagonal Fisher, Section 5.2); `None` for one block.
    fn blocks(&self) -> Option<Vec<usize>> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn task_errors_show_and_chain_their_source() {
        let e = TaskError::diverged(std::io::Error::other("the simulation diverged at step 3"));
        assert!(e.is_diverged());
        assert_eq!(e.to_string(), "the simulation diverged at step 3");
        let e: TaskError = "bad θ".into();
        assert!(!e.is_diverged());
        assert_eq!(e.to_string(), "bad θ");
        assert!(matches!(e, TaskError::Failed { .. }));
    }
}
