//! Shared helpers of the end-to-end tests: a small, independent 3D beam
//! finite-element assembler (12-DOF Euler-Bernoulli beams, lumped masses,
//! rigid links) that produces both component fixed-interface modes and whole
//! spacecraft free-free frequencies, and builders of test spacecraft.
//!
//! Nothing here uses dasfa-core's physics: it is the reference the core is
//! checked against. Eigen-solutions use nalgebra (the core uses faer).
#![allow(non_snake_case, missing_docs, clippy::needless_range_loop)]

pub mod python;
pub mod spacecraft;

use std::collections::HashMap;

use dasfa_core::modal::{GridId, ModalData, ModeShapes};
use nalgebra::{DMatrix, Matrix3, Vector3};

/// Section and material of a beam.
#[derive(Debug, Clone, Copy)]
pub struct BeamProps {
    pub E: f64,
    pub G: f64,
    pub A: f64,
    pub Iy: f64,
    pub Iz: f64,
    pub J: f64,
    /// mass per length, kg/m
    pub rho_A: f64,
}

impl BeamProps {
    /// A solid circular aluminium-like rod of radius `r`.
    pub fn rod(r: f64, E: f64, rho: f64) -> BeamProps {
        let A = std::f64::consts::PI * r * r;
        let I = std::f64::consts::PI * r.powi(4) / 4.0;
        BeamProps {
            E,
            G: E / 2.6,
            A,
            Iy: I,
            Iz: I,
            J: 2.0 * I,
            rho_A: rho * A,
        }
    }
}

/// A finite-element model: nodes with 6 DOFs each, K and M assembled densely.
#[derive(Debug, Clone, Default)]
pub struct FeModel {
    pub ids: Vec<u32>,
    pub pos: Vec<Vector3<f64>>,
    pub K: DMatrix<f64>,
    pub M: DMatrix<f64>,
    /// lumped translational mass per node
    pub mass: Vec<f64>,
    /// lumped rotary inertia per node (about the node)
    pub rot: Vec<Matrix3<f64>>,
}

pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

impl FeModel {
    pub fn new() -> FeModel {
        FeModel::default()
    }

    pub fn n_nodes(&self) -> usize {
        self.ids.len()
    }

    pub fn index(&self, id: u32) -> usize {
        self.ids.iter().position(|x| *x == id).expect("node id")
    }

    pub fn add_node(&mut self, id: u32, p: Vector3<f64>) -> usize {
        self.ids.push(id);
        self.pos.push(p);
        self.mass.push(0.0);
        self.rot.push(Matrix3::zeros());
        let n = 6 * self.ids.len();
        let mut K = DMatrix::zeros(n, n);
        let mut M = DMatrix::zeros(n, n);
        if n > 6 {
            K.view_mut((0, 0), (n - 6, n - 6)).copy_from(&self.K);
            M.view_mut((0, 0), (n - 6, n - 6)).copy_from(&self.M);
        }
        self.K = K;
        self.M = M;
        self.ids.len() - 1
    }

    pub fn add_mass(&mut self, node: usize, m: f64, J: Matrix3<f64>) {
        self.mass[node] += m;
        self.rot[node] += J;
        for d in 0..3 {
            self.M[(6 * node + d, 6 * node + d)] += m;
        }
        for r in 0..3 {
            for c in 0..3 {
                self.M[(6 * node + 3 + r, 6 * node + 3 + c)] += J[(r, c)];
            }
        }
    }

    /// A beam between nodes a and b; `up` fixes the local y axis
    /// (local x along the beam, local z = x cross up). Half the element mass
    /// goes to each end, with a small rotary inertia so that M is definite.
    pub fn add_beam(&mut self, a: usize, b: usize, p: &BeamProps, up: &Vector3<f64>) {
        let d = self.pos[b] - self.pos[a];
        let L = d.norm();
        let ex = d / L;
        let ez = ex.cross(up).normalize();
        let ey = ez.cross(&ex);
        let lam = Matrix3::from_rows(&[ex.transpose(), ey.transpose(), ez.transpose()]);
        let k = local_beam_stiffness(p, L);
        let mut T = DMatrix::zeros(12, 12);
        for blk in 0..4 {
            T.view_mut((3 * blk, 3 * blk), (3, 3)).copy_from(&lam);
        }
        let kg = T.transpose() * k * &T;
        let dofs: Vec<usize> = (0..6)
            .map(|i| 6 * a + i)
            .chain((0..6).map(|i| 6 * b + i))
            .collect();
        for (i, &gi) in dofs.iter().enumerate() {
            for (j, &gj) in dofs.iter().enumerate() {
                self.K[(gi, gj)] += kg[(i, j)];
            }
        }
        let me = p.rho_A * L / 2.0;
        let jr = me * L * L / 120.0;
        let Jn = Matrix3::identity() * jr;
        self.add_mass(a, me, Jn);
        self.add_mass(b, me, Jn);
    }

    /// A chain of `n_el` beams from node `a` to a new end point, creating
    /// nodes with ids `first_id..`; returns the node indices along the chain
    /// (including `a`).
    pub fn add_chain(
        &mut self,
        a: usize,
        end: Vector3<f64>,
        n_el: usize,
        first_id: u32,
        p: &BeamProps,
        up: &Vector3<f64>,
    ) -> Vec<usize> {
        let start = self.pos[a];
        let mut out = vec![a];
        for e in 1..=n_el {
            let q = start + (end - start) * (e as f64 / n_el as f64);
            let nidx = self.add_node(first_id + e as u32 - 1, q);
            let prev = *out.last().unwrap();
            self.add_beam(prev, nidx, p, up);
            out.push(nidx);
        }
        out
    }

    /// Fixed-interface modes with the nodes `clamped` held: all of them,
    /// mass-normalised, as open-format modal data (SI).
    pub fn clamped_modes(&self, name: &str, clamped: &[usize]) -> ModalData {
        let nn = self.n_nodes();
        let free: Vec<usize> = (0..6 * nn)
            .filter(|d| !clamped.contains(&(d / 6)))
            .collect();
        let Kf = DMatrix::from_fn(free.len(), free.len(), |i, j| self.K[(free[i], free[j])]);
        let Mf = DMatrix::from_fn(free.len(), free.len(), |i, j| self.M[(free[i], free[j])]);
        let (lam, X) = gen_eig(&Kf, &Mf);
        let n = lam.len();
        let mut shapes = ModeShapes::zeros(n, nn);
        for k in 0..n {
            for (i, &d) in free.iter().enumerate() {
                let mut v = shapes.at(k, d / 6);
                v[d % 6] = X[(i, k)];
                shapes.set(k, d / 6, v);
            }
        }
        ModalData {
            name: name.into(),
            origin: format!("test FE model {name}"),
            node_ids: self.ids.iter().map(|i| GridId(*i)).collect(),
            positions: self.pos.clone(),
            masses: Some(self.mass.clone()),
            rotary_inertia: Some(self.rot.clone()),
            clamped: clamped.iter().map(|&j| GridId(self.ids[j])).collect(),
            mode_ids: (1..=n as u32).collect(),
            frequencies_hz: lam
                .iter()
                .map(|l| l.sqrt() / (2.0 * std::f64::consts::PI))
                .collect(),
            shapes: Some(shapes),
            ..Default::default()
        }
    }
}

/// Local 12x12 stiffness of a 3D Euler-Bernoulli beam (DOFs u, v, w, rx, ry, rz at each end).
pub fn local_beam_stiffness(p: &BeamProps, L: f64) -> DMatrix<f64> {
    let mut k = DMatrix::zeros(12, 12);
    let ea = p.E * p.A / L;
    let gj = p.G * p.J / L;
    let (ez, ey) = (p.E * p.Iz, p.E * p.Iy);
    let L2 = L * L;
    let L3 = L2 * L;
    let mut s = |i: usize, j: usize, v: f64| {
        k[(i, j)] += v;
        if i != j {
            k[(j, i)] += v;
        }
    };
    s(0, 0, ea);
    s(6, 6, ea);
    s(0, 6, -ea);
    s(3, 3, gj);
    s(9, 9, gj);
    s(3, 9, -gj);
    // bending in the local xy plane (v, rz) with E Iz
    s(1, 1, 12.0 * ez / L3);
    s(7, 7, 12.0 * ez / L3);
    s(1, 7, -12.0 * ez / L3);
    s(1, 5, 6.0 * ez / L2);
    s(1, 11, 6.0 * ez / L2);
    s(7, 5, -6.0 * ez / L2);
    s(7, 11, -6.0 * ez / L2);
    s(5, 5, 4.0 * ez / L);
    s(11, 11, 4.0 * ez / L);
    s(5, 11, 2.0 * ez / L);
    // bending in the local xz plane (w, ry) with E Iy
    s(2, 2, 12.0 * ey / L3);
    s(8, 8, 12.0 * ey / L3);
    s(2, 8, -12.0 * ey / L3);
    s(2, 4, -6.0 * ey / L2);
    s(2, 10, -6.0 * ey / L2);
    s(8, 4, 6.0 * ey / L2);
    s(8, 10, 6.0 * ey / L2);
    s(4, 4, 4.0 * ey / L);
    s(10, 10, 4.0 * ey / L);
    s(4, 10, 2.0 * ey / L);
    k
}

/// Symmetric-definite generalised eigenproblem with nalgebra (Cholesky +
/// symmetric eigen), eigenvalues ascending, vectors mass-normalised.
pub fn gen_eig(K: &DMatrix<f64>, M: &DMatrix<f64>) -> (Vec<f64>, DMatrix<f64>) {
    let n = M.nrows();
    let ch = M.clone().cholesky().expect("M positive definite");
    let L = ch.l();
    let Linv = L.clone().try_inverse().expect("invertible");
    let A = &Linv * K * Linv.transpose();
    let A = (&A + A.transpose()) * 0.5;
    let eig = A.symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let lam: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    let V = DMatrix::from_fn(n, n, |r, c| eig.eigenvectors[(r, order[c])]);
    let X = Linv.transpose() * V;
    (lam, X)
}

/// A rigid link: `slave` follows `master` rigidly. Used to build the
/// constraint matrix `G` with `u_full = G u_independent`.
pub fn rigid_constraint(pos: &[Vector3<f64>], links: &HashMap<usize, usize>) -> DMatrix<f64> {
    let nn = pos.len();
    let indep: Vec<usize> = (0..nn).filter(|j| !links.contains_key(j)).collect();
    let col_of: HashMap<usize, usize> = indep.iter().enumerate().map(|(c, &j)| (j, c)).collect();
    let mut G = DMatrix::zeros(6 * nn, 6 * indep.len());
    for j in 0..nn {
        match links.get(&j) {
            None => {
                let c = col_of[&j];
                for d in 0..6 {
                    G[(6 * j + d, 6 * c + d)] = 1.0;
                }
            }
            Some(&m) => {
                let c = col_of[&m];
                let r = pos[j] - pos[m];
                // u_j = u_m + theta_m x r = u_m - r~ theta_m
                let rt = skew(&r);
                for a in 0..3 {
                    G[(6 * j + a, 6 * c + a)] = 1.0;
                    G[(6 * j + 3 + a, 6 * c + 3 + a)] = 1.0;
                    for b in 0..3 {
                        G[(6 * j + a, 6 * c + 3 + b)] = -rt[(a, b)];
                    }
                }
            }
        }
    }
    G
}

/// Merge several FE models into one global model. Each part lists its nodes'
/// global indices; rotations `R` map the part's frame to the global one and
/// `t` translates it.
pub struct Merge {
    pub pos: Vec<Vector3<f64>>,
    pub K: DMatrix<f64>,
    pub M: DMatrix<f64>,
}

impl Merge {
    pub fn new(n_nodes: usize) -> Merge {
        Merge {
            pos: vec![Vector3::zeros(); n_nodes],
            K: DMatrix::zeros(6 * n_nodes, 6 * n_nodes),
            M: DMatrix::zeros(6 * n_nodes, 6 * n_nodes),
        }
    }

    /// Add `part` with node j at global node `map[j]`, after `p_global = R p + t`.
    pub fn add(&mut self, part: &FeModel, map: &[usize], R: &Matrix3<f64>, t: &Vector3<f64>) {
        let nn = part.n_nodes();
        let mut T = DMatrix::zeros(6 * nn, 6 * nn);
        for j in 0..2 * nn {
            T.view_mut((3 * j, 3 * j), (3, 3)).copy_from(R);
        }
        let Kg = &T * &part.K * T.transpose();
        let Mg = &T * &part.M * T.transpose();
        for j in 0..nn {
            self.pos[map[j]] = R * part.pos[j] + t;
        }
        for a in 0..6 * nn {
            for b in 0..6 * nn {
                let (ga, gb) = (6 * map[a / 6] + a % 6, 6 * map[b / 6] + b % 6);
                self.K[(ga, gb)] += Kg[(a, b)];
                self.M[(ga, gb)] += Mg[(a, b)];
            }
        }
    }

    /// Add a rigid body's 6x6 mass matrix about node `g` (mass `m`, centre of
    /// mass offset `c` from the node, inertia `Ic` about the centre of mass).
    pub fn add_rigid(&mut self, g: usize, m: f64, c: &Vector3<f64>, Ic: &Matrix3<f64>) {
        let ct = skew(c);
        let J = Ic + m * (c.dot(c) * Matrix3::identity() - c * c.transpose());
        for a in 0..3 {
            self.M[(6 * g + a, 6 * g + a)] += m;
            for b in 0..3 {
                // [[m I, -m c~], [m c~, J]]
                self.M[(6 * g + a, 6 * g + 3 + b)] += -m * ct[(a, b)];
                self.M[(6 * g + 3 + a, 6 * g + b)] += m * ct[(a, b)];
                self.M[(6 * g + 3 + a, 6 * g + 3 + b)] += J[(a, b)];
            }
        }
    }

    /// Free-free frequencies (Hz) after the rigid links.
    pub fn frequencies_hz(&self, links: &HashMap<usize, usize>) -> Vec<f64> {
        let G = rigid_constraint(&self.pos, links);
        let K = G.transpose() * &self.K * &G;
        let M = G.transpose() * &self.M * &G;
        let (lam, _) = gen_eig(&K, &M);
        lam.iter()
            .map(|l| l.signum() * l.abs().sqrt() / (2.0 * std::f64::consts::PI))
            .collect()
    }
}
