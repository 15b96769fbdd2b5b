//! The rollout batch: the only input of the likelihood-ratio estimators.

use crate::EstimatorError;

/// M rollouts × S steps × K parameters, in flat storage.
///
/// Each rollout holds, for steps k = 0..S (S = H + 1):
/// - the per-step scores ψ_k = ∇θ log π(u_k | x_k) ∈ R^K (Table 3–6, line 3),
/// - the rewards r_k,
/// - the time-step weights a_k of Eq. (3) (default 1: episodic, undiscounted).
///
/// Values are validated on [`push`](Self::push) (lengths, finiteness). The
/// sufficient statistics every estimator needs are computed **once**, at push
/// time, and kept beside the raw data:
/// - the score sums T = Σ_k ψ_k (Table 3 line 4, Table 5 line 4),
/// - the returns R = Σ_k a_k r_k (Eq. 47),
/// - the cumulative scores c_k = Σ_{l≤k} ψ_l (Table 4, Table 6),
/// - the weighted rewards a_k r_k,
///
/// and, summed over the rollouts pushed so far (so that an estimate costs
/// O(S·K + K²) instead of O(M·S·K²)):
/// - the eligibilities φ_k = Σ_m c_k (Table 6 line 6) and the per-step sums
///   Σ_m c_k a_k r_k, Σ_m c_k², Σ_m c_k² a_k r_k (elementwise; Table 4
///   lines 4 and 6),
/// - the per-step reward sums r̄_k = Σ_m a_k r_k (Table 6 line 7).
///
/// A batch may instead hold finite-difference rollouts, each with a parameter
/// perturbation Δθ (Table 2), via [`push_perturbed`](Self::push_perturbed);
/// the two kinds cannot be mixed.
///
/// # Example
/// ```
/// use motorskill_estimators::RolloutBatch;
/// // K = 2 parameters, S = 3 steps.
/// let mut batch = RolloutBatch::new(2, 3);
/// batch.push(&[1.0, 0.0, 0.5, -1.0, 0.0, 2.0], &[-1.0, -2.0, -3.0], None)?;
/// assert_eq!(batch.len(), 1);
/// assert_eq!(batch.score_sum(0), &[1.5, 1.0]);
/// assert_eq!(batch.returns(), &[-6.0]);
/// # Ok::<(), motorskill_estimators::EstimatorError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutBatch {
    num_params: usize,
    num_steps: usize,
    len: usize,
    scores: Vec<f64>,
    rewards: Vec<f64>,
    weights: Vec<f64>,
    weighted_rewards: Vec<f64>,
    cumulative: Vec<f64>,
    score_sums: Vec<f64>,
    returns: Vec<f64>,
    perturbations: Vec<f64>,
    perturbed: Option<bool>,
    block_returns: Vec<f64>,
    /// Boxed: keeps the batch (and enums holding one) small.
    totals: Box<Totals>,
}

/// Sums over the rollouts of a batch, updated by every successful push.
#[derive(Debug, Clone, PartialEq, Default)]
struct Totals {
    /// Σ_m c_k, S×K row-major.
    cum: Vec<f64>,
    /// Σ_m c_k a_k r_k, S×K row-major.
    cum_ar: Vec<f64>,
    /// Σ_m c_k², S×K row-major (elementwise square).
    cum_sq: Vec<f64>,
    /// Σ_m c_k² a_k r_k, S×K row-major.
    cum_sq_ar: Vec<f64>,
    /// Σ_m a_k r_k, S entries.
    ar: Vec<f64>,
}

impl Totals {
    fn zeroed(&mut self, k: usize, s: usize) {
        for (v, len) in [
            (&mut self.cum, s * k),
            (&mut self.cum_ar, s * k),
            (&mut self.cum_sq, s * k),
            (&mut self.cum_sq_ar, s * k),
            (&mut self.ar, s),
        ] {
            v.clear();
            v.resize(len, 0.0);
        }
    }

    fn clear(&mut self) {
        self.cum.clear();
        self.cum_ar.clear();
        self.cum_sq.clear();
        self.cum_sq_ar.clear();
        self.ar.clear();
    }
}

fn check_finite(what: &'static str, rollout: usize, values: &[f64]) -> Result<(), EstimatorError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(EstimatorError::NonFinite {
            what,
            rollout,
            index,
        }),
        None => Ok(()),
    }
}

fn check_len(what: &'static str, expected: usize, found: usize) -> Result<(), EstimatorError> {
    if expected == found {
        Ok(())
    } else {
        Err(EstimatorError::LengthMismatch {
            what,
            expected,
            found,
        })
    }
}

impl RolloutBatch {
    /// An empty batch for policies with `num_params` parameters (K) and
    /// rollouts of `num_steps` steps (S = H + 1).
    ///
    /// Zero dimensions are accepted here and rejected by the first
    /// [`push`](Self::push) (`EstimatorError::InvalidDimensions`).
    #[must_use]
    pub fn new(num_params: usize, num_steps: usize) -> Self {
        Self {
            num_params,
            num_steps,
            len: 0,
            scores: Vec::new(),
            rewards: Vec::new(),
            weights: Vec::new(),
            weighted_rewards: Vec::new(),
            cumulative: Vec::new(),
            score_sums: Vec::new(),
            returns: Vec::new(),
            perturbations: Vec::new(),
            perturbed: None,
            block_returns: Vec::new(),
            totals: Box::default(),
        }
    }

    /// An empty batch with room for `rollouts` rollouts.
    #[must_use]
    pub fn with_capacity(num_params: usize, num_steps: usize, rollouts: usize) -> Self {
        let mut batch = Self::new(num_params, num_steps);
        let sk = num_params * num_steps;
        batch.scores.reserve(rollouts * sk);
        batch.cumulative.reserve(rollouts * sk);
        batch.rewards.reserve(rollouts * num_steps);
        batch.weights.reserve(rollouts * num_steps);
        batch.weighted_rewards.reserve(rollouts * num_steps);
        batch.score_sums.reserve(rollouts * num_params);
        batch.returns.reserve(rollouts);
        batch
    }

    fn check_dims(&self) -> Result<(), EstimatorError> {
        if self.num_params == 0 || self.num_steps == 0 {
            return Err(EstimatorError::InvalidDimensions {
                num_params: self.num_params,
                num_steps: self.num_steps,
            });
        }
        Ok(())
    }

    /// Appends one exploring rollout.
    ///
    /// `scores` has S·K entries, row-major by step: `scores[k*K + h]` is
    /// ∂/∂θ_h log π(u_k | x_k). `rewards` has S entries; `weights` (the a_k of
    /// Eq. 3) has S entries or is `None` for all ones. On error the batch is
    /// unchanged.
    pub fn push(
        &mut self,
        scores: &[f64],
        rewards: &[f64],
        weights: Option<&[f64]>,
    ) -> Result<(), EstimatorError> {
        self.check_dims()?;
        if self.perturbed == Some(true) {
            return Err(EstimatorError::MixedBatch);
        }
        let (k, s) = (self.num_params, self.num_steps);
        check_len("scores", s * k, scores.len())?;
        check_len("rewards", s, rewards.len())?;
        let rollout = self.len;
        check_finite("scores", rollout, scores)?;
        check_finite("rewards", rollout, rewards)?;
        if let Some(w) = weights {
            check_len("weights", s, w.len())?;
            check_finite("weights", rollout, w)?;
        }
        // Sums of finite values can still overflow; check before committing.
        // A running sum of finite terms that ever overflows stays non-finite,
        // so checking the final sums checks every partial sum.
        let mut sums = vec![0.0; k];
        for step in scores.chunks_exact(k) {
            for (acc, &psi) in sums.iter_mut().zip(step) {
                *acc += psi;
            }
        }
        let mut ret = 0.0;
        for (i, &r) in rewards.iter().enumerate() {
            ret += weights.map_or(1.0, |w| w[i]) * r;
        }
        if !ret.is_finite() || sums.iter().any(|v| !v.is_finite()) {
            return Err(EstimatorError::NonFinite {
                what: "sums of scores or weighted rewards",
                rollout,
                index: 0,
            });
        }
        if self.totals.ar.len() != s {
            self.totals.zeroed(k, s);
        }
        self.cumulative.reserve(s * k);
        self.weighted_rewards.reserve(s);
        let t = &mut *self.totals;
        let mut c = vec![0.0; k];
        for (step, psi) in scores.chunks_exact(k).enumerate() {
            let ar = weights.map_or(1.0, |w| w[step]) * rewards[step];
            self.weighted_rewards.push(ar);
            t.ar[step] += ar;
            let row = step * k..(step + 1) * k;
            let cum = &mut t.cum[row.clone()];
            let cum_ar = &mut t.cum_ar[row.clone()];
            let cum_sq = &mut t.cum_sq[row.clone()];
            let cum_sq_ar = &mut t.cum_sq_ar[row];
            for h in 0..k {
                let ch = c[h] + psi[h];
                c[h] = ch;
                let c2 = ch * ch;
                cum[h] += ch;
                cum_ar[h] += ch * ar;
                cum_sq[h] += c2;
                cum_sq_ar[h] += c2 * ar;
            }
            self.cumulative.extend_from_slice(&c);
        }
        self.scores.extend_from_slice(scores);
        self.rewards.extend_from_slice(rewards);
        match weights {
            Some(w) => self.weights.extend_from_slice(w),
            None => self.weights.extend(std::iter::repeat_n(1.0, s)),
        }
        self.score_sums.extend_from_slice(&sums);
        self.returns.push(ret);
        self.len += 1;
        self.perturbed = Some(false);
        Ok(())
    }

    /// Appends one finite-difference rollout (Table 2): the perturbation Δθ_i
    /// (K entries) it was run with and its rewards (S entries, optional
    /// weights). Its scores are stored as zeros; only `fd` uses such a batch.
    pub fn push_perturbed(
        &mut self,
        perturbation: &[f64],
        rewards: &[f64],
        weights: Option<&[f64]>,
    ) -> Result<(), EstimatorError> {
        self.check_dims()?;
        if self.perturbed == Some(false) {
            return Err(EstimatorError::MixedBatch);
        }
        check_len("perturbation", self.num_params, perturbation.len())?;
        check_finite("perturbation", self.len, perturbation)?;
        let zeros = vec![0.0; self.num_params * self.num_steps];
        self.perturbed = None;
        let result = self.push(&zeros, rewards, weights);
        match result {
            Ok(()) => {
                self.perturbations.extend_from_slice(perturbation);
                self.perturbed = Some(true);
                Ok(())
            }
            Err(e) => {
                self.perturbed = if self.len == 0 { None } else { Some(true) };
                Err(e)
            }
        }
    }

    /// Appends the per-block returns of the latest rollout: one return per
    /// block of a block-diagonal Fisher matrix, e.g. the per-DOF returns R_j
    /// of Eq. 53 (Section 5.2). A batch either carries them for every rollout
    /// or for none; [`Enac`](crate::Enac) with
    /// [`block_diagonal`](crate::Enac::block_diagonal) then fits each block to
    /// its own return. Values must be finite; on error the batch is unchanged.
    pub fn push_block_returns(&mut self, values: &[f64]) -> Result<(), EstimatorError> {
        if self.len == 0 {
            return Err(EstimatorError::EmptyBatch);
        }
        check_finite("block returns", self.len - 1, values)?;
        if !self.block_returns.is_empty() {
            let per = self.block_returns.len() / (self.len - 1).max(1);
            if self.len == 1 || per != values.len() {
                return Err(EstimatorError::LengthMismatch {
                    what: "block returns",
                    expected: if self.len == 1 { 0 } else { per },
                    found: values.len(),
                });
            }
        }
        self.block_returns.extend_from_slice(values);
        Ok(())
    }

    /// Per-block returns, rollout-major (`[m * B + b]`); empty when the
    /// rollouts carry none (see [`push_block_returns`](Self::push_block_returns)).
    #[must_use]
    pub fn block_returns(&self) -> &[f64] {
        &self.block_returns
    }

    /// Number of rollouts M.
    #[must_use]
    pub fn len(&self) -> usize {
        self.len
    }

    /// True if the batch holds no rollout.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of policy parameters K.
    #[must_use]
    pub fn num_params(&self) -> usize {
        self.num_params
    }

    /// Number of steps per rollout S = H + 1.
    #[must_use]
    pub fn num_steps(&self) -> usize {
        self.num_steps
    }

    /// True if the batch holds finite-difference rollouts (see
    /// [`push_perturbed`](Self::push_perturbed)).
    #[must_use]
    pub fn is_perturbed(&self) -> bool {
        self.perturbed == Some(true)
    }

    /// Removes all rollouts, keeping the allocated capacity.
    pub fn clear(&mut self) {
        self.len = 0;
        self.scores.clear();
        self.rewards.clear();
        self.weights.clear();
        self.weighted_rewards.clear();
        self.cumulative.clear();
        self.score_sums.clear();
        self.returns.clear();
        self.perturbations.clear();
        self.perturbed = None;
        self.block_returns.clear();
        self.totals.clear();
    }

    /// Scores of rollout `m` (S·K, row-major by step). Panics if `m >= len()`.
    #[must_use]
    pub fn scores(&self, m: usize) -> &[f64] {
        let sk = self.num_params * self.num_steps;
        &self.scores[m * sk..(m + 1) * sk]
    }

    /// Rewards r_k of rollout `m` (S entries). Panics if `m >= len()`.
    #[must_use]
    pub fn rewards(&self, m: usize) -> &[f64] {
        &self.rewards[m * self.num_steps..(m + 1) * self.num_steps]
    }

    /// Weights a_k of rollout `m` (S entries). Panics if `m >= len()`.
    #[must_use]
    pub fn weights(&self, m: usize) -> &[f64] {
        &self.weights[m * self.num_steps..(m + 1) * self.num_steps]
    }

    /// Weighted rewards a_k r_k of rollout `m`. Panics if `m >= len()`.
    #[must_use]
    pub fn weighted_rewards(&self, m: usize) -> &[f64] {
        &self.weighted_rewards[m * self.num_steps..(m + 1) * self.num_steps]
    }

    /// Cumulative scores c_k = Σ_{l≤k} ψ_l of rollout `m` (S·K, row-major by
    /// step). Panics if `m >= len()`.
    #[must_use]
    pub fn cumulative_scores(&self, m: usize) -> &[f64] {
        let sk = self.num_params * self.num_steps;
        &self.cumulative[m * sk..(m + 1) * sk]
    }

    /// Score sum T = Σ_k ψ_k of rollout `m` (K entries). Panics if `m >= len()`.
    #[must_use]
    pub fn score_sum(&self, m: usize) -> &[f64] {
        &self.score_sums[m * self.num_params..(m + 1) * self.num_params]
    }

    /// All score sums, M×K row-major.
    #[must_use]
    pub fn score_sums(&self) -> &[f64] {
        &self.score_sums
    }

    /// The returns R_m = Σ_k a_k r_k of all rollouts (Eq. 47).
    #[must_use]
    pub fn returns(&self) -> &[f64] {
        &self.returns
    }

    /// Mean return over the batch (0 for an empty batch).
    #[must_use]
    pub fn mean_return(&self) -> f64 {
        if self.len == 0 {
            0.0
        } else {
            self.returns.iter().sum::<f64>() / self.len as f64
        }
    }

    /// All perturbations Δθ_i of a finite-difference batch, M×K row-major
    /// (empty for an exploring batch).
    #[must_use]
    pub fn perturbations(&self) -> &[f64] {
        &self.perturbations
    }

    /// Σ_m Σ_k c_k ψ_kᵀ over the batch (Table 6 line 4), K×K column-major.
    /// Computed on demand (K²·S per rollout), as only `enac-tv` needs it;
    /// rollout by rollout in push order.
    pub(crate) fn tv_fisher_sum(&self) -> Vec<f64> {
        let (k, s) = (self.num_params, self.num_steps);
        let mut f = vec![0.0; k * k];
        for m in 0..self.len {
            let rows = m * s * k..(m + 1) * s * k;
            crate::linalg::gemm_abt(
                &mut f,
                k,
                k,
                s,
                &self.cumulative[rows.clone()],
                &self.scores[rows],
                k,
                true,
            );
        }
        f
    }

    /// Σ_m c_k over the batch (the φ_k of Table 6 line 6), S×K row-major.
    pub(crate) fn cumulative_sum(&self) -> &[f64] {
        &self.totals.cum
    }

    /// Σ_m c_k a_k r_k over the batch, S×K row-major.
    pub(crate) fn cumulative_reward_sum(&self) -> &[f64] {
        &self.totals.cum_ar
    }

    /// Σ_m c_k² over the batch (elementwise), S×K row-major.
    pub(crate) fn cumulative_square_sum(&self) -> &[f64] {
        &self.totals.cum_sq
    }

    /// Σ_m c_k² a_k r_k over the batch (elementwise), S×K row-major.
    pub(crate) fn cumulative_square_reward_sum(&self) -> &[f64] {
        &self.totals.cum_sq_ar
    }

    /// Σ_m a_k r_k over the batch (the r̄_k of Table 6 line 7), S entries.
    pub(crate) fn weighted_reward_sum(&self) -> &[f64] {
        &self.totals.ar
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_validates_lengths_and_values() {
        let mut b = RolloutBatch::new(2, 2);
        assert_eq!(
            b.push(&[0.0; 3], &[0.0; 2], None),
            Err(EstimatorError::LengthMismatch {
                what: "scores",
                expected: 4,
                found: 3
            })
        );
        assert_eq!(
            b.push(&[0.0; 4], &[0.0; 3], None),
            Err(EstimatorError::LengthMismatch {
                what: "rewards",
                expected: 2,
                found: 3
            })
        );
        assert_eq!(
            b.push(&[0.0, 0.0, f64::NAN, 0.0], &[0.0; 2], None),
            Err(EstimatorError::NonFinite {
                what: "scores",
                rollout: 0,
                index: 2
            })
        );
        assert_eq!(
            b.push(&[0.0; 4], &[0.0; 2], Some(&[1.0, f64::INFINITY])),
            Err(EstimatorError::NonFinite {
                what: "weights",
                rollout: 0,
                index: 1
            })
        );
        assert!(
            b.push(&[f64::MAX, 0.0, f64::MAX, 0.0], &[0.0; 2], None)
                .is_err()
        );
        assert!(b.is_empty());
        b.push(&[1.0, 2.0, 3.0, 4.0], &[1.0, 2.0], Some(&[1.0, 0.5]))
            .unwrap();
        assert_eq!(b.score_sum(0), &[4.0, 6.0]);
        assert_eq!(b.cumulative_scores(0), &[1.0, 2.0, 4.0, 6.0]);
        assert_eq!(b.returns(), &[2.0]);
        assert_eq!(b.weighted_rewards(0), &[1.0, 1.0]);
        assert_eq!(
            b.push_perturbed(&[0.0, 0.0], &[0.0; 2], None),
            Err(EstimatorError::MixedBatch)
        );
        b.clear();
        assert!(b.is_empty());
        b.push_perturbed(&[0.1, 0.0], &[1.0, 1.0], None).unwrap();
        assert!(b.is_perturbed());
        assert_eq!(b.perturbations(), &[0.1, 0.0]);
    }

    #[test]
    fn zero_dimensions_are_rejected() {
        let mut b = RolloutBatch::new(0, 3);
        assert!(matches!(
            b.push(&[], &[0.0; 3], None),
            Err(EstimatorError::InvalidDimensions { .. })
        ));
    }
}
