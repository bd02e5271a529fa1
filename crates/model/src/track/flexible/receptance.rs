//! Point receptance of the flexible track (TRACK.md section 2):
//! `alpha(f) = w(x) / F(x)` [m/N], the rail's deflection at `x` under a
//! harmonic vertical force at the same `x`, computed in the frequency domain
//! from the FE matrices: per frequency one sparse complex LU of the dynamic
//! stiffness `D(omega) = K* - omega^2 M` (the symbolic analysis done once
//! for the whole sweep) and one solve per point, `alpha = N(s)^T D^-1 N(s)`
//! with the element's shape functions `N(s)` (consistent load, interpolated
//! response). Positive `alpha` at low frequency: force and deflection are
//! both positive up.

use faer::c64;

use super::assembly::{DampingModel, FlexibleTrack};
use super::sparse_lu::SparseLu;
use crate::error::ModelError;

/// Where the receptance is evaluated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReceptancePoint {
    /// Mid-span of the bay after the central sleeper
    /// ([`FlexibleTrack::central_midspan`]).
    Midspan,
    /// Above the central sleeper ([`FlexibleTrack::central_sleeper`]).
    Sleeper,
    /// At a distance along the track \[m\], in `[0, L]`.
    At(f64),
}

impl ReceptancePoint {
    /// The position on `track` \[m\].
    #[must_use]
    pub fn position(&self, track: &FlexibleTrack) -> f64 {
        match *self {
            Self::Midspan => track.central_midspan(),
            Self::Sleeper => track.sleeper_position(track.central_sleeper()),
            Self::At(x) => x,
        }
    }
}

impl std::fmt::Display for ReceptancePoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Midspan => write!(f, "midspan"),
            Self::Sleeper => write!(f, "sleeper"),
            Self::At(x) => write!(f, "{x}"),
        }
    }
}

/// The receptance at one point over a frequency sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Receptance {
    /// The point asked for.
    pub point: ReceptancePoint,
    /// Its position along the track \[m\].
    pub position: f64,
    /// Frequencies f \[Hz\].
    pub frequencies: Vec<f64>,
    /// alpha(f) [m/N], complex.
    pub values: Vec<c64>,
}

impl Receptance {
    /// The frequency \[Hz\] of the largest |alpha| in the sweep, and |alpha| there [m/N].
    #[must_use]
    pub fn peak(&self) -> Option<(f64, f64)> {
        self.peak_in(f64::NEG_INFINITY, f64::INFINITY)
    }

    /// The largest |alpha| [m/N] between `f0` and `f1` \[Hz\] and its frequency.
    #[must_use]
    pub fn peak_in(&self, f0: f64, f1: f64) -> Option<(f64, f64)> {
        self.extreme_in(f0, f1, |kept, new| kept >= new)
    }

    /// The first (frequency, |alpha|) between `f0` and `f1` that no later
    /// one beats: `keeps(kept, new)` says when the kept magnitude stays.
    fn extreme_in(&self, f0: f64, f1: f64, keeps: fn(f64, f64) -> bool) -> Option<(f64, f64)> {
        self.frequencies
            .iter()
            .zip(&self.values)
            .filter(|(f, _)| (f0..=f1).contains(*f))
            .map(|(f, a)| (*f, a.norm()))
            .fold(None, |best, (f, m)| match best {
                Some((_, bm)) if keeps(bm, m) => best,
                _ => Some((f, m)),
            })
    }

    /// The smallest |alpha| [m/N] between `f0` and `f1` \[Hz\] and its frequency.
    #[must_use]
    pub fn minimum_in(&self, f0: f64, f1: f64) -> Option<(f64, f64)> {
        self.extreme_in(f0, f1, |kept, new| kept <= new)
    }
}

/// The frequencies `f0, f0 + df, ...` up to `f1` \[Hz\] (inclusive, within
/// 1e-9 df of round-off).
///
/// # Errors
/// [`ModelError::OutOfRange`] naming `from`, `to` or `step`: `f0 <= 0`,
/// `f1 < f0`, `df <= 0`, or more than 1e6 frequencies.
pub fn frequency_grid(f0: f64, f1: f64, df: f64) -> Result<Vec<f64>, ModelError> {
    let bad = |key: &str, value: f64, valid: &'static str| ModelError::OutOfRange {
        key: key.into(),
        value,
        valid,
    };
    if !(f0.is_finite() && f0 > 0.0) {
        return Err(bad("from", f0, "a frequency > 0 Hz"));
    }
    if !(f1.is_finite() && f1 >= f0) {
        return Err(bad("to", f1, "a frequency >= from"));
    }
    if !(df.is_finite() && df > 0.0) {
        return Err(bad("step", df, "a frequency step > 0 Hz"));
    }
    let n = ((f1 - f0) / df + 1e-9).floor() + 1.0;
    if n > 1e6 {
        return Err(bad("step", df, "a step giving at most 1e6 frequencies"));
    }
    Ok((0..n as usize).map(|k| f0 + k as f64 * df).collect())
}

/// Computes receptances of one track: the symbolic LU analysis of the
/// track's pattern is done once and reused for every frequency.
///
/// The track's semi-active devices count as the viscous dampers they are
/// at a held current (`b(i)` between the sleeper and the ground, in either
/// damping model): by default at zero current (`b_min`), or at
/// [`with_device_current`](Self::with_device_current). A control law is
/// not linear about the track at rest (its force `b(i) dz` vanishes with
/// the sleeper's velocity whatever the current), so a held current is
/// what a receptance can show.
#[derive(Debug)]
pub struct ReceptanceSolver<'a> {
    track: &'a FlexibleTrack,
    lu: SparseLu<c64>,
    values: Vec<c64>,
    rhs: Vec<c64>,
    /// For each device: the position of its sleeper's diagonal entry in
    /// the pattern's values, and its damping [N s/m] at the held current.
    devices: Vec<(usize, f64)>,
}

impl<'a> ReceptanceSolver<'a> {
    /// A solver for `track`.
    ///
    /// # Errors
    /// [`ModelError::LinearSolve`] if the pattern cannot be analysed.
    pub fn new(track: &'a FlexibleTrack) -> Result<Self, ModelError> {
        let mut solver = Self {
            track,
            lu: SparseLu::analyse(track.pattern())?,
            values: Vec::new(),
            rhs: Vec::new(),
            devices: Vec::new(),
        };
        solver.hold_device_current(0.0)?;
        Ok(solver)
    }

    /// The same solver with every device held at `current` \[A\] (clamped to
    /// each device's [0, i_max]): its damping `b(current)`.
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] (key `device_current`) for a current that
    /// is negative or not finite.
    pub fn with_device_current(mut self, current: f64) -> Result<Self, ModelError> {
        if !(current.is_finite() && current >= 0.0) {
            return Err(ModelError::OutOfRange {
                key: "device_current".into(),
                value: current,
                valid: "a held device current >= 0 A",
            });
        }
        self.hold_device_current(current)?;
        Ok(self)
    }

    fn hold_device_current(&mut self, current: f64) -> Result<(), ModelError> {
        let track = self.track;
        self.devices = track
            .params()
            .devices
            .iter()
            .map(|d| {
                let at = track
                    .dofs()
                    .sleeper(d.sleeper)
                    .and_then(|k| track.pattern().position(k, k))
                    .ok_or(ModelError::OutOfRange {
                        key: "devices.sleeper".into(),
                        value: d.sleeper as f64,
                        valid: "a modelled sleeper of the track",
                    })?;
                Ok((at, d.device.damping(current).0))
            })
            .collect::<Result<_, ModelError>>()?;
        Ok(())
    }

    /// The receptance at every point of `points` over `frequencies` \[Hz\]
    /// with `damping`: one complex factorisation per frequency, one solve
    /// per point.
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] (key `at`) for a point off the rail or a
    /// negative or non-finite frequency (key `frequency`);
    /// [`ModelError::LinearSolve`] for a singular dynamic stiffness (an
    /// undamped track exactly at a resonance).
    pub fn sweep(
        &mut self,
        points: &[ReceptancePoint],
        frequencies: &[f64],
        damping: DampingModel,
    ) -> Result<Vec<Receptance>, ModelError> {
        let track = self.track;
        let mut loads = Vec::with_capacity(points.len());
        let mut out = Vec::with_capacity(points.len());
        for p in points {
            let x = p.position(track);
            let load = track
                .point_load(x, 1.0)
                .map_err(|_| ModelError::OutOfRange {
                    key: "at".into(),
                    value: x,
                    valid: "a position on the rail, in [0, n_bays d] m",
                })?;
            loads.push(load);
            out.push(Receptance {
                point: *p,
                position: x,
                frequencies: frequencies.to_vec(),
                values: Vec::with_capacity(frequencies.len()),
            });
        }
        let n = track.dofs().len();
        for &f in frequencies {
            if !(f.is_finite() && f >= 0.0) {
                return Err(ModelError::OutOfRange {
                    key: "frequency".into(),
                    value: f,
                    valid: "a frequency >= 0 Hz",
                });
            }
            let omega = 2.0 * std::f64::consts::PI * f;
            track.dynamic_stiffness(omega, damping, &mut self.values);
            for &(at, b) in &self.devices {
                self.values[at] += c64::new(0.0, omega * b);
            }
            self.lu.factor(&self.values)?;
            for (load, rec) in loads.iter().zip(out.iter_mut()) {
                self.rhs.clear();
                self.rhs.resize(n, c64::new(0.0, 0.0));
                for &(k, v) in load {
                    self.rhs[k] += c64::new(v, 0.0);
                }
                self.lu.solve_in_place(&mut self.rhs)?;
                // alpha = N^T q: the consistent load vector is N itself (F = 1).
                let alpha = load
                    .iter()
                    .fold(c64::new(0.0, 0.0), |acc, &(k, v)| acc + self.rhs[k] * v);
                rec.values.push(alpha);
            }
        }
        Ok(out)
    }
}

/// The receptance of `track` at `points` over `frequencies` \[Hz\] (see
/// [`ReceptanceSolver::sweep`]).
///
/// # Errors
/// As [`ReceptanceSolver::sweep`].
pub fn receptance(
    track: &FlexibleTrack,
    points: &[ReceptancePoint],
    frequencies: &[f64],
    damping: DampingModel,
) -> Result<Vec<Receptance>, ModelError> {
    ReceptanceSolver::new(track)?.sweep(points, frequencies, damping)
}

/// As [`receptance`], with the track's devices held at `device_current`
/// \[A\] (see [`ReceptanceSolver::with_device_current`]).
///
/// # Errors
/// As [`ReceptanceSolver::sweep`]; [`ModelError::OutOfRange`] (key
/// `device_current`) for a current that is negative or not finite.
pub fn receptance_at_device_current(
    track: &FlexibleTrack,
    points: &[ReceptancePoint],
    frequencies: &[f64],
    damping: DampingModel,
    device_current: f64,
) -> Result<Vec<Receptance>, ModelError> {
    ReceptanceSolver::new(track)?
        .with_device_current(device_current)?
        .sweep(points, frequencies, damping)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::flexible::spec::FlexibleTrackSpec;

    fn track() -> FlexibleTrack {
        let mut spec = FlexibleTrackSpec::track_md();
        spec.bays = 20;
        FlexibleTrack::new(&spec.validate("track").unwrap()).unwrap()
    }

    /// With viscous damping the dynamic stiffness tends to K as f -> 0, so
    /// the receptance at 1e-3 Hz is the static compliance `w / F` of the
    /// static solver (relative difference ~ (omega c / k)^2, ~1e-8 here).
    #[test]
    fn low_frequency_receptance_is_the_static_compliance() {
        let t = track();
        let x = 3.33;
        let r = receptance(
            &t,
            &[ReceptancePoint::At(x)],
            &[1e-3],
            DampingModel::Viscous,
        )
        .unwrap();
        let static_w = t.static_point_load(x, 1.0).unwrap().at_load;
        let a = r[0].values[0];
        assert!((a.re / static_w - 1.0).abs() < 1e-6, "{a} vs {static_w}");
        assert!(a.im.abs() < 1e-3 * a.re);
        // Hysteretic: the static value divided by roughly (1 + i eta), so a
        // negative imaginary part (the deflection lags the force).
        let h = receptance(
            &t,
            &[ReceptancePoint::At(x)],
            &[1e-3],
            DampingModel::Hysteretic,
        )
        .unwrap();
        assert!(h[0].values[0].im < 0.0);
    }

    #[test]
    fn bad_sweeps_name_their_key() {
        assert!(
            frequency_grid(0.0, 10.0, 1.0)
                .unwrap_err()
                .to_string()
                .contains("`from`")
        );
        assert!(
            frequency_grid(20.0, 10.0, 1.0)
                .unwrap_err()
                .to_string()
                .contains("`to`")
        );
        assert!(
            frequency_grid(20.0, 30.0, -1.0)
                .unwrap_err()
                .to_string()
                .contains("`step`")
        );
        assert_eq!(frequency_grid(20.0, 3000.0, 10.0).unwrap().len(), 299);
        let g = frequency_grid(20.0, 21.0, 0.1).unwrap();
        assert_eq!(g.len(), 11);
        let t = track();
        let err = receptance(
            &t,
            &[ReceptancePoint::At(50.0)],
            &[100.0],
            DampingModel::Hysteretic,
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("`at`"), "{err}");
    }

    #[test]
    fn named_points_resolve_to_midspan_and_sleeper() {
        let t = track();
        assert!((ReceptancePoint::Midspan.position(&t) - 6.3).abs() < 1e-12);
        assert_eq!(ReceptancePoint::Sleeper.position(&t), 6.0);
    }
}
