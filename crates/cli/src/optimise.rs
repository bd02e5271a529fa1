//! `railwear optimise`: experiment E7, the acceleration-feedback gain of the
//! semi-active track optimised by MCS, with its comparison.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::Path;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressStyle};
use railwear_sim::{OptimiseOutput, optimise_gain};

use crate::atomic::{StagedDir, write_file};
use crate::failure::Failure;

/// File name of the optimum and the comparison.
pub const OPTIMUM: &str = "optimum.json";
/// File name of the evaluation history.
pub const HISTORY: &str = "history.csv";

/// A progress bar on stderr, hidden when stderr is not a terminal.
pub fn progress_bar(len: u64, what: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    if let Ok(style) =
        ProgressStyle::with_template("{spinner} {msg:<28} [{bar:40}] {pos}/{len} ({elapsed})")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_string());
    bar
}

fn history_csv(out: &OptimiseOutput) -> String {
    let mut s = String::from("evaluation,gain_kg,max_abs_w_N\n");
    for (i, h) in out.history.iter().enumerate() {
        let _ = writeln!(s, "{},{},{}", i + 1, h.gain, h.objective);
    }
    s
}

/// Runs E7 on `scenario` into `dir`.
pub fn run(scenario: &str, dir: &Path, evaluations: Option<usize>) -> Result<(), Failure> {
    let mut s = crate::load_scenario(scenario)?;
    crate::build_plant(&s, scenario)?;
    s.validate_run().map_err(Failure::input)?;
    let Some(spec) = s.optimise.as_mut() else {
        return Err(Failure::input(anyhow!(
            "scenario `{scenario}` has no [optimise] table: use an E7 scenario (paper-e7, extended-e7)"
        )));
    };
    if let Some(n) = evaluations {
        if n == 0 {
            return Err(Failure::input(anyhow!(
                "--evaluations = 0 is out of range: expected at least 1"
            )));
        }
        spec.max_evaluations = n;
    }
    // Checked before minutes of simulations: the directory, its
    // permissions and the free space (the history is a few kB).
    let staged = StagedDir::begin(dir, "optimise", &[OPTIMUM, HISTORY], 1 << 20)?;
    let bar = progress_bar(0, &format!("optimising {}", s.name));
    let out = optimise_gain(
        &s,
        &railwear_paper::catalogue::E7_BANDS,
        &mut |n, nf, _best| {
            bar.set_length(nf as u64);
            bar.set_position(n as u64);
        },
    )
    .map_err(|e| match e {
        railwear_sim::SimError::Optimiser(_)
        | railwear_sim::SimError::Run { .. }
        | railwear_sim::SimError::Setting { .. } => Failure::input(e),
        other => Failure::run(other),
    })?;
    bar.finish_and_clear();
    let json = serde_json::to_string_pretty(&out).map_err(|e| Failure::run(anyhow!(e)))?;
    write_file(&staged.path().join(OPTIMUM), json.as_bytes()).map_err(Failure::run)?;
    write_file(&staged.path().join(HISTORY), history_csv(&out).as_bytes()).map_err(Failure::run)?;
    staged.commit().map_err(Failure::run)?;
    let mut text = format!(
        "{}: k_opt = {:.2} kg, window max |w| = {:.4e} N after {} simulations ({})\n",
        out.scenario, out.gain, out.objective, out.evaluations, out.stop_reason
    );
    for c in &out.comparison {
        let _ = writeln!(
            text,
            "  {:<12} max |w| {:.4e} N ({:+.1} %)  mean |w| {:.4e} N  long waves {:.3e}  short waves {:.3e}",
            c.label,
            c.abrasion_max,
            -100.0 * c.max_reduction,
            c.abrasion_mean,
            c.long_waves,
            c.short_waves
        );
    }
    if let Some(first) = out.failures.first() {
        let _ = writeln!(
            text,
            "  {} of {} simulations failed and counted as +infinity (all in {OPTIMUM}); the first, k = {:.2} kg: {}",
            out.failed_evaluations, out.evaluations, first.gain, first.error
        );
    }
    crate::print_stdout(&text)
}
