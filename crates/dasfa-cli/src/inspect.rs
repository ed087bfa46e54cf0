//! `dasfa inspect`: what a NASTRAN (or open-format) modal file holds.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use dasfa_core::io::nastran::{self, summary::summarize};
use dasfa_core::io::ModalSource;

use crate::CliError;

pub const LONG_ABOUT: &str = "\
Show what a modal results file holds: solver and version, subcases, grids,
modes with frequencies, tables present, units, coordinate systems, and what
is still missing for a hybrid-coordinate model (with the NASTRAN request
that produces it). Reads .f06, .pch and .op2 (any case); the bulk-data deck
is the one with the same stem beside the file unless --bdf is given.

Example:
    dasfa inspect tests/data/nastran/pynastran_satk_nx2022/pn_mwe_s-solution_1.op2
    dasfa inspect tests/data/nastran/cofe_tenbar_msc2013/modes.f06 \\
        --bdf tests/data/nastran/cofe_tenbar_msc2013/Modes.dat --json";

#[derive(Args)]
pub struct InspectArgs {
    /// The results file (.f06, .pch or .op2).
    pub file: PathBuf,
    /// The bulk-data deck (default: same stem beside FILE).
    #[arg(long)]
    pub bdf: Option<PathBuf>,
    /// Print JSON for scripts instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &InspectArgs) -> Result<(), CliError> {
    let src = ModalSource {
        path: args.file.clone(),
        bdf: args.bdf.clone(),
        ..Default::default()
    };
    let start = Instant::now();
    let tty = std::io::stderr().is_terminal();
    let mut shown = false;
    let mut bar = |done: u64, total: u64| {
        if tty && start.elapsed().as_secs_f64() > 1.0 && total > 0 {
            let f = done as f64 / total as f64;
            let w = 40;
            let k = (f * w as f64) as usize;
            eprint!(
                "\rreading [{}{}] {:5.1}% ",
                "#".repeat(k.min(w)),
                " ".repeat(w - k.min(w)),
                100.0 * f
            );
            shown = true;
        }
    };
    let loaded = nastran::load(&src, Some(&mut bar));
    if shown {
        eprintln!();
    }
    let (res, deck) = loaded?;
    let s = summarize(&res, deck.as_ref(), &src);
    // The invariant cross-check when both routes are possible.
    let check = nastran::to_modal(&res, deck.as_ref(), &src)
        .ok()
        .and_then(|d| {
            let p = d
                .rigid_mass
                .as_ref()
                .map(|r| r.reference_point)
                .unwrap_or_default();
            nastran::check_invariants(&d, &p).ok().flatten()
        });
    if args.json {
        let mut v = serde_json::to_value(&s)
            .map_err(|e| CliError(dasfa_core::Error::invalid("inspect", e.to_string())))?;
        if let (Some(c), Some(o)) = (&check, v.as_object_mut()) {
            o.insert(
                "invariant_discrepancy".into(),
                serde_json::to_value(&c.discrepancies).unwrap_or_default(),
            );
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
    Ok(())
}
