//! CVODE's linear solver: which one ([`CvodeLinearSolver`]), what it needs
//! from the system, and the SUNDIALS objects that carry it out.
//!
//! Every Newton iteration of CVODE's BDF solves `(I - gamma J) x = b` with
//! `J = df/dy`. The four choices:
//!
//! | choice | SUNDIALS objects | Jacobian | cost per setup |
//! |---|---|---|---|
//! | [`Dense`](CvodeLinearSolver::Dense) | `SUNDenseMatrix` + `SUNLinSol_Dense` | [`OdeSystem::jacobian`] or CVODE's difference quotients | `n^3 / 3` |
//! | [`Band`](CvodeLinearSolver::Band) | `SUNBandMatrix` + `SUNLinSol_Band` | [`OdeSystem::sparse_jacobian`], else [`OdeSystem::jacobian`], else CVODE's band difference quotients (`ml + mu + 1` right-hand sides) | `n ml (ml + mu)` |
//! | [`Klu`](CvodeLinearSolver::Klu) | `SUNSparseMatrix` (CSC) + `SUNLinSol_KLU` | [`OdeSystem::sparse_jacobian`], else [`OdeSystem::jacobian`] gathered into the pattern (CVODE has no difference quotients for sparse matrices) | KLU's, on the pattern |
//! | [`Gmres`](CvodeLinearSolver::Gmres) | `SUNLinSol_SPGMR`, matrix-free | `J v` from [`OdeSystem::sparse_jacobian`], else CVODE's difference quotient `(f(y + s v) - f(y)) / s` | the preconditioner's |
//!
//! # Sparsity patterns that change
//! The band and KLU solvers are set up for the pattern the system declares
//! ([`OdeSystem::jacobian_pattern`]) at the initial time. At every restart
//! (a declared stop time, or [`Integrator::restart`](railwear_ode::Integrator::restart))
//! the wrapper compares [`OdeSystem::jacobian_pattern_key`] with the key it
//! set up for; when it differs it reads the new pattern and
//! - **KLU**: calls `SUNLinSol_KLUReInit` on the same solver and matrix.
//!   When the number of non-zeros changed, it is a full re-initialisation
//!   (`SUNKLU_REINIT_FULL`): KLU frees its symbolic and numeric
//!   factorisations and SUNDIALS re-allocates the matrix's storage for the
//!   new count (CVODE's saved copy of the Jacobian re-allocates itself on its
//!   next copy). With the same count it is a partial one
//!   (`SUNKLU_REINIT_PARTIAL`): storage is kept and only the symbolic
//!   analysis is redone. Either way the next setup re-orders and re-analyses.
//! - **Band** (bandwidths from the pattern): when the bandwidths changed,
//!   builds a new band matrix and solver and attaches them to CVODE (the old
//!   ones are freed); otherwise only the pattern the values arrive in is
//!   replaced.
//! - **GMRES** with a band preconditioner from the pattern: re-initialises
//!   CVODE's band preconditioner for the new bandwidths.
//!
//! A Jacobian evaluated exactly at the stop time inside the step that lands
//! on it (where the right-continuous pattern is already the new one) is
//! evaluated at the largest float below the stop time instead, where the
//! pattern CVODE was set up for still holds; if the key differs there too,
//! the Jacobian evaluation fails (recoverably) and CVODE shrinks the step.

use std::ffi::c_int;

use railwear_ode::{OdeError, OdeSystem, SparsityPattern};
use serde::{Deserialize, Serialize};

/// The largest Krylov dimension accepted for GMRES.
pub const MAX_KRYLOV_DIMENSION: u32 = 500;

/// Where a band solver's (or band preconditioner's) lower and upper
/// bandwidths `(ml, mu)` come from: every Jacobian entry `(i, j)` it keeps
/// has `j - mu <= i <= j + ml`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum Bandwidths {
    /// From the system's declared pattern ([`OdeSystem::jacobian_pattern`],
    /// [`SparsityPattern::bandwidths`]) in force at the initial time (and
    /// again after every restart at which its key changed). A system
    /// without a pattern but with a dense Jacobian ([`OdeSystem::jacobian`])
    /// counts as dense: the full band `(n - 1, n - 1)`.
    #[default]
    FromPattern,
    /// Given explicitly (each from 0 to `n - 1`); entries outside the band
    /// are dropped from an analytic Jacobian.
    Given {
        /// Lower bandwidth `ml` (entries below the diagonal).
        lower: usize,
        /// Upper bandwidth `mu` (entries above the diagonal).
        upper: usize,
    },
}

/// The preconditioner of CVODE's matrix-free GMRES (applied on the left).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum GmresPreconditioner {
    /// None: GMRES on `I - gamma J` itself. Converges only while `gamma J`
    /// is small or well clustered; on a stiff system it needs many Krylov
    /// iterations or fails to converge (then CVODE shrinks the step).
    None,
    /// CVODE's banded preconditioner (`CVBandPrecInit`, `cvode_bandpre.h`):
    /// a band approximation of `I - gamma J` by `ml + mu + 1` difference
    /// quotients of the right-hand side, factorised by band LU.
    #[default]
    Band,
    /// Jacobi: the diagonal of `I - gamma J`, from
    /// [`OdeSystem::sparse_jacobian`] (or [`OdeSystem::jacobian`]).
    Jacobi,
}

/// Which linear solver CVODE's Newton iteration uses (the table at the top
/// of `solvers/cvode/src/linear_solver.rs` says what each needs and costs).
///
/// ```
/// use railwear_cvode::{Bandwidths, CvodeLinearSolver, CvodeSettings, GmresPreconditioner};
/// let band = CvodeSettings::default().with_linear_solver(CvodeLinearSolver::Band {
///     bandwidths: Bandwidths::Given { lower: 2, upper: 2 },
/// });
/// assert_eq!(CvodeSettings::default().linear_solver, CvodeLinearSolver::Dense);
/// let gmres: CvodeLinearSolver = "gmres".parse().unwrap();
/// assert_eq!(gmres, CvodeLinearSolver::Gmres {
///     preconditioner: GmresPreconditioner::Band,
///     bandwidths: Bandwidths::FromPattern,
///     max_krylov: 0,
/// });
/// # let _ = band;
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
#[non_exhaustive]
pub enum CvodeLinearSolver {
    /// Dense LU (`SUNLinSol_Dense`), the default.
    #[default]
    Dense,
    /// Band LU (`SUNLinSol_Band`).
    Band {
        /// Where `(ml, mu)` come from.
        bandwidths: Bandwidths,
    },
    /// Sparse direct LU by KLU (`SUNLinSol_KLU`) on the system's pattern.
    /// Needs [`OdeSystem::sparse_jacobian`] or [`OdeSystem::jacobian`].
    Klu,
    /// Matrix-free scaled, preconditioned GMRES (`SUNLinSol_SPGMR`).
    Gmres {
        /// The preconditioner.
        preconditioner: GmresPreconditioner,
        /// The band preconditioner's bandwidths (ignored by the others).
        bandwidths: Bandwidths,
        /// Largest Krylov subspace dimension (0 for SUNDIALS' default, 5;
        /// at most [`MAX_KRYLOV_DIMENSION`]).
        max_krylov: u32,
    },
}

/// A linear solver name that is not one of `dense`, `band`, `klu`, `gmres`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown linear solver `{0}`: expected one of dense, band, klu, gmres")]
pub struct UnknownLinearSolver(pub String);

impl std::str::FromStr for CvodeLinearSolver {
    type Err = UnknownLinearSolver;

    /// `dense`, `band` (bandwidths from the pattern), `klu`, or `gmres`
    /// (band preconditioner from the pattern, SUNDIALS' default Krylov
    /// dimension).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "dense" => Ok(Self::Dense),
            "band" => Ok(Self::Band {
                bandwidths: Bandwidths::FromPattern,
            }),
            "klu" => Ok(Self::Klu),
            "gmres" => Ok(Self::Gmres {
                preconditioner: GmresPreconditioner::Band,
                bandwidths: Bandwidths::FromPattern,
                max_krylov: 0,
            }),
            other => Err(UnknownLinearSolver(other.to_string())),
        }
    }
}

impl CvodeLinearSolver {
    /// The solver's short name (`dense`, `band`, `klu`, `gmres`).
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::Dense => "dense",
            Self::Band { .. } => "band",
            Self::Klu => "klu",
            Self::Gmres { .. } => "gmres",
        }
    }

    /// Checks what can be checked without the system.
    ///
    /// # Errors
    /// [`OdeError::InvalidOption`] naming `max_krylov` above
    /// [`MAX_KRYLOV_DIMENSION`].
    pub fn validate(&self) -> Result<(), OdeError> {
        if let Self::Gmres { max_krylov, .. } = self
            && *max_krylov > MAX_KRYLOV_DIMENSION
        {
            return Err(OdeError::InvalidOption {
                name: "max_krylov",
                value: f64::from(*max_krylov),
                valid: "an integer from 0 (SUNDIALS' default, 5) to 500",
            });
        }
        Ok(())
    }
}

/// Where the Jacobian values the wrapper hands to CVODE come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ValueSource {
    /// [`OdeSystem::sparse_jacobian`] in the pattern's order.
    Sparse,
    /// [`OdeSystem::jacobian`] (dense, column-major), gathered into the pattern.
    Dense,
}

/// The linear solver resolved against one system at one time: everything
/// the SUNDIALS objects are built from.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LinearPlan {
    pub kind: PlanKind,
    /// The pattern the values arrive in (band, KLU, Jacobi, `J v`), and its key.
    pub pattern: Option<SparsityPattern>,
    pub key: u64,
    /// How the wrapper evaluates Jacobian values, `None` when CVODE
    /// differences the right-hand side itself.
    pub values: Option<ValueSource>,
}

/// The SUNDIALS configuration of a [`LinearPlan`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PlanKind {
    Dense,
    Band {
        lower: usize,
        upper: usize,
    },
    Klu {
        nnz: usize,
    },
    Gmres {
        preconditioner: PreconditionerPlan,
        max_krylov: c_int,
        /// `J v` from the sparse Jacobian (else CVODE's difference quotient).
        jacobian_times_vector: bool,
    },
}

/// The resolved GMRES preconditioner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PreconditionerPlan {
    None,
    Band { lower: usize, upper: usize },
    Jacobi,
}

/// `ml`, `mu` for `choice`, checked against the dimension `n`.
fn resolve_bandwidths(
    choice: Bandwidths,
    pattern: Option<&SparsityPattern>,
    solver: &'static str,
    n: usize,
) -> Result<(usize, usize), OdeError> {
    let (lower, upper) = match (choice, pattern) {
        (Bandwidths::Given { lower, upper }, _) => (lower, upper),
        (Bandwidths::FromPattern, Some(p)) => p.bandwidths(),
        (Bandwidths::FromPattern, None) => {
            return Err(OdeError::LinearSolverNeeds {
                solver,
                needs: "bandwidths: given ones, a Jacobian pattern (OdeSystem::jacobian_pattern) or a dense Jacobian",
            });
        }
    };
    for (name, value) in [("band_lower", lower), ("band_upper", upper)] {
        if value >= n {
            return Err(OdeError::InvalidOption {
                name,
                value: value as f64,
                valid: "a bandwidth from 0 to the dimension minus 1",
            });
        }
    }
    Ok((lower, upper))
}

/// The full band pattern of bandwidths `(lower, upper)` for dimension `n`.
fn band_pattern(n: usize, lower: usize, upper: usize) -> SparsityPattern {
    let mut starts = Vec::with_capacity(n + 1);
    let mut rows = Vec::new();
    starts.push(0);
    for j in 0..n {
        rows.extend(j.saturating_sub(upper)..(j + lower + 1).min(n));
        starts.push(rows.len());
    }
    // A band built row range by row range is sorted and in range.
    SparsityPattern::new(n, starts, rows).unwrap_or_else(|_| SparsityPattern::dense(n))
}

impl LinearPlan {
    /// Resolves `choice` for `system` (dimension `n`) at time `t`.
    ///
    /// # Errors
    /// [`OdeError::LinearSolverNeeds`] when the system lacks what the
    /// solver needs, [`OdeError::InvalidOption`] for bandwidths outside
    /// `0..n`, a pattern of another dimension, or `max_krylov` too large.
    pub(crate) fn resolve<S: OdeSystem + ?Sized>(
        choice: &CvodeLinearSolver,
        system: &S,
        t: f64,
        n: usize,
    ) -> Result<Self, OdeError> {
        choice.validate()?;
        let key = system.jacobian_pattern_key(t);
        let declared = match choice {
            CvodeLinearSolver::Dense => None,
            _ => system.jacobian_pattern(t),
        };
        if let Some(p) = &declared
            && p.dim() != n
        {
            return Err(OdeError::InvalidOption {
                name: "jacobian_pattern",
                value: p.dim() as f64,
                valid: "a pattern of the system's dimension",
            });
        }
        let sparse_values = declared.is_some() && system.has_sparse_jacobian();
        // For the bandwidths: a dense-only system is one full band.
        let banded = declared
            .clone()
            .or_else(|| system.has_jacobian().then(|| SparsityPattern::dense(n)));
        let analytic = if sparse_values {
            Some(ValueSource::Sparse)
        } else if system.has_jacobian() {
            Some(ValueSource::Dense)
        } else {
            None
        };
        Ok(match choice {
            CvodeLinearSolver::Dense => Self {
                kind: PlanKind::Dense,
                pattern: None,
                key,
                values: None,
            },
            CvodeLinearSolver::Band { bandwidths } => {
                let (lower, upper) =
                    resolve_bandwidths(*bandwidths, banded.as_ref(), "CVODE's band solver", n)?;
                let pattern = match (&analytic, declared) {
                    (Some(ValueSource::Sparse), Some(p)) => Some(p),
                    (Some(_), _) => Some(band_pattern(n, lower, upper)),
                    (None, _) => None,
                };
                Self {
                    kind: PlanKind::Band { lower, upper },
                    pattern,
                    key,
                    values: analytic,
                }
            }
            CvodeLinearSolver::Klu => {
                let Some(values) = analytic else {
                    return Err(OdeError::LinearSolverNeeds {
                        solver: "CVODE's KLU solver",
                        needs: "an analytic Jacobian (OdeSystem::sparse_jacobian with a pattern, or OdeSystem::jacobian)",
                    });
                };
                let pattern = declared.unwrap_or_else(|| SparsityPattern::dense(n));
                Self {
                    kind: PlanKind::Klu { nnz: pattern.nnz() },
                    pattern: Some(pattern),
                    key,
                    values: Some(values),
                }
            }
            CvodeLinearSolver::Gmres {
                preconditioner,
                bandwidths,
                max_krylov,
            } => {
                let preconditioner = match preconditioner {
                    GmresPreconditioner::None => PreconditionerPlan::None,
                    GmresPreconditioner::Band => {
                        let (lower, upper) = resolve_bandwidths(
                            *bandwidths,
                            banded.as_ref(),
                            "CVODE's band preconditioner",
                            n,
                        )?;
                        PreconditionerPlan::Band { lower, upper }
                    }
                    GmresPreconditioner::Jacobi => {
                        if analytic.is_none() {
                            return Err(OdeError::LinearSolverNeeds {
                                solver: "the Jacobi preconditioner",
                                needs: "an analytic Jacobian (OdeSystem::sparse_jacobian with a pattern, or OdeSystem::jacobian)",
                            });
                        }
                        PreconditionerPlan::Jacobi
                    }
                };
                let jacobian_times_vector = analytic == Some(ValueSource::Sparse);
                let needs_values =
                    jacobian_times_vector || preconditioner == PreconditionerPlan::Jacobi;
                let pattern = match (needs_values, analytic, declared) {
                    (false, _, _) | (true, None, _) => None,
                    (true, Some(ValueSource::Sparse), Some(p)) => Some(p),
                    (true, Some(_), _) => Some(SparsityPattern::dense(n)),
                };
                Self {
                    kind: PlanKind::Gmres {
                        preconditioner,
                        max_krylov: c_int::try_from(*max_krylov).unwrap_or(c_int::MAX),
                        jacobian_times_vector,
                    },
                    values: if pattern.is_some() { analytic } else { None },
                    pattern,
                    key,
                }
            }
        })
    }
}

/// The workspace the band, KLU and GMRES callbacks fill Jacobian values in,
/// reached through [`CallContext`](crate::callbacks::CallContext).
#[derive(Debug)]
pub(crate) struct LinearWork {
    pub n: usize,
    pub pattern: Option<SparsityPattern>,
    /// The pattern key the SUNDIALS objects are set up for.
    pub key: u64,
    pub source: Option<ValueSource>,
    /// Values in the pattern's order.
    pub values: Vec<f64>,
    /// The dense Jacobian (column-major), when it is the source.
    pub dense: Vec<f64>,
    /// Positions of the diagonal entries in `values` (Jacobi).
    pub diagonal_positions: Vec<Option<usize>>,
    /// `1 / (1 - gamma J_ii)` (Jacobi).
    pub inverse_diagonal: Vec<f64>,
    /// Whether `values` hold a Jacobian evaluated since the last restart.
    pub have_values: bool,
    /// Jacobian evaluations the wrapper made itself (`J v` set-ups and
    /// Jacobi set-ups; CVODE does not count these) since the last restart.
    pub own_evaluations: u64,
}

impl LinearWork {
    pub(crate) fn new(n: usize, plan: &LinearPlan) -> Self {
        let mut w = Self {
            n,
            pattern: None,
            key: plan.key,
            source: None,
            values: Vec::new(),
            dense: Vec::new(),
            diagonal_positions: Vec::new(),
            inverse_diagonal: Vec::new(),
            have_values: false,
            own_evaluations: 0,
        };
        w.set_plan(plan);
        w
    }

    /// Adopts the pattern, key and value source of `plan`.
    pub(crate) fn set_plan(&mut self, plan: &LinearPlan) {
        let n = self.n;
        self.key = plan.key;
        self.source = plan.values;
        self.pattern.clone_from(&plan.pattern);
        let nnz = self.pattern.as_ref().map_or(0, SparsityPattern::nnz);
        self.values.clear();
        self.values.resize(nnz, 0.0);
        self.dense.clear();
        if self.source == Some(ValueSource::Dense) {
            self.dense.resize(n * n, 0.0);
        }
        self.diagonal_positions.clear();
        self.inverse_diagonal.clear();
        if let (
            PlanKind::Gmres {
                preconditioner: PreconditionerPlan::Jacobi,
                ..
            },
            Some(p),
        ) = (plan.kind, &self.pattern)
        {
            self.diagonal_positions = (0..n).map(|i| p.position(i, i)).collect();
            self.inverse_diagonal.resize(n, 1.0);
        }
        self.have_values = false;
    }
}

/// Whether a solver's set-up for `plan` can stay as it is for `new`
/// (same SUNDIALS objects; only the pattern the values arrive in changes).
pub(crate) fn same_objects(old: &PlanKind, new: &PlanKind) -> bool {
    match (old, new) {
        (PlanKind::Klu { .. }, PlanKind::Klu { .. }) => true,
        _ => old == new,
    }
}

/// After a restart at `t`: re-reads the system's pattern and re-sets-up the
/// linear solver when [`OdeSystem::jacobian_pattern_key`] changed (see the
/// module documentation). The dense solver has no pattern.
///
/// # Errors
/// As [`LinearPlan::resolve`], and [`OdeError::Sundials`] from the set-up.
pub(crate) fn refresh_after_restart<S: OdeSystem + ?Sized>(
    handle: &mut crate::handle::Handle,
    choice: &CvodeLinearSolver,
    system: &S,
    t: f64,
) -> Result<(), OdeError> {
    if *choice == CvodeLinearSolver::Dense
        || handle.linear_key() == Some(system.jacobian_pattern_key(t))
    {
        return Ok(());
    }
    let plan = LinearPlan::resolve(choice, system, t, handle.dim())?;
    handle.update_linear(&plan, t)
}

/// The work of CVODE's iterative linear solver (GMRES), cumulative since
/// the last init; zero for the direct solvers.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct LinearSolverStatistics {
    /// Krylov iterations (`CVodeGetNumLinIters`).
    pub linear_iterations: u64,
    /// Linear convergence failures (`CVodeGetNumLinConvFails`).
    pub linear_convergence_failures: u64,
    /// Preconditioner set-ups (`CVodeGetNumPrecEvals`).
    pub preconditioner_evaluations: u64,
    /// Preconditioner solves (`CVodeGetNumPrecSolves`).
    pub preconditioner_solves: u64,
    /// Jacobian-times-vector set-ups (`CVodeGetNumJTSetupEvals`).
    pub jacobian_times_setups: u64,
    /// Jacobian-times-vector products (`CVodeGetNumJtimesEvals`).
    pub jacobian_times_vectors: u64,
    /// Right-hand side evaluations of CVODE's band preconditioner
    /// (`CVBandPrecGetNumRhsEvals`; also counted in
    /// [`Statistics::jacobian_rhs_evaluations`](railwear_ode::Statistics)).
    pub preconditioner_rhs_evaluations: u64,
}

impl LinearSolverStatistics {
    /// Adds `other` to every counter.
    pub(crate) fn add(&mut self, other: &Self) {
        self.linear_iterations += other.linear_iterations;
        self.linear_convergence_failures += other.linear_convergence_failures;
        self.preconditioner_evaluations += other.preconditioner_evaluations;
        self.preconditioner_solves += other.preconditioner_solves;
        self.jacobian_times_setups += other.jacobian_times_setups;
        self.jacobian_times_vectors += other.jacobian_times_vectors;
        self.preconditioner_rhs_evaluations += other.preconditioner_rhs_evaluations;
    }
}
