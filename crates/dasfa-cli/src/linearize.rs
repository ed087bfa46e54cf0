//! `dasfa linearize`: state-space models at given hinge angles, MAT export, frequency responses.

use std::path::PathBuf;

use clap::Args;
use dasfa_core::assembly::Assembler;
use dasfa_core::io::csv::bode_csv;
use dasfa_core::io::mat::state_space_mat_bytes;
use dasfa_core::io::{check_output_dir, json, OutputSet};
use dasfa_core::linear::{
    frequency_response, linear_json, log_grid, LinearConfig, SecondOrderModel,
};
use dasfa_core::model::load_model;

use crate::channels::ChannelArgs;
use crate::CliError;

pub const LONG_ABOUT: &str = "\
Linearise the model about rest at given hinge angles and write the state space
x = [q; qdot], xdot = A x + B u, y = C x + D u with named inputs and outputs:
OUT/linear.json (everything, with the second-order matrices) and OUT/linear.mat
(A, B, C, D, input_names, output_names, state_names, frequencies; MATLAB `load`
or scipy.io.loadmat). Settings come from model.toml's [linear] table; the
options below override it. Channels are described in docs/linear.md.
Arguments, channels and the output directory are checked before the work; all
files of a run (with --bode, OUT/bode.csv) are renamed into place together, so
a failed run leaves the previous results as they were.

Inputs:  force, torque (at O), hinge_torque:NAME, force@COMPONENT:GRID,
         torque@COMPONENT:GRID; an axis suffix picks one (torque_z).
Outputs: attitude, rate, position, velocity, hinge_angle[:NAME], hinge_rate[:NAME],
         modes[:COMPONENT], mode_rates[:COMPONENT], disp|vel|acc|rate|rot@COMPONENT:GRID.

Example:
    dasfa linearize examples/dasfa2/model.toml --angle array_py=30 \\
        --input torque --input force_z@array_py:1012 --output attitude --output rate@module:21 -o out/
    dasfa linearize model.toml --bode torque_z:attitude_z --bode-range 0.01,100,400 -o out/";

#[derive(Args)]
pub struct LinearizeArgs {
    /// The model description (model.toml).
    pub model: PathBuf,
    /// Output directory (created if needed).
    #[arg(short, long, default_value = "out")]
    pub out: PathBuf,
    /// Hinge angle: NAME=DEGREES (repeatable; overrides [linear].angles).
    #[arg(long = "angle", value_name = "NAME=DEG")]
    pub angles: Vec<String>,
    #[command(flatten)]
    pub channels: ChannelArgs,
    /// Frequency response of INPUT:OUTPUT channel names (repeatable): printed and written to OUT/bode.csv.
    #[arg(long = "bode", value_name = "INPUT:OUTPUT")]
    pub bode: Vec<String>,
    /// Frequency grid of --bode: FMIN,FMAX,N (Hz, log-spaced).
    #[arg(long = "bode-range", default_value = "0.01,100,200")]
    pub bode_range: String,
    /// Print no summary.
    #[arg(short, long)]
    pub quiet: bool,
}

fn usage(msg: String) -> CliError {
    CliError(dasfa_core::Error::invalid("command line", msg))
}

pub fn run(args: &LinearizeArgs) -> Result<(), CliError> {
    // every argument and the output directory before any computation
    check_output_dir(&args.out)?;
    let doc = load_model(&args.model)?;
    let sc = &doc.spacecraft;
    let mut cfg = LinearConfig::from_table(doc.linear.as_ref(), &doc.path)?;
    for a in &args.angles {
        let (name, deg) = a
            .split_once('=')
            .ok_or_else(|| usage(format!("--angle `{a}`: expected NAME=DEGREES")))?;
        let d: f64 = deg
            .trim()
            .parse()
            .map_err(|_| usage(format!("--angle `{a}`: `{deg}` is not a number of degrees")))?;
        cfg.angles.retain(|(n, _)| n != name.trim());
        cfg.angles.push((name.trim().to_string(), d.to_radians()));
    }
    args.channels.apply(&mut cfg.options)?;
    let grid = if args.bode.is_empty() {
        None
    } else {
        Some(bode_grid(&args.bode_range)?)
    };
    for b in &args.bode {
        if !b.contains(':') {
            return Err(usage(format!(
                "--bode `{b}`: expected INPUT:OUTPUT channel names"
            )));
        }
    }
    let angles = cfg.angles_for(sc)?;
    let asm = Assembler::new(sc)?;
    let model = asm.assemble_at(&angles)?;
    let so = SecondOrderModel::from_system(sc, &model, &cfg.options)?;
    // the channel names are known now: check --bode before the state space
    let pairs: Vec<(usize, usize)> = args
        .bode
        .iter()
        .map(|b| find_pair(&so.input_names, &so.output_names, b).map_err(usage))
        .collect::<Result<_, _>>()?;
    let ss = so.to_state_space()?;
    let freqs = so.frequencies_hz()?;
    let json = linear_json(&ss, &so, &model, sc, cfg.options.translation)?;
    let fr = match &grid {
        Some(g) => Some(frequency_response(&so, &pairs, g)?),
        None => None,
    };
    // all outputs of the command as one step: renamed only when all are written
    let jpath = args.out.join("linear.json");
    let mpath = args.out.join("linear.mat");
    let bpath = args.out.join("bode.csv");
    let mut outputs = OutputSet::new();
    outputs.write_bytes(&jpath, json::to_text(&jpath, &json)?.as_bytes())?;
    outputs.write_bytes(&mpath, &state_space_mat_bytes(&ss, &freqs)?)?;
    if let Some(fr) = &fr {
        outputs.write_bytes(&bpath, bode_csv(fr).as_bytes())?;
    }
    outputs.commit()?;
    if !args.quiet {
        println!(
            "{}: {} states, {} inputs, {} outputs at hinge angles [{}] deg",
            model.name,
            ss.n_states(),
            ss.n_inputs(),
            ss.n_outputs(),
            angles
                .iter()
                .map(|a| format!("{:.3}", a.to_degrees()))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let flex: Vec<String> = freqs
            .iter()
            .filter(|f| **f > 1e-6)
            .take(8)
            .map(|f| format!("{f:.4}"))
            .collect();
        println!("first flexible frequencies, Hz: {}", flex.join(", "));
        println!("wrote {} and {}", jpath.display(), mpath.display());
        if let Some(fr) = &fr {
            let grid = &fr.frequencies_hz;
            for (k, (i, o)) in fr.pairs.iter().enumerate() {
                let (mags, phs) = (fr.magnitude_db(k), fr.phase_deg(k));
                println!(
                    "\n{i} -> {o}\n  {:>12}  {:>12}  {:>10}",
                    "f [Hz]", "|G| [dB]", "phase [deg]"
                );
                let step = (grid.len() / 12).max(1);
                for j in (0..grid.len()).step_by(step) {
                    println!("  {:>12.5}  {:>12.3}  {:>10.2}", grid[j], mags[j], phs[j]);
                }
            }
            println!("wrote {}", bpath.display());
        }
    }
    Ok(())
}

/// The frequency grid of `--bode-range FMIN,FMAX,N` (Hz, log-spaced).
fn bode_grid(range: &str) -> Result<Vec<f64>, CliError> {
    let bad = || {
        usage(format!(
            "--bode-range `{range}`: expected FMIN,FMAX,N with 0 < FMIN < FMAX (Hz) and N >= 2"
        ))
    };
    let parts: Vec<&str> = range.split(',').collect();
    if parts.len() != 3 {
        return Err(bad());
    }
    let fmin: f64 = parts[0].trim().parse().map_err(|_| bad())?;
    let fmax: f64 = parts[1].trim().parse().map_err(|_| bad())?;
    let npt: usize = parts[2].trim().parse().map_err(|_| bad())?;
    if !(fmin > 0.0 && fmax > fmin && npt >= 2) {
        return Err(bad());
    }
    Ok(log_grid(fmin, fmax, npt))
}

/// The (input, output) indices of `--bode INPUT:OUTPUT`. Channel names may
/// contain ':' (`hinge_torque:NAME`, `rate_z@truss_module:120`): the text is
/// split at the ':' that leaves known names. Else the error names exactly
/// the part that matches nothing, with the channels that exist.
fn find_pair(inputs: &[String], outputs: &[String], text: &str) -> Result<(usize, usize), String> {
    let splits: Vec<(&str, &str)> = text
        .match_indices(':')
        .map(|(k, _)| (&text[..k], &text[k + 1..]))
        .collect();
    let pos = |names: &[String], x: &str| names.iter().position(|n| n == x);
    for (i, o) in &splits {
        if let (Some(a), Some(b)) = (pos(inputs, i), pos(outputs, o)) {
            return Ok((a, b));
        }
    }
    let outs = outputs.join(", ");
    let ins = inputs.join(", ");
    if let Some((_, o)) = splits.iter().find(|(i, _)| pos(inputs, i).is_some()) {
        return Err(format!(
            "--bode `{text}`: `{o}` is not an output of this linear model (add it with --output); outputs: {outs}"
        ));
    }
    if let Some((i, _)) = splits.iter().find(|(_, o)| pos(outputs, o).is_some()) {
        return Err(format!(
            "--bode `{text}`: `{i}` is not an input of this linear model (add it with --input); inputs: {ins}"
        ));
    }
    let (i, o) = splits[0];
    Err(format!(
        "--bode `{text}`: neither `{i}` is an input nor `{o}` an output of this linear model; inputs: {ins}; outputs: {outs}"
    ))
}
