//! The implicit (backward) Euler method for stiff systems,
//! `y_{n+1} = y_n + h f(t_{n+1}, y_{n+1})`: first order, L-stable, with a
//! simplified Newton iteration on an LU factorisation of `I - h J` (faer's
//! dense LU in place, or its sparse LU on the system's Jacobian pattern;
//! workspace allocated once in [`init`](railwear_ode::Integrator::init))
//! that is reused across steps.
//!
//! ```
//! use railwear_implicit_euler::ImplicitEuler;
//! use railwear_ode::{Integrator, IntegratorCore, Options};
//! use railwear_validation::Rober;
//!
//! // Robertson's stiff kinetics to t = 1e11 in adaptive mode.
//! let options = Options::default().with_tolerances(1e-6, 1e-14);
//! let mut ie = ImplicitEuler::new(options);
//! ie.init(&Rober, 0.0, &Rober::Y0)?;
//! ie.advance_to(&Rober, Rober::T_END)?;
//! let y = ie.state();
//! // First order: about 1e-3 relative in y1 at these tolerances
//! // (the Test Set's reference solution).
//! let rel = (y[0] - Rober::REFERENCE[0]).abs() / Rober::REFERENCE[0];
//! assert!(rel < 3e-3, "relative error {rel}");
//! assert!(ie.statistics().steps < 40_000);
//! # Ok::<(), railwear_ode::OdeError>(())
//! ```
//!
//! # Modes
//! - **Fixed steps**: `options.fixed_step = Some(h)`. Every step is `h`,
//!   except those shortened to land on a stop time or on the `t_limit` of
//!   [`step`](railwear_ode::Integrator::step). The tolerances `rtol`/`atol`
//!   still define the norm of Newton's convergence test; `min_step`,
//!   `max_step` and `initial_step` are not used.
//! - **Adaptive steps**: `options.fixed_step = None`.
//!
//! # Newton iteration
//! Each step solves `G(y) = y - y_n - h f(t_{n+1}, y) = 0` by simplified
//! Newton, `M dy = -G(y^k)`, `M = I - h J`, starting from the explicit Euler
//! predictor `y_n + h y'_n`. The iteration stops when the estimated
//! remaining error `eta ||dy||` is at most
//! [`NewtonOptions::convergence_factor`] in the weighted RMS norm of the
//! tolerances (1 = at tolerance), with `eta = theta / (1 - theta)` and
//! `theta = ||dy^k|| / ||dy^{k-1}||` the observed rate (Hairer & Wanner,
//! *Solving ODEs II*, IV.8). The first iteration of a step has no rate yet
//! and uses `eta_old^0.8` of the previous step (RADAU5's `faccon`), so a
//! well-converging iteration stops after one correction, and `eta` creeps
//! back towards 1 until a second iteration measures the rate again. The
//! iteration fails when `theta >= 0.99`, when the rate predicts that
//! [`NewtonOptions::max_iterations`] will not suffice, or when a value is
//! not finite.
//!
//! The Jacobian and the iteration matrix live in
//! [`railwear_linalg::IterationMatrices`], shared with Radau IIA: dense LU,
//! or, when the system declares a Jacobian pattern
//! ([`OdeSystem::jacobian_pattern`](railwear_ode::OdeSystem::jacobian_pattern))
//! and has more than [`railwear_linalg::SPARSE_FROM_DIM`] states, faer's
//! sparse LU with the symbolic analysis done once per pattern key (again
//! only at a stop time where the key changed); the dense path refuses more
//! than [`railwear_linalg::DENSE_MAX_DIM`] states
//! ([`OdeError::DenseTooLarge`](railwear_ode::OdeError::DenseTooLarge)).
//! [`ImplicitEuler::with_linear_solver`] forces either. The values come
//! from the system's sparse or dense analytic Jacobian, else from
//! differences, coloured by the pattern when there is one (counted in
//! `jacobian_rhs_evaluations`).
//!
//! The Jacobian is evaluated at the current **accepted state** `(t_n, y_n)`,
//! not at the explicit predictor: for a stiff system the predictor
//! `y_n + h y'_n` with `|h lambda| >> 1` lies far off the slow manifold,
//! and a Jacobian taken there can steer Newton away from the solution. A
//! Jacobian built from differences needs the exact `f(t_n, y_n)`: right
//! after a restart it is `y'_n`; after a step (where `y'_n` is the implicit
//! Euler slope, equal to `f` only to Newton's tolerance) it costs one more
//! evaluation. When Newton fails with an old Jacobian, the retry at the same
//! step evaluates the Jacobian at the **last Newton iterate** (if finite),
//! which is nearer the step's solution than the state whose Jacobian has
//! just failed. Reuse, as in CVODE and RADAU5:
//! - the **Jacobian** is recomputed only at the first step, after a restart,
//!   after a Newton failure or singular matrix with a Jacobian older than
//!   the current step, and every [`NewtonOptions::max_jacobian_age`]
//!   accepted steps;
//! - the **LU factorisation** of `M` is recomputed with a new Jacobian, when
//!   `h` moved more than [`NewtonOptions::refactor_ratio`] from the step it
//!   was built for, and, after an iteration slower than
//!   [`NewtonOptions::slow_rate`], whenever `h` changed at all.
//!
//! # Error estimate and step control (adaptive mode)
//! The local error of implicit Euler is `-h^2/2 y''`, estimated by
//! `(h/2)(f_{n+1} - f_n)`. With `f_{n+1} = (y_{n+1} - y_n)/h`, the slope the
//! converged Newton iteration satisfies, this is `(y_{n+1} - y_pred)/2`,
//! half the difference between corrector and explicit Euler predictor (the
//! BDF1 estimate of CVODE), and it costs no right-hand side evaluation. It
//! is filtered through the iteration matrix,
//! `err = (I - h J)^-1 (y_{n+1} - y_pred)/2` (one more solve with the
//! existing factorisation), as Shampine and Hairer & Wanner (RADAU5, IV.8)
//! do: for a stiff component, `h lambda -> -inf`, the raw estimate grows
//! like `|h lambda|` times that component's distance from the slow
//! manifold, while the error of the damped component does not; the filter
//! divides it by `|1 - h lambda|`. On the stiff references, where the
//! solution stays on the manifold, filtered and raw estimates cost about
//! the same (measured at the tolerances of `tests/stiff.rs`: ROBER 23 017
//! vs 23 479 steps, VDPOL 45 494 vs 47 797); the filter is insurance for
//! starts, restarts and inputs that kick the state off the manifold. Step
//! doubling was not chosen: it needs three Newton solves per step instead
//! of one, for the same first-order information.
//!
//! The step is accepted when `||err|| <= 1` in the weighted RMS norm with
//! weights `1 / (rtol max(|y_n|, |y_{n+1}|) + atol)`; the next step is
//! `h min(facmax, max(facmin, 0.9 ||err||^(-1/2)))` with `facmin = 0.2`,
//! `facmax = 5` (1 right after a rejection; a step shortened to land on a
//! limit may return to the step the controller wanted), capped by
//! `max_step`. The starting step (after init and after every restart) is
//! [`railwear_ode::step_size::initial_step`] for order 1, or
//! `options.initial_step`.
//!
//! # Failures
//! A failed or non-finite right-hand side (or Jacobian), a Newton failure or
//! a singular `M` rejects the attempt. A Newton failure or a singular matrix
//! with an old Jacobian is first retried at the same step with a fresh
//! Jacobian. After that, adaptive mode divides `h` by 4 and retries; when
//! `h` would fall below `min_step` or below round-off of `t`, the step fails
//! with the error of its last cause: [`OdeError::RhsFailed`],
//! [`OdeError::NewtonFailed`] or [`OdeError::SingularMatrix`]; an error test
//! that cannot be met fails with [`OdeError::StepSizeTooSmall`]. Fixed mode
//! fails at once (after the one retry with a fresh Jacobian). Every error
//! names the time `t` the integrator had reached (the start of the failed
//! step). Every discarded attempt, including one retried with a fresh
//! Jacobian, counts in `statistics().rejected_steps`, and attempts count
//! towards the budget `options.max_steps` (accepted plus rejected):
//! [`OdeError::StepBudgetExceeded`]. `newton_failures` counts the
//! convergence failures among them.
//!
//! # Stop times and restarts
//! Steps are shortened with [`railwear_ode::clamp_step`] to land exactly
//! (bitwise) on each stop time and on the `t_limit` of a step. In a step
//! that lands on a stop time `f(t_{n+1}, .)` is evaluated on the left
//! branch ([`railwear_ode::Branch::Left`]), and the finite-difference
//! Jacobian too. An analytic Jacobian has no branch and is evaluated at
//! `t_{n+1}` as is; it only steers Newton, not the solution. After landing
//! on a stop time, and on [`restart`](railwear_ode::Integrator::restart),
//! the method forgets its history: `y'` is re-evaluated on the right branch,
//! the Jacobian and the factorisation are discarded, the starting step is
//! recomputed, and `statistics().restarts` counts it.
//!
//! # Output
//! [`has_dense_output`](railwear_ode::IntegratorCore::has_dense_output) is
//! false: [`interpolate`](railwear_ode::IntegratorCore::interpolate) is linear
//! between the two ends of the last step (error `O(h^2)` locally, below the
//! method's `O(h)` global error), and [`railwear_ode::solve`] lands on output
//! times instead.
//!
//! # Cost
//! No allocation after `init` (checked by a test with a counting
//! allocator). A step costs one right-hand side evaluation and one LU solve
//! per Newton iteration (usually one iteration), one more solve for the
//! error estimate in adaptive mode, and an occasional Jacobian and
//! factorisation.
//!
//! [`OdeError::RhsFailed`]: railwear_ode::OdeError::RhsFailed
//! [`OdeError::NewtonFailed`]: railwear_ode::OdeError::NewtonFailed
//! [`OdeError::SingularMatrix`]: railwear_ode::OdeError::SingularMatrix
//! [`OdeError::StepSizeTooSmall`]: railwear_ode::OdeError::StepSizeTooSmall
//! [`OdeError::StepBudgetExceeded`]: railwear_ode::OdeError::StepBudgetExceeded

mod integrator;
mod newton;

pub use integrator::ImplicitEuler;
pub use newton::NewtonOptions;
