//! MCS finds the known global minima of the standard test set within the
//! default budget `50 n^2`.
//!
//! The paper's methodology (Huyer & Neumaier 1999, Section 6, and the
//! reference code's `stop = [relerr, fglob, ...]` mode) runs until the known
//! minimum is reached to a relative error of 1e-4 or the budget is used up;
//! the "sweeps without progress" stop is not used in that mode. That is
//! `global_minimum_within_default_budget`. The plain default run (stopping
//! after `3n` sweeps without progress, as a user without a known minimum
//! would run it) is checked separately, to the same accuracy.

// Tests may panic on failure; that is how they fail.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_mcs::test_functions::{ALL, TestFunction};
use railwear_mcs::{Mcs, McsOptions, StopReason, Target};

/// The accuracy demanded by the task and used in the paper's tables.
const REL_ERR: f64 = 1e-4;

fn test_mode(t: &TestFunction) -> Mcs {
    let options = McsOptions::default()
        .with_sweeps_without_progress(usize::MAX)
        .and_then(|o| {
            o.with_target(Target::KnownMinimum {
                value: t.minimum,
                rel_tol: REL_ERR,
                // None of the minima is 0; the absolute floor only guards the formula.
                abs_tol: 1e-12,
            })
        })
        .expect("valid options");
    Mcs::new(t.lower.to_vec(), t.upper.to_vec(), options).expect("valid problem")
}

#[test]
fn global_minimum_within_default_budget() {
    for t in ALL {
        let mcs = test_mode(&t);
        let n = t.dimension();
        assert_eq!(mcs.max_evaluations(), 50 * n * n);
        let mut f = |x: &[f64]| (t.f)(x);
        let r = mcs.minimize(&mut f).expect("runs");
        assert_eq!(
            r.stop_reason,
            StopReason::TargetReached,
            "{}: {r:?}",
            t.name
        );
        assert!(t.error(r.f) <= REL_ERR, "{}: f = {}", t.name, r.f);
        assert!(r.evaluations <= 50 * n * n, "{}", t.name);
        assert_eq!(r.evaluations, r.history.len());
        // The reported best is the best of the history.
        let best = r.history.iter().map(|e| e.f).fold(f64::INFINITY, f64::min);
        assert_eq!(best, r.f, "{}", t.name);
    }
}

#[test]
fn plain_defaults_find_the_global_minimum() {
    // With the plain defaults (stop after 3n sweeps without progress) every
    // function of the set is solved to the paper's accuracy 1e-4. Measured: 1.2e-5 on
    // Shekel 7 (its local search stops early), <= 1e-14 on the other nine.
    // Shekel 5 is the sensitive one: before the expected gain was computed
    // as in the reference (model minimised at least 0.1 of the width from
    // the base vertex, the list's best value minus the initial value for an
    // unsplit coordinate), the first sweep followed gains of ~2e-4 into the
    // basin at (6, 6, 6, 6), f = -2.68, and 12 = 3n sweeps passed before the
    // global basin was split; validation/README.md has the trace.
    for t in ALL {
        let mcs =
            Mcs::new(t.lower.to_vec(), t.upper.to_vec(), McsOptions::default()).expect("valid");
        let mut f = |x: &[f64]| (t.f)(x);
        let r = mcs.minimize(&mut f).expect("runs");
        assert!(
            t.error(r.f) <= REL_ERR,
            "{}: f = {} after {r:?}",
            t.name,
            r.f
        );
        assert!(r.evaluations <= mcs.max_evaluations());
        // The basket holds the minimiser found, best first.
        assert_eq!(r.basket[0].f, r.f, "{}", t.name);
    }
}

#[test]
fn without_local_search_no_local_evaluations_are_made() {
    // Local search off: MCS is then the box splitting alone, and the basket
    // holds the base vertices of the boxes that reached level smax. Without
    // the local search the sweeps refine slowly (measured: Branin error
    // 2.9e-2 after 200 and after 2000 evaluations; see validation/README.md),
    // so this checks the bookkeeping, not an accuracy.
    let options = McsOptions::default().with_local_steps(0);
    let t = railwear_mcs::test_functions::BRANIN;
    let mcs = Mcs::new(t.lower.to_vec(), t.upper.to_vec(), options).expect("valid");
    let mut f = |x: &[f64]| (t.f)(x);
    let r = mcs.minimize(&mut f).expect("runs");
    assert_eq!(r.local_searches, 0);
    assert_eq!(r.local_evaluations, 0);
    assert!(!r.basket.is_empty());
    assert!(
        r.basket.windows(2).all(|w| w[0].f <= w[1].f),
        "basket sorted"
    );
    // The best basket point is a base vertex, so at least as bad as the best.
    assert!(r.basket[0].f >= r.f);
}
