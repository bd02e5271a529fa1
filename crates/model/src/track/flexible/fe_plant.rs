//! The time-domain plant of the flexible track (TRACK.md 1.4-1.6), in the
//! full finite-element formulation described here or the modal one
//! ([`FlexiblePlant::modal`], [`ModalBasis`](super::ModalBasis)). Full FE:
//! every free rail node, sleeper (and ballast mass) as states, a semi-active
//! device with its own current state at each chosen sleeper, and any
//! MODEL.md wheelset on a moving contact.
//!
//! # State vector
//! `[q (n), u = q' (n), wheel modes (z, dz per vertical mode), torsion
//! (phi, dphi per torsional mode), device currents i_act[j]]`, where `q` are
//! the track's degrees of freedom in [`DofMap`](super::DofMap) order
//! (`w[i]`, `theta[i]`, `z_s[j]`, `z_b[j]`) and `u` their velocities
//! (`dw[i]`, `dtheta[i]`, `dz_s[j]`, `dz_b[j]`).
//!
//! # Equations
//! `M u' = g = -K q - C u - N N(s) - sum_j F_act,j e_sj`, `q' = u`: the
//! contact force acts on the element under the wheel through the same
//! shape functions that interpolate the deflection there,
//! `w_c = N(s)^T q_e`, `dw_c/dt = N(s)^T u_e + v dN/dx(s)^T q_e`, with the
//! normal force of MODEL.md section 3 on the compression
//! `delta = w_c - w_P + h(xi) - z_w` (TRACK.md 1.4). The wheelset's
//! vertical modes see `N - P`, the torsional modes the dynamic creep force,
//! exactly as in the lumped [`Plant`](crate::Plant) (the same
//! [`Contact`](crate::Contact), [`CreepLaw`](crate::CreepLaw) and [`Mode`](crate::Mode) code, through one `RollingWheelset`).
//!
//! # Mass matrix (the choice that keeps the Jacobian sparse)
//! An explicit ODE `y' = F(y)` with the consistent mass needs `M^-1`, and
//! `M^-1 K` is a dense matrix: a sparse Jacobian is impossible with it. So
//! the plant offers two mass models ([`MassModel`]):
//! - [`MassModel::Lumped`] (the default): the HRZ diagonal lumping of the
//!   consistent element mass (every diagonal term, rotary inertia
//!   included, scaled so that the element's translational mass `m_r l` is
//!   kept). `F` then has a sparse analytic Jacobian (the pattern of `K`
//!   plus the 4 x 4 contact block of the element under the wheel, the
//!   wheelset's rows and columns and the devices'), exposed through
//!   [`OdeSystem::jacobian_pattern`] for sparse implicit integrators. For
//!   the 10 elements per bay of TRACK.md the lumping changes the
//!   pinned-pinned frequency by well under 1 % (the element is 0.06 m, the
//!   pinned-pinned half wavelength 0.6 m).
//! - [`MassModel::Consistent`]: the consistent mass, with `M^-1` applied by
//!   a banded Cholesky factorisation computed once (the DOFs are ordered
//!   along the track, so `M` is banded with half-bandwidth <= 5 and the
//!   factor has no fill outside the band): O(n) per right-hand side. It has
//!   no analytic Jacobian (it would be dense); use it with explicit
//!   integrators, or use the modal formulation.
//!
//! # Stop times
//! The right-hand side's slope is discontinuous where the wheel crosses a
//! node (the element changes): [`FlexiblePlant::stop_times`] lists those
//! times, [`OdeSystem::rhs_left`] evaluates with the element to the left,
//! and the Jacobian's pattern key is the element index.

// The CSC and band loops index several arrays with one position, as the
// formulas do; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

use std::sync::Arc;

use railwear_ode::{Branch, OdeSystem, RhsError, SparsityPattern};

use super::assembly::FlexibleTrack;
use super::modal::ModalBasis;
use super::spec::FlexibleTrackParams;
use crate::contact::NormalForce;
use crate::device::{ControlInput, ControlLaw, CurrentDemand, Device};
use crate::error::ModelError;
use crate::irregularity::Irregularity;
use crate::outputs::{DerivedOutput, NamedSignals, SignalNames, flag};
use crate::rolling::{AtContact, ContactState, RollingWheelset, contact_outputs};
use crate::spec::ModelSpec;

/// Largest state dimension for which the dense [`OdeSystem::jacobian`]
/// (an `n x n` column-major matrix) is filled; above it the plant refuses
/// with an error naming the sparse path (2000 states are a 32 MB matrix).
pub const MAX_DENSE_JACOBIAN_STATES: usize = 2000;

/// How the rail's mass enters the time-domain equations (see the module
/// documentation for why there are two).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MassModel {
    /// HRZ diagonal lumping of the consistent mass: sparse analytic Jacobian.
    #[default]
    Lumped,
    /// The consistent mass through a banded Cholesky factorisation: no
    /// analytic Jacobian (explicit integrators only).
    Consistent,
}

/// Where the wheel starts and where the static reference `w_P` is taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelPlacement {
    /// Wheel position at `t = 0`, `x_0` \[m\] along the rail (in `(0, L)`).
    pub start: f64,
    /// Reference position of `w_P` \[m\] (TRACK.md 1.4: mid-span by default).
    pub reference: f64,
}

impl WheelPlacement {
    /// Both at the mid-span of the central bay of `track`
    /// ([`FlexibleTrack::central_midspan`]).
    #[must_use]
    pub fn central(track: &FlexibleTrack) -> Self {
        let x = track.central_midspan();
        Self {
            start: x,
            reference: x,
        }
    }
}

/// Where the modal formulation's basis comes from.
enum Basis {
    /// Computed for the plant, up to this cut-off \[Hz\].
    Cutoff(f64),
    /// Computed before, shared.
    Shared(Arc<ModalBasis>),
}

/// A device at one sleeper, with where its states live.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PlacedDevice {
    sleeper: usize,
    dof: usize,
    device: Device,
}

/// Every intermediate quantity of the contact at `(t, y)`.
#[derive(Debug, Clone, Copy, Default)]
struct ContactPoint {
    x_w: f64,
    xi: f64,
    shape: [f64; 4],
    slope: [f64; 4],
    dofs: [Option<usize>; 4],
    w_c: f64,
    dw_c: f64,
    /// The rail's velocity under the wheel `N(s)^T u` (without the
    /// convective term) \[m/s\].
    rail_velocity: f64,
    h: f64,
    dh: f64,
    zw: f64,
    /// Compression, normal and creep forces, creepages.
    contact: ContactState,
}

/// The banded Cholesky factor `L` of an SPD matrix (`A = L L^T`), rows
/// stored with `b + 1` entries each (`L[i][j]` for `j` in `i - b..=i`).
#[derive(Debug, Clone)]
struct BandCholesky {
    n: usize,
    b: usize,
    l: Vec<f64>,
}

impl BandCholesky {
    fn new(pattern: &SparsityPattern, values: &[f64]) -> Result<Self, ModelError> {
        let n = pattern.dim();
        let (lo, hi) = pattern.bandwidths();
        let b = lo.max(hi);
        let mut l = vec![0.0; n * (b + 1)];
        let at = |i: usize, j: usize| i * (b + 1) + (i - j);
        for i in 0..n {
            for j in i.saturating_sub(b)..=i {
                let mut s = pattern.position(i, j).map_or(0.0, |k| values[k]);
                for k in i.saturating_sub(b).max(j.saturating_sub(b))..j {
                    s -= l[at(i, k)] * l[at(j, k)];
                }
                if i == j {
                    if s.is_nan() || s <= 0.0 {
                        return Err(ModelError::LinearSolve {
                            what: "Cholesky factorisation of the mass matrix",
                            reason: format!("pivot {s} at row {i} is not positive"),
                        });
                    }
                    l[at(i, i)] = s.sqrt();
                } else {
                    l[at(i, j)] = s / l[at(j, j)];
                }
            }
        }
        Ok(Self { n, b, l })
    }

    /// Solves `A x = r` in place.
    fn solve(&self, r: &mut [f64]) {
        let b = self.b;
        let at = |i: usize, j: usize| i * (b + 1) + (i - j);
        for i in 0..self.n {
            let mut s = r[i];
            for k in i.saturating_sub(b)..i {
                s -= self.l[at(i, k)] * r[k];
            }
            r[i] = s / self.l[at(i, i)];
        }
        for i in (0..self.n).rev() {
            let mut s = r[i];
            for k in i + 1..(i + b + 1).min(self.n) {
                s -= self.l[at(k, i)] * r[k];
            }
            r[i] = s / self.l[at(i, i)];
        }
    }
}

/// The full FE wheelset/flexible-track plant (see the module documentation).
///
/// # Outputs
/// Through [`NamedSignals`]: the states (`w[12]`, `dz_s[3]`, `z_w`,
/// `i_act[3]`, ...; the modal formulation's `eta[k]`, `deta[k]`), then `T`
/// \[N\], `eps` [-], `xi` \[m\] (distance run, `v t`), `x_w` \[m\], `h` \[m\],
/// `dh` [m/s], `N` \[N\], `delta` \[m\], `T_c` \[N\], `s` [-], `w` \[N\]
/// (abrasion rate `-T eps`), `W` [J/m] (wear number `-T_c s`), `w_c` \[m\]
/// (rail deflection under the wheel), `dw_c` [m/s], `z_wheel` \[m\],
/// `contact_loss` (1 when N = 0), then for each device `F_act[j]` \[N\],
/// then `i_des[j]` \[A\], then `ddz_s[j]` [m/s^2] (its sensor: its
/// sleeper's acceleration).
#[derive(Debug, Clone)]
pub struct FlexiblePlant {
    track: FlexibleTrack,
    n: usize,
    /// The modal formulation's basis (None: the full FE formulation).
    modal: Option<Arc<ModalBasis>>,
    /// Track coordinates in the state: `n` nodal DOFs, or `m` modes.
    coords: usize,
    wheelset: RollingWheelset,
    placement: WheelPlacement,
    w_p: f64,
    stiffness: Vec<f64>,
    damping: Vec<f64>,
    mass_model: MassModel,
    inverse_mass: Vec<f64>,
    cholesky: Option<BandCholesky>,
    devices: Vec<PlacedDevice>,
    wheel0: usize,
    torsion0: usize,
    current0: usize,
    dim: usize,
    signals: SignalNames,
    /// The derived outputs after the states, from [`derived_outputs`].
    derived: Vec<DerivedOutput<ContactPoint>>,
    current_demands: Vec<f64>,
    control_law: Option<Arc<dyn ControlLaw>>,
}

/// The derived outputs after the states (before the per-device ones):
/// name, unit and value at the contact point, the contact's block (`N` to
/// `W`) shared with the lumped plant.
fn derived_outputs() -> Vec<DerivedOutput<ContactPoint>> {
    let head = [
        DerivedOutput::new("T", "N", |p: &ContactPoint| p.contact.t_dyn),
        DerivedOutput::new("eps", "-", |p| p.contact.eps),
        DerivedOutput::new("xi", "m", |p| p.xi),
        DerivedOutput::new("x_w", "m", |p| p.x_w),
        DerivedOutput::new("h", "m", |p| p.h),
        DerivedOutput::new("dh", "m/s", |p| p.dh),
    ];
    let tail = [
        DerivedOutput::new("w_c", "m", |p: &ContactPoint| p.w_c),
        DerivedOutput::new("dw_c", "m/s", |p| p.dw_c),
        DerivedOutput::new("z_wheel", "m", |p| p.zw),
        DerivedOutput::new("contact_loss", "-", |p| flag(p.contact.normal.lost)),
    ];
    head.into_iter()
        .chain(contact_outputs())
        .chain(tail)
        .collect()
}

impl AtContact for ContactPoint {
    fn contact_state(&self) -> &ContactState {
        &self.contact
    }
}

/// The per-device outputs after the derived ones, each a block of one
/// value per device: name, unit and the index of the value in the
/// device's evaluation `[F_act, i_des, ddz_s]`.
const DEVICE_OUTPUTS: [(&str, &str, usize); 3] =
    [("F_act", "N", 0), ("i_des", "A", 1), ("ddz_s", "m/s^2", 2)];

impl FlexiblePlant {
    /// Assembles the plant: the wheelset, contact, creep law, irregularity
    /// and speed of `spec` (its `track` is not used: `track` replaces it),
    /// the flexible track `track`, the wheel's placement, the mass model.
    ///
    /// # Errors
    /// [`ModelError`] naming the first offending parameter: those of the
    /// lumped plant, of [`FlexibleTrack::new`], `placement.start` /
    /// `placement.reference` off the rail's interior, or a mass matrix that
    /// is not positive definite.
    pub fn new(
        spec: &ModelSpec,
        track: &FlexibleTrackParams,
        placement: WheelPlacement,
        mass_model: MassModel,
    ) -> Result<Self, ModelError> {
        Self::build(spec, track, placement, mass_model, None)
    }

    /// The modal formulation (TRACK.md 1.6; [`ModalBasis`]): the same
    /// plant with the track's states replaced by the modal coordinates of
    /// its modes up to `cutoff` \[Hz\] for the mass model `mass_model`
    /// (the consistent mass is the FE physics; the lumped one gives the
    /// modal twin of [`new`](Self::new)'s default). The state is `[eta (m),
    /// deta (m), wheelset, torsion, device currents]`, named `eta[k]`,
    /// `deta[k]`; [`track_displacements`](Self::track_displacements) maps
    /// `eta` back to the nodal DOFs. The static reference `w_P` and the
    /// initial equilibrium are the truncated model's own (so a smooth rail
    /// at the reference starts at rest with `N = P`). No analytic Jacobian:
    /// implicit integrators difference the right-hand side (the system is
    /// small and, below `f_cut`, not stiff).
    ///
    /// # Errors
    /// As [`new`](Self::new), and [`ModalBasis::new`]'s (a cut-off below the
    /// lowest mode, a track too large for the dense decomposition).
    pub fn modal(
        spec: &ModelSpec,
        track: &FlexibleTrackParams,
        placement: WheelPlacement,
        mass_model: MassModel,
        cutoff: f64,
    ) -> Result<Self, ModelError> {
        let basis = Some(Basis::Cutoff(cutoff));
        Self::build(spec, track, placement, mass_model, basis)
    }

    /// The modal formulation on a basis computed before
    /// ([`modal_basis_shared`](Self::modal_basis_shared) of another plant
    /// on the same track and mass model): a study that runs many passages
    /// at other speeds and loads pays the eigen-decomposition once.
    ///
    /// # Errors
    /// As [`modal`](Self::modal); [`ModelError::Conflict`] if the basis
    /// does not span this track's degrees of freedom.
    pub fn modal_on(
        spec: &ModelSpec,
        track: &FlexibleTrackParams,
        placement: WheelPlacement,
        mass_model: MassModel,
        basis: Arc<ModalBasis>,
    ) -> Result<Self, ModelError> {
        let basis = Some(Basis::Shared(basis));
        Self::build(spec, track, placement, mass_model, basis)
    }

    fn build(
        spec: &ModelSpec,
        track: &FlexibleTrackParams,
        placement: WheelPlacement,
        mass_model: MassModel,
        basis: Option<Basis>,
    ) -> Result<Self, ModelError> {
        let wheelset = RollingWheelset::new(spec)?;
        let load = wheelset.load;
        let track = FlexibleTrack::new(track)?;
        let length = track.length();
        for (key, x) in [
            ("placement.start", placement.start),
            ("placement.reference", placement.reference),
        ] {
            if x.is_nan() || x <= 0.0 || x >= length {
                return Err(ModelError::OutOfRange {
                    key: key.into(),
                    value: x,
                    valid: "a position inside the rail, in (0, n_bays d) m",
                });
            }
        }
        let n = track.dofs().len();
        let stiffness = track.stiffness();
        let damping = track.damping();
        let pattern = track.pattern().clone();
        let mass = track.mass().to_vec();
        // HRZ: every diagonal term of the consistent element mass scaled by
        // m_r l / (M_11 + M_33); sleeper and ballast masses are diagonal already.
        let me = track.element().mass();
        let ml = track.element().section().mass_per_length * track.element().length();
        let hrz = ml / (me[0][0] + me[2][2]);
        let mut inverse_mass = vec![0.0; n];
        for (k, slot) in inverse_mass.iter_mut().enumerate() {
            let diag = pattern.position(k, k).map_or(0.0, |p| mass[p]);
            let rail = matches!(
                track.dofs().dof(k),
                Some(super::Dof::Deflection(_) | super::Dof::Rotation(_))
            );
            let m = if rail { hrz * diag } else { diag };
            if m.is_nan() || m <= 0.0 {
                return Err(ModelError::OutOfRange {
                    key: format!("mass of {}", track.dofs().names()[k]),
                    value: m,
                    valid: "a positive mass (every degree of freedom needs inertia)",
                });
            }
            *slot = 1.0 / m;
        }
        let modal = match basis {
            Some(Basis::Cutoff(f)) => {
                let lumped: Option<Vec<f64>> = (mass_model == MassModel::Lumped)
                    .then(|| inverse_mass.iter().map(|m| 1.0 / m).collect());
                Some(Arc::new(ModalBasis::new(&track, lumped.as_deref(), f)?))
            }
            Some(Basis::Shared(b)) => {
                if b.dof_count() != n {
                    return Err(ModelError::Conflict {
                        key: "modal basis".into(),
                        reason: "the basis was computed for a track with another number of DOFs",
                    });
                }
                Some(b)
            }
            None => None,
        };
        let cholesky = match (mass_model, &modal) {
            (MassModel::Consistent, None) => Some(BandCholesky::new(&pattern, &mass)?),
            _ => None,
        };
        let coords = modal.as_ref().map_or(n, |b| b.mode_count());
        let w_p = match &modal {
            None => track.static_point_load(placement.reference, -load)?.at_load,
            Some(b) => load * modal_static(b, &track, placement.reference)?.1,
        };
        let devices: Vec<PlacedDevice> = track
            .params()
            .devices
            .iter()
            .filter_map(|d| {
                track.dofs().sleeper(d.sleeper).map(|dof| PlacedDevice {
                    sleeper: d.sleeper,
                    dof,
                    device: d.device,
                })
            })
            .collect();
        let nv = wheelset.vertical.len();
        let nt = wheelset.torsional.len();
        let wheel0 = 2 * coords;
        let torsion0 = wheel0 + 2 * nv;
        let current0 = torsion0 + 2 * nt;
        let dim = current0 + devices.len();
        let mut state_names: Vec<String>;
        let mut output_units: Vec<&'static str> = Vec::with_capacity(dim);
        if modal.is_some() {
            state_names = (0..coords).map(|k| format!("eta[{k}]")).collect();
            state_names.extend((0..coords).map(|k| format!("deta[{k}]")));
            output_units.extend((0..coords).map(|_| "m kg^(1/2)"));
            output_units.extend((0..coords).map(|_| "m kg^(1/2)/s"));
        } else {
            state_names = track.dofs().names().to_vec();
            state_names.extend(track.dofs().names().iter().map(|s| format!("d{s}")));
            for rate in [false, true] {
                output_units.extend(track.dofs().dofs().iter().map(|dof| match (dof, rate) {
                    (super::Dof::Rotation(_), false) => "rad",
                    (super::Dof::Rotation(_), true) => "rad/s",
                    (_, false) => "m",
                    (_, true) => "m/s",
                }));
            }
        }
        wheelset.push_vertical_states(&mut state_names, &mut output_units);
        wheelset.push_torsional_states(&mut state_names, &mut output_units);
        for d in &devices {
            state_names.push(format!("i_act[{}]", d.sleeper));
            output_units.push("A");
        }
        let derived = derived_outputs();
        let mut signals = SignalNames::new(state_names, output_units, &derived)?;
        for (name, unit, _) in DEVICE_OUTPUTS {
            for d in &devices {
                signals.push_output(format!("{name}[{}]", d.sleeper), unit);
            }
        }
        let current_demands = vec![0.0; devices.len()];
        Ok(Self {
            track,
            n,
            modal,
            coords,
            wheelset,
            placement,
            w_p,
            stiffness,
            damping,
            mass_model,
            inverse_mass,
            cholesky,
            devices,
            wheel0,
            torsion0,
            current0,
            dim,
            signals,
            derived,
            current_demands,
            control_law: None,
        })
    }

    /// The plant with its rail irregularity tabulated over `[xi_lo,
    /// xi_hi]` (distance run \[m\]), as [`Plant::with_excitation_range`](crate::Plant::with_excitation_range)
    /// does for the lumped plant: a sum of harmonics is then interpolated
    /// from a table instead of summed at every right-hand side (outside the
    /// range it is still summed). The starting equilibrium uses the direct
    /// sum either way.
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] for a range that is empty or not finite.
    pub fn with_excitation_range(mut self, xi_lo: f64, xi_hi: f64) -> Result<Self, ModelError> {
        let irregularity = std::mem::replace(&mut self.wheelset.irregularity, Irregularity::Smooth);
        self.wheelset.irregularity = irregularity.with_table(xi_lo, xi_hi)?;
        Ok(self)
    }

    /// The plant with its rail irregularity tabulated for a run over the
    /// distance `[0, distance]` \[m\], plus [`TABLE_MARGIN`](crate::TABLE_MARGIN)
    /// on each side for the steps that evaluate a little past the ends.
    ///
    /// # Errors
    /// As [`with_excitation_range`](Self::with_excitation_range).
    pub fn tabulated_over(self, distance: f64) -> Result<Self, ModelError> {
        self.with_excitation_range(-crate::TABLE_MARGIN, distance + crate::TABLE_MARGIN)
    }

    /// The assembled track.
    #[must_use]
    pub fn track(&self) -> &FlexibleTrack {
        &self.track
    }

    /// Number of track degrees of freedom n (rail nodes, sleepers, ballast
    /// masses).
    #[must_use]
    pub fn track_dofs(&self) -> usize {
        self.n
    }

    /// Number of track coordinates in the state: `n` nodal DOFs in the full
    /// FE formulation, `m` modes in the modal one. The state begins with
    /// `2 x` this many track states (coordinates, then their rates).
    #[must_use]
    pub fn track_coordinates(&self) -> usize {
        self.coords
    }

    /// The modal basis, shared, to build further plants on with
    /// [`modal_on`](Self::modal_on); `None` for the full FE formulation.
    #[must_use]
    pub fn modal_basis_shared(&self) -> Option<Arc<ModalBasis>> {
        self.modal.clone()
    }

    /// The plant with its rail irregularity replaced by `irregularity`
    /// (the growth loop passes each update's rail profile this way, as
    /// [`Plant::with_irregularity`](crate::Plant::with_irregularity) does).
    #[must_use]
    pub fn with_irregularity(mut self, irregularity: Irregularity) -> Self {
        self.wheelset.irregularity = irregularity;
        self
    }

    /// The modal basis of the modal formulation ([`modal`](Self::modal));
    /// `None` for the full FE one.
    #[must_use]
    pub fn modal_basis(&self) -> Option<&ModalBasis> {
        self.modal.as_deref()
    }

    /// The nodal displacements `q` (length `n`, in [`DofMap`](super::DofMap)
    /// order: `w` \[m\], `theta` \[rad\], `z_s` \[m\], ...) of the state `y`:
    /// its first `n` entries in the full FE formulation, `Phi eta` in the
    /// modal one.
    ///
    /// # Errors
    /// [`ModelError::Length`] for a state of the wrong length.
    pub fn track_displacements(&self, y: &[f64]) -> Result<Vec<f64>, ModelError> {
        if y.len() != self.dim {
            return Err(ModelError::Length {
                what: "state",
                expected: self.dim,
                got: y.len(),
            });
        }
        let mut q = vec![0.0; self.n];
        match &self.modal {
            None => q.copy_from_slice(&y[..self.n]),
            Some(b) => b.physical(&y[..self.coords], &mut q),
        }
        Ok(q)
    }

    /// The value at track DOF `dof` of the field whose track coordinates
    /// are `coords` (a slice of the state: displacements or velocities).
    fn at_dof(&self, coords: &[f64], dof: usize) -> f64 {
        match &self.modal {
            None => coords[dof],
            Some(b) => b.at_dof(dof, coords),
        }
    }

    /// The mass model.
    #[must_use]
    pub fn mass_model(&self) -> MassModel {
        self.mass_model
    }

    /// Vehicle speed v [m/s].
    #[must_use]
    pub fn speed(&self) -> f64 {
        self.wheelset.speed
    }

    /// Static wheel load P \[N\].
    #[must_use]
    pub fn load(&self) -> f64 {
        self.wheelset.load
    }

    /// The wheel's start and reference positions.
    #[must_use]
    pub fn placement(&self) -> WheelPlacement {
        self.placement
    }

    /// The static rail deflection `w_P` \[m\] (negative: down) under the
    /// wheel load P at the reference position (TRACK.md 1.4).
    #[must_use]
    pub fn reference_deflection(&self) -> f64 {
        self.w_p
    }

    /// The wheel position `x_w = x_0 + v t` \[m\] at time `t` \[s\].
    #[must_use]
    pub fn wheel_position(&self, t: f64) -> f64 {
        self.placement.start + self.wheelset.speed * t
    }

    /// The sleepers that carry a device, in the order of their states.
    #[must_use]
    pub fn device_sleepers(&self) -> Vec<usize> {
        self.devices.iter().map(|d| d.sleeper).collect()
    }

    /// The held current demands i_des \[A\] of the devices, in the order of
    /// [`device_sleepers`](Self::device_sleepers) (as set, before a
    /// device's clamp to [0, i_max]).
    #[must_use]
    pub fn current_demands(&self) -> &[f64] {
        &self.current_demands
    }

    /// Sets the held current demand i_des \[A\] of the device at `sleeper`
    /// (used when its controller is external; clamped to [0, i_max]). It is
    /// an input: restart the integrator after changing it.
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] (key `sleeper`) if no device sits there.
    pub fn set_current_demand(&mut self, sleeper: usize, current: f64) -> Result<(), ModelError> {
        let k = self
            .devices
            .iter()
            .position(|d| d.sleeper == sleeper)
            .ok_or(ModelError::OutOfRange {
                key: "sleeper".into(),
                value: sleeper as f64,
                valid: "a sleeper that carries a device (see device_sleepers)",
            })?;
        self.current_demands[k] = if current.is_finite() { current } else { 0.0 };
        Ok(())
    }

    /// Replaces the law of every device by `law`, evaluated inside the
    /// right-hand side with each device's own sensor (its sleeper's
    /// displacement, velocity, acceleration); `None` goes back to the
    /// spec's laws. The law's slopes feed the analytic Jacobian.
    pub fn set_control_law(&mut self, law: Option<Arc<dyn ControlLaw>>) {
        self.control_law = law;
    }

    /// The times \[s\] in `(t0, t_end]` at which the wheel crosses a node:
    /// the stop times to give the integrator.
    #[must_use]
    pub fn stop_times(&self, t0: f64, t_end: f64) -> Vec<f64> {
        let nodes = self.track.element_count() + 1;
        (0..nodes)
            .map(|i| (self.track.node_position(i) - self.placement.start) / self.wheelset.speed)
            .filter(|&t| t > t0 && t <= t_end)
            .collect()
    }

    /// Element index and local coordinate under the wheel at `t` on `branch`.
    fn locate(&self, t: f64, branch: Branch) -> Result<(usize, f64), RhsError> {
        let x = self.wheel_position(t);
        let loc = self.track.element_at(x).ok_or_else(|| {
            RhsError::Failed(format!(
                "the wheel is off the rail at x_w = {x} m (the rail is {} m long)",
                self.track.length()
            ))
        })?;
        let l = self.track.element().length();
        if branch == Branch::Left && loc.element > 0 && loc.local <= 1e-9 * l {
            Ok((loc.element - 1, l))
        } else {
            Ok((loc.element, loc.local))
        }
    }

    /// The contact quantities at `(t, y)`; `frozen` evaluates the
    /// irregularity by its direct sum with `dh = 0` (the static problem).
    fn contact_point(
        &self,
        t: f64,
        y: &[f64],
        branch: Branch,
        frozen: bool,
    ) -> Result<ContactPoint, RhsError> {
        let (element, local) = self.locate(t, branch)?;
        let e = self.track.element();
        let shape = e.deflection_shape(local);
        let slope = e.deflection_shape_slope(local);
        let dofs = self.track.element_dofs(element);
        let (mut w_c, mut dw_c, mut rail_velocity) = (0.0, 0.0, 0.0);
        let (q, u) = (&y[..self.coords], &y[self.coords..2 * self.coords]);
        for a in 0..4 {
            if let Some(k) = dofs[a] {
                let (qk, uk) = (self.at_dof(q, k), self.at_dof(u, k));
                w_c += shape[a] * qk;
                dw_c += shape[a] * uk + self.wheelset.speed * slope[a] * qk;
                rail_velocity += shape[a] * uk;
            }
        }
        let xi = self.wheelset.speed * t;
        let (h, dh) = if frozen {
            (self.wheelset.irregularity.eval_reference(xi).0, 0.0)
        } else {
            let (h, dh) = self.wheelset.irregularity.eval(xi);
            (h, self.wheelset.speed * dh)
        };
        let (mut zw, mut dzw) = (0.0, 0.0);
        for (i, m) in self.wheelset.vertical.iter().enumerate() {
            zw += m.participation * y[self.wheel0 + 2 * i];
            dzw += m.participation * y[self.wheel0 + 2 * i + 1];
        }
        let mut dphi = 0.0;
        for (j, m) in self.wheelset.torsional.iter().enumerate() {
            dphi += m.participation * y[self.torsion0 + 2 * j + 1];
        }
        let rate = dw_c + dh - dzw;
        let residual = self
            .modal
            .as_ref()
            .map_or(0.0, |b| b.residual_compliance(element, &shape));
        let (normal, w_c) = if residual > 0.0 {
            self.corrected_normal_force(w_c - self.w_p + h - zw, rate, residual, w_c)
        } else {
            (
                self.wheelset
                    .contact
                    .normal_force(w_c - self.w_p + h - zw, rate),
                w_c,
            )
        };
        let delta = w_c - self.w_p + h - zw;
        let contact = self.wheelset.contact_state(delta, normal, dphi);
        Ok(ContactPoint {
            x_w: self.wheel_position(t),
            xi,
            shape,
            slope,
            dofs,
            w_c,
            dw_c,
            rail_velocity,
            h,
            dh,
            zw,
            contact,
        })
    }

    /// The normal force with the modal formulation's static correction
    /// ([`ModalBasis`]'s module documentation): `N = law(delta_m - c_r N,
    /// rate)`, `delta_m` the compression with the modal deflection alone,
    /// solved for `N` by Newton's method (one step for the linear law; the
    /// law is monotone in the compression, so the iteration cannot leave
    /// `N >= 0`). Returns the law's value at the root and the corrected
    /// rail deflection under the wheel `w_c - c_r N`.
    fn corrected_normal_force(
        &self,
        delta_modal: f64,
        rate: f64,
        residual: f64,
        w_modal: f64,
    ) -> (NormalForce, f64) {
        let mut force = self.wheelset.contact.normal_force(delta_modal, rate).force;
        let mut normal = self
            .wheelset
            .contact
            .normal_force(delta_modal - residual * force, rate);
        for _ in 0..50 {
            let f = force - normal.force;
            let step = f / (1.0 + residual * normal.d_compression);
            force = (force - step).max(0.0);
            normal = self
                .wheelset
                .contact
                .normal_force(delta_modal - residual * force, rate);
            if (force - normal.force).abs() <= 1e-13 * self.wheelset.load {
                break;
            }
        }
        (normal, w_modal - residual * normal.force)
    }

    /// The demand of device `k` from its sensor: its sleeper's
    /// displacement `z`, velocity `dz`, acceleration `a`, and its current `i`.
    #[allow(clippy::too_many_arguments)]
    fn demand(&self, k: usize, t: f64, x: f64, z: f64, dz: f64, a: f64, i: f64) -> CurrentDemand {
        let d = &self.devices[k];
        match &self.control_law {
            Some(law) => {
                let demand = law.demand(&ControlInput {
                    time: t,
                    position: x,
                    track_displacement: z,
                    track_velocity: dz,
                    track_acceleration: a,
                    current: i,
                    device: d.device,
                });
                let clamped = demand.current.clamp(0.0, d.device.current_max);
                if clamped != demand.current || !clamped.is_finite() {
                    CurrentDemand {
                        current: if clamped.is_finite() { clamped } else { 0.0 },
                        ..CurrentDemand::default()
                    }
                } else {
                    demand
                }
            }
            None => d.device.demand(a, dz, self.current_demands[k]),
        }
    }

    /// The right-hand side; also returns the contact point and, when
    /// `extra` is given, pushes each device's `[F_act, i_des, ddz_s]` to it.
    fn evaluate(
        &self,
        t: f64,
        y: &[f64],
        dydt: &mut [f64],
        branch: Branch,
        mut extra: Option<&mut Vec<[f64; 3]>>,
    ) -> Result<ContactPoint, RhsError> {
        if y.len() != self.dim || dydt.len() != self.dim {
            return Err(RhsError::Failed(format!(
                "state of length {} (expected {})",
                y.len(),
                self.dim
            )));
        }
        let p = self.contact_point(t, y, branch, false)?;
        let n = self.coords;
        let (q, rest) = y.split_at(n);
        let u = &rest[..n];
        let (dq, drest) = dydt.split_at_mut(n);
        dq.copy_from_slice(u);
        let g = &mut drest[..n];
        match &self.modal {
            None => self.fe_accelerations(&p, y, q, u, g),
            Some(basis) => self.modal_accelerations(basis, &p, y, q, u, g),
        }
        // Wheelset and torsion as in the lumped plant.
        let contact_force = p.contact.normal.force - self.wheelset.load;
        for (i, m) in self.wheelset.vertical.iter().enumerate() {
            let k = self.wheel0 + 2 * i;
            let (z, v) = (y[k], y[k + 1]);
            dydt[k] = v;
            dydt[k + 1] =
                (m.participation * contact_force - m.damping * v - m.stiffness * z) / m.mass;
        }
        let torque = -self.wheelset.radius * p.contact.t_dyn;
        for (j, m) in self.wheelset.torsional.iter().enumerate() {
            let k = self.torsion0 + 2 * j;
            let (theta, omega) = (y[k], y[k + 1]);
            dydt[k] = omega;
            dydt[k + 1] =
                (m.participation * torque - m.damping * omega - m.stiffness * theta) / m.mass;
        }
        let x = p.x_w;
        for (j, d) in self.devices.iter().enumerate() {
            let a = self.at_dof(&dydt[n..2 * n], d.dof);
            let i = y[self.current0 + j];
            let (z, dz) = (
                self.at_dof(&y[..n], d.dof),
                self.at_dof(&y[n..2 * n], d.dof),
            );
            let demand = self.demand(j, t, x, z, dz, a, i);
            dydt[self.current0 + j] = (demand.current - i) / d.device.time_constant;
            if let Some(e) = extra.as_deref_mut() {
                e.push([self.device_force(j, y), demand.current, a]);
            }
        }
        Ok(p)
    }

    /// The force `F_act = b(i) dz_s` \[N\] of device `j` at the state `y`
    /// (its damping at its current times its sleeper's velocity).
    fn device_force(&self, j: usize, y: &[f64]) -> f64 {
        let d = &self.devices[j];
        let (b, _) = d.device.damping(y[self.current0 + j]);
        b * self.at_dof(&y[self.coords..2 * self.coords], d.dof)
    }

    /// The track's accelerations `u' = M^-1 g` of the full FE formulation
    /// into `g`.
    fn fe_accelerations(&self, p: &ContactPoint, y: &[f64], q: &[f64], u: &[f64], g: &mut [f64]) {
        g.iter_mut().for_each(|v| *v = 0.0);
        let pattern = self.track.pattern();
        let starts = pattern.col_starts();
        let rows = pattern.row_indices();
        for c in 0..self.n {
            let (qc, uc) = (q[c], u[c]);
            for k in starts[c]..starts[c + 1] {
                g[rows[k]] -= self.stiffness[k] * qc + self.damping[k] * uc;
            }
        }
        for a in 0..4 {
            if let Some(k) = p.dofs[a] {
                g[k] -= p.contact.normal.force * p.shape[a];
            }
        }
        for (j, d) in self.devices.iter().enumerate() {
            g[d.dof] -= self.device_force(j, y);
        }
        match &self.cholesky {
            Some(ch) => ch.solve(g),
            None => g
                .iter_mut()
                .zip(&self.inverse_mass)
                .for_each(|(v, m)| *v *= m),
        }
    }

    /// The modal accelerations `eta'' = -Lambda eta - D eta' + Phi^T f` into
    /// `g` (mass-normalised modes), `f` the contact's consistent nodal loads
    /// and the devices' forces.
    #[allow(clippy::too_many_arguments)]
    fn modal_accelerations(
        &self,
        basis: &ModalBasis,
        p: &ContactPoint,
        y: &[f64],
        eta: &[f64],
        deta: &[f64],
        g: &mut [f64],
    ) {
        let m = self.coords;
        let d = basis.damping();
        let lambda = basis.omega_squared();
        for a in 0..m {
            g[a] = -lambda[a] * eta[a] - super::modal::dot(&d[a * m..(a + 1) * m], deta);
        }
        for a in 0..4 {
            if let Some(k) = p.dofs[a] {
                let f = -p.contact.normal.force * p.shape[a];
                g.iter_mut()
                    .zip(basis.shape_row(k))
                    .for_each(|(v, phi)| *v += f * phi);
            }
        }
        for (j, dev) in self.devices.iter().enumerate() {
            let f = self.device_force(j, y);
            g.iter_mut()
                .zip(basis.shape_row(dev.dof))
                .for_each(|(v, phi)| *v -= f * phi);
        }
    }

    /// Emits every Jacobian entry `(row, column, value)` of the lumped
    /// formulation at `(t, y)`; the set of positions depends only on the
    /// element under the wheel (values may be zero).
    fn jacobian_entries(
        &self,
        t: f64,
        y: &[f64],
        emit: &mut impl FnMut(usize, usize, f64),
    ) -> Result<(), RhsError> {
        let p = self.contact_point(t, y, Branch::Right, false)?;
        let n = self.n;
        let (qo, uo) = (0, n);
        let inv = &self.inverse_mass;
        for k in 0..n {
            emit(qo + k, uo + k, 1.0);
        }
        let pattern = self.track.pattern();
        let starts = pattern.col_starts();
        let rows = pattern.row_indices();
        for c in 0..n {
            for k in starts[c]..starts[c + 1] {
                let r = rows[k];
                emit(uo + r, qo + c, -self.stiffness[k] * inv[r]);
                emit(uo + r, uo + c, -self.damping[k] * inv[r]);
            }
        }
        // dN/dy as (column, value) pairs.
        let nd = p.contact.normal.d_compression;
        let nr = p.contact.normal.d_rate;
        let mut dn: Vec<(usize, f64)> = Vec::with_capacity(8 + 2 * self.wheelset.vertical.len());
        for b in 0..4 {
            if let Some(c) = p.dofs[b] {
                dn.push((
                    qo + c,
                    nd * p.shape[b] + nr * self.wheelset.speed * p.slope[b],
                ));
                dn.push((uo + c, nr * p.shape[b]));
            }
        }
        for (k, m) in self.wheelset.vertical.iter().enumerate() {
            dn.push((self.wheel0 + 2 * k, -m.participation * nd));
            dn.push((self.wheel0 + 2 * k + 1, -m.participation * nr));
        }
        for a in 0..4 {
            if let Some(r) = p.dofs[a] {
                for &(c, v) in &dn {
                    emit(uo + r, c, -p.shape[a] * inv[r] * v);
                }
            }
        }
        for (j, d) in self.devices.iter().enumerate() {
            let i = y[self.current0 + j];
            let (b, slope) = d.device.damping(i);
            emit(uo + d.dof, uo + d.dof, -b * inv[d.dof]);
            emit(
                uo + d.dof,
                self.current0 + j,
                -slope * y[uo + d.dof] * inv[d.dof],
            );
        }
        for (i, m) in self.wheelset.vertical.iter().enumerate() {
            let k = self.wheel0 + 2 * i;
            emit(k, k + 1, 1.0);
            emit(k + 1, k, -m.stiffness / m.mass);
            emit(k + 1, k + 1, -m.damping / m.mass);
            let c = m.participation / m.mass;
            for &(col, v) in &dn {
                emit(k + 1, col, c * v);
            }
        }
        let fs = p.contact.creep.d_creepage;
        let fn_ = p.contact.creep.d_normal;
        for (j, m) in self.wheelset.torsional.iter().enumerate() {
            let k = self.torsion0 + 2 * j;
            emit(k, k + 1, 1.0);
            emit(k + 1, k, -m.stiffness / m.mass);
            emit(k + 1, k + 1, -m.damping / m.mass);
            let c = m.participation * self.wheelset.radius / m.mass;
            for (jl, ml) in self.wheelset.torsional.iter().enumerate() {
                emit(
                    k + 1,
                    self.torsion0 + 2 * jl + 1,
                    -c * fs * self.wheelset.radius * ml.participation / self.wheelset.speed,
                );
            }
            for &(col, v) in &dn {
                emit(k + 1, col, c * fn_ * v);
            }
        }
        // Device currents: (i_des(a_s, dz_s) - i) / tau, a_s the sleeper's
        // acceleration (row uo + s of the Jacobian; K and C are symmetric,
        // so that row's entries are column s's).
        if !self.devices.is_empty() {
            let mut dydt = vec![0.0; self.dim];
            self.evaluate(t, y, &mut dydt, Branch::Right, None)?;
            for (j, d) in self.devices.iter().enumerate() {
                let s = d.dof;
                let i = y[self.current0 + j];
                let demand = self.demand(j, t, p.x_w, y[s], y[uo + s], dydt[uo + s], i);
                let tau = d.device.time_constant;
                let row = self.current0 + j;
                let ga = demand.d_acceleration / tau;
                for k in starts[s]..starts[s + 1] {
                    let r = rows[k];
                    emit(row, qo + r, -ga * self.stiffness[k] * inv[s]);
                    emit(row, uo + r, -ga * self.damping[k] * inv[s]);
                }
                let (b, slope) = d.device.damping(i);
                emit(row, uo + s, -ga * b * inv[s] + demand.d_velocity / tau);
                emit(row, row, -ga * slope * y[uo + s] * inv[s] - 1.0 / tau);
            }
        }
        Ok(())
    }

    /// The static equilibrium with the wheel at its start position (`t =
    /// 0`): velocities zero, the track deflected by the normal force `N`
    /// through one sparse LU solve of `K q = -N(s_0)` (scaled by `N`), the
    /// wheelset's modes at their static compression, `N` the root of the
    /// contact law (a scalar Newton iteration; exact in one step for the
    /// linear law), the torsional modes under the static creep torque, the
    /// devices at their steady demand. With a smooth rail at the reference
    /// position it gives `N = P` and `w_c = w_P`. It is the static problem:
    /// with the wheel moving, the contact damper also sees `v w'(x_w)`
    /// (nonzero where the rail's slope is, e.g. the shear kink under the
    /// load), a force `b_c v w'` that the static state does not balance
    /// (~0.1 N for TRACK.md's track at 15 m/s).
    ///
    /// # Errors
    /// [`ModelError::LinearSolve`] if `K` is singular.
    pub fn equilibrium(&self) -> Result<Vec<f64>, ModelError> {
        let x0 = self.placement.start;
        let (unit, w1) = match &self.modal {
            None => {
                let unit = self.unit_deflection(x0)?;
                let w1 = self.track.deflection_at(&unit, x0).unwrap_or(0.0);
                (unit, w1)
            }
            Some(b) => modal_static(b, &self.track, x0)?,
        };
        let h = self.wheelset.irregularity.eval_reference(0.0).0;
        let free = self
            .wheelset
            .vertical
            .iter()
            .position(|m| m.stiffness <= 0.0 && m.participation != 0.0);
        let compliance: f64 = self
            .wheelset
            .vertical
            .iter()
            .filter(|m| m.stiffness > 0.0)
            .map(|m| m.participation * m.participation / m.stiffness)
            .sum();
        let mut y = vec![0.0; self.dim];
        let force = if let Some(i) = free {
            // A free mode (no stiffness to the vehicle): the wheel settles
            // where N = P, the compression of the static load.
            let m = &self.wheelset.vertical[i];
            y[self.wheel0 + 2 * i] = (self.wheelset.load * w1 - self.w_p + h) / m.participation;
            self.wheelset.load
        } else {
            let mut force = self.wheelset.load;
            for _ in 0..50 {
                let delta = force * w1 - self.w_p + h - (force - self.wheelset.load) * compliance;
                let nf = self.wheelset.contact.normal_force(delta, 0.0);
                let r = nf.force - force;
                let dr = nf.d_compression * (w1 - compliance) - 1.0;
                let step = r / dr;
                force = (force - step).max(0.0);
                if step.abs() <= 1e-14 * self.wheelset.load {
                    break;
                }
            }
            for (i, m) in self.wheelset.vertical.iter().enumerate() {
                if m.stiffness > 0.0 {
                    y[self.wheel0 + 2 * i] =
                        m.participation * (force - self.wheelset.load) / m.stiffness;
                }
            }
            force
        };
        for (k, v) in unit.iter().enumerate() {
            y[k] = force * v;
        }
        let creep = self.wheelset.creep.force(self.wheelset.eps0, force);
        let torque = -self.wheelset.radius * (-creep.force + self.wheelset.preload_force);
        for (j, m) in self.wheelset.torsional.iter().enumerate() {
            if m.stiffness > 0.0 {
                y[self.torsion0 + 2 * j] = m.participation * torque / m.stiffness;
            }
        }
        for (j, d) in self.devices.iter().enumerate() {
            let z = self.at_dof(&y[..self.coords], d.dof);
            let demand = self.demand(j, 0.0, x0, z, 0.0, 0.0, 0.0);
            y[self.current0 + j] = demand.current;
        }
        Ok(y)
    }

    /// The static deflection under a unit downward force at `x` \[m/N\]:
    /// one sparse LU solve of `K q = -N(s)` plus one step of iterative
    /// refinement (the LU's residual is ~1e-8 of the internal forces, the
    /// shear and bending terms of the element differ by orders of
    /// magnitude; after refinement it is at round-off, so the initial state
    /// is at rest to ~1e-12).
    fn unit_deflection(&self, x: f64) -> Result<Vec<f64>, ModelError> {
        let mut lu = super::SparseLu::<f64>::analyse(self.track.pattern())?;
        lu.factor(&self.stiffness)?;
        let mut load = vec![0.0; self.n];
        for (k, f) in self.track.point_load(x, -1.0)? {
            load[k] += f;
        }
        let mut q = load.clone();
        lu.solve_in_place(&mut q)?;
        let mut kq = vec![0.0; self.n];
        super::multiply(self.track.pattern(), &self.stiffness, &q, &mut kq);
        let mut r: Vec<f64> = load.iter().zip(&kq).map(|(a, b)| a - b).collect();
        lu.solve_in_place(&mut r)?;
        q.iter_mut().zip(&r).for_each(|(a, b)| *a += b);
        Ok(q)
    }

    /// All outputs at `(t, y)` into `out` (length [`output_names`](Self::output_names)).
    ///
    /// # Errors
    /// [`ModelError::Length`] for slices of the wrong length;
    /// the wheel off the rail as
    /// [`ModelError::OutOfRange`] with key `x_w`.
    pub fn outputs(&self, t: f64, y: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        if y.len() != self.dim {
            return Err(ModelError::Length {
                what: "state",
                expected: self.dim,
                got: y.len(),
            });
        }
        self.signals.check_output_buffer(out)?;
        let mut dydt = vec![0.0; self.dim];
        let mut extra = Vec::with_capacity(self.devices.len());
        let p = self
            .evaluate(t, y, &mut dydt, Branch::Right, Some(&mut extra))
            .map_err(|_| self.off_rail(t))?;
        let (states, rest) = out.split_at_mut(self.dim);
        states.copy_from_slice(y);
        let (derived, per_device) = rest.split_at_mut(self.derived.len());
        for (o, output) in derived.iter_mut().zip(&self.derived) {
            *o = (output.value)(&p);
        }
        for (block, (_, _, k)) in per_device
            .chunks_mut(self.devices.len().max(1))
            .zip(DEVICE_OUTPUTS)
        {
            for (o, e) in block.iter_mut().zip(&extra) {
                *o = e[k];
            }
        }
        Ok(())
    }

    /// Typical magnitude of each state, to scale absolute tolerances with:
    /// the track's displacements (rail deflection, sleeper and ballast mass)
    /// and the wheelset's modes `|w_P|`, the static rail deflection under P
    /// \[m\]; the rail's rotations `|w_P| / d` \[rad\] (the deflection
    /// changes over about a bay); velocities those times `2 pi 500 Hz`; the
    /// torsional states as in [`Plant::state_scales`](crate::Plant::state_scales)
    /// (the rate whose creepage equals the pre-load's, `eps0 v / r`
    /// \[rad/s\], angles that over `2 pi f`); device currents `i_max` \[A\].
    #[must_use]
    pub fn state_scales(&self) -> Vec<f64> {
        let two_pi = 2.0 * std::f64::consts::PI;
        let z = self.w_p.abs().max(f64::MIN_POSITIVE);
        let rot = z / self.track.params().sleeper_spacing;
        let omega = two_pi * 500.0;
        let mut scales = vec![0.0; self.dim];
        match &self.modal {
            None => {
                for k in 0..self.n {
                    let s = match self.track.dofs().dof(k) {
                        Some(super::Dof::Rotation(_)) => rot,
                        _ => z,
                    };
                    scales[k] = s;
                    scales[self.n + k] = s * omega;
                }
            }
            Some(b) => {
                // The amplitude of mode k at which some DOF reaches its
                // nodal scale (|w_P| for a deflection, |w_P| / d for a
                // rotation): a mode that is mostly rotation is held to the
                // rotations' tolerance, not to its small deflections'.
                let m = self.coords;
                let mut peak = vec![0.0_f64; m];
                for (i, dof) in self.track.dofs().dofs().iter().enumerate() {
                    let nodal = match dof {
                        super::Dof::Rotation(_) => rot,
                        _ => z,
                    };
                    for (p, phi) in peak.iter_mut().zip(b.shape_row(i)) {
                        *p = p.max(phi.abs() / nodal);
                    }
                }
                for k in 0..m {
                    let s = 1.0 / peak[k].max(f64::MIN_POSITIVE);
                    scales[k] = s;
                    scales[m + k] = s * omega;
                }
            }
        }
        for i in 0..self.wheelset.vertical.len() {
            scales[self.wheel0 + 2 * i] = z;
            scales[self.wheel0 + 2 * i + 1] = z * omega;
        }
        for (j, (angle, rate)) in self.wheelset.torsional_scales().enumerate() {
            scales[self.torsion0 + 2 * j] = angle;
            scales[self.torsion0 + 2 * j + 1] = rate;
        }
        for (j, d) in self.devices.iter().enumerate() {
            scales[self.current0 + j] = d.device.current_max;
        }
        scales
    }

    /// The track's energy and the powers acting on it at `(t, y)`: the
    /// terms of `d/dt (1/2 u^T M u + 1/2 q^T K q) = -u^T C u - N N(s)^T u -
    /// sum_j F_act,j u_sj` (the track's equation of motion multiplied by
    /// `u`), with `M` the plant's own mass model (lumped or consistent); in
    /// the modal formulation the same terms in modal coordinates
    /// (`1/2 |eta'|^2`, `1/2 eta^T Lambda eta`, `eta'^T D eta'`). A run's
    /// energy balance integrates them over time.
    ///
    /// # Errors
    /// [`ModelError::Length`] for a state of the wrong length; the wheel off
    /// the rail as [`ModelError::OutOfRange`] with key `x_w`.
    pub fn track_power(&self, t: f64, y: &[f64]) -> Result<TrackPower, ModelError> {
        if y.len() != self.dim {
            return Err(ModelError::Length {
                what: "state",
                expected: self.dim,
                got: y.len(),
            });
        }
        let n = self.coords;
        let (q, u) = (&y[..n], &y[n..2 * n]);
        let (kinetic, strain, dissipation) = match &self.modal {
            None => self.nodal_energies(q, u),
            Some(b) => modal_energies(b, q, u),
        };
        let p = self
            .contact_point(t, y, Branch::Right, false)
            .map_err(|_| self.off_rail(t))?;
        let devices: f64 = self
            .devices
            .iter()
            .enumerate()
            .map(|(j, d)| {
                let (b, _) = d.device.damping(y[self.current0 + j]);
                let v = self.at_dof(u, d.dof);
                b * v * v
            })
            .sum();
        Ok(TrackPower {
            kinetic,
            strain,
            dissipation,
            contact: -p.contact.normal.force * p.rail_velocity,
            devices,
        })
    }

    /// The full FE formulation's `1/2 u^T M u`, `1/2 q^T K q`, `u^T C u`
    /// with the plant's mass model.
    fn nodal_energies(&self, q: &[f64], u: &[f64]) -> (f64, f64, f64) {
        let n = self.n;
        let pattern = self.track.pattern();
        let mut kq = vec![0.0; n];
        super::multiply(pattern, &self.stiffness, q, &mut kq);
        let mut cu = vec![0.0; n];
        super::multiply(pattern, &self.damping, u, &mut cu);
        let kinetic = match self.mass_model {
            MassModel::Lumped => {
                0.5 * u
                    .iter()
                    .zip(&self.inverse_mass)
                    .map(|(v, m)| v * v / m)
                    .sum::<f64>()
            }
            MassModel::Consistent => {
                let mut mu = vec![0.0; n];
                super::multiply(pattern, self.track.mass(), u, &mut mu);
                0.5 * dot(u, &mu)
            }
        };
        (kinetic, 0.5 * dot(q, &kq), dot(u, &cu))
    }

    /// The error for a wheel off the rail at `t` \[s\].
    fn off_rail(&self, t: f64) -> ModelError {
        ModelError::OutOfRange {
            key: "x_w".into(),
            value: self.wheel_position(t),
            valid: "a wheel position on the rail, in [0, n_bays d] m",
        }
    }

    /// Whether the analytic (sparse) Jacobian exists: the full FE
    /// formulation with the lumped mass.
    fn analytic_jacobian(&self) -> bool {
        self.mass_model == MassModel::Lumped && self.modal.is_none()
    }

    /// The element under the wheel at `t` \[s\] (the Jacobian pattern's key).
    ///
    /// # Errors
    /// [`RhsError::Failed`] if the wheel is off the rail.
    pub fn element_under_wheel(&self, t: f64) -> Result<usize, RhsError> {
        self.locate(t, Branch::Right).map(|(e, _)| e)
    }

    fn pattern_for(&self, t: f64, y: &[f64]) -> Result<SparsityPattern, RhsError> {
        let mut entries = Vec::new();
        self.jacobian_entries(t, y, &mut |r, c, _| entries.push((r, c)))?;
        SparsityPattern::from_entries(self.dim, &entries)
            .map_err(|e| RhsError::Failed(format!("Jacobian pattern: {e}")))
    }

    /// The pattern of the Jacobian at `t`: the track's, the contact block
    /// of the element under the wheel, wheelset and device rows/columns.
    fn pattern_at(&self, t: f64) -> Result<SparsityPattern, RhsError> {
        // Positions do not depend on the state; devices at zero current.
        let y = vec![0.0; self.dim];
        self.pattern_for(t, &y)
    }
}

/// The flexible track's energy and the powers on it at one instant
/// ([`FlexiblePlant::track_power`]): `d(kinetic + strain)/dt = contact -
/// dissipation - devices`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackPower {
    /// Kinetic energy of the track `1/2 u^T M u` \[J\].
    pub kinetic: f64,
    /// Strain energy of rail, pads and ballast `1/2 q^T K q` \[J\] (zero in
    /// the unloaded position).
    pub strain: f64,
    /// Power dissipated by the pads', ballast's (and rail's) viscous
    /// damping `u^T C u` \[W\] (>= 0).
    pub dissipation: f64,
    /// Power of the wheel's normal force on the rail `-N N(s)^T u` \[W\]
    /// (the force acts downward on the rail through the shape functions).
    pub contact: f64,
    /// Power taken out by the semi-active devices `sum_j F_act,j u_sj` \[W\] (>= 0).
    pub devices: f64,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The modal formulation's kinetic `1/2 |eta'|^2`, strain `1/2 eta^T
/// Lambda eta` and dissipated power `eta'^T D eta'`.
fn modal_energies(basis: &ModalBasis, eta: &[f64], deta: &[f64]) -> (f64, f64, f64) {
    let m = eta.len();
    let d = basis.damping();
    let lambda = basis.omega_squared();
    let mut strain = 0.0;
    let mut dissipation = 0.0;
    for a in 0..m {
        strain += 0.5 * lambda[a] * eta[a] * eta[a];
        dissipation += deta[a] * super::modal::dot(&d[a * m..(a + 1) * m], deta);
    }
    (0.5 * dot(deta, deta), strain, dissipation)
}

/// The modal model's static response to a unit downward force at `x`
/// \[m\]: the modal coordinates `eta = Lambda^-1 Phi^T f` \[m kg^(1/2) / N\]
/// and the deflection there \[m/N\] (negative), the modes' plus the
/// static correction's `-c_r(x)`.
fn modal_static(
    basis: &ModalBasis,
    track: &FlexibleTrack,
    x: f64,
) -> Result<(Vec<f64>, f64), ModelError> {
    let mut eta = vec![0.0; basis.mode_count()];
    for (k, f) in track.point_load(x, -1.0)? {
        eta.iter_mut()
            .zip(basis.shape_row(k))
            .for_each(|(e, phi)| *e += f * phi);
    }
    eta.iter_mut()
        .zip(basis.omega_squared())
        .for_each(|(e, l)| *e /= l);
    let (w, residual) = modal_deflection(basis, track, &eta, x)?;
    Ok((eta, w - residual))
}

/// The rail deflection at `x` \[m\] of the modal coordinates `eta`,
/// interpolated with the element's shape functions, and the residual
/// compliance `c_r(x)` \[m/N\] there.
fn modal_deflection(
    basis: &ModalBasis,
    track: &FlexibleTrack,
    eta: &[f64],
    x: f64,
) -> Result<(f64, f64), ModelError> {
    let loc = track.element_at(x).ok_or(ModelError::OutOfRange {
        key: "x".into(),
        value: x,
        valid: "a position on the rail, in [0, n_bays d] m",
    })?;
    let shape = track.element().deflection_shape(loc.local);
    let dofs = track.element_dofs(loc.element);
    let w = shape
        .iter()
        .zip(dofs)
        .filter_map(|(s, k)| k.map(|k| s * basis.at_dof(k, eta)))
        .sum();
    Ok((w, basis.residual_compliance(loc.element, &shape)))
}

impl NamedSignals for FlexiblePlant {
    fn signal_names(&self) -> &SignalNames {
        &self.signals
    }
}

impl OdeSystem for FlexiblePlant {
    fn dim(&self) -> usize {
        self.dim
    }

    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        self.evaluate(t, y, dydt, Branch::Right, None).map(|_| ())
    }

    fn rhs_left(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        self.evaluate(t, y, dydt, Branch::Left, None).map(|_| ())
    }

    fn has_jacobian(&self) -> bool {
        self.analytic_jacobian()
    }

    /// The dense Jacobian (lumped mass only), refused above
    /// [`MAX_DENSE_JACOBIAN_STATES`] states: use the sparse path.
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut [f64]) -> Result<(), RhsError> {
        if !self.analytic_jacobian() {
            return Err(RhsError::NoJacobian);
        }
        if self.dim > MAX_DENSE_JACOBIAN_STATES {
            return Err(RhsError::Failed(format!(
                "the flexible plant has {} states, above the {} of a dense Jacobian: \
                 use an integrator with the sparse Jacobian (jacobian_pattern / sparse_jacobian)",
                self.dim, MAX_DENSE_JACOBIAN_STATES
            )));
        }
        let n = self.dim;
        if jac.len() != n * n {
            return Err(RhsError::Failed(format!(
                "Jacobian buffer of length {} (expected {})",
                jac.len(),
                n * n
            )));
        }
        jac.fill(0.0);
        self.jacobian_entries(t, y, &mut |r, c, v| jac[r + c * n] += v)
    }

    fn jacobian_pattern_key(&self, t: f64) -> u64 {
        self.element_under_wheel(t).map_or(u64::MAX, |e| e as u64)
    }

    fn jacobian_pattern(&self, t: f64) -> Option<SparsityPattern> {
        if !self.analytic_jacobian() {
            return None;
        }
        self.pattern_at(t).ok()
    }

    fn has_sparse_jacobian(&self) -> bool {
        self.analytic_jacobian()
    }

    fn sparse_jacobian(&self, t: f64, y: &[f64], values: &mut [f64]) -> Result<(), RhsError> {
        if !self.analytic_jacobian() {
            return Err(RhsError::NoJacobian);
        }
        let pattern = self.pattern_at(t)?;
        if values.len() != pattern.nnz() {
            return Err(RhsError::Failed(format!(
                "sparse Jacobian values of length {} (the pattern at t = {t} s has {})",
                values.len(),
                pattern.nnz()
            )));
        }
        values.fill(0.0);
        let mut missing = None;
        self.jacobian_entries(t, y, &mut |r, c, v| match pattern.position(r, c) {
            Some(k) => values[k] += v,
            None => missing = Some((r, c)),
        })?;
        match missing {
            Some((r, c)) => Err(RhsError::Failed(format!(
                "Jacobian entry ({r}, {c}) outside the pattern"
            ))),
            None => Ok(()),
        }
    }
}
