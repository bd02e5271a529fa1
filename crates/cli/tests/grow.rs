//! `railwear grow` end to end on the shipped quick study: every output of
//! GROWTH.md section 4 is written, the summary's numbers agree with the
//! tables beside it, and bad input is one line with exit 2.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::fs;
use std::path::Path;

mod common;
use common::{fresh as temp, railwear};

/// Rows of a CSV file as (header, rows of fields).
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

/// `growth-paper-quick` (4 m, 10 updates of 40,000 passages, passive and
/// semi-active; about 6 s in the test profile): every file is written; for
/// each track the removed mass in `summary.json` is the sum of the
/// per-update masses in `removed_mass.csv` (to 1e-12: the same doubles
/// summed in the same order, up to the last bit), the growth rates in the
/// summary are those of `growth_rates.csv` bit for bit (shortest round-trip
/// decimals), one per band, all finite, and the fastest-growing band the
/// command prints is the largest of them.
#[test]
fn the_quick_study_writes_consistent_outputs_for_both_tracks() {
    let dir = temp("quick");
    let o = railwear(
        &dir,
        &["grow", "--scenario", "growth-paper-quick", "--out", "out"],
    );
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let out = dir.join("out");
    for f in [
        "summary.json",
        "growth_rates.csv",
        "removed_mass.csv",
        "spectrum.csv",
        "profiles.csv",
        "growth_rate.png",
        "growth_rate.svg",
        "spectrum_passive.png",
        "spectrum_semi-active.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let summary: serde_json::Value =
        serde_json::from_slice(&fs::read(out.join("summary.json")).unwrap()).unwrap();
    let bands = summary["band_centres_m"].as_array().unwrap().len();
    assert!(bands > 5, "{bands} bands");
    let (rate_header, rate_rows) = csv(&out.join("growth_rates.csv"));
    assert_eq!(rate_rows.len(), bands);
    let (_, mass_rows) = csv(&out.join("removed_mass.csv"));
    let tracks = summary["tracks"].as_array().unwrap();
    assert_eq!(tracks.len(), 2);
    for t in tracks {
        let name = t["track"].as_str().unwrap();
        // A gain only where there is one (no null in the summary).
        assert_eq!(t.get("gain").is_some(), name == "semi-active", "{name}");
        let removed = t["removed_mass_kg"].as_f64().unwrap();
        let summed: f64 = mass_rows
            .iter()
            .filter(|r| r[0] == name)
            .map(|r| r[3].parse::<f64>().unwrap())
            .sum();
        assert!(removed > 0.0, "{name}: {removed}");
        assert!(
            (summed - removed).abs() <= 1e-12 * removed,
            "{name}: {summed} vs {removed}"
        );
        let rates: Vec<f64> = t["growth_rate_db_per_1e5"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(rates.len(), bands, "{name}");
        assert!(rates.iter().all(|r| r.is_finite()), "{name}: {rates:?}");
        let column = rate_header
            .iter()
            .position(|h| h == &format!("{name}_db_per_1e5"))
            .unwrap();
        for (row, rate) in rate_rows.iter().zip(&rates) {
            assert_eq!(
                row[column].parse::<f64>().unwrap().to_bits(),
                rate.to_bits(),
                "{name}"
            );
        }
        let fastest = rates.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let line = stdout
            .lines()
            .find(|l| l.starts_with(name) && l.contains("fastest-growing band"))
            .unwrap_or_else(|| panic!("no line for {name} in {stdout}"));
        assert!(line.contains(&format!("at {fastest:.3} dB")), "{line}");
    }
}

/// A name that is no growth study (a simulation scenario) is refused with
/// one line naming the shipped studies, exit 2, and nothing written.
#[test]
fn a_scenario_without_a_growth_study_is_refused() {
    let dir = temp("no-study");
    let o = railwear(&dir, &["grow", "--scenario", "paper-e4", "--out", "out"]);
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(
        e.contains("`paper-e4`") && e.contains("growth-paper-quick"),
        "{e}"
    );
    assert!(!dir.join("out").exists());
}
