//! Dense output: CVODE's interpolating polynomial inside the last step.

use railwear_cvode::Cvode;
use railwear_ode::{Integrator, IntegratorCore, Landing, OdeError, Options, solve_at};
use railwear_validation::{ForcedOscillator, scaled_max_error};

const RTOL: f64 = 1e-9;
const ATOL: f64 = 1e-11;

/// Amplitudes of the oscillator's x and x' over the first 20 ms (from the
/// exact solution): errors are measured relative to these, because the
/// componentwise scaled error blows up where a component crosses zero.
fn amplitudes(o: &ForcedOscillator) -> [f64; 2] {
    let mut a = [0.0f64; 2];
    for k in 0..=2000 {
        let y = o.exact(1e-5 * f64::from(k));
        a[0] = a[0].max(y[0].abs());
        a[1] = a[1].max(y[1].abs());
    }
    a
}

/// Largest error per component relative to `amplitude`, in units of RTOL.
fn amplitude_error(y: &[f64], exact: &[f64], amplitude: &[f64; 2]) -> f64 {
    (0..2)
        .map(|i| (y[i] - exact[i]).abs() / (RTOL * amplitude[i]))
        .fold(0.0, f64::max)
}

/// Inside every step of the oscillator (three interior points per step),
/// the interpolant is as accurate as the step ends themselves: the global
/// error dominates the interpolation error of CVODE's order-q polynomial,
/// which is of the order of the local error. Errors in units of RTOL times
/// each component's amplitude. Measured: 33.48 inside, 33.47 at the ends
/// (~1100 steps of h ~ 2e-5 s). Bound: inside at most 1.5x the ends plus 1;
/// a linear interpolant would be off by h^2 omega^2 / 8 ~ 1e5 units.
#[test]
fn interpolation_inside_steps_matches_exact() {
    let o = ForcedOscillator::default();
    let amp = amplitudes(&o);
    let mut cvode = Cvode::new(Options::default().with_tolerances(RTOL, ATOL));
    cvode.init(&o, 0.0, &o.y0).unwrap();
    let mut y = [0.0; 2];
    let (mut worst_end, mut worst_inside) = (0.0f64, 0.0f64);
    while cvode.time() < 0.02 {
        let step = cvode.step(&o, 0.02).unwrap();
        worst_end = worst_end.max(amplitude_error(cvode.state(), &o.exact(step.t_end), &amp));
        for k in 1..=3 {
            let t = step.t_start + (step.t_end - step.t_start) * f64::from(k) / 4.0;
            cvode.interpolate(t, &mut y).unwrap();
            worst_inside = worst_inside.max(amplitude_error(&y, &o.exact(t), &amp));
        }
        // The step's ends are reproduced: the end exactly, the start to the
        // interpolant's accuracy.
        cvode.interpolate(step.t_end, &mut y).unwrap();
        assert_eq!(y.as_slice(), cvode.state());
    }
    println!(
        "worst error / (rtol amplitude): step ends {worst_end:.2}, inside steps {worst_inside:.2}"
    );
    assert!(worst_inside <= 1.5 * worst_end + 1.0);
}

/// Outside the last step, and before init, interpolation is a typed error
/// naming the step's range.
#[test]
fn interpolation_outside_the_last_step_is_an_error() {
    let o = ForcedOscillator::default();
    let mut cvode = Cvode::default();
    let mut y = [0.0; 2];
    assert_eq!(
        cvode.interpolate(0.0, &mut y),
        Err(OdeError::NotInitialised)
    );
    cvode.init(&o, 0.0, &o.y0).unwrap();
    // Before the first step, only the initial time itself.
    cvode.interpolate(0.0, &mut y).unwrap();
    assert_eq!(y, o.y0);
    let step = cvode.step(&o, 1.0).unwrap();
    let step2 = cvode.step(&o, 1.0).unwrap();
    assert_eq!(step2.t_start, step.t_end);
    for t in [step.t_start, step2.t_end + 1e-9, f64::NAN] {
        match cvode.interpolate(t, &mut y) {
            Err(OdeError::InterpolationOutOfRange { t: got, t_lo, t_hi }) => {
                assert!(got.to_bits() == t.to_bits());
                assert_eq!((t_lo, t_hi), (step2.t_start, step2.t_end));
            }
            other => panic!("t = {t}: {other:?}"),
        }
    }
    let mut short = [0.0; 1];
    assert!(matches!(
        cvode.interpolate(step2.t_end, &mut short),
        Err(OdeError::BufferLength {
            expected: 2,
            got: 1
        })
    ));
}

/// The step that ends on a stop time can still be interpolated after the
/// landing (the restart is deferred to the next step). Bound: as above,
/// against the error at the stop time (scaled errors, no zero crossing at
/// these times; measured 247 inside, 242 at the stop time).
#[test]
fn interpolation_inside_the_step_that_lands_on_a_stop_time() {
    let o = ForcedOscillator::default();
    let stop = 0.0123;
    let mut cvode = Cvode::new(Options::default().with_tolerances(RTOL, ATOL));
    cvode.set_stop_times(&[stop]).unwrap();
    cvode.init(&o, 0.0, &o.y0).unwrap();
    let step = loop {
        let step = cvode.step(&o, 0.02).unwrap();
        if step.landing == Landing::StopTime {
            break step;
        }
    };
    assert_eq!(step.t_end, stop);
    let end_error = scaled_max_error(cvode.state(), &o.exact(stop), RTOL, ATOL);
    let t = 0.5 * (step.t_start + step.t_end);
    let mut y = [0.0; 2];
    cvode.interpolate(t, &mut y).unwrap();
    let inside_error = scaled_max_error(&y, &o.exact(t), RTOL, ATOL);
    println!("scaled error at the stop time {end_error:.1}, inside {inside_error:.1}");
    assert!(inside_error <= 1.5 * end_error + 1.0);
    // The next step restarts and starts at the stop time.
    let next = cvode.step(&o, 0.02).unwrap();
    assert_eq!(next.t_start, stop);
    assert_eq!(cvode.statistics().restarts, 1);
}

/// `solve_at` with CVODE steps freely and interpolates: 200 output times
/// over 20 ms all match the exact solution, the error in units of RTOL
/// times the amplitude below 100 (measured 33.5, as at the step ends), and
/// outputs do not change the step count (the same run without outputs
/// takes as many steps).
#[test]
fn solve_at_interpolates_between_steps() {
    let o = ForcedOscillator::default();
    let amp = amplitudes(&o);
    let times: Vec<f64> = (1..=200).map(|k| 1e-4 * f64::from(k)).collect();
    let mut cvode = Cvode::new(Options::default().with_tolerances(RTOL, ATOL));
    cvode.init(&o, 0.0, &o.y0).unwrap();
    let states = solve_at(&mut cvode, &o, &times).unwrap();
    let worst = times
        .iter()
        .zip(&states)
        .map(|(t, y)| amplitude_error(y, &o.exact(*t), &amp))
        .fold(0.0, f64::max);
    println!("worst error / (rtol amplitude) at the outputs: {worst:.2}");
    assert!(worst < 100.0, "{worst}");
    let with_outputs = cvode.statistics().steps;
    let mut plain = Cvode::new(Options::default().with_tolerances(RTOL, ATOL));
    plain.init(&o, 0.0, &o.y0).unwrap();
    plain.advance_to(&o, 0.02).unwrap();
    assert_eq!(with_outputs, plain.statistics().steps);
}
