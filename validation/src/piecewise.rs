//! A linear system with piecewise-constant forcing: the stop-time test.

use nalgebra::{DMatrix, DVector};
use railwear_ode::{OdeSystem, RhsError};

use crate::LinearSystem;

/// `y' = A y + b_k` for `t` in `[t_k, t_{k+1})`, where `t_1 < t_2 < ...` are
/// the [`breaks`](Self::breaks) (stop times) and `b_0` holds before the first.
///
/// [`OdeSystem::rhs`] takes the piece starting at `t` (right branch),
/// [`OdeSystem::rhs_left`] the one ending there, so an integrator that
/// evaluates the wrong branch at a stop time makes an O(h) error that the
/// exact solution exposes.
#[derive(Debug, Clone, PartialEq)]
pub struct PiecewiseForcing {
    system: LinearSystem,
    breaks: Vec<f64>,
    forcing: Vec<Vec<f64>>,
}

impl PiecewiseForcing {
    /// The system with matrix from `system`, strictly increasing `breaks`
    /// and `breaks.len() + 1` forcing vectors of the system's dimension.
    /// Returns `None` when the sizes or the order do not fit.
    #[must_use]
    pub fn new(system: LinearSystem, breaks: Vec<f64>, forcing: Vec<Vec<f64>>) -> Option<Self> {
        let n = system.dim();
        let ordered = breaks.windows(2).all(|w| w[0] < w[1]);
        let sized = forcing.len() == breaks.len() + 1 && forcing.iter().all(|b| b.len() == n);
        (ordered && sized).then_some(Self {
            system,
            breaks,
            forcing,
        })
    }

    /// The [`TwoDofLinear`](crate::TwoDofLinear) matrix with
    /// piecewise-constant accelerations \[m/s^2\] on both masses, jumping at
    /// the irregular breaks [`Self::IRREGULAR_BREAKS`] (no fixed step grid
    /// lands on them by itself), and its initial state. Jumps of 30-140
    /// m/s^2 against a response of about 1 m/s make a wrong branch at a
    /// break an error of about `h * 1e2 / 6`, far above a method's own error.
    #[must_use]
    pub fn irregular_two_dof() -> (Self, Vec<f64>) {
        let s = crate::TwoDofLinear::default();
        let forcing = vec![
            vec![0.0, 0.0, 0.0, 0.0],
            vec![0.0, 0.0, 50.0, -30.0],
            vec![0.0, 0.0, -20.0, 80.0],
            vec![0.0, 0.0, 120.0, -60.0],
            vec![0.0, 0.0, 10.0, 0.0],
            vec![0.0, 0.0, -60.0, -40.0],
        ];
        let problem = Self {
            system: s.linear().clone(),
            breaks: Self::IRREGULAR_BREAKS.to_vec(),
            forcing,
        };
        (problem, s.y0.to_vec())
    }

    /// Breaks of [`Self::irregular_two_dof`] \[s\].
    pub const IRREGULAR_BREAKS: [f64; 5] = [0.00317, 0.00731, 0.0089, 0.01129, 0.01577];

    /// The times where the forcing jumps \[s\].
    #[must_use]
    pub fn breaks(&self) -> &[f64] {
        &self.breaks
    }

    fn piece_right(&self, t: f64) -> usize {
        self.breaks.partition_point(|&b| b <= t)
    }

    fn piece_left(&self, t: f64) -> usize {
        self.breaks.partition_point(|&b| b < t)
    }

    /// The exact solution at `t >= t0` from `y(t0) = y0`, propagated piece by
    /// piece with the exponential of the augmented matrix `[[A, b], [0, 0]]`.
    #[must_use]
    pub fn exact(&self, t0: f64, y0: &[f64], t: f64) -> Vec<f64> {
        let n = self.system.dim();
        let mut y = DVector::from_column_slice(y0);
        let mut t_now = t0;
        while t_now < t {
            let k = self.piece_right(t_now);
            let t_next = self.breaks.get(k).copied().unwrap_or(f64::INFINITY).min(t);
            let tau = t_next - t_now;
            let mut aug = DMatrix::zeros(n + 1, n + 1);
            aug.view_mut((0, 0), (n, n)).copy_from(self.system.matrix());
            for i in 0..n {
                aug[(i, n)] = self.forcing[k][i];
            }
            let e = (aug * tau).exp();
            let mut z = DVector::zeros(n + 1);
            z.rows_mut(0, n).copy_from(&y);
            z[n] = 1.0;
            let z = e * z;
            y = z.rows(0, n).into_owned();
            t_now = t_next;
        }
        y.as_slice().to_vec()
    }

    fn rhs_piece(&self, k: usize, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        self.system.rhs(t, y, dydt)?;
        for (d, b) in dydt.iter_mut().zip(&self.forcing[k]) {
            *d += b;
        }
        Ok(())
    }
}

impl OdeSystem for PiecewiseForcing {
    fn dim(&self) -> usize {
        self.system.dim()
    }
    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        self.rhs_piece(self.piece_right(t), t, y, dydt)
    }
    fn rhs_left(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        self.rhs_piece(self.piece_left(t), t, y, dydt)
    }
    fn has_jacobian(&self) -> bool {
        true
    }
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut [f64]) -> Result<(), RhsError> {
        self.system.jacobian(t, y, jac)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Scalar y' = -y + b with b = 1 then 0 at t = 1: y(2) from y(0) = 0 is
    /// (1 - e^-1) e^-1.
    #[test]
    fn exact_matches_scalar_closed_form() {
        let a = LinearSystem::new(DMatrix::from_element(1, 1, -1.0)).unwrap();
        let p = PiecewiseForcing::new(a, vec![1.0], vec![vec![1.0], vec![0.0]]).unwrap();
        let y = p.exact(0.0, &[0.0], 2.0);
        let e1 = (-1.0f64).exp();
        assert!((y[0] - (1.0 - e1) * e1).abs() < 1e-14);
        let mut d = [0.0];
        p.rhs(1.0, &[0.0], &mut d).unwrap();
        assert_eq!(d[0], 0.0);
        p.rhs_left(1.0, &[0.0], &mut d).unwrap();
        assert_eq!(d[0], 1.0);
    }
}
