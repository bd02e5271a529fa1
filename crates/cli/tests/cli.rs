//! End-to-end tests of the `railwear` binary: each runs it as a process in a
//! fresh directory under the system's temporary directory.

// Helpers outside `#[test]` functions unwrap too: a test that cannot set up
// its directory should fail loudly.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{SystemTime, UNIX_EPOCH};

use railwear_model::{NamedSignals, Plant};
use railwear_paper::catalogue;
use serde_json::Value;

mod common;
use common::{railwear, unstable_rk4};

/// A fresh, uniquely named directory, removed when the test passes.
struct TempDir(PathBuf);

impl TempDir {
    fn new(test: &str) -> Self {
        static COUNTER: AtomicU32 = AtomicU32::new(0);
        let nanos = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let path = std::env::temp_dir().join(format!(
            "railwear-cli-{test}-{}-{nanos}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        fs::create_dir_all(&path).unwrap();
        Self(path)
    }

    fn path(&self) -> &Path {
        &self.0
    }

    fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// The names in the directory.
    fn listing(&self) -> BTreeSet<String> {
        fs::read_dir(&self.0)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect()
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = fs::remove_dir_all(&self.0);
        }
    }
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).unwrap()
}

/// Asserts success and returns stdout.
fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}, stderr: {}",
        o.status.code(),
        stderr(o)
    );
    stdout(o)
}

/// The built-in `paper-defaults` scenario (MODEL.md's values, whose lines
/// the cases below edit) as TOML, written by the library (not by the
/// binary under test), to edit into bad inputs.
fn paper_toml() -> String {
    catalogue::builtin("paper-defaults")
        .unwrap()
        .to_toml()
        .unwrap()
}

/// `text` with the unique line `from` replaced by `to`, and the 1-based
/// number of that line.
fn replace_line(text: &str, from: &str, to: &str) -> (String, usize) {
    let hits: Vec<usize> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| *l == from)
        .map(|(i, _)| i)
        .collect();
    assert_eq!(hits.len(), 1, "`{from}` is not a unique line");
    let lines: Vec<&str> = text
        .lines()
        .enumerate()
        .map(|(i, l)| if i == hits[0] { to } else { l })
        .collect();
    (lines.join("\n") + "\n", hits[0] + 1)
}

/// `text` with the track's only segment replaced by two: `[0, 3]` m and one
/// from `second_start` on.
fn two_segments(text: &str, second_start: f64) -> String {
    let head = text.find("[[model.track.segments]]").unwrap();
    let tail = text[head..].find("[model.contact]").unwrap() + head;
    let segment = &text[head..tail];
    let first = segment.replacen("start = 0.0\n", "start = 0.0\nend = 3.0\n", 1);
    let second = segment.replacen("start = 0.0\n", &format!("start = {second_start:?}\n"), 1);
    assert_ne!(first, segment);
    format!("{}{first}{second}{}", &text[..head], &text[tail..])
}

/// `text` with the irregularity replaced by `replacement`.
fn with_irregularity(text: &str, replacement: &str) -> String {
    let head = text.find("[model.irregularity]").unwrap();
    // The irregularity and its PSD are the last tables of the file.
    format!("{}{replacement}", &text[..head])
}

#[test]
fn modes_of_paper_list_the_300_hz_torsional_mode() {
    let dir = TempDir::new("modes");
    // The paper's torsional eigenmode is "about 300 Hz" (paper section 3,
    // MODEL.md section 10: J = 15 kg m^2 tuned to 300 Hz); the brief asks
    // for it within 2 %.
    let json: Value = serde_json::from_str(&ok(&railwear(
        dir.path(),
        &["modes", "--scenario", "paper", "--format", "json"],
    )))
    .unwrap();
    let modes = json["modes"].as_array().unwrap();
    let torsional: Vec<&Value> = modes.iter().filter(|m| m["kind"] == "torsional").collect();
    assert_eq!(torsional.len(), 1, "{json}");
    let f = torsional[0]["frequency"].as_f64().unwrap();
    assert!(
        (f - 300.0).abs() <= 0.02 * 300.0,
        "torsional mode at {f} Hz"
    );
    assert_eq!(torsional[0]["label"], "phi");
    for key in [
        "frequency",
        "damped_frequency",
        "damping_ratio",
        "label",
        "kind",
        "share",
    ] {
        assert!(modes.iter().all(|m| !m[key].is_null()), "{key}");
    }

    // The table lists the same mode on a row of its own.
    let table = ok(&railwear(dir.path(), &["modes", "--scenario", "paper"]));
    let row = table
        .lines()
        .find(|l| l.contains("torsional"))
        .expect("a torsional row");
    let f_table: f64 = row.split_whitespace().next().unwrap().parse().unwrap();
    // The table prints three decimals.
    assert!((f_table - f).abs() <= 5e-4, "{row}");
    assert!(row.split_whitespace().any(|w| w == "phi"), "{row}");
}

#[test]
fn params_round_trip_through_a_file() {
    let dir = TempDir::new("params");
    for name in ["paper", "paper-e7", "extended-e3"] {
        let first = ok(&railwear(dir.path(), &["params", "--scenario", name]));
        let file = dir.join(&format!("{name}.toml"));
        fs::write(&file, &first).unwrap();
        let again = ok(&railwear(
            dir.path(),
            &["params", "--scenario", file.to_str().unwrap()],
        ));
        assert_eq!(first, again, "{name}");
        // And it is the library's own scenario, written by the library.
        assert_eq!(
            first,
            catalogue::builtin(name).unwrap().to_toml().unwrap(),
            "{name}"
        );
    }
    // JSON carries the same parameters.
    let json: Value = serde_json::from_str(&ok(&railwear(
        dir.path(),
        &["params", "--scenario", "paper", "--format", "json"],
    )))
    .unwrap();
    assert_eq!(json["model"]["speed"].as_f64(), Some(15.0));
    assert_eq!(
        json["model"]["irregularity"]["harmonics"].as_u64(),
        Some(255)
    );
    assert_eq!(json["run"]["integrator"]["method"], "dopri5");
}

#[test]
fn excitation_csv_rebuilds_the_profile_exactly() {
    let dir = TempDir::new("excitation");
    // A folder that does not exist yet is created.
    let out = ok(&railwear(
        dir.path(),
        &["excitation", "--scenario", "paper", "--out", "sub/h.csv"],
    ));
    assert!(out.contains("255 harmonics"), "{out}");
    assert_eq!(
        fs::read_dir(dir.join("sub")).unwrap().count(),
        1,
        "only h.csv"
    );
    let text = fs::read_to_string(dir.join("sub/h.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 256, "header and 255 harmonics");
    assert_eq!(lines[0], "Omega,A,theta");

    let scenario = catalogue::builtin("paper").unwrap();
    let plant = Plant::new(&scenario.model).unwrap();
    let reference = plant.irregularity().harmonics().unwrap();
    let mut rows = Vec::new();
    for (k, line) in lines[1..].iter().enumerate() {
        let v: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
        assert_eq!(v.len(), 3, "{line}");
        // Shortest round-trip decimals: the values read back bit for bit.
        assert_eq!(v[0].to_bits(), reference.wavenumber[k].to_bits(), "{line}");
        assert_eq!(v[1].to_bits(), reference.amplitude[k].to_bits(), "{line}");
        assert_eq!(v[2].to_bits(), reference.phase[k].to_bits(), "{line}");
        assert!(!line.contains('e'), "no exponent: {line}");
        rows.push((v[0], v[1], v[2]));
    }
    // Another program rebuilding h(xi) = sum A sin(Omega xi + theta) from the
    // file gets the model's reference evaluation to 1e-15 relative (with the
    // values exact and the sum in the same order it is in fact identical).
    for i in 0..=1500 {
        let xi = i as f64 * 0.005;
        let h: f64 = rows
            .iter()
            .map(|(w, a, p)| a * (w * xi + p).sin_cos().0)
            .sum();
        let (h_ref, _) = reference.eval_direct(xi);
        assert!(
            (h - h_ref).abs() <= 1e-15 * h_ref.abs(),
            "xi = {xi}: {h} vs {h_ref}"
        );
    }
}

#[test]
fn excitation_without_harmonics_is_an_error_and_writes_nothing() {
    let dir = TempDir::new("excitation-none");
    let smooth = with_irregularity(&paper_toml(), "[model.irregularity]\nkind = \"none\"\n");
    fs::write(dir.join("smooth.toml"), smooth).unwrap();
    fs::write(dir.join("profile.txt"), "xi h\n0 0\n1 0.001\n2 0\n").unwrap();
    let measured = with_irregularity(
        &paper_toml(),
        "[model.irregularity]\nkind = \"profile\"\npath = \"profile.txt\"\nscale = 1.0\n",
    );
    fs::write(dir.join("measured.toml"), measured).unwrap();
    let before = dir.listing();
    for (file, why) in [
        ("smooth.toml", "kind = \"none\""),
        ("measured.toml", "measured profile"),
    ] {
        let o = railwear(
            dir.path(),
            &["excitation", "--scenario", file, "--out", "out/h.csv"],
        );
        assert_eq!(o.status.code(), Some(2), "{file}");
        let e = stderr(&o);
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(
            e.starts_with("error: ") && e.contains("no harmonics") && e.contains(why),
            "{e}"
        );
        assert_eq!(dir.listing(), before, "{file} left something behind");
    }
}

/// `window max |w|` and the sample count from `DIR/summary.json`.
fn summary(dir: &Path) -> Value {
    serde_json::from_str(&fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
#[cfg_attr(not(feature = "cvode"), ignore = "needs the cvode feature")]
fn simulate_dopri5_and_cvode_agree_over_the_full_run() {
    let dir = TempDir::new("simulate-agree");
    let mut maxima = Vec::new();
    for method in ["dopri5", "cvode"] {
        let out = ok(&railwear(
            dir.path(),
            &[
                "simulate",
                "--scenario",
                "paper-e4",
                "--integrator",
                method,
                "--duration",
                "0.5",
                "--out",
                method,
            ],
        ));
        assert!(out.contains("summary.json"), "{out}");
        let s = summary(&dir.join(method));
        assert_eq!(s["integrator"], method);
        // 0.5 s at 15 m/s is 7.5 m; one sample a millimetre, both ends.
        assert_eq!(s["samples"].as_u64(), Some(7501));
        for key in ["mean", "max", "rms"] {
            assert!(s["abrasion"][key].as_f64().unwrap() > 0.0, "{key}");
        }
        assert!(s["dominant_wavelength_creepage"].as_f64().is_some());
        assert!(s["contact_loss_events"].as_u64().is_some());
        assert!(s["statistics"]["steps"].as_u64().unwrap() > 0);
        assert!(s["wall_time_s"].as_f64().unwrap() > 0.0);

        // The time series: a header naming every column, one row a sample.
        let text = fs::read_to_string(dir.join(method).join("timeseries.csv")).unwrap();
        let plant = Plant::new(&catalogue::builtin("paper-e4").unwrap().model).unwrap();
        let header = format!("t,{}", plant.output_names().join(","));
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(header.as_str()));
        let columns = plant.output_names().len() + 1;
        let mut rows = 0;
        for line in lines {
            assert_eq!(line.split(',').count(), columns, "{line}");
            rows += 1;
        }
        assert_eq!(rows, 7501);
        // The two files and the marker of a committed railwear output.
        assert_eq!(dir.join(method).read_dir().unwrap().count(), 3);
        maxima.push(s["abrasion"]["max"].as_f64().unwrap());
    }
    // Both at the scenario's rtol = 1e-8: the window maximum of |w| agrees
    // to 1e-4 relative (the brief's bound; measured 5e-6).
    let rel = (maxima[0] - maxima[1]).abs() / maxima[1];
    assert!(
        rel <= 1e-4,
        "dopri5 {} vs cvode {}: {rel}",
        maxima[0],
        maxima[1]
    );
}

#[test]
fn simulate_twice_gives_identical_files_and_overwrites_atomically() {
    let dir = TempDir::new("simulate-twice");
    let args = |out: &'static str| {
        [
            "simulate",
            "--scenario",
            "paper-e4",
            "--integrator",
            "dopri5",
            "--duration",
            "0.05",
            "--out",
            out,
        ]
    };
    ok(&railwear(dir.path(), &args("a")));
    ok(&railwear(dir.path(), &args("b")));
    let a = fs::read(dir.join("a/timeseries.csv")).unwrap();
    let b = fs::read(dir.join("b/timeseries.csv")).unwrap();
    assert!(a.len() > 100_000, "{} bytes", a.len());
    assert!(a == b, "two runs of the same command differ");

    // Into an existing directory holding older output: both files are
    // replaced, nothing else appears (no temporaries left).
    fs::write(dir.join("a/timeseries.csv"), "old\n").unwrap();
    fs::write(dir.join("a/summary.json"), "{}\n").unwrap();
    ok(&railwear(dir.path(), &args("a")));
    assert!(fs::read(dir.join("a/timeseries.csv")).unwrap() == b);
    assert_eq!(summary(&dir.join("a"))["samples"].as_u64(), Some(751));
    let names: BTreeSet<String> = fs::read_dir(dir.join("a"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        BTreeSet::from([
            ".railwear-output".to_string(),
            "summary.json".to_string(),
            "timeseries.csv".to_string()
        ])
    );
}

#[test]
fn a_failing_run_exits_1_and_leaves_no_output() {
    let dir = TempDir::new("simulate-fail");
    // RK4 at 20 ms on 300-500 Hz modes is far outside its stability region
    // (|lambda h| ~ 60 > 2.8): the state grows until the right-hand side
    // overflows or an output is no longer finite, either of which fails
    // the run.
    let args = |out: &'static str| unstable_rk4("0.02", "0.3", &["--duration", "5", "--out", out]);
    let o = railwear(dir.path(), &args("new/run"));
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(
        e.starts_with("error: integration failed") || e.starts_with("error: the run diverged"),
        "{e}"
    );
    assert!(dir.listing().is_empty(), "{:?}", dir.listing());

    // An existing directory keeps its previous output untouched.
    fs::create_dir(dir.join("old")).unwrap();
    fs::write(dir.join("old/timeseries.csv"), "previous\n").unwrap();
    let o = railwear(dir.path(), &args("old"));
    assert_eq!(o.status.code(), Some(1));
    let names: Vec<_> = fs::read_dir(dir.join("old")).unwrap().collect();
    assert_eq!(names.len(), 1);
    assert_eq!(
        fs::read_to_string(dir.join("old/timeseries.csv")).unwrap(),
        "previous\n"
    );
}

/// One bad input: what to write, what to run, what the message must say.
struct Case {
    what: &'static str,
    /// Files to write before running: (name, contents).
    files: Vec<(&'static str, String)>,
    /// Arguments after `simulate`, before `--out`.
    args: Vec<&'static str>,
    /// Substrings the one-line message must contain.
    says: Vec<String>,
    /// Which commands must reject it besides `simulate`.
    scope: Scope,
}

/// Where a bad input sits, and so which commands must reject it.
#[derive(Clone, Copy, PartialEq)]
enum Scope {
    /// The scenario or its model: every command.
    Model,
    /// The run settings: `simulate` and `params` (which prints only
    /// scenarios that run), not `modes` and `excitation`.
    Run,
    /// A flag of `simulate`.
    Flag,
}

fn file_case(what: &'static str, toml: String, says: &[&str]) -> Case {
    Case {
        what,
        files: vec![("bad.toml", toml)],
        args: vec!["--scenario", "bad.toml"],
        says: says.iter().map(|s| (*s).to_string()).collect(),
        scope: Scope::Model,
    }
}

fn bad_inputs() -> Vec<Case> {
    let paper = paper_toml();
    let (misspelt, misspelt_line) = replace_line(&paper, "mass = 600.0", "masss = 600.0");
    let (missing, _) = replace_line(&paper, "damping = 50000.0", "");
    // toml names the table the field is missing from, at its header line.
    let segment_line = missing
        .lines()
        .position(|l| l == "[[model.track.segments]]")
        .unwrap()
        + 1;
    let missing_says = format!("line {segment_line}");
    let misspelt_says = format!("line {misspelt_line}");
    let profile = with_irregularity(
        &paper,
        "[model.irregularity]\nkind = \"profile\"\npath = \"bad_profile.txt\"\nscale = 1.0\n",
    );
    let mut cases = vec![
        file_case(
            "misspelt key",
            misspelt,
            &["unknown field `masss`", &misspelt_says],
        ),
        file_case(
            "missing field",
            missing,
            &["missing field `damping`", &missing_says],
        ),
        file_case(
            "zero wheelset mass",
            replace_line(&paper, "mass = 600.0", "mass = 0.0").0,
            &["wheelset.vertical[0].mass", "= 0", "> 0"],
        ),
        file_case(
            "zero track mass",
            replace_line(&paper, "mass = 150.0", "mass = 0.0").0,
            &["track.segments[0].mass", "= 0", "> 0"],
        ),
        file_case(
            "negative track stiffness",
            replace_line(&paper, "stiffness = 100000000.0", "stiffness = -1e8").0,
            &["track.segments[0].stiffness", "-100000000", "> 0"],
        ),
        file_case(
            "negative speed",
            replace_line(&paper, "speed = 15.0", "speed = -15.0").0,
            &["`speed`", "-15", "> 0"],
        ),
        file_case(
            "preload ratio 1",
            replace_line(&paper, "preload_ratio = 0.95", "preload_ratio = 1.0").0,
            &["creep.preload_ratio", "[0, 1)"],
        ),
        file_case(
            "negative preload ratio",
            replace_line(&paper, "preload_ratio = 0.95", "preload_ratio = -0.1").0,
            &["creep.preload_ratio", "-0.1"],
        ),
        file_case(
            "wavelength band empty",
            replace_line(&paper, "wavelength_min = 0.01", "wavelength_min = 10.0").0,
            &["irregularity.wavelength_min", "= 10", "wavelength_max"],
        ),
        file_case(
            "zero harmonics",
            replace_line(&paper, "harmonics = 255", "harmonics = 0").0,
            &["irregularity.harmonics", "= 0", ">= 1"],
        ),
        file_case(
            "overlapping segments",
            two_segments(&paper, 2.5),
            &["track.segments[1]", "overlap", "2.5"],
        ),
        file_case(
            "gap between segments",
            two_segments(&paper, 3.5),
            &["track.segments[1]", "gap", "3.5"],
        ),
        file_case(
            "NaN load",
            replace_line(&paper, "load = 50000.0", "load = nan").0,
            &["wheelset.load", "NaN"],
        ),
        Case {
            scope: Scope::Run,
            ..file_case(
                "NaN window",
                replace_line(&paper, "window = [5.0, 7.0]", "window = [nan, 7.0]").0,
                &["run.window", "NaN"],
            )
        },
        Case {
            what: "malformed profile file",
            files: vec![
                ("bad.toml", profile),
                ("bad_profile.txt", "xi h\n0 0\n1 0.001\n2 abc\n".to_string()),
            ],
            args: vec!["--scenario", "bad.toml"],
            says: vec!["bad_profile.txt".into(), "line 4".into(), "2 abc".into()],
            scope: Scope::Model,
        },
        Case {
            what: "missing scenario file",
            files: vec![],
            args: vec!["--scenario", "missing.toml"],
            says: vec![
                "cannot read the scenario file".into(),
                "missing.toml".into(),
            ],
            scope: Scope::Model,
        },
        Case {
            what: "unknown scenario",
            files: vec![],
            args: vec!["--scenario", "paper-e9"],
            says: vec!["unknown scenario `paper-e9`".into(), "paper-e4".into()],
            scope: Scope::Model,
        },
    ];
    let flag = |what, args: &[&'static str], says: &[&str]| Case {
        what,
        files: vec![],
        args: [&["--scenario", "paper-e4"], args].concat(),
        says: says.iter().map(|s| (*s).to_string()).collect(),
        scope: Scope::Flag,
    };
    cases.extend([
        flag(
            "unknown integrator",
            &["--integrator", "rk45"],
            &["unknown integrator `rk45`", "dopri5"],
        ),
        flag(
            "rk4 without --dt",
            &["--integrator", "rk4"],
            &["rk4", "--dt"],
        ),
        flag(
            "negative --rtol",
            &["--rtol", "-1e-6"],
            &["--rtol", "-1e-6", "> 0"],
        ),
        flag(
            "negative --rtol, = form",
            &["--rtol=-1e-6"],
            &["--rtol", "-1e-6"],
        ),
        flag("NaN --atol", &["--atol", "nan"], &["--atol", "NaN"]),
        flag(
            "zero --dt",
            &["--integrator", "rk4", "--dt", "0"],
            &["--dt", "0"],
        ),
        flag(
            "negative --duration",
            &["--duration", "-0.5"],
            &["--duration", "-0.5"],
        ),
        flag(
            "zero --output-spacing",
            &["--output-spacing", "0"],
            &["--output-spacing"],
        ),
        flag(
            "unparsable --rtol",
            &["--rtol", "tight"],
            &["--rtol", "tight"],
        ),
        flag(
            "a fixed step for cvode",
            &["--integrator", "cvode", "--dt", "1e-5"],
            if cfg!(feature = "cvode") {
                &["cvode", "fixed step"]
            } else {
                &["cvode", "not available"]
            },
        ),
        flag("an unknown flag", &["--speed", "20"], &["--speed"]),
        Case {
            files: vec![("taken", "a file, not a directory\n".to_string())],
            ..flag(
                "--out is a file",
                &["--out", "taken"],
                &["--out taken", "not a directory"],
            )
        },
    ]);
    cases
}

/// Asserts the one-line error contract: exit 2, nothing on stdout, exactly
/// one line on stderr starting `error: ` and saying what `case` says, and
/// the directory as it was.
fn assert_rejected(dir: &TempDir, before: &BTreeSet<String>, case: &Case, args: &[&str]) {
    let o = railwear(dir.path(), args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{}: {args:?}: {e}", case.what);
    assert!(o.stdout.is_empty(), "{}: stdout {}", case.what, stdout(&o));
    assert_eq!(e.lines().count(), 1, "{}: {e}", case.what);
    assert!(
        e.ends_with('\n') && e.starts_with("error: "),
        "{}: {e}",
        case.what
    );
    for s in &case.says {
        assert!(e.contains(s.as_str()), "{}: `{s}` not in: {e}", case.what);
    }
    assert_eq!(
        &dir.listing(),
        before,
        "{}: {args:?} left output",
        case.what
    );
}

#[test]
fn every_bad_input_gives_one_line_exit_2_and_no_output() {
    for case in bad_inputs() {
        let dir = TempDir::new("bad");
        for (name, text) in &case.files {
            fs::write(dir.join(name), text).unwrap();
        }
        let before = dir.listing();
        let mut args = vec!["simulate"];
        args.extend(&case.args);
        if !case.args.contains(&"--out") {
            args.extend(["--out", "out/run"]);
        }
        assert_rejected(&dir, &before, &case, &args);
        let scenario = case.args[1];
        if case.scope != Scope::Flag {
            assert_rejected(&dir, &before, &case, &["params", "--scenario", scenario]);
        }
        if case.scope == Scope::Model {
            assert_rejected(
                &dir,
                &before,
                &case,
                &["excitation", "--scenario", scenario, "--out", "out/h.csv"],
            );
            assert_rejected(&dir, &before, &case, &["modes", "--scenario", scenario]);
        }
    }
}

#[test]
fn clap_usage_errors_are_one_line_too() {
    let dir = TempDir::new("usage");
    for args in [
        &["simulate", "--scenario", "paper"][..],
        &["frobnicate"][..],
        &["params"][..],
        &["params", "--scenario", "paper", "--format", "yaml"][..],
    ] {
        let o = railwear(dir.path(), args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert_eq!(e.lines().count(), 1, "{args:?}: {e}");
        assert!(e.starts_with("error: "), "{e}");
        assert!(dir.listing().is_empty());
    }
    // Help is not an error.
    let help = ok(&railwear(dir.path(), &["simulate", "--help"]));
    assert!(help.contains("--integrator"), "{help}");
}

/// `calibrate`'s own bad values: one line naming the flag and the valid
/// range, exit 2, nothing written (the checks come before any run).
#[test]
fn calibrate_bad_flags_are_one_line() {
    let dir = TempDir::new("calibrate");
    for (args, says) in [
        (
            &["--family", "paper", "--threads", "0"][..],
            "--threads = 0",
        ),
        (
            &["--family", "paper", "--evaluations", "0"][..],
            "--evaluations = 0",
        ),
        (&["--family", "nope"][..], "`nope`"),
    ] {
        let mut all = vec!["calibrate", "--out", "cal"];
        all.extend_from_slice(args);
        let o = railwear(dir.path(), &all);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert_eq!(e.lines().count(), 1, "{args:?}: {e}");
        assert!(e.contains(says), "{args:?}: {e}");
        assert!(dir.listing().is_empty(), "{args:?}");
    }
}

#[test]
fn a_closed_stdout_is_not_a_panic() {
    use std::process::Stdio;
    let dir = TempDir::new("pipe");
    for args in [
        &["params", "--scenario", "paper"][..],
        &["modes", "--scenario", "paper"][..],
        &["scenarios"][..],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_railwear"))
            .args(args)
            .current_dir(dir.path())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Close the reading end at once, as `| head -0` would: the write
        // fails with a broken pipe (or, if the child was quicker, lands in
        // the pipe's buffer). Either way the command succeeds quietly.
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        assert!(o.stderr.is_empty(), "{args:?}: {}", stderr(&o));
    }
}
