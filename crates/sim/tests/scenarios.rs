//! Scenario files and run settings (on the paper's built-in scenarios;
//! the catalogue itself is tested in `railwear-paper`'s `tests/catalogue.rs`).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // tests may panic

use railwear_paper::catalogue;
use railwear_sim::{Scenario, SimError, run_scenario};

#[test]
fn misspelt_run_key_is_named() {
    let text = catalogue::builtin("paper").unwrap().to_toml().unwrap();
    let bad = text.replacen("duration", "duraton", 1);
    let err = Scenario::from_toml(&bad).unwrap_err().to_string();
    assert!(err.contains("duraton") && err.contains("line"), "{err}");
}

#[test]
fn bad_run_settings_are_named() {
    let mut s = catalogue::builtin("paper").unwrap();
    s.run.duration = -1.0;
    assert!(matches!(
        run_scenario(&s, None),
        Err(SimError::Run {
            key: "run.duration",
            ..
        })
    ));
    let mut s = catalogue::builtin("paper").unwrap();
    s.run.window = [7.0, 5.0];
    assert!(matches!(
        run_scenario(&s, None),
        Err(SimError::Run {
            key: "run.window",
            ..
        })
    ));
    let mut s = catalogue::builtin("paper").unwrap();
    s.run.integrator = railwear_sim::IntegratorSpec::adaptive(railwear_methods::Method::Rk4, 1e-6);
    assert!(matches!(
        run_scenario(&s, None),
        Err(SimError::Setting {
            key: "run.integrator.step",
            ..
        })
    ));
}

/// The same scenario twice gives bit-identical window signals and summary
/// (apart from the wall time).
#[test]
fn runs_are_deterministic() {
    let mut s = catalogue::builtin("paper-e4").unwrap();
    s.run.duration = 0.1;
    s.run.window = [0.5, 1.5];
    let a = run_scenario(&s, None).unwrap();
    let b = run_scenario(&s, None).unwrap();
    assert_eq!(a.window, b.window);
    let (mut sa, mut sb) = (a.summary, b.summary);
    sa.wall_time_s = 0.0;
    sb.wall_time_s = 0.0;
    assert_eq!(sa, sb);
}

/// The optimisation loop's shortcut is exact: a plant tabulated once
/// (`tabulate_for_run`) with the law installed by `set_control_law` gives,
/// bit for bit, the run of a plant built fresh with that law in its spec.
/// At the E7 optimum (a gain at the bound, where the law switches hard) the
/// window max of |w| moves by 1e-5 relative under a round-off change of the
/// start, so anything short of bit identity would show.
#[test]
fn pre_tabulated_plant_with_a_law_runs_as_a_fresh_one() {
    use std::sync::Arc;

    use railwear_model::{ControllerSpec, Plant};
    use railwear_sim::{run_plant, tabulate_for_run};

    let scenario = catalogue::builtin("paper-e7").unwrap();
    let [lo, _] = scenario.optimise.as_ref().unwrap().gain_bounds;
    let with_gain = |gain: f64| {
        let mut model = scenario.model.clone();
        for s in &mut model.track.segments {
            if let Some(d) = &mut s.device {
                d.controller = ControllerSpec::AccelerationFeedback { gain };
            }
        }
        Plant::new(&model).unwrap()
    };
    let base = tabulate_for_run(with_gain(0.0), &scenario.run).unwrap();
    for gain in [0.0, -300.0, lo] {
        let fresh = run_plant("fresh", &with_gain(gain), &scenario.run, None).unwrap();
        let mut plant = base.clone();
        plant.set_control_law(Some(Arc::new(ControllerSpec::AccelerationFeedback {
            gain,
        })));
        let shortcut = run_plant("shortcut", &plant, &scenario.run, None).unwrap();
        assert_eq!(
            fresh.window.abrasion, shortcut.window.abrasion,
            "gain {gain}"
        );
        assert_eq!(
            fresh.summary.statistics, shortcut.summary.statistics,
            "gain {gain}"
        );
    }
}
