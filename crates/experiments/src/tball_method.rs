//! The T-ball learner (Section 5.2): eNAC (Table 5) with a block-diagonal
//! Fisher matrix, one block per DOF fitted to its own return (Eq. 53), and a
//! KL-bounded step (Eq. 35) that shrinks as the estimate's noise dominates.
//!
//! # Why the step shrinks
//! With the plain KL rule every update moves θ by the same ½ΔθᵀFΔθ = ε,
//! whatever the estimate is worth. Near the best swing the true natural
//! gradient is small and ŵ is mostly noise, so θ keeps moving by a full KL
//! step in a random direction and the distance wanders. Each block's
//! regression of Eq. 45, R_i = J0 + T_iᵀw + residual (T_i the block's score
//! sums, M rollouts, n = 10 weights), tells how much of ŵ the noise
//! explains: with centred score sums T̃_i, A = Σ_i T̃_iT̃_iᵀ and residual
//! variance s²,
//!
//! z = ŵᵀAŵ / (n s²)
//!
//! is the regression's F statistic (≈ 1 for pure noise, ≫ 1 for a clean
//! gradient; Cov ŵ = s²A⁻¹). The step of block b is the KL step's times
//! the positive-part James–Stein factor c_b = (1 − 1/z_b)₊ (estimated
//! signal over signal plus noise), so ½ΔθᵀFΔθ ≤ ε and a noise-dominated
//! update barely moves. s² is pooled over the recent updates (exponential
//! weights [`S2_MEMORY`]) because one batch of M = 15 leaves
//! M − n − 1 = 4 degrees of freedom.
//!
//! Optionally ([`TballEnac::growth`]) the batch doubles after an update with
//! a median z below a threshold, up to a largest batch.
//!
//! # Duplication (to resolve with `learn::schedule`)
//! This is `PolicyGradient` with a block-diagonal [`Enac`], the KL step and
//! `SnrStep::JamesStein` (crates/estimators/src/learn/schedule.rs) over
//! again, with two differences that keep it here for now: z and the
//! factor (1 − 1/z)₊ are computed per DOF block (the schedule's z is one
//! statistic of the whole regression), and s² is pooled over updates with
//! the weight [`S2_MEMORY`]. Once the schedule can shrink block by block
//! (per-block z, pooled s²), `--method enac --step kl` can be
//! `PolicyGradient::new(Enac::new().block_diagonal(..), ..).snr_step(..)`
//! and this file can go; the T-ball summary of `tball --method enac
//! --seeds 10` (median 4.49 m, worst 3.70 m, BENCHMARKS.md §2.1) is the
//! check that the move changes nothing.

use motorskill_estimators::learn::{Batch, InvalidOption, Method, Problem, Request, Update};
use motorskill_estimators::{Enac, EstimatorError, GradientEstimator, RolloutBatch, StepRule};
use motorskill_primitives::exploration::Exploration;
use rand_chacha::ChaCha8Rng;

/// Weight of the past in each block's pooled residual variance (per update).
pub const S2_MEMORY: f64 = 0.7;

/// How the KL step of each block is scaled by its estimate's noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StepShrink {
    /// The plain KL step of Eq. 35 (every update moves by ε).
    None,
    /// The KL step times (1 − 1/z)₊ per block (the default).
    #[default]
    Snr,
}

/// Batch growth: after an update whose median block statistic z falls below
/// `threshold`, the next batch has twice the rollouts, at most `max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Growth {
    /// Double when the median z is below this.
    pub threshold: f64,
    /// Largest batch.
    pub max: usize,
}

/// eNAC with a block-diagonal Fisher matrix and a noise-aware KL step (see
/// the module docs).
#[derive(Debug, Clone)]
pub struct TballEnac {
    estimator: Enac,
    blocks: Vec<usize>,
    exploration: Exploration,
    epsilon: f64,
    shrink: StepShrink,
    growth: Option<Growth>,
    rollouts: usize,
    next_rollouts: usize,
    /// Per block: exponential sums of residual sums of squares and of their
    /// degrees of freedom.
    rss: Vec<f64>,
    dof: Vec<f64>,
    /// Statistic z and factor c of each block at the last update.
    last_z: Vec<f64>,
    last_c: Vec<f64>,
}

impl TballEnac {
    /// eNAC on `blocks` (one per DOF) exploring with `exploration`, M
    /// rollouts per update and KL bound `epsilon`, with the SNR-shrunk step.
    #[must_use]
    pub fn new(
        blocks: Vec<usize>,
        exploration: Exploration,
        rollouts: usize,
        epsilon: f64,
    ) -> Self {
        let nb = blocks.len();
        Self {
            estimator: Enac::new().block_diagonal(blocks.clone()),
            blocks,
            exploration,
            epsilon,
            shrink: StepShrink::Snr,
            growth: None,
            rollouts,
            next_rollouts: rollouts,
            rss: vec![0.0; nb],
            dof: vec![0.0; nb],
            last_z: vec![f64::NAN; nb],
            last_c: vec![1.0; nb],
        }
    }

    /// How the step shrinks with the noise.
    #[must_use]
    pub fn shrink(mut self, shrink: StepShrink) -> Self {
        self.shrink = shrink;
        self
    }

    /// Batch growth.
    #[must_use]
    pub fn growth(mut self, growth: Option<Growth>) -> Self {
        self.growth = growth;
        self
    }

    /// The statistic z of each block at the last update.
    pub fn last_z(&self) -> &[f64] {
        &self.last_z
    }

    /// The step factor c of each block at the last update.
    pub fn last_factors(&self) -> &[f64] {
        &self.last_c
    }

    /// M of the next update.
    pub fn next_rollouts(&self) -> usize {
        self.next_rollouts
    }

    /// Pools block `b`'s residuals and returns its statistic z.
    fn block_z(
        &mut self,
        b: usize,
        batch: &RolloutBatch,
        off: usize,
        w: &[f64],
        j0: f64,
        returns: &[f64],
    ) -> f64 {
        let k = batch.num_params();
        let n = w.len();
        let m = batch.len();
        let sums = batch.score_sums();
        let mut tbar = vec![0.0; n];
        for i in 0..m {
            for (t, s) in tbar.iter_mut().zip(&sums[i * k + off..i * k + off + n]) {
                *t += s / m as f64;
            }
        }
        let (mut rss, mut explained) = (0.0, 0.0);
        for (i, &r) in returns.iter().enumerate() {
            let t = &sums[i * k + off..i * k + off + n];
            let fit: f64 = t.iter().zip(w).map(|(t, w)| t * w).sum();
            let centred: f64 = t
                .iter()
                .zip(&tbar)
                .zip(w)
                .map(|((t, b), w)| (t - b) * w)
                .sum();
            rss += (r - j0 - fit).powi(2);
            explained += centred * centred;
        }
        self.rss[b] = S2_MEMORY * self.rss[b] + rss;
        self.dof[b] = S2_MEMORY * self.dof[b] + m.saturating_sub(n + 1) as f64;
        let s2 = self.rss[b] / self.dof[b];
        if !(s2.is_finite() && s2 > 0.0) {
            return f64::INFINITY;
        }
        explained / (n as f64 * s2)
    }
}

impl Method for TballEnac {
    fn name(&self) -> String {
        "enac".into()
    }

    fn check(&self, problem: &Problem<'_>) -> Result<(), InvalidOption> {
        let need = self.estimator.min_rollouts(problem.num_params);
        if self.rollouts < need {
            return Err(InvalidOption {
                name: "batch (rollouts per update)",
                reason: format!(
                    "enac needs at least {need} rollouts per update for {} parameters, got {}",
                    problem.num_params, self.rollouts
                ),
            });
        }
        if !(self.epsilon.is_finite() && self.epsilon > 0.0) {
            return Err(InvalidOption {
                name: "step-size",
                reason: format!("KL bound ε must be finite and > 0, got {}", self.epsilon),
            });
        }
        if self.blocks.iter().sum::<usize>() != problem.num_params {
            return Err(InvalidOption {
                name: "blocks",
                reason: format!(
                    "blocks {:?} do not cover {} parameters",
                    self.blocks, problem.num_params
                ),
            });
        }
        if let Some(g) = self.growth
            && !(g.threshold.is_finite() && g.threshold > 0.0 && g.max >= self.rollouts)
        {
            return Err(InvalidOption {
                name: "batch-growth",
                reason: "threshold must be finite and > 0 and the largest batch at least --batch"
                    .into(),
            });
        }
        Ok(())
    }

    fn request(
        &mut self,
        _theta: &[f64],
        _rng: &mut ChaCha8Rng,
    ) -> Result<Request, EstimatorError> {
        Ok(Request::Explore {
            exploration: self.exploration,
            rollouts: self.next_rollouts,
        })
    }

    fn update(&mut self, _theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError> {
        let Batch::Explored(batch) = batch else {
            return Err(EstimatorError::WrongBatch {
                expected: "explored",
            });
        };
        let estimate = self.estimator.estimate(batch)?;
        let mut delta = StepRule::NaturalKl {
            epsilon: self.epsilon,
        }
        .step(&estimate)?;
        let nb = self.blocks.len();
        let m = batch.len();
        let block_returns = batch.block_returns();
        let mut off = 0;
        for b in 0..nb {
            let n = self.blocks[b];
            let returns: Vec<f64> = if block_returns.len() == m * nb {
                (0..m).map(|i| block_returns[i * nb + b]).collect()
            } else {
                batch.returns().to_vec()
            };
            let j0 = estimate.baselines.get(b).copied().unwrap_or(0.0);
            let w = estimate.gradient[off..off + n].to_vec();
            let z = self.block_z(b, batch, off, &w, j0, &returns);
            let c = match self.shrink {
                StepShrink::None => 1.0,
                StepShrink::Snr if z.is_finite() => (1.0 - 1.0 / z).max(0.0),
                StepShrink::Snr => 1.0,
            };
            for d in &mut delta[off..off + n] {
                *d *= c;
            }
            self.last_z[b] = z;
            self.last_c[b] = c;
            off += n;
        }
        if let Some(g) = self.growth {
            let mut zs = self.last_z.clone();
            zs.sort_by(f64::total_cmp);
            if zs[zs.len() / 2] < g.threshold {
                self.next_rollouts = (2 * self.next_rollouts).min(g.max);
            }
        }
        Ok(Update {
            delta,
            gradient_norm: estimate.gradient.iter().map(|g| g * g).sum::<f64>().sqrt(),
        })
    }
}
