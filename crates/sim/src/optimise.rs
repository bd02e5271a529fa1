//! The acceleration-feedback gain `k_opt` of a semi-active track (the
//! paper's E7, section 4.2, Fig. 11), optimised by Multilevel Coordinate
//! Search to minimise the window maximum of |w|, and the comparison with the
//! passive track and the device at constant current.

use std::sync::Arc;

use railwear_mcs::{Mcs, McsOptions, Progress, StopReason};
use railwear_model::measures::Spectrum;
use railwear_model::{ControllerSpec, ModelSpec, Plant};
use serde::{Deserialize, Serialize};

use crate::run::tabulate_for_run;
use crate::{
    RunOutput, Scenario, ScenarioPlant, SimError, WindowSeries, run_built, run_flexible, run_plant,
};

/// The two wavelength bands of the abrasion rate's spectrum that the
/// comparison of [`optimise_gain`] reports for each track (the paper's E7
/// bands are `railwear_paper::catalogue::E7_BANDS`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WaveBands {
    /// The long waves, `[shortest, longest]` wavelength \[m\].
    pub long: [f64; 2],
    /// The short waves, `[shortest, longest]` wavelength \[m\].
    pub short: [f64; 2],
}

impl WaveBands {
    /// Long waves over `long` and short waves over `short`, each
    /// `[shortest, longest]` wavelength \[m\].
    #[must_use]
    pub const fn new(long: [f64; 2], short: [f64; 2]) -> Self {
        Self { long, short }
    }
}

/// One track configuration of the comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct Case {
    /// `passive`, `soft` (device at i = 0), `hard` (i = i_max) or `semi-active`.
    pub label: String,
    /// Window max of |w| \[N\].
    pub abrasion_max: f64,
    /// Window mean of |w| \[N\].
    pub abrasion_mean: f64,
    /// Root-sum-square amplitude of the spectrum of w over the long-wave
    /// band ([`WaveBands::long`]; the paper's E7: wavelengths > 0.3 m) \[N\].
    pub long_waves: f64,
    /// Root-sum-square amplitude of the spectrum of w over the short-wave
    /// band ([`WaveBands::short`]; the paper's E7: wavelengths < 0.1 m) \[N\].
    pub short_waves: f64,
    /// Reduction of the window max against the passive track [-] (0.75 = 75 %).
    pub max_reduction: f64,
    /// Reduction of the window mean against the passive track [-].
    pub mean_reduction: f64,
    /// Reduction of the long-wave amplitude against the passive track [-].
    pub long_wave_reduction: f64,
    /// Reduction of the short-wave amplitude against the passive track [-].
    pub short_wave_reduction: f64,
    /// The window signals.
    #[serde(skip)]
    pub window: WindowSeries,
}

/// One evaluation of the optimiser.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GainEvaluation {
    /// Gain k_opt \[kg\].
    pub gain: f64,
    /// Window max of |w| \[N\] (infinite if the run failed).
    pub objective: f64,
}

/// A gain whose simulation failed: MCS counted it as +infinity; here is
/// why it failed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GainFailure {
    /// Gain k_opt \[kg\].
    pub gain: f64,
    /// The run's error, as the command line prints it.
    pub error: String,
}

/// The outcome of E7.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct OptimiseOutput {
    /// Scenario name.
    pub scenario: String,
    /// The optimal gain k_opt \[kg\].
    pub gain: f64,
    /// Its objective, the window max of |w| \[N\].
    pub objective: f64,
    /// Bounds searched \[kg\].
    pub bounds: [f64; 2],
    /// Objective evaluations (simulations) used.
    pub evaluations: usize,
    /// Evaluations whose run failed (counted as +infinity).
    pub failed_evaluations: usize,
    /// Those evaluations with their causes, in the order made (left out
    /// of the JSON when there are none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub failures: Vec<GainFailure>,
    /// Why MCS stopped.
    pub stop_reason: String,
    /// Passive, soft, hard and semi-active tracks on the same excitation.
    pub comparison: Vec<Case>,
    /// Every evaluation, in order.
    pub history: Vec<GainEvaluation>,
}

impl OptimiseOutput {
    /// The case labelled `label`.
    #[must_use]
    pub fn case(&self, label: &str) -> Option<&Case> {
        self.comparison.iter().find(|c| c.label == label)
    }
}

/// `model` with every device's law replaced by `law` (on the lumped
/// segments and at the flexible track's sleepers).
fn with_law(model: &ModelSpec, law: ControllerSpec) -> ModelSpec {
    let mut m = model.clone();
    for s in &mut m.track.segments {
        if let Some(d) = &mut s.device {
            d.controller = law;
        }
    }
    if let Some(f) = &mut m.track.flexible {
        for g in &mut f.devices {
            g.device.controller = law;
        }
    }
    m
}

/// A run of `scenario` with its model replaced by `model`, on the plant
/// the scenario's track asks for (lumped, or flexible full FE / modal).
fn run_model(scenario: &Scenario, model: &ModelSpec) -> Result<RunOutput, SimError> {
    let mut s = scenario.clone();
    s.model = model.clone();
    let plant = ScenarioPlant::new(&s)?;
    run_built(&scenario.name, &plant, &scenario.run, None)
}

/// The device current limit i_max \[A\] of the model's first device.
fn current_max(model: &ModelSpec) -> f64 {
    let lumped = model
        .track
        .segments
        .iter()
        .find_map(|s| s.device.as_ref().map(|d| d.current_max));
    let flexible = model
        .track
        .flexible
        .as_ref()
        .and_then(|f| f.devices.first().map(|g| g.device.current_max));
    lumped.or(flexible).unwrap_or(0.0)
}

/// The plant every evaluation starts from, built once.
enum BasePlant {
    Lumped(Box<Plant>),
    Flexible(Box<railwear_model::flexible::FlexiblePlant>),
}

fn case(
    label: &str,
    run: &RunOutput,
    spacing: f64,
    bands: &WaveBands,
    passive: Option<&Case>,
) -> Case {
    let spectrum = Spectrum::of(&run.window.abrasion, spacing, 8);
    let long_waves = spectrum.band_amplitude(bands.long[0], bands.long[1]);
    let short_waves = spectrum.band_amplitude(bands.short[0], bands.short[1]);
    let s = &run.summary.abrasion;
    let reduction =
        |x: f64, p: Option<f64>| p.map_or(0.0, |p| if p > 0.0 { 1.0 - x / p } else { 0.0 });
    Case {
        label: label.to_string(),
        abrasion_max: s.max,
        abrasion_mean: s.mean,
        long_waves,
        short_waves,
        max_reduction: reduction(s.max, passive.map(|p| p.abrasion_max)),
        mean_reduction: reduction(s.mean, passive.map(|p| p.abrasion_mean)),
        long_wave_reduction: reduction(long_waves, passive.map(|p| p.long_waves)),
        short_wave_reduction: reduction(short_waves, passive.map(|p| p.short_waves)),
        window: run.window.clone(),
    }
}

/// Runs E7 on `scenario` (which must carry a device and an
/// [`OptimiseSpec`](crate::OptimiseSpec)): MCS over `k_opt` within the
/// scenario's bounds, minimising the window max of |w|; then the comparison,
/// whose long- and short-wave amplitudes are taken over `bands` (the
/// paper's E7: `railwear_paper::catalogue::E7_BANDS`).
/// `progress(evaluations, budget, best)` is called after every simulation.
///
/// # Errors
/// [`SimError::Run`] without an optimisation spec or a device, bad bounds,
/// or a failing reference run (passive, soft, hard).
pub fn optimise_gain(
    scenario: &Scenario,
    bands: &WaveBands,
    progress: &mut dyn FnMut(usize, usize, f64),
) -> Result<OptimiseOutput, SimError> {
    scenario.validate_run()?;
    let spec = scenario.optimise.as_ref().ok_or(SimError::Run {
        key: "optimise",
        value: f64::NAN,
        valid: "an [optimise] table with gain_bounds (the E7 scenarios have one)",
    })?;
    let flexible_devices = scenario
        .model
        .track
        .flexible
        .as_ref()
        .is_some_and(|f| !f.devices.is_empty());
    if !flexible_devices
        && !scenario
            .model
            .track
            .segments
            .iter()
            .any(|s| s.device.is_some())
    {
        return Err(SimError::Run {
            key: "model.track.segments.device",
            value: f64::NAN,
            valid: "at least one segment (or flexible-track sleeper) with a device",
        });
    }
    let [lo, hi] = spec.gain_bounds;
    let mut options = McsOptions::default();
    if spec.max_evaluations > 0 {
        options = options.with_max_evaluations(spec.max_evaluations)?;
    }
    let mcs = Mcs::new(vec![lo], vec![hi], options)?;
    // The plant and its irregularity table are built once (the table costs
    // more than a run's integration); each evaluation only changes the law.
    // A law installed with `set_control_law` computes exactly what the same
    // law in the spec computes (railwear-model's tests/control_law.rs), so
    // the evaluations equal runs of `with_law` models bit for bit.
    // On the flexible track the plant (its modes, for the modal
    // formulation) is built once in the same way.
    let base_model = with_law(
        &scenario.model,
        ControllerSpec::AccelerationFeedback { gain: lo },
    );
    let base = if scenario.model.track.flexible.is_some() {
        let mut s = scenario.clone();
        s.model = base_model;
        match ScenarioPlant::new(&s)? {
            ScenarioPlant::Flexible(p) => BasePlant::Flexible(p),
            ScenarioPlant::Lumped(p) => BasePlant::Lumped(p),
        }
    } else {
        BasePlant::Lumped(Box::new(tabulate_for_run(
            Plant::new(&base_model)?,
            &scenario.run,
        )?))
    };
    let mut objective = |x: &[f64]| -> Result<f64, SimError> {
        let law = Arc::new(ControllerSpec::AccelerationFeedback { gain: x[0] });
        let run = match &base {
            BasePlant::Lumped(base) => {
                let mut plant = (**base).clone();
                plant.set_control_law(Some(law));
                run_plant(&scenario.name, &plant, &scenario.run, None)
            }
            BasePlant::Flexible(base) => {
                let mut plant = (**base).clone();
                plant.set_control_law(Some(law));
                run_flexible(&scenario.name, &plant, &scenario.run, None)
            }
        };
        run.map(|r| r.summary.abrasion.max)
    };
    let (result, failures) = mcs.minimize_fallible(&mut objective, |p: &Progress| {
        progress(p.evaluations, p.max_evaluations, p.best_f);
    })?;
    let stop_reason = match result.stop_reason {
        StopReason::TargetReached => "target reached",
        StopReason::MaxEvaluations => "evaluation budget used up",
        StopReason::NoProgress => "no progress in 3n sweeps",
        StopReason::DivisionComplete => "division complete",
        _ => "other",
    };
    let gain = result.x[0];
    let spacing = scenario.run.output_spacing;
    let mut passive_model = scenario.model.clone();
    passive_model.remove_devices();
    let passive = case(
        "passive",
        &run_model(scenario, &passive_model)?,
        spacing,
        bands,
        None,
    );
    let i_max = current_max(&scenario.model);
    let soft_model = with_law(
        &scenario.model,
        ControllerSpec::ConstantCurrent { current: 0.0 },
    );
    let hard_model = with_law(
        &scenario.model,
        ControllerSpec::ConstantCurrent { current: i_max },
    );
    let best_model = with_law(
        &scenario.model,
        ControllerSpec::AccelerationFeedback { gain },
    );
    let soft = case(
        "soft",
        &run_model(scenario, &soft_model)?,
        spacing,
        bands,
        Some(&passive),
    );
    let hard = case(
        "hard",
        &run_model(scenario, &hard_model)?,
        spacing,
        bands,
        Some(&passive),
    );
    let semi = case(
        "semi-active",
        &run_model(scenario, &best_model)?,
        spacing,
        bands,
        Some(&passive),
    );
    Ok(OptimiseOutput {
        scenario: scenario.name.clone(),
        gain,
        objective: result.f,
        bounds: [lo, hi],
        evaluations: result.evaluations,
        failed_evaluations: failures.len(),
        failures: failures
            .into_iter()
            .map(|f| GainFailure {
                gain: f.x[0],
                error: f.error.to_string(),
            })
            .collect(),
        stop_reason: stop_reason.to_string(),
        comparison: vec![passive, soft, hard, semi],
        history: result
            .history
            .iter()
            .map(|e| GainEvaluation {
                gain: e.x[0],
                objective: e.f,
            })
            .collect(),
    })
}
