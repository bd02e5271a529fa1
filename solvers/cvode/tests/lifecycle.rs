//! Creating, re-initialising and dropping CVODE many times.

use railwear_cvode::Cvode;
use railwear_ode::{Integrator, IntegratorCore, Options};
use railwear_validation::{ForcedOscillator, Rober};

/// Resident set size of this process [bytes], from /proc (Linux).
fn resident_bytes() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

/// One short ROBER run on `cvode`; returns y3 at t = 40.
#[expect(
    clippy::unwrap_used,
    reason = "test helper: a failure is the test failing"
)]
fn cycle(cvode: &mut Cvode) -> f64 {
    cvode.set_stop_times(&[1.0, 10.0]).unwrap();
    cvode.init(&Rober, 0.0, &Rober::Y0).unwrap();
    cvode.advance_to(&Rober, 40.0).unwrap();
    cvode.state()[2]
}

/// 1000 init/solve cycles reusing one integrator (CVodeReInit), then 1000
/// create/solve/drop cycles, all giving bitwise the same answer. Memory
/// does not grow: each cycle allocates CVODE memory, three vectors, a 3x3
/// matrix and its solver (several kB), so a leak of any of them would add
/// megabytes over 1000 cycles; the bound on the growth of the resident set
/// after a warm-up is 1 MB (measured: see the printout). This test is alone
/// in its file, so that no other test allocates in the same process
/// meanwhile. (Under valgrind the resident set is not a measure of leaks:
/// its allocator holds freed blocks back. Valgrind's own leak check of
/// 1000 cycles of each kind found nothing lost.)
#[test]
fn many_cycles_without_leaks() {
    let mut reused = Cvode::new(Options::default().with_tolerances(1e-6, 1e-10));
    let reference = cycle(&mut reused);
    for _ in 0..100 {
        assert_eq!(cycle(&mut reused).to_bits(), reference.to_bits());
        let mut fresh = Cvode::new(Options::default().with_tolerances(1e-6, 1e-10));
        assert_eq!(cycle(&mut fresh).to_bits(), reference.to_bits());
    }
    let before = resident_bytes();
    for _ in 0..1000 {
        assert_eq!(cycle(&mut reused).to_bits(), reference.to_bits());
    }
    for _ in 0..1000 {
        let mut fresh = Cvode::new(Options::default().with_tolerances(1e-6, 1e-10));
        assert_eq!(cycle(&mut fresh).to_bits(), reference.to_bits());
    }
    // A dimension change frees the old SUNDIALS objects and creates new ones.
    let o = ForcedOscillator::default();
    for _ in 0..1000 {
        reused.init(&o, 0.0, &o.y0).unwrap();
        reused.advance_to(&o, 1e-3).unwrap();
        cycle(&mut reused);
    }
    if let (Some(before), Some(after)) = (before, resident_bytes()) {
        let growth = after.saturating_sub(before);
        println!("resident set: {before} -> {after} bytes (+{growth})");
        assert!(growth < 1 << 20, "grew by {growth} bytes");
    }
}
