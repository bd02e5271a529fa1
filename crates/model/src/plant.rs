//! The assembled wheelset/track plant: a state-space system with named
//! states, inputs and outputs, its right-hand side and analytic Jacobian.

use railwear_ode::{Branch, OdeSystem, RhsError};

use crate::contact::Contact;
use crate::creep::CreepLaw;
use crate::device::{ControlInput, ControlLaw, CurrentDemand};
use crate::error::ModelError;
use crate::irregularity::Irregularity;
use crate::outputs::{DerivedOutput, NamedSignals, SignalNames, flag};
use crate::rolling::{AtContact, ContactState, RollingWheelset, contact_outputs};
use crate::spec::ModelSpec;
use crate::track::{Segment, validate_track};
use crate::wheelset::Mode;

/// Where each state lives in the state vector.
///
/// Order: for each vertical mode its displacement and velocity, then the
/// track's displacement and velocity, then for each torsional mode its angle
/// and rate, then the device current if any segment has a device. With one
/// vertical and one torsional mode this is the paper's Table 1:
/// `z_w, dz_w, z_t, dz_t, phi, dphi`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StateLayout {
    /// Number of vertical modes.
    pub vertical: usize,
    /// Number of torsional modes.
    pub torsional: usize,
    /// Index of the track displacement z_t.
    pub track: usize,
    /// Index of the first torsional angle.
    pub torsion: usize,
    /// Index of the device current i_act, if the plant has a device.
    pub current: Option<usize>,
    /// Dimension n.
    pub dim: usize,
}

/// How much of the excitation a [`Point`] evaluation sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Excitation {
    /// None: a smooth rail on the segment's mean stiffness (linearisation).
    Off,
    /// The irregularity and stiffness variation at `t`, frozen (dh/dt = 0):
    /// the static problem of the starting equilibrium.
    Frozen,
    /// Everything: the dynamic problem.
    Full,
}

/// Every intermediate quantity at one point `(t, y)`: the single place the
/// physics is written, shared by the right-hand side, the Jacobian, the
/// outputs and the energy balance.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Point {
    pub segment: usize,
    pub xi: f64,
    pub h: f64,
    pub dh: f64,
    pub dk: f64,
    pub kt: f64,
    pub zw: f64,
    pub zt: f64,
    pub dzt: f64,
    pub dphi: f64,
    /// Compression rate \[m/s\].
    pub rate: f64,
    /// Compression, normal and creep forces, creepages.
    pub contact: ContactState,
    /// Device damping b(i) and its slope; zero off device segments.
    pub device_damping: f64,
    pub device_slope: f64,
    pub f_act: f64,
    pub current: f64,
    pub track_acc: f64,
    pub demand: CurrentDemand,
    pub relax_time: f64,
}

/// The wheelset/track plant of MODEL.md, generalised (section 7).
///
/// Build it from a [`ModelSpec`]; it implements [`OdeSystem`] with an
/// analytic Jacobian and a left branch at segment boundaries, and exposes
/// named states, inputs and outputs for embedding in a control loop.
///
/// # Outputs
/// Through [`NamedSignals`]: the states, then `T` and `eps` (the paper's
/// eight outputs), then `xi` \[m\], `h` \[m\], `dh` [m/s], `dk_t` [N/m],
/// `k_t` [N/m], `N` \[N\], `delta` \[m\], `T_c` \[N\], `s` [-], `w` \[N\]
/// (abrasion rate `-T eps`), `W` \[N\] (T-gamma wear number `-T_c s`,
/// J/m), `F_act` \[N\], `i_act` \[A\] (when not a state), `i_des` \[A\],
/// `ddz_t` [m/s^2], `z_wheel` \[m\], `contact_loss` (1 when N = 0),
/// `segment` (index). The states' units are `m`, `m/s`, `rad`, `rad/s`,
/// `A`.
#[derive(Debug, Clone)]
pub struct Plant {
    spec: ModelSpec,
    wheelset: RollingWheelset,
    z0: f64,
    segments: Vec<Segment>,
    boundary_times: Vec<f64>,
    layout: StateLayout,
    signals: SignalNames,
    /// The derived outputs this plant writes after its states, chosen once
    /// from the table (no name comparison per sample).
    derived: Vec<DerivedOutput<Point>>,
    input_names: Vec<String>,
    current_demand: f64,
    relax_time: f64,
    control_law: Option<std::sync::Arc<dyn ControlLaw>>,
}

/// The outputs after the states, in order (MODEL.md section 8): name,
/// unit and value at a point, the contact's block (`N` to `W`) shared with
/// the flexible track. `i_act` is left out when the plant has a device (its
/// current is then a state of that name).
fn derived_outputs(has_device: bool) -> Vec<DerivedOutput<Point>> {
    let head = [
        DerivedOutput::new("T", "N", |p: &Point| p.contact.t_dyn),
        DerivedOutput::new("eps", "-", |p| p.contact.eps),
        DerivedOutput::new("xi", "m", |p| p.xi),
        DerivedOutput::new("h", "m", |p| p.h),
        DerivedOutput::new("dh", "m/s", |p| p.dh),
        DerivedOutput::new("dk_t", "N/m", |p| p.dk),
        DerivedOutput::new("k_t", "N/m", |p| p.kt),
    ];
    let tail = [
        DerivedOutput::new("F_act", "N", |p: &Point| p.f_act),
        DerivedOutput::new("i_act", "A", |p| p.current),
        DerivedOutput::new("i_des", "A", |p| p.demand.current),
        DerivedOutput::new("ddz_t", "m/s^2", |p| p.track_acc),
        DerivedOutput::new("z_wheel", "m", |p| p.zw),
        DerivedOutput::new("contact_loss", "-", |p| flag(p.contact.normal.lost)),
        DerivedOutput::new("segment", "-", |p| p.segment as f64),
    ];
    head.into_iter()
        .chain(contact_outputs())
        .chain(tail)
        .filter(|o| !(has_device && o.name == "i_act"))
        .collect()
}

impl AtContact for Point {
    fn contact_state(&self) -> &ContactState {
        &self.contact
    }
}

impl Plant {
    /// Validates `spec` and assembles the plant.
    ///
    /// # Errors
    /// [`ModelError`] naming the first offending parameter.
    pub fn new(spec: &ModelSpec) -> Result<Self, ModelError> {
        let wheelset = RollingWheelset::new(spec)?;
        let segments = validate_track(&spec.track, wheelset.speed)?;
        let load = wheelset.load;

        let nv = wheelset.vertical.len();
        let nt = wheelset.torsional.len();
        let has_device = segments.iter().any(|s| s.device.is_some());
        let track = 2 * nv;
        let torsion = track + 2;
        let current = has_device.then_some(torsion + 2 * nt);
        let dim = torsion + 2 * nt + usize::from(has_device);
        let layout = StateLayout {
            vertical: nv,
            torsional: nt,
            track,
            torsion,
            current,
            dim,
        };
        let mut state_names = Vec::with_capacity(dim);
        let mut units = Vec::with_capacity(dim);
        wheelset.push_vertical_states(&mut state_names, &mut units);
        state_names.extend(["z_t".to_string(), "dz_t".to_string()]);
        units.extend(["m", "m/s"]);
        wheelset.push_torsional_states(&mut state_names, &mut units);
        if has_device {
            state_names.push("i_act".into());
            units.push("A");
        }
        let derived = derived_outputs(has_device);
        let signals = SignalNames::new(state_names, units, &derived)?;
        let mut input_names = vec!["h".to_string(), "dh".to_string(), "dk_t".to_string()];
        let external = segments.iter().any(|s| {
            s.device
                .is_some_and(|d| matches!(d.controller, crate::ControllerSpec::External))
        });
        if external {
            input_names.push("i_des".into());
        }
        let relax_time = segments
            .iter()
            .find_map(|s| s.device.map(|d| d.time_constant))
            .unwrap_or(1.0);
        let boundary_times = segments.iter().skip(1).map(|s| s.t_start).collect();
        Self {
            spec: spec.clone(),
            wheelset,
            z0: load / segments[0].stiffness,
            segments,
            boundary_times,
            layout,
            signals,
            derived,
            input_names,
            current_demand: 0.0,
            relax_time,
            control_law: None,
        }
        .checked()
    }

    /// The derived quantities of an assembled plant checked as a whole:
    /// the static equilibrium converges and the Jacobian there is finite
    /// (each parameter may be in range while a combination overflows).
    fn checked(self) -> Result<Self, ModelError> {
        let n = self.layout.dim;
        let y = self.unexcited_equilibrium(0.0)?;
        let p = self.point(0.0, &y, Branch::Right, Excitation::Off);
        let mut jac = vec![0.0; n * n];
        self.jacobian_at(&p, &mut jac);
        if let Some(i) = jac.iter().position(|v| !v.is_finite()) {
            return Err(ModelError::OutOfRange {
                key: format!("the equation of `{}`", self.state_names()[i % n]),
                value: jac[i],
                valid: "finite coefficients: a stiffness, damping or mass that overflows together with the others",
            });
        }
        Ok(self)
    }

    /// The spec the plant was built from.
    #[must_use]
    pub fn spec(&self) -> &ModelSpec {
        &self.spec
    }

    /// Where each state lives.
    #[must_use]
    pub fn layout(&self) -> &StateLayout {
        &self.layout
    }

    /// Input names: `h` \[m\], `dh` [m/s], `dk_t` [N/m] (paper Table 2), and
    /// `i_des` \[A\] when a device takes an external demand.
    #[must_use]
    pub fn input_names(&self) -> &[String] {
        &self.input_names
    }

    /// Vehicle speed v [m/s].
    #[must_use]
    pub fn speed(&self) -> f64 {
        self.wheelset.speed
    }

    /// Wheel radius r \[m\].
    #[must_use]
    pub fn radius(&self) -> f64 {
        self.wheelset.radius
    }

    /// Static wheel load P \[N\].
    #[must_use]
    pub fn load(&self) -> f64 {
        self.wheelset.load
    }

    /// Average static track deflection z0 = P / k_ref \[m\].
    #[must_use]
    pub fn static_deflection(&self) -> f64 {
        self.z0
    }

    /// Steady creepage eps0 of the pre-load [-].
    #[must_use]
    pub fn steady_creepage(&self) -> f64 {
        self.wheelset.eps0
    }

    /// Pre-load creep force `F(eps0, P) = -T_c0` \[N\].
    #[must_use]
    pub fn preload_force(&self) -> f64 {
        self.wheelset.preload_force
    }

    /// The vertical modes.
    #[must_use]
    pub fn vertical_modes(&self) -> &[Mode] {
        &self.wheelset.vertical
    }

    /// The torsional modes.
    #[must_use]
    pub fn torsional_modes(&self) -> &[Mode] {
        &self.wheelset.torsional
    }

    /// The validated track segments.
    #[must_use]
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The contact.
    #[must_use]
    pub fn contact(&self) -> &Contact {
        &self.wheelset.contact
    }

    /// The creep law.
    #[must_use]
    pub fn creep(&self) -> &CreepLaw {
        &self.wheelset.creep
    }

    /// The realised irregularity.
    #[must_use]
    pub fn irregularity(&self) -> &Irregularity {
        &self.wheelset.irregularity
    }

    /// Sets the held current demand i_des \[A\] of devices with an external
    /// controller (clamped to [0, i_max] when used). It is an input: call
    /// the integrator's `restart` after changing it.
    pub fn set_current_demand(&mut self, current: f64) {
        self.current_demand = if current.is_finite() { current } else { 0.0 };
    }

    /// Replaces the law of every device by `law`, evaluated inside the
    /// right-hand side (a user's own controller; see [`ControlLaw`]).
    /// `None` goes back to the laws of the spec.
    pub fn set_control_law(&mut self, law: Option<std::sync::Arc<dyn ControlLaw>>) {
        self.control_law = law;
    }

    /// The held external current demand \[A\].
    #[must_use]
    pub fn current_demand(&self) -> f64 {
        self.current_demand
    }

    /// Typical magnitude of each state, to scale absolute tolerances with:
    /// displacements the static contact compression `P / k_c` \[m\],
    /// velocities that times `2 pi 500 Hz` [m/s], torsional rates the rate
    /// whose creepage equals the pre-load's, `eps0 v / r` [rad/s] (the
    /// static load's `P / f11 v / r` with a linear law), angles that rate over
    /// `2 pi f` of the mode \[rad\], the device current `i_max` \[A\].
    #[must_use]
    pub fn state_scales(&self) -> Vec<f64> {
        let l = &self.layout;
        let mut scales = vec![0.0; l.dim];
        let z = self.wheelset.load / self.wheelset.contact.stiffness();
        let v = z * 2.0 * std::f64::consts::PI * 500.0;
        for i in 0..l.vertical {
            scales[2 * i] = z;
            scales[2 * i + 1] = v;
        }
        scales[l.track] = z;
        scales[l.track + 1] = v;
        for (j, (angle, rate)) in self.wheelset.torsional_scales().enumerate() {
            scales[l.torsion + 2 * j] = angle;
            scales[l.torsion + 2 * j + 1] = rate;
        }
        if let Some(c) = l.current {
            scales[c] = self
                .segments
                .iter()
                .find_map(|s| s.device.map(|d| d.current_max))
                .unwrap_or(1.0);
        }
        scales
    }

    /// The times \[s\] in `(t0, t_end]` where the wheel crosses a segment
    /// boundary: the stop times to give the integrator.
    #[must_use]
    pub fn stop_times(&self, t0: f64, t_end: f64) -> Vec<f64> {
        self.boundary_times
            .iter()
            .copied()
            .filter(|&t| t > t0 && t <= t_end)
            .collect()
    }

    /// Index of the segment under the wheel at time `t` \[s\] on `branch`.
    #[must_use]
    pub fn segment_at(&self, t: f64, branch: Branch) -> usize {
        match branch {
            Branch::Right => self.boundary_times.partition_point(|&b| b <= t),
            Branch::Left => self.boundary_times.partition_point(|&b| b < t),
        }
    }

    /// Evaluates every intermediate quantity at `(t, y)` with the given
    /// share of the excitation.
    #[inline]
    pub(crate) fn point(&self, t: f64, y: &[f64], branch: Branch, excitation: Excitation) -> Point {
        let l = &self.layout;
        let segment = self.segment_at(t, branch);
        let seg = &self.segments[segment];
        let xi = self.wheelset.speed * t;
        let (h, dh, dk, kt) = match excitation {
            Excitation::Full => {
                let (h, dh_dxi) = self.wheelset.irregularity.eval(xi);
                let (dk, kt) = seg.stiffness_at(xi);
                (h, self.wheelset.speed * dh_dxi, dk, kt)
            }
            Excitation::Frozen => {
                // The direct sum: the equilibrium does not depend on a table.
                let (h, _) = self.wheelset.irregularity.eval_reference(xi);
                let (dk, kt) = seg.stiffness_at(xi);
                (h, 0.0, dk, kt)
            }
            Excitation::Off => (0.0, 0.0, 0.0, seg.stiffness),
        };
        let mut zw = 0.0;
        let mut dzw = 0.0;
        for (i, m) in self.wheelset.vertical.iter().enumerate() {
            zw += m.participation * y[2 * i];
            dzw += m.participation * y[2 * i + 1];
        }
        let mut dphi = 0.0;
        for (j, m) in self.wheelset.torsional.iter().enumerate() {
            dphi += m.participation * y[l.torsion + 2 * j + 1];
        }
        let zt = y[l.track];
        let dzt = y[l.track + 1];
        let delta = zt + h - zw;
        let rate = dzt + dh - dzw;
        let normal = self.wheelset.contact.normal_force(delta, rate);
        let contact = self.wheelset.contact_state(delta, normal, dphi);
        let current = l.current.map_or(0.0, |c| y[c]);
        let (device_damping, device_slope) = match &seg.device {
            Some(d) => d.damping(current),
            None => (0.0, 0.0),
        };
        let f_act = device_damping * dzt;
        let track_acc =
            (kt * self.z0 - contact.normal.force - f_act - seg.damping * dzt - kt * zt) / seg.mass;
        let (demand, relax_time) = match (&seg.device, &self.control_law) {
            (Some(d), Some(law)) => {
                let mut demand = law.demand(&ControlInput {
                    time: t,
                    position: xi,
                    track_displacement: zt,
                    track_velocity: dzt,
                    track_acceleration: track_acc,
                    current,
                    device: *d,
                });
                let clamped = demand.current.clamp(0.0, d.current_max);
                if clamped != demand.current || !clamped.is_finite() {
                    demand = CurrentDemand {
                        current: if clamped.is_finite() { clamped } else { 0.0 },
                        ..CurrentDemand::default()
                    };
                }
                (demand, d.time_constant)
            }
            (Some(d), None) => (
                d.demand(track_acc, dzt, self.current_demand),
                d.time_constant,
            ),
            (None, _) => (CurrentDemand::default(), self.relax_time),
        };
        Point {
            segment,
            xi,
            h,
            dh,
            dk,
            kt,
            zw,
            zt,
            dzt,
            dphi,
            rate,
            contact,
            device_damping,
            device_slope,
            f_act,
            current,
            track_acc,
            demand,
            relax_time,
        }
    }

    /// The right-hand side from a precomputed point.
    #[inline]
    pub(crate) fn derivatives(&self, p: &Point, y: &[f64], dydt: &mut [f64]) {
        let l = &self.layout;
        let contact_force = p.contact.normal.force - self.wheelset.load;
        for (i, m) in self.wheelset.vertical.iter().enumerate() {
            let (q, v) = (y[2 * i], y[2 * i + 1]);
            dydt[2 * i] = v;
            dydt[2 * i + 1] =
                (m.participation * contact_force - m.damping * v - m.stiffness * q) / m.mass;
        }
        dydt[l.track] = y[l.track + 1];
        dydt[l.track + 1] = p.track_acc;
        let torque = -self.wheelset.radius * p.contact.t_dyn;
        for (j, m) in self.wheelset.torsional.iter().enumerate() {
            let k = l.torsion + 2 * j;
            let (theta, omega) = (y[k], y[k + 1]);
            dydt[k] = omega;
            dydt[k + 1] =
                (m.participation * torque - m.damping * omega - m.stiffness * theta) / m.mass;
        }
        if let Some(c) = l.current {
            dydt[c] = (p.demand.current - p.current) / p.relax_time;
        }
    }

    fn eval(&self, t: f64, y: &[f64], dydt: &mut [f64], branch: Branch) -> Result<(), RhsError> {
        debug_assert!(
            y.len() == self.layout.dim && dydt.len() == self.layout.dim,
            "Plant::rhs: the state and its derivative need {} entries (the plant's dim), got {} and {}",
            self.layout.dim,
            y.len(),
            dydt.len()
        );
        let p = self.point(t, y, branch, Excitation::Full);
        self.derivatives(&p, y, dydt);
        Ok(())
    }

    /// The analytic Jacobian at a point (column-major, `n * n`).
    pub(crate) fn jacobian_at(&self, p: &Point, jac: &mut [f64]) {
        let l = &self.layout;
        let n = l.dim;
        jac.fill(0.0);
        let mut set = |row: usize, col: usize, v: f64| jac[row + col * n] += v;
        let seg = &self.segments[p.segment];
        // dN/dx for the states N depends on, as (state, slope) pairs are
        // written out directly below: z_t, dz_t, and each q_i, dq_i.
        let nd = p.contact.normal.d_compression;
        let nr = p.contact.normal.d_rate;
        // Vertical modes.
        for (i, m) in self.wheelset.vertical.iter().enumerate() {
            let row = 2 * i + 1;
            set(2 * i, 2 * i + 1, 1.0);
            set(row, 2 * i, -m.stiffness / m.mass);
            set(row, 2 * i + 1, -m.damping / m.mass);
            let c = m.participation / m.mass;
            set(row, l.track, c * nd);
            set(row, l.track + 1, c * nr);
            for (k, mk) in self.wheelset.vertical.iter().enumerate() {
                set(row, 2 * k, -c * mk.participation * nd);
                set(row, 2 * k + 1, -c * mk.participation * nr);
            }
        }
        // Track: row of ddz_t, kept for the controller's row below.
        let tr = l.track + 1;
        set(l.track, tr, 1.0);
        set(tr, l.track, (-nd - p.kt) / seg.mass);
        set(tr, tr, (-nr - p.device_damping - seg.damping) / seg.mass);
        for (k, mk) in self.wheelset.vertical.iter().enumerate() {
            set(tr, 2 * k, mk.participation * nd / seg.mass);
            set(tr, 2 * k + 1, mk.participation * nr / seg.mass);
        }
        if let Some(c) = l.current {
            set(tr, c, -p.device_slope * p.dzt / seg.mass);
        }
        // Torsional modes: T = -F(s, N) + F0, s = eps0 - r phi'/v.
        let fs = p.contact.creep.d_creepage;
        let fn_ = p.contact.creep.d_normal;
        for (j, m) in self.wheelset.torsional.iter().enumerate() {
            let k = l.torsion + 2 * j;
            set(k, k + 1, 1.0);
            set(k + 1, k, -m.stiffness / m.mass);
            set(k + 1, k + 1, -m.damping / m.mass);
            // d(-p_j r T / J)/d omega_l = -(p_j r / J) F_s r p_l / v.
            let c = m.participation * self.wheelset.radius / m.mass;
            for (jl, ml) in self.wheelset.torsional.iter().enumerate() {
                set(
                    k + 1,
                    l.torsion + 2 * jl + 1,
                    -c * fs * self.wheelset.radius * ml.participation / self.wheelset.speed,
                );
            }
            // d(-p_j r T / J)/dx = (p_j r / J) F_N dN/dx.
            set(k + 1, l.track, c * fn_ * nd);
            set(k + 1, l.track + 1, c * fn_ * nr);
            for (kv, mv) in self.wheelset.vertical.iter().enumerate() {
                set(k + 1, 2 * kv, -c * fn_ * mv.participation * nd);
                set(k + 1, 2 * kv + 1, -c * fn_ * mv.participation * nr);
            }
        }
        // Device current: (i_des(ddz_t, dz_t) - i) / tau.
        if let Some(c) = l.current {
            let tau = p.relax_time;
            for col in 0..n {
                let track_row = jac[tr + col * n];
                jac[c + col * n] += p.demand.d_acceleration * track_row / tau;
            }
            jac[c + tr * n] += p.demand.d_velocity / tau;
            jac[c + c * n] -= 1.0 / tau;
        }
    }

    /// All outputs at `(t, y)` into `out` (length [`output_names`](Self::output_names)).
    ///
    /// # Errors
    /// [`ModelError::Length`] for slices of the wrong length.
    pub fn outputs(&self, t: f64, y: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        self.check_state(y)?;
        self.signals.check_output_buffer(out)?;
        let p = self.point(t, y, Branch::Right, Excitation::Full);
        let n = self.layout.dim;
        out[..n].copy_from_slice(y);
        for (o, derived) in out[n..].iter_mut().zip(&self.derived) {
            *o = (derived.value)(&p);
        }
        Ok(())
    }

    /// A cheaper output: the abrasion rate `w = -T eps` \[N\], the wear
    /// number `W = -T_c s` [N = J/m], the creepage `eps` and whether the
    /// contact is lost, at `(t, y)`.
    #[must_use]
    pub fn wear(&self, t: f64, y: &[f64]) -> WearPoint {
        let p = self.point(t, y, Branch::Right, Excitation::Full);
        WearPoint {
            abrasion: p.contact.abrasion_rate(),
            wear_number: p.contact.wear_number(),
            creepage: p.contact.eps,
            normal_force: p.contact.normal.force,
            contact_lost: p.contact.normal.lost,
        }
    }

    fn check_state(&self, y: &[f64]) -> Result<(), ModelError> {
        if y.len() == self.layout.dim {
            Ok(())
        } else {
            Err(ModelError::Length {
                what: "state",
                expected: self.layout.dim,
                got: y.len(),
            })
        }
    }

    /// The static equilibrium at time `t` \[s\]: all velocities zero, the
    /// displacements balancing the static load under the irregularity and
    /// the track stiffness at `xi = v t` (frozen there), found by Newton's
    /// method on the analytic Jacobian. A run starts from it "at rest at
    /// the static equilibrium" without an initial jolt. With a smooth rail
    /// on the reference segment it is the zero state; with a device the
    /// current sits at its demand at rest. The irregularity is summed
    /// directly even when it is tabulated, so that the equilibrium, and a
    /// run that starts from it, does not depend on the table.
    ///
    /// # Errors
    /// [`ModelError::NoEquilibrium`] with the residual when it is not
    /// finite or not small after [`MAX_NEWTON_ITERATIONS`] iterations (or
    /// the Jacobian is singular).
    pub fn equilibrium(&self, t: f64) -> Result<Vec<f64>, ModelError> {
        self.static_state(t, Excitation::Frozen)
    }

    /// The static equilibrium with the excitation switched off (the point
    /// the plant is linearised about).
    ///
    /// # Errors
    /// As [`equilibrium`](Self::equilibrium).
    pub fn unexcited_equilibrium(&self, t: f64) -> Result<Vec<f64>, ModelError> {
        self.static_state(t, Excitation::Off)
    }

    fn static_state(&self, t: f64, excitation: Excitation) -> Result<Vec<f64>, ModelError> {
        let (y, residual, iterations) = self.newton(t, excitation);
        // The residual holds velocities and accelerations; the static load
        // on the lightest mass is the acceleration scale it is judged by.
        let lightest = self
            .wheelset
            .vertical
            .iter()
            .map(|m| m.mass)
            .chain(self.segments.iter().map(|s| s.mass))
            .fold(f64::INFINITY, f64::min);
        let tolerance = EQUILIBRIUM_TOLERANCE * (1.0 + self.wheelset.load / lightest);
        if y.iter().all(|v| v.is_finite()) && residual <= tolerance {
            Ok(y)
        } else {
            Err(ModelError::NoEquilibrium {
                iterations,
                residual,
                tolerance,
            })
        }
    }

    /// Sets every velocity of `y` (the vertical modes', the track's, the
    /// torsional rates) to exactly zero: the static state's velocity rows
    /// read `dx/dt = v = 0`, so this is their exact solution, and it keeps
    /// the device's law at its rest state. Without it Newton's updates
    /// leave velocities of round-off size (~1e-20 m/s) whose ratio to the
    /// not yet balanced track acceleration is arbitrary: the acceleration
    /// feedback's demand `k a / dz` then lands inside `(0, i_max)` with
    /// slopes ~1/dz, and the Jacobian is singular to working precision
    /// (on seeds 1, 11 and 12 of the paper family 1780 of 12 003 gains in
    /// `[-3448, 3448]` kg failed, 15 %).
    fn hold_at_rest(&self, y: &mut [f64]) {
        let l = &self.layout;
        for i in 0..l.vertical {
            y[2 * i + 1] = 0.0;
        }
        y[l.track + 1] = 0.0;
        for j in 0..l.torsional {
            y[l.torsion + 2 * j + 1] = 0.0;
        }
    }

    /// Newton's method for the static state: the state and the norm of its
    /// residual after at most [`MAX_NEWTON_ITERATIONS`] iterations, the
    /// velocities held at zero ([`hold_at_rest`](Self::hold_at_rest)).
    fn newton(&self, t: f64, excitation: Excitation) -> (Vec<f64>, f64, usize) {
        let n = self.layout.dim;
        let mut y = vec![0.0; n];
        let mut f = vec![0.0; n];
        let mut jac = vec![0.0; n * n];
        for iteration in 0..=MAX_NEWTON_ITERATIONS {
            let p = self.point(t, &y, Branch::Right, excitation);
            self.derivatives(&p, &y, &mut f);
            let norm = f.iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm < 1e-13 || !norm.is_finite() || iteration == MAX_NEWTON_ITERATIONS {
                return (y, norm, iteration);
            }
            self.jacobian_at(&p, &mut jac);
            let a = nalgebra::DMatrix::from_column_slice(n, n, &jac);
            let b = nalgebra::DVector::from_column_slice(&f);
            let Some(dy) = a.lu().solve(&b) else {
                return (y, norm, iteration);
            };
            for (yi, d) in y.iter_mut().zip(dy.iter()) {
                *yi -= d;
            }
            self.hold_at_rest(&mut y);
        }
        (y, f64::INFINITY, MAX_NEWTON_ITERATIONS)
    }
}

/// Cap on the Newton iterations of the static equilibrium (it converges
/// in a handful from the zero state).
pub const MAX_NEWTON_ITERATIONS: usize = 50;

/// The static equilibrium's residual tolerance, relative to the
/// acceleration scale `1 + P / m_lightest` \[1/s\] (velocities are held at
/// zero, so the residual is the accelerations' and the current's rate).
pub const EQUILIBRIUM_TOLERANCE: f64 = 1e-6;

// The tabulated irregularity. Kept in its own block so that it
// stays clear of the physics above.
impl Plant {
    /// The plant with its irregularity tabulated over `[xi_lo, xi_hi]` \[m\]
    /// (see [`Irregularity::with_table`]): the right-hand side then costs
    /// O(1) for the profile instead of one `sin_cos` per harmonic, and
    /// agrees with the direct sum to about 1e-13 of the profile's amplitude.
    /// Outside the range the direct sum is used. Call it once per run with
    /// the distance the run covers (`xi = v t`); clones share the table.
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] for a range that is not finite and
    /// increasing, or too long to tabulate.
    pub fn with_excitation_range(mut self, xi_lo: f64, xi_hi: f64) -> Result<Self, ModelError> {
        let irregularity = std::mem::replace(&mut self.wheelset.irregularity, Irregularity::Smooth);
        self.wheelset.irregularity = irregularity.with_table(xi_lo, xi_hi)?;
        Ok(self)
    }

    /// The plant tabulated for the output samples `samples` (indices of
    /// a grid of step `dt` \[s\] from `t = 0`, at positions `xi = v k dt`):
    /// their stretch of track plus [`TABLE_MARGIN`] on each side, since
    /// adaptive steps evaluate a little past the last sample. A run
    /// tabulates one [`table_chunks`] stretch at a time, so that its memory
    /// does not grow with the distance.
    ///
    /// # Errors
    /// As [`with_excitation_range`](Self::with_excitation_range); also for
    /// an empty range of samples.
    pub fn tabulated_for_samples(
        &self,
        dt: f64,
        samples: std::ops::Range<usize>,
    ) -> Result<Self, ModelError> {
        let Some(last) = samples.end.checked_sub(1).filter(|l| *l >= samples.start) else {
            return Err(ModelError::OutOfRange {
                key: "output samples".into(),
                value: samples.end as f64,
                valid: "a range of at least one sample",
            });
        };
        let xi_lo = samples.start as f64 * dt * self.wheelset.speed;
        let xi_hi = last as f64 * dt * self.wheelset.speed;
        self.clone()
            .with_excitation_range(xi_lo - TABLE_MARGIN, xi_hi + TABLE_MARGIN)
    }
}

/// Output samples per tabulated stretch of track (20 m at the default
/// 1 mm spacing): a table of the paper's spectrum over that is about 1 MB.
pub const TABLE_CHUNK_SAMPLES: usize = 20_000;

/// How far a stretch's irregularity table reaches past its samples \[m\].
pub const TABLE_MARGIN: f64 = 0.1;

/// The stretches `first..last` of an output grid of `samples` samples, each
/// of at most [`TABLE_CHUNK_SAMPLES`], in order: what a run tabulates at a
/// time ([`Plant::tabulated_for_samples`]).
pub fn table_chunks(samples: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
    (0..samples)
        .step_by(TABLE_CHUNK_SAMPLES)
        .map(move |first| first..(first + TABLE_CHUNK_SAMPLES).min(samples))
}

// The growth loop feeds each update's rail profile back as the plant's
// irregularity: a profile held in memory rather than read from a spec.
impl Plant {
    /// The plant with its rail irregularity replaced by `irregularity`
    /// (for example an in-memory [`Profile`](crate::Profile) in
    /// [`Irregularity::Measured`]): the corrugation growth loop passes each
    /// update's rail profile `h(xi)` \[m\] this way. The spec returned by
    /// [`spec`](Self::spec) keeps its original irregularity entry.
    #[must_use]
    pub fn with_irregularity(mut self, irregularity: Irregularity) -> Self {
        self.wheelset.irregularity = irregularity;
        self
    }
}

/// The wear quantities at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WearPoint {
    /// Abrasion rate w = -T eps \[N\] (signed).
    pub abrasion: f64,
    /// T-gamma wear number W = -T_c s [J/m] (>= 0).
    pub wear_number: f64,
    /// Dynamic creepage eps = -r dphi / v [-].
    pub creepage: f64,
    /// Normal force N \[N\].
    pub normal_force: f64,
    /// Whether the wheel has left the rail.
    pub contact_lost: bool,
}

impl NamedSignals for Plant {
    fn signal_names(&self) -> &SignalNames {
        &self.signals
    }
}

/// The right-hand side and Jacobian follow the
/// [`OdeSystem`] contract: `y` and `dydt` have [`dim`](OdeSystem::dim)
/// entries and `jac` `dim * dim`. A slice of another length is a caller's
/// bug: debug builds stop with a message that says so, release builds index
/// out of bounds (a panic) on a shorter slice and ignore the extra entries
/// of a longer one. Code handling states of unknown length should use
/// [`Plant::outputs`], which checks and returns [`ModelError::Length`].
impl OdeSystem for Plant {
    fn dim(&self) -> usize {
        self.layout.dim
    }

    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        self.eval(t, y, dydt, Branch::Right)
    }

    fn rhs_left(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        self.eval(t, y, dydt, Branch::Left)
    }

    fn has_jacobian(&self) -> bool {
        true
    }

    fn jacobian(&self, t: f64, y: &[f64], jac: &mut [f64]) -> Result<(), RhsError> {
        let p = self.point(t, y, Branch::Right, Excitation::Full);
        self.jacobian_at(&p, jac);
        Ok(())
    }
}
