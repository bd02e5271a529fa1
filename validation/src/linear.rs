//! Linear systems `y' = A y` with their exact solution `exp(A t) y0`.

use nalgebra::{DMatrix, DVector};
use railwear_ode::{OdeSystem, RhsError};

/// Why a [`LinearSystem`] could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum LinearSystemError {
    /// The matrix is not square or is empty.
    NotSquare,
    /// The mixing matrix of [`LinearSystem::from_spectrum`] is singular or has the wrong size.
    SingularMixing,
}

/// `y' = A y` with a dense matrix `A`; the Jacobian is `A`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearSystem {
    a: DMatrix<f64>,
}

impl LinearSystem {
    /// The system with matrix `a`.
    ///
    /// # Errors
    /// [`LinearSystemError::NotSquare`].
    pub fn new(a: DMatrix<f64>) -> Result<Self, LinearSystemError> {
        if a.nrows() != a.ncols() || a.nrows() == 0 {
            return Err(LinearSystemError::NotSquare);
        }
        Ok(Self { a })
    }

    /// `A = Q D Q^-1`, with `D` block diagonal: a 1x1 block per real
    /// eigenvalue, a 2x2 block `[[re, im], [-im, re]]` per complex pair
    /// `re +- i im`. `mixing` is `Q` (n x n, n = reals + 2 pairs).
    ///
    /// # Errors
    /// [`LinearSystemError::SingularMixing`].
    pub fn from_spectrum(
        real: &[f64],
        pairs: &[(f64, f64)],
        mixing: &DMatrix<f64>,
    ) -> Result<Self, LinearSystemError> {
        let n = real.len() + 2 * pairs.len();
        if mixing.nrows() != n || mixing.ncols() != n || n == 0 {
            return Err(LinearSystemError::SingularMixing);
        }
        let mut d = DMatrix::zeros(n, n);
        for (i, &l) in real.iter().enumerate() {
            d[(i, i)] = l;
        }
        for (k, &(re, im)) in pairs.iter().enumerate() {
            let i = real.len() + 2 * k;
            d[(i, i)] = re;
            d[(i + 1, i + 1)] = re;
            d[(i, i + 1)] = im;
            d[(i + 1, i)] = -im;
        }
        let inv = mixing
            .clone()
            .try_inverse()
            .ok_or(LinearSystemError::SingularMixing)?;
        Self::new(mixing * d * inv)
    }

    /// The matrix `A`.
    #[must_use]
    pub fn matrix(&self) -> &DMatrix<f64> {
        &self.a
    }

    /// The exact solution `exp(A t) y0` (nalgebra's scaling-and-squaring Pade
    /// exponential, accurate to about 1e-13 relative for the norms used here).
    #[must_use]
    pub fn exact(&self, t: f64, y0: &[f64]) -> Vec<f64> {
        let e = (&self.a * t).exp();
        (e * DVector::from_column_slice(y0)).as_slice().to_vec()
    }
}

impl OdeSystem for LinearSystem {
    fn dim(&self) -> usize {
        self.a.nrows()
    }
    fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        let n = self.a.nrows();
        for (i, d) in dydt.iter_mut().enumerate().take(n) {
            *d = (0..n).map(|j| self.a[(i, j)] * y[j]).sum();
        }
        Ok(())
    }
    fn has_jacobian(&self) -> bool {
        true
    }
    fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut [f64]) -> Result<(), RhsError> {
        // nalgebra stores column-major, the layout the trait asks for.
        jac.copy_from_slice(self.a.as_slice());
        Ok(())
    }
}

/// Two masses on springs and dampers, a miniature of the wheel (m1 on a
/// grounded spring) on the track (m2), coupled by a contact spring:
/// states `[x1, x2, v1, v2]`.
///
/// Defaults give modes near 110 Hz and 480 Hz with damping ratios of a few
/// per cent (wheel 600 kg on 2.9e8 N/m, track 150 kg on 1e8 N/m, contact
/// 1e9 N/m), from an initial compression of 1 mm.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoDofLinear {
    system: LinearSystem,
    /// Initial state `[x1, x2, v1, v2]` [m, m, m/s, m/s].
    pub y0: [f64; 4],
}

impl Default for TwoDofLinear {
    fn default() -> Self {
        Self::new([600.0, 150.0], [2.87e8, 1e8], [1.0e9], [1.7e4, 5e4], [3e2])
    }
}

impl TwoDofLinear {
    /// Masses `m` \[kg\], ground springs `k` [N/m], coupling spring `kc`
    /// [N/m], ground dampers `b` [N s/m], coupling damper `bc` [N s/m].
    #[must_use]
    pub fn new(m: [f64; 2], k: [f64; 2], kc: [f64; 1], b: [f64; 2], bc: [f64; 1]) -> Self {
        let mut a = DMatrix::zeros(4, 4);
        a[(0, 2)] = 1.0;
        a[(1, 3)] = 1.0;
        let (kc, bc) = (kc[0], bc[0]);
        a[(2, 0)] = -(k[0] + kc) / m[0];
        a[(2, 1)] = kc / m[0];
        a[(2, 2)] = -(b[0] + bc) / m[0];
        a[(2, 3)] = bc / m[0];
        a[(3, 0)] = kc / m[1];
        a[(3, 1)] = -(k[1] + kc) / m[1];
        a[(3, 2)] = bc / m[1];
        a[(3, 3)] = -(b[1] + bc) / m[1];
        Self {
            system: LinearSystem { a },
            y0: [1e-3, 0.0, 0.0, 0.0],
        }
    }

    /// The exact solution at `t` from [`y0`](Self::y0).
    #[must_use]
    pub fn exact(&self, t: f64) -> Vec<f64> {
        self.system.exact(t, &self.y0)
    }

    /// The underlying linear system.
    #[must_use]
    pub fn linear(&self) -> &LinearSystem {
        &self.system
    }
}

impl OdeSystem for TwoDofLinear {
    fn dim(&self) -> usize {
        4
    }
    fn has_jacobian(&self) -> bool {
        true
    }
    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        self.system.rhs(t, y, dydt)
    }
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut [f64]) -> Result<(), RhsError> {
        self.system.jacobian(t, y, jac)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A diagonal system's exponential is the exponential of its entries;
    /// the Pade exponential must match to round-off (1e-14 relative).
    #[test]
    fn exponential_of_diagonal_system() {
        let s = LinearSystem::from_spectrum(&[-1.0, -1e3], &[], &DMatrix::identity(2, 2)).unwrap();
        let y = s.exact(0.5, &[1.0, 2.0]);
        assert!((y[0] - (-0.5f64).exp()).abs() < 1e-14);
        assert!(y[1].abs() < 1e-200);
    }

    /// A rotation block `[[0, w], [-w, 0]]` turns [1, 0] into [cos wt, -sin wt].
    #[test]
    fn exponential_of_rotation_block() {
        let s = LinearSystem::from_spectrum(&[], &[(0.0, 3.0)], &DMatrix::identity(2, 2)).unwrap();
        let y = s.exact(0.7, &[1.0, 0.0]);
        assert!((y[0] - (2.1f64).cos()).abs() < 1e-13);
        assert!((y[1] + (2.1f64).sin()).abs() < 1e-13);
    }

    #[test]
    fn singular_mixing_is_an_error() {
        let q = DMatrix::zeros(2, 2);
        assert_eq!(
            LinearSystem::from_spectrum(&[-1.0, -2.0], &[], &q),
            Err(LinearSystemError::SingularMixing)
        );
    }
}
