//! Parsed NASTRAN results + deck -> [`ModalData`], one function per step:
//!
//! 1. [`pick_subcase`]: the subcase the user asked for, else the first with eigenvectors;
//! 2. [`eigenvalue_table`]: its REAL EIGENVALUES / LAMA rows (or the sibling f06's);
//! 3. [`grid_nodes`]: the grid points of the eigenvectors (scalar points skipped);
//! 4. [`geometry`]: grid positions (CP) and displacement axes (CD) from the deck;
//! 5. [`shapes_in_basic`]: eigenvectors rotated from CD to basic;
//! 6. [`frequencies`]: frequencies and generalized masses, most precise source first;
//! 7. [`solver_units`]: units (with where they came from) and PARAM,WTMASS;
//! 8. [`lumped_masses`]: CONM2 masses and inertias about their grids;
//! 9. [`rigid_mass`], [`participation`]: GPWG and participation factors;
//! 10. [`clamped_grids`]: SPC/SPC1/PS, else the all-zero connected grids;
//! 11. [`finish`]: renormalise (NORM=MAX), convert to SI, the units warning.
#![allow(non_snake_case)]

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix3, Matrix6, Vector3};

use super::bdf::Deck;
use super::coord::Resolver;
use super::results::{EigenvalueRow, Eigenvector, Format, NastranResults, PointKind, Subcase};
use super::{f06, find_sibling_f06, missing, ModalSource};
use crate::error::{Error, Result};
use crate::modal::{
    parallel_axis, GridId, Matrix6xX, ModalData, ModeShapes, Participation, RigidMass,
};
use crate::units::{MassUnit, UnitSystem};

/// Where the units of a NASTRAN source came from. NASTRAN files carry no
/// units: only `modal.units` and a deck declaration are statements; the
/// other two are assumptions, and [`to_modal`] says so in a `WARNING` note.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnitsOrigin {
    /// model.toml `modal.units` ([`ModalSource::units`]).
    Explicit,
    /// The deck's own declaration (Simcenter banner, `PARAM,UNITSYS`).
    Deck,
    /// [`ModalSource::default_units`] stated by the caller for this file
    /// ([`ModalSource::default_units_stated`], Python's `units=`).
    Stated,
    /// [`ModalSource::default_units`] as a fallback: model.toml's `[model].units`.
    ModelFallback,
    /// Nothing said anywhere: SI (m / kg) assumed.
    SiFallback,
}

/// Where the frequencies of [`frequencies`] came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum TableSource {
    /// The results file's own table (f06 REAL EIGENVALUES, op2 LAMA).
    Own,
    /// The REAL EIGENVALUES table of the f06 beside a pch / op2.
    SiblingF06,
    /// No table.
    None,
}

/// Build [`ModalData`] from parsed results and a deck (or the op2's own geometry).
pub fn to_modal(res: &NastranResults, deck: Option<&Deck>, src: &ModalSource) -> Result<ModalData> {
    let path = &res.path;
    let sc = pick_subcase(res, src)?;
    let mut notes: Vec<String> = res.notes.clone();
    let (table, table_source) = eigenvalue_table(res, sc, &mut notes)?;
    let vectors = sorted_vectors(res, sc)?;
    check_table_covered(res, sc, &table, &vectors, src, &mut notes)?;
    let (node_ids, index) = grid_nodes(res, &vectors, &mut notes)?;
    let deck = deck.ok_or_else(|| {
        Error::parse(
            path,
            "bdf",
            format!(
                "no bulk-data deck: give `bdf = \"...\"` in model.toml or put {}.bdf beside it (grid positions and frames are needed)",
                path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default()
            ),
        )
    })?;
    let mut resolver = Resolver::new(&deck.coords, &deck.grids);
    let (positions, axes, any_cd) = geometry(res, deck, &mut resolver, &node_ids)?;
    let in_basic = res.vectors_in_basic || deck.params.get("OUGCORD").is_some_and(|v| v == "BASIC");
    let shapes = shapes_in_basic(res, &vectors, &index, &axes, in_basic)?;
    if any_cd && !in_basic {
        notes
            .push("eigenvectors rotated from each grid's displacement (CD) system to basic".into());
    }
    let (freqs, gm) = frequencies(res, deck, &vectors, &table, table_source, &mut notes)?;
    let (units, origin) = resolve_units(src, deck, &mut notes)?;
    let (consistent, wtmass) = solver_units(res, deck, units, &mut notes);
    let (masses, rot, any_mass) =
        lumped_masses(deck, &mut resolver, &index, &positions, wtmass, &mut notes)?;
    let rigid_mass = rigid_mass(res, deck, &mut resolver, wtmass)?;
    let mode_ids: Vec<u32> = vectors.iter().map(|v| v.mode).collect();
    let participation = participation(res, sc, deck, &mut resolver, &mode_ids, &gm)?;
    let clamped = clamped_grids(deck, &node_ids, &index, &shapes, &masses, &mut notes);
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let data = ModalData {
        name,
        origin: format!(
            "NASTRAN {} {} (subcase {}) + {}",
            format_name(res.format),
            path.display(),
            sc.id,
            deck.path.display()
        ),
        node_ids: node_ids.iter().map(|g| GridId(*g)).collect(),
        positions,
        masses: any_mass.then_some(masses),
        rotary_inertia: (any_mass && rot.iter().any(|J| J.abs().max() > 0.0)).then_some(rot),
        clamped,
        mode_ids,
        frequencies_hz: freqs,
        damping: None,
        shapes: Some(shapes),
        rigid_mass,
        participation,
        notes,
    };
    finish(data, res, deck, &gm, &consistent, (units, origin))
}

/// Step 1: the subcase `src.subcase`, else the first with eigenvectors.
fn pick_subcase<'a>(res: &'a NastranResults, src: &ModalSource) -> Result<&'a Subcase> {
    let path = &res.path;
    let sc = match src.subcase {
        Some(id) => res.subcases.iter().find(|s| s.id == id).ok_or_else(|| {
            let ids: Vec<String> = res.subcases.iter().map(|s| s.id.to_string()).collect();
            Error::parse(
                path,
                "subcase",
                format!(
                    "no subcase {id}; the file has subcases [{}]",
                    ids.join(", ")
                ),
            )
        })?,
        None => res
            .subcases
            .iter()
            .find(|s| !s.vectors.is_empty())
            .or(res.subcases.first())
            .ok_or_else(|| missing(path, "eigenvectors", eig_request(res.format)))?,
    };
    if sc.vectors.is_empty() {
        return Err(missing(
            path,
            &format!("eigenvectors in subcase {}", sc.id),
            eig_request(res.format),
        ));
    }
    Ok(sc)
}

/// Step 2: the eigenvalue table of `sc`. It may sit in another subcase slot
/// (op2 LAMA carries no subcase); a pch or MSC `PARAM,POST,-1` op2 has none,
/// and the f06 of the same run (same stem) then gives it.
fn eigenvalue_table(
    res: &NastranResults,
    sc: &Subcase,
    notes: &mut Vec<String>,
) -> Result<(Vec<EigenvalueRow>, TableSource)> {
    let table: Vec<EigenvalueRow> = if !sc.eigenvalues.is_empty() {
        sc.eigenvalues.clone()
    } else if res.subcases.len() == 1 || res.format == Format::Op2 {
        res.subcases
            .iter()
            .flat_map(|s| s.eigenvalues.iter().copied())
            .collect()
    } else {
        Vec::new()
    };
    if !table.is_empty() {
        return Ok((table, TableSource::Own));
    }
    if res.format != Format::F06 {
        if let Some(sib) = find_sibling_f06(&res.path) {
            let f = f06::read_f06(&sib, None)?;
            let one = f.subcases.len() == 1;
            let table: Vec<EigenvalueRow> = f
                .subcases
                .iter()
                .filter(|s| s.id == sc.id || one)
                .flat_map(|s| s.eigenvalues.iter().copied())
                .collect();
            if !table.is_empty() {
                notes.push(format!(
                    "generalized masses taken from the REAL EIGENVALUES table of {}",
                    sib.display()
                ));
                return Ok((table, TableSource::SiblingF06));
            }
        }
    }
    Ok((Vec::new(), TableSource::None))
}

/// The eigenvectors of `sc` by mode number; a mode listed twice is an error.
fn sorted_vectors<'a>(res: &NastranResults, sc: &'a Subcase) -> Result<Vec<&'a Eigenvector>> {
    let mut vectors: Vec<&Eigenvector> = sc.vectors.iter().collect();
    vectors.sort_by_key(|v| v.mode);
    for w in vectors.windows(2) {
        if w[0].mode == w[1].mode {
            return Err(Error::parse(
                &res.path,
                "eigenvectors",
                format!("mode {} appears twice in subcase {}", w[0].mode, sc.id),
            ));
        }
    }
    Ok(vectors)
}

/// Every mode of the eigenvalue table must have its eigenvector: a file cut
/// at a block boundary (a truncated f06) otherwise reads silently with part
/// of its modes. With `src.partial_modes` (the model selects modes) the
/// missing modes are left out with a `WARNING` note.
fn check_table_covered(
    res: &NastranResults,
    sc: &Subcase,
    table: &[EigenvalueRow],
    vectors: &[&Eigenvector],
    src: &ModalSource,
    notes: &mut Vec<String>,
) -> Result<()> {
    let have: std::collections::HashSet<u32> = vectors.iter().map(|v| v.mode).collect();
    let mut lacking: Vec<u32> = table
        .iter()
        .map(|r| r.mode)
        .filter(|m| !have.contains(m))
        .collect();
    lacking.sort_unstable();
    lacking.dedup();
    let Some(first) = lacking.first() else {
        return Ok(());
    };
    let modes = mode_list(&lacking);
    let what = format!(
        "the eigenvalue table of subcase {} lists {} modes but {} of them have no eigenvector (modes {modes}), the first being mode {first}",
        sc.id,
        table.len(),
        lacking.len(),
    );
    if src.partial_modes {
        notes.push(format!(
            "WARNING: {}: {what}: a truncated file? Only the {} modes with eigenvectors are read (model.toml selects modes with `modes = {{...}}`)",
            res.path.display(),
            vectors.len()
        ));
        return Ok(());
    }
    Err(Error::parse(
        &res.path,
        format!("eigenvector of mode {first}"),
        format!(
            "{what}: the file looks truncated (re-run or copy it whole), or the output request covers fewer modes than were extracted; \
             to use only the modes that have eigenvectors, select them in model.toml with `modes = {{ count = {} }}` (or another `modes` criterion)",
            vectors.len()
        ),
    ))
}

/// `23..48` for a contiguous run, else the first ids and a count.
fn mode_list(ids: &[u32]) -> String {
    match (ids.first(), ids.last()) {
        (Some(a), Some(b)) if ids.len() > 1 && (b - a) as usize + 1 == ids.len() => {
            format!("{a}..{b}")
        }
        _ if ids.len() <= 8 => ids
            .iter()
            .map(u32::to_string)
            .collect::<Vec<_>>()
            .join(", "),
        _ => format!(
            "{}, ... ({} in all)",
            ids[..6]
                .iter()
                .map(u32::to_string)
                .collect::<Vec<_>>()
                .join(", "),
            ids.len()
        ),
    }
}

/// Step 3: the grid points of the first mode (the model's nodes) and their
/// index; scalar and other points are skipped with a note.
fn grid_nodes(
    res: &NastranResults,
    vectors: &[&Eigenvector],
    notes: &mut Vec<String>,
) -> Result<(Vec<u32>, HashMap<u32, usize>)> {
    let v0 = vectors[0];
    let mut node_ids: Vec<u32> = Vec::new();
    let mut n_scalar = 0;
    let mut n_other = 0;
    for (id, k) in v0.ids.iter().zip(&v0.kinds) {
        match k {
            PointKind::Grid => node_ids.push(*id),
            PointKind::Scalar => n_scalar += 1,
            PointKind::Other(_) => n_other += 1,
        }
    }
    if n_scalar + n_other > 0 {
        notes.push(format!("{n_scalar} scalar and {n_other} other (extra/modal) points skipped: only grid points enter the model"));
    }
    if node_ids.is_empty() {
        return Err(Error::parse(
            &res.path,
            "eigenvectors",
            "the eigenvectors hold no grid points",
        ));
    }
    let index: HashMap<u32, usize> = node_ids.iter().enumerate().map(|(i, g)| (*g, i)).collect();
    if index.len() != node_ids.len() {
        return Err(Error::parse(
            &res.path,
            "eigenvectors",
            format!("mode {}: a grid appears twice", v0.mode),
        ));
    }
    Ok((node_ids, index))
}

/// Grid positions in basic, the CD axes at each grid, and whether any grid
/// has a CD other than basic.
type Geometry = (Vec<Vector3<f64>>, Vec<Matrix3<f64>>, bool);

/// Step 4: positions in basic (from CP) and the CD axes at each grid; and
/// whether any grid has a CD other than basic.
fn geometry(
    res: &NastranResults,
    deck: &Deck,
    resolver: &mut Resolver<'_>,
    node_ids: &[u32],
) -> Result<Geometry> {
    let mut positions = Vec::with_capacity(node_ids.len());
    let mut axes = Vec::with_capacity(node_ids.len());
    let mut any_cd = false;
    for &g in node_ids {
        if !deck.grids.contains_key(&g) {
            return Err(Error::parse(
                &deck.path,
                format!("grid {g}"),
                format!(
                    "grid {g} of the eigenvectors in {} is not in this deck",
                    res.path.display()
                ),
            ));
        }
        let p = resolver
            .position(g)
            .map_err(|e| Error::parse(&deck.path, format!("grid {g}"), e))?;
        let r = resolver
            .cd_axes(g)
            .map_err(|e| Error::parse(&deck.path, format!("grid {g}"), e))?;
        if deck.grids[&g].cd != 0 {
            any_cd = true;
        }
        positions.push(p);
        axes.push(r);
    }
    Ok((positions, axes, any_cd))
}

/// Step 5: the shapes, rotated from each grid's CD axes to basic unless the
/// vectors are already basic; every mode must list the same grids.
fn shapes_in_basic(
    res: &NastranResults,
    vectors: &[&Eigenvector],
    index: &HashMap<u32, usize>,
    axes: &[Matrix3<f64>],
    in_basic: bool,
) -> Result<ModeShapes> {
    let perr = |m: String| Error::parse(&res.path, "eigenvectors", m);
    let v0 = vectors[0];
    let nn = index.len();
    let mut shapes = ModeShapes::zeros(vectors.len(), nn);
    for (k, v) in vectors.iter().enumerate() {
        let mut seen = 0usize;
        for (p, (id, kind)) in v.ids.iter().zip(&v.kinds).enumerate() {
            if *kind != PointKind::Grid {
                continue;
            }
            let Some(&j) = index.get(id) else {
                return Err(perr(format!(
                    "mode {}: grid {id} is not in mode {}",
                    v.mode, v0.mode
                )));
            };
            let x = v.value(p);
            if let Some(i) = x.iter().position(|a| !a.is_finite()) {
                return Err(perr(format!(
                    "mode {} grid {id}: component {} is not finite",
                    v.mode,
                    i + 1
                )));
            }
            let (t, r) = if in_basic {
                (
                    Vector3::new(x[0], x[1], x[2]),
                    Vector3::new(x[3], x[4], x[5]),
                )
            } else {
                let R = &axes[j];
                (
                    R * Vector3::new(x[0], x[1], x[2]),
                    R * Vector3::new(x[3], x[4], x[5]),
                )
            };
            shapes.set(k, j, [t.x, t.y, t.z, r.x, r.y, r.z]);
            seen += 1;
        }
        if seen != nn {
            return Err(perr(format!(
                "mode {} has {seen} grid points, mode {} has {nn} (truncated file?)",
                v.mode, v0.mode
            )));
        }
    }
    Ok(shapes)
}

/// `f = sqrt(|lambda|) / 2 pi`, with the sign of `lambda`, Hz.
fn hz_of_eigenvalue(l: f64) -> f64 {
    l.abs().sqrt() / (2.0 * std::f64::consts::PI) * l.signum()
}

/// Step 6: frequencies (Hz) and generalized masses (file units) per mode.
/// The most precise source present: the file's own table; for a pch or
/// op2 whose table comes from the f06 beside it (CYCLES printed to 7
/// digits), the eigenvalue carried by each eigenvector (the punch's 8-digit
/// `$EIGENVALUE`, the op2's binary one), with the f06's generalized masses.
fn frequencies(
    res: &NastranResults,
    deck: &Deck,
    vectors: &[&Eigenvector],
    table: &[EigenvalueRow],
    table_source: TableSource,
    notes: &mut Vec<String>,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let path = &res.path;
    let by_mode: HashMap<u32, &EigenvalueRow> = table.iter().map(|r| (r.mode, r)).collect();
    let own =
        table_source == TableSource::SiblingF06 && vectors.iter().all(|v| v.eigenvalue.is_some());
    let mut freqs = Vec::with_capacity(vectors.len());
    let mut gms: Vec<Option<f64>> = Vec::with_capacity(vectors.len());
    let mut worst: f64 = 0.0;
    for v in vectors {
        if let Some(r) = by_mode.get(&v.mode) {
            if own {
                let f = hz_of_eigenvalue(v.eigenvalue.unwrap_or(r.eigenvalue));
                if r.cycles != 0.0 {
                    worst = worst.max(((f.abs() - r.cycles) / r.cycles).abs());
                }
                freqs.push(f);
            } else {
                freqs.push(r.cycles);
            }
            gms.push(Some(r.generalized_mass));
        } else if let Some(l) = v.eigenvalue {
            freqs.push(hz_of_eigenvalue(l));
            gms.push(None);
        } else {
            return Err(missing(
                path,
                &format!("the eigenvalue of mode {}", v.mode),
                "a REAL EIGENVALUES table (f06) or LAMA (op2)",
            ));
        }
    }
    if own {
        let digits = match res.format {
            Format::Pch => "8-digit $EIGENVALUE lines",
            _ => "own eigenvalues",
        };
        notes.push(format!(
            "frequencies from the {digits} of {} (more precise than the 7-digit CYCLES column of the f06 beside it, which they match to {worst:.1e})",
            path.display()
        ));
        if worst > 1e-5 {
            notes.push(format!(
                "WARNING: the frequencies of {} and of the f06 beside it differ by up to {worst:.1e} (relative): the f06 may be of another run, and its generalized masses then wrong",
                path.display()
            ));
        }
    }
    let norm = deck.eig_norm.clone();
    let gm: Vec<f64> = if gms.iter().all(Option::is_some) {
        gms.iter().map(|g| g.unwrap_or(1.0)).collect()
    } else if norm.as_deref().is_none_or(|s| s == "MASS") {
        notes.push(format!(
            "no eigenvalue table: generalized masses taken as 1 (EIGRL/EIGR NORM={} in {})",
            norm.as_deref().unwrap_or("MASS (default)"),
            deck.path.display()
        ));
        vec![1.0; vectors.len()]
    } else {
        return Err(missing(
            path,
            "generalized masses for the NORM=MAX eigenvectors",
            "a REAL EIGENVALUES table: the .f06 beside it, or LAMA in the op2 (PARAM,POST,-2; MSC PARAM,POST,-1 files lack LAMA)",
        ));
    };
    Ok((freqs, gm))
}

/// The deck's units and where they came from: model.toml `modal.units`
/// (explicit) > the deck's own declaration (Simcenter banner `... LENGTH :
/// mm`, `PARAM,UNITSYS`) > `[model].units` > SI. Explicit units that
/// contradict the deck are an error.
pub fn resolve_units(
    src: &ModalSource,
    deck: &Deck,
    notes: &mut Vec<String>,
) -> Result<(UnitSystem, UnitsOrigin)> {
    let name = deck.path.display();
    match (src.units, deck.units) {
        (Some(u), Some(d)) if (u.length, u.mass) != (d.length, d.mass) => Err(Error::parse(
            &deck.path,
            "units",
            format!(
                "model.toml `modal.units` says {}/{} but the deck declares {}/{} (Simcenter banner or PARAM,UNITSYS); \
                 remove `modal.units` or correct it",
                u.length, u.mass, d.length, d.mass
            ),
        )),
        (Some(u), _) => Ok((u, UnitsOrigin::Explicit)),
        (None, Some(d)) => {
            let wtmass = src.default_units.map_or(1.0, |u| u.wtmass);
            notes.push(format!("deck units {}/{}/s declared in {name}", d.length, d.mass));
            if let Some(m) = src.default_units.filter(|m| (m.length, m.mass) != (d.length, d.mass)) {
                notes.push(format!(
                    "[model].units {}/{} not applied to {name}: the deck declares its own",
                    m.length, m.mass
                ));
            }
            Ok((UnitSystem { wtmass, ..d }, UnitsOrigin::Deck))
        }
        (None, None) => match src.default_units {
            Some(u) if src.default_units_stated => Ok((u, UnitsOrigin::Stated)),
            Some(u) => Ok((u, UnitsOrigin::ModelFallback)),
            None => {
                notes.push("units not given (model.toml `units = {length, mass}`) nor declared in the deck: taken as m/kg/s".into());
                Ok((UnitSystem::SI, UnitsOrigin::SiFallback))
            }
        },
    }
}

/// Step 7: the solver's consistent units and the PARAM,WTMASS factor on
/// input masses. With WTMASS the deck's masses are weights: WTMASS turns
/// them into force * s^2 / length. When the user names the deck's mass unit
/// as pounds (the usual in / lbf / s deck with WTMASS = 1/386.09), those are
/// the input masses, so the solver's unit is lbm / WTMASS (= lbf s^2/in);
/// for any other unit it is the unit named.
fn solver_units(
    res: &NastranResults,
    deck: &Deck,
    units: UnitSystem,
    notes: &mut Vec<String>,
) -> (UnitSystem, f64) {
    let wtmass = deck
        .wtmass()
        .or_else(|| res.geometry.as_ref().and_then(Deck::wtmass))
        .or(Some(units.wtmass).filter(|w| *w != 1.0))
        .unwrap_or(1.0);
    let consistent = if units.mass == MassUnit::PoundMass && wtmass != 1.0 {
        notes.push(format!(
            "mass unit lbm with PARAM,WTMASS = {wtmass}: the deck's masses are taken as pounds and the solver's mass unit as lbm/WTMASS = {:.6} kg",
            MassUnit::PoundMass.to_si() / wtmass
        ));
        UnitSystem {
            wtmass: 1.0 / wtmass,
            ..units
        }
    } else {
        UnitSystem {
            wtmass: 1.0,
            ..units
        }
    };
    if wtmass != 1.0 {
        notes.push(format!(
            "PARAM,WTMASS = {wtmass} applied to CONM2 and grid point weight masses"
        ));
    }
    (consistent, wtmass)
}

/// Step 8: CONM2 masses and inertias (consistent units), summed per grid,
/// inertia about the grid; CG offsets shift the inertia (noted).
fn lumped_masses(
    deck: &Deck,
    resolver: &mut Resolver<'_>,
    index: &HashMap<u32, usize>,
    positions: &[Vector3<f64>],
    wtmass: f64,
    notes: &mut Vec<String>,
) -> Result<(Vec<f64>, Vec<Matrix3<f64>>, bool)> {
    let nn = positions.len();
    let mut masses = vec![0.0; nn];
    let mut rot = vec![Matrix3::zeros(); nn];
    let mut any_mass = false;
    let mut offsets = 0;
    let mut outside = 0;
    for c in &deck.conm2 {
        let Some(&j) = index.get(&c.grid) else {
            outside += 1;
            continue;
        };
        let [i11, i21, i22, i31, i32, i33] = c.inertia;
        let Jc = Matrix3::new(i11, -i21, -i31, -i21, i22, -i32, -i31, -i32, i33);
        let (T, d) = match c.cid {
            -1 => (
                Matrix3::identity(),
                Vector3::new(c.offset[0], c.offset[1], c.offset[2]) - positions[j],
            ),
            0 => (
                Matrix3::identity(),
                Vector3::new(c.offset[0], c.offset[1], c.offset[2]),
            ),
            cid => {
                let cid = u32::try_from(cid).map_err(|_| {
                    Error::parse(&deck.path, format!("CONM2 {}", c.eid), format!("CID {cid}"))
                })?;
                let R = resolver
                    .frame(cid)
                    .map(|f| f.axes_at(&positions[j]))
                    .map_err(|e| Error::parse(&deck.path, format!("CONM2 {}", c.eid), e))?;
                (R, R * Vector3::new(c.offset[0], c.offset[1], c.offset[2]))
            }
        };
        let m = c.mass * wtmass;
        let J = T * Jc * T.transpose() * wtmass + parallel_axis(m, &d);
        if d.norm() > 0.0 {
            offsets += 1;
        }
        masses[j] += m;
        rot[j] += J;
        any_mass = true;
    }
    if offsets > 0 {
        notes.push(format!("{offsets} CONM2 with CG offsets: inertia shifted to the grid, the mass-offset coupling is not represented by nodal masses"));
    }
    if outside > 0 {
        notes.push(format!(
            "{outside} CONM2 on grids that are not in the eigenvector output: ignored"
        ));
    }
    if deck.conm1_coupled > 0 {
        notes.push(format!(
            "{} CONM1 with coupling or anisotropic terms: only M11 and the rotational block kept",
            deck.conm1_coupled
        ));
    }
    Ok((masses, rot, any_mass))
}

/// The basic position of reference grid `g` (0, negative or a grid that
/// does not exist: the basic origin, as NASTRAN falls back to it).
fn reference_point(
    deck: &Deck,
    resolver: &mut Resolver<'_>,
    g: i64,
    what: &str,
) -> Result<Vector3<f64>> {
    if g <= 0 {
        return Ok(Vector3::zeros());
    }
    let g = u32::try_from(g).unwrap_or(0);
    if !deck.grids.contains_key(&g) {
        return Ok(Vector3::zeros());
    }
    resolver
        .position(g)
        .map_err(|e| Error::parse(&deck.path, what, e))
}

/// Step 9a: the grid point weight generator's rigid mass matrix about its
/// reference point, WTMASS applied unless the file already did.
fn rigid_mass(
    res: &NastranResults,
    deck: &Deck,
    resolver: &mut Resolver<'_>,
    wtmass: f64,
) -> Result<Option<RigidMass>> {
    let Some(g) = &res.gpwg else {
        return Ok(None);
    };
    let p = reference_point(
        deck,
        resolver,
        i64::from(g.reference_grid),
        "GPWG reference point",
    )?;
    if !g.mo.iter().all(|x| x.is_finite()) {
        return Err(Error::parse(
            &res.path,
            "GRID POINT WEIGHT GENERATOR",
            "non-finite rigid mass matrix",
        ));
    }
    let scale = if g.wtmass_applied { 1.0 } else { wtmass };
    Ok(Some(RigidMass {
        reference_point: p,
        matrix: symmetric_mo(&g.mo) * scale,
    }))
}

/// Step 9b: participation factors `phi^T M D` (file normalisation) about
/// their reference point, one column per mode of `mode_ids`.
fn participation(
    res: &NastranResults,
    sc: &Subcase,
    deck: &Deck,
    resolver: &mut Resolver<'_>,
    mode_ids: &[u32],
    gm: &[f64],
) -> Result<Option<Participation>> {
    let Some(t) = &sc.participation else {
        return Ok(None);
    };
    let grdpnt = deck.grdpnt().unwrap_or(0);
    let refg = t.reference_grid.map_or(grdpnt, i64::from);
    let p = reference_point(deck, resolver, refg, "participation reference point")?;
    let rows: HashMap<u32, [f64; 6]> = t
        .modes
        .iter()
        .copied()
        .zip(t.factors.iter().copied())
        .collect();
    // MYSTRAN prints -phi^T M D / m_gen (checked against the lumped
    // masses of mystran_antenna_boom_mm_t); MSC/NX print +phi^T M D / m_gen.
    let sign = if res.solver.as_deref().is_some_and(|s| s.contains("MYSTRAN")) {
        -1.0
    } else {
        1.0
    };
    let mut F = Matrix6xX::zeros(mode_ids.len());
    for (k, m) in mode_ids.iter().enumerate() {
        let r = rows.get(m).ok_or_else(|| {
            Error::parse(
                &res.path,
                "MODAL PARTICIPATION FACTORS",
                format!("no row for mode {m}"),
            )
        })?;
        // Gamma = phi^T M D / m_gen  ->  phi^T M D in the file's normalisation.
        for a in 0..6 {
            F[(a, k)] = sign * r[a] * gm[k];
        }
    }
    Ok(Some(Participation {
        reference_point: p,
        factors: F,
    }))
}

/// Step 10: grids held in all six DOFs by SPC/SPC1/PS; without any SPC, a
/// grid whose rows are zero in every mode is clamped only if it belongs to
/// the structure (connected or carrying mass); an unconnected grid (a CBAR
/// orientation point) is not.
fn clamped_grids(
    deck: &Deck,
    node_ids: &[u32],
    index: &HashMap<u32, usize>,
    shapes: &ModeShapes,
    masses: &[f64],
    notes: &mut Vec<String>,
) -> Vec<GridId> {
    let mut clamped: Vec<GridId> = deck
        .clamped_grids()
        .into_iter()
        .filter(|g| index.contains_key(g))
        .map(GridId)
        .collect();
    if deck.has_constraints() {
        return clamped;
    }
    let by_connection = deck.elements > 0;
    let n = shapes.n_modes();
    let zero = |j: usize| (0..n).all(|k| shapes.at(k, j).iter().all(|x| *x == 0.0));
    let mut skipped = 0;
    for (j, &g) in node_ids.iter().enumerate() {
        if !zero(j) {
            continue;
        }
        if masses[j] > 0.0 || (by_connection && deck.connected.contains(&g)) {
            clamped.push(GridId(g));
        } else {
            skipped += 1;
        }
    }
    if !clamped.is_empty() || skipped > 0 {
        notes.push(format!(
            "no SPC in the deck: clamped grids are those whose eigenvector rows are zero in every mode and that {}; {skipped} other all-zero grid(s) not clamped",
            if by_connection {
                "an element connects or that carry mass"
            } else {
                "carry mass (element connectivity not read from this deck)"
            }
        ));
    }
    clamped
}

/// Step 11: renormalise to unit generalized mass, convert to SI, and warn
/// when the units were assumed rather than stated.
fn finish(
    mut data: ModalData,
    res: &NastranResults,
    deck: &Deck,
    gm: &[f64],
    consistent: &UnitSystem,
    (units, origin): (UnitSystem, UnitsOrigin),
) -> Result<ModalData> {
    if gm.iter().any(|g| (g - 1.0).abs() > 1e-6) {
        data.renormalize(gm)?;
        data.notes.push(format!(
            "eigenvectors renormalised to unit generalized mass (NORM={}; generalized masses {:.4e} .. {:.4e})",
            deck.eig_norm.as_deref().unwrap_or("MAX"),
            gm.iter().cloned().fold(f64::INFINITY, f64::min),
            gm.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        ));
    }
    data.convert_to_si(consistent);
    if matches!(origin, UnitsOrigin::ModelFallback | UnitsOrigin::SiFallback) {
        let w = units_warning(&data, &res.path, &deck.path, units, origin);
        data.notes.push(w);
    }
    Ok(data)
}

/// The `WARNING` note for units that no file stated: the file, the units
/// assumed, the total mass and size they give (SI), and the key that sets them.
fn units_warning(
    data: &ModalData,
    results: &Path,
    deck: &Path,
    units: UnitSystem,
    origin: UnitsOrigin,
) -> String {
    let mass = match (&data.masses, &data.rigid_mass) {
        (Some(m), _) => format!("{:.4e} kg", m.iter().sum::<f64>()),
        (None, Some(r)) => format!("{:.4e} kg", r.matrix[(0, 0)]),
        (None, None) => "unknown".into(),
    };
    let (mut lo, mut hi) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for p in &data.positions {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let size = if data.positions.is_empty() {
        0.0
    } else {
        (hi - lo).norm()
    };
    let from = match origin {
        UnitsOrigin::ModelFallback => "from model.toml `[model].units`",
        _ => "(SI; no `[model].units` either)",
    };
    let file = results
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    format!(
        "WARNING: {}: NASTRAN files carry no units and neither `modal.units` nor the deck {} declares them: {}/{} assumed {from}, \
         which makes the component's total mass {mass} and its size {size:.4e} m (diagonal of the grids' bounding box); \
         if that is wrong, give the deck's units: `modal = {{ path = \"{file}\", units = {{ length = \"mm\", mass = \"t\" }} }}`",
        results.display(),
        deck.display(),
        units.length,
        units.mass,
    )
}

fn format_name(f: Format) -> &'static str {
    match f {
        Format::F06 => "f06",
        Format::Pch => "punch",
        Format::Op2 => "op2",
    }
}

fn eig_request(f: Format) -> &'static str {
    match f {
        Format::F06 => "DISP(PRINT)=ALL",
        Format::Pch => "DISP(PUNCH)=ALL",
        Format::Op2 => "DISP(PLOT)=ALL with PARAM,POST,-1 (or -2)",
    }
}

/// MO with its lower-left coupling block filled from the upper-right one
/// when the file prints only the latter (MYSTRAN prints zeros there).
fn symmetric_mo(mo: &Matrix6<f64>) -> Matrix6<f64> {
    let mut m = *mo;
    let ll = mo.fixed_view::<3, 3>(3, 0).abs().max();
    let ur = mo.fixed_view::<3, 3>(0, 3).abs().max();
    if ll == 0.0 && ur > 0.0 {
        let t = mo.fixed_view::<3, 3>(0, 3).transpose();
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&t);
    }
    m
}
