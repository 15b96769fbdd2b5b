//! Settings of a learning run: command-line flags, TOML files and the tuned
//! defaults, resolved into a [`LearnConfig`].
//!
//! Precedence: built-in tuned defaults for the (policy, task, estimator) triple
//! < `--config FILE` (TOML, unknown keys rejected) < explicit flags.

use anyhow::{Context, Result, bail};
use motorskill_estimators::{EstimatorKind, Regularization, StepRule};
use motorskill_primitives::exploration::Exploration;
use motorskill_sim::benchmark::{PolicyKind, TaskKind};
use motorskill_sim::learn::LearnConfig;
use serde::{Deserialize, Serialize};

/// The update rule's kind (Table 1 / Eq. 35).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum StepKind {
    /// Fixed learning rate: Δθ = α g.
    Fixed,
    /// Natural-gradient step bounded in KL: ½ΔθᵀFΔθ = ε (Eq. 35).
    Kl,
}

impl StepKind {
    /// The name used on the command line, in TOML files and in `tuning.rs`.
    pub fn name(self) -> &'static str {
        match self {
            StepKind::Fixed => "fixed",
            StepKind::Kl => "kl",
        }
    }

    fn from_name(name: &str) -> Option<Self> {
        [StepKind::Fixed, StepKind::Kl]
            .into_iter()
            .find(|k| k.name() == name)
    }
}

/// Every option of a learning run, fully resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSettings {
    /// Movement representation.
    pub policy: PolicyKind,
    /// Task.
    pub task: TaskKind,
    /// Estimator name.
    pub estimator: String,
    /// Rollouts per update M.
    pub batch: usize,
    /// Rollout budget.
    pub rollouts: usize,
    /// Exploration standard deviation σ on the accelerations.
    pub sigma: f64,
    /// Exploration correlation ρ between steps (0 = white).
    pub rho: f64,
    /// Update rule.
    pub step: StepKind,
    /// Learning rate α (fixed) or KL bound ε (kl).
    pub step_size: f64,
    /// Seed.
    pub seed: u64,
    /// Reuse the same random numbers every update (PEGASUS).
    pub pegasus: bool,
    /// Perturbation size δ of fd.
    pub fd_delta: f64,
    /// Tikhonov λ added to the averaged Fisher matrix (0 = the literal tables).
    pub ridge: f64,
    /// enac-tv only: piecewise-constant time-variant baselines (Section
    /// 4.3.2); absent = one per step, the literal Table 6.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tv_segments: Option<usize>,
    /// Worker threads (0 = all cores). Does not change results.
    pub threads: usize,
}

/// Partial settings from a TOML file or flags: every field optional.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartialSettings {
    /// See [`RunSettings::policy`].
    pub policy: Option<PolicyKind>,
    /// See [`RunSettings::task`].
    pub task: Option<TaskKind>,
    /// See [`RunSettings::estimator`].
    pub estimator: Option<String>,
    /// See [`RunSettings::batch`].
    pub batch: Option<usize>,
    /// See [`RunSettings::rollouts`].
    pub rollouts: Option<usize>,
    /// See [`RunSettings::sigma`].
    pub sigma: Option<f64>,
    /// See [`RunSettings::rho`].
    pub rho: Option<f64>,
    /// See [`RunSettings::step`].
    pub step: Option<StepKind>,
    /// See [`RunSettings::step_size`].
    pub step_size: Option<f64>,
    /// See [`RunSettings::seed`].
    pub seed: Option<u64>,
    /// See [`RunSettings::pegasus`].
    pub pegasus: Option<bool>,
    /// See [`RunSettings::fd_delta`].
    pub fd_delta: Option<f64>,
    /// See [`RunSettings::ridge`].
    pub ridge: Option<f64>,
    /// See [`RunSettings::tv_segments`].
    pub tv_segments: Option<usize>,
    /// See [`RunSettings::threads`].
    pub threads: Option<usize>,
}

impl PartialSettings {
    /// Reads a TOML file; unknown keys and wrong types are errors naming the key.
    pub fn from_toml_file(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read config file {}", path.display()))?;
        toml::from_str(&text)
            .map_err(|e| anyhow::anyhow!("{}", e.message().trim()))
            .with_context(|| format!("invalid config file {}", path.display()))
    }

    /// Overlays `other` on `self` (fields set in `other` win).
    pub fn overlay(mut self, other: &PartialSettings) -> Self {
        macro_rules! take {
            ($($f:ident),*) => { $( if other.$f.is_some() { self.$f = other.$f.clone(); } )* };
        }
        take!(
            policy,
            task,
            estimator,
            batch,
            rollouts,
            sigma,
            rho,
            step,
            step_size,
            seed,
            pegasus,
            fd_delta,
            ridge,
            tv_segments,
            threads
        );
        self
    }
}

/// Tuning of one estimator on one (policy, task): the step rule and size chosen
/// by the grid search of `motorskill compare` (see BENCHMARKS.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tuning {
    /// Exploration σ.
    pub sigma: f64,
    /// Update rule.
    pub step: StepKind,
    /// Its size.
    pub step_size: f64,
}

/// Exploration σ per representation where the tuned table has no entry
/// (SPEC leaves it open).
pub fn default_sigma(policy: PolicyKind) -> f64 {
    match policy {
        PolicyKind::Dmp => 1.0,
        PolicyKind::Spline => 1.0,
    }
}

/// Default fd perturbation δ per representation (DMP weights are O(10), spline
/// nodes O(1)).
pub fn default_fd_delta(policy: PolicyKind) -> f64 {
    match policy {
        PolicyKind::Dmp => 1.0,
        PolicyKind::Spline => 0.01,
    }
}

/// The step rule an estimator uses when the tuned table has no entry:
/// natural estimators a KL-bounded step (Eq. 35), vanilla ones and fd a
/// fixed learning rate (Table 1).
pub fn step_kind(estimator: EstimatorKind) -> StepKind {
    step_kinds(estimator)[0]
}

/// The step rules `motorskill compare` tunes an estimator with, the default
/// first. Natural gradients may take either the KL-bounded step of Eq. 35 or
/// a fixed learning rate θ ← θ + αw (Section 4.1: "it can be replaced by a
/// constant learning rate"; Table 5); vanilla gradients and fd take a fixed
/// learning rate (Table 1).
pub fn step_kinds(estimator: EstimatorKind) -> &'static [StepKind] {
    if estimator.is_natural() {
        &[StepKind::Kl, StepKind::Fixed]
    } else {
        &[StepKind::Fixed]
    }
}

/// Tuned σ, step rule and size (from `motorskill compare`'s grid search at defaults).
pub fn tuned(policy: PolicyKind, task: TaskKind, estimator: EstimatorKind) -> Tuning {
    crate::tuning::TUNED
        .iter()
        .find(|(p, t, e, ..)| *p == policy.name() && *t == task.name() && *e == estimator.name())
        .and_then(|&(_, _, _, sigma, k, step_size)| {
            Some(Tuning {
                sigma,
                step: StepKind::from_name(k)?,
                step_size,
            })
        })
        .unwrap_or(Tuning {
            sigma: default_sigma(policy),
            step: step_kind(estimator),
            step_size: if estimator.is_natural() { 1.0 } else { 1e-3 },
        })
}

/// Default rollouts per update.
pub const DEFAULT_BATCH: usize = 15;
/// Default rollout budget of `learn`.
pub const DEFAULT_ROLLOUTS: usize = 1000;

impl RunSettings {
    /// Resolves partial settings: policy, task and estimator default to dmp,
    /// reach and enac; everything else to the tuned defaults of that triple.
    pub fn resolve(p: &PartialSettings) -> Result<Self> {
        let policy = p.policy.unwrap_or(PolicyKind::Dmp);
        let task = p.task.unwrap_or(TaskKind::Reach);
        let estimator = p.estimator.clone().unwrap_or_else(|| "enac".into());
        let kind: EstimatorKind = estimator.parse()?;
        let tuning = tuned(policy, task, kind);
        if let Some(step) = p.step
            && step != tuning.step
            && step_kinds(kind).contains(&step)
            && p.step_size.is_none()
        {
            bail!(
                "step {} needs a step-size: the tuned default {} for {policy} {task} {estimator} is for the {} rule",
                step.name(),
                tuning.step_size,
                tuning.step.name()
            );
        }
        let s = RunSettings {
            policy,
            task,
            estimator,
            batch: p.batch.unwrap_or(DEFAULT_BATCH),
            rollouts: p.rollouts.unwrap_or(DEFAULT_ROLLOUTS),
            sigma: p.sigma.unwrap_or(tuning.sigma),
            rho: p.rho.unwrap_or(0.0),
            step: p.step.unwrap_or(tuning.step),
            step_size: p.step_size.unwrap_or(tuning.step_size),
            seed: p.seed.unwrap_or(0),
            pegasus: p.pegasus.unwrap_or(false),
            fd_delta: p.fd_delta.unwrap_or(default_fd_delta(policy)),
            ridge: p.ridge.unwrap_or(0.0),
            tv_segments: p.tv_segments,
            threads: p.threads.unwrap_or(0),
        };
        s.learn_config()?;
        Ok(s)
    }

    /// The estimator kind.
    pub fn estimator_kind(&self) -> Result<EstimatorKind> {
        Ok(self.estimator.parse()?)
    }

    /// The library configuration (validated values; the task-dependent checks
    /// happen in `learn`).
    pub fn learn_config(&self) -> Result<LearnConfig> {
        let estimator = self.estimator_kind()?;
        if !(self.step_size.is_finite() && self.step_size > 0.0) {
            bail!(
                "invalid step-size {}: must be finite and > 0",
                self.step_size
            );
        }
        if !(self.ridge.is_finite() && self.ridge >= 0.0) {
            bail!("invalid ridge {}: must be finite and >= 0", self.ridge);
        }
        let exploration = Exploration::ar1(self.sigma, self.rho)?;
        Ok(LearnConfig {
            estimator,
            rollouts_per_update: self.batch,
            budget: self.rollouts,
            exploration,
            step: match self.step {
                StepKind::Fixed => StepRule::Fixed {
                    alpha: self.step_size,
                },
                StepKind::Kl => StepRule::NaturalKl {
                    epsilon: self.step_size,
                },
            },
            seed: self.seed,
            pegasus: self.pegasus,
            fd_delta: self.fd_delta,
            regularization: if self.ridge > 0.0 {
                Regularization::Tikhonov { lambda: self.ridge }
            } else {
                Regularization::None
            },
            tv_segments: self.tv_segments,
        })
    }
}

/// Parses a policy name for clap.
pub fn parse_policy(s: &str) -> Result<PolicyKind, String> {
    s.parse()
        .map_err(|e: motorskill_sim::benchmark::TaskError| e.to_string())
}

/// Parses a task name for clap.
pub fn parse_task(s: &str) -> Result<TaskKind, String> {
    s.parse()
        .map_err(|e: motorskill_sim::benchmark::TaskError| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tuned_table_covers_every_default_configuration() {
        for policy in [PolicyKind::Dmp, PolicyKind::Spline] {
            for task in [TaskKind::Reach, TaskKind::Via] {
                for e in ["fd", "reinforce", "gpomdp", "enac", "enac-tv"] {
                    let kind: EstimatorKind = e.parse().unwrap();
                    assert!(
                        crate::tuning::TUNED.iter().any(|r| r.0 == policy.name()
                            && r.1 == task.name()
                            && r.2 == e
                            && StepKind::from_name(r.4).is_some()
                            && step_kinds(kind).contains(&StepKind::from_name(r.4).unwrap())
                            && r.3 > 0.0
                            && r.5 > 0.0),
                        "{policy} {task} {e}"
                    );
                }
            }
        }
    }

    #[test]
    fn resolve_takes_the_tuned_sigma_and_rule() {
        let t = tuned(PolicyKind::Dmp, TaskKind::Reach, EstimatorKind::Enac);
        let s = RunSettings::resolve(&PartialSettings::default()).unwrap();
        assert_eq!(
            (s.sigma, s.step, s.step_size),
            (t.sigma, t.step, t.step_size)
        );
    }

    #[test]
    fn the_other_rule_needs_its_own_step_size() {
        let t = tuned(PolicyKind::Dmp, TaskKind::Reach, EstimatorKind::Enac);
        let other = if t.step == StepKind::Kl {
            StepKind::Fixed
        } else {
            StepKind::Kl
        };
        let p = PartialSettings {
            step: Some(other),
            ..Default::default()
        };
        let err = RunSettings::resolve(&p).unwrap_err().to_string();
        assert!(err.contains("needs a step-size"), "{err}");
        let p = PartialSettings {
            step: Some(other),
            step_size: Some(0.5),
            ..Default::default()
        };
        let s = RunSettings::resolve(&p).unwrap();
        assert_eq!((s.step, s.step_size), (other, 0.5));
    }
}
