//! The linear growth model of GROWTH.md section 2 for a time-invariant
//! (continuously supported, passive) track.
//!
//! A harmonic rail profile `r = R exp(i k x)` is seen by the wheel through
//! the contact filter `H(k)`; the plant linearised about steady rolling
//! turns it into a harmonic wear number `W = G_W(k) H(k) R`
//! ([`WearLinearisation::wear_response`]); the worn depth `k_w W / (rho b)`
//! is filtered again and removed. Per mix-weighted passage the profile's
//! complex amplitude changes by the factor `1 - gamma(k)`,
//!
//! `gamma(k) = sum_mix share k_w H(k)^2 G_W(k) / (rho b)`,
//!
//! and the per-passage growth rate is `g(lambda) = -Re gamma`, so that
//! `r_n = r_0 (1 + g)^n` (the imaginary part moves the corrugation along
//! the rail without changing its amplitude, to first order).

use railwear_model::{ModelSpec, Plant, WearLinearisation, wear_linearisation};
use realfft::num_complex::Complex;
use serde::Serialize;

use crate::error::GrowthError;
use crate::filter::FilterSpec;
use crate::spec::{TrafficEntry, WearSpec};

/// The linear growth model of a passive, continuously supported track.
#[derive(Debug, Clone)]
pub struct LinearGrowth {
    entries: Vec<(WearLinearisation, f64, f64)>,
    wear: WearSpec,
    filter: FilterSpec,
}

/// The linear model's result at one wavelength.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinearRate {
    /// Wavelength lambda \[m\].
    pub wavelength: f64,
    /// Per-passage growth rate g(lambda) = -Re gamma [-].
    pub growth: f64,
    /// The per-passage phase term -Im gamma [-] (travel of the corrugation).
    pub phase: f64,
    /// The growth rate in dB per 1e5 passages, `20 log10(1 + g) 1e5`.
    pub decibels_per_1e5: f64,
}

impl LinearGrowth {
    /// Linearises `model` at each traffic entry's speed and load.
    ///
    /// # Errors
    /// [`GrowthError::Model`]: a model that does not build or is not
    /// time-invariant (sleepers with a stiffness variation, a device).
    pub fn new(
        model: &ModelSpec,
        traffic: &[TrafficEntry],
        wear: WearSpec,
        filter: FilterSpec,
    ) -> Result<Self, GrowthError> {
        if traffic.is_empty() {
            return Err(GrowthError::Invalid {
                key: "growth.traffic".into(),
                reason: "give at least one entry".into(),
            });
        }
        let total: f64 = traffic.iter().map(|t| t.share).sum();
        let entries = traffic
            .iter()
            .map(|t| {
                let mut spec = model.clone();
                spec.speed = t.speed;
                spec.wheelset.load = t.load;
                let plant = Plant::new(&spec)?;
                Ok((wear_linearisation(&plant)?, t.share / total, t.load))
            })
            .collect::<Result<Vec<_>, GrowthError>>()?;
        Ok(Self {
            entries,
            wear,
            filter,
        })
    }

    /// `gamma(k)` at wavenumber `k` [rad/m]: the complex fraction of the
    /// profile's harmonic removed per mix-weighted passage.
    #[must_use]
    pub fn gamma(&self, wavenumber: f64) -> Complex<f64> {
        let per_w = self.wear.depth_per_wear_number();
        let mut gamma = Complex::new(0.0, 0.0);
        for (lin, share, load) in &self.entries {
            let h = self.filter.for_load(*load).transfer(wavenumber);
            let g = lin
                .wear_response(wavenumber)
                .map_or(Complex::new(f64::NAN, f64::NAN), |g| {
                    nalgebra::Complex::new(g.re, g.im)
                });
            gamma += Complex::new(g.re, g.im) * (share * per_w * h * h);
        }
        gamma
    }

    /// The growth rate at wavelength `lambda` \[m\].
    #[must_use]
    pub fn rate(&self, lambda: f64) -> LinearRate {
        let gamma = self.gamma(2.0 * std::f64::consts::PI / lambda);
        let growth = -gamma.re;
        LinearRate {
            wavelength: lambda,
            growth,
            phase: -gamma.im,
            decibels_per_1e5: 20.0 * (1.0 + growth).log10() * 1e5,
        }
    }

    /// The steady wear number of each traffic entry [J/m] (the uniform wear).
    #[must_use]
    pub fn steady_wear_numbers(&self) -> Vec<f64> {
        self.entries
            .iter()
            .map(|e| e.0.steady_wear_number)
            .collect()
    }
}
