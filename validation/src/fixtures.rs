//! The problems the integrators' convergence, stop-time and failure tests
//! share, each with its initial state.

use crate::{ForcedOscillator, PiecewiseForcing, TwoDofLinear};

/// End time of the convergence runs \[s\]: 6 periods of the 300 Hz mode.
pub const T_END: f64 = 0.02;

/// Breaks of [`piecewise`] \[s\]: irregular, so that no fixed step grid lands
/// on them by itself.
pub const BREAKS: [f64; 5] = PiecewiseForcing::IRREGULAR_BREAKS;

/// The 300 Hz forced oscillator and its initial state (displacement \[m\],
/// velocity \[m/s\]).
#[must_use]
pub fn oscillator() -> (ForcedOscillator, Vec<f64>) {
    let o = ForcedOscillator::default();
    (o, o.y0.to_vec())
}

/// The 2-dof problem and its initial state.
#[must_use]
pub fn two_dof() -> (TwoDofLinear, Vec<f64>) {
    let s = TwoDofLinear::default();
    let y0 = s.y0.to_vec();
    (s, y0)
}

/// The 2-dof matrix with piecewise-constant forcing jumping at [`BREAKS`]
/// ([`PiecewiseForcing::irregular_two_dof`]) and its initial state.
#[must_use]
pub fn piecewise() -> (PiecewiseForcing, Vec<f64>) {
    PiecewiseForcing::irregular_two_dof()
}
