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

use common::{T_END, amplitudes, free_run_errors, oscillator, slope, two_dof};
use railwear_dopri5::Dopri5;
use railwear_ode::{Integrator, IntegratorCore, OdeSystem, Options};
use railwear_validation::worst_checkpoint_error;

/// The fixed-step order over `railwear_validation::ORDER_STEP_COUNTS`; at
/// the smallest step the error is ~1e-11 relative, still 20 times above the
/// round-off floor (measured: 6e-13 relative at h = 3e-6, where the error
/// stops falling). Every step is accepted (no error control).
fn fixed_step_order<S: OdeSystem>(system: &S, y0: &[f64], exact: &dyn Fn(f64) -> Vec<f64>) -> f64 {
    railwear_validation::observed_order(T_END, |h| {
        let mut dp = Dopri5::new(Options::default().with_fixed_step(h));
        let e = worst_checkpoint_error(&mut dp, system, y0, exact, T_END).unwrap();
        assert_eq!(dp.statistics().rejected_steps, 0);
        e
    })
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
