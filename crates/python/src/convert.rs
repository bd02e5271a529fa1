//! JSON values to Python objects and back: dicts of parameters and
//! summaries hold exactly what the command line writes as JSON.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;

/// `value` as Python: `None`, `bool`, `int`, `float`, `str`, `list`, `dict`.
/// A number that JSON holds as a float stays a float (`1.0`, not `1`).
pub fn to_python<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => {
            if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_python(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, to_python(py, v)?)?;
            }
            dict.into_any()
        }
    })
}

/// A serialisable Rust value as a Python object, through its JSON form.
pub fn serialised<'py, T: serde::Serialize>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let json = serde_json::to_value(value).map_err(|e| crate::errors::run(py, e))?;
    to_python(py, &json)
}

/// A Python object of dicts, lists, numbers and strings as JSON text, by
/// the standard library's `json.dumps` (floats as their shortest
/// round-trip decimal, so nothing is rounded). NaN and infinities are
/// refused: a scenario has none.
pub fn to_json_text(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    let py = obj.py();
    let kwargs = PyDict::new(py);
    kwargs.set_item("allow_nan", false)?;
    py.import("json")?
        .getattr("dumps")?
        .call((obj,), Some(&kwargs))
        .map_err(|e| crate::errors::input(py, format!("the parameters are not JSON data: {e}")))?
        .extract::<String>()
}
