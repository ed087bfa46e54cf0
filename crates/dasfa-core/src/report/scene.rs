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

use nalgebra::{DMatrix, DVector, Rotation3, UnitQuaternion, Vector3};

use crate::assembly::{DofLayout, SystemModel, SystemModes};
use crate::error::Result;
use crate::io::foxglove::{DrawnComponent, HingeFrame, SceneGeometry};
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

/// The core drawn as a box (its corners from B's origin, m, B; its 12 edges).
fn core_geometry(sc: &Spacecraft) -> (Vec<Vector3<f64>>, Vec<(usize, usize)>) {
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
    (positions, edges)
}

/// The flexible components: (name, kind, modal data), the body first.
fn parts(sc: &Spacecraft) -> Vec<(&str, &'static str, &crate::modal::ModalData)> {
    let mut parts: Vec<(&str, &'static str, &crate::modal::ModalData)> = Vec::new();
    if let Some(b) = &sc.body {
        parts.push((&b.name, "body", &b.data));
    }
    for a in &sc.appendages {
        parts.push((&a.name, "appendage", &a.data));
    }
    parts
}

/// The element edges of `data` as node-index pairs (edges to unknown nodes dropped).
fn edge_indices(data: &crate::modal::ModalData) -> Vec<(usize, usize)> {
    let idx = data.index_map();
    data.edges
        .iter()
        .filter_map(|(a, b)| Some((*idx.get(a)?, *idx.get(b)?)))
        .collect()
}

impl Scene {
    /// The scene of `model` (its hinge angles) for the spacecraft `sc`.
    pub fn new(sc: &Spacecraft, model: &SystemModel) -> Result<Scene> {
        let O = model.reference_point;
        let mut components = Vec::new();
        // the core: a box of its mass and inertia, at its centre of mass
        let (positions, edges) = core_geometry(sc);
        components.push(SceneComponent {
            name: "core".into(),
            kind: "core",
            node_ids: (1..=8).collect(),
            positions,
            edges,
            jacobians: Vec::new(),
        });
        for (name, kind, data) in parts(sc) {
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
            components.push(SceneComponent {
                name: name.to_string(),
                kind,
                node_ids: data.node_ids.iter().map(|g| g.0).collect(),
                positions,
                edges: edge_indices(data),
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

/// The geometry of the simulation log's Foxglove scene
/// ([`crate::io::foxglove`]) of `sc` simulated on `model` (the assembled
/// model at the initial angles: its `O`, `r_i`, `U_i`, `Psi_i`): every
/// component's nodes in its own frame (the body's at their modal-data
/// positions, an appendage's from its clamp node in A, the core's box
/// corners from `O` in B), its edges and the translation rows of its kept
/// modes. Components without nodes are left out.
pub fn log_scene(sc: &Spacecraft, model: &SystemModel) -> Result<SceneGeometry> {
    use crate::io::foxglove::{component_color, FRAME_B};
    let O = model.reference_point;
    let arr = |v: Vector3<f64>| [v.x, v.y, v.z];
    let pairs = |e: Vec<(usize, usize)>| -> Vec<[u32; 2]> {
        e.into_iter().map(|(a, b)| [a as u32, b as u32]).collect()
    };
    // the frame ids: N, B and one per component (its name)
    for (name, _, _) in parts(sc) {
        if [crate::io::foxglove::FRAME_N, FRAME_B, "core"].contains(&name) {
            return Err(crate::error::Error::invalid(
                format!("component `{name}`"),
                "is named like a frame of the log's 3D scene (N, B, core): rename it, or set \
                 the scenario's scene_interval = 0 (no scene)"
                    .to_string(),
            ));
        }
    }
    let (corners, edges) = core_geometry(sc);
    let centre = sc.core.center_of_mass - O;
    let mut components = vec![DrawnComponent {
        name: "core".into(),
        kind: "core",
        frame: FRAME_B.into(),
        positions: corners.into_iter().map(|p| arr(p - O)).collect(),
        edges: pairs(edges),
        phi: Vec::new(),
        n_modes: 0,
        color: component_color(0),
        cube: Some((arr(centre), core_box(sc))),
    }];
    for (k, (name, kind, data)) in parts(sc).into_iter().enumerate() {
        if data.n_nodes() == 0 {
            continue;
        }
        let origin = match sc.appendages.iter().find(|a| a.name == name) {
            Some(a) => {
                let jc = data.node_index(a.clamp).ok_or_else(|| {
                    crate::error::Error::invalid(
                        format!("appendage `{name}`"),
                        format!("clamp grid {} is not one of its nodes", a.clamp),
                    )
                })?;
                data.positions[jc]
            }
            None => Vector3::zeros(),
        };
        let n = data.n_nodes();
        let (phi, n_modes) = match &data.shapes {
            Some(sh) => {
                let mut phi = Vec::with_capacity(sh.n_modes() * n * 3);
                for m in 0..sh.n_modes() {
                    for j in 0..n {
                        phi.extend_from_slice(&sh.at(m, j)[..3]);
                    }
                }
                (phi, sh.n_modes())
            }
            None => (Vec::new(), 0),
        };
        components.push(DrawnComponent {
            name: name.to_string(),
            kind,
            frame: name.to_string(),
            positions: data.positions.iter().map(|p| arr(p - origin)).collect(),
            edges: pairs(edge_indices(data)),
            phi,
            n_modes,
            color: component_color(k + 1),
            cube: None,
        });
    }
    let hinges = sc
        .appendages
        .iter()
        .zip(&model.placements)
        .map(|(a, pl)| HingeFrame {
            name: a.name.clone(),
            r: pl.r,
            U: pl.U.clone(),
            Psi: pl.Psi.clone(),
            q_BA0: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(a.R_BA0)),
            axis: pl.h,
        })
        .collect();
    Ok(SceneGeometry {
        body_frame: sc.body.as_ref().map(|b| (b.name.clone(), -O)),
        body_modes: sc.body.as_ref().map(|b| b.name.clone()),
        hinges,
        components,
    })
}
