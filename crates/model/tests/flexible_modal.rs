//! The modal formulation of the flexible track (TRACK.md 1.6): the modes
//! are mass-orthonormal eigenvectors of the FE matrices, a full modal basis
//! is the FE plant in other coordinates, a truncated one converges to it
//! as the cut-off rises, the static start is at rest, energy balances, and
//! a bad cut-off is refused by name.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
// tests may panic
// The dense matrix loops index several arrays with one position, as the formulas do.
#![allow(clippy::needless_range_loop)]
use railwear_dopri5::Dopri5;
use railwear_model::flexible::{
    FlexiblePlant, FlexibleTrack, FlexibleTrackParams, FlexibleTrackSpec, FormulationSpec,
    MassModel, ModalBasis, SleeperDevice, WheelPlacement,
};
use railwear_model::{
    ControlInput, ControlLaw, ControllerSpec, CurrentDemand, Device, DeviceSpec, ModelSpec,
    NamedSignals, presets,
};
use railwear_ode::{AbsTol, Integrator, IntegratorCore, OdeSystem, Options, solve};
use std::sync::Arc;

/// TRACK.md's track, shortened to `bays` bays of `ne` elements.
fn track(bays: usize, ne: usize) -> FlexibleTrackParams {
    let mut spec = FlexibleTrackSpec::track_md();
    spec.bays = bays;
    spec.elements_per_bay = ne;
    spec.validate("track").unwrap()
}

/// The same with acceleration-feedback devices under the three central sleepers.
fn with_devices(mut params: FlexibleTrackParams) -> FlexibleTrackParams {
    let spec = DeviceSpec::estimate(ControllerSpec::AccelerationFeedback { gain: 300.0 });
    let device = Device::new(&spec, "device").unwrap();
    let c = params.bays / 2;
    params.devices = [c - 1, c, c + 1]
        .into_iter()
        .map(|sleeper| SleeperDevice { sleeper, device })
        .collect();
    params
}

fn centred(params: &FlexibleTrackParams) -> WheelPlacement {
    WheelPlacement::central(&FlexibleTrack::new(params).unwrap())
}

/// Dense `A` of a matrix given by its values in the track's pattern.
fn dense(track: &FlexibleTrack, values: &[f64]) -> Vec<Vec<f64>> {
    let n = track.dofs().len();
    let mut a = vec![vec![0.0; n]; n];
    let p = track.pattern();
    for c in 0..n {
        for k in p.col_starts()[c]..p.col_starts()[c + 1] {
            a[p.row_indices()[k]][c] = values[k];
        }
    }
    a
}

/// `Phi^T A Phi` for the basis' shapes.
fn project(basis: &ModalBasis, a: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let (n, m) = (basis.dof_count(), basis.mode_count());
    let mut out = vec![vec![0.0; m]; m];
    for i in 0..n {
        for j in 0..n {
            if a[i][j] != 0.0 {
                let (ri, rj) = (basis.shape_row(i), basis.shape_row(j));
                for p in 0..m {
                    for q in 0..m {
                        out[p][q] += ri[p] * a[i][j] * rj[q];
                    }
                }
            }
        }
    }
    out
}

/// The shapes are the generalised eigenvectors of `(K, M)`, mass-normalised:
/// `Phi^T M Phi = I`, `Phi^T K Phi = diag(omega^2)`, `Phi^T C Phi = D`,
/// for both mass models. Tolerance 1e-9 (relative to 1 and to `omega_max^2`):
/// a dense symmetric decomposition of a ~100-DOF matrix is accurate to
/// ~1e-13 of its norm; a shape scaled by the wrong mass, a missed
/// back-substitution `L^-T` or an unsymmetric `A` give O(1) errors.
#[test]
fn modes_are_mass_orthonormal_eigenvectors() {
    let params = track(8, 4);
    let t = FlexibleTrack::new(&params).unwrap();
    let n = t.dofs().len();
    let m_dense = dense(&t, t.mass());
    let k_dense = dense(&t, &t.stiffness());
    let c_dense = dense(&t, &t.damping());
    let lumped: Vec<f64> = (0..n)
        .map(|i| m_dense[i].iter().sum::<f64>().abs() + 1.0)
        .collect();
    for mass in [None, Some(&lumped[..])] {
        let basis = ModalBasis::new(&t, mass, 1e9).unwrap();
        assert_eq!(
            basis.mode_count(),
            n,
            "an infinite cut-off keeps every mode"
        );
        let m_used: Vec<Vec<f64>> = match mass {
            None => m_dense.clone(),
            Some(d) => (0..n)
                .map(|i| (0..n).map(|j| if i == j { d[i] } else { 0.0 }).collect())
                .collect(),
        };
        let mm = project(&basis, &m_used);
        let kk = project(&basis, &k_dense);
        let cc = project(&basis, &c_dense);
        let w2 = basis.omega_squared();
        let top = w2[n - 1];
        for p in 0..n {
            for q in 0..n {
                let eye = if p == q { 1.0 } else { 0.0 };
                assert!((mm[p][q] - eye).abs() < 1e-9, "M[{p}][{q}] = {}", mm[p][q]);
                let lam = if p == q { w2[p] } else { 0.0 };
                assert!((kk[p][q] - lam).abs() < 1e-9 * top, "K[{p}][{q}]");
                let d = basis.damping()[p * n + q];
                assert!((cc[p][q] - d).abs() < 1e-9 * (1.0 + d.abs()), "D[{p}][{q}]");
            }
        }
        assert!(basis.frequencies().windows(2).all(|w| w[0] <= w[1]));
    }
}

/// Runs `plant` from its equilibrium with Dormand-Prince at `rtol` and
/// records the normal force `N` \[N\] and the rail deflection under the
/// wheel `w_c` \[m\] every 20 us for `duration` seconds.
fn run(plant: &FlexiblePlant, duration: f64, rtol: f64) -> (Vec<f64>, Vec<f64>) {
    run_from(plant, &plant.equilibrium().unwrap(), duration, rtol)
}

/// [`run`] from the state `y0` instead of the equilibrium.
fn run_from(plant: &FlexiblePlant, y0: &[f64], duration: f64, rtol: f64) -> (Vec<f64>, Vec<f64>) {
    let times: Vec<f64> = (0..=(duration / 2e-5).round() as usize)
        .map(|k| k as f64 * 2e-5)
        .collect();
    let scales = plant.state_scales();
    let atol: Vec<f64> = scales.iter().map(|s| rtol * s).collect();
    let mut integrator = Dopri5::new(
        Options::default()
            .with_rtol(rtol)
            .with_atol(AbsTol::PerComponent(atol)),
    );
    integrator
        .set_stop_times(&plant.stop_times(0.0, duration))
        .unwrap();
    integrator.init(plant, 0.0, y0).unwrap();
    let (ix_n, ix_w) = (
        plant.output_index("N").unwrap(),
        plant.output_index("w_c").unwrap(),
    );
    let mut out = vec![0.0; plant.output_names().len()];
    let (mut n, mut w) = (Vec::new(), Vec::new());
    solve(&mut integrator, plant, &times, |t, y| {
        plant.outputs(t, y, &mut out).unwrap();
        n.push(out[ix_n]);
        w.push(out[ix_w]);
        Ok::<(), railwear_ode::OdeError>(())
    })
    .unwrap();
    (n, w)
}

fn extended() -> ModelSpec {
    presets::extended()
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The built-in acceleration feedback (the devices' own law and gain) with
/// a sensor dead band: a sleeper acceleration below `band` \[m/s^2\] reads
/// as zero, so a sleeper at rest asks for no current whatever the
/// round-off in its signals (see
/// [`acceleration_feedback_at_rest_is_decided_by_round_off`]).
#[derive(Debug)]
struct SensorDeadBand {
    band: f64,
}

impl ControlLaw for SensorDeadBand {
    fn demand(&self, input: &ControlInput) -> CurrentDemand {
        let a = input.track_acceleration;
        let a = if a.abs() < self.band { 0.0 } else { a };
        input.device.demand(a, input.track_velocity, 0.0)
    }
}

/// With every mode kept the modal plant is the FE plant in other
/// coordinates: the same run (extended wheelset, DB irregularity, 10 ms)
/// gives the same normal force and rail deflection, with three
/// acceleration-feedback devices on the consistent mass, without devices
/// on the lumped one, and with the devices on the lumped one when their
/// sensor has a dead band of 1e-6 m/s^2 (the sleepers' accelerations in
/// the run are ~1 m/s^2). Both integrated by Dormand-Prince at rtol 1e-9;
/// the FE run with the same mass model is the reference. Measured:
/// consistent with devices max |dN| = 8.1e-4 N, |dw_c| = 3.6e-12 m;
/// lumped without devices 1.9e-3 N, 2.0e-12 m; lumped with the
/// dead-banded devices 1.9e-3 N, 1.4e-11 m. Tolerance 1e-5 P on N (0.5 N)
/// and 1e-6 of |w_P| on w_c (5.7e-10 m); a wrong modal force (a sign, a
/// missing device term, the sensor not projected) is percents of N.
/// Lumped mass with the devices' law as it is (no dead band) differs by
/// 1.4e-8 m in w_c (0.36 N in N): not a formulation error but the law's
/// demand at rest, decided by round-off; pinned by
/// [`acceleration_feedback_at_rest_is_decided_by_round_off`].
#[test]
fn full_modal_basis_reproduces_the_fe_plant() {
    let dead_band: Arc<dyn ControlLaw> = Arc::new(SensorDeadBand { band: 1e-6 });
    for (mass, params, law) in [
        (MassModel::Consistent, with_devices(track(10, 4)), None),
        (MassModel::Lumped, track(10, 4), None),
        (
            MassModel::Lumped,
            with_devices(track(10, 4)),
            Some(dead_band),
        ),
    ] {
        let placement = centred(&params);
        let mut fe = FlexiblePlant::new(&extended(), &params, placement, mass).unwrap();
        let mut modal = FlexiblePlant::modal(&extended(), &params, placement, mass, 1e9).unwrap();
        let devices = fe.device_sleepers().len();
        fe.set_control_law(law.clone());
        modal.set_control_law(law);
        assert_eq!(modal.track_coordinates(), fe.track_dofs());
        assert!(
            (modal.reference_deflection() - fe.reference_deflection()).abs()
                < 1e-9 * fe.reference_deflection().abs()
        );
        let (n_fe, w_fe) = run(&fe, 0.01, 1e-9);
        let (n_modal, w_modal) = run(&modal, 0.01, 1e-9);
        let (dn, dw) = (max_abs_diff(&n_fe, &n_modal), max_abs_diff(&w_fe, &w_modal));
        let swing = n_fe
            .iter()
            .fold(0.0_f64, |a, v| a.max((v - fe.load()).abs()));
        eprintln!(
            "{mass:?}, {devices} devices: max |dN| = {dn:e} N of a swing {swing:e} N, \
             max |dw_c| = {dw:e} m"
        );
        assert!(swing > 1e3, "the run is excited ({swing} N)");
        assert!(dn < 1e-5 * fe.load(), "{mass:?}: max |dN| = {dn} N");
        assert!(
            dw < 1e-6 * fe.reference_deflection().abs(),
            "{mass:?}: {dw} m"
        );
    }
}

/// Why the lumped mass with acceleration-feedback devices is not asserted
/// in [`full_modal_basis_reproduces_the_fe_plant`] without a dead band:
/// the law's demand (MODEL.md 6) depends on the ratio `k ddz / dz` only,
/// so a sleeper at rest, whose acceleration and velocity are round-off
/// (1e-13 m/s^2 and 1e-18 m/s), asks for the full current or none by the
/// signs of that round-off. With the lumped (diagonal) mass the wheel's
/// disturbance reaches a sleeper one band of `K` per stage, so the device
/// sleepers sit at rest for the first ~40 us: there the FE plant's signals
/// are exact zeros or the front's tail, the modal plant's the round-off
/// of its mode sums, and one of its devices held 2 A for 30 us where the
/// FE one asked for none (i_act 2.5e-2 A apart at 0.5 ms, decaying with
/// tau). With the consistent mass `M^-1` is dense: every sleeper moves
/// from the first step (dz_s 3e-11 m/s at 10 us) and both plants read
/// the same signal. Measured (10 ms, rtol 1e-9, max |dw_c|): the lumped
/// FE plant against itself with its initial track state scaled by
/// 1 + 1e-12: 5.3e-9 m (consistent: 3.2e-12 m; lumped with a 1e-6 m/s^2
/// sensor dead band: 7.4e-12 m), against itself at rtol
/// 1e-11: 1.8e-11 m; the modal plant against it 1.4e-8 m. So the
/// difference is the problem's own sensitivity to round-off at rest, not a
/// formulation error (at the same state the two plants' sleeper
/// accelerations agree to 1.5e-10 relative); the sensitivity of the
/// result is ~1e-5 of |w_P| for any change of round-off, e.g. a reordered
/// sum.
#[test]
fn acceleration_feedback_at_rest_is_decided_by_round_off() {
    // The demand at round-off-sized signals is full scale, or none.
    let device = Device::new(
        &DeviceSpec::estimate(ControllerSpec::AccelerationFeedback { gain: 300.0 }),
        "device",
    )
    .unwrap();
    assert_eq!(device.demand(1e-13, 1e-18, 0.0).current, device.current_max);
    assert_eq!(device.demand(-1e-13, 1e-18, 0.0).current, 0.0);
    let params = with_devices(track(10, 4));
    let placement = centred(&params);
    let scaled = |plant: &FlexiblePlant| {
        let mut y = plant.equilibrium().unwrap();
        y[..plant.track_dofs()]
            .iter_mut()
            .for_each(|v| *v *= 1.0 + 1e-12);
        y
    };
    let sensitivity = |mass, law: Option<Arc<dyn ControlLaw>>| {
        let mut fe = FlexiblePlant::new(&extended(), &params, placement, mass).unwrap();
        fe.set_control_law(law);
        let (_, w) = run(&fe, 0.01, 1e-9);
        let (_, w_scaled) = run_from(&fe, &scaled(&fe), 0.01, 1e-9);
        max_abs_diff(&w, &w_scaled)
    };
    let w_p = track_w_p(&params, placement);
    let lumped = sensitivity(MassModel::Lumped, None);
    let consistent = sensitivity(MassModel::Consistent, None);
    let dead_band = sensitivity(
        MassModel::Lumped,
        Some(Arc::new(SensorDeadBand { band: 1e-6 })),
    );
    let fe = FlexiblePlant::new(&extended(), &params, placement, MassModel::Lumped).unwrap();
    let modal =
        FlexiblePlant::modal(&extended(), &params, placement, MassModel::Lumped, 1e9).unwrap();
    let (_, w_fe) = run(&fe, 0.01, 1e-9);
    let (_, w_modal) = run(&modal, 0.01, 1e-9);
    let apart = max_abs_diff(&w_fe, &w_modal);
    eprintln!(
        "1e-12 perturbation: lumped {lumped:e} m, consistent {consistent:e} m, lumped with a \
         dead band {dead_band:e} m; modal against FE (lumped) {apart:e} m; |w_P| {w_p:e} m"
    );
    // A 1e-12 change of the state moves the lumped run by ~1e-5 of w_P...
    assert!(lumped > 1e-6 * w_p, "{lumped} m");
    // ...as much as the modal plant is apart from the FE one (within 10x)...
    assert!(
        apart > 1e-6 * w_p && apart < 10.0 * lumped,
        "{apart} m, {lumped} m"
    );
    // ...and by round-off where no sensor sits at rest on a 0/0.
    assert!(consistent < 1e-7 * w_p, "{consistent} m");
    assert!(dead_band < 1e-7 * w_p, "{dead_band} m");
}

/// `|w_P|` \[m\], the static deflection under the wheel's load.
fn track_w_p(params: &FlexibleTrackParams, placement: WheelPlacement) -> f64 {
    FlexiblePlant::new(&extended(), params, placement, MassModel::Lumped)
        .unwrap()
        .reference_deflection()
        .abs()
}

/// A truncated basis converges to the FE plant (consistent mass) as the
/// cut-off rises, on a 16-bay track of 10 elements per bay (TRACK.md's
/// mesh), 0.02 s at 15 m/s with the DB irregularity: the largest
/// difference of N over the run falls with every doubling of f_cut.
/// Measured (max |dN| over the run, share of the dynamic swing 1750 N):
/// 1 kHz 29 modes 348 N (19.9 %), 2 kHz 38 modes 77 N (4.4 %), 4 kHz 56
/// modes 26 N (1.5 %), 8 kHz 108 modes 18 N (1.0 %), 16 kHz 194 modes 8.1
/// N (0.46 %). Without the static correction the same runs give 52, 44,
/// 36, 26, 9.7 %. Assertions: the monotone fall, and 4 kHz (TRACK.md's
/// default range) within 3 % of the swing, 16 kHz within 1 %.
#[test]
fn truncated_modal_basis_converges_to_the_fe_plant() {
    let params = track(16, 10);
    let placement = centred(&params);
    let mass = MassModel::Consistent;
    let fe = FlexiblePlant::new(&extended(), &params, placement, mass).unwrap();
    let duration = 0.02;
    let (n_fe, _) = run(&fe, duration, 1e-8);
    let swing = n_fe
        .iter()
        .fold(0.0_f64, |a, v| a.max((v - fe.load()).abs()));
    let mut last = f64::INFINITY;
    let mut at_4k = f64::NAN;
    for cutoff in [1000.0, 2000.0, 4000.0, 8000.0, 16000.0] {
        let modal = FlexiblePlant::modal(&extended(), &params, placement, mass, cutoff).unwrap();
        let (n_modal, _) = run(&modal, duration, 1e-8);
        let dn = max_abs_diff(&n_fe, &n_modal);
        eprintln!(
            "f_cut {cutoff} Hz: {} modes, max |dN| = {dn:e} N ({:.3} % of the swing {swing:e} N)",
            modal.track_coordinates(),
            100.0 * dn / swing
        );
        assert!(
            dn < last,
            "f_cut {cutoff} Hz: {dn} N did not fall below {last} N"
        );
        if cutoff == 4000.0 {
            at_4k = dn;
        }
        last = dn;
    }
    assert!(at_4k < 0.03 * swing, "4 kHz: {at_4k} N of {swing} N");
    assert!(last < 0.01 * swing, "16 kHz: {last} N of {swing} N");
}

/// The modal plant's static start is at rest: a smooth rail with the wheel
/// at the reference (mid-span) gives N = P and a right-hand side that is
/// zero to round-off of the modal sums (1e-9 of the modal accelerations of
/// the load alone), for a cut-off that truncates (4 kHz). With the static
/// correction the deflection under a static load is the FE one exactly, so
/// `w_P` equals the FE plant's to round-off (1e-9 relative; measured 2e-14);
/// the modes alone miss 0.84 % of it at 4 kHz (mutation: no correction,
/// which also fails the convergence test above by a factor of 20).
#[test]
fn truncated_modal_plant_starts_at_rest() {
    let params = track(12, 10);
    let placement = centred(&params);
    let mut spec = presets::paper();
    spec.irregularity = railwear_model::IrregularitySpec::None;
    spec.contact.damping = 0.0;
    let plant =
        FlexiblePlant::modal(&spec, &params, placement, MassModel::Consistent, 4000.0).unwrap();
    let y = plant.equilibrium().unwrap();
    let mut out = vec![0.0; plant.output_names().len()];
    plant.outputs(0.0, &y, &mut out).unwrap();
    let n = out[plant.output_index("N").unwrap()];
    assert!(
        (n - plant.load()).abs() < 1e-6 * plant.load(),
        "N - P = {}",
        n - plant.load()
    );
    let dim = plant.dim();
    let mut f = vec![0.0; dim];
    plant.rhs(0.0, &y, &mut f).unwrap();
    let mut unloaded = y.clone();
    unloaded[..plant.track_coordinates()]
        .iter_mut()
        .for_each(|v| *v = 0.0);
    let mut g = vec![0.0; dim];
    plant.rhs(0.0, &unloaded, &mut g).unwrap();
    let worst = f.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let scale = g.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    assert!(worst < 1e-9 * scale, "max |f| = {worst}, scale {scale}");
    let fe = FlexiblePlant::new(&spec, &params, placement, MassModel::Consistent).unwrap();
    let difference = (plant.reference_deflection() - fe.reference_deflection()).abs();
    assert!(
        difference < 1e-9 * fe.reference_deflection().abs(),
        "{difference} m"
    );
}

/// The modal formulation's energy terms balance over a run with devices:
/// the contact work equals the change of modal kinetic and strain energy
/// plus the projected damping's and the devices' dissipation. Tolerance
/// 1e-5 of the contact work's magnitude, as for the FE plant
/// (`crates/sim/tests/flexible.rs`): rtol 1e-10 and Simpson's rule on 5 us
/// samples of a 4 kHz-truncated system (omega h = 0.13, (omega h)^4 / 180
/// = 1.6e-6 for the top mode, which carries little of the power).
#[test]
fn modal_energy_balances_the_contact_work() {
    let params = with_devices(track(12, 10));
    let placement = centred(&params);
    let plant = FlexiblePlant::modal(
        &extended(),
        &params,
        placement,
        MassModel::Consistent,
        4000.0,
    )
    .unwrap();
    let h = 5e-6;
    let steps = 2000;
    let times: Vec<f64> = (0..=steps).map(|k| k as f64 * h).collect();
    let mut integrator = Dopri5::new(Options::default().with_tolerances(1e-10, 1e-18));
    integrator
        .set_stop_times(&plant.stop_times(0.0, times[steps]))
        .unwrap();
    integrator
        .init(&plant, 0.0, &plant.equilibrium().unwrap())
        .unwrap();
    let mut powers = Vec::new();
    solve(&mut integrator, &plant, &times, |t, y| {
        powers.push(plant.track_power(t, y).unwrap());
        Ok::<(), railwear_ode::OdeError>(())
    })
    .unwrap();
    let simpson = |f: &[f64]| {
        let n = f.len() - 1;
        let mut s = f[0] + f[n];
        for (i, v) in f.iter().enumerate().take(n).skip(1) {
            s += if i % 2 == 1 { 4.0 * v } else { 2.0 * v };
        }
        s * h / 3.0
    };
    let series = |g: fn(&railwear_model::flexible::TrackPower) -> f64| {
        powers.iter().map(g).collect::<Vec<f64>>()
    };
    let contact = simpson(&series(|p| p.contact));
    let scale = simpson(&series(|p| p.contact.abs()));
    let dissipated = simpson(&series(|p| p.dissipation));
    let devices = simpson(&series(|p| p.devices));
    let energy = |p: &railwear_model::flexible::TrackPower| p.kinetic + p.strain;
    let d_energy = energy(&powers[steps]) - energy(&powers[0]);
    let residual = contact - d_energy - dissipated - devices;
    eprintln!(
        "contact {contact:e} J, dE {d_energy:e} J, dissipated {dissipated:e} J, devices {devices:e} J, residual {residual:e} J"
    );
    assert!(dissipated > 0.0 && devices > 1e-3 * scale);
    assert!(residual.abs() < 1e-5 * scale, "{residual} J of {scale} J");
}

/// A cut-off below the lowest mode, or not a number, is refused by name;
/// in a scenario the range is checked with the scenario's key.
#[test]
fn bad_cutoffs_are_refused_by_name() {
    let params = track(8, 4);
    let placement = centred(&params);
    for cutoff in [f64::NAN, -1.0, 1.0] {
        let e = FlexiblePlant::modal(
            &extended(),
            &params,
            placement,
            MassModel::Consistent,
            cutoff,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("formulation.cutoff"), "{e}");
    }
    let e = FormulationSpec::Modal { cutoff: 60.0 }
        .validate("model.track.flexible.formulation")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("model.track.flexible.formulation.cutoff") && e.contains("[100, 50000]"),
        "{e}"
    );
    let spec: FlexibleTrackSpec = toml::from_str(
        &toml::to_string(&FlexibleTrackSpec::track_md())
            .unwrap()
            .replace(
                "bays = 60",
                "bays = 60\nformulation = { kind = \"modal\", cutoff = 3000.0 }",
            ),
    )
    .unwrap();
    assert_eq!(spec.formulation, FormulationSpec::Modal { cutoff: 3000.0 });
}

/// The modal plant has no analytic Jacobian (implicit integrators
/// difference it), names its states `eta[k]`/`deta[k]`, and maps them
/// back to nodal displacements.
#[test]
fn modal_states_map_back_to_the_nodes() {
    let params = track(8, 4);
    let placement = centred(&params);
    let plant =
        FlexiblePlant::modal(&extended(), &params, placement, MassModel::Consistent, 1e9).unwrap();
    let fe = FlexiblePlant::new(&extended(), &params, placement, MassModel::Consistent).unwrap();
    assert!(!plant.has_jacobian() && plant.jacobian_pattern(0.0).is_none());
    assert_eq!(plant.state_names()[0], "eta[0]");
    let m = plant.track_coordinates();
    assert_eq!(plant.state_names()[m], "deta[0]");
    // The full basis' static state is the FE one's, node by node.
    let q_modal = plant
        .track_displacements(&plant.equilibrium().unwrap())
        .unwrap();
    let q_fe = fe.track_displacements(&fe.equilibrium().unwrap()).unwrap();
    let top = q_fe.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    assert!(max_abs_diff(&q_modal, &q_fe) < 1e-9 * top);
}
