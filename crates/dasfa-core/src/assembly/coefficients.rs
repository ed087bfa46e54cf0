//! The paper's named coupling coefficients (docs/theory.md section 3 table, P 6).
//!
//! The definition is the block of `M`; [`paper_coefficients`] evaluates the
//! paper's closed-form expressions (valid with `Psi_i = 0`, i.e.
//! `hinge_rotation = false`) so the two can be compared.
#![allow(non_snake_case)]

use std::ops::Range;

use nalgebra::{DMatrix, Matrix1, Matrix3, Matrix3xX, RowDVector, Vector3};

use super::Placement;
use crate::frame::skew;
use crate::modal::Invariants;
use crate::model::Spacecraft;

/// System-level named blocks of `M`.
#[derive(Debug, Clone)]
pub struct SystemCoefficients {
    /// `m_s`: v-v block (3x3), kg.
    pub m_s: Matrix3<f64>,
    /// v-omega block (3x3), kg m: `-(first moment about O)~`; zero when `O` is the centre of mass.
    pub S_vw: Matrix3<f64>,
    /// `I_s`: omega-omega block (3x3), kg m^2: inertia of everything about `O`.
    pub I_s: Matrix3<f64>,
    /// `F_tb`: v-etadot_b block (3 x n_b), kg^0.5.
    pub F_tb: Matrix3xX<f64>,
    /// `F_sb`: omega-etadot_b block (3 x n_b), kg^0.5 m.
    pub F_sb: Matrix3xX<f64>,
    /// `F_b`: etadot_b-etadot_b block (n_b x n_b).
    pub F_b: DMatrix<f64>,
}

/// Named blocks of one appendage. Hinge terms are given for every appendage
/// (for a fixed hinge they are what the blocks would be were it free).
#[derive(Debug, Clone)]
pub struct AppendageCoefficients {
    /// `F_tai`: v-etadot_ai (3 x n_i), kg^0.5.
    pub F_tai: Matrix3xX<f64>,
    /// `F_sai`: omega-etadot_ai (3 x n_i), kg^0.5 m.
    pub F_sai: Matrix3xX<f64>,
    /// `R_sai`: omega-thetadot_i (3 x 1), kg m^2.
    pub R_sai: Vector3<f64>,
    /// `I_ai`: thetadot_i-thetadot_i (1 x 1), kg m^2.
    pub I_ai: Matrix1<f64>,
    /// `F_ai`: thetadot_i-etadot_ai (1 x n_i), kg^0.5 m.
    pub F_ai: RowDVector<f64>,
    /// `F_aib`: thetadot_i-etadot_b (1 x n_b), kg m^2 per unit modal coordinate.
    pub F_aib: RowDVector<f64>,
    /// `F_fai`: etadot_b-etadot_ai (n_b x n_i).
    pub F_fai: DMatrix<f64>,
}

/// All named coefficients of a model.
#[derive(Debug, Clone)]
pub struct Coefficients {
    /// System blocks.
    pub system: SystemCoefficients,
    /// One entry per appendage, in model order.
    pub appendages: Vec<AppendageCoefficients>,
}

fn block(M: &DMatrix<f64>, r: Range<usize>, c: Range<usize>) -> DMatrix<f64> {
    M.view((r.start, c.start), (r.len(), c.len())).into_owned()
}

/// Three rows of `M` from `r0`, the columns `c`.
fn rows3(M: &DMatrix<f64>, r0: usize, c: Range<usize>) -> Matrix3xX<f64> {
    Matrix3xX::from_fn(c.len(), |i, j| M[(r0 + i, c.start + j)])
}

/// Row `r` of `M`, the columns `c`.
fn row(M: &DMatrix<f64>, r: usize, c: Range<usize>) -> RowDVector<f64> {
    RowDVector::from_fn(c.len(), |_, j| M[(r, c.start + j)])
}

/// Read the named blocks from the extended mass matrix (a hinge column for
/// every appendage at `6 + i`).
pub(super) fn from_blocks(
    M: &DMatrix<f64>,
    na: usize,
    body: &Range<usize>,
    apps: &[Range<usize>],
    _sc: &Spacecraft,
) -> Coefficients {
    let m3 = |r: usize, c: usize| M.fixed_view::<3, 3>(r, c).into_owned();
    let system = SystemCoefficients {
        m_s: m3(0, 0),
        S_vw: m3(0, 3),
        I_s: m3(3, 3),
        F_tb: rows3(M, 0, body.clone()),
        F_sb: rows3(M, 3, body.clone()),
        F_b: block(M, body.clone(), body.clone()),
    };
    let appendages = (0..na)
        .map(|i| {
            let th = 6 + i;
            AppendageCoefficients {
                F_tai: rows3(M, 0, apps[i].clone()),
                F_sai: rows3(M, 3, apps[i].clone()),
                R_sai: M.fixed_view::<3, 1>(3, th).into_owned(),
                I_ai: Matrix1::new(M[(th, th)]),
                F_ai: row(M, th, apps[i].clone()),
                F_aib: row(M, th, body.clone()),
                F_fai: block(M, body.clone(), apps[i].clone()),
            }
        })
        .collect();
    Coefficients { system, appendages }
}

fn dmx(m: &Matrix3xX<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(3, m.ncols(), |i, j| m[(i, j)])
}

/// The paper's formulas for the named coefficients (docs/theory.md section 3 table),
/// term by term, from the component invariants and placements. They equal the
/// blocks of `M` when `hinge_rotation = false` (`Psi_i = 0`).
///
/// `body` is the central body's (core + modules) invariants about `O` in B:
/// `m_b`, `s_b`, `J_b`, `L_b`, `H_b`.
pub fn paper_coefficients(
    body: &Invariants,
    appendages: &[Invariants],
    placements: &[Placement],
) -> Coefficients {
    let nb = body.n_modes();
    let mut m = body.m;
    let mut s = body.s;
    let mut I_s = body.J;
    let mut F_tb = body.L.clone();
    let mut F_sb = body.H.clone();
    let mut F_b = DMatrix::<f64>::identity(nb, nb);
    let mut apps = Vec::new();
    for (inv, p) in appendages.iter().zip(placements) {
        let C = &p.C;
        let r = &p.r;
        let rt = skew(r);
        let Cs: Vector3<f64> = C * inv.s;
        let Cst = skew(&Cs);
        m += inv.m;
        s += inv.m * r + Cs;
        I_s += C * inv.J * C.transpose() + inv.m * rt.transpose() * rt - rt * Cst - Cst * rt;
        F_tb += inv.m * &p.U;
        F_sb += (inv.m * rt + Cst) * &p.U;
        let U = dmx(&p.U);
        F_b += inv.m * U.transpose() * &U;
        let CL = C * &inv.L;
        let h = p.h;
        let st = skew(&inv.s);
        apps.push(AppendageCoefficients {
            F_sai: rt * &CL + C * &inv.H,
            R_sai: C * inv.J * h - rt * C * st * h,
            I_ai: Matrix1::new(h.dot(&(inv.J * h))),
            F_ai: h.transpose() * &inv.H,
            F_aib: h.transpose() * st * C.transpose() * &p.U,
            F_fai: U.transpose() * dmx(&CL),
            F_tai: CL,
        });
    }
    Coefficients {
        system: SystemCoefficients {
            m_s: m * Matrix3::identity(),
            S_vw: -skew(&s),
            I_s,
            F_tb,
            F_sb,
            F_b,
        },
        appendages: apps,
    }
}
