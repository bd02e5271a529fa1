//! `railwear receptance` end to end: the flexible preset's mid-span
//! receptance peaks at the pinned-pinned frequency, the files are complete,
//! and bad input is one line with exit 2 and nothing written.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::fs;

mod common;
use common::{fresh as temp, railwear};

/// `railwear receptance` on `scenario` at `points` over `band` (Hz) in
/// 1 Hz steps into `dir/out`: the run must succeed; returns the CSV.
fn sweep(dir: &std::path::Path, scenario: &str, points: &[&str], band: (u32, u32)) -> String {
    let (from, to) = (band.0.to_string(), band.1.to_string());
    let mut args = vec!["receptance", "--scenario", scenario];
    for point in points {
        args.extend(["--at", point]);
    }
    args.extend(["--from", &from, "--to", &to, "--step", "1", "--out", "out"]);
    let o = railwear(dir, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    fs::read_to_string(dir.join("out/receptance.csv")).unwrap()
}

/// TRACK.md 4.4 from the command line: on `flexible-f1` (TRACK.md section
/// 3 values, d = 0.6 m) the mid-span receptance peaks within 2 % of the
/// pinned-pinned frequency 1067.8 Hz; the CSV has the documented columns,
/// an `at` column for two points, and magnitude = |real + i imag|.
#[test]
fn flexible_preset_midspan_receptance_peaks_at_pinned_pinned() {
    let dir = temp("peak");
    let text = sweep(&dir, "flexible-f1", &["midspan", "sleeper"], (900, 1200));
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("at,frequency,real,imag,magnitude,phase"));
    let mut best = (0.0, 0.0);
    let mut rows = 0;
    for line in lines {
        let cols: Vec<&str> = line.split(',').collect();
        assert_eq!(cols.len(), 6);
        let v: Vec<f64> = cols[1..].iter().map(|c| c.parse().unwrap()).collect();
        assert!((v[3] - v[1].hypot(v[2])).abs() <= 1e-12 * v[3]);
        if cols[0] == "midspan" && v[3] > best.1 {
            best = (v[0], v[3]);
        }
        rows += 1;
    }
    assert_eq!(rows, 2 * 301);
    assert!(
        (best.0 / 1067.8 - 1.0).abs() < 0.02,
        "peak at {} Hz",
        best.0
    );
    for ext in ["png", "svg"] {
        assert!(
            fs::metadata(dir.join(format!("out/receptance.{ext}")))
                .unwrap()
                .len()
                > 1000
        );
    }
    let _ = fs::remove_dir_all(&dir);
}

/// The same from the command line at TRACK.md's other sleeper spacing:
/// `flexible-f1` written out by `railwear params` with `sleeper_spacing =
/// 0.65` (the rest unchanged) peaks at mid-span within 2 % of the
/// pinned-pinned frequency 939.7 Hz there (TRACK.md 4.1; the library test
/// measures 935.8 Hz, -0.4 %).
#[test]
fn midspan_receptance_peaks_at_pinned_pinned_for_a_065_m_spacing() {
    let dir = temp("peak-065");
    let params = railwear(&dir, &["params", "--scenario", "flexible-f1"]);
    assert!(
        params.status.success(),
        "{}",
        String::from_utf8_lossy(&params.stderr)
    );
    let toml = String::from_utf8(params.stdout).unwrap();
    assert_eq!(toml.matches("sleeper_spacing = 0.6\n").count(), 1);
    let toml = toml.replace("sleeper_spacing = 0.6\n", "sleeper_spacing = 0.65\n");
    fs::write(dir.join("f1-065.toml"), toml).unwrap();
    let text = sweep(&dir, "f1-065.toml", &["midspan"], (800, 1100));
    let mut lines = text.lines();
    // One point: no `at` column.
    assert_eq!(lines.next(), Some("frequency,real,imag,magnitude,phase"));
    let (peak, _) = lines
        .map(|line| {
            let cols: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
            (cols[0], cols[3])
        })
        .fold(
            (0.0, 0.0),
            |best, (f, m)| if m > best.1 { (f, m) } else { best },
        );
    assert!((peak / 939.7 - 1.0).abs() < 0.02, "peak at {peak} Hz");
    let _ = fs::remove_dir_all(&dir);
}

/// Bad input: one line on stderr, exit 2, no output directory.
#[test]
fn bad_receptance_input_is_one_line_exit_2_and_writes_nothing() {
    let dir = temp("bad");
    let cases: [(&[&str], &str); 6] = [
        (&["--scenario", "paper"], "no flexible track"),
        (
            &["--scenario", "flexible-f1", "--at", "kerb"],
            "--at `kerb`",
        ),
        (&["--scenario", "flexible-f1", "--at", "99"], "off the rail"),
        (&["--scenario", "flexible-f1", "--from", "0"], "--from"),
        (&["--scenario", "flexible-f1", "--step", "-1"], "--step"),
        (
            &["--scenario", "flexible-f3", "--device-current", "-1"],
            "--device-current",
        ),
    ];
    for (args, says) in cases {
        let mut all = vec!["receptance"];
        all.extend_from_slice(args);
        all.extend_from_slice(&["--out", "out"]);
        let o = railwear(&dir, &all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!dir.join("out").exists(), "{args:?} wrote output");
    }
    let _ = fs::remove_dir_all(&dir);
}
