//! Sweeps from Python (docs/sweep.md): `SweepPlan`, the checked sweep that
//! `dasfa.sweep` runs on local threads or sends to Dask workers. It pickles
//! as its model (the `Study` bytes and angle overrides, `Model.__reduce__`)
//! and its resolved spec (JSON), so a worker rebuilds the same plan without
//! the model files; only the output directory (and a closed-loop scenario
//! file) must be on a file system the workers share.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use dasfa_core::sweep::{AngleValues, Plan, SweepInput, SweepOverrides, SweepSource, SweepSpec};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};

use crate::convert::py_to_toml;
use crate::errors::BindResult;
use crate::model::PyModel;

/// A sweep checked against its model, ready to run chunk by chunk
/// (`dasfa.sweep` makes and runs one; docs/sweep.md).
#[pyclass(frozen, module = "dasfa", name = "SweepPlan")]
pub struct PySweepPlan {
    plan: Arc<Plan>,
    /// The model it was made from (pickled with it).
    model: Py<PyModel>,
    /// The resolved spec as JSON (pickled with it).
    spec_json: String,
}

impl PySweepPlan {
    /// The plan of the resolved `spec` on `model` (its `at_angles` angles
    /// become one-point grids under the grids `spec` names).
    fn make(
        py: Python<'_>,
        model: Py<PyModel>,
        mut spec: SweepSpec,
        source: &SweepSource,
    ) -> BindResult<PySweepPlan> {
        let study = model.get().study().clone();
        for o in model.get().overrides() {
            spec.angles
                .entry(o.name.clone())
                .or_insert_with(|| AngleValues::Text(format!("{:?}", o.angle.to_degrees())));
        }
        let spec_json =
            serde_json::to_string(&spec).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let plan = py.detach(|| Plan::new(&study, spec, source))?;
        Ok(PySweepPlan {
            plan: Arc::new(plan),
            model,
            spec_json,
        })
    }
}

impl PySweepPlan {
    /// `c` as a chunk index of this sweep (a `ValueError` past the last).
    fn check_chunk(&self, c: usize) -> PyResult<()> {
        if c < self.plan.n_chunks() {
            return Ok(());
        }
        Err(PyValueError::new_err(format!(
            "chunk {c}: the sweep has {} chunks",
            self.plan.n_chunks()
        )))
    }
}

/// A model argument: a `Model`, or a model.toml path.
fn model_of(py: Python<'_>, model: &Bound<'_, PyAny>) -> BindResult<Py<PyModel>> {
    if let Ok(m) = model.cast::<PyModel>() {
        return Ok(m.clone().unbind());
    }
    if let Ok(p) = model.extract::<PathBuf>() {
        return Ok(Py::new(py, PyModel::load(py, p)?)?);
    }
    Err(PyTypeError::new_err("SweepPlan: model is a dasfa.Model or a model.toml path").into())
}

#[pymethods]
impl PySweepPlan {
    /// The sweep `spec` of `model` (a `Model` or a model.toml path): a sweep
    /// file path (its keys at the top level or under `[sweep]`), a dict with
    /// those keys, or None for the model's `[sweep]` table. `angles`
    /// (`{appendage: "0:360:5" | [0, 90] | 30}`, degrees), `cases`, `seed`,
    /// `chunk` and `scenario` replace the spec's keys as `dasfa sweep`'s
    /// options do. Raises `ModelError` naming the key (file and line for a
    /// file) for a bad spec.
    #[new]
    #[pyo3(signature = (model, spec=None, *, angles=None, cases=None, seed=None, chunk=None, scenario=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        model: &Bound<'_, PyAny>,
        spec: Option<&Bound<'_, PyAny>>,
        angles: Option<&Bound<'_, PyDict>>,
        cases: Option<u64>,
        seed: Option<u64>,
        chunk: Option<u64>,
        scenario: Option<PathBuf>,
    ) -> BindResult<PySweepPlan> {
        let model = model_of(py, model)?;
        let input = match spec {
            None => SweepInput::Model,
            Some(s) if s.is_instance_of::<PyDict>() => {
                let mut leaf = |_: &Bound<'_, PyAny>,
                                _: &str|
                 -> PyResult<Option<Option<toml::Value>>> { Ok(None) };
                match py_to_toml(s, "sweep", &mut leaf)? {
                    Some(toml::Value::Table(t)) => SweepInput::Table(t),
                    _ => SweepInput::Table(toml::Table::new()),
                }
            }
            Some(s) => match s.extract::<PathBuf>() {
                Ok(p) => SweepInput::File(p),
                Err(_) => {
                    return Err(PyTypeError::new_err(
                        "SweepPlan: spec is a sweep file path, a dict with the keys of [sweep], or None",
                    )
                    .into())
                }
            },
        };
        let mut overrides = SweepOverrides {
            scenario,
            cases,
            seed,
            chunk,
            ..Default::default()
        };
        if let Some(a) = angles {
            for (k, v) in a.iter() {
                let name: String = k.extract()?;
                let text = if let Ok(s) = v.cast::<PyString>() {
                    s.to_string()
                } else if let Ok(x) = v.extract::<f64>() {
                    format!("{x:?}")
                } else if let Ok(xs) = v.extract::<Vec<f64>>() {
                    xs.iter()
                        .map(|x| format!("{x:?}"))
                        .collect::<Vec<_>>()
                        .join(",")
                } else {
                    return Err(PyTypeError::new_err(format!(
                        "SweepPlan: angles[{name:?}] is a grid text \"0:360:5\", a number or a list of numbers (degrees)"
                    ))
                    .into());
                };
                overrides.angles.push((name, text));
            }
        }
        let study = model.get().study().clone();
        let (spec, source) = py.detach(|| SweepSpec::resolve(&study, &input, &overrides))?;
        PySweepPlan::make(py, model, spec, &source)
    }

    /// The plan of `__reduce__`'s state: the model and the resolved spec (JSON).
    #[staticmethod]
    fn _from_parts(py: Python<'_>, model: Py<PyModel>, spec_json: &str) -> BindResult<PySweepPlan> {
        let spec: SweepSpec = serde_json::from_str(spec_json)
            .map_err(|e| PyValueError::new_err(format!("SweepPlan: bad spec JSON: {e}")))?;
        PySweepPlan::make(py, model, spec, &SweepSource::memory())
    }

    /// Pickling (Dask scatters the plan to its workers once): the model and
    /// the resolved spec.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let me = slf.get();
        let ctor = slf.get_type().getattr("_from_parts")?;
        let args = (me.model.clone_ref(py), me.spec_json.clone()).into_pyobject(py)?;
        (ctor, args).into_pyobject(py)
    }

    /// Cases in the sweep (grid points x draws).
    #[getter]
    fn n_cases(&self) -> u64 {
        self.plan.n_cases()
    }

    /// Grid points (the tensor product of the angle grids).
    #[getter]
    fn n_grid_points(&self) -> u64 {
        self.plan.n_grid_points()
    }

    /// Cases per chunk.
    #[getter]
    fn chunk_size(&self) -> u64 {
        self.plan.chunk_size()
    }

    /// Chunks (one Parquet part each in `cases/` and `arrays/`).
    #[getter]
    fn n_chunks(&self) -> usize {
        self.plan.n_chunks()
    }

    /// The cases `(start, stop)` of chunk `c` (stop excluded).
    fn chunk_cases(&self, c: usize) -> PyResult<(u64, u64)> {
        self.check_chunk(c)?;
        let r = self.plan.chunk_cases(c);
        Ok((r.start, r.end))
    }

    /// The column names of the cases table, in order.
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.plan.case_columns()
    }

    /// The hash of the model, spec and scenario this plan computes (the
    /// `model_hash` of sweep.json).
    #[getter]
    fn model_hash(&self) -> String {
        self.plan.model_hash().to_string()
    }

    /// Prepare `out` for this sweep: create it and write sweep.json; an
    /// `out` holding another sweep is an error unless `force` (which removes
    /// its parts).
    #[pyo3(signature = (out, *, force=false))]
    fn prepare(&self, py: Python<'_>, out: PathBuf, force: bool) -> BindResult<()> {
        let plan = self.plan.clone();
        Ok(py.detach(move || plan.prepare(&out, force))?)
    }

    /// Whether chunk `c`'s parts in `out` are complete (a re-run skips it).
    fn chunk_complete(&self, out: PathBuf, c: usize) -> bool {
        self.plan.chunk_complete(&out, c)
    }

    /// Compute chunk `c` and write its parts into `out` (prepared), with
    /// the GIL released; returns how many of its cases failed (their rows
    /// hold the error). What a Dask task calls.
    fn run_chunk(&self, py: Python<'_>, c: usize, out: PathBuf) -> BindResult<u64> {
        self.check_chunk(c)?;
        let plan = self.plan.clone();
        Ok(py.detach(move || plan.run_chunk(c, &out))?)
    }

    /// Run every chunk not complete in `out` on `jobs` local threads
    /// (default all cores), the GIL released. Returns `{"cases", "failed",
    /// "chunks_run", "chunks_skipped", "cases_run"}`.
    #[pyo3(signature = (out, *, jobs=None, force=false))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        out: PathBuf,
        jobs: Option<usize>,
        force: bool,
    ) -> BindResult<Bound<'py, PyDict>> {
        let plan = self.plan.clone();
        let s = py.detach(move || {
            let cancel = AtomicBool::new(false);
            plan.run(&out, jobs.unwrap_or(0), force, &|_| {}, &cancel)
        })?;
        let d = PyDict::new(py);
        d.set_item("cases", s.cases)?;
        d.set_item("failed", s.failed)?;
        d.set_item("chunks_run", s.chunks_run)?;
        d.set_item("chunks_skipped", s.chunks_skipped)?;
        d.set_item("cases_run", s.cases_run)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "<dasfa.SweepPlan {} cases ({} grid points), {} chunks of {}>",
            self.plan.n_cases(),
            self.plan.n_grid_points(),
            self.plan.n_chunks(),
            self.plan.chunk_size()
        )
    }
}
