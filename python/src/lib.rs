//! The compiled half of the `rmplan` Python package: conversions between numpy and the Rust core, and nothing
//! else. Every number comes from the core crate (`rmplan`); this crate checks inputs, converts, and forwards.

use std::path::Path;

use numpy::{PyArrayDescrMethods, PyReadonlyArrayDyn, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyFileNotFoundError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;

mod iso;
mod ompl2;
mod plan;
mod robot;

/// A core error as the Python exception that fits it: a missing file is `FileNotFoundError`, a planner that
/// found nothing `RuntimeError`, every other bad input `ValueError`.
pub(crate) fn to_py_err(error: rmplan::Error) -> PyErr {
    use rmplan::Error;
    let message = rmplan::planning::options::keyword_spelling(&error.to_string());
    match &error {
        Error::UrdfRead { path, .. } | Error::Io { path, .. } if !path.exists() => {
            PyFileNotFoundError::new_err(message)
        }
        Error::Invalid(text) if text.starts_with("no solution") => PyRuntimeError::new_err(message),
        Error::NoValidSample(_) => PyRuntimeError::new_err(message),
        _ => PyValueError::new_err(message),
    }
}

/// `FileNotFoundError` unless `path` exists (checked before the core reads it, so the message names the path).
pub(crate) fn require_file(path: &Path, what: &str) -> PyResult<()> {
    if path.exists() {
        Ok(())
    } else {
        Err(PyFileNotFoundError::new_err(format!("{what} {} does not exist", path.display())))
    }
}

fn numpy_module(py: Python<'_>) -> PyResult<&Bound<'_, PyModule>> {
    static NUMPY: PyOnceLock<Py<PyModule>> = PyOnceLock::new();
    Ok(NUMPY.get_or_try_init(py, || PyModule::import(py, "numpy").map(Bound::unbind))?.bind(py))
}

/// `value` as a C-contiguous float64 array: numpy arrays of real or integer dtype and nested sequences of numbers.
/// Anything else (complex, strings, objects, booleans) is a `ValueError` naming `what`.
pub(crate) fn float_array<'py>(value: &Bound<'py, PyAny>, what: &str) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    let py = value.py();
    if value.is_instance_of::<pyo3::types::PyString>() || value.is_none() {
        return Err(PyValueError::new_err(format!("{what} must be an array of numbers")));
    }
    // Lists too are judged by the dtype numpy gives them: `[True, False, ...]` is no configuration.
    let as_array = match value.cast::<PyUntypedArray>() {
        Ok(_) => value.clone(),
        Err(_) => numpy_module(py)?
            .call_method1("asarray", (value,))
            .map_err(|e| PyValueError::new_err(format!("{what} must be an array of numbers ({})", e.value(py))))?,
    };
    if let Ok(array) = as_array.cast::<PyUntypedArray>() {
        let kind = array.dtype().kind();
        if !matches!(kind, b'f' | b'i' | b'u') {
            let dtype = array.dtype().str().map(|s| s.to_string()).unwrap_or_default();
            return Err(PyValueError::new_err(format!("{what} must be an array of real numbers, got dtype {dtype}")));
        }
    }
    let value = &as_array;
    let converted = numpy_module(py)?
        .call_method1("ascontiguousarray", (value, "float64"))
        .map_err(|e| PyValueError::new_err(format!("{what} must be an array of numbers ({})", e.value(py))))?;
    converted.extract::<PyReadonlyArrayDyn<'py, f64>>().map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

/// A 3-vector of finite numbers.
pub(crate) fn vector3(value: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; 3]> {
    let array = float_array(value, what)?;
    let values = array.as_slice()?;
    if array.ndim() != 1 || values.len() != 3 {
        return Err(PyValueError::new_err(format!("{what} must have shape (3,), got {:?}", array.shape())));
    }
    if !values.iter().all(|v| v.is_finite()) {
        return Err(PyValueError::new_err(format!("{what} must be finite")));
    }
    Ok([values[0], values[1], values[2]])
}

/// The rotation matrix (rows) of a quaternion `[x, y, z, w]`, normalised: the core's conversion, which
/// `--goal-orientation`, MoveIt requests and the cells use too.
#[pyfunction]
fn rotation_from_quaternion(quaternion: [f64; 4]) -> PyResult<[[f64; 3]; 3]> {
    if !quaternion.iter().all(|v| v.is_finite()) {
        return Err(PyValueError::new_err(format!("orientation quaternion {quaternion:?} is not finite")));
    }
    let r = rmplan::spatial::rotation_from_quaternion(quaternion)
        .ok_or_else(|| PyValueError::new_err(format!("orientation quaternion {quaternion:?} has no length")))?;
    Ok(std::array::from_fn(|i| std::array::from_fn(|k| r[(i, k)])))
}

#[pymodule]
fn _rmplan(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // numpy and its C API now, not lazily at the first array: an import that Ctrl-C interrupts inside a call
    // would make rust-numpy panic instead of raising KeyboardInterrupt.
    numpy_module(m.py())?;
    let _ = numpy::PyArray1::<f64>::zeros(m.py(), 1, false);
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DEFAULT_RM_CAP_KG", rmplan::DEFAULT_RM_CAP_KG)?;
    m.add("MOTION_RESOLUTION", rmplan::collision::MOTION_RESOLUTION)?;
    m.add_class::<robot::Robot>()?;
    m.add_function(wrap_pyfunction!(plan::plan, m)?)?;
    m.add_function(wrap_pyfunction!(plan::planner_names, m)?)?;
    m.add_function(wrap_pyfunction!(rotation_from_quaternion, m)?)?;
    iso::register(m)?;
    ompl2::register(m)?;
    Ok(())
}
