//! The iteration matrices of railwear's implicit integrators on faer, built
//! once from one Jacobian: the real `M = s I + c J` (implicit Euler's
//! `I - h J`, Radau IIA's `E1 = (gamma/h) I - J`) and, for Radau IIA, the
//! complex `E2 = ((alpha + i beta)/h) I - J`. Dense (faer's partial-pivoting
//! LU in place, workspace allocated once) or sparse on the pattern the system
//! declares through [`OdeSystem::jacobian_pattern`] (faer's sparse LU: the
//! symbolic analysis once per pattern key, the numeric factorisation redone
//! at each change of `h` or `J`, nothing reallocated while the key holds).
//!
//! The Jacobian's values come from the best source the system offers:
//! [`OdeSystem::sparse_jacobian`] on the pattern, the dense
//! [`OdeSystem::jacobian`], differences coloured by the pattern
//! ([`ColouredDifferenceJacobian`]: one evaluation per colour), or dense
//! forward differences (one per column).
//!
//! ```
//! use railwear_linalg::{IterationMatrices, JacobianPoint, LinearSolver};
//! use railwear_ode::{Branch, OdeSystem, RhsError, Statistics};
//!
//! /// y' = -k y, one state.
//! struct Decay(f64);
//! impl OdeSystem for Decay {
//!     fn dim(&self) -> usize { 1 }
//!     fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
//!         dy[0] = -self.0 * y[0];
//!         Ok(())
//!     }
//! }
//!
//! let system = Decay(1e3);
//! let mut m = IterationMatrices::build(&system, LinearSolver::Auto, false, 0.0)?;
//! let mut stats = Statistics::default();
//! let (y, f) = ([1.0], [-1e3]);
//! let at = JacobianPoint { branch: Branch::Right, t: 0.0, y: &y, f: &f };
//! m.evaluate_jacobian(&system, &mut stats, at, &[1.0])?;
//! // I - h J with h = 0.01: 1 + 10 = 11 (J from forward differences).
//! m.factorise_real(1.0, -0.01).map_err(|_| "singular")?;
//! let mut v = [11.0];
//! m.solve_real(&mut v);
//! assert!((v[0] - 1.0).abs() < 1e-6);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

// Index loops over the parallel stage arrays mirror the method's formulas
// (RADAU5's loops over components) more clearly than zipped iterators.
#![allow(clippy::needless_range_loop)]

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::perm::PermRef;
use faer::sparse::linalg::lu::{
    LuRef, LuSymbolicParams, NumericLu, SymbolicLu, factorize_symbolic_lu,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::traits::ComplexField;
use faer::{Conj, MatMut, MatRef, Par, c64};
use railwear_ode::{
    Branch, ColouredDifferenceJacobian, FiniteDifferenceJacobian, OdeError, OdeSystem, RhsError,
    SparsityPattern, Statistics,
};

/// An iteration matrix could not be factorised: a zero or non-finite pivot,
/// or a non-finite entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Singular;

impl std::fmt::Display for Singular {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("the iteration matrix is singular or not finite")
    }
}

impl std::error::Error for Singular {}

/// The sparse path is chosen by [`LinearSolver::Auto`] for systems with a
/// Jacobian pattern and more than this many states. Below it, a dense LU of
/// `n^3/3` flops (1e4 at n = 32) costs less than the sparse factorisation's
/// bookkeeping.
pub const SPARSE_FROM_DIM: usize = 32;

/// The dense path refuses systems with more states than this: the Jacobian
/// and the iteration matrices would take `16 n^2` bytes (real only) or
/// `32 n^2` bytes (with the complex matrix), 128 MB at n = 2,000, and each
/// factorisation `n^3` flops.
pub const DENSE_MAX_DIM: usize = 2_000;

/// A scalar the dense LU works on (`f64` or `c64`) with a test for a usable pivot.
trait Pivot: faer::traits::ComplexField + Copy {
    fn usable(self) -> bool;
    fn zero() -> Self;
}

impl Pivot for f64 {
    #[inline]
    fn usable(self) -> bool {
        self != 0.0 && self.is_finite()
    }
    #[inline]
    fn zero() -> Self {
        0.0
    }
}

impl Pivot for c64 {
    #[inline]
    fn usable(self) -> bool {
        (self.re != 0.0 || self.im != 0.0) && self.re.is_finite() && self.im.is_finite()
    }
    #[inline]
    fn zero() -> Self {
        c64::new(0.0, 0.0)
    }
}

/// A dense `n x n` matrix factorised in place as `P A = L U`, with its
/// permutation and faer's scratch space. Nothing allocates after `new`.
struct DenseLu<T: Pivot> {
    n: usize,
    lu: Vec<T>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    scratch: MemBuffer,
}

impl<T: Pivot> Clone for DenseLu<T> {
    /// The factorisation and permutation copied, with scratch space of its own.
    fn clone(&self) -> Self {
        let mut copy = Self::new(self.n);
        copy.lu.copy_from_slice(&self.lu);
        copy.perm.copy_from_slice(&self.perm);
        copy.perm_inv.copy_from_slice(&self.perm_inv);
        copy
    }
}

impl<T: Pivot> DenseLu<T> {
    fn new(n: usize) -> Self {
        let req = StackReq::any_of(&[
            factor::lu_in_place_scratch::<usize, T>(n, n, Par::Seq, Default::default()),
            solve::solve_in_place_scratch::<usize, T>(n, 1, Par::Seq),
        ]);
        Self {
            n,
            lu: vec![T::zero(); n * n],
            perm: (0..n).collect(),
            perm_inv: (0..n).collect(),
            scratch: MemBuffer::new(req),
        }
    }

    /// Factorises the matrix the caller wrote into `self.lu`.
    fn factorise(&mut self) -> Result<(), Singular> {
        let n = self.n;
        let a = MatMut::from_column_major_slice_mut(&mut self.lu, n, n);
        let stack = MemStack::new(&mut self.scratch);
        let _ = factor::lu_in_place(
            a,
            &mut self.perm,
            &mut self.perm_inv,
            Par::Seq,
            stack,
            Default::default(),
        );
        // faer does not report singularity: a zero pivot shows up as a zero
        // (and the entries below it as inf/NaN) on U's diagonal.
        if (0..n).all(|i| self.lu[i + i * n].usable()) {
            Ok(())
        } else {
            Err(Singular)
        }
    }

    fn solve_in_place(&mut self, rhs: &mut [T]) {
        let n = self.n;
        let lu = MatRef::from_column_major_slice(&self.lu, n, n);
        let perm = PermRef::new_checked(&self.perm, &self.perm_inv, n);
        let rhs = MatMut::from_column_major_slice_mut(rhs, n, 1);
        let stack = MemStack::new(&mut self.scratch);
        solve::solve_in_place(lu, lu, perm, rhs, Par::Seq, stack);
    }
}

/// Where the Jacobian's values come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Source {
    /// [`OdeSystem::sparse_jacobian`].
    SparseAnalytic,
    /// [`OdeSystem::jacobian`] (dense).
    DenseAnalytic,
    /// Column-coloured differences on the declared pattern.
    Coloured,
    /// Dense forward differences, one evaluation per column.
    DenseDifferences,
}

fn source_of<S: OdeSystem + ?Sized>(system: &S, has_pattern: bool, dense: bool) -> Source {
    match (
        has_pattern && system.has_sparse_jacobian(),
        system.has_jacobian(),
        has_pattern,
    ) {
        (true, _, _) => Source::SparseAnalytic,
        (false, true, _) if dense => Source::DenseAnalytic,
        (false, _, true) => Source::Coloured,
        _ => Source::DenseDifferences,
    }
}

/// The dense path: the Jacobian column-major in `jac`, the matrices dense.
#[derive(Clone)]
struct Dense {
    n: usize,
    source: Source,
    jac: Vec<f64>,
    real: DenseLu<f64>,
    /// Only when the complex matrix was asked for.
    complex: Option<DenseLu<c64>>,
    rhs_c: Vec<c64>,
    fd: FiniteDifferenceJacobian,
    /// The pattern, its values and the coloured differences, when declared.
    pattern: Option<(SparsityPattern, Vec<f64>, ColouredDifferenceJacobian)>,
}

/// The sparse path on the union of the Jacobian's pattern with the diagonal.
struct Sparse {
    n: usize,
    source: Source,
    /// The key the symbolic analysis was done for.
    key: u64,
    pattern: SparsityPattern,
    values: Vec<f64>,
    coloured: Option<ColouredDifferenceJacobian>,
    /// The union pattern, CSC.
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// Position of each Jacobian entry in the union, and of each diagonal entry.
    jac_to_union: Vec<usize>,
    diag: Vec<usize>,
    symbolic: SymbolicLu<usize>,
    real_values: Vec<f64>,
    complex_values: Vec<c64>,
    real_lu: NumericLu<usize, f64>,
    complex_lu: NumericLu<usize, c64>,
    /// Whether the complex matrix was asked for.
    with_complex: bool,
    real_factorised: bool,
    complex_factorised: bool,
    /// faer's scratch space, and its size (to give a clone its own).
    scratch: MemBuffer,
    scratch_req: StackReq,
    rhs_c: Vec<c64>,
    /// A vector for the probe solve after each factorisation (`n`, or `2 n`
    /// with the complex matrix).
    probe: Vec<f64>,
}

impl Clone for Sparse {
    fn clone(&self) -> Self {
        Self {
            n: self.n,
            source: self.source,
            key: self.key,
            pattern: self.pattern.clone(),
            values: self.values.clone(),
            coloured: self.coloured.clone(),
            col_ptr: self.col_ptr.clone(),
            row_idx: self.row_idx.clone(),
            jac_to_union: self.jac_to_union.clone(),
            diag: self.diag.clone(),
            symbolic: self.symbolic.clone(),
            real_values: self.real_values.clone(),
            complex_values: self.complex_values.clone(),
            real_lu: self.real_lu.clone(),
            complex_lu: self.complex_lu.clone(),
            with_complex: self.with_complex,
            real_factorised: self.real_factorised,
            complex_factorised: self.complex_factorised,
            scratch: MemBuffer::new(self.scratch_req),
            scratch_req: self.scratch_req,
            rhs_c: self.rhs_c.clone(),
            probe: self.probe.clone(),
        }
    }
}

/// Why the linear algebra could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetupError {
    /// The pattern does not fit the system (the reason).
    #[error("Jacobian pattern: {0}")]
    Pattern(String),
    /// faer's symbolic analysis failed (its message).
    #[error("symbolic analysis of the Jacobian pattern failed: {0}")]
    Analysis(String),
}

/// faer's numeric sparse LU into `lu`, for the symbolic analysis
/// `symbolic`, of the `n x n` matrix with `values` on the union pattern
/// (`col_ptr`, `row_idx`, CSC): the step the real and the complex
/// iteration matrices share.
fn factorise_numeric<T: ComplexField>(
    symbolic: &SymbolicLu<usize>,
    lu: &mut NumericLu<usize, T>,
    (n, col_ptr, row_idx): (usize, &[usize], &[usize]),
    values: &[T],
    scratch: &mut MemBuffer,
) -> Result<(), Singular> {
    let sym = SymbolicSparseColMatRef::new_checked(n, n, col_ptr, None, row_idx);
    let stack = MemStack::new(scratch);
    symbolic
        .factorize_numeric_lu(
            lu,
            SparseColMatRef::new(sym, values),
            Par::Seq,
            stack,
            Default::default(),
        )
        .map_err(|_| Singular)?;
    Ok(())
}

impl Sparse {
    fn new<S: OdeSystem + ?Sized>(
        system: &S,
        key: u64,
        pattern: SparsityPattern,
        with_complex: bool,
    ) -> Result<Self, SetupError> {
        let n = pattern.dim();
        if n != system.dim() {
            return Err(SetupError::Pattern(format!(
                "pattern of dimension {n} for a system of dimension {}",
                system.dim()
            )));
        }
        let source = source_of(system, true, false);
        // Union with the diagonal, column by column (rows stay increasing).
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(pattern.nnz() + n);
        let mut jac_to_union = vec![0usize; pattern.nnz()];
        let mut diag = vec![0usize; n];
        col_ptr.push(0);
        for j in 0..n {
            let (a, b) = (pattern.col_starts()[j], pattern.col_starts()[j + 1]);
            let mut diag_done = false;
            for k in a..b {
                let r = pattern.row_indices()[k];
                if !diag_done && r > j {
                    diag[j] = row_idx.len();
                    row_idx.push(j);
                    diag_done = true;
                }
                if r == j {
                    diag[j] = row_idx.len();
                    diag_done = true;
                }
                jac_to_union[k] = row_idx.len();
                row_idx.push(r);
            }
            if !diag_done {
                diag[j] = row_idx.len();
                row_idx.push(j);
            }
            col_ptr.push(row_idx.len());
        }
        let symbolic_matrix = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic = factorize_symbolic_lu(symbolic_matrix, LuSymbolicParams::default())
            .map_err(|e| SetupError::Analysis(format!("{e:?}")))?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.factorize_numeric_lu_scratch::<c64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
            symbolic.solve_in_place_scratch::<c64>(1, Par::Seq),
        ]);
        let nnz_union = row_idx.len();
        let coloured =
            (source == Source::Coloured).then(|| ColouredDifferenceJacobian::new(&pattern));
        Ok(Self {
            n,
            source,
            key,
            values: vec![0.0; pattern.nnz()],
            pattern,
            coloured,
            col_ptr,
            row_idx,
            jac_to_union,
            diag,
            symbolic,
            real_values: vec![0.0; nnz_union],
            complex_values: vec![c64::new(0.0, 0.0); if with_complex { nnz_union } else { 0 }],
            real_lu: NumericLu::new(),
            complex_lu: NumericLu::new(),
            with_complex,
            real_factorised: false,
            complex_factorised: false,
            scratch: MemBuffer::new(req),
            scratch_req: req,
            rhs_c: vec![c64::new(0.0, 0.0); if with_complex { n } else { 0 }],
            probe: vec![0.0; if with_complex { 2 * n } else { n }],
        })
    }

    /// `shift I + scale J` into the real values, factorised.
    fn factorise_real(&mut self, shift: f64, scale: f64) -> Result<(), Singular> {
        self.real_factorised = false;
        self.real_values.iter_mut().for_each(|v| *v = 0.0);
        for (k, &u) in self.jac_to_union.iter().enumerate() {
            self.real_values[u] = scale * self.values[k];
        }
        for &d in &self.diag {
            self.real_values[d] += shift;
        }
        if self.real_values.iter().any(|v| !v.is_finite()) {
            return Err(Singular);
        }
        let n = self.n;
        factorise_numeric(
            &self.symbolic,
            &mut self.real_lu,
            (n, &self.col_ptr, &self.row_idx),
            &self.real_values,
            &mut self.scratch,
        )?;
        self.real_factorised = true;
        if !self.probe_is_finite(n, Self::solve_real) {
            self.real_factorised = false;
            return Err(Singular);
        }
        Ok(())
    }

    /// `(alpha + i beta) I - J` into the complex values, factorised.
    fn factorise_complex(&mut self, alpha: f64, beta: f64) -> Result<(), Singular> {
        self.complex_factorised = false;
        if !self.with_complex {
            return Err(Singular);
        }
        self.complex_values
            .iter_mut()
            .for_each(|v| *v = c64::new(0.0, 0.0));
        for (k, &u) in self.jac_to_union.iter().enumerate() {
            self.complex_values[u] = c64::new(-self.values[k], 0.0);
        }
        for &d in &self.diag {
            self.complex_values[d] += c64::new(alpha, beta);
        }
        if self
            .complex_values
            .iter()
            .any(|v| !(v.re.is_finite() && v.im.is_finite()))
        {
            return Err(Singular);
        }
        let n = self.n;
        factorise_numeric(
            &self.symbolic,
            &mut self.complex_lu,
            (n, &self.col_ptr, &self.row_idx),
            &self.complex_values,
            &mut self.scratch,
        )?;
        self.complex_factorised = true;
        // The probe holds the real and the imaginary parts.
        let solve = |this: &mut Self, probe: &mut [f64]| {
            let (re, im) = probe.split_at_mut(n);
            this.solve_complex(re, im);
        };
        if !self.probe_is_finite(2 * n, solve) {
            self.complex_factorised = false;
            return Err(Singular);
        }
        Ok(())
    }

    /// Whether a solve with the matrix just factorised keeps a vector of
    /// `len` ones finite (`solve` is the real solve, or the complex one on
    /// the real and imaginary halves). faer's sparse LU does not report a
    /// zero pivot: this probe shows it as a non-finite result (one solve, a
    /// fraction of the factorisation's cost).
    fn probe_is_finite(&mut self, len: usize, solve: impl FnOnce(&mut Self, &mut [f64])) -> bool {
        let mut probe = std::mem::take(&mut self.probe);
        probe.clear();
        probe.resize(len, 1.0);
        solve(self, &mut probe);
        let finite = probe.iter().all(|v| v.is_finite());
        self.probe = probe;
        finite
    }

    fn solve_real(&mut self, v: &mut [f64]) {
        if !self.real_factorised {
            return;
        }
        let lu = LuRef::new_unchecked(&self.symbolic, &self.real_lu);
        let stack = MemStack::new(&mut self.scratch);
        lu.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(v, self.n, 1),
            Par::Seq,
            stack,
        );
    }

    fn solve_complex(&mut self, re: &mut [f64], im: &mut [f64]) {
        if !self.complex_factorised {
            return;
        }
        for ((c, r), i) in self.rhs_c.iter_mut().zip(re.iter()).zip(im.iter()) {
            *c = c64::new(*r, *i);
        }
        let lu = LuRef::new_unchecked(&self.symbolic, &self.complex_lu);
        let stack = MemStack::new(&mut self.scratch);
        lu.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut self.rhs_c, self.n, 1),
            Par::Seq,
            stack,
        );
        for ((c, r), i) in self.rhs_c.iter().zip(re.iter_mut()).zip(im.iter_mut()) {
            *r = c.re;
            *i = c.im;
        }
    }
}

impl Dense {
    fn new<S: OdeSystem + ?Sized>(
        system: &S,
        pattern: Option<SparsityPattern>,
        with_complex: bool,
    ) -> Self {
        let n = system.dim();
        let source = source_of(system, pattern.is_some(), true);
        let pattern = pattern.map(|p| {
            let values = vec![0.0; p.nnz()];
            let coloured = ColouredDifferenceJacobian::new(&p);
            (p, values, coloured)
        });
        Self {
            n,
            source,
            jac: vec![0.0; n * n],
            real: DenseLu::new(n),
            complex: with_complex.then(|| DenseLu::new(n)),
            rhs_c: vec![c64::new(0.0, 0.0); if with_complex { n } else { 0 }],
            fd: FiniteDifferenceJacobian::new(n),
            pattern,
        }
    }

    /// `shift I + scale J`, factorised in place.
    fn factorise_real(&mut self, shift: f64, scale: f64) -> Result<(), Singular> {
        let n = self.n;
        let mut finite = true;
        for (r, j) in self.real.lu.iter_mut().zip(&self.jac) {
            *r = scale * j;
            finite &= r.is_finite();
        }
        if !finite {
            return Err(Singular);
        }
        for i in 0..n {
            self.real.lu[i + i * n] += shift;
        }
        self.real.factorise()
    }

    /// `(alpha + i beta) I - J`, factorised in place.
    fn factorise_complex(&mut self, alpha: f64, beta: f64) -> Result<(), Singular> {
        let n = self.n;
        let Some(complex) = self.complex.as_mut() else {
            return Err(Singular);
        };
        let mut finite = true;
        for (c, j) in complex.lu.iter_mut().zip(&self.jac) {
            *c = c64::new(-j, 0.0);
            finite &= j.is_finite();
        }
        if !finite {
            return Err(Singular);
        }
        for i in 0..n {
            complex.lu[i + i * n] += c64::new(alpha, beta);
        }
        complex.factorise()
    }

    fn solve_complex(&mut self, re: &mut [f64], im: &mut [f64]) {
        for ((c, r), i) in self.rhs_c.iter_mut().zip(re.iter()).zip(im.iter()) {
            *c = c64::new(*r, *i);
        }
        let Some(complex) = self.complex.as_mut() else {
            return;
        };
        complex.solve_in_place(&mut self.rhs_c);
        for ((c, r), i) in self.rhs_c.iter().zip(re.iter_mut()).zip(im.iter_mut()) {
            *r = c.re;
            *i = c.im;
        }
    }
}

/// Where a Jacobian is evaluated: the time \[s\], the branch of a
/// discontinuous right-hand side there, the state, and `f(t, y)` (used by
/// difference Jacobians; analytic ones ignore it).
#[derive(Debug, Clone, Copy)]
pub struct JacobianPoint<'a> {
    /// Branch of the right-hand side at `t`.
    pub branch: Branch,
    /// Time \[s\].
    pub t: f64,
    /// State.
    pub y: &'a [f64],
    /// `f(t, y)`.
    pub f: &'a [f64],
}

/// Which linear algebra an implicit integrator uses for its iteration
/// matrices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum LinearSolver {
    /// Sparse LU when the system declares a Jacobian pattern and has more
    /// than [`SPARSE_FROM_DIM`] states, dense LU
    /// otherwise (the default).
    #[default]
    Auto,
    /// Dense LU whatever the system declares (refused above
    /// [`DENSE_MAX_DIM`] states).
    Dense,
    /// Sparse LU on the declared pattern (refused for a system without one).
    /// The Jacobian comes from the system's sparse Jacobian, or else from
    /// differences coloured by the pattern; a dense analytic Jacobian is not
    /// gathered (its `n x n` buffer is what this path avoids).
    Sparse,
}

/// The iteration matrices of one integrator run, dense or sparse, with the
/// Jacobian they are built from.
#[derive(Clone)]
pub struct IterationMatrices {
    inner: Inner,
}

#[derive(Clone)]
enum Inner {
    Dense(Box<Dense>),
    /// Sparse LU, and the symbolic analyses done so far.
    Sparse(Box<Sparse>, u64),
}

impl std::fmt::Debug for IterationMatrices {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.inner {
            Inner::Dense(d) => f
                .debug_struct("Dense")
                .field("n", &d.n)
                .field("source", &d.source)
                .finish_non_exhaustive(),
            Inner::Sparse(s, _) => f
                .debug_struct("Sparse")
                .field("n", &s.n)
                .field("nnz", &s.pattern.nnz())
                .field("key", &s.key)
                .field("source", &s.source)
                .finish_non_exhaustive(),
        }
    }
}

/// What [`IterationMatrices::build`] was asked for and could not do.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuildError {
    /// Dense refused: dimension above [`DENSE_MAX_DIM`].
    #[error("dense linear algebra refused above {DENSE_MAX_DIM} states (use the sparse path)")]
    DenseTooLarge,
    /// Sparse asked for without a pattern.
    #[error("sparse linear algebra needs a Jacobian pattern, and the system declares none")]
    NoPattern,
    /// The pattern does not fit, or its analysis failed.
    #[error(transparent)]
    Setup(SetupError),
}

impl SetupError {
    /// The integrator error for a pattern read at time `t` \[s\].
    #[must_use]
    pub fn into_ode_error(self, t: f64) -> OdeError {
        match self {
            Self::Pattern(reason) => OdeError::InvalidPattern { t, reason },
            Self::Analysis(reason) => OdeError::InvalidPattern {
                t,
                reason: format!("sparse symbolic analysis failed: {reason}"),
            },
        }
    }
}

impl BuildError {
    /// The integrator error for integrator `method` on a system of `dim`
    /// states, set up at time `t` \[s\].
    #[must_use]
    pub fn into_ode_error(self, method: &'static str, dim: usize, t: f64) -> OdeError {
        match self {
            Self::DenseTooLarge => OdeError::DenseTooLarge {
                method,
                dim,
                limit: DENSE_MAX_DIM,
            },
            Self::NoPattern => OdeError::InvalidPattern {
                t,
                reason: "the sparse linear solver was chosen but the system declares no \
                         Jacobian pattern"
                    .to_string(),
            },
            Self::Setup(s) => s.into_ode_error(t),
        }
    }
}

impl IterationMatrices {
    /// Chooses and allocates the linear algebra for `system` at time `t`
    /// \[s\]: the real matrix always, the complex one when `with_complex`.
    ///
    /// # Errors
    /// [`BuildError`] when the choice cannot be honoured.
    pub fn build<S: OdeSystem + ?Sized>(
        system: &S,
        choice: LinearSolver,
        with_complex: bool,
        t: f64,
    ) -> Result<Self, BuildError> {
        let n = system.dim();
        let key = system.jacobian_pattern_key(t);
        let pattern = system.jacobian_pattern(t);
        let sparse = match (choice, &pattern) {
            (LinearSolver::Sparse, None) => return Err(BuildError::NoPattern),
            (LinearSolver::Sparse, Some(_)) => true,
            (LinearSolver::Dense, _) | (LinearSolver::Auto, None) => false,
            (LinearSolver::Auto, Some(_)) => n > SPARSE_FROM_DIM,
        };
        match (sparse, pattern) {
            (true, Some(p)) => Sparse::new(system, key, p, with_complex)
                .map(|s| Self {
                    inner: Inner::Sparse(Box::new(s), 1),
                })
                .map_err(BuildError::Setup),
            (_, pattern) => {
                if n > DENSE_MAX_DIM {
                    return Err(BuildError::DenseTooLarge);
                }
                if let Some(p) = &pattern
                    && p.dim() != n
                {
                    return Err(BuildError::Setup(SetupError::Pattern(format!(
                        "pattern of dimension {} for a system of dimension {n}",
                        p.dim()
                    ))));
                }
                Ok(Self {
                    inner: Inner::Dense(Box::new(Dense::new(system, pattern, with_complex))),
                })
            }
        }
    }

    /// Whether this is the sparse path.
    #[must_use]
    pub fn is_sparse(&self) -> bool {
        matches!(self.inner, Inner::Sparse(..))
    }

    /// Symbolic analyses of a sparse pattern done so far (0 on the dense path).
    #[must_use]
    pub fn analyses(&self) -> u64 {
        match &self.inner {
            Inner::Dense(_) => 0,
            Inner::Sparse(_, count) => *count,
        }
    }

    /// Re-analyses the sparse pattern if the system's key at `t` \[s\]
    /// changed. Returns whether it did.
    ///
    /// # Errors
    /// [`SetupError`] when the new pattern does not fit or cannot be analysed.
    pub fn refresh_pattern<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        t: f64,
    ) -> Result<bool, SetupError> {
        let Inner::Sparse(s, count) = &mut self.inner else {
            return Ok(false);
        };
        let key = system.jacobian_pattern_key(t);
        if key == s.key {
            return Ok(false);
        }
        let Some(pattern) = system.jacobian_pattern(t) else {
            return Err(SetupError::Pattern(format!(
                "pattern key changed to {key} but the system returned no pattern"
            )));
        };
        let with_complex = s.with_complex;
        **s = Sparse::new(system, key, pattern, with_complex)?;
        *count += 1;
        Ok(true)
    }

    /// Whether [`evaluate_jacobian`](Self::evaluate_jacobian) reads `f0`
    /// (it differences the right-hand side): a caller that has no exact
    /// `f(t, y)` at hand evaluates one only then.
    #[must_use]
    pub fn needs_rhs_for_jacobian(&self) -> bool {
        let source = match &self.inner {
            Inner::Dense(d) => d.source,
            Inner::Sparse(s, _) => s.source,
        };
        matches!(source, Source::Coloured | Source::DenseDifferences)
    }

    /// Evaluates the Jacobian at `at` (differences are taken on its
    /// branch; analytic Jacobians have none), counting the work in `stats`;
    /// `weights` are the error weights that scale the difference
    /// increments.
    ///
    /// # Errors
    /// The system's [`RhsError`], or [`RhsError::NonFinite`] for a
    /// non-finite entry.
    pub fn evaluate_jacobian<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        stats: &mut Statistics,
        at: JacobianPoint<'_>,
        weights: &[f64],
    ) -> Result<(), RhsError> {
        let JacobianPoint {
            branch,
            t,
            y,
            f: f0,
        } = at;
        stats.jacobian_evaluations += 1;
        match &mut self.inner {
            Inner::Dense(d) => {
                match (d.source, &mut d.pattern) {
                    (Source::SparseAnalytic, Some((p, values, _))) => {
                        system.sparse_jacobian(t, y, values)?;
                        p.scatter_dense(values, &mut d.jac);
                    }
                    (Source::Coloured, Some((p, values, coloured))) => {
                        stats.jacobian_rhs_evaluations +=
                            coloured.compute(system, p, branch, t, y, f0, weights, values)?;
                        p.scatter_dense(values, &mut d.jac);
                    }
                    (Source::DenseAnalytic, _) => system.jacobian(t, y, &mut d.jac)?,
                    _ => {
                        stats.jacobian_rhs_evaluations +=
                            d.fd.compute(system, branch, t, y, f0, weights, &mut d.jac)?;
                    }
                }
                if let Some(index) = d.jac.iter().position(|v| !v.is_finite()) {
                    return Err(RhsError::NonFinite { index });
                }
            }
            Inner::Sparse(s, _) => {
                match (s.source, &mut s.coloured) {
                    (Source::Coloured, Some(coloured)) => {
                        stats.jacobian_rhs_evaluations += coloured.compute(
                            system,
                            &s.pattern,
                            branch,
                            t,
                            y,
                            f0,
                            weights,
                            &mut s.values,
                        )?;
                    }
                    _ => system.sparse_jacobian(t, y, &mut s.values)?,
                }
                if let Some(index) = s.values.iter().position(|v| !v.is_finite()) {
                    return Err(RhsError::NonFinite { index });
                }
            }
        }
        Ok(())
    }

    /// Factorises the real matrix `shift I + scale J` (implicit Euler:
    /// `shift = 1`, `scale = -h`; Radau IIA's `E1`: `gamma/h`, `-1`).
    ///
    /// # Errors
    /// [`Singular`] for a zero or non-finite pivot or entry; the real
    /// matrix is then unusable until the next successful factorisation.
    pub fn factorise_real(&mut self, shift: f64, scale: f64) -> Result<(), Singular> {
        match &mut self.inner {
            Inner::Dense(d) => d.factorise_real(shift, scale),
            Inner::Sparse(s, _) => s.factorise_real(shift, scale),
        }
    }

    /// Factorises the complex matrix `(alpha + i beta) I - J` (Radau IIA's
    /// `E2`).
    ///
    /// # Errors
    /// [`Singular`] for a zero or non-finite pivot or entry, or when the
    /// matrices were built without the complex one.
    pub fn factorise_complex(&mut self, alpha: f64, beta: f64) -> Result<(), Singular> {
        match &mut self.inner {
            Inner::Dense(d) => d.factorise_complex(alpha, beta),
            Inner::Sparse(s, _) => s.factorise_complex(alpha, beta),
        }
    }

    /// Overwrites `v` with the real matrix's inverse times `v` (unchanged
    /// when there is no valid factorisation).
    pub fn solve_real(&mut self, v: &mut [f64]) {
        match &mut self.inner {
            Inner::Dense(d) => d.real.solve_in_place(v),
            Inner::Sparse(s, _) => s.solve_real(v),
        }
    }

    /// Overwrites `(re, im)` with the complex matrix's inverse times
    /// `re + i im` (unchanged when there is no valid factorisation).
    pub fn solve_complex(&mut self, re: &mut [f64], im: &mut [f64]) {
        match &mut self.inner {
            Inner::Dense(d) => d.solve_complex(re, im),
            Inner::Sparse(s, _) => s.solve_complex(re, im),
        }
    }
}
