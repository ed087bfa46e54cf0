//! Component completeness against the usual target (user guide section 2:
//! 90-95 % inertia completeness per axis), and what would raise an axis that
//! falls short: the dropped modes of the modal file that reach the target,
//! or, when even all the file's modes fall short, a longer FE run.
//!
//! Per axis `a` the completeness of the kept modes is
//! `sum_k L_ak^2 / m_free` (translation) or `sum_k H_ak^2 / J_free,aa`
//! (rotation about the clamp, docs/theory.md section 2); an axis without mass or
//! inertia (`J_free,aa <= 1e-12 tr J_free`, e.g. rotation about the line of a
//! row of point masses) has nothing to represent and is never flagged.

use serde::Serialize;

use crate::assembly::Assembler;
use crate::modal::Invariants;
use crate::model::ModeSelection;

/// The target the build summary checks, per axis (user guide: 90-95 %).
pub const COMPLETENESS_TARGET: f64 = 0.90;

/// Short axis names, in the order of the effective-mass fractions.
pub const AXIS_NAMES: [&str; 6] = ["Tx", "Ty", "Tz", "Rx", "Ry", "Rz"];

/// One axis of one component whose kept modes fall short of the target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompletenessShortfall {
    /// Component name (`[body] name` or `[[appendage]] name`).
    pub component: String,
    /// Axis, 0..6: `Tx, Ty, Tz, Rx, Ry, Rz` ([`AXIS_NAMES`]), about the clamp.
    pub axis: usize,
    /// Completeness of the kept modes on this axis (fraction).
    pub reached: f64,
    /// Completeness of all the modes the modal file holds on this axis
    /// (fraction), when the selection report has it.
    pub all_modes: Option<f64>,
    /// Dropped mode ids, in decreasing effective mass on this axis, that
    /// raise it to the target; empty when the file's modes cannot.
    pub add_modes: Vec<u32>,
    /// Completeness with `add_modes` kept too (fraction).
    pub with_added: f64,
    /// The target (fraction).
    pub target: f64,
}

impl CompletenessShortfall {
    /// The axis name (`Tz`).
    pub fn axis_name(&self) -> &'static str {
        AXIS_NAMES[self.axis]
    }

    /// What would raise the axis, one sentence.
    pub fn advice(&self) -> String {
        if !self.add_modes.is_empty() {
            let ids: Vec<String> = self.add_modes.iter().map(|m| m.to_string()).collect();
            let t = self.target;
            return format!(
                "keeping mode{} {} too gives {:.2} (add {} to `modes`, or use modes = {{ completeness = {t} }})",
                if ids.len() > 1 { "s" } else { "" },
                ids.join(", "),
                self.with_added,
                if ids.len() > 1 { "them" } else { "it" },
            );
        }
        match self.all_modes {
            Some(all) => format!(
                "all the modes of the modal file give {all:.2}: extract more modes in the FE run (a higher upper frequency or more roots on EIGRL) until this axis reaches {:.2}",
                self.target
            ),
            None => format!(
                "extract more modes in the FE run until this axis reaches {:.2}",
                self.target
            ),
        }
    }
}

/// Axes of `inv` that have mass (translation) or inertia (rotation) to represent.
fn axes_with_mass(inv: &Invariants) -> [bool; 6] {
    let scale = inv.J_free.trace().abs().max(f64::MIN_POSITIVE);
    let mut has = [false; 6];
    for (a, h) in has.iter_mut().enumerate() {
        *h = if a < 3 {
            inv.m_free > 0.0
        } else {
            inv.J_free[(a - 3, a - 3)] > 1e-12 * scale
        };
    }
    has
}

/// The shortfalls of one component: `reached` per axis from its kept-mode
/// invariants `inv`, what the dropped modes of `sel` could add.
fn component_shortfalls(
    name: &str,
    inv: &Invariants,
    sel: &ModeSelection,
    target: f64,
) -> Vec<CompletenessShortfall> {
    let c = inv.completeness();
    let reached = [
        c.translation[0],
        c.translation[1],
        c.translation[2],
        c.rotation[0],
        c.rotation[1],
        c.rotation[2],
    ];
    let has = axes_with_mass(inv);
    let mut out = Vec::new();
    for a in 0..6 {
        if !has[a] || reached[a] + 1e-12 >= target {
            continue;
        }
        let mut dropped: Vec<(u32, f64)> = sel
            .dropped
            .iter()
            .zip(&sel.dropped_effective_mass_fraction)
            .map(|(&id, f)| (id, f[a]))
            .collect();
        dropped.sort_by(|x, y| y.1.total_cmp(&x.1));
        let mut acc = reached[a];
        let mut add = Vec::new();
        for (id, f) in dropped {
            if acc + 1e-12 >= target || f <= 0.0 {
                break;
            }
            acc += f;
            add.push(id);
        }
        let reachable = acc + 1e-12 >= target;
        out.push(CompletenessShortfall {
            component: name.to_string(),
            axis: a,
            reached: reached[a],
            all_modes: sel.completeness_all_modes.map(|v| v[a]),
            add_modes: if reachable { add } else { Vec::new() },
            with_added: if reachable { acc } else { reached[a] },
            target,
        });
    }
    out
}

/// Every axis of every component (body first, then the appendages) whose
/// kept modes give less than `target` inertia completeness about the clamp.
pub fn completeness_shortfalls(asm: &Assembler, target: f64) -> Vec<CompletenessShortfall> {
    asm.components()
        .iter()
        .flat_map(|c| component_shortfalls(c.name, c.at_clamp, c.selection, target))
        .collect()
}
