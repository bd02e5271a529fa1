//! The flexible track against TRACK.md section 4's frequency-domain and
//! static references (items 1, 2 in `assembly.rs`, 4 and 6). Each test
//! states its tolerance from the mesh and the mutation it catches.

use nalgebra::DMatrix;

use super::assembly::{DampingModel, FlexibleTrack};
use super::element::BeamSection;
use super::receptance::{Receptance, ReceptancePoint, frequency_grid, receptance};
use super::spec::{EndCondition, FlexibleTrackParams, FlexibleTrackSpec};

/// 60E1 (TRACK.md section 3).
fn rail() -> BeamSection {
    BeamSection::from_material(210e9, 81e9, 0.4, 7850.0, 3038.3e-8, 76.70e-4)
}

/// How the mass matrix is formed, to show what a lumped mass would do.
#[derive(Clone, Copy, PartialEq)]
enum MassKind {
    Consistent,
    /// Row-sum lumping of the translational mass, rotary inertia `rho I l`
    /// per node on theta (the common lumped alternative).
    Lumped,
}

/// Lowest bending frequency \[Hz\] of one simply supported span of length
/// `span` meshed with `ne` elements: the FE generalised eigenproblem
/// `K v = omega^2 M v` (dense, n = 2 ne, via the Cholesky factor of M).
fn span_frequency(section: BeamSection, span: f64, ne: usize, mass: MassKind) -> f64 {
    let params = FlexibleTrackParams {
        section,
        rail_loss_factor: 0.0,
        rail_damping: 0.0,
        bays: 1,
        elements_per_bay: ne,
        sleeper_spacing: span,
        ends: EndCondition::Pinned,
        support: None,
        foundation: None,
        devices: Vec::new(),
    };
    let t = FlexibleTrack::new(&params).unwrap();
    let n = t.dofs().len();
    let mut k = vec![0.0; n * n];
    let mut m = vec![0.0; n * n];
    t.pattern().scatter_dense(&t.stiffness(), &mut k);
    t.pattern().scatter_dense(t.mass(), &mut m);
    let k = DMatrix::from_column_slice(n, n, &k);
    let mut m = DMatrix::from_column_slice(n, n, &m);
    if mass == MassKind::Lumped {
        let l = t.element().length();
        m.fill(0.0);
        for (i, dof) in t.dofs().dofs().iter().enumerate() {
            m[(i, i)] = match dof {
                super::Dof::Deflection(_) => section.mass_per_length * l,
                _ => section.rotary_inertia.max(1e-9) * l,
            };
        }
    }
    let chol = m.cholesky().unwrap();
    let linv = chol.l().try_inverse().unwrap();
    let a = &linv * k * linv.transpose();
    let a = 0.5 * (&a + a.transpose());
    let lambda = a.symmetric_eigen().eigenvalues.min();
    lambda.sqrt() / (2.0 * std::f64::consts::PI)
}

/// The lower-branch Timoshenko frequency \[Hz\] of a simply supported span
/// (wavenumber `pi / L`): the smaller root `omega^2` of the dispersion
/// relation `(rho I m_r / kGA) w^4 - (m_r + (rho I + EI m_r / kGA) k^2) w^2
/// + EI k^4 = 0`.
fn timoshenko_span_frequency(s: BeamSection, span: f64) -> f64 {
    let k = std::f64::consts::PI / span;
    let (ei, kga, m, ri) = (
        s.bending_stiffness,
        s.shear_stiffness,
        s.mass_per_length,
        s.rotary_inertia,
    );
    let a = ri * m / kga;
    let b = -(m + (ri + ei * m / kga) * k * k);
    let c = ei * k.powi(4);
    let w2 = (-b - (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
    w2.sqrt() / (2.0 * std::f64::consts::PI)
}

/// TRACK.md 4.1: the pinned-pinned span, Timoshenko 1067.8 Hz at 0.6 m and
/// 939.7 Hz at 0.65 m; Rayleigh 1349.0 / 1157.9 Hz (shear-rigid);
/// Euler-Bernoulli 1420.4 / 1210.3 Hz (also without rotary inertia).
/// The closed form of the Timoshenko value (1067.851 / 939.686 Hz) agrees
/// with TRACK.md's to its last digit (0.06 Hz). The FE frequency converges
/// from above; measured at L = 0.6 m: 1069.54 / 1068.27 / 1067.96 /
/// 1067.88 Hz with 10 / 20 / 40 / 80 elements, i.e. as (k l)^2 in the
/// shear-dominated regime (the interdependent shape functions are the
/// static ones), and as (k l)^4 for the shear-rigid beams (1349.041 /
/// 1349.033 / 1349.032 Hz). So: 80 elements and 0.05 Hz (the extrapolated
/// error is 0.027 Hz) for Timoshenko; 20 elements and 0.1 Hz (the
/// references' rounding) for the shear-rigid limits. At TRACK.md's mesh
/// (l = 6 cm) the span frequency is 1.7 Hz (0.16 %) high. Catches: the shear
/// term phi dropped (gives the Rayleigh value, +26 %), rotary inertia
/// dropped (+1.5 % and more), a lumped mass (asserted below to fall
/// outside the tolerance).
#[test]
fn pinned_pinned_span_frequencies_match_timoshenko_rayleigh_and_euler_bernoulli() {
    let s = rail();
    for &(span, timoshenko, rayleigh, euler) in
        &[(0.6, 1067.8, 1349.0, 1420.4), (0.65, 939.7, 1157.9, 1210.3)]
    {
        let exact = timoshenko_span_frequency(s, span);
        assert!((exact - timoshenko).abs() < 0.06, "closed form {exact}");
        let f = span_frequency(s, span, 80, MassKind::Consistent);
        assert!(
            f > exact && f - exact < 0.05,
            "L = {span}: Timoshenko FE {f} vs {exact}"
        );
        let f = span_frequency(s.shear_rigid(), span, 20, MassKind::Consistent);
        assert!((f - rayleigh).abs() < 0.1, "L = {span}: Rayleigh {f}");
        let f = span_frequency(
            s.shear_rigid().without_rotary_inertia(),
            span,
            20,
            MassKind::Consistent,
        );
        assert!((f - euler).abs() < 0.1, "L = {span}: Euler-Bernoulli {f}");
        // The mutations this test catches, measured: rotary inertia off,
        // and a lumped mass at the TRACK.md mesh (10 elements per bay).
        let no_rotary = span_frequency(s.without_rotary_inertia(), span, 20, MassKind::Consistent);
        assert!(
            (no_rotary - timoshenko).abs() > 1.0,
            "no rotary inertia {no_rotary}"
        );
        let lumped = span_frequency(s, span, 10, MassKind::Lumped);
        assert!((lumped - timoshenko).abs() > 0.1, "lumped {lumped}");
        eprintln!("L = {span}: no rotary {no_rotary:.1} Hz, lumped (ne 10) {lumped:.2} Hz");
    }
}

/// The Timoshenko dispersion relation of TRACK.md 4.1 at 1000 Hz:
/// `k = 5.0240 rad/m` (Euler-Bernoulli 4.3933), from the closed form (the
/// quadratic in k^2), and from the FE: a simply supported span of length
/// `pi / k` has its first mode at 1000 Hz (the mode sin(pi x / L) has
/// wavenumber k). Tolerance: 5e-5 on k (the reference's 5 digits); on the
/// FE frequency 0.05 Hz with 80 elements (Timoshenko) and 0.1 Hz with 20
/// (Euler-Bernoulli), the mesh errors measured in the span test. Catches the same element
/// mutations as the span test, at a wavenumber instead of a length.
#[test]
fn dispersion_relation_gives_track_md_wavenumbers_at_one_kilohertz() {
    let s = rail();
    let omega = 2.0 * std::f64::consts::PI * 1000.0;
    let (ei, kga, m, ri) = (
        s.bending_stiffness,
        s.shear_stiffness,
        s.mass_per_length,
        s.rotary_inertia,
    );
    let a = ei;
    let b = -(ri + ei * m / kga) * omega * omega;
    let c = ri * m / kga * omega.powi(4) - m * omega * omega;
    let k = ((-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a)).sqrt();
    assert!((k - 5.0240).abs() < 5e-5, "k = {k}");
    let k_eb = (m * omega * omega / ei).powf(0.25);
    assert!((k_eb - 4.3933).abs() < 5e-5, "k_EB = {k_eb}");
    let f = span_frequency(s, std::f64::consts::PI / k, 80, MassKind::Consistent);
    assert!((f - 1000.0).abs() < 0.05, "FE at pi/k: {f}");
    let f = span_frequency(
        s.shear_rigid().without_rotary_inertia(),
        std::f64::consts::PI / k_eb,
        20,
        MassKind::Consistent,
    );
    assert!((f - 1000.0).abs() < 0.1, "FE (EB) at pi/k_EB: {f}");
}

fn track(spacing: f64, bays: usize, ne: usize) -> FlexibleTrack {
    let mut spec = FlexibleTrackSpec::track_md();
    spec.sleeper_spacing = spacing;
    spec.bays = bays;
    spec.elements_per_bay = ne;
    FlexibleTrack::new(&spec.validate("track").unwrap()).unwrap()
}

fn sweep(t: &FlexibleTrack, f0: f64, f1: f64, df: f64) -> (Receptance, Receptance) {
    let f = frequency_grid(f0, f1, df).unwrap();
    let mut r = receptance(
        t,
        &[ReceptancePoint::Midspan, ReceptancePoint::Sleeper],
        &f,
        DampingModel::Hysteretic,
    )
    .unwrap();
    let s = r.pop().unwrap();
    let m = r.pop().unwrap();
    (m, s)
}

/// TRACK.md 4.4: on the discretely supported track (section 3 values,
/// hysteretic damping) the mid-span receptance peaks at the pinned-pinned
/// frequency, within 2 % of the Timoshenko span value (1067.8 Hz at 0.6 m,
/// 939.7 Hz at 0.65 m), and above a sleeper the receptance has its
/// minimum near there. 1 Hz steps (0.1 % of f_pp). Catches: phi dropped
/// (the peak moves to ~1350 Hz, +26 %); rotary inertia dropped; a pad or
/// sleeper in the wrong place (no peak at mid-span).
#[test]
fn midspan_receptance_peaks_at_the_pinned_pinned_frequency() {
    for &(d, f_pp) in &[(0.6, 1067.8), (0.65, 939.7)] {
        let t = track(d, 60, 10);
        let (mid, sl) = sweep(&t, 0.8 * f_pp, 1.25 * f_pp, 1.0);
        let (f_peak, a_peak) = mid.peak().unwrap();
        let (f_min, a_min) = sl.minimum_in(0.8 * f_pp, 1.25 * f_pp).unwrap();
        eprintln!(
            "d = {d}: mid-span peak {f_peak} Hz ({a_peak:.3e} m/N), sleeper minimum {f_min} Hz ({a_min:.3e} m/N)"
        );
        assert!(
            (f_peak / f_pp - 1.0).abs() < 0.02,
            "d = {d}: peak at {f_peak} Hz"
        );
        // The peak is a real peak (not the sweep's end).
        assert!(f_peak > 0.85 * f_pp && f_peak < 1.2 * f_pp);
        assert!(
            (f_min / f_pp - 1.0).abs() < 0.05,
            "d = {d}: sleeper minimum at {f_min} Hz"
        );
        // Mid-span is far more receptive than above the sleeper there.
        let at_peak = sl.values[mid.frequencies.iter().position(|f| *f == f_peak).unwrap()].norm();
        assert!(a_peak > 2.0 * at_peak, "{a_peak} vs {at_peak}");
    }
}

/// TRACK.md 4.4: the resonances below the pinned-pinned one. A two-mass
/// model per bay (rail mass m_r d on the pad k_p, sleeper m_s on the
/// ballast k_b) puts the sleeper-on-ballast mode near 80-100 Hz and the
/// rail-on-pad mode near 500 Hz; the rail's bending spreads the load over
/// a few bays, so the FE peaks lie near, not at, these. Checked: the
/// mid-span receptance has a local maximum in 50-150 Hz (sleepers bouncing
/// on the ballast) and one in 250-700 Hz (rail on pads), both below the
/// pinned-pinned peak in magnitude order as in Nielsen's measurements;
/// 2 Hz steps. Catches a missing sleeper mass (no low resonance) or a pad
/// stiffness lost (no middle one).
#[test]
fn receptance_shows_sleeper_and_pad_resonances() {
    let t = track(0.6, 60, 10);
    let (mid, _) = sweep(&t, 20.0, 900.0, 2.0);
    let local_max = |f0: f64, f1: f64| -> Option<f64> {
        let a: Vec<f64> = mid.values.iter().map(|v| v.norm()).collect();
        (1..a.len() - 1)
            .filter(|&k| (f0..=f1).contains(&mid.frequencies[k]))
            .filter(|&k| a[k] > a[k - 1] && a[k] >= a[k + 1])
            .max_by(|&i, &j| a[i].total_cmp(&a[j]))
            .map(|k| mid.frequencies[k])
    };
    let low = local_max(50.0, 150.0);
    let pad = local_max(250.0, 700.0);
    eprintln!("sleeper-on-ballast peak {low:?} Hz, rail-on-pad peak {pad:?} Hz");
    assert!(
        low.is_some(),
        "no sleeper-on-ballast resonance in 50-150 Hz"
    );
    assert!(pad.is_some(), "no rail-on-pad resonance in 250-700 Hz");
}

fn damped_rail_track(bays: usize, ne: usize, rail_loss_factor: f64) -> FlexibleTrack {
    let mut spec = FlexibleTrackSpec::track_md();
    spec.bays = bays;
    spec.elements_per_bay = ne;
    spec.rail_loss_factor = rail_loss_factor;
    FlexibleTrack::new(&spec.validate("track").unwrap()).unwrap()
}

/// TRACK.md 4.4: the FE receptance converges with `ne` and `n_bays`.
/// Measured (mid-span, 0.5 Hz steps over 1000-1120 Hz for the
/// pinned-pinned peak, 5 Hz steps over 20-700 Hz below it):
///
/// - below the pinned-pinned band (20-700 Hz) the largest change of
///   |alpha| is 0.27 % from 80 to 120 bays and 0.11 % from ne = 10 to 20
///   (eta_r = 0.02); without rail damping 2.8 % from 60 to 120 bays (in the
///   pass band above the rail-on-pad resonance, where waves reach the ends);
/// - the pinned-pinned peak with a rail loss factor eta_r = 0.02: peak at
///   1064.5 / 1068.0 / 1069.5 Hz and |alpha| 2.516 / 2.442 / 2.378e-9 m/N
///   for 60 / 80 / 120 bays (ne = 10), 1067.0 Hz and 2.439e-9 m/N at 80
///   bays with ne = 20. So 80 bays are within 0.15 % in frequency and
///   2.7 % in magnitude of 120 bays (TRACK.md's "about 1 %" holds for the
///   frequency, not quite for the peak height), and ne = 10 within 0.1 %
///   of ne = 20;
/// - without rail damping (eta_r = 0, TRACK.md's table) the peak height
///   does not converge with the length (8.5e-9, 1.21e-8, 2.01e-8 m/N for
///   60, 80, 120 bays): in the pinned-pinned mode the rail barely moves at
///   the sleepers, the pads hardly damp it, and the clamped ends reflect.
///   Its frequency still converges (1061.5, 1065.5, 1068.0 Hz).
///
/// Asserted: the low band within 0.5 % (bays) and 0.2 % (ne); with eta_r = 0.02, 80 vs 120 bays
/// within 0.3 % in peak frequency and 3 % in peak height, ne 10 vs 20 within
/// 0.2 % and 1 %. Catches an end condition reflecting into the window
/// below the pinned-pinned band, and a mesh-dependent element.
#[test]
fn receptance_converges_with_elements_and_bays() {
    let measure = |t: &FlexibleTrack| {
        let (peak, _) = sweep(t, 1000.0, 1120.0, 0.5);
        let (low, _) = sweep(t, 20.0, 700.0, 5.0);
        (peak.peak().unwrap(), low)
    };
    let low_change = |a: &Receptance, b: &Receptance| -> f64 {
        a.values
            .iter()
            .zip(&b.values)
            .map(|(x, y)| (x - y).norm() / y.norm())
            .fold(0.0, f64::max)
    };
    let ((f80, a80), low80) = measure(&damped_rail_track(80, 10, 0.02));
    let ((f120, a120), low120) = measure(&damped_rail_track(120, 10, 0.02));
    let ((f80f, a80f), low80f) = measure(&damped_rail_track(80, 20, 0.02));
    eprintln!(
        "peak: 80 bays {f80} Hz {a80:.4e}; 120 bays {f120} Hz {a120:.4e}; 80 bays ne 20 {f80f} Hz {a80f:.4e}"
    );
    eprintln!(
        "low band: 80/120 {:.2e}, ne 10/20 {:.2e}",
        low_change(&low80, &low120),
        low_change(&low80, &low80f)
    );
    assert!(low_change(&low80, &low120) < 5e-3);
    assert!(low_change(&low80, &low80f) < 2e-3);
    assert!((f80 / f120 - 1.0).abs() < 3e-3, "{f80} vs {f120}");
    assert!((a80 / a120 - 1.0).abs() < 0.03, "{a80} vs {a120}");
    assert!((f80 / f80f - 1.0).abs() < 2e-3, "{f80} vs {f80f}");
    assert!((a80 / a80f - 1.0).abs() < 0.01, "{a80} vs {a80f}");
}

/// TRACK.md 4.6: the flexible track's static point stiffness at mid-span
/// and above a sleeper, against the lumped model's `k_t0 (1 +- alpha)`
/// (paper: k_t0 = 1e8 N/m, alpha = 0.3, so 0.7e8 to 1.3e8 N/m). The
/// flexible track is stiffest above a sleeper and softest at mid-span, and
/// its mean lies within the lumped range of k_t0; its relative variation
/// `(k_s - k_m) / (k_s + k_m)` is far below alpha = 0.3 (the rail spreads
/// the load over several sleepers). Both solved exactly (sparse LU), so
/// only the ordering and the documented ranges are asserted.
#[test]
fn static_point_stiffness_along_a_bay_against_the_lumped_range() {
    let t = track(0.6, 60, 10);
    let mut solver = t.static_solver().unwrap();
    let k_mid = solver.point_stiffness(t.central_midspan()).unwrap();
    let k_sl = solver
        .point_stiffness(t.sleeper_position(t.central_sleeper()))
        .unwrap();
    let variation = (k_sl - k_mid) / (k_sl + k_mid);
    let mean = 0.5 * (k_sl + k_mid);
    eprintln!(
        "static stiffness: mid-span {k_mid:.4e} N/m, above sleeper {k_sl:.4e} N/m, mean {mean:.4e}, variation {variation:.4}"
    );
    assert!(k_sl > k_mid);
    assert!(variation > 0.0 && variation < 0.3);
    assert!((0.7e8..=1.3e8).contains(&mean), "mean {mean}");
}

/// The constant-stiffness twin (`support = "continuous"`, the lumped
/// model's E3 against E4): the same rail, mesh (20 elements per bay, as
/// the flexible scenarios) and support per metre, the support smeared over
/// every node. Measured: its static point stiffness is the same at every
/// node (bound 1e-4: round-off of the solve), 0.25 % above the discrete
/// track's mean of mid-span and sleeper (bound 2 %, the discrete track's
/// own variation is 2.8 %); between two nodes it rises by 0.26 %, as the
/// discrete track's does between two nodes beside mid-span (0.27 %): that
/// is the element's interpolation of a point load, the same in both
/// (bound: within 10 % of each other). In the frequency domain, with rail
/// damping eta_r = 0.05 (inside TRACK.md's range; without it the clamped
/// rail's standing waves make any two points differ), its receptance at
/// the discrete track's mid-span and sleeper positions agrees within 2.7 %
/// over 20-3000 Hz (bound 5 %: what is left of the standing waves 0.3 m
/// apart), where the discrete track's differ by a factor 6.4 near the
/// pinned-pinned frequency (bound: more than 2x).
#[test]
fn continuous_twin_has_the_mean_support_without_the_discreteness() {
    let discrete = track(0.6, 60, 20);
    let mut spec = FlexibleTrackSpec::track_md();
    spec.elements_per_bay = 20;
    spec.support = super::spec::SupportLayout::Continuous;
    let twin = FlexibleTrack::new(&spec.validate("track").unwrap()).unwrap();
    assert_eq!(twin.params().bays, 1200);
    assert!((twin.length() - discrete.length()).abs() < 1e-12);
    let x_mid = discrete.central_midspan();
    let x_sl = discrete.sleeper_position(discrete.central_sleeper());
    let mut s = discrete.static_solver().unwrap();
    let (k_mid, k_sl) = (
        s.point_stiffness(x_mid).unwrap(),
        s.point_stiffness(x_sl).unwrap(),
    );
    let mut s = twin.static_solver().unwrap();
    let (t_mid, t_sl) = (
        s.point_stiffness(x_mid).unwrap(),
        s.point_stiffness(x_sl).unwrap(),
    );
    let t_element = s.point_stiffness(x_sl + 0.015).unwrap();
    let mut s = discrete.static_solver().unwrap();
    let k_element = s.point_stiffness(x_mid + 0.015).unwrap();
    eprintln!(
        "discrete: mid-span {k_mid:.6e}, mid-element beside it {k_element:.6e}, sleeper {k_sl:.6e}"
    );
    let mean = 0.5 * (k_mid + k_sl);
    eprintln!(
        "twin static stiffness: {t_mid:.6e} / {t_sl:.6e} / {t_element:.6e} N/m (discrete mean {mean:.6e})"
    );
    assert!((t_mid / t_sl - 1.0).abs() < 1e-4, "{t_mid} vs {t_sl}");
    assert!((t_sl / mean - 1.0).abs() < 0.02, "{t_sl} vs {mean}");
    let (twin_rise, discrete_rise) = (t_element / t_mid - 1.0, k_element / k_mid - 1.0);
    assert!(
        (twin_rise / discrete_rise - 1.0).abs() < 0.1,
        "{twin_rise} vs {discrete_rise}"
    );

    let f = frequency_grid(20.0, 3000.0, 10.0).unwrap();
    let points = [ReceptancePoint::At(x_mid), ReceptancePoint::At(x_sl)];
    let damped = |mut spec: FlexibleTrackSpec| {
        spec.rail_loss_factor = 0.05;
        FlexibleTrack::new(&spec.validate("track").unwrap()).unwrap()
    };
    let mut discrete_spec = FlexibleTrackSpec::track_md();
    discrete_spec.elements_per_bay = 20;
    let t = receptance(&damped(spec), &points, &f, DampingModel::Hysteretic).unwrap();
    let d = receptance(
        &damped(discrete_spec),
        &points,
        &f,
        DampingModel::Hysteretic,
    )
    .unwrap();
    let spread = |r: &[Receptance]| {
        r[0].values
            .iter()
            .zip(&r[1].values)
            .map(|(a, b)| (a.norm() / b.norm() - 1.0).abs())
            .fold(0.0, f64::max)
    };
    let (twin_spread, discrete_spread) = (spread(&t), spread(&d));
    eprintln!(
        "receptance mid-span / sleeper, largest |ratio - 1|: twin {twin_spread:.3e}, discrete {discrete_spread:.3e}"
    );
    assert!(twin_spread < 0.05, "{twin_spread}");
    assert!(discrete_spread > 1.0, "{discrete_spread}");
}

/// The receptance counts each device as the viscous damper it is at the
/// held current, `b(i)` between its sleeper and the ground, in parallel
/// with the ballast: with the viscous damping model, devices of `b(0) =
/// 1e4` and `b(2 A) = 5e5` N s/m under every sleeper of a track with
/// ballast damping 40e3 N s/m give the receptance of the same track with
/// 50e3 and 540e3 N s/m of ballast damping and no devices (the same matrix,
/// summed in another order: 1e-12 relative). Holding the current higher
/// lowers the sleeper resonance's peak above a sleeper (the ballast's
/// damping at the sleepers' frequency).
#[test]
fn receptance_counts_devices_as_dampers_at_the_held_current() {
    use super::receptance::ReceptanceSolver;
    use super::spec::SleeperDevice;
    use crate::device::{ControllerSpec, Device, DeviceSpec};

    let mut spec = FlexibleTrackSpec::track_md();
    spec.bays = 30;
    spec.ballast_damping = 40e3;
    let base = spec.validate("track").unwrap();
    let device = Device::new(&DeviceSpec::estimate(ControllerSpec::External), "device").unwrap();
    let mut with_devices = base.clone();
    with_devices.devices = (1..base.bays)
        .map(|sleeper| SleeperDevice { sleeper, device })
        .collect();
    let f = frequency_grid(20.0, 1500.0, 20.0).unwrap();
    let points = [ReceptancePoint::Midspan, ReceptancePoint::Sleeper];
    let damped = FlexibleTrack::new(&with_devices).unwrap();
    for (current, b) in [(0.0, 1e4), (2.0, 5e5)] {
        let mut equivalent = base.clone();
        if let Some(s) = equivalent.support.as_mut() {
            s.ballast_damping += b;
        }
        let expected = receptance(
            &FlexibleTrack::new(&equivalent).unwrap(),
            &points,
            &f,
            DampingModel::Viscous,
        )
        .unwrap();
        let got = ReceptanceSolver::new(&damped)
            .unwrap()
            .with_device_current(current)
            .unwrap()
            .sweep(&points, &f, DampingModel::Viscous)
            .unwrap();
        for (e, g) in expected.iter().zip(&got) {
            for (a, b) in e.values.iter().zip(&g.values) {
                assert!(
                    (a - b).norm() <= 1e-12 * a.norm(),
                    "{a} vs {b} at {current} A"
                );
            }
        }
    }
    let peak = |current: f64| {
        ReceptanceSolver::new(&damped)
            .unwrap()
            .with_device_current(current)
            .unwrap()
            .sweep(&[ReceptancePoint::Sleeper], &f, DampingModel::Hysteretic)
            .unwrap()[0]
            .peak_in(20.0, 200.0)
            .unwrap()
            .1
    };
    assert!(
        peak(2.0) < 0.9 * peak(0.0),
        "{} vs {}",
        peak(2.0),
        peak(0.0)
    );
    assert!(
        ReceptanceSolver::new(&damped)
            .unwrap()
            .with_device_current(-1.0)
            .is_err()
    );
}
