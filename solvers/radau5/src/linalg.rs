//! The two iteration matrices of Radau IIA and their LU factorisations on
//! faer: the real `E1 = (gamma/h) I - J` and the complex
//! `E2 = ((alpha + i beta)/h) I - J`, dense (in place, workspace allocated
//! once) or sparse (symbolic analysis once per pattern key, numeric
//! refactorisation at each change of `h` or `J`).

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
use faer::{Conj, MatMut, MatRef, Par, c64};
use railwear_ode::{
    Branch, ColouredDifferenceJacobian, FiniteDifferenceJacobian, OdeSystem, RhsError,
    SparsityPattern, Statistics,
};

/// An iteration matrix could not be factorised: a zero or non-finite pivot,
/// or a non-finite entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Singular;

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

/// The dense path: the Jacobian column-major in `jac`, both matrices dense.
pub(crate) struct Dense {
    n: usize,
    source: Source,
    jac: Vec<f64>,
    real: DenseLu<f64>,
    complex: DenseLu<c64>,
    rhs_c: Vec<c64>,
    fd: FiniteDifferenceJacobian,
    /// The pattern, its values and the coloured differences, when declared.
    pattern: Option<(SparsityPattern, Vec<f64>, ColouredDifferenceJacobian)>,
}

/// The sparse path on the union of the Jacobian's pattern with the diagonal.
pub(crate) struct Sparse {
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
    factorised: bool,
    scratch: MemBuffer,
    rhs_c: Vec<c64>,
}

/// Why the linear algebra could not be set up.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum SetupError {
    /// The pattern does not fit the system.
    Pattern(String),
    /// faer's symbolic analysis failed.
    Analysis(String),
}

impl Sparse {
    fn new<S: OdeSystem + ?Sized>(
        system: &S,
        key: u64,
        pattern: SparsityPattern,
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
            complex_values: vec![c64::new(0.0, 0.0); nnz_union],
            real_lu: NumericLu::new(),
            complex_lu: NumericLu::new(),
            factorised: false,
            scratch: MemBuffer::new(req),
            rhs_c: vec![c64::new(0.0, 0.0); n],
        })
    }

    fn factorise(&mut self, fac1: f64, alphn: f64, betan: f64) -> Result<(), Singular> {
        self.factorised = false;
        self.real_values.iter_mut().for_each(|v| *v = 0.0);
        for (k, &u) in self.jac_to_union.iter().enumerate() {
            self.real_values[u] = -self.values[k];
        }
        for (c, r) in self.complex_values.iter_mut().zip(&self.real_values) {
            *c = c64::new(*r, 0.0);
        }
        for &d in &self.diag {
            self.real_values[d] += fac1;
            self.complex_values[d] += c64::new(alphn, betan);
        }
        if self.real_values.iter().any(|v| !v.is_finite()) {
            return Err(Singular);
        }
        let n = self.n;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let stack = MemStack::new(&mut self.scratch);
        self.symbolic
            .factorize_numeric_lu(
                &mut self.real_lu,
                SparseColMatRef::new(sym, &self.real_values),
                Par::Seq,
                stack,
                Default::default(),
            )
            .map_err(|_| Singular)?;
        let stack = MemStack::new(&mut self.scratch);
        self.symbolic
            .factorize_numeric_lu(
                &mut self.complex_lu,
                SparseColMatRef::new(sym, &self.complex_values),
                Par::Seq,
                stack,
                Default::default(),
            )
            .map_err(|_| Singular)?;
        self.factorised = true;
        Ok(())
    }

    fn solve_real(&mut self, v: &mut [f64]) {
        if !self.factorised {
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
        if !self.factorised {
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
    fn new<S: OdeSystem + ?Sized>(system: &S, pattern: Option<SparsityPattern>) -> Self {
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
            complex: DenseLu::new(n),
            rhs_c: vec![c64::new(0.0, 0.0); n],
            fd: FiniteDifferenceJacobian::new(n),
            pattern,
        }
    }

    fn factorise(&mut self, fac1: f64, alphn: f64, betan: f64) -> Result<(), Singular> {
        let n = self.n;
        let mut finite = true;
        for ((r, c), j) in self
            .real
            .lu
            .iter_mut()
            .zip(&mut self.complex.lu)
            .zip(&self.jac)
        {
            *r = -j;
            *c = c64::new(-j, 0.0);
            finite &= j.is_finite();
        }
        if !finite {
            return Err(Singular);
        }
        for i in 0..n {
            self.real.lu[i + i * n] += fac1;
            self.complex.lu[i + i * n] += c64::new(alphn, betan);
        }
        self.real.factorise()?;
        self.complex.factorise()
    }

    fn solve_complex(&mut self, re: &mut [f64], im: &mut [f64]) {
        for ((c, r), i) in self.rhs_c.iter_mut().zip(re.iter()).zip(im.iter()) {
            *c = c64::new(*r, *i);
        }
        self.complex.solve_in_place(&mut self.rhs_c);
        for ((c, r), i) in self.rhs_c.iter().zip(re.iter_mut()).zip(im.iter_mut()) {
            *r = c.re;
            *i = c.im;
        }
    }
}

/// Which linear algebra a [`Radau5`](crate::Radau5) uses for its iteration
/// matrices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum LinearSolver {
    /// Sparse LU when the system declares a Jacobian pattern and has more
    /// than [`SPARSE_FROM_DIM`](crate::SPARSE_FROM_DIM) states, dense LU
    /// otherwise (the default).
    #[default]
    Auto,
    /// Dense LU whatever the system declares (refused above
    /// [`DENSE_MAX_DIM`](crate::DENSE_MAX_DIM) states).
    Dense,
    /// Sparse LU on the declared pattern (refused for a system without one).
    Sparse,
}

/// The iteration matrices, dense or sparse.
pub(crate) enum Linear {
    Dense(Box<Dense>),
    Sparse(Box<Sparse>, u64),
}

impl std::fmt::Debug for Linear {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Dense(d) => f
                .debug_struct("Dense")
                .field("n", &d.n)
                .field("source", &d.source)
                .finish_non_exhaustive(),
            Self::Sparse(s, _) => f
                .debug_struct("Sparse")
                .field("n", &s.n)
                .field("nnz", &s.pattern.nnz())
                .field("key", &s.key)
                .field("source", &s.source)
                .finish_non_exhaustive(),
        }
    }
}

/// What `Linear::build` was asked for and could not do.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum BuildError {
    /// Dense refused: dimension above the limit.
    DenseTooLarge,
    /// Sparse asked for without a pattern.
    NoPattern,
    Setup(SetupError),
}

impl Linear {
    /// Chooses and allocates the linear algebra for `system` at time `t`.
    pub(crate) fn build<S: OdeSystem + ?Sized>(
        system: &S,
        choice: LinearSolver,
        t: f64,
    ) -> Result<Self, BuildError> {
        let n = system.dim();
        let key = system.jacobian_pattern_key(t);
        let pattern = system.jacobian_pattern(t);
        let sparse = match (choice, &pattern) {
            (LinearSolver::Sparse, None) => return Err(BuildError::NoPattern),
            (LinearSolver::Sparse, Some(_)) => true,
            (LinearSolver::Dense, _) | (LinearSolver::Auto, None) => false,
            (LinearSolver::Auto, Some(_)) => n > crate::SPARSE_FROM_DIM,
        };
        match (sparse, pattern) {
            (true, Some(p)) => Sparse::new(system, key, p)
                .map(|s| Self::Sparse(Box::new(s), 1))
                .map_err(BuildError::Setup),
            (_, pattern) => {
                if n > crate::DENSE_MAX_DIM {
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
                Ok(Self::Dense(Box::new(Dense::new(system, pattern))))
            }
        }
    }

    /// Whether this is the sparse path.
    pub(crate) fn is_sparse(&self) -> bool {
        matches!(self, Self::Sparse(..))
    }

    /// Symbolic analyses of a sparse pattern done so far (0 on the dense path).
    pub(crate) fn analyses(&self) -> u64 {
        match self {
            Self::Dense(_) => 0,
            Self::Sparse(_, count) => *count,
        }
    }

    /// Re-analyses the sparse pattern if the system's key at `t` changed.
    /// Returns whether it did.
    pub(crate) fn refresh_pattern<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        t: f64,
    ) -> Result<bool, SetupError> {
        let Self::Sparse(s, count) = self else {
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
        **s = Sparse::new(system, key, pattern)?;
        *count += 1;
        Ok(true)
    }

    /// Evaluates the Jacobian at `(t, y)` with `f0 = f(t, y)` known on the
    /// right branch, counting the work in `stats`.
    pub(crate) fn evaluate_jacobian<S: OdeSystem + ?Sized>(
        &mut self,
        system: &S,
        stats: &mut Statistics,
        t: f64,
        y: &[f64],
        f0: &[f64],
        weights: &[f64],
    ) -> Result<(), RhsError> {
        stats.jacobian_evaluations += 1;
        let branch = Branch::Right;
        match self {
            Self::Dense(d) => {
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
            Self::Sparse(s, _) => {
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

    /// Factorises `E1 = fac1 I - J` and `E2 = (alphn + i betan) I - J`.
    pub(crate) fn factorise(&mut self, fac1: f64, alphn: f64, betan: f64) -> Result<(), Singular> {
        match self {
            Self::Dense(d) => d.factorise(fac1, alphn, betan),
            Self::Sparse(s, _) => s.factorise(fac1, alphn, betan),
        }
    }

    /// Overwrites `v` with `E1^-1 v`.
    pub(crate) fn solve_real(&mut self, v: &mut [f64]) {
        match self {
            Self::Dense(d) => d.real.solve_in_place(v),
            Self::Sparse(s, _) => s.solve_real(v),
        }
    }

    /// Overwrites `(re, im)` with `E2^-1 (re + i im)`.
    pub(crate) fn solve_complex(&mut self, re: &mut [f64], im: &mut [f64]) {
        match self {
            Self::Dense(d) => d.solve_complex(re, im),
            Self::Sparse(s, _) => s.solve_complex(re, im),
        }
    }
}
