//! Perturbations applied in memory to a copy of the base [`Assembler`]: no
//! file is read again and no component invariant is recomputed. A frequency
//! scale `s` changes the component's `Omega` (so `K = Omega^2` and
//! `D = 2 zeta Omega` of its modes), a damping scale its `zeta`; neither
//! touches `m, s, J, L, H` (the modes are mass-normalised, their shapes do
//! not change). Core mass properties enter the assembly directly (the core
//! is rigid: no invariants of its own), hinge springs and dampers are the
//! hinge rows of `K` and `D`.

use nalgebra::Matrix3;

use super::spec::{Apply, Distribution, PerturbSpec, Target};
use crate::assembly::Assembler;
use crate::error::{Error, Result};
use crate::model::Spacecraft;

/// The body or an appendage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Component {
    /// The flexible central body.
    Body,
    /// Appendage `i` (model order).
    Appendage(usize),
}

/// What one parameter changes, resolved to indices.
#[derive(Debug, Clone, PartialEq)]
pub enum Resolved {
    /// `Omega` of the component's modes (`None`: all; `Some(k)`: 0-based index).
    Frequency(Component, Option<usize>),
    /// `zeta` of the component's modes.
    Damping(Component, Option<usize>),
    /// Core mass.
    CoreMass,
    /// Core centre of mass, axis 0..3.
    CoreCenterOfMass(usize),
    /// Core inertia: all (`None`) or the entry `(i, j)` and its mirror.
    CoreInertia(Option<(usize, usize)>),
    /// Hinge spring of appendage `i`.
    HingeStiffness(usize),
    /// Hinge damper of appendage `i`.
    HingeDamping(usize),
}

/// One perturbed parameter of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// Its column name.
    pub name: String,
    /// What it changes.
    pub target: Resolved,
    /// Scale or offset.
    pub apply: Apply,
    /// Its distribution.
    pub dist: Distribution,
}

impl Param {
    /// Resolve `p` (the spec at key `key`, e.g. `sweep.perturb[1]`) on the spacecraft `sc`.
    pub fn resolve(p: &PerturbSpec, key: &str, sc: &Spacecraft) -> Result<Param> {
        let err = |k: &str, m: String| {
            Error::spec(
                if k.is_empty() {
                    key.to_string()
                } else {
                    format!("{key}.{k}")
                },
                m,
            )
        };
        let target = p.target.ok_or_else(|| {
            err(
                "",
                "missing `target`: frequency, damping, core_mass, core_center_of_mass, core_inertia, hinge_stiffness or hinge_damping".into(),
            )
        })?;
        let dist = p.distribution(key)?;
        let names = || {
            let mut n: Vec<&str> = sc.body.iter().map(|b| b.name.as_str()).collect();
            n.extend(sc.appendages.iter().map(|a| a.name.as_str()));
            n
        };
        let component = |need_body_ok: bool| -> Result<Component> {
            let c = p.component.as_deref().ok_or_else(|| {
                err(
                    "",
                    format!(
                        "`{}` needs `component`; the model has {:?}",
                        target.name(),
                        names()
                    ),
                )
            })?;
            if let Some(i) = sc.appendage_index(c) {
                return Ok(Component::Appendage(i));
            }
            match &sc.body {
                Some(b) if b.name == c && need_body_ok => Ok(Component::Body),
                _ => Err(err(
                    "component",
                    format!(
                        "`{c}`: no {} of that name; the model has {:?}",
                        if need_body_ok {
                            "component"
                        } else {
                            "appendage"
                        },
                        if need_body_ok {
                            names()
                        } else {
                            sc.appendages.iter().map(|a| a.name.as_str()).collect()
                        }
                    ),
                )),
            }
        };
        let mode_of = |c: Component| -> Result<Option<usize>> {
            let Some(id) = p.mode else { return Ok(None) };
            let (name, ids) = match c {
                Component::Body => {
                    let b = sc.body.as_ref().expect("resolved body");
                    (&b.name, &b.data.mode_ids)
                }
                Component::Appendage(i) => {
                    (&sc.appendages[i].name, &sc.appendages[i].data.mode_ids)
                }
            };
            ids.iter().position(|m| *m == id).map(Some).ok_or_else(|| {
                err(
                    "mode",
                    format!("`{name}` keeps no mode {id}; its kept modes are {ids:?}"),
                )
            })
        };
        let unused = |keys: &[(&str, bool)]| -> Result<()> {
            for (k, present) in keys {
                if *present {
                    return Err(err(
                        k,
                        format!("is not used by target = \"{}\"", target.name()),
                    ));
                }
            }
            Ok(())
        };
        let apply = p.apply.unwrap_or(Apply::Scale);
        let comp_name = p.component.clone().unwrap_or_default();
        let (resolved, default_name) = match target {
            Target::Frequency | Target::Damping => {
                unused(&[("axis", p.axis.is_some())])?;
                if apply != Apply::Scale {
                    return Err(err(
                        "apply",
                        format!("`{}` is a scale factor: apply = \"scale\"", target.name()),
                    ));
                }
                let c = component(true)?;
                let m = mode_of(c)?;
                let mut n = format!("{}.{comp_name}", target.name());
                if let Some(id) = p.mode {
                    n += &format!(".mode{id}");
                }
                let r = if target == Target::Frequency {
                    Resolved::Frequency(c, m)
                } else {
                    Resolved::Damping(c, m)
                };
                (r, n)
            }
            Target::CoreMass => {
                unused(&[
                    ("component", p.component.is_some()),
                    ("mode", p.mode.is_some()),
                    ("axis", p.axis.is_some()),
                ])?;
                (Resolved::CoreMass, "core_mass".to_string())
            }
            Target::CoreCenterOfMass => {
                unused(&[
                    ("component", p.component.is_some()),
                    ("mode", p.mode.is_some()),
                ])?;
                if apply != Apply::Add {
                    return Err(err(
                        "apply",
                        "the centre of mass takes an offset, m: apply = \"add\"".into(),
                    ));
                }
                let ax = p.axis.as_deref().unwrap_or("");
                let i = ["x", "y", "z"]
                    .iter()
                    .position(|a| *a == ax)
                    .ok_or_else(|| {
                        err(
                            "axis",
                            format!("`{ax}`: expected \"x\", \"y\" or \"z\" (B axes)"),
                        )
                    })?;
                (
                    Resolved::CoreCenterOfMass(i),
                    format!("core_center_of_mass.{ax}"),
                )
            }
            Target::CoreInertia => {
                unused(&[
                    ("component", p.component.is_some()),
                    ("mode", p.mode.is_some()),
                ])?;
                match p.axis.as_deref() {
                    None => {
                        if apply != Apply::Scale {
                            return Err(err(
                                "apply",
                                "the whole inertia is scaled; give `axis` (xx, yy, zz, xy, xz, yz) for an offset".into(),
                            ));
                        }
                        (Resolved::CoreInertia(None), "core_inertia".to_string())
                    }
                    Some(ax) => {
                        let e = match ax {
                            "xx" => (0, 0),
                            "yy" => (1, 1),
                            "zz" => (2, 2),
                            "xy" | "yx" => (0, 1),
                            "xz" | "zx" => (0, 2),
                            "yz" | "zy" => (1, 2),
                            _ => {
                                return Err(err(
                                    "axis",
                                    format!("`{ax}`: expected xx, yy, zz, xy, xz or yz"),
                                ))
                            }
                        };
                        (Resolved::CoreInertia(Some(e)), format!("core_inertia.{ax}"))
                    }
                }
            }
            Target::HingeStiffness | Target::HingeDamping => {
                unused(&[("mode", p.mode.is_some()), ("axis", p.axis.is_some())])?;
                let Component::Appendage(i) = component(false)? else {
                    unreachable!("component(false) gives appendages only")
                };
                let r = if target == Target::HingeStiffness {
                    Resolved::HingeStiffness(i)
                } else {
                    Resolved::HingeDamping(i)
                };
                (r, format!("{}.{comp_name}", target.name()))
            }
        };
        Ok(Param {
            name: p.name.clone().unwrap_or(default_name),
            target: resolved,
            apply,
            dist,
        })
    }

    /// Apply the value `x` to `asm` (a copy of the base assembler).
    pub fn apply(&self, asm: &mut Assembler, x: f64) -> std::result::Result<(), String> {
        let op = |p: f64| match self.apply {
            Apply::Scale => p * x,
            Apply::Add => p + x,
        };
        let sel = |n: usize, m: Option<usize>| -> Vec<usize> {
            match m {
                None => (0..n).collect(),
                Some(k) => vec![k],
            }
        };
        match &self.target {
            Resolved::Frequency(c, m) => {
                if x.is_nan() || x <= 0.0 {
                    return Err(format!(
                        "{} = {x}: a frequency scale must be > 0",
                        self.name
                    ));
                }
                let (inv, data) = match c {
                    Component::Body => (
                        asm.body.as_mut().ok_or("no body")?,
                        &mut asm.spacecraft.body.as_mut().ok_or("no body")?.data,
                    ),
                    Component::Appendage(i) => (
                        &mut asm.appendages[*i],
                        &mut asm.spacecraft.appendages[*i].data,
                    ),
                };
                for k in sel(inv.omega.len(), *m) {
                    inv.omega[k] = op(inv.omega[k]);
                    if let Some(f) = data.frequencies_hz.get_mut(k) {
                        *f = op(*f);
                    }
                }
            }
            Resolved::Damping(c, m) => {
                if x.is_nan() || x < 0.0 {
                    return Err(format!("{} = {x}: a damping scale must be >= 0", self.name));
                }
                let z = match c {
                    Component::Body => &mut asm.spacecraft.body.as_mut().ok_or("no body")?.damping,
                    Component::Appendage(i) => &mut asm.spacecraft.appendages[*i].damping,
                };
                for k in sel(z.len(), *m) {
                    z[k] = op(z[k]);
                }
            }
            Resolved::CoreMass => {
                let core = &mut asm.spacecraft.core;
                core.mass = op(core.mass);
                if !(core.mass > 0.0 && core.mass.is_finite()) {
                    return Err(format!(
                        "{} = {x}: core mass {} kg, expected > 0",
                        self.name, core.mass
                    ));
                }
            }
            Resolved::CoreCenterOfMass(i) => {
                let c = &mut asm.spacecraft.core.center_of_mass;
                c[*i] = op(c[*i]);
            }
            Resolved::CoreInertia(e) => {
                let J = &mut asm.spacecraft.core.inertia;
                match e {
                    None => *J = J.map(op),
                    Some((i, j)) => {
                        J[(*i, *j)] = op(J[(*i, *j)]);
                        J[(*j, *i)] = J[(*i, *j)];
                    }
                }
                check_inertia(J).map_err(|m| format!("{} = {x}: core inertia {m}", self.name))?;
            }
            Resolved::HingeStiffness(i) | Resolved::HingeDamping(i) => {
                let h = &mut asm.spacecraft.appendages[*i].hinge;
                let v = if matches!(self.target, Resolved::HingeStiffness(_)) {
                    &mut h.stiffness
                } else {
                    &mut h.damping
                };
                *v = op(*v);
                if !(*v >= 0.0 && v.is_finite()) {
                    return Err(format!(
                        "{} = {x}: hinge value {v}, expected >= 0",
                        self.name
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The core inertia must stay symmetric positive definite (the core is a
/// rigid body with mass): its smallest eigenvalue > 0.
fn check_inertia(J: &Matrix3<f64>) -> std::result::Result<(), String> {
    let e = J.symmetric_eigenvalues();
    let min = e.min();
    if !(min > 0.0 && e.iter().all(|x| x.is_finite())) {
        return Err(format!(
            "has eigenvalue {min:.6e} kg m^2: not positive definite"
        ));
    }
    Ok(())
}
