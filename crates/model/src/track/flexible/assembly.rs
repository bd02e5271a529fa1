//! The flexible track's finite-element model: degrees of freedom, sparse
//! global matrices, and what a moving wheel needs from them.
//!
//! # For the engineer building the moving contact on this
//!
//! **Geometry.** The rail runs from `x = 0` to `L = n_bays d`. It has
//! `n_el = n_bays ne` identical elements of length `l = d / ne`; node `i`
//! (`0..=n_el`) sits at [`FlexibleTrack::node_position`]`(i)`, and sleeper
//! `j` (`1..=n_bays - 1`, the interior ones) under node `i = j ne` at
//! `x_j = j d` ([`FlexibleTrack::sleeper_position`]; exactly `j d` in
//! floating point). Element `e` spans nodes `e` and `e + 1`.
//!
//! **Degrees of freedom** ([`DofMap`]). Ordered along the track, node by
//! node: `w[i]` (rail deflection \[m\], up), `theta[i]` (section rotation
//! \[rad\]), and after a sleeper's node its sleeper `z_s[j]` \[m\] (and the
//! ballast mass `z_b[j]` \[m\] if there is a ballast mass layer). Clamped ends
//! have no `w`/`theta` at nodes 0 and `n_el` (eliminated); pinned ends keep
//! `theta` there. The matrices are therefore banded (bandwidth 4 or 5).
//! [`DofMap::deflection`], [`DofMap::rotation`], [`DofMap::sleeper`] and
//! [`DofMap::index_of`]`("w[12]")` give indices.
//!
//! **Matrices.** `M q'' + C q' + K q = f` with `M`, `K`, `C` sparse on one
//! shared [`SparsityPattern`] (CSC; [`FlexibleTrack::pattern`]); values in
//! pattern order ([`FlexibleTrack::mass`], [`FlexibleTrack::stiffness`],
//! [`FlexibleTrack::damping`]; [`multiply`] computes `y = A x`). `C` is the
//! viscous damping of the time domain (`c_p`, `c_b`, `beta_r K_r`); the loss
//! factors are used only by [`FlexibleTrack::dynamic_stiffness`]. The
//! semi-active devices are **not** in these matrices: each acts between its
//! sleeper's DOF ([`DofMap::sleeper`]) and the ground with a force that the
//! time-domain plant computes (MODEL.md section 6), `- F_act,j` in that
//! sleeper's equation. The per-component matrices ([`FlexibleTrack::components`])
//! let a plant give each component its own damping model.
//!
//! **The wheel.** For the wheel at `x_w`, [`FlexibleTrack::element_at`]
//! gives the element `e` and the local coordinate `s` in `[0, l]` (at a
//! node, the element to the right, except at `x = L`);
//! [`FlexibleTrack::element_dofs`]`(e)` the global indices of
//! `q_e = [w_e, theta_e, w_{e+1}, theta_{e+1}]` (`None` for an eliminated
//! DOF, whose value is 0); [`FlexibleTrack::element`] the
//! [`BeamElement`](super::BeamElement) whose
//! [`deflection_shape`](super::BeamElement::deflection_shape)`(s)` is
//! `N(s)` and [`deflection_shape_slope`](super::BeamElement::deflection_shape_slope)`(s)`
//! is `dN/dx`. Then `w_c = N^T q_e`, `dw_c/dt = N^T q_e' + v dN/dx^T q_e`,
//! and the contact force `N` enters the rail's equations as the consistent
//! nodal loads `-N N(s)` (downward on the rail), the reaction of the
//! wheel's `+N` (see [`FlexibleTrack::point_load`]). The Jacobian of that
//! coupling fills the 4 x 4 block of `q_e` plus the wheel's rows and
//! columns, so its pattern changes only when `e` changes, at a node
//! crossing: the node positions are the stop times.
//!
//! **Static reference.** [`FlexibleTrack::static_point_load`]`(x, -P)` is
//! the static deflection under the wheel load `P` (downward) at `x`,
//! `w_P = ` its `at_load` (negative); [`StaticSolver`] factorises `K` once
//! for many load positions (the static point stiffness along a bay).

use faer::c64;
use railwear_ode::SparsityPattern;

use super::element::{BeamElement, ElementMatrix};
use super::sparse_lu::SparseLu;
use super::spec::{EndCondition, FlexibleTrackParams};
use crate::error::ModelError;

/// One degree of freedom of the flexible track.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Dof {
    /// Rail deflection `w[i]` at node i \[m\], positive up.
    Deflection(usize),
    /// Section rotation `theta[i]` at node i \[rad\].
    Rotation(usize),
    /// Sleeper displacement `z_s[j]` of sleeper j \[m\], positive up.
    Sleeper(usize),
    /// Ballast mass displacement `z_b[j]` under sleeper j \[m\], positive up.
    BallastMass(usize),
}

impl std::fmt::Display for Dof {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Deflection(i) => write!(f, "w[{i}]"),
            Self::Rotation(i) => write!(f, "theta[{i}]"),
            Self::Sleeper(j) => write!(f, "z_s[{j}]"),
            Self::BallastMass(j) => write!(f, "z_b[{j}]"),
        }
    }
}

/// The map between the track's degrees of freedom and their indices in the
/// global vectors and matrices (ordered along the track; see the module
/// documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct DofMap {
    deflection: Vec<Option<usize>>,
    rotation: Vec<Option<usize>>,
    sleeper: Vec<Option<usize>>,
    ballast: Vec<Option<usize>>,
    dofs: Vec<Dof>,
    names: Vec<String>,
}

impl DofMap {
    fn new(params: &FlexibleTrackParams) -> Self {
        let ne = params.elements_per_bay;
        let nodes = params.bays * ne + 1;
        let mut map = Self {
            deflection: vec![None; nodes],
            rotation: vec![None; nodes],
            sleeper: vec![None; params.bays + 1],
            ballast: vec![None; params.bays + 1],
            dofs: Vec::new(),
            names: Vec::new(),
        };
        for i in 0..nodes {
            let end = i == 0 || i == nodes - 1;
            if !end {
                map.push(Dof::Deflection(i));
            }
            if !end || params.ends == EndCondition::Pinned {
                map.push(Dof::Rotation(i));
            }
            if let Some(support) = &params.support {
                let j = i / ne;
                if i % ne == 0 && j >= 1 && j < params.bays {
                    map.push(Dof::Sleeper(j));
                    if support.ballast_mass.is_some() {
                        map.push(Dof::BallastMass(j));
                    }
                }
            }
        }
        map
    }

    fn push(&mut self, dof: Dof) {
        let index = self.dofs.len();
        match dof {
            Dof::Deflection(i) => self.deflection[i] = Some(index),
            Dof::Rotation(i) => self.rotation[i] = Some(index),
            Dof::Sleeper(j) => self.sleeper[j] = Some(index),
            Dof::BallastMass(j) => self.ballast[j] = Some(index),
        }
        self.names.push(dof.to_string());
        self.dofs.push(dof);
    }

    /// Number of degrees of freedom n (the size of `M`, `K`, `C`).
    #[must_use]
    pub fn len(&self) -> usize {
        self.dofs.len()
    }

    /// Whether there are none (never, for a validated track).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.dofs.is_empty()
    }

    /// Number of rail nodes `n_el + 1` (eliminated ones included).
    #[must_use]
    pub fn node_count(&self) -> usize {
        self.deflection.len()
    }

    /// Index of `w[node]` (None if eliminated by an end condition or out of range).
    #[must_use]
    pub fn deflection(&self, node: usize) -> Option<usize> {
        self.deflection.get(node).copied().flatten()
    }

    /// Index of `theta[node]` (None if eliminated or out of range).
    #[must_use]
    pub fn rotation(&self, node: usize) -> Option<usize> {
        self.rotation.get(node).copied().flatten()
    }

    /// Index of `z_s[sleeper]` (None for the end sleepers, an index out of
    /// range, or a track without sleepers).
    #[must_use]
    pub fn sleeper(&self, sleeper: usize) -> Option<usize> {
        self.sleeper.get(sleeper).copied().flatten()
    }

    /// Index of `z_b[sleeper]` (None without a ballast mass layer).
    #[must_use]
    pub fn ballast_mass(&self, sleeper: usize) -> Option<usize> {
        self.ballast.get(sleeper).copied().flatten()
    }

    /// The degree of freedom at `index`.
    #[must_use]
    pub fn dof(&self, index: usize) -> Option<Dof> {
        self.dofs.get(index).copied()
    }

    /// Every degree of freedom in index order.
    #[must_use]
    pub fn dofs(&self) -> &[Dof] {
        &self.dofs
    }

    /// Names in index order: `w[12]`, `theta[12]`, `z_s[2]`, `z_b[2]`.
    #[must_use]
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Index of the DOF called `name` (`"w[12]"`).
    #[must_use]
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}

/// A physical component of the track, with its own stiffness, viscous
/// damping and loss factor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Component {
    /// The rail's bending and shear (`K_r`; `C_r = beta_r K_r`; eta_r).
    Rail,
    /// Rail pads between rail and sleepers (k_p, c_p, eta_p).
    Pads,
    /// Ballast under the sleepers (k_b, c_b, eta_b), to the ground or to
    /// the ballast mass layer.
    Ballast,
    /// Subgrade under the ballast mass layer (k_g, c_g, eta_g).
    Subgrade,
    /// A continuous Winkler foundation (k_f, c_f, eta_f).
    Foundation,
}

/// One component's matrices on the track's shared pattern.
#[derive(Debug, Clone, PartialEq)]
pub struct ComponentMatrix {
    /// Which component.
    pub component: Component,
    /// Its stiffness values [N/m, N, N m] in pattern order.
    pub stiffness: Vec<f64>,
    /// Its viscous damping values [N s/m, ...] in pattern order (time domain).
    pub damping: Vec<f64>,
    /// Its loss factor eta [-] (frequency domain: stiffness `K (1 + i eta)`).
    pub loss_factor: f64,
}

/// Damping in the frequency domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DampingModel {
    /// Hysteretic: every component's stiffness `K_c (1 + i eta_c)`
    /// (TRACK.md section 2; the viscous `C` is not used).
    #[default]
    Hysteretic,
    /// Viscous: `K + i omega C` with the time domain's `C` (the loss factors are not used).
    Viscous,
}

/// Where a position falls on the rail mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementLocation {
    /// Element index e (nodes e and e + 1).
    pub element: usize,
    /// Local coordinate s \[m\] in `[0, l]` from node e.
    pub local: f64,
}

/// The static response to a point load.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticDeflection {
    /// Every DOF's static displacement [m, rad] (index by [`DofMap`]).
    pub displacements: Vec<f64>,
    /// The rail's deflection under the load \[m\] (positive up).
    pub at_load: f64,
}

/// The assembled flexible track.
#[derive(Debug, Clone)]
pub struct FlexibleTrack {
    params: FlexibleTrackParams,
    element: BeamElement,
    dofs: DofMap,
    pattern: SparsityPattern,
    mass: Vec<f64>,
    components: Vec<ComponentMatrix>,
}

/// Entries `(row, column, value)` of one matrix before assembly.
type Triplets = Vec<(usize, usize, f64)>;

/// Adds an element matrix on the element's DOFs, skipping eliminated ones.
fn add_element(t: &mut Triplets, dofs: &[Option<usize>; 4], m: &ElementMatrix, scale: f64) {
    for (a, ra) in dofs.iter().enumerate() {
        for (b, cb) in dofs.iter().enumerate() {
            if let (Some(r), Some(c)) = (ra, cb) {
                t.push((*r, *c, scale * m[a][b]));
            }
        }
    }
}

/// Adds a spring `k` between DOF `a` and DOF `b` (None: the ground).
fn add_spring(t: &mut Triplets, a: Option<usize>, b: Option<usize>, k: f64) {
    if let Some(a) = a {
        t.push((a, a, k));
    }
    if let Some(b) = b {
        t.push((b, b, k));
    }
    if let (Some(a), Some(b)) = (a, b) {
        t.push((a, b, -k));
        t.push((b, a, -k));
    }
}

/// `y = A x` for `A` given by `pattern` and pattern-ordered `values`
/// (`y` is overwritten). Slices of the wrong length are cut short.
pub fn multiply(pattern: &SparsityPattern, values: &[f64], x: &[f64], y: &mut [f64]) {
    y.iter_mut().for_each(|v| *v = 0.0);
    let starts = pattern.col_starts();
    let rows = pattern.row_indices();
    for (column, &xc) in x.iter().enumerate().take(pattern.dim()) {
        if xc == 0.0 {
            continue;
        }
        let range = starts[column]..starts[column + 1];
        for (&row, v) in rows[range.clone()]
            .iter()
            .zip(values.get(range).unwrap_or(&[]))
        {
            if let Some(slot) = y.get_mut(row) {
                *slot += v * xc;
            }
        }
    }
}

fn check_positive(key: &str, value: f64) -> Result<(), ModelError> {
    crate::error::positive(key, value).map(|_| ())
}

fn check_non_negative(key: &str, value: f64) -> Result<(), ModelError> {
    crate::error::non_negative(key, value).map(|_| ())
}

impl FlexibleTrack {
    /// Assembles the track.
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] naming the field of [`FlexibleTrackParams`]
    /// for values that make no well-posed structure (non-positive EI, mass,
    /// spacing, stiffness; negative damping or loss factor; zero bays or
    /// elements; a device at a sleeper that does not exist).
    pub fn new(params: &FlexibleTrackParams) -> Result<Self, ModelError> {
        let s = &params.section;
        check_positive("section.bending_stiffness", s.bending_stiffness)?;
        if s.shear_stiffness.is_nan() || s.shear_stiffness <= 0.0 {
            return Err(ModelError::OutOfRange {
                key: "section.shear_stiffness".into(),
                value: s.shear_stiffness,
                valid: "a number > 0 (infinity for a shear-rigid rail)",
            });
        }
        check_positive("section.mass_per_length", s.mass_per_length)?;
        check_non_negative("section.rotary_inertia", s.rotary_inertia)?;
        check_non_negative("rail_loss_factor", params.rail_loss_factor)?;
        check_non_negative("rail_damping", params.rail_damping)?;
        check_positive("sleeper_spacing", params.sleeper_spacing)?;
        if params.bays == 0 || params.elements_per_bay == 0 {
            return Err(ModelError::OutOfRange {
                key: if params.bays == 0 {
                    "bays"
                } else {
                    "elements_per_bay"
                }
                .into(),
                value: 0.0,
                valid: "a count >= 1",
            });
        }
        if let Some(p) = &params.support {
            check_positive("support.pad_stiffness", p.pad_stiffness)?;
            check_non_negative("support.pad_damping", p.pad_damping)?;
            check_non_negative("support.pad_loss_factor", p.pad_loss_factor)?;
            check_positive("support.sleeper_mass", p.sleeper_mass)?;
            check_positive("support.ballast_stiffness", p.ballast_stiffness)?;
            check_non_negative("support.ballast_damping", p.ballast_damping)?;
            check_non_negative("support.ballast_loss_factor", p.ballast_loss_factor)?;
            if let Some(b) = &p.ballast_mass {
                check_positive("support.ballast_mass.mass", b.mass)?;
                check_positive("support.ballast_mass.stiffness", b.stiffness)?;
                check_non_negative("support.ballast_mass.damping", b.damping)?;
                check_non_negative("support.ballast_mass.loss_factor", b.loss_factor)?;
            }
        }
        if let Some(f) = &params.foundation {
            check_non_negative("foundation.modulus", f.modulus)?;
            check_non_negative("foundation.damping", f.damping)?;
            check_non_negative("foundation.loss_factor", f.loss_factor)?;
        }
        for (k, d) in params.devices.iter().enumerate() {
            if params.support.is_none() || d.sleeper == 0 || d.sleeper >= params.bays {
                return Err(ModelError::OutOfRange {
                    key: format!("devices[{k}].sleeper"),
                    value: d.sleeper as f64,
                    valid: "an interior sleeper 1..=bays-1 of a track with sleepers",
                });
            }
        }

        let element = BeamElement::new(params.section, params.element_length());
        let dofs = DofMap::new(params);
        let n_el = params.bays * params.elements_per_bay;

        let mut mass: Triplets = Vec::new();
        let mut rail: Triplets = Vec::new();
        let mut foundation: (Triplets, Triplets) = (Vec::new(), Vec::new());
        let me = element.mass();
        let ke = element.stiffness();
        for e in 0..n_el {
            let d = Self::element_dofs_of(&dofs, e);
            add_element(&mut mass, &d, &me, 1.0);
            add_element(&mut rail, &d, &ke, 1.0);
            if let Some(f) = &params.foundation {
                let kf = element.foundation_stiffness(1.0);
                add_element(&mut foundation.0, &d, &kf, f.modulus);
                add_element(&mut foundation.1, &d, &kf, f.damping);
            }
        }
        let rail_damping: Triplets = rail
            .iter()
            .map(|&(r, c, v)| (r, c, params.rail_damping * v))
            .collect();
        let mut pads: (Triplets, Triplets) = (Vec::new(), Vec::new());
        let mut ballast: (Triplets, Triplets) = (Vec::new(), Vec::new());
        let mut subgrade: (Triplets, Triplets) = (Vec::new(), Vec::new());
        if let Some(p) = &params.support {
            for j in 1..params.bays {
                let w = dofs.deflection(j * params.elements_per_bay);
                let z = dofs.sleeper(j);
                let zb = dofs.ballast_mass(j);
                add_spring(&mut pads.0, w, z, p.pad_stiffness);
                add_spring(&mut pads.1, w, z, p.pad_damping);
                add_spring(&mut ballast.0, z, zb, p.ballast_stiffness);
                add_spring(&mut ballast.1, z, zb, p.ballast_damping);
                if let Some(z) = z {
                    mass.push((z, z, p.sleeper_mass));
                }
                if let (Some(b), Some(zb)) = (&p.ballast_mass, zb) {
                    mass.push((zb, zb, b.mass));
                    add_spring(&mut subgrade.0, Some(zb), None, b.stiffness);
                    add_spring(&mut subgrade.1, Some(zb), None, b.damping);
                }
            }
        }

        let mut entries: Vec<(usize, usize)> = mass.iter().map(|&(r, c, _)| (r, c)).collect();
        for t in [&rail, &pads.0, &ballast.0, &subgrade.0, &foundation.0] {
            entries.extend(t.iter().map(|&(r, c, _)| (r, c)));
        }
        let pattern = SparsityPattern::from_entries(dofs.len(), &entries).map_err(|e| {
            ModelError::LinearSolve {
                what: "flexible track assembly",
                reason: e.to_string(),
            }
        })?;
        let values = |t: &Triplets| -> Vec<f64> {
            let mut v = vec![0.0; pattern.nnz()];
            for &(r, c, x) in t {
                if let Some(k) = pattern.position(r, c) {
                    v[k] += x;
                }
            }
            v
        };
        let mut components = vec![ComponentMatrix {
            component: Component::Rail,
            stiffness: values(&rail),
            damping: values(&rail_damping),
            loss_factor: params.rail_loss_factor,
        }];
        if let Some(p) = &params.support {
            components.push(ComponentMatrix {
                component: Component::Pads,
                stiffness: values(&pads.0),
                damping: values(&pads.1),
                loss_factor: p.pad_loss_factor,
            });
            components.push(ComponentMatrix {
                component: Component::Ballast,
                stiffness: values(&ballast.0),
                damping: values(&ballast.1),
                loss_factor: p.ballast_loss_factor,
            });
            if let Some(b) = &p.ballast_mass {
                components.push(ComponentMatrix {
                    component: Component::Subgrade,
                    stiffness: values(&subgrade.0),
                    damping: values(&subgrade.1),
                    loss_factor: b.loss_factor,
                });
            }
        }
        if let Some(f) = &params.foundation {
            components.push(ComponentMatrix {
                component: Component::Foundation,
                stiffness: values(&foundation.0),
                damping: values(&foundation.1),
                loss_factor: f.loss_factor,
            });
        }
        let mass = values(&mass);
        Ok(Self {
            params: params.clone(),
            element,
            dofs,
            pattern,
            mass,
            components,
        })
    }

    fn element_dofs_of(dofs: &DofMap, e: usize) -> [Option<usize>; 4] {
        [
            dofs.deflection(e),
            dofs.rotation(e),
            dofs.deflection(e + 1),
            dofs.rotation(e + 1),
        ]
    }

    /// The parameters it was built from.
    #[must_use]
    pub fn params(&self) -> &FlexibleTrackParams {
        &self.params
    }

    /// The degrees of freedom.
    #[must_use]
    pub fn dofs(&self) -> &DofMap {
        &self.dofs
    }

    /// The rail element (all elements are identical, length `l = d / ne`).
    #[must_use]
    pub fn element(&self) -> &BeamElement {
        &self.element
    }

    /// Number of rail elements `n_el = n_bays ne`.
    #[must_use]
    pub fn element_count(&self) -> usize {
        self.params.bays * self.params.elements_per_bay
    }

    /// The rail's length `L = n_bays d` \[m\].
    #[must_use]
    pub fn length(&self) -> f64 {
        self.params.length()
    }

    /// Position of node `i` \[m\]: `(i / ne) d + (i % ne) l`, so a sleeper's
    /// node is exactly at `j d`.
    #[must_use]
    pub fn node_position(&self, node: usize) -> f64 {
        let ne = self.params.elements_per_bay;
        (node / ne) as f64 * self.params.sleeper_spacing
            + (node % ne) as f64 * self.element.length()
    }

    /// Position `x_j = j d` of sleeper `j` \[m\].
    #[must_use]
    pub fn sleeper_position(&self, sleeper: usize) -> f64 {
        sleeper as f64 * self.params.sleeper_spacing
    }

    /// The sleepers that are modelled: `1..bays` (none without a support).
    #[must_use]
    pub fn sleepers(&self) -> std::ops::Range<usize> {
        if self.params.support.is_some() {
            1..self.params.bays
        } else {
            0..0
        }
    }

    /// The sleeper nearest the middle of the track, `floor(n_bays / 2)`.
    #[must_use]
    pub fn central_sleeper(&self) -> usize {
        self.params.bays / 2
    }

    /// The mid-span position of the bay after the central sleeper,
    /// `(floor(n_bays / 2) + 1/2) d` \[m\].
    #[must_use]
    pub fn central_midspan(&self) -> f64 {
        (self.central_sleeper() as f64 + 0.5) * self.params.sleeper_spacing
    }

    /// The element holding `x` and the local coordinate there, or None if
    /// `x` is off the rail (`[0, L]`, with a tolerance of 1e-9 l). At a node
    /// (within 1e-9 l) it is the element to the right, with `local = 0`,
    /// except at `x = L` (the last element, `local = l`).
    #[must_use]
    pub fn element_at(&self, x: f64) -> Option<ElementLocation> {
        let l = self.element.length();
        let n_el = self.element_count();
        let tol = 1e-9;
        let r = x / l;
        if !r.is_finite() || r < -tol || r > n_el as f64 + tol {
            return None;
        }
        let nearest = r.round();
        let element = if (r - nearest).abs() <= tol {
            nearest as usize
        } else {
            r.floor() as usize
        };
        if element >= n_el {
            return Some(ElementLocation {
                element: n_el - 1,
                local: l,
            });
        }
        let local = (x - self.node_position(element)).clamp(0.0, l);
        Some(ElementLocation { element, local })
    }

    /// Global indices of element `e`'s `q_e = [w_e, theta_e, w_{e+1},
    /// theta_{e+1}]` (None for an eliminated DOF, whose value is 0; all
    /// None for `e` out of range).
    #[must_use]
    pub fn element_dofs(&self, element: usize) -> [Option<usize>; 4] {
        if element >= self.element_count() {
            return [None; 4];
        }
        Self::element_dofs_of(&self.dofs, element)
    }

    /// The element's nodal values `q_e` from the global vector `q`.
    #[must_use]
    pub fn element_values(&self, element: usize, q: &[f64]) -> [f64; 4] {
        self.element_dofs(element)
            .map(|d| d.and_then(|k| q.get(k).copied()).unwrap_or(0.0))
    }

    /// Rail deflection at `x` \[m\] from the global displacement vector `q`
    /// (`N(s)^T q_e`), None off the rail.
    #[must_use]
    pub fn deflection_at(&self, q: &[f64], x: f64) -> Option<f64> {
        let loc = self.element_at(x)?;
        let n = self.element.deflection_shape(loc.local);
        let qe = self.element_values(loc.element, q);
        Some((0..4).map(|a| n[a] * qe[a]).sum())
    }

    /// Rail slope `dw/dx` at `x` [-] (`dN/dx(s)^T q_e`), None off the rail.
    #[must_use]
    pub fn slope_at(&self, q: &[f64], x: f64) -> Option<f64> {
        let loc = self.element_at(x)?;
        let n = self.element.deflection_shape_slope(loc.local);
        let qe = self.element_values(loc.element, q);
        Some((0..4).map(|a| n[a] * qe[a]).sum())
    }

    /// The consistent nodal loads `N(s) F` of a vertical point force
    /// `force` F \[N\] (positive up) on the rail at `x`: `(DOF index,
    /// load)` pairs [N, N m] for the element's free DOFs.
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] (key `x`) if `x` is off the rail.
    pub fn point_load(&self, x: f64, force: f64) -> Result<Vec<(usize, f64)>, ModelError> {
        let loc = self.element_at(x).ok_or(ModelError::OutOfRange {
            key: "x".into(),
            value: x,
            valid: "a position on the rail, in [0, n_bays d] m",
        })?;
        let n = self.element.deflection_shape(loc.local);
        Ok(self
            .element_dofs(loc.element)
            .iter()
            .zip(n)
            .filter_map(|(d, na)| d.map(|k| (k, na * force)))
            .collect())
    }

    /// The shared sparsity pattern of `M`, `K`, `C` and every component (CSC).
    #[must_use]
    pub fn pattern(&self) -> &SparsityPattern {
        &self.pattern
    }

    /// The consistent mass matrix `M` [kg, kg m, kg m^2] in pattern order.
    #[must_use]
    pub fn mass(&self) -> &[f64] {
        &self.mass
    }

    /// Each component's matrices (rail, pads, ballast, subgrade, foundation; those present).
    #[must_use]
    pub fn components(&self) -> &[ComponentMatrix] {
        &self.components
    }

    /// The total stiffness `K` in pattern order.
    #[must_use]
    pub fn stiffness(&self) -> Vec<f64> {
        self.sum(|c| &c.stiffness)
    }

    /// The total viscous damping `C` in pattern order (time domain).
    #[must_use]
    pub fn damping(&self) -> Vec<f64> {
        self.sum(|c| &c.damping)
    }

    fn sum(&self, part: impl Fn(&ComponentMatrix) -> &Vec<f64>) -> Vec<f64> {
        let mut v = vec![0.0; self.pattern.nnz()];
        for c in &self.components {
            for (a, b) in v.iter_mut().zip(part(c)) {
                *a += b;
            }
        }
        v
    }

    /// The dynamic stiffness `D(omega) = K* - omega^2 M` at circular
    /// frequency `omega` \[rad/s\] in pattern order, with
    /// `K* = sum_c K_c (1 + i eta_c)` (hysteretic) or `K + i omega C`
    /// (viscous). Fills `out` (resized to nnz).
    pub fn dynamic_stiffness(&self, omega: f64, damping: DampingModel, out: &mut Vec<c64>) {
        out.clear();
        let w2 = omega * omega;
        out.extend(self.mass.iter().map(|m| c64::new(-w2 * m, 0.0)));
        for c in &self.components {
            match damping {
                DampingModel::Hysteretic => {
                    for (o, k) in out.iter_mut().zip(&c.stiffness) {
                        *o += c64::new(*k, c.loss_factor * k);
                    }
                }
                DampingModel::Viscous => {
                    for ((o, k), d) in out.iter_mut().zip(&c.stiffness).zip(&c.damping) {
                        *o += c64::new(*k, omega * d);
                    }
                }
            }
        }
    }

    /// A static solver: `K` factorised once, for point loads anywhere.
    ///
    /// # Errors
    /// [`ModelError::LinearSolve`] if `K` is singular (a structure without support).
    pub fn static_solver(&self) -> Result<StaticSolver<'_>, ModelError> {
        let mut lu = SparseLu::<f64>::analyse(&self.pattern)?;
        lu.factor(&self.stiffness())?;
        Ok(StaticSolver { track: self, lu })
    }

    /// The static deflection under a vertical point force `force` \[N\]
    /// (positive up; the wheel load is `-P`) at `x` \[m\]: one sparse LU solve
    /// of `K q = N(s) F`.
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] if `x` is off the rail;
    /// [`ModelError::LinearSolve`] if `K` is singular.
    pub fn static_point_load(&self, x: f64, force: f64) -> Result<StaticDeflection, ModelError> {
        self.static_solver()?.solve(x, force)
    }
}

/// `K` of a [`FlexibleTrack`] factorised once (see
/// [`FlexibleTrack::static_solver`]).
#[derive(Debug)]
pub struct StaticSolver<'a> {
    track: &'a FlexibleTrack,
    lu: SparseLu<f64>,
}

impl StaticSolver<'_> {
    /// The static deflection under `force` \[N\] (positive up) at `x` \[m\].
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] if `x` is off the rail;
    /// [`ModelError::LinearSolve`] if the solve fails.
    pub fn solve(&mut self, x: f64, force: f64) -> Result<StaticDeflection, ModelError> {
        let mut q = vec![0.0; self.track.dofs.len()];
        for (k, f) in self.track.point_load(x, force)? {
            q[k] += f;
        }
        self.lu.solve_in_place(&mut q)?;
        let at_load = self.track.deflection_at(&q, x).unwrap_or(0.0);
        Ok(StaticDeflection {
            displacements: q,
            at_load,
        })
    }

    /// The static point stiffness `k(x) = F / |w(x)|` [N/m] of the rail at `x`
    /// (the force per deflection under a point load there).
    ///
    /// # Errors
    /// As [`solve`](Self::solve).
    pub fn point_stiffness(&mut self, x: f64) -> Result<f64, ModelError> {
        let s = self.solve(x, -1.0)?;
        Ok(-1.0 / s.at_load)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::flexible::element::BeamSection;
    use crate::track::flexible::spec::{FlexibleTrackSpec, Foundation};

    fn track_md() -> FlexibleTrack {
        FlexibleTrack::new(&FlexibleTrackSpec::track_md().validate("track").unwrap()).unwrap()
    }

    #[test]
    fn dof_map_names_and_orders_along_the_track() {
        let t = track_md();
        let d = t.dofs();
        // 601 nodes, ends clamped: 599 w + 599 theta, and 59 sleepers.
        assert_eq!(d.len(), 2 * 599 + 59);
        assert_eq!(d.names()[0], "w[1]");
        assert_eq!(d.names()[1], "theta[1]");
        assert_eq!(d.deflection(0), None);
        assert_eq!(d.rotation(600), None);
        let w10 = d.deflection(10).unwrap();
        assert_eq!(d.rotation(10), Some(w10 + 1));
        assert_eq!(d.sleeper(1), Some(w10 + 2));
        assert_eq!(d.index_of("z_s[1]"), Some(w10 + 2));
        assert_eq!(d.dof(w10 + 2), Some(Dof::Sleeper(1)));
        assert_eq!(d.sleeper(0), None);
        assert_eq!(d.sleeper(60), None);
        assert_eq!(t.sleepers(), 1..60);
        // Banded along the track: the pad couples w[10j] and z_s[j], 2 apart.
        assert!(t.pattern().bandwidths().0 <= 5);
    }

    #[test]
    fn matrices_are_symmetric() {
        let t = track_md();
        let p = t.pattern();
        for values in [t.mass().to_vec(), t.stiffness(), t.damping()] {
            for c in 0..p.dim() {
                for k in p.col_starts()[c]..p.col_starts()[c + 1] {
                    let r = p.row_indices()[k];
                    let kt = p.position(c, r).unwrap();
                    assert!((values[k] - values[kt]).abs() <= 1e-12 * values[k].abs());
                }
            }
        }
    }

    #[test]
    fn element_lookup_at_nodes_and_ends() {
        let t = track_md();
        let l = t.element().length();
        let at = |x: f64| t.element_at(x).unwrap();
        assert_eq!(at(0.0).element, 0);
        assert_eq!(at(18.0).element, 300);
        assert_eq!(at(18.0).local, 0.0);
        // Just below a node by round-off: still the node's element to the right.
        assert_eq!(at(18.0 - 1e-13).element, 300);
        assert_eq!(at(18.03).element, 300);
        assert!((at(18.03).local - 0.03).abs() < 1e-12);
        assert_eq!(at(36.0).element, 599);
        assert!((at(36.0).local - l).abs() < 1e-15);
        assert!(t.element_at(36.1).is_none() && t.element_at(-0.01).is_none());
        assert_eq!(t.sleeper_position(30), 18.0);
        assert_eq!(t.node_position(300), 18.0);
        assert!(t.point_load(40.0, 1.0).is_err());
    }

    /// A static load on the track of TRACK.md is carried to the ground by
    /// the ballast: the ballast forces sum to the load (the clamped ends, 18
    /// m away, carry nothing measurable), and the pad forces too.
    #[test]
    fn static_load_is_carried_by_the_ballast() {
        let t = track_md();
        let p = 100e3;
        let s = t.static_point_load(t.central_midspan(), -p).unwrap();
        let sup = t.params().support.unwrap();
        let q = &s.displacements;
        let (mut ballast, mut pads) = (0.0, 0.0);
        for j in t.sleepers() {
            let z = q[t.dofs().sleeper(j).unwrap()];
            let w = q[t.dofs().deflection(j * 10).unwrap()];
            ballast += sup.ballast_stiffness * z;
            pads += sup.pad_stiffness * (w - z);
        }
        assert!((ballast / -p - 1.0).abs() < 1e-9, "{ballast}");
        assert!((pads / -p - 1.0).abs() < 1e-9, "{pads}");
        assert!(s.at_load < 0.0);
        // Symmetric about the load (mid-span of bay 30, x = 18.3 m).
        let a = t.deflection_at(q, 18.3 - 0.85).unwrap();
        let b = t.deflection_at(q, 18.3 + 0.85).unwrap();
        assert!((a - b).abs() < 1e-9 * s.at_load.abs());
    }

    /// TRACK.md section 4 item 2: an Euler-Bernoulli beam on a Winkler
    /// foundation, k_f = 1e8 N/m^2, EI of 60E1, P = 100 kN: beta = 1.40693
    /// 1/m, w_0 = 0.70347 mm, M_0 = 17.769 kN m, first zero at 1.6747 m.
    /// Continuous foundation (the consistent `k_f int N^T N`), shear-rigid
    /// rail, 20 m long (beta L / 2 = 14: the clamped ends are e^-14 away),
    /// elements of 0.05 m (beta l = 0.07). The Hermite element converges
    /// as (beta l)^4 ~ 2e-5 in deflection, and the nodal moment (from the
    /// element's end forces) is as accurate: tolerance 1e-4 relative on
    /// w_0 and M_0 (the references have 5 digits), 1 mm on the zero.
    /// Catches a wrong foundation matrix, a lost load, a sign error.
    #[test]
    fn winkler_beam_matches_the_closed_form() {
        let rail = BeamSection::from_material(210e9, 81e9, 0.4, 7850.0, 3038.3e-8, 76.70e-4);
        let params = FlexibleTrackParams {
            section: rail.shear_rigid().without_rotary_inertia(),
            rail_loss_factor: 0.0,
            rail_damping: 0.0,
            bays: 40,
            elements_per_bay: 10,
            sleeper_spacing: 0.5,
            ends: EndCondition::Clamped,
            support: None,
            foundation: Some(Foundation {
                modulus: 1e8,
                damping: 0.0,
                loss_factor: 0.0,
            }),
            devices: Vec::new(),
        };
        let t = FlexibleTrack::new(&params).unwrap();
        let p = 100e3;
        let x0 = 10.0;
        let s = t.static_point_load(x0, -p).unwrap();
        let ei = rail.bending_stiffness;
        let beta = (1e8 / (4.0 * ei)).powf(0.25);
        assert!((beta / 1.40693 - 1.0).abs() < 1e-5);
        assert!(
            (-s.at_load / 0.70347e-3 - 1.0).abs() < 1e-4,
            "w_0 = {}",
            s.at_load
        );
        // Moment under the load: the end moment of the element to the left,
        // (K_e + K_f,e) q_e at its right rotation DOF (M = EI w'').
        let loc = t.element_at(x0 - 0.01).unwrap();
        let qe = t.element_values(loc.element, &s.displacements);
        let ke = t.element().stiffness();
        let kf = t.element().foundation_stiffness(1e8);
        let m0: f64 = (0..4).map(|b| (ke[3][b] + kf[3][b]) * qe[b]).sum();
        assert!((m0.abs() / 17.769e3 - 1.0).abs() < 1e-4, "M_0 = {m0}");
        // First zero of the deflection beyond the load: bisection on the
        // interpolated deflection.
        let (mut a, mut b) = (x0 + 1.0, x0 + 2.5);
        let w = |x: f64| t.deflection_at(&s.displacements, x).unwrap();
        assert!(w(a) < 0.0 && w(b) > 0.0);
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            if w(m) < 0.0 { a = m } else { b = m }
        }
        assert!((a - x0 - 1.6747).abs() < 1e-3, "zero at {}", a - x0);
    }

    /// The consistent nodal loads do the work of the point force on any
    /// displacement field: `f^T q = F w(x)` (what makes the moving
    /// contact's work exact, TRACK.md 1.4).
    #[test]
    fn consistent_load_does_the_point_force_work() {
        let t = track_md();
        let q: Vec<f64> = (0..t.dofs().len())
            .map(|k| ((k as f64) * 0.37).sin() * 1e-4)
            .collect();
        for &x in &[3.0, 18.3, 18.017, 35.99] {
            let f = t.point_load(x, -5e4).unwrap();
            let work: f64 = f.iter().map(|&(k, v)| v * q[k]).sum();
            let w = t.deflection_at(&q, x).unwrap();
            assert!((work - (-5e4) * w).abs() < 1e-12 * 5e4 * 1e-4);
        }
    }

    #[test]
    fn multiply_matches_dense() {
        let t = track_md();
        let k = t.stiffness();
        let n = t.dofs().len();
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.1).cos()).collect();
        let mut y = vec![0.0; n];
        multiply(t.pattern(), &k, &x, &mut y);
        let p = t.pattern();
        let mut y2 = vec![0.0; n];
        for (c, xc) in x.iter().enumerate() {
            for kk in p.col_starts()[c]..p.col_starts()[c + 1] {
                y2[p.row_indices()[kk]] += k[kk] * xc;
            }
        }
        assert_eq!(y, y2);
    }
}
