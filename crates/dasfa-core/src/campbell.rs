//! Campbell (frequency-vs-angle) diagrams: the free-free system modes over
//! one appendage's hinge-angle grid, the modes tracked from one grid point
//! to the next by their shapes (docs/lpv.md, "Campbell diagram").
//!
//! The system mode shapes `phi` are vectors in the hybrid coordinates
//! (docs/theory.md section 3), which do not depend on the hinge angles, so
//! shapes of two grid points can be compared directly with the modal
//! assurance criterion
//!
//! ```text
//! MAC(a, b) = (a^T b)^2 / ((a^T a) (b^T b))      (1 for the same shape, 0 for orthogonal ones)
//! ```
//!
//! Branch `b` (1-based) starts as the `b`-th elastic system mode at the
//! first grid point. At each next point the branches take the modes there
//! greedily by decreasing MAC with the branch's shape at the previous point
//! (the largest MAC of all pairs first, then the largest among the rest...):
//! a branch follows its shape, not its place in the frequency order, so two
//! branches that cross keep their identity.
#![allow(non_snake_case)]

use std::fmt::Write as _;

use nalgebra::DMatrix;

use crate::assembly::SystemModes;
use crate::error::{Error, Result};
use crate::workflow::{AngleGrid, Study};

/// `MAC(a, b) = (a^T b)^2 / ((a^T a)(b^T b))`; 0 when either vector is zero.
pub fn mac(a: &[f64], b: &[f64]) -> f64 {
    let ab: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let aa: f64 = a.iter().map(|x| x * x).sum();
    let bb: f64 = b.iter().map(|x| x * x).sum();
    if aa == 0.0 || bb == 0.0 {
        0.0
    } else {
        ab * ab / (aa * bb)
    }
}

/// Track the columns of `shapes[k]` (one matrix per grid point, the same
/// number of columns each, one column per mode in frequency order) from
/// point to point by greedy maximum-MAC assignment (module doc).
///
/// Errors when the matrices differ in shape.
pub fn track(shapes: &[DMatrix<f64>]) -> Result<Tracking> {
    let Some(first) = shapes.first() else {
        return Ok(Tracking {
            mode: vec![],
            mac: vec![],
        });
    };
    let nb = first.ncols();
    let mut modes = vec![(0..nb).collect::<Vec<usize>>()];
    let mut macs = vec![vec![f64::NAN; nb]];
    for k in 1..shapes.len() {
        let (prev, cur) = (&shapes[k - 1], &shapes[k]);
        if cur.ncols() != nb || cur.nrows() != prev.nrows() {
            return Err(Error::numerical(
                "mode tracking",
                format!(
                    "grid point {k} has {} modes in {} coordinates, point 0 {nb} in {}",
                    cur.ncols(),
                    cur.nrows(),
                    first.nrows()
                ),
            ));
        }
        let last = &modes[k - 1];
        let mut pairs = Vec::with_capacity(nb * nb);
        for (b, &pm) in last.iter().enumerate() {
            let a = prev.column(pm);
            for j in 0..nb {
                pairs.push((mac(a.as_slice(), cur.column(j).as_slice()), b, j));
            }
        }
        // largest MAC first; ties by the smaller distance in frequency order
        pairs.sort_by(|x, y| {
            y.0.total_cmp(&x.0).then_with(|| {
                let dx = (x.2 as i64 - last[x.1] as i64).abs();
                let dy = (y.2 as i64 - last[y.1] as i64).abs();
                dx.cmp(&dy)
            })
        });
        let mut taken = vec![false; nb];
        let mut assigned = vec![usize::MAX; nb];
        let mut mac_k = vec![f64::NAN; nb];
        let mut left = nb;
        for (m, b, j) in pairs {
            if left == 0 {
                break;
            }
            if assigned[b] == usize::MAX && !taken[j] {
                assigned[b] = j;
                taken[j] = true;
                mac_k[b] = m;
                left -= 1;
            }
        }
        modes.push(assigned);
        macs.push(mac_k);
    }
    Ok(Tracking {
        mode: modes,
        mac: macs,
    })
}

/// The branches found by [`track`].
#[derive(Debug, Clone, PartialEq)]
pub struct Tracking {
    /// `mode[k][b]`: the column that branch `b` takes at point `k` (`mode[0][b] = b`).
    pub mode: Vec<Vec<usize>>,
    /// `mac[k][b]`: its MAC with the branch's column at point `k - 1` (`NaN` at `k = 0`).
    pub mac: Vec<Vec<f64>>,
}

/// The tracked elastic system modes over one appendage's angle grid.
#[derive(Debug, Clone, PartialEq)]
pub struct CampbellDiagram {
    /// The appendage whose hinge angle varies.
    pub appendage: String,
    /// Its angles `theta_k`, rad, in grid order.
    pub angles: Vec<f64>,
    /// `frequencies_hz[k][b]`: branch `b`'s frequency at point `k`, Hz.
    pub frequencies_hz: Vec<Vec<f64>>,
    /// `mac_to_previous[k][b]`: MAC of branch `b`'s shape at `k` with its shape at `k - 1` (`NaN` at `k = 0`).
    pub mac_to_previous: Vec<Vec<f64>>,
    /// `mode[k][b]`: the system mode (1-based, frequency order, rigid-body modes included) branch `b` is at point `k`.
    pub mode: Vec<Vec<usize>>,
}

impl CampbellDiagram {
    /// The diagram of `study` over `grid` (one appendage), the other hinges
    /// at `base` (rad, one per appendage, e.g. [`Study::angles`]). Every
    /// elastic system mode is tracked (the rigid-body modes are left out).
    pub fn new(study: &Study, base: &[f64], grid: &AngleGrid) -> Result<CampbellDiagram> {
        let sc = study.spacecraft();
        let i = sc.appendage_index(&grid.name).ok_or_else(|| {
            Error::invalid(
                "Campbell diagram",
                format!(
                    "no appendage named `{}`; the model has {:?}",
                    grid.name,
                    sc.appendages.iter().map(|a| &a.name).collect::<Vec<_>>()
                ),
            )
        })?;
        if grid.angles.is_empty() || grid.angles.iter().any(|t| !t.is_finite()) {
            return Err(Error::invalid(
                "Campbell diagram",
                format!("`{}`: expected at least one finite angle", grid.name),
            ));
        }
        let mut modes = Vec::with_capacity(grid.angles.len());
        for &t in &grid.angles {
            let mut a = base.to_vec();
            a[i] = t;
            let model = study.at_angles(&a)?;
            modes.push(study.modes(&model)?);
        }
        Self::from_modes(&grid.name, &grid.angles, &modes)
    }

    /// The diagram from the system modes at each angle of `angles` (rad).
    pub fn from_modes(
        appendage: &str,
        angles: &[f64],
        modes: &[SystemModes],
    ) -> Result<CampbellDiagram> {
        if modes.len() != angles.len() || modes.is_empty() {
            return Err(Error::invalid(
                "Campbell diagram",
                format!("{} angles, {} mode sets", angles.len(), modes.len()),
            ));
        }
        let nr = modes[0].n_rigid;
        for (k, m) in modes.iter().enumerate() {
            if m.n_rigid != nr || m.dofs != modes[0].dofs {
                return Err(Error::numerical(
                    "Campbell diagram",
                    format!(
                        "at {:.4} deg the model has {} rigid-body modes in {} coordinates, at {:.4} deg {nr} in {}: the shapes cannot be compared",
                        angles[k].to_degrees(),
                        m.n_rigid,
                        m.dofs.len(),
                        angles[0].to_degrees(),
                        modes[0].dofs.len()
                    ),
                ));
            }
        }
        let ne = modes[0].frequencies_hz.len() - nr;
        let shapes: Vec<DMatrix<f64>> = modes
            .iter()
            .map(|m| m.shapes.columns(nr, ne).into_owned())
            .collect();
        let Tracking {
            mode: cols,
            mac: macs,
        } = track(&shapes)?;
        let frequencies_hz = cols
            .iter()
            .zip(modes)
            .map(|(c, m)| c.iter().map(|&j| m.frequencies_hz[nr + j]).collect())
            .collect();
        let mode = cols
            .iter()
            .map(|c| c.iter().map(|&j| nr + j + 1).collect())
            .collect();
        Ok(CampbellDiagram {
            appendage: appendage.to_string(),
            angles: angles.to_vec(),
            frequencies_hz,
            mac_to_previous: macs,
            mode,
        })
    }

    /// Number of branches (elastic system modes).
    pub fn n_branches(&self) -> usize {
        self.frequencies_hz.first().map_or(0, Vec::len)
    }

    /// campbell.csv: header `angle_deg,branch,frequency_hz,mac_to_previous,mode`,
    /// one row per grid point and branch (point-major, branches 1-based);
    /// `mac_to_previous` is `nan` at the first point.
    pub fn csv(&self) -> String {
        let mut s = String::from("angle_deg,branch,frequency_hz,mac_to_previous,mode\n");
        for (k, t) in self.angles.iter().enumerate() {
            for b in 0..self.n_branches() {
                let m = self.mac_to_previous[k][b];
                let _ = writeln!(
                    s,
                    "{:.6},{},{:.9e},{},{}",
                    t.to_degrees(),
                    b + 1,
                    self.frequencies_hz[k][b],
                    if m.is_finite() {
                        format!("{m:.9}")
                    } else {
                        "nan".into()
                    },
                    self.mode[k][b]
                );
            }
        }
        s
    }
}
