//! REPS, relative entropy policy search (Peters, Mülling & Altün 2010,
//! "Relative entropy policy search", AAAI), in its episodic form on the loop
//! with exploration in parameter space (docs/definition.md §6).
//!
//! The search distribution is a Gaussian N(θ, Σ) over the parameters. Each
//! update draws N samples θ̃_i = θ + d_i, d_i ~ N(0, Σ), evaluates them
//! noise-free (returns R_i), and moves to the distribution p that maximises
//! the expected return subject to KL(p ‖ q) ≤ ε, q the sample distribution.
//! On the samples the solution is p_i ∝ exp(R_i / η), with the temperature
//! η > 0 the minimiser of the dual
//!
//! g(η) = η ε + η ln( (1/N) Σ_i exp(R_i / η) ),
//!
//! convex in η, whose derivative g'(η) = ε − KL(p_η ‖ u) (u the uniform
//! weights 1/N) vanishes where the weights' KL divergence from uniform is
//! exactly ε. The new Gaussian is the weighted maximum-likelihood fit to
//! the samples: θ ← Σ_i p_i θ̃_i, Σ ← Σ_i p_i (θ̃_i − θ_new)(θ̃_i − θ_new)ᵀ.

use rand_chacha::ChaCha8Rng;

use super::method::{Batch, InvalidOption, Method, Problem, Request, Update};
use super::search::{Covariance, check_rate, check_sigma0, evaluated};
use crate::EstimatorError;

/// The dual g(η) of REPS (module docs) for the returns `r`, bound `eps` and
/// temperature `eta` > 0, computed with the returns shifted by their
/// maximum (g is then exact and free of overflow).
///
/// # Example
/// ```
/// use motorskill_estimators::learn::reps::{dual, temperature, weights};
/// let r = [1.0, 0.0, -2.0, 0.5];
/// let eta = temperature(&r, 0.5);
/// // η minimises the dual …
/// assert!(dual(&r, 0.5, eta) <= dual(&r, 0.5, 1.1 * eta));
/// assert!(dual(&r, 0.5, eta) <= dual(&r, 0.5, eta / 1.1));
/// // … and the weights are exp(R/η), normalised.
/// let w = weights(&r, eta);
/// assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
/// ```
#[must_use]
pub fn dual(r: &[f64], eps: f64, eta: f64) -> f64 {
    let max = r.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let n = r.len() as f64;
    let mean = r.iter().map(|x| ((x - max) / eta).exp()).sum::<f64>() / n;
    eta * eps + max + eta * mean.ln()
}

/// The weights p_i ∝ exp(R_i / η) of temperature `eta`, normalised to sum 1.
#[must_use]
pub fn weights(r: &[f64], eta: f64) -> Vec<f64> {
    let max = r.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let raw: Vec<f64> = r.iter().map(|x| ((x - max) / eta).exp()).collect();
    let total: f64 = raw.iter().sum();
    raw.iter().map(|w| w / total).collect()
}

/// KL(p ‖ u) = Σ_i p_i ln(N p_i) of weights `p` from the uniform ones.
#[must_use]
pub fn kl_from_uniform(p: &[f64]) -> f64 {
    let n = p.len() as f64;
    p.iter()
        .filter(|&&w| w > 0.0)
        .map(|w| w * (n * w).ln())
        .sum()
}

/// The temperature η that minimises the dual g(η) for the returns `r` and
/// bound `eps`: the root of g'(η) = ε − KL(p_η ‖ u), found by bisection in
/// ln η over 24 decades around the spread of the returns (KL falls from
/// ln(N / #best) as η → 0 to 0 as η → ∞). Equal returns have no spread
/// and give η = ∞ (uniform weights); a bound the weights cannot reach
/// (ε ≥ ln N) gives the smallest η of the range (all weight on the best).
#[must_use]
pub fn temperature(r: &[f64], eps: f64) -> f64 {
    let max = r.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = r.iter().copied().fold(f64::INFINITY, f64::min);
    let spread = max - min;
    if !(spread > 0.0 && spread.is_finite()) {
        return f64::INFINITY;
    }
    let kl = |ln_eta: f64| kl_from_uniform(&weights(r, ln_eta.exp()));
    let (mut lo, mut hi) = (
        spread.ln() - 12.0 * std::f64::consts::LN_10,
        spread.ln() + 12.0 * std::f64::consts::LN_10,
    );
    if kl(lo) <= eps {
        return lo.exp();
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if kl(mid) > eps {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0.5 * (lo + hi)).exp()
}

/// REPS: a Gaussian search distribution N(θ, Σ) moved, each update, to the
/// weighted maximum-likelihood fit of its samples under the KL-bounded
/// weights p_i ∝ exp(R_i/η) (module docs; docs/definition.md §6).
///
/// Each update draws N parameter vectors θ̃ = θ + d, d ~ N(0, Σ)
/// ([`population`](Self::population), default 15; Σ0 = σ0² I), evaluates
/// them noise-free, solves the dual for η with the bound
/// [`epsilon`](Self::epsilon) (default 0.5), and sets
///
/// - θ ← Σ_i p_i θ̃_i,
/// - Σ ← (1 − c) Σ + c Σ_i p_i (θ̃_i − θ_new)(θ̃_i − θ_new)ᵀ, the weighted
///   maximum-likelihood covariance (full, around the new mean) at the rate
///   c = [`covariance_rate`](Self::covariance_rate) (default 1: the plain
///   fit),
///
/// with the eigenvalues of Σ clamped into [(10⁻⁶ σ0)², (10⁴ σ0)²] so that
/// a fit of fewer effective samples than parameters cannot collapse Σ to a
/// point.
///
/// # Example
/// ```
/// use motorskill_estimators::learn::reps::Reps;
/// use motorskill_estimators::learn::Method;
/// let reps = Reps::new(1.0).population(20).epsilon(1.0);
/// assert_eq!(reps.name(), "reps");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Reps {
    sigma0: f64,
    population: usize,
    epsilon: f64,
    c: f64,
    cov: Option<Covariance>,
    last_eta: f64,
}

impl Reps {
    /// REPS with Σ0 = σ0² I and the defaults.
    #[must_use]
    pub fn new(sigma0: f64) -> Self {
        Self {
            sigma0,
            population: 15,
            epsilon: 0.5,
            c: 1.0,
            cov: None,
            last_eta: f64::NAN,
        }
    }

    /// Samples per update N.
    #[must_use]
    pub fn population(mut self, n: usize) -> Self {
        self.population = n;
        self
    }

    /// The bound ε on KL(p ‖ q) of each update.
    #[must_use]
    pub fn epsilon(mut self, eps: f64) -> Self {
        self.epsilon = eps;
        self
    }

    /// Covariance rate c in (0, 1]: Σ ← (1 − c)Σ + c Σ_ML.
    #[must_use]
    pub fn covariance_rate(mut self, c: f64) -> Self {
        self.c = c;
        self
    }

    /// The temperature η of the last update (NaN before the first).
    #[must_use]
    pub fn last_temperature(&self) -> f64 {
        self.last_eta
    }

    /// Current standard deviations √Σ_ii (empty before the first request).
    #[must_use]
    pub fn sigma(&self) -> Vec<f64> {
        self.cov
            .as_ref()
            .map(Covariance::std_devs)
            .unwrap_or_default()
    }
}

impl Method for Reps {
    fn name(&self) -> String {
        "reps".into()
    }

    fn check(&self, _problem: &Problem<'_>) -> Result<(), InvalidOption> {
        check_sigma0("sigma0", self.sigma0)?;
        if self.population < 2 {
            return Err(InvalidOption {
                name: "population",
                reason: format!("must be at least 2, got {}", self.population),
            });
        }
        check_rate("epsilon", self.epsilon, false)?;
        if !(self.c > 0.0 && self.c <= 1.0) {
            return Err(InvalidOption {
                name: "covariance-rate",
                reason: format!("must lie in (0, 1], got {}", self.c),
            });
        }
        Ok(())
    }

    fn request(&mut self, theta: &[f64], rng: &mut ChaCha8Rng) -> Result<Request, EstimatorError> {
        Ok(Covariance::request(
            &mut self.cov,
            theta.len(),
            self.sigma0,
            self.population,
            rng,
        ))
    }

    fn update(&mut self, theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError> {
        let (offsets, returns) = evaluated(batch)?;
        let k = theta.len();
        let eta = temperature(returns, self.epsilon);
        self.last_eta = eta;
        let p = if eta.is_finite() {
            weights(returns, eta)
        } else {
            vec![1.0 / returns.len() as f64; returns.len()]
        };
        let mut delta = vec![0.0; k];
        for (d, w) in offsets.chunks(k).zip(&p) {
            for (di, x) in delta.iter_mut().zip(d) {
                *di += w * x;
            }
        }
        // The maximum-likelihood covariance is around the new mean.
        let devs: Vec<f64> = offsets
            .chunks(k)
            .flat_map(|d| d.iter().zip(&delta).map(|(x, m)| x - m))
            .collect();
        let s0 = self.sigma0;
        let cov = self.cov.get_or_insert_with(|| Covariance::isotropic(k, s0));
        cov.adapt(&devs, &p, self.c, (1e-6 * s0).powi(2), (1e4 * s0).powi(2))?;
        Ok(Update {
            delta,
            gradient_norm: 0.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn the_temperature_meets_the_kl_bound_and_minimises_the_dual() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for (n, eps) in [(15, 0.5), (40, 1.0), (10, 0.1), (100, 2.0)] {
            let r: Vec<f64> = (0..n)
                .map(|_| {
                    3.0 * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng)
                })
                .collect();
            let eta = temperature(&r, eps);
            let kl = kl_from_uniform(&weights(&r, eta));
            assert!(
                (kl - eps).abs() < 1e-9 * eps.max(1.0),
                "n {n} ε {eps}: KL {kl}"
            );
            let g = dual(&r, eps, eta);
            for f in [0.9, 0.99, 1.01, 1.1] {
                assert!(g <= dual(&r, eps, f * eta) + 1e-12, "n {n} ε {eps} ×{f}");
            }
        }
        // Equal returns: uniform weights; an unreachable bound: the best alone.
        assert_eq!(temperature(&[2.0; 5], 0.5), f64::INFINITY);
        let eta = temperature(&[0.0, 1.0, 2.0], 5.0);
        assert!(weights(&[0.0, 1.0, 2.0], eta)[2] > 1.0 - 1e-12);
    }

    fn run(k: usize, updates: usize, seed: u64) -> (Vec<f64>, f64, f64) {
        let f = |x: &[f64]| -> f64 {
            -x.iter()
                .enumerate()
                .map(|(i, a)| (i + 1) as f64 * (a - 1.0).powi(2))
                .sum::<f64>()
        };
        let mut reps = Reps::new(0.5);
        let mut theta = vec![0.0; k];
        let start = f(&theta);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for _ in 0..updates {
            let Request::Evaluate { offsets } = reps.request(&theta, &mut rng).unwrap() else {
                unreachable!()
            };
            let returns: Vec<f64> = offsets
                .chunks(k)
                .map(|d| {
                    let x: Vec<f64> = theta.iter().zip(d).map(|(t, e)| t + e).collect();
                    f(&x)
                })
                .collect();
            let u = reps
                .update(
                    &theta,
                    Batch::Evaluated {
                        offsets: &offsets,
                        returns: &returns,
                    },
                )
                .unwrap();
            for (t, d) in theta.iter_mut().zip(&u.delta) {
                *t += d;
            }
        }
        let end = f(&theta);
        (theta, start, end)
    }

    /// On a noise-free quadratic the return improves. (The plain
    /// maximum-likelihood covariance, c = 1, shrinks Σ within a few updates
    /// and the mean then stalls short of the optimum: from J = −10 it ends
    /// near −3 here, as on the benchmarks, BENCHMARKS.md §1.2.)
    #[test]
    fn improves_on_a_quadratic() {
        let (theta, start, end) = run(4, 80, 1);
        assert!(end > 0.5 * start, "J from {start} to {end} at {theta:?}");
    }

    #[test]
    fn same_seed_same_result() {
        let (a, _, ja) = run(3, 10, 5);
        let (b, _, jb) = run(3, 10, 5);
        assert_eq!(a, b);
        assert_eq!(ja.to_bits(), jb.to_bits());
        let (c, _, _) = run(3, 10, 6);
        assert_ne!(a, c);
    }
}
