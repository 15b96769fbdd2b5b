//! A skill on a user's own robot (docs/skill.md): one DMP per controlled joint of a
//! [`Chain`](crate::chain::Chain) (one shared canonical system, as the T-ball's, Section 5.2), fitted to a
//! demonstration by one-shot imitation, driving a [`ChainSim`] episode, scored by weighted
//! objectives on the tool point and the motion.
//!
//! θ holds the DMPs' weights, joint after joint, and with learnable goals
//! ([`SkillTask::learns_goals`]) the joints' goals g_j after them: a reach target is met
//! by moving the end posture, not only the shape of the motion.
//!
//! The return is `J = −Σ_o w_o · v_o`, each objective's value v_o in its own unit
//! ([`Objective`]); a hit's distance enters with +w_o.

use motorskill_estimators::learn::{Extras, Sample, Task, TaskError};
use motorskill_primitives::PrimitiveError;
use motorskill_primitives::dmp::{DmpConfig, MultiDmp};
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::imitation::{Demonstration, FitMethod, fit_dmp};
use motorskill_primitives::rollout::{MultiRollout, NoiseSharing, rollout_multi};
use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::chain::{ChainEpisode, ChainSim, JointKind, Motion};

/// One objective of a skill, with its weight w.
#[derive(Clone, Debug, PartialEq)]
pub enum Objective {
    /// The tool point at `target` (base frame) at policy step `step`: v = max(0, ‖p − target‖
    /// − tolerance), metres (`error_m`).
    Reach {
        /// Target (m, base frame).
        target: Vector3<f64>,
        /// Policy step.
        step: usize,
        /// Radius within which the error is 0 (m).
        tolerance: f64,
        /// Weight.
        weight: f64,
    },
    /// The tool point passes within `tolerance` of `target` at step `step` (as Reach;
    /// `error_m`).
    Via {
        /// Target (m, base frame).
        target: Vector3<f64>,
        /// Policy step.
        step: usize,
        /// Radius within which the error is 0 (m).
        tolerance: f64,
        /// Weight.
        weight: f64,
    },
    /// A ball on a tee struck by the tool shape: v = the landing distance along the
    /// direction (`distance_m`, rewarded: it enters J with +w), or with a target the
    /// landing point's distance from it (`miss_m`, a cost). One per task.
    #[cfg(feature = "tball")]
    Hit {
        /// The ball, the tool shape, how the distance is measured.
        spec: crate::chain::HitSpec,
        /// Weight.
        weight: f64,
    },
    /// v = Σ_k Σ_j q̈_d,j(k)² dt of the desired motion (`rad2_per_s3`, as Eq. 53's ĉ2 term).
    Acceleration {
        /// Weight.
        weight: f64,
    },
    /// v = Σ_k Σ_j (τ_j(k) / effort_j)² dt of the applied torques (`s`, torques in units
    /// of their limits).
    Effort {
        /// Weight.
        weight: f64,
    },
    /// v = Σ_k Σ_j ((q̈_d,j(k+1) − q̈_d,j(k)) / dt)² dt of the desired motion
    /// (`rad2_per_s5`).
    Jerk {
        /// Weight.
        weight: f64,
    },
}

impl Objective {
    /// The objective's kind as the task file names it.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Reach { .. } => "reach",
            Self::Via { .. } => "via",
            #[cfg(feature = "tball")]
            Self::Hit { .. } => "hit",
            Self::Acceleration { .. } => "acceleration",
            Self::Effort { .. } => "effort",
            Self::Jerk { .. } => "jerk",
        }
    }

    /// The name of its value in the summary.
    pub fn unit(&self) -> &'static str {
        match self {
            Self::Reach { .. } | Self::Via { .. } => "error_m",
            #[cfg(feature = "tball")]
            Self::Hit { spec, .. } => {
                if spec.target.is_some() {
                    "miss_m"
                } else {
                    "distance_m"
                }
            }
            Self::Acceleration { .. } => "rad2_per_s3",
            Self::Effort { .. } => "s",
            Self::Jerk { .. } => "rad2_per_s5",
        }
    }

    /// Its weight.
    pub fn weight(&self) -> f64 {
        match self {
            Self::Reach { weight, .. }
            | Self::Via { weight, .. }
            | Self::Acceleration { weight }
            | Self::Effort { weight }
            | Self::Jerk { weight } => *weight,
            #[cfg(feature = "tball")]
            Self::Hit { weight, .. } => *weight,
        }
    }

    /// The sign of w·v in J: −1 for a cost, +1 for the hit distance.
    pub fn sign(&self) -> f64 {
        match self {
            #[cfg(feature = "tball")]
            Self::Hit { spec, .. } if spec.target.is_none() => 1.0,
            _ => -1.0,
        }
    }
}

/// The primitives of a skill, enough to replay it (`policy.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkillPolicy {
    /// Format tag, `motorskill-skill-policy/1`.
    pub format: String,
    /// The controlled joints' URDF names, base to tool.
    pub joints: Vec<String>,
    /// Policy step (s).
    pub dt: f64,
    /// Tabulated steps (rows of the motion).
    pub steps: usize,
    /// Steps over which the basis centres are spread.
    pub movement_steps: usize,
    /// τ of the shared canonical system.
    pub tau: f64,
    /// Basis functions per joint.
    pub basis: usize,
    /// Start postures y0_j.
    pub starts: Vec<f64>,
    /// Goals g_j.
    pub goals: Vec<f64>,
    /// Weights, joint after joint (`basis` each).
    pub weights: Vec<f64>,
}

/// The format tag of [`SkillPolicy`].
pub const POLICY_FORMAT: &str = "motorskill-skill-policy/1";

/// What a noise-free motion achieved.
#[derive(Clone, Debug, PartialEq)]
pub struct SkillOutcome {
    /// The desired motion the DMPs produced.
    pub desired: Motion,
    /// The simulated episode.
    pub episode: ChainEpisode,
    /// Each objective's value v_o, in the order of [`SkillTask::objectives`].
    pub values: Vec<f64>,
    /// The return J.
    pub ret: f64,
    /// What the ball did, in a task with a `hit`.
    #[cfg(feature = "tball")]
    pub ball: Option<crate::chain::BallTrack>,
}

/// A skill: chain simulation, DMPs with their imitation fit, objectives.
#[derive(Clone, Debug)]
pub struct SkillTask {
    sim: ChainSim,
    tool_point: Vector3<f64>,
    objectives: Vec<Objective>,
    config: DmpConfig,
    starts: Vec<f64>,
    goals: Vec<f64>,
    learn_goals: bool,
    imitation: Vec<f64>,
    goal_scales: Vec<f64>,
}

/// The scale of a learnable goal in the parameter-space methods' coordinates: one unit
/// moves a hinge's goal by 0.1 rad, a slider's by 0.02 m.
fn goal_scale(kind: JointKind) -> f64 {
    match kind {
        JointKind::Prismatic => 0.02,
        _ => 0.1,
    }
}

impl SkillTask {
    /// The skill of `demo` (the desired motion at the policy rate, as many rows as the
    /// episode) on `sim`: one DMP per joint with `basis` basis functions, τ adjusted to the
    /// episode (docs/definition.md §2.1's τ = 0.5 spans 1 s), fitted to the demonstration
    /// (ridge regression, [`fit_dmp`]). `learn_goals` appends the goals to θ.
    pub fn new(
        sim: ChainSim,
        demo: &Motion,
        tool_point: Vector3<f64>,
        objectives: Vec<Objective>,
        basis: usize,
        learn_goals: bool,
    ) -> Result<Self, PrimitiveError> {
        let n = sim.chain().dof();
        let steps = demo.q.len();
        let dt = sim.config().policy_dt;
        let duration = (steps.max(2) - 1) as f64 * dt;
        let config = DmpConfig::default()
            .tau(0.5 / duration)
            .dt(dt)
            .steps(steps, steps.max(2) - 1)
            .num_basis(basis);
        let starts: Vec<f64> = (0..n).map(|j| demo.q[0][j]).collect();
        let goals: Vec<f64> = (0..n).map(|j| demo.q[steps - 1][j]).collect();
        let pairs: Vec<(f64, f64)> = starts.iter().copied().zip(goals.iter().copied()).collect();
        let dmps = MultiDmp::new(&config, &pairs)?;
        let mut imitation = Vec::with_capacity(dmps.num_params() + n);
        for j in 0..n {
            let d = Demonstration::new(
                dt,
                demo.q.iter().map(|q| q[j]).collect(),
                demo.qd.iter().map(|q| q[j]).collect(),
                demo.qdd.iter().map(|q| q[j]).collect(),
            )?;
            imitation.extend(fit_dmp(dmps.dof(j), &d, FitMethod::default())?);
        }
        if learn_goals {
            imitation.extend(&goals);
        }
        let goal_scales = sim
            .chain()
            .joints
            .iter()
            .map(|j| goal_scale(j.kind))
            .collect();
        Ok(Self {
            sim,
            tool_point,
            objectives,
            config,
            starts,
            goals,
            learn_goals,
            imitation,
            goal_scales,
        })
    }

    /// The simulator.
    pub fn sim(&self) -> &ChainSim {
        &self.sim
    }

    /// The objectives.
    pub fn objectives(&self) -> &[Objective] {
        &self.objectives
    }

    /// The tool point in the tool link's frame.
    pub fn tool_point(&self) -> Vector3<f64> {
        self.tool_point
    }

    /// Whether θ holds the goals.
    pub fn learns_goals(&self) -> bool {
        self.learn_goals
    }

    /// Basis functions per joint.
    pub fn basis(&self) -> usize {
        self.config.num_basis
    }

    /// θ of the imitation fit.
    pub fn imitation_theta(&self) -> &[f64] {
        &self.imitation
    }

    fn weights_len(&self) -> usize {
        self.config.num_basis * self.starts.len()
    }

    /// The DMPs of θ (its goals when they are learned, the demonstration's otherwise).
    fn dmps(&self, theta: &[f64]) -> Result<MultiDmp, PrimitiveError> {
        let goals = if self.learn_goals {
            &theta[self.weights_len()..]
        } else {
            &self.goals[..]
        };
        let pairs: Vec<(f64, f64)> = self
            .starts
            .iter()
            .copied()
            .zip(goals.iter().copied())
            .collect();
        MultiDmp::new(&self.config, &pairs)
    }

    /// The primitives of θ.
    pub fn policy(&self, theta: &[f64]) -> SkillPolicy {
        let goals = if self.learn_goals {
            theta[self.weights_len()..].to_vec()
        } else {
            self.goals.clone()
        };
        SkillPolicy {
            format: POLICY_FORMAT.into(),
            joints: self.sim.chain().joint_names(),
            dt: self.config.dt,
            steps: self.config.num_steps,
            movement_steps: self.config.movement_steps,
            tau: self.config.tau,
            basis: self.config.num_basis,
            starts: self.starts.clone(),
            goals,
            weights: theta[..self.weights_len()].to_vec(),
        }
    }

    /// θ of a policy written by [`SkillTask::policy`] for this task; `Err` names what
    /// does not match.
    pub fn theta_of(&self, policy: &SkillPolicy) -> Result<Vec<f64>, String> {
        let own = self.policy(&self.imitation);
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
        if policy.format != POLICY_FORMAT {
            return Err(format!(
                "format is `{}`, not `{POLICY_FORMAT}`",
                policy.format
            ));
        }
        if policy.joints != own.joints {
            return Err(format!(
                "its joints {:?} are not the task's {:?}",
                policy.joints, own.joints
            ));
        }
        if policy.steps != own.steps
            || policy.movement_steps != own.movement_steps
            || policy.basis != own.basis
            || !same(policy.dt, own.dt)
            || !same(policy.tau, own.tau)
            || policy.starts.len() != own.starts.len()
            || !policy
                .starts
                .iter()
                .zip(&own.starts)
                .all(|(a, b)| same(*a, *b))
        {
            return Err("its steps, basis, τ, dt or start postures are not the task's (another demonstration or [sim])".into());
        }
        if policy.weights.len() != own.weights.len() || policy.goals.len() != own.goals.len() {
            return Err("its weights or goals do not have the task's sizes".into());
        }
        if !policy
            .weights
            .iter()
            .chain(&policy.goals)
            .all(|v| v.is_finite())
        {
            return Err("its weights and goals must be finite".into());
        }
        if !self.learn_goals
            && !policy
                .goals
                .iter()
                .zip(&own.goals)
                .all(|(a, b)| same(*a, *b))
        {
            return Err(
                "its goals differ from the demonstration's, but the task does not learn goals"
                    .into(),
            );
        }
        let mut theta = policy.weights.clone();
        if self.learn_goals {
            theta.extend(&policy.goals);
        }
        Ok(theta)
    }

    /// Scales of θ for the parameter-space methods: the given per-weight scales, then
    /// 0.1 rad (0.02 m for a slider) per goal.
    pub fn param_scales(&self, weight_scales: &[f64]) -> Vec<f64> {
        let mut s = weight_scales.to_vec();
        if self.learn_goals {
            s.extend(&self.goal_scales);
        }
        s
    }

    /// Per-weight scales of θ: 1 / RMS over the episode of ‖∂q̈_j/∂θ_j‖, so a unit
    /// perturbation moves each joint's desired acceleration by 1 rad/s² RMS (as the
    /// T-ball's: [`MultiDmp::acceleration_scales`]).
    pub fn weight_scales(&self) -> Vec<f64> {
        self.dmps(&self.imitation)
            .expect("the imitation's DMPs were built once")
            .acceleration_scales()
    }

    fn motion_of(&self, out: &MultiRollout) -> Motion {
        let n = out.num_dofs;
        let rows = |v: &[f64]| v.chunks(n).map(<[f64]>::to_vec).collect::<Vec<_>>();
        Motion {
            q: rows(&out.q),
            qd: rows(&out.qd),
            qdd: rows(&out.qdd),
        }
    }

    /// The noise-free desired motion of θ.
    pub fn motion(&self, theta: &[f64]) -> Result<Motion, PrimitiveError> {
        let dmps = self.dmps(theta)?;
        let mut out = MultiRollout::default();
        rollout_multi(
            dmps.dofs(),
            &theta[..self.weights_len()],
            None::<(&[Exploration], NoiseSharing, &mut ChaCha8Rng)>,
            dmps.num_steps(),
            &mut out,
        )?;
        Ok(self.motion_of(&out))
    }

    /// Simulates `desired` and scores it.
    pub fn score(&self, desired: Motion) -> SkillOutcome {
        #[cfg(feature = "tball")]
        let (episode, ball) = match self.objectives.iter().find_map(|o| match o {
            Objective::Hit { spec, .. } => Some(spec),
            _ => None,
        }) {
            Some(spec) => {
                let (e, b) = self.sim.episode_with_ball(&desired, spec);
                (e, Some(b))
            }
            None => (self.sim.episode(&desired), None),
        };
        #[cfg(not(feature = "tball"))]
        let episode = self.sim.episode(&desired);
        let chain = self.sim.chain();
        let dt = self.sim.config().policy_dt;
        let values: Vec<f64> = self
            .objectives
            .iter()
            .map(|o| match o {
                Objective::Reach {
                    target,
                    step,
                    tolerance,
                    ..
                }
                | Objective::Via {
                    target,
                    step,
                    tolerance,
                    ..
                } => {
                    let k = (*step).min(episode.q.len() - 1);
                    let p = chain.tool_point(&episode.q[k], &self.tool_point);
                    ((p - target).norm() - tolerance).max(0.0)
                }
                #[cfg(feature = "tball")]
                Objective::Hit { .. } => {
                    ball.as_ref().map_or(0.0, |b| b.miss.unwrap_or(b.distance))
                }
                Objective::Acceleration { .. } => {
                    desired.qdd.iter().flatten().map(|a| a * a * dt).sum()
                }
                Objective::Effort { .. } => episode
                    .tau
                    .iter()
                    .map(|t| {
                        t.iter()
                            .zip(&chain.joints)
                            .map(|(t, j)| (t / j.effort).powi(2) * dt)
                            .sum::<f64>()
                    })
                    .sum(),
                Objective::Jerk { .. } => desired
                    .qdd
                    .windows(2)
                    .map(|w| {
                        w[0].iter()
                            .zip(&w[1])
                            .map(|(a, b)| ((b - a) / dt).powi(2) * dt)
                            .sum::<f64>()
                    })
                    .sum(),
            })
            .collect();
        let ret = self
            .objectives
            .iter()
            .zip(&values)
            .map(|(o, v)| o.sign() * o.weight() * v)
            .sum::<f64>();
        SkillOutcome {
            desired,
            episode,
            values,
            ret,
            #[cfg(feature = "tball")]
            ball,
        }
    }

    /// Runs and scores the noise-free motion of θ.
    pub fn swing(&self, theta: &[f64]) -> Result<SkillOutcome, PrimitiveError> {
        Ok(self.score(self.motion(theta)?))
    }

    fn extras(o: &SkillOutcome) -> Extras {
        let mut e: Extras = vec![
            ("speed_ratio", o.episode.speed_ratio),
            ("effort_ratio", o.episode.effort_ratio),
            (
                "diverged",
                if o.episode.diverged_at.is_some() {
                    1.0
                } else {
                    0.0
                },
            ),
        ];
        if let Some(first) = o.values.first() {
            e.push(("objective0", *first));
        }
        e
    }
}

impl Task for SkillTask {
    fn num_params(&self) -> usize {
        self.imitation.len()
    }

    fn num_steps(&self) -> usize {
        self.config.num_steps
    }

    fn initial_theta(&self) -> Vec<f64> {
        self.imitation.clone()
    }

    /// Exploration on the joints' accelerations (the action-space methods): one draw per
    /// joint and step, per-step rewards whose sum is the return. With learnable goals the
    /// goals' scores are 0 (the action noise does not inform them).
    fn explore(
        &self,
        theta: &[f64],
        exploration: &Exploration,
        rng: &mut ChaCha8Rng,
    ) -> Result<Sample, TaskError> {
        let dmps = self.dmps(theta)?;
        let ex = vec![*exploration; dmps.num_dofs()];
        let mut out = MultiRollout::default();
        rollout_multi(
            dmps.dofs(),
            &theta[..self.weights_len()],
            Some((&ex[..], NoiseSharing::Independent, rng)),
            dmps.num_steps(),
            &mut out,
        )?;
        let steps = dmps.num_steps();
        let mut scores = Vec::with_capacity(steps * self.num_params());
        let k_w = self.weights_len();
        for k in 0..steps {
            scores.extend_from_slice(&out.scores[k * k_w..(k + 1) * k_w]);
            if self.learn_goals {
                scores.extend(std::iter::repeat_n(0.0, self.starts.len()));
            }
        }
        let o = self.score(self.motion_of(&out));
        // Per-step rewards: the return, at the last step.
        let mut rewards = vec![0.0; steps];
        if let Some(last) = rewards.last_mut() {
            *last = o.ret;
        }
        Ok(Sample {
            scores,
            rewards,
            block_returns: Vec::new(),
            sim_steps: steps as u64 + o.episode.physics_steps,
        })
    }

    fn evaluate(&self, theta: &[f64]) -> Result<(f64, u64), TaskError> {
        let (j, s, _) = self.evaluate_with_extras(theta)?;
        Ok((j, s))
    }

    fn evaluate_with_extras(&self, theta: &[f64]) -> Result<(f64, u64, Extras), TaskError> {
        let o = self.swing(theta)?;
        Ok((
            o.ret,
            o.desired.q.len() as u64 + o.episode.physics_steps,
            Self::extras(&o),
        ))
    }
}
