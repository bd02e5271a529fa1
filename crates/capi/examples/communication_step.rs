//! What a communication step costs: acceleration feedback (MODEL.md eq. 13)
//! on the semi-active track of E7, once inside the right-hand side (the
//! continuous law) and once sampled at a communication step and held, as a
//! co-simulation master or an FMU importer runs it through `i_des`.
//!
//! `cargo run --profile test -p railwear-capi --example communication_step [GAIN_KG]`
//!
//! Prints, for each communication step, the window statistics of |w| and
//! the RMS difference of w against the continuous law (docs/embedding.md
//! records the table).

use railwear_model::NamedSignals;
use std::error::Error;

use railwear_capi::engine::{
    PlantHandle, Run, Settings, find, load_scenario, set_external_control,
};

/// Window statistics of |w| and the w series in the window.
struct Window {
    w: Vec<f64>,
    steps: u64,
}

impl Window {
    fn max(&self) -> f64 {
        self.w.iter().fold(0.0, |m, v| m.max(v.abs()))
    }
    fn rms(&self) -> f64 {
        (self.w.iter().map(|v| v * v).sum::<f64>() / self.w.len() as f64).sqrt()
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let gain: f64 = match std::env::args().nth(1) {
        Some(g) => g.parse()?,
        None => -100.0,
    };
    let scenario = load_scenario("paper-e7")?;
    let [lo, hi] = scenario.run.window;
    let device = scenario
        .model
        .track
        .segments
        .iter()
        .find_map(|s| s.device.clone())
        .ok_or("paper-e7 has no device")?;
    let (b_min, b_max, i_max) = (device.damping_min, device.damping_max, device.current_max);

    // Continuous: the law inside the right-hand side.
    let handle = PlantHandle::new(&scenario)?;
    let names = handle.plant.output_names().to_vec();
    let [xi, w, acc, vel] = ["xi", "w", "ddz_t", "dz_t"].map(|n| find(&names, n, "output"));
    let (xi, w, acc, vel) = (xi?, w?, acc?, vel?);
    let (dt, n) = handle.output_grid();
    let mut run = Run::new(&handle, &Settings::default())?;
    run.set_gain(Some(gain))?;
    let mut continuous = Window {
        w: Vec::new(),
        steps: 0,
    };
    for k in 0..n {
        run.advance_to(k as f64 * dt)?;
        let o = run.outputs();
        if (lo..=hi).contains(&o[xi]) {
            continuous.w.push(o[w]);
        }
    }
    continuous.steps = run.statistics().steps;

    // Sampled: the same law computed from the outputs at each communication
    // point and held as the input i_des over the step.
    let mut external = scenario.clone();
    set_external_control(&mut external);
    let handle = PlantHandle::new(&external)?;
    let sampled = |every: usize| -> Result<Window, Box<dyn Error>> {
        let mut run = Run::new(&handle, &Settings::default())?;
        let mut out = Window {
            w: Vec::new(),
            steps: 0,
        };
        for k in 0..n {
            run.advance_to(k as f64 * dt)?;
            let o = run.outputs().to_vec();
            if (lo..=hi).contains(&o[xi]) {
                out.w.push(o[w]);
            }
            if k % every == 0 {
                let force = gain * o[acc];
                let demand = if force * o[vel] > 0.0 {
                    i_max * ((force / o[vel] - b_min) / (b_max - b_min)).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                run.set_current_demand(demand)?;
            }
        }
        out.steps = run.statistics().steps;
        Ok(out)
    };

    println!(
        "paper-e7, acceleration feedback k_opt = {gain} kg, dopri5 rtol {:e}; window {lo}-{hi} m",
        scenario.run.integrator.rtol
    );
    println!(
        "{:>24} {:>14} {:>10} {:>16} {:>8}",
        "communication step", "max |w| [N]", "vs cont.", "rms(w - w_c)/rms", "steps"
    );
    println!(
        "{:>24} {:>14.6} {:>10} {:>16} {:>8}",
        "continuous (in the rhs)",
        continuous.max(),
        "",
        "",
        continuous.steps
    );
    for every in [1usize, 3, 15, 30, 75] {
        let s = sampled(every)?;
        let diff =
            (s.w.iter()
                .zip(&continuous.w)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                / s.w.len() as f64)
                .sqrt();
        println!(
            "{:>21.4} ms {:>14.6} {:>+9.2}% {:>16.3e} {:>8}",
            every as f64 * dt * 1e3,
            s.max(),
            100.0 * (s.max() / continuous.max() - 1.0),
            diff / continuous.rms(),
            s.steps
        );
    }
    Ok(())
}
