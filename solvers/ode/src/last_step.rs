//! The last step of an explicit Runge-Kutta method whose end derivative is
//! the next step's first stage (RK4, Dormand-Prince).

use crate::{Bookkeeping, OdeError, OdeSystem};

/// What an explicit Runge-Kutta method keeps between steps besides its
/// [`Bookkeeping`]: the start of the last step, the derivative at the
/// current point (the first stage of the next step, evaluated once and used
/// twice), and the slopes at both ends of the last step for the
/// interpolant.
///
/// At a stop time the step's end slope is the left branch's and the next
/// first stage the right branch's, so the end slope moves to
/// [`f_end`](Self::f_end) ([`keep_end_slope`](Self::keep_end_slope)) and
/// `f` is evaluated afresh ([`refresh`](Self::refresh)).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LastStep {
    /// Start of the last step \[s\] (the initial time before the first).
    pub t_prev: f64,
    /// State at `t_prev`.
    pub y_prev: Vec<f64>,
    /// `f(t, y)` at the current point on the right branch: the first stage
    /// of the next step.
    pub f: Vec<f64>,
    /// Whether `f` holds a valid derivative (false after a failed
    /// evaluation).
    pub f_valid: bool,
    /// `f(t_prev, y_prev)`: the slope at the start of the last step.
    pub f_prev: Vec<f64>,
    /// The slope at the end of the last step when it is not `f` (the left
    /// branch at a stop time, or the derivative before a restart).
    pub f_end: Vec<f64>,
    /// Whether the slope at the end of the last step is `f` (else `f_end`).
    pub end_in_f: bool,
}

impl LastStep {
    /// Sizes the buffers for `y0.len()` components and starts at the
    /// initial condition `y(t0) = y0` (time in \[s\]), where the last step is
    /// empty; `f` is left to [`refresh`](Self::refresh).
    pub fn reset(&mut self, t0: f64, y0: &[f64]) {
        let n = y0.len();
        for v in [
            &mut self.y_prev,
            &mut self.f,
            &mut self.f_prev,
            &mut self.f_end,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.t_prev = t0;
        self.y_prev.copy_from_slice(y0);
        self.end_in_f = true;
    }

    /// Evaluates `f` at the current time and state of `book` on the right
    /// branch, counted in its statistics.
    ///
    /// # Errors
    /// [`OdeError::RhsFailed`] naming the current time; `f` is then invalid.
    pub fn refresh<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        book: &mut Bookkeeping,
    ) -> Result<(), OdeError> {
        self.f_valid = false;
        book.evaluate_derivative(system, &mut self.f)?;
        self.f_valid = true;
        Ok(())
    }

    /// Keeps the end slope of the last step for the interpolant before `f`
    /// is re-evaluated (at a stop time, or at a restart).
    pub fn keep_end_slope(&mut self) {
        if self.end_in_f {
            std::mem::swap(&mut self.f_end, &mut self.f);
            self.end_in_f = false;
        }
    }

    /// The slope at the end of the last step.
    #[must_use]
    pub fn end_slope(&self) -> &[f64] {
        if self.end_in_f { &self.f } else { &self.f_end }
    }

    /// Accepts a step to `t_new` \[s\] whose new state is in `y_new` and
    /// whose end derivative is in `f_new`: the current point becomes the
    /// step's start, the new one the current point (buffers are swapped,
    /// not copied, so `y_new` and `f_new` come back as free workspace), and
    /// the step is counted.
    pub fn commit(
        &mut self,
        book: &mut Bookkeeping,
        t_new: f64,
        y_new: &mut Vec<f64>,
        f_new: &mut Vec<f64>,
    ) {
        use std::mem::swap;
        swap(&mut self.y_prev, &mut book.y);
        swap(&mut book.y, y_new);
        swap(&mut self.f_prev, &mut self.f);
        swap(&mut self.f, f_new);
        self.end_in_f = true;
        self.t_prev = book.t;
        book.t = t_new;
        book.stats.steps += 1;
    }

    /// The interpolation's checks and end points over the last step
    /// ([`Bookkeeping::interpolation_end`]).
    ///
    /// # Errors
    /// As [`Bookkeeping::interpolation_end`].
    pub fn interpolation_end(
        &self,
        book: &Bookkeeping,
        t: f64,
        y: &mut [f64],
    ) -> Result<bool, OdeError> {
        book.interpolation_end(t, (self.t_prev, &self.y_prev), y)
    }
}
