//! The shared fixtures and measures (from `railwear-validation`) and the
//! Dormand-Prince free run with dense-output sampling.
// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(dead_code, unused_imports)]

use railwear_ode::OdeSystem;
pub use railwear_validation::fixtures::{BREAKS, T_END, oscillator, piecewise, two_dof};
pub use railwear_validation::{amplitudes, relative_error, slope};

/// Runs `dp` from its current state to `t_end` step by step and returns the
/// largest error relative to the amplitudes at the step ends and, when
/// `dense_points` > 0, at that many equally spaced interior points of every
/// step (dense output).
pub fn free_run_errors<S: OdeSystem>(
    dp: &mut railwear_dopri5::Dopri5,
    system: &S,
    exact: &dyn Fn(f64) -> Vec<f64>,
    amplitude: &[f64],
    t_end: f64,
    dense_points: usize,
) -> (f64, f64) {
    use railwear_ode::{Integrator, IntegratorCore};
    let (mut at_ends, mut dense) = (0.0f64, 0.0f64);
    let mut y = vec![0.0; system.dim()];
    while dp.time() < t_end {
        let step = dp.step(system, t_end).unwrap();
        at_ends = at_ends.max(relative_error(dp.state(), &exact(step.t_end), amplitude));
        for j in 1..=dense_points {
            let s = j as f64 / (dense_points + 1) as f64;
            let t = step.t_start + s * (step.t_end - step.t_start);
            dp.interpolate(t, &mut y).unwrap();
            dense = dense.max(relative_error(&y, &exact(t), amplitude));
        }
    }
    (at_ends, dense)
}
