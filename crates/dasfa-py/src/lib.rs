//! The Python module `dasfa._dasfa` (behind the facade `python/dasfa`).
//!
//! Thin by design: argument conversion ([`convert`]), exception mapping
//! ([`errors`]) and one file per core area: [`modal`] (component data and
//! invariants, file readers), [`model`] (model building and assembly),
//! [`linear`] (state spaces), [`lpv`] (model sets over angle grids),
//! [`reduce`] (model reduction), [`sim`] (simulation and logs) and
//! [`sweep`] (sweeps, locally or on Dask).
//! Long computations run with the GIL released. Each new core capability
//! gets its own file here, is registered in [`_dasfa`], and is re-exported
//! by `python/dasfa/__init__.py` with its stub in `_dasfa.pyi` (docs/python.md).

mod convert;
mod errors;
mod linear;
mod lpv;
mod modal;
mod model;
mod reduce;
mod sim;
mod sweep;

use pyo3::prelude::*;

/// The native module.
#[pymodule]
fn _dasfa(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", dasfa_core::VERSION)?;
    m.add("DasfaError", py.get_type::<errors::DasfaError>())?;
    m.add("ModelError", py.get_type::<errors::ModelError>())?;
    m.add("ParseError", py.get_type::<errors::ParseError>())?;
    m.add("NumericalError", py.get_type::<errors::NumericalError>())?;
    // Where an error is (set on each instance raised for a core error).
    let base = py.get_type::<errors::DasfaError>();
    for attr in ["path", "key", "line"] {
        base.setattr(attr, py.None())?;
    }
    m.add_class::<modal::PyModalData>()?;
    m.add_class::<modal::PyInvariants>()?;
    m.add_class::<modal::PyCompleteness>()?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<model::PySystemModes>()?;
    m.add_class::<linear::PyStateSpace>()?;
    m.add_class::<sweep::PySweepPlan>()?;
    m.add("CONTROLLER_Y_NAMES", sim::Y_NAMES.to_vec())?;
    m.add_function(wrap_pyfunction!(modal::read_modal, m)?)?;
    m.add_function(wrap_pyfunction!(modal::read_nastran, m)?)?;
    m.add_function(wrap_pyfunction!(model::build, m)?)?;
    m.add_function(wrap_pyfunction!(sim::read_log, m)?)?;
    m.add_function(wrap_pyfunction!(sim::read_log_metadata, m)?)?;
    Ok(())
}
