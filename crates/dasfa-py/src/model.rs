//! `Model`: an assembled spacecraft at given hinge angles, and `build`.
#![allow(non_snake_case)]

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use dasfa_core::assembly::{Assembler, HingeRotationEffect, SystemModel, SystemModes};
use dasfa_core::campbell::CampbellDiagram;
use dasfa_core::io::model_json::model_json;
use dasfa_core::io::write_atomic;
use dasfa_core::linear::log_grid;
use dasfa_core::lpv::{grid_at, LpvOptions, LpvSet};
use dasfa_core::modal::ModalData;
use dasfa_core::model::{
    load_model, spec_from_fn, ModalInput, ModelDocument, ModelSpec, SpecOrigin,
};
use dasfa_core::report::html::{study_report, write_report};
use dasfa_core::report::scene::{mode_vector, Scene};
use dasfa_core::sim::{PD_ACTUATORS, PD_SENSORS};
use dasfa_core::workflow::{AngleGrid, AngleOverride, ReductionArgs, Stage, Study};
use pyo3::exceptions::{PyKeyError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyInt, PyTuple};

use crate::convert::{array, json_to_py, matrix, py_to_toml, vec3, vector, PyArr};
use crate::errors::{core_to_py, with_location, BindError, BindResult, ModelError};
use crate::linear::{linear_options, PyStateSpace};
use crate::modal::{PyCompleteness, PyInvariants, PyModalData};
use crate::reduce::reduce_model;
use crate::sim::{scenario_from, simulate, SimModel};

/// An assembled hybrid-coordinate model at one set of hinge angles.
///
/// Coordinates (`dof_names`): `v` (3), `omega` (3), the free or driven
/// hinge angles, the body's modal coordinates, each appendage's modal
/// coordinates (docs/theory.md section 3). Immutable: `at_angles` returns a new
/// model. Every array property returns a new float64 C-contiguous array (a copy).
#[pyclass(frozen, module = "dasfa", name = "Model")]
pub struct PyModel {
    /// The model and its workflow (shared by the models `at_angles` makes).
    study: Arc<Study>,
    /// The hinge angles given to `at_angles`, in order (later ones win).
    overrides: Vec<AngleOverride>,
    sys: Arc<SystemModel>,
    modes: OnceLock<Arc<SystemModes>>,
}

impl PyModel {
    fn from_document(py: Python<'_>, doc: ModelDocument) -> BindResult<PyModel> {
        let (study, sys) = py.detach(|| -> dasfa_core::Result<_> {
            let study = Study::new(doc)?;
            let sys = study.at_angles(&study.angles(Stage::Build, &[])?)?;
            Ok((study, sys))
        })?;
        Ok(PyModel {
            study: Arc::new(study),
            overrides: Vec::new(),
            sys: Arc::new(sys),
            modes: OnceLock::new(),
        })
    }

    /// The model's study (shared with the models `at_angles` makes).
    pub(crate) fn study(&self) -> &Arc<Study> {
        &self.study
    }

    /// The hinge angles given to `at_angles`, in order (later ones win).
    pub(crate) fn overrides(&self) -> &[AngleOverride] {
        &self.overrides
    }

    /// The model of the model.toml `path`.
    pub(crate) fn load(py: Python<'_>, path: PathBuf) -> BindResult<PyModel> {
        let doc = py.detach(|| load_model(&path))?;
        PyModel::from_document(py, doc)
    }

    fn asm(&self) -> &Arc<Assembler> {
        self.study.assembler()
    }

    /// The system modes, solved once per model (GIL released).
    fn modes(&self, py: Python<'_>) -> BindResult<Arc<SystemModes>> {
        if let Some(m) = self.modes.get() {
            return Ok(m.clone());
        }
        let (study, sys) = (self.study.clone(), self.sys.clone());
        let m = Arc::new(py.detach(|| study.modes(&sys))?);
        Ok(self.modes.get_or_init(|| m).clone())
    }

    fn appendage_index(&self, ob: &Bound<'_, PyAny>) -> PyResult<usize> {
        let apps = &self.asm().spacecraft.appendages;
        if ob.is_instance_of::<PyInt>() {
            let i: usize = ob.extract()?;
            if i < apps.len() {
                return Ok(i);
            }
            return Err(PyKeyError::new_err(format!(
                "appendage index {i} out of range: the model has {} appendages",
                apps.len()
            )));
        }
        let name: String = ob.extract().map_err(|_| {
            PyTypeError::new_err("appendage: expected a name (str) or an index (int)")
        })?;
        self.asm().spacecraft.appendage_index(&name).ok_or_else(|| {
            PyKeyError::new_err(format!(
                "no appendage named `{name}`; the model has {:?}",
                apps.iter().map(|a| a.name.as_str()).collect::<Vec<_>>()
            ))
        })
    }

    /// The system frequencies with `hinge_rotation` toggled (None when no
    /// appendage hangs on the flexible body), GIL released.
    fn effect(&self, py: Python<'_>) -> BindResult<Option<HingeRotationEffect>> {
        let modes = self.modes(py)?;
        let (study, sys) = (self.study.clone(), self.sys.clone());
        Ok(py.detach(|| study.hinge_rotation_effect(&sys, &modes))?)
    }

    /// `{appendage name or index: angle}` (rad, degrees with `degrees`) as
    /// overrides on top of this model's own.
    fn overrides_with(
        &self,
        angles: Option<&Bound<'_, PyAny>>,
        degrees: bool,
        what: &str,
    ) -> BindResult<Vec<AngleOverride>> {
        let mut out = self.overrides.clone();
        let Some(angles) = angles else {
            return Ok(out);
        };
        let items = angles.call_method0("items").map_err(|_| {
            PyTypeError::new_err(format!(
                "{what}: expected a mapping {{appendage name: angle}}"
            ))
        })?;
        for item in items.try_iter()? {
            let (k, v): (Bound<'_, PyAny>, f64) = item?.extract()?;
            let i = self.appendage_index(&k)?;
            if !v.is_finite() {
                return Err(
                    PyValueError::new_err(format!("{what}: angle {v} is not finite")).into(),
                );
            }
            out.push(AngleOverride {
                name: self.asm().spacecraft.appendages[i].name.clone(),
                angle: if degrees { v.to_radians() } else { v },
            });
        }
        Ok(out)
    }

    /// The assembled model for `stage` with this model's and the call's
    /// angle overrides (the one angle rule of `Study::angles`; reassembled
    /// only when the angles differ from this model's).
    fn system_at(
        &self,
        py: Python<'_>,
        stage: Stage,
        overrides: &[AngleOverride],
    ) -> BindResult<Arc<SystemModel>> {
        let th = self.study.angles(stage, overrides)?;
        if th == self.sys.angles {
            return Ok(self.sys.clone());
        }
        let study = self.study.clone();
        Ok(Arc::new(py.detach(|| study.at_angles(&th))?))
    }

    fn json(&self, py: Python<'_>) -> BindResult<serde_json::Value> {
        let modes = self.modes(py)?;
        let effect = self.effect(py)?;
        Ok(model_json(self.asm(), &self.sys, &modes, effect.as_ref()))
    }
}

/// The error of a model dict: a key error names the dict's key path
/// (`model dict: key `core.mass`: ...`), with the exception's `key` set.
fn dict_error(e: dasfa_core::Error) -> PyErr {
    match e {
        dasfa_core::Error::Spec { key, message } => with_location(
            ModelError::new_err(format!("model dict: key `{key}`: {message}")),
            None,
            Some(key),
            None,
        ),
        other => core_to_py(other),
    }
}

/// Put the `ModalData` found at `key` of a model dict into `spec`: it may
/// stand only for a component's `modal`.
fn place_modal(spec: &mut ModelSpec, key: &str, data: Arc<ModalData>) -> PyResult<()> {
    let slot = if key == "body.modal" {
        spec.body.as_mut().map(|b| &mut b.modal)
    } else {
        key.strip_prefix("appendage[")
            .and_then(|r| r.strip_suffix("].modal"))
            .and_then(|i| i.parse::<usize>().ok())
            .and_then(|i| spec.appendage.get_mut(i))
            .map(|a| &mut a.modal)
    };
    match slot {
        Some(s) => {
            *s = Some(ModalInput::Memory(data));
            Ok(())
        }
        None => Err(PyTypeError::new_err(format!(
            "model dict: key `{key}`: a ModalData goes only at `body.modal` or `appendage[i].modal`"
        ))),
    }
}

fn to_toml_py<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    let json = serde_json::to_value(v).map_err(|e| PyValueError::new_err(e.to_string()))?;
    json_to_py(py, &json)
}

#[pymethods]
impl PyModel {
    /// Build the model described by a model.toml file.
    #[staticmethod]
    fn from_toml(py: Python<'_>, path: PathBuf) -> BindResult<PyModel> {
        let doc = py.detach(|| load_model(&path))?;
        PyModel::from_document(py, doc)
    }

    /// Pickling (`pickle`, `copy.deepcopy`, Dask and multiprocessing
    /// workers): the model travels as the bytes of
    /// `dasfa_core::workflow::Study::to_bytes` (the validated spacecraft in
    /// SI, kept modes and all, and the `[reduction]` / `[linear]` tables) and
    /// this model's hinge-angle overrides (rad). No file is read back when
    /// it is unpickled, and the unpickled model is the same to the last bit.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let me = slf.get();
        let bytes = {
            let study = me.study.clone();
            py.detach(move || study.to_bytes())
        };
        let overrides: Vec<(String, f64)> = me
            .overrides
            .iter()
            .map(|o| (o.name.clone(), o.angle))
            .collect();
        let ctor = slf.get_type().getattr("_from_bytes")?;
        let args = (PyBytes::new(py, &bytes), overrides).into_pyobject(py)?;
        (ctor, args).into_pyobject(py)
    }

    /// The model of `Model.__reduce__`'s state: the study bytes and the
    /// hinge-angle overrides `[(appendage, angle rad)]`. Raises `ModelError`
    /// for bytes that are not a serialised dasfa study.
    #[staticmethod]
    fn _from_bytes(
        py: Python<'_>,
        data: &[u8],
        overrides: Vec<(String, f64)>,
    ) -> BindResult<PyModel> {
        let study = py.detach(|| Study::from_bytes(data))?;
        let overrides: Vec<AngleOverride> = overrides
            .into_iter()
            .map(|(name, angle)| AngleOverride { name, angle })
            .collect();
        let study = Arc::new(study);
        let sys = {
            let (study, ov) = (study.clone(), overrides.clone());
            py.detach(move || -> dasfa_core::Result<_> {
                study.at_angles(&study.angles(Stage::Build, &ov)?)
            })?
        };
        Ok(PyModel {
            study,
            overrides,
            sys: Arc::new(sys),
            modes: OnceLock::new(),
        })
    }

    /// Build a model from a dict with the keys of model.toml
    /// (`{'model': {...}, 'core': {...}, 'body': {...}, 'appendage': [{...}, ...]}`,
    /// docs/model-toml.md). A `modal` value may be a `ModalData`, a path, or
    /// `{'path': ..., 'bdf': ..., 'subcase': ..., 'units': ...}`; numpy arrays
    /// are accepted wherever model.toml has a list. Relative paths resolve
    /// against `base_dir` (default: the working directory).
    ///
    /// Raises `ModelError` naming the key for a missing, unknown or bad key.
    #[staticmethod]
    #[pyo3(signature = (spec, *, base_dir=None))]
    fn from_dict(
        py: Python<'_>,
        spec: &Bound<'_, PyAny>,
        base_dir: Option<PathBuf>,
    ) -> BindResult<PyModel> {
        if !spec.is_instance_of::<PyDict>() {
            return Err(PyTypeError::new_err(
                "Model.from_dict: expected a dict with the keys of model.toml",
            )
            .into());
        }
        // The dict becomes the core's ModelSpec directly; ModalData objects
        // are shared with it as they are (no copy, no file).
        let mut given: Vec<(String, Arc<ModalData>)> = Vec::new();
        let mut leaf =
            |ob: &Bound<'_, PyAny>, key: &str| -> PyResult<Option<Option<toml::Value>>> {
                let Ok(md) = ob.cast::<PyModalData>() else {
                    return Ok(None);
                };
                given.push((key.to_string(), md.get().inner.clone()));
                Ok(Some(None))
            };
        let empty = || toml::Value::Table(toml::Table::new());
        let mut first = Some(py_to_toml(spec, "", &mut leaf)?.unwrap_or_else(empty));
        // Valid dicts are deserialized once without key-path tracking; an
        // invalid one is converted again (ModalData leaves skipped) for the
        // error's key path.
        let mut again_err = None;
        let parsed: dasfa_core::Result<ModelSpec> = spec_from_fn(|| {
            first.take().unwrap_or_else(|| {
                let mut skip = |ob: &Bound<'_, PyAny>, _: &str| {
                    Ok(ob.cast::<PyModalData>().ok().map(|_| None))
                };
                match py_to_toml(spec, "", &mut skip) {
                    Ok(v) => v.unwrap_or_else(empty),
                    Err(e) => {
                        again_err = Some(e);
                        empty()
                    }
                }
            })
        });
        if let Some(e) = again_err {
            return Err(e.into());
        }
        let mut spec = parsed.map_err(dict_error)?;
        for (key, data) in given {
            place_modal(&mut spec, &key, data)?;
        }
        let dir = base_dir.unwrap_or_default();
        let doc = py
            .detach(|| ModelDocument::from_spec(&spec, &dir, SpecOrigin::Memory))
            .map_err(|e| BindError::Py(dict_error(e)))?;
        PyModel::from_document(py, doc)
    }

    /// The same model at other hinge angles: `{appendage name or index: angle}`
    /// in rad (degrees with `degrees=True`); appendages not named keep their
    /// angle. Component data is reused; only the assembly is redone.
    #[pyo3(signature = (angles, *, degrees=false))]
    fn at_angles(
        &self,
        py: Python<'_>,
        angles: &Bound<'_, PyAny>,
        degrees: bool,
    ) -> BindResult<PyModel> {
        let overrides = self.overrides_with(Some(angles), degrees, "at_angles")?;
        let sys = self.system_at(py, Stage::Build, &overrides)?;
        Ok(PyModel {
            study: self.study.clone(),
            overrides,
            sys,
            modes: OnceLock::new(),
        })
    }

    /// The linear model about rest (docs/theory.md section 5), `x = [q; qdot]`,
    /// `q = [phi, x (translation="keep"), free hinge angles, modal coordinates]`.
    /// `inputs` / `outputs`: channel groups as in model.toml's `[linear]`
    /// (`"torque"`, `"hinge_torque:array_py"`, `"force_z@array_py:1012"`,
    /// `{'kind': 'force', 'node': 'array_py:1012'}`; outputs `"attitude"`,
    /// `"rate"`, `"modes"`, `"rate@module:21"`, ...; docs/linear.md); the
    /// model's `[linear]` table gives what is not given (default torque in,
    /// attitude and rate out). Hinge angles (the one rule of
    /// `dasfa_core::workflow::Study::angles`): `angles` (`{appendage: angle}`,
    /// rad, degrees with `degrees=True`) and those given to `at_angles` win,
    /// then the `[linear]` table's `angles`, then each hinge's `angle_deg`.
    /// GIL released.
    #[pyo3(signature = (inputs=None, outputs=None, *, translation=None, angles=None, degrees=false))]
    fn linearize(
        &self,
        py: Python<'_>,
        inputs: Option<&Bound<'_, PyAny>>,
        outputs: Option<&Bound<'_, PyAny>>,
        translation: Option<&str>,
        angles: Option<&Bound<'_, PyAny>>,
        degrees: bool,
    ) -> BindResult<PyStateSpace> {
        let base = self.study.linear_config()?.options;
        let opts = linear_options(base, inputs, outputs, translation)?;
        let overrides = self.overrides_with(angles, degrees, "linearize")?;
        let th = self.study.angles(Stage::Linearize, &overrides)?;
        let (study, sys) = (self.study.clone(), self.sys.clone());
        let lin = py.detach(|| study.linearize(&th, &opts, Some(sys.as_ref())))?;
        let freqs = py.detach(|| lin.second_order.frequencies_hz())?;
        Ok(PyStateSpace::new(
            lin.state_space,
            Some(freqs),
            Some(lin.second_order),
        ))
    }

    /// Reduce the linear model (docs/theory.md sections 6 and 8): `method`
    /// `"modal_cost"`, `"balanced"`, `"modal_balanced"` or
    /// `"subsystem_balanced"`; `order` (states of the reduced model, rigid
    /// ones included) or `tolerance` (relative leading value); `residualize`
    /// keeps the elastic static gain. What is not given comes from the
    /// model's `[reduction]` table. `inputs`, `outputs`, `translation`,
    /// `angles` as for `linearize` (defaults: the `[reduction]` table's
    /// channels, else `[linear]`'s, as `dasfa build` / `dasfa reduce` read them). The error is measured on `grid_hz =
    /// (f_min, f_max)` (default 0.01 Hz to 10x the highest kept mode).
    ///
    /// Returns `(reduced StateSpace, report)`: the report is a dict
    /// (`values` the ranked Hankel values / modal costs, `(n_elastic_states,)`;
    /// `states` per state `value`, `kept`, `mode`, `frequency_hz`;
    /// `cut_after`, `order`, `error_bound`, `bound_kind`, `measured` with
    /// `hinf_error` and per-pair errors; `text` the printed report).
    #[pyo3(signature = (method=None, *, order=None, tolerance=None, residualize=None, cluster_tolerance=None, inputs=None, outputs=None, translation=None, angles=None, degrees=false, grid_hz=None))]
    #[allow(clippy::too_many_arguments)]
    fn reduce<'py>(
        &self,
        py: Python<'py>,
        method: Option<String>,
        order: Option<usize>,
        tolerance: Option<f64>,
        residualize: Option<bool>,
        cluster_tolerance: Option<f64>,
        inputs: Option<&Bound<'py, PyAny>>,
        outputs: Option<&Bound<'py, PyAny>>,
        translation: Option<&str>,
        angles: Option<&Bound<'py, PyAny>>,
        degrees: bool,
        grid_hz: Option<(f64, f64)>,
    ) -> BindResult<(PyStateSpace, Bound<'py, PyDict>)> {
        if order.is_some() && tolerance.is_some() {
            return Err(PyValueError::new_err("reduce: give order or tolerance, not both").into());
        }
        if let Some((a, b)) = grid_hz {
            if !(a > 0.0 && b > a && b.is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "reduce: grid_hz = ({a}, {b}), expected 0 < f_min < f_max"
                ))
                .into());
            }
        }
        let base = self.study.reduction_channels()?;
        let opts = linear_options(base, inputs, outputs, translation)?;
        let overrides = self.overrides_with(angles, degrees, "reduce")?;
        let sys = self.system_at(py, Stage::Build, &overrides)?;
        let args = ReductionArgs {
            method,
            order,
            tolerance,
            residualize,
            cluster_tolerance,
        };
        reduce_model(py, &self.study, &sys, &opts, &args, grid_hz)
    }

    /// A linear model set over a hinge-angle grid (LPV, docs/lpv.md): the
    /// models at every point of the tensor-product grid `angles`
    /// (`{appendage name or index: grid}`, the first varying slowest; a grid
    /// is a string in degrees as `dasfa linearize --angle`, `"0:180:30"` or
    /// `"0,90,180"`, or a number or a list of numbers in rad, degrees with
    /// `degrees=True`), in one state basis (the full models' states
    /// `x = [q; qdot]` are the same coordinates at every point). The other
    /// hinges at the angles `linearize` would use. `inputs`, `outputs`,
    /// `translation` as for `linearize`. `reduce_order`: also the reduced set
    /// of that many states (rigid ones included) from one balanced
    /// projection of the Gramians summed over the grid, with each point's
    /// error. `grid_hz = (f_min, f_max, n)`: the log-spaced frequency grid of
    /// the errors (default 0.01 to 100 Hz, 200 points, the `--bode-range`
    /// default). `out`: also write `out/lpv.json` and `out/lpv.mat`.
    ///
    /// Returns lpv.json's content as a dict with numpy arrays: `A`
    /// `(n, n, K)`, `B` `(n, m, K)`, `C` `(p, n, K)`, `D` `(p, m, K)`
    /// (`A[:, :, k]` the model at `angles_deg[k]`, `(K, hinges)` in the
    /// order of `hinge_names`), `state_names`, `input_names`,
    /// `output_names`, `frequencies_hz` `(K, n_dof)`, `midpoints` (the
    /// linear-interpolation errors, a list of dicts) and `reduced` (None, or
    /// the reduced set with `projection_left`, `projection_right`,
    /// `errors`). GIL released.
    #[pyo3(signature = (angles, inputs=None, outputs=None, *, translation=None, reduce_order=None, degrees=false, grid_hz=None, out=None))]
    #[allow(clippy::too_many_arguments)]
    fn lpv<'py>(
        &self,
        py: Python<'py>,
        angles: &Bound<'py, PyAny>,
        inputs: Option<&Bound<'py, PyAny>>,
        outputs: Option<&Bound<'py, PyAny>>,
        translation: Option<&str>,
        reduce_order: Option<usize>,
        degrees: bool,
        grid_hz: Option<(f64, f64, usize)>,
        out: Option<PathBuf>,
    ) -> BindResult<Bound<'py, PyDict>> {
        let (f0, f1, nf) = grid_hz.unwrap_or((0.01, 100.0, 200));
        if !(f0 > 0.0 && f1 > f0 && f1.is_finite() && nf >= 2) {
            return Err(PyValueError::new_err(format!(
                "lpv: grid_hz = ({f0}, {f1}, {nf}), expected 0 < f_min < f_max and n >= 2"
            ))
            .into());
        }
        let base = self.study.linear_config()?.options;
        let opts = linear_options(base, inputs, outputs, translation)?;
        let items = angles.call_method0("items").map_err(|_| {
            PyTypeError::new_err("lpv: angles: expected a mapping {appendage name: grid}")
        })?;
        let mut grids = Vec::new();
        for item in items.try_iter()? {
            let (k, v): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item?.extract()?;
            let i = self.appendage_index(&k)?;
            let name = self.asm().spacecraft.appendages[i].name.clone();
            let values = crate::lpv::grid_values(&v, degrees, &format!("lpv: angles[{name:?}]"))?;
            grids.push(AngleGrid {
                name,
                angles: values,
            });
        }
        let th = self.study.angles(Stage::Linearize, &self.overrides)?;
        let grid = grid_at(&self.study, &th, &grids);
        let lpv = LpvOptions {
            reduce_order,
            residualize: false,
            frequencies_hz: log_grid(f0, f1, nf),
            midpoints: true,
        };
        let study = self.study.clone();
        let set = py.detach(|| -> dasfa_core::Result<LpvSet> {
            let set = LpvSet::new(&study, &grid, &opts, &lpv)?;
            if let Some(dir) = &out {
                crate::lpv::write_set(&set, dir)?;
            }
            Ok(set)
        })?;
        crate::lpv::set_dict(py, &set)
    }

    /// A Campbell diagram (docs/lpv.md): the free-free system frequencies
    /// over `angles` of `appendage` (a name or an index; the grid as for
    /// `lpv`: a string in degrees `"0:360:5"`, or a number / list in rad,
    /// degrees with `degrees=True`), the other hinges at this model's
    /// angles, every elastic mode tracked by shape (greedy maximum MAC
    /// between neighbouring angles), as `dasfa linearize --campbell` and the
    /// report's panel. Returns `appendage`, `angles_deg` `(K,)`,
    /// `frequencies_hz` and `mac_to_previous` `(K, n_branches)` (`nan` at
    /// the first angle) and `mode` (`K` lists: the 1-based system mode each
    /// branch is at each angle). GIL released.
    #[pyo3(signature = (appendage, angles, *, degrees=false))]
    fn campbell<'py>(
        &self,
        py: Python<'py>,
        appendage: &Bound<'py, PyAny>,
        angles: &Bound<'py, PyAny>,
        degrees: bool,
    ) -> BindResult<Bound<'py, PyDict>> {
        let i = self.appendage_index(appendage)?;
        let name = self.asm().spacecraft.appendages[i].name.clone();
        let values = crate::lpv::grid_values(angles, degrees, "campbell: angles")?;
        let grid = AngleGrid {
            name,
            angles: values,
        };
        let (study, base) = (self.study.clone(), self.sys.angles.clone());
        let c = py.detach(|| CampbellDiagram::new(&study, &base, &grid))?;
        crate::lpv::campbell_dict(py, &c)
    }

    /// Simulate the nonlinear equations of motion (docs/theory.md section 4,
    /// docs/simulation.md) from this model's hinge angles. The scenario is a
    /// scenario file, or keyword arguments with its keys (`duration`,
    /// `log_interval`, `equations`, `integrator={'method': 'dopri5', 'rtol': ...}`
    /// or `step=h` for rk4, `initial={'euler_deg': [...], 'rate_deg_s': [...]}`,
    /// `input=[{'channel': 'torque_x', 'profile': 'pulse', ...}]`,
    /// `hinge=[...]`, `outputs=[...]`), or both (keywords replace the file's
    /// top-level keys).
    ///
    /// `controller`: a dict (the built-in PD controller, the scenario's
    /// `[controller]` keys) or a callable `u = controller(t, y)` called every
    /// `control_interval` s (default the log interval; zero-order hold) with
    /// `y = [q_w, q_x, q_y, q_z, omega_x, omega_y, omega_z]` (attitude q_NB,
    /// body rate rad/s in B), returning `u`, the torque about O in B, N m,
    /// `(3,)`. `sensors` / `actuators` name other channels for the callable
    /// (docs/simulation.md, "Controllers": e.g. `sensors=["q_w", ...,
    /// "rate_z@truss_module:120"]`, `actuators=["torque_z",
    /// "hinge_rate_command:array_py"]`); `y` then holds the named sensors in
    /// order and `u` one value per actuator. An exception raised by the
    /// callable propagates as it is; the log is completed first. `log`: an
    /// MCAP file to write (as `dasfa simulate`).
    ///
    /// Returns the time histories at the log interval as a dict of arrays:
    /// `t` `(n,)`, `quaternion` `(n, 4)`, `omega`, `velocity`, `position`,
    /// `control_torque`, `momentum_n`, `angular_momentum_n` `(n, 3)`,
    /// `kinetic`, `potential` `(n,)`, `hinge_angle:NAME`, `hinge_rate:NAME`,
    /// `drive_torque:NAME` `(n,)`, `eta:COMPONENT`, `etadot:COMPONENT`
    /// `(n, n_modes)`, `input:CHANNEL` `(n,)`, `node:OUTPUT` `(n, 3)`.
    #[pyo3(signature = (scenario=None, *, controller=None, control_interval=None, log=None, sensors=None, actuators=None, **keys))]
    #[allow(clippy::too_many_arguments)]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        scenario: Option<PathBuf>,
        controller: Option<Bound<'py, PyAny>>,
        control_interval: Option<f64>,
        log: Option<PathBuf>,
        sensors: Option<Vec<String>>,
        actuators: Option<Vec<String>>,
        keys: Option<&Bound<'py, PyDict>>,
    ) -> BindResult<Bound<'py, PyDict>> {
        let mut kv: Vec<(String, Bound<'py, PyAny>)> = Vec::new();
        if let Some(k) = keys {
            for (a, b) in k.iter() {
                kv.push((a.extract()?, b));
            }
        }
        let mut callable = None;
        if let Some(c) = controller {
            if c.is_instance_of::<PyDict>() {
                kv.push(("controller".into(), c));
            } else {
                callable = Some(c);
            }
        }
        if callable.is_none() && (sensors.is_some() || actuators.is_some()) {
            return Err(PyValueError::new_err(
                "Model.simulate: sensors / actuators name the channels of a controller callable; pass controller=",
            )
            .into());
        }
        let scen = scenario_from(scenario.as_deref(), &kv)?;
        let m = SimModel {
            study: &self.study,
            angles: &self.sys.angles,
        };
        let ports = crate::sim::Ports {
            sensors: sensors.unwrap_or_else(|| PD_SENSORS.iter().map(|s| s.to_string()).collect()),
            actuators: actuators
                .unwrap_or_else(|| PD_ACTUATORS.iter().map(|s| s.to_string()).collect()),
        };
        simulate(py, m, scen, callable, control_interval, ports, log)
    }

    /// Model name.
    #[getter]
    fn name(&self) -> String {
        self.sys.name.clone()
    }

    /// `model.description`, if given.
    #[getter]
    fn description(&self) -> Option<String> {
        self.study.description().map(str::to_string)
    }

    /// The model.toml the model was built from (None for a model dict).
    #[getter]
    fn path(&self) -> Option<String> {
        self.study.origin().path().map(|p| p.display().to_string())
    }

    /// The raw `[reduction]` and `[linear]` sections of the model, as a dict.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut settings = toml::Table::new();
        if let Some(r) = self.study.reduction_table() {
            settings.insert("reduction".into(), toml::Value::Table(r.clone()));
        }
        if let Some(l) = self.study.linear_table() {
            settings.insert("linear".into(), toml::Value::Table(l.clone()));
        }
        to_toml_py(py, &toml::Value::Table(settings))
    }

    /// Whether the body's rotation at the hinges is coupled (`model.hinge_rotation`).
    #[getter]
    fn hinge_rotation(&self) -> bool {
        self.sys.hinge_rotation
    }

    /// Number of generalised coordinates.
    #[getter]
    fn n_dofs(&self) -> usize {
        self.sys.layout.n
    }

    /// Names of the generalised velocities, in the order of the matrices.
    #[getter]
    fn dof_names(&self) -> Vec<String> {
        self.sys.dof_names.clone()
    }

    /// Where each group of coordinates sits: `{'v': (0, 3), 'omega': (3, 6), 'hinges': {name: index or None}, 'body': (start, stop), 'appendages': {name: (start, stop)}}`.
    #[getter]
    fn dof_layout<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let l = &self.sys.layout;
        let d = PyDict::new(py);
        d.set_item("n", l.n)?;
        d.set_item("v", (0usize, 3usize))?;
        d.set_item("omega", (3usize, 6usize))?;
        let hinges = PyDict::new(py);
        let apps = PyDict::new(py);
        for (i, a) in self.asm().spacecraft.appendages.iter().enumerate() {
            hinges.set_item(&a.name, l.hinge[i])?;
            apps.set_item(&a.name, (l.appendages[i].start, l.appendages[i].end))?;
        }
        d.set_item("hinges", hinges)?;
        d.set_item("body", (l.body.start, l.body.end))?;
        d.set_item("appendages", apps)?;
        Ok(d)
    }

    /// Mass matrix M, `(n_dofs, n_dofs)` (a copy), SI.
    #[getter]
    fn mass_matrix<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.sys.mass_matrix)
    }

    /// Stiffness matrix K, `(n_dofs, n_dofs)` (a copy).
    #[getter]
    fn stiffness_matrix<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.sys.stiffness_matrix)
    }

    /// Damping matrix D, `(n_dofs, n_dofs)` (a copy).
    #[getter]
    fn damping_matrix<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.sys.damping_matrix)
    }

    /// Total mass, kg.
    #[getter]
    fn total_mass(&self) -> f64 {
        self.sys.total_mass
    }

    /// Undeformed centre of mass, m, in B, `(3,)`.
    #[getter]
    fn center_of_mass<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        vec3(py, &self.sys.center_of_mass)
    }

    /// The reference point O, m, in B, `(3,)`.
    #[getter]
    fn reference_point<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        vec3(py, &self.sys.reference_point)
    }

    /// Hinge angles, rad, by appendage name.
    #[getter]
    fn angles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (a, t) in self
            .asm()
            .spacecraft
            .appendages
            .iter()
            .zip(&self.sys.angles)
        {
            d.set_item(&a.name, *t)?;
        }
        Ok(d)
    }

    /// Appendage names, in model order.
    #[getter]
    fn appendage_names(&self) -> Vec<String> {
        self.asm()
            .spacecraft
            .appendages
            .iter()
            .map(|a| a.name.clone())
            .collect()
    }

    /// Name of the flexible body (central modules), or None.
    #[getter]
    fn body_name(&self) -> Option<String> {
        self.asm().spacecraft.body.as_ref().map(|b| b.name.clone())
    }

    /// The paper's named coefficients (docs/theory.md section 3 table), the blocks
    /// of M, as a dict of copies: the system blocks `m_s` (3, 3), `S_vw` (3, 3),
    /// `I_s` (3, 3), `F_tb` (3, n_b), `F_sb` (3, n_b), `F_b` (n_b, n_b); with an
    /// appendage (name or index) also `F_tai` (3, n_i), `F_sai` (3, n_i),
    /// `R_sai` (3, 1), `I_ai` (1, 1), `F_ai` (1, n_i), `F_aib` (1, n_b),
    /// `F_fai` (n_b, n_i). Hinge terms are given for fixed hinges too (what
    /// the blocks would be were the hinge free).
    #[pyo3(signature = (appendage=None))]
    fn coefficients<'py>(
        &self,
        py: Python<'py>,
        appendage: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let s = &self.sys.coefficients.system;
        // one call per coefficient: the blocks have their own fixed or dynamic shapes
        macro_rules! put {
            ($($k:literal => $m:expr),+ $(,)?) => {
                $(d.set_item($k, matrix(py, $m)?)?;)+
            };
        }
        put!("m_s" => &s.m_s, "S_vw" => &s.S_vw, "I_s" => &s.I_s,
             "F_tb" => &s.F_tb, "F_sb" => &s.F_sb, "F_b" => &s.F_b);
        if let Some(a) = appendage {
            let i = self.appendage_index(a)?;
            let c = &self.sys.coefficients.appendages[i];
            put!("F_tai" => &c.F_tai, "F_sai" => &c.F_sai, "R_sai" => &c.R_sai,
                 "I_ai" => &c.I_ai, "F_ai" => &c.F_ai, "F_aib" => &c.F_aib,
                 "F_fai" => &c.F_fai);
        }
        Ok(d)
    }

    /// Placement of an appendage at the model's angles: `{'C': (3, 3), 'r': (3,), 'U': (3, n_b), 'Psi': (3, n_b), 'h': (3,), 'theta': float}`.
    fn placement<'py>(
        &self,
        py: Python<'py>,
        appendage: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let i = self.appendage_index(appendage)?;
        let p = &self.sys.placements[i];
        let d = PyDict::new(py);
        d.set_item("C", matrix(py, &p.C)?)?;
        d.set_item("r", vec3(py, &p.r)?)?;
        d.set_item("U", matrix(py, &p.U)?)?;
        d.set_item("Psi", matrix(py, &p.Psi)?)?;
        d.set_item("h", vec3(py, &p.h)?)?;
        d.set_item("theta", p.theta)?;
        Ok(d)
    }

    /// Invariants of one component, by name, as used in the assembly.
    fn invariants(&self, component: &str) -> PyResult<PyInvariants> {
        let sc = &self.asm().spacecraft;
        if let (Some(b), Some(inv)) = (&sc.body, &self.asm().body) {
            if b.name == component {
                return Ok(PyInvariants {
                    inner: Arc::new(inv.clone()),
                });
            }
        }
        if let Some(i) = sc.appendage_index(component) {
            return Ok(PyInvariants {
                inner: Arc::new(self.asm().appendages[i].clone()),
            });
        }
        Err(PyKeyError::new_err(format!(
            "no component named `{component}`"
        )))
    }

    /// Inertia completeness of each component about its clamp, by name (body first).
    fn completeness<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, c) in self.asm().completeness() {
            d.set_item(n, PyCompleteness { inner: Arc::new(c) })?;
        }
        Ok(d)
    }

    /// Write the HTML report of this model at its hinge angles to `path`
    /// (`dasfa report`, docs/report.md), with the time histories of the
    /// simulation log `log` (an MCAP of `simulate` / `dasfa simulate`) when
    /// given. The file is written atomically (GIL released).
    #[pyo3(signature = (path, log=None))]
    fn report(&self, py: Python<'_>, path: PathBuf, log: Option<PathBuf>) -> BindResult<()> {
        let (study, overrides) = (self.study.clone(), self.overrides.clone());
        let label = study
            .origin()
            .path()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| format!("{} (from Python)", self.sys.name));
        py.detach(|| -> dasfa_core::Result<()> {
            dasfa_core::io::check_output_file(&path)?;
            let doc = study_report(&study, &overrides, log.as_deref(), &label)?;
            write_report(&doc, &path, None)
        })?;
        Ok(())
    }

    /// System mode `i` (0-based, the order of `system_modes()`) as node
    /// displacements in B: `{component: {"node_ids": (N,) int, "positions":
    /// (N, 3) m, "displacements": (N, 3) m per unit modal coordinate}}` for
    /// the body and each appendage, positions from B's origin at this
    /// model's hinge angles (mass-normalised mode; rigid motion, hinge
    /// rotation and the component modes together). New arrays (copies).
    fn mode_shape<'py>(&self, py: Python<'py>, i: usize) -> BindResult<Bound<'py, PyDict>> {
        let modes = self.modes(py)?;
        let n = modes.frequencies_hz.len();
        if i >= n {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "mode {i} out of range: the model has {n} system modes"
            ))
            .into());
        }
        let scene = Scene::new(&self.asm().spacecraft, &self.sys)?;
        let disp = scene.displacements(&mode_vector(&self.sys, &modes, i));
        let out = PyDict::new(py);
        for (c, d) in scene
            .components
            .iter()
            .zip(&disp)
            .filter(|(c, _)| c.kind != "core")
        {
            let e = PyDict::new(py);
            let ids = numpy::PyArray1::from_vec(py, c.node_ids.iter().map(|g| *g as i64).collect());
            e.set_item("node_ids", ids)?;
            let flat = |v: &[nalgebra::Vector3<f64>]| {
                v.iter().flat_map(|p| [p.x, p.y, p.z]).collect::<Vec<f64>>()
            };
            e.set_item(
                "positions",
                array(py, &[c.positions.len(), 3], flat(&c.positions))?,
            )?;
            e.set_item("displacements", array(py, &[d.len(), 3], flat(d))?)?;
            out.set_item(&c.name, e)?;
        }
        Ok(out)
    }

    /// Free-free and core-fixed modes of the assembled model (solved once, GIL released).
    fn system_modes(&self, py: Python<'_>) -> BindResult<PySystemModes> {
        let modes = self.modes(py)?;
        Ok(PySystemModes {
            inner: modes,
            dof_names: self.sys.dof_names.clone(),
        })
    }

    /// The effect of `hinge_rotation` on the system frequencies:
    /// `{'alternative': bool, 'frequencies_hz': (n,), 'relative_difference': (n_elastic,)}`
    /// for the model assembled with the other choice, or None when no
    /// appendage hangs on the flexible body (the choice then changes nothing).
    fn hinge_rotation_effect<'py>(
        &self,
        py: Python<'py>,
    ) -> BindResult<Option<Bound<'py, PyDict>>> {
        let Some(e) = self.effect(py)? else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("alternative", e.alternative)?;
        d.set_item("frequencies_hz", vector(py, &e.frequencies_hz)?)?;
        d.set_item("relative_difference", vector(py, &e.relative_difference)?)?;
        Ok(Some(d))
    }

    /// The model.json document as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> BindResult<Bound<'py, PyAny>> {
        let v = self.json(py)?;
        Ok(json_to_py(py, &v)?)
    }

    /// The model.json document as text.
    #[pyo3(signature = (*, indent=true))]
    fn to_json(&self, py: Python<'_>, indent: bool) -> BindResult<String> {
        let v = self.json(py)?;
        let t = if indent {
            serde_json::to_string_pretty(&v)
        } else {
            serde_json::to_string(&v)
        };
        Ok(t.map_err(|e| PyValueError::new_err(e.to_string()))?)
    }

    /// Write the nonlinear plant as an FMI 2.0 Co-Simulation FMU to `path`
    /// (atomically; docs/fmu.md). `inputs`: actuator channels (default
    /// `torque_x`, `torque_y`, `torque_z`, N m); `outputs`: sensors (default
    /// the attitude quaternion, body rate and every free or driven hinge's
    /// angle and rate). The parameters start at `scenario`'s initial state,
    /// integrator and equations (a file, optional; keyword arguments as in
    /// `simulate`) and at this model's hinge angles. The FMU's library is
    /// `$DASFA_FMU_LIBRARY`, else `libdasfa_fmu.so` beside the `dasfa` CLI
    /// on `PATH`.
    #[pyo3(signature = (path, inputs=None, outputs=None, *, scenario=None, **keys))]
    fn export_fmu<'py>(
        &self,
        py: Python<'py>,
        path: PathBuf,
        inputs: Option<Vec<String>>,
        outputs: Option<Vec<String>>,
        scenario: Option<PathBuf>,
        keys: Option<&Bound<'py, PyDict>>,
    ) -> BindResult<()> {
        let mut kv: Vec<(String, Bound<'py, PyAny>)> = Vec::new();
        if let Some(k) = keys {
            for (a, b) in k.iter() {
                kv.push((a.extract()?, b));
            }
        }
        let mut defaults = if scenario.is_none() && kv.is_empty() {
            dasfa_core::sim::Scenario::new(1.0)
        } else {
            if scenario.is_none() && !kv.iter().any(|(k, _)| k == "duration") {
                // a scenario needs a duration; the FMU's host sets its own
                kv.push((
                    "duration".into(),
                    pyo3::types::PyFloat::new(py, 1.0).into_any(),
                ));
            }
            scenario_from(scenario.as_deref(), &kv)?
        };
        let sc = &self.asm().spacecraft;
        for (a, angle) in sc.appendages.iter().zip(&self.sys.angles) {
            defaults
                .initial
                .hinge_angles
                .entry(a.name.clone())
                .or_insert(*angle);
        }
        let mut opts = dasfa_fmu::FmuOptions::standard(sc, defaults);
        if let Some(i) = inputs {
            opts.inputs = i;
        }
        if let Some(o) = outputs {
            opts.outputs = o;
        }
        dasfa_fmu::write_fmu(&path, self.asm(), &opts)?;
        Ok(())
    }

    /// Write model.json (atomically) to `path`.
    fn write_json(&self, py: Python<'_>, path: PathBuf) -> BindResult<()> {
        let text = self.to_json(py, true)?;
        write_atomic(Path::new(&path), |w| w.write_all(text.as_bytes()))?;
        Ok(())
    }

    fn __repr__(&self) -> String {
        format!(
            "Model('{}', n_dofs={}, appendages={:?})",
            self.sys.name,
            self.sys.layout.n,
            self.appendage_names()
        )
    }
}

/// Free-free ("unconstrained") and core-fixed modes of a model.
#[pyclass(frozen, module = "dasfa", name = "SystemModes")]
pub struct PySystemModes {
    inner: Arc<SystemModes>,
    dof_names: Vec<String>,
}

#[pymethods]
impl PySystemModes {
    /// Free-free frequencies, Hz, ascending, `(n_modes,)`; rigid-body modes are ~0.
    #[getter]
    fn frequencies_hz<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        vector(py, &self.inner.frequencies_hz)
    }

    /// Number of rigid-body (zero-frequency) modes.
    #[getter]
    fn n_rigid(&self) -> usize {
        self.inner.n_rigid
    }

    /// Mass-normalised mode shapes, one column per mode, `(len(dofs), n_modes)` (a copy).
    #[getter]
    fn shapes<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.inner.shapes)
    }

    /// Indices into the model's coordinates of the rows of `shapes` (driven hinges are held).
    #[getter]
    fn dofs(&self) -> Vec<usize> {
        self.inner.dofs.clone()
    }

    /// Names of the rows of `shapes`.
    #[getter]
    fn dof_names(&self) -> Vec<String> {
        self.inner
            .dofs
            .iter()
            .filter_map(|d| self.dof_names.get(*d).cloned())
            .collect()
    }

    /// Core-fixed frequencies, Hz, `(n_flex,)`.
    #[getter]
    fn core_fixed_frequencies_hz<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        vector(py, &self.inner.constrained.frequencies_hz)
    }

    /// Core-fixed participation factors Gamma, `(n_flex, 6)`.
    #[getter]
    fn participation<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.inner.constrained.participation)
    }

    /// Core-fixed modal effective masses, kg and kg m^2, `(n_flex, 6)`.
    #[getter]
    fn effective_mass<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.inner.constrained.effective_mass)
    }

    /// Core-fixed effective mass fractions, `(n_flex, 6)`.
    #[getter]
    fn effective_mass_fraction<'py>(&self, py: Python<'py>) -> PyArr<'py> {
        matrix(py, &self.inner.constrained.effective_mass_fraction)
    }

    fn __repr__(&self) -> String {
        let f = &self.inner.frequencies_hz;
        let flex: Vec<String> = f
            .iter()
            .skip(self.inner.n_rigid)
            .take(4)
            .map(|x| format!("{x:.4}"))
            .collect();
        format!(
            "SystemModes(n_modes={}, n_rigid={}, first flexible [{}] Hz)",
            f.len(),
            self.inner.n_rigid,
            flex.join(", ")
        )
    }
}

/// Build the model described by a model.toml file (same as `Model.from_toml`).
#[pyfunction]
pub fn build(py: Python<'_>, path: PathBuf) -> BindResult<PyModel> {
    PyModel::from_toml(py, path)
}
