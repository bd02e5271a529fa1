//! Driving semi-active devices at individual sleepers of the flexible track
//! from your own control loop.
//!
//! Run it with `cargo run --release --example flexible_control`.
//!
//! The flexible track (TRACK.md) has its own sleepers, and a device can sit
//! under any of them, each with its own current lag and its own sensor
//! (its sleeper's displacement, velocity, acceleration). This example:
//!
//! 1. builds TRACK.md's 60E1 track (20 bays of 10 elements, clamped ends),
//!    with a device whose demand is an *external input* under each of the
//!    five sleepers around the wheel's path, and the paper's wheelset on it
//!    (`FlexiblePlant`, full FE, lumped mass);
//! 2. starts from the static equilibrium under the wheel (one sparse solve);
//! 3. runs its own 2 kHz loop: at each sample it reads each sleeper's
//!    velocity `dz_s[j]` by name, computes a skyhook-like demand per device
//!    (`i = i_max` when the sleeper moves down, else 0, an illustration, not
//!    a tuned law), sets it on that device only (`set_current_demand`),
//!    restarts the integrator (an input changed) and integrates to the next
//!    sample with the node crossings as stop times;
//! 4. prints the rail deflection under the wheel `w_c`, the normal force `N`,
//!    the abrasion rate `w` and each device's force `F_act[j]`, and the
//!    real-time factor of the run (simulated time over wall time).
//!
//! SI units throughout: time \[s\], positions \[m\], forces \[N\], currents \[A\].

use railwear::model::NamedSignals;
use std::error::Error;
use std::time::Instant;

use railwear::methods::Method;
use railwear::model::flexible::{
    FlexiblePlant, FlexibleTrack, FlexibleTrackSpec, MassModel, SleeperDevice, WheelPlacement,
};
use railwear::model::{ControllerSpec, Device, DeviceSpec, presets};
use railwear::ode::{Integrator, Options};

/// Control period \[s\] (2 kHz).
const CONTROL_PERIOD: f64 = 5e-4;
/// Simulated time \[s\] (0.6 m at 15 m/s).
const DURATION: f64 = 0.04;

fn main() -> Result<(), Box<dyn Error>> {
    let mut spec = FlexibleTrackSpec::track_md();
    spec.bays = 20;
    let mut params = spec.validate("track")?;
    let device = Device::new(&DeviceSpec::estimate(ControllerSpec::External), "device")?;
    let track = FlexibleTrack::new(&params)?;
    let placement = WheelPlacement::central(&track);
    let centre = track.central_sleeper();
    params.devices = (centre - 2..=centre + 2)
        .map(|sleeper| SleeperDevice { sleeper, device })
        .collect();
    let model = presets::paper();
    let mut plant = FlexiblePlant::new(&model, &params, placement, MassModel::Lumped)?;
    let sleepers = plant.device_sleepers();
    let velocity: Vec<usize> = sleepers
        .iter()
        .map(|j| plant.output_index(&format!("dz_s[{j}]")))
        .collect::<Result<_, _>>()?;
    let force: Vec<usize> = sleepers
        .iter()
        .map(|j| plant.output_index(&format!("F_act[{j}]")))
        .collect::<Result<_, _>>()?;
    let [w_c, normal, abrasion] = ["w_c", "N", "w"].map(|n| plant.output_index(n));
    let (w_c, normal, abrasion) = (w_c?, normal?, abrasion?);

    println!(
        "{} states ({} track DOFs), devices at sleepers {sleepers:?}",
        railwear::ode::OdeSystem::dim(&plant),
        plant.track_dofs()
    );
    let y0 = plant.equilibrium()?;
    // Dormand-Prince: the lumped-mass FE plant is stiff (its highest
    // element modes), so the step is set by stability; an implicit method
    // with the sparse Jacobian is the better choice once one is available.
    let mut integrator =
        Method::Dopri5.build::<FlexiblePlant>(Options::default().with_tolerances(1e-6, 1e-10));
    integrator.set_stop_times(&plant.stop_times(0.0, DURATION))?;
    integrator.init(&plant, 0.0, &y0)?;
    let mut out = vec![0.0; plant.output_names().len()];
    let samples = (DURATION / CONTROL_PERIOD).round() as usize;
    let start = Instant::now();
    println!("  t [ms]   w_c [mm]    N [kN]    w [N]   F_act [N] per device");
    for k in 1..=samples {
        let t = integrator.time();
        plant.outputs(t, integrator.state(), &mut out)?;
        for (j, &s) in sleepers.iter().enumerate() {
            // The user's law: resist downward sleeper motion with full current.
            let demand = if out[velocity[j]] < 0.0 {
                device.current_max
            } else {
                0.0
            };
            plant.set_current_demand(s, demand)?;
        }
        integrator.restart(&plant)?;
        integrator.advance_to(&plant, k as f64 * CONTROL_PERIOD)?;
        if k % 10 == 0 {
            let t = integrator.time();
            plant.outputs(t, integrator.state(), &mut out)?;
            let forces: Vec<String> = force.iter().map(|&i| format!("{:8.1}", out[i])).collect();
            println!(
                "{:8.2} {:10.4} {:9.3} {:8.4} {}",
                1e3 * t,
                1e3 * out[w_c],
                1e-3 * out[normal],
                out[abrasion],
                forces.join(" ")
            );
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let stats = integrator.statistics();
    println!(
        "simulated {DURATION} s in {wall:.2} s wall: real-time factor {:.4} ({} steps)",
        DURATION / wall,
        stats.steps
    );
    Ok(())
}
