//! `dasfa linearize`: state-space models at given hinge angles, MAT export, frequency responses.

use std::path::PathBuf;
use std::str::FromStr;

use clap::Args;
use dasfa_core::io::csv::bode_csv;
use dasfa_core::io::mat::state_space_mat_bytes;
use dasfa_core::io::{check_output_dir, json, OutputSet};
use dasfa_core::linear::{frequency_response, log_grid};
use dasfa_core::workflow::{AngleOverride, Stage, Study};

use crate::channels::ChannelArgs;
use crate::CliError;

pub const LONG_ABOUT: &str = "\
Linearise the model about rest at given hinge angles and write the state space
x = [q; qdot], xdot = A x + B u, y = C x + D u with named inputs and outputs:
OUT/linear.json (everything, with the second-order matrices) and OUT/linear.mat
(A, B, C, D, input_names, output_names, state_names, frequencies; MATLAB `load`
or scipy.io.loadmat). Settings come from model.toml's [linear] table; the
options below override it. Channels are described in docs/linear.md.
Arguments, channels and the output directory are checked before anything is
written; all files of a run (with --bode, OUT/bode.csv) are renamed into place
together, so a failed run leaves the previous results as they were.

Inputs:  force, torque (at O), hinge_torque:NAME, force@COMPONENT:GRID,
         torque@COMPONENT:GRID; an axis suffix picks one (torque_z).
Outputs: attitude, rate, position, velocity, hinge_angle[:NAME], hinge_rate[:NAME],
         modes[:COMPONENT], mode_rates[:COMPONENT], disp|vel|acc|rate|rot@COMPONENT:GRID.

Example:
    dasfa linearize examples/dasfa2/model.toml --angle array_py=30 --input torque \\
        --input force_z@array_py:106 --output attitude --output rate@truss_module:120 -o out/lin
    dasfa linearize examples/dasfa2/model.toml --bode torque_z:attitude_z \\
        --bode-range 0.01,100,400 -o out/bode";

#[derive(Args)]
pub struct LinearizeArgs {
    /// The model description (model.toml).
    pub model: PathBuf,
    /// Output directory (created if needed).
    #[arg(short, long, default_value = "out")]
    pub out: PathBuf,
    /// Hinge angle: NAME=DEGREES (repeatable; overrides [linear].angles).
    #[arg(long = "angle", value_name = "NAME=DEG", value_parser = AngleOverride::from_str)]
    pub angles: Vec<AngleOverride>,
    #[command(flatten)]
    pub channels: ChannelArgs,
    /// Frequency response of INPUT:OUTPUT channel names (repeatable): printed and written to OUT/bode.csv.
    #[arg(long = "bode", value_name = "INPUT:OUTPUT")]
    pub bode: Vec<String>,
    /// Frequency grid of --bode: FMIN,FMAX,N (Hz, log-spaced).
    #[arg(long = "bode-range", default_value = "0.01,100,200", value_parser = BodeRange::from_str)]
    pub bode_range: BodeRange,
    /// Print no summary.
    #[arg(short, long)]
    pub quiet: bool,
}

/// `--bode-range FMIN,FMAX,N`: a log-spaced grid, Hz.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodeRange {
    /// Lowest frequency, Hz.
    pub fmin_hz: f64,
    /// Highest frequency, Hz.
    pub fmax_hz: f64,
    /// Number of points.
    pub n: usize,
}

impl FromStr for BodeRange {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("`{s}`: expected FMIN,FMAX,N with 0 < FMIN < FMAX (Hz) and N >= 2");
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let [a, b, n] = parts[..] else {
            return Err(bad());
        };
        let (fmin_hz, fmax_hz, n) = match (a.parse::<f64>(), b.parse::<f64>(), n.parse::<usize>()) {
            (Ok(a), Ok(b), Ok(n)) => (a, b, n),
            _ => return Err(bad()),
        };
        if !(fmin_hz > 0.0 && fmax_hz > fmin_hz && fmax_hz.is_finite() && n >= 2) {
            return Err(bad());
        }
        Ok(BodeRange {
            fmin_hz,
            fmax_hz,
            n,
        })
    }
}

fn usage(msg: String) -> CliError {
    CliError(dasfa_core::Error::invalid("command line", msg))
}

pub fn run(args: &LinearizeArgs) -> Result<(), CliError> {
    // the arguments (typed by clap) and the output directory before any work
    check_output_dir(&args.out)?;
    for b in &args.bode {
        if !b.contains(':') {
            return Err(usage(format!(
                "--bode `{b}`: expected INPUT:OUTPUT channel names"
            )));
        }
    }
    let study = Study::load(&args.model)?;
    let mut cfg = study.linear_config()?;
    args.channels.apply(&mut cfg.options)?;
    let angles = study.angles(Stage::Linearize, &args.angles)?;
    let lin = study.linearize(&angles, &cfg.options, None)?;
    let (model, so, ss) = (&lin.model, &lin.second_order, &lin.state_space);
    // the channel names are known now: check every --bode pair before writing
    let pairs: Vec<(usize, usize)> = args
        .bode
        .iter()
        .map(|b| find_pair(&so.input_names, &so.output_names, b).map_err(usage))
        .collect::<Result<_, _>>()?;
    let freqs = so.frequencies_hz()?;
    let doc = study.linear_json(&lin)?;
    let fr = if pairs.is_empty() {
        None
    } else {
        let r = args.bode_range;
        let grid = log_grid(r.fmin_hz, r.fmax_hz, r.n);
        Some(frequency_response(so, &pairs, &grid)?)
    };
    // all outputs of the command as one step: renamed only when all are written
    let jpath = args.out.join("linear.json");
    let mpath = args.out.join("linear.mat");
    let bpath = args.out.join("bode.csv");
    let mut outputs = OutputSet::new();
    outputs.write_bytes(&jpath, json::to_text(&jpath, &doc)?.as_bytes())?;
    outputs.write_bytes(&mpath, &state_space_mat_bytes(ss, &freqs)?)?;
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
