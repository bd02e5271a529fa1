//! # railwear-sim
//!
//! Scenarios (a model, how to run it, what to optimise), the built-in ones
//! for the paper's experiments E3 to E7 (MODEL.md section 9), and runs that
//! sample the plant's outputs along the track and summarise the wear in the
//! evaluation window.
//!
//! ```
//! use railwear_sim::{Scenario, run_scenario};
//!
//! let mut scenario = Scenario::builtin("paper-e4").unwrap();
//! scenario.run.duration = 0.05; // a short run for the example
//! scenario.run.window = [0.2, 0.75];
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
pub use optimise::{
    Case, GainEvaluation, GainFailure, LONG_WAVES, OptimiseOutput, SHORT_WAVES_SPLIT, optimise_gain,
};
pub use run::{
    DivergenceBounds, Observer, RunOutput, SHORT_WAVES, Summary, WindowSeries, run_plant,
    run_scenario, tabulate_for_run,
};
pub use scenario::{
    FLEXIBLE_BAYS, FLEXIBLE_ELEMENTS_PER_BAY, FLEXIBLE_WINDOW, IntegratorSpec, MAX_EVALUATIONS,
    MAX_FIXED_STEPS, MAX_SAMPLES, MAX_WINDOW_SAMPLES, OptimiseSpec, RunOverrides, RunSpec,
    SCENARIOS, Scenario, e7_gain_bounds, experiment, window_sleepers, with_gain,
};
