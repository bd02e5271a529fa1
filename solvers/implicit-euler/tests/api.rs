//! The integrator interface: naming, interpolation, restarts, re-init,
//! output times, use through `dyn Integrator`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_implicit_euler::{ImplicitEuler, NewtonOptions};
use railwear_ode::{Integrator, IntegratorCore, Landing, OdeSystem, Options, solve_at};
use railwear_validation::ForcedOscillator;

#[test]
fn names_and_modes() {
    let ie = ImplicitEuler::default();
    assert_eq!(ie.name(), "implicit-euler");
    assert!(!ie.has_dense_output());
    assert!(!ie.is_fixed_step());
    assert_eq!(ie.next_step_size(), None);
    let fixed = ImplicitEuler::new(Options::default().with_fixed_step(1e-4));
    assert!(fixed.is_fixed_step());
    assert_eq!(fixed.next_step_size(), Some(1e-4));
    let tuned =
        ImplicitEuler::default().with_newton(NewtonOptions::default().with_max_iterations(7));
    assert_eq!(tuned.newton_options().max_iterations, 7);
    assert_eq!(fixed.options().fixed_step, Some(1e-4));
}

/// Interpolation is linear between the ends of the last step: exact at the
/// ends (bitwise), the midpoint is the mean (to 1 ulp-level rounding,
/// bound 1e-15 relative).
#[test]
fn interpolation_is_linear_over_the_last_step() {
    let o = ForcedOscillator::default();
    let mut ie = ImplicitEuler::new(Options::default().with_fixed_step(1e-4));
    ie.init(&o, 0.0, &o.y0).unwrap();
    let mut y = [0.0; 2];
    // Before any step the last step is the point t0.
    ie.interpolate(0.0, &mut y).unwrap();
    assert_eq!(y, o.y0);
    ie.step(&o, 1.0).unwrap();
    let y_start = o.y0;
    let y_end = [ie.state()[0], ie.state()[1]];
    ie.interpolate(1e-4, &mut y).unwrap();
    assert_eq!(y, y_end);
    ie.interpolate(0.0, &mut y).unwrap();
    assert_eq!(y, y_start);
    ie.interpolate(0.5e-4, &mut y).unwrap();
    for i in 0..2 {
        let mean = 0.5 * (y_start[i] + y_end[i]);
        assert!((y[i] - mean).abs() <= 1e-15 * mean.abs().max(1.0));
    }
}

/// `restart` counts, forgets the step size and the Jacobian, and the
/// integration continues from the same state.
#[test]
fn restart_forgets_history() {
    let o = ForcedOscillator::default();
    let mut ie = ImplicitEuler::new(Options::default().with_tolerances(1e-5, 1e-8));
    ie.init(&o, 0.0, &o.y0).unwrap();
    ie.advance_to(&o, 1e-3).unwrap();
    assert!(ie.next_step_size().is_some());
    let before = ie.statistics();
    let state = ie.state().to_vec();
    ie.restart(&o).unwrap();
    assert_eq!(ie.state(), state.as_slice());
    assert_eq!(ie.next_step_size(), None);
    let after = ie.statistics();
    assert_eq!(after.restarts, before.restarts + 1);
    // One RHS evaluation for the fresh derivative.
    assert_eq!(after.rhs_evaluations, before.rhs_evaluations + 1);
    ie.step(&o, 1.0).unwrap();
    // The next step evaluated a new Jacobian.
    assert_eq!(
        ie.statistics().jacobian_evaluations,
        after.jacobian_evaluations + 1
    );
}

/// Re-initialising resets the statistics and keeps the stop times.
#[test]
fn reinit_resets_statistics_keeps_stop_times() {
    let o = ForcedOscillator::default();
    let mut ie = ImplicitEuler::new(Options::default().with_fixed_step(1e-4));
    ie.set_stop_times(&[5e-4]).unwrap();
    ie.init(&o, 0.0, &o.y0).unwrap();
    ie.advance_to(&o, 1e-3).unwrap();
    assert_eq!(ie.statistics().restarts, 1);
    ie.init(&o, 0.0, &o.y0).unwrap();
    assert_eq!(ie.statistics().steps, 0);
    let mut landings = Vec::new();
    while ie.time() < 1e-3 {
        landings.push(ie.step(&o, 1e-3).unwrap().landing);
    }
    assert!(landings.contains(&Landing::StopTime));
    // A zero-length step request is a no-op landing on the limit.
    let t = ie.time();
    let s = ie.step(&o, t).unwrap();
    assert_eq!((s.t_start, s.t_end, s.landing), (t, t, Landing::Limit));
}

/// Without dense output, `solve_at` lands on each output time, so the
/// outputs are the states there; the last one equals the final state.
#[test]
fn output_times_are_landed_on() {
    let o = ForcedOscillator::default();
    let mut ie = ImplicitEuler::new(Options::default().with_tolerances(1e-5, 1e-8));
    ie.init(&o, 0.0, &o.y0).unwrap();
    let times = [1e-4, 2.5e-4, 2.5e-4, 1e-3];
    let states = solve_at(&mut ie, &o, &times).unwrap();
    assert_eq!(states.len(), 4);
    assert_eq!(ie.time(), 1e-3);
    assert_eq!(states[3], ie.state());
    assert_eq!(states[1], states[2]);
}

/// Usable as a boxed trait object over `dyn OdeSystem`.
#[test]
fn works_as_dyn_integrator() {
    let o = ForcedOscillator::default();
    let system: &dyn OdeSystem = &o;
    let mut ie: Box<dyn Integrator<dyn OdeSystem>> =
        Box::new(ImplicitEuler::new(Options::default().with_fixed_step(1e-5)));
    ie.init(system, 0.0, &o.y0).unwrap();
    ie.advance_to(system, 1e-4).unwrap();
    assert_eq!(ie.statistics().steps, 10);
    assert_eq!(ie.name(), "implicit-euler");
}
