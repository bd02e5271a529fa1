//! Rail vertical irregularity `h(xi)` (paper 2.2.1, MODEL.md section 5.1):
//! a seeded sum of harmonics drawn from a one-sided PSD, or a measured profile.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{ModelError, finite, non_negative, positive};
use crate::irregularity_table::HarmonicTable;

/// A one-sided power spectral density `S(Omega)` of the vertical profile in
/// the distance domain [m^2 / (rad/m)], `Omega` in rad/m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Psd {
    /// The DB (German) vertical spectrum
    /// `S = A_v Omega_c^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2))`
    /// (SIMPACK "DB - vertical"; the paper's filter of eq. 7).
    Db {
        /// Roughness A_v [m rad] (high level 1.080e-6, low level 4.032e-7).
        a_v: f64,
        /// Corner wavenumber Omega_c [rad/m] (0.8246).
        omega_c: f64,
        /// Corner wavenumber Omega_r [rad/m] (0.0206).
        omega_r: f64,
    },
    /// The paper's filter `F(j W) = (b0 + b1 j W) / (a0 + a1 j W + (j W)^2)`,
    /// `S = |F|^2`. The DB spectrum is `a0 = Omega_r Omega_c`,
    /// `a1 = Omega_r + Omega_c`, `b0 = Omega_c sqrt(A_v)`, `b1 = 0`.
    Filter {
        /// Numerator constant b0 (units such that `S = |F|^2` is in m^2/(rad/m)).
        b0: f64,
        /// Numerator coefficient b1 of `j W`.
        b1: f64,
        /// Denominator constant a0 [(rad/m)^2].
        a0: f64,
        /// Denominator coefficient a1 of `j W` [rad/m].
        a1: f64,
    },
}

impl Psd {
    /// The DB high-level vertical spectrum (the paper's).
    pub const DB_HIGH: Self = Self::Db {
        a_v: 1.080e-6,
        omega_c: 0.8246,
        omega_r: 0.0206,
    };
    /// The DB low-level vertical spectrum.
    pub const DB_LOW: Self = Self::Db {
        a_v: 4.032e-7,
        omega_c: 0.8246,
        omega_r: 0.0206,
    };

    /// `S(Omega)` [m^2/(rad/m)].
    #[must_use]
    pub fn density(&self, omega: f64) -> f64 {
        let w2 = omega * omega;
        match *self {
            Self::Db {
                a_v,
                omega_c,
                omega_r,
            } => a_v * omega_c * omega_c / ((w2 + omega_r * omega_r) * (w2 + omega_c * omega_c)),
            Self::Filter { b0, b1, a0, a1 } => {
                (b0 * b0 + b1 * b1 * w2) / ((a0 - w2) * (a0 - w2) + a1 * a1 * w2)
            }
        }
    }

    /// The variance `int S dOmega` over `[lo, hi]` [m^2], by composite
    /// 16-point Gauss-Legendre in `ln Omega` over 64 panels (exact to
    /// round-off for these smooth rational spectra).
    #[must_use]
    pub fn band_variance(&self, lo: f64, hi: f64) -> f64 {
        // Gauss-Legendre nodes/weights on [-1, 1] (8 symmetric pairs).
        const X: [f64; 8] = [
            0.095_012_509_837_637_44,
            0.281_603_550_779_258_9,
            0.458_016_777_657_227_4,
            0.617_876_244_402_643_7,
            0.755_404_408_355_003,
            0.865_631_202_387_831_7,
            0.944_575_023_073_232_6,
            0.989_400_934_991_649_9,
        ];
        const W: [f64; 8] = [
            0.189_450_610_455_068_5,
            0.182_603_415_044_923_6,
            0.169_156_519_395_002_5,
            0.149_595_988_816_576_7,
            0.124_628_971_255_533_9,
            0.095_158_511_682_492_8,
            0.062_253_523_938_647_9,
            0.027_152_459_411_754_1,
        ];
        let (a, b) = (lo.ln(), hi.ln());
        let panels = 64;
        let width = (b - a) / f64::from(panels);
        let mut sum = 0.0;
        for p in 0..panels {
            let mid = a + (f64::from(p) + 0.5) * width;
            for (x, w) in X.iter().zip(W) {
                for u in [mid - 0.5 * width * x, mid + 0.5 * width * x] {
                    let omega = u.exp();
                    sum += w * self.density(omega) * omega;
                }
            }
        }
        sum * 0.5 * width
    }

    fn validate(&self) -> Result<(), ModelError> {
        match *self {
            Self::Db {
                a_v,
                omega_c,
                omega_r,
            } => {
                positive("irregularity.psd.a_v", a_v)?;
                positive("irregularity.psd.omega_c", omega_c)?;
                positive("irregularity.psd.omega_r", omega_r)?;
            }
            Self::Filter { b0, b1, a0, a1 } => {
                finite("irregularity.psd.b0", b0)?;
                finite("irregularity.psd.b1", b1)?;
                positive("irregularity.psd.a0", a0)?;
                positive("irregularity.psd.a1", a1)?;
            }
        }
        Ok(())
    }
}

/// Where the rail irregularity comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
#[non_exhaustive]
pub enum IrregularitySpec {
    /// A perfectly smooth rail, `h = 0`.
    None,
    /// A quasi-stochastic profile: `harmonics` harmonics log-spaced over the
    /// wavelength band, amplitudes `A_k = scale sqrt(2 S(Omega_k) dOmega_k)`,
    /// phases uniform from a seeded ChaCha8 stream.
    Spectrum {
        /// The one-sided PSD.
        psd: Psd,
        /// Number of harmonics n (paper: 255).
        harmonics: usize,
        /// Shortest wavelength lambda_min \[m\] (> 0).
        wavelength_min: f64,
        /// Longest wavelength lambda_max \[m\] (> lambda_min).
        wavelength_max: f64,
        /// Seed of the phase generator.
        seed: u64,
        /// Amplitude scale (paper: 1, and 0.1 "after grinding") [-] (>= 0).
        scale: f64,
    },
    /// A measured profile: a text file of `xi h` pairs [m, m] (comma or
    /// white-space separated, `#` comments, an optional header line), strictly
    /// increasing in `xi`, interpolated by a natural cubic spline; `h` is
    /// held at its end values outside the file's range.
    Profile {
        /// The file (relative paths are resolved by the caller, usually
        /// against the scenario file's folder).
        path: PathBuf,
        /// Amplitude scale [-] (>= 0).
        scale: f64,
    },
}

/// Most harmonics of a spectrum (`irregularity.harmonics`; the paper uses
/// 255): the harmonics and the run's table of them grow with the count,
/// and 1e4 already resolve the 1 cm to 1 m band to 0.07 % in wavenumber.
pub const MAX_HARMONICS: usize = 10_000;

/// The realised harmonics: `h(xi) = sum_k A_k sin(Omega_k xi + theta_k)`.
/// Exportable, so another program can rebuild exactly the same profile.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Harmonics {
    /// Wavenumbers Omega_k [rad/m], increasing.
    pub wavenumber: Vec<f64>,
    /// Amplitudes A_k \[m\].
    pub amplitude: Vec<f64>,
    /// Phases theta_k \[rad\] in [0, 2 pi).
    pub phase: Vec<f64>,
    /// Band widths dOmega_k [rad/m] the amplitudes were computed with.
    pub bandwidth: Vec<f64>,
}

impl Harmonics {
    /// Draws the harmonics of a spectrum (MODEL.md 5.1). The band of
    /// harmonic k runs between the geometric mid-points of its neighbours;
    /// the first and last bands are clipped to the wavelength band, so the
    /// bands tile `[2 pi / lambda_max, 2 pi / lambda_min]` exactly.
    ///
    /// # Errors
    /// [`ModelError`] naming the parameter: zero harmonics, a wavelength band
    /// that is empty or not positive, a bad PSD or scale.
    pub fn from_spectrum(
        psd: &Psd,
        harmonics: usize,
        wavelength_min: f64,
        wavelength_max: f64,
        seed: u64,
        scale: f64,
    ) -> Result<Self, ModelError> {
        psd.validate()?;
        if harmonics == 0 || harmonics > MAX_HARMONICS {
            return Err(ModelError::OutOfRange {
                key: "irregularity.harmonics".into(),
                value: harmonics as f64,
                valid: "an integer >= 1 and <= 10000 (MAX_HARMONICS)",
            });
        }
        positive("irregularity.wavelength_min", wavelength_min)?;
        positive("irregularity.wavelength_max", wavelength_max)?;
        if wavelength_min >= wavelength_max {
            return Err(ModelError::OutOfRange {
                key: "irregularity.wavelength_min".into(),
                value: wavelength_min,
                valid: "a wavelength below irregularity.wavelength_max",
            });
        }
        non_negative("irregularity.scale", scale)?;
        let lo = 2.0 * PI / wavelength_max;
        let hi = 2.0 * PI / wavelength_min;
        let n = harmonics;
        let wavenumber: Vec<f64> = if n == 1 {
            vec![(lo * hi).sqrt()]
        } else {
            (0..n)
                .map(|k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64))
                .collect()
        };
        let edge = |k: usize| -> f64 {
            if k == 0 {
                lo
            } else if k == n {
                hi
            } else {
                (wavenumber[k - 1] * wavenumber[k]).sqrt()
            }
        };
        let bandwidth: Vec<f64> = (0..n).map(|k| edge(k + 1) - edge(k)).collect();
        let amplitude = wavenumber
            .iter()
            .zip(&bandwidth)
            .map(|(w, dw)| scale * (2.0 * psd.density(*w) * dw).sqrt())
            .collect();
        let mut rng = PhaseStream::new(seed);
        let phase = (0..n).map(|_| rng.next_phase()).collect();
        Ok(Self {
            wavenumber,
            amplitude,
            phase,
            bandwidth,
        })
    }

    /// Number of harmonics.
    #[must_use]
    pub fn len(&self) -> usize {
        self.wavenumber.len()
    }

    /// Whether there are no harmonics.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.wavenumber.is_empty()
    }

    /// The variance of the realised profile, `sum A_k^2 / 2` [m^2].
    #[must_use]
    pub fn variance(&self) -> f64 {
        self.amplitude.iter().map(|a| 0.5 * a * a).sum()
    }

    /// `h(xi)` \[m\] and `dh/dxi` [-] by the direct sum (the reference evaluation).
    #[must_use]
    pub fn eval_direct(&self, xi: f64) -> (f64, f64) {
        let mut h = 0.0;
        let mut dh = 0.0;
        for ((w, a), p) in self.wavenumber.iter().zip(&self.amplitude).zip(&self.phase) {
            let (s, c) = (w * xi + p).sin_cos();
            h += a * s;
            dh += a * w * c;
        }
        (h, dh)
    }
}

/// Phases uniform in `[0, 2 pi)` from ChaCha8, seeded through SplitMix64 so
/// that the stream depends only on the seed and these two published
/// algorithms (not on a library's seeding helper, which may change).
struct PhaseStream {
    rng: ChaCha8Rng,
}

impl PhaseStream {
    fn new(seed: u64) -> Self {
        let mut state = seed;
        let mut bytes = [0u8; 32];
        for chunk in bytes.chunks_exact_mut(8) {
            // SplitMix64 (Steele, Lea & Flood 2014).
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            chunk.copy_from_slice(&z.to_le_bytes());
        }
        Self {
            rng: ChaCha8Rng::from_seed(bytes),
        }
    }

    fn next_phase(&mut self) -> f64 {
        // 53 random bits to a double in [0, 1).
        let u = (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        2.0 * PI * u
    }
}

/// A measured profile `h(xi)` as a natural cubic spline.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    xi: Vec<f64>,
    h: Vec<f64>,
    /// Second derivatives at the knots.
    m: Vec<f64>,
}

impl Profile {
    /// A spline through `(xi, h)` samples, `xi` strictly increasing, at
    /// least two points, all finite.
    ///
    /// # Errors
    /// [`ModelError::Profile`] naming the file (`source`) and the offending line.
    pub fn new(xi: Vec<f64>, h: Vec<f64>, source: &Path) -> Result<Self, ModelError> {
        let bad = |line: usize, reason: &str| ModelError::Profile {
            path: source.to_path_buf(),
            line,
            reason: reason.to_string(),
        };
        if xi.len() < 2 || xi.len() != h.len() {
            return Err(bad(0, "needs at least two (xi, h) points"));
        }
        for i in 1..xi.len() {
            if xi[i] <= xi[i - 1] {
                return Err(bad(i + 1, "xi must be strictly increasing"));
            }
        }
        let n = xi.len();
        // Natural spline: tridiagonal system for the second derivatives.
        let mut m = vec![0.0; n];
        if n > 2 {
            let mut c_prime = vec![0.0; n];
            let mut d_prime = vec![0.0; n];
            for i in 1..n - 1 {
                let h0 = xi[i] - xi[i - 1];
                let h1 = xi[i + 1] - xi[i];
                let a = h0 / 6.0;
                let b = (h0 + h1) / 3.0;
                let c = h1 / 6.0;
                let d = (h[i + 1] - h[i]) / h1 - (h[i] - h[i - 1]) / h0;
                let denom = b - a * c_prime[i - 1];
                c_prime[i] = c / denom;
                d_prime[i] = (d - a * d_prime[i - 1]) / denom;
            }
            for i in (1..n - 1).rev() {
                m[i] = d_prime[i] - c_prime[i] * m[i + 1];
            }
        }
        Ok(Self { xi, h, m })
    }

    /// Reads a profile file (see [`IrregularitySpec::Profile`]).
    ///
    /// # Errors
    /// [`ModelError::Profile`] naming the file and line.
    pub fn from_file(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Profile {
            path: path.to_path_buf(),
            line: 0,
            reason: e.to_string(),
        })?;
        let mut xi = Vec::new();
        let mut h = Vec::new();
        let mut header_allowed = true;
        for (index, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let fields: Vec<&str> = line
                .split(|c: char| c == ',' || c.is_whitespace())
                .filter(|f| !f.is_empty())
                .collect();
            let parsed: Option<Vec<f64>> = fields.iter().map(|f| f.parse::<f64>().ok()).collect();
            match parsed {
                Some(v) if v.len() == 2 && v.iter().all(|x| x.is_finite()) => {
                    xi.push(v[0]);
                    h.push(v[1]);
                }
                None if header_allowed => {}
                _ => {
                    return Err(ModelError::Profile {
                        path: path.to_path_buf(),
                        line: index + 1,
                        reason: format!("expected two finite numbers `xi h`, found `{line}`"),
                    });
                }
            }
            header_allowed = false;
        }
        Self::new(xi, h, path)
    }

    /// `h(xi)` \[m\] and `dh/dxi` [-].
    #[must_use]
    pub fn eval(&self, x: f64) -> (f64, f64) {
        let n = self.xi.len();
        if x <= self.xi[0] {
            return (self.h[0], 0.0);
        }
        if x >= self.xi[n - 1] {
            return (self.h[n - 1], 0.0);
        }
        let i = self
            .xi
            .partition_point(|&k| k <= x)
            .saturating_sub(1)
            .min(n - 2);
        let (x0, x1) = (self.xi[i], self.xi[i + 1]);
        let w = x1 - x0;
        let a = (x1 - x) / w;
        let b = (x - x0) / w;
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        let h = a * self.h[i]
            + b * self.h[i + 1]
            + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * w * w / 6.0;
        let dh = (self.h[i + 1] - self.h[i]) / w
            + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * w / 6.0;
        (h, dh)
    }
}

/// A realised, validated rail irregularity.
#[derive(Debug, Clone, PartialEq)]
pub enum Irregularity {
    /// `h = 0`.
    Smooth,
    /// A sum of harmonics.
    Harmonic(Harmonics),
    /// A measured profile, scaled.
    Measured {
        /// The spline.
        profile: Profile,
        /// Amplitude scale.
        scale: f64,
    },
    /// A sum of harmonics with a precomputed table over a range (the same
    /// profile as [`Harmonic`](Self::Harmonic) to about 1e-13 of its
    /// amplitude, O(1) per evaluation; see [`HarmonicTable`]). Shared by
    /// clones.
    Tabulated(Arc<HarmonicTable>),
}

impl Irregularity {
    /// Realises `spec`.
    ///
    /// # Errors
    /// [`ModelError`] naming the parameter, or the profile file's problem.
    pub fn new(spec: &IrregularitySpec) -> Result<Self, ModelError> {
        match spec {
            IrregularitySpec::None => Ok(Self::Smooth),
            IrregularitySpec::Spectrum {
                psd,
                harmonics,
                wavelength_min,
                wavelength_max,
                seed,
                scale,
            } => Ok(Self::Harmonic(Harmonics::from_spectrum(
                psd,
                *harmonics,
                *wavelength_min,
                *wavelength_max,
                *seed,
                *scale,
            )?)),
            IrregularitySpec::Profile { path, scale } => {
                non_negative("irregularity.scale", *scale)?;
                Ok(Self::Measured {
                    profile: Profile::from_file(path)?,
                    scale: *scale,
                })
            }
        }
    }

    /// `h(xi)` \[m\] and `dh/dxi` [-].
    #[must_use]
    #[inline]
    pub fn eval(&self, xi: f64) -> (f64, f64) {
        match self {
            Self::Smooth => (0.0, 0.0),
            Self::Harmonic(h) => h.eval_direct(xi),
            Self::Measured { profile, scale } => {
                let (h, dh) = profile.eval(xi);
                (scale * h, scale * dh)
            }
            Self::Tabulated(table) => table.eval(xi),
        }
    }

    /// `h(xi)` \[m\] and `dh/dxi` \[-\] by the reference evaluation: as
    /// [`eval`](Self::eval), but a tabulated profile is summed directly
    /// ([`Harmonics::eval_direct`]). What depends on it (the starting
    /// equilibrium) is then the same, bit for bit, whether or not and over
    /// which range the profile was tabulated.
    #[must_use]
    pub fn eval_reference(&self, xi: f64) -> (f64, f64) {
        match self {
            Self::Tabulated(table) => table.harmonics().eval_direct(xi),
            other => other.eval(xi),
        }
    }

    /// The harmonics, when the profile is a sum of them.
    #[must_use]
    pub fn harmonics(&self) -> Option<&Harmonics> {
        match self {
            Self::Harmonic(h) => Some(h),
            Self::Tabulated(table) => Some(table.harmonics()),
            _ => None,
        }
    }

    /// A sum of harmonics made fast over `[xi_lo, xi_hi]` \[m\] by a table
    /// ([`Tabulated`](Self::Tabulated)); outside the range evaluations fall
    /// back to the direct sum. A table that already covers the range is
    /// kept; a smooth rail or a measured profile is returned unchanged.
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] for a range that is not finite and
    /// increasing, or too long to tabulate (see [`HarmonicTable::new`]).
    pub fn with_table(self, xi_lo: f64, xi_hi: f64) -> Result<Self, ModelError> {
        crate::irregularity_table::check_range(xi_lo, xi_hi)?;
        match self {
            Self::Harmonic(h) => Ok(Self::Tabulated(Arc::new(HarmonicTable::new(
                h, xi_lo, xi_hi,
            )?))),
            Self::Tabulated(table) if !table.covers(xi_lo, xi_hi) => Ok(Self::Tabulated(Arc::new(
                HarmonicTable::new(table.harmonics().clone(), xi_lo, xi_hi)?,
            ))),
            other => Ok(other),
        }
    }

    /// The table, when the profile is tabulated.
    #[must_use]
    pub fn table(&self) -> Option<&HarmonicTable> {
        match self {
            Self::Tabulated(table) => Some(table),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn db(n: usize, lmin: f64, lmax: f64) -> Harmonics {
        Harmonics::from_spectrum(&Psd::DB_HIGH, n, lmin, lmax, 7, 1.0).unwrap()
    }

    /// The DB spectrum written as the paper's filter (MODEL.md 5.1) gives
    /// the same density (1e-12 relative: the same rational function).
    #[test]
    fn db_equals_its_filter_form() {
        let (a_v, wc, wr) = (1.080e-6_f64, 0.8246, 0.0206);
        let filter = Psd::Filter {
            b0: wc * a_v.sqrt(),
            b1: 0.0,
            a0: wr * wc,
            a1: wr + wc,
        };
        for &w in &[0.01, 0.5, 3.0, 100.0, 600.0] {
            let (a, b) = (Psd::DB_HIGH.density(w), filter.density(w));
            assert!((a - b).abs() <= 1e-12 * a, "{w}: {a} vs {b}");
        }
    }

    /// The band variance by quadrature matches the DB spectrum's closed
    /// form `A_v Omega_c^2/(Omega_c^2 - Omega_r^2) [atan(W/Omega_r)/Omega_r -
    /// atan(W/Omega_c)/Omega_c]` between the band edges (1e-12 relative).
    #[test]
    fn band_variance_matches_closed_form() {
        let (a_v, wc, wr): (f64, f64, f64) = (1.080e-6, 0.8246, 0.0206);
        let primitive = |w: f64| {
            a_v * wc * wc / (wc * wc - wr * wr) * ((w / wr).atan() / wr - (w / wc).atan() / wc)
        };
        let (lo, hi) = (2.0 * PI / 10.0, 2.0 * PI / 0.01);
        let exact = primitive(hi) - primitive(lo);
        let quad = Psd::DB_HIGH.band_variance(lo, hi);
        assert!((quad / exact - 1.0).abs() < 1e-12, "{quad} vs {exact}");
    }

    /// The realised variance sum A_k^2/2 approximates the band integral of
    /// the PSD: a midpoint rule in ln(Omega) with 255 bins over three decades,
    /// whose error for this smooth spectrum is well under 0.5 %.
    #[test]
    fn realised_variance_matches_psd_integral() {
        let h = db(255, 0.01, 10.0);
        let (lo, hi) = (2.0 * PI / 10.0, 2.0 * PI / 0.01);
        let exact = Psd::DB_HIGH.band_variance(lo, hi);
        assert!(
            (h.variance() / exact - 1.0).abs() < 5e-3,
            "{} vs {exact}",
            h.variance()
        );
        // The bands tile the band exactly.
        let total: f64 = h.bandwidth.iter().sum();
        assert!((total - (hi - lo)).abs() < 1e-9 * hi);
    }

    /// The same seed gives bit-identical phases; another seed different ones.
    /// The first phase for seed 7 is pinned (version stability of the stream).
    #[test]
    fn phases_are_seeded_and_stable() {
        let a = db(255, 0.01, 10.0);
        let b = db(255, 0.01, 10.0);
        assert_eq!(a, b);
        let c = Harmonics::from_spectrum(&Psd::DB_HIGH, 255, 0.01, 10.0, 8, 1.0).unwrap();
        assert_ne!(a.phase, c.phase);
        assert!(a.phase.iter().all(|p| (0.0..2.0 * PI).contains(p)));
        assert_eq!(a.phase[0].to_bits(), PINNED_FIRST_PHASE_SEED_7);
    }

    /// Pinned from the first run of this generator (ChaCha8 seeded by
    /// SplitMix64(7)); a change here means realisations are not reproducible.
    const PINNED_FIRST_PHASE_SEED_7: u64 = 4_612_848_812_922_305_493;

    #[test]
    fn bad_band_is_an_error() {
        assert!(matches!(
            Harmonics::from_spectrum(&Psd::DB_HIGH, 0, 0.01, 10.0, 1, 1.0),
            Err(ModelError::OutOfRange { .. })
        ));
        let e = Harmonics::from_spectrum(&Psd::DB_HIGH, 10, 1.0, 1.0, 1, 1.0).unwrap_err();
        assert!(e.to_string().contains("wavelength_min"), "{e}");
    }

    /// A natural spline through 100 samples of one period of a sine
    /// reproduces it to its O(h^4) interpolation error (about 1e-6 for the
    /// value, 1e-4 for the slope near the ends where the natural end condition
    /// is only approximately right); the bounds leave an order of margin.
    #[test]
    fn spline_interpolates_a_sine() {
        let xi: Vec<f64> = (0..=100).map(|i| i as f64 * 0.02 * PI).collect();
        let h: Vec<f64> = xi.iter().map(|x| x.sin()).collect();
        let p = Profile::new(xi, h, Path::new("test")).unwrap();
        for &x in &[0.5, 1.3, 3.0, 5.1] {
            let (v, d) = p.eval(x);
            assert!((v - x.sin()).abs() < 1e-5, "{x}: {v}");
            assert!((d - x.cos()).abs() < 1e-3, "{x}: {d}");
        }
    }

    #[test]
    fn unordered_profile_names_the_line() {
        let e = Profile::new(vec![0.0, 1.0, 1.0], vec![0.0; 3], Path::new("p.csv")).unwrap_err();
        assert!(matches!(e, ModelError::Profile { line: 3, .. }), "{e}");
    }
}
