//! A learning method of one's own on the library's loop, logged to MCAP.
//!
//! The method, defined here outside the workspace's crates, is a
//! (1+λ) evolution strategy with the 1/5 success rule: each update asks the
//! loop for noise-free evaluations ([`Request::Evaluate`]) of the current θ
//! and of λ = 10 Gaussian perturbations θ + s·N(0, I) (exploration in
//! parameter space, no noise on the actions); it moves to the best
//! perturbation if that beats θ, and widens s after a success and narrows it
//! after a failure (by factors chosen so that s stays put at a success rate
//! of 1/5). It implements [`Method`] and runs on [`learn`] exactly as the
//! paper's estimators do, here on the DMP reach benchmark.
//!
//! Every update is written to an MCAP run log by the command line's observer
//! ([`LogObserver`] on a [`RunLog`]); the log is then read back with
//! [`read_log`] and must hold one iteration record per update plus one for
//! the initial θ. `motorskill plot LOG` draws it, Foxglove opens it.
//!
//! The program prints the final gap and the log's path, and fails unless
//! the gap fell below 1e-2 (from 1 at θ0 = 0) within 1100 rollouts and the
//! log is complete.
//!
//! Run: `cargo run -p motorskill-examples --example custom_method [-- LOG.mcap]`
//! (the log goes to `motorskill-custom-method.mcap` in the system's
//! temporary directory by default).

use std::error::Error;
use std::path::PathBuf;

use motorskill_estimators::EstimatorError;
use motorskill_estimators::learn::{
    Batch, InvalidOption, LearnConfig, Method, Problem, Request, Update, learn,
};
use motorskill_log::{LogObserver, RunLog, read_log};
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// A (1+λ) evolution strategy with the 1/5 success rule.
#[derive(Debug, Clone)]
struct OnePlusLambda {
    /// Offspring per update λ.
    lambda: usize,
    /// Mutation size s (standard deviation of each perturbation entry).
    sigma: f64,
}

impl OnePlusLambda {
    /// Factor of s after a successful update; a failure divides s by its
    /// fourth root, so that s is stationary at a success rate of 1/5.
    const WIDEN: f64 = 1.5;
}

impl Method for OnePlusLambda {
    fn name(&self) -> String {
        format!("(1+{})-es", self.lambda)
    }

    fn check(&self, problem: &Problem<'_>) -> Result<(), InvalidOption> {
        if self.lambda == 0 {
            return Err(InvalidOption {
                name: "lambda",
                reason: "at least one offspring is needed".into(),
            });
        }
        if !(self.sigma.is_finite() && self.sigma > 0.0) {
            return Err(InvalidOption {
                name: "sigma",
                reason: format!("must be finite and > 0, got {}", self.sigma),
            });
        }
        if problem.num_params == 0 {
            return Err(InvalidOption {
                name: "parameters",
                reason: "the task has no parameters to perturb".into(),
            });
        }
        Ok(())
    }

    /// The parent θ (offset 0, to know J(θ)) and λ perturbations, n × K
    /// row-major. Draws only: `update` adapts s.
    fn request(&mut self, theta: &[f64], rng: &mut ChaCha8Rng) -> Result<Request, EstimatorError> {
        let k = theta.len();
        let mut offsets = vec![0.0; (1 + self.lambda) * k];
        for d in &mut offsets[k..] {
            let eta: f64 = StandardNormal.sample(rng);
            *d = self.sigma * eta;
        }
        Ok(Request::Evaluate { offsets })
    }

    fn update(&mut self, theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError> {
        let Batch::Evaluated { offsets, returns } = batch else {
            return Err(EstimatorError::WrongBatch {
                expected: "evaluated",
            });
        };
        let k = theta.len();
        // Row 0 is the parent itself (a zero offset): if no offspring beats
        // it, the step is zero.
        let mut best = 0;
        for (i, &j) in returns.iter().enumerate() {
            if j > returns[best] {
                best = i;
            }
        }
        let delta = offsets[best * k..(best + 1) * k].to_vec();
        if best > 0 {
            self.sigma *= Self::WIDEN;
        } else {
            self.sigma /= Self::WIDEN.powf(0.25);
        }
        Ok(Update {
            delta,
            gradient_norm: 0.0,
        })
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let path = std::env::args_os().nth(1).map_or_else(
        || std::env::temp_dir().join("motorskill-custom-method.mcap"),
        PathBuf::from,
    );
    let task = BenchmarkTask::new(Benchmark::new(PolicyKind::Dmp, TaskKind::Reach)?)?;
    let mut method = OnePlusLambda {
        lambda: 10,
        sigma: 1.0,
    };
    let config = LearnConfig::default().budget(1100).seed(2);

    let metadata = serde_json::json!({
        "example": "custom_method",
        "estimator": method.name(),
        "lambda": method.lambda,
        "initial_sigma": method.sigma,
        "policy": "dmp",
        "task": "reach",
        "budget": config.budget,
        "seed": config.seed,
    });
    let mut log = RunLog::create(&path, &metadata, env!("CARGO_PKG_VERSION"))?;
    // The observer borrows the log mutably until it is dropped (end of the
    // block); only then can the log be finished.
    let result = {
        let mut observer = LogObserver::new(&mut log, "");
        let result = learn(&task, &mut method, &config, &mut [&mut observer])?;
        if let Some(e) = observer.error.take() {
            return Err(e.into());
        }
        result
    };
    log.finish()?;

    let gap = result.final_gap.ok_or("the benchmark knows its optimum")?;
    println!(
        "{}: final gap {gap:.3e} after {} rollouts ({} updates, final s = {:.3})",
        method.name(),
        result.rollouts,
        result.iterations,
        method.sigma
    );
    println!("log: {}", path.display());

    let contents = read_log(&path)?;
    let run = contents.main_run().ok_or("the log holds no run")?;
    let records = run.iterations.len() as u64;
    if records != result.iterations + 1 {
        return Err(format!(
            "the log holds {records} iteration records, expected {} (updates + 1)",
            result.iterations + 1
        )
        .into());
    }
    let logged_gap = run.iterations.last().map(|r| r.gap);
    if logged_gap != Some(gap) {
        return Err(format!("the log's last gap {logged_gap:?} differs from {gap}").into());
    }
    if gap >= 1e-2 {
        return Err(format!("the final gap {gap:.3e} is not below 1e-2").into());
    }
    println!(
        "log read back: {records} iteration records = {} updates + 1",
        result.iterations
    );
    Ok(())
}
