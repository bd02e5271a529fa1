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
