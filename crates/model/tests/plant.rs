//! The plant's structure, equilibrium, linearisation and parameter handling.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // tests may panic

use railwear_model::{
    ControllerSpec, DeviceSpec, ModelError, ModelSpec, NamedSignals, NormalLaw, Plant, linearise,
    presets,
};
use railwear_ode::OdeSystem;

/// MODEL.md section 1 (paper Table 1), section 2 (Table 2) and section 8:
/// the paper presets (MODEL.md's defaults and the calibrated one) have
/// exactly the six states in Table 1's order, the three inputs of Table 2,
/// and their first eight outputs are the states, T and eps.
#[test]
fn paper_preset_matches_the_papers_tables() {
    for spec in [presets::paper_defaults(), presets::paper()] {
        check_paper_tables(&Plant::new(&spec).unwrap());
    }
}

fn check_paper_tables(plant: &Plant) {
    assert_eq!(plant.dim(), 6);
    assert_eq!(
        plant.state_names(),
        ["z_w", "dz_w", "z_t", "dz_t", "phi", "dphi"]
    );
    assert_eq!(plant.input_names(), ["h", "dh", "dk_t"]);
    let outputs = plant.output_names();
    assert_eq!(
        &outputs[..8],
        ["z_w", "dz_w", "z_t", "dz_t", "phi", "dphi", "T", "eps"]
    );
    for name in [
        "N",
        "h",
        "dk_t",
        "F_act",
        "i_act",
        "xi",
        "contact_loss",
        "w",
        "W",
    ] {
        assert!(plant.output_index(name).is_ok(), "missing output {name}");
    }
}

/// The extended preset adds the unsprung mode's two states.
#[test]
fn extended_preset_adds_the_unsprung_mode() {
    let plant = Plant::new(&presets::extended()).unwrap();
    assert_eq!(plant.dim(), 8);
    assert_eq!(plant.state_index("z_u").unwrap(), 2);
    assert_eq!(plant.state_index("z_t").unwrap(), 4);
}

fn quiet(mut spec: ModelSpec) -> ModelSpec {
    spec.set_irregularity_scale(0.0);
    presets::with_constant_stiffness(spec)
}

/// Zero excitation: the static equilibrium is a fixed point, the right-hand
/// side vanishes there to round-off (1e-9 of the gravity-scale acceleration
/// P/m_t ~ 300 m/s^2), for every preset and with each device law.
#[test]
fn static_equilibrium_is_a_fixed_point() {
    let mut specs: Vec<ModelSpec> = presets::NAMES
        .iter()
        .map(|n| quiet(presets::by_name(n).unwrap()))
        .collect();
    for law in [
        ControllerSpec::AccelerationFeedback { gain: -50.0 },
        ControllerSpec::Skyhook { damping: 1e5 },
        ControllerSpec::ConstantCurrent { current: 1.3 },
        ControllerSpec::External,
    ] {
        let mut s = quiet(presets::paper());
        s.install_device(0, DeviceSpec::estimate(law)).unwrap();
        specs.push(s);
    }
    let mut hertz = quiet(presets::paper());
    hertz.contact.law = NormalLaw::Hertz;
    specs.push(hertz);
    for spec in specs {
        let plant = Plant::new(&spec).unwrap();
        let y = plant.equilibrium(0.0).unwrap();
        let mut f = vec![0.0; plant.dim()];
        plant.rhs(0.0, &y, &mut f).unwrap();
        let worst = f.iter().map(|v| v.abs()).fold(0.0, f64::max);
        assert!(worst < 1e-9 * 300.0, "{:?}: {f:?}", plant.state_names());
        // On the reference segment the mechanical equilibrium is the zero state.
        assert!(y[..6].iter().all(|v| v.abs() < 1e-15));
    }
}

/// Linearisation of MODEL.md's default parameters (section 10: an independent
/// implementation found about 114 Hz for bending with track, 300 Hz for
/// the torsion with a damping ratio of about 0.15 at g0 = 0.95, and 476 Hz
/// for wheel and track on the contact spring). The torsional mode must come
/// out at 300 Hz +- 2 % (the acceptance band); the others within 5 %
/// of the independent values, the torsional damping ratio within 0.02.
#[test]
fn paper_defaults_modes() {
    let plant = Plant::new(&presets::paper_defaults()).unwrap();
    let lin = linearise(&plant).expect("the plant linearises");
    let torsion = lin.mode("phi").unwrap();
    assert!(
        (torsion.frequency / 300.0 - 1.0).abs() < 0.02,
        "{torsion:?}"
    );
    assert!((torsion.damping_ratio - 0.15).abs() < 0.02, "{torsion:?}");
    let freqs: Vec<f64> = lin.modes.iter().map(|m| m.frequency).collect();
    for expected in [114.0, 476.0] {
        assert!(
            freqs.iter().any(|f| (f / expected - 1.0).abs() < 0.05),
            "{expected} Hz not in {freqs:?}"
        );
    }
}

/// Every preset written as TOML reads back to the same model (exact: the
/// writer prints shortest round-trip representations).
#[test]
fn presets_round_trip_through_toml() {
    for name in presets::NAMES {
        let spec = presets::by_name(name).unwrap();
        let text = spec.to_toml().unwrap();
        let back = ModelSpec::from_toml(&text).unwrap();
        assert_eq!(spec, back, "{name}");
    }
}

#[test]
fn misspelt_key_is_named_with_its_line() {
    let text = presets::paper()
        .to_toml()
        .unwrap()
        .replacen("speed", "sped", 1);
    let err = ModelSpec::from_toml(&text).unwrap_err().to_string();
    assert!(err.contains("sped") && err.contains("line 1"), "{err}");
}

/// A change to a spec.
type Mutation = Box<dyn Fn(&mut ModelSpec)>;

/// Each bad parameter is an error naming its key.
#[test]
fn bad_parameters_are_named() {
    let cases: Vec<(Mutation, &str)> = vec![
        (Box::new(|s| s.speed = 0.0), "speed"),
        (Box::new(|s| s.wheelset.load = -1.0), "wheelset.load"),
        (
            Box::new(|s| s.wheelset.vertical[0].mass = 0.0),
            "wheelset.vertical[0].mass",
        ),
        (
            Box::new(|s| s.wheelset.torsional[0].frequency = Some(f64::NAN)),
            "wheelset.torsional[0].frequency",
        ),
        (
            Box::new(|s| s.track.segments[0].stiffness = -5.0),
            "track.segments[0].stiffness",
        ),
        (Box::new(|s| s.creep.preload_ratio = 1.0), "preload_ratio"),
        (Box::new(|s| s.contact.stiffness = 0.0), "contact.stiffness"),
        (
            Box::new(|s| s.wheelset.vertical.clear()),
            "wheelset.vertical",
        ),
        (Box::new(|s| s.track.segments.clear()), "track.segments"),
    ];
    for (mutate, key) in cases {
        let mut spec = presets::paper();
        mutate(&mut spec);
        let err = Plant::new(&spec).unwrap_err().to_string();
        assert!(err.contains(key), "expected `{key}` in `{err}`");
    }
}

#[test]
fn segment_gaps_and_overlaps_are_errors() {
    let mut spec = presets::paper();
    let mut second = spec.track.segments[0].clone();
    spec.track.segments[0].end = Some(3.0);
    second.start = 3.5;
    spec.track.segments.push(second.clone());
    let err = Plant::new(&spec).unwrap_err();
    assert!(
        matches!(err, ModelError::Segments { index: 1, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("gap"));
    spec.track.segments[1].start = 2.5;
    assert!(
        Plant::new(&spec)
            .unwrap_err()
            .to_string()
            .contains("overlap")
    );
    spec.track.segments[1].start = 3.0;
    let plant = Plant::new(&spec).unwrap();
    assert_eq!(plant.stop_times(0.0, 0.5), vec![3.0 / 15.0]);
}

#[test]
fn device_on_a_missing_segment_is_an_error() {
    let mut spec = presets::paper();
    let err = spec
        .install_device(3, DeviceSpec::estimate(ControllerSpec::External))
        .unwrap_err();
    assert!(err.to_string().contains("segment"), "{err}");
}

#[test]
fn unknown_output_lists_the_known_ones() {
    let plant = Plant::new(&presets::paper()).unwrap();
    let err = plant.output_index("Nn").unwrap_err().to_string();
    assert!(err.contains("Nn") && err.contains("T, eps"), "{err}");
}
