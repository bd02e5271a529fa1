//! Tolerance sweeps: the error against the exact solution falls
//! monotonically as the tolerance is tightened, and stays within a small
//! multiple of it; the dense output is as accurate as the steps.

// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{T_END, amplitudes, free_run_errors, oscillator, two_dof};
use railwear_dopri5::Dopri5;
use railwear_ode::{Integrator, IntegratorCore, OdeSystem, Options};

/// rtol = 1e-3 .. 1e-10 (atol = rtol times `atol_scale`): for each, the
/// largest error relative to the amplitudes at every step end and at 9
/// interior points of every step, divided by rtol.
fn sweep<S: OdeSystem>(
    name: &str,
    system: &S,
    y0: &[f64],
    exact: &dyn Fn(f64) -> Vec<f64>,
    atol_scale: f64,
) -> Vec<(f64, f64, f64, u64)> {
    let amplitude = amplitudes(exact, T_END);
    let mut rows = Vec::new();
    for k in 3..=10 {
        let rtol = 10f64.powi(-k);
        let mut dp = Dopri5::new(Options::default().with_tolerances(rtol, rtol * atol_scale));
        dp.init(system, 0.0, y0).unwrap();
        let (ends, dense) = free_run_errors(&mut dp, system, exact, &amplitude, T_END, 9);
        let st = dp.statistics();
        eprintln!(
            "dopri5 {name}: rtol {rtol:.0e}  error/rtol at steps {:.3}  dense {:.3}  steps {} rejected {} rhs {}",
            ends / rtol,
            dense / rtol,
            st.steps,
            st.rejected_steps,
            st.rhs_evaluations
        );
        rows.push((rtol, ends, dense, st.steps));
    }
    rows
}

/// The checks shared by both problems. Bound on error / rtol: 3. The
/// controller keeps the local error per step below the tolerance; over the
/// 6 to 10 periods integrated, the global error relative to each
/// component's amplitude measured 0.94 to 1.3 times rtol for rtol <= 1e-6
/// and up to 2.2 times at rtol = 1e-3, where the steps (7 per period) are
/// far from the asymptotic range. 3 leaves room for that spread, while an
/// error-control fault (a wrong error coefficient, a norm off by sqrt(n))
/// exceeds it by an order of magnitude. The dense output is held to the
/// same bound along the trajectory (its own error is checked separately, in
/// `dense.rs`).
fn check(rows: &[(f64, f64, f64, u64)]) {
    for w in rows.windows(2) {
        let ((r0, e0, d0, n0), (r1, e1, d1, n1)) = (w[0], w[1]);
        assert!(
            e1 < e0,
            "error did not fall from rtol {r0} ({e0}) to {r1} ({e1})"
        );
        assert!(
            d1 < d0,
            "dense error did not fall from rtol {r0} ({d0}) to {r1} ({d1})"
        );
        assert!(n1 > n0, "steps did not grow from rtol {r0} to {r1}");
    }
    for &(rtol, ends, dense, _) in rows {
        assert!(ends < 3.0 * rtol, "rtol {rtol}: error {ends}");
        assert!(dense < 3.0 * rtol, "rtol {rtol}: dense error {dense}");
    }
}

/// atol = 1e-3 rtol: the absolute tolerance is far below rtol times the
/// amplitudes (x ~ 4, x' ~ 6.6e3), so the control is relative.
#[test]
fn forced_oscillator_error_follows_the_tolerance() {
    let (o, y0) = oscillator();
    let rows = sweep("forced oscillator", &o, &y0, &|t| o.exact(t).to_vec(), 1e-3);
    check(&rows);
}

/// atol = 1e-6 rtol: below rtol times the displacements (~1e-3 m) and
/// velocities (~1 m/s).
#[test]
fn two_dof_error_follows_the_tolerance() {
    let (s, y0) = two_dof();
    let rows = sweep("two-dof", &s, &y0, &|t| s.exact(t), 1e-6);
    check(&rows);
}
