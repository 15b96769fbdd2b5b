//! The catalog of learning methods: for every method its name, its help
//! text, the step rules and options it takes, its batch sizes, and how it is
//! built from one parameter set ([`MethodParams`]).
//!
//! Everything the programs know about a method is here: `learn`, `compare`
//! and `tball` read names, help text, defaults and the "option not taken"
//! rules from [`MethodKind::info`], and build every method through
//! [`MethodParams::build`]. Adding a method is a row of [`CATALOG`], a
//! variant of [`MethodKind`], an arm of [`MethodParams::build`] and its
//! file; the tuned tables (`motorskill_sim::tuned`) then take its rows.
//!
//! The parameters are checked once ([`MethodParams::check`], the
//! `Params → check()` of linfa's param_guard) into typed errors
//! ([`ParamsError`]) before anything runs.
//!
//! # Example
//! ```
//! use motorskill_estimators::learn::{MethodKind, MethodParams, StepKind};
//! use motorskill_estimators::StepRule;
//!
//! let kind: MethodKind = "enac".parse()?;
//! assert_eq!(kind.info().steps, &[StepKind::Kl, StepKind::Fixed]);
//! let params = MethodParams::new(kind, 0.3)
//!     .with_step(StepRule::Fixed { alpha: 1.0 })
//!     .with_batch(15);
//! let method = params.build()?;
//! assert_eq!(method.name(), "enac");
//! // An option the method does not take is a typed error.
//! let err = MethodParams::new("cmaes".parse()?, 1.0)
//!     .with_step(StepRule::Fixed { alpha: 0.1 })
//!     .check()
//!     .unwrap_err();
//! assert!(err.to_string().contains("cmaes does not take it"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt;
use std::str::FromStr;

use motorskill_primitives::exploration::Exploration;

use super::cmaes::Cmaes;
use super::more::More;
use super::pgpe::Pgpe;
use super::pibb::Pibb;
use super::power::Power;
use super::reps::Reps;
use super::{
    BatchGrowth, FdMethod, FisherShrinkage, Method, PolicyGradient, Reuse, SnrStep, Trigger,
};
use crate::{
    Enac, EnacTv, EstimatorKind, Gpomdp, GradientEstimator, Regularization, Reinforce, StepRule,
};

/// A learning method of the loop, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MethodKind {
    /// One of the paper's five estimators with its step rule (Tables 2–6).
    Paper(EstimatorKind),
    /// `cmaes`: CMA-ES (Hansen 2016, arXiv:1604.00772).
    Cmaes,
    /// `pibb`: PI^BB (Stulp & Sigaud 2012).
    Pibb,
    /// `power`: PoWER (Kober & Peters 2009).
    Power,
    /// `pgpe`: PGPE (Sehnke et al. 2010), a policy gradient with exploration
    /// in parameter space.
    Pgpe,
    /// `more`: MORE (Abdolmaleki et al. 2015), a KL-bounded search
    /// distribution update on a quadratic model of the return.
    More,
    /// `reps`: episodic REPS (Peters, Mülling & Altün 2010), KL-bounded
    /// reward weighting and a weighted maximum-likelihood Gaussian.
    Reps,
}

/// Where a method explores.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Space {
    /// Noise on the actions (Eq. 10): REINFORCE, G(PO)MDP, eNAC, eNAC-tv.
    Actions,
    /// Perturbations of θ, evaluated noise-free (finite differences and the
    /// search-distribution methods).
    Parameters,
}

/// What `compare`'s grid search tunes for a method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tune {
    /// The step size of each step rule it takes, at each exploration σ of
    /// the grid.
    StepRules,
    /// The step size of each step rule, at the first σ of the grid only (fd:
    /// its rollouts do not explore, Section 5.1).
    StepRulesAtFirstSigma,
    /// The initial exploration σ0 alone.
    Sigma0,
}

/// The kind of a step rule (Table 1 / Eq. 35), as on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StepKind {
    /// Fixed learning rate: Δθ = α g.
    Fixed,
    /// Natural-gradient step bounded in KL: ½ΔθᵀFΔθ = ε (Eq. 35).
    Kl,
}

impl StepKind {
    /// Both, in the order of the command line's help.
    pub const ALL: [StepKind; 2] = [StepKind::Fixed, StepKind::Kl];

    /// The name used on the command line and in TOML files.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            StepKind::Fixed => "fixed",
            StepKind::Kl => "kl",
        }
    }

    /// The step rule of this kind with size `size` (α or ε).
    #[must_use]
    pub fn rule(self, size: f64) -> StepRule {
        match self {
            StepKind::Fixed => StepRule::Fixed { alpha: size },
            StepKind::Kl => StepRule::NaturalKl { epsilon: size },
        }
    }

    /// The kind and size of a step rule.
    #[must_use]
    pub fn of(rule: StepRule) -> (StepKind, f64) {
        match rule {
            StepRule::Fixed { alpha } => (StepKind::Fixed, alpha),
            StepRule::NaturalKl { epsilon } => (StepKind::Kl, epsilon),
        }
    }
}

impl fmt::Display for StepKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown step rule name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown step rule `{name}` (expected fixed or kl)")]
pub struct ParseStepKindError {
    /// The rejected name.
    pub name: String,
}

impl FromStr for StepKind {
    type Err = ParseStepKindError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        StepKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| ParseStepKindError { name: s.into() })
    }
}

/// An option that only some methods take ([`MethodInfo::options`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Opt {
    /// Correlation ρ of the exploration noise on the actions (and, on the
    /// T-ball, how the joints share and scale it).
    ActionNoise,
    /// fd's perturbation size δ.
    FdDelta,
    /// Tikhonov regularisation of the Fisher (or design) solve.
    Ridge,
    /// eNAC-tv's piecewise-constant baselines.
    TvSegments,
    /// eNAC's reuse of recent batches ([`Reuse`]).
    Reuse,
    /// The step shrunk by the estimate's signal-to-noise ratio ([`SnrStep`]).
    SnrStep,
    /// eNAC's Fisher shrinkage ([`FisherShrinkage`]).
    FisherShrinkage,
    /// A batch that grows when the noise dominates ([`BatchGrowth`]).
    BatchGrowth,
    /// PEGASUS: the same random numbers every update (Section 5.1).
    Pegasus,
}

impl Opt {
    /// The option's name on `learn`'s command line.
    #[must_use]
    pub fn flag(self) -> &'static str {
        match self {
            Opt::ActionNoise => "rho",
            Opt::FdDelta => "fd-delta",
            Opt::Ridge => "ridge",
            Opt::TvSegments => "tv-segments",
            Opt::Reuse => "reuse",
            Opt::SnrStep => "snr-step",
            Opt::FisherShrinkage => "fisher-shrinkage",
            Opt::BatchGrowth => "batch-growth",
            Opt::Pegasus => "pegasus",
        }
    }
}

/// What the programs know about a method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MethodInfo {
    /// The method.
    pub kind: MethodKind,
    /// Its command-line name.
    pub name: &'static str,
    /// One line of help (the command lines' list of methods).
    pub help: &'static str,
    /// Where it explores.
    pub space: Space,
    /// One of the paper's five (Section 5.1's comparison, Fig. 4).
    pub paper: bool,
    /// The step rules it takes, its default first (empty: none, its update
    /// is a weighted mean of samples or has its own rate).
    pub steps: &'static [StepKind],
    /// Whether it needs a step rule (else a missing one means its own
    /// default).
    pub needs_step: bool,
    /// The options it takes besides σ, the step rule and the batch.
    pub options: &'static [Opt],
    /// Rollouts per update where nothing else sets them (`None`: its own
    /// default, which may depend on K).
    pub default_batch: Option<usize>,
    /// The rollouts per update `compare` tries beside the default.
    pub batch_grid: &'static [usize],
    /// What `compare`'s grid search tunes.
    pub tune: Tune,
    /// What `--batch` means for it.
    pub batch_help: &'static str,
}

/// Rollouts per update M of the paper's methods by default.
pub const DEFAULT_BATCH: usize = 15;

const NATURAL_STEPS: &[StepKind] = &[StepKind::Kl, StepKind::Fixed];
const FIXED_STEP: &[StepKind] = &[StepKind::Fixed];
const PAPER_BATCH_GRID: &[usize] = &[30, 60];
const PAPER_BATCH: &str = "rollouts per update M";

/// Every method, in the order of the command lines' lists: the paper's five
/// (Tables 2–6), then the parameter-space methods that followed them.
pub const CATALOG: &[MethodInfo] = &[
    MethodInfo {
        kind: MethodKind::Paper(EstimatorKind::Fd),
        name: "fd",
        help: "finite differences (Table 2): noise-free evaluations of ±δ perturbations, regressed",
        space: Space::Parameters,
        paper: true,
        steps: FIXED_STEP,
        needs_step: true,
        options: &[Opt::FdDelta, Opt::Ridge, Opt::Pegasus],
        default_batch: Some(DEFAULT_BATCH),
        batch_grid: PAPER_BATCH_GRID,
        tune: Tune::StepRulesAtFirstSigma,
        batch_help: "evaluations per update (θ and M − 1 perturbations)",
    },
    MethodInfo {
        kind: MethodKind::Paper(EstimatorKind::Reinforce),
        name: "reinforce",
        help: "episodic REINFORCE (Table 3), noise on the actions",
        space: Space::Actions,
        paper: true,
        steps: FIXED_STEP,
        needs_step: true,
        options: &[Opt::ActionNoise, Opt::Pegasus],
        default_batch: Some(DEFAULT_BATCH),
        batch_grid: PAPER_BATCH_GRID,
        tune: Tune::StepRules,
        batch_help: PAPER_BATCH,
    },
    MethodInfo {
        kind: MethodKind::Paper(EstimatorKind::Gpomdp),
        name: "gpomdp",
        help: "G(PO)MDP / policy gradient theorem (Table 4), noise on the actions",
        space: Space::Actions,
        paper: true,
        steps: FIXED_STEP,
        needs_step: true,
        options: &[Opt::ActionNoise, Opt::Pegasus],
        default_batch: Some(DEFAULT_BATCH),
        batch_grid: PAPER_BATCH_GRID,
        tune: Tune::StepRules,
        batch_help: PAPER_BATCH,
    },
    MethodInfo {
        kind: MethodKind::Paper(EstimatorKind::Enac),
        name: "enac",
        help: "episodic natural actor-critic, constant baseline (Table 5)",
        space: Space::Actions,
        paper: true,
        steps: NATURAL_STEPS,
        needs_step: true,
        options: &[
            Opt::ActionNoise,
            Opt::Ridge,
            Opt::Reuse,
            Opt::SnrStep,
            Opt::FisherShrinkage,
            Opt::BatchGrowth,
            Opt::Pegasus,
        ],
        default_batch: Some(DEFAULT_BATCH),
        batch_grid: PAPER_BATCH_GRID,
        tune: Tune::StepRules,
        batch_help: PAPER_BATCH,
    },
    MethodInfo {
        kind: MethodKind::Paper(EstimatorKind::EnacTv),
        name: "enac-tv",
        help: "episodic natural actor-critic, time-variant baseline (Table 6)",
        space: Space::Actions,
        paper: true,
        steps: NATURAL_STEPS,
        needs_step: true,
        options: &[
            Opt::ActionNoise,
            Opt::Ridge,
            Opt::TvSegments,
            Opt::SnrStep,
            Opt::BatchGrowth,
            Opt::Pegasus,
        ],
        default_batch: Some(DEFAULT_BATCH),
        batch_grid: PAPER_BATCH_GRID,
        tune: Tune::StepRules,
        batch_help: PAPER_BATCH,
    },
    MethodInfo {
        kind: MethodKind::Cmaes,
        name: "cmaes",
        help: "CMA-ES (Hansen 2016), σ the initial step size σ0",
        space: Space::Parameters,
        paper: false,
        steps: &[],
        needs_step: false,
        options: &[],
        default_batch: None,
        batch_grid: &[],
        tune: Tune::Sigma0,
        batch_help: "the population λ [default 4 + ⌊3 ln K⌋]",
    },
    MethodInfo {
        kind: MethodKind::Pibb,
        name: "pibb",
        help: "PI^BB (Stulp & Sigaud 2012), reward-weighted averaging with covariance adaptation",
        space: Space::Parameters,
        paper: false,
        steps: &[],
        needs_step: false,
        options: &[],
        default_batch: None,
        batch_grid: &[],
        tune: Tune::Sigma0,
        batch_help: "samples per update [default 10]",
    },
    MethodInfo {
        kind: MethodKind::Power,
        name: "power",
        help: "PoWER (Kober & Peters 2009), importance-weighted best rollouts",
        space: Space::Parameters,
        paper: false,
        steps: &[],
        needs_step: false,
        options: &[],
        default_batch: None,
        batch_grid: &[],
        tune: Tune::Sigma0,
        batch_help: "new rollouts per update [default 2]",
    },
    MethodInfo {
        kind: MethodKind::Pgpe,
        name: "pgpe",
        help: "PGPE (Sehnke et al. 2010), symmetric sampling in parameter space",
        space: Space::Parameters,
        paper: false,
        steps: FIXED_STEP,
        needs_step: false,
        options: &[],
        default_batch: Some(4),
        batch_grid: &[8, 16],
        tune: Tune::Sigma0,
        batch_help: "samples per update, two per symmetric pair [default 4]",
    },
    MethodInfo {
        kind: MethodKind::More,
        name: "more",
        help: "MORE (Abdolmaleki et al. 2015), KL-bounded update on a quadratic model",
        space: Space::Parameters,
        paper: false,
        steps: &[],
        needs_step: false,
        options: &[],
        default_batch: None,
        batch_grid: &[],
        tune: Tune::Sigma0,
        batch_help: "samples per update [default 15]",
    },
    MethodInfo {
        kind: MethodKind::Reps,
        name: "reps",
        help: "REPS (Peters, Mülling & Altün 2010), KL-bounded weights, weighted ML of a full Gaussian",
        space: Space::Parameters,
        paper: false,
        steps: &[],
        needs_step: false,
        options: &[],
        default_batch: None,
        batch_grid: &[],
        tune: Tune::Sigma0,
        batch_help: "samples per update [default 15]",
    },
];

impl MethodKind {
    /// Every method, in the catalog's order.
    pub const ALL: [MethodKind; 11] = [
        MethodKind::Paper(EstimatorKind::Fd),
        MethodKind::Paper(EstimatorKind::Reinforce),
        MethodKind::Paper(EstimatorKind::Gpomdp),
        MethodKind::Paper(EstimatorKind::Enac),
        MethodKind::Paper(EstimatorKind::EnacTv),
        MethodKind::Cmaes,
        MethodKind::Pibb,
        MethodKind::Power,
        MethodKind::Pgpe,
        MethodKind::More,
        MethodKind::Reps,
    ];

    /// The method of a catalog name, at compile time (for the tuned tables:
    /// an unknown name does not compile).
    #[must_use]
    pub const fn named(name: &str) -> MethodKind {
        let mut i = 0;
        while i < CATALOG.len() {
            if const_eq(CATALOG[i].name, name) {
                return CATALOG[i].kind;
            }
            i += 1;
        }
        panic!("unknown method name");
    }

    /// What the catalog says about it.
    #[must_use]
    pub fn info(self) -> &'static MethodInfo {
        CATALOG
            .iter()
            .find(|i| i.kind == self)
            .expect("every method has a row in the catalog")
    }

    /// The command-line name.
    #[must_use]
    pub fn name(self) -> &'static str {
        self.info().name
    }

    /// The paper's estimator, if it is one.
    #[must_use]
    pub fn estimator(self) -> Option<EstimatorKind> {
        match self {
            MethodKind::Paper(e) => Some(e),
            _ => None,
        }
    }

    /// True for the methods that put the exploration noise on the actions
    /// (Eq. 10): REINFORCE, G(PO)MDP, eNAC, eNAC-tv.
    #[must_use]
    pub fn explores_actions(self) -> bool {
        self.info().space == Space::Actions
    }

    /// True for the paper's methods (Section 5.1's comparison, Fig. 4).
    #[must_use]
    pub fn is_paper(self) -> bool {
        self.info().paper
    }

    /// Whether it takes `opt`.
    #[must_use]
    pub fn takes(self, opt: Opt) -> bool {
        self.info().options.contains(&opt)
    }

    /// `Ok` if it takes `opt`, else the error naming the option as `flag`
    /// and the methods that take it.
    pub fn refuse_unless_taken(self, opt: Opt, flag: &'static str) -> Result<(), ParamsError> {
        if self.takes(opt) {
            Ok(())
        } else {
            Err(ParamsError::NotTaken {
                option: flag,
                method: self,
                takers: takers(|i| i.options.contains(&opt)),
            })
        }
    }
}

const fn const_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// The names of the methods whose row satisfies `pred`, comma-separated.
fn takers(pred: impl Fn(&MethodInfo) -> bool) -> String {
    CATALOG
        .iter()
        .filter(|i| pred(i))
        .map(|i| i.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Every method name, comma-separated, in the catalog's order.
#[must_use]
pub fn method_names() -> String {
    takers(|_| true)
}

impl From<EstimatorKind> for MethodKind {
    fn from(e: EstimatorKind) -> Self {
        MethodKind::Paper(e)
    }
}

/// Serialized as its command-line name.
impl serde::Serialize for MethodKind {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl fmt::Display for MethodKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown method name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown method `{name}` (expected one of {expected})")]
pub struct ParseMethodKindError {
    /// The rejected name.
    pub name: String,
    /// The catalog's names.
    pub expected: String,
}

impl FromStr for MethodKind {
    type Err = ParseMethodKindError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        CATALOG
            .iter()
            .find(|i| i.name == s)
            .map(|i| i.kind)
            .ok_or_else(|| ParseMethodKindError {
                name: s.to_string(),
                expected: method_names(),
            })
    }
}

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
        let step = self.step;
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
            MethodKind::Paper(e) => {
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
                    EstimatorKind::Fd => unreachable!("fd is built above"),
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
                let exploration =
                    Exploration::ar1(self.sigma, o.rho.unwrap_or(0.0)).map_err(|e| {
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
                Box::new(m)
            }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::Problem;

    #[test]
    fn names_round_trip_and_every_method_has_one_row() {
        assert_eq!(CATALOG.len(), MethodKind::ALL.len());
        for k in MethodKind::ALL {
            assert_eq!(k.name().parse::<MethodKind>().unwrap(), k);
            assert_eq!(k.to_string(), k.name());
            assert_eq!(MethodKind::named(k.name()), k);
            assert_eq!(CATALOG.iter().filter(|i| i.kind == k).count(), 1);
        }
        for e in EstimatorKind::ALL {
            assert_eq!(MethodKind::from(e).estimator(), Some(e));
            assert_eq!(MethodKind::from(e).name(), e.name());
        }
        let err = "cma-es".parse::<MethodKind>().unwrap_err().to_string();
        assert!(err.contains("cmaes, pibb"), "{err}");
        assert!(!MethodKind::Cmaes.explores_actions());
        assert!(!MethodKind::Paper(EstimatorKind::Fd).explores_actions());
        assert!(MethodKind::Paper(EstimatorKind::Enac).explores_actions());
    }

    #[test]
    fn every_method_builds_with_its_defaults_and_names_itself() {
        for info in CATALOG {
            let mut p = MethodParams::new(info.kind, 0.5);
            if let Some(&k) = info.steps.first() {
                p = p.with_step(k.rule(0.1));
            }
            let m = p.build().unwrap();
            assert_eq!(m.name(), info.name);
            m.check(&Problem {
                num_params: 3,
                num_steps: 5,
                blocks: None,
            })
            .unwrap();
        }
    }

    #[test]
    fn options_not_taken_and_out_of_range_are_typed_errors() {
        let enac = MethodParams::new(MethodKind::Paper(EstimatorKind::Enac), 0.3)
            .with_step(StepRule::Fixed { alpha: 1.0 });
        let with = |o: MethodOptions| enac.with_options(o).check();
        assert!(with(MethodOptions::NONE).is_ok());
        let e = with(MethodOptions {
            fd_delta: Some(0.1),
            ..MethodOptions::NONE
        })
        .unwrap_err();
        assert!(
            matches!(
                e,
                ParamsError::NotTaken {
                    option: "fd-delta",
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("(only fd)"), "{e}");
        let e = with(MethodOptions {
            fisher_shrinkage: Some(1.5),
            ..MethodOptions::NONE
        })
        .unwrap_err();
        assert!(e.to_string().contains("(0, 1]"), "{e}");
        let reinforce = MethodParams::new(MethodKind::Paper(EstimatorKind::Reinforce), 0.3)
            .with_step(StepRule::NaturalKl { epsilon: 1.0 });
        let e = reinforce.check().unwrap_err();
        assert!(e.to_string().contains("fixed learning rate"), "{e}");
        assert!(e.to_string().contains("enac, enac-tv"), "{e}");
        let e = MethodParams::new(MethodKind::Pibb, -1.0)
            .check()
            .unwrap_err();
        assert!(e.to_string().contains("sigma"), "{e}");
    }

    #[test]
    fn another_step_rule_needs_its_size() {
        let enac = MethodParams::new(MethodKind::Paper(EstimatorKind::Enac), 0.3)
            .with_step(StepRule::Fixed { alpha: 1.0 });
        let e = enac.override_step(Some(StepKind::Kl), None).unwrap_err();
        assert!(e.to_string().contains("needs a step-size"), "{e}");
        let p = enac.override_step(Some(StepKind::Kl), Some(0.5)).unwrap();
        assert_eq!(p.step, Some(StepRule::NaturalKl { epsilon: 0.5 }));
        let p = enac.override_step(None, Some(2.0)).unwrap();
        assert_eq!(p.step, Some(StepRule::Fixed { alpha: 2.0 }));
        let e = MethodParams::new(MethodKind::More, 1.0)
            .override_step(Some(StepKind::Fixed), None)
            .unwrap_err();
        assert!(e.to_string().contains("more does not take it"), "{e}");
    }
}
