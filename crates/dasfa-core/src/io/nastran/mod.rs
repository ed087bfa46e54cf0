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
mod convert;
pub mod coord;
pub mod f06;
mod lines;
pub mod num;
pub mod op2;
pub mod pch;
pub mod results;
pub mod summary;

use std::path::{Path, PathBuf};

pub use convert::{resolve_units, to_modal, UnitsOrigin};
pub use lines::Progress;
pub use results::{
    EigenvalueRow, Eigenvector, Format, GridPointWeight, NastranResults, Op2Matrix,
    ParticipationTable, PointKind, Subcase,
};

use self::bdf::Deck;
use super::ModalSource;
use crate::error::{Error, Result};
pub use crate::modal::{check_invariants, Discrepancy, InvariantCheck};
use crate::modal::{ModalData, PRINT_TOLERANCE};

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
    if !src.raw_shapes {
        orthonormalize(&mut data)?;
    }
    Ok(data)
}

/// Printed shapes (7 digits) are mass-orthonormal only to ~1e-7 .. 1e-6;
/// the assembly takes `Phi^T M Phi = I`. When the nodal masses are the
/// whole mass model (they remain after [`drop_incomplete_lumped_masses`] and
/// give `Phi^T M Phi = I` to [`PRINT_TOLERANCE`]), re-orthonormalise
/// `Phi <- Phi (Phi^T M Phi)^(-1/2)` and say so with the size of the correction.
fn orthonormalize(data: &mut ModalData) -> Result<()> {
    match data.orthonormalize_lumped(PRINT_TOLERANCE)? {
        Some(o) if o.applied && o.deviation_before > 0.0 => data.notes.push(format!(
            "shapes re-orthonormalised against the nodal masses, Phi <- Phi (Phi^T M Phi)^(-1/2): \
             max |Phi^T M Phi - I| was {:.2e} (printed digits), now {:.1e}; shapes changed by up to {:.2e} of their largest value",
            o.deviation_before, o.deviation_after, o.shape_change
        )),
        Some(o) if !o.applied => data.notes.push(format!(
            "shapes not re-orthonormalised: the nodal masses give max |Phi^T M Phi - I| = {:.2e} (over {PRINT_TOLERANCE:e}), \
             so they are not the whole mass matrix the modes were normalised with (structural mass, CG offsets or coupled mass terms)",
            o.deviation_before
        )),
        _ => {}
    }
    Ok(())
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
