//! `railwear reproduce`: the paper's experiments E1 to E7 on both model
//! families, with figures, the data behind them, claims.json and REPORT.md.

use std::path::Path;

use anyhow::anyhow;
use railwear_paper::{ExperimentOptions, reproduce};

use crate::atomic::StagedDir;
use crate::failure::Failure;
use crate::optimise::progress_bar;

/// Free space asked for before a reproduction starts \[bytes\]: above what
/// both families write.
const REPRODUCE_BYTES: u64 = 64 << 20;

/// Runs the reproduction into `dir`, committed as a whole.
pub fn run(dir: &Path, families: &[String]) -> Result<(), Failure> {
    for f in families {
        if railwear_model::presets::by_name(f).is_none() {
            return Err(Failure::input(anyhow!(
                "unknown model family `{f}`: expected one of {}",
                railwear_model::presets::NAMES.join(", ")
            )));
        }
    }
    let names: Vec<&str> = families.iter().map(String::as_str).collect();
    // Checked before the experiments' minutes: the directory, its
    // permissions and the free space (the figures, CSVs and report of both
    // families take about REPRODUCE_BYTES).
    let staged = StagedDir::begin(dir, "reproduce", &[], REPRODUCE_BYTES)?;
    let bar = progress_bar(0, "reproducing");
    let started = std::time::Instant::now();
    let result = reproduce(
        staged.path(),
        &names,
        &ExperimentOptions::default(),
        &mut |label, n, nf| {
            bar.set_message(label.to_string());
            bar.set_length(nf as u64);
            bar.set_position(n as u64);
        },
    )
    .map_err(Failure::run)?;
    staged.commit().map_err(Failure::run)?;
    bar.finish_and_clear();
    let mut text = format!(
        "reproduced in {:.1} s: {} files in {}\n",
        started.elapsed().as_secs_f64(),
        result.files.len(),
        dir.display()
    );
    for c in &result.claims {
        let values: Vec<String> = c
            .results
            .iter()
            .map(|r| {
                format!(
                    "{} {:.4} {}",
                    r.preset,
                    r.value,
                    if r.holds { "holds" } else { "does not hold" }
                )
            })
            .collect();
        text.push_str(&format!("  {}: {}\n", c.id, values.join("; ")));
    }
    crate::print_stdout(&text)
}
