//! The paper's experiment catalogue: the built-in scenarios (E3 to E7 of
//! MODEL.md section 9 on each model family, the flexible track's F1 to F3
//! of TRACK.md section 5), how an experiment is made from a base model, the
//! bounds E7 searches, and the wavelength bands E7's comparison reports.
//!
//! `railwear-sim` runs any [`Scenario`]; which scenarios the paper has, and
//! what their names mean, is this module's.
//!
//! ```
//! use railwear_paper::catalogue;
//! use railwear_sim::run_scenario;
//!
//! let mut scenario = catalogue::builtin("paper-e4").unwrap();
//! scenario.run.duration = 0.05; // a short run for the example
//! scenario.run.window = [0.2, 0.75];
//! let out = run_scenario(&scenario, None).unwrap();
//! assert!(out.summary.abrasion.max > 0.0);
//! ```

use std::path::Path;

use railwear_methods::Method;
use railwear_model::flexible::SupportLayout;
use railwear_model::{DeviceSpec, IrregularitySpec, ModelSpec, presets};
use railwear_sim::{IntegratorSpec, OptimiseSpec, RunSpec, Scenario, SimError, WaveBands};

/// Long waves of the abrasion rate: wavelengths above 0.3 m (paper 4.3:
/// "particularly the long waves are suppressed"), `[shortest, longest]` \[m\].
pub const LONG_WAVES: [f64; 2] = [0.3, 10.0];
/// Short waves: wavelengths below 0.1 m ("the amplitude of the short
/// waves remains"), `[shortest, longest]` \[m\].
pub const SHORT_WAVES_SPLIT: [f64; 2] = [0.01, 0.1];
/// The bands E7's comparison reports ([`railwear_sim::optimise_gain`]'s
/// `bands`): [`LONG_WAVES`] and [`SHORT_WAVES_SPLIT`].
pub const E7_BANDS: WaveBands = WaveBands::new(LONG_WAVES, SHORT_WAVES_SPLIT);

/// The built-in scenario names: for each model family (see
/// [`presets::NAMES`]) its E4 run under the family's name, and E3 to E7
/// (E7's passive reference as `-e7-passive`); and the flexible track's
/// experiments (TRACK.md section 5).
pub const SCENARIOS: [&str; 33] = [
    "paper",
    "paper-e3",
    "paper-e4",
    "paper-e5",
    "paper-e6",
    "paper-e7",
    "paper-e7-passive",
    "extended",
    "extended-e3",
    "extended-e4",
    "extended-e5",
    "extended-e6",
    "extended-e7",
    "extended-e7-passive",
    "paper-defaults",
    "paper-defaults-e3",
    "paper-defaults-e4",
    "paper-defaults-e5",
    "paper-defaults-e6",
    "paper-defaults-e7",
    "paper-defaults-e7-passive",
    "extended-defaults",
    "extended-defaults-e3",
    "extended-defaults-e4",
    "extended-defaults-e5",
    "extended-defaults-e6",
    "extended-defaults-e7",
    "extended-defaults-e7-passive",
    "flexible-f1",
    "flexible-f2",
    "flexible-f2-continuous",
    "flexible-f2-39",
    "flexible-f3",
];

/// The paper's experiment `id` (3 to 7) on a base model (MODEL.md section 9):
/// E3 constant stiffness with full irregularities, E4 variable stiffness
/// full, E5 constant at 1/10, E6 variable at 1/10, E7 variable stiffness
/// with the semi-active `device` on every segment (its gain is what E7
/// optimises).
#[must_use]
pub fn experiment(base: &ModelSpec, id: u8, device: &DeviceSpec) -> ModelSpec {
    let mut m = base.clone();
    if matches!(id, 3 | 5) {
        m = presets::with_constant_stiffness(m);
    }
    if matches!(id, 5 | 6) {
        let scale = match &base.irregularity {
            IrregularitySpec::Spectrum { scale, .. } | IrregularitySpec::Profile { scale, .. } => {
                *scale
            }
            _ => 1.0,
        };
        m.set_irregularity_scale(0.1 * scale);
    }
    if id == 7 {
        for s in &mut m.track.segments {
            s.device = Some(device.clone());
        }
    }
    m
}

/// Bounds of k_opt for E7 \[kg\], `[-k, k]` with `k = 1.25 b_max d / (2 pi v)`.
///
/// The device gives `F = b dz_t` with `b` in `[b_min, b_max]`; acceleration
/// feedback asks for `b = k_opt ddz_t / dz_t`, whose size for a track
/// oscillation at frequency `f` is `|k_opt| 2 pi f`. The slowest forcing the
/// device meets is the sleeper passing, `f = v / d` (25 Hz in the paper);
/// beyond `|k_opt| = b_max d / (2 pi v)` the demand saturates at `b_max` for
/// every frequency present, and the law is a bang-bang switch between soft
/// and hard that larger gains no longer change. The 25 % margin lets the
/// optimiser see that plateau. Both signs are allowed: the paper's sign
/// convention for the acceleration is not known. Falls back to +-4000 kg
/// (MODEL.md's defaults give 3979 kg) without a device or sleepers.
#[must_use]
pub fn e7_gain_bounds(model: &ModelSpec) -> [f64; 2] {
    let k = model
        .track
        .segments
        .iter()
        .find_map(|s| match (&s.device, s.support) {
            (Some(d), railwear_model::Support::Sleepers { spacing, .. }) => {
                Some(1.25 * d.damping_max * spacing / (2.0 * std::f64::consts::PI * model.speed))
            }
            _ => None,
        })
        .filter(|k| k.is_finite() && *k > 0.0)
        .unwrap_or(4000.0);
    [-k, k]
}

/// Bays of the flexible experiments' track (the wheel's path plus
/// [`END_MARGIN_BAYS`](railwear_sim::END_MARGIN_BAYS) at each end, with room to
/// spare; the window's results converge with the length:
/// `crates/sim/tests/flexible.rs`).
pub const FLEXIBLE_BAYS: usize = 24;
/// Rail elements per bay of the flexible experiments. TRACK.md's 10 give
/// the receptance within 0.2 % but not the moving contact: the interpolated
/// point stiffness varies along each 6 cm element and excites a 6 cm wave
/// that doubles the window's mean |w| (F2 at 15 m/s: 3.21e-2 N with 10,
/// 1.63e-2 / 1.62e-2 / 1.59e-2 N with 20 / 30 / 40 elements per bay).
pub const FLEXIBLE_ELEMENTS_PER_BAY: usize = 20;
/// The flexible experiments' evaluation window \[m\] of the run: 2.5 bays
/// after a start transient of one bay.
pub const FLEXIBLE_WINDOW: [f64; 2] = [0.6, 2.1];

/// The flexible track's time-domain experiments (TRACK.md section 5):
/// `flexible-f2` at 15 m/s, `flexible-f2-39` at 39 m/s (140 km/h), the
/// `flexible` preset's extended wheelset and DB irregularity on TRACK.md's
/// track; `flexible-f2-continuous` the 15 m/s run on the constant-stiffness
/// twin (the support smeared along the rail: E3's role for claims C1, C2
/// and C6); `flexible-f3` the 15 m/s run with a semi-active device under
/// every sleeper of the window, its acceleration-feedback gain optimised by
/// MCS.
fn flexible_experiment(name: &str) -> Option<Scenario> {
    let mut support = SupportLayout::Sleepers;
    let (speed, devices, description) = match name {
        "flexible-f2" => (
            15.0,
            false,
            "F2 (TRACK.md 5): the flexible track (full FE) at 15 m/s, DB irregularity",
        ),
        "flexible-f2-continuous" => {
            support = SupportLayout::Continuous;
            (
                15.0,
                false,
                "F2's constant-stiffness twin: flexible-f2 with the pads, sleepers and ballast \
                 smeared along the rail (support = \"continuous\"), E3's role for C1, C2, C6",
            )
        }
        "flexible-f2-39" => (
            39.0,
            false,
            "F2 (TRACK.md 5): the flexible track (full FE) at 39 m/s (140 km/h), DB irregularity",
        ),
        "flexible-f3" => (
            15.0,
            true,
            "F3 (TRACK.md 5): semi-active devices at every sleeper of the window, \
             acceleration feedback on each sleeper, gain optimised by MCS",
        ),
        _ => return None,
    };
    let mut model = presets::flexible();
    model.speed = speed;
    let spec = model.track.flexible.as_mut()?;
    spec.bays = FLEXIBLE_BAYS;
    spec.elements_per_bay = FLEXIBLE_ELEMENTS_PER_BAY;
    spec.support = support;
    let [a, b] = FLEXIBLE_WINDOW;
    let duration = b / speed;
    let mut run = RunSpec::default();
    run.duration = duration;
    run.output_spacing = 1e-3;
    run.window = FLEXIBLE_WINDOW;
    run.integrator = IntegratorSpec::adaptive(Method::Radau5, 1e-5);
    run.integrator.atol = None;
    let mut optimise = None;
    if devices {
        let device = presets::device("extended")?;
        let sleepers = railwear_sim::window_sleepers(spec, speed, duration, [a, b]).ok()?;
        spec.devices = vec![railwear_model::flexible::SleeperDevicesSpec::new(
            sleepers,
            device.clone(),
        )];
        let k =
            1.25 * device.damping_max * spec.sleeper_spacing / (2.0 * std::f64::consts::PI * speed);
        optimise = Some(OptimiseSpec::new([-k, k], 0));
    }
    Some(described(
        Scenario::custom(name, run, optimise, model),
        description,
    ))
}

/// The built-in scenario `name` (see [`SCENARIOS`]); `None` for any other
/// name.
#[must_use]
pub fn builtin(name: &str) -> Option<Scenario> {
    if name == "flexible-f1" {
        return Some(described(
            Scenario::custom(name, RunSpec::default(), None, presets::flexible()),
            "F1 (TRACK.md 5): the flexible track's receptance at mid-span and above a \
             sleeper (`railwear receptance`)",
        ));
    }
    if let Some(s) = flexible_experiment(name) {
        return Some(s);
    }
    // The longest family name that the scenario name starts with.
    let family = presets::NAMES
        .iter()
        .filter(|f| name == **f || name.starts_with(&format!("{f}-")))
        .max_by_key(|f| f.len())?;
    let rest = name.strip_prefix(family).and_then(|r| r.strip_prefix('-'));
    let base = presets::by_name(family)?;
    let device = presets::device(family)?;
    let (id, passive) = match rest {
        None => (4, false),
        Some("e3") => (3, false),
        Some("e4") => (4, false),
        Some("e5") => (5, false),
        Some("e6") => (6, false),
        Some("e7") => (7, false),
        Some("e7-passive") => (4, true),
        Some(_) => return None,
    };
    let model = experiment(&base, id, &device);
    let description = match (id, passive) {
        (3, _) => "E3 (Fig. 5): constant track stiffness, full irregularities",
        (4, false) => "E4 (Fig. 6): variable track stiffness, full irregularities",
        (4, true) => "E7 reference (Fig. 11): the passive track of E7, without device",
        (5, _) => "E5 (Fig. 7): constant track stiffness, irregularities x 1/10",
        (6, _) => "E6 (Fig. 8): variable track stiffness, irregularities x 1/10",
        _ => "E7 (Fig. 11): semi-active track, acceleration feedback optimised by MCS",
    };
    let optimise = (id == 7).then(|| OptimiseSpec::new(e7_gain_bounds(&model), 0));
    Some(described(
        Scenario::custom(name, RunSpec::default(), optimise, model),
        &format!("{description} ({family} model)"),
    ))
}

/// A built-in scenario by name (see [`SCENARIOS`]), or else a scenario
/// file at that path ([`Scenario::from_file`]).
///
/// # Errors
/// [`SimError::UnknownScenario`], listing the built-in names, when it is
/// neither; the file's errors.
pub fn load(name_or_path: &str) -> Result<Scenario, SimError> {
    if let Some(s) = builtin(name_or_path) {
        return Ok(s);
    }
    let path = Path::new(name_or_path);
    if path.is_file() {
        return Scenario::from_file(path);
    }
    Err(SimError::UnknownScenario {
        name: name_or_path.to_string(),
        known: SCENARIOS.join(", "),
    })
}

/// `scenario` with its description set to `description`.
fn described(mut scenario: Scenario, description: &str) -> Scenario {
    scenario.description = description.to_string();
    scenario
}
