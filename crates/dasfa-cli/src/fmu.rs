//! `dasfa fmu`: the plant as an FMI 2.0 Co-Simulation FMU.

use std::path::PathBuf;

use clap::Args;
use dasfa_core::io::check_output_file;
use dasfa_core::sim::{load_scenario, Scenario};
use dasfa_core::workflow::Study;
use dasfa_fmu::{write_fmu, FmuOptions};

use crate::CliError;

pub const LONG_ABOUT: &str = "\
Export the nonlinear plant of MODEL as an FMI 2.0 Co-Simulation FMU for
Simulink's FMU Import block, OpenModelica, Dymola or FMPy (docs/fmu.md).
Inputs are actuator channels held over each communication step (default
torque_x, torque_y, torque_z: N m about O, B); outputs are sensors (default
q_w..q_z, omega_x..omega_z and the angle and rate of every free or driven
hinge); parameters are the initial attitude, rates and hinge angles, the
integrator (method, step, tolerances) and the equations, starting at the
values of --scenario when given. The spacecraft (SI, kept modes) travels in
the FMU's resources/: it runs without dasfa, the model files or Python.
The FMU's library is libdasfa_fmu.so beside the dasfa executable (or
$DASFA_FMU_LIBRARY); nothing is compiled.

Example:
    dasfa fmu examples/dasfa2/model.toml -o out/dasfa2.fmu \\
        --output q_w,q_x,q_y,q_z,omega_x,omega_y,omega_z,rate_z@truss_module:120";

#[derive(Args)]
pub struct FmuArgs {
    /// The model description (model.toml).
    pub model: PathBuf,
    /// The FMU to write.
    #[arg(short, long, default_value = "spacecraft.fmu")]
    pub out: PathBuf,
    /// Input channels, comma separated or repeated (torque_x, force_y, hinge_torque:NAME, force_z@NODE, hinge_rate_command:NAME for a driven hinge, ...).
    #[arg(long = "input", value_delimiter = ',', value_name = "CHANNEL")]
    pub inputs: Vec<String>,
    /// Output sensors, comma separated or repeated (q_w, omega_x, hinge_angle:NAME, modes:COMPONENT:K, rate_z@NODE, ...).
    #[arg(long = "output", value_delimiter = ',', value_name = "SENSOR")]
    pub outputs: Vec<String>,
    /// A scenario whose initial state, [integrator] and equations are the parameters' start values.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Print nothing.
    #[arg(short, long)]
    pub quiet: bool,
}

pub fn run(args: &FmuArgs) -> Result<(), CliError> {
    check_output_file(&args.out)?;
    let study = Study::load(&args.model)?;
    let defaults = match &args.scenario {
        Some(p) => load_scenario(p)?,
        None => Scenario::new(1.0),
    };
    let mut opts = FmuOptions::standard(study.spacecraft(), defaults);
    if !args.inputs.is_empty() {
        opts.inputs.clone_from(&args.inputs);
    }
    if !args.outputs.is_empty() {
        opts.outputs.clone_from(&args.outputs);
    }
    write_fmu(&args.out, study.assembler(), &opts)?;
    if !args.quiet {
        println!(
            "wrote {} ({} inputs: {}; {} outputs: {})",
            args.out.display(),
            opts.inputs.len(),
            opts.inputs.join(", "),
            opts.outputs.len(),
            opts.outputs.join(", ")
        );
    }
    Ok(())
}
