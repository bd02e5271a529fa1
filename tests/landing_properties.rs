//! Property tests of the explicit methods: landing on stop times and limits
//! is exact for any (sorted) stop times and any sequence of limits, for RK4
//! at any fixed step and for Dormand-Prince at any tolerance.
// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use proptest::prelude::*;
use railwear_methods::Method;
use railwear_ode::{Landing, Options};
use railwear_validation::PiecewiseForcing;
use railwear_validation::fixtures::piecewise;

/// Random stop times in (0, 0.01), sorted and without repeats, and random
/// sorted limits.
fn stops_and_limits() -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    (
        proptest::collection::vec(1e-6f64..1e-2, 0..8),
        proptest::collection::vec(1e-6f64..1e-2, 1..6),
    )
        .prop_map(|(mut stops, mut limits)| {
            stops.sort_by(f64::total_cmp);
            stops.dedup();
            limits.sort_by(f64::total_cmp);
            (stops, limits)
        })
}

/// Runs `method` with `options` on the piecewise-forced problem through
/// `limits` with `stops` as stop times: every stop time is reported once as
/// a stop-time landing, bitwise; every limit is reached bitwise; the state
/// stays finite; and the interpolant ends on the state bitwise.
fn lands_bitwise(
    method: Method,
    options: Options,
    stops: &[f64],
    limits: &[f64],
) -> Result<(), TestCaseError> {
    let (p, y0) = piecewise();
    let mut r = method.build::<PiecewiseForcing>(options);
    r.set_stop_times(stops).unwrap();
    r.init(&p, 0.0, &y0).unwrap();
    let mut landed = Vec::new();
    for &limit in limits {
        while r.time() < limit {
            let s = r.step(&p, limit).unwrap();
            if s.landing == Landing::StopTime {
                landed.push(s.t_end);
            }
        }
        prop_assert_eq!(r.time(), limit);
    }
    let last = *limits.last().unwrap();
    let expected: Vec<f64> = stops.iter().copied().filter(|&s| s <= last).collect();
    prop_assert_eq!(landed, expected);
    prop_assert!(r.state().iter().all(|v| v.is_finite()));
    let mut y = vec![0.0; y0.len()];
    r.interpolate(last, &mut y).unwrap();
    prop_assert_eq!(y.as_slice(), r.state());
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// RK4 at any fixed step.
    #[test]
    fn rk4_lands_bitwise_on_random_stop_times_and_limits(
        (stops, limits) in stops_and_limits(),
        h in 1e-5f64..2e-4,
    ) {
        let options = Options::default().with_fixed_step(h);
        lands_bitwise(Method::Rk4, options, &stops, &limits)?;
    }

    /// Dormand-Prince at any tolerance.
    #[test]
    fn dopri5_lands_bitwise_on_random_stop_times_and_limits(
        (stops, limits) in stops_and_limits(),
        rtol_exp in 3i32..10,
    ) {
        let rtol = 10f64.powi(-rtol_exp);
        let options = Options::default().with_tolerances(rtol, rtol * 1e-6);
        lands_bitwise(Method::Dopri5, options, &stops, &limits)?;
    }
}
