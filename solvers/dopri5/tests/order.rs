//! Observed order of convergence of DOPRI5.
//!
//! How the order is measured: with `Options::fixed_step` set, DOPRI5 takes
//! that step without error control (see the crate docs), so the global error
//! against the exact solution as a function of `h` shows the order of the
//! 5th-order formula that advances the solution, free of the controller. The
//! adaptive runs measure something else (how the error falls with the work
//! under tolerance control, which also depends on the controller's safety
//! factors and rejections); their slope is checked too, more coarsely.

// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{T_END, amplitudes, free_run_errors, oscillator, relative_error, slope, two_dof};
use railwear_dopri5::Dopri5;
use railwear_ode::{Integrator, IntegratorCore, OdeSystem, Options};

/// h = T_END / n = 1e-4 .. 1.25e-5. At the largest, h omega = 0.19 (300 Hz)
/// and 0.30 (the 2-dof's 480 Hz mode), inside the asymptotic range (the
/// local slopes measured there are within 0.2 of 5); at the smallest the
/// error is ~1e-11 relative, still 20 times above the round-off floor
/// (measured: 6e-13 relative at h = 3e-6, where the error stops falling).
const STEP_COUNTS: [usize; 7] = [200, 280, 400, 560, 800, 1120, 1600];

/// Largest error relative to the amplitudes over 20 checkpoints (the fixed
/// grid passes through them): the maximum over time keeps a phase where the
/// error happens to cancel from spoiling the fit.
fn fixed_step_error<S: OdeSystem>(
    system: &S,
    y0: &[f64],
    exact: &dyn Fn(f64) -> Vec<f64>,
    h: f64,
) -> f64 {
    let amplitude = amplitudes(exact, T_END);
    let mut dp = Dopri5::new(Options::default().with_fixed_step(h));
    dp.init(system, 0.0, y0).unwrap();
    let mut worst = 0.0f64;
    for k in 1..=20 {
        let t = T_END * f64::from(k) / 20.0;
        dp.advance_to(system, t).unwrap();
        worst = worst.max(relative_error(dp.state(), &exact(t), &amplitude));
    }
    assert_eq!(dp.statistics().rejected_steps, 0);
    worst
}

fn fixed_step_order<S: OdeSystem>(system: &S, y0: &[f64], exact: &dyn Fn(f64) -> Vec<f64>) -> f64 {
    let (mut log_h, mut log_e) = (Vec::new(), Vec::new());
    for n in STEP_COUNTS {
        let h = T_END / n as f64;
        log_h.push(h.ln());
        log_e.push(fixed_step_error(system, y0, exact, h).ln());
    }
    slope(&log_h, &log_e)
}

/// Measured 4.97. Within 0.2 of 5 (the brief's tolerance).
#[test]
fn order_five_on_the_300_hz_oscillator() {
    let (o, y0) = oscillator();
    let p = fixed_step_order(&o, &y0, &|t| o.exact(t).to_vec());
    eprintln!("dopri5 observed order (fixed steps), forced oscillator: {p:.3}");
    assert!((p - 5.0).abs() < 0.2, "observed order {p}");
}

/// Measured 5.06. Within 0.2 of 5.
#[test]
fn order_five_on_the_two_dof_system() {
    let (s, y0) = two_dof();
    let p = fixed_step_order(&s, &y0, &|t| s.exact(t));
    eprintln!("dopri5 observed order (fixed steps), two-dof: {p:.3}");
    assert!((p - 5.0).abs() < 0.2, "observed order {p}");
}

/// Under tolerance control the error should fall as steps^-5 (error
/// proportional to the tolerance, steps to tolerance^-1/5). Fitted over
/// rtol = 1e-4 .. 1e-10 with the error at every step end. Measured -4.96
/// (oscillator) and -5.05 (2-dof). Within 0.3 of -5: coarser than the
/// fixed-step test because the controller's safety factor, step-size limits
/// and rejections bend the relation between tolerance and steps, yet tight
/// enough that a 4th-order advance (slope -4) fails.
#[test]
fn adaptive_error_falls_as_steps_to_the_minus_five() {
    for (name, run) in [("forced oscillator", 0usize), ("two-dof", 1usize)] {
        let (mut log_n, mut log_e) = (Vec::new(), Vec::new());
        for k in 4..=10 {
            let rtol = 10f64.powi(-k);
            let (e, steps) = if run == 0 {
                let (o, y0) = oscillator();
                let exact = |t: f64| o.exact(t).to_vec();
                adaptive(&o, &y0, &exact, rtol, rtol * 1e-3)
            } else {
                let (s, y0) = two_dof();
                let exact = |t: f64| s.exact(t);
                adaptive(&s, &y0, &exact, rtol, rtol * 1e-6)
            };
            log_n.push((steps as f64).ln());
            log_e.push(e.ln());
        }
        let p = slope(&log_n, &log_e);
        eprintln!("dopri5 adaptive slope of log error vs log steps, {name}: {p:.3}");
        assert!((p + 5.0).abs() < 0.3, "{name}: slope {p}");
    }
}

fn adaptive<S: OdeSystem>(
    system: &S,
    y0: &[f64],
    exact: &dyn Fn(f64) -> Vec<f64>,
    rtol: f64,
    atol: f64,
) -> (f64, u64) {
    let amplitude = amplitudes(exact, T_END);
    let mut dp = Dopri5::new(Options::default().with_tolerances(rtol, atol));
    dp.init(system, 0.0, y0).unwrap();
    let (e, _) = free_run_errors(&mut dp, system, exact, &amplitude, T_END, 0);
    (e, dp.statistics().steps)
}
