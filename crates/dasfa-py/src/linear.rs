//! `StateSpace` and `Model.linearize` (the core's `linear` module).
#![allow(non_snake_case)]

use std::sync::Arc;

use dasfa_core::linear::{
    InputSpec, LinearOptions, OutputSpec, SecondOrderModel, StateSpace, Translation,
};
use nalgebra::{Complex, DMatrix};
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{Complex64, IntoPyArray, PyArrayDyn};
use pyo3::exceptions::{PyImportError, PyKeyError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};

use crate::convert::{matrix, py_to_toml, read_array, set_matrices, vector, Ext, PyArr};
use crate::errors::BindResult;

/// A continuous-time linear model `xdot = A x + B u`, `y = C x + D u` with
/// named inputs, outputs and states (SI units of the channels, docs/linear.md).
///
/// Immutable. `A` `(n, n)`, `B` `(n, m)`, `C` `(p, n)`, `D` `(p, m)`: each
/// access returns a new float64 C-contiguous array (a copy).
#[pyclass(frozen, module = "dasfa", name = "StateSpace")]
pub struct PyStateSpace {
    ss: Arc<StateSpace>,
    /// Natural frequencies of the second-order model, Hz (None for a reduced model).
    freqs: Option<Vec<f64>>,
    /// The second-order model it came from (None for a reduced model).
    so: Option<Arc<SecondOrderModel>>,
}

impl PyStateSpace {
    /// Wrap a core state space.
    pub fn new(
        ss: StateSpace,
        freqs: Option<Vec<f64>>,
        so: Option<SecondOrderModel>,
    ) -> PyStateSpace {
        PyStateSpace {
            ss: Arc::new(ss),
            freqs,
            so: so.map(Arc::new),
        }
    }
}

/// Channel indices picked by name (all when `None`).
fn pick(names: &[String], given: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Vec<usize>> {
    let Some(g) = given else {
        return Ok((0..names.len()).collect());
    };
    let list: Vec<String> = if g.is_instance_of::<PyString>() {
        vec![g.extract()?]
    } else {
        g.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "{what}: expected a channel name or a list of names"
            ))
        })?
    };
    list.iter()
        .map(|n| {
            names.iter().position(|x| x == n).ok_or_else(|| {
                PyKeyError::new_err(format!(
                    "{what}: no channel `{n}`; the model has {}",
                    names.join(", ")
                ))
            })
        })
        .collect()
}

/// `G(jw) = C (jw I - A)^-1 B + D` for the chosen rows and columns, `(n_f, p, m)`.
fn response(
    ss: &StateSpace,
    freqs_hz: &[f64],
    outs: &[usize],
    ins: &[usize],
) -> dasfa_core::Result<Vec<Complex64>> {
    let n = ss.n_states();
    let Bs = DMatrix::from_fn(n, ins.len(), |i, j| Complex::new(ss.B[(i, ins[j])], 0.0));
    let mut out = Vec::with_capacity(freqs_hz.len() * outs.len() * ins.len());
    for &f in freqs_hz {
        let w = 2.0 * std::f64::consts::PI * f;
        let Z = DMatrix::from_fn(n, n, |i, j| {
            let d = if i == j { w } else { 0.0 };
            Complex::new(-ss.A[(i, j)], d)
        });
        let X = Z.lu().solve(&Bs).ok_or_else(|| {
            dasfa_core::Error::numerical(
                "frequency response",
                format!("jwI - A is singular at {f} Hz (a pole on the imaginary axis; use f > 0)"),
            )
        })?;
        for &o in outs {
            for (jc, &i) in ins.iter().enumerate() {
                let mut g = Complex::new(ss.D[(o, i)], 0.0);
                for k in 0..n {
                    g += X[(k, jc)] * ss.C[(o, k)];
                }
                out.push(Complex64::new(g.re, g.im));
            }
        }
    }
    Ok(out)
}

#[pymethods]
impl PyStateSpace {
    /// State matrix A, `(n_states, n_states)`, 1/s (a copy).
    #[getter]
    fn A<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.ss.A)
    }

    /// Input matrix B, `(n_states, n_inputs)` (a copy).
    #[getter]
    fn B<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.ss.B)
    }

    /// Output matrix C, `(n_outputs, n_states)` (a copy).
    #[getter]
    fn C<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.ss.C)
    }

    /// Feedthrough D, `(n_outputs, n_inputs)` (a copy).
    #[getter]
    fn D<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.ss.D)
    }

    /// Input names, one per column of B (`torque_x`, `hinge_torque:array_py`, ...).
    #[getter]
    fn input_names(&self) -> Vec<String> {
        self.ss.input_names.clone()
    }

    /// Output names, one per row of C (`attitude_x`, `rate_y`, ...).
    #[getter]
    fn output_names(&self) -> Vec<String> {
        self.ss.output_names.clone()
    }

    /// State names, one per row of A (`q:phi_x`, `qdot:eta_array_py_1`, ...).
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.ss.state_names.clone()
    }

    /// Number of states.
    #[getter]
    fn n_states(&self) -> usize {
        self.ss.n_states()
    }

    /// Number of inputs.
    #[getter]
    fn n_inputs(&self) -> usize {
        self.ss.n_inputs()
    }

    /// Number of outputs.
    #[getter]
    fn n_outputs(&self) -> usize {
        self.ss.n_outputs()
    }

    /// Natural frequencies of the linearised model, Hz, ascending, one per
    /// coordinate q (zeros for the rigid-body ones), `(n_states // 2,)`;
    /// None for a reduced model (its states are not modal coordinates).
    #[getter]
    fn frequencies_hz<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Option<Bound<'py, PyArrayDyn<f64>>>> {
        self.freqs.as_ref().map(|f| vector(py, f)).transpose()
    }

    /// The second-order model `M qddot + D qdot + K q = B_u u`,
    /// `y = C_q q + C_v qdot + C_a qddot` it was made from, as a dict of copies
    /// (`M`, `D`, `K` `(n_q, n_q)`, `B_u` `(n_q, m)`, `C_q`, `C_v`, `C_a`
    /// `(p, n_q)`, `dof_names`, `n_rigid`); None for a reduced model.
    #[getter]
    fn second_order<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(so) = &self.so else { return Ok(None) };
        let d = PyDict::new(py);
        set_matrices(
            &d,
            &[
                ("M", &so.M),
                ("D", &so.D),
                ("K", &so.K),
                ("B_u", &so.B_u),
                ("C_q", &so.C_q),
                ("C_v", &so.C_v),
                ("C_a", &so.C_a),
            ],
        )?;
        d.set_item("dof_names", so.dof_names.clone())?;
        d.set_item("n_rigid", so.n_rigid)?;
        Ok(Some(d))
    }

    /// Frequency response `G(jw) = C (jw I - A)^-1 B + D` at `freqs_hz` (Hz, > 0),
    /// complex128, shape `(n_freqs, n_outputs, n_inputs)` (or only the channels
    /// named by `outputs` / `inputs`, in that order). GIL released.
    #[pyo3(signature = (freqs_hz, *, inputs=None, outputs=None))]
    fn frequency_response<'py>(
        &self,
        py: Python<'py>,
        freqs_hz: &Bound<'py, PyAny>,
        inputs: Option<&Bound<'py, PyAny>>,
        outputs: Option<&Bound<'py, PyAny>>,
    ) -> BindResult<Bound<'py, PyArrayDyn<Complex64>>> {
        let (_, f) = read_array(freqs_hz, "freqs_hz", &[Ext::Any("n_freqs")])?;
        if let Some(x) = f.iter().find(|x| **x <= 0.0) {
            return Err(PyValueError::new_err(format!(
                "freqs_hz: {x} Hz, expected frequencies > 0"
            ))
            .into());
        }
        let ins = pick(&self.ss.input_names, inputs, "inputs")?;
        let outs = pick(&self.ss.output_names, outputs, "outputs")?;
        let ss = self.ss.clone();
        let (o2, i2) = (outs.clone(), ins.clone());
        let g = py.detach(move || response(&ss, &f, &o2, &i2))?;
        let shape = [
            g.len() / (outs.len() * ins.len()).max(1),
            outs.len(),
            ins.len(),
        ];
        let a = ArrayD::from_shape_vec(IxDyn(&shape), g)
            .map_err(|e| PyValueError::new_err(format!("internal shape error: {e}")))?;
        Ok(a.into_pyarray(py))
    }

    /// `scipy.signal.StateSpace(A, B, C, D)` (needs scipy).
    fn to_scipy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let sig = py.import("scipy.signal").map_err(|e| {
            PyImportError::new_err(format!(
                "StateSpace.to_scipy() needs scipy (pip install scipy): {e}"
            ))
        })?;
        sig.getattr("StateSpace")?
            .call1((self.A(py)?, self.B(py)?, self.C(py)?, self.D(py)?))
    }

    /// `control.ss(A, B, C, D)` with the channel and state names (needs
    /// python-control: `pip install control`).
    fn to_control<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let ct = py.import("control").map_err(|e| {
            PyImportError::new_err(format!(
                "StateSpace.to_control() needs python-control (pip install control): {e}"
            ))
        })?;
        let kw = PyDict::new(py);
        kw.set_item("inputs", PyList::new(py, &self.ss.input_names)?)?;
        kw.set_item("outputs", PyList::new(py, &self.ss.output_names)?)?;
        kw.set_item("states", PyList::new(py, &self.ss.state_names)?)?;
        ct.getattr("ss")?.call(
            (self.A(py)?, self.B(py)?, self.C(py)?, self.D(py)?),
            Some(&kw),
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "StateSpace(n_states={}, inputs={:?}, outputs={:?})",
            self.ss.n_states(),
            self.ss.input_names,
            self.ss.output_names
        )
    }
}

/// Channel groups from Python: a name (`"torque"`), a dict (a model.toml
/// table, `{'kind': 'force', 'node': 'array_py:1012'}`) or a list of them.
fn channel_values(ob: &Bound<'_, PyAny>, arg: &str) -> PyResult<Vec<toml::Value>> {
    let mut none =
        |_: &Bound<'_, PyAny>, _: &str| -> PyResult<Option<Option<toml::Value>>> { Ok(None) };
    let v = py_to_toml(ob, arg, &mut none)?;
    Ok(match v {
        Some(toml::Value::Array(a)) => a,
        Some(x) => vec![x],
        None => vec![],
    })
}

/// The options of a linear model: `base` (what the model's tables say),
/// with the arguments given on top.
pub fn linear_options(
    base: LinearOptions,
    inputs: Option<&Bound<'_, PyAny>>,
    outputs: Option<&Bound<'_, PyAny>>,
    translation: Option<&str>,
) -> BindResult<LinearOptions> {
    let mut opts = base;
    if let Some(i) = inputs {
        opts.inputs = channel_values(i, "inputs")?
            .iter()
            .enumerate()
            .map(|(k, v)| InputSpec::from_toml(v, &format!("inputs[{k}]")))
            .collect::<dasfa_core::Result<_>>()?;
    }
    if let Some(o) = outputs {
        opts.outputs = channel_values(o, "outputs")?
            .iter()
            .enumerate()
            .map(|(k, v)| OutputSpec::from_toml(v, &format!("outputs[{k}]")))
            .collect::<dasfa_core::Result<_>>()?;
    }
    if let Some(t) = translation {
        opts.translation = Translation::parse(t)?;
    }
    Ok(opts)
}
