//! `dasfa sweep`: a sweep over hinge angles and Monte Carlo perturbations,
//! results as Parquet tables in chunks (docs/sweep.md).

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use clap::Args;
use dasfa_core::io::check_output_dir;
use dasfa_core::sweep::{ChunkDone, Plan, SweepInput, SweepOverrides, SweepSpec};
use dasfa_core::workflow::{AngleGrid, Study};

use crate::CliError;

pub const LONG_ABOUT: &str = "\
Run MODEL over a grid of hinge angles and Monte Carlo perturbations (modal
frequencies and damping, core mass properties, hinge springs and dampers) and
write one row per case to Parquet tables: OUT/cases/part-NNNNN.parquet
(parameters, status, the first elastic system frequencies f1_hz..fK_hz, the
closed-loop metrics of a scenario: settling time, attitude errors, peak
torques and node accelerations, ...), OUT/arrays/part-NNNNN.parquet (all
system frequencies, the kinetic-energy share of each component per mode, the
linear and reduced models, one row per case and array) and OUT/sweep.json
(the spec, counts, the model's hash). No simulation log is written per case
unless the spec says `logs = true`.
The sweep comes from --spec FILE, else from model.toml's [sweep] table; the
options below override its keys. Case k is grid point k / cases with draw
k % cases; the draws of case k depend only on (seed, k), so the tables are
the same whatever --jobs and --chunk. Chunks run in parallel on all cores
(--jobs), each written when complete: a re-run with the same sweep skips
the complete chunks (resume after Ctrl-C or a crash); a different sweep in
OUT is an error unless --force. A case that fails records its error in its
row's `status` and the sweep goes on. Keys are described in docs/sweep.md.

Example:
    dasfa sweep examples/dasfa2/model.toml --spec examples/dasfa2/sweep.toml -o out/sweep
    dasfa sweep examples/dasfa2/model.toml --angle array_py=0:360:90 -o out/grid
    dasfa sweep examples/dasfa2/model.toml --spec examples/dasfa2/sweep.toml \\
        --scenario examples/dasfa2/slew.toml --cases 2 --angle array_py=0 -o out/slews";

#[derive(Args)]
pub struct SweepArgs {
    /// The model description (model.toml).
    pub model: PathBuf,
    /// The sweep file (its keys at the top level or under [sweep]); default model.toml's [sweep].
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// Hinge-angle grid NAME=DEGREES: a number, a list 0,90,180 or a range 0:360:5 (repeatable; replaces the spec's grid of NAME).
    #[arg(long = "angle", value_name = "NAME=DEG", value_parser = parse_grid)]
    pub angles: Vec<(String, String)>,
    /// Scenario file of the closed-loop metrics (the spec's `scenario`; adds "closed_loop" to its outputs).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Monte Carlo draws per grid point (the spec's `cases`).
    #[arg(long)]
    pub cases: Option<u64>,
    /// Seed of the draws (the spec's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Threads (default: all cores).
    #[arg(long, short = 'j')]
    pub jobs: Option<usize>,
    /// Cases per chunk (the spec's `chunk`, default 64).
    #[arg(long)]
    pub chunk: Option<u64>,
    /// Run only chunks c with c % N == I (I/N, 0-based): N machines, one shard each, share OUT.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Replace another sweep's results in OUT.
    #[arg(long)]
    pub force: bool,
    /// Output directory.
    #[arg(short, long, default_value = "sweep")]
    pub out: PathBuf,
    /// No progress bar or summary.
    #[arg(short, long)]
    pub quiet: bool,
}

/// `I/N` with `0 <= I < N`.
fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("`{s}`: expected I/N, e.g. 0/4 (shard I of N, 0 <= I < N)");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

/// `NAME=DEGREES`, checked with the one grid parser; kept as written.
fn parse_grid(s: &str) -> Result<(String, String), String> {
    let g: AngleGrid = s.parse()?;
    let text = s.split_once('=').map(|(_, d)| d.trim()).unwrap_or("");
    Ok((g.name, text.to_string()))
}

pub fn run(args: &SweepArgs) -> Result<(), CliError> {
    check_output_dir(&args.out)?;
    let study = Study::load(&args.model)?;
    let input = match &args.spec {
        Some(p) => SweepInput::File(p.clone()),
        None => SweepInput::Model,
    };
    let overrides = SweepOverrides {
        angles: args.angles.clone(),
        scenario: args.scenario.clone(),
        cases: args.cases,
        seed: args.seed,
        chunk: args.chunk,
    };
    let (spec, origin) = SweepSpec::resolve(&study, &input, &overrides)?;
    let plan = Plan::new(&study, spec, &origin)?;
    let (index, count) = args.shard.unwrap_or((0, 1));
    let n: u64 = plan
        .chunks()
        .iter()
        .enumerate()
        .filter(|(c, _)| c % count == index)
        .map(|(_, r)| r.end - r.start)
        .sum();
    let bar = Arc::new(crate::progress::bar(
        args.quiet,
        n,
        "{bar:40} {pos}/{len} cases  [{elapsed_precise} < {eta_precise}]",
    ));
    let b = bar.clone();
    let start = std::time::Instant::now();
    // Ctrl-C / SIGTERM: stop after the chunks being computed (complete
    // chunks are kept; a re-run resumes); a second one quits at once
    let cancel = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let err = |e: std::io::Error| {
            CliError(dasfa_core::Error::invalid(
                "signal handler",
                format!("cannot install the SIGINT / SIGTERM handler: {e}"),
            ))
        };
        signal_hook::flag::register_conditional_shutdown(sig, 130, cancel.clone()).map_err(err)?;
        signal_hook::flag::register(sig, cancel.clone()).map_err(err)?;
    }
    let summary = plan.run_shard(
        &args.out,
        (index, count),
        args.jobs.unwrap_or(0),
        args.force,
        &move |d: ChunkDone| b.inc(d.cases),
        &cancel,
    )?;
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    if !args.quiet {
        println!(
            "sweep of `{}`: {} cases ({} grid points x {} draws), {} chunks of {}{}",
            study.spacecraft().name,
            plan.n_cases(),
            plan.n_grid_points(),
            plan.spec().n_draws(),
            plan.n_chunks(),
            plan.chunk_size(),
            if count > 1 {
                format!("; shard {index}/{count}: {n} cases")
            } else {
                String::new()
            }
        );
        println!(
            "  {:>8} ok  {:>8} failed  {:>6} chunks computed  {:>6} skipped (complete)",
            summary.cases - summary.failed,
            summary.failed,
            summary.chunks_run,
            summary.chunks_skipped
        );
        let rate = if wall > 0.0 {
            summary.cases_run as f64 / wall
        } else {
            0.0
        };
        println!(
            "  {:.2} s wall, {:.1} cases/s ({} cases computed)",
            wall, rate, summary.cases_run
        );
        let d = args.out.display();
        println!("wrote {d}/sweep.json, {d}/cases/part-*.parquet, {d}/arrays/part-*.parquet");
    }
    Ok(())
}
