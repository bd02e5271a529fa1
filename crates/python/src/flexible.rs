//! `railwear.receptance(...)` (what `railwear receptance` computes) and
//! `railwear.grow(...)` (what `railwear grow` computes).

use std::path::PathBuf;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use railwear_growth::{GrowthError, GrowthStudy, StudyEvent, TrackKind};
use railwear_model::ModelError;
use railwear_model::flexible::{
    DampingModel, ReceptancePoint, frequency_grid, receptance_at_device_current as alpha,
};

use crate::scenario::load;
use crate::{convert, errors};

/// One point of `at`: `"midspan"`, `"sleeper"` or a distance along the
/// track \[m\].
fn point(item: &Bound<'_, PyAny>) -> PyResult<ReceptancePoint> {
    let py = item.py();
    if let Ok(s) = item.cast::<PyString>() {
        return match s.to_str()?.trim() {
            "midspan" | "mid-span" => Ok(ReceptancePoint::Midspan),
            "sleeper" => Ok(ReceptancePoint::Sleeper),
            other => Err(errors::input(
                py,
                format!(
                    "at = `{other}`: expected \"midspan\", \"sleeper\" or a distance along the track in metres"
                ),
            )),
        };
    }
    match item.extract::<f64>() {
        Ok(x) if x.is_finite() => Ok(ReceptancePoint::At(x)),
        _ => Err(errors::input(
            py,
            format!(
                "at = {}: expected \"midspan\", \"sleeper\" or a finite distance along the track in metres",
                item.repr()?
            ),
        )),
    }
}

/// The frequency grid, its errors naming this function's keywords.
fn grid(py: Python<'_>, f_min: f64, f_max: f64, step: f64) -> PyResult<Vec<f64>> {
    frequency_grid(f_min, f_max, step).map_err(|e| match e {
        ModelError::OutOfRange { key, value, valid } => {
            let key = match key.as_str() {
                "from" => "f_min",
                "to" => "f_max",
                other => other,
            };
            errors::input(
                py,
                format!(
                    "`{key}` = {} is out of range: expected {}",
                    railwear_model::Readable(value),
                    valid.replace("from", "f_min")
                ),
            )
        }
        other => errors::input(py, other),
    })
}

/// The flexible track's point receptance `alpha(f) = w / F` [m/N]
/// (TRACK.md section 2), as `railwear receptance` computes it.
///
/// `scenario` must have a flexible track (`"flexible-f1"`, or a scenario
/// with `[model.track.flexible]`); `at` lists the points: `"midspan"` (the
/// bay after the central sleeper), `"sleeper"` (above the central sleeper)
/// or distances along the track [m]. Frequencies f_min, f_min + step, ...
/// up to f_max [Hz]. `damping` is `"hysteretic"` (loss factors, the
/// frequency domain's model) or `"viscous"` (the time domain's dampers).
/// The track's semi-active devices count as dampers `b(i)` at the held
/// current `device_current` [A].
///
/// Returns one dict per point: `point` (its name, or the distance as
/// text), `position` [m], `frequency` [Hz] and `alpha` [m/N] (complex)
/// as numpy arrays, equal bit for bit to the columns of
/// `receptance.csv`. The GIL is released while it computes.
#[pyfunction]
#[pyo3(signature = (scenario, at = None, f_min = 20.0, f_max = 3000.0, step = 2.0, damping = "hysteretic", device_current = 0.0))]
#[allow(clippy::too_many_arguments)]
pub fn receptance<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    at: Option<&Bound<'py, PyAny>>,
    f_min: f64,
    f_max: f64,
    step: f64,
    damping: &str,
    device_current: f64,
) -> PyResult<Bound<'py, PyList>> {
    let s = load(scenario)?;
    let mut points = Vec::new();
    match at {
        None => points.extend([ReceptancePoint::Midspan, ReceptancePoint::Sleeper]),
        Some(a) if a.is_instance_of::<PyString>() || a.extract::<f64>().is_ok() => {
            points.push(point(a)?);
        }
        Some(a) => {
            for item in a.try_iter()? {
                points.push(point(&item?)?);
            }
        }
    }
    if points.is_empty() {
        return Err(errors::input(py, "at is empty: give at least one point"));
    }
    let damping = match damping {
        "hysteretic" => DampingModel::Hysteretic,
        "viscous" => DampingModel::Viscous,
        other => {
            return Err(errors::input(
                py,
                format!("damping = `{other}`: expected \"hysteretic\" or \"viscous\""),
            ));
        }
    };
    let frequencies = grid(py, f_min, f_max, step)?;
    if !(device_current.is_finite() && device_current >= 0.0) {
        return Err(errors::input(
            py,
            format!("device_current = {device_current:?}: expected a held current >= 0 A"),
        ));
    }
    let track = railwear_sim::receptance_track(&s, &points).map_err(|e| errors::sim(py, &e))?;
    let curves = py
        .detach(|| alpha(&track, &points, &frequencies, damping, device_current))
        .map_err(|e| errors::run(py, e))?;
    let out = PyList::empty(py);
    for c in curves {
        let d = PyDict::new(py);
        d.set_item("point", c.point.to_string())?;
        d.set_item("position", c.position)?;
        d.set_item("frequency", PyArray1::from_vec(py, c.frequencies))?;
        d.set_item("alpha", PyArray1::from_vec(py, c.values))?;
        out.append(d)?;
    }
    Ok(out)
}

/// Loads a growth study: a shipped name, TOML text or a path.
fn study(spec: &Bound<'_, PyAny>) -> PyResult<GrowthStudy> {
    let py = spec.py();
    let loaded = if let Ok(text) = spec.cast::<PyString>() {
        let text = text.to_str()?;
        if crate::scenario::looks_like_toml(text) {
            GrowthStudy::from_toml(text)
        } else {
            GrowthStudy::load(text)
        }
    } else if let Ok(path) = spec.extract::<PathBuf>() {
        GrowthStudy::load(&path.to_string_lossy())
    } else {
        return Err(errors::input(
            py,
            format!(
                "a growth study is a shipped name, TOML text or a path, not {}",
                spec.get_type().name()?
            ),
        ));
    };
    loaded.map_err(|e| errors::input(py, e))
}

/// A growth study's full TOML text (a shipped study by name, TOML text or
/// a path), with every default written out: what `railwear.grow` runs,
/// to edit and pass back as text or save as a file. The shipped studies:
/// growth-paper, growth-paper-slab, growth-extended, growth-paper-quick,
/// growth-flexible-quick.
#[pyfunction]
pub fn growth_study(py: Python<'_>, study: &Bound<'_, PyAny>) -> PyResult<String> {
    self::study(study)?
        .to_toml()
        .map_err(|e| errors::input(py, e))
}

/// What one track's run records per update, for the arrays.
#[derive(Default)]
struct TrackSeries {
    passages: Vec<f64>,
    levels: Vec<Vec<f64>>,
    removed_mass: Vec<f64>,
    corrugation_rms: Vec<f64>,
}

/// Corrugation growth over many wheel passages (GROWTH.md), as `railwear
/// grow` runs it: the passive track, then (when the study has a
/// `[semi_active]` section and not `passive_only`) the gain k_opt [kg]
/// optimised by MCS for the passive track's fastest-growing band and the
/// semi-active track at it.
///
/// `study` is a shipped study (`"growth-paper-quick"`, ...), TOML text or
/// a path. `threads` worker threads run an update's passages (default:
/// one per core); the results are the same for any number.
///
/// Returns a dict: `summary` (what `summary.json` holds, equal to it),
/// `x` [m] (the section's grid) and `tracks`, one dict per track
/// (`passive`, `semi-active`) with numpy arrays `passages` (0 first),
/// `levels` [dB re 1 um] (rows: the initial profile, then each update;
/// columns: the bands of `summary["band_centres_m"]`), `removed_mass`
/// [kg] and `corrugation_rms` [m] per update, and `profile` [m] after the
/// last update. The GIL is released while it runs (seconds to minutes).
#[pyfunction]
#[pyo3(signature = (study, passive_only = false, threads = None))]
pub fn grow<'py>(
    py: Python<'py>,
    study: &Bound<'py, PyAny>,
    passive_only: bool,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let st = self::study(study)?;
    if threads == Some(0) {
        return Err(errors::input(
            py,
            "threads = 0 is out of range: expected at least 1",
        ));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| errors::run(py, e))?;
    let mut series: Vec<(TrackKind, TrackSeries)> = Vec::new();
    let result = py.detach(|| {
        let mut observer = |event: StudyEvent<'_>| -> Result<(), GrowthError> {
            match event {
                StudyEvent::TrackStarted { track, levels, .. } => series.push((
                    track,
                    TrackSeries {
                        passages: vec![0.0],
                        levels: vec![levels.to_vec()],
                        ..TrackSeries::default()
                    },
                )),
                StudyEvent::Updated { record, .. } => {
                    if let Some((_, s)) = series.last_mut() {
                        s.passages.push(record.passages);
                        s.levels.push(record.levels.clone());
                        s.removed_mass.push(record.removed_mass);
                        s.corrugation_rms.push(record.corrugation_rms);
                    }
                }
                StudyEvent::Optimising { .. } => {}
            }
            Ok(())
        };
        pool.install(|| st.run(passive_only, Some(&mut observer)))
    });
    let outcome = result.map_err(|e| {
        if e.is_input() {
            errors::input(py, e)
        } else {
            errors::run(py, e)
        }
    })?;
    let summary = outcome.summary(&st);
    let out = PyDict::new(py);
    out.set_item("summary", convert::serialised(py, &summary)?)?;
    out.set_item("x", PyArray1::from_vec(py, st.growth.grid()))?;
    let tracks = PyDict::new(py);
    for ((kind, s), run) in series.into_iter().zip(&outcome.tracks) {
        let d = PyDict::new(py);
        d.set_item("passages", PyArray1::from_vec(py, s.passages))?;
        let levels = PyArray2::from_vec2(py, &s.levels).map_err(|e| errors::run(py, e))?;
        d.set_item("levels", levels)?;
        d.set_item("removed_mass", PyArray1::from_vec(py, s.removed_mass))?;
        d.set_item("corrugation_rms", PyArray1::from_vec(py, s.corrugation_rms))?;
        d.set_item(
            "profile",
            PyArray1::from_vec(py, run.outcome.profile.clone()),
        )?;
        tracks.set_item(kind.name(), d)?;
    }
    out.set_item("tracks", tracks)?;
    Ok(out)
}
