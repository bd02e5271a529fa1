//! The modal formulation of the flexible track (TRACK.md 1.6): the track
//! without the wheel is linear and time-invariant, `M q'' + C q' + K q = f`,
//! so its modes are computed once, those up to a cut-off frequency `f_cut`
//! are kept, and the wheel couples to them through the mode shapes
//! interpolated at `x_w` with the element's shape functions.
//!
//! # The modes
//! The undamped generalised eigenproblem `K phi = omega^2 M phi`, with `M`
//! the consistent mass (or the plant's HRZ lumped mass), solved densely
//! once: `M = L L^T` (Cholesky), the symmetric `A = L^-1 K L^-T`, its
//! eigen-decomposition `A = V Lambda V^T`, `Phi = L^-T V`. The shapes are
//! mass-normalised (`Phi^T M Phi = I`, `Phi^T K Phi = Lambda`), so a modal
//! coordinate `eta_k` has the unit m kg^(1/2).
//!
//! # The damping (a Galerkin projection, not an assumption)
//! The track's viscous damping (pads, ballast, `beta_r K_r`) is not
//! proportional to `M` or `K`, so the modes do not decouple it: the modal
//! damping is the full projection `D = Phi^T C Phi` (`m x m`, dense), used
//! as it is. With every mode kept the formulation is the FE system in other
//! coordinates; truncation is the only approximation.
//!
//! # The static correction under the wheel
//! Truncation leaves out the modes above `f_cut`, whose response to a
//! load far below their frequencies is static: the rail under the wheel
//! is too stiff by the residual compliance
//! `c_r(x) = N(s)^T (K^-1 - Phi Lambda^-1 Phi^T)_e N(s)` (the element's
//! 4 x 4 block of the residual flexibility, precomputed per element), and
//! it varies within a bay and an element, so without it the sleeper- and
//! node-passing excitation is wrong by percents of the dynamic force even
//! at 16 kHz. The plant adds the residual's quasi-static deflection
//! `-c_r(x_w) N` to the rail deflection under the wheel (the modal
//! acceleration correction, massless: it changes the contact stiffness in
//! series, not the inertia; the contact damper sees the modal rate only).
//! With every mode kept, `c_r = 0` to round-off.
//!
//! # Cost
//! The decomposition is `O(n^3)` in the track's `n` degrees of freedom with
//! dense `n x n` matrices: about a second for the ~1000 DOFs of the
//! experiments' track, refused above [`MAX_MODAL_DOFS`] (use the full FE
//! formulation, or fewer bays). The right-hand side costs `O(m^2)` (the
//! damping) plus `O(m)` per contact or device DOF.

// The dense loops index several arrays with one position, as the formulas do.
#![allow(clippy::needless_range_loop)]

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{
    LltRegularization, cholesky_in_place, cholesky_in_place_scratch,
};
use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Mat, Par};

use super::assembly::FlexibleTrack;
use crate::error::ModelError;

/// Largest number of track degrees of freedom for which the modes are
/// computed (dense `n x n` matrices: 4000 DOFs are 128 MB each and about a
/// minute of decomposition).
pub const MAX_MODAL_DOFS: usize = 4000;

/// Default cut-off frequency `f_cut` \[Hz\] of the modal formulation
/// (TRACK.md 1.6: 3-5 kHz).
pub const DEFAULT_MODAL_CUTOFF: f64 = 4000.0;

/// The track's mass-normalised modes up to a cut-off frequency, with the
/// projected damping (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct ModalBasis {
    cutoff: f64,
    dofs: usize,
    modes: usize,
    frequencies: Vec<f64>,
    omega_squared: Vec<f64>,
    /// `Phi` row-major: the `modes` values of DOF `i` at `i * modes`.
    shapes: Vec<f64>,
    /// `D = Phi^T C Phi`, row-major `modes x modes`.
    damping: Vec<f64>,
    /// Per element, the 4 x 4 residual flexibility block
    /// `(K^-1 - Phi Lambda^-1 Phi^T)` on its DOFs `[w_e, theta_e, w_e+1,
    /// theta_e+1]` (zero rows for eliminated DOFs) \[m/N\], \[rad/N\], ...
    residual: Vec<[[f64; 4]; 4]>,
}

impl ModalBasis {
    /// The modes of `track` with natural frequency up to `cutoff` \[Hz\],
    /// for the mass matrix given by its values in the track's pattern
    /// (`mass`, e.g. [`FlexibleTrack::mass`]) or, when `lumped` is given, by
    /// that diagonal (one value per DOF, \[kg\] or \[kg m^2\]).
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] for a `cutoff` that is not positive and
    /// finite (key `formulation.cutoff`), below the track's lowest mode, or
    /// a track with more than [`MAX_MODAL_DOFS`] DOFs (key `track dofs`);
    /// [`ModelError::LinearSolve`] if `M` is not positive definite, the
    /// eigen-decomposition fails or `K` is not positive definite.
    pub fn new(
        track: &FlexibleTrack,
        lumped: Option<&[f64]>,
        cutoff: f64,
    ) -> Result<Self, ModelError> {
        if !cutoff.is_finite() || cutoff <= 0.0 {
            return Err(ModelError::OutOfRange {
                key: "formulation.cutoff".into(),
                value: cutoff,
                valid: "a cut-off frequency > 0 Hz (TRACK.md: 3000-5000)",
            });
        }
        let n = track.dofs().len();
        if n > MAX_MODAL_DOFS {
            return Err(ModelError::OutOfRange {
                key: "track dofs".into(),
                value: n as f64,
                valid: "at most 4000 track DOFs for the modal formulation's dense \
                        eigen-decomposition (use the full FE formulation, or fewer bays)",
            });
        }
        let pattern = track.pattern();
        let dense = |values: &[f64]| {
            let mut a = Mat::<f64>::zeros(n, n);
            let starts = pattern.col_starts();
            let rows = pattern.row_indices();
            for c in 0..n {
                for k in starts[c]..starts[c + 1] {
                    a[(rows[k], c)] = values[k];
                }
            }
            a
        };
        let stiffness = dense(&track.stiffness());
        // A = L^-1 K L^-T with M = L L^T; Phi = L^-T V.
        let (a, factor) = match lumped {
            Some(m) => {
                let scale: Vec<f64> = m.iter().map(|v| 1.0 / v.sqrt()).collect();
                let a = Mat::from_fn(n, n, |i, j| scale[i] * stiffness[(i, j)] * scale[j]);
                (a, Factor::Diagonal(scale))
            }
            None => {
                let mut l = dense(track.mass());
                let par = Par::Seq;
                let mut buffer =
                    MemBuffer::new(cholesky_in_place_scratch::<f64>(n, par, Default::default()));
                cholesky_in_place(
                    l.as_mut(),
                    LltRegularization::default(),
                    par,
                    MemStack::new(&mut buffer),
                    Default::default(),
                )
                .map_err(|e| ModelError::LinearSolve {
                    what: "Cholesky factorisation of the mass matrix (modal formulation)",
                    reason: format!("{e:?}"),
                })?;
                for j in 0..n {
                    for i in 0..j {
                        l[(i, j)] = 0.0;
                    }
                }
                let mut x = stiffness;
                solve_lower_triangular_in_place(l.as_ref(), x.as_mut(), par);
                let mut a = x.transpose().to_owned();
                solve_lower_triangular_in_place(l.as_ref(), a.as_mut(), par);
                (a, Factor::Cholesky(l))
            }
        };
        let a = Mat::from_fn(n, n, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
        let par = Par::Seq;
        let mut values = Diag::<f64>::zeros(n);
        let mut vectors = Mat::<f64>::zeros(n, n);
        let mut buffer = MemBuffer::new(self_adjoint_evd_scratch::<f64>(
            n,
            ComputeEigenvectors::Yes,
            par,
            Default::default(),
        ));
        self_adjoint_evd(
            a.as_ref(),
            values.as_mut(),
            Some(vectors.as_mut()),
            par,
            MemStack::new(&mut buffer),
            Default::default(),
        )
        .map_err(|e| ModelError::LinearSolve {
            what: "eigen-decomposition of the track (modal formulation)",
            reason: format!("{e:?}"),
        })?;
        let two_pi = 2.0 * std::f64::consts::PI;
        let lambda: Vec<f64> = (0..n).map(|k| values[k]).collect();
        if let Some(k) = lambda.iter().position(|l| l.is_nan() || *l <= 0.0) {
            return Err(ModelError::LinearSolve {
                what: "eigen-decomposition of the track (modal formulation)",
                reason: format!(
                    "eigenvalue {k} is {} (the track's stiffness must be positive definite: \
                     clamped or supported ends)",
                    lambda[k]
                ),
            });
        }
        let kept = lambda
            .iter()
            .take_while(|l| l.sqrt() / two_pi <= cutoff)
            .count();
        if kept == 0 {
            return Err(ModelError::OutOfRange {
                key: "formulation.cutoff".into(),
                value: cutoff,
                valid: "a cut-off above the track's lowest natural frequency",
            });
        }
        let mut phi = Mat::from_fn(n, kept, |i, k| vectors[(i, k)]);
        match &factor {
            Factor::Diagonal(scale) => {
                for k in 0..kept {
                    for i in 0..n {
                        phi[(i, k)] *= scale[i];
                    }
                }
            }
            Factor::Cholesky(l) => {
                solve_upper_triangular_in_place(l.transpose(), phi.as_mut(), par);
            }
        }
        // One sign per mode: its largest deflection component positive, so
        // the basis does not depend on the eigen-solver's sign choice.
        for k in 0..kept {
            let mut big = 0.0_f64;
            for i in 0..n {
                if phi[(i, k)].abs() > big.abs() {
                    big = phi[(i, k)];
                }
            }
            if big < 0.0 {
                for i in 0..n {
                    phi[(i, k)] = -phi[(i, k)];
                }
            }
        }
        let mut shapes = vec![0.0; n * kept];
        for i in 0..n {
            for k in 0..kept {
                shapes[i * kept + k] = phi[(i, k)];
            }
        }
        // D = Phi^T (C Phi), C sparse.
        let damping_values = track.damping();
        let starts = pattern.col_starts();
        let rows = pattern.row_indices();
        let mut c_phi = vec![0.0; n * kept];
        for c in 0..n {
            for p in starts[c]..starts[c + 1] {
                let (r, v) = (rows[p], damping_values[p]);
                for k in 0..kept {
                    c_phi[r * kept + k] += v * shapes[c * kept + k];
                }
            }
        }
        let mut damping = vec![0.0; kept * kept];
        for i in 0..n {
            let row = &shapes[i * kept..(i + 1) * kept];
            let cp = &c_phi[i * kept..(i + 1) * kept];
            for a in 0..kept {
                let ra = row[a];
                if ra != 0.0 {
                    for b in 0..kept {
                        damping[a * kept + b] += ra * cp[b];
                    }
                }
            }
        }
        let omega_squared = lambda[..kept].to_vec();
        let residual = residual_flexibility(track, &shapes, &omega_squared)?;
        Ok(Self {
            cutoff,
            dofs: n,
            modes: kept,
            frequencies: omega_squared.iter().map(|l| l.sqrt() / two_pi).collect(),
            omega_squared,
            shapes,
            damping,
            residual,
        })
    }

    /// The residual compliance `c_r = N^T R_e N` \[m/N\] (>= 0) of element
    /// `element` at the shape-function values `shape` (see the module
    /// documentation); 0 for an element index off the track.
    #[must_use]
    pub fn residual_compliance(&self, element: usize, shape: &[f64; 4]) -> f64 {
        let Some(r) = self.residual.get(element) else {
            return 0.0;
        };
        let mut c = 0.0;
        for a in 0..4 {
            for b in 0..4 {
                c += shape[a] * r[a][b] * shape[b];
            }
        }
        c.max(0.0)
    }

    /// The cut-off frequency `f_cut` \[Hz\].
    #[must_use]
    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }

    /// Number of modes kept, `m`.
    #[must_use]
    pub fn mode_count(&self) -> usize {
        self.modes
    }

    /// Number of track degrees of freedom `n` the shapes span.
    #[must_use]
    pub fn dof_count(&self) -> usize {
        self.dofs
    }

    /// Natural frequencies of the kept modes \[Hz\], ascending.
    #[must_use]
    pub fn frequencies(&self) -> &[f64] {
        &self.frequencies
    }

    /// `omega_k^2` of the kept modes \[1/s^2\] (the modal stiffness of a
    /// mass-normalised mode).
    #[must_use]
    pub fn omega_squared(&self) -> &[f64] {
        &self.omega_squared
    }

    /// The row of `Phi` of track DOF `dof`: the `m` modes' values there
    /// \[m kg^-1/2\] (or \[rad kg^-1/2\] for a rotation).
    #[must_use]
    pub fn shape_row(&self, dof: usize) -> &[f64] {
        &self.shapes[dof * self.modes..(dof + 1) * self.modes]
    }

    /// The projected damping `D = Phi^T C Phi` \[1/s\], row-major `m x m`.
    #[must_use]
    pub fn damping(&self) -> &[f64] {
        &self.damping
    }

    /// The physical track displacements `q = Phi eta` of the modal
    /// coordinates `eta` (length `m`) into `q` (length `n`).
    pub fn physical(&self, eta: &[f64], q: &mut [f64]) {
        for (i, qi) in q.iter_mut().enumerate() {
            *qi = dot(self.shape_row(i), eta);
        }
    }

    /// The value at DOF `dof` of the field with modal coordinates `eta`.
    #[must_use]
    pub fn at_dof(&self, dof: usize, eta: &[f64]) -> f64 {
        dot(self.shape_row(dof), eta)
    }
}

/// Every element's block of `K^-1 - Phi Lambda^-1 Phi^T`: one sparse LU of
/// `K` and a solve (with one step of iterative refinement) per rail DOF.
fn residual_flexibility(
    track: &FlexibleTrack,
    shapes: &[f64],
    omega_squared: &[f64],
) -> Result<Vec<[[f64; 4]; 4]>, ModelError> {
    let n = track.dofs().len();
    let m = omega_squared.len();
    let stiffness = track.stiffness();
    let mut lu = super::SparseLu::<f64>::analyse(track.pattern())?;
    lu.factor(&stiffness)?;
    // Columns of K^-1 for the DOFs some element touches, solved once each.
    let mut columns: std::collections::BTreeMap<usize, Vec<f64>> = Default::default();
    let elements = track.element_count();
    for e in 0..elements {
        for d in track.element_dofs(e).into_iter().flatten() {
            if columns.contains_key(&d) {
                continue;
            }
            let mut unit = vec![0.0; n];
            unit[d] = 1.0;
            let mut x = unit.clone();
            lu.solve_in_place(&mut x)?;
            let mut kx = vec![0.0; n];
            super::multiply(track.pattern(), &stiffness, &x, &mut kx);
            let mut r: Vec<f64> = unit.iter().zip(&kx).map(|(a, b)| a - b).collect();
            lu.solve_in_place(&mut r)?;
            x.iter_mut().zip(&r).for_each(|(a, b)| *a += b);
            columns.insert(d, x);
        }
    }
    let row = |i: usize| &shapes[i * m..(i + 1) * m];
    let mut blocks = Vec::with_capacity(elements);
    for e in 0..elements {
        let dofs = track.element_dofs(e);
        let mut block = [[0.0; 4]; 4];
        for a in 0..4 {
            for b in 0..4 {
                if let (Some(i), Some(j)) = (dofs[a], dofs[b]) {
                    let exact = columns.get(&j).map_or(0.0, |c| c[i]);
                    let modal: f64 = row(i)
                        .iter()
                        .zip(row(j))
                        .zip(omega_squared)
                        .map(|((p, q), l)| p * q / l)
                        .sum();
                    block[a][b] = exact - modal;
                }
            }
        }
        blocks.push(block);
    }
    Ok(blocks)
}

/// How the mass matrix was factored: `M^-1/2` of a diagonal, or `L`.
enum Factor {
    Diagonal(Vec<f64>),
    Cholesky(Mat<f64>),
}

pub(super) use crate::lanes::dot;
