//! How the growth loop runs a wheelset passage: a small trait of its own,
//! so that any plant (the lumped 3-DOF and extended models here, a
//! flexible track later) can carry the passages.

use std::path::Path;

use railwear_model::{Irregularity, ModelError, ModelSpec, NamedSignals, Plant, Profile};
use railwear_ode::{OdeSystem, solve};

use crate::error::GrowthError;
use crate::spec::PassageIntegrator;

/// A rail profile sampled on a uniform grid over the test section.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileGrid {
    /// Position of the first sample, x_a \[m\].
    pub start: f64,
    /// Sample spacing dx \[m\].
    pub spacing: f64,
    /// Rail height r(x) \[m\] (up positive: the `h` of MODEL.md).
    pub values: Vec<f64>,
}

impl ProfileGrid {
    /// The position of sample `i` \[m\].
    #[must_use]
    pub fn x(&self, i: usize) -> f64 {
        self.start + i as f64 * self.spacing
    }
}

/// One passage to simulate: the profile the wheel sees (already through
/// the contact filter), the speed and the static wheel load.
#[derive(Debug, Clone, Copy)]
pub struct Passage<'a> {
    /// The profile seen by the wheel on the section.
    pub profile: &'a ProfileGrid,
    /// Vehicle speed v [m/s].
    pub speed: f64,
    /// Static wheel load P \[N\].
    pub load: f64,
}

/// What a passage measured at each profile sample of the section.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PassageRecord {
    /// Creep force T_c \[N\] (MODEL.md section 4).
    pub creep_force: Vec<f64>,
    /// Total creepage s = eps0 + eps [-].
    pub creepage: Vec<f64>,
    /// Normal force N \[N\].
    pub normal_force: Vec<f64>,
    /// Samples without contact (N = 0).
    pub contact_loss: usize,
    /// The run-in transient left at x_a: the largest change of a state over
    /// the last period of the upstream track's forcing before x_a (a sleeper
    /// bay, or 0.1 m on continuous support), in units of the state's typical
    /// magnitude [-]. Zero once the transient has decayed to the periodic
    /// (or steady) rolling the upstream track imposes.
    pub run_in_residual: f64,
}

impl PassageRecord {
    /// The T-gamma wear number `W = |T_c s|` [J/m] at each sample (MODEL.md section 8).
    #[must_use]
    pub fn wear_number(&self) -> Vec<f64> {
        self.creep_force
            .iter()
            .zip(&self.creepage)
            .map(|(t, s)| (t * s).abs())
            .collect()
    }
}

/// Runs wheelset passages over a test section. Implementations must be
/// deterministic (the same passage gives bit-identical records) and
/// shareable between threads: the loop runs the passages of an update in
/// parallel.
pub trait PassageRunner: Sync {
    /// Simulates `passage` and records `T_c`, `s` and `N` at each of its
    /// profile's samples.
    ///
    /// # Errors
    /// The plant's or the integrator's error.
    fn run(&self, passage: &Passage<'_>) -> Result<PassageRecord, GrowthError>;
}

/// The lumped plant of MODEL.md (the `paper` 3-DOF and `extended`
/// families, any segmented track, with or without the semi-active device)
/// as a [`PassageRunner`]: each passage builds the plant at the passage's
/// speed and load with the rail profile as its irregularity (a measured
/// profile held in memory: a natural cubic spline through the samples, held
/// at its end values outside the section), starts at the static
/// equilibrium `run_in` metres upstream of `x_a` and integrates to `x_b`.
#[derive(Debug, Clone)]
pub struct LumpedRunner {
    model: ModelSpec,
    integrator: PassageIntegrator,
    run_in: f64,
}

impl LumpedRunner {
    /// A runner for `model` (its speed, load and irregularity are replaced
    /// by each passage's), integrating with `integrator`, starting `run_in`
    /// \[m\] upstream of the section.
    ///
    /// # Errors
    /// [`GrowthError::Model`] if the model does not build.
    pub fn new(
        model: &ModelSpec,
        integrator: PassageIntegrator,
        run_in: f64,
    ) -> Result<Self, GrowthError> {
        Plant::new(model)?;
        Ok(Self {
            model: model.clone(),
            integrator,
            run_in,
        })
    }

    /// The model.
    #[must_use]
    pub fn model(&self) -> &ModelSpec {
        &self.model
    }

    /// The model at a passage's speed [m/s] and load \[N\] (the irregularity
    /// of the spec is left as it is; the runner replaces it in the plant).
    #[must_use]
    pub fn model_at(&self, speed: f64, load: f64) -> ModelSpec {
        let mut spec = self.model.clone();
        spec.speed = speed;
        spec.wheelset.load = load;
        spec
    }
}

impl PassageRunner for LumpedRunner {
    fn run(&self, passage: &Passage<'_>) -> Result<PassageRecord, GrowthError> {
        let profile = passage.profile;
        let n = profile.values.len();
        let spec = self.model_at(passage.speed, passage.load);
        let xs: Vec<f64> = (0..n).map(|i| profile.x(i)).collect();
        let plant = Plant::new(&spec)?.with_irregularity(measured_irregularity(&xs, profile)?);
        let v = plant.speed();
        let x_start = profile.start - self.run_in;
        let t0 = x_start / v;
        let t_end = xs[n - 1] / v;
        // The period of the forcing upstream: a sleeper bay where the
        // section starts, else 0.1 m of steady rolling.
        let seg =
            &plant.segments()[plant.segment_at(profile.start / v, railwear_ode::Branch::Right)];
        let period = if seg.sleeper_wavenumber > 0.0 && seg.variation > 0.0 {
            2.0 * std::f64::consts::PI / seg.sleeper_wavenumber
        } else {
            0.1
        };
        let probe = (profile.start - period.min(self.run_in)) / v;
        let y0 = plant.equilibrium(t0)?;
        let span = PassageSpan {
            speed: v,
            t0,
            probe,
            stops: plant.stop_times(t0, t_end),
            samples: xs.iter().map(|x| x / v).collect(),
            x_origin: 0.0,
        };
        run_passage(
            &plant,
            &self.integrator,
            passage,
            &span,
            &y0,
            &plant.state_scales(),
            0,
            |t, y, out| plant.outputs(t, y, out),
        )
    }
}

/// A rail profile's samples as the plant's irregularity: the spline
/// through the values at the positions `xs` \[m\] (in the run's distance
/// coordinate), followed exactly (scale 1).
pub(crate) fn measured_irregularity(
    xs: &[f64],
    profile: &ProfileGrid,
) -> Result<Irregularity, GrowthError> {
    let spline = Profile::new(
        xs.to_vec(),
        profile.values.clone(),
        Path::new("<growth profile>"),
    )?;
    Ok(Irregularity::Measured {
        profile: spline,
        scale: 1.0,
    })
}

/// Where and when one passage runs, in its plant's time.
pub(crate) struct PassageSpan {
    /// Speed v \[m/s\].
    pub speed: f64,
    /// Start time t0 \[s\].
    pub t0: f64,
    /// The probe time \[s\]: one forcing period before the section; used
    /// for the run-in residual when later than `t0`.
    pub probe: f64,
    /// The plant's stop times in the run \[s\].
    pub stops: Vec<f64>,
    /// The times of the profile's samples \[s\].
    pub samples: Vec<f64>,
    /// The rail position of the run's distance 0 \[m\] (to name where a run
    /// diverged).
    pub x_origin: f64,
}

/// Integrates one passage of `plant` from `y0` over `span` and records it
/// at the samples: the integration and the observation are the same for
/// every plant; `outputs` evaluates the plant's outputs, the run-in
/// residual is taken over the states from `residual_from` on.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_passage<P: OdeSystem + NamedSignals>(
    plant: &P,
    settings: &PassageIntegrator,
    passage: &Passage<'_>,
    span: &PassageSpan,
    y0: &[f64],
    scales: &[f64],
    residual_from: usize,
    outputs: impl Fn(f64, &[f64], &mut [f64]) -> Result<(), ModelError>,
) -> Result<PassageRecord, GrowthError> {
    let mut integrator = settings.method.build::<P>(settings.options(scales));
    let fail = |source| GrowthError::Passage {
        speed: passage.speed,
        load: passage.load,
        source,
    };
    integrator.set_stop_times(&span.stops).map_err(fail)?;
    integrator.init(plant, span.t0, y0).map_err(fail)?;
    let has_probe = span.probe > span.t0;
    let mut times = Vec::with_capacity(span.samples.len() + 1);
    if has_probe {
        times.push(span.probe);
    }
    times.extend_from_slice(&span.samples);
    let mut recorder = PassageRecorder::new(
        |name| plant.output_index(name),
        plant.output_names().len(),
        span.samples.len(),
        has_probe,
        scales,
        residual_from,
    )?;
    solve(&mut *integrator, plant, &times, |t, y| {
        recorder.observe(
            t,
            y,
            |t, y, out| outputs(t, y, out),
            || GrowthError::Diverged {
                speed: passage.speed,
                x: span.x_origin + span.speed * t,
            },
        )
    })
    .map_err(|e| match e {
        GrowthError::Passage { source, .. } => fail(source),
        other => other,
    })?;
    Ok(recorder.finish())
}

/// What a passage's observer does at each output time, for any plant:
/// the first time, when there is a probe, keeps the state one forcing
/// period before `x_a`; the first sample measures the run-in residual
/// against it (over the states from `residual_from` on); every sample
/// records `T_c`, `s`, `N` and counts contact losses.
pub(crate) struct PassageRecorder<'a> {
    indices: [usize; 4],
    out: Vec<f64>,
    record: PassageRecord,
    probe: Option<Vec<f64>>,
    has_probe: bool,
    seen: usize,
    scales: &'a [f64],
    residual_from: usize,
}

impl<'a> PassageRecorder<'a> {
    /// A recorder for a plant with `outputs` outputs, whose `index` finds
    /// them by name, for `samples` profile samples.
    pub(crate) fn new(
        index: impl Fn(&str) -> Result<usize, railwear_model::ModelError>,
        outputs: usize,
        samples: usize,
        has_probe: bool,
        scales: &'a [f64],
        residual_from: usize,
    ) -> Result<Self, GrowthError> {
        Ok(Self {
            indices: [
                index("T_c")?,
                index("s")?,
                index("N")?,
                index("contact_loss")?,
            ],
            out: vec![0.0; outputs],
            record: PassageRecord {
                creep_force: Vec::with_capacity(samples),
                creepage: Vec::with_capacity(samples),
                normal_force: Vec::with_capacity(samples),
                ..PassageRecord::default()
            },
            probe: None,
            has_probe,
            seen: 0,
            scales,
            residual_from,
        })
    }

    /// Observes the state `y` at `t`; `outputs` evaluates the plant's
    /// outputs, `diverged` is the error for a non-finite one.
    pub(crate) fn observe(
        &mut self,
        t: f64,
        y: &[f64],
        outputs: impl FnOnce(f64, &[f64], &mut [f64]) -> Result<(), railwear_model::ModelError>,
        diverged: impl FnOnce() -> GrowthError,
    ) -> Result<(), GrowthError> {
        self.seen += 1;
        if self.has_probe && self.seen == 1 {
            self.probe = Some(y.to_vec());
            return Ok(());
        }
        if self.record.creep_force.is_empty()
            && let Some(p) = &self.probe
        {
            let k = self.residual_from;
            self.record.run_in_residual = y[k..]
                .iter()
                .zip(&p[k..])
                .zip(&self.scales[k..])
                .map(|((a, b), s)| (a - b).abs() / s)
                .fold(0.0, f64::max);
        }
        outputs(t, y, &mut self.out)?;
        let [ix_tc, ix_s, ix_n, ix_loss] = self.indices;
        let (tc, s, nf) = (self.out[ix_tc], self.out[ix_s], self.out[ix_n]);
        if !(tc.is_finite() && s.is_finite() && nf.is_finite()) {
            return Err(diverged());
        }
        if self.out[ix_loss] > 0.5 {
            self.record.contact_loss += 1;
        }
        self.record.creep_force.push(tc);
        self.record.creepage.push(s);
        self.record.normal_force.push(nf);
        Ok(())
    }

    /// The record.
    pub(crate) fn finish(self) -> PassageRecord {
        self.record
    }
}

impl From<railwear_ode::OdeError> for GrowthError {
    fn from(source: railwear_ode::OdeError) -> Self {
        Self::Passage {
            speed: f64::NAN,
            load: f64::NAN,
            source,
        }
    }
}
