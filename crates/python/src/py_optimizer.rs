//! `motorskill.Optimizer`: ask/tell in pycma's convention over the
//! parameter-space methods ([`AskTell`]).

use std::sync::Mutex;

use numpy::PyArrayDyn;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict};

use crate::ask_tell::{AskTell, StopCriteria};
use crate::convert::{real_array, shape_str, to_array};
use crate::methods::{OptionValue, Options, build_method};
use crate::without_gil;

/// Method options from Python keyword arguments.
pub fn options_from(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Options> {
    let mut entries = Vec::new();
    if let Some(d) = kwargs {
        for (k, v) in d.iter() {
            let name: String = k.extract()?;
            let value = if v.is_instance_of::<PyBool>() {
                OptionValue::Bool(v.extract()?)
            } else if let Ok(x) = v.extract::<f64>() {
                OptionValue::Number(x)
            } else {
                return Err(PyTypeError::new_err(format!(
                    "invalid option {name}: expected a number or True/False, found {}",
                    v.get_type().name()?
                )));
            };
            entries.push((name, value));
        }
    }
    Ok(Options::new(entries))
}

/// Reads a batch size given as `popsize` or `batch` (not both).
pub fn batch_of(popsize: Option<usize>, batch: Option<usize>) -> PyResult<Option<usize>> {
    match (popsize, batch) {
        (Some(_), Some(_)) => Err(PyValueError::new_err(
            "invalid option popsize: give popsize or batch, not both",
        )),
        (Some(0), _) | (_, Some(0)) => Err(PyValueError::new_err(
            "invalid option batch (rollouts per update): must be at least 1",
        )),
        (p, b) => Ok(p.or(b)),
    }
}

/// Ask/tell optimizer over one of motorskill's parameter-space methods
/// (cmaes, pibb, power, pgpe, more, reps), minimising costs.
///
/// `Optimizer(name, x0, sigma0, *, seed=0, popsize=None, max_evaluations=None,
/// ftarget=None, **options)`. With the same seed, the populations asked are
/// exactly the parameter vectors `motorskill learn` evaluates with that
/// method (the method's random stream of update i is ChaCha8 seeded with
/// `seed` on stream `(i << 32) | 0xFFFFFFFF`).
#[pyclass(module = "motorskill")]
pub struct Optimizer {
    inner: Mutex<AskTell>,
    popsize: usize,
}

impl Optimizer {
    fn lock(&self) -> std::sync::MutexGuard<'_, AskTell> {
        self.inner
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

#[pymethods]
impl Optimizer {
    #[new]
    #[pyo3(signature = (name, x0, sigma0, *, seed=0, popsize=None, batch=None, max_evaluations=None, ftarget=None, **options))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        name: &str,
        x0: &Bound<'_, PyAny>,
        sigma0: f64,
        seed: u64,
        popsize: Option<usize>,
        batch: Option<usize>,
        max_evaluations: Option<u64>,
        ftarget: Option<f64>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let kind = crate::methods::parse_kind(name).map_err(|e| PyValueError::new_err(e.0))?;
        let ask_tell = crate::methods::ask_tell_kinds();
        if !ask_tell.contains(&kind) {
            let names: Vec<_> = ask_tell.iter().map(|k| k.name()).collect();
            let why = if kind.explores_actions() {
                "explores on the actions, not in parameter space"
            } else {
                "does not sample a search distribution"
            };
            return Err(PyValueError::new_err(format!(
                "{name} {why}; Optimizer takes one of {} (use motorskill.learn for {name})",
                names.join(", ")
            )));
        }
        let x0 = real_array(x0, "x0", &[1])?;
        let method = build_method(
            name,
            sigma0,
            batch_of(popsize, batch)?,
            options_from(options)?,
        )
        .map_err(|e| PyValueError::new_err(e.0))?;
        let mut criteria = StopCriteria::default();
        if let Some(m) = max_evaluations {
            criteria.max_evaluations = m;
        }
        if let Some(f) = ftarget {
            if f.is_nan() {
                return Err(PyValueError::new_err("invalid option ftarget: NaN"));
            }
            criteria.ftarget = f;
        }
        let mut at = AskTell::new(method, x0.values, seed, criteria)
            .map_err(|e| PyValueError::new_err(e.0))?;
        // The population size is the first request's.
        let popsize = at.next_size().map_err(|e| PyValueError::new_err(e.0))?;
        Ok(Self {
            inner: Mutex::new(at),
            popsize,
        })
    }

    /// The population of the next update, a (popsize, dim) float64 array.
    /// Asking again before telling returns the same population.
    fn ask<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (x, k) = {
            let mut guard = self.lock();
            let at: &mut AskTell = &mut guard;
            let k = at.dim();
            let x = without_gil(py, || at.ask())?.map_err(|e| PyValueError::new_err(e.0))?;
            (x, k)
        };
        let n = x.len() / k;
        to_array(py, x, &[n, k])
    }

    /// Tells the costs (1-D, minimised) of the population of the last
    /// ask() (`solutions`, in the order asked) and updates the method.
    fn tell(
        &self,
        py: Python<'_>,
        solutions: &Bound<'_, PyAny>,
        costs: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let x = real_array(solutions, "solutions", &[2])?;
        let c = real_array(costs, "costs", &[1])?;
        let mut guard = self.lock();
        let at: &mut AskTell = &mut guard;
        if x.shape[1] != at.dim() {
            return Err(PyValueError::new_err(format!(
                "solutions has shape {}, expected (n, {}) as asked",
                shape_str(&x.shape),
                at.dim()
            )));
        }
        without_gil(py, || at.tell(&x.values, &c.values))?.map_err(|e| PyValueError::new_err(e.0))
    }

    /// True once the run should stop (max_evaluations told, or a cost at
    /// most ftarget).
    fn stop(&self) -> bool {
        self.lock().stop().is_some()
    }

    /// Why the run should stop (`"max_evaluations"`, `"ftarget"`), or None.
    #[getter]
    fn stop_reason(&self) -> Option<&'static str> {
        self.lock().stop()
    }

    /// The best solution told so far (None before the first tell).
    #[getter]
    fn best_x<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArrayDyn<f64>>>> {
        let at = self.lock();
        at.best_x()
            .map(|x| to_array(py, x.to_vec(), &[x.len()]))
            .transpose()
    }

    /// Its cost (inf before the first tell).
    #[getter]
    fn best_cost(&self) -> f64 {
        self.lock().best_cost()
    }

    /// Evaluations told so far.
    #[getter]
    fn evaluations(&self) -> u64 {
        self.lock().evaluations()
    }

    /// Updates made so far.
    #[getter]
    fn iteration(&self) -> u64 {
        self.lock().iteration()
    }

    /// The current mean (the loop's θ).
    #[getter]
    fn mean<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let x = self.lock().mean().to_vec();
        let n = x.len();
        to_array(py, x, &[n])
    }

    /// Number of parameters.
    #[getter]
    fn dim(&self) -> usize {
        self.lock().dim()
    }

    /// Population size (solutions per ask).
    #[getter]
    fn popsize(&self) -> usize {
        self.popsize
    }

    /// The method's name.
    #[getter]
    fn name(&self) -> String {
        self.lock().name()
    }

    fn __repr__(&self) -> String {
        let at = self.lock();
        format!(
            "Optimizer({:?}, dim={}, popsize={}, evaluations={}, best_cost={})",
            at.name(),
            at.dim(),
            self.popsize,
            at.evaluations(),
            at.best_cost()
        )
    }
}

/// The names of the learning methods: (parameter-space methods for
/// Optimizer and learn, action-space methods for learn with a policy).
#[pyfunction]
pub fn methods() -> (Vec<&'static str>, Vec<&'static str>) {
    let ps = crate::methods::ask_tell_kinds()
        .iter()
        .map(|k| k.name())
        .collect();
    let paper = motorskill_estimators::learn::CATALOG
        .iter()
        .filter(|i| i.paper)
        .map(|i| i.name)
        .collect();
    (ps, paper)
}
