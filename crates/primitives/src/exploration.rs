//! Gaussian exploration on the accelerations (Eq. 10) and its exact scores
//! (docs/definition.md §1).
//!
//! White noise: `ε_k ~ N(0, σ²)`, score `ψ_k = B_kᵀ e_k / σ²` with
//! `e_k = u_k − μ_k`.
//!
//! Stationary AR(1) noise (an option): `ε_0 = σ η_0`,
//! `ε_k = ρ ε_{k−1} + σ√(1−ρ²) η_k`. Because `μ_k` does not depend on past noise
//! except through the visited state, the exact score of the joint density is
//! `ψ_0 = B_0ᵀ e_0/σ²` and
//! `ψ_k = (B_k − ρB_{k−1})ᵀ (e_k − ρ e_{k−1}) / ((1−ρ²)σ²)`, which keeps every
//! estimator unbiased.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{PrimitiveError, finite, positive};

/// Exploration noise on the applied acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exploration {
    sigma: f64,
    rho: f64,
}

impl Exploration {
    /// White noise with standard deviation `sigma`.
    pub fn white(sigma: f64) -> Result<Self, PrimitiveError> {
        Self::ar1(sigma, 0.0)
    }

    /// Stationary AR(1) noise with standard deviation `sigma` and correlation
    /// `rho ∈ [0, 1)` between successive steps (`rho = 0` is white noise).
    pub fn ar1(sigma: f64, rho: f64) -> Result<Self, PrimitiveError> {
        positive("sigma", sigma)?;
        finite("rho", rho)?;
        if !(0.0..1.0).contains(&rho) {
            return Err(PrimitiveError::InvalidParameter {
                name: "rho",
                value: rho,
                reason: "must lie in [0, 1)",
            });
        }
        Ok(Self { sigma, rho })
    }

    /// Standard deviation σ of each ε_k.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// Correlation ρ of successive ε_k.
    pub fn rho(&self) -> f64 {
        self.rho
    }

    /// Starts a new noise sequence.
    pub fn start(&self) -> NoiseState {
        NoiseState {
            prev: 0.0,
            first: true,
        }
    }

    /// Draws the next ε_k of the sequence from `rng`.
    #[inline]
    pub fn sample<R: Rng + ?Sized>(&self, state: &mut NoiseState, rng: &mut R) -> f64 {
        let eta: f64 = StandardNormal.sample(rng);
        self.scaled(state, eta)
    }

    /// Turns a given standard normal draw η_k into the next ε_k of the sequence
    /// (used when one draw drives several DOFs).
    #[inline]
    pub fn scaled(&self, state: &mut NoiseState, eta: f64) -> f64 {
        let eps = if state.first || self.rho == 0.0 {
            self.sigma * eta
        } else {
            self.rho * state.prev + self.sigma * (1.0 - self.rho * self.rho).sqrt() * eta
        };
        state.prev = eps;
        state.first = false;
        eps
    }

    /// Writes the exact score ψ_k (docs/definition.md §1) into `out`.
    ///
    /// `e` and `b` are this step's residual `u_k − μ_k` and row `B_k`;
    /// `prev` holds `(e_{k−1}, B_{k−1})` for k > 0 and is `None` at k = 0.
    #[inline]
    pub fn score(&self, e: f64, b: &[f64], prev: Option<(f64, &[f64])>, out: &mut [f64]) {
        let s2 = self.sigma * self.sigma;
        match prev {
            Some((e_prev, b_prev)) if self.rho != 0.0 => {
                let rho = self.rho;
                let c = (e - rho * e_prev) / ((1.0 - rho * rho) * s2);
                for ((o, &bk), &bp) in out.iter_mut().zip(b).zip(b_prev) {
                    *o = (bk - rho * bp) * c;
                }
            }
            _ => {
                let c = e / s2;
                for (o, &bk) in out.iter_mut().zip(b) {
                    *o = bk * c;
                }
            }
        }
    }

    /// Log-density of a residual sequence `e_0..e_n` under this noise model
    /// (used by the tests that check [`Exploration::score`] by finite differences).
    pub fn log_density(&self, e: &[f64]) -> f64 {
        let s2 = self.sigma * self.sigma;
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        let mut lp = 0.0;
        for (k, &ek) in e.iter().enumerate() {
            let (mean, var) = if k == 0 || self.rho == 0.0 {
                (0.0, s2)
            } else {
                (self.rho * e[k - 1], (1.0 - self.rho * self.rho) * s2)
            };
            lp += -0.5 * (ln2pi + var.ln() + (ek - mean) * (ek - mean) / var);
        }
        lp
    }
}

/// Running state of one noise sequence.
#[derive(Debug, Clone, Copy)]
pub struct NoiseState {
    prev: f64,
    first: bool,
}
