//! Property test: with random piecewise-constant forcing, every integrator
//! (in each of its modes) lands bitwise on every break, reports each one as
//! a stop-time landing, and ends on the exact solution within its
//! tolerance.
// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{Draw, FixedScheme, Spectral, Stretch, draws, fixed_step_bound};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use railwear_methods::Method;
use railwear_ode::{Integrator, Landing, Options};
use railwear_validation::{PiecewiseForcing, scaled_max_error};

/// Tolerances of the adaptive runs (Dormand-Prince and CVODE).
const RTOL: f64 = 1e-8;
/// Absolute tolerance of the adaptive runs (states of order 1).
const ATOL: f64 = 1e-11;
/// Relative tolerance of adaptive implicit Euler: first order, so its
/// steps are `sqrt(rtol)`-sized; 1e-5 keeps the run near 1e4 steps.
const IE_RTOL: f64 = 1e-5;
/// Target of the fixed-step explicit runs (RK4, Dormand-Prince), relative to
/// the state's size.
const EXPLICIT_TARGET: f64 = 1e-6;
/// Target of fixed-step implicit Euler, or its step budget if coarser.
const IE_TARGET: f64 = 1e-3;
/// Step budget of fixed-step implicit Euler over the span.
const IE_MAX_STEPS: f64 = 5e4;
/// Newton's stopping error of adaptive implicit Euler, relative to the step
/// bound: its steps change all the time, so its factorisation is usually
/// for a nearby step (reused up to a 30 % change) and Newton stops once the
/// estimated remaining error is 0.1 of the tolerance. Measured against the
/// exact discrete solution for the same steps (the modal propagation of
/// `common::fixed_step_bound` without the triangle inequality) over 300
/// draws (`measure_ratios` with a temporary print): at most 1.2e-3 of the
/// bound (1.1e-5 absolute); the allowance is about 8 times that. (For the
/// fixed-step runs the same difference is round-off: at most 5e-9
/// absolute, implicit Euler's stale factorisations after shortened steps.)
const IE_NEWTON_ALLOWANCE: f64 = 1e-2;
/// Accuracy of the reference `PiecewiseForcing::exact` (Pade exponentials
/// of the augmented matrix, 1e-13 relative each, one per piece), with a
/// factor 10 of margin.
const REFERENCE_ACCURACY: f64 = 1e-12;

/// How a run's end state is checked.
#[derive(Debug, Clone, Copy)]
enum Check {
    /// Against the a-priori bound of `common::fixed_step_bound`, computed
    /// from the steps the run took, times `1 + newton` (`newton` covers
    /// implicit Euler's Newton stopping error, which the bound leaves out).
    StepBound { scheme: FixedScheme, newton: f64 },
    /// Within `k` tolerances in `scaled_max_error` (absolute part raised by
    /// `rtol` times the state's size).
    Tolerances { rtol: f64, atol: f64, k: f64 },
}

/// One way of running a method.
#[derive(Debug, Clone)]
struct Config {
    label: &'static str,
    method: Method,
    options: Options,
    check: Check,
}

/// The problem of one draw.
#[derive(Debug)]
struct Problem {
    spectral: Spectral,
    system: PiecewiseForcing,
    y0: Vec<f64>,
    breaks: Vec<f64>,
    /// Equilibrium `y*_p = -A^-1 b_p` of each piece.
    equilibria: Vec<Vec<f64>>,
    t_end: f64,
}

impl Problem {
    /// The draw's system over one period of its slowest pair, with breaks
    /// at the fractions `fractions` of the span and the pieces'
    /// equilibria `equilibria` (forcing `b_p = -A y*_p`, so the state
    /// stays of order 1 whatever the spectrum).
    fn new(draw: &Draw, mut fractions: Vec<f64>, equilibria: &[f64]) -> Self {
        let (spectral, y0) = draw.build();
        let n = spectral.dim();
        let t_end = 1.0 / spectral.slowest_frequency().unwrap();
        fractions.sort_by(f64::total_cmp);
        fractions.dedup();
        let breaks: Vec<f64> = fractions.iter().map(|f| f * t_end).collect();
        let equilibria: Vec<Vec<f64>> = (0..=breaks.len())
            .map(|p| equilibria[p * n..(p + 1) * n].to_vec())
            .collect();
        let forcing = equilibria
            .iter()
            .map(|e| (-spectral.apply(e)).as_slice().to_vec())
            .collect();
        let system =
            PiecewiseForcing::new(spectral.system.clone(), breaks.clone(), forcing).unwrap();
        Self {
            spectral,
            system,
            y0,
            breaks,
            equilibria,
            t_end,
        }
    }
}

/// The configurations: every method, and both modes of the two that have
/// a fixed-step mode.
fn configs(problem: &Problem) -> Vec<Config> {
    let (spectral, t_end) = (&problem.spectral, problem.t_end);
    let tolerances = |k| Check::Tolerances {
        rtol: RTOL,
        atol: ATOL,
        k,
    };
    let h_rk4 = FixedScheme::Rk4.step_for(spectral, t_end, EXPLICIT_TARGET);
    let h_dp = FixedScheme::Dopri5.step_for(spectral, t_end, EXPLICIT_TARGET);
    let h_ie = FixedScheme::ImplicitEuler
        .step_for(spectral, t_end, IE_TARGET)
        .max(t_end / IE_MAX_STEPS);
    vec![
        Config {
            label: "rk4",
            method: Method::Rk4,
            options: common::fixed_options(h_rk4),
            check: Check::StepBound {
                scheme: FixedScheme::Rk4,
                newton: 0.0,
            },
        },
        Config {
            label: "dopri5 fixed",
            method: Method::Dopri5,
            options: common::fixed_options(h_dp),
            check: Check::StepBound {
                scheme: FixedScheme::Dopri5,
                newton: 0.0,
            },
        },
        Config {
            label: "dopri5",
            method: Method::Dopri5,
            options: Options::default().with_tolerances(RTOL, ATOL),
            // Not the step bound: on the stiff draws the controller works at
            // the stability limit, where |R(h lambda)| exceeds 1 for a few
            // steps at a time and round-off in the stiff modes grows to the
            // tolerance's size before the controller reacts (measured up to
            // 14 times the bound, while within 0.14 of K_DOPRI5 tolerances):
            // the bound's round-off term assumes |R| <= 1.
            check: tolerances(K_DOPRI5),
        },
        Config {
            label: "implicit-euler fixed",
            method: Method::ImplicitEuler,
            options: common::fixed_options(h_ie),
            check: Check::StepBound {
                scheme: FixedScheme::ImplicitEuler,
                newton: 0.0,
            },
        },
        Config {
            label: "implicit-euler",
            method: Method::ImplicitEuler,
            options: Options::default().with_tolerances(IE_RTOL, IE_RTOL * 1e-3),
            check: Check::StepBound {
                scheme: FixedScheme::ImplicitEuler,
                newton: IE_NEWTON_ALLOWANCE,
            },
        },
        Config {
            label: "radau5",
            method: Method::Radau5,
            options: Options::default().with_tolerances(RTOL, ATOL),
            check: tolerances(K_RADAU5),
        },
        Config {
            label: "cvode",
            method: Method::Cvode,
            options: Options::default().with_tolerances(RTOL, ATOL),
            check: tolerances(K_CVODE),
        },
    ]
}

/// Tolerance factor of adaptive Dormand-Prince: `scaled_max_error` (with
/// the absolute part raised by `rtol` times the state's size) at most this
/// at the end. Measured over 1000 draws (`measure_ratios`): median 0.28,
/// 99th percentile 1.5, largest 2.8 (the restarts at the breaks add a
/// start-up error each); about 4 times the largest.
const K_DOPRI5: f64 = 10.0;
/// Tolerance factor of Radau5, as for [`K_DOPRI5`]: set to Dormand-Prince's
/// (its tolerances are mapped to the order-3 estimate so that the global
/// error scales like rtol, and it restarts at every break with the
/// stiffly accurate first-step estimate).
const K_RADAU5: f64 = 10.0;
/// Tolerance factor of CVODE, as for [`K_DOPRI5`]. Measured over 1000 draws:
/// median 9.3, 99th percentile 71, largest 114 (BDF restarts at order 1
/// after every break); about 4 times the largest.
const K_CVODE: f64 = 500.0;

/// What one run measured: its end state and its steps.
struct Outcome {
    state: Vec<f64>,
    steps: Vec<(f64, f64)>,
}

/// Steps `config` through `problem` with `step()` to the end, checking the
/// landings on the way.
fn run(config: &Config, problem: &Problem) -> Result<Outcome, TestCaseError> {
    let mut integrator = config
        .method
        .build::<PiecewiseForcing>(config.options.clone());
    integrator.set_stop_times(&problem.breaks).unwrap();
    integrator.init(&problem.system, 0.0, &problem.y0).unwrap();
    let mut landed = Vec::new();
    let mut steps = Vec::new();
    let mut last = None;
    while integrator.time() < problem.t_end {
        let step = integrator.step(&problem.system, problem.t_end).unwrap();
        // Contiguous steps: each starts bitwise where the last ended.
        let t_prev = steps.last().map_or(0.0, |&(_, t): &(f64, f64)| t);
        prop_assert_eq!(step.t_start.to_bits(), t_prev.to_bits(), "{}", config.label);
        prop_assert_eq!(step.t_end.to_bits(), integrator.time().to_bits());
        if step.landing == Landing::StopTime {
            landed.push(step.t_end);
        }
        steps.push((step.t_start, step.t_end));
        last = Some(step.landing);
    }
    // Every break, bitwise, in order, each once; and the end on the limit.
    let landed_bits: Vec<u64> = landed.iter().map(|t| t.to_bits()).collect();
    let break_bits: Vec<u64> = problem.breaks.iter().map(|t| t.to_bits()).collect();
    prop_assert_eq!(
        landed_bits,
        break_bits,
        "{} landed on {:?}, breaks {:?}",
        config.label,
        landed,
        problem.breaks
    );
    prop_assert_eq!(last, Some(Landing::Limit), "{}", config.label);
    prop_assert_eq!(integrator.time().to_bits(), problem.t_end.to_bits());
    Ok(Outcome {
        state: integrator.state().to_vec(),
        steps,
    })
}

/// The bound of `common::fixed_step_bound` at the end, from the steps taken
/// and the exact solution at each break.
fn step_bound(scheme: FixedScheme, problem: &Problem, steps: &[(f64, f64)]) -> Vec<f64> {
    let sp = &problem.spectral;
    let mut stretches = Vec::with_capacity(problem.breaks.len() + 1);
    let mut y_start = problem.y0.clone();
    let mut remaining = steps;
    let mut scale = sp.modal(&problem.y0).norm();
    for (p, equilibrium) in problem.equilibria.iter().enumerate() {
        let t_stop = problem.breaks.get(p).copied().unwrap_or(problem.t_end);
        let count = remaining.iter().take_while(|s| s.1 <= t_stop).count();
        let (inside, rest) = remaining.split_at(count);
        remaining = rest;
        let offset: Vec<f64> = y_start
            .iter()
            .zip(equilibrium)
            .map(|(y, e)| y - e)
            .collect();
        scale = scale.max(sp.modal(&offset).norm() + sp.modal(equilibrium).norm());
        stretches.push(Stretch {
            steps: inside.iter().map(|(a, b)| b - a).collect(),
            w_start: sp.modal(&offset),
        });
        y_start = problem.system.exact(0.0, &problem.y0, t_stop);
    }
    assert!(remaining.is_empty());
    let reference = REFERENCE_ACCURACY * y_start.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    fixed_step_bound(scheme, sp, &stretches, scale)
        .pop()
        .unwrap()
        .into_iter()
        .map(|b| b + reference)
        .collect()
}

/// Checks one configuration on one problem; returns the measured ratio
/// (error over allowance) of its check, at most 1 to pass.
fn check(config: &Config, problem: &Problem) -> Result<f64, TestCaseError> {
    let outcome = run(config, problem)?;
    let exact = problem.system.exact(0.0, &problem.y0, problem.t_end);
    Ok(match config.check {
        Check::StepBound { scheme, newton } => {
            let bound = step_bound(scheme, problem, &outcome.steps);
            outcome
                .state
                .iter()
                .zip(&exact)
                .zip(&bound)
                .map(|((y, e), b)| (y - e).abs() / (b * (1.0 + newton)))
                .fold(0.0, f64::max)
        }
        Check::Tolerances { rtol, atol, k } => {
            let size = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            scaled_max_error(&outcome.state, &exact, rtol, atol + rtol * size) / k
        }
    })
}

/// Random draws: the linear systems of `common::draws` (dimension 2 to 6),
/// 1 to 6 breaks anywhere in the span, an equilibrium in [-1, 1]^n per
/// piece.
fn problems() -> impl Strategy<Value = Problem> {
    (
        draws(6),
        proptest::collection::vec(1e-6f64..0.999, 1..=6),
        proptest::collection::vec(-1.0f64..1.0, 7 * 6),
    )
        .prop_map(|(draw, fractions, equilibria)| Problem::new(&draw, fractions, &equilibria))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// Every configuration lands on every break bitwise (the list of
    /// `Landing::StopTime` ends equals the breaks), steps contiguously and
    /// ends on the limit; its end state is within its tolerance of the
    /// exact solution:
    /// - fixed steps (RK4 and Dormand-Prince for 1e-6, implicit Euler for
    ///   1e-3 or 5e4 steps, `FixedScheme::step_for`): within the a-priori
    ///   bound of `common::fixed_step_bound` for the steps they took, which
    ///   is sharp (measured up to 0.99996 of it over 1000 draws); a stage
    ///   at a break on the wrong branch costs about `h |b_p - b_p+1| / 6`,
    ///   far above it;
    /// - adaptive implicit Euler: that bound plus `IE_NEWTON_ALLOWANCE`
    ///   (1 %) of it for Newton's stopping error;
    /// - adaptive Dormand-Prince and CVODE: within `K_DOPRI5` = 10 and
    ///   `K_CVODE` = 500 tolerances in `scaled_max_error`.
    #[test]
    fn every_method_lands_on_every_break(problem in problems()) {
        for config in configs(&problem) {
            let ratio = check(&config, &problem)?;
            prop_assert!(
                ratio <= 1.0,
                "{}: {:?} exceeded by a factor {}",
                config.label,
                config.check,
                ratio
            );
        }
    }
}

/// The measurement behind the tolerance factors: the ratios of every check
/// over `MEASURE_CASES` draws of the deterministic runner (default 1000),
/// printed as quantiles. Run with
/// `cargo test --test stop_times -- --ignored --nocapture`.
#[test]
#[ignore = "measurement, prints the distribution of the ratios"]
fn measure_ratios() {
    let (cases, mut runner) = common::measurement_runner();
    let strategy = problems();
    let mut ratios: Vec<(String, Vec<f64>)> = Vec::new();
    for _ in 0..cases {
        let problem = strategy.new_tree(&mut runner).unwrap().current();
        for config in configs(&problem) {
            let v = check(&config, &problem).unwrap();
            let key = format!("{} {:?}", config.label, config.check);
            match ratios.iter_mut().find(|(k, _)| *k == key) {
                Some((_, list)) => list.push(v),
                None => ratios.push((key, vec![v])),
            }
        }
    }
    for (key, mut list) in ratios {
        common::print_quantiles(&key.to_string(), &mut list);
    }
}
