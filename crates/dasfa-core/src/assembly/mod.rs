//! Assembly of the hybrid-coordinate system model (docs/theory.md sections 3-5).
//!
//! Generalised velocities, in this order:
//! `nu = [v (3), omega (3), thetadot (hinges that are free or driven), etadot_b, etadot_a1, ...]`.
//! Each appendage's hinge-frame velocities are `[w_i; W_i; etadot_ai] = T_i nu` with
//!
//! ```text
//! w_i = C_i^T (v - r_i~ omega + U_i etadot_b)
//! W_i = C_i^T (omega + Psi_i etadot_b) + h_i thetadot_i
//! ```
//!
//! and `M(theta) = M_b + sum_i T_i^T M_ai T_i`. Stiffness and damping are modal.
#![allow(non_snake_case)]

mod coefficients;
mod component;
mod modes;

pub use coefficients::{
    paper_coefficients, AppendageCoefficients, Coefficients, SystemCoefficients,
};
pub use component::{ComponentKind, ComponentView};
pub use modes::{
    hinge_rotation_effect, system_modes, ConstrainedModes, HingeRotationEffect, SystemModes,
};

use std::ops::Range;

use nalgebra::{DMatrix, Matrix3, Matrix3xX, Vector3};

use crate::error::{Error, Result};
use crate::frame::{rotation_about, skew};
use crate::modal::{Completeness, Invariants};
use crate::model::{HingeKind, Mount, Reference, Spacecraft};

/// Where each group of coordinates sits in `nu`.
#[derive(Debug, Clone, PartialEq)]
pub struct DofLayout {
    /// Total number of DOFs.
    pub n: usize,
    /// Hinge DOF index per appendage (`None` for a fixed hinge).
    pub hinge: Vec<Option<usize>>,
    /// Rows of the body's modal coordinates.
    pub body: Range<usize>,
    /// Rows of each appendage's modal coordinates.
    pub appendages: Vec<Range<usize>>,
}

impl DofLayout {
    /// Rows of the velocity of `O`: `v`.
    pub const V: Range<usize> = 0..3;
    /// Rows of the angular velocity of B: `omega`.
    pub const W: Range<usize> = 3..6;
}

/// One appendage placed at given hinge angle: everything the map `T_i` needs.
#[derive(Debug, Clone)]
pub struct Placement {
    /// `C_i = R_BA0 Rot(h_i, theta_i)`: appendage axes in B.
    pub C: Matrix3<f64>,
    /// `r_i`: hinge point from `O`, m, in B.
    pub r: Vector3<f64>,
    /// `U_i`: body mode translations at the hinge node (3 x n_b), B.
    pub U: Matrix3xX<f64>,
    /// `Psi_i`: body mode rotations at the hinge node (3 x n_b), B; zero when
    /// `hinge_rotation = false` or the appendage is on the core.
    pub Psi: Matrix3xX<f64>,
    /// Hinge axis `h_i` in A.
    pub h: Vector3<f64>,
    /// Hinge angle `theta_i`, rad.
    pub theta: f64,
}

/// Component data computed once per spacecraft and reused at every hinge angle.
#[derive(Debug, Clone)]
pub struct Assembler {
    /// The spacecraft.
    pub spacecraft: Spacecraft,
    /// Body invariants about the B origin, B axes (modules only, no core).
    pub body: Option<Invariants>,
    /// Body invariants about its interface node (for completeness).
    pub body_at_interface: Option<Invariants>,
    /// Appendage invariants about the clamp node, in A.
    pub appendages: Vec<Invariants>,
    /// Body mode rows at each appendage's hinge node: `(U_i, Psi_i)` (zeros on the core).
    hinge_rows: Vec<(Matrix3xX<f64>, Matrix3xX<f64>)>,
    /// Hinge point of each appendage, m, in B (from the B origin).
    hinge_points: Vec<Vector3<f64>>,
}

/// The assembled model at one set of hinge angles.
#[derive(Debug, Clone)]
pub struct SystemModel {
    /// Model name.
    pub name: String,
    /// Whether the body's rotation at the hinges is coupled.
    pub hinge_rotation: bool,
    /// Hinge angles `theta_i`, rad, one per appendage.
    pub angles: Vec<f64>,
    /// The reference point `O`, m, in B (from the B origin).
    pub reference_point: Vector3<f64>,
    /// Total mass, kg.
    pub total_mass: f64,
    /// Undeformed centre of mass, m, in B (from the B origin).
    pub center_of_mass: Vector3<f64>,
    /// DOF names in the order of `nu`.
    pub dof_names: Vec<String>,
    /// Where groups of DOFs sit.
    pub layout: DofLayout,
    /// `M`, SI (kg, kg m, kg m^2, kg^0.5 ...), symmetric positive definite.
    pub mass_matrix: DMatrix<f64>,
    /// `K = blockdiag(0_6, k_hinge, Omega_b^2, Omega_a^2 ...)`.
    pub stiffness_matrix: DMatrix<f64>,
    /// `D = blockdiag(0_6, c_hinge, 2 zeta_b Omega_b, ...)`.
    pub damping_matrix: DMatrix<f64>,
    /// Appendage placements at these angles.
    pub placements: Vec<Placement>,
    /// The paper's named coefficients.
    pub coefficients: Coefficients,
}

impl Assembler {
    /// Compute every component's invariants (one pass over each component's
    /// mode shapes) and the body's mode rows at the hinge nodes.
    pub fn new(sc: &Spacecraft) -> Result<Assembler> {
        Assembler::with_invariants(sc.clone(), None)
    }

    /// [`Assembler::new`] on `sc` (moved in), with the invariants its
    /// validation formed (`known`, [`crate::model::ModelDocument::invariants`]):
    /// a component's are used, and its modal data not validated again, where
    /// they fit it (same number of modes and frequencies, about its
    /// B origin / clamp node); the others are computed here.
    pub fn with_invariants(
        sc: Spacecraft,
        known: Option<&crate::model::ComponentInvariants>,
    ) -> Result<Assembler> {
        // the known invariants of a component, if they are of its modal data
        let fits = |inv: &Option<Invariants>, data: &crate::modal::ModalData, p: &Vector3<f64>| {
            inv.as_ref()
                .filter(|i| {
                    i.reference_point == *p
                        && i.omega.len() == data.n_modes()
                        && i.omega
                            .iter()
                            .zip(&data.frequencies_hz)
                            .all(|(w, f)| *w == 2.0 * std::f64::consts::PI * f)
                })
                .cloned()
        };
        let (body, body_at_interface) = match &sc.body {
            None => (None, None),
            Some(b) => {
                if known.is_none() {
                    b.data.validate()?;
                }
                let ji = b.data.node_index(b.interface).ok_or_else(|| {
                    Error::invalid(
                        &b.name,
                        format!("interface grid {} not in the body model", b.interface),
                    )
                })?;
                let pi = b.data.positions[ji];
                match known.and_then(|k| fits(&k.body, &b.data, &Vector3::zeros())) {
                    Some(inv) => {
                        let at_if = inv.about(&pi);
                        (Some(inv), Some(at_if))
                    }
                    None => {
                        if known.is_some() {
                            b.data.validate()?;
                        }
                        let inv = b.data.invariants(&Vector3::zeros())?;
                        let at_if = inv.about(&pi);
                        (Some(inv), Some(at_if))
                    }
                }
            }
        };
        let nb = body.as_ref().map_or(0, |b| b.n_modes());
        let mut appendages = Vec::new();
        let mut hinge_rows = Vec::new();
        let mut hinge_points = Vec::new();
        for (i, a) in sc.appendages.iter().enumerate() {
            if known.is_none() {
                a.data.validate()?;
            }
            let jc = a.data.node_index(a.clamp).ok_or_else(|| {
                Error::invalid(&a.name, format!("clamp grid {} not in its model", a.clamp))
            })?;
            let p = a.data.positions[jc];
            let given = known
                .and_then(|k| k.appendages.get(i))
                .and_then(|inv| fits(inv, &a.data, &p));
            let inv = match given {
                Some(inv) => inv,
                None => {
                    if known.is_some() {
                        a.data.validate()?;
                    }
                    a.data.invariants(&p)?
                }
            };
            appendages.push(inv);
            match a.mount {
                Mount::Core(pt) => {
                    hinge_rows.push((Matrix3xX::zeros(nb), Matrix3xX::zeros(nb)));
                    hinge_points.push(pt);
                }
                Mount::BodyGrid(g) => {
                    let b = sc.body.as_ref().ok_or_else(|| {
                        Error::invalid(
                            &a.name,
                            "attached to a body grid but the spacecraft has no body",
                        )
                    })?;
                    let j = b.data.node_index(g).ok_or_else(|| {
                        Error::invalid(&a.name, format!("body grid {g} not in the body model"))
                    })?;
                    let shapes = b
                        .data
                        .shapes
                        .as_ref()
                        .ok_or_else(|| Error::invalid(&b.name, format!("appendage `{}` hangs on grid {g}, which needs the body's mode shapes", a.name)))?;
                    hinge_rows.push(shapes.node_rows(j));
                    hinge_points.push(b.data.positions[j]);
                }
            }
        }
        Ok(Assembler {
            spacecraft: sc,
            body,
            body_at_interface,
            appendages,
            hinge_rows,
            hinge_points,
        })
    }

    /// Completeness of each component about its clamp: the body first (if
    /// any), then the appendages in order.
    pub fn completeness(&self) -> Vec<(String, Completeness)> {
        self.components()
            .iter()
            .map(|c| (c.name.to_string(), c.completeness()))
            .collect()
    }

    /// Assemble at the spacecraft's own hinge angles.
    pub fn assemble(&self) -> Result<SystemModel> {
        self.assemble_at(&self.spacecraft.default_angles())
    }

    /// Assemble `M`, `K`, `D` and the named coefficients at hinge angles
    /// `angles` (rad, one per appendage), in the steps of docs/theory.md
    /// section 3: the extended layout, the placements and `O`, `M_b`, each
    /// appendage's `T_i^T M_ai T_i`, the real layout, then section 4's
    /// modal `K` and `D`.
    pub fn assemble_at(&self, angles: &[f64]) -> Result<SystemModel> {
        let sc = &self.spacecraft;
        let na = sc.appendages.len();
        if angles.len() != na {
            return Err(Error::invalid(
                &sc.name,
                format!("{} hinge angles for {na} appendages", angles.len()),
            ));
        }
        let ext = self.extended_layout();
        let Cs: Vec<Matrix3<f64>> = sc
            .appendages
            .iter()
            .zip(angles)
            .map(|(a, th)| a.R_BA0 * rotation_about(&a.hinge.axis, *th))
            .collect();
        let (m_tot, com) = self.mass_and_center(&Cs);
        let O = match sc.reference {
            Reference::CenterOfMass => com,
            Reference::Point(p) => p,
        };

        let mut M = DMatrix::zeros(ext.n, ext.n);
        self.add_body_block(&mut M, &O, &ext.body);
        let mut placements = Vec::with_capacity(na);
        for (i, C) in Cs.into_iter().enumerate() {
            let p = self.placement(i, C, &O, angles[i]);
            self.add_appendage_block(&mut M, i, &p, &ext);
            placements.push(p);
        }
        // exact symmetry
        let M = (&M + M.transpose()) * 0.5;

        let (keep, layout, names) = self.real_layout(&ext);
        let n = layout.n;
        let Mr = DMatrix::from_fn(n, n, |i, j| M[(keep[i], keep[j])]);
        let (K, D) = self.modal_stiffness_damping(&layout);
        let coefficients = coefficients::from_blocks(&M, na, &ext.body, &ext.appendages, sc);
        Ok(SystemModel {
            name: sc.name.clone(),
            hinge_rotation: sc.hinge_rotation,
            angles: angles.to_vec(),
            reference_point: O,
            total_mass: m_tot,
            center_of_mass: com,
            dof_names: names,
            layout,
            mass_matrix: Mr,
            stiffness_matrix: K,
            damping_matrix: D,
            placements,
            coefficients,
        })
    }

    /// The extended layout of `nu` (docs/theory.md section 3) with a hinge
    /// column for every appendage, fixed ones too (dropped by
    /// [`Self::real_layout`]); the named coefficients are read from it.
    fn extended_layout(&self) -> ExtendedLayout {
        let na = self.spacecraft.appendages.len();
        let nb = self.body.as_ref().map_or(0, |b| b.n_modes());
        let n = 6 + na + nb + self.appendages.iter().map(|a| a.n_modes()).sum::<usize>();
        let body = 6 + na..6 + na + nb;
        let mut appendages = Vec::with_capacity(na);
        let mut o = body.end;
        for a in &self.appendages {
            appendages.push(o..o + a.n_modes());
            o += a.n_modes();
        }
        ExtendedLayout {
            n,
            body,
            appendages,
        }
    }

    /// Total mass, kg, and undeformed centre of mass, m, in B, with the
    /// appendages at the axes `Cs` (`C_i`): the core, the body's `m_b`,
    /// `s_b` and each appendage's `m_i P_i + C_i s_i` (docs/theory.md
    /// section 2's invariants; `O` is this point unless model.toml gives one).
    fn mass_and_center(&self, Cs: &[Matrix3<f64>]) -> (f64, Vector3<f64>) {
        let core = &self.spacecraft.core;
        let mut m_tot = core.mass;
        let mut s_tot = core.mass * core.center_of_mass;
        if let Some(b) = &self.body {
            m_tot += b.m;
            s_tot += b.s;
        }
        for ((inv, C), p) in self.appendages.iter().zip(Cs).zip(&self.hinge_points) {
            m_tot += inv.m;
            s_tot += inv.m * p + C * inv.s;
        }
        (m_tot, s_tot / m_tot)
    }

    /// `M_b` (docs/theory.md section 3): the core and the body modules about
    /// `O`, in B, on the `v, omega, etadot_b` rows (`body`: the `etadot_b`
    /// rows).
    fn add_body_block(&self, M: &mut DMatrix<f64>, O: &Vector3<f64>, body: &Range<usize>) {
        let mut rigid = self.spacecraft.core.about(O);
        if let Some(b) = &self.body {
            let nb = body.len();
            let bo = b.about(O);
            rigid += bo.rigid();
            M.view_mut((0, body.start), (3, nb)).copy_from(&bo.L);
            M.view_mut((3, body.start), (3, nb)).copy_from(&bo.H);
            M.view_mut((body.start, 0), (nb, 3))
                .copy_from(&bo.L.transpose());
            M.view_mut((body.start, 3), (nb, 3))
                .copy_from(&bo.H.transpose());
            for k in 0..nb {
                M[(body.start + k, body.start + k)] = 1.0;
            }
        }
        M.view_mut((0, 0), (6, 6)).copy_from(&rigid.matrix6());
    }

    /// Appendage `i` placed with axes `C` (`C_i`) at angle `theta` (rad):
    /// `r_i` from `O`, the body's `U_i`, `Psi_i` at its hinge node (zero
    /// `Psi_i` when `hinge_rotation = false`), docs/theory.md section 3.
    fn placement(&self, i: usize, C: Matrix3<f64>, O: &Vector3<f64>, theta: f64) -> Placement {
        let sc = &self.spacecraft;
        let nb = self.body.as_ref().map_or(0, |b| b.n_modes());
        let (U, Psi0) = &self.hinge_rows[i];
        let Psi = if sc.hinge_rotation {
            Psi0.clone()
        } else {
            Matrix3xX::zeros(nb)
        };
        Placement {
            C,
            r: self.hinge_points[i] - O,
            U: U.clone(),
            Psi,
            h: sc.appendages[i].hinge.axis,
            theta,
        }
    }

    /// `M += T_i^T M_ai T_i` (docs/theory.md section 3) on the columns `T_i`
    /// touches: `v, omega, thetadot_i, etadot_b, etadot_ai` of the extended
    /// layout `ext`, with `T_i` the rows `w_i = C_i^T (v - r_i~ omega + U_i
    /// etadot_b)`, `W_i = C_i^T (omega + Psi_i etadot_b) + h_i thetadot_i`,
    /// `etadot_ai`.
    fn add_appendage_block(
        &self,
        M: &mut DMatrix<f64>,
        i: usize,
        p: &Placement,
        ext: &ExtendedLayout,
    ) {
        let inv = &self.appendages[i];
        let nb = ext.body.len();
        let ni = inv.n_modes();
        let Mai = component_mass_matrix(inv);
        // columns: v(3) omega(3) theta(1) eta_b(nb) eta_ai(ni)
        let mut cols: Vec<usize> = (0..6).collect();
        cols.push(6 + i);
        cols.extend(ext.body.clone());
        cols.extend(ext.appendages[i].clone());
        let nc = cols.len();
        let mut T = DMatrix::zeros(6 + ni, nc);
        let Ct = p.C.transpose();
        T.view_mut((0, 0), (3, 3)).copy_from(&Ct);
        T.view_mut((0, 3), (3, 3)).copy_from(&(-Ct * skew(&p.r)));
        T.view_mut((3, 3), (3, 3)).copy_from(&Ct);
        T.view_mut((3, 6), (3, 1)).copy_from(&p.h);
        if nb > 0 {
            T.view_mut((0, 7), (3, nb)).copy_from(&(Ct * &p.U));
            T.view_mut((3, 7), (3, nb)).copy_from(&(Ct * &p.Psi));
        }
        for k in 0..ni {
            T[(6 + k, 7 + nb + k)] = 1.0;
        }
        let contrib = T.transpose() * &Mai * &T;
        for (ci, &gi) in cols.iter().enumerate() {
            for (cj, &gj) in cols.iter().enumerate() {
                M[(gi, gj)] += contrib[(ci, cj)];
            }
        }
    }

    /// The real layout (docs/theory.md section 3: a `thetadot` only for a
    /// free or driven hinge): the extended columns kept, in order, the
    /// [`DofLayout`] and the DOF names.
    fn real_layout(&self, ext: &ExtendedLayout) -> (Vec<usize>, DofLayout, Vec<String>) {
        let sc = &self.spacecraft;
        let na = sc.appendages.len();
        let nb = ext.body.len();
        let mut keep: Vec<usize> = (0..6).collect();
        let mut hinge = Vec::with_capacity(na);
        let mut names: Vec<String> = ["v_x", "v_y", "v_z", "omega_x", "omega_y", "omega_z"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        for (i, a) in sc.appendages.iter().enumerate() {
            if a.hinge.kind != HingeKind::Fixed {
                hinge.push(Some(keep.len()));
                keep.push(6 + i);
                names.push(format!("theta_{}", a.name));
            } else {
                hinge.push(None);
            }
        }
        let body_start = keep.len();
        keep.extend(ext.body.clone());
        if let Some(b) = &sc.body {
            for k in 0..nb {
                names.push(format!("eta_{}_{}", b.name, mode_id(&b.data.mode_ids, k)));
            }
        }
        let body = body_start..body_start + nb;
        let mut appendages = Vec::with_capacity(na);
        for (i, a) in sc.appendages.iter().enumerate() {
            let s0 = keep.len();
            keep.extend(ext.appendages[i].clone());
            appendages.push(s0..keep.len());
            for k in 0..ext.appendages[i].len() {
                names.push(format!("eta_{}_{}", a.name, mode_id(&a.data.mode_ids, k)));
            }
        }
        let layout = DofLayout {
            n: keep.len(),
            hinge,
            body,
            appendages,
        };
        (keep, layout, names)
    }

    /// Modal stiffness and damping on `layout` (docs/theory.md section 4):
    /// `K = blockdiag(0_6, k_hinge, Omega_b^2, Omega_a^2...)`, `D =
    /// blockdiag(0_6, c_hinge, 2 zeta_b Omega_b, 2 zeta_a Omega_a...)`.
    fn modal_stiffness_damping(&self, layout: &DofLayout) -> (DMatrix<f64>, DMatrix<f64>) {
        let sc = &self.spacecraft;
        let n = layout.n;
        let mut K = DMatrix::zeros(n, n);
        let mut D = DMatrix::zeros(n, n);
        for (i, a) in sc.appendages.iter().enumerate() {
            if let Some(h) = layout.hinge[i] {
                K[(h, h)] = a.hinge.stiffness;
                D[(h, h)] = a.hinge.damping;
            }
        }
        if let (Some(b), Some(inv)) = (&sc.body, &self.body) {
            for k in 0..layout.body.len() {
                let w = inv.omega[k];
                let r = layout.body.start + k;
                K[(r, r)] = w * w;
                D[(r, r)] = 2.0 * b.damping[k] * w;
            }
        }
        for (i, a) in sc.appendages.iter().enumerate() {
            let inv = &self.appendages[i];
            for k in 0..inv.n_modes() {
                let w = inv.omega[k];
                let r = layout.appendages[i].start + k;
                K[(r, r)] = w * w;
                D[(r, r)] = 2.0 * a.damping[k] * w;
            }
        }
        (K, D)
    }
}

/// The extended layout of `nu`: `v, omega`, a hinge column per appendage
/// (fixed ones too), then the modal coordinates.
struct ExtendedLayout {
    /// Its size.
    n: usize,
    /// The `etadot_b` columns.
    body: Range<usize>,
    /// Each appendage's `etadot_ai` columns.
    appendages: Vec<Range<usize>>,
}

fn mode_id(ids: &[u32], k: usize) -> u32 {
    ids.get(k).copied().unwrap_or(k as u32 + 1)
}

/// The component mass matrix about its reference point (docs/theory.md section 3):
///
/// ```text
/// M_a = [ m I    -s~    L ]
///       [ s~      J     H ]
///       [ L^T    H^T    I ]
/// ```
pub fn component_mass_matrix(inv: &Invariants) -> DMatrix<f64> {
    let n = inv.n_modes();
    let mut M = DMatrix::zeros(6 + n, 6 + n);
    M.view_mut((0, 0), (6, 6)).copy_from(&inv.rigid().matrix6());
    M.view_mut((0, 6), (3, n)).copy_from(&inv.L);
    M.view_mut((3, 6), (3, n)).copy_from(&inv.H);
    M.view_mut((6, 0), (n, 3)).copy_from(&inv.L.transpose());
    M.view_mut((6, 3), (n, 3)).copy_from(&inv.H.transpose());
    for k in 0..n {
        M[(6 + k, 6 + k)] = 1.0;
    }
    M
}
