//! Study files: the shipped studies validate and round-trip through TOML;
//! unknown keys and out-of-range values are rejected naming the key.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_growth::{GrowthError, GrowthStudy, LinearGrowth, STUDIES, mechanisms};

#[test]
fn shipped_studies_validate_and_read_back_equal() {
    for name in STUDIES {
        let study = GrowthStudy::builtin(name).unwrap();
        study.validate().unwrap();
        let text = study.to_toml().unwrap();
        let back = GrowthStudy::from_toml(&text).unwrap();
        assert_eq!(back, study, "{name}");
    }
}

#[test]
fn misspelt_key_in_growth_section_is_rejected_by_name() {
    let mut text = GrowthStudy::builtin("growth-paper")
        .unwrap()
        .to_toml()
        .unwrap();
    text = text.replace("updates = 200", "updatez = 200");
    let e = GrowthStudy::from_toml(&text).unwrap_err();
    assert!(e.to_string().contains("updatez"), "{e}");
}

#[test]
fn wear_coefficient_out_of_range_names_its_key() {
    let mut study = GrowthStudy::builtin("growth-paper").unwrap();
    study.growth.wear.coefficient = 1e-6;
    match study.validate() {
        Err(GrowthError::OutOfRange { key, .. }) => assert_eq!(key, "growth.wear.coefficient"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn linear_model_refuses_a_sleepered_track() {
    let study = GrowthStudy::builtin("growth-paper").unwrap();
    let model = study.passive_model().unwrap();
    let g = &study.growth;
    let e = LinearGrowth::new(&model, &g.traffic, g.wear, g.filter).unwrap_err();
    assert!(e.to_string().contains("continuous support"), "{e}");
}

/// The fixing mechanisms of the 3-DOF paper model at 15 m/s: the torsional
/// mode at about 300 Hz gives 5 cm (MODEL.md, claim C3), the sleepers 0.52 m.
#[test]
fn torsional_wavelength_of_paper_model_at_15_m_s_is_about_5_cm() {
    let study = GrowthStudy::builtin("growth-paper").unwrap();
    let m = mechanisms(&study.passive_model().unwrap(), 15.0).unwrap();
    let torsion = m.iter().find(|m| m.name == "torsion").unwrap();
    assert!((torsion.wavelength - 0.05).abs() < 0.005, "{torsion:?}");
    let sleeper = m.iter().find(|m| m.name == "sleeper").unwrap();
    assert!((sleeper.wavelength - 0.52).abs() < 1e-12);
}
