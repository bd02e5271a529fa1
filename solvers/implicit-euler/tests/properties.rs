//! Property tests on random linear systems and random stop times.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use railwear_implicit_euler::ImplicitEuler;
use railwear_ode::{Integrator, IntegratorCore, Landing, Options};
use railwear_validation::LinearSystem;

/// A stable system with `reals` real eigenvalues in [-1e6, -0.1] (stiff to
/// mild) and `pairs` lightly damped complex pairs (up to 2 kHz), mixed by
/// `I + 0.3 R` with R's entries in [-1, 1].
fn stable_system() -> impl Strategy<Value = LinearSystem> {
    (0usize..3, 0usize..3)
        .prop_filter("need at least one state", |(r, p)| r + p > 0)
        .prop_flat_map(|(r, p)| {
            let n = r + 2 * p;
            (
                prop::collection::vec(-6.0f64..-1.0, r),
                prop::collection::vec((0.001f64..0.2, 1.0f64..4.1), p),
                prop::collection::vec(-1.0f64..1.0, n * n),
            )
        })
        .prop_filter_map("mixing must be invertible", |(log_real, pairs, mix)| {
            let real: Vec<f64> = log_real.iter().map(|e| -(10f64.powf(-*e))).collect();
            let pairs: Vec<(f64, f64)> = pairs
                .iter()
                .map(|&(zeta, log_w)| {
                    let w = 10f64.powf(log_w);
                    (-zeta * w, w)
                })
                .collect();
            let n = real.len() + 2 * pairs.len();
            let q = DMatrix::identity(n, n) + DMatrix::from_vec(n, n, mix) * 0.3;
            LinearSystem::from_spectrum(&real, &pairs, &q).ok()
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// On `y' = A y`, a fixed-step run must reproduce the implicit Euler
    /// recurrence `y_{k+1} = (I - h A)^-1 y_k` computed independently with
    /// nalgebra's LU, whatever the stiffness: Newton's first correction
    /// from any predictor solves the linear step exactly (the matrix is the
    /// exact `I - h A`). Tolerance 1e-10 of max |y_k|: round-off of ~50
    /// solves of condition number up to ~1e3 (|h A| up to 1e4 .. 1e6
    /// damped to O(1) by the solve; measured at most 1.2e-12 over 1000
    /// cases), and far below any discretisation error, so a wrong step or a
    /// Newton shortcut would show.
    #[test]
    fn fixed_steps_follow_the_recurrence(
        system in stable_system(),
        log_h in -5.0f64..-2.0,
        steps in 1usize..50,
    ) {
        let h = 10f64.powf(log_h);
        let n = system.matrix().nrows();
        let y0: Vec<f64> = (0..n).map(|i| 1.0 - 0.3 * i as f64).collect();
        let mut ie = ImplicitEuler::new(Options::default().with_fixed_step(h));
        ie.init(&system, 0.0, &y0).unwrap();
        for _ in 0..steps {
            ie.step(&system, f64::INFINITY).unwrap();
        }
        let m = DMatrix::identity(n, n) - system.matrix() * h;
        let lu = m.lu();
        let mut y = DVector::from_column_slice(&y0);
        let mut size = y.amax();
        for _ in 0..steps {
            y = lu.solve(&y).unwrap();
            size = size.max(y.amax());
        }
        for (a, b) in ie.state().iter().zip(y.iter()) {
            prop_assert!((a - b).abs() <= 1e-10 * size, "{:?} vs {}", ie.state(), y);
        }
    }

    /// Random stop times and a random fixed step: every stop time is landed
    /// on bitwise with `Landing::StopTime`, in order, and the run ends on
    /// the limit.
    #[test]
    fn random_stop_times_are_landed_on(
        mut stops in prop::collection::vec(0.001f64..0.999, 1..8),
        h in 1e-3f64..0.2,
        adaptive in any::<bool>(),
    ) {
        stops.sort_by(f64::total_cmp);
        stops.dedup();
        let system = LinearSystem::new(DMatrix::from_row_slice(
            2, 2, &[0.0, 1.0, -400.0, -4.0],
        )).unwrap();
        let options = if adaptive {
            Options::default().with_tolerances(1e-4, 1e-7).with_initial_step(h)
        } else {
            Options::default().with_fixed_step(h)
        };
        let mut ie = ImplicitEuler::new(options);
        ie.set_stop_times(&stops).unwrap();
        ie.init(&system, 0.0, &[1.0, 0.0]).unwrap();
        let mut landed = Vec::new();
        let mut last = None;
        while ie.time() < 1.0 {
            let s = ie.step(&system, 1.0).unwrap();
            if s.landing == Landing::StopTime {
                landed.push(s.t_end.to_bits());
            }
            last = Some(s);
        }
        let expected: Vec<u64> = stops.iter().map(|s| s.to_bits()).collect();
        prop_assert_eq!(landed, expected);
        prop_assert_eq!(last.unwrap().landing, Landing::Limit);
        prop_assert_eq!(ie.time(), 1.0);
    }
}
