//! Validation: a [`ModelSpec`] checked key by key and turned into the
//! [`Spacecraft`] it describes (SI). Format-agnostic: every error is an
//! [`Error::Spec`] naming the key path (`appendage[1].hinge.axis`); the TOML
//! front adds the file and line. The checks that need no modal data run
//! first, then each component's data is resolved ([`super::resolve`]) and
//! checked against its keys (grids, clamping, mode selection, damping).
#![allow(non_snake_case)]

use std::path::Path;
use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};

use super::memo;
use super::resolve::resolve_modal;
use super::selection::{
    all_mode_invariants, select_modes_with, selection_report_with, ModeCriterion,
};
use super::spacecraft::*;
use super::spec::*;
use crate::error::{Error, Result};
use crate::frame;
use crate::modal::{check_inertia, GridId, Invariants, ModalData};
use crate::units::{LengthUnit, MassUnit, UnitSystem};

/// The error for key path `key`.
fn err(key: impl Into<String>, msg: impl Into<String>) -> Error {
    Error::spec(key, msg)
}

/// What validation settles before any modal data is read.
struct Settled {
    /// `[model].units` (SI when not given).
    units: UnitSystem,
    /// `[model].units` was given.
    units_given: bool,
}

impl ModelSpec {
    /// Validate this spec and resolve its components' modal data (files
    /// relative to `base_dir`) into the [`Spacecraft`] it describes.
    /// Errors name the key path ([`Error::Spec`]); errors of the modal files
    /// themselves name those files.
    pub fn to_spacecraft(&self, base_dir: &Path) -> Result<Spacecraft> {
        Ok(self.validate(base_dir)?.0)
    }

    /// [`ModelSpec::to_spacecraft`], with the invariants the mode selection
    /// formed on the way (the kept modes of each component about its
    /// interface / clamp node: what `Assembler::new` would compute again).
    pub(crate) fn validate(&self, base_dir: &Path) -> Result<(Spacecraft, ComponentInvariants)> {
        let mut st = Settled {
            units: UnitSystem::SI,
            units_given: false,
        };
        if let Some(u) = &self.model.units {
            st.units = units_of(u, "model.units")?;
            st.units_given = true;
        }
        let core = core_of(&self.core, &st.units)?;
        let reference = reference_of(self.model.reference.as_ref(), &st.units)?;
        let mut inv = ComponentInvariants::default();
        let body = match &self.body {
            None => None,
            Some(b) => {
                let (body, i) = body_of(b, &st, base_dir)?;
                inv.body = i;
                Some(body)
            }
        };
        let mut appendages: Vec<Appendage> = Vec::new();
        for (i, a) in self.appendage.iter().enumerate() {
            let (app, ai) = appendage_of(i, a, &st, body.as_ref(), base_dir)?;
            inv.appendages.push(ai);
            if appendages.iter().any(|x| x.name == app.name) {
                return Err(err(
                    format!("appendage[{i}].name"),
                    format!("`{}` is used by two appendages", app.name),
                ));
            }
            appendages.push(app);
        }
        let sc = Spacecraft {
            name: self.model.name.clone(),
            hinge_rotation: self.model.hinge_rotation,
            reference,
            core,
            body,
            appendages,
        };
        Ok((sc, inv))
    }
}

/// The invariants of a validated spacecraft's components, as the mode
/// selection formed them: the kept modes of the body about the B origin and
/// of each appendage about its clamp node (`None` where they could not be
/// formed). Handed from validation to the assembler
/// ([`crate::workflow::Study::new`]) so that they are computed once.
#[derive(Debug, Clone, Default)]
pub struct ComponentInvariants {
    /// The body's, about the B origin.
    pub body: Option<Invariants>,
    /// Each appendage's, about its clamp node.
    pub appendages: Vec<Option<Invariants>>,
}

fn core_of(c: &CoreSpec, u: &UnitSystem) -> Result<RigidCore> {
    let (fl, fm) = (u.length_factor(), u.mass_factor());
    let mass = c.mass;
    if !(mass.is_finite() && mass > 0.0) {
        return Err(err(
            "core.mass",
            format!("is {mass}, expected a finite mass > 0"),
        ));
    }
    let cm = c.center_of_mass.unwrap_or([0.0; 3]);
    finite("core.center_of_mass", &cm)?;
    let I = mat3(&c.inertia);
    check_inertia(&I, false).map_err(|m| err("core.inertia", format!("the inertia {m}")))?;
    Ok(RigidCore {
        mass: mass * fm,
        center_of_mass: Vector3::from(cm) * fl,
        inertia: I * fm * fl * fl,
    })
}

fn reference_of(r: Option<&toml::Value>, u: &UnitSystem) -> Result<Reference> {
    let key = "model.reference";
    Ok(match r {
        None => Reference::CenterOfMass,
        Some(toml::Value::String(v)) if v == "center_of_mass" => Reference::CenterOfMass,
        Some(toml::Value::String(v)) if v == "origin" => Reference::Point(Vector3::zeros()),
        Some(toml::Value::Array(a)) if a.len() == 3 => {
            let mut p = [0.0; 3];
            for (i, x) in a.iter().enumerate() {
                p[i] = num(x).ok_or_else(|| err(key, "expected three numbers"))?;
            }
            Reference::Point(Vector3::from(p) * u.length_factor())
        }
        _ => {
            return Err(err(
                key,
                "expected \"center_of_mass\", \"origin\" or a point [x, y, z] in B",
            ))
        }
    })
}

/// The component's modal data: `modal` resolved, its own `units` applied.
/// `modes_selected`: the component has a `modes = {...}` criterion, so a
/// NASTRAN file's eigenvalue rows without eigenvectors are noted, not an error.
fn data_of(
    key: &str,
    modal: Option<&ModalInput>,
    st: &Settled,
    base_dir: &Path,
    modes_selected: bool,
) -> Result<Arc<ModalData>> {
    let Some(m) = modal else {
        let parent = key.trim_end_matches(".modal");
        return Err(err(parent, "missing field `modal`"));
    };
    let file_units = match m {
        ModalInput::File(ModalFile { units: Some(u), .. }) => {
            Some(units_of(u, &format!("{key}.units"))?)
        }
        _ => None,
    };
    resolve_modal(
        key,
        m,
        base_dir,
        file_units,
        st.units_given.then_some(st.units),
        modes_selected,
    )
}

/// The keys body and appendages share, under the key path `prefix`
/// (`body`, `appendage[1]`): where the modal data comes from, the mode
/// selection, the damping and the grid the component is clamped at.
struct FlexKeys<'a> {
    /// The component's key path.
    prefix: &'a str,
    /// `modal`.
    modal: Option<&'a ModalInput>,
    /// `modes`.
    modes: Option<&'a ModesSpec>,
    /// `damping`.
    damping: Option<&'a toml::Value>,
    /// The clamp grid's key (`interface_grid`, `clamp_grid`) and id.
    grid: (&'static str, u32),
    /// How a missing grid's error names the data (`the body model `, or
    /// nothing before the origin).
    in_what: &'static str,
}

/// A component's modal data, resolved, with its clamp grid found among its
/// nodes and checked among the clamped ones.
struct Clamped {
    /// The mode selection criterion.
    crit: ModeCriterion,
    /// The modal data, every mode of the source.
    data: Arc<ModalData>,
    /// The clamp grid.
    grid: GridId,
    /// Its position, m (the component's frame).
    at: Vector3<f64>,
}

/// A component's kept modes: the data, what the selection did, the kept
/// modes' invariants and the damping ratio per kept mode.
struct Selected {
    data: ModalData,
    selection: ModeSelection,
    invariants: Option<Invariants>,
    damping: Vec<f64>,
}

impl FlexKeys<'_> {
    fn key(&self, k: &str) -> String {
        format!("{}.{k}", self.prefix)
    }

    /// The modal data is an in-memory object (not read from a file here).
    fn in_memory(&self) -> bool {
        matches!(self.modal, Some(ModalInput::Memory(_)))
    }

    /// `modes` read, `modal` resolved, the clamp grid checked.
    fn clamped(&self, st: &Settled, base_dir: &Path) -> Result<Clamped> {
        let crit = criterion(&self.key("modes"), self.modes)?;
        let data = data_of(
            &self.key("modal"),
            self.modal,
            st,
            base_dir,
            self.modes.is_some(),
        )?;
        let (grid_key, id) = self.grid;
        let grid = GridId(id);
        let Some(j) = data.node_index(grid) else {
            return Err(err(
                self.key(grid_key),
                format!("grid {grid} is not in {}{}", self.in_what, data.origin),
            ));
        };
        // in-memory data checked once per object (model/memo.rs)
        if !(self.in_memory() && memo::clamped(&data, grid)) {
            check_clamped(&data, j, &self.key(grid_key))?;
            if self.in_memory() {
                memo::remember_clamped(&data, grid);
            }
        }
        let at = data.positions[j];
        Ok(Clamped {
            crit,
            data,
            grid,
            at,
        })
    }

    /// The selection applied (reported about the clamp grid, the kept
    /// modes' invariants about `about`, m) and the damping read.
    fn selected(&self, c: Clamped, about: &Vector3<f64>) -> Result<Selected> {
        let file_ids = c.data.mode_ids.clone();
        let (data, selection, invariants) = apply_selection(
            &self.key("modes"),
            c.data,
            &c.crit,
            &c.at,
            about,
            self.in_memory(),
        )?;
        let damping = damping_of(&self.key("damping"), self.damping, &data, &file_ids)?;
        Ok(Selected {
            data,
            selection,
            invariants,
            damping,
        })
    }
}

fn body_of(b: &BodySpec, st: &Settled, base_dir: &Path) -> Result<(FlexBody, Option<Invariants>)> {
    let keys = FlexKeys {
        prefix: "body",
        modal: b.modal.as_ref(),
        modes: b.modes.as_ref(),
        damping: b.damping.as_ref(),
        grid: ("interface_grid", b.interface_grid),
        in_what: "the body model ",
    };
    let c = keys.clamped(st, base_dir)?;
    let interface = c.grid;
    // the assembler takes the body's invariants about the B origin
    let s = keys.selected(c, &Vector3::zeros())?;
    let body = FlexBody {
        name: b.name.clone().unwrap_or_else(|| "body".into()),
        data: s.data,
        interface,
        damping: s.damping,
        selection: s.selection,
    };
    Ok((body, s.invariants))
}

fn appendage_of(
    i: usize,
    a: &AppendageSpec,
    st: &Settled,
    body: Option<&FlexBody>,
    base_dir: &Path,
) -> Result<(Appendage, Option<Invariants>)> {
    let prefix = format!("appendage[{i}]");
    let key = |k: &str| format!("{prefix}.{k}");
    let name = a.name.clone();
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_alphanumeric() || c == '_' || c == '-')
    {
        return Err(err(
            key("name"),
            format!("`{name}`: use letters, digits, `_` or `-`"),
        ));
    }
    let R_BA0 = match &a.orientation {
        None => Matrix3::identity(),
        Some(o) => orientation(&key("orientation"), o)?,
    };
    let hinge = match &a.hinge {
        None => Hinge::locked(),
        Some(h) => hinge_of(&key("hinge"), h, &st.units)?,
    };
    let keys = FlexKeys {
        prefix: &prefix,
        modal: a.modal.as_ref(),
        modes: a.modes.as_ref(),
        damping: a.damping.as_ref(),
        grid: ("clamp_grid", a.clamp_grid),
        in_what: "",
    };
    let c = keys.clamped(st, base_dir)?;
    let mount = mount_of(&key("attach"), &a.attach, body, &st.units)?;
    let (clamp, at) = (c.grid, c.at);
    let s = keys.selected(c, &at)?;
    let app = Appendage {
        name,
        data: s.data,
        clamp,
        mount,
        R_BA0,
        hinge,
        damping: s.damping,
        selection: s.selection,
    };
    Ok((app, s.invariants))
}

fn mount_of(key: &str, at: &AttachSpec, body: Option<&FlexBody>, u: &UnitSystem) -> Result<Mount> {
    match (at.body_grid, at.core) {
        (Some(g), None) => {
            let Some(b) = body else {
                return Err(err(
                    format!("{key}.body_grid"),
                    "attaches to a body grid but the model has no [body]",
                ));
            };
            if b.data.node_index(GridId(g)).is_none() {
                return Err(err(
                    format!("{key}.body_grid"),
                    format!("grid {g} is not in the body model {}", b.data.origin),
                ));
            }
            Ok(Mount::BodyGrid(GridId(g)))
        }
        (None, Some(p)) => {
            finite(&format!("{key}.core"), &p)?;
            Ok(Mount::Core(Vector3::from(p) * u.length_factor()))
        }
        _ => Err(err(
            key,
            "give exactly one of `body_grid = N` or `core = [x, y, z]`",
        )),
    }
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

fn finite(key: &str, v: &[f64]) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(err(key, "has a non-finite value"))
    }
}

fn units_of(u: &UnitsSpec, key: &str) -> Result<UnitSystem> {
    let mut out = UnitSystem::SI;
    if let Some(l) = &u.length {
        out.length = l
            .parse::<LengthUnit>()
            .map_err(|m| err(format!("{key}.length"), m))?;
    }
    if let Some(m) = &u.mass {
        out.mass = m
            .parse::<MassUnit>()
            .map_err(|e| err(format!("{key}.mass"), e))?;
    }
    if let Some(w) = u.wtmass {
        if !(w.is_finite() && w > 0.0) {
            return Err(err(
                format!("{key}.wtmass"),
                format!("is {w}, expected > 0"),
            ));
        }
        out.wtmass = w;
    }
    Ok(out)
}

fn check_clamped(data: &ModalData, j: usize, key: &str) -> Result<()> {
    let g = data.node_ids[j];
    if !data.clamped.is_empty() && !data.clamped.contains(&g) {
        return Err(err(
            key,
            format!(
                "grid {g} is not among the clamped nodes {:?} of {}: the modes must be fixed-interface modes clamped there",
                data.clamped.iter().map(|c| c.0).collect::<Vec<_>>(),
                data.origin
            ),
        ));
    }
    if let Some(s) = &data.shapes {
        let max = max_abs(s.as_slice());
        for k in 0..s.n_modes() {
            let v = s.at(k, j);
            let here = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if here > 1e-6 * max {
                return Err(err(
                    key,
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

/// The largest `|x|` of `xs` (0 for none; a NaN is skipped), in eight
/// independent lanes so that the pass is not one chain of dependent maxima.
fn max_abs(xs: &[f64]) -> f64 {
    let mut lanes = [0.0f64; 8];
    let mut chunks = xs.chunks_exact(8);
    for c in &mut chunks {
        for (m, x) in lanes.iter_mut().zip(c) {
            let a = x.abs();
            *m = if a > *m { a } else { *m };
        }
    }
    let tail = chunks
        .remainder()
        .iter()
        .fold(0.0f64, |m, x| m.max(x.abs()));
    lanes.iter().fold(tail, |m, x| m.max(*x))
}

fn completeness_of(key: &str, c: &toml::Value) -> Result<(f64, f64)> {
    let frac_ok = |x: f64| x > 0.0 && x <= 1.0;
    let (t, r) = match c {
        toml::Value::Float(_) | toml::Value::Integer(_) => {
            let x = num(c).unwrap_or(0.0);
            (x, x)
        }
        toml::Value::Table(t) => {
            for k in t.keys() {
                if k != "translation" && k != "rotation" {
                    return Err(err(
                        format!("{key}.{k}"),
                        "unknown key; expected `translation` and `rotation`",
                    ));
                }
            }
            let g = |k: &str| -> Result<f64> {
                match t.get(k) {
                    None => Ok(0.0),
                    Some(v) => num(v)
                        .ok_or_else(|| err(format!("{key}.{k}"), "expected a fraction in (0, 1]")),
                }
            };
            (g("translation")?, g("rotation")?)
        }
        _ => {
            return Err(err(
                key,
                "expected a fraction or { translation = .., rotation = .. }",
            ))
        }
    };
    if !(frac_ok(t) || t == 0.0) || !(frac_ok(r) || r == 0.0) {
        return Err(err(
            key,
            format!("fractions must be in (0, 1], got translation {t}, rotation {r}"),
        ));
    }
    Ok((t, r))
}

fn criterion(key: &str, ms: Option<&ModesSpec>) -> Result<ModeCriterion> {
    let Some(ms) = ms else {
        return Ok(ModeCriterion::default());
    };
    let completeness = match &ms.completeness {
        None => None,
        Some(c) => Some(completeness_of(&format!("{key}.completeness"), c)?),
    };
    if let Some(f) = ms.max_frequency_hz {
        if !(f.is_finite() && f > 0.0) {
            return Err(err(
                format!("{key}.max_frequency_hz"),
                format!("is {f}, expected > 0 Hz"),
            ));
        }
    }
    if let Some(f) = ms
        .keep_near_hz
        .iter()
        .find(|f| !(f.is_finite() && **f > 0.0))
    {
        return Err(err(
            format!("{key}.keep_near_hz"),
            format!("contains {f}, expected frequencies > 0 Hz"),
        ));
    }
    if let Some(t) = ms.near_tolerance {
        if !(t.is_finite() && t > 0.0) {
            return Err(err(
                format!("{key}.near_tolerance"),
                format!("is {t}, expected > 0"),
            ));
        }
    }
    Ok(ModeCriterion {
        max_frequency_hz: ms.max_frequency_hz,
        keep_near_hz: ms.keep_near_hz.clone(),
        near_tolerance: ms.near_tolerance,
        completeness,
        list: ms.list.clone(),
        count: ms.count,
    })
}

/// The kept modes of `data` (by `crit`), the selection's report (its
/// completeness about `reference`) and the kept modes' invariants about
/// `at` (one pass over all the modes serves the completeness criterion, the
/// report and the assembler, which wants them about `at`).
fn apply_selection(
    key: &str,
    data: Arc<ModalData>,
    crit: &ModeCriterion,
    reference: &Vector3<f64>,
    at: &Vector3<f64>,
    memory: bool,
) -> Result<(ModalData, ModeSelection, Option<Invariants>)> {
    let remembered = if memory {
        memo::selection(&data, crit, reference, at)
    } else {
        None
    };
    let sel = match remembered {
        Some(s) => s,
        None => {
            let all = all_mode_invariants(&data, at);
            let about_ref = match &all {
                Ok(a) if a.reference_point != *reference => Ok(a.about(reference)),
                _ => all.clone(),
            };
            let kept = select_modes_with(&data, crit, &about_ref).map_err(|m| err(key, m))?;
            let report = selection_report_with(&data, &kept, crit, &about_ref);
            let invariants = all.ok().map(|a| {
                if kept.len() == a.n_modes() {
                    a
                } else {
                    a.select(&kept)
                }
            });
            let s = memo::Selection {
                kept,
                report,
                invariants,
            };
            if memory {
                memo::remember_selection(&data, crit, reference, at, s.clone());
            }
            s
        }
    };
    let memo::Selection {
        kept,
        report,
        invariants,
    } = sel;
    if kept.len() == data.n_modes() {
        return Ok((Arc::unwrap_or_clone(data), report, invariants));
    }
    Ok((data.select_modes(&kept), report, invariants))
}

fn damping_of(
    key: &str,
    v: Option<&toml::Value>,
    data: &ModalData,
    file_mode_ids: &[u32],
) -> Result<Vec<f64>> {
    let n = data.n_modes();
    let out = match v {
        None => data.damping.clone().unwrap_or_else(|| vec![0.0; n]),
        Some(toml::Value::Array(a)) => {
            // one value per kept mode, or one per mode of the file
            let vals = a
                .iter()
                .map(|x| num(x).ok_or_else(|| err(key, "expected numbers")))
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
                return Err(err(
                    key,
                    format!(
                        "has {} values for the {n} kept modes (or the {} modes of the file)",
                        vals.len(),
                        file_mode_ids.len()
                    ),
                ));
            }
        }
        Some(x) => {
            vec![num(x).ok_or_else(|| err(key, "expected a damping ratio or a per-mode list"))?; n]
        }
    };
    for z in &out {
        if !(z.is_finite() && *z >= 0.0 && *z < 1.0) {
            return Err(err(key, format!("damping ratio {z} must be in [0, 1)")));
        }
    }
    Ok(out)
}

fn orientation(key: &str, os: &OrientationSpec) -> Result<Matrix3<f64>> {
    let given = [
        os.euler_deg.is_some(),
        os.dcm.is_some(),
        os.quaternion.is_some(),
    ]
    .iter()
    .filter(|x| **x)
    .count();
    if given != 1 {
        return Err(err(
            key,
            "give exactly one of `euler_deg` (+ `sequence`), `dcm` or `quaternion`",
        ));
    }
    if os.sequence.is_some() && os.euler_deg.is_none() {
        return Err(err(
            format!("{key}.sequence"),
            "`sequence` goes with `euler_deg`",
        ));
    }
    if let Some(e) = os.euler_deg {
        finite(&format!("{key}.euler_deg"), &e)?;
        let seq = os.sequence.clone().unwrap_or_else(|| "ZYX".into());
        return frame::euler_intrinsic(
            &seq,
            [e[0].to_radians(), e[1].to_radians(), e[2].to_radians()],
        )
        .map_err(|m| err(format!("{key}.sequence"), m));
    }
    if let Some(d) = os.dcm {
        let R = mat3(&d);
        frame::check_rotation(&R, 1e-6).map_err(|m| err(format!("{key}.dcm"), m))?;
        return Ok(frame::orthonormalize(&R));
    }
    let q = os.quaternion.unwrap_or([1.0, 0.0, 0.0, 0.0]);
    frame::quaternion_to_dcm(q).map_err(|m| err(format!("{key}.quaternion"), m))
}

fn hinge_of(key: &str, hs: &HingeSpec, u: &UnitSystem) -> Result<Hinge> {
    let axis = Vector3::from(hs.axis);
    let n = axis.norm();
    if !(n.is_finite() && n > 1e-12) {
        return Err(err(format!("{key}.axis"), "must be a non-zero vector"));
    }
    let kind = match hs.kind.as_deref().unwrap_or("fixed") {
        "fixed" => HingeKind::Fixed,
        "free" => HingeKind::Free,
        "driven" => HingeKind::Driven,
        other => {
            return Err(err(
                format!("{key}.kind"),
                format!("`{other}`: expected \"fixed\", \"free\" or \"driven\""),
            ))
        }
    };
    let torque = u.mass_factor() * u.length_factor().powi(2);
    let get = |v: Option<f64>, name: &str| -> Result<f64> {
        match v {
            None => Ok(0.0),
            Some(x) => {
                if kind == HingeKind::Fixed {
                    return Err(err(
                        format!("{key}.{name}"),
                        "a fixed hinge has no spring or damper (use kind = \"free\")",
                    ));
                }
                if !(x.is_finite() && x >= 0.0) {
                    return Err(err(
                        format!("{key}.{name}"),
                        format!("is {x}, expected >= 0"),
                    ));
                }
                Ok(x * torque)
            }
        }
    };
    let stiffness = get(hs.stiffness, "stiffness")?;
    let damping = get(hs.damping, "damping")?;
    if !hs.angle_deg.is_finite() {
        return Err(err(format!("{key}.angle_deg"), "must be finite"));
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
