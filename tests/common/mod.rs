//! Helpers shared by the cross-method tests: linear systems built from a
//! spectrum (with the pieces an error bound needs), proptest strategies for
//! them, per-method settings, and the a-priori error bound of the fixed-step
//! methods on linear systems.
//!
//! # The fixed-step bound
//! A one-step method with a fixed step applied to `y' = A y + b` (constant
//! `b`, `A = Q D Q^-1` with `D` block diagonal) maps `y - y*` to
//! `R(h A) (y - y*)`, where `y* = -A^-1 b` is the equilibrium and `R` the
//! method's stability function: Runge-Kutta methods, implicit Euler among
//! them, commute with the translation by `y*`. In the modal coordinates
//! `Q^-1 y` every block of `D` evolves on its own: a real eigenvalue is
//! multiplied by `R(h lambda)` per step, a 2x2 block `[[re, im], [-im, re]]`
//! is the multiplication of `x + i y` by `c = re - i im`, so a step multiplies
//! it by the complex number `R(h c)`. Over a stretch of constant forcing with
//! steps `h_k`, the error `e` (in modal coordinates) of each block obeys
//! `e_end = P e_start + (P - E) w_start` with `P = prod R(h_k c)`,
//! `E = exp(c sum h_k)` and `w_start` the exact solution's distance from the
//! equilibrium at the start of the stretch. Hence
//! `|e_end| <= |P| |e_start| + |P - E| |w_start|`, computed exactly from the
//! steps taken, and the error of component `i` is at most
//! `sum_blocks ||Q[i, block]||_2 |e_block|`. The bound is the triangle
//! inequality over the modes and over the stretches, so it is within a small
//! factor of the true error when one mode dominates; it holds for any order
//! and any step, and it is violated by a wrong stage, a wrong weight or a
//! stage evaluated on the wrong branch at a stop time.
// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(dead_code)]

use std::f64::consts::PI;

use nalgebra::{Complex, DMatrix, DVector};
use proptest::prelude::*;
use proptest::test_runner::{RngAlgorithm, TestRng, TestRunner};
use railwear_methods::Method;
use railwear_ode::Options;
use railwear_validation::LinearSystem;

/// A linear system `y' = A y`, `A = Q D Q^-1`, kept with its spectrum and
/// mixing matrix.
#[derive(Debug, Clone)]
pub struct Spectral {
    /// Real eigenvalues [1/s].
    pub reals: Vec<f64>,
    /// Complex pairs `re +- i im` [1/s], `im > 0`.
    pub pairs: Vec<(f64, f64)>,
    /// The mixing matrix `Q`.
    pub q: DMatrix<f64>,
    /// Its inverse.
    pub q_inv: DMatrix<f64>,
    /// The system itself.
    pub system: LinearSystem,
}

/// One diagonal block of `D`: its first index, its size (1 or 2) and the
/// complex number whose multiplication it is.
#[derive(Debug, Clone, Copy)]
pub struct Block {
    /// First row/column of the block.
    pub start: usize,
    /// 1 for a real eigenvalue, 2 for a pair.
    pub size: usize,
    /// The eigenvalue `lambda` (real) or `re - i im` (pair) [1/s].
    pub lambda: Complex<f64>,
}

impl Spectral {
    /// The system with these eigenvalues and mixing matrix.
    pub fn new(reals: Vec<f64>, pairs: Vec<(f64, f64)>, q: DMatrix<f64>) -> Self {
        let system = LinearSystem::from_spectrum(&reals, &pairs, &q).unwrap();
        let q_inv = q.clone().try_inverse().unwrap();
        Self {
            reals,
            pairs,
            q,
            q_inv,
            system,
        }
    }

    /// Dimension `n`.
    pub fn dim(&self) -> usize {
        self.q.nrows()
    }

    /// The blocks of `D`, in the order `from_spectrum` lays them out.
    pub fn blocks(&self) -> Vec<Block> {
        let mut blocks: Vec<Block> = self
            .reals
            .iter()
            .enumerate()
            .map(|(i, &l)| Block {
                start: i,
                size: 1,
                lambda: Complex::new(l, 0.0),
            })
            .collect();
        for (k, &(re, im)) in self.pairs.iter().enumerate() {
            blocks.push(Block {
                start: self.reals.len() + 2 * k,
                size: 2,
                lambda: Complex::new(re, -im),
            });
        }
        blocks
    }

    /// 2-norm condition number of `Q`.
    pub fn condition(&self) -> f64 {
        let s = self.q.clone().svd(false, false).singular_values;
        s.max() / s.min()
    }

    /// Frequency of the slowest oscillatory pair [Hz] (`None` without pairs).
    pub fn slowest_frequency(&self) -> Option<f64> {
        self.pairs
            .iter()
            .map(|&(re, im)| Complex::new(re, im).norm() / (2.0 * PI))
            .reduce(f64::min)
    }

    /// Largest `|lambda|` over the pairs [1/s].
    pub fn fastest_pair(&self) -> f64 {
        self.pairs
            .iter()
            .map(|&(re, im)| Complex::new(re, im).norm())
            .fold(0.0, f64::max)
    }

    /// Largest `|lambda|` over the real eigenvalues [1/s] (0 without any).
    pub fn stiffest_real(&self) -> f64 {
        self.reals.iter().map(|l| l.abs()).fold(0.0, f64::max)
    }

    /// Modal coordinates `Q^-1 v`.
    pub fn modal(&self, v: &[f64]) -> DVector<f64> {
        &self.q_inv * DVector::from_column_slice(v)
    }

    /// `A v`.
    pub fn apply(&self, v: &[f64]) -> DVector<f64> {
        self.system.matrix() * DVector::from_column_slice(v)
    }
}

/// The proptest description of a random spectrum and initial state: up to
/// 3 lightly damped pairs and up to 6 real eigenvalues; [`Draw::build`] takes
/// the prefixes it needs (so shrinking works component by component).
#[derive(Debug, Clone)]
pub struct Draw {
    /// Number of complex pairs (1 to 3).
    pub n_pairs: usize,
    /// Number of real eigenvalues (0 to `8 - 2 n_pairs`).
    pub n_reals: usize,
    /// Natural frequencies of the pairs [Hz].
    pub frequencies: Vec<f64>,
    /// Damping ratios of the pairs [-].
    pub damping: Vec<f64>,
    /// Real eigenvalues [1/s] (negative).
    pub reals: Vec<f64>,
    /// Entries of the perturbation of the mixing matrix, in [-1, 1].
    pub mixing: Vec<f64>,
    /// Initial state entries, in [-1, 1].
    pub y0: Vec<f64>,
}

/// `exp(uniform(ln lo, ln hi))`: log-uniform on `[lo, hi]`.
fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo.ln()..hi.ln()).prop_map(f64::exp)
}

/// Random spectra: pairs at 100-500 Hz (log-uniform) with damping ratios
/// 0.005-0.2 (log-uniform), real eigenvalues from -1 to -1e5 1/s
/// (log-uniform, so about 40 % of them are stiffer than -1e3 1/s),
/// dimension 2 to `max_dim`.
pub fn draws(max_dim: usize) -> impl Strategy<Value = Draw> {
    let max_pairs = (max_dim / 2).min(3);
    (1..=max_pairs)
        .prop_flat_map(move |n_pairs| (Just(n_pairs), 0..=(max_dim - 2 * n_pairs).min(6)))
        .prop_flat_map(move |(n_pairs, n_reals)| {
            (
                Just(n_pairs),
                Just(n_reals),
                proptest::collection::vec(log_uniform(100.0, 500.0), n_pairs),
                proptest::collection::vec(log_uniform(0.005, 0.2), n_pairs),
                proptest::collection::vec(log_uniform(1.0, 1e5).prop_map(|l| -l), n_reals),
                proptest::collection::vec(-1.0f64..1.0, max_dim * max_dim),
                proptest::collection::vec(-1.0f64..1.0, max_dim),
            )
        })
        .prop_map(
            |(n_pairs, n_reals, frequencies, damping, reals, mixing, y0)| Draw {
                n_pairs,
                n_reals,
                frequencies,
                damping,
                reals,
                mixing,
                y0,
            },
        )
}

impl Draw {
    /// Dimension `n_reals + 2 n_pairs`.
    pub fn dim(&self) -> usize {
        self.n_reals + 2 * self.n_pairs
    }

    /// The system: `Q = I + a R`, `R` the drawn entries in [-1, 1] and
    /// `a = 0.3 sqrt(2 / n)`, so that `||a R||_2` stays near
    /// `2 a sqrt(n / 3) = 0.49` whatever `n` (random-matrix estimate) and `Q`
    /// is well conditioned (`cond_2(Q)` about 3 at most; the tests use the
    /// computed value).
    pub fn build(&self) -> (Spectral, Vec<f64>) {
        let n = self.dim();
        let a = 0.3 * (2.0 / n as f64).sqrt();
        let q = DMatrix::from_fn(n, n, |i, j| {
            let identity = if i == j { 1.0 } else { 0.0 };
            identity + a * self.mixing[i * n + j]
        });
        let pairs = self
            .frequencies
            .iter()
            .zip(&self.damping)
            .map(|(&f, &zeta)| {
                let omega = 2.0 * PI * f;
                (-zeta * omega, omega * (1.0 - zeta * zeta).sqrt())
            })
            .collect();
        let spectral = Spectral::new(self.reals.clone(), pairs, q);
        (spectral, self.y0[..n].to_vec())
    }
}

/// The fixed-step schemes whose stability function the bound uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FixedScheme {
    /// Classical RK4: `R(z) = sum_{k<=4} z^k / k!`.
    Rk4,
    /// DOPRI5's 5th-order solution: `R(z) = sum_{k<=5} z^k / k! + z^6 / 600`
    /// (Hairer, Norsett & Wanner I, IV.2).
    Dopri5,
    /// Implicit Euler: `R(z) = 1 / (1 - z)`.
    ImplicitEuler,
}

impl FixedScheme {
    /// The method this scheme runs as (with `Options::fixed_step` set).
    pub fn method(self) -> Method {
        match self {
            Self::Rk4 => Method::Rk4,
            Self::Dopri5 => Method::Dopri5,
            Self::ImplicitEuler => Method::ImplicitEuler,
        }
    }

    /// The stability function `R(z)`.
    pub fn stability(self, z: Complex<f64>) -> Complex<f64> {
        let one = Complex::new(1.0, 0.0);
        match self {
            Self::Rk4 => one + z * (one + z / 2.0 * (one + z / 3.0 * (one + z / 4.0))),
            Self::Dopri5 => {
                one + z
                    * (one
                        + z / 2.0
                            * (one + z / 3.0 * (one + z / 4.0 * (one + z / 5.0 * (one + z / 5.0)))))
            }
            Self::ImplicitEuler => one / (one - z),
        }
    }

    /// Order `p`.
    pub fn order(self) -> i32 {
        match self {
            Self::Rk4 => 4,
            Self::Dopri5 => 5,
            Self::ImplicitEuler => 1,
        }
    }

    /// `C` in `|R(z) - e^z| ~ C |z|^(p+1)` as `z -> 0`: 1/120 (RK4),
    /// 1/720 - 1/600 = -1/3600 (DOPRI5), 1/2 (implicit Euler).
    pub fn error_constant(self) -> f64 {
        match self {
            Self::Rk4 => 1.0 / 120.0,
            Self::Dopri5 => 1.0 / 3600.0,
            Self::ImplicitEuler => 0.5,
        }
    }

    /// The step [s] chosen from the spectrum for a global error of about
    /// `target` (relative to the state's size) over `t_end`, from the
    /// leading term `C |z|^(p+1)` of `|R(z) - e^z|`:
    /// - the pairs ring through the whole span, so their errors add up over
    ///   `t_end / h` steps: `t_end C omega^(p+1) h^p <= target`, `omega` the
    ///   fastest pair;
    /// - a real mode is a transient that restarts at every discontinuity
    ///   and decays as it goes, so its errors add up over about
    ///   `1 / (h |lambda|)` steps: `C (h |lambda|)^p <= target` for the
    ///   stiffest real eigenvalue. For the explicit schemes this also keeps
    ///   `h |lambda|` far inside their real stability intervals (RK4
    ///   [-2.78, 0], DOPRI5 [-3.3, 0]).
    pub fn step_for(self, spectral: &Spectral, t_end: f64, target: f64) -> f64 {
        let p = self.order();
        let c = self.error_constant();
        let omega = spectral.fastest_pair();
        let mut h = (target / (t_end * c * omega.powi(p + 1))).powf(1.0 / f64::from(p));
        let stiff = spectral.stiffest_real();
        if stiff > 0.0 {
            h = h.min((target / c).powf(1.0 / f64::from(p)) / stiff);
        }
        h
    }
}

/// A stretch of integration with one constant forcing, for
/// [`fixed_step_bound`].
#[derive(Debug, Clone)]
pub struct Stretch {
    /// Lengths of the steps taken in it [s].
    pub steps: Vec<f64>,
    /// Modal coordinates `Q^-1 (y_exact(start) - y*)` of the exact
    /// solution's distance from the stretch's equilibrium `y*`.
    pub w_start: DVector<f64>,
}

/// The a-priori error bound of a fixed-step scheme (see the module
/// documentation) after each stretch: `bounds[s][i]` bounds
/// `|y_i - y_exact,i|` at the end of stretch `s`. `roundoff_scale` is the
/// size of the state (`||y||_2` in modal coordinates, at most) that round-off
/// is proportional to: each step adds at most `64 eps roundoff_scale` in
/// modal coordinates (a step here is a few dozen floating-point operations
/// per component, each rounding by at most `eps / 2` relative).
pub fn fixed_step_bound(
    scheme: FixedScheme,
    spectral: &Spectral,
    stretches: &[Stretch],
    roundoff_scale: f64,
) -> Vec<Vec<f64>> {
    let n = spectral.dim();
    let blocks = spectral.blocks();
    let mut modal_error = vec![0.0f64; blocks.len()];
    let mut out = Vec::with_capacity(stretches.len());
    for stretch in stretches {
        for (e, block) in modal_error.iter_mut().zip(&blocks) {
            let mut p = Complex::new(1.0, 0.0);
            let mut length = 0.0;
            for &h in &stretch.steps {
                p *= scheme.stability(block.lambda * h);
                length += h;
            }
            let exact = (block.lambda * length).exp();
            let w = stretch.w_start.rows(block.start, block.size).norm();
            let roundoff = 64.0 * f64::EPSILON * roundoff_scale * stretch.steps.len() as f64;
            *e = p.norm() * *e + (p - exact).norm() * w + roundoff;
        }
        let bound: Vec<f64> = (0..n)
            .map(|i| {
                blocks
                    .iter()
                    .zip(&modal_error)
                    .map(|(block, e)| spectral.q.view((i, block.start), (1, block.size)).norm() * e)
                    .sum()
            })
            .collect();
        out.push(bound);
    }
    out
}

/// Settings of the adaptive runs: tolerances shared by Dormand-Prince and
/// CVODE in the property tests.
pub const ADAPTIVE_RTOL: f64 = 1e-8;
/// Absolute tolerance of the adaptive runs, for states of order 1 that decay
/// to about 1e-3 of that over the spans used.
pub const ADAPTIVE_ATOL: f64 = 1e-11;

/// Options of an adaptive run.
pub fn adaptive_options() -> Options {
    Options::default().with_tolerances(ADAPTIVE_RTOL, ADAPTIVE_ATOL)
}

/// Options of a fixed-step run with step `h`. Implicit Euler's Newton test
/// uses the tolerances: on a linear system with the exact Jacobian and a
/// factorisation for the step taken, one correction solves the step to
/// round-off, so they only matter after a step shortened to land (the
/// factorisation is then for the full step, reused up to a 30 % change).
/// At 1e-10 that contribution measured at most 5e-9 absolute over 1000
/// draws of `tests/stop_times.rs`, against bounds of 1e-4 and more for
/// implicit Euler there (whose slack was never below 2e-3 of the bound).
pub fn fixed_options(h: f64) -> Options {
    Options::default()
        .with_tolerances(1e-10, 1e-12)
        .with_fixed_step(h)
}

/// For the `#[ignore]`d measurements: the number of draws (`MEASURE_CASES`,
/// default 1000) and a deterministic proptest runner (ChaCha, no failure
/// persistence), so that a measurement can be repeated exactly.
#[allow(dead_code)] // used by the measurement tests only
pub fn measurement_runner() -> (usize, TestRunner) {
    let cases = std::env::var("MEASURE_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    let config = ProptestConfig {
        failure_persistence: None,
        ..ProptestConfig::default()
    };
    let runner = TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    (cases, runner)
}

/// Prints the median, 90 %, 99 % quantiles and the maximum of `list`
/// (sorted in place) after `label`: what a property test saw, for the
/// record beside its bound.
pub fn print_quantiles(label: &str, list: &mut [f64]) {
    if list.is_empty() {
        return;
    }
    list.sort_by(f64::total_cmp);
    let q = |f: f64| list[((list.len() - 1) as f64 * f) as usize];
    eprintln!(
        "{label}: median {:.3e}, 90 % {:.3e}, 99 % {:.3e}, max {:.9}",
        q(0.5),
        q(0.9),
        q(0.99),
        q(1.0)
    );
}
