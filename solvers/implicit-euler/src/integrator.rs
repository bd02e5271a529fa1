//! The implicit Euler integrator: simplified Newton with a reused
//! factorisation, fixed or adaptive steps.

use railwear_linalg::{IterationMatrices, JacobianPoint, LinearSolver};
use railwear_ode::{
    Bookkeeping, Branch, Integrator, IntegratorCore, Landing, OdeError, OdeSystem, Options,
    PlannedStep, ROUND_OFF_ULPS, RhsError, Statistics, Step, eval_rhs, is_sliver, plan_step,
    wrms_norm,
};

use crate::NewtonOptions;

/// Safety factor of the step-size controller.
const SAFETY: f64 = 0.9;
/// Smallest ratio `h_new / h` the controller proposes after an error test.
const FAC_MIN: f64 = 0.2;
/// Largest ratio `h_new / h` the controller proposes after an accepted step.
const FAC_MAX: f64 = 5.0;
/// Step reduction after a Newton failure, a singular matrix or a failed
/// right-hand side (CVODE's `etacf`).
const FAIL_SHRINK: f64 = 0.25;

/// Why one step attempt failed (before any error test).
#[derive(Debug)]
enum Failure {
    /// The right-hand side or the Jacobian failed, or came out non-finite.
    Rhs(RhsError),
    /// Newton's iteration diverged, or would not converge in the budget.
    Newton,
    /// `I - h J` is singular.
    Singular,
}

/// Everything sized by the system's dimension, allocated once in `init`
/// (the current time and state are in the [`Bookkeeping`]).
#[derive(Debug, Clone)]
struct Workspace {
    n: usize,
    /// Start of the last step \[s\] and the state there (for interpolation).
    t_prev: f64,
    y_prev: Vec<f64>,
    /// Derivative at `(t, y)`: `f(t, y)` after init and restarts, the
    /// implicit Euler slope `(y - y_prev) / h` after a step.
    yp: Vec<f64>,
    /// Explicit Euler predictor of the step being tried.
    y_pred: Vec<f64>,
    /// The Newton iterate, and at the end the new state.
    y_new: Vec<f64>,
    /// `f(t_new, y_new)` during the iteration.
    f_new: Vec<f64>,
    /// Newton correction, then the error estimate.
    delta: Vec<f64>,
    /// Error weights, and the magnitudes they are computed from.
    weights: Vec<f64>,
    scale: Vec<f64>,
    /// Where the next Jacobian is evaluated: the accepted state, or the
    /// last Newton iterate of a failed attempt; time \[s\], branch, state,
    /// and `f` there when it is known exactly.
    t_jac: f64,
    branch_jac: Branch,
    y_jac: Vec<f64>,
    f_jac: Vec<f64>,
    /// The Jacobian and the iteration matrix `I - h J`, dense or sparse.
    linear: IterationMatrices,
}

impl Workspace {
    fn new(n: usize, linear: IterationMatrices) -> Self {
        let v = || vec![0.0; n];
        Self {
            n,
            t_prev: 0.0,
            y_prev: v(),
            yp: v(),
            y_pred: v(),
            y_new: v(),
            f_new: v(),
            delta: v(),
            weights: v(),
            scale: v(),
            t_jac: 0.0,
            branch_jac: Branch::Right,
            y_jac: v(),
            f_jac: v(),
            linear,
        }
    }

    /// The next Jacobian is evaluated at the accepted state `(t, y)` (time
    /// in \[s\]); `f` there is known exactly only right after a restart
    /// (`yp`).
    fn jacobian_at_accepted_state(&mut self, (t, y): (f64, &[f64]), f_known: bool) -> bool {
        self.t_jac = t;
        self.branch_jac = Branch::Right;
        self.y_jac.copy_from_slice(y);
        if f_known {
            self.f_jac.copy_from_slice(&self.yp);
        }
        f_known
    }
}

/// Controller and reuse state that is not sized by `n`.
#[derive(Debug, Clone, Copy)]
struct Control {
    /// Step proposed for the next attempt \[s\]; `None` asks for a starting step.
    h_next: Option<f64>,
    /// The Jacobian must be evaluated at the next attempt.
    jac_needed: bool,
    /// The Jacobian was evaluated since the last accepted step (so a
    /// failure cannot be blamed on its age).
    jac_current: bool,
    /// Accepted steps since the Jacobian was evaluated.
    jac_age: u64,
    /// `f` at the point of the next Jacobian is in `f_jac`.
    f_jac_known: bool,
    /// The point of the next Jacobian is the last iterate of a failed
    /// attempt (not the accepted state).
    jac_point_iterate: bool,
    /// The current Jacobian was evaluated at such an iterate.
    jac_from_iterate: bool,
    /// The step the iteration matrix was factorised for \[s\]; `None` when
    /// there is no valid factorisation.
    h_lu: Option<f64>,
    /// Hairer's `faccon`: the `eta = theta / (1 - theta)` of the last
    /// iteration that measured a rate, carried to the first iteration of the
    /// next step.
    eta: f64,
    /// Refactorise at the next attempt whenever `h` changed (slow rate).
    refactor_on_change: bool,
    /// The last attempt failed its error test: do not grow the next step.
    after_rejection: bool,
    /// A restart at a stop time could not evaluate the right-hand side; it
    /// is retried before the next step.
    restart_pending: bool,
}

impl Control {
    const FRESH: Self = Self {
        h_next: None,
        jac_needed: true,
        jac_current: false,
        jac_age: 0,
        f_jac_known: false,
        jac_point_iterate: false,
        jac_from_iterate: false,
        h_lu: None,
        eta: 1.0,
        refactor_on_change: false,
        after_rejection: false,
        restart_pending: false,
    };
}

/// The implicit (backward) Euler method, `y_{n+1} = y_n + h f(t_{n+1}, y_{n+1})`,
/// L-stable and first order, with fixed steps (`options.fixed_step =
/// Some(h)`) or adaptive steps (`None`). See the [crate
/// documentation](crate) for the algorithm and its tuning.
#[derive(Debug, Clone)]
pub struct ImplicitEuler {
    /// Name, options, stop times, time, state, statistics.
    book: Bookkeeping,
    newton: NewtonOptions,
    linear_solver: LinearSolver,
    control: Control,
    /// Allocated by the first `init`, reused by later ones of the same size.
    ws: Option<Workspace>,
}

impl Default for ImplicitEuler {
    fn default() -> Self {
        Self::new(Options::default())
    }
}

impl ImplicitEuler {
    /// The integrator configured by `options` (checked in
    /// [`Integrator::init`]), with the default [`NewtonOptions`].
    #[must_use]
    pub fn new(options: Options) -> Self {
        Self {
            book: Bookkeeping::new("implicit-euler", false, options),
            newton: NewtonOptions::default(),
            linear_solver: LinearSolver::Auto,
            control: Control::FRESH,
            ws: None,
        }
    }

    /// Replaces the Newton tuning (checked in [`Integrator::init`]).
    #[must_use]
    pub fn with_newton(mut self, newton: NewtonOptions) -> Self {
        self.newton = newton;
        self
    }

    /// Chooses dense or sparse linear algebra (default
    /// [`LinearSolver::Auto`]: sparse LU when the system declares a Jacobian
    /// pattern and has more than [`railwear_linalg::SPARSE_FROM_DIM`]
    /// states). Takes effect at the next [`Integrator::init`].
    #[must_use]
    pub fn with_linear_solver(mut self, solver: LinearSolver) -> Self {
        self.linear_solver = solver;
        self
    }

    /// The linear-algebra choice in use.
    #[must_use]
    pub fn linear_solver(&self) -> LinearSolver {
        self.linear_solver
    }

    /// Whether the current run factorises its iteration matrix sparse
    /// (false before [`Integrator::init`]).
    #[must_use]
    pub fn is_sparse(&self) -> bool {
        self.ws.as_ref().is_some_and(|ws| ws.linear.is_sparse())
    }

    /// Symbolic analyses of the Jacobian pattern in the current run: one at
    /// init, one more at each stop time where the pattern key changed (0 on
    /// the dense path).
    #[must_use]
    pub fn pattern_analyses(&self) -> u64 {
        self.ws.as_ref().map_or(0, |ws| ws.linear.analyses())
    }

    /// The Newton tuning in use.
    #[must_use]
    pub fn newton_options(&self) -> &NewtonOptions {
        &self.newton
    }

    /// Whether the step size is fixed (`options.fixed_step` is set).
    #[must_use]
    pub fn is_fixed_step(&self) -> bool {
        self.book.options.fixed_step.is_some()
    }

    /// The step the adaptive controller will try next \[s\], if it has one
    /// (none before the first step and after a restart).
    #[must_use]
    pub fn next_step_size(&self) -> Option<f64> {
        match self.book.options.fixed_step {
            Some(h) => Some(h),
            None => self.control.h_next,
        }
    }
}

/// Evaluates `f` on `branch` and counts it.
#[inline]
fn rhs_counted<S: OdeSystem + ?Sized>(
    system: &S,
    stats: &mut Statistics,
    branch: Branch,
    t: f64,
    y: &[f64],
    f: &mut [f64],
) -> Result<(), RhsError> {
    stats.rhs_evaluations += 1;
    eval_rhs(system, branch, t, y, f)
}

/// Forgets the history at the current point: `yp = f(t, y)` on the right
/// branch, a new starting step, a new Jacobian.
fn restart_at<S: OdeSystem + ?Sized>(
    system: &S,
    book: &mut Bookkeeping,
    ws: &mut Workspace,
    control: &mut Control,
) -> Result<(), OdeError> {
    *control = Control::FRESH;
    control.restart_pending = true;
    let t = book.t;
    ws.linear
        .refresh_pattern(system, t)
        .map_err(|e| e.into_ode_error(t))?;
    book.evaluate_derivative(system, &mut ws.yp)?;
    control.restart_pending = false;
    control.f_jac_known = ws.jacobian_at_accepted_state((t, &book.y), true);
    control.jac_point_iterate = false;
    Ok(())
}

impl ImplicitEuler {
    /// One attempt of a step of size `h` from the current time and state to `t_new`,
    /// evaluating `f` at `t_new` on `branch`. On success `ws.y_new` holds
    /// the new state and the result is the weighted error estimate (0 in
    /// fixed mode, where none is computed).
    fn attempt<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        h: f64,
        t_new: f64,
        branch: Branch,
    ) -> Result<f64, Failure> {
        let Some(ws) = self.ws.as_mut() else {
            return Err(Failure::Newton);
        };
        let Bookkeeping {
            options, y, stats, ..
        } = &mut self.book;
        let control = &mut self.control;
        let newton = &self.newton;
        let adaptive = options.fixed_step.is_none();

        for ((p, y), yp) in ws.y_pred.iter_mut().zip(y.iter()).zip(&ws.yp) {
            *p = y + h * yp;
        }
        options.error_weights(y, &mut ws.weights);
        ws.y_new.copy_from_slice(&ws.y_pred);
        rhs_counted(system, stats, branch, t_new, &ws.y_new, &mut ws.f_new)
            .map_err(Failure::Rhs)?;

        if control.jac_needed {
            // At the accepted state (or the last iterate of a failed
            // attempt), where differences need an exact f: evaluated here
            // unless a restart left it.
            if ws.linear.needs_rhs_for_jacobian() && !control.f_jac_known {
                rhs_counted(
                    system,
                    stats,
                    ws.branch_jac,
                    ws.t_jac,
                    &ws.y_jac,
                    &mut ws.f_jac,
                )
                .map_err(Failure::Rhs)?;
                control.f_jac_known = true;
            }
            ws.linear
                .evaluate_jacobian(
                    system,
                    stats,
                    JacobianPoint {
                        branch: ws.branch_jac,
                        t: ws.t_jac,
                        y: &ws.y_jac,
                        f: &ws.f_jac,
                    },
                    &ws.weights,
                )
                .map_err(Failure::Rhs)?;
            control.jac_needed = false;
            control.jac_current = true;
            control.jac_from_iterate = control.jac_point_iterate;
            control.jac_age = 0;
            control.h_lu = None;
        }

        let refactor = match control.h_lu {
            None => true,
            Some(h_lu) => {
                let change = (h / h_lu - 1.0).abs();
                change > newton.refactor_ratio || (control.refactor_on_change && h != h_lu)
            }
        };
        if refactor {
            stats.lu_factorisations += 1;
            control.refactor_on_change = false;
            control.h_lu = None;
            ws.linear
                .factorise_real(1.0, -h)
                .map_err(|_| Failure::Singular)?;
            control.h_lu = Some(h);
        }

        // Simplified Newton on G(y) = y - y_n - h f(t_new, y) = 0 with the
        // rate-based stopping test of Hairer & Wanner (IV.8).
        let kappa = newton.convergence_factor;
        let max_iter = newton.max_iterations;
        let mut eta = control.eta.max(f64::EPSILON).powf(0.8);
        let mut norm_old = 0.0;
        let mut theta_seen: Option<f64> = None;
        let mut converged = false;
        for k in 0..max_iter {
            if k > 0 {
                rhs_counted(system, stats, branch, t_new, &ws.y_new, &mut ws.f_new)
                    .map_err(Failure::Rhs)?;
            }
            for (((d, y), f), yk) in ws
                .delta
                .iter_mut()
                .zip(y.iter())
                .zip(&ws.f_new)
                .zip(&ws.y_new)
            {
                *d = y + h * f - yk;
            }
            ws.linear.solve_real(&mut ws.delta);
            stats.newton_iterations += 1;
            let norm = wrms_norm(&ws.delta, &ws.weights);
            if !norm.is_finite() {
                break;
            }
            for (yk, d) in ws.y_new.iter_mut().zip(&ws.delta) {
                *yk += d;
            }
            if k > 0 {
                let theta = norm / norm_old;
                if theta >= 0.99 {
                    break;
                }
                eta = theta / (1.0 - theta);
                theta_seen = Some(theta);
                // Would the remaining iterations, contracting at theta,
                // still not reach the tolerance?
                let remaining = i32::try_from(max_iter - 1 - k).unwrap_or(i32::MAX);
                if eta * norm * theta.powi(remaining) > kappa {
                    break;
                }
            }
            if eta * norm <= kappa {
                converged = true;
                break;
            }
            norm_old = norm.max(f64::EPSILON);
        }
        if !converged {
            control.eta = 1.0;
            return Err(Failure::Newton);
        }
        control.eta = eta;
        if theta_seen.is_some_and(|theta| theta > newton.slow_rate) {
            control.refactor_on_change = true;
        }

        if !adaptive {
            return Ok(0.0);
        }
        // Local error of implicit Euler, -h^2/2 y'' ~ (h/2)(f_{n+1} - f_n)
        // = (y_{n+1} - y_pred) / 2, filtered through (I - h J)^-1.
        for ((d, yn), p) in ws.delta.iter_mut().zip(&ws.y_new).zip(&ws.y_pred) {
            *d = 0.5 * (yn - p);
        }
        ws.linear.solve_real(&mut ws.delta);
        for ((s, y), yn) in ws.scale.iter_mut().zip(y.iter()).zip(&ws.y_new) {
            *s = y.abs().max(yn.abs());
        }
        options.error_weights(&ws.scale, &mut ws.weights);
        let err = wrms_norm(&ws.delta, &ws.weights);
        if err.is_finite() {
            Ok(err)
        } else {
            Err(Failure::Newton)
        }
    }
}

impl<S: OdeSystem + ?Sized> Integrator<S> for ImplicitEuler {
    fn init(&mut self, system: &S, t0: f64, y0: &[f64]) -> Result<(), OdeError> {
        self.book.begin_init(system, t0, y0)?;
        self.newton.validate()?;
        let n = y0.len();
        let linear = IterationMatrices::build(system, self.linear_solver, false, t0)
            .map_err(|e| e.into_ode_error("implicit-euler", n, t0))?;
        match self.ws.as_mut() {
            Some(ws) if ws.n == n => ws.linear = linear,
            _ => self.ws = Some(Workspace::new(n, linear)),
        }
        let Some(ws) = self.ws.as_mut() else {
            return Err(OdeError::NotInitialised);
        };
        ws.t_prev = t0;
        ws.y_prev.copy_from_slice(y0);
        self.book.reset(t0, y0);
        restart_at(system, &mut self.book, ws, &mut self.control)?;
        self.book.finish_init()
    }

    fn step(&mut self, system: &S, t_limit: f64) -> Result<Step, OdeError> {
        if let Some(step) = self.book.begin_step(system, t_limit)? {
            return Ok(step);
        }
        let t = self.book.t;
        if self.control.restart_pending {
            self.restart_now(system)?;
        }
        let (t_seg, is_stop) = self.book.segment_end(t_limit);
        if is_sliver(t, t_seg) {
            return self.reach_without_a_step(system, t, t_seg, is_stop);
        }
        let fixed = self.book.options.fixed_step;

        loop {
            self.book.check_budget()?;
            let h_want = match (fixed, self.control.h_next) {
                (Some(h), _) | (None, Some(h)) => h,
                (None, None) => self.starting_step(system, t_seg)?,
            };
            let PlannedStep {
                h,
                t_new,
                lands,
                branch,
            } = plan_step(t, h_want, t_seg, is_stop)?;
            let h_round_off = ROUND_OFF_ULPS * f64::EPSILON * t.abs();

            match self.attempt(system, h, t_new, branch) {
                Ok(err) if fixed.is_some() || err <= 1.0 => {
                    self.accept(h, t_new, err, h_want, lands);
                    let landing = Landing::after(lands, is_stop);
                    if landing == Landing::StopTime {
                        self.book.stats.restarts += 1;
                        self.restart_now(system)?;
                    }
                    return Ok(Step::new(t, t_new, landing));
                }
                Ok(err) => {
                    // Error test failed: shrink, never grow, and retry.
                    self.book.stats.rejected_steps += 1;
                    let ratio = (SAFETY / err.sqrt()).clamp(FAC_MIN, 1.0);
                    let h_new = h * ratio;
                    self.control.after_rejection = true;
                    let min_step = self.book.options.min_step;
                    if h_new < min_step || h_new <= h_round_off {
                        return Err(OdeError::StepSizeTooSmall {
                            t,
                            h: h_new,
                            h_min: min_step.max(h_round_off),
                        });
                    }
                    self.control.h_next = Some(h_new);
                }
                Err(failure) => {
                    self.book.stats.rejected_steps += 1;
                    if matches!(failure, Failure::Newton) {
                        self.book.stats.newton_failures += 1;
                    }
                    // First blame the Jacobian: retry at the same step with
                    // a fresh one if it is old, or if Newton failed with a
                    // Jacobian of the accepted state and has a finite last
                    // iterate to take a new one at.
                    let stale = !self.control.jac_current;
                    let from_iterate = self.control.jac_from_iterate;
                    let failure = match failure {
                        Failure::Newton | Failure::Singular
                            if stale || (!from_iterate && self.iterate_is_finite(&failure)) =>
                        {
                            self.control.jac_needed = true;
                            self.jacobian_after_failure(&failure, t_new, branch);
                            continue;
                        }
                        other => other,
                    };
                    if fixed.is_some() {
                        return Err(match failure {
                            Failure::Rhs(source) => OdeError::RhsFailed { t, source },
                            Failure::Newton => OdeError::NewtonFailed { t, h },
                            Failure::Singular => OdeError::SingularMatrix { t },
                        });
                    }
                    let h_new = h * FAIL_SHRINK;
                    if h_new < self.book.options.min_step || h_new <= h_round_off {
                        return Err(match failure {
                            Failure::Rhs(source) => OdeError::RhsFailed { t, source },
                            Failure::Newton => OdeError::NewtonFailed { t, h },
                            Failure::Singular => OdeError::SingularMatrix { t },
                        });
                    }
                    self.control.h_next = Some(h_new);
                }
            }
        }
    }

    fn restart(&mut self, system: &S) -> Result<(), OdeError> {
        self.book.check_ready(system)?;
        self.book.stats.restarts += 1;
        self.restart_now(system)
    }
}

impl ImplicitEuler {
    /// Where the Jacobian of a retry after a failure with an old Jacobian
    /// is evaluated: at the last Newton iterate when the iteration failed
    /// and that iterate is finite (it is nearer the solution than the
    /// accepted state, whose Jacobian has just failed), else at the
    /// accepted state.
    fn jacobian_after_failure(&mut self, failure: &Failure, t_new: f64, branch: Branch) {
        let at_iterate = self.iterate_is_finite(failure);
        let Some(ws) = self.ws.as_mut() else {
            return;
        };
        if at_iterate {
            ws.t_jac = t_new;
            ws.branch_jac = branch;
            ws.y_jac.copy_from_slice(&ws.y_new);
            self.control.f_jac_known = false;
        } else {
            self.control.f_jac_known =
                ws.jacobian_at_accepted_state((self.book.t, &self.book.y), false);
        }
        self.control.jac_point_iterate = at_iterate;
    }

    /// Whether `failure` is a Newton failure whose last iterate (in
    /// `y_new`) is finite.
    fn iterate_is_finite(&self, failure: &Failure) -> bool {
        matches!(failure, Failure::Newton)
            && self
                .ws
                .as_ref()
                .is_some_and(|ws| ws.y_new.iter().all(|v| v.is_finite()))
    }

    /// Moves from `t` onto the segment end `t_seg`, a sliver of round-off
    /// ahead (see [`railwear_ode::SLIVER_ULPS`]), with the state unchanged; restarts there
    /// if it is a stop time. Not counted as a step; the step the controller
    /// wants next is kept.
    fn reach_without_a_step<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        t: f64,
        t_seg: f64,
        is_stop: bool,
    ) -> Result<Step, OdeError> {
        let Some(ws) = self.ws.as_mut() else {
            return Err(OdeError::NotInitialised);
        };
        ws.t_prev = t;
        ws.y_prev.copy_from_slice(&self.book.y);
        self.book.t = t_seg;
        let landing = if is_stop {
            self.book.stats.restarts += 1;
            self.restart_now(system)?;
            Landing::StopTime
        } else {
            Landing::Limit
        };
        Ok(Step::new(t, t_seg, landing))
    }

    /// [`restart_at`] on this integrator's workspace.
    fn restart_now<S: OdeSystem + ?Sized>(&mut self, system: &S) -> Result<(), OdeError> {
        let Some(ws) = self.ws.as_mut() else {
            return Err(OdeError::NotInitialised);
        };
        restart_at(system, &mut self.book, ws, &mut self.control)
    }

    /// The starting step of an adaptive run (after init and restarts):
    /// Hairer-Norsett-Wanner's estimate for order 1, or `options.initial_step`.
    fn starting_step<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        t_end: f64,
    ) -> Result<f64, OdeError> {
        let Some(ws) = self.ws.as_mut() else {
            return Err(OdeError::NotInitialised);
        };
        let scratch = (&mut ws.weights[..], &mut ws.y_pred[..], &mut ws.f_new[..]);
        let h = self
            .book
            .starting_step(system, (1, &ws.yp), t_end, scratch)?;
        self.control.h_next = Some(h);
        Ok(h)
    }

    /// Accepts the attempt in `ws.y_new`: moves the state, updates the
    /// derivative and the reuse state, and proposes the next step.
    fn accept(&mut self, h: f64, t_new: f64, err: f64, h_want: f64, lands: bool) {
        let Some(ws) = self.ws.as_mut() else {
            return;
        };
        let book = &mut self.book;
        book.stats.steps += 1;
        std::mem::swap(&mut ws.y_prev, &mut book.y);
        std::mem::swap(&mut book.y, &mut ws.y_new);
        let inv_h = 1.0 / h;
        for ((d, y), yp) in ws.yp.iter_mut().zip(&book.y).zip(&ws.y_prev) {
            *d = (y - yp) * inv_h;
        }
        ws.t_prev = book.t;
        book.t = t_new;

        let control = &mut self.control;
        control.jac_current = false;
        control.jac_age += 1;
        if control.jac_age >= self.newton.max_jacobian_age {
            control.jac_needed = true;
            control.f_jac_known = ws.jacobian_at_accepted_state((book.t, &book.y), false);
            control.jac_point_iterate = false;
        }
        if book.options.fixed_step.is_none() {
            let mut upper = if control.after_rejection {
                1.0
            } else {
                FAC_MAX
            };
            if lands && h < h_want {
                // A step shortened to land may return to the step the
                // controller wanted, if its error allows.
                upper = upper.max(h_want / h);
            }
            let ratio = if err > 0.0 {
                (SAFETY / err.sqrt()).clamp(FAC_MIN, upper)
            } else {
                upper
            };
            control.h_next = Some((h * ratio).min(book.options.max_step));
            control.after_rejection = false;
        }
    }
}

impl IntegratorCore for ImplicitEuler {
    /// Linear interpolation over the last step (not a dense output of the
    /// method's order: [`IntegratorCore::has_dense_output`] is `false`);
    /// see [`IntegratorCore::interpolate`].
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::BufferLength`] if `y` does
    /// not have the system's dimension, [`OdeError::InterpolationOutOfRange`].
    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), OdeError> {
        let Some(ws) = &self.ws else {
            return Err(OdeError::NotInitialised);
        };
        if self.book.interpolation_end(t, (ws.t_prev, &ws.y_prev), y)? {
            return Ok(());
        }
        let (t_lo, t_hi) = (ws.t_prev, self.book.t);
        let s = (t - t_lo) / (t_hi - t_lo);
        for ((out, a), b) in y.iter_mut().zip(&ws.y_prev).zip(&self.book.y) {
            *out = a + s * (b - a);
        }
        Ok(())
    }

    fn bookkeeping(&self) -> &Bookkeeping {
        &self.book
    }

    /// Replaces the stop times; see [`IntegratorCore::set_stop_times`].
    ///
    /// # Errors
    /// [`OdeError::StopTimesNotIncreasing`].
    fn set_stop_times(&mut self, times: &[f64]) -> Result<(), OdeError> {
        self.book.set_stop_times(times)
    }
}
