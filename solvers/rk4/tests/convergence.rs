//! Observed order of convergence of RK4 against exact solutions.
// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_ode::{Integrator, IntegratorCore, OdeSystem, Options};
use railwear_rk4::Rk4;
use railwear_validation::fixtures::{T_END, oscillator, two_dof};
use railwear_validation::{amplitudes, relative_error, worst_checkpoint_error};

fn observed_order<S: OdeSystem>(system: &S, y0: &[f64], exact: &dyn Fn(f64) -> Vec<f64>) -> f64 {
    railwear_validation::observed_order(T_END, |h| {
        let mut rk4 = Rk4::new(Options::default().with_fixed_step(h));
        worst_checkpoint_error(&mut rk4, system, y0, exact, T_END).unwrap()
    })
}

/// Measured 3.99. Within 0.2 of 4, the brief's tolerance; the method's
/// higher-order error terms account for the remaining 0.01.
#[test]
fn order_four_on_the_300_hz_oscillator() {
    let (o, y0) = oscillator();
    let p = observed_order(&o, &y0, &|t| o.exact(t).to_vec());
    eprintln!("rk4 observed order, forced oscillator: {p:.3}");
    assert!((p - 4.0).abs() < 0.2, "observed order {p}");
}

/// Measured 3.95 (the 480 Hz mode is still slightly pre-asymptotic at
/// h = 1e-4). Within 0.2 of 4.
#[test]
fn order_four_on_the_two_dof_system() {
    let (s, y0) = two_dof();
    let p = observed_order(&s, &y0, &|t| s.exact(t));
    eprintln!("rk4 observed order, two-dof: {p:.3}");
    assert!((p - 4.0).abs() < 0.2, "observed order {p}");
}

/// The cubic Hermite interpolant is accurate to O(h^4), like the steps:
/// the error at the midpoints of every step (where the interpolation error
/// is largest) falls at order 4 within 0.3. The tolerance is wider than for
/// the step ends because the interpolation error (h^4 y''''/384) and the
/// propagated global error have different constants and mix.
#[test]
fn hermite_interpolation_is_fourth_order() {
    let (o, y0) = oscillator();
    let exact = |t: f64| o.exact(t).to_vec();
    let amplitude = amplitudes(&exact, T_END);
    let mut y = [0.0; 2];
    let p = railwear_validation::observed_order(T_END, |h| {
        let mut rk4 = Rk4::new(Options::default().with_fixed_step(h));
        rk4.init(&o, 0.0, &y0).unwrap();
        let mut worst = 0.0f64;
        while rk4.time() < T_END {
            let step = rk4.step(&o, T_END).unwrap();
            let t_mid = 0.5 * (step.t_start + step.t_end);
            rk4.interpolate(t_mid, &mut y).unwrap();
            worst = worst.max(relative_error(&y, &exact(t_mid), &amplitude));
        }
        worst
    });
    eprintln!("rk4 Hermite interpolation order at midpoints: {p:.3}");
    assert!((p - 4.0).abs() < 0.3, "observed interpolation order {p}");
}

/// Interpolating at the ends of the last step returns the stored states
/// bitwise, and outside the step is an error.
#[test]
fn interpolation_ends_are_exact_and_range_is_checked() {
    let (o, y0) = oscillator();
    let mut rk4 = Rk4::new(Options::default().with_fixed_step(1e-4));
    rk4.init(&o, 0.0, &y0).unwrap();
    let mut y = [0.0; 2];
    rk4.interpolate(0.0, &mut y).unwrap();
    assert_eq!(y.as_slice(), y0.as_slice());
    let s1 = rk4.step(&o, 1.0).unwrap();
    let y1 = rk4.state().to_vec();
    rk4.step(&o, 1.0).unwrap();
    rk4.interpolate(s1.t_end, &mut y).unwrap();
    assert_eq!(y.as_slice(), y1.as_slice());
    rk4.interpolate(rk4.time(), &mut y).unwrap();
    assert_eq!(y.as_slice(), rk4.state());
    assert!(matches!(
        rk4.interpolate(s1.t_start, &mut y),
        Err(railwear_ode::OdeError::InterpolationOutOfRange { .. })
    ));
    assert!(matches!(
        rk4.interpolate(f64::NAN, &mut y),
        Err(railwear_ode::OdeError::InterpolationOutOfRange { .. })
    ));
}
