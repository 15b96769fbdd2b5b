//! Learning methods by name with their options, as Python passes them
//! (`ms.Optimizer("pgpe", x0, sigma0=0.5, alpha=0.2)`,
//! `ms.learn(task, method="enac", sigma=0.3, epsilon=0.1)`).
//!
//! What a method takes is the estimators crate's method catalog
//! ([`CATALOG`]): [`build_method`] maps the
//! keyword arguments onto one [`MethodParams`] and lets the catalog check and
//! build it, so Python, `motorskill learn`, `compare` and `tball` take the
//! same options with the same rules.

use motorskill_estimators::StepRule;
use motorskill_estimators::learn::{
    CATALOG, Method, MethodKind, MethodOptions, MethodParams, Opt, Space, StepKind,
};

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

/// The methods `Optimizer` drives by ask/tell: those whose rollouts are
/// noise-free evaluations of sampled parameter vectors (the catalog's
/// parameter-space methods after the paper's, i.e. not fd's ±δ design).
#[must_use]
pub fn ask_tell_kinds() -> Vec<MethodKind> {
    CATALOG
        .iter()
        .filter(|i| i.space == Space::Parameters && !i.paper)
        .map(|i| i.kind)
        .collect()
}

/// The Python names of the options `kind` takes, in the catalog's order:
/// `alpha` (a fixed step, Eq. 11) and `epsilon` (a KL-bounded step, Eq. 35)
/// where its step rules allow them, then those of its catalog options that
/// are plain values (`rho`, `delta`, `ridge`, `tv_segments`).
#[must_use]
pub fn option_names(kind: MethodKind) -> Vec<&'static str> {
    let info = kind.info();
    let mut names = Vec::new();
    if info.steps.contains(&StepKind::Fixed) {
        names.push("alpha");
    }
    if info.steps.contains(&StepKind::Kl) {
        names.push("epsilon");
    }
    for opt in info.options {
        if let Some(name) = python_name(*opt) {
            names.push(name);
        }
    }
    names
}

/// The keyword of a catalog option in Python (`None`: not offered there,
/// e.g. eNAC's reuse of batches, whose value is a structure).
fn python_name(opt: Opt) -> Option<&'static str> {
    match opt {
        Opt::ActionNoise => Some("rho"),
        Opt::FdDelta => Some("delta"),
        Opt::Ridge => Some("ridge"),
        Opt::TvSegments => Some("tv_segments"),
        _ => None,
    }
}

/// Builds method `name` with exploration `sigma` (σ0 of the parameter
/// perturbations for the parameter-space methods, σ on the accelerations
/// for the paper's REINFORCE, G(PO)MDP, eNAC and eNAC-tv, the perturbation
/// size δ for `fd` unless `delta` is given), `batch` rollouts (or
/// population) per update (`None`: the method's default) and the options
/// the catalog lists for it ([`option_names`]): `alpha` or `epsilon` for
/// the step rule, `rho`, `delta`, `ridge`, `tv_segments`. The catalog
/// checks the whole set ([`MethodParams::check`]) as it does for the
/// command line.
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
    let known = option_names(kind);
    let o = &mut options;
    let mut params = MethodParams::new(kind, sigma);
    if let Some(n) = batch {
        params = params.with_batch(n);
    }
    let alpha = if known.contains(&"alpha") {
        o.number("alpha")?
    } else {
        None
    };
    let epsilon = if known.contains(&"epsilon") {
        o.number("epsilon")?
    } else {
        None
    };
    match (alpha, epsilon) {
        (Some(_), Some(_)) => {
            return Err(MethodError(format!(
                "invalid option alpha: {name} takes either alpha (fixed step) or epsilon (KL bound), not both"
            )));
        }
        (Some(alpha), None) => params = params.with_step(StepRule::Fixed { alpha }),
        (None, Some(epsilon)) => params = params.with_step(StepRule::NaturalKl { epsilon }),
        (None, None) if kind.info().needs_step => {
            return Err(MethodError(format!(
                "{name} needs a step size: {}",
                if known.contains(&"epsilon") {
                    "alpha=... (fixed, Eq. 11) or epsilon=... (KL bound, Eq. 35)"
                } else {
                    "alpha=... (Eq. 11)"
                }
            )));
        }
        (None, None) => {}
    }
    let mut extra = MethodOptions::NONE;
    for key in &known {
        match *key {
            "rho" => extra.rho = o.number("rho")?,
            "delta" => extra.fd_delta = o.number("delta")?,
            "ridge" => extra.ridge = o.number("ridge")?,
            "tv_segments" => extra.tv_segments = o.count("tv_segments")?,
            _ => {}
        }
    }
    options.finish(name, &known)?;
    params
        .with_options(extra)
        .build()
        .map_err(|e| MethodError(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_options() {
        for name in ["cmaes", "pibb", "power", "pgpe", "more", "reps"] {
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
            "invalid option tolx: cmaes has no such option (its options: none)"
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
