//! The contact filter: the contact patch averages the wear over its length,
//! and the wheel sees the rail profile through the same averaging
//! (GROWTH.md section 1, step 3).

use std::f64::consts::PI;

use realfft::RealFftPlanner;
use realfft::num_complex::Complex;
use serde::{Deserialize, Serialize};

use crate::bessel::bessel_j1;
use crate::error::GrowthError;

/// The weighting of the contact patch over `[-a, a]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FilterKind {
    /// Semi-elliptic (Hertzian) pressure weighting: transfer function
    /// `2 J_1(k a) / (k a)` in wavenumber `k`.
    Hertzian,
    /// Uniform weighting: transfer function `sin(k a) / (k a)`.
    Uniform,
    /// No averaging (a point contact): transfer function 1.
    None,
}

/// The contact filter as a study file gives it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct FilterSpec {
    /// The weighting (default `hertzian`).
    pub kind: FilterKind,
    /// Contact half-length a \[m\] at the reference load (default 6e-3,
    /// range 1e-3 to 20e-3).
    pub half_length: f64,
    /// Whether `a` grows with the static wheel load of each passage as in
    /// Hertz's law, `a = a_ref (P / P_ref)^(1/3)` (default false: a constant `a`).
    #[serde(default)]
    pub scale_with_load: bool,
    /// Reference load P_ref \[N\] of `half_length`, used with
    /// `scale_with_load` (default 50e3).
    #[serde(default = "default_reference_load")]
    pub reference_load: f64,
}

fn default_reference_load() -> f64 {
    50e3
}

impl Default for FilterSpec {
    fn default() -> Self {
        Self {
            kind: FilterKind::Hertzian,
            half_length: 6e-3,
            scale_with_load: false,
            reference_load: default_reference_load(),
        }
    }
}

impl FilterSpec {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`GrowthError::OutOfRange`] naming the key.
    pub fn validate(&self, key: &str) -> Result<(), GrowthError> {
        if !(1e-3..=20e-3).contains(&self.half_length) {
            return Err(GrowthError::OutOfRange {
                key: format!("{key}.half_length"),
                value: self.half_length,
                valid: "a contact half-length in [1e-3, 20e-3] m",
            });
        }
        if !(self.reference_load.is_finite() && self.reference_load > 0.0) {
            return Err(GrowthError::OutOfRange {
                key: format!("{key}.reference_load"),
                value: self.reference_load,
                valid: "a positive load in N",
            });
        }
        Ok(())
    }

    /// The filter of a passage with static wheel load `load` \[N\].
    #[must_use]
    pub fn for_load(&self, load: f64) -> ContactFilter {
        let a = if self.scale_with_load {
            self.half_length * (load / self.reference_load).cbrt()
        } else {
            self.half_length
        };
        ContactFilter {
            kind: self.kind,
            half_length: a,
        }
    }
}

/// A contact filter of a given half-length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactFilter {
    /// The weighting.
    pub kind: FilterKind,
    /// Half-length a \[m\].
    pub half_length: f64,
}

impl ContactFilter {
    /// The transfer function at wavenumber `k` [rad/m] (real: the
    /// weightings are symmetric), 1 at `k = 0`.
    #[must_use]
    pub fn transfer(&self, k: f64) -> f64 {
        let ka = k * self.half_length;
        if ka.abs() < 1e-8 {
            return 1.0;
        }
        match self.kind {
            FilterKind::Hertzian => 2.0 * bessel_j1(ka) / ka,
            FilterKind::Uniform => ka.sin() / ka,
            FilterKind::None => 1.0,
        }
    }

    /// The transfer function at wavelength `lambda` \[m\].
    #[must_use]
    pub fn transfer_at_wavelength(&self, lambda: f64) -> f64 {
        self.transfer(2.0 * PI / lambda)
    }

    /// Filters `signal`, sampled at spacing `dx` \[m\], with the exact
    /// transfer function ([`PlannedFilter::apply`], planned for this one
    /// signal; a loop that filters many signals of one length plans once).
    #[must_use]
    pub fn apply(&self, signal: &[f64], dx: f64) -> Vec<f64> {
        PlannedFilter::new(*self, signal.len(), dx).apply(signal)
    }
}

/// A [`ContactFilter`] planned for signals of `n` samples at spacing `dx`
/// \[m\]: the FFTs of the even extension (length `2 n`) planned and the
/// transfer function at each of its bins evaluated once (a Hertzian bin
/// costs a Bessel function, about a hundred sines and cosines).
#[derive(Clone)]
pub struct PlannedFilter {
    filter: ContactFilter,
    n: usize,
    dx: f64,
    forward: std::sync::Arc<dyn realfft::RealToComplex<f64>>,
    inverse: std::sync::Arc<dyn realfft::ComplexToReal<f64>>,
    transfer: Vec<f64>,
}

impl std::fmt::Debug for PlannedFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlannedFilter")
            .field("filter", &self.filter)
            .field("n", &self.n)
            .finish_non_exhaustive()
    }
}

impl PlannedFilter {
    /// `filter` planned for `n` samples at spacing `dx` \[m\].
    #[must_use]
    pub fn new(filter: ContactFilter, n: usize, dx: f64) -> Self {
        let m = (2 * n).max(2);
        let mut planner = RealFftPlanner::<f64>::new();
        let forward = planner.plan_fft_forward(m);
        let inverse = planner.plan_fft_inverse(m);
        let length = m as f64 * dx;
        let transfer = (0..=m / 2)
            .map(|j| filter.transfer(2.0 * PI * j as f64 / length))
            .collect();
        Self {
            filter,
            n,
            dx,
            forward,
            inverse,
            transfer,
        }
    }

    /// Filters `signal` (of the planned length) with the exact transfer
    /// function: the signal is reflected evenly about its ends (length
    /// `2 n`, so that the periodic extension is continuous), taken to the
    /// wavenumber domain, multiplied by [`ContactFilter::transfer`] and
    /// brought back. The mean is kept exactly (the transfer is 1 at `k =
    /// 0`), so the filter neither adds nor removes mass. A signal of
    /// another length is planned anew.
    #[must_use]
    pub fn apply(&self, signal: &[f64]) -> Vec<f64> {
        let n = signal.len();
        if n < 2 || self.filter.kind == FilterKind::None {
            return signal.to_vec();
        }
        if n != self.n {
            return ContactFilter::apply(&self.filter, signal, self.dx);
        }
        let m = 2 * n;
        let mut buffer: Vec<f64> = signal.iter().chain(signal.iter().rev()).copied().collect();
        let mut spectrum = self.forward.make_output_vec();
        if self.forward.process(&mut buffer, &mut spectrum).is_err() {
            return signal.to_vec();
        }
        // The even extension about the half-sample point has a half-sample
        // shift; its transform is real up to that phase, and the transfer
        // function is real, so multiplying bin by bin is exact.
        for (c, t) in spectrum.iter_mut().zip(&self.transfer) {
            *c *= *t;
        }
        // The Nyquist bin (and the DC bin) must stay real for the inverse.
        if let Some(last) = spectrum.last_mut() {
            *last = Complex::new(last.re, 0.0);
        }
        spectrum[0] = Complex::new(spectrum[0].re, 0.0);
        let mut out = self.inverse.make_output_vec();
        if self.inverse.process(&mut spectrum, &mut out).is_err() {
            return signal.to_vec();
        }
        let scale = 1.0 / m as f64;
        out.truncate(n);
        for v in &mut out {
            *v *= scale;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::{ContactFilter, FilterKind, PlannedFilter};

    /// A filter planned once serves every signal of its length with the
    /// one-off filter's bits (the loop plans each traffic entry's filter
    /// once per study), and plans anew for a signal of another length.
    #[test]
    fn a_planned_filter_keeps_the_one_off_filters_bits() {
        let f = filter(FilterKind::Hertzian);
        let dx = 1e-3;
        let planned = PlannedFilter::new(f, 500, dx);
        for (n, lambda) in [(500, 0.031), (500, 0.05), (333, 0.02)] {
            let x: Vec<f64> = (0..n)
                .map(|i| (2.0 * std::f64::consts::PI * i as f64 * dx / lambda).sin())
                .collect();
            let once = f.apply(&x, dx);
            let reused = planned.apply(&x);
            assert_eq!(once.len(), n);
            assert!(
                once.iter()
                    .zip(&reused)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            );
        }
    }

    fn filter(kind: FilterKind) -> ContactFilter {
        ContactFilter {
            kind,
            half_length: 6e-3,
        }
    }

    /// GROWTH.md section 3, reference 1: for a = 6 mm the Hertzian filter is
    /// 0.8690 at 36 mm and 0.7414 at 25 mm with its first zero at 9.839 mm;
    /// the uniform one 0.8270 and 0.6618 with its first zero at 12.00 mm
    /// (analytic values given to four digits: tolerance half a unit in the
    /// last digit).
    #[test]
    fn contact_filter_matches_growth_md_reference_values() {
        let h = filter(FilterKind::Hertzian);
        assert!((h.transfer_at_wavelength(0.036) - 0.8690).abs() < 5e-5);
        assert!((h.transfer_at_wavelength(0.025) - 0.7414).abs() < 5e-5);
        let u = filter(FilterKind::Uniform);
        assert!((u.transfer_at_wavelength(0.036) - 0.8270).abs() < 5e-5);
        assert!((u.transfer_at_wavelength(0.025) - 0.6618).abs() < 5e-5);
        // First zeros: the sign changes across 9.839 mm (Hertz) and 12.00 mm
        // (uniform) within half a micrometre.
        assert!(h.transfer_at_wavelength(0.009_839_5) > 0.0);
        assert!(h.transfer_at_wavelength(0.009_838_5) < 0.0);
        assert!(u.transfer_at_wavelength(0.012_000_5) > 0.0);
        assert!(u.transfer_at_wavelength(0.011_999_5) < 0.0);
    }

    /// Applied to a sampled harmonic, the filter scales it by its transfer
    /// function (in the interior, away from the reflected ends) and keeps
    /// the mean to round-off.
    #[test]
    fn applied_filter_scales_a_harmonic_by_its_transfer_function() {
        let dx = 1e-3;
        let n = 4000;
        let lambda = 0.025;
        let x: Vec<f64> = (0..n).map(|i| i as f64 * dx).collect();
        let signal: Vec<f64> = x
            .iter()
            .map(|x| 1.0 + (2.0 * std::f64::consts::PI * x / lambda).sin())
            .collect();
        let h = filter(FilterKind::Hertzian);
        let out = h.apply(&signal, dx);
        let g = h.transfer_at_wavelength(lambda);
        for i in 500..n - 500 {
            let expected = 1.0 + g * (2.0 * std::f64::consts::PI * x[i] / lambda).sin();
            assert!(
                (out[i] - expected).abs() < 2e-3,
                "at {i}: {} vs {expected}",
                out[i]
            );
        }
        let mean_in: f64 = signal.iter().sum::<f64>();
        let mean_out: f64 = out.iter().sum::<f64>();
        assert!((mean_in - mean_out).abs() < 1e-9 * mean_in.abs());
    }
}
