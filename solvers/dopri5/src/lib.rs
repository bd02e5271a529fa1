//! The Dormand-Prince 5(4) method (DOPRI5) with adaptive steps and dense
//! output, for the railwear ODE layer ([`railwear_ode::Integrator`]).
//!
//! # Method
//! The explicit Runge-Kutta pair of Dormand & Prince (1980), as in Hairer,
//! Norsett & Wanner, *Solving Ordinary Differential Equations I*, II.5: seven
//! stages, the solution advanced with the 5th-order weights (local
//! extrapolation), the error estimated against the embedded 4th-order ones,
//! and the last stage `f(t + h, y_{n+1})` reused as the first stage of the
//! next step ("first same as last", FSAL), so an accepted step costs 6
//! right-hand side evaluations.
//!
//! # Error control
//! The local error estimate `err_i = h sum_j e_j k_j` is measured in the
//! weighted RMS norm of [`Options::error_weights`] with the weights taken at
//! `max(|y_n,i|, |y_{n+1},i|)` componentwise, as Hairer's DOPRI5 does:
//! `||err|| = sqrt(mean((err_i / (rtol max(|y_n,i|, |y_{n+1},i|) + atol_i))^2))`.
//! A step is accepted when `||err|| <= 1`.
//!
//! The step size follows Hairer's DOPRI5 controller: with
//! `fac = ||err||^(1/5 - 0.75 beta) / ||err_prev||^beta / 0.9` (a PI
//! controller, `beta = 0.04`, safety factor 0.9, `||err_prev||` the error of
//! the last accepted step, at least 1e-4), the new step is `h / fac` with
//! `fac` limited so that the step changes by a factor between 0.2 and 10;
//! after a rejection the proposal is `h / min(5, ||err||^(1/5 - 0.75 beta) /
//! 0.9)` and the next accepted step may not grow. Steps are capped at
//! [`Options::max_step`]; a step that error control shrinks below
//! `max(min_step, 16 ulp(t))` fails with [`OdeError::StepSizeTooSmall`].
//!
//! The first step is [`Options::initial_step`] if given, else
//! [`railwear_ode::step_size::initial_step`] with
//! order argument 4: its exponent is `1 / (order + 1) = 1/5`, the exponent of
//! the local error that the controller controls (the embedded estimate is
//! `O(h^5)`), the choice Hairer's DOPRI5 makes (`IORD = 5` there).
//!
//! # Stop times and limits
//! Every step is clamped ([`clamp_step`]) to land exactly on the `t_limit`
//! of [`Integrator::step`] and on stop times; the time is then set to the
//! target bitwise. In a step that lands on a stop time, stages 6 and 7 (at
//! `t + h`) use the left branch ([`Branch::Left`]). After landing on a stop
//! time the method restarts: `k1` is recomputed on the right branch at the
//! stop time and the controller's error history is forgotten, but the
//! step-size guess is kept. A step shortened to land does not shrink the
//! guess: unless the controller asks for a step smaller than the shortened
//! one, the next step starts from the guess held before the shortening.
//!
//! # Failures of the right-hand side
//! A right-hand side that returns an error or a non-finite value during a
//! step rejects the step: `h` is divided by 4 (counted in
//! [`Statistics::rejected_steps`](railwear_ode::Statistics::rejected_steps)) and the step retried. Once `h` would fall
//! below `max(min_step, 16 ulp(t))` the integration fails with
//! [`OdeError::RhsFailed`] naming the time reached. A step whose new state
//! overflows counts as an infinite error estimate (rejected by error
//! control).
//!
//! # Dense output
//! [`IntegratorCore::interpolate`] evaluates the 4th-order continuous extension
//! of DOPRI5 (Hairer, Norsett & Wanner II.6) over the last step, from the
//! stages kept from that step; evaluating it costs no right-hand side calls.
//!
//! # Work and storage
//! An attempted step costs 6 right-hand side evaluations (stages 2 to 7;
//! fewer if one fails), plus 1 at [`Integrator::init`], 1 for the starting
//! step (unless [`Options::initial_step`] is given) and 1 per restart. The 17 work vectors of length `n` are allocated by `init` and
//! reused; a step allocates nothing (accepting one swaps buffers, so the
//! stages the dense output needs are kept without copying).
//!
//! # Fixed-step mode
//! When [`Options::fixed_step`] is set, the method takes that step (clamped
//! to land on limits and stop times) without error control, like implicit
//! Euler in fixed mode; the tolerances and step limits are then unused and a
//! failing right-hand side is an immediate [`OdeError::RhsFailed`]. This mode
//! is what the order test uses to measure the method's convergence order
//! free of the controller's influence. Note that an [`Options`] value with
//! `fixed_step` set for RK4 therefore also fixes the step of DOPRI5.
//!
//! # Example
//! ```
//! use railwear_ode::{Integrator, IntegratorCore, OdeSystem, Options, RhsError};
//! use railwear_dopri5::Dopri5;
//!
//! /// Exponential decay dy/dt = -y.
//! struct Decay;
//! impl OdeSystem for Decay {
//!     fn dim(&self) -> usize { 1 }
//!     fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
//!         dydt[0] = -y[0];
//!         Ok(())
//!     }
//! }
//!
//! let mut dp = Dopri5::new(Options::default().with_tolerances(1e-8, 1e-12));
//! dp.init(&Decay, 0.0, &[1.0])?;
//! dp.advance_to(&Decay, 2.0)?;
//! assert_eq!(dp.time(), 2.0);
//! // The global error stays within a small multiple of the tolerance.
//! assert!((dp.state()[0] - (-2.0f64).exp()).abs() < 1e-8 * (-2.0f64).exp());
//!
//! // Dense output over the last step.
//! let mut y = [0.0];
//! let t_mid = 2.0 - 1e-3;
//! dp.interpolate(t_mid, &mut y)?;
//! assert!((y[0] - (-t_mid).exp()).abs() < 1e-8);
//! # Ok::<(), railwear_ode::OdeError>(())
//! ```

mod tableau;

use railwear_ode::{
    AbsTol, Bookkeeping, Branch, Integrator, IntegratorCore, Landing, LastStep, OdeError,
    OdeSystem, Options, RhsError, Step, clamp_step, eval_rhs, step_size,
};

use tableau::{
    A21, A31, A32, A41, A42, A43, A51, A52, A53, A54, A61, A62, A63, A64, A65, B1, B3, B4, B5, B6,
    C2, C3, C4, C5, D1, D3, D4, D5, D6, D7, E1, E3, E4, E5, E6, E7,
};

/// Exponent `beta` of the previous error in the PI controller (Hairer's
/// DOPRI5 default).
const BETA: f64 = 0.04;
/// Exponent of the current error: `1/5 - 0.75 beta`.
const EXPO1: f64 = 0.2 - 0.75 * BETA;
/// Safety factor on the step-size proposal.
const SAFETY: f64 = 0.9;
/// Smallest ratio new step / old step.
const FAC_MIN: f64 = 0.2;
/// Largest ratio new step / old step.
const FAC_MAX: f64 = 10.0;
/// Lower bound on the remembered previous error.
const ERR_OLD_MIN: f64 = 1e-4;
/// Divisor of the step after a failed right-hand side.
const RHS_FAILURE_SHRINK: f64 = 4.0;
/// The order argument passed to `step_size::initial_step` (see the crate docs).
const INITIAL_STEP_ORDER: u32 = 4;

/// The Dormand-Prince 5(4) integrator. See the [crate documentation](crate).
#[derive(Debug, Clone)]
pub struct Dopri5 {
    /// Name, options, stop times, time, state, statistics.
    book: Bookkeeping,
    /// Start of the last accepted step, `k1` of the next one (FSAL), and
    /// the slopes at both ends of the last step (`k1` and `k7` there).
    last: LastStep,
    /// Step size \[s\] of the last accepted step, as used in its stages.
    h_last: f64,
    /// The controller's proposal for the next step \[s\]; `None` until the
    /// first step computes a starting step.
    h_guess: Option<f64>,
    /// Error norm of the last accepted step (at least `ERR_OLD_MIN`), raised
    /// to `BETA`.
    err_old_beta: f64,
    /// Whether the last attempt was rejected (no growth at the next accept).
    last_rejected: bool,
    /// Candidate state of the step being attempted.
    y_new: Vec<f64>,
    /// Stage argument.
    y_stage: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    k5: Vec<f64>,
    k6: Vec<f64>,
    k7: Vec<f64>,
    /// Stages 3 to 6 of the last accepted step, kept for the dense output
    /// (the attempt buffers above are overwritten by rejected attempts;
    /// its `k1` and `k7` are in `last`).
    dense_k3: Vec<f64>,
    dense_k4: Vec<f64>,
    dense_k5: Vec<f64>,
    dense_k6: Vec<f64>,
}

impl Default for Dopri5 {
    /// DOPRI5 with [`Options::default`] (rtol 1e-6, atol 1e-9).
    fn default() -> Self {
        Self::new(Options::default())
    }
}

/// Weighted RMS norm of the error estimate `h sum e_j k_j`, with the weights
/// of [`Options::error_weights`] at `max(|y|, |y_new|)`; infinite if `y_new`
/// is not finite. `atol(i)` is the absolute tolerance of component `i`.
#[inline]
#[allow(clippy::too_many_arguments)]
fn error_norm(
    h: f64,
    rtol: f64,
    atol: impl Fn(usize) -> f64,
    y: &[f64],
    y_new: &[f64],
    k1: &[f64],
    k3: &[f64],
    k4: &[f64],
    k5: &[f64],
    k6: &[f64],
    k7: &[f64],
) -> f64 {
    let n = y.len();
    let (y_new, k1, k3, k4, k5, k6, k7) = (
        &y_new[..n],
        &k1[..n],
        &k3[..n],
        &k4[..n],
        &k5[..n],
        &k6[..n],
        &k7[..n],
    );
    let mut sum = 0.0;
    let mut finite = true;
    for i in 0..n {
        let scale = y[i].abs().max(y_new[i].abs());
        finite &= y_new[i].is_finite();
        let w = 1.0 / (rtol * scale + atol(i));
        let e =
            h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]) * w;
        sum += e * e;
    }
    if finite {
        (sum / n as f64).sqrt()
    } else {
        f64::INFINITY
    }
}

impl Dopri5 {
    /// DOPRI5 configured by `options`; they are checked at
    /// [`init`](Integrator::init).
    #[must_use]
    pub fn new(options: Options) -> Self {
        Self {
            book: Bookkeeping::new("dopri5", true, options),
            last: LastStep::default(),
            h_last: 0.0,
            h_guess: None,
            err_old_beta: ERR_OLD_MIN.powf(BETA),
            last_rejected: false,
            y_new: Vec::new(),
            y_stage: Vec::new(),
            k2: Vec::new(),
            k3: Vec::new(),
            k4: Vec::new(),
            k5: Vec::new(),
            k6: Vec::new(),
            k7: Vec::new(),
            dense_k3: Vec::new(),
            dense_k4: Vec::new(),
            dense_k5: Vec::new(),
            dense_k6: Vec::new(),
        }
    }

    /// The step size the next step will try \[s\], once the first step has
    /// chosen a starting step (`None` before).
    #[must_use]
    pub fn step_size_guess(&self) -> Option<f64> {
        self.h_guess
    }

    /// Evaluates `f` at the current state on the right branch and forgets
    /// the controller's error history.
    fn refresh_derivative<S: OdeSystem + ?Sized>(&mut self, system: &S) -> Result<(), OdeError> {
        self.err_old_beta = ERR_OLD_MIN.powf(BETA);
        self.last_rejected = false;
        self.last.refresh(system, &mut self.book)
    }

    /// Keeps the dense output's `k7`, counts a restart and re-evaluates
    /// `f` on the right branch, forgetting the error history.
    fn restart_now<S: OdeSystem + ?Sized>(&mut self, system: &S) -> Result<(), OdeError> {
        self.last.keep_end_slope();
        self.book.stats.restarts += 1;
        self.refresh_derivative(system)
    }

    /// The starting step towards `t_end` (see the crate documentation).
    fn starting_step<S: OdeSystem + ?Sized>(&mut self, system: &S, t_end: f64) -> f64 {
        let Self {
            book,
            last,
            y_stage,
            k2,
            k3,
            ..
        } = self;
        let Bookkeeping {
            options,
            t,
            y,
            stats,
            ..
        } = book;
        // k2, k3 and y_stage are free between steps.
        match step_size::initial_step(
            system,
            options,
            INITIAL_STEP_ORDER,
            *t,
            y,
            &last.f,
            t_end,
            k2,
            y_stage,
            k3,
        ) {
            Ok((h, evaluations)) => {
                stats.rhs_evaluations += evaluations;
                h
            }
            Err(_) => {
                // The trial point failed: start from the whole segment (or
                // the largest step) and let the failure handling shrink it.
                stats.rhs_evaluations += 1;
                (t_end - *t).min(options.max_step)
            }
        }
    }

    /// The stages of a step of `h` from `(t, y)` to `t_new`: the candidate
    /// state in `y_new`, its derivative in `k7`. Returns the error norm
    /// (not computed, 0, when `estimate` is false). Only the attempt buffers
    /// are written.
    fn attempt<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        h: f64,
        t_new: f64,
        branch_end: Branch,
        estimate: bool,
    ) -> Result<f64, RhsError> {
        let Self {
            book,
            last,
            y_new,
            y_stage,
            k2,
            k3,
            k4,
            k5,
            k6,
            k7,
            ..
        } = self;
        let Bookkeeping {
            options,
            t,
            y,
            stats,
            ..
        } = book;
        let t = *t;
        let count = &mut stats.rhs_evaluations;
        let mut eval = |branch, t, y: &[f64], dydt: &mut [f64]| {
            *count += 1;
            eval_rhs(system, branch, t, y, dydt)
        };
        let n = y.len();
        let y0 = &y[..n];
        let k1 = &last.f[..n];

        let a = h * A21;
        for (o, (yi, k1i)) in y_stage[..n].iter_mut().zip(y0.iter().zip(k1)) {
            *o = yi + a * k1i;
        }
        eval(Branch::Right, t + C2 * h, y_stage, k2)?;

        let (a1, a2) = (h * A31, h * A32);
        {
            let s2 = &k2[..n];
            for (i, o) in y_stage[..n].iter_mut().enumerate() {
                *o = y0[i] + a1 * k1[i] + a2 * s2[i];
            }
        }
        eval(Branch::Right, t + C3 * h, y_stage, k3)?;

        let (a1, a2, a3) = (h * A41, h * A42, h * A43);
        {
            let (s2, s3) = (&k2[..n], &k3[..n]);
            for (i, o) in y_stage[..n].iter_mut().enumerate() {
                *o = y0[i] + a1 * k1[i] + a2 * s2[i] + a3 * s3[i];
            }
        }
        eval(Branch::Right, t + C4 * h, y_stage, k4)?;

        let (a1, a2, a3, a4) = (h * A51, h * A52, h * A53, h * A54);
        {
            let (s2, s3, s4) = (&k2[..n], &k3[..n], &k4[..n]);
            for (i, o) in y_stage[..n].iter_mut().enumerate() {
                *o = y0[i] + a1 * k1[i] + a2 * s2[i] + a3 * s3[i] + a4 * s4[i];
            }
        }
        eval(Branch::Right, t + C5 * h, y_stage, k5)?;

        let (a1, a2, a3, a4, a5) = (h * A61, h * A62, h * A63, h * A64, h * A65);
        {
            let (s2, s3, s4, s5) = (&k2[..n], &k3[..n], &k4[..n], &k5[..n]);
            for (i, o) in y_stage[..n].iter_mut().enumerate() {
                *o = y0[i] + a1 * k1[i] + a2 * s2[i] + a3 * s3[i] + a4 * s4[i] + a5 * s5[i];
            }
        }
        eval(branch_end, t_new, y_stage, k6)?;

        let (b1, b3, b4, b5, b6) = (h * B1, h * B3, h * B4, h * B5, h * B6);
        {
            let (s3, s4, s5, s6) = (&k3[..n], &k4[..n], &k5[..n], &k6[..n]);
            for (i, o) in y_new[..n].iter_mut().enumerate() {
                *o = y0[i] + b1 * k1[i] + b3 * s3[i] + b4 * s4[i] + b5 * s5[i] + b6 * s6[i];
            }
        }
        eval(branch_end, t_new, y_new, k7)?;

        if !estimate {
            return Ok(0.0);
        }
        let rtol = options.rtol;
        let err = match &options.atol {
            AbsTol::Scalar(a) => {
                let a = *a;
                error_norm(h, rtol, |_| a, y0, y_new, k1, k3, k4, k5, k6, k7)
            }
            AbsTol::PerComponent(v) => {
                let v = &v[..n];
                error_norm(h, rtol, |i| v[i], y0, y_new, k1, k3, k4, k5, k6, k7)
            }
        };
        Ok(err)
    }

    /// Makes the attempted step the current one: `y_new` becomes `y`, the
    /// stages move to the dense-output buffers, `k7` becomes `f` (FSAL).
    fn commit(&mut self, t_new: f64, h: f64) {
        use std::mem::swap;
        self.last
            .commit(&mut self.book, t_new, &mut self.y_new, &mut self.k7);
        swap(&mut self.dense_k3, &mut self.k3);
        swap(&mut self.dense_k4, &mut self.k4);
        swap(&mut self.dense_k5, &mut self.k5);
        swap(&mut self.dense_k6, &mut self.k6);
        self.h_last = h;
    }

    /// The step-size proposal after an accepted step of `h` with error
    /// `err`, where `h_before` is the guess before the step was shortened to
    /// land (equal to `h` when it was not).
    fn accept_proposal(&mut self, h: f64, err: f64, h_before: f64) -> f64 {
        let fac11 = err.powf(EXPO1);
        let fac = (fac11 / self.err_old_beta / SAFETY).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
        let mut h_next = (h / fac).min(self.book.options.max_step);
        if self.last_rejected {
            h_next = h_next.min(h);
        }
        if h < h_before && h_next >= h {
            // Shortened to land: keep the earlier guess unless the
            // controller asks for less than the shortened step.
            h_next = h_next.max(h_before);
        }
        self.err_old_beta = err.max(ERR_OLD_MIN).powf(BETA);
        self.last_rejected = false;
        h_next.max(self.book.options.min_step)
    }
}

impl IntegratorCore for Dopri5 {
    /// The 4th-order continuous extension over the last step. At the ends
    /// of the step it returns the stored states bitwise.
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::BufferLength`] if `y` does
    /// not have the system's dimension, [`OdeError::InterpolationOutOfRange`].
    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), OdeError> {
        if self.last.interpolation_end(&self.book, t, y)? {
            return Ok(());
        }
        let n = self.book.y.len();
        let t_lo = self.last.t_prev;
        let h = self.h_last;
        let s = (t - t_lo) / h;
        let s1 = 1.0 - s;
        let k7 = self.last.end_slope();
        let (y0, y1, k1, k3, k4, k5, k6, k7) = (
            &self.last.y_prev[..n],
            &self.book.y[..n],
            &self.last.f_prev[..n],
            &self.dense_k3[..n],
            &self.dense_k4[..n],
            &self.dense_k5[..n],
            &self.dense_k6[..n],
            &k7[..n],
        );
        let (d1, d3, d4, d5, d6, d7) = (h * D1, h * D3, h * D4, h * D5, h * D6, h * D7);
        for (i, o) in y.iter_mut().enumerate() {
            let dy = y1[i] - y0[i];
            let r3 = h * k1[i] - dy;
            let r4 = dy - h * k7[i] - r3;
            let r5 = d1 * k1[i] + d3 * k3[i] + d4 * k4[i] + d5 * k5[i] + d6 * k6[i] + d7 * k7[i];
            *o = y0[i] + s * (dy + s1 * (r3 + s * (r4 + s1 * r5)));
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

impl<S: OdeSystem + ?Sized> Integrator<S> for Dopri5 {
    fn init(&mut self, system: &S, t0: f64, y0: &[f64]) -> Result<(), OdeError> {
        self.book.begin_init(system, t0, y0)?;
        let n = y0.len();
        for v in [
            &mut self.y_new,
            &mut self.y_stage,
            &mut self.k2,
            &mut self.k3,
            &mut self.k4,
            &mut self.k5,
            &mut self.k6,
            &mut self.k7,
            &mut self.dense_k3,
            &mut self.dense_k4,
            &mut self.dense_k5,
            &mut self.dense_k6,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.h_last = 0.0;
        self.h_guess = None;
        self.book.reset(t0, y0);
        self.last.reset(t0, y0);
        self.refresh_derivative(system)?;
        self.book.finish_init()
    }

    /// One accepted step (after as many rejected attempts as error control
    /// or failing right-hand sides need), never past `t_limit` or the next
    /// stop time. A `t_limit` equal to the current time takes no step and
    /// returns a zero-length [`Step`] with [`Landing::Limit`].
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::DimensionChanged`] if
    /// `system` has another dimension than at `init`, [`OdeError::EndBeforeStart`],
    /// [`OdeError::StepBudgetExceeded`], [`OdeError::StepSizeTooSmall`],
    /// [`OdeError::RhsFailed`]; each names the time reached, where the
    /// integrator stays.
    fn step(&mut self, system: &S, t_limit: f64) -> Result<Step, OdeError> {
        if let Some(step) = self.book.begin_step(system, t_limit)? {
            return Ok(step);
        }
        let t = self.book.t;
        if !self.last.f_valid {
            self.refresh_derivative(system)?;
        }
        let (t_end, is_stop) = self.book.segment_end(t_limit);
        let fixed = self.book.options.fixed_step;
        let mut h_try = match (fixed, self.h_guess) {
            (Some(h), _) => h,
            (None, Some(h)) => h,
            (None, None) => self.starting_step(system, t_end),
        };
        if fixed.is_none() {
            h_try = h_try.min(self.book.options.max_step);
        }
        let h_floor = self
            .book
            .options
            .min_step
            .max(16.0 * (t.abs().next_up() - t.abs()));
        loop {
            self.book.check_budget()?;
            let (h, lands) = clamp_step(t, h_try, t_end);
            let t_new = if lands { t_end } else { t + h };
            if t_new <= t {
                return Err(OdeError::StepSizeTooSmall {
                    t,
                    h,
                    h_min: h_floor,
                });
            }
            let landing = Landing::after(lands, is_stop);
            let branch_end = if landing == Landing::StopTime {
                Branch::Left
            } else {
                Branch::Right
            };
            match self.attempt(system, h, t_new, branch_end, fixed.is_none()) {
                Ok(err) if fixed.is_some() || err <= 1.0 => {
                    if fixed.is_none() {
                        self.h_guess = Some(self.accept_proposal(h, err, h_try));
                    }
                    self.commit(t_new, h);
                    if landing == Landing::StopTime {
                        // Keep the left-branch k7 for the dense output,
                        // restart on the right branch.
                        self.restart_now(system)?;
                    }
                    return Ok(Step::new(t, t_new, landing));
                }
                Ok(err) => {
                    // Error test failed.
                    self.book.stats.rejected_steps += 1;
                    self.last_rejected = true;
                    let fac11 = err.powf(EXPO1);
                    h_try = h / (1.0 / FAC_MIN).min(fac11 / SAFETY);
                    self.h_guess = Some(h_try);
                    if h_try < h_floor {
                        return Err(OdeError::StepSizeTooSmall {
                            t,
                            h: h_try,
                            h_min: h_floor,
                        });
                    }
                }
                Err(source) => {
                    if fixed.is_some() {
                        return Err(OdeError::RhsFailed { t, source });
                    }
                    self.book.stats.rejected_steps += 1;
                    self.last_rejected = true;
                    h_try = h / RHS_FAILURE_SHRINK;
                    self.h_guess = Some(h_try);
                    if h_try < h_floor {
                        return Err(OdeError::RhsFailed { t, source });
                    }
                }
            }
        }
    }

    /// Re-evaluates `f` at the current state on the right branch and
    /// forgets the controller's error history; the step-size guess is kept.
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::DimensionChanged`],
    /// [`OdeError::RhsFailed`].
    fn restart(&mut self, system: &S) -> Result<(), OdeError> {
        self.book.check_ready(system)?;
        self.restart_now(system)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use railwear_ode::wrms_norm;

    /// The fused error norm is the documented one: the weighted RMS norm of
    /// `Options::error_weights` at `max(|y|, |y_new|)`.
    #[test]
    fn fused_error_norm_equals_wrms_norm_of_error_weights() {
        let options = Options::default().with_tolerances(1e-5, 1e-8);
        let y = [1.0, -2.0, 3e-7, 0.0];
        let y_new = [1.1, -1.5, -4e-7, 1e-9];
        let k: Vec<[f64; 4]> = (0..6)
            .map(|j| {
                let j = j as f64;
                [j + 1.0, -2.0 * j, 0.5 * j * j, 1e-3]
            })
            .collect();
        let h = 1e-3;
        let (k1, k3, k4, k5, k6, k7) = (&k[0], &k[1], &k[2], &k[3], &k[4], &k[5]);
        let fused = error_norm(h, 1e-5, |_| 1e-8, &y, &y_new, k1, k3, k4, k5, k6, k7);
        let mut scale = [0.0; 4];
        for i in 0..4 {
            scale[i] = y[i].abs().max(y_new[i].abs());
        }
        let mut w = [0.0; 4];
        options.error_weights(&scale, &mut w);
        let mut err = [0.0; 4];
        for i in 0..4 {
            err[i] =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
        }
        let reference = wrms_norm(&err, &w);
        // Same operations in the same order: bitwise equal, no tolerance.
        assert_eq!(
            fused.to_bits(),
            reference.to_bits(),
            "{fused} vs {reference}"
        );
        let inf = [f64::INFINITY, 0.0, 0.0, 0.0];
        assert!(error_norm(h, 1e-5, |_| 1e-8, &y, &inf, k1, k3, k4, k5, k6, k7).is_infinite());
    }
}
