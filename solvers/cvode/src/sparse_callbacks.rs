//! The C callbacks of the band, KLU and GMRES linear solvers: Jacobian
//! values from the system into a `SUNBandMatrix` or a `SUNSparseMatrix`,
//! Jacobian-times-vector from the sparse Jacobian, and the Jacobi
//! preconditioner. Like the dense ones (`callbacks.rs`) they reach the
//! system through the [`CallContext`] CVODE hands them as user data, every
//! system call is under `catch_unwind`, and a non-finite value is a
//! recoverable failure.

use std::ffi::{c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

use railwear_ode::{OdeSystem, RhsError, SparsityPattern};
use sundials_sys::{
    CSC_MAT, N_Vector, SUNBandMatrix_Columns, SUNBandMatrix_Data, SUNBandMatrix_LDim,
    SUNBandMatrix_LowerBandwidth, SUNBandMatrix_StoredUpperBandwidth, SUNBandMatrix_UpperBandwidth,
    SUNMatrix, SUNSparseMatrix_Columns, SUNSparseMatrix_Data, SUNSparseMatrix_IndexPointers,
    SUNSparseMatrix_IndexValues, SUNSparseMatrix_NNZ, SUNSparseMatrix_SparseType,
};

use crate::callbacks::{
    CallContext, JacFn, JacobianMatrix, Outcome, RECOVERABLE, SUCCESS, UNRECOVERABLE, context,
    erased, guarded_matrix, panic_text, state, vector_data,
};
use crate::linear_solver::{LinearWork, ValueSource};

type KeyFn = unsafe fn(*const c_void, f64) -> Result<u64, String>;

/// [`OdeSystem::sparse_jacobian`] and [`OdeSystem::jacobian_pattern_key`]
/// monomorphised for one system type, erased like the right-hand side in
/// [`CallContext`].
#[derive(Clone, Copy)]
pub(crate) struct SparseFns {
    values: JacFn,
    key: KeyFn,
}

impl SparseFns {
    pub(crate) fn of<S: OdeSystem + ?Sized>() -> Self {
        Self {
            values: sparse_jacobian_of::<S>,
            key: pattern_key_of::<S>,
        }
    }
}

/// The sparse Jacobian's values (pattern order) into `values`, every entry
/// checked finite.
///
/// # Safety
/// `system` must point at a live `&S`.
unsafe fn sparse_jacobian_of<S: OdeSystem + ?Sized>(
    system: *const c_void,
    t: f64,
    y: &[f64],
    values: &mut [f64],
) -> Outcome {
    // SAFETY: guaranteed by the caller.
    let system = unsafe { erased::<S>(system) };
    guarded_matrix("sparse Jacobian", values, |values| {
        system.sparse_jacobian(t, y, values)
    })
}

/// # Safety
/// `system` must point at a live `&S`.
unsafe fn pattern_key_of<S: OdeSystem + ?Sized>(
    system: *const c_void,
    t: f64,
) -> Result<u64, String> {
    // SAFETY: guaranteed by the caller.
    let system = unsafe { erased::<S>(system) };
    catch_unwind(AssertUnwindSafe(|| system.jacobian_pattern_key(t)))
        .map_err(|payload| panic_text("Jacobian pattern key", payload.as_ref()))
}

/// The context and the linear workspace behind `user_data`.
///
/// # Safety
/// `user_data` must be null or the handle's context slot holding null or
/// the [`CallContext`] of the running `CVode` call, whose `linear` is null
/// or the handle's workspace.
unsafe fn context_and_work<'a>(
    user_data: *mut c_void,
) -> Option<(&'a mut CallContext<'a>, &'a mut LinearWork)> {
    // SAFETY: guaranteed by the caller; nothing else accesses the context
    // or the workspace until CVode returns.
    let ctx = unsafe { context(user_data) }?;
    let work = ctx.linear;
    if work.is_null() {
        return None;
    }
    // SAFETY: `linear` points at the handle's boxed workspace, distinct
    // from the context.
    Some((ctx, unsafe { &mut *work }))
}

/// Evaluates the Jacobian values at `(t, y)` into `work.values` (pattern
/// order), from the sparse Jacobian or by gathering the dense one. The
/// pattern must still be the one the solver was set up for; at a stop time
/// inside the step that lands on it (where the right-continuous key already
/// names the next pattern) the values are taken at the float just below.
/// Returns CVODE's code for the outcome.
fn evaluate_values(ctx: &mut CallContext<'_>, work: &mut LinearWork, t: f64, y: &[f64]) -> c_int {
    let outcome = match work.source {
        None => return ctx.invalid("linear solver set-up (no Jacobian source)"),
        Some(ValueSource::Sparse) => {
            let system = ctx.system();
            // SAFETY: system and the functions were made together for one S.
            let key_at = |t: f64| unsafe { (ctx.sparse.key)(system, t) };
            let t_eval = match key_at(t) {
                Ok(k) if k == work.key => Ok(t),
                Ok(k) => {
                    let below = t.next_down();
                    match key_at(below) {
                        Ok(kb) if kb == work.key => Ok(below),
                        Ok(_) => Err(Outcome::Failed(RhsError::Failed(format!(
                            "the Jacobian pattern key changed from {} to {k} at t = {t} inside a \
                             step; it may change only at a declared stop time",
                            work.key
                        )))),
                        Err(text) => Err(Outcome::Panicked(text)),
                    }
                }
                Err(text) => Err(Outcome::Panicked(text)),
            };
            match t_eval {
                // SAFETY: as above; `values` has the pattern's length.
                Ok(te) => unsafe { (ctx.sparse.values)(system, te, y, &mut work.values) },
                Err(outcome) => outcome,
            }
        }
        Some(ValueSource::Dense) => {
            // SAFETY: as above; `dense` has n * n entries.
            let outcome = unsafe { (ctx.jacobian)(ctx.system(), t, y, &mut work.dense) };
            if matches!(outcome, Outcome::Done)
                && let Some(p) = &work.pattern
            {
                let n = work.n;
                for j in 0..n {
                    for k in p.col_starts()[j]..p.col_starts()[j + 1] {
                        work.values[k] = work.dense[p.row_indices()[k] + j * n];
                    }
                }
            }
            outcome
        }
    };
    let done = matches!(outcome, Outcome::Done);
    let code = ctx.finish(outcome, true);
    work.have_values = done;
    code
}

/// [`evaluate_values`], then the pattern the values are in and the values;
/// `Err` is CVODE's code when either is missing.
fn fresh_values<'w>(
    ctx: &mut CallContext<'_>,
    work: &'w mut LinearWork,
    t: f64,
    y: &[f64],
) -> Result<(&'w SparsityPattern, &'w [f64]), c_int> {
    let code = evaluate_values(ctx, work, t, y);
    if code != SUCCESS {
        return Err(code);
    }
    let work: &'w LinearWork = work;
    match &work.pattern {
        Some(p) => Ok((p, &work.values)),
        None => Err(ctx.invalid("linear solver set-up (no pattern)")),
    }
}

/// [`evaluate_values`] at the state CVODE passes, for the GMRES callbacks,
/// which count these evaluations themselves (CVODE does not).
///
/// # Safety
/// `y` must be null or a valid serial vector, not written during the call.
unsafe fn evaluate_own(
    ctx: &mut CallContext<'_>,
    work: &mut LinearWork,
    t: f64,
    y: N_Vector,
) -> c_int {
    // SAFETY: guaranteed by the caller.
    let Some(y) = (unsafe { state(y, work.n) }) else {
        return ctx.invalid("vector");
    };
    work.own_evaluations += 1;
    evaluate_values(ctx, work, t, y)
}

/// The linear workspace of the running call, for the band and sparse
/// Jacobians (null outside them: CVODE is then told the failure is
/// unrecoverable).
///
/// # Safety
/// `ctx.linear` must be null or the handle's workspace, distinct from the
/// context and not accessed elsewhere until `CVode` returns.
unsafe fn linear_work<'w>(ctx: &CallContext<'_>) -> Option<&'w mut LinearWork> {
    // SAFETY: guaranteed by the caller.
    unsafe { ctx.linear.as_mut() }
}

/// The band Jacobian: the values at `(t, y)` written into the
/// `SUNBandMatrix` (entries of the pattern outside the band are dropped).
pub(crate) struct Band;

impl JacobianMatrix for Band {
    unsafe fn evaluate(ctx: &mut CallContext<'_>, t: f64, y: &[f64], jac: SUNMatrix) -> c_int {
        // SAFETY: set by Handle::run for the band solver.
        let Some(work) = (unsafe { linear_work(ctx) }) else {
            return UNRECOVERABLE;
        };
        let n = work.n;
        // SAFETY: `jac` is the band matrix built for this problem (non-null).
        let (columns, data, ldim, smu, mu, ml) = unsafe {
            (
                SUNBandMatrix_Columns(jac),
                SUNBandMatrix_Data(jac),
                SUNBandMatrix_LDim(jac),
                SUNBandMatrix_StoredUpperBandwidth(jac),
                SUNBandMatrix_UpperBandwidth(jac),
                SUNBandMatrix_LowerBandwidth(jac),
            )
        };
        let as_usize = |v: i64| usize::try_from(v).ok();
        let (Some(columns), Some(ldim), Some(smu), Some(mu), Some(ml)) = (
            as_usize(columns),
            as_usize(ldim),
            as_usize(smu),
            as_usize(mu),
            as_usize(ml),
        ) else {
            return ctx.invalid("band matrix");
        };
        if data.is_null() || columns != n || smu < mu || ldim < smu + ml + 1 {
            return ctx.invalid("band matrix");
        }
        let (p, values) = match fresh_values(ctx, work, t, y) {
            Ok(fresh) => fresh,
            Err(code) => return code,
        };
        // SAFETY: the band matrix stores n columns of ldim entries each,
        // contiguous, owned by CVODE and distinct from `y` and the workspace.
        let band = unsafe { std::slice::from_raw_parts_mut(data, n * ldim) };
        band.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..n {
            let column = p.col_starts()[j]..p.col_starts()[j + 1];
            for (&i, &v) in p.row_indices()[column.clone()].iter().zip(&values[column]) {
                // Entry (i, j) is stored at column j, offset smu + i - j.
                if i + mu >= j && i <= j + ml {
                    band[j * ldim + smu + i - j] = v;
                }
            }
        }
        SUCCESS
    }
}

/// The sparse Jacobian: the CSC structure and values at `(t, y)` written
/// into the `SUNSparseMatrix` (CVODE zeroes the whole matrix, structure
/// included, before each call).
pub(crate) struct Sparse;

impl JacobianMatrix for Sparse {
    unsafe fn evaluate(ctx: &mut CallContext<'_>, t: f64, y: &[f64], jac: SUNMatrix) -> c_int {
        // SAFETY: set by Handle::run for the KLU solver.
        let Some(work) = (unsafe { linear_work(ctx) }) else {
            return UNRECOVERABLE;
        };
        let n = work.n;
        let (p, values) = match fresh_values(ctx, work, t, y) {
            Ok(fresh) => fresh,
            Err(code) => return code,
        };
        // SAFETY: `jac` is the sparse matrix built for this problem (non-null).
        let (kind, columns, capacity, data, rows, starts) = unsafe {
            (
                SUNSparseMatrix_SparseType(jac),
                SUNSparseMatrix_Columns(jac),
                SUNSparseMatrix_NNZ(jac),
                SUNSparseMatrix_Data(jac),
                SUNSparseMatrix_IndexValues(jac),
                SUNSparseMatrix_IndexPointers(jac),
            )
        };
        let nnz = p.nnz();
        let fits = u32::try_from(kind).ok() == Some(CSC_MAT)
            && usize::try_from(columns).ok() == Some(n)
            && usize::try_from(capacity).is_ok_and(|c| c >= nnz);
        if !fits || data.is_null() || rows.is_null() || starts.is_null() {
            return ctx.invalid("sparse matrix");
        }
        // SAFETY: a CSC matrix of n columns and capacity >= nnz holds n + 1
        // column pointers and at least nnz row indices and values, owned by
        // CVODE and distinct from each other, `y` and the workspace.
        let (data, rows, starts) = unsafe {
            (
                std::slice::from_raw_parts_mut(data, nnz),
                std::slice::from_raw_parts_mut(rows, nnz),
                std::slice::from_raw_parts_mut(starts, n + 1),
            )
        };
        let index = |v: usize| i64::try_from(v).unwrap_or(i64::MAX);
        for (s, &c) in starts.iter_mut().zip(p.col_starts()) {
            *s = index(c);
        }
        for (r, &i) in rows.iter_mut().zip(p.row_indices()) {
            *r = index(i);
        }
        data.copy_from_slice(values);
        SUCCESS
    }
}

/// GMRES's Jacobian-times-vector set-up: the sparse Jacobian's values at
/// `(t, y)`, kept for the products until the next set-up.
///
/// # Safety
/// As [`band_jacobian`].
pub(crate) unsafe extern "C" fn jacobian_times_setup(
    t: f64,
    y: N_Vector,
    _fy: N_Vector,
    user_data: *mut c_void,
) -> c_int {
    // SAFETY: CVODE passes our user data.
    let Some((ctx, work)) = (unsafe { context_and_work(user_data) }) else {
        return UNRECOVERABLE;
    };
    // SAFETY: CVODE passes a valid serial vector of length n.
    unsafe { evaluate_own(ctx, work, t, y) }
}

/// GMRES's Jacobian-times-vector: `Jv = J v` with the values of the last
/// set-up (evaluated now if there was none since the restart).
///
/// # Safety
/// As [`band_jacobian`].
pub(crate) unsafe extern "C" fn jacobian_times_vector(
    v: N_Vector,
    jv: N_Vector,
    t: f64,
    y: N_Vector,
    _fy: N_Vector,
    user_data: *mut c_void,
    _tmp: N_Vector,
) -> c_int {
    // SAFETY: CVODE passes our user data.
    let Some((ctx, work)) = (unsafe { context_and_work(user_data) }) else {
        return UNRECOVERABLE;
    };
    let n = work.n;
    // SAFETY: CVODE passes valid serial vectors of length n.
    let (Some(vp), Some(jvp)) = (unsafe { vector_data(v, n) }, unsafe { vector_data(jv, n) })
    else {
        return ctx.invalid("vector");
    };
    if std::ptr::eq(vp, jvp) {
        return ctx.invalid("aliased pair of vectors");
    }
    if !work.have_values {
        // SAFETY: as above.
        let code = unsafe { evaluate_own(ctx, work, t, y) };
        if code != SUCCESS {
            return code;
        }
    }
    let Some(p) = &work.pattern else {
        return ctx.invalid("linear solver set-up (no pattern)");
    };
    // SAFETY: distinct vectors of n valid f64 owned by CVODE.
    let (v, jv) = unsafe {
        (
            std::slice::from_raw_parts(vp.cast_const(), n),
            std::slice::from_raw_parts_mut(jvp, n),
        )
    };
    jv.iter_mut().for_each(|x| *x = 0.0);
    for (j, &vj) in v.iter().enumerate() {
        for k in p.col_starts()[j]..p.col_starts()[j + 1] {
            jv[p.row_indices()[k]] += work.values[k] * vj;
        }
    }
    SUCCESS
}

/// Jacobi preconditioner set-up: `P = diag(I - gamma J)`, re-evaluating
/// the Jacobian unless CVODE allows reuse (`jok`).
///
/// # Safety
/// As [`band_jacobian`]; `jcur` is a valid out-pointer.
pub(crate) unsafe extern "C" fn jacobi_setup(
    t: f64,
    y: N_Vector,
    _fy: N_Vector,
    jok: c_int,
    jcur: *mut c_int,
    gamma: f64,
    user_data: *mut c_void,
) -> c_int {
    // SAFETY: CVODE passes our user data.
    let Some((ctx, work)) = (unsafe { context_and_work(user_data) }) else {
        return UNRECOVERABLE;
    };
    if jcur.is_null() {
        return ctx.invalid("pointer");
    }
    let fresh = jok == 0 || !work.have_values;
    if fresh {
        // SAFETY: CVODE passes a valid serial vector of length n.
        let code = unsafe { evaluate_own(ctx, work, t, y) };
        if code != SUCCESS {
            return code;
        }
    }
    // SAFETY: checked non-null; CVODE's out-parameter.
    unsafe { *jcur = c_int::from(fresh) };
    for (inverse, position) in work
        .inverse_diagonal
        .iter_mut()
        .zip(&work.diagonal_positions)
    {
        let jii = position.map_or(0.0, |k| work.values[k]);
        let d = 1.0 - gamma * jii;
        if d == 0.0 || !d.is_finite() {
            // Singular diagonal: CVODE retries with a smaller step (gamma).
            return RECOVERABLE;
        }
        *inverse = 1.0 / d;
    }
    SUCCESS
}

/// Jacobi preconditioner solve: `z = P^-1 r`.
///
/// # Safety
/// As [`band_jacobian`].
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe extern "C" fn jacobi_solve(
    _t: f64,
    _y: N_Vector,
    _fy: N_Vector,
    r: N_Vector,
    z: N_Vector,
    _gamma: f64,
    _delta: f64,
    _lr: c_int,
    user_data: *mut c_void,
) -> c_int {
    // SAFETY: CVODE passes our user data.
    let Some((ctx, work)) = (unsafe { context_and_work(user_data) }) else {
        return UNRECOVERABLE;
    };
    let n = work.n;
    // SAFETY: CVODE passes valid serial vectors of length n.
    let (Some(rp), Some(zp)) = (unsafe { vector_data(r, n) }, unsafe { vector_data(z, n) }) else {
        return ctx.invalid("vector");
    };
    if work.inverse_diagonal.len() != n {
        return ctx.invalid("preconditioner set-up");
    }
    for i in 0..n {
        // SAFETY: both hold n valid f64; element-wise, so `r` and `z` may
        // even be the same vector.
        unsafe { *zp.add(i) = *rp.add(i) * work.inverse_diagonal[i] };
    }
    SUCCESS
}
