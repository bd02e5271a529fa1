//! Systems that are wrong on purpose, for the integrator conformance suite
//! and the per-method failure tests.

use railwear_ode::{OdeSystem, RhsError};

use crate::ForcedOscillator;

/// A system of dimension 0: every integrator must refuse it at `init`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Empty;

impl OdeSystem for Empty {
    fn dim(&self) -> usize {
        0
    }
    fn rhs(&self, _t: f64, _y: &[f64], _dydt: &mut [f64]) -> Result<(), RhsError> {
        Ok(())
    }
}

/// How [`FailsAfter`] fails.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failure {
    /// Returns [`RhsError::Failed`].
    Error,
    /// Writes NaN into the second derivative component (the velocity's
    /// derivative, an acceleration \[m/s^2\]).
    NaN,
}

/// The [`ForcedOscillator`] (300 Hz, states: displacement \[m\], velocity
/// \[m/s\]), failing in the way `how` says for every `t >= t_bad` \[s\].
#[derive(Debug, Clone)]
pub struct FailsAfter {
    /// The oscillator that is integrated before `t_bad`.
    pub inner: ForcedOscillator,
    /// First time at which the right-hand side fails \[s\].
    pub t_bad: f64,
    /// How it fails.
    pub how: Failure,
}

impl FailsAfter {
    /// The default oscillator failing from `t_bad` \[s\] on, in the way `how`.
    #[must_use]
    pub fn new(t_bad: f64, how: Failure) -> Self {
        Self {
            inner: ForcedOscillator::default(),
            t_bad,
            how,
        }
    }
}

impl OdeSystem for FailsAfter {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        self.inner.rhs(t, y, dydt)?;
        if t >= self.t_bad {
            match self.how {
                Failure::Error => return Err(RhsError::Failed(format!("refused at {t}"))),
                Failure::NaN => dydt[1] = f64::NAN,
            }
        }
        Ok(())
    }
}

/// Hides a system's analytic Jacobian, so an integrator falls back to its
/// finite differences (for checking that both paths agree).
#[derive(Debug, Clone)]
pub struct WithoutJacobian<S>(pub S);

impl<S: OdeSystem> OdeSystem for WithoutJacobian<S> {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        self.0.rhs(t, y, dydt)
    }
}
