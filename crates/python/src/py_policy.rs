//! `motorskill.Dmp` and `motorskill.Spline` (base class `motorskill.Policy`):
//! several DOFs on one time grid, their weights as numpy arrays, one-shot
//! imitation, noise-free and exploring rollouts.

use motorskill_primitives::dmp::DmpConfig;
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::rollout::NoiseSharing;
use motorskill_primitives::spline::SplineConfig;
use numpy::PyArrayDyn;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyType};

use crate::convert::{finite, real_array, shape_str, to_array};
use crate::policy::{Model, Noise, Trajectories, dmp_config, dmp_model, spline_model};
use crate::without_gil;

/// A primitive error as a ValueError.
pub fn value_err(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// What a policy is built from.
#[derive(Debug, Clone)]
pub enum Kind {
    /// DMP hyperparameters (start, goal per DOF set apart).
    Dmp(DmpConfig),
    /// Spline hyperparameters.
    Spline(SplineConfig),
}

/// Several DOFs of one movement representation with their weights: the
/// base class of Dmp and Spline.
#[pyclass(module = "motorskill", subclass)]
#[derive(Debug, Clone)]
pub struct Policy {
    /// The representation.
    pub kind: Kind,
    /// The built DOFs.
    pub model: Model,
    /// Start of every DOF.
    pub starts: Vec<f64>,
    /// Goal of every DOF.
    pub goals: Vec<f64>,
    /// Weights θ, DOF-major (D × N).
    pub theta: Vec<f64>,
}

impl Policy {
    fn build(kind: Kind, starts: Vec<f64>, goals: Vec<f64>) -> PyResult<Self> {
        finite("starts", &starts)?;
        finite("goals", &goals)?;
        let (model, theta) = match &kind {
            Kind::Dmp(c) => {
                let m = dmp_model(c, &starts, &goals).map_err(value_err)?;
                let k = m.params();
                (m, vec![0.0; k])
            }
            Kind::Spline(c) => {
                let m = spline_model(c, &starts, &goals).map_err(value_err)?;
                let theta = starts
                    .iter()
                    .zip(&goals)
                    .flat_map(|(&s, &g)| {
                        let mut c = c.clone().goal(g);
                        c.start = s;
                        c.straight_line()
                    })
                    .collect();
                (m, theta)
            }
        };
        Ok(Self {
            kind,
            model,
            starts,
            goals,
            theta,
        })
    }

    fn rebuild(&mut self, starts: Vec<f64>, goals: Vec<f64>) -> PyResult<()> {
        let theta = std::mem::take(&mut self.theta);
        let mut next = Self::build(self.kind.clone(), starts, goals)?;
        if matches!(self.kind, Kind::Dmp(_)) {
            next.theta = theta;
        }
        *self = next;
        Ok(())
    }

    /// Reads weights given as (D, N), (K,) or, with `batch`, (n, D, N) /
    /// (n, K); returns them flat with n.
    pub fn read_weights(&self, obj: &Bound<'_, PyAny>, batch: bool) -> PyResult<(Vec<f64>, usize)> {
        let (d, per) = (self.model.dofs(), self.model.params_per_dof());
        let k = d * per;
        let a = real_array(obj, "weights", if batch { &[2, 3] } else { &[1, 2] })?;
        let n = match (batch, a.shape.as_slice()) {
            (false, [kk]) if *kk == k => 1,
            (false, [dd, pp]) if *dd == d && *pp == per => 1,
            (true, [n, kk]) if *kk == k => *n,
            (true, [n, dd, pp]) if *dd == d && *pp == per => *n,
            (_, s) => {
                return Err(PyValueError::new_err(format!(
                    "weights has shape {}, expected {} ({d} DOFs × {per} weights)",
                    shape_str(s),
                    if batch {
                        format!("(n, {d}, {per}) or (n, {k})")
                    } else {
                        format!("({d}, {per}) or ({k},)")
                    }
                )));
            }
        };
        finite("weights", &a.values)?;
        Ok((a.values, n))
    }

    /// The time of every step.
    pub fn times(&self) -> Vec<f64> {
        let dt = self.model.dt();
        (0..self.model.steps()).map(|k| k as f64 * dt).collect()
    }
}

/// A batch of trajectories as a dict of arrays; `squeeze` drops the
/// rollout axis.
pub fn trajectories_dict<'py>(
    py: Python<'py>,
    times: Vec<f64>,
    t: Trajectories,
    squeeze: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let shape: Vec<usize> = if squeeze {
        vec![t.steps, t.dofs]
    } else {
        vec![t.n, t.steps, t.dofs]
    };
    let st = times.len();
    d.set_item("t", to_array(py, times, &[st])?)?;
    d.set_item("q", to_array(py, t.q, &shape)?)?;
    d.set_item("qd", to_array(py, t.qd, &shape)?)?;
    d.set_item("qdd", to_array(py, t.qdd, &shape)?)?;
    if !t.scores.is_empty() {
        let s: Vec<usize> = if squeeze {
            vec![t.steps, t.params]
        } else {
            vec![t.n, t.steps, t.params]
        };
        d.set_item("scores", to_array(py, t.scores, &s)?)?;
    }
    Ok(d)
}

/// Reads a demonstration (t, Y): equally spaced times (T,) and positions
/// (T, D) or (T,) for one DOF; returns (dt, Y flat, T, D).
fn read_demo(
    t: &Bound<'_, PyAny>,
    y: &Bound<'_, PyAny>,
) -> PyResult<(f64, Vec<f64>, usize, usize)> {
    let t = real_array(t, "t", &[1])?;
    let y = real_array(y, "Y", &[1, 2])?;
    let samples = t.values.len();
    if samples < 3 {
        return Err(PyValueError::new_err(format!(
            "t has {samples} samples: at least 3 are needed"
        )));
    }
    if y.shape[0] != samples {
        return Err(PyValueError::new_err(format!(
            "Y has shape {}, expected ({samples}, D): one row per time in t",
            shape_str(&y.shape)
        )));
    }
    finite("t", &t.values)?;
    finite("Y", &y.values)?;
    let dt = t.values[1] - t.values[0];
    if dt <= 0.0 {
        return Err(PyValueError::new_err("t must increase"));
    }
    if let Some(k) =
        (1..samples).find(|&k| ((t.values[k] - t.values[k - 1]) - dt).abs() > 1e-6 * dt)
    {
        return Err(PyValueError::new_err(format!(
            "the times are not equally spaced (step {k} is {:.6} s, the first step is {dt:.6} s)",
            t.values[k] - t.values[k - 1]
        )));
    }
    let dofs = if y.shape.len() == 1 { 1 } else { y.shape[1] };
    Ok((dt, y.values, samples, dofs))
}

#[pymethods]
impl Policy {
    /// Number of degrees of freedom D.
    #[getter]
    fn num_dofs(&self) -> usize {
        self.model.dofs()
    }

    /// Weights per DOF N.
    #[getter]
    fn params_per_dof(&self) -> usize {
        self.model.params_per_dof()
    }

    /// All parameters K = D × N.
    #[getter]
    fn num_params(&self) -> usize {
        self.model.params()
    }

    /// Steps S of a rollout.
    #[getter]
    fn num_steps(&self) -> usize {
        self.model.steps()
    }

    /// Time step in seconds.
    #[getter]
    fn dt(&self) -> f64 {
        self.model.dt()
    }

    /// The time of every step, (S,).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let t = self.times();
        let n = t.len();
        to_array(py, t, &[n])
    }

    /// The weights, (D, N) (a copy; assign to change them).
    #[getter]
    fn get_weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        to_array(
            py,
            self.theta.clone(),
            &[self.model.dofs(), self.model.params_per_dof()],
        )
    }

    #[setter]
    fn set_weights(&mut self, weights: &Bound<'_, PyAny>) -> PyResult<()> {
        let (w, _) = self.read_weights(weights, false)?;
        self.theta = w;
        Ok(())
    }

    /// Start position of every DOF, (D,).
    #[getter]
    fn get_starts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        to_array(py, self.starts.clone(), &[self.starts.len()])
    }

    #[setter]
    fn set_starts(&mut self, starts: &Bound<'_, PyAny>) -> PyResult<()> {
        let s = real_array(starts, "starts", &[1])?;
        let goals = self.goals.clone();
        if s.values.len() != goals.len() {
            return Err(PyValueError::new_err(format!(
                "starts has shape {}, expected ({},)",
                shape_str(&s.shape),
                goals.len()
            )));
        }
        self.rebuild(s.values, goals)
    }

    /// Goal of every DOF, (D,).
    #[getter]
    fn get_goals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        to_array(py, self.goals.clone(), &[self.goals.len()])
    }

    #[setter]
    fn set_goals(&mut self, goals: &Bound<'_, PyAny>) -> PyResult<()> {
        let g = real_array(goals, "goals", &[1])?;
        let starts = self.starts.clone();
        if g.values.len() != starts.len() {
            return Err(PyValueError::new_err(format!(
                "goals has shape {}, expected ({},)",
                shape_str(&g.shape),
                starts.len()
            )));
        }
        self.rebuild(starts, g.values)
    }

    /// One-shot imitation (Section 5.2, footnote 12): sets the starts and
    /// goals to the first and last rows of `Y` and fits the weights of
    /// every DOF to the demonstration (t: (T,) equally spaced, Y: (T, D));
    /// returns the weights (D, N).
    fn imitate<'py>(
        &mut self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (dt, y, samples, dofs) = read_demo(t, y)?;
        if dofs != self.model.dofs() {
            return Err(PyValueError::new_err(format!(
                "Y has {dofs} columns, expected {} (one per DOF)",
                self.model.dofs()
            )));
        }
        let starts = y[..dofs].to_vec();
        let goals = y[(samples - 1) * dofs..].to_vec();
        self.rebuild(starts, goals)?;
        let model = self.model.clone();
        self.theta = without_gil(py, || model.fit(dt, &y, samples))?.map_err(value_err)?;
        self.get_weights(py)
    }

    /// The noise-free rollout of `weights` (default: the policy's): a dict
    /// with t (S,), q, qd, qdd (S, D).
    #[pyo3(signature = (weights=None))]
    fn rollout<'py>(
        &self,
        py: Python<'py>,
        weights: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let theta = match weights {
            Some(w) => self.read_weights(w, false)?.0,
            None => self.theta.clone(),
        };
        let model = &self.model;
        let t = without_gil(py, || model.rollouts(&theta, 1, None))?.map_err(value_err)?;
        trajectories_dict(py, self.times(), t, true)
    }

    /// Noise-free rollouts of a batch of weights ((n, D, N) or (n, K)), in
    /// parallel: a dict with t (S,), q, qd, qdd (n, S, D).
    fn rollouts<'py>(
        &self,
        py: Python<'py>,
        weights: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (theta, n) = self.read_weights(weights, true)?;
        let model = &self.model;
        let t = without_gil(py, || model.rollouts(&theta, n, None))?.map_err(value_err)?;
        trajectories_dict(py, self.times(), t, false)
    }

    /// `n` exploring rollouts of `weights` (default: the policy's) with
    /// white noise of standard deviation `sigma` (a number, or one per DOF)
    /// on the accelerations (Eq. 10), rollout m drawing from ChaCha8 seeded
    /// with `seed` on stream m; `shared_noise` draws one standard normal per
    /// step for all DOFs (Section 5.2). A dict with t (S,), q, qd, qdd
    /// (n, S, D) and the exact scores ∇_θ log π (n, S, K).
    #[pyo3(signature = (sigma, n=1, *, seed=0, weights=None, shared_noise=false))]
    fn explore<'py>(
        &self,
        py: Python<'py>,
        sigma: &Bound<'py, PyAny>,
        n: usize,
        seed: u64,
        weights: Option<&Bound<'py, PyAny>>,
        shared_noise: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let theta = match weights {
            Some(w) => self.read_weights(w, false)?.0,
            None => self.theta.clone(),
        };
        let noise = self.noise(sigma, shared_noise, seed, 0)?;
        let model = &self.model;
        let t = without_gil(py, || model.rollouts(&theta, n, Some(&noise)))?.map_err(value_err)?;
        trajectories_dict(py, self.times(), t, false)
    }

    fn __repr__(&self) -> String {
        let name = match self.kind {
            Kind::Dmp(_) => "Dmp",
            Kind::Spline(_) => "Spline",
        };
        format!(
            "{name}(dofs={}, params_per_dof={}, steps={}, dt={})",
            self.model.dofs(),
            self.model.params_per_dof(),
            self.model.steps(),
            self.model.dt()
        )
    }
}

impl Policy {
    /// Exploration from a σ given as a number or one per DOF.
    pub fn noise(
        &self,
        sigma: &Bound<'_, PyAny>,
        shared: bool,
        seed: u64,
        iteration: u64,
    ) -> PyResult<Noise> {
        let s = real_array(sigma, "sigma", &[0, 1])?;
        let d = self.model.dofs();
        let sigmas = match s.shape.as_slice() {
            [] => vec![s.values[0]; d],
            [n] if *n == d => s.values,
            sh => {
                return Err(PyValueError::new_err(format!(
                    "sigma has shape {}, expected a number or ({d},)",
                    shape_str(sh)
                )));
            }
        };
        let explorations = sigmas
            .iter()
            .map(|&s| Exploration::white(s).map_err(value_err))
            .collect::<PyResult<Vec<_>>>()?;
        Ok(Noise {
            explorations,
            sharing: if shared {
                NoiseSharing::Shared
            } else {
                NoiseSharing::Independent
            },
            seed,
            iteration,
        })
    }
}

/// Multi-DOF dynamic movement primitives sharing one canonical system
/// (Appendix, Eqs. A.1–A.7; Section 5.2), weights initially zero.
///
/// `Dmp(starts, goals, *, n_basis=10, duration=1.0, dt=0.01, steps=None)`:
/// a movement of `duration` seconds (τ = 0.5 / duration) tabulated every
/// `dt` for `steps` steps (default: the movement's, duration / dt + 1).
#[pyclass(module = "motorskill", extends = Policy)]
pub struct Dmp;

#[pymethods]
impl Dmp {
    #[new]
    #[pyo3(signature = (starts, goals, *, n_basis=10, duration=1.0, dt=0.01, steps=None))]
    fn new(
        starts: &Bound<'_, PyAny>,
        goals: &Bound<'_, PyAny>,
        n_basis: usize,
        duration: f64,
        dt: f64,
        steps: Option<usize>,
    ) -> PyResult<PyClassInitializer<Self>> {
        let starts = real_array(starts, "starts", &[1])?.values;
        let goals = real_array(goals, "goals", &[1])?.values;
        let config = dmp_config(n_basis, duration, dt, steps).map_err(value_err)?;
        Ok(
            PyClassInitializer::from(Policy::build(Kind::Dmp(config), starts, goals)?)
                .add_subclass(Dmp),
        )
    }

    /// A DMP imitating a demonstration (t: (T,) equally spaced, Y: (T, D)):
    /// duration t[-1] − t[0], time step `dt` (default: the demonstration's),
    /// starts and goals its first and last rows.
    #[classmethod]
    #[pyo3(signature = (t, y, *, n_basis=10, dt=None, steps=None))]
    fn from_demonstration(
        cls: &Bound<'_, PyType>,
        t: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        n_basis: usize,
        dt: Option<f64>,
        steps: Option<usize>,
    ) -> PyResult<Py<Dmp>> {
        let py = cls.py();
        let (demo_dt, yv, samples, dofs) = read_demo(t, y)?;
        let duration = demo_dt * (samples - 1) as f64;
        let config =
            dmp_config(n_basis, duration, dt.unwrap_or(demo_dt), steps).map_err(value_err)?;
        let starts = yv[..dofs].to_vec();
        let goals = yv[(samples - 1) * dofs..].to_vec();
        let mut base = Policy::build(Kind::Dmp(config), starts, goals)?;
        let model = base.model.clone();
        base.theta = without_gil(py, || model.fit(demo_dt, &yv, samples))?.map_err(value_err)?;
        Py::new(py, PyClassInitializer::from(base).add_subclass(Dmp))
    }
}

/// One cubic spline per DOF through `segments − 1` inner nodes (position
/// and velocity each), tracked by a PD controller (Eq. 8, Section 5.1);
/// the weights start on the straight line from start to goal.
///
/// `Spline(starts, goals, *, segments=6, duration=1.0, dt=0.01, steps=None,
/// kp=400.0, kd=40.0)`.
#[pyclass(module = "motorskill", extends = Policy)]
pub struct Spline;

#[pymethods]
impl Spline {
    #[new]
    #[pyo3(signature = (starts, goals, *, segments=6, duration=1.0, dt=0.01, steps=None, kp=400.0, kd=40.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        starts: &Bound<'_, PyAny>,
        goals: &Bound<'_, PyAny>,
        segments: usize,
        duration: f64,
        dt: f64,
        steps: Option<usize>,
        kp: f64,
        kd: f64,
    ) -> PyResult<PyClassInitializer<Self>> {
        let starts = real_array(starts, "starts", &[1])?.values;
        let goals = real_array(goals, "goals", &[1])?.values;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PyValueError::new_err(format!(
                "invalid dt: {dt} (must be finite and > 0)"
            )));
        }
        let mut config = SplineConfig::default().segments(segments).gains(kp, kd);
        config.duration = duration;
        config.dt = dt;
        config.num_steps = steps.unwrap_or(((duration / dt).round().max(1.0) as usize) + 1);
        Ok(
            PyClassInitializer::from(Policy::build(Kind::Spline(config), starts, goals)?)
                .add_subclass(Spline),
        )
    }
}
