//! Property tests: landing on stop times and limits is exact for any
//! (sorted) stop times and any sequence of limits.
// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use proptest::prelude::*;
use railwear_ode::{Integrator, IntegratorCore, Landing, Options};
use railwear_rk4::Rk4;
use railwear_validation::fixtures::piecewise;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Random stop times in (0, 0.01) and random limits: every stop time is
    /// reported once as a stop-time landing, bitwise; every `advance_to`
    /// ends bitwise on its limit; the state stays finite.
    #[test]
    fn lands_bitwise_on_random_stop_times_and_limits(
        mut stops in proptest::collection::vec(1e-6f64..1e-2, 0..8),
        mut limits in proptest::collection::vec(1e-6f64..1e-2, 1..6),
        h in 1e-5f64..2e-4,
    ) {
        stops.sort_by(f64::total_cmp);
        stops.dedup();
        limits.sort_by(f64::total_cmp);
        let (p, y0) = piecewise();
        let mut r = Rk4::new(Options::default().with_fixed_step(h));
        r.set_stop_times(&stops).unwrap();
        r.init(&p, 0.0, &y0).unwrap();
        let mut landed = Vec::new();
        for &limit in &limits {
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
    }
}
