//! The integrator contract, checked once over every [`Method`]: bad inputs,
//! stop times, failing or non-finite right-hand sides, the step budget,
//! restarts and statistics. What is specific to one method (RK4's missing
//! fixed step, implicit Euler's Newton failures, CVODE's SUNDIALS errors and
//! panics at the FFI boundary, the step-size controllers' creep towards a
//! failing region) stays in that method's own tests.
// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_methods::Method;
use railwear_ode::{AbsTol, Integrator, Landing, OdeError, OdeSystem, Options, RhsError};
use railwear_validation::fixtures::{BREAKS, T_END, oscillator, piecewise};
use railwear_validation::{Empty, FailsAfter, Failure, ForcedOscillator, Rober};

/// Fixed step of RK4 \[s\]: h omega = 0.02 at 300 Hz, far inside its
/// stability interval.
const RK4_STEP: f64 = 1e-5;

/// The methods this build has (CVODE needs the `cvode` feature).
fn methods() -> impl Iterator<Item = Method> {
    Method::ALL.into_iter().filter(|m| m.is_available())
}

/// `options` completed with what the method needs (RK4's fixed step).
fn complete(method: Method, options: Options) -> Options {
    if method.needs_fixed_step() {
        options.with_fixed_step(RK4_STEP)
    } else {
        options
    }
}

/// A fresh integrator of `method` with the default tolerances for `S`.
fn build<S: OdeSystem + ?Sized>(method: Method) -> Box<dyn Integrator<S>> {
    method.build::<S>(complete(method, Options::default()))
}

#[test]
fn dimension_zero_is_refused_at_init() {
    for m in methods() {
        let mut i = build::<Empty>(m);
        assert_eq!(
            i.init(&Empty, 0.0, &[]),
            Err(OdeError::ZeroDimension),
            "{m}"
        );
    }
}

#[test]
fn initial_state_of_wrong_length_names_the_dimension_and_the_length() {
    let (o, _) = oscillator();
    for m in methods() {
        let mut i = build::<ForcedOscillator>(m);
        assert_eq!(
            i.init(&o, 0.0, &[1.0, 0.0, 0.0]),
            Err(OdeError::InitialStateLength {
                expected: 2,
                got: 3
            }),
            "{m}"
        );
        // A failed init leaves the integrator uninitialised.
        assert_eq!(i.step(&o, 1.0), Err(OdeError::NotInitialised), "{m}");
    }
}

#[test]
fn non_finite_initial_state_or_time_is_refused() {
    let (o, y0) = oscillator();
    for m in methods() {
        let mut i = build::<ForcedOscillator>(m);
        assert!(
            matches!(
                i.init(&o, 0.0, &[1.0, f64::NAN]),
                Err(OdeError::NonFiniteState { index: 1, value }) if value.is_nan()
            ),
            "{m}"
        );
        assert!(
            matches!(
                i.init(&o, f64::INFINITY, &y0),
                Err(OdeError::NonFiniteTime { t0 }) if t0 == f64::INFINITY
            ),
            "{m}"
        );
    }
}

#[test]
fn invalid_tolerances_name_the_option() {
    let (o, y0) = oscillator();
    for m in methods() {
        let bad_rtol = complete(m, Options::default().with_rtol(0.0));
        assert!(
            matches!(
                m.build::<ForcedOscillator>(bad_rtol).init(&o, 0.0, &y0),
                Err(OdeError::InvalidOption { name: "rtol", value, .. }) if value == 0.0
            ),
            "{m}"
        );
        let bad_atol = complete(m, Options::default().with_atol(AbsTol::Scalar(-1.0)));
        assert!(
            matches!(
                m.build::<ForcedOscillator>(bad_atol).init(&o, 0.0, &y0),
                Err(OdeError::InvalidOption { name: "atol", value, .. }) if value == -1.0
            ),
            "{m}"
        );
        let short_atol = complete(
            m,
            Options::default().with_atol(AbsTol::PerComponent(vec![1e-9])),
        );
        assert_eq!(
            m.build::<ForcedOscillator>(short_atol).init(&o, 0.0, &y0),
            Err(OdeError::AtolLength {
                expected: 2,
                got: 1
            }),
            "{m}"
        );
    }
}

#[test]
fn end_before_start_is_refused_and_a_step_to_now_does_nothing() {
    let (o, y0) = oscillator();
    for m in methods() {
        let mut i = build::<ForcedOscillator>(m);
        i.init(&o, 0.5, &y0).unwrap();
        assert_eq!(
            i.step(&o, 0.25),
            Err(OdeError::EndBeforeStart {
                t: 0.5,
                t_end: 0.25
            }),
            "{m}"
        );
        assert_eq!(
            i.advance_to(&o, 0.25),
            Err(OdeError::EndBeforeStart {
                t: 0.5,
                t_end: 0.25
            }),
            "{m}"
        );
        for bad in [f64::NAN, f64::INFINITY] {
            assert!(
                matches!(
                    i.advance_to(&o, bad),
                    Err(OdeError::EndBeforeStart { t, .. }) if t == 0.5
                ),
                "{m}: {bad}"
            );
        }
        let step = i.step(&o, 0.5).unwrap();
        assert_eq!(
            (step.t_start, step.t_end, step.landing),
            (0.5, 0.5, Landing::Limit),
            "{m}"
        );
        assert_eq!(i.statistics().steps, 0, "{m}");
        assert_eq!(i.time(), 0.5, "{m}");
    }
}

#[test]
fn stop_times_out_of_order_or_not_finite_are_refused() {
    for m in methods() {
        let mut i = build::<ForcedOscillator>(m);
        assert_eq!(
            i.set_stop_times(&[0.1, 0.3, 0.2]),
            Err(OdeError::StopTimesNotIncreasing {
                index: 2,
                value: 0.2
            }),
            "{m}"
        );
        for bad in [f64::NAN, f64::INFINITY] {
            assert!(
                matches!(
                    i.set_stop_times(&[0.1, bad]),
                    Err(OdeError::StopTimesNotIncreasing { index: 1, .. })
                ),
                "{m}: {bad}"
            );
        }
    }
}

#[test]
fn use_before_init_is_refused() {
    let (o, _) = oscillator();
    for m in methods() {
        let mut i = build::<ForcedOscillator>(m);
        assert_eq!(i.step(&o, 1.0), Err(OdeError::NotInitialised), "{m}");
        assert_eq!(i.restart(&o), Err(OdeError::NotInitialised), "{m}");
        assert_eq!(
            i.interpolate(0.0, &mut [0.0; 2]),
            Err(OdeError::NotInitialised),
            "{m}"
        );
    }
}

/// A step or restart with a system of another dimension than at init names
/// the dimension at init (`expected`) and the system's now (`got`), the same
/// way round in every method.
#[test]
fn system_of_another_dimension_after_init_names_both_dimensions() {
    let (o, y0) = oscillator();
    for m in methods() {
        let mut i = build::<dyn OdeSystem>(m);
        i.init(&o, 0.0, &y0).unwrap();
        let changed = Err(OdeError::DimensionChanged {
            expected: 2,
            got: 3,
        });
        assert_eq!(i.step(&Rober, 1.0).map(|_| ()), changed, "{m}: step");
        assert_eq!(i.restart(&Rober), changed, "{m}: restart");
        // The integrator is still usable with its own system.
        i.advance_to(&o, 1e-3).unwrap();
    }
}

#[test]
fn interpolation_buffer_of_wrong_length_names_both_lengths() {
    let (o, y0) = oscillator();
    for m in methods() {
        let mut i = build::<ForcedOscillator>(m);
        i.init(&o, 0.0, &y0).unwrap();
        let step = i.step(&o, 1.0).unwrap();
        let t_mid = 0.5 * (step.t_start + step.t_end);
        assert_eq!(
            i.interpolate(t_mid, &mut [0.0; 1]),
            Err(OdeError::BufferLength {
                expected: 2,
                got: 1
            }),
            "{m}"
        );
        assert_eq!(
            i.interpolate(t_mid, &mut [0.0; 3]),
            Err(OdeError::BufferLength {
                expected: 2,
                got: 3
            }),
            "{m}"
        );
    }
}

/// Interpolation covers exactly the last step, returns its end state
/// bitwise, and names the step's ends when asked outside it.
#[test]
fn interpolation_covers_the_last_step_only() {
    let (o, y0) = oscillator();
    for m in methods() {
        let mut i = build::<ForcedOscillator>(m);
        i.init(&o, 0.0, &y0).unwrap();
        i.step(&o, 1.0).unwrap();
        let step = i.step(&o, 1.0).unwrap();
        let mut y = [0.0; 2];
        i.interpolate(step.t_end, &mut y).unwrap();
        assert_eq!(
            y.map(f64::to_bits),
            [i.state()[0].to_bits(), i.state()[1].to_bits()],
            "{m}"
        );
        let after = step.t_end + (step.t_end - step.t_start);
        assert_eq!(
            i.interpolate(after, &mut y),
            Err(OdeError::InterpolationOutOfRange {
                t: after,
                t_lo: step.t_start,
                t_hi: step.t_end
            }),
            "{m}"
        );
        assert!(
            matches!(
                i.interpolate(f64::NAN, &mut y),
                Err(OdeError::InterpolationOutOfRange { .. })
            ),
            "{m}"
        );
    }
}

#[test]
fn rhs_failing_at_the_initial_time_is_reported_by_init() {
    let (_, y0) = oscillator();
    for m in methods() {
        let error = FailsAfter::new(0.0, Failure::Error);
        assert!(
            matches!(
                build::<FailsAfter>(m).init(&error, 0.0, &y0),
                Err(OdeError::RhsFailed { t, source: RhsError::Failed(_) }) if t == 0.0
            ),
            "{m}"
        );
        let nan = FailsAfter::new(0.0, Failure::NaN);
        assert!(
            matches!(
                build::<FailsAfter>(m).init(&nan, 0.0, &y0),
                Err(OdeError::RhsFailed { t, source: RhsError::NonFinite { index: 1 } }) if t == 0.0
            ),
            "{m}"
        );
    }
}

/// A right-hand side that fails (an error or a NaN) from `t_bad` on: every
/// method reports the system's own cause with a time at or before `t_bad`
/// and past the start (each method gets some way before it fails), and
/// never moves its own time past `t_bad`.
#[test]
fn rhs_failing_later_is_reported_with_its_cause_and_a_time_before_the_failure() {
    let (_, y0) = oscillator();
    let t_bad = 3.3e-3;
    for m in methods() {
        for how in [Failure::Error, Failure::NaN] {
            let system = FailsAfter::new(t_bad, how);
            let mut i = build::<FailsAfter>(m);
            i.init(&system, 0.0, &y0).unwrap();
            let err = i.advance_to(&system, 0.01).unwrap_err();
            let OdeError::RhsFailed { t, source } = err else {
                panic!("{m} {how:?}: {err:?}");
            };
            match (how, &source) {
                (Failure::Error, RhsError::Failed(text)) => {
                    assert!(text.starts_with("refused at "), "{m}: {text}");
                }
                (Failure::NaN, RhsError::NonFinite { index: 1 }) => {}
                _ => panic!("{m} {how:?}: {source:?}"),
            }
            assert!(t > 0.0 && t <= t_bad, "{m} {how:?}: t = {t}");
            assert!(i.time() <= t_bad, "{m} {how:?}: time {}", i.time());
        }
    }
}

/// `max_steps` counts accepted and rejected steps since init; the error
/// names the budget and the time reached, where the integrator stays.
#[test]
fn step_budget_names_the_budget_and_the_time_reached() {
    let (o, y0) = oscillator();
    for m in methods() {
        let mut i = m.build::<ForcedOscillator>(complete(m, Options::default().with_max_steps(10)));
        i.init(&o, 0.0, &y0).unwrap();
        let err = i.advance_to(&o, 1.0).unwrap_err();
        assert_eq!(
            err,
            OdeError::StepBudgetExceeded {
                t: i.time(),
                max_steps: 10
            },
            "{m}"
        );
        let st = i.statistics();
        assert!(i.time() > 0.0, "{m}");
        assert!(
            st.steps <= 10 && st.steps + st.rejected_steps >= 10,
            "{m}: {st:?}"
        );
    }
}

/// Every method lands bitwise on each stop time, reports it as a stop-time
/// landing, counts a restart for it, and ends bitwise on the end time.
#[test]
fn stop_times_are_landed_on_bitwise_and_restart_the_method() {
    let (p, y0) = piecewise();
    for m in methods() {
        let mut i = m.build::<railwear_validation::PiecewiseForcing>(complete(
            m,
            Options::default().with_tolerances(1e-6, 1e-9),
        ));
        i.set_stop_times(&BREAKS).unwrap();
        i.init(&p, 0.0, &y0).unwrap();
        let mut landed = Vec::new();
        while i.time() < T_END {
            let step = i.step(&p, T_END).unwrap();
            assert!(step.t_end > step.t_start, "{m}: {step:?}");
            if step.landing == Landing::StopTime {
                landed.push(step.t_end);
            }
        }
        assert_eq!(i.time().to_bits(), T_END.to_bits(), "{m}");
        let bits = |v: &[f64]| v.iter().map(|t| t.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&landed), bits(&BREAKS), "{m}");
        assert_eq!(i.statistics().restarts, BREAKS.len() as u64, "{m}");
    }
}

/// An output time a few ulps before a stop time (on the flexible track an
/// output sample and a node crossing that differ only by rounding): every
/// method reaches the output, then the stop time, and goes on. Old
/// behaviour: adaptive implicit Euler took the 5-ulp step to the stop time,
/// based its next step on it, and failed with "step size fell below the
/// minimum".
#[test]
fn a_stop_time_a_few_ulps_after_an_output_time_is_passed() {
    let (p, y0) = piecewise();
    let stop = BREAKS[0];
    let mut output = stop;
    for _ in 0..5 {
        output = output.next_down();
    }
    for m in methods() {
        let mut i = m.build::<railwear_validation::PiecewiseForcing>(complete(
            m,
            Options::default().with_tolerances(1e-6, 1e-9),
        ));
        i.set_stop_times(&BREAKS).unwrap();
        i.init(&p, 0.0, &y0).unwrap();
        i.advance_to(&p, output).unwrap();
        i.advance_to(&p, T_END)
            .unwrap_or_else(|e| panic!("{m}: {e}"));
        assert_eq!(i.time().to_bits(), T_END.to_bits(), "{m}");
        assert_eq!(i.statistics().restarts, BREAKS.len() as u64, "{m}");
    }
}

/// A restart keeps the time, the state and the statistics (plus one
/// restart); init resets the statistics and keeps the stop times.
#[test]
fn restart_keeps_the_statistics_and_init_resets_them() {
    let (o, y0) = oscillator();
    for m in methods() {
        let mut i = build::<ForcedOscillator>(m);
        i.init(&o, 0.0, &y0).unwrap();
        i.advance_to(&o, 2e-3).unwrap();
        let before = i.statistics();
        let state = i.state().to_vec();
        assert!(
            before.steps > 0 && before.rhs_evaluations > 0,
            "{m}: {before:?}"
        );
        i.restart(&o).unwrap();
        let after = i.statistics();
        assert_eq!(after.steps, before.steps, "{m}");
        assert_eq!(after.restarts, before.restarts + 1, "{m}");
        assert_eq!(i.time(), 2e-3, "{m}");
        assert_eq!(i.state(), &state[..], "{m}");
        i.advance_to(&o, 4e-3).unwrap();
        assert_eq!(i.time(), 4e-3, "{m}");

        i.set_stop_times(&[1e-3]).unwrap();
        i.init(&o, 0.0, &y0).unwrap();
        let fresh = i.statistics();
        assert_eq!((fresh.steps, fresh.restarts), (0, 0), "{m}: {fresh:?}");
        i.advance_to(&o, 2e-3).unwrap();
        assert_eq!(i.statistics().restarts, 1, "{m}: the stop time was kept");
    }
}
