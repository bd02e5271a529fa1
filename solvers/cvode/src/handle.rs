//! Ownership of the SUNDIALS objects behind one [`Cvode`](crate::Cvode): the
//! context, the CVODE memory, the vectors, and the linear solver's objects
//! ([`LinearParts`]). Every call into SUNDIALS is here, each checked and mapped to an
//! [`OdeError`].

use std::ffi::{CStr, c_int, c_long, c_void};
use std::ptr;

use railwear_ode::{AbsTol, OdeError, Options};
use sundials_sys::{
    CV_BDF, CV_MEM_FAIL, CVode, CVodeCreate, CVodeFree, CVodeGetDky, CVodeGetLastStep,
    CVodeGetNumErrTestFails, CVodeGetNumJacEvals, CVodeGetNumLinRhsEvals, CVodeGetNumLinSolvSetups,
    CVodeGetNumNonlinSolvConvFails, CVodeGetNumNonlinSolvIters, CVodeGetNumRhsEvals,
    CVodeGetNumStepSolveFails, CVodeGetNumSteps, CVodeGetReturnFlagName, CVodeInit, CVodeReInit,
    CVodeSStolerances, CVodeSVtolerances, CVodeSetErrHandlerFn, CVodeSetInitStep, CVodeSetJacFn,
    CVodeSetMaxOrd, CVodeSetMaxStep, CVodeSetMinStep, CVodeSetStabLimDet, CVodeSetStopTime,
    CVodeSetUserData, N_VDestroy, N_VGetArrayPointer, N_VNew_Serial, N_Vector, SUNContext,
    SUNContext_Create, SUNContext_Free, free,
};

use crate::CvodeSettings;
use crate::callbacks::{
    CallContext, ContextSlot, Dense, MessageLog, error_handler, jacobian_callback, rhs_trampoline,
};
use crate::linear_solver::LinearPlan;
use crate::parts::{LinearCounters, LinearParts};

/// The name CVODE gives a return code (`CVodeGetReturnFlagName`).
pub(crate) fn flag_name(flag: c_int) -> String {
    // SAFETY: CVodeGetReturnFlagName accepts any value and returns a string
    // it allocated with malloc (or null), which we copy and free.
    unsafe {
        let p = CVodeGetReturnFlagName(c_long::from(flag));
        if p.is_null() {
            return format!("unknown flag {flag}");
        }
        let name = CStr::from_ptr(p).to_string_lossy().into_owned();
        free(p.cast());
        name
    }
}

/// [`OdeError::Sundials`] for `routine` returning `flag` at time `t`.
pub(crate) fn sundials_error(routine: &'static str, flag: c_int, t: f64) -> OdeError {
    OdeError::Sundials {
        routine,
        flag_name: flag_name(flag),
        flag,
        t,
    }
}

/// `Err` with [`sundials_error`] if a SUNDIALS routine returned a negative
/// `flag`.
pub(crate) fn check(routine: &'static str, flag: c_int, t: f64) -> Result<(), OdeError> {
    if flag < 0 {
        Err(sundials_error(routine, flag, t))
    } else {
        Ok(())
    }
}

/// `p`, or an out-of-memory [`sundials_error`] if a SUNDIALS constructor
/// returned null.
pub(crate) fn not_null<T>(routine: &'static str, p: *mut T, t: f64) -> Result<*mut T, OdeError> {
    if p.is_null() {
        Err(sundials_error(routine, CV_MEM_FAIL, t))
    } else {
        Ok(p)
    }
}

/// CVODE's work counters since the last `CVodeInit`/`CVodeReInit` (the
/// linear solver's since the first `CVode` call after it).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Counters {
    pub steps: u64,
    pub rhs_evaluations: u64,
    pub error_test_failures: u64,
    pub convergence_failures: u64,
    /// Steps the nonlinear solver failed and CVODE retried with a smaller
    /// step (`CVodeGetNumStepSolveFails`); unlike `convergence_failures`
    /// it leaves out failures that a fresh Jacobian fixed within the step.
    pub step_solve_failures: u64,
    pub newton_iterations: u64,
    pub setups: u64,
    pub jacobian_evaluations: u64,
    pub jacobian_rhs_evaluations: u64,
    /// The iterative solver's counters and the wrapper's own Jacobians.
    pub linear: LinearCounters,
}

impl Counters {
    /// Adds `other` to every counter.
    pub(crate) fn add(&mut self, other: &Self) {
        self.steps += other.steps;
        self.rhs_evaluations += other.rhs_evaluations;
        self.error_test_failures += other.error_test_failures;
        self.convergence_failures += other.convergence_failures;
        self.step_solve_failures += other.step_solve_failures;
        self.newton_iterations += other.newton_iterations;
        self.setups += other.setups;
        self.jacobian_evaluations += other.jacobian_evaluations;
        self.jacobian_rhs_evaluations += other.jacobian_rhs_evaluations;
        self.linear.add(&other.linear);
    }
}

/// The SUNDIALS objects of one integration of dimension `n`. Null pointers
/// mark objects not (yet) created; `Drop` frees the others.
pub(crate) struct Handle {
    context: SUNContext,
    memory: *mut c_void,
    /// The state vector: initial value for (Re)Init, output of `CVode`.
    y: N_Vector,
    /// Output of `CVodeGetDky`.
    dense: N_Vector,
    /// The linear solver's matrix, solver and workspace.
    linear: Option<LinearParts>,
    /// The error handler's data, from `Box::into_raw`; freed after CVODE.
    log: *mut MessageLog,
    /// CVODE's user data, from `Box::into_raw`; freed after CVODE.
    slot: *mut ContextSlot,
    n: usize,
    analytic_jacobian: bool,
}

impl Drop for Handle {
    fn drop(&mut self) {
        // SAFETY: every pointer is null or was created by the matching
        // SUNDIALS constructor in Handle::new and is freed exactly once here,
        // CVODE memory first (it refers to the solver, matrix and log) and
        // the context last (everything was created in it).
        unsafe {
            if !self.memory.is_null() {
                CVodeFree(&raw mut self.memory);
            }
            drop(self.linear.take());
            if !self.y.is_null() {
                N_VDestroy(self.y);
            }
            if !self.dense.is_null() {
                N_VDestroy(self.dense);
            }
            if !self.context.is_null() {
                SUNContext_Free(&raw mut self.context);
            }
            if !self.log.is_null() {
                drop(Box::from_raw(self.log));
            }
            if !self.slot.is_null() {
                drop(Box::from_raw(self.slot));
            }
        }
    }
}

/// A new serial vector of length `n` in `context`, filled from `values`
/// when given.
///
/// # Safety
/// `context` must be a valid context; `values`, when given, has length `n`.
unsafe fn new_vector(
    context: SUNContext,
    n: usize,
    values: Option<&[f64]>,
    t: f64,
) -> Result<N_Vector, OdeError> {
    let len = i64::try_from(n).map_err(|_| sundials_error("N_VNew_Serial", CV_MEM_FAIL, t))?;
    // SAFETY: context is valid (caller).
    let v = not_null("N_VNew_Serial", unsafe { N_VNew_Serial(len, context) }, t)?;
    if let Some(values) = values {
        // SAFETY: a new serial vector holds n contiguous f64.
        unsafe { copy_into_vector(v, values) };
    }
    Ok(v)
}

/// # Safety
/// `v` must be a valid serial vector of length `values.len()`.
unsafe fn copy_into_vector(v: N_Vector, values: &[f64]) {
    // SAFETY: guaranteed by the caller; the vector's data does not overlap `values`.
    unsafe {
        let data = N_VGetArrayPointer(v);
        ptr::copy_nonoverlapping(values.as_ptr(), data, values.len());
    }
}

/// # Safety
/// `v` must be a valid serial vector of length `out.len()`.
unsafe fn copy_from_vector(v: N_Vector, out: &mut [f64]) {
    // SAFETY: guaranteed by the caller; the vector's data does not overlap `out`.
    unsafe {
        let data = N_VGetArrayPointer(v);
        ptr::copy_nonoverlapping(data.cast_const(), out.as_mut_ptr(), out.len());
    }
}

impl Handle {
    /// Creates CVODE (BDF, Newton, dense direct solver) for dimension
    /// `n = y0.len()` from `y(t0) = y0` and applies the options and settings.
    /// The options must have been validated for `n`.
    ///
    /// # Errors
    /// [`OdeError::Sundials`] naming the routine that failed.
    pub(crate) fn new(
        t0: f64,
        y0: &[f64],
        options: &Options,
        settings: &CvodeSettings,
        plan: &LinearPlan,
    ) -> Result<Self, OdeError> {
        let n = y0.len();
        let mut h = Self {
            context: ptr::null_mut(),
            memory: ptr::null_mut(),
            y: ptr::null_mut(),
            dense: ptr::null_mut(),
            linear: None,
            log: Box::into_raw(Box::default()),
            slot: Box::into_raw(Box::new(ContextSlot {
                current: ptr::null_mut(),
            })),
            n,
            analytic_jacobian: false,
        };
        // SAFETY: each object is created in the context created first and
        // stored in `h` at once, so that Drop frees it if a later step fails;
        // every routine is called with the pointers it was created for.
        unsafe {
            check(
                "SUNContext_Create",
                SUNContext_Create(sundials_sys::comm_no_mpi(), &raw mut h.context),
                t0,
            )?;
            not_null("SUNContext_Create", h.context, t0)?;
            h.memory = not_null("CVodeCreate", CVodeCreate(CV_BDF, h.context), t0)?;
            check(
                "CVodeSetErrHandlerFn",
                CVodeSetErrHandlerFn(h.memory, Some(error_handler), h.log.cast()),
                t0,
            )?;
            check(
                "CVodeSetUserData",
                CVodeSetUserData(h.memory, h.slot.cast()),
                t0,
            )?;
            h.y = new_vector(h.context, n, Some(y0), t0)?;
            h.dense = new_vector(h.context, n, None, t0)?;
            check(
                "CVodeInit",
                CVodeInit(h.memory, Some(rhs_trampoline), t0, h.y),
                t0,
            )?;
            match &options.atol {
                AbsTol::Scalar(a) => check(
                    "CVodeSStolerances",
                    CVodeSStolerances(h.memory, options.rtol, *a),
                    t0,
                )?,
                AbsTol::PerComponent(v) => {
                    // CVODE keeps its own copy of the tolerance vector.
                    let atol = new_vector(h.context, n, Some(v), t0)?;
                    let flag = CVodeSVtolerances(h.memory, options.rtol, atol);
                    N_VDestroy(atol);
                    check("CVodeSVtolerances", flag, t0)?;
                }
            }
            let parts = h
                .linear
                .insert(LinearParts::build(plan, n, h.y, h.context, t0)?);
            parts.attach(h.memory, t0)?;
            let order = c_int::try_from(settings.max_order).unwrap_or(c_int::MAX);
            check("CVodeSetMaxOrd", CVodeSetMaxOrd(h.memory, order), t0)?;
            check(
                "CVodeSetStabLimDet",
                CVodeSetStabLimDet(h.memory, c_int::from(settings.stability_limit_detection)),
                t0,
            )?;
            if let Some(h0) = options.initial_step {
                check("CVodeSetInitStep", CVodeSetInitStep(h.memory, h0), t0)?;
            }
            if options.max_step.is_finite() {
                check(
                    "CVodeSetMaxStep",
                    CVodeSetMaxStep(h.memory, options.max_step),
                    t0,
                )?;
            }
            if options.min_step > 0.0 {
                check(
                    "CVodeSetMinStep",
                    CVodeSetMinStep(h.memory, options.min_step),
                    t0,
                )?;
            }
        }
        Ok(h)
    }

    /// The dimension this handle was created for.
    pub(crate) fn dim(&self) -> usize {
        self.n
    }

    /// Restarts CVODE from `y(t0) = y0` (`CVodeReInit`): history and counters
    /// are reset, every setting is kept.
    ///
    /// # Errors
    /// [`OdeError::DimensionChanged`] if `y0` does not have the handle's
    /// dimension, [`OdeError::Sundials`].
    pub(crate) fn reinit(&mut self, t0: f64, y0: &[f64]) -> Result<(), OdeError> {
        if y0.len() != self.n {
            return Err(OdeError::DimensionChanged {
                expected: self.n,
                got: y0.len(),
            });
        }
        if let Some(parts) = self.linear.as_mut() {
            parts.restart();
        }
        // SAFETY: `y` is our serial vector of length n; memory is valid.
        unsafe {
            copy_into_vector(self.y, y0);
            check("CVodeReInit", CVodeReInit(self.memory, t0, self.y), t0)
        }
    }

    /// Uses the system's analytic Jacobian (`true`) or CVODE's internal
    /// difference quotients (`false`).
    ///
    /// # Errors
    /// [`OdeError::Sundials`].
    /// The band, KLU and GMRES solvers register their callbacks once, for
    /// the system they were set up for; this applies to the dense one only.
    pub(crate) fn use_analytic_jacobian(&mut self, on: bool, t: f64) -> Result<(), OdeError> {
        if !self.linear.as_ref().is_some_and(LinearParts::is_dense) {
            return Ok(());
        }
        if on == self.analytic_jacobian {
            return Ok(());
        }
        let jac: sundials_sys::CVLsJacFn = if on {
            Some(jacobian_callback::<Dense>)
        } else {
            None
        };
        // SAFETY: memory is valid and has a linear solver attached.
        check(
            "CVodeSetJacFn",
            unsafe { CVodeSetJacFn(self.memory, jac) },
            t,
        )?;
        self.analytic_jacobian = on;
        Ok(())
    }

    /// Arms the stop time (CVODE 6.4.1 disarms it once reached).
    ///
    /// # Errors
    /// [`OdeError::Sundials`] (a stop time behind CVODE's current time).
    pub(crate) fn set_stop_time(&mut self, t_stop: f64, t: f64) -> Result<(), OdeError> {
        // SAFETY: memory is valid.
        check(
            "CVodeSetStopTime",
            unsafe { CVodeSetStopTime(self.memory, t_stop) },
            t,
        )
    }

    /// Calls `CVode(tout, itask)` with `context` as user data for the
    /// duration of the call, and returns CVODE's flag and `tret`. The state
    /// is left in the handle's vector (see [`state_into`](Self::state_into)).
    pub(crate) fn run(
        &mut self,
        context: &mut CallContext<'_>,
        tout: f64,
        itask: c_int,
    ) -> (c_int, f64) {
        let mut tret = f64::NAN;
        context.linear = self
            .linear
            .as_mut()
            .map_or(ptr::null_mut(), LinearParts::work_ptr);
        // SAFETY: the slot (CVODE's user data) points at `context`, which
        // outlives this call and is not touched from Rust until CVode
        // returns; it is reset to null before returning, so the callbacks
        // never see it past the borrow. `y` is our vector of length n.
        unsafe {
            (*self.slot).current = std::ptr::from_mut(context).cast::<c_void>();
            let flag = CVode(self.memory, tout, self.y, &raw mut tret, itask);
            (*self.slot).current = ptr::null_mut();
            (flag, tret)
        }
    }

    /// Copies the state vector (after [`run`](Self::run): `y(tret)`) into `out`.
    pub(crate) fn state_into(&self, out: &mut [f64]) {
        if out.len() == self.n {
            // SAFETY: `y` is our vector of length n = out.len().
            unsafe { copy_from_vector(self.y, out) };
        }
    }

    /// Writes CVODE's interpolant at `t` (`CVodeGetDky`, k = 0) into `out`
    /// (length n).
    ///
    /// # Errors
    /// [`OdeError::Sundials`] when `t` lies outside CVODE's last step.
    pub(crate) fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), OdeError> {
        railwear_ode::check_buffer(true, self.n, out.len())?;
        // SAFETY: memory is valid; `dense` is our vector of length n; CVODE
        // only reads its own history here and writes `dense`.
        unsafe {
            check("CVodeGetDky", CVodeGetDky(self.memory, t, 0, self.dense), t)?;
            copy_from_vector(self.dense, out);
        }
        Ok(())
    }

    /// The size of the last step CVODE took \[s\] (`CVodeGetLastStep`; 0
    /// before the first).
    pub(crate) fn last_step_size(&self) -> f64 {
        let mut h = 0.0;
        // SAFETY: memory is valid and `h` is a valid out-pointer.
        let flag = unsafe { CVodeGetLastStep(self.memory, &raw mut h) };
        if flag < 0 { 0.0 } else { h }
    }

    /// CVODE's counters.
    pub(crate) fn counters(&self) -> Counters {
        type Getter = unsafe extern "C" fn(*mut c_void, *mut c_long) -> c_int;
        let read = |getter: Getter| {
            let mut value: c_long = 0;
            // SAFETY: memory is valid and `value` is a valid out-pointer.
            let flag = unsafe { getter(self.memory, &raw mut value) };
            if flag < 0 {
                0
            } else {
                u64::try_from(value).unwrap_or(0)
            }
        };
        Counters {
            steps: read(CVodeGetNumSteps),
            rhs_evaluations: read(CVodeGetNumRhsEvals),
            error_test_failures: read(CVodeGetNumErrTestFails),
            convergence_failures: read(CVodeGetNumNonlinSolvConvFails),
            step_solve_failures: read(CVodeGetNumStepSolveFails),
            newton_iterations: read(CVodeGetNumNonlinSolvIters),
            setups: read(CVodeGetNumLinSolvSetups),
            jacobian_evaluations: read(CVodeGetNumJacEvals),
            jacobian_rhs_evaluations: read(CVodeGetNumLinRhsEvals),
            // SAFETY: memory is valid and the parts are attached to it.
            linear: self
                .linear
                .as_ref()
                .map(|p| unsafe { p.counters(self.memory) })
                .unwrap_or_default(),
        }
    }

    /// The linear solver's plan in force.
    pub(crate) fn linear_plan(&self) -> Option<&LinearPlan> {
        self.linear.as_ref().map(LinearParts::plan)
    }

    /// The pattern key the linear solver is set up for.
    pub(crate) fn linear_key(&self) -> Option<u64> {
        self.linear.as_ref().map(LinearParts::key)
    }

    /// Switches the linear solver to `plan` (after a restart, or at init
    /// with another system): in place when the SUNDIALS objects can stay,
    /// otherwise by building new ones, attaching them (which detaches the
    /// old ones from CVODE) and freeing the old ones.
    ///
    /// # Errors
    /// [`OdeError::Sundials`] naming the routine that failed.
    pub(crate) fn update_linear(&mut self, plan: &LinearPlan, t: f64) -> Result<(), OdeError> {
        if self.linear_plan() == Some(plan) {
            return Ok(());
        }
        if let Some(parts) = self.linear.as_mut() {
            // SAFETY: the parts are attached to our valid CVODE memory.
            if unsafe { parts.update_in_place(plan, t)? } {
                return Ok(());
            }
        }
        // SAFETY: context, y and memory are valid and belong together.
        let mut parts = unsafe { LinearParts::build(plan, self.n, self.y, self.context, t)? };
        // SAFETY: as above.
        unsafe { parts.attach(self.memory, t)? };
        // CVODE now refers to the new parts only; the old ones are freed here.
        self.linear = Some(parts);
        // CVodeSetLinearSolver reset the Jacobian to difference quotients.
        self.analytic_jacobian = false;
        Ok(())
    }

    /// A copy of the last message CVODE reported, if any. (A copy: CVODE may
    /// write the log again during any later call, even `CVodeGetDky`.)
    pub(crate) fn last_message(&self) -> Option<String> {
        // SAFETY: `log` is valid for the handle's lifetime; CVODE writes it
        // only inside calls into SUNDIALS, none of which is running now (the
        // handle is not Sync), and no reference to it outlives this function.
        let log = unsafe { &*self.log };
        (log.count > 0).then(|| log.text.clone())
    }
}
