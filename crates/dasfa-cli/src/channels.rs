//! The channel options that `dasfa linearize` and `dasfa reduce` share,
//! parsed into the core's channel types before any work (a malformed one is
//! a usage error, exit code 2).

use clap::Args;
use dasfa_core::linear::{InputSpec, LinearOptions, OutputSpec, Translation};

/// `--input`, `--output`, `--translation`: each replaces what the model file says.
#[derive(Args, Debug, Clone, Default)]
pub struct ChannelArgs {
    /// Input channel group (repeatable; replaces the model file's inputs), e.g. torque, hinge_torque:NAME, force_z@COMPONENT:GRID.
    #[arg(long = "input", value_name = "CHANNEL", value_parser = input)]
    pub inputs: Vec<InputSpec>,
    /// Output channel group (repeatable; replaces the model file's outputs), e.g. attitude, rate, disp@COMPONENT:GRID.
    #[arg(long = "output", value_name = "CHANNEL", value_parser = output)]
    pub outputs: Vec<OutputSpec>,
    /// Keep or eliminate the translation of O: keep | eliminate.
    #[arg(long, value_parser = translation)]
    pub translation: Option<Translation>,
}

fn input(s: &str) -> Result<InputSpec, String> {
    InputSpec::parse(s).map_err(|e| e.to_string())
}

fn output(s: &str) -> Result<OutputSpec, String> {
    OutputSpec::parse(s).map_err(|e| e.to_string())
}

fn translation(s: &str) -> Result<Translation, String> {
    Translation::parse(s).map_err(|e| e.to_string())
}

impl ChannelArgs {
    /// Put what the command line gives into `opts`, leaving the rest.
    pub fn apply(&self, opts: &mut LinearOptions) -> dasfa_core::Result<()> {
        if !self.inputs.is_empty() {
            opts.inputs = self.inputs.clone();
        }
        if !self.outputs.is_empty() {
            opts.outputs = self.outputs.clone();
        }
        if let Some(t) = self.translation {
            opts.translation = t;
        }
        Ok(())
    }
}
