//! Component modal data and its hybrid-coordinate invariants (docs/theory.md section 2).
//!
//! [`ModalData`] is what every reader produces (the open format, NASTRAN f06 /
//! pch / op2 + bdf, `ModalData::from_arrays` in Python): nodes with positions in
//! the component's own basic frame, optional lumped masses, the clamped nodes,
//! and the fixed-interface modes, or, for a part known only by its invariants,
//! the 6x6 rigid mass matrix and the 6 x n participation factors. Everything is
//! SI once a `ModalData` exists (readers convert at ingestion).
//!
//! [`Invariants`] holds `m`, `s`, `J`, `L`, `H`, `Omega`, `zeta` about a chosen
//! reference point: all the assembly needs from a component.
#![allow(non_snake_case)]

mod check;
mod invariants;
mod orthonormal;
mod rigid;

pub use check::{check_invariants, Discrepancy, InvariantCheck};
pub use invariants::{Completeness, InvariantSource, Invariants};
pub use orthonormal::{Orthonormalization, PRINT_TOLERANCE};
pub use rigid::{parallel_axis, RigidBody};

use std::collections::HashMap;
use std::sync::Arc;

use nalgebra::{Dyn, Matrix3, Matrix6, OMatrix, Vector3, U6};

use crate::error::{Error, Result};
use crate::units::UnitSystem;

/// 6 x n matrix: rows `Tx, Ty, Tz, Rx, Ry, Rz`, one column per mode.
pub type Matrix6xX = OMatrix<f64, U6, Dyn>;

/// A grid (node) id as written in the source file; never a matrix row index.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(transparent)]
pub struct GridId(pub u32);

impl std::fmt::Display for GridId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// Mode shapes stored mode by mode: `data[(k * n_nodes + j) * 6 + d]` is DOF `d`
/// (`Tx, Ty, Tz` in m per unit modal coordinate, `Rx, Ry, Rz` in rad per unit
/// modal coordinate) of node `j` in mode `k`, in the component's basic frame.
/// This is the C-order layout of a numpy array of shape `(n_modes, n_nodes, 6)`.
///
/// The values are shared between clones (copy on write): cloning a
/// [`ModalData`] or a spacecraft does not copy its mode shapes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "ShapesRecord", into = "ShapesRecord")]
pub struct ModeShapes {
    n_modes: usize,
    n_nodes: usize,
    data: Arc<Vec<f64>>,
}

/// [`ModeShapes`] as serialised: its size and its values in storage order
/// (the sizes are checked against the values when read back).
#[derive(serde::Serialize, serde::Deserialize)]
struct ShapesRecord {
    n_modes: usize,
    n_nodes: usize,
    values: Vec<f64>,
}

impl From<ModeShapes> for ShapesRecord {
    fn from(s: ModeShapes) -> ShapesRecord {
        ShapesRecord {
            n_modes: s.n_modes,
            n_nodes: s.n_nodes,
            values: Arc::unwrap_or_clone(s.data),
        }
    }
}

impl TryFrom<ShapesRecord> for ModeShapes {
    type Error = String;
    fn try_from(r: ShapesRecord) -> std::result::Result<ModeShapes, String> {
        if r.n_modes
            .checked_mul(r.n_nodes)
            .and_then(|x| x.checked_mul(6))
            != Some(r.values.len())
        {
            return Err(format!(
                "mode shapes: {} values for {} modes x {} nodes x 6",
                r.values.len(),
                r.n_modes,
                r.n_nodes
            ));
        }
        Ok(ModeShapes {
            n_modes: r.n_modes,
            n_nodes: r.n_nodes,
            data: Arc::new(r.values),
        })
    }
}

impl ModeShapes {
    /// Wrap `data` of length `n_modes * n_nodes * 6` (layout in the type docs).
    pub fn new(n_modes: usize, n_nodes: usize, data: Vec<f64>) -> Result<Self, String> {
        if data.len() != n_modes * n_nodes * 6 {
            return Err(format!(
                "mode shapes have {} values, expected n_modes x n_nodes x 6 = {} x {} x 6 = {}",
                data.len(),
                n_modes,
                n_nodes,
                n_modes * n_nodes * 6
            ));
        }
        Ok(ModeShapes {
            n_modes,
            n_nodes,
            data: Arc::new(data),
        })
    }

    /// All zeros.
    pub fn zeros(n_modes: usize, n_nodes: usize) -> Self {
        ModeShapes {
            n_modes,
            n_nodes,
            data: Arc::new(vec![0.0; n_modes * n_nodes * 6]),
        }
    }

    /// Number of modes `n`.
    pub fn n_modes(&self) -> usize {
        self.n_modes
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.n_nodes
    }

    /// The raw values in `(mode, node, dof)` order.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// Mutable raw values in `(mode, node, dof)` order (copied first if a
    /// clone shares them).
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        Arc::make_mut(&mut self.data).as_mut_slice()
    }

    /// Mode `k`: `n_nodes * 6` values.
    pub fn mode(&self, k: usize) -> &[f64] {
        &self.data[k * self.n_nodes * 6..(k + 1) * self.n_nodes * 6]
    }

    /// The six DOFs of node `j` in mode `k`.
    pub fn at(&self, k: usize, j: usize) -> [f64; 6] {
        let o = (k * self.n_nodes + j) * 6;
        let mut v = [0.0; 6];
        v.copy_from_slice(&self.data[o..o + 6]);
        v
    }

    /// Set the six DOFs of node `j` in mode `k`.
    pub fn set(&mut self, k: usize, j: usize, v: [f64; 6]) {
        let o = (k * self.n_nodes + j) * 6;
        Arc::make_mut(&mut self.data)[o..o + 6].copy_from_slice(&v);
    }

    /// The translation (`U`, 3 x n) and rotation (`Psi`, 3 x n) rows of node `j`.
    pub fn node_rows(&self, j: usize) -> (nalgebra::Matrix3xX<f64>, nalgebra::Matrix3xX<f64>) {
        let mut U = nalgebra::Matrix3xX::zeros(self.n_modes);
        let mut Psi = nalgebra::Matrix3xX::zeros(self.n_modes);
        for k in 0..self.n_modes {
            let v = self.at(k, j);
            for d in 0..3 {
                U[(d, k)] = v[d];
                Psi[(d, k)] = v[d + 3];
            }
        }
        (U, Psi)
    }

    /// Keep the listed modes (0-based, in the order given).
    pub fn select(&self, modes: &[usize]) -> ModeShapes {
        let mut data = Vec::with_capacity(modes.len() * self.n_nodes * 6);
        for &k in modes {
            data.extend_from_slice(self.mode(k));
        }
        ModeShapes {
            n_modes: modes.len(),
            n_nodes: self.n_nodes,
            data: Arc::new(data),
        }
    }
}

/// The rigid-body mass matrix `D^T M D` of a component about `reference_point`,
/// in its basic axes (NASTRAN's grid point weight generator output):
/// `[[m I, -s~], [s~, J]]`, kg, kg m, kg m^2.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RigidMass {
    /// The point the matrix is about, m, basic frame.
    pub reference_point: Vector3<f64>,
    /// The 6x6 matrix, rows and columns `Tx, Ty, Tz, Rx, Ry, Rz`.
    pub matrix: Matrix6<f64>,
}

/// Modal participation factors `D^T M Phi` about `reference_point`: rows
/// `[L; H]` (kg^0.5 and kg^0.5 m for mass-normalised modes), one column per mode.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Participation {
    /// The point the rotational rows are about, m, basic frame.
    pub reference_point: Vector3<f64>,
    /// 6 x n factors.
    pub factors: Matrix6xX,
}

/// The modal data of one component, SI, in the component's own basic frame.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct ModalData {
    /// A name for messages (usually the file name).
    pub name: String,
    /// Where it came from: reader and file, for the report.
    pub origin: String,
    /// Node ids, one per node.
    pub node_ids: Vec<GridId>,
    /// Node positions `rho_j`, m, in the component's basic frame.
    pub positions: Vec<Vector3<f64>>,
    /// Lumped masses `m_j`, kg, one per node; `None` when nodal masses are unknown.
    pub masses: Option<Vec<f64>>,
    /// Nodal rotary inertias `J_j` about each node, kg m^2; `None` when all are zero.
    pub rotary_inertia: Option<Vec<Matrix3<f64>>>,
    /// Nodes clamped in the modal analysis (the interface / hinge).
    pub clamped: Vec<GridId>,
    /// Original mode numbers (1-based in the source), one per mode.
    pub mode_ids: Vec<u32>,
    /// Natural frequencies `f_k`, Hz.
    pub frequencies_hz: Vec<f64>,
    /// Modal damping ratios `zeta_k` from the source, if it gives them.
    pub damping: Option<Vec<f64>>,
    /// Mass-normalised mode shapes (`Phi^T M Phi = I`); `None` for an
    /// invariants-only component.
    pub shapes: Option<ModeShapes>,
    /// Rigid mass matrix from the source (GPWG), if given.
    pub rigid_mass: Option<RigidMass>,
    /// Participation factors from the source (MEFFMASS), if given.
    pub participation: Option<Participation>,
    /// Remarks made while reading (renormalisation, unit conversion, ...).
    pub notes: Vec<String>,
    /// Element edges between nodes, for drawing the structure only (no
    /// physics uses them): from the bdf's element cards or the open format's
    /// `edges`; empty when the source gives no connectivity (the report then
    /// draws the nodes alone).
    pub edges: Vec<(GridId, GridId)>,
}

impl ModalData {
    /// Number of modes `n`.
    pub fn n_modes(&self) -> usize {
        self.frequencies_hz.len()
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.node_ids.len()
    }

    /// Map from grid id to node index.
    pub fn index_map(&self) -> HashMap<GridId, usize> {
        self.node_ids
            .iter()
            .enumerate()
            .map(|(i, g)| (*g, i))
            .collect()
    }

    /// Index of grid `id`, if present.
    pub fn node_index(&self, id: GridId) -> Option<usize> {
        self.node_ids.iter().position(|g| *g == id)
    }

    /// Natural frequencies `Omega_k`, rad/s.
    pub fn omega(&self) -> Vec<f64> {
        self.frequencies_hz
            .iter()
            .map(|f| 2.0 * std::f64::consts::PI * f)
            .collect()
    }

    /// Check shapes, ranges and finiteness; the message names the first problem.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::invalid(self.name.clone(), m));
        let n_nodes = self.node_ids.len();
        if self.positions.len() != n_nodes {
            return bad(format!(
                "{} node ids but {} positions",
                n_nodes,
                self.positions.len()
            ));
        }
        let mut seen = HashMap::with_capacity(n_nodes);
        for (j, g) in self.node_ids.iter().enumerate() {
            if let Some(first) = seen.insert(*g, j) {
                return bad(format!(
                    "node id {g} appears twice (entries {first} and {j})"
                ));
            }
        }
        for (j, p) in self.positions.iter().enumerate() {
            if !p.iter().all(|x| x.is_finite()) {
                return bad(format!(
                    "node {} has a non-finite position",
                    self.node_ids[j]
                ));
            }
        }
        if let Some(m) = &self.masses {
            if m.len() != n_nodes {
                return bad(format!("{} masses for {} nodes", m.len(), n_nodes));
            }
            for (j, mj) in m.iter().enumerate() {
                if !(mj.is_finite() && *mj >= 0.0) {
                    return bad(format!(
                        "node {}: mass {mj} must be finite and >= 0",
                        self.node_ids[j]
                    ));
                }
            }
        }
        if let Some(ji) = &self.rotary_inertia {
            if ji.len() != n_nodes {
                return bad(format!(
                    "{} rotary inertias for {} nodes",
                    ji.len(),
                    n_nodes
                ));
            }
            for (j, J) in ji.iter().enumerate() {
                if let Err(e) = check_inertia(J, true) {
                    return bad(format!("node {}: rotary inertia {e}", self.node_ids[j]));
                }
            }
        }
        for c in &self.clamped {
            if !seen.contains_key(c) {
                return bad(format!("clamped node {c} is not among the nodes"));
            }
        }
        for (k, (a, b)) in self.edges.iter().enumerate() {
            for g in [a, b] {
                if !seen.contains_key(g) {
                    return bad(format!(
                        "edge {k} ({a}, {b}): node {g} is not among the nodes"
                    ));
                }
            }
        }
        let n = self.frequencies_hz.len();
        for (k, f) in self.frequencies_hz.iter().enumerate() {
            if !(f.is_finite() && *f > 0.0) {
                return bad(format!(
                    "mode {}: frequency {f} Hz must be finite and > 0 (fixed-interface modes have no rigid-body modes)",
                    k + 1
                ));
            }
        }
        if !self.mode_ids.is_empty() && self.mode_ids.len() != n {
            return bad(format!("{} mode ids for {} modes", self.mode_ids.len(), n));
        }
        if let Some(z) = &self.damping {
            if z.len() != n {
                return bad(format!("{} damping ratios for {} modes", z.len(), n));
            }
            for (k, zk) in z.iter().enumerate() {
                if !(zk.is_finite() && *zk >= 0.0 && *zk < 1.0) {
                    return bad(format!(
                        "mode {}: damping ratio {zk} must be in [0, 1)",
                        k + 1
                    ));
                }
            }
        }
        if let Some(s) = &self.shapes {
            if s.n_modes() != n || s.n_nodes() != n_nodes {
                return bad(format!(
                    "mode shapes are {} modes x {} nodes, expected {} x {}",
                    s.n_modes(),
                    s.n_nodes(),
                    n,
                    n_nodes
                ));
            }
            if let Some(i) = s.as_slice().iter().position(|x| !x.is_finite()) {
                let k = i / (6 * n_nodes);
                let j = (i / 6) % n_nodes;
                return bad(format!(
                    "mode {} at node {}: non-finite mode-shape value",
                    k + 1,
                    self.node_ids[j]
                ));
            }
        }
        if let Some(r) = &self.rigid_mass {
            if !r.matrix.iter().all(|x| x.is_finite()) {
                return bad("rigid mass matrix has non-finite entries".into());
            }
        }
        if let Some(p) = &self.participation {
            if p.factors.ncols() != n {
                return bad(format!(
                    "participation factors have {} columns for {} modes",
                    p.factors.ncols(),
                    n
                ));
            }
            if !p.factors.iter().all(|x| x.is_finite()) {
                return bad("participation factors have non-finite entries".into());
            }
        }
        if self.shapes.is_none() && (self.rigid_mass.is_none() || self.participation.is_none()) {
            return bad(
                "no mode shapes, and no rigid mass matrix with participation factors: nothing to compute the invariants from"
                    .into(),
            );
        }
        if self.shapes.is_some() && self.masses.is_none() && self.rigid_mass.is_none() {
            return bad("mode shapes but no masses: give nodal masses or the rigid mass matrix and participation factors".into());
        }
        Ok(())
    }

    /// Convert from `units` to SI in place. Mode shapes must be mass-normalised
    /// in the file's units; the SI shapes are then mass-normalised in kg:
    /// translations scale by `1 / sqrt(f_m)`, rotations by `1 / (f_l sqrt(f_m))`.
    pub fn convert_to_si(&mut self, units: &UnitSystem) {
        if units.is_si() {
            return;
        }
        let fl = units.length_factor();
        let fm = units.mass_factor();
        let sq = fm.sqrt();
        for p in &mut self.positions {
            *p *= fl;
        }
        if let Some(m) = &mut self.masses {
            m.iter_mut().for_each(|x| *x *= fm);
        }
        if let Some(ji) = &mut self.rotary_inertia {
            ji.iter_mut().for_each(|x| *x *= fm * fl * fl);
        }
        if let Some(s) = &mut self.shapes {
            for (i, x) in s.as_mut_slice().iter_mut().enumerate() {
                if i % 6 < 3 {
                    *x /= sq;
                } else {
                    *x /= fl * sq;
                }
            }
        }
        if let Some(r) = &mut self.rigid_mass {
            r.reference_point *= fl;
            for i in 0..6 {
                for j in 0..6 {
                    let li = if i < 3 { 0 } else { 1 };
                    let lj = if j < 3 { 0 } else { 1 };
                    r.matrix[(i, j)] *= fm * fl.powi(li + lj);
                }
            }
        }
        if let Some(p) = &mut self.participation {
            p.reference_point *= fl;
            for i in 0..6 {
                let f = if i < 3 { sq } else { sq * fl };
                for k in 0..p.factors.ncols() {
                    p.factors[(i, k)] *= f;
                }
            }
        }
        self.notes.push(format!("converted from {units} to m/kg/s"));
    }

    /// Rescale mode `k` by `1/sqrt(gm_k)` so that shapes given with generalized
    /// masses `gm_k` (NORM=MAX, POINT) become mass-normalised.
    pub fn renormalize(&mut self, generalized_masses: &[f64]) -> Result<()> {
        if generalized_masses.len() != self.n_modes() {
            return Err(Error::invalid(
                self.name.clone(),
                format!(
                    "{} generalized masses for {} modes",
                    generalized_masses.len(),
                    self.n_modes()
                ),
            ));
        }
        for (k, gm) in generalized_masses.iter().enumerate() {
            if !(gm.is_finite() && *gm > 0.0) {
                return Err(Error::invalid(
                    self.name.clone(),
                    format!("mode {}: generalized mass {gm} must be > 0", k + 1),
                ));
            }
        }
        let nn = self.n_nodes();
        if let Some(s) = &mut self.shapes {
            for (k, gm) in generalized_masses.iter().enumerate() {
                let f = 1.0 / gm.sqrt();
                s.as_mut_slice()[k * nn * 6..(k + 1) * nn * 6]
                    .iter_mut()
                    .for_each(|x| *x *= f);
            }
        }
        if let Some(p) = &mut self.participation {
            for (k, gm) in generalized_masses.iter().enumerate() {
                let f = 1.0 / gm.sqrt();
                p.factors.column_mut(k).iter_mut().for_each(|x| *x *= f);
            }
        }
        Ok(())
    }

    /// A copy keeping only the listed modes (0-based, in the order given).
    pub fn select_modes(&self, modes: &[usize]) -> ModalData {
        let mut out = self.clone();
        out.frequencies_hz = modes.iter().map(|&k| self.frequencies_hz[k]).collect();
        if !self.mode_ids.is_empty() {
            out.mode_ids = modes.iter().map(|&k| self.mode_ids[k]).collect();
        }
        out.damping = self
            .damping
            .as_ref()
            .map(|z| modes.iter().map(|&k| z[k]).collect());
        out.shapes = self.shapes.as_ref().map(|s| s.select(modes));
        out.participation = self.participation.as_ref().map(|p| Participation {
            reference_point: p.reference_point,
            factors: Matrix6xX::from_fn(modes.len(), |i, c| p.factors[(i, modes[c])]),
        });
        out
    }

    /// Rotate and translate the whole component: `p' = R p + t`, shapes and
    /// inertias rotated. Used to express a component in another frame (and by
    /// the frame-invariance tests).
    pub fn transformed(&self, R: &Matrix3<f64>, t: &Vector3<f64>) -> ModalData {
        let mut out = self.clone();
        for p in &mut out.positions {
            *p = R * *p + t;
        }
        if let Some(ji) = &mut out.rotary_inertia {
            for J in ji.iter_mut() {
                *J = R * *J * R.transpose();
            }
        }
        if let Some(s) = &mut out.shapes {
            for chunk in s.as_mut_slice().chunks_exact_mut(6) {
                let a = R * Vector3::new(chunk[0], chunk[1], chunk[2]);
                let b = R * Vector3::new(chunk[3], chunk[4], chunk[5]);
                chunk[..3].copy_from_slice(a.as_slice());
                chunk[3..].copy_from_slice(b.as_slice());
            }
        }
        let mut R6 = Matrix6::zeros();
        R6.fixed_view_mut::<3, 3>(0, 0).copy_from(R);
        R6.fixed_view_mut::<3, 3>(3, 3).copy_from(R);
        if let Some(r) = &mut out.rigid_mass {
            r.reference_point = R * r.reference_point + t;
            r.matrix = R6 * r.matrix * R6.transpose();
        }
        if let Some(p) = &mut out.participation {
            p.reference_point = R * p.reference_point + t;
            p.factors = R6 * &p.factors;
        }
        out
    }
}

/// Check a 3x3 inertia: finite, symmetric (to 1e-9 relative) and positive
/// (semi-)definite; `allow_zero` accepts positive semi-definite (nodal inertias).
pub fn check_inertia(J: &Matrix3<f64>, allow_zero: bool) -> Result<(), String> {
    if !J.iter().all(|x| x.is_finite()) {
        return Err("has non-finite entries".into());
    }
    let scale = J.abs().max();
    if (J - J.transpose()).abs().max() > 1e-9 * scale.max(f64::MIN_POSITIVE) {
        return Err("is not symmetric".into());
    }
    if scale == 0.0 {
        return if allow_zero {
            Ok(())
        } else {
            Err("is zero, expected positive definite".into())
        };
    }
    let eig = J.symmetric_eigenvalues();
    let min = eig.min();
    let tol = 1e-12 * scale;
    if allow_zero && min < -tol || !allow_zero && min <= tol {
        return Err(format!(
            "is not positive {}definite (smallest eigenvalue {min:.6e})",
            if allow_zero { "semi-" } else { "" }
        ));
    }
    Ok(())
}
