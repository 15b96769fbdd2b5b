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

use anyhow::{Result, bail};
use motorskill_estimators::learn::cmaes::Cmaes;
use motorskill_estimators::learn::more::More;
use motorskill_estimators::learn::pgpe::Pgpe;
use motorskill_estimators::learn::pibb::Pibb;
use motorskill_estimators::learn::power::Power;
use motorskill_estimators::learn::{
    Batch, FdMethod, InvalidOption, Method, MethodKind, PolicyGradient, Problem, Request, Update,
};
use motorskill_estimators::{
    Enac, EnacTv, EstimatorError, EstimatorKind, Gpomdp, Reinforce, StepRule,
};
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::policy::LinearPolicy;
use motorskill_sim::tball_task::TballTask;
use rand_chacha::ChaCha8Rng;

use crate::settings::StepKind;
use crate::tball_method::{Growth, StepShrink, TballEnac};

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
pub const DEFAULT_METHOD: MethodKind = MethodKind::Pibb;

/// Per-parameter scales s of the T-ball's θ (DOF after DOF): every weight of
/// joint j gets 1 / RMS_k ‖B_{j,k}‖, B_{j,k} = ∂q̈_j(k)/∂θ_j the DMP's
/// Jacobian row at step k, so that θ = s ⊙ θ' with θ' ~ N(0, I) moves each
/// joint's desired acceleration by 1 rad/s² RMS over the episode.
pub fn dof_weight_scales(task: &TballTask) -> Vec<f64> {
    let mut out = Vec::with_capacity(task.dmps().num_params());
    for dmp in task.dmps().dofs() {
        let steps = dmp.num_steps().max(1);
        let ms = (0..dmp.num_steps())
            .map(|k| dmp.jacobian(k).iter().map(|b| b * b).sum::<f64>())
            .sum::<f64>()
            / steps as f64;
        let s = if ms.is_finite() && ms > 0.0 {
            1.0 / ms.sqrt()
        } else {
            1.0
        };
        out.extend(std::iter::repeat_n(s, dmp.num_params()));
    }
    out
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

/// The options of `tball` that select and shape the method, as given
/// (`None`: not on the command line).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MethodOptions {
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
    /// `--step-shrink`.
    pub step_shrink: Option<StepShrink>,
    /// `--noise` or `--joint-scales` given.
    pub action_noise: Option<&'static str>,
    /// `--grow-below`.
    pub grow_below: Option<f64>,
    /// `--batch-max`.
    pub batch_max: Option<usize>,
}

/// The options of one method with every default filled in.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ResolvedMethod {
    /// The method.
    pub method: MethodKind,
    /// Rollouts per update (cmaes, pibb: the population; power: new
    /// rollouts per update); `None`: the method's own default.
    pub batch: Option<usize>,
    /// σ on the accelerations (action-space methods, rad/s²), σ0 of the
    /// perturbations in scaled coordinates (parameter-space methods, rad/s²
    /// RMS), fd's perturbation size δ (same units).
    pub sigma: f64,
    /// Update rule and size, for the methods that have one.
    pub step: Option<StepKind>,
    /// α or ε.
    pub step_size: Option<f64>,
    /// enac with the KL step: how the step shrinks.
    pub step_shrink: Option<StepShrink>,
    /// enac with the KL step: batch growth threshold (0 = never).
    pub grow_below: Option<f64>,
    /// enac with growth: largest batch.
    pub batch_max: Option<usize>,
}

impl ResolvedMethod {
    /// Rollouts per update as far as fixed by the options (the
    /// parameter-space methods' own defaults aside).
    pub fn batch_or(&self, default: usize) -> usize {
        self.batch.unwrap_or(default)
    }
}

/// An option `method` does not take.
fn not_taken(option: &str, method: MethodKind, takers: &str) -> anyhow::Error {
    anyhow::anyhow!("invalid option {option}: {method} does not take it on tball (only {takers})")
}

const ACTION_SPACE: &str = "the action-space methods reinforce, gpomdp, enac, enac-tv";

/// Default σ of each method on the T-ball (rad/s²; see the module docs),
/// chosen from a few `--seeds 10` runs of 300 rollouts (BENCHMARKS.md §2):
/// the action-space methods keep the paper's σ = 10 of eNAC; fd perturbs by
/// δ = 20; CMA-ES, PoWER, PGPE and MORE (not tuned) start at σ0 = 5, PI^BB
/// at 2.
pub fn default_sigma(method: MethodKind) -> f64 {
    match method {
        MethodKind::Paper(EstimatorKind::Fd) => 20.0,
        MethodKind::Paper(_) => 10.0,
        MethodKind::Cmaes => 5.0,
        MethodKind::Pibb => 2.0,
        MethodKind::Power => 5.0,
        MethodKind::Pgpe => 5.0,
        MethodKind::More => 5.0,
    }
}

/// Default step rule and size of each method on the T-ball: eNAC's KL bound
/// ε = 0.5 for enac and enac-tv; α = 3e-3 for REINFORCE and G(PO)MDP and
/// α = 0.1 for fd (the best of a few seed-0 runs of 150–300 rollouts;
/// smaller rates do not leave the imitation's miss); PGPE its own α = 1.
pub fn default_step(method: MethodKind) -> Option<(StepKind, f64)> {
    match method {
        MethodKind::Paper(EstimatorKind::Enac | EstimatorKind::EnacTv) => Some((StepKind::Kl, 0.5)),
        MethodKind::Paper(EstimatorKind::Reinforce | EstimatorKind::Gpomdp) => {
            Some((StepKind::Fixed, 3e-3))
        }
        MethodKind::Paper(EstimatorKind::Fd) => Some((StepKind::Fixed, 0.1)),
        MethodKind::Pgpe => Some((StepKind::Fixed, 1.0)),
        MethodKind::Cmaes | MethodKind::Pibb | MethodKind::Power | MethodKind::More => None,
    }
}

/// Resolves the method options: errors (one line) for options the method
/// does not take, defaults for the rest.
pub fn resolve(o: &MethodOptions) -> Result<ResolvedMethod> {
    let kind = o.method.unwrap_or(DEFAULT_METHOD);
    let enac = kind == MethodKind::Paper(EstimatorKind::Enac);
    if let Some(flag) = o.action_noise
        && !kind.explores_actions()
    {
        return Err(not_taken(flag, kind, ACTION_SPACE));
    }
    let step_default = default_step(kind);
    match (step_default, o.step, o.step_size) {
        (None, Some(_), _) => {
            return Err(not_taken(
                "step",
                kind,
                "fd, reinforce, gpomdp, enac, enac-tv, pgpe",
            ));
        }
        (None, _, Some(_)) => {
            return Err(not_taken(
                "step-size",
                kind,
                "fd, reinforce, gpomdp, enac, enac-tv, pgpe",
            ));
        }
        _ => {}
    }
    let natural = kind.estimator().is_some_and(|e| e.is_natural());
    if o.step == Some(StepKind::Kl) && !natural {
        bail!(
            "invalid option step kl: {kind} takes only a fixed learning rate (--step fixed); KL-bounded steps are for enac and enac-tv"
        );
    }
    let step = o.step.or(step_default.map(|d| d.0));
    let step_size = match (step, step_default, o.step_size) {
        (_, _, Some(x)) => Some(x),
        (Some(k), Some((dk, dx)), None) if k == dk => Some(dx),
        (Some(k), _, None) => bail!(
            "--step {} needs a --step-size for {kind} (the default {} is for --step {})",
            k.name(),
            step_default.map_or(f64::NAN, |d| d.1),
            step_default.map_or("-", |d| d.0.name())
        ),
        (None, _, None) => None,
    };
    if let Some(x) = step_size
        && !(x.is_finite() && x > 0.0)
    {
        bail!("invalid --step-size {x}: must be finite and > 0");
    }
    let tball_enac = enac && step == Some(StepKind::Kl);
    for (flag, given) in [
        ("step-shrink", o.step_shrink.is_some()),
        ("grow-below", o.grow_below.is_some()),
        ("batch-max", o.batch_max.is_some()),
    ] {
        if given && !tball_enac {
            if enac {
                bail!(
                    "invalid option {flag}: it shapes the KL step of enac; --step fixed takes no {flag}"
                );
            }
            return Err(not_taken(flag, kind, "enac (with --step kl)"));
        }
    }
    let sigma = o.sigma.unwrap_or(default_sigma(kind));
    if !(sigma.is_finite() && sigma > 0.0) {
        bail!("invalid --sigma {sigma}: must be finite and > 0");
    }
    let batch = match o.batch {
        Some(b) => Some(b),
        None if kind.is_paper() && kind != MethodKind::Paper(EstimatorKind::Fd) => Some(15),
        None => None,
    };
    Ok(ResolvedMethod {
        method: kind,
        batch,
        sigma,
        step,
        step_size,
        step_shrink: tball_enac.then(|| o.step_shrink.unwrap_or_default()),
        grow_below: tball_enac.then(|| o.grow_below.unwrap_or(0.0)),
        batch_max: tball_enac.then(|| o.batch_max.unwrap_or(60)),
    })
}

/// Builds the resolved method for `task` (per-DOF `blocks`, `scales` of
/// [`dof_weight_scales`]).
pub fn build(
    r: &ResolvedMethod,
    blocks: &[usize],
    scales: &[f64],
    num_params: usize,
) -> Result<Box<dyn Method>> {
    let rule = match (r.step, r.step_size) {
        (Some(StepKind::Kl), Some(e)) => Some(StepRule::NaturalKl { epsilon: e }),
        (Some(StepKind::Fixed), Some(a)) => Some(StepRule::Fixed { alpha: a }),
        _ => None,
    };
    let exploration = || Exploration::white(r.sigma).map_err(anyhow::Error::from);
    let scaled =
        |m: Box<dyn Method>| -> Box<dyn Method> { Box::new(ScaledMethod::new(m, scales.to_vec())) };
    let batch = r.batch.unwrap_or(15);
    Ok(match r.method {
        MethodKind::Paper(EstimatorKind::Enac) => match rule {
            Some(StepRule::NaturalKl { epsilon }) => Box::new(
                TballEnac::new(blocks.to_vec(), exploration()?, batch, epsilon)
                    .shrink(r.step_shrink.unwrap_or_default())
                    .growth(r.grow_below.filter(|g| *g > 0.0).map(|threshold| Growth {
                        threshold,
                        max: r.batch_max.unwrap_or(60),
                    })),
            ),
            _ => Box::new(
                PolicyGradient::new(Enac::new().block_diagonal(blocks.to_vec()), exploration()?)
                    .rollouts(batch)
                    .step(rule.unwrap_or(StepRule::Fixed { alpha: 0.0 })),
            ),
        },
        MethodKind::Paper(EstimatorKind::EnacTv) => Box::new(
            PolicyGradient::new(
                EnacTv::new().block_diagonal(blocks.to_vec()),
                exploration()?,
            )
            .rollouts(batch)
            .step(rule.unwrap_or(StepRule::Fixed { alpha: 0.0 })),
        ),
        MethodKind::Paper(EstimatorKind::Reinforce) => Box::new(
            PolicyGradient::new(Reinforce::new(), exploration()?)
                .rollouts(batch)
                .step(rule.unwrap_or(StepRule::Fixed { alpha: 0.0 })),
        ),
        MethodKind::Paper(EstimatorKind::Gpomdp) => Box::new(
            PolicyGradient::new(Gpomdp::new(), exploration()?)
                .rollouts(batch)
                .step(rule.unwrap_or(StepRule::Fixed { alpha: 0.0 })),
        ),
        MethodKind::Paper(EstimatorKind::Fd) => {
            let alpha = r.step_size.unwrap_or(0.0);
            scaled(Box::new(
                FdMethod::new()
                    .rollouts(r.batch.unwrap_or(num_params + 1))
                    .delta(r.sigma)
                    .alpha(alpha),
            ))
        }
        MethodKind::Cmaes => {
            let mut m = Cmaes::new(r.sigma);
            if let Some(n) = r.batch {
                m = m.population(n);
            }
            scaled(Box::new(m))
        }
        MethodKind::Pibb => {
            let mut m = Pibb::new(r.sigma);
            if let Some(n) = r.batch {
                m = m.population(n);
            }
            scaled(Box::new(m))
        }
        MethodKind::Power => {
            let mut m = Power::new(r.sigma);
            if let Some(n) = r.batch {
                m = m.rollouts(n);
            }
            scaled(Box::new(m))
        }
        MethodKind::More => {
            let mut m = More::new(r.sigma);
            if let Some(n) = r.batch {
                m = m.population(n);
            }
            scaled(Box::new(m))
        }
        MethodKind::Pgpe => {
            let mut m = Pgpe::new(r.sigma);
            if let Some(n) = r.batch {
                m = m.rollouts(n);
            }
            if let Some(a) = r.step_size {
                m = m.step(a);
            }
            scaled(Box::new(m))
        }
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
                let j = -motorskill_sim::tball_task::C2_ACCELERATION * cost;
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
