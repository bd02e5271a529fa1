//! Group `stiff_testset`: Radau5 against CVODE on the Test Set problems
//! ROBER and VDPOL at rtol 1e-8 (the tolerances of the accuracy tests in
//! solvers/radau5/tests/stiff.rs and solvers/cvode/tests/accuracy.rs), and
//! on the lightly damped mass-spring chain at matched accuracy (the case
//! for an A-stable method: modes from 10 Hz to 20 kHz, all at 1 % damping).
//!
//! Before timing, each run's worst relative error against the reference
//! and its work counters are printed beside its id, so the table in
//! docs/benchmarks.md can quote time and accuracy together.
//!
//! Run: `cargo bench --bench solvers -- stiff_testset`.

use std::hint::black_box;
use std::time::Duration;

use criterion::Criterion;
use railwear_methods::Method;
use railwear_ode::{AbsTol, Integrator, OdeSystem, Options, Statistics};
use railwear_validation::{MassSpringChain, Rober, VanDerPol};

/// Runs `method` from `y0` to `t_end` and returns the end state and counters.
fn run<S: OdeSystem>(
    method: Method,
    options: &Options,
    system: &S,
    y0: &[f64],
    t_end: f64,
) -> Option<(Vec<f64>, Statistics)> {
    let mut integrator = method.build::<S>(options.clone());
    integrator.init(system, 0.0, y0).ok()?;
    integrator.advance_to(system, t_end).ok()?;
    Some((integrator.state().to_vec(), integrator.statistics()))
}

fn worst_relative(y: &[f64], reference: &[f64]) -> f64 {
    y.iter()
        .zip(reference)
        .map(|(a, b)| ((a - b) / b).abs())
        .fold(0.0, f64::max)
}

/// Largest displacement error relative to the 1 mm initial amplitude.
fn chain_error(y: &[f64], reference: &[f64], n: usize) -> f64 {
    y[..n]
        .iter()
        .zip(&reference[..n])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
        / 1e-3
}

fn rober_options(rtol: f64) -> Options {
    let atol = [1e-8 * rtol, 1e-14 * rtol, 1e-8 * rtol];
    Options::default()
        .with_rtol(rtol)
        .with_atol(AbsTol::PerComponent(atol.to_vec()))
}

/// The two methods compared.
const METHODS: [Method; 2] = [Method::Radau5, Method::Cvode];

/// The group.
pub fn stiff_testset(c: &mut Criterion) {
    if !crate::common::solvers_group_selected("stiff_testset") {
        return;
    }
    let mut group = c.benchmark_group("stiff_testset");
    group.sample_size(10);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(3));
    let vdpol = VanDerPol::default();
    for method in METHODS {
        if !method.is_available() {
            continue;
        }
        let options = rober_options(1e-8);
        if let Some((y, stats)) = run(method, &options, &Rober, &Rober::Y0, Rober::T_END) {
            println!(
                "stiff_testset/rober/{method}: worst relative error {:.3e}, {stats:?}",
                worst_relative(&y, &Rober::REFERENCE)
            );
        }
        group.bench_function(format!("rober/{method}"), |b| {
            b.iter(|| black_box(run(method, &options, &Rober, &Rober::Y0, Rober::T_END)));
        });
        let options = Options::default().with_tolerances(1e-8, 1e-8);
        if let Some((y, stats)) = run(method, &options, &vdpol, &VanDerPol::Y0, VanDerPol::T_END) {
            println!(
                "stiff_testset/vdpol/{method}: worst relative error {:.3e}, {stats:?}",
                worst_relative(&y, &VanDerPol::REFERENCE)
            );
        }
        group.bench_function(format!("vdpol/{method}"), |b| {
            b.iter(|| {
                black_box(run(
                    method,
                    &options,
                    &vdpol,
                    &VanDerPol::Y0,
                    VanDerPol::T_END,
                ))
            });
        });
    }

    // The chain: reference from Radau5 at rtol 1e-11 (CVODE at 1e-11
    // printed beside it as a cross-check); each method's loosest decade of
    // rtol that reaches 1e-5 of the amplitude is timed.
    let chain = MassSpringChain::lightly_damped();
    let n = chain.n_masses();
    let y0 = chain.initial_state();
    let t_end = 0.05;
    let tight = |rtol: f64| Options::default().with_tolerances(rtol, 1e-3 * rtol);
    let Some((reference, _)) = run(Method::Radau5, &tight(1e-11), &chain, &y0, t_end) else {
        println!("stiff_testset/chain: the reference run failed");
        group.finish();
        return;
    };
    if let Some((y, _)) = run(Method::Cvode, &tight(1e-11), &chain, &y0, t_end) {
        println!(
            "stiff_testset/chain: cvode at rtol 1e-11 differs from the reference by {:.3e}",
            chain_error(&y, &reference, n)
        );
    }
    let target = 1e-5;
    for method in METHODS {
        if !method.is_available() {
            continue;
        }
        let mut chosen = None;
        for k in 4..=11 {
            let rtol = 10f64.powi(-k);
            let Some((y, stats)) = run(method, &tight(rtol), &chain, &y0, t_end) else {
                println!("stiff_testset/chain/{method}: rtol {rtol:.0e} failed");
                continue;
            };
            let error = chain_error(&y, &reference, n);
            println!(
                "stiff_testset/chain/{method}: rtol {rtol:.0e}, error {error:.3e}, steps {}, rejected {}, rhs {}, LU {}",
                stats.steps, stats.rejected_steps, stats.rhs_evaluations, stats.lu_factorisations
            );
            if error <= target {
                chosen = Some(rtol);
                break;
            }
        }
        let Some(rtol) = chosen else {
            println!("stiff_testset/chain/{method}: no rtol down to 1e-11 reaches {target:e}");
            continue;
        };
        let options = tight(rtol);
        group.bench_function(format!("chain/{method}"), |b| {
            b.iter(|| black_box(run(method, &options, &chain, &y0, t_end)));
        });
    }
    group.finish();
}
