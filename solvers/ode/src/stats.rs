//! Work counters every integrator keeps.

use serde::{Deserialize, Serialize};

/// How much work an integration did. Counters are cumulative since the last
/// [`Integrator::init`](crate::Integrator::init).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct Statistics {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps (error test failures, Newton failures, failed right-hand sides).
    pub rejected_steps: u64,
    /// Right-hand side evaluations made by the method itself.
    pub rhs_evaluations: u64,
    /// Right-hand side evaluations spent on finite-difference Jacobians.
    pub jacobian_rhs_evaluations: u64,
    /// Jacobian evaluations (analytic or finite-difference).
    pub jacobian_evaluations: u64,
    /// LU factorisations of the iteration matrix.
    pub lu_factorisations: u64,
    /// Newton iterations.
    pub newton_iterations: u64,
    /// Solves with a factorised iteration matrix (forward and back
    /// substitution); a method with several coupled matrices (Radau IIA's
    /// real and complex systems) counts one per solve of all of them. 0 for
    /// methods that do not count them.
    #[serde(default)]
    pub linear_solves: u64,
    /// Newton convergence failures.
    pub newton_failures: u64,
    /// Restarts at stop times and by [`Integrator::restart`](crate::Integrator::restart).
    pub restarts: u64,
}

impl Statistics {
    /// Attempted steps: accepted plus rejected, what
    /// [`Options::max_steps`](crate::Options::max_steps) limits.
    #[must_use]
    pub fn attempts(&self) -> u64 {
        self.steps + self.rejected_steps
    }
}
