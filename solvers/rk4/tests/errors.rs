//! Failures specific to this method. The contract every integrator shares
//! (bad inputs, the error variants, stop times, the step budget, restarts)
//! is checked once over every `Method` in the workspace's
//! `tests/conformance.rs`.
// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_ode::{Integrator, IntegratorCore, OdeError, Options, RhsError};
use railwear_rk4::Rk4;
use railwear_validation::fixtures::oscillator;
use railwear_validation::{FailsAfter, Failure};

fn rk4(h: f64) -> Rk4 {
    Rk4::new(Options::default().with_fixed_step(h))
}

#[test]
fn missing_and_non_positive_fixed_step() {
    let (o, y0) = oscillator();
    assert_eq!(
        Rk4::default().init(&o, 0.0, &y0),
        Err(OdeError::MissingOption {
            method: "rk4",
            name: "fixed_step"
        })
    );
    for h in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(
            matches!(
                rk4(h).init(&o, 0.0, &y0),
                Err(OdeError::InvalidOption {
                    name: "fixed_step",
                    ..
                })
            ),
            "h = {h}"
        );
    }
}

/// A fixed-step method has no error control to shrink the step with, so a
/// failing right-hand side is an immediate error naming the start of the
/// step whose stage reached the failing region, and nothing is counted as
/// rejected. Both an explicit error and a NaN (caught by `eval_rhs`).
#[test]
fn failing_rhs_fails_at_once() {
    let (o, y0) = oscillator();
    let h = 1e-4;
    let t_bad = 2.5e-3 + 0.3e-4;
    for how in [Failure::Error, Failure::NaN] {
        let s = FailsAfter {
            inner: o,
            t_bad,
            how,
        };
        let mut r = rk4(h);
        r.init(&s, 0.0, &y0).unwrap();
        let err = r.advance_to(&s, 1.0).unwrap_err();
        let OdeError::RhsFailed { t, source } = err else {
            panic!("{how:?}: expected RhsFailed, got {err:?}");
        };
        match how {
            Failure::Error => assert!(matches!(source, RhsError::Failed(_))),
            Failure::NaN => assert_eq!(source, RhsError::NonFinite { index: 1 }),
        }
        // The first step with a stage at or after t_bad starts at 2.5e-3
        // (stages at t + h/2 = 2.55e-3 >= t_bad); rounding of the 25 sums
        // of h is far below 1e-12.
        assert!((t - 2.5e-3).abs() < 1e-12, "{how:?}: t = {t}");
        assert_eq!(r.time(), t);
        assert_eq!(r.statistics().rejected_steps, 0);
        assert_eq!(r.statistics().steps, 25);
    }
}

/// A step below the round-off of the time cannot advance it.
#[test]
fn step_below_round_off_of_time() {
    let (o, y0) = oscillator();
    let mut r = rk4(1e-20);
    r.init(&o, 1e3, &y0).unwrap();
    assert!(matches!(
        r.step(&o, 2e3),
        Err(OdeError::StepSizeTooSmall { t, h, .. }) if t == 1e3 && h == 1e-20
    ));
}
