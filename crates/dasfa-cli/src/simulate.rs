//! `dasfa simulate`: nonlinear time simulation with an MCAP log.

use std::path::PathBuf;
use std::str::FromStr;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use clap::Args;
use dasfa_core::io::check_output_file;
use dasfa_core::sim::{load_scenario, work_metadata, Equations, RunEnd, RunStatus};
use dasfa_core::workflow::Study;

use crate::CliError;

pub const LONG_ABOUT: &str = "\
Simulate the nonlinear equations of motion of MODEL under the scenario SIM
(duration, integrator, initial state, input profiles, driven-hinge profiles, a
quaternion PD attitude controller) and log the run as MCAP: one JSON channel per
signal group with its JSON schema (open it in Foxglove), the controller's target
attitude on /target, a 3D scene in Foxglove's schemas (/tf frame transforms N ->
B -> each appendage, /scene the deformed structure; its rate: the scenario's
scene_interval), metadata with the model name, a hash of the inputs, units and
the dasfa version. The log is complete
also when the run stops on an error; the error is its last /status message.
Ctrl-C (SIGINT) or SIGTERM stops the run at the next log sample and closes the
log the same way, with /status \"interrupted\" (exit code 130); a second Ctrl-C
quits at once. The output path is checked before the work. Keys are described
in docs/simulation.md.

Example:
    dasfa simulate examples/dasfa2/model.toml --scenario examples/dasfa2/slew.toml -o out/slew.mcap";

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
    check_output_file(&args.out)?;
    let study = Study::load(&args.model)?;
    let mut scen = load_scenario(&args.scenario)?;
    if let Some(eq) = args.equations {
        scen.equations = eq;
    }
    let mut setup = study.simulation(scen, None)?;
    let mut md = setup.metadata.clone();
    md.insert("written_by".to_string(), "dasfa simulate".to_string());
    // the handler before the log: a signal from here on closes the log
    let stop = Stop::install()?;
    let mut sink = study.log(&setup, &args.out, md)?;
    let bar = crate::progress::bar(
        args.quiet,
        1000,
        "{bar:40} {percent:>3}% t = {msg} s  [{elapsed_precise} < {eta_precise}]",
    );
    let start = std::time::Instant::now();
    let result = study.simulate(
        &mut setup,
        None,
        &mut sink,
        &mut |t, d| {
            bar.set_position((1000.0 * t / d) as u64);
            bar.set_message(format!("{t:.2}"));
        },
        &stop.flag,
    );
    let scen = &setup.scenario;
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    match result {
        Ok((stats, RunEnd::Completed)) => {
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
        Ok((stats, RunEnd::Cancelled { t })) => {
            let msg = format!("interrupted by {} at t = {t} s", stop.signal_name());
            let status = RunStatus::Interrupted(msg.clone());
            sink.close(&status, work_metadata(wall, Some(&stats)))?;
            eprintln!(
                "the log up to the interruption is in {}",
                args.out.display()
            );
            Err(CliError(dasfa_core::Error::Interrupted { what: msg }))
        }
        Err(e) => {
            let msg = e.to_string();
            sink.finish(Some(&msg), work_metadata(wall, None))?;
            eprintln!("the log up to the error is in {}", args.out.display());
            Err(CliError(e))
        }
    }
}

/// SIGINT / SIGTERM set `flag` (the simulation stops at its next sample);
/// `which` records the last signal. A second signal of the same kind, once
/// the flag is set, ends the process at once (the usual double Ctrl-C).
struct Stop {
    flag: Arc<AtomicBool>,
    which: Arc<AtomicUsize>,
}

impl Stop {
    fn install() -> Result<Stop, CliError> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let flag = Arc::new(AtomicBool::new(false));
        let which = Arc::new(AtomicUsize::new(0));
        let err = |e: std::io::Error| {
            CliError(dasfa_core::Error::invalid(
                "signal handler",
                format!("cannot install the SIGINT / SIGTERM handler: {e}"),
            ))
        };
        for sig in [SIGINT, SIGTERM] {
            // order matters: the shutdown check runs before the flag is set
            signal_hook::flag::register_conditional_shutdown(sig, 130, flag.clone())
                .map_err(err)?;
            signal_hook::flag::register(sig, flag.clone()).map_err(err)?;
            signal_hook::flag::register_usize(sig, which.clone(), sig as usize).map_err(err)?;
        }
        Ok(Stop { flag, which })
    }

    fn signal_name(&self) -> &'static str {
        match self.which.load(Ordering::Relaxed) as i32 {
            signal_hook::consts::SIGTERM => "SIGTERM",
            _ => "SIGINT",
        }
    }
}
