//! The analytic Jacobian against central differences of the right-hand
//! side, over random states and parameters within MODEL.md's ranges.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // tests may panic

use proptest::prelude::*;
use railwear_model::{
    ControllerSpec, CreepLawKind, DeviceSpec, ModeSpec, ModelSpec, NamedSignals, NormalLaw, Plant,
    presets,
};
use railwear_ode::OdeSystem;

#[derive(Debug, Clone)]
struct Case {
    spec: ModelSpec,
    state_unit: Vec<f64>,
    t: f64,
}

/// Typical magnitude of each state, for the random states and the
/// difference steps: displacements 1e-4 m, velocities 1e-2 m/s, angles
/// 1e-5 rad, rates 0.3 rad/s (creepage ~ r dphi / v ~ 1e-2, beyond eps0),
/// current 1 A.
fn scales(plant: &Plant) -> Vec<f64> {
    plant
        .state_names()
        .iter()
        .map(|n| match n.as_str() {
            "i_act" => 1.0,
            n if n.starts_with("dz_") => 1e-2,
            n if n.starts_with("z_") => 1e-4,
            n if n.starts_with('d') => 0.3,
            _ => 1e-5,
        })
        .collect()
}

fn spec_strategy() -> impl Strategy<Value = ModelSpec> {
    (
        (
            5.0..30.0f64,
            0.30..0.35f64,
            30e3..55e3f64,
            300.0..800.0f64,
            60.0..150.0f64,
        ),
        (
            5.0..40.0f64,
            100.0..300.0f64,
            5e7..2e8f64,
            1.5e4..1.5e5f64,
            0.8e9..1.2e9f64,
        ),
        (5e6..8e6f64, 0.2..0.5f64, 0.8..0.995f64),
        0usize..8,
    )
        .prop_map(|(a, b, c, variant)| {
            let mut s = presets::paper();
            s.speed = a.0;
            s.wheelset.radius = a.1;
            s.wheelset.load = a.2;
            s.wheelset.vertical[0] = ModeSpec::from_frequency("w", a.3, a.4, 0.02);
            s.wheelset.torsional[0] = ModeSpec::from_frequency("phi", b.0, 300.0, 0.01);
            s.track.segments[0].mass = b.1;
            s.track.segments[0].stiffness = b.2;
            s.track.segments[0].damping = b.3;
            s.contact.stiffness = b.4;
            s.creep.f11 = c.0;
            s.creep.friction = c.1;
            s.creep.preload_ratio = c.2;
            match variant {
                0 => {}
                1 => s
                    .wheelset
                    .vertical
                    .push(ModeSpec::from_frequency("u", 600.0, 6.0, 0.3)),
                2 => s.contact.law = NormalLaw::Hertz,
                3 => {
                    s.creep.law = CreepLawKind::Polach;
                    s.creep.preload_ratio = 0.6;
                }
                // Gains of a few kg keep F_des / dz_t inside [b_min, b_max]
                // for typical states, so the unclamped branch is exercised.
                4 | 7 => {
                    let gain = if variant == 4 { -2.0 } else { 2.0 };
                    s.install_device(
                        0,
                        DeviceSpec::estimate(ControllerSpec::AccelerationFeedback { gain }),
                    )
                    .unwrap();
                }
                5 => {
                    let mut second = ModeSpec::from_frequency("psi", 8.0, 520.0, 0.01);
                    second.participation = 0.6;
                    s.wheelset.torsional.push(second);
                    s.creep.law = CreepLawKind::Linear;
                }
                _ => {
                    s.install_device(
                        0,
                        DeviceSpec::estimate(ControllerSpec::Skyhook { damping: 3e5 }),
                    )
                    .unwrap();
                }
            }
            s
        })
}

fn case_strategy() -> impl Strategy<Value = Case> {
    (
        spec_strategy(),
        prop::collection::vec(-1.0..1.0f64, 10),
        0.0..0.5f64,
    )
        .prop_map(|(spec, state_unit, t)| Case {
            spec,
            state_unit,
            t,
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Central differences with steps of 1e-6 of each state's scale have a
    /// truncation error ~1e-12 of the curvature and a round-off error
    /// ~1e-16 |f| / 1e-6; entries must agree to 1e-5 of the row's largest
    /// entry (plus 1e-5 relative), which leaves room for the rare sample
    /// within a step of a kink (contact loss, clamps of the device law).
    #[test]
    fn analytic_jacobian_matches_central_differences(case in case_strategy()) {
        let plant = Plant::new(&case.spec).unwrap();
        let n = plant.dim();
        let sc = scales(&plant);
        let mut y: Vec<f64> = (0..n).map(|i| case.state_unit[i] * sc[i]).collect();
        if let Some(c) = plant.layout().current {
            y[c] = 1.0 + case.state_unit[c];
        }
        let mut jac = vec![0.0; n * n];
        plant.jacobian(case.t, &y, &mut jac).unwrap();
        let mut fp = vec![0.0; n];
        let mut fm = vec![0.0; n];
        let mut fd = vec![0.0; n * n];
        for j in 0..n {
            let h = 1e-6 * sc[j];
            let mut yp = y.clone();
            yp[j] += h;
            let mut ym = y.clone();
            ym[j] -= h;
            plant.rhs(case.t, &yp, &mut fp).unwrap();
            plant.rhs(case.t, &ym, &mut fm).unwrap();
            for i in 0..n {
                fd[i + j * n] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        for i in 0..n {
            let row_scale = (0..n).map(|j| jac[i + j * n].abs() * sc[j]).fold(0.0, f64::max);
            for j in 0..n {
                let (a, d) = (jac[i + j * n], fd[i + j * n]);
                let tol = 1e-5 * (a.abs() + row_scale / sc[j]);
                prop_assert!(
                    (a - d).abs() <= tol,
                    "d f[{}]/d y[{}] ({}): analytic {a:e}, differences {d:e}",
                    plant.state_names()[i], plant.state_names()[j], j
                );
            }
        }
    }
}
