//! Parsing and validating model.toml.
#![allow(non_snake_case)]

use std::ops::Range;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use toml::Spanned;

use super::selection::{select_modes, selection_report, ModeCriterion};
use super::spacecraft::*;
use super::toml_ctx::TomlSource;
use crate::error::{Error, Result};
use crate::frame;
use crate::io::{read_modal, ModalSource};
use crate::modal::{check_inertia, GridId, ModalData};
use crate::units::{LengthUnit, MassUnit, UnitSystem};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Doc {
    model: Spanned<ModelSec>,
    core: Spanned<CoreSec>,
    #[serde(default)]
    body: Option<Spanned<BodySec>>,
    #[serde(default)]
    appendage: Vec<Spanned<AppSec>>,
    /// Read by later stages (reduction, linear models, simulation); kept as raw TOML.
    #[serde(default)]
    reduction: Option<Spanned<toml::Table>>,
    #[serde(default)]
    linear: Option<Spanned<toml::Table>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelSec {
    name: String,
    #[serde(default)]
    description: Option<String>,
    #[serde(default)]
    units: Option<Spanned<UnitsSec>>,
    #[serde(default = "yes")]
    hinge_rotation: bool,
    #[serde(default)]
    reference: Option<Spanned<toml::Value>>,
}

fn yes() -> bool {
    true
}

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct UnitsSec {
    #[serde(default)]
    length: Option<Spanned<String>>,
    #[serde(default)]
    mass: Option<Spanned<String>>,
    #[serde(default)]
    wtmass: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CoreSec {
    mass: Spanned<f64>,
    #[serde(default)]
    center_of_mass: Option<Spanned<[f64; 3]>>,
    inertia: Spanned<[[f64; 3]; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BodySec {
    #[serde(default)]
    name: Option<String>,
    modal: Spanned<toml::Value>,
    interface_grid: Spanned<u32>,
    #[serde(default)]
    damping: Option<Spanned<toml::Value>>,
    #[serde(default)]
    modes: Option<Spanned<toml::Value>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AppSec {
    name: Spanned<String>,
    modal: Spanned<toml::Value>,
    clamp_grid: Spanned<u32>,
    attach: Spanned<AttachSec>,
    #[serde(default)]
    orientation: Option<Spanned<OrientSec>>,
    #[serde(default)]
    hinge: Option<Spanned<HingeSec>>,
    #[serde(default)]
    damping: Option<Spanned<toml::Value>>,
    #[serde(default)]
    modes: Option<Spanned<toml::Value>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AttachSec {
    #[serde(default)]
    body_grid: Option<u32>,
    #[serde(default)]
    core: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct OrientSec {
    #[serde(default)]
    euler_deg: Option<[f64; 3]>,
    #[serde(default)]
    sequence: Option<String>,
    #[serde(default)]
    dcm: Option<[[f64; 3]; 3]>,
    #[serde(default)]
    quaternion: Option<[f64; 4]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct HingeSec {
    axis: Spanned<[f64; 3]>,
    #[serde(default = "fixed")]
    kind: Spanned<String>,
    #[serde(default)]
    angle_deg: f64,
    #[serde(default)]
    stiffness: Option<Spanned<f64>>,
    #[serde(default)]
    damping: Option<Spanned<f64>>,
    #[serde(default)]
    rate_deg_s: Option<f64>,
}

fn fixed() -> Spanned<String> {
    Spanned::new(0..0, "fixed".to_string())
}

/// `units` inside an inline `modal = {...}` table (read from a `toml::Value`,
/// which carries no spans).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct UnitsPlain {
    #[serde(default)]
    length: Option<String>,
    #[serde(default)]
    mass: Option<String>,
    #[serde(default)]
    wtmass: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModalTable {
    path: String,
    #[serde(default)]
    bdf: Option<String>,
    #[serde(default)]
    subcase: Option<u32>,
    // A plain table: `Spanned` fields cannot be deserialized from a `toml::Value`.
    #[serde(default)]
    units: Option<toml::Table>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModesSec {
    #[serde(default)]
    max_frequency_hz: Option<f64>,
    #[serde(default)]
    keep_near_hz: Vec<f64>,
    #[serde(default)]
    near_tolerance: Option<f64>,
    #[serde(default)]
    completeness: Option<toml::Value>,
    #[serde(default)]
    list: Option<Vec<u32>>,
    #[serde(default)]
    count: Option<usize>,
}

/// A parsed model.toml with what later stages need: the spacecraft and the
/// raw sections they read (`[reduction]`, `[linear]`).
#[derive(Debug, Clone)]
pub struct ModelDocument {
    /// The file.
    pub path: PathBuf,
    /// The spacecraft it describes (SI).
    pub spacecraft: Spacecraft,
    /// Free-text description (`model.description`).
    pub description: Option<String>,
    /// The `[reduction]` table, if present (read by the reduction module).
    pub reduction: Option<toml::Table>,
    /// The `[linear]` table, if present (read by the linear-model module).
    pub linear: Option<toml::Table>,
}

struct Ctx<'a> {
    src: TomlSource<'a>,
    dir: PathBuf,
    units: UnitSystem,
    /// `[model].units` was given (else `units` is the SI default).
    units_given: bool,
}

impl<'a> std::ops::Deref for Ctx<'a> {
    type Target = TomlSource<'a>;
    fn deref(&self) -> &TomlSource<'a> {
        &self.src
    }
}

/// Read and validate `path`, loading every modal file it names.
pub fn load_model(path: &Path) -> Result<ModelDocument> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_model(&text, path)
}

/// Parse model.toml `text`; relative paths resolve against `path`'s directory.
pub fn parse_model(text: &str, path: &Path) -> Result<ModelDocument> {
    let src = TomlSource::new(path, text);
    let doc: Doc = toml::from_str(text).map_err(|e| src.parse_error(&e))?;
    let mut ctx = Ctx {
        src,
        dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
        units: UnitSystem::SI,
        units_given: false,
    };
    let model = doc.model.get_ref();
    if let Some(u) = &model.units {
        ctx.units = units_of(&ctx, u.get_ref(), "model.units")?;
        ctx.units_given = true;
    }
    let fl = ctx.units.length_factor();
    let fm = ctx.units.mass_factor();

    // core
    let core_sec = doc.core.get_ref();
    let mass = *core_sec.mass.get_ref();
    if !(mass.is_finite() && mass > 0.0) {
        return Err(ctx.err(
            "core.mass",
            &core_sec.mass.span(),
            format!("is {mass}, expected a finite mass > 0"),
        ));
    }
    let c = core_sec
        .center_of_mass
        .as_ref()
        .map(|s| *s.get_ref())
        .unwrap_or([0.0; 3]);
    if let Some(s) = &core_sec.center_of_mass {
        finite(&ctx, "core.center_of_mass", &s.span(), &c)?;
    }
    let I = mat3(core_sec.inertia.get_ref());
    check_inertia(&I, false).map_err(|m| {
        ctx.err(
            "core.inertia",
            &core_sec.inertia.span(),
            format!("the inertia {m}"),
        )
    })?;
    let core = RigidCore {
        mass: mass * fm,
        center_of_mass: Vector3::from(c) * fl,
        inertia: I * fm * fl * fl,
    };

    // reference
    let reference = match &model.reference {
        None => Reference::CenterOfMass,
        Some(s) => match s.get_ref() {
            toml::Value::String(v) if v == "center_of_mass" => Reference::CenterOfMass,
            toml::Value::String(v) if v == "origin" => Reference::Point(Vector3::zeros()),
            toml::Value::Array(a) if a.len() == 3 => {
                let mut p = [0.0; 3];
                for (i, x) in a.iter().enumerate() {
                    p[i] = num(x).ok_or_else(|| {
                        ctx.err("model.reference", &s.span(), "expected three numbers")
                    })?;
                }
                Reference::Point(Vector3::from(p) * fl)
            }
            _ => {
                return Err(ctx.err(
                    "model.reference",
                    &s.span(),
                    "expected \"center_of_mass\", \"origin\" or a point [x, y, z] in B",
                ))
            }
        },
    };

    // body
    let body = match &doc.body {
        None => None,
        Some(bs) => {
            let b = bs.get_ref();
            let data = load_component(&ctx, "body.modal", &b.modal, b.modes.is_some())?;
            let interface = GridId(*b.interface_grid.get_ref());
            let Some(ji) = data.node_index(interface) else {
                return Err(ctx.err(
                    "body.interface_grid",
                    &b.interface_grid.span(),
                    format!("grid {interface} is not in the body model {}", data.origin),
                ));
            };
            check_clamped(
                &ctx,
                &data,
                ji,
                "body.interface_grid",
                &b.interface_grid.span(),
            )?;
            let crit = criterion(&ctx, "body.modes", b.modes.as_ref())?;
            let reference_pt = data.positions[ji];
            let file_ids = data.mode_ids.clone();
            let (data, selection) = apply_selection(
                &ctx,
                "body.modes",
                b.modes.as_ref(),
                data,
                &crit,
                &reference_pt,
            )?;
            let damping = damping_of(&ctx, "body.damping", b.damping.as_ref(), &data, &file_ids)?;
            Some(FlexBody {
                name: b.name.clone().unwrap_or_else(|| "body".into()),
                data,
                interface,
                damping,
                selection,
            })
        }
    };

    // appendages
    let mut appendages = Vec::new();
    for (i, asp) in doc.appendage.iter().enumerate() {
        let a = asp.get_ref();
        let key = |k: &str| format!("appendage[{i}].{k}");
        let name = a.name.get_ref().clone();
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_alphanumeric() || c == '_' || c == '-')
        {
            return Err(ctx.err(
                key("name"),
                &a.name.span(),
                format!("`{name}`: use letters, digits, `_` or `-`"),
            ));
        }
        if appendages.iter().any(|x: &Appendage| x.name == name) {
            return Err(ctx.err(
                key("name"),
                &a.name.span(),
                format!("`{name}` is used by two appendages"),
            ));
        }
        let data = load_component(&ctx, &key("modal"), &a.modal, a.modes.is_some())?;
        let clamp = GridId(*a.clamp_grid.get_ref());
        let Some(jc) = data.node_index(clamp) else {
            return Err(ctx.err(
                key("clamp_grid"),
                &a.clamp_grid.span(),
                format!("grid {clamp} is not in {}", data.origin),
            ));
        };
        check_clamped(&ctx, &data, jc, &key("clamp_grid"), &a.clamp_grid.span())?;
        let at = a.attach.get_ref();
        let mount = match (at.body_grid, at.core) {
            (Some(g), None) => {
                let Some(b) = &body else {
                    return Err(ctx.err(
                        key("attach.body_grid"),
                        &a.attach.span(),
                        "attaches to a body grid but the model has no [body]",
                    ));
                };
                if b.data.node_index(GridId(g)).is_none() {
                    return Err(ctx.err(
                        key("attach.body_grid"),
                        &a.attach.span(),
                        format!("grid {g} is not in the body model {}", b.data.origin),
                    ));
                }
                Mount::BodyGrid(GridId(g))
            }
            (None, Some(p)) => {
                finite(&ctx, &key("attach.core"), &a.attach.span(), &p)?;
                Mount::Core(Vector3::from(p) * fl)
            }
            _ => {
                return Err(ctx.err(
                    key("attach"),
                    &a.attach.span(),
                    "give exactly one of `body_grid = N` or `core = [x, y, z]`",
                ))
            }
        };
        let R_BA0 = match &a.orientation {
            None => Matrix3::identity(),
            Some(o) => orientation(&ctx, &key("orientation"), o)?,
        };
        let hinge = match &a.hinge {
            None => Hinge::locked(),
            Some(h) => hinge_of(&ctx, &key("hinge"), h)?,
        };
        let crit = criterion(&ctx, &key("modes"), a.modes.as_ref())?;
        let ref_pt = data.positions[jc];
        let file_ids = data.mode_ids.clone();
        let (data, selection) =
            apply_selection(&ctx, &key("modes"), a.modes.as_ref(), data, &crit, &ref_pt)?;
        let damping = damping_of(&ctx, &key("damping"), a.damping.as_ref(), &data, &file_ids)?;
        appendages.push(Appendage {
            name,
            data,
            clamp,
            mount,
            R_BA0,
            hinge,
            damping,
            selection,
        });
    }
    let _ = &mut ctx;
    Ok(ModelDocument {
        path: path.to_path_buf(),
        spacecraft: Spacecraft {
            name: model.name.clone(),
            hinge_rotation: model.hinge_rotation,
            reference,
            core,
            body,
            appendages,
        },
        description: model.description.clone(),
        reduction: doc.reduction.map(|s| s.into_inner()),
        linear: doc.linear.map(|s| s.into_inner()),
    })
}

fn num(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn mat3(a: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|r, c| a[r][c])
}

fn finite(ctx: &Ctx, key: &str, span: &Range<usize>, v: &[f64]) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ctx.err(key, span, "has a non-finite value"))
    }
}

fn units_of(ctx: &Ctx, u: &UnitsSec, key: &str) -> Result<UnitSystem> {
    let mut out = UnitSystem::SI;
    if let Some(l) = &u.length {
        out.length = l
            .get_ref()
            .parse::<LengthUnit>()
            .map_err(|m| ctx.err(format!("{key}.length"), &l.span(), m))?;
    }
    if let Some(m) = &u.mass {
        out.mass = m
            .get_ref()
            .parse::<MassUnit>()
            .map_err(|e| ctx.err(format!("{key}.mass"), &m.span(), e))?;
    }
    if let Some(w) = u.wtmass {
        if !(w.is_finite() && w > 0.0) {
            return Err(ctx.err(
                format!("{key}.wtmass"),
                &(0..0),
                format!("is {w}, expected > 0"),
            ));
        }
        out.wtmass = w;
    }
    Ok(out)
}

/// `modes_selected`: the component has a `modes = {...}` criterion, so a
/// NASTRAN file's eigenvalue rows without eigenvectors are noted, not an error.
fn load_component(
    ctx: &Ctx,
    key: &str,
    v: &Spanned<toml::Value>,
    modes_selected: bool,
) -> Result<ModalData> {
    let span = v.span();
    let mut src = match v.get_ref() {
        toml::Value::String(p) => ModalSource {
            path: ctx.dir.join(p),
            default_units: ctx.units_given.then_some(ctx.units),
            ..Default::default()
        },
        toml::Value::Table(t) => {
            let mt: ModalTable = t
                .clone()
                .try_into()
                .map_err(|e: toml::de::Error| ctx.err(key, &span, e.message().to_string()))?;
            ModalSource {
                path: ctx.dir.join(&mt.path),
                bdf: mt.bdf.map(|b| ctx.dir.join(b)),
                subcase: mt.subcase,
                units: match &mt.units {
                    Some(t) => {
                        let u: UnitsPlain = toml::Value::Table(t.clone()).try_into().map_err(
                            |e: toml::de::Error| {
                                ctx.err(format!("{key}.units"), &span, e.message().to_string())
                            },
                        )?;
                        let u = UnitsSec {
                            length: u.length.map(|l| Spanned::new(span.clone(), l)),
                            mass: u.mass.map(|m| Spanned::new(span.clone(), m)),
                            wtmass: u.wtmass,
                        };
                        Some(units_of(ctx, &u, &format!("{key}.units"))?)
                    }
                    None => None,
                },
                default_units: ctx.units_given.then_some(ctx.units),
                ..Default::default()
            }
        }
        _ => {
            return Err(ctx.err(
                key,
                &span,
                "expected a path string or { path = \"...\", bdf = \"...\", subcase = N }",
            ))
        }
    };
    if !src.path.exists() {
        return Err(ctx.err(
            key,
            &span,
            format!("file {} does not exist", src.path.display()),
        ));
    }
    src.partial_modes = modes_selected;
    read_modal(&src)
}

fn check_clamped(
    ctx: &Ctx,
    data: &ModalData,
    j: usize,
    key: &str,
    span: &Range<usize>,
) -> Result<()> {
    let g = data.node_ids[j];
    if !data.clamped.is_empty() && !data.clamped.contains(&g) {
        return Err(ctx.err(
            key,
            span,
            format!(
                "grid {g} is not among the clamped nodes {:?} of {}: the modes must be fixed-interface modes clamped there",
                data.clamped.iter().map(|c| c.0).collect::<Vec<_>>(),
                data.origin
            ),
        ));
    }
    if let Some(s) = &data.shapes {
        let max = s.as_slice().iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for k in 0..s.n_modes() {
            let v = s.at(k, j);
            let here = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if here > 1e-6 * max {
                return Err(ctx.err(
                    key,
                    span,
                    format!(
                        "grid {g} moves in mode {} ({here:.3e} vs {max:.3e} elsewhere): the modes must be clamped at this grid",
                        k + 1
                    ),
                ));
            }
        }
    }
    Ok(())
}

fn criterion(ctx: &Ctx, key: &str, v: Option<&Spanned<toml::Value>>) -> Result<ModeCriterion> {
    let Some(v) = v else {
        return Ok(ModeCriterion::default());
    };
    let span = v.span();
    let ms: ModesSec = v
        .get_ref()
        .clone()
        .try_into()
        .map_err(|e: toml::de::Error| ctx.err(key, &span, e.message().to_string()))?;
    let completeness = match &ms.completeness {
        None => None,
        Some(c) => {
            let frac_ok = |x: f64| x > 0.0 && x <= 1.0;
            let (t, r) = match c {
                toml::Value::Float(_) | toml::Value::Integer(_) => {
                    let x = num(c).unwrap_or(0.0);
                    (x, x)
                }
                toml::Value::Table(t) => {
                    for k in t.keys() {
                        if k != "translation" && k != "rotation" {
                            return Err(ctx.err(
                                format!("{key}.completeness.{k}"),
                                &span,
                                "unknown key; expected `translation` and `rotation`",
                            ));
                        }
                    }
                    let g = |k: &str| -> Result<f64> {
                        match t.get(k) {
                            None => Ok(0.0),
                            Some(v) => num(v).ok_or_else(|| {
                                ctx.err(
                                    format!("{key}.completeness.{k}"),
                                    &span,
                                    "expected a fraction in (0, 1]",
                                )
                            }),
                        }
                    };
                    (g("translation")?, g("rotation")?)
                }
                _ => {
                    return Err(ctx.err(
                        format!("{key}.completeness"),
                        &span,
                        "expected a fraction or { translation = .., rotation = .. }",
                    ))
                }
            };
            if !(frac_ok(t) || t == 0.0) || !(frac_ok(r) || r == 0.0) {
                return Err(ctx.err(
                    format!("{key}.completeness"),
                    &span,
                    format!("fractions must be in (0, 1], got translation {t}, rotation {r}"),
                ));
            }
            Some((t, r))
        }
    };
    if let Some(f) = ms.max_frequency_hz {
        if !(f.is_finite() && f > 0.0) {
            return Err(ctx.err(
                format!("{key}.max_frequency_hz"),
                &span,
                format!("is {f}, expected > 0 Hz"),
            ));
        }
    }
    if let Some(f) = ms
        .keep_near_hz
        .iter()
        .find(|f| !(f.is_finite() && **f > 0.0))
    {
        return Err(ctx.err(
            format!("{key}.keep_near_hz"),
            &span,
            format!("contains {f}, expected frequencies > 0 Hz"),
        ));
    }
    if let Some(t) = ms.near_tolerance {
        if !(t.is_finite() && t > 0.0) {
            return Err(ctx.err(
                format!("{key}.near_tolerance"),
                &span,
                format!("is {t}, expected > 0"),
            ));
        }
    }
    Ok(ModeCriterion {
        max_frequency_hz: ms.max_frequency_hz,
        keep_near_hz: ms.keep_near_hz,
        near_tolerance: ms.near_tolerance,
        completeness,
        list: ms.list,
        count: ms.count,
    })
}

fn apply_selection(
    ctx: &Ctx,
    key: &str,
    v: Option<&Spanned<toml::Value>>,
    data: ModalData,
    crit: &ModeCriterion,
    reference: &Vector3<f64>,
) -> Result<(ModalData, ModeSelection)> {
    let span = v.map(|s| s.span()).unwrap_or(0..0);
    let kept = select_modes(&data, crit, reference).map_err(|m| ctx.err(key, &span, m))?;
    let report = selection_report(&data, &kept, crit, reference);
    if kept.len() == data.n_modes() {
        return Ok((data, report));
    }
    Ok((data.select_modes(&kept), report))
}

fn damping_of(
    ctx: &Ctx,
    key: &str,
    v: Option<&Spanned<toml::Value>>,
    data: &ModalData,
    file_mode_ids: &[u32],
) -> Result<Vec<f64>> {
    let n = data.n_modes();
    let out = match v {
        None => data.damping.clone().unwrap_or_else(|| vec![0.0; n]),
        Some(s) => {
            let span = s.span();
            match s.get_ref() {
                toml::Value::Array(a) => {
                    // one value per kept mode, or one per mode of the file
                    let vals = a
                        .iter()
                        .map(|x| num(x).ok_or_else(|| ctx.err(key, &span, "expected numbers")))
                        .collect::<Result<Vec<_>>>()?;
                    if vals.len() == n {
                        vals
                    } else if vals.len() == file_mode_ids.len() {
                        data.mode_ids
                            .iter()
                            .map(|id| {
                                let k = file_mode_ids.iter().position(|x| x == id).unwrap_or(0);
                                vals[k]
                            })
                            .collect()
                    } else {
                        return Err(ctx.err(
                            key,
                            &span,
                            format!(
                                "has {} values for the {n} kept modes (or the {} modes of the file)",
                                vals.len(),
                                file_mode_ids.len()
                            ),
                        ));
                    }
                }
                x => vec![
                    num(x).ok_or_else(|| ctx.err(
                        key,
                        &span,
                        "expected a damping ratio or a per-mode list"
                    ))?;
                    n
                ],
            }
        }
    };
    let span = v.map(|s| s.span()).unwrap_or(0..0);
    for z in &out {
        if !(z.is_finite() && *z >= 0.0 && *z < 1.0) {
            return Err(ctx.err(key, &span, format!("damping ratio {z} must be in [0, 1)")));
        }
    }
    Ok(out)
}

fn orientation(ctx: &Ctx, key: &str, o: &Spanned<OrientSec>) -> Result<Matrix3<f64>> {
    let span = o.span();
    let os = o.get_ref();
    let given = [
        os.euler_deg.is_some(),
        os.dcm.is_some(),
        os.quaternion.is_some(),
    ]
    .iter()
    .filter(|x| **x)
    .count();
    if given != 1 {
        return Err(ctx.err(
            key,
            &span,
            "give exactly one of `euler_deg` (+ `sequence`), `dcm` or `quaternion`",
        ));
    }
    if os.sequence.is_some() && os.euler_deg.is_none() {
        return Err(ctx.err(
            format!("{key}.sequence"),
            &span,
            "`sequence` goes with `euler_deg`",
        ));
    }
    if let Some(e) = os.euler_deg {
        finite(ctx, &format!("{key}.euler_deg"), &span, &e)?;
        let seq = os.sequence.clone().unwrap_or_else(|| "ZYX".into());
        return frame::euler_intrinsic(
            &seq,
            [e[0].to_radians(), e[1].to_radians(), e[2].to_radians()],
        )
        .map_err(|m| ctx.err(format!("{key}.sequence"), &span, m));
    }
    if let Some(d) = os.dcm {
        let R = mat3(&d);
        frame::check_rotation(&R, 1e-6).map_err(|m| ctx.err(format!("{key}.dcm"), &span, m))?;
        return Ok(frame::orthonormalize(&R));
    }
    let q = os.quaternion.unwrap_or([1.0, 0.0, 0.0, 0.0]);
    frame::quaternion_to_dcm(q).map_err(|m| ctx.err(format!("{key}.quaternion"), &span, m))
}

fn hinge_of(ctx: &Ctx, key: &str, h: &Spanned<HingeSec>) -> Result<Hinge> {
    let hs = h.get_ref();
    let axis = Vector3::from(*hs.axis.get_ref());
    let n = axis.norm();
    if !(n.is_finite() && n > 1e-12) {
        return Err(ctx.err(
            format!("{key}.axis"),
            &hs.axis.span(),
            "must be a non-zero vector",
        ));
    }
    let kind = match hs.kind.get_ref().as_str() {
        "fixed" => HingeKind::Fixed,
        "free" => HingeKind::Free,
        "driven" => HingeKind::Driven,
        other => {
            return Err(ctx.err(
                format!("{key}.kind"),
                &hs.kind.span(),
                format!("`{other}`: expected \"fixed\", \"free\" or \"driven\""),
            ))
        }
    };
    let torque = ctx.units.mass_factor() * ctx.units.length_factor().powi(2);
    let get = |v: &Option<Spanned<f64>>, name: &str| -> Result<f64> {
        match v {
            None => Ok(0.0),
            Some(s) => {
                let x = *s.get_ref();
                if kind == HingeKind::Fixed {
                    return Err(ctx.err(
                        format!("{key}.{name}"),
                        &s.span(),
                        "a fixed hinge has no spring or damper (use kind = \"free\")",
                    ));
                }
                if !(x.is_finite() && x >= 0.0) {
                    return Err(ctx.err(
                        format!("{key}.{name}"),
                        &s.span(),
                        format!("is {x}, expected >= 0"),
                    ));
                }
                Ok(x * torque)
            }
        }
    };
    let stiffness = get(&hs.stiffness, "stiffness")?;
    let damping = get(&hs.damping, "damping")?;
    if !hs.angle_deg.is_finite() {
        return Err(ctx.err(format!("{key}.angle_deg"), &h.span(), "must be finite"));
    }
    Ok(Hinge {
        axis: axis / n,
        kind,
        angle: hs.angle_deg.to_radians(),
        stiffness,
        damping,
        rate: hs.rate_deg_s.unwrap_or(0.0).to_radians(),
    })
}
