//! The 1-DOF benchmarks of Section 5.1 as a [`Task`] of the learning loop
//! ([`motorskill_estimators::learn`]), with their exact optimum, so that the
//! loop reports the normalised gap (docs/definition.md §2.4).

use motorskill_estimators::learn::{Sample, Task, TaskError as LoopTaskError};
use motorskill_primitives::exploration::Exploration;
use rand_chacha::ChaCha8Rng;

use crate::benchmark::{Benchmark, Optimum, TaskError};

/// A 1-DOF benchmark with its optimum, as a [`Task`].
#[derive(Debug, Clone)]
pub struct BenchmarkTask {
    bench: Benchmark,
    optimum: Optimum,
}

impl BenchmarkTask {
    /// Wraps a benchmark and computes its optimum.
    pub fn new(bench: Benchmark) -> Result<Self, TaskError> {
        let optimum = bench.optimum()?;
        Ok(Self { bench, optimum })
    }

    /// The benchmark.
    pub fn benchmark(&self) -> &Benchmark {
        &self.bench
    }

    /// Its optimum.
    pub fn optimum(&self) -> &Optimum {
        &self.optimum
    }
}

impl Task for BenchmarkTask {
    fn num_params(&self) -> usize {
        self.bench.num_params()
    }
    fn num_steps(&self) -> usize {
        self.bench.num_steps()
    }
    fn initial_theta(&self) -> Vec<f64> {
        self.bench.theta0().to_vec()
    }
    fn explore(
        &self,
        theta: &[f64],
        exploration: &Exploration,
        rng: &mut ChaCha8Rng,
    ) -> Result<Sample, LoopTaskError> {
        let mut out = motorskill_primitives::rollout::Rollout::default();
        self.bench
            .rollout(theta, Some((exploration, rng)), &mut out)
            .map_err(LoopTaskError::failed)?;
        Ok(Sample {
            sim_steps: out.len() as u64,
            scores: out.scores,
            rewards: out.rewards,
            block_returns: Vec::new(),
        })
    }
    fn evaluate(&self, theta: &[f64]) -> Result<(f64, u64), LoopTaskError> {
        Ok((
            self.bench
                .noise_free_return(theta)
                .map_err(LoopTaskError::failed)?,
            self.bench.num_steps() as u64,
        ))
    }
    fn gap(&self, j: f64) -> Option<f64> {
        Some(self.bench.gap(j, &self.optimum))
    }
}
