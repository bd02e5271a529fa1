//! Running a scenario: integrate the plant from its static equilibrium,
//! sample the outputs along the track, and summarise the wear in the window.

use std::time::Instant;

use railwear_model::measures::{Spectrum, WindowAccumulator, WindowStats};
use railwear_model::{ModelError, NamedSignals, Plant, table_chunks};
use railwear_ode::{Statistics, solve};
use serde::{Deserialize, Serialize};

use crate::{RunSpec, Scenario, SimError};

/// Shortest and longest wavelength \[m\] searched for the dominant short
/// wavelength (claim C3: "below 20 cm"; the irregularity has nothing below 1 cm).
pub const SHORT_WAVES: [f64; 2] = [0.01, 0.2];

/// The signals sampled inside the evaluation window, for figures and spectra.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WindowSeries {
    /// Position xi \[m\].
    pub xi: Vec<f64>,
    /// Rail irregularity h \[m\].
    pub h: Vec<f64>,
    /// Track stiffness variation dk_t [N/m].
    pub dk_t: Vec<f64>,
    /// Normal force N \[N\].
    pub normal_force: Vec<f64>,
    /// Dynamic longitudinal force T \[N\].
    pub longitudinal_force: Vec<f64>,
    /// Dynamic creepage eps [-].
    pub creepage: Vec<f64>,
    /// Abrasion rate w = -T eps \[N\] (signed).
    pub abrasion: Vec<f64>,
    /// Wear number W = -T_c s [J/m].
    pub wear_number: Vec<f64>,
    /// Device current i_act \[A\] (zero without device; empty on the
    /// flexible track, whose devices sit at single sleepers).
    pub current: Vec<f64>,
    /// Rail deflection under the wheel w_c \[m\] (flexible track only;
    /// empty on the lumped track).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rail_deflection: Vec<f64>,
}

/// What a run measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Integrator name.
    pub integrator: String,
    /// Relative tolerance (adaptive methods) [-].
    pub rtol: f64,
    /// Fixed step, if any \[s\] (absent for an adaptive step).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
    /// Number of output samples over the whole run.
    pub samples: usize,
    /// Output spacing \[m\].
    pub output_spacing: f64,
    /// The evaluation window \[m\].
    pub window: [f64; 2],
    /// Statistics of the abrasion rate w in the window: mean, max and RMS of
    /// |w| \[N\], and the fraction where w < 0.
    pub abrasion: WindowStats,
    /// Statistics of the wear number W in the window [J/m].
    pub wear_number: WindowStats,
    /// Dominant wavelength \[m\] below 20 cm in the spectrum of eps (C3);
    /// absent (never `null`) when the window holds too few samples for a
    /// spectrum, and likewise for the two below.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dominant_wavelength_creepage: Option<f64>,
    /// Dominant wavelength \[m\] below 20 cm in the spectrum of W.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dominant_wavelength_wear_number: Option<f64>,
    /// Dominant wavelength \[m\] below 20 cm in the spectrum of w.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dominant_wavelength_abrasion: Option<f64>,
    /// Number of separate intervals (at the output resolution) over the
    /// whole run where the wheel left the rail.
    pub contact_loss_events: usize,
    /// Fraction of the output samples without contact.
    pub contact_loss_fraction: f64,
    /// Smallest and largest normal force in the window \[N\] (absent when
    /// the run does not reach the window).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal_force_range: Option<[f64; 2]>,
    /// Smallest and largest irregularity in the window \[m\] (absent when
    /// the run does not reach the window).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub irregularity_range: Option<[f64; 2]>,
    /// The integrator's work.
    pub statistics: Statistics,
    /// Wall-clock time of the integration \[s\] (not reproducible, by nature).
    pub wall_time_s: f64,
    /// The flexible track's own measures (absent on the lumped track).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flexible: Option<crate::FlexibleSummary>,
}

/// Bounds on the outputs past which a run has blown up rather than found
/// physics: an unstable fixed step or a far too loose tolerance makes the
/// solution grow without bound long before it overflows to infinity (RK4 at
/// 5e-4 s on `paper-e4` reaches |w| ~ 1e217 N). The bounds follow from the
/// scenario and sit far outside anything a wheel on a rail can do, so a
/// sound run never meets them.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct DivergenceBounds {
    /// Largest normal force N \[N\]: 100 times the static wheel load P (an
    /// impact of a wheel flat reaches a few P).
    pub normal_force: f64,
    /// Largest |eps| of the dynamic creepage [-]: 1, a wheel whose
    /// circumferential speed differs from the vehicle speed by the speed
    /// itself (creepages of rolling are below 1e-2).
    pub creepage: f64,
    /// Largest |z_wheel| of the wheel's vertical position \[m\]: 0.1, three
    /// flange heights (the wheel has left the track long before).
    pub wheel_displacement: f64,
}

impl DivergenceBounds {
    /// The bounds for `plant` (from its static wheel load).
    #[must_use]
    pub fn for_plant(plant: &Plant) -> Self {
        Self::for_load(plant.load())
    }

    /// The bounds for a static wheel load `load` P \[N\] (any track kind).
    #[must_use]
    pub fn for_load(load: f64) -> Self {
        Self {
            normal_force: 100.0 * load,
            creepage: 1.0,
            wheel_displacement: 0.1,
        }
    }

    /// The first bound the outputs `(N, eps, z_wheel)` pass, as the
    /// [`SimError::BlewUp`] of time `t`.
    pub(crate) fn check(
        &self,
        t: f64,
        normal_force: f64,
        creepage: f64,
        wheel: f64,
    ) -> Result<(), SimError> {
        let checks = [
            (
                "N",
                normal_force.abs(),
                self.normal_force,
                "100 times the static wheel load",
            ),
            (
                "eps",
                creepage.abs(),
                self.creepage,
                "a creepage of 100 % slip",
            ),
            (
                "z_wheel",
                wheel.abs(),
                self.wheel_displacement,
                "a wheel 10 cm off its rest position",
            ),
        ];
        for (output, value, bound, what) in checks {
            if value > bound {
                return Err(SimError::BlewUp {
                    t,
                    output,
                    value,
                    bound,
                    what,
                });
            }
        }
        Ok(())
    }
}

/// Receives every output sample `(t, outputs)` of a run, in order; an error
/// stops the run.
pub type Observer<'a> = &'a mut dyn FnMut(f64, &[f64]) -> Result<(), SimError>;

/// A run's summary and its window signals.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// The summary.
    pub summary: Summary,
    /// The signals in the window.
    pub window: WindowSeries,
}

/// Runs `scenario` (on the flexible track's FE plant when its model has
/// `[model.track.flexible]`); `observer`, when given, receives every output
/// sample `(t, outputs)` in order (outputs named by
/// [`ScenarioPlant::recorded_output_names`](crate::ScenarioPlant::recorded_output_names):
/// [`Plant::output_names`] on the lumped track).
///
/// # Errors
/// Invalid parameters or run settings, an integrator failure, or the
/// observer's own error.
pub fn run_scenario(
    scenario: &Scenario,
    observer: Option<Observer<'_>>,
) -> Result<RunOutput, SimError> {
    scenario.validate_run()?;
    let plant = crate::ScenarioPlant::new(scenario)?;
    crate::run_built(&scenario.name, &plant, &scenario.run, observer)
}

/// The output grid of a run: the number of samples and their spacing in
/// time \[s\].
fn sample_grid(plant: &Plant, run: &RunSpec) -> (usize, f64) {
    let speed = plant.speed();
    let n_samples = (run.duration * speed / run.output_spacing + 1e-9).floor() as usize + 1;
    (n_samples, run.output_spacing / speed)
}

/// `plant` with its irregularity tabulated once for `run`, for callers that
/// run the same track many times (an optimisation loop that changes only the
/// control law with [`Plant::set_control_law`]): [`run_plant`] then reuses
/// the table instead of building it for every run (4.4 ms of a 7.5 m run of
/// the `paper` preset, more than Dormand-Prince's integration).
///
/// The table covers the range [`run_plant`] tabulates for its first chunk of
/// track, so a run that fits in one chunk (20 000 output samples: 20 m at
/// the 1 mm spacing of the experiments) gives bit for bit the result of the
/// unprepared plant. Longer runs use this table for their first chunk and
/// build their own for the others.
///
/// # Errors
/// [`SimError::Model`] for a range the table cannot cover.
pub fn tabulate_for_run(plant: Plant, run: &RunSpec) -> Result<Plant, SimError> {
    let (n_samples, dt) = sample_grid(&plant, run);
    let first = table_chunks(n_samples).next().unwrap_or(0..1);
    Ok(plant.tabulated_for_samples(dt, first)?)
}

/// Runs an already built plant with the run settings `run`.
///
/// # Errors
/// As [`run_scenario`].
pub fn run_plant(
    name: &str,
    plant: &Plant,
    run: &RunSpec,
    mut observer: Option<Observer<'_>>,
) -> Result<RunOutput, SimError> {
    let (n_samples, dt) = sample_grid(plant, run);
    let t_end = (n_samples - 1) as f64 * dt;
    let options = run.integrator.options(&plant.state_scales());
    let mut integrator = run
        .integrator
        .method
        .build_bdf::<Plant>(options, run.integrator.bdf());
    integrator.set_stop_times(&plant.stop_times(0.0, t_end))?;
    let y0 = plant.equilibrium(0.0)?;
    // The integrator starts on the first chunk's plant, the right-hand side
    // it then steps with: a run depends only on the chunk tables, not on
    // whether `plant` came tabulated (see `tabulate_for_run`).
    let mut chunks = table_chunks(n_samples);
    let first_samples = chunks.next().unwrap_or(0..1);
    let first_chunk = plant.tabulated_for_samples(dt, first_samples.clone())?;
    integrator.init(&first_chunk, 0.0, &y0)?;
    let mut next_chunk = Some(first_chunk);

    let names = plant.output_names();
    let index = |name: &str| plant.output_index(name);
    let ix = OutputIndex {
        xi: index("xi")?,
        h: index("h")?,
        dk: index("dk_t")?,
        n: index("N")?,
        t: index("T")?,
        eps: index("eps")?,
        w: index("w")?,
        wear: index("W")?,
        current: index("i_act")?,
        loss: index("contact_loss")?,
        wheel: index("z_wheel")?,
    };
    let bounds = DivergenceBounds::for_plant(plant);
    let mut out = vec![0.0; names.len()];
    let mut tally = WindowTally::default();
    let [w_lo, w_hi] = run.window;
    let start = Instant::now();
    // The run goes in chunks of track, each with its own table of the
    // irregularity (O(1) evaluations instead of 255 sines), so that memory
    // does not grow with the distance simulated.
    let mut times = Vec::with_capacity(first_samples.len());
    for samples in std::iter::once(first_samples).chain(chunks) {
        times.clear();
        times.extend(samples.clone().map(|k| k as f64 * dt));
        let chunk = match next_chunk.take() {
            Some(c) => c,
            None => plant.tabulated_for_samples(dt, samples)?,
        };
        solve(&mut *integrator, &chunk, &times, |t, y| {
            chunk
                .outputs(t, y, &mut out)
                .map_err(|e: ModelError| SimError::Model(e))?;
            if let Some(i) = out.iter().position(|v| !v.is_finite()) {
                return Err(SimError::Diverged {
                    t,
                    output: names[i].clone(),
                });
            }
            bounds.check(t, out[ix.n], out[ix.eps], out[ix.wheel])?;
            tally.contact(out[ix.loss] > 0.5);
            let xi = out[ix.xi];
            if xi >= w_lo && xi <= w_hi {
                tally.abrasion.push(out[ix.w]);
                tally.wear.push(out[ix.wear]);
                let series = &mut tally.series;
                series.xi.push(xi);
                series.h.push(out[ix.h]);
                series.dk_t.push(out[ix.dk]);
                series.normal_force.push(out[ix.n]);
                series.longitudinal_force.push(out[ix.t]);
                series.creepage.push(out[ix.eps]);
                series.abrasion.push(out[ix.w]);
                series.wear_number.push(out[ix.wear]);
                series.current.push(out[ix.current]);
            }
            if let Some(obs) = observer.as_mut() {
                obs(t, &out)?;
            }
            Ok::<(), SimError>(())
        })?;
    }
    let wall_time_s = start.elapsed().as_secs_f64();
    tally.into_output(
        name,
        run,
        RunTotals {
            samples: n_samples,
            t_end,
            statistics: integrator.statistics(),
            wall_time_s,
        },
        None,
    )
}

/// What a run collects from its samples: the window's series and running
/// statistics, and the contact losses over the whole run.
#[derive(Debug, Default)]
pub(crate) struct WindowTally {
    /// The window's series.
    pub(crate) series: WindowSeries,
    /// Running statistics of w and W in the window.
    pub(crate) abrasion: WindowAccumulator,
    pub(crate) wear: WindowAccumulator,
    loss_events: usize,
    loss_samples: usize,
    was_lost: bool,
}

/// The totals of a run that the summary reports beside the window.
pub(crate) struct RunTotals {
    /// Output samples over the whole run.
    pub(crate) samples: usize,
    /// The run's end \[s\].
    pub(crate) t_end: f64,
    /// The integrator's work.
    pub(crate) statistics: railwear_ode::Statistics,
    /// Wall time of the integration and the output \[s\].
    pub(crate) wall_time_s: f64,
}

impl WindowTally {
    /// Counts one sample's contact state (`lost`: the wheel is off the rail).
    pub(crate) fn contact(&mut self, lost: bool) {
        if lost {
            self.loss_samples += 1;
            if !self.was_lost {
                self.loss_events += 1;
            }
        }
        self.was_lost = lost;
    }

    /// The run's summary and window, refused when a statistic is not
    /// finite.
    pub(crate) fn into_output(
        self,
        name: &str,
        run: &RunSpec,
        totals: RunTotals,
        flexible: Option<crate::FlexibleSummary>,
    ) -> Result<RunOutput, SimError> {
        let series = self.series;
        let dominant = |x: &[f64]| {
            Spectrum::of(x, run.output_spacing, 8)
                .dominant_wavelength(SHORT_WAVES[0], SHORT_WAVES[1])
        };
        let summary = Summary {
            scenario: name.to_string(),
            integrator: run.integrator.method.name().to_string(),
            rtol: run.integrator.rtol,
            step: run.integrator.step,
            samples: totals.samples,
            output_spacing: run.output_spacing,
            window: run.window,
            abrasion: self.abrasion.stats(),
            wear_number: self.wear.stats(),
            dominant_wavelength_creepage: dominant(&series.creepage),
            dominant_wavelength_wear_number: dominant(&series.wear_number),
            dominant_wavelength_abrasion: dominant(&series.abrasion),
            contact_loss_events: self.loss_events,
            contact_loss_fraction: self.loss_samples as f64 / totals.samples as f64,
            normal_force_range: range(&series.normal_force),
            irregularity_range: range(&series.h),
            statistics: totals.statistics,
            wall_time_s: totals.wall_time_s,
            flexible,
        };
        summary_is_finite(&summary, totals.t_end)?;
        Ok(RunOutput {
            summary,
            window: series,
        })
    }
}

/// Smallest and largest value of a window's series, `None` for an empty one
/// (a run that does not reach its window).
pub(crate) fn range(x: &[f64]) -> Option<[f64; 2]> {
    (!x.is_empty()).then(|| {
        [
            x.iter().copied().fold(f64::INFINITY, f64::min),
            x.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ]
    })
}

/// Refuses a summary with a number JSON cannot hold (it would be written as
/// `null` in a summary that claims success).
pub(crate) fn summary_is_finite(s: &Summary, t_end: f64) -> Result<(), SimError> {
    let values = [
        ("abrasion.mean", s.abrasion.mean),
        ("abrasion.max", s.abrasion.max),
        ("abrasion.rms", s.abrasion.rms),
        ("wear_number.mean", s.wear_number.mean),
        ("wear_number.max", s.wear_number.max),
        ("wear_number.rms", s.wear_number.rms),
        ("contact_loss_fraction", s.contact_loss_fraction),
    ];
    match values.iter().find(|(_, v)| !v.is_finite()) {
        Some((name, _)) => Err(SimError::Diverged {
            t: t_end,
            output: (*name).to_string(),
        }),
        None => Ok(()),
    }
}

struct OutputIndex {
    xi: usize,
    h: usize,
    dk: usize,
    n: usize,
    t: usize,
    eps: usize,
    w: usize,
    wear: usize,
    current: usize,
    loss: usize,
    wheel: usize,
}
