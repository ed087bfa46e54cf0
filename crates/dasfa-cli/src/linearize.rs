//! `dasfa linearize`: state-space models at given hinge angles, MAT export, frequency responses.

use std::path::PathBuf;
use std::str::FromStr;

use clap::Args;
use dasfa_core::io::write_atomic;
use dasfa_core::linear::{frequency_response, log_grid, write_state_space_mat, SecondOrderModel};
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
    let study = Study::load(&args.model)?;
    let mut cfg = study.linear_config()?;
    args.channels.apply(&mut cfg.options)?;
    let angles = study.angles(Stage::Linearize, &args.angles)?;
    let lin = study.linearize(&angles, &cfg.options, None)?;
    let (model, so, ss) = (&lin.model, &lin.second_order, &lin.state_space);
    let freqs = so.frequencies_hz()?;
    let json = study.linear_json(&lin)?;
    let text = serde_json::to_string_pretty(&json).map_err(|e| usage(e.to_string()))?;
    let jpath = args.out.join("linear.json");
    write_atomic(&jpath, |w| w.write_all(text.as_bytes()))?;
    let mpath = args.out.join("linear.mat");
    write_state_space_mat(&mpath, ss, &freqs)?;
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
    }
    if !args.bode.is_empty() {
        let mut pairs = Vec::new();
        for b in &args.bode {
            let (i, o) = b.split_once(':').ok_or_else(|| {
                usage(format!("--bode `{b}`: expected INPUT:OUTPUT channel names"))
            })?;
            // channel names may contain ':' (hinge_torque:NAME); split at the ':' that leaves known names
            let (ii, oo) = find_pair(so, b).ok_or_else(|| {
                usage(format!(
                    "--bode `{b}`: `{i}` / `{o}` are not channels; inputs: {}; outputs: {}",
                    so.input_names.join(", "),
                    so.output_names.join(", ")
                ))
            })?;
            pairs.push((ii, oo));
        }
        let r = args.bode_range;
        let grid = log_grid(r.fmin_hz, r.fmax_hz, r.n);
        let fr = frequency_response(so, &pairs, &grid)?;
        let mut csv = String::from("frequency_hz");
        for (i, o) in &fr.pairs {
            csv.push_str(&format!(",{i}->{o} magnitude_db,{i}->{o} phase_deg"));
        }
        csv.push('\n');
        let mags: Vec<Vec<f64>> = (0..pairs.len()).map(|k| fr.magnitude_db(k)).collect();
        let phs: Vec<Vec<f64>> = (0..pairs.len()).map(|k| fr.phase_deg(k)).collect();
        for (j, f) in grid.iter().enumerate() {
            csv.push_str(&format!("{f:.6e}"));
            for k in 0..pairs.len() {
                csv.push_str(&format!(",{:.6},{:.4}", mags[k][j], phs[k][j]));
            }
            csv.push('\n');
        }
        let bpath = args.out.join("bode.csv");
        write_atomic(&bpath, |w| w.write_all(csv.as_bytes()))?;
        if !args.quiet {
            for (k, (i, o)) in fr.pairs.iter().enumerate() {
                println!(
                    "\n{i} -> {o}\n  {:>12}  {:>12}  {:>10}",
                    "f [Hz]", "|G| [dB]", "phase [deg]"
                );
                let step = (grid.len() / 12).max(1);
                for j in (0..grid.len()).step_by(step) {
                    println!(
                        "  {:>12.5}  {:>12.3}  {:>10.2}",
                        grid[j], mags[k][j], phs[k][j]
                    );
                }
            }
            println!("wrote {}", bpath.display());
        }
    }
    Ok(())
}

fn find_pair(so: &SecondOrderModel, text: &str) -> Option<(usize, usize)> {
    for (k, _) in text.match_indices(':') {
        let (i, o) = (&text[..k], &text[k + 1..]);
        if let (Some(a), Some(b)) = (
            so.input_names.iter().position(|x| x == i),
            so.output_names.iter().position(|x| x == o),
        ) {
            return Some((a, b));
        }
    }
    None
}
