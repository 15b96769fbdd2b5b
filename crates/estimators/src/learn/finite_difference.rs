//! Finite differences (Table 2) on the loop: θ is perturbed at the start of
//! each episode and evaluated without exploration (Section 5.1).

use rand_chacha::ChaCha8Rng;

use super::method::{Batch, InvalidOption, Method, Problem, Request, Update};
use super::policy_gradient::{check_rollouts, check_step, option_error};
use crate::{
    EstimatorError, FdReference, FiniteDifference, GradientEstimator, Regularization, StepRule,
    spsa,
};

/// Finite-difference learning (Table 2, Eq. 13): each update draws an SPSA
/// design of M − 1 perturbations ±δ on every parameter plus the unperturbed
/// θ (forward reference), evaluates each noise-free, regresses the gradient
/// and steps θ by α g (Eq. 11).
///
/// The regression defaults to the pseudo-inverse (rcond 1e-10): random sign
/// designs can be rank deficient, and the minimum-norm solution is then the
/// natural reading of Eq. 13.
///
/// # Example
/// ```
/// use motorskill_estimators::learn::FdMethod;
/// let fd = FdMethod::new().rollouts(15).delta(0.1).alpha(0.3);
/// assert_eq!(fd.rollouts_per_update(), Some(15));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct FdMethod {
    estimator: FiniteDifference,
    delta: f64,
    alpha: f64,
    /// M; `None`: K + 1.
    rollouts: Option<usize>,
}

impl Default for FdMethod {
    /// δ = 1, α = 0.1, M = K + 1 (the fewest Eq. 13's regression takes),
    /// pseudo-inverse regression.
    fn default() -> Self {
        Self {
            estimator: FiniteDifference::new()
                .regularization(Regularization::PseudoInverse { rcond: 1e-10 }),
            delta: 1.0,
            alpha: 0.1,
            rollouts: None,
        }
    }
}

impl FdMethod {
    /// The defaults of [`Default`].
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Perturbation size δ.
    #[must_use]
    pub fn delta(mut self, delta: f64) -> Self {
        self.delta = delta;
        self
    }

    /// Learning rate α of Eq. 11.
    #[must_use]
    pub fn alpha(mut self, alpha: f64) -> Self {
        self.alpha = alpha;
        self
    }

    /// Rollouts per update M (the unperturbed θ and M − 1 perturbations).
    #[must_use]
    pub fn rollouts(mut self, m: usize) -> Self {
        self.rollouts = Some(m);
        self
    }

    /// Regularisation of the regression.
    #[must_use]
    pub fn regularization(mut self, reg: Regularization) -> Self {
        self.estimator = self.estimator.regularization(reg);
        self
    }

    /// Rollouts per update M, where set (else K + 1).
    #[must_use]
    pub fn rollouts_per_update(&self) -> Option<usize> {
        self.rollouts
    }
}

impl Method for FdMethod {
    fn name(&self) -> String {
        "fd".into()
    }

    fn check(&self, problem: &Problem<'_>) -> Result<(), InvalidOption> {
        check_rollouts(
            "fd",
            self.rollouts.unwrap_or(problem.num_params + 1),
            self.estimator.min_rollouts(problem.num_params),
            problem.num_params,
        )?;
        if !(self.delta.is_finite() && self.delta > 0.0) {
            return Err(InvalidOption {
                name: "fd-delta",
                reason: format!("must be finite and > 0, got {}", self.delta),
            });
        }
        check_step(&StepRule::Fixed { alpha: self.alpha })?;
        self.estimator
            .check_options(problem.num_steps)
            .map_err(option_error)
    }

    fn request(&mut self, theta: &[f64], rng: &mut ChaCha8Rng) -> Result<Request, EstimatorError> {
        let offsets = spsa(
            theta.len(),
            self.delta,
            self.rollouts.unwrap_or(theta.len() + 1) - 1,
            FdReference::Forward,
            rng,
        )?;
        Ok(Request::Evaluate { offsets })
    }

    fn update(&mut self, _theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError> {
        let Batch::Evaluated { offsets, returns } = batch else {
            return Err(EstimatorError::WrongBatch {
                expected: "evaluated",
            });
        };
        let estimate = self.estimator.estimate_fd(offsets, returns)?;
        let delta = StepRule::Fixed { alpha: self.alpha }.step(&estimate)?;
        Ok(Update {
            delta,
            gradient_norm: crate::linalg::norm2(&estimate.gradient),
        })
    }
}
