//! The flexible, discretely supported track of TRACK.md: a rail of
//! Rayleigh-Timoshenko beam elements on pads, sleepers and ballast (after
//! Nielsen and Igeland's DIFF model).
//!
//! - [`element`]: the two-node element free of shear locking (stiffness,
//!   consistent mass with rotary inertia, shape functions for a moving contact);
//! - [`spec`]: the scenario-file parameters (TRACK.md section 3) and their validation;
//! - [`assembly`]: the DOF map, the sparse global `M`, `K`, `C`, the
//!   frequency domain's complex dynamic stiffness, static point loads;
//! - [`receptance`](mod@receptance): the point receptance `alpha(f) = w / F` (TRACK.md section 2);
//! - [`fe_plant`]: the time-domain plant with the moving wheel, in the full
//!   FE formulation (an [`OdeSystem`](railwear_ode::OdeSystem) with a sparse
//!   Jacobian) or the modal one;
//! - [`modal`]: the track's modes up to a cut-off, for the modal formulation.

pub mod assembly;
pub mod element;
pub mod fe_plant;
pub mod modal;
pub mod receptance;
pub mod sparse_lu;
pub mod spec;
#[cfg(test)]
mod validation;

pub use assembly::{
    Component, ComponentMatrix, DampingModel, Dof, DofMap, ElementLocation, FlexibleTrack,
    StaticDeflection, StaticSolver, multiply,
};
pub use element::{BeamElement, BeamSection, ElementMatrix};
pub use fe_plant::{
    FlexiblePlant, MAX_DENSE_JACOBIAN_STATES, MassModel, TrackPower, WheelPlacement,
};
pub use modal::{DEFAULT_MODAL_CUTOFF, MAX_MODAL_DOFS, ModalBasis};
pub use receptance::{
    Receptance, ReceptancePoint, ReceptanceSolver, frequency_grid, receptance,
    receptance_at_device_current,
};
pub use sparse_lu::SparseLu;
pub use spec::{
    BallastMass, BallastMassSpec, DiscreteSupport, EndCondition, FlexibleTrackParams,
    FlexibleTrackSpec, FormulationSpec, Foundation, SleeperDevice, SleeperDevicesSpec,
    SupportLayout,
};
