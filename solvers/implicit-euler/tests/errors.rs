//! Failures specific to this method. The contract every integrator shares
//! (bad inputs, the error variants, stop times, the step budget, restarts)
//! is checked once over every `Method` in the workspace's
//! `tests/conformance.rs`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_implicit_euler::{ImplicitEuler, NewtonOptions};
use railwear_ode::{Integrator, IntegratorCore, OdeError, OdeSystem, Options, RhsError};
use railwear_validation::ForcedOscillator;

/// `y' = lambda y`, optionally failing (or returning NaN) for `t` in
/// `[bad_from, bad_to)`, optionally with a deliberately wrong Jacobian.
#[derive(Clone, Copy)]
struct Scalar {
    lambda: f64,
    bad: Option<(f64, f64, Bad)>,
    /// Reported Jacobian; `None` reports the true one.
    fake_jacobian: Option<f64>,
}

#[derive(Clone, Copy)]
enum Bad {
    Error,
    Nan,
}

impl Scalar {
    fn new(lambda: f64) -> Self {
        Self {
            lambda,
            bad: None,
            fake_jacobian: None,
        }
    }
}

impl OdeSystem for Scalar {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        if let Some((from, to, kind)) = self.bad
            && t >= from
            && t < to
        {
            match kind {
                Bad::Error => return Err(RhsError::Failed("in the bad region".into())),
                Bad::Nan => {
                    dydt[0] = f64::NAN;
                    return Ok(());
                }
            }
        }
        dydt[0] = self.lambda * y[0];
        Ok(())
    }
    fn has_jacobian(&self) -> bool {
        true
    }
    fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut [f64]) -> Result<(), RhsError> {
        jac[0] = self.fake_jacobian.unwrap_or(self.lambda);
        Ok(())
    }
}

fn init_error(options: Options, y0: &[f64]) -> OdeError {
    let mut ie = ImplicitEuler::new(options);
    ie.init(&ForcedOscillator::default(), 0.0, y0).unwrap_err()
}

#[test]
fn non_positive_fixed_step() {
    for h in [0.0, -1e-3, f64::NAN] {
        assert!(
            matches!(
                init_error(Options::default().with_fixed_step(h), &[1.0, 0.0]),
                OdeError::InvalidOption {
                    name: "fixed_step",
                    ..
                }
            ),
            "h = {h}"
        );
    }
}

#[test]
fn bad_newton_options() {
    let o = ForcedOscillator::default();
    let mut ie =
        ImplicitEuler::default().with_newton(NewtonOptions::default().with_max_iterations(0));
    assert!(matches!(
        ie.init(&o, 0.0, &o.y0),
        Err(OdeError::InvalidOption {
            name: "newton.max_iterations",
            ..
        })
    ));
    // A failed init leaves the integrator uninitialised.
    assert_eq!(ie.step(&o, 1.0), Err(OdeError::NotInitialised));
}

/// The right-hand side fails on `[0.5, 0.6)`: the adaptive integrator
/// shrinks its step (factor 4 each time) towards 0.5 and gives up when the
/// step falls below round-off, naming a time just before 0.5. Bound on the
/// gap: 1e-12, generous against the round-off floor 4 eps t ~ 4e-16 where
/// the shrinking stops (measured gap 3.3e-16, after 59 rejected attempts).
#[test]
fn adaptive_rhs_failure_names_the_time() {
    for kind in [Bad::Error, Bad::Nan] {
        let system = Scalar {
            bad: Some((0.5, 0.6, kind)),
            ..Scalar::new(-1.0)
        };
        let mut ie = ImplicitEuler::new(Options::default().with_tolerances(1e-6, 1e-9));
        ie.init(&system, 0.0, &[1.0]).unwrap();
        match ie.advance_to(&system, 1.0) {
            Err(OdeError::RhsFailed { t, source }) => {
                assert!(t < 0.5 && 0.5 - t < 1e-12, "t = {t}");
                assert_eq!(t, ie.time());
                match kind {
                    Bad::Error => assert!(matches!(source, RhsError::Failed(_))),
                    Bad::Nan => assert_eq!(source, RhsError::NonFinite { index: 0 }),
                }
            }
            other => panic!("{other:?}"),
        }
        assert!(ie.statistics().rejected_steps > 10);
    }
}

/// Fixed mode fails at once, at the start of the step that would evaluate
/// inside the bad region, with one rejected step.
#[test]
fn fixed_rhs_failure_fails_at_once() {
    let system = Scalar {
        bad: Some((0.5, 0.6, Bad::Error)),
        ..Scalar::new(-1.0)
    };
    let h = 0.03;
    let mut ie = ImplicitEuler::new(Options::default().with_fixed_step(h));
    ie.init(&system, 0.0, &[1.0]).unwrap();
    match ie.advance_to(&system, 1.0) {
        Err(OdeError::RhsFailed { t, .. }) => {
            assert!(t < 0.5 && t + h >= 0.5, "t = {t}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(ie.statistics().rejected_steps, 1);
}

/// `y' = -100 y` with h = 0.1 and a reported Jacobian of 0: simplified
/// Newton becomes the fixed-point iteration `y <- y_n + h f(y)`, which
/// diverges (|h lambda| = 10). Refreshing the Jacobian cannot help (it is
/// wrong by construction): the retry with one at the last (finite) iterate
/// fails too (2 Newton failures), so fixed mode fails with NewtonFailed at
/// t = 0.
#[test]
fn fixed_newton_failure() {
    let system = Scalar {
        fake_jacobian: Some(0.0),
        ..Scalar::new(-100.0)
    };
    let mut ie = ImplicitEuler::new(Options::default().with_fixed_step(0.1));
    ie.init(&system, 0.0, &[1.0]).unwrap();
    assert_eq!(
        ie.advance_to(&system, 1.0),
        Err(OdeError::NewtonFailed { t: 0.0, h: 0.1 })
    );
    assert_eq!(ie.statistics().newton_failures, 2);
}

/// The same system in adaptive mode from h = 0.1: each Newton failure
/// quarters the step until `|h lambda| < 1` lets the fixed-point iteration
/// converge, and the integration reaches t = 1 with the decay
/// `exp(-100)` ~ 0 resolved to the absolute tolerance (1e-9; measured
/// -2.8e-11; asserted at 1e-8). The controller keeps probing larger steps,
/// so failures recur (measured 192 in 6617 steps).
#[test]
fn adaptive_recovers_from_newton_failure() {
    let system = Scalar {
        fake_jacobian: Some(0.0),
        ..Scalar::new(-100.0)
    };
    let mut ie = ImplicitEuler::new(
        Options::default()
            .with_tolerances(1e-6, 1e-9)
            .with_initial_step(0.1),
    );
    ie.init(&system, 0.0, &[1.0]).unwrap();
    ie.advance_to(&system, 1.0).unwrap();
    assert!(ie.state()[0].abs() < 1e-8, "{:?}", ie.state());
    assert!(ie.statistics().newton_failures >= 2);
}

/// `y' = y` with h = 1: `I - h J = 0`. Fixed mode: SingularMatrix at t = 0;
/// adaptive mode from h = 1 quarters the step and carries on.
#[test]
fn singular_iteration_matrix() {
    let system = Scalar::new(1.0);
    let mut ie = ImplicitEuler::new(Options::default().with_fixed_step(1.0));
    ie.init(&system, 0.0, &[1.0]).unwrap();
    assert_eq!(
        ie.advance_to(&system, 2.0),
        Err(OdeError::SingularMatrix { t: 0.0 })
    );

    let mut ie = ImplicitEuler::new(
        Options::default()
            .with_tolerances(1e-3, 1e-6)
            .with_initial_step(1.0),
    );
    ie.init(&system, 0.0, &[1.0]).unwrap();
    ie.advance_to(&system, 2.0).unwrap();
    assert!(ie.statistics().rejected_steps >= 1);
    // e^2 to the first-order accuracy of rtol 1e-3: measured 4.2 % high
    // (global error ~ sqrt(rtol) times the growth), bound 10 %.
    assert!((ie.state()[0] / 2f64.exp() - 1.0).abs() < 0.1);
}

/// min_step above what the tolerance needs: the error test cannot be met.
#[test]
fn step_size_too_small() {
    let o = ForcedOscillator::default();
    let mut ie = ImplicitEuler::new(
        Options::default()
            .with_tolerances(1e-8, 1e-10)
            .with_min_step(1e-3),
    );
    ie.init(&o, 0.0, &o.y0).unwrap();
    match ie.advance_to(&o, 1.0) {
        Err(OdeError::StepSizeTooSmall { t: 0.0, h, h_min }) => {
            assert_eq!(h_min, 1e-3);
            assert!(h < 1e-3);
        }
        other => panic!("{other:?}"),
    }
}
