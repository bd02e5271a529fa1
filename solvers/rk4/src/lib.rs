//! The classical fourth-order Runge-Kutta method with a fixed step, for the
//! railwear ODE layer ([`railwear_ode::Integrator`]).
//!
//! # Method
//! From `(t, y)` with step `h`:
//!
//! ```text
//! k1 = f(t, y)
//! k2 = f(t + h/2, y + h/2 k1)
//! k3 = f(t + h/2, y + h/2 k2)
//! k4 = f(t + h,   y + h k3)
//! y_new = y + h/6 (k1 + 2 k2 + 2 k3 + k4)
//! ```
//!
//! The global error is `O(h^4)`. The step is [`Options::fixed_step`]
//! (required); a step is shortened only to land exactly on the `t_limit` of
//! [`Integrator::step`] or on a stop time (through
//! [`StopTimes::segment_end`] and [`clamp_step`], so that no sliver of a
//! step is left), and the time is then set to the target bitwise.
//!
//! # Work per step
//! The derivative `f(t_new, y_new)` at the end of every step is evaluated
//! once and used twice: as the end slope of the interpolant and as `k1` of
//! the next step. A step therefore costs 4 right-hand side evaluations
//! (`k2`, `k3`, `k4`, `f(t_new, y_new)`), plus 1 at [`Integrator::init`] and
//! 1 per restart.
//!
//! # Stop times
//! In a step that lands on a stop time, the stages at the step's end time
//! (`k4` and the end derivative) use the left branch
//! ([`Branch::Left`], [`OdeSystem::rhs_left`]); the method then restarts:
//! `k1` of the next step is evaluated afresh on the right branch
//! ([`Statistics::restarts`] counts it).
//!
//! # Failures
//! RK4 has no error control to fall back on, so a right-hand side that fails
//! or returns a non-finite value is an immediate [`OdeError::RhsFailed`]
//! naming the time at the start of the step; the state is left at that time.
//!
//! # Interpolation
//! [`IntegratorCore::interpolate`] is the cubic Hermite interpolant over the last
//! step through `y_n`, `y_{n+1}` and the derivatives `f(t_n, y_n)`,
//! `f(t_{n+1}-, y_{n+1})` (left branch at a stop time). For exact end data
//! its error is at most `h^4 / 384 max |y''''|`; with the method's values
//! the endpoint errors (`O(h^4)` global) are added, so the interpolant is
//! accurate to the same order, `O(h^4)`, as the steps themselves. It is not
//! the method's own continuous extension, so [`IntegratorCore::has_dense_output`]
//! is `false` and [`railwear_ode::solve`] lands on output times instead.
//!
//! # Example
//! ```
//! use railwear_ode::{Integrator, IntegratorCore, OdeSystem, Options, RhsError};
//! use railwear_rk4::Rk4;
//!
//! /// Harmonic oscillator x'' = -x.
//! struct Harmonic;
//! impl OdeSystem for Harmonic {
//!     fn dim(&self) -> usize { 2 }
//!     fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
//!         dydt[0] = y[1];
//!         dydt[1] = -y[0];
//!         Ok(())
//!     }
//! }
//!
//! let mut rk4 = Rk4::new(Options::default().with_fixed_step(1e-2));
//! rk4.init(&Harmonic, 0.0, &[1.0, 0.0])?;
//! rk4.advance_to(&Harmonic, 1.0)?;
//! assert_eq!(rk4.time(), 1.0);
//! // Global error of RK4 at h = 0.01 over one radian: about 1e-10.
//! assert!((rk4.state()[0] - 1.0f64.cos()).abs() < 1e-9);
//! assert_eq!(rk4.statistics().steps, 100);
//! # Ok::<(), railwear_ode::OdeError>(())
//! ```

use railwear_ode::{
    Branch, Integrator, IntegratorCore, Landing, OdeError, OdeSystem, Options, RhsError,
    Statistics, Step, StopTimes, begin_step, check_buffer, check_initial_condition, check_ready,
    clamp_step, eval_rhs, interpolation_end,
};

/// The classical four-stage Runge-Kutta method with the fixed step
/// [`Options::fixed_step`]. See the [crate documentation](crate).
///
/// Only [`Options::fixed_step`] and [`Options::max_steps`] are read; the
/// tolerances are validated but unused.
#[derive(Debug, Clone)]
pub struct Rk4 {
    options: Options,
    stop_times: StopTimes,
    initialised: bool,
    /// The fixed step \[s\], read from the options at `init`.
    h: f64,
    /// Current time \[s\].
    t: f64,
    /// Start of the last step \[s\] (equal to `t` before the first step).
    t_prev: f64,
    /// Current state.
    y: Vec<f64>,
    /// State at `t_prev`.
    y_prev: Vec<f64>,
    /// `f(t, y)` on the right branch: `k1` of the next step.
    f: Vec<f64>,
    /// Whether `f` holds a valid derivative (false after a failed restart).
    f_valid: bool,
    /// `f(t_prev, y_prev)`: the interpolant's start slope.
    f_prev: Vec<f64>,
    /// The interpolant's end slope when it differs from `f` (left branch
    /// at a stop time, or the derivative before a restart).
    f_end: Vec<f64>,
    /// Whether the interpolant's end slope is `f` (else `f_end`).
    end_in_f: bool,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    y_stage: Vec<f64>,
    stats: Statistics,
}

impl Default for Rk4 {
    /// RK4 with [`Options::default`], which has no
    /// [`fixed_step`](Options::fixed_step): set it before `init`, which
    /// otherwise fails with [`OdeError::MissingOption`].
    fn default() -> Self {
        Self::new(Options::default())
    }
}

/// Evaluates the right-hand side through [`eval_rhs`] and counts it.
#[inline]
fn eval<S: OdeSystem + ?Sized>(
    system: &S,
    branch: Branch,
    t: f64,
    y: &[f64],
    dydt: &mut [f64],
    count: &mut u64,
) -> Result<(), RhsError> {
    *count += 1;
    eval_rhs(system, branch, t, y, dydt)
}

/// `out = y + a k`.
#[inline]
fn axpy(out: &mut [f64], y: &[f64], a: f64, k: &[f64]) {
    for ((o, yi), ki) in out.iter_mut().zip(y).zip(k) {
        *o = yi + a * ki;
    }
}

impl Rk4 {
    /// RK4 configured by `options`; they are checked at
    /// [`init`](Integrator::init), where a missing
    /// [`fixed_step`](Options::fixed_step) is an error.
    #[must_use]
    pub fn new(options: Options) -> Self {
        Self {
            options,
            stop_times: StopTimes::default(),
            initialised: false,
            h: 0.0,
            t: 0.0,
            t_prev: 0.0,
            y: Vec::new(),
            y_prev: Vec::new(),
            f: Vec::new(),
            f_valid: false,
            f_prev: Vec::new(),
            f_end: Vec::new(),
            end_in_f: true,
            k2: Vec::new(),
            k3: Vec::new(),
            k4: Vec::new(),
            y_stage: Vec::new(),
            stats: Statistics::default(),
        }
    }

    /// Evaluates `f` at the current state on the right branch.
    fn refresh_derivative<S: OdeSystem + ?Sized>(&mut self, system: &S) -> Result<(), OdeError> {
        self.f_valid = false;
        eval(
            system,
            Branch::Right,
            self.t,
            &self.y,
            &mut self.f,
            &mut self.stats.rhs_evaluations,
        )
        .map_err(|source| OdeError::RhsFailed { t: self.t, source })?;
        self.f_valid = true;
        Ok(())
    }

    /// The four stages and the end derivative of a step of `h` to `t_new`;
    /// on success the new state is in `y_stage` and `f(t_new, y_new)` in
    /// `k2`. Nothing the integrator reports is modified.
    fn stages<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        h: f64,
        t_new: f64,
        branch_end: Branch,
    ) -> Result<(), RhsError> {
        let Self {
            t,
            y,
            f: k1,
            k2,
            k3,
            k4,
            y_stage,
            stats,
            ..
        } = self;
        let count = &mut stats.rhs_evaluations;
        let t_mid = *t + 0.5 * h;
        axpy(y_stage, y, 0.5 * h, k1);
        eval(system, Branch::Right, t_mid, y_stage, k2, count)?;
        axpy(y_stage, y, 0.5 * h, k2);
        eval(system, Branch::Right, t_mid, y_stage, k3, count)?;
        axpy(y_stage, y, h, k3);
        eval(system, branch_end, t_new, y_stage, k4, count)?;
        let n = y.len();
        let (y0, s1, s2, s3, s4) = (&y[..n], &k1[..n], &k2[..n], &k3[..n], &k4[..n]);
        let h6 = h / 6.0;
        for (i, o) in y_stage[..n].iter_mut().enumerate() {
            *o = y0[i] + h6 * (s1[i] + 2.0 * (s2[i] + s3[i]) + s4[i]);
        }
        // k2 is free now: it receives f(t_new, y_new).
        eval(system, branch_end, t_new, y_stage, k2, count)
    }
}

impl IntegratorCore for Rk4 {
    /// The method's short name, `"rk4"` ([`IntegratorCore::name`]).
    fn name(&self) -> &'static str {
        "rk4"
    }

    /// The configuration this integrator was built with
    /// ([`IntegratorCore::options`]).
    fn options(&self) -> &Options {
        &self.options
    }

    /// The current time \[s\] ([`IntegratorCore::time`]).
    fn time(&self) -> f64 {
        self.t
    }

    /// The current state ([`IntegratorCore::state`]).
    fn state(&self) -> &[f64] {
        &self.y
    }

    /// Replaces the stop times ([`IntegratorCore::set_stop_times`]): finite,
    /// strictly increasing; those at or before the current time are ignored.
    ///
    /// # Errors
    /// [`OdeError::StopTimesNotIncreasing`].
    fn set_stop_times(&mut self, times: &[f64]) -> Result<(), OdeError> {
        self.stop_times = StopTimes::new(times)?;
        Ok(())
    }

    /// Whether [`interpolate`](Self::interpolate) is the method's own dense
    /// output ([`IntegratorCore::has_dense_output`]): `false`.
    fn has_dense_output(&self) -> bool {
        false
    }

    /// The work done since `init` ([`IntegratorCore::statistics`]).
    fn statistics(&self) -> Statistics {
        self.stats
    }

    /// Cubic Hermite interpolation over the last step (see the
    /// [crate documentation](crate) for its accuracy). At the ends of the
    /// step it returns the stored states bitwise.
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::BufferLength`] if `y` does
    /// not have the system's dimension, [`OdeError::InterpolationOutOfRange`].
    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), OdeError> {
        check_buffer(self.initialised, self.y.len(), y.len())?;
        let (t_lo, t_hi) = (self.t_prev, self.t);
        if interpolation_end(t, (t_lo, &self.y_prev), (t_hi, &self.y), y)? {
            return Ok(());
        }
        let h = t_hi - t_lo;
        let s = (t - t_lo) / h;
        let s2 = s * s;
        let s3 = s2 * s;
        // Hermite basis: values at both ends, slopes (times h) at both ends.
        let b_y0 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let b_y1 = 1.0 - b_y0;
        let b_f0 = h * (s3 - 2.0 * s2 + s);
        let b_f1 = h * (s3 - s2);
        let f1 = if self.end_in_f { &self.f } else { &self.f_end };
        let n = y.len();
        let (y0, y1, f0, f1) = (&self.y_prev[..n], &self.y[..n], &self.f_prev[..n], &f1[..n]);
        for (i, o) in y.iter_mut().enumerate() {
            *o = b_y0 * y0[i] + b_y1 * y1[i] + b_f0 * f0[i] + b_f1 * f1[i];
        }
        Ok(())
    }
}

impl<S: OdeSystem + ?Sized> Integrator<S> for Rk4 {
    fn init(&mut self, system: &S, t0: f64, y0: &[f64]) -> Result<(), OdeError> {
        self.initialised = false;
        check_initial_condition(system, &self.options, t0, y0)?;
        let Some(h) = self.options.fixed_step else {
            return Err(OdeError::MissingOption {
                method: "rk4",
                name: "fixed_step",
            });
        };
        let n = y0.len();
        for v in [
            &mut self.y,
            &mut self.y_prev,
            &mut self.f,
            &mut self.f_prev,
            &mut self.f_end,
            &mut self.k2,
            &mut self.k3,
            &mut self.k4,
            &mut self.y_stage,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.h = h;
        self.t = t0;
        self.t_prev = t0;
        self.y.copy_from_slice(y0);
        self.y_prev.copy_from_slice(y0);
        self.stats = Statistics::default();
        self.refresh_derivative(system)?;
        self.f_prev.copy_from_slice(&self.f);
        self.end_in_f = true;
        self.initialised = true;
        Ok(())
    }

    /// One RK4 step of [`Options::fixed_step`], shortened to land on
    /// `t_limit` or the next stop time. A `t_limit` equal to the current
    /// time takes no step and returns a zero-length [`Step`] with
    /// [`Landing::Limit`].
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::DimensionChanged`] if
    /// `system` has another dimension than at `init`, [`OdeError::EndBeforeStart`],
    /// [`OdeError::StepBudgetExceeded`], [`OdeError::StepSizeTooSmall`] if
    /// the step no longer advances the time (below its round-off), or
    /// [`OdeError::RhsFailed`] naming the start of the step.
    fn step(&mut self, system: &S, t_limit: f64) -> Result<Step, OdeError> {
        check_ready(self.initialised, self.y.len(), system)?;
        let t = self.t;
        let attempts = self.stats.steps + self.stats.rejected_steps;
        if let Some(step) = begin_step(t, t_limit, attempts, self.options.max_steps)? {
            return Ok(step);
        }
        if !self.f_valid {
            self.refresh_derivative(system)?;
        }
        let (t_end, is_stop) = self.stop_times.segment_end(t, t_limit);
        let (h, lands) = clamp_step(t, self.h, t_end);
        let t_new = if lands { t_end } else { t + h };
        if t_new <= t {
            return Err(OdeError::StepSizeTooSmall {
                t,
                h,
                h_min: t.abs().next_up() - t.abs(),
            });
        }
        let at_stop = lands && is_stop;
        let branch_end = if at_stop { Branch::Left } else { Branch::Right };
        self.stages(system, h, t_new, branch_end)
            .map_err(|source| OdeError::RhsFailed { t, source })?;

        // Commit: y_stage holds y_new, k2 holds f(t_new, y_new).
        std::mem::swap(&mut self.y_prev, &mut self.y);
        std::mem::swap(&mut self.y, &mut self.y_stage);
        std::mem::swap(&mut self.f_prev, &mut self.f);
        std::mem::swap(&mut self.f, &mut self.k2);
        self.end_in_f = true;
        self.t_prev = t;
        self.t = t_new;
        self.stats.steps += 1;

        let landing = if at_stop {
            // Keep the left-branch end slope for the interpolant, restart on
            // the right branch.
            std::mem::swap(&mut self.f_end, &mut self.f);
            self.end_in_f = false;
            self.stats.restarts += 1;
            self.refresh_derivative(system)?;
            Landing::StopTime
        } else if lands {
            Landing::Limit
        } else {
            Landing::Interior
        };
        Ok(Step {
            t_start: t,
            t_end: t_new,
            landing,
        })
    }

    /// Re-evaluates `f` at the current state on the right branch, so that
    /// the next step starts as from a new initial condition.
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::DimensionChanged`],
    /// [`OdeError::RhsFailed`].
    fn restart(&mut self, system: &S) -> Result<(), OdeError> {
        check_ready(self.initialised, self.y.len(), system)?;
        if self.end_in_f {
            // The interpolant keeps the old end slope.
            std::mem::swap(&mut self.f_end, &mut self.f);
            self.end_in_f = false;
        }
        self.stats.restarts += 1;
        self.refresh_derivative(system)
    }
}
