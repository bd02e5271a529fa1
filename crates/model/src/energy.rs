//! The energy balance of the plant: where the mechanical energy comes from
//! and where it goes (used to validate the equations of motion).

use railwear_ode::Branch;

use crate::plant::{Excitation, Plant};

/// The power terms at one point \[W\]. With the linear contact law and the
/// contact closed, `d E / dt = irregularity + stiffness_variation + creep -
/// dissipation` holds exactly, `E` being [`Plant::mechanical_energy`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PowerTerms {
    /// Work rate of the rail irregularity on the contact, `(N - P) dh/dt`.
    pub irregularity: f64,
    /// Work rate of the varying track stiffness, `1/2 dk_t/dt z_t^2 + dz_t (k_t z0 - P)`.
    pub stiffness_variation: f64,
    /// Power the contact's creep force puts into the torsional modes, `-r T dphi/dt`
    /// (`= v T eps = -v w`, minus the speed times the abrasion rate).
    pub creep: f64,
    /// Power dissipated by all dampers (modal, track, device, contact), >= 0.
    pub dissipation: f64,
}

impl PowerTerms {
    /// The net rate of change of mechanical energy these terms imply \[W\].
    #[must_use]
    pub fn net(&self) -> f64 {
        self.irregularity + self.stiffness_variation + self.creep - self.dissipation
    }
}

impl Plant {
    /// Mechanical energy relative to the static equilibrium \[J\]: kinetic and
    /// strain energy of every mode and of the track, and the contact's
    /// elastic energy.
    #[must_use]
    pub fn mechanical_energy(&self, t: f64, y: &[f64]) -> f64 {
        let p = self.point(t, y, Branch::Right, Excitation::Full);
        let l = self.layout();
        let mut e = 0.0;
        for (i, m) in self.vertical_modes().iter().enumerate() {
            e += 0.5 * m.mass * y[2 * i + 1] * y[2 * i + 1]
                + 0.5 * m.stiffness * y[2 * i] * y[2 * i];
        }
        let seg = &self.segments()[p.segment];
        e += 0.5 * seg.mass * p.dzt * p.dzt + 0.5 * p.kt * p.zt * p.zt;
        for (j, m) in self.torsional_modes().iter().enumerate() {
            let k = l.torsion + 2 * j;
            e += 0.5 * m.mass * y[k + 1] * y[k + 1] + 0.5 * m.stiffness * y[k] * y[k];
        }
        e + self.contact().elastic_energy(p.contact.delta)
    }

    /// The power terms at `(t, y)`.
    #[must_use]
    pub fn power_terms(&self, t: f64, y: &[f64]) -> PowerTerms {
        let p = self.point(t, y, Branch::Right, Excitation::Full);
        let l = self.layout();
        let seg = &self.segments()[p.segment];
        let mut dissipation = 0.0;
        for (i, m) in self.vertical_modes().iter().enumerate() {
            dissipation += m.damping * y[2 * i + 1] * y[2 * i + 1];
        }
        for (j, m) in self.torsional_modes().iter().enumerate() {
            let k = l.torsion + 2 * j;
            dissipation += m.damping * y[k + 1] * y[k + 1];
        }
        dissipation += seg.damping * p.dzt * p.dzt + p.f_act * p.dzt;
        if !p.contact.normal.lost {
            dissipation += self.contact().damping() * p.rate * p.rate;
        }
        let contact_force = p.contact.normal.force - self.load();
        let dkt_dt = self.speed() * seg.stiffness_slope(p.xi);
        PowerTerms {
            irregularity: contact_force * p.dh,
            stiffness_variation: 0.5 * dkt_dt * p.zt * p.zt
                + p.dzt * (p.kt * self.static_deflection() - self.load()),
            creep: -self.radius() * p.contact.t_dyn * p.dphi,
            dissipation,
        }
    }
}
