//! Settings of a learning run: one type ([`LearnSettings`]) for the
//! command-line flags and the TOML file, resolved against the tuned defaults
//! ([`motorskill_sim::tuned`]) into a method and a [`LearnConfig`].
//!
//! Precedence: built-in tuned defaults for the (policy, task, estimator) triple
//! < `--config FILE` (TOML, unknown keys rejected) < explicit flags.

use anyhow::{Context, Result, bail};
#[cfg(feature = "clap")]
use clap::builder::{PossibleValue, TypedValueParser};
use motorskill_estimators::EstimatorKind;
pub use motorskill_estimators::learn::StepKind;
use motorskill_estimators::learn::{
    LearnConfig, Method, MethodKind, MethodOptions, MethodParams, Opt, Reuse, SnrStep, Tune,
};
use motorskill_sim::benchmark::{PolicyKind, TaskKind};
use motorskill_sim::tuned::default_fd_delta;
use serde::{Deserialize, Serialize};

#[cfg(feature = "clap")]
/// clap parser of a method name whose possible values (in `--help`) are the
/// catalog's names with their help text
/// ([`motorskill_estimators::learn::CATALOG`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct MethodParser;

#[cfg(feature = "clap")]
impl TypedValueParser for MethodParser {
    type Value = MethodKind;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<MethodKind, clap::Error> {
        parse_method.parse_ref(cmd, arg, value)
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(
            motorskill_estimators::learn::CATALOG
                .iter()
                .map(|i| PossibleValue::new(i.name).help(i.help)),
        ))
    }
}

#[cfg(feature = "clap")]
/// clap parser of a method name kept as the name (`learn`'s setting, which
/// a TOML file may set too).
pub fn method_name_parser() -> impl TypedValueParser<Value = String> {
    MethodParser.map(|k| k.name().to_string())
}

#[cfg(feature = "clap")]
/// clap parser of a step rule's kind.
pub fn step_parser() -> impl TypedValueParser<Value = StepKind> {
    clap::builder::PossibleValuesParser::new(StepKind::ALL.map(StepKind::name))
        .map(|s| s.parse::<StepKind>().unwrap_or(StepKind::Fixed))
}

/// Every option of a learning run, declared once: the flags of
/// `motorskill learn` (clap, flattened into the command's arguments) and the
/// keys of its TOML file (serde, unknown keys rejected). Unset fields take
/// the tuned defaults in [`LearnSettings::resolve`], which returns the same
/// type with every field set.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[serde(deny_unknown_fields)]
pub struct LearnSettings {
    /// Movement representation: dmp or spline [default: dmp].
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse_policy))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<PolicyKind>,
    /// Task: reach (Eq. 51) or via (Eq. 52) [default: reach].
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse_task))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<TaskKind>,
    /// Learning method, one of the catalog's (listed with `--help`)
    /// [default: enac].
    #[cfg_attr(feature = "clap", arg(long, alias = "estimator", value_name = "METHOD", value_parser = method_name_parser()))]
    #[serde(default, alias = "estimator", skip_serializing_if = "Option::is_none")]
    pub method: Option<String>,
    /// Rollouts per update M of the paper's methods; the population or
    /// samples per update of the parameter-space methods [default: 15 for
    /// the paper's methods, the others their own, as tuned by compare].
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub batch: Option<usize>,
    /// Rollout budget: total learning rollouts [default: 1000].
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rollouts: Option<usize>,
    /// Exploration standard deviation: σ on the accelerations for the
    /// action-space methods; for the parameter-space methods the initial σ0
    /// of the perturbations θ̃ ~ N(θ, σ0² I) [default: tuned by compare].
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<f64>,
    /// Exploration correlation ρ ∈ [0, 1) between steps [default: 0, white].
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rho: Option<f64>,
    /// Update rule: fixed (Δθ = α g; for enac/enac-tv θ ← θ + αw) or kl
    /// (½ΔθᵀFΔθ = ε, Eq. 35; natural estimators only) [default: tuned by
    /// compare].
    #[cfg_attr(feature = "clap", arg(long, value_parser = step_parser()))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<StepKind>,
    /// Learning rate α (fixed) or KL bound ε (kl) [default: tuned by compare].
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_size: Option<f64>,
    /// Seed of every random stream [default: 0].
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Reuse the same random numbers every update (PEGASUS, Section 5.1).
    #[cfg_attr(feature = "clap", arg(long, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL"))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pegasus: Option<bool>,
    /// fd perturbation size δ [default: 1 for dmp, 0.01 for spline].
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fd_delta: Option<f64>,
    /// Tikhonov λ for the Fisher solve [default: 0, the literal tables].
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ridge: Option<f64>,
    /// enac-tv only: N piecewise-constant time-variant baselines instead of
    /// one per step (Section 4.3.2) [default: one per step, the literal
    /// Table 6].
    #[cfg_attr(
        feature = "clap",
        arg(long, value_name = "N", allow_negative_numbers = true)
    )]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tv_segments: Option<usize>,
    /// enac only: fit the natural gradient on the rollouts of the last N
    /// batches (N ≥ 2; one baseline per batch, Eq. 45), weighting earlier
    /// batches' rollouts by their likelihood ratio under the current policy
    /// when --importance is set [default: off, Table 5's single batch].
    #[cfg_attr(
        feature = "clap",
        arg(long, value_name = "N", allow_negative_numbers = true)
    )]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reuse: Option<usize>,
    /// enac only, with --reuse: importance weights for the reused rollouts.
    #[cfg_attr(feature = "clap", arg(long, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL"))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub importance: Option<bool>,
    /// enac and enac-tv only: shrink each step by the estimate's
    /// signal-to-noise ratio z (Δθ ← z/(1+z)·Δθ, z the regression's F
    /// statistic) [default: off].
    #[cfg_attr(feature = "clap", arg(long, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL"))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snr_step: Option<bool>,
    /// enac only: solve the regression with its Fisher matrix shrunk towards
    /// the all-action estimate Σ_k ψ_kψ_kᵀ (Eqs. 33, 38),
    /// w = ((1 − λ)F̃ + λΦ)⁻¹g̃, λ ∈ (0, 1]; 0.3 reaches gap 1e-3 on dmp
    /// reach in a median 1 455 rollouts (BENCHMARKS.md §1.2)
    /// [default: off, Table 5's F̃].
    #[cfg_attr(
        feature = "clap",
        arg(long, value_name = "LAMBDA", allow_negative_numbers = true)
    )]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fisher_shrinkage: Option<f64>,
    /// Worker threads, 0 = all cores (results do not depend on it) [default: 0].
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub threads: Option<usize>,
}

impl LearnSettings {
    /// Reads a TOML file (at most [`motorskill_io::limits::MAX_CONFIG_BYTES`], any
    /// kind of file); unknown keys, wrong types and syntax errors are one
    /// line naming the line and the key, long values cut.
    pub fn from_toml_file(path: &std::path::Path) -> Result<Self> {
        let text = motorskill_io::limits::read_text_limited(
            path,
            motorskill_io::limits::MAX_CONFIG_BYTES,
            "config file",
        )?;
        toml::from_str(&text).map_err(|e| {
            let message = e.message().trim().replace('\n', " ");
            let at = match e.span() {
                Some(span) => {
                    let start = span.start.min(text.len());
                    let line_no = text[..start].matches('\n').count() + 1;
                    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
                    let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
                    let line = &text[line_start..line_end];
                    // The key of a `key = value` line (first of a dotted one).
                    let key = line
                        .split_once('=')
                        .map(|(k, _)| k.trim().trim_matches(['"', '\'']).to_string())
                        .filter(|k| !k.is_empty() && !k.starts_with('['));
                    match key {
                        Some(k) => format!("line {line_no}, key {k}: "),
                        None => format!("line {line_no}: "),
                    }
                }
                None => String::new(),
            };
            anyhow::anyhow!(
                "invalid config file {}: {at}{}",
                path.display(),
                motorskill_io::util::cut_long(&message)
            )
        })
    }

    /// Overlays `other` on `self` (fields set in `other` win).
    #[must_use]
    pub fn overlay(self, other: &LearnSettings) -> Self {
        let o = other.clone();
        Self {
            policy: o.policy.or(self.policy),
            task: o.task.or(self.task),
            method: o.method.or(self.method),
            batch: o.batch.or(self.batch),
            rollouts: o.rollouts.or(self.rollouts),
            sigma: o.sigma.or(self.sigma),
            rho: o.rho.or(self.rho),
            step: o.step.or(self.step),
            step_size: o.step_size.or(self.step_size),
            seed: o.seed.or(self.seed),
            pegasus: o.pegasus.or(self.pegasus),
            fd_delta: o.fd_delta.or(self.fd_delta),
            ridge: o.ridge.or(self.ridge),
            tv_segments: o.tv_segments.or(self.tv_segments),
            reuse: o.reuse.or(self.reuse),
            importance: o.importance.or(self.importance),
            snr_step: o.snr_step.or(self.snr_step),
            fisher_shrinkage: o.fisher_shrinkage.or(self.fisher_shrinkage),
            threads: o.threads.or(self.threads),
        }
    }
}

/// Exploration σ per representation where the tuned table has no entry
/// (docs/definition.md leaves it open).
pub fn default_sigma(policy: PolicyKind) -> f64 {
    match policy {
        PolicyKind::Dmp => 1.0,
        PolicyKind::Spline => 1.0,
    }
}

/// Tuned σ, step rule and size and M of a method (from `motorskill
/// compare`'s grid search at defaults, [`motorskill_sim::tuned::TUNED`]);
/// without a row, σ of [`default_sigma`] and the method's first step rule
/// with a size of 1 (KL) or 1e-3 (fixed) where compare tunes one.
pub fn tuned(policy: PolicyKind, task: TaskKind, method: MethodKind) -> MethodParams {
    match motorskill_sim::tuned::lookup(policy, task, method) {
        Some(row) => row.params,
        None => {
            let info = method.info();
            let mut p = MethodParams::new(method, default_sigma(policy));
            if info.tune != Tune::Sigma0 {
                p.step = info
                    .steps
                    .first()
                    .map(|&k| k.rule(if k == StepKind::Kl { 1.0 } else { 1e-3 }));
            }
            p
        }
    }
}

/// Default rollout budget of `learn`.
pub const DEFAULT_ROLLOUTS: usize = 1000;

impl LearnSettings {
    /// Resolves the settings: policy, task and method default to dmp,
    /// reach and enac; everything else to the tuned defaults of that triple.
    /// Every option the method takes is set in the result; options it does
    /// not take are errors (the catalog's rules, [`MethodParams::check`])
    /// and stay as given (`batch` stays unset for the parameter-space
    /// methods without a tuned or catalog M: their own default;
    /// `tv_segments` when absent: the literal Table 6).
    pub fn resolve(&self) -> Result<Self> {
        let p = self;
        let policy = p.policy.unwrap_or(PolicyKind::Dmp);
        let task = p.task.unwrap_or(TaskKind::Reach);
        let method = p.method.clone().unwrap_or_else(|| "enac".into());
        let kind: MethodKind = method.parse()?;
        let tuning = tuned(policy, task, kind);
        let params = tuning.override_step(p.step, p.step_size)?;
        if p.pegasus == Some(true) {
            kind.refuse_unless_taken(Opt::Pegasus, "pegasus")?;
        }
        let s = LearnSettings {
            policy: Some(policy),
            task: Some(task),
            method: Some(method),
            batch: p.batch.or(tuning.batch).or(kind.info().default_batch),
            rollouts: Some(p.rollouts.unwrap_or(DEFAULT_ROLLOUTS)),
            sigma: Some(p.sigma.unwrap_or(tuning.sigma)),
            rho: p.rho.or(kind.takes(Opt::ActionNoise).then_some(0.0)),
            step: params.step_kind(),
            step_size: params.step_size(),
            seed: Some(p.seed.unwrap_or(0)),
            pegasus: Some(p.pegasus.unwrap_or(false)),
            fd_delta: p
                .fd_delta
                .or(kind.takes(Opt::FdDelta).then(|| default_fd_delta(policy))),
            ridge: p.ridge.or(kind.takes(Opt::Ridge).then_some(0.0)),
            tv_segments: p.tv_segments,
            reuse: p.reuse,
            importance: p.importance,
            snr_step: p.snr_step,
            fisher_shrinkage: p.fisher_shrinkage,
            threads: Some(p.threads.unwrap_or(0)),
        };
        s.method(None)?;
        Ok(s)
    }

    fn get<T: Copy>(v: Option<T>, name: &str) -> Result<T> {
        v.with_context(|| format!("setting {name} is not resolved"))
    }

    /// The method kind.
    pub fn method_kind(&self) -> Result<MethodKind> {
        Ok(self.method.as_deref().unwrap_or("enac").parse()?)
    }

    /// The method kind (the name `learn`'s log has used since the paper's
    /// five were the only methods).
    pub fn estimator_kind(&self) -> Result<MethodKind> {
        self.method_kind()
    }

    /// The loop's configuration of resolved settings.
    pub fn learn_config(&self) -> Result<LearnConfig> {
        Ok(LearnConfig::default()
            .budget(Self::get(self.rollouts, "rollouts")?)
            .seed(Self::get(self.seed, "seed")?)
            .pegasus(Self::get(self.pegasus, "pegasus")?))
    }

    /// The method's parameters of resolved settings (not yet checked).
    pub fn params(&self) -> Result<MethodParams> {
        let kind = self.method_kind()?;
        if self.importance.is_some() && self.reuse.is_none() {
            bail!("invalid option importance: it weights reused rollouts; give --reuse N too");
        }
        let mut p = MethodParams::new(kind, Self::get(self.sigma, "sigma")?);
        p.step = match (self.step, self.step_size) {
            (Some(k), Some(x)) => Some(k.rule(x)),
            _ => None,
        };
        p.batch = self.batch;
        p.options = MethodOptions {
            rho: self.rho,
            fd_delta: self.fd_delta,
            ridge: self.ridge,
            tv_segments: self.tv_segments,
            reuse: self.reuse.map(|batches| Reuse {
                batches,
                importance: self.importance.unwrap_or(false),
            }),
            snr_step: (self.snr_step == Some(true)).then_some(SnrStep::Ratio),
            fisher_shrinkage: self.fisher_shrinkage,
            batch_growth: None,
        };
        Ok(p)
    }

    /// The method of resolved settings, built through the catalog
    /// ([`MethodParams::build`]); `num_steps`, when known, bounds
    /// `tv_segments`.
    pub fn method(&self, num_steps: Option<usize>) -> Result<Box<dyn Method>> {
        let params = self.params()?;
        params.check()?;
        if let (Some(n), Some(s)) = (self.tv_segments, num_steps)
            && n > s
        {
            bail!(
                "invalid option tv-segments: must lie in 1..={s} (the steps of an episode), got {n}"
            );
        }
        Ok(params.build()?)
    }
}

/// clap parser of a method name.
pub fn parse_method(s: &str) -> Result<MethodKind, String> {
    s.parse()
        .map_err(|e: motorskill_estimators::learn::ParseMethodKindError| e.to_string())
}

/// clap parser of an estimator name.
pub fn parse_estimator(s: &str) -> Result<EstimatorKind, String> {
    s.parse()
        .map_err(|e: motorskill_estimators::ParseEstimatorKindError| e.to_string())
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
    fn resolve_takes_the_tuned_sigma_and_rule() {
        let t = tuned(PolicyKind::Dmp, TaskKind::Reach, EstimatorKind::Enac.into());
        let s = LearnSettings::default().resolve().unwrap();
        assert_eq!(
            (s.sigma, s.step, s.step_size),
            (Some(t.sigma), t.step_kind(), t.step_size())
        );
    }

    #[test]
    fn the_other_rule_needs_its_own_step_size() {
        let t = tuned(PolicyKind::Dmp, TaskKind::Reach, EstimatorKind::Enac.into());
        let other = if t.step_kind() == Some(StepKind::Kl) {
            StepKind::Fixed
        } else {
            StepKind::Kl
        };
        let p = LearnSettings {
            step: Some(other),
            ..Default::default()
        };
        let err = p.resolve().unwrap_err().to_string();
        assert!(err.contains("needs a step-size"), "{err}");
        let p = LearnSettings {
            step: Some(other),
            step_size: Some(0.5),
            ..Default::default()
        };
        let s = p.resolve().unwrap();
        assert_eq!((s.step, s.step_size), (Some(other), Some(0.5)));
    }

    #[test]
    fn fisher_shrinkage_is_for_enac_only_and_lies_in_0_1() {
        let with = |method: &str, lambda: f64, ridge: Option<f64>| {
            LearnSettings {
                method: Some(method.into()),
                fisher_shrinkage: Some(lambda),
                ridge,
                ..Default::default()
            }
            .resolve()
        };
        let s = with("enac", 0.3, None).unwrap();
        assert_eq!(s.fisher_shrinkage, Some(0.3));
        for m in ["reinforce", "enac-tv", "cmaes"] {
            let err = with(m, 0.3, None).unwrap_err().to_string();
            assert!(
                err.contains("fisher-shrinkage") && err.contains("only enac"),
                "{err}"
            );
        }
        for bad in [0.0, -0.1, 1.5, f64::NAN] {
            let err = with("enac", bad, None).unwrap_err().to_string();
            assert!(err.contains("(0, 1]"), "{err}");
        }
        let err = with("enac", 0.3, Some(0.1)).unwrap_err().to_string();
        assert!(err.contains("--ridge"), "{err}");
    }
}
