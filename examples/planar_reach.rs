//! A task of one's own: a two-link planar arm whose joint angles follow two
//! DMPs must put its hand on a target point, learned with eNAC.
//!
//! The arm (links of 0.6 m and 0.4 m, shoulder at the origin) is kinematic:
//! the joint angles are the DMPs' positions, one DMP per joint sharing one
//! canonical system ([`MultiDmp`], as the 7-DOF T-ball arm does). The DMPs
//! start at the arm's initial pose and have a rough guess of the final pose
//! as their goals; with θ = 0 the hand misses the target by 0.2 m.
//! After T = 1 s (the end of the episode) the DMPs are still on their way, so
//! their 2 × 10 weights decide where the hand is at T.
//!
//! Reward: `r_k = −c_a Σ_j q̈²_{k,j} dt` at every step (a small acceleration
//! cost) and, at the last step, `−c_d ‖hand − target‖²`. The program
//! implements [`Task`] for it (exploratory rollouts with scores from
//! [`rollout_multi`], noise-free evaluations, the hand error as an extra
//! measurement), learns on the loop with [`PolicyGradient`] + [`Enac`]
//! (white exploration σ = 3 rad/s², fixed step α = 0.3, 40 rollouts per
//! update, 2000 rollouts), prints the hand error before and after learning,
//! and fails unless learning cut it at least tenfold.
//!
//! Note on the noise: the DOFs of a [`MultiDmp`] share their basis
//! functions, so with [`NoiseSharing::Shared`] and equal σ their scores are
//! identical: the full Fisher matrix is singular, and block-diagonal eNAC
//! (`Enac::new().block_diagonal(vec![10, 10])`) fitted to one shared return
//! gives both joints the same weight change, so learning stalls centimetres
//! from the target. Each joint therefore explores with its own draws
//! ([`NoiseSharing::Independent`]) and eNAC uses the full Fisher matrix.
//!
//! Run: `cargo run -p motorskill-examples --example planar_reach`

use std::error::Error;

use motorskill_estimators::learn::{
    Extras, LearnConfig, PolicyGradient, Sample, Task, TaskError, learn,
};
use motorskill_estimators::{Enac, StepRule};
use motorskill_primitives::PrimitiveError;
use motorskill_primitives::dmp::{DmpConfig, MultiDmp};
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::rollout::{MultiRollout, NoiseSharing, rollout_multi};
use rand_chacha::ChaCha8Rng;

/// Link lengths (m).
const LINKS: [f64; 2] = [0.6, 0.4];
/// Initial joint angles (rad).
const START: [f64; 2] = [-0.3, 2.0];
/// The DMPs' goals: a rough guess of the final pose (rad).
const GUESS: [f64; 2] = [0.2, 1.0];
/// The point the hand must reach (m).
const TARGET: [f64; 2] = [0.5, 0.5];
/// Weight c_d of the squared hand error at the end.
const DISTANCE_WEIGHT: f64 = 1000.0;
/// Weight c_a of the squared joint accelerations.
const ACCELERATION_WEIGHT: f64 = 1e-4;

/// Forward kinematics: the hand position of joint angles `q`.
fn hand(q: [f64; 2]) -> [f64; 2] {
    let [l1, l2] = LINKS;
    [
        l1 * q[0].cos() + l2 * (q[0] + q[1]).cos(),
        l1 * q[0].sin() + l2 * (q[0] + q[1]).sin(),
    ]
}

/// The two-link reach.
struct PlanarReach {
    dmps: MultiDmp,
    dt: f64,
}

impl PlanarReach {
    fn new() -> Result<Self, Box<dyn Error>> {
        // 101 steps of 10 ms; τ = 0.25 makes the DMPs slow enough that
        // they are still moving at T = 1 s, so the weights matter there.
        let config = DmpConfig::default().tau(0.25).dt(0.01).steps(101, 100);
        let dmps = MultiDmp::new(&config, &[(START[0], GUESS[0]), (START[1], GUESS[1])])?;
        Ok(Self {
            dmps,
            dt: config.dt,
        })
    }

    /// Hand error ‖hand(q_T) − target‖ at the end of a rollout.
    fn hand_error(out: &MultiRollout) -> f64 {
        let n = out.len();
        let p = hand([out.q[(n - 1) * 2], out.q[(n - 1) * 2 + 1]]);
        ((p[0] - TARGET[0]).powi(2) + (p[1] - TARGET[1]).powi(2)).sqrt()
    }

    /// Per-step rewards of a rollout.
    fn rewards(&self, out: &MultiRollout) -> Vec<f64> {
        let mut rewards: Vec<f64> = out
            .qdd
            .chunks(2)
            .map(|u| -ACCELERATION_WEIGHT * (u[0] * u[0] + u[1] * u[1]) * self.dt)
            .collect();
        if let Some(last) = rewards.last_mut() {
            *last -= DISTANCE_WEIGHT * Self::hand_error(out).powi(2);
        }
        rewards
    }

    /// The noise-free rollout of θ.
    fn noise_free(&self, theta: &[f64]) -> Result<MultiRollout, PrimitiveError> {
        let mut out = MultiRollout::default();
        let no_noise: Option<(&[Exploration], NoiseSharing, &mut ChaCha8Rng)> = None;
        rollout_multi(
            self.dmps.dofs(),
            theta,
            no_noise,
            self.dmps.num_steps(),
            &mut out,
        )?;
        Ok(out)
    }
}

impl Task for PlanarReach {
    fn num_params(&self) -> usize {
        self.dmps.num_params()
    }
    fn num_steps(&self) -> usize {
        self.dmps.num_steps()
    }
    fn initial_theta(&self) -> Vec<f64> {
        vec![0.0; self.dmps.num_params()]
    }
    fn explore(
        &self,
        theta: &[f64],
        exploration: &Exploration,
        rng: &mut ChaCha8Rng,
    ) -> Result<Sample, TaskError> {
        let explorations = [*exploration; 2];
        let mut out = MultiRollout::default();
        // Independent draws per joint: with shared draws the two joints
        // (same basis functions, same σ) would have identical scores.
        let noise = Some((&explorations[..], NoiseSharing::Independent, rng));
        rollout_multi(
            self.dmps.dofs(),
            theta,
            noise,
            self.dmps.num_steps(),
            &mut out,
        )?;
        Ok(Sample {
            rewards: self.rewards(&out),
            sim_steps: out.len() as u64,
            scores: out.scores,
            block_returns: Vec::new(),
        })
    }
    fn evaluate(&self, theta: &[f64]) -> Result<(f64, u64), TaskError> {
        let (j, steps, _) = self.evaluate_with_extras(theta)?;
        Ok((j, steps))
    }
    fn evaluate_with_extras(&self, theta: &[f64]) -> Result<(f64, u64, Extras), TaskError> {
        let out = self.noise_free(theta)?;
        let j = self.rewards(&out).iter().sum();
        let extras = vec![("hand_error", Self::hand_error(&out))];
        Ok((j, out.len() as u64, extras))
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let task = PlanarReach::new()?;
    let before = PlanarReach::hand_error(&task.noise_free(&task.initial_theta())?);

    // 20 parameters, one Fisher block: M = 40 rollouts per update (eNAC
    // needs at least K + 1 = 21; twice that keeps the estimate steady).
    let mut enac = PolicyGradient::new(Enac::new(), Exploration::white(3.0)?)
        .rollouts(40)
        .step(StepRule::Fixed { alpha: 0.3 });
    let config = LearnConfig::default().budget(2000).seed(5);
    let result = learn(&task, &mut enac, &config, &mut [])?;

    let out = task.noise_free(&result.theta)?;
    let after = PlanarReach::hand_error(&out);
    let n = out.len();
    let p = hand([out.q[(n - 1) * 2], out.q[(n - 1) * 2 + 1]]);
    println!(
        "hand error at T = 1 s: {before:.4} m before learning, {after:.4} m after \
         ({} rollouts, {} updates); hand at ({:.3}, {:.3}) m, target ({}, {}) m",
        result.rollouts, result.iterations, p[0], p[1], TARGET[0], TARGET[1]
    );
    if after >= 0.1 * before {
        return Err(format!(
            "learning did not cut the hand error tenfold ({before:.4} m -> {after:.4} m)"
        )
        .into());
    }
    Ok(())
}
