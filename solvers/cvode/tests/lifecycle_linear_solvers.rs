//! Creating, re-initialising and dropping CVODE with the band, KLU and
//! GMRES linear solvers many times, across pattern changes (alone in its
//! file for the same reason as `lifecycle.rs`: no other test allocates in
//! the process meanwhile).
// Test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

use railwear_cvode::{Bandwidths, Cvode, CvodeLinearSolver, CvodeSettings, GmresPreconditioner};
use railwear_ode::IntegratorCore;
use railwear_ode::{Integrator, Options};
use railwear_validation::{Brusselator1d, MovingCoupling};

/// Resident set size of this process [bytes], from /proc (Linux).
fn resident_bytes() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

/// The solvers cycled: each with its own SUNDIALS objects (band matrix and
/// solver, CSC matrix and KLU, SPGMR with CVODE's band preconditioner or
/// the wrapper's Jacobi).
const SOLVERS: [CvodeLinearSolver; 4] = [
    CvodeLinearSolver::Band {
        bandwidths: Bandwidths::FromPattern,
    },
    CvodeLinearSolver::Klu,
    CvodeLinearSolver::Gmres {
        preconditioner: GmresPreconditioner::Band,
        bandwidths: Bandwidths::FromPattern,
        max_krylov: 0,
    },
    CvodeLinearSolver::Gmres {
        preconditioner: GmresPreconditioner::Jacobi,
        bandwidths: Bandwidths::FromPattern,
        max_krylov: 0,
    },
];

/// A short run of the moving coupling over 2 stop times, where the pattern
/// (and for band and the band preconditioner, the bandwidth; for KLU, the
/// nnz) changes at each, so every re-set-up path allocates and frees.
/// Returns the wheel state at the end.
fn cycle(cvode: &mut Cvode, m: &MovingCoupling) -> f64 {
    let y0: Vec<f64> = (0..=m.nodes)
        .map(|i| f64::from(u8::from(i == m.nodes)))
        .collect();
    let t_end = 2.5 * m.segment;
    cvode.set_stop_times(&m.stop_times(t_end)).unwrap();
    cvode.init(m, 0.0, &y0).unwrap();
    cvode.advance_to(m, t_end).unwrap();
    cvode.state()[m.nodes]
}

fn new_cvode(solver: CvodeLinearSolver) -> Cvode {
    Cvode::with_settings(
        Options::default().with_tolerances(1e-5, 1e-8),
        CvodeSettings::default().with_linear_solver(solver),
    )
}

/// For each solver: 30 init/solve cycles reusing one integrator
/// (CVodeReInit, and a re-set-up at every stop time), 30 create/solve/drop
/// cycles, and 7 cycles alternating with a dimension change (a 10-state
/// Brusselator), all bitwise reproducible (`LIFECYCLE_CYCLES=N` runs N
/// instead of 30, as for the valgrind run). The resident set may grow
/// by at most 1 MB after a warm-up: a fresh cycle allocates CVODE's memory
/// (about 20 vectors of 41 states), the matrix and the solver's workspace,
/// over 10 kB, so losing them in each of the 120 fresh cycles would pass
/// the bound; smaller leaks (a re-set-up's matrix) are for valgrind, whose
/// leak check of this test is recorded in validation/README.md.
#[test]
fn many_cycles_of_every_linear_solver_without_leaks() {
    let m = MovingCoupling {
        nodes: 40,
        ..MovingCoupling::default()
    };
    let cycles = std::env::var("LIFECYCLE_CYCLES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(30);
    let small = Brusselator1d::new(5);
    let mut before = None;
    for (k, solver) in SOLVERS.into_iter().enumerate() {
        let mut reused = new_cvode(solver);
        let reference = cycle(&mut reused, &m);
        for _ in 0..10 {
            assert_eq!(cycle(&mut reused, &m).to_bits(), reference.to_bits());
            assert_eq!(
                cycle(&mut new_cvode(solver), &m).to_bits(),
                reference.to_bits()
            );
        }
        if k == 0 {
            before = resident_bytes();
        }
        for _ in 0..cycles {
            assert_eq!(cycle(&mut reused, &m).to_bits(), reference.to_bits());
            assert_eq!(
                cycle(&mut new_cvode(solver), &m).to_bits(),
                reference.to_bits()
            );
        }
        for _ in 0..cycles / 4 {
            // A dimension change frees every SUNDIALS object and builds new ones.
            reused.init(&small, 0.0, &small.initial_state()).unwrap();
            reused.advance_to(&small, 0.1).unwrap();
            assert_eq!(cycle(&mut reused, &m).to_bits(), reference.to_bits());
        }
    }
    // Under valgrind (run with LIFECYCLE_CYCLES set) the resident set is
    // not a measure of leaks: its allocator holds freed blocks back.
    let under_valgrind = std::env::var_os("LIFECYCLE_CYCLES").is_some();
    if let (false, Some(before), Some(after)) = (under_valgrind, before, resident_bytes()) {
        let growth = after.saturating_sub(before);
        println!("resident set: {before} -> {after} bytes (+{growth})");
        assert!(growth < 1 << 20, "grew by {growth} bytes");
    }
}
