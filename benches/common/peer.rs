//! The peer: diffsol 0.19's BDF (faer matrices and LU) on railwear's plant.
//!
//! The plant's right-hand side and analytic Jacobian go into diffsol's
//! closure-based problem builder ([`OdeBuilder::rhs_implicit`]). That
//! builder takes the Jacobian as its *action* `J v`, and assembles the
//! matrix from `n` actions on the unit vectors; the action closure
//! therefore caches the plant's Jacobian for the last `(t, y)` it saw, so
//! that one assembly costs one analytic Jacobian (plus six 6x6 products),
//! not six.
//!
//! [`run`] does what `railwear_sim::run_plant` does for the own methods:
//! the plant is built from the spec, the irregularity tabulated over the
//! run, the run starts from the static equilibrium under `h(0)`, and the
//! solution is sampled every `output_spacing` (diffsol steps freely and
//! interpolates, as the own dense-output methods do), each sample's
//! outputs evaluated and the window's statistics and spectra formed.

use std::cell::{Cell, RefCell};

use diffsol::{FaerLU, FaerMat, FaerVec, OdeBuilder, OdeSolverMethod, Vector};
use railwear_model::measures::{Spectrum, WindowAccumulator};
use railwear_model::{NamedSignals, Plant};
use railwear_ode::OdeSystem;
use railwear_sim::{SHORT_WAVES, Scenario};

use super::{Outcome, Work, timed};

// How far the irregularity table reaches past the last output [m], as in
// `run_plant`: BDF steps may evaluate a little beyond it.

/// The last Jacobian the action closure evaluated, and where.
struct JacobianCache {
    t: f64,
    y: Vec<f64>,
    jac: Vec<f64>,
    valid: bool,
}

/// One full run of `scenario` by diffsol's BDF at relative tolerance
/// `rtol` (absolute tolerances `rtol` times the plant's state scales, as
/// for the own methods).
///
/// # Errors
/// A plant that does not build, a scenario with segment boundaries (not
/// handled here: the paper's experiments have none), a failed right-hand
/// side, or a failure of diffsol, as text.
pub fn run(scenario: &Scenario, rtol: f64) -> Result<Outcome, String> {
    let (result, seconds) = timed(|| run_untimed(scenario, rtol));
    result.map(|(max, mean, work)| Outcome {
        max,
        mean,
        work,
        seconds,
    })
}

/// [`run`] without the clock: `(window max |w| [N], window mean |w| [N], work)`.
///
/// # Errors
/// As [`run`].
pub fn run_untimed(scenario: &Scenario, rtol: f64) -> Result<(f64, f64, Work), String> {
    scenario.validate_run().map_err(|e| e.to_string())?;
    let run = &scenario.run;
    let plant = Plant::new(&scenario.model).map_err(|e| e.to_string())?;
    let speed = plant.speed();
    let n_samples = (run.duration * speed / run.output_spacing + 1e-9).floor() as usize + 1;
    let dt = run.output_spacing / speed;
    let t_end = (n_samples - 1) as f64 * dt;
    if !plant.stop_times(0.0, t_end).is_empty() {
        return Err("the diffsol runner handles one track segment only".into());
    }
    let plant = plant
        .tabulated_for_samples(dt, 0..n_samples)
        .map_err(|e| e.to_string())?;
    let n = plant.dim();
    let y0 = plant.equilibrium(0.0).expect("the equilibrium converges");
    let atol: Vec<f64> = plant.state_scales().iter().map(|s| rtol * s).collect();

    let rhs_calls = Cell::new(0u64);
    let jac_evals = Cell::new(0u64);
    let rhs_failed = Cell::new(false);
    let cache = RefCell::new(JacobianCache {
        t: f64::NAN,
        y: vec![0.0; n],
        jac: vec![0.0; n * n],
        valid: false,
    });
    let rhs = |x: &[f64], _p: &[f64], t: f64, dydt: &mut [f64]| {
        rhs_calls.set(rhs_calls.get() + 1);
        if plant.rhs(t, x, dydt).is_err() {
            // diffsol's closures cannot fail: NaN makes the step fail.
            rhs_failed.set(true);
            dydt.fill(f64::NAN);
        }
    };
    let jac_action = |x: &[f64], _p: &[f64], t: f64, v: &[f64], out: &mut [f64]| {
        let mut c = cache.borrow_mut();
        if !(c.valid && c.t == t && c.y == x) {
            jac_evals.set(jac_evals.get() + 1);
            c.valid = plant.jacobian(t, x, &mut c.jac).is_ok();
            c.t = t;
            c.y.copy_from_slice(x);
        }
        // Column-major: out = J v.
        out.fill(0.0);
        for (j, vj) in v.iter().enumerate() {
            if *vj != 0.0 {
                for (o, a) in out.iter_mut().zip(&c.jac[j * n..(j + 1) * n]) {
                    *o += a * vj;
                }
            }
        }
    };
    let init = |_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(&y0);
    let mut problem = OdeBuilder::<FaerMat<f64>>::new()
        .t0(0.0)
        .rtol(rtol)
        .atol(atol)
        .rhs_implicit(rhs, jac_action)
        .init(init, n)
        .build()
        .map_err(|e| format!("diffsol problem: {e}"))?;
    problem.ode_options.max_number_timesteps = 10_000_000;
    let mut solver = problem
        .bdf::<FaerLU<f64>>()
        .map_err(|e| format!("diffsol BDF: {e}"))?;
    solver
        .set_stop_time(t_end)
        .map_err(|e| format!("diffsol stop time: {e}"))?;

    let names = plant.output_names();
    let index = |name: &str| plant.output_index(name).map_err(|e| e.to_string());
    let (ix_xi, ix_w, ix_wear, ix_eps, ix_n) = (
        index("xi")?,
        index("w")?,
        index("W")?,
        index("eps")?,
        index("N")?,
    );
    let mut out = vec![0.0; names.len()];
    let mut y = vec![0.0; n];
    let mut yv = FaerVec::zeros(n, *solver.state().y.context());
    let mut abrasion = WindowAccumulator::default();
    let mut wear = WindowAccumulator::default();
    // The window series run_plant keeps for its spectra and figures.
    let (mut series_w, mut series_wear, mut series_eps, mut series_n) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let [w_lo, w_hi] = run.window;
    for k in 0..n_samples {
        let t = k as f64 * dt;
        while solver.state().t < t {
            solver
                .step()
                .map_err(|e| format!("diffsol step at t = {:.6e} s: {e}", solver.state().t))?;
            if rhs_failed.get() {
                return Err(format!("right-hand side failed near t = {t:.6e} s"));
            }
        }
        solver
            .interpolate_inplace(t, &mut yv)
            .map_err(|e| format!("diffsol interpolate at {t:.6e} s: {e}"))?;
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = yv.get_index(i);
        }
        plant.outputs(t, &y, &mut out).map_err(|e| e.to_string())?;
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            return Err(format!("diverged at t = {t:.6e} s in {}", names[i]));
        }
        let xi = out[ix_xi];
        if xi >= w_lo && xi <= w_hi {
            abrasion.push(out[ix_w]);
            wear.push(out[ix_wear]);
            series_w.push(out[ix_w]);
            series_wear.push(out[ix_wear]);
            series_eps.push(out[ix_eps]);
            series_n.push(out[ix_n]);
        }
    }
    for x in [&series_eps, &series_wear, &series_w] {
        let _ = Spectrum::of(x, run.output_spacing, 8)
            .dominant_wavelength(SHORT_WAVES[0], SHORT_WAVES[1]);
    }
    let st = solver.get_statistics();
    let stats = abrasion.stats();
    let work = Work {
        steps: st.number_of_steps as u64,
        rejected: st.number_of_error_test_failures as u64,
        rhs: rhs_calls.get(),
        jacobians: jac_evals.get(),
        lu: st.number_of_linear_solver_setups as u64,
        newton: st.number_of_nonlinear_solver_iterations as u64,
    };
    Ok((stats.max, stats.mean, work))
}
