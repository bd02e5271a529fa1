//! Stiff references of the Test Set for IVP Solvers (Mazzia, Magherini &
//! Bari, release 2.4): ROBER to t = 1e11 and VDPOL (eps = 1e-6) to t = 2 in
//! adaptive mode, and analytic against finite-difference Jacobians.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_implicit_euler::ImplicitEuler;
use railwear_ode::{AbsTol, Integrator, IntegratorCore, OdeError, OdeSystem, Options, Statistics};
use railwear_validation::{Rober, TorsionalCreep, VanDerPol, WithoutJacobian};

fn solve<S: OdeSystem>(
    system: &S,
    options: Options,
    y0: &[f64],
    t_end: f64,
) -> (Vec<f64>, Statistics) {
    let mut ie = ImplicitEuler::new(options);
    ie.init(system, 0.0, y0).unwrap();
    ie.advance_to(system, t_end).unwrap();
    assert_eq!(ie.time(), t_end);
    (ie.state().to_vec(), ie.statistics())
}

fn relative_errors(y: &[f64], reference: &[f64]) -> Vec<f64> {
    y.iter()
        .zip(reference)
        .map(|(a, b)| ((a - b) / b).abs())
        .collect()
}

/// ROBER's tolerances: rtol 1e-6 and atol 1e-14, below y1(1e11) ~ 2e-8 and
/// near y2 ~ 1e-13 (y2 is slaved to y1 on the slow manifold, so its
/// accuracy follows y1's, as the measurement shows).
fn rober_options() -> Options {
    Options::default().with_tolerances(1e-6, 1e-14)
}

/// ROBER to 1e11 against the Test Set's reference solution. Measured
/// relative errors 1.32e-3, 1.32e-3, 2.7e-11 in 23 017 steps (3 rejected,
/// 461 Jacobians, 484 factorisations, ~10 ms). A first-order method's
/// global error here is about 1.3 sqrt(rtol) (measured from rtol 1e-2 to
/// 1e-6); the bounds 3e-3 (y1, y2) and 1e-10 (y3 = 1 - y1 - y2 absorbs y1's
/// absolute error 3e-11) leave a factor of 2.3 and 3.7.
#[test]
fn rober_to_1e11() {
    let (y, stats) = solve(&Rober, rober_options(), &Rober::Y0, Rober::T_END);
    let rel = relative_errors(&y, &Rober::REFERENCE);
    assert!(rel[0] < 3e-3 && rel[1] < 3e-3, "{rel:?}");
    assert!(rel[2] < 1e-10, "{rel:?}");
    // Mass conservation: implicit Euler preserves linear invariants up to
    // Newton's convergence error (kappa = 0.1 of the tolerance per step).
    let mass: f64 = y.iter().sum();
    assert!((mass - 1.0).abs() < 1e-9, "mass {mass}");
    // The method must take stiff-sized steps: an explicit method needs
    // ~1e11 / (2 / 1e4) steps. 40 000 is 1.7x the measured 23 017.
    assert!(stats.steps < 40_000, "{stats:?}");
}

/// VDPOL (eps = 1e-6) to t = 2 at rtol = atol = 1e-6 against the Test
/// Set's reference. Measured relative errors 2.1e-3 and 4.4e-3 in 45 494
/// steps (0 rejected, 910 Jacobians, ~15 ms); bounds 5e-3 and 1e-2 leave a
/// factor 2.3 (the error scales as sqrt(rtol): 6.8e-3 / 1.4e-2 at 1e-5).
#[test]
fn vdpol_to_2() {
    let vdp = VanDerPol::default();
    let options = Options::default().with_tolerances(1e-6, 1e-6);
    let (y, stats) = solve(&vdp, options, &VanDerPol::Y0, VanDerPol::T_END);
    let rel = relative_errors(&y, &VanDerPol::REFERENCE);
    assert!(rel[0] < 5e-3 && rel[1] < 1e-2, "{rel:?}");
    // Stiff-sized steps: 80 000 is 1.8x the measured count.
    assert!(stats.steps < 80_000, "{stats:?}");
}

/// ROBER with the difference-quotient Jacobian must reach the same answer:
/// the Jacobian only steers Newton, which converges to kappa = 0.1 of the
/// tolerance either way. Measured: solutions agreeing to 8e-13 relative;
/// bound 1e-6 relative (the integration
/// tolerance), far below the 1.3e-3 error against the reference, so a
/// wrong Jacobian path would still show.
#[test]
fn rober_finite_difference_jacobian_matches_analytic() {
    let (ya, sa) = solve(&Rober, rober_options(), &Rober::Y0, Rober::T_END);
    let (yf, sf) = solve(
        &WithoutJacobian(Rober),
        rober_options(),
        &Rober::Y0,
        Rober::T_END,
    );
    for (a, f) in ya.iter().zip(&yf) {
        assert!((a - f).abs() <= 1e-6 * a.abs(), "{ya:?} vs {yf:?}");
    }
    // Differences cost n = 3 evaluations per Jacobian, none analytically.
    assert_eq!(sa.jacobian_rhs_evaluations, 0);
    assert_eq!(
        sf.jacobian_rhs_evaluations,
        3 * sf.jacobian_evaluations,
        "{sf:?}"
    );
}

/// VDPOL likewise (eps = 1e-6, strongly nonlinear). Bound 1e-5 relative, the
/// integration tolerance times 10 since the two runs may take different
/// step sequences through the fast transitions (measured difference 1e-7);
/// the error against the reference is 2e-3.
#[test]
fn vdpol_finite_difference_jacobian_matches_analytic() {
    let vdp = VanDerPol::default();
    let options = Options::default().with_tolerances(1e-6, 1e-6);
    let (ya, _) = solve(&vdp, options.clone(), &VanDerPol::Y0, VanDerPol::T_END);
    let (yf, sf) = solve(
        &WithoutJacobian(vdp),
        options,
        &VanDerPol::Y0,
        VanDerPol::T_END,
    );
    for (a, f) in ya.iter().zip(&yf) {
        assert!((a - f).abs() <= 1e-5 * a.abs(), "{ya:?} vs {yf:?}");
    }
    assert_eq!(sf.jacobian_rhs_evaluations, 2 * sf.jacobian_evaluations);
}

/// Fixed steps on the nonlinear torsion-creep model (stiffening creep
/// damping at 2 m/s): same step sequence, so the analytic and
/// difference-quotient runs differ only through Newton's stopping point,
/// at most kappa = 0.1 of the tolerance (rtol 1e-8, atol 1e-12 here) per
/// step. Bound: 1e-6 of the state's largest component over 2000 steps
/// (measured difference 1.5e-12 of it).
#[test]
fn fixed_step_finite_difference_jacobian_matches_analytic() {
    let plant = TorsionalCreep::new(2.0);
    let options = Options::default()
        .with_fixed_step(1e-5)
        .with_rtol(1e-8)
        .with_atol(AbsTol::Scalar(1e-12));
    let y0 = [1e-4, 0.0];
    let (ya, _) = solve(&plant, options.clone(), &y0, 0.02);
    let (yf, _) = solve(&WithoutJacobian(plant), options, &y0, 0.02);
    let size = ya.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (a, f) in ya.iter().zip(&yf) {
        assert!((a - f).abs() <= 1e-6 * size, "{ya:?} vs {yf:?}");
    }
}

/// The adaptive controller must place its steps better than a uniform grid
/// of the same number of steps: VDPOL (eps = 1e-6) to t = 2 at rtol = atol
/// = 1e-6, then fixed steps h = 2 / (k N), k = 1, 2, with N the adaptive
/// run's accepted steps. VDPOL's relaxation oscillation has fast jumps
/// between slow phases, so uniform steps waste work on the slow phases and
/// are too long in the jumps. Each uniform grid must lose: fail, or end at
/// least 5 times less accurate.
///
/// Measured: N = 45,489 accepted steps, the adaptive run's largest relative
/// error against the Test Set reference 4.4e-3 (first order at rtol 1e-6);
/// uniform grids of N, 2N, 4N and 8N steps all fail Newton in the jump
/// near t = 0.807 (h = 4.4e-5 down to 5.5e-6): the fixed-step simplified
/// Newton, with its Jacobian at the accepted state and a retry at the last
/// iterate, still cannot follow the jump from the previous step.
#[test]
fn adaptive_steps_beat_a_uniform_grid_of_the_same_count() {
    let vdp = VanDerPol::default();
    let options = Options::default().with_tolerances(1e-6, 1e-6);
    let (ya, sa) = solve(&vdp, options.clone(), &VanDerPol::Y0, VanDerPol::T_END);
    let n = sa.steps;
    let error = |y: &[f64]| {
        relative_errors(y, &VanDerPol::REFERENCE)
            .into_iter()
            .fold(0.0_f64, f64::max)
    };
    let e_adaptive = error(&ya);
    eprintln!("adaptive, {n} steps: error {e_adaptive:.3e}");
    assert!(e_adaptive < 1e-2, "adaptive error {e_adaptive:e}");
    for k in [1u64, 2] {
        let h = VanDerPol::T_END / (k * n) as f64;
        let mut ie = ImplicitEuler::new(options.clone().with_fixed_step(h));
        ie.init(&vdp, 0.0, &VanDerPol::Y0).unwrap();
        match ie.advance_to(&vdp, VanDerPol::T_END) {
            Ok(_) => {
                let e_uniform = error(ie.state());
                eprintln!("{k} x {n} uniform steps: error {e_uniform:.3e}");
                assert!(
                    e_uniform >= 5.0 * e_adaptive,
                    "{k} x {n} uniform steps: {e_uniform:e} against adaptive {e_adaptive:e}"
                );
            }
            Err(e) => {
                eprintln!("{k} x {n} uniform steps: {e}");
                assert!(matches!(e, OdeError::NewtonFailed { .. }), "{e}");
            }
        }
    }
}
