//! The hybrid-coordinate invariants `m, s, J, L, H` of a component.
#![allow(non_snake_case)]

use nalgebra::{Matrix3, Matrix3xX, Vector3};
use rayon::prelude::*;

use super::{GridId, ModalData, RigidBody};
use crate::error::{Error, Result};
use crate::frame::skew;

/// How a component's invariants were obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InvariantSource {
    /// From nodal (lumped) masses and mode shapes.
    Lumped,
    /// From the rigid mass matrix (GPWG) and the participation factors (MEFFMASS).
    RigidAndParticipation,
}

/// Invariants of one component about a reference point, in its frame (docs/theory.md section 2).
#[derive(Debug, Clone)]
pub struct Invariants {
    /// Reference point the first moment and rotational terms are about, m.
    pub reference_point: Vector3<f64>,
    /// Total mass `m`, kg.
    pub m: f64,
    /// First moment `s = sum m_j rho_j`, kg m.
    pub s: Vector3<f64>,
    /// Inertia `J` about the reference point, kg m^2.
    pub J: Matrix3<f64>,
    /// Translational participation `L` (3 x n), kg^0.5.
    pub L: Matrix3xX<f64>,
    /// Rotational participation `H` about the reference point (3 x n), kg^0.5 m.
    pub H: Matrix3xX<f64>,
    /// Natural frequencies `Omega`, rad/s.
    pub omega: Vec<f64>,
    /// Mass of the unclamped nodes `m_free`, kg (Hughes identity).
    pub m_free: f64,
    /// First moment of the unclamped nodes about the reference point
    /// `s_free`, kg m (Hughes identity `sum_k L_k H_k^T = -s_free~`).
    pub s_free: Vector3<f64>,
    /// Inertia of the unclamped nodes about the reference point `J_free`, kg m^2.
    pub J_free: Matrix3<f64>,
    /// Generalised mass of each mode with the lumped masses,
    /// `sum m_j |T_j|^2 + R_j^T J_j R_j` (1 for mass-normalised lumped models);
    /// empty when computed from participation factors.
    pub generalized_mass: Vec<f64>,
    /// Where the numbers came from.
    pub source: InvariantSource,
}

/// Inertia completeness (Hughes): per axis, the fraction of the free mass /
/// inertia that the kept modes represent.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Completeness {
    /// `sum_k L_ak^2 / m_free` for a = x, y, z.
    pub translation: [f64; 3],
    /// `sum_k H_ak^2 / J_free,aa` for a = x, y, z.
    pub rotation: [f64; 3],
    /// Per mode, the effective-mass fraction on each of the six axes
    /// (`L_ak^2 / m_free`, `H_ak^2 / J_free,aa`).
    pub mode_fractions: Vec<[f64; 6]>,
}

impl Invariants {
    /// Number of modes `n`.
    pub fn n_modes(&self) -> usize {
        self.omega.len()
    }

    /// The invariants of the modes `kept` (indices into this set, in
    /// order): their columns of `L`, `H`, frequencies and generalised
    /// masses; the rigid-body and free-mass terms do not depend on the
    /// modes and stay as they are. Equal to recomputing them from the
    /// selected modal data ([`super::ModalData::select_modes`]).
    pub fn select(&self, kept: &[usize]) -> Invariants {
        let pick = |m: &Matrix3xX<f64>| Matrix3xX::from_fn(kept.len(), |r, c| m[(r, kept[c])]);
        let mut out = self.clone();
        out.L = pick(&self.L);
        out.H = pick(&self.H);
        out.omega = kept.iter().map(|&k| self.omega[k]).collect();
        if !self.generalized_mass.is_empty() {
            out.generalized_mass = kept.iter().map(|&k| self.generalized_mass[k]).collect();
        }
        out
    }

    /// The same invariants about another point `p` (same axes):
    /// `s_P = s_G + m (p_G - p_P)`, `H_P = H_G + (p_G - p_P)~ L`, `J` by the
    /// parallel-axis rule through the centre of mass; `s_free`, `J_free` the
    /// same way with the free mass, so the Hughes identities hold about `p`
    /// too and [`Invariants::completeness`] is about `p`.
    pub fn about(&self, p: &Vector3<f64>) -> Invariants {
        let d = self.reference_point - p;
        let mut out = self.clone();
        out.reference_point = *p;
        let all = self.rigid().about(&-d);
        (out.s, out.J) = (all.s, all.J);
        let free = self.rigid_free().about(&-d);
        (out.s_free, out.J_free) = (free.s, free.J);
        out.H = &self.H + skew(&d) * &self.L;
        out
    }

    /// The rigid-body properties `m`, `s`, `J` about the reference point.
    pub fn rigid(&self) -> RigidBody {
        RigidBody {
            m: self.m,
            s: self.s,
            J: self.J,
        }
    }

    /// The rigid-body properties of the unclamped nodes, `m_free`,
    /// `s_free`, `J_free`, about the reference point.
    pub fn rigid_free(&self) -> RigidBody {
        RigidBody {
            m: self.m_free,
            s: self.s_free,
            J: self.J_free,
        }
    }

    /// Inertia completeness of these modes (meaningful about the clamp point).
    pub fn completeness(&self) -> Completeness {
        let n = self.n_modes();
        let mut mode_fractions = Vec::with_capacity(n);
        let mut translation = [0.0; 3];
        let mut rotation = [0.0; 3];
        let jd = [
            self.J_free[(0, 0)],
            self.J_free[(1, 1)],
            self.J_free[(2, 2)],
        ];
        for k in 0..n {
            let mut f = [0.0; 6];
            for a in 0..3 {
                f[a] = frac(self.L[(a, k)].powi(2), self.m_free);
                f[a + 3] = frac(self.H[(a, k)].powi(2), jd[a]);
                translation[a] += f[a];
                rotation[a] += f[a + 3];
            }
            mode_fractions.push(f);
        }
        Completeness {
            translation,
            rotation,
            mode_fractions,
        }
    }
}

fn frac(x: f64, full: f64) -> f64 {
    if full > 0.0 {
        x / full
    } else {
        0.0
    }
}

impl ModalData {
    /// The invariants about `reference_point` (m, basic frame of the component).
    ///
    /// Lumped masses and mode shapes are used when both are present; otherwise
    /// the rigid mass matrix and participation factors. See
    /// [`ModalData::invariants_from_participation`] to force the second route.
    pub fn invariants(&self, reference_point: &Vector3<f64>) -> Result<Invariants> {
        if self.masses.is_some() && self.shapes.is_some() {
            self.invariants_lumped(reference_point)
        } else {
            self.invariants_from_participation(reference_point)
        }
    }

    /// Invariants from nodal masses and mode shapes, one pass over the shapes.
    pub fn invariants_lumped(&self, reference_point: &Vector3<f64>) -> Result<Invariants> {
        let (Some(masses), Some(shapes)) = (&self.masses, &self.shapes) else {
            return Err(Error::invalid(
                self.name.clone(),
                "lumped invariants need nodal masses and mode shapes",
            ));
        };
        let nn = self.n_nodes();
        let rot_len = self.rotary_inertia.as_ref().map_or(nn, |r| r.len());
        if shapes.n_nodes() != nn
            || masses.len() != nn
            || self.positions.len() != nn
            || rot_len != nn
        {
            return Err(Error::invalid(
                self.name.clone(),
                format!(
                    "{nn} nodes but {} positions, {} masses, {rot_len} rotary inertias and mode shapes of {} nodes",
                    self.positions.len(),
                    masses.len(),
                    shapes.n_nodes()
                ),
            ));
        }
        // Sorted, searched by bisection: no hashing (and no random hash seed,
        // so the instruction count of this pass is the same on every run).
        let mut clamped: Vec<GridId> = self.clamped.clone();
        clamped.sort_unstable();
        let mut m = 0.0;
        let mut s = Vector3::zeros();
        let mut J = Matrix3::zeros();
        let mut m_free = 0.0;
        let mut s_free = Vector3::zeros();
        let mut J_free = Matrix3::zeros();
        let mut weights = Vec::with_capacity(nn);
        for j in 0..nn {
            let rho = self.positions[j] - reference_point;
            let mj = masses[j];
            let mut Jj = mj * (rho.dot(&rho) * Matrix3::identity() - rho * rho.transpose());
            let mut w = NodeWeights {
                m: mj,
                mrho: [mj * rho.x, mj * rho.y, mj * rho.z],
                J: [0.0; 9],
            };
            if let Some(ri) = &self.rotary_inertia {
                Jj += ri[j];
                w.J.copy_from_slice(ri[j].as_slice());
            }
            m += mj;
            s += mj * rho;
            J += Jj;
            if clamped.binary_search(&self.node_ids[j]).is_err() {
                m_free += mj;
                s_free += mj * rho;
                J_free += Jj;
            }
            weights.push(w);
        }
        let n = shapes.n_modes();
        let cols = participation(shapes, &weights, self.rotary_inertia.is_some());
        let mut L = Matrix3xX::zeros(n);
        let mut H = Matrix3xX::zeros(n);
        let mut generalized_mass = Vec::with_capacity(n);
        for (k, c) in cols.iter().enumerate() {
            for a in 0..3 {
                L[(a, k)] = c[a];
                H[(a, k)] = c[a + 3];
            }
            generalized_mass.push(c[6]);
        }
        Ok(Invariants {
            reference_point: *reference_point,
            m,
            s,
            J,
            L,
            H,
            omega: self.omega(),
            m_free,
            s_free,
            J_free,
            generalized_mass,
            source: InvariantSource::Lumped,
        })
    }

    /// Invariants from the rigid mass matrix and the participation factors
    /// (consistent mass: no nodal masses needed), shifted to `reference_point`.
    pub fn invariants_from_participation(
        &self,
        reference_point: &Vector3<f64>,
    ) -> Result<Invariants> {
        let (Some(rm), Some(pf)) = (&self.rigid_mass, &self.participation) else {
            return Err(Error::invalid(
                self.name.clone(),
                "invariants need nodal masses with mode shapes, or the rigid mass matrix with participation factors",
            ));
        };
        let M0 = &rm.matrix;
        let m = M0[(0, 0)];
        if m.is_nan() || m <= 0.0 {
            return Err(Error::invalid(
                self.name.clone(),
                format!("rigid mass matrix has mass {m}, expected > 0"),
            ));
        }
        let RigidBody { s: s0, J: J0, .. } = RigidBody::from_matrix6(M0);
        let n = pf.factors.ncols();
        let L = Matrix3xX::from_fn(n, |a, k| pf.factors[(a, k)]);
        let H0 = Matrix3xX::from_fn(n, |a, k| pf.factors[(a + 3, k)]);
        // Bring the participation to the rigid-mass reference point first.
        let dp = pf.reference_point - rm.reference_point;
        let H_rm = H0 + skew(&dp) * &L;
        let base = Invariants {
            reference_point: rm.reference_point,
            m,
            s: s0,
            J: J0,
            L,
            H: H_rm,
            omega: self.omega(),
            m_free: m,
            s_free: s0,
            J_free: J0,
            generalized_mass: Vec::new(),
            source: InvariantSource::RigidAndParticipation,
        };
        let mut out = base.about(reference_point);
        // Remove what sits on the clamped nodes when nodal masses say so.
        if let Some(masses) = &self.masses {
            let idx = self.index_map();
            for c in &self.clamped {
                if let Some(&j) = idx.get(c) {
                    let rho = self.positions[j] - reference_point;
                    let mj = masses[j];
                    out.m_free -= mj;
                    out.s_free -= mj * rho;
                    out.J_free -=
                        mj * (rho.dot(&rho) * Matrix3::identity() - rho * rho.transpose());
                    if let Some(ri) = &self.rotary_inertia {
                        out.J_free -= ri[j];
                    }
                }
            }
        }
        Ok(out)
    }
}

/// What the participation pass needs of node `j`: `m_j`, `m_j rho_j` and the
/// rotary inertia `J_j` (column-major, zero when absent).
#[derive(Debug, Clone, Copy)]
struct NodeWeights {
    m: f64,
    mrho: [f64; 3],
    J: [f64; 9],
}

/// Nodes per block of the participation pass: a block's weights (104 bytes a
/// node, 13 KiB) stay in L1 while the block's slice of every mode streams past.
const NODE_BLOCK: usize = 128;

/// Below this many shape values (`6 n_nodes n_modes`) the participation
/// sums run on the calling thread: about 0.1 ms of work, the cost of
/// handing ranges to the rayon pool and waiting for them on two cores.
const PARALLEL_MIN_SHAPE_VALUES: usize = 1 << 18;

/// Modes summed side by side (SIMD lanes: each lane is one mode, so the
/// weights of a node are loaded once for all of them).
const LANES: usize = 4;

/// Per mode `[L (3), H (3), generalised mass]` from the lumped masses: the hot
/// loop of assembly, one pass over the `n_modes * n_nodes * 6` shape values.
///
/// Rayon splits the modes into contiguous ranges; each range is walked node
/// block by node block, [`LANES`] modes at a time per block, so the nodal
/// weights come from L1 rather than once per mode from memory, and the
/// translations and rotations are used in the same pass. Every mode's sums
/// run over the nodes in order, whatever the thread count, block size or lane
/// grouping, so the result depends on none of them.
fn participation(
    shapes: &super::ModeShapes,
    weights: &[NodeWeights],
    rotary: bool,
) -> Vec<[f64; 7]> {
    let n = shapes.n_modes();
    let nn = shapes.n_nodes();
    let mut cols = vec![[0.0; 7]; n];
    if n == 0 || nn == 0 {
        return cols;
    }
    // A few ranges per thread for load balance, a multiple of LANES modes
    // each; a small component in one range on this thread (waking the pool
    // costs more than its sums: DASFA 2.0's components take microseconds).
    let parallel = n * nn >= PARALLEL_MIN_SHAPE_VALUES / 6;
    let per = if parallel {
        n.div_ceil(4 * rayon::current_num_threads())
            .next_multiple_of(LANES)
    } else {
        n.next_multiple_of(LANES)
    };
    let range = |(c, out): (usize, &mut [[f64; 7]])| {
        let k0 = c * per;
        let mut acc = vec![[0.0; 10]; out.len()];
        for (b, w) in weights.chunks(NODE_BLOCK).enumerate() {
            let nodes = b * NODE_BLOCK * 6..(b * NODE_BLOCK + w.len()) * 6;
            let slice = |i: usize| &shapes.mode(k0 + i)[nodes.clone()];
            let mut groups = acc.chunks_exact_mut(LANES);
            let mut i = 0;
            for a in &mut groups {
                let v = [slice(i), slice(i + 1), slice(i + 2), slice(i + 3)];
                if rotary {
                    lane_sums::<true, LANES>(v, w, a);
                } else {
                    lane_sums::<false, LANES>(v, w, a);
                }
                i += LANES;
            }
            for a in groups.into_remainder() {
                if rotary {
                    lane_sums::<true, 1>([slice(i)], w, std::slice::from_mut(a));
                } else {
                    lane_sums::<false, 1>([slice(i)], w, std::slice::from_mut(a));
                }
                i += 1;
            }
        }
        for (o, a) in out.iter_mut().zip(&acc) {
            // translational and rotational parts of H
            *o = [
                a[0],
                a[1],
                a[2],
                a[3] + a[7],
                a[4] + a[8],
                a[5] + a[9],
                a[6],
            ];
        }
    };
    if parallel {
        cols.par_chunks_mut(per).enumerate().for_each(range);
    } else {
        cols.chunks_mut(per).enumerate().for_each(range);
    }
    cols
}

/// Add one node block of `NL` modes (`v[l]`: mode `l`'s DOFs of the block's
/// nodes) to `acc[l] = [L (3), H_t (3), gm, H_r (3)]`, `H_t` the `(m rho) x t`
/// part and `H_r` the `J w` part of `H`.
#[inline(always)]
fn lane_sums<const ROT: bool, const NL: usize>(
    v: [&[f64]; NL],
    w: &[NodeWeights],
    acc: &mut [[f64; 10]],
) {
    // a[term][lane], so that each operation below is one across the lanes
    let mut a = [[0.0f64; NL]; 10];
    for (i, t) in a.iter_mut().enumerate() {
        for (l, x) in t.iter_mut().enumerate() {
            *x = acc[l][i];
        }
    }
    // Each mode's DOFs cut to the block's length, so that the row slicing
    // below needs no bounds checks the compiler cannot remove.
    let nj = v
        .iter()
        .map(|v| v.len() / 6)
        .min()
        .unwrap_or(0)
        .min(w.len());
    let rows: [&[f64]; NL] = std::array::from_fn(|l| &v[l][..6 * nj]);
    for (j, w) in w[..nj].iter().enumerate() {
        let r: [&[f64]; NL] = std::array::from_fn(|l| &rows[l][6 * j..6 * j + 6]);
        let d = |c: usize| -> [f64; NL] { std::array::from_fn(|l| r[l][c]) };
        let (tx, ty, tz) = (d(0), d(1), d(2));
        let mj = w.m;
        let r = &w.mrho;
        for l in 0..NL {
            a[0][l] += mj * tx[l];
            a[1][l] += mj * ty[l];
            a[2][l] += mj * tz[l];
            // (m rho) x t
            a[3][l] += r[1] * tz[l] - r[2] * ty[l];
            a[4][l] += r[2] * tx[l] - r[0] * tz[l];
            a[5][l] += r[0] * ty[l] - r[1] * tx[l];
            a[6][l] += mj * (tx[l] * tx[l] + ty[l] * ty[l] + tz[l] * tz[l]);
        }
        if ROT {
            let (ax, ay, az) = (d(3), d(4), d(5));
            let J = &w.J;
            for l in 0..NL {
                let jx = J[0] * ax[l] + J[3] * ay[l] + J[6] * az[l];
                let jy = J[1] * ax[l] + J[4] * ay[l] + J[7] * az[l];
                let jz = J[2] * ax[l] + J[5] * ay[l] + J[8] * az[l];
                a[7][l] += jx;
                a[8][l] += jy;
                a[9][l] += jz;
                a[6][l] += ax[l] * jx + ay[l] * jy + az[l] * jz;
            }
        }
    }
    for (i, t) in a.iter().enumerate() {
        for (l, x) in t.iter().enumerate() {
            acc[l][i] = *x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::modal::ModeShapes;

    /// A component with `nn` nodes and `n` modes, pseudo-random (fixed LCG),
    /// with full symmetric positive rotary inertias when `rotary`.
    fn component(nn: usize, n: usize, rotary: bool) -> ModalData {
        let mut x: u64 = 12345;
        let mut rnd = move || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let positions = (0..nn)
            .map(|_| Vector3::new(rnd(), rnd(), rnd()) * 4.0)
            .collect();
        let masses = (0..nn).map(|_| 1.0 + rnd()).collect();
        let rotary_inertia = rotary.then(|| {
            (0..nn)
                .map(|_| {
                    let a = Matrix3::from_fn(|_, _| rnd());
                    a * a.transpose() + Matrix3::identity() * 0.1
                })
                .collect()
        });
        let data = (0..n * nn * 6).map(|_| rnd()).collect();
        ModalData {
            name: "test".into(),
            node_ids: (1..=nn as u32).map(GridId).collect(),
            positions,
            masses: Some(masses),
            rotary_inertia,
            clamped: vec![GridId(3), GridId(1)],
            frequencies_hz: (0..n).map(|k| 1.0 + k as f64).collect(),
            shapes: Some(ModeShapes::new(n, nn, data).unwrap()),
            ..ModalData::default()
        }
    }

    /// The definitions (docs/theory.md section 2), mode by mode with nalgebra:
    /// `L = sum m t`, `H = sum m rho x t + J w`, `gm = sum m t.t + w.J w`.
    fn naive(d: &ModalData, p: &Vector3<f64>) -> Vec<[f64; 7]> {
        let s = d.shapes.as_ref().unwrap();
        let m = d.masses.as_ref().unwrap();
        (0..s.n_modes())
            .map(|k| {
                let (mut L, mut H, mut gm) = (Vector3::zeros(), Vector3::zeros(), 0.0);
                for j in 0..s.n_nodes() {
                    let v = s.at(k, j);
                    let t = Vector3::new(v[0], v[1], v[2]);
                    let w = Vector3::new(v[3], v[4], v[5]);
                    let rho = d.positions[j] - p;
                    L += m[j] * t;
                    H += m[j] * rho.cross(&t);
                    gm += m[j] * t.dot(&t);
                    if let Some(ri) = &d.rotary_inertia {
                        H += ri[j] * w;
                        gm += w.dot(&(ri[j] * w));
                    }
                }
                [L.x, L.y, L.z, H.x, H.y, H.z, gm]
            })
            .collect()
    }

    #[test]
    fn blocked_participation_matches_the_definition() {
        // sizes off every multiple of the block (128 nodes), the lane count (4
        // modes) and the thread split, with and without rotary inertia
        for &(nn, n) in &[(1, 1), (7, 3), (300, 11), (129, 4), (257, 9)] {
            for rotary in [false, true] {
                let d = component(nn, n, rotary);
                let p = Vector3::new(0.3, -0.2, 0.1);
                let inv = d.invariants_lumped(&p).unwrap();
                let want = naive(&d, &p);
                let scale = want.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
                for (k, w) in want.iter().enumerate() {
                    let got = [
                        inv.L[(0, k)],
                        inv.L[(1, k)],
                        inv.L[(2, k)],
                        inv.H[(0, k)],
                        inv.H[(1, k)],
                        inv.H[(2, k)],
                        inv.generalized_mass[k],
                    ];
                    for (g, w) in got.iter().zip(w) {
                        assert!(
                            (g - w).abs() <= 1e-13 * scale,
                            "{nn}x{n} rotary={rotary} mode {k}: {g} vs {w}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn one_node_analytical() {
        // m = 2 kg at rho = (1, 2, 3) m, t = (0.1, 0.2, -0.3), w = (0.5, 0, 0),
        // J = diag(1, 2, 3): L = m t, H = m rho x t + J w, gm = m |t|^2 + w.J w.
        let d = ModalData {
            name: "one".into(),
            node_ids: vec![GridId(1)],
            positions: vec![Vector3::new(1.0, 2.0, 3.0)],
            masses: Some(vec![2.0]),
            rotary_inertia: Some(vec![Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 3.0))]),
            frequencies_hz: vec![1.0],
            shapes: Some(ModeShapes::new(1, 1, vec![0.1, 0.2, -0.3, 0.5, 0.0, 0.0]).unwrap()),
            ..ModalData::default()
        };
        let inv = d.invariants_lumped(&Vector3::zeros()).unwrap();
        // rho x t = (2*-0.3 - 3*0.2, 3*0.1 - 1*-0.3, 1*0.2 - 2*0.1) = (-1.2, 0.6, 0)
        let L = [0.2, 0.4, -0.6];
        let H = [2.0 * -1.2 + 0.5, 2.0 * 0.6, 0.0];
        for a in 0..3 {
            assert!((inv.L[(a, 0)] - L[a]).abs() < 1e-15);
            assert!((inv.H[(a, 0)] - H[a]).abs() < 1e-15);
        }
        assert!((inv.generalized_mass[0] - (2.0 * 0.14 + 0.25)).abs() < 1e-15);
        assert_eq!(inv.m_free, 2.0);
    }

    #[test]
    fn about_equals_recomputation_including_the_free_terms() {
        // moving the invariants must give what a direct pass about the new
        // point gives: s, J, H and the clamp-excluded s_free, J_free
        let d = component(40, 5, true);
        let p0 = Vector3::new(0.3, -0.2, 0.1);
        let p1 = Vector3::new(-1.7, 2.4, 0.9);
        let moved = d.invariants_lumped(&p0).unwrap().about(&p1);
        let direct = d.invariants_lumped(&p1).unwrap();
        let close = |a: &[f64], b: &[f64], what: &str| {
            let scale = b.iter().fold(1e-300f64, |m, x| m.max(x.abs()));
            for (x, y) in a.iter().zip(b) {
                assert!((x - y).abs() <= 1e-12 * scale, "{what}: {x} vs {y}");
            }
        };
        close(moved.s.as_slice(), direct.s.as_slice(), "s");
        close(moved.J.as_slice(), direct.J.as_slice(), "J");
        close(moved.H.as_slice(), direct.H.as_slice(), "H");
        close(moved.s_free.as_slice(), direct.s_free.as_slice(), "s_free");
        close(moved.J_free.as_slice(), direct.J_free.as_slice(), "J_free");
        assert_eq!(moved.m_free, direct.m_free);
        // the clamp nodes are excluded: s_free differs from s by their moments
        assert!((direct.s - direct.s_free).norm() > 1e-3);
    }

    #[test]
    fn mismatched_shapes_are_an_error_not_a_panic() {
        let mut d = component(10, 2, true);
        d.shapes = Some(ModeShapes::zeros(2, 9));
        let e = d.invariants_lumped(&Vector3::zeros()).unwrap_err();
        assert!(e.to_string().contains("9 nodes"), "{e}");
    }
}
