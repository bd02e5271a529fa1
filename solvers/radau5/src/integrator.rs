//! The Radau IIA (order 5) integrator: simplified Newton on the transformed
//! real and complex systems, embedded error estimate, Gustafsson's step
//! control, reuse of the Jacobian and of the factorisations.

// Index loops over the parallel stage arrays mirror the method's formulas
// (RADAU5's loops over components) more clearly than zipped iterators.
#![allow(clippy::needless_range_loop)]

use railwear_ode::{
    Bookkeeping, Branch, Integrator, IntegratorCore, Landing, OdeError, OdeSystem, Options,
    PlannedStep, ROUND_OFF_ULPS, RhsError, Step, check_buffer, eval_rhs, is_sliver, plan_step,
};

use railwear_linalg::{IterationMatrices, JacobianPoint, LinearSolver};

/// Coefficients of Radau IIA order 5 (Hairer & Wanner, IV.8, and RADAU5).
#[derive(Debug, Clone, Copy)]
struct Coefficients {
    c1: f64,
    c2: f64,
    c1m1: f64,
    c2m1: f64,
    c1mc2: f64,
    /// Error-estimate weights `dd1, dd2, dd3`.
    dd: [f64; 3],
    /// Real eigenvalue `gamma` of `A^-1`.
    gamma: f64,
    /// Complex eigenvalue pair `alpha +- i beta` of `A^-1`.
    alpha: f64,
    beta: f64,
}

impl Coefficients {
    fn new() -> Self {
        let sq6 = 6f64.sqrt();
        let c1 = (4.0 - sq6) / 10.0;
        let c2 = (4.0 + sq6) / 10.0;
        let cbrt81 = 81f64.powf(1.0 / 3.0);
        let cbrt9 = 9f64.powf(1.0 / 3.0);
        let u1 = (6.0 + cbrt81 - cbrt9) / 30.0;
        let alph = (12.0 - cbrt81 + cbrt9) / 60.0;
        let beta = (cbrt81 + cbrt9) * 3f64.sqrt() / 60.0;
        let cno = alph * alph + beta * beta;
        Self {
            c1,
            c2,
            c1m1: c1 - 1.0,
            c2m1: c2 - 1.0,
            c1mc2: c1 - c2,
            dd: [
                -(13.0 + 7.0 * sq6) / 3.0,
                (-13.0 + 7.0 * sq6) / 3.0,
                -1.0 / 3.0,
            ],
            gamma: 1.0 / u1,
            alpha: alph / cno,
            beta: beta / cno,
        }
    }
}

/// `T`, whose columns are the (real and imaginary parts of the) eigenvectors
/// of `A^-1` (RADAU5's `T11..T33`; `T32 = 1`, `T33 = 0`).
#[allow(clippy::excessive_precision)]
const T: [[f64; 3]; 3] = [
    [
        9.123_239_487_089_294_279_2e-2,
        -0.141_255_295_020_954_208_43,
        -3.002_919_410_514_742_449_2e-2,
    ],
    [
        0.241_717_932_707_107_018_96,
        0.204_129_352_293_799_931_99,
        0.382_942_112_757_261_937_79,
    ],
    [0.966_048_182_615_092_936_19, 1.0, 0.0],
];

/// `T^-1` (RADAU5's `TI11..TI33`).
#[allow(clippy::excessive_precision)]
const TI: [[f64; 3]; 3] = [
    [
        4.325_579_890_063_155_351_0,
        0.339_199_251_815_809_869_54,
        0.541_770_539_935_874_871_19,
    ],
    [
        -4.178_718_591_551_904_727_3,
        -0.327_682_820_761_062_387_08,
        0.476_623_554_500_550_451_96,
    ],
    [
        -0.502_872_634_945_786_875_95,
        2.571_926_949_855_605_429_2,
        -0.596_039_204_828_224_924_97,
    ],
];

/// Safety factor of the step-size controller.
const SAFETY: f64 = 0.9;
/// Smallest `h_new / h` after an error test (RADAU5's `FAC1 = 0.2`).
const FAC_MIN: f64 = 0.2;
/// Largest `h_new / h` (RADAU5's `FAC2 = 8`).
const FAC_MAX: f64 = 8.0;
/// Step reduction after an unexpected failure (Newton divergence, singular
/// matrix, failed right-hand side).
const FAIL_SHRINK: f64 = 0.5;
/// Step reduction after a rejected first step (RADAU5's 0.1).
const FIRST_SHRINK: f64 = 0.1;
/// Consecutive singular factorisations before giving up (RADAU5's 5).
const MAX_SINGULAR: u32 = 5;

/// Tuning of the Newton iteration, the reuse of Jacobian and
/// factorisations, and the choice of linear algebra. The defaults are
/// RADAU5's.
///
/// ```
/// use railwear_radau5::{LinearSolver, Tuning};
/// let tuning = Tuning::default()
///     .with_jacobian_reuse_rate(0.1)
///     .with_linear_solver(LinearSolver::Sparse);
/// assert!(tuning.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Tuning {
    /// Most Newton iterations per step attempt (>= 1; default 7, RADAU5's `NIT`).
    pub max_newton_iterations: u32,
    /// The Jacobian is kept for the next step when the last Newton
    /// iteration contracted at a rate `theta` at most this (0 < rate < 1;
    /// default 0.001, RADAU5's `THET`; 0.1 for expensive Jacobians).
    pub jacobian_reuse_rate: f64,
    /// The step (and so both factorisations) is kept when the controller's
    /// ratio `h_new / h` falls in this interval (default `[1, 1.2]`,
    /// RADAU5's `QUOT1`, `QUOT2`).
    pub keep_step_ratio: (f64, f64),
    /// Gustafsson's predictive controller (default `true`); `false` gives
    /// the classical `h err^(-1/4)` controller.
    pub predictive: bool,
    /// Dense or sparse iteration matrices (default [`LinearSolver::Auto`]).
    pub linear_solver: LinearSolver,
}

impl Default for Tuning {
    fn default() -> Self {
        Self {
            max_newton_iterations: 7,
            jacobian_reuse_rate: 0.001,
            keep_step_ratio: (1.0, 1.2),
            predictive: true,
            linear_solver: LinearSolver::Auto,
        }
    }
}

impl Tuning {
    /// Sets [`max_newton_iterations`](Self::max_newton_iterations).
    #[must_use]
    pub fn with_max_newton_iterations(mut self, n: u32) -> Self {
        self.max_newton_iterations = n;
        self
    }
    /// Sets [`jacobian_reuse_rate`](Self::jacobian_reuse_rate).
    #[must_use]
    pub fn with_jacobian_reuse_rate(mut self, rate: f64) -> Self {
        self.jacobian_reuse_rate = rate;
        self
    }
    /// Sets [`keep_step_ratio`](Self::keep_step_ratio).
    #[must_use]
    pub fn with_keep_step_ratio(mut self, low: f64, high: f64) -> Self {
        self.keep_step_ratio = (low, high);
        self
    }
    /// Sets [`predictive`](Self::predictive).
    #[must_use]
    pub fn with_predictive(mut self, predictive: bool) -> Self {
        self.predictive = predictive;
        self
    }
    /// Sets [`linear_solver`](Self::linear_solver).
    #[must_use]
    pub fn with_linear_solver(mut self, solver: LinearSolver) -> Self {
        self.linear_solver = solver;
        self
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`OdeError::InvalidOption`] naming the field as `radau5.<field>`.
    pub fn validate(&self) -> Result<(), OdeError> {
        let invalid = |name, value, valid| Err(OdeError::InvalidOption { name, value, valid });
        if self.max_newton_iterations == 0 {
            return invalid("radau5.max_newton_iterations", 0.0, "an integer >= 1");
        }
        let rate = self.jacobian_reuse_rate;
        if !(rate > 0.0 && rate < 1.0) {
            return invalid("radau5.jacobian_reuse_rate", rate, "a number in (0, 1)");
        }
        let (low, high) = self.keep_step_ratio;
        if !(low.is_finite() && low > 0.0 && low <= 1.0) {
            return invalid("radau5.keep_step_ratio.0", low, "a number in (0, 1]");
        }
        if !(high.is_finite() && high >= 1.0) {
            return invalid("radau5.keep_step_ratio.1", high, "a finite number >= 1");
        }
        Ok(())
    }
}

/// Everything sized by the system's dimension, allocated in `init` (the
/// current time and state are in the [`Bookkeeping`]).
#[derive(Debug)]
struct Workspace {
    n: usize,
    /// Start and length of the last accepted step \[s\] (dense output).
    t_prev: f64,
    h_prev: f64,
    /// `f(t, y)` at the current point (right branch).
    f0: Vec<f64>,
    /// Stage increments `z_k = Y_k - y`, and the stage derivatives during
    /// the iteration.
    z: [Vec<f64>; 3],
    /// Transformed increments `W = T^-1 Z`.
    w: [Vec<f64>; 3],
    /// Collocation polynomial of the last step (divided differences).
    cont: [Vec<f64>; 3],
    /// Error weights `1 / (rtol' |y| + atol')`.
    weights: Vec<f64>,
    /// A stage's state, then the error estimate's pieces.
    y_stage: Vec<f64>,
    err: Vec<f64>,
    err_f: Vec<f64>,
    linear: IterationMatrices,
}

impl Workspace {
    fn new(n: usize, linear: IterationMatrices) -> Self {
        let v = || vec![0.0; n];
        Self {
            n,
            t_prev: 0.0,
            h_prev: 0.0,
            f0: v(),
            z: [v(), v(), v()],
            w: [v(), v(), v()],
            cont: [v(), v(), v()],
            weights: v(),
            y_stage: v(),
            err: v(),
            err_f: v(),
            linear,
        }
    }
}

/// Controller and reuse state not sized by `n`.
#[derive(Debug, Clone, Copy)]
struct Control {
    /// Step for the next attempt \[s\]; `None` asks for a starting step.
    h_next: Option<f64>,
    /// No accepted step since init or restart: zero starting values, and
    /// the error estimate's extra solve when it fails.
    first: bool,
    /// The last attempt was rejected.
    reject: bool,
    /// The Jacobian is due before the next attempt.
    jac_needed: bool,
    /// The Jacobian was evaluated at the current point.
    jac_current: bool,
    /// The step the factorisations were built for \[s\].
    h_lu: Option<f64>,
    /// `theta / (1 - theta)` carried to the next Newton iteration.
    faccon: f64,
    /// The last Newton contraction rate.
    theta: f64,
    /// Gustafsson's memory: last accepted step and error.
    h_acc: f64,
    err_acc: f64,
    accepted_since_restart: u64,
    singular_in_a_row: u32,
    restart_pending: bool,
}

impl Control {
    const FRESH: Self = Self {
        h_next: None,
        first: true,
        reject: false,
        jac_needed: true,
        jac_current: false,
        h_lu: None,
        faccon: 1.0,
        theta: 1.0,
        h_acc: 0.0,
        err_acc: 1e-2,
        accepted_since_restart: 0,
        singular_in_a_row: 0,
        restart_pending: false,
    };
}

/// Why one attempt failed before its error test.
#[derive(Debug)]
enum Failure {
    /// Right-hand side or Jacobian failed or came out non-finite.
    Rhs(RhsError),
    /// Newton diverged (`theta >= 0.99`) or ran out of iterations.
    Newton,
    /// Newton would not converge in time: retry with `h * factor`.
    NewtonSlow(f64),
    /// An iteration matrix is singular.
    Singular,
}

/// Radau IIA of order 5 (RADAU5). See the [crate documentation](crate).
///
/// In its [`Statistics`](railwear_ode::Statistics), `lu_factorisations`
/// counts pairs (the real and the complex matrix), `linear_solves` solves
/// with both (Newton iterations) or with the real one (error estimates).
///
/// ```
/// use railwear_ode::{Integrator, IntegratorCore, Options};
/// use railwear_radau5::Radau5;
/// use railwear_validation::VanDerPol;
///
/// let vdpol = VanDerPol::default(); // eps = 1e-6, very stiff
/// let mut radau = Radau5::new(Options::default().with_tolerances(1e-6, 1e-6));
/// radau.init(&vdpol, 0.0, &VanDerPol::Y0).unwrap();
/// radau.advance_to(&vdpol, VanDerPol::T_END).unwrap();
/// let y1 = radau.state()[0];
/// assert!((y1 - VanDerPol::REFERENCE[0]).abs() < 1e-4 * y1.abs());
/// ```
#[derive(Debug)]
pub struct Radau5 {
    /// Name, options, stop times, time, state, statistics.
    book: Bookkeeping,
    tuning: Tuning,
    coeff: Coefficients,
    control: Control,
    ws: Option<Workspace>,
}

impl Default for Radau5 {
    fn default() -> Self {
        Self::new(Options::default())
    }
}

impl IntegratorCore for Radau5 {
    /// Evaluates the collocation polynomial of the last step at `t`.
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::BufferLength`],
    /// [`OdeError::InterpolationOutOfRange`].
    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), OdeError> {
        let Some(ws) = &self.ws else {
            return Err(OdeError::NotInitialised);
        };
        check_buffer(self.book.initialised, ws.n, y.len())?;
        let (t_lo, t_hi) = (ws.t_prev, self.book.t);
        if !(t >= t_lo && t <= t_hi) {
            return Err(OdeError::InterpolationOutOfRange { t, t_lo, t_hi });
        }
        let y_hi = &self.book.y;
        if t == t_hi || ws.h_prev == 0.0 {
            y.copy_from_slice(y_hi);
            return Ok(());
        }
        let s = (t - t_hi) / ws.h_prev;
        let (c1m1, c2m1) = (self.coeff.c1m1, self.coeff.c2m1);
        let [k1, k2, k3] = &ws.cont;
        for i in 0..ws.n {
            y[i] = y_hi[i] + s * (k1[i] + (s - c2m1) * (k2[i] + (s - c1m1) * k3[i]));
        }
        Ok(())
    }
    fn bookkeeping(&self) -> &Bookkeeping {
        &self.book
    }
    /// Replaces the stop times.
    ///
    /// # Errors
    /// [`OdeError::StopTimesNotIncreasing`].
    fn set_stop_times(&mut self, times: &[f64]) -> Result<(), OdeError> {
        self.book.set_stop_times(times)
    }
}

impl Radau5 {
    /// The integrator configured by `options` (checked in
    /// [`Integrator::init`]), with the default [`Tuning`]. With
    /// `options.fixed_step` set it takes that step without error control
    /// (Newton still iterates to convergence).
    #[must_use]
    pub fn new(options: Options) -> Self {
        Self {
            book: Bookkeeping::new("radau5", true, options),
            tuning: Tuning::default(),
            coeff: Coefficients::new(),
            control: Control::FRESH,
            ws: None,
        }
    }

    /// Replaces the tuning (checked in [`Integrator::init`]).
    #[must_use]
    pub fn with_tuning(mut self, tuning: Tuning) -> Self {
        self.tuning = tuning;
        self
    }

    /// The tuning in use.
    #[must_use]
    pub fn tuning(&self) -> &Tuning {
        &self.tuning
    }

    /// Whether the iteration matrices are on the sparse path (after
    /// [`Integrator::init`]).
    #[must_use]
    pub fn is_sparse(&self) -> bool {
        self.ws.as_ref().is_some_and(|ws| ws.linear.is_sparse())
    }

    /// Symbolic analyses (column ordering and elimination structure) of
    /// the sparse pattern since init: 1 for a fixed pattern, one more per
    /// change of [`OdeSystem::jacobian_pattern_key`]; 0 on the dense path.
    #[must_use]
    pub fn pattern_analyses(&self) -> u64 {
        self.ws.as_ref().map_or(0, |ws| ws.linear.analyses())
    }

    /// The step the controller will try next \[s\], if it has one.
    #[must_use]
    pub fn next_step_size(&self) -> Option<f64> {
        self.book.options.fixed_step.or(self.control.h_next)
    }

    /// Forgets the history at the current point: `f(t, y)` on the right
    /// branch, a new Jacobian, zero starting values; the step-size guess is
    /// kept. Re-analyses the sparse pattern if its key changed.
    fn restart_now<S: OdeSystem + ?Sized>(&mut self, system: &S) -> Result<(), OdeError> {
        let Some(ws) = self.ws.as_mut() else {
            return Err(OdeError::NotInitialised);
        };
        let h_next = self.control.h_next;
        self.control = Control::FRESH;
        self.control.h_next = h_next;
        self.control.restart_pending = true;
        let t = self.book.t;
        ws.linear
            .refresh_pattern(system, t)
            .map_err(|e| e.into_ode_error(t))?;
        self.book.evaluate_derivative(system, &mut ws.f0)?;
        self.control.restart_pending = false;
        Ok(())
    }

    /// The starting step after init: `options.initial_step`, or Hairer,
    /// Norsett & Wanner's estimate for the order-3 error estimate.
    fn starting_step<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        t_end: f64,
    ) -> Result<f64, OdeError> {
        let Some(ws) = self.ws.as_mut() else {
            return Err(OdeError::NotInitialised);
        };
        let scratch = (&mut ws.weights[..], &mut ws.y_stage[..], &mut ws.err_f[..]);
        let h = self
            .book
            .starting_step(system, (3, &ws.f0), t_end, scratch)?;
        self.control.h_next = Some(h);
        Ok(h)
    }

    /// The internal relative tolerance `rtol' = 0.1 rtol^(2/3)` of RADAU5.
    fn internal_rtol(&self) -> f64 {
        0.1 * self.book.options.rtol.powf(2.0 / 3.0)
    }

    /// One attempt of a step `h` to `t_new`, stage 3 on `branch`. On success
    /// `ws.z` holds the stage increments and the result is the error
    /// estimate (0 in fixed mode) and the Newton iterations used.
    fn attempt<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        h: f64,
        t_new: f64,
        branch: Branch,
        fixed: bool,
    ) -> Result<(f64, u32), Failure> {
        let rtol_int = self.internal_rtol();
        let Some(ws) = self.ws.as_mut() else {
            return Err(Failure::Newton);
        };
        let Bookkeeping {
            options,
            t,
            y,
            stats,
            ..
        } = &mut self.book;
        let (t, y) = (*t, &y[..]);
        let control = &mut self.control;
        let cf = self.coeff;
        let n = ws.n;

        // Weights of the internal tolerances: the user's weights scaled by
        // rtol / rtol' (the same factor on atol).
        options.error_weights(y, &mut ws.weights);
        let scale = options.rtol / rtol_int;
        ws.weights.iter_mut().for_each(|w| *w *= scale);

        if control.jac_needed {
            ws.linear
                .evaluate_jacobian(
                    system,
                    stats,
                    JacobianPoint {
                        branch: Branch::Right,
                        t,
                        y,
                        f: &ws.f0,
                    },
                    &ws.weights,
                )
                .map_err(Failure::Rhs)?;
            control.jac_needed = false;
            control.jac_current = true;
            control.h_lu = None;
        }
        if control.h_lu != Some(h) {
            stats.lu_factorisations += 1;
            control.h_lu = None;
            ws.linear
                .factorise_real(cf.gamma / h, -1.0)
                .and_then(|()| ws.linear.factorise_complex(cf.alpha / h, cf.beta / h))
                .map_err(|_| Failure::Singular)?;
            control.h_lu = Some(h);
            control.singular_in_a_row = 0;
        }
        let fac1 = cf.gamma / h;
        let alphn = cf.alpha / h;
        let betan = cf.beta / h;

        // Starting values: zero on a first step, else the last step's
        // collocation polynomial extrapolated.
        if control.first || ws.h_prev == 0.0 {
            for k in 0..3 {
                ws.z[k].iter_mut().for_each(|v| *v = 0.0);
                ws.w[k].iter_mut().for_each(|v| *v = 0.0);
            }
        } else {
            let c3q = h / ws.h_prev;
            let c1q = cf.c1 * c3q;
            let c2q = cf.c2 * c3q;
            let [k1, k2, k3] = &ws.cont;
            let [z1, z2, z3] = &mut ws.z;
            let [w1, w2, w3] = &mut ws.w;
            for i in 0..n {
                let (a1, a2, a3) = (k1[i], k2[i], k3[i]);
                let e = |cq: f64| cq * (a1 + (cq - cf.c2m1) * (a2 + (cq - cf.c1m1) * a3));
                z1[i] = e(c1q);
                z2[i] = e(c2q);
                z3[i] = e(c3q);
                w1[i] = TI[0][0] * z1[i] + TI[0][1] * z2[i] + TI[0][2] * z3[i];
                w2[i] = TI[1][0] * z1[i] + TI[1][1] * z2[i] + TI[1][2] * z3[i];
                w3[i] = TI[2][0] * z1[i] + TI[2][1] * z2[i] + TI[2][2] * z3[i];
            }
        }

        // Simplified Newton.
        let nit = self.tuning.max_newton_iterations;
        let fnewt = (10.0 * f64::EPSILON / rtol_int).max(0.03f64.min(rtol_int.sqrt()));
        control.faccon = control.faccon.max(f64::EPSILON).powf(0.8);
        control.theta = self.tuning.jacobian_reuse_rate;
        let mut newt = 0u32;
        let mut dyn_old = 0.0;
        let mut thq_old = 0.0;
        let times = [t + cf.c1 * h, t + cf.c2 * h, t_new];
        loop {
            if newt >= nit {
                return Err(Failure::Newton);
            }
            for k in 0..3 {
                for ((s, y), z) in ws.y_stage.iter_mut().zip(y).zip(&ws.z[k]) {
                    *s = y + z;
                }
                let b = if k == 2 { branch } else { Branch::Right };
                stats.rhs_evaluations += 1;
                eval_rhs(system, b, times[k], &ws.y_stage, &mut ws.z[k]).map_err(Failure::Rhs)?;
            }
            newt += 1;
            stats.newton_iterations += 1;
            {
                let [z1, z2, z3] = &mut ws.z;
                let [w1, w2, w3] = &ws.w;
                for i in 0..n {
                    let (a1, a2, a3) = (z1[i], z2[i], z3[i]);
                    let r1 = TI[0][0] * a1 + TI[0][1] * a2 + TI[0][2] * a3;
                    let r2 = TI[1][0] * a1 + TI[1][1] * a2 + TI[1][2] * a3;
                    let r3 = TI[2][0] * a1 + TI[2][1] * a2 + TI[2][2] * a3;
                    z1[i] = r1 - fac1 * w1[i];
                    z2[i] = r2 - alphn * w2[i] + betan * w3[i];
                    z3[i] = r3 - alphn * w3[i] - betan * w2[i];
                }
            }
            {
                let [z1, z2, z3] = &mut ws.z;
                ws.linear.solve_real(z1);
                ws.linear.solve_complex(z2, z3);
            }
            stats.linear_solves += 1;
            let mut sum = 0.0;
            for k in 0..3 {
                for (z, w) in ws.z[k].iter().zip(&ws.weights) {
                    sum += (z * w) * (z * w);
                }
            }
            let dyno = (sum / (3 * n) as f64).sqrt();
            if !dyno.is_finite() {
                return Err(Failure::Newton);
            }
            if newt > 1 && newt < nit {
                let thq = dyno / dyn_old;
                control.theta = if newt == 2 {
                    thq
                } else {
                    (thq * thq_old).sqrt()
                };
                thq_old = thq;
                if control.theta < 0.99 {
                    control.faccon = control.theta / (1.0 - control.theta);
                    let remaining = i32::try_from(nit - 1 - newt).unwrap_or(0);
                    let dyth = control.faccon * dyno * control.theta.powi(remaining) / fnewt;
                    if dyth >= 1.0 && !fixed {
                        let qnewt = dyth.clamp(1e-4, 20.0);
                        let factor = 0.8 * qnewt.powf(-1.0 / (4.0 + f64::from(remaining)));
                        return Err(Failure::NewtonSlow(factor));
                    }
                } else {
                    return Err(Failure::Newton);
                }
            }
            dyn_old = dyno.max(f64::EPSILON);
            {
                let [z1, z2, z3] = &mut ws.z;
                let [w1, w2, w3] = &mut ws.w;
                for i in 0..n {
                    w1[i] += z1[i];
                    w2[i] += z2[i];
                    w3[i] += z3[i];
                    z1[i] = T[0][0] * w1[i] + T[0][1] * w2[i] + T[0][2] * w3[i];
                    z2[i] = T[1][0] * w1[i] + T[1][1] * w2[i] + T[1][2] * w3[i];
                    z3[i] = T[2][0] * w1[i] + T[2][1] * w2[i];
                }
            }
            if control.faccon * dyno <= fnewt {
                break;
            }
        }
        if fixed {
            return Ok((0.0, newt));
        }

        // Error estimate.
        let [z1, z2, z3] = &ws.z;
        let (h1, h2, h3) = (cf.dd[0] / h, cf.dd[1] / h, cf.dd[2] / h);
        for i in 0..n {
            ws.err_f[i] = h1 * z1[i] + h2 * z2[i] + h3 * z3[i];
            ws.err[i] = ws.err_f[i] + ws.f0[i];
        }
        ws.linear.solve_real(&mut ws.err);
        stats.linear_solves += 1;
        let norm = |v: &[f64], w: &[f64]| {
            let s: f64 = v.iter().zip(w).map(|(a, b)| (a * b) * (a * b)).sum();
            (s / n as f64).sqrt().max(1e-10)
        };
        let mut err = norm(&ws.err, &ws.weights);
        if err >= 1.0 && (control.first || control.reject) {
            for ((s, y), e) in ws.y_stage.iter_mut().zip(y).zip(&ws.err) {
                *s = y + e;
            }
            stats.rhs_evaluations += 1;
            eval_rhs(system, Branch::Right, t, &ws.y_stage, &mut ws.err).map_err(Failure::Rhs)?;
            for (e, f) in ws.err.iter_mut().zip(&ws.err_f) {
                *e += f;
            }
            ws.linear.solve_real(&mut ws.err);
            stats.linear_solves += 1;
            err = norm(&ws.err, &ws.weights);
        }
        if err.is_finite() {
            Ok((err, newt))
        } else {
            Err(Failure::Newton)
        }
    }

    /// The controller's `quot = h / h_new` for error `err` after `newt`
    /// Newton iterations, and whether the step is accepted.
    fn controller(&self, err: f64, newt: u32, fixed: bool) -> (f64, bool) {
        if fixed {
            return (1.0, true);
        }
        let nit = f64::from(self.tuning.max_newton_iterations);
        let cfac = SAFETY * (1.0 + 2.0 * nit);
        let fac = SAFETY.min(cfac / (f64::from(newt) + 2.0 * nit));
        let quot = (err.powf(0.25) / fac).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
        (quot, err < 1.0)
    }

    /// Accepts the attempt: moves the state, builds the dense output,
    /// evaluates `f` at the new point (unless a restart follows), and
    /// decides what to reuse for the next step.
    fn accept<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        h: f64,
        t_new: f64,
        err: f64,
        mut quot: f64,
        restart_follows: bool,
    ) -> Result<(), OdeError> {
        let Some(ws) = self.ws.as_mut() else {
            return Err(OdeError::NotInitialised);
        };
        let control = &mut self.control;
        let cf = self.coeff;
        let book = &mut self.book;
        book.stats.steps += 1;
        control.accepted_since_restart += 1;
        control.first = false;
        control.singular_in_a_row = 0;
        if self.tuning.predictive && book.options.fixed_step.is_none() {
            if control.accepted_since_restart > 1 {
                let facgus =
                    (control.h_acc / h) * (err * err / control.err_acc).powf(0.25) / SAFETY;
                quot = quot.max(facgus.clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN));
            }
            control.h_acc = h;
            control.err_acc = err.max(1e-2);
        }
        ws.t_prev = book.t;
        ws.h_prev = h;
        book.t = t_new;
        let [z1, z2, z3] = &ws.z;
        let [k1, k2, k3] = &mut ws.cont;
        for i in 0..ws.n {
            book.y[i] += z3[i];
            k1[i] = (z2[i] - z3[i]) / cf.c2m1;
            let ak = (z1[i] - z2[i]) / cf.c1mc2;
            let acont3 = (ak - z1[i] / cf.c1) / cf.c2;
            k2[i] = (ak - k1[i]) / cf.c1m1;
            k3[i] = k2[i] - acont3;
        }
        if !restart_follows && let Err(e) = book.evaluate_derivative(system, &mut ws.f0) {
            // The step is taken; the derivative is retried before the next one.
            control.restart_pending = true;
            return Err(e);
        }
        control.jac_current = false;
        if let Some(h_fixed) = book.options.fixed_step {
            control.h_next = Some(h_fixed);
            control.jac_needed = control.theta > self.tuning.jacobian_reuse_rate;
            control.reject = false;
            return Ok(());
        }
        let mut h_new = (h / quot).min(book.options.max_step);
        if control.reject {
            h_new = h_new.min(h);
        }
        control.reject = false;
        let qt = h_new / h;
        let (low, high) = self.tuning.keep_step_ratio;
        let fast = control.theta <= self.tuning.jacobian_reuse_rate;
        if fast && qt >= low && qt <= high {
            // Keep h, the Jacobian and both factorisations.
            control.h_next = Some(h);
            return Ok(());
        }
        control.h_next = Some(h_new);
        control.jac_needed = !fast;
        Ok(())
    }
}

impl<S: OdeSystem + ?Sized> Integrator<S> for Radau5 {
    /// Sets up the integrator at `(t0, y0)`: checks, allocates (reusing the
    /// workspace of a previous run of the same size and pattern key), and
    /// evaluates `f(t0, y0)`.
    ///
    /// # Errors
    /// As [`Integrator::init`], plus [`OdeError::DenseTooLarge`] and
    /// [`OdeError::InvalidPattern`].
    fn init(&mut self, system: &S, t0: f64, y0: &[f64]) -> Result<(), OdeError> {
        self.book.begin_init(system, t0, y0)?;
        self.tuning.validate()?;
        let n = y0.len();
        let linear = IterationMatrices::build(system, self.tuning.linear_solver, true, t0)
            .map_err(|e| e.into_ode_error("radau5", n, t0))?;
        let mut ws = Workspace::new(n, linear);
        ws.t_prev = t0;
        ws.h_prev = 0.0;
        self.ws = Some(ws);
        self.book.reset(t0, y0);
        self.control = Control::FRESH;
        self.restart_now(system)?;
        self.book.finish_init()
    }
    /// Takes one step; see [`Integrator::step`].
    ///
    /// # Errors
    /// As [`Integrator::step`].
    fn step(&mut self, system: &S, t_limit: f64) -> Result<Step, OdeError> {
        if let Some(step) = self.book.check_limit(system, t_limit)? {
            return Ok(step);
        }
        let t = self.book.t;
        if self.control.restart_pending {
            self.restart_now(system)?;
        }
        let (t_seg, is_stop) = self.book.segment_end(t_limit);
        if is_sliver(t, t_seg) {
            // The state and the dense output stay; the interval they cover
            // ends at t_seg.
            self.book.t = t_seg;
            let landing = if is_stop {
                self.book.stats.restarts += 1;
                self.restart_now(system)?;
                Landing::StopTime
            } else {
                Landing::Limit
            };
            return Ok(Step::new(t, t_seg, landing));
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
            } = plan_step(t, h_want.min(self.book.options.max_step), t_seg, is_stop)?;
            let h_round_off = ROUND_OFF_ULPS * f64::EPSILON * t.abs();
            let outcome = self.attempt(system, h, t_new, branch, fixed.is_some());
            let shrink = match outcome {
                Ok((err, newt)) => {
                    let (quot, accept) = self.controller(err, newt, fixed.is_some());
                    if accept {
                        let landing = Landing::after(lands, is_stop);
                        let restart = landing == Landing::StopTime;
                        self.accept(system, h, t_new, err, quot, restart)?;
                        if restart {
                            self.book.stats.restarts += 1;
                            self.restart_now(system)?;
                        }
                        return Ok(Step::new(t, t_new, landing));
                    }
                    // Error test failed.
                    self.book.stats.rejected_steps += 1;
                    let factor = if self.control.first {
                        FIRST_SHRINK
                    } else {
                        1.0 / quot
                    };
                    self.control.reject = true;
                    self.control.jac_needed = !self.control.jac_current;
                    (factor, None)
                }
                Err(failure) => {
                    self.book.stats.rejected_steps += 1;
                    self.control.reject = true;
                    self.control.jac_needed = !self.control.jac_current;
                    let factor = match &failure {
                        Failure::NewtonSlow(f) => {
                            self.book.stats.newton_failures += 1;
                            *f
                        }
                        Failure::Newton => {
                            self.book.stats.newton_failures += 1;
                            FAIL_SHRINK
                        }
                        Failure::Singular => {
                            self.control.singular_in_a_row += 1;
                            if self.control.singular_in_a_row >= MAX_SINGULAR {
                                return Err(OdeError::SingularMatrix { t });
                            }
                            FAIL_SHRINK
                        }
                        Failure::Rhs(_) => FAIL_SHRINK,
                    };
                    (factor, Some(failure))
                }
            };
            let (factor, failure) = shrink;
            let as_error = |failure: Option<Failure>, h: f64, h_new: f64, h_min: f64| match failure
            {
                Some(Failure::Rhs(source)) => OdeError::RhsFailed { t, source },
                Some(Failure::Newton | Failure::NewtonSlow(_)) => OdeError::NewtonFailed { t, h },
                Some(Failure::Singular) => OdeError::SingularMatrix { t },
                None => OdeError::StepSizeTooSmall { t, h: h_new, h_min },
            };
            if fixed.is_some() {
                return Err(as_error(failure, h, h, 0.0));
            }
            let h_new = h * factor;
            let min_step = self.book.options.min_step;
            let h_min = min_step.max(h_round_off);
            if h_new < min_step || h_new <= h_round_off {
                return Err(as_error(failure, h, h_new, h_min));
            }
            self.control.h_next = Some(h_new);
        }
    }
    /// Declares a discontinuity at the current time; see [`Integrator::restart`].
    ///
    /// # Errors
    /// [`OdeError::NotInitialised`], [`OdeError::DimensionChanged`], a failing
    /// right-hand side, a pattern that does not fit.
    fn restart(&mut self, system: &S) -> Result<(), OdeError> {
        self.book.check_ready(system)?;
        self.book.stats.restarts += 1;
        self.restart_now(system)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `T * TI = I` to round-off (1e-15 on entries of size ~5): the
    /// published 20-digit coefficients are mutually consistent.
    #[test]
    fn transformation_inverts() {
        for i in 0..3 {
            for j in 0..3 {
                let p: f64 = (0..3).map(|k| T[i][k] * TI[k][j]).sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((p - want).abs() < 1e-14, "({i},{j}): {p}");
            }
        }
    }

    /// `TI A^-1 T` is the block diagonal of `gamma` and `[[alpha, -beta],
    /// [beta, alpha]]`, with `A` the Radau IIA matrix (closed form, Hairer &
    /// Wanner IV.5, Table 5.6).
    #[test]
    fn transformation_diagonalises_inverse_of_a() {
        let s6 = 6f64.sqrt();
        let a = [
            [
                (88.0 - 7.0 * s6) / 360.0,
                (296.0 - 169.0 * s6) / 1800.0,
                (-2.0 + 3.0 * s6) / 225.0,
            ],
            [
                (296.0 + 169.0 * s6) / 1800.0,
                (88.0 + 7.0 * s6) / 360.0,
                (-2.0 - 3.0 * s6) / 225.0,
            ],
            [(16.0 - s6) / 36.0, (16.0 + s6) / 36.0, 1.0 / 9.0],
        ];
        // TI A^-1 T = Lambda  <=>  A T Lambda = T  (check the latter).
        let c = Coefficients::new();
        let lambda = [
            [c.gamma, 0.0, 0.0],
            [0.0, c.alpha, -c.beta],
            [0.0, c.beta, c.alpha],
        ];
        for i in 0..3 {
            for j in 0..3 {
                let mut v = 0.0;
                for k in 0..3 {
                    for l in 0..3 {
                        v += a[i][k] * T[k][l] * lambda[l][j];
                    }
                }
                assert!((v - T[i][j]).abs() < 1e-13, "({i},{j}): {v} vs {}", T[i][j]);
            }
        }
    }
}
