//! `railwear simulate`: run a scenario, stream every output sample to CSV,
//! and write the wear summary as JSON.

use std::io::{IsTerminal, Write};
use std::path::Path;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressStyle};
use railwear_sim::{Scenario, ScenarioPlant, SimError, Summary, run_built};

use crate::SimulateArgs;
use crate::atomic::{AtomicFile, CreatedDirs};
use crate::failure::Failure;

/// File name of the streamed samples inside the output directory.
pub const TIMESERIES: &str = "timeseries.csv";
/// File name of the summary inside the output directory.
pub const SUMMARY: &str = "summary.json";

/// Resolution of the progress bar (ticks over the run).
const PROGRESS_TICKS: u64 = 1000;

/// Checks that a flag's value is a finite number > 0.
fn positive_flag(flag: &str, value: Option<f64>) -> Result<Option<f64>, Failure> {
    match value {
        Some(v) if !(v.is_finite() && v > 0.0) => Err(Failure::input(anyhow!(
            "{flag} = {v:?} is out of range: expected a finite number > 0"
        ))),
        other => Ok(other),
    }
}

/// The scenario with the command line's run settings applied, checked as
/// far as it can be without running it: the flags, the integrator's
/// availability, the plant built from the model, the run settings and the
/// integrator options. Returns the scenario and its plant (the flexible
/// track's FE plant when the model has `[model.track.flexible]`).
fn prepare(a: &SimulateArgs) -> Result<(Scenario, ScenarioPlant), Failure> {
    let mut scenario = crate::load_scenario(&a.scenario)?;
    let rtol = positive_flag("--rtol", a.rtol)?;
    let atol = positive_flag("--atol", a.atol)?;
    let dt = positive_flag("--dt", a.dt)?;
    let spacing = positive_flag("--output-spacing", a.output_spacing)?;
    let duration = positive_flag("--duration", a.duration)?;
    let run = &mut scenario.run;
    if let Some(m) = a.integrator {
        run.integrator.method = m;
    }
    if let Some(r) = rtol {
        run.integrator.rtol = r;
    }
    if let Some(l) = a.linear_solver {
        run.integrator.linear_solver = l;
    }
    if atol.is_some() {
        run.integrator.atol = atol;
    }
    if dt.is_some() {
        run.integrator.step = dt;
    }
    if let Some(s) = spacing {
        run.output_spacing = s;
    }
    if let Some(d) = duration {
        run.duration = d;
    }
    let method = run.integrator.method;
    if !method.is_available() {
        return Err(Failure::input(anyhow!(
            "integrator `{method}` is not available in this build (built without the `cvode` feature)"
        )));
    }
    if method.needs_fixed_step() && run.integrator.step.is_none() {
        return Err(Failure::input(anyhow!(
            "integrator `{method}` takes fixed steps: give the step with --dt <seconds>"
        )));
    }
    if method == railwear_methods::Method::Cvode && run.integrator.step.is_some() {
        return Err(Failure::input(anyhow!(
            "integrator `cvode` always adapts its step: a fixed step (--dt or \
             run.integrator.step) does not apply to it"
        )));
    }
    if method != railwear_methods::Method::Cvode
        && run.integrator.linear_solver != railwear_methods::LinearSolver::Dense
    {
        return Err(Failure::input(anyhow!(
            "the linear solver `{}` (--linear-solver or run.integrator.linear_solver) \
             applies to integrator `cvode` only, not `{method}`",
            run.integrator.linear_solver
        )));
    }
    if a.out.exists() && !a.out.is_dir() {
        return Err(Failure::input(anyhow!(
            "--out {} exists and is not a directory",
            a.out.display()
        )));
    }
    let lumped = crate::build_plant(&scenario, &a.scenario)?;
    scenario.validate_run().map_err(Failure::input)?;
    let plant = if scenario.model.track.flexible.is_some() {
        ScenarioPlant::new(&scenario).map_err(|e| {
            Failure::input(anyhow::Error::new(e).context(format!("[model] of {}", a.scenario)))
        })?
    } else {
        ScenarioPlant::Lumped(lumped)
    };
    plant
        .check_integrator(&scenario.run)
        .map_err(Failure::input)?;
    scenario
        .run
        .integrator
        .options(&plant.state_scales())
        .validate(plant.dim())
        .map_err(|e| Failure::input(anyhow!("run.integrator: {e}")))?;
    Ok((scenario, plant))
}

fn progress_bar() -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(PROGRESS_TICKS);
    let style = ProgressStyle::with_template(
        "{spinner} simulating [{bar:40}] {percent:>3}% {msg} ({elapsed}, eta {eta})",
    )
    .map(|s| s.progress_chars("=> "))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

/// Runs the scenario, writing `DIR/timeseries.csv` and `DIR/summary.json`.
pub fn run(a: &SimulateArgs) -> Result<(), Failure> {
    let (scenario, plant) = prepare(a)?;
    // Everything is checked: from here on a failure is the run's.
    let dirs = CreatedDirs::create(&a.out).map_err(Failure::run)?;
    let ts_path = a.out.join(TIMESERIES);
    let mut timeseries = AtomicFile::create(&ts_path).map_err(Failure::run)?;
    write_header(&mut timeseries, &plant).map_err(|e| Failure::run(SimError::io(&ts_path, &e)))?;

    let bar = progress_bar();
    bar.set_message(format!(
        "{} with {}",
        scenario.name, scenario.run.integrator.method
    ));
    let duration = scenario.run.duration;
    let mut last_tick = 0u64;
    let mut observer = |t: f64, outputs: &[f64]| -> Result<(), SimError> {
        let w = timeseries
            .writer()
            .map_err(|e| SimError::io(&ts_path, &e))?;
        write_row(w, t, outputs).map_err(|e| SimError::io(&ts_path, &e))?;
        let tick = ((t / duration).clamp(0.0, 1.0) * PROGRESS_TICKS as f64) as u64;
        if tick != last_tick {
            last_tick = tick;
            bar.set_position(tick);
        }
        Ok(())
    };
    let output = run_built(&scenario.name, &plant, &scenario.run, Some(&mut observer));
    bar.finish_and_clear();
    let output = output.map_err(Failure::run)?;
    timeseries.finish().map_err(Failure::run)?;

    let mut summary = AtomicFile::create(&a.out.join(SUMMARY)).map_err(Failure::run)?;
    let mut json = serde_json::to_string_pretty(&output.summary).map_err(Failure::run)?;
    json.push('\n');
    summary
        .writer()
        .and_then(|w| w.write_all(json.as_bytes()))
        .map_err(|e| Failure::run(SimError::io(summary.path(), &e)))?;
    summary.finish().map_err(Failure::run)?;
    // Both files are complete: put them in place together.
    timeseries.commit().map_err(Failure::run)?;
    summary.commit().map_err(Failure::run)?;
    dirs.keep();
    crate::print_stdout(&report(&output.summary, &a.out))
}

/// `t`, then every output name the run records (on the flexible track all
/// but the track's nodal states).
fn write_header(file: &mut AtomicFile, plant: &ScenarioPlant) -> std::io::Result<()> {
    let w = file.writer()?;
    w.write_all(b"t")?;
    for name in plant.recorded_output_names() {
        w.write_all(b",")?;
        w.write_all(name.as_bytes())?;
    }
    w.write_all(b"\n")
}

/// One sample, every value by [`write_number`].
fn write_row(w: &mut impl Write, t: f64, outputs: &[f64]) -> std::io::Result<()> {
    write_number(w, t)?;
    for &v in outputs {
        w.write_all(b",")?;
        write_number(w, v)?;
    }
    w.write_all(b"\n")
}

/// Writes `v` as the shortest decimal that reads back as the same `f64`
/// (Rust's `{}` and `{:e}` both give it): positional for magnitudes in
/// [1e-4, 1e16) and for zero (`16625`, `0.004421177950951729`, `-0`),
/// scientific outside (`1.8503873154113618e-7`), so that no value takes
/// more than about 24 characters. The same run always writes the same bytes.
fn write_number(w: &mut impl Write, v: f64) -> std::io::Result<()> {
    let a = v.abs();
    if a == 0.0 || (1e-4..1e16).contains(&a) || !a.is_finite() {
        write!(w, "{v}")
    } else {
        write!(w, "{v:e}")
    }
}

/// A few lines for stdout about what was written.
fn report(s: &Summary, dir: &Path) -> String {
    let [lo, hi] = s.window;
    let mut text = format!(
        "{}: {} samples with {} ({} steps, {} rejected, {:.3} s)\n",
        s.scenario,
        s.samples,
        s.integrator,
        s.statistics.steps,
        s.statistics.rejected_steps,
        s.wall_time_s
    );
    if s.abrasion.samples == 0 {
        text.push_str(&format!(
            "window {lo}-{hi} m: not reached by the run, no window statistics\n"
        ));
    } else {
        let wavelength = s
            .dominant_wavelength_creepage
            .map_or_else(|| "none".to_string(), |l| format!("{:.2} cm", 100.0 * l));
        text.push_str(&format!(
            "window {lo}-{hi} m: |w| mean {:.4e} N, max {:.4e} N, rms {:.4e} N; \
             dominant short wavelength of eps {wavelength}; contact losses {}\n",
            s.abrasion.mean, s.abrasion.max, s.abrasion.rms, s.contact_loss_events
        ));
    }
    text.push_str(&format!(
        "wrote {} and {}\n",
        dir.join(TIMESERIES).display(),
        dir.join(SUMMARY).display()
    ));
    text
}

#[cfg(test)]
mod tests {
    use super::write_number;

    fn text(v: f64) -> String {
        let mut b = Vec::new();
        write_number(&mut b, v).unwrap();
        String::from_utf8(b).unwrap()
    }

    /// Every value reads back bit for bit, in at most 24 characters
    /// (sign, 17 significant digits, point, `e-308`).
    #[test]
    fn numbers_round_trip_and_stay_short() {
        let mut x = 0.123_456_789_f64;
        let mut values = vec![0.0, -0.0, 1.0, 16625.0, 1e-4, 9.99e-5, 1e16, 1e300, 5e-324];
        for _ in 0..2000 {
            // A deterministic spread over many magnitudes and both signs.
            x = (x * 7919.0 + 0.271).fract();
            values.push((x - 0.5) * 10f64.powi((x * 600.0) as i32 - 300));
        }
        for v in values {
            let s = text(v);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
            assert!(s.len() <= 24, "{s}");
        }
        assert_eq!(text(16625.0), "16625");
        assert_eq!(text(1.8503873154113618e-7), "1.8503873154113618e-7");
        assert_eq!(text(f64::INFINITY), "inf");
    }
}
