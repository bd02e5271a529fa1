//! Studies (`railwear.sweep`): the cases of a study file evaluated by the
//! Rust core with the GIL released, one at a time (for a Dask task) or all
//! on the machine's cores, and the case-ordered table `railwear sweep` writes.

use pyo3::prelude::*;
use railwear_sweep::{Study, SweepError, evaluate_all, table_of_lines};

use crate::errors;

fn study(py: Python<'_>, text: &str) -> PyResult<Study> {
    Study::from_toml(text).map_err(|e| errors::input(py, e))
}

fn failed(py: Python<'_>, e: SweepError) -> PyErr {
    match e {
        SweepError::Worker(_) | SweepError::Io { .. } | SweepError::Case(_) => errors::run(py, e),
        other => errors::input(py, other),
    }
}

/// The number of cases of the study `text` (TOML) and its digest.
#[pyfunction]
pub fn sweep_cases(py: Python<'_>, text: &str) -> PyResult<(usize, String)> {
    let s = study(py, text)?;
    Ok((s.len(), s.digest().to_string()))
}

/// Case `case` of the study `text`, evaluated with the GIL released: its
/// record, one line of JSON (what `railwear sweep` appends to its records).
#[pyfunction]
pub fn sweep_case(py: Python<'_>, text: &str, case: usize) -> PyResult<String> {
    let s = study(py, text)?;
    let line = py.detach(|| s.evaluate(case).map(|r| r.to_line(&s)));
    line.map_err(|e| failed(py, e))
}

/// The case-ordered table (CSV text) of the records `lines`, refusing
/// missing or duplicated cases.
#[pyfunction]
pub fn sweep_table(py: Python<'_>, text: &str, lines: Vec<String>) -> PyResult<String> {
    let s = study(py, text)?;
    table_of_lines(&s, lines.iter().map(String::as_str)).map_err(|e| failed(py, e))
}

/// Every case of the study `text` on `threads` threads (0: one per core),
/// with the GIL released: the case-ordered table (CSV text).
#[pyfunction]
#[pyo3(signature = (text, threads = 0))]
pub fn sweep_local(py: Python<'_>, text: &str, threads: usize) -> PyResult<String> {
    let s = study(py, text)?;
    let out = py.detach(|| {
        let records = evaluate_all(&s, threads)?;
        // Through the lines, as the other engines: the same doubles either way.
        let lines: Vec<String> = records.iter().map(|r| r.to_line(&s)).collect();
        table_of_lines(&s, lines.iter().map(String::as_str))
    });
    out.map_err(|e| failed(py, e))
}
