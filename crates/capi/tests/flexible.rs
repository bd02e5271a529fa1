//! The run behind the C ABI on the flexible track (TRACK.md) against the
//! command line's run of the same scenario (`railwear_sim::run_built`,
//! which `railwear simulate` calls), and its devices at sleepers driven
//! one by one.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "common/small_flexible.rs"]
mod small_flexible;

use railwear_capi::engine::{CapiError, PlantHandle, Run, Settings, set_external_control};
use railwear_methods::Method;
use railwear_model::NamedSignals;
use railwear_model::flexible::FormulationSpec;
use railwear_paper::catalogue;
use railwear_sim::{IntegratorSpec, Scenario, ScenarioPlant, run_built};

/// Every recorded output (`ScenarioPlant::recorded_output_names`) at every
/// sample of the command line's run of `scenario`.
fn cli_samples(scenario: &Scenario) -> (Vec<String>, Vec<(f64, Vec<f64>)>) {
    let plant = ScenarioPlant::new(scenario).unwrap();
    assert!(matches!(plant, ScenarioPlant::Flexible(_)));
    let mut rows = Vec::new();
    let mut observer = |t: f64, out: &[f64]| {
        rows.push((t, out.to_vec()));
        Ok(())
    };
    run_built(&scenario.name, &plant, &scenario.run, Some(&mut observer)).unwrap();
    (plant.recorded_output_names().to_vec(), rows)
}

/// The C ABI's run advanced through the output grid, sampled at each
/// point: the outputs named `names`.
fn stepped_samples(scenario: &Scenario, names: &[String]) -> Vec<(f64, Vec<f64>)> {
    let handle = PlantHandle::new(scenario).unwrap();
    let mut run = Run::new(&handle, &Settings::default()).unwrap();
    let index: Vec<usize> = names
        .iter()
        .map(|n| run.plant().output_index(n).unwrap())
        .collect();
    let (dt, n) = run.output_grid();
    (0..n)
        .map(|k| {
            let t = k as f64 * dt;
            run.advance_to(t).unwrap();
            (t, index.iter().map(|&i| run.outputs()[i]).collect())
        })
        .collect()
}

/// Asserts `a` and `b` equal bit for bit; returns how many numbers matched.
fn assert_bitwise(names: &[String], a: &[(f64, Vec<f64>)], b: &[(f64, Vec<f64>)]) -> usize {
    assert_eq!(a.len(), b.len());
    let mut matched = 0;
    for ((ta, ya), (tb, yb)) in a.iter().zip(b) {
        assert_eq!(ta.to_bits(), tb.to_bits());
        assert_eq!(ya.len(), yb.len());
        for ((x, y), name) in ya.iter().zip(yb).zip(names) {
            assert_eq!(x.to_bits(), y.to_bits(), "{name} at t = {ta}: {x} vs {y}");
            matched += 1;
        }
    }
    matched
}

/// The full FE plant with the scenario's Radau5 (dense output): stepped
/// through the grid, every recorded output (wheelset states, contact,
/// `w_c`, each device's `F_act[j]`, `i_des[j]`, `ddz_s[j]`) at all 451
/// samples equals the command line's bit for bit.
#[test]
fn flexible_radau5_through_the_grid_reproduces_the_cli_bit_for_bit() {
    let scenario = small_flexible::small_f3().unwrap();
    assert_eq!(scenario.run.integrator.method, Method::Radau5);
    let (names, cli) = cli_samples(&scenario);
    assert_eq!(cli.len(), 451, "0.45 m at 1 mm");
    assert!(names.iter().any(|n| n.starts_with("F_act[")));
    let matched = assert_bitwise(&names, &stepped_samples(&scenario, &names), &cli);
    eprintln!(
        "{matched} numbers matched bit for bit ({} outputs)",
        names.len()
    );
}

/// The modal formulation with Dormand-Prince (an explicit method with
/// dense output), and RK4 at a fixed step (no dense output: the run lands
/// on each sample), equal the command line bit for bit too.
#[test]
fn modal_dopri5_and_rk4_reproduce_the_cli_bit_for_bit() {
    let mut scenario = small_flexible::small_f3().unwrap();
    let spec = scenario.model.track.flexible.as_mut().unwrap();
    spec.formulation = FormulationSpec::Modal { cutoff: 4000.0 };
    scenario.run.integrator = IntegratorSpec::adaptive(Method::Dopri5, 1e-6);
    let (names, cli) = cli_samples(&scenario);
    let matched = assert_bitwise(&names, &stepped_samples(&scenario, &names), &cli);
    eprintln!("dopri5: {matched} numbers matched bit for bit");
    scenario.run.duration = 0.005;
    scenario.run.integrator = IntegratorSpec::fixed(Method::Rk4, 2e-6);
    let (names, cli) = cli_samples(&scenario);
    let matched = assert_bitwise(&names, &stepped_samples(&scenario, &names), &cli);
    eprintln!("rk4: {matched} numbers matched bit for bit");
}

/// `small_f3` with every device external, on the modal plant (fast).
fn external_f3() -> Scenario {
    let mut s = small_flexible::small_f3().unwrap();
    let spec = s.model.track.flexible.as_mut().unwrap();
    spec.formulation = FormulationSpec::Modal { cutoff: 4000.0 };
    s.run.integrator = IntegratorSpec::adaptive(Method::Dopri5, 1e-6);
    let devices = set_external_control(&mut s);
    assert_eq!(
        devices,
        s.model.track.flexible.as_ref().unwrap().devices[0]
            .sleepers
            .len()
    );
    s
}

/// The demand given to device `k` alone acts on that device and no other:
/// its current `i_act[j]` follows the first-order lag `di/dt = (i_des -
/// i) / tau` from 0 A, `i(t) = c (1 - exp(-t / tau))`, within 1e-5 of `c`
/// (Dormand-Prince at rtol 1e-6 on a smooth exponential), while every
/// other device's current stays exactly 0 A (its demand 0, its rate
/// exactly 0); driving the next device instead changes device `k`'s force
/// by more than 1 %.
#[test]
fn a_device_demand_acts_on_that_device_alone() {
    let scenario = external_f3();
    let handle = PlantHandle::new(&scenario).unwrap();
    let sleepers = handle.device_sleepers();
    assert!(sleepers.len() >= 3, "{sleepers:?}");
    let tau = scenario.model.track.flexible.as_ref().unwrap().devices[0]
        .device
        .time_constant;
    let k = 1;
    let current = 1.5;
    let t_end = 0.02;
    let drive = |device: usize| {
        let mut run = Run::new(&handle, &Settings::default()).unwrap();
        run.set_device_current_demand(device, current).unwrap();
        assert_eq!(run.device_current_demand(device).unwrap(), current);
        run.advance_to(t_end).unwrap();
        run
    };
    let driven = drive(k);
    let plant = driven.plant();
    let out = |run: &Run, name: String| run.outputs()[run.plant().output_index(&name).unwrap()];
    for (m, &j) in sleepers.iter().enumerate() {
        let i_des = out(&driven, format!("i_des[{j}]"));
        let i_act = out(&driven, format!("i_act[{j}]"));
        if m == k {
            assert_eq!(i_des, current, "i_des[{j}]");
            let lag = current * (1.0 - (-t_end / tau).exp());
            assert!(
                (i_act - lag).abs() < 1e-5 * current,
                "i_act[{j}] = {i_act}, lag {lag}"
            );
        } else {
            assert_eq!(driven.device_current_demand(m).unwrap(), 0.0);
            assert_eq!(i_des, 0.0, "i_des[{j}]");
            assert_eq!(i_act, 0.0, "i_act[{j}]");
        }
    }
    assert!(
        plant
            .output_index(&format!("F_act[{}]", sleepers[k]))
            .is_ok()
    );

    let other = drive(k + 1);
    let force = |run: &Run| out(run, format!("F_act[{}]", sleepers[k]));
    let (fa, fc) = (force(&driven), force(&other));
    assert!(
        (fa - fc).abs() > 1e-2 * fa.abs().max(fc.abs()),
        "F_act[{}]: {fa} vs {fc}",
        sleepers[k]
    );
    eprintln!(
        "F_act[{}]: {fa} N driven, {fc} N with the next device driven",
        sleepers[k]
    );
}

/// The all-devices setter drives every device of the flexible track.
#[test]
fn the_all_devices_demand_drives_every_device() {
    let scenario = external_f3();
    let handle = PlantHandle::new(&scenario).unwrap();
    let mut run = Run::new(&handle, &Settings::default()).unwrap();
    run.set_current_demand(0.75).unwrap();
    run.advance_to(0.005).unwrap();
    for (k, &j) in handle.device_sleepers().iter().enumerate() {
        assert_eq!(run.device_current_demand(k).unwrap(), 0.75);
        let i = run.plant().output_index(&format!("i_des[{j}]")).unwrap();
        assert_eq!(run.outputs()[i], 0.75, "i_des[{j}]");
    }
    // A snapshot keeps each device's demand.
    run.set_device_current_demand(0, 0.25).unwrap();
    let saved = run.snapshot();
    run.set_current_demand(2.0).unwrap();
    run.restore(&saved).unwrap();
    assert_eq!(run.device_current_demand(0).unwrap(), 0.25);
    assert_eq!(run.device_current_demand(1).unwrap(), 0.75);
}

#[test]
fn bad_device_calls_are_typed_errors_naming_the_device() {
    let handle = PlantHandle::new(&external_f3()).unwrap();
    let count = handle.device_sleepers().len();
    let mut run = Run::new(&handle, &Settings::default()).unwrap();
    let e = run.set_device_current_demand(count, 1.0).unwrap_err();
    assert!(
        matches!(e, CapiError::IndexOutOfRange { kind: "device", index, count: c } if index == count && c == count),
        "{e:?}"
    );
    assert!(
        e.to_string().contains(&format!("device index {count}")),
        "{e}"
    );
    let e = run.set_device_current_demand(0, f64::NAN).unwrap_err();
    assert!(e.to_string().contains("current demand = NaN"), "{e}");
    assert!(handle.device_sleeper(count).is_err());

    // On the lumped track there are no devices at sleepers.
    let lumped = PlantHandle::new(&catalogue::load("paper-e7").unwrap()).unwrap();
    assert!(lumped.device_sleepers().is_empty());
    let mut run = Run::new(&lumped, &Settings::default()).unwrap();
    let e = run.set_device_current_demand(0, 1.0).unwrap_err();
    assert!(matches!(e, CapiError::NotFlexible { .. }), "{e:?}");
    let text = e.to_string();
    assert!(
        text.contains("device 0") && text.contains("lumped") && text.contains("paper-e7"),
        "{text}"
    );
    assert!(matches!(
        lumped.device_sleeper(0),
        Err(CapiError::NotFlexible { .. })
    ));
}

/// CVODE's dense linear solver is refused on a full FE plant of more
/// than `MAX_DENSE_JACOBIAN_STATES` states as the command line refuses it
/// (`ScenarioPlant::check_integrator`), instead of allocating the matrix.
#[test]
fn cvode_dense_on_a_large_full_fe_plant_is_refused() {
    let mut scenario = catalogue::builtin("flexible-f3").unwrap();
    scenario.model.track.flexible.as_mut().unwrap().bays = 40;
    let handle = PlantHandle::new(&scenario).unwrap();
    assert!(handle.plant.dim() > railwear_model::flexible::MAX_DENSE_JACOBIAN_STATES);
    let settings = Settings {
        method: Some("cvode".into()),
        ..Settings::default()
    };
    let e = Run::new(&handle, &settings).unwrap_err();
    assert!(
        matches!(e, CapiError::IntegratorSettings { ref method, .. } if method == "cvode"),
        "{e:?}"
    );
    assert!(e.to_string().contains("dense"), "{e}");
}
