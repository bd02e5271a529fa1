//! The flexible track of TRACK.md as a [`PassageRunner`]: each passage
//! runs the flexible plant (modal formulation by default in growth
//! studies, or the full FE plant) at the passage's speed and load with the
//! rail profile as its irregularity.
//!
//! # Geometry
//! The flexible rail is finite: the wheel starts at a mid-span
//! [`END_MARGIN_BAYS`] bays from the left clamped end and the passage's
//! distance (run-in plus section) must end as many bays before the right
//! end. The growth section's coordinate `x` maps onto the run's distance
//! `xi = x - (x_a - run_in)`: the run starts (at rest, in the static
//! equilibrium) `run_in` metres before `x_a`. So the sleepers under the
//! section are at fixed positions relative to it for every passage, and the
//! sleeper-passing excitation lands on the same profile samples each time,
//! as on the lumped segmented track.
//!
//! The run-in residual of a [`PassageRecord`] is measured on the
//! wheelset's states (the track's states travel with the wheel).
//!
//! # Cost
//! The modal basis (the dense eigen-decomposition) is computed once, in
//! [`FlexibleRunner::new`], and shared by every passage
//! ([`FlexiblePlant::modal_on`]); a passage assembles the sparse track and
//! integrates.

use std::sync::Arc;

use railwear_model::flexible::{
    FlexiblePlant, FlexibleTrack, FlexibleTrackParams, FormulationSpec, MassModel, ModalBasis,
    WheelPlacement,
};
use railwear_model::{ModelError, ModelSpec};

use crate::error::GrowthError;
use crate::runner::{
    Passage, PassageRecord, PassageRunner, PassageSpan, measured_irregularity, run_passage,
};
use crate::spec::PassageIntegrator;

/// Bays the passage keeps from each clamped end (the reflections of the
/// ends arrive damped; as the flexible scenarios' margin).
pub const END_MARGIN_BAYS: usize = 6;

/// Runs passages on the flexible track of a model's `[track.flexible]`.
#[derive(Debug, Clone)]
pub struct FlexibleRunner {
    model: ModelSpec,
    params: FlexibleTrackParams,
    placement: WheelPlacement,
    basis: Option<Arc<ModalBasis>>,
    integrator: PassageIntegrator,
    run_in: f64,
    reach: f64,
}

impl FlexibleRunner {
    /// A runner for `model` (which must have a flexible track; its speed,
    /// load and irregularity are replaced by each passage's), for passages
    /// that start `run_in` \[m\] before a section `section = [x_a, x_b]`
    /// \[m\]. The track's `formulation` decides the plant: modal (the basis
    /// computed here, once, on the consistent mass) or full FE (lumped
    /// mass, sparse Jacobian).
    ///
    /// # Errors
    /// [`GrowthError::Model`] for a model without a flexible track, a bad
    /// track or formulation, or a track too short for run-in plus section
    /// (key `model.track.flexible.bays`, with the bays needed).
    pub fn new(
        model: &ModelSpec,
        integrator: PassageIntegrator,
        run_in: f64,
        section: [f64; 2],
    ) -> Result<Self, GrowthError> {
        let key = "model.track.flexible";
        let spec = model.track.flexible.as_ref().ok_or(ModelError::Empty {
            key: key.into(),
            hint: "a flexible-track runner needs a [model.track.flexible] table",
        })?;
        let params = spec.validate(key)?;
        let formulation = spec.formulation.validate(&format!("{key}.formulation"))?;
        let track = FlexibleTrack::new(&params)?;
        let d = params.sleeper_spacing;
        let reach = run_in + (section[1] - section[0]);
        let needed = (reach / d).ceil() as usize + 1 + 2 * END_MARGIN_BAYS;
        if needed > params.bays {
            return Err(ModelError::OutOfRange {
                key: format!("{key}.bays"),
                value: params.bays as f64,
                valid: "enough bays for the run-in and the section plus 6 bays at each end \
                        (see the bays needed: (run_in + x_b - x_a) / d + 13)",
            }
            .into());
        }
        let x0 = (END_MARGIN_BAYS as f64 + 0.5) * d;
        let placement = WheelPlacement {
            start: x0,
            reference: x0,
        };
        let basis = match formulation {
            FormulationSpec::Modal { cutoff } => {
                Some(Arc::new(ModalBasis::new(&track, None, cutoff)?))
            }
            _ => None,
        };
        Ok(Self {
            model: model.clone(),
            params,
            placement,
            basis,
            integrator,
            run_in,
            reach,
        })
    }

    /// The modal basis shared by the passages (`None`: full FE).
    #[must_use]
    pub fn modal_basis(&self) -> Option<&ModalBasis> {
        self.basis.as_deref()
    }

    /// The plant of a passage at `speed` [m/s] and `load` \[N\], with the
    /// model's own irregularity (the runner replaces it by the profile).
    ///
    /// # Errors
    /// The plant's parameter errors.
    pub fn plant_at(&self, speed: f64, load: f64) -> Result<FlexiblePlant, GrowthError> {
        let mut spec = self.model.clone();
        spec.speed = speed;
        spec.wheelset.load = load;
        Ok(match &self.basis {
            Some(b) => FlexiblePlant::modal_on(
                &spec,
                &self.params,
                self.placement,
                MassModel::Consistent,
                Arc::clone(b),
            )?,
            None => FlexiblePlant::new(&spec, &self.params, self.placement, MassModel::Lumped)?,
        })
    }
}

impl PassageRunner for FlexibleRunner {
    fn run(&self, passage: &Passage<'_>) -> Result<PassageRecord, GrowthError> {
        let profile = passage.profile;
        let n = profile.values.len();
        let x_start = profile.start - self.run_in;
        // The profile in the run's distance coordinate xi = x - x_start.
        let xs: Vec<f64> = (0..n).map(|i| profile.x(i) - x_start).collect();
        if xs.last().is_some_and(|x| *x > self.reach * (1.0 + 1e-9)) {
            return Err(ModelError::OutOfRange {
                key: "section".into(),
                value: profile.x(n - 1),
                valid: "a profile inside the section the runner was built for",
            }
            .into());
        }
        let plant = self
            .plant_at(passage.speed, passage.load)?
            .with_irregularity(measured_irregularity(&xs, profile)?);
        let v = plant.speed();
        let t_end = xs[n - 1] / v;
        let period = self.params.sleeper_spacing;
        let probe = (self.run_in - period.min(self.run_in)) / v;
        let span = PassageSpan {
            speed: v,
            t0: 0.0,
            probe,
            stops: plant
                .stop_times(0.0, t_end)
                .into_iter()
                .filter(|&t| t < t_end * (1.0 - 1e-12))
                .collect(),
            samples: xs.iter().map(|x| x / v).collect(),
            x_origin: x_start,
        };
        // The run-in residual over the wheelset's states only: the track's
        // (nodal or modal) states follow the moving wheel along the rail and
        // are not periodic in a sleeper bay.
        run_passage(
            &plant,
            &self.integrator,
            passage,
            &span,
            &plant.equilibrium()?,
            &plant.state_scales(),
            2 * plant.track_coordinates(),
            |t, y, out| plant.outputs(t, y, out),
        )
    }
}

/// The sleepers `j` under the growth section `[x_a, x_b]` \[m\] of passages
/// that start `run_in` \[m\] before it on the flexible track `spec` (the
/// runner's geometry), with one more on each side, end sleepers excluded:
/// where a semi-active study puts its devices (TRACK.md F3's "every sleeper
/// of the evaluation window").
#[must_use]
pub fn section_sleepers(
    spec: &railwear_model::flexible::FlexibleTrackSpec,
    run_in: f64,
    section: [f64; 2],
) -> Vec<usize> {
    let d = spec.sleeper_spacing;
    let x0 = (END_MARGIN_BAYS as f64 + 0.5) * d;
    let at = |x: f64| x0 + x - (section[0] - run_in);
    let lo = (at(section[0]) / d).floor() as usize;
    let hi = (at(section[1]) / d).ceil() as usize;
    let last = spec.bays.saturating_sub(1);
    (lo.saturating_sub(1).max(1)..=(hi + 1).min(last)).collect()
}

/// The runner a study's model asks for: the lumped plant, or the flexible
/// track when the model has `[track.flexible]`.
#[derive(Debug, Clone)]
pub enum StudyRunner {
    /// [`LumpedRunner`](crate::LumpedRunner).
    Lumped(Box<crate::runner::LumpedRunner>),
    /// [`FlexibleRunner`].
    Flexible(Box<FlexibleRunner>),
}

impl StudyRunner {
    /// The runner for `model` and the study's `growth` settings
    /// (integrator, run-in, section).
    ///
    /// # Errors
    /// As [`LumpedRunner::new`](crate::LumpedRunner::new) or [`FlexibleRunner::new`].
    pub fn new(model: &ModelSpec, growth: &crate::spec::GrowthSpec) -> Result<Self, GrowthError> {
        Ok(if model.track.flexible.is_some() {
            Self::Flexible(Box::new(FlexibleRunner::new(
                model,
                growth.integrator,
                growth.run_in,
                growth.section,
            )?))
        } else {
            Self::Lumped(Box::new(crate::runner::LumpedRunner::new(
                model,
                growth.integrator,
                growth.run_in,
            )?))
        })
    }
}

impl PassageRunner for StudyRunner {
    fn run(&self, passage: &Passage<'_>) -> Result<PassageRecord, GrowthError> {
        match self {
            Self::Lumped(r) => r.run(passage),
            Self::Flexible(r) => r.run(passage),
        }
    }
}
