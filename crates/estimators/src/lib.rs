//! Episodic policy-gradient estimators of Peters & Schaal (2008),
//! *Reinforcement learning of motor skills with policy gradients*,
//! Sections 2–4, Tables 1–6.
//!
//! The crate knows nothing of tasks: it takes a [`RolloutBatch`] (M
//! rollouts of per-step scores ψ_k, rewards r_k and weights a_k) and returns
//! an [`Estimate`] (gradient plus diagnostics). Five estimators, named as on
//! the command line ([`EstimatorKind`]):
//!
//! | name | type | paper |
//! |---|---|---|
//! | `fd` | [`FiniteDifference`] | Table 2, Eq. 13 |
//! | `reinforce` | [`Reinforce`] | Table 3 |
//! | `gpomdp` | [`Gpomdp`] | Table 4, Eq. 24 |
//! | `enac` | [`Enac`] | Table 5, Eq. 44–47 |
//! | `enac-tv` | [`EnacTv`] | Table 6, Eq. 48–50 |
//!
//! An update rule ([`StepRule`], Table 1 / Eq. 35) turns an estimate into a
//! parameter change; [`Convergence`] is the test of Table 1 line 4. The
//! [`lqr`] module is the test bed of Example 2 / Fig. 1 with a closed-form
//! return, gradient and Fisher matrix; [`batch_file`] reads the JSON batch
//! files of docs/definition.md §3.1.
//!
//! All linear algebra goes through faer, sequentially, so every result is
//! bit-identical across runs and thread counts.
//!
//! # Example
//! ```
//! use motorskill_estimators::{EstimatorKind, StepRule, lqr::Lqr};
//! let lqr = Lqr::default();
//! let batch = lqr.sample_batch([-0.2, 0.5], 50, 1)?;
//! let estimator = EstimatorKind::Enac.build();
//! let est = estimator.estimate(&batch)?;
//! let step = StepRule::NaturalKl { epsilon: 0.01 }.step(&est)?;
//! assert_eq!(step.len(), 2);
//! # Ok::<(), motorskill_estimators::EstimatorError>(())
//! ```

#![warn(missing_docs)]

mod batch;
pub mod batch_file;
mod enac;
mod enac_tv;
mod error;
mod estimate;
mod fd;
pub mod learn;
mod linalg;
pub mod lqr;
mod step;
mod vanilla;

use std::fmt;
use std::str::FromStr;

pub use batch::RolloutBatch;
pub use enac::{DEFAULT_MAX_CONDITION, Enac, SolveOptions};
pub use enac_tv::EnacTv;
pub use error::EstimatorError;
pub use estimate::{Estimate, Fisher};
pub use fd::{FdReference, FiniteDifference, kiefer_wolfowitz, spsa};
pub use linalg::Regularization;
pub use step::{Convergence, StepRule};
pub use vanilla::{Gpomdp, GpomdpForm, Reinforce, VanillaBaseline};

/// A policy-gradient estimator: a batch of rollouts in, an estimate out.
///
/// Every estimator of this crate is `Send + Sync` and holds only options,
/// so one value can serve many threads.
pub trait GradientEstimator {
    /// Which estimator this is.
    fn kind(&self) -> EstimatorKind;

    /// Estimates the gradient from `batch`.
    fn estimate(&self, batch: &RolloutBatch) -> Result<Estimate, EstimatorError>;

    /// The fewest rollouts for which [`estimate`](Self::estimate) can succeed
    /// with these options on `num_params` parameters.
    fn min_rollouts(&self, num_params: usize) -> usize;

    /// Checks the options against rollouts of `num_steps` steps, before any
    /// batch is estimated (bad regularisation, segments out of range, …).
    fn check_options(&self, _num_steps: usize) -> Result<(), EstimatorError> {
        Ok(())
    }
}

impl<E: GradientEstimator + ?Sized> GradientEstimator for Box<E> {
    fn kind(&self) -> EstimatorKind {
        (**self).kind()
    }
    fn estimate(&self, batch: &RolloutBatch) -> Result<Estimate, EstimatorError> {
        (**self).estimate(batch)
    }
    fn min_rollouts(&self, num_params: usize) -> usize {
        (**self).min_rollouts(num_params)
    }
    fn check_options(&self, num_steps: usize) -> Result<(), EstimatorError> {
        (**self).check_options(num_steps)
    }
}

/// The five estimators, by their command-line names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EstimatorKind {
    /// `fd`: finite differences (Table 2).
    Fd,
    /// `reinforce`: episodic REINFORCE (Table 3).
    Reinforce,
    /// `gpomdp`: G(PO)MDP (Table 4).
    Gpomdp,
    /// `enac`: episodic natural actor-critic, constant baseline (Table 5).
    Enac,
    /// `enac-tv`: episodic natural actor-critic, time-variant baseline (Table 6).
    EnacTv,
}

impl EstimatorKind {
    /// All five, in the paper's order.
    pub const ALL: [EstimatorKind; 5] = [
        EstimatorKind::Fd,
        EstimatorKind::Reinforce,
        EstimatorKind::Gpomdp,
        EstimatorKind::Enac,
        EstimatorKind::EnacTv,
    ];

    /// The command-line name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            EstimatorKind::Fd => "fd",
            EstimatorKind::Reinforce => "reinforce",
            EstimatorKind::Gpomdp => "gpomdp",
            EstimatorKind::Enac => "enac",
            EstimatorKind::EnacTv => "enac-tv",
        }
    }

    /// True for the natural-gradient estimators.
    #[must_use]
    pub fn is_natural(self) -> bool {
        matches!(self, EstimatorKind::Enac | EstimatorKind::EnacTv)
    }

    /// The estimator with default options.
    #[must_use]
    pub fn build(self) -> Box<dyn GradientEstimator + Send + Sync> {
        match self {
            EstimatorKind::Fd => Box::new(FiniteDifference::new()),
            EstimatorKind::Reinforce => Box::new(Reinforce::new()),
            EstimatorKind::Gpomdp => Box::new(Gpomdp::new()),
            EstimatorKind::Enac => Box::new(Enac::new()),
            EstimatorKind::EnacTv => Box::new(EnacTv::new()),
        }
    }

    /// The estimator with the given regularisation (ignored by the vanilla
    /// estimators, which invert nothing).
    #[must_use]
    pub fn build_with(
        self,
        regularization: Regularization,
    ) -> Box<dyn GradientEstimator + Send + Sync> {
        match self {
            EstimatorKind::Fd => Box::new(FiniteDifference::new().regularization(regularization)),
            EstimatorKind::Enac => Box::new(Enac::new().regularization(regularization)),
            EstimatorKind::EnacTv => Box::new(EnacTv::new().regularization(regularization)),
            other => other.build(),
        }
    }
}

/// Serialized as its command-line name.
impl serde::Serialize for EstimatorKind {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl fmt::Display for EstimatorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown estimator name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown estimator `{name}` (expected one of fd, reinforce, gpomdp, enac, enac-tv)")]
pub struct ParseEstimatorKindError {
    /// The rejected name.
    pub name: String,
}

impl FromStr for EstimatorKind {
    type Err = ParseEstimatorKindError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        EstimatorKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| ParseEstimatorKindError {
                name: s.to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_send_sync<T: Send + Sync>() {}

    #[test]
    fn names_round_trip_and_types_are_send_sync() {
        for k in EstimatorKind::ALL {
            assert_eq!(k.name().parse::<EstimatorKind>().unwrap(), k);
            assert_eq!(k.to_string(), k.name());
            assert_eq!(k.build().kind(), k);
        }
        assert!("enac_tv".parse::<EstimatorKind>().is_err());
        assert_send_sync::<FiniteDifference>();
        assert_send_sync::<Reinforce>();
        assert_send_sync::<Gpomdp>();
        assert_send_sync::<Enac>();
        assert_send_sync::<EnacTv>();
        assert_send_sync::<RolloutBatch>();
        assert_send_sync::<Estimate>();
    }
}
