//! Radau IIA of order 5, the three-stage collocation method of Hairer &
//! Wanner's RADAU5 (Solving Ordinary Differential Equations II, section
//! IV.8), on faer's dense and sparse LU.
//!
//! # The method
//! The stages `Z = (z1, z2, z3)` at `c = ((4 - sqrt 6)/10, (4 + sqrt 6)/10, 1)`
//! solve `Z = h (A x I) F(Z)`. Simplified Newton with the Jacobian `J` at
//! the start of the step decouples, after the transformation `W = (T^-1 x I) Z`
//! that diagonalises `A^-1`, into one real system with
//! `E1 = (gamma/h) I - J` and one complex system with
//! `E2 = ((alpha + i beta)/h) I - J`, both `n x n`: two LU factorisations per
//! new `h` or `J` instead of one of size `3n`.
//!
//! * **Newton**: at most [`Tuning::max_newton_iterations`] iterations, the
//!   contraction rate `theta` monitored from the second one; the iteration
//!   stops when `theta/(1 - theta) ||dW|| <= fnewt` with
//!   `fnewt = max(10 eps / rtol', min(0.03, sqrt rtol'))`, and is abandoned
//!   early (with a smaller step predicted from `theta`) when it cannot get
//!   there. Starting values come from the previous step's collocation
//!   polynomial.
//! * **Error estimate**: the embedded order-3 estimate filtered through
//!   `E1^-1`, `err = E1^-1 (f(t, y) + (dd1 z1 + dd2 z2 + dd3 z3)/h)`; on the
//!   first step and after a rejection, when that estimate fails, one more
//!   evaluation and solve `E1^-1 (f(t, y + err) + ...)` (it removes the
//!   estimate's unboundedness for very stiff components).
//! * **Step control**: `h_new = h fac / err^(1/4)` with the Newton-aware
//!   safety factor, Gustafsson's predictive controller on top.
//! * **Reuse**: the Jacobian is kept when Newton converged faster than
//!   [`Tuning::jacobian_reuse_rate`]; `h` (and so both factorisations) is
//!   kept when the proposed ratio lies in
//!   [`Tuning::keep_step_ratio`] = `[1, 1.2]`.
//! * **Tolerances**: as RADAU5, the embedded estimate is of order 3, so the
//!   user's `rtol` is mapped to `rtol' = 0.1 rtol^(2/3)` (and `atol` by the
//!   same factor) to make the global error scale like `rtol`.
//! * **Dense output**: the collocation polynomial of the last step (order 3
//!   uniformly, 5 at the step ends).
//!
//! # Linear algebra
//! [`LinearSolver::Auto`] uses the sparse path when the system declares a
//! Jacobian pattern ([`OdeSystem::jacobian_pattern`]) and has more than
//! [`SPARSE_FROM_DIM`] states: faer's sparse LU on the union of the
//! pattern with the diagonal, the symbolic analysis (column ordering,
//! elimination tree) computed once per
//! [`OdeSystem::jacobian_pattern_key`] and only the numeric factorisation
//! repeated. The dense path is refused above [`DENSE_MAX_DIM`] states
//! ([`OdeError::DenseTooLarge`]) instead of allocating `n x n` matrices
//! silently. Without an analytic Jacobian, a system with a pattern is
//! differenced by column colouring ([`railwear_ode::ColouredDifferenceJacobian`]),
//! one without densely.

mod integrator;

pub use integrator::{Radau5, Tuning};
pub use railwear_linalg::{DENSE_MAX_DIM, LinearSolver, SPARSE_FROM_DIM};

#[doc(no_inline)]
pub use railwear_ode::{OdeError, OdeSystem};
