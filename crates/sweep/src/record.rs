//! One record per case, as a line of JSON, and the case-ordered table.

use std::fmt::Write as _;

use serde_json::{Map, Value};

use crate::{Study, SweepError};

/// What one case gave.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// The study's digest ([`Study::digest`]).
    pub study: String,
    /// The case id.
    pub case: usize,
    /// The irregularity seed the case ran with (`None`: not a random spectrum).
    pub seed: Option<u64>,
    /// The varied parameters' values, in the study's order (SI units of each parameter).
    pub params: Vec<f64>,
    /// The recorded quantities, in the study's order (NaN: not evaluated).
    pub values: Vec<f64>,
    /// Why the case's model or run failed, if it did.
    pub error: Option<String>,
}

/// A double as JSON: a number when finite (written as the shortest decimal
/// that reads back to the same double), else the strings `NaN`, `inf`,
/// `-inf` (JSON has no such numbers).
fn number(x: f64) -> Value {
    if x.is_finite() {
        serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
    } else if x.is_nan() {
        Value::String("NaN".into())
    } else if x > 0.0 {
        Value::String("inf".into())
    } else {
        Value::String("-inf".into())
    }
}

fn read_number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => match s.as_str() {
            "NaN" => Some(f64::NAN),
            "inf" => Some(f64::INFINITY),
            "-inf" => Some(f64::NEG_INFINITY),
            _ => None,
        },
        _ => None,
    }
}

impl Record {
    /// The record as one line of JSON, without the newline: `study`, `case`,
    /// `seed`, `params` and `values` (objects keyed by the study's names, in
    /// its order), `error`.
    #[must_use]
    pub fn to_line(&self, study: &Study) -> String {
        let mut params = Map::new();
        for (k, x) in study.parameter_keys().zip(&self.params) {
            params.insert(k.to_string(), number(*x));
        }
        let mut values = Map::new();
        for (k, x) in study.quantities().iter().zip(&self.values) {
            values.insert(k.clone(), number(*x));
        }
        let mut m = Map::new();
        m.insert("study".into(), Value::String(self.study.clone()));
        m.insert("case".into(), Value::from(self.case));
        m.insert("seed".into(), self.seed.map_or(Value::Null, Value::from));
        m.insert("params".into(), Value::Object(params));
        m.insert("values".into(), Value::Object(values));
        m.insert(
            "error".into(),
            self.error.clone().map_or(Value::Null, Value::String),
        );
        Value::Object(m).to_string()
    }

    /// Reads a record of `study` from one line (without its newline).
    ///
    /// # Errors
    /// [`SweepError::Record`] for a line that is not a complete record of
    /// this study (another study's digest, a case out of range, a missing
    /// or misnamed field).
    pub fn from_line(study: &Study, line: &str) -> Result<Self, SweepError> {
        let bad = |why: &str| SweepError::Record(why.to_string());
        let v: Value = serde_json::from_str(line).map_err(|e| bad(&e.to_string()))?;
        let digest = v["study"].as_str().ok_or_else(|| bad("no study digest"))?;
        if digest != study.digest() {
            return Err(SweepError::OtherStudy {
                found: digest.to_string(),
                expected: study.digest().to_string(),
            });
        }
        let case = v["case"]
            .as_u64()
            .and_then(|c| usize::try_from(c).ok())
            .ok_or_else(|| bad("no case id"))?;
        if case >= study.len() {
            return Err(bad(&format!(
                "case {case} is out of range: the study has {}",
                study.len()
            )));
        }
        let seed = match &v["seed"] {
            Value::Null => None,
            s => Some(s.as_u64().ok_or_else(|| bad("seed is not an integer"))?),
        };
        let field = |obj: &Value, keys: &mut dyn Iterator<Item = &str>, what: &str| {
            let map = obj.as_object().ok_or_else(|| bad(&format!("no {what}")))?;
            let mut out = Vec::new();
            for k in keys {
                let x = map
                    .get(k)
                    .and_then(read_number)
                    .ok_or_else(|| bad(&format!("{what} lacks `{k}`")))?;
                out.push(x);
            }
            if out.len() != map.len() {
                return Err(bad(&format!("{what} has names the study does not")));
            }
            Ok(out)
        };
        let params = field(&v["params"], &mut study.parameter_keys(), "params")?;
        let values = field(
            &v["values"],
            &mut study.quantities().iter().map(String::as_str),
            "values",
        )?;
        let error = match &v["error"] {
            Value::Null => None,
            Value::String(s) => Some(s.clone()),
            _ => return Err(bad("error is not a string")),
        };
        Ok(Self {
            study: digest.to_string(),
            case,
            seed,
            params,
            values,
            error,
        })
    }
}

/// A double in the table: the shortest decimal that reads back to the same
/// double (`inf`, `-inf`); empty for NaN (not evaluated).
fn cell(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        format!("{x}")
    }
}

/// The merged, case-ordered table (CSV): `case,seed,<parameters>,<quantities>,error`,
/// one row per case. Every case must be there exactly once.
///
/// # Errors
/// [`SweepError::Missing`] or [`SweepError::Duplicated`] (naming the cases).
pub fn table(study: &Study, records: &[Record]) -> Result<String, SweepError> {
    Ok(table_of(study, &in_case_order(study, records)?))
}

/// The table of the records given, in case order (each case at most once).
pub(crate) fn table_of(study: &Study, ordered: &[&Record]) -> String {
    let mut s = String::from("case,seed");
    for k in study.parameter_keys() {
        let _ = write!(s, ",{k}");
    }
    for k in study.quantities() {
        let _ = write!(s, ",{k}");
    }
    s.push_str(",error\n");
    for r in ordered {
        let _ = write!(s, "{}", r.case);
        s.push(',');
        if let Some(seed) = r.seed {
            let _ = write!(s, "{seed}");
        }
        for x in r.params.iter().chain(&r.values) {
            s.push(',');
            s.push_str(&cell(*x));
        }
        s.push(',');
        if let Some(e) = &r.error {
            // One field: quoted, quotes doubled, on one line.
            let e = e.replace(['\n', '\r'], " ").replace('"', "\"\"");
            let _ = write!(s, "\"{e}\"");
        }
        s.push('\n');
    }
    s
}

fn ids(v: &[usize]) -> String {
    const SHOWN: usize = 10;
    let mut s = v
        .iter()
        .take(SHOWN)
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ");
    if v.len() > SHOWN {
        let _ = write!(s, ", ... ({} in all)", v.len());
    }
    s
}

/// The records in case order, one per case.
///
/// # Errors
/// [`SweepError::Missing`] or [`SweepError::Duplicated`].
pub fn in_case_order<'a>(
    study: &Study,
    records: &'a [Record],
) -> Result<Vec<&'a Record>, SweepError> {
    present_in_case_order(study, records, false)
}

/// The records in case order; with `allow_missing`, cases without a record
/// are left out instead of refused (duplicates are always refused).
///
/// # Errors
/// [`SweepError::Duplicated`], or [`SweepError::Missing`] unless `allow_missing`.
pub fn present_in_case_order<'a>(
    study: &Study,
    records: &'a [Record],
    allow_missing: bool,
) -> Result<Vec<&'a Record>, SweepError> {
    let mut slots: Vec<Option<&Record>> = vec![None; study.len()];
    let mut duplicated = Vec::new();
    for r in records {
        match slots.get_mut(r.case) {
            Some(slot @ None) => *slot = Some(r),
            Some(Some(_)) => duplicated.push(r.case),
            None => {
                return Err(SweepError::Record(format!(
                    "case {} is out of range: the study has {}",
                    r.case,
                    study.len()
                )));
            }
        }
    }
    if !duplicated.is_empty() {
        duplicated.sort_unstable();
        duplicated.dedup();
        return Err(SweepError::Duplicated(ids(&duplicated)));
    }
    let missing: Vec<usize> = slots
        .iter()
        .enumerate()
        .filter_map(|(i, s)| s.is_none().then_some(i))
        .collect();
    if !missing.is_empty() && !allow_missing {
        return Err(SweepError::Missing(ids(&missing)));
    }
    Ok(slots.into_iter().flatten().collect())
}
