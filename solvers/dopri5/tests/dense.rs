//! The dense output: DOPRI5's 4th-order continuous extension.
//!
//! The local error of the interpolant, measured against the exact solution
//! through the step's start `(t_n, y_n)` (for the autonomous 2-dof system,
//! `exp(A (t - t_n)) y_n`), isolates the interpolant from the error carried
//! in from earlier steps.

// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{T_END, amplitudes, oscillator, relative_error, slope, two_dof};
use railwear_dopri5::Dopri5;
use railwear_ode::{Integrator, IntegratorCore, OdeError, Options};

/// The largest local error of the dense output at 9 interior points of
/// every step, relative to the amplitudes.
fn local_dense_error(mut dp: Dopri5) -> f64 {
    let (s, y0) = two_dof();
    let amplitude = amplitudes(&|t| s.exact(t), T_END);
    dp.init(&s, 0.0, &y0).unwrap();
    let mut y = [0.0; 4];
    let mut worst = 0.0f64;
    while dp.time() < T_END {
        let y_start = dp.state().to_vec();
        let step = dp.step(&s, T_END).unwrap();
        for j in 1..=9 {
            let t = step.t_start + f64::from(j) / 10.0 * (step.t_end - step.t_start);
            dp.interpolate(t, &mut y).unwrap();
            let local = s.linear().exact(t - step.t_start, &y_start);
            worst = worst.max(relative_error(&y, &local, &amplitude));
        }
    }
    worst
}

/// A continuous extension of order 4 has local error O(h^5): the fitted
/// slope over h = 1e-4 .. 1.25e-5 (fixed steps) is within 0.3 of 5.
/// Measured 5.03; 0.3 rather than 0.2 because the local error at the
/// interior points mixes terms of the 5th and 6th power at the larger steps.
#[test]
fn dense_output_local_error_is_fifth_power_of_h() {
    let (mut log_h, mut log_e) = (Vec::new(), Vec::new());
    for n in [200usize, 280, 400, 560, 800, 1120, 1600] {
        let h = T_END / n as f64;
        let e = local_dense_error(Dopri5::new(Options::default().with_fixed_step(h)));
        log_h.push(h.ln());
        log_e.push(e.ln());
    }
    let p = slope(&log_h, &log_e);
    eprintln!("dopri5 dense output local error order (slope in h): {p:.3}");
    assert!((p - 5.0).abs() < 0.3, "slope {p}");
}

/// Under error control the interpolant's local error is of the size of the
/// tolerance: the step's error estimate is that of the 4th-order embedded
/// formula, and the continuous extension is of the same order.
/// Bound: 1 x rtol relative to the amplitudes, "the tolerance level";
/// measured 0.19 to 0.21 rtol.
#[test]
fn dense_output_local_error_is_at_tolerance_level() {
    for rtol in [1e-5, 1e-7, 1e-9] {
        let e = local_dense_error(Dopri5::new(
            Options::default().with_tolerances(rtol, rtol * 1e-6),
        ));
        eprintln!(
            "dopri5 dense output local error at rtol {rtol:.0e}: {:.3} rtol",
            e / rtol
        );
        assert!(e < rtol, "rtol {rtol}: local dense error {e}");
    }
}

/// At the ends of the last step the interpolant returns the stored states
/// bitwise; outside it is an error; an explicit restart keeps the last
/// step's interpolant (its k7 is kept before f is re-evaluated).
#[test]
fn ends_range_and_restart() {
    let (o, y0) = oscillator();
    let mut dp = Dopri5::new(Options::default().with_tolerances(1e-8, 1e-10));
    dp.init(&o, 0.0, &y0).unwrap();
    let mut y = [0.0; 2];
    dp.interpolate(0.0, &mut y).unwrap();
    assert_eq!(y.as_slice(), y0.as_slice());
    let s1 = dp.step(&o, 1.0).unwrap();
    let y1 = dp.state().to_vec();
    let s2 = dp.step(&o, 1.0).unwrap();
    dp.interpolate(s1.t_end, &mut y).unwrap();
    assert_eq!(y.as_slice(), y1.as_slice());
    dp.interpolate(s2.t_end, &mut y).unwrap();
    assert_eq!(y.as_slice(), dp.state());
    for t in [s1.t_start, 2.0 * s2.t_end, f64::NAN] {
        assert!(matches!(
            dp.interpolate(t, &mut y),
            Err(OdeError::InterpolationOutOfRange { .. })
        ));
    }
    let t_mid = 0.5 * (s2.t_start + s2.t_end);
    let mut before = [0.0; 2];
    dp.interpolate(t_mid, &mut before).unwrap();
    dp.restart(&o).unwrap();
    dp.interpolate(t_mid, &mut y).unwrap();
    assert_eq!(before, y);
}
