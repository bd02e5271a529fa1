//! No allocation inside a step of the explicit methods (RK4, Dormand-Prince):
//! the workspace is allocated once, in `init`. (Implicit Euler has its own
//! allocation test, per Jacobian path.)
//!
//! A counting global allocator (this test binary only) wraps the system
//! allocator; the test counts allocations made by `step`, `advance_to`,
//! `interpolate` and `restart` after `init`. Implementing `GlobalAlloc` needs
//! `unsafe`, allowed here and nowhere in the library.
#![allow(unsafe_code)]
// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

use railwear_methods::Method;
use railwear_ode::{Integrator, Options};
use railwear_validation::PiecewiseForcing;
use railwear_validation::fixtures::{BREAKS, piecewise};

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: defers to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Zero allocations after `init` over a run with 5 stop-time restarts, an
/// explicit restart and interpolations: RK4 at a fixed step of 1e-5 s
/// (2000 steps), Dormand-Prince at rtol 1e-8, atol 1e-14 (about 700 steps
/// with rejections). One test, so that the harness runs nothing else in
/// this binary meanwhile.
#[test]
fn stepping_does_not_allocate() {
    let (p, y0) = piecewise();
    let runs = [
        (Method::Rk4, Options::default().with_fixed_step(1e-5)),
        (
            Method::Dopri5,
            Options::default().with_tolerances(1e-8, 1e-14),
        ),
    ];
    for (method, options) in runs {
        let mut r = method.build::<PiecewiseForcing>(options);
        r.set_stop_times(&BREAKS).unwrap();
        r.init(&p, 0.0, &y0).unwrap();
        let mut y = vec![0.0; 4];
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        // The counter is live: init allocated the workspace.
        assert!(before > 0);
        r.advance_to(&p, 0.01).unwrap();
        r.restart(&p).unwrap();
        while r.time() < 0.02 {
            let s = r.step(&p, 0.02).unwrap();
            r.interpolate(0.5 * (s.t_start + s.t_end), &mut y).unwrap();
        }
        let after = ALLOCATIONS.load(Ordering::Relaxed);
        assert_eq!(after - before, 0, "{method}");
        let st = r.statistics();
        match method {
            Method::Rk4 => assert_eq!(st.steps, 2000),
            _ => assert!(st.steps > 500 && st.rejected_steps > 0, "{method}: {st:?}"),
        }
    }
}
