//! The plant stepped from Python: `railwear.Plant` and `railwear.Run`.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use railwear_methods::Method;
use railwear_model::{ControllerSpec, NamedSignals, Plant};
use railwear_ode::Integrator;
use railwear_sim::{IntegratorSpec, Scenario, ScenarioPlant, tabulate_for_run};

use crate::convert;
use crate::errors;
use crate::scenario::load;
use crate::simulate::{Simulation, method};

/// The wheelset/track plant of MODEL.md built from a scenario's model (the
/// lumped track, or the flexible track of TRACK.md when the model has
/// `[model.track.flexible]`, full FE or modal as its `formulation` says):
/// an ODE system with named states, inputs and outputs.
#[pyclass(name = "Plant", module = "railwear", frozen)]
pub struct PyPlant {
    plant: ScenarioPlant,
    scenario: Scenario,
}

impl PyPlant {
    /// The devices whose current demand is an input (an external
    /// controller): segments (0-based) of the lumped track, sleepers `j` of
    /// the flexible one.
    fn external_devices(&self) -> Vec<usize> {
        let external =
            |d: &railwear_model::DeviceSpec| matches!(d.controller, ControllerSpec::External);
        match &self.scenario.model.track.flexible {
            None => self
                .scenario
                .model
                .track
                .segments
                .iter()
                .enumerate()
                .filter(|(_, s)| s.device.as_ref().is_some_and(external))
                .map(|(i, _)| i)
                .collect(),
            Some(f) => {
                let mut sleepers: Vec<usize> = f
                    .devices
                    .iter()
                    .filter(|g| external(&g.device))
                    .flat_map(|g| g.sleepers.iter().copied())
                    .collect();
                sleepers.sort_unstable();
                sleepers
            }
        }
    }
}

fn array<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

/// An error of the plant's static equilibrium as Python sees it: a start
/// time the plant cannot start at (`ModelError::OutOfRange` on `t0`, the
/// flexible track's only start is 0) is the caller's input; anything else
/// (Newton not converging) the run's.
fn equilibrium_error(py: Python<'_>, e: railwear_model::ModelError) -> PyErr {
    match &e {
        railwear_model::ModelError::OutOfRange { key, .. } if key == "t0" => errors::input(py, e),
        _ => errors::run(py, e),
    }
}

/// A state vector from Python, checked against the plant's dimension.
fn state_vector(
    py: Python<'_>,
    plant: &ScenarioPlant,
    y: &PyReadonlyArray1<'_, f64>,
) -> PyResult<Vec<f64>> {
    let y = y.as_slice().map_err(|e| errors::input(py, e))?;
    if y.len() != plant.dim() {
        let names = plant.state_names();
        let listed = if names.len() > 40 {
            format!("{}, ...", names[..40].join(", "))
        } else {
            names.join(", ")
        };
        return Err(errors::input(
            py,
            format!(
                "state: expected {} values (the states {listed}), got {}",
                plant.dim(),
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
        let plant = if scenario.model.track.flexible.is_some() {
            // Placed and tabulated for the scenario's run, as `simulate` builds it.
            ScenarioPlant::new(&scenario)
                .map_err(|e| errors::input(py, format!("[model] of {source}: {e}")))?
        } else {
            // Its irregularity tabulated over the scenario's run (45 ns a
            // right-hand side instead of 5.4 us for the 255-harmonic sum;
            // outside the table the sum, the same values to round-off), as
            // the C ABI steps it.
            let plant = Plant::new(&scenario.model)
                .map_err(|e| errors::input(py, format!("[model] of {source}: {e}")))?;
            ScenarioPlant::Lumped(Box::new(
                tabulate_for_run(plant, &scenario.run)
                    .map_err(|e| errors::input(py, format!("[run] of {source}: {e}")))?,
            ))
        };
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
    /// `z_wheel` [m], `contact_loss` (1 when N = 0), `segment` (index). On
    /// the flexible track: the states, `T`, `eps`, `xi`, `x_w` [m], `h`,
    /// `dh`, `N`, `delta`, `T_c`, `s`, `w`, `W`, `w_c` [m] (rail deflection
    /// under the wheel), `dw_c` [m/s], `z_wheel`, `contact_loss`, then per
    /// device `F_act[j]` [N], `i_des[j]` [A], `ddz_s[j]` [m/s^2].
    #[getter]
    fn output_names(&self) -> Vec<String> {
        self.plant.output_names().to_vec()
    }

    /// Input names: `h` [m], `dh` [m/s], `dk_t` [N/m], and `i_des` [A] when a
    /// device takes an external current demand; on the flexible track
    /// `i_des[j]` for each device with an external controller.
    #[getter]
    fn input_names(&self) -> Vec<String> {
        match &self.plant {
            ScenarioPlant::Lumped(p) => p.input_names().to_vec(),
            _ => self
                .external_devices()
                .iter()
                .map(|j| format!("i_des[{j}]"))
                .collect(),
        }
    }

    /// The sleepers `j` that carry a device on the flexible track, in the
    /// order of their states (empty on the lumped track).
    #[getter]
    fn device_sleepers(&self) -> Vec<usize> {
        self.plant.device_sleepers()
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
    /// On the flexible track only at `t = 0` (the wheel at its start).
    #[pyo3(signature = (t = 0.0))]
    fn equilibrium<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let y = self
            .plant
            .equilibrium(t)
            .map_err(|e| equilibrium_error(py, e))?;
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

    /// The times [s] in (t0, t_end] where the right-hand side jumps: the
    /// wheel crossing a segment boundary (lumped track) or a rail node
    /// (flexible track).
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
    Portable(Box<dyn Integrator<ScenarioPlant> + Send>),
    Local(Box<dyn Integrator<ScenarioPlant>>),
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
            other => Self::Local(other.build::<ScenarioPlant>(options)),
        }
    }

    fn get(&self) -> &dyn Integrator<ScenarioPlant> {
        match self {
            Self::Portable(i) => &**i,
            Self::Local(i) => &**i,
        }
    }

    fn get_mut(&mut self) -> &mut dyn Integrator<ScenarioPlant> {
        match self {
            Self::Portable(i) => &mut **i,
            Self::Local(i) => &mut **i,
        }
    }

    /// Integrates to `t` [s], without the GIL where the integrator allows.
    fn advance_to(
        &mut self,
        py: Python<'_>,
        plant: &ScenarioPlant,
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
    plant: ScenarioPlant,
    stepper: Stepper,
    out: Vec<f64>,
    /// The devices whose demand is an input (see `PyPlant::external_devices`).
    external: Vec<usize>,
}

/// A current demand from Python: one for every external device, or one
/// per external device in order.
enum Demand {
    /// The same demand for all [A].
    All(f64),
    /// Device by device [A].
    Each(Vec<f64>),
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
            None => plant
                .equilibrium(t0)
                .map_err(|e| equilibrium_error(py, e))?,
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
            external: p.external_devices(),
        })
    }

    /// Recomputes the outputs at the integrator's time and state.
    fn refresh(&mut self, py: Python<'_>) -> PyResult<()> {
        let i = self.stepper.get();
        self.plant
            .outputs(i.time(), i.state(), &mut self.out)
            .map_err(|e| errors::run(py, e))
    }

    /// What a control law returned at `t` [s] as a demand: a current [A]
    /// for every external device, or (flexible track) one per external
    /// device in order; each finite.
    fn law_demand(&self, py: Python<'_>, returned: &Bound<'_, PyAny>, t: f64) -> PyResult<Demand> {
        let flexible = matches!(self.plant, ScenarioPlant::Flexible(_));
        let demand = match returned.extract::<f64>() {
            Ok(v) => Demand::All(v),
            Err(_) if flexible => {
                let each: Vec<f64> = returned.extract().map_err(|e| {
                    errors::input(
                        py,
                        format!(
                            "the control law must return a current [A] or one per external device ({}): {e}",
                            self.external.len()
                        ),
                    )
                })?;
                if each.len() != self.external.len() {
                    return Err(errors::input(
                        py,
                        format!(
                            "the control law returned {} currents at t = {t} s: expected one per external device at sleepers {:?}",
                            each.len(),
                            self.external
                        ),
                    ));
                }
                Demand::Each(each)
            }
            Err(e) => {
                return Err(errors::input(
                    py,
                    format!("the control law must return a current [A]: {e}"),
                ));
            }
        };
        let values = match &demand {
            Demand::All(v) => std::slice::from_ref(v),
            Demand::Each(v) => v.as_slice(),
        };
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(errors::input(
                py,
                format!(
                    "the control law returned {v:?} at t = {t} s: expected a finite current [A]"
                ),
            ));
        }
        Ok(demand)
    }

    /// The held demand of the flexible track's device at sleeper `j`.
    fn demand_of(&self, py: Python<'_>, j: usize) -> PyResult<f64> {
        match &self.plant {
            ScenarioPlant::Flexible(p) => p
                .device_sleepers()
                .iter()
                .position(|&s| s == j)
                .map(|k| p.current_demands()[k])
                .ok_or_else(|| errors::input(py, format!("no device at sleeper {j}"))),
            _ => Err(errors::input(
                py,
                "the lumped track's devices sit on segments",
            )),
        }
    }

    /// Refuses a demand when no device takes one.
    fn check_external(&self, py: Python<'_>) -> PyResult<()> {
        if !self.external.is_empty() {
            return Ok(());
        }
        Err(errors::input(
            py,
            match self.plant {
                ScenarioPlant::Flexible(_) => {
                    "the plant has no device with an external controller: give a device group \
                     with controller = { kind = \"external\" } under [model.track.flexible]"
                }
                _ => {
                    "the plant has no device with an external controller: install one with \
                     Scenario.with_external_device(segment)"
                }
            },
        ))
    }

    fn set_demand(&mut self, py: Python<'_>, demand: &Demand) -> PyResult<()> {
        match (&mut self.plant, demand) {
            (ScenarioPlant::Lumped(p), Demand::All(value)) => p.set_current_demand(*value),
            (ScenarioPlant::Flexible(p), _) => {
                for (k, &j) in self.external.iter().enumerate() {
                    let value = match demand {
                        Demand::All(v) => *v,
                        Demand::Each(v) => v[k],
                    };
                    p.set_current_demand(j, value)
                        .map_err(|e| errors::input(py, e))?;
                }
            }
            _ => {
                return Err(errors::input(
                    py,
                    "the lumped plant holds one current demand shared by its external devices: give one value",
                ));
            }
        }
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
    /// restarts the integrator (the input jumps). On the lumped track
    /// `device`, when given, is the segment (0-based) of the device meant;
    /// the plant holds one demand, shared by all of its external devices,
    /// so it must then be the only one. On the flexible track `device` is
    /// the sleeper `j` of one device (see `Plant.device_sleepers`), and
    /// without it every external device takes the demand.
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
        self.check_external(py)?;
        let external = &self.external;
        match (&self.plant, device) {
            (ScenarioPlant::Flexible(_), Some(j)) => {
                if !external.contains(&j) {
                    return Err(errors::input(
                        py,
                        format!(
                            "device {j}: the devices with an external controller sit at sleepers {external:?}"
                        ),
                    ));
                }
                let each = external
                    .iter()
                    .map(|&k| {
                        if k == j {
                            Ok(value)
                        } else {
                            self.demand_of(py, k)
                        }
                    })
                    .collect::<PyResult<Vec<f64>>>()?;
                self.set_demand(py, &Demand::Each(each))
            }
            (_, Some(d)) if external != &[d] => Err(errors::input(
                py,
                format!(
                    "device {d}: the devices with an external controller are on segments {external:?}, \
                     and the plant holds one demand shared by all of them: call \
                     set_current_demand(value) without device"
                ),
            )),
            _ => self.set_demand(py, &Demand::All(value)),
        }
    }

    /// The held current demand i_des [A] (on the flexible track: of its one
    /// external device; see `current_demands` for several).
    #[getter]
    fn current_demand(&self, py: Python<'_>) -> PyResult<f64> {
        match (&self.plant, self.external.as_slice()) {
            (ScenarioPlant::Lumped(p), _) => Ok(p.current_demand()),
            (_, [j]) => self.demand_of(py, *j),
            _ => Err(errors::input(
                py,
                format!(
                    "the plant has external devices at sleepers {:?}: read current_demands",
                    self.external
                ),
            )),
        }
    }

    /// The held current demands i_des [A], one per external device (in the
    /// order of `input_names`; the lumped track's one shared demand).
    #[getter]
    fn current_demands(&self, py: Python<'_>) -> PyResult<Vec<f64>> {
        match &self.plant {
            ScenarioPlant::Lumped(p) => Ok(vec![p.current_demand(); self.external.len().min(1)]),
            _ => self
                .external
                .iter()
                .map(|&j| self.demand_of(py, j))
                .collect(),
        }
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
        self.check_external(py)?;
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
            let returned = law.call1((t, PyArray1::from_slice(py, &self.out)))?;
            let demand = self.law_demand(py, &returned, t)?;
            self.set_demand(py, &demand)?;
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
