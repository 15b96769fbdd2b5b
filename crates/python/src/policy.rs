//! The movement representations behind `motorskill.Dmp` and
//! `motorskill.Spline`, in Rust: several DOFs on one time grid, rolled out
//! noise-free or with exploration on the accelerations (Eq. 10) and their
//! exact scores, in parallel with one random stream per rollout.

use motorskill_estimators::learn::rollout_rng;
use motorskill_primitives::dmp::{DmpConfig, MultiDmp};
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::imitation::{Demonstration, FitMethod, fit_dmp, fit_spline_nodes};
use motorskill_primitives::rollout::{MultiRollout, NoiseSharing, rollout_multi};
use motorskill_primitives::spline::{SplineConfig, SplinePolicy};
use motorskill_primitives::{LinearPolicy, PrimitiveError};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Several DOFs of one representation.
#[derive(Debug, Clone)]
pub enum Model {
    /// DMPs sharing one canonical system (Appendix, Eqs. A.1–A.7).
    Dmp(MultiDmp),
    /// One PD-tracked cubic spline per DOF (Eq. 8, Section 5.1).
    Spline(Vec<SplinePolicy>),
}

/// A batch of rollouts, step-major per rollout: `q[(m·S + k)·D + j]`.
#[derive(Debug, Clone, Default)]
pub struct Trajectories {
    /// Rollouts n.
    pub n: usize,
    /// Steps S.
    pub steps: usize,
    /// DOFs D.
    pub dofs: usize,
    /// Parameters K (all DOFs).
    pub params: usize,
    /// Positions, n × S × D.
    pub q: Vec<f64>,
    /// Velocities, n × S × D.
    pub qd: Vec<f64>,
    /// Accelerations (applied, with exploration), n × S × D.
    pub qdd: Vec<f64>,
    /// Scores ψ_k, n × S × K (empty without exploration).
    pub scores: Vec<f64>,
}

/// Exploration of a batch: σ per DOF, shared or independent draws, the
/// random stream of rollout m being `rollout_rng(seed, iteration, m)`.
#[derive(Debug, Clone)]
pub struct Noise {
    /// One exploration per DOF.
    pub explorations: Vec<Exploration>,
    /// Shared or independent draws across DOFs.
    pub sharing: NoiseSharing,
    /// Seed.
    pub seed: u64,
    /// Stream iteration.
    pub iteration: u64,
}

impl Model {
    /// DOFs D.
    pub fn dofs(&self) -> usize {
        match self {
            Model::Dmp(d) => d.num_dofs(),
            Model::Spline(s) => s.len(),
        }
    }

    /// Parameters per DOF.
    pub fn params_per_dof(&self) -> usize {
        match self {
            Model::Dmp(d) => d.params_per_dof(),
            Model::Spline(s) => s[0].num_params(),
        }
    }

    /// All parameters K.
    pub fn params(&self) -> usize {
        self.dofs() * self.params_per_dof()
    }

    /// Steps S.
    pub fn steps(&self) -> usize {
        match self {
            Model::Dmp(d) => d.num_steps(),
            Model::Spline(s) => s[0].num_steps(),
        }
    }

    /// Time step.
    pub fn dt(&self) -> f64 {
        match self {
            Model::Dmp(d) => d.dof(0).dt(),
            Model::Spline(s) => s[0].dt(),
        }
    }

    fn run_one(
        &self,
        theta: &[f64],
        noise: Option<(&Noise, usize)>,
        out: &mut MultiRollout,
    ) -> Result<(), PrimitiveError> {
        let steps = self.steps();
        let mut rng: Option<ChaCha8Rng> =
            noise.map(|(n, m)| rollout_rng(n.seed, n.iteration, m as u32));
        let noise = match (noise, rng.as_mut()) {
            (Some((n, _)), Some(r)) => Some((n.explorations.as_slice(), n.sharing, r)),
            _ => None,
        };
        match self {
            Model::Dmp(d) => rollout_multi(d.dofs(), theta, noise, steps, out),
            Model::Spline(s) => rollout_multi(s, theta, noise, steps, out),
        }
    }

    /// Rolls out `n` parameter vectors (`thetas`, n × K; one row for all
    /// when it has K values), with `noise` or noise-free, in parallel.
    pub fn rollouts(
        &self,
        thetas: &[f64],
        n: usize,
        noise: Option<&Noise>,
    ) -> Result<Trajectories, PrimitiveError> {
        let k = self.params();
        let (steps, dofs) = (self.steps(), self.dofs());
        let shared = thetas.len() == k;
        let per = steps * dofs;
        let per_scores = if noise.is_some() { steps * k } else { 0 };
        let mut t = Trajectories {
            n,
            steps,
            dofs,
            params: k,
            q: vec![0.0; n * per],
            qd: vec![0.0; n * per],
            qdd: vec![0.0; n * per],
            scores: vec![0.0; n * per_scores],
        };
        // Each rollout writes its own slices of the batch; one rollout
        // buffer per worker thread, reused.
        let mut scores_chunks: Vec<&mut [f64]> = if per_scores > 0 {
            t.scores.chunks_mut(per_scores).collect()
        } else {
            (0..n).map(|_| &mut [][..]).collect()
        };
        t.q.par_chunks_mut(per.max(1))
            .zip(t.qd.par_chunks_mut(per.max(1)))
            .zip(t.qdd.par_chunks_mut(per.max(1)))
            .zip(scores_chunks.par_iter_mut())
            .enumerate()
            .try_for_each_init(MultiRollout::default, |out, (m, (((q, qd), qdd), sc))| {
                let th = if shared {
                    thetas
                } else {
                    &thetas[m * k..(m + 1) * k]
                };
                self.run_one(th, noise.map(|nz| (nz, m)), out)?;
                q.copy_from_slice(&out.q);
                qd.copy_from_slice(&out.qd);
                qdd.copy_from_slice(&out.qdd);
                sc.copy_from_slice(&out.scores);
                Ok::<(), PrimitiveError>(())
            })?;
        Ok(t)
    }

    /// One-shot imitation (Section 5.2, footnote 12): per DOF, the weights
    /// (DMP: ridge regression of Ijspeert et al.'s target; spline: least
    /// squares on positions and velocities) fitted to `y` (T × D) sampled
    /// every `dt`, with velocities and accelerations by [`differentiate`].
    pub fn fit(&self, dt: f64, y: &[f64], samples: usize) -> Result<Vec<f64>, PrimitiveError> {
        let dofs = self.dofs();
        let mut theta = Vec::with_capacity(self.params());
        for j in 0..dofs {
            let q: Vec<f64> = (0..samples).map(|i| y[i * dofs + j]).collect();
            let qd = differentiate(&q, dt);
            let qdd = differentiate(&qd, dt);
            let demo = Demonstration::new(dt, q, qd, qdd)?;
            match self {
                Model::Dmp(d) => theta.extend(fit_dmp(d.dof(j), &demo, FitMethod::default())?),
                Model::Spline(s) => theta.extend(fit_spline_nodes(&s[j], &demo, 1e-2)?),
            }
        }
        Ok(theta)
    }
}

/// Forward differences, `(x[i+1] − x[i]) / dt`, the last one repeated:
/// the inverse of the primitives' explicit Euler step (q ← q + dt·q̇,
/// q̇ ← q̇ + dt·q̈), so that a sampled movement the primitive can represent
/// is imitated exactly.
pub fn differentiate(x: &[f64], dt: f64) -> Vec<f64> {
    let n = x.len();
    let mut d: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]) / dt).collect();
    d.push(if n >= 2 { d[n - 2] } else { 0.0 });
    d
}

/// The DMP configuration of a movement of `duration` seconds sampled every
/// `dt` and tabulated for `steps` steps: docs/definition.md §2.1's τ = 0.5
/// spans 1 s, so τ = 0.5 / duration, with the basis centres spread over
/// the movement.
pub fn dmp_config(
    num_basis: usize,
    duration: f64,
    dt: f64,
    steps: Option<usize>,
) -> Result<DmpConfig, PrimitiveError> {
    for (name, v) in [("duration", duration), ("dt", dt)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(PrimitiveError::InvalidParameter {
                name,
                value: v,
                reason: "must be finite and > 0",
            });
        }
    }
    let movement = (duration / dt).round().max(1.0) as usize;
    let steps = steps.unwrap_or(movement + 1);
    Ok(DmpConfig::default()
        .tau(0.5 / duration)
        .dt(dt)
        .steps(steps, movement.min(steps.saturating_sub(1)).max(1))
        .num_basis(num_basis))
}

/// Multi-DOF DMPs from `starts` and `goals`.
pub fn dmp_model(
    config: &DmpConfig,
    starts: &[f64],
    goals: &[f64],
) -> Result<Model, PrimitiveError> {
    check_ends(starts, goals)?;
    let pairs: Vec<(f64, f64)> = starts.iter().copied().zip(goals.iter().copied()).collect();
    Ok(Model::Dmp(MultiDmp::new(config, &pairs)?))
}

/// One spline per DOF from `starts` and `goals`.
pub fn spline_model(
    config: &SplineConfig,
    starts: &[f64],
    goals: &[f64],
) -> Result<Model, PrimitiveError> {
    check_ends(starts, goals)?;
    let mut v = Vec::with_capacity(starts.len());
    for (&s, &g) in starts.iter().zip(goals) {
        let mut c = config.clone().goal(g);
        c.start = s;
        v.push(c.build()?);
    }
    Ok(Model::Spline(v))
}

fn check_ends(starts: &[f64], goals: &[f64]) -> Result<(), PrimitiveError> {
    if starts.is_empty() {
        return Err(PrimitiveError::InvalidCount {
            name: "degrees of freedom",
            value: 0,
            reason: "at least one is needed",
        });
    }
    if starts.len() != goals.len() {
        return Err(PrimitiveError::SizeMismatch {
            what: "goals",
            expected: starts.len(),
            found: goals.len(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn imitation_reproduces_a_representable_movement() {
        let config = dmp_config(10, 1.0, 0.01, None).unwrap();
        let model = dmp_model(&config, &[0.0, 1.0], &[1.0, -0.5]).unwrap();
        let k = model.params();
        let theta: Vec<f64> = (0..k).map(|i| (i as f64 * 0.7).sin() * 20.0).collect();
        let t = model.rollouts(&theta, 1, None).unwrap();
        let fitted = model.fit(model.dt(), &t.q, t.steps).unwrap();
        let again = model.rollouts(&fitted, 1, None).unwrap();
        let err =
            t.q.iter()
                .zip(&again.q)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
        assert!(err < 1e-3, "max position error {err}");
    }

    #[test]
    fn exploring_rollouts_are_seeded_per_rollout() {
        let config = dmp_config(5, 0.5, 0.01, None).unwrap();
        let model = dmp_model(&config, &[0.0], &[1.0]).unwrap();
        let noise = Noise {
            explorations: vec![Exploration::white(1.0).unwrap()],
            sharing: NoiseSharing::Independent,
            seed: 3,
            iteration: 0,
        };
        let th = vec![0.0; model.params()];
        let a = model.rollouts(&th, 4, Some(&noise)).unwrap();
        let b = model.rollouts(&th, 2, Some(&noise)).unwrap();
        assert_eq!(
            a.q[..b.q.len()],
            b.q[..],
            "rollout m's noise does not depend on n"
        );
        assert_eq!(a.scores.len(), 4 * a.steps * model.params());
        assert_ne!(a.q[..a.steps], a.q[a.steps..2 * a.steps]);
    }
}
