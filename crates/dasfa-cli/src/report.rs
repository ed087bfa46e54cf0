//! `dasfa report`: the offline HTML report (docs/report.md).

use std::path::PathBuf;
use std::str::FromStr;

use clap::Args;
use dasfa_core::io::{check_output_dir, check_output_file};
use dasfa_core::report::html::{study_report, write_report};
use dasfa_core::workflow::{AngleOverride, Study};

use crate::CliError;

pub const LONG_ABOUT: &str = "\
Write one self-contained HTML report of MODEL that opens offline in any
browser (every script, style, plot and number inline): the spacecraft
(components, hinges, frames, a 3D view of nodes and element edges), each
component's kept and dropped modes with effective-mass fractions and
completeness against 90 %, the system modes (frequency, the hinge_rotation
shift, kinetic-energy share per component) animated in the 3D view, Bode
plots of the linear model's channels (full and reduced overlaid) with the
Hankel values, the cut and the error bound, and with --log the time
histories of a `dasfa simulate` run. --figures DIR also writes each plot as
SVG. Outputs are written together once everything is computed; a failed run
leaves nothing behind. Sections: docs/report.md.

Example:
    dasfa report examples/dasfa2/model.toml -o out/dasfa2-report.html
    dasfa simulate examples/dasfa2/model.toml --scenario examples/dasfa2/slew.toml -o out/slew.mcap
    dasfa report examples/dasfa2/model.toml --log out/slew.mcap -o out/slew-report.html \\
        --figures out/figures";

#[derive(Args)]
pub struct ReportArgs {
    /// The model description (model.toml).
    pub model: PathBuf,
    /// The HTML file to write.
    #[arg(short, long, default_value = "report.html")]
    pub out: PathBuf,
    /// A simulation log (MCAP from `dasfa simulate`) whose time histories to plot.
    #[arg(long, value_name = "RUN.mcap")]
    pub log: Option<PathBuf>,
    /// Also write every plot as DIR/NAME.svg.
    #[arg(long, value_name = "DIR")]
    pub figures: Option<PathBuf>,
    /// Override a hinge angle: NAME=DEGREES (repeatable; as for `dasfa build`).
    #[arg(long = "angle", value_name = "NAME=DEG", value_parser = AngleOverride::from_str)]
    pub angles: Vec<AngleOverride>,
    /// Print nothing.
    #[arg(short, long)]
    pub quiet: bool,
}

pub fn run(args: &ReportArgs) -> Result<(), CliError> {
    check_output_file(&args.out)?;
    if let Some(d) = &args.figures {
        check_output_dir(d)?;
    }
    let study = Study::load(&args.model)?;
    let doc = study_report(
        &study,
        &args.angles,
        args.log.as_deref(),
        &args.model.display().to_string(),
    )?;
    write_report(&doc, &args.out, args.figures.as_deref())?;
    if !args.quiet {
        println!(
            "wrote {} ({:.2} MB, {} plots)",
            args.out.display(),
            doc.html.len() as f64 / 1e6,
            doc.figures.len()
        );
        if let Some(d) = &args.figures {
            println!("wrote {} SVG files to {}", doc.figures.len(), d.display());
        }
    }
    Ok(())
}
