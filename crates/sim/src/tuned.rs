//! The tuned defaults of every method of the catalog
//! ([`motorskill_estimators::learn::CATALOG`]) as data: on the four 1-DOF
//! benchmarks the exploration σ (σ0), update rule and M chosen by
//! `motorskill compare`'s grid search at the defaults (BENCHMARKS.md §1),
//! and on the T-ball the defaults of `motorskill tball` (BENCHMARKS.md §2).
//! `learn`, `compare`, `tball` and library users share them; each row is a
//! [`MethodParams`] that builds its method
//! ([`MethodParams::build`]).
//!
//! The benchmark table is generated: `motorskill compare --out DIR` writes
//! `DIR/tuning.rs` in this format (10 tuning seeds from 1000, 1000 rollouts
//! each); copy its `TUNED` rows here.

use motorskill_estimators::StepRule;
pub use motorskill_estimators::learn::DEFAULT_BATCH;
use motorskill_estimators::learn::{MethodKind, MethodOptions, MethodParams, Opt, SnrStep};

use crate::benchmark::PolicyKind::{self, Dmp, Spline};
use crate::benchmark::TaskKind::{self, Reach, Via};

/// One tuned configuration: a method's parameters on a (policy, task).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tuned {
    /// Movement representation.
    pub policy: PolicyKind,
    /// Task.
    pub task: TaskKind,
    /// The method and its tuned σ, step rule and M (`None`: the method's
    /// default, [`DEFAULT_BATCH`] for the paper's methods).
    pub params: MethodParams,
}

impl Tuned {
    /// The row's parameters with the defaults the row leaves open filled
    /// in: the catalog's M and fd's δ of [`default_fd_delta`]. This is what
    /// `learn` runs at its defaults.
    ///
    /// # Example
    /// ```
    /// use motorskill_estimators::EstimatorKind;
    /// use motorskill_sim::benchmark::{PolicyKind, TaskKind};
    /// use motorskill_sim::tuned::lookup;
    ///
    /// let row = lookup(PolicyKind::Dmp, TaskKind::Reach, EstimatorKind::Enac).unwrap();
    /// let method = row.params().build()?;
    /// assert_eq!(method.name(), "enac");
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[must_use]
    pub fn params(&self) -> MethodParams {
        let mut p = self.params;
        if p.method.takes(Opt::FdDelta) && p.options.fd_delta.is_none() {
            p.options.fd_delta = Some(default_fd_delta(self.policy));
        }
        p.batch = p.batch.or(p.info().default_batch);
        p
    }
}

/// A fixed learning rate α.
const fn alpha(alpha: f64) -> Option<StepRule> {
    Some(StepRule::Fixed { alpha })
}

/// A KL bound ε (Eq. 35).
const fn epsilon(epsilon: f64) -> Option<StepRule> {
    Some(StepRule::NaturalKl { epsilon })
}

/// The parameters of the method named `method` (a catalog name: an unknown
/// one does not compile).
const fn params(
    method: &str,
    sigma: f64,
    step: Option<StepRule>,
    batch: Option<usize>,
) -> MethodParams {
    let mut p = MethodParams::new(MethodKind::named(method), sigma);
    p.step = step;
    p.batch = batch;
    p
}

/// A row of the benchmark table.
const fn row(
    policy: PolicyKind,
    task: TaskKind,
    method: &str,
    sigma: f64,
    step: Option<StepRule>,
    batch: Option<usize>,
) -> Tuned {
    Tuned {
        policy,
        task,
        params: params(method, sigma, step, batch),
    }
}

/// The tuned table: every method on every (policy, task).
#[rustfmt::skip]
pub const TUNED: &[Tuned] = &[
    row(Dmp, Reach, "fd", 1.0, alpha(0.3), None),
    row(Dmp, Reach, "reinforce", 0.1, alpha(0.1), None),
    row(Dmp, Reach, "gpomdp", 0.1, alpha(0.1), Some(30)),
    row(Dmp, Reach, "enac", 0.3, alpha(1.0), None),
    row(Dmp, Reach, "enac-tv", 1.0, epsilon(10.0), Some(30)),
    row(Dmp, Reach, "cmaes", 30.0, None, None),
    row(Dmp, Reach, "pibb", 10.0, None, None),
    row(Dmp, Reach, "power", 0.1, None, None),
    row(Dmp, Reach, "pgpe", 30.0, None, None),
    row(Dmp, Reach, "more", 10.0, None, None),
    row(Dmp, Reach, "reps", 30.0, None, None),
    row(Dmp, Via, "fd", 1.0, alpha(0.1), None),
    row(Dmp, Via, "reinforce", 0.3, alpha(0.1), None),
    row(Dmp, Via, "gpomdp", 0.1, alpha(0.1), None),
    row(Dmp, Via, "enac", 0.1, alpha(10.0), None),
    row(Dmp, Via, "enac-tv", 0.1, epsilon(1000.0), None),
    row(Dmp, Via, "cmaes", 3.0, None, None),
    row(Dmp, Via, "pibb", 3.0, None, None),
    row(Dmp, Via, "power", 0.0001, None, None),
    row(Dmp, Via, "pgpe", 1.0, None, None),
    row(Dmp, Via, "more", 3.0, None, None),
    row(Dmp, Via, "reps", 30.0, None, None),
    row(Spline, Reach, "fd", 1.0, alpha(3e-5), None),
    row(Spline, Reach, "reinforce", 0.1, alpha(3e-6), None),
    row(Spline, Reach, "gpomdp", 0.1, alpha(1e-5), Some(60)),
    row(Spline, Reach, "enac", 0.1, epsilon(300.0), None),
    row(Spline, Reach, "enac-tv", 0.1, epsilon(3000.0), None),
    row(Spline, Reach, "cmaes", 0.03, None, None),
    row(Spline, Reach, "pibb", 0.1, None, None),
    row(Spline, Reach, "power", 0.003, None, None),
    row(Spline, Reach, "pgpe", 0.1, None, None),
    row(Spline, Reach, "more", 0.3, None, None),
    row(Spline, Reach, "reps", 0.1, None, None),
    row(Spline, Via, "fd", 1.0, alpha(3e-7), None),
    row(Spline, Via, "reinforce", 0.3, alpha(1e-7), None),
    row(Spline, Via, "gpomdp", 0.1, alpha(1e-7), None),
    row(Spline, Via, "enac", 0.1, alpha(30.0), None),
    row(Spline, Via, "enac-tv", 0.1, epsilon(10000.0), None),
    row(Spline, Via, "cmaes", 0.03, None, None),
    row(Spline, Via, "pibb", 0.1, None, None),
    row(Spline, Via, "power", 0.01, None, None),
    row(Spline, Via, "pgpe", 0.1, None, None),
    row(Spline, Via, "more", 0.03, None, None),
    row(Spline, Via, "reps", 0.1, None, None),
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
        .find(|t| t.policy == policy && t.task == task && t.params.method == method)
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

/// The defaults of every method on the T-ball (`motorskill tball
/// --method M`, the 70 DMP weights of the arm; BENCHMARKS.md §2), chosen
/// from a few `--seeds 10` runs of 300 rollouts. σ is in rad/s²: on the
/// accelerations for the action-space methods, which keep the paper's
/// σ = 10 of eNAC; of the perturbations in the per-DOF scaled coordinates
/// for the parameter-space methods (CMA-ES, PoWER, PGPE and MORE, not
/// tuned, start at σ0 = 5, PI^BB at 2); fd perturbs by δ = σ = 20. Steps:
/// eNAC's KL bound ε = 0.5 for enac and enac-tv, enac's shrunk by each
/// DOF's signal-to-noise ratio (James–Stein, [`SnrStep`]); α = 3e-3 for
/// REINFORCE and G(PO)MDP and α = 0.1 for fd (the best of a few seed-0 runs
/// of 150–300 rollouts; smaller rates do not leave the imitation's miss);
/// PGPE its own α = 1. The action-space methods take M = 15; fd K + 1,
/// the others their own default.
#[rustfmt::skip]
pub const TBALL: &[MethodParams] = &[
    params("fd", 20.0, alpha(0.1), None),
    params("reinforce", 10.0, alpha(3e-3), Some(15)),
    params("gpomdp", 10.0, alpha(3e-3), Some(15)),
    params("enac", 10.0, epsilon(0.5), Some(15)).with_options(MethodOptions {
        snr_step: Some(SnrStep::JamesStein),
        ..MethodOptions::NONE
    }),
    params("enac-tv", 10.0, epsilon(0.5), Some(15)),
    params("cmaes", 5.0, None, None),
    params("pibb", 2.0, None, None),
    params("power", 5.0, None, None),
    params("pgpe", 5.0, alpha(1.0), None),
    params("more", 5.0, None, None),
    params("reps", 5.0, None, None),
];

/// The T-ball defaults of a method ([`TBALL`]).
#[must_use]
pub fn tball_defaults(method: MethodKind) -> Option<&'static MethodParams> {
    TBALL.iter().find(|p| p.method == method)
}

#[cfg(test)]
mod tests {
    use super::*;
    use motorskill_estimators::learn::{StepKind, Tune};

    #[test]
    fn the_table_covers_every_default_configuration_once() {
        for policy in [PolicyKind::Dmp, PolicyKind::Spline] {
            for task in [TaskKind::Reach, TaskKind::Via] {
                for e in MethodKind::ALL {
                    let rows: Vec<_> = TUNED
                        .iter()
                        .filter(|t| t.policy == policy && t.task == task && t.params.method == e)
                        .collect();
                    assert_eq!(rows.len(), 1, "{policy:?} {task:?} {e}");
                    let t = rows[0].params();
                    assert!(t.sigma > 0.0);
                    t.check().unwrap();
                    assert_eq!(
                        t.step.is_some(),
                        e.info().tune != Tune::Sigma0,
                        "{e}: a tuned step rule exactly for the methods whose step compare tunes"
                    );
                    assert_eq!(t.build().unwrap().name(), e.name());
                }
            }
        }
    }

    #[test]
    fn the_tball_table_has_one_checked_row_per_method() {
        for e in MethodKind::ALL {
            let p = tball_defaults(e).unwrap();
            assert_eq!(TBALL.iter().filter(|t| t.method == e).count(), 1);
            p.check().unwrap();
            assert_eq!(p.build().unwrap().name(), e.name());
            if p.step_kind() == Some(StepKind::Kl) {
                assert!(e.info().steps.contains(&StepKind::Kl));
            }
        }
    }
}
