//! PI^BB, black-box policy improvement (Stulp & Sigaud 2012, "Path integral
//! policy improvement with covariance matrix adaptation", ICML; Stulp &
//! Sigaud 2013, "Robot skill learning: from reinforcement learning to
//! evolution strategies", Paladyn), on the loop with exploration in
//! parameter space (docs/definition.md §6).

use rand_chacha::ChaCha8Rng;

use super::method::{Batch, InvalidOption, Method, Problem, Request, Update};
use super::search::{Covariance, check_rate, check_sigma0, eliteness_weights, evaluated};
use crate::EstimatorError;

/// PI^BB: reward-weighted averaging of perturbed parameters with
/// covariance matrix adaptation.
///
/// Each update draws N parameter vectors θ̃_m ~ N(θ, Σ) (full Σ) and
/// evaluates them noise-free; with costs c_m = −J(θ̃_m) the weights are
/// P_m ∝ exp(−h (c_m − min c)/(max c − min c)) (eliteness h = 10), and
///
/// - θ ← Σ_m P_m θ̃_m (reward-weighted averaging),
/// - Σ ← (1 − c) Σ + c Σ_m P_m (θ̃_m − θ)(θ̃_m − θ)ᵀ, the reward-weighted
///   covariance of the perturbations around the *old* mean (as PI²-CMA,
///   Stulp & Sigaud 2012), blended with the old Σ at the
///   covariance learning rate c ([`covariance_rate`](Self::covariance_rate),
///   default 0.1; c = 1 is the papers' plain update, which on the 1-DOF
///   benchmarks collapses Σ within a few updates, far from the optimum);
/// - floor and ceiling: the eigenvalues of Σ are then clamped into
///   [(f σ0)², (10⁴ σ0)²] with f = [`floor`](Self::floor) (default 1e-6),
///   so that Σ cannot collapse to a point or blow up. The decay of the old
///   covariance is the (1 − c) factor.
///
/// Defaults: N = 10 (as Stulp & Sigaud 2013), h = 10, c = 0.1,
/// floor 1e-6 σ0, Σ0 = σ0² I.
///
/// # Example
/// ```
/// use motorskill_estimators::learn::pibb::Pibb;
/// use motorskill_estimators::learn::Method;
/// let pibb = Pibb::new(1.0).population(20).eliteness(10.0);
/// assert_eq!(pibb.name(), "pibb");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Pibb {
    sigma0: f64,
    population: usize,
    h: f64,
    c: f64,
    floor: f64,
    cov: Option<Covariance>,
}

impl Pibb {
    /// PI^BB with Σ0 = σ0² I and the defaults.
    #[must_use]
    pub fn new(sigma0: f64) -> Self {
        Self {
            sigma0,
            population: 10,
            h: 10.0,
            c: 0.1,
            floor: 1e-6,
            cov: None,
        }
    }

    /// Samples per update N.
    #[must_use]
    pub fn population(mut self, n: usize) -> Self {
        self.population = n;
        self
    }

    /// Eliteness h of the exponentiated, range-normalised costs.
    #[must_use]
    pub fn eliteness(mut self, h: f64) -> Self {
        self.h = h;
        self
    }

    /// Covariance learning rate c in (0, 1]: Σ ← (1 − c)Σ + c Σ_weighted.
    #[must_use]
    pub fn covariance_rate(mut self, c: f64) -> Self {
        self.c = c;
        self
    }

    /// Floor f: the eigenvalues of Σ stay ≥ (f σ0)².
    #[must_use]
    pub fn floor(mut self, f: f64) -> Self {
        self.floor = f;
        self
    }

    /// Current standard deviations √Σ_ii (empty before the first request).
    #[must_use]
    pub fn sigma(&self) -> Vec<f64> {
        self.cov
            .as_ref()
            .map(Covariance::std_devs)
            .unwrap_or_default()
    }

    /// Current covariance Σ, column-major (empty before the first request).
    #[must_use]
    pub fn covariance(&self) -> &[f64] {
        self.cov.as_ref().map_or(&[], Covariance::matrix)
    }
}

impl Method for Pibb {
    fn name(&self) -> String {
        "pibb".into()
    }

    fn check(&self, _problem: &Problem<'_>) -> Result<(), InvalidOption> {
        check_sigma0("sigma0", self.sigma0)?;
        if self.population < 2 {
            return Err(InvalidOption {
                name: "population",
                reason: format!("must be at least 2, got {}", self.population),
            });
        }
        check_rate("eliteness", self.h, true)?;
        if !(self.c > 0.0 && self.c <= 1.0) {
            return Err(InvalidOption {
                name: "covariance-rate",
                reason: format!("must lie in (0, 1], got {}", self.c),
            });
        }
        check_rate("floor", self.floor, false)?;
        if self.floor >= 1e4 {
            return Err(InvalidOption {
                name: "floor",
                reason: format!("must be below the ceiling 1e4, got {}", self.floor),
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
        let w = eliteness_weights(returns, self.h);
        let mut delta = vec![0.0; k];
        for (d, wm) in offsets.chunks(k).zip(&w) {
            for (di, x) in delta.iter_mut().zip(d) {
                *di += wm * x;
            }
        }
        let s0 = self.sigma0;
        let cov = self.cov.get_or_insert_with(|| Covariance::isotropic(k, s0));
        cov.adapt(
            offsets,
            &w,
            self.c,
            (self.floor * s0).powi(2),
            (1e4 * s0).powi(2),
        )?;
        Ok(Update {
            delta,
            gradient_norm: 0.0,
        })
    }
}
