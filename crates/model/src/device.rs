//! The semi-active damping device in the track and its control laws
//! (paper section 4, eq. 12-13; MODEL.md section 6).

use serde::{Deserialize, Serialize};

use crate::error::{ModelError, finite, non_negative, positive};

/// How the device's current demand `i_des` is set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "kebab-case", deny_unknown_fields)]
#[non_exhaustive]
pub enum ControllerSpec {
    /// Acceleration feedback (paper eq. 13): `F_des = k_opt ddz_t`, mapped to
    /// a current by the clipped inverse of the device law.
    AccelerationFeedback {
        /// Gain k_opt [N/(m/s^2)] = \[kg\]; either sign.
        gain: f64,
    },
    /// Skyhook: `F_des = c dz_t` (the track's absolute velocity is the
    /// damper's relative velocity, the ground being fixed).
    Skyhook {
        /// Skyhook damping c [N s/m] (>= 0).
        damping: f64,
    },
    /// A constant current: passive-soft at 0, passive-hard at `i_max`.
    ConstantCurrent {
        /// Current \[A\] in [0, i_max].
        current: f64,
    },
    /// The demand is an input held by the caller between steps
    /// ([`Plant::set_current_demand`](crate::Plant::set_current_demand)):
    /// the plug for a user's own law in an outer control loop.
    External,
}

/// A semi-active damper between the track (sleeper) and the ground, in
/// parallel with `b_t`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct DeviceSpec {
    /// Minimum damping b_min [N s/m] (at zero current; default 1e4).
    pub damping_min: f64,
    /// Maximum damping b_max [N s/m] (at i_max; range 2e5-2e6).
    pub damping_max: f64,
    /// Maximum current i_max \[A\] (default 2).
    pub current_max: f64,
    /// Time constant tau of the current's first-order lag \[s\] (range 1e-3-20e-3).
    pub time_constant: f64,
    /// The control law.
    pub controller: ControllerSpec,
}

impl DeviceSpec {
    /// MODEL.md section 10's estimate of an MR sleeper damper (b_min = 1e4,
    /// b_max = 5e5 N s/m, i_max = 2 A, tau = 2 ms) with the given law.
    #[must_use]
    pub fn estimate(controller: ControllerSpec) -> Self {
        Self {
            damping_min: 1e4,
            damping_max: 5e5,
            current_max: 2.0,
            time_constant: 2e-3,
            controller,
        }
    }
}

/// The current demand and its slopes with respect to the track's
/// acceleration and velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CurrentDemand {
    /// i_des \[A\], in [0, i_max].
    pub current: f64,
    /// d i_des / d ddz_t [A s^2/m].
    pub d_acceleration: f64,
    /// d i_des / d dz_t [A s/m].
    pub d_velocity: f64,
}

/// What a control law sees at one instant: the measurements a sleeper
/// controller could have.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ControlInput {
    /// Time t \[s\].
    pub time: f64,
    /// Wheel position xi \[m\].
    pub position: f64,
    /// Track displacement z_t \[m\].
    pub track_displacement: f64,
    /// Track velocity dz_t (the damper's relative velocity) \[m/s\].
    pub track_velocity: f64,
    /// Track acceleration ddz_t \[m/s^2\] (from the current state: no algebraic loop).
    pub track_acceleration: f64,
    /// The device's current i_act \[A\].
    pub current: f64,
    /// The device that is being controlled.
    pub device: Device,
}

/// A control law for the semi-active device, evaluated inside the
/// right-hand side: the open interface through which a user's own law
/// plugs into the plant ([`Plant::set_control_law`](crate::Plant::set_control_law)).
/// The built-in laws of [`ControllerSpec`] implement it too.
///
/// The returned demand is clamped to `[0, i_max]` by the plant. Its slopes
/// feed the analytic Jacobian: a law that leaves them zero still runs
/// correctly with every integrator, but implicit methods then see an
/// approximate Jacobian and may take more Newton iterations.
pub trait ControlLaw: std::fmt::Debug + Send + Sync {
    /// The current demand i_des \[A\] and its slopes with respect to the
    /// track's acceleration and velocity.
    fn demand(&self, input: &ControlInput) -> CurrentDemand;
}

impl ControlLaw for ControllerSpec {
    fn demand(&self, input: &ControlInput) -> CurrentDemand {
        let mut device = input.device;
        device.controller = *self;
        device.demand(input.track_acceleration, input.track_velocity, 0.0)
    }
}

/// A validated device.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Device {
    /// b_min [N s/m].
    pub damping_min: f64,
    /// b_max [N s/m].
    pub damping_max: f64,
    /// i_max \[A\].
    pub current_max: f64,
    /// tau \[s\].
    pub time_constant: f64,
    /// The law.
    pub controller: ControllerSpec,
}

impl Device {
    /// Validates `spec`; `key` is its path (`track.segments[0].device`).
    ///
    /// # Errors
    /// [`ModelError`] naming the key: b_min > b_max, tau <= 0, i_max <= 0,
    /// a constant current outside [0, i_max], a negative skyhook damping.
    pub fn new(spec: &DeviceSpec, key: &str) -> Result<Self, ModelError> {
        let b_min = non_negative(format!("{key}.damping_min"), spec.damping_min)?;
        let b_max = positive(format!("{key}.damping_max"), spec.damping_max)?;
        if b_min >= b_max {
            return Err(ModelError::OutOfRange {
                key: format!("{key}.damping_min"),
                value: b_min,
                valid: "a damping below damping_max",
            });
        }
        let i_max = positive(format!("{key}.current_max"), spec.current_max)?;
        let tau = positive(format!("{key}.time_constant"), spec.time_constant)?;
        match spec.controller {
            ControllerSpec::AccelerationFeedback { gain } => {
                finite(format!("{key}.controller.gain"), gain)?;
            }
            ControllerSpec::Skyhook { damping } => {
                non_negative(format!("{key}.controller.damping"), damping)?;
            }
            ControllerSpec::ConstantCurrent { current } => {
                if !(0.0..=i_max).contains(&current) {
                    return Err(ModelError::OutOfRange {
                        key: format!("{key}.controller.current"),
                        value: current,
                        valid: "a current in [0, current_max]",
                    });
                }
            }
            ControllerSpec::External => {}
        }
        Ok(Self {
            damping_min: b_min,
            damping_max: b_max,
            current_max: i_max,
            time_constant: tau,
            controller: spec.controller,
        })
    }

    /// The device's damping coefficient at current `i` (clamped to
    /// [0, i_max]) [N s/m] and its slope d b / d i [N s/(m A)] (zero where clamped).
    #[must_use]
    #[inline]
    pub fn damping(&self, i: f64) -> (f64, f64) {
        let slope = (self.damping_max - self.damping_min) / self.current_max;
        if i <= 0.0 {
            (self.damping_min, 0.0)
        } else if i >= self.current_max {
            (self.damping_max, 0.0)
        } else {
            (self.damping_min + slope * i, slope)
        }
    }

    /// The clipped mapping of a desired force `f_des` \[N\] to a current at
    /// track velocity `dz` [m/s] (MODEL.md section 6): where the device can
    /// give the force (`f_des dz > 0`), the current whose damping is
    /// `f_des / dz`, clamped to [0, i_max]; otherwise 0. Returns the current
    /// and its slopes with respect to `f_des` and `dz`. A user's
    /// [`ControlLaw`] that asks for a force calls this to get a current.
    #[must_use]
    #[inline]
    pub fn current_for_force(&self, f_des: f64, dz: f64) -> (f64, f64, f64) {
        if f_des * dz <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        let span = self.damping_max - self.damping_min;
        let g = (f_des / dz - self.damping_min) / span;
        if g <= 0.0 {
            (0.0, 0.0, 0.0)
        } else if g >= 1.0 {
            (self.current_max, 0.0, 0.0)
        } else {
            let k = self.current_max / span;
            (self.current_max * g, k / dz, -k * f_des / (dz * dz))
        }
    }

    /// The current demand of the built-in law at track acceleration `a`
    /// [m/s^2] and velocity `dz` [m/s]; `external` is the caller's held
    /// demand for [`ControllerSpec::External`] (clamped to [0, i_max]).
    #[must_use]
    #[inline]
    pub fn demand(&self, a: f64, dz: f64, external: f64) -> CurrentDemand {
        match self.controller {
            ControllerSpec::AccelerationFeedback { gain } => {
                let (current, d_force, d_velocity) = self.current_for_force(gain * a, dz);
                CurrentDemand {
                    current,
                    d_acceleration: d_force * gain,
                    d_velocity,
                }
            }
            ControllerSpec::Skyhook { damping } => {
                // F_des / dz = c: the demand does not depend on dz (except
                // that nothing is asked at rest), so its slopes are zero.
                let (current, _, _) = self.current_for_force(damping * dz, dz);
                CurrentDemand {
                    current,
                    ..CurrentDemand::default()
                }
            }
            ControllerSpec::ConstantCurrent { current } => CurrentDemand {
                current,
                ..CurrentDemand::default()
            },
            ControllerSpec::External => CurrentDemand {
                current: external.clamp(0.0, self.current_max),
                ..CurrentDemand::default()
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn device(controller: ControllerSpec) -> Device {
        Device::new(&DeviceSpec::estimate(controller), "d").unwrap()
    }

    /// The device can only dissipate: F dz = b(i) dz^2 >= 0 for any current
    /// and velocity, because b(i) >= b_min >= 0 (paper eq. 12).
    #[test]
    fn device_only_dissipates() {
        let d = device(ControllerSpec::External);
        for &i in &[-1.0, 0.0, 0.7, 2.0, 5.0] {
            for &dz in &[-0.3, -1e-6, 0.0, 2e-3, 0.4] {
                let (b, _) = d.damping(i);
                assert!(b * dz * dz >= 0.0);
                assert!((d.damping_min..=d.damping_max).contains(&b));
            }
        }
    }

    /// Acceleration feedback asks for the current whose damping gives the
    /// desired force, and nothing where the force cannot be given.
    #[test]
    fn acceleration_feedback_mapping() {
        let d = device(ControllerSpec::AccelerationFeedback { gain: -100.0 });
        // F_des = -100 * (-20) = 2000 N at dz = 0.01 m/s: b = 2e5 N s/m.
        let dem = d.demand(-20.0, 0.01, 0.0);
        let expected = 2.0 * (2e5 - 1e4) / (5e5 - 1e4);
        assert!((dem.current - expected).abs() < 1e-12);
        // Opposite sign: the damper cannot push, so no current.
        assert_eq!(d.demand(20.0, 0.01, 0.0).current, 0.0);
        // Saturated.
        assert_eq!(d.demand(-1e4, 0.01, 0.0).current, 2.0);
    }

    /// The demand's slopes against central differences (1e-6 relative).
    #[test]
    fn demand_slopes_match_differences() {
        for law in [
            ControllerSpec::AccelerationFeedback { gain: -100.0 },
            ControllerSpec::Skyhook { damping: 2e5 },
        ] {
            let d = device(law);
            let (a, dz) = (-20.0, 0.01);
            let dem = d.demand(a, dz, 0.0);
            let h = 1e-7;
            let da =
                (d.demand(a + h, dz, 0.0).current - d.demand(a - h, dz, 0.0).current) / (2.0 * h);
            let hv = 1e-9;
            let dv = (d.demand(a, dz + hv, 0.0).current - d.demand(a, dz - hv, 0.0).current)
                / (2.0 * hv);
            // Scale of the slopes: i_max / (b_max - b_min) times the larger of
            // gain/dz and F/dz^2; the central differences are accurate to
            // ~1e-8 of it.
            let scale = 2.0 / 4.9e5 * (100.0 / dz + 2000.0 / (dz * dz));
            assert!(
                (da - dem.d_acceleration).abs() <= 1e-6 * scale,
                "{law:?} {da}"
            );
            assert!((dv - dem.d_velocity).abs() <= 1e-6 * scale, "{law:?} {dv}");
        }
    }

    #[test]
    fn bad_device_parameters_are_named() {
        let mut s = DeviceSpec::estimate(ControllerSpec::External);
        s.damping_min = 1e6;
        assert!(
            Device::new(&s, "dev")
                .unwrap_err()
                .to_string()
                .contains("dev.damping_min")
        );
        let mut s = DeviceSpec::estimate(ControllerSpec::External);
        s.time_constant = 0.0;
        assert!(
            Device::new(&s, "dev")
                .unwrap_err()
                .to_string()
                .contains("dev.time_constant")
        );
        let mut s = DeviceSpec::estimate(ControllerSpec::External);
        s.current_max = -1.0;
        assert!(
            Device::new(&s, "dev")
                .unwrap_err()
                .to_string()
                .contains("dev.current_max")
        );
    }
}
