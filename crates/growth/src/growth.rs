//! The time-domain growth loop of GROWTH.md section 1: passages on the
//! current profile, wear from the frictional work, the contact filter, and
//! the update of the profile by `n_batch` passages.

use rayon::prelude::*;
use serde::Serialize;

use crate::bands::{LevelSpectrum, third_octave_bands};
use crate::error::GrowthError;
use crate::filter::PlannedFilter;
use crate::runner::{Passage, PassageRecord, PassageRunner, ProfileGrid};
use crate::spec::GrowthSpec;

/// What one update did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UpdateRecord {
    /// Update index (1 for the first update; 0 is the initial profile).
    pub update: usize,
    /// Passages so far, `update * n_batch`.
    pub passages: f64,
    /// Roughness level of the corrugation in each band \[dB re 1 um\] after
    /// the update (see [`LevelSpectrum`]).
    pub levels: Vec<f64>,
    /// RMS of the corrugation (the profile's deviation from its mean) \[m\].
    pub corrugation_rms: f64,
    /// Mean depth removed by this update (the uniform wear) \[m\].
    pub uniform_depth: f64,
    /// Mass removed from the section by this update \[kg\]: `rho b sum(dr) dx`.
    pub removed_mass: f64,
    /// The same mass from the wear law before the contact filter,
    /// `n_batch sum_mix share sum_x k_w W dx` \[kg\]: the bookkeeping check.
    pub worn_mass: f64,
    /// Largest number of samples without contact in one passage.
    pub contact_loss: usize,
    /// Largest run-in residual of the passages [-] (see [`PassageRecord::run_in_residual`]).
    pub run_in_residual: f64,
}

/// The outcome of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct GrowthOutcome {
    /// The final profile on the section \[m\].
    pub profile: Vec<f64>,
    /// Band levels of the initial profile \[dB re 1 um\].
    pub initial_levels: Vec<f64>,
    /// Band levels per update (row `u - 1` after update `u`).
    pub levels: Vec<Vec<f64>>,
    /// Passages after each update.
    pub passages: Vec<f64>,
    /// Total removed mass over the section \[kg\].
    pub removed_mass: f64,
    /// Total mass from the wear law before filtering \[kg\].
    pub worn_mass: f64,
    /// Total uniform depth removed \[m\].
    pub uniform_depth: f64,
}

/// Receives each update's record and the profile after it; an error stops the study.
pub type UpdateObserver<'a> = &'a mut dyn FnMut(&UpdateRecord, &[f64]) -> Result<(), GrowthError>;

/// The growth loop over a passage runner.
pub struct GrowthLoop<'r, R: PassageRunner + ?Sized> {
    spec: GrowthSpec,
    runner: &'r R,
    spectrum: LevelSpectrum,
    /// Each traffic entry's contact filter, planned for the section's grid.
    filters: Vec<PlannedFilter>,
}

impl<'r, R: PassageRunner + ?Sized> GrowthLoop<'r, R> {
    /// A loop for the validated `spec` over `runner`.
    ///
    /// # Errors
    /// [`GrowthError`] from [`GrowthSpec::validate`].
    pub fn new(spec: &GrowthSpec, runner: &'r R) -> Result<Self, GrowthError> {
        spec.validate()?;
        let spectrum = LevelSpectrum::new(
            spec.samples(),
            spec.spacing,
            third_octave_bands(spec.bands[0], spec.bands[1]),
        );
        let filters = spec
            .traffic
            .iter()
            .map(|t| PlannedFilter::new(spec.filter.for_load(t.load), spec.samples(), spec.spacing))
            .collect();
        Ok(Self {
            spec: spec.clone(),
            runner,
            spectrum,
            filters,
        })
    }

    /// The spec.
    #[must_use]
    pub fn spec(&self) -> &GrowthSpec {
        &self.spec
    }

    /// The level spectrum (its bands).
    #[must_use]
    pub fn spectrum(&self) -> &LevelSpectrum {
        &self.spectrum
    }

    /// Runs the passages of the traffic mix on `profile` (the rail's own
    /// profile: each passage sees it through its contact filter), in
    /// parallel on rayon's current pool, results in traffic order.
    ///
    /// # Errors
    /// The first failing passage's error (in traffic order).
    pub fn passages(&self, profile: &[f64]) -> Result<Vec<PassageRecord>, GrowthError> {
        let s = &self.spec;
        s.traffic
            .par_iter()
            .zip(&self.filters)
            .map(|(t, filter)| {
                let seen = ProfileGrid {
                    start: s.section[0],
                    spacing: s.spacing,
                    values: filter.apply(profile),
                };
                self.runner.run(&Passage {
                    profile: &seen,
                    speed: t.speed,
                    load: t.load,
                })
            })
            .collect()
    }

    /// The worn depth of one mix-weighted passage, through the contact
    /// filter, `sum_mix share F[k_w W / (rho b)]` \[m\], and the worn mass
    /// before filtering `sum_mix share sum_x k_w W dx` \[kg\]. Summed in
    /// traffic order, so the result does not depend on the thread count.
    #[must_use]
    pub fn worn_depth(&self, records: &[PassageRecord]) -> (Vec<f64>, f64) {
        let s = &self.spec;
        let n = s.samples();
        let shares = s.normalised_shares();
        let per_w = s.wear.depth_per_wear_number();
        let mut depth = vec![0.0; n];
        let mut mass = 0.0;
        for ((filter, r), share) in self.filters.iter().zip(records).zip(&shares) {
            let w = r.wear_number();
            mass += share * s.wear.coefficient * w.iter().sum::<f64>() * s.spacing;
            let raw: Vec<f64> = w.iter().map(|w| w * per_w).collect();
            let filtered = filter.apply(&raw);
            for (d, f) in depth.iter_mut().zip(&filtered) {
                *d += share * f;
            }
        }
        (depth, mass)
    }

    /// The initial profile of the spec on the section \[m\]: `model` needs
    /// the model's irregularity, passed as `model_profile` (the loop knows
    /// plants only through the runner).
    ///
    /// # Errors
    /// [`GrowthError::Invalid`] if the spec asks for the model's profile
    /// and none is given.
    pub fn initial_profile(
        &self,
        model_profile: Option<&dyn Fn(f64) -> f64>,
    ) -> Result<Vec<f64>, GrowthError> {
        let s = &self.spec;
        let grid = s.grid();
        Ok(match &s.initial {
            crate::spec::InitialProfile::Smooth => vec![0.0; grid.len()],
            crate::spec::InitialProfile::Harmonic {
                wavelength,
                amplitude,
            } => grid
                .iter()
                .map(|x| {
                    amplitude * (2.0 * std::f64::consts::PI * (x - s.section[0]) / wavelength).sin()
                })
                .collect(),
            crate::spec::InitialProfile::Model => match model_profile {
                Some(f) => grid.iter().map(|x| f(*x)).collect(),
                None => {
                    return Err(GrowthError::Invalid {
                        key: "growth.initial".into(),
                        reason: "`model` needs the plant's irregularity, which this runner does not give".into(),
                    });
                }
            },
        })
    }

    /// Runs the study from `initial` (on the section's grid), calling
    /// `observer` after each update with its record and the profile.
    ///
    /// # Errors
    /// A passage's error, an initial profile of the wrong length, or the
    /// observer's.
    pub fn run(
        &self,
        initial: Vec<f64>,
        observer: Option<UpdateObserver<'_>>,
    ) -> Result<GrowthOutcome, GrowthError> {
        let s = &self.spec;
        let n = s.samples();
        if initial.len() != n {
            return Err(GrowthError::Invalid {
                key: "initial profile".into(),
                reason: format!("has {} samples, the section's grid {n}", initial.len()),
            });
        }
        let mut observer = observer;
        let mut profile = initial;
        let initial_levels = self.spectrum.levels(&profile);
        let mut levels = Vec::with_capacity(s.updates);
        let mut passages = Vec::with_capacity(s.updates);
        let mut removed_mass = 0.0;
        let mut worn_mass = 0.0;
        let mut uniform_depth = 0.0;
        let rho_b = s.wear.density * s.wear.contact_width;
        for update in 1..=s.updates {
            let records = self.passages(&profile)?;
            let (depth, mass) = self.worn_depth(&records);
            let mut removed = 0.0;
            for (r, d) in profile.iter_mut().zip(&depth) {
                let dr = s.batch * d;
                *r -= dr;
                removed += dr;
            }
            let update_uniform = removed / n as f64;
            let update_mass = rho_b * removed * s.spacing;
            let update_worn = s.batch * mass;
            removed_mass += update_mass;
            worn_mass += update_worn;
            uniform_depth += update_uniform;
            let mean = profile.iter().sum::<f64>() / n as f64;
            let rms =
                (profile.iter().map(|r| (r - mean) * (r - mean)).sum::<f64>() / n as f64).sqrt();
            let record = UpdateRecord {
                update,
                passages: update as f64 * s.batch,
                levels: self.spectrum.levels(&profile),
                corrugation_rms: rms,
                uniform_depth: update_uniform,
                removed_mass: update_mass,
                worn_mass: update_worn,
                contact_loss: records.iter().map(|r| r.contact_loss).max().unwrap_or(0),
                run_in_residual: records
                    .iter()
                    .map(|r| r.run_in_residual)
                    .fold(0.0, f64::max),
            };
            if let Some(obs) = observer.as_mut() {
                obs(&record, &profile)?;
            }
            passages.push(record.passages);
            levels.push(record.levels);
        }
        Ok(GrowthOutcome {
            profile,
            initial_levels,
            levels,
            passages,
            removed_mass,
            worn_mass,
            uniform_depth,
        })
    }
}

/// Growth rate of each band [dB per 1e5 passages]: the least-squares slope
/// of the band level against passages over the initial profile and every
/// update. `None` for a band that stays at the floor level (no roughness).
#[must_use]
pub fn growth_rates(outcome: &GrowthOutcome) -> Vec<Option<f64>> {
    let bands = outcome.initial_levels.len();
    let mut x = vec![0.0];
    x.extend(&outcome.passages);
    (0..bands)
        .map(|b| {
            let mut y = vec![outcome.initial_levels[b]];
            y.extend(outcome.levels.iter().map(|l| l[b]));
            if y.iter().any(|v| *v <= crate::bands::FLOOR_LEVEL) {
                return None;
            }
            slope(&x, &y).map(|s| s * 1e5)
        })
        .collect()
}

/// Least-squares slope of `y` against `x`.
pub(crate) fn slope(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len() as f64;
    if x.len() < 2 {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mx) * (v - mx)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}
