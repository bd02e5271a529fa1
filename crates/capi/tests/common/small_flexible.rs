//! The small flexible-track scenario the C ABI's and the FMU's tests run
//! (and `examples/flexible_reference.rs` writes for FMPy): `flexible-f3`
//! shortened to 16 bays of 10 elements and 30 ms (0.45 m at 15 m/s,
//! window 0.1-0.4 m), its devices (F3's, acceleration feedback) at the
//! sleepers around the wheel's path: a few seconds in a debug build.

use railwear_paper::catalogue;
use railwear_sim::Scenario;

/// The shortened `flexible-f3` (see the module documentation).
///
/// # Errors
/// When the built-in scenario is missing or has no flexible track, or
/// its devices cannot be placed (messages as text).
pub fn small_f3() -> Result<Scenario, Box<dyn std::error::Error>> {
    let mut s = catalogue::builtin("flexible-f3").ok_or("no built-in flexible-f3")?;
    let (duration, window) = (0.03, [0.1, 0.4]);
    let spec = s
        .model
        .track
        .flexible
        .as_mut()
        .ok_or("flexible-f3 has no flexible track")?;
    spec.bays = 16;
    spec.elements_per_bay = 10;
    spec.devices[0].sleepers =
        railwear_sim::window_sleepers(spec, s.model.speed, duration, window)?;
    s.run.duration = duration;
    s.run.window = window;
    Ok(s)
}

/// [`small_f3`] written to a TOML file in the temporary directory
/// (`tag` and the process id in its name) and read back: the path, and
/// the scenario as a reader of the file gets it.
///
/// # Errors
/// As [`small_f3`], and when the file cannot be written or read.
#[allow(dead_code)] // not every test binary that includes this uses it
pub fn small_f3_toml(
    tag: &str,
) -> Result<(std::path::PathBuf, Scenario), Box<dyn std::error::Error>> {
    let s = small_f3()?;
    let path = std::env::temp_dir().join(format!("railwear-{tag}-{}.toml", std::process::id()));
    std::fs::write(&path, s.to_toml()?)?;
    let read = Scenario::from_file(&path)?;
    Ok((path, read))
}
