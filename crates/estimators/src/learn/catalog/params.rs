//! One parameter set of a method ([`MethodParams`]: σ, step rule, batch and
//! the options only some methods take), checked against the catalog and
//! built into the method.

use motorskill_primitives::exploration::Exploration;

use super::{DEFAULT_BATCH, MethodInfo, MethodKind, Opt, StepKind, takers};
use crate::learn::cmaes::Cmaes;
use crate::learn::more::More;
use crate::learn::pgpe::Pgpe;
use crate::learn::pibb::Pibb;
use crate::learn::power::Power;
use crate::learn::reps::Reps;
use crate::learn::{
    BatchGrowth, FdMethod, FisherShrinkage, Method, PolicyGradient, Reuse, SnrStep, Trigger,
};
use crate::{
    Enac, EnacTv, EstimatorKind, Gpomdp, GradientEstimator, Regularization, Reinforce, StepRule,
};

/// The options only some methods take ([`Opt`]); `None`: not set.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MethodOptions {
    /// Correlation ρ ∈ [0, 1) of the exploration noise on the actions.
    pub rho: Option<f64>,
    /// fd's perturbation size δ [default: σ].
    pub fd_delta: Option<f64>,
    /// Tikhonov λ ≥ 0 of the Fisher (or design) solve.
    pub ridge: Option<f64>,
    /// eNAC-tv's N piecewise-constant baselines (Section 4.3.2).
    pub tv_segments: Option<usize>,
    /// eNAC's reuse of recent batches.
    pub reuse: Option<Reuse>,
    /// The step shrunk by the signal-to-noise ratio.
    pub snr_step: Option<SnrStep>,
    /// eNAC's Fisher shrinkage λ ∈ (0, 1].
    pub fisher_shrinkage: Option<f64>,
    /// The batch grown when the noise dominates.
    pub batch_growth: Option<BatchGrowth>,
}

impl MethodOptions {
    /// Nothing set.
    pub const NONE: MethodOptions = MethodOptions {
        rho: None,
        fd_delta: None,
        ridge: None,
        tv_segments: None,
        reuse: None,
        snr_step: None,
        fisher_shrinkage: None,
        batch_growth: None,
    };

    /// The options that are set.
    fn given(&self) -> impl Iterator<Item = Opt> {
        [
            (Opt::ActionNoise, self.rho.is_some()),
            (Opt::FdDelta, self.fd_delta.is_some()),
            (Opt::Ridge, self.ridge.is_some()),
            (Opt::TvSegments, self.tv_segments.is_some()),
            (Opt::Reuse, self.reuse.is_some()),
            (Opt::SnrStep, self.snr_step.is_some()),
            (Opt::FisherShrinkage, self.fisher_shrinkage.is_some()),
            (Opt::BatchGrowth, self.batch_growth.is_some()),
        ]
        .into_iter()
        .filter_map(|(o, set)| set.then_some(o))
    }
}

/// Everything a method is built from: its exploration σ, step rule and
/// batch, and the options only some methods take.
///
/// σ is the exploration on the accelerations for the action-space methods
/// (Eq. 10), the initial σ0 of the perturbations N(θ, σ0² I) for the
/// parameter-space methods, and fd's perturbation size δ where
/// [`MethodOptions::fd_delta`] is not set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MethodParams {
    /// The method.
    pub method: MethodKind,
    /// Exploration σ (σ0 in parameter space).
    pub sigma: f64,
    /// Update rule and size; `None` for the methods without one (or, for
    /// pgpe, its default).
    pub step: Option<StepRule>,
    /// Rollouts per update; `None`: the method's own default.
    pub batch: Option<usize>,
    /// The options only some methods take.
    pub options: MethodOptions,
}

/// A parameter set that does not fit its method.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParamsError {
    /// An option the method does not take.
    #[error("invalid option {option}: {method} does not take it (only {takers})")]
    NotTaken {
        /// The option, as on the command line.
        option: &'static str,
        /// The method.
        method: MethodKind,
        /// The methods that take it.
        takers: String,
    },
    /// A step rule the method does not take.
    #[error(
        "invalid option step {step}: {method} takes only a fixed learning rate (--step fixed); KL-bounded steps are for {takers}"
    )]
    StepNotTaken {
        /// The rule.
        step: StepKind,
        /// The method.
        method: MethodKind,
        /// The methods that take it.
        takers: String,
    },
    /// A method that needs a step rule has none.
    #[error("invalid option step: {method} needs a step rule and its size")]
    MissingStep {
        /// The method.
        method: MethodKind,
    },
    /// Another step rule than the default, without its size.
    #[error(
        "invalid option step {step}: it needs a step-size for {method} (the default {default_size} is for --step {default_step})"
    )]
    NeedsStepSize {
        /// The rule asked for.
        step: StepKind,
        /// The method.
        method: MethodKind,
        /// The default rule.
        default_step: StepKind,
        /// Its size.
        default_size: f64,
    },
    /// A value out of its range.
    #[error("invalid {option} {value}: {reason}")]
    OutOfRange {
        /// The option.
        option: &'static str,
        /// The value given.
        value: f64,
        /// Its range.
        reason: &'static str,
    },
    /// Two options that exclude each other.
    #[error("invalid option {option}: {reason}")]
    Conflict {
        /// The option.
        option: &'static str,
        /// Why.
        reason: &'static str,
    },
    /// The method itself refused an option.
    #[error("invalid option {option}: {reason}")]
    Method {
        /// The option.
        option: &'static str,
        /// Why.
        reason: String,
    },
}

fn out_of_range(option: &'static str, value: f64, reason: &'static str) -> ParamsError {
    ParamsError::OutOfRange {
        option,
        value,
        reason,
    }
}

impl MethodParams {
    /// `method` exploring with σ = `sigma`, nothing else set.
    #[must_use]
    pub const fn new(method: MethodKind, sigma: f64) -> Self {
        Self {
            method,
            sigma,
            step: None,
            batch: None,
            options: MethodOptions::NONE,
        }
    }

    /// The step rule.
    #[must_use]
    pub const fn with_step(mut self, step: StepRule) -> Self {
        self.step = Some(step);
        self
    }

    /// Rollouts per update.
    #[must_use]
    pub const fn with_batch(mut self, batch: usize) -> Self {
        self.batch = Some(batch);
        self
    }

    /// The options only some methods take.
    #[must_use]
    pub const fn with_options(mut self, options: MethodOptions) -> Self {
        self.options = options;
        self
    }

    /// What the catalog says about the method.
    #[must_use]
    pub fn info(&self) -> &'static MethodInfo {
        self.method.info()
    }

    /// The step rule's kind, if any.
    #[must_use]
    pub fn step_kind(&self) -> Option<StepKind> {
        self.step.map(|s| StepKind::of(s).0)
    }

    /// The step rule's size (α or ε), if any.
    #[must_use]
    pub fn step_size(&self) -> Option<f64> {
        self.step.map(|s| StepKind::of(s).1)
    }

    /// These parameters with the step rule a user asked for: `kind` and
    /// `size` as given (`None`: not given) over the defaults of `self`. A
    /// rule other than the default needs its size; a method without a step
    /// rule takes neither.
    pub fn override_step(
        mut self,
        kind: Option<StepKind>,
        size: Option<f64>,
    ) -> Result<Self, ParamsError> {
        let info = self.info();
        let has_step = |i: &MethodInfo| !i.steps.is_empty();
        if info.steps.is_empty() {
            for (flag, given) in [("step", kind.is_some()), ("step-size", size.is_some())] {
                if given {
                    return Err(ParamsError::NotTaken {
                        option: flag,
                        method: self.method,
                        takers: takers(has_step),
                    });
                }
            }
            return Ok(self);
        }
        if let Some(k) = kind {
            self.check_step_kind(k)?;
        }
        let default = self.step.map(StepKind::of);
        self.step = match (kind, size, default) {
            (None, None, _) => self.step,
            (Some(k), Some(x), _) => Some(k.rule(x)),
            (None, Some(x), Some((dk, _))) => Some(dk.rule(x)),
            (None, Some(x), None) => Some(info.steps[0].rule(x)),
            (Some(k), None, Some((dk, dx))) if k == dk => Some(k.rule(dx)),
            (Some(k), None, Some((dk, dx))) => {
                return Err(ParamsError::NeedsStepSize {
                    step: k,
                    method: self.method,
                    default_step: dk,
                    default_size: dx,
                });
            }
            (Some(_), None, None) => {
                return Err(ParamsError::MissingStep {
                    method: self.method,
                });
            }
        };
        Ok(self)
    }

    fn check_step_kind(&self, k: StepKind) -> Result<(), ParamsError> {
        let info = self.info();
        if info.steps.contains(&k) {
            return Ok(());
        }
        if info.steps.is_empty() {
            return Err(ParamsError::NotTaken {
                option: "step",
                method: self.method,
                takers: takers(|i| !i.steps.is_empty()),
            });
        }
        Err(ParamsError::StepNotTaken {
            step: k,
            method: self.method,
            takers: takers(|i| i.steps.contains(&k)),
        })
    }

    /// Checks the parameters against the catalog: σ, the step rule, the
    /// options the method takes and their ranges. What depends on the task
    /// (enough rollouts for K parameters, segments within the episode) the
    /// method checks when the loop starts ([`Method::check`]).
    pub fn check(&self) -> Result<(), ParamsError> {
        let info = self.info();
        if !(self.sigma.is_finite() && self.sigma > 0.0) {
            return Err(out_of_range("sigma", self.sigma, "must be finite and > 0"));
        }
        match self.step {
            Some(rule) => {
                let (k, size) = StepKind::of(rule);
                self.check_step_kind(k)?;
                if !(size.is_finite() && size > 0.0) {
                    return Err(out_of_range("step-size", size, "must be finite and > 0"));
                }
            }
            None if info.needs_step => {
                return Err(ParamsError::MissingStep {
                    method: self.method,
                });
            }
            None => {}
        }
        for opt in self.options.given() {
            self.method.refuse_unless_taken(opt, opt.flag())?;
        }
        let o = &self.options;
        if let Some(r) = o.rho
            && !(0.0..1.0).contains(&r)
        {
            return Err(out_of_range("rho", r, "must lie in [0, 1)"));
        }
        if let Some(d) = o.fd_delta
            && !(d.is_finite() && d > 0.0)
        {
            return Err(out_of_range("fd-delta", d, "must be finite and > 0"));
        }
        if let Some(r) = o.ridge
            && !(r.is_finite() && r >= 0.0)
        {
            return Err(out_of_range("ridge", r, "must be finite and >= 0"));
        }
        if o.tv_segments == Some(0) {
            return Err(ParamsError::Conflict {
                option: "tv-segments",
                reason: "must be at least 1 (and at most the steps of an episode)",
            });
        }
        if let Some(r) = o.reuse
            && !(2..=64).contains(&r.batches)
        {
            return Err(out_of_range(
                "reuse",
                r.batches as f64,
                "must lie in 2..=64 batches",
            ));
        }
        if let Some(lambda) = o.fisher_shrinkage {
            if !(lambda > 0.0 && lambda <= 1.0) {
                return Err(out_of_range(
                    "fisher-shrinkage",
                    lambda,
                    "must lie in (0, 1]",
                ));
            }
            if o.ridge.is_some_and(|r| r > 0.0) {
                return Err(ParamsError::Conflict {
                    option: "fisher-shrinkage",
                    reason: "it replaces the Fisher solve that --ridge regularises; give one of them",
                });
            }
        }
        if let Some(g) = o.batch_growth {
            if let Trigger::Snr(th) = g.trigger
                && !(th.is_finite() && th > 0.0)
            {
                return Err(out_of_range(
                    "batch-growth",
                    th,
                    "the threshold must be finite and > 0",
                ));
            }
            if self.batch.is_some_and(|b| g.max < b) {
                return Err(ParamsError::Conflict {
                    option: "batch-growth",
                    reason: "the largest batch must be at least the first batch",
                });
            }
        }
        Ok(())
    }

    /// The method, after [`check`](Self::check).
    pub fn build(&self) -> Result<Box<dyn Method>, ParamsError> {
        self.build_with_blocks(None)
    }

    /// The method for a task with per-DOF `blocks` (the T-ball, Section
    /// 5.2): eNAC and eNAC-tv fit one block of the natural gradient to each
    /// DOF's return, and their SNR step and batch growth read each block's
    /// statistic; the other methods ignore the blocks.
    pub fn build_with_blocks(
        &self,
        blocks: Option<&[usize]>,
    ) -> Result<Box<dyn Method>, ParamsError> {
        self.check()?;
        let o = &self.options;
        let ridge = o.ridge.unwrap_or(0.0);
        let regularization = if ridge > 0.0 {
            Regularization::Tikhonov { lambda: ridge }
        } else {
            Regularization::None
        };
        let batch = self.batch;
        Ok(match self.method {
            MethodKind::Paper(EstimatorKind::Fd) => {
                let mut fd = FdMethod::new()
                    .delta(o.fd_delta.unwrap_or(self.sigma))
                    .alpha(self.step_size().unwrap_or(0.0));
                if let Some(m) = batch {
                    fd = fd.rollouts(m);
                }
                if ridge > 0.0 {
                    fd = fd.regularization(regularization);
                }
                Box::new(fd)
            }
            MethodKind::Paper(e) => self.policy_gradient(e, blocks, regularization)?,
            MethodKind::Cmaes => {
                let mut m = Cmaes::new(self.sigma);
                if let Some(n) = batch {
                    m = m.population(n);
                }
                Box::new(m)
            }
            MethodKind::Pibb => {
                let mut m = Pibb::new(self.sigma);
                if let Some(n) = batch {
                    m = m.population(n);
                }
                Box::new(m)
            }
            MethodKind::Power => {
                let mut m = Power::new(self.sigma);
                if let Some(n) = batch {
                    m = m.rollouts(n);
                }
                Box::new(m)
            }
            MethodKind::Pgpe => {
                let mut m = Pgpe::new(self.sigma);
                if let Some(n) = batch {
                    m = m.rollouts(n);
                }
                if let Some(a) = self.step_size() {
                    m = m.step(a);
                }
                Box::new(m)
            }
            MethodKind::More => {
                let mut m = More::new(self.sigma);
                if let Some(n) = batch {
                    m = m.population(n);
                }
                Box::new(m)
            }
            MethodKind::Reps => {
                let mut m = Reps::new(self.sigma);
                if let Some(n) = batch {
                    m = m.population(n);
                }
                Box::new(m)
            }
        })
    }

    /// One of the paper's gradient methods (REINFORCE, G(PO)MDP, eNAC,
    /// eNAC-tv) with its convergence options; `blocks` are the per-DOF
    /// parameter blocks (block-diagonal Fisher and per-block statistics).
    fn policy_gradient(
        &self,
        e: EstimatorKind,
        blocks: Option<&[usize]>,
        regularization: Regularization,
    ) -> Result<Box<dyn Method>, ParamsError> {
        let o = &self.options;
        let (batch, step) = (self.batch, self.step);
        let estimator: Box<dyn GradientEstimator + Send + Sync> = match e {
            EstimatorKind::Reinforce => Box::new(Reinforce::new()),
            EstimatorKind::Gpomdp => Box::new(Gpomdp::new()),
            EstimatorKind::Enac => {
                let mut enac = Enac::new().regularization(regularization);
                if let Some(b) = blocks {
                    enac = enac.block_diagonal(b.to_vec());
                }
                Box::new(enac)
            }
            EstimatorKind::Fd => unreachable!("fd is built by build_with_blocks"),
            EstimatorKind::EnacTv => {
                let mut tv = EnacTv::new().regularization(regularization);
                if let Some(n) = o.tv_segments {
                    tv = tv.time_segments(n);
                }
                if let Some(b) = blocks {
                    tv = tv.block_diagonal(b.to_vec());
                }
                Box::new(tv)
            }
        };
        let exploration = Exploration::ar1(self.sigma, o.rho.unwrap_or(0.0)).map_err(|e| {
            ParamsError::Method {
                option: "sigma",
                reason: e.to_string(),
            }
        })?;
        let mut m = PolicyGradient::new(estimator, exploration)
            .rollouts(batch.unwrap_or(DEFAULT_BATCH))
            .step(step.ok_or(ParamsError::MissingStep {
                method: self.method,
            })?);
        if let Some(r) = o.reuse {
            m = m.reuse(r);
        }
        if let Some(z) = o.snr_step {
            m = m.snr_step(z);
        }
        if let Some(lambda) = o.fisher_shrinkage {
            m = m.fisher_shrinkage(FisherShrinkage { lambda });
        }
        if let Some(g) = o.batch_growth {
            m = m.batch_growth(g);
        }
        if let Some(b) = blocks {
            m = m.blocks(b.to_vec());
        }
        Ok(Box::new(m))
    }

    /// The parameters as JSON (for logs): method, sigma, step, step_size,
    /// batch and the options that are set.
    #[must_use]
    pub fn to_json(&self) -> serde_json::Value {
        let o = &self.options;
        let mut v = serde_json::json!({
            "method": self.method.name(),
            "sigma": self.sigma,
            "step": self.step_kind(),
            "step_size": self.step_size(),
            "batch": self.batch,
        });
        let set = |v: &mut serde_json::Value, k: &str, x: serde_json::Value| {
            if !x.is_null() {
                v[k] = x;
            }
        };
        set(&mut v, "rho", serde_json::json!(o.rho));
        set(&mut v, "fd_delta", serde_json::json!(o.fd_delta));
        set(&mut v, "ridge", serde_json::json!(o.ridge));
        set(&mut v, "tv_segments", serde_json::json!(o.tv_segments));
        set(
            &mut v,
            "reuse",
            serde_json::json!(o.reuse.map(|r| r.batches)),
        );
        set(
            &mut v,
            "importance",
            serde_json::json!(o.reuse.map(|r| r.importance)),
        );
        set(
            &mut v,
            "snr_step",
            serde_json::json!(o.snr_step.map(|s| format!("{s:?}"))),
        );
        set(
            &mut v,
            "fisher_shrinkage",
            serde_json::json!(o.fisher_shrinkage),
        );
        if let Some(g) = o.batch_growth {
            v["batch_growth"] = serde_json::json!({
                "trigger": format!("{:?}", g.trigger), "factor": g.factor, "max": g.max,
            });
        }
        v
    }
}
