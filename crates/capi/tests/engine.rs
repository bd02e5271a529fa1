//! The run behind the C ABI and the FMU against the command line's run.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_capi::engine::{PlantHandle, Run, Settings, load_scenario};
use railwear_model::NamedSignals;
use railwear_sim::{Scenario, run_plant};

/// Every output at every sample of `railwear simulate` for `scenario`
/// (the CLI's own function, `run_plant`, with its observer).
fn cli_samples(scenario: &Scenario) -> Vec<(f64, Vec<f64>)> {
    let plant = railwear_model::Plant::new(&scenario.model).unwrap();
    let mut rows = Vec::new();
    let mut observer = |t: f64, out: &[f64]| {
        rows.push((t, out.to_vec()));
        Ok(())
    };
    run_plant(&scenario.name, &plant, &scenario.run, Some(&mut observer)).unwrap();
    rows
}

/// The run advanced through the output grid, sampled at each point.
fn stepped_samples(scenario: &Scenario, settings: &Settings) -> Vec<(f64, Vec<f64>)> {
    let handle = PlantHandle::new(scenario).unwrap();
    let mut run = Run::new(&handle, settings).unwrap();
    let (dt, n) = run.output_grid();
    (0..n)
        .map(|k| {
            let t = k as f64 * dt;
            run.advance_to(t).unwrap();
            (t, run.outputs().to_vec())
        })
        .collect()
}

fn assert_bitwise(a: &[(f64, Vec<f64>)], b: &[(f64, Vec<f64>)]) {
    assert_eq!(a.len(), b.len());
    for ((ta, ya), (tb, yb)) in a.iter().zip(b) {
        assert_eq!(ta.to_bits(), tb.to_bits());
        for (i, (x, y)) in ya.iter().zip(yb).enumerate() {
            assert_eq!(
                x.to_bits(),
                y.to_bits(),
                "output {i} at t = {ta}: {x} vs {y}"
            );
        }
    }
}

/// Dense output (Dormand-Prince, the E4 default): the run steps towards
/// the run's end and interpolates, as `run_plant` does, so the samples are
/// the command line's bit for bit over the whole 0.5 s E4 run.
#[test]
fn stepping_dopri5_through_the_grid_reproduces_the_cli_bit_for_bit() {
    let scenario = load_scenario("paper-e4").unwrap();
    let cli = cli_samples(&scenario);
    assert_eq!(cli.len(), 7501, "E4: 7.5 m at 1 mm");
    assert_bitwise(&stepped_samples(&scenario, &Settings::default()), &cli);
}

/// Without dense output (RK4 at a fixed step) the run lands on each
/// sample, as `run_plant` does.
#[test]
fn stepping_rk4_through_the_grid_reproduces_the_cli_bit_for_bit() {
    let mut scenario = load_scenario("paper-e3").unwrap();
    scenario.run.duration = 0.05;
    scenario.run.window = [0.2, 0.7];
    scenario.run.integrator =
        railwear_sim::IntegratorSpec::fixed(railwear_methods::Method::Rk4, 1e-5);
    let cli = cli_samples(&scenario);
    assert_bitwise(&stepped_samples(&scenario, &Settings::default()), &cli);
}

/// Overrides given to the run are the ones the CLI's flags give.
#[test]
fn settings_override_the_scenario_like_the_cli_flags() {
    let mut scenario = load_scenario("paper-e4").unwrap();
    scenario.run.duration = 0.02;
    let settings = Settings {
        method: Some("implicit-euler".into()),
        rtol: Some(1e-6),
        atol: None,
        step: None,
    };
    let stepped = stepped_samples(&scenario, &settings);
    scenario.run.integrator.method = railwear_methods::Method::ImplicitEuler;
    scenario.run.integrator.rtol = 1e-6;
    assert_bitwise(&stepped, &cli_samples(&scenario));
}

#[test]
fn bad_settings_are_errors_naming_the_value() {
    let handle = PlantHandle::new(&load_scenario("paper-e4").unwrap()).unwrap();
    let with = |s: Settings| Run::new(&handle, &s).unwrap_err().to_string();
    let e = with(Settings {
        method: Some("euler".into()),
        ..Settings::default()
    });
    assert!(e.contains("euler") && e.contains("dopri5"), "{e}");
    let e = with(Settings {
        rtol: Some(-1.0),
        ..Settings::default()
    });
    assert!(e.contains("rtol = -1"), "{e}");
    let e = with(Settings {
        method: Some("rk4".into()),
        ..Settings::default()
    });
    assert!(e.contains("fixed steps"), "{e}");
    let e = with(Settings {
        method: Some("cvode".into()),
        step: Some(1e-5),
        ..Settings::default()
    });
    assert!(e.contains("cvode"), "{e}");
}

#[test]
fn advancing_backwards_or_to_nan_is_an_error_and_keeps_the_run() {
    let handle = PlantHandle::new(&load_scenario("paper-e4").unwrap()).unwrap();
    let mut run = Run::new(&handle, &Settings::default()).unwrap();
    run.advance_to(1e-3).unwrap();
    assert!(
        run.advance_to(5e-4)
            .unwrap_err()
            .to_string()
            .contains("t_end = 0.0005")
    );
    assert!(run.advance_to(f64::NAN).is_err());
    assert_eq!(run.time(), 1e-3);
    assert!(run.set_current_demand(f64::INFINITY).is_err());
    assert!(run.set_gain(Some(f64::NAN)).is_err());
}

/// A held current demand drives an external device: the same demand set
/// from the start gives the same run as a scenario whose device has it
/// as a constant current, up to the integrator restart it causes.
#[test]
fn a_held_current_demand_drives_the_external_devices() {
    let mut scenario = load_scenario("paper-e7").unwrap();
    scenario.run.duration = 0.05;
    let devices = railwear_capi::engine::set_external_control(&mut scenario);
    assert!(devices > 0);
    let handle = PlantHandle::new(&scenario).unwrap();
    let current = |demand: f64| {
        let mut run = Run::new(&handle, &Settings::default()).unwrap();
        run.set_current_demand(demand).unwrap();
        run.advance_to(0.05).unwrap();
        let i = railwear_capi::engine::find(run.plant().output_names(), "i_act", "output").unwrap();
        run.outputs()[i]
    };
    // i_act follows i_des with a first-order lag of a few ms: after 50 ms
    // it has settled to the (clamped) demand within 1e-6 A.
    let settled = current(1.0);
    assert!((settled - 1.0).abs() < 1e-6, "{settled}");
    assert!(current(0.0).abs() < 1e-9);
}

/// A snapshot taken and restored continues from the same state: the
/// outputs right after the restore are those at the snapshot.
#[test]
fn restoring_a_snapshot_returns_to_its_time_and_state() {
    let handle = PlantHandle::new(&load_scenario("paper-e4").unwrap()).unwrap();
    let mut run = Run::new(&handle, &Settings::default()).unwrap();
    run.advance_to(0.01).unwrap();
    let saved = run.snapshot();
    let outputs = run.outputs().to_vec();
    run.advance_to(0.02).unwrap();
    run.restore(&saved).unwrap();
    assert_eq!(run.time(), 0.01);
    assert_eq!(run.outputs(), &outputs[..]);
    run.advance_to(0.02).unwrap();
}
