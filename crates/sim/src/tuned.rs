//! The tuned defaults of the paper's five methods on the four 1-DOF
//! benchmarks: exploration σ and update rule chosen by `motorskill compare`'s
//! grid search at the defaults (BENCHMARKS.md §1), as a typed table that
//! `learn`, `compare` and library users share, and the method each row
//! builds ([`tuned_method`]).
//!
//! The table is generated: `motorskill compare --out DIR` writes
//! `DIR/tuning.rs` in this format (10 tuning seeds from 1000, 1000 rollouts
//! each); copy its `TUNED` table here.

use motorskill_estimators::learn::{FdMethod, Method, PolicyGradient};
use motorskill_estimators::{
    Enac, EnacTv, EstimatorKind, Gpomdp, GradientEstimator, Reinforce, StepRule,
};
use motorskill_primitives::error::PrimitiveError;
use motorskill_primitives::exploration::Exploration;

use crate::benchmark::{PolicyKind, TaskKind};

/// Rollouts per update M of every method by default.
pub const DEFAULT_BATCH: usize = 15;

/// One tuned configuration: a method on a (policy, task).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tuned {
    /// Movement representation.
    pub policy: PolicyKind,
    /// Task.
    pub task: TaskKind,
    /// Estimator.
    pub estimator: EstimatorKind,
    /// Exploration σ on the accelerations (unused by `fd`, which perturbs θ).
    pub sigma: f64,
    /// Update rule and its size (α or ε).
    pub step: StepRule,
}

const fn tuned(
    policy: PolicyKind,
    task: TaskKind,
    estimator: EstimatorKind,
    sigma: f64,
    step: StepRule,
) -> Tuned {
    Tuned {
        policy,
        task,
        estimator,
        sigma,
        step,
    }
}

/// The tuned table: every estimator on every (policy, task).
pub const TUNED: &[Tuned] = &[
    tuned(
        PolicyKind::Dmp,
        TaskKind::Reach,
        EstimatorKind::Fd,
        1.0,
        StepRule::Fixed { alpha: 0.3 },
    ),
    tuned(
        PolicyKind::Dmp,
        TaskKind::Reach,
        EstimatorKind::Reinforce,
        0.1,
        StepRule::Fixed { alpha: 0.1 },
    ),
    tuned(
        PolicyKind::Dmp,
        TaskKind::Reach,
        EstimatorKind::Gpomdp,
        0.1,
        StepRule::Fixed { alpha: 0.1 },
    ),
    tuned(
        PolicyKind::Dmp,
        TaskKind::Reach,
        EstimatorKind::Enac,
        0.3,
        StepRule::Fixed { alpha: 1.0 },
    ),
    tuned(
        PolicyKind::Dmp,
        TaskKind::Reach,
        EstimatorKind::EnacTv,
        1.0,
        StepRule::NaturalKl { epsilon: 10.0 },
    ),
    tuned(
        PolicyKind::Dmp,
        TaskKind::Via,
        EstimatorKind::Fd,
        1.0,
        StepRule::Fixed { alpha: 0.1 },
    ),
    tuned(
        PolicyKind::Dmp,
        TaskKind::Via,
        EstimatorKind::Reinforce,
        0.3,
        StepRule::Fixed { alpha: 0.1 },
    ),
    tuned(
        PolicyKind::Dmp,
        TaskKind::Via,
        EstimatorKind::Gpomdp,
        0.1,
        StepRule::Fixed { alpha: 0.1 },
    ),
    tuned(
        PolicyKind::Dmp,
        TaskKind::Via,
        EstimatorKind::Enac,
        0.1,
        StepRule::Fixed { alpha: 10.0 },
    ),
    tuned(
        PolicyKind::Dmp,
        TaskKind::Via,
        EstimatorKind::EnacTv,
        0.1,
        StepRule::NaturalKl { epsilon: 1000.0 },
    ),
    tuned(
        PolicyKind::Spline,
        TaskKind::Reach,
        EstimatorKind::Fd,
        1.0,
        StepRule::Fixed { alpha: 3e-5 },
    ),
    tuned(
        PolicyKind::Spline,
        TaskKind::Reach,
        EstimatorKind::Reinforce,
        0.1,
        StepRule::Fixed { alpha: 3e-6 },
    ),
    tuned(
        PolicyKind::Spline,
        TaskKind::Reach,
        EstimatorKind::Gpomdp,
        0.1,
        StepRule::Fixed { alpha: 1e-5 },
    ),
    tuned(
        PolicyKind::Spline,
        TaskKind::Reach,
        EstimatorKind::Enac,
        0.1,
        StepRule::NaturalKl { epsilon: 300.0 },
    ),
    tuned(
        PolicyKind::Spline,
        TaskKind::Reach,
        EstimatorKind::EnacTv,
        0.1,
        StepRule::NaturalKl { epsilon: 3000.0 },
    ),
    tuned(
        PolicyKind::Spline,
        TaskKind::Via,
        EstimatorKind::Fd,
        1.0,
        StepRule::Fixed { alpha: 3e-7 },
    ),
    tuned(
        PolicyKind::Spline,
        TaskKind::Via,
        EstimatorKind::Reinforce,
        0.3,
        StepRule::Fixed { alpha: 1e-7 },
    ),
    tuned(
        PolicyKind::Spline,
        TaskKind::Via,
        EstimatorKind::Gpomdp,
        0.1,
        StepRule::Fixed { alpha: 1e-7 },
    ),
    tuned(
        PolicyKind::Spline,
        TaskKind::Via,
        EstimatorKind::Enac,
        0.1,
        StepRule::Fixed { alpha: 30.0 },
    ),
    tuned(
        PolicyKind::Spline,
        TaskKind::Via,
        EstimatorKind::EnacTv,
        0.1,
        StepRule::NaturalKl { epsilon: 10000.0 },
    ),
];

/// The tuned row of an estimator on a (policy, task).
#[must_use]
pub fn lookup(
    policy: PolicyKind,
    task: TaskKind,
    estimator: EstimatorKind,
) -> Option<&'static Tuned> {
    TUNED
        .iter()
        .find(|t| t.policy == policy && t.task == task && t.estimator == estimator)
}

/// Default perturbation size δ of `fd` per representation (DMP weights are
/// O(10), spline nodes O(1)).
#[must_use]
pub fn default_fd_delta(policy: PolicyKind) -> f64 {
    match policy {
        PolicyKind::Dmp => 1.0,
        PolicyKind::Spline => 0.01,
    }
}

/// The method of a tuned row with M = [`DEFAULT_BATCH`]: `fd` as
/// [`FdMethod`] (δ of [`default_fd_delta`], α of the row), the others as
/// [`PolicyGradient`] with their estimator's default options.
///
/// # Example
/// ```
/// use motorskill_estimators::EstimatorKind;
/// use motorskill_sim::benchmark::{PolicyKind, TaskKind};
/// use motorskill_sim::tuned::{lookup, tuned_method};
///
/// let row = lookup(PolicyKind::Dmp, TaskKind::Reach, EstimatorKind::Enac).unwrap();
/// let method = tuned_method(row)?;
/// assert_eq!(method.name(), "enac");
/// # Ok::<(), motorskill_primitives::error::PrimitiveError>(())
/// ```
pub fn tuned_method(row: &Tuned) -> Result<Box<dyn Method>, PrimitiveError> {
    fn pg<E: GradientEstimator + Send + 'static>(
        e: E,
        row: &Tuned,
    ) -> Result<Box<dyn Method>, PrimitiveError> {
        Ok(Box::new(
            PolicyGradient::new(e, Exploration::white(row.sigma)?)
                .rollouts(DEFAULT_BATCH)
                .step(row.step),
        ))
    }
    match row.estimator {
        EstimatorKind::Fd => {
            let alpha = match row.step {
                StepRule::Fixed { alpha } => alpha,
                StepRule::NaturalKl { epsilon } => epsilon,
            };
            Ok(Box::new(
                FdMethod::new()
                    .rollouts(DEFAULT_BATCH)
                    .delta(default_fd_delta(row.policy))
                    .alpha(alpha),
            ))
        }
        EstimatorKind::Reinforce => pg(Reinforce::new(), row),
        EstimatorKind::Gpomdp => pg(Gpomdp::new(), row),
        EstimatorKind::Enac => pg(Enac::new(), row),
        EstimatorKind::EnacTv => pg(EnacTv::new(), row),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_covers_every_default_configuration_once() {
        for policy in [PolicyKind::Dmp, PolicyKind::Spline] {
            for task in [TaskKind::Reach, TaskKind::Via] {
                for e in EstimatorKind::ALL {
                    let rows: Vec<_> = TUNED
                        .iter()
                        .filter(|t| t.policy == policy && t.task == task && t.estimator == e)
                        .collect();
                    assert_eq!(rows.len(), 1, "{policy:?} {task:?} {e}");
                    let t = rows[0];
                    assert!(t.sigma > 0.0);
                    assert!(
                        e.is_natural() || matches!(t.step, StepRule::Fixed { .. }),
                        "{e} has a KL step"
                    );
                    assert_eq!(tuned_method(t).unwrap().name(), e.name());
                }
            }
        }
    }
}
