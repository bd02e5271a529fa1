//! The SUNDIALS objects of one linear solver choice (matrix, solver,
//! preconditioner) and their attachment to CVODE, owned by the
//! [`Handle`](crate::handle::Handle).
//!
//! Debian's `libsundials-dev` 6.4.1 ships `sunlinsol_klu` (linked against
//! the system's KLU from SuiteSparse) and `cvode_bandpre`, which
//! `sundials-sys` does not bind without its `klu` feature (that one builds
//! SuiteSparse through `suitesparse_sys`); the few functions used are
//! declared here.

use std::ffi::{c_int, c_long, c_void};
use std::ptr;

use railwear_ode::OdeError;
use sundials_sys::{
    CV_MEM_FAIL, CVodeGetNumJTSetupEvals, CVodeGetNumJtimesEvals, CVodeGetNumLinConvFails,
    CVodeGetNumLinIters, CVodeGetNumPrecEvals, CVodeGetNumPrecSolves, CVodeSetJacFn,
    CVodeSetJacTimes, CVodeSetLinearSolver, CVodeSetPreconditioner, N_Vector, SUN_PREC_LEFT,
    SUN_PREC_NONE, SUNBandMatrix, SUNContext, SUNDenseMatrix, SUNLinSol_Band, SUNLinSol_Dense,
    SUNLinSol_SPGMR, SUNLinSolFree, SUNLinearSolver, SUNMatDestroy, SUNMatrix, SUNSparseMatrix,
    sunindextype,
};

use crate::callbacks::jacobian_callback;
use crate::handle::{check, not_null, sundials_error};
use crate::linear_solver::{
    LinearPlan, LinearSolverStatistics, LinearWork, PlanKind, PreconditionerPlan, same_objects,
};
use crate::sparse_callbacks::{
    Band, Sparse, jacobi_setup, jacobi_solve, jacobian_times_setup, jacobian_times_vector,
};

/// `SUNKLU_REINIT_FULL` (`sunlinsol_klu.h`): re-allocate for a new nnz.
const SUNKLU_REINIT_FULL: c_int = 1;
/// `SUNKLU_REINIT_PARTIAL`: same nnz, redo the symbolic analysis only.
const SUNKLU_REINIT_PARTIAL: c_int = 2;

#[link(name = "sundials_sunlinsolklu")]
unsafe extern "C" {
    /// `sunlinsol_klu.h`: a KLU solver for the CSC matrix `a`.
    fn SUNLinSol_KLU(y: N_Vector, a: SUNMatrix, sunctx: SUNContext) -> SUNLinearSolver;
    /// `sunlinsol_klu.h`: re-initialise for a changed pattern of `a`.
    fn SUNLinSol_KLUReInit(
        s: SUNLinearSolver,
        a: SUNMatrix,
        nnz: sunindextype,
        reinit_type: c_int,
    ) -> c_int;
}

// `cvode_bandpre.h`, in libsundials_cvode itself.
unsafe extern "C" {
    /// CVODE's banded difference-quotient preconditioner (note the order
    /// `mu` before `ml`).
    fn CVBandPrecInit(
        cvode_mem: *mut c_void,
        n: sunindextype,
        mu: sunindextype,
        ml: sunindextype,
    ) -> c_int;
    /// Right-hand side evaluations the band preconditioner spent.
    fn CVBandPrecGetNumRhsEvals(cvode_mem: *mut c_void, nfevals_bp: *mut c_long) -> c_int;
}

fn index(routine: &'static str, v: usize, t: f64) -> Result<sunindextype, OdeError> {
    sunindextype::try_from(v).map_err(|_| sundials_error(routine, CV_MEM_FAIL, t))
}

/// Counters of the iterative solver and the wrapper's own Jacobian work,
/// since the last restart.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct LinearCounters {
    /// What CVODE's iterative solver and band preconditioner report.
    pub solver: LinearSolverStatistics,
    /// Jacobian evaluations made by the wrapper for `J v` and Jacobi.
    pub own_jacobian_evaluations: u64,
}

impl LinearCounters {
    /// Adds `other` to every counter.
    pub(crate) fn add(&mut self, other: &Self) {
        self.solver.add(&other.solver);
        self.own_jacobian_evaluations += other.own_jacobian_evaluations;
    }
}

/// The matrix, the solver and the workspace of one linear solver choice.
/// Null pointers mark objects the choice does not use.
pub(crate) struct LinearParts {
    plan: LinearPlan,
    matrix: SUNMatrix,
    solver: SUNLinearSolver,
    /// Boxed so that its address, handed to the callbacks, is stable.
    work: Box<LinearWork>,
}

impl Drop for LinearParts {
    fn drop(&mut self) {
        // SAFETY: each pointer is null or was created by the matching
        // constructor in `build` and is freed once here; the owner detaches
        // or frees CVODE first.
        unsafe {
            if !self.solver.is_null() {
                SUNLinSolFree(self.solver);
            }
            if !self.matrix.is_null() {
                SUNMatDestroy(self.matrix);
            }
        }
    }
}

impl LinearParts {
    /// Creates the matrix and solver for `plan` (dimension `n`, template
    /// vector `y`, in `context`).
    ///
    /// # Safety
    /// `context` and `y` must be valid, `y` a serial vector of length `n`.
    pub(crate) unsafe fn build(
        plan: &LinearPlan,
        n: usize,
        y: N_Vector,
        context: SUNContext,
        t: f64,
    ) -> Result<Self, OdeError> {
        let mut parts = Self {
            plan: plan.clone(),
            matrix: ptr::null_mut(),
            solver: ptr::null_mut(),
            work: Box::new(LinearWork::new(n, plan)),
        };
        let len = index("N_VNew_Serial", n, t)?;
        // SAFETY: the objects are created in `context` and stored at once so
        // that Drop frees them if a later step fails.
        unsafe {
            match plan.kind {
                PlanKind::Dense => {
                    parts.matrix =
                        not_null("SUNDenseMatrix", SUNDenseMatrix(len, len, context), t)?;
                    parts.solver = not_null(
                        "SUNLinSol_Dense",
                        SUNLinSol_Dense(y, parts.matrix, context),
                        t,
                    )?;
                }
                PlanKind::Band { lower, upper } => {
                    let (ml, mu) = (
                        index("SUNBandMatrix", lower, t)?,
                        index("SUNBandMatrix", upper, t)?,
                    );
                    parts.matrix =
                        not_null("SUNBandMatrix", SUNBandMatrix(len, mu, ml, context), t)?;
                    parts.solver = not_null(
                        "SUNLinSol_Band",
                        SUNLinSol_Band(y, parts.matrix, context),
                        t,
                    )?;
                }
                PlanKind::Klu { nnz } => {
                    // SUNDIALS refuses an empty allocation; one slot is
                    // enough for a Jacobian without structural non-zeros.
                    let capacity = index("SUNSparseMatrix", nnz.max(1), t)?;
                    let csc = c_int::try_from(sundials_sys::CSC_MAT).unwrap_or(0);
                    parts.matrix = not_null(
                        "SUNSparseMatrix",
                        SUNSparseMatrix(len, len, capacity, csc, context),
                        t,
                    )?;
                    parts.solver =
                        not_null("SUNLinSol_KLU", SUNLinSol_KLU(y, parts.matrix, context), t)?;
                }
                PlanKind::Gmres {
                    preconditioner,
                    max_krylov,
                    ..
                } => {
                    let side = if preconditioner == PreconditionerPlan::None {
                        SUN_PREC_NONE
                    } else {
                        SUN_PREC_LEFT
                    };
                    let side = c_int::try_from(side).unwrap_or(0);
                    parts.solver = not_null(
                        "SUNLinSol_SPGMR",
                        SUNLinSol_SPGMR(y, side, max_krylov, context),
                        t,
                    )?;
                }
            }
        }
        Ok(parts)
    }

    /// Attaches the solver to CVODE (`CVodeSetLinearSolver`, which frees
    /// whatever CVODE held for the previous one, its band preconditioner
    /// included) and registers the callbacks the plan calls for. The dense
    /// Jacobian is left to the handle (it follows the system per step).
    ///
    /// # Safety
    /// `memory` must be valid CVODE memory created in the same context.
    pub(crate) unsafe fn attach(&mut self, memory: *mut c_void, t: f64) -> Result<(), OdeError> {
        // SAFETY: memory is valid (caller); matrix and solver are ours.
        unsafe {
            check(
                "CVodeSetLinearSolver",
                CVodeSetLinearSolver(memory, self.solver, self.matrix),
                t,
            )?;
            match self.plan.kind {
                PlanKind::Dense => {}
                PlanKind::Band { .. } => {
                    if self.plan.values.is_some() {
                        check(
                            "CVodeSetJacFn",
                            CVodeSetJacFn(memory, Some(jacobian_callback::<Band>)),
                            t,
                        )?;
                    }
                }
                PlanKind::Klu { .. } => {
                    check(
                        "CVodeSetJacFn",
                        CVodeSetJacFn(memory, Some(jacobian_callback::<Sparse>)),
                        t,
                    )?;
                }
                PlanKind::Gmres {
                    preconditioner,
                    jacobian_times_vector: jtv,
                    ..
                } => {
                    if jtv {
                        check(
                            "CVodeSetJacTimes",
                            CVodeSetJacTimes(
                                memory,
                                Some(jacobian_times_setup),
                                Some(jacobian_times_vector),
                            ),
                            t,
                        )?;
                    }
                    match preconditioner {
                        PreconditionerPlan::None => {}
                        PreconditionerPlan::Band { lower, upper } => {
                            let n = index("CVBandPrecInit", self.work.n, t)?;
                            let mu = index("CVBandPrecInit", upper, t)?;
                            let ml = index("CVBandPrecInit", lower, t)?;
                            check("CVBandPrecInit", CVBandPrecInit(memory, n, mu, ml), t)?;
                        }
                        PreconditionerPlan::Jacobi => check(
                            "CVodeSetPreconditioner",
                            CVodeSetPreconditioner(memory, Some(jacobi_setup), Some(jacobi_solve)),
                            t,
                        )?,
                    }
                }
            }
        }
        Ok(())
    }

    /// Whether this is the dense solver.
    pub(crate) fn is_dense(&self) -> bool {
        self.plan.kind == PlanKind::Dense
    }

    /// The pattern key the objects are set up for.
    pub(crate) fn key(&self) -> u64 {
        self.plan.key
    }

    /// The plan in force.
    pub(crate) fn plan(&self) -> &LinearPlan {
        &self.plan
    }

    /// The workspace the callbacks reach through the call context.
    pub(crate) fn work_ptr(&mut self) -> *mut LinearWork {
        &raw mut *self.work
    }

    /// Clears the wrapper's own counters and the kept Jacobian (after a
    /// restart: CVODE's counters restart too, and a Jacobian from before a
    /// discontinuity must not be reused).
    pub(crate) fn restart(&mut self) {
        self.work.own_evaluations = 0;
        self.work.have_values = false;
    }

    /// Adopts `plan` in place when the SUNDIALS objects can stay (KLU:
    /// `SUNLinSol_KLUReInit`, full when the nnz changed, partial otherwise;
    /// band or GMRES with the same bandwidths: only the pattern the values
    /// arrive in). Returns `false` when new objects are needed.
    ///
    /// # Safety
    /// The parts must be attached to valid CVODE memory.
    pub(crate) unsafe fn update_in_place(
        &mut self,
        plan: &LinearPlan,
        t: f64,
    ) -> Result<bool, OdeError> {
        if !same_objects(&self.plan.kind, &plan.kind) || self.plan.values != plan.values {
            return Ok(false);
        }
        if let (PlanKind::Klu { nnz: old }, PlanKind::Klu { nnz: new }) =
            (self.plan.kind, plan.kind)
        {
            let reinit = if new == old {
                SUNKLU_REINIT_PARTIAL
            } else {
                SUNKLU_REINIT_FULL
            };
            let capacity = index("SUNLinSol_KLUReInit", new.max(1), t)?;
            // SAFETY: solver and matrix are our KLU solver and its CSC matrix.
            check(
                "SUNLinSol_KLUReInit",
                unsafe { SUNLinSol_KLUReInit(self.solver, self.matrix, capacity, reinit) },
                t,
            )?;
        }
        self.work.set_plan(plan);
        self.plan = plan.clone();
        Ok(true)
    }

    /// The iterative solver's and the wrapper's counters.
    ///
    /// # Safety
    /// `memory` must be valid CVODE memory these parts are attached to.
    pub(crate) unsafe fn counters(&self, memory: *mut c_void) -> LinearCounters {
        type Getter = unsafe extern "C" fn(*mut c_void, *mut c_long) -> c_int;
        let read = |getter: Getter| {
            let mut value: c_long = 0;
            // SAFETY: memory is valid and `value` is a valid out-pointer.
            let flag = unsafe { getter(memory, &raw mut value) };
            if flag < 0 {
                0
            } else {
                u64::try_from(value).unwrap_or(0)
            }
        };
        let mut c = LinearCounters {
            own_jacobian_evaluations: self.work.own_evaluations,
            ..LinearCounters::default()
        };
        if let PlanKind::Gmres { preconditioner, .. } = self.plan.kind {
            let s = &mut c.solver;
            s.linear_iterations = read(CVodeGetNumLinIters);
            s.linear_convergence_failures = read(CVodeGetNumLinConvFails);
            s.preconditioner_evaluations = read(CVodeGetNumPrecEvals);
            s.preconditioner_solves = read(CVodeGetNumPrecSolves);
            s.jacobian_times_setups = read(CVodeGetNumJTSetupEvals);
            s.jacobian_times_vectors = read(CVodeGetNumJtimesEvals);
            if matches!(preconditioner, PreconditionerPlan::Band { .. }) {
                s.preconditioner_rhs_evaluations = read(CVBandPrecGetNumRhsEvals);
            }
        }
        c
    }
}
