//! `railwear grow`: corrugation growth over many wheel passages on the
//! passive track and (when the study has a `[semi_active]` section) on the
//! semi-active track with its gain optimised by MCS; `railwear
//! growth-rate`: the linear growth model.

use std::io::Write;
use std::path::Path;

use anyhow::{Context, anyhow};
use indicatif::{ProgressBar, ProgressStyle};
use railwear_growth::{
    GrowthError, GrowthStudy, LinearGrowth, StudyEvent, StudySummary, TrackRun, TrackSummary,
    growth_rates,
};
use railwear_paper::figures::{Curve, Figure, Marker, save};

use crate::atomic::{AtomicFile, StagedDir, write_file};
use crate::failure::Failure;

/// The streamed outputs of one run, and the section's grid \[m\] the
/// profiles are written on.
struct Streams {
    spectrum: AtomicFile,
    profiles: AtomicFile,
    mass: AtomicFile,
    grid: Vec<f64>,
}

impl Streams {
    /// Writes one event's rows: the band levels (`spectrum.csv`), the
    /// removed mass (`removed_mass.csv`) and, at the start, every
    /// `snapshot_every` updates and at the last, the profile
    /// (`profiles.csv`).
    fn write(&mut self, study: &GrowthStudy, event: &StudyEvent<'_>) -> std::io::Result<()> {
        let g = &study.growth;
        let (profiles, grid) = (&mut self.profiles, &self.grid);
        let mut write_profile =
            |track, update: usize, passages: f64, profile: &[f64]| -> std::io::Result<()> {
                let w = profiles.writer()?;
                for (x, r) in grid.iter().zip(profile) {
                    writeln!(w, "{track},{update},{passages},{x},{r:e}")?;
                }
                Ok(())
            };
        match *event {
            StudyEvent::TrackStarted {
                track,
                profile,
                levels,
            } => {
                write_profile(track, 0, 0.0, profile)?;
                let w = self.spectrum.writer()?;
                write!(w, "{track},0,0")?;
                for l in levels {
                    write!(w, ",{l:.4}")?;
                }
                writeln!(w)
            }
            StudyEvent::Updated {
                track,
                record: r,
                profile,
            } => {
                let every = g.snapshot_every;
                if r.update == g.updates || (every > 0 && r.update.is_multiple_of(every)) {
                    write_profile(track, r.update, r.passages, profile)?;
                }
                let w = self.spectrum.writer()?;
                write!(w, "{track},{},{}", r.update, r.passages)?;
                for l in &r.levels {
                    write!(w, ",{l:.4}")?;
                }
                writeln!(w)?;
                writeln!(
                    self.mass.writer()?,
                    "{track},{},{},{:e},{:e},{:e},{:e},{},{:e}",
                    r.update,
                    r.passages,
                    r.removed_mass,
                    r.worn_mass,
                    r.uniform_depth,
                    r.corrugation_rms,
                    r.contact_loss,
                    r.run_in_residual
                )
            }
            StudyEvent::Optimising { .. } => Ok(()),
        }
    }
}

fn load(name: &str) -> Result<GrowthStudy, Failure> {
    GrowthStudy::load(name).map_err(Failure::input)
}

/// Free space asked for before a growth study starts \[bytes\]: above what
/// the built-in studies write (spectra, profiles, figures).
const GROW_BYTES: u64 = 64 << 20;

/// What a growth study found: each track's summary, the band centres and
/// the band the semi-active gain was optimised for.
#[derive(Debug, Clone)]
pub struct GrowthReport {
    /// The passive track, then the semi-active one if the study has it.
    pub tracks: Vec<TrackSummary>,
    /// Band centres \[m\].
    pub centres: Vec<f64>,
    /// The target band \[m\] of the gain search.
    pub target_band_m: Option<f64>,
}

impl GrowthReport {
    /// One line per track, as `railwear grow` prints them.
    #[must_use]
    pub fn text(&self) -> String {
        let mut text = String::new();
        for t in &self.tracks {
            text.push_str(&format!(
                "{:<12} removed {:.4e} kg, fastest-growing band {} at {} dB per 1e5 passages{}\n",
                t.track,
                t.removed_mass_kg,
                t.fastest_growing_wavelength_m
                    .map_or("none".into(), |w| format!("{:.1} mm", w * 1e3)),
                t.fastest_growth_rate_db_per_1e5
                    .map_or("-".into(), |r| format!("{r:.3}")),
                t.gain
                    .map_or(String::new(), |g| format!(" (k_opt = {g:.1} kg)"))
            ));
        }
        text
    }
}

/// `railwear grow --scenario S --out DIR`, committed as a whole.
pub fn run(
    scenario: &str,
    out: &Path,
    threads: Option<usize>,
    passive_only: bool,
) -> Result<(), Failure> {
    let study = load(scenario)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Failure::input(anyhow!("--threads: {e}")))?;
    check(&study, passive_only)?;
    // Checked before the passages' minutes: the directory, its permissions
    // and the free space; everything is written beside it and committed as
    // a whole.
    let staged = StagedDir::begin(out, "grow", &[], GROW_BYTES)?;
    let report = pool.install(|| study_into(&study, staged.path(), passive_only))?;
    staged.commit().map_err(Failure::run)?;
    crate::print_stdout(&report.text())
}

/// The study's input checks that come before any passage: its passive
/// model and, unless `passive_only`, the semi-active gain bounds.
pub fn check(study: &GrowthStudy, passive_only: bool) -> Result<(), Failure> {
    study.passive_model().map_err(Failure::input)?;
    if !passive_only && study.semi_active.is_some() {
        study.gain_bounds().map_err(Failure::input)?;
    }
    Ok(())
}

/// Runs `study` (checked by [`check`]) into the existing directory `dir`
/// on the current rayon pool ([`GrowthStudy::run`]): spectra, profiles
/// and removed mass streamed, then growth rates, summary.json and the
/// figures.
pub fn study_into(
    study: &GrowthStudy,
    dir: &Path,
    passive_only: bool,
) -> Result<GrowthReport, Failure> {
    let open = |name: &str| AtomicFile::create(&dir.join(name)).map_err(Failure::run);
    let mut streams = Streams {
        spectrum: open("spectrum.csv")?,
        profiles: open("profiles.csv")?,
        mass: open("removed_mass.csv")?,
        grid: study.growth.grid(),
    };
    let bands = railwear_growth::third_octave_bands(study.growth.bands[0], study.growth.bands[1]);
    {
        let w = streams.spectrum.writer().map_err(Failure::run)?;
        write!(w, "track,update,passages").map_err(Failure::run)?;
        for b in &bands {
            write!(w, ",L_{:.4}m", b.centre).map_err(Failure::run)?;
        }
        writeln!(w).map_err(Failure::run)?;
        writeln!(
            streams.profiles.writer().map_err(Failure::run)?,
            "track,update,passages,x_m,r_m"
        )
        .map_err(Failure::run)?;
        writeln!(
            streams.mass.writer().map_err(Failure::run)?,
            "track,update,passages,removed_mass_kg,worn_mass_kg,uniform_depth_m,corrugation_rms_m,contact_loss_samples,run_in_residual"
        )
        .map_err(Failure::run)?;
    }
    let tracks = if study.semi_active.is_some() && !passive_only {
        2
    } else {
        1
    };
    let bar = ProgressBar::new((tracks * study.growth.updates) as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{msg:>20} [{bar:40}] {pos}/{len} updates, {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut observer = |event: StudyEvent<'_>| -> Result<(), GrowthError> {
        match &event {
            StudyEvent::TrackStarted { track, .. } => bar.set_message(format!("{track} track")),
            StudyEvent::Updated { .. } => bar.inc(1),
            StudyEvent::Optimising { budget, .. } => {
                bar.set_message(format!("MCS ({budget} probes)"));
            }
        }
        streams
            .write(study, &event)
            .map_err(|e| GrowthError::Observer(format!("cannot write the outputs: {e}")))
    };
    let result = study.run(passive_only, Some(&mut observer));
    bar.finish_and_clear();
    let outcome = result.map_err(|e| {
        if e.is_input() {
            Failure::input(e)
        } else {
            Failure::run(e)
        }
    })?;
    let summary = outcome.summary(study);
    // Growth rates per band, both tracks side by side.
    let mut csv = String::from("band_centre_m");
    for t in &summary.tracks {
        csv.push_str(&format!(",{}_db_per_1e5", t.track));
    }
    csv.push('\n');
    for (i, c) in summary.band_centres_m.iter().enumerate() {
        csv.push_str(&format!("{c}"));
        for t in &summary.tracks {
            match t.growth_rate_db_per_1e5[i] {
                Some(r) => csv.push_str(&format!(",{r}")),
                None => csv.push(','),
            }
        }
        csv.push('\n');
    }
    write_file(&dir.join("growth_rates.csv"), csv.as_bytes()).map_err(Failure::run)?;
    let json = serde_json::to_string_pretty(&summary).map_err(|e| Failure::run(anyhow!(e)))?;
    write_file(&dir.join("summary.json"), json.as_bytes()).map_err(Failure::run)?;
    figures(study, &summary, &outcome.tracks, dir).map_err(Failure::run)?;
    streams.spectrum.commit().map_err(Failure::run)?;
    streams.profiles.commit().map_err(Failure::run)?;
    streams.mass.commit().map_err(Failure::run)?;
    Ok(GrowthReport {
        tracks: summary.tracks,
        centres: summary.band_centres_m,
        target_band_m: summary.target_band_m,
    })
}

fn figures(
    study: &GrowthStudy,
    summary: &StudySummary,
    runs: &[TrackRun],
    out: &Path,
) -> anyhow::Result<()> {
    let centres = &summary.band_centres_m;
    // Spectrum against passages: one curve per band (the five fastest
    // labelled), for each track.
    for TrackRun {
        track, outcome: o, ..
    } in runs
    {
        let mut x = vec![0.0];
        x.extend(&o.passages);
        let rates = growth_rates(o);
        let mut order: Vec<usize> = (0..centres.len()).filter(|i| rates[*i].is_some()).collect();
        order.sort_by(|a, b| {
            rates[*b]
                .unwrap_or(0.0)
                .total_cmp(&rates[*a].unwrap_or(0.0))
        });
        let series: Vec<(String, Vec<f64>)> = order
            .iter()
            .take(5)
            .map(|&b| {
                let mut y = vec![o.initial_levels[b]];
                y.extend(o.levels.iter().map(|l| l[b]));
                (format!("{:.1} mm", centres[b] * 1e3), y)
            })
            .collect();
        let curves = series
            .iter()
            .enumerate()
            .map(|(i, (label, y))| Curve {
                label,
                x: &x,
                y,
                colour: i,
            })
            .collect();
        let fig = Figure {
            title: format!(
                "{}: roughness level of the fastest-growing bands, {track} track",
                study.name
            ),
            x_label: "passages",
            y_label: "L_r [dB re 1 um]",
            x_range: [0.0, *x.last().unwrap_or(&1.0)],
            log: false,
            curves,
            markers: Vec::new(),
        };
        save(&fig, &out.join(format!("spectrum_{track}")))?;
    }
    // Growth rate against wavelength, passive against semi-active, with the
    // fixing mechanisms at the mix's most common speed.
    let centres_mm: Vec<f64> = centres.iter().map(|c| c * 1e3).collect();
    let rates: Vec<Vec<f64>> = summary
        .tracks
        .iter()
        .map(|t| {
            t.growth_rate_db_per_1e5
                .iter()
                .map(|r| r.unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let labels: Vec<String> = summary
        .tracks
        .iter()
        .map(|t| match t.gain {
            Some(g) => format!("{} (k_opt {g:.0} kg)", t.track),
            None => t.track.to_string(),
        })
        .collect();
    let curves = rates
        .iter()
        .zip(&labels)
        .enumerate()
        .map(|(i, (y, label))| Curve {
            label,
            x: &centres_mm,
            y,
            colour: if i == 0 { 0 } else { 1 },
        })
        .collect();
    let main_speed = study
        .growth
        .traffic
        .iter()
        .max_by(|a, b| a.share.total_cmp(&b.share))
        .map_or(0.0, |t| t.speed);
    let marks: Vec<(f64, String)> = summary
        .mechanisms
        .iter()
        .find(|(v, _)| *v == main_speed)
        .map(|(v, m)| {
            m.iter()
                .map(|m| {
                    (
                        m.wavelength * 1e3,
                        format!("{} at {v} m/s ({:.1} mm)", m.name, m.wavelength * 1e3),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    let lo = centres_mm.first().copied().unwrap_or(10.0);
    let hi = centres_mm.last().copied().unwrap_or(500.0);
    let fig = Figure {
        title: format!("{}: growth rate per one-third-octave band", study.name),
        x_label: "wavelength [mm]",
        y_label: "growth rate [dB per 1e5 passages]",
        x_range: [lo, hi],
        log: false,
        curves,
        markers: marks
            .iter()
            .filter(|(x, _)| *x >= lo && *x <= hi)
            .map(|(x, label)| Marker { x: *x, label })
            .collect(),
    };
    save(&fig, &out.join("growth_rate")).context("growth-rate figure")?;
    Ok(())
}

/// `railwear growth-rate --scenario S`: the linear model's growth rate per
/// band (and on a fine grid into `--out FILE.csv`).
pub fn run_linear(scenario: &str, out: Option<&Path>) -> Result<(), Failure> {
    let study = load(scenario)?;
    let model = study.passive_model().map_err(Failure::input)?;
    let g = &study.growth;
    let linear = LinearGrowth::new(&model, &g.traffic, g.wear, g.filter).map_err(|e| {
        Failure::input(anyhow::Error::new(e).context(format!(
            "the linear growth model needs a time-invariant track (continuous support, no device; try growth-paper-slab), and `{scenario}`"
        )))
    })?;
    let bands = railwear_growth::third_octave_bands(g.bands[0], g.bands[1]);
    let mut text = String::from("band [mm]   g per passage   dB per 1e5 passages\n");
    let mut best: Option<(f64, f64)> = None;
    for b in &bands {
        let r = linear.rate(b.centre);
        if best.is_none_or(|(_, v)| r.decibels_per_1e5 > v) {
            best = Some((b.centre, r.decibels_per_1e5));
        }
        text.push_str(&format!(
            "{:>9.1}   {:>13.4e}   {:>19.4}\n",
            b.centre * 1e3,
            r.growth,
            r.decibels_per_1e5
        ));
    }
    if let Some((w, v)) = best {
        text.push_str(&format!(
            "fastest-growing band: {:.1} mm, {v:.4} dB per 1e5 passages\n",
            w * 1e3
        ));
    }
    if let Some(path) = out {
        let mut csv =
            String::from("wavelength_m,growth_per_passage,phase_per_passage,db_per_1e5\n");
        let n = 400;
        let (lo, hi) = (g.bands[0].ln(), g.bands[1].ln());
        for i in 0..n {
            let w = (lo + (hi - lo) * i as f64 / (n - 1) as f64).exp();
            let r = linear.rate(w);
            csv.push_str(&format!(
                "{w},{},{},{}\n",
                r.growth, r.phase, r.decibels_per_1e5
            ));
        }
        write_file(path, csv.as_bytes()).map_err(Failure::run)?;
    }
    crate::print_stdout(&text)
}
