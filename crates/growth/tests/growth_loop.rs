//! The growth loop against GROWTH.md section 3's references: mass
//! bookkeeping, a smooth rail staying smooth, a small harmonic against the
//! linear model, convergence, and determinism across thread counts.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::needless_range_loop
)]

mod common;

use std::f64::consts::PI;

use railwear_growth::{
    GrowthLoop, GrowthSpec, InitialProfile, LinearGrowth, LumpedRunner, TrafficEntry, growth_rates,
    model_irregularity,
};
use railwear_model::presets;

use common::{
    assert_bit_identical, assert_mass_kept, on_threads, short_study, slab, two_speed_study,
};

/// Complex amplitude of the harmonic `exp(i k (x - x_a))` in `profile`
/// over the interior from `x_a + 2 m` to `x_b - 0.5 m` (whole wavelengths),
/// away from the ends: where the wheel enters the corrugation the lightly
/// damped torsion (300 Hz, about 1 % damping near saturation) needs some
/// 2 m to settle into its steady response.
fn harmonic(spec: &GrowthSpec, profile: &[f64], wavelength: f64) -> (f64, f64) {
    let k = 2.0 * PI / wavelength;
    let x0 = spec.section[0];
    let cycles = ((spec.section[1] - spec.section[0] - 2.5) / wavelength).floor();
    let first = (2.0 / spec.spacing).round() as usize;
    let count = (cycles * wavelength / spec.spacing).round() as usize;
    let mean = profile[first..first + count].iter().sum::<f64>() / count as f64;
    let (mut re, mut im) = (0.0, 0.0);
    for i in first..first + count {
        let phase = k * (i as f64 * spec.spacing);
        let _ = x0;
        re += (profile[i] - mean) * phase.sin();
        im += (profile[i] - mean) * phase.cos();
    }
    (2.0 * re / count as f64, 2.0 * im / count as f64)
}

fn run(spec: &GrowthSpec, model: &railwear_model::ModelSpec) -> railwear_growth::GrowthOutcome {
    let runner = LumpedRunner::new(model, spec.integrator, spec.run_in).unwrap();
    let lp = GrowthLoop::new(spec, &runner).unwrap();
    let irr = model_irregularity(model).unwrap();
    let initial = lp.initial_profile(Some(&irr)).unwrap();
    lp.run(initial, None).unwrap()
}

/// GROWTH.md reference 2: the mass removed from the profile equals the sum
/// of `k_w W dx` over the passages (the filter keeps the mean exactly),
/// to round-off (1e-12 relative, a few hundred ulps of sums over 2000 samples).
#[test]
fn removed_mass_equals_frictional_work_times_wear_coefficient() {
    let model = presets::paper();
    let spec = two_speed_study(1000.0);
    assert_mass_kept(&run(&spec, &model));
}

/// GROWTH.md reference 3: on continuous support a smooth rail wears
/// evenly and stays smooth: no corrugation grows from nothing. The uniform
/// wear of one update (1e5 passages, about 46 um) must leave a deviation
/// below 1e-9 of it.
#[test]
fn smooth_rail_on_continuous_support_stays_smooth() {
    let model = slab();
    let spec = short_study(InitialProfile::Smooth, 1e5);
    let out = run(&spec, &model);
    let n = out.profile.len() as f64;
    let mean = out.profile.iter().sum::<f64>() / n;
    let dev = out
        .profile
        .iter()
        .map(|r| (r - mean).abs())
        .fold(0.0, f64::max);
    assert!(
        out.uniform_depth > 1e-6,
        "uniform wear {}",
        out.uniform_depth
    );
    assert!(
        dev < 1e-9 * out.uniform_depth,
        "deviation {dev} vs uniform {}",
        out.uniform_depth
    );
}

/// The complex amplitude `C` with `r = Re(C exp(i k (x - x_a)))`.
fn complex_amplitude(spec: &GrowthSpec, profile: &[f64], wavelength: f64) -> (f64, f64) {
    let (s, c) = harmonic(spec, profile, wavelength);
    (c, -s)
}

/// A study on `[1, 5]` m whose rail starts with a harmonic of
/// `wavelength` \[m\] and `amplitude` \[m\], updates of `batch` passages.
fn harmonic_study(wavelength: f64, amplitude: f64, batch: f64) -> GrowthSpec {
    let mut spec = short_study(
        InitialProfile::Harmonic {
            wavelength,
            amplitude,
        },
        batch,
    );
    spec.section = [1.0, 5.0];
    spec
}

/// The complex amplitude of the harmonic of `wavelength` before and after
/// `spec`'s updates on `model` (initial profile without the model's
/// irregularity).
fn harmonic_before_after(
    spec: &GrowthSpec,
    model: &railwear_model::ModelSpec,
    wavelength: f64,
) -> ((f64, f64), (f64, f64)) {
    let runner = LumpedRunner::new(model, spec.integrator, spec.run_in).unwrap();
    let lp = GrowthLoop::new(spec, &runner).unwrap();
    let initial = lp.initial_profile(None).unwrap();
    let c0 = complex_amplitude(spec, &initial, wavelength);
    let out = lp.run(initial, None).unwrap();
    (c0, complex_amplitude(spec, &out.profile, wavelength))
}

/// GROWTH.md reference 4: a single small harmonic (0.1 um) on continuous
/// support changes per update by the linear model's factor `1 - n_batch
/// gamma(k)` (growth rate g = -Re gamma), at 2, 3.16, 5, 10 and 20 cm.
/// `n_batch` is set so that `n_batch |gamma| = 0.01`: the second-order term
/// of the update is 5e-5 of it. Tolerance: 1 % of `n_batch |gamma|`.
/// Measured: 1e-5 to 2e-4 of it away from the torsion, 2.1e-3 at 5 cm
/// (v / f_phi at 15 m/s). At 0.5 um the 5 cm error is 4.7 %, 22 times more
/// (the square of the amplitude ratio is 25): near the torsional resonance
/// the creep force, close to saturation (g0 = 0.991), is no longer linear
/// in the creepage at that amplitude; 0.1 um is the linear regime.
#[test]
fn small_harmonic_on_continuous_support_grows_at_linear_model_rate() {
    let model = slab();
    for wavelength in [0.02, 0.0316, 0.05, 0.1, 0.2] {
        let base = short_study(InitialProfile::Smooth, 1.0);
        let linear = LinearGrowth::new(&model, &base.traffic, base.wear, base.filter).unwrap();
        let gamma = linear.gamma(2.0 * PI / wavelength);
        let batch = 0.01 / gamma.norm();
        let spec = harmonic_study(wavelength, 0.1e-6, batch);
        let (c0, c1) = harmonic_before_after(&spec, &model, wavelength);
        // ratio = c1 / c0
        let d = c0.0 * c0.0 + c0.1 * c0.1;
        let ratio = (
            (c1.0 * c0.0 + c1.1 * c0.1) / d,
            (c1.1 * c0.0 - c1.0 * c0.1) / d,
        );
        let expected = (1.0 - batch * gamma.re, -batch * gamma.im);
        let err = ((ratio.0 - expected.0).powi(2) + (ratio.1 - expected.1).powi(2)).sqrt();
        eprintln!(
            "lambda {wavelength}: g = {:.4e}/passage, loop {:.6e} {:.6e}, linear {:.6e} {:.6e}, err/|n gamma| = {:.3e}",
            -gamma.re,
            1.0 - ratio.0,
            -ratio.1,
            batch * gamma.re,
            batch * gamma.im,
            err / 0.01
        );
        assert!(
            err < 0.01 * 0.01,
            "lambda {wavelength}: loop {ratio:?} vs linear {expected:?}"
        );
    }
}

/// GROWTH.md reference 6: the same study gives bit-identical profiles on
/// one thread and on two (the passages of an update run in parallel and
/// are combined in traffic order).
#[test]
fn profiles_are_bit_identical_on_one_and_two_threads() {
    let model = presets::paper();
    let mut spec = short_study(InitialProfile::Model, 5000.0);
    spec.updates = 2;
    spec.traffic = vec![
        TrafficEntry::new(12.0, 44.14e3, 0.3),
        TrafficEntry::new(15.0, 44.14e3, 0.4),
        TrafficEntry::new(18.0, 44.14e3, 0.3),
    ];
    let one = on_threads(1, || run(&spec, &model));
    let two = on_threads(2, || run(&spec, &model));
    assert_bit_identical(&one, &two);
}

/// GROWTH.md reference 5, in `n_batch`: the update `r <- r (1 - N gamma)`
/// stands for `(1 - gamma)^N`, an error first order in N (here N |gamma| =
/// 0.2 to 0.05 at 5 cm): the differences to the finest result must fall
/// in the ratio 3 (N, N/2 against N/4; +-10 %), and the Richardson limit
/// must be the linear model's amplitude after the total passages.
#[test]
fn growth_converges_as_batch_falls() {
    let model = slab();
    let wavelength = 0.05;
    let base = short_study(InitialProfile::Smooth, 1.0);
    let linear = LinearGrowth::new(&model, &base.traffic, base.wear, base.filter).unwrap();
    let n0 = 0.2 / linear.gamma(2.0 * PI / wavelength).norm();
    let total = 4.0 * n0;
    let amplitude = |updates: usize| {
        let mut spec = harmonic_study(wavelength, 0.5e-6, total / updates as f64);
        spec.updates = updates;
        let out = run(&spec, &model);
        let (a, b) = complex_amplitude(&spec, &out.profile, wavelength);
        (a * a + b * b).sqrt()
    };
    let a1 = amplitude(4);
    let a2 = amplitude(8);
    let a4 = amplitude(16);
    let e1 = (a1 - a4).abs();
    let e2 = (a2 - a4).abs();
    // First order: error ~ N, so (a(N) - a(N/4)) / (a(N/2) - a(N/4)) = 3.
    let ratio = e1 / e2;
    assert!(
        (ratio - 3.0).abs() < 0.3,
        "differences {e1:e} then {e2:e}: ratio {ratio}"
    );
    // And the limit it converges to is the linear model's (1 - gamma)^T
    // on the total T passages, here to 1 % of the change.
    let extrapolated = a4 - e2 / 3.0;
    let gamma = linear.gamma(2.0 * PI / wavelength);
    let exact = 0.5e-6 * ((1.0 - gamma.re).hypot(gamma.im)).powf(total);
    assert!(
        (extrapolated - exact).abs() < 0.01 * (exact - 0.5e-6).abs(),
        "extrapolated {extrapolated:e} vs linear {exact:e}"
    );
}

/// GROWTH.md reference 5, in `dx`, the run-in length and the integrator
/// tolerance: the growth of a 5 cm harmonic per update changes by less than
/// 1 % of itself between dx = 1 mm and 0.5 mm, run-in 1 m and 2 m, and
/// rtol 1e-8 and 1e-10 (the linear-model comparison above is at 1 %).
#[test]
fn harmonic_growth_converges_in_spacing_run_in_and_tolerance() {
    let model = slab();
    let wavelength = 0.05;
    let base = short_study(InitialProfile::Smooth, 1.0);
    let linear = LinearGrowth::new(&model, &base.traffic, base.wear, base.filter).unwrap();
    let batch = 0.01 / linear.gamma(2.0 * PI / wavelength).norm();
    let change = |f: &dyn Fn(&mut GrowthSpec)| {
        let mut spec = harmonic_study(wavelength, 0.5e-6, batch);
        f(&mut spec);
        let (c0, c1) = harmonic_before_after(&spec, &model, wavelength);
        ((c1.0 - c0.0).hypot(c1.1 - c0.1)) / c0.0.hypot(c0.1)
    };
    let reference = change(&|_| {});
    let fine = change(&|s| s.spacing = 0.5e-3);
    let long = change(&|s| {
        s.run_in = 2.0;
        s.section = [2.0, 6.0];
    });
    let tight = change(&|s| s.integrator.rtol = 1e-10);
    for (what, v) in [("dx", fine), ("run-in", long), ("rtol", tight)] {
        assert!(
            (v - reference).abs() < 0.01 * reference,
            "{what}: {v:e} vs {reference:e}"
        );
    }
}

/// On sleepers the passage starts from the static equilibrium upstream;
/// by x_a the transient has decayed to the sleeper-periodic rolling: the
/// residual (the change of the state over the last bay) falls with the
/// run-in length.
#[test]
fn run_in_transient_decays_with_run_in_length() {
    let model = presets::paper();
    let residual = |run_in: f64| {
        let mut spec = short_study(InitialProfile::Smooth, 1.0);
        spec.run_in = run_in;
        spec.section = [run_in, run_in + 1.0];
        spec.bands = [0.01, 0.25];
        let runner = LumpedRunner::new(&model, spec.integrator, spec.run_in).unwrap();
        let lp = GrowthLoop::new(&spec, &runner).unwrap();
        let mut residual = f64::NAN;
        let mut obs = |r: &railwear_growth::UpdateRecord, _: &[f64]| {
            residual = r.run_in_residual;
            Ok(())
        };
        lp.run(vec![0.0; spec.samples()], Some(&mut obs)).unwrap();
        residual
    };
    let r: Vec<f64> = [1.0, 2.0, 4.0].iter().map(|l| residual(*l)).collect();
    eprintln!("run-in residuals at 1, 2, 4 m: {r:?}");
    assert!(r[1] < 0.5 * r[0] && r[2] < 0.5 * r[1], "{r:?}");
}

/// The growth rates per band are finite where there is roughness and the
/// floor is reported as `None` (a smooth rail has nothing to grow).
#[test]
fn growth_rate_is_none_for_a_band_without_roughness() {
    let model = slab();
    let spec = short_study(InitialProfile::Smooth, 10.0);
    let out = run(&spec, &model);
    assert!(growth_rates(&out).iter().all(Option::is_none));
}
