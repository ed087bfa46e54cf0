//! The readable summary `dasfa build` prints.

use dasfa_core::assembly::{Assembler, HingeRotationEffect, SystemModel, SystemModes};

pub fn print_summary(
    asm: &Assembler,
    model: &SystemModel,
    modes: &SystemModes,
    effect: Option<&HingeRotationEffect>,
) {
    let sc = &asm.spacecraft;
    println!(
        "model `{}`: {} DOFs, total mass {:.3} kg, hinge_rotation = {}",
        model.name, model.layout.n, model.total_mass, model.hinge_rotation
    );
    let o = model.reference_point;
    println!(
        "reference point O = [{:.4}, {:.4}, {:.4}] m in B",
        o.x, o.y, o.z
    );
    let comps = asm.completeness();
    let mut k = 0;
    if let Some(b) = &sc.body {
        component(
            &comps[k].0,
            "body",
            &b.data.frequencies_hz,
            &comps[k].1,
            &b.selection.criterion,
            b.selection.dropped.len(),
            &b.data.notes,
        );
        k += 1;
    }
    for a in &sc.appendages {
        component(
            &comps[k].0,
            "appendage",
            &a.data.frequencies_hz,
            &comps[k].1,
            &a.selection.criterion,
            a.selection.dropped.len(),
            &a.data.notes,
        );
        k += 1;
    }
    let f = &modes.frequencies_hz;
    println!(
        "system modes (free-free): {} rigid-body, first elastic frequencies [Hz]:",
        modes.n_rigid
    );
    let elastic: Vec<String> = f
        .iter()
        .skip(modes.n_rigid)
        .take(10)
        .map(|x| format!("{x:.4}"))
        .collect();
    println!("  {}", elastic.join("  "));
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
    let cf: Vec<String> = modes
        .constrained
        .frequencies_hz
        .iter()
        .take(10)
        .map(|x| format!("{x:.4}"))
        .collect();
    println!("core-fixed modes [Hz]: {}", cf.join("  "));
}

fn component(
    name: &str,
    kind: &str,
    f: &[f64],
    c: &dasfa_core::modal::Completeness,
    crit: &str,
    dropped: usize,
    notes: &[String],
) {
    println!(
        "{kind} `{name}`: {} modes kept ({crit}; {dropped} dropped)",
        f.len()
    );
    for n in notes {
        println!("   note: {n}");
    }
    println!("   mode   freq [Hz]   eff. mass fraction  Tx     Ty     Tz     Rx     Ry     Rz");
    for (k, (fk, m)) in f.iter().zip(&c.mode_fractions).enumerate().take(12) {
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
        c.translation[0],
        c.translation[1],
        c.translation[2],
        c.rotation[0],
        c.rotation[1],
        c.rotation[2]
    );
}
