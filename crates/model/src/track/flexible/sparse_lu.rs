//! A sparse direct solver over a [`SparsityPattern`]: faer's sparse LU with
//! the symbolic analysis (fill-reducing ordering, elimination structure)
//! done once per pattern and the numeric factorisation repeated as the
//! values change (one per frequency of a receptance sweep, one per Newton
//! matrix of an implicit integrator). Sequential (`Par::Seq`), so results
//! are bit-identical in any thread count.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu::{NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::traits::ComplexField;
use faer::{Conj, MatMut, Par};
use railwear_ode::SparsityPattern;

use crate::error::ModelError;

/// The LU factorisation of a square sparse matrix of fixed pattern, with
/// scalar `T` (`f64` for statics, [`faer::c64`] for the dynamic stiffness).
pub struct SparseLu<T: ComplexField> {
    dim: usize,
    col_starts: Vec<usize>,
    row_indices: Vec<usize>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, T>,
    factor_scratch: MemBuffer,
    solve_scratch: MemBuffer,
    factored: bool,
}

impl<T: ComplexField> std::fmt::Debug for SparseLu<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseLu")
            .field("dim", &self.dim)
            .field("nnz", &self.row_indices.len())
            .field("factored", &self.factored)
            .finish_non_exhaustive()
    }
}

fn solve_error(what: &'static str, reason: impl std::fmt::Display) -> ModelError {
    ModelError::LinearSolve {
        what,
        reason: reason.to_string(),
    }
}

impl<T: ComplexField> SparseLu<T> {
    /// The symbolic analysis of `pattern` (done once; reused by every
    /// [`factor`](Self::factor) with values on the same pattern).
    ///
    /// # Errors
    /// [`ModelError::LinearSolve`] if faer cannot analyse the pattern (out of memory).
    pub fn analyse(pattern: &SparsityPattern) -> Result<Self, ModelError> {
        let dim = pattern.dim();
        let col_starts = pattern.col_starts().to_vec();
        let row_indices = pattern.row_indices().to_vec();
        let symbolic = {
            let sym =
                SymbolicSparseColMatRef::new_checked(dim, dim, &col_starts, None, &row_indices);
            factorize_symbolic_lu(sym, Default::default())
                .map_err(|e| solve_error("symbolic LU analysis", format!("{e:?}")))?
        };
        let factor_scratch = MemBuffer::try_new(
            symbolic.factorize_numeric_lu_scratch::<T>(Par::Seq, Default::default()),
        )
        .map_err(|e| solve_error("LU workspace", format!("{e:?}")))?;
        let solve_scratch = MemBuffer::try_new(symbolic.solve_in_place_scratch::<T>(1, Par::Seq))
            .map_err(|e| solve_error("LU workspace", format!("{e:?}")))?;
        Ok(Self {
            dim,
            col_starts,
            row_indices,
            symbolic,
            numeric: NumericLu::new(),
            factor_scratch,
            solve_scratch,
            factored: false,
        })
    }

    /// Dimension n.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Factorises the matrix whose pattern-ordered values are `values`.
    ///
    /// # Errors
    /// [`ModelError::Length`] for a wrong number of values;
    /// [`ModelError::LinearSolve`] if the matrix is singular.
    pub fn factor(&mut self, values: &[T]) -> Result<(), ModelError> {
        if values.len() != self.row_indices.len() {
            return Err(ModelError::Length {
                what: "sparse matrix values",
                expected: self.row_indices.len(),
                got: values.len(),
            });
        }
        self.factored = false;
        let sym = SymbolicSparseColMatRef::new_checked(
            self.dim,
            self.dim,
            &self.col_starts,
            None,
            &self.row_indices,
        );
        let mat = SparseColMatRef::new(sym, values);
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                mat,
                Par::Seq,
                MemStack::new(&mut self.factor_scratch),
                Default::default(),
            )
            .map_err(|e| solve_error("sparse LU factorisation", e))?;
        self.factored = true;
        Ok(())
    }

    /// Solves `A x = b` in place (`rhs` holds `b` on entry, `x` on return).
    ///
    /// # Errors
    /// [`ModelError::Length`] for a wrong length; [`ModelError::LinearSolve`]
    /// if nothing was factorised, or the solution is not finite (a
    /// numerically singular matrix: faer reports zero pivots that way).
    pub fn solve_in_place(&mut self, rhs: &mut [T]) -> Result<(), ModelError> {
        if rhs.len() != self.dim {
            return Err(ModelError::Length {
                what: "right-hand side",
                expected: self.dim,
                got: rhs.len(),
            });
        }
        if !self.factored {
            return Err(solve_error(
                "sparse LU solve",
                "no successful factorisation",
            ));
        }
        // `factored` guarantees that `numeric` came from `symbolic`.
        let lu = faer::sparse::linalg::lu::LuRef::new_unchecked(&self.symbolic, &self.numeric);
        lu.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, self.dim, 1),
            Par::Seq,
            MemStack::new(&mut self.solve_scratch),
        );
        if rhs.iter().all(faer::traits::math_utils::is_finite) {
            Ok(())
        } else {
            Err(solve_error(
                "sparse LU solve",
                "the matrix is singular (a solution entry is not finite)",
            ))
        }
    }
}
