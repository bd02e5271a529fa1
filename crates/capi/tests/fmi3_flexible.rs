//! The FMU on a flexible-track scenario, driven as an importer drives it:
//! `i_des` on every device under external control, the fixed output list
//! served from the flexible plant as `FLEXIBLE_MAPPING` says, against the
//! engine's run driven the same way.

#![allow(unsafe_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "common/small_flexible.rs"]
mod small_flexible;

#[path = "common/fmu_log.rs"]
mod fmu_log;

use std::ffi::CString;

use fmu_log::LOG;
use railwear_capi::engine::{PlantHandle, Run, Settings, set_external_control};
use railwear_capi::fmi3::*;
use railwear_model::NamedSignals;
use railwear_sim::ScenarioPlant;

fn vr_of(name: &str) -> Vr {
    let k = OUTPUTS.iter().position(|(n, _, _)| *n == name).unwrap();
    VR_OUTPUTS + k as Vr
}

/// i_des = 1.5 A from the start, then 0.5 A after half the steps, over 200
/// communication steps of the output grid's spacing: every served output
/// equals the engine's run bit for bit (the shared names as they are,
/// z_t = w_c + (-w_P), F_act the sum and i_act the mean over the devices
/// in sleeper order), the outputs without a flexible counterpart read NaN,
/// and building the run logged the mapping as a warning.
#[test]
fn the_fmu_steps_a_flexible_scenario_with_i_des_on_every_device() {
    let (toml, scenario) = small_flexible::small_f3_toml("fmu-flex").unwrap();
    let inst = fmu_log::instantiate(c"flex", INSTANTIATION_TOKEN);
    assert!(!inst.is_null());
    let path = CString::new(toml.to_str().unwrap()).unwrap();
    unsafe {
        assert_eq!(
            fmi3SetString(inst, &VR_SCENARIO, 1, &path.as_ptr(), 1),
            FMI3_OK
        );
        assert_eq!(fmi3SetBoolean(inst, &VR_EXTERNAL, 1, &true, 1), FMI3_OK);
        assert_eq!(
            fmi3EnterInitializationMode(inst, false, 0.0, 0.0, false, 0.0),
            FMI3_OK
        );
        assert_eq!(fmi3ExitInitializationMode(inst), FMI3_OK);
    }
    let logged = LOG.lock().unwrap().clone();
    assert!(
        logged.iter().any(
            |m| m.starts_with(&format!("{FMI3_WARNING}: flex: scenario"))
                && m.contains("flexible track")
                && m.contains("ddz_t, k_t and dk_t")
        ),
        "{logged:?}"
    );

    // The engine's run of the same scenario, driven the same way.
    let mut reference = scenario.clone();
    let devices = set_external_control(&mut reference);
    let handle = PlantHandle::new(&reference).unwrap();
    let ScenarioPlant::Flexible(p) = &handle.plant else {
        panic!("a flexible scenario builds the flexible plant");
    };
    let sleepers = p.device_sleepers();
    assert_eq!(sleepers.len(), devices);
    assert!(devices >= 3);
    let w_p = p.reference_deflection();
    let mut run = Run::new(&handle, &Settings::default()).unwrap();
    let index = |n: &str| handle.plant.output_index(n).unwrap();
    let shared = ["N", "T", "eps", "w", "W", "xi", "h", "delta", "z_wheel"];
    let (dt, _) = handle.output_grid();
    let steps = 200;
    let mut compared = 0;
    for k in 0..steps {
        let demand = if k < steps / 2 { 1.5 } else { 0.5 };
        let t = k as f64 * dt;
        let h = (k + 1) as f64 * dt - t;
        unsafe {
            assert_eq!(fmi3SetFloat64(inst, &VR_DEMAND, 1, &demand, 1), FMI3_OK);
            let (mut a, mut b, mut c, mut last) = (false, false, false, 0.0);
            let status = fmi3DoStep(inst, t, h, false, &mut a, &mut b, &mut c, &mut last);
            assert_eq!(status, FMI3_OK, "{:?}", LOG.lock().unwrap().last());
        }
        run.set_current_demand(demand).unwrap();
        run.advance_to(t + h).unwrap();
        let out = run.outputs();
        let fmu = |name: &str| {
            let mut v = 0.0;
            let vr = vr_of(name);
            assert_eq!(unsafe { fmi3GetFloat64(inst, &vr, 1, &mut v, 1) }, FMI3_OK);
            v
        };
        for name in shared {
            assert_eq!(
                fmu(name).to_bits(),
                out[index(name)].to_bits(),
                "{name} at step {k}"
            );
        }
        let z_t = out[index("w_c")] + -w_p;
        assert_eq!(fmu("z_t").to_bits(), z_t.to_bits(), "z_t at step {k}");
        assert_eq!(fmu("dz_t").to_bits(), out[index("dw_c")].to_bits());
        let force = sleepers
            .iter()
            .fold(0.0, |s, j| s + out[index(&format!("F_act[{j}]"))]);
        let current = sleepers
            .iter()
            .fold(0.0, |s, j| s + out[index(&format!("i_act[{j}]"))])
            / devices as f64;
        assert_eq!(fmu("F_act").to_bits(), force.to_bits(), "F_act at step {k}");
        assert_eq!(
            fmu("i_act").to_bits(),
            current.to_bits(),
            "i_act at step {k}"
        );
        for name in ["ddz_t", "k_t", "dk_t"] {
            assert!(fmu(name).is_nan(), "{name}");
        }
        compared += shared.len() + 4;
        if k == steps - 1 {
            // The devices carried current and force.
            assert!(current > 0.5 && force.abs() > 0.0, "{current} A, {force} N");
        }
    }
    eprintln!("{compared} outputs matched bit for bit over {steps} steps");
    unsafe {
        assert_eq!(fmi3Terminate(inst), FMI3_OK);
        fmi3FreeInstance(inst);
    }
    let _ = std::fs::remove_file(&toml);
}
