//! The calibration's parallel parts give the same result for any number of
//! worker threads (the brief: bit-identical results in any thread count).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use railwear_methods::Method;
use railwear_paper::calibration::{
    CalibrationError, CalibrationSpec, Family, Margins, calibrate, sensitivity, worst_margins,
};
use railwear_paper::claims::ClaimId;
use railwear_sim::{IntegratorSpec, RunSpec};

fn paper() -> Family {
    Family {
        model: railwear_model::presets::paper(),
        device: railwear_model::presets::device("paper").unwrap(),
    }
}

/// A coarser run than `make reproduce` (2 mm outputs, rtol 1e-6): the test
/// is about thread counts, not accuracy.
fn coarse() -> RunSpec {
    let mut run = RunSpec::default();
    run.output_spacing = 2e-3;
    run.integrator = IntegratorSpec::adaptive(Method::Dopri5, 1e-6);
    run
}

/// Bitwise equality, NaN included (a claim not evaluated is NaN).
fn bits(m: &Margins) -> [u64; 7] {
    [m.c1, m.c2, m.c3, m.c5, m.c6, m.gain, m.reduction].map(f64::to_bits)
}

#[test]
fn worst_margins_do_not_depend_on_the_thread_count() {
    let family = paper();
    let seeds = [1, 2, 3];
    // E7 with 4 simulations per seed: the C5 fields are compared too.
    let one = worst_margins(&family, &coarse(), 4, &seeds, 1).unwrap();
    for threads in [2, 3, 8] {
        let many = worst_margins(&family, &coarse(), 4, &seeds, threads).unwrap();
        assert_eq!(bits(&one), bits(&many), "{threads} threads");
    }
    // And the worst is a worst: no seed alone is below it.
    for seed in seeds {
        let alone = worst_margins(&family, &coarse(), 4, &[seed], 1).unwrap();
        assert!(alone.c1 >= one.c1 && alone.c2 >= one.c2 && alone.c6 >= one.c6);
    }
}

#[test]
fn sensitivity_does_not_depend_on_the_thread_count() {
    let keys = ["wheelset.radius".to_string(), "track.damping".to_string()];
    let (base1, rows1) = sensitivity(&paper(), &coarse(), &keys, 0, 1).unwrap();
    let (base2, rows2) = sensitivity(&paper(), &coarse(), &keys, 0, 2).unwrap();
    assert_eq!(bits(&base1), bits(&base2));
    assert_eq!(rows1.len(), 2);
    for (a, b) in rows1.iter().zip(&rows2) {
        assert_eq!(a.key, b.key);
        assert_eq!(a.down.0.to_bits(), b.down.0.to_bits());
        assert_eq!(bits(&a.down.1), bits(&b.down.1));
        assert_eq!(bits(&a.up.1), bits(&b.up.1));
    }
}

#[test]
fn calibration_does_not_depend_on_the_thread_count() {
    let spec = CalibrationSpec {
        keys: vec!["track.damping".into(), "creep.preload_ratio".into()],
        claims: vec![ClaimId::C1, ClaimId::C2],
        safety: 0.2,
        regularisation: 0.05,
        evaluations: 12,
        e7_budget: 0,
        seeds: vec![1, 2],
    };
    let run = coarse();
    let a = calibrate(&paper(), &run, &spec, 1, &mut |_, _, _| {}).unwrap();
    let b = calibrate(&paper(), &run, &spec, 2, &mut |_, _, _| {}).unwrap();
    assert_eq!(a.evaluations, b.evaluations);
    assert_eq!(
        a.best
            .values
            .iter()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>(),
        b.best
            .values
            .iter()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>()
    );
    assert_eq!(a.best.objective.to_bits(), b.best.objective.to_bits());
}

/// Old behaviour: the spec's claims were strings, and one the objective did
/// not know (`"C4"`, a typo) was silently dropped. Now they are `ClaimId`s
/// (an unknown name does not parse), and C4, which has no margin, is
/// refused before any run.
#[test]
fn a_claim_without_a_margin_is_refused() {
    let spec = CalibrationSpec {
        keys: vec!["track.damping".into()],
        claims: vec![ClaimId::C1, ClaimId::C4],
        safety: 0.2,
        regularisation: 0.05,
        evaluations: 12,
        e7_budget: 0,
        seeds: vec![],
    };
    let e = calibrate(&paper(), &coarse(), &spec, 1, &mut |_, _, _| {
        panic!("no evaluation may run")
    })
    .unwrap_err();
    assert!(matches!(e, CalibrationError::NoMargin(ClaimId::C4)), "{e}");
    assert!(e.to_string().contains("`C4` has no margin"), "{e}");
    let unknown: Result<CalibrationSpec, _> = serde_json::from_str(
        r#"{"keys": [], "claims": ["C1", "C9"], "safety": 0.2, "regularisation": 0.05,
            "evaluations": 1, "e7_budget": 0, "seeds": []}"#,
    );
    assert!(unknown.unwrap_err().to_string().contains("C9"));
}
