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
//! [`StopTimes::segment_end`](railwear_ode::StopTimes::segment_end) and [`clamp_step`], so that no sliver of a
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
//! ([`Statistics::restarts`](railwear_ode::Statistics::restarts) counts it).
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
    Bookkeeping, Branch, Integrator, IntegratorCore, Landing, LastStep, OdeError, OdeSystem,
    Options, RhsError, Step, clamp_step, eval_rhs,
};

/// The classical four-stage Runge-Kutta method with the fixed step
/// [`Options::fixed_step`]. See the [crate documentation](crate).
///
/// Only [`Options::fixed_step`] and [`Options::max_steps`] are read; the
/// tolerances are validated but unused.
#[derive(Debug, Clone)]
pub struct Rk4 {
    /// Name, options, stop times, time, state, statistics.
    book: Bookkeeping,
    /// Start of the last step, `k1` of the next one, the interpolant's slopes.
    last: LastStep,
    /// The fixed step \[s\], read from the options at `init`.
    h: f64,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    y_stage: Vec<f64>,
}

impl Default for Rk4 {
    /// RK4 with [`Options::default`], which has no
    /// [`fixed_step`](Options::fixed_step): set it before `init`, which
    /// otherwise fails with [`OdeError::MissingOption`].
    fn default() -> Self {
        Self::new(Options::default())
    }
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
            book: Bookkeeping::new("rk4", false, options),
            last: LastStep::default(),
            h: 0.0,
            k2: Vec::new(),
            k3: Vec::new(),
            k4: Vec::new(),
            y_stage: Vec::new(),
        }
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
            book,
            last,
            k2,
            k3,
            k4,
            y_stage,
            ..
        } = self;
        let (t, y, k1) = (book.t, &book.y, &last.f);
        let count = &mut book.stats.rhs_evaluations;
        let mut eval = |branch, t, y: &[f64], dydt: &mut [f64]| {
            *count += 1;
            eval_rhs(system, branch, t, y, dydt)
        };
        let t_mid = t + 0.5 * h;
        axpy(y_stage, y, 0.5 * h, k1);
        eval(Branch::Right, t_mid, y_stage, k2)?;
        axpy(y_stage, y, 0.5 * h, k2);
        eval(Branch::Right, t_mid, y_stage, k3)?;
        axpy(y_stage, y, h, k3);
        eval(branch_end, t_new, y_stage, k4)?;
        let n = y.len();
        let (y0, s1, s2, s3, s4) = (&y[..n], &k1[..n], &k2[..n], &k3[..n], &k4[..n]);
        let h6 = h / 6.0;
        for (i, o) in y_stage[..n].iter_mut().enumerate() {
            *o = y0[i] + h6 * (s1[i] + 2.0 * (s2[i] + s3[i]) + s4[i]);
        }
        // k2 is free now: it receives f(t_new, y_new).
        eval(branch_end, t_new, y_stage, k2)
    }
}

impl<S: OdeSystem + ?Sized> Integrator<S> for Rk4 {
    fn init(&mut self, system: &S, t0: f64, y0: &[f64]) -> Result<(), OdeError> {
        self.book.begin_init(system, t0, y0)?;
        let Some(h) = self.book.options.fixed_step else {
            return Err(OdeError::MissingOption {
                method: "rk4",
                name: "fixed_step",
            });
        };
        let n = y0.len();
        for v in [&mut self.k2, &mut self.k3, &mut self.k4, &mut self.y_stage] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.h = h;
        self.book.reset(t0, y0);
        self.last.reset(t0, y0);
        self.last.refresh(system, &mut self.book)?;
        self.last.f_prev.copy_from_slice(&self.last.f);
        self.book.finish_init()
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
        if let Some(step) = self.book.begin_step(system, t_limit)? {
            return Ok(step);
        }
        let t = self.book.t;
        if !self.last.f_valid {
            self.last.refresh(system, &mut self.book)?;
        }
        let (t_end, is_stop) = self.book.segment_end(t_limit);
        let (h, lands) = clamp_step(t, self.h, t_end);
        let t_new = if lands { t_end } else { t + h };
        if t_new <= t {
            return Err(OdeError::StepSizeTooSmall {
                t,
                h,
                h_min: t.abs().next_up() - t.abs(),
            });
        }
        let landing = Landing::after(lands, is_stop);
        let branch_end = if landing == Landing::StopTime {
            Branch::Left
        } else {
            Branch::Right
        };
        self.stages(system, h, t_new, branch_end)
            .map_err(|source| OdeError::RhsFailed { t, source })?;

        // Commit: y_stage holds y_new, k2 holds f(t_new, y_new).
        self.last
            .commit(&mut self.book, t_new, &mut self.y_stage, &mut self.k2);
        if landing == Landing::StopTime {
            // Keep the left-branch end slope for the interpolant, restart on
            // the right branch.
            self.restart_now(system)?;
        }
        Ok(Step::new(t, t_new, landing))
    }

    /// Re-evaluates `f` at the current state on the right branch, so that
    /// the next step starts as from a new initial condition.
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::DimensionChanged`],
    /// [`OdeError::RhsFailed`].
    fn restart(&mut self, system: &S) -> Result<(), OdeError> {
        self.book.check_ready(system)?;
        self.restart_now(system)
    }
}

impl Rk4 {
    /// Keeps the interpolant's end slope, counts a restart and re-evaluates
    /// `f` on the right branch.
    fn restart_now<S: OdeSystem + ?Sized>(&mut self, system: &S) -> Result<(), OdeError> {
        self.last.keep_end_slope();
        self.book.stats.restarts += 1;
        self.last.refresh(system, &mut self.book)
    }
}

impl IntegratorCore for Rk4 {
    /// Cubic Hermite interpolation over the last step (see the
    /// [crate documentation](crate) for its accuracy). At the ends of the
    /// step it returns the stored states bitwise.
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::BufferLength`] if `y` does
    /// not have the system's dimension, [`OdeError::InterpolationOutOfRange`].
    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), OdeError> {
        if self.last.interpolation_end(&self.book, t, y)? {
            return Ok(());
        }
        let (t_lo, t_hi) = (self.last.t_prev, self.book.t);
        let h = t_hi - t_lo;
        let s = (t - t_lo) / h;
        let s2 = s * s;
        let s3 = s2 * s;
        // Hermite basis: values at both ends, slopes (times h) at both ends.
        let b_y0 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let b_y1 = 1.0 - b_y0;
        let b_f0 = h * (s3 - 2.0 * s2 + s);
        let b_f1 = h * (s3 - s2);
        let n = y.len();
        let (y0, y1, f0, f1) = (
            &self.last.y_prev[..n],
            &self.book.y[..n],
            &self.last.f_prev[..n],
            &self.last.end_slope()[..n],
        );
        for (i, o) in y.iter_mut().enumerate() {
            *o = b_y0 * y0[i] + b_y1 * y1[i] + b_f0 * f0[i] + b_f1 * f1[i];
        }
        Ok(())
    }

    fn bookkeeping(&self) -> &Bookkeeping {
        &self.book
    }

    /// Replaces the stop times ([`IntegratorCore::set_stop_times`]): finite,
    /// strictly increasing; those at or before the current time are ignored.
    ///
    /// # Errors
    /// [`OdeError::StopTimesNotIncreasing`].
    fn set_stop_times(&mut self, times: &[f64]) -> Result<(), OdeError> {
        self.book.set_stop_times(times)
    }
}
