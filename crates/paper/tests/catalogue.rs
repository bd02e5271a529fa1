//! The paper's catalogue of built-in scenarios (`railwear_paper::catalogue`).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // tests may panic

use railwear_model::IrregularitySpec;
use railwear_paper::catalogue::{SCENARIOS, builtin, load};
use railwear_sim::Scenario;

/// Every built-in scenario writes as TOML and reads back equal.
#[test]
fn builtin_scenarios_round_trip() {
    for name in SCENARIOS {
        let s = builtin(name).unwrap();
        let back = Scenario::from_toml(&s.to_toml().unwrap()).unwrap();
        assert_eq!(s, back, "{name}");
    }
}

/// E3/E5 are on continuous support, E5/E6 at 1/10 of the irregularity, E7
/// carries a device and an optimisation (MODEL.md section 9).
#[test]
fn experiments_are_set_up_as_the_paper_describes() {
    let scale = |s: &Scenario| match &s.model.irregularity {
        IrregularitySpec::Spectrum { scale, .. } => *scale,
        _ => f64::NAN,
    };
    let e = |n| builtin(n).unwrap();
    assert_eq!(scale(&e("paper-e3")), 1.0);
    assert_eq!(scale(&e("paper-e5")), 0.1);
    assert_eq!(scale(&e("paper-e6")), 0.1);
    let e7 = e("paper-e7");
    assert!(e7.optimise.is_some() && e7.model.track.segments[0].device.is_some());
    assert!(
        e("paper-e7-passive").model.track.segments[0]
            .device
            .is_none()
    );
}

#[test]
fn unknown_scenario_lists_the_known_ones() {
    let err = load("paper-e9").unwrap_err().to_string();
    assert!(
        err.contains("paper-e9") && err.contains("paper-e4"),
        "{err}"
    );
    for name in SCENARIOS {
        assert!(err.contains(name), "{name} missing from: {err}");
    }
}

/// The names listed are exactly the names built: each loads under its own
/// name, and a name next to them (an experiment the paper does not have, a
/// family that does not exist) is none.
#[test]
fn the_list_is_what_is_built() {
    for name in SCENARIOS {
        assert_eq!(builtin(name).unwrap().name, name);
        assert_eq!(load(name).unwrap(), builtin(name).unwrap());
    }
    for name in [
        "paper-e2",
        "paper-e8",
        "flexible",
        "flexible-f4",
        "paper-e7-active",
        "e4",
    ] {
        assert!(builtin(name).is_none(), "{name}");
    }
}
