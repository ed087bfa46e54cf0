//! MCAP logs of a simulation: one channel per signal group, JSON messages
//! with a JSON Schema per channel (Foxglove plots them without setup), and
//! metadata records `dasfa` (model, input hash, units, version, settings) and
//! `result` (status, error message, integrator work).
//!
//! Channels (topic: fields): `/attitude` (`quaternion` [w,x,y,z] q_NB,
//! `rotation_vector_deg`), `/rates` (`omega_deg_s`, `omega` rad/s,
//! `velocity` m/s, B; `position` m, N), `/hinges` (per hinge `angle_deg`,
//! `rate_deg_s`, `drive_torque` N m), `/modes` (per component `eta`,
//! `etadot`), `/inputs` (per channel value, `control_torque` N m),
//! `/nodes` (per node output, 3 values), `/energy` (`kinetic`,
//! `potential`, `total` J, `momentum_n` kg m/s, `angular_momentum_n`
//! kg m^2/s), `/status` (`level`, `message`); with
//! [`McapSink::with_target`] `/target` (the PD controller's commanded
//! attitude `q_NT` and the error from it). Every JSON message has `t` (s);
//! the log time is `t` in nanoseconds. With [`McapSink::with_scene`] also
//! the Foxglove 3D scene, protobuf: `/tf` and `/scene`
//! ([`crate::io::foxglove`]).
//!
//! [`McapSink`] writes a log (through a temporary file renamed into place
//! when it is closed, with the mode of any new file); [`read_log`] reads one
//! back (the JSON messages as columns, the protobuf scene skipped; metadata
//! records).

use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use serde_json::{json, Map, Value};

use foxglove::Encode;

use super::foxglove::{SceneGeometry, SCENE_TOPIC, TF_TOPIC};
use crate::error::{Error, Result};
use crate::sim::{PdController, Sample, Sink};

/// The JSON topics always written, in order (besides `/target`
/// and the Foxglove scene, which are optional).
pub const SCHEMAS: [&str; 8] = [
    "/attitude",
    "/rates",
    "/hinges",
    "/modes",
    "/inputs",
    "/nodes",
    "/energy",
    "/status",
];

/// The topic of the PD controller's target ([`McapSink::with_target`]).
pub const TARGET_TOPIC: &str = "/target";

fn num() -> Value {
    json!({"type": "number"})
}

fn arr(n: Option<usize>) -> Value {
    match n {
        Some(n) => {
            json!({"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n})
        }
        None => json!({"type": "array", "items": {"type": "number"}}),
    }
}

fn object(props: Vec<(String, Value)>) -> Value {
    let req: Vec<Value> = props.iter().map(|(k, _)| Value::from(k.clone())).collect();
    let p: Map<String, Value> = props.into_iter().collect();
    json!({"type": "object", "properties": p, "required": req})
}

fn schemas(first: &Sample) -> Vec<(&'static str, Value)> {
    let t = || ("t".to_string(), num());
    let s = |k: &str, v: Value| (k.to_string(), v);
    let hinge = object(vec![
        s("angle_deg", num()),
        s("rate_deg_s", num()),
        s("drive_torque", num()),
        s("kind", json!({"type": "string"})),
    ]);
    let mode = object(vec![s("eta", arr(None)), s("etadot", arr(None))]);
    let mut hinges = vec![t()];
    hinges.extend(first.hinges.iter().map(|h| (h.0.clone(), hinge.clone())));
    let mut modes = vec![t()];
    modes.extend(first.modes.iter().map(|m| (m.0.clone(), mode.clone())));
    let mut inputs = vec![t(), s("control_torque", arr(Some(3)))];
    inputs.extend(first.inputs.iter().map(|i| (i.0.clone(), num())));
    let mut nodes = vec![t()];
    nodes.extend(first.nodes.iter().map(|n| (n.0.clone(), arr(Some(3)))));
    vec![
        (
            "/attitude",
            object(vec![
                t(),
                s("quaternion", arr(Some(4))),
                s("rotation_vector_deg", arr(Some(3))),
            ]),
        ),
        (
            "/rates",
            object(vec![
                t(),
                s("omega", arr(Some(3))),
                s("omega_deg_s", arr(Some(3))),
                s("velocity", arr(Some(3))),
                s("position", arr(Some(3))),
            ]),
        ),
        ("/hinges", object(hinges)),
        ("/modes", object(modes)),
        ("/inputs", object(inputs)),
        ("/nodes", object(nodes)),
        (
            "/energy",
            object(vec![
                t(),
                s("kinetic", num()),
                s("potential", num()),
                s("total", num()),
                s("momentum_n", arr(Some(3))),
                s("angular_momentum_n", arr(Some(3))),
            ]),
        ),
        (
            "/status",
            object(vec![
                t(),
                s("level", json!({"type": "string"})),
                s("message", json!({"type": "string"})),
            ]),
        ),
    ]
}

fn target_schema() -> Value {
    let s = |k: &str, v: Value| (k.to_string(), v);
    object(vec![
        s("t", num()),
        s("quaternion", arr(Some(4))),
        s("rotation_vector_deg", arr(Some(3))),
        s("error_angle_deg", num()),
        s("error_vector_deg", arr(Some(3))),
    ])
}

/// The `/target` message of sample `s` under controller `pd`.
fn target_message(pd: &PdController, s: &Sample) -> Value {
    use nalgebra::{Quaternion, UnitQuaternion};
    let (qt, _) = pd.target_at(s.t);
    let [w, x, y, z] = s.quaternion;
    let q = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
    let qe = qt.inverse() * q;
    let k = if qe.w < 0.0 { -2.0 } else { 2.0 };
    let e = [qe.i, qe.j, qe.k].map(|c| (k * c).to_degrees());
    let angle = 2.0
        * (qe.i * qe.i + qe.j * qe.j + qe.k * qe.k)
            .sqrt()
            .atan2(qe.w.abs());
    let qt_arr = [qt.w, qt.i, qt.j, qt.k];
    json!({"t": s.t, "quaternion": qt_arr, "rotation_vector_deg": rotation_vector_deg(qt_arr),
           "error_angle_deg": angle.to_degrees(), "error_vector_deg": e})
}

fn rotation_vector_deg(q: [f64; 4]) -> [f64; 3] {
    let (w, v) = (q[0], [q[1], q[2], q[3]]);
    let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if s < 1e-300 {
        return [0.0; 3];
    }
    let ang = 2.0 * s.atan2(w);
    let ang = if ang > std::f64::consts::PI {
        ang - 2.0 * std::f64::consts::PI
    } else {
        ang
    };
    let k = ang.to_degrees() / s;
    [v[0] * k, v[1] * k, v[2] * k]
}

fn messages(s: &Sample) -> Vec<Value> {
    let d = |x: [f64; 3]| [x[0].to_degrees(), x[1].to_degrees(), x[2].to_degrees()];
    let mut hinges = Map::new();
    hinges.insert("t".into(), s.t.into());
    for (name, a, r, tau, kind) in &s.hinges {
        let k = serde_json::to_value(kind).unwrap_or(Value::Null);
        hinges.insert(name.clone(), json!({"angle_deg": a.to_degrees(), "rate_deg_s": r.to_degrees(), "drive_torque": tau, "kind": k}));
    }
    let mut modes = Map::new();
    modes.insert("t".into(), s.t.into());
    for (name, e, ed) in &s.modes {
        modes.insert(name.clone(), json!({"eta": e, "etadot": ed}));
    }
    let mut inputs = Map::new();
    inputs.insert("t".into(), s.t.into());
    inputs.insert("control_torque".into(), json!(s.control_torque));
    for (name, v) in &s.inputs {
        inputs.insert(name.clone(), (*v).into());
    }
    let mut nodes = Map::new();
    nodes.insert("t".into(), s.t.into());
    for (name, v) in &s.nodes {
        nodes.insert(name.clone(), json!(v));
    }
    vec![
        json!({"t": s.t, "quaternion": s.quaternion, "rotation_vector_deg": rotation_vector_deg(s.quaternion)}),
        json!({"t": s.t, "omega": s.omega, "omega_deg_s": d(s.omega), "velocity": s.velocity, "position": s.position}),
        Value::Object(hinges),
        Value::Object(modes),
        Value::Object(inputs),
        Value::Object(nodes),
        json!({"t": s.t, "kinetic": s.kinetic, "potential": s.potential, "total": s.kinetic + s.potential,
               "momentum_n": s.momentum_n, "angular_momentum_n": s.angular_momentum_n}),
    ]
}

fn mcap_err(path: &Path, e: mcap::McapError) -> Error {
    Error::io(path, std::io::Error::other(e.to_string()))
}

/// How a run ended: the `/status` level and message of its log.
#[derive(Debug, Clone, PartialEq)]
pub enum RunStatus {
    /// The run reached its end time (`level` "ok", message "run completed").
    Completed,
    /// The run stopped on an error (`level` "error", the error's message).
    Error(String),
    /// The run was stopped by its cancel flag (`level` "interrupted"; the
    /// message says by what and when, e.g. "interrupted by SIGINT at t = 3.2 s").
    Interrupted(String),
}

impl RunStatus {
    /// The `/status` `level` and the `result` record's `status`: "ok",
    /// "error" or "interrupted".
    pub fn level(&self) -> &'static str {
        match self {
            RunStatus::Completed => "ok",
            RunStatus::Error(_) => "error",
            RunStatus::Interrupted(_) => "interrupted",
        }
    }

    /// The `/status` `message`.
    pub fn message(&self) -> String {
        match self {
            RunStatus::Completed => "run completed".to_string(),
            RunStatus::Error(m) | RunStatus::Interrupted(m) => m.clone(),
        }
    }
}

/// An MCAP log being written to a temporary file next to its destination;
/// [`McapSink::finish`] completes it (summary, index) and renames it into
/// place, also after an error, so that the log up to the error is readable.
pub struct McapSink {
    path: PathBuf,
    tmp: Option<tempfile::NamedTempFile>,
    writer: Option<mcap::Writer<BufWriter<std::fs::File>>>,
    channels: Vec<u16>,
    metadata: BTreeMap<String, String>,
    seq: u32,
    last_t: f64,
    target: Option<PdController>,
    scene: Option<SceneLog>,
    /// The `/target` channel, once set up.
    target_channel: Option<u16>,
}

/// The Foxglove topics of a log: their geometry, the interval between
/// scenes and, once set up, the `/tf` and `/scene` channels.
struct SceneLog {
    geometry: SceneGeometry,
    interval: f64,
    last: f64,
    channels: Option<(u16, u16)>,
}

impl McapSink {
    /// Start a log at `path` with the `dasfa` metadata record `metadata`
    /// (model name, input hash, units, version, ...).
    pub fn create(path: &Path, metadata: BTreeMap<String, String>) -> Result<McapSink> {
        super::check_output_file(path)?;
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let tmp = super::output::temp_in(&dir, path)?;
        let file = tmp
            .reopen()
            .map_err(|e| Error::io(path, super::output::os_error(e)))?;
        let writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(format!("dasfa {}", crate::VERSION))
            .create(BufWriter::new(file))
            .map_err(|e| mcap_err(path, e))?;
        Ok(McapSink {
            path: path.to_path_buf(),
            tmp: Some(tmp),
            writer: Some(writer),
            channels: vec![],
            metadata,
            seq: 0,
            last_t: f64::NEG_INFINITY,
            target: None,
            scene: None,
            target_channel: None,
        })
    }

    /// Also log the PD controller's target on `/target` (`quaternion`
    /// q_NT [w, x, y, z], `rotation_vector_deg` of q_NT, `error_angle_deg`
    /// the angle of `q_e = q_T^-1 (x) q_NB`, `error_vector_deg` the
    /// controller's error vector `2 sign(q_e,w) q_e,xyz` in degrees, B).
    pub fn with_target(mut self, controller: PdController) -> McapSink {
        self.target = Some(controller);
        self
    }

    /// Also write the Foxglove 3D scene of `geometry` ([`crate::io::foxglove`]:
    /// `/tf`, `/scene`) at the first sample and then every `interval` s (at
    /// most one per log sample; `0` or less: at every log sample).
    pub fn with_scene(mut self, geometry: SceneGeometry, interval: f64) -> McapSink {
        self.scene = Some(SceneLog {
            geometry,
            interval,
            last: f64::NEG_INFINITY,
            channels: None,
        });
        self
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<BufWriter<std::fs::File>>> {
        let p = self.path.clone();
        self.writer
            .as_mut()
            .ok_or_else(|| Error::io(p, std::io::Error::other("log already finished")))
    }

    fn setup(&mut self, first: &Sample) -> Result<()> {
        let path = self.path.clone();
        let md = mcap::records::Metadata {
            name: "dasfa".into(),
            metadata: self.metadata.clone(),
        };
        let (has_target, has_scene) = (self.target.is_some(), self.scene.is_some());
        let (mut target_channel, mut scene_channels) = (None, None);
        let w = self.writer()?;
        w.write_metadata(&md).map_err(|e| mcap_err(&path, e))?;
        let mut ids = Vec::new();
        for (topic, schema) in schemas(first) {
            let data = serde_json::to_vec(&schema)
                .map_err(|e| Error::io(&path, std::io::Error::other(e)))?;
            let name = format!("dasfa{}", topic.replace('/', "."));
            let sid = w
                .add_schema(&name, "jsonschema", &data)
                .map_err(|e| mcap_err(&path, e))?;
            let cid = w
                .add_channel(sid, topic, "json", &BTreeMap::new())
                .map_err(|e| mcap_err(&path, e))?;
            ids.push(cid);
        }
        if has_target {
            let data = serde_json::to_vec(&target_schema())
                .map_err(|e| Error::io(&path, std::io::Error::other(e)))?;
            let sid = w
                .add_schema("dasfa.target", "jsonschema", &data)
                .map_err(|e| mcap_err(&path, e))?;
            let cid = w
                .add_channel(sid, TARGET_TOPIC, "json", &BTreeMap::new())
                .map_err(|e| mcap_err(&path, e))?;
            target_channel = Some(cid);
        }
        if has_scene {
            let mut add = |topic: &str, schema: Option<foxglove::Schema>| -> Result<u16> {
                let schema = schema
                    .ok_or_else(|| Error::io(&path, std::io::Error::other("no Foxglove schema")))?;
                let sid = w
                    .add_schema(&schema.name, &schema.encoding, &schema.data)
                    .map_err(|e| mcap_err(&path, e))?;
                w.add_channel(sid, topic, "protobuf", &BTreeMap::new())
                    .map_err(|e| mcap_err(&path, e))
            };
            let tf = add(
                TF_TOPIC,
                <foxglove::messages::FrameTransforms as Encode>::get_schema(),
            )?;
            let sc = add(
                SCENE_TOPIC,
                <foxglove::messages::SceneUpdate as Encode>::get_schema(),
            )?;
            scene_channels = Some((tf, sc));
        }
        self.channels = ids;
        self.target_channel = target_channel;
        if let Some(s) = self.scene.as_mut() {
            s.channels = scene_channels;
        }
        Ok(())
    }

    /// Write the raw message `data` on channel `ch` at time `t`.
    fn write_raw(&mut self, ch: u16, t: f64, data: &[u8]) -> Result<()> {
        let path = self.path.clone();
        self.seq += 1;
        let ns = (t.max(0.0) * 1e9).round() as u64;
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: self.seq,
            log_time: ns,
            publish_time: ns,
        };
        self.writer()?
            .write_to_known_channel(&header, data)
            .map_err(|e| mcap_err(&path, e))
    }

    /// The `/target` message and the Foxglove messages of sample `s`.
    fn extras(&mut self, s: &Sample) -> Result<()> {
        if let (Some(pd), Some(ch)) = (&self.target, self.target_channel) {
            let msg = target_message(pd, s);
            let data = serde_json::to_vec(&msg)
                .map_err(|e| Error::io(&self.path, std::io::Error::other(e)))?;
            self.write_raw(ch, s.t, &data)?;
        }
        let Some(sc) = self.scene.as_mut() else {
            return Ok(());
        };
        let Some((tf_ch, scene_ch)) = sc.channels else {
            return Ok(());
        };
        // due at the first sample, then every interval (round-off allowed)
        if sc.last.is_finite() && s.t < sc.last + sc.interval * (1.0 - 1e-6) {
            return Ok(());
        }
        sc.last = s.t;
        let tf = sc.geometry.transforms(s)?;
        let scene = sc.geometry.scene(s)?;
        let mut buf = Vec::new();
        tf.encode(&mut buf)
            .map_err(|e| Error::io(&self.path, std::io::Error::other(e)))?;
        self.write_raw(tf_ch, s.t, &buf)?;
        buf.clear();
        scene
            .encode(&mut buf)
            .map_err(|e| Error::io(&self.path, std::io::Error::other(e)))?;
        self.write_raw(scene_ch, s.t, &buf)
    }

    fn write(&mut self, k: usize, t: f64, msg: &Value) -> Result<()> {
        let data =
            serde_json::to_vec(msg).map_err(|e| Error::io(&self.path, std::io::Error::other(e)))?;
        self.write_raw(self.channels[k], t, &data)
    }

    /// Complete the log: a `/status` message and the `result` metadata
    /// (`status` = ok / error, `message`, `extra`), the summary, and the rename
    /// into place. `error` is the message of an error stop.
    pub fn finish(self, error: Option<&str>, extra: BTreeMap<String, String>) -> Result<()> {
        let status = match error {
            Some(e) => RunStatus::Error(e.to_string()),
            None => RunStatus::Completed,
        };
        self.close(&status, extra)
    }

    /// Complete the log with `status` (the same path for a completed run, an
    /// error stop and an interruption): a last `/status` message
    /// `{level, message}` with `level` = [`RunStatus::level`], the `result`
    /// metadata (`status` = that level, `message`, `extra`), the summary and
    /// the rename into place. A log closed this way is a complete MCAP file.
    pub fn close(mut self, status: &RunStatus, extra: BTreeMap<String, String>) -> Result<()> {
        if self.channels.is_empty() {
            self.setup(&Sample::default())?;
        }
        let t = if self.last_t.is_finite() {
            self.last_t
        } else {
            0.0
        };
        let (level, message) = (status.level(), status.message());
        self.write(7, t, &json!({"t": t, "level": level, "message": message}))?;
        let mut md = extra;
        md.insert("status".into(), level.into());
        md.insert("message".into(), message);
        let path = self.path.clone();
        let mut w = self
            .writer
            .take()
            .ok_or_else(|| Error::io(&path, std::io::Error::other("log already finished")))?;
        w.write_metadata(&mcap::records::Metadata {
            name: "result".into(),
            metadata: md,
        })
        .map_err(|e| mcap_err(&path, e))?;
        w.finish().map_err(|e| mcap_err(&path, e))?;
        let mut inner = w.into_inner();
        inner.flush().map_err(|e| Error::io(&path, e))?;
        let _ = inner.stream_position();
        drop(inner);
        if let Some(tmp) = self.tmp.take() {
            tmp.persist(&path)
                .map_err(|e| Error::io(&path, super::output::os_error(e.error)))?;
        }
        Ok(())
    }
}

impl Sink for McapSink {
    fn sample(&mut self, s: &Sample) -> Result<()> {
        if self.channels.is_empty() {
            self.setup(s)?;
        }
        if s.t <= self.last_t {
            return Ok(()); // a repeated output time (zero-length final interval)
        }
        self.last_t = s.t;
        for (k, m) in messages(s).iter().enumerate() {
            self.write(k, s.t, m)?;
        }
        self.extras(s)
    }
}

/// The common entries of a run's `dasfa` metadata record: `model`,
/// `scenario`, `dasfa_version`, `units`, `equations`, `integrator`,
/// `duration_s`, `max_frequency_hz` (the model's highest natural
/// frequency, Hz) and, with a built-in controller, `controller` (its gains
/// and target, [`crate::sim::PdController::describe`]). Callers add the file
/// names and the input hash.
pub fn run_metadata(
    model: &str,
    scen: &crate::sim::Scenario,
    max_frequency_hz: f64,
) -> BTreeMap<String, String> {
    let mut md = BTreeMap::new();
    md.insert("model".to_string(), model.to_string());
    md.insert("scenario".to_string(), scen.name.clone());
    md.insert("dasfa_version".to_string(), crate::VERSION.to_string());
    md.insert(
        "units".to_string(),
        "SI: t s, angles rad (fields ending _deg in degrees, _deg_s in deg/s), rates rad/s, lengths m, velocities m/s (B), positions m (N), torques N m, energy J, momentum kg m/s, angular momentum kg m^2/s".to_string(),
    );
    md.insert(
        "equations".to_string(),
        format!("{:?}", scen.equations).to_lowercase(),
    );
    md.insert("integrator".to_string(), scen.method.describe());
    md.insert("duration_s".to_string(), scen.duration.to_string());
    md.insert("max_frequency_hz".to_string(), max_frequency_hz.to_string());
    if let Some(c) = &scen.controller {
        md.insert("controller".to_string(), c.describe());
    }
    md
}

/// The work entries of a run's `result` metadata record: `wall_time_s`
/// and, for a completed run, `rhs_evaluations`, `steps`, `rejected_steps`.
pub fn work_metadata(
    wall_time_s: f64,
    stats: Option<&crate::sim::Stats>,
) -> BTreeMap<String, String> {
    let mut md = BTreeMap::new();
    md.insert("wall_time_s".to_string(), format!("{wall_time_s:.3}"));
    if let Some(s) = stats {
        md.insert("rhs_evaluations".to_string(), s.rhs_evaluations.to_string());
        md.insert("steps".to_string(), s.steps.to_string());
        md.insert("rejected_steps".to_string(), s.rejected.to_string());
    }
    md
}

/// FNV-1a 64-bit hash of `parts`, as 16 hex digits (the log's input hash).
pub fn input_hash<'a>(parts: impl IntoIterator<Item = &'a [u8]>) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for p in parts {
        for b in p.iter().chain(&[0xff]) {
            h ^= *b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    }
    format!("{h:016x}")
}

/// One field of a topic over all its messages, in message order.
#[derive(Debug, Clone, PartialEq)]
pub enum LogColumn {
    /// Numbers: a scalar per message (`width` `None`, e.g. `t`), or an array
    /// of `width` per message stored row after row (`quaternion`: width 4).
    /// `null` reads as NaN, booleans as 0 / 1.
    Numbers {
        /// The values, `rows * width` of them.
        values: Vec<f64>,
        /// Entries per message, `None` for scalars.
        width: Option<usize>,
    },
    /// Text, one per message (`/status` `level`, `/hinges` `NAME.kind`).
    Text(Vec<String>),
}

impl LogColumn {
    /// Number of messages (rows).
    pub fn rows(&self) -> usize {
        match self {
            LogColumn::Numbers { values, width } => match width {
                Some(w) => values.len().checked_div(*w).unwrap_or(0),
                None => values.len(),
            },
            LogColumn::Text(t) => t.len(),
        }
    }

    /// The numbers, if this is a numeric column.
    pub fn numbers(&self) -> Option<&[f64]> {
        match self {
            LogColumn::Numbers { values, .. } => Some(values),
            LogColumn::Text(_) => None,
        }
    }
}

/// The fields of one topic: `field -> column` (nested fields as
/// `NAME.field`, e.g. `/hinges` `array_py.angle_deg`).
pub type LogTopic = BTreeMap<String, LogColumn>;

/// A simulation log read back ([`read_log`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Log {
    /// `topic -> fields`, e.g. `log.topics["/attitude"]["quaternion"]`.
    pub topics: BTreeMap<String, LogTopic>,
    /// The metadata records in file order: `dasfa` (model, units,
    /// integrator, input hash, ...) and `result` (`status`, `message`, work).
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
}

impl Log {
    /// The value of `key` in metadata record `record` (`("result", "status")`).
    pub fn meta(&self, record: &str, key: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(n, _)| n == record)
            .and_then(|(_, m)| m.get(key))
            .map(|s| s.as_str())
    }
}

fn bad(path: &Path, what: String) -> Error {
    Error::parse(path, "MCAP message", what)
}

/// Append the leaves of one JSON message to `cols` (`a.b` for nested objects).
fn flatten(path: &Path, topic: &str, prefix: &str, v: &Value, cols: &mut LogTopic) -> Result<()> {
    let obj = match v {
        Value::Object(o) => o,
        _ => return Err(bad(path, format!("{topic}: expected a JSON object"))),
    };
    for (k, x) in obj {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let mismatch = || {
            bad(
                path,
                format!("{topic}: field `{key}` changes type or length"),
            )
        };
        let scalar = |cols: &mut LogTopic, x: f64| -> Result<()> {
            match cols
                .entry(key.clone())
                .or_insert_with(|| LogColumn::Numbers {
                    values: Vec::new(),
                    width: None,
                }) {
                LogColumn::Numbers {
                    values,
                    width: None,
                } => {
                    values.push(x);
                    Ok(())
                }
                _ => Err(mismatch()),
            }
        };
        match x {
            Value::Object(_) => flatten(path, topic, &key, x, cols)?,
            Value::Number(n) => scalar(cols, n.as_f64().unwrap_or(f64::NAN))?,
            Value::Null => scalar(cols, f64::NAN)?,
            Value::Bool(b) => scalar(cols, if *b { 1.0 } else { 0.0 })?,
            Value::String(s) => match cols
                .entry(key.clone())
                .or_insert_with(|| LogColumn::Text(Vec::new()))
            {
                LogColumn::Text(d) => d.push(s.clone()),
                _ => return Err(mismatch()),
            },
            Value::Array(a) => {
                let vals: Option<Vec<f64>> = a.iter().map(|e| e.as_f64()).collect();
                let vals = vals.ok_or_else(|| {
                    bad(
                        path,
                        format!("{topic}: field `{key}` is not an array of numbers"),
                    )
                })?;
                match cols
                    .entry(key.clone())
                    .or_insert_with(|| LogColumn::Numbers {
                        values: Vec::new(),
                        width: Some(vals.len()),
                    }) {
                    LogColumn::Numbers {
                        values,
                        width: Some(w),
                    } if *w == vals.len() => values.extend(vals),
                    _ => return Err(mismatch()),
                }
            }
        }
    }
    Ok(())
}

fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

fn topics_of(path: &Path, bytes: &[u8]) -> Result<BTreeMap<String, LogTopic>> {
    let mut out: BTreeMap<String, LogTopic> = BTreeMap::new();
    let stream = mcap::MessageStream::new(bytes).map_err(|e| bad(path, e.to_string()))?;
    for m in stream {
        let m = m.map_err(|e| bad(path, e.to_string()))?;
        if m.channel.message_encoding != "json" {
            continue; // the Foxglove scene (/tf, /scene: protobuf)
        }
        let topic = m.channel.topic.clone();
        let v: Value = serde_json::from_slice(&m.data)
            .map_err(|e| bad(path, format!("{topic}: message is not JSON: {e}")))?;
        let cols = out.entry(topic.clone()).or_default();
        flatten(path, &topic, "", &v, cols)?;
    }
    Ok(out)
}

fn metadata_of(path: &Path, bytes: &[u8]) -> Result<Vec<(String, BTreeMap<String, String>)>> {
    let summary = mcap::Summary::read(bytes)
        .map_err(|e| bad(path, e.to_string()))?
        .ok_or_else(|| bad(path, "no summary section (an incomplete log)".into()))?;
    let mut out = Vec::new();
    for idx in &summary.metadata_indexes {
        let m = mcap::read::metadata(bytes, idx).map_err(|e| bad(path, e.to_string()))?;
        out.push((m.name, m.metadata));
    }
    Ok(out)
}

/// The messages of a log written by dasfa (`dasfa simulate`,
/// `Model.simulate`): `topic -> field -> column`, one row per message.
/// Errors name the file ("MCAP message": what is wrong).
pub fn read_log_topics(path: &Path) -> Result<BTreeMap<String, LogTopic>> {
    topics_of(path, &read_bytes(path)?)
}

/// The metadata records of a complete log, in file order: `dasfa` and
/// `result` (see the module docs). An incomplete log (no summary) is an error.
pub fn read_log_metadata(path: &Path) -> Result<Vec<(String, BTreeMap<String, String>)>> {
    metadata_of(path, &read_bytes(path)?)
}

/// A complete log read back: its messages ([`read_log_topics`]) and its
/// metadata ([`read_log_metadata`]).
pub fn read_log(path: &Path) -> Result<Log> {
    let bytes = read_bytes(path)?;
    Ok(Log {
        topics: topics_of(path, &bytes)?,
        metadata: metadata_of(path, &bytes)?,
    })
}

#[allow(dead_code)]
fn _assert_seek<W: Write + Seek>() {}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64) -> Sample {
        Sample {
            t,
            quaternion: [1.0, 0.0, 0.0, 0.0],
            omega: [0.0, 0.0, t],
            hinges: vec![("array".into(), t, 1.0, 0.0, crate::model::HingeKind::Fixed)],
            modes: vec![("array".into(), vec![t, 2.0 * t], vec![0.0, 0.0])],
            ..Sample::default()
        }
    }

    /// What the sink writes, the reader gives back: per topic one row per
    /// sample, arrays with their width, nested fields as `NAME.field`, the
    /// status and both metadata records; no temporary file remains.
    #[test]
    fn a_log_reads_back_what_was_written() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run.mcap");
        let md = BTreeMap::from([("model".to_string(), "m".to_string())]);
        let mut sink = McapSink::create(&p, md).unwrap();
        for k in 0..3 {
            sink.sample(&sample(0.5 * k as f64)).unwrap();
        }
        let status = RunStatus::Interrupted("interrupted by SIGINT at t = 1 s".into());
        sink.close(&status, BTreeMap::new()).unwrap();
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        let log = read_log(&p).unwrap();
        let topics: Vec<&str> = log.topics.keys().map(|s| s.as_str()).collect();
        let mut want = SCHEMAS.to_vec();
        want.sort();
        assert_eq!(topics, want);
        let att = &log.topics["/attitude"];
        assert_eq!(att["t"].numbers().unwrap(), [0.0, 0.5, 1.0]);
        assert_eq!(
            att["quaternion"],
            LogColumn::Numbers {
                values: [1.0, 0.0, 0.0, 0.0].repeat(3),
                width: Some(4)
            }
        );
        let rates = &log.topics["/rates"];
        assert_eq!(rates["omega_deg_s"].rows(), 3);
        assert!((rates["omega_deg_s"].numbers().unwrap()[8] - 57.29577951308232).abs() < 1e-12);
        assert_eq!(
            log.topics["/hinges"]["array.angle_deg"].numbers().unwrap()[2],
            1f64.to_degrees()
        );
        assert_eq!(log.topics["/modes"]["array.eta"].rows(), 3);
        assert_eq!(
            log.topics["/status"]["level"],
            LogColumn::Text(vec!["interrupted".into()])
        );
        assert_eq!(log.meta("dasfa", "model"), Some("m"));
        assert_eq!(log.meta("result", "status"), Some("interrupted"));
        assert_eq!(
            log.meta("result", "message"),
            Some("interrupted by SIGINT at t = 1 s")
        );
    }

    /// A log dropped without being closed leaves nothing behind; a
    /// directory as the log path is refused before anything is written.
    #[test]
    fn an_unclosed_log_leaves_no_file_and_a_directory_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run.mcap");
        let mut sink = McapSink::create(&p, BTreeMap::new()).unwrap();
        sink.sample(&sample(0.0)).unwrap();
        drop(sink);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        let e = McapSink::create(dir.path(), BTreeMap::new())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("is a directory"), "{e}");
        let e = read_log_metadata(&dir.path().join("none.mcap"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("none.mcap"), "{e}");
    }
}
