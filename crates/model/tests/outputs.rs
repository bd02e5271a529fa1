//! Every named output equals the quantity it names, computed here from
//! MODEL.md's definitions through the plant's public parts (modes, contact
//! law, creep law, segments, devices, irregularity), not from the plant's
//! own evaluation: an output table whose order or formula slipped would
//! put one quantity under another's name, and these tests would see it.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // tests may panic

use railwear_model::flexible::{
    FlexiblePlant, FlexibleTrackSpec, MassModel, SleeperDevice, WheelPlacement,
};
use railwear_model::{ControllerSpec, Device, DeviceSpec, NamedSignals, Plant, presets};
use railwear_ode::{Branch, OdeSystem};

/// States spread around the equilibrium (displacements of a few 0.1 mm,
/// velocities of a few cm/s, the current across its range), so that the
/// contact, the creep law and the device's mapping leave their rest values.
fn states(plant: &Plant) -> Vec<(f64, Vec<f64>)> {
    let y0 = plant.equilibrium(0.0).unwrap();
    (0..12_u32)
        .map(|k| {
            let s = f64::from(k);
            let mut y = y0.clone();
            for (i, v) in y.iter_mut().enumerate() {
                let phase = s * 0.7 + f64::from(u32::try_from(i).unwrap()) * 1.3;
                *v += [3e-5, 5e-2][i % 2] * phase.sin();
            }
            if let Some(c) = plant.layout().current {
                y[c] = 1.0 + 0.9 * (s * 0.37).cos();
            }
            (0.0137 * s, y)
        })
        .collect()
}

fn outputs(plant: &Plant, t: f64, y: &[f64]) -> impl Fn(&str) -> f64 {
    let mut out = vec![0.0; plant.output_names().len()];
    plant.outputs(t, y, &mut out).unwrap();
    let names = plant.output_names().to_vec();
    move |name| out[names.iter().position(|n| n == name).expect(name)]
}

/// The paper plant with and without a device: states, contact, creep,
/// track and device outputs against their definitions. Exact where the
/// quantity is the same arithmetic on the same numbers; 1e-12 relative
/// where the test sums in another order (the modal sums).
#[test]
fn lumped_outputs_equal_the_quantities_they_name() {
    let mut semi_active = presets::paper();
    semi_active
        .install_device(
            0,
            DeviceSpec::estimate(ControllerSpec::AccelerationFeedback { gain: -300.0 }),
        )
        .unwrap();
    for spec in [presets::paper(), semi_active, presets::extended()] {
        let plant = Plant::new(&spec).unwrap();
        assert_eq!(plant.output_units().len(), plant.output_names().len());
        let l = plant.layout().clone();
        let v = plant.speed();
        for (t, y) in states(&plant) {
            let o = outputs(&plant, t, &y);
            for (i, name) in plant.state_names().iter().enumerate() {
                assert_eq!(o(name), y[i], "state {name}");
            }
            let xi = v * t;
            assert_eq!(o("xi"), xi);
            let seg = &plant.segments()[plant.segment_at(t, Branch::Right)];
            assert_eq!(o("segment"), plant.segment_at(t, Branch::Right) as f64);
            let (h, dh_dxi) = plant.irregularity().eval(xi);
            assert_eq!(o("h"), h);
            assert_eq!(o("dh"), v * dh_dxi);
            let (dk, kt) = seg.stiffness_at(xi);
            assert_eq!((o("dk_t"), o("k_t")), (dk, kt));
            // The wheel: z_w = sum of participations times modal
            // displacements; the contact compression delta = z_t + h - z_w.
            let close = |a: f64, b: f64, what: &str| {
                assert!(
                    (a - b).abs() <= 1e-12 * b.abs().max(1e-300),
                    "{what}: {a} vs {b}"
                );
            };
            let modes = plant.vertical_modes();
            let zw: f64 = modes
                .iter()
                .enumerate()
                .map(|(i, m)| m.participation * y[2 * i])
                .sum();
            let dzw: f64 = modes
                .iter()
                .enumerate()
                .map(|(i, m)| m.participation * y[2 * i + 1])
                .sum();
            close(o("z_wheel"), zw, "z_wheel");
            let (zt, dzt) = (y[l.track], y[l.track + 1]);
            let delta = zt + h - zw;
            close(o("delta"), delta, "delta");
            let normal = plant.contact().normal_force(delta, dzt + v * dh_dxi - dzw);
            close(o("N"), normal.force, "N");
            assert_eq!(o("contact_loss"), if normal.lost { 1.0 } else { 0.0 });
            // Creep: eps = -r dphi / v, s = eps0 + eps, T_c = -F(s, N),
            // T = T_c - T_c0 with T_c0 the pre-load's.
            let dphi: f64 = plant
                .torsional_modes()
                .iter()
                .enumerate()
                .map(|(j, m)| m.participation * y[l.torsion + 2 * j + 1])
                .sum();
            let eps = -plant.radius() * dphi / v;
            close(o("eps"), eps, "eps");
            let s = plant.steady_creepage() + eps;
            close(o("s"), s, "s");
            let creep = plant.creep().force(o("s"), o("N"));
            assert_eq!(o("T_c"), -creep.force);
            assert_eq!(o("T"), -creep.force + plant.preload_force());
            // The measures (MODEL.md section 8): w = -T eps, W = -T_c s.
            assert_eq!(o("w"), -o("T") * o("eps"));
            assert_eq!(o("W"), -o("T_c") * o("s"));
            let wear = plant.wear(t, &y);
            assert_eq!((wear.abrasion, wear.wear_number), (o("w"), o("W")));
            // The track's acceleration is the right-hand side's row of dz_t.
            let mut f = vec![0.0; plant.dim()];
            plant.rhs(t, &y, &mut f).unwrap();
            assert_eq!(o("ddz_t"), f[l.track + 1]);
            // The device: F_act = b(i) dz_t, i_des its law at (ddz_t, dz_t).
            match (seg.device, l.current) {
                (Some(d), Some(c)) => {
                    assert_eq!(o("i_act"), y[c]);
                    assert_eq!(o("F_act"), d.damping(y[c]).0 * dzt);
                    assert_eq!(o("i_des"), d.demand(o("ddz_t"), dzt, 0.0).current);
                }
                _ => {
                    assert_eq!((o("F_act"), o("i_act"), o("i_des")), (0.0, 0.0, 0.0));
                }
            }
        }
    }
}

/// The units follow the names: the states' by kind, every derived
/// output's as MODEL.md gives it.
#[test]
fn lumped_output_units_follow_the_names() {
    let mut spec = presets::extended();
    spec.install_device(0, DeviceSpec::estimate(ControllerSpec::External))
        .unwrap();
    let plant = Plant::new(&spec).unwrap();
    let unit = |name: &str| plant.output_units()[plant.output_index(name).unwrap()];
    let l = plant.layout();
    for (i, name) in plant.state_names().iter().enumerate() {
        let expected = if Some(i) == l.current {
            "A"
        } else if i >= l.torsion {
            ["rad", "rad/s"][(i - l.torsion) % 2]
        } else {
            ["m", "m/s"][i % 2]
        };
        assert_eq!(unit(name), expected, "{name}");
    }
    for (name, expected) in [
        ("T", "N"),
        ("eps", "-"),
        ("xi", "m"),
        ("dh", "m/s"),
        ("k_t", "N/m"),
        ("N", "N"),
        ("w", "N"),
        ("W", "J/m"),
        ("F_act", "N"),
        ("i_des", "A"),
        ("ddz_t", "m/s^2"),
        ("segment", "-"),
    ] {
        assert_eq!(unit(name), expected, "{name}");
    }
}

/// The flexible plant: the per-device blocks (`F_act[j]`, `i_des[j]`,
/// `ddz_s[j]`) carry their own device's values in the order the names
/// give, and the measures their definitions.
#[test]
fn flexible_outputs_equal_the_quantities_they_name() {
    let mut track = FlexibleTrackSpec::track_md();
    track.bays = 8;
    track.elements_per_bay = 4;
    let mut params = track.validate("track").unwrap();
    let devices: Vec<Device> = [-300.0, 200.0, -50.0]
        .into_iter()
        .map(|gain| {
            let spec = DeviceSpec::estimate(ControllerSpec::AccelerationFeedback { gain });
            Device::new(&spec, "device").unwrap()
        })
        .collect();
    params.devices = [3, 4, 5]
        .into_iter()
        .zip(&devices)
        .map(|(sleeper, device)| SleeperDevice {
            sleeper,
            device: *device,
        })
        .collect();
    let flexible = railwear_model::flexible::FlexibleTrack::new(&params).unwrap();
    let placement = WheelPlacement::central(&flexible);
    let plant =
        FlexiblePlant::new(&presets::paper(), &params, placement, MassModel::Lumped).unwrap();
    assert_eq!(plant.output_units().len(), plant.output_names().len());
    let mut y = plant.equilibrium().unwrap();
    for (i, v) in y.iter_mut().enumerate() {
        *v += 1e-6 * (1.3 * i as f64).sin();
    }
    for (j, s) in plant.device_sleepers().iter().enumerate() {
        y[plant.state_index(&format!("i_act[{s}]")).unwrap()] = 0.4 + 0.5 * j as f64;
        y[plant.state_index(&format!("dz_s[{s}]")).unwrap()] = [0.02, -0.01, 0.03][j];
    }
    let t = 0.004;
    let mut out = vec![0.0; plant.output_names().len()];
    plant.outputs(t, &y, &mut out).unwrap();
    let o = |name: &str| out[plant.output_index(name).expect(name)];
    let unit = |name: &str| plant.output_units()[plant.output_index(name).unwrap()];
    for (i, name) in plant.state_names().iter().enumerate() {
        assert_eq!(o(name), y[i], "state {name}");
    }
    assert_eq!(o("xi"), plant.speed() * t);
    assert_eq!(o("x_w"), plant.wheel_position(t));
    assert_eq!(o("w"), -o("T") * o("eps"));
    assert_eq!(o("W"), -o("T_c") * o("s"));
    let mut f = vec![0.0; plant.dim()];
    plant.rhs(t, &y, &mut f).unwrap();
    for (j, s) in plant.device_sleepers().iter().enumerate() {
        let z = plant.state_index(&format!("z_s[{s}]")).unwrap();
        let dz = plant.state_index(&format!("dz_s[{s}]")).unwrap();
        let i = y[plant.state_index(&format!("i_act[{s}]")).unwrap()];
        let d = &devices[j];
        assert_eq!(o(&format!("ddz_s[{s}]")), f[dz], "ddz_s[{s}]");
        assert_eq!(
            o(&format!("F_act[{s}]")),
            d.damping(i).0 * y[dz],
            "F_act[{s}]"
        );
        let demand = d.demand(f[dz], y[dz], 0.0).current;
        assert_eq!(o(&format!("i_des[{s}]")), demand, "i_des[{s}]");
        assert_eq!(unit(&plant.state_names()[z]), "m");
        assert_eq!(unit(&plant.state_names()[dz]), "m/s");
        assert_eq!(
            (unit(&format!("F_act[{s}]")), unit(&format!("i_des[{s}]"))),
            ("N", "A")
        );
    }
    assert_eq!((unit("theta[3]"), unit("dtheta[3]")), ("rad", "rad/s"));
    assert_eq!(
        (unit("w[3]"), unit("dw[3]"), unit("w_c")),
        ("m", "m/s", "m")
    );
}
