//! MORE, model-based relative entropy stochastic search (Abdolmaleki,
//! Lioutikov, Peters, Lau, Reis & Neumann 2015, "Model-based relative
//! entropy stochastic search", NIPS 28), on the loop with exploration in
//! parameter space (docs/definition.md §6).
//!
//! Written here: no maintained Rust crate implements it. The dual of the
//! paper's Eq. (3)–(5) is solved in the eigenbasis of the whitened
//! quadratic model, where the KL divergence and the entropy of the new
//! distribution are sums over eigenvalues, so each evaluation of the dual's
//! conditions costs O(K) instead of a K × K factorisation.

use std::collections::VecDeque;

use rand_chacha::ChaCha8Rng;

use super::method::{Batch, InvalidOption, Method, Problem, Request, Update};
use super::search::{check_rate, check_sigma0, evaluated, standard_normal};
use crate::EstimatorError;
use crate::linalg::{Cholesky, sym_eigen};

/// The quadratic model of the return that MORE fits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// A full quadratic: 1 + K + K(K + 1)/2 coefficients.
    Full,
    /// A separable quadratic (no cross terms): 1 + 2K coefficients, for many
    /// parameters (the 70 of T-ball).
    Diagonal,
    /// Full up to K = 20 parameters, diagonal above (the default).
    Auto,
}

/// The whitened model's R (K × K, column-major, symmetric) and r.
type QuadModel = (Vec<f64>, Vec<f64>);

/// MORE: a Gaussian search distribution N(θ, Σ) moved, each update, to the
/// distribution that maximises the expected value of a quadratic model of
/// the return, fitted to the recent samples, subject to a bound ε on the KL
/// divergence from the current distribution and a bound on the loss of
/// entropy.
///
/// Each update draws N parameter vectors θ̃ = θ + L z, z ~ N(0, I)
/// ([`population`](Self::population), default 15; Σ = L Lᵀ, Σ0 = σ0² I),
/// evaluates them noise-free and adds them to a pool of the latest samples
/// ([`pool`](Self::pool), default max(150, 1.5 × the model's coefficients)).
/// Then:
///
/// 1. **Model.** The pool's returns (standardised) are regressed, by ridge
///    regression ([`ridge`](Self::ridge), default 1e-6 of the normal
///    matrix's mean diagonal), on the quadratic features of the whitened
///    samples z = L⁻¹(θ̃ − θ): R(z) ≈ zᵀ R z + rᵀ z + r₀ ([`Model`]). The
///    model's positive curvature is dropped (each eigenvalue of R clamped to
///    ≤ 0), so the new distribution is a Gaussian.
/// 2. **Update** (Abdolmaleki et al., Eq. 3–5): the new distribution is
///    π ∝ π_old^{η/(η+ω)} exp(R/(η+ω)), in whitened coordinates with
///    precision (ηI − 2R)/(η + ω) and mean (ηI − 2R)⁻¹ r, where η and ω are
///    the multipliers of KL(π ‖ π_old) ≤ ε ([`epsilon`](Self::epsilon),
///    default 0.9) and H(π) ≥ β, β = γ (H(π_old) − H₀) + H₀
///    ([`gamma`](Self::gamma), default 0.99; H₀ = −75), the settings of the
///    authors' benchmarks. The dual is solved through its optimality
///    conditions: η such that the KL bound holds with equality (bisection in
///    log η), with ω = 0 if the entropy bound then holds, else ω such that
///    it holds with equality.
///
/// Defaults: N = 15, ε = 0.9, γ = 0.99, H₀ = −75, pool 150 (K ≤ 8;
/// more for larger K), full model up to K = 20.
///
/// # Example
/// ```
/// use motorskill_estimators::learn::more::More;
/// use motorskill_estimators::learn::Method;
/// let more = More::new(1.0).population(20).epsilon(0.5);
/// assert_eq!(more.name(), "more");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct More {
    sigma0: f64,
    population: usize,
    pool: Option<usize>,
    epsilon: f64,
    gamma: f64,
    min_entropy: f64,
    ridge: f64,
    model: Model,
    /// Cholesky factor L of Σ, lower triangle, column-major (empty before
    /// the first request).
    chol: Vec<f64>,
    /// The latest samples θ̃ and their returns, newest last.
    samples: VecDeque<(Vec<f64>, f64)>,
}

impl More {
    /// MORE with Σ0 = σ0² I and the defaults.
    #[must_use]
    pub fn new(sigma0: f64) -> Self {
        Self {
            sigma0,
            population: 15,
            pool: None,
            epsilon: 0.9,
            gamma: 0.99,
            min_entropy: -75.0,
            ridge: 1e-6,
            model: Model::Auto,
            chol: Vec::new(),
            samples: VecDeque::new(),
        }
    }

    /// Samples per update N.
    #[must_use]
    pub fn population(mut self, n: usize) -> Self {
        self.population = n;
        self
    }

    /// Samples kept for the model (default: max(150, 1.5 × its
    /// coefficients)).
    #[must_use]
    pub fn pool(mut self, n: usize) -> Self {
        self.pool = Some(n);
        self
    }

    /// KL bound ε per update.
    #[must_use]
    pub fn epsilon(mut self, eps: f64) -> Self {
        self.epsilon = eps;
        self
    }

    /// Entropy factor γ ∈ (0, 1]: H(π) ≥ γ (H(π_old) − H₀) + H₀.
    #[must_use]
    pub fn gamma(mut self, gamma: f64) -> Self {
        self.gamma = gamma;
        self
    }

    /// Relative ridge of the model's regression.
    #[must_use]
    pub fn ridge(mut self, ridge: f64) -> Self {
        self.ridge = ridge;
        self
    }

    /// The quadratic model.
    #[must_use]
    pub fn model(mut self, model: Model) -> Self {
        self.model = model;
        self
    }

    /// Current standard deviations √Σ_ii (empty before the first request).
    #[must_use]
    pub fn sigma(&self) -> Vec<f64> {
        let k = self.k();
        (0..k)
            .map(|i| {
                (0..=i)
                    .map(|j| self.chol[i + j * k].powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .collect()
    }

    fn k(&self) -> usize {
        (self.chol.len() as f64).sqrt().round() as usize
    }

    fn full_model(&self, k: usize) -> bool {
        match self.model {
            Model::Full => true,
            Model::Diagonal => false,
            Model::Auto => k <= 20,
        }
    }

    fn features(&self, k: usize) -> usize {
        if self.full_model(k) {
            1 + k + k * (k + 1) / 2
        } else {
            1 + 2 * k
        }
    }

    fn pool_size(&self, k: usize) -> usize {
        self.pool
            .unwrap_or_else(|| 150.max(self.features(k) * 3 / 2))
            .max(self.population)
    }

    fn reset(&mut self, k: usize) {
        self.chol = vec![0.0; k * k];
        for i in 0..k {
            self.chol[i + i * k] = self.sigma0;
        }
        self.samples.clear();
    }

    /// z = L⁻¹ x (forward substitution).
    fn whiten(&self, x: &[f64]) -> Vec<f64> {
        let k = x.len();
        let mut z = x.to_vec();
        for i in 0..k {
            let s: f64 = z[i] - (0..i).map(|j| self.chol[i + j * k] * z[j]).sum::<f64>();
            z[i] = s / self.chol[i + i * k];
        }
        z
    }

    /// The model R (K × K, column-major, symmetric) and r in whitened
    /// coordinates, or `None` if the returns do not vary.
    fn fit(&self, theta: &[f64]) -> Result<Option<QuadModel>, EstimatorError> {
        let k = theta.len();
        let full = self.full_model(k);
        let nf = self.features(k);
        let n = self.samples.len();
        let mean = self.samples.iter().map(|s| s.1).sum::<f64>() / n as f64;
        let var = self
            .samples
            .iter()
            .map(|s| (s.1 - mean).powi(2))
            .sum::<f64>()
            / n as f64;
        let std = var.sqrt();
        if !(std > 0.0 && std.is_finite()) {
            return Ok(None);
        }
        // Normal equations ΦᵀΦ w = Φᵀ y, accumulated sample by sample.
        let mut ata = vec![0.0; nf * nf];
        let mut aty = vec![0.0; nf];
        let mut phi = vec![0.0; nf];
        let mut dx = vec![0.0; k];
        for (x, y) in &self.samples {
            for ((d, xi), ti) in dx.iter_mut().zip(x).zip(theta) {
                *d = xi - ti;
            }
            let z = self.whiten(&dx);
            phi[0] = 1.0;
            phi[1..=k].copy_from_slice(&z);
            let mut c = k + 1;
            if full {
                for i in 0..k {
                    for j in i..k {
                        phi[c] = z[i] * z[j];
                        c += 1;
                    }
                }
            } else {
                for zi in &z {
                    phi[c] = zi * zi;
                    c += 1;
                }
            }
            let yn = (y - mean) / std;
            for a in 0..nf {
                aty[a] += phi[a] * yn;
                for b in 0..=a {
                    ata[a + b * nf] += phi[a] * phi[b];
                }
            }
        }
        let trace = (0..nf).map(|a| ata[a + a * nf]).sum::<f64>() / nf as f64;
        let lambda = self.ridge * trace.max(f64::MIN_POSITIVE);
        for a in 1..nf {
            ata[a + a * nf] += lambda;
        }
        ata[0] += lambda * 1e-6;
        let chol = Cholesky::new(&ata, nf).ok_or(EstimatorError::NoConvergence {
            what: "MORE's model regression",
        })?;
        let mut w = aty;
        chol.solve_in_place(&mut w);
        let r = w[1..=k].to_vec();
        let mut big_r = vec![0.0; k * k];
        let mut c = k + 1;
        if full {
            for i in 0..k {
                for j in i..k {
                    if i == j {
                        big_r[i + i * k] = w[c];
                    } else {
                        big_r[i + j * k] = 0.5 * w[c];
                        big_r[j + i * k] = 0.5 * w[c];
                    }
                    c += 1;
                }
            }
        } else {
            for i in 0..k {
                big_r[i + i * k] = w[c];
                c += 1;
            }
        }
        Ok(Some((big_r, r)))
    }
}

/// KL(new ‖ N(0, I)) and ½ Σ ln s_i (the entropy change) of the whitened
/// update with multipliers η, ω, eigenvalues λ ≤ 0 of R and r̂ = Vᵀ r.
fn kl_and_entropy(eta: f64, omega: f64, lam: &[f64], rhat: &[f64]) -> (f64, f64) {
    let mut kl = 0.0;
    let mut dh = 0.0;
    for (l, r) in lam.iter().zip(rhat) {
        let d = eta - 2.0 * l;
        let m = r / d;
        let s = (eta + omega) / d;
        kl += s + m * m - 1.0 - s.ln();
        dh += s.ln();
    }
    (0.5 * kl, 0.5 * dh)
}

/// η with KL(η, ω) = ε: bisection in log η over [1e-12, 1e12] (KL falls
/// as η grows).
fn solve_eta(omega: f64, eps: f64, lam: &[f64], rhat: &[f64]) -> f64 {
    let (mut lo, mut hi) = (
        -12.0 * std::f64::consts::LN_10,
        12.0 * std::f64::consts::LN_10,
    );
    if kl_and_entropy(hi.exp(), omega, lam, rhat).0 > eps {
        return hi.exp();
    }
    if kl_and_entropy(lo.exp(), omega, lam, rhat).0 < eps {
        return lo.exp();
    }
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if kl_and_entropy(mid.exp(), omega, lam, rhat).0 > eps {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi.exp()
}

impl Method for More {
    fn name(&self) -> String {
        "more".into()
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
        if !(self.gamma > 0.0 && self.gamma <= 1.0) {
            return Err(InvalidOption {
                name: "gamma",
                reason: format!("must lie in (0, 1], got {}", self.gamma),
            });
        }
        check_rate("ridge", self.ridge, true)
    }

    fn request(&mut self, theta: &[f64], rng: &mut ChaCha8Rng) -> Result<Request, EstimatorError> {
        let k = theta.len();
        if self.k() != k || self.chol.is_empty() {
            self.reset(k);
        }
        let mut offsets = vec![0.0; self.population * k];
        let mut z = vec![0.0; k];
        for row in offsets.chunks_mut(k) {
            for zj in z.iter_mut() {
                *zj = standard_normal(rng);
            }
            for (i, r) in row.iter_mut().enumerate() {
                *r = (0..=i).map(|j| self.chol[i + j * k] * z[j]).sum();
            }
        }
        Ok(Request::Evaluate { offsets })
    }

    fn update(&mut self, theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError> {
        let (offsets, returns) = evaluated(batch)?;
        let k = theta.len();
        if self.k() != k || self.chol.is_empty() {
            self.reset(k);
        }
        for (d, j) in offsets.chunks(k).zip(returns) {
            let x: Vec<f64> = theta.iter().zip(d).map(|(t, di)| t + di).collect();
            self.samples.push_back((x, *j));
        }
        let cap = self.pool_size(k);
        while self.samples.len() > cap {
            self.samples.pop_front();
        }
        let zero = Update {
            delta: vec![0.0; k],
            gradient_norm: 0.0,
        };
        let Some((big_r, r)) = self.fit(theta)? else {
            return Ok(zero);
        };
        let (vals, vecs) = sym_eigen(&big_r, k, true)?;
        let v = vecs.unwrap_or_default();
        let lam: Vec<f64> = vals.iter().map(|l| l.min(0.0)).collect();
        let rhat: Vec<f64> = (0..k)
            .map(|e| (0..k).map(|i| v[i + e * k] * r[i]).sum())
            .collect();
        // Entropy bound: H(π) − H(π_old) ≥ (γ − 1)(H(π_old) − H₀).
        let log_det_l: f64 = (0..k).map(|i| self.chol[i + i * k].ln()).sum();
        let h_old =
            0.5 * k as f64 * (2.0 * std::f64::consts::PI * std::f64::consts::E).ln() + log_det_l;
        let min_dh = (self.gamma - 1.0) * (h_old - self.min_entropy);
        let eps = self.epsilon;
        let mut omega = 0.0;
        let mut eta = solve_eta(omega, eps, &lam, &rhat);
        if kl_and_entropy(eta, omega, &lam, &rhat).1 < min_dh {
            // Smallest ω > 0 with the entropy bound met (entropy grows with ω).
            let mut hi = 1e-8_f64.max(eta);
            while hi < 1e12 {
                let e = solve_eta(hi, eps, &lam, &rhat);
                if kl_and_entropy(e, hi, &lam, &rhat).1 >= min_dh {
                    break;
                }
                hi *= 4.0;
            }
            let mut lo = 0.0;
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                let e = solve_eta(mid, eps, &lam, &rhat);
                if kl_and_entropy(e, mid, &lam, &rhat).1 >= min_dh {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            omega = hi;
            eta = solve_eta(omega, eps, &lam, &rhat);
        }
        // New mean and covariance, whitened: V m and V diag(s) Vᵀ.
        let d: Vec<f64> = lam.iter().map(|l| eta - 2.0 * l).collect();
        let m: Vec<f64> = rhat.iter().zip(&d).map(|(r, d)| r / d).collect();
        let s: Vec<f64> = d.iter().map(|d| (eta + omega) / d).collect();
        let mz: Vec<f64> = (0..k)
            .map(|i| (0..k).map(|e| v[i + e * k] * m[e]).sum())
            .collect();
        let delta: Vec<f64> = (0..k)
            .map(|i| (0..=i).map(|j| self.chol[i + j * k] * mz[j]).sum())
            .collect();
        // A = L V diag(√s); Σ_new = A Aᵀ, refactored.
        let mut a = vec![0.0; k * k];
        for e in 0..k {
            let se = s[e].sqrt();
            for i in 0..k {
                let lv: f64 = (0..=i).map(|j| self.chol[i + j * k] * v[j + e * k]).sum();
                a[i + e * k] = lv * se;
            }
        }
        let mut cov = vec![0.0; k * k];
        for j in 0..k {
            for i in 0..k {
                cov[i + j * k] = (0..k).map(|e| a[i + e * k] * a[j + e * k]).sum();
            }
        }
        let Some(c) = Cholesky::new(&cov, k) else {
            return Ok(zero);
        };
        let mut l = c.factor().to_vec();
        for j in 0..k {
            for i in 0..j {
                l[i + j * k] = 0.0;
            }
        }
        if l.iter().all(|x| x.is_finite()) && delta.iter().all(|x| x.is_finite()) {
            self.chol = l;
            let norm = delta.iter().map(|x| x * x).sum::<f64>().sqrt();
            Ok(Update {
                delta,
                gradient_norm: norm,
            })
        } else {
            Ok(zero)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// On a noise-free quadratic MORE's model is exact once the pool covers
    /// it, and the mean converges to the optimum.
    #[test]
    fn converges_on_a_quadratic() {
        let k = 5;
        let opt: Vec<f64> = (0..k).map(|i| i as f64 - 2.0).collect();
        let f = |x: &[f64]| -> f64 {
            -x.iter()
                .zip(&opt)
                .enumerate()
                .map(|(i, (a, b))| (i + 1) as f64 * (a - b).powi(2))
                .sum::<f64>()
        };
        let mut more = More::new(1.0);
        let mut theta = vec![0.0; k];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..60 {
            let Request::Evaluate { offsets } = more.request(&theta, &mut rng).unwrap() else {
                unreachable!()
            };
            let returns: Vec<f64> = offsets
                .chunks(k)
                .map(|d| {
                    let x: Vec<f64> = theta.iter().zip(d).map(|(t, e)| t + e).collect();
                    f(&x)
                })
                .collect();
            let u = more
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
        assert!(f(&theta) > -1e-6, "f = {}", f(&theta));
    }
}
