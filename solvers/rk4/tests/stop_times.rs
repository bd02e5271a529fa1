//! Stop times: exact landing, the left branch at the landing stage, and the
//! restart on the right branch, on a problem whose forcing jumps.
// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_ode::{Integrator, IntegratorCore, Landing, Options};
use railwear_rk4::Rk4;
use railwear_validation::fixtures::{BREAKS, T_END, piecewise};
use railwear_validation::{amplitudes, relative_error, slope};

/// Integrates the piecewise problem to T_END with step `h`, optionally with
/// the breaks as stop times; returns the times landed on as stop times, the
/// largest error relative to the amplitudes at the step ends, and the same
/// at the midpoints of the steps that end on a stop time (interpolated).
fn run(h: f64, with_stops: bool) -> (Vec<f64>, f64, f64) {
    let (p, y0) = piecewise();
    let exact = |t: f64| p.exact(0.0, &y0, t);
    let amplitude = amplitudes(&exact, T_END);
    let mut rk4 = Rk4::new(Options::default().with_fixed_step(h));
    if with_stops {
        rk4.set_stop_times(p.breaks()).unwrap();
    }
    rk4.init(&p, 0.0, &y0).unwrap();
    let (mut landed, mut worst, mut worst_mid) = (Vec::new(), 0.0f64, 0.0f64);
    let mut y = vec![0.0; 4];
    while rk4.time() < T_END {
        let step = rk4.step(&p, T_END).unwrap();
        worst = worst.max(relative_error(rk4.state(), &exact(step.t_end), &amplitude));
        if step.landing == Landing::StopTime {
            landed.push(step.t_end);
            let t_mid = 0.5 * (step.t_start + step.t_end);
            rk4.interpolate(t_mid, &mut y).unwrap();
            worst_mid = worst_mid.max(relative_error(&y, &exact(t_mid), &amplitude));
        }
    }
    assert_eq!(rk4.time(), T_END);
    (landed, worst, worst_mid)
}

/// Every break is landed on bitwise, in order, and the trajectory matches
/// the exact solution (matrix exponential per piece). Bound 2e-6 relative:
/// RK4's error on the same matrix without forcing is about 7e-7 relative at
/// h = 2e-5 (the convergence test's measurements at h = 1.8e-5 and 2.5e-5,
/// interpolated at order 4); honoured breaks add no error of their own, and
/// the factor 3 covers the forcing's different response. A wrong branch at a
/// break adds about h * 100 m/s^2 / 6 = 3e-4 m/s, 1e-4 relative.
#[test]
fn lands_on_every_break_bitwise_and_matches_exact() {
    let (landed, worst, worst_mid) = run(2e-5, true);
    assert_eq!(landed, BREAKS.to_vec());
    eprintln!(
        "rk4 piecewise h = 2e-5: step-end error {worst:.3e}, mid-step before breaks {worst_mid:.3e}"
    );
    assert!(worst < 2e-6, "relative error {worst}");
    // The interpolant over a step ending on a break uses the left-branch
    // slope there; the right one would be off by h * jump / 8 ~ 1e-4
    // relative. Same bound as the step ends (the Hermite error is O(h^4) too).
    assert!(worst_mid < 2e-6, "relative error mid-step {worst_mid}");
}

/// The order stays 4 across breaks that are off the step grid. Evaluating
/// the landing stage on the wrong branch, or restarting on the wrong one,
/// makes an O(h) error at each break and the observed order drops to about
/// 1; within 0.2 of 4 as in the smooth convergence test.
#[test]
fn order_four_is_kept_across_breaks() {
    let (mut log_h, mut log_e) = (Vec::new(), Vec::new());
    for n in [200usize, 280, 400, 560, 800, 1120, 1600] {
        let h = T_END / n as f64;
        let (landed, worst, _) = run(h, true);
        assert_eq!(landed.len(), BREAKS.len());
        log_h.push(h.ln());
        log_e.push(worst.ln());
    }
    let p = slope(&log_h, &log_e);
    eprintln!("rk4 observed order across breaks: {p:.3}");
    assert!((p - 4.0).abs() < 0.2, "observed order {p}");
}

/// The problem really is sensitive to the breaks: stepping over them
/// without stop times costs at least a factor 100 in accuracy at h = 2e-5
/// (measured: a factor of about 1e3; an O(h) error against O(h^4)).
#[test]
fn stepping_over_breaks_without_stop_times_is_much_worse() {
    let (landed, with_stops, _) = run(2e-5, true);
    let (none, without, _) = run(2e-5, false);
    assert_eq!(landed.len(), BREAKS.len());
    assert!(none.is_empty());
    eprintln!(
        "rk4 piecewise h = 2e-5: error {with_stops:.3e} with stop times, {without:.3e} without"
    );
    assert!(without > 100.0 * with_stops, "{without} vs {with_stops}");
}

/// Stop times before the initial time, or at it, are ignored; a stop time
/// equal to the limit is reported as a stop time.
#[test]
fn stop_times_at_or_before_start_are_ignored_and_limit_stop_is_a_stop() {
    let (p, y0) = piecewise();
    let mut rk4 = Rk4::new(Options::default().with_fixed_step(1e-3));
    rk4.set_stop_times(&[-1.0, 0.0, 0.0025]).unwrap();
    rk4.init(&p, 0.0, &y0).unwrap();
    let s1 = rk4.step(&p, 0.0025).unwrap();
    assert_eq!((s1.t_end, s1.landing), (1e-3, Landing::Interior));
    rk4.step(&p, 0.0025).unwrap();
    let s3 = rk4.step(&p, 0.0025).unwrap();
    assert_eq!((s3.t_end, s3.landing), (0.0025, Landing::StopTime));
    let s4 = rk4.step(&p, 0.0031).unwrap();
    assert_eq!((s4.t_end, s4.landing), (0.0031, Landing::Limit));
    assert_eq!(rk4.statistics().restarts, 1);
}
