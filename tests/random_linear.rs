//! Property test: on random stable linear systems, every integrator (built
//! by value through `Method::build`, so the only difference between the
//! runs is the `Method`) matches the matrix exponential and the others.
// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{Draw, FixedScheme, Spectral, Stretch, draws, fixed_step_bound};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use railwear_methods::Method;
use railwear_ode::{Integrator, solve_at};
use railwear_validation::{LinearSystem, scaled_max_error};

/// Number of output times, evenly spaced over the span.
const OUTPUTS: usize = 4;

/// Global error allowed an adaptive method, in units of its tolerance:
/// `scaled_max_error(y, exact, rtol, atol + rtol max_i |exact_i|)` at most
/// `K`. The absolute part is raised by `rtol` times the state's size at that
/// time, so that a component passing through zero is measured against the
/// state, not against itself. Local error control does not bound the global
/// error by `rtol`: the phase errors of an oscillation add up over its
/// periods (up to 15 periods of the fastest pair here). Measured over 1000
/// draws of this strategy (deterministic runner): Dormand-Prince median 0.9,
/// 99th percentile 4.1, largest 5.3; CVODE (BDF, orders 1 to 5) median 35,
/// 99th percentile 158, largest 233. `K` is about 4 times the largest.
fn k_adaptive(method: Method) -> f64 {
    match method {
        Method::Cvode => 1000.0,
        _ => 20.0,
    }
}

/// Target global error of the RK4 runs, relative to the initial amplitude.
const RK4_TARGET: f64 = 1e-6;
/// Target global error of the implicit Euler runs: first order needs
/// `t_end^2 omega^2 / (2 target)` steps, so the step is the coarser of the
/// one for 1e-3 and the one a budget of `IE_MAX_STEPS` steps allows (almost
/// always the budget: the bound is then 1e-3 to 4e-2 of the amplitude, and
/// as tight as for the other targets).
const IE_TARGET: f64 = 1e-3;
/// Step budget of the implicit Euler runs over the whole span (about 1 us
/// per step at n = 8).
const IE_MAX_STEPS: f64 = 5e4;

/// Accuracy of the reference, `LinearSystem::exact` (nalgebra's Pade
/// exponential, 1e-13 relative to the state's size as documented there),
/// with a factor 10 of margin; added to the fixed-step bounds, which are
/// otherwise sharp to round-off.
const REFERENCE_ACCURACY: f64 = 1e-12;

/// Largest `|y_i|`.
fn size(y: &[f64]) -> f64 {
    y.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// The result of one method on one draw: the states at the output times and
/// the per-component error bound at each.
struct Run {
    method: Method,
    states: Vec<Vec<f64>>,
    bounds: Vec<Vec<f64>>,
}

/// Runs a fixed-step scheme with `m` steps per output interval and computes
/// its bound.
fn run_fixed(
    scheme: FixedScheme,
    spectral: &Spectral,
    y0: &[f64],
    times: &[f64],
    h_wanted: f64,
) -> Result<Run, TestCaseError> {
    let interval = times[0];
    // Whole steps per output interval, so every step is `h` (to round-off)
    // and the step sequence, which the bound needs, is known.
    let m = (interval / h_wanted).ceil();
    let h = interval / m;
    let method = scheme.method();
    let mut integrator = method.build::<LinearSystem>(common::fixed_options(h));
    integrator.init(&spectral.system, 0.0, y0).unwrap();
    let states = solve_at(&mut integrator, &spectral.system, times).unwrap();
    // m steps per interval: no sliver step at an output time.
    prop_assert_eq!(
        integrator.statistics().steps,
        (m as u64) * times.len() as u64,
        "{} took an unexpected number of steps",
        method
    );
    let mut stretches = Vec::with_capacity(times.len());
    let mut t_prev = 0.0;
    for &t in times {
        stretches.push(Stretch {
            steps: vec![h; m as usize],
            w_start: spectral.modal(&spectral.system.exact(t_prev, y0)),
        });
        t_prev = t;
    }
    let scale = spectral.modal(y0).norm();
    let bounds = fixed_step_bound(scheme, spectral, &stretches, scale)
        .into_iter()
        .zip(times)
        .map(|(b, &t)| {
            let reference = REFERENCE_ACCURACY * size(&spectral.system.exact(t, y0));
            b.into_iter().map(|v| v + reference).collect()
        })
        .collect();
    Ok(Run {
        method,
        states,
        bounds,
    })
}

/// Runs an adaptive method; its bound is `k_adaptive` tolerances in the
/// measure of [`k_adaptive`].
fn run_adaptive(
    method: Method,
    spectral: &Spectral,
    y0: &[f64],
    times: &[f64],
    exact: &[Vec<f64>],
) -> Run {
    let mut integrator = method.build::<LinearSystem>(common::adaptive_options());
    integrator.init(&spectral.system, 0.0, y0).unwrap();
    let states = solve_at(&mut integrator, &spectral.system, times).unwrap();
    let k = k_adaptive(method);
    let bounds = exact
        .iter()
        .map(|y| {
            let atol = common::ADAPTIVE_ATOL + common::ADAPTIVE_RTOL * size(y);
            y.iter()
                .map(|v| k * (atol + common::ADAPTIVE_RTOL * v.abs()))
                .collect()
        })
        .collect();
    Run {
        method,
        states,
        bounds,
    }
}

/// The worst case of one method on one draw: the largest ratio of error to
/// allowance over the output times and components, and where it occurred.
#[derive(Debug)]
struct Worst {
    method: Method,
    ratio: f64,
    detail: String,
}

/// Runs every method on one draw and measures each against its allowance;
/// checks the pairwise agreement on the way.
fn check_draw(draw: &Draw) -> Result<Vec<Worst>, TestCaseError> {
    let (spectral, y0) = draw.build();
    let t_end = 3.0 / spectral.slowest_frequency().unwrap();
    let times: Vec<f64> = (1..=OUTPUTS)
        .map(|k| t_end * k as f64 / OUTPUTS as f64)
        .collect();
    let exact: Vec<Vec<f64>> = times
        .iter()
        .map(|&t| spectral.system.exact(t, &y0))
        .collect();

    let h_rk4 = FixedScheme::Rk4.step_for(&spectral, t_end, RK4_TARGET);
    let h_ie = FixedScheme::ImplicitEuler
        .step_for(&spectral, t_end, IE_TARGET)
        .max(t_end / IE_MAX_STEPS);
    let mut runs = Vec::with_capacity(Method::ALL.len());
    let mut worst = Vec::with_capacity(Method::ALL.len());
    for method in Method::ALL {
        let run = match method {
            Method::Rk4 => run_fixed(FixedScheme::Rk4, &spectral, &y0, &times, h_rk4)?,
            Method::ImplicitEuler => {
                run_fixed(FixedScheme::ImplicitEuler, &spectral, &y0, &times, h_ie)?
            }
            Method::Dopri5 | Method::Radau5 | Method::Cvode => {
                run_adaptive(method, &spectral, &y0, &times, &exact)
            }
        };
        let mut w = Worst {
            method,
            ratio: 0.0,
            detail: String::new(),
        };
        for (k, ((y, bound), reference)) in
            run.states.iter().zip(&run.bounds).zip(&exact).enumerate()
        {
            let ratio = match method {
                // The measure of `k_adaptive`.
                Method::Dopri5 | Method::Radau5 | Method::Cvode => {
                    let atol = common::ADAPTIVE_ATOL + common::ADAPTIVE_RTOL * size(reference);
                    scaled_max_error(y, reference, common::ADAPTIVE_RTOL, atol) / k_adaptive(method)
                }
                Method::Rk4 | Method::ImplicitEuler => y
                    .iter()
                    .zip(reference)
                    .zip(bound)
                    .map(|((a, b), c)| (a - b).abs() / c)
                    .fold(0.0, f64::max),
            };
            if ratio > w.ratio {
                w.ratio = ratio;
                w.detail = format!(
                    "t = {}: {y:?}, exact {reference:?}, bound {bound:?}",
                    times[k]
                );
            }
        }
        worst.push(w);
        runs.push(run);
    }

    for (a, run_a) in runs.iter().enumerate() {
        for run_b in &runs[a + 1..] {
            for (k, &t) in times.iter().enumerate() {
                for i in 0..y0.len() {
                    let d = (run_a.states[k][i] - run_b.states[k][i]).abs();
                    let allowed = run_a.bounds[k][i] + run_b.bounds[k][i];
                    prop_assert!(
                        d <= allowed,
                        "{} and {} differ by {} in component {} at t = {} (allowed {})",
                        run_a.method,
                        run_b.method,
                        d,
                        i,
                        t,
                        allowed
                    );
                }
            }
        }
    }
    Ok(worst)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Random `y' = A y` of dimension 2 to 8, `A = Q D Q^-1` with
    /// `Q = I + 0.3 sqrt(2/n) R` (`R` uniform in [-1, 1]): 1 to 3 pairs at
    /// 100-500 Hz with damping ratios 0.005-0.2, up to 6 real eigenvalues
    /// in [-1e5, -1] 1/s, a random initial state in [-1, 1]^n; over three
    /// periods of the slowest pair, checked at 4 evenly spaced times
    /// against `LinearSystem::exact` and pairwise.
    ///
    /// Settings and tolerances:
    /// - Dormand-Prince and CVODE adapt at rtol 1e-8, atol 1e-11
    ///   (Dormand-Prince's controller keeps its step inside the stability
    ///   region on the stiff draws by itself): within [`k_adaptive`]
    ///   tolerances in `scaled_max_error`.
    /// - RK4 and implicit Euler take fixed steps chosen from the spectrum
    ///   (`FixedScheme::step_for`: RK4 for 1e-6, which also keeps it far
    ///   inside its stability interval on the stiff modes; implicit Euler
    ///   for 1e-3 or `IE_MAX_STEPS` steps), rounded down to a whole number
    ///   of steps per output interval: within the a-priori bound of
    ///   `common::fixed_step_bound` (from the stability function, the steps
    ///   and the spectrum) plus the reference's accuracy. The bound is
    ///   sharp when one mode dominates: see `measure_ratios`.
    /// - Pairwise: two methods differ by at most the sum of their bounds.
    ///   This follows from the checks against the exponential (triangle
    ///   inequality); it is kept so that a failure names the pair.
    #[test]
    fn every_method_matches_the_matrix_exponential(draw in draws(8)) {
        for w in check_draw(&draw)? {
            prop_assert!(w.ratio <= 1.0, "{}: error {} times its allowance at {}", w.method, w.ratio, w.detail);
        }
    }
}

/// The measurement behind the allowances: the ratio of error to allowance
/// of every method over `MEASURE_CASES` draws of a deterministic runner
/// (default 1000), printed as quantiles. Run with
/// `cargo test --test random_linear -- --ignored --nocapture`.
#[test]
#[ignore = "measurement, prints the distribution of the ratios"]
fn measure_ratios() {
    let (cases, mut runner) = common::measurement_runner();
    let strategy = draws(8);
    let mut ratios: Vec<Vec<f64>> = vec![Vec::new(); Method::ALL.len()];
    for _ in 0..cases {
        let draw = strategy.new_tree(&mut runner).unwrap().current();
        for (list, w) in ratios.iter_mut().zip(check_draw(&draw).unwrap()) {
            list.push(w.ratio);
        }
    }
    for (method, mut list) in Method::ALL.into_iter().zip(ratios) {
        common::print_quantiles(&method.to_string(), &mut list);
    }
}
