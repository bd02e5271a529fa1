//! Stop times: exact landings, the left branch at the stop time, restarts.

use std::cell::Cell;

use nalgebra::DMatrix;
use railwear_cvode::Cvode;
use railwear_ode::{Integrator, IntegratorCore, Landing, OdeSystem, Options, RhsError};
use railwear_validation::{ForcedOscillator, LinearSystem, PiecewiseForcing, scaled_max_error};

const BREAKS: [f64; 3] = [0.1, 0.25, 0.7];

/// A 1.6 Hz damped oscillator (omega = 10 rad/s, zeta = 0.05) forced by a
/// piecewise-constant force that jumps at [`BREAKS`].
#[expect(
    clippy::unwrap_used,
    reason = "test fixture built from constant, valid data"
)]
fn piecewise() -> PiecewiseForcing {
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -100.0, -1.0]);
    let system = LinearSystem::new(a).unwrap();
    let forcing = vec![
        vec![0.0, 1.0],
        vec![0.0, -3.0],
        vec![0.0, 2.0],
        vec![0.0, 0.0],
    ];
    PiecewiseForcing::new(system, BREAKS.to_vec(), forcing).unwrap()
}

const RTOL: f64 = 1e-10;
const ATOL: f64 = 1e-12;

/// Every stop time is landed on bitwise, each landing is reported as
/// `StopTime` and counted as a restart, the limit is a `Limit` landing and
/// no restart, and the end state matches the piecewise exact solution.
///
/// Tolerance: measured scaled error (1 = within tolerance) 100 at t = 1 s
/// after 587 steps; the global error is this multiple of the local
/// tolerance, as on the smooth problems (accuracy.rs, 26 to 218). Bound 500
/// (5x).
#[test]
fn lands_on_every_stop_time_bitwise() {
    let p = piecewise();
    let mut cvode = Cvode::new(Options::default().with_tolerances(RTOL, ATOL));
    cvode.set_stop_times(&BREAKS).unwrap();
    cvode.init(&p, 0.0, &[0.0, 0.0]).unwrap();
    let mut landings = Vec::new();
    loop {
        let step = cvode.step(&p, 1.0).unwrap();
        assert_eq!(step.t_end, cvode.time());
        assert!(step.t_start < step.t_end);
        match step.landing {
            Landing::StopTime => landings.push(step.t_end),
            Landing::Limit => {
                assert_eq!(step.t_end.to_bits(), 1.0f64.to_bits());
                break;
            }
            Landing::Interior => assert!(BREAKS.iter().all(|&b| step.t_end != b)),
        }
    }
    let bits: Vec<u64> = landings.iter().map(|t| t.to_bits()).collect();
    let expected: Vec<u64> = BREAKS.iter().map(|t| t.to_bits()).collect();
    assert_eq!(bits, expected);
    let stats = cvode.statistics();
    assert_eq!(stats.restarts, 3);
    let exact = p.exact(0.0, &[0.0, 0.0], 1.0);
    let err = scaled_max_error(cvode.state(), &exact, RTOL, ATOL);
    println!("scaled error {err:.3e}, {stats:?}");
    assert!(err < 500.0, "scaled error {err}");
}

/// `advance_to` passes through the stop times on its way (the state at
/// every target matches the exact solution, bound as above) and a stop
/// time beyond the target is not landed on.
#[test]
fn advance_to_honours_stop_times() {
    let p = piecewise();
    let mut cvode = Cvode::new(Options::default().with_tolerances(RTOL, ATOL));
    cvode.set_stop_times(&BREAKS).unwrap();
    cvode.init(&p, 0.0, &[0.0, 0.0]).unwrap();
    for &t in &[0.1, 0.2, 0.25, 0.69, 0.7] {
        cvode.advance_to(&p, t).unwrap();
        assert_eq!(cvode.time().to_bits(), t.to_bits());
        let exact = p.exact(0.0, &[0.0, 0.0], t);
        let err = scaled_max_error(cvode.state(), &exact, RTOL, ATOL);
        assert!(err < 500.0, "t = {t}: scaled error {err}");
    }
    // Three stop times reached (0.1, 0.25, 0.7); 0.2 and 0.69 are limits.
    assert_eq!(cvode.statistics().restarts, 3);
}

/// Watches which branch the integrator evaluates around the stop time
/// `STOP` of a piecewise system.
struct Watch {
    inner: PiecewiseForcing,
    stop: f64,
    landed: Cell<bool>,
    /// Left-branch evaluations exactly at the stop time before landing.
    left_at_stop: Cell<u32>,
    /// Evaluations on the wrong side: right branch at or after the stop time
    /// before landing, or left branch anywhere else.
    wrong: Cell<u32>,
}

impl OdeSystem for Watch {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        if !self.landed.get() && t >= self.stop {
            self.wrong.set(self.wrong.get() + 1);
        }
        self.inner.rhs(t, y, dydt)
    }
    fn rhs_left(&self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        if !self.landed.get() && t == self.stop {
            self.left_at_stop.set(self.left_at_stop.get() + 1);
        } else {
            self.wrong.set(self.wrong.get() + 1);
        }
        self.inner.rhs_left(t, y, dydt)
    }
    fn has_jacobian(&self) -> bool {
        true
    }
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut [f64]) -> Result<(), RhsError> {
        self.inner.jacobian(t, y, jac)
    }
}

/// The step that lands on a stop time is cut by CVODE to end there, and its
/// Newton iterations evaluate f at the stop time itself: those evaluations
/// must use the left branch, and after the landing the right branch.
#[test]
fn left_branch_at_the_stop_time() {
    let w = Watch {
        inner: piecewise(),
        stop: BREAKS[0],
        landed: Cell::new(false),
        left_at_stop: Cell::new(0),
        wrong: Cell::new(0),
    };
    let mut cvode = Cvode::new(Options::default().with_tolerances(RTOL, ATOL));
    cvode.set_stop_times(&[w.stop]).unwrap();
    cvode.init(&w, 0.0, &[0.0, 0.0]).unwrap();
    loop {
        let step = cvode.step(&w, 0.2).unwrap();
        if step.landing == Landing::StopTime {
            w.landed.set(true);
        }
        if step.landing == Landing::Limit {
            break;
        }
    }
    println!(
        "left-branch evaluations at the stop time: {}",
        w.left_at_stop.get()
    );
    assert!(
        w.left_at_stop.get() > 0,
        "the end stage was never at the stop time"
    );
    assert_eq!(w.wrong.get(), 0);
}

/// `restart` forgets the history and continues from the current state: the
/// oscillator restarted every 2 ms stays as accurate as without restarts
/// (bound 500 times the tolerance, as in accuracy.rs; measured 116, against
/// 58 without restarts in accuracy.rs at the same tolerances) and counts
/// every restart.
#[test]
fn restart_continues_from_the_current_state() {
    let o = ForcedOscillator::default();
    let (rtol, atol) = (1e-8, 1e-10);
    let mut cvode = Cvode::new(Options::default().with_tolerances(rtol, atol));
    cvode.init(&o, 0.0, &o.y0).unwrap();
    for k in 1..=10 {
        cvode.advance_to(&o, 0.002 * f64::from(k)).unwrap();
        cvode.restart(&o).unwrap();
    }
    let err = scaled_max_error(cvode.state(), &o.exact(0.02), rtol, atol);
    let stats = cvode.statistics();
    println!("scaled error {err:.1}, {stats:?}");
    assert!(err < 500.0, "scaled error {err}");
    assert_eq!(stats.restarts, 10);
}

/// Stop times at or before the current time are ignored; a new list can be
/// set in the middle of an integration.
#[test]
fn past_stop_times_are_ignored() {
    let p = piecewise();
    let mut cvode = Cvode::new(Options::default().with_tolerances(RTOL, ATOL));
    cvode.init(&p, 0.0, &[0.0, 0.0]).unwrap();
    cvode.advance_to(&p, 0.3).unwrap();
    cvode.set_stop_times(&BREAKS).unwrap();
    cvode.advance_to(&p, 1.0).unwrap();
    // Only 0.7 lies ahead of t = 0.3.
    assert_eq!(cvode.statistics().restarts, 1);
}

/// Limits closer together than CVODE's round-off window (100 ulp of t):
/// every step lands on its limit bitwise, time never goes backwards, and
/// the integration continues to the exact end state (bound 500 times the
/// tolerance, as in accuracy.rs).
#[test]
fn limits_within_round_off_of_each_other() {
    let o = ForcedOscillator::default();
    let (rtol, atol) = (1e-8, 1e-10);
    let mut cvode = Cvode::new(Options::default().with_tolerances(rtol, atol));
    cvode.init(&o, 0.0, &o.y0).unwrap();
    cvode.advance_to(&o, 0.01).unwrap();
    let ulp = f64::EPSILON * 0.01;
    let mut t = 0.01;
    for k in 1..=200 {
        let limit = 0.01 + f64::from(k) * 7.0 * ulp;
        let step = cvode.step(&o, limit).unwrap();
        assert_eq!(step.landing, Landing::Limit);
        assert_eq!(step.t_end.to_bits(), limit.to_bits());
        assert!(step.t_end > t);
        t = step.t_end;
    }
    cvode.advance_to(&o, 0.02).unwrap();
    let err = scaled_max_error(cvode.state(), &o.exact(0.02), rtol, atol);
    assert!(err < 500.0, "scaled error {err}");
}
