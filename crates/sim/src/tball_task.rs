//! The T-ball learning task of Section 5.2 (docs/definition.md §5): seven DMPs (one per
//! joint, ten basis functions each, one shared canonical system) drive the
//! simulated arm of [`crate::tball`]; they are first fitted to a demonstrated
//! swing by one-shot imitation, then improved by eNAC with a block-diagonal
//! Fisher matrix (one block per DOF).
//!
//! Reward per DOF j (Eq. 53 as docs/definition.md §5 reads it):
//! `R_j = ĉ1·p_x − ĉ2·Σ_k q̈²_{k,j}·dt` with ĉ1 = 1000, ĉ2 = 1, p_x the ballistic
//! landing distance along x of the ball after the hit, and q̈ the DMP's applied
//! (desired) joint accelerations at the policy rate dt = 0.01 s. Each DOF's
//! block of the natural gradient is estimated from its own return
//! ([`Sample::block_returns`]); the return reported for a rollout is the mean
//! over DOFs (the quantity of Fig. 5a).
//!
//! Exploration ([`TballNoise`]): by default one standard-normal draw per
//! policy step drives all seven joints ([`NoiseSharing::Shared`], the paper's
//! "same random number generator"), scaled by each joint's σ; the joints'
//! σ are the method's σ times per-joint scales ([`JointScales`]), equal by
//! default. Independent draws per joint are an option.

use motorskill_primitives::dmp::{DmpConfig, MultiDmp};
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::imitation::{Demonstration, FitMethod, fit_dmp};
use motorskill_primitives::rollout::{MultiRollout, NoiseSharing, rollout_multi};
use rand_chacha::ChaCha8Rng;

use crate::benchmark::TaskError;
use crate::tball::{Episode, EpisodeOptions, JointTrajectory, NUM_JOINTS, TballError, TballSim};
use motorskill_estimators::learn::{Extras, Sample, Task, TaskError as LoopTaskError};

/// Weight ĉ1 of the distance in Eq. 53.
pub const C1_DISTANCE: f64 = 1000.0;
/// Weight ĉ2 of the squared accelerations in Eq. 53.
pub const C2_ACCELERATION: f64 = 1.0;
/// Basis functions per DOF.
pub const BASIS_PER_DOF: usize = 10;

/// The loop's error of a simulation error: [`LoopTaskError::Diverged`] for a diverged
/// simulation, [`LoopTaskError::Failed`] otherwise, the simulator's error kept in both.
fn sim_err(e: TballError) -> LoopTaskError {
    match e {
        TballError::Diverged { .. } => LoopTaskError::diverged(e),
        e => LoopTaskError::failed(e),
    }
}

/// How the σ of a method's exploration is spread over the seven joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum JointScales {
    /// Every joint explores with the method's σ.
    #[default]
    Equal,
    /// Joint j explores with σ·s_j, s_j the RMS of the demonstrated
    /// acceleration of joint j over the RMS of all joints' (so the scales'
    /// mean square is 1): each joint explores in proportion to how hard it
    /// moves in the swing.
    Demo,
}

/// Exploration of the T-ball task: how the joints share their noise draws
/// and how σ is spread over them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TballNoise {
    /// One draw for all joints (the paper's, default) or one per joint.
    pub sharing: NoiseSharing,
    /// Per-joint scales of σ.
    pub scales: JointScales,
}

/// The T-ball task: arm simulation, 7 DMPs and their imitation fit.
pub struct TballTask {
    sim: TballSim,
    dmps: MultiDmp,
    demo: JointTrajectory,
    imitation: Vec<f64>,
    noise: TballNoise,
    scales: [f64; NUM_JOINTS],
    diverge_after_step: Option<usize>,
    /// ĉ1 and ĉ2 of Eq. 53.
    weights: (f64, f64),
}

impl std::fmt::Debug for TballTask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TballTask")
            .field("num_params", &self.dmps.num_params())
            .field("num_steps", &self.dmps.num_steps())
            .finish_non_exhaustive()
    }
}

/// What a noise-free swing achieved.
#[derive(Debug, Clone, PartialEq)]
pub struct SwingResult {
    /// The desired trajectory the DMPs produced.
    pub desired: JointTrajectory,
    /// The simulated episode.
    pub episode: Episode,
    /// Per-DOF returns R_j of Eq. 53.
    pub dof_returns: [f64; NUM_JOINTS],
}

impl TballTask {
    /// Builds the task on a simulator: the demonstration swing, the 7 DMPs
    /// (τ and the movement duration adjusted to the demonstration, footnote 12)
    /// and their one-shot imitation fit (ridge regression, [`fit_dmp`]).
    pub fn new(sim: TballSim) -> Result<Self, TaskError> {
        let demo = crate::tball::demonstration_swing(&sim);
        Self::from_demonstration(sim, demo)
    }

    /// [`TballTask::new`] imitating `demo` (at the simulator's policy step) instead of
    /// the designed swing.
    pub fn from_demonstration(sim: TballSim, demo: JointTrajectory) -> Result<Self, TaskError> {
        if demo.len() < 2 || (demo.dt - sim.config().policy_dt).abs() > 1e-12 {
            return Err(TaskError::Simulation {
                message:
                    "the demonstration needs at least 2 samples at the simulator's policy step"
                        .into(),
            });
        }
        let dt = sim.config().policy_dt;
        let steps = demo.len();
        let duration = demo.duration();
        // docs/definition.md §2.1's τ = 0.5 spans T = 1 s; scale τ to the demonstration.
        let config = DmpConfig::default()
            .tau(0.5 / duration)
            .dt(dt)
            .steps(steps, steps - 1)
            .num_basis(BASIS_PER_DOF);
        let starts_goals: Vec<(f64, f64)> = (0..NUM_JOINTS)
            .map(|j| (demo.q[0][j], demo.q[steps - 1][j]))
            .collect();
        let dmps = MultiDmp::new(&config, &starts_goals)?;
        let mut imitation = Vec::with_capacity(dmps.num_params());
        for j in 0..NUM_JOINTS {
            let d = Demonstration::new(
                dt,
                demo.q.iter().map(|q| q[j]).collect(),
                demo.qd.iter().map(|q| q[j]).collect(),
                demo.qdd.iter().map(|q| q[j]).collect(),
            )?;
            imitation.extend(fit_dmp(dmps.dof(j), &d, FitMethod::default())?);
        }
        Ok(Self {
            sim,
            dmps,
            demo,
            imitation,
            noise: TballNoise::default(),
            scales: [1.0; NUM_JOINTS],
            diverge_after_step: None,
            weights: (C1_DISTANCE, C2_ACCELERATION),
        })
    }

    /// The same task with Eq. 53's weights ĉ1 (distance) and ĉ2 (accelerations).
    #[must_use]
    pub fn with_weights(mut self, c1: f64, c2: f64) -> Self {
        self.weights = (c1, c2);
        self
    }

    /// ĉ1 and ĉ2 of Eq. 53 (default [`C1_DISTANCE`], [`C2_ACCELERATION`]).
    pub fn weights(&self) -> (f64, f64) {
        self.weights
    }

    /// The same task exploring with `noise`.
    #[must_use]
    pub fn with_noise(mut self, noise: TballNoise) -> Self {
        self.noise = noise;
        self.scales = match noise.scales {
            JointScales::Equal => [1.0; NUM_JOINTS],
            JointScales::Demo => demo_scales(&self.demo),
        };
        self
    }

    /// Test hook: every episode's state turns non-finite after physics step `step`
    /// ([`EpisodeOptions::diverge_after_step`]), to test what a diverging simulation does.
    #[doc(hidden)]
    #[must_use]
    pub fn with_divergence_after(mut self, step: usize) -> Self {
        self.diverge_after_step = Some(step);
        self
    }

    /// How the task explores.
    pub fn noise(&self) -> TballNoise {
        self.noise
    }

    /// The per-joint scales of σ in use.
    pub fn joint_scales(&self) -> [f64; NUM_JOINTS] {
        self.scales
    }

    /// The simulator.
    pub fn sim(&self) -> &TballSim {
        &self.sim
    }

    /// The seven DMPs.
    pub fn dmps(&self) -> &MultiDmp {
        &self.dmps
    }

    /// The demonstrated swing.
    pub fn demonstration(&self) -> &JointTrajectory {
        &self.demo
    }

    /// θ of the imitation fit (70 weights, DOF after DOF).
    pub fn imitation_theta(&self) -> &[f64] {
        &self.imitation
    }

    fn desired(&self, out: &MultiRollout) -> JointTrajectory {
        let n = out.len();
        let mut traj = JointTrajectory {
            dt: self.sim.config().policy_dt,
            q: Vec::with_capacity(n),
            qd: Vec::with_capacity(n),
            qdd: Vec::with_capacity(n),
        };
        for k in 0..n {
            let row = |v: &[f64]| -> [f64; NUM_JOINTS] {
                let mut a = [0.0; NUM_JOINTS];
                a.copy_from_slice(&v[k * NUM_JOINTS..(k + 1) * NUM_JOINTS]);
                a
            };
            traj.q.push(row(&out.q));
            traj.qd.push(row(&out.qd));
            traj.qdd.push(row(&out.qdd));
        }
        traj
    }

    fn dof_returns(&self, desired: &JointTrajectory, distance: f64) -> [f64; NUM_JOINTS] {
        let (c1, c2) = self.weights;
        let cost = desired.acceleration_cost();
        let mut r = [0.0; NUM_JOINTS];
        for j in 0..NUM_JOINTS {
            r[j] = c1 * distance - c2 * cost[j];
        }
        r
    }

    /// Runs the noise-free swing of θ (optionally recording poses). A simulation that
    /// diverges is a miss ([`Episode::diverged_at`]: distance 0, so each DOF's return is
    /// −ĉ2 Σ q̈² dt of the desired swing), recorded or not.
    pub fn swing(&self, theta: &[f64], record: bool) -> Result<SwingResult, LoopTaskError> {
        let mut out = MultiRollout::default();
        rollout_multi(
            self.dmps.dofs(),
            theta,
            None::<(&[Exploration], NoiseSharing, &mut ChaCha8Rng)>,
            self.dmps.num_steps(),
            &mut out,
        )?;
        let desired = self.desired(&out);
        let options = EpisodeOptions {
            record,
            diverge_after_step: self.diverge_after_step,
            ..EpisodeOptions::default()
        };
        let episode = self.sim.episode_with(&desired, &options).map_err(sim_err)?;
        let dof_returns = self.dof_returns(&desired, episode.distance);
        Ok(SwingResult {
            desired,
            episode,
            dof_returns,
        })
    }
}

/// Per-joint RMS of the demonstrated accelerations over their quadratic
/// mean ([`JointScales::Demo`]); equal scales if the demonstration does not
/// move.
fn demo_scales(demo: &JointTrajectory) -> [f64; NUM_JOINTS] {
    let cost = demo.acceleration_cost();
    let total = cost.iter().sum::<f64>() / NUM_JOINTS as f64;
    if !(total.is_finite() && total > 0.0) {
        return [1.0; NUM_JOINTS];
    }
    // A joint the demonstration leaves still still explores a little.
    let floor = 0.05;
    cost.map(|c| (c / total).sqrt().max(floor))
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

impl Task for TballTask {
    fn num_params(&self) -> usize {
        self.dmps.num_params()
    }

    fn num_steps(&self) -> usize {
        self.dmps.num_steps()
    }

    fn initial_theta(&self) -> Vec<f64> {
        self.imitation.clone()
    }

    fn explore(
        &self,
        theta: &[f64],
        exploration: &Exploration,
        rng: &mut ChaCha8Rng,
    ) -> Result<Sample, LoopTaskError> {
        let mut ex = [*exploration; NUM_JOINTS];
        for (e, s) in ex.iter_mut().zip(self.scales) {
            *e = Exploration::ar1(exploration.sigma() * s, exploration.rho())?;
        }
        let mut out = MultiRollout::default();
        rollout_multi(
            self.dmps.dofs(),
            theta,
            Some((&ex[..], self.noise.sharing, rng)),
            self.dmps.num_steps(),
            &mut out,
        )?;
        let desired = self.desired(&out);
        let options = EpisodeOptions {
            diverge_after_step: self.diverge_after_step,
            ..EpisodeOptions::default()
        };
        let episode = self.sim.episode_with(&desired, &options).map_err(sim_err)?;
        let dof = self.dof_returns(&desired, episode.distance);
        // Per-step rewards whose sum is the mean per-DOF return.
        let dt = desired.dt;
        let mut rewards: Vec<f64> = desired
            .qdd
            .iter()
            .map(|a| {
                -self.weights.1 * a.iter().map(|x| x * x * dt).sum::<f64>() / NUM_JOINTS as f64
            })
            .collect();
        if let Some(last) = rewards.last_mut() {
            *last += self.weights.0 * episode.distance;
        }
        Ok(Sample {
            scores: out.scores,
            rewards,
            block_returns: dof.to_vec(),
            sim_steps: (desired.len() + episode.physics_steps) as u64,
        })
    }

    fn evaluate(&self, theta: &[f64]) -> Result<(f64, u64), LoopTaskError> {
        let (j, steps, _) = self.evaluate_with_extras(theta)?;
        Ok((j, steps))
    }

    fn evaluate_with_extras(&self, theta: &[f64]) -> Result<(f64, u64, Extras), LoopTaskError> {
        let s = self.swing(theta, false)?;
        let mut extras = vec![
            ("distance", s.episode.distance),
            ("hit", if s.episode.hit { 1.0 } else { 0.0 }),
            ("tracking_rms", s.episode.tracking_rms),
        ];
        if s.episode.diverged_at.is_some() {
            extras.push(("diverged", 1.0));
        }
        Ok((
            mean(&s.dof_returns),
            (s.desired.len() + s.episode.physics_steps) as u64,
            extras,
        ))
    }

    fn blocks(&self) -> Option<Vec<usize>> {
        Some(vec![BASIS_PER_DOF; NUM_JOINTS])
    }
}
