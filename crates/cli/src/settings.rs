//! Settings of a learning run: one type ([`LearnSettings`]) for the
//! command-line flags and the TOML file, resolved against the tuned defaults
//! ([`motorskill_sim::tuned`]) into a method and a [`LearnConfig`].
//!
//! Precedence: built-in tuned defaults for the (policy, task, estimator) triple
//! < `--config FILE` (TOML, unknown keys rejected) < explicit flags.

use anyhow::{Context, Result, bail};
use motorskill_estimators::learn::{
    FdMethod, FisherShrinkage, LearnConfig, Method, MethodKind, PolicyGradient, Reuse, SnrStep,
};
use motorskill_estimators::{
    Enac, EnacTv, EstimatorKind, Gpomdp, GradientEstimator, Regularization, Reinforce, StepRule,
};
use motorskill_primitives::exploration::Exploration;
use motorskill_sim::benchmark::{PolicyKind, TaskKind};
use motorskill_sim::tuned::{DEFAULT_BATCH, default_fd_delta, parameter_space_method};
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
    /// The name used on the command line and in TOML files.
    pub fn name(self) -> &'static str {
        match self {
            StepKind::Fixed => "fixed",
            StepKind::Kl => "kl",
        }
    }
}

/// Every option of a learning run, declared once: the flags of
/// `motorskill learn` (clap, flattened into the command's arguments) and the
/// keys of its TOML file (serde, unknown keys rejected). Unset fields take
/// the tuned defaults in [`LearnSettings::resolve`], which returns the same
/// type with every field set.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, clap::Args)]
#[serde(deny_unknown_fields)]
pub struct LearnSettings {
    /// Movement representation: dmp or spline [default: dmp].
    #[arg(long, value_parser = parse_policy)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<PolicyKind>,
    /// Task: reach (Eq. 51) or via (Eq. 52) [default: reach].
    #[arg(long, value_parser = parse_task)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<TaskKind>,
    /// Learning method: the paper's fd, reinforce, gpomdp, enac, enac-tv, or
    /// the parameter-space cmaes, pibb, power, pgpe, more [default: enac].
    #[arg(long, alias = "estimator", value_name = "METHOD")]
    #[serde(default, alias = "estimator", skip_serializing_if = "Option::is_none")]
    pub method: Option<String>,
    /// Rollouts per update M; for cmaes the population λ, for pibb and power
    /// the samples per update [default: 15; cmaes 4 + ⌊3 ln K⌋, pibb and
    /// power their own].
    #[arg(long, allow_negative_numbers = true)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub batch: Option<usize>,
    /// Rollout budget: total learning rollouts [default: 1000].
    #[arg(long, allow_negative_numbers = true)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rollouts: Option<usize>,
    /// Exploration standard deviation: σ on the accelerations for the
    /// paper's methods; for cmaes, pibb, power and pgpe the initial σ0 of the
    /// parameter perturbations θ̃ ~ N(θ, σ0² I) [default: tuned by compare].
    #[arg(long, allow_negative_numbers = true)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<f64>,
    /// Exploration correlation ρ ∈ [0, 1) between steps [default: 0, white].
    #[arg(long, allow_negative_numbers = true)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rho: Option<f64>,
    /// Update rule: fixed (Δθ = α g; for enac/enac-tv θ ← θ + αw) or kl
    /// (½ΔθᵀFΔθ = ε, Eq. 35; natural estimators only) [default: tuned by
    /// compare].
    #[arg(long, value_enum)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<StepKind>,
    /// Learning rate α (fixed) or KL bound ε (kl) [default: tuned by compare].
    #[arg(long, allow_negative_numbers = true)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_size: Option<f64>,
    /// Seed of every random stream [default: 0].
    #[arg(long, allow_negative_numbers = true)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Reuse the same random numbers every update (PEGASUS, Section 5.1).
    #[arg(long, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL")]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pegasus: Option<bool>,
    /// fd perturbation size δ [default: 1 for dmp, 0.01 for spline].
    #[arg(long, allow_negative_numbers = true)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fd_delta: Option<f64>,
    /// Tikhonov λ for the Fisher solve [default: 0, the literal tables].
    #[arg(long, allow_negative_numbers = true)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ridge: Option<f64>,
    /// enac-tv only: N piecewise-constant time-variant baselines instead of
    /// one per step (Section 4.3.2) [default: one per step, the literal
    /// Table 6].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tv_segments: Option<usize>,
    /// enac only: fit the natural gradient on the rollouts of the last N
    /// batches (N ≥ 2; one baseline per batch, Eq. 45), weighting earlier
    /// batches' rollouts by their likelihood ratio under the current policy
    /// when --importance is set [default: off, Table 5's single batch].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reuse: Option<usize>,
    /// enac only, with --reuse: importance weights for the reused rollouts.
    #[arg(long, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL")]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub importance: Option<bool>,
    /// enac and enac-tv only: shrink each step by the estimate's
    /// signal-to-noise ratio z (Δθ ← z/(1+z)·Δθ, z the regression's F
    /// statistic) [default: off].
    #[arg(long, num_args = 0..=1, default_missing_value = "true", value_name = "BOOL")]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snr_step: Option<bool>,
    /// enac only: solve the regression with its Fisher matrix shrunk towards
    /// the all-action estimate Σ_k ψ_kψ_kᵀ (Eqs. 33, 38),
    /// w = ((1 − λ)F̃ + λΦ)⁻¹g̃, λ ∈ (0, 1]; 0.3 reaches gap 1e-3 on dmp
    /// reach in a median 1 455 rollouts (BENCHMARKS.md §1.2)
    /// [default: off, Table 5's F̃].
    #[arg(long, value_name = "LAMBDA", allow_negative_numbers = true)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fisher_shrinkage: Option<f64>,
    /// Worker threads, 0 = all cores (results do not depend on it) [default: 0].
    #[arg(long, allow_negative_numbers = true)]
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

/// Tuning of one method on one (policy, task): σ (or σ0), step rule and
/// size, M, from the typed table of [`motorskill_sim::tuned`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tuning {
    /// Exploration σ (σ0 in parameter space).
    pub sigma: f64,
    /// Update rule, for the methods that take one.
    pub step: Option<StepKind>,
    /// Its size.
    pub step_size: Option<f64>,
    /// Rollouts per update, where the table sets it (else the method's default).
    pub batch: Option<usize>,
}

/// Exploration σ per representation where the tuned table has no entry
/// (docs/definition.md leaves it open).
pub fn default_sigma(policy: PolicyKind) -> f64 {
    match policy {
        PolicyKind::Dmp => 1.0,
        PolicyKind::Spline => 1.0,
    }
}

/// The step rule a method uses when the tuned table has no entry:
/// natural estimators a KL-bounded step (Eq. 35), vanilla ones, fd and pgpe
/// a fixed learning rate (Table 1); cmaes, pibb and power none.
pub fn step_kind(method: MethodKind) -> Option<StepKind> {
    step_kinds(method).first().copied()
}

/// The step rules `motorskill compare` tunes a method with, the default
/// first. Natural gradients may take either the KL-bounded step of Eq. 35 or
/// a fixed learning rate θ ← θ + αw (Section 4.1: "it can be replaced by a
/// constant learning rate"; Table 5); vanilla gradients, fd and pgpe take a
/// fixed learning rate (Table 1); cmaes, pibb and power have no step rule
/// (their update is a weighted mean of samples).
pub fn step_kinds(method: MethodKind) -> &'static [StepKind] {
    match method {
        MethodKind::Paper(e) if e.is_natural() => &[StepKind::Kl, StepKind::Fixed],
        MethodKind::Paper(_) | MethodKind::Pgpe => &[StepKind::Fixed],
        MethodKind::Cmaes | MethodKind::Pibb | MethodKind::Power | MethodKind::More => &[],
    }
}

/// The [`StepKind`] and size of a step rule.
pub fn step_parts(step: StepRule) -> (StepKind, f64) {
    match step {
        StepRule::Fixed { alpha } => (StepKind::Fixed, alpha),
        StepRule::NaturalKl { epsilon } => (StepKind::Kl, epsilon),
    }
}

/// The step rule of a kind and size.
pub fn step_rule(kind: StepKind, size: f64) -> StepRule {
    match kind {
        StepKind::Fixed => StepRule::Fixed { alpha: size },
        StepKind::Kl => StepRule::NaturalKl { epsilon: size },
    }
}

/// Tuned σ, step rule and size (from `motorskill compare`'s grid search at
/// defaults, [`motorskill_sim::tuned::TUNED`]).
pub fn tuned(policy: PolicyKind, task: TaskKind, method: MethodKind) -> Tuning {
    match motorskill_sim::tuned::lookup(policy, task, method) {
        Some(row) => {
            let parts = row.step.map(step_parts);
            Tuning {
                sigma: row.sigma,
                step: parts.map(|p| p.0),
                step_size: parts.map(|p| p.1),
                batch: row.batch,
            }
        }
        None => {
            // The paper's methods: the fallback rule; the parameter-space
            // methods: their own default (pgpe's dimensionless α).
            let step = if method.is_paper() {
                step_kind(method)
            } else {
                None
            };
            Tuning {
                sigma: default_sigma(policy),
                step,
                step_size: step.map(|k| if k == StepKind::Kl { 1.0 } else { 1e-3 }),
                batch: None,
            }
        }
    }
}

/// Default rollout budget of `learn`.
pub const DEFAULT_ROLLOUTS: usize = 1000;

/// An option a method does not take.
fn not_taken(option: &str, method: MethodKind, takers: &str) -> anyhow::Error {
    anyhow::anyhow!("invalid option {option}: {method} does not take it (only {takers})")
}

impl LearnSettings {
    /// Resolves the settings: policy, task and method default to dmp,
    /// reach and enac; everything else to the tuned defaults of that triple.
    /// Every option the method takes is set in the result; options it does
    /// not take are errors when given and stay unset (`batch` also stays
    /// unset for the parameter-space methods without a tuned M: their own
    /// default; `tv_segments` when absent: the literal Table 6).
    pub fn resolve(&self) -> Result<Self> {
        let p = self;
        let policy = p.policy.unwrap_or(PolicyKind::Dmp);
        let task = p.task.unwrap_or(TaskKind::Reach);
        let method = p.method.clone().unwrap_or_else(|| "enac".into());
        let kind: MethodKind = method.parse()?;
        let tuning = tuned(policy, task, kind);
        let rules = step_kinds(kind);
        if rules.is_empty() {
            if p.step.is_some() {
                return Err(not_taken(
                    "step",
                    kind,
                    "fd, reinforce, gpomdp, enac, enac-tv, pgpe",
                ));
            }
            if p.step_size.is_some() {
                return Err(not_taken(
                    "step-size",
                    kind,
                    "fd, reinforce, gpomdp, enac, enac-tv, pgpe",
                ));
            }
        }
        if let Some(step) = p.step
            && !rules.contains(&step)
        {
            if rules == [StepKind::Fixed] {
                bail!(
                    "invalid option step {}: {kind} takes only a fixed learning rate (--step fixed); KL-bounded steps are for enac and enac-tv",
                    step.name()
                );
            }
            bail!(
                "invalid option step {}: {kind} takes no step rule",
                step.name()
            );
        }
        if let (Some(step), Some(tuned_step)) = (p.step, tuning.step)
            && step != tuned_step
            && p.step_size.is_none()
        {
            bail!(
                "step {} needs a step-size: the tuned default {} for {policy} {task} {method} is for the {} rule",
                step.name(),
                tuning.step_size.unwrap_or(f64::NAN),
                tuned_step.name()
            );
        }
        if p.rho.is_some() && !kind.explores_actions() {
            return Err(not_taken(
                "rho",
                kind,
                "the action-space methods reinforce, gpomdp, enac, enac-tv",
            ));
        }
        if p.fd_delta.is_some() && kind != MethodKind::Paper(EstimatorKind::Fd) {
            return Err(not_taken("fd-delta", kind, "fd"));
        }
        let ridge_takers = [
            EstimatorKind::Fd,
            EstimatorKind::Enac,
            EstimatorKind::EnacTv,
        ];
        let takes_ridge = kind.estimator().is_some_and(|e| ridge_takers.contains(&e));
        if p.ridge.is_some() && !takes_ridge {
            return Err(not_taken("ridge", kind, "fd, enac, enac-tv"));
        }
        if p.pegasus == Some(true) && !kind.is_paper() {
            return Err(not_taken(
                "pegasus",
                kind,
                "the paper's fd, reinforce, gpomdp, enac, enac-tv",
            ));
        }
        let paper = kind.is_paper();
        let s = LearnSettings {
            policy: Some(policy),
            task: Some(task),
            method: Some(method),
            batch: p.batch.or(tuning.batch).or(paper.then_some(DEFAULT_BATCH)),
            rollouts: Some(p.rollouts.unwrap_or(DEFAULT_ROLLOUTS)),
            sigma: Some(p.sigma.unwrap_or(tuning.sigma)),
            rho: kind.explores_actions().then(|| p.rho.unwrap_or(0.0)),
            step: p.step.or(tuning.step),
            step_size: p.step_size.or(tuning.step_size),
            seed: Some(p.seed.unwrap_or(0)),
            pegasus: Some(p.pegasus.unwrap_or(false)),
            fd_delta: (kind == MethodKind::Paper(EstimatorKind::Fd))
                .then(|| p.fd_delta.unwrap_or(default_fd_delta(policy))),
            ridge: takes_ridge.then(|| p.ridge.unwrap_or(0.0)),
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

    /// The method of resolved settings (options that only one method takes
    /// are checked here); `num_steps`, when known, bounds `tv_segments`.
    pub fn method(&self, num_steps: Option<usize>) -> Result<Box<dyn Method>> {
        let kind = self.method_kind()?;
        let sigma = Self::get(self.sigma, "sigma")?;
        if let Some(step_size) = self.step_size
            && !(step_size.is_finite() && step_size > 0.0)
        {
            bail!("invalid step-size {step_size}: must be finite and > 0");
        }
        if let Some(n) = self.tv_segments {
            if kind != MethodKind::Paper(EstimatorKind::EnacTv) {
                return Err(not_taken("tv-segments", kind, "enac-tv"));
            }
            if n == 0 || num_steps.is_some_and(|s| n > s) {
                bail!(
                    "invalid option tv-segments: must lie in 1..={} (the steps of an episode), got {n}",
                    num_steps.map_or("S".to_string(), |s| s.to_string())
                );
            }
        }
        if self.fisher_shrinkage.is_some() && kind != MethodKind::Paper(EstimatorKind::Enac) {
            return Err(not_taken("fisher-shrinkage", kind, "enac"));
        }
        let Some(estimator) = kind.estimator() else {
            if !(sigma.is_finite() && sigma > 0.0) {
                bail!(
                    "invalid sigma {sigma}: the initial exploration σ0 of {kind} must be finite and > 0"
                );
            }
            let step = match (self.step, self.step_size) {
                (Some(k), Some(size)) => Some(step_rule(k, size)),
                _ => None,
            };
            return parameter_space_method(kind, sigma, self.batch, step)
                .map_err(|e| anyhow::anyhow!("{e}"));
        };
        let step_size = Self::get(self.step_size, "step_size")?;
        let step = Self::get(self.step, "step")?;
        let batch = Self::get(self.batch, "batch")?;
        let ridge = self.ridge.unwrap_or(0.0);
        if !(ridge.is_finite() && ridge >= 0.0) {
            bail!("invalid ridge {ridge}: must be finite and >= 0");
        }
        let regularization = if ridge > 0.0 {
            Regularization::Tikhonov { lambda: ridge }
        } else {
            Regularization::None
        };
        let rule = step_rule(step, step_size);
        if self.reuse.is_some() && estimator != EstimatorKind::Enac {
            return Err(not_taken("reuse", kind, "enac"));
        }
        if self.importance.is_some() && self.reuse.is_none() {
            bail!("invalid option importance: it weights reused rollouts; give --reuse N too");
        }
        if self.reuse.is_some_and(|n| !(2..=64).contains(&n)) {
            bail!(
                "invalid option reuse: must lie in 2..=64 batches, got {}",
                self.reuse.unwrap_or(0)
            );
        }
        if self.snr_step == Some(true) && !estimator.is_natural() {
            return Err(not_taken("snr-step", kind, "enac, enac-tv"));
        }
        if let Some(lambda) = self.fisher_shrinkage {
            if !(lambda > 0.0 && lambda <= 1.0) {
                bail!("invalid option fisher-shrinkage {lambda}: must lie in (0, 1]");
            }
            if ridge > 0.0 {
                bail!(
                    "invalid option fisher-shrinkage: it replaces the Fisher solve that --ridge regularises; give one of them"
                );
            }
        }
        if estimator == EstimatorKind::Fd {
            if step == StepKind::Kl {
                bail!("invalid option step: fd has no Fisher matrix; use a fixed learning rate");
            }
            let mut fd = FdMethod::new()
                .rollouts(batch)
                .delta(Self::get(self.fd_delta, "fd_delta")?)
                .alpha(step_size);
            if ridge > 0.0 {
                fd = fd.regularization(regularization);
            }
            return Ok(Box::new(fd));
        }
        let exploration = Exploration::ar1(sigma, self.rho.unwrap_or(0.0))?;
        let reuse = self.reuse.map(|batches| Reuse {
            batches,
            importance: self.importance.unwrap_or(false),
        });
        let snr = (self.snr_step == Some(true)).then_some(SnrStep::Ratio);
        let shrinkage = self
            .fisher_shrinkage
            .map(|lambda| FisherShrinkage { lambda });
        let pg = |e: Box<dyn GradientEstimator + Send + Sync>| -> Box<dyn Method> {
            let mut m = PolicyGradient::new(e, exploration)
                .rollouts(batch)
                .step(rule);
            if let Some(r) = reuse {
                m = m.reuse(r);
            }
            if let Some(z) = snr {
                m = m.snr_step(z);
            }
            if let Some(f) = shrinkage {
                m = m.fisher_shrinkage(f);
            }
            Box::new(m)
        };
        Ok(match estimator {
            EstimatorKind::Reinforce => pg(Box::new(Reinforce::new())),
            EstimatorKind::Gpomdp => pg(Box::new(Gpomdp::new())),
            EstimatorKind::Enac => pg(Box::new(Enac::new().regularization(regularization))),
            EstimatorKind::EnacTv => {
                let mut tv = EnacTv::new().regularization(regularization);
                if let Some(n) = self.tv_segments {
                    tv = tv.time_segments(n);
                }
                pg(Box::new(tv))
            }
            EstimatorKind::Fd => unreachable!("fd is built above"),
        })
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
            (Some(t.sigma), t.step, t.step_size)
        );
    }

    #[test]
    fn the_other_rule_needs_its_own_step_size() {
        let t = tuned(PolicyKind::Dmp, TaskKind::Reach, EstimatorKind::Enac.into());
        let other = if t.step == Some(StepKind::Kl) {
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
