//! `Model.lpv`: linear model sets over hinge-angle grids (docs/lpv.md), as
//! a dict of numpy arrays.
#![allow(non_snake_case)]

use std::path::Path;

use dasfa_core::campbell::CampbellDiagram;
use dasfa_core::io::{json, OutputSet};
use dasfa_core::linear::StateSpace;
use dasfa_core::lpv::LpvSet;
use nalgebra::DMatrix;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array, json_to_py, matrix, PyArr};
use crate::errors::BindResult;

/// `X(i, j, k)` of the set's matrices as a `(rows, cols, K)` array (C order).
fn stack<'py>(
    py: Python<'py>,
    ms: &[StateSpace],
    f: fn(&StateSpace) -> &DMatrix<f64>,
) -> PyArr<'py> {
    let K = ms.len();
    let (r, c) = ms.first().map_or((0, 0), |m| f(m).shape());
    let mut v = vec![0.0; r * c * K];
    for (k, m) in ms.iter().enumerate() {
        let x = f(m);
        for i in 0..r {
            for j in 0..c {
                v[(i * c + j) * K + k] = x[(i, j)];
            }
        }
    }
    array(py, &[r, c, K], v)
}

/// Write `dir/lpv.json` and `dir/lpv.mat` (together, atomically).
pub fn write_set(set: &LpvSet, dir: &Path) -> dasfa_core::Result<()> {
    dasfa_core::io::check_output_dir(dir)?;
    let jpath = dir.join("lpv.json");
    let mut out = OutputSet::new();
    out.write_bytes(&jpath, json::to_text(&jpath, &set.to_json())?.as_bytes())?;
    out.write_bytes(&dir.join("lpv.mat"), &set.mat_bytes()?)?;
    out.commit()
}

/// The set as lpv.json's dict with the matrices as numpy arrays: `A`
/// `(n, n, K)`, `B` `(n, m, K)`, `C` `(p, n, K)`, `D` `(p, m, K)` (the
/// layout of lpv.mat), `angles_deg` `(K, hinges)`, `frequencies_hz`
/// `(K, n_dof)`; under `reduced` the same for the reduced set and
/// `projection_left` `(r, 2 n_e)`, `projection_right` `(2 n_e, r)`.
pub fn set_dict<'py>(py: Python<'py>, set: &LpvSet) -> BindResult<Bound<'py, PyDict>> {
    let d = json_to_py(py, &set.to_json())?
        .cast_into::<PyDict>()
        .map_err(PyErr::from)?;
    let put = |d: &Bound<'py, PyDict>, ms: &[StateSpace]| -> PyResult<()> {
        d.set_item("A", stack(py, ms, |s| &s.A)?)?;
        d.set_item("B", stack(py, ms, |s| &s.B)?)?;
        d.set_item("C", stack(py, ms, |s| &s.C)?)?;
        d.set_item("D", stack(py, ms, |s| &s.D)?)?;
        Ok(())
    };
    put(&d, &set.models)?;
    d.set_item("angles_deg", matrix(py, &set.angles_deg())?)?;
    let nf = set.frequencies_hz.first().map_or(0, Vec::len);
    let f = DMatrix::from_fn(set.len(), nf, |k, i| set.frequencies_hz[k][i]);
    d.set_item("frequencies_hz", matrix(py, &f)?)?;
    if set.reduced.is_none() {
        d.set_item("reduced", py.None())?;
    }
    if let Some(r) = &set.reduced {
        if let Some(rd) = d.get_item("reduced")? {
            let rd = rd.cast_into::<PyDict>().map_err(PyErr::from)?;
            put(&rd, &r.models)?;
            rd.set_item("projection_left", matrix(py, &r.projection_left)?)?;
            rd.set_item("projection_right", matrix(py, &r.projection_right)?)?;
        }
    }
    Ok(d)
}

/// One appendage's grid from Python, rad: a string in degrees (the grammar
/// of `dasfa linearize --angle`, `"0:180:30"`, `"0,90"`), or a number or a
/// list of numbers in rad (degrees with `degrees`). `what` starts messages.
pub fn grid_values(v: &Bound<'_, PyAny>, degrees: bool, what: &str) -> PyResult<Vec<f64>> {
    if let Ok(text) = v.extract::<String>() {
        return Ok(dasfa_core::workflow::parse_degrees(&text)
            .map_err(|e| PyValueError::new_err(format!("{what}: {e}")))?
            .into_iter()
            .map(f64::to_radians)
            .collect());
    }
    let xs: Vec<f64> = match v.extract::<f64>() {
        Ok(x) => vec![x],
        Err(_) => v.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "{what}: expected a string (\"0:180:30\", degrees), a number or a list of numbers"
            ))
        })?,
    };
    Ok(xs
        .into_iter()
        .map(|x| if degrees { x.to_radians() } else { x })
        .collect())
}

/// A Campbell diagram as a dict of arrays (`Model.campbell`).
pub fn campbell_dict<'py>(py: Python<'py>, c: &CampbellDiagram) -> BindResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (k, nb) = (c.angles.len(), c.n_branches());
    d.set_item("appendage", &c.appendage)?;
    let deg: Vec<f64> = c.angles.iter().map(|t| t.to_degrees()).collect();
    d.set_item("angles_deg", array(py, &[k], deg)?)?;
    let flat = |x: &[Vec<f64>]| x.iter().flatten().copied().collect::<Vec<f64>>();
    d.set_item(
        "frequencies_hz",
        array(py, &[k, nb], flat(&c.frequencies_hz))?,
    )?;
    d.set_item(
        "mac_to_previous",
        array(py, &[k, nb], flat(&c.mac_to_previous))?,
    )?;
    d.set_item("mode", c.mode.clone())?;
    Ok(d)
}
