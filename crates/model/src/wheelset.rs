//! The wheelset: vertical (bending, rigid-body) and torsional modes
//! (MODEL.md sections 3 and 7).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::error::{ModelError, finite, non_negative, positive};

/// One modal degree of freedom, `m q'' + b q' + k q = p F` where `F` is the
/// modal force at the contact (`N - P` for vertical modes, `-r T` for
/// torsional ones).
///
/// Give either `stiffness` and `damping`, or `frequency` and `damping_ratio`
/// (`k = m (2 pi f)^2`, `b = 2 zeta m 2 pi f`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct ModeSpec {
    /// Name; state names derive from it (`z_<name>`, `dz_<name>` for vertical
    /// modes, `<name>`, `d<name>` for torsional ones).
    pub name: String,
    /// Modal mass m \[kg\] (vertical) or polar moment of inertia J [kg m^2] (torsional).
    pub mass: f64,
    /// Modal stiffness k [N/m] or [N m/rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f64>,
    /// Modal damping b [N s/m] or [N m s/rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
    /// Undamped natural frequency f \[Hz\] of the mode on its own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency: Option<f64>,
    /// Damping ratio zeta [-].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_ratio: Option<f64>,
    /// Participation factor p at the contact [-] (default 1).
    #[serde(default = "one")]
    pub participation: f64,
}

fn one() -> f64 {
    1.0
}

impl ModeSpec {
    /// A mode given by mass, frequency \[Hz\] and damping ratio, participation 1.
    #[must_use]
    pub fn from_frequency(name: &str, mass: f64, frequency: f64, damping_ratio: f64) -> Self {
        Self {
            name: name.to_string(),
            mass,
            stiffness: None,
            damping: None,
            frequency: Some(frequency),
            damping_ratio: Some(damping_ratio),
            participation: 1.0,
        }
    }

    /// A mode given by mass, stiffness and damping, participation 1.
    #[must_use]
    pub fn from_coefficients(name: &str, mass: f64, stiffness: f64, damping: f64) -> Self {
        Self {
            name: name.to_string(),
            mass,
            stiffness: Some(stiffness),
            damping: Some(damping),
            frequency: None,
            damping_ratio: None,
            participation: 1.0,
        }
    }
}

/// A validated mode in (m, k, b) form.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// Name.
    pub name: String,
    /// Mass m \[kg\] or inertia J [kg m^2].
    pub mass: f64,
    /// Stiffness k [N/m] or [N m/rad].
    pub stiffness: f64,
    /// Damping b [N s/m] or [N m s/rad].
    pub damping: f64,
    /// Participation factor p [-].
    pub participation: f64,
}

/// Highest undamped natural frequency `sqrt(k/m) / (2 pi)` a wheelset mode
/// may have \[Hz\]: past the 20 kHz of any wheel/rail vibration that
/// matters for wear, and a time scale (1.6 us) that already asks for 3e5
/// steps per simulated second.
pub const MAX_MODE_FREQUENCY: f64 = 1e5;
/// Highest damping rate `b / m` of a wheelset mode [1/s] (a time scale of
/// 0.1 us; a damping ratio of 8 at the highest frequency).
pub const MAX_MODE_DAMPING_RATE: f64 = 1e7;
/// Largest |participation factor| p of a mode at the contact [-]
/// (participation factors of modes normalised to the contact are of order 1).
pub const MAX_PARTICIPATION: f64 = 1e3;

impl Mode {
    /// Validates `spec`; `key` is its path (`wheelset.vertical[0]`). Besides
    /// each value on its own, the derived quantities must be physical: the
    /// stiffness and damping finite, the natural frequency at most
    /// [`MAX_MODE_FREQUENCY`], the damping rate `b / m` at most
    /// [`MAX_MODE_DAMPING_RATE`], |p| at most [`MAX_PARTICIPATION`] (a
    /// frequency of 1e300 Hz would otherwise give an infinite stiffness).
    ///
    /// # Errors
    /// [`ModelError`] naming the offending key.
    pub fn new(spec: &ModeSpec, key: &str) -> Result<Self, ModelError> {
        if spec.name.trim().is_empty() {
            return Err(ModelError::Missing {
                key: format!("{key}.name"),
                hint: "give the mode a name",
            });
        }
        let mass = positive(format!("{key}.mass"), spec.mass)?;
        let (stiffness, damping) = match (
            spec.stiffness,
            spec.damping,
            spec.frequency,
            spec.damping_ratio,
        ) {
            (Some(k), Some(b), None, None) => (
                positive(format!("{key}.stiffness"), k)?,
                non_negative(format!("{key}.damping"), b)?,
            ),
            (None, None, Some(f), Some(z)) => {
                let f = positive(format!("{key}.frequency"), f)?;
                let z = non_negative(format!("{key}.damping_ratio"), z)?;
                let w = 2.0 * PI * f;
                (mass * w * w, 2.0 * z * mass * w)
            }
            (None, None, None, None) => {
                return Err(ModelError::Missing {
                    key: format!("{key}.stiffness"),
                    hint: "give `stiffness` and `damping`, or `frequency` and `damping_ratio`",
                });
            }
            _ => {
                return Err(ModelError::Conflict {
                    key: key.to_string(),
                    reason: "give exactly one pair: `stiffness` and `damping`, or `frequency` and `damping_ratio`",
                });
            }
        };
        let participation = finite(format!("{key}.participation"), spec.participation)?;
        if participation == 0.0 {
            return Err(ModelError::OutOfRange {
                key: format!("{key}.participation"),
                value: 0.0,
                valid: "a non-zero number",
            });
        }
        if participation.abs() > MAX_PARTICIPATION {
            return Err(ModelError::OutOfRange {
                key: format!("{key}.participation"),
                value: participation,
                valid: "a number with |p| <= 1e3",
            });
        }
        // The key that set the stiffness and damping: the pair given.
        let (k_key, b_key) = if spec.frequency.is_some() {
            ("frequency", "damping_ratio")
        } else {
            ("stiffness", "damping")
        };
        let frequency = (stiffness / mass).sqrt() / (2.0 * PI);
        if !(stiffness.is_finite() && frequency <= MAX_MODE_FREQUENCY) {
            return Err(ModelError::OutOfRange {
                key: format!("{key}.{k_key}"),
                value: spec.frequency.or(spec.stiffness).unwrap_or(stiffness),
                valid: "a value giving a finite stiffness and a natural frequency sqrt(k/m)/(2 pi) <= 1e5 Hz",
            });
        }
        if !(damping.is_finite() && damping / mass <= MAX_MODE_DAMPING_RATE) {
            return Err(ModelError::OutOfRange {
                key: format!("{key}.{b_key}"),
                value: spec.damping_ratio.or(spec.damping).unwrap_or(damping),
                valid: "a value giving a finite damping and a damping rate b/m <= 1e7 1/s",
            });
        }
        Ok(Self {
            name: spec.name.clone(),
            mass,
            stiffness,
            damping,
            participation,
        })
    }

    /// Undamped natural frequency sqrt(k/m) / (2 pi) \[Hz\].
    #[must_use]
    pub fn frequency(&self) -> f64 {
        (self.stiffness / self.mass).sqrt() / (2.0 * PI)
    }
}

/// The wheelset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct WheelsetSpec {
    /// Wheel radius r \[m\] (range 0.30-0.35).
    pub radius: f64,
    /// Static wheel load P \[N\] (range 30e3-55e3).
    pub load: f64,
    /// Vertical modes at the contact (at least one), in this order: the
    /// bending mode, then a rigid-body unsprung mass on the primary
    /// suspension, then any others (the calibration's `bending.*` and
    /// `unsprung.*` keys find the modes by this order, not by name).
    pub vertical: Vec<ModeSpec>,
    /// Torsional modes (at least one); the first is the wheelset's first
    /// torsional mode (the calibration's `torsion.inertia`).
    pub torsional: Vec<ModeSpec>,
}
