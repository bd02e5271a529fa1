//! FMI 3.0 co-simulation on the same run as the C ABI: the functions of
//! `fmi3Functions.h` that `railwear.fmu` exports (its binary is this
//! library), and its `modelDescription.xml` ([`model_description`](crate::fmi3::model_description)).
//!
//! Between communication points the plant's own integrator runs
//! ([`Run::advance_to`]); the input i_des \[A\] is held over a step (a new
//! value restarts the integrator at the communication point). A scenario
//! with a flexible track runs the flexible plant with i_des on every
//! device (each device at its sleeper under external control), its
//! outputs mapped onto the fixed list as
//! [`FLEXIBLE_MAPPING`](crate::fmi3::FLEXIBLE_MAPPING) says. Parameters:
//! the scenario (a built-in name or a TOML file), the speed v [m/s] and
//! the load P \[N\] (0: the scenario's), the integrator and its relative
//! tolerance (empty / 0: the scenario's), and whether the devices take
//! their current from the input. The state can be saved and restored
//! (`fmi3GetFMUState` / `fmi3SetFMUState`), not serialised.
//!
//! Functions for capabilities the model description does not declare
//! (model exchange, scheduled execution, clocks, derivatives, serialised
//! states, types other than Float64, Boolean and String) are exported, as
//! the standard requires, and return `fmi3Error` with a log message.

use railwear_model::NamedSignals;
use std::ffi::{CStr, CString, c_char, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

use crate::engine::{self, PlantHandle, Run, Settings, Snapshot};
use railwear_sim::ScenarioPlant;

/// `fmi3Status`.
pub type Fmi3Status = i32;
/// `fmi3OK`.
pub const FMI3_OK: Fmi3Status = 0;
/// `fmi3Warning`.
pub const FMI3_WARNING: Fmi3Status = 1;
/// `fmi3Error`.
pub const FMI3_ERROR: Fmi3Status = 3;
/// `fmi3ValueReference`.
pub type Vr = u32;
/// `fmi3LogMessageCallback`.
pub type LogMessage =
    Option<unsafe extern "C" fn(*mut c_void, Fmi3Status, *const c_char, *const c_char)>;

/// The instantiation token of this build's model description.
pub const INSTANTIATION_TOKEN: &str = concat!("{railwear-", env!("CARGO_PKG_VERSION"), "}");
/// The default scenario.
pub const DEFAULT_SCENARIO: &str = "paper-e4";

/// Value reference of the independent variable `time` \[s\].
pub const VR_TIME: Vr = 0;
/// Parameter `scenario` (String): a built-in name or a TOML file.
pub const VR_SCENARIO: Vr = 1;
/// Parameter `speed` v [m/s] (0: the scenario's).
pub const VR_SPEED: Vr = 2;
/// Parameter `load` P \[N\] (0: the scenario's).
pub const VR_LOAD: Vr = 3;
/// Parameter `external_control` (Boolean): devices take i_des from the input.
pub const VR_EXTERNAL: Vr = 4;
/// Parameter `integrator` (String; empty: the scenario's).
pub const VR_METHOD: Vr = 5;
/// Parameter `rtol` [-] (0: the scenario's).
pub const VR_RTOL: Vr = 6;
/// Calculated parameter `device_b_min` [N s/m]: the first device's minimum
/// damping b_min (0 without device).
pub const VR_B_MIN: Vr = 20;
/// Calculated parameter `device_b_max` [N s/m]: its maximum damping b_max.
pub const VR_B_MAX: Vr = 21;
/// Calculated parameter `device_i_max` \[A\]: its maximum current i_max.
pub const VR_I_MAX: Vr = 22;
/// Input `i_des` \[A\]: the devices' current demand.
pub const VR_DEMAND: Vr = 10;
/// First output's value reference; output `k` is `VR_OUTPUTS + k`.
pub const VR_OUTPUTS: Vr = 100;

/// The outputs: (plant output name, unit, description). Every one exists
/// for every scenario of the lumped track (the states `z_t`, `dz_t` and
/// the derived outputs of MODEL.md section 8); on the flexible track the
/// names it shares are its own outputs, and the others are what
/// [`FLEXIBLE_MAPPING`] says.
pub const OUTPUTS: [(&str, &str, &str); 19] = [
    ("N", "N", "normal contact force N"),
    ("T", "N", "dynamic longitudinal force T = T_c - T_c0"),
    ("eps", "1", "dynamic creepage eps = -r dphi / v"),
    ("w", "N", "abrasion rate w = -T eps"),
    ("W", "N", "T-gamma wear number W = -T_c s [J/m]"),
    ("T_c", "N", "total longitudinal creep force T_c"),
    ("s", "1", "total creepage s"),
    ("xi", "m", "position along the track xi = v t"),
    ("h", "m", "rail irregularity h(xi)"),
    (
        "dk_t",
        "N/m",
        "track stiffness variation dk_t (lumped track; NaN on the flexible track)",
    ),
    (
        "k_t",
        "N/m",
        "track stiffness k_t (lumped track; NaN on the flexible track)",
    ),
    ("delta", "m", "contact compression delta"),
    (
        "F_act",
        "N",
        "device force F_act (flexible track: the sum over its devices)",
    ),
    (
        "i_act",
        "A",
        "device current i_act (flexible track: the mean over its devices)",
    ),
    (
        "ddz_t",
        "m/s2",
        "track acceleration ddz_t (lumped track; NaN on the flexible track)",
    ),
    ("z_wheel", "m", "wheel displacement"),
    (
        "contact_loss",
        "1",
        "1 when the wheel has left the rail (N = 0)",
    ),
    (
        "z_t",
        "m",
        "track displacement z_t (up positive, from the static equilibrium; flexible track: w_c - w_P, the rail deflection under the wheel from its static value)",
    ),
    ("dz_t", "m/s", "track velocity dz_t (flexible track: dw_c)"),
];

/// The `modelDescription.xml` of `railwear.fmu`, with `step` \[s\] as the
/// default communication step and `stop` \[s\] as the default stop time.
#[must_use]
pub fn model_description(step: f64, stop: f64) -> String {
    let v = env!("CARGO_PKG_VERSION");
    let mut x = format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="railwear" instantiationToken="{INSTANTIATION_TOKEN}" description="Wheelset/track interaction and rail corrugation (railwear {v}): the plant of MODEL.md with its own integrator between communication points" generationTool="railwear-capi {v}" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="railwear" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="true" canSerializeFMUState="false" providesIntermediateUpdate="false" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false"/>
  <UnitDefinitions>
"#
    );
    for (name, exps) in [
        ("s", "s=\"1\""),
        ("m", "m=\"1\""),
        ("m/s", "m=\"1\" s=\"-1\""),
        ("m/s2", "m=\"1\" s=\"-2\""),
        ("N", "kg=\"1\" m=\"1\" s=\"-2\""),
        ("N/m", "kg=\"1\" s=\"-2\""),
        ("A", "A=\"1\""),
        ("N.s/m", "kg=\"1\" s=\"-1\""),
    ] {
        x.push_str(&format!(
            "    <Unit name=\"{name}\"><BaseUnit {exps}/></Unit>\n"
        ));
    }
    x.push_str(&format!(
        r#"  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="{stop:?}" stepSize="{step:?}"/>
  <ModelVariables>
    <Float64 name="time" valueReference="{VR_TIME}" causality="independent" variability="continuous" unit="s" description="simulated time"/>
    <String name="scenario" valueReference="{VR_SCENARIO}" causality="parameter" variability="fixed" description="built-in scenario name (railwear scenarios) or a TOML scenario file"><Start value="{DEFAULT_SCENARIO}"/></String>
    <Float64 name="speed" valueReference="{VR_SPEED}" causality="parameter" variability="fixed" unit="m/s" min="0" start="0" description="vehicle speed v; 0: the scenario's"/>
    <Float64 name="load" valueReference="{VR_LOAD}" causality="parameter" variability="fixed" unit="N" min="0" start="0" description="static wheel load P; 0: the scenario's"/>
    <Boolean name="external_control" valueReference="{VR_EXTERNAL}" causality="parameter" variability="fixed" start="false" description="every device takes its current demand from the input i_des instead of its built-in law"/>
    <String name="integrator" valueReference="{VR_METHOD}" causality="parameter" variability="fixed" description="rk4, dopri5, implicit-euler or cvode; empty: the scenario's"><Start value=""/></String>
    <Float64 name="rtol" valueReference="{VR_RTOL}" causality="parameter" variability="fixed" min="0" start="0" description="relative tolerance of the integrator; 0: the scenario's"/>
"#
    ));
    for (vr, name, unit, what) in [
        (
            VR_B_MIN,
            "device_b_min",
            "N.s/m",
            "minimum damping b_min of the first device (0 without device)",
        ),
        (
            VR_B_MAX,
            "device_b_max",
            "N.s/m",
            "maximum damping b_max of the first device (0 without device)",
        ),
        (
            VR_I_MAX,
            "device_i_max",
            "A",
            "maximum current i_max of the first device (0 without device)",
        ),
    ] {
        x.push_str(&format!(
            "    <Float64 name=\"{name}\" valueReference=\"{vr}\" causality=\"calculatedParameter\" variability=\"fixed\" unit=\"{unit}\" description=\"{what}\"/>\n"
        ));
    }
    x.push_str(&format!(
        "    <Float64 name=\"i_des\" valueReference=\"{VR_DEMAND}\" causality=\"input\" variability=\"continuous\" unit=\"A\" start=\"0\" description=\"current demand of the devices with external control, held over a communication step (clamped to [0, i_max])\"/>\n"
    ));
    for (k, (name, unit, description)) in OUTPUTS.iter().enumerate() {
        let vr = VR_OUTPUTS + k as Vr;
        let unit = if *unit == "1" {
            String::new()
        } else {
            format!(" unit=\"{unit}\"")
        };
        x.push_str(&format!(
            "    <Float64 name=\"{name}\" valueReference=\"{vr}\" causality=\"output\" variability=\"continuous\"{unit} description=\"{description}\"/>\n"
        ));
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    for k in 0..OUTPUTS.len() {
        x.push_str(&format!(
            "    <Output valueReference=\"{}\"/>\n",
            VR_OUTPUTS + k as Vr
        ));
    }
    for vr in [VR_B_MIN, VR_B_MAX, VR_I_MAX]
        .into_iter()
        .chain((0..OUTPUTS.len()).map(|k| VR_OUTPUTS + k as Vr))
    {
        x.push_str(&format!("    <InitialUnknown valueReference=\"{vr}\"/>\n"));
    }
    x.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

/// What the outputs of [`OUTPUTS`] that only the lumped plant has are on
/// the flexible track (logged as a warning when such a run is built).
pub const FLEXIBLE_MAPPING: &str = "z_t is w_c - w_P (the rail deflection under the wheel from its static value at the start, up positive: the role z_t plays in delta), dz_t is dw_c, F_act the sum of the devices' forces F_act[j], i_act the mean of their currents i_act[j] (both 0 without devices); ddz_t, k_t and dk_t have no counterpart there and read NaN";

/// Where one FMU output's value comes from in the plant's outputs.
#[derive(Debug, Clone, PartialEq)]
enum Source {
    /// The plant's output of that index.
    Output(usize),
    /// The plant's output of that index plus a constant.
    Offset(usize, f64),
    /// The sum of these outputs (0 for none), in order.
    Sum(Vec<usize>),
    /// Their mean (0 for none).
    Mean(Vec<usize>),
    /// No counterpart on this plant: NaN.
    Missing,
}

impl Source {
    fn value(&self, outputs: &[f64]) -> f64 {
        let sum = |ix: &[usize]| ix.iter().fold(0.0, |acc, &i| acc + outputs[i]);
        match self {
            Self::Output(i) => outputs[*i],
            Self::Offset(i, c) => outputs[*i] + c,
            Self::Sum(ix) => sum(ix),
            Self::Mean(ix) if ix.is_empty() => 0.0,
            Self::Mean(ix) => sum(ix) / ix.len() as f64,
            Self::Missing => f64::NAN,
        }
    }
}

/// The sources of [`OUTPUTS`] on `plant`: each by its name on the lumped
/// plant; on the flexible track the shared names by name and the others as
/// [`FLEXIBLE_MAPPING`] says.
fn output_sources(plant: &ScenarioPlant) -> Result<Vec<Source>, engine::CapiError> {
    let find = |n: &str| engine::find(plant.output_names(), n, "output");
    let ScenarioPlant::Flexible(p) = plant else {
        return OUTPUTS
            .iter()
            .map(|(n, _, _)| find(n).map(Source::Output))
            .collect();
    };
    let each = |prefix: &str| {
        p.device_sleepers()
            .iter()
            .map(|j| find(&format!("{prefix}[{j}]")))
            .collect::<Result<Vec<_>, _>>()
    };
    OUTPUTS
        .iter()
        .map(|&(name, _, _)| {
            Ok(match name {
                "z_t" => Source::Offset(find("w_c")?, -p.reference_deflection()),
                "dz_t" => Source::Output(find("dw_c")?),
                "F_act" => Source::Sum(each("F_act")?),
                "i_act" => Source::Mean(each("i_act")?),
                "ddz_t" | "k_t" | "dk_t" => Source::Missing,
                other => Source::Output(find(other)?),
            })
        })
        .collect()
}

/// The parameters of an instance.
#[derive(Debug, Clone, PartialEq)]
struct Parameters {
    scenario: String,
    speed: f64,
    load: f64,
    external: bool,
    method: String,
    rtol: f64,
}

impl Default for Parameters {
    fn default() -> Self {
        Self {
            scenario: DEFAULT_SCENARIO.to_string(),
            speed: 0.0,
            load: 0.0,
            external: false,
            method: String::new(),
            rtol: 0.0,
        }
    }
}

/// Where an instance is in the FMI life cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Instantiated,
    Initialisation,
    Step,
    Terminated,
}

/// One FMU instance.
struct Instance {
    name: CString,
    environment: *mut c_void,
    log: LogMessage,
    parameters: Parameters,
    demand: f64,
    start_time: f64,
    mode: Mode,
    run: Option<Run>,
    /// The first device's b_min, b_max [N s/m] and i_max [A].
    device: Option<[f64; 3]>,
    /// Where each of [`OUTPUTS`] comes from in the plant's outputs.
    output_source: Vec<Source>,
    /// The strings handed out by `fmi3GetString`, valid until the next call.
    strings: Vec<CString>,
}

/// A saved FMU state.
struct SavedState {
    snapshot: Snapshot,
    demand: f64,
}

impl Instance {
    fn log_error(&self, message: &str) {
        self.log(FMI3_ERROR, message);
    }

    /// Logs `message` with `status` (`fmi3Error` or `fmi3Warning`).
    fn log(&self, status: Fmi3Status, message: &str) {
        let category = if status == FMI3_ERROR {
            c"logStatusError"
        } else {
            c"logStatusWarning"
        };
        if let Some(log) = self.log {
            let full = format!("{}: {message}", self.name.to_string_lossy());
            let text = CString::new(full.replace('\0', " ")).unwrap_or_default();
            // SAFETY: the callback and environment came from the importer,
            // which keeps them valid for the instance's life.
            unsafe {
                log(self.environment, status, category.as_ptr(), text.as_ptr());
            }
        }
    }

    fn build(&mut self) -> Result<(), String> {
        let p = &self.parameters;
        let mut scenario = engine::load_scenario(&p.scenario).map_err(|e| e.to_string())?;
        if p.speed != 0.0 {
            engine::set_speed(&mut scenario, p.speed).map_err(|e| e.to_string())?;
        }
        if p.load != 0.0 {
            engine::set_load(&mut scenario, p.load).map_err(|e| e.to_string())?;
        }
        if p.external {
            engine::set_external_control(&mut scenario);
        }
        let handle = PlantHandle::new(&scenario).map_err(|e| e.to_string())?;
        let settings = Settings {
            method: (!p.method.is_empty()).then(|| p.method.clone()),
            rtol: (p.rtol != 0.0).then_some(p.rtol),
            atol: None,
            step: None,
        };
        let mut run = Run::new(&handle, &settings).map_err(|e| e.to_string())?;
        run.set_current_demand(self.demand)
            .map_err(|e| e.to_string())?;
        if self.start_time > 0.0 {
            run.advance_to(self.start_time).map_err(|e| e.to_string())?;
        }
        self.output_source = output_sources(&handle.plant).map_err(|e| e.to_string())?;
        let first_device = match &scenario.model.track.flexible {
            Some(f) => f.devices.first().map(|g| &g.device),
            None => scenario
                .model
                .track
                .segments
                .iter()
                .find_map(|s| s.device.as_ref()),
        };
        self.device = first_device.map(|d| [d.damping_min, d.damping_max, d.current_max]);
        if let ScenarioPlant::Flexible(p) = &handle.plant {
            self.log(
                FMI3_WARNING,
                &format!(
                    "scenario `{}` runs the flexible track ({} devices at sleepers {:?}, i_des drives every one under external control): {FLEXIBLE_MAPPING}",
                    scenario.name,
                    p.device_sleepers().len(),
                    p.device_sleepers()
                ),
            );
        }
        self.run = Some(run);
        Ok(())
    }

    fn ensure_run(&mut self) -> Result<&mut Run, String> {
        if self.run.is_none() {
            self.build()?;
        }
        self.run
            .as_mut()
            .ok_or_else(|| "the run could not be built".to_string())
    }

    fn get_f64(&mut self, vr: Vr) -> Result<f64, String> {
        Ok(match vr {
            VR_TIME => self.run.as_ref().map_or(self.start_time, Run::time),
            VR_SPEED => self.parameters.speed,
            VR_LOAD => self.parameters.load,
            VR_RTOL => self.parameters.rtol,
            VR_DEMAND => self.demand,
            VR_B_MIN | VR_B_MAX | VR_I_MAX => {
                self.ensure_run()?;
                self.device.map_or(0.0, |[b_min, b_max, i_max]| match vr {
                    VR_B_MIN => b_min,
                    VR_B_MAX => b_max,
                    _ => i_max,
                })
            }
            _ if (VR_OUTPUTS..VR_OUTPUTS + OUTPUTS.len() as Vr).contains(&vr) => {
                let k = (vr - VR_OUTPUTS) as usize;
                self.ensure_run()?;
                match (&self.run, self.output_source.get(k)) {
                    (Some(r), Some(source)) => source.value(r.outputs()),
                    _ => f64::NAN,
                }
            }
            _ => return Err(format!("no Float64 variable with value reference {vr}")),
        })
    }

    fn parameters_settable(&self) -> Result<(), String> {
        if matches!(self.mode, Mode::Instantiated | Mode::Initialisation) {
            Ok(())
        } else {
            Err("parameters are fixed after initialisation".to_string())
        }
    }

    fn set_f64(&mut self, vr: Vr, value: f64) -> Result<(), String> {
        let nonnegative = |name: &str| {
            if value.is_finite() && value >= 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "{name} = {value} is out of range: expected 0 (the scenario's) or a finite number > 0"
                ))
            }
        };
        match vr {
            VR_SPEED | VR_LOAD | VR_RTOL => {
                self.parameters_settable()?;
                nonnegative(match vr {
                    VR_SPEED => "speed",
                    VR_LOAD => "load",
                    _ => "rtol",
                })?;
                match vr {
                    VR_SPEED => self.parameters.speed = value,
                    VR_LOAD => self.parameters.load = value,
                    _ => self.parameters.rtol = value,
                }
                self.run = None;
            }
            VR_DEMAND => {
                if !value.is_finite() {
                    return Err(format!("i_des = {value} is not a finite current [A]"));
                }
                self.demand = value;
            }
            _ => return Err(format!("no settable Float64 with value reference {vr}")),
        }
        Ok(())
    }

    /// `fmi3EnterInitializationMode`: keeps the start time \[s\] (the run
    /// starts at the static equilibrium at t = 0 and is advanced to it).
    fn enter_initialisation(&mut self, start_time: f64) -> Result<(), String> {
        if !(start_time.is_finite() && start_time >= 0.0) {
            return Err(format!(
                "start time {start_time} is out of range: expected a finite time >= 0 [s]"
            ));
        }
        self.start_time = start_time;
        self.run = None;
        self.mode = Mode::Initialisation;
        Ok(())
    }

    /// `fmi3ExitInitializationMode`: builds the run.
    fn exit_initialisation(&mut self) -> Result<(), String> {
        self.ensure_run()?;
        self.mode = Mode::Step;
        Ok(())
    }

    /// `fmi3Terminate`.
    fn terminate(&mut self) -> Result<(), String> {
        self.mode = Mode::Terminated;
        Ok(())
    }

    /// `fmi3Reset`: back to the state after instantiation.
    fn reset(&mut self) -> Result<(), String> {
        self.parameters = Parameters::default();
        self.demand = 0.0;
        self.start_time = 0.0;
        self.run = None;
        self.mode = Mode::Instantiated;
        Ok(())
    }

    /// `fmi3GetFloat64`: one value per value reference.
    fn get_float64(&mut self, vrs: &[Vr], values: &mut [f64]) -> Result<(), String> {
        for (v, &vr) in values.iter_mut().zip(vrs) {
            *v = self.get_f64(vr)?;
        }
        Ok(())
    }

    /// `fmi3SetFloat64`.
    fn set_float64(&mut self, vrs: &[Vr], values: &[f64]) -> Result<(), String> {
        for (&vr, &v) in vrs.iter().zip(values) {
            self.set_f64(vr, v)?;
        }
        Ok(())
    }

    /// `fmi3GetBoolean`: the only Boolean is `external_control`.
    fn get_boolean(&mut self, vrs: &[Vr], values: &mut [bool]) -> Result<(), String> {
        for (v, &vr) in values.iter_mut().zip(vrs) {
            boolean(vr)?;
            *v = self.parameters.external;
        }
        Ok(())
    }

    /// `fmi3SetBoolean`.
    fn set_boolean(&mut self, vrs: &[Vr], values: &[bool]) -> Result<(), String> {
        for (&vr, &v) in vrs.iter().zip(values) {
            boolean(vr)?;
            self.parameters_settable()?;
            self.parameters.external = v;
            self.run = None;
        }
        Ok(())
    }

    /// The String parameter with value reference `vr`.
    fn string(&mut self, vr: Vr) -> Result<&mut String, String> {
        match vr {
            VR_SCENARIO => Ok(&mut self.parameters.scenario),
            VR_METHOD => Ok(&mut self.parameters.method),
            _ => Err(format!("no String variable with value reference {vr}")),
        }
    }

    /// `fmi3GetString`: the pointers are the instance's copies, valid until
    /// the next `fmi3GetString` (or the instance is freed); none is written
    /// unless every value reference is a String.
    fn get_string(&mut self, vrs: &[Vr], values: &mut [*const c_char]) -> Result<(), String> {
        self.strings.clear();
        for &vr in vrs {
            let copy = CString::new(self.string(vr)?.as_str()).map_err(|e| e.to_string())?;
            self.strings.push(copy);
        }
        for (v, s) in values.iter_mut().zip(&self.strings) {
            *v = s.as_ptr();
        }
        Ok(())
    }

    /// `fmi3SetString`.
    ///
    /// # Safety
    /// Each of `values` is null or NUL-terminated.
    unsafe fn set_string(&mut self, vrs: &[Vr], values: &[*const c_char]) -> Result<(), String> {
        for (&vr, &p) in vrs.iter().zip(values) {
            if p.is_null() {
                return Err(format!("null string for value reference {vr}"));
            }
            // SAFETY: non-null and NUL-terminated by the caller's contract.
            let s = unsafe { CStr::from_ptr(p) }
                .to_str()
                .map_err(|_| format!("value reference {vr}: not UTF-8"))?
                .to_string();
            self.parameters_settable()?;
            *self.string(vr)? = s;
            self.run = None;
        }
        Ok(())
    }

    /// `fmi3GetFMUState`: saves time, state vector and inputs (a new state
    /// when `*state` is null, else overwrites it).
    ///
    /// # Safety
    /// `state` is null or writable, `*state` null or one of this instance's
    /// saved states.
    unsafe fn save_state(&mut self, state: *mut *mut c_void) -> Result<(), String> {
        if state.is_null() {
            return Err("null FMUState pointer".to_string());
        }
        let demand = self.demand;
        let snapshot = self.ensure_run()?.snapshot();
        let saved = SavedState { snapshot, demand };
        // SAFETY: `state` is writable and `*state` null or a saved state, by
        // the caller's contract.
        unsafe {
            let old = state.read().cast::<SavedState>();
            if old.is_null() {
                state.write(Box::into_raw(Box::new(saved)).cast::<c_void>());
            } else {
                *old = saved;
            }
        }
        Ok(())
    }

    /// `fmi3SetFMUState`: restores a saved state; the integrator restarts there.
    ///
    /// # Safety
    /// `state` is null or one of this instance's saved states.
    unsafe fn restore_state(&mut self, state: *mut c_void) -> Result<(), String> {
        // SAFETY: null or a live saved state by the caller's contract.
        let Some(saved) = (unsafe { state.cast::<SavedState>().as_ref() }) else {
            return Err("null FMUState".to_string());
        };
        self.demand = saved.demand;
        self.ensure_run()?
            .restore(&saved.snapshot)
            .map_err(|e| e.to_string())
    }
}

/// Whether `vr` is the only Boolean variable, `external_control`.
fn boolean(vr: Vr) -> Result<(), String> {
    if vr == VR_EXTERNAL {
        Ok(())
    } else {
        Err(format!("no Boolean variable with value reference {vr}"))
    }
}

/// Runs `f` on the instance, logging its error and catching any panic.
///
/// # Safety
/// `instance` is null or came from `fmi3InstantiateCoSimulation`.
unsafe fn with(
    instance: *mut c_void,
    f: impl FnOnce(&mut Instance) -> Result<(), String>,
) -> Fmi3Status {
    // SAFETY: a non-null instance is one of ours, not freed.
    let Some(inst) = (unsafe { instance.cast::<Instance>().as_mut() }) else {
        return FMI3_ERROR;
    };
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(Ok(())) => FMI3_OK,
        Ok(Err(message)) => {
            inst.log_error(&message);
            FMI3_ERROR
        }
        Err(_) => {
            inst.log_error("internal error (panic) in railwear");
            FMI3_ERROR
        }
    }
}

/// An array argument as a pointer `from_raw_parts` accepts: null is
/// allowed for an empty array only.
fn array<T>(p: *mut T, n: usize) -> Result<*mut T, String> {
    if n == 0 {
        Ok(std::ptr::NonNull::dangling().as_ptr())
    } else if p.is_null() {
        Err("null array".to_string())
    } else {
        Ok(p)
    }
}

/// # Safety
/// `p` is null or valid for `n` reads.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Result<&'a [T], String> {
    let p = array(p.cast_mut(), n)?;
    // SAFETY: non-null, aligned and `n` long (dangling for 0) by the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// # Safety
/// `p` is null or valid for `n` writes.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Result<&'a mut [T], String> {
    let p = array(p, n)?;
    // SAFETY: non-null, aligned and `n` long (dangling for 0) by the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// The value references of a `fmi3Get*` or `fmi3Set*` call, with one value
/// for each (every variable here is a scalar).
///
/// # Safety
/// `vrs` is null or valid for `n_vrs` reads.
unsafe fn references<'a>(
    vrs: *const Vr,
    n_vrs: usize,
    n_values: usize,
) -> Result<&'a [Vr], String> {
    if n_vrs != n_values {
        return Err(format!(
            "{n_values} values for {n_vrs} value references (every variable here is a scalar)"
        ));
    }
    // SAFETY: forwarded contract.
    unsafe { slice(vrs, n_vrs) }
}

/// `fmi3GetVersion`: `"3.0"`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// `fmi3SetDebugLogging`: errors are always logged; nothing else is.
#[unsafe(no_mangle)]
pub extern "C" fn fmi3SetDebugLogging(
    _instance: *mut c_void,
    _logging_on: bool,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> Fmi3Status {
    FMI3_OK
}

/// `fmi3InstantiateCoSimulation`. Null for a wrong instantiation token;
/// intermediate update and event mode are not provided.
///
/// # Safety
/// The strings are null or NUL-terminated; the callback is null or valid.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    instantiation_token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    event_mode_used: bool,
    _early_return_allowed: bool,
    _required_intermediate_variables: *const Vr,
    _n_required_intermediate_variables: usize,
    instance_environment: *mut c_void,
    log_message: LogMessage,
    _intermediate_update: *mut c_void,
) -> *mut c_void {
    let made = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: NUL-terminated by the importer when not null.
        let text = |p: *const c_char| (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) });
        let name = text(instance_name).map(CStr::to_owned).unwrap_or_default();
        let inst = Instance {
            name,
            environment: instance_environment,
            log: log_message,
            parameters: Parameters::default(),
            demand: 0.0,
            start_time: 0.0,
            mode: Mode::Instantiated,
            run: None,
            device: None,
            output_source: Vec::new(),
            strings: Vec::new(),
        };
        let token_ok =
            text(instantiation_token).and_then(|t| t.to_str().ok()) == Some(INSTANTIATION_TOKEN);
        if !token_ok {
            inst.log_error(&format!(
                "wrong instantiation token: this binary is {INSTANTIATION_TOKEN}"
            ));
            return std::ptr::null_mut();
        }
        if event_mode_used {
            inst.log_error("event mode is not supported (hasEventMode = false)");
            return std::ptr::null_mut();
        }
        Box::into_raw(Box::new(inst)).cast::<c_void>()
    }));
    made.unwrap_or(std::ptr::null_mut())
}

/// `fmi3FreeInstance`.
///
/// # Safety
/// `instance` is null or a live instance, not used afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(instance: *mut c_void) {
    if !instance.is_null() {
        let _ = catch_unwind(AssertUnwindSafe(|| {
            // SAFETY: made by Box::into_raw in instantiate, freed once.
            drop(unsafe { Box::from_raw(instance.cast::<Instance>()) });
        }));
    }
}

/// Exports FMI functions that act on one instance, each
/// `fn name(args) |i| body;`: the exported function takes `instance` first,
/// then `args`, and returns [`with`]`(instance, |i| body)` (null instance:
/// `fmi3Error`; an error or a caught panic: logged, `fmi3Error`). The
/// signatures are the standard's, which is why they are listed rather
/// than written out: every entry point keeps its `catch_unwind` in
/// [`with`]. Each entry's doc comment says what it needs of its pointers.
macro_rules! on_instance {
    ($(
        $(#[$doc:meta])*
        fn $name:ident($($arg:ident: $ty:ty),* $(,)?) |$i:pat_param| $body:expr;
    )*) => {$(
        $(#[$doc])*
        #[unsafe(no_mangle)]
        // The standard fixes the signatures.
        #[allow(clippy::too_many_arguments)]
        pub unsafe extern "C" fn $name(instance: *mut c_void, $($arg: $ty),*) -> Fmi3Status {
            let body = |$i: &mut Instance| $body;
            // SAFETY: forwarded contract.
            unsafe { with(instance, body) }
        }
    )*};
}

on_instance! {
    /// `fmi3EnterInitializationMode`: the start time is kept (the run starts
    /// at the static equilibrium at t = 0 and is advanced to it); the
    /// tolerance argument is not used (the `rtol` parameter is the
    /// integrator's).
    ///
    /// # Safety
    /// `instance` is null or a live instance.
    fn fmi3EnterInitializationMode(
        _tolerance_defined: bool,
        _tolerance: f64,
        start_time: f64,
        _stop_time_defined: bool,
        _stop_time: f64,
    ) |i| i.enter_initialisation(start_time);

    /// `fmi3ExitInitializationMode`: builds the run.
    ///
    /// # Safety
    /// `instance` is null or a live instance.
    fn fmi3ExitInitializationMode() |i| i.exit_initialisation();

    /// `fmi3EnterStepMode` (nothing to do: there is no event mode).
    ///
    /// # Safety
    /// `instance` is null or a live instance.
    fn fmi3EnterStepMode() |_| Ok(());

    /// `fmi3Terminate`.
    ///
    /// # Safety
    /// `instance` is null or a live instance.
    fn fmi3Terminate() |i| i.terminate();

    /// `fmi3Reset`: back to the state after instantiation (default parameters).
    ///
    /// # Safety
    /// `instance` is null or a live instance.
    fn fmi3Reset() |i| i.reset();
}

/// `fmi3DoStep`: holds the input over the step and advances the plant's
/// integrator from `current_communication_point` to
/// `current_communication_point + communication_step_size` \[s\].
///
/// # Safety
/// `instance` is null or a live instance; the out pointers null or writable.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fmi3DoStep(
    instance: *mut c_void,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior_to_current_point: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> Fmi3Status {
    for p in [event_handling_needed, terminate_simulation, early_return] {
        if !p.is_null() {
            // SAFETY: writable by the importer's contract.
            unsafe { p.write(false) };
        }
    }
    // SAFETY: forwarded contract.
    unsafe {
        with(instance, |i| {
            if i.mode != Mode::Step {
                return Err("fmi3DoStep outside step mode".to_string());
            }
            let demand = i.demand;
            let run = i.ensure_run()?;
            let t = run.time();
            let tol = 1e-9 * t.abs().max(communication_step_size.abs()).max(1e-12);
            if (current_communication_point - t).abs() > tol {
                return Err(format!(
                    "currentCommunicationPoint {current_communication_point} is not the FMU's time {t} [s]"
                ));
            }
            if !(communication_step_size.is_finite() && communication_step_size > 0.0) {
                return Err(format!(
                    "communicationStepSize {communication_step_size} is out of range: expected a finite step > 0 [s]"
                ));
            }
            run.set_current_demand(demand).map_err(|e| e.to_string())?;
            let result = run
                .advance_to(current_communication_point + communication_step_size)
                .map_err(|e| e.to_string());
            if !last_successful_time.is_null() {
                // SAFETY: writable by the importer's contract.
                last_successful_time.write(run.time());
            }
            result
        })
    }
}

/// `fmi3FreeFMUState`: frees `*state` and sets it to null.
///
/// # Safety
/// `state` is null or writable, `*state` null or a saved state not freed yet.
unsafe fn free_state(state: *mut *mut c_void) -> Result<(), String> {
    if state.is_null() {
        return Ok(());
    }
    // SAFETY: writable, and `*state` made by `save_state` and not freed, by
    // the caller's contract.
    unsafe {
        let p = state.read().cast::<SavedState>();
        if !p.is_null() {
            drop(Box::from_raw(p));
        }
        state.write(std::ptr::null_mut());
    }
    Ok(())
}

on_instance! {
    /// `fmi3GetFMUState`: saves time, state vector and inputs (a new state
    /// when `*state` is null, else overwrites it).
    ///
    /// # Safety
    /// `instance` is null or live; `state` null or writable, `*state` null or
    /// one of this instance's saved states.
    fn fmi3GetFMUState(state: *mut *mut c_void) |i| {
        // SAFETY: forwarded contract.
        unsafe { i.save_state(state) }
    };

    /// `fmi3SetFMUState`: restores a saved state; the integrator restarts there.
    ///
    /// # Safety
    /// `instance` is null or live; `state` one of its saved states.
    fn fmi3SetFMUState(state: *mut c_void) |i| {
        // SAFETY: forwarded contract.
        unsafe { i.restore_state(state) }
    };

    /// `fmi3FreeFMUState`: frees `*state` and sets it to null.
    ///
    /// # Safety
    /// `instance` is null or live; `state` null or writable, `*state` null or
    /// a saved state not freed yet.
    fn fmi3FreeFMUState(state: *mut *mut c_void) |_| {
        // SAFETY: forwarded contract.
        unsafe { free_state(state) }
    };
}

/// Exports `fmi3Get<Type>` and `fmi3Set<Type>` for each variable type the
/// model description declares, as `get, set: T => getter, setter;`: after
/// checking the arrays (one value per value reference, null only when
/// empty), the `Instance` method `getter` fills the values or `setter`
/// takes them.
macro_rules! accessors {
    ($($get:ident, $set:ident: $t:ty => $getter:ident, $setter:ident;)*) => {
        on_instance! {$(
            #[doc = concat!("`", stringify!($get), "` (a String's pointer stays valid until the next call on the instance).")]
            ///
            /// # Safety
            /// `instance` is null or live; the arrays null or of the lengths given.
            fn $get(
                value_references: *const Vr,
                n_value_references: usize,
                values: *mut $t,
                n_values: usize,
            ) |i| {
                // SAFETY: forwarded contract.
                let vrs = unsafe { references(value_references, n_value_references, n_values) }?;
                // SAFETY: forwarded contract.
                let out = unsafe { slice_mut(values, n_values) }?;
                i.$getter(vrs, out)
            };

            #[doc = concat!("`", stringify!($set), "`.")]
            ///
            /// # Safety
            /// `instance` is null or live; the arrays null or of the lengths
            /// given, each String NUL-terminated.
            fn $set(
                value_references: *const Vr,
                n_value_references: usize,
                values: *const $t,
                n_values: usize,
            ) |i| {
                // SAFETY: forwarded contract.
                let vrs = unsafe { references(value_references, n_value_references, n_values) }?;
                // SAFETY: forwarded contract.
                let vals = unsafe { slice(values, n_values) }?;
                let set: unsafe fn(&mut Instance, &[Vr], &[$t]) -> Result<(), String> =
                    Instance::$setter;
                // SAFETY: forwarded contract (the strings' part).
                unsafe { set(i, vrs, vals) }
            };
        )*}
    };
}

accessors! {
    fmi3GetFloat64, fmi3SetFloat64: f64 => get_float64, set_float64;
    fmi3GetBoolean, fmi3SetBoolean: bool => get_boolean, set_boolean;
    fmi3GetString, fmi3SetString: *const c_char => get_string, set_string;
}

/// Exports FMI functions for capabilities `railwear.fmu` does not declare,
/// as `name(args);` with the arguments after `instance`: each logs that it
/// is not supported and returns `fmi3Error`.
macro_rules! unsupported {
    ($($name:ident($($arg:ident: $ty:ty),*);)*) => {
        on_instance! {$(
            #[doc = concat!("`", stringify!($name), "`: not supported by railwear.fmu (returns `fmi3Error`).")]
            ///
            /// # Safety
            /// `instance` is null or a live instance.
            fn $name($($arg: $ty),*) |_| {
                $(let _ = $arg;)*
                Err(concat!(stringify!($name), " is not supported by railwear.fmu").to_string())
            };
        )*}
    };
}

/// As [`unsupported!`], the `fmi3Get<Type>` and `fmi3Set<Type>` of the
/// variable types `railwear.fmu` does not declare, as `get set T`.
macro_rules! unsupported_types {
    ($($get:ident $set:ident $t:ty),* $(,)?) => {
        unsupported! {$(
            $get(vr: *const Vr, n: usize, v: *mut $t, nv: usize);
            $set(vr: *const Vr, n: usize, v: *const $t, nv: usize);
        )*}
    };
}

unsupported_types! {
    fmi3GetFloat32 fmi3SetFloat32 f32, fmi3GetInt8 fmi3SetInt8 i8, fmi3GetUInt8 fmi3SetUInt8 u8,
    fmi3GetInt16 fmi3SetInt16 i16, fmi3GetUInt16 fmi3SetUInt16 u16,
    fmi3GetInt32 fmi3SetInt32 i32, fmi3GetUInt32 fmi3SetUInt32 u32,
    fmi3GetInt64 fmi3SetInt64 i64, fmi3GetUInt64 fmi3SetUInt64 u64,
}

unsupported! {
    fmi3EnterEventMode();
    fmi3GetBinary(vr: *const Vr, n: usize, sizes: *mut usize, v: *mut *const u8, nv: usize);
    fmi3GetClock(vr: *const Vr, n: usize, v: *mut bool);
    fmi3SetBinary(vr: *const Vr, n: usize, sizes: *const usize, v: *const *const u8, nv: usize);
    fmi3SetClock(vr: *const Vr, n: usize, v: *const bool);
    fmi3GetNumberOfVariableDependencies(vr: Vr, n: *mut usize);
    fmi3GetVariableDependencies(dependent: Vr, e1: *mut usize, ind: *mut Vr, e2: *mut usize, kinds: *mut i32, n: usize);
    fmi3SerializedFMUStateSize(state: *mut c_void, size: *mut usize);
    fmi3SerializeFMUState(state: *mut c_void, bytes: *mut u8, size: usize);
    fmi3DeserializeFMUState(bytes: *const u8, size: usize, state: *mut *mut c_void);
    fmi3GetDirectionalDerivative(u: *const Vr, nu: usize, k: *const Vr, nk: usize, seed: *const f64, ns: usize, s: *mut f64, nsens: usize);
    fmi3GetAdjointDerivative(u: *const Vr, nu: usize, k: *const Vr, nk: usize, seed: *const f64, ns: usize, s: *mut f64, nsens: usize);
    fmi3EnterConfigurationMode();
    fmi3ExitConfigurationMode();
    fmi3GetIntervalDecimal(vr: *const Vr, n: usize, intervals: *mut f64, q: *mut i32);
    fmi3GetIntervalFraction(vr: *const Vr, n: usize, c: *mut u64, r: *mut u64, q: *mut i32);
    fmi3GetShiftDecimal(vr: *const Vr, n: usize, shifts: *mut f64);
    fmi3GetShiftFraction(vr: *const Vr, n: usize, c: *mut u64, r: *mut u64);
    fmi3SetIntervalDecimal(vr: *const Vr, n: usize, intervals: *const f64);
    fmi3SetIntervalFraction(vr: *const Vr, n: usize, c: *const u64, r: *const u64);
    fmi3SetShiftDecimal(vr: *const Vr, n: usize, shifts: *const f64);
    fmi3SetShiftFraction(vr: *const Vr, n: usize, c: *const u64, r: *const u64);
    fmi3EvaluateDiscreteStates();
    fmi3UpdateDiscreteStates(a: *mut bool, b: *mut bool, c: *mut bool, d: *mut bool, e: *mut bool, t: *mut f64);
    fmi3EnterContinuousTimeMode();
    fmi3CompletedIntegratorStep(no_set: bool, enter_event: *mut bool, terminate: *mut bool);
    fmi3SetTime(time: f64);
    fmi3SetContinuousStates(x: *const f64, n: usize);
    fmi3GetContinuousStateDerivatives(dx: *mut f64, n: usize);
    fmi3GetEventIndicators(z: *mut f64, n: usize);
    fmi3GetContinuousStates(x: *mut f64, n: usize);
    fmi3GetNominalsOfContinuousStates(x: *mut f64, n: usize);
    fmi3GetNumberOfEventIndicators(n: *mut usize);
    fmi3GetNumberOfContinuousStates(n: *mut usize);
    fmi3GetOutputDerivatives(vr: *const Vr, n: usize, orders: *const i32, v: *mut f64, nv: usize);
    fmi3ActivateModelPartition(clock: Vr, time: f64);
}

/// Exports the `fmi3Instantiate*` functions of the interface types
/// `railwear.fmu` does not provide (co-simulation only), as
/// `name(argument types);`: each returns null.
macro_rules! cannot_instantiate {
    ($($name:ident($($ty:ty),*);)*) => {$(
        #[doc = concat!("`", stringify!($name), "`: not supported (co-simulation only); null.")]
        #[unsafe(no_mangle)]
        // The standard fixes the signatures.
        #[allow(clippy::too_many_arguments)]
        pub extern "C" fn $name($(_: $ty),*) -> *mut c_void {
            std::ptr::null_mut()
        }
    )*};
}

// The arguments: instance name, instantiation token, resource path,
// visible, logging on, instance environment, log callback; then the
// scheduled execution's clock update and lock and unlock callbacks.
cannot_instantiate! {
    fmi3InstantiateModelExchange(*const c_char, *const c_char, *const c_char, bool, bool, *mut c_void, LogMessage);
    fmi3InstantiateScheduledExecution(*const c_char, *const c_char, *const c_char, bool, bool, *mut c_void, LogMessage, *mut c_void, *mut c_void, *mut c_void);
}
/// Writes `railwear.fmu` content for the caller (used by `make fmu`): the
/// model description with the default scenario's output step and duration.
///
/// # Errors
/// The default scenario cannot be loaded (a bug).
pub fn default_model_description() -> Result<String, engine::CapiError> {
    let scenario = engine::load_scenario(DEFAULT_SCENARIO)?;
    let handle = PlantHandle::new(&scenario)?;
    let (dt, n) = handle.output_grid();
    Ok(model_description(dt, (n - 1) as f64 * dt))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::OUTPUTS;
    use railwear_model::NamedSignals;

    /// The FMU's units are the plant's own (`Plant::output_units`), in
    /// FMI's notation: `1` for a dimensionless `-`, `m/s2` for `m/s^2`,
    /// and `N` for the wear number's `J/m` (the same base units; the
    /// model description declares no `J/m`). Checked on a plant with a
    /// device and on one without, since `i_act` is a state in one and a
    /// derived output in the other.
    #[test]
    fn output_units_are_the_plants() {
        use railwear_model::{ControllerSpec, DeviceSpec, Plant, presets};
        let passive = presets::paper();
        let mut semi_active = presets::paper();
        semi_active
            .install_device(0, DeviceSpec::estimate(ControllerSpec::External))
            .unwrap();
        for spec in [passive, semi_active] {
            let plant = Plant::new(&spec).unwrap();
            for (name, unit, _) in OUTPUTS {
                let k = plant.output_index(name).unwrap();
                let fmi = match plant.output_units()[k] {
                    "-" => "1",
                    "m/s^2" => "m/s2",
                    "J/m" => "N",
                    other => other,
                };
                assert_eq!(unit, fmi, "{name}");
            }
        }
    }
}
