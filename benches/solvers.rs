//! Benchmarks of the four integrators.
//!
//! One function per group, sharing the helpers above them:
//!
//! | group | what it times |
//! |---|---|
//! | `torsional_standin` | each method on [`TorsionalCreep`] at 15 m/s over 0.1 s, at settings for the same error |
//! | `cvode_linear_solvers` | CVODE's dense, band, KLU and GMRES linear solvers on the 1-D Brusselator (200 and 2 000 states) at rtol 1e-6, error beside the time |
//! | `flexible_e4` | `flexible-f2` on the full FE plant (Radau5, CVODE, diffsol's ESDIRK34) and the modal one (4 kHz; Dormand-Prince, Radau5, CVODE, diffsol's BDF, TR-BDF2, ESDIRK34), and building the modal plant |
//! | `flexible_scaling` | `flexible-f2` on the full FE plant with n_bays 20-320: cost per step against the number of states, the log-log slope |
//! | `paper_e4` | one full E4 simulation (`paper-e4`, 0.5 s, 7.5 m, outputs every mm) per method, and diffsol's BDF, at settings for the same error of the window max of abs(w) |
//!
//! Before the timing loop of each benchmark, the run's error against the
//! group's reference and its work counters are printed to standard error,
//! so that the times are read next to what they bought:
//!
//! ```text
//! cargo bench --bench solvers -- torsional_standin
//! cargo bench --bench solvers -- paper_e4
//! cargo bench --bench solvers -- cvode_linear_solvers
//! cargo bench --bench solvers -- flexible_e4
//! cargo bench --bench solvers -- flexible_scaling
//! ```
// Benchmark code: a run that fails is a failed benchmark.
#![allow(clippy::expect_used)]

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use railwear_methods::Method;
use railwear_ode::{AbsTol, Integrator, OdeError, OdeSystem, Options, Statistics};
use railwear_validation::TorsionalCreep;

mod common;
// Not a file of benches/ itself: cargo would take it for a bench target.
#[path = "groups/cvode_linear_solvers.rs"]
mod cvode_linear_solvers;
#[path = "groups/flexible_e4.rs"]
mod flexible_e4;
#[path = "groups/paper_e4.rs"]
mod paper_e4;
#[path = "groups/stiff_testset.rs"]
mod stiff_testset;

/// A benchmark problem: a system, where it starts, how long it runs, the
/// size of each state component (for the absolute tolerances) and the
/// component whose end value the error is measured on.
struct Problem<S> {
    system: S,
    y0: Vec<f64>,
    t_end: f64,
    /// Typical size of each component, in its units.
    scale: Vec<f64>,
    /// Index of the component the error is measured on.
    measured: usize,
}

impl<S: OdeSystem> Problem<S> {
    /// The end state from a Dormand-Prince run at rtol 1e-13 (absolute
    /// tolerances 1e-18 of each component's scale): the reference the
    /// errors are measured against.
    fn reference(&self) -> Vec<f64> {
        let atol = self.scale.iter().map(|s| 1e-18 * s).collect();
        let options = Options::default()
            .with_rtol(1e-13)
            .with_atol(AbsTol::PerComponent(atol));
        let mut integrator = Method::Dopri5.build::<S>(options);
        end_state(&mut *integrator, self).expect("the reference run succeeds")
    }

    /// Relative error of `y` in the measured component against `reference`.
    fn error(&self, y: &[f64], reference: &[f64]) -> f64 {
        let i = self.measured;
        ((y[i] - reference[i]) / reference[i]).abs()
    }

    /// Per-component absolute tolerances for relative tolerance `rtol`:
    /// `rtol` times each component's scale, so the relative and absolute
    /// parts weigh alike at the state's typical size.
    fn atol(&self, rtol: f64) -> AbsTol {
        AbsTol::PerComponent(self.scale.iter().map(|s| rtol * s).collect())
    }
}

/// Integrates `problem` from its start to its end (`init`, then
/// `advance_to`); the end state is the integrator's state.
fn integrate<S: OdeSystem>(
    integrator: &mut dyn Integrator<S>,
    problem: &Problem<S>,
) -> Result<(), OdeError> {
    integrator.init(&problem.system, 0.0, &problem.y0)?;
    integrator.advance_to(&problem.system, problem.t_end)
}

/// [`integrate`], returning a copy of the end state.
fn end_state<S: OdeSystem>(
    integrator: &mut dyn Integrator<S>,
    problem: &Problem<S>,
) -> Result<Vec<f64>, OdeError> {
    integrate(integrator, problem)?;
    Ok(integrator.state().to_vec())
}

/// The benchmark id of a method: its name with `_` for `-`.
fn bench_id(method: Method) -> String {
    method.name().replace('-', "_")
}

/// Prints one benchmark's error and work counters (standard error, before
/// its timing loop).
fn report(group: &str, method: Method, settings: &str, error: f64, stats: &Statistics) {
    eprintln!(
        "{group}/{}: {settings}; relative error {error:.2e}; steps {}, rejected {}, \
         rhs {}, jacobians {} (+{} rhs for differences), LU {}, Newton iterations {}",
        bench_id(method),
        stats.steps,
        stats.rejected_steps,
        stats.rhs_evaluations,
        stats.jacobian_evaluations,
        stats.jacobian_rhs_evaluations,
        stats.lu_factorisations,
        stats.newton_iterations,
    );
}

/// The torsion-creep stand-in of the plant: the 300 Hz torsional mode with
/// creep damping at 15 m/s (damping ratio about 0.15) and the normal force
/// modulated by 20 % at 110 Hz, from a twist of 1e-4 rad, over 0.1 s;
/// states `[phi, phi']` of sizes 1e-4 rad and 0.1 rad/s; the error is
/// measured on `phi'` at the end (the reference value there is
/// 1.0926e-2 rad/s).
fn torsional_problem() -> Problem<TorsionalCreep> {
    Problem {
        system: TorsionalCreep::new(15.0),
        y0: vec![1e-4, 0.0],
        t_end: 0.1,
        scale: vec![1e-4, 1e-1],
        measured: 1,
    }
}

/// Options for `method` aimed at a relative error `target` in `phi'` at the
/// end of [`torsional_problem`], from error models fitted to measurements
/// on that problem (errors against the rtol 1e-13 reference; the bench
/// prints the error actually reached, so a model that drifts shows):
/// - RK4, fixed step `h`: error `1.0e-6 (h / 6e-5)^4` (measured 1.9e-7,
///   4.8e-7, 1.0e-6, 1.9e-6 at h = 4, 5, 6, 7e-5 s);
/// - Dormand-Prince: error `7.4 rtol` (7.1e-6 to 7.2e-9 for rtol 1e-6 to
///   1e-9);
/// - CVODE: error `1.0e-6 (rtol / 5e-9)^0.66` (2.5e-5 at 1e-6, 1.7e-6 at
///   1e-8, 1.0e-6 at 5e-9, 4.6e-8 at 1e-10; irregular within a factor 2);
/// - implicit Euler, fixed step `h`: error `900 h` (9.0e-4, 9.0e-5,
///   9.0e-6 at h = 1e-6, 1e-7, 1e-8 s); its Newton iteration at rtol
///   1e-6 (a tolerance-sized error per step would show as a departure from
///   the linear law, and none does).
///
/// Implicit Euler and RK4 take fixed steps; the adaptive methods use
/// absolute tolerances `rtol` times the component scales.
fn settings_for(method: Method, target: f64, problem: &Problem<TorsionalCreep>) -> Options {
    match method {
        Method::Rk4 => Options::default().with_fixed_step(6e-5 * (target / 1e-6).powf(0.25)),
        Method::Dopri5 => {
            let rtol = target / 7.4;
            Options::default()
                .with_rtol(rtol)
                .with_atol(problem.atol(rtol))
        }
        // Not calibrated on this problem: Radau5 maps rtol to its order-3
        // estimate so that the global error scales like rtol; the group
        // prints the error reached beside the time.
        Method::Radau5 => Options::default()
            .with_rtol(target)
            .with_atol(problem.atol(target)),
        Method::Cvode => {
            let rtol = 5e-9 * (target / 1e-6).powf(1.0 / 0.66);
            Options::default()
                .with_rtol(rtol)
                .with_atol(problem.atol(rtol))
        }
        Method::ImplicitEuler => Options::default()
            .with_rtol(1e-6)
            .with_atol(problem.atol(1e-6))
            .with_fixed_step(target / 900.0),
    }
}

/// A short description of the settings, for the report.
fn describe(options: &Options) -> String {
    match options.fixed_step {
        Some(h) => format!("fixed step {h:.3e} s"),
        None => format!("rtol {:.3e}", options.rtol),
    }
}

/// Target error of `torsional_standin`, relative in `phi'` at the end.
const TORSIONAL_TARGET: f64 = 1e-6;
/// Implicit Euler's target in `torsional_standin`: first order, 1e-6 would
/// take `h = 1.1e-9` s, 9e7 steps and about 20 s per run (2.2 s measured
/// for 1e7 steps), too long to time; 1e-5 is 9e6 steps.
const TORSIONAL_TARGET_IMPLICIT_EULER: f64 = 1e-5;

/// The four methods on [`torsional_problem`] at settings for the same
/// error ([`TORSIONAL_TARGET`], implicit Euler
/// [`TORSIONAL_TARGET_IMPLICIT_EULER`]). Each iteration is `init` plus
/// `advance_to` on an integrator built once.
fn torsional_standin(c: &mut Criterion) {
    if !common::solvers_group_selected("torsional_standin") {
        return;
    }
    let problem = torsional_problem();
    let reference = problem.reference();
    let mut group = c.benchmark_group("torsional_standin");
    // Implicit Euler takes seconds per run: ten samples, a short warm-up.
    group.sample_size(10);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(5));
    for method in Method::ALL {
        let target = if method == Method::ImplicitEuler {
            TORSIONAL_TARGET_IMPLICIT_EULER
        } else {
            TORSIONAL_TARGET
        };
        let options = settings_for(method, target, &problem);
        let settings = describe(&options);
        let mut integrator = method.build::<TorsionalCreep>(options);
        let mut reported = false;
        group.bench_function(bench_id(method), |b| {
            // Only when this benchmark is selected, once.
            if !reported {
                let y = end_state(&mut *integrator, &problem).expect("the run succeeds");
                let error = problem.error(&y, &reference);
                report(
                    "torsional_standin",
                    method,
                    &settings,
                    error,
                    &integrator.statistics(),
                );
                reported = true;
            }
            b.iter(|| {
                integrate(&mut *integrator, black_box(&problem)).expect("the run succeeds");
                black_box(integrator.state()[problem.measured])
            });
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion_config();
    targets = torsional_standin, paper_e4::paper_e4, stiff_testset::stiff_testset,
        cvode_linear_solvers::cvode_linear_solvers, flexible_e4::flexible_e4,
        flexible_e4::flexible_scaling
}
criterion_main!(benches);
