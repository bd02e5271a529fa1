//! One-third-octave wavelength bands and the roughness level spectrum
//! `L_r = 10 log10(r_rms^2 / r_0^2)` dB re `r_0 = 1 um` (the
//! track-acoustics convention, as in EN 15610).

use std::f64::consts::PI;

use realfft::RealFftPlanner;
use serde::Serialize;

/// Reference roughness r_0 = 1 um \[m\].
pub const REFERENCE_ROUGHNESS: f64 = 1e-6;

/// Level \[dB\] reported for a band without any roughness (mean square
/// below 1e-40 m^2), so that a smooth rail still gives finite numbers.
pub const FLOOR_LEVEL: f64 = -280.0;

/// One one-third-octave wavelength band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Band {
    /// Centre wavelength \[m\]: `10^(j/10)` m, the preferred series
    /// (..., 0.01, 0.0125, 0.016, 0.02, 0.025, 0.0315, 0.04, 0.05, ...).
    pub centre: f64,
    /// Lower edge `centre 10^(-1/20)` \[m\].
    pub lower: f64,
    /// Upper edge `centre 10^(1/20)` \[m\].
    pub upper: f64,
}

/// The bands whose centres lie in `[lo, hi]` \[m\] (to within the rounding
/// of the nominal centres, 2.3 %), shortest first.
#[must_use]
pub fn third_octave_bands(lo: f64, hi: f64) -> Vec<Band> {
    // The nominal centres are rounded (5 cm for 10^-1.3 = 5.012 cm): a
    // limit within 0.1 of a step of a centre includes it.
    let j_lo = (10.0 * lo.log10() - 0.1).ceil() as i32;
    let j_hi = (10.0 * hi.log10() + 0.1).floor() as i32;
    (j_lo..=j_hi)
        .map(|j| {
            let centre = 10f64.powf(f64::from(j) / 10.0);
            Band {
                centre,
                lower: centre * 10f64.powf(-0.05),
                upper: centre * 10f64.powf(0.05),
            }
        })
        .collect()
}

/// Computes roughness levels of profiles on a fixed grid (the FFT planned once).
pub struct LevelSpectrum {
    bands: Vec<Band>,
    window: Vec<f64>,
    window_power: f64,
    /// For each band, the FFT bins inside it.
    bins: Vec<std::ops::Range<usize>>,
    fft: std::sync::Arc<dyn realfft::RealToComplex<f64>>,
}

impl std::fmt::Debug for LevelSpectrum {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LevelSpectrum")
            .field("bands", &self.bands)
            .finish()
    }
}

impl LevelSpectrum {
    /// For profiles of `n` samples at spacing `dx` \[m\] and the bands
    /// `bands`. The profile's deviation from its mean is Hann-windowed; the
    /// band mean square is the one-sided periodogram summed over the FFT
    /// bins whose wavelength `n dx / j` lies in the band, normalised by the
    /// window's power, so that a harmonic of amplitude `A` well inside a
    /// band gives `A^2 / 2`.
    #[must_use]
    pub fn new(n: usize, dx: f64, bands: Vec<Band>) -> Self {
        let window: Vec<f64> = (0..n)
            .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos())
            .collect();
        let window_power = window.iter().map(|w| w * w).sum::<f64>();
        let length = n as f64 * dx;
        let bins = bands
            .iter()
            .map(|b| {
                // lambda_j = L / j in [lower, upper)  <=>  j in (L/upper, L/lower].
                let first = (length / b.upper).floor() as usize + 1;
                let last = ((length / b.lower).floor() as usize + 1).min(n / 2 + 1);
                first.min(last)..last
            })
            .collect();
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n.max(2));
        Self {
            bands,
            window,
            window_power,
            bins,
            fft,
        }
    }

    /// The bands.
    #[must_use]
    pub fn bands(&self) -> &[Band] {
        &self.bands
    }

    /// The band mean squares \[m^2\] of `profile`'s deviation from its mean.
    #[must_use]
    pub fn mean_squares(&self, profile: &[f64]) -> Vec<f64> {
        let n = profile.len();
        if n != self.window.len() || n < 2 {
            return vec![0.0; self.bands.len()];
        }
        let mean = profile.iter().sum::<f64>() / n as f64;
        let mut buffer: Vec<f64> = profile
            .iter()
            .zip(&self.window)
            .map(|(r, w)| (r - mean) * w)
            .collect();
        let mut spectrum = self.fft.make_output_vec();
        if self.fft.process(&mut buffer, &mut spectrum).is_err() {
            return vec![0.0; self.bands.len()];
        }
        let norm = 2.0 / (n as f64 * self.window_power);
        self.bins
            .iter()
            .map(|range| {
                range
                    .clone()
                    .filter_map(|j| spectrum.get(j))
                    .map(|c| c.norm_sqr() * norm)
                    .sum()
            })
            .collect()
    }

    /// The band levels L_r \[dB re 1 um\] of `profile`.
    #[must_use]
    pub fn levels(&self, profile: &[f64]) -> Vec<f64> {
        self.mean_squares(profile).into_iter().map(level).collect()
    }
}

/// `10 log10(ms / r_0^2)` \[dB\], floored at [`FLOOR_LEVEL`].
#[must_use]
pub fn level(mean_square: f64) -> f64 {
    if mean_square > 1e-40 {
        10.0 * (mean_square / (REFERENCE_ROUGHNESS * REFERENCE_ROUGHNESS)).log10()
    } else {
        FLOOR_LEVEL
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The preferred centres from 1 cm to 5 cm: 1, 1.25, 1.6, 2, 2.5,
    /// 3.15, 4, 5 cm (rounded series; exact values are powers of 10^0.1).
    #[test]
    fn band_centres_follow_the_preferred_series() {
        let b = third_octave_bands(0.01, 0.05);
        let c: Vec<f64> = b.iter().map(|b| (b.centre * 1e4).round() / 1e2).collect();
        assert_eq!(c, [1.0, 1.26, 1.58, 2.0, 2.51, 3.16, 3.98, 5.01]);
    }

    /// A 1 um harmonic at a band centre gives 10 log10(1/2) = -3.01 dB in
    /// its band (Hann leakage stays inside a band many bins wide) and
    /// much less in the others.
    #[test]
    fn one_micrometre_harmonic_reads_minus_three_decibels() {
        let n = 10_001;
        let dx = 1e-3;
        let lambda = 0.05;
        let p: Vec<f64> = (0..n)
            .map(|i| 1e-6 * (2.0 * PI * i as f64 * dx / lambda).sin())
            .collect();
        let s = LevelSpectrum::new(n, dx, third_octave_bands(0.01, 0.5));
        let l = s.levels(&p);
        let k = s
            .bands()
            .iter()
            .position(|b| (b.centre - 0.05).abs() < 1e-3)
            .unwrap();
        assert!((l[k] - (-3.0103)).abs() < 0.02, "{}", l[k]);
        for (i, v) in l.iter().enumerate() {
            if i != k {
                assert!(*v < l[k] - 30.0, "band {i}: {v}");
            }
        }
    }
}
