//! Stop times at the discontinuities of a piecewise-constant forcing:
//! landing exactly, evaluating the left branch, restarting.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::DMatrix;
use railwear_implicit_euler::ImplicitEuler;
use railwear_ode::{Integrator, IntegratorCore, Landing, OdeSystem, Options, RhsError, Step};
use railwear_validation::{LinearSystem, PiecewiseForcing, max_abs_error};

/// Breaks that no step size used here divides.
const BREAKS: [f64; 4] = [0.13, 0.37, 0.5, 0.81];
const T_END: f64 = 1.0;

/// A 5 Hz oscillator with 10 % damping, `[x, v]`, kicked by a force that
/// jumps at each break.
fn forced_oscillator() -> PiecewiseForcing {
    let w = 2.0 * std::f64::consts::PI * 5.0;
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w * w, -2.0 * 0.1 * w]);
    let forcing = [50.0, -80.0, 20.0, 0.0, 100.0]
        .iter()
        .map(|&f| vec![0.0, f])
        .collect();
    PiecewiseForcing::new(LinearSystem::new(a).unwrap(), BREAKS.to_vec(), forcing).unwrap()
}

/// `y' = b_k`, a constant on each piece: implicit Euler is exact on it when
/// (and only when) each step sees its own piece's value.
fn piecewise_constant() -> PiecewiseForcing {
    let a = DMatrix::zeros(1, 1);
    let forcing = [1.0, -3.0, 2.0, 5.0, -1.0]
        .iter()
        .map(|&b| vec![b])
        .collect();
    PiecewiseForcing::new(LinearSystem::new(a).unwrap(), BREAKS.to_vec(), forcing).unwrap()
}

/// The same system with the left branch replaced by the right one: what an
/// integrator that ignored `Branch::Left` would see.
struct RightBranchOnly(PiecewiseForcing);

impl OdeSystem for RightBranchOnly {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        self.0.rhs(t, y, dydt)
    }
    fn has_jacobian(&self) -> bool {
        true
    }
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut [f64]) -> Result<(), RhsError> {
        self.0.jacobian(t, y, jac)
    }
}

/// Runs from 0 to `T_END` one `step` at a time, with the breaks as stop
/// times, and returns the steps and the final state.
fn run<S: OdeSystem + ?Sized>(
    system: &S,
    options: Options,
    y0: &[f64],
) -> (Vec<Step>, Vec<f64>, u64) {
    let mut ie = ImplicitEuler::new(options);
    ie.set_stop_times(&BREAKS).unwrap();
    ie.init(system, 0.0, y0).unwrap();
    let mut steps = Vec::new();
    while ie.time() < T_END {
        steps.push(ie.step(system, T_END).unwrap());
    }
    (steps, ie.state().to_vec(), ie.statistics().restarts)
}

/// Every break is landed on bitwise, in order, with `Landing::StopTime`; no
/// step straddles one; the last step lands on the limit. Both modes.
#[test]
fn lands_on_every_break_exactly() {
    let system = forced_oscillator();
    for options in [
        Options::default().with_tolerances(1e-6, 1e-9),
        Options::default().with_fixed_step(7e-3),
    ] {
        let (steps, _, restarts) = run(&system, options, &[0.0, 0.0]);
        let landed: Vec<u64> = steps
            .iter()
            .filter(|s| s.landing == Landing::StopTime)
            .map(|s| s.t_end.to_bits())
            .collect();
        let expected: Vec<u64> = BREAKS.iter().map(|b| b.to_bits()).collect();
        assert_eq!(landed, expected);
        assert_eq!(restarts, BREAKS.len() as u64);
        for s in &steps {
            assert!(
                BREAKS.iter().all(|&b| !(s.t_start < b && b < s.t_end)),
                "{s:?} straddles a break"
            );
        }
        for w in steps.windows(2) {
            assert_eq!(w[0].t_end.to_bits(), w[1].t_start.to_bits());
        }
        let last = steps.last().unwrap();
        assert_eq!((last.t_end, last.landing), (T_END, Landing::Limit));
    }
}

/// Adaptive run across the four breaks against the exact solution
/// (matrix exponential per piece, 1e-13). At rtol 1e-6, atol 1e-9 the
/// measured maximum absolute error over `[x, v]` is 5.0e-4 (in v, which is
/// -0.52 at the end and peaks near 5); bound 1.5e-3 (3x).
#[test]
fn adaptive_end_state_matches_exact() {
    let system = forced_oscillator();
    let options = Options::default().with_tolerances(1e-6, 1e-9);
    let (_, y, _) = run(&system, options, &[0.0, 0.0]);
    let exact = system.exact(0.0, &[0.0, 0.0], T_END);
    let err = max_abs_error(&y, &exact);
    assert!(err < 1.5e-3, "error {err:e}, {y:?} vs {exact:?}");
}

/// With a piecewise-constant derivative, implicit Euler is exact to
/// round-off if the step that lands on a break uses the left branch (the
/// piece it lies in); the right branch would add `delta (b_{k+1} - b_k)`
/// for a landing step of length `delta`. Bound 1e-13 (round-off of ~40
/// additions of O(1) terms; measured 1.1e-15 fixed, 4.4e-16 adaptive).
/// The wrong branch shows that the bound discriminates: in fixed mode it
/// misses by 0.08 (asserted > 1e-3); in adaptive mode the error test
/// catches the bad landing steps and shrinks them, leaving 2.2e-6
/// (asserted > 1e-9).
#[test]
fn left_branch_makes_piecewise_constant_exact() {
    let system = piecewise_constant();
    let exact = system.exact(0.0, &[0.0], T_END);
    for (options, wrong_at_least) in [
        (Options::default().with_fixed_step(0.03), 1e-3),
        (Options::default().with_tolerances(1e-6, 1e-9), 1e-9),
    ] {
        let (_, y, _) = run(&system, options.clone(), &[0.0]);
        let err = (y[0] - exact[0]).abs();
        assert!(err < 1e-13, "{options:?}: error {err:e}");
        let (_, y_wrong, _) = run(&RightBranchOnly(system.clone()), options.clone(), &[0.0]);
        let err_wrong = (y_wrong[0] - exact[0]).abs();
        assert!(
            err_wrong > wrong_at_least,
            "{options:?}: wrong-branch error {err_wrong:e}"
        );
    }
}

/// Fixed mode keeps order 1 across the breaks, from h = 1e-3 (omega h =
/// 0.03) down to 1.25e-4: tolerance 0.2 on the observed order, as in
/// `convergence.rs` (measured 0.92, 0.96, 0.98). The left branch matters
/// for the constant: evaluating the right branch at the landing points
/// gives 4.9x the error at every h (measured 0.0512 vs 0.0105 at h = 1e-3);
/// asserted at least 3x.
#[test]
fn fixed_order_preserved_across_breaks() {
    let system = forced_oscillator();
    let wrong = RightBranchOnly(system.clone());
    let exact = system.exact(0.0, &[0.0, 0.0], T_END);
    let error = |s: &dyn OdeSystem, h: f64| {
        let (_, y, _) = run(s, Options::default().with_fixed_step(h), &[0.0, 0.0]);
        max_abs_error(&y, &exact)
    };
    let hs: Vec<f64> = (0..4).map(|k| 1e-3 / 2f64.powi(k)).collect();
    let errors: Vec<f64> = hs.iter().map(|&h| error(&system, h)).collect();
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (order - 1.0).abs() <= 0.2,
            "order {order}, errors {errors:?}"
        );
    }
    for (&h, &e) in hs.iter().zip(&errors) {
        let e_wrong = error(&wrong, h);
        assert!(e_wrong >= 3.0 * e, "h {h}: left {e:e}, right {e_wrong:e}");
    }
}
