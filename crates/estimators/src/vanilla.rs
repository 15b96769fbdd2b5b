//! 'Vanilla' likelihood-ratio estimators: episodic REINFORCE (Table 3) and
//! G(PO)MDP / the policy gradient theorem (Table 4, Eq. 24).
//!
//! Averages ⟨·⟩ are over the M rollouts of the batch. The optimal baselines
//! are fitted on the same batch, as in the tables; this makes the estimates
//! consistent with an O(1/M) bias (a baseline fitted on independent rollouts,
//! or [`VanillaBaseline::None`], is exactly unbiased).

use crate::linalg::condition_symmetric;
use crate::{Estimate, EstimatorError, EstimatorKind, Fisher, GradientEstimator, RolloutBatch};

/// Baseline of a vanilla estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VanillaBaseline {
    /// The optimal per-element baseline of the table (Eq. 27–29). Where its
    /// denominator is zero (a score that is zero in every rollout), the
    /// baseline is zero (docs/definition.md §3).
    #[default]
    Optimal,
    /// No baseline, b = 0 (Eq. 21 with b = 0): exactly unbiased, high variance.
    None,
}

/// The averaged Fisher estimate ⟨T Tᵀ⟩ (Table 5 line 4 / M) and its
/// condition number, from the score sums of a batch.
pub(crate) fn episode_fisher(batch: &RolloutBatch) -> Result<(Fisher, f64), EstimatorError> {
    let k = batch.num_params();
    let m = batch.len();
    let mut f = vec![0.0; k * k];
    for t in batch.score_sums().chunks_exact(k) {
        for c in 0..k {
            let tc = t[c];
            for r in c..k {
                f[r + c * k] += t[r] * tc;
            }
        }
    }
    let inv_m = 1.0 / m as f64;
    for c in 0..k {
        for r in c..k {
            let v = f[r + c * k] * inv_m;
            f[r + c * k] = v;
            f[c + r * k] = v;
        }
    }
    crate::linalg::check_finite_matrix(&f, "Fisher matrix ⟨T Tᵀ⟩")?;
    let cond = condition_symmetric(&f, k).value();
    Ok((Fisher::new(k, f)?, cond))
}

/// Episodic REINFORCE with the optimal per-element baseline (Table 3).
///
/// With T = Σ_k ψ_k and R = Σ_l a_l r_l per rollout:
/// b^h = ⟨T_h² R⟩ / ⟨T_h²⟩ (line 4), g_h = ⟨T_h (R − b^h)⟩ (line 5).
///
/// # Example
/// ```
/// use motorskill_estimators::{GradientEstimator, Reinforce, RolloutBatch};
/// let mut batch = RolloutBatch::new(1, 1);
/// batch.push(&[1.0], &[2.0], None)?;
/// batch.push(&[-1.0], &[0.0], None)?;
/// let est = Reinforce::new().estimate(&batch)?;
/// // b = (1·2 + 1·0)/2 = 1; g = (1·(2−1) + (−1)·(0−1))/2 = 1.
/// assert_eq!(est.gradient, vec![1.0]);
/// # Ok::<(), motorskill_estimators::EstimatorError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Reinforce {
    baseline: VanillaBaseline,
    skip_fisher: bool,
}

impl Reinforce {
    /// Optimal baseline, Fisher estimate on.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Chooses the baseline.
    #[must_use]
    pub fn baseline(mut self, baseline: VanillaBaseline) -> Self {
        self.baseline = baseline;
        self
    }

    /// Whether to attach the Fisher estimate ⟨T Tᵀ⟩ (needed by the
    /// KL-bounded step; default on).
    #[must_use]
    pub fn with_fisher(mut self, on: bool) -> Self {
        self.skip_fisher = !on;
        self
    }
}

impl GradientEstimator for Reinforce {
    fn kind(&self) -> EstimatorKind {
        EstimatorKind::Reinforce
    }

    fn min_rollouts(&self, _num_params: usize) -> usize {
        1
    }

    fn estimate(&self, batch: &RolloutBatch) -> Result<Estimate, EstimatorError> {
        if batch.is_empty() {
            return Err(EstimatorError::EmptyBatch);
        }
        let k = batch.num_params();
        let m = batch.len();
        let returns = batch.returns();
        let mut b = vec![0.0; k];
        if self.baseline == VanillaBaseline::Optimal {
            let mut num = vec![0.0; k];
            let mut den = vec![0.0; k];
            for (t, &r) in batch.score_sums().chunks_exact(k).zip(returns) {
                for h in 0..k {
                    let t2 = t[h] * t[h];
                    num[h] += t2 * r;
                    den[h] += t2;
                }
            }
            for h in 0..k {
                b[h] = if den[h] == 0.0 { 0.0 } else { num[h] / den[h] };
            }
        }
        let mut g = vec![0.0; k];
        for (t, &r) in batch.score_sums().chunks_exact(k).zip(returns) {
            for h in 0..k {
                g[h] += t[h] * (r - b[h]);
            }
        }
        let inv_m = 1.0 / m as f64;
        g.iter_mut().for_each(|v| *v *= inv_m);
        let mut est = Estimate::new(g, false);
        if !self.skip_fisher {
            let (f, cond) = episode_fisher(batch)?;
            est.fisher = Some(f);
            est.condition_number = Some(cond);
        }
        est.baselines = b;
        est.num_rollouts = m;
        est.mean_return = batch.mean_return();
        Ok(est)
    }
}

/// Which of the two equal forms of Eq. (24) G(PO)MDP computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GpomdpForm {
    /// g = ⟨Σ_l (Σ_{k≤l} ψ_k)(a_l r_l − b_l)⟩ (Table 4 line 6).
    #[default]
    Gpomdp,
    /// The policy gradient theorem, g = ⟨Σ_k ψ_k (Σ_{l≥k} a_l r_l − b̃_k)⟩,
    /// with the baseline b̃_k^h = Σ_{l≥k} b_l^h that makes it equal to
    /// G(PO)MDP term by term (the summation theorem behind Eq. 24). The
    /// paper prints an extra factor a_k in front of ψ_k, which would count
    /// the weights twice for a_k ≠ 1; we weight the rewards only, as in
    /// G(PO)MDP.
    PolicyGradientTheorem,
}

/// G(PO)MDP with the optimal per-element, per-step baseline (Table 4).
///
/// With c_k = Σ_{κ≤k} ψ_κ: b_k^h = ⟨c_{k,h}² a_k r_k⟩ / ⟨c_{k,h}²⟩ (line 4;
/// the table's a_κ r_κ is the reward of step k), and
/// g_h = ⟨Σ_l c_{l,h} (a_l r_l − b_l^h)⟩ (line 6).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Gpomdp {
    baseline: VanillaBaseline,
    form: GpomdpForm,
    skip_fisher: bool,
}

impl Gpomdp {
    /// Optimal baseline, G(PO)MDP form, Fisher estimate on.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Chooses the baseline.
    #[must_use]
    pub fn baseline(mut self, baseline: VanillaBaseline) -> Self {
        self.baseline = baseline;
        self
    }

    /// Chooses the form of Eq. (24).
    #[must_use]
    pub fn form(mut self, form: GpomdpForm) -> Self {
        self.form = form;
        self
    }

    /// Whether to attach the Fisher estimate ⟨T Tᵀ⟩ (default on).
    #[must_use]
    pub fn with_fisher(mut self, on: bool) -> Self {
        self.skip_fisher = !on;
        self
    }

    /// The per-step baselines b_k^h (S×K row-major) of Table 4 line 4.
    fn baselines(&self, batch: &RolloutBatch) -> Vec<f64> {
        let (k, s) = (batch.num_params(), batch.num_steps());
        let mut b = vec![0.0; s * k];
        if self.baseline == VanillaBaseline::None {
            return b;
        }
        // Σ_m c_k² a_k r_k and Σ_m c_k², kept by the batch (push time).
        let num = batch.cumulative_square_reward_sum();
        let den = batch.cumulative_square_sum();
        for ((bv, n), d) in b.iter_mut().zip(num).zip(den) {
            *bv = if *d == 0.0 { 0.0 } else { n / d };
        }
        b
    }
}

impl GradientEstimator for Gpomdp {
    fn kind(&self) -> EstimatorKind {
        EstimatorKind::Gpomdp
    }

    fn min_rollouts(&self, _num_params: usize) -> usize {
        1
    }

    fn estimate(&self, batch: &RolloutBatch) -> Result<Estimate, EstimatorError> {
        if batch.is_empty() {
            return Err(EstimatorError::EmptyBatch);
        }
        let (k, s, m) = (batch.num_params(), batch.num_steps(), batch.len());
        let b = self.baselines(batch);
        let mut g = vec![0.0; k];
        match self.form {
            GpomdpForm::Gpomdp => {
                // Σ_m Σ_l c_l (a_l r_l − b_l) = Σ_l (Σ_m c_l a_l r_l − b_l Σ_m c_l),
                // from the batch's per-step sums (push time): O(S·K).
                let car = batch.cumulative_reward_sum();
                let cs = batch.cumulative_sum();
                for ((ca, c), bl) in car
                    .chunks_exact(k)
                    .zip(cs.chunks_exact(k))
                    .zip(b.chunks_exact(k))
                {
                    for h in 0..k {
                        g[h] += ca[h] - bl[h] * c[h];
                    }
                }
            }
            GpomdpForm::PolicyGradientTheorem => {
                // b̃_k = Σ_{l≥k} b_l (suffix sums), reward-to-go Σ_{l≥k} a_l r_l.
                let mut bt = b.clone();
                for step in (0..s.saturating_sub(1)).rev() {
                    for h in 0..k {
                        bt[step * k + h] += bt[(step + 1) * k + h];
                    }
                }
                for r in 0..m {
                    let psi = batch.scores(r);
                    let ar = batch.weighted_rewards(r);
                    let mut to_go = 0.0;
                    for step in (0..s).rev() {
                        to_go += ar[step];
                        let p = &psi[step * k..(step + 1) * k];
                        let bs = &bt[step * k..(step + 1) * k];
                        for h in 0..k {
                            g[h] += p[h] * (to_go - bs[h]);
                        }
                    }
                }
            }
        }
        let inv_m = 1.0 / m as f64;
        g.iter_mut().for_each(|v| *v *= inv_m);
        let mut est = Estimate::new(g, false);
        if !self.skip_fisher {
            let (f, cond) = episode_fisher(batch)?;
            est.fisher = Some(f);
            est.condition_number = Some(cond);
        }
        est.baselines = b;
        est.num_rollouts = m;
        est.mean_return = batch.mean_return();
        Ok(est)
    }
}
