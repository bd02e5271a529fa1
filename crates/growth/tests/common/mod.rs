//! Small studies shared by the growth tests.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::needless_range_loop
)]
#![allow(dead_code)]

use railwear_growth::{GrowthOutcome, GrowthSpec, InitialProfile, TrafficEntry};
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

/// Two updates of a two-speed mix (12 m/s at 44.14 kN, share 1; 18 m/s at
/// 40 kN, share 2) on [`short_study`]'s section, `batch` passages each.
pub fn two_speed_study(batch: f64) -> GrowthSpec {
    let mut spec = short_study(InitialProfile::Model, batch);
    spec.updates = 2;
    spec.traffic = vec![
        TrafficEntry::new(12.0, 44.14e3, 1.0),
        TrafficEntry::new(18.0, 40e3, 2.0),
    ];
    spec
}

/// `run` on a pool of `threads` threads.
pub fn on_threads<T: Send>(threads: usize, run: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(run)
}

/// GROWTH.md reference 2: the mass removed from the profile equals the
/// frictional work times the wear coefficient to round-off (1e-12
/// relative, a few hundred ulps of sums over 2000 samples).
pub fn assert_mass_kept(out: &GrowthOutcome) {
    assert!(out.removed_mass > 0.0);
    let rel = (out.removed_mass - out.worn_mass).abs() / out.worn_mass;
    assert!(
        rel < 1e-12,
        "removed {} vs worn {} ({rel})",
        out.removed_mass,
        out.worn_mass
    );
}

/// GROWTH.md reference 6: two runs gave bit-identical profiles and removed
/// mass.
pub fn assert_bit_identical(one: &GrowthOutcome, two: &GrowthOutcome) {
    assert!(
        one.profile
            .iter()
            .zip(&two.profile)
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
    assert_eq!(one.removed_mass.to_bits(), two.removed_mass.to_bits());
}
