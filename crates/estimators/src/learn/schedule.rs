//! Options that bring the action-space eNAC (Table 5) closer to exact
//! natural ascent once the noise of its estimate dominates: a growing batch,
//! a step shrunk by the estimate's signal-to-noise ratio, reuse of recent
//! batches with importance weights, annealing of the exploration σ, and
//! shrinkage of the regression's Fisher matrix towards the all-action
//! Fisher estimate ([`FisherShrinkage`]). All are off by default; [`PolicyGradient`](super::PolicyGradient) takes
//! them as builder options.
//!
//! # The noise of the estimate
//! Every option reads one statistic of the update's regression of the
//! returns on the score sums (Eq. 45, R_i = J0 + T_iᵀw + residual): with
//! centred score sums T̃_i, A = Σ_i T̃_iT̃_iᵀ (M times the Fisher estimate),
//! residual variance s² and K regressors,
//!
//! z = ŵᵀAŵ / (K s²),
//!
//! the F statistic of the regression: ŵᵀF̂ŵ (the squared natural-gradient
//! norm, F̂ = A/M) over tr(F̂ Cov ŵ) = K s²/M, the part of it the noise
//! explains (Cov ŵ = s²A⁻¹). Pure noise gives z ≈ 1, a clean gradient z ≫ 1;
//! the estimated signal-to-noise ratio is z − 1. s² is pooled over the recent
//! updates (an exponential average of the residual sums of squares and of
//! their degrees of freedom, weight [`S2_MEMORY`]) because one batch of
//! M = 15 with K + 1 = 11 regressors leaves 4 degrees of freedom.
//!
//! # Per-DOF blocks
//! On a task with per-DOF blocks (the T-ball, Section 5.2, with
//! [`PolicyGradient::blocks`](super::PolicyGradient::blocks)) each block b
//! has its own regression (its columns of the score sums against its own
//! return, Eq. 53), its own pooled s² and its own z_b: the SNR step scales
//! each block by c(z_b) (the positive-part James–Stein factor
//! (1 − 1/z_b)₊ is the T-ball's default), so ½ΔθᵀFΔθ ≤ ε under the KL rule
//! and a block whose estimate is noise barely moves; growth and annealing
//! fire on the median z_b.

use std::collections::VecDeque;

use super::method::InvalidOption;
use crate::EstimatorError;
use crate::linalg::{Cholesky, dot};

/// Weight of the past in the pooled residual variance s² (per update).
pub const S2_MEMORY: f64 = 0.8;

/// When the noise of the estimate is taken to dominate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trigger {
    /// The update's statistic z falls below the threshold (z − 1 estimates
    /// the signal-to-noise ratio).
    Snr(f64),
    /// Pflug's stationarity test: the running sum, since the last trigger, of
    /// the cosines between successive natural-gradient estimates in the
    /// Fisher metric, Σ ŵ_tᵀF̂ŵ_{t−1}/(‖ŵ_t‖_F̂‖ŵ_{t−1}‖_F̂), turns negative
    /// after at least this many updates (the iterates oscillate about the
    /// optimum instead of moving towards it).
    Pflug(usize),
}

/// Growing batch: after an update that fires `trigger`, the next batch has
/// `factor` times as many rollouts (at most `max`):
/// M_{t+1} = min(max, factor·M_t) when fired, else M_t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchGrowth {
    /// When to grow.
    pub trigger: Trigger,
    /// Growth factor (≥ 2).
    pub factor: usize,
    /// Largest batch.
    pub max: usize,
}

impl BatchGrowth {
    /// Doubling on `trigger`, up to `max` rollouts.
    #[must_use]
    pub fn doubling(trigger: Trigger, max: usize) -> Self {
        Self {
            trigger,
            factor: 2,
            max,
        }
    }
}

/// Exploration annealing: after an update that fires `trigger`,
/// σ_{t+1} = max(min, factor·σ_t) (Eq. 10's noise shrinks as learning
/// converges).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SigmaAnneal {
    /// When to anneal.
    pub trigger: Trigger,
    /// Factor in (0, 1).
    pub factor: f64,
    /// Smallest σ.
    pub min: f64,
}

/// How the step is shrunk by the estimate's signal-to-noise ratio.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SnrStep {
    /// Δθ = α·c·ŵ with c = (1 − 1/z)₊ = (z − 1)₊/z: the James–Stein factor,
    /// estimated signal over signal plus noise.
    JamesStein,
    /// Δθ = α·c·ŵ with c = z/(1 + z): ‖w‖²/(‖w‖² + tr Cov w) with the
    /// measured ŵ standing in for w (a milder shrinkage).
    Ratio,
}

impl SnrStep {
    /// The factor c for a statistic z.
    #[must_use]
    pub fn factor(self, z: f64) -> f64 {
        if !z.is_finite() {
            return 1.0;
        }
        match self {
            SnrStep::JamesStein => (1.0 - 1.0 / z).max(0.0),
            SnrStep::Ratio => z / (1.0 + z),
        }
    }
}

/// Reuse of the last `batches − 1` batches beside the current one in the
/// regression (Eq. 45), each rollout weighted by its importance weight
/// p_θ(τ)/p_θb(τ) where `importance` is set (else 1).
///
/// For a policy whose mean is linear in θ, μ_k = o_k(x_k) + B_kθ, with
/// Gaussian action noise (Eq. 10, every policy of this workspace), the
/// log-ratio of a rollout collected at θ_b is exactly
/// T_iᵀΔ − ½ΔᵀF*Δ with Δ = θ − θ_b and F* the exact Fisher matrix; the
/// second term is the same for every rollout of batch b, so the weights
/// ω_i ∝ exp(T_iᵀΔ) normalised within the batch need nothing but the score
/// sums. Re-centred at θ, the score sums shift by the constant −F*Δ per
/// batch, which a per-batch intercept J0_b absorbs: the regression is
/// R_i = J0_b(i) + T_iᵀw, weighted by ω_i, and each batch counts as its
/// effective sample size (Σω)²/Σω². Batches explored with another σ are
/// dropped (their ratio needs the residuals, which the batch does not keep).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reuse {
    /// Batches in the regression, the current one included (≥ 2).
    pub batches: usize,
    /// Importance weights (else every rollout weighs 1).
    pub importance: bool,
}

/// Shrinkage of the Fisher matrix of the eNAC regression (Eq. 45) towards
/// the all-action Fisher estimate.
///
/// Table 5 solves w = F̃⁻¹ g̃ with the centred sums F̃ = Σ_i T̃_iT̃_iᵀ and
/// g̃ = Σ_i T̃_i R_i of the M score sums T_i = Σ_k ψ_k (T̃_i = T_i − T̄,
/// the least-squares form of Eqs. 44–47). F̃/(M − 1) is an unbiased
/// estimate of the path Fisher matrix F (Eqs. 33, 38), but one built from M
/// outer products of K-vectors: for M = 15 and K = 10 its smallest eigenvalues
/// are a small fraction of the true ones, and the solve amplifies the
/// regression noise along them (the inverse of a Wishart matrix with
/// M − 1 degrees of freedom has mean F⁻¹/(M − K − 2), five times the
/// F⁻¹/M of a known Fisher matrix). The same rollouts carry a far better
/// Fisher estimate, the all-action sum Φ = Σ_i Σ_k ψ_{i,k}ψ_{i,k}ᵀ, whose
/// mean is M·F because the per-step scores have zero mean given the past
/// (E\[ψ_kψ_lᵀ\] = 0 for k ≠ l; Eq. 38's sum over steps).
/// With this option the solve uses the convex combination
///
/// F_λ = (1 − λ) F̃ + λ Φ,   w = F_λ⁻¹ g̃,
///
/// λ = 0 being Table 5 and λ = 1 the vanilla likelihood-ratio gradient with
/// a constant baseline, premultiplied by the inverse all-action Fisher
/// (F⁻¹∇J, Eq. 34, with F estimated by Eq. 38). In between, F_λ keeps the
/// regression's removal of the part of the return that is linear in the
/// scores and bounds the noise amplification (F_λ ⪰ λΦ). F_λ/M is also the
/// Fisher matrix the step rule sees (the KL bound of Eq. 35). With
/// [`Reuse`] every reused rollout adds its Φ term with its importance
/// weight, so rollouts keep the per-step scores of their batch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FisherShrinkage {
    /// λ in (0, 1].
    pub lambda: f64,
}

/// The options together; everything off by default.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct Schedule {
    pub(super) growth: Option<BatchGrowth>,
    pub(super) snr_step: Option<SnrStep>,
    pub(super) reuse: Option<Reuse>,
    pub(super) anneal: Option<SigmaAnneal>,
    pub(super) shrinkage: Option<FisherShrinkage>,
}

impl Schedule {
    pub(super) fn is_off(&self) -> bool {
        *self == Self::default()
    }

    pub(super) fn check(&self) -> Result<(), InvalidOption> {
        let bad = |name: &'static str, reason: &str| {
            Err(InvalidOption {
                name,
                reason: reason.into(),
            })
        };
        for t in [
            self.growth.map(|g| g.trigger),
            self.anneal.map(|a| a.trigger),
        ]
        .into_iter()
        .flatten()
        {
            match t {
                Trigger::Snr(th) if !(th.is_finite() && th > 0.0) => {
                    return bad("trigger", "the z threshold must be finite and > 0");
                }
                Trigger::Pflug(0) => return bad("trigger", "Pflug's test needs at least 1 update"),
                _ => {}
            }
        }
        if let Some(g) = self.growth
            && g.factor < 2
        {
            return bad("batch-growth", "factor must be at least 2");
        }
        if let Some(r) = self.reuse
            && r.batches < 2
        {
            return bad(
                "reuse",
                "must reuse at least 2 batches (the current one and one more)",
            );
        }
        if let Some(a) = self.anneal
            && !(a.factor > 0.0 && a.factor < 1.0 && a.min > 0.0 && a.min.is_finite())
        {
            return bad("sigma-anneal", "factor must be in (0, 1) and min > 0");
        }
        if let Some(f) = self.shrinkage
            && !(f.lambda > 0.0 && f.lambda <= 1.0)
        {
            return bad("fisher-shrinkage", "lambda must lie in (0, 1]");
        }
        Ok(())
    }
}

/// One batch kept for reuse: where it was explored and what it gave.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Stored {
    pub(super) theta: Vec<f64>,
    pub(super) sigma: f64,
    /// Score sums T_i, M × K row-major.
    pub(super) sums: Vec<f64>,
    pub(super) returns: Vec<f64>,
    /// All-action Fisher terms Σ_k ψ_kψ_kᵀ, M × K × K (only with [`FisherShrinkage`]).
    pub(super) fisher_terms: Vec<f64>,
}

/// The state the options keep between updates.
#[derive(Debug, Clone, PartialEq, Default)]
pub(super) struct ScheduleState {
    /// Per block, exponential sums of the residual sums of squares and
    /// their degrees of freedom.
    rss: Vec<f64>,
    dof: Vec<f64>,
    /// Recent batches, newest last (only with reuse).
    pub(super) history: VecDeque<Stored>,
    /// The statistic z of the last update.
    pub(super) last_z: f64,
    /// The previous estimate (Pflug's test).
    prev_w: Option<Vec<f64>>,
    /// Sum of the cosines and updates since the last firing of Pflug's test.
    cos_sum: f64,
    cos_count: usize,
}

/// The weighted regression of Eq. 45 with one intercept per batch.
pub(super) struct Fit {
    /// Natural gradient ŵ.
    pub(super) w: Vec<f64>,
    /// A / Σω: the (centred) Fisher estimate, K × K column-major (shrunk
    /// with [`FisherShrinkage`]).
    pub(super) fisher: Vec<f64>,
    /// ŵᵀAŵ.
    explained: f64,
    /// Σ ω r², the weighted residual sum of squares.
    rss: f64,
    /// Degrees of freedom Σω − K − B.
    dof: f64,
}

/// The all-action Fisher terms of a part and the weight λ of [`FisherShrinkage`].
pub(super) struct Shrink<'a> {
    pub(super) lambda: f64,
    /// Per part, Σ_k ψ_kψ_kᵀ of each rollout (M_b × K × K).
    pub(super) terms: Vec<&'a [f64]>,
}

/// The all-action Fisher terms Σ_k ψ_kψ_kᵀ of every rollout of `batch`, M × K × K.
pub(super) fn all_action_terms(batch: &crate::RolloutBatch) -> Vec<f64> {
    let k = batch.num_params();
    let mut out = vec![0.0; batch.len() * k * k];
    for (m, p) in out.chunks_exact_mut(k * k).enumerate() {
        for psi in batch.scores(m).chunks_exact(k) {
            for c in 0..k {
                for row in 0..k {
                    p[row + c * k] += psi[row] * psi[c];
                }
            }
        }
    }
    out
}

/// Fits R_i = J0_b + T_iᵀw over `parts` (score sums M_b × K, returns,
/// weights), each part with its own intercept; with `shrink`, the solve
/// uses (1 − λ)Σω T̃T̃ᵀ + λΣω Φ_i ([`FisherShrinkage`]).
pub(super) fn fit(
    parts: &[(&[f64], &[f64], Vec<f64>)],
    k: usize,
    shrink: Option<&Shrink<'_>>,
) -> Result<Fit, EstimatorError> {
    let mut a = vec![0.0; k * k];
    let mut g = vec![0.0; k];
    let mut total = 0.0;
    let mut centred: Vec<(Vec<f64>, f64, f64)> = Vec::new();
    for (sums, returns, weights) in parts {
        let sw: f64 = weights.iter().sum();
        let mut tbar = vec![0.0; k];
        let mut rbar = 0.0;
        for (i, (&r, &om)) in returns.iter().zip(weights).enumerate() {
            let t = &sums[i * k..(i + 1) * k];
            for (tb, &tc) in tbar.iter_mut().zip(t) {
                *tb += om * tc;
            }
            rbar += om * r;
        }
        for tb in &mut tbar {
            *tb /= sw;
        }
        rbar /= sw;
        for (i, (&r, &om)) in returns.iter().zip(weights).enumerate() {
            let t: Vec<f64> = sums[i * k..(i + 1) * k]
                .iter()
                .zip(&tbar)
                .map(|(t, b)| t - b)
                .collect();
            let rc = r - rbar;
            for c in 0..k {
                g[c] += om * t[c] * rc;
                for row in c..k {
                    a[row + c * k] += om * t[row] * t[c];
                }
            }
            centred.push((t, rc, om));
        }
        total += sw;
    }
    for c in 0..k {
        for row in c + 1..k {
            a[c + row * k] = a[row + c * k];
        }
    }
    // The matrix of the solve: the regression's, or its shrunk form.
    let solve_matrix = match shrink {
        None => a.clone(),
        Some(sh) => {
            let mut p = vec![0.0; k * k];
            for ((_, _, weights), terms) in parts.iter().zip(&sh.terms) {
                for (om, t) in weights.iter().zip(terms.chunks_exact(k * k)) {
                    for (pv, tv) in p.iter_mut().zip(t) {
                        *pv += om * tv;
                    }
                }
            }
            a.iter()
                .zip(&p)
                .map(|(av, pv)| (1.0 - sh.lambda) * av + sh.lambda * pv)
                .collect()
        }
    };
    let chol = Cholesky::new(&solve_matrix, k).ok_or(EstimatorError::SingularMatrix {
        matrix: "Σ ω T̃T̃ᵀ (reused or shrunk regression, Eq. 45)",
    })?;
    let mut w = g;
    chol.solve_in_place(&mut w);
    let mut aw = vec![0.0; k];
    for c in 0..k {
        for row in 0..k {
            aw[row] += a[row + c * k] * w[c];
        }
    }
    let explained = dot(&w, &aw);
    let rss = centred
        .iter()
        .map(|(t, rc, om)| {
            let r = rc - dot(t, &w);
            om * r * r
        })
        .sum();
    let fisher = solve_matrix.iter().map(|v| v / total).collect();
    Ok(Fit {
        w,
        fisher,
        explained,
        rss,
        dof: total - (k + parts.len()) as f64,
    })
}

impl ScheduleState {
    /// Feeds Pflug's test with the estimate `w` and the Fisher estimate `f`
    /// (K × K) and tells whether a trigger fires, given this update's z.
    pub(super) fn fires(&mut self, trigger: Trigger, z: f64) -> bool {
        match trigger {
            Trigger::Snr(th) => z < th,
            Trigger::Pflug(burn_in) => {
                if self.cos_count >= burn_in && self.cos_sum < 0.0 {
                    self.cos_sum = 0.0;
                    self.cos_count = 0;
                    true
                } else {
                    false
                }
            }
        }
    }

    /// Adds the cosine between `w` and the previous estimate in the metric `f`.
    pub(super) fn track(&mut self, w: &[f64], f: &[f64]) {
        let k = w.len();
        let fw: Vec<f64> = (0..k)
            .map(|r| (0..k).map(|c| f[r + c * k] * w[c]).sum())
            .collect();
        if let Some(p) = &self.prev_w {
            let fp: Vec<f64> = (0..k)
                .map(|r| (0..k).map(|c| f[r + c * k] * p[c]).sum())
                .collect();
            let den = (dot(w, &fw) * dot(p, &fp)).sqrt();
            if den > 0.0 && den.is_finite() {
                self.cos_sum += dot(p, &fw) / den;
                self.cos_count += 1;
            }
        }
        self.prev_w = Some(w.to_vec());
    }

    /// Pools the residual variance of block `b`'s fit (`k` regressors)
    /// with the block's past and returns its statistic
    /// z = ŵᵀAŵ / (K s²) of this update.
    pub(super) fn observe(&mut self, b: usize, fit: &Fit, k: usize) -> f64 {
        if self.rss.len() <= b {
            self.rss.resize(b + 1, 0.0);
            self.dof.resize(b + 1, 0.0);
        }
        self.rss[b] = S2_MEMORY * self.rss[b] + fit.rss;
        self.dof[b] = S2_MEMORY * self.dof[b] + fit.dof.max(0.0);
        let s2 = if self.dof[b] > 0.0 {
            self.rss[b] / self.dof[b]
        } else {
            f64::INFINITY
        };
        fit.explained / (k as f64 * s2)
    }
}

/// Normalised importance weights of a batch collected at `theta_b` for the
/// current `theta`: ω_i ∝ exp(T_iᵀ(θ − θ_b)), scaled so that they sum to the
/// batch's effective sample size (Σω)²/Σω².
pub(super) fn importance_weights(
    sums: &[f64],
    k: usize,
    theta: &[f64],
    theta_b: &[f64],
) -> Vec<f64> {
    let delta: Vec<f64> = theta.iter().zip(theta_b).map(|(a, b)| a - b).collect();
    let logs: Vec<f64> = sums.chunks_exact(k).map(|t| dot(t, &delta)).collect();
    let top = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let raw: Vec<f64> = logs.iter().map(|l| (l - top).exp()).collect();
    let s1: f64 = raw.iter().sum();
    let s2: f64 = raw.iter().map(|v| v * v).sum();
    let ess = s1 * s1 / s2;
    raw.iter().map(|v| v * ess / s1).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_at_the_same_theta_are_ones_and_sum_to_the_effective_size() {
        let sums = [1.0, -2.0, 0.5, 0.5, -1.0, 3.0];
        let w = importance_weights(&sums, 2, &[0.3, 0.1], &[0.3, 0.1]);
        assert_eq!(w, vec![1.0; 3]);
        let w = importance_weights(&sums, 2, &[0.5, 0.0], &[0.3, 0.1]);
        let (s1, s2): (f64, f64) = (w.iter().sum(), w.iter().map(|v| v * v).sum());
        assert!(
            (s1 - s1 * s1 / s2).abs() < 1e-12,
            "sum = effective sample size"
        );
        // ω ∝ exp(Tᵀ(θ − θ_b)), Δ = (0.2, −0.1): log-ratios 0.4, 0.05, −0.5.
        assert!(((w[0] / w[1]).ln() - 0.35).abs() < 1e-12);
        assert!(((w[1] / w[2]).ln() - 0.55).abs() < 1e-12);
    }

    #[test]
    fn the_fit_recovers_w_with_one_intercept_per_batch() {
        // R = J0_b + Tᵀw exactly, w = (2, −1), intercepts 5 and −3.
        let a = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0, -1.0, 2.0];
        let b = [0.5, -0.5, 2.0, 1.0, -1.0, -2.0, 0.0, 3.0];
        let r = |t: &[f64], j0: f64| -> Vec<f64> {
            t.chunks(2).map(|t| j0 + 2.0 * t[0] - t[1]).collect()
        };
        let (ra, rb) = (r(&a, 5.0), r(&b, -3.0));
        let f = fit(
            &[(&a, &ra, vec![1.0; 4]), (&b, &rb, vec![0.5, 2.0, 1.0, 1.5])],
            2,
            None,
        )
        .unwrap();
        assert!((f.w[0] - 2.0).abs() < 1e-12 && (f.w[1] + 1.0).abs() < 1e-12);
        assert!(f.rss < 1e-20);
        assert!((f.dof - (4.0 + 5.0 - 2.0 - 2.0)).abs() < 1e-12);
    }

    #[test]
    fn snr_factors_shrink_noise_and_keep_signal() {
        assert_eq!(SnrStep::JamesStein.factor(0.5), 0.0);
        assert!((SnrStep::JamesStein.factor(4.0) - 0.75).abs() < 1e-15);
        assert!((SnrStep::Ratio.factor(1.0) - 0.5).abs() < 1e-15);
        assert_eq!(SnrStep::Ratio.factor(f64::INFINITY), 1.0);
    }

    #[test]
    fn pflug_fires_once_the_cosines_sum_below_zero() {
        let mut s = ScheduleState::default();
        let f = [1.0, 0.0, 0.0, 1.0];
        let t = Trigger::Pflug(2);
        s.track(&[1.0, 0.0], &f);
        s.track(&[1.0, 0.1], &f);
        assert!(!s.fires(t, 0.0), "one positive cosine");
        s.track(&[-1.0, 0.0], &f);
        s.track(&[1.0, 0.0], &f);
        assert!(
            s.fires(t, 0.0),
            "sum ≈ 0.995 − 0.995 − 1 < 0 after 3 cosines"
        );
        assert!(!s.fires(t, 0.0), "reset after firing");
    }
}
