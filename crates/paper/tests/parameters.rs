//! The calibration's parameter table: every key reads and sets what it
//! names on every family that has it, modes are found by their role in the
//! wheelset (not by their names), and keys that do not apply or do not
//! exist are typed errors naming the key.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeSet;

use railwear_model::{ModeKind, ModeSpec, Support, presets};
use railwear_paper::calibration::{
    CalibrationError, Family, ModeRole, PARAMETERS, Target, get, parameter, set,
};

fn family(name: &str) -> Family {
    Family {
        model: presets::by_name(name).unwrap(),
        device: presets::device(name).unwrap(),
    }
}

/// Whether family `name` has no mode for the unsprung keys (the 3-DOF
/// families have only the bending mode).
fn lacks_unsprung(name: &str) -> bool {
    matches!(name, "paper" | "paper-defaults")
}

/// A value inside the key's range and different from `current`.
fn another_value(lower: f64, upper: f64, current: f64) -> f64 {
    let v = lower + 0.37 * (upper - lower);
    if v == current {
        lower + 0.61 * (upper - lower)
    } else {
        v
    }
}

#[test]
fn keys_and_targets_are_listed_once() {
    let keys: BTreeSet<&str> = PARAMETERS.iter().map(|p| p.key).collect();
    assert_eq!(keys.len(), PARAMETERS.len());
    let targets: Vec<Target> = PARAMETERS.iter().map(|p| p.target).collect();
    for (i, t) in targets.iter().enumerate() {
        assert!(!targets[..i].contains(t), "{t:?} listed twice");
    }
    for p in PARAMETERS {
        assert_eq!(parameter(p.key), Some(p));
        assert!(p.lower < p.upper && (!p.log || p.lower > 0.0), "{}", p.key);
    }
}

/// Every key set on every family that has it reads back exactly, changes
/// nothing else, and setting the old value back gives the family again.
/// The only keys that do not apply are the unsprung mode's on the 3-DOF
/// families, and they are [`CalibrationError::NotApplicable`] naming the key.
#[test]
fn every_key_round_trips_on_every_family_that_has_it() {
    for name in presets::NAMES {
        let start = family(name);
        for p in PARAMETERS {
            let unsprung = matches!(
                p.target,
                Target::ModeMass(ModeRole::Unsprung)
                    | Target::ModeFrequency(ModeRole::Unsprung)
                    | Target::ModeDampingRatio(ModeRole::Unsprung)
            );
            if unsprung && lacks_unsprung(name) {
                let mut f = start.clone();
                for err in [
                    get(&start, p.key).unwrap_err(),
                    set(&mut f, p.key, 1.0).unwrap_err(),
                ] {
                    match &err {
                        CalibrationError::NotApplicable { key, .. } => assert_eq!(key, p.key),
                        other => panic!("{name} {}: {other}", p.key),
                    }
                    assert!(err.to_string().contains(p.key), "{err}");
                }
                assert_eq!(f, start, "a refused set changes nothing");
                continue;
            }
            let current = get(&start, p.key).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(current.is_finite(), "{name} {}", p.key);
            let value = another_value(p.lower, p.upper, current);
            let mut f = start.clone();
            set(&mut f, p.key, value).unwrap();
            assert_eq!(get(&f, p.key).unwrap(), value, "{name} {}", p.key);
            assert_ne!(f, start, "{name} {}: the set changed nothing", p.key);
            for q in PARAMETERS.iter().filter(|q| q.key != p.key) {
                if let Ok(before) = get(&start, q.key) {
                    assert_eq!(
                        get(&f, q.key).unwrap().to_bits(),
                        before.to_bits(),
                        "{name}: setting {} moved {}",
                        p.key,
                        q.key
                    );
                }
            }
            set(&mut f, p.key, current).unwrap();
            assert_eq!(f, start, "{name} {}", p.key);
        }
    }
}

/// The mode keys find the modes by their place in the wheelset
/// (`ModeRole`): renamed modes are found the same, and each key moves the
/// mode its role says.
#[test]
fn modes_are_found_by_role_not_by_name() {
    let mut f = family("extended");
    for (i, m) in f.model.wheelset.vertical.iter_mut().enumerate() {
        m.name = format!("vertical{i}");
    }
    f.model.wheelset.torsional[0].name = "twist".into();
    assert_eq!(get(&f, "bending.mass").unwrap(), 729.2);
    assert_eq!(get(&f, "bending.frequency").unwrap(), 107.2);
    assert_eq!(get(&f, "unsprung.mass").unwrap(), 350.0);
    assert_eq!(get(&f, "unsprung.frequency").unwrap(), 7.783);
    assert_eq!(get(&f, "unsprung.damping_ratio").unwrap(), 0.1);
    assert_eq!(get(&f, "torsion.inertia").unwrap(), 12.75);
    set(&mut f, "bending.mass", 500.0).unwrap();
    set(&mut f, "unsprung.frequency", 5.0).unwrap();
    set(&mut f, "torsion.inertia", 20.0).unwrap();
    let w = &f.model.wheelset;
    assert_eq!(w.vertical[0].mass, 500.0);
    assert_eq!(w.vertical[1].frequency, Some(5.0));
    assert_eq!(w.torsional[0].mass, 20.0);
    for (role, kind, path) in [
        (
            ModeRole::Bending,
            ModeKind::Vertical,
            "wheelset.vertical[0]",
        ),
        (
            ModeRole::Unsprung,
            ModeKind::Vertical,
            "wheelset.vertical[1]",
        ),
        (
            ModeRole::Torsion,
            ModeKind::Torsional,
            "wheelset.torsional[0]",
        ),
    ] {
        assert_eq!(role.kind(), kind);
        assert_eq!(role.path(), path);
        assert!(role.mode(w).is_some());
    }
    // The role does not follow the values: an unsprung mode set above the
    // bending frequency is still the unsprung mode.
    set(&mut f, "unsprung.frequency", 200.0).unwrap();
    assert_eq!(get(&f, "bending.frequency").unwrap(), 107.2);
    assert_eq!(get(&f, "unsprung.frequency").unwrap(), 200.0);
}

/// A family without the unsprung mode (the 3-DOF `paper` family) refuses
/// its keys with the typed error naming the key and the mode's place.
#[test]
fn a_family_without_the_mode_names_the_key() {
    let mut f = family("paper");
    let err = set(&mut f, "unsprung.frequency", 6.0).unwrap_err();
    assert!(
        matches!(&err, CalibrationError::NotApplicable { key, .. } if key == "unsprung.frequency"),
        "{err:?}"
    );
    let text = err.to_string();
    assert!(
        text.contains("unsprung.frequency") && text.contains("wheelset.vertical[1]"),
        "{text}"
    );
    f.model.wheelset.torsional.clear();
    let err = get(&f, "torsion.inertia").unwrap_err();
    assert!(
        matches!(&err, CalibrationError::NotApplicable { key, .. } if key == "torsion.inertia"),
        "{err:?}"
    );
}

/// What else may be missing is refused the same way: a mode given by
/// stiffness and damping has no frequency to set, a continuous track no
/// sleeper spacing, a profile irregularity no spectrum band.
#[test]
fn values_a_family_does_not_have_are_refused_naming_the_key() {
    let mut f = family("extended");
    f.model.wheelset.vertical[0] = ModeSpec::from_coefficients("w", 700.0, 3e8, 2e4);
    let mut g = f.clone();
    let err = set(&mut g, "bending.frequency", 100.0).unwrap_err();
    assert!(
        matches!(&err, CalibrationError::NotApplicable { key, .. } if key == "bending.frequency"),
        "{err}"
    );
    assert!(get(&f, "bending.frequency").is_err());
    assert_eq!(g, f);
    assert_eq!(get(&f, "bending.mass").unwrap(), 700.0);
    let mut f = family("paper");
    f.model = presets::with_constant_stiffness(f.model);
    let err = get(&f, "track.sleeper_spacing").unwrap_err();
    assert!(
        matches!(&err, CalibrationError::NotApplicable { key, .. } if key == "track.sleeper_spacing"),
        "{err}"
    );
    assert!(set(&mut f, "track.sleeper_spacing", 0.6).is_err());
    assert!(matches!(
        f.model.track.segments[0].support,
        Support::Continuous
    ));
}

/// A key that covers every segment sets them all and reads the first.
#[test]
fn track_keys_cover_every_segment() {
    let mut f = family("paper");
    let mut second = f.model.track.segments[0].clone();
    second.start = 3.0;
    f.model.track.segments[0].end = Some(3.0);
    f.model.track.segments.push(second);
    set(&mut f, "track.stiffness", 1.5e8).unwrap();
    set(&mut f, "track.sleeper_spacing", 0.65).unwrap();
    for s in &f.model.track.segments {
        assert_eq!(s.stiffness, 1.5e8);
        assert!(matches!(s.support, Support::Sleepers { spacing, .. } if spacing == 0.65));
    }
    assert_eq!(get(&f, "track.stiffness").unwrap(), 1.5e8);
}

/// An unknown key is the typed error naming it and listing the valid keys.
#[test]
fn an_unknown_key_lists_the_valid_ones() {
    let mut f = family("extended");
    for err in [
        get(&f, "bending.masss").unwrap_err(),
        set(&mut f, "bending.masss", 1.0).unwrap_err(),
    ] {
        assert!(matches!(&err, CalibrationError::UnknownParameter(k) if k == "bending.masss"));
        let text = err.to_string();
        assert!(text.contains("`bending.masss`"), "{text}");
        for p in PARAMETERS {
            assert!(text.contains(p.key), "{} missing from: {text}", p.key);
        }
    }
}
