//! The four integrators agree with each other, and with the exact solution
//! where there is one, on the shared reference problems: the forced 300 Hz
//! oscillator, the two-mass model (110 Hz and 480 Hz modes) and the
//! torsion-creep stand-in of the plant at 15 m/s (no closed form).
// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use railwear_methods::Method;
use railwear_ode::{AbsTol, Integrator, OdeSystem, Options, solve_at};
use railwear_validation::{ForcedOscillator, TorsionalCreep, TwoDofLinear};

/// Number of output times, evenly spaced over the span.
const OUTPUTS: usize = 10;

/// Relative tolerance of the adaptive runs (Dormand-Prince, CVODE).
const RTOL: f64 = 1e-9;

/// Allowance of an adaptive method, in units of `rtol` times each
/// component's amplitude over the run: the factors of the random-linear
/// property test (`tests/random_linear.rs`, `k_adaptive`), measured there
/// over 1000 random systems with modes of 100-500 Hz over up to 15
/// periods, a wider class than the problems here (largest measured 5.3 for
/// Dormand-Prince, 233 for CVODE; these are about 4 times that).
fn k_adaptive(method: Method) -> f64 {
    match method {
        Method::Cvode => 1000.0,
        _ => 20.0,
    }
}

/// Safety factor on the Richardson estimate of a fixed-step method's error:
/// the estimate `(y_h - y_h/2) 2^p / (2^p - 1)` is the error of `y_h` up to
/// terms one order higher, which the factor covers while `h` is in the
/// asymptotic range (checked on the problems with exact solutions).
const RICHARDSON_SAFETY: f64 = 2.0;

/// One run: the method, its states at the output times, and its allowance
/// per component.
struct Run {
    method: Method,
    states: Vec<Vec<f64>>,
    allowance: Vec<f64>,
}

/// Largest `|y_i|` over the output times, per component.
fn amplitudes(states: &[Vec<f64>]) -> Vec<f64> {
    let mut a = vec![0.0f64; states[0].len()];
    for y in states {
        for (ai, yi) in a.iter_mut().zip(y) {
            *ai = ai.max(yi.abs());
        }
    }
    a
}

/// States of `method` with `options` from `y0` at `times`.
fn states<S: OdeSystem>(
    method: Method,
    options: Options,
    system: &S,
    y0: &[f64],
    times: &[f64],
) -> Vec<Vec<f64>> {
    let mut integrator = method.build::<S>(options);
    integrator.init(system, 0.0, y0).unwrap();
    solve_at(&mut integrator, system, times).unwrap()
}

/// A fixed-step run at `h`, with the Richardson estimate against `h / 2`
/// as its allowance (largest over the output times, per component, so that
/// an error passing through zero at one output does not shrink it).
fn fixed_run<S: OdeSystem>(
    method: Method,
    order: i32,
    h: f64,
    system: &S,
    y0: &[f64],
    times: &[f64],
) -> Run {
    let coarse = states(method, common::fixed_options(h), system, y0, times);
    let fine = states(method, common::fixed_options(h / 2.0), system, y0, times);
    let factor = RICHARDSON_SAFETY * 2f64.powi(order) / (2f64.powi(order) - 1.0);
    let mut allowance = vec![0.0f64; y0.len()];
    for (c, f) in coarse.iter().zip(&fine) {
        for ((a, yc), yf) in allowance.iter_mut().zip(c).zip(f) {
            *a = a.max(factor * (yc - yf).abs());
        }
    }
    Run {
        method,
        states: coarse,
        allowance,
    }
}

/// An adaptive run at [`RTOL`], absolute tolerances 1e-3 of the relative
/// one times each component's amplitude `scale`.
fn adaptive_run<S: OdeSystem>(
    method: Method,
    system: &S,
    y0: &[f64],
    times: &[f64],
    scale: &[f64],
) -> Run {
    let atol = scale.iter().map(|s| 1e-3 * RTOL * s).collect();
    let options = Options::default()
        .with_rtol(RTOL)
        .with_atol(AbsTol::PerComponent(atol));
    let k = k_adaptive(method);
    Run {
        method,
        states: states(method, options, system, y0, times),
        allowance: scale.iter().map(|s| k * RTOL * s).collect(),
    }
}

/// Runs all four methods on one problem over `[0, t_end]` (RK4 and implicit
/// Euler at the fixed steps `h_rk4`, `h_ie`) and checks them against
/// `exact` (if given) and against each other: each within its allowance of
/// the exact solution, each pair within the sum of their allowances.
///
/// Measured when written (largest ratio of error to allowance over the
/// outputs and components): RK4 and implicit Euler 0.50 on both exact
/// problems (the Richardson estimate is the error to 1 %, so the safety
/// factor 2 is what is left); Dormand-Prince 0.13 and CVODE 0.13 (2.6 and
/// 131 tolerances); pairwise at most 0.50 (the pairs with implicit Euler,
/// whose error dominates), 0.15 between the others.
fn check_problem<S: OdeSystem>(
    name: &str,
    system: &S,
    y0: &[f64],
    t_end: f64,
    exact: Option<&dyn Fn(f64) -> Vec<f64>>,
    h_rk4: f64,
    h_ie: f64,
) {
    let times: Vec<f64> = (1..=OUTPUTS)
        .map(|k| t_end * k as f64 / OUTPUTS as f64)
        .collect();
    let exact_states: Option<Vec<Vec<f64>>> = exact.map(|f| times.iter().map(|&t| f(t)).collect());
    // The amplitudes that the tolerances scale with: from the exact solution,
    // else from a Dormand-Prince run at rtol 1e-12 (only the scale of each
    // component matters here, not its accuracy).
    let scale = match &exact_states {
        Some(e) => amplitudes(e),
        None => {
            let options = Options::default().with_tolerances(1e-12, 1e-20);
            amplitudes(&states(Method::Dopri5, options, system, y0, &times))
        }
    };
    let runs: Vec<Run> = Method::ALL
        .into_iter()
        .map(|method| match method {
            Method::Rk4 => fixed_run(method, 4, h_rk4, system, y0, &times),
            Method::ImplicitEuler => fixed_run(method, 1, h_ie, system, y0, &times),
            Method::Dopri5 | Method::Radau5 | Method::Cvode => {
                adaptive_run(method, system, y0, &times, &scale)
            }
        })
        .collect();

    if let Some(exact_states) = &exact_states {
        for run in &runs {
            for (k, (y, e)) in run.states.iter().zip(exact_states).enumerate() {
                for i in 0..y.len() {
                    let err = (y[i] - e[i]).abs();
                    assert!(
                        err <= run.allowance[i],
                        "{name}, {}: component {i} at t = {} is off the exact solution by \
                         {err:e}, allowance {:e}",
                        run.method,
                        times[k],
                        run.allowance[i]
                    );
                }
            }
        }
    }
    for (a, run_a) in runs.iter().enumerate() {
        for run_b in &runs[a + 1..] {
            for (k, (ya, yb)) in run_a.states.iter().zip(&run_b.states).enumerate() {
                for i in 0..ya.len() {
                    let d = (ya[i] - yb[i]).abs();
                    let allowed = run_a.allowance[i] + run_b.allowance[i];
                    assert!(
                        d <= allowed,
                        "{name}: {} and {} differ by {d:e} in component {i} at t = {} \
                         (allowed {allowed:e})",
                        run_a.method,
                        run_b.method,
                        times[k]
                    );
                }
            }
        }
    }
}

/// The forced oscillator (300 Hz, damping ratio 0.05, forced at 250 Hz)
/// over 3 periods, against its closed form. RK4 at 1e-5 s (error about
/// `t omega^5 h^4 / 120 = 2e-6` of the amplitude), implicit Euler at 5e-7 s
/// (about `t omega^2 h / 2 = 9e-3`).
#[test]
fn forced_oscillator() {
    let o = ForcedOscillator::default();
    let exact = |t: f64| o.exact(t).to_vec();
    check_problem(
        "forced oscillator",
        &o,
        &o.y0,
        0.01,
        Some(&exact),
        1e-5,
        5e-7,
    );
}

/// The two-mass model (modes near 110 Hz and 480 Hz) over 10 ms, against
/// the matrix exponential. RK4 at 2e-6 s (about 1e-7 of the amplitude for
/// the 480 Hz mode), implicit Euler at 2e-7 s (about 9e-3).
#[test]
fn two_dof_linear() {
    let s = TwoDofLinear::default();
    let exact = |t: f64| s.exact(t);
    check_problem("two-dof", &s, &s.y0, 0.01, Some(&exact), 2e-6, 2e-7);
}

/// The torsion-creep stand-in at 15 m/s (300 Hz mode, creep damping ratio
/// about 0.15, normal force modulated at 110 Hz) from a twist of 1e-4 rad,
/// over 10 ms: no closed form, so the four methods are checked against
/// each other only. Steps as for the forced oscillator (same mode).
#[test]
fn torsional_creep_at_15_m_per_s() {
    let plant = TorsionalCreep::new(15.0);
    check_problem(
        "torsional creep",
        &plant,
        &[1e-4, 0.0],
        0.01,
        None,
        1e-5,
        5e-7,
    );
}
