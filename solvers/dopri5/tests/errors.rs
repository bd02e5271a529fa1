//! Failures specific to this method. The contract every integrator shares
//! (bad inputs, the error variants, stop times, the step budget, restarts)
//! is checked once over every `Method` in the workspace's
//! `tests/conformance.rs`.

// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_dopri5::Dopri5;
use railwear_ode::{AbsTol, Integrator, IntegratorCore, OdeError, Options, RhsError};
use railwear_validation::fixtures::oscillator;
use railwear_validation::{FailsAfter, Failure};

#[test]
fn invalid_options() {
    let (o, y0) = oscillator();
    let cases: Vec<(Options, &str)> = vec![
        (Options::default().with_rtol(0.0), "rtol"),
        (Options::default().with_rtol(-1e-6), "rtol"),
        (Options::default().with_rtol(f64::NAN), "rtol"),
        (Options::default().with_tolerances(1e-6, 0.0), "atol"),
        (
            Options::default().with_atol(AbsTol::PerComponent(vec![1e-9, -1e-9])),
            "atol",
        ),
        (Options::default().with_fixed_step(0.0), "fixed_step"),
        (Options::default().with_fixed_step(-1e-4), "fixed_step"),
        (Options::default().with_initial_step(0.0), "initial_step"),
        (Options::default().with_max_step(0.0), "max_step"),
        (Options::default().with_min_step(-1.0), "min_step"),
        (
            Options::default().with_min_step(1e-3).with_max_step(1e-4),
            "min_step",
        ),
        (Options::default().with_max_steps(0), "max_steps"),
    ];
    for (options, field) in cases {
        let got = Dopri5::new(options.clone()).init(&o, 0.0, &y0);
        assert!(
            matches!(got, Err(OdeError::InvalidOption { name, .. }) if name == field),
            "{options:?}: {got:?}"
        );
    }
    assert_eq!(
        Dopri5::new(Options::default().with_atol(AbsTol::PerComponent(vec![1e-9; 3])))
            .init(&o, 0.0, &y0),
        Err(OdeError::AtolLength {
            expected: 2,
            got: 3
        })
    );
}

/// A right-hand side that fails for t >= t_bad: each failed attempt is
/// rejected and the step divided by 4, so the integration creeps up to
/// t_bad and fails once the step would fall below 16 ulp of t. The time
/// named is the time reached: before t_bad (every stage of the last
/// accepted step was before it) and within 4 x 16 ulp of it (the last
/// failing attempt had h < 4 x 16 ulp and a stage at or after t_bad).
#[test]
fn failing_rhs_is_retried_with_smaller_steps_then_fails_naming_the_time() {
    let (o, y0) = oscillator();
    let t_bad: f64 = 3.3e-3;
    let ulp = t_bad.next_up() - t_bad;
    for how in [Failure::Error, Failure::NaN] {
        let s = FailsAfter {
            inner: o,
            t_bad,
            how,
        };
        let mut dp = Dopri5::new(Options::default().with_tolerances(1e-8, 1e-10));
        dp.init(&s, 0.0, &y0).unwrap();
        let err = dp.advance_to(&s, 0.01).unwrap_err();
        let OdeError::RhsFailed { t, source } = err else {
            panic!("{how:?}: expected RhsFailed, got {err:?}");
        };
        match how {
            Failure::Error => assert!(matches!(source, RhsError::Failed(_))),
            Failure::NaN => assert_eq!(source, RhsError::NonFinite { index: 1 }),
        }
        assert_eq!(t, dp.time());
        assert!(t < t_bad && t_bad - t <= 64.0 * ulp, "{how:?}: t = {t}");
        let st = dp.statistics();
        eprintln!(
            "dopri5 failing rhs ({how:?}): reached t = {t:e}, t_bad - t = {:.1} ulp, {st:?}",
            (t_bad - t) / ulp
        );
        // From a step of ~1e-5 down to 16 ulp (~7e-18) is about 30
        // divisions by 4; at least that many rejections.
        assert!(st.rejected_steps >= 25, "{st:?}");
    }
}

/// In fixed-step mode there is nothing to retry with: the failure is
/// immediate and nothing is rejected.
#[test]
fn failing_rhs_in_fixed_step_mode_fails_at_once() {
    let (o, y0) = oscillator();
    let s = FailsAfter {
        inner: o,
        t_bad: 2.55e-3,
        how: Failure::Error,
    };
    let mut dp = Dopri5::new(Options::default().with_fixed_step(1e-4));
    dp.init(&s, 0.0, &y0).unwrap();
    let err = dp.advance_to(&s, 0.01).unwrap_err();
    assert!(
        matches!(err, OdeError::RhsFailed { t, .. } if (t - 2.5e-3).abs() < 1e-12),
        "{err:?}"
    );
    assert_eq!(dp.statistics().rejected_steps, 0);
}

/// A minimum step above what the tolerance needs: error control asks for
/// less and the integration fails with the step it wanted and the minimum.
#[test]
fn error_control_below_min_step() {
    let (o, y0) = oscillator();
    let mut dp = Dopri5::new(
        Options::default()
            .with_tolerances(1e-10, 1e-12)
            .with_min_step(1e-4),
    );
    dp.init(&o, 0.0, &y0).unwrap();
    let err = dp.advance_to(&o, 0.02).unwrap_err();
    assert!(
        matches!(err, OdeError::StepSizeTooSmall { t, h, h_min } if h < h_min && h_min == 1e-4 && t == dp.time()),
        "{err:?}"
    );
}
