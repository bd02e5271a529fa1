//! `railwear optimise` and `railwear reproduce` end to end.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::fs;

use std::process::Output;

use serde_json::Value;

mod common;
use common::{fresh as temp, railwear};

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Two optimisations of the same scenario give byte-identical optimum
/// (apart from wall-clock fields, of which optimum.json has none) and
/// history: MCS is deterministic and so is every simulation.
#[test]
fn optimise_twice_gives_the_same_optimum_and_history() {
    let dir = temp("twice");
    for out in ["a", "b"] {
        ok(&railwear(
            &dir,
            &[
                "optimise",
                "--scenario",
                "paper-e7",
                "--evaluations",
                "12",
                "--out",
                out,
            ],
        ));
    }
    for file in ["optimum.json", "history.csv"] {
        let a = fs::read(dir.join("a").join(file)).unwrap();
        let b = fs::read(dir.join("b").join(file)).unwrap();
        assert_eq!(a, b, "{file} differs between runs");
    }
    let v: Value = serde_json::from_slice(&fs::read(dir.join("a/optimum.json")).unwrap()).unwrap();
    assert_eq!(v["evaluations"], 12);
    let labels: Vec<&str> = v["comparison"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["label"].as_str().unwrap())
        .collect();
    assert_eq!(labels, ["passive", "soft", "hard", "semi-active"]);
    let history = fs::read_to_string(dir.join("a/history.csv")).unwrap();
    assert_eq!(history.lines().count(), 13, "header and 12 evaluations");
    let _ = fs::remove_dir_all(&dir);
}

/// A scenario without an optimisation, or a zero budget, is bad input and
/// leaves nothing behind.
#[test]
fn optimise_bad_input_writes_nothing() {
    let dir = temp("bad");
    for args in [
        vec!["optimise", "--scenario", "paper-e4", "--out", "o"],
        vec![
            "optimise",
            "--scenario",
            "paper-e7",
            "--evaluations",
            "0",
            "--out",
            "o",
        ],
    ] {
        let o = railwear(&dir, &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(!dir.join("o").exists());
    }
    let _ = fs::remove_dir_all(&dir);
}

/// `railwear reproduce` (one family) writes the paper's outputs, the
/// growth study and the flexible track's F1-F3 into the same directory,
/// and REPORT.md states what they find: the growth section (the fastest
/// bands on the passive track and the semi-active track's change, one
/// table row per band of the study's summary), and the flexible section
/// (F1's mid-span peak within 2 % of the 1067.8 Hz pinned-pinned frequency,
/// TRACK.md 4.4; F2 at both speeds; F3's four tracks and C5's verdict).
#[test]
fn reproduce_adds_the_growth_and_flexible_sections() {
    let dir = temp("reproduce");
    let o = railwear(&dir, &["reproduce", "--families", "paper", "--out", "r"]);
    ok(&o);
    let out = dir.join("r");
    for f in ["REPORT.md", "claims.json", "paper/fig06_abrasion_e4.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let summary: Value =
        serde_json::from_str(&fs::read_to_string(out.join("growth/summary.json")).unwrap())
            .unwrap();
    let tracks = summary["tracks"].as_array().unwrap();
    assert_eq!(tracks.len(), 2, "passive and semi-active");
    let bands = summary["band_centres_m"].as_array().unwrap().len();
    let report = fs::read_to_string(out.join("REPORT.md")).unwrap();
    let (growth_part, flexible_part) = report
        .split_once("## The flexible track (TRACK.md F1-F3")
        .expect("REPORT.md has the flexible section");
    let section = growth_part
        .split("## Corrugation growth over many passages")
        .nth(1)
        .expect("REPORT.md has the growth section");
    assert!(
        section.contains("On the passive track the bands from"),
        "{section}"
    );
    assert!(section.contains("The semi-active track changes their growth by"));
    let rows = section
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| band"))
        .count();
    assert_eq!(rows, bands);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("growth (growth-paper-quick):"), "{stdout}");
    assert!(stdout.contains("semi-active  removed"), "{stdout}");
    for f in [
        "f1_receptance.csv",
        "f1_receptance.png",
        "f2_spectrum_f2.png",
        "f2_spectrum_f2-39.png",
        "f3_optimum.json",
    ] {
        assert!(out.join("flexible").join(f).is_file(), "flexible/{f}");
    }
    let flexible: Value =
        serde_json::from_str(&fs::read_to_string(out.join("flexible/summary.json")).unwrap())
            .unwrap();
    let offset = flexible["pinned_pinned_offset"].as_f64().unwrap();
    assert!(
        offset.abs() < 0.02,
        "mid-span peak {offset} from pinned-pinned"
    );
    assert_eq!(flexible["f2"].as_array().unwrap().len(), 2);
    let cases = flexible["f3"]["comparison"].as_array().unwrap();
    assert_eq!(cases.len(), 4, "passive, soft, hard, semi-active");
    let layouts = flexible["f3_variants"].as_array().unwrap();
    assert_eq!(
        layouts.len(),
        3,
        "every sleeper, every second, only under the window"
    );
    let verdict = if flexible["c5_holds"].as_bool().unwrap() {
        "C5 holds on this track"
    } else {
        "C5 does not hold on this track"
    };
    assert!(flexible_part.contains(verdict), "{flexible_part}");
    assert!(
        stdout.contains("flexible: mid-span receptance peak"),
        "{stdout}"
    );
    // claims.json carries the flexible family's C1-C3, C5, C6 (not C4),
    // the same results as flexible/summary.json, C5's the F3 verdict, and
    // a claim's held_by names the flexible family exactly when it holds there.
    assert!(out.join("flexible/f2_spectrum_f2-continuous.png").is_file());
    let claims: Value =
        serde_json::from_str(&fs::read_to_string(out.join("claims.json")).unwrap()).unwrap();
    let listed = flexible["claims"].as_array().unwrap();
    let mut on_flexible = Vec::new();
    for c in claims["claims"].as_array().unwrap() {
        let id = c["id"].as_str().unwrap();
        let Some(r) = c["results"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["preset"] == "flexible")
        else {
            continue;
        };
        on_flexible.push(id.to_string());
        let same = listed.iter().find(|p| p[0] == id).unwrap();
        assert_eq!(&same[1], r, "{id}");
        let held = c["held_by"]
            .as_array()
            .unwrap()
            .iter()
            .any(|h| h == "flexible");
        assert_eq!(held, r["holds"].as_bool().unwrap(), "{id}");
        assert!(flexible_part.contains(&format!("| {id} | ")), "{id}");
    }
    assert_eq!(on_flexible, ["C1", "C2", "C3", "C5", "C6"]);
    let c5 = listed.iter().find(|p| p[0] == "C5").unwrap();
    assert_eq!(c5[1]["holds"], flexible["c5_holds"]);
}
