//! The open modal format (`docs/modal-format.md`): one JSON file per
//! component, with large arrays inline or in `.npy` companions.
#![allow(non_snake_case)]

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Matrix6, Vector3};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::npy::{read_npy, write_npy};
use crate::error::{Error, Result};
use crate::modal::{GridId, Matrix6xX, ModalData, ModeShapes, Participation, RigidMass};
use crate::units::UnitSystem;

/// The `format` value every open modal file carries.
pub const FORMAT_NAME: &str = "dasfa-modal";
/// The schema version this reader understands.
pub const FORMAT_VERSION: u32 = 1;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileDoc {
    format: String,
    version: u32,
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    units: Option<UnitsDoc>,
    #[serde(default)]
    description: Option<String>,
    #[serde(default)]
    nodes: Option<NodesDoc>,
    #[serde(default)]
    masses: Option<Value>,
    #[serde(default)]
    clamped: Vec<u32>,
    modes: ModesDoc,
    #[serde(default)]
    rigid_mass: Option<RigidDoc>,
    #[serde(default)]
    participation: Option<PartDoc>,
    #[serde(default)]
    edges: Option<Value>,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct UnitsDoc {
    length: String,
    mass: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NodesDoc {
    ids: Value,
    positions: Value,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModesDoc {
    frequencies_hz: Value,
    #[serde(default)]
    ids: Option<Value>,
    #[serde(default)]
    damping: Option<Value>,
    #[serde(default)]
    generalized_mass: Option<Value>,
    #[serde(default)]
    shapes: Option<Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RigidDoc {
    reference_point: [f64; 3],
    matrix: Value,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PartDoc {
    reference_point: [f64; 3],
    factors: Value,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MassEntry {
    node: u32,
    #[serde(default)]
    mass: f64,
    #[serde(default)]
    inertia: Option<[[f64; 3]; 3]>,
}

/// A numeric array resolved from inline JSON or an `{"npy": "file.npy"}` reference.
struct Arr {
    shape: Vec<usize>,
    data: Vec<f64>,
}

struct Ctx<'a> {
    path: &'a Path,
    dir: PathBuf,
}

impl Ctx<'_> {
    fn err(&self, key: &str, msg: impl Into<String>) -> Error {
        Error::parse(self.path, format!("key `{key}`"), msg)
    }

    fn array(&self, key: &str, v: &Value) -> Result<Arr> {
        if let Value::Object(o) = v {
            let Some(Value::String(f)) = o.get("npy") else {
                return Err(self.err(key, "expected an array or {\"npy\": \"file.npy\"}"));
            };
            if o.len() != 1 {
                return Err(self.err(key, "an npy reference has the single key `npy`"));
            }
            let p = self.dir.join(f);
            let a = read_npy(&p)?;
            return Ok(Arr {
                shape: a.shape,
                data: a.data,
            });
        }
        let mut shape = Vec::new();
        let mut cur = v;
        while let Value::Array(a) = cur {
            shape.push(a.len());
            match a.first() {
                Some(x) => cur = x,
                None => break,
            }
        }
        let mut data = Vec::with_capacity(shape.iter().product());
        flatten(v, &shape, 0, &mut data).map_err(|m| self.err(key, m))?;
        Ok(Arr { shape, data })
    }

    fn shaped(&self, key: &str, v: &Value, expect: &[Option<usize>]) -> Result<Arr> {
        let a = self.array(key, v)?;
        let ok = a.shape.len() == expect.len()
            && a.shape
                .iter()
                .zip(expect)
                .all(|(s, e)| e.is_none_or(|e| *s == e));
        if !ok {
            let want: Vec<String> = expect
                .iter()
                .map(|e| e.map_or("*".to_string(), |e| e.to_string()))
                .collect();
            return Err(self.err(
                key,
                format!("has shape {:?}, expected ({})", a.shape, want.join(", ")),
            ));
        }
        Ok(a)
    }
}

fn flatten(v: &Value, shape: &[usize], depth: usize, out: &mut Vec<f64>) -> Result<(), String> {
    if depth == shape.len() {
        return match v {
            Value::Number(n) => {
                out.push(n.as_f64().ok_or("number out of range")?);
                Ok(())
            }
            Value::Null => Err("null where a number was expected (NaN is not allowed)".into()),
            other => Err(format!("expected a number, found {other}")),
        };
    }
    match v {
        Value::Array(a) if a.len() == shape[depth] => {
            for x in a {
                flatten(x, shape, depth + 1, out)?;
            }
            Ok(())
        }
        Value::Array(a) => Err(format!(
            "ragged array: a row at depth {depth} has {} entries, expected {}",
            a.len(),
            shape[depth]
        )),
        other => Err(format!("expected an array at depth {depth}, found {other}")),
    }
}

/// A JSON syntax error as a [`Error::Parse`] naming the line and column; a
/// `NaN` / `Infinity` (which Python's `json.dump` writes by default) gets a
/// message that says JSON has none and how to leave a value out.
fn json_error(path: &Path, text: &str, e: &serde_json::Error) -> Error {
    let location = format!("line {} column {}", e.line(), e.column());
    let non_finite = e.is_syntax().then(|| text.lines()).and_then(|mut lines| {
        lines.nth(e.line().saturating_sub(1)).and_then(|l| {
            // serde_json's column is 1-based and points at (or just past) the token start
            let start = e.column().saturating_sub(1).min(l.len());
            let from = l
                .get(start.saturating_sub(1)..)
                .or_else(|| l.get(start..))?;
            let token = from.trim_start_matches([' ', ',', '[', ':']);
            ["NaN", "-NaN", "Infinity", "-Infinity", "nan", "inf", "-inf"]
                .into_iter()
                .find(|w| token.starts_with(w))
        })
    });
    match non_finite {
        Some(w) => Error::parse(
            path,
            location,
            format!(
                "`{w}` is not a JSON number: JSON has no NaN or Infinity, and every number in a dasfa-modal file must be finite; \
                 leave an unknown optional value out (omit its key, e.g. `modes.damping`) rather than writing NaN or null \
                 (Python: `json.dump(..., allow_nan=False)` refuses to write NaN)"
            ),
        ),
        None => Error::parse(path, location, e.to_string()),
    }
}

/// Read an open-format modal file and convert it to SI.
pub fn read_open(path: &Path) -> Result<ModalData> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let doc: FileDoc = serde_json::from_str(&text).map_err(|e| json_error(path, &text, &e))?;
    let ctx = Ctx {
        path,
        dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
    };
    if doc.format != FORMAT_NAME {
        return Err(ctx.err(
            "format",
            format!("is `{}`, expected `{FORMAT_NAME}`", doc.format),
        ));
    }
    if doc.version != FORMAT_VERSION {
        return Err(ctx.err(
            "version",
            format!(
                "is {}, this dasfa reads version {FORMAT_VERSION}",
                doc.version
            ),
        ));
    }
    let units = match &doc.units {
        None => UnitSystem::SI,
        Some(u) => UnitSystem {
            length: u
                .length
                .parse()
                .map_err(|m: String| ctx.err("units.length", m))?,
            mass: u
                .mass
                .parse()
                .map_err(|m: String| ctx.err("units.mass", m))?,
            wtmass: 1.0,
        },
    };
    let mut data = ModalData {
        name: doc.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        }),
        origin: format!("open modal format {}", path.display()),
        ..Default::default()
    };
    if let Some(d) = &doc.description {
        data.notes.push(d.clone());
    }
    // nodes
    if let Some(nodes) = &doc.nodes {
        let ids = ctx.shaped("nodes.ids", &nodes.ids, &[None])?;
        let nn = ids.data.len();
        data.node_ids = ids
            .data
            .iter()
            .enumerate()
            .map(|(i, x)| {
                if *x >= 0.0 && x.fract() == 0.0 && *x <= u32::MAX as f64 {
                    Ok(GridId(*x as u32))
                } else {
                    Err(ctx.err(
                        "nodes.ids",
                        format!("entry {i} is {x}, expected a non-negative integer"),
                    ))
                }
            })
            .collect::<Result<_>>()?;
        let pos = ctx.shaped("nodes.positions", &nodes.positions, &[Some(nn), Some(3)])?;
        data.positions = pos
            .data
            .chunks_exact(3)
            .map(|c| Vector3::new(c[0], c[1], c[2]))
            .collect();
    }
    let nn = data.node_ids.len();
    let idx = data.index_map();
    // masses
    if let Some(m) = &doc.masses {
        match m {
            Value::Array(list) if list.first().is_some_and(Value::is_object) => {
                let mut masses = vec![0.0; nn];
                let mut rot = vec![Matrix3::zeros(); nn];
                let mut any_rot = false;
                for (i, e) in list.iter().enumerate() {
                    let key = format!("masses[{i}]");
                    let me: MassEntry = serde_json::from_value(e.clone())
                        .map_err(|er| ctx.err(&key, er.to_string()))?;
                    let j = *idx.get(&GridId(me.node)).ok_or_else(|| {
                        ctx.err(&key, format!("node {} is not in `nodes.ids`", me.node))
                    })?;
                    masses[j] += me.mass;
                    if let Some(J) = me.inertia {
                        rot[j] += Matrix3::from_fn(|r, c| J[r][c]);
                        any_rot = true;
                    }
                }
                data.masses = Some(masses);
                if any_rot {
                    data.rotary_inertia = Some(rot);
                }
            }
            Value::Object(o) => {
                for k in o.keys() {
                    if k != "mass" && k != "rotary_inertia" {
                        return Err(ctx.err(
                            &format!("masses.{k}"),
                            "unknown key; expected `mass` and optional `rotary_inertia`",
                        ));
                    }
                }
                let mv = o.get("mass").ok_or_else(|| ctx.err("masses.mass", "missing"))?;
                data.masses = Some(ctx.shaped("masses.mass", mv, &[Some(nn)])?.data);
                if let Some(r) = o.get("rotary_inertia") {
                    let a = ctx.shaped("masses.rotary_inertia", r, &[Some(nn), Some(3), Some(3)])?;
                    data.rotary_inertia = Some(
                        a.data
                            .chunks_exact(9)
                            .map(Matrix3::from_row_slice)
                            .collect(),
                    );
                }
            }
            Value::Array(_) => {
                data.masses = Some(ctx.shaped("masses", m, &[Some(nn)])?.data);
            }
            _ => {
                return Err(ctx.err(
                    "masses",
                    "expected a list of {node, mass, inertia} entries, an array of one mass per node, or {mass, rotary_inertia}",
                ))
            }
        }
    }
    for (i, c) in doc.clamped.iter().enumerate() {
        if !idx.contains_key(&GridId(*c)) {
            return Err(ctx.err(
                &format!("clamped[{i}]"),
                format!("node {c} is not in `nodes.ids`"),
            ));
        }
    }
    data.clamped = doc.clamped.iter().map(|c| GridId(*c)).collect();
    if let Some(e) = &doc.edges {
        data.edges = read_edges(&ctx, e, &idx)?;
    }
    // modes
    let f = ctx.shaped("modes.frequencies_hz", &doc.modes.frequencies_hz, &[None])?;
    let n = f.data.len();
    data.frequencies_hz = f.data;
    data.mode_ids = match &doc.modes.ids {
        Some(v) => ctx
            .shaped("modes.ids", v, &[Some(n)])?
            .data
            .iter()
            .map(|x| *x as u32)
            .collect(),
        None => (1..=n as u32).collect(),
    };
    if let Some(z) = &doc.modes.damping {
        data.damping = Some(ctx.shaped("modes.damping", z, &[Some(n)])?.data);
    }
    if let Some(s) = &doc.modes.shapes {
        let a = ctx.shaped("modes.shapes", s, &[Some(n), Some(nn), Some(6)])?;
        data.shapes = Some(ModeShapes::new(n, nn, a.data).map_err(|m| ctx.err("modes.shapes", m))?);
    }
    if let Some(r) = &doc.rigid_mass {
        let a = ctx.shaped("rigid_mass.matrix", &r.matrix, &[Some(6), Some(6)])?;
        data.rigid_mass = Some(RigidMass {
            reference_point: Vector3::from(r.reference_point),
            matrix: Matrix6::from_row_slice(&a.data),
        });
    }
    if let Some(p) = &doc.participation {
        let a = ctx.shaped("participation.factors", &p.factors, &[Some(6), Some(n)])?;
        data.participation = Some(Participation {
            reference_point: Vector3::from(p.reference_point),
            factors: Matrix6xX::from_row_slice(&a.data),
        });
    }
    if let Some(g) = &doc.modes.generalized_mass {
        let gm = ctx.shaped("modes.generalized_mass", g, &[Some(n)])?.data;
        data.renormalize(&gm)?;
        data.notes.push(
            "mode shapes renormalised to unit modal mass with `modes.generalized_mass`".into(),
        );
    }
    data.validate().map_err(|e| match e {
        Error::InvalidData { message, .. } => Error::parse(path, "content", message),
        other => other,
    })?;
    data.convert_to_si(&units);
    Ok(data)
}

/// `edges`: (E, 2) node ids, each an integer among `nodes.ids`.
fn read_edges(
    ctx: &Ctx,
    v: &Value,
    idx: &std::collections::HashMap<GridId, usize>,
) -> Result<Vec<(GridId, GridId)>> {
    let a = ctx.shaped("edges", v, &[None, Some(2)])?;
    a.data
        .chunks_exact(2)
        .enumerate()
        .map(|(i, p)| {
            let mut ends = [GridId(0); 2];
            for (k, x) in p.iter().enumerate() {
                if !(*x >= 0.0 && x.fract() == 0.0 && *x <= u32::MAX as f64) {
                    return Err(ctx.err(
                        &format!("edges[{i}]"),
                        format!("{x} is not a node id (a non-negative integer)"),
                    ));
                }
                let g = GridId(*x as u32);
                if !idx.contains_key(&g) {
                    return Err(ctx.err(
                        &format!("edges[{i}]"),
                        format!("node {g} is not in `nodes.ids`"),
                    ));
                }
                ends[k] = g;
            }
            Ok((ends[0], ends[1]))
        })
        .collect()
}

/// Write `data` (SI) as an open-format file; with `npy_arrays`, positions,
/// masses and shapes go to `.npy` files beside it (`<stem>.shapes.npy`, ...).
pub fn write_open(data: &ModalData, path: &Path, npy_arrays: bool) -> Result<()> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "modal".into());
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let put = |suffix: &str, shape: &[usize], vals: Vec<f64>| -> Result<Value> {
        if npy_arrays {
            let name = format!("{stem}.{suffix}.npy");
            write_npy(&dir.join(&name), shape, &vals)?;
            Ok(serde_json::json!({ "npy": name }))
        } else {
            Ok(nest(&vals, shape))
        }
    };
    let nn = data.n_nodes();
    let n = data.n_modes();
    let mut doc = serde_json::Map::new();
    doc.insert("format".into(), FORMAT_NAME.into());
    doc.insert("version".into(), FORMAT_VERSION.into());
    doc.insert("name".into(), data.name.clone().into());
    doc.insert(
        "units".into(),
        serde_json::json!({"length": "m", "mass": "kg"}),
    );
    if nn > 0 {
        let ids: Vec<f64> = data.node_ids.iter().map(|g| g.0 as f64).collect();
        let pos: Vec<f64> = data
            .positions
            .iter()
            .flat_map(|p| [p.x, p.y, p.z])
            .collect();
        doc.insert(
            "nodes".into(),
            serde_json::json!({
                "ids": data.node_ids.iter().map(|g| g.0).collect::<Vec<_>>(),
                "positions": put("positions", &[nn, 3], pos)?,
            }),
        );
        let _ = ids;
    }
    if let Some(m) = &data.masses {
        let mut o = serde_json::Map::new();
        o.insert("mass".into(), put("mass", &[nn], m.clone())?);
        if let Some(r) = &data.rotary_inertia {
            let vals: Vec<f64> = r
                .iter()
                .flat_map(|J| (0..9).map(move |i| J[(i / 3, i % 3)]))
                .collect();
            o.insert(
                "rotary_inertia".into(),
                put("rotary_inertia", &[nn, 3, 3], vals)?,
            );
        }
        doc.insert("masses".into(), Value::Object(o));
    }
    doc.insert(
        "clamped".into(),
        data.clamped.iter().map(|g| g.0).collect::<Vec<_>>().into(),
    );
    if !data.edges.is_empty() {
        let e: Vec<Value> = data
            .edges
            .iter()
            .map(|(a, b)| serde_json::json!([a.0, b.0]))
            .collect();
        doc.insert("edges".into(), Value::Array(e));
    }
    let mut modes = serde_json::Map::new();
    modes.insert("frequencies_hz".into(), data.frequencies_hz.clone().into());
    if !data.mode_ids.is_empty() {
        modes.insert("ids".into(), data.mode_ids.clone().into());
    }
    if let Some(z) = &data.damping {
        modes.insert("damping".into(), z.clone().into());
    }
    if let Some(s) = &data.shapes {
        modes.insert(
            "shapes".into(),
            put("shapes", &[n, nn, 6], s.as_slice().to_vec())?,
        );
    }
    doc.insert("modes".into(), Value::Object(modes));
    if let Some(r) = &data.rigid_mass {
        let vals: Vec<f64> = (0..36).map(|i| r.matrix[(i / 6, i % 6)]).collect();
        doc.insert(
            "rigid_mass".into(),
            serde_json::json!({"reference_point": r.reference_point.as_slice(), "matrix": nest(&vals, &[6, 6])}),
        );
    }
    if let Some(p) = &data.participation {
        let vals: Vec<f64> = (0..6 * n).map(|i| p.factors[(i / n, i % n)]).collect();
        doc.insert(
            "participation".into(),
            serde_json::json!({"reference_point": p.reference_point.as_slice(), "factors": nest(&vals, &[6, n])}),
        );
    }
    let text = serde_json::to_string_pretty(&Value::Object(doc))
        .map_err(|e| Error::invalid(&data.name, e.to_string()))?;
    super::write_atomic(path, |w| std::io::Write::write_all(w, text.as_bytes()))
}

/// Nest flat C-order values into JSON arrays of `shape`.
pub fn nest(vals: &[f64], shape: &[usize]) -> Value {
    if shape.len() <= 1 {
        return vals.to_vec().into();
    }
    let inner: usize = shape[1..].iter().product();
    Value::Array(
        (0..shape[0])
            .map(|i| nest(&vals[i * inner..(i + 1) * inner], &shape[1..]))
            .collect(),
    )
}
