//! Sparse Jacobians: the pattern a system declares and the values it fills.
//!
//! A large system (the flexible track: thousands of states, a few dozen
//! non-zeros per row) declares which entries of `df/dy` can be non-zero as a
//! [`SparsityPattern`] in compressed sparse column (CSC) form, and fills the
//! values in that order ([`OdeSystem::sparse_jacobian`](crate::OdeSystem::sparse_jacobian)).
//! A sparse direct solver analyses the pattern once (ordering and symbolic
//! factorisation) and refactorises numerically as the values change.
//!
//! The pattern may change at known times (a wheel crossing a node couples
//! the wheel to another element's nodes). The system says which pattern is
//! in force with a cheap key,
//! [`OdeSystem::jacobian_pattern_key`](crate::OdeSystem::jacobian_pattern_key);
//! an integrator re-reads the pattern and re-analyses only when the key
//! changes. Such changes happen only at declared stop times, where every
//! method restarts anyway.

use thiserror::Error;

/// Why a [`SparsityPattern`] could not be built.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum PatternError {
    /// `col_starts` must have `dim + 1` entries, start at 0 and end at the
    /// number of row indices.
    #[error("column starts: expected {expected} entries from 0 to {nnz}, got {got} entries")]
    ColumnStarts {
        /// `dim + 1`.
        expected: usize,
        /// Number of row indices.
        nnz: usize,
        /// Entries given.
        got: usize,
    },
    /// Column starts must not decrease.
    #[error("column starts decrease at column {column}")]
    Decreasing {
        /// First column whose start is below its predecessor's.
        column: usize,
    },
    /// A row index is outside `0..dim`.
    #[error("row index {row} in column {column} is outside 0..{dim}")]
    RowOutOfRange {
        /// The row index.
        row: usize,
        /// Its column.
        column: usize,
        /// The dimension.
        dim: usize,
    },
    /// Row indices within a column must be strictly increasing (sorted, no duplicates).
    #[error("row indices of column {column} are not strictly increasing")]
    Unsorted {
        /// The column.
        column: usize,
    },
}

/// The non-zero pattern of a square `dim x dim` matrix in compressed sparse
/// column form: the rows of column `j` are
/// `row_indices[col_starts[j]..col_starts[j + 1]]`, strictly increasing.
///
/// Values belonging to the pattern are stored in the same order
/// (`values[k]` is the entry at row `row_indices[k]` of the column that
/// holds position `k`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SparsityPattern {
    dim: usize,
    col_starts: Vec<usize>,
    row_indices: Vec<usize>,
}

impl SparsityPattern {
    /// A pattern from its CSC arrays, checked.
    ///
    /// # Errors
    /// A [`PatternError`] naming the first inconsistency.
    pub fn new(
        dim: usize,
        col_starts: Vec<usize>,
        row_indices: Vec<usize>,
    ) -> Result<Self, PatternError> {
        let nnz = row_indices.len();
        if col_starts.len() != dim + 1
            || col_starts.first() != Some(&0)
            || col_starts.last() != Some(&nnz)
        {
            return Err(PatternError::ColumnStarts {
                expected: dim + 1,
                nnz,
                got: col_starts.len(),
            });
        }
        for column in 0..dim {
            let (start, end) = (col_starts[column], col_starts[column + 1]);
            if end < start {
                return Err(PatternError::Decreasing { column: column + 1 });
            }
            let rows = &row_indices[start..end];
            if let Some(&row) = rows.iter().find(|&&r| r >= dim) {
                return Err(PatternError::RowOutOfRange { row, column, dim });
            }
            if rows.windows(2).any(|w| w[0] >= w[1]) {
                return Err(PatternError::Unsorted { column });
            }
        }
        Ok(Self {
            dim,
            col_starts,
            row_indices,
        })
    }

    /// A pattern from `(row, column)` pairs in any order; duplicates are merged.
    ///
    /// # Errors
    /// [`PatternError::RowOutOfRange`] for a row or column outside `0..dim`.
    pub fn from_entries(dim: usize, entries: &[(usize, usize)]) -> Result<Self, PatternError> {
        if let Some(&(row, column)) = entries.iter().find(|&&(r, c)| r >= dim || c >= dim) {
            return Err(PatternError::RowOutOfRange { row, column, dim });
        }
        let mut sorted: Vec<(usize, usize)> = entries.iter().map(|&(r, c)| (c, r)).collect();
        sorted.sort_unstable();
        sorted.dedup();
        let mut col_starts = vec![0; dim + 1];
        for &(c, _) in &sorted {
            col_starts[c + 1] += 1;
        }
        for j in 0..dim {
            col_starts[j + 1] += col_starts[j];
        }
        let row_indices = sorted.into_iter().map(|(_, r)| r).collect();
        Ok(Self {
            dim,
            col_starts,
            row_indices,
        })
    }

    /// The dense pattern (every entry), for tests and small systems.
    #[must_use]
    pub fn dense(dim: usize) -> Self {
        Self {
            dim,
            col_starts: (0..=dim).map(|j| j * dim).collect(),
            row_indices: (0..dim * dim).map(|k| k % dim).collect(),
        }
    }

    /// Dimension `n` of the square matrix.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of structural non-zeros.
    #[must_use]
    pub fn nnz(&self) -> usize {
        self.row_indices.len()
    }

    /// Start of each column in [`row_indices`](Self::row_indices), `dim + 1` entries.
    #[must_use]
    pub fn col_starts(&self) -> &[usize] {
        &self.col_starts
    }

    /// Row index of every structural non-zero, column by column.
    #[must_use]
    pub fn row_indices(&self) -> &[usize] {
        &self.row_indices
    }

    /// Position of entry `(row, column)` in the value array, if it is in the pattern.
    #[must_use]
    pub fn position(&self, row: usize, column: usize) -> Option<usize> {
        if column >= self.dim {
            return None;
        }
        let (start, end) = (self.col_starts[column], self.col_starts[column + 1]);
        self.row_indices[start..end]
            .binary_search(&row)
            .ok()
            .map(|k| start + k)
    }

    /// Lower and upper bandwidths `(ml, mu)`: every entry `(i, j)` has
    /// `j - mu <= i <= j + ml` (what a band solver needs).
    #[must_use]
    pub fn bandwidths(&self) -> (usize, usize) {
        let mut lower = 0;
        let mut upper = 0;
        for column in 0..self.dim {
            for &row in &self.row_indices[self.col_starts[column]..self.col_starts[column + 1]] {
                if row > column {
                    lower = lower.max(row - column);
                } else {
                    upper = upper.max(column - row);
                }
            }
        }
        (lower, upper)
    }

    /// Scatters pattern-ordered `values` into a dense column-major `n x n`
    /// matrix (zeros elsewhere), the layout of
    /// [`OdeSystem::jacobian`](crate::OdeSystem::jacobian).
    ///
    /// # Panics
    /// Never on a pattern built by this type, if `values` has
    /// [`nnz`](Self::nnz) entries and `dense` has `n * n`; shorter slices are
    /// a caller bug and are cut short instead.
    pub fn scatter_dense(&self, values: &[f64], dense: &mut [f64]) {
        dense.iter_mut().for_each(|v| *v = 0.0);
        let n = self.dim;
        for column in 0..n {
            for k in self.col_starts[column]..self.col_starts[column + 1] {
                if let (Some(&v), Some(slot)) = (
                    values.get(k),
                    dense.get_mut(self.row_indices[k] + column * n),
                ) {
                    *slot = v;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_are_sorted_and_merged() {
        let p = SparsityPattern::from_entries(3, &[(2, 0), (0, 0), (1, 2), (0, 0), (2, 1)])
            .expect("valid");
        assert_eq!(p.col_starts(), [0, 2, 3, 4]);
        assert_eq!(p.row_indices(), [0, 2, 2, 1]);
        assert_eq!(p.position(2, 0), Some(1));
        assert_eq!(p.position(1, 0), None);
        assert_eq!(p.bandwidths(), (2, 1));
    }

    #[test]
    fn inconsistent_arrays_are_refused() {
        assert_eq!(
            SparsityPattern::new(2, vec![0, 1], vec![0]),
            Err(PatternError::ColumnStarts {
                expected: 3,
                nnz: 1,
                got: 2
            })
        );
        assert_eq!(
            SparsityPattern::new(2, vec![0, 2, 2], vec![1, 0]),
            Err(PatternError::Unsorted { column: 0 })
        );
        assert_eq!(
            SparsityPattern::new(2, vec![0, 1, 2], vec![0, 2]),
            Err(PatternError::RowOutOfRange {
                row: 2,
                column: 1,
                dim: 2
            })
        );
        assert!(SparsityPattern::from_entries(2, &[(0, 2)]).is_err());
    }

    #[test]
    fn dense_pattern_scatters_in_column_major_order() {
        let p = SparsityPattern::dense(2);
        let mut dense = [9.0; 4];
        p.scatter_dense(&[1.0, 2.0, 3.0, 4.0], &mut dense);
        assert_eq!(dense, [1.0, 2.0, 3.0, 4.0]);
        let tri = SparsityPattern::from_entries(2, &[(1, 0)]).expect("valid");
        tri.scatter_dense(&[5.0], &mut dense);
        assert_eq!(dense, [0.0, 5.0, 0.0, 0.0]);
    }
}
