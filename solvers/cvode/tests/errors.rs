//! Failures specific to this method. The contract every integrator shares
//! (bad inputs, the error variants, stop times, the step budget, restarts)
//! is checked once over every `Method` in the workspace's
//! `tests/conformance.rs`.

use std::cell::Cell;

use railwear_cvode::{Cvode, CvodeSettings};
use railwear_ode::{AbsTol, Integrator, IntegratorCore, OdeError, OdeSystem, Options, RhsError};
use railwear_validation::{ForcedOscillator, VanDerPol};

/// y' = -y, failing (in the way `mode` says) for t > `from`.
struct Faulty {
    from: f64,
    mode: Mode,
}

#[derive(Clone, Copy)]
enum Mode {
    Error,
    NaN,
    Panic,
    JacobianError,
    JacobianPanic,
}

#[expect(clippy::panic, reason = "the panicking system under test")]
impl OdeSystem for Faulty {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        dydt[0] = -y[0];
        if t > self.from {
            match self.mode {
                Mode::Error => return Err(RhsError::Failed(format!("undefined at t = {t}"))),
                Mode::NaN => dydt[0] = f64::NAN,
                Mode::Panic => panic!("boom at t = {t}"),
                Mode::JacobianError | Mode::JacobianPanic => {}
            }
        }
        Ok(())
    }
    fn has_jacobian(&self) -> bool {
        true
    }
    fn jacobian(&self, t: f64, _y: &[f64], jac: &mut [f64]) -> Result<(), RhsError> {
        jac[0] = -1.0;
        if t > self.from {
            match self.mode {
                Mode::JacobianError => return Err(RhsError::Failed("no Jacobian here".into())),
                Mode::JacobianPanic => panic!("jacobian boom"),
                _ => {}
            }
        }
        Ok(())
    }
}

/// Runs `Faulty` from t = 0 towards t = 2 and returns the error.
fn fail(mode: Mode, from: f64) -> (OdeError, Cvode) {
    let system = Faulty { from, mode };
    let mut cvode = Cvode::new(Options::default().with_tolerances(1e-8, 1e-10));
    let outcome = cvode
        .init(&system, 0.0, &[1.0])
        .and_then(|()| cvode.advance_to(&system, 2.0));
    match outcome {
        Err(e) => (e, cvode),
        Ok(()) => (OdeError::Unavailable("no error"), cvode),
    }
}

#[test]
fn bad_tolerances_and_settings() {
    let o = ForcedOscillator::default();
    let cases = [
        (Options::default().with_rtol(0.0), "rtol"),
        (Options::default().with_rtol(f64::NAN), "rtol"),
        (Options::default().with_atol(AbsTol::Scalar(-1e-9)), "atol"),
        (
            Options::default().with_atol(AbsTol::PerComponent(vec![1e-9, 0.0])),
            "atol",
        ),
        (Options::default().with_max_step(-1.0), "max_step"),
        (Options::default().with_initial_step(0.0), "initial_step"),
        (Options::default().with_max_steps(0), "max_steps"),
    ];
    for (options, field) in cases {
        let mut cvode = Cvode::new(options);
        match cvode.init(&o, 0.0, &o.y0) {
            Err(OdeError::InvalidOption { name, .. }) => assert_eq!(name, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    let mut cvode = Cvode::new(Options::default().with_atol(AbsTol::PerComponent(vec![1e-9])));
    assert_eq!(
        cvode.init(&o, 0.0, &o.y0),
        Err(OdeError::AtolLength {
            expected: 2,
            got: 1
        })
    );
    let mut cvode = Cvode::with_settings(
        Options::default(),
        CvodeSettings::default().with_max_order(6),
    );
    assert!(matches!(
        cvode.init(&o, 0.0, &o.y0),
        Err(OdeError::InvalidOption { name: "max_order", value, .. }) if value == 6.0
    ));
}

/// A right-hand side that returns an error for t > 0.5: CVODE retries with
/// smaller steps (recoverable) and creeps up to 0.5 until its step no
/// longer moves the time (t + h == t), which is reported with the
/// system's error and the time reached (0.5 to round-off; bound 1e-9).
#[test]
fn rhs_error_in_a_region() {
    let (err, cvode) = fail(Mode::Error, 0.5);
    println!("{err}; CVODE said: {:?}", cvode.last_message());
    match err {
        OdeError::RhsFailed {
            t,
            source: RhsError::Failed(text),
        } => {
            assert!((0.5 - 1e-9..=0.5).contains(&t), "t = {t}");
            assert!(text.starts_with("undefined at t = 0.5"), "{text}");
        }
        other => panic!("{other:?}"),
    }
    assert!(cvode.statistics().rejected_steps > 0, "CVODE retried");
}

/// NaN in the derivative is caught on every component and treated like an
/// error: retried, then reported as non-finite (at 0.5, bound as above).
#[test]
fn rhs_nan_in_a_region() {
    let (err, _) = fail(Mode::NaN, 0.5);
    match err {
        OdeError::RhsFailed {
            t,
            source: RhsError::NonFinite { index: 0 },
        } => assert!((0.5 - 1e-9..=0.5).contains(&t), "t = {t}"),
        other => panic!("{other:?}"),
    }
}

/// A panic in the right-hand side is caught at the FFI boundary (a panic
/// across `extern "C"` would abort the test process), reported as a
/// failure that says it was a panic, and the integrator stays usable. A
/// panic is unrecoverable at once, so the time named is the last one CVODE
/// reached, within a few steps (h ~ 2e-2 here) before 0.5: bound 0.1.
#[test]
fn panicking_rhs_does_not_abort() {
    let (err, mut cvode) = fail(Mode::Panic, 0.5);
    match err {
        OdeError::RhsFailed {
            t,
            source: RhsError::Failed(text),
        } => {
            assert!((0.4..=0.5).contains(&t), "t = {t}");
            assert!(
                text.starts_with("panic in right-hand side: boom at t = 0.5"),
                "{text}"
            );
        }
        other => panic!("{other:?}"),
    }
    // Re-initialised, it integrates a healthy system to the exact e^-1
    // (rtol 1e-8: measured error ~1e-9 relative; bound 1e-7).
    let healthy = Faulty {
        from: f64::INFINITY,
        mode: Mode::Panic,
    };
    cvode.init(&healthy, 0.0, &[1.0]).unwrap();
    cvode.advance_to(&healthy, 1.0).unwrap();
    let exact = (-1.0f64).exp();
    assert!((cvode.state()[0] - exact).abs() < 1e-7 * exact);
}

#[test]
fn panicking_jacobian_does_not_abort() {
    let (err, _) = fail(Mode::JacobianPanic, 0.5);
    match err {
        OdeError::RhsFailed {
            source: RhsError::Failed(text),
            ..
        } => assert!(
            text.starts_with("panic in Jacobian: jacobian boom"),
            "{text}"
        ),
        other => panic!("{other:?}"),
    }
}

/// A Jacobian that keeps failing makes CVODE give up after its retries;
/// the system's error is passed on. CVODE reuses its Jacobian for many
/// steps on this linear problem, so the first evaluation after 0.5 comes
/// later (measured t = 1.52).
#[test]
fn failing_jacobian_is_reported() {
    let (err, cvode) = fail(Mode::JacobianError, 0.5);
    println!("{err}; CVODE said: {:?}", cvode.last_message());
    match err {
        OdeError::RhsFailed {
            t,
            source: RhsError::Failed(text),
        } => {
            assert!(t > 0.5 && t < 2.0, "t = {t}");
            assert_eq!(text, "no Jacobian here");
        }
        other => panic!("{other:?}"),
    }
}

/// Every 7th evaluation fails (a transient glitch): CVODE recovers each
/// time by retrying with a smaller step, and the result is still accurate:
/// e^-2 to 1e-6 relative at rtol 1e-8, atol 1e-10 (measured 4.1e-7; the
/// cut steps restart the order selection, so the global error is larger
/// than a clean run's).
#[test]
fn transient_rhs_failures_are_retried() {
    struct Glitchy {
        calls: Cell<u64>,
    }
    impl OdeSystem for Glitchy {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
            let k = self.calls.get() + 1;
            self.calls.set(k);
            if k > 10 && k.is_multiple_of(7) {
                return Err(RhsError::Failed("glitch".into()));
            }
            dydt[0] = -y[0];
            Ok(())
        }
    }
    let system = Glitchy {
        calls: Cell::new(0),
    };
    let mut cvode = Cvode::new(Options::default().with_tolerances(1e-8, 1e-10));
    cvode.init(&system, 0.0, &[1.0]).unwrap();
    cvode.advance_to(&system, 2.0).unwrap();
    let exact = (-2.0f64).exp();
    let stats = cvode.statistics();
    println!("{stats:?}, error {:e}", (cvode.state()[0] - exact) / exact);
    assert!((cvode.state()[0] - exact).abs() < 1e-6 * exact);
    assert!(stats.newton_failures > 0, "failures were retried");
}

/// A minimum step CVODE cannot honour ends in a CVODE error with the
/// routine, the flag's name and the time.
#[test]
fn minimum_step_too_large_is_a_sundials_error() {
    let v = VanDerPol::default();
    let mut cvode = Cvode::new(
        Options::default()
            .with_tolerances(1e-8, 1e-8)
            .with_min_step(1e-2),
    );
    cvode.init(&v, 0.0, &VanDerPol::Y0).unwrap();
    let err = cvode.advance_to(&v, 2.0).unwrap_err();
    println!("{err}; CVODE said: {:?}", cvode.last_message());
    match err {
        OdeError::Sundials {
            routine: "CVode",
            flag_name,
            flag,
            t,
        } => {
            assert!(flag < 0);
            assert!(flag_name.starts_with("CV_"), "{flag_name}");
            assert!((0.0..2.0).contains(&t));
        }
        other => panic!("{other:?}"),
    }
    // CVODE's own message was captured rather than printed.
    let message = cvode.last_message().unwrap();
    assert!(message.starts_with("CVode: At t = "), "{message}");
}
