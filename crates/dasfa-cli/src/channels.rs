//! The channel options that `dasfa linearize` and `dasfa reduce` share.

use clap::Args;
use dasfa_core::linear::{InputSpec, LinearOptions, OutputSpec, Translation};

/// `--input`, `--output`, `--translation`: each replaces what the model file says.
#[derive(Args, Debug, Clone, Default)]
pub struct ChannelArgs {
    /// Input channel group (repeatable; replaces the model file's inputs), e.g. torque, hinge_torque:NAME, force_z@COMPONENT:GRID.
    #[arg(long = "input", value_name = "CHANNEL")]
    pub inputs: Vec<String>,
    /// Output channel group (repeatable; replaces the model file's outputs), e.g. attitude, rate, disp@COMPONENT:GRID.
    #[arg(long = "output", value_name = "CHANNEL")]
    pub outputs: Vec<String>,
    /// Keep or eliminate the translation of O: keep | eliminate.
    #[arg(long)]
    pub translation: Option<String>,
}

impl ChannelArgs {
    /// Put what the command line gives into `opts`, leaving the rest.
    pub fn apply(&self, opts: &mut LinearOptions) -> dasfa_core::Result<()> {
        if !self.inputs.is_empty() {
            opts.inputs = self
                .inputs
                .iter()
                .map(|s| InputSpec::parse(s))
                .collect::<Result<_, _>>()?;
        }
        if !self.outputs.is_empty() {
            opts.outputs = self
                .outputs
                .iter()
                .map(|s| OutputSpec::parse(s))
                .collect::<Result<_, _>>()?;
        }
        if let Some(t) = &self.translation {
            opts.translation = Translation::parse(t)?;
        }
        Ok(())
    }
}
