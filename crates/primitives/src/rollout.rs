//! Running a policy for one episode (Table 1, line "perform a trial").

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{PrimitiveError, all_finite, length};
use crate::exploration::Exploration;
use crate::policy::{LinearPolicy, dot};

/// One recorded episode of a 1-DOF policy: trajectory, scores and rewards.
///
/// Buffers are reused between calls of [`rollout`] to avoid allocation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rollout {
    /// Number of parameters K.
    pub num_params: usize,
    /// Time of each step, `k·dt`.
    pub t: Vec<f64>,
    /// Position q_k before the step's action.
    pub q: Vec<f64>,
    /// Velocity q̇_k before the step's action.
    pub qd: Vec<f64>,
    /// Applied acceleration u_k = q̈_k.
    pub qdd: Vec<f64>,
    /// Per-step scores ψ_k, step-major (`scores[k*K + h]`); empty without exploration.
    pub scores: Vec<f64>,
    /// Per-step rewards r_k.
    pub rewards: Vec<f64>,
}

impl Rollout {
    /// Number of recorded steps.
    pub fn len(&self) -> usize {
        self.q.len()
    }

    /// Whether no step was recorded.
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }

    /// Undiscounted return Σ_k r_k (a_k = 1, docs/definition.md §2.3).
    pub fn total_reward(&self) -> f64 {
        self.rewards.iter().sum()
    }

    /// Score row ψ_k.
    pub fn score(&self, k: usize) -> &[f64] {
        &self.scores[k * self.num_params..(k + 1) * self.num_params]
    }

    fn reset(&mut self, k: usize, steps: usize, with_scores: bool) {
        self.num_params = k;
        for v in [
            &mut self.t,
            &mut self.q,
            &mut self.qd,
            &mut self.qdd,
            &mut self.rewards,
        ] {
            v.clear();
            v.reserve(steps);
        }
        // Every score entry is overwritten by the rollout: keep the buffer
        // as it is when its size fits (no memset per rollout).
        if with_scores {
            self.scores.resize(steps * k, 0.0);
        } else {
            self.scores.clear();
        }
    }
}

/// Checks θ against a policy: right length, finite.
pub fn check_theta<P: LinearPolicy + ?Sized>(
    policy: &P,
    theta: &[f64],
) -> Result<(), PrimitiveError> {
    length("theta", policy.num_params(), theta.len())?;
    all_finite("theta", theta)
}

/// Runs `policy` with parameters `theta` for `steps` steps (`steps ≤ num_steps`).
///
/// With `noise = Some((exploration, rng))` the applied acceleration is
/// `u_k = μ_k + ε_k` (Eq. 10) and the exact scores ψ_k are recorded (docs/definition.md §1);
/// with `None` the noise-free movement is run and no scores are written.
/// `reward(k, q_k, q̇_k, u_k)` is called with the state before the action
/// (docs/definition.md §2.3).
pub fn rollout<P, R, F>(
    policy: &P,
    theta: &[f64],
    noise: Option<(&Exploration, &mut R)>,
    steps: usize,
    mut reward: F,
    out: &mut Rollout,
) -> Result<(), PrimitiveError>
where
    P: LinearPolicy + ?Sized,
    R: Rng + ?Sized,
    F: FnMut(usize, f64, f64, f64) -> f64,
{
    check_theta(policy, theta)?;
    if steps > policy.num_steps() {
        return Err(PrimitiveError::InvalidCount {
            name: "steps",
            value: steps,
            reason: "exceeds the steps the policy is tabulated for",
        });
    }
    let kdim = policy.num_params();
    let dt = policy.dt();
    out.reset(kdim, steps, noise.is_some());
    let mut state = policy.initial_state();
    match noise {
        None => {
            for k in 0..steps {
                let (q, qd) = policy.kinematics(&state);
                let u = policy.mean(k, &state, theta);
                out.t.push(k as f64 * dt);
                out.q.push(q);
                out.qd.push(qd);
                out.qdd.push(u);
                out.rewards.push(reward(k, q, qd, u));
                policy.advance(&mut state, u);
            }
        }
        Some((exploration, rng)) => {
            let mut ns = exploration.start();
            let mut prev_e = 0.0;
            for k in 0..steps {
                let (q, qd) = policy.kinematics(&state);
                let b = policy.jacobian(k);
                let mu = policy.offset(k, &state) + dot(b, theta);
                let e = exploration.sample(&mut ns, rng);
                let u = mu + e;
                let prev = (k > 0).then(|| (prev_e, policy.jacobian(k - 1)));
                exploration.score(e, b, prev, &mut out.scores[k * kdim..(k + 1) * kdim]);
                prev_e = e;
                out.t.push(k as f64 * dt);
                out.q.push(q);
                out.qd.push(qd);
                out.qdd.push(u);
                out.rewards.push(reward(k, q, qd, u));
                policy.advance(&mut state, u);
            }
        }
    }
    Ok(())
}

/// One recorded episode of several DOFs (e.g. the 7 DMPs of the arm).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MultiRollout {
    /// Number of DOFs.
    pub num_dofs: usize,
    /// Total number of parameters (Σ over DOFs).
    pub num_params: usize,
    /// Desired positions, step-major (`q[k*dofs + j]`).
    pub q: Vec<f64>,
    /// Desired velocities, step-major.
    pub qd: Vec<f64>,
    /// Desired accelerations (applied, with exploration), step-major.
    pub qdd: Vec<f64>,
    /// Scores, step-major over the concatenated parameter vector; empty without noise.
    pub scores: Vec<f64>,
}

impl MultiRollout {
    /// Number of steps.
    pub fn len(&self) -> usize {
        self.q.len().checked_div(self.num_dofs).unwrap_or(0)
    }

    /// Whether empty.
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }
}

/// How exploration noise is drawn across DOFs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NoiseSharing {
    /// One ε_k for every DOF (Section 5.2: "the same random number generator for
    /// exploration across all seven motor primitives"), scaled by each DOF's σ.
    #[default]
    Shared,
    /// Independent ε_{k,j} for each DOF, drawn in DOF order from the one stream.
    Independent,
}

/// Runs several DOFs, each with its own policy and slice of θ, for `steps` steps.
///
/// `theta` is the concatenation of the DOFs' parameters. With noise, every DOF
/// uses its own [`Exploration`] (`explorations[j]`); with [`NoiseSharing::Shared`]
/// the standard normal draw η_k is common to all DOFs. Each DOF's scores are the
/// exact scores of its own marginal policy (docs/definition.md §1), as the paper's per-DOF
/// (block-diagonal) treatment requires.
pub fn rollout_multi<P, R>(
    policies: &[P],
    theta: &[f64],
    noise: Option<(&[Exploration], NoiseSharing, &mut R)>,
    steps: usize,
    out: &mut MultiRollout,
) -> Result<(), PrimitiveError>
where
    P: LinearPolicy,
    R: Rng + ?Sized,
{
    let dofs = policies.len();
    let total: usize = policies.iter().map(|p| p.num_params()).sum();
    length("theta", total, theta.len())?;
    all_finite("theta", theta)?;
    if policies.iter().any(|p| steps > p.num_steps()) {
        return Err(PrimitiveError::InvalidCount {
            name: "steps",
            value: steps,
            reason: "exceeds the steps the policy is tabulated for",
        });
    }
    if let Some((ex, _, _)) = &noise {
        length("explorations", dofs, ex.len())?;
    }
    out.num_dofs = dofs;
    out.num_params = total;
    out.q.clear();
    out.qd.clear();
    out.qdd.clear();
    out.scores.clear();
    out.q.resize(steps * dofs, 0.0);
    out.qd.resize(steps * dofs, 0.0);
    out.qdd.resize(steps * dofs, 0.0);
    let mut offsets = Vec::with_capacity(dofs);
    let mut acc = 0;
    for p in policies {
        offsets.push(acc);
        acc += p.num_params();
    }
    let mut states: Vec<P::State> = policies.iter().map(|p| p.initial_state()).collect();
    match noise {
        None => {
            for k in 0..steps {
                for (j, p) in policies.iter().enumerate() {
                    let th = &theta[offsets[j]..offsets[j] + p.num_params()];
                    let (q, qd) = p.kinematics(&states[j]);
                    let u = p.mean(k, &states[j], th);
                    out.q[k * dofs + j] = q;
                    out.qd[k * dofs + j] = qd;
                    out.qdd[k * dofs + j] = u;
                    p.advance(&mut states[j], u);
                }
            }
        }
        Some((explorations, sharing, rng)) => {
            out.scores.resize(steps * total, 0.0);
            let mut noise_states: Vec<_> = explorations.iter().map(|e| e.start()).collect();
            let mut prev_e = vec![0.0; dofs];
            for k in 0..steps {
                let eta_shared = match sharing {
                    NoiseSharing::Shared => Some(StandardNormal.sample(&mut *rng)),
                    NoiseSharing::Independent => None,
                };
                for (j, p) in policies.iter().enumerate() {
                    let nj = p.num_params();
                    let th = &theta[offsets[j]..offsets[j] + nj];
                    let (q, qd) = p.kinematics(&states[j]);
                    let b = p.jacobian(k);
                    let mu = p.offset(k, &states[j]) + dot(b, th);
                    let ex = &explorations[j];
                    let e = match eta_shared {
                        Some(eta) => ex.scaled(&mut noise_states[j], eta),
                        None => ex.sample(&mut noise_states[j], rng),
                    };
                    let prev = (k > 0).then(|| (prev_e[j], p.jacobian(k - 1)));
                    let row = &mut out.scores[k * total + offsets[j]..k * total + offsets[j] + nj];
                    ex.score(e, b, prev, row);
                    prev_e[j] = e;
                    let u = mu + e;
                    out.q[k * dofs + j] = q;
                    out.qd[k * dofs + j] = qd;
                    out.qdd[k * dofs + j] = u;
                    p.advance(&mut states[j], u);
                }
            }
        }
    }
    Ok(())
}
