//! `dasfa`: the command-line front end. Thin: argument parsing, calls into
//! dasfa-core, and user-facing messages.
//!
//! Exit codes: 0 success; 1 the input was rejected or a computation failed
//! (the message says which file, line and key); 2 bad command-line usage;
//! 130 `dasfa simulate` interrupted (SIGINT / SIGTERM; the log is complete) or
//! `dasfa sweep` interrupted (the complete chunks are kept; a re-run resumes).

mod build;
mod channels;
mod fmu;
mod inspect;
mod linearize;
mod progress;
mod reduce;
mod report;
mod simulate;
mod summary;
mod sweep;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

const LONG_ABOUT: &str = "\
dasfa turns the finite-element modal data of a spacecraft's parts (rigid core,
flexible modules, hinged appendages) into the hybrid-coordinate dynamics model
that attitude-control engineers design and simulate with.

Example:
    dasfa build examples/dasfa1/model.toml -o out/
    python3 -c \"import json; print(json.load(open('out/model.json'))['dof_names'][:8])\"

Exit codes: 0 success, 1 input rejected or computation failed, 2 usage error,
130 interrupted (simulate: the log is complete, with /status \"interrupted\").
Documentation: docs/user-guide.md, docs/model-toml.md, docs/modal-format.md.";

#[derive(Parser)]
#[command(name = "dasfa", version, about = "Hybrid-coordinate dynamics models of flexible spacecraft", long_about = LONG_ABOUT)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Assemble the system model described by a model.toml and write OUT/model.json.
    #[command(long_about = build::LONG_ABOUT)]
    Build(build::BuildArgs),
    /// Show what a NASTRAN modal file holds and what a model still needs.
    #[command(long_about = inspect::LONG_ABOUT)]
    Inspect(inspect::InspectArgs),
    /// Try system-level reduction methods on a model and compare them side by side.
    #[command(long_about = reduce::LONG_ABOUT)]
    Reduce(reduce::ReduceArgs),
    /// Linear state-space model at given hinge angles: OUT/linear.json, OUT/linear.mat, frequency responses.
    #[command(long_about = linearize::LONG_ABOUT)]
    Linearize(linearize::LinearizeArgs),
    /// Nonlinear time simulation of a scenario, logged as MCAP.
    #[command(long_about = simulate::LONG_ABOUT)]
    Simulate(simulate::SimulateArgs),
    /// Offline HTML report: spacecraft in 3D, modes, completeness, Bode plots, time histories.
    #[command(long_about = report::LONG_ABOUT)]
    Report(report::ReportArgs),
    /// Sweep hinge angles and Monte Carlo perturbations; results as Parquet tables, resumable.
    #[command(long_about = sweep::LONG_ABOUT)]
    Sweep(sweep::SweepArgs),
    /// Export the plant as an FMI 2.0 Co-Simulation FMU (Simulink, OpenModelica, FMPy).
    #[command(long_about = fmu::LONG_ABOUT)]
    Fmu(fmu::FmuArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Build(args) => build::run(&args),
        Command::Inspect(args) => inspect::run(&args),
        Command::Reduce(args) => reduce::run(&args),
        Command::Linearize(args) => linearize::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Report(args) => report::run(&args),
        Command::Fmu(args) => fmu::run(&args),
        Command::Sweep(args) => sweep::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = match e.0 {
                dasfa_core::Error::Interrupted { .. } => 130,
                _ => 1,
            };
            eprintln!("{:?}", miette::Report::new(Shown::from(e)));
            ExitCode::from(code)
        }
    }
}

/// A core error shown with its cause chain.
#[derive(Debug)]
pub struct CliError(pub dasfa_core::Error);

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}

impl std::error::Error for CliError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.0 {
            // the message already ends with the OS error: no "Caused by" repeat
            dasfa_core::Error::Io { .. } => None,
            e => std::error::Error::source(e),
        }
    }
}

impl miette::Diagnostic for CliError {}

impl From<dasfa_core::Error> for CliError {
    fn from(e: dasfa_core::Error) -> Self {
        CliError(e)
    }
}

/// How an error is shown: its message and cause chain, and for an error at
/// a line of a TOML file (model.toml, a scenario) that line of the file
/// with the key marked.
#[derive(Debug)]
struct Shown {
    error: CliError,
    /// The file's text and the span of the offending line.
    snippet: Option<(miette::NamedSource<String>, miette::SourceSpan)>,
}

impl std::fmt::Display for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.error)
    }
}

impl std::error::Error for Shown {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        std::error::Error::source(&self.error)
    }
}

impl miette::Diagnostic for Shown {
    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        self.snippet
            .as_ref()
            .map(|(s, _)| s as &dyn miette::SourceCode)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = miette::LabeledSpan> + '_>> {
        let (_, span) = self.snippet.as_ref()?;
        let label = match &self.error.0 {
            dasfa_core::Error::Model { key, .. } if !key.is_empty() => format!("`{key}`"),
            _ => "here".to_string(),
        };
        Some(Box::new(std::iter::once(
            miette::LabeledSpan::new_with_span(Some(label), *span),
        )))
    }
}

impl From<CliError> for Shown {
    fn from(error: CliError) -> Self {
        let snippet = match &error.0 {
            dasfa_core::Error::Model { path, line, .. } if *line > 0 => {
                // Read again only to show the line (the message already names it).
                std::fs::read_to_string(path).ok().and_then(|text| {
                    let start: usize = text
                        .split_inclusive('\n')
                        .take(line - 1)
                        .map(str::len)
                        .sum();
                    if start >= text.len() {
                        return None;
                    }
                    let len = text[start..].lines().next().map_or(0, str::len);
                    Some((
                        miette::NamedSource::new(path.display().to_string(), text),
                        miette::SourceSpan::new(start.into(), len),
                    ))
                })
            }
            _ => None,
        };
        Shown { error, snippet }
    }
}
