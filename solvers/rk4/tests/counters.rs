//! Pinned work counters. These exact values are pinned so that any change in
//! the work the method does (an extra evaluation per step, a lost FSAL
//! reuse, a different landing rule) shows up in review as a changed number.
//! For RK4 they also follow from arithmetic, stated with each test.
// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_ode::{Integrator, IntegratorCore, Options, Statistics};
use railwear_rk4::Rk4;
use railwear_validation::fixtures::{BREAKS, T_END, oscillator, piecewise};

fn counters(s: Statistics) -> (u64, u64, u64, u64) {
    (s.steps, s.rejected_steps, s.rhs_evaluations, s.restarts)
}

/// Forced oscillator to t = 0.02 at h = 1e-5: 2000 steps (the last one
/// lands on 0.02 by the no-sliver rule of `clamp_step`), 4 evaluations per
/// step plus 1 at `init`: 8001.
#[test]
fn oscillator_at_h_1e_5() {
    let (o, y0) = oscillator();
    let mut r = Rk4::new(Options::default().with_fixed_step(1e-5));
    r.init(&o, 0.0, &y0).unwrap();
    r.advance_to(&o, T_END).unwrap();
    assert_eq!(r.time(), T_END);
    assert_eq!(counters(r.statistics()), (2000, 0, 8001, 0));
}

/// Piecewise forcing with 5 breaks, h = 1e-5: each of the 6 segments
/// between 0, the breaks and 0.02 takes ceil(length / h) steps counted from
/// its start (317, 414, 159, 239, 448, 423 = 2000 steps, lengths in units of
/// 1e-5), plus 1 evaluation at `init` and 1 restart per break: 4 * 2000 + 1
/// + 5 = 8006.
#[test]
fn piecewise_with_five_breaks_at_h_1e_5() {
    let (p, y0) = piecewise();
    let mut r = Rk4::new(Options::default().with_fixed_step(1e-5));
    r.set_stop_times(&BREAKS).unwrap();
    r.init(&p, 0.0, &y0).unwrap();
    r.advance_to(&p, T_END).unwrap();
    assert_eq!(counters(r.statistics()), (2000, 0, 8006, 5));
}

/// `restart` costs one evaluation and counts as a restart; `init` resets.
#[test]
fn restart_and_reinit() {
    let (o, y0) = oscillator();
    let mut r = Rk4::new(Options::default().with_fixed_step(1e-4));
    r.init(&o, 0.0, &y0).unwrap();
    r.advance_to(&o, 1e-3).unwrap();
    r.restart(&o).unwrap();
    assert_eq!(counters(r.statistics()), (10, 0, 42, 1));
    r.init(&o, 0.0, &y0).unwrap();
    assert_eq!(counters(r.statistics()), (0, 0, 1, 0));
}
