//! The full FE plant of the flexible track: static equilibrium, the
//! moving contact's interpolation, the sparse Jacobian against finite
//! differences, node crossings, and the moving constant load of TRACK.md 4.3.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // tests may panic
use proptest::prelude::*;
use railwear_model::flexible::{
    BeamSection, EndCondition, FlexiblePlant, FlexibleTrackParams, FlexibleTrackSpec, Foundation,
    MAX_DENSE_JACOBIAN_STATES, MassModel, SleeperDevice, WheelPlacement,
};
use railwear_model::{
    ControllerSpec, Device, DeviceSpec, IrregularitySpec, ModeSpec, NamedSignals, presets,
};
use railwear_ode::{Integrator, IntegratorCore, OdeSystem, Options};
use railwear_rk4::Rk4;

/// TRACK.md's track, shortened to `bays` bays of `ne` elements.
fn track(bays: usize, ne: usize) -> FlexibleTrackParams {
    let mut spec = FlexibleTrackSpec::track_md();
    spec.bays = bays;
    spec.elements_per_bay = ne;
    spec.validate("track").unwrap()
}

fn smooth_paper() -> railwear_model::ModelSpec {
    let mut spec = presets::paper();
    spec.irregularity = IrregularitySpec::None;
    spec
}

/// The same without the contact damper (see [`assert_static_residual_small`]).
fn undamped_contact(mut spec: railwear_model::ModelSpec) -> railwear_model::ModelSpec {
    spec.contact.damping = 0.0;
    spec
}

fn output(plant: &FlexiblePlant, t: f64, y: &[f64], name: &str) -> f64 {
    let mut out = vec![0.0; plant.output_names().len()];
    plant.outputs(t, y, &mut out).unwrap();
    out[plant.output_index(name).unwrap()]
}

/// The right-hand side at a static state is zero to 1e-9 of the
/// accelerations the static forces alone would give (the same state with
/// the track undeflected: the load's accelerations, per component, so
/// that the rotations' small inertia does not hide an error); round-off
/// of the sparse solve is ~1e-13 of them. The contact damper must be off
/// (`b_c = 0`): with the wheel moving, the static state has `dw_c/dt = v
/// w'(x_w) != 0` (on a Timoshenko rail the slope jumps under a point load
/// by the shear strain `N / (kappa G A)`, ~1e-4), so the damper pushes with
/// `b_c v w'` (~0.1 N at 15 m/s): physics, not an error of the equilibrium.
fn assert_static_residual_small(plant: &FlexiblePlant, y: &[f64]) {
    let n = plant.dim();
    let mut f = vec![0.0; n];
    plant.rhs(0.0, y, &mut f).unwrap();
    let mut unbalanced = y.to_vec();
    unbalanced[..plant.track_dofs()]
        .iter_mut()
        .for_each(|v| *v = 0.0);
    let mut g = vec![0.0; n];
    plant.rhs(0.0, &unbalanced, &mut g).unwrap();
    let worst = f.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let scale = g.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let at = f.iter().position(|v| v.abs() == worst).unwrap();
    assert!(
        worst < 1e-9 * scale,
        "max |f| = {worst} at {}, scale {scale}",
        plant.state_names()[at]
    );
}

/// A smooth rail with the wheel at the reference position is in
/// equilibrium with N = P (TRACK.md 1.4), here at a point inside an element
/// (0.37 of the way from its left node), where the deflection under the
/// wheel is the shape functions' interpolation and not a nodal value. The
/// static rail sags between the nodes by ~1e-3 of w_P there, so a contact
/// that used the nodal deflection would see delta ~ 1e-3 w_P ~ 1e-6 m and
/// N - P ~ k_c delta ~ 1 kN: the tolerance 1e-6 P on N - P and 1e-9 on the
/// scaled right-hand side is far below that (mutation: nodal w_c).
#[test]
fn wheel_at_reference_between_nodes_is_at_rest_with_n_equal_p() {
    let params = track(20, 10);
    let t = railwear_model::flexible::FlexibleTrack::new(&params).unwrap();
    let l = t.element().length();
    let x = t.central_midspan() + 0.37 * l;
    let placement = WheelPlacement {
        start: x,
        reference: x,
    };
    for mass in [MassModel::Lumped, MassModel::Consistent] {
        let plant = FlexiblePlant::new(&undamped_contact(smooth_paper()), &params, placement, mass)
            .unwrap();
        let y = plant.equilibrium().unwrap();
        let p = plant.load();
        let n = output(&plant, 0.0, &y, "N");
        assert!((n - p).abs() < 1e-6 * p, "N - P = {}", n - p);
        let w_c = output(&plant, 0.0, &y, "w_c");
        assert!((w_c - plant.reference_deflection()).abs() < 1e-12);
        // The interpolated deflection is not a nodal value: the nodes of
        // the element deflect less than the point under the load.
        let loc = t.element_at(x).unwrap();
        let left = y[t.dofs().deflection(loc.element).unwrap()];
        assert!((left - w_c).abs() > 1e-4 * w_c.abs(), "{left} {w_c}");
        assert_static_residual_small(&plant, &y);
    }
}

/// Away from the reference position (above a sleeper, where the rail is
/// stiffer) the equilibrium has N != P but is still at rest: the sparse
/// solve plus the scalar contact root give a zero right-hand side (1e-9 of
/// the acceleration scale P / m_r; round-off of a 10^3-state solve is 1e-12).
#[test]
fn equilibrium_above_a_sleeper_is_at_rest() {
    let params = track(20, 10);
    let t = railwear_model::flexible::FlexibleTrack::new(&params).unwrap();
    let placement = WheelPlacement {
        start: t.sleeper_position(10),
        reference: t.central_midspan(),
    };
    let mut spec = presets::extended();
    spec.irregularity = IrregularitySpec::None;
    let plant = FlexiblePlant::new(
        &undamped_contact(spec),
        &params,
        placement,
        MassModel::Lumped,
    )
    .unwrap();
    let y = plant.equilibrium().unwrap();
    let p = plant.load();
    let n = output(&plant, 0.0, &y, "N");
    // Stiffer above the sleeper: the rail sags less than w_P, so it
    // stands higher against the wheel and the contact is compressed more.
    assert!(n > p && n < 1.1 * p, "N = {n}, P = {p}");
    assert_static_residual_small(&plant, &y);
}

/// The node crossings are the stop times, the Jacobian pattern's key is
/// the element under the wheel and changes exactly there, and the dense
/// Jacobian is refused for TRACK.md's full 60-bay track.
#[test]
fn node_crossings_are_stop_times_and_pattern_keys() {
    let params = track(10, 4);
    let t = railwear_model::flexible::FlexibleTrack::new(&params).unwrap();
    let placement = WheelPlacement::central(&t);
    let plant = FlexiblePlant::new(&smooth_paper(), &params, placement, MassModel::Lumped).unwrap();
    let v = plant.speed();
    let l = t.element().length();
    let stops = plant.stop_times(0.0, 3.0 * l / v);
    assert_eq!(stops.len(), 3);
    for (k, s) in stops.iter().enumerate() {
        assert!((s - (k + 1) as f64 * l / v).abs() < 1e-12);
    }
    let e0 = plant.jacobian_pattern_key(0.0);
    assert_eq!(plant.jacobian_pattern_key(0.5 * stops[0]), e0);
    assert_eq!(plant.jacobian_pattern_key(stops[0]), e0 + 1);
    let p0 = plant.jacobian_pattern(0.0).unwrap();
    let p1 = plant.jacobian_pattern(stops[0]).unwrap();
    assert_ne!(p0, p1);
    // Sparse: a few entries per state, not n^2.
    assert!(p0.nnz() < 20 * plant.dim(), "nnz = {}", p0.nnz());

    let full = track(60, 10);
    let ft = railwear_model::flexible::FlexibleTrack::new(&full).unwrap();
    let big = FlexiblePlant::new(
        &smooth_paper(),
        &full,
        WheelPlacement::central(&ft),
        MassModel::Lumped,
    )
    .unwrap();
    assert!(big.dim() > MAX_DENSE_JACOBIAN_STATES);
    let y = big.equilibrium().unwrap();
    let err = big.jacobian(0.0, &y, &mut []).unwrap_err();
    assert!(err.to_string().contains("sparse"), "{err}");
    assert!(big.jacobian_pattern(0.0).is_some());
}

fn device_track() -> FlexibleTrackParams {
    let mut params = track(8, 4);
    let spec = DeviceSpec::estimate(ControllerSpec::AccelerationFeedback { gain: 300.0 });
    let device = Device::new(&spec, "device").unwrap();
    params.devices = [3, 4, 5]
        .into_iter()
        .map(|sleeper| SleeperDevice { sleeper, device })
        .collect();
    params
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// The analytic sparse Jacobian (wheelset, extended, creep, torsion,
    /// moving contact, three acceleration-feedback devices with currents
    /// inside their clamps) matches central differences. Tolerance: 1e-5
    /// of each column's scale plus 1e-6 of the entry, plus the central
    /// difference's round-off estimate, at either of two steps (1e-6 and
    /// 1e-4 of each state's scale).
    ///
    /// Old: one step, 1e-6 of the scale. A rail node's acceleration is the
    /// small difference of large terms (the contact force 6e5 N over a
    /// node mass), so at a 1e-8 m/s step round-off reached 4e-4 of the
    /// entry (`frac = 0.8985, seed = 318`, kept in the regressions file;
    /// steps of 1e-4 and 1e-5 m/s agree with the analytic entry to 1e-8).
    /// The 1e-4 step alone crosses the devices' current clamps in other
    /// cases (i_des at its limit), hence the two.
    #[test]
    fn sparse_jacobian_matches_finite_differences(
        frac in 0.05f64..0.95,
        seed in 0u64..1000,
    ) {
        let params = device_track();
        let t = railwear_model::flexible::FlexibleTrack::new(&params).unwrap();
        let l = t.element().length();
        let placement = WheelPlacement { start: t.central_midspan(), reference: t.central_midspan() };
        let mut spec = presets::extended();
        spec.irregularity = IrregularitySpec::None;
        let plant = FlexiblePlant::new(&spec, &params, placement, MassModel::Lumped).unwrap();
        let time = frac * l / plant.speed();
        let n = plant.dim();
        let mut y = plant.equilibrium().unwrap();
        // Perturb deterministically: displacements by ~10 um, velocities
        // by ~5 mm/s, currents into the middle of their range.
        let mut r = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut rnd = || { r = r.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); ((r >> 11) as f64 / (1u64 << 53) as f64) - 0.5 };
        let nt = plant.track_dofs();
        for k in 0..nt { y[k] += 2e-5 * rnd(); y[nt + k] += 1e-2 * rnd(); }
        for yk in &mut y[2 * nt..n] { *yk += 1e-3 * rnd(); }
        for s in plant.device_sleepers() {
            let i = plant.state_index(&format!("i_act[{s}]")).unwrap();
            y[i] = 0.3 + 0.4 * (rnd() + 0.5);
        }
        let pattern = plant.jacobian_pattern(time).unwrap();
        let mut values = vec![0.0; pattern.nnz()];
        plant.sparse_jacobian(time, &y, &mut values).unwrap();
        let mut jac = vec![0.0; n * n];
        pattern.scatter_dense(&values, &mut jac);
        let mut dense = vec![0.0; n * n];
        plant.jacobian(time, &y, &mut dense).unwrap();
        prop_assert_eq!(&jac, &dense);
        // Central differences at two steps, 1e-6 and 1e-4 of each state's
        // scale; an entry passes when either matches. The small step loses
        // to round-off where a rate is the difference of large terms, the
        // large one to truncation next to a clamp's kink; a wrong analytic
        // entry fails both.
        let differences = |c: usize, relative: f64| {
            let scale: f64 = if c < nt { 1e-5 } else if c < 2 * nt { 1e-2 } else { 1e-3 };
            let hstep = relative * scale.max(y[c].abs());
            let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
            let mut yp = y.clone();
            yp[c] += hstep;
            plant.rhs(time, &yp, &mut fp).unwrap();
            let mut ym = y.clone();
            ym[c] -= hstep;
            plant.rhs(time, &ym, &mut fm).unwrap();
            (0..n)
                .map(|row| {
                    let fd = (fp[row] - fm[row]) / (2.0 * hstep);
                    // Round-off of the central difference: ~1e-16 |f| / h.
                    let noise = 1e-14 * fp[row].abs().max(fm[row].abs()) / hstep;
                    (fd, noise)
                })
                .collect::<Vec<_>>()
        };
        for c in 0..n {
            let (small, large) = (differences(c, 1e-6), differences(c, 1e-4));
            let colmax = (0..n).map(|r| jac[r + c * n].abs()).fold(0.0, f64::max);
            for row in 0..n {
                let an = jac[row + c * n];
                let close = |(fd, noise): (f64, f64)| {
                    (fd - an).abs() <= 1e-5 * colmax + 1e-6 * an.abs() + noise + 1e-9
                };
                prop_assert!(close(small[row]) || close(large[row]),
                    "d f[{}]/d y[{}] ({} / {}): analytic {} fd {} (step 1e-6) {} (step 1e-4)",
                    row, c, plant.state_names()[row], plant.state_names()[c], an,
                    small[row].0, large[row].0);
            }
        }
    }
}

/// TRACK.md 4.3: the steady deflection under a constant load P moving at
/// v on an infinite Euler-Bernoulli beam on a damped Winkler foundation,
/// `w(0) = -(P / pi) int_0^inf Re 1 / (EI k^4 - m v^2 k^2 + k_f - i c v k) dk`
/// (the moving-frame Fourier solution), by Simpson's rule on `[0, 60]` 1/m
/// (the tail beyond is < P / (3 EI 60^3) ~ 2.4e-8 m / pi, 3e-5 relative).
fn moving_load_deflection(p: f64, ei: f64, m: f64, kf: f64, c: f64, v: f64) -> f64 {
    let f = |k: f64| {
        let re = ei * k.powi(4) - m * v * v * k * k + kf;
        let im = -c * v * k;
        re / (re * re + im * im)
    };
    let (a, b, steps) = (0.0, 60.0, 60_000);
    let h = (b - a) / steps as f64;
    let mut s = f(a) + f(b);
    for i in 1..steps {
        let x = a + i as f64 * h;
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(x);
    }
    let tail = 1.0 / (3.0 * ei * b.powi(3));
    -(p / std::f64::consts::PI) * (s * h / 3.0 + tail)
}

/// TRACK.md 4.3: a constant load at v = 0.5 v_cr (v_cr = 916.0 m/s) on the
/// 60E1 Euler-Bernoulli beam on k_f = 1e8 N/m^2 approaches
/// w_0 / sqrt(1 - (v/v_cr)^2) = 0.81229 mm. The "load" is a wheel of 1 kg
/// on a 1 kN/m spring, so that N stays within ~1e-5 of P (its spring
/// changes N by 1 kN/m x the ~0.1 mm change of deflection). Foundation
/// damping c_f = 0.1 of critical (2 zeta sqrt(k_f m_r)) lets the start
/// transient (the 205 Hz cut-off ringing) decay by e^-4.5 over the 15 m
/// run; the reference is the damped closed form above, which is itself
/// checked to reduce to 0.81229 mm without damping. Mesh: elements of 0.1 m
/// (beta l = 0.14, deflection error ~(beta l)^4 = 4e-4), lumped mass,
/// 26 m of rail with the run 5 m from each end (e^(-beta 5) = 1e-3).
/// Tolerance 0.5 % on the mean deflection under the load over the last
/// 2 ms (the leftover transient is ~0.1 % and the mesh ~0.05 %; measured
/// 0.07 %: 0.80772 mm against the damped closed form's 0.80826 mm).
/// Catches a wrong convective term `v dN/dx q_e` (it changes N by b_c v
/// w' and the steady shape), a wrong consistent load or mass.
#[test]
fn moving_load_approaches_the_closed_form_below_critical_speed() {
    let rail = BeamSection::from_material(210e9, 81e9, 0.4, 7850.0, 3038.3e-8, 76.70e-4);
    let section = rail.shear_rigid().without_rotary_inertia();
    let (ei, m, kf) = (section.bending_stiffness, section.mass_per_length, 1e8);
    let zeta = 0.1;
    let cf = 2.0 * zeta * (kf * m).sqrt();
    let v_cr = (4.0 * kf * ei / (m * m)).powf(0.25);
    assert!((v_cr - 916.0).abs() < 0.5, "v_cr = {v_cr}");
    let v = 0.5 * v_cr;
    let p = 100e3;
    let undamped = moving_load_deflection(p, ei, m, kf, 0.0, v);
    assert!((undamped / -0.81229e-3 - 1.0).abs() < 1e-4, "{undamped}");
    let reference = moving_load_deflection(p, ei, m, kf, cf, v);

    let params = FlexibleTrackParams {
        section,
        rail_loss_factor: 0.0,
        rail_damping: 0.0,
        bays: 52,
        elements_per_bay: 5,
        sleeper_spacing: 0.5,
        ends: EndCondition::Clamped,
        support: None,
        foundation: Some(Foundation {
            modulus: kf,
            damping: cf,
            loss_factor: 0.0,
        }),
        devices: Vec::new(),
    };
    let mut spec = smooth_paper();
    spec.speed = v;
    spec.wheelset.load = p;
    spec.wheelset.vertical = vec![ModeSpec::from_coefficients("w", 1.0, 1e3, 10.0)];
    let placement = WheelPlacement {
        start: 5.0,
        reference: 5.0,
    };
    let plant = FlexiblePlant::new(&spec, &params, placement, MassModel::Lumped).unwrap();
    let y0 = plant.equilibrium().unwrap();
    let t_end = 15.0 / v;
    let mut rk = Rk4::new(Options::default().with_fixed_step(2e-6));
    rk.set_stop_times(&plant.stop_times(0.0, t_end)).unwrap();
    rk.init(&plant, 0.0, &y0).unwrap();
    let t_avg = t_end - 2e-3;
    rk.advance_to(&plant, t_avg).unwrap();
    let (mut sum, mut count) = (0.0, 0);
    let mut n_min = f64::INFINITY;
    let mut n_max = f64::NEG_INFINITY;
    while rk.time() < t_end {
        rk.step(&plant, t_end).unwrap();
        let y = rk.state().to_vec();
        sum += output(&plant, rk.time(), &y, "w_c");
        let n = output(&plant, rk.time(), &y, "N");
        n_min = n_min.min(n);
        n_max = n_max.max(n);
        count += 1;
    }
    let mean = sum / count as f64;
    assert!(
        (mean / reference - 1.0).abs() < 5e-3,
        "w_c = {mean} m, closed form {reference} m (undamped {undamped} m)"
    );
    // The load stays nearly constant: N within 1 % of P (the 1 kg wheel
    // on the contact spring rings at ~5 kHz where the wheel crosses nodes;
    // measured +-0.3 %).
    assert!(
        (n_min / p - 1.0).abs() < 1e-2 && (n_max / p - 1.0).abs() < 1e-2,
        "N in [{n_min}, {n_max}], mean w_c {mean}, ref {reference}"
    );
}
