//! # railwear-model
//!
//! The wheelset/track plant of Vaculín, Valášek & Preumont, reconstructed in
//! `MODEL.md` and generalised: any number of vertical and torsional wheelset
//! modes, a track of segments (sleepers or continuous support, optionally a
//! semi-active damping device), linear or Hertzian unilateral contact,
//! linear, cubic-saturation or Polach creep, and a seeded quasi-stochastic
//! rail irregularity. The assembled [`Plant`] is an
//! [`OdeSystem`](railwear_ode::OdeSystem) with an analytic Jacobian and named
//! states, inputs and outputs.
//!
//! ```
//! use railwear_model::{NamedSignals, Plant, presets};
//!
//! let plant = Plant::new(&presets::paper()).unwrap();
//! assert_eq!(plant.state_names(), ["z_w", "dz_w", "z_t", "dz_t", "phi", "dphi"]);
//! assert_eq!(plant.input_names(), ["h", "dh", "dk_t"]);
//! let modes = railwear_model::linearise(&plant).unwrap();
//! let torsion = modes.mode("phi").unwrap();
//! assert!((torsion.frequency - 300.0).abs() < 6.0);
//! ```

mod contact;
mod creep;
mod device;
mod energy;
mod error;
pub mod fixed;
mod irregularity;
mod lanes;
mod linear;
pub mod measures;
mod outputs;
mod plant;
pub mod presets;
mod rolling;
mod spec;
mod track;
mod wheelset;

pub use contact::{Contact, ContactSpec, NormalForce, NormalLaw};
pub use creep::{CreepForce, CreepLaw, CreepLawKind, CreepSpec, PolachParams};
pub use device::{ControlInput, ControlLaw, ControllerSpec, CurrentDemand, Device, DeviceSpec};
pub use energy::PowerTerms;
pub use error::{ModelError, Readable};
/// The harmonic irregularity's table (design, error bound, limits).
pub use irregularity::table as irregularity_table;
pub use irregularity::{
    HarmonicTable, Harmonics, Irregularity, IrregularitySpec, MAX_HARMONICS, Profile, Psd,
};
pub use linear::{
    Eigenmode, Linearisation, MAX_EIGEN_ITERATIONS, ModeKind, WearLinearisation, eigenvalues,
    linearise, torsional_mode, wear_linearisation,
};
pub use outputs::{NamedSignals, SignalNames};
pub use plant::{
    EQUILIBRIUM_TOLERANCE, MAX_NEWTON_ITERATIONS, Plant, StateLayout, TABLE_CHUNK_SAMPLES,
    TABLE_MARGIN, WearPoint, table_chunks,
};
pub use spec::ModelSpec;
pub use track::flexible;
pub use track::{Segment, SegmentSpec, Support, TrackSpec, validate_track};
pub use wheelset::{
    MAX_MODE_DAMPING_RATE, MAX_MODE_FREQUENCY, MAX_PARTICIPATION, Mode, ModeSpec, WheelsetSpec,
};
