//! Ask/tell over any [`Method`] that explores in parameter space, drawing
//! exactly what the learning loop ([`learn`](motorskill_estimators::learn::learn))
//! draws: the request of update `i` comes from the method's own stream
//! [`rollout_rng`]`(seed, i, u32::MAX)`, θ moves by the method's Δθ, and the
//! returns the method sees are the negated costs (the loop maximises
//! returns, pycma's users minimise costs).

use motorskill_estimators::EstimatorError;
use motorskill_estimators::learn::{Batch, Method, Problem, Request, rollout_rng};

/// Why an ask or a tell was refused: the one-line message for Python.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct AskTellError(pub String);

impl From<EstimatorError> for AskTellError {
    fn from(e: EstimatorError) -> Self {
        AskTellError(e.to_string())
    }
}

/// When [`AskTell::stop`] says the run is over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopCriteria {
    /// Stop once this many evaluations were told.
    pub max_evaluations: u64,
    /// Stop once a told cost is at most this.
    pub ftarget: f64,
}

impl Default for StopCriteria {
    /// At most 10⁶ evaluations, no target.
    fn default() -> Self {
        Self {
            max_evaluations: 1_000_000,
            ftarget: f64::NEG_INFINITY,
        }
    }
}

/// A parameter-space method driven from outside: [`ask`](Self::ask) for the
/// population, [`tell`](Self::tell) its costs.
pub struct AskTell {
    method: Box<dyn Method>,
    theta: Vec<f64>,
    seed: u64,
    /// Updates completed.
    iteration: u64,
    /// The offsets Δθ_i (n × K) of the next update, once drawn.
    pending: Option<Vec<f64>>,
    /// Whether the pending population was handed out by [`Self::ask`].
    asked: bool,
    evaluations: u64,
    best_x: Option<Vec<f64>>,
    best_cost: f64,
    criteria: StopCriteria,
}

impl std::fmt::Debug for AskTell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AskTell")
            .field("method", &self.method.name())
            .field("theta", &self.theta)
            .field("iteration", &self.iteration)
            .field("evaluations", &self.evaluations)
            .finish_non_exhaustive()
    }
}

impl AskTell {
    /// Starts `method` at the mean `x0` with the loop's `seed`; checks the
    /// method's options against the problem (K = `x0.len()`, one step).
    pub fn new(
        method: Box<dyn Method>,
        x0: Vec<f64>,
        seed: u64,
        criteria: StopCriteria,
    ) -> Result<Self, AskTellError> {
        if x0.is_empty() {
            return Err(AskTellError(
                "x0 is empty: at least 1 parameter is needed".into(),
            ));
        }
        if let Some(i) = x0.iter().position(|x| !x.is_finite()) {
            return Err(AskTellError(format!(
                "x0 holds a non-finite value at index {i}"
            )));
        }
        method
            .check(&Problem {
                num_params: x0.len(),
                num_steps: 1,
                blocks: None,
            })
            .map_err(|e| AskTellError(e.to_string()))?;
        Ok(Self {
            method,
            theta: x0,
            seed,
            iteration: 0,
            pending: None,
            asked: false,
            evaluations: 0,
            best_x: None,
            best_cost: f64::INFINITY,
            criteria,
        })
    }

    /// Number of parameters K.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.theta.len()
    }

    /// The method's name.
    #[must_use]
    pub fn name(&self) -> String {
        self.method.name()
    }

    /// The current mean θ.
    #[must_use]
    pub fn mean(&self) -> &[f64] {
        &self.theta
    }

    /// Updates completed.
    #[must_use]
    pub fn iteration(&self) -> u64 {
        self.iteration
    }

    /// Evaluations told so far.
    #[must_use]
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// The best parameters told so far, if any.
    #[must_use]
    pub fn best_x(&self) -> Option<&[f64]> {
        self.best_x.as_deref()
    }

    /// Their cost (+∞ before the first tell).
    #[must_use]
    pub fn best_cost(&self) -> f64 {
        self.best_cost
    }

    /// Why the run should stop, if it should: the evaluation budget or
    /// the target cost.
    #[must_use]
    pub fn stop(&self) -> Option<&'static str> {
        if self.evaluations >= self.criteria.max_evaluations {
            Some("max_evaluations")
        } else if self.best_cost <= self.criteria.ftarget {
            Some("ftarget")
        } else {
            None
        }
    }

    /// The population of the next update, n × K row-major, as θ + Δθ_i.
    /// Asking again before telling returns the same population.
    pub fn ask(&mut self) -> Result<Vec<f64>, AskTellError> {
        let offsets = self.draw()?;
        let x = self.population(&offsets);
        self.pending = Some(offsets);
        self.asked = true;
        Ok(x)
    }

    /// The size of the next population (drawing it, as the next
    /// [`Self::ask`] will return it).
    pub fn next_size(&mut self) -> Result<usize, AskTellError> {
        let offsets = self.draw()?;
        let n = offsets.len() / self.theta.len();
        self.pending = Some(offsets);
        Ok(n)
    }

    /// The pending offsets, drawn from the update's stream if not yet.
    fn draw(&mut self) -> Result<Vec<f64>, AskTellError> {
        if let Some(p) = self.pending.take() {
            return Ok(p);
        }
        let mut rng = rollout_rng(self.seed, self.iteration + 1, u32::MAX);
        match self.method.request(&self.theta, &mut rng)? {
            Request::Evaluate { offsets } => {
                let k = self.theta.len();
                if offsets.is_empty() || offsets.len() % k != 0 {
                    return Err(AskTellError(format!(
                        "{} asked for {} offsets, not a whole number of {k}-vectors",
                        self.method.name(),
                        offsets.len()
                    )));
                }
                Ok(offsets)
            }
            Request::Explore { .. } => Err(AskTellError(format!(
                "{} explores on the actions, not in parameter space: use motorskill.learn with a policy",
                self.method.name()
            ))),
        }
    }

    fn population(&self, offsets: &[f64]) -> Vec<f64> {
        offsets
            .chunks(self.theta.len())
            .flat_map(|d| self.theta.iter().zip(d).map(|(a, b)| a + b))
            .collect()
    }

    /// Tells the costs (minimised) of the asked population `x` (n × K
    /// row-major, as asked) and updates the method.
    pub fn tell(&mut self, x: &[f64], costs: &[f64]) -> Result<(), AskTellError> {
        let Some(offsets) = self.pending.as_deref().filter(|_| self.asked) else {
            return Err(AskTellError(
                "tell without ask: call ask() for the population first".into(),
            ));
        };
        let k = self.theta.len();
        let n = offsets.len() / k;
        if costs.len() != n {
            return Err(AskTellError(format!(
                "costs has length {}, expected {n} (one per asked solution)",
                costs.len()
            )));
        }
        if x.len() != n * k {
            return Err(AskTellError(format!(
                "the solutions have {} values, expected {n} × {k} as asked",
                x.len()
            )));
        }
        let asked = self.population(offsets);
        if let Some(i) = asked
            .iter()
            .zip(x)
            .position(|(a, b)| a.to_bits() != b.to_bits())
        {
            return Err(AskTellError(format!(
                "solution {} is not the one asked (tell the population of the last ask(), in its order)",
                i / k
            )));
        }
        if let Some(i) = costs.iter().position(|c| !c.is_finite()) {
            return Err(AskTellError(format!(
                "costs holds a non-finite value at index {i} ({})",
                costs[i]
            )));
        }
        let returns: Vec<f64> = costs.iter().map(|c| -c).collect();
        let update = self.method.update(
            &self.theta,
            Batch::Evaluated {
                offsets,
                returns: &returns,
            },
        )?;
        if update.delta.len() != k {
            return Err(AskTellError(format!(
                "{} returned a parameter change of length {}, expected {k}",
                self.method.name(),
                update.delta.len()
            )));
        }
        let next: Vec<f64> = self
            .theta
            .iter()
            .zip(&update.delta)
            .map(|(t, d)| t + d)
            .collect();
        if next.iter().any(|t| !t.is_finite()) {
            return Err(AskTellError(format!(
                "learning diverged at iteration {} (non-finite parameters); use a smaller sigma0",
                self.iteration + 1
            )));
        }
        for (i, &c) in costs.iter().enumerate() {
            if c < self.best_cost {
                self.best_cost = c;
                self.best_x = Some(x[i * k..(i + 1) * k].to_vec());
            }
        }
        self.theta = next;
        self.iteration += 1;
        self.evaluations += n as u64;
        self.pending = None;
        self.asked = false;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Mutex;

    use motorskill_estimators::learn::MethodParams;
    use motorskill_estimators::learn::{LearnConfig, Sample, Task, TaskError, learn};
    use motorskill_primitives::exploration::Exploration;
    use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};
    use motorskill_sim::benchmark_task::BenchmarkTask;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::methods::{Options, build_method};

    /// The reach benchmark, recording every perturbed θ the loop evaluates.
    struct Recording {
        inner: BenchmarkTask,
        seen: Mutex<Vec<Vec<f64>>>,
    }

    impl Task for Recording {
        fn num_params(&self) -> usize {
            self.inner.num_params()
        }
        fn num_steps(&self) -> usize {
            self.inner.num_steps()
        }
        fn initial_theta(&self) -> Vec<f64> {
            self.inner.initial_theta()
        }
        fn explore(
            &self,
            theta: &[f64],
            exploration: &Exploration,
            rng: &mut ChaCha8Rng,
        ) -> Result<Sample, TaskError> {
            self.inner.explore(theta, exploration, rng)
        }
        fn evaluate(&self, theta: &[f64]) -> Result<(f64, u64), TaskError> {
            self.seen.lock().unwrap().push(theta.to_vec());
            self.inner.evaluate(theta)
        }
        fn evaluate_with_extras(
            &self,
            theta: &[f64],
        ) -> Result<(f64, u64, Vec<(&'static str, f64)>), TaskError> {
            // The loop's noise-free evaluation of θ: not a population member.
            let (j, s) = self.inner.evaluate(theta)?;
            Ok((j, s, Vec::new()))
        }
    }

    /// With the same seed, ask() yields exactly the parameter vectors that
    /// `motorskill learn`'s loop evaluates on the DMP reach benchmark, for
    /// every parameter-space method, and tell() keeps θ on the loop's path.
    #[test]
    fn ask_draws_what_learn_evaluates() {
        for (name, sigma) in [
            ("cmaes", 30.0),
            ("pibb", 10.0),
            ("power", 0.1),
            ("pgpe", 30.0),
            ("more", 10.0),
            ("reps", 30.0),
        ] {
            let task = Recording {
                inner: BenchmarkTask::new(
                    Benchmark::new(PolicyKind::Dmp, TaskKind::Reach).unwrap(),
                )
                .unwrap(),
                seen: Mutex::new(Vec::new()),
            };
            // As `motorskill learn --method NAME --sigma S --batch 12` builds it.
            let kind = name.parse().unwrap();
            let mut method = MethodParams::new(kind, sigma)
                .with_batch(12)
                .build()
                .unwrap();
            let config = LearnConfig::default().budget(120).seed(11);
            // One thread: the loop's evaluations are recorded in rollout order.
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .unwrap();
            let result = pool
                .install(|| learn(&task, method.as_mut(), &config, &mut []))
                .unwrap();
            let seen = task.seen.into_inner().unwrap();
            assert_eq!(seen.len() as u64, result.rollouts, "{name}");

            let method = build_method(name, sigma, Some(12), Options::default()).unwrap();
            let x0 = task.inner.initial_theta();
            let k = x0.len();
            let mut opt = AskTell::new(method, x0, 11, StopCriteria::default()).unwrap();
            let mut asked = Vec::new();
            while (opt.evaluations() as usize) < seen.len() {
                let x = opt.ask().unwrap();
                let costs: Vec<f64> = x
                    .chunks(k)
                    .map(|th| -task.inner.evaluate(th).unwrap().0)
                    .collect();
                asked.extend(x.chunks(k).map(<[f64]>::to_vec));
                opt.tell(&x, &costs).unwrap();
            }
            assert_eq!(asked.len(), seen.len(), "{name}");
            for (i, (a, s)) in asked.iter().zip(&seen).enumerate() {
                assert!(
                    a.iter().zip(s).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{name}: evaluation {i} differs"
                );
            }
            assert!(
                opt.mean()
                    .iter()
                    .zip(&result.theta)
                    .all(|(x, y)| x.to_bits() == y.to_bits()),
                "{name}: final θ differs"
            );
        }
    }

    #[test]
    fn tell_refuses_bad_input() {
        let method = build_method("cmaes", 0.5, Some(6), Options::default()).unwrap();
        let mut opt = AskTell::new(method, vec![1.0; 3], 0, StopCriteria::default()).unwrap();
        let err = opt.tell(&[0.0; 18], &[0.0; 6]).unwrap_err();
        assert!(err.0.starts_with("tell without ask"), "{err}");
        let x = opt.ask().unwrap();
        assert_eq!(
            opt.ask().unwrap(),
            x,
            "asking twice gives the same population"
        );
        assert_eq!(x.len(), 18);
        let err = opt.tell(&x, &[0.0; 5]).unwrap_err();
        assert_eq!(
            err.0,
            "costs has length 5, expected 6 (one per asked solution)"
        );
        let mut costs = [1.0; 6];
        costs[2] = f64::NAN;
        let err = opt.tell(&x, &costs).unwrap_err();
        assert_eq!(err.0, "costs holds a non-finite value at index 2 (NaN)");
        let mut other = x.clone();
        other[7] += 1.0;
        let err = opt.tell(&other, &[1.0; 6]).unwrap_err();
        assert!(
            err.0.starts_with("solution 2 is not the one asked"),
            "{err}"
        );
        opt.tell(&x, &[3.0, 1.0, 2.0, 4.0, 5.0, 6.0]).unwrap();
        assert_eq!(opt.best_cost(), 1.0);
        assert_eq!(opt.best_x().unwrap(), &x[3..6]);
        assert_eq!(opt.evaluations(), 6);
        assert!(
            AskTell::new(
                build_method("cmaes", 0.5, None, Options::default()).unwrap(),
                vec![f64::NAN],
                0,
                StopCriteria::default()
            )
            .is_err()
        );
    }
}
