//! # railwear-growth
//!
//! Rail corrugation growth over many wheel passages (`GROWTH.md`): the
//! time-domain loop that feeds each passage's wear back into the rail
//! profile, and the linear growth model of a time-invariant track.
//!
//! - The loop ([`GrowthLoop`]) knows plants only through the
//!   [`PassageRunner`] trait: given the profile a wheel sees on the test
//!   section, a speed and a load, a runner returns the creep force `T_c`,
//!   the total creepage `s` and the normal force `N` along the section.
//!   [`LumpedRunner`] runs the lumped plant of `MODEL.md` (the `paper`
//!   3-DOF and `extended` families, passive or semi-active);
//!   [`FlexibleRunner`] the flexible track of `TRACK.md` (modal or full FE
//!   formulation, devices at sleepers), with the modal basis computed once.
//! - Wear: `dm' = k_w W` with `W = |T_c s|` the frictional work per metre,
//!   depth `dm' / (rho b)`, averaged by the contact filter
//!   ([`ContactFilter`]: Hertzian `2 J_1(ka)/(ka)` or uniform
//!   `sin(ka)/(ka)`); one update removes `n_batch` mix-weighted passages.
//! - Outputs: band levels in one-third-octave bands in dB re 1 um
//!   ([`LevelSpectrum`]), growth rates per band in dB per 1e5 passages
//!   ([`growth_rates`]), removed mass, the uniform wear apart from the
//!   corrugation.
//! - [`LinearGrowth`]: the per-passage growth rate `g(lambda)` from the
//!   plant's linearisation, for continuously supported passive tracks.
//! - [`optimise_gain`]: the semi-active track's gain by MCS for the lowest
//!   growth rate of a band.
//! - [`GrowthStudy::run`]: a whole study as `railwear grow` runs it (the
//!   passive track, the gain search, the semi-active track) and its
//!   [`StudySummary`], shared by the command line and the Python package.
//!
//! The passages of an update run in parallel on rayon's current thread
//! pool and are combined in traffic order, so results are bit-identical
//! for any number of threads.
//!
//! ```
//! use railwear_growth::{ContactFilter, FilterKind};
//!
//! let hertz = ContactFilter { kind: FilterKind::Hertzian, half_length: 6e-3 };
//! assert!((hertz.transfer_at_wavelength(0.036) - 0.8690).abs() < 5e-5);
//! ```

mod bands;
mod bessel;
mod error;
mod filter;
mod flexible_runner;
mod growth;
mod linear;
mod runner;
mod semi_active;
mod spec;
mod study;
mod study_run;

pub use bands::{Band, FLOOR_LEVEL, LevelSpectrum, REFERENCE_ROUGHNESS, level, third_octave_bands};
pub use bessel::bessel_j1;
pub use error::GrowthError;
pub use filter::{ContactFilter, FilterKind, FilterSpec, PlannedFilter};
pub use flexible_runner::{
    END_MARGIN_BAYS as FLEXIBLE_END_MARGIN_BAYS, FlexibleRunner, StudyRunner, section_sleepers,
};
pub use growth::{GrowthLoop, GrowthOutcome, UpdateObserver, UpdateRecord, growth_rates};
pub use linear::{LinearGrowth, LinearRate};
pub use runner::{LumpedRunner, Passage, PassageRecord, PassageRunner, ProfileGrid};
pub use semi_active::{GainOptimum, optimise_gain, probe_growth_rate};
pub use spec::{GrowthSpec, InitialProfile, PassageIntegrator, TrafficEntry, WearSpec};
pub use study::{GrowthStudy, Mechanism, STUDIES, SemiActiveSpec, mechanisms, model_irregularity};
pub use study_run::{
    StudyEvent, StudyObserver, StudyOutcome, StudySummary, TrackKind, TrackRun, TrackSummary,
    fastest_band,
};
