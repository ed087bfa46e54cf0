//! Named inputs and outputs of linear models and simulations.
//!
//! Written as short strings (command line, model.toml `[linear]`, scenario
//! files) or as TOML tables; `docs/linear.md` lists them all:
//!
//! - inputs: `force`, `torque` (at `O`, B components, N and N m),
//!   `hinge_torque:NAME` (N m), `force@NODE`, `torque@NODE` (at a node,
//!   B components); a vector kind takes an axis suffix (`torque_z`).
//! - outputs: `attitude` (rotation vector `phi`, rad), `rate` (`omega`,
//!   rad/s), `position` / `velocity` (of `O`, m and m/s, translation kept
//!   only), `hinge_angle[:NAME]` (rad, from the linearisation angle),
//!   `hinge_rate[:NAME]` (rad/s), `modes[:COMPONENT]`,
//!   `mode_rates[:COMPONENT]`, and at a node `disp@NODE` (m), `vel@NODE`
//!   (m/s), `acc@NODE` (m/s^2), `rate@NODE` (rad/s), `rot@NODE` (rad).
#![allow(non_snake_case)]

use nalgebra::DVector;

use super::node::NodeRef;
use crate::assembly::{DofLayout, SystemModel};
use crate::error::{Error, Result};
use crate::model::{HingeKind, Spacecraft};

const AXES: [&str; 3] = ["x", "y", "z"];

/// What an input acts on.
#[derive(Debug, Clone, PartialEq)]
pub enum InputKind {
    /// Force at `O`, N, B components.
    Force,
    /// Torque about `O`, N m, B components.
    Torque,
    /// Torque on a free hinge, N m (positive about the hinge axis).
    HingeTorque(String),
    /// Force at a node, N, B components.
    NodeForce(String),
    /// Torque at a node, N m, B components.
    NodeTorque(String),
}

/// An input group: a kind and the axes it uses (empty for a hinge torque).
#[derive(Debug, Clone, PartialEq)]
pub struct InputSpec {
    /// The kind.
    pub kind: InputKind,
    /// Axes 0 = x, 1 = y, 2 = z.
    pub axes: Vec<usize>,
}

/// What an output measures.
#[derive(Debug, Clone, PartialEq)]
pub enum OutputKind {
    /// Small attitude rotation vector `phi`, rad.
    Attitude,
    /// Body rate `omega`, rad/s, B.
    Rate,
    /// Translation of `O`, m (translation kept only).
    Position,
    /// Velocity of `O`, m/s (translation kept only).
    Velocity,
    /// Hinge angle change, rad (all free hinges when `None`).
    HingeAngle(Option<String>),
    /// Hinge rate, rad/s.
    HingeRate(Option<String>),
    /// Modal coordinates (all components when `None`).
    Modes(Option<String>),
    /// Modal rates.
    ModeRates(Option<String>),
    /// Node displacement, m, B.
    NodeDisp(String),
    /// Node velocity, m/s, B.
    NodeVel(String),
    /// Node acceleration, m/s^2, B.
    NodeAcc(String),
    /// Node rotation rate, rad/s, B (what a gyro on the node measures).
    NodeRate(String),
    /// Node rotation, rad, B.
    NodeRot(String),
}

/// An output group: a kind and its axes (vector kinds only).
#[derive(Debug, Clone, PartialEq)]
pub struct OutputSpec {
    /// The kind.
    pub kind: OutputKind,
    /// Axes 0 = x, 1 = y, 2 = z (vector kinds).
    pub axes: Vec<usize>,
}

/// Split `torque_xz@node` into (`torque`, axes, node).
fn split(text: &str) -> Result<(String, Option<Vec<usize>>, Option<String>)> {
    let t = text.trim();
    let (head, node) = match t.split_once('@') {
        Some((h, n)) => (h.trim(), Some(n.trim().to_string())),
        None => (t, None),
    };
    // `hinge_torque:NAME`, `modes:COMP`
    let (base, arg) = match head.split_once(':') {
        Some((b, a)) => (b, Some(a)),
        None => (head, None),
    };
    let mut base = base.to_string();
    let mut axes = None;
    if let Some((b, suf)) = base.rsplit_once('_') {
        if !suf.is_empty() && suf.chars().all(|c| matches!(c, 'x' | 'y' | 'z')) {
            let mut v: Vec<usize> = suf.chars().map(|c| (c as u8 - b'x') as usize).collect();
            v.dedup();
            axes = Some(v);
            base = b.to_string();
        }
    }
    let node = match (arg, node) {
        (Some(a), None) => Some(a.trim().to_string()),
        (None, n) => n,
        (Some(_), Some(_)) => {
            return Err(bad_spec(text, "use either `:NAME` or `@NODE`, not both"))
        }
    };
    Ok((base, axes, node))
}

fn bad_spec(text: &str, m: &str) -> Error {
    Error::invalid(format!("channel `{text}`"), m.to_string())
}

impl InputSpec {
    /// Parse an input written as text (`torque`, `torque_z`, `hinge_torque:array_py`, `force@array_py:1012`).
    pub fn parse(text: &str) -> Result<InputSpec> {
        let (base, axes, arg) = split(text)?;
        let all = || vec![0, 1, 2];
        let vec_axes = axes.clone().unwrap_or_else(all);
        let kind = match (base.as_str(), arg) {
            ("force", None) => InputKind::Force,
            ("torque", None) => InputKind::Torque,
            ("force", Some(n)) => InputKind::NodeForce(n),
            ("torque", Some(n)) => InputKind::NodeTorque(n),
            ("hinge_torque", Some(n)) if axes.is_none() => {
                return Ok(InputSpec {
                    kind: InputKind::HingeTorque(n),
                    axes: vec![],
                })
            }
            ("hinge_torque", None) => return Err(bad_spec(text, "name the hinge: `hinge_torque:NAME`")),
            _ => {
                return Err(bad_spec(
                    text,
                    "expected force, torque (optionally _x/_y/_z, and @COMPONENT:GRID for a node) or hinge_torque:NAME",
                ))
            }
        };
        Ok(InputSpec {
            kind,
            axes: vec_axes,
        })
    }

    /// Parse a TOML value: a string, or a table `{ kind, node, hinge, axes }`.
    pub fn from_toml(v: &toml::Value, key: &str) -> Result<InputSpec> {
        match v {
            toml::Value::String(s) => InputSpec::parse(s),
            toml::Value::Table(t) => InputSpec::parse(&table_text(t, key)?),
            _ => Err(Error::invalid(key.to_string(), "expected a string such as \"torque\" or a table { kind = \"force\", node = \"array_py:1012\" }")),
        }
    }
}

/// `{ kind = "force", node = "a:1", axes = "xz" }` -> `force_xz@a:1`.
fn table_text(t: &toml::Table, key: &str) -> Result<String> {
    for k in t.keys() {
        if !matches!(k.as_str(), "kind" | "node" | "hinge" | "component" | "axes") {
            return Err(Error::invalid(
                key.to_string(),
                format!("unknown key `{k}` (expected kind, node, hinge, component, axes)"),
            ));
        }
    }
    let s = |k: &str| t.get(k).and_then(|v| v.as_str()).map(str::to_string);
    let kind =
        s("kind").ok_or_else(|| Error::invalid(key.to_string(), "missing `kind` (a string)"))?;
    let mut out = kind;
    if let Some(a) = s("axes") {
        out = format!("{out}_{a}");
    }
    if let Some(n) = s("node") {
        out = format!("{out}@{n}");
    } else if let Some(h) = s("hinge").or_else(|| s("component")) {
        out = format!("{out}:{h}");
    }
    Ok(out)
}

impl OutputSpec {
    /// Parse an output written as text (`attitude`, `rate_z`, `hinge_angle:array_py`, `vel@array_py:1012`).
    pub fn parse(text: &str) -> Result<OutputSpec> {
        let (base, axes, arg) = split(text)?;
        let vec_axes = axes.clone().unwrap_or_else(|| vec![0, 1, 2]);
        let scalar = |k: OutputKind| -> Result<OutputSpec> {
            if axes.is_some() {
                return Err(bad_spec(text, "this output takes no axis suffix"));
            }
            Ok(OutputSpec {
                kind: k,
                axes: vec![],
            })
        };
        let node = |n: Option<String>| {
            n.ok_or_else(|| bad_spec(text, "name the node: KIND@COMPONENT:GRID"))
        };
        let kind = match base.as_str() {
            "attitude" if arg.is_none() => OutputKind::Attitude,
            "rate" if arg.is_none() => OutputKind::Rate,
            "position" if arg.is_none() => OutputKind::Position,
            "velocity" if arg.is_none() => OutputKind::Velocity,
            "hinge_angle" => return scalar(OutputKind::HingeAngle(arg)),
            "hinge_rate" => return scalar(OutputKind::HingeRate(arg)),
            "modes" => return scalar(OutputKind::Modes(arg)),
            "mode_rates" => return scalar(OutputKind::ModeRates(arg)),
            "disp" => OutputKind::NodeDisp(node(arg)?),
            "vel" => OutputKind::NodeVel(node(arg)?),
            "acc" => OutputKind::NodeAcc(node(arg)?),
            "rate" => OutputKind::NodeRate(node(arg)?),
            "rot" => OutputKind::NodeRot(node(arg)?),
            _ => {
                return Err(bad_spec(
                    text,
                    "expected attitude, rate, position, velocity, hinge_angle[:NAME], hinge_rate[:NAME], modes[:COMPONENT], mode_rates[:COMPONENT], or disp/vel/acc/rate/rot@COMPONENT:GRID",
                ))
            }
        };
        Ok(OutputSpec {
            kind,
            axes: vec_axes,
        })
    }

    /// Parse a TOML value: a string, or a table `{ kind, node, hinge, component, axes }`.
    pub fn from_toml(v: &toml::Value, key: &str) -> Result<OutputSpec> {
        match v {
            toml::Value::String(s) => OutputSpec::parse(s),
            toml::Value::Table(t) => OutputSpec::parse(&table_text(t, key)?),
            _ => Err(Error::invalid(key.to_string(), "expected a string such as \"attitude\" or a table { kind = \"vel\", node = \"array_py:1012\" }")),
        }
    }
}

/// One input channel: its name and generalised-force direction in `nu` space
/// (`B_u` column before any coordinate change).
#[derive(Debug, Clone)]
pub struct InputChannel {
    /// Channel name (`torque_z`, `hinge_torque:array_py`, `force_x@array_py:1012`).
    pub name: String,
    /// What it is.
    pub kind: InputKind,
    /// Axis (0-2) for vector kinds.
    pub axis: Option<usize>,
    /// The resolved node, for node inputs.
    pub node: Option<NodeRef>,
    /// Generalised force per unit input, length `n` (at the model's angles).
    pub column: DVector<f64>,
}

/// Which derivative of the coordinates an output reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Displacements `q`.
    Displacement,
    /// Velocities `qdot`.
    Velocity,
    /// Accelerations `qddot`.
    Acceleration,
}

/// One output channel: its name and its row on `nu` (or `q`, `qddot`).
#[derive(Debug, Clone)]
pub struct OutputChannel {
    /// Channel name (`attitude_x`, `rate@module:2001` axes, `eta_array_py_3`).
    pub name: String,
    /// Which derivative it reads.
    pub level: Level,
    /// Row, length `n`, at the model's angles.
    pub row: DVector<f64>,
    /// The resolved node and its Jacobian row (0-5), for node outputs.
    pub node: Option<(NodeRef, usize)>,
}

fn hinge_dof(sc: &Spacecraft, model: &SystemModel, name: &str, what: &str) -> Result<usize> {
    let i = sc.appendage_index(name).ok_or_else(|| {
        Error::invalid(
            format!("{what}:{name}"),
            format!("no appendage named `{name}`"),
        )
    })?;
    match (sc.appendages[i].hinge.kind, model.layout.hinge[i]) {
        (HingeKind::Free, Some(h)) => Ok(h),
        (k, _) => Err(Error::invalid(
            format!("{what}:{name}"),
            format!("the hinge of `{name}` has kind = \"{}\"; only a hinge with kind = \"free\" is a coordinate of the linear model", k.name()),
        )),
    }
}

fn free_hinges(sc: &Spacecraft, model: &SystemModel) -> Vec<(String, usize)> {
    sc.appendages
        .iter()
        .zip(&model.layout.hinge)
        .filter(|(a, h)| a.hinge.kind == HingeKind::Free && h.is_some())
        .map(|(a, h)| (a.name.clone(), h.unwrap_or(0)))
        .collect()
}

fn unit(n: usize, i: usize) -> DVector<f64> {
    let mut v = DVector::zeros(n);
    v[i] = 1.0;
    v
}

/// Expand input groups into channels at the model's hinge angles.
pub fn input_channels(
    sc: &Spacecraft,
    model: &SystemModel,
    specs: &[InputSpec],
) -> Result<Vec<InputChannel>> {
    let n = model.layout.n;
    let mut out = Vec::new();
    for s in specs {
        match &s.kind {
            InputKind::Force | InputKind::Torque => {
                let (base, off) = if s.kind == InputKind::Force {
                    ("force", 0)
                } else {
                    ("torque", 3)
                };
                for &a in &s.axes {
                    out.push(InputChannel {
                        name: format!("{base}_{}", AXES[a]),
                        kind: s.kind.clone(),
                        axis: Some(a),
                        node: None,
                        column: unit(n, off + a),
                    });
                }
            }
            InputKind::HingeTorque(h) => {
                let d = hinge_dof(sc, model, h, "hinge_torque")?;
                out.push(InputChannel {
                    name: format!("hinge_torque:{h}"),
                    kind: s.kind.clone(),
                    axis: None,
                    node: None,
                    column: unit(n, d),
                });
            }
            InputKind::NodeForce(nd) | InputKind::NodeTorque(nd) => {
                let node = NodeRef::resolve(sc, nd)?;
                let J = node.jacobian(model);
                let (base, off) = if matches!(s.kind, InputKind::NodeForce(_)) {
                    ("force", 0)
                } else {
                    ("torque", 3)
                };
                for &a in &s.axes {
                    out.push(InputChannel {
                        name: format!("{base}_{}@{nd}", AXES[a]),
                        kind: s.kind.clone(),
                        axis: Some(a),
                        node: Some(node.clone()),
                        column: J.row(off + a).transpose(),
                    });
                }
            }
        }
    }
    let mut seen = std::collections::HashSet::new();
    for c in &out {
        if !seen.insert(c.name.clone()) {
            return Err(Error::invalid(
                "inputs",
                format!("input `{}` is listed twice", c.name),
            ));
        }
    }
    Ok(out)
}

/// Expand output groups into channels at the model's hinge angles.
/// `translation_kept` allows `position` / `velocity`.
pub fn output_channels(
    sc: &Spacecraft,
    model: &SystemModel,
    specs: &[OutputSpec],
    translation_kept: bool,
) -> Result<Vec<OutputChannel>> {
    let n = model.layout.n;
    let lay = &model.layout;
    let mut out = Vec::new();
    let mut push =
        |name: String, level: Level, row: DVector<f64>, node: Option<(NodeRef, usize)>| {
            out.push(OutputChannel {
                name,
                level,
                row,
                node,
            });
        };
    for s in specs {
        match &s.kind {
            OutputKind::Attitude
            | OutputKind::Rate
            | OutputKind::Position
            | OutputKind::Velocity => {
                let (base, off, level) = match s.kind {
                    OutputKind::Attitude => ("attitude", 3, Level::Displacement),
                    OutputKind::Rate => ("rate", 3, Level::Velocity),
                    OutputKind::Position => ("position", 0, Level::Displacement),
                    _ => ("velocity", 0, Level::Velocity),
                };
                if off == 0 && !translation_kept {
                    return Err(Error::invalid(
                        base,
                        "the translation of O is eliminated (translation = \"eliminate\"); keep it to output position or velocity",
                    ));
                }
                for &a in &s.axes {
                    push(format!("{base}_{}", AXES[a]), level, unit(n, off + a), None);
                }
            }
            OutputKind::HingeAngle(h) | OutputKind::HingeRate(h) => {
                let (base, level) = if matches!(s.kind, OutputKind::HingeAngle(_)) {
                    ("hinge_angle", Level::Displacement)
                } else {
                    ("hinge_rate", Level::Velocity)
                };
                let list = match h {
                    Some(h) => vec![(h.clone(), hinge_dof(sc, model, h, base)?)],
                    None => free_hinges(sc, model),
                };
                for (name, d) in list {
                    push(format!("{base}:{name}"), level, unit(n, d), None);
                }
            }
            OutputKind::Modes(c) | OutputKind::ModeRates(c) => {
                let rate = matches!(s.kind, OutputKind::ModeRates(_));
                let level = if rate {
                    Level::Velocity
                } else {
                    Level::Displacement
                };
                let mut ranges = Vec::new();
                if let Some(b) = &sc.body {
                    ranges.push((b.name.clone(), lay.body.clone()));
                }
                for (a, r) in sc.appendages.iter().zip(&lay.appendages) {
                    ranges.push((a.name.clone(), r.clone()));
                }
                if let Some(c) = c {
                    ranges.retain(|(name, _)| name == c);
                    if ranges.is_empty() {
                        return Err(Error::invalid(
                            format!("modes:{c}"),
                            format!("no component named `{c}`"),
                        ));
                    }
                }
                for (_, r) in ranges {
                    for d in r {
                        let base = &model.dof_names[d];
                        let name = if rate {
                            base.replacen("eta_", "etadot_", 1)
                        } else {
                            base.clone()
                        };
                        push(name, level, unit(n, d), None);
                    }
                }
            }
            OutputKind::NodeDisp(nd)
            | OutputKind::NodeVel(nd)
            | OutputKind::NodeAcc(nd)
            | OutputKind::NodeRate(nd)
            | OutputKind::NodeRot(nd) => {
                let node = NodeRef::resolve(sc, nd)?;
                let J = node.jacobian(model);
                let (base, off, level) = match s.kind {
                    OutputKind::NodeDisp(_) => ("disp", 0, Level::Displacement),
                    OutputKind::NodeVel(_) => ("vel", 0, Level::Velocity),
                    OutputKind::NodeAcc(_) => ("acc", 0, Level::Acceleration),
                    OutputKind::NodeRate(_) => ("rate", 3, Level::Velocity),
                    _ => ("rot", 3, Level::Displacement),
                };
                for &a in &s.axes {
                    push(
                        format!("{base}_{}@{nd}", AXES[a]),
                        level,
                        J.row(off + a).transpose(),
                        Some((node.clone(), off + a)),
                    );
                }
            }
        }
    }
    let _ = DofLayout::V;
    let mut seen = std::collections::HashSet::new();
    for c in &out {
        if !seen.insert(c.name.clone()) {
            return Err(Error::invalid(
                "outputs",
                format!("output `{}` is listed twice", c.name),
            ));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_inputs_and_outputs() {
        assert_eq!(InputSpec::parse("torque_z").unwrap().axes, vec![2]);
        assert_eq!(
            InputSpec::parse("force_xy@array_py:1012").unwrap(),
            InputSpec {
                kind: InputKind::NodeForce("array_py:1012".into()),
                axes: vec![0, 1]
            }
        );
        assert_eq!(
            InputSpec::parse("hinge_torque:array_py").unwrap().kind,
            InputKind::HingeTorque("array_py".into())
        );
        assert!(InputSpec::parse("thrust").is_err());
        assert!(InputSpec::parse("hinge_torque").is_err());
        assert_eq!(
            OutputSpec::parse("rate@module:21").unwrap().kind,
            OutputKind::NodeRate("module:21".into())
        );
        assert_eq!(OutputSpec::parse("rate_y").unwrap().axes, vec![1]);
        assert_eq!(
            OutputSpec::parse("modes:array_py").unwrap().kind,
            OutputKind::Modes(Some("array_py".into()))
        );
        assert!(OutputSpec::parse("vel").is_err());
        assert!(OutputSpec::parse("hinge_angle_x").is_err());
    }
}
