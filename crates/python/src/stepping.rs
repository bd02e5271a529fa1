//! The plant stepped from Python: `railwear.Plant` and `railwear.Run`.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use railwear_methods::Method;
use railwear_model::{ControllerSpec, NamedSignals, Plant};
use railwear_ode::{Integrator, OdeSystem};
use railwear_sim::{IntegratorSpec, Scenario};

use crate::convert;
use crate::errors;
use crate::scenario::load;
use crate::simulate::{Simulation, method};

/// The wheelset/track plant of MODEL.md built from a scenario's model: an
/// ODE system with named states, inputs and outputs.
#[pyclass(name = "Plant", module = "railwear", frozen)]
pub struct PyPlant {
    plant: Plant,
    scenario: Scenario,
}

fn array<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

/// A state vector from Python, checked against the plant's dimension.
fn state_vector(
    py: Python<'_>,
    plant: &Plant,
    y: &PyReadonlyArray1<'_, f64>,
) -> PyResult<Vec<f64>> {
    let y = y.as_slice().map_err(|e| errors::input(py, e))?;
    if y.len() != plant.dim() {
        return Err(errors::input(
            py,
            format!(
                "state: expected {} values (the states {}), got {}",
                plant.dim(),
                plant.state_names().join(", "),
                y.len()
            ),
        ));
    }
    Ok(y.to_vec())
}

#[pymethods]
impl PyPlant {
    /// The plant of `scenario` (a `Scenario` or anything `railwear.scenario()` takes).
    #[new]
    fn new(scenario: &Bound<'_, PyAny>) -> PyResult<Self> {
        let py = scenario.py();
        let loaded = load(scenario)?;
        let source = crate::scenario::source(scenario, &loaded);
        let scenario = loaded;
        if scenario.model.track.flexible.is_some() {
            // The stepping API wraps the lumped plant; building it here
            // would silently drop the scenario's flexible track.
            return Err(errors::input(
                py,
                format!(
                    "{source} has a flexible track ([model.track.flexible]): railwear.Plant and railwear.Run step the lumped plant only; run it whole with railwear.simulate"
                ),
            ));
        }
        let plant = Plant::new(&scenario.model)
            .map_err(|e| errors::input(py, format!("[model] of {source}: {e}")))?;
        Ok(Self { plant, scenario })
    }

    /// State names, in state-vector order (MODEL.md section 8).
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.plant.state_names().to_vec()
    }

    /// Output names: the states, then `T` [N], `eps` [-], `xi` [m], `h` [m],
    /// `dh` [m/s], `dk_t` [N/m], `k_t` [N/m], `N` [N], `delta` [m], `T_c`
    /// [N], `s` [-], `w` [N] (abrasion rate -T eps), `W` [J/m] (wear number
    /// -T_c s), `F_act` [N], `i_act` [A], `i_des` [A], `ddz_t` [m/s^2],
    /// `z_wheel` [m], `contact_loss` (1 when N = 0), `segment` (index).
    #[getter]
    fn output_names(&self) -> Vec<String> {
        self.plant.output_names().to_vec()
    }

    /// Input names: `h` [m], `dh` [m/s], `dk_t` [N/m], and `i_des` [A] when a
    /// device takes an external current demand.
    #[getter]
    fn input_names(&self) -> Vec<String> {
        self.plant.input_names().to_vec()
    }

    /// Vehicle speed v [m/s].
    #[getter]
    fn speed(&self) -> f64 {
        self.plant.speed()
    }

    /// Typical magnitude of each state (the default absolute tolerances are
    /// `rtol` times these), in the states' units.
    fn state_scales<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.plant.state_scales())
    }

    /// The static equilibrium at time `t` [s]: velocities zero, the
    /// displacements balancing the static load (where every run starts).
    #[pyo3(signature = (t = 0.0))]
    fn equilibrium<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let y = self.plant.equilibrium(t).map_err(|e| errors::run(py, e))?;
        Ok(array(py, y))
    }

    /// Every output at time `t` [s] and state `y` (as many values as
    /// `state_names`), named by `output_names`.
    fn outputs<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        y: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let y = state_vector(py, &self.plant, &y)?;
        let mut out = vec![0.0; self.plant.output_names().len()];
        self.plant
            .outputs(t, &y, &mut out)
            .map_err(|e| errors::input(py, e))?;
        Ok(array(py, out))
    }

    /// The times [s] in (t0, t_end] where the wheel crosses a segment
    /// boundary (where the right-hand side jumps).
    fn stop_times(&self, t0: f64, t_end: f64) -> Vec<f64> {
        self.plant.stop_times(t0, t_end)
    }

    /// A stepping run of this plant from its static equilibrium at `t0`
    /// [s] (or from the state `y0`): `plant.run(**options)` is
    /// `railwear.Run(plant, **options)`, with its keywords (`integrator`,
    /// `rtol`, `atol`, `dt` [s], `t0` [s], `y0`).
    #[pyo3(signature = (**options))]
    fn run<'py>(
        slf: &Bound<'py, Self>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        slf.py().get_type::<Run>().call((slf,), options)
    }

    fn __repr__(&self) -> String {
        format!(
            "<railwear.Plant of {:?}: {} states, {} outputs>",
            self.scenario.name,
            self.plant.dim(),
            self.plant.output_names().len()
        )
    }
}

/// The integrator of a run. CVODE holds raw SUNDIALS pointers that may not
/// move between threads: it steps with the GIL held; the others release it.
enum Stepper {
    Portable(Box<dyn Integrator<Plant> + Send>),
    Local(Box<dyn Integrator<Plant>>),
}

impl Stepper {
    fn build(method: Method, options: railwear_ode::Options) -> Self {
        match method {
            Method::Rk4 => Self::Portable(Box::new(railwear_rk4::Rk4::new(options))),
            Method::Dopri5 => Self::Portable(Box::new(railwear_dopri5::Dopri5::new(options))),
            Method::ImplicitEuler => Self::Portable(Box::new(
                railwear_implicit_euler::ImplicitEuler::new(options),
            )),
            // Whatever `Method` builds (CVODE, or a method added later).
            other => Self::Local(other.build::<Plant>(options)),
        }
    }

    fn get(&self) -> &dyn Integrator<Plant> {
        match self {
            Self::Portable(i) => &**i,
            Self::Local(i) => &**i,
        }
    }

    fn get_mut(&mut self) -> &mut dyn Integrator<Plant> {
        match self {
            Self::Portable(i) => &mut **i,
            Self::Local(i) => &mut **i,
        }
    }

    /// Integrates to `t` [s], without the GIL where the integrator allows.
    fn advance_to(
        &mut self,
        py: Python<'_>,
        plant: &Plant,
        t: f64,
    ) -> Result<(), railwear_ode::OdeError> {
        match self {
            Self::Portable(i) => py.detach(|| i.advance_to(plant, t)),
            Self::Local(i) => i.advance_to(plant, t),
        }
    }
}

/// An integrator run of a plant, driven step by step from Python: start at
/// the static equilibrium, `advance_to(t)`, read the states and outputs,
/// set the device's current demand between steps (a zero-order hold: the
/// integrator restarts at each change), or hand a Python control law to
/// `control(...)`.
///
/// Made by `Plant.run(...)` or `Run(scenario, ...)`. The integrator's
/// settings default to the scenario's `run.integrator` (`rtol` [-], `atol`
/// [state units], `dt` [s]).
#[pyclass(module = "railwear", unsendable)]
pub struct Run {
    plant: Plant,
    stepper: Stepper,
    out: Vec<f64>,
}

/// A run's integrator keywords as the caller gave them (`None`: the
/// scenario's own setting).
struct IntegratorKeywords {
    /// The method's name.
    integrator: Option<String>,
    /// Relative tolerance.
    rtol: Option<f64>,
    /// Absolute tolerance.
    atol: Option<f64>,
    /// Fixed step [s].
    dt: Option<f64>,
}

impl Run {
    fn start(
        py: Python<'_>,
        p: &PyPlant,
        keywords: IntegratorKeywords,
        t0: f64,
        y0: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Self> {
        let IntegratorKeywords {
            integrator,
            rtol,
            atol,
            dt,
        } = keywords;
        let plant = p.plant.clone();
        let mut spec: IntegratorSpec = p.scenario.run.integrator.clone();
        if let Some(name) = integrator {
            spec.method = method(py, &name)?;
        }
        let positive = |name: &str, v: Option<f64>| match v {
            Some(x) if !(x.is_finite() && x > 0.0) => Err(errors::input(
                py,
                format!("{name} = {x:?} is out of range: expected a finite number > 0"),
            )),
            other => Ok(other),
        };
        if let Some(r) = positive("rtol", rtol)? {
            spec.rtol = r;
        }
        if let Some(a) = positive("atol", atol)? {
            spec.atol = Some(a);
        }
        if let Some(h) = positive("dt", dt)? {
            spec.step = Some(h);
        }
        if spec.method.needs_fixed_step() && spec.step.is_none() {
            return Err(errors::input(
                py,
                format!(
                    "integrator `{}` takes fixed steps: give the step with dt=<seconds>",
                    spec.method
                ),
            ));
        }
        if spec.method == Method::Cvode && spec.step.is_some() {
            return Err(errors::input(
                py,
                "integrator `cvode` always adapts its step: a fixed step (dt) does not apply to it",
            ));
        }
        if !t0.is_finite() {
            return Err(errors::input(
                py,
                format!("t0 = {t0:?} is out of range: expected a finite time [s]"),
            ));
        }
        let options = spec.options(&plant.state_scales());
        options
            .validate(plant.dim())
            .map_err(|e| errors::input(py, format!("integrator settings: {e}")))?;
        let y0 = match y0 {
            Some(y) => state_vector(py, &plant, &y)?,
            None => plant.equilibrium(t0).map_err(|e| errors::run(py, e))?,
        };
        let mut stepper = Stepper::build(spec.method, options);
        let i = stepper.get_mut();
        i.set_stop_times(&plant.stop_times(t0, f64::INFINITY))
            .map_err(|e| errors::input(py, e))?;
        i.init(&plant, t0, &y0).map_err(|e| errors::run(py, e))?;
        let out = vec![0.0; plant.output_names().len()];
        Ok(Self {
            plant,
            stepper,
            out,
        })
    }

    /// Recomputes the outputs at the integrator's time and state.
    fn refresh(&mut self, py: Python<'_>) -> PyResult<()> {
        let i = self.stepper.get();
        self.plant
            .outputs(i.time(), i.state(), &mut self.out)
            .map_err(|e| errors::run(py, e))
    }

    fn set_demand(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.plant.set_current_demand(value);
        self.stepper
            .get_mut()
            .restart(&self.plant)
            .map_err(|e| errors::run(py, e))
    }

    fn advance(&mut self, py: Python<'_>, t: f64) -> PyResult<()> {
        let now = self.stepper.get().time();
        if !(t.is_finite() && t >= now) {
            return Err(errors::input(
                py,
                format!("advance_to({t:?}): expected a finite time >= the run's time {now} s"),
            ));
        }
        self.stepper
            .advance_to(py, &self.plant, t)
            .map_err(|e| errors::run(py, e))
    }

    /// Segments (0-based) whose device takes an external current demand.
    fn external_devices(&self) -> Vec<usize> {
        self.plant
            .spec()
            .track
            .segments
            .iter()
            .enumerate()
            .filter(|(_, s)| {
                s.device
                    .as_ref()
                    .is_some_and(|d| matches!(d.controller, ControllerSpec::External))
            })
            .map(|(i, _)| i)
            .collect()
    }
}

#[pymethods]
impl Run {
    /// A run of the plant of `scenario` (a `Scenario`, a `Plant`, or anything
    /// `railwear.scenario()` takes), from the static equilibrium at `t0` [s]
    /// or from the state `y0`. `integrator` is `"rk4"`, `"dopri5"`,
    /// `"implicit-euler"` or `"cvode"`.
    #[new]
    #[pyo3(signature = (scenario, integrator = None, rtol = None, atol = None, dt = None, t0 = 0.0, y0 = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        scenario: &Bound<'_, PyAny>,
        integrator: Option<String>,
        rtol: Option<f64>,
        atol: Option<f64>,
        dt: Option<f64>,
        t0: f64,
        y0: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Self> {
        let keywords = IntegratorKeywords {
            integrator,
            rtol,
            atol,
            dt,
        };
        if let Ok(p) = scenario.cast::<PyPlant>() {
            return Self::start(py, p.get(), keywords, t0, y0);
        }
        let p = PyPlant::new(scenario)?;
        Self::start(py, &p, keywords, t0, y0)
    }

    /// The run's time t [s].
    #[getter]
    fn t(&self) -> f64 {
        self.stepper.get().time()
    }

    /// The state at `t`, in the order of `state_names` (a new array).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.stepper.get().state())
    }

    /// State names, in state-vector order.
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.plant.state_names().to_vec()
    }

    /// Every output at `t`, in the order of `output_names` (a new array).
    #[getter]
    fn outputs<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.refresh(py)?;
        Ok(PyArray1::from_slice(py, &self.out))
    }

    /// Output names (see `Plant.output_names` for their units).
    #[getter]
    fn output_names(&self) -> Vec<String> {
        self.plant.output_names().to_vec()
    }

    /// One output (or state) at `t` by name: `run["N"]` [N], `run["w"]` [N].
    fn __getitem__(&mut self, py: Python<'_>, name: &str) -> PyResult<f64> {
        let i = self
            .plant
            .output_index(name)
            .map_err(|e| pyo3::exceptions::PyKeyError::new_err(e.to_string()))?;
        self.refresh(py)?;
        Ok(self.out[i])
    }

    /// Integrates to time `t` [s] (>= the run's time), landing on it
    /// exactly. The GIL is released meanwhile (except with CVODE).
    fn advance_to(&mut self, py: Python<'_>, t: f64) -> PyResult<()> {
        self.advance(py, t)
    }

    /// Holds the current demand i_des [A] of the devices with an external
    /// controller (clamped to [0, i_max] by the device) from now on, and
    /// restarts the integrator (the input jumps). `device`, when given, is
    /// the segment (0-based) of the device meant; the plant holds one
    /// demand, shared by all of its external devices, so it must then be
    /// the only one.
    #[pyo3(signature = (value, device = None))]
    fn set_current_demand(
        &mut self,
        py: Python<'_>,
        value: f64,
        device: Option<usize>,
    ) -> PyResult<()> {
        if !value.is_finite() {
            return Err(errors::input(
                py,
                format!(
                    "current demand = {value:?} is out of range: expected a finite current [A]"
                ),
            ));
        }
        let external = self.external_devices();
        if external.is_empty() {
            return Err(errors::input(
                py,
                "the plant has no device with an external controller: install one with \
                 Scenario.with_external_device(segment)",
            ));
        }
        if let Some(d) = device
            && external != [d]
        {
            return Err(errors::input(
                py,
                format!(
                    "device {d}: the devices with an external controller are on segments {external:?}, \
                     and the plant holds one demand shared by all of them: call \
                     set_current_demand(value) without device"
                ),
            ));
        }
        self.set_demand(py, value)
    }

    /// The held current demand i_des [A].
    #[getter]
    fn current_demand(&self) -> f64 {
        self.plant.current_demand()
    }

    /// The integrator's work so far (steps, rejected steps, right-hand side
    /// evaluations, restarts, ...), as a dict.
    fn statistics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::serialised(py, &self.stepper.get().statistics())
    }

    /// Runs a sampled control loop to time `until` [s]: every `period` [s]
    /// it calls `law(t, outputs)` (outputs a numpy array in the order of
    /// `output_names`) for a current demand [A], holds it until the next
    /// sample (restarting the integrator), and records the outputs
    /// `monitor` times per period, at `t0 + k period / monitor`. Returns
    /// the recorded samples as a `Simulation` (its `summary` the
    /// integrator's statistics). An exception raised by `law` stops the
    /// loop and propagates.
    #[pyo3(signature = (law, period, until, monitor = 1))]
    fn control(
        &mut self,
        py: Python<'_>,
        law: &Bound<'_, PyAny>,
        period: f64,
        until: f64,
        monitor: usize,
    ) -> PyResult<Simulation> {
        if !(period.is_finite() && period > 0.0) {
            return Err(errors::input(
                py,
                format!("period = {period:?} is out of range: expected a finite time > 0 [s]"),
            ));
        }
        if monitor == 0 {
            return Err(errors::input(
                py,
                "monitor = 0 is out of range: expected at least 1 sample per period",
            ));
        }
        if self.external_devices().is_empty() {
            return Err(errors::input(
                py,
                "the plant has no device with an external controller: install one with \
                 Scenario.with_external_device(segment)",
            ));
        }
        let t0 = self.t();
        if !(until.is_finite() && until >= t0) {
            return Err(errors::input(
                py,
                format!("until = {until:?}: expected a finite time >= the run's time {t0} s"),
            ));
        }
        let periods = ((until - t0) / period + 1e-9).floor() as usize;
        let dt = period / monitor as f64;
        let n_out = self.out.len();
        let mut time = Vec::with_capacity(periods * monitor + 1);
        let mut columns = vec![Vec::with_capacity(periods * monitor + 1); n_out];
        let mut record = |t: f64, out: &[f64]| {
            time.push(t);
            for (c, &v) in columns.iter_mut().zip(out) {
                c.push(v);
            }
        };
        self.refresh(py)?;
        record(t0, &self.out);
        for k in 0..periods {
            let t = t0 + (k * monitor) as f64 * dt;
            self.refresh(py)?;
            let demand: f64 = law
                .call1((t, PyArray1::from_slice(py, &self.out)))?
                .extract()
                .map_err(|e| {
                    errors::input(
                        py,
                        format!("the control law must return a current [A]: {e}"),
                    )
                })?;
            if !demand.is_finite() {
                return Err(errors::input(
                    py,
                    format!(
                        "the control law returned {demand:?} at t = {t} s: expected a finite current [A]"
                    ),
                ));
            }
            self.set_demand(py, demand)?;
            for j in 1..=monitor {
                let tj = t0 + (k * monitor + j) as f64 * dt;
                self.advance(py, tj)?;
                self.refresh(py)?;
                record(tj, &self.out);
            }
        }
        let stats = self.statistics(py)?;
        Ok(Simulation::new(
            py,
            self.plant.output_names().to_vec(),
            time,
            columns,
            stats,
        ))
    }

    fn __repr__(&self) -> String {
        let i = self.stepper.get();
        format!("<railwear.Run with {} at t = {} s>", i.name(), i.time())
    }
}
