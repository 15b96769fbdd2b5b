//! Python bindings of motorskill (the `motorskill` package, built with
//! maturin from `crates/python`; `pip install ./crates/python`).
//!
//! * [`py_optimizer::Optimizer`]: ask/tell for the methods that explore in parameter space
//!   (cmaes, pibb, power, pgpe, more, reps), drawing what `motorskill learn`
//!   draws for the same seed ([`ask_tell`]).
//! * [`py_policy::Dmp`] and [`py_policy::Spline`]: multi-DOF DMPs with a shared phase
//!   (Appendix, Eqs. A.1–A.7) and PD-tracked splines (Eq. 8), one-shot
//!   imitation, noise-free and exploring rollouts with their scores.
//! * [`py_learn::learn`]: the learning loop of Table 1 (the estimators crate's
//!   [`learn`](motorskill_estimators::learn::learn)) on a Python task.
//!
//! Errors reach Python as exceptions with the one-line message the CLI
//! gives (ValueError for bad values and shapes, TypeError for bad types);
//! Rust work runs with the GIL released, and a panic becomes a
//! RuntimeError rather than crossing into Python.

pub mod ask_tell;
pub mod convert;
pub mod methods;
pub mod policy;
pub mod py_learn;
pub mod py_optimizer;
pub mod py_policy;

use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

/// Runs Rust work with the GIL released, turning a panic into a
/// RuntimeError.
pub fn without_gil<T: Send, F: FnOnce() -> T + Send>(py: Python<'_>, f: F) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .map_err(|p| {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| (*s).to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            PyRuntimeError::new_err(format!("internal error in motorskill: {msg}"))
        })
}

/// The extension module `motorskill._motorskill`.
#[pymodule]
fn _motorskill(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<py_optimizer::Optimizer>()?;
    m.add_class::<py_policy::Policy>()?;
    m.add_class::<py_policy::Dmp>()?;
    m.add_class::<py_policy::Spline>()?;
    m.add_class::<py_learn::Rollouts>()?;
    m.add_class::<py_learn::LearnResult>()?;
    m.add_function(wrap_pyfunction!(py_learn::learn, m)?)?;
    m.add_function(wrap_pyfunction!(py_optimizer::methods, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
