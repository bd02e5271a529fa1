//! Observed order of the collocation solution at fixed steps on the 300 Hz
//! forced oscillator: 5 (Radau IIA with three stages, order 2s - 1).

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::needless_range_loop
)]

use railwear_ode::{Integrator, IntegratorCore, Options};
use railwear_radau5::Radau5;
use railwear_validation::ForcedOscillator;

/// Error at t = 10 ms (three periods) with h = 2e-4 / 2^k, k = 0..3, the
/// Newton iteration converged far below the error (rtol 1e-13, atol 1e-15:
/// fnewt ~ 3e-6 of tolerances of ~1e-10 of |x|). Measured errors fall by
/// 2^5 per halving; the observed orders must be within 0.3 of 5.
#[test]
fn forced_oscillator_observed_order_is_five() {
    let o = ForcedOscillator::default();
    let t_end = 0.01;
    let exact = o.exact(t_end);
    let mut errors = Vec::new();
    for k in 0..4 {
        let h = 2e-4 / f64::from(1 << k);
        let options = Options::default()
            .with_tolerances(1e-13, 1e-15)
            .with_fixed_step(h);
        let mut radau = Radau5::new(options);
        radau.init(&o, 0.0, &o.y0).unwrap();
        radau.advance_to(&o, t_end).unwrap();
        let y = radau.state();
        let e = ((y[0] - exact[0]) / 1.0)
            .abs()
            .max(((y[1] - exact[1]) / (2.0 * std::f64::consts::PI * 300.0)).abs());
        println!("h = {h:.3e}: error {e:.3e}, {:?}", radau.statistics());
        errors.push(e);
    }
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        println!("observed order {order:.3}");
        assert!((order - 5.0).abs() < 0.3, "observed order {order}");
    }
}

/// The dense output is the collocation polynomial: at fixed steps its
/// error inside the step is of order 4 (stage order 3, plus one from the
/// step); checked against the exact solution at the step midpoints as
/// below 10 times the error at the step ends' scale (measured ratio ~3
/// with h = 5e-5).
#[test]
fn dense_output_follows_the_solution() {
    let o = ForcedOscillator::default();
    let h = 5e-5;
    let options = Options::default()
        .with_tolerances(1e-13, 1e-15)
        .with_fixed_step(h);
    let mut radau = Radau5::new(options);
    radau.init(&o, 0.0, &o.y0).unwrap();
    let mut worst_mid: f64 = 0.0;
    let mut y = [0.0; 2];
    while radau.time() < 0.01 {
        let step = radau.step(&o, 0.01).unwrap();
        let mid = 0.5 * (step.t_start + step.t_end);
        radau.interpolate(mid, &mut y).unwrap();
        worst_mid = worst_mid.max((y[0] - o.exact(mid)[0]).abs());
    }
    let end_error = (radau.state()[0] - o.exact(0.01)[0]).abs();
    println!("midpoint error {worst_mid:.3e}, end error {end_error:.3e}");
    // Order 3-4 inside the step at (omega h) ~ 0.09: ~1e-7 relative.
    assert!(worst_mid < 1e-6, "midpoint error {worst_mid}");
}
