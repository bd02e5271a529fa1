//! The cost of a run's time series: one E4 simulation (`paper-e4`, 0.5 s,
//! 7.5 m, an output sample every millimetre: 7,501 rows of 27 columns) with
//! its samples discarded, written as CSV (shortest round-trip decimals), and
//! written as NumPy `.npy`, each to a file in the system's temporary
//! directory through one 64 KiB buffered writer, as `railwear simulate`
//! does (without its final fsync and renames).
//!
//! The share of a run spent on output is (written - discarded) / written.
//! `csv_behind` and `npy_behind` write as `railwear simulate` does: the
//! rows formatted and written on a second thread while the run computes
//! the next ones (`railwear_sim::output::write_behind`), so their share is
//! what the overlap leaves of the output's cost.
//!
//! ```text
//! cargo bench -p railwear-sim --bench output
//! ```
// Benchmark code: a run that fails is a failed benchmark.
#![allow(clippy::expect_used)]

use std::fs::File;
use std::hint::black_box;
use std::io::{BufWriter, Write};
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use railwear_model::{NamedSignals, Plant};
use railwear_paper::catalogue;
use railwear_sim::output::{CsvWriter, NpyWriter, write_behind};
use railwear_sim::{Scenario, SimError, run_plant};

fn e4() -> (Scenario, Plant) {
    let scenario = catalogue::builtin("paper-e4").expect("paper-e4 is built in");
    assert!((scenario.run.output_spacing - 0.001).abs() < 1e-15);
    let plant = Plant::new(&scenario.model).expect("the paper-e4 plant");
    (scenario, plant)
}

fn io(e: std::io::Error) -> SimError {
    SimError::io(std::path::Path::new("bench"), &e)
}

/// One E4 run written as `railwear simulate` writes: rows formatted by
/// `write_row` on a second thread while the run computes the next ones
/// (generic, so the writer's call is the same static call as there).
/// Returns the summary's `abrasion.max` (kept from being optimised away).
fn run_behind(
    scenario: &Scenario,
    plant: &Plant,
    write_row: impl FnMut(f64, &[f64]) -> std::io::Result<()> + Send,
) -> f64 {
    let (out, written) = write_behind(plant.output_names().len(), write_row, |sink| {
        let mut observer = |t: f64, o: &[f64]| sink.push(t, o).map_err(io);
        run_plant(&scenario.name, plant, &scenario.run, Some(&mut observer))
    });
    written.expect("rows written");
    out.expect("E4 runs").summary.abrasion.max
}

fn simulate_e4(c: &mut Criterion) {
    let (scenario, plant) = e4();
    let names = plant.output_names();
    let path = std::env::temp_dir().join(format!("railwear-bench-output-{}", std::process::id()));
    let mut g = c.benchmark_group("simulate_e4_1mm");
    g.sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));

    g.bench_function("discarded", |b| {
        b.iter(|| {
            let mut rows = 0usize;
            let mut observer = |_t: f64, o: &[f64]| -> Result<(), SimError> {
                rows += o.len();
                Ok(())
            };
            let out = run_plant(&scenario.name, &plant, &scenario.run, Some(&mut observer))
                .expect("E4 runs");
            black_box((out.summary.abrasion.max, rows))
        });
    });

    g.bench_function("csv", |b| {
        b.iter(|| {
            let file = BufWriter::with_capacity(1 << 16, File::create(&path).expect("temp file"));
            let mut w = CsvWriter::new(file, names).expect("header");
            let mut observer = |t: f64, o: &[f64]| w.row(t, o).map_err(io);
            let out = run_plant(&scenario.name, &plant, &scenario.run, Some(&mut observer))
                .expect("E4 runs");
            w.into_inner().flush().expect("flush");
            black_box(out.summary.abrasion.max)
        });
    });

    g.bench_function("npy", |b| {
        b.iter(|| {
            let file = BufWriter::with_capacity(1 << 16, File::create(&path).expect("temp file"));
            let mut w = NpyWriter::new(file, names).expect("header");
            let mut observer = |t: f64, o: &[f64]| w.row(t, o).map_err(io);
            let out = run_plant(&scenario.name, &plant, &scenario.run, Some(&mut observer))
                .expect("E4 runs");
            w.finish().expect("npy header").flush().expect("flush");
            black_box(out.summary.abrasion.max)
        });
    });
    g.bench_function("csv_behind", |b| {
        b.iter(|| {
            let file = BufWriter::with_capacity(1 << 16, File::create(&path).expect("temp file"));
            let mut w = CsvWriter::new(file, names).expect("header");
            let max = run_behind(&scenario, &plant, |t, o| w.row(t, o));
            w.into_inner().flush().expect("flush");
            black_box(max)
        });
    });

    g.bench_function("npy_behind", |b| {
        b.iter(|| {
            let file = BufWriter::with_capacity(1 << 16, File::create(&path).expect("temp file"));
            let mut w = NpyWriter::new(file, names).expect("header");
            let max = run_behind(&scenario, &plant, |t, o| w.row(t, o));
            w.finish().expect("npy header").flush().expect("flush");
            black_box(max)
        });
    });
    g.finish();
    let _ = std::fs::remove_file(&path);
}

criterion_group!(benches, simulate_e4);
criterion_main!(benches);
