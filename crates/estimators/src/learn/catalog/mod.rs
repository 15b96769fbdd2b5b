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

use crate::{EstimatorKind, StepRule};

mod params;

pub use params::{MethodOptions, MethodParams, ParamsError};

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
    /// eNAC's reuse of recent batches ([`Reuse`](crate::learn::Reuse)).
    Reuse,
    /// The step shrunk by the estimate's signal-to-noise ratio ([`SnrStep`](crate::learn::SnrStep)).
    SnrStep,
    /// eNAC's Fisher shrinkage ([`FisherShrinkage`](crate::learn::FisherShrinkage)).
    FisherShrinkage,
    /// A batch that grows when the noise dominates ([`BatchGrowth`](crate::learn::BatchGrowth)).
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

/// Read from its command-line name (a compare shard's options).
impl<'de> serde::Deserialize<'de> for MethodKind {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let name = <String as serde::Deserialize>::deserialize(deserializer)?;
        name.parse().map_err(serde::de::Error::custom)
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
