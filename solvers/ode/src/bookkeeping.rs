//! The bookkeeping every integrator keeps in the same way, whatever its
//! method, and the checks at the start of its calls that read only it.

use crate::{
    Branch, OdeError, OdeSystem, Options, Statistics, Step, StopTimes, begin_step, check_buffer,
    check_initial_condition, check_limit, check_ready, eval_rhs, interpolation_end, step_size,
};

/// What an integrator reports through [`IntegratorCore`](crate::IntegratorCore)'s provided
/// methods: which method it is, how it was configured, the stop times it
/// honours, where it is (time and state), the work it has done, and whether
/// [`Integrator::init`](crate::Integrator::init) has succeeded.
///
/// A method holds one and keeps its own history (stages, Jacobians,
/// controller memory) beside it; [`IntegratorCore::bookkeeping`](crate::IntegratorCore::bookkeeping) hands it
/// out read-only.
#[derive(Debug, Clone, PartialEq)]
pub struct Bookkeeping {
    /// Short name of the method, such as `"dopri5"`
    /// ([`IntegratorCore::name`](crate::IntegratorCore::name)).
    pub name: &'static str,
    /// Whether the method's interpolation is its own dense output, accurate
    /// to the method's order ([`IntegratorCore::has_dense_output`](crate::IntegratorCore::has_dense_output)).
    pub dense_output: bool,
    /// The configuration the integrator was built with.
    pub options: Options,
    /// The stop times: where the right-hand side is discontinuous.
    pub stop_times: StopTimes,
    /// Whether the last [`Integrator::init`](crate::Integrator::init)
    /// succeeded.
    pub initialised: bool,
    /// The current time \[s\]; NaN before the first `init`.
    pub t: f64,
    /// The current state; empty before the first `init`.
    pub y: Vec<f64>,
    /// The work done since `init` (for CVODE: the work done outside
    /// CVODE's own counters).
    pub stats: Statistics,
}

impl Bookkeeping {
    /// The bookkeeping of method `name` configured by `options`, before
    /// `init`: no stop times, no time (NaN), no state, no work.
    #[must_use]
    pub fn new(name: &'static str, dense_output: bool, options: Options) -> Self {
        Self {
            name,
            dense_output,
            options,
            stop_times: StopTimes::default(),
            initialised: false,
            t: f64::NAN,
            y: Vec::new(),
            stats: Statistics::default(),
        }
    }

    /// Replaces the stop times ([`IntegratorCore::set_stop_times`](crate::IntegratorCore::set_stop_times)).
    ///
    /// # Errors
    /// [`OdeError::StopTimesNotIncreasing`].
    pub fn set_stop_times(&mut self, times: &[f64]) -> Result<(), OdeError> {
        self.stop_times = StopTimes::new(times)?;
        Ok(())
    }

    /// The first half of every [`Integrator::init`](crate::Integrator::init):
    /// marks the integrator uninitialised (until the method's own set-up
    /// succeeds) and checks the initial condition `y(t0) = y0` against
    /// `system` and the options ([`check_initial_condition`]).
    ///
    /// # Errors
    /// As [`check_initial_condition`].
    pub fn begin_init<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        t0: f64,
        y0: &[f64],
    ) -> Result<(), OdeError> {
        self.initialised = false;
        check_initial_condition(system, &self.options, t0, y0)
    }

    /// The last step of every [`Integrator::init`](crate::Integrator::init),
    /// once the method's own set-up has succeeded: the integrator is
    /// initialised and ready to step. (Until then a failed `init` leaves it
    /// uninitialised, as [`begin_init`](Self::begin_init) marked it.)
    ///
    /// # Errors
    /// None; the `Result` is `init`'s.
    pub fn finish_init(&mut self) -> Result<(), OdeError> {
        self.initialised = true;
        Ok(())
    }

    /// Moves to the initial condition `y(t0) = y0` (time in \[s\]) and resets
    /// the statistics; the stop times are kept.
    pub fn reset(&mut self, t0: f64, y0: &[f64]) {
        self.t = t0;
        self.y.clear();
        self.y.extend_from_slice(y0);
        self.stats = Statistics::default();
    }

    /// Evaluates `f(t, y)` at the current time and state on the right
    /// branch into `f`, counted in the statistics: the derivative a method
    /// starts from after `init`, a restart or a step.
    ///
    /// # Errors
    /// [`OdeError::RhsFailed`] naming the current time.
    pub fn evaluate_derivative<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        f: &mut [f64],
    ) -> Result<(), OdeError> {
        self.stats.rhs_evaluations += 1;
        eval_rhs(system, Branch::Right, self.t, &self.y, f)
            .map_err(|source| OdeError::RhsFailed { t: self.t, source })
    }

    /// The starting step \[s\] from the current point towards `t_end` \[s\]
    /// ([`step_size::initial_step`] for a local error estimate of order
    /// `order`, or [`Options::initial_step`]), its right-hand side
    /// evaluations counted. `f` is `f(t, y)` at the current point; the
    /// error weights and two scratch vectors, each of the state's length,
    /// are workspace.
    ///
    /// # Errors
    /// [`OdeError::RhsFailed`] naming the current time when the trial
    /// point's right-hand side fails.
    pub fn starting_step<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        (order, f): (u32, &[f64]),
        t_end: f64,
        (weights, scratch_y, scratch_f): (&mut [f64], &mut [f64], &mut [f64]),
    ) -> Result<f64, OdeError> {
        let (h, evaluations) = step_size::initial_step(
            system,
            &self.options,
            order,
            self.t,
            &self.y,
            f,
            t_end,
            weights,
            scratch_y,
            scratch_f,
        )
        .map_err(|source| OdeError::RhsFailed { t: self.t, source })?;
        self.stats.rhs_evaluations += evaluations;
        Ok(h)
    }

    /// The checks every [`Integrator::step`](crate::Integrator::step) and
    /// [`Integrator::restart`](crate::Integrator::restart) start with
    /// ([`check_ready`]).
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::DimensionChanged`].
    pub fn check_ready<S: OdeSystem + ?Sized>(&self, system: &S) -> Result<(), OdeError> {
        check_ready(self.initialised, self.y.len(), system)
    }

    /// [`check_ready`](Self::check_ready), then [`begin_step`] from the
    /// current time towards `t_limit` \[s\] within the step budget.
    ///
    /// # Errors
    /// As both.
    pub fn begin_step<S: OdeSystem + ?Sized>(
        &self,
        system: &S,
        t_limit: f64,
    ) -> Result<Option<Step>, OdeError> {
        self.check_ready(system)?;
        begin_step(
            self.t,
            t_limit,
            self.stats.attempts(),
            self.options.max_steps,
        )
    }

    /// [`check_ready`](Self::check_ready), then [`check_limit`] from the
    /// current time towards `t_limit` \[s\] (the step budget is left to the
    /// method's own loop).
    ///
    /// # Errors
    /// As both.
    pub fn check_limit<S: OdeSystem + ?Sized>(
        &self,
        system: &S,
        t_limit: f64,
    ) -> Result<Option<Step>, OdeError> {
        self.check_ready(system)?;
        check_limit(self.t, t_limit)
    }

    /// The check before every attempt at a step: the attempts so far
    /// (accepted and rejected) are fewer than [`Options::max_steps`].
    ///
    /// # Errors
    /// [`OdeError::StepBudgetExceeded`] naming the current time.
    pub fn check_budget(&self) -> Result<(), OdeError> {
        let max_steps = self.options.max_steps;
        if self.stats.attempts() >= max_steps {
            return Err(OdeError::StepBudgetExceeded {
                t: self.t,
                max_steps,
            });
        }
        Ok(())
    }

    /// The end of the segment that starts at the current time and must not
    /// pass `t_limit` \[s\], and whether it is a stop time
    /// ([`StopTimes::segment_end`]).
    pub fn segment_end(&mut self, t_limit: f64) -> (f64, bool) {
        self.stop_times.segment_end(self.t, t_limit)
    }

    /// The checks and the end points of an interpolation at `t` \[s\] into
    /// `y` over the last step, which started at `t_prev` \[s\] in state
    /// `y_prev` and ends at the current time and state
    /// ([`check_buffer`], [`interpolation_end`]).
    ///
    /// Returns `true` when `t` is an end of the step and `y` holds that
    /// end's state bitwise, `false` when the method's interpolant must fill
    /// `y`.
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::BufferLength`],
    /// [`OdeError::InterpolationOutOfRange`].
    pub fn interpolation_end(
        &self,
        t: f64,
        (t_prev, y_prev): (f64, &[f64]),
        y: &mut [f64],
    ) -> Result<bool, OdeError> {
        check_buffer(self.initialised, self.y.len(), y.len())?;
        interpolation_end(t, (t_prev, y_prev), (self.t, &self.y), y)
    }
}
