//! Order of convergence in fixed mode and tolerance proportionality in
//! adaptive mode, against closed-form and matrix-exponential solutions.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_implicit_euler::ImplicitEuler;
use railwear_ode::{Integrator, IntegratorCore, OdeSystem, Options};
use railwear_validation::{ForcedOscillator, TwoDofLinear, max_abs_error};

/// Integrates from `(0, y0)` to `t_end` and returns the final state.
fn final_state<S: OdeSystem>(system: &S, options: Options, y0: &[f64], t_end: f64) -> Vec<f64> {
    let mut ie = ImplicitEuler::new(options);
    ie.init(system, 0.0, y0).unwrap();
    ie.advance_to(system, t_end).unwrap();
    assert_eq!(ie.time(), t_end, "must land on t_end exactly");
    ie.state().to_vec()
}

/// Observed orders `log2(e(h) / e(h/2))` for `steps` halvings from `h0`.
fn observed_orders(mut error_at: impl FnMut(f64) -> f64, h0: f64, halvings: i32) -> Vec<f64> {
    let errors: Vec<f64> = (0..=halvings)
        .map(|k| error_at(h0 / 2f64.powi(k)))
        .collect();
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

/// ForcedOscillator (300 Hz, zeta 0.05, forced at 250 Hz) over 3 periods,
/// 0.01 s, with omega h from 0.0094 down to 0.0012 (t_end / h = 2000 ..
/// 16 000 steps, each a whole divisor of t_end). Reference: the closed form.
///
/// Tolerance 0.2 on the order (the brief's): implicit Euler's global error
/// is `C h + O(h^2)`; its amplitude error `1 - exp(-omega^2 h t / 2)` makes
/// the observed order dip below 1 at the largest h (measured 0.971, 0.985,
/// 0.993), well inside. Newton cannot pollute the orders: the problem is linear and
/// the iteration matrix exact, so each converged step is exact to round-off.
#[test]
fn fixed_order_on_forced_oscillator() {
    let o = ForcedOscillator::default();
    let t_end = 0.01;
    let exact = o.exact(t_end);
    let orders = observed_orders(
        |h| {
            let y = final_state(&o, Options::default().with_fixed_step(h), &o.y0, t_end);
            max_abs_error(&y, &exact)
        },
        5e-6,
        3,
    );
    for (k, p) in orders.iter().enumerate() {
        assert!((p - 1.0).abs() <= 0.2, "halving {k}: order {p}");
    }
}

/// TwoDofLinear (modes near 110 and 480 Hz) over 0.01 s, h from 2.5e-6
/// (omega_max h ~ 0.0075) down to 3.1e-7. Reference: nalgebra's matrix
/// exponential (1e-13 relative, far below the errors here, ~1e-2 .. 1e-3
/// of the 1e-3 m amplitude). Tolerance 0.2 as above (the h = 5e-6 halving
/// gives 0.85, outside the asymptotic regime,
/// so the range starts below it). Measured 0.961, 0.981, 0.990.
#[test]
fn fixed_order_on_two_dof_linear() {
    let s = TwoDofLinear::default();
    let t_end = 0.01;
    let exact = s.exact(t_end);
    let orders = observed_orders(
        |h| {
            let y = final_state(&s, Options::default().with_fixed_step(h), &s.y0, t_end);
            max_abs_error(&y, &exact)
        },
        2.5e-6,
        3,
    );
    for (k, p) in orders.iter().enumerate() {
        assert!((p - 1.0).abs() <= 0.2, "halving {k}: order {p}");
    }
}

/// Adaptive runs on the ForcedOscillator over 1.5 periods (5 ms) at
/// `rtol` = 1e-3 ... `rtol_min`, `atol = rtol / 10`: the error against the
/// closed form, one per tolerance.
fn adaptive_errors(rtol_min_exponent: i32) -> Vec<(f64, f64, u64)> {
    let o = ForcedOscillator::default();
    let t_end = 5e-3;
    let exact = o.exact(t_end);
    (3..=rtol_min_exponent)
        .map(|k| {
            let rtol = 10f64.powi(-k);
            let mut ie = ImplicitEuler::new(Options::default().with_tolerances(rtol, rtol / 10.0));
            ie.init(&o, 0.0, &o.y0).unwrap();
            ie.advance_to(&o, t_end).unwrap();
            (
                rtol,
                max_abs_error(ie.state(), &exact),
                ie.statistics().steps,
            )
        })
        .collect()
}

/// The global error must fall with every decade of tolerance, over the
/// brief's whole range 1e-3 .. 1e-10 (1.2 million steps at 1e-10, about
/// 0.5 s in the test profile, so no subrange is needed). A first-order
/// method with local error control has global error ~ `N rtol` with
/// `N ~ rtol^(-1/2)` steps, so each decade should divide the error by about
/// sqrt(10) = 3.16: measured errors 360, 115, 36.6, 11.6, 3.67, 1.16, 0.367,
/// 0.116 (the velocity, amplitude ~5000) at 359 .. 1 171 513 steps, ratios
/// 0.32 throughout. The assertion asks for at least a factor 2 per decade
/// (ratio <= 0.5), which leaves room for the controller's fluctuation yet
/// fails if the error stalls.
#[test]
fn adaptive_error_falls_with_tolerance() {
    check_monotone(&adaptive_errors(10));
}

fn check_monotone(runs: &[(f64, f64, u64)]) {
    for w in runs.windows(2) {
        let ((r0, e0, n0), (r1, e1, n1)) = (w[0], w[1]);
        assert!(
            e1 <= 0.5 * e0,
            "rtol {r0:e} -> {r1:e}: error {e0:e} -> {e1:e} ({n0} -> {n1} steps)"
        );
    }
}
