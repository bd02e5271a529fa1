//! Pinned work counters. These exact values are pinned so that any change in
//! the work the method does (controller, starting step, landing rule, FSAL
//! reuse, restarts) shows up in review as a changed number; a deliberate
//! change updates them in the same commit and says why.
//!
//! Source of the values: this implementation, cross-checked against an
//! independent transcription of Hairer's DOPRI5 step-size logic in plain
//! Python (same tableau, PI controller, starting step and landing rule),
//! `tests/reference/dopri5_counters.py`, whose output
//! (`tests/reference/expected_output.txt`) gives the same steps,
//! rejections, evaluations and restarts (tuples in that order) for the
//! first three tests below.
//! Each accepted or rejected attempt costs 6 evaluations, plus 1 at `init`,
//! 1 for the starting step and 1 per stop-time restart.

// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{BREAKS, T_END, oscillator, piecewise, two_dof};
use railwear_dopri5::Dopri5;
use railwear_ode::{Integrator, IntegratorCore, Options, Statistics};

fn counters(s: Statistics) -> (u64, u64, u64, u64) {
    (s.steps, s.rejected_steps, s.rhs_evaluations, s.restarts)
}

/// 6 (steps + rejected) + 2 (init and starting step) + restarts.
fn check_arithmetic(s: Statistics) {
    assert_eq!(
        s.rhs_evaluations,
        6 * (s.steps + s.rejected_steps) + 2 + s.restarts
    );
}

/// The forced oscillator to t = 0.02 at rtol 1e-8, atol 1e-10, one
/// `advance_to`.
#[test]
fn oscillator_rtol_1e_8() {
    let (o, y0) = oscillator();
    let mut dp = Dopri5::new(Options::default().with_tolerances(1e-8, 1e-10));
    dp.init(&o, 0.0, &y0).unwrap();
    dp.advance_to(&o, T_END).unwrap();
    check_arithmetic(dp.statistics());
    assert_eq!(counters(dp.statistics()), (474, 23, 2984, 0));
}

/// The 2-dof system to t = 0.02 with the default options (rtol 1e-6,
/// atol 1e-9).
#[test]
fn two_dof_default_options() {
    let (s, y0) = two_dof();
    let mut dp = Dopri5::default();
    dp.init(&s, 0.0, &y0).unwrap();
    dp.advance_to(&s, T_END).unwrap();
    check_arithmetic(dp.statistics());
    assert_eq!(counters(dp.statistics()), (252, 25, 1664, 0));
}

/// Piecewise forcing with its 5 breaks as stop times, rtol 1e-8,
/// atol 1e-14, and without stop times: landing on the breaks saves 82
/// rejected steps.
#[test]
fn piecewise_with_and_without_stop_times() {
    let (p, y0) = piecewise();
    let options = Options::default().with_tolerances(1e-8, 1e-14);
    let mut dp = Dopri5::new(options.clone());
    dp.set_stop_times(&BREAKS).unwrap();
    dp.init(&p, 0.0, &y0).unwrap();
    dp.advance_to(&p, T_END).unwrap();
    check_arithmetic(dp.statistics());
    assert_eq!(counters(dp.statistics()), (700, 21, 4333, 5));

    let mut dp = Dopri5::new(options);
    dp.init(&p, 0.0, &y0).unwrap();
    dp.advance_to(&p, T_END).unwrap();
    check_arithmetic(dp.statistics());
    assert_eq!(counters(dp.statistics()), (751, 103, 5126, 0));
}

/// Fixed-step mode, h = 1e-5 to 0.02: 2000 steps of 6 evaluations, plus 1
/// at `init` (no starting step): 12001.
#[test]
fn oscillator_fixed_step_1e_5() {
    let (o, y0) = oscillator();
    let mut dp = Dopri5::new(Options::default().with_fixed_step(1e-5));
    dp.init(&o, 0.0, &y0).unwrap();
    dp.advance_to(&o, T_END).unwrap();
    assert_eq!(counters(dp.statistics()), (2000, 0, 12001, 0));
}
