//! Runs on the flexible track (TRACK.md): a scenario whose model has a
//! `[model.track.flexible]` table runs the full finite-element plant
//! ([`FlexiblePlant`]) instead of the lumped segments, with the same
//! sampling along the track and the same wear summary in the window.
//!
//! The wheel's path `[x_0, x_0 + v T]` is placed in the middle of the rail,
//! starting at a mid-span (where the static reference `w_P` is taken, so a
//! smooth rail starts in equilibrium with `N = P`); it must keep
//! [`END_MARGIN_BAYS`] bays from each clamped end. `xi = v t` is the
//! distance run, as on the lumped track, so a window `[a, b]` means the
//! same stretch of the run on either track.

use std::time::Instant;

use railwear_methods::{LinearSolver, Method};
use railwear_model::flexible::{
    FlexiblePlant, FlexibleTrack, FormulationSpec, MAX_DENSE_JACOBIAN_STATES, MassModel,
    ReceptancePoint, WheelPlacement,
};
use railwear_model::{ModelError, NamedSignals, Plant};
use railwear_ode::{OdeSystem, solve};
use serde::{Deserialize, Serialize};

use crate::{Observer, RunOutput, RunSpec, Scenario, SimError};

/// Bays the wheel's path keeps from each clamped end of the rail: the
/// reflections of the ends then arrive damped (the window's results converge
/// with `n_bays`: `crates/sim/tests/flexible.rs`).
pub const END_MARGIN_BAYS: usize = 6;

/// The plant a scenario runs on: the lumped segments, or the flexible
/// track's plant when the model has `[model.track.flexible]` (full FE or
/// modal, as its `formulation` says).
#[derive(Debug, Clone)]
#[non_exhaustive]
pub enum ScenarioPlant {
    /// The lumped 3-DOF/extended plant of MODEL.md.
    Lumped(Box<Plant>),
    /// The flexible track's plant, full FE or modal (TRACK.md 1.6).
    Flexible(Box<FlexiblePlant>),
}

/// What a run on the flexible track measured beyond the lumped summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct FlexibleSummary {
    /// Number of states of the plant.
    pub states: usize,
    /// Track degrees of freedom (rail nodes, sleepers, ballast masses).
    pub track_dofs: usize,
    /// Bays n_bays of the rail.
    pub bays: usize,
    /// Rail elements per bay ne.
    pub elements_per_bay: usize,
    /// Modes kept by the modal formulation (absent for the full FE one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modes: Option<usize>,
    /// Where the wheel starts, `x_0` \[m\] along the rail (a mid-span).
    pub wheel_start: f64,
    /// Static rail deflection under P at the start, `w_P` \[m\] (negative: down).
    pub reference_deflection: f64,
    /// Smallest and largest rail deflection under the wheel `w_c` in the
    /// window \[m\] (absent when the run does not reach the window).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rail_deflection_range: Option<[f64; 2]>,
    /// Each device in the order of its states: its sleeper, and the max and
    /// RMS of its force `F_act` over the window \[N\].
    pub devices: Vec<DeviceForce>,
    /// Simulated time over wall time [-] (not reproducible, by nature;
    /// absent when the clock measured no time).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub real_time_factor: Option<f64>,
}

/// A device's force over the evaluation window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DeviceForce {
    /// The sleeper j (at `x_j = j d`).
    pub sleeper: usize,
    /// Max of |F_act| in the window \[N\].
    pub max: f64,
    /// RMS of F_act in the window \[N\].
    pub rms: f64,
}

/// Where the wheel starts for a run of `distance` metres on a rail of
/// `bays` bays of `spacing` metres: the path centred on the rail, starting
/// at a mid-span \[m\].
///
/// # Errors
/// [`SimError::FlexibleTrackTooShort`] when the path does not keep
/// [`END_MARGIN_BAYS`] bays from each end.
pub fn wheel_start(bays: usize, spacing: f64, distance: f64) -> Result<f64, SimError> {
    let path_bays = (distance / spacing).ceil() as usize + 1;
    let needed = path_bays + 2 * END_MARGIN_BAYS;
    if needed > bays {
        return Err(SimError::FlexibleTrackTooShort {
            bays,
            needed,
            distance,
        });
    }
    let first = (bays - path_bays) / 2;
    Ok((first as f64 + 0.5) * spacing)
}

/// The wheel's placement for a run of `distance` metres on `track`
/// ([`wheel_start`]), with the static reference `w_P` at the start.
///
/// # Errors
/// As [`wheel_start`].
pub fn placement_for_run(track: &FlexibleTrack, distance: f64) -> Result<WheelPlacement, SimError> {
    let params = track.params();
    let x = wheel_start(params.bays, params.sleeper_spacing, distance)?;
    Ok(WheelPlacement {
        start: x,
        reference: x,
    })
}

/// The flexible track of `scenario`'s model, checked for a receptance at
/// `points` (each must lie on the rail), as `railwear receptance` and the
/// Python package's `receptance` build it; compute the curves with
/// [`receptance`](fn@railwear_model::flexible::receptance).
///
/// # Errors
/// [`SimError::Setting`] (key `model.track.flexible`) when the model has
/// no flexible track; the flexible track's parameter errors (keys under
/// `track.flexible`); [`SimError::Setting`] (key `at`) for a point off the
/// rail.
pub fn receptance_track(
    scenario: &Scenario,
    points: &[ReceptancePoint],
) -> Result<FlexibleTrack, SimError> {
    let Some(spec) = &scenario.model.track.flexible else {
        return Err(SimError::Setting {
            key: "model.track.flexible",
            message: format!(
                "scenario `{}` has no flexible track: add a [model.track.flexible] table (see `railwear params --scenario flexible-f1`)",
                scenario.name
            ),
        });
    };
    let track = FlexibleTrack::new(&spec.validate("track.flexible")?)?;
    for p in points {
        let x = p.position(&track);
        if track.element_at(x).is_none() {
            return Err(SimError::Setting {
                key: "at",
                message: format!(
                    "{x} m is off the rail: expected a distance in [0, {}] m",
                    track.length()
                ),
            });
        }
    }
    Ok(track)
}

impl ScenarioPlant {
    /// The scenario's plant: on a flexible track, placed for the
    /// scenario's run, the full FE plant (lumped mass, the only form with a
    /// sparse analytic Jacobian) or, with `formulation = { kind = "modal" }`,
    /// the modal plant on the consistent mass; else the lumped plant.
    ///
    /// # Errors
    /// The model's parameter errors (keys under `track.flexible` for the
    /// flexible track); a track too short for the run.
    pub fn new(scenario: &Scenario) -> Result<Self, SimError> {
        let Some(spec) = &scenario.model.track.flexible else {
            return Ok(Self::Lumped(Box::new(Plant::new(&scenario.model)?)));
        };
        let params = spec.validate("track.flexible")?;
        let track = FlexibleTrack::new(&params)?;
        let distance = scenario.run.duration * scenario.model.speed;
        let placement = placement_for_run(&track, distance)?;
        let formulation = spec
            .formulation
            .validate("model.track.flexible.formulation")?;
        let plant = match formulation {
            FormulationSpec::Modal { cutoff } => FlexiblePlant::modal(
                &scenario.model,
                &params,
                placement,
                MassModel::Consistent,
                cutoff,
            )?,
            _ => FlexiblePlant::new(&scenario.model, &params, placement, MassModel::Lumped)?,
        };
        // The irregularity tabulated over the run (as the lumped runs do):
        // its direct sum would be most of a modal right-hand side's cost.
        let plant = plant.tabulated_over(distance)?;
        Ok(Self::Flexible(Box::new(plant)))
    }

    /// Number of states.
    #[must_use]
    pub fn dim(&self) -> usize {
        match self {
            Self::Lumped(p) => p.dim(),
            Self::Flexible(p) => p.dim(),
        }
    }

    /// The vehicle's speed `v` \[m/s\].
    #[must_use]
    pub fn speed(&self) -> f64 {
        match self {
            Self::Lumped(p) => p.speed(),
            Self::Flexible(p) => p.speed(),
        }
    }

    /// Typical magnitude of each state (for absolute tolerances).
    #[must_use]
    pub fn state_scales(&self) -> Vec<f64> {
        match self {
            Self::Lumped(p) => p.state_scales(),
            Self::Flexible(p) => p.state_scales(),
        }
    }

    /// The names of the outputs a run's observer receives, in order: every
    /// output of the lumped plant; on the flexible track every output except
    /// the track's states (thousands of nodal DOFs, or the modal
    /// coordinates): the wheelset's modes,
    /// device currents, the derived outputs (`N`, `w`, `w_c` the rail
    /// deflection under the wheel, ...) and each device's `F_act[j]`,
    /// `i_des[j]`, `ddz_s[j]`.
    #[must_use]
    pub fn recorded_output_names(&self) -> &[String] {
        match self {
            Self::Lumped(p) => p.output_names(),
            Self::Flexible(p) => &p.output_names()[2 * p.track_coordinates()..],
        }
    }

    /// Checks that `run`'s integrator can handle this plant: CVODE's `dense`
    /// linear solver is refused above [`MAX_DENSE_JACOBIAN_STATES`] states
    /// (an `n x n` matrix per Newton iteration) instead of being allocated.
    /// Radau5 and implicit Euler take the sparse LU on the plant's
    /// Jacobian pattern by themselves (`railwear-linalg`'s `Auto`).
    ///
    /// # Errors
    /// [`SimError::DenseTooLarge`] naming the sparse alternatives.
    pub fn check_integrator(&self, run: &RunSpec) -> Result<(), SimError> {
        let dim = self.dim();
        let dense = run.integrator.method == Method::Cvode
            && run.integrator.linear_solver == LinearSolver::Dense;
        if dense && dim > MAX_DENSE_JACOBIAN_STATES {
            return Err(SimError::DenseTooLarge {
                method: run.integrator.method.name(),
                states: dim,
                max: MAX_DENSE_JACOBIAN_STATES,
            });
        }
        Ok(())
    }
}

impl ScenarioPlant {
    /// The plant as the ODE system it is.
    fn system(&self) -> &dyn OdeSystem {
        match self {
            Self::Lumped(p) => &**p,
            Self::Flexible(p) => &**p,
        }
    }

    /// All outputs at `(t, y)` into `out` (length
    /// [`output_names`](NamedSignals::output_names)).
    ///
    /// # Errors
    /// The plant's [`ModelError`] for slices of the wrong length (and on
    /// the flexible track a wheel off the rail).
    pub fn outputs(&self, t: f64, y: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        match self {
            Self::Lumped(p) => p.outputs(t, y, out),
            Self::Flexible(p) => p.outputs(t, y, out),
        }
    }

    /// The times \[s\] in `(t0, t_end]` where the right-hand side jumps:
    /// segment boundaries of the lumped track, node crossings of the
    /// flexible one (an integrator's stop times).
    #[must_use]
    pub fn stop_times(&self, t0: f64, t_end: f64) -> Vec<f64> {
        match self {
            Self::Lumped(p) => p.stop_times(t0, t_end),
            Self::Flexible(p) => p.stop_times(t0, t_end),
        }
    }

    /// The static equilibrium at time `t` \[s\] (the wheel where it is
    /// then, the irregularity included), a run's starting state.
    ///
    /// # Errors
    /// The plant's [`ModelError`]; on the flexible track, whose equilibrium
    /// is solved with the wheel at its start position, a `t` other than 0
    /// ([`ModelError::OutOfRange`], key `t0`).
    pub fn equilibrium(&self, t: f64) -> Result<Vec<f64>, ModelError> {
        match self {
            Self::Lumped(p) => p.equilibrium(t),
            Self::Flexible(_) if t != 0.0 => Err(ModelError::OutOfRange {
                key: "t0".into(),
                value: t,
                valid: "0 on the flexible track (its static equilibrium is solved with the wheel at its start; give a state y0 to start elsewhere)",
            }),
            Self::Flexible(p) => p.equilibrium(),
        }
    }

    /// The sleepers `j` that carry a device on the flexible track, in the
    /// order of their states (none on the lumped track, whose devices sit
    /// on segments).
    #[must_use]
    pub fn device_sleepers(&self) -> Vec<usize> {
        match self {
            Self::Lumped(_) => Vec::new(),
            Self::Flexible(p) => p.device_sleepers(),
        }
    }
}

impl NamedSignals for ScenarioPlant {
    fn signal_names(&self) -> &railwear_model::SignalNames {
        match self {
            Self::Lumped(p) => p.signal_names(),
            Self::Flexible(p) => p.signal_names(),
        }
    }
}

/// Either plant as one ODE system (every call forwarded, the Jacobian's
/// pattern included), so one integrator type steps any scenario.
impl OdeSystem for ScenarioPlant {
    fn dim(&self) -> usize {
        self.system().dim()
    }
    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), railwear_ode::RhsError> {
        self.system().rhs(t, y, dydt)
    }
    fn rhs_left(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), railwear_ode::RhsError> {
        self.system().rhs_left(t, y, dydt)
    }
    fn has_jacobian(&self) -> bool {
        self.system().has_jacobian()
    }
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut [f64]) -> Result<(), railwear_ode::RhsError> {
        self.system().jacobian(t, y, jac)
    }
    fn jacobian_pattern_key(&self, t: f64) -> u64 {
        self.system().jacobian_pattern_key(t)
    }
    fn jacobian_pattern(&self, t: f64) -> Option<railwear_ode::SparsityPattern> {
        self.system().jacobian_pattern(t)
    }
    fn has_sparse_jacobian(&self) -> bool {
        self.system().has_sparse_jacobian()
    }
    fn sparse_jacobian(
        &self,
        t: f64,
        y: &[f64],
        values: &mut [f64],
    ) -> Result<(), railwear_ode::RhsError> {
        self.system().sparse_jacobian(t, y, values)
    }
}

/// Runs a built plant with the run settings `run` (the lumped plant by
/// [`run_plant`](crate::run_plant)); `observer` receives `(t, outputs)`
/// named by [`ScenarioPlant::recorded_output_names`].
///
/// # Errors
/// As [`run_scenario`](crate::run_scenario), and
/// [`ScenarioPlant::check_integrator`].
pub fn run_built(
    name: &str,
    plant: &ScenarioPlant,
    run: &RunSpec,
    observer: Option<Observer<'_>>,
) -> Result<RunOutput, SimError> {
    plant.check_integrator(run)?;
    match plant {
        ScenarioPlant::Lumped(p) => crate::run_plant(name, p, run, observer),
        ScenarioPlant::Flexible(p) => run_flexible(name, p, run, observer),
    }
}

/// Runs the flexible FE plant `plant` from its static equilibrium with the
/// run settings `run`, sampling every `run.output_spacing` of the run and
/// summarising the window as [`run_plant`](crate::run_plant) does, plus
/// the [`FlexibleSummary`]. `observer` receives the outputs from the first
/// one after the track's nodal states on (see
/// [`ScenarioPlant::recorded_output_names`]).
///
/// # Errors
/// As [`run_built`].
pub fn run_flexible(
    name: &str,
    plant: &FlexiblePlant,
    run: &RunSpec,
    mut observer: Option<Observer<'_>>,
) -> Result<RunOutput, SimError> {
    let speed = plant.speed();
    let n_samples = (run.duration * speed / run.output_spacing + 1e-9).floor() as usize + 1;
    let dt = run.output_spacing / speed;
    let t_end = (n_samples - 1) as f64 * dt;
    let options = run.integrator.options(&plant.state_scales());
    let mut integrator = run
        .integrator
        .method
        .build_bdf::<FlexiblePlant>(options, run.integrator.bdf());
    // A node crossing at the last sample is no stop: the run ends there
    // (CVODE refuses to be asked for the time it has just stopped at).
    let stops: Vec<f64> = plant
        .stop_times(0.0, t_end)
        .into_iter()
        .filter(|&t| t < t_end * (1.0 - 1e-12))
        .collect();
    integrator.set_stop_times(&stops)?;
    let y0 = plant.equilibrium()?;
    integrator.init(plant, 0.0, &y0)?;

    let names = plant.output_names();
    let first_recorded = 2 * plant.track_coordinates();
    let index = |n: &str| plant.output_index(n);
    let (ix_xi, ix_h, ix_n, ix_t, ix_eps, ix_w, ix_wear, ix_wc, ix_loss) = (
        index("xi")?,
        index("h")?,
        index("N")?,
        index("T")?,
        index("eps")?,
        index("w")?,
        index("W")?,
        index("w_c")?,
        index("contact_loss")?,
    );
    let ix_wheel = index("z_wheel")?;
    let bounds = crate::run::DivergenceBounds::for_load(plant.load());
    let sleepers = plant.device_sleepers();
    let ix_force = sleepers
        .iter()
        .map(|j| index(&format!("F_act[{j}]")))
        .collect::<Result<Vec<_>, ModelError>>()?;
    let mut force_max = vec![0.0f64; sleepers.len()];
    let mut force_sq = vec![0.0f64; sleepers.len()];
    let mut out = vec![0.0; names.len()];
    let mut tally = crate::run::WindowTally::default();
    let [w_lo, w_hi] = run.window;
    let times: Vec<f64> = (0..n_samples).map(|k| k as f64 * dt).collect();
    let start = Instant::now();
    solve(&mut *integrator, plant, &times, |t, y| {
        plant.outputs(t, y, &mut out).map_err(SimError::Model)?;
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            return Err(SimError::Diverged {
                t,
                output: names[i].clone(),
            });
        }
        bounds.check(t, out[ix_n], out[ix_eps], out[ix_wheel])?;
        tally.contact(out[ix_loss] > 0.5);
        let xi = out[ix_xi];
        if xi >= w_lo && xi <= w_hi {
            tally.abrasion.push(out[ix_w]);
            tally.wear.push(out[ix_wear]);
            let series = &mut tally.series;
            series.xi.push(xi);
            series.h.push(out[ix_h]);
            series.normal_force.push(out[ix_n]);
            series.longitudinal_force.push(out[ix_t]);
            series.creepage.push(out[ix_eps]);
            series.abrasion.push(out[ix_w]);
            series.wear_number.push(out[ix_wear]);
            series.rail_deflection.push(out[ix_wc]);
            for (k, &i) in ix_force.iter().enumerate() {
                force_max[k] = force_max[k].max(out[i].abs());
                force_sq[k] += out[i] * out[i];
            }
        }
        if let Some(obs) = observer.as_mut() {
            obs(t, &out[first_recorded..])?;
        }
        Ok::<(), SimError>(())
    })?;
    let wall_time_s = start.elapsed().as_secs_f64();
    let series = &tally.series;
    let in_window = series.xi.len().max(1) as f64;
    let params = plant.track().params();
    let flexible = FlexibleSummary {
        states: plant.dim(),
        track_dofs: plant.track_dofs(),
        bays: params.bays,
        elements_per_bay: params.elements_per_bay,
        modes: plant.modal_basis().map(|b| b.mode_count()),
        wheel_start: plant.placement().start,
        reference_deflection: plant.reference_deflection(),
        rail_deflection_range: crate::run::range(&series.rail_deflection),
        devices: sleepers
            .iter()
            .enumerate()
            .map(|(k, &sleeper)| DeviceForce {
                sleeper,
                max: force_max[k],
                rms: (force_sq[k] / in_window).sqrt(),
            })
            .collect(),
        real_time_factor: (wall_time_s > 0.0).then(|| t_end / wall_time_s),
    };
    tally.into_output(
        name,
        run,
        crate::run::RunTotals {
            samples: n_samples,
            t_end,
            statistics: integrator.statistics(),
            wall_time_s,
        },
        Some(flexible),
    )
}
