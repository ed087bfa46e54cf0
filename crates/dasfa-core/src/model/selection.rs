//! Component-level mode selection (docs/theory.md section 6, component level).
//!
//! Criteria combine by union: modes below `max_frequency_hz`, modes within
//! `near_tolerance` (relative) of a `keep_near_hz` frequency, an explicit
//! `list` of mode ids, the first `count` modes, and inertia completeness.
//!
//! Inertia completeness (docs/theory.md section 8.5): per axis `a`, the
//! effective-mass fraction of mode `k` about the clamp is `L_ak^2 / m_free`
//! (translation) or `H_ak^2 / J_free,aa` (rotation); the fractions of all the
//! modes of the discretised model add up to 1 on every axis. The criterion
//! keeps, on each axis, modes in decreasing order of their effective mass on
//! that axis until the target is reached (counting what the other criteria
//! already keep), then drops again, smallest first, any mode it added that
//! no axis needs: the result reaches every target and no added mode can be
//! removed. When even all the extracted modes fall short, the error names the
//! axis and the fraction they give.

use nalgebra::Vector3;

use super::spacecraft::ModeSelection;
use crate::modal::{Invariants, ModalData};

/// A component-level truncation criterion (model.toml `modes = {...}`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ModeCriterion {
    /// Keep modes at or below this frequency, Hz.
    pub max_frequency_hz: Option<f64>,
    /// Also keep modes near these excitation frequencies, Hz.
    pub keep_near_hz: Vec<f64>,
    /// Relative half-width of the `keep_near_hz` bands (default 0.1).
    pub near_tolerance: Option<f64>,
    /// Inertia-completeness targets (translation, rotation), fractions per axis
    /// (0 = no target on that kind of axis).
    pub completeness: Option<(f64, f64)>,
    /// Explicit 1-based mode ids to keep.
    pub list: Option<Vec<u32>>,
    /// Keep the first `count` modes.
    pub count: Option<usize>,
}

/// Axis names in the order of the effective-mass fractions.
pub const AXES: [&str; 6] = [
    "x translation",
    "y translation",
    "z translation",
    "x rotation",
    "y rotation",
    "z rotation",
];

impl ModeCriterion {
    /// True when no criterion is set (all modes kept).
    pub fn is_all(&self) -> bool {
        *self == ModeCriterion::default()
    }

    /// Text form for reports.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if let Some(f) = self.max_frequency_hz {
            parts.push(format!("max_frequency_hz = {f}"));
        }
        if !self.keep_near_hz.is_empty() {
            parts.push(format!(
                "keep_near_hz = {:?} (tolerance {})",
                self.keep_near_hz,
                self.near_tolerance.unwrap_or(0.1)
            ));
        }
        if let Some((t, r)) = self.completeness {
            parts.push(format!("completeness translation {t}, rotation {r}"));
        }
        if let Some(l) = &self.list {
            parts.push(format!("list = {l:?}"));
        }
        if let Some(c) = self.count {
            parts.push(format!("count = {c}"));
        }
        if parts.is_empty() {
            "all".into()
        } else {
            parts.join(", ")
        }
    }
}

/// Per-mode effective-mass fractions (about the invariants' reference
/// point) and whether each axis has mass / inertia to represent.
fn fractions_of(inv: &Invariants) -> (Vec<[f64; 6]>, [bool; 6]) {
    let comp = inv.completeness();
    let mut has = [false; 6];
    let scale = inv.J_free.trace().abs().max(f64::MIN_POSITIVE);
    for (a, h) in has.iter_mut().enumerate() {
        *h = if a < 3 {
            inv.m_free > 0.0
        } else {
            inv.J_free[(a - 3, a - 3)] > 1e-12 * scale
        };
    }
    (comp.mode_fractions, has)
}

/// The invariants of all the modes of `data` about `reference`, as
/// [`select_modes_with`] and [`selection_report_with`] take them (an error
/// message when they cannot be formed).
pub(crate) fn all_mode_invariants(
    data: &ModalData,
    reference: &Vector3<f64>,
) -> Result<Invariants, String> {
    data.invariants(reference).map_err(|e| e.to_string())
}

/// Choose modes of `data` by `crit`; `reference` is the clamp point that
/// completeness is measured about. Returns the kept 0-based indices (ascending)
/// or a message saying why the criterion cannot be met.
pub fn select_modes(
    data: &ModalData,
    crit: &ModeCriterion,
    reference: &Vector3<f64>,
) -> Result<Vec<usize>, String> {
    if crit.completeness.is_none() {
        return select_modes_with(data, crit, &Err(String::new()));
    }
    select_modes_with(data, crit, &all_mode_invariants(data, reference))
}

/// [`select_modes`] with the component's invariants over all its modes
/// already formed (only a completeness criterion reads them).
pub(crate) fn select_modes_with(
    data: &ModalData,
    crit: &ModeCriterion,
    all: &Result<Invariants, String>,
) -> Result<Vec<usize>, String> {
    let n = data.n_modes();
    if crit.is_all() {
        return Ok((0..n).collect());
    }
    let mut keep = vec![false; n];
    let ids: Vec<u32> = if data.mode_ids.is_empty() {
        (1..=n as u32).collect()
    } else {
        data.mode_ids.clone()
    };
    if let Some(fmax) = crit.max_frequency_hz {
        for (k, f) in data.frequencies_hz.iter().enumerate() {
            if *f <= fmax {
                keep[k] = true;
            }
        }
    }
    let tol = crit.near_tolerance.unwrap_or(0.1);
    for fe in &crit.keep_near_hz {
        for (k, f) in data.frequencies_hz.iter().enumerate() {
            if (f - fe).abs() <= tol * fe.abs() {
                keep[k] = true;
            }
        }
    }
    if let Some(list) = &crit.list {
        for id in list {
            let k = ids.iter().position(|x| x == id).ok_or_else(|| {
                format!(
                    "mode {id} is not among the component's modes (ids {}..{})",
                    ids.first().unwrap_or(&0),
                    ids.last().unwrap_or(&0)
                )
            })?;
            keep[k] = true;
        }
    }
    if let Some(c) = crit.count {
        if c > n {
            return Err(format!("count = {c} but the component has {n} modes"));
        }
        keep.iter_mut().take(c).for_each(|x| *x = true);
    }
    if let Some((tt, tr)) = crit.completeness {
        let (frac, has) = fractions_of(all.as_ref().map_err(|e| e.clone())?);
        let target = |a: usize| if a < 3 { tt } else { tr };
        let sum = |keep: &[bool], a: usize| -> f64 {
            (0..n).filter(|&k| keep[k]).map(|k| frac[k][a]).sum()
        };
        let all = vec![true; n];
        for a in 0..6 {
            if !has[a] || target(a) <= 0.0 {
                continue;
            }
            let total = sum(&all, a);
            if total + 1e-12 < target(a) {
                return Err(format!(
                    "inertia completeness {} cannot be reached on the {} axis: all {n} modes give {total:.4}; extract more modes in the FE run",
                    target(a),
                    AXES[a]
                ));
            }
        }
        let fixed = keep.clone();
        // (sort key, mode) pairs: the index breaks ties, so the order is the
        // one a stable sort by the key alone gives
        let mut order: Vec<(f64, usize)> = Vec::with_capacity(n);
        for a in 0..6 {
            if !has[a] || target(a) <= 0.0 {
                continue;
            }
            order.clear();
            order.extend((0..n).map(|k| (frac[k][a], k)));
            // decreasing effective mass on axis a
            order.sort_unstable_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
            let mut acc = sum(&keep, a);
            for &(f, k) in &order {
                if acc + 1e-12 >= target(a) {
                    break;
                }
                if !keep[k] {
                    keep[k] = true;
                    acc += f;
                }
            }
        }
        // prune: drop added modes (smallest largest-fraction first) no axis needs
        order.clear();
        order.extend(
            (0..n)
                .filter(|&k| keep[k] && !fixed[k])
                .map(|k| (frac[k].iter().fold(0.0f64, |m, v| m.max(*v)), k)),
        );
        order.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        for &(_, k) in &order {
            keep[k] = false;
            let ok =
                (0..6).all(|a| !has[a] || target(a) <= 0.0 || sum(&keep, a) + 1e-12 >= target(a));
            if !ok {
                keep[k] = true;
            }
        }
    }
    let kept: Vec<usize> = (0..n).filter(|&k| keep[k]).collect();
    if kept.is_empty() {
        return Err(format!(
            "the criterion ({}) keeps no mode; the lowest mode is at {:.4} Hz",
            crit.describe(),
            data.frequencies_hz.first().copied().unwrap_or(0.0)
        ));
    }
    Ok(kept)
}

/// The report of a selection: kept and dropped modes with their frequencies
/// and effective-mass fractions about `reference`, and the completeness reached.
pub fn selection_report(
    data: &ModalData,
    kept: &[usize],
    crit: &ModeCriterion,
    reference: &Vector3<f64>,
) -> ModeSelection {
    selection_report_with(data, kept, crit, &all_mode_invariants(data, reference))
}

/// [`selection_report`] with the component's invariants over all its
/// modes already formed.
pub(crate) fn selection_report_with(
    data: &ModalData,
    kept: &[usize],
    crit: &ModeCriterion,
    all: &Result<Invariants, String>,
) -> ModeSelection {
    let n = data.n_modes();
    let id = |k: usize| data.mode_ids.get(k).copied().unwrap_or(k as u32 + 1);
    let dropped: Vec<usize> = (0..n).filter(|k| !kept.contains(k)).collect();
    let frac = all.as_ref().ok().map(|inv| fractions_of(inv).0);
    let sum = |f: &[[f64; 6]], ks: &[usize]| {
        let mut s = [0.0; 6];
        for &k in ks {
            for a in 0..6 {
                s[a] += f[k][a];
            }
        }
        s
    };
    let all: Vec<usize> = (0..n).collect();
    ModeSelection {
        criterion: crit.describe(),
        kept: kept.iter().map(|&k| id(k)).collect(),
        dropped: dropped.iter().map(|&k| id(k)).collect(),
        dropped_frequencies_hz: dropped.iter().map(|&k| data.frequencies_hz[k]).collect(),
        kept_frequencies_hz: kept.iter().map(|&k| data.frequencies_hz[k]).collect(),
        kept_effective_mass_fraction: frac
            .as_ref()
            .map(|f| kept.iter().map(|&k| f[k]).collect())
            .unwrap_or_default(),
        dropped_effective_mass_fraction: frac
            .as_ref()
            .map(|f| dropped.iter().map(|&k| f[k]).collect())
            .unwrap_or_default(),
        completeness_target: crit.completeness.map(|(t, r)| [t, r]),
        completeness_reached: frac.as_ref().map(|f| sum(f, kept)),
        completeness_all_modes: frac.as_ref().map(|f| sum(f, &all)),
    }
}
