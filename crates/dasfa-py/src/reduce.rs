//! `Model.reduce` (the core's `reduction` module).

use std::path::Path;

use dasfa_core::assembly::SystemModel;
use dasfa_core::linear::LinearOptions;
use dasfa_core::model::Spacecraft;
use dasfa_core::reduction::{parse_spec, reduce_assembled};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{json_to_py, vector};
use crate::errors::BindResult;
use crate::linear::PyStateSpace;

/// The arguments of `Model.reduce` that set `[reduction]` keys.
pub struct ReduceArgs {
    /// `method`.
    pub method: Option<String>,
    /// `order` (states of the reduced model).
    pub order: Option<usize>,
    /// `tolerance` (relative leading value).
    pub tolerance: Option<f64>,
    /// `residualize`.
    pub residualize: Option<bool>,
    /// `cluster_tolerance`.
    pub cluster_tolerance: Option<f64>,
    /// `(f_min, f_max)` Hz of the error measurement (default grid when None).
    pub grid_hz: Option<(f64, f64)>,
}

/// The `[reduction]` table of the model with the arguments given on top:
/// `order` replaces `tolerance` and the other way round; validated by the
/// core (messages name `reduction.KEY`).
fn spec_table(settings: &toml::Table, a: &ReduceArgs) -> toml::Table {
    let mut t = settings
        .get("reduction")
        .and_then(|v| v.as_table())
        .cloned()
        .unwrap_or_default();
    if let Some(m) = &a.method {
        if t.get("method").and_then(|v| v.as_str()) != Some(m.as_str()) {
            t.remove("cluster_tolerance");
        }
        t.insert("method".into(), toml::Value::String(m.clone()));
    }
    if let Some(o) = a.order {
        t.remove("tolerance");
        t.insert("order".into(), toml::Value::Integer(o as i64));
    }
    if let Some(x) = a.tolerance {
        t.remove("order");
        t.insert("tolerance".into(), toml::Value::Float(x));
    }
    if let Some(r) = a.residualize {
        t.insert("residualize".into(), toml::Value::Boolean(r));
    }
    if let Some(c) = a.cluster_tolerance {
        t.insert("cluster_tolerance".into(), toml::Value::Float(c));
    }
    t
}

/// Reduce the linear model of `sys` with channels `opts` (GIL released):
/// the reduced state space and the report as a dict (with `values`, the
/// ranked Hankel values / modal costs as an array).
pub fn reduce_model<'py>(
    py: Python<'py>,
    sc: &Spacecraft,
    sys: &SystemModel,
    opts: &LinearOptions,
    settings: &toml::Table,
    path: &Path,
    args: &ReduceArgs,
) -> BindResult<(PyStateSpace, Bound<'py, PyDict>)> {
    let given = args.method.is_some()
        || args.order.is_some()
        || args.tolerance.is_some()
        || args.residualize.is_some()
        || args.cluster_tolerance.is_some();
    // Messages name the model file only when its table is used as it is.
    let shown = if given {
        Path::new("Model.reduce()")
    } else {
        path
    };
    let spec = parse_spec(&spec_table(settings, args), shown)?;
    let red = py.detach(|| -> dasfa_core::Result<_> {
        let (modal, mut red) = reduce_assembled(sc, sys, opts, &spec)?;
        if args.grid_hz.is_some() {
            red.measure(&modal, args.grid_hz)?;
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
