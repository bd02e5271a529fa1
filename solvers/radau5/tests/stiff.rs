//! The stiff Test Set problems (ROBER, VDPOL) at rtol 1e-6 and 1e-8 against
//! the Test Set references, to at least the accuracy CVODE reaches there,
//! and the work counters pinned.
//!
//! CVODE's figures (solvers/cvode/tests/accuracy.rs, SUNDIALS 6.4.1, same
//! tolerances): ROBER worst relative error 1.2e-7 at rtol 1e-8 (2273
//! steps), VDPOL 6.9e-7 at rtol 1e-8 (3086 steps).

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::needless_range_loop
)]

use railwear_ode::{AbsTol, Integrator, IntegratorCore, OdeSystem, Options, Statistics};
use railwear_radau5::Radau5;
use railwear_validation::{Rober, VanDerPol};

fn worst_relative_error(y: &[f64], reference: &[f64]) -> f64 {
    y.iter()
        .zip(reference)
        .map(|(a, b)| ((a - b) / b).abs())
        .fold(0.0, f64::max)
}

fn run<S: OdeSystem>(
    system: &S,
    options: Options,
    y0: &[f64],
    t_end: f64,
) -> (Vec<f64>, Statistics) {
    let mut radau = Radau5::new(options);
    radau.init(system, 0.0, y0).unwrap();
    radau.advance_to(system, t_end).unwrap();
    assert_eq!(radau.time(), t_end, "advance_to lands on t_end exactly");
    (radau.state().to_vec(), radau.statistics())
}

fn rober_options(rtol: f64) -> Options {
    // Absolute tolerances far below the final values (y1 ~ 2e-8, y2 ~
    // 8e-14), as in CVODE's test, so that they do not limit the accuracy.
    let atol = [1e-8 * rtol, 1e-14 * rtol, 1e-8 * rtol];
    Options::default()
        .with_rtol(rtol)
        .with_atol(AbsTol::PerComponent(atol.to_vec()))
}

/// ROBER to t = 1e11. Measured worst relative errors: 1.35e-8 at rtol 1e-6
/// (309 steps), 1.93e-10 at rtol 1e-8 (634 steps; CVODE 1.2e-7 in 2273).
/// Bounds: 5e-8 and 1e-9 (factor ~4-5), and at rtol 1e-8 below CVODE's
/// 1.2e-7. Mass y1 + y2 + y3 = 1 is a linear invariant that collocation
/// keeps up to the Newton tolerance (measured 1e-14).
#[test]
fn rober_reaches_cvode_accuracy() {
    for (rtol, bound) in [(1e-6, 5e-8), (1e-8, 1e-9)] {
        let (y, stats) = run(&Rober, rober_options(rtol), &Rober::Y0, Rober::T_END);
        let worst = worst_relative_error(&y, &Rober::REFERENCE);
        println!("ROBER rtol {rtol:.0e}: worst relative error {worst:.3e}, {stats:?}");
        assert!(worst < bound, "rtol {rtol:e}: {worst:e}");
        let mass: f64 = y.iter().sum();
        assert!((mass - 1.0).abs() < 1e-12, "mass {mass}");
    }
}

/// VDPOL (eps = 1e-6) to t = 2, atol = rtol. Measured worst relative
/// errors: 3.7e-7 at rtol 1e-6 (485 steps), 2.1e-9 at rtol 1e-8 (1044
/// steps; CVODE 6.9e-7 in 3086). Bounds: 1.5e-6 and 1e-8 (factor ~4-5).
#[test]
fn vdpol_reaches_cvode_accuracy() {
    let v = VanDerPol::default();
    for (rtol, bound) in [(1e-6, 1.5e-6), (1e-8, 1e-8)] {
        let options = Options::default().with_tolerances(rtol, rtol);
        let (y, stats) = run(&v, options, &VanDerPol::Y0, VanDerPol::T_END);
        let worst = worst_relative_error(&y, &VanDerPol::REFERENCE);
        println!("VDPOL rtol {rtol:.0e}: worst relative error {worst:.3e}, {stats:?}");
        assert!(worst < bound, "rtol {rtol:e}: {worst:e}");
    }
}

/// The work of the two rtol-1e-8 runs, pinned: a change to the controller,
/// the Newton iteration or the reuse rules shows up here first. Measured on
/// x86-64 when written; the run is deterministic (no threads, no clocks).
#[test]
fn test_set_work_counters_are_pinned() {
    let (_, rober) = run(&Rober, rober_options(1e-8), &Rober::Y0, Rober::T_END);
    let v = VanDerPol::default();
    let options = Options::default().with_tolerances(1e-8, 1e-8);
    let (_, vdpol) = run(&v, options, &VanDerPol::Y0, VanDerPol::T_END);
    let key = |s: &Statistics| {
        [
            s.steps,
            s.rejected_steps,
            s.rhs_evaluations,
            s.jacobian_evaluations,
            s.lu_factorisations,
            s.linear_solves,
            s.newton_iterations,
        ]
    };
    println!("ROBER {:?}\nVDPOL {:?}", key(&rober), key(&vdpol));
    assert_eq!(key(&rober), [634, 2, 4734, 383, 411, 2002, 1366]);
    assert_eq!(key(&vdpol), [1044, 9, 8244, 479, 846, 3453, 2399]);
    // Three stage evaluations per Newton iteration, one per accepted step
    // (f at the new point), one at init, one for the starting step, and
    // one per extra error estimate on a rejected or first step.
    for s in [&rober, &vdpol] {
        let base = 3 * s.newton_iterations + s.steps + 2;
        assert!(s.rhs_evaluations >= base && s.rhs_evaluations <= base + s.rejected_steps + 1);
    }
}
