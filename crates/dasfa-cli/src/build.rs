//! `dasfa build`.

use std::path::PathBuf;

use clap::Args;
use dasfa_core::assembly::{hinge_rotation_effect, system_modes, Assembler};
use dasfa_core::io::write_atomic;
use dasfa_core::linear::{linear_json, LinearConfig, SecondOrderModel};
use dasfa_core::model::load_model;
use dasfa_core::reduction::{
    format_report, parse_options, parse_spec, reduce_assembled, reduction_json,
};
use dasfa_core::report::{insert_reduction, model_json};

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
    /// Override a hinge angle: NAME=DEGREES (repeatable).
    #[arg(long = "angle", value_name = "NAME=DEG")]
    pub angles: Vec<String>,
    /// Output formats, comma separated: json (model.json).
    #[arg(long, default_value = "json", value_delimiter = ',')]
    pub format: Vec<String>,
    /// Print no summary.
    #[arg(short, long)]
    pub quiet: bool,
}

pub fn run(args: &BuildArgs) -> Result<(), CliError> {
    let doc = load_model(&args.model)?;
    let sc = &doc.spacecraft;
    let mut angles = sc.default_angles();
    let mut overrides = Vec::new();
    for a in &args.angles {
        let (name, deg) = a
            .split_once('=')
            .ok_or_else(|| usage(format!("--angle `{a}`: expected NAME=DEGREES")))?;
        let i = sc
            .appendage_index(name.trim())
            .ok_or_else(|| usage(format!("--angle `{a}`: no appendage named `{name}`")))?;
        let d: f64 = deg
            .trim()
            .parse()
            .map_err(|_| usage(format!("--angle `{a}`: `{deg}` is not a number of degrees")))?;
        angles[i] = d.to_radians();
        overrides.push((sc.appendages[i].name.clone(), d.to_radians()));
    }
    for f in &args.format {
        if f != "json" {
            return Err(usage(format!("--format `{f}`: expected json")));
        }
    }
    let asm = Assembler::new(sc)?;
    let model = asm.assemble_at(&angles)?;
    let kinds: Vec<_> = sc.appendages.iter().map(|a| a.hinge.kind).collect();
    let modes = system_modes(&model, &kinds)?;
    let effect = hinge_rotation_effect(&asm, &model, &modes, &kinds)?;
    let mut json = model_json(&asm, &model, &modes, effect.as_ref());
    let reduction = match &doc.reduction {
        None => None,
        Some(t) => {
            let spec = parse_spec(t, &doc.path)?;
            let opts = parse_options(Some(t), doc.linear.as_ref(), &doc.path)?;
            let (_, red) = reduce_assembled(sc, &model, &opts, &spec)?;
            insert_reduction(&mut json, reduction_json(&red));
            Some(red)
        }
    };
    if doc.linear.is_some() {
        // the model `dasfa linearize MODEL` writes, with this command's --angle overrides
        let mut cfg = LinearConfig::from_table(doc.linear.as_ref(), &doc.path)?;
        for (name, a) in &overrides {
            cfg.angles.retain(|(n, _)| n != name);
            cfg.angles.push((name.clone(), *a));
        }
        let la = cfg.angles_for(sc)?;
        let other;
        let lmodel = if la == angles {
            &model
        } else {
            other = asm.assemble_at(&la)?;
            &other
        };
        let so = SecondOrderModel::from_system(sc, lmodel, &cfg.options)?;
        let ss = so.to_state_space()?;
        let lj = linear_json(&ss, &so, lmodel, sc, cfg.options.translation)?;
        if let serde_json::Value::Object(o) = &mut json {
            o.insert("linear".into(), lj);
        }
    }
    let text = serde_json::to_string_pretty(&json).map_err(|e| usage(e.to_string()))?;
    let path = args.out.join("model.json");
    write_atomic(&path, |w| w.write_all(text.as_bytes()))?;
    if !args.quiet {
        print_summary(&asm, &model, &modes, effect.as_ref());
        if let Some(r) = &reduction {
            print!("{}", format_report(&r.report));
        }
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn usage(msg: String) -> CliError {
    CliError(dasfa_core::Error::invalid("command line", msg))
}
