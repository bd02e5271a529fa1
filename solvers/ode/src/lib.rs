//! The ODE layer of railwear.
//!
//! The split follows diffsol's: a *problem* is an [`OdeSystem`] (`dy/dt =
//! f(t, y)`, fallible right-hand side, optional analytic Jacobian, optional
//! left branch at discontinuities), a *method* implements [`Integrator`]
//! (configure with [`Options`], [`Integrator::step`],
//! [`Integrator::advance_to`], stop times, dense output, [`Statistics`]).
//! The methods themselves live in their own crates (`railwear-rk4`,
//! `railwear-dopri5`, `railwear-implicit-euler`, `railwear-cvode`), and
//! `railwear-methods` selects one by value.
//!
//! ```
//! use railwear_ode::{OdeSystem, RhsError};
//!
//! /// Exponential decay dy/dt = -k y.
//! struct Decay { k: f64 }
//!
//! impl OdeSystem for Decay {
//!     fn dim(&self) -> usize { 1 }
//!     fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
//!         dydt[0] = -self.k * y[0];
//!         Ok(())
//!     }
//! }
//! # let mut d = [0.0];
//! # Decay { k: 2.0 }.rhs(0.0, &[1.0], &mut d).unwrap();
//! # assert_eq!(d[0], -2.0);
//! ```

mod bookkeeping;
pub mod colouring;
mod error;
mod integrator;
mod last_step;
mod options;
mod solve;
pub mod sparsity;
mod stats;
pub mod step_size;
mod stop_times;
mod system;

pub use bookkeeping::Bookkeeping;
pub use colouring::{ColouredDifferenceJacobian, ColumnColouring};
pub use error::{OdeError, Readable};
pub use integrator::{
    Integrator, IntegratorCore, Landing, Step, begin_step, check_buffer, check_initial_condition,
    check_limit, check_ready, interpolation_end,
};
pub use last_step::LastStep;
pub use options::{AbsTol, Options, wrms_norm};
pub use solve::{solve, solve_at};
pub use sparsity::{PatternError, SparsityPattern};
pub use stats::Statistics;
pub use stop_times::{
    PlannedStep, ROUND_OFF_ULPS, SLIVER_ULPS, StopTimes, clamp_step, is_sliver, plan_step,
};
pub use system::{Branch, FiniteDifferenceJacobian, OdeSystem, RhsError, eval_rhs};
