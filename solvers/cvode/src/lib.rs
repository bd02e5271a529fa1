//! SUNDIALS CVODE behind railwear's [`Integrator`] interface: variable-order
//! (1 to 5) variable-step BDF with a Newton iteration and, by default, a
//! dense direct linear solver, from the system's analytic Jacobian when it
//! has one ([`OdeSystem::has_jacobian`]) and CVODE's difference quotients
//! otherwise. For large sparse systems [`CvodeSettings::linear_solver`]
//! selects a band LU, KLU's sparse LU or matrix-free GMRES with a
//! preconditioner ([`CvodeLinearSolver`], documented with what each needs
//! from the system and how a sparsity pattern that changes at stop times
//! is followed).
//!
//! Built against the system's SUNDIALS 6.4.1 (Debian 12's `libsundials-dev`)
//! through `sundials-sys`.
//!
//! ```
//! use railwear_cvode::Cvode;
//! use railwear_ode::{Integrator, IntegratorCore, OdeSystem, Options, RhsError};
//!
//! /// Stiff decay towards cos(t): y' = -1000 (y - cos t).
//! struct Relax;
//!
//! impl OdeSystem for Relax {
//!     fn dim(&self) -> usize { 1 }
//!     fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
//!         dydt[0] = -1000.0 * (y[0] - t.cos());
//!         Ok(())
//!     }
//! }
//!
//! let mut cvode = Cvode::new(Options::default().with_tolerances(1e-8, 1e-10));
//! cvode.init(&Relax, 0.0, &[1.0])?;
//! cvode.advance_to(&Relax, 1.0)?;
//! assert_eq!(cvode.time(), 1.0);
//! // After the transient, y follows the slow solution
//! // (k^2 cos t + k sin t) / (k^2 + 1) with k = 1000, which is
//! // cos t + sin t / 1000 to within 1e-6.
//! let slow = 1.0f64.cos() + 1.0f64.sin() / 1000.0;
//! assert!((cvode.state()[0] - slow).abs() < 1e-5);
//! assert!(cvode.statistics().steps < 500);
//! # Ok::<(), railwear_ode::OdeError>(())
//! ```
//!
//! # How the interface maps onto CVODE
//! - [`Integrator::step`] is one internal CVODE step (`CV_ONE_STEP`) with
//!   CVODE's stop time armed at the end of the segment (the earlier of
//!   `t_limit` and the next stop time). CVODE 6.4.1 returns `CV_TSTOP_RETURN`
//!   with `tret` equal to the stop time and the solution interpolated there,
//!   and disarms the stop time, so it is armed again before every step.
//! - After landing on a declared stop time, CVODE is restarted from
//!   `(t_stop, y)` with `CVodeReInit` (counted in
//!   [`Statistics::restarts`]); the restart is done at the start of the next
//!   step, so that [`IntegratorCore::interpolate`] still works inside the step
//!   that ended on the stop time. Landing on `t_limit` is not a restart.
//! - Right-hand side evaluations at or after an armed stop time go to
//!   [`OdeSystem::rhs_left`].
//! - A failed or non-finite right-hand side (or Jacobian) tells CVODE the
//!   failure is recoverable, so it retries with a smaller step; if it gives
//!   up, the error is [`OdeError::RhsFailed`] with the system's own error. A
//!   panic in the system is caught at the FFI boundary, CVODE is told the
//!   failure is unrecoverable, and the error is [`OdeError::RhsFailed`] with
//!   a message starting `"panic in right-hand side"` (or `"panic in
//!   Jacobian"`). Every other CVODE failure is [`OdeError::Sundials`] with
//!   the return code's name; CVODE's message, which it would print to
//!   standard error, is kept in [`Cvode::last_message`].
//! - A step that no longer moves CVODE's time (`t + h == t`), which CVODE
//!   would repeat for ever in one-step mode, is an error:
//!   [`OdeError::RhsFailed`] when the right-hand side failed during it
//!   (CVODE cut the step down to round-off in front of a failing region),
//!   [`OdeError::StepSizeTooSmall`] otherwise.
//! - [`Options`]: `rtol` and `atol` (scalar or per component) are CVODE's
//!   tolerances, `initial_step`, `min_step` and `max_step` its step limits
//!   (the initial step also applies after every restart), `max_steps`
//!   counts accepted plus rejected steps since init; `fixed_step` is
//!   ignored (CVODE always adapts).
//! - [`Statistics`] are CVODE's counters, accumulated over restarts, plus the
//!   one right-hand side evaluation that [`Integrator::init`] and
//!   [`Integrator::restart`] each make to check the system at the current
//!   point.

// CVODE is a C library: calling it and being called back from it needs
// `unsafe`. It is confined to `handle.rs` (owning and calling the SUNDIALS
// objects) and `callbacks.rs` (the extern "C" callbacks), each block small
// and with its SAFETY argument.
#![allow(unsafe_code)]

mod callbacks;
mod handle;
mod linear_solver;
mod parts;
mod settings;
mod sparse_callbacks;

use railwear_ode::{
    Bookkeeping, Branch, Integrator, IntegratorCore, Landing, OdeError, OdeSystem, Options,
    Statistics, Step, check_buffer,
};
use sundials_sys::{
    CV_CONV_FAILURE, CV_FIRST_RHSFUNC_ERR, CV_LSETUP_FAIL, CV_ONE_STEP, CV_REPTD_RHSFUNC_ERR,
    CV_RHSFUNC_FAIL, CV_TSTOP_RETURN, CV_UNREC_RHSFUNC_ERR,
};

use crate::callbacks::{CallContext, CallRecord, Outcome, guarded_rhs};
use crate::handle::{Counters, Handle, sundials_error};
use crate::linear_solver::LinearPlan;
pub use crate::linear_solver::{
    Bandwidths, CvodeLinearSolver, GmresPreconditioner, LinearSolverStatistics,
    MAX_KRYLOV_DIMENSION, UnknownLinearSolver,
};
pub use crate::settings::{CvodeSettings, MAX_BDF_ORDER};

/// CVODE (BDF, Newton, dense direct solver) as an [`Integrator`].
///
/// Build it with [`Cvode::new`] or [`Cvode::with_settings`] (infallible);
/// the options are checked, and the SUNDIALS objects created, by
/// [`Integrator::init`]. A second `init` with the same dimension reuses them
/// through `CVodeReInit`. Everything is freed on drop.
///
/// The type holds raw SUNDIALS pointers and is neither `Send` nor `Sync`.
pub struct Cvode {
    /// Name, options, stop times, time, state, and the work done outside
    /// CVODE (the right-hand side checks of `init` and `restart`, the
    /// restarts).
    book: Bookkeeping,
    settings: CvodeSettings,
    handle: Option<Handle>,
    /// Workspace for the right-hand side checks of `init` and `restart`.
    f: Vec<f64>,
    /// The last step `[t_lo, t_hi]` as reported (for `interpolate`).
    last_step: (f64, f64),
    /// CVODE's own current time, `tret` of the last step (differs from `t`
    /// by round-off after a landing, where `t` is set to the target).
    cvode_t: f64,
    /// A restart is due before the next step (after a stop time or `restart`).
    reinit_pending: bool,
    /// Whether CVODE's counters belong to the current run (a `CVode` call
    /// happened since the last `CVodeInit`/`CVodeReInit`; before that,
    /// CVODE's linear solver counters still hold the previous run's values).
    counters_live: bool,
    /// Counters of the runs before the last restart.
    finished: Counters,
}

impl Default for Cvode {
    fn default() -> Self {
        Self::new(Options::default())
    }
}

impl std::fmt::Debug for Cvode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Cvode")
            .field("options", &self.book.options)
            .field("settings", &self.settings)
            .field("initialised", &self.book.initialised)
            .field("t", &self.book.t)
            .field("y", &self.book.y)
            .finish_non_exhaustive()
    }
}

impl Cvode {
    /// CVODE with `options` and the default [`CvodeSettings`].
    #[must_use]
    pub fn new(options: Options) -> Self {
        Self::with_settings(options, CvodeSettings::default())
    }

    /// CVODE with `options` and the CVODE-specific `settings`.
    #[must_use]
    pub fn with_settings(options: Options, settings: CvodeSettings) -> Self {
        Self {
            book: Bookkeeping::new("cvode", true, options),
            settings,
            handle: None,
            f: Vec::new(),
            last_step: (0.0, 0.0),
            cvode_t: 0.0,
            reinit_pending: false,
            counters_live: false,
            finished: Counters::default(),
        }
    }

    /// The CVODE-specific settings.
    #[must_use]
    pub fn settings(&self) -> &CvodeSettings {
        &self.settings
    }

    /// The linear solver's own work since the last init: Krylov iterations,
    /// preconditioner set-ups and solves, Jacobian-times-vector products
    /// (all zero for the dense, band and KLU solvers).
    #[must_use]
    pub fn linear_solver_statistics(&self) -> LinearSolverStatistics {
        let mut c = self.finished;
        if let (true, Some(h)) = (self.counters_live, self.handle.as_ref()) {
            c.add(&h.counters());
        }
        c.linear.solver
    }

    /// The last message CVODE reported (an error or a warning, as
    /// `"<function>: <message>"`), which it would otherwise have printed to
    /// standard error; `None` before the first one.
    #[must_use]
    pub fn last_message(&self) -> Option<String> {
        self.handle.as_ref().and_then(Handle::last_message)
    }

    /// One `CVode` call in one-step mode towards `t_end` (armed as the stop
    /// time, evaluated on the left branch from there on when it is a stop
    /// time), within the step budget. Returns CVODE's flag and `tret`; the
    /// state is copied into the bookkeeping.
    fn one_cvode_step<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        t_end: f64,
        at_stop_time: bool,
    ) -> Result<(i32, f64), OdeError> {
        let t = self.book.t;
        let used = self.statistics();
        let max_steps = self.book.options.max_steps;
        if used.attempts() >= max_steps {
            return Err(OdeError::StepBudgetExceeded { t, max_steps });
        }
        let Some(h) = self.handle.as_mut() else {
            return Err(OdeError::NotInitialised);
        };
        h.use_analytic_jacobian(system.has_jacobian(), t)?;
        h.set_stop_time(t_end, t)?;
        let left_from = if at_stop_time { t_end } else { f64::INFINITY };
        let system_ref = system;
        let mut context = CallContext::new(&system_ref, self.book.y.len(), left_from);
        let (flag, tret) = h.run(&mut context, t_end, CV_ONE_STEP);
        self.counters_live = true;
        if flag < 0 {
            let t_fail = if tret.is_finite() { tret } else { t };
            return Err(Self::failure(flag, t_fail, context.record));
        }
        // A step that did not move CVODE's time (t + h == t in floating
        // point) is useless, and CVODE would repeat it for ever in one-step
        // mode: typically the step was cut down to round-off by right-hand
        // side failures just ahead.
        if flag != CV_TSTOP_RETURN && tret <= self.cvode_t {
            let h_step = h.last_step_size();
            return Err(match context.record.rhs_failure {
                Some(source) => OdeError::RhsFailed { t: tret, source },
                None => OdeError::StepSizeTooSmall {
                    t: tret,
                    h: h_step,
                    h_min: self.book.options.min_step.max(f64::EPSILON * tret.abs()),
                },
            });
        }
        self.cvode_t = tret;
        h.state_into(&mut self.book.y);
        Ok((flag, tret))
    }

    /// Checks the right-hand side at the current point, as `init` and
    /// `restart` promise.
    fn check_rhs<S: OdeSystem + ?Sized>(&mut self, system: &S) -> Result<(), OdeError> {
        self.book.stats.rhs_evaluations += 1;
        let t = self.book.t;
        match guarded_rhs(system, Branch::Right, t, &self.book.y, &mut self.f) {
            Outcome::Done => Ok(()),
            Outcome::Failed(source) => Err(OdeError::RhsFailed { t, source }),
            Outcome::Panicked(text) => Err(OdeError::RhsFailed {
                t,
                source: railwear_ode::RhsError::Failed(text),
            }),
        }
    }

    /// Folds CVODE's counters into `finished` before they are reset.
    fn bank_counters(&mut self) {
        if let (true, Some(h)) = (self.counters_live, self.handle.as_ref()) {
            self.finished.add(&h.counters());
        }
        self.counters_live = false;
    }

    /// The typed error for CVODE's `flag` at `t`, given what the callbacks recorded.
    fn failure(flag: i32, t: f64, record: CallRecord) -> OdeError {
        if let Some(text) = record.panic {
            return OdeError::RhsFailed {
                t,
                source: railwear_ode::RhsError::Failed(text),
            };
        }
        let rhs_flag = matches!(
            flag,
            CV_RHSFUNC_FAIL | CV_FIRST_RHSFUNC_ERR | CV_REPTD_RHSFUNC_ERR | CV_UNREC_RHSFUNC_ERR
        );
        let jacobian_flag = matches!(flag, CV_CONV_FAILURE | CV_LSETUP_FAIL);
        match (record.rhs_failure, record.jacobian_failure) {
            (Some(source), _) if rhs_flag => OdeError::RhsFailed { t, source },
            (_, Some(source)) if jacobian_flag => OdeError::RhsFailed { t, source },
            _ => sundials_error("CVode", flag, t),
        }
    }
}

impl<S: OdeSystem + ?Sized> Integrator<S> for Cvode {
    fn init(&mut self, system: &S, t0: f64, y0: &[f64]) -> Result<(), OdeError> {
        self.book.begin_init(system, t0, y0)?;
        self.settings.validate()?;
        let n = y0.len();
        // The time, the state and the work done outside CVODE.
        self.book.reset(t0, y0);
        self.f.clear();
        self.f.resize(n, 0.0);
        self.finished = Counters::default();
        self.counters_live = false;
        self.reinit_pending = false;
        self.last_step = (t0, t0);
        self.cvode_t = t0;
        self.check_rhs(system)?;
        let plan = LinearPlan::resolve(&self.settings.linear_solver, system, t0, n)?;
        match self.handle.as_mut() {
            Some(h) if h.dim() == n => {
                h.reinit(t0, y0)?;
                h.update_linear(&plan, t0)?;
            }
            _ => {
                // Free the old objects before creating the new ones.
                self.handle = None;
                self.handle = Some(Handle::new(
                    t0,
                    y0,
                    &self.book.options,
                    &self.settings,
                    &plan,
                )?);
            }
        }
        self.book.finish_init()
    }

    fn step(&mut self, system: &S, t_limit: f64) -> Result<Step, OdeError> {
        // The budget is checked per CVODE step, in `one_cvode_step`.
        if let Some(step) = self.book.check_limit(system, t_limit)? {
            return Ok(step);
        }
        let t = self.book.t;
        // CVODE's stop time must be finite.
        if !t_limit.is_finite() {
            return Err(OdeError::EndBeforeStart { t, t_end: t_limit });
        }
        let (t_end, at_stop_time) = self.book.segment_end(t_limit);
        if self.reinit_pending {
            self.bank_counters();
            let Some(h) = self.handle.as_mut() else {
                return Err(OdeError::NotInitialised);
            };
            h.reinit(t, &self.book.y)?;
            linear_solver::refresh_after_restart(h, &self.settings.linear_solver, system, t)?;
            self.reinit_pending = false;
            self.cvode_t = t;
        }
        // Normally one pass. After landing on a limit, CVODE's own time can
        // lie behind `t` by round-off; a step shorter than that gap would
        // not pass `t`, so CVODE steps again rather than report time going
        // backwards.
        let (flag, tret) = loop {
            let (flag, tret) = self.one_cvode_step(system, t_end, at_stop_time)?;
            if flag == CV_TSTOP_RETURN || tret > t {
                break (flag, tret);
            }
        };
        // CVODE 6.4.1 sets tret to the stop time itself on CV_TSTOP_RETURN;
        // the time is set from our own t_end so that it is bitwise the
        // requested one whatever CVODE returned.
        let landed = flag == CV_TSTOP_RETURN || tret >= t_end;
        let landing = Landing::after(landed, at_stop_time);
        self.book.t = if landed { t_end } else { tret };
        if landing == Landing::StopTime {
            self.reinit_pending = true;
            self.book.stats.restarts += 1;
        }
        self.last_step = (t, self.book.t);
        Ok(Step::new(t, self.book.t, landing))
    }

    fn restart(&mut self, system: &S) -> Result<(), OdeError> {
        self.book.check_ready(system)?;
        self.check_rhs(system)?;
        self.reinit_pending = true;
        self.book.stats.restarts += 1;
        Ok(())
    }
}

impl IntegratorCore for Cvode {
    /// Writes `y(t)` for a `t` inside the last step into `y`
    /// ([`IntegratorCore::interpolate`]), from CVODE's interpolating polynomial (`CVodeGetDky`).
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::BufferLength`] for a `y` of
    /// the wrong length, [`OdeError::InterpolationOutOfRange`] outside the
    /// last step.
    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), OdeError> {
        let (Some(h), true) = (self.handle.as_ref(), self.book.initialised) else {
            return Err(OdeError::NotInitialised);
        };
        check_buffer(true, self.book.y.len(), y.len())?;
        let (t_lo, t_hi) = self.last_step;
        if !(t_lo <= t && t <= t_hi) {
            return Err(OdeError::InterpolationOutOfRange { t, t_lo, t_hi });
        }
        if t == self.book.t {
            y.copy_from_slice(&self.book.y);
            return Ok(());
        }
        h.interpolate(t, y)
    }

    /// The work done since the last init ([`IntegratorCore::statistics`],
    /// callable without naming the system type).
    fn statistics(&self) -> Statistics {
        let mut c = self.finished;
        if let (true, Some(h)) = (self.counters_live, self.handle.as_ref()) {
            c.add(&h.counters());
        }
        let mut s = Statistics::default();
        s.steps = c.steps;
        // A rejected step is one CVODE retried with a smaller step: an
        // error-test failure or a nonlinear-solver failure of the step.
        // Newton failures that a fresh Jacobian fixed within the step are
        // not rejections (cvRoberts_dns: 22 rejected, 3 such failures).
        s.rejected_steps = c.error_test_failures + c.step_solve_failures;
        s.rhs_evaluations = c.rhs_evaluations + self.book.stats.rhs_evaluations;
        s.jacobian_rhs_evaluations =
            c.jacobian_rhs_evaluations + c.linear.solver.preconditioner_rhs_evaluations;
        s.jacobian_evaluations = c.jacobian_evaluations + c.linear.own_jacobian_evaluations;
        s.lu_factorisations = c.setups;
        s.newton_iterations = c.newton_iterations;
        s.newton_failures = c.convergence_failures;
        s.restarts = self.book.stats.restarts;
        s
    }

    fn bookkeeping(&self) -> &Bookkeeping {
        &self.book
    }

    /// Replaces the stop times ([`IntegratorCore::set_stop_times`]): finite, strictly increasing; those at
    /// or before the current time are ignored.
    ///
    /// # Errors
    /// [`OdeError::StopTimesNotIncreasing`].
    fn set_stop_times(&mut self, times: &[f64]) -> Result<(), OdeError> {
        self.book.set_stop_times(times)
    }
}
