//! Linearisation about the static equilibrium: Jacobian, eigenvalues, modal
//! frequencies, damping ratios, and which state dominates each mode.

use std::f64::consts::PI;

use nalgebra::{Complex, DMatrix, DVector};
use railwear_ode::Branch;
use serde::Serialize;

use crate::outputs::NamedSignals;
use crate::plant::{Excitation, Plant};

/// One eigenmode of the linearised plant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Eigenmode {
    /// Real part of the eigenvalue [1/s].
    pub real: f64,
    /// Imaginary part of the eigenvalue (>= 0; one entry per conjugate pair) [rad/s].
    pub imag: f64,
    /// Undamped natural frequency `|lambda| / (2 pi)` \[Hz\].
    pub frequency: f64,
    /// Damped frequency `Im(lambda) / (2 pi)` \[Hz\] (0 for a real eigenvalue).
    pub damped_frequency: f64,
    /// Damping ratio `-Re(lambda) / |lambda|` [-].
    pub damping_ratio: f64,
    /// The dominant degree of freedom's displacement state (such as `phi`, `z_t`, `z_w`, `i_act`).
    pub label: String,
    /// What kind of degree of freedom dominates.
    pub kind: ModeKind,
    /// The dominant degree of freedom's share of the mode's participation
    /// factors (0 to 1) [-].
    pub share: f64,
}

impl Eigenmode {
    /// A mode known by its frequency alone, without an eigenvalue (a track
    /// mechanism read from a receptance peak, a wheelset mode's own
    /// frequency): undamped at `frequency` \[Hz\], wholly the degree of
    /// freedom `label` of `kind`.
    #[must_use]
    pub fn at_frequency(label: &str, kind: ModeKind, frequency: f64) -> Self {
        Self {
            real: 0.0,
            imag: 2.0 * PI * frequency,
            frequency,
            damped_frequency: frequency,
            damping_ratio: 0.0,
            label: label.to_string(),
            kind,
            share: 1.0,
        }
    }
}

/// The kind of degree of freedom that dominates an eigenmode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModeKind {
    /// A vertical (bending) mode of the wheelset, or the wheel's own mass.
    Vertical,
    /// The track mass `z_t`.
    Track,
    /// A torsional mode of the wheelset (`phi`).
    Torsional,
    /// The semi-active device's coil current `i_act`.
    Device,
}

impl ModeKind {
    /// The name written in tables and JSON: `vertical`, `track`,
    /// `torsional` or `device`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Vertical => "vertical",
            Self::Track => "track",
            Self::Torsional => "torsional",
            Self::Device => "device",
        }
    }
}

impl std::fmt::Display for ModeKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The torsional mode of `modes`: of the modes a torsional degree of
/// freedom dominates, the one it dominates most (the wheelset's first
/// torsional eigenmode, about 300 Hz in the paper). `None` when no mode is
/// torsional.
#[must_use]
pub fn torsional_mode(modes: &[Eigenmode]) -> Option<&Eigenmode> {
    modes
        .iter()
        .filter(|m| m.kind == ModeKind::Torsional)
        .max_by(|a, b| a.share.total_cmp(&b.share))
}

/// The linearisation of a plant.
#[derive(Debug, Clone)]
pub struct Linearisation {
    /// The state the plant was linearised about.
    pub state: Vec<f64>,
    /// The Jacobian, column-major `n * n`.
    pub jacobian: Vec<f64>,
    /// Modes, sorted by frequency.
    pub modes: Vec<Eigenmode>,
}

impl Linearisation {
    /// The mode labelled `label` with the highest share, if any.
    #[must_use]
    pub fn mode(&self, label: &str) -> Option<&Eigenmode> {
        self.modes
            .iter()
            .filter(|m| m.label == label)
            .max_by(|a, b| a.share.total_cmp(&b.share))
    }
}

/// A degree of freedom: (displacement index, velocity index, mass,
/// stiffness, label, kind).
type Dof = (usize, Option<usize>, f64, f64, String, ModeKind);

fn degrees_of_freedom(plant: &Plant) -> Vec<Dof> {
    let l = plant.layout();
    let names = plant.state_names();
    let mut dofs = Vec::new();
    for (i, m) in plant.vertical_modes().iter().enumerate() {
        dofs.push((
            2 * i,
            Some(2 * i + 1),
            m.mass,
            m.stiffness,
            names[2 * i].clone(),
            ModeKind::Vertical,
        ));
    }
    let seg = &plant.segments()[0];
    dofs.push((
        l.track,
        Some(l.track + 1),
        seg.mass,
        seg.stiffness,
        "z_t".into(),
        ModeKind::Track,
    ));
    for (j, m) in plant.torsional_modes().iter().enumerate() {
        let k = l.torsion + 2 * j;
        dofs.push((
            k,
            Some(k + 1),
            m.mass,
            m.stiffness,
            names[k].clone(),
            ModeKind::Torsional,
        ));
    }
    if let Some(c) = l.current {
        dofs.push((c, None, 0.0, 0.0, "i_act".into(), ModeKind::Device));
    }
    dofs
}

/// One step of inverse iteration: the (right) eigenvector of `a` for the
/// eigenvalue `lambda`, unit-normalised.
fn eigenvector(a: &DMatrix<Complex<f64>>, lambda: Complex<f64>) -> DVector<Complex<f64>> {
    let n = a.nrows();
    let magnitude = lambda.norm();
    // A slightly perturbed shift keeps the shifted matrix invertible.
    let shift = lambda + Complex::new(1e-9 * magnitude.max(1.0), 1e-9 * magnitude.max(1.0));
    let mut m = a.clone();
    for i in 0..n {
        m[(i, i)] -= shift;
    }
    let rhs = DVector::from_fn(n, |i, _| Complex::new(1.0 + i as f64 * 0.1, 0.3));
    let v = m.lu().solve(&rhs).unwrap_or(rhs);
    let norm = v.norm().max(f64::MIN_POSITIVE);
    v / Complex::new(norm, 0.0)
}

/// Linearises `plant` about its static equilibrium at `t = 0` (excitation
/// off) and analyses the eigenmodes. Each mode is labelled by the degree of
/// freedom with the largest *participation factor* `|l_k r_k|` summed over
/// its states (`r` and `l` the right and left eigenvectors, from one step of
/// inverse iteration each): unlike eigenvector energy shares, participation
/// factors are not fooled by one-way coupling (the torsion follows the
/// vertical motion through the creep force, but not the other way round).
///
/// # Errors
/// [`ModelError::NoConvergence`](crate::ModelError::NoConvergence) when the
/// static equilibrium or the eigenvalues (at most
/// [`MAX_EIGEN_ITERATIONS`] QR sweeps) do not converge.
pub fn linearise(plant: &Plant) -> Result<Linearisation, crate::ModelError> {
    let n = plant.layout().dim;
    let state = plant.unexcited_equilibrium(0.0)?;
    let p = plant.point(0.0, &state, Branch::Right, Excitation::Off);
    let mut jacobian = vec![0.0; n * n];
    plant.jacobian_at(&p, &mut jacobian);
    let a = DMatrix::from_column_slice(n, n, &jacobian);
    let eigen = eigenvalues(a.clone(), MAX_EIGEN_ITERATIONS)?;
    let dofs = degrees_of_freedom(plant);
    let ac: DMatrix<Complex<f64>> = a.map(|v| Complex::new(v, 0.0));
    let act = ac.transpose();
    let mut modes = Vec::new();
    for lambda in eigen.iter() {
        if lambda.im < 0.0 {
            continue;
        }
        let magnitude = lambda.norm();
        let right = eigenvector(&ac, *lambda);
        let left = eigenvector(&act, *lambda);
        let weights: Vec<f64> = (0..n).map(|k| (left[k] * right[k]).norm()).collect();
        let total: f64 = weights.iter().sum();
        let participation: Vec<f64> = dofs
            .iter()
            .map(|(q, dq, _, _, _, _)| weights[*q] + dq.map_or(0.0, |i| weights[i]))
            .collect();
        let (index, share) = participation
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or((0, 0.0), |(i, w)| {
                (i, if total > 0.0 { w / total } else { 0.0 })
            });
        modes.push(Eigenmode {
            real: lambda.re,
            imag: lambda.im,
            frequency: magnitude / (2.0 * PI),
            damped_frequency: lambda.im / (2.0 * PI),
            damping_ratio: if magnitude > 0.0 {
                -lambda.re / magnitude
            } else {
                0.0
            },
            label: dofs[index].4.clone(),
            kind: dofs[index].5,
            share,
        });
    }
    modes.sort_by(|a, b| a.frequency.total_cmp(&b.frequency));
    Ok(Linearisation {
        state,
        jacobian,
        modes,
    })
}

/// Cap on the QR sweeps of the eigenvalue routine: an 8-state plant
/// converges in a few dozen; a matrix with an infinite or NaN entry never
/// does (nalgebra's own `complex_eigenvalues` loops forever on one).
pub const MAX_EIGEN_ITERATIONS: usize = 10_000;

/// The eigenvalues of `a` by a real Schur decomposition of at most
/// `max_iterations` (>= 1) QR sweeps; a matrix with a non-finite entry is
/// refused before any.
///
/// # Errors
/// [`ModelError::NoConvergence`](crate::ModelError::NoConvergence) past the cap or for a
/// non-finite matrix.
pub fn eigenvalues(
    a: DMatrix<f64>,
    max_iterations: usize,
) -> Result<DVector<Complex<f64>>, crate::ModelError> {
    let failed = crate::ModelError::NoConvergence {
        what: "the eigenvalues of the linearised plant",
        iterations: max_iterations,
        hint: "check that the model's stiffnesses, dampings and masses are of physical size",
    };
    if a.iter().any(|v| !v.is_finite()) || max_iterations == 0 {
        return Err(failed);
    }
    nalgebra::linalg::Schur::try_new(a, f64::EPSILON, max_iterations)
        .map(|s| s.complex_eigenvalues())
        .ok_or(failed)
}

/// The plant linearised about steady rolling on a smooth rail, with the
/// rail irregularity `h` as its input and the T-gamma wear number
/// `W = |T_c s|` (MODEL.md section 8) as its output:
///
/// `dx/dt = A x + b_h h + b_r dh/dt`, `dW = c x + d_h h + d_r dh/dt`.
///
/// The input `h` enters through the contact compression
/// `delta = z_t + h - z_w` and its rate; `W` changes with the creepage
/// `s = eps0 - r dphi / v` and with the normal force `N`. This is what the
/// linear corrugation-growth model needs for a time-invariant
/// (continuously supported, passive) track: the frequency response from
/// `h` to `W` ([`wear_response`](Self::wear_response)).
#[derive(Debug, Clone, PartialEq)]
pub struct WearLinearisation {
    /// State dimension n.
    pub dim: usize,
    /// Vehicle speed v [m/s].
    pub speed: f64,
    /// The steady state the plant was linearised about.
    pub state: Vec<f64>,
    /// The Jacobian A, column-major `n * n` [1/s].
    pub jacobian: Vec<f64>,
    /// `b_h = df/dh`, per metre of irregularity.
    pub input_h: Vec<f64>,
    /// `b_r = df/d(dh/dt)`, per m/s of irregularity rate.
    pub input_rate: Vec<f64>,
    /// `c = dW/dx`, the wear number's gradient in the states.
    pub wear_state: Vec<f64>,
    /// `d_h = dW/dh` [J/m per m].
    pub wear_h: f64,
    /// `d_r = dW/d(dh/dt)` [J/m per m/s].
    pub wear_rate: f64,
    /// The steady wear number `W0 = |F(eps0, P) eps0|` [J/m].
    pub steady_wear_number: f64,
}

impl WearLinearisation {
    /// The complex wear-number response `W / h` [J/m per m of irregularity]
    /// to a harmonic rail irregularity `h = H exp(i k xi)` of wavenumber
    /// `k` [rad/m] passed at speed v (angular frequency `omega = v k`), in
    /// steady state: `c (i omega - A)^-1 (b_h + i omega b_r) + d_h + i omega d_r`.
    /// `None` if `i omega - A` is singular (an undamped mode at exactly
    /// that frequency).
    #[must_use]
    pub fn wear_response(&self, wavenumber: f64) -> Option<Complex<f64>> {
        let n = self.dim;
        let omega = self.speed * wavenumber;
        let iw = Complex::new(0.0, omega);
        let m = DMatrix::from_fn(n, n, |r, c| {
            let a = Complex::new(-self.jacobian[r + c * n], 0.0);
            if r == c { a + iw } else { a }
        });
        let b = DVector::from_fn(n, |r, _| {
            Complex::new(self.input_h[r], 0.0) + iw * self.input_rate[r]
        });
        let x = m.lu().solve(&b)?;
        let mut w = Complex::new(self.wear_h, 0.0) + iw * self.wear_rate;
        for (c, xi) in self.wear_state.iter().zip(x.iter()) {
            w += xi * *c;
        }
        Some(w)
    }
}

/// Linearises the wear number of `plant` about steady rolling on a smooth
/// rail (see [`WearLinearisation`]).
///
/// # Errors
/// [`ModelError::NoConvergence`](crate::ModelError::NoConvergence) when the
/// steady state does not converge;
/// [`ModelError::Conflict`](crate::ModelError::Conflict) for a plant that is not time-invariant: a
/// segment on discrete sleepers with a stiffness variation, a semi-active
/// device (its clipped law has no linearisation), or more than one
/// segment (the plant changes along the track).
pub fn wear_linearisation(plant: &Plant) -> Result<WearLinearisation, crate::ModelError> {
    let segments = plant.segments();
    if segments.len() != 1 {
        return Err(crate::ModelError::Conflict {
            key: "track.segments".into(),
            reason: "the linear growth model needs one continuously supported segment",
        });
    }
    let seg = &segments[0];
    if seg.variation != 0.0 && seg.sleeper_wavenumber != 0.0 {
        return Err(crate::ModelError::Conflict {
            key: "track.segments[0].support".into(),
            reason: "the linear growth model needs continuous support (a time-invariant plant)",
        });
    }
    if seg.device.is_some() {
        return Err(crate::ModelError::Conflict {
            key: "track.segments[0].device".into(),
            reason: "the linear growth model needs a passive track (the device law is clipped)",
        });
    }
    let l = plant.layout();
    let n = l.dim;
    let state = plant.unexcited_equilibrium(0.0)?;
    let p = plant.point(0.0, &state, Branch::Right, Excitation::Off);
    let mut jacobian = vec![0.0; n * n];
    plant.jacobian_at(&p, &mut jacobian);
    let nd = p.contact.normal.d_compression;
    let nr = p.contact.normal.d_rate;
    let fs = p.contact.creep.d_creepage;
    let fnl = p.contact.creep.d_normal;
    let radius = plant.radius();
    let speed = plant.speed();
    let mut input_h = vec![0.0; n];
    let mut input_rate = vec![0.0; n];
    // h enters only through delta = z_t + h - z_w (and its rate): the
    // columns of the Jacobian's contact terms.
    for (i, m) in plant.vertical_modes().iter().enumerate() {
        input_h[2 * i + 1] = m.participation * nd / m.mass;
        input_rate[2 * i + 1] = m.participation * nr / m.mass;
    }
    input_h[l.track + 1] = -nd / seg.mass;
    input_rate[l.track + 1] = -nr / seg.mass;
    for (j, m) in plant.torsional_modes().iter().enumerate() {
        let c = m.participation * radius / m.mass;
        input_h[l.torsion + 2 * j + 1] = c * fnl * nd;
        input_rate[l.torsion + 2 * j + 1] = c * fnl * nr;
    }
    // W = F(s, N) s: dW = (F_s s + F) ds + F_N s dN, taken with the sign
    // of the steady W so that it is the change of |W|.
    let s0 = p.contact.creepage;
    let w0 = p.contact.creep.force * s0;
    let sign = if w0 < 0.0 { -1.0 } else { 1.0 };
    let dw_ds = sign * (fs * s0 + p.contact.creep.force);
    let dw_dn = sign * fnl * s0;
    let mut wear_state = vec![0.0; n];
    for (i, m) in plant.vertical_modes().iter().enumerate() {
        wear_state[2 * i] = -dw_dn * nd * m.participation;
        wear_state[2 * i + 1] = -dw_dn * nr * m.participation;
    }
    wear_state[l.track] = dw_dn * nd;
    wear_state[l.track + 1] = dw_dn * nr;
    for (j, m) in plant.torsional_modes().iter().enumerate() {
        wear_state[l.torsion + 2 * j + 1] = -dw_ds * radius * m.participation / speed;
    }
    Ok(WearLinearisation {
        dim: n,
        speed,
        state,
        jacobian,
        input_h,
        input_rate,
        wear_state,
        wear_h: dw_dn * nd,
        wear_rate: dw_dn * nr,
        steady_wear_number: w0.abs(),
    })
}
