//! `dasfa linearize`: state-space models at given hinge angles, MAT export, frequency responses.

use std::path::PathBuf;

use clap::Args;
use dasfa_core::assembly::Assembler;
use dasfa_core::io::write_atomic;
use dasfa_core::linear::{
    frequency_response, linear_json, log_grid, write_state_space_mat, LinearConfig,
    SecondOrderModel,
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
    let angles = cfg.angles_for(sc)?;
    let asm = Assembler::new(sc)?;
    let model = asm.assemble_at(&angles)?;
    let so = SecondOrderModel::from_system(sc, &model, &cfg.options)?;
    let ss = so.to_state_space()?;
    let freqs = so.frequencies_hz()?;
    let json = linear_json(&ss, &so, &model, sc, cfg.options.translation)?;
    let text = serde_json::to_string_pretty(&json).map_err(|e| usage(e.to_string()))?;
    let jpath = args.out.join("linear.json");
    write_atomic(&jpath, |w| w.write_all(text.as_bytes()))?;
    let mpath = args.out.join("linear.mat");
    write_state_space_mat(&mpath, &ss, &freqs)?;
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
            let (ii, oo) = find_pair(&so, b).ok_or_else(|| {
                usage(format!(
                    "--bode `{b}`: `{i}` / `{o}` are not channels; inputs: {}; outputs: {}",
                    so.input_names.join(", "),
                    so.output_names.join(", ")
                ))
            })?;
            pairs.push((ii, oo));
        }
        let parts: Vec<&str> = args.bode_range.split(',').collect();
        let bad = || {
            usage(format!(
                "--bode-range `{}`: expected FMIN,FMAX,N",
                args.bode_range
            ))
        };
        if parts.len() != 3 {
            return Err(bad());
        }
        let fmin: f64 = parts[0].trim().parse().map_err(|_| bad())?;
        let fmax: f64 = parts[1].trim().parse().map_err(|_| bad())?;
        let npt: usize = parts[2].trim().parse().map_err(|_| bad())?;
        if !(fmin > 0.0 && fmax > fmin && npt >= 2) {
            return Err(bad());
        }
        let grid = log_grid(fmin, fmax, npt);
        let fr = frequency_response(&so, &pairs, &grid)?;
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
