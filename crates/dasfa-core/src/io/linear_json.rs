//! linear.json: a state-space model with its channel names, frequencies
//! and the conditions it was linearised at (`docs/linear.md`), as
//! `dasfa linearize` writes it ([`linear_json`]), as `dasfa reduce -o` writes
//! a reduced model ([`reduced_linear_json`]), and read back
//! ([`read_linear_json`]).
#![allow(non_snake_case)]

use std::path::Path;

use nalgebra::DMatrix;
use serde_json::Value;

use super::json::matrix;
use crate::assembly::SystemModel;
use crate::error::{Error, Result};
use crate::linear::{SecondOrderModel, StateSpace, Translation};
use crate::model::Spacecraft;
use crate::reduction::Reduction;

/// The `schema` value of linear.json.
pub const SCHEMA: &str = "dasfa-linear";

fn angles_deg(sc: &Spacecraft, model: &SystemModel) -> serde_json::Map<String, Value> {
    sc.appendages
        .iter()
        .zip(&model.angles)
        .map(|(a, t)| (a.name.clone(), Value::from(t.to_degrees())))
        .collect()
}

fn translation_name(t: Translation) -> &'static str {
    match t {
        Translation::Keep => "keep",
        Translation::Eliminate => "eliminate",
    }
}

/// linear.json: the state space with its channel names, frequencies and the
/// conditions it was linearised at (`docs/linear.md`).
pub fn linear_json(
    ss: &StateSpace,
    so: &SecondOrderModel,
    model: &SystemModel,
    sc: &Spacecraft,
    translation: Translation,
) -> Result<Value> {
    let angles = angles_deg(sc, model);
    Ok(serde_json::json!({
        "schema": SCHEMA,
        "schema_version": 1,
        "dasfa_version": crate::VERSION,
        "model": model.name,
        "hinge_angles_deg": angles,
        "translation": translation_name(translation),
        "n_rigid": so.n_rigid,
        "frequencies_hz": so.frequencies_hz()?,
        "dof_names": so.dof_names,
        "state_names": ss.state_names,
        "input_names": ss.input_names,
        "output_names": ss.output_names,
        "A": matrix(&ss.A),
        "B": matrix(&ss.B),
        "C": matrix(&ss.C),
        "D": matrix(&ss.D),
        "second_order": {
            "M": matrix(&so.M), "D": matrix(&so.D), "K": matrix(&so.K), "B_u": matrix(&so.B_u),
            "C_q": matrix(&so.C_q), "C_v": matrix(&so.C_v), "C_a": matrix(&so.C_a),
        },
    }))
}

/// The natural frequencies of a first-order model, Hz, ascending:
/// `|lambda| / 2 pi` of the eigenvalues of `A`, one per complex-conjugate
/// pair and one per real eigenvalue (a rigid-body mode, a double zero, gives
/// two zeros).
pub fn eigen_frequencies_hz(A: &DMatrix<f64>) -> Vec<f64> {
    let ev = A.clone().complex_eigenvalues();
    let scale = A.amax().max(f64::MIN_POSITIVE);
    let mut f: Vec<f64> = ev
        .iter()
        // one of each conjugate pair (im > 0) and every real eigenvalue
        .filter(|l| l.im >= -1e-12 * scale)
        .map(|l| l.norm() / (2.0 * std::f64::consts::PI))
        .collect();
    f.sort_by(f64::total_cmp);
    f
}

/// linear.json of a reduced model (`dasfa reduce -o`): the keys of
/// [`linear_json`] but `dof_names` and `second_order` (a reduced model has
/// no second-order form), `frequencies_hz` from [`eigen_frequencies_hz`], and
/// `reduction` (method, order, error bound, measured error; the report of
/// model.json's `reduction` without the ranked states).
pub fn reduced_linear_json(
    r: &Reduction,
    model: &SystemModel,
    sc: &Spacecraft,
    translation: Translation,
) -> Value {
    let ss = &r.model;
    let rep = &r.report;
    serde_json::json!({
        "schema": SCHEMA,
        "schema_version": 1,
        "dasfa_version": crate::VERSION,
        "model": model.name,
        "hinge_angles_deg": angles_deg(sc, model),
        "translation": translation_name(translation),
        "n_rigid": rep.rigid_modes.len(),
        "frequencies_hz": eigen_frequencies_hz(&ss.A),
        "state_names": ss.state_names,
        "input_names": ss.input_names,
        "output_names": ss.output_names,
        "A": matrix(&ss.A),
        "B": matrix(&ss.B),
        "C": matrix(&ss.C),
        "D": matrix(&ss.D),
        "reduction": {
            "method": rep.method.name(),
            "order": rep.order,
            "n_full_states": rep.n_full_states,
            "residualize": rep.residualize,
            "error_bound": rep.error_bound,
            "bound_kind": rep.bound_kind.as_str(),
            "measured_hinf_error": rep.measured.as_ref().map(|m| m.hinf_error),
        },
    })
}

/// A linear.json read back: the state space and `frequencies_hz`.
#[derive(Debug, Clone)]
pub struct LinearFile {
    /// `A`, `B`, `C`, `D` with the channel and state names.
    pub state_space: StateSpace,
    /// Natural frequencies, Hz.
    pub frequencies_hz: Vec<f64>,
}

/// Read a linear.json (of `dasfa linearize`, `dasfa reduce -o`, or
/// model.json's `linear` value saved alone); errors name the file and key.
pub fn read_linear_json(path: &Path) -> Result<LinearFile> {
    let doc = super::json::read_json(path)?;
    if doc.get("schema").and_then(Value::as_str) != Some(SCHEMA) {
        return Err(Error::parse(
            path,
            "key schema",
            format!("expected \"{SCHEMA}\""),
        ));
    }
    let names = |k: &str| -> Result<Vec<String>> {
        doc.get(k)
            .and_then(Value::as_array)
            .and_then(|a| {
                a.iter()
                    .map(|v| v.as_str().map(str::to_string))
                    .collect::<Option<Vec<_>>>()
            })
            .ok_or_else(|| Error::parse(path, format!("key {k}"), "expected a list of names"))
    };
    let mat = |k: &str, rows: usize, cols: usize| -> Result<DMatrix<f64>> {
        let bad = |what: String| Error::parse(path, format!("key {k}"), what);
        let r = doc
            .get(k)
            .and_then(Value::as_array)
            .ok_or_else(|| bad("expected a matrix (a list of rows)".into()))?;
        if r.len() != rows {
            return Err(bad(format!("{} rows, expected {rows}", r.len())));
        }
        let mut m = DMatrix::zeros(rows, cols);
        for (i, row) in r.iter().enumerate() {
            let row = row
                .as_array()
                .filter(|x| x.len() == cols)
                .ok_or_else(|| bad(format!("row {i}: expected {cols} numbers")))?;
            for (j, x) in row.iter().enumerate() {
                m[(i, j)] = x
                    .as_f64()
                    .ok_or_else(|| bad(format!("row {i}, column {j}: not a number")))?;
            }
        }
        Ok(m)
    };
    let (state_names, input_names, output_names) = (
        names("state_names")?,
        names("input_names")?,
        names("output_names")?,
    );
    let (n, m, p) = (state_names.len(), input_names.len(), output_names.len());
    let frequencies_hz = doc
        .get("frequencies_hz")
        .and_then(Value::as_array)
        .and_then(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<_>>>())
        .ok_or_else(|| Error::parse(path, "key frequencies_hz", "expected a list of numbers"))?;
    Ok(LinearFile {
        state_space: StateSpace {
            A: mat("A", n, n)?,
            B: mat("B", n, m)?,
            C: mat("C", p, n)?,
            D: mat("D", p, m)?,
            input_names,
            output_names,
            state_names,
        },
        frequencies_hz,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A damped oscillator `x'' + 2 zeta w x' + w^2 x = 0` (w = 2 pi 3 rad/s)
    /// and a double integrator: frequencies 0 and 3 Hz, one per pair / real root.
    #[test]
    fn eigen_frequencies_of_an_oscillator_and_a_rigid_mode() {
        let w = 2.0 * std::f64::consts::PI * 3.0;
        let A = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0,
                1.0,
                0.0,
                0.0, //
                0.0,
                0.0,
                0.0,
                0.0, //
                0.0,
                0.0,
                0.0,
                1.0, //
                0.0,
                0.0,
                -w * w,
                -0.02 * w,
            ],
        );
        let f = eigen_frequencies_hz(&A);
        assert_eq!(f.len(), 3, "{f:?}");
        assert!(f[0].abs() < 1e-12 && f[1].abs() < 1e-12, "{f:?}");
        assert!((f[2] - 3.0).abs() < 1e-12, "{f:?}");
    }

    #[test]
    fn a_bad_linear_json_names_the_key() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("linear.json");
        std::fs::write(
            &p,
            r#"{"schema": "dasfa-linear", "state_names": ["a"], "input_names": ["u"],
               "output_names": ["y"], "frequencies_hz": [0.0],
               "A": [[0.0]], "B": [[1.0]], "C": [[1.0, 2.0]], "D": [[0.0]]}"#,
        )
        .unwrap();
        let e = read_linear_json(&p).unwrap_err().to_string();
        assert!(
            e.contains("linear.json") && e.contains("key C") && e.contains("row 0"),
            "{e}"
        );
    }
}
