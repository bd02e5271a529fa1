//! The flexible track's experiments F1-F3 (TRACK.md section 5) as the
//! reproduction's third family, written into `flexible/` with a section of
//! REPORT.md:
//!
//! - **F1** the point receptance at mid-span and above a sleeper,
//!   20-3000 Hz (loss factors), and its mid-span peak against the
//!   Timoshenko pinned-pinned frequency;
//! - **F2** `flexible-f2` (15 m/s) and `flexible-f2-39` (39 m/s) on the full
//!   FE plant, the spectrum of the abrasion rate against wavelength with
//!   the fixing mechanisms marked (torsion `v / f_t`, pinned-pinned
//!   `v / f_pp` with `f_pp` F1's measured peak, sleeper passing `d`), and
//!   the dominant short wavelength;
//! - **F3** `flexible-f3` (a device at every sleeper under the window) on
//!   the modal formulation (4 kHz, Dormand-Prince: the MCS loop runs a
//!   plant per evaluation, and the modal one is the fast one), gain by MCS,
//!   passive/soft/hard/semi-active comparison: whether the paper's ~75 %
//!   cut of claim C5 holds on a flexible track; and TRACK.md's layout
//!   variants (every second sleeper, only under the window), each with
//!   its own gain.
//!
//! Everything written is reproducible bit for bit (no wall-clock times).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::anyhow;
use railwear_methods::Method;
use railwear_model::flexible::{
    DampingModel, FlexibleTrack, FormulationSpec, ReceptancePoint, frequency_grid, receptance,
};
use railwear_model::measures::Spectrum;
use railwear_model::{Eigenmode, ModeKind};
use railwear_paper::catalogue::E7_BANDS;
use railwear_paper::claims::{ClaimId, ClaimResult, FlexibleClaimRuns, evaluate_flexible};
use railwear_paper::figures::{Figure, Marker, save};
use railwear_sim::{IntegratorSpec, OptimiseOutput, RunOutput, Scenario, optimise_gain};
use serde::Serialize;

use crate::atomic::write_file;
use crate::failure::Failure;

/// The pinned-pinned frequency of a 0.6 m span of the 60E1 rail,
/// Timoshenko beam \[Hz\] (TRACK.md 4.1).
pub const PINNED_PINNED_0_6_M: f64 = 1067.8;

/// MCS's evaluation budget for F3's gain (one modal run each).
pub const F3_EVALUATIONS: usize = 24;

/// The modal cut-off of F3 \[Hz\] (TRACK.md 1.6's 3-5 kHz; 1.5 % of the
/// dynamic normal force from the full FE plant, validation/README.md).
pub const F3_CUTOFF: f64 = 4000.0;

/// The least cut of the window max of |w| that counts as the paper's
/// "about 75 %" (claim C5's threshold, `railwear_paper::claims`).
pub const C5_REDUCTION: f64 = railwear_paper::claims::C5_REDUCTION;

/// F2 at one speed: what the abrasion spectrum shows.
#[derive(Debug, Clone, Serialize)]
pub struct SpeedResult {
    /// Scenario name.
    pub scenario: String,
    /// Speed v \[m/s\].
    pub speed: f64,
    /// Window mean of |w| \[N\].
    pub abrasion_mean: f64,
    /// Window max of |w| \[N\].
    pub abrasion_max: f64,
    /// The dominant wavelength of w between 0.02 and 0.2 m \[m\].
    pub dominant_short_wavelength: Option<f64>,
    /// Torsion's wavelength `v / f_t` \[m\].
    pub torsion_wavelength: f64,
    /// The pinned-pinned wavelength `v / f_pp` \[m\] (F1's peak).
    pub pinned_pinned_wavelength: f64,
    /// Sleeper passing `d` \[m\].
    pub sleeper_wavelength: f64,
    /// The mechanism whose wavelength lies nearest the dominant one.
    pub nearest_mechanism: Option<String>,
}

/// What the flexible family found (`flexible/summary.json`).
#[derive(Debug, Clone, Serialize)]
pub struct FlexibleFamily {
    /// F1: the mid-span receptance peak \[Hz\] and its offset from the
    /// Timoshenko pinned-pinned frequency [-].
    pub midspan_peak_hz: f64,
    /// `(peak - 1067.8 Hz) / 1067.8 Hz`.
    pub pinned_pinned_offset: f64,
    /// F1: |alpha| at the mid-span peak and above the sleeper there \[m/N\].
    pub midspan_peak_receptance: f64,
    /// |alpha| above a sleeper at the mid-span peak's frequency \[m/N\].
    pub sleeper_receptance_at_peak: f64,
    /// F2 at 15 and 39 m/s.
    pub f2: Vec<SpeedResult>,
    /// F2 at 15 m/s on the constant-stiffness twin (`support =
    /// "continuous"`: the support smeared along the rail), E3's role in
    /// C1, C2 and C6.
    pub f2_continuous: SpeedResult,
    /// The claims measured on this family (C1-C3, C5, C6; C4 has no
    /// flexible counterpart), with the lumped families' criteria.
    pub claims: Vec<(ClaimId, ClaimResult)>,
    /// F3: the gain by MCS and the comparison.
    pub f3: OptimiseOutput,
    /// F3's semi-active cut of the window max of |w| [-].
    pub f3_max_reduction: f64,
    /// Whether C5 holds on this track: the cut reaches C5's threshold and
    /// the long waves are cut more than the short ones (its entry in
    /// `claims`).
    pub c5_holds: bool,
    /// TRACK.md F3's variants of the device layout, each with its own gain.
    pub f3_variants: Vec<LayoutVariant>,
}

/// One device layout of F3 and what its optimised gain achieves.
#[derive(Debug, Clone, Serialize)]
pub struct LayoutVariant {
    /// `every sleeper of the window`, `every second sleeper`, `only under the window`.
    pub layout: String,
    /// The sleepers that carry a device.
    pub sleepers: Vec<usize>,
    /// k_opt by MCS \[kg\].
    pub gain: f64,
    /// Semi-active cut of the window max of |w| [-].
    pub max_reduction: f64,
    /// Semi-active cut of the window mean of |w| [-].
    pub mean_reduction: f64,
}

/// Runs F1-F3 into `dir` (which exists) and returns what they found with
/// REPORT.md's section; `progress(label)` names each step.
///
/// # Errors
/// A run or a file that fails.
pub fn study_into(
    dir: &Path,
    progress: &mut dyn FnMut(&str),
) -> Result<(FlexibleFamily, String), Failure> {
    progress("flexible F1 (receptance)");
    let f1 = load("flexible-f1")?;
    let spec = f1
        .model
        .track
        .flexible
        .as_ref()
        .ok_or_else(|| Failure::run(anyhow!("flexible-f1 has no flexible track")))?;
    let track = FlexibleTrack::new(&spec.validate("track.flexible").map_err(Failure::run)?)
        .map_err(Failure::run)?;
    let frequencies = frequency_grid(20.0, 3000.0, 2.0).map_err(Failure::run)?;
    let curves = receptance(
        &track,
        &[ReceptancePoint::Midspan, ReceptancePoint::Sleeper],
        &frequencies,
        DampingModel::Hysteretic,
    )
    .map_err(Failure::run)?;
    write_file(
        &dir.join("f1_receptance.csv"),
        crate::receptance::csv(&curves).as_bytes(),
    )
    .map_err(Failure::run)?;
    crate::receptance::figure(
        "flexible-f1",
        &curves,
        DampingModel::Hysteretic,
        &dir.join("f1_receptance"),
    )
    .map_err(Failure::run)?;
    let (peak_hz, peak) = curves[0]
        .peak_in(500.0, 2000.0)
        .ok_or_else(|| Failure::run(anyhow!("no mid-span receptance peak in 500-2000 Hz")))?;
    let sleeper_at_peak = curves[1]
        .frequencies
        .iter()
        .position(|f| *f == peak_hz)
        .map_or(f64::NAN, |i| curves[1].values[i].norm());

    let mut f2 = Vec::new();
    let mut f2_runs = Vec::new();
    for name in ["flexible-f2", "flexible-f2-39"] {
        progress(&format!("flexible F2 ({name}, full FE)"));
        let s = load(name)?;
        let out = railwear_sim::run_scenario(&s, None).map_err(Failure::run)?;
        f2.push(speed_result(dir, &s, &out, peak_hz)?);
        f2_runs.push((s, out));
    }
    progress("flexible F2 (flexible-f2-continuous, the continuously supported twin)");
    let (e4_scenario, e4) = &f2_runs[0];
    let twin = load("flexible-f2-continuous")?;
    let e3 = railwear_sim::run_scenario(&twin, None).map_err(Failure::run)?;
    let f2_continuous = speed_result(dir, &twin, &e3, peak_hz)?;

    progress("flexible F3 (modal, MCS over the gain)");
    let mut f3_scenario = load("flexible-f3")?;
    if let Some(spec) = f3_scenario.model.track.flexible.as_mut() {
        spec.formulation = FormulationSpec::Modal { cutoff: F3_CUTOFF };
    }
    f3_scenario.run.integrator = IntegratorSpec::adaptive(Method::Dopri5, 1e-6);
    if let Some(o) = f3_scenario.optimise.as_mut() {
        o.max_evaluations = F3_EVALUATIONS;
    }
    let f3 = optimise_gain(&f3_scenario, &E7_BANDS, &mut |_, _, _| {}).map_err(Failure::run)?;
    let cut = f3.case("semi-active").map_or(0.0, |c| c.max_reduction);
    let full: Vec<usize> = f3_scenario
        .model
        .track
        .flexible
        .as_ref()
        .and_then(|s| s.devices.first())
        .map(|g| g.sleepers.clone())
        .unwrap_or_default();
    let variant = |layout: &str, sleepers: Vec<usize>, out: &OptimiseOutput| {
        let semi = out.case("semi-active");
        LayoutVariant {
            layout: layout.to_string(),
            sleepers,
            gain: out.gain,
            max_reduction: semi.map_or(0.0, |c| c.max_reduction),
            mean_reduction: semi.map_or(0.0, |c| c.mean_reduction),
        }
    };
    let mut f3_variants = vec![variant("every sleeper of the window", full.clone(), &f3)];
    let every_second: Vec<usize> = full.iter().copied().step_by(2).collect();
    let under: Vec<usize> = full
        .get(1..full.len().saturating_sub(1))
        .map(<[usize]>::to_vec)
        .unwrap_or_default();
    for (layout, sleepers) in [
        ("every second sleeper", every_second),
        ("only under the window", under),
    ] {
        if sleepers.is_empty() {
            continue;
        }
        progress(&format!("flexible F3 ({layout})"));
        let mut s = f3_scenario.clone();
        if let Some(g) = s
            .model
            .track
            .flexible
            .as_mut()
            .and_then(|f| f.devices.first_mut())
        {
            g.sleepers = sleepers.clone();
        }
        let out = optimise_gain(&s, &E7_BANDS, &mut |_, _, _| {}).map_err(Failure::run)?;
        f3_variants.push(variant(layout, sleepers, &out));
    }
    write_file(
        &dir.join("f3_optimum.json"),
        serde_json::to_string_pretty(&f3)
            .map_err(|e| Failure::run(anyhow!(e)))?
            .as_bytes(),
    )
    .map_err(Failure::run)?;
    let v = e4_scenario.model.speed;
    let d = f2_continuous.sleeper_wavelength;
    let torsion_hz = torsion_frequency(e4_scenario);
    let mechanisms = mechanisms(e4_scenario, torsion_hz, peak_hz, v / d);
    let claims = evaluate_flexible(&FlexibleClaimRuns {
        discrete: e4,
        continuous: &e3,
        mechanisms: &mechanisms,
        speed: v,
        sleeper_spacing: d,
        torsion_frequency: torsion_hz,
        f3: &f3,
    });
    let c5_holds = claims.iter().any(|(id, r)| *id == ClaimId::C5 && r.holds);
    let family = FlexibleFamily {
        midspan_peak_hz: peak_hz,
        pinned_pinned_offset: (peak_hz - PINNED_PINNED_0_6_M) / PINNED_PINNED_0_6_M,
        midspan_peak_receptance: peak,
        sleeper_receptance_at_peak: sleeper_at_peak,
        f2,
        f2_continuous,
        claims,
        f3_max_reduction: cut,
        c5_holds,
        f3_variants,
        f3,
    };
    write_file(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&family)
            .map_err(|e| Failure::run(anyhow!(e)))?
            .as_bytes(),
    )
    .map_err(Failure::run)?;
    let section = report_section(&family, &f3_scenario);
    Ok((family, section))
}

/// The frequencies C3 tells torsion from on the flexible track \[Hz\]: the
/// wheelset's torsional mode `torsion_hz`, its vertical modes (their own
/// frequencies), the pinned-pinned resonance `pinned_pinned_hz` (F1's
/// peak) and sleeper passing `sleeper_passing_hz` (`v / d`).
fn mechanisms(
    s: &Scenario,
    torsion_hz: f64,
    pinned_pinned_hz: f64,
    sleeper_passing_hz: f64,
) -> Vec<Eigenmode> {
    let mut m = vec![
        Eigenmode::at_frequency("torsion", ModeKind::Torsional, torsion_hz),
        Eigenmode::at_frequency("pinned-pinned", ModeKind::Track, pinned_pinned_hz),
        Eigenmode::at_frequency("sleeper passing", ModeKind::Track, sleeper_passing_hz),
    ];
    for (i, spec) in s.model.wheelset.vertical.iter().enumerate() {
        if let Ok(mode) = railwear_model::Mode::new(spec, &format!("wheelset.vertical[{i}]")) {
            m.push(Eigenmode::at_frequency(
                &format!("z_{}", mode.name),
                ModeKind::Vertical,
                mode.frequency(),
            ));
        }
    }
    m
}

/// The frequency of the wheelset's first torsional mode of `s` \[Hz\]
/// (NaN without one).
fn torsion_frequency(s: &Scenario) -> f64 {
    s.model
        .wheelset
        .torsional
        .first()
        .and_then(|m| railwear_model::Mode::new(m, "wheelset.torsional[0]").ok())
        .map_or(f64::NAN, |m| m.frequency())
}

fn load(name: &str) -> Result<Scenario, Failure> {
    railwear_paper::catalogue::builtin(name)
        .ok_or_else(|| Failure::run(anyhow!("the built-in scenario {name} is missing")))
}

/// F2's spectrum of one run, its CSV and figure, and what it shows.
fn speed_result(
    dir: &Path,
    s: &Scenario,
    out: &RunOutput,
    pinned_pinned_hz: f64,
) -> Result<SpeedResult, Failure> {
    let v = s.model.speed;
    let spacing = s.run.output_spacing;
    let d = s
        .model
        .track
        .flexible
        .as_ref()
        .map_or(f64::NAN, |f| f.sleeper_spacing);
    let torsion_hz = torsion_frequency(s);
    let sp = Spectrum::of(&out.window.abrasion, spacing, 8);
    let wavelength: Vec<f64> = sp.wavenumber.iter().map(|q| 1.0 / q).collect();
    let mut csv = String::from("wavelength_m,amplitude_w_N\n");
    for (l, a) in wavelength.iter().zip(&sp.amplitude) {
        let _ = writeln!(csv, "{l},{a}");
    }
    let stem = format!("f2_spectrum_{}", s.name.trim_start_matches("flexible-"));
    write_file(&dir.join(format!("{stem}.csv")), csv.as_bytes()).map_err(Failure::run)?;
    let mechanisms = [
        ("torsion", v / torsion_hz),
        ("pinned-pinned", v / pinned_pinned_hz),
        ("sleeper", d),
    ];
    let labels: Vec<String> = mechanisms
        .iter()
        .map(|(what, l)| format!("{what} {:.0} mm", 1e3 * l))
        .collect();
    save(
        &Figure::abrasion_spectrum(
            format!("Spectrum of the abrasion rate w, {} ({v} m/s)", s.name),
            &wavelength,
            &sp.amplitude,
            mechanisms
                .iter()
                .zip(&labels)
                .map(|((_, x), label)| Marker { x: *x, label })
                .collect(),
        ),
        &dir.join(&stem),
    )
    .map_err(Failure::run)?;
    let dominant = sp.dominant_wavelength(0.02, 0.2);
    let nearest = dominant.and_then(|l| {
        mechanisms
            .iter()
            .filter(|(_, m)| m.is_finite())
            .min_by(|a, b| {
                (a.1.ln() - l.ln())
                    .abs()
                    .total_cmp(&(b.1.ln() - l.ln()).abs())
            })
            .map(|(what, _)| (*what).to_string())
    });
    Ok(SpeedResult {
        scenario: s.name.clone(),
        speed: v,
        abrasion_mean: out.summary.abrasion.mean,
        abrasion_max: out.summary.abrasion.max,
        dominant_short_wavelength: dominant,
        torsion_wavelength: v / torsion_hz,
        pinned_pinned_wavelength: v / pinned_pinned_hz,
        sleeper_wavelength: d,
        nearest_mechanism: nearest,
    })
}

/// REPORT.md's section on the flexible family.
fn report_section(f: &FlexibleFamily, f3_scenario: &Scenario) -> String {
    let mut md = String::from(
        "\n## The flexible track (TRACK.md F1-F3, `flexible/`)\n\n\
         A Rayleigh-Timoshenko rail on discrete pads, sleepers and ballast (TRACK.md's 60E1 \
         track, 24 bays of 20 elements, the extended wheelset, the DB irregularity).\n\n",
    );
    let _ = writeln!(
        md,
        "**F1** (`f1_receptance.{{csv,png}}`): the mid-span receptance peaks at {:.0} Hz, \
         {:+.2} % from the Timoshenko pinned-pinned frequency of a 0.6 m span ({PINNED_PINNED_0_6_M} Hz); \
         there |alpha| is {:.3e} m/N at mid-span and {:.3e} m/N above a sleeper.\n",
        f.midspan_peak_hz,
        100.0 * f.pinned_pinned_offset,
        f.midspan_peak_receptance,
        f.sleeper_receptance_at_peak
    );
    md.push_str(
        "**F2** (full FE, Radau5): the spectrum of the abrasion rate against wavelength \
         (`f2_spectrum_*.png`), with torsion `v / f_t`, pinned-pinned `v / f_pp` (F1's peak) \
         and sleeper passing `d` marked.\n\n\
         | run | v [m/s] | mean abs(w) [N] | max abs(w) [N] | dominant 0.02-0.2 m [mm] | nearest mechanism | torsion / pinned-pinned / sleeper [mm] |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for r in f.f2.iter().chain(std::iter::once(&f.f2_continuous)) {
        let _ = writeln!(
            md,
            "| {} | {} | {:.4} | {:.4} | {} | {} | {:.0} / {:.0} / {:.0} |",
            r.scenario,
            r.speed,
            r.abrasion_mean,
            r.abrasion_max,
            r.dominant_short_wavelength
                .map_or("-".to_string(), |l| format!("{:.1}", 1e3 * l)),
            r.nearest_mechanism.as_deref().unwrap_or("-"),
            1e3 * r.torsion_wavelength,
            1e3 * r.pinned_pinned_wavelength,
            1e3 * r.sleeper_wavelength
        );
    }
    let devices = f3_scenario.model.track.flexible.as_ref().map_or(0, |s| {
        s.devices.iter().map(|g| g.sleepers.len()).sum::<usize>()
    });
    let _ = writeln!(
        md,
        "\n**F3** (modal formulation to {F3_CUTOFF} Hz, Dormand-Prince rtol 1e-6; {devices} \
         devices, one under every sleeper of the window, each with its own current lag and \
         acceleration feedback on its sleeper; MCS over the common gain, {} evaluations, \
         {}): k_opt = {:.1} kg.\n",
        f.f3.evaluations, f.f3.stop_reason, f.f3.gain
    );
    md.push_str(
        "| track | max abs(w) [N] | cut of the max | cut of the mean | cut of the long waves | cut of the short waves |\n\
         |---|---|---|---|---|---|\n",
    );
    for c in &f.f3.comparison {
        let _ = writeln!(
            md,
            "| {} | {:.4} | {:.1} % | {:.1} % | {:.1} % | {:.1} % |",
            c.label,
            c.abrasion_max,
            100.0 * c.max_reduction,
            100.0 * c.mean_reduction,
            100.0 * c.long_wave_reduction,
            100.0 * c.short_wave_reduction
        );
    }
    md.push_str(
        "\nThe device layouts of TRACK.md F3, each with its own gain by MCS:\n\n\
         | layout | devices | k_opt [kg] | cut of the max | cut of the mean |\n\
         |---|---|---|---|---|\n",
    );
    for v in &f.f3_variants {
        let _ = writeln!(
            md,
            "| {} | {} | {:.1} | {:.1} % | {:.1} % |",
            v.layout,
            v.sleepers.len(),
            v.gain,
            100.0 * v.max_reduction,
            100.0 * v.mean_reduction
        );
    }
    md.push_str(
        "\nThe claims on this family, with the lumped families' criteria (`claims.json`, \
         preset `flexible`): `flexible-f2` on the discrete sleepers in E4's role, \
         `flexible-f2-continuous` (the same track with its pads, sleepers and ballast \
         smeared along the rail) in E3's, F3 in E7's; C4's runs at a tenth of the \
         irregularity have no flexible counterpart.\n\n\
         | claim | value | holds | measured beside it |\n|---|---|---|---|\n",
    );
    for (id, r) in &f.claims {
        let details: Vec<String> = r
            .details
            .iter()
            .map(|(k, v)| format!("{k} {v:.4}"))
            .collect();
        let _ = writeln!(
            md,
            "| {id} | {:.4} | {} | {} |",
            r.value,
            if r.holds { "yes" } else { "no" },
            details.join(", ")
        );
    }
    let _ = writeln!(
        md,
        "\nClaim C5 on the flexible track: the semi-active cut of the window max of abs(w) is \
         {:.1} %, {} the {:.0} % that counts as the paper's \"about 75 %\": C5 {} on this \
         track.",
        100.0 * f.f3_max_reduction,
        if f.c5_holds { "above" } else { "below" },
        100.0 * C5_REDUCTION,
        if f.c5_holds { "holds" } else { "does not hold" }
    );
    md
}
