//! [`Study`]: one spacecraft model and what is done with it. The CLI
//! (`dasfa build`, `linearize`, `reduce`, `simulate`) and Python's `Model`
//! drive this one workflow; they only translate their arguments into it.
//!
//! A study owns the validated model description and the [`Assembler`]
//! (component invariants computed once) and applies the rules both fronts
//! share:
//!
//! - **Hinge angles** ([`Study::angles`]): an explicit override (`--angle
//!   NAME=DEG`, Python's `angles=`) wins; for a linear model
//!   ([`Stage::Linearize`]) the `[linear].angles` of model.toml come next;
//!   else each hinge's `angle_deg`.
//! - **Reduction settings** ([`Study::reduction_spec`]): each argument
//!   replaces the `[reduction]` key of the same name and `order` and
//!   `tolerance` replace each other; every key not given comes from the file
//!   (so `--order N` keeps the file's `residualize`); `cluster_tolerance`,
//!   given or from the file, is used by `subsystem_balanced` only.
//! - **Initial hinge angles of a simulation** ([`Study::simulation`]): the
//!   scenario's `[initial] hinge_angles_deg` win; every hinge the scenario
//!   does not name starts at the angle of the model being simulated (the
//!   model.toml's `angle_deg`, or the angles of Python's `at_angles`).
//! - **Simulation** ([`Study::simulate`]): one run loop for the scenario's PD
//!   controller, open loop, or any [`Controller`] (a Rust type or closure,
//!   a Python callable); the log metadata and its input hash
//!   ([`run_hash`]) are made here, and the log itself ([`Study::log`]: the
//!   JSON topics, the PD controller's `/target` and the Foxglove 3D scene).
#![allow(non_snake_case)]

use std::collections::BTreeMap;
use std::path::Path;
use std::str::FromStr;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use crate::assembly::{
    hinge_rotation_effect, system_modes, Assembler, HingeRotationEffect, SystemModel, SystemModes,
};
use crate::error::{Error, Result};
use crate::io::model_json::{insert_reduction, model_json};
use crate::io::reduction_json::reduction_json;
use crate::linear::{linear_json, LinearConfig, LinearOptions, SecondOrderModel, StateSpace};
use crate::model::{load_model, ModelDocument, Spacecraft, SpecOrigin, TomlSpans};
use crate::reduction::{
    parse_options, parse_spec, reduce_assembled, Method, ModalSystem, Reduction, ReductionSpec,
};
use crate::sim::{
    run_metadata, ControlLoop, Controller, McapSink, RunEnd, Scenario, Simulation, Sink, Stats,
};

/// One hinge-angle override, `NAME=DEG` on the command line.
#[derive(Debug, Clone, PartialEq)]
pub struct AngleOverride {
    /// The appendage.
    pub name: String,
    /// The angle `theta`, rad.
    pub angle: f64,
}

impl FromStr for AngleOverride {
    type Err = String;
    /// `NAME=DEGREES` (the one parser of `--angle`).
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let (name, deg) = s
            .split_once('=')
            .ok_or_else(|| format!("`{s}`: expected NAME=DEGREES"))?;
        let name = name.trim();
        if name.is_empty() {
            return Err(format!("`{s}`: expected NAME=DEGREES"));
        }
        let d: f64 = deg
            .trim()
            .parse()
            .ok()
            .filter(|d: &f64| d.is_finite())
            .ok_or_else(|| format!("`{s}`: `{}` is not a number of degrees", deg.trim()))?;
        Ok(AngleOverride {
            name: name.to_string(),
            angle: d.to_radians(),
        })
    }
}

/// Degrees from one `--angle` value: a number (`30`), a list (`0,90,180`) or
/// a range `START:STOP:STEP` (`0:360:5`, step > 0 or < 0 towards STOP).
/// A range includes STOP when STOP lands on the grid to within 1e-9 of a
/// step (`0:360:90` is 0, 90, 180, 270, 360: for a rotating array the user
/// who writes 360 wants the closing point, unlike `numpy.arange`); at most
/// 100 000 values. The one parser of angle grids (CLI `--angle`, the sweep
/// description's strings). Returns the values in degrees.
pub fn parse_degrees(s: &str) -> std::result::Result<Vec<f64>, String> {
    let num = |t: &str| -> std::result::Result<f64, String> {
        t.trim()
            .parse::<f64>()
            .ok()
            .filter(|d| d.is_finite())
            .ok_or_else(|| format!("`{}` is not a number of degrees", t.trim()))
    };
    let s = s.trim();
    if s.is_empty() {
        return Err("expected degrees: a number, a list `0,90,180` or a range `0:360:5`".into());
    }
    if s.contains(':') {
        let parts: Vec<&str> = s.split(':').collect();
        if parts.len() != 3 {
            return Err(format!("`{s}`: expected a range START:STOP:STEP (degrees)"));
        }
        let (a, b, h) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
        if h == 0.0 || (b - a) * h < 0.0 {
            return Err(format!("`{s}`: the step {h} does not lead from {a} to {b}"));
        }
        let n = ((b - a) / h + 1e-9).floor();
        if n > 1e5 {
            return Err(format!("`{s}`: {} values, more than 100000", n + 1.0));
        }
        return Ok((0..=n as usize).map(|i| a + i as f64 * h).collect());
    }
    s.split(',').map(num).collect()
}

/// The angles of one appendage over a grid: `NAME=0:360:5`, `NAME=0,90` or
/// `NAME=30` on the command line (see [`parse_degrees`]).
#[derive(Debug, Clone, PartialEq)]
pub struct AngleGrid {
    /// The appendage.
    pub name: String,
    /// Its angles `theta`, rad, in the order given.
    pub angles: Vec<f64>,
}

impl FromStr for AngleGrid {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let (name, deg) = s.split_once('=').ok_or_else(|| {
            format!("`{s}`: expected NAME=DEGREES (a number, a list or START:STOP:STEP)")
        })?;
        let name = name.trim();
        if name.is_empty() {
            return Err(format!(
                "`{s}`: expected NAME=DEGREES (a number, a list or START:STOP:STEP)"
            ));
        }
        let angles = parse_degrees(deg).map_err(|e| format!("`{s}`: {e}"))?;
        Ok(AngleGrid {
            name: name.to_string(),
            angles: angles.into_iter().map(f64::to_radians).collect(),
        })
    }
}

/// What the hinge angles are for (the angle rule differs only in `[linear]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The assembled model (`dasfa build`, `Model`, reduction, simulation).
    Build,
    /// A linear model (`dasfa linearize`, `Model.linearize`, model.json's `linear`).
    Linearize,
}

/// The arguments that set `[reduction]` keys (`dasfa reduce`, `Model.reduce`).
#[derive(Debug, Clone, Default)]
pub struct ReductionArgs {
    /// `method` (`"balanced"`, ...).
    pub method: Option<String>,
    /// `order`: states of the reduced model, rigid ones included.
    pub order: Option<usize>,
    /// `tolerance`: relative leading value.
    pub tolerance: Option<f64>,
    /// `residualize`.
    pub residualize: Option<bool>,
    /// `cluster_tolerance` (subsystem_balanced only).
    pub cluster_tolerance: Option<f64>,
}

impl ReductionArgs {
    /// The `[reduction]` keys these arguments set.
    fn keys(&self) -> Vec<&'static str> {
        let mut k = Vec::new();
        if self.method.is_some() {
            k.push("method");
        }
        if self.order.is_some() || self.tolerance.is_some() {
            k.extend(["order", "tolerance"]);
        }
        if self.residualize.is_some() {
            k.push("residualize");
        }
        if self.cluster_tolerance.is_some() {
            k.push("cluster_tolerance");
        }
        k
    }

    /// The file's `[reduction]` table with these arguments on top (the rule
    /// of the module doc).
    fn table(&self, file: Option<&toml::Table>) -> toml::Table {
        let mut t = file.cloned().unwrap_or_default();
        if let Some(m) = &self.method {
            t.insert("method".into(), toml::Value::String(m.clone()));
        }
        if let Some(o) = self.order {
            t.remove("tolerance");
            t.insert("order".into(), toml::Value::Integer(o as i64));
        }
        if let Some(x) = self.tolerance {
            t.remove("order");
            t.insert("tolerance".into(), toml::Value::Float(x));
        }
        if let Some(r) = self.residualize {
            t.insert("residualize".into(), toml::Value::Boolean(r));
        }
        if let Some(c) = self.cluster_tolerance {
            t.insert("cluster_tolerance".into(), toml::Value::Float(c));
        }
        let sb = t.get("method").and_then(|m| m.as_str()) == Some("subsystem_balanced");
        if !sb {
            t.remove("cluster_tolerance");
        }
        t
    }
}

/// A linear model at given hinge angles.
#[derive(Debug, Clone)]
pub struct Linearization {
    /// The hinge angles, rad.
    pub angles: Vec<f64>,
    /// The assembled model at those angles.
    pub model: SystemModel,
    /// The second-order model on the channels.
    pub second_order: SecondOrderModel,
    /// Its state space, `x = [q; qdot]`.
    pub state_space: StateSpace,
    /// The channels and translation.
    pub options: LinearOptions,
}

/// What `dasfa build` writes: the model at its angles, its modes, the
/// `[reduction]` and `[linear]` results when the model has those tables,
/// and the model.json document of all of it.
#[derive(Debug, Clone)]
pub struct Build {
    /// The assembled model.
    pub model: SystemModel,
    /// Its free-free and core-fixed modes.
    pub modes: SystemModes,
    /// The effect of `hinge_rotation` (None when it changes nothing).
    pub effect: Option<HingeRotationEffect>,
    /// The reduced model of `[reduction]`.
    pub reduction: Option<Reduction>,
    /// The linear model of `[linear]`.
    pub linear: Option<Linearization>,
    /// model.json.
    pub json: serde_json::Value,
}

/// A simulation set up by [`Study::simulation`], run by [`Study::simulate`].
#[derive(Debug, Clone)]
pub struct SimulationSetup {
    /// The scenario with the initial-angle rule applied: every hinge has an
    /// entry in `initial.hinge_angles` (rad).
    pub scenario: Scenario,
    /// The simulation ready to run.
    pub simulation: Simulation,
    /// The log's run metadata (`model`, `scenario`, `integrator`, ...,
    /// `model_file` / `scenario_file` when they are files,
    /// `input_hash_fnv1a64`); the fronts add `written_by`.
    pub metadata: BTreeMap<String, String>,
}

/// The format tag of [`Study::to_bytes`].
const STUDY_FORMAT: &str = "dasfa-study-1";

/// What [`Study::to_bytes`] writes.
#[derive(serde::Serialize, serde::Deserialize)]
struct StudyRecord {
    format: String,
    spacecraft: Spacecraft,
    description: Option<String>,
    reduction: Option<toml::Table>,
    linear: Option<toml::Table>,
    #[serde(default)]
    sweep: Option<toml::Table>,
    file: Option<TomlSpans>,
}

/// One spacecraft model and the workflow on it (module doc).
#[derive(Debug, Clone)]
pub struct Study {
    assembler: Arc<Assembler>,
    description: Option<String>,
    reduction: Option<toml::Table>,
    linear: Option<toml::Table>,
    sweep: Option<toml::Table>,
    origin: SpecOrigin,
}

impl Study {
    /// The study of a validated model description (component invariants
    /// computed here, once).
    pub fn new(doc: ModelDocument) -> Result<Study> {
        let assembler = Arc::new(Assembler::with_invariants(
            doc.spacecraft,
            doc.invariants.as_ref(),
        )?);
        Ok(Study {
            assembler,
            description: doc.description,
            reduction: doc.reduction,
            linear: doc.linear,
            sweep: doc.sweep,
            origin: doc.origin,
        })
    }

    /// The same study on another assembler: a perturbed copy of this
    /// study's (`sweep`: frequencies, damping, core mass properties, hinge
    /// springs changed in memory, the component invariants shared), with
    /// this study's tables and origin.
    pub fn with_assembler(&self, assembler: Arc<Assembler>) -> Study {
        Study {
            assembler,
            description: self.description.clone(),
            reduction: self.reduction.clone(),
            linear: self.linear.clone(),
            sweep: self.sweep.clone(),
            origin: self.origin.clone(),
        }
    }

    /// The raw `[sweep]` table.
    pub fn sweep_table(&self) -> Option<&toml::Table> {
        self.sweep.as_ref()
    }

    /// Read, validate and prepare the model.toml `path`.
    pub fn load(path: &Path) -> Result<Study> {
        Study::new(load_model(path)?)
    }

    /// The study as bytes (JSON, every number exact) that [`Study::from_bytes`]
    /// turns back into the same study, in another process or on another
    /// machine: the validated spacecraft (SI, kept modes) and the model's
    /// `[reduction]` / `[linear]` / `[sweep]` tables. No file is read back; the model
    /// file's key positions come along so later errors still name its lines.
    /// Python's pickling of `Model` and the Dask sweep send these bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let record = StudyRecord {
            format: STUDY_FORMAT.to_string(),
            spacecraft: self.spacecraft().clone(),
            description: self.description.clone(),
            reduction: self.reduction.clone(),
            linear: self.linear.clone(),
            sweep: self.sweep.clone(),
            file: match &self.origin {
                SpecOrigin::Toml(s) => Some((**s).clone()),
                SpecOrigin::Memory => None,
            },
        };
        serde_json::to_vec(&record).expect("a study serialises to JSON")
    }

    /// The study of [`Study::to_bytes`]'s bytes; the component invariants
    /// are computed again (as [`Study::new`] does), so the result is the
    /// same model to the last bit.
    pub fn from_bytes(bytes: &[u8]) -> Result<Study> {
        let record: StudyRecord = serde_json::from_slice(bytes).map_err(|e| {
            Error::invalid("study bytes", format!("not a serialised dasfa study: {e}"))
        })?;
        if record.format != STUDY_FORMAT {
            return Err(Error::invalid(
                "study bytes",
                format!(
                    "format `{}`, this dasfa reads `{STUDY_FORMAT}`",
                    record.format
                ),
            ));
        }
        let origin = match record.file {
            Some(s) => SpecOrigin::Toml(Arc::new(s)),
            None => SpecOrigin::Memory,
        };
        Study::new(ModelDocument {
            path: origin.path().map(Path::to_path_buf).unwrap_or_default(),
            spacecraft: record.spacecraft,
            description: record.description,
            reduction: record.reduction,
            linear: record.linear,
            sweep: record.sweep,
            origin,
            invariants: None,
        })
    }

    /// The spacecraft (SI).
    pub fn spacecraft(&self) -> &Spacecraft {
        &self.assembler.spacecraft
    }

    /// The assembler (shared).
    pub fn assembler(&self) -> &Arc<Assembler> {
        &self.assembler
    }

    /// `model.description`.
    pub fn description(&self) -> Option<&str> {
        self.description.as_deref()
    }

    /// The raw `[reduction]` table.
    pub fn reduction_table(&self) -> Option<&toml::Table> {
        self.reduction.as_ref()
    }

    /// The raw `[linear]` table.
    pub fn linear_table(&self) -> Option<&toml::Table> {
        self.linear.as_ref()
    }

    /// Where the model came from (the model.toml, or memory).
    pub fn origin(&self) -> &SpecOrigin {
        &self.origin
    }

    /// The `[linear]` table read (errors name its keys and lines).
    pub fn linear_config(&self) -> Result<LinearConfig> {
        LinearConfig::from_table(self.linear.as_ref(), &self.origin)
    }

    /// The channels of a reduction: `[reduction]`'s, else `[linear]`'s, else the default.
    pub fn reduction_channels(&self) -> Result<LinearOptions> {
        parse_options(self.reduction.as_ref(), self.linear.as_ref(), &self.origin)
    }

    /// The hinge angles for `stage`, rad, one per appendage: `overrides`
    /// win; for [`Stage::Linearize`] `[linear].angles` come next; else each
    /// hinge's `angle_deg`. An override naming no appendage is an error.
    pub fn angles(&self, stage: Stage, overrides: &[AngleOverride]) -> Result<Vec<f64>> {
        let sc = self.spacecraft();
        let mut a = sc.default_angles();
        if stage == Stage::Linearize {
            for (name, t) in &self.linear_config()?.angles {
                let i = sc.appendage_index(name).ok_or_else(|| {
                    self.origin.locate(Error::spec(
                        format!("linear.angles.{name}"),
                        format!(
                            "no appendage named `{name}`; the model has {:?}",
                            self.names()
                        ),
                    ))
                })?;
                a[i] = *t;
            }
        }
        for o in overrides {
            let i = sc.appendage_index(&o.name).ok_or_else(|| {
                Error::invalid(
                    "hinge angle override",
                    format!(
                        "no appendage named `{}`; the model has {:?}",
                        o.name,
                        self.names()
                    ),
                )
            })?;
            if !o.angle.is_finite() {
                return Err(Error::invalid(
                    "hinge angle override",
                    format!("`{}`: angle {} is not finite", o.name, o.angle),
                ));
            }
            a[i] = o.angle;
        }
        Ok(a)
    }

    /// The hinge-angle sets of a grid, rad, one `Vec` per appendage each:
    /// the tensor product of `grids` in the order given, the first grid
    /// varying slowest (C order, as `numpy.meshgrid(..., indexing="ij")`
    /// flattened); appendages no grid names stay at `angle_deg`. An unknown
    /// or repeated name, or an empty grid, is an error.
    pub fn angle_grid(&self, grids: &[AngleGrid]) -> Result<Vec<Vec<f64>>> {
        let sc = self.spacecraft();
        let mut idx = Vec::with_capacity(grids.len());
        for g in grids {
            let i = sc.appendage_index(&g.name).ok_or_else(|| {
                Error::invalid(
                    "angle grid",
                    format!(
                        "no appendage named `{}`; the model has {:?}",
                        g.name,
                        self.names()
                    ),
                )
            })?;
            if idx.contains(&i) {
                return Err(Error::invalid(
                    "angle grid",
                    format!("`{}` has two grids; give one", g.name),
                ));
            }
            if g.angles.is_empty() || g.angles.iter().any(|t| !t.is_finite()) {
                return Err(Error::invalid(
                    "angle grid",
                    format!("`{}`: expected at least one finite angle", g.name),
                ));
            }
            idx.push(i);
        }
        let mut sets = vec![sc.default_angles()];
        for (g, &i) in grids.iter().zip(&idx) {
            sets = sets
                .into_iter()
                .flat_map(|s| {
                    g.angles.iter().map(move |&t| {
                        let mut s = s.clone();
                        s[i] = t;
                        s
                    })
                })
                .collect();
        }
        Ok(sets)
    }

    fn names(&self) -> Vec<&str> {
        self.spacecraft()
            .appendages
            .iter()
            .map(|a| a.name.as_str())
            .collect()
    }

    /// The model assembled at `angles` (rad, one per appendage).
    pub fn at_angles(&self, angles: &[f64]) -> Result<SystemModel> {
        self.assembler.assemble_at(angles)
    }

    /// The free-free and core-fixed modes of `model`.
    pub fn modes(&self, model: &SystemModel) -> Result<SystemModes> {
        system_modes(model, &self.hinge_kinds())
    }

    /// The system frequencies with `hinge_rotation` toggled (None when it changes nothing).
    pub fn hinge_rotation_effect(
        &self,
        model: &SystemModel,
        modes: &SystemModes,
    ) -> Result<Option<HingeRotationEffect>> {
        hinge_rotation_effect(&self.assembler, model, modes, &self.hinge_kinds())
    }

    fn hinge_kinds(&self) -> Vec<crate::model::HingeKind> {
        self.spacecraft()
            .appendages
            .iter()
            .map(|a| a.hinge.kind)
            .collect()
    }

    /// The linear model on `options` at `angles` (rad); `model` when it is
    /// already assembled at those angles.
    pub fn linearize(
        &self,
        angles: &[f64],
        options: &LinearOptions,
        model: Option<&SystemModel>,
    ) -> Result<Linearization> {
        let model = match model {
            Some(m) if m.angles == angles => m.clone(),
            _ => self.at_angles(angles)?,
        };
        let second_order = SecondOrderModel::from_system(self.spacecraft(), &model, options)?;
        let state_space = second_order.to_state_space()?;
        Ok(Linearization {
            angles: angles.to_vec(),
            model,
            second_order,
            state_space,
            options: options.clone(),
        })
    }

    /// linear.json of `lin` (model.json's `linear`).
    pub fn linear_json(&self, lin: &Linearization) -> Result<serde_json::Value> {
        linear_json(
            &lin.state_space,
            &lin.second_order,
            &lin.model,
            self.spacecraft(),
            lin.options.translation,
        )
    }

    /// The reduction settings: `args` on top of `[reduction]` (the rule of
    /// the module doc). Errors in keys the arguments set name the key alone;
    /// errors in the file's keys name its line too.
    pub fn reduction_spec(&self, args: &ReductionArgs) -> Result<ReductionSpec> {
        let table = args.table(self.reduction.as_ref());
        let given = args.keys();
        parse_spec(&table, &SpecOrigin::Memory).map_err(|e| match e {
            Error::Spec { key, message }
                if !given.iter().any(|g| key == format!("reduction.{g}"))
                    && self.reduction.is_some() =>
            {
                self.origin.locate(Error::Spec { key, message })
            }
            e => e,
        })
    }

    /// The reduction settings for each of `methods` (all four when empty),
    /// `args` otherwise as for [`Study::reduction_spec`].
    pub fn reduction_specs(
        &self,
        methods: &[Method],
        args: &ReductionArgs,
    ) -> Result<Vec<ReductionSpec>> {
        let methods = if methods.is_empty() {
            Method::ALL.to_vec()
        } else {
            methods.to_vec()
        };
        methods
            .iter()
            .map(|m| {
                self.reduction_spec(&ReductionArgs {
                    method: Some(m.name().to_string()),
                    ..args.clone()
                })
            })
            .collect()
    }

    /// Reduce the linear model of `model` on `options` with `spec`.
    pub fn reduce(
        &self,
        model: &SystemModel,
        options: &LinearOptions,
        spec: &ReductionSpec,
    ) -> Result<(ModalSystem, Reduction)> {
        reduce_assembled(self.spacecraft(), model, options, spec)
    }

    /// Set up `scenario` on this model, whose hinges stand at `angles` (rad,
    /// one per appendage; `None`: each hinge's `angle_deg`). A hinge the
    /// scenario's `[initial] hinge_angles_deg` does not name starts at its
    /// entry of `angles` (module doc).
    pub fn simulation(
        &self,
        mut scenario: Scenario,
        angles: Option<&[f64]>,
    ) -> Result<SimulationSetup> {
        let sc = self.spacecraft();
        let defaults = sc.default_angles();
        let angles = angles.unwrap_or(&defaults);
        if angles.len() != sc.appendages.len() {
            return Err(Error::invalid(
                "hinge angles",
                format!(
                    "{} given: expected one per appendage ({})",
                    angles.len(),
                    sc.appendages.len()
                ),
            ));
        }
        for (a, th) in sc.appendages.iter().zip(angles) {
            scenario
                .initial
                .hinge_angles
                .entry(a.name.clone())
                .or_insert(*th);
        }
        let simulation = Simulation::new(&self.assembler, &scenario)?;
        let mut metadata = run_metadata(&sc.name, &scenario, simulation.max_frequency_hz);
        if let Some(p) = self.origin.path() {
            metadata.insert("model_file".to_string(), p.display().to_string());
        }
        if !scenario.path.as_os_str().is_empty() {
            metadata.insert(
                "scenario_file".to_string(),
                scenario.path.display().to_string(),
            );
        }
        metadata.insert("input_hash_fnv1a64".to_string(), run_hash(sc, &scenario));
        Ok(SimulationSetup {
            scenario,
            simulation,
            metadata,
        })
    }

    /// The MCAP log of `setup` at `path` with the `dasfa` metadata record
    /// `metadata` (the setup's, plus what the front adds): the JSON topics,
    /// `/target` when the scenario has a PD controller, and the Foxglove
    /// 3D scene (`/tf`, `/scene`, [`crate::io::foxglove`]) unless the
    /// scenario's `scene_interval` is 0. Both fronts write their logs
    /// through this, so they write the same topics.
    pub fn log(
        &self,
        setup: &SimulationSetup,
        path: &Path,
        metadata: BTreeMap<String, String>,
    ) -> Result<McapSink> {
        let scen = &setup.scenario;
        let mut metadata = metadata;
        let geometry = match scen.scene_interval {
            Some(h) if h <= 0.0 => None, // validated >= 0: 0 is off
            _ => {
                let model = &setup.simulation.dynamics.model;
                Some(crate::report::scene::log_scene(self.spacecraft(), model)?)
            }
        };
        let scene = match &geometry {
            None => "off (scene_interval = 0)".to_string(),
            Some(g) => {
                let mut frames = vec!["N (inertial)".to_string(), "B (body axes, origin O)".into()];
                frames.extend(g.body_frame.iter().map(|(n, _)| n.clone()));
                frames.extend(g.hinges.iter().map(|h| h.name.clone()));
                format!(
                    "foxglove.FrameTransforms on /tf and foxglove.SceneUpdate on /scene (protobuf), {}; frames {}",
                    match scen.scene_interval {
                        Some(h) => format!("every {h} s"),
                        None => "at every log sample".to_string(),
                    },
                    frames.join(", ")
                )
            }
        };
        metadata.insert("scene".to_string(), scene);
        let mut sink = McapSink::create(path, metadata)?;
        if let Some(pd) = &scen.controller {
            sink = sink.with_target(pd.clone());
        }
        if let Some(g) = geometry {
            sink = sink.with_scene(g, scen.scene_interval.unwrap_or(0.0));
        }
        Ok(sink)
    }

    /// Run `setup`: every log sample goes to `sink`, `progress(t, duration)`
    /// is called after each, and `cancel` is polled there (the run then ends
    /// with [`RunEnd::Cancelled`]). `controller` `None` runs the scenario's
    /// PD controller (or open loop without one); `Some(c)` closes the loop
    /// with `c` instead (the scenario must have no `[controller]` then).
    /// On an error the samples up to it have been sent.
    pub fn simulate(
        &self,
        setup: &mut SimulationSetup,
        controller: Option<Box<dyn Controller>>,
        sink: &mut dyn Sink,
        progress: &mut dyn FnMut(f64, f64),
        cancel: &AtomicBool,
    ) -> Result<(Stats, RunEnd)> {
        let sim = &mut setup.simulation;
        let control = match controller {
            None => sim.scenario_loop(true)?,
            Some(c) => {
                if setup.scenario.controller.is_some() {
                    return Err(Error::invalid(
                        "controller",
                        "the scenario has a [controller] table and another controller is given; use one",
                    ));
                }
                Some(ControlLoop::new(&self.assembler, sim, c)?)
            }
        };
        sim.run_loop(sink, progress, control, cancel)
    }

    /// Everything `dasfa build` writes, at the [`Stage::Build`] angles with
    /// `overrides` (which also win over `[linear].angles` for the linear model).
    pub fn build(&self, overrides: &[AngleOverride]) -> Result<Build> {
        let angles = self.angles(Stage::Build, overrides)?;
        let model = self.at_angles(&angles)?;
        let modes = self.modes(&model)?;
        let effect = self.hinge_rotation_effect(&model, &modes)?;
        let mut json = model_json(&self.assembler, &model, &modes, effect.as_ref());
        let reduction = match &self.reduction {
            None => None,
            Some(t) => {
                let spec = parse_spec(t, &self.origin)?;
                let opts = self.reduction_channels()?;
                let (_, red) = self.reduce(&model, &opts, &spec)?;
                insert_reduction(&mut json, reduction_json(&red));
                Some(red)
            }
        };
        let linear = match &self.linear {
            None => None,
            Some(_) => {
                let cfg = self.linear_config()?;
                let la = self.angles(Stage::Linearize, overrides)?;
                let lin = self.linearize(&la, &cfg.options, Some(&model))?;
                if let serde_json::Value::Object(o) = &mut json {
                    o.insert("linear".into(), self.linear_json(&lin)?);
                }
                Some(lin)
            }
        };
        Ok(Build {
            model,
            modes,
            effect,
            reduction,
            linear,
            json,
        })
    }
}

/// The hash of a run's inputs written to the simulation log
/// (`input_hash_fnv1a64`): FNV-1a 64 of the content of the validated
/// spacecraft (SI numbers, names, modal data; not the names of the files it
/// came from, nor the element edges kept for drawing) and of the scenario
/// (not its path). The CLI and Python give
/// the same run the same hash whichever way the model was given: hinges
/// the scenario does not start at an angle of its own are hashed at the
/// model's angle, as [`Study::simulation`] starts them.
pub fn run_hash(sc: &Spacecraft, scenario: &Scenario) -> String {
    let mut sc = sc.clone();
    let anonymous = |d: &mut crate::modal::ModalData| {
        d.name.clear();
        d.origin.clear();
        d.notes.clear();
        d.edges.clear(); // drawing geometry only: no effect on the dynamics
    };
    if let Some(b) = &mut sc.body {
        anonymous(&mut b.data);
    }
    for a in &mut sc.appendages {
        anonymous(&mut a.data);
    }
    let mut scen = scenario.clone();
    scen.path = Default::default();
    scen.scene_interval = None; // drawing only: no effect on the run
    for a in &sc.appendages {
        scen.initial
            .hinge_angles
            .entry(a.name.clone())
            .or_insert(a.hinge.angle);
    }
    let (a, b) = (format!("{sc:?}"), format!("{scen:?}"));
    crate::sim::input_hash([a.as_bytes(), b.as_bytes()])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_overrides_parse_name_equals_degrees() {
        let a: AngleOverride = "array_py=30".parse().unwrap();
        assert_eq!(a.name, "array_py");
        assert!((a.angle - 30f64.to_radians()).abs() < 1e-15);
        let a: AngleOverride = " a = -1.5e1 ".parse().unwrap();
        assert_eq!(a.name, "a");
        assert!((a.angle + 15f64.to_radians()).abs() < 1e-15);
        assert_eq!(
            "array_py".parse::<AngleOverride>().unwrap_err(),
            "`array_py`: expected NAME=DEGREES"
        );
        assert_eq!(
            "=3".parse::<AngleOverride>().unwrap_err(),
            "`=3`: expected NAME=DEGREES"
        );
        assert_eq!(
            "a=x".parse::<AngleOverride>().unwrap_err(),
            "`a=x`: `x` is not a number of degrees"
        );
        assert!("a=inf".parse::<AngleOverride>().is_err());
    }

    #[test]
    fn degree_grids_parse_numbers_lists_and_ranges() {
        assert_eq!(parse_degrees("30").unwrap(), vec![30.0]);
        assert_eq!(
            parse_degrees(" 0, 90 ,180").unwrap(),
            vec![0.0, 90.0, 180.0]
        );
        assert_eq!(
            parse_degrees("0:360:90").unwrap(),
            vec![0.0, 90.0, 180.0, 270.0, 360.0]
        );
        assert_eq!(
            parse_degrees("0:350:100").unwrap(),
            vec![0.0, 100.0, 200.0, 300.0]
        );
        assert_eq!(parse_degrees("10:-10:-10").unwrap(), vec![10.0, 0.0, -10.0]);
        // 0.1 steps: STOP is reached despite rounding (0.3 / 0.1 = 2.9999999999999996).
        assert_eq!(parse_degrees("0:0.3:0.1").unwrap().len(), 4);
        assert_eq!(parse_degrees("0:360:5").unwrap().len(), 73);
        assert!(parse_degrees("0:360:0")
            .unwrap_err()
            .contains("does not lead"));
        assert!(parse_degrees("0:360:-5")
            .unwrap_err()
            .contains("does not lead"));
        assert!(parse_degrees("0:360")
            .unwrap_err()
            .contains("START:STOP:STEP"));
        assert!(parse_degrees("0,x")
            .unwrap_err()
            .contains("`x` is not a number"));
        assert!(parse_degrees("0:1e9:1e-3")
            .unwrap_err()
            .contains("more than 100000"));
        let g: AngleGrid = "array_py=0:180:90".parse().unwrap();
        assert_eq!(g.name, "array_py");
        assert_eq!(g.angles, vec![0.0, 90f64.to_radians(), 180f64.to_radians()]);
        assert!("array_py".parse::<AngleGrid>().is_err());
        assert!("a=1:2"
            .parse::<AngleGrid>()
            .unwrap_err()
            .starts_with("`a=1:2`:"));
    }

    #[test]
    fn reduction_arguments_replace_keys_and_keep_the_rest() {
        let file: toml::Table = toml::from_str(
            "method = \"subsystem_balanced\"\ntolerance = 1e-3\nresidualize = true\ncluster_tolerance = 0.05",
        )
        .unwrap();
        let args = ReductionArgs {
            order: Some(20),
            ..Default::default()
        };
        let t = args.table(Some(&file));
        // order replaces tolerance; residualize and cluster_tolerance stay
        assert_eq!(t.get("order").and_then(|v| v.as_integer()), Some(20));
        assert!(t.get("tolerance").is_none());
        assert_eq!(t.get("residualize").and_then(|v| v.as_bool()), Some(true));
        assert_eq!(
            t.get("cluster_tolerance").and_then(|v| v.as_float()),
            Some(0.05)
        );
        // another method: cluster_tolerance is dropped, the rest stays
        let args = ReductionArgs {
            method: Some("balanced".into()),
            cluster_tolerance: Some(0.1),
            ..Default::default()
        };
        let t = args.table(Some(&file));
        assert!(t.get("cluster_tolerance").is_none());
        assert_eq!(t.get("residualize").and_then(|v| v.as_bool()), Some(true));
        assert_eq!(t.get("tolerance").and_then(|v| v.as_float()), Some(1e-3));
    }
}
