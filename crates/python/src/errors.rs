//! The Python exceptions: every Rust error reaches Python as one of them,
//! carrying the Rust message.
//!
//! `RailwearError` is the base (an `Exception`); `InputError` (also a
//! `ValueError`) is bad input, found before anything runs; `RunError` (also
//! a `RuntimeError`) is a run that failed (an integrator failure, a run
//! that diverged).

use std::fmt::Display;

use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};
use railwear_sim::SimError;

static INPUT_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static RUN_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

pyo3::create_exception!(
    railwear,
    RailwearError,
    PyException,
    "Base of every railwear error; the message is the Rust library's."
);

/// A class `name(RailwearError, base)` with the docstring `doc`.
fn subclass<'py>(
    py: Python<'py>,
    name: &str,
    base: Bound<'py, PyType>,
    doc: &str,
) -> PyResult<Bound<'py, PyType>> {
    let bases = PyTuple::new(py, [py.get_type::<RailwearError>(), base])?;
    let namespace = PyDict::new(py);
    namespace.set_item("__doc__", doc)?;
    namespace.set_item("__module__", "railwear")?;
    let class = py
        .import("builtins")?
        .getattr("type")?
        .call1((name, bases, namespace))?;
    Ok(class.cast_into::<PyType>()?)
}

/// Adds `RailwearError`, `InputError` and `RunError` to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("RailwearError", py.get_type::<RailwearError>())?;
    let input = subclass(
        py,
        "InputError",
        py.get_type::<PyValueError>(),
        "Bad input (an unknown scenario, a misspelt TOML key, an out-of-range \
         setting, an array of the wrong length): nothing was run.",
    )?;
    let run = subclass(
        py,
        "RunError",
        py.get_type::<PyRuntimeError>(),
        "A run that failed: the integrator gave up or the solution diverged.",
    )?;
    m.add("InputError", &input)?;
    m.add("RunError", &run)?;
    let _ = INPUT_ERROR.set(py, input.unbind());
    let _ = RUN_ERROR.set(py, run.unbind());
    Ok(())
}

/// Bad input, with `message`.
pub fn input(py: Python<'_>, message: impl Display) -> PyErr {
    match INPUT_ERROR.get(py) {
        Some(t) => PyErr::from_type(t.bind(py).clone(), message.to_string()),
        None => PyValueError::new_err(message.to_string()),
    }
}

/// A failed run, with `message`.
pub fn run(py: Python<'_>, message: impl Display) -> PyErr {
    match RUN_ERROR.get(py) {
        Some(t) => PyErr::from_type(t.bind(py).clone(), message.to_string()),
        None => PyRuntimeError::new_err(message.to_string()),
    }
}

/// A simulation-layer error: the integrator's failures and divergence are
/// run errors, everything else (settings, files, parameters) bad input.
pub fn sim(py: Python<'_>, e: &SimError) -> PyErr {
    match e {
        SimError::Ode(_)
        | SimError::Diverged { .. }
        | SimError::BlewUp { .. }
        | SimError::Observer(_) => run(py, e),
        _ => input(py, e),
    }
}
