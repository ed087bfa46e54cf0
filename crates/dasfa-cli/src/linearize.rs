//! `dasfa linearize`: state-space models at given hinge angles, MAT export, frequency responses.

use std::path::PathBuf;
use std::str::FromStr;

use clap::Args;
use dasfa_core::campbell::CampbellDiagram;
use dasfa_core::io::csv::bode_csv;
use dasfa_core::io::mat::state_space_mat_bytes;
use dasfa_core::io::{check_output_dir, json, OutputSet};
use dasfa_core::linear::{frequency_response, log_grid};
use dasfa_core::lpv::{grid_at, LpvOptions, LpvSet};
use dasfa_core::workflow::{AngleGrid, AngleOverride, Stage, Study};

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

A model set over hinge angles (LPV, docs/lpv.md): when an --angle has more
than one value (a list 0,90,180 or a range START:STOP:STEP, degrees, STOP
included when on the grid), linearize writes OUT/lpv.json and OUT/lpv.mat
(A(:,:,k), B, C, D over the grid points k in one state basis, angles_deg,
the error of linear interpolation at the midpoints on the --bode-range grid)
instead of linear.json / linear.mat; --reduce-order N adds the reduced set
(one balanced projection from the Gramians summed over the grid) with the
error of each point. --campbell adds OUT/campbell.csv (angle_deg, branch,
frequency_hz, mac_to_previous, mode): the free-free system modes over the
grid of one appendage, each branch following its mode shape (MAC).

Example:
    dasfa linearize examples/dasfa2/model.toml --angle array_py=30 --input torque \\
        --input force_z@array_py:106 --output attitude --output rate@truss_module:120 -o out/lin
    dasfa linearize examples/dasfa2/model.toml --bode torque_z:attitude_z \\
        --bode-range 0.01,100,400 -o out/bode
    dasfa linearize examples/dasfa2/model.toml --angle array_py=0:180:30 \\
        --reduce-order 20 --campbell -o out/lpv";

#[derive(Args)]
pub struct LinearizeArgs {
    /// The model description (model.toml).
    pub model: PathBuf,
    /// Output directory (created if needed).
    #[arg(short, long, default_value = "out")]
    pub out: PathBuf,
    /// Hinge angle: NAME=DEGREES (repeatable; overrides [linear].angles); a
    /// list NAME=0,90,180 or a range NAME=0:360:30 gives a model set (OUT/lpv.json, OUT/lpv.mat).
    #[arg(long = "angle", value_name = "NAME=DEG", value_parser = AngleGrid::from_str)]
    pub angles: Vec<AngleGrid>,
    /// With a grid of angles: also the reduced set of N states (rigid ones included), one projection for all points.
    #[arg(long = "reduce-order", value_name = "N")]
    pub reduce_order: Option<usize>,
    /// With a grid over one appendage: also OUT/campbell.csv, the free-free system frequencies
    /// over the grid with the modes tracked by shape (MAC).
    #[arg(long)]
    pub campbell: bool,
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
    let is_set = args.angles.iter().any(|g| g.angles.len() > 1);
    if is_set && !args.bode.is_empty() {
        return Err(usage(
            "--bode needs one value per --angle (a model set reports its interpolation errors on the --bode-range grid instead)".into(),
        ));
    }
    if !is_set && args.campbell {
        return Err(usage(
            "--campbell needs an --angle with several values (NAME=0:180:10)".into(),
        ));
    }
    let varying: Vec<&AngleGrid> = args.angles.iter().filter(|g| g.angles.len() > 1).collect();
    if args.campbell && varying.len() != 1 {
        return Err(usage(format!(
            "--campbell is along one appendage's angles; {} --angle options have several values",
            varying.len()
        )));
    }
    if !is_set && args.reduce_order.is_some() {
        return Err(usage(
            "--reduce-order is for a model set (an --angle with several values); for one model use `dasfa reduce`".into(),
        ));
    }
    let study = Study::load(&args.model)?;
    let mut cfg = study.linear_config()?;
    args.channels.apply(&mut cfg.options)?;
    if is_set {
        return run_set(args, &study, &cfg.options);
    }
    let overrides: Vec<AngleOverride> = args
        .angles
        .iter()
        .map(|g| AngleOverride {
            name: g.name.clone(),
            angle: g.angles[0],
        })
        .collect();
    let angles = study.angles(Stage::Linearize, &overrides)?;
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

/// A model set over the grid of `--angle` (the angles of `[linear].angles`
/// under every appendage the grid does not name).
fn run_set(
    args: &LinearizeArgs,
    study: &Study,
    options: &dasfa_core::linear::LinearOptions,
) -> Result<(), CliError> {
    let r = args.bode_range;
    let lpv = LpvOptions {
        reduce_order: args.reduce_order,
        residualize: false,
        frequencies_hz: log_grid(r.fmin_hz, r.fmax_hz, r.n),
        midpoints: true,
    };
    // the appendages without a grid at the [linear] angles: as one-point grids
    let base = study.angles(Stage::Linearize, &[])?;
    let grid = grid_at(study, &base, &args.angles);
    let set = LpvSet::new(study, &grid, options, &lpv)?;
    let campbell = match grid.iter().find(|g| args.campbell && g.angles.len() > 1) {
        Some(g) => {
            let mut at = base.clone();
            for o in grid.iter().filter(|o| o.angles.len() == 1) {
                if let Some(i) = study.spacecraft().appendage_index(&o.name) {
                    at[i] = o.angles[0];
                }
            }
            Some(CampbellDiagram::new(study, &at, g)?)
        }
        None => None,
    };
    let jpath = args.out.join("lpv.json");
    let mpath = args.out.join("lpv.mat");
    let cpath = args.out.join("campbell.csv");
    let mut outputs = OutputSet::new();
    outputs.write_bytes(&jpath, json::to_text(&jpath, &set.to_json())?.as_bytes())?;
    outputs.write_bytes(&mpath, &set.mat_bytes()?)?;
    if let Some(c) = &campbell {
        outputs.write_bytes(&cpath, c.csv().as_bytes())?;
    }
    outputs.commit()?;
    if !args.quiet {
        let m = &set.models[0];
        println!(
            "{}: {} models over {} ({} states, {} inputs, {} outputs, one state basis)",
            set.model,
            set.len(),
            set.grid
                .iter()
                .map(|g| format!("{} ({} angles)", g.name, g.angles.len()))
                .collect::<Vec<_>>()
                .join(" x "),
            m.n_states(),
            m.n_inputs(),
            m.n_outputs()
        );
        if let Some(w) = set
            .midpoints
            .iter()
            .max_by(|a, b| a.response_error.total_cmp(&b.response_error))
        {
            println!(
                "linear interpolation at {} midpoints: largest response error {:.3e} of the peak (at {:.4} Hz, midpoint {} = {:.3} deg; pointwise {:.3e}); A error up to {:.3e}",
                set.midpoints.len(),
                w.response_error,
                w.at_hz,
                w.axis,
                set.hinge_names
                    .iter()
                    .position(|h| *h == w.axis)
                    .map(|h| w.angles[h].to_degrees())
                    .unwrap_or(f64::NAN),
                w.pointwise_error,
                set.midpoints
                    .iter()
                    .map(|p| p.matrix_errors[0])
                    .fold(0.0, f64::max)
            );
            println!(
                "interpolating the second-order matrices (M, D, K, B_u, C_q, C_v, C_a) instead: largest response error {:.3e} of the peak",
                set.midpoints
                    .iter()
                    .map(|p| p.second_order_error)
                    .fold(0.0, f64::max)
            );
        }
        if let Some(red) = &set.reduced {
            println!(
                "reduced set: {} states (one projection from the Gramians summed over the grid)",
                red.order
            );
            println!(
                "   {:>4}  {:>12}  {:>12}  {:>12}  {:>14}  {:>14}",
                "k", "rel. error", "H-inf error", "own BT error", "own BT bound", "max Re(pole)"
            );
            for (k, e) in red.errors.iter().enumerate() {
                println!(
                    "   {:>4}  {:>12.3e}  {:>12.3e}  {:>12.3e}  {:>14.3e}  {:>14.3e}{}",
                    k + 1,
                    e.relative,
                    e.hinf_error,
                    e.pointwise_error,
                    e.pointwise_bound,
                    e.max_real_pole,
                    if e.max_real_pole >= 0.0 {
                        "  UNSTABLE"
                    } else {
                        ""
                    }
                );
            }
            for n in &red.notes {
                println!("   note: {n}");
            }
        }
        if let Some(c) = &campbell {
            println!(
                "Campbell diagram: {} branches over {} angles of {}; smallest MAC to the previous angle {:.4}",
                c.n_branches(),
                c.angles.len(),
                c.appendage,
                c.mac_to_previous
                    .iter()
                    .skip(1)
                    .flatten()
                    .fold(1.0f64, |a, &b| a.min(b))
            );
            println!("wrote {}", cpath.display());
        }
        println!("wrote {} and {}", jpath.display(), mpath.display());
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
