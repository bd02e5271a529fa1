//! The band, KLU and GMRES linear solvers against the dense one and against
//! exact or published solutions.
//!
//! The linear solver changes only how Newton's linear systems are solved.
//! The band LU pivots like the dense one (LAPACK-style partial pivoting), so
//! on the same Jacobian it gives bitwise the dense path's steps (measured:
//! identical results). KLU solves to round-off too, but in another
//! elimination order: the round-off differs, CVODE's error test sees
//! slightly different estimates and after a few hundred steps the step
//! sequences part, so its error is of the dense path's size, not equal to
//! it. GMRES solves inexactly (to CVODE's linear tolerance, 0.05 of the
//! nonlinear one): the same. Every bound
//! below is a measured value (SUNDIALS 6.4.1, x86-64) with a stated margin.
// Test code: a failed unwrap is a failed test; `Faulty` panics on purpose.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::DMatrix;
use railwear_cvode::{Bandwidths, Cvode, CvodeLinearSolver, CvodeSettings, GmresPreconditioner};
use railwear_ode::IntegratorCore;
use railwear_ode::{AbsTol, Integrator, OdeError, OdeSystem, Options, RhsError, SparsityPattern};
use railwear_validation::{
    Brusselator1d, LinearSystem, MovingCoupling, Rober, VanDerPol, max_abs_error, scaled_max_error,
};

const BAND_FROM_PATTERN: CvodeLinearSolver = CvodeLinearSolver::Band {
    bandwidths: Bandwidths::FromPattern,
};

fn gmres(preconditioner: GmresPreconditioner, bandwidths: Bandwidths) -> CvodeLinearSolver {
    CvodeLinearSolver::Gmres {
        preconditioner,
        bandwidths,
        max_krylov: 0,
    }
}

/// Runs `system` from `y0` at 0 to `t_end` with `solver`; returns the final
/// state and the integrator (for its counters).
fn run<S: OdeSystem>(
    system: &S,
    options: Options,
    solver: CvodeLinearSolver,
    y0: &[f64],
    stop_times: &[f64],
    t_end: f64,
) -> Result<(Vec<f64>, Cvode), OdeError> {
    let mut cvode =
        Cvode::with_settings(options, CvodeSettings::default().with_linear_solver(solver));
    cvode.set_stop_times(stop_times)?;
    cvode.init(system, 0.0, y0)?;
    cvode.advance_to(system, t_end)?;
    Ok((cvode.state().to_vec(), cvode))
}

fn worst_relative(y: &[f64], reference: &[f64]) -> f64 {
    y.iter()
        .zip(reference)
        .map(|(a, b)| ((a - b) / b).abs())
        .fold(0.0, f64::max)
}

/// Every solver usable on a small dense problem: the full band, KLU on the
/// dense pattern, GMRES with the full band preconditioner and with Jacobi.
fn small_problem_solvers(n: usize) -> Vec<CvodeLinearSolver> {
    let full = Bandwidths::Given {
        lower: n - 1,
        upper: n - 1,
    };
    vec![
        CvodeLinearSolver::Band { bandwidths: full },
        CvodeLinearSolver::Klu,
        gmres(GmresPreconditioner::Band, full),
        gmres(GmresPreconditioner::Jacobi, full),
    ]
}

/// ROBER at rtol 1e-8 (the tolerances of `accuracy.rs`): the dense path's
/// worst relative error against the Test Set reference is 1.2e-7. The band
/// solver gives the dense result exactly (measured difference 0); KLU
/// 1.09e-7 (2289 steps against 2273), GMRES with the band preconditioner
/// 1.29e-7 (1742 steps). Bound for all: the dense path's own
/// bound in `accuracy.rs`, 4e-7.
#[test]
fn rober_every_linear_solver_reaches_the_dense_accuracy() {
    let options = Options::default()
        .with_rtol(1e-8)
        .with_atol(AbsTol::PerComponent(vec![1e-16, 1e-22, 1e-16]));
    let (dense, _) = run(
        &Rober,
        options.clone(),
        CvodeLinearSolver::Dense,
        &Rober::Y0,
        &[],
        Rober::T_END,
    )
    .unwrap();
    let dense_error = worst_relative(&dense, &Rober::REFERENCE);
    println!("dense: {dense_error:.2e}");
    // GMRES with the Jacobi preconditioner fails on ROBER to 1e11 (CVODE:
    // CV_ERR_FAILURE, repeated error test failures, at t = 1.9e9): recorded
    // in validation/README.md; the band preconditioner is the one to use.
    let solvers = small_problem_solvers(3);
    for solver in solvers.into_iter().filter(|s| {
        !matches!(
            s,
            CvodeLinearSolver::Gmres {
                preconditioner: GmresPreconditioner::Jacobi,
                ..
            }
        )
    }) {
        let (y, cvode) = run(
            &Rober,
            options.clone(),
            solver,
            &Rober::Y0,
            &[],
            Rober::T_END,
        )
        .unwrap();
        let error = worst_relative(&y, &Rober::REFERENCE);
        let to_dense = worst_relative(&y, &dense);
        println!(
            "{}: {error:.2e} (to dense {to_dense:.1e}), {:?}",
            solver.name(),
            cvode.statistics()
        );
        assert!(error < 4e-7, "{solver:?}: {error}");
        if matches!(solver, CvodeLinearSolver::Band { .. }) {
            assert!(to_dense < 1e-12, "{solver:?}: {to_dense}");
        }
    }
}

/// VDPOL (eps = 1e-6) at rtol = atol = 1e-8: dense 6.9e-7 relative against
/// the Test Set reference; every solver within the dense path's bound of
/// `accuracy.rs`, 2e-6.
#[test]
fn vdpol_every_linear_solver_reaches_the_dense_accuracy() {
    let v = VanDerPol::default();
    let options = Options::default().with_tolerances(1e-8, 1e-8);
    for solver in small_problem_solvers(2) {
        let (y, cvode) = run(
            &v,
            options.clone(),
            solver,
            &VanDerPol::Y0,
            &[],
            VanDerPol::T_END,
        )
        .unwrap();
        let error = worst_relative(&y, &VanDerPol::REFERENCE);
        println!("{}: {error:.2e}, {:?}", solver.name(), cvode.statistics());
        assert!(error < 2e-6, "{solver:?}: {error}");
    }
}

/// A small deterministic generator (64-bit LCG, Knuth's constants) for the
/// random systems below, so that every run draws the same systems.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + self.next() * (hi.ln() - lo.ln())).exp()
    }
}

/// 24 random stable linear systems of dimension 6 (two real eigenvalues
/// from -1 to -1e4, two complex pairs with decay 1 to 100 and frequency 10
/// to 1000 rad/s, mixed by `I + 0.3 R`), over 20 ms, rtol 1e-7, atol 1e-9,
/// against the matrix exponential, in the measure of the workspace's
/// `random_linear` property test (`scaled_max_error` with atol raised by
/// rtol times the state's size). The dense path's largest is the bound's
/// basis: measured largest dense 23, band the same (bitwise, asserted), KLU
/// and GMRES (band and Jacobi preconditioners) as printed. Bound: 1000
/// tolerances, the bound the property test allows CVODE's dense path.
#[test]
fn random_linear_systems_every_linear_solver_matches_the_exponential() {
    let mut rng = Lcg(0x5eed_cafe);
    let (rtol, atol, t_end) = (1e-7, 1e-9, 0.02);
    let mut worst = [0.0f64; 5];
    for _ in 0..24 {
        let reals = [-rng.log_uniform(1.0, 1e4), -rng.log_uniform(1.0, 1e4)];
        let pairs = [
            (-rng.log_uniform(1.0, 100.0), rng.log_uniform(10.0, 1000.0)),
            (-rng.log_uniform(1.0, 100.0), rng.log_uniform(10.0, 1000.0)),
        ];
        let q = DMatrix::from_fn(6, 6, |i, j| {
            f64::from(u8::from(i == j)) + 0.3 * (2.0 * rng.next() - 1.0)
        });
        let system = LinearSystem::from_spectrum(&reals, &pairs, &q).unwrap();
        let y0: Vec<f64> = (0..6).map(|_| 2.0 * rng.next() - 1.0).collect();
        let exact = system.exact(t_end, &y0);
        let size = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let options = Options::default().with_tolerances(rtol, atol);
        let mut solvers = vec![CvodeLinearSolver::Dense];
        solvers.extend(small_problem_solvers(6));
        let mut dense = Vec::new();
        for (k, solver) in solvers.into_iter().enumerate() {
            let (y, _) = run(&system, options.clone(), solver, &y0, &[], t_end).unwrap();
            let error = scaled_max_error(&y, &exact, rtol, atol + rtol * size);
            worst[k] = worst[k].max(error);
            if k == 0 {
                dense.clone_from(&y);
            } else if k == 1 {
                // Band: the dense path's result.
                assert!(
                    max_abs_error(&y, &dense) < 1e-12 * size.max(1.0),
                    "{solver:?}"
                );
            }
        }
    }
    println!("worst scaled errors (dense, band, klu, gmres-band, gmres-jacobi): {worst:?}");
    assert!(worst.iter().all(|&w| w < 1000.0), "{worst:?}");
}

/// The Brusselator on `points` grid points at rtol = atol = `tol`, and a
/// reference by the band solver at rtol = atol = 1e-11.
fn brusselator_reference(b: &Brusselator1d) -> Vec<f64> {
    let options = Options::default().with_tolerances(1e-11, 1e-11);
    run(
        b,
        options,
        BAND_FROM_PATTERN,
        &b.initial_state(),
        &[],
        Brusselator1d::T_END,
    )
    .unwrap()
    .0
}

/// The sparse solvers on the problem they are for.
fn sparse_solvers() -> Vec<CvodeLinearSolver> {
    vec![
        BAND_FROM_PATTERN,
        CvodeLinearSolver::Klu,
        gmres(GmresPreconditioner::Band, Bandwidths::FromPattern),
        gmres(GmresPreconditioner::Jacobi, Bandwidths::FromPattern),
        gmres(GmresPreconditioner::None, Bandwidths::FromPattern),
    ]
}

/// The Brusselator on 100 grid points (200 states) at rtol = atol = 1e-6,
/// where the dense solver is still affordable: every solver's largest
/// absolute error against the tight reference (band, 1e-11) is of the
/// dense path's size. Measured: dense 1.4e-5; band bitwise the dense
/// result; KLU 1.4e-5 (5.8e-15 from dense); GMRES with the band
/// preconditioner 4.5e-5 (196 steps), with Jacobi 7.9e-5 (405 steps), with
/// none 3.5e-5 (309 steps). Bound: 5 times the dense path's error for the direct
/// solvers and band-preconditioned GMRES (its inexact linear solves shift
/// the step sequence; 1.4e-5 is already 14 tolerances), 10 times for the
/// weak preconditioners (Jacobi, none), whose Krylov iterations stop at
/// the linear tolerance far from the Newton solution more often.
#[test]
fn brusselator_200_states_every_solver_reaches_the_dense_accuracy() {
    let b = Brusselator1d::new(100);
    let reference = brusselator_reference(&b);
    let options = Options::default().with_tolerances(1e-6, 1e-6);
    let y0 = b.initial_state();
    let t_end = Brusselator1d::T_END;
    let (dense, _) = run(
        &b,
        options.clone(),
        CvodeLinearSolver::Dense,
        &y0,
        &[],
        t_end,
    )
    .unwrap();
    let dense_error = max_abs_error(&dense, &reference);
    println!("dense: {dense_error:.2e}");
    for solver in sparse_solvers() {
        let (y, cvode) = run(&b, options.clone(), solver, &y0, &[], t_end).unwrap();
        let error = max_abs_error(&y, &reference);
        println!(
            "{solver:?}: {error:.2e} (to dense {:.1e}), {:?}, {:?}",
            max_abs_error(&y, &dense),
            cvode.statistics(),
            cvode.linear_solver_statistics()
        );
        let weak = matches!(
            solver,
            CvodeLinearSolver::Gmres {
                preconditioner: GmresPreconditioner::Jacobi | GmresPreconditioner::None,
                ..
            }
        );
        let factor = if weak { 10.0 } else { 5.0 };
        assert!(error < factor * dense_error, "{solver:?}: {error}");
        if matches!(solver, CvodeLinearSolver::Band { .. }) {
            assert!(max_abs_error(&y, &dense) < 1e-12, "{solver:?}");
        }
    }
}

/// The 2 000-state Brusselator (1 000 grid points) at rtol = atol = 1e-6 by
/// band, KLU and GMRES with the band preconditioner: all within the
/// accuracy the dense path reaches (measured against the band reference at
/// 1e-11: band 4.0e-6, KLU the same to 1e-13, GMRES 5.2e-5; the dense path,
/// in the ignored test below, 4.0e-6). Bound: 1e-4. GMRES with the Jacobi
/// preconditioner or none is left out: at this size `gamma c` reaches 1e3
/// and a diagonal (or no) preconditioner leaves GMRES's 5 Krylov vectors
/// far from converging, so CVODE cuts the step down (measured: 3 883 and
/// 5 866 steps, 12 s and 25 s, errors 3.5e-4 and 6.8e-4, against 193
/// steps and 0.2 s for band); see validation/README.md.
#[test]
fn brusselator_2000_states_band_klu_and_gmres_agree() {
    let b = Brusselator1d::new(1000);
    assert_eq!(b.dim(), 2000);
    let reference = brusselator_reference(&b);
    let options = Options::default().with_tolerances(1e-6, 1e-6);
    let y0 = b.initial_state();
    for solver in [
        BAND_FROM_PATTERN,
        CvodeLinearSolver::Klu,
        gmres(GmresPreconditioner::Band, Bandwidths::FromPattern),
    ] {
        let (y, cvode) = run(&b, options.clone(), solver, &y0, &[], Brusselator1d::T_END).unwrap();
        let error = max_abs_error(&y, &reference);
        println!("{solver:?}: {error:.2e}, {:?}", cvode.statistics());
        assert!(error < 1e-4, "{solver:?}: {error}");
    }
}

/// The dense solver on the 2 000-state Brusselator, for comparison with
/// the test above (slow: about 2000^3 / 3 flops per factorisation). Run
/// with `cargo nextest run -p railwear-cvode --run-ignored only
/// brusselator_2000_states_dense`.
#[test]
#[ignore = "dense LU of 2000 states: tens of seconds"]
fn brusselator_2000_states_dense() {
    let b = Brusselator1d::new(1000);
    let reference = brusselator_reference(&b);
    let options = Options::default().with_tolerances(1e-6, 1e-6);
    let y0 = b.initial_state();
    let (dense, cvode) = run(
        &b,
        options,
        CvodeLinearSolver::Dense,
        &y0,
        &[],
        Brusselator1d::T_END,
    )
    .unwrap();
    let error = max_abs_error(&dense, &reference);
    println!("dense: {error:.2e}, {:?}", cvode.statistics());
    assert!(error < 1e-4, "{error}");
}

/// The exact solution of the moving coupling: the matrix exponential piece
/// by piece between the stop times.
fn moving_coupling_exact(m: &MovingCoupling, y0: &[f64], stops: &[f64], t_end: f64) -> Vec<f64> {
    let mut y = y0.to_vec();
    let mut t = 0.0;
    for &t_next in stops.iter().chain(std::iter::once(&t_end)) {
        let piece = LinearSystem::new(m.matrix(t)).unwrap();
        y = piece.exact(t_next - t, &y);
        t = t_next;
    }
    y
}

/// A Jacobian pattern that changes at every stop time (the coupling moves
/// along the chain, touching one node and two nodes in turn, so the nnz
/// changes too), over 11 segments: every solver re-sets-up at each restart
/// and matches the exact solution. rtol 1e-8, atol 1e-10 on a state of
/// size 1. Measured worst absolute errors: dense 1.2e-8, band 1.2e-8, KLU
/// 1.2e-8 (to round-off the dense path's), GMRES 1e-8 to 2e-8. Bound:
/// 1e-7. Also checks that the key change was seen: after the run, a wrong
/// pattern would have made the Jacobian evaluation fail
/// (`MovingCoupling::sparse_jacobian` refuses a values slice of the wrong
/// length), and the restarts are counted.
#[test]
fn pattern_changing_at_stop_times_is_followed_by_every_solver() {
    let m = MovingCoupling::default();
    let t_end = 11.5 * m.segment;
    let stops = m.stop_times(t_end);
    assert_eq!(stops.len(), 11);
    let y0: Vec<f64> = (0..=m.nodes)
        .map(|i| if i == m.nodes { 1.0 } else { 0.0 })
        .collect();
    let exact = moving_coupling_exact(&m, &y0, &stops, t_end);
    let options = Options::default().with_tolerances(1e-8, 1e-10);
    let mut solvers = vec![CvodeLinearSolver::Dense];
    solvers.extend([
        BAND_FROM_PATTERN,
        CvodeLinearSolver::Klu,
        gmres(GmresPreconditioner::Band, Bandwidths::FromPattern),
        gmres(GmresPreconditioner::Jacobi, Bandwidths::FromPattern),
    ]);
    for solver in solvers {
        let (y, cvode) = run(&m, options.clone(), solver, &y0, &stops, t_end).unwrap();
        let error = max_abs_error(&y, &exact);
        println!("{solver:?}: {error:.2e}, {:?}", cvode.statistics());
        assert!(error < 1e-7, "{solver:?}: {error}");
        assert_eq!(cvode.statistics().restarts, 11);
    }
}

/// A system whose pattern key changes at a time that is not a stop time
/// breaks the contract: the Jacobian evaluation past that time is refused
/// (recoverably), so CVODE cannot continue with the old pattern and the
/// run ends in a typed error naming the key change, not in wrong values.
#[test]
fn pattern_key_changing_between_stop_times_is_an_error() {
    let m = MovingCoupling::default();
    let y0: Vec<f64> = (0..=m.nodes)
        .map(|i| f64::from(u8::from(i == m.nodes)))
        .collect();
    let options = Options::default().with_tolerances(1e-8, 1e-10);
    let result = run(
        &m,
        options,
        CvodeLinearSolver::Klu,
        &y0,
        &[],
        3.0 * m.segment,
    );
    match result {
        Err(OdeError::RhsFailed {
            source: RhsError::Failed(text),
            ..
        }) => assert!(text.contains("pattern key changed"), "{text}"),
        other => panic!(
            "expected the key change to be refused, got {:?}",
            other.map(|r| r.0)
        ),
    }
}

/// A system that says nothing about its Jacobian.
struct Opaque;

impl OdeSystem for Opaque {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        for (d, v) in dydt.iter_mut().zip(y) {
            *d = -1e3 * v;
        }
        Ok(())
    }
}

/// What each solver needs and does not get is a typed error from `init`
/// naming it; out-of-range settings name the setting.
#[test]
fn missing_jacobian_or_pattern_is_a_typed_error() {
    let y0 = [1.0; 4];
    let init = |solver: CvodeLinearSolver| {
        let mut cvode = Cvode::with_settings(
            Options::default(),
            CvodeSettings::default().with_linear_solver(solver),
        );
        cvode.init(&Opaque, 0.0, &y0)
    };
    assert!(matches!(
        init(CvodeLinearSolver::Klu),
        Err(OdeError::LinearSolverNeeds { needs, .. }) if needs.contains("analytic Jacobian")
    ));
    assert!(matches!(
        init(BAND_FROM_PATTERN),
        Err(OdeError::LinearSolverNeeds { needs, .. }) if needs.contains("jacobian_pattern")
    ));
    assert!(matches!(
        init(gmres(GmresPreconditioner::Jacobi, Bandwidths::FromPattern)),
        Err(OdeError::LinearSolverNeeds { .. })
    ));
    assert!(matches!(
        init(CvodeLinearSolver::Band {
            bandwidths: Bandwidths::Given { lower: 4, upper: 0 }
        }),
        Err(OdeError::InvalidOption { name: "band_lower", value, .. }) if value == 4.0
    ));
    assert!(matches!(
        init(CvodeLinearSolver::Gmres {
            preconditioner: GmresPreconditioner::None,
            bandwidths: Bandwidths::FromPattern,
            max_krylov: 501,
        }),
        Err(OdeError::InvalidOption { name: "max_krylov", value, .. }) if value == 501.0
    ));
    // With given bandwidths the band solver and band preconditioner work
    // on CVODE's own difference quotients, and unpreconditioned GMRES needs
    // nothing at all.
    for solver in [
        CvodeLinearSolver::Band {
            bandwidths: Bandwidths::Given { lower: 1, upper: 1 },
        },
        gmres(
            GmresPreconditioner::Band,
            Bandwidths::Given { lower: 0, upper: 0 },
        ),
        gmres(GmresPreconditioner::None, Bandwidths::FromPattern),
    ] {
        let (y, cvode) = run(&Opaque, Options::default(), solver, &y0, &[], 1e-2).unwrap();
        // y = exp(-10) at t = 1e-2; rtol 1e-6 (the default).
        let exact = (-10.0f64).exp();
        assert!((y[0] - exact).abs() < 1e-8, "{solver:?}: {}", y[0]);
        if matches!(solver, CvodeLinearSolver::Band { .. }) {
            // CVODE's band difference quotients: ml + mu + 1 = 3
            // right-hand sides per Jacobian.
            let s = cvode.statistics();
            assert_eq!(s.jacobian_rhs_evaluations, 3 * s.jacobian_evaluations);
        }
    }
}

/// A chain whose sparse Jacobian fails, returns NaN or panics past a
/// time: the failures reach the caller as they do on the dense path.
struct Faulty {
    mode: u8,
}

impl OdeSystem for Faulty {
    fn dim(&self) -> usize {
        3
    }
    fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        dydt[0] = -1e4 * y[0] + y[1];
        dydt[1] = -y[1] + y[2];
        dydt[2] = -y[2];
        Ok(())
    }
    fn jacobian_pattern(&self, _t: f64) -> Option<SparsityPattern> {
        SparsityPattern::from_entries(3, &[(0, 0), (0, 1), (1, 1), (1, 2), (2, 2)]).ok()
    }
    fn has_sparse_jacobian(&self) -> bool {
        true
    }
    fn sparse_jacobian(&self, _t: f64, _y: &[f64], values: &mut [f64]) -> Result<(), RhsError> {
        match self.mode {
            0 => Err(RhsError::Failed("no Jacobian here".into())),
            1 => {
                values.copy_from_slice(&[-1e4, 1.0, f64::NAN, 1.0, -1.0]);
                Ok(())
            }
            _ => panic!("sparse Jacobian exploded"),
        }
    }
}

/// Failures in the sparse Jacobian, through band, KLU and GMRES (`J v`):
/// an error or a NaN is recoverable, so CVODE gives up with the system's
/// error (`RhsFailed`); a panic is caught at the FFI boundary and named.
#[test]
fn sparse_jacobian_failures_and_panics_are_typed_errors() {
    let y0 = [1.0, 1.0, 1.0];
    for solver in [
        BAND_FROM_PATTERN,
        CvodeLinearSolver::Klu,
        gmres(GmresPreconditioner::Jacobi, Bandwidths::FromPattern),
    ] {
        for mode in 0..3 {
            let system = Faulty { mode };
            let result = run(&system, Options::default(), solver, &y0, &[], 1.0);
            let Err(OdeError::RhsFailed { source, .. }) = result.map(|r| r.0) else {
                panic!("{solver:?} mode {mode}: expected RhsFailed");
            };
            match (mode, source) {
                (0, RhsError::Failed(text)) => assert_eq!(text, "no Jacobian here"),
                (1, RhsError::NonFinite { index }) => assert_eq!(index, 2),
                (2, RhsError::Failed(text)) => {
                    assert!(text.starts_with("panic in sparse Jacobian"), "{text}");
                }
                (mode, other) => panic!("{solver:?} mode {mode}: {other:?}"),
            }
        }
    }
}

/// The settings parse from their command-line names, and nothing else does.
#[test]
fn linear_solver_names_parse() {
    for name in ["dense", "band", "klu", "gmres"] {
        let solver: CvodeLinearSolver = name.parse().unwrap();
        assert_eq!(solver.name(), name);
    }
    assert!("lu".parse::<CvodeLinearSolver>().is_err());
}
