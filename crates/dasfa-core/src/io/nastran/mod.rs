//! NASTRAN SOL 103 results: f06, punch and op2 readers ([`f06`], [`pch`],
//! [`op2`]), the bulk-data deck ([`bdf`]) and coordinate systems ([`coord`]).
//!
//! Each reader parses into plain data ([`NastranResults`], [`bdf::Deck`]);
//! [`to_modal`] then builds a [`ModalData`]: eigenvectors rotated from each
//! grid's CD frame to basic, positions from CP, modes renormalised to unit
//! generalized mass when the run used NORM=MAX/POINT, PARAM,WTMASS applied to
//! input masses, everything converted to SI. See `docs/nastran.md`.
#![allow(non_snake_case)]

pub mod bdf;
pub mod coord;
pub mod f06;
mod lines;
pub mod num;
pub mod op2;
pub mod pch;
pub mod results;
pub mod summary;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Matrix6, Vector3};

pub use lines::Progress;
pub use results::{
    EigenvalueRow, Eigenvector, Format, GridPointWeight, NastranResults, Op2Matrix,
    ParticipationTable, PointKind, Subcase,
};

use self::bdf::Deck;
use self::coord::Resolver;
use super::ModalSource;
use crate::error::{Error, Result};
use crate::modal::{
    GridId, Invariants, Matrix6xX, ModalData, ModeShapes, Participation, RigidMass,
};
use crate::units::{MassUnit, UnitSystem};

/// The format of `path` by its extension (case-insensitive), if NASTRAN.
pub fn format_of(path: &Path) -> Option<Format> {
    let ext = path.extension()?.to_string_lossy().to_ascii_lowercase();
    match ext.as_str() {
        "f06" => Some(Format::F06),
        "pch" | "punch" => Some(Format::Pch),
        "op2" => Some(Format::Op2),
        _ => None,
    }
}

/// Read a results file of any of the three formats.
pub fn read_results(path: &Path, progress: Option<Progress<'_>>) -> Result<NastranResults> {
    match format_of(path) {
        Some(Format::F06) => f06::read_f06(path, progress),
        Some(Format::Pch) => pch::read_pch(path, progress),
        Some(Format::Op2) => op2::read_op2(path, progress),
        None => Err(Error::parse(
            path,
            "file name",
            "expected a .f06, .pch or .op2 file",
        )),
    }
}

/// The bulk-data deck beside `results`: same stem, extension `.bdf`, `.dat`,
/// `.nas` or `.blk` in any case. `None` when there is none.
pub fn find_bdf(results: &Path) -> Option<PathBuf> {
    let dir = results
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let stem = results.file_stem()?.to_string_lossy().to_ascii_lowercase();
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let s = p
                .file_stem()
                .map(|s| s.to_string_lossy().to_ascii_lowercase());
            let e = p
                .extension()
                .map(|s| s.to_string_lossy().to_ascii_lowercase());
            s.as_deref() == Some(stem.as_str())
                && matches!(e.as_deref(), Some("bdf" | "dat" | "nas" | "blk"))
        })
        .collect();
    found.sort();
    found.into_iter().next()
}

/// The sibling f06 of a pch/op2 (same stem), used for generalized masses.
pub(crate) fn find_sibling_f06(results: &Path) -> Option<PathBuf> {
    let dir = results
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let stem = results.file_stem()?.to_string_lossy().to_ascii_lowercase();
    std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| {
            p != results
                && p.file_stem()
                    .map(|s| s.to_string_lossy().to_ascii_lowercase())
                    .as_deref()
                    == Some(stem.as_str())
                && p.extension()
                    .map(|s| s.to_string_lossy().to_ascii_lowercase())
                    .as_deref()
                    == Some("f06")
        })
}

/// Read NASTRAN results (and their deck) as [`ModalData`], SI.
pub fn read_nastran(src: &ModalSource, progress: Option<Progress<'_>>) -> Result<ModalData> {
    let (res, deck) = load(src, progress)?;
    let mut data = to_modal(&res, deck.as_ref(), src)?;
    drop_incomplete_lumped_masses(&mut data);
    require_invariant_route(&data, &res)?;
    Ok(data)
}

/// The modal invariants need nodal masses (CONM2) or the rigid mass matrix
/// with the participation factors: a [`Error::MissingTable`] naming the
/// request that writes what is missing when neither route is complete.
pub fn require_invariant_route(data: &ModalData, res: &NastranResults) -> Result<()> {
    if data.masses.is_some() || (data.rigid_mass.is_some() && data.participation.is_some()) {
        return Ok(());
    }
    let what = match (data.rigid_mass.is_some(), data.participation.is_some()) {
        (true, false) => "participation factors (the file has the rigid mass matrix but no MEFFMASS output) or CONM2 nodal masses in the bdf",
        (false, true) => "the rigid mass matrix (grid point weight generator) to go with the participation factors, or CONM2 nodal masses in the bdf",
        _ => "nodal masses (CONM2 in the bdf) or the rigid mass matrix with participation factors",
    };
    let request = match res.format {
        Format::Op2 => "MEFFMASS(ALL)=YES with PARAM,POST,-1 (op2 matrices MPFACS, or NX 8 INTMOD, and RBMASSS or OGPWG) and PARAM,GRDPNT,0",
        Format::F06 => "MEFFMASS(PRINT,PARTFAC)=YES (MSC/NX) or MPFACTOR=ALL (MYSTRAN), and PARAM,GRDPNT,0",
        Format::Pch => "MEFFMASS(ALL)=YES and PARAM,GRDPNT,0 with the f06 or op2 (a punch file holds neither table)",
    };
    Err(missing(&res.path, what, request))
}

/// Read the results file and its deck (given, found beside it, or carried in the op2).
pub fn load(
    src: &ModalSource,
    progress: Option<Progress<'_>>,
) -> Result<(NastranResults, Option<Deck>)> {
    let res = read_results(&src.path, progress)?;
    let bdf_path = src.bdf.clone().or_else(|| find_bdf(&src.path));
    let deck = match bdf_path {
        Some(p) => Some(bdf::read_bdf(&p)?),
        None => res.geometry.clone(),
    };
    Ok((res, deck))
}

/// When the CONM2 masses miss part of the GPWG mass (structural mass) and the
/// participation factors are available, the lumped route would be wrong:
/// drop the nodal masses so that the invariants come from GPWG + MEFFMASS.
/// Without participation factors the lumped route is all there is: say
/// loudly that its invariants miss the structural mass.
fn drop_incomplete_lumped_masses(d: &mut ModalData) {
    let (Some(m), Some(rm)) = (&d.masses, &d.rigid_mass) else {
        return;
    };
    let lumped: f64 = m.iter().sum();
    let gp = rm.matrix[(0, 0)];
    if d.participation.is_none() {
        if gp > 0.0 && ((lumped - gp) / gp).abs() > 1e-3 {
            d.notes.push(format!(
                "WARNING: the nodal (CONM2) masses sum to {lumped:.6e} kg but the grid point weight generator gives {gp:.6e} kg: \
                 the structure's own mass is not in the nodal masses, so the invariants (m, s, J, L, H) and the coupling computed \
                 from them are wrong; add MEFFMASS(ALL)=YES (op2: with PARAM,POST,-1) so that dasfa uses GPWG + participation factors"
            ));
        }
        return;
    }
    if gp > 0.0 && ((lumped - gp) / gp).abs() > 1e-3 {
        d.notes.push(format!(
            "the nodal (CONM2) masses sum to {lumped:.6e} kg but the grid point weight generator gives {gp:.6e} kg: \
             nodal masses dropped, invariants from GPWG + participation factors"
        ));
        d.masses = None;
        d.rotary_inertia = None;
    }
}

fn missing(path: &Path, what: &str, request: &str) -> Error {
    Error::MissingTable {
        path: path.to_path_buf(),
        what: what.into(),
        request: request.into(),
    }
}

/// Build [`ModalData`] from parsed results and a deck (or the op2's own geometry).
pub fn to_modal(res: &NastranResults, deck: Option<&Deck>, src: &ModalSource) -> Result<ModalData> {
    let path = &res.path;
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let perr = |loc: &str, m: String| Error::parse(path, loc, m);
    // 1. The subcase.
    let sc = match src.subcase {
        Some(id) => res.subcases.iter().find(|s| s.id == id).ok_or_else(|| {
            let ids: Vec<String> = res.subcases.iter().map(|s| s.id.to_string()).collect();
            perr(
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
    let mut notes: Vec<String> = res.notes.clone();
    // The eigenvalue table may be in another subcase slot (op2 LAMA carries no subcase).
    let mut table: Vec<EigenvalueRow> = if !sc.eigenvalues.is_empty() {
        sc.eigenvalues.clone()
    } else if res.subcases.len() == 1 || res.format == Format::Op2 {
        res.subcases
            .iter()
            .flat_map(|s| s.eigenvalues.iter().copied())
            .collect()
    } else {
        Vec::new()
    };
    // No table in a pch / POST -1 op2: the f06 of the same run (same stem) has it.
    if table.is_empty() && res.format != Format::F06 {
        if let Some(sib) = find_sibling_f06(path) {
            let f = f06::read_f06(&sib, None)?;
            let one = f.subcases.len() == 1;
            table = f
                .subcases
                .iter()
                .filter(|s| s.id == sc.id || one)
                .flat_map(|s| s.eigenvalues.iter().copied())
                .collect();
            if !table.is_empty() {
                notes.push(format!(
                    "frequencies and generalized masses taken from the REAL EIGENVALUES table of {}",
                    sib.display()
                ));
            }
        }
    }
    // 2. Nodes: the grid points of the first mode; every mode must list the same.
    let mut vectors: Vec<&Eigenvector> = sc.vectors.iter().collect();
    vectors.sort_by_key(|v| v.mode);
    for w in vectors.windows(2) {
        if w[0].mode == w[1].mode {
            return Err(perr(
                "eigenvectors",
                format!("mode {} appears twice in subcase {}", w[0].mode, sc.id),
            ));
        }
    }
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
        return Err(perr(
            "eigenvectors",
            "the eigenvectors hold no grid points".into(),
        ));
    }
    let index: HashMap<u32, usize> = node_ids.iter().enumerate().map(|(i, g)| (*g, i)).collect();
    if index.len() != node_ids.len() {
        return Err(perr(
            "eigenvectors",
            format!("mode {}: a grid appears twice", v0.mode),
        ));
    }
    let nn = node_ids.len();
    let n = vectors.len();
    // 3. Geometry.
    let deck = deck.ok_or_else(|| {
        perr(
            "bdf",
            format!(
                "no bulk-data deck: give `bdf = \"...\"` in model.toml or put {}.bdf beside it (grid positions and frames are needed)",
                path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default()
            ),
        )
    })?;
    let deck_name = deck.path.display().to_string();
    let mut resolver = Resolver::new(&deck.coords, &deck.grids);
    let mut positions = Vec::with_capacity(nn);
    let mut axes = Vec::with_capacity(nn);
    let mut any_cd = false;
    for &g in &node_ids {
        if !deck.grids.contains_key(&g) {
            return Err(Error::parse(
                &deck.path,
                format!("grid {g}"),
                format!(
                    "grid {g} of the eigenvectors in {} is not in this deck",
                    path.display()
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
    let in_basic = res.vectors_in_basic || deck.params.get("OUGCORD").is_some_and(|v| v == "BASIC");
    // 4. Shapes, CD -> basic.
    let mut shapes = ModeShapes::zeros(n, nn);
    for (k, v) in vectors.iter().enumerate() {
        let mut seen = 0usize;
        for (p, (id, kind)) in v.ids.iter().zip(&v.kinds).enumerate() {
            if *kind != PointKind::Grid {
                continue;
            }
            let Some(&j) = index.get(id) else {
                return Err(perr(
                    "eigenvectors",
                    format!("mode {}: grid {id} is not in mode {}", v.mode, v0.mode),
                ));
            };
            let x = v.value(p);
            if let Some(i) = x.iter().position(|a| !a.is_finite()) {
                return Err(perr(
                    "eigenvectors",
                    format!(
                        "mode {} grid {id}: component {} is not finite",
                        v.mode,
                        i + 1
                    ),
                ));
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
            return Err(perr(
                "eigenvectors",
                format!(
                    "mode {} has {seen} grid points, mode {} has {nn} (truncated file?)",
                    v.mode, v0.mode
                ),
            ));
        }
    }
    if any_cd && !in_basic {
        notes
            .push("eigenvectors rotated from each grid's displacement (CD) system to basic".into());
    }
    // 5. Frequencies and generalized masses.
    let by_mode: HashMap<u32, &EigenvalueRow> = table.iter().map(|r| (r.mode, r)).collect();
    let mut freqs = Vec::with_capacity(n);
    let mut gms: Vec<Option<f64>> = Vec::with_capacity(n);
    for v in &vectors {
        if let Some(r) = by_mode.get(&v.mode) {
            freqs.push(r.cycles);
            gms.push(Some(r.generalized_mass));
        } else if let Some(l) = v.eigenvalue {
            freqs.push(l.abs().sqrt() / (2.0 * std::f64::consts::PI) * l.signum());
            gms.push(None);
        } else {
            return Err(missing(
                path,
                &format!("the eigenvalue of mode {}", v.mode),
                "a REAL EIGENVALUES table (f06) or LAMA (op2)",
            ));
        }
    }
    let mode_ids: Vec<u32> = vectors.iter().map(|v| v.mode).collect();
    let norm = deck.eig_norm.clone();
    let gm: Vec<f64> = if gms.iter().all(Option::is_some) {
        gms.iter().map(|g| g.unwrap_or(1.0)).collect()
    } else if norm.as_deref().is_none_or(|s| s == "MASS") {
        notes.push(format!(
            "no eigenvalue table: generalized masses taken as 1 (EIGRL/EIGR NORM={} in {deck_name})",
            norm.as_deref().unwrap_or("MASS (default)")
        ));
        vec![1.0; n]
    } else {
        return Err(missing(
            path,
            "generalized masses for the NORM=MAX eigenvectors",
            "a REAL EIGENVALUES table: the .f06 beside it, or LAMA in the op2 (PARAM,POST,-2; MSC PARAM,POST,-1 files lack LAMA)",
        ));
    };
    // 6. Units and WTMASS.
    let units = resolve_units(src, deck, &mut notes)?;
    let wtmass = deck
        .wtmass()
        .or_else(|| res.geometry.as_ref().and_then(Deck::wtmass))
        .or(Some(units.wtmass).filter(|w| *w != 1.0))
        .unwrap_or(1.0);
    // The solver's consistent mass unit. With WTMASS the deck's masses are
    // weights: WTMASS turns them into force * s^2 / length. When the user
    // names the deck's mass unit as pounds (the usual in / lbf / s deck with
    // WTMASS = 1/386.09), those are the input masses, so the solver's unit is
    // lbm / WTMASS (= lbf s^2/in); for any other unit it is the unit named.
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
    // 7. Lumped masses (CONM2), in consistent units.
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
        let J = T * Jc * T.transpose() * wtmass
            + m * (d.dot(&d) * Matrix3::identity() - d * d.transpose());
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
    // 8. Rigid mass (GPWG) and participation, about their reference points.
    let grdpnt = deck.grdpnt().unwrap_or(0);
    let mut point_of = |g: i64, what: &str| -> Result<Vector3<f64>> {
        if g <= 0 {
            return Ok(Vector3::zeros());
        }
        let g = u32::try_from(g).unwrap_or(0);
        if !deck.grids.contains_key(&g) {
            // NASTRAN falls back to the basic origin for a grid that does not exist.
            return Ok(Vector3::zeros());
        }
        resolver
            .position(g)
            .map_err(|e| Error::parse(&deck.path, what, e))
    };
    let rigid_mass = match &res.gpwg {
        Some(g) => {
            let p = point_of(i64::from(g.reference_grid), "GPWG reference point")?;
            if !g.mo.iter().all(|x| x.is_finite()) {
                return Err(perr(
                    "GRID POINT WEIGHT GENERATOR",
                    "non-finite rigid mass matrix".into(),
                ));
            }
            let scale = if g.wtmass_applied { 1.0 } else { wtmass };
            Some(RigidMass {
                reference_point: p,
                matrix: symmetric_mo(&g.mo) * scale,
            })
        }
        None => None,
    };
    let participation = match &sc.participation {
        Some(t) => {
            let refg = t.reference_grid.map_or(grdpnt, i64::from);
            let p = point_of(refg, "participation reference point")?;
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
            let mut F = Matrix6xX::zeros(n);
            for (k, m) in mode_ids.iter().enumerate() {
                let r = rows.get(m).ok_or_else(|| {
                    perr(
                        "MODAL PARTICIPATION FACTORS",
                        format!("no row for mode {m}"),
                    )
                })?;
                // Gamma = phi^T M D / m_gen  ->  phi^T M D in the file's normalisation.
                for a in 0..6 {
                    F[(a, k)] = sign * r[a] * gm[k];
                }
            }
            Some(Participation {
                reference_point: p,
                factors: F,
            })
        }
        None => None,
    };
    // 9. Clamped grids.
    let mut clamped: Vec<GridId> = deck
        .clamped_grids()
        .into_iter()
        .filter(|g| index.contains_key(g))
        .map(GridId)
        .collect();
    if !deck.has_constraints() {
        // No SPC/SPC1/PS: a grid whose rows are zero in every mode is
        // clamped only if it belongs to the structure (connected or carrying
        // mass); an unconnected grid (a CBAR orientation point) is not.
        let by_connection = deck.elements > 0;
        let zero = |j: usize| (0..n).all(|k| shapes.at(k, j).iter().all(|x| *x == 0.0));
        let mut skipped = 0;
        for j in 0..nn {
            if !zero(j) {
                continue;
            }
            let g = node_ids[j];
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
    }
    let mut data = ModalData {
        name: name.clone(),
        origin: format!(
            "NASTRAN {} {} (subcase {}) + {}",
            format_name(res.format),
            path.display(),
            sc.id,
            deck_name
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
    // 10. Renormalise, then SI.
    if gm.iter().any(|g| (g - 1.0).abs() > 1e-6) {
        data.renormalize(&gm)?;
        data.notes.push(format!(
            "eigenvectors renormalised to unit generalized mass (NORM={}; generalized masses {:.4e} .. {:.4e})",
            norm.as_deref().unwrap_or("MAX"),
            gm.iter().cloned().fold(f64::INFINITY, f64::min),
            gm.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        ));
    }
    data.convert_to_si(&consistent);
    Ok(data)
}

/// The deck's units: model.toml `modal.units` (explicit) > the deck's own
/// declaration (Simcenter banner `... LENGTH : mm`, `PARAM,UNITSYS`) >
/// `[model].units` > SI. Explicit units that contradict the deck are an error.
fn resolve_units(src: &ModalSource, deck: &Deck, notes: &mut Vec<String>) -> Result<UnitSystem> {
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
        (Some(u), _) => Ok(u),
        (None, Some(d)) => {
            let wtmass = src.default_units.map_or(1.0, |u| u.wtmass);
            notes.push(format!("deck units {}/{}/s declared in {name}", d.length, d.mass));
            if let Some(m) = src.default_units.filter(|m| (m.length, m.mass) != (d.length, d.mass)) {
                notes.push(format!(
                    "[model].units {}/{} not applied to {name}: the deck declares its own",
                    m.length, m.mass
                ));
            }
            Ok(UnitSystem { wtmass, ..d })
        }
        (None, None) => match src.default_units {
            Some(u) => Ok(u),
            None => {
                notes.push("units not given (model.toml `units = {length, mass}`) nor declared in the deck: taken as m/kg/s".into());
                Ok(UnitSystem::SI)
            }
        },
    }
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

/// One invariant computed two ways, and how far apart they are.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Discrepancy {
    /// `m`, `s`, `J`, `L` or `H`.
    pub quantity: &'static str,
    /// `max |lumped - gpwg| / max(|gpwg|)` over the entries (dimensionless).
    pub relative: f64,
    /// `max |lumped - gpwg|` over the entries, SI.
    pub absolute: f64,
}

/// The invariants from nodal masses + shapes and from GPWG + participation,
/// about `reference_point`, and their discrepancy per quantity.
#[derive(Debug, Clone)]
pub struct InvariantCheck {
    /// From CONM2 masses and the mode shapes.
    pub lumped: Invariants,
    /// From the rigid mass matrix and the participation factors.
    pub consistent: Invariants,
    /// Per quantity `m, s, J, L, H`.
    pub discrepancies: Vec<Discrepancy>,
}

/// Compute both routes when `data` holds what each needs; `None` otherwise.
/// A model whose lumped masses miss structural mass shows up here.
pub fn check_invariants(
    data: &ModalData,
    reference_point: &Vector3<f64>,
) -> Result<Option<InvariantCheck>> {
    if data.masses.is_none()
        || data.shapes.is_none()
        || data.rigid_mass.is_none()
        || data.participation.is_none()
    {
        return Ok(None);
    }
    let a = data.invariants_lumped(reference_point)?;
    let b = data.invariants_from_participation(reference_point)?;
    let d = |q: &'static str, x: &[f64], y: &[f64]| {
        let abs = x
            .iter()
            .zip(y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        let scale = y.iter().map(|v| v.abs()).fold(0.0, f64::max);
        Discrepancy {
            quantity: q,
            relative: if scale > 0.0 { abs / scale } else { abs },
            absolute: abs,
        }
    };
    // Participation signs are per mode arbitrary only up to the shapes' sign,
    // which both routes share: compare directly.
    let discrepancies = vec![
        d("m", &[a.m], &[b.m]),
        d("s", a.s.as_slice(), b.s.as_slice()),
        d("J", a.J.as_slice(), b.J.as_slice()),
        d("L", a.L.as_slice(), b.L.as_slice()),
        d("H", a.H.as_slice(), b.H.as_slice()),
    ];
    Ok(Some(InvariantCheck {
        lumped: a,
        consistent: b,
        discrepancies,
    }))
}

/// Read `src` and compare the two invariant routes about the rigid-mass
/// reference point (keeps the nodal masses even when they are incomplete).
pub fn check_source(src: &ModalSource) -> Result<Option<InvariantCheck>> {
    let (res, deck) = load(src, None)?;
    let data = to_modal(&res, deck.as_ref(), src)?;
    let p = data
        .rigid_mass
        .as_ref()
        .map(|r| r.reference_point)
        .unwrap_or_default();
    check_invariants(&data, &p)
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
