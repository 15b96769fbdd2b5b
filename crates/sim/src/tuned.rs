//! The tuned defaults of every method (the paper's five and the
//! parameter-space cmaes, pibb, power, pgpe, more) on the four 1-DOF benchmarks:
//! exploration σ (σ0), update rule and M chosen by `motorskill compare`'s
//! grid search at the defaults (BENCHMARKS.md §1), as a typed table that
//! `learn`, `compare` and library users share, and the method each row
//! builds ([`tuned_method`]).
//!
//! The table is generated: `motorskill compare --out DIR` writes
//! `DIR/tuning.rs` in this format (10 tuning seeds from 1000, 1000 rollouts
//! each); copy its `TUNED` table here.

use motorskill_estimators::learn::cmaes::Cmaes;
use motorskill_estimators::learn::more::More;
use motorskill_estimators::learn::pgpe::Pgpe;
use motorskill_estimators::learn::pibb::Pibb;
use motorskill_estimators::learn::power::Power;
use motorskill_estimators::learn::{FdMethod, Method, MethodKind, PolicyGradient};
use motorskill_estimators::{
    Enac, EnacTv, EstimatorKind, Gpomdp, GradientEstimator, Reinforce, StepRule,
};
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
    /// Method.
    pub method: MethodKind,
    /// Exploration: σ on the accelerations for the paper's methods (unused
    /// by `fd`, which perturbs θ), the initial σ0 of the parameter
    /// perturbations for the parameter-space methods.
    pub sigma: f64,
    /// Update rule and its size (α or ε); `None` for the methods without one
    /// (cmaes, pibb, power).
    pub step: Option<StepRule>,
    /// Rollouts per update M, or `None` for the method's default
    /// ([`DEFAULT_BATCH`] for the paper's methods).
    pub batch: Option<usize>,
}

/// A row of one of the paper's estimators at M = [`DEFAULT_BATCH`].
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
        method: MethodKind::Paper(estimator),
        sigma,
        step: Some(step),
        batch: None,
    }
}

/// A row of any method.
const fn tuned_with(
    policy: PolicyKind,
    task: TaskKind,
    method: MethodKind,
    sigma: f64,
    step: Option<StepRule>,
    batch: Option<usize>,
) -> Tuned {
    Tuned {
        policy,
        task,
        method,
        sigma,
        step,
        batch,
    }
}

/// The tuned table: every method on every (policy, task).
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
    tuned_with(
        PolicyKind::Dmp,
        TaskKind::Reach,
        MethodKind::Paper(EstimatorKind::Gpomdp),
        0.1,
        Some(StepRule::Fixed { alpha: 0.1 }),
        Some(30),
    ),
    tuned(
        PolicyKind::Dmp,
        TaskKind::Reach,
        EstimatorKind::Enac,
        0.3,
        StepRule::Fixed { alpha: 1.0 },
    ),
    tuned_with(
        PolicyKind::Dmp,
        TaskKind::Reach,
        MethodKind::Paper(EstimatorKind::EnacTv),
        1.0,
        Some(StepRule::NaturalKl { epsilon: 10.0 }),
        Some(30),
    ),
    tuned_with(
        PolicyKind::Dmp,
        TaskKind::Reach,
        MethodKind::Cmaes,
        30.0,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Dmp,
        TaskKind::Reach,
        MethodKind::Pibb,
        10.0,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Dmp,
        TaskKind::Reach,
        MethodKind::Power,
        0.1,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Dmp,
        TaskKind::Reach,
        MethodKind::Pgpe,
        30.0,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Dmp,
        TaskKind::Reach,
        MethodKind::More,
        10.0,
        None,
        None,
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
    tuned_with(
        PolicyKind::Dmp,
        TaskKind::Via,
        MethodKind::Cmaes,
        3.0,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Dmp,
        TaskKind::Via,
        MethodKind::Pibb,
        3.0,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Dmp,
        TaskKind::Via,
        MethodKind::Power,
        0.0001,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Dmp,
        TaskKind::Via,
        MethodKind::Pgpe,
        1.0,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Dmp,
        TaskKind::Via,
        MethodKind::More,
        3.0,
        None,
        None,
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
    tuned_with(
        PolicyKind::Spline,
        TaskKind::Reach,
        MethodKind::Paper(EstimatorKind::Gpomdp),
        0.1,
        Some(StepRule::Fixed { alpha: 1e-5 }),
        Some(60),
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
    tuned_with(
        PolicyKind::Spline,
        TaskKind::Reach,
        MethodKind::Cmaes,
        0.03,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Spline,
        TaskKind::Reach,
        MethodKind::Pibb,
        0.1,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Spline,
        TaskKind::Reach,
        MethodKind::Power,
        0.003,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Spline,
        TaskKind::Reach,
        MethodKind::Pgpe,
        0.1,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Spline,
        TaskKind::Reach,
        MethodKind::More,
        0.3,
        None,
        None,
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
    tuned_with(
        PolicyKind::Spline,
        TaskKind::Via,
        MethodKind::Cmaes,
        0.03,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Spline,
        TaskKind::Via,
        MethodKind::Pibb,
        0.1,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Spline,
        TaskKind::Via,
        MethodKind::Power,
        0.01,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Spline,
        TaskKind::Via,
        MethodKind::Pgpe,
        0.1,
        None,
        None,
    ),
    tuned_with(
        PolicyKind::Spline,
        TaskKind::Via,
        MethodKind::More,
        0.03,
        None,
        None,
    ),
];

/// The tuned row of a method on a (policy, task).
#[must_use]
pub fn lookup(
    policy: PolicyKind,
    task: TaskKind,
    method: impl Into<MethodKind>,
) -> Option<&'static Tuned> {
    let method = method.into();
    TUNED
        .iter()
        .find(|t| t.policy == policy && t.task == task && t.method == method)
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

/// The method of a tuned row: `fd` as [`FdMethod`] (δ of
/// [`default_fd_delta`], α of the row), the paper's other estimators as
/// [`PolicyGradient`] with their estimator's default options, both with
/// M = [`DEFAULT_BATCH`] unless the row sets M; the parameter-space methods
/// as [`parameter_space_method`].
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
/// # Ok::<(), Box<dyn std::error::Error + Send + Sync>>(())
/// ```
pub fn tuned_method(row: &Tuned) -> Result<Box<dyn Method>, BuildError> {
    let batch = row.batch.unwrap_or(DEFAULT_BATCH);
    let step = row.step.unwrap_or(StepRule::Fixed { alpha: 0.0 });
    let pg = |e: Box<dyn GradientEstimator + Send + Sync>| -> Result<Box<dyn Method>, BuildError> {
        Ok(Box::new(
            PolicyGradient::new(e, Exploration::white(row.sigma)?)
                .rollouts(batch)
                .step(step),
        ))
    };
    match row.method {
        MethodKind::Paper(EstimatorKind::Fd) => {
            let alpha = match step {
                StepRule::Fixed { alpha } => alpha,
                StepRule::NaturalKl { epsilon } => epsilon,
            };
            Ok(Box::new(
                FdMethod::new()
                    .rollouts(batch)
                    .delta(default_fd_delta(row.policy))
                    .alpha(alpha),
            ))
        }
        MethodKind::Paper(EstimatorKind::Reinforce) => pg(Box::new(Reinforce::new())),
        MethodKind::Paper(EstimatorKind::Gpomdp) => pg(Box::new(Gpomdp::new())),
        MethodKind::Paper(EstimatorKind::Enac) => pg(Box::new(Enac::new())),
        MethodKind::Paper(EstimatorKind::EnacTv) => pg(Box::new(EnacTv::new())),
        kind => parameter_space_method(kind, row.sigma, row.batch, row.step),
    }
}

/// An error building a method from a row or from settings.
pub type BuildError = Box<dyn std::error::Error + Send + Sync>;

/// A parameter-space method (cmaes, pibb, power, pgpe, more) with initial
/// exploration σ0, `batch` samples per update (`None`: the method's
/// default) and, for pgpe, its step rule (a fixed learning rate; `None`:
/// its default).
pub fn parameter_space_method(
    kind: MethodKind,
    sigma0: f64,
    batch: Option<usize>,
    step: Option<StepRule>,
) -> Result<Box<dyn Method>, BuildError> {
    let no_step = |name: &str| -> Result<(), BuildError> {
        match step {
            None => Ok(()),
            Some(_) => Err(format!(
                "invalid option step: {name} takes no step rule or step size (only --sigma, the initial exploration σ0, and --batch)"
            )
            .into()),
        }
    };
    Ok(match kind {
        MethodKind::Cmaes => {
            no_step("cmaes")?;
            let mut m = Cmaes::new(sigma0);
            if let Some(n) = batch {
                m = m.population(n);
            }
            Box::new(m)
        }
        MethodKind::Pibb => {
            no_step("pibb")?;
            let mut m = Pibb::new(sigma0);
            if let Some(n) = batch {
                m = m.population(n);
            }
            Box::new(m)
        }
        MethodKind::Power => {
            no_step("power")?;
            let mut m = Power::new(sigma0);
            if let Some(n) = batch {
                m = m.rollouts(n);
            }
            Box::new(m)
        }
        MethodKind::Pgpe => {
            let mut m = Pgpe::new(sigma0);
            if let Some(n) = batch {
                m = m.rollouts(n);
            }
            match step {
                None => {}
                Some(StepRule::Fixed { alpha }) => m = m.step(alpha),
                Some(StepRule::NaturalKl { .. }) => {
                    return Err(
                        "invalid option step: pgpe takes a fixed learning rate, not a KL bound"
                            .into(),
                    );
                }
            }
            Box::new(m)
        }
        MethodKind::More => {
            no_step("more")?;
            let mut m = More::new(sigma0);
            if let Some(n) = batch {
                m = m.population(n);
            }
            Box::new(m)
        }
        MethodKind::Paper(e) => {
            return Err(
                format!("{e} is one of the paper's methods, not a parameter-space one").into(),
            );
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_covers_every_default_configuration_once() {
        for policy in [PolicyKind::Dmp, PolicyKind::Spline] {
            for task in [TaskKind::Reach, TaskKind::Via] {
                for e in MethodKind::ALL {
                    let rows: Vec<_> = TUNED
                        .iter()
                        .filter(|t| t.policy == policy && t.task == task && t.method == e)
                        .collect();
                    assert_eq!(rows.len(), 1, "{policy:?} {task:?} {e}");
                    let t = rows[0];
                    assert!(t.sigma > 0.0);
                    assert!(
                        e.estimator().is_some_and(EstimatorKind::is_natural)
                            || matches!(t.step, None | Some(StepRule::Fixed { .. })),
                        "{e} has a KL step"
                    );
                    assert_eq!(
                        t.step.is_some(),
                        e.is_paper(),
                        "{e}: a tuned step rule exactly for the paper's methods"
                    );
                    assert_eq!(tuned_method(t).unwrap().name(), e.name());
                }
            }
        }
    }
}
