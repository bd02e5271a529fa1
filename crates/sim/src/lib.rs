//! # railwear-sim
//!
//! Scenarios (a model, how to run it, what to optimise), runs that sample
//! the plant's outputs along the track and summarise the wear in the
//! evaluation window, and the optimisation of a semi-active track's gain.
//! The paper's built-in scenarios (E3 to E7, F1 to F3) are
//! `railwear_paper::catalogue`'s.
//!
//! ```
//! use railwear_model::presets;
//! use railwear_sim::{RunSpec, Scenario, run_scenario};
//!
//! let mut run = RunSpec::default();
//! run.duration = 0.05; // a short run for the example
//! run.window = [0.2, 0.75];
//! let scenario = Scenario::custom("paper", run, None, presets::paper());
//! let out = run_scenario(&scenario, None).unwrap();
//! assert!(out.summary.abrasion.max > 0.0);
//! ```

mod error;
mod flexible;
mod optimise;
pub mod output;
mod run;
mod scenario;

pub use error::SimError;
pub use flexible::{
    DeviceForce, END_MARGIN_BAYS, FlexibleSummary, ScenarioPlant, placement_for_run,
    receptance_track, run_built, run_flexible, wheel_start,
};
pub use optimise::{Case, GainEvaluation, GainFailure, OptimiseOutput, WaveBands, optimise_gain};
pub use run::{
    DivergenceBounds, Observer, RunOutput, SHORT_WAVES, Summary, WindowSeries, run_plant,
    run_scenario, tabulate_for_run,
};
pub use scenario::{
    IntegratorSpec, MAX_EVALUATIONS, MAX_FIXED_STEPS, MAX_SAMPLES, MAX_WINDOW_SAMPLES,
    OptimiseSpec, RunOverrides, RunSpec, Scenario, window_sleepers, with_gain,
};
