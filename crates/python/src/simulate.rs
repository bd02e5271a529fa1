//! `railwear.simulate(...)` (what `railwear simulate` computes) and
//! `railwear.optimise(...)` (what `railwear optimise` computes).

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use railwear_methods::Method;
use railwear_sim::{RunOutput, Scenario, ScenarioPlant, SimError, optimise_gain, run_built};

use crate::convert;
use crate::errors;
use crate::scenario::load;

/// Sampled signals by name, and what the run measured.
///
/// `time` [s] and `distance` (the position along the track xi = v t [m])
/// are numpy arrays; every state and output of the plant is one too, by
/// its name (`sim["N"]`, `sim["w"]`; `sim.names` lists them in the order of
/// the CSV file `railwear simulate` writes, after `t`). `summary` is the
/// dict that `summary.json` holds.
#[pyclass(module = "railwear", frozen)]
pub struct Simulation {
    names: Vec<String>,
    samples: usize,
    time: Py<PyArray1<f64>>,
    columns: Vec<Py<PyArray1<f64>>>,
    summary: Py<PyAny>,
}

impl Simulation {
    /// A result from the sample times and one column per name.
    pub(crate) fn new(
        py: Python<'_>,
        names: Vec<String>,
        time: Vec<f64>,
        columns: Vec<Vec<f64>>,
        summary: Bound<'_, PyAny>,
    ) -> Self {
        let freeze = |v: Vec<f64>| {
            let a = PyArray1::from_vec(py, v);
            // The arrays are results: read-only, so that a caller cannot
            // change what another reference to the result sees.
            a.readwrite().make_nonwriteable();
            a.unbind()
        };
        Self {
            names,
            samples: time.len(),
            time: freeze(time),
            columns: columns.into_iter().map(freeze).collect(),
            summary: summary.unbind(),
        }
    }

    fn column(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyArray1<f64>>> {
        match self.names.iter().position(|n| n == name) {
            Some(i) => Ok(self.columns[i].clone_ref(py)),
            None if name == "t" => Ok(self.time.clone_ref(py)),
            None => Err(pyo3::exceptions::PyKeyError::new_err(format!(
                "no signal `{name}`: the signals are t, {}",
                self.names.join(", ")
            ))),
        }
    }
}

#[pymethods]
impl Simulation {
    /// Sample times t [s].
    #[getter]
    fn time(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.time.clone_ref(py)
    }

    /// Position along the track xi = v t [m] at each sample (the output `xi`).
    #[getter]
    fn distance(&self, py: Python<'_>) -> PyResult<Py<PyArray1<f64>>> {
        self.column(py, "xi")
    }

    /// Names of the signals (states, then outputs), in the CSV's order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.names.clone()
    }

    /// What the run measured, as `summary.json` holds it (units in the key
    /// names' documentation: forces [N], wavelengths [m], `wall_time_s` [s]).
    #[getter]
    fn summary(&self, py: Python<'_>) -> Py<PyAny> {
        self.summary.clone_ref(py)
    }

    /// Every signal by name, `t` first, as a dict of numpy arrays.
    fn columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("t", self.time.bind(py))?;
        for (n, c) in self.names.iter().zip(&self.columns) {
            d.set_item(n, c.bind(py))?;
        }
        Ok(d)
    }

    fn __getitem__(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyArray1<f64>>> {
        self.column(py, name)
    }

    fn __contains__(&self, name: &str) -> bool {
        name == "t" || self.names.iter().any(|n| n == name)
    }

    fn __len__(&self) -> usize {
        self.samples
    }

    fn __repr__(&self) -> String {
        format!(
            "<railwear.Simulation: {} samples of t and {} signals>",
            self.samples,
            self.names.len()
        )
    }
}

/// A run setting given to `simulate`: a finite number > 0 or absent.
fn positive(py: Python<'_>, name: &str, value: Option<f64>) -> PyResult<Option<f64>> {
    match value {
        Some(v) if !(v.is_finite() && v > 0.0) => Err(errors::input(
            py,
            format!("{name} = {v:?} is out of range: expected a finite number > 0"),
        )),
        other => Ok(other),
    }
}

/// An integrator by name (`rk4`, `dopri5`, `implicit-euler`, `cvode`).
pub(crate) fn method(py: Python<'_>, name: &str) -> PyResult<Method> {
    let m: Method = name.parse().map_err(|_| {
        errors::input(
            py,
            format!(
                "unknown integrator `{name}`: expected one of {}",
                Method::ALL.map(Method::name).join(", ")
            ),
        )
    })?;
    if !m.is_available() {
        return Err(errors::input(
            py,
            format!("integrator `{m}` is not available in this build (built without CVODE)"),
        ));
    }
    Ok(m)
}

/// The settings `simulate` takes over the scenario's, as the command
/// line's flags do.
pub(crate) struct Overrides {
    pub integrator: Option<String>,
    pub rtol: Option<f64>,
    pub atol: Option<f64>,
    pub dt: Option<f64>,
    pub output_spacing: Option<f64>,
    pub duration: Option<f64>,
}

/// The scenario with `o` applied and checked as `railwear simulate` checks
/// it before running, and its plant (the lumped one, or the flexible
/// track's, full FE or modal, when the model has `[track.flexible]`).
pub(crate) fn prepare(
    py: Python<'_>,
    mut scenario: Scenario,
    source: &str,
    o: &Overrides,
) -> PyResult<(Scenario, ScenarioPlant)> {
    let rtol = positive(py, "rtol", o.rtol)?;
    let atol = positive(py, "atol", o.atol)?;
    let dt = positive(py, "dt", o.dt)?;
    let spacing = positive(py, "output_spacing", o.output_spacing)?;
    let duration = positive(py, "duration", o.duration)?;
    let chosen = o
        .integrator
        .as_deref()
        .map(|name| method(py, name))
        .transpose()?;
    scenario.run.apply(&railwear_sim::RunOverrides {
        method: chosen,
        rtol,
        atol,
        step: dt,
        output_spacing: spacing,
        duration,
        ..railwear_sim::RunOverrides::default()
    });
    let run = &scenario.run;
    let m = run.integrator.method;
    if !m.is_available() {
        return Err(errors::input(
            py,
            format!("integrator `{m}` is not available in this build (built without CVODE)"),
        ));
    }
    if m.needs_fixed_step() && run.integrator.step.is_none() {
        return Err(errors::input(
            py,
            format!("integrator `{m}` takes fixed steps: give the step with dt=<seconds>"),
        ));
    }
    if m == Method::Cvode && run.integrator.step.is_some() {
        return Err(errors::input(
            py,
            "integrator `cvode` always adapts its step: a fixed step (dt or \
             run.integrator.step) does not apply to it",
        ));
    }
    scenario.validate_run().map_err(|e| errors::sim(py, &e))?;
    let plant = ScenarioPlant::new(&scenario)
        .map_err(|e| errors::input(py, format!("[model] of {source}: {e}")))?;
    plant
        .check_integrator(&scenario.run)
        .map_err(|e| errors::input(py, e))?;
    scenario
        .run
        .integrator
        .options(&plant.state_scales())
        .validate(plant.dim())
        .map_err(|e| errors::input(py, format!("run.integrator: {e}")))?;
    Ok((scenario, plant))
}

/// Runs a scenario as `railwear simulate` does and returns every sample.
///
/// `scenario` is a `Scenario` or anything `railwear.scenario()` takes. The
/// other arguments override the scenario's run settings, as the command
/// line's flags do: `integrator` (`"rk4"`, `"dopri5"`, `"implicit-euler"`,
/// `"cvode"`), `rtol` [-], `atol` [state units] (default: `rtol` times each
/// state's typical magnitude), `dt` the fixed step [s] (needed by rk4),
/// `output_spacing` the spacing of the samples along the track [m],
/// `duration` the simulated time [s].
///
/// The arrays and the summary equal, bit for bit, what `railwear simulate`
/// writes to `timeseries.csv` and `summary.json` for the same settings
/// (except `wall_time_s`, a wall-clock time). A scenario with a flexible
/// track runs its plant (full FE, or modal with `formulation = {kind =
/// "modal"}`), and the signals are its outputs without the track's own
/// states (the wheelset, `w_c`, `N`, `w`, the devices' forces, ...). The GIL is released while it
/// runs. Raises `railwear.InputError` for bad settings and
/// `railwear.RunError` for a run that fails.
#[pyfunction]
#[pyo3(signature = (scenario, integrator = None, rtol = None, atol = None, dt = None,
                    output_spacing = None, duration = None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    integrator: Option<String>,
    rtol: Option<f64>,
    atol: Option<f64>,
    dt: Option<f64>,
    output_spacing: Option<f64>,
    duration: Option<f64>,
) -> PyResult<Simulation> {
    let overrides = Overrides {
        integrator,
        rtol,
        atol,
        dt,
        output_spacing,
        duration,
    };
    let loaded = load(scenario)?;
    let source = crate::scenario::source(scenario, &loaded);
    let (scenario, plant) = prepare(py, loaded, &source, &overrides)?;
    let names = plant.recorded_output_names().to_vec();
    let result = py.detach(move || run_collecting(&scenario, &plant));
    let (output, time, columns) = result.map_err(|e| errors::sim(py, &e))?;
    let summary = convert::serialised(py, &output.summary)?;
    Ok(Simulation::new(py, names, time, columns, summary))
}

/// A run's output, its sample times [s] and one column per output.
type Collected = (RunOutput, Vec<f64>, Vec<Vec<f64>>);

/// The run, with every sample kept by column.
fn run_collecting(scenario: &Scenario, plant: &ScenarioPlant) -> Result<Collected, SimError> {
    let speed = plant.speed();
    let r = &scenario.run;
    // The number of samples of the run's grid, to reserve the columns.
    let expected = (r.duration * speed / r.output_spacing + 1e-9).floor() as usize + 1;
    let mut time = Vec::with_capacity(expected);
    let mut columns = vec![Vec::with_capacity(expected); plant.recorded_output_names().len()];
    let mut observer = |t: f64, outputs: &[f64]| -> Result<(), SimError> {
        time.push(t);
        for (c, &v) in columns.iter_mut().zip(outputs) {
            c.push(v);
        }
        Ok(())
    };
    let output = run_built(&scenario.name, plant, &scenario.run, Some(&mut observer))?;
    Ok((output, time, columns))
}

/// Experiment E7 as `railwear optimise` runs it: the acceleration-feedback
/// gain k_opt [kg] of the semi-active track, optimised by MCS to minimise
/// the window maximum of |w| [N], then compared with the passive track and
/// the device at constant current.
///
/// `scenario` must carry an `[optimise]` table (`"paper-e7"`,
/// `"extended-e7"`); `evaluations` overrides its simulation budget. Returns
/// the dict that `optimum.json` holds (`gain` [kg], `objective` [N], the
/// `history` of every evaluation, the `comparison` of the cases). The GIL
/// is released while it runs (minutes at the default budget).
#[pyfunction]
#[pyo3(signature = (scenario, evaluations = None))]
pub fn optimise<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    evaluations: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let s = load(scenario)?;
    let source = crate::scenario::source(scenario, &s);
    let mut s = crate::scenario::checked(py, s, &source)?;
    let name = s.name.clone();
    let Some(spec) = s.optimise.as_mut() else {
        return Err(errors::input(
            py,
            format!(
                "scenario `{name}` has no [optimise] table: use an E7 scenario (paper-e7, extended-e7)"
            ),
        ));
    };
    if let Some(n) = evaluations {
        if n == 0 {
            return Err(errors::input(
                py,
                "evaluations = 0 is out of range: expected at least 1",
            ));
        }
        spec.max_evaluations = n;
    }
    let out = py
        .detach(move || optimise_gain(&s, &railwear_paper::catalogue::E7_BANDS, &mut |_, _, _| {}))
        .map_err(|e| match e {
            SimError::Optimiser(_) | SimError::Run { .. } => errors::input(py, e),
            other => errors::run(py, other),
        })?;
    convert::serialised(py, &out)
}
