//! A precomputed table of the harmonic rail irregularity: `h(xi)`
//! and `dh/dxi` in O(1) per call over a range `[xi_lo, xi_hi]`, to round-off
//! of the direct sum [`Harmonics::eval_direct`], which stays the reference.
//!
//! # Design
//! The range is cut into `n` equal intervals of width `dx`. On interval `j`,
//! with centre `x_j = xi_lo + (j + 1/2) dx` and local variable
//! `t = 2 (xi - x_j) / dx` in `[-1, 1]`, the profile is a polynomial of
//! degree [`DEGREE`] stored by its monomial coefficients in `t`:
//! `h = sum_i c_ji t^i`, `dh/dxi = (2/dx) sum_i i c_ji t^(i-1)` (Estrin's
//! scheme).
//!
//! The polynomial is, harmonic by harmonic, the degree-`D` truncation of the
//! Chebyshev (Jacobi-Anger) expansion of `sin(Omega (x_j + t dx/2) + theta)`:
//! with `a = Omega dx / 2` and `phi = Omega x_j + theta`,
//! `e^(i a t) = J_0(a) + 2 sum_n i^n J_n(a) T_n(t)`, so
//! `sin(phi + a t) ~ sum_i G_i(a) t^i {sin, cos, -sin, -cos}(phi)` (`i mod 4`)
//! with the real coefficients `G_i(a) = sum_n k_n (-1)^((n-i)/2) J_n(a) [T_n]_i`
//! over `n = i, i+2, .. <= D` (`k_0 = 1`, else 2). `G_i(a)` is computed once
//! per harmonic, without cancellation (it is about `a^i / i!`), and
//! `c_ji = sum_k A_k G_i(a_k) (+-)(sin or cos)(phi_jk)`: direct sums, so the
//! high coefficients are as accurate as the low ones (differencing node
//! values instead would lose `eps |h| / dx` in the slope).
//!
//! The phases `(sin, cos)(phi_jk)` advance from interval to interval by the
//! angle-addition recurrence (one complex multiplication by
//! `e^(i Omega dx)`), re-anchored by a direct `sin_cos` every
//! [`ANCHOR_PERIOD`] intervals so that the recurrence's round-off (at most
//! about `ANCHOR_PERIOD * eps` relative per harmonic) cannot drift.
//!
//! # Spacing and error bound
//! The truncation error of harmonic `k` is at most `2 A_k sum_(n > D) |J_n(a_k)|`
//! in `h` and `(2/dx) 2 A_k sum_(n > D) n^2 |J_n(a_k)|` in `dh/dxi`
//! (`|T_n| <= 1`, `|T_n'| <= n^2`). With `|J_n(a)| <= (a/2)^n / n!` and
//! `a <= 1` both tails are geometric, which gives the bounds
//! [`HarmonicTable::error_bound`]
//! `E_h <= 2 F_h (dx/4)^(D+1) / (D+1)! S` and
//! `E_d <= F_d (D+1)^2 (dx/4)^D / (D+1)! S`, `S = sum_k A_k Omega_k^(D+1)`,
//! with `F_h, F_d` slightly above 1 (the geometric tails). The spacing is
//! the largest for which both are at most [`DESIGN_TOLERANCE`] times the
//! profile's amplitude scales `a_h = sqrt(sum A_k^2)` and
//! `a_d = sqrt(sum (A_k Omega_k)^2)` (`sqrt 2` times the standard deviations
//! of `h` and `dh/dxi`), and `Omega_max dx <= 2`. The bound adapts to the
//! spectrum: for the DB spectrum, whose amplitudes fall as `Omega^-1.5`, it
//! is set by the slope of the shortest waves. The paper's spectrum (255
//! harmonics, 0.01-10 m) gets `dx` = 2.3 mm: 4349 intervals of 96 bytes
//! (417 kB) for 10 m of track.
//!
//! Measured against the direct sum (tests below): about 5e-15 of max|h| and
//! 6e-14 of max|dh/dxi| for the paper's spectrum over 10 m. What is left is
//! mostly the rounding of `Omega xi` in both sums, about
//! `Omega_max |xi| eps` relative (the profile at a position given in
//! floating point is defined no better than that).
//!
//! Outside the range (or for NaN) [`HarmonicTable::eval`] falls back to the
//! direct sum. The table is a pure function of the harmonics and the range,
//! built in anchor groups that do not depend on one another (in parallel on
//! rayon's threads for large tables): the same inputs give bit-identical
//! tables and values in any thread count.

use std::fmt;

use rayon::prelude::*;

use super::Harmonics;
use crate::error::ModelError;
use crate::lanes::dot_rows;

/// Degree `D` of the polynomial on each interval (12 coefficients, 96
/// bytes an interval). Measured against degrees 5, 7 and 9 for the paper's
/// spectrum over 10 m: degree 7 needs 6.5 times the intervals
/// (1.8 MB, about 5 times the build time) for a few ns less per evaluation.
pub const DEGREE: usize = 11;

// The evaluation below is written out for 12 coefficients.
const _: () = assert!(DEGREE == 11);

/// Number of coefficients per interval.
const NC: usize = DEGREE + 1;

/// Target of the a-priori truncation bound, relative to the amplitude
/// scales `a_h` and `a_d` (a factor 10 below the 1e-12 accuracy target, for the
/// round-off of the sums and the recurrence).
pub const DESIGN_TOLERANCE: f64 = 1e-13;

/// Intervals between direct re-anchorings of the phase recurrence.
pub const ANCHOR_PERIOD: usize = 32;

/// Intervals times harmonics above which a table is built on rayon's
/// threads (below it, spawning costs more than it saves).
const PARALLEL_WORK: usize = 1 << 16;

/// Largest number of intervals a table may have (256 MiB of coefficients).
pub const MAX_INTERVALS: usize = 1 << 22;

/// Largest `a = Omega_max dx / 2` the designed spacing may give (the
/// bounds' geometric tails are computed for it).
const A_MAX: f64 = 1.0;

/// Largest `a = Omega_max dx / 2` that [`HarmonicTable::with_spacing`]
/// accepts (the Bessel series stay accurate to a few ulp up to it).
const A_LIMIT: f64 = 2.0;

/// The tabulated irregularity: the harmonics, and the piecewise polynomials
/// over `[xi_lo, xi_hi]` (see the [module documentation](self)).
#[derive(Clone, PartialEq)]
pub struct HarmonicTable {
    harmonics: Harmonics,
    xi_lo: f64,
    xi_hi: f64,
    dx: f64,
    inv_dx: f64,
    two_over_dx: f64,
    coefficients: Vec<[f64; NC]>,
    bound: (f64, f64),
}

impl fmt::Debug for HarmonicTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("HarmonicTable")
            .field("harmonics", &self.harmonics.len())
            .field("xi_lo", &self.xi_lo)
            .field("xi_hi", &self.xi_hi)
            .field("dx", &self.dx)
            .field("intervals", &self.coefficients.len())
            .field("degree", &DEGREE)
            .field("error_bound", &self.bound)
            .finish()
    }
}

impl HarmonicTable {
    /// Tabulates `harmonics` over `[xi_lo, xi_hi]` \[m\], with the spacing of
    /// the [module documentation](self).
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] if the bounds are not finite, `xi_hi <=
    /// xi_lo`, or the range needs more than [`MAX_INTERVALS`] intervals; the
    /// harmonics' wavenumbers and amplitudes must be finite (phases too).
    pub fn new(harmonics: Harmonics, xi_lo: f64, xi_hi: f64) -> Result<Self, ModelError> {
        let length = check_range(xi_lo, xi_hi)?;
        check_harmonics(&harmonics)?;
        let dx = design_spacing(&harmonics, length);
        Self::with_spacing(harmonics, xi_lo, xi_hi, dx)
    }

    /// As [`new`](Self::new) but with (at most) the spacing `dx` \[m\]: the
    /// range is cut into `ceil((xi_hi - xi_lo) / dx)` equal intervals.
    /// For tests of the error bound and studies of the spacing; `dx` above
    /// the designed spacing gives a table less accurate than 1e-13
    /// ([`error_bound`](Self::error_bound) says how much).
    ///
    /// # Errors
    /// As [`new`](Self::new), and for a `dx` that is not finite and
    /// positive or exceeds `4 / Omega_max` (where the coefficients' series
    /// would lose accuracy).
    pub fn with_spacing(
        harmonics: Harmonics,
        xi_lo: f64,
        xi_hi: f64,
        dx: f64,
    ) -> Result<Self, ModelError> {
        let length = check_range(xi_lo, xi_hi)?;
        check_harmonics(&harmonics)?;
        let dx = crate::error::positive("excitation.spacing", dx)?;
        if 0.5 * max_wavenumber(&harmonics) * dx > A_LIMIT {
            return Err(ModelError::OutOfRange {
                key: "excitation.spacing".into(),
                value: dx,
                valid: "a spacing of at most 4 / Omega_max",
            });
        }
        let count = (length / dx).ceil();
        // length and dx are finite and positive: count is not NaN.
        if count > MAX_INTERVALS as f64 {
            return Err(ModelError::OutOfRange {
                key: "excitation.xi_hi".into(),
                value: xi_hi,
                valid: "a range short enough for the irregularity table (at most 2^22 intervals of the designed spacing)",
            });
        }
        let n = (count as usize).max(1);
        let dx = length / n as f64;
        let coefficients = build(&harmonics, xi_lo, dx, n);
        let bound = error_bound(&harmonics, dx);
        Ok(Self {
            harmonics,
            xi_lo,
            xi_hi,
            dx,
            inv_dx: 1.0 / dx,
            two_over_dx: 2.0 / dx,
            coefficients,
            bound,
        })
    }

    /// The harmonics (the reference, and the fallback outside the range).
    #[must_use]
    pub fn harmonics(&self) -> &Harmonics {
        &self.harmonics
    }

    /// The tabulated range `(xi_lo, xi_hi)` \[m\].
    #[must_use]
    pub fn range(&self) -> (f64, f64) {
        (self.xi_lo, self.xi_hi)
    }

    /// Whether `[xi_lo, xi_hi]` lies inside the tabulated range.
    #[must_use]
    pub fn covers(&self, xi_lo: f64, xi_hi: f64) -> bool {
        self.xi_lo <= xi_lo && xi_hi <= self.xi_hi
    }

    /// Interval width dx \[m\].
    #[must_use]
    pub fn spacing(&self) -> f64 {
        self.dx
    }

    /// Number of intervals.
    #[must_use]
    pub fn intervals(&self) -> usize {
        self.coefficients.len()
    }

    /// The a-priori bounds `(E_h, E_d)` on the truncation error of `h`
    /// \[m\] and `dh/dxi` \[-\] anywhere in the range (round-off, about
    /// 1e-15 of the amplitude, not included).
    #[must_use]
    pub fn error_bound(&self) -> (f64, f64) {
        self.bound
    }

    /// `h(xi)` \[m\] and `dh/dxi` \[-\]: the table inside the range, the direct
    /// sum outside it.
    #[must_use]
    #[inline]
    pub fn eval(&self, xi: f64) -> (f64, f64) {
        match self.eval_table(xi) {
            Some(v) => v,
            None => self.harmonics.eval_direct(xi),
        }
    }

    /// `h(xi)` \[m\] and `dh/dxi` \[-\] from the table, or `None` outside the
    /// range (or for NaN).
    #[must_use]
    #[inline]
    pub fn eval_table(&self, xi: f64) -> Option<(f64, f64)> {
        // Also false for NaN.
        if !(xi >= self.xi_lo && xi <= self.xi_hi) {
            return None;
        }
        // 0 <= u <= n (1 + eps) < 2^23: the cast truncates towards zero
        // (through i64, which is one instruction; u64 is not on x86-64), and
        // xi_hi itself belongs to the last interval.
        let u = (xi - self.xi_lo) * self.inv_dx;
        let j = (u as i64 as usize).min(self.coefficients.len() - 1);
        let c = &self.coefficients[j];
        let centre = self.xi_lo + (j as f64 + 0.5) * self.dx;
        let t = (xi - centre) * self.two_over_dx;
        // Estrin's scheme (about a third of Horner's latency: this sits on
        // the right-hand side's critical path) for p(t) and p'(t).
        let t2 = t * t;
        let t4 = t2 * t2;
        let t8 = t4 * t4;
        let p01 = c[0] + c[1] * t;
        let p23 = c[2] + c[3] * t;
        let p45 = c[4] + c[5] * t;
        let p67 = c[6] + c[7] * t;
        let p89 = c[8] + c[9] * t;
        let pab = c[10] + c[11] * t;
        let p03 = p01 + p23 * t2;
        let p47 = p45 + p67 * t2;
        let p8b = p89 + pab * t2;
        let p = (p03 + p47 * t4) + p8b * t8;
        // p'(t) = sum_i d_i t^i with d_i = (i + 1) c_(i+1), degree 10.
        let d01 = c[1] + 2.0 * c[2] * t;
        let d23 = 3.0 * c[3] + 4.0 * c[4] * t;
        let d45 = 5.0 * c[5] + 6.0 * c[6] * t;
        let d67 = 7.0 * c[7] + 8.0 * c[8] * t;
        let d89 = 9.0 * c[9] + 10.0 * c[10] * t;
        let d03 = d01 + d23 * t2;
        let d47 = d45 + d67 * t2;
        let d8a = d89 + 11.0 * c[11] * t2;
        let q = (d03 + d47 * t4) + d8a * t8;
        Some((p, q * self.two_over_dx))
    }
}

/// Checks a range to tabulate over and returns its length \[m\].
pub(crate) fn check_range(xi_lo: f64, xi_hi: f64) -> Result<f64, ModelError> {
    crate::error::finite("excitation.xi_lo", xi_lo)?;
    let length = xi_hi - xi_lo;
    if !(xi_hi.is_finite() && length > 0.0 && length.is_finite()) {
        return Err(ModelError::OutOfRange {
            key: "excitation.xi_hi".into(),
            value: xi_hi,
            valid: "a finite position after excitation.xi_lo",
        });
    }
    Ok(length)
}

fn check_harmonics(h: &Harmonics) -> Result<(), ModelError> {
    let n = h.wavenumber.len();
    if h.amplitude.len() != n || h.phase.len() != n {
        return Err(ModelError::Length {
            what: "harmonics' amplitudes or phases",
            expected: n,
            got: if h.amplitude.len() == n {
                h.phase.len()
            } else {
                h.amplitude.len()
            },
        });
    }
    for (key, values) in [
        ("irregularity.wavenumber", &h.wavenumber),
        ("irregularity.amplitude", &h.amplitude),
        ("irregularity.phase", &h.phase),
    ] {
        for (k, v) in values.iter().enumerate() {
            if !v.is_finite() {
                return Err(ModelError::OutOfRange {
                    key: format!("{key}[{k}]"),
                    value: *v,
                    valid: "a finite number",
                });
            }
        }
    }
    Ok(())
}

/// Geometric-tail factors `(F_h, F_d)` of the truncation bounds when every
/// `a_k <= a_max`: consecutive terms of `sum (a/2)^n / n!` over `n > D`
/// shrink by at most `q_h = (a/2) / (D + 2)`, those of `sum n^2 (a/2)^n / n!`
/// by at most `q_d = (D + 2) (a/2) / (D + 1)^2`; `F = 1 / (1 - q)`.
fn tail_factors(a_max: f64) -> (f64, f64) {
    let d = DEGREE as f64;
    let half = 0.5 * a_max;
    let q_h = half / (d + 2.0);
    let q_d = (d + 2.0) * half / ((d + 1.0) * (d + 1.0));
    (1.0 / (1.0 - q_h), 1.0 / (1.0 - q_d))
}

/// Largest `|Omega_k|` \[rad/m\] of the harmonics with a non-zero amplitude.
fn max_wavenumber(h: &Harmonics) -> f64 {
    h.wavenumber
        .iter()
        .zip(&h.amplitude)
        .filter(|(_, a)| **a != 0.0)
        .fold(0.0_f64, |m, (w, _)| m.max(w.abs()))
}

/// `(D + 1)!`.
fn factorial_d1() -> f64 {
    (1..=NC).map(|i| i as f64).product()
}

/// `S = sum_k |A_k| |Omega_k|^(D+1)`.
fn moment(h: &Harmonics) -> f64 {
    h.wavenumber
        .iter()
        .zip(&h.amplitude)
        .map(|(w, a)| a.abs() * w.abs().powi(NC as i32))
        .sum()
}

/// The a-priori truncation bounds `(E_h, E_d)` for spacing `dx`.
fn error_bound(h: &Harmonics, dx: f64) -> (f64, f64) {
    let (f_h, f_d) = tail_factors(0.5 * max_wavenumber(h) * dx);
    let s = moment(h);
    let fact = factorial_d1();
    let q = dx / 4.0;
    let d1 = NC as f64;
    let e_h = 2.0 * f_h * q.powi(NC as i32) / fact * s;
    let e_d = f_d * d1 * d1 * q.powi(DEGREE as i32) / fact * s;
    (e_h, e_d)
}

/// The amplitude scales `(a_h, a_d)` = `(sqrt(sum A_k^2),
/// sqrt(sum (A_k Omega_k)^2))` of `h` \[m\] and `dh/dxi` \[-\], the
/// references of [`DESIGN_TOLERANCE`].
fn amplitude_scales(h: &Harmonics) -> (f64, f64) {
    let a_h = h.amplitude.iter().map(|a| a * a).sum::<f64>().sqrt();
    let a_d = h
        .amplitude
        .iter()
        .zip(&h.wavenumber)
        .map(|(a, w)| (a * w) * (a * w))
        .sum::<f64>()
        .sqrt();
    (a_h, a_d)
}

/// The largest spacing whose bounds meet [`DESIGN_TOLERANCE`], at most the
/// range's length and `2 A_MAX / Omega_max`.
fn design_spacing(h: &Harmonics, length: f64) -> f64 {
    let (a_h, a_d) = amplitude_scales(h);
    let w_max = max_wavenumber(h);
    let (f_h, f_d) = tail_factors(A_MAX);
    let s = moment(h);
    let fact = factorial_d1();
    let d1 = NC as f64;
    let mut dx = length;
    if w_max > 0.0 {
        dx = dx.min(2.0 * A_MAX / w_max);
    }
    if s > 0.0 {
        let dx_h = 4.0 * (DESIGN_TOLERANCE * a_h * fact / (2.0 * f_h * s)).powf(1.0 / d1);
        let dx_d =
            4.0 * (DESIGN_TOLERANCE * a_d * fact / (f_d * d1 * d1 * s)).powf(1.0 / DEGREE as f64);
        dx = dx.min(dx_h).min(dx_d);
    }
    dx
}

/// Bessel function `J_n(a)` of the first kind for `0 <= a <= 2` by its power
/// series (terms alternate and shrink from the first: accurate to a few ulp).
fn bessel_j(n: usize, a: f64) -> f64 {
    let x = 0.5 * a;
    let mut term = 1.0;
    for m in 1..=n {
        term *= x / m as f64;
    }
    let x2 = x * x;
    let mut sum = term;
    for m in 1..40 {
        term *= -x2 / (m as f64 * (m + n) as f64);
        sum += term;
        if term.abs() <= 1e-18 * sum.abs() {
            break;
        }
    }
    sum
}

/// Monomial coefficients `[T_n]_i` of the Chebyshev polynomials `n <= D`
/// (small integers, exact in f64).
fn chebyshev_monomials() -> [[f64; NC]; NC] {
    let mut t = [[0.0; NC]; NC];
    t[0][0] = 1.0;
    if NC > 1 {
        t[1][1] = 1.0;
    }
    for n in 2..NC {
        for i in 0..NC {
            let shifted = if i > 0 { 2.0 * t[n - 1][i - 1] } else { 0.0 };
            t[n][i] = shifted - t[n - 2][i];
        }
    }
    t
}

/// `G_i(a)` for `i = 0..=D`: the monomial coefficients of the truncated
/// Chebyshev expansion of `e^(i a t)`, without the factor `i^i`.
fn expansion(a: f64, cheb: &[[f64; NC]; NC]) -> [f64; NC] {
    let mut j = [0.0; NC];
    for (n, jn) in j.iter_mut().enumerate() {
        *jn = bessel_j(n, a);
    }
    let mut g = [0.0; NC];
    for (i, gi) in g.iter_mut().enumerate() {
        // Highest n first: the terms grow towards n = i.
        let mut sum = 0.0;
        for n in (i..NC).rev() {
            if (n - i) % 2 != 0 {
                continue;
            }
            let kappa = if n == 0 { 1.0 } else { 2.0 };
            let sign = if ((n - i) / 2) % 2 == 0 { 1.0 } else { -1.0 };
            sum += kappa * sign * j[n] * cheb[n][i];
        }
        *gi = sum;
    }
    g
}

/// The coefficients of every interval (see the module documentation).
fn build(h: &Harmonics, xi_lo: f64, dx: f64, n: usize) -> Vec<[f64; NC]> {
    build_groups(h, xi_lo, dx, n, n * h.len() >= PARALLEL_WORK)
}

/// [`build`], its anchor groups on rayon's threads or not.
fn build_groups(h: &Harmonics, xi_lo: f64, dx: f64, n: usize, parallel: bool) -> Vec<[f64; NC]> {
    let m = h.len();
    let cheb = chebyshev_monomials();
    // weights[i * m + k] = A_k G_i(a_k) with the sign of i^i's imaginary
    // part pattern: +sin, +cos, -sin, -cos for i mod 4 = 0, 1, 2, 3.
    let mut weights = vec![0.0; NC * m];
    let mut rot_c = vec![0.0; m];
    let mut rot_s = vec![0.0; m];
    for k in 0..m {
        let w = h.wavenumber[k];
        let g = expansion((0.5 * w * dx).abs(), &cheb);
        // For a negative wavenumber G_i(-a) = (-1)^i G_i(a).
        let negative = w < 0.0;
        for i in 0..NC {
            let sign = if i % 4 < 2 { 1.0 } else { -1.0 };
            let odd = if negative && i % 2 == 1 { -1.0 } else { 1.0 };
            weights[i * m + k] = h.amplitude[k] * g[i] * sign * odd;
        }
        let (s, c) = (w * dx).sin_cos();
        rot_s[k] = s;
        rot_c[k] = c;
    }
    let mut out = vec![[0.0; NC]; n];
    // Each group of ANCHOR_PERIOD intervals starts from its own direct
    // anchor, so the groups are independent: built in parallel, every
    // coefficient is the same bits as in a serial build, in any thread count.
    let group = |(g, coefs): (usize, &mut [[f64; NC]])| {
        let mut sin = vec![0.0; m];
        let mut cos = vec![0.0; m];
        for (offset, coef) in coefs.iter_mut().enumerate() {
            if offset == 0 {
                let j = g * ANCHOR_PERIOD;
                let centre = xi_lo + (j as f64 + 0.5) * dx;
                for k in 0..m {
                    let (s, c) = (h.wavenumber[k] * centre + h.phase[k]).sin_cos();
                    sin[k] = s;
                    cos[k] = c;
                }
            } else {
                let rotations = rot_c.iter().zip(&rot_s);
                for ((s, c), (rc, rs)) in sin.iter_mut().zip(cos.iter_mut()).zip(rotations) {
                    let (s0, c0) = (*s, *c);
                    *s = s0 * rc + c0 * rs;
                    *c = c0 * rc - s0 * rs;
                }
            }
            let row = |i: usize| &weights[i * m..(i + 1) * m];
            // Three rows a pass: twelve running sums fit the registers.
            for first in [0, 6] {
                let even = dot_rows([row(first), row(first + 2), row(first + 4)], &sin);
                let odd = dot_rows([row(first + 1), row(first + 3), row(first + 5)], &cos);
                for (r, (e, o)) in even.into_iter().zip(odd).enumerate() {
                    coef[first + 2 * r] = e;
                    coef[first + 2 * r + 1] = o;
                }
            }
        }
    };
    if parallel {
        out.par_chunks_mut(ANCHOR_PERIOD)
            .enumerate()
            .for_each(group);
    } else {
        out.chunks_mut(ANCHOR_PERIOD).enumerate().for_each(group);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::irregularity::Psd;

    fn spectrum(lmin: f64, lmax: f64, seed: u64) -> Harmonics {
        Harmonics::from_spectrum(&Psd::DB_HIGH, 255, lmin, lmax, seed, 1.0).unwrap()
    }

    /// SplitMix64 to uniform [0, 1): a fixed, dependency-free sample stream.
    fn uniforms(seed: u64, n: usize) -> Vec<f64> {
        let mut state = seed;
        (0..n)
            .map(|_| {
                state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
                let mut z = state;
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                z ^= z >> 31;
                (z >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect()
    }

    /// The samples: `random` uniform positions over the range, and both
    /// ends of every interval (where the truncation error of a Chebyshev
    /// series peaks), from just inside.
    fn samples(table: &HarmonicTable, random: usize, seed: u64) -> Vec<f64> {
        let (lo, hi) = table.range();
        let dx = table.spacing();
        let mut xs: Vec<f64> = uniforms(seed, random)
            .iter()
            .map(|u| lo + u * (hi - lo))
            .collect();
        for j in 0..table.intervals() {
            let start = lo + j as f64 * dx;
            xs.push(start + 1e-9 * dx);
            xs.push((start + (1.0 - 1e-9) * dx).min(hi));
        }
        xs.push(lo);
        xs.push(hi);
        xs
    }

    /// Largest `(|h|, |dh|, |h - h_table|, |dh - dh_table|)` over the samples.
    fn errors(table: &HarmonicTable, xs: &[f64]) -> [f64; 4] {
        let mut out = [0.0_f64; 4];
        for &x in xs {
            let (h, dh) = table.harmonics().eval_direct(x);
            let (th, tdh) = table.eval_table(x).expect("sample inside the range");
            out[0] = out[0].max(h.abs());
            out[1] = out[1].max(dh.abs());
            out[2] = out[2].max((h - th).abs());
            out[3] = out[3].max((dh - tdh).abs());
        }
        out
    }

    /// Over the paper's spectrum (DB high level, 255 harmonics,
    /// 0.01-10 m) and 10 m of track, the table agrees with the direct sum
    /// to 1e-12 of max|h| and of max|dh/dxi| over the samples (the
    /// requirement). Measured when written: about 5e-15 and 6e-14; the
    /// slope's error is set by the truncation bound (1e-13 a_d) and by the
    /// rounding of `Omega xi` (about `Omega_max xi eps`) in both sums. The
    /// a-priori bound must also meet its design target.
    #[test]
    fn paper_spectrum_table_matches_the_direct_sum() {
        for (seed, lo, hi) in [(1, 0.0, 10.0), (7, -0.5, 7.0)] {
            let h = spectrum(0.01, 10.0, seed);
            let (_, a_d) = amplitude_scales(&h);
            let table = HarmonicTable::new(h, lo, hi).unwrap();
            assert!(table.error_bound().1 <= DESIGN_TOLERANCE * a_d * (1.0 + 1e-9));
            let xs = samples(&table, 60_000, seed);
            let [h_max, d_max, e_h, e_d] = errors(&table, &xs);
            assert!(e_h <= 1e-12 * h_max, "seed {seed}: h {e_h:e} vs {h_max:e}");
            assert!(e_d <= 1e-12 * d_max, "seed {seed}: dh {e_d:e} vs {d_max:e}");
        }
    }

    /// A narrow band of short waves (0.03-0.05 m, the corrugation band),
    /// where every harmonic counts, on a range not starting at 0: the same
    /// 1e-12 requirement. Measured when written: 2.8e-13 and 3.0e-13; it
    /// grows with xi (below 1e-14 for xi < 0.5 m), so nearly all of it is
    /// the rounding of `Omega xi` near 10 m, in both sums (`sin(Omega xi)`
    /// itself is only defined to about `Omega_max xi eps` = 2.3e-13 there).
    #[test]
    fn narrow_band_table_matches_the_direct_sum() {
        let table = HarmonicTable::new(spectrum(0.03, 0.05, 3), 2.5, 10.0).unwrap();
        let xs = samples(&table, 60_000, 3);
        let [h_max, d_max, e_h, e_d] = errors(&table, &xs);
        assert!(e_h <= 1e-12 * h_max, "h {e_h:e} vs {h_max:e}");
        assert!(e_d <= 1e-12 * d_max, "dh {e_d:e} vs {d_max:e}");
    }

    /// The test above can fail: a table at twice the designed spacing
    /// (truncation error 2^11 times larger) breaks the 1e-12 requirement on
    /// the slope (measured 1.4e-10), and still respects its own a-priori
    /// bound (so the bound is a bound), within a factor 10 of it (measured
    /// 0.68 of the bound: it is not vacuous, the top harmonics dominate and
    /// some sample sees a phase near the worst one). The bound on `h` (4e-18
    /// m here) is at the round-off floor of the sums (about 5e-15 max|h|),
    /// hence the allowance of 1e-14 max|h| for `h`, 1e-15 max|dh| for `dh`.
    #[test]
    fn coarse_table_breaks_the_requirement_within_its_bound() {
        let h = spectrum(0.01, 10.0, 1);
        let designed = HarmonicTable::new(h.clone(), 0.0, 2.0).unwrap();
        let coarse = HarmonicTable::with_spacing(h, 0.0, 2.0, 2.0 * designed.spacing()).unwrap();
        assert_eq!(coarse.intervals() * 2, designed.intervals());
        let xs = samples(&coarse, 20_000, 5);
        let [h_max, d_max, e_h, e_d] = errors(&coarse, &xs);
        assert!(e_d > 1e-12 * d_max, "dh {e_d:e} vs {d_max:e}");
        let (b_h, b_d) = coarse.error_bound();
        assert!(e_h <= b_h + 1e-14 * h_max, "h {e_h:e} bound {b_h:e}");
        assert!(e_d <= b_d + 1e-15 * d_max, "dh {e_d:e} bound {b_d:e}");
        assert!(e_d >= 0.1 * b_d, "dh {e_d:e} bound {b_d:e}");
    }

    /// One harmonic at the largest designed step (`Omega dx / 2 = 1`): the
    /// error is inside the bound and close to it (measured 0.97 and 0.94 of
    /// it for `h` and `dh`; asserted above 0.5 and 0.1: a single harmonic
    /// meets phases near the worst one in 200 intervals, and the slope's
    /// bound uses `|T_n'| <= n^2`, reached only at the interval ends).
    #[test]
    fn single_harmonic_error_is_within_its_bound() {
        let omega = 40.0;
        let h = Harmonics {
            wavenumber: vec![omega],
            amplitude: vec![1.0],
            phase: vec![0.3],
            bandwidth: vec![1.0],
        };
        let table = HarmonicTable::with_spacing(h, 0.0, 200.0 * 2.0 / omega, 2.0 / omega).unwrap();
        assert_eq!(table.intervals(), 200);
        let xs = samples(&table, 20_000, 9);
        let [_, _, e_h, e_d] = errors(&table, &xs);
        let (b_h, b_d) = table.error_bound();
        // Round-off allowance: 1e-15 of the amplitude (1) and slope (40).
        assert!(e_h <= b_h + 1e-15 && e_h >= 0.5 * b_h, "{e_h:e} vs {b_h:e}");
        assert!(e_d <= b_d + 4e-14 && e_d >= 0.1 * b_d, "{e_d:e} vs {b_d:e}");
    }

    /// Outside the range (and for NaN) the table answers with the direct
    /// sum, bit for bit; the range's ends are inside.
    #[test]
    fn outside_the_range_is_the_direct_sum() {
        let h = spectrum(0.01, 10.0, 1);
        let table = HarmonicTable::new(h.clone(), 1.0, 3.0).unwrap();
        for x in [0.999_999, -5.0, 3.000_001, 1e6] {
            assert!(table.eval_table(x).is_none());
            let (a, b) = table.eval(x);
            let (c, d) = h.eval_direct(x);
            assert_eq!((a.to_bits(), b.to_bits()), (c.to_bits(), d.to_bits()));
        }
        assert!(table.eval_table(f64::NAN).is_none());
        assert!(table.eval(f64::NAN).0.is_nan());
        assert!(table.eval_table(1.0).is_some() && table.eval_table(3.0).is_some());
    }

    /// Determinism: tables built in any order, on any thread, are
    /// identical and give bit-identical values.
    #[test]
    fn table_is_bit_identical_across_threads_and_build_order() {
        let a = spectrum(0.01, 10.0, 1);
        let b = spectrum(0.02, 1.0, 2);
        let first = HarmonicTable::new(a.clone(), 0.0, 3.0).unwrap();
        let _other = HarmonicTable::new(b.clone(), 0.0, 3.0).unwrap();
        let (threaded, _) = std::thread::scope(|s| {
            let x = s.spawn(|| HarmonicTable::new(a.clone(), 0.0, 3.0).unwrap());
            let y = s.spawn(|| HarmonicTable::new(b.clone(), 0.0, 3.0).unwrap());
            (x.join().unwrap(), y.join().unwrap())
        });
        assert!(first == threaded);
        for x in uniforms(11, 2000).iter().map(|u| 3.0 * u) {
            let (p, q) = first.eval(x);
            let (r, t) = threaded.eval(x);
            assert_eq!((p.to_bits(), q.to_bits()), (r.to_bits(), t.to_bits()));
        }
    }

    /// Bad ranges and spacings are typed errors naming the parameter.
    #[test]
    fn bad_ranges_are_errors() {
        let h = spectrum(0.01, 10.0, 1);
        for (lo, hi, key) in [
            (1.0, 1.0, "excitation.xi_hi"),
            (2.0, 1.0, "excitation.xi_hi"),
            (0.0, f64::INFINITY, "excitation.xi_hi"),
            (f64::NAN, 1.0, "excitation.xi_lo"),
            // About 4e8 intervals: refused rather than allocated.
            (0.0, 1e6, "excitation.xi_hi"),
        ] {
            match HarmonicTable::new(h.clone(), lo, hi) {
                Err(ModelError::OutOfRange { key: k, .. }) => assert_eq!(k, key),
                other => panic!("{lo}..{hi}: {other:?}"),
            }
        }
        for dx in [0.0, -1.0, f64::NAN, 0.1] {
            assert!(matches!(
                HarmonicTable::with_spacing(h.clone(), 0.0, 1.0, dx),
                Err(ModelError::OutOfRange { key, .. }) if key == "excitation.spacing"
            ));
        }
        let mut bad = h;
        bad.amplitude[3] = f64::NAN;
        assert!(matches!(
            HarmonicTable::new(bad, 0.0, 1.0),
            Err(ModelError::OutOfRange { key, .. }) if key == "irregularity.amplitude[3]"
        ));
    }

    /// A silent rail (scale 0) tabulates as one interval of zeros.
    #[test]
    fn zero_amplitudes_give_one_interval() {
        let h = Harmonics::from_spectrum(&Psd::DB_HIGH, 255, 0.01, 10.0, 1, 0.0).unwrap();
        let table = HarmonicTable::new(h, 0.0, 10.0).unwrap();
        assert_eq!(table.intervals(), 1);
        assert_eq!(table.eval(4.2), (0.0, 0.0));
    }

    #[test]
    fn chebyshev_monomials_are_right() {
        let t = chebyshev_monomials();
        // T_7 = 64 t^7 - 112 t^5 + 56 t^3 - 7 t (Abramowitz & Stegun 22.3).
        assert_eq!(t[7][..8], [0.0, -7.0, 0.0, 56.0, 0.0, -112.0, 0.0, 64.0]);
        // T_6 = 32 t^6 - 48 t^4 + 18 t^2 - 1.
        assert_eq!(t[6][..8], [-1.0, 0.0, 18.0, 0.0, -48.0, 0.0, 32.0, 0.0]);
        // T_11 = 1024 t^11 - 2816 t^9 + 2816 t^7 - 1232 t^5 + 220 t^3 - 11 t.
        assert_eq!(
            t[11],
            [
                0.0, -11.0, 0.0, 220.0, 0.0, -1232.0, 0.0, 2816.0, 0.0, -2816.0, 0.0, 1024.0
            ]
        );
    }

    /// J_0(1) = 0.7651976865579666 and J_1(1) = 0.4400505857449335 (16
    /// digits, e.g. Abramowitz & Stegun table 9.1; compared to 1e-15
    /// relative, a few ulp), J_7(1) = 1.502325817e-6 (A&S table 9.4, 10
    /// digits given, so 1e-9 relative).
    #[test]
    fn bessel_series_matches_tables() {
        assert!((bessel_j(0, 1.0) / 0.765_197_686_557_966_6 - 1.0).abs() < 1e-15);
        assert!((bessel_j(1, 1.0) / 0.440_050_585_744_933_5 - 1.0).abs() < 1e-15);
        assert!((bessel_j(7, 1.0) / 1.502_325_817e-6 - 1.0).abs() < 1e-9);
    }

    /// The anchor groups built on rayon's threads give the serial build's
    /// bits (every coefficient of a 10 m table of the paper's spectrum).
    #[test]
    fn a_parallel_build_is_the_serial_build_bit_for_bit() {
        let h = spectrum(0.01, 10.0, 7);
        let (lo, hi) = (-1.0, 9.0);
        let dx = design_spacing(&h, hi - lo);
        let n = ((hi - lo) / dx).ceil() as usize;
        assert!(
            n * h.len() >= PARALLEL_WORK,
            "the case must take the parallel path"
        );
        let serial = build_groups(&h, lo, dx, n, false);
        let parallel = build_groups(&h, lo, dx, n, true);
        let bits =
            |c: &[[f64; NC]]| -> Vec<u64> { c.iter().flatten().map(|v| v.to_bits()).collect() };
        assert_eq!(bits(&serial), bits(&parallel));
    }
}
