//! The hybrid-coordinate invariants `m, s, J, L, H` of a component.
#![allow(non_snake_case)]

use nalgebra::{Matrix3, Matrix3xX, Vector3};
use rayon::prelude::*;

use super::{GridId, ModalData};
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

/// Invariants of one component about a reference point, in its frame (THEORY.md section 2).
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

    /// The same invariants about another point `p` (same axes):
    /// `s_P = s_G + m (p_G - p_P)`, `H_P = H_G + (p_G - p_P)~ L`, `J` by the
    /// parallel-axis rule through the centre of mass.
    pub fn about(&self, p: &Vector3<f64>) -> Invariants {
        let d = self.reference_point - p;
        let mut out = self.clone();
        out.reference_point = *p;
        out.s = self.s + self.m * d;
        out.J = shift_inertia(&self.J, self.m, &self.s, &out.s);
        out.J_free = self.J_free; // kept about the original point: completeness is defined there
        out.H = &self.H + skew(&d) * &self.L;
        out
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

/// `J` about a new point from `J` about an old one, given the first moments
/// `s_old`, `s_new` about the old and new points (mass `m`).
fn shift_inertia(
    J_old: &Matrix3<f64>,
    m: f64,
    s_old: &Vector3<f64>,
    s_new: &Vector3<f64>,
) -> Matrix3<f64> {
    if m <= 0.0 {
        return *J_old;
    }
    // J_P = J_C + m (c_P^T c_P I - c_P c_P^T), with c = s / m the centre of mass.
    let pa = |c: &Vector3<f64>| m * (c.dot(c) * Matrix3::identity() - c * c.transpose());
    let c_old = s_old / m;
    let c_new = s_new / m;
    J_old - pa(&c_old) + pa(&c_new)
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
        let clamped: std::collections::HashSet<GridId> = self.clamped.iter().copied().collect();
        let mut m = 0.0;
        let mut s = Vector3::zeros();
        let mut J = Matrix3::zeros();
        let mut m_free = 0.0;
        let mut J_free = Matrix3::zeros();
        let mut mrho = Vec::with_capacity(nn);
        for j in 0..nn {
            let rho = self.positions[j] - reference_point;
            let mj = masses[j];
            let mut Jj = mj * (rho.dot(&rho) * Matrix3::identity() - rho * rho.transpose());
            if let Some(ri) = &self.rotary_inertia {
                Jj += ri[j];
            }
            m += mj;
            s += mj * rho;
            J += Jj;
            if !clamped.contains(&self.node_ids[j]) {
                m_free += mj;
                J_free += Jj;
            }
            mrho.push([mj * rho.x, mj * rho.y, mj * rho.z]);
        }
        let rot = self.rotary_inertia.as_deref();
        let n = shapes.n_modes();
        let cols: Vec<[f64; 7]> = (0..n)
            .into_par_iter()
            .map(|k| mode_participation(shapes.mode(k), masses, &mrho, rot))
            .collect();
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
        // M0 = [[m I, -s~], [s~, J]]: s~ is the lower-left block.
        let sk = M0.fixed_view::<3, 3>(3, 0);
        let s0 = Vector3::new(sk[(2, 1)], sk[(0, 2)], sk[(1, 0)]);
        let J0: Matrix3<f64> = M0.fixed_view::<3, 3>(3, 3).into_owned();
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
            J_free: J0,
            generalized_mass: Vec::new(),
            source: InvariantSource::RigidAndParticipation,
        };
        let mut out = base.about(reference_point);
        out.J_free = out.J;
        // Remove what sits on the clamped nodes when nodal masses say so.
        if let Some(masses) = &self.masses {
            let idx = self.index_map();
            for c in &self.clamped {
                if let Some(&j) = idx.get(c) {
                    let rho = self.positions[j] - reference_point;
                    let mj = masses[j];
                    out.m_free -= mj;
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

/// One mode's `[L (3), H (3), generalised mass]` from the lumped masses:
/// the hot loop of assembly, one pass over `n_nodes * 6` values.
#[inline]
fn mode_participation(
    mode: &[f64],
    masses: &[f64],
    mrho: &[[f64; 3]],
    rot: Option<&[Matrix3<f64>]>,
) -> [f64; 7] {
    let (mut lx, mut ly, mut lz) = (0.0, 0.0, 0.0);
    let (mut hx, mut hy, mut hz) = (0.0, 0.0, 0.0);
    let mut gm = 0.0;
    for ((v, &mj), r) in mode.chunks_exact(6).zip(masses).zip(mrho) {
        let (tx, ty, tz) = (v[0], v[1], v[2]);
        lx += mj * tx;
        ly += mj * ty;
        lz += mj * tz;
        // (m rho) x t
        hx += r[1] * tz - r[2] * ty;
        hy += r[2] * tx - r[0] * tz;
        hz += r[0] * ty - r[1] * tx;
        gm += mj * (tx * tx + ty * ty + tz * tz);
    }
    if let Some(rot) = rot {
        for (v, Jj) in mode.chunks_exact(6).zip(rot) {
            let w = Vector3::new(v[3], v[4], v[5]);
            let h = Jj * w;
            hx += h.x;
            hy += h.y;
            hz += h.z;
            gm += w.dot(&h);
        }
    }
    [lx, ly, lz, hx, hy, hz, gm]
}
