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
//! kg m^2/s), `/status` (`level`, `message`). Every message has `t` (s);
//! the log time is `t` in nanoseconds.

use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use serde_json::{json, Map, Value};

use super::{Sample, Sink};
use crate::error::{Error, Result};

/// The topics written, in order.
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
}

impl McapSink {
    /// Start a log at `path` with the `dasfa` metadata record `metadata`
    /// (model name, input hash, units, version, ...).
    pub fn create(path: &Path, metadata: BTreeMap<String, String>) -> Result<McapSink> {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        let tmp = tempfile::NamedTempFile::new_in(&dir).map_err(|e| Error::io(&dir, e))?;
        let file = tmp.reopen().map_err(|e| Error::io(path, e))?;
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
        })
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
        self.channels = ids;
        Ok(())
    }

    fn write(&mut self, k: usize, t: f64, msg: &Value) -> Result<()> {
        let path = self.path.clone();
        let data =
            serde_json::to_vec(msg).map_err(|e| Error::io(&path, std::io::Error::other(e)))?;
        let ch = self.channels[k];
        self.seq += 1;
        let ns = (t.max(0.0) * 1e9).round() as u64;
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: self.seq,
            log_time: ns,
            publish_time: ns,
        };
        self.writer()?
            .write_to_known_channel(&header, &data)
            .map_err(|e| mcap_err(&path, e))
    }

    /// Complete the log: a `/status` message and the `result` metadata
    /// (`status` = ok / error, `message`, `extra`), the summary, and the rename
    /// into place.
    pub fn finish(mut self, error: Option<&str>, extra: BTreeMap<String, String>) -> Result<()> {
        if self.channels.is_empty() {
            self.setup(&Sample::default())?;
        }
        let t = if self.last_t.is_finite() {
            self.last_t
        } else {
            0.0
        };
        let (level, message) = match error {
            Some(e) => ("error", e.to_string()),
            None => ("ok", "run completed".to_string()),
        };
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
            tmp.persist(&path).map_err(|e| Error::io(&path, e.error))?;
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
        Ok(())
    }
}

/// The common entries of a run's `dasfa` metadata record: `model`,
/// `scenario`, `dasfa_version`, `units`, `equations`, `integrator`,
/// `duration_s`, `max_frequency_hz` (the model's highest natural
/// frequency, Hz) and, with a built-in controller, `controller` (its gains
/// and target, [`super::PdController::describe`]). Callers add the file
/// names and the input hash.
pub fn run_metadata(
    model: &str,
    scen: &super::Scenario,
    max_frequency_hz: f64,
) -> BTreeMap<String, String> {
    use super::Method;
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
    md.insert(
        "integrator".to_string(),
        match scen.method {
            Method::Rk4 { step } => format!("rk4 step={step}"),
            Method::Dopri5 { rtol, atol, .. } => format!("dopri5 rtol={rtol} atol={atol}"),
        },
    );
    md.insert("duration_s".to_string(), scen.duration.to_string());
    md.insert("max_frequency_hz".to_string(), max_frequency_hz.to_string());
    if let Some(c) = &scen.controller {
        md.insert("controller".to_string(), c.describe());
    }
    md
}

/// The work entries of a run's `result` metadata record: `wall_time_s`
/// and, for a completed run, `rhs_evaluations`, `steps`, `rejected_steps`.
pub fn work_metadata(wall_time_s: f64, stats: Option<&super::Stats>) -> BTreeMap<String, String> {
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

#[allow(dead_code)]
fn _assert_seek<W: Write + Seek>() {}
