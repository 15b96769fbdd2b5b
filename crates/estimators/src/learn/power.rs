//! PoWER, policy learning by weighting exploration with the returns (Kober &
//! Peters 2009, "Policy search for motor primitives in robotics", NIPS 21;
//! its episodic update), on the loop with exploration in parameter
//! space (docs/definition.md §6).

use rand_chacha::ChaCha8Rng;

use super::method::{Batch, InvalidOption, Method, Problem, Request, Update};
use super::search::{
    Covariance, check_rate, check_sigma0, diagonal_offsets, eliteness_weights, evaluated,
};
use crate::EstimatorError;

/// PoWER: a reward-weighted, importance-sampled update over the best
/// rollouts seen so far.
///
/// Each update draws n new parameter vectors θ̃ = θ + ε, ε ~ N(0, Σ)
/// ([`rollouts`](Self::rollouts), default 2), evaluates them noise-free,
/// and keeps the best N (θ̃_j, J_j) pairs of all updates so far
/// ([`best`](Self::best), default 10; the importance sampler of Kober &
/// Peters). Then
///
/// θ ← θ + Σ_j R_j (θ̃_j − θ) / Σ_j R_j
///
/// over the kept pairs, with the returns made positive by the exponential of
/// the range-normalised return, R_j = exp(β (J_j − max J)/(max J − min J))
/// over the kept set (β = [`beta`](Self::beta), default 10; R_j ∈ (0, 1],
/// the best gets 1).
///
/// **Exploration.** σ is adapted by a success rule (Rechenberg's 1/5 rule,
/// as in a (1+1)-ES): a new rollout is a success if its return beats the
/// median of the kept set before the update (always, while the set is not
/// yet full); with p the fraction of successes of the update,
/// σ ← σ · exp((p − 1/5)/(4/5) / d), damping d = [`damping`](Self::damping)
/// (default 1), kept within [10⁻¹², 10⁴]·σ0. Σ = σ² I, or, with
/// [`full_covariance`](Self::full_covariance), σ² times the shape of the
/// importance-sampled covariance Σ_j R_j (θ̃_j − θ)(θ̃_j − θ)ᵀ / Σ_j R_j of
/// the kept set (Kober & Peters 2011, Machine Learning 84, adapt the
/// variances, by such an importance-sampled average), normalised to unit mean eigenvalue and mixed 1 : 1 with I.
/// The plain importance-sampled variance on its own collapses within a few
/// updates (the kept set clusters around θ), hence the success rule.
///
/// # Example
/// ```
/// use motorskill_estimators::learn::power::Power;
/// use motorskill_estimators::learn::Method;
/// let power = Power::new(0.5).rollouts(2).best(10);
/// assert_eq!(power.name(), "power");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Power {
    sigma0: f64,
    rollouts: usize,
    best: usize,
    beta: f64,
    full: bool,
    damping: f64,
    /// Global scale σ.
    scale: f64,
    /// Shape of Σ (unit mean eigenvalue), full covariance only.
    cov: Option<Covariance>,
    k: usize,
    /// Kept pairs: θ̃ (K values) then J, best first.
    kept: Vec<(Vec<f64>, f64)>,
}

impl Power {
    /// PoWER with Σ0 = σ0² I and the defaults.
    #[must_use]
    pub fn new(sigma0: f64) -> Self {
        Self {
            sigma0,
            rollouts: 2,
            best: 10,
            beta: 10.0,
            full: false,
            damping: 1.0,
            scale: 0.0,
            cov: None,
            k: 0,
            kept: Vec::new(),
        }
    }

    /// New rollouts per update n.
    #[must_use]
    pub fn rollouts(mut self, n: usize) -> Self {
        self.rollouts = n;
        self
    }

    /// Best rollouts kept N.
    #[must_use]
    pub fn best(mut self, n: usize) -> Self {
        self.best = n;
        self
    }

    /// β of the return transform exp(β·normalised return).
    #[must_use]
    pub fn beta(mut self, beta: f64) -> Self {
        self.beta = beta;
        self
    }

    /// Damping d of the success rule.
    #[must_use]
    pub fn damping(mut self, d: f64) -> Self {
        self.damping = d;
        self
    }

    /// A full covariance shaped by the kept rollouts instead of σ² I.
    #[must_use]
    pub fn full_covariance(mut self, on: bool) -> Self {
        self.full = on;
        self
    }

    /// Current standard deviations √Σ_ii (empty before the first request).
    #[must_use]
    pub fn sigma(&self) -> Vec<f64> {
        match &self.cov {
            Some(c) => c.std_devs().iter().map(|s| s * self.scale).collect(),
            None if self.scale > 0.0 => vec![self.scale; self.k],
            None => Vec::new(),
        }
    }

    fn init(&mut self, k: usize) {
        if self.k != k || self.scale == 0.0 {
            self.k = k;
            self.scale = self.sigma0;
            self.cov = self.full.then(|| Covariance::isotropic(k, 1.0));
            self.kept.clear();
        }
    }
}

impl Method for Power {
    fn name(&self) -> String {
        "power".into()
    }

    fn check(&self, _problem: &Problem<'_>) -> Result<(), InvalidOption> {
        check_sigma0("sigma0", self.sigma0)?;
        if self.rollouts < 1 {
            return Err(InvalidOption {
                name: "batch (rollouts per update)",
                reason: "must be at least 1".into(),
            });
        }
        if self.best < 1 {
            return Err(InvalidOption {
                name: "best",
                reason: "must keep at least 1 rollout".into(),
            });
        }
        check_rate("beta", self.beta, true)?;
        check_rate("damping", self.damping, false)
    }

    fn request(&mut self, theta: &[f64], rng: &mut ChaCha8Rng) -> Result<Request, EstimatorError> {
        self.init(theta.len());
        let mut offsets = match &self.cov {
            Some(c) => c.offsets(self.rollouts, rng),
            None => diagonal_offsets(&vec![1.0; theta.len()], self.rollouts, rng),
        };
        for o in &mut offsets {
            *o *= self.scale;
        }
        Ok(Request::Evaluate { offsets })
    }

    fn update(&mut self, theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError> {
        let (offsets, returns) = evaluated(batch)?;
        let k = theta.len();
        self.init(k);
        let median = (self.kept.len() == self.best).then(|| self.kept[self.best / 2].1);
        let successes = returns
            .iter()
            .filter(|r| median.is_none_or(|m| **r > m))
            .count();
        for (d, r) in offsets.chunks(k).zip(returns) {
            let th: Vec<f64> = theta.iter().zip(d).map(|(t, e)| t + e).collect();
            self.kept.push((th, *r));
        }
        // Best first; stable, so ties keep their order of arrival.
        self.kept.sort_by(|a, b| b.1.total_cmp(&a.1));
        self.kept.truncate(self.best);
        let js: Vec<f64> = self.kept.iter().map(|(_, j)| *j).collect();
        let w = eliteness_weights(&js, self.beta);
        let devs: Vec<f64> = self
            .kept
            .iter()
            .flat_map(|(th, _)| th.iter().zip(theta).map(|(a, t)| a - t))
            .collect();
        let mut delta = vec![0.0; k];
        for (d, wj) in devs.chunks(k).zip(&w) {
            for (di, x) in delta.iter_mut().zip(d) {
                *di += wj * x;
            }
        }
        let p = successes as f64 / returns.len() as f64;
        self.scale = (self.scale * ((p - 0.2) / 0.8 / self.damping).exp())
            .clamp(1e-12 * self.sigma0, 1e4 * self.sigma0);
        if let Some(c) = &mut self.cov {
            // Shape: importance-sampled covariance, unit mean eigenvalue,
            // mixed 1 : 1 with I.
            let trace: f64 = devs
                .chunks(k)
                .zip(&w)
                .map(|(d, wj)| wj * d.iter().map(|x| x * x).sum::<f64>())
                .sum::<f64>()
                / k as f64;
            if trace > 0.0 {
                let unit: Vec<f64> = devs.iter().map(|x| x / trace.sqrt()).collect();
                *c = Covariance::isotropic(k, 1.0);
                c.adapt(&unit, &w, 0.5, 1e-6, 1e6)?;
            }
        }
        Ok(Update {
            delta,
            gradient_norm: 0.0,
        })
    }
}
