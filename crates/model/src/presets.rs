//! The built-in models: `paper` (the 3-DOF, 6-state model of the paper) and
//! `extended` (with a rigid-body unsprung mode on the primary suspension),
//! each calibrated within MODEL.md section 10's ranges, and their
//! uncalibrated starting points `paper-defaults` (MODEL.md's defaults
//! exactly) and `extended-defaults`.

use crate::contact::{ContactSpec, NormalLaw};
use crate::creep::{CreepLawKind, CreepSpec};
use crate::device::{ControllerSpec, DeviceSpec};
use crate::irregularity::{IrregularitySpec, Psd};
use crate::spec::ModelSpec;
use crate::track::{SegmentSpec, Support, TrackSpec};
use crate::wheelset::{ModeSpec, WheelsetSpec};

/// Names of the built-in presets: the calibrated models first, then
/// MODEL.md's uncalibrated defaults.
pub const NAMES: [&str; 4] = ["paper", "extended", "paper-defaults", "extended-defaults"];

/// The preset called `name`, if there is one.
#[must_use]
pub fn by_name(name: &str) -> Option<ModelSpec> {
    match name {
        "paper" => Some(paper()),
        "extended" => Some(extended()),
        "paper-defaults" => Some(paper_defaults()),
        "extended-defaults" => Some(extended_defaults()),
        _ => None,
    }
}

/// The paper's model (Vaculín, Valášek & Preumont, Table 1) with MODEL.md
/// section 10's default (uncalibrated) values: one vertical bending mode `w`
/// (600 kg, 110 Hz, zeta 0.02), one torsional mode `phi` (15 kg m^2, 300 Hz,
/// zeta 0.01), one track segment on sleepers (150 kg, 1e8 N/m, 5e4 N s/m,
/// d = 0.6 m, alpha = 0.3), linear contact (1e9 N/m, 1e2 N s/m), cubic
/// creep (f11 = 7.5e6 N, mu_f = 0.35, g0 = 0.95), the DB high-level
/// irregularity with 255 harmonics over 0.01-10 m, at 15 m/s with P = 50 kN
/// and r = 0.34 m.
#[must_use]
pub fn paper_defaults() -> ModelSpec {
    ModelSpec {
        speed: 15.0,
        wheelset: WheelsetSpec {
            radius: 0.34,
            load: 50e3,
            vertical: vec![ModeSpec::from_frequency("w", 600.0, 110.0, 0.02)],
            torsional: vec![ModeSpec::from_frequency("phi", 15.0, 300.0, 0.01)],
        },
        track: TrackSpec {
            segments: vec![SegmentSpec {
                start: 0.0,
                end: None,
                mass: 150.0,
                stiffness: 1e8,
                damping: 5e4,
                support: Support::Sleepers {
                    spacing: 0.6,
                    variation: 0.3,
                },
                device: None,
            }],
            flexible: None,
        },
        contact: ContactSpec::new(NormalLaw::Linear, 1.0e9, 1e2),
        creep: CreepSpec::new(CreepLawKind::Cubic, 7.5e6, 0.35, 0.95),
        irregularity: IrregularitySpec::Spectrum {
            psd: Psd::DB_HIGH,
            harmonics: 255,
            wavelength_min: 0.01,
            wavelength_max: 10.0,
            seed: 1,
            scale: 1.0,
        },
    }
}

/// [`paper_defaults`] plus a rigid-body unsprung mode `u` (600 kg on a
/// 6 Hz, zeta 0.3 primary suspension; MODEL.md section 10), so that
/// long-wave irregularities are followed by the wheelset instead of loading
/// the grounded bending spring.
#[must_use]
pub fn extended_defaults() -> ModelSpec {
    let mut spec = paper_defaults();
    spec.wheelset
        .vertical
        .push(ModeSpec::from_frequency("u", 600.0, 6.0, 0.3));
    spec
}

/// The 3-DOF paper model with the estimated parameters calibrated inside
/// MODEL.md section 10's ranges so that claims C1, C2 and C3 hold
/// (`railwear-paper`'s calibration by MCS; values, ranges, objective and
/// sensitivities in `validation/README.md`). Differences from
/// [`paper_defaults`]: r = 0.3487 m, P = 44.14 kN, bending mode 756.4 kg at
/// 86.47 Hz, J = 9.071 kg m^2, track 204.1 kg, 6.52e7 N/m, 7.79e4 N s/m on
/// sleepers every 0.52 m, k_c = 8.767e8 N/m, f11 = 7.89e6 N, mu_f = 0.3497,
/// g0 = 0.9913, and the irregularity band 0.01-1 m: the grounded bending
/// spring of the 3-DOF model turns longer waves into quasi-static contact
/// forces (40 kN for the 0.6 mm offset of the full band) that a real
/// wheelset, riding on its primary suspension, follows instead.
#[must_use]
pub fn paper() -> ModelSpec {
    let mut spec = paper_defaults();
    spec.wheelset.radius = 0.3487;
    spec.wheelset.load = 44.14e3;
    spec.wheelset.vertical[0] = ModeSpec::from_frequency("w", 756.4, 86.47, 0.02);
    spec.wheelset.torsional[0] = ModeSpec::from_frequency("phi", 9.071, 300.0, 0.01);
    let track = &mut spec.track.segments[0];
    track.mass = 204.1;
    track.stiffness = 6.52e7;
    track.damping = 7.79e4;
    track.support = Support::Sleepers {
        spacing: 0.52,
        variation: 0.3,
    };
    spec.contact.stiffness = 8.767e8;
    spec.creep = CreepSpec::new(CreepLawKind::Cubic, 7.89e6, 0.3497, 0.9913);
    if let IrregularitySpec::Spectrum { wavelength_max, .. } = &mut spec.irregularity {
        *wavelength_max = 1.0;
    }
    spec
}

/// The extended model: the paper's model plus a rigid-body unsprung mode
/// `u` on the primary suspension, with the full 0.01-10 m irregularity band
/// (h about +-1 mm, as in the paper's Fig. 3), calibrated inside MODEL.md
/// section 10's ranges so that C1, C2, C3 and C5 hold (values, objective and
/// sensitivities in `validation/README.md`): r = 0.35 m, P = 48.9 kN,
/// bending mode 729.2 kg at 107.2 Hz, J = 12.75 kg m^2, track 211.3 kg,
/// 5.535e7 N/m, 1.124e5 N s/m on sleepers every 0.5 m, k_c = 9.8e8 N/m,
/// f11 = 7.268e6 N, mu_f = 0.3523, g0 = 0.9853, unsprung mode 350 kg at
/// 7.783 Hz with zeta 0.1; its E7 device ([`device`]) has b_max =
/// 7.096e5 N s/m and tau = 12.53 ms.
#[must_use]
pub fn extended() -> ModelSpec {
    let mut spec = paper_defaults();
    spec.wheelset.radius = 0.35;
    spec.wheelset.load = 48.9e3;
    spec.wheelset.vertical = vec![
        ModeSpec::from_frequency("w", 729.2, 107.2, 0.02),
        ModeSpec::from_frequency("u", 350.0, 7.783, 0.1),
    ];
    spec.wheelset.torsional[0] = ModeSpec::from_frequency("phi", 12.75, 300.0, 0.01);
    let track = &mut spec.track.segments[0];
    track.mass = 211.3;
    track.stiffness = 5.535e7;
    track.damping = 1.124e5;
    track.support = Support::Sleepers {
        spacing: 0.5,
        variation: 0.3,
    };
    spec.contact.stiffness = 9.8e8;
    spec.creep = CreepSpec::new(CreepLawKind::Cubic, 7.268e6, 0.3523, 0.9853);
    spec
}

/// The semi-active sleeper damper the preset `name` carries in experiment
/// E7 (paper section 4.1), with acceleration feedback at zero gain (the
/// optimiser sets the gain): MODEL.md section 10's MR damper estimate.
#[must_use]
pub fn device(name: &str) -> Option<DeviceSpec> {
    match name {
        "paper" | "paper-defaults" | "extended-defaults" => {
            Some(DeviceSpec::estimate(ControllerSpec::AccelerationFeedback {
                gain: 0.0,
            }))
        }
        "extended" => {
            let mut d = DeviceSpec::estimate(ControllerSpec::AccelerationFeedback { gain: 0.0 });
            d.damping_max = 7.096e5;
            d.time_constant = 12.53e-3;
            Some(d)
        }
        _ => None,
    }
}

/// `spec` with every segment continuously supported (constant track
/// stiffness: the paper's Fig. 5 and 7, and claim C6).
#[must_use]
pub fn with_constant_stiffness(mut spec: ModelSpec) -> ModelSpec {
    for s in &mut spec.track.segments {
        s.support = Support::Continuous;
    }
    spec
}

/// TRACK.md's flexible track (section 3: 60E1 rail on 200 MN/m pads,
/// 150 kg sleepers, 40 MN/m ballast, 60 bays of 10 elements, clamped ends)
/// under the [`extended`] wheelset, the physically natural one on a
/// flexible track (TRACK.md 1.5). The lumped segments of `extended` stay
/// for the time-domain plant until it runs on the flexible track.
#[must_use]
pub fn flexible() -> ModelSpec {
    let mut spec = extended();
    spec.track.flexible = Some(crate::track::flexible::FlexibleTrackSpec::track_md());
    spec
}
