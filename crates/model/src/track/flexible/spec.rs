//! The flexible track's parameters as read from scenario files
//! (TRACK.md section 3), and their validation.
//!
//! [`FlexibleTrackSpec`] is the serde form (every TRACK.md section 3
//! parameter, the mesh, an optional ballast mass layer, the semi-active
//! devices at chosen sleepers). [`FlexibleTrackSpec::validate`] checks every
//! value against TRACK.md's range and returns a [`FlexibleTrackParams`],
//! whose fields are public so that validation cases outside TRACK.md's
//! ranges (an undamped track, a shear-rigid rail, a continuous Winkler
//! foundation) can be built in code.

use serde::{Deserialize, Serialize};

use super::element::BeamSection;
use crate::device::{Device, DeviceSpec};
use crate::error::{ModelError, non_negative, positive};

/// Checks that `value` lies in `[lo, hi]` (TRACK.md section 3's range).
fn in_range(
    key: String,
    value: f64,
    lo: f64,
    hi: f64,
    valid: &'static str,
) -> Result<f64, ModelError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(ModelError::OutOfRange { key, value, valid })
    }
}

/// Checks an integer count against `[lo, hi]`.
fn count_in_range(
    key: String,
    value: usize,
    lo: usize,
    hi: usize,
    valid: &'static str,
) -> Result<usize, ModelError> {
    if (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(ModelError::OutOfRange {
            key,
            value: value as f64,
            valid,
        })
    }
}

/// How the rail's two ends are held (TRACK.md 1.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndCondition {
    /// `w = theta = 0` at both ends (TRACK.md's choice).
    #[default]
    Clamped,
    /// `w = 0`, rotation free, at both ends (a simply supported rail).
    Pinned,
}

/// Where the pads, sleepers and ballast hold the rail.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SupportLayout {
    /// A pad, a sleeper and its ballast at every sleeper `x_j = j d`
    /// (TRACK.md's discretely supported track).
    #[default]
    Sleepers,
    /// The same support smeared along the rail: a pad, a sleeper mass and
    /// ballast at every rail node, each carrying `1 / ne` of a sleeper's
    /// values (loss factors unchanged), so the support per metre, the mesh
    /// and the rail are those of the discrete track and only the
    /// discreteness is gone. The constant-stiffness twin of the flexible
    /// track (the lumped model's E3 against E4; claims C1, C2, C6); the
    /// supports are `d / ne` apart, their pinned-pinned frequency far above
    /// any of interest. Devices need discrete sleepers.
    Continuous,
}

/// Which formulation of the flexible track's time domain a run uses
/// (TRACK.md 1.6). In a scenario file:
/// `formulation = { kind = "modal", cutoff = 4000.0 }` (or `kind = "full"`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum FormulationSpec {
    /// Every rail node, sleeper and ballast mass a state; the HRZ lumped
    /// mass, with a sparse analytic Jacobian (the default).
    #[default]
    Full,
    /// The track's modes with the consistent mass up to `cutoff` \[Hz\]
    /// (range 100-50000; default 4000, TRACK.md's 3-5 kHz), coupled to the
    /// wheel through the interpolated mode shapes.
    Modal {
        /// Cut-off frequency `f_cut` \[Hz\].
        #[serde(default = "default_cutoff")]
        cutoff: f64,
    },
}

fn default_cutoff() -> f64 {
    super::modal::DEFAULT_MODAL_CUTOFF
}

impl FormulationSpec {
    /// Checks the cut-off's range; `key` is the formulation's path in a
    /// scenario file (`model.track.flexible.formulation`).
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] naming `{key}.cutoff`.
    pub fn validate(&self, key: &str) -> Result<Self, ModelError> {
        match *self {
            Self::Full => Ok(Self::Full),
            Self::Modal { cutoff } => Ok(Self::Modal {
                cutoff: in_range(
                    format!("{key}.cutoff"),
                    cutoff,
                    100.0,
                    50_000.0,
                    "a cut-off frequency in [100, 50000] Hz (TRACK.md: 3000-5000)",
                )?,
            }),
        }
    }
}

/// An optional ballast mass layer under each sleeper (two-layer support,
/// TRACK.md 1.2): the ballast spring `k_b, c_b` then connects the sleeper
/// to this mass, which rests on the subgrade spring given here.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct BallastMassSpec {
    /// Ballast mass per sleeper per rail m_bal \[kg\] (> 0; TRACK.md gives no range).
    pub mass: f64,
    /// Subgrade stiffness under the ballast mass k_g [N/m] (> 0).
    pub stiffness: f64,
    /// Subgrade viscous damping c_g [N s/m] (>= 0; time domain).
    pub damping: f64,
    /// Subgrade loss factor eta_g [-] (in [0, 2]; frequency domain).
    pub loss_factor: f64,
}

/// Semi-active devices (MODEL.md section 6) between chosen sleepers and the
/// ground, in parallel with the ballast; one device, with its own current
/// state and its own sensor, at each listed sleeper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct SleeperDevicesSpec {
    /// Sleeper indices `j` (the sleeper at `x_j = j d`), each in
    /// `1..=bays - 1` (the end sleepers sit under the clamped ends and are not modelled).
    pub sleepers: Vec<usize>,
    /// The device at each of these sleepers.
    pub device: DeviceSpec,
}

impl SleeperDevicesSpec {
    /// The device `device` at each of the sleepers `sleepers` (indices `j`,
    /// the sleeper at `x_j = j d`).
    #[must_use]
    pub fn new(sleepers: Vec<usize>, device: DeviceSpec) -> Self {
        Self { sleepers, device }
    }
}

/// The flexible, discretely supported track of TRACK.md: one rail of
/// Rayleigh-Timoshenko elements on pads, sleepers and ballast. Values in SI
/// units; the ranges are TRACK.md section 3's (a parameter there without a
/// range must be finite and positive).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct FlexibleTrackSpec {
    /// Rail Young's modulus E \[Pa\] (60E1: 210e9).
    pub young_modulus: f64,
    /// Rail shear modulus G \[Pa\] (81e9; range 77e9-81e9).
    pub shear_modulus: f64,
    /// Shear coefficient kappa [-] (0.4; range 0.34-0.4).
    pub shear_coefficient: f64,
    /// Steel density rho [kg/m^3] (7850).
    pub density: f64,
    /// Second moment of area I [m^4] (60E1: 3038.3e-8; range 3038e-8-3217e-8).
    pub second_moment: f64,
    /// Cross-section area A [m^2] (60E1: 76.70e-4).
    pub area: f64,
    /// Rail loss factor eta_r [-] (frequency domain; default 0, range 0-0.1).
    #[serde(default)]
    pub rail_loss_factor: f64,
    /// Stiffness-proportional rail damping beta_r \[s\] (time domain:
    /// `C_r = beta_r K_r`; default 0, range 0-1e-4).
    #[serde(default)]
    pub rail_damping: f64,
    /// Sleeper spacing d \[m\] (0.6; range 0.5-0.7).
    pub sleeper_spacing: f64,
    /// Rail pad stiffness k_p [N/m] (200e6; range 65e6-1e9).
    pub pad_stiffness: f64,
    /// Rail pad viscous damping c_p [N s/m] (28e3; range 15e3-80e3; time domain).
    pub pad_damping: f64,
    /// Rail pad loss factor eta_p [-] (0.25; range 0.1-0.3; frequency domain).
    pub pad_loss_factor: f64,
    /// Sleeper mass per rail m_s \[kg\] (150; range 120-180).
    pub sleeper_mass: f64,
    /// Ballast stiffness per rail k_b [N/m] (40e6; range 30e6-140e6).
    pub ballast_stiffness: f64,
    /// Ballast viscous damping per rail c_b [N s/m] (47e3; range 30e3-80e3; time domain).
    pub ballast_damping: f64,
    /// Ballast loss factor eta_b [-] (1.0; range 0.5-1.0; frequency domain).
    pub ballast_loss_factor: f64,
    /// Number of bays n_bays (sleeper spans; 60; range 2-2000). The rail is
    /// `L = n_bays d` long.
    pub bays: usize,
    /// Rail elements per bay ne (10; range 1-100).
    pub elements_per_bay: usize,
    /// End condition at `x = 0` and `x = L` (default clamped).
    #[serde(default)]
    pub ends: EndCondition,
    /// Optional ballast mass layer under every sleeper.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ballast_mass: Option<BallastMassSpec>,
    /// Semi-active devices at chosen sleepers (default none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub devices: Vec<SleeperDevicesSpec>,
    /// The time domain's formulation: full FE (default) or modal.
    #[serde(default, skip_serializing_if = "is_full")]
    pub formulation: FormulationSpec,
    /// Where the support holds the rail: `"sleepers"` (default) or
    /// `"continuous"` (smeared along the rail, see [`SupportLayout`]).
    #[serde(default, skip_serializing_if = "is_at_sleepers")]
    pub support: SupportLayout,
}

fn is_full(f: &FormulationSpec) -> bool {
    *f == FormulationSpec::Full
}

fn is_at_sleepers(s: &SupportLayout) -> bool {
    *s == SupportLayout::Sleepers
}

impl FlexibleTrackSpec {
    /// TRACK.md section 3's 60E1 track on concrete monoblock sleepers:
    /// E = 210e9 Pa, G = 81e9 Pa, kappa = 0.4, rho = 7850 kg/m^3,
    /// I = 3038.3e-8 m^4, A = 76.70e-4 m^2, d = 0.6 m, k_p = 200e6 N/m,
    /// c_p = 28e3 N s/m, eta_p = 0.25, m_s = 150 kg, k_b = 40e6 N/m,
    /// c_b = 47e3 N s/m, eta_b = 1.0, 60 bays of 10 elements, clamped ends,
    /// no ballast mass layer, no rail damping, no devices.
    #[must_use]
    pub fn track_md() -> Self {
        Self {
            young_modulus: 210e9,
            shear_modulus: 81e9,
            shear_coefficient: 0.4,
            density: 7850.0,
            second_moment: 3038.3e-8,
            area: 76.70e-4,
            rail_loss_factor: 0.0,
            rail_damping: 0.0,
            sleeper_spacing: 0.6,
            pad_stiffness: 200e6,
            pad_damping: 28e3,
            pad_loss_factor: 0.25,
            sleeper_mass: 150.0,
            ballast_stiffness: 40e6,
            ballast_damping: 47e3,
            ballast_loss_factor: 1.0,
            bays: 60,
            elements_per_bay: 10,
            ends: EndCondition::Clamped,
            ballast_mass: None,
            devices: Vec::new(),
            formulation: FormulationSpec::Full,
            support: SupportLayout::Sleepers,
        }
    }

    /// Checks every value against TRACK.md section 3's range; `key` is the
    /// spec's path in a scenario file (`track`), prefixed to every error.
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] naming the key (`track.pad_stiffness`,
    /// `track.devices[0].sleepers[2]`, ...) and the valid range; a device
    /// listed twice at the same sleeper is [`ModelError::Conflict`].
    pub fn validate(&self, key: &str) -> Result<FlexibleTrackParams, ModelError> {
        let k = |name: &str| format!("{key}.{name}");
        let e = positive(k("young_modulus"), self.young_modulus)?;
        let g = in_range(
            k("shear_modulus"),
            self.shear_modulus,
            77e9,
            81e9,
            "a shear modulus in [77e9, 81e9] Pa",
        )?;
        let kappa = in_range(
            k("shear_coefficient"),
            self.shear_coefficient,
            0.34,
            0.4,
            "a shear coefficient in [0.34, 0.4]",
        )?;
        let rho = positive(k("density"), self.density)?;
        let i = in_range(
            k("second_moment"),
            self.second_moment,
            3038e-8,
            3217e-8,
            "a second moment of area in [3038e-8, 3217e-8] m^4 (60E1)",
        )?;
        let a = positive(k("area"), self.area)?;
        let eta_r = in_range(
            k("rail_loss_factor"),
            self.rail_loss_factor,
            0.0,
            0.1,
            "a loss factor in [0, 0.1]",
        )?;
        let beta_r = in_range(
            k("rail_damping"),
            self.rail_damping,
            0.0,
            1e-4,
            "a stiffness-proportional damping in [0, 1e-4] s",
        )?;
        let d = in_range(
            k("sleeper_spacing"),
            self.sleeper_spacing,
            0.5,
            0.7,
            "a sleeper spacing in [0.5, 0.7] m",
        )?;
        let k_p = in_range(
            k("pad_stiffness"),
            self.pad_stiffness,
            65e6,
            1e9,
            "a pad stiffness in [65e6, 1e9] N/m",
        )?;
        let c_p = in_range(
            k("pad_damping"),
            self.pad_damping,
            15e3,
            80e3,
            "a pad damping in [15e3, 80e3] N s/m",
        )?;
        let eta_p = in_range(
            k("pad_loss_factor"),
            self.pad_loss_factor,
            0.1,
            0.3,
            "a pad loss factor in [0.1, 0.3]",
        )?;
        let m_s = in_range(
            k("sleeper_mass"),
            self.sleeper_mass,
            120.0,
            180.0,
            "a sleeper mass per rail in [120, 180] kg",
        )?;
        let k_b = in_range(
            k("ballast_stiffness"),
            self.ballast_stiffness,
            30e6,
            140e6,
            "a ballast stiffness in [30e6, 140e6] N/m",
        )?;
        let c_b = in_range(
            k("ballast_damping"),
            self.ballast_damping,
            30e3,
            80e3,
            "a ballast damping in [30e3, 80e3] N s/m",
        )?;
        let eta_b = in_range(
            k("ballast_loss_factor"),
            self.ballast_loss_factor,
            0.5,
            1.0,
            "a ballast loss factor in [0.5, 1.0]",
        )?;
        let bays = count_in_range(
            k("bays"),
            self.bays,
            2,
            2000,
            "a number of bays in [2, 2000]",
        )?;
        let ne = count_in_range(
            k("elements_per_bay"),
            self.elements_per_bay,
            1,
            100,
            "a number of elements per bay in [1, 100]",
        )?;
        let ballast_mass = match &self.ballast_mass {
            None => None,
            Some(b) => Some(BallastMass {
                mass: positive(k("ballast_mass.mass"), b.mass)?,
                stiffness: positive(k("ballast_mass.stiffness"), b.stiffness)?,
                damping: non_negative(k("ballast_mass.damping"), b.damping)?,
                loss_factor: in_range(
                    k("ballast_mass.loss_factor"),
                    b.loss_factor,
                    0.0,
                    2.0,
                    "a loss factor in [0, 2]",
                )?,
            }),
        };
        let mut devices: Vec<SleeperDevice> = Vec::new();
        for (g_idx, group) in self.devices.iter().enumerate() {
            let gkey = k(&format!("devices[{g_idx}]"));
            if group.sleepers.is_empty() {
                return Err(ModelError::Empty {
                    key: format!("{gkey}.sleepers"),
                    hint: "list the sleeper indices that carry this device",
                });
            }
            let device = Device::new(&group.device, &format!("{gkey}.device"))?;
            for (s_idx, &j) in group.sleepers.iter().enumerate() {
                let skey = format!("{gkey}.sleepers[{s_idx}]");
                let j = count_in_range(
                    skey.clone(),
                    j,
                    1,
                    bays - 1,
                    "a sleeper index in 1..=bays-1 (sleeper j sits at x = j d)",
                )?;
                if devices.iter().any(|dv| dv.sleeper == j) {
                    return Err(ModelError::Conflict {
                        key: skey,
                        reason: "this sleeper already carries a device",
                    });
                }
                devices.push(SleeperDevice { sleeper: j, device });
            }
        }
        devices.sort_by_key(|dv| dv.sleeper);
        if self.support == SupportLayout::Continuous && !devices.is_empty() {
            return Err(ModelError::Conflict {
                key: k("devices"),
                reason: "devices sit at sleepers: a continuously supported track (support = \"continuous\") has none",
            });
        }
        let params = FlexibleTrackParams {
            section: BeamSection::from_material(e, g, kappa, rho, i, a),
            rail_loss_factor: eta_r,
            rail_damping: beta_r,
            bays,
            elements_per_bay: ne,
            sleeper_spacing: d,
            ends: self.ends,
            support: Some(DiscreteSupport {
                pad_stiffness: k_p,
                pad_damping: c_p,
                pad_loss_factor: eta_p,
                sleeper_mass: m_s,
                ballast_stiffness: k_b,
                ballast_damping: c_b,
                ballast_loss_factor: eta_b,
                ballast_mass,
            }),
            foundation: None,
            devices,
        };
        Ok(match self.support {
            SupportLayout::Sleepers => params,
            SupportLayout::Continuous => params.smeared(),
        })
    }
}

/// A validated ballast mass layer (see [`BallastMassSpec`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallastMass {
    /// m_bal \[kg\].
    pub mass: f64,
    /// Subgrade stiffness k_g [N/m].
    pub stiffness: f64,
    /// Subgrade damping c_g [N s/m].
    pub damping: f64,
    /// Subgrade loss factor eta_g [-].
    pub loss_factor: f64,
}

/// The discrete support at every interior sleeper: pad, sleeper mass,
/// ballast (TRACK.md 1.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteSupport {
    /// k_p [N/m].
    pub pad_stiffness: f64,
    /// c_p [N s/m].
    pub pad_damping: f64,
    /// eta_p [-].
    pub pad_loss_factor: f64,
    /// m_s \[kg\].
    pub sleeper_mass: f64,
    /// k_b [N/m].
    pub ballast_stiffness: f64,
    /// c_b [N s/m].
    pub ballast_damping: f64,
    /// eta_b [-].
    pub ballast_loss_factor: f64,
    /// The optional ballast mass layer.
    pub ballast_mass: Option<BallastMass>,
}

/// A continuous (Winkler) foundation under the whole rail: the
/// elastic-foundation reference of TRACK.md section 4 items 2-3 and a slab
/// track. Not in scenario files (TRACK.md's track is discretely supported).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Foundation {
    /// Foundation modulus k_f [N/m^2].
    pub modulus: f64,
    /// Viscous damping per metre c_f [N s/m^2] (time domain).
    pub damping: f64,
    /// Loss factor eta_f [-] (frequency domain).
    pub loss_factor: f64,
}

/// A device at one sleeper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SleeperDevice {
    /// Sleeper index j (at `x_j = j d`), in `1..=bays - 1`.
    pub sleeper: usize,
    /// The validated device.
    pub device: Device,
}

/// The validated flexible track, ready for [`FlexibleTrack::new`](super::FlexibleTrack::new).
///
/// Built by [`FlexibleTrackSpec::validate`] (TRACK.md's ranges checked), or
/// in code for validation cases outside them: the fields are public, and
/// [`FlexibleTrack::new`](super::FlexibleTrack::new) only checks that the
/// values make a well-posed structure.
#[derive(Debug, Clone, PartialEq)]
pub struct FlexibleTrackParams {
    /// The rail's section (EI, kappa G A, m_r, rho I).
    pub section: BeamSection,
    /// eta_r [-] (frequency domain).
    pub rail_loss_factor: f64,
    /// beta_r \[s\] (time domain, `C_r = beta_r K_r`).
    pub rail_damping: f64,
    /// n_bays.
    pub bays: usize,
    /// ne.
    pub elements_per_bay: usize,
    /// d \[m\].
    pub sleeper_spacing: f64,
    /// End condition.
    pub ends: EndCondition,
    /// Pads, sleepers and ballast at the interior sleepers `j = 1..bays-1`
    /// (None: no sleepers).
    pub support: Option<DiscreteSupport>,
    /// A continuous foundation under the whole rail (None: none).
    pub foundation: Option<Foundation>,
    /// Devices, sorted by sleeper, at most one per sleeper.
    pub devices: Vec<SleeperDevice>,
}

impl FlexibleTrackParams {
    /// The same track with its support smeared along the rail
    /// ([`SupportLayout::Continuous`]): a support at every rail node, `ne`
    /// times as many bays of one element, each support (pad, sleeper,
    /// ballast and ballast mass) carrying `1 / ne` of a sleeper's
    /// stiffness, damping and mass; loss factors unchanged. The rail, its
    /// mesh, its length and the support per metre are the same. A track
    /// without a discrete support, or of one element per bay, is returned
    /// as it is.
    #[must_use]
    pub fn smeared(&self) -> Self {
        let ne = self.elements_per_bay;
        let mut t = self.clone();
        let Some(s) = &mut t.support else {
            return t;
        };
        if ne == 1 {
            return t;
        }
        let per_bay = ne as f64;
        s.pad_stiffness /= per_bay;
        s.pad_damping /= per_bay;
        s.sleeper_mass /= per_bay;
        s.ballast_stiffness /= per_bay;
        s.ballast_damping /= per_bay;
        if let Some(b) = &mut s.ballast_mass {
            b.mass /= per_bay;
            b.stiffness /= per_bay;
            b.damping /= per_bay;
        }
        t.bays = self.bays * ne;
        t.elements_per_bay = 1;
        t.sleeper_spacing = self.sleeper_spacing / per_bay;
        t
    }

    /// The rail's length `L = n_bays d` \[m\].
    #[must_use]
    pub fn length(&self) -> f64 {
        self.bays as f64 * self.sleeper_spacing
    }

    /// The element length `l = d / ne` \[m\].
    #[must_use]
    pub fn element_length(&self) -> f64 {
        self.sleeper_spacing / self.elements_per_bay as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::ControllerSpec;

    #[test]
    fn track_md_values_validate() {
        let p = FlexibleTrackSpec::track_md().validate("track").unwrap();
        assert_eq!(p.bays, 60);
        assert!((p.length() - 36.0).abs() < 1e-12);
        assert!((p.element_length() - 0.06).abs() < 1e-15);
    }

    #[test]
    fn out_of_range_values_name_their_key() {
        type Mutation = fn(&mut FlexibleTrackSpec);
        let cases: Vec<(Mutation, &str)> = vec![
            (|s| s.shear_modulus = 70e9, "track.shear_modulus"),
            (|s| s.shear_coefficient = 0.5, "track.shear_coefficient"),
            (|s| s.second_moment = 1e-5, "track.second_moment"),
            (|s| s.sleeper_spacing = 0.8, "track.sleeper_spacing"),
            (|s| s.pad_stiffness = 1e7, "track.pad_stiffness"),
            (|s| s.pad_damping = f64::NAN, "track.pad_damping"),
            (|s| s.pad_loss_factor = 0.0, "track.pad_loss_factor"),
            (|s| s.sleeper_mass = 300.0, "track.sleeper_mass"),
            (|s| s.ballast_stiffness = 2e8, "track.ballast_stiffness"),
            (|s| s.ballast_damping = 1e3, "track.ballast_damping"),
            (|s| s.ballast_loss_factor = 2.0, "track.ballast_loss_factor"),
            (|s| s.bays = 1, "track.bays"),
            (|s| s.elements_per_bay = 0, "track.elements_per_bay"),
            (|s| s.young_modulus = -1.0, "track.young_modulus"),
            (|s| s.rail_damping = 1.0, "track.rail_damping"),
        ];
        for (mutate, key) in cases {
            let mut s = FlexibleTrackSpec::track_md();
            mutate(&mut s);
            let err = s.validate("track").unwrap_err().to_string();
            assert!(err.contains(&format!("`{key}`")), "{key}: {err}");
        }
    }

    #[test]
    fn devices_outside_the_track_or_doubled_are_refused() {
        let dev = DeviceSpec::estimate(ControllerSpec::AccelerationFeedback { gain: -100.0 });
        let mut s = FlexibleTrackSpec::track_md();
        s.devices = vec![SleeperDevicesSpec {
            sleepers: vec![5, 60],
            device: dev.clone(),
        }];
        let err = s.validate("track").unwrap_err().to_string();
        assert!(err.contains("track.devices[0].sleepers[1]"), "{err}");
        s.devices = vec![
            SleeperDevicesSpec {
                sleepers: vec![5, 7],
                device: dev.clone(),
            },
            SleeperDevicesSpec {
                sleepers: vec![7],
                device: dev.clone(),
            },
        ];
        let err = s.validate("track").unwrap_err().to_string();
        assert!(err.contains("track.devices[1].sleepers[0]"), "{err}");
        s.devices = vec![SleeperDevicesSpec {
            sleepers: vec![9, 3],
            device: dev,
        }];
        let p = s.validate("track").unwrap();
        assert_eq!(
            p.devices.iter().map(|d| d.sleeper).collect::<Vec<_>>(),
            [3, 9]
        );
        // A continuously supported track has no sleepers to put them at.
        s.support = SupportLayout::Continuous;
        let err = s.validate("track").unwrap_err().to_string();
        assert!(
            err.contains("track.devices") && err.contains("continuous"),
            "{err}"
        );
    }

    /// `support = "continuous"` smears each sleeper's pad, mass and ballast
    /// over its bay's `ne` nodes: the totals per metre are the discrete
    /// track's to round-off, and the key reads from a scenario's TOML.
    #[test]
    fn continuous_support_keeps_the_support_per_metre() {
        let text = format!(
            "{}support = \"continuous\"\n",
            toml::to_string(&FlexibleTrackSpec::track_md()).unwrap()
        );
        let spec: FlexibleTrackSpec = toml::from_str(&text).unwrap();
        assert_eq!(spec.support, SupportLayout::Continuous);
        let twin = spec.validate("track").unwrap();
        let discrete = FlexibleTrackSpec::track_md().validate("track").unwrap();
        assert_eq!((twin.bays, twin.elements_per_bay), (600, 1));
        assert!((twin.element_length() - discrete.element_length()).abs() < 1e-15);
        let (t, d) = (twin.support.unwrap(), discrete.support.unwrap());
        let per_metre = |x: f64, spacing: f64| x / spacing;
        for (a, b) in [
            (t.pad_stiffness, d.pad_stiffness),
            (t.pad_damping, d.pad_damping),
            (t.sleeper_mass, d.sleeper_mass),
            (t.ballast_stiffness, d.ballast_stiffness),
            (t.ballast_damping, d.ballast_damping),
        ] {
            let (a, b) = (
                per_metre(a, twin.sleeper_spacing),
                per_metre(b, discrete.sleeper_spacing),
            );
            assert!((a / b - 1.0).abs() < 1e-14, "{a} vs {b}");
        }
        assert_eq!(t.pad_loss_factor, d.pad_loss_factor);
        assert_eq!(t.ballast_loss_factor, d.ballast_loss_factor);
    }

    #[test]
    fn spec_reads_from_toml_and_rejects_unknown_keys() {
        let text = toml::to_string(&FlexibleTrackSpec::track_md()).unwrap();
        let back: FlexibleTrackSpec = toml::from_str(&text).unwrap();
        assert_eq!(back, FlexibleTrackSpec::track_md());
        let bad = format!("{text}\npad_stifness = 1.0\n");
        assert!(toml::from_str::<FlexibleTrackSpec>(&bad).is_err());
    }
}
