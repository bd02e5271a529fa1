//! `railwear.scenario(...)`: a built-in scenario, TOML text, a file, or a
//! dict of parameters.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use railwear_model::{ControllerSpec, DeviceSpec, Plant};
use railwear_paper::catalogue::{self, SCENARIOS};
use railwear_sim::Scenario;

use crate::convert;
use crate::errors;

/// A scenario: a model (the plant's parameters), how to run it and, for E7,
/// what to optimise. Made by `railwear.scenario(...)`; its model has been
/// checked (a plant builds from it) and its run settings are valid.
#[pyclass(name = "Scenario", module = "railwear", frozen)]
#[derive(Clone)]
pub struct PyScenario {
    pub(crate) inner: Scenario,
}

/// Whether `text` is meant as TOML rather than a name or a path.
pub(crate) fn looks_like_toml(text: &str) -> bool {
    text.contains('\n') || text.contains('=')
}

/// Whether a name that is not built in is meant as a path (as the command
/// line decides: `.toml` or a directory separator).
fn looks_like_path(text: &str) -> bool {
    text.ends_with(".toml") || text.contains(['/', '\\'])
}

/// Loads a scenario file, its I/O failure named as the command line names it.
fn from_file(py: Python<'_>, path: &Path) -> PyResult<Scenario> {
    Scenario::from_file(path).map_err(|e| match e {
        railwear_sim::SimError::Io { .. } => {
            errors::input(py, format!("cannot read the scenario file: {e}"))
        }
        other => errors::sim(py, &other),
    })
}

/// Checks that a plant builds from the scenario's model and that its run
/// settings are valid; `source` names the scenario in the message.
pub(crate) fn checked(py: Python<'_>, s: Scenario, source: &str) -> PyResult<Scenario> {
    Plant::new(&s.model).map_err(|e| errors::input(py, format!("[model] of {source}: {e}")))?;
    s.validate_run().map_err(|e| errors::sim(py, &e))?;
    Ok(s)
}

/// Reads `spec` (see [`scenario`]) without checking its model and run
/// settings: the callers check them after applying their own settings, as
/// the command line does.
pub(crate) fn load(spec: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    let py = spec.py();
    if let Ok(s) = spec.cast::<PyScenario>() {
        return Ok(s.get().inner.clone());
    }
    if spec.is_instance_of::<PyDict>() {
        let text = convert::to_json_text(spec)?;
        let s: Scenario = serde_json::from_str(&text)
            .map_err(|e| errors::input(py, format!("scenario parameters: {e}")))?;
        return Ok(s);
    }
    if let Ok(text) = spec.cast::<PyString>() {
        let text = text.to_str()?;
        if let Some(s) = catalogue::builtin(text) {
            return Ok(s);
        }
        let path = Path::new(text);
        return if !looks_like_toml(text) && path.is_file() {
            from_file(py, path)
        } else if looks_like_toml(text) {
            Scenario::from_toml(text).map_err(|e| errors::sim(py, &e))
        } else if looks_like_path(text) {
            from_file(py, path)
        } else {
            Err(errors::input(
                py,
                format!(
                    "unknown scenario `{text}`: not a file, not TOML text, and not one of: {}",
                    SCENARIOS.join(", ")
                ),
            ))
        };
    }
    // Anything else path-like: pathlib.Path, os.DirEntry.
    if let Ok(path) = spec.extract::<PathBuf>() {
        return from_file(py, &path);
    }
    Err(errors::input(
        py,
        format!(
            "a scenario is a built-in name, TOML text, a path or a dict of parameters, not {}",
            spec.get_type().name()?
        ),
    ))
}

/// A scenario from a built-in name (`"paper-e4"`, see `railwear.scenarios()`),
/// TOML text (what `Scenario.to_toml()` or `railwear params` writes), the
/// path of a TOML file (a `str` or `pathlib.Path`; a relative profile path
/// in it is read from the file's folder), or a dict as `Scenario.params()`
/// returns it.
///
/// Raises `railwear.InputError` (a `ValueError`) naming the unknown
/// scenario, the misspelt key and its line, or the parameter out of range.
#[pyfunction]
pub fn scenario(spec: &Bound<'_, PyAny>) -> PyResult<PyScenario> {
    let s = load(spec)?;
    let source = source(spec, &s);
    Ok(PyScenario {
        inner: checked(spec.py(), s, &source)?,
    })
}

/// How the messages name the scenario that `spec` gave: by the name or
/// path given, or by its own name for TOML text and dicts.
pub(crate) fn source(spec: &Bound<'_, PyAny>, s: &Scenario) -> String {
    match spec.extract::<String>() {
        Ok(text) if !looks_like_toml(&text) => text,
        _ => match spec.extract::<PathBuf>() {
            Ok(p) if !spec.is_instance_of::<PyString>() => p.display().to_string(),
            _ => format!("scenario `{}`", s.name),
        },
    }
}

/// The names of the built-in scenarios.
#[pyfunction]
pub fn scenarios() -> Vec<&'static str> {
    SCENARIOS.to_vec()
}

#[pymethods]
impl PyScenario {
    /// Short name, such as `paper-e4`.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// What the scenario is, in a sentence.
    #[getter]
    fn description(&self) -> &str {
        &self.inner.description
    }

    /// Every parameter as a dict (`name`, `description`, `run`, `optimise`
    /// for E7, `model`), exactly as `railwear params --format json` prints
    /// them, in SI units (m, s, N, kg, A; the run's `duration` [s],
    /// `output_spacing` [m], `window` [m]). Edit it and pass it back to
    /// `railwear.scenario(...)`.
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::serialised(py, &self.inner)
    }

    /// The scenario as TOML text, as `railwear params` prints it (reads
    /// back unchanged with `railwear.scenario(text)`).
    fn to_toml(&self, py: Python<'_>) -> PyResult<String> {
        self.inner.to_toml().map_err(|e| errors::sim(py, &e))
    }

    /// A copy with MODEL.md section 10's estimated MR sleeper damper
    /// (b_min = 1e4 N s/m, b_max = 5e5 N s/m, i_max = 2 A, tau = 2 ms) on
    /// track segment `segment` (0-based), its current demand an input that
    /// the caller sets between steps (`Run.set_current_demand`): the plug
    /// for a control law of your own.
    #[pyo3(signature = (segment = 0))]
    fn with_external_device(&self, py: Python<'_>, segment: usize) -> PyResult<Self> {
        let mut s = self.inner.clone();
        s.model
            .install_device(segment, DeviceSpec::estimate(ControllerSpec::External))
            .map_err(|e| errors::input(py, e))?;
        let source = format!("scenario `{}`", s.name);
        Ok(Self {
            inner: checked(py, s, &source)?,
        })
    }

    fn __repr__(&self) -> String {
        format!("<railwear.Scenario {:?}>", self.inner.name)
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Self>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }
}
