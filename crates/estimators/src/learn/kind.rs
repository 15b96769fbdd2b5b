//! The learning methods by name: the paper's five estimators (Tables 2–6)
//! and the parameter-space methods that followed them (CMA-ES, PI^BB,
//! PoWER, PGPE, MORE), as `learn --method`, `compare --methods` and the tuned
//! table name them.

use std::fmt;
use std::str::FromStr;

use crate::EstimatorKind;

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
}

impl MethodKind {
    /// The paper's five, in its order (the default set of Fig. 4).
    pub const PAPER: [MethodKind; 5] = [
        MethodKind::Paper(EstimatorKind::Fd),
        MethodKind::Paper(EstimatorKind::Reinforce),
        MethodKind::Paper(EstimatorKind::Gpomdp),
        MethodKind::Paper(EstimatorKind::Enac),
        MethodKind::Paper(EstimatorKind::EnacTv),
    ];

    /// The methods that explore in parameter space (no noise on the actions).
    pub const PARAMETER_SPACE: [MethodKind; 5] = [
        MethodKind::Cmaes,
        MethodKind::Pibb,
        MethodKind::Power,
        MethodKind::Pgpe,
        MethodKind::More,
    ];

    /// All ten: the paper's five, then the parameter-space five.
    pub const ALL: [MethodKind; 10] = [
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
    ];

    /// The command-line name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            MethodKind::Paper(e) => e.name(),
            MethodKind::Cmaes => "cmaes",
            MethodKind::Pibb => "pibb",
            MethodKind::Power => "power",
            MethodKind::Pgpe => "pgpe",
            MethodKind::More => "more",
        }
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
        matches!(self, MethodKind::Paper(e) if e != EstimatorKind::Fd)
    }

    /// True for the paper's methods (Section 5.1's comparison, Fig. 4).
    #[must_use]
    pub fn is_paper(self) -> bool {
        matches!(self, MethodKind::Paper(_))
    }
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
#[error(
    "unknown method `{name}` (expected one of fd, reinforce, gpomdp, enac, enac-tv, cmaes, pibb, power, pgpe, more)"
)]
pub struct ParseMethodKindError {
    /// The rejected name.
    pub name: String,
}

impl FromStr for MethodKind {
    type Err = ParseMethodKindError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        MethodKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| ParseMethodKindError {
                name: s.to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for k in MethodKind::ALL {
            assert_eq!(k.name().parse::<MethodKind>().unwrap(), k);
            assert_eq!(k.to_string(), k.name());
        }
        for e in EstimatorKind::ALL {
            assert_eq!(MethodKind::from(e).estimator(), Some(e));
        }
        assert!("cma-es".parse::<MethodKind>().is_err());
        assert!(!MethodKind::Cmaes.explores_actions());
        assert!(!MethodKind::Paper(EstimatorKind::Fd).explores_actions());
        assert!(MethodKind::Paper(EstimatorKind::Enac).explores_actions());
    }
}
