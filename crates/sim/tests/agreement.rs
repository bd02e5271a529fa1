//! E3 and E4 (MODEL.md section 9) with every integrator: the adaptive ones
//! agree, the fixed-step ones converge towards them.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // tests may panic

use railwear_methods::Method;
use railwear_paper::catalogue;
use railwear_sim::{IntegratorSpec, Summary, run_scenario};

fn run(name: &str, integrator: IntegratorSpec) -> Summary {
    let mut s = catalogue::builtin(name).unwrap();
    s.run.integrator = integrator;
    run_scenario(&s, None).unwrap().summary
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// Dormand-Prince at rtol 1e-9 and CVODE at rtol 1e-10 agree on the window
/// max and mean of |w| to 1e-4 relative (the acceptance bound; both
/// sample on the same output grid, so the max is compared on equal terms).
/// Measured: about 1e-7 on both (CVODE at 1e-10 is itself ~1e-7 from the
/// fixed-step limit).
#[test]
fn dopri5_and_cvode_agree_on_e3_and_e4() {
    for name in ["paper-e3", "paper-e4"] {
        let dp = run(name, IntegratorSpec::adaptive(Method::Dopri5, 1e-9));
        let cv = run(name, IntegratorSpec::adaptive(Method::Cvode, 1e-10));
        assert!(
            rel(dp.abrasion.max, cv.abrasion.max) < 1e-4,
            "{name}: {dp:?} {cv:?}"
        );
        assert!(rel(dp.abrasion.mean, cv.abrasion.mean) < 1e-4, "{name}");
        assert!(
            rel(dp.wear_number.mean, cv.wear_number.mean) < 1e-4,
            "{name}"
        );
        assert_eq!(dp.contact_loss_events, cv.contact_loss_events, "{name}");
    }
}

/// RK4 and implicit Euler converge towards a Dormand-Prince reference at
/// rtol 1e-12 (CVODE at 1e-10 is ~1e-7 off, too close to RK4's finest
/// errors to measure their ratio) as the step is halved: the error of the window max and mean falls at every halving,
/// by at least 8x for RK4 (order 4 would give 16; 8 allows for the
/// non-asymptotic first step) and by at least 1.8x for implicit Euler
/// (order 1 gives 2). The finest RK4 step comes within 1e-5.
#[test]
fn fixed_step_methods_converge_towards_the_reference() {
    let name = "paper-e4";
    let reference = run(name, IntegratorSpec::adaptive(Method::Dopri5, 1e-12));
    let errors = |method, steps: &[f64]| -> Vec<(f64, f64)> {
        steps
            .iter()
            .map(|&h| {
                let s = run(name, IntegratorSpec::fixed(method, h));
                (
                    rel(s.abrasion.max, reference.abrasion.max),
                    rel(s.abrasion.mean, reference.abrasion.mean),
                )
            })
            .collect()
    };
    // The output interval (1 mm at 15 m/s) and its halves: RK4 ends a step
    // on every sample, so a longer step is refused rather than shortened.
    let interval = 1e-3 / 15.0;
    let rk4 = errors(Method::Rk4, &[interval, interval / 2.0, interval / 4.0]);
    for w in rk4.windows(2) {
        assert!(
            w[1].0 < w[0].0 / 8.0 && w[1].1 < w[0].1 / 8.0,
            "rk4 {rk4:?}"
        );
    }
    assert!(rk4[2].0 < 1e-5, "rk4 {rk4:?}");
    let ie = errors(Method::ImplicitEuler, &[8e-6, 4e-6, 2e-6]);
    for w in ie.windows(2) {
        assert!(w[1].0 < w[0].0 / 1.8 && w[1].1 < w[0].1 / 1.8, "ie {ie:?}");
    }
}
