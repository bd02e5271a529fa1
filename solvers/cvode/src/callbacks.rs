//! The C callbacks CVODE calls (right-hand side, Jacobian, error handler) and
//! the per-call context they reach the Rust system through.
//!
//! CVODE stores one user-data pointer, set once to the handle's
//! [`ContextSlot`]. For the duration of each call into CVODE that may
//! evaluate `f` (only `CVode` itself), the slot points at a [`CallContext`]
//! on the caller's stack, which borrows the system and records what went
//! wrong; before and after the call it is null, so the system is borrowed
//! only while CVODE runs.
//!
//! The callbacks registered with CVODE are not generic: the context carries
//! the system as an erased pointer together with functions monomorphised for
//! the system's type, made in the same place ([`CallContext::new`]). A
//! [`Cvode`](crate::Cvode) implements `Integrator<S>` for every `S`, so a
//! callback fixed to one `S` when CVODE was created could otherwise be handed
//! a system of another type.

use std::any::Any;
use std::ffi::{CStr, c_char, c_int, c_void};
use std::marker::PhantomData;
use std::panic::{AssertUnwindSafe, catch_unwind};

use railwear_ode::{Branch, OdeSystem, RhsError, eval_rhs};

use crate::linear_solver::LinearWork;
use crate::sparse_callbacks::SparseFns;
use sundials_sys::{
    N_VGetArrayPointer, N_VGetLength, N_Vector, SUNDenseMatrix_Data, SUNDenseMatrix_LData,
    SUNMatrix,
};

/// What a callback returns to CVODE: 0 success, > 0 recoverable (CVODE
/// retries with a smaller step), < 0 unrecoverable.
pub(crate) const SUCCESS: c_int = 0;
pub(crate) const RECOVERABLE: c_int = 1;
pub(crate) const UNRECOVERABLE: c_int = -1;

/// How one evaluation of the system ended.
#[derive(Debug)]
pub(crate) enum Outcome {
    /// Evaluated, every component finite.
    Done,
    /// The system returned an error, or a component came out non-finite.
    Failed(RhsError),
    /// The system panicked; the text names what panicked and its message.
    Panicked(String),
}

pub(crate) fn panic_text(what: &str, payload: &(dyn Any + Send)) -> String {
    let message = payload
        .downcast_ref::<&str>()
        .copied()
        .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("(non-string panic payload)");
    format!("panic in {what}: {message}")
}

/// Runs one call into the system under `catch_unwind`: its error is
/// [`Outcome::Failed`], a panic [`Outcome::Panicked`] naming `what` panicked.
/// Every call from a callback into the system goes through here, so that no
/// panic crosses into CVODE.
pub(crate) fn guarded(what: &str, call: impl FnOnce() -> Result<(), RhsError>) -> Outcome {
    match catch_unwind(AssertUnwindSafe(call)) {
        Ok(Ok(())) => Outcome::Done,
        Ok(Err(e)) => Outcome::Failed(e),
        Err(payload) => Outcome::Panicked(panic_text(what, payload.as_ref())),
    }
}

/// [`guarded`] for an evaluation of Jacobian entries into `values` (dense,
/// or sparse in pattern order) by `evaluate`, which fails too when an entry
/// comes out non-finite.
pub(crate) fn guarded_matrix(
    what: &str,
    values: &mut [f64],
    evaluate: impl FnOnce(&mut [f64]) -> Result<(), RhsError>,
) -> Outcome {
    guarded(what, || {
        evaluate(values)?;
        match values.iter().position(|v| !v.is_finite()) {
            Some(index) => Err(RhsError::NonFinite { index }),
            None => Ok(()),
        }
    })
}

/// Evaluates the right-hand side on `branch` through [`eval_rhs`] (so every
/// component is checked to be finite), turning a panic into
/// [`Outcome::Panicked`].
pub(crate) fn guarded_rhs<S: OdeSystem + ?Sized>(
    system: &S,
    branch: Branch,
    t: f64,
    y: &[f64],
    dydt: &mut [f64],
) -> Outcome {
    guarded("right-hand side", || eval_rhs(system, branch, t, y, dydt))
}

/// The system behind an erased pointer made by [`CallContext::new`].
///
/// # Safety
/// `system` must point at a live `&S`.
pub(crate) unsafe fn erased<'a, S: ?Sized>(system: *const c_void) -> &'a S {
    // SAFETY: guaranteed by the caller (CallContext::new made `system` from a `&&S`).
    unsafe { *system.cast::<&S>() }
}

/// What went wrong in the callbacks during one call into CVODE.
#[derive(Debug, Default)]
pub(crate) struct CallRecord {
    /// The last right-hand side failure.
    pub rhs_failure: Option<RhsError>,
    /// The failure of the last Jacobian evaluation (cleared by a successful one).
    pub jacobian_failure: Option<RhsError>,
    /// A panic in the system; CVODE was told the failure is unrecoverable.
    pub panic: Option<String>,
}

type RhsFn = unsafe fn(*const c_void, Branch, f64, &[f64], &mut [f64]) -> Outcome;
pub(crate) type JacFn = unsafe fn(*const c_void, f64, &[f64], &mut [f64]) -> Outcome;

/// # Safety
/// `system` must point at a live `&S`.
unsafe fn rhs_of<S: OdeSystem + ?Sized>(
    system: *const c_void,
    branch: Branch,
    t: f64,
    y: &[f64],
    dydt: &mut [f64],
) -> Outcome {
    // SAFETY: guaranteed by the caller.
    guarded_rhs(unsafe { erased::<S>(system) }, branch, t, y, dydt)
}

/// The analytic dense Jacobian into `jac`, every entry checked finite.
///
/// # Safety
/// `system` must point at a live `&S`.
unsafe fn jacobian_of<S: OdeSystem + ?Sized>(
    system: *const c_void,
    t: f64,
    y: &[f64],
    jac: &mut [f64],
) -> Outcome {
    // SAFETY: guaranteed by the caller.
    let system = unsafe { erased::<S>(system) };
    guarded_matrix("Jacobian", jac, |jac| system.jacobian(t, y, jac))
}

/// The Rust side of one call into CVODE: the borrowed system, the branch
/// rule at the segment's stop time, and the record of failures.
pub(crate) struct CallContext<'a> {
    /// Points at a `&S` that lives at least as long as `'a`.
    system: *const c_void,
    rhs: RhsFn,
    pub(crate) jacobian: JacFn,
    /// [`OdeSystem::sparse_jacobian`] and [`OdeSystem::jacobian_pattern_key`]
    /// of the same `S`, for the band, KLU and GMRES callbacks.
    pub(crate) sparse: SparseFns,
    /// The band/KLU/GMRES workspace of the running handle (null for dense),
    /// set by [`Handle::run`](crate::handle::Handle::run).
    pub(crate) linear: *mut LinearWork,
    pub(crate) n: usize,
    /// Evaluate the left branch at `t >= left_from` (the armed stop time when
    /// it is a discontinuity; infinity otherwise).
    left_from: f64,
    /// What went wrong.
    pub record: CallRecord,
    _borrow: PhantomData<&'a ()>,
}

impl<'a> CallContext<'a> {
    /// A context for `system` (dimension `n`): `system` is a reference to the
    /// caller's `&S`, so that an unsized `S` still erases to a thin pointer.
    pub(crate) fn new<S: OdeSystem + ?Sized>(system: &'a &'a S, n: usize, left_from: f64) -> Self {
        Self {
            system: std::ptr::from_ref::<&S>(system).cast(),
            rhs: rhs_of::<S>,
            jacobian: jacobian_of::<S>,
            sparse: SparseFns::of::<S>(),
            linear: std::ptr::null_mut(),
            n,
            left_from,
            record: CallRecord::default(),
            _borrow: PhantomData,
        }
    }

    /// The erased system, for the functions in [`SparseFns`] and `jacobian`.
    pub(crate) fn system(&self) -> *const c_void {
        self.system
    }

    pub(crate) fn finish(&mut self, outcome: Outcome, jacobian: bool) -> c_int {
        match outcome {
            Outcome::Done => {
                if jacobian {
                    self.record.jacobian_failure = None;
                }
                SUCCESS
            }
            Outcome::Failed(e) => {
                if jacobian {
                    self.record.jacobian_failure = Some(e);
                } else {
                    self.record.rhs_failure = Some(e);
                }
                RECOVERABLE
            }
            Outcome::Panicked(text) => {
                self.record.panic = Some(text);
                UNRECOVERABLE
            }
        }
    }

    pub(crate) fn invalid(&mut self, what: &str) -> c_int {
        self.record.rhs_failure = Some(RhsError::Failed(format!(
            "CVODE passed an invalid {what} to the callback"
        )));
        UNRECOVERABLE
    }
}

/// The one user-data pointer CVODE is given, once, at creation: a slot that
/// holds the [`CallContext`] of the running `CVode` call (null outside
/// one). CVODE copies its user-data pointer into the linear solver's
/// callback data when the solver is initialised or attached (the Jacobian
/// and Jacobian-times-vector data at the first `CVode` call after an
/// init, the preconditioner's at `CVodeSetLinearSolver`), so handing it a
/// new pointer per call would leave those copies stale; the slot's address
/// never changes.
#[derive(Debug)]
pub(crate) struct ContextSlot {
    /// The running call's `CallContext`, or null.
    pub current: *mut c_void,
}

/// The [`CallContext`] of the running call, from the user data CVODE passes.
///
/// # Safety
/// `user_data` must be null or the handle's [`ContextSlot`], whose
/// `current` is null or the `CallContext` of the running `CVode` call, not
/// accessed elsewhere until `CVode` returns.
pub(crate) unsafe fn context<'a>(user_data: *mut c_void) -> Option<&'a mut CallContext<'a>> {
    if user_data.is_null() {
        return None;
    }
    // SAFETY: guaranteed by the caller.
    let current = unsafe { (*user_data.cast::<ContextSlot>()).current };
    if current.is_null() {
        return None;
    }
    // SAFETY: guaranteed by the caller.
    Some(unsafe { &mut *current.cast::<CallContext<'a>>() })
}

/// The data of serial vector `v` as a slice of length `n`, or `None` when
/// `v` is null, has no data or another length.
///
/// # Safety
/// `v` must be null or a valid serial `N_Vector`.
pub(crate) unsafe fn vector_data(v: N_Vector, n: usize) -> Option<*mut f64> {
    if v.is_null() {
        return None;
    }
    // SAFETY: `v` is a valid N_Vector (caller).
    let (len, data) = unsafe { (N_VGetLength(v), N_VGetArrayPointer(v)) };
    (usize::try_from(len).ok() == Some(n) && !data.is_null()).then_some(data)
}

/// CVODE's right-hand side: `ydot = f(t, y)`.
///
/// # Safety
/// Called by CVODE only, with `user_data` null or the handle's
/// [`ContextSlot`] filled by [`Handle::run`](crate::handle::Handle::run)
/// for this call, and serial
/// vectors of the problem's length.
pub(crate) unsafe extern "C" fn rhs_trampoline(
    t: f64,
    y: N_Vector,
    ydot: N_Vector,
    user_data: *mut c_void,
) -> c_int {
    // SAFETY: user_data is the handle's context slot (see Handle::run).
    let Some(ctx) = (unsafe { context(user_data) }) else {
        return UNRECOVERABLE;
    };
    let n = ctx.n;
    // SAFETY: CVODE passes valid serial vectors cloned from ours.
    let (Some(yp), Some(fp)) = (unsafe { vector_data(y, n) }, unsafe {
        vector_data(ydot, n)
    }) else {
        return ctx.invalid("vector");
    };
    if std::ptr::eq(yp, fp) {
        return ctx.invalid("aliased pair of vectors");
    }
    // SAFETY: both point at n valid f64 owned by CVODE for the duration of
    // the callback, and they do not overlap (distinct vectors of length n).
    let (y, dydt) = unsafe {
        (
            std::slice::from_raw_parts(yp.cast_const(), n),
            std::slice::from_raw_parts_mut(fp, n),
        )
    };
    let branch = if t >= ctx.left_from {
        Branch::Left
    } else {
        Branch::Right
    };
    // SAFETY: ctx.system and ctx.rhs were made together for the same S by
    // CallContext::new, and the borrow of the system outlives the call.
    let outcome = unsafe { (ctx.rhs)(ctx.system, branch, t, y, dydt) };
    ctx.finish(outcome, false)
}

/// The state CVODE passes, as a slice of length `n`.
///
/// # Safety
/// `y` must be null or a valid serial vector that lives for `'a` and is not
/// written meanwhile.
pub(crate) unsafe fn state<'a>(y: N_Vector, n: usize) -> Option<&'a [f64]> {
    // SAFETY: guaranteed by the caller.
    unsafe { vector_data(y, n) }.map(|p| {
        // SAFETY: `vector_data` checked the length and the pointer.
        unsafe { std::slice::from_raw_parts(p.cast_const(), n) }
    })
}

/// A kind of SUNDIALS matrix that CVODE's Jacobian callback
/// ([`jacobian_callback`]) fills at `(t, y)`: dense, band or sparse.
pub(crate) trait JacobianMatrix {
    /// Evaluates the Jacobian at `(t, y)` into `jac` and returns CVODE's
    /// code for the outcome.
    ///
    /// # Safety
    /// `ctx` is the running call's context, `y` the state CVODE passed
    /// (length `ctx.n`), and `jac` the non-null matrix of this kind that
    /// was given to CVODE for the problem, distinct from `y`.
    unsafe fn evaluate(ctx: &mut CallContext<'_>, t: f64, y: &[f64], jac: SUNMatrix) -> c_int;
}

/// CVODE's Jacobian callback for matrices of kind `M`: `jac = df/dy` at
/// `(t, y)`, after the checks every kind shares (context, state, matrix).
///
/// # Safety
/// As [`rhs_trampoline`]; `jac` is the `n x n` matrix of kind `M` given to
/// CVODE.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe extern "C" fn jacobian_callback<M: JacobianMatrix>(
    t: f64,
    y: N_Vector,
    _fy: N_Vector,
    jac: SUNMatrix,
    user_data: *mut c_void,
    _tmp1: N_Vector,
    _tmp2: N_Vector,
    _tmp3: N_Vector,
) -> c_int {
    // SAFETY: as in rhs_trampoline.
    let Some(ctx) = (unsafe { context(user_data) }) else {
        return UNRECOVERABLE;
    };
    // SAFETY: CVODE passes a valid serial vector cloned from ours, not
    // written during the callback.
    let Some(y) = (unsafe { state(y, ctx.n) }) else {
        return ctx.invalid("vector");
    };
    if jac.is_null() {
        return ctx.invalid("matrix");
    }
    // SAFETY: the context is the running call's, `jac` is non-null and the
    // matrix CVODE was given for kind M.
    unsafe { M::evaluate(ctx, t, y, jac) }
}

/// The dense Jacobian, written column-major into the `SUNDenseMatrix`
/// storage (the layout of [`OdeSystem::jacobian`]).
pub(crate) struct Dense;

impl JacobianMatrix for Dense {
    unsafe fn evaluate(ctx: &mut CallContext<'_>, t: f64, y: &[f64], jac: SUNMatrix) -> c_int {
        let n = ctx.n;
        // SAFETY: `jac` is the dense matrix created by Handle::new (non-null).
        let (len, data) = unsafe { (SUNDenseMatrix_LData(jac), SUNDenseMatrix_Data(jac)) };
        if data.is_null() || usize::try_from(len).ok() != n.checked_mul(n) {
            return ctx.invalid("matrix");
        }
        // SAFETY: `data` holds n * n contiguous f64 (column-major, leading
        // dimension n) owned by CVODE, distinct from the vector `y`.
        let jac = unsafe { std::slice::from_raw_parts_mut(data, n * n) };
        // SAFETY: as in rhs_trampoline.
        let outcome = unsafe { (ctx.jacobian)(ctx.system, t, y, jac) };
        ctx.finish(outcome, true)
    }
}

/// The last message CVODE reported (error or warning), kept instead of
/// printed to standard error.
#[derive(Debug, Default)]
pub(crate) struct MessageLog {
    /// `"<function>: <message>"` of the last report; empty when none.
    pub text: String,
    /// Its error code (`CV_WARNING` = 99 for warnings).
    pub code: c_int,
    /// How many reports there were.
    pub count: u64,
}

/// # Safety
/// `p` must be null or a NUL-terminated string.
unsafe fn push_c_str(out: &mut String, p: *const c_char) {
    if !p.is_null() {
        // SAFETY: guaranteed by the caller.
        out.push_str(&unsafe { CStr::from_ptr(p) }.to_string_lossy());
    }
}

/// CVODE's error handler: records the message in the [`MessageLog`] given as
/// `eh_data` rather than printing it.
///
/// # Safety
/// Called by CVODE only, with `eh_data` the log registered by
/// [`Handle::new`](crate::handle::Handle::new) and NUL-terminated strings.
pub(crate) unsafe extern "C" fn error_handler(
    error_code: c_int,
    _module: *const c_char,
    function: *const c_char,
    msg: *mut c_char,
    eh_data: *mut c_void,
) {
    if eh_data.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: eh_data is the MessageLog owned by the Handle, which frees
        // CVODE before the log; no Rust reference to it is alive during a
        // call into CVODE.
        let log = unsafe { &mut *eh_data.cast::<MessageLog>() };
        log.text.clear();
        // SAFETY: CVODE passes NUL-terminated strings (or null).
        unsafe { push_c_str(&mut log.text, function) };
        log.text.push_str(": ");
        // SAFETY: as above.
        unsafe { push_c_str(&mut log.text, msg) };
        log.code = error_code;
        log.count += 1;
    }));
}
