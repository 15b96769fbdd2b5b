//! Learning methods by name with their options, as Python passes them
//! (`ms.Optimizer("cmaes", x0, sigma0=0.5, active=False)`,
//! `ms.learn(task, method="enac", sigma=0.3, epsilon=0.1)`).
//!
//! Everything that builds a method from a name lives in [`build_method`], so
//! that it can be switched to the estimators crate's method catalog in one
//! place.

use motorskill_estimators::learn::cmaes::Cmaes;
use motorskill_estimators::learn::more::More;
use motorskill_estimators::learn::pgpe::Pgpe;
use motorskill_estimators::learn::pibb::Pibb;
use motorskill_estimators::learn::power::Power;
use motorskill_estimators::learn::{FdMethod, Method, MethodKind, PolicyGradient};
use motorskill_estimators::{Enac, EnacTv, EstimatorKind, Gpomdp, Reinforce, StepRule};
use motorskill_primitives::exploration::Exploration;

/// The value of one method option.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OptionValue {
    /// A number (an integer option accepts a whole number).
    Number(f64),
    /// A switch.
    Bool(bool),
}

/// An error building a method: the one-line message the CLI gives.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct MethodError(pub String);

/// The options of one method, consumed by name as the method is built; any
/// option left over is an error naming it.
#[derive(Debug, Clone, Default)]
pub struct Options {
    entries: Vec<(String, OptionValue)>,
}

impl Options {
    /// Options from (name, value) pairs.
    #[must_use]
    pub fn new(entries: Vec<(String, OptionValue)>) -> Self {
        Self { entries }
    }

    fn take(&mut self, name: &str) -> Option<OptionValue> {
        let i = self.entries.iter().position(|(n, _)| n == name)?;
        Some(self.entries.remove(i).1)
    }

    fn number(&mut self, name: &str) -> Result<Option<f64>, MethodError> {
        match self.take(name) {
            None => Ok(None),
            Some(OptionValue::Number(x)) if x.is_finite() => Ok(Some(x)),
            Some(v) => Err(MethodError(format!(
                "invalid option {name}: expected a finite number, found {v:?}"
            ))),
        }
    }

    fn count(&mut self, name: &str) -> Result<Option<usize>, MethodError> {
        match self.take(name) {
            None => Ok(None),
            Some(OptionValue::Number(x)) if x.fract() == 0.0 && (1.0..=1e9).contains(&x) => {
                Ok(Some(x as usize))
            }
            Some(v) => Err(MethodError(format!(
                "invalid option {name}: expected a whole number >= 1, found {v:?}"
            ))),
        }
    }

    fn switch(&mut self, name: &str) -> Result<Option<bool>, MethodError> {
        match self.take(name) {
            None => Ok(None),
            Some(OptionValue::Bool(b)) => Ok(Some(b)),
            Some(v) => Err(MethodError(format!(
                "invalid option {name}: expected True or False, found {v:?}"
            ))),
        }
    }

    fn finish(self, method: &str, known: &[&str]) -> Result<(), MethodError> {
        match self.entries.first() {
            None => Ok(()),
            Some((name, _)) => Err(MethodError(format!(
                "invalid option {name}: {method} has no such option (its options: {})",
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            ))),
        }
    }
}

/// Parses a method name as `motorskill learn --method` does.
pub fn parse_kind(name: &str) -> Result<MethodKind, MethodError> {
    name.parse::<MethodKind>()
        .map_err(|e| MethodError(e.to_string()))
}

/// Builds method `name` with exploration `sigma` (σ0 of the parameter
/// perturbations for the parameter-space methods, σ on the accelerations
/// for the paper's REINFORCE, G(PO)MDP, eNAC and eNAC-tv, the perturbation
/// size δ for `fd` unless `delta` is given), `batch` rollouts (or
/// population) per update (`None`: the method's default) and the method's
/// own `options`:
///
/// | method | options |
/// | --- | --- |
/// | cmaes | `active` |
/// | pibb | `eliteness`, `covariance_rate`, `floor` |
/// | power | `best`, `beta`, `damping`, `full_covariance` |
/// | pgpe | `alpha`, `sigma_rate`, `natural` |
/// | more | `pool`, `epsilon`, `gamma`, `ridge` |
/// | reinforce, gpomdp, enac, enac-tv | `alpha` (fixed step, Eq. 11) or `epsilon` (KL bound, Eq. 35) |
/// | fd | `alpha`, `delta` |
pub fn build_method(
    name: &str,
    sigma: f64,
    batch: Option<usize>,
    mut options: Options,
) -> Result<Box<dyn Method>, MethodError> {
    let kind = parse_kind(name)?;
    if !(sigma.is_finite() && sigma > 0.0) {
        return Err(MethodError(format!(
            "invalid option sigma: {sigma} (must be finite and > 0)"
        )));
    }
    let o = &mut options;
    let (method, known): (Box<dyn Method>, &[&str]) = match kind {
        MethodKind::Cmaes => {
            let mut m = Cmaes::new(sigma);
            if let Some(n) = batch {
                m = m.population(n);
            }
            if let Some(a) = o.switch("active")? {
                m = m.active(a);
            }
            (Box::new(m), &["active"])
        }
        MethodKind::Pibb => {
            let mut m = Pibb::new(sigma);
            if let Some(n) = batch {
                m = m.population(n);
            }
            if let Some(h) = o.number("eliteness")? {
                m = m.eliteness(h);
            }
            if let Some(c) = o.number("covariance_rate")? {
                m = m.covariance_rate(c);
            }
            if let Some(f) = o.number("floor")? {
                m = m.floor(f);
            }
            (Box::new(m), &["eliteness", "covariance_rate", "floor"])
        }
        MethodKind::Power => {
            let mut m = Power::new(sigma);
            if let Some(n) = batch {
                m = m.rollouts(n);
            }
            if let Some(n) = o.count("best")? {
                m = m.best(n);
            }
            if let Some(b) = o.number("beta")? {
                m = m.beta(b);
            }
            if let Some(d) = o.number("damping")? {
                m = m.damping(d);
            }
            if let Some(f) = o.switch("full_covariance")? {
                m = m.full_covariance(f);
            }
            (Box::new(m), &["best", "beta", "damping", "full_covariance"])
        }
        MethodKind::Pgpe => {
            let mut m = Pgpe::new(sigma);
            if let Some(n) = batch {
                m = m.rollouts(n);
            }
            if let Some(a) = o.number("alpha")? {
                m = m.step(a);
            }
            if let Some(a) = o.number("sigma_rate")? {
                m = m.sigma_rate(a);
            }
            if let Some(n) = o.switch("natural")? {
                m = m.natural(n);
            }
            (Box::new(m), &["alpha", "sigma_rate", "natural"])
        }
        MethodKind::More => {
            let mut m = More::new(sigma);
            if let Some(n) = batch {
                m = m.population(n);
            }
            if let Some(n) = o.count("pool")? {
                m = m.pool(n);
            }
            if let Some(e) = o.number("epsilon")? {
                m = m.epsilon(e);
            }
            if let Some(g) = o.number("gamma")? {
                m = m.gamma(g);
            }
            if let Some(r) = o.number("ridge")? {
                m = m.ridge(r);
            }
            (Box::new(m), &["pool", "epsilon", "gamma", "ridge"])
        }
        MethodKind::Paper(EstimatorKind::Fd) => {
            let alpha = o.number("alpha")?.ok_or_else(|| {
                MethodError("fd needs a step size: alpha=... (Table 2, Eq. 11)".into())
            })?;
            let mut m = FdMethod::new()
                .delta(o.number("delta")?.unwrap_or(sigma))
                .alpha(alpha);
            if let Some(n) = batch {
                m = m.rollouts(n);
            }
            (Box::new(m), &["alpha", "delta"])
        }
        MethodKind::Paper(e) => {
            let step = match (o.number("alpha")?, o.number("epsilon")?) {
                (Some(alpha), None) => StepRule::Fixed { alpha },
                (None, Some(epsilon)) => StepRule::NaturalKl { epsilon },
                (Some(_), Some(_)) => {
                    return Err(MethodError(format!(
                        "invalid option alpha: {name} takes either alpha (fixed step) or epsilon (KL bound), not both"
                    )));
                }
                (None, None) => {
                    return Err(MethodError(format!(
                        "{name} needs a step size: alpha=... (fixed, Eq. 11) or epsilon=... (KL bound, Eq. 35)"
                    )));
                }
            };
            let ex = Exploration::white(sigma).map_err(|e| MethodError(e.to_string()))?;
            let known: &[&str] = &["alpha", "epsilon"];
            let m: Box<dyn Method> = match e {
                EstimatorKind::Reinforce => Box::new(with_batch(
                    PolicyGradient::new(Reinforce::new(), ex).step(step),
                    batch,
                )),
                EstimatorKind::Gpomdp => Box::new(with_batch(
                    PolicyGradient::new(Gpomdp::new(), ex).step(step),
                    batch,
                )),
                EstimatorKind::Enac => Box::new(with_batch(
                    PolicyGradient::new(Enac::new(), ex).step(step),
                    batch,
                )),
                EstimatorKind::EnacTv => Box::new(with_batch(
                    PolicyGradient::new(EnacTv::new(), ex).step(step),
                    batch,
                )),
                EstimatorKind::Fd => unreachable!("fd is matched above"),
            };
            (m, known)
        }
    };
    options.finish(name, known)?;
    Ok(method)
}

fn with_batch<E: motorskill_estimators::GradientEstimator>(
    pg: PolicyGradient<E>,
    batch: Option<usize>,
) -> PolicyGradient<E> {
    match batch {
        Some(n) => pg.rollouts(n),
        None => pg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_options() {
        for name in ["cmaes", "pibb", "power", "pgpe", "more"] {
            let m = build_method(name, 0.5, Some(10), Options::default()).unwrap();
            assert_eq!(m.name(), name);
        }
        let e = build_method("cma-es", 0.5, None, Options::default())
            .err()
            .unwrap();
        assert!(e.0.starts_with("unknown method `cma-es`"), "{e}");
        let o = Options::new(vec![("tolx".into(), OptionValue::Number(1.0))]);
        let e = build_method("cmaes", 0.5, None, o).err().unwrap();
        assert_eq!(
            e.0,
            "invalid option tolx: cmaes has no such option (its options: active)"
        );
        let e = build_method("enac", 0.5, None, Options::default())
            .err()
            .unwrap();
        assert!(e.0.contains("needs a step size"), "{e}");
        let o = Options::new(vec![("epsilon".into(), OptionValue::Number(0.1))]);
        assert_eq!(build_method("enac", 0.5, None, o).unwrap().name(), "enac");
        assert!(build_method("pibb", f64::NAN, None, Options::default()).is_err());
    }
}
