//! Small studies shared by the growth tests.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::needless_range_loop
)]
#![allow(dead_code)]

use railwear_growth::{GrowthSpec, InitialProfile, TrafficEntry};
use railwear_model::{ModelSpec, presets};

/// The 3-DOF paper model on continuous support, smooth spec irregularity.
pub fn slab() -> ModelSpec {
    let mut m = presets::with_constant_stiffness(presets::paper());
    m.irregularity = railwear_model::IrregularitySpec::None;
    m
}

/// A short study on `[1, 3]` m at 15 m/s, run-in 1 m, one update of
/// `batch` passages.
pub fn short_study(initial: InitialProfile, batch: f64) -> GrowthSpec {
    let mut s = GrowthSpec::new(
        [1.0, 3.0],
        vec![TrafficEntry::new(15.0, 44.14e3, 1.0)],
        1,
        batch,
        initial,
    );
    s.run_in = 1.0;
    s
}
