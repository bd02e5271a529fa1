//! The study description (TOML), its expansion into cases, and the
//! evaluation of one case.

use railwear_model::{IrregularitySpec, Plant};
use railwear_paper::calibration::{self, Family, Margins};
use railwear_sim::{RunSpec, Scenario, run_plant};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::SweepError;

/// The most cases a study may expand to (a guard against a typo such as
/// `points = 1e9`; a study this large would be split into several).
pub const MAX_CASES: usize = 100_000_000;

/// The quantities a `claims` study can record per case: the claims'
/// margins (positive: the claim holds; `railwear_paper::calibration::Margins`)
/// and E7's optimum (`gain` k_opt \[kg\], `reduction` of the window max of
/// |w| [-]).
pub const CLAIM_QUANTITIES: [&str; 7] = ["c1", "c2", "c3", "c5", "c6", "gain", "reduction"];

/// The statistics of a run's summary a `simulate` study can record, by their
/// path in `summary.json` (`railwear simulate`): window statistics of the
/// abrasion rate w \[N\] and the wear number W \[J/m\], dominant short
/// wavelengths \[m\], contact loss, the window's range of the normal force
/// \[N\] and the irregularity \[m\], and the integrator's counters. The wall
/// time is not among them: it is not reproducible.
pub const SIMULATE_STATISTICS: [&str; 27] = [
    "abrasion.mean",
    "abrasion.max",
    "abrasion.rms",
    "abrasion.negative_fraction",
    "abrasion.samples",
    "wear_number.mean",
    "wear_number.max",
    "wear_number.rms",
    "wear_number.negative_fraction",
    "wear_number.samples",
    "dominant_wavelength_creepage",
    "dominant_wavelength_wear_number",
    "dominant_wavelength_abrasion",
    "contact_loss_events",
    "contact_loss_fraction",
    "normal_force_range.0",
    "normal_force_range.1",
    "irregularity_range.0",
    "irregularity_range.1",
    "samples",
    "statistics.steps",
    "statistics.rejected_steps",
    "statistics.rhs_evaluations",
    "statistics.jacobian_evaluations",
    "statistics.lu_factorisations",
    "statistics.newton_iterations",
    "statistics.linear_solves",
];

/// What each case evaluates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// The claims' margins from E3, E4 and (with `e7_budget` > 0) an E7
    /// optimisation of the family (`railwear_paper::calibration::margins`).
    Claims,
    /// One run of the base scenario (`railwear simulate`), recording
    /// statistics of its summary.
    Simulate,
}

/// The base every case starts from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Base {
    /// A model family (`paper`, `extended`, `paper-defaults`,
    /// `extended-defaults`): the model and E7's device; for `claims`.
    #[serde(default)]
    pub family: Option<String>,
    /// A built-in scenario or a scenario file; for `simulate`.
    #[serde(default)]
    pub scenario: Option<String>,
}

/// What to evaluate and record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Evaluate {
    /// The evaluation.
    pub kind: Kind,
    /// E7's budget of simulations per case (`claims`; 0: no E7, C5 not evaluated).
    #[serde(default)]
    pub e7_budget: usize,
    /// The quantities recorded per case ([`CLAIM_QUANTITIES`] or
    /// [`SIMULATE_STATISTICS`]), the table's columns in this order.
    pub record: Vec<String>,
}

/// The irregularity seeds: `from..=to`, or a list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Seeds {
    /// First seed of a range.
    #[serde(default)]
    pub from: Option<u64>,
    /// Last seed of a range (inclusive).
    #[serde(default)]
    pub to: Option<u64>,
    /// The seeds, instead of a range.
    #[serde(default)]
    pub list: Option<Vec<u64>>,
}

/// A linearly spaced grid `from..=to` of `points` values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values (at least 2).
    pub points: usize,
}

/// One parameter varied over the cases: a list, a grid, or seeded random
/// draws inside a range (uniform, or uniform in the logarithm).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vary {
    /// The parameter (`railwear_paper::calibration::PARAMETERS`, e.g. `track.mass`).
    pub key: String,
    /// The values, in this order.
    #[serde(default)]
    pub values: Option<Vec<f64>>,
    /// A grid.
    #[serde(default)]
    pub grid: Option<Grid>,
    /// Random draws uniform in `[lower, upper]`, one per case.
    #[serde(default)]
    pub uniform: Option<[f64; 2]>,
    /// Random draws with `ln(value)` uniform in `[ln lower, ln upper]`.
    #[serde(default)]
    pub log_uniform: Option<[f64; 2]>,
    /// Random draws inside the parameter's calibration range
    /// (`railwear_paper::calibration::PARAMETERS`), uniform (in the
    /// logarithm for the parameters searched on a log scale).
    #[serde(default)]
    pub range: bool,
}

/// The study file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// Short name.
    pub name: String,
    /// What the study is, in a sentence.
    #[serde(default)]
    pub description: String,
    /// Seed of the random parameter draws (not of the irregularity: see `[seeds]`).
    #[serde(default)]
    pub seed: u64,
    /// Number of random draws when any parameter is drawn (the draws are one
    /// dimension of the cases, innermost).
    #[serde(default)]
    pub draws: usize,
    /// The base.
    pub base: Base,
    /// The evaluation.
    pub evaluate: Evaluate,
    /// Run settings (`claims`: the default run of `railwear calibrate` when
    /// absent; `simulate`: the scenario's own).
    #[serde(default)]
    pub run: Option<RunSpec>,
    /// The irregularity seeds (outermost dimension); the base's own seed when absent.
    #[serde(default)]
    pub seeds: Option<Seeds>,
    /// The parameters varied, grids and lists in this order (each a
    /// dimension, the first outermost), then the random draws.
    #[serde(default)]
    pub vary: Vec<Vary>,
}

#[derive(Debug, Clone, PartialEq)]
enum Axis {
    Values(Vec<f64>),
    Uniform(f64, f64),
    LogUniform(f64, f64),
}

/// One case: its stable id, its irregularity seed and parameter values.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// The id: the case's index in the study's expansion (seeds outermost,
    /// then the grids and lists in the file's order, then the random draws).
    pub id: usize,
    /// The irregularity seed (`None`: the base's own, or no random irregularity).
    pub seed: Option<u64>,
    /// The varied parameters' values, in the study's order.
    pub params: Vec<f64>,
}

/// A parsed, checked study.
#[derive(Debug, Clone)]
pub struct Study {
    file: StudyFile,
    family: Family,
    scenario: Option<Scenario>,
    run: RunSpec,
    seeds: Vec<Option<u64>>,
    axes: Vec<Axis>,
    cases: usize,
    digest: String,
}

fn input(key: &str, reason: impl Into<String>) -> SweepError {
    SweepError::Study {
        key: key.to_string(),
        reason: reason.into(),
    }
}

/// FNV-1a, 64 bit: a short, stable fingerprint of the study (a published
/// algorithm, not a library's hasher, which may change between versions).
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// SplitMix64 (Steele, Lea & Flood 2014): one step.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn finite(key: &str, x: f64) -> Result<f64, SweepError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(input(key, format!("{x} is not a finite number")))
    }
}

impl Study {
    /// Parses and checks a study; every key, value and parameter is checked
    /// here, before any case runs.
    ///
    /// # Errors
    /// [`SweepError::Toml`] for a file that does not parse, [`SweepError::Study`]
    /// naming the offending key and the valid values otherwise.
    pub fn from_toml(text: &str) -> Result<Self, SweepError> {
        let file: StudyFile = toml::from_str(text).map_err(|e| SweepError::Toml(e.to_string()))?;
        Self::new(file)
    }

    /// Checks `file` and expands its dimensions.
    ///
    /// # Errors
    /// As [`from_toml`](Self::from_toml).
    pub fn new(file: StudyFile) -> Result<Self, SweepError> {
        let (family, scenario) = match (file.evaluate.kind, &file.base.family, &file.base.scenario)
        {
            (Kind::Claims, Some(name), None) => {
                let model = railwear_model::presets::by_name(name);
                let device = railwear_model::presets::device(name);
                match (model, device) {
                    (Some(model), Some(device)) => (Family { model, device }, None),
                    _ => {
                        return Err(input(
                            "base.family",
                            format!(
                                "unknown family `{name}`: expected one of {}",
                                railwear_model::presets::NAMES.join(", ")
                            ),
                        ));
                    }
                }
            }
            (Kind::Simulate, None, Some(name)) => {
                let s = railwear_paper::catalogue::load(name)
                    .map_err(|e| input("base.scenario", e.to_string()))?;
                // The device of a family is only E7's; a simulated scenario
                // carries its devices in its model.
                let device = railwear_model::presets::device("paper")
                    .ok_or_else(|| input("base.scenario", "no default device"))?;
                (
                    Family {
                        model: s.model.clone(),
                        device,
                    },
                    Some(s),
                )
            }
            (Kind::Claims, _, _) => {
                return Err(input(
                    "base",
                    "a claims study needs `family` (and no `scenario`)",
                ));
            }
            (Kind::Simulate, _, _) => {
                return Err(input(
                    "base",
                    "a simulate study needs `scenario` (and no `family`)",
                ));
            }
        };
        let run = match (&file.run, &scenario) {
            (Some(r), _) => r.clone(),
            (None, Some(s)) => s.run.clone(),
            (None, None) => RunSpec::default(),
        };
        {
            let mut probe = scenario.clone().unwrap_or_else(|| {
                Scenario::custom("study", run.clone(), None, family.model.clone())
            });
            probe.run = run.clone();
            probe
                .validate_run()
                .map_err(|e| input("run", e.to_string()))?;
        }
        let valid: &[&str] = match file.evaluate.kind {
            Kind::Claims => &CLAIM_QUANTITIES,
            Kind::Simulate => &SIMULATE_STATISTICS,
        };
        if file.evaluate.record.is_empty() {
            return Err(input("evaluate.record", "records nothing"));
        }
        for (i, r) in file.evaluate.record.iter().enumerate() {
            if !valid.contains(&r.as_str()) {
                return Err(input(
                    "evaluate.record",
                    format!(
                        "unknown quantity `{r}`: expected one of {}",
                        valid.join(", ")
                    ),
                ));
            }
            if file.evaluate.record[..i].contains(r) {
                return Err(input("evaluate.record", format!("`{r}` is recorded twice")));
            }
        }
        if file.evaluate.kind == Kind::Simulate && file.evaluate.e7_budget > 0 {
            return Err(input(
                "evaluate.e7_budget",
                "only a claims study runs E7: expected 0",
            ));
        }
        let needs_e7 = file
            .evaluate
            .record
            .iter()
            .any(|r| matches!(r.as_str(), "c5" | "gain" | "reduction"));
        if needs_e7 && file.evaluate.e7_budget == 0 {
            return Err(input(
                "evaluate.e7_budget",
                "c5, gain and reduction come from E7: expected at least 1",
            ));
        }
        let seeds: Vec<Option<u64>> = match &file.seeds {
            None => vec![None],
            Some(s) => match (s.from, s.to, &s.list) {
                (Some(a), Some(b), None) if a <= b => (a..=b).map(Some).collect(),
                (Some(a), Some(b), None) => {
                    return Err(input(
                        "seeds",
                        format!("from = {a} is past to = {b}: expected from <= to"),
                    ));
                }
                (None, None, Some(l)) if !l.is_empty() => {
                    for (i, x) in l.iter().enumerate() {
                        if l[..i].contains(x) {
                            return Err(input("seeds.list", format!("seed {x} appears twice")));
                        }
                    }
                    l.iter().copied().map(Some).collect()
                }
                _ => {
                    return Err(input(
                        "seeds",
                        "expected `from` and `to`, or a non-empty `list`",
                    ));
                }
            },
        };
        if file.seeds.is_some()
            && !matches!(family.model.irregularity, IrregularitySpec::Spectrum { .. })
        {
            return Err(input(
                "seeds",
                "the base's irregularity is not a random spectrum: it has no seed",
            ));
        }
        let mut axes = Vec::with_capacity(file.vary.len());
        let mut random = false;
        for (i, v) in file.vary.iter().enumerate() {
            let key = format!("vary.{}", v.key);
            if file.vary[..i].iter().any(|w| w.key == v.key) {
                return Err(input(&key, "varied twice"));
            }
            if file.evaluate.kind == Kind::Simulate && v.key.starts_with("device.") {
                return Err(input(
                    &key,
                    "E7's device is not part of a simulated scenario: vary it in a claims study",
                ));
            }
            let current =
                calibration::get(&family, &v.key).map_err(|e| input(&key, e.to_string()))?;
            let given = usize::from(v.values.is_some())
                + usize::from(v.grid.is_some())
                + usize::from(v.uniform.is_some())
                + usize::from(v.log_uniform.is_some())
                + usize::from(v.range);
            if given != 1 {
                return Err(input(
                    &key,
                    "expected exactly one of values, grid, uniform, log_uniform, range = true",
                ));
            }
            let axis = if let Some(values) = &v.values {
                if values.is_empty() {
                    return Err(input(&key, "values is empty"));
                }
                for x in values {
                    finite(&key, *x)?;
                }
                Axis::Values(values.clone())
            } else if let Some(g) = v.grid {
                finite(&key, g.from)?;
                finite(&key, g.to)?;
                if g.points < 2 {
                    return Err(input(
                        &key,
                        format!(
                            "grid.points = {} is out of range: expected at least 2",
                            g.points
                        ),
                    ));
                }
                let n = (g.points - 1) as f64;
                Axis::Values(
                    (0..g.points)
                        .map(|k| g.from + (g.to - g.from) * (k as f64 / n))
                        .collect(),
                )
            } else if let Some([a, b]) = v.uniform {
                if finite(&key, a)? >= finite(&key, b)? {
                    return Err(input(
                        &key,
                        format!("uniform = [{a}, {b}]: expected lower < upper"),
                    ));
                }
                Axis::Uniform(a, b)
            } else if let Some([a, b]) = v.log_uniform {
                if finite(&key, a)? <= 0.0 || a >= finite(&key, b)? {
                    return Err(input(
                        &key,
                        format!("log_uniform = [{a}, {b}]: expected 0 < lower < upper"),
                    ));
                }
                Axis::LogUniform(a, b)
            } else {
                let p = calibration::parameter(&v.key)
                    .ok_or_else(|| input(&key, "has no calibration range"))?;
                if p.log {
                    Axis::LogUniform(p.lower, p.upper)
                } else {
                    Axis::Uniform(p.lower, p.upper)
                }
            };
            // Every value of a list or grid must apply to the family.
            if let Axis::Values(values) = &axis {
                for x in values {
                    let mut f = family.clone();
                    calibration::set(&mut f, &v.key, *x).map_err(|e| input(&key, e.to_string()))?;
                }
            } else {
                random = true;
                let mut f = family.clone();
                calibration::set(&mut f, &v.key, current)
                    .map_err(|e| input(&key, e.to_string()))?;
            }
            axes.push(axis);
        }
        if random && file.draws == 0 {
            return Err(input(
                "draws",
                "parameters are drawn at random: expected draws >= 1",
            ));
        }
        if !random && file.draws > 0 {
            return Err(input(
                "draws",
                format!(
                    "draws = {} but no parameter is drawn at random: expected 0",
                    file.draws
                ),
            ));
        }
        let mut cases = seeds.len();
        for a in &axes {
            if let Axis::Values(v) = a {
                cases = cases.saturating_mul(v.len());
            }
        }
        if random {
            cases = cases.saturating_mul(file.draws);
        }
        if cases > MAX_CASES {
            return Err(input(
                "vary",
                format!("the study expands to {cases} cases: expected at most {MAX_CASES}"),
            ));
        }
        let canonical = serde_json::to_vec(&file).map_err(|e| input("study", e.to_string()))?;
        let digest = format!("{:016x}", fnv1a(&canonical));
        Ok(Self {
            file,
            family,
            scenario,
            run,
            seeds,
            axes,
            cases,
            digest,
        })
    }

    /// The study as written.
    #[must_use]
    pub fn file(&self) -> &StudyFile {
        &self.file
    }

    /// Number of cases.
    #[must_use]
    pub fn len(&self) -> usize {
        self.cases
    }

    /// Whether the study has no case (never: every dimension has at least one value).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.cases == 0
    }

    /// A fingerprint of the study (16 hex digits, FNV-1a of its canonical
    /// form): records carry it so that records of another study are refused.
    #[must_use]
    pub fn digest(&self) -> &str {
        &self.digest
    }

    /// The varied parameters' keys, in the study's order.
    pub fn parameter_keys(&self) -> impl Iterator<Item = &str> {
        self.file.vary.iter().map(|v| v.key.as_str())
    }

    /// The recorded quantities, in the study's order.
    #[must_use]
    pub fn quantities(&self) -> &[String] {
        &self.file.evaluate.record
    }

    /// Case `id`: a pure function of the study and `id`.
    ///
    /// # Errors
    /// [`SweepError::NoSuchCase`] for `id >= len()`.
    pub fn case(&self, id: usize) -> Result<Case, SweepError> {
        if id >= self.cases {
            return Err(SweepError::NoSuchCase {
                id,
                cases: self.cases,
            });
        }
        // Mixed radix, the last dimension fastest.
        let mut rest = id;
        let draws = if self.file.draws > 0 {
            self.file.draws
        } else {
            1
        };
        rest /= draws;
        let mut index = vec![0usize; self.axes.len()];
        for (k, a) in self.axes.iter().enumerate().rev() {
            if let Axis::Values(v) = a {
                index[k] = rest % v.len();
                rest /= v.len();
            }
        }
        let seed = self.seeds[rest % self.seeds.len()];
        // The draws: ChaCha8 seeded through SplitMix64 from the study's seed
        // and the case id, one double of 53 bits per drawn parameter in the
        // study's order.
        let mut state = self.file.seed ^ splitmix(&mut (id as u64));
        let mut bytes = [0u8; 32];
        for chunk in bytes.chunks_exact_mut(8) {
            chunk.copy_from_slice(&splitmix(&mut state).to_le_bytes());
        }
        let mut rng = ChaCha8Rng::from_seed(bytes);
        let mut unit = || (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        let params = self
            .axes
            .iter()
            .zip(&index)
            .map(|(a, &i)| match a {
                Axis::Values(v) => v[i],
                Axis::Uniform(lo, hi) => lo + (hi - lo) * unit(),
                Axis::LogUniform(lo, hi) => (lo.ln() + (hi.ln() - lo.ln()) * unit()).exp(),
            })
            .collect();
        Ok(Case { id, seed, params })
    }

    /// The case's family: the base with the case's seed and parameters.
    fn family_of(&self, case: &Case) -> Result<Family, SweepError> {
        let mut f = match case.seed {
            Some(s) => calibration::with_seed(&self.family, s),
            None => self.family.clone(),
        };
        for (v, x) in self.file.vary.iter().zip(&case.params) {
            calibration::set(&mut f, &v.key, *x).map_err(|e| input(&v.key, e.to_string()))?;
        }
        Ok(f)
    }

    /// The seed the case's irregularity is realised with (`None` if it is
    /// not a random spectrum).
    fn realised_seed(&self, case: &Case) -> Option<u64> {
        match (case.seed, &self.family.model.irregularity) {
            (Some(s), _) => Some(s),
            (None, IrregularitySpec::Spectrum { seed, .. }) => Some(*seed),
            (None, _) => None,
        }
    }

    /// Evaluates case `id`: a pure function of the study and `id`, the same
    /// bit for bit on any machine, thread or process. A case whose model or
    /// run fails gives a record carrying the error (a result of the study,
    /// not a failure of the sweep).
    ///
    /// # Errors
    /// [`SweepError::NoSuchCase`] for `id >= len()`.
    pub fn evaluate(&self, id: usize) -> Result<crate::Record, SweepError> {
        let case = self.case(id)?;
        let seed = self.realised_seed(&case);
        let outcome = self.family_of(&case).and_then(|f| self.quantities_of(&f));
        let (values, error) = match outcome {
            Ok(v) => (v, None),
            Err(e) => (vec![f64::NAN; self.quantities().len()], Some(e.to_string())),
        };
        Ok(crate::Record {
            study: self.digest.clone(),
            case: id,
            seed,
            params: case.params,
            values,
            error,
        })
    }

    fn quantities_of(&self, family: &Family) -> Result<Vec<f64>, SweepError> {
        let record = &self.file.evaluate.record;
        match self.file.evaluate.kind {
            Kind::Claims => {
                let m: Margins =
                    calibration::margins(family, &self.run, self.file.evaluate.e7_budget)
                        .map_err(|e| SweepError::Case(e.to_string()))?;
                Ok(record
                    .iter()
                    .map(|r| match r.as_str() {
                        "c1" => m.c1,
                        "c2" => m.c2,
                        "c3" => m.c3,
                        "c5" => m.c5,
                        "c6" => m.c6,
                        "gain" => m.gain,
                        "reduction" => m.reduction,
                        _ => f64::NAN,
                    })
                    .collect())
            }
            Kind::Simulate => {
                let name = self.scenario.as_ref().map_or("study", |s| s.name.as_str());
                let plant =
                    Plant::new(&family.model).map_err(|e| SweepError::Case(e.to_string()))?;
                let out = run_plant(name, &plant, &self.run, None)
                    .map_err(|e| SweepError::Case(e.to_string()))?;
                let summary = serde_json::to_value(&out.summary)
                    .map_err(|e| SweepError::Case(e.to_string()))?;
                Ok(record
                    .iter()
                    .map(|r| {
                        let mut v = &summary;
                        for part in r.split('.') {
                            v = match part.parse::<usize>() {
                                Ok(i) => &v[i],
                                Err(_) => &v[part],
                            };
                        }
                        v.as_f64().unwrap_or(f64::NAN)
                    })
                    .collect())
            }
        }
    }
}
