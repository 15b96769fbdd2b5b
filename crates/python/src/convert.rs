//! numpy in and out: real-valued arrays of any numeric dtype in (read in
//! place when they are C-contiguous float64, converted once otherwise),
//! owned `Vec`s out as arrays without a copy; errors as Python exceptions.

use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A real array read from Python: its values (row-major) and its shape.
pub struct RealArray {
    /// The values, row-major.
    pub values: Vec<f64>,
    /// The shape.
    pub shape: Vec<usize>,
}

/// Reads `obj` as a real array of `ndim` dimensions (any of `allowed`),
/// naming it `name` in errors: a TypeError for a non-real dtype, a
/// ValueError for a wrong number of dimensions.
pub fn real_array(obj: &Bound<'_, PyAny>, name: &str, ndims: &[usize]) -> PyResult<RealArray> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let a = np.call_method1("asarray", (obj,)).map_err(|e| {
        PyTypeError::new_err(format!("{name} must be an array of real numbers ({e})"))
    })?;
    let dtype = a.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "b" | "i" | "u" | "f") {
        return Err(PyTypeError::new_err(format!(
            "{name} must hold real numbers, found dtype {}",
            dtype.str()?
        )));
    }
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", np.getattr("float64")?)?;
    kwargs.set_item("order", "C")?;
    // No copy when the array already is C-contiguous float64.
    let a = np.call_method("asarray", (a,), Some(&kwargs))?;
    let a = a
        .cast_into::<PyArrayDyn<f64>>()
        .map_err(|e| PyTypeError::new_err(format!("{name}: {e}")))?;
    let shape = a.shape().to_vec();
    if !ndims.contains(&shape.len()) {
        let want: Vec<String> = ndims.iter().map(|d| format!("{d}-D")).collect();
        return Err(PyValueError::new_err(format!(
            "{name} must be a {} array, found shape {}",
            want.join(" or "),
            shape_str(&shape)
        )));
    }
    let ro = a.readonly();
    let values = ro
        .as_slice()
        .map_err(|e| PyValueError::new_err(format!("{name}: {e}")))?
        .to_vec();
    Ok(RealArray { values, shape })
}

/// A shape as Python prints it: `(3,)`, `(2, 4)`.
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Checks that every value is finite, naming the first that is not.
pub fn finite(name: &str, values: &[f64]) -> PyResult<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(PyValueError::new_err(format!(
            "{name} holds a non-finite value at index {i} ({})",
            values[i]
        ))),
    }
}

/// An owned vector as a numpy array of `shape` (no copy).
pub fn to_array<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    PyArray1::from_vec(py, values).reshape(shape.to_vec())
}
