//! `railwear modes`: the eigenmodes of the linearised plant.

use railwear_model::linearise;
use serde::Serialize;

use crate::ModesFormat;
use crate::failure::Failure;

/// One row of the table (and one object of the JSON list).
#[derive(Debug, Serialize)]
struct Row<'a> {
    /// Undamped natural frequency \[Hz\].
    frequency: f64,
    /// Damped frequency \[Hz\].
    damped_frequency: f64,
    /// Damping ratio [-].
    damping_ratio: f64,
    /// The dominant degree of freedom.
    label: &'a str,
    /// Its kind: vertical, track, torsional or device.
    kind: &'a str,
    /// Its share of the mode's energy [-].
    share: f64,
}

/// The JSON document.
#[derive(Debug, Serialize)]
struct Document<'a> {
    scenario: &'a str,
    modes: Vec<Row<'a>>,
}

/// Linearises the scenario's plant about its static equilibrium and prints
/// its modes, sorted by frequency.
pub fn run(name_or_path: &str, format: ModesFormat) -> Result<(), Failure> {
    let scenario = crate::load_scenario(name_or_path)?;
    let plant = crate::build_plant(&scenario, name_or_path)?;
    let lin = linearise(&plant).map_err(|e| {
        Failure::input(anyhow::Error::new(e).context(format!("[model] of {name_or_path}")))
    })?;
    let rows: Vec<Row<'_>> = lin
        .modes
        .iter()
        .map(|m| Row {
            frequency: m.frequency,
            damped_frequency: m.damped_frequency,
            damping_ratio: m.damping_ratio,
            label: &m.label,
            kind: m.kind.as_str(),
            share: m.share,
        })
        .collect();
    let text = match format {
        ModesFormat::Json => {
            let doc = Document {
                scenario: &scenario.name,
                modes: rows,
            };
            let mut s = serde_json::to_string_pretty(&doc).map_err(Failure::run)?;
            s.push('\n');
            s
        }
        ModesFormat::Table => table(&scenario.name, &rows),
    };
    crate::print_stdout(&text)
}

fn table(name: &str, rows: &[Row<'_>]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# eigenmodes of `{name}`, linearised about the static equilibrium"
    );
    let _ = writeln!(
        s,
        "{:>14} {:>14} {:>10}  {:<8} {:<10} {:>6}",
        "frequency [Hz]", "damped [Hz]", "zeta [-]", "label", "kind", "share"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:>14.3} {:>14.3} {:>10.5}  {:<8} {:<10} {:>6.3}",
            r.frequency, r.damped_frequency, r.damping_ratio, r.label, r.kind, r.share
        );
    }
    s
}
