//! `Model.reduce` (the core's `reduction` module).

use dasfa_core::assembly::SystemModel;
use dasfa_core::linear::LinearOptions;
use dasfa_core::workflow::{ReductionArgs, Study};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{json_to_py, vector};
use crate::errors::BindResult;
use crate::linear::PyStateSpace;

/// Reduce the linear model of `sys` with channels `opts` (GIL released):
/// the reduction settings are `args` on top of the model's `[reduction]`
/// table (the rule of `dasfa_core::workflow`); the error is measured on
/// `grid_hz` when given. Returns the reduced state space and the report as a
/// dict (with `values`, the ranked Hankel values / modal costs as an array).
pub fn reduce_model<'py>(
    py: Python<'py>,
    study: &Study,
    sys: &SystemModel,
    opts: &LinearOptions,
    args: &ReductionArgs,
    grid_hz: Option<(f64, f64)>,
) -> BindResult<(PyStateSpace, Bound<'py, PyDict>)> {
    let spec = study.reduction_spec(args)?;
    let red = py.detach(|| -> dasfa_core::Result<_> {
        let (modal, mut red) = study.reduce(sys, opts, &spec)?;
        if grid_hz.is_some() {
            red.measure(&modal, grid_hz)?;
        }
        Ok(red)
    })?;
    let report = serde_json::to_value(&red.report)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    let d = json_to_py(py, &report)?
        .cast_into::<PyDict>()
        .map_err(PyErr::from)?;
    d.set_item("values", vector(py, &red.values())?)?;
    d.set_item("text", dasfa_core::reduction::format_report(&red.report))?;
    Ok((PyStateSpace::new(red.model, None, None), d))
}
