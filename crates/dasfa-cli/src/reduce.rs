//! `dasfa reduce`: try reduction methods without editing model.toml.

use std::path::PathBuf;

use clap::Args;
use dasfa_core::linear::SecondOrderModel;
use dasfa_core::reduction::{
    format_report, modal_system, reduce, BoundKind, Method, ModalSystem, PairError, Reduction,
};
use dasfa_core::workflow::{ReductionArgs as WfReductionArgs, Stage, Study};

use dasfa_core::io::linear_json::{eigen_frequencies_hz, reduced_linear_json};
use dasfa_core::io::mat::state_space_mat_bytes;
use dasfa_core::io::{check_output_dir, json, OutputSet};

use crate::channels::ChannelArgs;
use crate::CliError;

pub const LONG_ABOUT: &str = "\
Assemble MODEL, build the linear model on the chosen channels (--input,
--output, --translation, as for `dasfa linearize`; else the inputs, outputs and
translation of MODEL's [reduction], else of [linear], else torque at O in and
attitude and rate out), reduce it with one or more system-level methods and
print, side by side,
the order, the error bound, the measured H-infinity error, the largest
peak-relative error over the input/output pairs (max |dG_ij| / max |G_ij|),
the static-gain error, the largest dropped value (a mode cost for modal_cost,
a Hankel value otherwise), the time of each and the largest pointwise relative
error (large near anti-resonances); then each method's full report (--verbose). Order or tolerance
come from the command line, else from MODEL's [reduction] table.

Example:
    dasfa reduce examples/dasfa2/model.toml --order 20
    dasfa reduce examples/dasfa2/model.toml --method balanced,subsystem_balanced \\
        --tolerance 1e-3 --residualize
    dasfa reduce examples/dasfa2/model.toml --order 12 --input force_z@array_py:106 \\
        --output rate_z@array_py:106
    dasfa reduce examples/dasfa2/model.toml --order 20 --method balanced -o out/

With -o OUT and one --method, the reduced model is also written as
OUT/linear.json and OUT/linear.mat (the format of `dasfa linearize`; both
renamed into place together once complete).";

#[derive(Args)]
pub struct ReduceArgs {
    /// The model description (model.toml).
    pub model: PathBuf,
    /// Methods, comma separated: modal_cost, balanced, modal_balanced, subsystem_balanced (default: all).
    #[arg(long, value_delimiter = ',', value_parser = method)]
    pub method: Vec<Method>,
    /// Order of the reduced model (states, rigid-body ones included); replaces [reduction].order / tolerance.
    #[arg(long, conflicts_with = "tolerance")]
    pub order: Option<usize>,
    /// Keep mode pairs whose value exceeds this fraction (0, 1) of the largest; replaces [reduction].order / tolerance.
    #[arg(long, value_parser = fraction)]
    pub tolerance: Option<f64>,
    /// Keep the static gain (residualisation); without it, [reduction].residualize applies.
    #[arg(long)]
    pub residualize: bool,
    /// subsystem_balanced: relative frequency gap (>= 0) that links neighbouring modes; else [reduction].cluster_tolerance.
    #[arg(long, value_parser = gap)]
    pub cluster_tolerance: Option<f64>,
    #[command(flatten)]
    pub channels: ChannelArgs,
    /// Print each method's full report (ranked values with the cut, errors per pair).
    #[arg(short, long)]
    pub verbose: bool,
    /// Write the reduced model (one --method) to OUT/linear.json and OUT/linear.mat, as `dasfa linearize` does.
    #[arg(short, long, value_name = "OUT")]
    pub out: Option<PathBuf>,
}

fn method(s: &str) -> Result<Method, String> {
    Method::from_name(s.trim()).ok_or_else(|| {
        format!("`{s}`: expected modal_cost, balanced, modal_balanced or subsystem_balanced")
    })
}

fn fraction(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(t) if t.is_finite() && t > 0.0 && t < 1.0 => Ok(t),
        _ => Err(format!("`{s}`: expected a relative value in (0, 1)")),
    }
}

fn gap(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(t) if t.is_finite() && t >= 0.0 => Ok(t),
        _ => Err(format!("`{s}`: expected a relative frequency gap >= 0")),
    }
}

pub fn run(args: &ReduceArgs) -> Result<(), CliError> {
    let study = Study::load(&args.model)?;
    let rargs = WfReductionArgs {
        method: None,
        order: args.order,
        tolerance: args.tolerance,
        residualize: args.residualize.then_some(true),
        cluster_tolerance: args.cluster_tolerance,
    };
    if study.reduction_table().is_none() && args.order.is_none() && args.tolerance.is_none() {
        return Err(CliError(dasfa_core::Error::invalid(
            "command line",
            "give --order N or --tolerance X (the model has no [reduction] table)",
        )));
    }
    let specs = study.reduction_specs(&args.method, &rargs)?;
    if let Some(dir) = &args.out {
        if specs.len() != 1 {
            return Err(CliError(dasfa_core::Error::invalid(
                "command line",
                format!(
                    "-o writes one reduced model: give one --method (now {}: {})",
                    specs.len(),
                    specs
                        .iter()
                        .map(|s| s.method.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )));
        }
        check_output_dir(dir)?;
    }
    let angles = study.angles(Stage::Build, &[])?;
    let model = study.at_angles(&angles)?;
    let mut opts = study.reduction_channels()?;
    args.channels.apply(&mut opts)?;
    let som = SecondOrderModel::from_system(study.spacecraft(), &model, &opts)?;
    let sys = modal_system(&som)?;
    let results: Vec<(Method, Result<Reduction, dasfa_core::Error>)> = specs
        .iter()
        .map(|spec| {
            let r = reduce(&sys, spec).and_then(|mut r| {
                r.measure(&sys, None)?;
                Ok(r)
            });
            (spec.method, r)
        })
        .collect();
    print_comparison(&model.name, &sys, &results, args.verbose);
    if let Some(dir) = &args.out {
        match results.into_iter().next() {
            Some((_, Ok(r))) => {
                let doc = reduced_linear_json(&r, &model, study.spacecraft(), opts.translation);
                let freqs = eigen_frequencies_hz(&r.model.A);
                let (jpath, mpath) = (dir.join("linear.json"), dir.join("linear.mat"));
                let mut outputs = OutputSet::new();
                outputs.write_bytes(&jpath, json::to_text(&jpath, &doc)?.as_bytes())?;
                outputs.write_bytes(&mpath, &state_space_mat_bytes(&r.model, &freqs)?)?;
                outputs.commit()?;
                println!("wrote {} and {}", jpath.display(), mpath.display());
            }
            Some((_, Err(e))) => return Err(CliError(e)),
            None => {}
        }
    }
    Ok(())
}

/// What the summary's pointwise row means (printed under the table).
pub const POINTWISE_NOTE: &str = "(*) largest pointwise |dG_ij| / |G_ij| over the pairs and the grid: it peaks near a channel's anti-resonances, where |G_ij| is small; the peak-relative error max |dG_ij| / max |G_ij| is the figure to read";

/// The largest of a per-pair figure over the pairs, formatted.
fn pair_max(r: &Reduction, f: fn(&PairError) -> Option<f64>) -> String {
    r.report
        .measured
        .as_ref()
        .map(|m| {
            let v = m.pairs.iter().filter_map(f).fold(f64::NAN, f64::max);
            if v.is_nan() {
                "-".into()
            } else {
                format!("{v:.3e}")
            }
        })
        .unwrap_or_default()
}

/// The side-by-side table of `results`, then each failure and (`verbose`) each report.
fn print_comparison(
    name: &str,
    sys: &ModalSystem,
    results: &[(Method, Result<Reduction, dasfa_core::Error>)],
    verbose: bool,
) {
    let f = sys.frequencies_hz();
    let elastic = match (f.first(), f.last()) {
        (Some(lo), Some(hi)) => format!("{} elastic modes {lo:.4}..{hi:.4} Hz", f.len()),
        _ => "no elastic modes (nothing to reduce)".into(),
    };
    println!(
        "model `{name}`: {} states ({} rigid-body), {elastic}",
        2 * (sys.n_rigid + sys.n_flex()),
        2 * sys.n_rigid,
    );
    println!(
        "inputs: {}\noutputs: {}",
        sys.input_names.join(", "),
        sys.output_names.join(", ")
    );
    let w = 20;
    let mut head = format!("{:<26}", "");
    for (m, _) in results {
        head.push_str(&format!("{:>w$}", m.name()));
    }
    println!("{head}");
    type Row = fn(&Reduction) -> String;
    let rows: [(&str, Row); 9] = [
        ("order", |r| r.report.order.to_string()),
        ("error bound", |r| match r.report.error_bound {
            Some(b) => format!(
                "{b:.3e}{}",
                if r.report.bound_kind == BoundKind::Estimate {
                    " (est)"
                } else {
                    ""
                }
            ),
            None => "-".into(),
        }),
        ("measured H-inf error", |r| {
            r.report
                .measured
                .as_ref()
                .map(|m| format!("{:.3e}", m.hinf_error))
                .unwrap_or_default()
        }),
        ("  at [Hz]", |r| {
            r.report
                .measured
                .as_ref()
                .map(|m| format!("{:.4}", m.hinf_at_hz))
                .unwrap_or_default()
        }),
        ("peak rel. error (pairs)", |r| {
            pair_max(r, |p| p.peak_relative_error)
        }),
        ("static-gain error", |r| {
            r.report
                .measured
                .as_ref()
                .map(|m| format!("{:.3e}", m.dc_gain_error))
                .unwrap_or_default()
        }),
        ("largest dropped value", |r| {
            r.report
                .largest_dropped_value()
                .map(|v| format!("{v:.3e}"))
                .unwrap_or_else(|| "-".into())
        }),
        ("time [ms]", |r| format!("{:.2}", 1e3 * r.report.seconds)),
        ("pointwise rel. error (*)", |r| {
            pair_max(r, |p| p.max_relative_error)
        }),
    ];
    for (name, f) in rows {
        let mut line = format!("{name:<26}");
        for (_, r) in results {
            let cell = match r {
                Ok(r) => f(r),
                Err(_) => "failed".into(),
            };
            line.push_str(&format!("{cell:>w$}"));
        }
        println!("{line}");
    }
    println!("{POINTWISE_NOTE}");
    let mut order_notes: Vec<&String> = Vec::new();
    for n in results
        .iter()
        .filter_map(|(_, r)| r.as_ref().ok())
        .flat_map(|r| r.report.order_notes())
    {
        if !order_notes.contains(&n) {
            order_notes.push(n);
        }
    }
    for n in order_notes {
        println!("note: {n}");
    }
    for (m, r) in results {
        match r {
            Err(e) => println!("{}: {e}", m.name()),
            Ok(r) if verbose => print!("\n{}", format_report(&r.report)),
            Ok(_) => {}
        }
    }
}
