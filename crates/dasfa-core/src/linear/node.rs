//! Named nodes of components and their velocity Jacobians (docs/theory.md section 5).
//!
//! A node is written `COMPONENT:GRID`, e.g. `array_py:1012` (an appendage) or
//! `module:2001` (the central body, by its `[body] name`). Its Jacobian `J`
//! (6 x n) maps the generalised velocities `nu` to the node's inertial
//! velocity (rows 0-2, m/s) and rotation rate (rows 3-5, rad/s), both in B
//! components, at the current hinge angles. A force `F` and torque `tau` at the
//! node (B components) enter the equations as `B_u = J^T [F; tau]`.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, Matrix3, Matrix3xX, Vector3};

use crate::assembly::{DofLayout, SystemModel};
use crate::error::{Error, Result};
use crate::frame::skew;
use crate::model::Spacecraft;

/// Ranges shown at most by [`grid_ranges`]; the rest are counted.
const MAX_RANGES: usize = 12;

/// The grid ids `ids` as sorted ranges of consecutive ids, `1-3, 100-106, 200`
/// (at most [`MAX_RANGES`], then `... and N more ranges`).
pub(crate) fn grid_ranges(ids: &[crate::modal::GridId]) -> String {
    let mut v: Vec<u32> = ids.iter().map(|g| g.0).collect();
    v.sort_unstable();
    v.dedup();
    let mut ranges: Vec<(u32, u32)> = Vec::new();
    for g in v {
        match ranges.last_mut() {
            Some((_, hi)) if g == *hi + 1 => *hi = g,
            _ => ranges.push((g, g)),
        }
    }
    let mut parts: Vec<String> = ranges
        .iter()
        .take(MAX_RANGES)
        .map(|&(lo, hi)| {
            if lo == hi {
                lo.to_string()
            } else {
                format!("{lo}-{hi}")
            }
        })
        .collect();
    if ranges.len() > MAX_RANGES {
        parts.push(format!("... and {} more ranges", ranges.len() - MAX_RANGES));
    }
    parts.join(", ")
}

/// The message for a grid id that is not among `ids`, the nodes of `comp`.
fn not_a_node(grid: u32, comp: &str, ids: &[crate::modal::GridId]) -> String {
    if ids.is_empty() {
        return format!("grid {grid} is not a node of `{comp}` (its modal data has no nodes)");
    }
    format!(
        "grid {grid} is not a node of `{comp}` (grids {})",
        grid_ranges(ids)
    )
}

/// Where a named node sits, with the data its Jacobian needs (hinge-angle independent).
#[derive(Debug, Clone)]
pub enum NodeKind {
    /// A node of the central body's FE model.
    Body {
        /// Position of the node, m, in B (from the B origin).
        position: Vector3<f64>,
        /// Body mode translations at the node `U_j` (3 x n_b), B.
        U: Matrix3xX<f64>,
        /// Body mode rotations at the node `Psi_j` (3 x n_b), B.
        Psi: Matrix3xX<f64>,
    },
    /// A node of appendage `index`.
    Appendage {
        /// Appendage index.
        index: usize,
        /// Node position from the clamp node `d`, m, in A.
        offset: Vector3<f64>,
        /// Appendage mode translations at the node `T_k` (3 x n_a), A.
        T: Matrix3xX<f64>,
        /// Appendage mode rotations at the node `R_k` (3 x n_a), A.
        R: Matrix3xX<f64>,
    },
}

/// A resolved `COMPONENT:GRID` reference.
#[derive(Debug, Clone)]
pub struct NodeRef {
    /// The text as given (`array_py:1012`).
    pub name: String,
    /// The node's data.
    pub kind: NodeKind,
}

impl NodeRef {
    /// Resolve `text` (`COMPONENT:GRID`) against the spacecraft's components.
    pub fn resolve(sc: &Spacecraft, text: &str) -> Result<NodeRef> {
        let bad = |m: String| Error::invalid(format!("node `{text}`"), m);
        let (comp, grid) = text
            .split_once(':')
            .ok_or_else(|| bad("expected COMPONENT:GRID, e.g. `array_py:1012`".into()))?;
        let grid: u32 = grid
            .trim()
            .parse()
            .map_err(|_| bad(format!("`{grid}` is not a grid id (an integer)")))?;
        let g = crate::modal::GridId(grid);
        let comp = comp.trim();
        if let Some(i) = sc.appendage_index(comp) {
            let a = &sc.appendages[i];
            let k = a
                .data
                .node_index(g)
                .ok_or_else(|| bad(not_a_node(grid, comp, &a.data.node_ids)))?;
            let jc = a
                .data
                .node_index(a.clamp)
                .ok_or_else(|| bad(format!("clamp grid {} missing from `{comp}`", a.clamp)))?;
            let shapes = a
                .data
                .shapes
                .as_ref()
                .ok_or_else(|| bad(format!("appendage `{comp}` has no mode shapes (invariants only): node outputs need them")))?;
            let (T, R) = shapes.node_rows(k);
            return Ok(NodeRef {
                name: text.to_string(),
                kind: NodeKind::Appendage {
                    index: i,
                    offset: a.data.positions[k] - a.data.positions[jc],
                    T,
                    R,
                },
            });
        }
        if let Some(b) = sc.body.as_ref().filter(|b| b.name == comp) {
            let j = b
                .data
                .node_index(g)
                .ok_or_else(|| bad(not_a_node(grid, comp, &b.data.node_ids)))?;
            let shapes = b.data.shapes.as_ref().ok_or_else(|| {
                bad(format!(
                    "the body `{comp}` has no mode shapes: node outputs need them"
                ))
            })?;
            let (U, Psi) = shapes.node_rows(j);
            return Ok(NodeRef {
                name: text.to_string(),
                kind: NodeKind::Body {
                    position: b.data.positions[j],
                    U,
                    Psi,
                },
            });
        }
        let mut names: Vec<String> = sc.body.iter().map(|b| b.name.clone()).collect();
        names.extend(sc.appendages.iter().map(|a| a.name.clone()));
        Err(bad(format!(
            "no component named `{comp}` (components: {})",
            names.join(", ")
        )))
    }

    /// The Jacobian `J` (6 x n) at the placements of `model` (its hinge angles).
    pub fn jacobian(&self, model: &SystemModel) -> DMatrix<f64> {
        let Cs: Vec<Matrix3<f64>> = model.placements.iter().map(|p| p.C).collect();
        self.jacobian_with(model, &Cs)
    }

    /// The Jacobian with the appendage rotations `C_i` given (the simulation
    /// updates them as hinges turn; everything else is from `model`).
    pub fn jacobian_with(&self, model: &SystemModel, Cs: &[Matrix3<f64>]) -> DMatrix<f64> {
        let lay = &model.layout;
        let mut J = DMatrix::zeros(6, lay.n);
        for d in 0..3 {
            J[(d, DofLayout::V.start + d)] = 1.0;
            J[(3 + d, DofLayout::W.start + d)] = 1.0;
        }
        let nb = lay.body.len();
        match &self.kind {
            NodeKind::Body { position, U, Psi } => {
                let r = position - model.reference_point;
                J.view_mut((0, 3), (3, 3)).copy_from(&(-skew(&r)));
                if nb > 0 {
                    J.view_mut((0, lay.body.start), (3, nb)).copy_from(U);
                    J.view_mut((3, lay.body.start), (3, nb)).copy_from(Psi);
                }
            }
            NodeKind::Appendage {
                index,
                offset,
                T,
                R,
            } => {
                let p = &model.placements[*index];
                let C = Cs[*index];
                let dB = C * offset;
                let dt = skew(&dB);
                J.view_mut((0, 3), (3, 3)).copy_from(&(-skew(&(p.r + dB))));
                if let Some(h) = lay.hinge[*index] {
                    let Ch = C * p.h;
                    J.view_mut((0, h), (3, 1)).copy_from(&(-dt * Ch));
                    J.view_mut((3, h), (3, 1)).copy_from(&Ch);
                }
                if nb > 0 {
                    J.view_mut((0, lay.body.start), (3, nb))
                        .copy_from(&(&p.U - dt * &p.Psi));
                    J.view_mut((3, lay.body.start), (3, nb)).copy_from(&p.Psi);
                }
                let ra = &lay.appendages[*index];
                let na = ra.len();
                if na > 0 {
                    J.view_mut((0, ra.start), (3, na)).copy_from(&(C * T));
                    J.view_mut((3, ra.start), (3, na)).copy_from(&(C * R));
                }
            }
        }
        J
    }
}

#[cfg(test)]
mod tests {
    use super::grid_ranges;
    use crate::modal::GridId;

    #[test]
    fn grid_ranges_merge_consecutive_ids_in_order() {
        let ids: Vec<GridId> = [200, 3, 1, 2, 100, 101, 102, 7, 201]
            .into_iter()
            .map(GridId)
            .collect();
        assert_eq!(grid_ranges(&ids), "1-3, 7, 100-102, 200-201");
        let many: Vec<GridId> = (0..15).map(|k| GridId(10 * k)).collect();
        assert_eq!(
            grid_ranges(&many),
            "0, 10, 20, 30, 40, 50, 60, 70, 80, 90, 100, 110, ... and 3 more ranges"
        );
    }
}
