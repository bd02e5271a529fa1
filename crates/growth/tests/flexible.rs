//! The growth loop on the flexible track (TRACK.md) through
//! [`FlexibleRunner`]: mass bookkeeping, determinism across thread counts,
//! the modal formulation against the full FE plant on one passage, and a
//! track too short for the section refused by name.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use railwear_growth::{
    FlexibleRunner, GrowthLoop, InitialProfile, Passage, PassageRunner, ProfileGrid,
    model_irregularity,
};
use railwear_model::ModelSpec;
use railwear_model::flexible::FormulationSpec;
use railwear_model::presets;

use common::{assert_bit_identical, assert_mass_kept, on_threads, short_study, two_speed_study};

/// The `flexible` preset (extended wheelset, TRACK.md's track, DB
/// irregularity) on `bays` bays of 20 elements, in `formulation`.
fn flexible(bays: usize, formulation: FormulationSpec) -> ModelSpec {
    let mut m = presets::flexible();
    let f = m.track.flexible.as_mut().unwrap();
    f.bays = bays;
    f.elements_per_bay = 20;
    f.formulation = formulation;
    m
}

const MODAL: FormulationSpec = FormulationSpec::Modal { cutoff: 4000.0 };

/// GROWTH.md reference 2 on the flexible track (modal, 4 kHz): the mass
/// removed from the profile equals the frictional work times the wear
/// coefficient, to round-off (1e-12 relative), over two updates of a
/// two-speed mix on the 2 m section; and the same study is bit-identical
/// on one thread and on two (GROWTH.md reference 6).
#[test]
fn flexible_growth_keeps_mass_and_is_bit_identical_across_threads() {
    let model = flexible(20, MODAL);
    let spec = two_speed_study(1000.0);
    let runner = FlexibleRunner::new(&model, spec.integrator, spec.run_in, spec.section).unwrap();
    assert!(runner.modal_basis().is_some());
    let run = || {
        let lp = GrowthLoop::new(&spec, &runner).unwrap();
        let irr = model_irregularity(&model).unwrap();
        let initial = lp.initial_profile(Some(&irr)).unwrap();
        lp.run(initial, None).unwrap()
    };
    let (one, two) = (on_threads(1, run), on_threads(2, run));
    assert_mass_kept(&one);
    assert_bit_identical(&one, &two);
}

/// One passage over a 2 m section with a 5 um, 5 cm harmonic on the rail:
/// the modal runner (4 kHz) and the full FE runner record the same wear
/// number W along the section. Measured (test profile): mean 0.002 %
/// apart, the RMS of its variation about the mean 0.039 %. Tolerances 0.2
/// % and 0.5 %, about ten times that (truncation at 4 kHz and consistent
/// against lumped mass are the differences); a runner that put the
/// profile at the wrong place along the track or dropped the static
/// correction differs by percents in the variation.
#[test]
fn modal_and_full_fe_runners_agree_on_a_passage() {
    let spec = short_study(InitialProfile::Model, 1000.0);
    let n = spec.samples();
    let profile = ProfileGrid {
        start: spec.section[0],
        spacing: spec.spacing,
        values: (0..n)
            .map(|i| 5e-6 * (2.0 * std::f64::consts::PI * i as f64 * spec.spacing / 0.05).sin())
            .collect(),
    };
    let passage = Passage {
        profile: &profile,
        speed: 15.0,
        load: 44.14e3,
    };
    let record = |formulation| {
        let model = flexible(20, formulation);
        FlexibleRunner::new(&model, spec.integrator, spec.run_in, spec.section)
            .unwrap()
            .run(&passage)
            .unwrap()
    };
    let (modal, fe) = (record(MODAL), record(FormulationSpec::Full));
    let stats = |w: &[f64]| {
        let mean = w.iter().sum::<f64>() / w.len() as f64;
        let var = (w.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / w.len() as f64).sqrt();
        (mean, var)
    };
    let (wm, wf) = (modal.wear_number(), fe.wear_number());
    assert_eq!(wm.len(), n);
    let ((mean_m, var_m), (mean_f, var_f)) = (stats(&wm), stats(&wf));
    eprintln!(
        "W mean modal {mean_m:e} FE {mean_f:e} ({:.3} %), variation {var_m:e} / {var_f:e} ({:.3} %)",
        100.0 * (mean_m / mean_f - 1.0),
        100.0 * (var_m / var_f - 1.0)
    );
    assert!((mean_m / mean_f - 1.0).abs() < 2e-3);
    assert!((var_m / var_f - 1.0).abs() < 5e-3);
    assert!(
        var_f > 1e-3 * mean_f,
        "the harmonic and the sleepers excite W"
    );
}

/// A track too short for run-in plus section plus the end margins is
/// refused naming `model.track.flexible.bays`; a model without a flexible
/// track is refused too.
#[test]
fn flexible_runner_refuses_a_short_track() {
    let spec = short_study(InitialProfile::Model, 1000.0);
    let e = FlexibleRunner::new(
        &flexible(12, MODAL),
        spec.integrator,
        spec.run_in,
        spec.section,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("model.track.flexible.bays"), "{e}");
    let e = FlexibleRunner::new(
        &presets::paper(),
        spec.integrator,
        spec.run_in,
        spec.section,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("model.track.flexible"), "{e}");
}

/// The shipped `growth-flexible-quick` study runs on the flexible runner,
/// and its semi-active model puts one device at every sleeper under the
/// section (rounded outward, plus one on each side): 4 m at 0.6 m spacing,
/// 11 sleepers, all inside the rail and within two bays of the
/// section's stretch of track in the runner's geometry.
#[test]
fn flexible_study_puts_devices_at_the_sleepers_under_the_section() {
    let study = railwear_growth::GrowthStudy::builtin("growth-flexible-quick").unwrap();
    study.validate().unwrap();
    let model = study.semi_active_model(100.0).unwrap();
    let f = model.track.flexible.as_ref().unwrap();
    let sleepers = &f.devices[0].sleepers;
    let g = &study.growth;
    let d = f.sleeper_spacing;
    let x0 = (railwear_growth::FLEXIBLE_END_MARGIN_BAYS as f64 + 0.5) * d;
    let track_x = |x: f64| x0 + x - (g.section[0] - g.run_in);
    assert_eq!(sleepers.len(), 11, "{sleepers:?}");
    for &j in sleepers {
        let x = j as f64 * d;
        assert!(x >= track_x(g.section[0]) - 2.01 * d && x <= track_x(g.section[1]) + 2.01 * d);
        assert!(j >= 1 && j < f.bays);
    }
    let runner = railwear_growth::StudyRunner::new(&model, g).unwrap();
    assert!(matches!(runner, railwear_growth::StudyRunner::Flexible(_)));
}
