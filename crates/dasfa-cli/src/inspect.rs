//! `dasfa inspect`: what a NASTRAN or open-format modal file holds.

use std::path::PathBuf;

use clap::Args;
use dasfa_core::io::nastran::{self, summary::summarize};
use dasfa_core::io::ModalSource;

use crate::CliError;

pub const LONG_ABOUT: &str = "\
Show what a modal results file holds: solver and version, subcases, grids,
modes with frequencies, tables present, units, coordinate systems, and what
is still missing for a hybrid-coordinate model (with the NASTRAN request
that produces it). Reads .f06, .pch and .op2 (any case); the bulk-data deck
is the one with the same stem beside the file unless --bdf is given. Reads
the open modal format (.json, docs/modal-format.md) too: nodes, masses,
modes, the invariant route and its effective-mass completeness.
Warnings the reader raises (a truncated file, units that no file states)
are printed as `WARNING:` lines.

Example:
    dasfa inspect tests/data/nastran/pynastran_satk_nx2022/pn_mwe_s-solution_1.op2
    dasfa inspect tests/data/nastran/cofe_tenbar_msc2013/modes.f06 \\
        --bdf tests/data/nastran/cofe_tenbar_msc2013/Modes.dat --json
    dasfa inspect examples/dasfa1/solar_array.json";

#[derive(Args)]
pub struct InspectArgs {
    /// The results file (.f06, .pch or .op2) or an open-format modal file (.json).
    pub file: PathBuf,
    /// The bulk-data deck (default: same stem beside FILE).
    #[arg(long)]
    pub bdf: Option<PathBuf>,
    /// Print JSON for scripts instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &InspectArgs) -> Result<(), CliError> {
    if nastran::format_of(&args.file).is_none() {
        return open_format(args);
    }
    let src = ModalSource {
        path: args.file.clone(),
        bdf: args.bdf.clone(),
        ..Default::default()
    };
    let bar = crate::progress::bar(false, 0, "reading {bar:40} {percent:>3}% [{eta}]");
    let mut progress = |done: u64, total: u64| {
        bar.set_length(total);
        bar.set_position(done);
    };
    let loaded = nastran::load(&src, Some(&mut progress));
    bar.finish_and_clear();
    let (res, deck) = loaded?;
    let s = summarize(&res, deck.as_ref(), &src);
    // What building a model from the file would say (its WARNING notes, or
    // why it cannot), and the invariant cross-check when both routes exist.
    let modal = nastran::to_modal(&res, deck.as_ref(), &src);
    let warnings: Vec<String> = match &modal {
        Ok(d) => d
            .notes
            .iter()
            .filter(|n| n.starts_with("WARNING"))
            .cloned()
            .collect(),
        Err(e) => vec![format!(
            "WARNING: no model can be built from this file: {e}"
        )],
    };
    let check = modal.as_ref().ok().and_then(|d| {
        let p = d
            .rigid_mass
            .as_ref()
            .map(|r| r.reference_point)
            .unwrap_or_default();
        nastran::check_invariants(d, &p).ok().flatten()
    });
    if args.json {
        let mut v = serde_json::to_value(&s)
            .map_err(|e| CliError(dasfa_core::Error::invalid("inspect", e.to_string())))?;
        if let Some(o) = v.as_object_mut() {
            if let Some(c) = &check {
                o.insert(
                    "invariant_discrepancy".into(),
                    serde_json::to_value(&c.discrepancies).unwrap_or_default(),
                );
            }
            o.insert("warnings".into(), serde_json::json!(warnings));
        }
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        return Ok(());
    }
    println!("{} ({:?})", s.path, s.format);
    println!("  solver: {}", s.solver.as_deref().unwrap_or("unknown"));
    if let Some(d) = &s.date {
        println!("  date: {d}");
    }
    println!("  tables: {}", s.tables.join(", "));
    for sc in &s.subcases {
        println!(
            "  subcase {}: {} eigenvalue rows, {} eigenvectors, {} grids{}{}",
            sc.id,
            sc.eigenvalue_rows,
            sc.eigenvectors,
            sc.grids,
            if sc.other_points > 0 {
                format!(" (+{} scalar/other points)", sc.other_points)
            } else {
                String::new()
            },
            if sc.participation_factors {
                ", participation factors"
            } else {
                ""
            }
        );
        for (k, f) in sc.frequencies_hz.iter().enumerate().take(20) {
            let gm = sc
                .generalized_masses
                .get(k)
                .map_or(String::new(), |g| format!("  gen. mass {g:.6e}"));
            println!("    mode {:3}  {:12.6} Hz{gm}", k + 1, f);
        }
        if sc.frequencies_hz.len() > 20 {
            println!("    ... {} more modes", sc.frequencies_hz.len() - 20);
        }
    }
    if let Some((g, m)) = s.gpwg {
        println!("  grid point weight: mass {m:.6e} (input units) about grid {g}");
    }
    match &s.deck {
        Some(d) => println!(
            "  deck: {d}: {} grids, {} CONM2 (total {:.6e}, input units)",
            s.deck_grids, s.conm2.0, s.conm2.1
        ),
        None => println!("  deck: none"),
    }
    for c in &s.coordinate_systems {
        println!(
            "    {} {}: CP of {} grids, CD of {} grids",
            c.card, c.cid, c.cp_grids, c.cd_grids
        );
    }
    println!("  units: {}", s.units);
    if let Some(w) = s.wtmass {
        println!("  PARAM,WTMASS = {w}");
    }
    if let Some(g) = s.grdpnt {
        println!("  PARAM,GRDPNT = {g}");
    }
    if let Some(n) = &s.normalization {
        println!("  eigenvector normalisation: {n}");
    }
    if !s.clamped.is_empty() {
        println!("  clamped grids: {:?}", s.clamped);
    }
    if let Some(c) = &check {
        println!("  invariants, lumped (CONM2) vs GPWG + participation (relative max difference):");
        for d in &c.discrepancies {
            println!("    {}: {:.3e}", d.quantity, d.relative);
        }
    }
    if s.missing.is_empty() {
        println!("  missing for a hybrid-coordinate model: nothing");
    } else {
        println!("  missing for a hybrid-coordinate model:");
        for m in &s.missing {
            println!("    - {m}");
        }
    }
    for n in &s.notes {
        println!("  note: {n}");
    }
    for w in &warnings {
        println!("  {w}");
    }
    Ok(())
}

/// `dasfa inspect` of an open-format file (or anything not NASTRAN: the
/// reader names the expected extensions): what the model would take from it.
fn open_format(args: &InspectArgs) -> Result<(), CliError> {
    let d = dasfa_core::io::read_modal(&ModalSource {
        path: args.file.clone(),
        ..Default::default()
    })?;
    let total_mass = d
        .masses
        .as_ref()
        .map(|m| m.iter().sum::<f64>())
        .or(d.rigid_mass.as_ref().map(|r| r.matrix[(0, 0)]));
    let route = if d.masses.is_some() && d.shapes.is_some() {
        "nodal masses + mode shapes"
    } else {
        "rigid mass matrix + participation factors"
    };
    // completeness about the first clamped node (else the rigid-mass point)
    let at = d
        .clamped
        .first()
        .and_then(|g| d.node_index(*g))
        .map(|j| d.positions[j])
        .or(d.rigid_mass.as_ref().map(|r| r.reference_point))
        .unwrap_or_default();
    let completeness = d.invariants(&at).ok().map(|i| i.completeness());
    if args.json {
        let v = serde_json::json!({
            "path": args.file.display().to_string(),
            "format": "open",
            "name": d.name,
            "origin": d.origin,
            "nodes": d.n_nodes(),
            "clamped": d.clamped.iter().map(|g| g.0).collect::<Vec<_>>(),
            "total_mass_kg": total_mass,
            "modes": d.n_modes(),
            "mode_ids": d.mode_ids,
            "frequencies_hz": d.frequencies_hz,
            "shapes": d.shapes.is_some(),
            "rigid_mass": d.rigid_mass.is_some(),
            "participation_factors": d.participation.is_some(),
            "invariant_route": route,
            "completeness": completeness.as_ref().map(|c| serde_json::json!({
                "translation": c.translation, "rotation": c.rotation,
            })),
            "notes": d.notes,
        });
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        return Ok(());
    }
    println!("{} (open modal format)", args.file.display());
    println!("  name: {}", d.name);
    println!(
        "  {} nodes, clamped {:?}",
        d.n_nodes(),
        d.clamped.iter().map(|g| g.0).collect::<Vec<_>>()
    );
    if let Some(m) = total_mass {
        println!("  total mass: {m:.6e} kg");
    }
    println!("  invariants from: {route}");
    println!("  {} modes:", d.n_modes());
    for (k, f) in d.frequencies_hz.iter().enumerate().take(20) {
        let id = d.mode_ids.get(k).copied().unwrap_or(k as u32 + 1);
        println!("    mode {id:3}  {f:12.6} Hz");
    }
    if d.n_modes() > 20 {
        println!("    ... {} more modes", d.n_modes() - 20);
    }
    if let Some(c) = &completeness {
        let f = |a: &[f64; 3]| {
            a.iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        println!(
            "  effective-mass completeness (x y z): translation {}, rotation {}",
            f(&c.translation),
            f(&c.rotation)
        );
    }
    for n in &d.notes {
        println!("  note: {n}");
    }
    Ok(())
}
