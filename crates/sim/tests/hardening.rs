//! Bad input refused before work starts, and runs that blow up reported as
//! failures. Each test names the old behaviour it guards against.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // tests may panic

use railwear_methods::{LinearSolver, Method};
use railwear_paper::catalogue;
use railwear_sim::{MAX_EVALUATIONS, Scenario, SimError, run_scenario};

/// The TOML of a built-in scenario with the line starting `key =` replaced.
fn with_line(name: &str, key: &str, line: &str) -> String {
    let text = catalogue::builtin(name).unwrap().to_toml().unwrap();
    let prefix = format!("{key} =");
    assert!(
        text.lines().any(|l| l.starts_with(&prefix)),
        "{key} in {name}"
    );
    text.lines()
        .map(|l| if l.starts_with(&prefix) { line } else { l })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Old behaviour: `window = [5.0, 6.0, 7.0]` read as `[5.0, 6.0]` and the
/// run went on in another window.
#[test]
fn window_with_extra_or_missing_values_is_refused_naming_the_key() {
    for bad in ["window = [5.0, 6.0, 7.0]", "window = [5.0]", "window = []"] {
        let err = Scenario::from_toml(&with_line("paper-e4", "window", bad)).unwrap_err();
        let msg = err.to_string();
        assert!(
            matches!(err, SimError::ScenarioFile { .. }) && msg.contains("`run.window`"),
            "{bad}: {msg}"
        );
        assert!(msg.contains("exactly 2 numbers"), "{msg}");
    }
    // Two values still read.
    let ok = Scenario::from_toml(&with_line("paper-e4", "window", "window = [4.0, 6.0]")).unwrap();
    assert_eq!(ok.run.window, [4.0, 6.0]);
}

/// Old behaviour: three gain bounds were cut to two; bad bounds came back
/// as an optimiser error that did not name `gain_bounds`.
#[test]
fn gain_bounds_of_wrong_length_or_order_name_gain_bounds() {
    let err = Scenario::from_toml(&with_line(
        "paper-e7",
        "gain_bounds",
        "gain_bounds = [-1000.0, 0.0, 1000.0]",
    ))
    .unwrap_err();
    assert!(err.to_string().contains("`optimise.gain_bounds`"), "{err}");
    let reversed = Scenario::from_toml(&with_line(
        "paper-e7",
        "gain_bounds",
        "gain_bounds = [1000.0, -1000.0]",
    ))
    .unwrap();
    let err = reversed.validate_run().unwrap_err();
    assert!(err.to_string().contains("`optimise.gain_bounds`"), "{err}");
    let mut big = catalogue::builtin("paper-e7").unwrap();
    big.optimise.as_mut().unwrap().max_evaluations = MAX_EVALUATIONS + 1;
    let err = big.validate_run().unwrap_err();
    assert!(
        err.to_string().contains("`optimise.max_evaluations`"),
        "{err}"
    );
}

fn e4_with(integrator: railwear_sim::IntegratorSpec, spacing: f64) -> Scenario {
    let mut s = catalogue::builtin("paper-e4").unwrap();
    s.run.output_spacing = spacing;
    s.run.integrator = integrator;
    s
}

/// Old behaviour: an RK4 step of 1e-3 s at the 1 mm spacing (an output
/// interval of 6.7e-5 s) was silently shortened to the output interval.
/// Methods with dense output (dopri5) keep their step and are accepted.
#[test]
fn fixed_step_longer_than_the_output_interval_is_refused() {
    for method in [Method::Rk4, Method::ImplicitEuler] {
        let s = e4_with(railwear_sim::IntegratorSpec::fixed(method, 1e-3), 1e-3);
        let err = s.validate_run().unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("`run.integrator.step`") && msg.contains("output interval"),
            "{method}: {msg}"
        );
    }
    let dense = e4_with(
        railwear_sim::IntegratorSpec::fixed(Method::Dopri5, 1e-4),
        1e-3,
    );
    dense.validate_run().unwrap();
    // At the output interval itself (1e-3 m / 15 m/s) it is accepted.
    let at = e4_with(
        railwear_sim::IntegratorSpec::fixed(Method::Rk4, 1e-3 / 15.0),
        1e-3,
    );
    at.validate_run().unwrap();
}

/// Old behaviour: `simulate` refused a fixed step with cvode, but `params`
/// and `optimise` (which only call `validate_run`) accepted it. Now the
/// scenario check itself refuses every option the method does not use.
#[test]
fn options_a_method_does_not_use_are_refused_by_the_scenario_check() {
    let mut cvode_step = railwear_sim::IntegratorSpec::adaptive(Method::Cvode, 1e-6);
    cvode_step.step = Some(1e-5);
    let mut rk4_atol = railwear_sim::IntegratorSpec::fixed(Method::Rk4, 1e-5);
    rk4_atol.atol = Some(1e-9);
    let mut dopri_klu = railwear_sim::IntegratorSpec::adaptive(Method::Dopri5, 1e-6);
    dopri_klu.linear_solver = LinearSolver::Klu;
    let mut rk4_no_step = railwear_sim::IntegratorSpec::adaptive(Method::Rk4, 1e-6);
    rk4_no_step.step = None;
    let mut radau_order = railwear_sim::IntegratorSpec::adaptive(Method::Radau5, 1e-6);
    radau_order.max_order = Some(2);
    let mut dopri_stald = railwear_sim::IntegratorSpec::adaptive(Method::Dopri5, 1e-6);
    dopri_stald.stability_limit_detection = true;
    // BDF orders are 1 to 5 (CVODE's range).
    let mut cvode_order_0 = railwear_sim::IntegratorSpec::adaptive(Method::Cvode, 1e-6);
    cvode_order_0.max_order = Some(0);
    let mut cvode_order_6 = railwear_sim::IntegratorSpec::adaptive(Method::Cvode, 1e-6);
    cvode_order_6.max_order = Some(6);
    for (spec, key) in [
        (radau_order, "run.integrator.max_order"),
        (dopri_stald, "run.integrator.stability_limit_detection"),
        (cvode_order_0, "run.integrator.max_order"),
        (cvode_order_6, "run.integrator.max_order"),
        (cvode_step, "run.integrator.step"),
        (rk4_atol, "run.integrator.atol"),
        (dopri_klu, "run.integrator.linear_solver"),
        (rk4_no_step, "run.integrator.step"),
    ] {
        let err = e4_with(spec, 1e-3).validate_run().unwrap_err();
        assert!(
            err.to_string().contains(&format!("`{key}`")),
            "{key}: {err}"
        );
    }
}

/// Old behaviour: RK4 at 3e-3 s (past its stability limit on the contact
/// and torsion modes) exited 0 with a mean |w| of 5e217 N and `"rms": null`
/// in the summary. The same run at 1e-3 s is sound and stays well inside
/// the bounds (its mean |w| is 0.29 N).
#[test]
fn rk4_past_its_stability_limit_is_an_error_not_a_summary() {
    let s = e4_with(railwear_sim::IntegratorSpec::fixed(Method::Rk4, 3e-3), 0.05);
    s.validate_run().unwrap();
    let err = run_scenario(&s, None).unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(err, SimError::BlewUp { .. } | SimError::Diverged { .. }),
        "{msg}"
    );
    assert!(msg.contains("smaller step"), "{msg}");
    let sound = e4_with(railwear_sim::IntegratorSpec::fixed(Method::Rk4, 1e-3), 0.05);
    let out = run_scenario(&sound, None).unwrap();
    assert!(
        out.summary.abrasion.mean < 10.0,
        "{:?}",
        out.summary.abrasion
    );
}

/// Old behaviour: a run that ends before the window wrote
/// `normal_force_range: [null, null]` (an empty range is +-infinity, which
/// JSON writes as null) in a summary that claimed success.
#[test]
fn a_successful_summary_holds_no_null() {
    let mut s = catalogue::builtin("paper-e4").unwrap();
    s.run.duration = 0.02;
    let out = run_scenario(&s, None).unwrap();
    let json = serde_json::to_string(&out.summary).unwrap();
    assert!(!json.contains("null"), "{json}");
    let mut full = catalogue::builtin("paper-e4").unwrap();
    full.run.output_spacing = 0.01;
    let out = run_scenario(&full, None).unwrap();
    let json = serde_json::to_string(&out.summary).unwrap();
    assert!(!json.contains("null"), "{json}");
    // It reads back (the absent fields are `None`).
    let back: railwear_sim::Summary = serde_json::from_str(&json).unwrap();
    assert_eq!(back.samples, out.summary.samples);
}

/// Old behaviour: a harmonic count of 1e12 aborted the process on a failed
/// allocation, and 1e6 built a table for minutes; output sizes past the
/// limits were only partly bounded. Each is refused at once, naming its key.
#[test]
fn sizes_past_their_limits_are_refused_before_allocation() {
    let text = with_line("paper-e4", "harmonics", "harmonics = 1000000000000");
    let s = Scenario::from_toml(&text).unwrap();
    let err = railwear_model::Plant::new(&s.model).unwrap_err();
    assert!(
        err.to_string().contains("`irregularity.harmonics`"),
        "{err}"
    );
    let mut long = catalogue::builtin("paper-e4").unwrap();
    long.run.duration = 1e9;
    let err = long.validate_run().unwrap_err();
    assert!(err.to_string().contains("`run.output_spacing`"), "{err}");
    assert!(err.to_string().contains("1e8"), "{err}");
    let mut wide = catalogue::builtin("paper-e4").unwrap();
    wide.run.duration = 3000.0;
    wide.run.window = [0.0, 1e6];
    let err = wide.validate_run().unwrap_err();
    assert!(err.to_string().contains("`run.window`"), "{err}");
    let mut steps = e4_with(
        railwear_sim::IntegratorSpec::fixed(Method::Rk4, 1e-12),
        1e-3,
    );
    steps.run.duration = 0.5;
    let err = steps.validate_run().unwrap_err();
    assert!(err.to_string().contains("`run.integrator.step`"), "{err}");
}

/// Old behaviour: in the tagged tables (`support`, `irregularity`, `psd`)
/// an unknown key, a type error or an unknown variant was reported at the
/// enclosing header's line and did not name the key. Now the message names
/// the key with its table and its own line.
#[test]
fn errors_in_tagged_tables_point_at_the_key() {
    let text = catalogue::builtin("paper-e4").unwrap().to_toml().unwrap();
    let line_of = |t: &str, start: &str| t.lines().position(|l| l.starts_with(start)).unwrap() + 1;
    for (from, to, says) in [
        (
            "a_v = 0.00000108",
            "a_v = \"big\"",
            "`model.irregularity.psd.a_v`",
        ),
        (
            "omega_c = ",
            "omgea_c = ",
            "`model.irregularity.psd.omgea_c`",
        ),
        (
            "harmonics = ",
            "harmonic = ",
            "`model.irregularity.harmonic`",
        ),
        (
            "kind = \"db\"",
            "kind = \"dB\"",
            "`model.irregularity.psd.kind`",
        ),
    ] {
        let bad = text.replacen(from, to, 1);
        let line = line_of(&bad, to);
        let msg = Scenario::from_toml(&bad).unwrap_err().to_string();
        assert!(msg.contains(says), "{to}: {msg}");
        assert!(
            msg.contains(&format!("line {line},")),
            "{to} at {line}: {msg}"
        );
    }
}

/// Old behaviour: the static equilibrium of the semi-active paper plant
/// failed for 1780 of 12 003 of E7's gains over irregularity seeds 1, 11
/// and 12 (15 %; e.g. seed 11 at k = 22.4 kg): Newton's updates left
/// velocities of round-off size, the acceleration feedback's demand
/// `k a / dz` landed inside `(0, i_max)` with slopes ~1/dz and the Jacobian
/// became singular, so E7's search counted those gains as failed. Now the
/// velocities are held at zero (their rows' exact solution) and every gain
/// of the range gives the rest state: current at its demand at rest (0 A),
/// every velocity zero, the same displacements as the passive plant
/// (the device carries no static load).
#[test]
fn semi_active_equilibrium_holds_for_every_gain_of_e7() {
    use railwear_model::{ControllerSpec, IrregularitySpec, Plant};
    let base = catalogue::builtin("paper-e7").unwrap();
    let bound = base.optimise.as_ref().unwrap().gain_bounds[1];
    for seed in [1_u64, 11, 12] {
        let mut spec = base.model.clone();
        if let IrregularitySpec::Spectrum { seed: s, .. } = &mut spec.irregularity {
            *s = seed;
        }
        let mut passive = spec.clone();
        for seg in &mut passive.track.segments {
            seg.device = None;
        }
        let y_passive = Plant::new(&passive).unwrap().equilibrium(0.0).unwrap();
        for k in 0..=400 {
            let gain = bound * (f64::from(k) / 200.0 - 1.0);
            for seg in &mut spec.track.segments {
                if let Some(d) = &mut seg.device {
                    d.controller = ControllerSpec::AccelerationFeedback { gain };
                }
            }
            let plant = Plant::new(&spec).unwrap();
            let y = plant
                .equilibrium(0.0)
                .unwrap_or_else(|e| panic!("seed {seed}, gain {gain}: {e}"));
            let current = plant.layout().current.unwrap();
            assert_eq!(y[current], 0.0, "seed {seed}, gain {gain}");
            // The passive plant's state without the current: the current's
            // column does not reach the mechanics at rest (db/di dz = 0),
            // so only the LU's round-off on the larger system differs (one
            // ulp of the torsion angle seen): 1e-12 of the largest.
            let scale = y_passive.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            for (a, b) in y[..current].iter().zip(&y_passive) {
                assert!(
                    (a - b).abs() <= 1e-12 * scale,
                    "seed {seed}, gain {gain}: {a} vs {b}"
                );
            }
        }
    }
}
