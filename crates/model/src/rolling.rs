//! What both track kinds share about the wheelset rolling on the rail:
//! its speed, radius and load, its vertical and torsional modes, the
//! contact and creep laws with the pre-load's steady creepage, and the
//! irregularity (MODEL.md sections 2-5). The lumped [`Plant`](crate::Plant)
//! and the [`FlexiblePlant`](crate::flexible::FlexiblePlant) validate and
//! evaluate these through this one type, so the contact state at a point
//! (creepage, creep force, abrasion rate) is defined once.

use crate::contact::{Contact, NormalForce};
use crate::creep::{CreepForce, CreepLaw};
use crate::error::{ModelError, positive};
use crate::irregularity::Irregularity;
use crate::outputs::DerivedOutput;
use crate::spec::ModelSpec;
use crate::wheelset::{Mode, ModeSpec};

/// The wheelset on the rail, validated from a [`ModelSpec`].
#[derive(Debug, Clone)]
pub(crate) struct RollingWheelset {
    /// Vehicle speed v [m/s].
    pub speed: f64,
    /// Wheel radius r \[m\].
    pub radius: f64,
    /// Static wheel load P \[N\].
    pub load: f64,
    /// The vertical modes (the wheel's displacement is their sum weighted
    /// by the participations).
    pub vertical: Vec<Mode>,
    /// The torsional modes (the wheel's rotation likewise).
    pub torsional: Vec<Mode>,
    /// The normal contact law.
    pub contact: Contact,
    /// The creep law.
    pub creep: CreepLaw,
    /// Steady creepage eps0 of the pre-load [-].
    pub eps0: f64,
    /// The pre-load's creep force T_c0 \[N\].
    pub preload_force: f64,
    /// The rail irregularity.
    pub irregularity: Irregularity,
}

/// The modes of one list, each validated under its key
/// (`wheelset.vertical[i]`, `wheelset.torsional[i]`), at least one.
fn modes(list: &[ModeSpec], key: &str, hint: &'static str) -> Result<Vec<Mode>, ModelError> {
    if list.is_empty() {
        return Err(ModelError::Empty {
            key: key.into(),
            hint,
        });
    }
    list.iter()
        .enumerate()
        .map(|(i, m)| Mode::new(m, &format!("{key}[{i}]")))
        .collect()
}

impl RollingWheelset {
    /// Validates the wheelset, contact, creep and irregularity of `spec`
    /// (its track is the caller's).
    ///
    /// # Errors
    /// [`ModelError`] naming the first offending parameter.
    pub fn new(spec: &ModelSpec) -> Result<Self, ModelError> {
        let speed = positive("speed", spec.speed)?;
        let radius = positive("wheelset.radius", spec.wheelset.radius)?;
        let load = positive("wheelset.load", spec.wheelset.load)?;
        let vertical = modes(
            &spec.wheelset.vertical,
            "wheelset.vertical",
            "give at least one vertical mode",
        )?;
        let torsional = modes(
            &spec.wheelset.torsional,
            "wheelset.torsional",
            "give at least one torsional mode",
        )?;
        let contact = Contact::new(&spec.contact, load)?;
        let creep = CreepLaw::new(&spec.creep, speed)?;
        let eps0 = creep.steady_creepage(spec.creep.preload_ratio, load)?;
        let preload_force = creep.force(eps0, load).force;
        let irregularity = Irregularity::new(&spec.irregularity)?;
        Ok(Self {
            speed,
            radius,
            load,
            vertical,
            torsional,
            contact,
            creep,
            eps0,
            preload_force,
            irregularity,
        })
    }

    /// The contact state at a point with compression `delta` \[m\], normal
    /// force `normal` and the wheel's torsional rate `dphi` [rad/s]: the
    /// dynamic creepage `eps = -r dphi / v`, the total `s = eps0 + eps`, the
    /// creep force at `s` and `N`, and `T = -T_c(s) + T_c0`.
    pub fn contact_state(&self, delta: f64, normal: NormalForce, dphi: f64) -> ContactState {
        let eps = -self.radius * dphi / self.speed;
        let creepage = self.eps0 + eps;
        let creep = self.creep.force(creepage, normal.force);
        let t_dyn = -creep.force + self.preload_force;
        ContactState {
            delta,
            normal,
            eps,
            creepage,
            creep,
            t_dyn,
        }
    }

    /// The integrators' scales of each torsional mode's angle \[rad\] and
    /// rate [rad/s]: the rate at which the wheel's creepage equals the
    /// pre-load's, `eps0 v / r` (`P / f11` in place of `eps0` without a
    /// pre-load), and that rate over the mode's angular frequency.
    pub fn torsional_scales(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        let eps = if self.eps0 > 0.0 {
            self.eps0
        } else {
            self.load / self.creep.f11()
        };
        let rate = eps * self.speed / self.radius;
        self.torsional
            .iter()
            .map(move |m| (rate / (2.0 * std::f64::consts::PI * m.frequency()), rate))
    }

    /// Appends the wheelset's vertical states (`z_<mode>`, `dz_<mode>`)
    /// with their units.
    pub fn push_vertical_states(&self, names: &mut Vec<String>, units: &mut Vec<&'static str>) {
        for m in &self.vertical {
            names.push(format!("z_{}", m.name));
            names.push(format!("dz_{}", m.name));
            units.extend(["m", "m/s"]);
        }
    }

    /// Appends the wheelset's torsional states (`<mode>`, `d<mode>`) with
    /// their units.
    pub fn push_torsional_states(&self, names: &mut Vec<String>, units: &mut Vec<&'static str>) {
        for m in &self.torsional {
            names.push(m.name.clone());
            names.push(format!("d{}", m.name));
            units.extend(["rad", "rad/s"]);
        }
    }
}

/// The contact quantities at a point (MODEL.md sections 3 and 4).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ContactState {
    /// Compression delta \[m\].
    pub delta: f64,
    /// Normal force N with its slopes.
    pub normal: NormalForce,
    /// Dynamic creepage eps = -r dphi / v [-].
    pub eps: f64,
    /// Total creepage s = eps0 + eps [-].
    pub creepage: f64,
    /// Creep force T_c(s, N) with its slopes.
    pub creep: CreepForce,
    /// Dynamic longitudinal force T = -T_c + T_c0 \[N\].
    pub t_dyn: f64,
}

impl ContactState {
    /// The abrasion rate w = -T eps \[N\] (MODEL.md section 5).
    pub fn abrasion_rate(&self) -> f64 {
        -self.t_dyn * self.eps
    }

    /// The T-gamma wear number W = -T_c s [N = J/m].
    pub fn wear_number(&self) -> f64 {
        self.creep.force * self.creepage
    }
}

/// A plant's evaluation at a point that carries a [`ContactState`].
pub(crate) trait AtContact {
    /// The contact state at the point.
    fn contact_state(&self) -> &ContactState;
}

/// The contact's block of derived outputs, the same in both track kinds:
/// `N` \[N\], `delta` \[m\], `T_c` \[N\], `s` [-], `w` \[N\], `W` [J/m].
pub(crate) fn contact_outputs<P: AtContact>() -> [DerivedOutput<P>; 6] {
    [
        DerivedOutput::new("N", "N", |p: &P| p.contact_state().normal.force),
        DerivedOutput::new("delta", "m", |p: &P| p.contact_state().delta),
        DerivedOutput::new("T_c", "N", |p: &P| -p.contact_state().creep.force),
        DerivedOutput::new("s", "-", |p: &P| p.contact_state().creepage),
        DerivedOutput::new("w", "N", |p: &P| p.contact_state().abrasion_rate()),
        DerivedOutput::new("W", "J/m", |p: &P| p.contact_state().wear_number()),
    ]
}
