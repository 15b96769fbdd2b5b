//! The paper's likelihood-ratio methods on the loop: REINFORCE (Table 3),
//! G(PO)MDP (Table 4) and eNAC (Tables 5 and 6), each an estimator with an
//! update rule (Table 1) and exploration on the actions (Eq. 10).

use motorskill_primitives::exploration::Exploration;
use rand_chacha::ChaCha8Rng;

use super::method::{Batch, InvalidOption, Method, Problem, Request, Update};
use crate::{EstimatorError, GradientEstimator, StepRule};

/// A likelihood-ratio policy-gradient method: each update explores M
/// rollouts at θ with noise on the accelerations (Eq. 10), estimates the
/// gradient with `E`, and steps θ by the [`StepRule`] (Table 1).
///
/// For tasks with per-DOF rewards (the T-ball, Section 5.2) give the eNAC
/// estimator its blocks ([`Enac::block_diagonal`](crate::Enac::block_diagonal)):
/// the per-block returns travel in the batch and each block of the natural
/// gradient is fitted to its own return.
///
/// # Example
/// ```
/// use motorskill_estimators::learn::PolicyGradient;
/// use motorskill_estimators::{Enac, StepRule};
/// use motorskill_primitives::exploration::Exploration;
///
/// let enac = PolicyGradient::new(Enac::new(), Exploration::white(0.3).unwrap())
///     .rollouts(15)
///     .step(StepRule::Fixed { alpha: 1.0 });
/// assert_eq!(enac.rollouts_per_update(), 15);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyGradient<E> {
    estimator: E,
    exploration: Exploration,
    step: StepRule,
    rollouts: usize,
}

impl<E: GradientEstimator> PolicyGradient<E> {
    /// `estimator` with exploration `exploration`, M = 15 rollouts per update
    /// and a fixed step α = 0.1.
    #[must_use]
    pub fn new(estimator: E, exploration: Exploration) -> Self {
        Self {
            estimator,
            exploration,
            step: StepRule::Fixed { alpha: 0.1 },
            rollouts: 15,
        }
    }

    /// Rollouts per update M.
    #[must_use]
    pub fn rollouts(mut self, m: usize) -> Self {
        self.rollouts = m;
        self
    }

    /// The update rule.
    #[must_use]
    pub fn step(mut self, step: StepRule) -> Self {
        self.step = step;
        self
    }

    /// Rollouts per update M.
    #[must_use]
    pub fn rollouts_per_update(&self) -> usize {
        self.rollouts
    }

    /// The estimator.
    pub fn estimator(&self) -> &E {
        &self.estimator
    }
}

impl<E: GradientEstimator + Send> Method for PolicyGradient<E> {
    fn name(&self) -> String {
        self.estimator.kind().name().to_string()
    }

    fn check(&self, problem: &Problem<'_>) -> Result<(), InvalidOption> {
        check_rollouts(
            &self.name(),
            self.rollouts,
            self.estimator.min_rollouts(problem.num_params),
            problem.num_params,
        )?;
        check_step(&self.step)?;
        self.estimator
            .check_options(problem.num_steps)
            .map_err(option_error)
    }

    fn request(
        &mut self,
        _theta: &[f64],
        _rng: &mut ChaCha8Rng,
    ) -> Result<Request, EstimatorError> {
        Ok(Request::Explore {
            exploration: self.exploration,
            rollouts: self.rollouts,
        })
    }

    fn update(&mut self, _theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError> {
        let Batch::Explored(batch) = batch else {
            return Err(EstimatorError::WrongBatch {
                expected: "explored",
            });
        };
        let estimate = self.estimator.estimate(batch)?;
        let delta = self.step.step(&estimate)?;
        Ok(Update {
            delta,
            gradient_norm: crate::linalg::norm2(&estimate.gradient),
        })
    }
}

/// `m` rollouts per update against the `need` of a method named `name`.
pub(super) fn check_rollouts(
    name: &str,
    m: usize,
    need: usize,
    num_params: usize,
) -> Result<(), InvalidOption> {
    if m == 0 {
        return Err(InvalidOption {
            name: "batch (rollouts per update)",
            reason: "must be at least 1".into(),
        });
    }
    if m < need {
        return Err(InvalidOption {
            name: "batch (rollouts per update)",
            reason: format!(
                "{name} needs at least {need} rollouts per update for {num_params} parameters, got {m}"
            ),
        });
    }
    Ok(())
}

/// A step rule whose parameters are valid (the KL rule may still lack a
/// Fisher matrix here; the estimate brings it).
pub(super) fn check_step(step: &StepRule) -> Result<(), InvalidOption> {
    match step.step_direction(&[0.0], None) {
        Err(e) if !matches!(e, EstimatorError::MissingFisher) => Err(InvalidOption {
            name: "step",
            reason: e.to_string(),
        }),
        _ => Ok(()),
    }
}

/// An estimator's option error under the option's command-line name.
pub(super) fn option_error(e: EstimatorError) -> InvalidOption {
    let name = match e {
        EstimatorError::InvalidParameter {
            name: "time segments",
            ..
        } => "tv-segments",
        EstimatorError::InvalidParameter {
            name: "max_condition",
            ..
        } => "max-condition",
        _ => "regularization",
    };
    InvalidOption {
        name,
        reason: e.to_string(),
    }
}
