//! Runs on the flexible track's full FE plant: the energy balance of a run
//! (TRACK.md 4.5), the window's results converging as the track grows
//! (TRACK.md 1.3), and the modal formulation against the full FE run.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use railwear_methods::Method;
use railwear_model::flexible::FlexiblePlant;
use railwear_ode::{IntegratorCore, Options, solve};
use railwear_paper::catalogue::{self, FLEXIBLE_ELEMENTS_PER_BAY};
use railwear_sim::{IntegratorSpec, Scenario, ScenarioPlant, run_scenario};

/// `flexible-f2` shortened to `duration` on `bays` bays of `ne` elements.
fn shortened(bays: usize, ne: usize, duration: f64, window: [f64; 2]) -> Scenario {
    let mut s = catalogue::builtin("flexible-f2").unwrap();
    let spec = s.model.track.flexible.as_mut().unwrap();
    spec.bays = bays;
    spec.elements_per_bay = ne;
    s.run.duration = duration;
    s.run.window = window;
    s
}

/// Simpson's rule over equally spaced samples (an even number of intervals).
fn simpson(f: &[f64], h: f64) -> f64 {
    assert!(f.len() % 2 == 1);
    let n = f.len() - 1;
    let mut s = f[0] + f[n];
    for (i, v) in f.iter().enumerate().take(n).skip(1) {
        s += if i % 2 == 1 { 4.0 * v } else { 2.0 * v };
    }
    s * h / 3.0
}

/// Over a run with the DB irregularity and three semi-active devices under
/// the wheel's path, the work of the wheel's normal force on the rail
/// equals the change of the track's kinetic and strain energy plus what
/// the pads and ballast dissipate and the devices take out.
///
/// Tolerance 1e-5 of the contact work's magnitude: Radau5 at rtol 1e-9
/// (state error ~1e-9 relative) and Simpson's rule on 5 us samples, whose
/// error for the fastest power oscillation that matters (the 1 kHz
/// pinned-pinned band, omega h = 0.03) is ~(omega h)^4 / 180 = 5e-9; what
/// a wrong term costs is orders larger (the dissipation alone is tens of
/// percent of the contact work; a device force left out of the power is
/// percent).
#[test]
fn track_energy_balances_the_contact_work_over_a_run() {
    let mut s = shortened(16, 10, 0.02, [0.0, 0.3]);
    let spec = s.model.track.flexible.as_mut().unwrap();
    let device = railwear_model::presets::device("extended").unwrap();
    let device = railwear_sim::with_gain(&device, 300.0);
    let centre = spec.bays / 2;
    spec.devices = vec![railwear_model::flexible::SleeperDevicesSpec::new(
        vec![centre - 1, centre, centre + 1],
        device,
    )];
    let ScenarioPlant::Flexible(plant) = ScenarioPlant::new(&s).unwrap() else {
        panic!("a flexible scenario builds the FE plant");
    };
    let plant: &FlexiblePlant = &plant;
    let h = 5e-6;
    let n = 4000;
    let times: Vec<f64> = (0..=n).map(|k| k as f64 * h).collect();
    let mut integrator =
        Method::Radau5.build::<FlexiblePlant>(Options::default().with_tolerances(1e-9, 1e-16));
    integrator
        .set_stop_times(&plant.stop_times(0.0, times[n]))
        .unwrap();
    integrator
        .init(plant, 0.0, &plant.equilibrium().unwrap())
        .unwrap();
    let mut powers = Vec::with_capacity(n + 1);
    solve(&mut *integrator, plant, &times, |t, y| {
        powers.push(plant.track_power(t, y).unwrap());
        Ok::<(), railwear_sim::SimError>(())
    })
    .unwrap();
    assert!(integrator.statistics().steps > 0);
    let contact: Vec<f64> = powers.iter().map(|p| p.contact).collect();
    let dissipation: Vec<f64> = powers.iter().map(|p| p.dissipation).collect();
    let devices: Vec<f64> = powers.iter().map(|p| p.devices).collect();
    let energy = |p: &railwear_model::flexible::TrackPower| p.kinetic + p.strain;
    let w_contact = simpson(&contact, h);
    let w_dissipated = simpson(&dissipation, h);
    let w_devices = simpson(&devices, h);
    let d_energy = energy(&powers[n]) - energy(&powers[0]);
    let scale = simpson(&contact.iter().map(|p| p.abs()).collect::<Vec<_>>(), h);
    let residual = w_contact - d_energy - w_dissipated - w_devices;
    eprintln!(
        "contact {w_contact:e} J, dE {d_energy:e} J, dissipated {w_dissipated:e} J, \
         devices {w_devices:e} J, residual {residual:e} J (scale {scale:e} J)"
    );
    assert!(w_dissipated > 0.0 && w_devices > 0.0);
    assert!(w_devices > 1e-3 * scale, "the devices do measurable work");
    assert!(
        residual.abs() <= 1e-5 * scale,
        "energy balance residual {residual:e} J of {scale:e} J"
    );
}

/// The window's results depend only weakly on the track's length once the
/// path keeps its end margin: 16 and 28 bays (the ends 6 and 12 bays from
/// the path) at the experiments' 20 elements per bay.
///
/// Measured (test profile, Radau5; rtol 1e-6 and 1e-8 agree to 1e-4, so
/// what varies is the track, not the integration): between 16, 24, 36 and
/// 48 bays the window's mean and RMS of |w| move by at most 0.19 % and
/// 0.14 %, the rail deflection under the wheel `w_c` by at most 1.1e-4 of
/// itself, the window's max of |w| (one sample of a sharply peaked
/// series) by up to 1.4 %; the moves do not shrink monotonically with the
/// length (weakly damped waves reflected at the clamped ends). Tolerances:
/// 0.4 % for mean and RMS, 3e-4 for `w_c`, 3 % for the max, about twice
/// what was measured; a missing end margin or a wrong boundary changes the
/// quasi-static `w_c` and the contact force by percents.
#[test]
fn window_results_converge_as_the_track_grows() {
    let run = |bays| {
        let mut s = shortened(bays, FLEXIBLE_ELEMENTS_PER_BAY, 0.05, [0.15, 0.75]);
        s.run.integrator = IntegratorSpec::adaptive(Method::Radau5, 1e-6);
        run_scenario(&s, None).unwrap().summary
    };
    let short = run(16);
    let long = run(28);
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    let (fs, fl) = (short.flexible.unwrap(), long.flexible.unwrap());
    assert_eq!((fs.bays, fl.bays), (16, 28));
    let (ws, wl) = (
        fs.rail_deflection_range.unwrap(),
        fl.rail_deflection_range.unwrap(),
    );
    for (what, a, b, tolerance) in [
        ("mean |w|", short.abrasion.mean, long.abrasion.mean, 4e-3),
        ("rms w", short.abrasion.rms, long.abrasion.rms, 4e-3),
        ("max |w|", short.abrasion.max, long.abrasion.max, 3e-2),
        ("min w_c", ws[0], wl[0], 3e-4),
        ("max w_c", ws[1], wl[1], 3e-4),
    ] {
        eprintln!("{what}: {a:e} (16 bays) vs {b:e} (28 bays)");
        assert!(rel(a, b) < tolerance, "{what}: {a:e} vs {b:e}");
    }
}

/// A track too short for the run is refused with the key and the bays needed.
#[test]
fn flexible_track_too_short_for_the_run_is_refused() {
    let s = shortened(12, 10, 0.14, [0.6, 2.1]);
    let e = ScenarioPlant::new(&s).unwrap_err().to_string();
    assert!(
        e.contains("track.flexible.bays") && e.contains("needs at least"),
        "{e}"
    );
}

/// CVODE's dense solver is refused on the full FE plant (thousands of
/// states), naming the sparse alternatives; implicit Euler, which now takes
/// the sparse LU on the plant's pattern, is accepted and runs a short
/// stretch of the track on it.
#[test]
fn dense_cvode_is_refused_and_implicit_euler_runs_sparse() {
    // flexible-f2 on 40 bays of 20 elements: above the dense limit.
    let mut s = shortened(40, 20, 0.14, [0.6, 2.1]);
    s.run.integrator = IntegratorSpec::adaptive(Method::Cvode, 1e-6);
    s.run.integrator.linear_solver = railwear_methods::LinearSolver::Dense;
    let plant = ScenarioPlant::new(&s).unwrap();
    assert!(plant.dim() > 2000, "{} states", plant.dim());
    let e = plant.check_integrator(&s.run).unwrap_err().to_string();
    assert!(
        e.contains("implicit-euler (sparse LU)") && e.contains("klu"),
        "{e}"
    );

    let mut s = shortened(16, 10, 0.002, [0.0, 0.03]);
    s.run.integrator = IntegratorSpec::adaptive(Method::ImplicitEuler, 1e-4);
    let plant = ScenarioPlant::new(&s).unwrap();
    plant.check_integrator(&s.run).unwrap();
    let out = run_scenario(&s, None).unwrap();
    assert!(out.summary.statistics.steps > 0);
    assert!(out.summary.abrasion.mean.is_finite());
}

/// `formulation = { kind = "modal", cutoff = 4000 }` runs the modal plant
/// through the scenario path (Dormand-Prince: below f_cut it is not stiff)
/// and the window's wear summary agrees with the full FE run (Radau5, the
/// default lumped mass). Both at rtol 1e-6 on 16 bays of the experiments'
/// mesh. The two differ by truncation (1.5 % of the dynamic normal force
/// at 4 kHz, `crates/model/tests/flexible_modal.rs`) and by the mass
/// model (consistent against lumped). Measured: mean |w| 0.26 %, RMS
/// 0.10 %, the rail deflection range 7e-5. Tolerances 1 % on mean and
/// RMS, 2e-4 on `w_c`, about three times that: a modal coupling that is
/// wrong (no static correction, a lost device or contact term) moves the
/// mean by tens of percent and `w_c` by its truncation error (~1 %).
#[test]
fn modal_formulation_agrees_with_the_full_fe_run() {
    let run = |modal: bool| {
        let mut s = shortened(16, FLEXIBLE_ELEMENTS_PER_BAY, 0.05, [0.15, 0.75]);
        if modal {
            let spec = s.model.track.flexible.as_mut().unwrap();
            spec.formulation = railwear_model::flexible::FormulationSpec::Modal { cutoff: 4000.0 };
            s.run.integrator = IntegratorSpec::adaptive(Method::Dopri5, 1e-6);
        } else {
            s.run.integrator = IntegratorSpec::adaptive(Method::Radau5, 1e-6);
        }
        run_scenario(&s, None).unwrap().summary
    };
    let (fe, modal) = (run(false), run(true));
    let (ffe, fmodal) = (fe.flexible.unwrap(), modal.flexible.unwrap());
    assert_eq!(ffe.modes, None);
    let modes = fmodal.modes.unwrap();
    assert!(
        modes > 20 && fmodal.states < ffe.states / 4,
        "{modes} modes, {} states",
        fmodal.states
    );
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    let (wf, wm) = (
        ffe.rail_deflection_range.unwrap(),
        fmodal.rail_deflection_range.unwrap(),
    );
    for (what, a, b, tolerance) in [
        ("mean |w|", modal.abrasion.mean, fe.abrasion.mean, 1e-2),
        ("rms w", modal.abrasion.rms, fe.abrasion.rms, 1e-2),
        ("min w_c", wm[0], wf[0], 2e-4),
        ("max w_c", wm[1], wf[1], 2e-4),
    ] {
        eprintln!(
            "{what}: modal {a:e} vs FE {b:e} ({:.3} %)",
            100.0 * rel(a, b)
        );
        assert!(rel(a, b) < tolerance, "{what}: {a:e} vs {b:e}");
    }
}

/// E7's optimisation runs on a flexible scenario: `flexible-f3` shortened
/// (16 bays, 50 ms) on the modal formulation, a small MCS budget; the
/// comparison's passive track has no devices (its force outputs are gone)
/// and the optimum is no worse than the soft track, which is inside the
/// search (gain 0 commands i = 0). The soft and hard tracks bracket it
/// only loosely on this track (the constant hard damping can lose), so
/// only the optimum against the evaluated gains is asserted exactly: MCS
/// returns the best evaluation.
#[test]
fn the_gain_optimisation_runs_on_the_flexible_track() {
    let mut s = catalogue::builtin("flexible-f3").unwrap();
    let spec = s.model.track.flexible.as_mut().unwrap();
    spec.bays = 16;
    spec.formulation = railwear_model::flexible::FormulationSpec::Modal { cutoff: 4000.0 };
    s.run.duration = 0.05;
    s.run.window = [0.15, 0.6];
    let sleepers = railwear_sim::window_sleepers(spec, s.model.speed, 0.05, [0.15, 0.6]).unwrap();
    spec.devices[0].sleepers = sleepers;
    s.run.integrator = IntegratorSpec::adaptive(Method::Dopri5, 1e-6);
    s.optimise.as_mut().unwrap().max_evaluations = 8;
    let out = railwear_sim::optimise_gain(&s, &catalogue::E7_BANDS, &mut |_, _, _| {}).unwrap();
    assert_eq!(out.evaluations, out.history.len());
    let best = out
        .history
        .iter()
        .map(|e| e.objective)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(out.objective, best);
    let labels: Vec<&str> = out.comparison.iter().map(|c| c.label.as_str()).collect();
    assert_eq!(labels, ["passive", "soft", "hard", "semi-active"]);
    let semi = out.case("semi-active").unwrap();
    let soft = out.case("soft").unwrap();
    assert!((semi.abrasion_max - out.objective).abs() <= 1e-12 * out.objective);
    assert!(semi.abrasion_max <= soft.abrasion_max * (1.0 + 1e-12));
    let mut passive = s.model.clone();
    passive.remove_devices();
    assert!(passive.track.flexible.unwrap().devices.is_empty());
}

/// `ScenarioPlant` as an ODE system forwards every call to the plant it
/// holds (the sparse Jacobian, its pattern and the pattern's key at node
/// crossings included): Radau5 on a shortened `flexible-f2` steps through
/// it bit for bit as on the `FlexiblePlant` itself, with the same work.
/// A call left to the trait's default would change the path (a
/// differenced Jacobian, one pattern for all times) and the counters.
#[test]
fn scenario_plant_steps_as_the_plant_it_holds() {
    let s = shortened(16, 10, 0.01, [0.0, 0.1]);
    let plant = ScenarioPlant::new(&s).unwrap();
    let ScenarioPlant::Flexible(inner) = &plant else {
        panic!("a flexible scenario builds the FE plant");
    };
    let inner: &FlexiblePlant = inner;
    let options = || Options::default().with_tolerances(1e-6, 1e-12);
    let t_end = 0.01;
    let mut a = Method::Radau5.build::<ScenarioPlant>(options());
    let mut b = Method::Radau5.build::<FlexiblePlant>(options());
    a.set_stop_times(&plant.stop_times(0.0, t_end)).unwrap();
    b.set_stop_times(&inner.stop_times(0.0, t_end)).unwrap();
    a.init(&plant, 0.0, &plant.equilibrium(0.0).unwrap())
        .unwrap();
    b.init(inner, 0.0, &inner.equilibrium().unwrap()).unwrap();
    a.advance_to(&plant, t_end).unwrap();
    b.advance_to(inner, t_end).unwrap();
    assert!(
        a.state()
            .iter()
            .zip(b.state())
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
    let (sa, sb) = (a.statistics(), b.statistics());
    assert!(sa.jacobian_evaluations > 0 && sa.steps > 10, "{sa:?}");
    assert_eq!(format!("{sa:?}"), format!("{sb:?}"));
    assert!(
        plant.equilibrium(0.001).is_err(),
        "the flexible start is t = 0"
    );
}
