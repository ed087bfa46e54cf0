//! `dasfa reduce`: try reduction methods without editing model.toml.

use std::path::PathBuf;

use clap::Args;
use dasfa_core::assembly::Assembler;
use dasfa_core::linear::SecondOrderModel;
use dasfa_core::model::load_model;
use dasfa_core::reduction::{
    format_report, modal_system, parse_options, parse_spec, reduce, Cut, Method, PairError,
    Reduction, ReductionSpec,
};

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
    dasfa reduce model.toml --order 20
    dasfa reduce model.toml --method balanced,subsystem_balanced --tolerance 1e-3 --residualize
    dasfa reduce model.toml --order 12 --input hinge_torque:array_py --output rate_z@array_py:108";

#[derive(Args)]
pub struct ReduceArgs {
    /// The model description (model.toml).
    pub model: PathBuf,
    /// Methods, comma separated: modal_cost, balanced, modal_balanced, subsystem_balanced (default: all).
    #[arg(long, value_delimiter = ',')]
    pub method: Vec<String>,
    /// Order of the reduced model (states, rigid-body ones included).
    #[arg(long, conflicts_with = "tolerance")]
    pub order: Option<usize>,
    /// Keep mode pairs whose value exceeds this fraction of the largest.
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// Keep the static gain (residualisation).
    #[arg(long)]
    pub residualize: bool,
    /// subsystem_balanced: relative frequency gap that links neighbouring modes.
    #[arg(long)]
    pub cluster_tolerance: Option<f64>,
    #[command(flatten)]
    pub channels: ChannelArgs,
    /// Print each method's full report (ranked values with the cut, errors per pair).
    #[arg(short, long)]
    pub verbose: bool,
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

fn usage(msg: String) -> CliError {
    CliError(dasfa_core::Error::invalid("command line", msg))
}

pub fn run(args: &ReduceArgs) -> Result<(), CliError> {
    let doc = load_model(&args.model)?;
    let from_file = match &doc.reduction {
        Some(t) => Some(parse_spec(t, &doc.path)?),
        None => None,
    };
    let cut = match (args.order, args.tolerance) {
        (Some(o), _) => Cut::Order(o),
        (None, Some(t)) => {
            if !(t.is_finite() && t > 0.0 && t < 1.0) {
                return Err(usage(format!(
                    "--tolerance {t}: expected a relative value in (0, 1)"
                )));
            }
            Cut::Tolerance(t)
        }
        (None, None) => match &from_file {
            Some(s) => s.cut,
            None => {
                return Err(usage(
                    "give --order N or --tolerance X (the model has no [reduction] table)".into(),
                ))
            }
        },
    };
    let methods: Vec<Method> = if args.method.is_empty() {
        Method::ALL.to_vec()
    } else {
        args.method
            .iter()
            .map(|m| {
                Method::from_name(m.trim()).ok_or_else(|| usage(format!("--method `{m}`: expected modal_cost, balanced, modal_balanced or subsystem_balanced")))
            })
            .collect::<Result<_, _>>()?
    };
    if let Some(t) = args.cluster_tolerance {
        if !(t.is_finite() && t >= 0.0) {
            return Err(usage(format!("--cluster-tolerance {t}: expected >= 0")));
        }
    }
    let sc = &doc.spacecraft;
    let asm = Assembler::new(sc)?;
    let model = asm.assemble()?;
    let mut opts = parse_options(doc.reduction.as_ref(), doc.linear.as_ref(), &doc.path)?;
    args.channels.apply(&mut opts)?;
    let som = SecondOrderModel::from_system(sc, &model, &opts)?;
    let sys = modal_system(&som)?;
    let mut results: Vec<(Method, Result<Reduction, dasfa_core::Error>)> = Vec::new();
    for m in methods {
        let spec = ReductionSpec {
            method: m,
            cut,
            cluster_tolerance: if m == Method::SubsystemBalanced {
                args.cluster_tolerance
                    .or(from_file.as_ref().and_then(|s| s.cluster_tolerance))
            } else {
                None
            },
            residualize: args.residualize
                || from_file.as_ref().is_some_and(|s| {
                    s.residualize && args.order.is_none() && args.tolerance.is_none()
                }),
        };
        let r = reduce(&sys, &spec).and_then(|mut r| {
            r.measure(&sys, None)?;
            Ok(r)
        });
        results.push((m, r));
    }
    let f = sys.frequencies_hz();
    let elastic = match (f.first(), f.last()) {
        (Some(lo), Some(hi)) => format!("{} elastic modes {lo:.4}..{hi:.4} Hz", f.len()),
        _ => "no elastic modes (nothing to reduce)".into(),
    };
    println!(
        "model `{}`: {} states ({} rigid-body), {elastic}",
        model.name,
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
    for (m, _) in &results {
        head.push_str(&format!("{:>w$}", m.name()));
    }
    println!("{head}");
    type Row = fn(&Reduction) -> String;
    let rows: [(&str, Row); 9] = [
        ("order", |r| r.report.order.to_string()),
        ("error bound", |r| match r.report.error_bound {
            Some(b) => format!(
                "{b:.3e}{}",
                if r.report.bound_kind == "estimate" {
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
        for (_, r) in &results {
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
    for (m, r) in &results {
        match r {
            Err(e) => println!("{}: {e}", m.name()),
            Ok(r) if args.verbose => print!("\n{}", format_report(&r.report)),
            Ok(_) => {}
        }
    }
    Ok(())
}
