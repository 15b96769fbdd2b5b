//! The paper's likelihood-ratio methods on the loop: REINFORCE (Table 3),
//! G(PO)MDP (Table 4) and eNAC (Tables 5 and 6), each an estimator with an
//! update rule (Table 1) and exploration on the actions (Eq. 10).

use motorskill_primitives::exploration::Exploration;
use rand_chacha::ChaCha8Rng;

use super::method::{Batch, InvalidOption, Method, Problem, Request, Update};
use super::schedule::{
    BatchGrowth, FisherShrinkage, Fit, Reuse, Schedule, ScheduleState, Shrink, SigmaAnneal,
    SnrStep, Stored, Trigger, all_action_terms, fit, importance_weights,
};
use crate::{EstimatorError, EstimatorKind, Fisher, GradientEstimator, StepRule};

/// A likelihood-ratio policy-gradient method: each update explores M
/// rollouts at θ with noise on the accelerations (Eq. 10), estimates the
/// gradient with `E`, and steps θ by the [`StepRule`] (Table 1).
///
/// For tasks with per-DOF rewards (the T-ball, Section 5.2) give the eNAC
/// estimator its blocks ([`Enac::block_diagonal`](crate::Enac::block_diagonal)):
/// the per-block returns travel in the batch and each block of the natural
/// gradient is fitted to its own return.
///
/// # Example
/// ```
/// use motorskill_estimators::learn::PolicyGradient;
/// use motorskill_estimators::{Enac, StepRule};
/// use motorskill_primitives::exploration::Exploration;
///
/// let enac = PolicyGradient::new(Enac::new(), Exploration::white(0.3).unwrap())
///     .rollouts(15)
///     .step(StepRule::Fixed { alpha: 1.0 });
/// assert_eq!(enac.rollouts_per_update(), 15);
/// ```
///
/// # Convergence options (eNAC)
/// Off by default (then every update is Table 5's plain estimate and the
/// step rule of Table 1, bit for bit); each reads the statistic z of the
/// update's regression (see [`BatchGrowth`]'s module docs):
/// [`batch_growth`](Self::batch_growth) grows M when the noise dominates,
/// [`snr_step`](Self::snr_step) shrinks the step by the signal-to-noise
/// ratio, [`reuse`](Self::reuse) adds the recent batches with importance
/// weights, [`sigma_anneal`](Self::sigma_anneal) shrinks the exploration,
/// [`fisher_shrinkage`](Self::fisher_shrinkage) solves the regression with
/// its Fisher matrix shrunk towards the all-action estimate (the option that
/// reaches gap 1e-3 on DMP reach in a median 1 455 rollouts against plain
/// eNAC's 6 090, BENCHMARKS.md §1.2).
/// ```
/// use motorskill_estimators::learn::{BatchGrowth, PolicyGradient, SnrStep, Trigger};
/// use motorskill_estimators::{Enac, StepRule};
/// use motorskill_primitives::exploration::Exploration;
///
/// let enac = PolicyGradient::new(Enac::new(), Exploration::white(0.3).unwrap())
///     .rollouts(15)
///     .step(StepRule::Fixed { alpha: 1.0 })
///     .batch_growth(BatchGrowth::doubling(Trigger::Pflug(5), 240))
///     .snr_step(SnrStep::JamesStein);
/// assert_eq!(enac.rollouts_per_update(), 15);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyGradient<E> {
    estimator: E,
    exploration: Exploration,
    step: StepRule,
    rollouts: usize,
    schedule: Schedule,
    state: ScheduleState,
    /// M and exploration of the next batch (they move with growth and annealing).
    next_rollouts: usize,
    next_exploration: Exploration,
    /// Per-DOF blocks of θ whose statistics the options read one by one.
    blocks: Option<Vec<usize>>,
}

impl<E: GradientEstimator> PolicyGradient<E> {
    /// `estimator` with exploration `exploration`, M = 15 rollouts per update
    /// and a fixed step α = 0.1.
    #[must_use]
    pub fn new(estimator: E, exploration: Exploration) -> Self {
        Self {
            estimator,
            exploration,
            step: StepRule::Fixed { alpha: 0.1 },
            rollouts: 15,
            schedule: Schedule::default(),
            state: ScheduleState::default(),
            next_rollouts: 15,
            next_exploration: exploration,
            blocks: None,
        }
    }

    /// Per-DOF blocks of θ (sizes, in order; the task's
    /// [`Task::blocks`](super::Task::blocks)): the convergence options read
    /// one statistic z_b per block, each block's regression of Eq. 45 fitted
    /// to its own return where the batch carries per-block returns (the
    /// T-ball, Eq. 53), with one pooled s² per block. The SNR step shrinks
    /// each block by its own factor c(z_b); batch growth and annealing fire
    /// on the median z_b. Give the estimator the same blocks
    /// ([`Enac::block_diagonal`](crate::Enac::block_diagonal)).
    #[must_use]
    pub fn blocks(mut self, blocks: Vec<usize>) -> Self {
        self.blocks = Some(blocks);
        self
    }

    /// Rollouts per update M (the first batch's with [`batch_growth`](Self::batch_growth)).
    #[must_use]
    pub fn rollouts(mut self, m: usize) -> Self {
        self.rollouts = m;
        self.next_rollouts = m;
        self
    }

    /// Growing batch ([`BatchGrowth`]): M_{t+1} = min(max, factor·M_t)
    /// after an update with z_t < threshold.
    #[must_use]
    pub fn batch_growth(mut self, growth: BatchGrowth) -> Self {
        self.schedule.growth = Some(growth);
        self
    }

    /// Step shrunk by the signal-to-noise ratio ([`SnrStep`]): Δθ = c(z)·Δθ_rule,
    /// Δθ_rule the step of Eq. 11 or Eqs. 32–35.
    #[must_use]
    pub fn snr_step(mut self, rule: SnrStep) -> Self {
        self.schedule.snr_step = Some(rule);
        self
    }

    /// Reuse of recent batches in the regression of Eq. 45 ([`Reuse`]).
    #[must_use]
    pub fn reuse(mut self, reuse: Reuse) -> Self {
        self.schedule.reuse = Some(reuse);
        self
    }

    /// The regression's Fisher matrix shrunk towards the all-action Fisher
    /// estimate Σ_i Σ_k ψ_kψ_kᵀ (Eqs. 33, 38): w = ((1 − λ)F̃ + λΦ)⁻¹g̃ in
    /// place of Table 5's w = F̃⁻¹g̃ ([`FisherShrinkage`]); eNAC (Table 5) only.
    ///
    /// ```
    /// use motorskill_estimators::learn::{FisherShrinkage, PolicyGradient};
    /// use motorskill_estimators::{Enac, StepRule};
    /// use motorskill_primitives::exploration::Exploration;
    ///
    /// let enac = PolicyGradient::new(Enac::new(), Exploration::white(0.3).unwrap())
    ///     .rollouts(15)
    ///     .step(StepRule::Fixed { alpha: 1.0 })
    ///     .fisher_shrinkage(FisherShrinkage { lambda: 0.3 });
    /// assert_eq!(enac.rollouts_per_update(), 15);
    /// ```
    #[must_use]
    pub fn fisher_shrinkage(mut self, shrinkage: FisherShrinkage) -> Self {
        self.schedule.shrinkage = Some(shrinkage);
        self
    }

    /// Exploration annealing ([`SigmaAnneal`]).
    #[must_use]
    pub fn sigma_anneal(mut self, anneal: SigmaAnneal) -> Self {
        self.schedule.anneal = Some(anneal);
        self
    }

    /// Rollouts the next update asks for (moves with [`batch_growth`](Self::batch_growth)).
    #[must_use]
    pub fn next_rollouts(&self) -> usize {
        self.next_rollouts
    }

    /// Exploration σ of the next update (moves with [`sigma_anneal`](Self::sigma_anneal)).
    #[must_use]
    pub fn next_sigma(&self) -> f64 {
        self.next_exploration.sigma()
    }

    /// The update rule.
    #[must_use]
    pub fn step(mut self, step: StepRule) -> Self {
        self.step = step;
        self
    }

    /// Rollouts per update M.
    #[must_use]
    pub fn rollouts_per_update(&self) -> usize {
        self.rollouts
    }

    /// The estimator.
    pub fn estimator(&self) -> &E {
        &self.estimator
    }
}

impl<E: GradientEstimator + Send> Method for PolicyGradient<E> {
    fn name(&self) -> String {
        self.estimator.kind().name().to_string()
    }

    fn check(&self, problem: &Problem<'_>) -> Result<(), InvalidOption> {
        check_rollouts(
            &self.name(),
            self.rollouts,
            self.estimator.min_rollouts(problem.num_params),
            problem.num_params,
        )?;
        check_step(&self.step)?;
        self.check_schedule(problem)?;
        self.estimator
            .check_options(problem.num_steps)
            .map_err(option_error)
    }

    fn request(
        &mut self,
        _theta: &[f64],
        _rng: &mut ChaCha8Rng,
    ) -> Result<Request, EstimatorError> {
        Ok(Request::Explore {
            exploration: self.next_exploration,
            rollouts: self.next_rollouts,
        })
    }

    fn update(&mut self, theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError> {
        let Batch::Explored(batch) = batch else {
            return Err(EstimatorError::WrongBatch {
                expected: "explored",
            });
        };
        if self.schedule.is_off() {
            let estimate = self.estimator.estimate(batch)?;
            let delta = self.step.step(&estimate)?;
            return Ok(Update {
                delta,
                gradient_norm: crate::linalg::norm2(&estimate.gradient),
            });
        }
        self.scheduled_update(theta, batch)
    }
}

impl<E: GradientEstimator> PolicyGradient<E> {
    fn check_schedule(&self, problem: &Problem<'_>) -> Result<(), InvalidOption> {
        if self.schedule.is_off() {
            return Ok(());
        }
        self.schedule.check()?;
        let kind = self.estimator.kind();
        let pflug = [
            self.schedule.growth.map(|g| g.trigger),
            self.schedule.anneal.map(|a| a.trigger),
        ]
        .into_iter()
        .flatten()
        .any(|t| matches!(t, Trigger::Pflug(_)));
        let blocked = problem.blocks.is_some() || self.blocks.is_some();
        let reason = if !kind.is_natural() {
            Some("the convergence options need a natural-gradient estimator (enac, enac-tv)")
        } else if problem.blocks.is_some() && self.blocks.as_deref() != problem.blocks {
            Some("the convergence options on a task with per-DOF blocks need the same blocks")
        } else if blocked
            && (self.schedule.reuse.is_some() || self.schedule.shrinkage.is_some() || pflug)
        {
            Some("reuse, fisher shrinkage and Pflug's test need a task without per-DOF blocks")
        } else if self
            .blocks
            .as_ref()
            .is_some_and(|b| b.iter().sum::<usize>() != problem.num_params)
        {
            Some("the blocks do not cover the parameters")
        } else if self.schedule.reuse.is_some() && kind != EstimatorKind::Enac {
            Some("reuse needs the constant-baseline eNAC (Table 5)")
        } else if self.schedule.shrinkage.is_some() && kind != EstimatorKind::Enac {
            Some("fisher shrinkage needs the constant-baseline eNAC (Table 5)")
        } else {
            None
        };
        match reason {
            Some(r) => Err(InvalidOption {
                name: "enac options",
                reason: r.into(),
            }),
            None => Ok(()),
        }
    }

    /// An update with the convergence options: direction, statistic z,
    /// shrunk step, then the next batch's M and σ.
    fn scheduled_update(
        &mut self,
        theta: &[f64],
        batch: &crate::RolloutBatch,
    ) -> Result<Update, EstimatorError> {
        let k = batch.num_params();
        let sigma = self.next_exploration.sigma();
        let ones = vec![1.0; batch.len()];
        let shrinkage = self.schedule.shrinkage;
        let terms = if shrinkage.is_some() {
            all_action_terms(batch)
        } else {
            Vec::new()
        };
        let (gradient, fisher, fitted) = if let Some(reuse) = self.schedule.reuse {
            let mut parts: Vec<(&[f64], &[f64], Vec<f64>)> =
                vec![(batch.score_sums(), batch.returns(), ones)];
            let mut part_terms: Vec<&[f64]> = vec![&terms];
            for old in self.state.history.iter().rev().take(reuse.batches - 1) {
                if old.sigma != sigma {
                    continue;
                }
                let weights = if reuse.importance {
                    importance_weights(&old.sums, k, theta, &old.theta)
                } else {
                    vec![1.0; old.returns.len()]
                };
                parts.push((&old.sums, &old.returns, weights));
                part_terms.push(&old.fisher_terms);
            }
            let shrink = shrinkage.map(|s| Shrink {
                lambda: s.lambda,
                terms: part_terms,
            });
            let fitted = fit(&parts, k, shrink.as_ref())?;
            let fisher = Fisher::new(k, fitted.fisher.clone())?;
            (fitted.w.clone(), Some(fisher), vec![fitted])
        } else if let Some(s) = shrinkage {
            let shrink = Shrink {
                lambda: s.lambda,
                terms: vec![&terms],
            };
            let fitted = fit(
                &[(batch.score_sums(), batch.returns(), ones)],
                k,
                Some(&shrink),
            )?;
            let fisher = Fisher::new(k, fitted.fisher.clone())?;
            (fitted.w.clone(), Some(fisher), vec![fitted])
        } else {
            let estimate = self.estimator.estimate(batch)?;
            (estimate.gradient, estimate.fisher, self.block_fits(batch)?)
        };
        let sizes = self.block_sizes(k);
        let zs: Vec<f64> = fitted
            .iter()
            .zip(&sizes)
            .enumerate()
            .map(|(b, (f, &n))| self.state.observe(b, f, n))
            .collect();
        let z = median(&zs);
        self.state.last_z = z;
        let mut delta = self.step.step_direction(&gradient, fisher.as_ref())?;
        if let Some(rule) = self.schedule.snr_step {
            let mut off = 0;
            for (&n, &zb) in sizes.iter().zip(&zs) {
                let c = rule.factor(zb);
                for d in &mut delta[off..off + n] {
                    *d *= c;
                }
                off += n;
            }
        }
        if let Some(reuse) = self.schedule.reuse {
            self.state.history.push_back(Stored {
                theta: theta.to_vec(),
                sigma,
                sums: batch.score_sums().to_vec(),
                returns: batch.returns().to_vec(),
                fisher_terms: terms,
            });
            while self.state.history.len() > reuse.batches - 1 {
                self.state.history.pop_front();
            }
        }
        if let [whole] = fitted.as_slice() {
            self.state.track(&gradient, &whole.fisher);
        }
        self.schedule_next(sigma, z)?;
        Ok(Update {
            delta,
            gradient_norm: crate::linalg::norm2(&gradient),
        })
    }

    /// The next batch's M and σ (batch growth and σ annealing), from the
    /// update's statistic `z` and this batch's σ.
    fn schedule_next(&mut self, sigma: f64, z: f64) -> Result<(), EstimatorError> {
        // Pflug's test resets when it fires: ask it once per update.
        let fired = [
            self.schedule.growth.map(|g| g.trigger),
            self.schedule.anneal.map(|a| a.trigger),
        ]
        .map(|t| t.is_some_and(|t| self.state.fires(t, z)));
        if let Some(g) = self.schedule.growth
            && fired[0]
        {
            self.next_rollouts = (self.next_rollouts * g.factor)
                .min(g.max)
                .max(self.next_rollouts);
        }
        if let Some(a) = self.schedule.anneal
            && fired[1]
        {
            let s = (sigma * a.factor).max(a.min).min(sigma);
            if s != sigma {
                let rho = self.next_exploration.rho();
                self.next_exploration = if rho == 0.0 {
                    Exploration::white(s)
                } else {
                    Exploration::ar1(s, rho)
                }
                .map_err(|_| EstimatorError::InvalidParameter {
                    name: "annealed sigma",
                    value: s,
                    reason: "must be finite and > 0",
                })?;
            }
        }
        Ok(())
    }
}

impl<E> PolicyGradient<E> {
    /// The block sizes (one block of all K without blocks).
    fn block_sizes(&self, k: usize) -> Vec<usize> {
        self.blocks.clone().unwrap_or_else(|| vec![k])
    }

    /// The regression of Eq. 45 of each block: its columns of the score
    /// sums against its own return (the batch's per-block returns where it
    /// has them, else the total return).
    fn block_fits(&self, batch: &crate::RolloutBatch) -> Result<Vec<Fit>, EstimatorError> {
        let k = batch.num_params();
        let m = batch.len();
        let ones = vec![1.0; m];
        let sizes = self.block_sizes(k);
        if sizes.len() == 1 {
            return Ok(vec![fit(
                &[(batch.score_sums(), batch.returns(), ones)],
                k,
                None,
            )?]);
        }
        let nb = sizes.len();
        let block_returns = batch.block_returns();
        let sums = batch.score_sums();
        let mut out = Vec::with_capacity(nb);
        let mut off = 0;
        for (b, &n) in sizes.iter().enumerate() {
            let block_sums: Vec<f64> = (0..m)
                .flat_map(|i| sums[i * k + off..i * k + off + n].iter().copied())
                .collect();
            let returns: Vec<f64> = if block_returns.len() == m * nb {
                (0..m).map(|i| block_returns[i * nb + b]).collect()
            } else {
                batch.returns().to_vec()
            };
            out.push(fit(&[(&block_sums, &returns, ones.clone())], n, None)?);
            off += n;
        }
        Ok(out)
    }
}

/// The median of the block statistics (the upper one of an even count).
fn median(zs: &[f64]) -> f64 {
    let mut v = zs.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `m` rollouts per update against the `need` of a method named `name`.
pub(super) fn check_rollouts(
    name: &str,
    m: usize,
    need: usize,
    num_params: usize,
) -> Result<(), InvalidOption> {
    if m == 0 {
        return Err(InvalidOption {
            name: "batch (rollouts per update)",
            reason: "must be at least 1".into(),
        });
    }
    if m < need {
        return Err(InvalidOption {
            name: "batch (rollouts per update)",
            reason: format!(
                "{name} needs at least {need} rollouts per update for {num_params} parameters, got {m}"
            ),
        });
    }
    Ok(())
}

/// A step rule whose parameters are valid (the KL rule may still lack a
/// Fisher matrix here; the estimate brings it).
pub(super) fn check_step(step: &StepRule) -> Result<(), InvalidOption> {
    match step.step_direction(&[0.0], None) {
        Err(e) if !matches!(e, EstimatorError::MissingFisher) => Err(InvalidOption {
            name: "step",
            reason: e.to_string(),
        }),
        _ => Ok(()),
    }
}

/// An estimator's option error under the option's command-line name.
pub(super) fn option_error(e: EstimatorError) -> InvalidOption {
    let name = match e {
        EstimatorError::InvalidParameter {
            name: "time segments",
            ..
        } => "tv-segments",
        EstimatorError::InvalidParameter {
            name: "max_condition",
            ..
        } => "max-condition",
        _ => "regularization",
    };
    InvalidOption {
        name,
        reason: e.to_string(),
    }
}
