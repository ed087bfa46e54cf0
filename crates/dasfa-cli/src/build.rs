//! `dasfa build`.

use std::path::PathBuf;
use std::str::FromStr;

use clap::Args;
use dasfa_core::io::write_atomic;
use dasfa_core::reduction::format_report;
use dasfa_core::workflow::{AngleOverride, Study};

use crate::summary::print_summary;
use crate::CliError;

pub const LONG_ABOUT: &str = "\
Assemble the hybrid-coordinate model described by MODEL (a model.toml) and
write OUT/model.json: mass, stiffness and damping matrices with their DOF
names, the paper's named coupling coefficients per appendage, component and
system modes, effective masses and completeness, when MODEL has a
[reduction] table the reduced model with its report (channels: the inputs,
outputs and translation of [reduction], else of [linear], else torque at O in
and attitude and rate out), and when it has a [linear] table the linear model
`dasfa linearize MODEL` writes (key `linear`). A readable summary is
printed. Nothing is written when the run fails.

Example:
    dasfa build examples/dasfa2/model.toml -o out/dasfa2
    dasfa build examples/dasfa2/model.toml -o out/dasfa2 --angle array_py=30 --quiet";

#[derive(Args)]
pub struct BuildArgs {
    /// The model description (model.toml).
    pub model: PathBuf,
    /// Output directory (created if needed).
    #[arg(short, long, default_value = "out")]
    pub out: PathBuf,
    /// Override a hinge angle: NAME=DEGREES (repeatable; wins over the model's angles).
    #[arg(long = "angle", value_name = "NAME=DEG", value_parser = AngleOverride::from_str)]
    pub angles: Vec<AngleOverride>,
    /// Output formats, comma separated: json (model.json).
    #[arg(long, default_value = "json", value_delimiter = ',', value_parser = ["json"])]
    pub format: Vec<String>,
    /// Print no summary.
    #[arg(short, long)]
    pub quiet: bool,
}

pub fn run(args: &BuildArgs) -> Result<(), CliError> {
    let study = Study::load(&args.model)?;
    let built = study.build(&args.angles)?;
    let text = serde_json::to_string_pretty(&built.json)
        .map_err(|e| CliError(dasfa_core::Error::invalid("model.json", e.to_string())))?;
    let path = args.out.join("model.json");
    write_atomic(&path, |w| w.write_all(text.as_bytes()))?;
    if !args.quiet {
        print_summary(
            study.assembler(),
            &built.model,
            &built.modes,
            built.effect.as_ref(),
        );
        if let Some(r) = &built.reduction {
            print!("{}", format_report(&r.report));
        }
        println!("wrote {}", path.display());
    }
    Ok(())
}
