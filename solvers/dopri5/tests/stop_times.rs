//! Stop times: exact landing, the left branch at stages 6 and 7 of a step
//! landing on a stop time, and the restart on the right branch, on a problem
//! whose forcing jumps.

// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{BREAKS, T_END, amplitudes, piecewise, relative_error, slope};
use railwear_dopri5::Dopri5;
use railwear_ode::{Integrator, IntegratorCore, Landing, Options, Statistics};

/// What a run over the piecewise problem to T_END produced.
struct Run {
    /// Times landed on as stop times.
    landed: Vec<f64>,
    /// Largest error relative to the amplitudes at the step ends.
    at_ends: f64,
    /// The same for the dense output at 9 interior points of the steps
    /// that end on a stop time.
    dense_before_breaks: f64,
    stats: Statistics,
}

fn run(options: Options, with_stops: bool) -> Run {
    let (p, y0) = piecewise();
    let exact = |t: f64| p.exact(0.0, &y0, t);
    let amplitude = amplitudes(&exact, T_END);
    let mut dp = Dopri5::new(options);
    if with_stops {
        dp.set_stop_times(p.breaks()).unwrap();
    }
    dp.init(&p, 0.0, &y0).unwrap();
    let (mut landed, mut at_ends, mut dense) = (Vec::new(), 0.0f64, 0.0f64);
    let mut y = vec![0.0; 4];
    while dp.time() < T_END {
        let step = dp.step(&p, T_END).unwrap();
        at_ends = at_ends.max(relative_error(dp.state(), &exact(step.t_end), &amplitude));
        if step.landing == Landing::StopTime {
            landed.push(step.t_end);
            for j in 1..=9 {
                let t = step.t_start + f64::from(j) / 10.0 * (step.t_end - step.t_start);
                dp.interpolate(t, &mut y).unwrap();
                dense = dense.max(relative_error(&y, &exact(t), &amplitude));
            }
        }
    }
    assert_eq!(dp.time(), T_END);
    Run {
        landed,
        at_ends,
        dense_before_breaks: dense,
        stats: dp.statistics(),
    }
}

/// Every break is landed on bitwise, in order; the trajectory and the dense
/// output over the steps ending on a break match the exact solution (matrix
/// exponential per piece) to 3 rtol, the bound of the smooth tolerance
/// sweep (`tolerance.rs`): honoured breaks add no error of their own. The
/// dense output there uses the left-branch k7; the right one would put an
/// error of about h * jump / 10 into it.
#[test]
fn lands_on_every_break_bitwise_and_matches_exact() {
    for rtol in [1e-6, 1e-9] {
        let r = run(Options::default().with_tolerances(rtol, rtol * 1e-6), true);
        assert_eq!(r.landed, BREAKS.to_vec());
        eprintln!(
            "dopri5 piecewise rtol {rtol:.0e}: error {:.3} rtol, dense before breaks {:.3} rtol, {:?}",
            r.at_ends / rtol,
            r.dense_before_breaks / rtol,
            r.stats
        );
        assert!(r.at_ends < 3.0 * rtol, "error {}", r.at_ends);
        assert!(
            r.dense_before_breaks < 3.0 * rtol,
            "dense {}",
            r.dense_before_breaks
        );
        assert_eq!(r.stats.restarts, BREAKS.len() as u64);
    }
}

/// With fixed steps (no error control to hide a fault behind smaller
/// steps) the order stays 5 across breaks off the step grid. Evaluating
/// stages 6 and 7 on the wrong branch, or restarting on the wrong one,
/// makes an O(h) error at each break and the observed order drops to about
/// 1. Within 0.2 of 5, as in the smooth order test.
#[test]
fn order_five_is_kept_across_breaks() {
    let (mut log_h, mut log_e) = (Vec::new(), Vec::new());
    for n in [200usize, 280, 400, 560, 800, 1120, 1600] {
        let h = T_END / n as f64;
        let r = run(Options::default().with_fixed_step(h), true);
        assert_eq!(r.landed.len(), BREAKS.len());
        log_h.push(h.ln());
        log_e.push(r.at_ends.ln());
    }
    let p = slope(&log_h, &log_e);
    eprintln!("dopri5 observed order across breaks (fixed steps): {p:.3}");
    assert!((p - 5.0).abs() < 0.2, "observed order {p}");
}

/// Without stop times the controller has to find each jump by rejecting
/// steps: at rtol 1e-8 that costs more rejected steps and more evaluations
/// than landing on the breaks does (measured counts in the output).
#[test]
fn stop_times_save_the_work_of_finding_the_jumps() {
    let options = Options::default().with_tolerances(1e-8, 1e-14);
    let with = run(options.clone(), true);
    let without = run(options, false);
    eprintln!(
        "dopri5 piecewise rtol 1e-8: with stop times {:?}",
        with.stats
    );
    eprintln!("dopri5 piecewise rtol 1e-8: without {:?}", without.stats);
    assert!(without.landed.is_empty());
    assert!(without.stats.rejected_steps > with.stats.rejected_steps);
    assert!(without.stats.rhs_evaluations > with.stats.rhs_evaluations);
}

/// A step shortened to land on a nearby limit does not shrink the
/// step-size guess: after landing 1/100 of the guess ahead, the guess is
/// what it was.
#[test]
fn landing_short_keeps_the_step_size_guess() {
    let (p, y0) = piecewise();
    let mut dp = Dopri5::new(Options::default().with_tolerances(1e-8, 1e-14));
    dp.init(&p, 0.0, &y0).unwrap();
    for _ in 0..10 {
        dp.step(&p, 1.0).unwrap();
    }
    let guess = dp.step_size_guess().unwrap();
    let target = dp.time() + guess / 100.0;
    let s = dp.step(&p, target).unwrap();
    assert_eq!((s.t_end, s.landing), (target, Landing::Limit));
    assert_eq!(dp.step_size_guess(), Some(guess));
}
