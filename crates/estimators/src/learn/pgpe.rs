//! PGPE, parameter-exploring policy gradients (Sehnke et al. 2010,
//! "Parameter-exploring policy gradients", Neural Networks 23), and its
//! natural-gradient form: the eNAC regression of Table 5 in parameter space
//! (docs/definition.md §6).
//!
//! Exploration in parameter space: each rollout runs at θ̃ = θ + ε,
//! ε ~ N(0, Σ), Σ = diag(σ²), without noise on the actions; on the loop this
//! is [`Request::Evaluate`] with the offsets ε, answered by the noise-free
//! returns J(θ̃). The score of rollout m is exactly ∇_θ log N(θ̃_m; θ, Σ) =
//! Σ⁻¹(θ̃_m − θ), and the Fisher matrix of N(θ, Σ) with respect to θ is Σ⁻¹,
//! so the natural gradient is Σ·g.
//!
//! The pieces it shares with the other parameter-space methods (diagonal
//! Gaussian offsets, their exact scores, option checks) are in
//! `learn/search.rs`.

use rand_chacha::ChaCha8Rng;

use super::method::{Batch, InvalidOption, Method, Problem, Request, Update};
use super::search::{
    check_rate, check_sigma0, diagonal_offsets, diagonal_scores, evaluated, mean_std,
};
use crate::linalg::norm2;
use crate::{Enac, Estimate, EstimatorError, GradientEstimator, Regularization, RolloutBatch};

/// The likelihood-ratio ("vanilla") gradient in parameter space, REINFORCE
/// (Table 3) with one step per rollout: g = (1/M) Σ_m Σ⁻¹ε_m (J_m − b), with
/// the batch-mean baseline b = (1/M) Σ_m J_m.
///
/// `offsets` are the ε_m (row-major M × K), `sigma` the standard deviations
/// of the diagonal Σ.
///
/// # Example
/// ```
/// use motorskill_estimators::learn::pgpe::likelihood_ratio_gradient;
/// // J(θ + ε) = 3 ε on K = 1, σ = 0.5, a symmetric pair ±0.5.
/// let g = likelihood_ratio_gradient(&[0.5, -0.5], &[1.5, -1.5], &[0.5]).unwrap();
/// assert!((g[0] - 3.0).abs() < 1e-12);
/// ```
pub fn likelihood_ratio_gradient(
    offsets: &[f64],
    returns: &[f64],
    sigma: &[f64],
) -> Result<Vec<f64>, EstimatorError> {
    let k = sigma.len();
    check_batch(offsets, returns, k)?;
    let m = returns.len();
    let (b, _) = mean_std(returns);
    let scores = diagonal_scores(offsets, sigma);
    let mut g = vec![0.0; k];
    for (row, r) in scores.chunks(k).zip(returns) {
        for (gi, s) in g.iter_mut().zip(row) {
            *gi += s * (r - b) / m as f64;
        }
    }
    Ok(g)
}

/// The natural gradient in parameter space as the eNAC regression of
/// Table 5 (Eqs. 44–47): the returns J_m regressed on [ψ_mᵀ, 1] with the
/// exact scores ψ_m = Σ⁻¹ε_m, solved by the project's [`Enac`] on a batch of
/// one-step rollouts. The fitted w is the natural gradient F⁻¹g with the
/// batch's Fisher estimate (1/M)Σ ψψᵀ; where that equals the exact Fisher
/// Σ⁻¹ (a design with (1/M)Σ εεᵀ = Σ and Σ ε = 0), w = Σ·g of
/// [`likelihood_ratio_gradient`] exactly. In general w = Σ·g_LS, with g_LS
/// the least-squares slope of J on ε.
///
/// The solve is the minimum-norm pseudo-inverse (rcond 1e-10), so that
/// batches of fewer than K + 1 rollouts still give a direction.
///
/// # Example
/// ```
/// use motorskill_estimators::learn::pgpe::natural_gradient;
/// // J(θ + ε) = 3 ε + 1 on K = 1, σ = 0.5: w = σ²·3.
/// let est = natural_gradient(&[0.5, -0.5, 0.2], &[2.5, -0.5, 1.6], &[0.5]).unwrap();
/// assert!((est.gradient[0] - 0.75).abs() < 1e-12);
/// assert!((est.j0.unwrap() - 1.0).abs() < 1e-12);
/// ```
pub fn natural_gradient(
    offsets: &[f64],
    returns: &[f64],
    sigma: &[f64],
) -> Result<Estimate, EstimatorError> {
    let k = sigma.len();
    check_batch(offsets, returns, k)?;
    let scores = diagonal_scores(offsets, sigma);
    let mut batch = RolloutBatch::new(k, 1);
    for (row, r) in scores.chunks(k).zip(returns) {
        batch.push(row, &[*r], None)?;
    }
    Enac::new()
        .regularization(Regularization::PseudoInverse { rcond: 1e-10 })
        .estimate(&batch)
}

fn check_batch(offsets: &[f64], returns: &[f64], k: usize) -> Result<(), EstimatorError> {
    if returns.is_empty() {
        return Err(EstimatorError::EmptyBatch);
    }
    if offsets.len() != returns.len() * k {
        return Err(EstimatorError::LengthMismatch {
            what: "perturbations",
            expected: returns.len() * k,
            found: offsets.len(),
        });
    }
    Ok(())
}

/// PGPE with symmetric sampling and reward normalisation (Sehnke et al.
/// 2010), or its natural form ([`natural`](Self::natural)).
///
/// Each update draws M/2 offsets ε_n ~ N(0, diag σ²) and evaluates θ + ε_n
/// and θ − ε_n (returns r⁺_n, r⁻_n), noise-free.
///
/// **Mean.** Vanilla PGPE (Sehnke's symmetric update with reward
/// normalisation): Δθ = α (1/N) Σ_n ε_n (r⁺_n − r⁻_n) / (2m − r⁺_n − r⁻_n),
/// m the best return seen so far. Natural (`natural(true)`): w is the eNAC
/// regression of the returns on [Σ⁻¹ε, 1] ([`natural_gradient`]), the
/// natural gradient Σ·g, and Δθ = α w / s with s the standard deviation of
/// the batch's returns (the return scale; with s → 0 no step). With
/// symmetric pairs the quadratic part of J is orthogonal to the scores, so
/// on a quadratic J with M ≥ 2K the regression gives Σ∇J exactly.
///
/// **Exploration.** σ follows Sehnke's σ-gradient with the same
/// normalisation, applied multiplicatively so that it stays positive:
/// σ_i ← σ_i exp(α_σ (1/N) Σ_n a_n (z²_ni − 1)), z_ni = ε_ni/σ_i,
/// a_n = ((r⁺_n + r⁻_n)/2 − b) / (m − b), b the mean return of the batch;
/// to first order this is Sehnke's Δσ_i = α_σ (1/N) Σ_n a_n (ε²_ni − σ²_i)/σ_i.
/// Then σ_i is kept within [σ_min, σ_max] = [1e-12, 1e6]·σ0. With a single
/// pair (M = 2), a_n = 0 and σ stays at σ0. The pair means cancel the part
/// of J linear in ε, so on a concave J the rule mostly shrinks σ (fastest
/// along the parameters of high curvature, which preconditions the search
/// diagonally) and rarely grows it: σ0 should not be chosen too small.
///
/// Defaults: vanilla M = 4, α = 1; natural M = 10, α = 2; α_σ = 0.1
/// (α_σ as Sehnke et al. 2010; M and α are this implementation's choice
/// from the 1-DOF sweeps). On a quadratic J with m ≈ J(θ), Sehnke's
/// normalisation makes pair n move θ along ε_n by 2α/N times the exact
/// line-search step along ε_n (N = M/2 pairs): the defaults make each pair
/// an exact line search along its random direction, their mean the step.
///
/// # Example
/// ```
/// use motorskill_estimators::learn::pgpe::Pgpe;
/// use motorskill_estimators::learn::Method;
/// let pgpe = Pgpe::new(0.1).rollouts(20).step(0.5).natural(true);
/// assert_eq!(pgpe.name(), "pgpe-natural");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Pgpe {
    sigma0: f64,
    sigma: Vec<f64>,
    rollouts: Option<usize>,
    alpha: Option<f64>,
    alpha_sigma: f64,
    natural: bool,
    best: f64,
}

impl Pgpe {
    /// PGPE with initial exploration σ0 on every parameter and the defaults.
    #[must_use]
    pub fn new(sigma0: f64) -> Self {
        Self {
            sigma0,
            sigma: Vec::new(),
            rollouts: None,
            alpha: None,
            alpha_sigma: 0.1,
            natural: false,
            best: f64::NEG_INFINITY,
        }
    }

    /// Rollouts per update M (even: M/2 symmetric pairs).
    #[must_use]
    pub fn rollouts(mut self, m: usize) -> Self {
        self.rollouts = Some(m);
        self
    }

    /// Learning rate α on θ.
    #[must_use]
    pub fn step(mut self, alpha: f64) -> Self {
        self.alpha = Some(alpha);
        self
    }

    /// Learning rate α_σ of the exploration (0 keeps σ = σ0).
    #[must_use]
    pub fn sigma_rate(mut self, alpha_sigma: f64) -> Self {
        self.alpha_sigma = alpha_sigma;
        self
    }

    /// The natural gradient (eNAC regression in parameter space) instead of
    /// Sehnke's update of the mean.
    #[must_use]
    pub fn natural(mut self, on: bool) -> Self {
        self.natural = on;
        self
    }

    /// The current exploration σ (empty before the first request).
    #[must_use]
    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }

    /// The learning rate on θ in use.
    #[must_use]
    pub fn alpha(&self) -> f64 {
        self.alpha.unwrap_or(if self.natural { 2.0 } else { 1.0 })
    }

    /// Rollouts per update M in use.
    #[must_use]
    pub fn rollouts_per_update(&self) -> usize {
        self.rollouts.unwrap_or(if self.natural { 10 } else { 4 })
    }
}

impl Method for Pgpe {
    fn name(&self) -> String {
        if self.natural {
            "pgpe-natural".into()
        } else {
            "pgpe".into()
        }
    }

    fn check(&self, _problem: &Problem<'_>) -> Result<(), InvalidOption> {
        check_sigma0("sigma0", self.sigma0)?;
        let m = self.rollouts_per_update();
        if m < 2 || !m.is_multiple_of(2) {
            return Err(InvalidOption {
                name: "batch (rollouts per update)",
                reason: format!(
                    "pgpe samples symmetric pairs: needs an even number >= 2, got {}",
                    m
                ),
            });
        }
        check_rate("step", self.alpha(), false)?;
        check_rate("sigma-rate", self.alpha_sigma, true)
    }

    fn request(&mut self, theta: &[f64], rng: &mut ChaCha8Rng) -> Result<Request, EstimatorError> {
        if self.sigma.len() != theta.len() {
            self.sigma = vec![self.sigma0; theta.len()];
        }
        let k = theta.len();
        let m = self.rollouts_per_update();
        let half = diagonal_offsets(&self.sigma, m / 2, rng);
        let mut offsets = Vec::with_capacity(m * k);
        for e in half.chunks(k) {
            offsets.extend_from_slice(e);
            offsets.extend(e.iter().map(|v| -v));
        }
        Ok(Request::Evaluate { offsets })
    }

    fn update(&mut self, theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError> {
        let (offsets, returns) = evaluated(batch)?;
        let k = theta.len();
        let pairs = returns.len() / 2;
        let alpha = self.alpha();
        self.best = returns.iter().copied().fold(self.best, f64::max);
        let m = self.best;
        let (b, scale) = mean_std(returns);
        let mut delta = vec![0.0; k];
        let gradient_norm;
        if self.natural {
            let est = natural_gradient(offsets, returns, &self.sigma)?;
            gradient_norm = norm2(&est.gradient);
            if scale > 0.0 {
                for (d, w) in delta.iter_mut().zip(&est.gradient) {
                    *d = alpha * w / scale;
                }
            }
        } else {
            for n in 0..pairs {
                let e = &offsets[2 * n * k..(2 * n + 1) * k];
                let (rp, rm) = (returns[2 * n], returns[2 * n + 1]);
                let denom = 2.0 * m - rp - rm;
                if denom > 0.0 {
                    for (d, ei) in delta.iter_mut().zip(e) {
                        *d += alpha * ei * (rp - rm) / denom / pairs as f64;
                    }
                }
            }
            gradient_norm = norm2(&likelihood_ratio_gradient(offsets, returns, &self.sigma)?);
        }
        // σ: Sehnke's σ-gradient with reward normalisation, multiplicative.
        if self.alpha_sigma > 0.0 && m - b > 0.0 {
            let mut log_step = vec![0.0; k];
            for n in 0..pairs {
                let e = &offsets[2 * n * k..(2 * n + 1) * k];
                let a = (0.5 * (returns[2 * n] + returns[2 * n + 1]) - b) / (m - b);
                for ((l, ei), s) in log_step.iter_mut().zip(e).zip(&self.sigma) {
                    let z = ei / s;
                    *l += a * (z * z - 1.0) / pairs as f64;
                }
            }
            for (s, l) in self.sigma.iter_mut().zip(&log_step) {
                *s = (*s * (self.alpha_sigma * l).exp())
                    .clamp(1e-12 * self.sigma0, 1e6 * self.sigma0);
            }
        }
        Ok(Update {
            delta,
            gradient_norm,
        })
    }
}
