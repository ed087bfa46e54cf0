//! Component-level mode selection (THEORY.md section 6, component level).

use nalgebra::Vector3;

use super::spacecraft::ModeSelection;
use crate::modal::ModalData;

/// A component-level truncation criterion (model.toml `modes = {...}`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ModeCriterion {
    /// Keep modes at or below this frequency, Hz.
    pub max_frequency_hz: Option<f64>,
    /// Also keep modes near these excitation frequencies, Hz.
    pub keep_near_hz: Vec<f64>,
    /// Relative half-width of the `keep_near_hz` bands (default 0.1).
    pub near_tolerance: Option<f64>,
    /// Inertia-completeness targets (translation, rotation), fractions per axis.
    pub completeness: Option<(f64, f64)>,
    /// Explicit 1-based mode ids to keep.
    pub list: Option<Vec<u32>>,
    /// Keep the first `count` modes.
    pub count: Option<usize>,
}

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

/// Choose modes of `data` by `crit`; `reference` is the clamp point that
/// completeness is measured about. Returns the kept 0-based indices (ascending)
/// or a message saying why the criterion cannot be met.
pub fn select_modes(
    data: &ModalData,
    crit: &ModeCriterion,
    reference: &Vector3<f64>,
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
        let inv = data.invariants(reference).map_err(|e| e.to_string())?;
        let comp = inv.completeness();
        let names = [
            "x translation",
            "y translation",
            "z translation",
            "x rotation",
            "y rotation",
            "z rotation",
        ];
        for axis in 0..6 {
            let target = if axis < 3 { tt } else { tr };
            let total: f64 = comp.mode_fractions.iter().map(|f| f[axis]).sum();
            let full_ref = if axis < 3 {
                inv.m_free
            } else {
                inv.J_free[(axis - 3, axis - 3)]
            };
            if full_ref <= 0.0 {
                continue; // no mass / inertia on this axis: nothing to represent
            }
            if total + 1e-12 < target {
                return Err(format!(
                    "inertia completeness {target} cannot be reached on the {} axis: all {n} modes give {total:.4}; extract more modes in the FE run",
                    names[axis]
                ));
            }
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_by(|&a, &b| {
                comp.mode_fractions[b][axis].total_cmp(&comp.mode_fractions[a][axis])
            });
            let mut acc: f64 = (0..n)
                .filter(|&k| keep[k])
                .map(|k| comp.mode_fractions[k][axis])
                .sum();
            for k in order {
                if acc + 1e-12 >= target {
                    break;
                }
                if !keep[k] {
                    keep[k] = true;
                    acc += comp.mode_fractions[k][axis];
                }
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

/// The report of a selection.
pub fn selection_report(data: &ModalData, kept: &[usize], crit: &ModeCriterion) -> ModeSelection {
    let n = data.n_modes();
    let id = |k: usize| data.mode_ids.get(k).copied().unwrap_or(k as u32 + 1);
    let dropped: Vec<usize> = (0..n).filter(|k| !kept.contains(k)).collect();
    ModeSelection {
        criterion: crit.describe(),
        kept: kept.iter().map(|&k| id(k)).collect(),
        dropped: dropped.iter().map(|&k| id(k)).collect(),
        dropped_frequencies_hz: dropped.iter().map(|&k| data.frequencies_hz[k]).collect(),
    }
}
