//! The safe Rust side of the C ABI and the FMU: a run of a plant that is
//! advanced to caller-chosen times, with inputs changed in between.
//!
//! The plant is the one `railwear simulate` runs for the scenario
//! ([`ScenarioPlant`]): the lumped plant of MODEL.md, or the flexible
//! track's plant (TRACK.md, full FE or modal) when the model has a
//! `[model.track.flexible]` table.
//!
//! Everything here goes through the public API of `railwear-sim`,
//! `railwear-model`, `railwear-methods` and `railwear-ode`; the C functions
//! in the crate root only convert pointers and errors.

use std::str::FromStr;
use std::sync::Arc;

use railwear_methods::Method;
use railwear_model::{ControllerSpec, NamedSignals, Plant};
use railwear_ode::{Integrator, Statistics};
use railwear_paper::catalogue;
use railwear_sim::{RunSpec, Scenario, ScenarioPlant, tabulate_for_run};

/// Why a call failed; every variant becomes one [`crate::RailwearStatus`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CapiError {
    /// A value is out of its range.
    #[error("{name} = {value} is out of range: expected {valid}")]
    OutOfRange {
        /// The argument's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The valid range, in words.
        valid: &'static str,
    },
    /// A name that is not known (an integrator, a state, an output, a scenario).
    #[error("unknown {kind} `{name}`; known: {known}")]
    UnknownName {
        /// What kind of name.
        kind: &'static str,
        /// The name given.
        name: String,
        /// The names that exist.
        known: String,
    },
    /// An index past the end of a list.
    #[error("{kind} index {index} is out of range: there are {count}")]
    IndexOutOfRange {
        /// What is indexed.
        kind: &'static str,
        /// The index given.
        index: usize,
        /// How many there are.
        count: usize,
    },
    /// The scenario could not be loaded or is invalid.
    #[error(transparent)]
    Scenario(#[from] railwear_sim::SimError),
    /// The model rejected a parameter.
    #[error(transparent)]
    Model(#[from] railwear_model::ModelError),
    /// The integrator failed.
    #[error(transparent)]
    Integrator(#[from] railwear_ode::OdeError),
    /// A call for the flexible track's devices at sleepers on a plant
    /// without them (the lumped track, whose devices sit on segments and
    /// share one current demand).
    #[error(
        "{argument}: scenario `{scenario}` runs the lumped plant, whose devices sit on track segments and share one current demand (set it for all of them); devices at sleepers exist on a flexible track ([model.track.flexible])"
    )]
    NotFlexible {
        /// The argument (or call) that needs a flexible track.
        argument: String,
        /// The scenario's name.
        scenario: String,
    },
    /// The integrator's options are invalid for the plant, or it is not in this build.
    #[error("integrator `{method}`: {message}")]
    IntegratorSettings {
        /// The method.
        method: String,
        /// What is wrong.
        message: String,
    },
}

/// Loads a scenario the way `railwear simulate --scenario` does: a
/// built-in name (`railwear scenarios` lists them), else a TOML file.
///
/// # Errors
/// [`CapiError::Scenario`] naming the file's problem or listing the built-in names.
pub fn load_scenario(name_or_path: &str) -> Result<Scenario, CapiError> {
    let looks_like_path = name_or_path.ends_with(".toml") || name_or_path.contains(['/', '\\']);
    if looks_like_path && catalogue::builtin(name_or_path).is_none() {
        return Ok(Scenario::from_file(std::path::Path::new(name_or_path))?);
    }
    Ok(catalogue::load(name_or_path)?)
}

/// Sets the vehicle speed v [m/s] of a scenario (MODEL.md: `v`, > 0).
///
/// # Errors
/// [`CapiError::OutOfRange`] for a speed that is not finite and > 0.
pub fn set_speed(scenario: &mut Scenario, speed: f64) -> Result<(), CapiError> {
    positive("speed", speed)?;
    scenario.model.speed = speed;
    Ok(())
}

/// Sets the static wheel load P \[N\] of a scenario (MODEL.md: `P`, > 0).
///
/// # Errors
/// [`CapiError::OutOfRange`] for a load that is not finite and > 0.
pub fn set_load(scenario: &mut Scenario, load: f64) -> Result<(), CapiError> {
    positive("load", load)?;
    scenario.model.wheelset.load = load;
    Ok(())
}

/// Makes every semi-active device of the scenario take its current demand
/// i_des \[A\] from the plant's input ([`Run::set_current_demand`],
/// [`Run::set_device_current_demand`]) instead of its built-in law.
/// Returns how many devices the scenario's plant has (0: the input has no
/// effect): on a flexible track the devices at sleepers of its device
/// groups (`[[model.track.flexible.devices]]`, the lumped segments left
/// as they are, since that plant does not use them), else the devices on
/// the lumped track's segments.
pub fn set_external_control(scenario: &mut Scenario) -> usize {
    if let Some(flexible) = scenario.model.track.flexible.as_mut() {
        let mut devices = 0;
        for group in &mut flexible.devices {
            group.device.controller = ControllerSpec::External;
            devices += group.sleepers.len();
        }
        return devices;
    }
    let mut devices = 0;
    for segment in &mut scenario.model.track.segments {
        if let Some(device) = segment.device.as_mut() {
            device.controller = ControllerSpec::External;
            devices += 1;
        }
    }
    devices
}

fn positive(name: &'static str, value: f64) -> Result<(), CapiError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(CapiError::OutOfRange {
            name,
            value,
            valid: "a finite number > 0",
        })
    }
}

/// A plant built from a scenario, with the scenario's run settings.
#[derive(Debug, Clone)]
pub struct PlantHandle {
    /// The scenario's name.
    pub name: String,
    /// The plant: the lumped one not tabulated (a [`Run`] tabulates it for
    /// its run, as `railwear_sim::run_plant` does), the flexible one placed
    /// and tabulated for the scenario's run (as `railwear simulate` builds it).
    pub plant: ScenarioPlant,
    /// The scenario's run settings (duration, output spacing, integrator).
    pub run: RunSpec,
}

impl PlantHandle {
    /// Builds the plant of `scenario` as `railwear simulate` does (the
    /// flexible track's plant when the model has `[model.track.flexible]`,
    /// placed for the scenario's run), checking its run settings.
    ///
    /// # Errors
    /// [`CapiError::Model`] or [`CapiError::Scenario`] naming the parameter
    /// (keys under `track.flexible` for the flexible track, whose run
    /// settings are checked first: its placement depends on the duration);
    /// [`CapiError::Scenario`] for a flexible track too short for the run.
    pub fn new(scenario: &Scenario) -> Result<Self, CapiError> {
        let plant = if scenario.model.track.flexible.is_some() {
            scenario.validate_run()?;
            ScenarioPlant::new(scenario).map_err(|e| match e {
                railwear_sim::SimError::Model(m) => CapiError::Model(m),
                other => CapiError::Scenario(other),
            })?
        } else {
            let plant = Plant::new(&scenario.model)?;
            scenario.validate_run()?;
            ScenarioPlant::Lumped(Box::new(plant))
        };
        Ok(Self {
            name: scenario.name.clone(),
            plant,
            run: scenario.run.clone(),
        })
    }

    /// The output grid of the scenario's run: the spacing in time
    /// `output_spacing / v` \[s\] and the number of samples, the same
    /// grid as `railwear simulate` (sample `k` at `k * dt`).
    #[must_use]
    pub fn output_grid(&self) -> (f64, usize) {
        grid(&self.plant, &self.run)
    }

    /// The sleepers `j` (at `x_j = j d` along the rail) that carry a device
    /// on the flexible track, in device order: device `k` of
    /// [`Run::set_device_current_demand`] sits at sleeper `device_sleepers()[k]`.
    /// Empty on the lumped track (its devices sit on segments).
    #[must_use]
    pub fn device_sleepers(&self) -> Vec<usize> {
        self.plant.device_sleepers()
    }

    /// The sleeper `j` of device `device` (0-based, in device order).
    ///
    /// # Errors
    /// [`CapiError::NotFlexible`] on the lumped track;
    /// [`CapiError::IndexOutOfRange`] (kind `device`) past the last device.
    pub fn device_sleeper(&self, device: usize) -> Result<usize, CapiError> {
        device_sleeper(&self.plant, &self.name, device)
    }
}

/// The sleeper of device `device` of `plant` (of scenario `scenario`).
///
/// # Errors
/// As [`PlantHandle::device_sleeper`].
fn device_sleeper(
    plant: &ScenarioPlant,
    scenario: &str,
    device: usize,
) -> Result<usize, CapiError> {
    if !matches!(plant, ScenarioPlant::Flexible(_)) {
        return Err(CapiError::NotFlexible {
            argument: format!("device {device}"),
            scenario: scenario.to_string(),
        });
    }
    let sleepers = plant.device_sleepers();
    sleepers
        .get(device)
        .copied()
        .ok_or(CapiError::IndexOutOfRange {
            kind: "device",
            index: device,
            count: sleepers.len(),
        })
}

/// `railwear_sim::run_plant`'s and `run_flexible`'s output grid (samples
/// at `k * dt`).
fn grid(plant: &ScenarioPlant, run: &RunSpec) -> (f64, usize) {
    let speed = plant.speed();
    let n = (run.duration * speed / run.output_spacing + 1e-9).floor() as usize + 1;
    (run.output_spacing / speed, n)
}

/// Integrator settings that override the scenario's; `None` keeps it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Settings {
    /// Method name (`rk4`, `dopri5`, `implicit-euler`, `cvode`).
    pub method: Option<String>,
    /// Relative tolerance [-].
    pub rtol: Option<f64>,
    /// Scalar absolute tolerance (in each state's unit).
    pub atol: Option<f64>,
    /// Fixed step \[s\].
    pub step: Option<f64>,
}

/// What [`Run::snapshot`] saves and [`Run::restore`] puts back.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    t: f64,
    y: Vec<f64>,
    /// The lumped plant's one demand, or each flexible device's \[A\].
    demands: Vec<f64>,
    gain: Option<f64>,
    statistics: Statistics,
}

/// A run: the plant, an integrator, and the state at the time the caller
/// last advanced to.
///
/// It starts as `railwear simulate` does: on the lumped track the plant's
/// irregularity tabulated for the run (`railwear_sim::tabulate_for_run`),
/// the stop times (segment boundaries) of the whole run, the static
/// equilibrium at `t = 0` of the plant; on the flexible track
/// (`railwear_sim::run_flexible`) the plant placed and tabulated for the
/// run, the node crossings before the run's last output time as stop
/// times, its static equilibrium with the wheel at its start. Past the
/// scenario's duration a run steps over segment boundaries and node
/// crossings without stopping at them (and the flexible track's wheel
/// runs off its rail, an integrator error, a few bays later). A
/// method with dense output (Dormand-Prince, CVODE) steps towards the
/// run's last output time and interpolates at the times asked for, a
/// method without lands on them, exactly as `railwear_sim::run_plant` does:
/// advanced through the output grid with unchanged inputs, the run gives
/// the command line's samples bit for bit (on the lumped track for runs of
/// up to 20 000 output samples, which `run_plant` tabulates in one chunk).
///
/// Changing an input ([`set_current_demand`](Self::set_current_demand),
/// [`set_gain`](Self::set_gain)) to a new value is a discontinuity: the
/// integrator restarts from the current state and time (re-initialised
/// there from the interpolated state when it had stepped past it).
pub struct Run {
    /// The scenario's name (for messages).
    name: String,
    plant: ScenarioPlant,
    integrator: Box<dyn Integrator<ScenarioPlant>>,
    horizon: f64,
    t: f64,
    y: Vec<f64>,
    gain: Option<f64>,
    /// Work of integrators replaced by a re-initialisation.
    earlier: Statistics,
    output_dt: f64,
    output_count: usize,
    outputs: Vec<f64>,
}

impl std::fmt::Debug for Run {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Run")
            .field("method", &self.integrator.name())
            .field("t", &self.t)
            .finish_non_exhaustive()
    }
}

impl Run {
    /// Starts a run of `handle` with `settings` over the scenario's.
    ///
    /// # Errors
    /// [`CapiError::UnknownName`] for an unknown method,
    /// [`CapiError::OutOfRange`] for a tolerance or step that is not finite
    /// and > 0, [`CapiError::IntegratorSettings`] for a method that is not
    /// available, needs a fixed step, or cannot take one, CVODE's dense
    /// linear solver on a flexible plant too large for it, or a failure at
    /// the initial state.
    pub fn new(handle: &PlantHandle, settings: &Settings) -> Result<Self, CapiError> {
        let mut run = handle.run.clone();
        if let Some(name) = &settings.method {
            run.integrator.method = Method::from_str(name).map_err(|_| CapiError::UnknownName {
                kind: "integrator",
                name: name.clone(),
                known: Method::ALL.map(Method::name).join(", "),
            })?;
        }
        if let Some(r) = settings.rtol {
            positive("rtol", r)?;
            run.integrator.rtol = r;
        }
        if let Some(a) = settings.atol {
            positive("atol", a)?;
            run.integrator.atol = Some(a);
        }
        if let Some(h) = settings.step {
            positive("step", h)?;
            run.integrator.step = Some(h);
        }
        let method = run.integrator.method;
        let bad = |message: &str| CapiError::IntegratorSettings {
            method: method.name().to_string(),
            message: message.to_string(),
        };
        if !method.is_available() {
            return Err(bad(
                "not available in this build (built without the `cvode` feature)",
            ));
        }
        if method.needs_fixed_step() && run.integrator.step.is_none() {
            return Err(bad("takes fixed steps: give the step [s]"));
        }
        if method == Method::Cvode && run.integrator.step.is_some() {
            return Err(bad("always adapts its step: a fixed step does not apply"));
        }
        let plant = &handle.plant;
        plant
            .check_integrator(&run)
            .map_err(|e| bad(&e.to_string()))?;
        let options = run.integrator.options(&plant.state_scales());
        options
            .validate(plant.dim())
            .map_err(|e| bad(&e.to_string()))?;
        let (output_dt, output_count) = grid(plant, &run);
        let horizon = (output_count - 1) as f64 * output_dt;
        // CVODE with the scenario's BDF settings, as the command line
        // builds it (the others ignore them).
        let mut integrator = method.build_bdf::<ScenarioPlant>(options, run.integrator.bdf());
        let (stepped, y0, stops) = match plant {
            ScenarioPlant::Lumped(p) => {
                // The equilibrium of the untabulated plant, the right-hand
                // side of the tabulated one: as `run_plant` starts.
                let y0 = p.equilibrium(0.0)?;
                let tabulated = tabulate_for_run((**p).clone(), &run)?;
                let stops = p.stop_times(0.0, horizon);
                (ScenarioPlant::Lumped(Box::new(tabulated)), y0, stops)
            }
            ScenarioPlant::Flexible(p) => {
                // Placed and tabulated by `PlantHandle::new`; a node
                // crossing at the last output time is no stop, as in
                // `run_flexible` (CVODE refuses to be asked for the time
                // it has just stopped at).
                let y0 = p.equilibrium()?;
                let stops: Vec<f64> = p
                    .stop_times(0.0, horizon)
                    .into_iter()
                    .filter(|&t| t < horizon * (1.0 - 1e-12))
                    .collect();
                (plant.clone(), y0, stops)
            }
            _ => return Err(unknown_plant(&handle.name)),
        };
        integrator.set_stop_times(&stops)?;
        integrator.init(&stepped, 0.0, &y0)?;
        let outputs = vec![0.0; stepped.output_names().len()];
        let mut this = Self {
            name: handle.name.clone(),
            plant: stepped,
            integrator,
            horizon,
            t: 0.0,
            y: y0,
            gain: None,
            earlier: Statistics::default(),
            output_dt,
            output_count,
            outputs,
        };
        this.refresh_outputs()?;
        Ok(this)
    }

    /// The plant (tabulated for the run): its names through
    /// [`railwear_model::NamedSignals`].
    #[must_use]
    pub fn plant(&self) -> &ScenarioPlant {
        &self.plant
    }

    /// The integrator's short name.
    #[must_use]
    pub fn method(&self) -> &'static str {
        self.integrator.name()
    }

    /// The time \[s\] the run was last advanced to.
    #[must_use]
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The state at [`time`](Self::time), in the order of the plant's
    /// `state_names`.
    #[must_use]
    pub fn state(&self) -> &[f64] {
        &self.y
    }

    /// Every output at [`time`](Self::time), in the order of the plant's
    /// `output_names` (on the flexible track the track's nodal or modal
    /// states first, then those of `ScenarioPlant::recorded_output_names`).
    #[must_use]
    pub fn outputs(&self) -> &[f64] {
        &self.outputs
    }

    /// The scenario's output grid: spacing \[s\] and number of samples.
    #[must_use]
    pub fn output_grid(&self) -> (f64, usize) {
        (self.output_dt, self.output_count)
    }

    /// The last output time of the scenario's run \[s\], the time a method
    /// with dense output steps towards (further when asked to go further).
    #[must_use]
    pub fn horizon(&self) -> f64 {
        self.horizon
    }

    /// The integrator's work since the start.
    #[must_use]
    pub fn statistics(&self) -> Statistics {
        add(self.earlier, self.integrator.statistics())
    }

    /// Advances to `t_end` \[s\] (>= [`time`](Self::time)).
    ///
    /// # Errors
    /// [`CapiError::OutOfRange`] for a time before the current one or not
    /// finite; an integrator failure (the run then stays where it failed).
    pub fn advance_to(&mut self, t_end: f64) -> Result<(), CapiError> {
        if !(t_end.is_finite() && t_end >= self.t) {
            return Err(CapiError::OutOfRange {
                name: "t_end",
                value: t_end,
                valid: "a finite time [s] not before the run's current time",
            });
        }
        if self.integrator.has_dense_output() {
            let limit = self.horizon.max(t_end);
            while self.integrator.time() < t_end {
                self.integrator.step(&self.plant, limit)?;
            }
            if self.integrator.time() == t_end {
                self.y.copy_from_slice(self.integrator.state());
            } else {
                self.integrator.interpolate(t_end, &mut self.y)?;
            }
        } else {
            self.integrator.advance_to(&self.plant, t_end)?;
            self.y.copy_from_slice(self.integrator.state());
        }
        self.t = t_end;
        self.refresh_outputs()
    }

    /// Sets the held current demand i_des \[A\] of every device with an
    /// external controller (see [`set_external_control`]): the lumped
    /// plant's one shared demand, or each device's at the sleepers of the
    /// flexible track; the device clamps it to [0, i_max]. A change is a
    /// discontinuity.
    ///
    /// # Errors
    /// [`CapiError::OutOfRange`] for a demand that is not finite; a
    /// right-hand side that fails at the restart.
    pub fn set_current_demand(&mut self, current: f64) -> Result<(), CapiError> {
        finite_demand(current)?;
        match &mut self.plant {
            ScenarioPlant::Lumped(p) => {
                if current.to_bits() == p.current_demand().to_bits() {
                    return Ok(());
                }
                p.set_current_demand(current);
            }
            ScenarioPlant::Flexible(p) => {
                if p.current_demands()
                    .iter()
                    .all(|d| d.to_bits() == current.to_bits())
                {
                    return Ok(());
                }
                for j in p.device_sleepers() {
                    p.set_current_demand(j, current)?;
                }
            }
            _ => return Err(unknown_plant(&self.name)),
        }
        self.discontinuity()
    }

    /// Sets the held current demand i_des \[A\] of device `device` alone
    /// (0-based, in the order of [`PlantHandle::device_sleepers`]) on the
    /// flexible track; it acts when that device's controller is external.
    /// A change is a discontinuity.
    ///
    /// # Errors
    /// [`CapiError::OutOfRange`] for a demand that is not finite;
    /// [`CapiError::NotFlexible`] on the lumped track;
    /// [`CapiError::IndexOutOfRange`] (kind `device`) past the last device;
    /// a right-hand side that fails at the restart.
    pub fn set_device_current_demand(
        &mut self,
        device: usize,
        current: f64,
    ) -> Result<(), CapiError> {
        finite_demand(current)?;
        let sleeper = self.device_sleeper(device)?;
        let ScenarioPlant::Flexible(p) = &mut self.plant else {
            return Err(unknown_plant(&self.name));
        };
        if p.current_demands()[device].to_bits() == current.to_bits() {
            return Ok(());
        }
        p.set_current_demand(sleeper, current)?;
        self.discontinuity()
    }

    /// The held current demand i_des \[A\] of device `device` on the
    /// flexible track (as set, before the device's clamp).
    ///
    /// # Errors
    /// As [`set_device_current_demand`](Self::set_device_current_demand).
    pub fn device_current_demand(&self, device: usize) -> Result<f64, CapiError> {
        self.device_sleeper(device)?;
        match &self.plant {
            ScenarioPlant::Flexible(p) => Ok(p.current_demands()[device]),
            _ => Err(unknown_plant(&self.name)),
        }
    }

    /// The sleeper of device `device` (see [`PlantHandle::device_sleeper`]).
    fn device_sleeper(&self, device: usize) -> Result<usize, CapiError> {
        device_sleeper(&self.plant, &self.name, device)
    }

    /// The held current demand i_des \[A\] of the lumped plant; on the
    /// flexible track that of its first device (0 without devices: read
    /// each with [`device_current_demand`](Self::device_current_demand)).
    #[must_use]
    pub fn current_demand(&self) -> f64 {
        match &self.plant {
            ScenarioPlant::Lumped(p) => p.current_demand(),
            ScenarioPlant::Flexible(p) => p.current_demands().first().copied().unwrap_or(0.0),
            _ => 0.0,
        }
    }

    /// Every held demand \[A\]: the lumped plant's one, or each device's.
    fn demands(&self) -> Vec<f64> {
        match &self.plant {
            ScenarioPlant::Lumped(p) => vec![p.current_demand()],
            ScenarioPlant::Flexible(p) => p.current_demands().to_vec(),
            _ => Vec::new(),
        }
    }

    /// Puts `demands` (from [`demands`](Self::demands)) back, without a restart.
    fn put_demands(&mut self, demands: &[f64]) -> Result<(), CapiError> {
        match &mut self.plant {
            ScenarioPlant::Lumped(p) => {
                if let Some(&d) = demands.first() {
                    p.set_current_demand(d);
                }
            }
            ScenarioPlant::Flexible(p) => {
                for (j, &d) in p.device_sleepers().into_iter().zip(demands) {
                    p.set_current_demand(j, d)?;
                }
            }
            _ => return Err(unknown_plant(&self.name)),
        }
        Ok(())
    }

    /// Puts acceleration feedback `F_des = k_opt ddz_t` (MODEL.md eq. 13)
    /// with gain `gain` = k_opt \[kg\] on every device (on the flexible
    /// track each device on its own sleeper's acceleration `ddz_s[j]`),
    /// evaluated inside the right-hand side; `None` goes back to the scenario's laws. A change
    /// is a discontinuity.
    ///
    /// # Errors
    /// [`CapiError::OutOfRange`] for a gain that is not finite.
    pub fn set_gain(&mut self, gain: Option<f64>) -> Result<(), CapiError> {
        if let Some(g) = gain
            && !g.is_finite()
        {
            return Err(CapiError::OutOfRange {
                name: "gain",
                value: g,
                valid: "a finite gain k_opt [kg], either sign",
            });
        }
        if gain.map(f64::to_bits) == self.gain.map(f64::to_bits) {
            return Ok(());
        }
        self.gain = gain;
        let law = gain.map(|g| {
            Arc::new(ControllerSpec::AccelerationFeedback { gain: g })
                as Arc<dyn railwear_model::ControlLaw>
        });
        match &mut self.plant {
            ScenarioPlant::Lumped(p) => p.set_control_law(law),
            // Each device with its own sleeper's acceleration as sensor.
            ScenarioPlant::Flexible(p) => p.set_control_law(law),
            _ => return Err(unknown_plant(&self.name)),
        }
        self.discontinuity()
    }

    /// The acceleration-feedback gain k_opt \[kg\] set by [`set_gain`](Self::set_gain).
    #[must_use]
    pub fn gain(&self) -> Option<f64> {
        self.gain
    }

    /// The run's state: time, state vector, inputs and statistics.
    #[must_use]
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            t: self.t,
            y: self.y.clone(),
            demands: self.demands(),
            gain: self.gain,
            statistics: self.statistics(),
        }
    }

    /// Goes back (or forward) to a [`snapshot`](Self::snapshot) of this run:
    /// the integrator is re-initialised there, so the steps that follow are
    /// those after a restart.
    ///
    /// # Errors
    /// [`CapiError::OutOfRange`] for a snapshot of a plant of another
    /// dimension; a right-hand side that fails at the snapshot.
    pub fn restore(&mut self, s: &Snapshot) -> Result<(), CapiError> {
        if s.y.len() != self.y.len() {
            return Err(CapiError::OutOfRange {
                name: "snapshot state length",
                value: s.y.len() as f64,
                valid: "the dimension of the run's plant",
            });
        }
        self.gain = None;
        self.set_gain(s.gain)?;
        self.put_demands(&s.demands)?;
        self.t = s.t;
        self.y.copy_from_slice(&s.y);
        self.integrator.init(&self.plant, self.t, &self.y)?;
        self.earlier = s.statistics;
        self.refresh_outputs()
    }

    fn discontinuity(&mut self) -> Result<(), CapiError> {
        if self.integrator.time() == self.t {
            self.integrator.restart(&self.plant)?;
        } else {
            // The integrator stepped past the current time (dense output):
            // continue from the interpolated state as from a new start.
            self.earlier = add(self.earlier, self.integrator.statistics());
            self.earlier.restarts += 1;
            self.integrator.init(&self.plant, self.t, &self.y)?;
        }
        self.refresh_outputs()
    }

    fn refresh_outputs(&mut self) -> Result<(), CapiError> {
        self.plant.outputs(self.t, &self.y, &mut self.outputs)?;
        Ok(())
    }
}

/// A current demand must be finite (the device clamps it to [0, i_max]).
fn finite_demand(current: f64) -> Result<(), CapiError> {
    if current.is_finite() {
        Ok(())
    } else {
        Err(CapiError::OutOfRange {
            name: "current demand",
            value: current,
            valid: "a finite current [A] (clamped to [0, i_max])",
        })
    }
}

/// A kind of plant added to `ScenarioPlant` after this crate was written.
fn unknown_plant(scenario: &str) -> CapiError {
    CapiError::Scenario(railwear_sim::SimError::Setting {
        key: "model.track",
        message: format!("scenario `{scenario}`: a kind of plant the C ABI does not step"),
    })
}

fn add(a: Statistics, b: Statistics) -> Statistics {
    let mut s = a;
    s.steps += b.steps;
    s.rejected_steps += b.rejected_steps;
    s.rhs_evaluations += b.rhs_evaluations;
    s.jacobian_rhs_evaluations += b.jacobian_rhs_evaluations;
    s.jacobian_evaluations += b.jacobian_evaluations;
    s.lu_factorisations += b.lu_factorisations;
    s.newton_iterations += b.newton_iterations;
    s.newton_failures += b.newton_failures;
    s.restarts += b.restarts;
    s
}

/// Index of `name` in `names`.
///
/// # Errors
/// [`CapiError::UnknownName`] listing the names.
pub fn find(names: &[String], name: &str, kind: &'static str) -> Result<usize, CapiError> {
    names
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| CapiError::UnknownName {
            kind,
            name: name.to_string(),
            known: names.join(", "),
        })
}
