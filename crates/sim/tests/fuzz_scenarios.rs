//! Fuzzing of the scenario parser and `Plant::new` as a standing test: a
//! bounded proptest of generated scenario files (mutations of the built-in
//! scenarios' TOML: values replaced by extreme numbers, strings, lists of
//! other lengths; lines dropped or duplicated) and a seed corpus of known
//! bad files in `tests/fuzz-corpus/`. Every input must give `Ok` or a typed
//! error: no panic, no hang (every iterative routine has a cap), no
//! allocation failure (sizes are bounded before allocating). 512 generated
//! cases run in a few seconds; raise `PROPTEST_CASES` for a longer hunt.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // tests may panic

use proptest::prelude::*;
use railwear_model::{Plant, linearise};
use railwear_paper::catalogue;
use railwear_sim::Scenario;

/// Everything a command does before it runs: parse, build the plant,
/// check the run settings, linearise (what `railwear modes` does).
fn pipeline(text: &str) {
    let Ok(s) = Scenario::from_toml(text) else {
        return;
    };
    let Ok(plant) = Plant::new(&s.model) else {
        return;
    };
    let _ = s.validate_run();
    let _ = linearise(&plant);
    let _ = plant.equilibrium(0.0);
}

/// Values that have broken parsers and models before: zero, signs,
/// overflow, underflow, NaN, infinities, huge counts, wrong types and
/// lists of the wrong length.
const VALUES: [&str; 24] = [
    "0",
    "-1",
    "1e300",
    "-1e300",
    "1e-300",
    "5e-324",
    "nan",
    "inf",
    "-inf",
    "1000000000000",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551615",
    "0.5",
    "1e6",
    "\"text\"",
    "true",
    "[]",
    "[1.0]",
    "[1.0, 2.0, 3.0]",
    "[1e300, -1e300]",
    "{}",
    "\"rk4\"",
    "\"cvode\"",
];

const BASES: [&str; 5] = [
    "paper-e4",
    "paper-e7",
    "extended-e3",
    "paper-e6",
    "flexible-f1",
];

/// One mutation of a scenario text.
#[derive(Debug, Clone)]
enum Mutation {
    /// The value of the `line`-th `key = value` line replaced.
    Value { line: usize, value: usize },
    /// A line dropped.
    Drop { line: usize },
    /// A line duplicated.
    Duplicate { line: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        6 => (any::<usize>(), 0..VALUES.len()).prop_map(|(line, value)| Mutation::Value { line, value }),
        1 => any::<usize>().prop_map(|line| Mutation::Drop { line }),
        1 => any::<usize>().prop_map(|line| Mutation::Duplicate { line }),
    ]
}

fn apply(text: &str, mutations: &[Mutation]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for m in mutations {
        if lines.is_empty() {
            break;
        }
        match *m {
            Mutation::Value { line, value } => {
                let assignments: Vec<usize> = (0..lines.len())
                    .filter(|&i| lines[i].contains(" = "))
                    .collect();
                if let Some(&i) = assignments.get(line % assignments.len().max(1)) {
                    let key = lines[i].split(" = ").next().unwrap_or("").to_string();
                    lines[i] = format!("{key} = {}", VALUES[value]);
                }
            }
            Mutation::Drop { line } => {
                let i = line % lines.len();
                lines.remove(i);
            }
            Mutation::Duplicate { line } => {
                let i = line % lines.len();
                let l = lines[i].clone();
                lines.insert(i, l);
            }
        }
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 512,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// No generated scenario panics, hangs or exhausts memory anywhere
    /// between the parser and the linearisation.
    #[test]
    fn generated_scenarios_never_panic(
        base in 0..BASES.len(),
        mutations in prop::collection::vec(mutation(), 1..4),
    ) {
        let text = catalogue::builtin(BASES[base]).unwrap().to_toml().unwrap();
        pipeline(&apply(&text, &mutations));
    }
}

/// The seed corpus: every file in `tests/fuzz-corpus/` goes through the
/// pipeline, and the known-bad ones are refused (each names what is
/// wrong). Old behaviour, per file: `harmonics-1e12.toml` aborted on a
/// failed allocation, `frequency-1e300.toml` made `modes` hang,
/// `window-three.toml` was truncated to two values and run.
#[test]
fn seed_corpus_is_handled() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-corpus");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 10, "{files:?}");
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        pipeline(&text);
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        let refused = Scenario::from_toml(&text)
            .map_err(|e| e.to_string())
            .and_then(|s| {
                Plant::new(&s.model).map_err(|e| e.to_string())?;
                s.validate_run().map_err(|e| e.to_string())
            });
        if name == "paper-e4.toml" {
            refused.unwrap();
        } else {
            let msg = refused.unwrap_err();
            assert!(!msg.contains("0000000000000000000"), "{name}: {msg}");
            let expect = match name.as_str() {
                "window-three.toml" => "run.window",
                "frequency-1e300.toml" => "frequency",
                "harmonics-1e12.toml" => "irregularity.harmonics",
                "section-misspelt.toml" => "unknown section `[modle]`",
                "spacing-tiny.toml" => "run.output_spacing",
                _ => "",
            };
            assert!(msg.contains(expect), "{name}: {msg}");
        }
    }
}
