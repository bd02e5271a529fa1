//! `railwear receptance`: the flexible track's point receptance
//! `alpha(f) = w / F` (TRACK.md section 2) as CSV and a figure.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::anyhow;
use railwear_model::flexible::{
    DampingModel, Receptance, ReceptancePoint, frequency_grid, receptance_at_device_current,
};
use railwear_paper::figures::{Bode, Curve, save_bode};

use crate::atomic::{StagedDir, write_file};
use crate::failure::Failure;

/// The CSV written into the output directory.
pub const CSV: &str = "receptance.csv";
/// The figure's stem (`.png` and `.svg`).
pub const FIGURE: &str = "receptance";

/// What `railwear receptance` was asked.
#[derive(Debug)]
pub struct Request<'a> {
    /// Scenario name or file.
    pub scenario: &'a str,
    /// Points: `midspan`, `sleeper`, or a distance along the track \[m\].
    pub at: &'a [String],
    /// First frequency \[Hz\].
    pub from: f64,
    /// Last frequency \[Hz\].
    pub to: f64,
    /// Frequency step \[Hz\].
    pub step: f64,
    /// Hysteretic (loss factors) or viscous damping.
    pub damping: DampingModel,
    /// The current the devices are held at \[A\].
    pub device_current: f64,
    /// Output directory.
    pub out: &'a Path,
}

fn parse_point(s: &str) -> Result<ReceptancePoint, Failure> {
    match s.trim() {
        "midspan" | "mid-span" => Ok(ReceptancePoint::Midspan),
        "sleeper" => Ok(ReceptancePoint::Sleeper),
        other => other
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .map(ReceptancePoint::At)
            .ok_or_else(|| {
                Failure::input(anyhow!(
                    "--at `{other}`: expected midspan, sleeper or a distance along the track in metres"
                ))
            }),
    }
}

/// Computes the receptance and writes `DIR/receptance.csv` and
/// `DIR/receptance.{png,svg}`.
pub fn run(r: &Request<'_>) -> Result<(), Failure> {
    let scenario = crate::load_scenario(r.scenario)?;
    let mut points =
        r.at.iter()
            .map(|s| parse_point(s))
            .collect::<Result<Vec<_>, _>>()?;
    if points.is_empty() {
        points.push(ReceptancePoint::Midspan);
    }
    let track = railwear_sim::receptance_track(&scenario, &points).map_err(|e| match e {
        railwear_sim::SimError::Setting { key: "at", message } => {
            Failure::input(anyhow!("--at {message}"))
        }
        railwear_sim::SimError::Setting { message, .. } => Failure::input(anyhow!(message)),
        other => {
            Failure::input(anyhow::Error::new(other).context(format!("[model] of {}", r.scenario)))
        }
    })?;
    let frequencies = frequency_grid(r.from, r.to, r.step)
        .map_err(|e| Failure::input(anyhow!("--{}", e.to_string().trim_start_matches('`'))))?;
    if !(r.device_current.is_finite() && r.device_current >= 0.0) {
        return Err(Failure::input(anyhow!(
            "--device-current {}: expected a held current >= 0 A",
            r.device_current
        )));
    }
    let staged = StagedDir::begin(
        r.out,
        "receptance",
        &[CSV, "receptance.png", "receptance.svg"],
        8 << 20,
    )?;
    // Everything is checked: from here on a failure is the run's.
    let curves =
        receptance_at_device_current(&track, &points, &frequencies, r.damping, r.device_current)
            .map_err(Failure::run)?;
    write_file(&staged.path().join(CSV), csv(&curves).as_bytes()).map_err(Failure::run)?;
    figure(
        &scenario.name,
        &curves,
        r.damping,
        &staged.path().join(FIGURE),
    )
    .map_err(Failure::run)?;
    staged.commit().map_err(Failure::run)?;
    let mut text = String::new();
    for c in &curves {
        if let Some((f, a)) = c.peak() {
            let _ = writeln!(
                text,
                "{} (x = {} m): peak |alpha| {a:.4e} m/N at {f} Hz",
                c.point, c.position
            );
        }
    }
    let _ = writeln!(text, "wrote {}", r.out.join(CSV).display());
    crate::print_stdout(&text)
}

/// The CSV: `frequency,real,imag,magnitude,phase` (Hz, m/N, m/N, m/N,
/// rad), with a leading `at` column when there are several points.
pub(crate) fn csv(curves: &[Receptance]) -> String {
    let several = curves.len() > 1;
    let mut s = String::new();
    if several {
        s.push_str("at,");
    }
    s.push_str("frequency,real,imag,magnitude,phase\n");
    for c in curves {
        for (f, a) in c.frequencies.iter().zip(&c.values) {
            if several {
                let _ = write!(s, "{},", c.point);
            }
            let _ = writeln!(s, "{f},{},{},{},{}", a.re, a.im, a.norm(), a.arg());
        }
    }
    s
}

/// The Bode-style figure of `curves` at `stem` (`.png` and `.svg`).
pub(crate) fn figure(
    name: &str,
    curves: &[Receptance],
    damping: DampingModel,
    stem: &Path,
) -> Result<(), railwear_paper::figures::FigureError> {
    let labels: Vec<String> = curves
        .iter()
        .map(|c| match c.point {
            ReceptancePoint::At(x) => format!("x = {x} m"),
            p => format!("{p} (x = {} m)", c.position),
        })
        .collect();
    let magnitude: Vec<Vec<f64>> = curves
        .iter()
        .map(|c| c.values.iter().map(|a| a.norm()).collect())
        .collect();
    let phase: Vec<Vec<f64>> = curves
        .iter()
        .map(|c| c.values.iter().map(|a| a.arg()).collect())
        .collect();
    let x_range = curves
        .first()
        .and_then(|c| Some([*c.frequencies.first()?, *c.frequencies.last()?]))
        .map_or(
            [20.0, 3000.0],
            |[a, b]| if b > a { [a, b] } else { [a, 1.01 * a] },
        );
    let damping = match damping {
        DampingModel::Hysteretic => "loss factors",
        DampingModel::Viscous => "viscous damping",
    };
    let fig = Bode {
        title: format!("point receptance of the flexible track ({name}, {damping})"),
        x_range,
        magnitude_label: "|alpha| [m/N]",
        phase_label: "phase [rad]",
        magnitude: curves
            .iter()
            .enumerate()
            .map(|(i, c)| Curve {
                label: &labels[i],
                x: &c.frequencies,
                y: &magnitude[i],
                colour: i,
            })
            .collect(),
        phase: curves
            .iter()
            .enumerate()
            .map(|(i, c)| Curve {
                label: "",
                x: &c.frequencies,
                y: &phase[i],
                colour: i,
            })
            .collect(),
    };
    save_bode(&fig, stem)
}
