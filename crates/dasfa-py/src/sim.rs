//! `Model.simulate` and `read_log` (the core's `sim` module; the log reader
//! is the core's `io::mcap_log`, wrapped here as numpy arrays).
//!
//! A Python controller closes the loop as a sampled controller with a
//! zero-order hold: at `t_k = k h` (`h` = `control_interval`, default the
//! scenario's `log_interval`) it is called as `u = controller(t_k, y_k)` with
//! the GIL held, and the torque `u` is applied about `O` until `t_(k+1)`,
//! while the integrator runs with the GIL released. The callable is adapted
//! to the core's `Controller` trait and the core's one loop
//! (`Simulation::run_with`) steps the integrator: it stops on every sample
//! and goes on with its step size.
#![allow(non_snake_case)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use dasfa_core::io::mcap_log::{
    read_log_metadata as core_read_log_metadata, read_log_topics, LogColumn,
};
use std::sync::Mutex;

use dasfa_core::sim::{
    load_scenario, scenario_from_table, work_metadata, Controller, Integrator, McapSink, Sample,
    Scenario, Sink, Stats, PD_ACTUATORS,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{array, py_to_toml, read_array, vector, Ext};
use crate::errors::{BindError, BindResult};
use dasfa_core::model::TomlSpans;
use dasfa_core::workflow::{SimulationSetup, Study};

fn read_all(p: &Path) -> dasfa_core::Result<String> {
    std::fs::read_to_string(p).map_err(|e| dasfa_core::Error::io(p, e))
}

/// The names of the controller's measurement vector `y`.
pub const Y_NAMES: [&str; 7] = ["q_w", "q_x", "q_y", "q_z", "omega_x", "omega_y", "omega_z"];

/// The scenario: a file, keyword arguments, or a file with keyword
/// arguments replacing its top-level keys. `step = h` stands for
/// `integrator = {method = "rk4", step = h}`.
pub fn scenario_from(
    path: Option<&Path>,
    keys: &[(String, Bound<'_, PyAny>)],
) -> BindResult<Scenario> {
    if keys.is_empty() {
        let Some(p) = path else {
            return Err(PyTypeError::new_err(
                "Model.simulate: give a scenario file or keyword arguments (duration=..., ...)",
            )
            .into());
        };
        return Ok(load_scenario(p)?);
    }
    // The file's keys are placed by their spans; the keywords by their names.
    let (spans, mut table) = match path {
        Some(p) => {
            let text = read_all(p)?;
            let (spans, table) = TomlSpans::parse(p, &text)?;
            (Some(spans), table)
        }
        None => (None, toml::Table::new()),
    };
    let mut none =
        |_: &Bound<'_, PyAny>, _: &str| -> PyResult<Option<Option<toml::Value>>> { Ok(None) };
    let mut step = None;
    for (k, v) in keys {
        let Some(x) = py_to_toml(v, k, &mut none)? else {
            continue;
        };
        if k == "step" {
            step = Some(x);
        } else {
            table.insert(k.clone(), x);
        }
    }
    if let Some(s) = step {
        let integ = table
            .entry("integrator")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let Some(t) = integ.as_table_mut() else {
            return Err(PyTypeError::new_err("Model.simulate: `integrator` must be a dict").into());
        };
        t.entry("method")
            .or_insert_with(|| toml::Value::String("rk4".into()));
        t.insert("step".into(), s);
    }
    let given = |key: &str| {
        let top = key.split(['.', '[']).next().unwrap_or(key);
        keys.iter()
            .any(|(k, _)| k == top || (k == "step" && top == "integrator"))
    };
    scenario_from_table(table, path).map_err(|e| match (&spans, e) {
        (Some(s), dasfa_core::Error::Spec { key, message }) if !given(&key) => {
            BindError::Core(s.error(key, message))
        }
        (_, e) => BindError::Core(e),
    })
}

/// Samples kept for the returned arrays, and the log if one is written.
struct Tee {
    samples: Vec<Sample>,
    log: Option<McapSink>,
}

impl Sink for Tee {
    fn sample(&mut self, s: &Sample) -> dasfa_core::Result<()> {
        if self.samples.last().is_some_and(|l| s.t <= l.t) {
            return Ok(()); // a repeated output time
        }
        self.samples.push(s.clone());
        if let Some(l) = &mut self.log {
            l.sample(s)?;
        }
        Ok(())
    }
}

/// What `simulate` needs from the model.
pub struct SimModel<'a> {
    /// The study (spacecraft, assembler, the one simulation loop).
    pub study: &'a Study,
    /// The model's hinge angles, rad (initial angles unless the scenario gives them).
    pub angles: &'a [f64],
}

/// The sensor and actuator names of a controller callable.
pub struct Ports {
    /// Sensor names, the order of the callable's `y`.
    pub sensors: Vec<String>,
    /// Actuator names, the order of the callable's `u`.
    pub actuators: Vec<String>,
}

/// Run `scen` (see the module docs); returns the time histories.
pub fn simulate<'py>(
    py: Python<'py>,
    m: SimModel<'_>,
    scen: Scenario,
    controller: Option<Bound<'py, PyAny>>,
    control_interval: Option<f64>,
    ports: Ports,
    log: Option<PathBuf>,
) -> BindResult<Bound<'py, PyDict>> {
    if controller.is_some() && scen.controller.is_some() {
        return Err(PyValueError::new_err(
            "Model.simulate: the scenario has a [controller] table and a controller callable is given; use one",
        )
        .into());
    }
    if let Some(c) = &controller {
        if !c.is_callable() {
            return Err(PyTypeError::new_err(
                "Model.simulate: controller must be a callable u = controller(t, y), or a dict with the keys of the scenario's [controller] table",
            )
            .into());
        }
    }
    let study = m.study;
    let mut setup = py.detach(|| study.simulation(scen, Some(m.angles)))?;
    let mut tee = Tee {
        samples: Vec::new(),
        log: None,
    };
    if let Some(p) = &log {
        tee.log = Some(study.log(&setup, p, metadata(&setup, controller.as_ref()))?);
    }
    let start = std::time::Instant::now();
    let never = AtomicBool::new(false);
    let result = match &controller {
        None => py
            .detach(|| study.simulate(&mut setup, None, &mut tee, &mut |_, _| {}, &never))
            .map(|(stats, _)| stats)
            .map_err(BindError::from),
        Some(c) => closed_loop(py, study, &mut setup, &mut tee, c, control_interval, ports),
    };
    let wall = start.elapsed().as_secs_f64();
    match result {
        Ok(stats) => {
            let extra = work_metadata(wall, Some(&stats));
            if let Some(l) = tee.log.take() {
                l.finish(None, extra)?;
            }
            Ok(histories(py, &tee.samples)?)
        }
        Err(e) => {
            // The log is completed with the error as its last /status message,
            // then the error (a Python exception from the controller, as it
            // was raised) propagates.
            if let Some(l) = tee.log.take() {
                let msg = match &e {
                    BindError::Core(c) => c.to_string(),
                    BindError::Py(p) => format!("controller raised {p}"),
                };
                let _ = l.finish(Some(&msg), work_metadata(wall, None));
            }
            Err(e)
        }
    }
}

/// A Python callable `u = controller(t, y)` as a sampled [`Controller`];
/// an exception it raises is kept in `error` (the core sees a
/// `Numerical` error) and re-raised as itself after the run.
struct PyController {
    callable: Py<PyAny>,
    interval: f64,
    ports: Ports,
    error: Arc<Mutex<Option<PyErr>>>,
}

impl Controller for PyController {
    fn sensors(&self) -> Vec<String> {
        self.ports.sensors.clone()
    }
    fn actuators(&self) -> Vec<String> {
        self.ports.actuators.clone()
    }
    fn sample_interval(&self) -> Option<f64> {
        Some(self.interval)
    }
    fn update(&mut self, t: f64, y: &[f64], u: &mut [f64]) -> dasfa_core::Result<()> {
        Python::attach(|py| -> PyResult<()> {
            py.check_signals()?;
            let r = self.callable.bind(py).call1((t, vector(py, y)?))?;
            let what = if self.ports.actuators.iter().eq(PD_ACTUATORS.iter()) {
                "controller(t, y) return value (torque about O, N m, B)".to_string()
            } else {
                format!(
                    "controller(t, y) return value (one per actuator: {})",
                    self.ports.actuators.join(", ")
                )
            };
            let (_, v) = read_array(&r, &what, &[Ext::Is(u.len(), "")])?;
            u.copy_from_slice(&v[..u.len()]);
            Ok(())
        })
        .map_err(|e| {
            let msg = format!("controller raised {e}");
            if let Ok(mut g) = self.error.lock() {
                *g = Some(e);
            }
            dasfa_core::Error::numerical("controller", msg)
        })
    }
    fn describe(&self) -> String {
        format!("python callable, sampled every {} s", self.interval)
    }
}

fn closed_loop(
    py: Python<'_>,
    study: &Study,
    setup: &mut SimulationSetup,
    tee: &mut Tee,
    controller: &Bound<'_, PyAny>,
    control_interval: Option<f64>,
    ports: Ports,
) -> BindResult<Stats> {
    let (dt_log, method) = (setup.scenario.log_interval, setup.scenario.method);
    let h = control_interval.unwrap_or(dt_log);
    if !(h.is_finite() && h > 0.0) {
        return Err(PyValueError::new_err(format!(
            "control_interval: {h} s, expected a finite interval > 0"
        ))
        .into());
    }
    let ratio = (dt_log / h).round();
    if ratio < 1.0 || (ratio * h - dt_log).abs() > 1e-9 * dt_log {
        return Err(PyValueError::new_err(format!(
            "control_interval: {h} s; the log interval ({dt_log} s) must be a whole multiple of it"
        ))
        .into());
    }
    if let Integrator::Rk4 { step } = method {
        let k = (h / step).round();
        if k < 1.0 || (k * step - h).abs() > 1e-9 * h {
            return Err(PyValueError::new_err(format!(
                "control_interval: {h} s must be a whole multiple of the rk4 step ({step} s)"
            ))
            .into());
        }
    }
    let error = Arc::new(Mutex::new(None));
    let c = PyController {
        callable: controller.clone().unbind(),
        interval: h,
        ports,
        error: error.clone(),
    };
    let never = AtomicBool::new(false);
    let result = py.detach(|| {
        study
            .simulate(setup, Some(Box::new(c)), tee, &mut |_, _| {}, &never)
            .map(|(stats, _)| stats)
    });
    if let Some(e) = error.lock().ok().and_then(|mut g| g.take()) {
        return Err(BindError::Py(e));
    }
    Ok(result?)
}

fn metadata(
    setup: &SimulationSetup,
    controller: Option<&Bound<'_, PyAny>>,
) -> BTreeMap<String, String> {
    let mut md = setup.metadata.clone();
    md.insert(
        "written_by".to_string(),
        "dasfa Python module (Model.simulate)".to_string(),
    );
    if let Some(c) = controller {
        let name = c
            .getattr("__qualname__")
            .or_else(|_| c.get_type().qualname().map(|q| q.into_any()))
            .map(|q| q.to_string())
            .unwrap_or_else(|_| "?".into());
        md.insert("controller".to_string(), format!("python callable {name}"));
    }
    md
}

/// Stack rows of equal width into a `(n, width)` array (`(n,)` when `width` is None).
fn stack<'py>(
    py: Python<'py>,
    rows: impl Iterator<Item = Vec<f64>>,
    width: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut data = Vec::new();
    let mut n = 0;
    for r in rows {
        data.extend(r);
        n += 1;
    }
    let shape: Vec<usize> = match width {
        Some(w) => vec![n, w],
        None => vec![n],
    };
    Ok(array(py, &shape, data)?.into_any())
}

/// The time histories as a dict of arrays (the keys are listed in docs/python.md).
fn histories<'py>(py: Python<'py>, s: &[Sample]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let v3 = |f: fn(&Sample) -> [f64; 3]| s.iter().map(move |x| f(x).to_vec());
    d.set_item("t", stack(py, s.iter().map(|x| vec![x.t]), None)?)?;
    d.set_item(
        "quaternion",
        stack(py, s.iter().map(|x| x.quaternion.to_vec()), Some(4))?,
    )?;
    d.set_item("omega", stack(py, v3(|x| x.omega), Some(3))?)?;
    d.set_item("velocity", stack(py, v3(|x| x.velocity), Some(3))?)?;
    d.set_item("position", stack(py, v3(|x| x.position), Some(3))?)?;
    d.set_item(
        "control_torque",
        stack(py, v3(|x| x.control_torque), Some(3))?,
    )?;
    d.set_item(
        "kinetic",
        stack(py, s.iter().map(|x| vec![x.kinetic]), None)?,
    )?;
    d.set_item(
        "potential",
        stack(py, s.iter().map(|x| vec![x.potential]), None)?,
    )?;
    d.set_item("momentum_n", stack(py, v3(|x| x.momentum_n), Some(3))?)?;
    d.set_item(
        "angular_momentum_n",
        stack(py, v3(|x| x.angular_momentum_n), Some(3))?,
    )?;
    let Some(first) = s.first() else {
        return Ok(d);
    };
    for (i, h) in first.hinges.iter().enumerate() {
        let col = |f: fn(&(String, f64, f64, f64, dasfa_core::model::HingeKind)) -> f64| {
            stack(py, s.iter().map(move |x| vec![f(&x.hinges[i])]), None)
        };
        d.set_item(format!("hinge_angle:{}", h.0), col(|h| h.1)?)?;
        d.set_item(format!("hinge_rate:{}", h.0), col(|h| h.2)?)?;
        d.set_item(format!("drive_torque:{}", h.0), col(|h| h.3)?)?;
    }
    for (i, c) in first.modes.iter().enumerate() {
        let w = Some(c.1.len());
        d.set_item(
            format!("eta:{}", c.0),
            stack(py, s.iter().map(|x| x.modes[i].1.clone()), w)?,
        )?;
        d.set_item(
            format!("etadot:{}", c.0),
            stack(py, s.iter().map(|x| x.modes[i].2.clone()), w)?,
        )?;
    }
    for (i, c) in first.inputs.iter().enumerate() {
        d.set_item(
            format!("input:{}", c.0),
            stack(py, s.iter().map(|x| vec![x.inputs[i].1]), None)?,
        )?;
    }
    for (i, c) in first.nodes.iter().enumerate() {
        d.set_item(
            format!("node:{}", c.0),
            stack(py, s.iter().map(|x| x.nodes[i].1.to_vec()), Some(3))?,
        )?;
    }
    Ok(d)
}

/// Read an MCAP log written by dasfa (`dasfa simulate`, `Model.simulate`):
/// `{topic: {field: array}}`, one entry per message along the first axis
/// (`t` `(n,)`, `quaternion` `(n, 4)`, nested fields as `name.field`, e.g.
/// `/hinges` `array_py.angle_deg`; text fields as numpy string arrays).
/// Every array is a new float64 C-contiguous array. GIL released while reading.
#[pyfunction]
pub fn read_log<'py>(py: Python<'py>, path: PathBuf) -> BindResult<Bound<'py, PyDict>> {
    let chans = py.detach(|| read_log_topics(&path))?;
    let np = py.import("numpy")?;
    let d = PyDict::new(py);
    for (topic, cols) in chans {
        let c = PyDict::new(py);
        for (k, col) in cols {
            let rows = col.rows();
            match col {
                LogColumn::Numbers {
                    values,
                    width: None,
                } => c.set_item(k, array(py, &[rows], values)?)?,
                LogColumn::Numbers {
                    values,
                    width: Some(w),
                } => c.set_item(k, array(py, &[rows, w], values)?)?,
                LogColumn::Text(s) => {
                    c.set_item(k, np.getattr("array")?.call1((PyList::new(py, s)?,))?)?;
                }
            }
        }
        d.set_item(topic, c)?;
    }
    Ok(d)
}

/// The metadata records of an MCAP log: `{record name: {key: value}}`
/// (`dasfa`: model, units, integrator, ...; `result`: status, message, work).
#[pyfunction]
pub fn read_log_metadata<'py>(py: Python<'py>, path: PathBuf) -> BindResult<Bound<'py, PyDict>> {
    let recs = py.detach(|| core_read_log_metadata(&path))?;
    let d = PyDict::new(py);
    for (name, md) in recs {
        d.set_item(name, md)?;
    }
    Ok(d)
}
