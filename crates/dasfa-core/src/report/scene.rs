//! The spacecraft as the report draws it: every component's nodes and
//! element edges in B at the model's hinge angles, and the system mode
//! shapes as node displacements in B.
//!
//! Positions are from B's origin, m, B axes: a body node at its modal-data
//! position; an appendage node at `O + r_i + C_i (rho - rho_clamp)` (docs/theory.md
//! section 3: `r_i` the hinge point from `O`, `C_i = R_BA` the appendage axes
//! in B, `rho` the node in A). A system mode `q` (a column of the mass-normalised
//! shapes, in `nu`'s DOFs) moves a node by `J_t q` (m per unit modal
//! coordinate), `J_t` the translation rows of the node's Jacobian
//! ([`crate::linear::NodeRef::jacobian`]): rigid motion of B, hinge rotation,
//! body and appendage modes together.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector, Vector3};

use crate::assembly::{DofLayout, SystemModel, SystemModes};
use crate::error::Result;
use crate::linear::NodeRef;
use crate::model::Spacecraft;

/// One component drawn: its nodes (in B) and edges.
#[derive(Debug, Clone)]
pub struct SceneComponent {
    /// The component's name (`core` for the rigid core).
    pub name: String,
    /// `core`, `body` or `appendage`.
    pub kind: &'static str,
    /// Grid ids, one per node (the core's box corners are numbered 1..8).
    pub node_ids: Vec<u32>,
    /// Node positions from B's origin, m, B axes.
    pub positions: Vec<Vector3<f64>>,
    /// Edges as pairs of indices into `positions`.
    pub edges: Vec<(usize, usize)>,
    /// Translation rows of each node's Jacobian (3 x n each, m per unit of
    /// `nu`); empty for the core (it moves with B only).
    jacobians: Vec<DMatrix<f64>>,
}

/// The spacecraft drawn at one set of hinge angles.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Components: the core first, then the body, then the appendages.
    pub components: Vec<SceneComponent>,
    /// `O`, the reference point, from B's origin, m.
    pub reference_point: Vector3<f64>,
}

/// The sides of a uniform box with the core's mass and principal moments
/// (`I_xx = m (b^2 + c^2) / 12`, ...), m; a 0.2 m cube when the inertia is
/// not that of a box.
fn core_box(sc: &Spacecraft) -> [f64; 3] {
    let (m, J) = (sc.core.mass, &sc.core.inertia);
    let (a, b, c) = (J[(0, 0)], J[(1, 1)], J[(2, 2)]);
    let side = |s: f64| (6.0 * s / m).max(0.0).sqrt();
    let d = [side(b + c - a), side(a + c - b), side(a + b - c)];
    if m > 0.0 && d.iter().all(|x| x.is_finite() && *x > 0.0) {
        d
    } else {
        [0.2; 3]
    }
}

impl Scene {
    /// The scene of `model` (its hinge angles) for the spacecraft `sc`.
    pub fn new(sc: &Spacecraft, model: &SystemModel) -> Result<Scene> {
        let O = model.reference_point;
        let mut components = Vec::new();
        // the core: a box of its mass and inertia, at its centre of mass
        let d = core_box(sc);
        let c = sc.core.center_of_mass;
        let mut positions = Vec::new();
        for k in 0..8 {
            let s = |bit: usize| if k & bit == 0 { -0.5 } else { 0.5 };
            positions.push(c + Vector3::new(s(1) * d[0], s(2) * d[1], s(4) * d[2]));
        }
        let mut edges = Vec::new();
        for a in 0..8usize {
            for bit in [1, 2, 4] {
                if a & bit == 0 {
                    edges.push((a, a | bit));
                }
            }
        }
        components.push(SceneComponent {
            name: "core".into(),
            kind: "core",
            node_ids: (1..=8).collect(),
            positions,
            edges,
            jacobians: Vec::new(),
        });
        let mut parts: Vec<(&str, &'static str, &crate::modal::ModalData)> = Vec::new();
        if let Some(b) = &sc.body {
            parts.push((&b.name, "body", &b.data));
        }
        for a in &sc.appendages {
            parts.push((&a.name, "appendage", &a.data));
        }
        for (name, kind, data) in parts {
            let idx = data.index_map();
            let mut positions = Vec::with_capacity(data.n_nodes());
            let mut jacobians = Vec::with_capacity(data.n_nodes());
            for g in &data.node_ids {
                let node = NodeRef::resolve(sc, &format!("{name}:{g}"))?;
                let p = match &node.kind {
                    crate::linear::NodeKind::Body { position, .. } => *position,
                    crate::linear::NodeKind::Appendage { index, offset, .. } => {
                        let pl = &model.placements[*index];
                        O + pl.r + pl.C * offset
                    }
                };
                positions.push(p);
                jacobians.push(node.jacobian(model).rows(0, 3).into_owned());
            }
            let edges = data
                .edges
                .iter()
                .filter_map(|(a, b)| Some((*idx.get(a)?, *idx.get(b)?)))
                .collect();
            components.push(SceneComponent {
                name: name.to_string(),
                kind,
                node_ids: data.node_ids.iter().map(|g| g.0).collect(),
                positions,
                edges,
                jacobians,
            });
        }
        Ok(Scene {
            components,
            reference_point: O,
        })
    }

    /// The node displacements in B (m per unit modal coordinate) of the
    /// generalised coordinates `q` (all of `nu`'s DOFs), one list per
    /// component in [`Scene::components`] order. The core's corners move
    /// rigidly with B (`v + omega x (p - O)`).
    pub fn displacements(&self, q: &DVector<f64>) -> Vec<Vec<Vector3<f64>>> {
        let v = Vector3::new(q[0], q[1], q[2]);
        let w = Vector3::new(q[3], q[4], q[5]);
        self.components
            .iter()
            .map(|c| {
                if c.jacobians.is_empty() {
                    c.positions
                        .iter()
                        .map(|p| v + w.cross(&(p - self.reference_point)))
                        .collect()
                } else {
                    c.jacobians
                        .iter()
                        .map(|J| {
                            let d = J * q;
                            Vector3::new(d[0], d[1], d[2])
                        })
                        .collect()
                }
            })
            .collect()
    }
}

/// System mode `k` of `modes` in all of `model`'s DOFs (driven hinges,
/// held in the modes, are zero).
pub fn mode_vector(model: &SystemModel, modes: &SystemModes, k: usize) -> DVector<f64> {
    let mut q = DVector::zeros(model.layout.n);
    for (r, &d) in modes.dofs.iter().enumerate() {
        q[d] = modes.shapes[(r, k)];
    }
    q
}

/// The kinetic-energy share of each DOF group in the mode `q`:
/// `e_g = sum_{d in g} q_d (M q)_d / (q^T M q)` (the shares add up to 1; a
/// group strongly coupled to others can have a small negative share).
/// Groups: `rigid` (v, omega), the body's modes, then per appendage its
/// hinge and modes; returned as `(name, share)`.
pub fn energy_shares(sc: &Spacecraft, model: &SystemModel, q: &DVector<f64>) -> Vec<(String, f64)> {
    let Mq = &model.mass_matrix * q;
    let total = q.dot(&Mq);
    let share = |ds: &mut dyn Iterator<Item = usize>| -> f64 {
        let s: f64 = ds.map(|d| q[d] * Mq[d]).sum();
        if total.abs() > 0.0 {
            s / total
        } else {
            0.0
        }
    };
    let lay = &model.layout;
    let mut out = vec![(
        "rigid (v, omega)".to_string(),
        share(&mut DofLayout::V.chain(DofLayout::W)),
    )];
    if let Some(b) = &sc.body {
        out.push((b.name.clone(), share(&mut lay.body.clone())));
    }
    for (i, a) in sc.appendages.iter().enumerate() {
        let mut ds = lay.hinge[i].into_iter().chain(lay.appendages[i].clone());
        out.push((a.name.clone(), share(&mut ds)));
    }
    out
}
