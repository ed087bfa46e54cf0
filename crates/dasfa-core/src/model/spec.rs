//! The model.toml schema as plain serde types ([`ModelSpec`]), read the same
//! way from a TOML file (`load_model`) and from a Python dict
//! (`Model.from_dict`): the keys of `docs/model-toml.md`, unknown keys
//! rejected. Nothing here is checked beyond its type; the checks that give
//! key paths (`appendage[1].hinge.axis`) are in [`super::validate`].

use std::path::PathBuf;
use std::sync::Arc;

use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::Deserialize;

use crate::error::{Error, Result};
use crate::modal::ModalData;

/// The whole model description: `[model]`, `[core]`, `[body]`,
/// `[[appendage]]`, and the raw `[reduction]` / `[linear]` / `[sweep]` tables
/// read by later stages.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// `[model]`.
    pub model: ModelSection,
    /// `[core]`: the rigid core.
    pub core: CoreSpec,
    /// `[body]`: the flexible central body, if any.
    #[serde(default)]
    pub body: Option<BodySpec>,
    /// `[[appendage]]`, in model order.
    #[serde(default)]
    pub appendage: Vec<AppendageSpec>,
    /// `[reduction]`, read by the reduction module.
    #[serde(default)]
    pub reduction: Option<toml::Table>,
    /// `[linear]`, read by the linear-model module.
    #[serde(default)]
    pub linear: Option<toml::Table>,
    /// `[sweep]`, read by the sweep module (`dasfa sweep`, docs/sweep.md).
    #[serde(default)]
    pub sweep: Option<toml::Table>,
}

/// `[model]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSection {
    /// `name`.
    pub name: String,
    /// `description`.
    #[serde(default)]
    pub description: Option<String>,
    /// `units`: the unit system of the file's numbers (default SI).
    #[serde(default)]
    pub units: Option<UnitsSpec>,
    /// `hinge_rotation` (default true).
    #[serde(default = "yes")]
    pub hinge_rotation: bool,
    /// `reference`: `"center_of_mass"`, `"origin"` or a point `[x, y, z]` in B.
    #[serde(default)]
    pub reference: Option<toml::Value>,
}

fn yes() -> bool {
    true
}

/// `units = { length = "mm", mass = "t", wtmass = 1.0 }`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitsSpec {
    /// `length` unit name (`"m"`, `"mm"`, `"in"`, ...).
    #[serde(default)]
    pub length: Option<String>,
    /// `mass` unit name (`"kg"`, `"t"`, `"lbf_s2_in"`, ...).
    #[serde(default)]
    pub mass: Option<String>,
    /// NASTRAN `WTMASS`, dimensionless.
    #[serde(default)]
    pub wtmass: Option<f64>,
}

/// `[core]`, in the file's units.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoreSpec {
    /// `mass`.
    pub mass: f64,
    /// `center_of_mass` in B (default the origin).
    #[serde(default)]
    pub center_of_mass: Option<[f64; 3]>,
    /// `inertia` about the core's centre of mass, in B.
    pub inertia: [[f64; 3]; 3],
}

/// `[body]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// `name` (default `"body"`).
    #[serde(default)]
    pub name: Option<String>,
    /// `modal`: where the component's modal data comes from.
    #[serde(default)]
    pub modal: Option<ModalInput>,
    /// `interface_grid`: the grid clamped to the core.
    pub interface_grid: u32,
    /// `damping`: a ratio or a per-mode list.
    #[serde(default)]
    pub damping: Option<toml::Value>,
    /// `modes`: the mode selection.
    #[serde(default)]
    pub modes: Option<ModesSpec>,
}

/// `[[appendage]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AppendageSpec {
    /// `name`.
    pub name: String,
    /// `modal`: where the component's modal data comes from.
    #[serde(default)]
    pub modal: Option<ModalInput>,
    /// `clamp_grid`: the grid clamped at the attachment.
    pub clamp_grid: u32,
    /// `attach`: `{ body_grid = N }` or `{ core = [x, y, z] }`.
    pub attach: AttachSpec,
    /// `orientation`: `R_BA` at zero hinge angle.
    #[serde(default)]
    pub orientation: Option<OrientationSpec>,
    /// `hinge` (default locked).
    #[serde(default)]
    pub hinge: Option<HingeSpec>,
    /// `damping`: a ratio or a per-mode list.
    #[serde(default)]
    pub damping: Option<toml::Value>,
    /// `modes`: the mode selection.
    #[serde(default)]
    pub modes: Option<ModesSpec>,
}

/// `attach = { body_grid = N }` or `{ core = [x, y, z] }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttachSpec {
    /// A grid of the flexible body.
    #[serde(default)]
    pub body_grid: Option<u32>,
    /// A point of the rigid core, in B.
    #[serde(default)]
    pub core: Option<[f64; 3]>,
}

/// `orientation`: one of `euler_deg` (+ `sequence`), `dcm`, `quaternion`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrientationSpec {
    /// Intrinsic Euler angles, degrees.
    #[serde(default)]
    pub euler_deg: Option<[f64; 3]>,
    /// Euler sequence (default `"ZYX"`).
    #[serde(default)]
    pub sequence: Option<String>,
    /// `R_BA` row by row.
    #[serde(default)]
    pub dcm: Option<[[f64; 3]; 3]>,
    /// Unit quaternion `[w, x, y, z]`.
    #[serde(default)]
    pub quaternion: Option<[f64; 4]>,
}

/// `hinge`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HingeSpec {
    /// Axis in A (normalised on validation).
    pub axis: [f64; 3],
    /// `"fixed"` (default), `"free"` or `"driven"`.
    #[serde(default)]
    pub kind: Option<String>,
    /// Angle, degrees.
    #[serde(default)]
    pub angle_deg: f64,
    /// Spring, torque per radian in the file's units.
    #[serde(default)]
    pub stiffness: Option<f64>,
    /// Damper, torque per rad/s in the file's units.
    #[serde(default)]
    pub damping: Option<f64>,
    /// Nominal rate of a driven hinge, deg/s.
    #[serde(default)]
    pub rate_deg_s: Option<f64>,
}

/// `modes`: the mode selection of one component.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModesSpec {
    /// Keep modes up to this frequency, Hz.
    #[serde(default)]
    pub max_frequency_hz: Option<f64>,
    /// Also keep modes near these frequencies, Hz.
    #[serde(default)]
    pub keep_near_hz: Vec<f64>,
    /// Relative tolerance of `keep_near_hz`.
    #[serde(default)]
    pub near_tolerance: Option<f64>,
    /// Completeness target: a fraction or `{ translation, rotation }`.
    #[serde(default)]
    pub completeness: Option<toml::Value>,
    /// Explicit mode ids.
    #[serde(default)]
    pub list: Option<Vec<u32>>,
    /// The first N modes.
    #[serde(default)]
    pub count: Option<usize>,
}

/// Where a component's modal data comes from: a file (resolved against the
/// model file's directory), or data already in memory (a Python `ModalData`).
#[derive(Debug, Clone)]
pub enum ModalInput {
    /// `modal = "file"` or `modal = { path = ..., bdf = ..., subcase = ..., units = ... }`.
    File(ModalFile),
    /// Modal data given in memory (used as it is; its own units already SI).
    Memory(Arc<ModalData>),
}

/// `modal = { path = "...", bdf = "...", subcase = N, units = {...} }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModalFile {
    /// The modal file (open format, .op2, .f06, .pch).
    pub path: PathBuf,
    /// The bulk-data deck giving the grids of a results file.
    #[serde(default)]
    pub bdf: Option<PathBuf>,
    /// The NASTRAN subcase.
    #[serde(default)]
    pub subcase: Option<u32>,
    /// The file's units when it does not say.
    #[serde(default)]
    pub units: Option<UnitsSpec>,
}

impl<'de> Deserialize<'de> for ModalInput {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ModalInput;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a path string or { path = \"...\", bdf = \"...\", subcase = N }")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> std::result::Result<ModalInput, E> {
                Ok(ModalInput::File(ModalFile {
                    path: PathBuf::from(s),
                    bdf: None,
                    subcase: None,
                    units: None,
                }))
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                m: A,
            ) -> std::result::Result<ModalInput, A::Error> {
                ModalFile::deserialize(de::value::MapAccessDeserializer::new(m))
                    .map(ModalInput::File)
            }
        }
        d.deserialize_any(V)
    }
}

/// Deserialize a [`ModelSpec`] (or any spec type) from any serde format,
/// an error naming the key path (`appendage[1].hinge.axis`) as an
/// [`Error::Spec`].
pub fn spec_from<'de, T: Deserialize<'de>, D: Deserializer<'de>>(d: D) -> Result<T>
where
    D::Error: std::fmt::Display,
{
    serde_path_to_error::deserialize(d).map_err(|e| {
        let key = key_path(e.path());
        spec_error(key, e.inner().to_string())
    })
}

/// [`spec_from`] for input that is usually valid: `make()` is deserialized
/// first without the key-path bookkeeping (which allocates a string per
/// key it enters, about half the cost for a model.toml), and only when that
/// fails is `make()` called a second time and deserialized again with it, so
/// that the error names its key path. `make` must give the same input both
/// times.
pub fn spec_from_fn<'de, T, D, F>(mut make: F) -> Result<T>
where
    T: Deserialize<'de>,
    D: Deserializer<'de>,
    D::Error: std::fmt::Display,
    F: FnMut() -> D,
{
    match T::deserialize(make()) {
        Ok(t) => Ok(t),
        Err(_) => spec_from(make()),
    }
}

/// The dotted key path of a serde path: `appendage[1].hinge.axis`.
fn key_path(p: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut s = String::new();
    for seg in p.iter() {
        match seg {
            Segment::Seq { index } => s += &format!("[{index}]"),
            Segment::Map { key } => {
                if !s.is_empty() {
                    s.push('.');
                }
                s += key;
            }
            Segment::Enum { .. } | Segment::Unknown => {}
        }
    }
    s
}

/// The [`Error::Spec`] of a serde message at `key`: an unknown key is named
/// with its table (`core.colour`, "in [core]: unknown field `colour`, ...").
fn spec_error(key: String, message: String) -> Error {
    // The first line: the parser's own context (`in `core``) is in the key path.
    let message = message.lines().next().unwrap_or("").trim_end().to_string();
    if let Some(rest) = message.strip_prefix("unknown field `") {
        if let Some(name) = rest.split('`').next() {
            // The path may or may not end with the unknown key itself.
            let table = match key.strip_suffix(name) {
                Some(t) if t.is_empty() || t.ends_with('.') => t.trim_end_matches('.'),
                _ => key.as_str(),
            };
            let (full, table) = if table.is_empty() {
                (name.to_string(), "the top level".to_string())
            } else {
                (format!("{table}.{name}"), format!("[{table}]"))
            };
            return Error::Spec {
                key: full,
                message: format!("in {table}: {message}"),
            };
        }
    }
    Error::Spec { key, message }
}
