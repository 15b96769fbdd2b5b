//! Every learning method on the T-ball (`motorskill tball --method M`): which
//! options each takes, its defaults for the 70 DMP weights of the arm, and the
//! method it builds.
//!
//! # Exploration in parameter space: per-DOF scales
//! The parameter-space methods (fd, cmaes, pibb, power, pgpe, more) perturb θ, the
//! DMP weights of seven joints. A weight of joint j moves that joint's
//! acceleration by τ²(g_j − q0_j)·ψ_i(x)v, so one σ0 on all 70 weights would
//! explore the joints with a small swing amplitude hardly at all and the
//! large ones violently. Each such method therefore runs in scaled
//! coordinates θ' = θ ⊘ s ([`ScaledMethod`]), with s_j for every weight of
//! joint j the inverse of the RMS over the episode of ‖∂q̈_j/∂θ_j‖
//! ([`dof_weight_scales`]): a unit perturbation of θ' (one standard normal
//! per weight) moves each joint's desired acceleration by 1 rad/s² RMS. σ0
//! is then in rad/s², like the σ of the action-space methods, and the
//! initial covariance is per-DOF diagonal, σ0² diag(s²); CMA-ES and PI^BB
//! adapt a full 70 × 70 covariance from it (MORE too), PGPE a diagonal one,
//! PoWER one global scale (its default).

use anyhow::Result;
use motorskill_estimators::EstimatorError;
use motorskill_estimators::learn::{
    Batch, BatchGrowth, InvalidOption, Method, MethodKind, MethodParams, Opt, Problem, Request,
    SnrStep, Space, StepKind, Trigger, Update,
};
use motorskill_primitives::exploration::Exploration;
use motorskill_sim::tball_task::TballTask;
use motorskill_sim::tuned::tball_defaults;
use rand_chacha::ChaCha8Rng;

/// The default method of `motorskill tball`: PI^BB (σ0 = 2 rad/s² in the
/// per-DOF scaled coordinates, population 10, its other defaults).
///
/// Why not the paper's eNAC: with exploration on the accelerations eNAC
/// climbs to a plateau of 4–5 m within 30 rollouts and stays there (median
/// 4.49 m, worst seed 3.70 m over `--seeds 10`, BENCHMARKS.md §2.1), while
/// parameter-space exploration finds swings of 10–20 m within the same 300
/// rollouts. Of those methods PI^BB at σ0 = 2 is the one that also holds
/// what it found: `tball --rollouts 300 --seed 0 --seeds 10` gives a median
/// of 6.99 m, a worst seed of 6.01 m and every seed's final swing at least
/// 96 % of its best (issue #14 item 1 asks for 5.0 m, 4.5 m and 90 %); larger
/// σ0 go further but wander (σ0 = 4: median 11.8 m, final/best ≥ 0.92),
/// CMA-ES and PGPE wander more (BENCHMARKS.md §2).
pub const DEFAULT_METHOD: MethodKind = MethodKind::named("pibb");

/// Per-parameter scales s of the T-ball's θ (DOF after DOF): every weight of
/// joint j gets 1 / RMS_k ‖B_{j,k}‖, B_{j,k} = ∂q̈_j(k)/∂θ_j the DMP's
/// Jacobian row at step k, so that θ = s ⊙ θ' with θ' ~ N(0, I) moves each
/// joint's desired acceleration by 1 rad/s² RMS over the episode.
pub fn dof_weight_scales(task: &TballTask) -> Vec<f64> {
    task.dmps().acceleration_scales()
}

/// A parameter-space method run in scaled coordinates θ' = θ ⊘ s: it sees
/// θ', its perturbations and steps are multiplied by s before they reach
/// the task. Requests for exploration on the actions pass through
/// unchanged (they do not fit a parameter-space method anyway).
#[derive(Debug, Clone)]
pub struct ScaledMethod<M> {
    inner: M,
    scales: Vec<f64>,
    offsets: Vec<f64>,
}

impl<M: Method> ScaledMethod<M> {
    /// `inner` on θ' = θ ⊘ `scales`.
    pub fn new(inner: M, scales: Vec<f64>) -> Self {
        Self {
            inner,
            scales,
            offsets: Vec::new(),
        }
    }

    fn scaled(&self, theta: &[f64]) -> Vec<f64> {
        theta.iter().zip(&self.scales).map(|(t, s)| t / s).collect()
    }
}

impl<M: Method> Method for ScaledMethod<M> {
    fn name(&self) -> String {
        self.inner.name()
    }

    fn check(&self, problem: &Problem<'_>) -> Result<(), InvalidOption> {
        if self.scales.len() != problem.num_params
            || !self.scales.iter().all(|s| s.is_finite() && *s > 0.0)
        {
            return Err(InvalidOption {
                name: "scales",
                reason: format!(
                    "need {} finite positive parameter scales, got {}",
                    problem.num_params,
                    self.scales.len()
                ),
            });
        }
        self.inner.check(problem)
    }

    fn request(&mut self, theta: &[f64], rng: &mut ChaCha8Rng) -> Result<Request, EstimatorError> {
        let scaled = self.scaled(theta);
        Ok(match self.inner.request(&scaled, rng)? {
            Request::Evaluate { offsets } => {
                let k = self.scales.len();
                self.offsets = offsets;
                Request::Evaluate {
                    offsets: self
                        .offsets
                        .iter()
                        .enumerate()
                        .map(|(i, o)| o * self.scales[i % k])
                        .collect(),
                }
            }
            explore => explore,
        })
    }

    fn update(&mut self, theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError> {
        let scaled = self.scaled(theta);
        let inner_batch = match batch {
            // The inner method gets back exactly the offsets it asked for.
            Batch::Evaluated { returns, .. } => Batch::Evaluated {
                offsets: &self.offsets,
                returns,
            },
            explored => explored,
        };
        let mut update = self.inner.update(&scaled, inner_batch)?;
        for (d, s) in update.delta.iter_mut().zip(&self.scales) {
            *d *= s;
        }
        Ok(update)
    }
}

/// The flags of `tball` that select and shape the method, as given
/// (`None`: not on the command line).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MethodFlags {
    /// `--method` ([`DEFAULT_METHOD`] when absent).
    pub method: Option<MethodKind>,
    /// `--batch`.
    pub batch: Option<usize>,
    /// `--sigma`.
    pub sigma: Option<f64>,
    /// `--step`.
    pub step: Option<StepKind>,
    /// `--step-size`.
    pub step_size: Option<f64>,
    /// `--step-shrink`: whether the step shrinks with each DOF's
    /// signal-to-noise ratio.
    pub snr_step: Option<bool>,
    /// The flag of the exploration noise on the actions given
    /// (`--noise` or `--joint-scales`).
    pub action_noise: Option<&'static str>,
    /// `--grow-below`.
    pub grow_below: Option<f64>,
    /// `--batch-max`.
    pub batch_max: Option<usize>,
}

/// Largest batch of the growing batch when `--batch-max` is not given.
pub const DEFAULT_BATCH_MAX: usize = 60;

/// The method's parameters of the flags over its T-ball defaults
/// ([`motorskill_sim::tuned::TBALL`]): one-line errors for options the
/// method does not take (the catalog's rules). The defaults' options belong
/// to their step rule: another rule (`--step fixed` on enac) drops them.
pub fn resolve(flags: &MethodFlags) -> Result<MethodParams> {
    let kind = flags.method.unwrap_or(DEFAULT_METHOD);
    let defaults = *tball_defaults(kind)
        .ok_or_else(|| anyhow::anyhow!("{kind} has no defaults on the T-ball"))?;
    if let Some(flag) = flags.action_noise {
        kind.refuse_unless_taken(Opt::ActionNoise, flag)?;
    }
    let mut p = defaults.override_step(flags.step, flags.step_size)?;
    if p.step_kind() != defaults.step_kind() {
        p.options = motorskill_estimators::learn::MethodOptions::NONE;
    }
    if let Some(on) = flags.snr_step {
        kind.refuse_unless_taken(Opt::SnrStep, "step-shrink")?;
        p.options.snr_step = on.then_some(SnrStep::JamesStein);
    }
    if flags.batch_max.is_some() {
        kind.refuse_unless_taken(Opt::BatchGrowth, "batch-max")?;
    }
    if let Some(threshold) = flags.grow_below {
        kind.refuse_unless_taken(Opt::BatchGrowth, "grow-below")?;
        p.options.batch_growth = (threshold > 0.0).then(|| {
            BatchGrowth::doubling(
                Trigger::Snr(threshold),
                flags.batch_max.unwrap_or(DEFAULT_BATCH_MAX),
            )
        });
    }
    p.sigma = flags.sigma.unwrap_or(p.sigma);
    p.batch = flags.batch.or(p.batch);
    p.check()?;
    Ok(p)
}

/// Builds the method of `params` for `task` (per-DOF `blocks`, `scales` of
/// [`dof_weight_scales`]) through the catalog; the methods that explore in
/// parameter space run in the scaled coordinates ([`ScaledMethod`]).
pub fn build(params: &MethodParams, blocks: &[usize], scales: &[f64]) -> Result<Box<dyn Method>> {
    let method = params.build_with_blocks(Some(blocks))?;
    Ok(if params.info().space == Space::Parameters {
        Box::new(ScaledMethod::new(method, scales.to_vec()))
    } else {
        method
    })
}

/// The T-ball task with a diverging simulation scored as a miss: a
/// noise-free evaluation whose physics diverges (a violent sample of a
/// parameter-space method, e.g. a large σ0) returns distance 0 and the
/// return of a miss, −ĉ2 · mean over joints of Σ q̈² dt of the desired swing,
/// with the extra `diverged` = 1, instead of ending the run. Exploratory
/// rollouts (action-space methods) and every other error are passed on.
pub struct MissOnDivergence<'a>(pub &'a TballTask);

/// Whether a T-ball task error is a diverged simulation.
pub fn is_divergence(e: &motorskill_estimators::learn::TaskError) -> bool {
    matches!(e, motorskill_estimators::learn::TaskError::Diverged { .. })
}

impl motorskill_estimators::learn::Task for MissOnDivergence<'_> {
    fn num_params(&self) -> usize {
        self.0.num_params()
    }
    fn num_steps(&self) -> usize {
        self.0.num_steps()
    }
    fn initial_theta(&self) -> Vec<f64> {
        self.0.initial_theta()
    }
    fn explore(
        &self,
        theta: &[f64],
        exploration: &Exploration,
        rng: &mut ChaCha8Rng,
    ) -> Result<motorskill_estimators::learn::Sample, motorskill_estimators::learn::TaskError> {
        self.0.explore(theta, exploration, rng)
    }
    fn evaluate(
        &self,
        theta: &[f64],
    ) -> Result<(f64, u64), motorskill_estimators::learn::TaskError> {
        let (j, steps, _) = self.evaluate_with_extras(theta)?;
        Ok((j, steps))
    }
    fn evaluate_with_extras(
        &self,
        theta: &[f64],
    ) -> Result<
        (f64, u64, motorskill_estimators::learn::Extras),
        motorskill_estimators::learn::TaskError,
    > {
        match self.0.evaluate_with_extras(theta) {
            Err(e) if is_divergence(&e) => {
                let mut out = motorskill_primitives::rollout::MultiRollout::default();
                motorskill_primitives::rollout::rollout_multi(
                    self.0.dmps().dofs(),
                    theta,
                    None::<(
                        &[Exploration],
                        motorskill_primitives::rollout::NoiseSharing,
                        &mut ChaCha8Rng,
                    )>,
                    self.0.dmps().num_steps(),
                    &mut out,
                )?;
                let dt = self.0.sim().config().policy_dt;
                let dofs = out.num_dofs.max(1) as f64;
                let cost = out.qdd.iter().map(|a| a * a * dt).sum::<f64>() / dofs;
                let j = -self.0.weights().1 * cost;
                let steps = (out.qdd.len() / out.num_dofs.max(1)) as u64;
                Ok((
                    j,
                    steps,
                    vec![("distance", 0.0), ("hit", 0.0), ("diverged", 1.0)],
                ))
            }
            other => other,
        }
    }
    fn blocks(&self) -> Option<Vec<usize>> {
        self.0.blocks()
    }
}
