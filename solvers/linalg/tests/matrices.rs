//! The iteration matrices against dense arithmetic written out here: the
//! real `s I + c J` and complex `(alpha + i beta) I - J` solves on the dense
//! and the sparse path, the Jacobian's sources (analytic dense, analytic
//! sparse, coloured and plain differences), singular and non-finite
//! matrices, and the pattern's re-analysis.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_linalg::{IterationMatrices, JacobianPoint, LinearSolver};
use railwear_ode::{Branch, OdeSystem, RhsError, SparsityPattern, Statistics};

/// `y' = A y` with a fixed `A` (column-major), optionally declaring a
/// pattern (the non-zeros of `A`) and offering its Jacobian densely and/or
/// sparse. `key` is the pattern key at all times (to force a re-analysis).
struct Linear {
    n: usize,
    a: Vec<f64>,
    dense_jacobian: bool,
    sparse_jacobian: bool,
    with_pattern: bool,
    key: std::cell::Cell<u64>,
}

impl Linear {
    fn new(n: usize, a: Vec<f64>) -> Self {
        assert_eq!(a.len(), n * n);
        Self {
            n,
            a,
            dense_jacobian: false,
            sparse_jacobian: false,
            with_pattern: false,
            key: std::cell::Cell::new(0),
        }
    }

    /// A tridiagonal `A` of size n with a pivot-demanding first column
    /// (|A[1,0]| > |A[0,0]|), diagonally dominant enough to stay regular
    /// for every shift the tests use.
    fn tridiagonal(n: usize) -> Self {
        let mut a = vec![0.0; n * n];
        for j in 0..n {
            a[j + n * j] = -3.0 - 0.1 * j as f64;
            if j + 1 < n {
                a[(j + 1) + n * j] = 1.0 + 0.05 * j as f64;
                a[j + n * (j + 1)] = 0.5;
            }
        }
        a[1] = 4.0; // A[1,0], larger than |A[0,0]| = 3
        Self::new(n, a)
    }

    fn entry(&self, i: usize, j: usize) -> f64 {
        self.a[i + self.n * j]
    }

    fn pattern(&self) -> SparsityPattern {
        let mut starts = vec![0];
        let mut rows = Vec::new();
        for j in 0..self.n {
            for i in 0..self.n {
                if self.entry(i, j) != 0.0 {
                    rows.push(i);
                }
            }
            starts.push(rows.len());
        }
        SparsityPattern::new(self.n, starts, rows).unwrap()
    }
}

impl OdeSystem for Linear {
    fn dim(&self) -> usize {
        self.n
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
        for (i, d) in dy.iter_mut().enumerate() {
            *d = (0..self.n).map(|j| self.entry(i, j) * y[j]).sum();
        }
        Ok(())
    }
    fn has_jacobian(&self) -> bool {
        self.dense_jacobian
    }
    fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut [f64]) -> Result<(), RhsError> {
        if !self.dense_jacobian {
            return Err(RhsError::NoJacobian);
        }
        jac.copy_from_slice(&self.a);
        Ok(())
    }
    fn jacobian_pattern_key(&self, _t: f64) -> u64 {
        self.key.get()
    }
    fn jacobian_pattern(&self, _t: f64) -> Option<SparsityPattern> {
        self.with_pattern.then(|| self.pattern())
    }
    fn has_sparse_jacobian(&self) -> bool {
        self.sparse_jacobian
    }
    fn sparse_jacobian(&self, _t: f64, _y: &[f64], values: &mut [f64]) -> Result<(), RhsError> {
        if !self.sparse_jacobian {
            return Err(RhsError::NoJacobian);
        }
        let mut k = 0;
        for j in 0..self.n {
            for i in 0..self.n {
                if self.entry(i, j) != 0.0 {
                    values[k] = self.entry(i, j);
                    k += 1;
                }
            }
        }
        Ok(())
    }
}

/// Matrices built for `system` with `solver`, the Jacobian evaluated at a
/// state of ones.
fn evaluated(system: &Linear, solver: LinearSolver, complex: bool) -> IterationMatrices {
    let mut m = IterationMatrices::build(system, solver, complex, 0.0).unwrap();
    let y = vec![1.0; system.n];
    let mut f = vec![0.0; system.n];
    system.rhs(0.0, &y, &mut f).unwrap();
    let mut stats = Statistics::default();
    let weights = vec![1.0; system.n];
    let at = JacobianPoint {
        branch: Branch::Right,
        t: 0.0,
        y: &y,
        f: &f,
    };
    m.evaluate_jacobian(system, &mut stats, at, &weights)
        .unwrap();
    m
}

/// Largest |(s I + c A) x - b| over the rows.
fn real_residual(system: &Linear, s: f64, c: f64, x: &[f64], b: &[f64]) -> f64 {
    (0..system.n)
        .map(|i| {
            let mx = s * x[i]
                + c * (0..system.n)
                    .map(|j| system.entry(i, j) * x[j])
                    .sum::<f64>();
            (mx - b[i]).abs()
        })
        .fold(0.0, f64::max)
}

fn rhs_vector(n: usize) -> Vec<f64> {
    (0..n).map(|i| (0.7 * i as f64 + 0.3).sin()).collect()
}

/// `(I - h J) x = b` with a row swap needed: the residual is at round-off
/// (1e-13 of |b| ~ 1 for a condition number of ~10) on both paths, with
/// the Jacobian from every source the system can offer.
#[test]
fn real_solve_reproduces_the_right_hand_side_on_every_path() {
    let n = 40; // above SPARSE_FROM_DIM: Auto takes the sparse path
    let (s, c) = (1.0, -0.1);
    let b = rhs_vector(n);
    for (solver, with_pattern, dense_jac, sparse_jac, sparse) in [
        (LinearSolver::Dense, false, true, false, false),
        (LinearSolver::Dense, false, false, false, false),
        (LinearSolver::Auto, true, false, true, true),
        (LinearSolver::Auto, true, false, false, true),
        // The sparse path does not gather a dense analytic Jacobian (it would
        // need the n x n buffer the path exists to avoid): coloured
        // differences on the pattern instead.
        (LinearSolver::Sparse, true, true, false, true),
        (LinearSolver::Dense, true, false, true, false),
    ] {
        let mut system = Linear::tridiagonal(n);
        system.with_pattern = with_pattern;
        system.dense_jacobian = dense_jac;
        system.sparse_jacobian = sparse_jac;
        let mut m = evaluated(&system, solver, false);
        assert_eq!(m.is_sparse(), sparse, "{solver:?}");
        m.factorise_real(s, c).unwrap();
        let mut x = b.clone();
        m.solve_real(&mut x);
        // Differences carry their own error into J (about sqrt(eps) ~ 1e-8
        // relative); the analytic Jacobians give round-off.
        let exact = sparse_jac || (dense_jac && !sparse);
        let tolerance = if exact { 1e-13 } else { 1e-6 };
        let r = real_residual(&system, s, c, &x, &b);
        assert!(
            r < tolerance,
            "{solver:?} pattern {with_pattern} dense J {dense_jac} sparse J {sparse_jac}: {r:e}"
        );
    }
}

/// `((alpha + i beta) I - J) z = b` on both paths: the residual of the
/// real and imaginary parts is at round-off.
#[test]
fn complex_solve_reproduces_the_right_hand_side_on_both_paths() {
    let n = 40;
    let (alpha, beta) = (2.5, 1.5);
    let b_re = rhs_vector(n);
    let b_im: Vec<f64> = b_re.iter().map(|v| 0.5 - v).collect();
    for solver in [LinearSolver::Dense, LinearSolver::Sparse] {
        let mut system = Linear::tridiagonal(n);
        system.with_pattern = true;
        system.sparse_jacobian = true;
        system.dense_jacobian = true;
        let mut m = evaluated(&system, solver, true);
        m.factorise_complex(alpha, beta).unwrap();
        let (mut re, mut im) = (b_re.clone(), b_im.clone());
        m.solve_complex(&mut re, &mut im);
        for i in 0..n {
            let ar: f64 = (0..n).map(|j| system.entry(i, j) * re[j]).sum();
            let ai: f64 = (0..n).map(|j| system.entry(i, j) * im[j]).sum();
            let r_re = alpha * re[i] - beta * im[i] - ar - b_re[i];
            let r_im = alpha * im[i] + beta * re[i] - ai - b_im[i];
            assert!(
                r_re.abs() < 1e-13 && r_im.abs() < 1e-13,
                "{solver:?} row {i}"
            );
        }
    }
}

/// The dense and sparse paths give the same solution to round-off.
#[test]
fn dense_and_sparse_solutions_agree() {
    let n = 64;
    let b = rhs_vector(n);
    let solve = |solver| {
        let mut system = Linear::tridiagonal(n);
        system.with_pattern = true;
        system.sparse_jacobian = true;
        system.dense_jacobian = true;
        let mut m = evaluated(&system, solver, false);
        m.factorise_real(1.0, -0.3).unwrap();
        let mut x = b.clone();
        m.solve_real(&mut x);
        x
    };
    let (d, s) = (solve(LinearSolver::Dense), solve(LinearSolver::Sparse));
    for (a, b) in d.iter().zip(&s) {
        assert!((a - b).abs() < 1e-13 * a.abs().max(1.0), "{a} vs {b}");
    }
}

/// `I - h J` with `h J = I` is the zero matrix: singular on both paths.
#[test]
fn zero_iteration_matrix_is_singular() {
    for solver in [LinearSolver::Dense, LinearSolver::Sparse] {
        let mut system = Linear::new(2, vec![1.0, 0.0, 0.0, 1.0]);
        system.with_pattern = true;
        system.dense_jacobian = true;
        system.sparse_jacobian = true;
        let mut m = evaluated(&system, solver, false);
        assert!(m.factorise_real(1.0, -1.0).is_err(), "{solver:?}");
        // A regular shift factorises again after the failure.
        assert!(m.factorise_real(1.0, -0.5).is_ok(), "{solver:?}");
    }
}

/// A non-finite Jacobian from the system is refused when it is evaluated
/// (the integrator sees a failed right-hand side, not a NaN matrix).
#[test]
fn non_finite_jacobian_is_refused() {
    let mut system = Linear::new(1, vec![f64::INFINITY]);
    system.dense_jacobian = true;
    let mut m = IterationMatrices::build(&system, LinearSolver::Dense, false, 0.0).unwrap();
    let mut stats = Statistics::default();
    let at = JacobianPoint {
        branch: Branch::Right,
        t: 0.0,
        y: &[1.0],
        f: &[f64::INFINITY],
    };
    let r = m.evaluate_jacobian(&system, &mut stats, at, &[1.0]);
    assert!(matches!(r, Err(RhsError::NonFinite { .. })), "{r:?}");
}

/// The sparse path analyses the pattern once, and again only when the
/// pattern key changes; the dense path never; a system without a pattern
/// cannot take the sparse path.
#[test]
fn pattern_is_analysed_once_per_key() {
    let mut system = Linear::tridiagonal(40);
    system.with_pattern = true;
    system.sparse_jacobian = true;
    let mut m = evaluated(&system, LinearSolver::Sparse, false);
    assert_eq!(m.analyses(), 1);
    m.refresh_pattern(&system, 0.0).unwrap();
    assert_eq!(m.analyses(), 1, "same key: no new analysis");
    system.key.set(7);
    m.refresh_pattern(&system, 0.0).unwrap();
    assert_eq!(m.analyses(), 2, "new key: analysed again");
    let dense = evaluated(&system, LinearSolver::Dense, false);
    assert_eq!(dense.analyses(), 0);

    let mut without = Linear::tridiagonal(40);
    without.dense_jacobian = true;
    assert!(IterationMatrices::build(&without, LinearSolver::Sparse, false, 0.0).is_err());
    let auto = IterationMatrices::build(&without, LinearSolver::Auto, false, 0.0).unwrap();
    assert!(!auto.is_sparse());
}
