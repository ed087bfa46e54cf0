//! The readable summary `dasfa build` prints.

use dasfa_core::assembly::{
    Assembler, ComponentView, ConstrainedModes, HingeRotationEffect, SystemModel, SystemModes,
};
use dasfa_core::reduction::{completeness_shortfalls, CompletenessShortfall, COMPLETENESS_TARGET};

pub fn print_summary(
    asm: &Assembler,
    model: &SystemModel,
    modes: &SystemModes,
    effect: Option<&HingeRotationEffect>,
) {
    println!(
        "model `{}`: {} DOFs, total mass {:.3} kg, hinge_rotation = {}",
        model.name, model.layout.n, model.total_mass, model.hinge_rotation
    );
    let o = model.reference_point;
    println!(
        "reference point O = [{:.4}, {:.4}, {:.4}] m in B",
        o.x, o.y, o.z
    );
    let short = completeness_shortfalls(asm, COMPLETENESS_TARGET);
    for c in asm.components() {
        component(&c, &short);
    }
    let f = &modes.frequencies_hz;
    let elastic: Vec<String> = f
        .iter()
        .skip(modes.n_rigid)
        .take(10)
        .map(|x| format!("{x:.4}"))
        .collect();
    if elastic.is_empty() {
        println!(
            "system modes (free-free): {} rigid-body, no elastic modes",
            modes.n_rigid
        );
    } else {
        println!(
            "system modes (free-free): {} rigid-body, first elastic frequencies [Hz]:",
            modes.n_rigid
        );
        println!("  {}", elastic.join("  "));
    }
    if let Some(e) = effect {
        let worst = e
            .relative_difference
            .iter()
            .take(10)
            .fold(0.0f64, |m, x| m.max(x.abs()));
        let d: Vec<String> = e
            .relative_difference
            .iter()
            .take(10)
            .map(|x| format!("{:+.2}%", 100.0 * x))
            .collect();
        println!(
            "with hinge_rotation = {} the first elastic frequencies move by: {} (largest {:.2}%)",
            e.alternative,
            d.join(" "),
            100.0 * worst
        );
    }
    core_fixed_table(&modes.constrained);
}

/// Rows of the core-fixed table: the first modes, then only those that carry
/// at least [`CORE_FIXED_MIN_FRACTION`] on some axis, up to this many rows.
const CORE_FIXED_ROWS: usize = 20;
/// Modes past the first [`CORE_FIXED_FIRST`] are listed when their largest
/// fraction reaches this.
const CORE_FIXED_MIN_FRACTION: f64 = 0.01;
/// Modes always listed (ascending frequency).
const CORE_FIXED_FIRST: usize = 10;

/// The core-fixed effective-mass table (what AOCS engineers read first):
/// per mode the fraction of the spacecraft's rigid mass on each axis, and
/// the cumulative fraction.
fn core_fixed_table(c: &ConstrainedModes) {
    let n = c.frequencies_hz.len();
    if n == 0 {
        println!("core-fixed modes: none (the model has no flexible coordinates)");
        return;
    }
    let m = &c.rigid_mass;
    println!(
        "core-fixed modes (core held, v = omega = 0): {n} modes; effective mass about O as a fraction of m = {:.3} kg (Tx Ty Tz) and J_O = diag({:.4e}, {:.4e}, {:.4e}) kg m^2 (Rx Ry Rz)",
        m[0], m[3], m[4], m[5]
    );
    let f = &c.effective_mass_fraction;
    let cum = c.cumulative_fraction();
    println!(
        "   mode   freq [Hz]    Tx     Ty     Tz     Rx     Ry     Rz   | cumulative  Tx     Ty     Tz     Rx     Ry     Rz"
    );
    let row = |k: usize| -> String {
        let a: Vec<String> = (0..6).map(|a| format!("{:.3}", f[(k, a)])).collect();
        let b: Vec<String> = (0..6).map(|a| format!("{:.3}", cum[(k, a)])).collect();
        format!(
            "   {:>4} {:>11.4}  {}  |             {}",
            k + 1,
            c.frequencies_hz[k],
            a.join("  "),
            b.join("  ")
        )
    };
    let mut shown = 0;
    let mut last = None;
    for k in 0..n {
        let big = (0..6).any(|a| f[(k, a)] >= CORE_FIXED_MIN_FRACTION);
        if shown < CORE_FIXED_ROWS && (k < CORE_FIXED_FIRST || big) {
            if let Some(l) = last {
                if k > l + 1 {
                    println!(
                        "   ...  ({} modes below {CORE_FIXED_MIN_FRACTION} on every axis)",
                        k - l - 1
                    );
                }
            }
            println!("{}", row(k));
            shown += 1;
            last = Some(k);
        }
    }
    if last != Some(n - 1) {
        println!("   ... {} more modes not listed", n - 1 - last.unwrap_or(0));
    }
    let all: Vec<String> = (0..6).map(|a| format!("{:.3}", cum[(n - 1, a)])).collect();
    println!(
        "   all {n} modes: {}   (1 - this: the share held by the core)",
        all.join("  ")
    );
}

/// One component's block: kept modes, notes, effective-mass fractions,
/// completeness about its clamp grid and what would raise a short axis.
fn component(c: &ComponentView<'_>, short: &[CompletenessShortfall]) {
    let (name, kind, f) = (c.name, c.kind.name(), &c.data.frequencies_hz);
    let (crit, dropped) = (&c.selection.criterion, c.selection.dropped.len());
    let comp = c.completeness();
    println!(
        "{kind} `{name}`: {} modes kept ({crit}; {dropped} dropped)",
        f.len()
    );
    for n in &c.data.notes {
        println!("   note: {n}");
    }
    println!("   mode   freq [Hz]   eff. mass fraction  Tx     Ty     Tz     Rx     Ry     Rz");
    for (k, (fk, m)) in f.iter().zip(&comp.mode_fractions).enumerate().take(12) {
        println!(
            "   {:>4} {:>11.4}                     {:.3}  {:.3}  {:.3}  {:.3}  {:.3}  {:.3}",
            k + 1,
            fk,
            m[0],
            m[1],
            m[2],
            m[3],
            m[4],
            m[5]
        );
    }
    if f.len() > 12 {
        println!("   ... {} more", f.len() - 12);
    }
    println!(
        "   completeness: translation {:.4} {:.4} {:.4}   rotation {:.4} {:.4} {:.4}",
        comp.translation[0],
        comp.translation[1],
        comp.translation[2],
        comp.rotation[0],
        comp.rotation[1],
        comp.rotation[2]
    );
    for sh in short.iter().filter(|s| s.component == name) {
        println!(
            "   below {:.2} on {}: {:.4}; {}",
            sh.target,
            sh.axis_name(),
            sh.reached,
            sh.advice()
        );
    }
}
