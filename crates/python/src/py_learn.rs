//! `motorskill.learn`: the learning loop of Table 1 (the estimators crate's
//! [`learn`]) on a Python task.
//!
//! The task is a callable that takes one batch (a [`Rollouts`] of the
//! policy's desired trajectories, or an (n, K) array of parameter vectors
//! when there is no policy) and returns the batch's returns (maximised).
//! It is called once per update with the whole batch, from the thread that
//! called `learn`, with the GIL held only for the call: the loop asks the
//! method for the update's rollouts ([`Method::request`]); a wrapper around
//! the method runs the policy's rollouts in Rust (exploration on the
//! accelerations with their exact scores, Eq. 10, on the loop's random
//! streams), calls the task once, and the [`Task`] the loop drives hands
//! each rollout its result. A request the budget no longer covers is not
//! sent to Python (the loop ends without running it).

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use motorskill_estimators::EstimatorError;
use motorskill_estimators::learn::{
    Batch, InvalidOption, IterationInfo, LearnConfig, LearnError, LearnResult as LearnResultRs,
    Method, Observer, Problem, Request, Sample, Task, TaskError, Update, learn as run_loop,
};
use motorskill_log::{LogObserver, RunLog};
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::rollout::NoiseSharing;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand_chacha::ChaCha8Rng;

use crate::convert::{real_array, shape_str, to_array};
use crate::methods::build_method;
use crate::policy::{Model, Noise, Trajectories};
use crate::py_optimizer::{batch_of, options_from};
use crate::py_policy::Policy;
use crate::without_gil;

/// One batch of rollouts as the task sees it: the parameters of every
/// rollout and the policy's desired trajectories.
#[pyclass(module = "motorskill", frozen)]
pub struct Rollouts {
    /// Parameters of every rollout, (n, K).
    #[pyo3(get)]
    theta: Py<PyAny>,
    /// Time of every step, (S,).
    #[pyo3(get)]
    t: Py<PyAny>,
    /// Desired positions, (n, S, D).
    #[pyo3(get)]
    q: Py<PyAny>,
    /// Desired velocities, (n, S, D).
    #[pyo3(get)]
    qd: Py<PyAny>,
    /// Desired accelerations (with the exploration noise), (n, S, D).
    #[pyo3(get)]
    qdd: Py<PyAny>,
    /// True when the accelerations carry exploration noise.
    #[pyo3(get)]
    exploring: bool,
    n: usize,
}

#[pymethods]
impl Rollouts {
    /// Number of rollouts n.
    fn __len__(&self) -> usize {
        self.n
    }

    fn __repr__(&self) -> String {
        format!("Rollouts(n={}, exploring={})", self.n, self.exploring)
    }
}

/// The outcome of `motorskill.learn`.
#[pyclass(module = "motorskill", frozen)]
pub struct LearnResult {
    /// Final parameters θ, (K,).
    #[pyo3(get)]
    theta: Py<PyAny>,
    /// Noise-free return of the final parameters.
    #[pyo3(get)]
    final_return: f64,
    /// Learning rollouts used.
    #[pyo3(get)]
    rollouts: u64,
    /// Updates made.
    #[pyo3(get)]
    iterations: u64,
    /// Whether the run was stopped early (by a callback).
    #[pyo3(get)]
    stopped: bool,
    /// Rollouts used at every update (0 for the start), (U + 1,).
    #[pyo3(get)]
    history_rollouts: Py<PyAny>,
    /// Noise-free return at every update (the start first), (U + 1,).
    #[pyo3(get)]
    history_returns: Py<PyAny>,
    /// The MCAP log written, if one was asked for.
    #[pyo3(get)]
    log: Option<PathBuf>,
}

#[pymethods]
impl LearnResult {
    fn __repr__(&self) -> String {
        format!(
            "LearnResult(final_return={}, rollouts={}, iterations={}, stopped={})",
            self.final_return, self.rollouts, self.iterations, self.stopped
        )
    }
}

/// The Python side of a task: the callable and, if any, the policy whose
/// rollouts it is given.
struct Callable {
    task: Py<PyAny>,
    policy: Option<Model>,
    times: Vec<f64>,
}

impl Callable {
    /// Calls the task on a batch: `population` (n × K) and, with a policy,
    /// its trajectories; returns per-rollout rewards (n × S: with only the
    /// returns given, each rollout's return is its last step's reward).
    fn call(
        &self,
        py: Python<'_>,
        population: Vec<f64>,
        n: usize,
        trajectories: Option<Trajectories>,
        exploring: bool,
    ) -> PyResult<Vec<Vec<f64>>> {
        let k = population.len() / n.max(1);
        let theta = to_array(py, population, &[n, k])?;
        let arg: Py<PyAny> = match trajectories {
            None => theta.into_any().unbind(),
            Some(t) => {
                let shape = [t.n, t.steps, t.dofs];
                let st = self.times.len();
                let r = Rollouts {
                    theta: theta.into_any().unbind(),
                    t: to_array(py, self.times.clone(), &[st])?.into_any().unbind(),
                    q: to_array(py, t.q, &shape)?.into_any().unbind(),
                    qd: to_array(py, t.qd, &shape)?.into_any().unbind(),
                    qdd: to_array(py, t.qdd, &shape)?.into_any().unbind(),
                    exploring,
                    n,
                };
                Py::new(py, r)?.into_any()
            }
        };
        let out = self.task.bind(py).call1((arg,))?;
        let a = real_array(&out, "the task's returns", &[1, 2])?;
        let steps = self.policy.as_ref().map_or(1, Model::steps);
        let rewards: Vec<Vec<f64>> = match a.shape.as_slice() {
            [m] if *m == n => a
                .values
                .iter()
                .map(|&r| {
                    let mut v = vec![0.0; steps];
                    v[steps - 1] = r;
                    v
                })
                .collect(),
            [m, s] if *m == n && *s == steps => {
                a.values.chunks(steps).map(<[f64]>::to_vec).collect()
            }
            sh => {
                return Err(PyValueError::new_err(format!(
                    "the task returned shape {}, expected ({n},) (one return per rollout){}",
                    shape_str(sh),
                    if self.policy.is_some() {
                        format!(" or ({n}, {steps}) (one reward per step)")
                    } else {
                        String::new()
                    }
                )));
            }
        };
        for (m, r) in rewards.iter().enumerate() {
            if let Some(x) = r.iter().find(|x| !x.is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "the task returned a non-finite return for rollout {m} ({x})"
                )));
            }
        }
        Ok(rewards)
    }
}

/// What the wrapper prepared for the loop's current request.
#[derive(Default)]
struct Prepared {
    /// Explored rollouts: their samples, in rollout order.
    samples: Vec<Sample>,
    /// Evaluated perturbations: θ + Δθ_i row-major and their returns.
    population: Vec<f64>,
    returns: Vec<f64>,
    /// The task's exception, for rollout 0 (the one the loop reports).
    error: Option<PyErr>,
    failed: bool,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The method, wrapped so that each request is run on the Python task as
/// one batch before the loop hands its rollouts out.
struct Batched {
    inner: Box<dyn Method>,
    callable: Arc<Callable>,
    prepared: Arc<Mutex<Prepared>>,
    sharing: NoiseSharing,
    seed: u64,
    budget: u64,
    /// Rollouts of the requests made so far (each ran before the next was made).
    used: u64,
    last: u64,
}

impl Batched {
    fn new(
        inner: Box<dyn Method>,
        callable: &Arc<Callable>,
        prepared: &Arc<Mutex<Prepared>>,
        sharing: NoiseSharing,
        seed: u64,
        budget: usize,
    ) -> Self {
        Batched {
            inner,
            callable: Arc::clone(callable),
            prepared: Arc::clone(prepared),
            sharing,
            seed,
            budget: budget as u64,
            used: 0,
            last: 0,
        }
    }

    fn prepare(&self, theta: &[f64], request: &Request, stream: u64) -> Prepared {
        let k = theta.len();
        let mut p = Prepared::default();
        let result: PyResult<()> = (|| {
            match request {
                Request::Explore {
                    exploration,
                    rollouts,
                } => {
                    let Some(model) = &self.callable.policy else {
                        return Err(PyValueError::new_err(
                            "this method explores on the actions and needs policy= (a motorskill.Dmp or Spline)",
                        ));
                    };
                    let noise = Noise {
                        explorations: vec![*exploration; model.dofs()],
                        sharing: self.sharing,
                        seed: self.seed,
                        iteration: stream,
                    };
                    let t = model
                        .rollouts(theta, *rollouts, Some(&noise))
                        .map_err(|e| PyValueError::new_err(e.to_string()))?;
                    let scores = t.scores.clone();
                    let population: Vec<f64> =
                        (0..*rollouts).flat_map(|_| theta.iter().copied()).collect();
                    let rewards = Python::attach(|py| {
                        self.callable.call(py, population, *rollouts, Some(t), true)
                    })?;
                    let per = model.steps() * k;
                    p.samples = rewards
                        .into_iter()
                        .enumerate()
                        .map(|(m, r)| Sample {
                            scores: scores[m * per..(m + 1) * per].to_vec(),
                            rewards: r,
                            block_returns: Vec::new(),
                            sim_steps: model.steps() as u64,
                        })
                        .collect();
                }
                Request::Evaluate { offsets } => {
                    let n = offsets.len() / k.max(1);
                    p.population = offsets
                        .chunks(k.max(1))
                        .flat_map(|d| theta.iter().zip(d).map(|(a, b)| a + b))
                        .collect();
                    let rewards = self.evaluate_population(p.population.clone(), n)?;
                    p.returns = rewards.iter().map(|r| r.iter().sum()).collect();
                }
            }
            Ok(())
        })();
        if let Err(e) = result {
            p.error = Some(e);
            p.failed = true;
        }
        p
    }

    fn evaluate_population(&self, population: Vec<f64>, n: usize) -> PyResult<Vec<Vec<f64>>> {
        let trajectories = match &self.callable.policy {
            Some(model) => Some(
                model
                    .rollouts(&population, n, None)
                    .map_err(|e| PyValueError::new_err(e.to_string()))?,
            ),
            None => None,
        };
        Python::attach(|py| self.callable.call(py, population, n, trajectories, false))
    }
}

impl Method for Batched {
    fn name(&self) -> String {
        self.inner.name()
    }

    fn check(&self, problem: &Problem<'_>) -> Result<(), InvalidOption> {
        self.inner.check(problem)
    }

    fn request(&mut self, theta: &[f64], rng: &mut ChaCha8Rng) -> Result<Request, EstimatorError> {
        let stream = rng.get_stream() >> 32;
        let request = self.inner.request(theta, rng)?;
        let n = request.rollouts(theta.len()) as u64;
        // The loop runs this request only if the budget covers it.
        self.used += self.last;
        self.last = n;
        if n > 0 && self.used + n <= self.budget {
            *lock(&self.prepared) = self.prepare(theta, &request, stream);
        }
        Ok(request)
    }

    fn update(&mut self, theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError> {
        self.inner.update(theta, batch)
    }
}

/// The task the loop drives: hands out what [`Batched`] prepared, and
/// calls Python itself only for the noise-free evaluation of θ.
struct PreparedTask {
    callable: Arc<Callable>,
    prepared: Arc<Mutex<Prepared>>,
    theta0: Vec<f64>,
    steps: usize,
}

fn failed(p: &mut Prepared, first: bool) -> TaskError {
    match (first, p.error.take()) {
        (true, Some(e)) => TaskError::failed(e),
        _ => "the task failed on another rollout of the batch".into(),
    }
}

impl Task for PreparedTask {
    fn num_params(&self) -> usize {
        self.theta0.len()
    }

    fn num_steps(&self) -> usize {
        self.steps
    }

    fn initial_theta(&self) -> Vec<f64> {
        self.theta0.clone()
    }

    fn explore(
        &self,
        _theta: &[f64],
        _exploration: &Exploration,
        rng: &mut ChaCha8Rng,
    ) -> Result<Sample, TaskError> {
        let m = (rng.get_stream() & 0xFFFF_FFFF) as usize;
        let mut p = lock(&self.prepared);
        if p.failed {
            return Err(failed(&mut p, m == 0));
        }
        p.samples
            .get(m)
            .cloned()
            .ok_or_else(|| format!("internal error: rollout {m} was not prepared").into())
    }

    fn evaluate(&self, theta: &[f64]) -> Result<(f64, u64), TaskError> {
        let mut p = lock(&self.prepared);
        let k = theta.len().max(1);
        let i = p.population.chunks(k).position(|row| {
            row.iter()
                .zip(theta)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        });
        if p.failed {
            return Err(failed(&mut p, i == Some(0)));
        }
        match i {
            Some(i) => Ok((p.returns[i], self.steps as u64)),
            None => Err("internal error: θ is not in the prepared population".into()),
        }
    }

    fn evaluate_with_extras(
        &self,
        theta: &[f64],
    ) -> Result<(f64, u64, Vec<(&'static str, f64)>), TaskError> {
        let trajectories = match &self.callable.policy {
            Some(model) => Some(model.rollouts(theta, 1, None)?),
            None => None,
        };
        let rewards = Python::attach(|py| {
            self.callable
                .call(py, theta.to_vec(), 1, trajectories, false)
        })
        .map_err(TaskError::failed)?;
        Ok((rewards[0].iter().sum(), self.steps as u64, Vec::new()))
    }
}

/// A loop error as a Python exception: the task's own exception as
/// raised, the others with the CLI's one-line message.
fn loop_error(e: LearnError) -> PyErr {
    match e {
        LearnError::Task(t) => {
            let source = match t {
                TaskError::Diverged { source } | TaskError::Failed { source } => source,
                other => return PyRuntimeError::new_err(other.to_string()),
            };
            match source.downcast::<PyErr>() {
                Ok(py_err) => *py_err,
                Err(other) => PyRuntimeError::new_err(other.to_string()),
            }
        }
        LearnError::InvalidOption(o) => PyValueError::new_err(o.to_string()),
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

/// Learns with `method` on a Python `task` through the loop of Table 1.
///
/// With a `policy` (a Dmp or Spline), the task is called with a
/// `Rollouts` batch of its trajectories; without one (parameter-space
/// methods only), with an (n, K) array of parameter vectors. It returns
/// the returns (maximised) as an (n,) array, or per-step rewards (n, S).
/// `sigma` is the exploration: σ on the accelerations for reinforce,
/// gpomdp, enac, enac-tv; σ0 of the perturbations for cmaes, pibb, power,
/// pgpe, more; the perturbation δ for fd. `callback(iteration, rollouts,
/// noise_free_return, theta)` is called after every update; returning
/// True stops the run. `log` writes the run's MCAP log (the CLI's
/// [`LogObserver`]: one iteration record and the rollout returns per
/// update, the settings and the results); a run stopped by an exception
/// (the task's, the callback's, Ctrl-C) keeps its log as a partial one
/// (beside an existing file, as `NAME.partial.mcap`).
#[pyfunction]
#[pyo3(signature = (task, method="enac", *, sigma, policy=None, x0=None, budget=1000, seed=0, batch=None, popsize=None, pegasus=false, shared_noise=false, callback=None, log=None, **options))]
#[allow(clippy::too_many_arguments)]
pub fn learn(
    py: Python<'_>,
    task: Py<PyAny>,
    method: &str,
    sigma: f64,
    policy: Option<PyRef<'_, Policy>>,
    x0: Option<&Bound<'_, PyAny>>,
    budget: usize,
    seed: u64,
    batch: Option<usize>,
    popsize: Option<usize>,
    pegasus: bool,
    shared_noise: bool,
    callback: Option<Py<PyAny>>,
    log: Option<PathBuf>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<LearnResult> {
    if !task.bind(py).is_callable() {
        return Err(pyo3::exceptions::PyTypeError::new_err(
            "task must be callable (a batch in, its returns out)",
        ));
    }
    let kind = crate::methods::parse_kind(method).map_err(|e| PyValueError::new_err(e.0))?;
    if kind.explores_actions() && policy.is_none() {
        return Err(PyValueError::new_err(format!(
            "{method} explores on the actions and needs policy= (a motorskill.Dmp or Spline)"
        )));
    }
    let inner = build_method(
        method,
        sigma,
        batch_of(popsize, batch)?,
        options_from(options)?,
    )
    .map_err(|e| PyValueError::new_err(e.0))?;
    let theta0 = initial_theta(x0, policy.as_deref())?;
    let (model, times) = match &policy {
        Some(p) => (Some(p.model.clone()), p.times()),
        None => (None, Vec::new()),
    };
    drop(policy);
    let steps = model.as_ref().map_or(1, Model::steps);
    let callable = Arc::new(Callable {
        task,
        policy: model,
        times,
    });
    let prepared = Arc::new(Mutex::new(Prepared::default()));
    let sharing = if shared_noise {
        NoiseSharing::Shared
    } else {
        NoiseSharing::Independent
    };
    let mut method = Batched::new(inner, &callable, &prepared, sharing, seed, budget);
    let task = PreparedTask {
        callable,
        prepared,
        theta0,
        steps,
    };
    let config = LearnConfig::default()
        .budget(budget)
        .seed(seed)
        .pegasus(pegasus);
    // Ctrl-C and the callback, once per update, with the GIL held only for them.
    let mut interrupted: Option<PyErr> = None;
    let mut watch = |info: &IterationInfo<'_>| -> ControlFlow<()> {
        match signals_and_callback(callback.as_ref(), info) {
            Ok(false) => ControlFlow::Continue(()),
            Ok(true) => ControlFlow::Break(()),
            Err(e) => {
                interrupted = Some(e);
                ControlFlow::Break(())
            }
        }
    };
    let settings = serde_json::json!({
        "command": "motorskill.learn (Python)",
        "settings": {
            "method": method.name(), "sigma": sigma, "budget": budget, "seed": seed,
            "batch": batch.or(popsize), "pegasus": pegasus, "shared_noise": shared_noise,
            "num_params": task.theta0.len(), "num_steps": steps,
        },
    });
    let mut run_log = open_log(log.as_deref(), &settings)?;
    let (result, log_error) = without_gil(py, || {
        let mut log_obs = run_log.as_mut().map(|l| LogObserver::new(l, ""));
        let mut observers: Vec<&mut dyn Observer> = vec![&mut watch];
        if let Some(o) = log_obs.as_mut() {
            observers.push(o);
        }
        let r = run_loop(&task, &mut method, &config, &mut observers);
        (r, log_obs.and_then(|o| o.error))
    })?;
    let failure: Option<PyErr> = match (interrupted, log_error, &result) {
        (Some(e), _, _) => Some(e),
        (None, Some(e), _) => Some(PyRuntimeError::new_err(format!(
            "writing the MCAP log failed: {e}"
        ))),
        _ => None,
    };
    let written = match run_log {
        None => None,
        Some(l) => Some(finish_log(l, failure.as_ref(), &result)?),
    };
    if let Some(e) = failure {
        return Err(e);
    }
    result_of(py, result.map_err(loop_error)?, written)
}

/// Once per update, with the GIL: Ctrl-C (an error) and the user's
/// `callback(iteration, rollouts, noise_free_return, theta)`; true when
/// the callback asks to stop.
fn signals_and_callback(callback: Option<&Py<PyAny>>, info: &IterationInfo<'_>) -> PyResult<bool> {
    Python::attach(|py| {
        py.check_signals()?;
        let Some(cb) = callback else {
            return Ok(false);
        };
        let theta = to_array(py, info.theta.to_vec(), &[info.theta.len()])?;
        cb.bind(py)
            .call1((info.iteration, info.rollouts, info.noise_free_return, theta))
            .and_then(|r| r.is_truthy())
    })
}

/// The run's MCAP log at `path`, if one was asked for, opened with the
/// run's settings.
fn open_log(
    path: Option<&std::path::Path>,
    settings: &serde_json::Value,
) -> PyResult<Option<RunLog>> {
    path.map(|p| {
        RunLog::create(p, settings, env!("CARGO_PKG_VERSION"))
            .map_err(|e| PyValueError::new_err(e.to_string()))
    })
    .transpose()
}

/// The initial parameter vector: `x0` (checked against the policy), else
/// the policy's own parameters.
fn initial_theta(x0: Option<&Bound<'_, PyAny>>, policy: Option<&Policy>) -> PyResult<Vec<f64>> {
    let theta0 = match (x0, policy) {
        (Some(x), _) => {
            let a = real_array(x, "x0", &[1])?;
            if let Some(p) = policy
                && a.values.len() != p.model.params()
            {
                return Err(PyValueError::new_err(format!(
                    "x0 has shape {}, expected ({},) (the policy's parameters)",
                    shape_str(&a.shape),
                    p.model.params()
                )));
            }
            crate::convert::finite("x0", &a.values)?;
            a.values
        }
        (None, Some(p)) => p.theta.clone(),
        (None, None) => {
            return Err(PyValueError::new_err(
                "x0 is needed without a policy (the initial parameter vector)",
            ));
        }
    };
    if theta0.is_empty() {
        return Err(PyValueError::new_err(
            "x0 is empty: at least 1 parameter is needed",
        ));
    }
    Ok(theta0)
}

/// Closes the run log with the run's results (or its error): a partial log
/// when the run failed or was stopped.
fn finish_log(
    mut l: RunLog,
    failure: Option<&PyErr>,
    result: &Result<LearnResultRs, LearnError>,
) -> PyResult<PathBuf> {
    let summary = match (failure, result) {
        (None, Ok(r)) => serde_json::json!({
            "final_return": r.final_return, "rollouts": r.rollouts,
            "iterations": r.iterations, "stopped": r.stopped, "theta": r.theta,
        }),
        (Some(e), _) => serde_json::json!({ "error": e.to_string() }),
        (None, Err(e)) => serde_json::json!({ "error": e.to_string() }),
    };
    l.set_results(&summary);
    let partial = failure.is_some() || result.is_err();
    l.finish_as(partial)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// The Python result of a finished run, its history as arrays.
fn result_of(py: Python<'_>, r: LearnResultRs, written: Option<PathBuf>) -> PyResult<LearnResult> {
    let rollouts_h: Vec<f64> = r.history.iter().map(|h| h.rollouts as f64).collect();
    let returns_h: Vec<f64> = r.history.iter().map(|h| h.noise_free_return).collect();
    let nh = rollouts_h.len();
    let k = r.theta.len();
    Ok(LearnResult {
        theta: to_array(py, r.theta, &[k])?.into_any().unbind(),
        final_return: r.final_return,
        rollouts: r.rollouts,
        iterations: r.iterations,
        stopped: r.stopped,
        history_rollouts: to_array(py, rollouts_h, &[nh])?.into_any().unbind(),
        history_returns: to_array(py, returns_h, &[nh])?.into_any().unbind(),
        log: written,
    })
}
