//! Embedding the railwear plant in your own control loop.
//!
//! Run it with `cargo run --release --example embedding`.
//!
//! The command line (`railwear simulate`) runs the built-in control laws
//! inside the right-hand side. A control engineer who wants to try a law of
//! their own, at the rate a real controller would run it, does not need the
//! command line: the plant is an ordinary state-space system with named
//! inputs and outputs, and the integrator is driven step by step from user
//! code. This example does exactly that:
//!
//! 1. builds the paper's plant and puts a semi-active MR damper under the
//!    sleepers whose current demand is an *external input*
//!    (`ControllerSpec::External`);
//! 2. picks an integrator by value (`Method`; change one line to swap it);
//! 3. runs its own outer loop at a 1 kHz control rate: at each sample it
//!    reads the plant's outputs by name, computes a current demand with its
//!    own law, holds it as the plant's input, tells the integrator that the
//!    input changed (`restart`: a discontinuity), and integrates to the next
//!    sample;
//! 4. between samples it watches the abrasion rate at 15 kHz (1 mm of track
//!    at 15 m/s), the resolution the wear measures need;
//! 5. runs the same law a second way, inside the right-hand side at every
//!    evaluation (a [`ControlLaw`] installed with `Plant::set_control_law`:
//!    the continuous-time ideal of the sampled loop);
//! 6. repeats the run with the device left at zero current (the passive,
//!    soft track) and compares the maximum abrasion rate in the paper's
//!    evaluation window, 5 m to 7 m.
//!
//! Everything is SI: time [s], position along the track xi [m], forces [N],
//! the abrasion rate w = -T eps [N], currents [A].
//!
//! The law here is an illustration of the interface, not a tuned design:
//! put your own in [`Law::current`] (sampled) or in a [`ControlLaw`]
//! (continuous) and compare. On the calibrated `paper` preset with
//! Dormand-Prince, gain -100 kg, it printed: passive window max of |w|
//! 4.274 N; sampled at 1 kHz 4.303 N (+0.7 %); continuous 4.264 N
//! (-0.2 %). The gain is small: `railwear optimise --scenario paper-e7`
//! finds the best one at the bound of its range and cuts the window
//! maximum by about 40 % (the window maximum is set by ~300 Hz torsional
//! peaks that a 1 kHz loop and a current lag of milliseconds cannot follow).

use railwear::model::NamedSignals;
use std::error::Error;
use std::sync::Arc;

use railwear::methods::Method;
use railwear::model::measures::WindowAccumulator;
use railwear::model::{
    ControlInput, ControlLaw, ControllerSpec, CurrentDemand, DeviceSpec, Plant, presets,
};
use railwear::ode::{AbsTol, Integrator, Options};

/// Control period [s]: a 1 kHz controller.
const CONTROL_PERIOD: f64 = 1e-3;
/// Monitoring samples per control period (15 kHz: 1 mm of track at 15 m/s).
const MONITOR: usize = 15;
/// Simulated time [s] (the paper's run: 0.5 s, 7.5 m at 15 m/s).
const DURATION: f64 = 0.5;
/// Spacing of the samples the irregularity is tabulated for [m] (the
/// `paper` scenario's output spacing).
const SAMPLE_SPACING: f64 = 1e-3;
/// The evaluation window along the track [m] (the paper's 5th to 7th metre).
const WINDOW: [f64; 2] = [5.0, 7.0];
/// Print a row of the table every this many control periods (20 ms).
const PRINT_EVERY: usize = 20;

/// The user's own control law: the demand current from the measured track
/// acceleration and velocity.
#[derive(Debug, Clone, Copy)]
enum Law {
    /// No current: the device is a passive damper at b_min.
    Passive,
    /// Acceleration feedback (the paper's eq. 13, but in user code):
    /// desired force `F = gain * ddz_t`, realised by the damper where it
    /// can (it can only resist the motion, `F dz_t > 0`), with the current
    /// whose damping gives that force, clipped to [0, i_max].
    AccelerationFeedback {
        /// Gain [kg] (N per m/s^2).
        gain: f64,
    },
    /// The same feedback evaluated inside the right-hand side
    /// ([`ContinuousFeedback`]), with no sampling.
    Continuous {
        /// Gain [kg].
        gain: f64,
    },
}

/// Acceleration feedback as a [`ControlLaw`]: the plant calls it at every
/// right-hand side evaluation with the track's state, and clamps what it
/// returns to [0, i_max]. The slopes let implicit integrators build an
/// exact Jacobian; leaving them zero would also work.
#[derive(Debug)]
struct ContinuousFeedback {
    /// Gain [kg].
    gain: f64,
}

impl ControlLaw for ContinuousFeedback {
    fn demand(&self, input: &ControlInput) -> CurrentDemand {
        let (current, d_force, d_velocity) = input
            .device
            .current_for_force(self.gain * input.track_acceleration, input.track_velocity);
        CurrentDemand {
            current,
            d_acceleration: d_force * self.gain,
            d_velocity,
        }
    }
}

/// What the controller needs to know about the device: its damping law
/// `b(i) = b_min + (b_max - b_min) i / i_max`.
struct DeviceModel {
    b_min: f64,
    b_max: f64,
    i_max: f64,
}

impl Law {
    /// The current demand [A] at track acceleration `acc` [m/s^2] and
    /// velocity `vel` [m/s].
    fn current(self, device: &DeviceModel, acc: f64, vel: f64) -> f64 {
        match self {
            Self::Passive | Self::Continuous { .. } => 0.0,
            Self::AccelerationFeedback { gain } => {
                let force = gain * acc;
                if force * vel <= 0.0 {
                    // A damper cannot push: ask for nothing.
                    return 0.0;
                }
                // The damping that would give the force, mapped to a current.
                let b = force / vel;
                let fraction = (b - device.b_min) / (device.b_max - device.b_min);
                device.i_max * fraction.clamp(0.0, 1.0)
            }
        }
    }
}

/// What one run measured.
struct RunResult {
    /// Statistics of the abrasion rate in the window.
    abrasion: railwear::model::measures::WindowStats,
    /// Largest current demand given [A].
    max_current: f64,
    /// The integrator's work counters.
    statistics: railwear::ode::Statistics,
}

fn main() -> Result<(), Box<dyn Error>> {
    // --- 1. The plant --------------------------------------------------
    // The paper's model (MODEL.md section 10) with the estimated MR sleeper
    // damper on track segment 0 (the only one); its current demand is an
    // input we set, not a built-in law.
    let mut spec = presets::paper();
    let device_spec = DeviceSpec::estimate(ControllerSpec::External);
    let device = DeviceModel {
        b_min: device_spec.damping_min,
        b_max: device_spec.damping_max,
        i_max: device_spec.current_max,
    };
    spec.install_device(0, device_spec)?;
    let mut plant = Plant::new(&spec)?;
    println!("states:  {}", plant.state_names().join(", "));
    println!("inputs:  {}", plant.input_names().join(", "));

    // --- 2. The integrator: one value to swap --------------------------
    // Method::Dopri5, Method::Cvode, Method::ImplicitEuler, or Method::Rk4
    // (which needs a fixed step, set below).
    let method = Method::Dopri5;

    println!("\nacceleration feedback, gain -100 kg, {method} at a 1 kHz control rate:");
    let controlled = run(
        &mut plant,
        method,
        &device,
        Law::AccelerationFeedback { gain: -100.0 },
        true,
    )?;
    let continuous = run(
        &mut plant,
        method,
        &device,
        Law::Continuous { gain: -100.0 },
        false,
    )?;
    let passive = run(&mut plant, method, &device, Law::Passive, false)?;

    // --- 5. Summary -------------------------------------------------------
    let [lo, hi] = WINDOW;
    println!(
        "\nwindow {lo}-{hi} m ({} samples):",
        controlled.abrasion.samples
    );
    for (name, r) in [
        ("passive (i = 0)", &passive),
        ("sampled 1 kHz", &controlled),
        ("continuous", &continuous),
    ] {
        println!(
            "  {name:<16} |w| mean {:8.4} N   max {:8.4} N   rms {:8.4} N   max i {:.3} A   \
             {} steps, {} restarts",
            r.abrasion.mean,
            r.abrasion.max,
            r.abrasion.rms,
            r.max_current,
            r.statistics.steps,
            r.statistics.restarts
        );
    }
    for (name, r) in [("sampled", &controlled), ("continuous", &continuous)] {
        let change = 100.0 * (r.abrasion.max / passive.abrasion.max - 1.0);
        println!("  change of the window maximum of |w|, {name}: {change:+.1} %");
    }
    Ok(())
}

/// Runs the plant under `law` for [`DURATION`], printing a table when `print`.
fn run(
    plant: &mut Plant,
    method: Method,
    device: &DeviceModel,
    law: Law,
    print: bool,
) -> Result<RunResult, Box<dyn Error>> {
    // Tolerances: relative 1e-7, absolute 1e-7 of each state's typical size
    // (the plant knows them: displacements ~ P / k_c, and so on).
    let rtol = 1e-7;
    let atol = plant.state_scales().iter().map(|s| rtol * s).collect();
    let mut options = Options::default()
        .with_rtol(rtol)
        .with_atol(AbsTol::PerComponent(atol));
    if method.needs_fixed_step() {
        options = options.with_fixed_step(1e-5);
    }
    let mut integrator = method.build::<Plant>(options);

    // --- 3. Outputs by name, resolved once before the loop --------------
    let index = |name: &str| plant.output_index(name);
    let xi = index("xi")?; // position along the track [m]
    let normal = index("N")?; // normal contact force [N]
    let abrasion = index("w")?; // abrasion rate -T eps [N]
    let current = index("i_act")?; // the device's actual current [A]
    let acceleration = index("ddz_t")?; // track acceleration [m/s^2]
    let velocity = index("dz_t")?; // track velocity [m/s]
    let mut out = vec![0.0; plant.output_names().len()];

    // The continuous law lives inside the plant; the sampled ones set the
    // held input below.
    let continuous = match law {
        Law::Continuous { gain } => {
            plant.set_control_law(Some(Arc::new(ContinuousFeedback { gain })));
            true
        }
        _ => {
            plant.set_control_law(None);
            false
        }
    };

    // Start from rest at the static equilibrium, with the segment
    // boundaries (none on this one-segment track) as stop times.
    plant.set_current_demand(0.0);
    integrator.set_stop_times(&plant.stop_times(0.0, DURATION))?;
    // The irregularity tabulated over the run (a polynomial table: 45 ns a
    // right-hand side instead of 5.4 us for the direct 255-harmonic sum,
    // the same values to round-off), for the samples of 1 mm over
    // DURATION, as Python's `railwear.Plant` tabulates the `paper`
    // scenario's run.
    let samples = (DURATION * plant.speed() / SAMPLE_SPACING + 1e-9).floor() as usize + 1;
    let mut tabulated = plant.tabulated_for_samples(SAMPLE_SPACING / plant.speed(), 0..samples)?;
    let plant = &mut tabulated;
    let y0 = plant.equilibrium(0.0)?;
    integrator.init(plant, 0.0, &y0)?;

    if print {
        println!(
            "{:>8} {:>8} {:>10} {:>10} {:>8}",
            "t [s]", "xi [m]", "N [kN]", "w [N]", "i_act [A]"
        );
    }
    let periods = (DURATION / CONTROL_PERIOD).round() as usize;
    // All sample times are integer multiples of one monitoring interval, so
    // the control samples and the monitoring samples coincide exactly.
    let monitor_dt = CONTROL_PERIOD / MONITOR as f64;
    let mut window = WindowAccumulator::default();
    let mut max_current: f64 = 0.0;
    for k in 0..periods {
        let t = (k * MONITOR) as f64 * monitor_dt;

        // Sample: read the outputs at the current state.
        plant.outputs(t, integrator.state(), &mut out)?;
        if print && k % PRINT_EVERY == 0 {
            println!(
                "{:>8.3} {:>8.3} {:>10.3} {:>10.4} {:>8.4}",
                t,
                out[xi],
                out[normal] / 1e3,
                out[abrasion],
                out[current]
            );
        }

        // Control: the user's own law, held until the next sample
        // (zero-order hold). Changing an input is a discontinuity of the
        // right-hand side: the integrator must forget its history.
        if continuous {
            max_current = max_current.max(out[current]);
        } else {
            let demand = law.current(device, out[acceleration], out[velocity]);
            max_current = max_current.max(demand);
            plant.set_current_demand(demand);
            integrator.restart(plant)?;
        }

        // Integrate to the next control sample, watching the wear on the way.
        for j in 1..=MONITOR {
            let tj = (k * MONITOR + j) as f64 * monitor_dt;
            integrator.advance_to(plant, tj)?;
            plant.outputs(tj, integrator.state(), &mut out)?;
            if (WINDOW[0]..=WINDOW[1]).contains(&out[xi]) {
                window.push(out[abrasion]);
            }
        }
    }
    plant.set_control_law(None);
    Ok(RunResult {
        abrasion: window.stats(),
        max_current,
        statistics: integrator.statistics(),
    })
}
