//! `railwear reproduce`: run E1 to E7 on both model families, draw the
//! figures, write the data behind them, the claims and a readable report.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use railwear_model::measures::Spectrum;
use railwear_sim::{RunOutput, SimError, WindowSeries};
use serde::Serialize;
use thiserror::Error;

use crate::claims::{Claim, claims};
use crate::experiments::{ExperimentOptions, Experiments, run_family};
use crate::figures::{Curve, Figure, FigureError, Marker, save};

/// Why the reproduction failed.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ReproduceError {
    /// A simulation or the optimisation failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A figure could not be drawn.
    #[error(transparent)]
    Figure(#[from] FigureError),
    /// A file could not be written.
    #[error("{}: {message}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

fn csv(header: &[&str], columns: &[&[f64]]) -> String {
    let mut s = header.join(",");
    s.push('\n');
    let rows = columns.iter().map(|c| c.len()).min().unwrap_or(0);
    for i in 0..rows {
        for (j, c) in columns.iter().enumerate() {
            if j > 0 {
                s.push(',');
            }
            let _ = write!(s, "{:e}", c[i]);
        }
        s.push('\n');
    }
    s
}

/// What the reproduction produced.
#[derive(Debug, Clone, Serialize)]
pub struct Reproduction {
    /// The claims, evaluated on every family.
    pub claims: Vec<Claim>,
    /// Files written, relative to the output folder.
    pub files: Vec<String>,
}

struct Writer<'a> {
    root: &'a Path,
    files: Vec<String>,
}

impl Writer<'_> {
    fn file(&mut self, rel: &str, bytes: &[u8]) -> Result<(), ReproduceError> {
        let path = self.root.join(rel);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| ReproduceError::Io {
                path: dir.to_path_buf(),
                message: e.to_string(),
            })?;
        }
        crate::atomic::write_atomic(&path, bytes).map_err(|e| ReproduceError::Io {
            path: path.clone(),
            message: e.to_string(),
        })?;
        self.files.push(rel.to_string());
        Ok(())
    }

    fn figure(&mut self, rel_stem: &str, fig: &Figure<'_>) -> Result<(), ReproduceError> {
        let stem = self.root.join(rel_stem);
        if let Some(dir) = stem.parent() {
            std::fs::create_dir_all(dir).map_err(|e| ReproduceError::Io {
                path: dir.to_path_buf(),
                message: e.to_string(),
            })?;
        }
        save(fig, &stem)?;
        self.files.push(format!("{rel_stem}.png"));
        self.files.push(format!("{rel_stem}.svg"));
        Ok(())
    }
}

fn magnitude(x: &[f64]) -> Vec<f64> {
    x.iter().map(|v| v.abs()).collect()
}

/// The figures and data of one family.
fn family_outputs(w: &mut Writer<'_>, e: &Experiments) -> Result<(), ReproduceError> {
    let f = &e.family;
    let window = |run: &RunOutput| -> [f64; 2] { run.summary.window };
    let win = window(&e.e4);
    let s4: &WindowSeries = &e.e4.window;
    // E1: Fig. 3 (drawn in mm; the CSV is in SI units).
    let h_mm: Vec<f64> = s4.h.iter().map(|h| 1e3 * h).collect();
    let dk_mn: Vec<f64> = s4.dk_t.iter().map(|k| 1e-6 * k).collect();
    w.file(
        &format!("{f}/fig03_irregularity.csv"),
        csv(&["xi_m", "h_m"], &[&s4.xi, &s4.h]).as_bytes(),
    )?;
    w.figure(
        &format!("{f}/fig03_irregularity"),
        &Figure {
            title: format!("Fig. 3 ({f}): realisation of the rail irregularity"),
            x_label: "Distance [m]",
            y_label: "Rail irregularity h [mm]",
            x_range: win,
            log: false,
            curves: vec![Curve {
                label: "",
                x: &s4.xi,
                y: &h_mm,
                colour: 0,
            }],
            markers: vec![],
        },
    )?;
    // E2: Fig. 4.
    w.file(
        &format!("{f}/fig04_stiffness.csv"),
        csv(&["xi_m", "dk_t_N_per_m"], &[&s4.xi, &s4.dk_t]).as_bytes(),
    )?;
    w.figure(
        &format!("{f}/fig04_stiffness"),
        &Figure {
            title: format!("Fig. 4 ({f}): track stiffness variation"),
            x_label: "Distance [m]",
            y_label: "Stiffness variation dk_t [MN/m]",
            x_range: win,
            log: false,
            curves: vec![Curve {
                label: "",
                x: &s4.xi,
                y: &dk_mn,
                colour: 0,
            }],
            markers: vec![],
        },
    )?;
    // E3-E6: Figs. 5-8.
    let cases: [(&str, &str, &RunOutput); 4] = [
        (
            "fig05_abrasion_e3",
            "Fig. 5 (E3): constant track stiffness, full irregularities",
            &e.e3,
        ),
        (
            "fig06_abrasion_e4",
            "Fig. 6 (E4): variable track stiffness, full irregularities",
            &e.e4,
        ),
        (
            "fig07_abrasion_e5",
            "Fig. 7 (E5): constant track stiffness, irregularities x 1/10",
            &e.e5,
        ),
        (
            "fig08_abrasion_e6",
            "Fig. 8 (E6): variable track stiffness, irregularities x 1/10",
            &e.e6,
        ),
    ];
    for (stem, title, run) in cases {
        let s = &run.window;
        let abs = magnitude(&s.abrasion);
        w.file(
            &format!("{f}/{stem}.csv"),
            csv(
                &["xi_m", "w_N", "abs_w_N", "W_J_per_m", "eps", "N_N", "T_N"],
                &[
                    &s.xi,
                    &s.abrasion,
                    &abs,
                    &s.wear_number,
                    &s.creepage,
                    &s.normal_force,
                    &s.longitudinal_force,
                ],
            )
            .as_bytes(),
        )?;
        w.figure(
            &format!("{f}/{stem}"),
            &Figure {
                title: format!("{title} ({f})"),
                x_label: "Distance [m]",
                y_label: "Abrasion rate |w| = |T eps| [N]",
                x_range: win,
                log: false,
                curves: vec![Curve {
                    label: "",
                    x: &s.xi,
                    y: &abs,
                    colour: 0,
                }],
                markers: vec![],
            },
        )?;
    }
    // E7: Fig. 11.
    let passive = e.e7.case("passive");
    let semi = e.e7.case("semi-active");
    if let (Some(p), Some(sa)) = (passive, semi) {
        let pa = magnitude(&p.window.abrasion);
        let sb = magnitude(&sa.window.abrasion);
        w.file(
            &format!("{f}/fig11_semi_active.csv"),
            csv(
                &["xi_m", "abs_w_passive_N", "abs_w_semi_active_N", "i_act_A"],
                &[&p.window.xi, &pa, &sb, &sa.window.current],
            )
            .as_bytes(),
        )?;
        let label = format!("semi-active, k_opt = {:.0} kg", e.e7.gain);
        w.figure(
            &format!("{f}/fig11_semi_active"),
            &Figure {
                title: format!(
                    "Fig. 11 ({f}): semi-active track, max |w| -{:.0} %",
                    100.0 * sa.max_reduction
                ),
                x_label: "Distance [m]",
                y_label: "Abrasion rate |w| [N]",
                x_range: win,
                log: false,
                curves: vec![
                    Curve {
                        label: "passive",
                        x: &p.window.xi,
                        y: &pa,
                        colour: 4,
                    },
                    Curve {
                        label: &label,
                        x: &sa.window.xi,
                        y: &sb,
                        colour: 1,
                    },
                ],
                markers: vec![],
            },
        )?;
    }
    // Spectra of w against wavelength, E3-E7.
    let torsion_wavelength = e.speed / e.torsion_frequency;
    let torsion_label = format!("v / f_torsion = {:.1} cm", 100.0 * torsion_wavelength);
    let sleeper_label = format!("sleeper spacing d = {:.2} m", e.sleeper_spacing);
    let mut spectra: Vec<(&str, &WindowSeries)> = vec![
        ("E3", &e.e3.window),
        ("E4", &e.e4.window),
        ("E5", &e.e5.window),
        ("E6", &e.e6.window),
    ];
    if let Some(sa) = semi {
        spectra.push(("E7", &sa.window));
    }
    let spacing = e.e4.summary.output_spacing;
    for (id, s) in spectra {
        let sp = Spectrum::of(&s.abrasion, spacing, 8);
        let wavelength: Vec<f64> = sp.wavenumber.iter().map(|q| 1.0 / q).collect();
        let lower = id.to_lowercase();
        w.file(
            &format!("{f}/spectrum_{lower}.csv"),
            csv(
                &["wavelength_m", "amplitude_w_N"],
                &[&wavelength, &sp.amplitude],
            )
            .as_bytes(),
        )?;
        w.figure(
            &format!("{f}/spectrum_{lower}"),
            &Figure::abrasion_spectrum(
                format!("Spectrum of the abrasion rate w, {id} ({f})"),
                &wavelength,
                &sp.amplitude,
                vec![
                    Marker {
                        x: torsion_wavelength,
                        label: &torsion_label,
                    },
                    Marker {
                        x: e.sleeper_spacing,
                        label: &sleeper_label,
                    },
                ],
            ),
        )?;
    }
    // E7's optimum and history.
    w.file(
        &format!("{f}/e7_optimum.json"),
        serde_json::to_string_pretty(&e.e7)
            .map_err(|err| ReproduceError::Io {
                path: w.root.join(f),
                message: err.to_string(),
            })?
            .as_bytes(),
    )?;
    let gains: Vec<f64> = e.e7.history.iter().map(|h| h.gain).collect();
    let objectives: Vec<f64> = e.e7.history.iter().map(|h| h.objective).collect();
    w.file(
        &format!("{f}/e7_history.csv"),
        csv(&["gain_kg", "max_abs_w_N"], &[&gains, &objectives]).as_bytes(),
    )?;
    Ok(())
}

fn report_markdown(claims: &[Claim], families: &[Experiments]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Reproduction of Vaculín, Valášek & Preumont\n");
    let _ = writeln!(
        md,
        "Generated by `railwear reproduce`. Experiments E1-E7 (MODEL.md section 9) at v = 15 m/s over 0.5 s (7.5 m), evaluated between 5 m and 7 m, on the model families {}. \"Abrasion rate\" in the figures is |w| = |T eps| [N] (MODEL.md section 8).\n",
        families
            .iter()
            .map(|e| format!("`{}`", e.family))
            .collect::<Vec<_>>()
            .join(" and ")
    );
    let _ = writeln!(md, "## Claims\n");
    let _ = write!(md, "| claim | the paper says | quantity | criterion |");
    for e in families {
        let _ = write!(md, " {} |", e.family);
    }
    let _ = writeln!(md, " holds in |");
    let _ = write!(md, "|---|---|---|---|");
    for _ in families {
        let _ = write!(md, "---|");
    }
    let _ = writeln!(md, "---|");
    for c in claims {
        let _ = write!(
            md,
            "| {} | {} | {} | {} |",
            c.id, c.paper, c.quantity, c.criterion
        );
        for r in &c.results {
            let _ = write!(
                md,
                " {:.4} ({}) |",
                r.value,
                if r.holds { "holds" } else { "does not hold" }
            );
        }
        let held = if c.held_by.is_empty() {
            "none".to_string()
        } else {
            c.held_by.join(", ")
        };
        let _ = writeln!(md, " {held} |");
    }
    let _ = writeln!(md, "\n### What was measured\n");
    for c in claims {
        let _ = writeln!(md, "- **{}**", c.id);
        for r in &c.results {
            let details: Vec<String> = r
                .details
                .iter()
                .map(|(k, v)| format!("{k} = {v:.4}"))
                .collect();
            let _ = writeln!(
                md,
                "  - {}: value {:.4}; {}",
                r.preset,
                r.value,
                details.join(", ")
            );
        }
        if !c.note.is_empty() {
            let _ = writeln!(md, "  - {}", c.note);
        }
    }
    for e in families {
        let f = &e.family;
        let _ = writeln!(md, "\n## Figures: `{f}` model\n");
        let _ = writeln!(
            md,
            "Torsional mode {:.1} Hz (wavelength v/f = {:.2} cm); E7 optimum k_opt = {:.1} kg after {} simulations ({}).\n",
            e.torsion_frequency,
            100.0 * e.speed / e.torsion_frequency,
            e.e7.gain,
            e.e7.evaluations,
            e.e7.stop_reason
        );
        let _ = writeln!(
            md,
            "| case | max \\|w\\| [N] | mean \\|w\\| [N] | long waves [N] | short waves [N] | max reduction |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|");
        for c in &e.e7.comparison {
            let _ = writeln!(
                md,
                "| {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.1} % |",
                c.label,
                c.abrasion_max,
                c.abrasion_mean,
                c.long_waves,
                c.short_waves,
                100.0 * c.max_reduction
            );
        }
        let _ = writeln!(md);
        for stem in FIGURES {
            let _ = writeln!(md, "![{f} {stem}]({f}/{stem}.png)\n");
        }
    }
    md
}

/// The figures of each family's folder, by file stem: each is written as
/// `<stem>.png`, `<stem>.svg` and its data `<stem>.csv`.
pub const FIGURES: [&str; 12] = [
    "fig03_irregularity",
    "fig04_stiffness",
    "fig05_abrasion_e3",
    "fig06_abrasion_e4",
    "fig07_abrasion_e5",
    "fig08_abrasion_e6",
    "fig11_semi_active",
    "spectrum_e3",
    "spectrum_e4",
    "spectrum_e5",
    "spectrum_e6",
    "spectrum_e7",
];

/// The text of `claims.json`: `{"claims": [...]}`, pretty-printed.
///
/// # Errors
/// A value serde_json cannot write.
pub fn claims_json(claims: &[Claim]) -> Result<String, serde_json::Error> {
    serde_json::to_string_pretty(&serde_json::json!({ "claims": claims }))
}

/// Runs the reproduction into `out` (created if needed) for `families`.
/// `progress(label, done, total)` reports each step.
///
/// # Errors
/// A failed simulation, figure or file.
pub fn reproduce(
    out: &Path,
    families: &[&str],
    options: &ExperimentOptions,
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<Reproduction, ReproduceError> {
    let mut experiments = Vec::with_capacity(families.len());
    for f in families {
        experiments.push(run_family(f, options, progress)?);
    }
    let claims = claims(&experiments);
    std::fs::create_dir_all(out).map_err(|e| ReproduceError::Io {
        path: out.to_path_buf(),
        message: e.to_string(),
    })?;
    let mut w = Writer {
        root: out,
        files: Vec::new(),
    };
    for e in &experiments {
        progress(&format!("{} figures", e.family), 0, 1);
        family_outputs(&mut w, e)?;
    }
    let text = claims_json(&claims).map_err(|e| ReproduceError::Io {
        path: out.join("claims.json"),
        message: e.to_string(),
    })?;
    w.file("claims.json", text.as_bytes())?;
    w.file(
        "REPORT.md",
        report_markdown(&claims, &experiments).as_bytes(),
    )?;
    Ok(Reproduction {
        claims,
        files: w.files,
    })
}
