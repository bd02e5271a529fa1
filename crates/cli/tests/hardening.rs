//! Bad input refused the same way by every command, flags that do not
//! swallow the next flag, and runs that blow up reported with exit 1. Each
//! test names the old behaviour it guards against.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // tests may panic

use std::path::{Path, PathBuf};

mod common;
use common::{fresh, railwear, stderr, unstable_rk4};

/// The TOML of `paper-e7` (which `params`, `simulate` and `optimise` all
/// take) with its `[run.integrator]` table's method line replaced by `lines`.
fn e7_with_integrator(dir: &Path, lines: &str) -> PathBuf {
    let o = railwear(dir, &["params", "--scenario", "paper-e7"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let text = text.replace("method = \"dopri5\"", lines);
    let path = dir.join("s.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Old behaviour: `simulate` refused a fixed step with cvode and a linear
/// solver with dopri5, but `params` and `optimise` accepted both. Every
/// command now refuses them, exit 2, one line naming the key.
#[test]
fn options_a_method_does_not_use_are_refused_by_every_command() {
    let dir = fresh("unused-options");
    for (lines, key) in [
        ("method = \"cvode\"\nstep = 1e-5", "run.integrator.step"),
        (
            "method = \"dopri5\"\nlinear_solver = \"klu\"",
            "run.integrator.linear_solver",
        ),
        (
            "method = \"rk4\"\nstep = 1e-3",
            "run.integrator.step", // longer than the output interval
        ),
        (
            "method = \"radau5\"\nmax_order = 2",
            "run.integrator.max_order",
        ),
        (
            "method = \"cvode\"\nmax_order = 7",
            "run.integrator.max_order",
        ),
    ] {
        if lines.contains("cvode") && !cfg!(feature = "cvode") {
            continue; // `simulate` says "not available" first
        }
        let file = e7_with_integrator(&dir, lines);
        let file = file.to_str().unwrap();
        for args in [
            vec!["params", "--scenario", file],
            vec!["simulate", "--scenario", file, "--out", "out"],
            vec!["optimise", "--scenario", file, "--out", "out"],
        ] {
            let o = railwear(&dir, &args);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
            assert_eq!(e.lines().count(), 1, "{e}");
            assert!(e.contains(&format!("`{key}`")), "{args:?}: {e}");
            assert!(!dir.join("out").exists(), "{args:?} wrote output");
        }
    }
}

/// Old behaviour: `--rtol --out DIR` took `--out` as the value of
/// `--rtol` (values may start with a hyphen) and reported it as an invalid
/// float literal. Now a flag's value may be a negative number but not a
/// flag, and the message says a value is required.
#[test]
fn a_flag_taking_a_value_does_not_swallow_the_next_flag() {
    let dir = fresh("swallow");
    for flag in ["--rtol", "--atol", "--dt", "--duration", "--output-spacing"] {
        let o = railwear(
            &dir,
            &["simulate", "--scenario", "paper-e4", flag, "--out", "out"],
        );
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{flag}: {e}");
        assert!(
            e.contains("a value is required") && e.contains(&format!("'{flag}'")),
            "{flag}: {e}"
        );
        assert!(e.contains("not the flag `--out`"), "{e}");
        assert!(!e.contains("invalid float literal"), "{e}");
    }
    // A negative number is still a value (refused by its range check).
    let o = railwear(
        &dir,
        &[
            "simulate",
            "--scenario",
            "paper-e4",
            "--rtol",
            "-1e-6",
            "--out",
            "out",
        ],
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("--rtol = -1e-6"), "{e}");
    assert!(!dir.join("out").exists());
}

/// Old behaviour: RK4 at 3 ms exited 0 with a mean |w| of 5e217 N and
/// `"rms": null` in summary.json. Now exit 1, one line saying what to
/// change, and no summary.
#[test]
fn a_run_that_blows_up_exits_1_with_what_to_change() {
    let dir = fresh("blow-up");
    let o = railwear(&dir, &unstable_rk4("3e-3", "0.05", &["--out", "out"]));
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(e.contains("diverged") && e.contains("smaller step"), "{e}");
    assert!(!dir.join("out/summary.json").exists());
}

/// Old behaviour: a vertical frequency of 1e300 Hz made `railwear modes`
/// loop forever. (The iteration cap itself is tested in
/// railwear-model's tests/hardening.rs without relying on a timeout.)
#[test]
fn modes_of_an_overflowing_mode_is_a_prompt_input_error() {
    let dir = fresh("modes");
    let o = railwear(&dir, &["params", "--scenario", "paper-e4"]);
    let text = String::from_utf8(o.stdout).unwrap();
    let text = text.replacen("frequency = 86.47", "frequency = 1e300", 1);
    assert!(text.contains("1e300"));
    std::fs::write(dir.join("f.toml"), text).unwrap();
    let o = railwear(&dir, &["modes", "--scenario", "f.toml"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("wheelset.vertical[0].frequency"), "{e}");
    assert!(e.contains("1e300"), "{e}");
}

/// Old behaviour: `[modle]` was reported as a missing field `speed` of
/// another table. Now it is an unknown section, with the valid choices.
#[test]
fn a_misspelt_section_is_reported_as_unknown_with_the_choices() {
    let dir = fresh("section");
    let o = railwear(&dir, &["params", "--scenario", "paper-e4"]);
    let text = String::from_utf8(o.stdout).unwrap();
    std::fs::write(dir.join("s.toml"), text.replacen("[model]", "[modle]", 1)).unwrap();
    let o = railwear(&dir, &["params", "--scenario", "s.toml"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("unknown section `[modle]`") && e.contains("model"),
        "{e}"
    );
}
