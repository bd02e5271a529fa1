//! The flexible-track reference for the FMU check (`make fmu-test`): a
//! shortened `flexible-f3` (16 bays of 10 elements, 30 ms, its devices at
//! the sleepers around the wheel's path, every one under external control
//! at i_des = 0 A) written as `flexible-small.toml`, and its run by
//! `railwear_sim::run_built`, the function `railwear simulate` runs, as
//! `flexible-reference.csv`: `t,xi,N,w,z_t`, with `z_t` the FMU's mapping
//! `w_c - w_P` of the rail deflection under the wheel, every number written
//! to read back bit for bit.
//!
//! `cargo run --profile test -p railwear-capi --example flexible_reference -- OUT_DIR`

#[path = "../tests/common/small_flexible.rs"]
mod small_flexible;

use std::error::Error;
use std::fmt::Write as _;
use std::path::PathBuf;

use railwear_sim::{ScenarioPlant, SimError, run_built};

fn main() -> Result<(), Box<dyn Error>> {
    let dir: PathBuf = std::env::args_os()
        .nth(1)
        .ok_or("usage: flexible_reference OUT_DIR")?
        .into();
    let mut scenario = small_flexible::small_f3()?;
    // As the FMU's `external_control = true` sets it.
    railwear_capi::engine::set_external_control(&mut scenario);
    let toml = dir.join("flexible-small.toml");
    write(&toml, &scenario.to_toml()?)?;
    // The reference runs what the FMU will read.
    let scenario = railwear_sim::Scenario::from_file(&toml)?;

    let plant = ScenarioPlant::new(&scenario)?;
    let ScenarioPlant::Flexible(flexible) = &plant else {
        return Err("the scenario did not build the flexible plant".into());
    };
    let w_p = flexible.reference_deflection();
    let names = plant.recorded_output_names();
    let at = |n: &str| {
        names
            .iter()
            .position(|x| x == n)
            .ok_or_else(|| format!("no recorded output {n}"))
    };
    let [xi, n, w, w_c] = [at("xi")?, at("N")?, at("w")?, at("w_c")?];
    let mut csv = String::from("t,xi,N,w,z_t\n");
    let mut observer = |t: f64, out: &[f64]| -> Result<(), SimError> {
        // `{:?}` is the shortest decimal that reads back as the same f64;
        // z_t as the FMU computes it (the output plus the constant -w_P).
        let z_t = out[w_c] + -w_p;
        let _ = writeln!(csv, "{t:?},{:?},{:?},{:?},{z_t:?}", out[xi], out[n], out[w]);
        Ok(())
    };
    run_built(&scenario.name, &plant, &scenario.run, Some(&mut observer))?;
    write(&dir.join("flexible-reference.csv"), &csv)?;
    Ok(())
}

/// Written under a temporary name and renamed: never a half file.
fn write(path: &std::path::Path, text: &str) -> Result<(), Box<dyn Error>> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text)?;
    std::fs::rename(&tmp, path)?;
    Ok(())
}
