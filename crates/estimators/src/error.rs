//! The error type of every fallible operation in this crate.

/// Why a batch, an estimate or a step could not be produced.
///
/// Every variant names the offending input; none of them is a bug in the
/// caller's program except where noted. Ill-conditioned and singular Fisher
/// matrices are *expected* outcomes of small or degenerate batches: the
/// documented remedy is [`Regularization::Tikhonov`](crate::Regularization)
/// or [`Regularization::PseudoInverse`](crate::Regularization), chosen by the
/// caller.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EstimatorError {
    /// A slice has the wrong length.
    #[error("{what}: expected length {expected}, found {found}")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// The length required by the batch's dimensions.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A value is NaN or infinite.
    #[error("{what} of rollout {rollout} is not finite at index {index}")]
    NonFinite {
        /// Which input (`scores`, `rewards`, `weights`, `perturbation`, ...).
        what: &'static str,
        /// The rollout (row) it belongs to.
        rollout: usize,
        /// The flat index inside that rollout's slice.
        index: usize,
    },
    /// A batch was created with zero parameters or zero steps.
    #[error(
        "invalid batch dimensions: {num_params} parameters and {num_steps} steps (both must be at least 1)"
    )]
    InvalidDimensions {
        /// Number of policy parameters K.
        num_params: usize,
        /// Number of time steps per rollout (H + 1).
        num_steps: usize,
    },
    /// The batch holds no rollouts.
    #[error("the rollout batch is empty")]
    EmptyBatch,
    /// Too few rollouts for an unregularised regression.
    #[error(
        "{estimator} needs at least {needed} rollouts for {num_params} parameters without regularisation, found {found}; \
         collect more rollouts or choose Tikhonov or pseudo-inverse regularisation"
    )]
    NotEnoughRollouts {
        /// Estimator name (`enac`, `enac-tv`, `fd`).
        estimator: &'static str,
        /// Minimum number of rollouts.
        needed: usize,
        /// Rollouts in the batch.
        found: usize,
        /// Number of parameters (of the block, for block-diagonal eNAC).
        num_params: usize,
    },
    /// A matrix that must be inverted is singular (or, for a symmetric one,
    /// not positive definite).
    #[error(
        "{matrix} is singular or not positive definite; use Tikhonov regularisation or the pseudo-inverse"
    )]
    SingularMatrix {
        /// Which matrix (with the paper's table and line).
        matrix: &'static str,
    },
    /// A matrix is invertible but too ill-conditioned to trust its inverse.
    #[error(
        "{matrix} is ill-conditioned (condition number {condition_number:.3e} exceeds {limit:.3e}); \
         use Tikhonov regularisation or the pseudo-inverse"
    )]
    IllConditioned {
        /// Which matrix.
        matrix: &'static str,
        /// Its 1-norm condition number κ₁ = ‖A‖₁‖A⁻¹‖₁.
        condition_number: f64,
        /// The limit set on the estimator.
        limit: f64,
    },
    /// A computed matrix has non-finite entries (overflow in the sums).
    #[error("{matrix} has non-finite entries (overflow in the batch sums?)")]
    NonFiniteMatrix {
        /// Which matrix.
        matrix: &'static str,
    },
    /// An option or model constant is out of its domain.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// The KL-bounded step was asked for an estimate without a Fisher matrix.
    #[error("the estimate carries no Fisher matrix, which the KL-bounded step (Eq. 35) needs")]
    MissingFisher,
    /// The direction has a zero or negative Fisher norm.
    #[error(
        "the step direction has Fisher norm dᵀFd = {value:e} <= 0; it cannot be scaled to a KL bound"
    )]
    NonPositiveCurvature {
        /// The quadratic form dᵀFd.
        value: f64,
    },
    /// `fd` was run on a batch that carries no parameter perturbations.
    #[error(
        "finite differences need parameter perturbations: fill the batch with push_perturbed \
         or call FiniteDifference::estimate_fd"
    )]
    MissingPerturbations,
    /// A batch would mix rollouts with and without parameter perturbations.
    #[error("a batch cannot mix perturbed (finite-difference) and exploring rollouts")]
    MixedBatch,
    /// A learning method got another kind of batch than it requested
    /// ([`learn::Request`](crate::learn::Request)).
    #[error("the method asked for {expected} rollouts but got another kind of batch")]
    WrongBatch {
        /// "explored" or "evaluated".
        expected: &'static str,
    },
    /// Block sizes for a block-diagonal Fisher do not partition the parameters.
    #[error(
        "block sizes {sizes:?} must all be positive and sum to the number of parameters {num_params}"
    )]
    InvalidBlocks {
        /// The given block sizes.
        sizes: Vec<usize>,
        /// Number of parameters K.
        num_params: usize,
    },
    /// A numerical decomposition did not converge (eigen or singular values).
    #[error("the {what} decomposition did not converge")]
    NoConvergence {
        /// Which decomposition.
        what: &'static str,
    },
}
