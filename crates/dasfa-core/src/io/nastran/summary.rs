//! What a NASTRAN results file holds, and what is missing for a
//! hybrid-coordinate model (the data behind `dasfa inspect`).

use serde::Serialize;

use super::bdf::Deck;
use super::results::{Format, NastranResults, PointKind};
use super::ModalSource;

/// One subcase in a [`FileSummary`].
#[derive(Debug, Clone, Serialize)]
pub struct SubcaseSummary {
    /// Subcase id.
    pub id: u32,
    /// Modes in the eigenvalue table.
    pub eigenvalue_rows: usize,
    /// Eigenvectors found.
    pub eigenvectors: usize,
    /// Grid points per eigenvector (of the first).
    pub grids: usize,
    /// Scalar and other points per eigenvector.
    pub other_points: usize,
    /// Natural frequencies, Hz, by mode (table, else from the eigenvalues).
    pub frequencies_hz: Vec<f64>,
    /// Generalized masses (file units) when the table gives them.
    pub generalized_masses: Vec<f64>,
    /// Participation factors present.
    pub participation_factors: bool,
}

/// A coordinate system of the deck.
#[derive(Debug, Clone, Serialize)]
pub struct CoordSummary {
    /// CID.
    pub cid: u32,
    /// `CORD2R`, `CORD1C`, ...
    pub card: String,
    /// Grids that use it as CP.
    pub cp_grids: usize,
    /// Grids that use it as CD.
    pub cd_grids: usize,
}

/// Everything `dasfa inspect` shows.
#[derive(Debug, Clone, Serialize)]
pub struct FileSummary {
    /// The results file.
    pub path: String,
    /// f06, pch or op2.
    pub format: Format,
    /// Solver and version, when the file says.
    pub solver: Option<String>,
    /// Run date, when the file says.
    pub date: Option<String>,
    /// Tables / blocks found.
    pub tables: Vec<String>,
    /// Subcases.
    pub subcases: Vec<SubcaseSummary>,
    /// GPWG reference grid and mass (input units), when present.
    pub gpwg: Option<(u32, f64)>,
    /// The deck used for geometry, if any (or `op2 GEOM1/GEOM2`).
    pub deck: Option<String>,
    /// Grids in the deck.
    pub deck_grids: usize,
    /// CONM2/CONM1 cards and their total mass (input units, before WTMASS).
    pub conm2: (usize, f64),
    /// Coordinate systems.
    pub coordinate_systems: Vec<CoordSummary>,
    /// Units: from model.toml, the deck, or unknown.
    pub units: String,
    /// PARAM,WTMASS.
    pub wtmass: Option<f64>,
    /// PARAM,GRDPNT.
    pub grdpnt: Option<i64>,
    /// EIGRL/EIGR normalisation.
    pub normalization: Option<String>,
    /// Vectors in basic (BOUGV1, OPHIG) rather than CD.
    pub vectors_in_basic: bool,
    /// Grids clamped by SPC/SPC1/PS in all six DOFs.
    pub clamped: Vec<u32>,
    /// What a hybrid-coordinate model still needs, each with the NASTRAN request or file that supplies it.
    pub missing: Vec<String>,
    /// Reader remarks.
    pub notes: Vec<String>,
}

/// Summarise `res` with its deck.
pub fn summarize(res: &NastranResults, deck: Option<&Deck>, src: &ModalSource) -> FileSummary {
    let mut missing = Vec::new();
    let subcases: Vec<SubcaseSummary> = res
        .subcases
        .iter()
        .map(|s| {
            let first = s.vectors.first();
            let grids = first.map_or(0, |v| {
                v.kinds.iter().filter(|k| **k == PointKind::Grid).count()
            });
            let other = first.map_or(0, |v| v.kinds.len()) - grids;
            let freqs = if s.eigenvalues.is_empty() {
                s.vectors
                    .iter()
                    .filter_map(|v| {
                        v.eigenvalue
                            .map(|l| l.abs().sqrt() / (2.0 * std::f64::consts::PI))
                    })
                    .collect()
            } else {
                s.eigenvalues.iter().map(|r| r.cycles).collect()
            };
            SubcaseSummary {
                id: s.id,
                eigenvalue_rows: s.eigenvalues.len(),
                eigenvectors: s.vectors.len(),
                grids,
                other_points: other,
                frequencies_hz: freqs,
                generalized_masses: s.eigenvalues.iter().map(|r| r.generalized_mass).collect(),
                participation_factors: s.participation.is_some(),
            }
        })
        .collect();
    let any_vectors = subcases.iter().any(|s| s.eigenvectors > 0);
    if !any_vectors {
        missing.push(match res.format {
            Format::F06 => {
                "eigenvectors: add DISP(PRINT)=ALL (or read the .pch / .op2 of the run)".to_string()
            }
            Format::Pch => "eigenvectors: add DISP(PUNCH)=ALL".to_string(),
            Format::Op2 => {
                "eigenvectors (OUGV1/OUG1): add DISP(PLOT)=ALL and PARAM,POST,-1".to_string()
            }
        });
    }
    let any_table = subcases.iter().any(|s| s.eigenvalue_rows > 0);
    let norm = deck.and_then(|d| d.eig_norm.clone());
    let sibling = res.format != Format::F06 && super::find_sibling_f06(&res.path).is_some();
    if !any_table && !sibling && norm.as_deref().is_some_and(|n| n != "MASS") {
        missing.push(format!(
            "generalized masses for NORM={}: the REAL EIGENVALUES table (the run's .f06) or LAMA (op2 with PARAM,POST,-2)",
            norm.as_deref().unwrap_or("")
        ));
    }
    let mut coordinate_systems = Vec::new();
    let mut clamped = Vec::new();
    let (mut deck_grids, mut conm2) = (0, (0, 0.0));
    let mut units = match (src.units, src.default_units) {
        (Some(u), _) => format!("{u} (model.toml modal.units)"),
        (None, Some(u)) => format!("{u} (model.toml [model].units)"),
        (None, None) => {
            "not stated: give `units = {length = \"mm\", mass = \"t\"}` in model.toml".to_string()
        }
    };
    match deck {
        None => missing.push("grid positions and frames: a bulk-data deck (`bdf = \"run.bdf\"`, or one with the same stem beside the file)".into()),
        Some(d) => {
            deck_grids = d.grids.len();
            conm2 = (d.conm2.len(), d.conm2.iter().map(|c| c.mass).sum());
            let mut cids: Vec<&u32> = d.coords.keys().collect();
            cids.sort();
            for cid in cids {
                let c = &d.coords[cid];
                let card = match c.def {
                    super::coord::CoordDef::Points { .. } => format!("CORD2{}", c.kind.letter()),
                    super::coord::CoordDef::Grids(_) => format!("CORD1{}", c.kind.letter()),
                };
                coordinate_systems.push(CoordSummary {
                    cid: *cid,
                    card,
                    cp_grids: d.grids.values().filter(|g| g.cp == *cid).count(),
                    cd_grids: d.grids.values().filter(|g| g.cd == *cid).count(),
                });
            }
            clamped = d.clamped_grids().into_iter().filter(|g| d.grids.contains_key(g)).collect();
            if src.units.is_none() {
                if let Some(u) = d.units {
                    units = format!("{}/{}/s (stated in the deck)", u.length, u.mass);
                }
            }
            if clamped.is_empty() {
                missing.push("clamped (interface) grids: no SPC/SPC1/PS with 123456 in the deck; without any SPC dasfa takes the grids whose eigenvectors are zero and that an element connects or that carry mass".into());
            }
        }
    }
    let gpwg = res.gpwg.as_ref().map(|g| (g.reference_grid, g.mo[(0, 0)]));
    let part = res.subcases.iter().any(|s| s.participation.is_some());
    if conm2.0 == 0 && !(gpwg.is_some() && part) {
        let mut m = String::from("masses: CONM2 nodal masses in the deck, or");
        if gpwg.is_none() {
            m.push_str(" PARAM,GRDPNT,0 (grid point weight generator)");
        }
        if gpwg.is_none() && !part {
            m.push_str(" and");
        }
        if !part {
            m.push_str(" MEFFMASS(ALL)=YES (participation factors)");
        }
        missing.push(m);
    } else if gpwg.is_none() || !part {
        // lumped route only: note that the consistent route could check it
        if gpwg.is_none() {
            missing.push(
                "(optional) PARAM,GRDPNT,0 for the rigid mass matrix, to check the lumped masses"
                    .into(),
            );
        }
        if !part {
            missing.push("(optional) MEFFMASS(ALL)=YES for participation factors, to check the lumped masses".into());
        }
    }
    FileSummary {
        path: res.path.display().to_string(),
        format: res.format,
        solver: res.solver.clone(),
        date: res.date.clone(),
        tables: res.tables.clone(),
        subcases,
        gpwg,
        deck: deck.map(|d| d.path.display().to_string()),
        deck_grids,
        conm2,
        coordinate_systems,
        units,
        wtmass: deck
            .and_then(Deck::wtmass)
            .or_else(|| res.geometry.as_ref().and_then(Deck::wtmass)),
        grdpnt: deck
            .and_then(Deck::grdpnt)
            .or_else(|| res.geometry.as_ref().and_then(Deck::grdpnt)),
        normalization: norm,
        vectors_in_basic: res.vectors_in_basic,
        clamped,
        missing,
        notes: res.notes.clone(),
    }
}
