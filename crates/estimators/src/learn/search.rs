//! What the methods that explore in parameter space share (PGPE, PI^BB,
//! PoWER, MORE, REPS; docs/definition.md §6): Gaussian samples of the search
//! distribution N(θ, Σ) with a diagonal or full covariance Σ, their exact
//! scores, the σ0 and rate checks of their options, and the evaluated batch
//! they get back from the loop.

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::method::{Batch, InvalidOption, Request};
use crate::EstimatorError;
use crate::linalg::sym_eigen;

/// A standard normal draw from the loop's stream.
pub(crate) fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    <StandardNormal as Distribution<f64>>::sample(&StandardNormal, rng)
}

/// `n` offsets ε_m = σ ⊙ z_m, z_m ~ N(0, I), row-major n × K (K = σ.len()):
/// samples of N(0, diag σ²).
pub(crate) fn diagonal_offsets(sigma: &[f64], n: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut out = Vec::with_capacity(n * sigma.len());
    for _ in 0..n {
        for s in sigma {
            out.push(s * standard_normal(rng));
        }
    }
    out
}

/// The exact scores Σ⁻¹ε_m = ε_m / σ² of offsets ε_m (row-major n × K) under
/// N(θ, diag σ²).
pub(crate) fn diagonal_scores(offsets: &[f64], sigma: &[f64]) -> Vec<f64> {
    let k = sigma.len();
    offsets
        .iter()
        .enumerate()
        .map(|(i, e)| e / (sigma[i % k] * sigma[i % k]))
        .collect()
}

/// Rejects a σ0 that is not finite and positive, under the option `name`.
pub(crate) fn check_sigma0(name: &'static str, sigma0: f64) -> Result<(), InvalidOption> {
    if sigma0.is_finite() && sigma0 > 0.0 {
        Ok(())
    } else {
        Err(InvalidOption {
            name,
            reason: format!("must be finite and > 0, got {sigma0}"),
        })
    }
}

/// Rejects a rate that is not finite and positive (or, with `zero_ok`,
/// non-negative), under the option `name`.
pub(crate) fn check_rate(name: &'static str, v: f64, zero_ok: bool) -> Result<(), InvalidOption> {
    if v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0)) {
        Ok(())
    } else {
        Err(InvalidOption {
            name,
            reason: format!(
                "must be finite and {}, got {v}",
                if zero_ok { ">= 0" } else { "> 0" }
            ),
        })
    }
}

/// The offsets and returns of an evaluated batch.
pub(crate) fn evaluated<'a>(batch: Batch<'a>) -> Result<(&'a [f64], &'a [f64]), EstimatorError> {
    match batch {
        Batch::Evaluated { offsets, returns } => Ok((offsets, returns)),
        Batch::Explored(_) => Err(EstimatorError::WrongBatch {
            expected: "evaluated",
        }),
    }
}

/// Mean and (population) standard deviation of `x`.
pub(crate) fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len().max(1) as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// A full covariance Σ = V Λ Vᵀ kept with its factor V Λ^½ for sampling.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Covariance {
    pub(crate) k: usize,
    /// Σ, column-major K × K.
    cov: Vec<f64>,
    /// V Λ^½, column-major: θ̃ = θ + (V Λ^½) z.
    factor: Vec<f64>,
}

impl Covariance {
    /// σ0² I.
    pub(crate) fn isotropic(k: usize, sigma0: f64) -> Self {
        let mut cov = vec![0.0; k * k];
        let mut factor = vec![0.0; k * k];
        for i in 0..k {
            cov[i + i * k] = sigma0 * sigma0;
            factor[i + i * k] = sigma0;
        }
        Self { k, cov, factor }
    }

    /// The request of a method that samples N(θ, Σ) from Σ = σ0² I on: `cov`
    /// (re)started isotropic when missing or of another dimension, then
    /// `population` offsets drawn from it.
    pub(crate) fn request(
        cov: &mut Option<Covariance>,
        k: usize,
        sigma0: f64,
        population: usize,
        rng: &mut ChaCha8Rng,
    ) -> Request {
        let cov = match cov {
            Some(c) if c.k == k => c,
            slot => slot.insert(Covariance::isotropic(k, sigma0)),
        };
        Request::Evaluate {
            offsets: cov.offsets(population, rng),
        }
    }

    /// Σ, column-major.
    pub(crate) fn matrix(&self) -> &[f64] {
        &self.cov
    }

    /// Standard deviations √Σ_ii.
    pub(crate) fn std_devs(&self) -> Vec<f64> {
        (0..self.k)
            .map(|i| self.cov[i + i * self.k].sqrt())
            .collect()
    }

    /// `n` offsets (V Λ^½) z_m, z_m ~ N(0, I), row-major n × K.
    pub(crate) fn offsets(&self, n: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let k = self.k;
        let mut out = vec![0.0; n * k];
        let mut z = vec![0.0; k];
        for row in out.chunks_mut(k) {
            for zj in z.iter_mut() {
                *zj = standard_normal(rng);
            }
            for (j, zj) in z.iter().enumerate() {
                for (i, r) in row.iter_mut().enumerate() {
                    *r += self.factor[i + j * k] * zj;
                }
            }
        }
        out
    }

    /// Σ ← (1 − c) Σ + c Σ_w (Σ_w = Σ_m w_m d_m d_mᵀ for rows d_m of
    /// `devs`, weights summing to 1), then every eigenvalue clamped into
    /// [floor, ceil].
    pub(crate) fn adapt(
        &mut self,
        devs: &[f64],
        weights: &[f64],
        c: f64,
        floor: f64,
        ceil: f64,
    ) -> Result<(), EstimatorError> {
        let k = self.k;
        let mut next: Vec<f64> = self.cov.iter().map(|v| (1.0 - c) * v).collect();
        for (d, w) in devs.chunks(k).zip(weights) {
            for j in 0..k {
                for i in 0..k {
                    next[i + j * k] += c * w * d[i] * d[j];
                }
            }
        }
        // Symmetrise against rounding, then clamp the spectrum.
        for j in 0..k {
            for i in j + 1..k {
                let m = 0.5 * (next[i + j * k] + next[j + i * k]);
                next[i + j * k] = m;
                next[j + i * k] = m;
            }
        }
        let (vals, vecs) = sym_eigen(&next, k, true)?;
        let v = vecs.unwrap_or_default();
        let lam: Vec<f64> = vals.iter().map(|l| l.clamp(floor, ceil)).collect();
        let mut cov = vec![0.0; k * k];
        let mut factor = vec![0.0; k * k];
        for (e, l) in lam.iter().enumerate() {
            let col = &v[e * k..(e + 1) * k];
            let s = l.sqrt();
            for j in 0..k {
                factor[j + e * k] = col[j] * s;
                for i in 0..k {
                    cov[i + j * k] += l * col[i] * col[j];
                }
            }
        }
        self.cov = cov;
        self.factor = factor;
        Ok(())
    }
}

/// PI^BB weights (Stulp & Sigaud 2013; docs/definition.md §6): costs c_m = −J_m,
/// P_m ∝ exp(−h (c_m − min c)/(max c − min c)), normalised to sum 1 (equal
/// weights if all costs are equal).
pub(crate) fn eliteness_weights(returns: &[f64], h: f64) -> Vec<f64> {
    let max = returns.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = returns.iter().copied().fold(f64::INFINITY, f64::min);
    let range = max - min;
    let raw: Vec<f64> = returns
        .iter()
        .map(|r| {
            if range > 0.0 {
                // c − min c = max J − J.
                (-h * (max - r) / range).exp()
            } else {
                1.0
            }
        })
        .collect();
    let total: f64 = raw.iter().sum();
    raw.iter().map(|w| w / total).collect()
}
