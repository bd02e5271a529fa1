//! `railwear reproduce`: the paper's experiments E1 to E7 on both model
//! families, with figures, the data behind them, claims.json and REPORT.md,
//! a corrugation-growth study (passive against semi-active) in `growth/`
//! and the flexible track's experiments F1-F3 in `flexible/`, each with
//! its section in REPORT.md.

use std::path::Path;

use anyhow::anyhow;
use railwear_paper::{ExperimentOptions, reproduce};

use crate::atomic::{StagedDir, write_file};
use crate::failure::Failure;
use crate::grow::{GrowthReport, study_into};
use crate::optimise::progress_bar;

/// The growth study of the reproduction: small enough to keep the whole
/// reproduction within seconds, with a semi-active track in the loop.
pub const GROWTH_STUDY: &str = "growth-paper-quick";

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
    bar.set_message(format!("growth ({GROWTH_STUDY})"));
    let study = railwear_growth::GrowthStudy::builtin(GROWTH_STUDY)
        .ok_or_else(|| Failure::run(anyhow!("the built-in study {GROWTH_STUDY} is missing")))?;
    let growth_dir = staged.path().join("growth");
    std::fs::create_dir(&growth_dir).map_err(|e| Failure::run(anyhow!(e)))?;
    let growth = study_into(&study, &growth_dir, false)?;
    let growth_files = std::fs::read_dir(&growth_dir)
        .map_err(|e| Failure::run(anyhow!(e)))?
        .count();
    let flexible_dir = staged.path().join("flexible");
    std::fs::create_dir(&flexible_dir).map_err(|e| Failure::run(anyhow!(e)))?;
    let (flexible, flexible_section) =
        crate::flexible_family::study_into(&flexible_dir, &mut |label| {
            bar.set_message(label.to_string());
        })?;
    let flexible_files = std::fs::read_dir(&flexible_dir)
        .map_err(|e| Failure::run(anyhow!(e)))?
        .count();
    // The flexible family's claims join the lumped families' in claims.json.
    let mut claims = result.claims.clone();
    railwear_paper::claims::add_results(&mut claims, flexible.claims.clone());
    let json = railwear_paper::claims_json(&claims).map_err(|e| Failure::run(anyhow!(e)))?;
    write_file(&staged.path().join("claims.json"), json.as_bytes()).map_err(Failure::run)?;
    let report_path = staged.path().join("REPORT.md");
    let mut report = std::fs::read_to_string(&report_path).map_err(|e| Failure::run(anyhow!(e)))?;
    report.push_str(&growth_section(&study, &growth));
    report.push_str(&flexible_section);
    write_file(&report_path, report.as_bytes()).map_err(Failure::run)?;
    staged.commit().map_err(Failure::run)?;
    bar.finish_and_clear();
    let mut text = format!(
        "reproduced in {:.1} s: {} files in {}\n",
        started.elapsed().as_secs_f64(),
        result.files.len() + growth_files + flexible_files,
        dir.display()
    );
    for c in &claims {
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
    text.push_str(&format!("  growth ({GROWTH_STUDY}):\n"));
    for line in growth.text().lines() {
        text.push_str(&format!("    {line}\n"));
    }
    text.push_str(&format!(
        "  flexible: mid-span receptance peak {:.0} Hz ({:+.2} % from pinned-pinned); \
         F3 semi-active cut {:.1} % (C5 {})\n",
        flexible.midspan_peak_hz,
        100.0 * flexible.pinned_pinned_offset,
        100.0 * flexible.f3_max_reduction,
        if flexible.c5_holds {
            "holds"
        } else {
            "does not hold"
        }
    ));
    crate::print_stdout(&text)
}

/// REPORT.md's growth section: which wavelengths grow on the passive
/// track and how the semi-active track changes their growth, band by band.
fn growth_section(study: &railwear_growth::GrowthStudy, g: &GrowthReport) -> String {
    use std::fmt::Write as _;
    let mut md = format!(
        "\n## Corrugation growth over many passages (`railwear grow --scenario {GROWTH_STUDY}`)\n\n\
         The study: {} (section x = {}-{} m). Outputs in `growth/` (spectra, growth rates, \
         removed mass, profiles, summary.json, figures).\n\n",
        study.description, study.growth.section[0], study.growth.section[1],
    );
    let rate = |t: usize, i: usize| g.tracks[t].growth_rate_db_per_1e5[i];
    // What it finds: the bands that grow fastest on the passive track
    // (within 80 % of the largest rate) and how the semi-active track
    // changes their growth.
    let passive_max = (0..g.centres.len())
        .filter_map(|i| rate(0, i))
        .fold(f64::NEG_INFINITY, f64::max);
    let fast: Vec<usize> = (0..g.centres.len())
        .filter(|&i| rate(0, i).is_some_and(|r| r > 0.0 && r >= 0.8 * passive_max))
        .collect();
    if let (Some(&lo), Some(&hi)) = (fast.first(), fast.last()) {
        let _ = write!(
            md,
            "On the passive track the bands from {:.1} to {:.1} mm grow fastest (within 80 % \
             of the largest rate, {passive_max:.2} dB per 1e5 passages).",
            g.centres[lo] * 1e3,
            g.centres[hi] * 1e3
        );
        if g.tracks.len() == 2 {
            let changes: Vec<f64> = fast
                .iter()
                .filter_map(|&i| rate(0, i).zip(rate(1, i)).map(|(p, s)| s - p))
                .collect();
            let (cmin, cmax) = changes
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| {
                    (a.min(*c), b.max(*c))
                });
            let _ = write!(
                md,
                " The semi-active track changes their growth by {cmin:+.2} to {cmax:+.2} dB \
                 per 1e5 passages."
            );
        }
        md.push_str("\n\n");
    }
    for t in &g.tracks {
        let _ = writeln!(
            md,
            "- **{}**{}: fastest-growing band {} at {} dB per 1e5 passages; removed {:.4e} kg.",
            t.track,
            t.gain.map_or(String::new(), |k| format!(
                " (k_opt = {k:.1} kg, optimised by MCS for the band {})",
                g.target_band_m
                    .map_or("-".into(), |w| format!("{:.1} mm", w * 1e3))
            )),
            t.fastest_growing_wavelength_m
                .map_or("none".into(), |w| format!("{:.1} mm", w * 1e3)),
            t.fastest_growth_rate_db_per_1e5
                .map_or("-".into(), |r| format!("{r:.2}")),
            t.removed_mass_kg,
        );
    }
    let _ = writeln!(md);
    let mut header = String::from("| band centre [mm] |");
    let mut rule = String::from("|---|");
    for t in &g.tracks {
        let _ = write!(header, " {} [dB per 1e5] |", t.track);
        rule.push_str("---|");
    }
    if g.tracks.len() == 2 {
        header.push_str(" change [dB per 1e5] |");
        rule.push_str("---|");
    }
    let _ = writeln!(md, "{header}\n{rule}");
    for (i, c) in g.centres.iter().enumerate() {
        let mut row = format!("| {:.1} |", c * 1e3);
        for t in 0..g.tracks.len() {
            let _ = write!(
                row,
                " {} |",
                rate(t, i).map_or("-".into(), |r| format!("{r:.2}"))
            );
        }
        if g.tracks.len() == 2 {
            let change = rate(0, i).zip(rate(1, i)).map(|(p, s)| s - p);
            let _ = write!(
                row,
                " {} |",
                change.map_or("-".into(), |d| format!("{d:+.2}"))
            );
        }
        let _ = writeln!(md, "{row}");
    }
    for t in &g.tracks {
        let _ = writeln!(
            md,
            "\n![growth spectrum, {0}](growth/spectrum_{0}.png)",
            t.track
        );
    }
    md.push_str("\n![growth rate against wavelength](growth/growth_rate.png)\n");
    md
}
