//! One episode of a [`Chain`] tracking a desired joint motion, with the URDF's limits as
//! physics (docs/skill.md, "Simulation and limits"):
//!
//! * **effort**: the controller's whole torque, gravity and Coriolis compensation
//!   included, is clamped to each joint's `<limit effort>`;
//! * **velocity**: a velocity-limited drive: after each physics step a joint faster than
//!   its `<limit velocity>` is slowed to it (a clamp, not a torque–speed envelope: the
//!   URDF gives no motor constant to shape an envelope with, and a clamp holds the limit
//!   exactly in discrete time whatever gravity or the controller asks);
//! * **position**: hard stops: a joint that would pass `<limit lower/upper>` stops at it,
//!   its velocity into the stop removed (an inelastic stop).
//!
//! The controller is computed torque on the chain's own model,
//! `τ = M(q) (q̈_d + Kp (q_d − q) + Kd (q̇_d − q̇)) + h(q, q̇)`, Kp = ω², Kd = 2ζω; the
//! physics integrate `M q̈ = τ − h − d q̇` semi-implicitly (velocity first) in `substeps`
//! physics steps per policy step.

use nalgebra::Vector3;

use super::ChainError;
use super::dynamics::Dynamics;
use super::model::{Chain, JointKind};

/// Something the arm touches during an episode (the ball of a `hit`): stepped after each
/// physics step with the arm's new configuration, it returns the contact forces on the
/// arm's bodies, applied to the arm as joint torques Jᵀ F at the next physics step.
pub(crate) trait Contact {
    /// One physics step ending at time `t` with the arm at `q`: the contact forces on the
    /// arm's bodies (body index, 0 the base and k + 1 joint k's; a point on the line of
    /// action; the force; base frame).
    fn step(
        &mut self,
        chain: &Chain,
        q: &[f64],
        t: f64,
    ) -> Vec<(usize, Vector3<f64>, Vector3<f64>)>;
    /// Records the state at a policy step.
    fn record(&mut self);
}

/// Settings of a chain episode. `Default` is docs/skill.md's `[sim]` defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainSimConfig {
    /// Policy step (s). Default 0.01.
    pub policy_dt: f64,
    /// Physics steps per policy step. Default 4 (0.0025 s).
    pub substeps: usize,
    /// Gravity (m/s², along −z of the base frame). Default 9.81.
    pub gravity: f64,
    /// Natural frequency of the tracking controller (rad/s). Default 20.
    pub omega: f64,
    /// Damping ratio of the tracking controller. Default 1.
    pub zeta: f64,
    /// Viscous joint damping (N m s/rad, N s/m), not compensated. Default 0.
    pub damping: f64,
}

impl Default for ChainSimConfig {
    fn default() -> Self {
        Self {
            policy_dt: 0.01,
            substeps: 4,
            gravity: 9.81,
            omega: 20.0,
            zeta: 1.0,
            damping: 0.0,
        }
    }
}

/// A desired joint motion at the policy rate: row k at time k·dt.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Motion {
    /// Positions.
    pub q: Vec<Vec<f64>>,
    /// Velocities.
    pub qd: Vec<Vec<f64>>,
    /// Accelerations.
    pub qdd: Vec<Vec<f64>>,
}

/// What an episode did: the simulated motion at the policy rate and how close it came to
/// the limits.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChainEpisode {
    /// Simulated joint positions, row k at time k·dt (as many rows as the desired motion).
    pub q: Vec<Vec<f64>>,
    /// Simulated joint velocities, same rows.
    pub qd: Vec<Vec<f64>>,
    /// Applied joint torques over step k (the last physics step's), same rows (the last
    /// row repeats the one before).
    pub tau: Vec<Vec<f64>>,
    /// Largest |q̇_j| / velocity limit_j (≤ 1: the limit is enforced).
    pub speed_ratio: f64,
    /// Largest |τ_j| / effort limit_j applied (≤ 1: the limit is enforced).
    pub effort_ratio: f64,
    /// Largest |τ_j| / effort limit_j the controller asked for before the clamp.
    pub effort_demand: f64,
    /// Physics steps in which a joint was held at a position stop.
    pub stop_steps: u64,
    /// Physics steps in which a joint's speed was clamped to its limit.
    pub speed_clamps: u64,
    /// Physics steps simulated.
    pub physics_steps: u64,
    /// When the simulation produced a non-finite state (or a mass matrix that is not
    /// positive definite), if it did: the rows from there on hold the last finite state.
    pub diverged_at: Option<f64>,
}

/// A chain and its episode settings.
#[derive(Clone, Debug)]
pub struct ChainSim {
    chain: Chain,
    config: ChainSimConfig,
}

impl ChainSim {
    /// A simulator of `chain`.
    pub fn new(chain: Chain, config: ChainSimConfig) -> Result<Self, ChainError> {
        let c = &config;
        let ok = c.policy_dt.is_finite()
            && c.policy_dt > 0.0
            && (1..=1000).contains(&c.substeps)
            && c.gravity.is_finite()
            && c.omega.is_finite()
            && c.omega > 0.0
            && c.omega * c.policy_dt / (c.substeps as f64) < 0.5
            && c.zeta.is_finite()
            && c.zeta > 0.0
            && c.damping.is_finite()
            && c.damping >= 0.0;
        if !ok {
            return Err(ChainError::Config {
                message: format!(
                    "{config:?}: steps, gains and damping must be finite and positive, ω·physics_dt < 0.5"
                ),
            });
        }
        Ok(Self { chain, config })
    }

    /// The chain.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The settings.
    pub fn config(&self) -> &ChainSimConfig {
        &self.config
    }

    /// Simulates the chain from rest at the desired motion's first posture (clamped into
    /// the limits) tracking it. A simulation that diverges stops there
    /// ([`ChainEpisode::diverged_at`]).
    pub fn episode(&self, desired: &Motion) -> ChainEpisode {
        self.episode_in(desired, None)
    }

    /// [`ChainSim::episode`] with `contact` stepped beside the arm.
    pub(crate) fn episode_in(
        &self,
        desired: &Motion,
        mut contact: Option<&mut dyn Contact>,
    ) -> ChainEpisode {
        let chain = &self.chain;
        let n = chain.dof();
        let steps = desired.q.len();
        let c = &self.config;
        let h = c.policy_dt / c.substeps as f64;
        let (kp, kd) = (c.omega * c.omega, 2.0 * c.zeta * c.omega);
        let mut q: Vec<f64> = desired.q.first().cloned().unwrap_or_else(|| vec![0.0; n]);
        for (v, j) in q.iter_mut().zip(&chain.joints) {
            *v = v.clamp(j.lower, j.upper);
        }
        let mut qd = vec![0.0; n];
        let mut dynamics = Dynamics::default();
        let (mut bias, mut tau, mut qdd, mut rhs, mut a) = (
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
        );
        let mut ep = ChainEpisode::default();
        // The contact force on the tool from the last physics step and its point.
        let mut external: Vec<(usize, Vector3<f64>, Vector3<f64>)> = Vec::new();
        for k in 0..steps {
            ep.q.push(q.clone());
            ep.qd.push(qd.clone());
            if let Some(touch) = contact.as_deref_mut() {
                touch.record();
            }
            if ep.diverged_at.is_some() {
                ep.tau.push(vec![0.0; n]);
                continue;
            }
            if k + 1 == steps {
                let last = ep.tau.last().cloned().unwrap_or_else(|| vec![0.0; n]);
                ep.tau.push(last);
                break;
            }
            for s in 0..c.substeps {
                let t = s as f64 * h;
                dynamics.update(chain, &q);
                dynamics.bias(chain, &qd, c.gravity, &mut bias);
                for j in 0..n {
                    let (qk, vk, ak) = (desired.q[k][j], desired.qd[k][j], desired.qdd[k][j]);
                    let qdes = qk + vk * t + 0.5 * ak * t * t;
                    let vdes = vk + ak * t;
                    a[j] = ak + kp * (qdes - q[j]) + kd * (vdes - qd[j]);
                }
                for i in 0..n {
                    let v = bias[i]
                        + a.iter()
                            .enumerate()
                            .map(|(j, aj)| dynamics.mass[(i, j)] * aj)
                            .sum::<f64>();
                    let e = chain.joints[i].effort;
                    ep.effort_demand = ep.effort_demand.max(v.abs() / e);
                    tau[i] = v.clamp(-e, e);
                    ep.effort_ratio = ep.effort_ratio.max(tau[i].abs() / e);
                    rhs[i] = tau[i] - bias[i] - c.damping * qd[i];
                    // A force on body b moves the joints before it (joint i moves bodies
                    // i + 1 and on).
                    for (_, point, force) in external.iter().filter(|e| e.0 > i) {
                        let f = &dynamics.frames[i];
                        rhs[i] += match chain.joints[i].kind {
                            JointKind::Prismatic => f.axis.dot(force),
                            _ => f
                                .axis
                                .dot(&(point - f.pose.translation.vector).cross(force)),
                        };
                    }
                }
                if dynamics.forward(&rhs, &mut qdd).is_none() {
                    ep.diverged_at = Some(k as f64 * c.policy_dt + t);
                    break;
                }
                let (q0, qd0) = (q.clone(), qd.clone());
                let (mut clamped, mut stopped) = (false, false);
                for (j, joint) in chain.joints.iter().enumerate() {
                    qd[j] += h * qdd[j];
                    if qd[j].abs() > joint.velocity {
                        qd[j] = joint.velocity.copysign(qd[j]);
                        clamped = true;
                    }
                    q[j] += h * qd[j];
                    if q[j] < joint.lower || q[j] > joint.upper {
                        q[j] = q[j].clamp(joint.lower, joint.upper);
                        let outward = (q[j] == joint.lower && qd[j] < 0.0)
                            || (q[j] == joint.upper && qd[j] > 0.0);
                        if outward {
                            qd[j] = 0.0;
                        }
                        stopped = true;
                    }
                    ep.speed_ratio = ep.speed_ratio.max(qd[j].abs() / joint.velocity);
                }
                if !q.iter().chain(&qd).all(|v| v.is_finite()) {
                    ep.diverged_at = Some(k as f64 * c.policy_dt + t + h);
                    (q, qd) = (q0, qd0);
                    break;
                }
                if let Some(touch) = contact.as_deref_mut() {
                    let time = k as f64 * c.policy_dt + t + h;
                    external = touch.step(chain, &q, time);
                }
                ep.speed_clamps += u64::from(clamped);
                ep.stop_steps += u64::from(stopped);
                ep.physics_steps += 1;
            }
            ep.tau.push(tau.clone());
        }
        ep
    }
}
