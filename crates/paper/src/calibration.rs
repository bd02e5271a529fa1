//! Calibration of the estimated parameters (MODEL.md section 10) inside
//! their stated ranges, by the project's own MCS, on an objective that
//! encodes the claims.
//!
//! The objective is a sum of hinge penalties, one per claim, on the claim's
//! margin (how far its quantity is past its criterion, in log units for
//! ratios), each wanted with a safety margin so that the calibrated claims
//! are not knife-edge, plus a small pull towards the starting values so that
//! parameters the claims do not need stay where the literature puts them.

use railwear_mcs::{Mcs, McsOptions, Progress};
use railwear_model::{
    DeviceSpec, IrregularitySpec, ModeKind, ModeSpec, ModelSpec, Plant, Support, WheelsetSpec,
};
use railwear_sim::{
    OptimiseSpec, RunOutput, RunSpec, Scenario, SimError, optimise_gain, run_plant,
};
use serde::{Deserialize, Serialize};

use crate::catalogue::{E7_BANDS, e7_gain_bounds, experiment};
use crate::claims::{ClaimId, ClaimQuantities, c5_margin};

/// A calibrated parameter: its key, what it sets, its range (MODEL.md
/// section 10) and whether it is searched on a log scale.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    /// Key (see [`set`]).
    pub key: &'static str,
    /// The value in a [`Family`] that the key reads and sets.
    pub target: Target,
    /// Lower end of the range, in the target's units.
    pub lower: f64,
    /// Upper end of the range, in the target's units.
    pub upper: f64,
    /// Search in `ln(value)`.
    pub log: bool,
}

/// The estimated parameters, what each sets, and their ranges (MODEL.md
/// section 10): the one list of the calibration's keys, which [`set`],
/// [`get`] and [`parameter`] read. The band's longest wavelength is a
/// modelling choice (section 5.1), searched over 1-10 m for the 3-DOF model
/// only.
pub const PARAMETERS: [Parameter; 19] = [
    Parameter {
        key: "wheelset.radius",
        target: Target::WheelRadius,
        lower: 0.30,
        upper: 0.35,
        log: false,
    },
    Parameter {
        key: "wheelset.load",
        target: Target::WheelLoad,
        lower: 30e3,
        upper: 55e3,
        log: false,
    },
    Parameter {
        key: "bending.mass",
        target: Target::ModeMass(ModeRole::Bending),
        lower: 300.0,
        upper: 800.0,
        log: false,
    },
    Parameter {
        key: "bending.frequency",
        target: Target::ModeFrequency(ModeRole::Bending),
        lower: 60.0,
        upper: 150.0,
        log: false,
    },
    Parameter {
        key: "torsion.inertia",
        target: Target::ModeMass(ModeRole::Torsion),
        lower: 5.0,
        upper: 40.0,
        log: true,
    },
    Parameter {
        key: "track.mass",
        target: Target::TrackMass,
        lower: 100.0,
        upper: 300.0,
        log: false,
    },
    Parameter {
        key: "track.stiffness",
        target: Target::TrackStiffness,
        lower: 5e7,
        upper: 2e8,
        log: true,
    },
    Parameter {
        key: "track.damping",
        target: Target::TrackDamping,
        lower: 1.5e4,
        upper: 1.5e5,
        log: true,
    },
    Parameter {
        key: "track.sleeper_spacing",
        target: Target::SleeperSpacing,
        lower: 0.5,
        upper: 0.7,
        log: false,
    },
    Parameter {
        key: "contact.stiffness",
        target: Target::ContactStiffness,
        lower: 0.8e9,
        upper: 1.2e9,
        log: false,
    },
    Parameter {
        key: "creep.f11",
        target: Target::CreepF11,
        lower: 5e6,
        upper: 8e6,
        log: false,
    },
    Parameter {
        key: "creep.friction",
        target: Target::CreepFriction,
        lower: 0.2,
        upper: 0.5,
        log: false,
    },
    Parameter {
        key: "creep.preload_ratio",
        target: Target::CreepPreloadRatio,
        lower: 0.8,
        upper: 0.995,
        log: false,
    },
    Parameter {
        key: "device.damping_max",
        target: Target::DeviceDampingMax,
        lower: 2e5,
        upper: 2e6,
        log: true,
    },
    Parameter {
        key: "device.time_constant",
        target: Target::DeviceTimeConstant,
        lower: 1e-3,
        upper: 20e-3,
        log: true,
    },
    Parameter {
        key: "unsprung.mass",
        target: Target::ModeMass(ModeRole::Unsprung),
        lower: 300.0,
        upper: 800.0,
        log: false,
    },
    Parameter {
        key: "unsprung.frequency",
        target: Target::ModeFrequency(ModeRole::Unsprung),
        lower: 4.0,
        upper: 10.0,
        log: false,
    },
    Parameter {
        key: "unsprung.damping_ratio",
        target: Target::ModeDampingRatio(ModeRole::Unsprung),
        lower: 0.1,
        upper: 0.5,
        log: false,
    },
    Parameter {
        key: "irregularity.wavelength_max",
        target: Target::WavelengthMax,
        lower: 1.0,
        upper: 10.0,
        log: true,
    },
];

/// The keys of [`PARAMETERS`], comma-separated (the valid keys an unknown
/// one is told about).
fn known_keys() -> String {
    PARAMETERS.map(|p| p.key).join(", ")
}

/// A wheelset mode by its role in the wheelset, not by the name a preset
/// gives it (`w`, `u`, `phi` in the built-in ones; the names play no part).
///
/// The rule is [`WheelsetSpec`]'s own order of its lists: its vertical modes
/// are the bending mode first, then the rigid-body unsprung mass on the
/// primary suspension; the torsional mode is the first of the torsional
/// modes (the modes [`ModeKind::Torsional`] dominates; the wheelset's first
/// torsional eigenmode, which [`torsional_mode`](railwear_model::torsional_mode)
/// finds in the linearisation). The order is structural: [`set`] changes
/// values, never the lists, so a mode keeps its role whatever the
/// calibration does to its mass or frequency (a rule on the frequencies
/// would not). A family without the mode (the 3-DOF `paper` family has no
/// unsprung mode) gives [`CalibrationError::NotApplicable`] naming the key.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModeRole {
    /// The wheelset's bending mode, `wheelset.vertical[0]`.
    Bending,
    /// The rigid-body unsprung mass on the primary suspension,
    /// `wheelset.vertical[1]`.
    Unsprung,
    /// The wheelset's first torsional mode, `wheelset.torsional[0]`.
    Torsion,
}

impl ModeRole {
    /// The kind of degree of freedom the mode is: [`ModeKind::Vertical`]
    /// for the bending and unsprung modes, [`ModeKind::Torsional`] for the
    /// torsion.
    #[must_use]
    pub fn kind(self) -> ModeKind {
        match self {
            Self::Bending | Self::Unsprung => ModeKind::Vertical,
            Self::Torsion => ModeKind::Torsional,
        }
    }

    /// The mode's place in its list of [`WheelsetSpec`] (vertical or
    /// torsional, as [`kind`](Self::kind) says).
    #[must_use]
    pub fn index(self) -> usize {
        match self {
            Self::Bending | Self::Torsion => 0,
            Self::Unsprung => 1,
        }
    }

    /// The mode's path in a model spec: `wheelset.vertical[0]`,
    /// `wheelset.vertical[1]` or `wheelset.torsional[0]`.
    #[must_use]
    pub fn path(self) -> String {
        let list = match self.kind() {
            ModeKind::Torsional => "torsional",
            _ => "vertical",
        };
        format!("wheelset.{list}[{}]", self.index())
    }

    /// The mode in this role of `wheelset`, if it has one.
    #[must_use]
    pub fn mode(self, wheelset: &WheelsetSpec) -> Option<&ModeSpec> {
        let modes = match self.kind() {
            ModeKind::Torsional => &wheelset.torsional,
            _ => &wheelset.vertical,
        };
        modes.get(self.index())
    }

    /// [`mode`](Self::mode), to change.
    pub fn mode_mut(self, wheelset: &mut WheelsetSpec) -> Option<&mut ModeSpec> {
        let modes = match self.kind() {
            ModeKind::Torsional => &mut wheelset.torsional,
            _ => &mut wheelset.vertical,
        };
        modes.get_mut(self.index())
    }

    /// What the mode is, in words (for the messages).
    fn describe(self) -> &'static str {
        match self {
            Self::Bending => "bending mode",
            Self::Unsprung => "unsprung mode (rigid-body mass on the primary suspension)",
            Self::Torsion => "torsional mode",
        }
    }
}

/// The value in a [`Family`] that a calibrated [`Parameter`] reads and
/// sets. Where it covers several values (every track segment's), [`set`]
/// sets them all and [`get`] reads the first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Target {
    /// Wheel radius r \[m\].
    WheelRadius,
    /// Static wheel load P \[N\].
    WheelLoad,
    /// A wheelset mode's modal mass \[kg\] (vertical) or polar moment of
    /// inertia [kg m^2] (torsional).
    ModeMass(ModeRole),
    /// A wheelset mode's undamped natural frequency \[Hz\] (a mode given
    /// by frequency and damping ratio).
    ModeFrequency(ModeRole),
    /// A wheelset mode's damping ratio [-] (a mode given by frequency and
    /// damping ratio).
    ModeDampingRatio(ModeRole),
    /// Every track segment's mass \[kg\].
    TrackMass,
    /// Every track segment's stiffness [N/m].
    TrackStiffness,
    /// Every track segment's damping [N s/m].
    TrackDamping,
    /// The sleeper spacing d \[m\] of every segment on sleepers.
    SleeperSpacing,
    /// Contact stiffness k_c [N/m].
    ContactStiffness,
    /// Creep coefficient f11 \[N\].
    CreepF11,
    /// Friction coefficient mu_f [-].
    CreepFriction,
    /// Creep preload ratio g0 [-].
    CreepPreloadRatio,
    /// The irregularity spectrum's longest wavelength \[m\].
    WavelengthMax,
    /// The E7 device's largest damping b_max [N s/m].
    DeviceDampingMax,
    /// The E7 device's time constant tau \[s\].
    DeviceTimeConstant,
}

/// One value a [`Target`] covers.
enum Slot<'a> {
    /// A value that is always there.
    Value(&'a mut f64),
    /// A mode's frequency or damping ratio, there only when the mode is
    /// given by frequency and damping ratio.
    Given(&'a mut Option<f64>),
}

impl Target {
    /// Every value the target covers in `family`, the one [`get`] reads
    /// first; `Err(why)` when there is none.
    fn slots(self, family: &mut Family) -> Result<Vec<Slot<'_>>, String> {
        let m = &mut family.model;
        let segments = &mut m.track.segments;
        let slots = match self {
            Self::WheelRadius => vec![Slot::Value(&mut m.wheelset.radius)],
            Self::WheelLoad => vec![Slot::Value(&mut m.wheelset.load)],
            Self::ModeMass(role) | Self::ModeFrequency(role) | Self::ModeDampingRatio(role) => {
                let mode = role.mode_mut(&mut m.wheelset).ok_or_else(|| {
                    format!("the model has no {} ({})", role.describe(), role.path())
                })?;
                vec![match self {
                    Self::ModeFrequency(_) => Slot::Given(&mut mode.frequency),
                    Self::ModeDampingRatio(_) => Slot::Given(&mut mode.damping_ratio),
                    _ => Slot::Value(&mut mode.mass),
                }]
            }
            Self::TrackMass => segments
                .iter_mut()
                .map(|s| Slot::Value(&mut s.mass))
                .collect(),
            Self::TrackStiffness => segments
                .iter_mut()
                .map(|s| Slot::Value(&mut s.stiffness))
                .collect(),
            Self::TrackDamping => segments
                .iter_mut()
                .map(|s| Slot::Value(&mut s.damping))
                .collect(),
            Self::SleeperSpacing => segments
                .iter_mut()
                .filter_map(|s| match &mut s.support {
                    Support::Sleepers { spacing, .. } => Some(Slot::Value(spacing)),
                    Support::Continuous => None,
                })
                .collect(),
            Self::ContactStiffness => vec![Slot::Value(&mut m.contact.stiffness)],
            Self::CreepF11 => vec![Slot::Value(&mut m.creep.f11)],
            Self::CreepFriction => vec![Slot::Value(&mut m.creep.friction)],
            Self::CreepPreloadRatio => vec![Slot::Value(&mut m.creep.preload_ratio)],
            Self::WavelengthMax => match &mut m.irregularity {
                IrregularitySpec::Spectrum { wavelength_max, .. } => {
                    vec![Slot::Value(wavelength_max)]
                }
                _ => return Err("the irregularity is not a spectrum".to_string()),
            },
            Self::DeviceDampingMax => vec![Slot::Value(&mut family.device.damping_max)],
            Self::DeviceTimeConstant => vec![Slot::Value(&mut family.device.time_constant)],
        };
        if slots.is_empty() {
            let what = match self {
                Self::SleeperSpacing => "track segment on sleepers",
                _ => "track segment",
            };
            return Err(format!("the model has no {what}"));
        }
        if slots.iter().any(|s| matches!(s, Slot::Given(None))) {
            return Err(
                "the mode is given by stiffness and damping, not by frequency and \
                        damping ratio"
                    .to_string(),
            );
        }
        Ok(slots)
    }
}

/// The parameter with key `key`.
#[must_use]
pub fn parameter(key: &str) -> Option<Parameter> {
    PARAMETERS.iter().copied().find(|p| p.key == key)
}

/// The parameter with key `key`, or the typed error naming it.
fn known(key: &str) -> Result<Parameter, CalibrationError> {
    parameter(key).ok_or_else(|| CalibrationError::UnknownParameter(key.to_string()))
}

/// Why a calibration could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// An unknown parameter key; the message lists the valid ones
    /// ([`PARAMETERS`]).
    #[error("unknown calibration parameter `{0}`: expected one of {keys}", keys = known_keys())]
    UnknownParameter(String),
    /// The family has no such value to set: no mode in that role
    /// ([`ModeRole`]), no segment on sleepers, no irregularity spectrum.
    #[error("parameter `{key}` does not apply to this model: {reason}")]
    NotApplicable {
        /// The key.
        key: String,
        /// Why.
        reason: String,
    },
    /// A run or the model failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The optimiser rejected its settings.
    #[error(transparent)]
    Mcs(#[from] railwear_mcs::McsError),
    /// The worker threads could not be set up, or a result is missing.
    #[error("calibration workers: {0}")]
    Worker(String),
    /// A claim in the spec's `claims` that has no margin to calibrate on.
    #[error(
        "calibration claims: `{0}` has no margin (it is measured, not required): expected some of C1, C2, C3, C5, C6"
    )]
    NoMargin(ClaimId),
}

/// `f` of every item, on a rayon pool of `threads` threads (0: one per
/// core), in the items' order. Each item is evaluated alone and rayon's
/// indexed `collect` puts the results back in order, so the result does not
/// depend on the thread count.
///
/// # Errors
/// [`CalibrationError::Worker`] if the pool cannot be built.
fn evaluate_in_parallel<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(&T) -> R + Sync + Send,
) -> Result<Vec<R>, CalibrationError> {
    use rayon::prelude::*;
    if threads == 1 || items.len() <= 1 {
        return Ok(items.iter().map(f).collect());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| CalibrationError::Worker(e.to_string()))?;
    Ok(pool.install(|| items.par_iter().map(f).collect()))
}

/// A model family's parameters: the model and the device E7 installs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Family {
    /// The model (E4's: variable stiffness, full irregularities).
    pub model: ModelSpec,
    /// The E7 device.
    pub device: DeviceSpec,
}

/// Sets parameter `key` of `family` to `value` (in the units of its
/// [`Target`]; every value the target covers).
///
/// # Errors
/// [`CalibrationError::UnknownParameter`] for a key not in [`PARAMETERS`];
/// [`CalibrationError::NotApplicable`] naming the key when the family has
/// nothing to set (no mode in that role, no segment on sleepers, no
/// irregularity spectrum).
pub fn set(family: &mut Family, key: &str, value: f64) -> Result<(), CalibrationError> {
    for slot in slots(family, &known(key)?)? {
        match slot {
            Slot::Value(v) => *v = value,
            Slot::Given(v) => *v = Some(value),
        }
    }
    Ok(())
}

/// Reads parameter `key` of `family` (the first value its [`Target`]
/// covers).
///
/// # Errors
/// As [`set`].
pub fn get(family: &Family, key: &str) -> Result<f64, CalibrationError> {
    let p = known(key)?;
    let mut probe = family.clone();
    let value = match slots(&mut probe, &p)?.into_iter().next() {
        Some(Slot::Value(v)) => *v,
        Some(Slot::Given(v)) => v.unwrap_or(f64::NAN),
        None => f64::NAN,
    };
    Ok(value)
}

/// The values parameter `p` covers in `family`, or the error naming its key.
fn slots<'a>(family: &'a mut Family, p: &Parameter) -> Result<Vec<Slot<'a>>, CalibrationError> {
    p.target
        .slots(family)
        .map_err(|reason| CalibrationError::NotApplicable {
            key: p.key.to_string(),
            reason,
        })
}

/// How far each claim is past its criterion (positive: holds), in the
/// units of [`margins`]; `None` where not evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Margins {
    /// C1: `ln(ratio / 2)`.
    pub c1: f64,
    /// C2: `min(ln(depth / 0.25), ln(depth / (2 depth_E3)))`.
    pub c2: f64,
    /// C3: `min(1 - |lambda / lambda_expected - 1| / 0.1, log2(nearness))`,
    /// nearness being how much nearer the torsional mode lies to the peak
    /// than any other mode ([`torsion_nearness`](crate::claims::torsion_nearness)).
    pub c3: f64,
    /// C5: `min(ln((1 - 0.65) / (1 - reduction)), ln((1 - short) / (1 - long)))`, NaN if not run.
    pub c5: f64,
    /// C6: `ln(0.7 / ratio)`, the ratio of the short-wave abrasion rate
    /// E3 / E4 (the claim's verdict quantity).
    pub c6: f64,
    /// E7's optimal gain, NaN if not run \[kg\].
    pub gain: f64,
    /// E7's reduction of the window max, NaN if not run [-].
    pub reduction: f64,
}

fn run_model(model: &ModelSpec, run: &RunSpec) -> Result<RunOutput, SimError> {
    let plant = Plant::new(model)?;
    run_plant("calibration", &plant, run, None)
}

/// The claims' margins for `family` from E3, E4 and (with `e7_budget > 0`)
/// an E7 optimisation with that many simulations.
///
/// # Errors
/// A model that does not build or a run that fails.
pub fn margins(family: &Family, run: &RunSpec, e7_budget: usize) -> Result<Margins, SimError> {
    margins_on(family, run, e7_budget, true)
}

/// [`margins`], with E3 and E4 side by side on two threads when
/// `side_by_side` (the same result either way: each run is sequential and
/// its own).
fn margins_on(
    family: &Family,
    run: &RunSpec,
    e7_budget: usize,
    side_by_side: bool,
) -> Result<Margins, SimError> {
    let e3_model = experiment(&family.model, 3, &family.device);
    let e4_model = experiment(&family.model, 4, &family.device);
    let (e3, e4) = if side_by_side {
        std::thread::scope(|scope| {
            let h = scope.spawn(|| run_model(&e3_model, run));
            let e4 = run_model(&e4_model, run);
            let e3 = h.join().unwrap_or_else(|_| {
                Err(SimError::Observer("calibration run panicked".to_string()))
            });
            (e3, e4)
        })
    } else {
        (run_model(&e3_model, run), run_model(&e4_model, run))
    };
    let (e3, e4) = (e3?, e4?);
    let plant = Plant::new(&e4_model)?;
    let modes = railwear_model::linearise(&plant)?.modes;
    let torsion = railwear_model::torsional_mode(&modes).map_or(f64::NAN, |m| m.frequency);
    let d = e4_model.track.sleeper_spacing().unwrap_or(f64::NAN);
    let q = ClaimQuantities::measure(&e3, &e4, &modes, plant.speed(), d, torsion);
    let mut m = Margins {
        c1: q.c1_margin(),
        c2: q.c2_margin(),
        c3: q.c3_margin(),
        c5: f64::NAN,
        c6: q.c6_margin(),
        gain: f64::NAN,
        reduction: f64::NAN,
    };
    if e7_budget > 0 {
        let model = experiment(&family.model, 7, &family.device);
        let scenario = Scenario::custom(
            "calibration-e7",
            run.clone(),
            Some(OptimiseSpec::new(e7_gain_bounds(&model), e7_budget)),
            model,
        );
        let out = optimise_gain(&scenario, &E7_BANDS, &mut |_, _, _| {})?;
        if let Some(s) = out.case("semi-active") {
            m.gain = out.gain;
            m.reduction = s.max_reduction;
            m.c5 = c5_margin(s);
        }
    }
    Ok(m)
}

/// `family` with irregularity seed `seed`.
#[must_use]
pub fn with_seed(family: &Family, seed: u64) -> Family {
    let mut f = family.clone();
    if let IrregularitySpec::Spectrum { seed: s, .. } = &mut f.model.irregularity {
        *s = seed;
    }
    f
}

/// The element-wise worst [`margins`] over `seeds` (the family's own seed
/// when `seeds` is empty); gain and reduction are those of the worst C5.
/// With `threads` = 1 everything runs on the calling thread; otherwise the
/// seeds are shared by `threads` workers (0: one per core), each running
/// its E3 and E4 side by side. The result is the same, bit for bit, for any
/// thread count.
///
/// # Errors
/// As [`margins`], or [`CalibrationError::Worker`] if the worker threads
/// cannot be set up.
pub fn worst_margins(
    family: &Family,
    run: &RunSpec,
    e7_budget: usize,
    seeds: &[u64],
    threads: usize,
) -> Result<Margins, CalibrationError> {
    let side_by_side = threads != 1;
    if seeds.is_empty() {
        return Ok(margins_on(family, run, e7_budget, side_by_side)?);
    }
    let per_seed = evaluate_in_parallel(seeds, threads, |&seed| {
        margins_on(&with_seed(family, seed), run, e7_budget, side_by_side)
    })?;
    let mut worst: Option<Margins> = None;
    for m in per_seed {
        let m = m?;
        worst = Some(match worst {
            None => m,
            Some(w) => {
                let c5_worse = m.c5 < w.c5 || w.c5.is_nan();
                Margins {
                    c1: w.c1.min(m.c1),
                    c2: w.c2.min(m.c2),
                    c3: w.c3.min(m.c3),
                    c5: if c5_worse { m.c5 } else { w.c5 },
                    c6: w.c6.min(m.c6),
                    gain: if c5_worse { m.gain } else { w.gain },
                    reduction: if c5_worse { m.reduction } else { w.reduction },
                }
            }
        });
    }
    Ok(worst.unwrap_or_default())
}

/// What to calibrate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationSpec {
    /// The keys searched (each in [`PARAMETERS`]).
    pub keys: Vec<String>,
    /// Claims the objective asks for, some of C1, C2, C3, C5, C6 (C4 has
    /// no margin and is refused).
    pub claims: Vec<ClaimId>,
    /// The safety margin wanted on each claim (in its margin's units; 0.2
    /// is about 20 % past a ratio criterion).
    pub safety: f64,
    /// Weight of the pull towards the starting values (per unit of the
    /// normalised range, squared).
    pub regularisation: f64,
    /// MCS budget (simulated families).
    pub evaluations: usize,
    /// Simulations per E7 optimisation inside the objective (only if C5 is asked for).
    pub e7_budget: usize,
    /// Irregularity seeds the margins are taken over (the worst of them
    /// counts), so that the claims do not rest on one realisation.
    pub seeds: Vec<u64>,
}

/// One evaluated point of the calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationPoint {
    /// Parameter values, in the order of the spec's keys.
    pub values: Vec<f64>,
    /// The objective.
    pub objective: f64,
    /// The margins.
    pub margins: Margins,
}

/// The outcome of a calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// The family with the best values set.
    pub family: Family,
    /// The best point.
    pub best: CalibrationPoint,
    /// The spec.
    pub spec: CalibrationSpec,
    /// Objective evaluations.
    pub evaluations: usize,
    /// The evaluations that failed (counted as +infinity by MCS) with
    /// their causes, in the order made (left out of the JSON when none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub failures: Vec<PointFailure>,
}

/// A calibration point whose evaluation failed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointFailure {
    /// The parameter values tried, in the order of the spec's keys.
    pub values: Vec<f64>,
    /// Why it failed.
    pub error: String,
}

/// The objective for given margins.
#[must_use]
pub fn penalty(spec: &CalibrationSpec, m: &Margins) -> f64 {
    let mut p = 0.0;
    for c in &spec.claims {
        let margin = match c {
            ClaimId::C1 => m.c1,
            ClaimId::C2 => m.c2,
            ClaimId::C3 => m.c3,
            ClaimId::C5 => m.c5,
            ClaimId::C6 => m.c6,
            // Refused by `calibrate` before any run.
            ClaimId::C4 => continue,
        };
        let margin = if margin.is_nan() {
            -10.0
        } else {
            margin.max(-10.0)
        };
        p += (spec.safety - margin).max(0.0);
    }
    p
}

/// Calibrates `start` by MCS over `spec.keys` within their ranges;
/// `progress(evaluations, budget, best)` after each. Each evaluation runs
/// its seeds with `threads` as in [`worst_margins`]: the calibration is the
/// same for any thread count.
///
/// # Errors
/// Unknown keys, keys that do not apply, or a starting point that fails.
pub fn calibrate(
    start: &Family,
    run: &RunSpec,
    spec: &CalibrationSpec,
    threads: usize,
    progress: &mut dyn FnMut(usize, usize, f64),
) -> Result<Calibration, CalibrationError> {
    let params: Vec<Parameter> = spec
        .keys
        .iter()
        .map(|k| known(k))
        .collect::<Result<_, _>>()?;
    let x0: Vec<f64> = params
        .iter()
        .map(|p| get(start, p.key))
        .collect::<Result<_, _>>()?;
    let to_unit = |p: &Parameter, v: f64| {
        if p.log {
            (v.ln() - p.lower.ln()) / (p.upper.ln() - p.lower.ln())
        } else {
            (v - p.lower) / (p.upper - p.lower)
        }
    };
    let from_unit = |p: &Parameter, u: f64| {
        if p.log {
            (p.lower.ln() + u * (p.upper.ln() - p.lower.ln())).exp()
        } else {
            p.lower + u * (p.upper - p.lower)
        }
    };
    let u0: Vec<f64> = params
        .iter()
        .zip(&x0)
        .map(|(p, v)| to_unit(p, *v).clamp(0.0, 1.0))
        .collect();
    if let Some(&c) = spec.claims.iter().find(|c| !c.has_margin()) {
        return Err(CalibrationError::NoMargin(c));
    }
    let e7_budget = if spec.claims.contains(&ClaimId::C5) {
        spec.e7_budget
    } else {
        0
    };
    let values_of = |u: &[f64]| -> Vec<f64> {
        params
            .iter()
            .zip(u)
            .map(|(p, ui)| from_unit(p, *ui))
            .collect()
    };
    let evaluate = |u: &[f64]| -> Result<CalibrationPoint, CalibrationError> {
        let mut f = start.clone();
        let values = values_of(u);
        for (p, v) in params.iter().zip(&values) {
            set(&mut f, p.key, *v)?;
        }
        let m = worst_margins(&f, run, e7_budget, &spec.seeds, threads)?;
        let pull: f64 = u.iter().zip(&u0).map(|(a, b)| (a - b) * (a - b)).sum();
        Ok(CalibrationPoint {
            values,
            objective: penalty(spec, &m) + spec.regularisation * pull,
            margins: m,
        })
    };
    let mut best: Option<CalibrationPoint> = None;
    let mut tried = Vec::new();
    let mut objective = |u: &[f64]| -> Result<f64, CalibrationError> {
        let point = evaluate(u).inspect_err(|_| tried.push(values_of(u)))?;
        let f = point.objective;
        if best.as_ref().is_none_or(|b| f < b.objective) {
            best = Some(point);
        }
        Ok(f)
    };
    let n = params.len();
    let options = McsOptions::default().with_max_evaluations(spec.evaluations)?;
    let mcs = Mcs::new(vec![0.0; n], vec![1.0; n], options)?;
    let (result, failed) = mcs.minimize_fallible(&mut objective, |p: &Progress| {
        progress(p.evaluations, p.max_evaluations, p.best_f);
    })?;
    let failures = failed
        .into_iter()
        .zip(tried)
        .map(|(f, values)| PointFailure {
            values,
            error: f.error.to_string(),
        })
        .collect();
    let best = match best {
        Some(b) => b,
        None => evaluate(&u0)?,
    };
    let mut family = start.clone();
    for (p, v) in params.iter().zip(&best.values) {
        set(&mut family, p.key, *v)?;
    }
    Ok(Calibration {
        family,
        best,
        spec: spec.clone(),
        evaluations: result.evaluations,
        failures,
    })
}

/// One row of a sensitivity table: the claims' margins with one parameter
/// moved down and up by a tenth of its range (clamped to the range).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivityRow {
    /// The parameter.
    pub key: String,
    /// Its calibrated value.
    pub value: f64,
    /// The value moved down, and the margins there.
    pub down: (f64, Margins),
    /// The value moved up, and the margins there.
    pub up: (f64, Margins),
}

/// The sensitivity of the claims' margins to each of `keys` around
/// `family` (one seed: the family's own; E7 with `e7_budget` simulations,
/// none if 0). Threads as in [`worst_margins`]; the table is the same for
/// any thread count.
///
/// # Errors
/// Unknown keys, or a run that fails.
pub fn sensitivity(
    family: &Family,
    run: &RunSpec,
    keys: &[String],
    e7_budget: usize,
    threads: usize,
) -> Result<(Margins, Vec<SensitivityRow>), CalibrationError> {
    // Every moved family first (so that a bad key fails before any run),
    // then all runs on the worker threads, in a fixed order.
    let mut moved: Vec<(f64, Family)> = vec![(f64::NAN, family.clone())];
    let mut values = Vec::with_capacity(keys.len());
    for key in keys {
        let p = known(key)?;
        let value = get(family, key)?;
        let step = 0.1 * (p.upper - p.lower);
        for v in [(value - step).max(p.lower), (value + step).min(p.upper)] {
            let mut f = family.clone();
            set(&mut f, key, v)?;
            moved.push((v, f));
        }
        values.push(value);
    }
    let side_by_side = threads != 1;
    let results = evaluate_in_parallel(&moved, threads, |(_, f)| {
        margins_on(f, run, e7_budget, side_by_side)
    })?;
    let mut results = moved
        .iter()
        .zip(results)
        .map(|((v, _), m)| m.map(|m| (*v, m)));
    let mut next = || {
        results
            .next()
            .ok_or_else(|| CalibrationError::Worker("a sensitivity run is missing".to_string()))?
            .map_err(CalibrationError::from)
    };
    let base = next()?.1;
    let mut rows = Vec::with_capacity(keys.len());
    for (key, value) in keys.iter().zip(values) {
        let down = next()?;
        let up = next()?;
        rows.push(SensitivityRow {
            key: key.clone(),
            value,
            down,
            up,
        });
    }
    Ok((base, rows))
}

/// The calibration as recorded for the committed preset `family`: the
/// preset it starts from and the spec (`validation/README.md` describes
/// the stages; for `extended` this is the last stage, which starts from the
/// calibrated preset itself). `None` for an unknown family.
#[must_use]
pub fn recorded(family: &str) -> Option<(&'static str, CalibrationSpec)> {
    let keys = |extended: bool| -> Vec<String> {
        PARAMETERS
            .iter()
            .filter(|p| {
                let unsprung = p.key.starts_with("unsprung");
                let device = p.key.starts_with("device");
                let band = p.key == "irregularity.wavelength_max";
                if extended {
                    !band
                } else {
                    !unsprung && !device
                }
            })
            .map(|p| p.key.to_string())
            .collect()
    };
    match family {
        "paper" => Some((
            "paper-defaults",
            CalibrationSpec {
                keys: keys(false),
                claims: vec![ClaimId::C1, ClaimId::C2, ClaimId::C3, ClaimId::C6],
                safety: 0.2,
                regularisation: 0.05,
                evaluations: 5000,
                e7_budget: 30,
                seeds: vec![1, 2, 3],
            },
        )),
        "extended" => Some((
            "extended",
            CalibrationSpec {
                keys: keys(true),
                claims: vec![
                    ClaimId::C1,
                    ClaimId::C2,
                    ClaimId::C3,
                    ClaimId::C5,
                    ClaimId::C6,
                ],
                safety: 0.2,
                regularisation: 0.05,
                evaluations: 600,
                e7_budget: 30,
                seeds: vec![1, 2],
            },
        )),
        _ => None,
    }
}
