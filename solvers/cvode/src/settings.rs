//! CVODE-specific knobs beyond the shared [`Options`](railwear_ode::Options).

use railwear_ode::OdeError;
use serde::{Deserialize, Serialize};

use crate::CvodeLinearSolver;

/// The largest BDF order CVODE implements.
pub const MAX_BDF_ORDER: u32 = 5;

/// Settings of CVODE's BDF method that the shared
/// [`Options`](railwear_ode::Options) do not cover.
///
/// ```
/// use railwear_cvode::CvodeSettings;
/// let settings = CvodeSettings::default().with_max_order(2);
/// assert_eq!(settings.max_order, 2);
/// assert!(!settings.stability_limit_detection);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[non_exhaustive]
pub struct CvodeSettings {
    /// Largest BDF order CVODE may use (1 to 5; default 5). Orders 3 to 5 are
    /// not A-stable: for lightly damped oscillations (eigenvalues near the
    /// imaginary axis) a lower cap, or
    /// [`stability_limit_detection`](Self::stability_limit_detection), keeps
    /// CVODE from stepping into the BDF instability region.
    pub max_order: u32,
    /// CVODE's BDF stability limit detection (`CVodeSetStabLimDet`; default
    /// `false`): lowers the order when it detects the instability described
    /// for [`max_order`](Self::max_order).
    pub stability_limit_detection: bool,
    /// The linear solver of the Newton iteration (default
    /// [`CvodeLinearSolver::Dense`]; see [`CvodeLinearSolver`] for what the
    /// others need from the system).
    pub linear_solver: CvodeLinearSolver,
}

impl Default for CvodeSettings {
    fn default() -> Self {
        Self {
            max_order: MAX_BDF_ORDER,
            stability_limit_detection: false,
            linear_solver: CvodeLinearSolver::Dense,
        }
    }
}

impl CvodeSettings {
    /// Sets [`max_order`](Self::max_order).
    #[must_use]
    pub fn with_max_order(mut self, order: u32) -> Self {
        self.max_order = order;
        self
    }

    /// Sets [`stability_limit_detection`](Self::stability_limit_detection).
    #[must_use]
    pub fn with_stability_limit_detection(mut self, on: bool) -> Self {
        self.stability_limit_detection = on;
        self
    }

    /// Sets [`linear_solver`](Self::linear_solver).
    #[must_use]
    pub fn with_linear_solver(mut self, solver: CvodeLinearSolver) -> Self {
        self.linear_solver = solver;
        self
    }

    /// Checks every field (what the linear solver needs from the system is
    /// checked by `init`).
    ///
    /// # Errors
    /// [`OdeError::InvalidOption`] naming `max_order` when it is outside 1
    /// to 5, or `max_krylov` when it is above 500.
    pub fn validate(&self) -> Result<(), OdeError> {
        if (1..=MAX_BDF_ORDER).contains(&self.max_order) {
            self.linear_solver.validate()
        } else {
            Err(OdeError::InvalidOption {
                name: "max_order",
                value: f64::from(self.max_order),
                valid: "an integer from 1 to 5",
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_outside_one_to_five_is_rejected() {
        assert!(CvodeSettings::default().validate().is_ok());
        for bad in [0, 6] {
            let err = CvodeSettings::default().with_max_order(bad).validate();
            assert!(matches!(
                err,
                Err(OdeError::InvalidOption { name: "max_order", value, .. }) if value == f64::from(bad)
            ));
        }
    }
}
