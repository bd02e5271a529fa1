//! `railwear simulate`: run a scenario, stream every output sample to CSV
//! (or NumPy `.npy`), and write the wear summary as JSON; the two files are
//! committed together (see [`StagedDir`]).

use std::io::IsTerminal;
use std::path::Path;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressStyle};
use railwear_sim::output::{CsvWriter, NpyWriter, TimeseriesFormat, write_behind};
use railwear_sim::{Scenario, ScenarioPlant, SimError, Summary, run_built};

use crate::SimulateArgs;
use crate::atomic::{AtomicFile, StagedDir};
use crate::failure::Failure;
use railwear_paper::atomic::sync_behind;

/// File name of the streamed samples inside the output directory (CSV).
pub const TIMESERIES: &str = "timeseries.csv";
/// File name of the streamed samples in the binary format (NumPy `.npy`).
pub const NPY: &str = "timeseries.npy";
/// File name of the summary inside the output directory.
pub const SUMMARY: &str = "summary.json";

/// Rows of the time series between two flushes of its data to disk while
/// it is written (about 1 MB of CSV, 0.5 MB of `.npy`).
const SYNC_EVERY_ROWS: usize = 2048;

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
    scenario.run.apply(&railwear_sim::RunOverrides {
        method: a.integrator,
        linear_solver: a.linear_solver,
        max_order: a.max_order,
        stability_limit_detection: a.stability_limit_detection.then_some(true),
        rtol,
        atol,
        step: dt,
        output_spacing: spacing,
        duration,
    });
    let run = &scenario.run;
    let method = run.integrator.method;
    if !method.is_available() {
        return Err(Failure::input(anyhow!(
            "integrator `{method}` is not available in this build (built without the `cvode` feature)"
        )));
    }
    // Options the method does not use (a fixed step with cvode, a linear
    // solver with another method) are refused by `validate_run` below, in
    // the same words as `params` and `optimise` use.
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
        ScenarioPlant::Lumped(Box::new(lumped))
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

/// Runs the scenario, writing `DIR/timeseries.csv` (or `.npy`) and
/// `DIR/summary.json`, committed together.
pub fn run(a: &SimulateArgs) -> Result<(), Failure> {
    let (scenario, plant) = prepare(a)?;
    let format = match a.format {
        crate::TimeseriesArg::Csv => TimeseriesFormat::Csv,
        crate::TimeseriesArg::Npy => TimeseriesFormat::Npy,
    };
    let out = StagedDir::begin(
        &a.out,
        "simulate",
        &[TIMESERIES, NPY, SUMMARY],
        output_estimate(&scenario, &plant, format),
    )?;
    // Everything is checked: from here on a failure is the run's.
    let ts_path = out.path().join(format.file_name());
    let mut file = AtomicFile::create(&ts_path).map_err(Failure::run)?;
    let io_error = |e: std::io::Error| SimError::io(&ts_path, &e);
    let names = plant.recorded_output_names();
    let writer = file.writer().map_err(|e| Failure::run(io_error(e)))?;
    // A second handle for flushing the data to disk while it is written.
    let early = writer
        .get_ref()
        .try_clone()
        .map_err(|e| Failure::run(io_error(e)))?;
    let mut series = match format {
        TimeseriesFormat::Csv => CsvWriter::new(writer, names).map(Series::Csv),
        TimeseriesFormat::Npy => NpyWriter::new(writer, names).map(Series::Npy),
    }
    .map_err(|e| Failure::run(io_error(e)))?;

    let bar = progress_bar();
    bar.set_message(format!(
        "{} with {}",
        scenario.name, scenario.run.integrator.method
    ));
    let duration = scenario.run.duration;
    let mut last_tick = 0u64;
    let ((output, written), flushed) = sync_behind(early, |nudge| {
        // The samples are formatted and written on a second thread while
        // the run computes the next ones (the same rows in the same order),
        // and flushed to disk on a third every `SYNC_EVERY_ROWS` rows.
        let mut rows = 0usize;
        let series = &mut series;
        let write_row = move |t: f64, outputs: &[f64]| {
            rows += 1;
            if rows.is_multiple_of(SYNC_EVERY_ROWS) {
                nudge();
            }
            match series {
                Series::Csv(w) => w.row(t, outputs),
                Series::Npy(w) => w.row(t, outputs),
            }
        };
        write_behind(names.len(), write_row, |sink| {
            let mut observer = |t: f64, outputs: &[f64]| -> Result<(), SimError> {
                sink.push(t, outputs).map_err(io_error)?;
                let tick = ((t / duration).clamp(0.0, 1.0) * PROGRESS_TICKS as f64) as u64;
                if tick != last_tick {
                    last_tick = tick;
                    bar.set_position(tick);
                }
                Ok(())
            };
            run_built(&scenario.name, &plant, &scenario.run, Some(&mut observer))
        })
    });
    bar.finish_and_clear();
    // A writer's failure (disk full) is the cause of the run's stop.
    written.map_err(|e| Failure::run(io_error(e)))?;
    flushed.map_err(|e| Failure::run(io_error(e)))?;
    let output = output.map_err(Failure::run)?;
    if let Series::Npy(w) = series {
        w.finish().map_err(|e| Failure::run(io_error(e)))?;
    }
    file.commit().map_err(Failure::run)?;

    let mut json = serde_json::to_string_pretty(&output.summary).map_err(Failure::run)?;
    json.push('\n');
    railwear_paper::write_atomic(&out.path().join(SUMMARY), json.as_bytes())
        .map_err(Failure::run)?;
    // Both files are complete: put the directory in place as a whole.
    out.commit().map_err(Failure::run)?;
    crate::print_stdout(&report(&output.summary, &a.out, format))
}

/// The time series writer of either format, on the temporary file's buffer.
enum Series<'a> {
    Csv(CsvWriter<&'a mut std::io::BufWriter<std::fs::File>>),
    Npy(NpyWriter<&'a mut std::io::BufWriter<std::fs::File>>),
}

/// An upper estimate of the output's size \[bytes\]: one row per sample,
/// 25 bytes per CSV value (the longest shortest round trip and a comma) or
/// 8 per binary value, and 1 MB for the summary.
fn output_estimate(scenario: &Scenario, plant: &ScenarioPlant, format: TimeseriesFormat) -> u64 {
    let run = &scenario.run;
    let rows = (run.duration * plant.speed() / run.output_spacing).ceil() + 2.0;
    let per_value = match format {
        TimeseriesFormat::Csv => 25.0,
        TimeseriesFormat::Npy => 8.0,
    };
    let columns = (plant.recorded_output_names().len() + 1) as f64;
    (rows * columns * per_value + 1e6).min(u64::MAX as f64) as u64
}

/// A few lines for stdout about what was written.
fn report(s: &Summary, dir: &Path, format: TimeseriesFormat) -> String {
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
        dir.join(format.file_name()).display(),
        dir.join(SUMMARY).display()
    ));
    text
}
