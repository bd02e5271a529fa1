//! The solver side of the split: one interface that every integration method implements.

use crate::{Bookkeeping, OdeError, OdeSystem, Options, Statistics};

/// How a step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Landing {
    /// Inside the integration interval: neither a limit nor a stop time.
    Interior,
    /// Exactly on the `t_limit` given to [`Integrator::step`].
    Limit,
    /// Exactly on a stop time; the method has restarted past it.
    StopTime,
}

impl Landing {
    /// How a step ended that reached the end of its segment (`lands`), a
    /// stop time when `end_is_stop` (see [`StopTimes::segment_end`](crate::StopTimes::segment_end)).
    #[must_use]
    pub fn after(lands: bool, end_is_stop: bool) -> Self {
        match (lands, end_is_stop) {
            (true, true) => Self::StopTime,
            (true, false) => Self::Limit,
            (false, _) => Self::Interior,
        }
    }
}

/// One accepted step, from `t_start` to `t_end` \[s\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Time at the start of the step \[s\].
    pub t_start: f64,
    /// Time at the end of the step \[s\]; the integrator's [`time`](IntegratorCore::time) now.
    pub t_end: f64,
    /// Whether the step landed on a limit or a stop time.
    pub landing: Landing,
}

impl Step {
    /// The step from `t_start` to `t_end` \[s\] that ended as `landing`.
    #[must_use]
    pub fn new(t_start: f64, t_end: f64, landing: Landing) -> Self {
        Self {
            t_start,
            t_end,
            landing,
        }
    }
}

/// The part of an integration method that does not depend on the system
/// type: its name and options, where it is (time, state, interpolation over
/// the last step), the work it has done and the stop times it honours.
///
/// Every [`Integrator`] is an `IntegratorCore`; the split lets a concrete
/// integrator answer `time()` or `statistics()` without naming a system type.
///
/// A method implements [`bookkeeping`](Self::bookkeeping),
/// [`set_stop_times`](Self::set_stop_times) and
/// [`interpolate`](Self::interpolate); the other methods are provided from
/// its [`Bookkeeping`] (a method that counts its work elsewhere, like
/// CVODE, overrides [`statistics`](Self::statistics)).
pub trait IntegratorCore {
    /// The method's bookkeeping: name, options, stop times, time, state,
    /// work counters.
    fn bookkeeping(&self) -> &Bookkeeping;

    /// Short name of the method, such as `"dopri5"`.
    fn name(&self) -> &'static str {
        self.bookkeeping().name
    }

    /// The configuration this integrator was built with.
    fn options(&self) -> &Options {
        &self.bookkeeping().options
    }

    /// Replaces the stop times (finite, strictly increasing; those at or
    /// before the current time are ignored).
    ///
    /// # Errors
    /// [`OdeError::StopTimesNotIncreasing`].
    fn set_stop_times(&mut self, times: &[f64]) -> Result<(), OdeError>;

    /// The current time \[s\] (NaN before [`Integrator::init`]).
    fn time(&self) -> f64 {
        self.bookkeeping().t
    }

    /// The current state (empty before [`Integrator::init`]).
    fn state(&self) -> &[f64] {
        &self.bookkeeping().y
    }

    /// Whether [`interpolate`](Self::interpolate) is the method's own dense
    /// output, accurate to the method's order (Dormand-Prince, CVODE). When
    /// `false`, [`solve`](crate::solve) lands on output times instead of
    /// interpolating.
    fn has_dense_output(&self) -> bool {
        self.bookkeeping().dense_output
    }

    /// Writes `y(t)` for a `t` inside the last step into `y`. At the ends of
    /// the step it returns the stored states bitwise.
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`] before [`Integrator::init`],
    /// [`OdeError::BufferLength`] if `y` does not have the system's
    /// dimension, [`OdeError::InterpolationOutOfRange`] outside the last step.
    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), OdeError>;

    /// The work done since [`Integrator::init`].
    fn statistics(&self) -> Statistics {
        self.bookkeeping().stats
    }
}

/// An integration method for an [`OdeSystem`] `S`: the part of the method
/// that needs the system (initial condition, steps, restarts).
///
/// The system is passed to every call rather than owned, so a caller can
/// change its inputs between calls (a control loop holding an input between
/// samples); after such a change, call [`restart`](Self::restart).
///
/// All methods (RK4, Dormand-Prince, implicit Euler, CVODE) implement this
/// trait, so swapping one for another is one value: see
/// `railwear_methods::Method`.
///
/// # Stop times
/// [`set_stop_times`](IntegratorCore::set_stop_times) declares the times
/// where the right-hand side is discontinuous. Every method lands on each one
/// exactly (the returned [`time`](IntegratorCore::time) is bitwise the stop
/// time), evaluates the stage at the end of that step on the left branch
/// ([`OdeSystem::rhs_left`]), and restarts past it as if from a new initial
/// condition (no derivative or history is carried across).
pub trait Integrator<S: OdeSystem + ?Sized>: IntegratorCore {
    /// Sets the initial condition `y(t0) = y0` and resets the history and the
    /// [`statistics`](IntegratorCore::statistics). Stop times are kept.
    ///
    /// # Errors
    /// [`OdeError::ZeroDimension`], [`OdeError::InitialStateLength`],
    /// [`OdeError::NonFiniteState`], [`OdeError::NonFiniteTime`], an invalid
    /// option, or a right-hand side that fails at `t0`.
    fn init(&mut self, system: &S, t0: f64, y0: &[f64]) -> Result<(), OdeError>;

    /// Takes one step from the current time, never past `t_limit` nor past the
    /// next stop time; a step that reaches either lands on it exactly. A
    /// `t_limit` equal to the current time takes no step and returns a
    /// zero-length [`Step`] with [`Landing::Limit`].
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::DimensionChanged`] if
    /// `system` has another dimension than at `init`,
    /// [`OdeError::EndBeforeStart`] if `t_limit` is before the current time,
    /// [`OdeError::StepBudgetExceeded`], or a failure of the method (each
    /// names the time reached, where the integrator stays).
    fn step(&mut self, system: &S, t_limit: f64) -> Result<Step, OdeError>;

    /// Declares a discontinuity at the current time (the caller changed the
    /// system's inputs): the method forgets its history and continues from
    /// the current state as from a new initial condition. The statistics are
    /// kept.
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::DimensionChanged`], or a
    /// right-hand side that fails at the current time.
    fn restart(&mut self, system: &S) -> Result<(), OdeError>;

    /// Integrates until the current time is exactly `t_end`, honouring the
    /// stop times in between.
    ///
    /// # Errors
    /// [`OdeError::EndBeforeStart`] if `t_end` is before the current time or
    /// not finite, or any failure of [`step`](Self::step).
    fn advance_to(&mut self, system: &S, t_end: f64) -> Result<(), OdeError> {
        let t = self.time();
        if t_end.is_nan() || t_end < t || !t_end.is_finite() {
            return Err(OdeError::EndBeforeStart { t, t_end });
        }
        while self.time() < t_end {
            self.step(system, t_end)?;
        }
        Ok(())
    }
}

impl<I: IntegratorCore + ?Sized> IntegratorCore for Box<I> {
    fn bookkeeping(&self) -> &Bookkeeping {
        (**self).bookkeeping()
    }
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn options(&self) -> &Options {
        (**self).options()
    }
    fn set_stop_times(&mut self, times: &[f64]) -> Result<(), OdeError> {
        (**self).set_stop_times(times)
    }
    fn time(&self) -> f64 {
        (**self).time()
    }
    fn state(&self) -> &[f64] {
        (**self).state()
    }
    fn has_dense_output(&self) -> bool {
        (**self).has_dense_output()
    }
    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), OdeError> {
        (**self).interpolate(t, y)
    }
    fn statistics(&self) -> Statistics {
        (**self).statistics()
    }
}

impl<S: OdeSystem + ?Sized, I: Integrator<S> + ?Sized> Integrator<S> for Box<I> {
    fn init(&mut self, system: &S, t0: f64, y0: &[f64]) -> Result<(), OdeError> {
        (**self).init(system, t0, y0)
    }
    fn step(&mut self, system: &S, t_limit: f64) -> Result<Step, OdeError> {
        (**self).step(system, t_limit)
    }
    fn restart(&mut self, system: &S) -> Result<(), OdeError> {
        (**self).restart(system)
    }
    fn advance_to(&mut self, system: &S, t_end: f64) -> Result<(), OdeError> {
        (**self).advance_to(system, t_end)
    }
}

/// The checks every [`Integrator::step`] and [`Integrator::restart`] start
/// with: the integrator has been initialised (`initialised`) for a state of
/// `dim` components, and the system still has that dimension.
///
/// # Errors
/// [`OdeError::NotInitialised`], [`OdeError::DimensionChanged`].
pub fn check_ready<S: OdeSystem + ?Sized>(
    initialised: bool,
    dim: usize,
    system: &S,
) -> Result<(), OdeError> {
    if !initialised {
        return Err(OdeError::NotInitialised);
    }
    if system.dim() != dim {
        return Err(OdeError::DimensionChanged {
            expected: dim,
            got: system.dim(),
        });
    }
    Ok(())
}

/// The checks every [`IntegratorCore::interpolate`] starts with: initialised,
/// and an output buffer of `got` components for a state of `dim`.
///
/// # Errors
/// [`OdeError::NotInitialised`], [`OdeError::BufferLength`].
pub fn check_buffer(initialised: bool, dim: usize, got: usize) -> Result<(), OdeError> {
    if !initialised {
        return Err(OdeError::NotInitialised);
    }
    if got != dim {
        return Err(OdeError::BufferLength { expected: dim, got });
    }
    Ok(())
}

/// The range check and the end points every interpolation over a last step
/// from `t_lo` to `t_hi` \[s\] (states `y_lo`, `y_hi`) starts with.
///
/// Returns `true` when `t` is an end of the step and `y` has been given that
/// end's stored state bitwise; `false` when `t` lies strictly inside and the
/// method's interpolant must fill `y`.
///
/// # Errors
/// [`OdeError::InterpolationOutOfRange`] if `t` is NaN or outside
/// `[t_lo, t_hi]`.
pub fn interpolation_end(
    t: f64,
    (t_lo, y_lo): (f64, &[f64]),
    (t_hi, y_hi): (f64, &[f64]),
    y: &mut [f64],
) -> Result<bool, OdeError> {
    if !(t >= t_lo && t <= t_hi) {
        return Err(OdeError::InterpolationOutOfRange { t, t_lo, t_hi });
    }
    if t == t_hi {
        y.copy_from_slice(y_hi);
        return Ok(true);
    }
    if t == t_lo {
        y.copy_from_slice(y_lo);
        return Ok(true);
    }
    Ok(false)
}

/// The argument checks every [`Integrator::step`] makes at time `t` \[s\]
/// before it tries a step towards `t_limit` \[s\], with `attempts` steps
/// (accepted and rejected) of a budget of `max_steps` used.
///
/// Returns `Some` zero-length step with [`Landing::Limit`] when `t_limit`
/// equals `t` (nothing to do), `None` when a step is to be tried.
///
/// # Errors
/// [`OdeError::EndBeforeStart`] if `t_limit` is NaN or before `t`,
/// [`OdeError::StepBudgetExceeded`] if the budget is used up.
pub fn begin_step(
    t: f64,
    t_limit: f64,
    attempts: u64,
    max_steps: u64,
) -> Result<Option<Step>, OdeError> {
    if let Some(step) = check_limit(t, t_limit)? {
        return Ok(Some(step));
    }
    if attempts >= max_steps {
        return Err(OdeError::StepBudgetExceeded { t, max_steps });
    }
    Ok(None)
}

/// The check of `t_limit` \[s\] against the current time `t` \[s\] that
/// [`begin_step`] starts with, for a method that checks its step budget
/// elsewhere.
///
/// Returns `Some` zero-length step with [`Landing::Limit`] when `t_limit`
/// equals `t` (nothing to do), `None` when a step is to be tried.
///
/// # Errors
/// [`OdeError::EndBeforeStart`] if `t_limit` is NaN or before `t`.
pub fn check_limit(t: f64, t_limit: f64) -> Result<Option<Step>, OdeError> {
    if t_limit.is_nan() || t_limit < t {
        return Err(OdeError::EndBeforeStart { t, t_end: t_limit });
    }
    if t_limit == t {
        return Ok(Some(Step::new(t, t, Landing::Limit)));
    }
    Ok(None)
}

/// Checks an initial condition against a system: the checks every
/// [`Integrator::init`] starts with.
///
/// # Errors
/// [`OdeError::ZeroDimension`], [`OdeError::InitialStateLength`],
/// [`OdeError::NonFiniteState`], [`OdeError::NonFiniteTime`], or an invalid
/// option.
pub fn check_initial_condition<S: OdeSystem + ?Sized>(
    system: &S,
    options: &Options,
    t0: f64,
    y0: &[f64],
) -> Result<(), OdeError> {
    let n = system.dim();
    if n == 0 {
        return Err(OdeError::ZeroDimension);
    }
    if y0.len() != n {
        return Err(OdeError::InitialStateLength {
            expected: n,
            got: y0.len(),
        });
    }
    if let Some((index, &value)) = y0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(OdeError::NonFiniteState { index, value });
    }
    if !t0.is_finite() {
        return Err(OdeError::NonFiniteTime { t0 });
    }
    options.validate(n)
}
