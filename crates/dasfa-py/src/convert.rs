//! Conversions between numpy / Python values and core types.
//!
//! Every array handed to Python is a new float64, C-contiguous array (a copy:
//! changing it changes nothing inside dasfa). Arrays taken from Python may be
//! any array-like of numbers (lists, tuples, any dtype numpy can cast to
//! float64, any memory order); a wrong number of dimensions or a wrong extent
//! is a `ValueError` naming the argument and the expected shape.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, Dim, Matrix, Matrix3, Storage, Vector3};
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayDyn, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use pyo3::IntoPyObjectExt;

/// What an array getter returns: a new float64, C-contiguous array (a copy).
pub type PyArr<'py> = PyResult<Bound<'py, PyArrayDyn<f64>>>;

/// Set `name: matrix` items of the dict `d` (each a copy, `(rows, cols)`).
pub fn set_matrices(d: &Bound<'_, PyDict>, items: &[(&str, &DMatrix<f64>)]) -> PyResult<()> {
    for (k, m) in items {
        d.set_item(*k, matrix(d.py(), *m)?)?;
    }
    Ok(())
}

/// A new C-contiguous float64 array of `shape` from row-major `data`.
pub fn array<'py>(py: Python<'py>, shape: &[usize], data: Vec<f64>) -> PyArr<'py> {
    let a = ArrayD::from_shape_vec(IxDyn(shape), data)
        .map_err(|e| PyValueError::new_err(format!("internal shape error: {e}")))?;
    Ok(a.into_pyarray(py))
}

/// A 1-D array.
pub fn vector<'py>(py: Python<'py>, data: &[f64]) -> PyArr<'py> {
    array(py, &[data.len()], data.to_vec())
}

/// Any nalgebra matrix as a `(rows, cols)` array (a copy, C order).
pub fn matrix<'py, R: Dim, C: Dim, S: Storage<f64, R, C>>(
    py: Python<'py>,
    m: &Matrix<f64, R, C, S>,
) -> PyArr<'py> {
    let (r, c) = m.shape();
    let mut v = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            v.push(m[(i, j)]);
        }
    }
    array(py, &[r, c], v)
}

/// A 3-vector as a `(3,)` array.
pub fn vec3<'py>(py: Python<'py>, v: &Vector3<f64>) -> PyArr<'py> {
    vector(py, v.as_slice())
}

/// One expected extent: a fixed size, or any size (bound to a name in messages).
#[derive(Clone, Copy)]
pub enum Ext {
    /// Exactly this many.
    Is(usize, &'static str),
    /// Any number, named in messages (`n_nodes`).
    Any(&'static str),
}

/// An array-like argument read as float64 with its shape checked:
/// `(shape, values in C order)`.
pub fn read_array(
    ob: &Bound<'_, PyAny>,
    arg: &str,
    expected: &[Ext],
) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let a: PyArrayLikeDyn<'_, f64, AllowTypeChange> = ob.extract().map_err(|e: PyErr| {
        PyValueError::new_err(format!("{arg}: cannot be read as an array of numbers: {e}"))
    })?;
    let shape = a.shape().to_vec();
    let want = || {
        let parts: Vec<String> = expected
            .iter()
            .map(|e| match e {
                Ext::Is(n, "") => n.to_string(),
                Ext::Is(n, name) => format!("{name}={n}"),
                Ext::Any(name) => name.to_string(),
            })
            .collect();
        if parts.len() == 1 {
            format!("({},)", parts[0])
        } else {
            format!("({})", parts.join(", "))
        }
    };
    let ok = shape.len() == expected.len()
        && shape.iter().zip(expected).all(|(s, e)| match e {
            Ext::Is(n, _) => s == n,
            Ext::Any(_) => true,
        });
    if !ok {
        let got: Vec<String> = shape.iter().map(|s| s.to_string()).collect();
        let got = if got.len() == 1 {
            format!("({},)", got[0])
        } else {
            format!("({})", got.join(", "))
        };
        return Err(PyValueError::new_err(format!(
            "{arg}: expected shape {}, got {got}",
            want()
        )));
    }
    let values: Vec<f64> = a.as_array().iter().copied().collect();
    if let Some(i) = values.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{arg}: entry {i} (C order) is {}, expected a finite number",
            values[i]
        )));
    }
    Ok((shape, values))
}

/// A `(3,)` point.
pub fn read_point(ob: &Bound<'_, PyAny>, arg: &str) -> PyResult<Vector3<f64>> {
    let (_, v) = read_array(ob, arg, &[Ext::Is(3, "")])?;
    Ok(Vector3::new(v[0], v[1], v[2]))
}

/// A list of grid ids: integers in `0..=u32::MAX` (integral floats accepted).
pub fn read_ids(
    ob: &Bound<'_, PyAny>,
    arg: &str,
    n: Option<(usize, &'static str)>,
) -> PyResult<Vec<u32>> {
    let ext = match n {
        Some((k, name)) => Ext::Is(k, name),
        None => Ext::Any("n"),
    };
    let (_, v) = read_array(ob, arg, &[ext])?;
    v.iter()
        .enumerate()
        .map(|(i, x)| {
            if *x >= 0.0 && x.fract() == 0.0 && *x <= u32::MAX as f64 {
                Ok(*x as u32)
            } else {
                Err(PyValueError::new_err(format!(
                    "{arg}: entry {i} is {x}, expected a non-negative integer grid id"
                )))
            }
        })
        .collect()
}

/// Row-major 9 values as a 3x3 matrix.
pub fn mat3(v: &[f64]) -> Matrix3<f64> {
    Matrix3::from_row_slice(v)
}

/// A JSON value as plain Python objects (dict, list, float, int, str, bool, None).
pub fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_bound_py_any(py)?,
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_bound_py_any(py)?
            } else if let Some(u) = n.as_u64() {
                u.into_bound_py_any(py)?
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_bound_py_any(py)?
            }
        }
        Value::String(s) => s.into_bound_py_any(py)?,
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| json_to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// Takes the values of a model dict that are not plain data (a `ModalData`)
/// out of the conversion: `None` to convert the value as plain data,
/// `Some(None)` to leave its key out (the caller keeps the object), or
/// `Some(Some(v))` for the value `v` that stands for it.
pub type Leaf<'a> =
    dyn FnMut(&Bound<'_, PyAny>, &str) -> PyResult<Option<Option<toml::Value>>> + 'a;

/// A Python value (a model dict, keyword arguments) as an in-memory TOML
/// value (no text: the value is deserialised into the core's spec types).
/// `None` means "key absent" and returns `Ok(None)`; `leaf` handles objects
/// that are not plain data. `key` is the key path named in errors.
pub fn py_to_toml(
    ob: &Bound<'_, PyAny>,
    key: &str,
    leaf: &mut Leaf<'_>,
) -> PyResult<Option<toml::Value>> {
    if ob.is_none() {
        return Ok(None);
    }
    if let Some(v) = leaf(ob, key)? {
        return Ok(v);
    }
    if ob.is_instance_of::<PyBool>() {
        return Ok(Some(toml::Value::Boolean(ob.extract()?)));
    }
    if ob.is_instance_of::<PyInt>() {
        let i: i64 = ob.extract().map_err(|_| {
            PyValueError::new_err(format!("model dict: key `{key}`: integer out of range"))
        })?;
        return Ok(Some(toml::Value::Integer(i)));
    }
    if ob.is_instance_of::<PyFloat>() {
        return Ok(Some(toml::Value::Float(ob.extract()?)));
    }
    if ob.is_instance_of::<PyString>() {
        return Ok(Some(toml::Value::String(ob.extract()?)));
    }
    if let Ok(d) = ob.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, v) in d.iter() {
            let ks: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "model dict: key `{key}`: dictionary keys must be strings, got {k:?}"
                ))
            })?;
            let sub = if key.is_empty() {
                ks.clone()
            } else {
                format!("{key}.{ks}")
            };
            if let Some(x) = py_to_toml(&v, &sub, leaf)? {
                t.insert(ks, x);
            }
        }
        return Ok(Some(toml::Value::Table(t)));
    }
    if ob.is_instance_of::<PyList>() || ob.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for (i, v) in ob.try_iter()?.enumerate() {
            let v = v?;
            let sub = format!("{key}[{i}]");
            match py_to_toml(&v, &sub, leaf)? {
                Some(x) => out.push(x),
                None => {
                    return Err(PyValueError::new_err(format!(
                        "model dict: key `{sub}`: None inside a list"
                    )));
                }
            }
        }
        return Ok(Some(toml::Value::Array(out)));
    }
    // numpy arrays and scalars: their Python equivalent.
    if ob.hasattr("tolist")? {
        let plain = ob.call_method0("tolist")?;
        if !plain.is(ob) {
            return py_to_toml(&plain, key, leaf);
        }
    }
    // os.PathLike
    if ob.hasattr("__fspath__")? {
        let p = ob.call_method0("__fspath__")?;
        return py_to_toml(&p, key, leaf);
    }
    Err(PyTypeError::new_err(format!(
        "model dict: key `{key}`: cannot use a value of type {} (expected a number, string, bool, list, dict, numpy array, path or ModalData)",
        ob.get_type().qualname()?
    )))
}
