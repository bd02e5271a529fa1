//! A chain of masses on grounded springs, lightly damped, with weakly
//! nonlinear coupling: the stand-in for a flexible track's spectrum (modes
//! from tens of Hz to tens of kHz, all lightly damped) with an exact sparse
//! Jacobian.

use railwear_ode::{OdeSystem, RhsError, SparsityPattern};

/// `N` masses `m` \[kg\], mass `i` on a ground spring `k_i` \[N/m\] and a
/// ground dashpot `c_i = 2 zeta sqrt(k_i m)` \[N s/m\] (every mass alone is an
/// oscillator of damping ratio `zeta`), neighbours coupled by springs with
/// force `k_c d + k_3 d^3` for the extension `d = x_{i+1} - x_i` \[m\].
/// The ground stiffnesses are spaced so that the uncoupled natural
/// frequencies run geometrically from `f_low` to `f_high` \[Hz\].
///
/// State `y = (x_0 .. x_{N-1}, v_0 .. v_{N-1})` (displacements \[m\], then
/// velocities \[m/s\]). The Jacobian has `2 + 3` entries per mass
/// (`dx_i'/dv_i`, and `dv_i'/dx_{i-1}, dx_i, dx_{i+1}, dv_i`), declared by
/// [`OdeSystem::jacobian_pattern`] and filled by
/// [`OdeSystem::sparse_jacobian`]; the dense [`OdeSystem::jacobian`] is the
/// same matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct MassSpringChain {
    /// Mass of every node `m` \[kg\].
    pub mass: f64,
    /// Ground stiffness of each node `k_i` \[N/m\].
    pub ground_stiffness: Vec<f64>,
    /// Ground damping of each node `c_i` \[N s/m\].
    pub ground_damping: Vec<f64>,
    /// Linear coupling stiffness `k_c` \[N/m\].
    pub coupling: f64,
    /// Cubic coupling coefficient `k_3` \[N/m^3\].
    pub cubic: f64,
}

impl MassSpringChain {
    /// `n_masses` masses of 1 kg with natural frequencies from `f_low` to
    /// `f_high` \[Hz\], damping ratio `zeta`, coupling stiffness one tenth of
    /// the softest ground spring and a cubic term of `1e6 k_c` (so a 1 mm
    /// extension stiffens the coupling by 100 %).
    #[must_use]
    pub fn new(n_masses: usize, f_low: f64, f_high: f64, zeta: f64) -> Self {
        let mass = 1.0;
        let ratio = if n_masses > 1 {
            (f_high / f_low).powf(1.0 / (n_masses - 1) as f64)
        } else {
            1.0
        };
        let omega: Vec<f64> = (0..n_masses)
            .map(|i| 2.0 * std::f64::consts::PI * f_low * ratio.powi(i as i32))
            .collect();
        let ground_stiffness: Vec<f64> = omega.iter().map(|w| w * w * mass).collect();
        let ground_damping = ground_stiffness
            .iter()
            .map(|k| 2.0 * zeta * (k * mass).sqrt())
            .collect();
        let coupling = 0.1 * ground_stiffness.first().copied().unwrap_or(1.0);
        Self {
            mass,
            ground_stiffness,
            ground_damping,
            coupling,
            cubic: 1e6 * coupling,
        }
    }

    /// The test problem of the stiff-method comparison: 40 masses, 10 Hz to
    /// 20 kHz, 1 % damping.
    #[must_use]
    pub fn lightly_damped() -> Self {
        Self::new(40, 10.0, 20_000.0, 0.01)
    }

    /// Number of masses `N`.
    #[must_use]
    pub fn n_masses(&self) -> usize {
        self.ground_stiffness.len()
    }

    /// Initial state: every mass displaced by 1 mm, at rest.
    #[must_use]
    pub fn initial_state(&self) -> Vec<f64> {
        let n = self.n_masses();
        let mut y = vec![0.0; 2 * n];
        y[..n].iter_mut().for_each(|x| *x = 1e-3);
        y
    }

    /// Coupling force's derivative with respect to the extension `d`.
    fn coupling_slope(&self, d: f64) -> f64 {
        self.coupling + 3.0 * self.cubic * d * d
    }

    /// The `(row, column)` entries of the Jacobian.
    fn entries(&self) -> Vec<(usize, usize)> {
        let n = self.n_masses();
        let mut e = Vec::with_capacity(5 * n);
        for i in 0..n {
            e.push((i, n + i));
            e.push((n + i, i));
            e.push((n + i, n + i));
            if i > 0 {
                e.push((n + i, i - 1));
            }
            if i + 1 < n {
                e.push((n + i, i + 1));
            }
        }
        e
    }

    /// Visits every Jacobian entry with its value.
    fn for_each_entry(&self, y: &[f64], mut visit: impl FnMut(usize, usize, f64)) {
        let n = self.n_masses();
        let m = self.mass;
        for i in 0..n {
            visit(i, n + i, 1.0);
            let mut diag = -self.ground_stiffness[i] / m;
            if i > 0 {
                let s = self.coupling_slope(y[i] - y[i - 1]) / m;
                diag -= s;
                visit(n + i, i - 1, s);
            }
            if i + 1 < n {
                let s = self.coupling_slope(y[i + 1] - y[i]) / m;
                diag -= s;
                visit(n + i, i + 1, s);
            }
            visit(n + i, i, diag);
            visit(n + i, n + i, -self.ground_damping[i] / m);
        }
    }
}

impl OdeSystem for MassSpringChain {
    fn dim(&self) -> usize {
        2 * self.n_masses()
    }

    fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        let n = self.n_masses();
        let (x, v) = y.split_at(n);
        let (dx, dv) = dydt.split_at_mut(n);
        dx.copy_from_slice(v);
        for i in 0..n {
            dv[i] = -self.ground_stiffness[i] * x[i] - self.ground_damping[i] * v[i];
        }
        for i in 0..n.saturating_sub(1) {
            let d = x[i + 1] - x[i];
            let force = self.coupling * d + self.cubic * d * d * d;
            dv[i] += force;
            dv[i + 1] -= force;
        }
        dv.iter_mut().for_each(|a| *a /= self.mass);
        Ok(())
    }

    fn has_jacobian(&self) -> bool {
        true
    }

    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut [f64]) -> Result<(), RhsError> {
        let n2 = self.dim();
        jac.iter_mut().for_each(|v| *v = 0.0);
        self.for_each_entry(y, |r, c, v| jac[r + c * n2] = v);
        Ok(())
    }

    fn jacobian_pattern(&self, _t: f64) -> Option<SparsityPattern> {
        SparsityPattern::from_entries(self.dim(), &self.entries()).ok()
    }

    fn has_sparse_jacobian(&self) -> bool {
        true
    }

    fn sparse_jacobian(&self, t: f64, y: &[f64], values: &mut [f64]) -> Result<(), RhsError> {
        let Some(pattern) = self.jacobian_pattern(t) else {
            return Err(RhsError::Failed(
                "the chain's pattern could not be built".into(),
            ));
        };
        if values.len() != pattern.nnz() {
            return Err(RhsError::Failed(format!(
                "{} values for a pattern of {} non-zeros",
                values.len(),
                pattern.nnz()
            )));
        }
        let mut missing = None;
        self.for_each_entry(y, |r, c, v| match pattern.position(r, c) {
            Some(k) => values[k] = v,
            None => missing = Some((r, c)),
        });
        match missing {
            Some((r, c)) => Err(RhsError::Failed(format!(
                "entry ({r}, {c}) is not in the chain's pattern"
            ))),
            None => Ok(()),
        }
    }
}
