//! A whole growth study as `railwear grow` runs it: the passive track,
//! then (when the study has a `[semi_active]` section) the semi-active
//! track with its acceleration-feedback gain k_opt optimised by MCS for
//! the passive track's fastest-growing band; and the summary of both.
//!
//! The command line (which streams the rows into files) and the Python
//! package (which returns them as arrays) both run a study through
//! [`GrowthStudy::run`], so they compute the same numbers by construction.

use serde::Serialize;

use crate::{
    GrowthError, GrowthLoop, GrowthOutcome, GrowthStudy, Mechanism, StudyRunner, UpdateRecord,
    growth_rates, mechanisms, model_irregularity, optimise_gain, third_octave_bands,
};

/// Which track a study's run is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TrackKind {
    /// The passive track of the study's model.
    Passive,
    /// The study's semi-active track (devices with acceleration feedback
    /// at the optimised gain k_opt).
    SemiActive,
}

impl TrackKind {
    /// `passive` or `semi-active`, as the outputs name the track.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Passive => "passive",
            Self::SemiActive => "semi-active",
        }
    }
}

impl std::fmt::Display for TrackKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// What a study reports while it runs, in order.
#[derive(Debug)]
pub enum StudyEvent<'a> {
    /// A track's run begins from `profile` \[m\] on the section's grid,
    /// whose band levels are `levels` [dB re 1 um].
    TrackStarted {
        /// The track.
        track: TrackKind,
        /// The initial profile \[m\].
        profile: &'a [f64],
        /// Its band levels [dB re 1 um].
        levels: &'a [f64],
    },
    /// An update of `track` is done; `profile` \[m\] is the profile after it.
    Updated {
        /// The track.
        track: TrackKind,
        /// The update's record.
        record: &'a UpdateRecord,
        /// The profile after it \[m\].
        profile: &'a [f64],
    },
    /// The gain search begins: MCS with `budget` probes for the band
    /// centred at `band` \[m\].
    Optimising {
        /// The target band's centre \[m\].
        band: f64,
        /// The optimiser's budget (probes).
        budget: usize,
    },
}

/// Receives a study's events; an error stops the study and is returned.
pub type StudyObserver<'a> = &'a mut dyn FnMut(StudyEvent<'_>) -> Result<(), GrowthError>;

/// One track's run of a study.
#[derive(Debug, Clone)]
pub struct TrackRun {
    /// The track.
    pub track: TrackKind,
    /// The acceleration-feedback gain k_opt \[kg\] (semi-active only).
    pub gain: Option<f64>,
    /// The growth loop's outcome.
    pub outcome: GrowthOutcome,
}

/// What a whole study found.
#[derive(Debug, Clone)]
pub struct StudyOutcome {
    /// The passive track, then the semi-active one if the study ran it.
    pub tracks: Vec<TrackRun>,
    /// The one-third-octave band centres \[m\].
    pub centres: Vec<f64>,
    /// The wavelength-fixing mechanisms at each traffic speed \[m/s\].
    pub mechanisms: Vec<(f64, Vec<Mechanism>)>,
    /// The optimiser's evaluations `(k_opt [kg], objective [dB per 1e5])`
    /// (empty without a semi-active track).
    pub optimiser_history: Vec<[f64; 2]>,
    /// The band the gain was optimised for \[m\].
    pub target_band: Option<f64>,
}

/// One track's results, as `summary.json` holds them.
#[derive(Debug, Clone, Serialize)]
pub struct TrackSummary {
    /// `passive` or `semi-active`.
    pub track: TrackKind,
    /// The acceleration-feedback gain k_opt \[kg\] (semi-active only; left
    /// out for the passive track rather than written as null).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gain: Option<f64>,
    /// Total mass removed from the section \[kg\].
    pub removed_mass_kg: f64,
    /// Mean depth removed (uniform wear) \[m\].
    pub uniform_depth_m: f64,
    /// Passages simulated in total.
    pub passages: f64,
    /// Growth rate per band [dB per 1e5 passages] (null without roughness).
    pub growth_rate_db_per_1e5: Vec<Option<f64>>,
    /// Band levels after the last update [dB re 1 um].
    pub final_levels_db: Vec<f64>,
    /// Centre wavelength of the fastest-growing band \[m\] (left out when
    /// no band has a rate).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fastest_growing_wavelength_m: Option<f64>,
    /// Its growth rate [dB per 1e5 passages].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fastest_growth_rate_db_per_1e5: Option<f64>,
}

/// A study's summary, as `railwear grow` writes it to `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct StudySummary {
    /// The study's name.
    pub study: String,
    /// Its description.
    pub description: String,
    /// Band centres \[m\].
    pub band_centres_m: Vec<f64>,
    /// The wavelength-fixing mechanisms at each traffic speed \[m/s\].
    pub mechanisms: Vec<(f64, Vec<Mechanism>)>,
    /// Each track's results.
    pub tracks: Vec<TrackSummary>,
    /// The optimiser's evaluations `(k_opt [kg], objective [dB per 1e5])`.
    pub optimiser_history: Vec<[f64; 2]>,
    /// The band the semi-active gain was optimised for \[m\] (left out
    /// without a semi-active track).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_band_m: Option<f64>,
}

/// The index of the fastest-growing band (the largest rate; bands without
/// a rate are skipped).
#[must_use]
pub fn fastest_band(rates: &[Option<f64>]) -> Option<usize> {
    rates
        .iter()
        .enumerate()
        .filter_map(|(i, r)| r.map(|r| (i, r)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

impl TrackRun {
    /// The run's summary on the bands centred at `centres` \[m\].
    #[must_use]
    pub fn summary(&self, centres: &[f64]) -> TrackSummary {
        let rates = growth_rates(&self.outcome);
        let best = fastest_band(&rates);
        let o = &self.outcome;
        TrackSummary {
            track: self.track,
            gain: self.gain,
            removed_mass_kg: o.removed_mass,
            uniform_depth_m: o.uniform_depth,
            passages: o.passages.last().copied().unwrap_or(0.0),
            fastest_growing_wavelength_m: best.and_then(|i| centres.get(i).copied()),
            fastest_growth_rate_db_per_1e5: best.and_then(|i| rates[i]),
            growth_rate_db_per_1e5: rates,
            final_levels_db: o.levels.last().cloned().unwrap_or_default(),
        }
    }
}

impl StudyOutcome {
    /// The summary of `study`'s outcome, as `summary.json` holds it.
    #[must_use]
    pub fn summary(&self, study: &GrowthStudy) -> StudySummary {
        StudySummary {
            study: study.name.clone(),
            description: study.description.clone(),
            band_centres_m: self.centres.clone(),
            mechanisms: self.mechanisms.clone(),
            tracks: self
                .tracks
                .iter()
                .map(|t| t.summary(&self.centres))
                .collect(),
            optimiser_history: self.optimiser_history.clone(),
            target_band_m: self.target_band,
        }
    }
}

impl GrowthStudy {
    /// Runs the study on rayon's current pool: the passive track, then,
    /// unless `passive_only` or without a `[semi_active]` section, the gain
    /// search for the passive track's fastest-growing band and the
    /// semi-active track at the optimum. `observer` sees each track's
    /// start, every update and the start of the search.
    ///
    /// The result is the same for any number of threads.
    ///
    /// # Errors
    /// The study's input errors ([`GrowthStudy::passive_model`],
    /// [`GrowthStudy::gain_bounds`], the runner's checks) before any
    /// passage; a passage's failure; [`GrowthError::NothingToOptimise`]
    /// when no band grows or decays on the passive track; the observer's
    /// error.
    pub fn run(
        &self,
        passive_only: bool,
        mut observer: Option<StudyObserver<'_>>,
    ) -> Result<StudyOutcome, GrowthError> {
        let passive = self.passive_model()?;
        let semi = self.semi_active.as_ref().filter(|_| !passive_only);
        if semi.is_some() {
            self.gain_bounds()?;
        }
        let g = &self.growth;
        let centres: Vec<f64> = third_octave_bands(g.bands[0], g.bands[1])
            .iter()
            .map(|b| b.centre)
            .collect();
        let mut tracks = vec![TrackRun {
            track: TrackKind::Passive,
            gain: None,
            outcome: self.run_track(&passive, TrackKind::Passive, &mut observer)?,
        }];
        let mut optimiser_history = Vec::new();
        let mut target_band = None;
        if let Some(semi) = semi {
            let rates = growth_rates(&tracks[0].outcome);
            let band = fastest_band(&rates).ok_or(GrowthError::NothingToOptimise)?;
            target_band = Some(centres[band]);
            if let Some(obs) = observer.as_mut() {
                obs(StudyEvent::Optimising {
                    band: centres[band],
                    budget: semi.max_evaluations,
                })?;
            }
            let optimum = optimise_gain(self, band)?;
            optimiser_history.clone_from(&optimum.history);
            let model = self.semi_active_model(optimum.gain)?;
            tracks.push(TrackRun {
                track: TrackKind::SemiActive,
                gain: Some(optimum.gain),
                outcome: self.run_track(&model, TrackKind::SemiActive, &mut observer)?,
            });
        }
        let mut speeds: Vec<f64> = g.traffic.iter().map(|t| t.speed).collect();
        speeds.dedup();
        let mechanisms = speeds
            .iter()
            .map(|v| mechanisms(&passive, *v).map(|m| (*v, m)))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(StudyOutcome {
            tracks,
            centres,
            mechanisms,
            optimiser_history,
            target_band,
        })
    }

    /// One track's growth loop on `model`, its events to `observer`.
    fn run_track(
        &self,
        model: &railwear_model::ModelSpec,
        track: TrackKind,
        observer: &mut Option<StudyObserver<'_>>,
    ) -> Result<GrowthOutcome, GrowthError> {
        let g = &self.growth;
        let runner = StudyRunner::new(model, g)?;
        let lp = GrowthLoop::new(g, &runner)?;
        let irregularity = model_irregularity(model)?;
        let initial = lp.initial_profile(Some(&irregularity))?;
        match observer.as_mut() {
            None => lp.run(initial, None),
            Some(obs) => {
                let levels = lp.spectrum().levels(&initial);
                obs(StudyEvent::TrackStarted {
                    track,
                    profile: &initial,
                    levels: &levels,
                })?;
                let mut each = |record: &UpdateRecord, profile: &[f64]| {
                    obs(StudyEvent::Updated {
                        track,
                        record,
                        profile,
                    })
                };
                lp.run(initial, Some(&mut each))
            }
        }
    }
}
