//! No allocation inside a step: the workspace is allocated once, in `init`.
//!
//! A counting global allocator (this test binary only) wraps the system
//! allocator; the test counts allocations made by `step`, `advance_to`,
//! `interpolate` and `restart` after `init`. Implementing `GlobalAlloc` needs
//! `unsafe`, allowed here and nowhere in the library.
#![allow(unsafe_code)]
// Test code: a failed unwrap or expect is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

use common::{BREAKS, piecewise};
use railwear_dopri5::Dopri5;
use railwear_ode::{Integrator, IntegratorCore, Options};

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

/// Zero allocations over 700 steps and 21 rejections with 5 stop-time
/// restarts, an explicit restart and interpolations (the test harness runs this binary's single
/// test alone, so nothing else allocates meanwhile).
#[test]
fn stepping_does_not_allocate() {
    let (p, y0) = piecewise();
    let mut r = Dopri5::new(Options::default().with_tolerances(1e-8, 1e-14));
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
    assert_eq!(after - before, 0);
    assert!(r.statistics().steps > 500);
    assert!(r.statistics().rejected_steps > 0);
}
