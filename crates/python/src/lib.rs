//! # railwear-python
//!
//! The `railwear` Python package's extension module, `railwear._railwear`:
//! scenarios, simulation runs that give exactly what `railwear simulate`
//! writes, the plant stepped from Python with the device's current demand
//! as an input, the E7 optimisation of `railwear optimise`, and the cases
//! of a study (`railwear sweep`) for any executor, such as a Dask cluster,
//! the flexible track's receptance (`railwear receptance`) and corrugation
//! growth over many passages (`railwear grow`).
//!
//! It is a thin layer over the public API of `railwear-sim` (scenarios,
//! [`run_plant`](railwear_sim::run_plant), [`optimise_gain`](railwear_sim::optimise_gain)),
//! `railwear-model` (the [`Plant`](railwear_model::Plant)) and the
//! integrators. Every run releases the GIL; every Rust error is raised as a
//! `railwear.RailwearError` (`InputError` for bad input, `RunError` for a
//! failed run) carrying the Rust message.

mod convert;
mod errors;
mod flexible;
mod scenario;
mod simulate;
mod stepping;
mod sweep;

use pyo3::prelude::*;

/// The extension module (imported by `railwear/__init__.py`).
#[pymodule]
fn _railwear(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<simulate::Simulation>()?;
    m.add_class::<stepping::PyPlant>()?;
    m.add_class::<stepping::Run>()?;
    m.add_function(wrap_pyfunction!(scenario::scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::optimise, m)?)?;
    m.add_function(wrap_pyfunction!(flexible::receptance, m)?)?;
    m.add_function(wrap_pyfunction!(flexible::grow, m)?)?;
    m.add_function(wrap_pyfunction!(flexible::growth_study, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_cases, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_case, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_table, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_local, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
