//! Scenarios: a model, how to run it, and (for E7) what to optimise.

use std::path::{Path, PathBuf};

use railwear_methods::{BdfSettings, LinearSolver, MAX_BDF_ORDER, Method};
use railwear_model::{ControllerSpec, DeviceSpec, IrregularitySpec, ModelSpec};
use railwear_ode::{AbsTol, Options};
use serde::{Deserialize, Serialize};

use crate::SimError;

/// Most output samples of one run (`duration x speed / output_spacing`):
/// 1e8 rows of the time series are about 50 GB of CSV.
pub const MAX_SAMPLES: usize = 100_000_000;
/// Most output samples inside the evaluation window, which a run keeps in
/// memory for the summary and the figures (nine signals: 720 MB at 1e7).
pub const MAX_WINDOW_SAMPLES: usize = 10_000_000;
/// Most fixed steps of one run (`duration / step`).
pub const MAX_FIXED_STEPS: usize = 1_000_000_000;
/// Most simulations one optimisation may spend (`optimise.max_evaluations`,
/// `--evaluations`).
pub const MAX_EVALUATIONS: usize = 100_000;

/// Which integrator, at which settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct IntegratorSpec {
    /// The method (`rk4`, `dopri5`, `implicit-euler`, `cvode`).
    pub method: Method,
    /// Relative tolerance (adaptive methods) [-].
    pub rtol: f64,
    /// Scalar absolute tolerance; when absent, each state's absolute
    /// tolerance is `rtol` times its typical magnitude
    /// ([`Plant::state_scales`](railwear_model::Plant::state_scales)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atol: Option<f64>,
    /// Fixed step \[s\] (required for `rk4`; makes `implicit-euler` and
    /// `dopri5` take fixed steps).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
    /// CVODE's linear solver (`dense`, `band`, `klu`, `gmres`; default
    /// `dense`); only `cvode` uses it.
    #[serde(default, skip_serializing_if = "is_dense")]
    pub linear_solver: LinearSolver,
    /// CVODE's largest BDF order, 1 to 5 (default 5); only `cvode` uses it.
    /// Orders 3 to 5 are not A-stable: on the flexible track's lightly
    /// damped high-frequency modes a cap of 2 lets CVODE take the steps
    /// accuracy asks for (`docs/benchmarks.md`, flexible track).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_order: Option<u32>,
    /// CVODE's BDF stability limit detection (`CVodeSetStabLimDet`;
    /// default off); only `cvode` uses it.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub stability_limit_detection: bool,
}

/// Whether `l` is the default linear solver (left out of written scenarios).
fn is_dense(l: &LinearSolver) -> bool {
    *l == LinearSolver::Dense
}

impl IntegratorSpec {
    /// Dormand-Prince at `rtol`.
    #[must_use]
    pub fn adaptive(method: Method, rtol: f64) -> Self {
        Self {
            method,
            rtol,
            atol: None,
            step: None,
            linear_solver: LinearSolver::Dense,
            max_order: None,
            stability_limit_detection: false,
        }
    }

    /// A fixed-step method at step `h` \[s\].
    #[must_use]
    pub fn fixed(method: Method, h: f64) -> Self {
        Self {
            method,
            rtol: 1e-6,
            atol: None,
            step: Some(h),
            linear_solver: LinearSolver::Dense,
            max_order: None,
            stability_limit_detection: false,
        }
    }

    /// CVODE's settings beyond the options: linear solver, order cap,
    /// stability limit detection.
    #[must_use]
    pub fn bdf(&self) -> BdfSettings {
        BdfSettings {
            linear_solver: self.linear_solver,
            max_order: self.max_order,
            stability_limit_detection: self.stability_limit_detection,
        }
    }

    /// The integrator options for a plant whose states have typical
    /// magnitudes `scales`.
    #[must_use]
    pub fn options(&self, scales: &[f64]) -> Options {
        let atol = match self.atol {
            Some(a) => AbsTol::Scalar(a),
            None => AbsTol::PerComponent(scales.iter().map(|s| self.rtol * s).collect()),
        };
        let mut o = Options::default().with_rtol(self.rtol).with_atol(atol);
        if let Some(h) = self.step {
            o = o.with_fixed_step(h);
        }
        o
    }
}

/// How a scenario is run and evaluated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct RunSpec {
    /// Simulated time \[s\] (paper: 0.5 s, 7.5 m at 15 m/s).
    pub duration: f64,
    /// Spacing of the output samples along the track \[m\] (default 1e-3).
    pub output_spacing: f64,
    /// The evaluation window along the track, `[start, end]` \[m\] (paper: 5-7 m).
    #[serde(deserialize_with = "window_exactly")]
    pub window: [f64; 2],
    /// The integrator.
    pub integrator: IntegratorSpec,
}

/// Run settings given beside a scenario (the command line's flags, the
/// Python keywords) that replace the scenario's own: `None` keeps it.
/// Values are applied as given; [`Scenario::validate_run`] checks them.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunOverrides {
    /// The integration method.
    pub method: Option<Method>,
    /// CVODE's linear solver.
    pub linear_solver: Option<LinearSolver>,
    /// CVODE's largest BDF order (1 to 5).
    pub max_order: Option<u32>,
    /// CVODE's stability limit detection.
    pub stability_limit_detection: Option<bool>,
    /// Relative tolerance \[-\].
    pub rtol: Option<f64>,
    /// Absolute tolerance, one value for every state \[state units\].
    pub atol: Option<f64>,
    /// Fixed step \[s\].
    pub step: Option<f64>,
    /// Output spacing along the track \[m\].
    pub output_spacing: Option<f64>,
    /// Simulated time \[s\].
    pub duration: Option<f64>,
}

impl RunSpec {
    /// `self` with the settings that `o` gives replaced.
    pub fn apply(&mut self, o: &RunOverrides) {
        let i = &mut self.integrator;
        if let Some(m) = o.method {
            i.method = m;
        }
        if let Some(l) = o.linear_solver {
            i.linear_solver = l;
        }
        if o.max_order.is_some() {
            i.max_order = o.max_order;
        }
        if let Some(on) = o.stability_limit_detection {
            i.stability_limit_detection = on;
        }
        if let Some(r) = o.rtol {
            i.rtol = r;
        }
        if o.atol.is_some() {
            i.atol = o.atol;
        }
        if o.step.is_some() {
            i.step = o.step;
        }
        if let Some(s) = o.output_spacing {
            self.output_spacing = s;
        }
        if let Some(d) = o.duration {
            self.duration = d;
        }
    }
}

/// `run.window` as exactly two numbers.
fn window_exactly<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    railwear_model::fixed::exactly(d, "run.window", "[start, end] in m")
}

/// `optimise.gain_bounds` as exactly two numbers.
fn gain_bounds_exactly<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    railwear_model::fixed::exactly(d, "optimise.gain_bounds", "[lower, upper] in kg")
}

impl Default for RunSpec {
    fn default() -> Self {
        Self {
            duration: 0.5,
            output_spacing: 1e-3,
            window: [5.0, 7.0],
            integrator: IntegratorSpec::adaptive(Method::Dopri5, 1e-8),
        }
    }
}

/// What E7 optimises: the acceleration-feedback gain `k_opt` of the devices.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct OptimiseSpec {
    /// Bounds of `k_opt` \[kg\], `[lower, upper]`.
    #[serde(deserialize_with = "gain_bounds_exactly")]
    pub gain_bounds: [f64; 2],
    /// Evaluation budget of the optimiser (0 = MCS's default, 50 n^2).
    #[serde(default)]
    pub max_evaluations: usize,
}

impl OptimiseSpec {
    /// Checks the bounds (finite, lower < upper) and the budget (at most
    /// [`MAX_EVALUATIONS`]).
    ///
    /// # Errors
    /// [`SimError::Setting`] naming `optimise.gain_bounds` or
    /// `optimise.max_evaluations`.
    pub fn validate(&self) -> Result<(), SimError> {
        let [lo, hi] = self.gain_bounds;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(SimError::Setting {
                key: "optimise.gain_bounds",
                message: format!(
                    "[{lo}, {hi}] is not a range: expected [lower, upper] in kg, both finite, \
                     lower < upper"
                ),
            });
        }
        if self.max_evaluations > MAX_EVALUATIONS {
            return Err(SimError::Setting {
                key: "optimise.max_evaluations",
                message: format!(
                    "{} simulations is past the limit of {MAX_EVALUATIONS} (each is a full run)",
                    self.max_evaluations
                ),
            });
        }
        Ok(())
    }

    /// Bounds `[lower, upper]` of k_opt \[kg\] and a budget (0 = MCS's default).
    #[must_use]
    pub fn new(gain_bounds: [f64; 2], max_evaluations: usize) -> Self {
        Self {
            gain_bounds,
            max_evaluations,
        }
    }
}

/// A scenario: a model, a run, and optionally an optimisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct Scenario {
    /// Short name, such as `paper-e4`.
    pub name: String,
    /// What the scenario is, in a sentence.
    #[serde(default)]
    pub description: String,
    /// How to run it.
    pub run: RunSpec,
    /// What to optimise (E7 only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimise: Option<OptimiseSpec>,
    /// The model.
    pub model: ModelSpec,
}

/// `device` with acceleration feedback at gain `gain` \[kg\].
#[must_use]
pub fn with_gain(device: &DeviceSpec, gain: f64) -> DeviceSpec {
    let mut d = device.clone();
    d.controller = ControllerSpec::AccelerationFeedback { gain };
    d
}

/// The sections (tables and keys) a scenario may have at its top level and
/// under `[model]` and `[run]`.
const SECTIONS: [(&str, &[&str]); 3] = [
    ("", &["name", "description", "run", "optimise", "model"]),
    (
        "model",
        &[
            "speed",
            "wheelset",
            "track",
            "contact",
            "creep",
            "irregularity",
        ],
    ),
    (
        "run",
        &["duration", "output_spacing", "window", "integrator"],
    ),
];

/// The first unknown section or key at the top level, under `[model]` or
/// under `[run]` of a scenario text that is valid TOML: "unknown section
/// `[modle]` at line 13: expected one of name, description, run, optimise,
/// model". `None` when all are known (or the text is not TOML at all).
fn unknown_section(text: &str) -> Option<String> {
    let table: toml::Table = text.parse().ok()?;
    for (parent, known) in SECTIONS {
        let here = if parent.is_empty() {
            &table
        } else {
            match table.get(parent).and_then(toml::Value::as_table) {
                Some(t) => t,
                None => continue,
            }
        };
        if let Some(key) = here.keys().find(|k| !known.contains(&k.as_str())) {
            let path = if parent.is_empty() {
                key.clone()
            } else {
                format!("{parent}.{key}")
            };
            let header = format!("[{path}");
            let line = text
                .lines()
                .position(|l| {
                    let l = l.trim_start().trim_start_matches('[');
                    let t = l.trim_start();
                    t.starts_with(&format!("{path}]"))
                        || t.starts_with(&format!("{path}."))
                        || (t.starts_with(key.as_str())
                            && t[key.len()..].trim_start().starts_with('='))
                })
                .map_or(String::new(), |i| format!(" at line {}", i + 1));
            let kind = if here.get(key).is_some_and(toml::Value::is_table) {
                format!("section `{header}]`")
            } else {
                format!("key `{path}`")
            };
            return Some(format!(
                "unknown {kind}{line}: expected one of {}",
                known.join(", ")
            ));
        }
    }
    None
}

/// A parser error inside an internally tagged table (`support`,
/// `irregularity`, `psd`) moved to the offending line. serde reads such a
/// table whole before it knows its variant, so the TOML parser can only
/// point at the table's header; the unknown key, or the key whose value
/// has the wrong type or is an unknown variant, is found again in the
/// table's lines (and its sub-tables') from what the message names.
/// `None` when the error is not at a header or nothing matches.
fn locate_in_tagged_table(text: &str, err: &toml::de::Error) -> Option<String> {
    let start = err.span()?.start;
    let lines: Vec<&str> = text.lines().collect();
    let header_index = text.get(..start)?.matches('\n').count();
    let header = lines.get(header_index)?.trim();
    let path = header.strip_prefix('[')?.trim_end_matches(']').trim();
    let message = err.message().trim();
    // What to look for: a key (`unknown field `x``) or a value.
    let between = |open: &str, close: char| -> Option<String> {
        let rest = &message[message.find(open)? + open.len()..];
        Some(rest[..rest.find(close)?].to_string())
    };
    let (key, value) = if let Some(k) = between("unknown field `", '`') {
        (Some(k), None)
    } else if let Some(v) = between("unknown variant `", '`') {
        (None, Some(format!("\"{v}\"")))
    } else if let Some(v) = between("invalid type: string \"", '"') {
        (None, Some(format!("\"{v}\"")))
    } else if let Some(v) = ["boolean `", "integer `", "floating point `"]
        .iter()
        .find_map(|p| between(&format!("invalid type: {p}"), '`'))
    {
        (None, Some(v))
    } else {
        return None;
    };
    let mut table = path.to_string();
    for (i, line) in lines.iter().enumerate().skip(header_index + 1) {
        let l = line.trim();
        if let Some(sub) = l.strip_prefix('[') {
            let sub = sub.trim_start_matches('[').trim_end_matches(']').trim();
            if !sub.starts_with(&format!("{path}.")) {
                break;
            }
            table = sub.to_string();
            continue;
        }
        let Some((k, v)) = l.split_once('=') else {
            continue;
        };
        let (k, v) = (k.trim(), v.trim());
        let hit = match (&key, &value) {
            (Some(want), _) => k == want,
            (None, Some(want)) => v == want || v.starts_with(&format!("{want} ")),
            _ => false,
        };
        if hit {
            return Some(format!(
                "TOML parse error at line {}, at `{l}`: `{table}.{k}`: {message}",
                i + 1
            ));
        }
    }
    None
}

/// The sleepers under the evaluation window `[a, b]` (distance run \[m\])
/// of a run of `duration` at `speed` on the flexible track `spec`, with the
/// wheel placed by [`wheel_start`](crate::wheel_start), and one more
/// sleeper on each side (end sleepers excluded).
///
/// # Errors
/// As [`wheel_start`](crate::wheel_start).
pub fn window_sleepers(
    spec: &railwear_model::flexible::FlexibleTrackSpec,
    speed: f64,
    duration: f64,
    window: [f64; 2],
) -> Result<Vec<usize>, SimError> {
    let d = spec.sleeper_spacing;
    let x0 = crate::wheel_start(spec.bays, d, duration * speed)?;
    let lo = ((x0 + window[0]) / d).floor() as usize;
    let hi = ((x0 + window[1]) / d).ceil() as usize;
    Ok((lo.saturating_sub(1).max(1)..=(hi + 1).min(spec.bays - 1)).collect())
}

impl Scenario {
    /// A scenario built in code.
    #[must_use]
    pub fn custom(
        name: &str,
        run: RunSpec,
        optimise: Option<OptimiseSpec>,
        model: ModelSpec,
    ) -> Self {
        Self {
            name: name.to_string(),
            description: String::new(),
            run,
            optimise,
            model,
        }
    }

    /// Reads a scenario file (TOML). A relative profile path in it is
    /// resolved against the file's folder.
    ///
    /// # Errors
    /// [`SimError::Io`] or [`SimError::ScenarioFile`] naming the key and line.
    pub fn from_file(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::io(path, &e))?;
        let mut s = Self::from_toml(&text).map_err(|e| match e {
            SimError::ScenarioFile { message, .. } => SimError::ScenarioFile {
                path: path.to_path_buf(),
                message,
            },
            other => other,
        })?;
        if let IrregularitySpec::Profile { path: p, .. } = &mut s.model.irregularity
            && p.is_relative()
        {
            let base = path.parent().unwrap_or_else(|| Path::new("."));
            *p = base.join(&*p);
        }
        Ok(s)
    }

    /// Reads a scenario from TOML text.
    ///
    /// # Errors
    /// [`SimError::ScenarioFile`] naming the unknown or misspelt key, the
    /// missing field or the wrong type, with its line.
    pub fn from_toml(text: &str) -> Result<Self, SimError> {
        toml::from_str(text).map_err(|e| SimError::ScenarioFile {
            path: PathBuf::from("<text>"),
            // A misspelt section (`[modle]`) makes the parser report a
            // missing field of the table it should have been part of; the
            // unknown name itself is the better message.
            message: unknown_section(text)
                .or_else(|| locate_in_tagged_table(text, &e))
                .unwrap_or_else(|| e.to_string()),
        })
    }

    /// The scenario as TOML.
    ///
    /// # Errors
    /// [`SimError::ScenarioFile`] if a value cannot be written.
    pub fn to_toml(&self) -> Result<String, SimError> {
        toml::to_string(self).map_err(|e| SimError::ScenarioFile {
            path: PathBuf::from("<text>"),
            message: e.to_string(),
        })
    }

    /// Checks the run settings.
    ///
    /// # Errors
    /// [`SimError::Run`] naming the setting.
    pub fn validate_run(&self) -> Result<(), SimError> {
        let r = &self.run;
        let positive = |key, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(SimError::Run {
                    key,
                    value,
                    valid: "a finite number > 0",
                })
            }
        };
        positive("run.duration", r.duration)?;
        positive("run.output_spacing", r.output_spacing)?;
        positive("run.integrator.rtol", r.integrator.rtol)?;
        if let Some(a) = r.integrator.atol {
            positive("run.integrator.atol", a)?;
        }
        if let Some(h) = r.integrator.step {
            positive("run.integrator.step", h)?;
        }
        let method = r.integrator.method;
        if method.needs_fixed_step() && r.integrator.step.is_none() {
            return Err(SimError::Setting {
                key: "run.integrator.step",
                message: format!(
                    "integrator `{method}` takes fixed steps: give the step [s] (--dt on the command line)"
                ),
            });
        }
        if method == Method::Cvode && r.integrator.step.is_some() {
            return Err(SimError::Setting {
                key: "run.integrator.step",
                message: "integrator `cvode` always adapts its step: a fixed step does not \
                          apply to it (remove run.integrator.step or --dt)"
                    .to_string(),
            });
        }
        if method == Method::Rk4 && r.integrator.atol.is_some() {
            return Err(SimError::Setting {
                key: "run.integrator.atol",
                message: "integrator `rk4` takes fixed steps and uses no tolerance: remove \
                          run.integrator.atol or --atol"
                    .to_string(),
            });
        }
        if method != Method::Cvode && r.integrator.linear_solver != LinearSolver::Dense {
            return Err(SimError::Setting {
                key: "run.integrator.linear_solver",
                message: format!(
                    "the linear solver `{}` applies to integrator `cvode` only, not `{method}`",
                    r.integrator.linear_solver
                ),
            });
        }
        if let Some(q) = r.integrator.max_order
            && !(1..=MAX_BDF_ORDER).contains(&q)
        {
            return Err(SimError::Run {
                key: "run.integrator.max_order",
                value: f64::from(q),
                valid: "a BDF order from 1 to 5",
            });
        }
        if method != Method::Cvode
            && (r.integrator.max_order.is_some() || r.integrator.stability_limit_detection)
        {
            let key = if r.integrator.max_order.is_some() {
                "run.integrator.max_order"
            } else {
                "run.integrator.stability_limit_detection"
            };
            return Err(SimError::Setting {
                key,
                message: format!("applies to integrator `cvode` only, not `{method}`"),
            });
        }
        let [a, b] = r.window;
        if !(a.is_finite() && b.is_finite() && a < b) {
            return Err(SimError::Run {
                key: "run.window",
                value: a,
                valid: "[start, end] with start < end [m]",
            });
        }
        let samples = r.duration * self.model.speed / r.output_spacing;
        if samples.is_nan() || samples > MAX_SAMPLES as f64 {
            return Err(SimError::Setting {
                key: "run.output_spacing",
                message: format!(
                    "{samples:.3e} output samples over the run (duration x speed / spacing) \
                     is past the limit of {MAX_SAMPLES:.0e}: use a larger spacing or a shorter run"
                ),
            });
        }
        let distance = r.duration * self.model.speed;
        let in_window = (b.min(distance) - a.max(0.0)).max(0.0) / r.output_spacing;
        if in_window.is_nan() || in_window > MAX_WINDOW_SAMPLES as f64 {
            return Err(SimError::Setting {
                key: "run.window",
                message: format!(
                    "{in_window:.3e} samples in the window (kept in memory for the summary) \
                     is past the limit of {MAX_WINDOW_SAMPLES:.0e}: use a shorter window or a \
                     larger output spacing"
                ),
            });
        }
        if let Some(h) = r.integrator.step {
            // The output interval in time: the spacing along the track over
            // the speed. Methods with dense output (dopri5, radau5)
            // interpolate the samples and keep their step; the others end a
            // step on every sample.
            let interval = r.output_spacing / self.model.speed;
            let lands_on_outputs = matches!(method, Method::Rk4 | Method::ImplicitEuler);
            if lands_on_outputs && h > interval * (1.0 + 1e-12) {
                return Err(SimError::Setting {
                    key: "run.integrator.step",
                    message: format!(
                        "the fixed step {h} s is longer than the output interval {interval:e} s \
                         (run.output_spacing / speed); `{method}` ends a step on every output \
                         sample, so the step would be shortened to it: give a step of at most {interval:e} s, \
                         or a larger output spacing"
                    ),
                });
            }
            let steps = r.duration / h;
            if steps.is_nan() || steps > MAX_FIXED_STEPS as f64 {
                return Err(SimError::Setting {
                    key: "run.integrator.step",
                    message: format!(
                        "{steps:.3e} fixed steps over the run is past the limit of \
                         {MAX_FIXED_STEPS:.0e}: use a larger step or a shorter run"
                    ),
                });
            }
        }
        if let Some(o) = &self.optimise {
            o.validate()?;
        }
        Ok(())
    }
}
