//! `dasfa simulate`: nonlinear time simulation with an MCAP log.

use std::path::PathBuf;
use std::str::FromStr;

use clap::Args;
use dasfa_core::assembly::Assembler;
use dasfa_core::model::load_model;
use dasfa_core::sim::{
    load_scenario, run_metadata, work_metadata, Equations, McapSink, Simulation,
};
use dasfa_core::workflow::run_hash;

use crate::CliError;

pub const LONG_ABOUT: &str = "\
Simulate the nonlinear equations of motion of MODEL under the scenario SIM
(duration, integrator, initial state, input profiles, driven-hinge profiles, a
quaternion PD attitude controller) and log the run as MCAP: one JSON channel per
signal group with its JSON schema (open it in Foxglove), metadata with the model
name, a hash of the inputs, units and the dasfa version. The log is complete
also when the run stops on an error; the error is its last /status message.
Keys are described in docs/simulation.md.

Example:
    dasfa simulate examples/dasfa2/model.toml --scenario examples/dasfa2/slew.toml -o run.mcap";

#[derive(Args)]
pub struct SimulateArgs {
    /// The model description (model.toml).
    pub model: PathBuf,
    /// The scenario file.
    #[arg(long)]
    pub scenario: PathBuf,
    /// The MCAP log to write.
    #[arg(short, long, default_value = "run.mcap")]
    pub out: PathBuf,
    /// Override the scenario's equations: full | paper.
    #[arg(long, value_parser = Equations::from_str)]
    pub equations: Option<Equations>,
    /// No progress bar or summary.
    #[arg(short, long)]
    pub quiet: bool,
}

pub fn run(args: &SimulateArgs) -> Result<(), CliError> {
    let doc = load_model(&args.model)?;
    let mut scen = load_scenario(&args.scenario)?;
    if let Some(eq) = args.equations {
        scen.equations = eq;
    }
    let asm = Assembler::new(&doc.spacecraft)?;
    let mut sim = Simulation::new(&asm, &scen)?;
    let sc = &doc.spacecraft;
    let mut md = run_metadata(&sc.name, &scen, sim.max_frequency_hz);
    md.insert("model_file".to_string(), args.model.display().to_string());
    md.insert(
        "scenario_file".to_string(),
        args.scenario.display().to_string(),
    );
    md.insert("input_hash_fnv1a64".to_string(), run_hash(sc, &scen));
    let mut sink = McapSink::create(&args.out, md)?;
    let bar = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(1000);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {percent:>3}% t = {msg} s  [{elapsed_precise} < {eta_precise}]",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    };
    let start = std::time::Instant::now();
    let result = sim.run(&mut sink, &mut |t, d| {
        bar.set_position((1000.0 * t / d) as u64);
        bar.set_message(format!("{t:.2}"));
    });
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    match result {
        Ok(stats) => {
            let extra = work_metadata(wall, Some(&stats));
            sink.finish(None, extra)?;
            if !args.quiet {
                println!(
                    "{}: {} s simulated in {:.2} s wall ({} steps, {} rejected, {} RHS evaluations)",
                    scen.name,
                    scen.duration,
                    start.elapsed().as_secs_f64(),
                    stats.steps,
                    stats.rejected,
                    stats.rhs_evaluations
                );
                println!("wrote {}", args.out.display());
            }
            Ok(())
        }
        Err(e) => {
            let msg = e.to_string();
            sink.finish(Some(&msg), work_metadata(wall, None))?;
            eprintln!("the log up to the error is in {}", args.out.display());
            Err(CliError(e))
        }
    }
}
