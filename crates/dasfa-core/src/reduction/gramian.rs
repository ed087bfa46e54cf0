//! Lyapunov equations and exact square-root balanced truncation
//! (docs/theory.md section 8.2).
//!
//! `A P + P A^T + B B^T = 0` and `A^T Q + Q A + C^T C = 0` are solved exactly:
//!
//! - elastic modes without damping coupling: `A` is block diagonal in
//!   modal coordinates and each 2x2 block pair `(i, j)` of `P` and `Q` solves a
//!   2x2 Sylvester equation `A_i X + X A_j^T + B_i B_j^T = 0` (O(n^2) overall;
//!   docs/theory.md section 8.1 gives the closed form, used as a test);
//! - otherwise (Bartels-Stewart in the eigenbasis): `A = V Lambda V^-1`,
//!   `P = V X V^H` with `X_ij = -(F F^H)_ij / (lambda_i + conj lambda_j)`,
//!   `F = V^-1 B`, and likewise `Q`.
//!
//! Factors `P = S S^T`, `Q = R R^T` (Cholesky, or a symmetric eigen-solution
//! when `P` is semidefinite to round-off), SVD `R^T S = U Sigma V^T`, and the
//! projections `T_L = Sigma_1^-1/2 U_1^T R^T`, `T_R = S V_1 Sigma_1^-1/2`.
#![allow(non_snake_case)]

use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{c64, Mat, Side};

use super::modal::{ModalSystem, Realization};
use crate::error::{Error, Result};

/// Solve the 2x2 Sylvester equation `E X + X F + G = 0` (4x4 Kronecker form,
/// Gaussian elimination with partial pivoting). Returns `None` when singular.
#[allow(clippy::needless_range_loop)]
pub(crate) fn sylvester2(
    E: &[[f64; 2]; 2],
    F: &[[f64; 2]; 2],
    G: &[[f64; 2]; 2],
) -> Option<[[f64; 2]; 2]> {
    // vec column-major: x = [X00, X10, X01, X11]; (I (x) E + F^T (x) I) x = -vec G
    let mut K = [[0.0f64; 5]; 4];
    for c in 0..2 {
        for r in 0..2 {
            let row = 2 * c + r;
            for rp in 0..2 {
                K[row][2 * c + rp] += E[r][rp];
            }
            for cp in 0..2 {
                K[row][2 * cp + r] += F[cp][c];
            }
            K[row][4] = -G[r][c];
        }
    }
    for col in 0..4 {
        let piv = (col..4).max_by(|&a, &b| K[a][col].abs().total_cmp(&K[b][col].abs()))?;
        if K[piv][col].abs() < 1e-300 {
            return None;
        }
        K.swap(col, piv);
        for r in col + 1..4 {
            let f = K[r][col] / K[col][col];
            for c in col..5 {
                K[r][c] -= f * K[col][c];
            }
        }
    }
    let mut x = [0.0f64; 4];
    for r in (0..4).rev() {
        let mut s = K[r][4];
        for c in r + 1..4 {
            s -= K[r][c] * x[c];
        }
        x[r] = s / K[r][r];
    }
    Some([[x[0], x[2]], [x[1], x[3]]])
}

/// The Gramians `(P, Q)` of the decoupled scaled-modal realization of `modes`
/// (no damping coupling among them), block by block.
pub(crate) fn gramians_modal(sys: &ModalSystem, modes: &[usize]) -> Result<(Mat<f64>, Mat<f64>)> {
    let k = modes.len();
    let (m, p) = (sys.n_inputs(), sys.n_outputs());
    let mut P = Mat::zeros(2 * k, 2 * k);
    let mut Q = Mat::zeros(2 * k, 2 * k);
    let blk = |i: usize| -> [[f64; 2]; 2] {
        let w = sys.omega[i];
        [[0.0, w], [-w, -2.0 * sys.zeta[i] * w]]
    };
    let tr = |a: [[f64; 2]; 2]| [[a[0][0], a[1][0]], [a[0][1], a[1][1]]];
    for (a, &i) in modes.iter().enumerate() {
        let Ai = blk(i);
        let wi = sys.omega[i];
        for (c, &j) in modes.iter().enumerate().skip(a) {
            let Aj = blk(j);
            let wj = sys.omega[j];
            let bb: f64 = (0..m).map(|u| sys.b[(i, u)] * sys.b[(j, u)]).sum();
            let G = [[0.0, 0.0], [0.0, bb]];
            let X = sylvester2(&Ai, &tr(Aj), &G).ok_or_else(|| {
                Error::numerical(
                    "controllability Gramian",
                    format!(
                        "modes {} and {} give a singular Sylvester equation",
                        i + 1,
                        j + 1
                    ),
                )
            })?;
            // C_i^T C_j with C_i = [cq_i / w_i, cv_i]
            let mut H = [[0.0f64; 2]; 2];
            for y in 0..p {
                let ci = [sys.cq[(y, i)] / wi, sys.cv[(y, i)]];
                let cj = [sys.cq[(y, j)] / wj, sys.cv[(y, j)]];
                for r in 0..2 {
                    for s in 0..2 {
                        H[r][s] += ci[r] * cj[s];
                    }
                }
            }
            let Y = sylvester2(&tr(Ai), &Aj, &H).ok_or_else(|| {
                Error::numerical(
                    "observability Gramian",
                    format!(
                        "modes {} and {} give a singular Sylvester equation",
                        i + 1,
                        j + 1
                    ),
                )
            })?;
            for r in 0..2 {
                for s in 0..2 {
                    P[(2 * a + r, 2 * c + s)] = X[r][s];
                    P[(2 * c + s, 2 * a + r)] = X[r][s];
                    Q[(2 * a + r, 2 * c + s)] = Y[r][s];
                    Q[(2 * c + s, 2 * a + r)] = Y[r][s];
                }
            }
        }
    }
    Ok((P, Q))
}

/// Gramians of a general stable realization by Bartels-Stewart in the eigenbasis.
pub(crate) fn gramians_dense(sys: &Realization) -> Result<(Mat<f64>, Mat<f64>)> {
    let n = sys.A.nrows();
    if n == 0 {
        return Ok((Mat::zeros(0, 0), Mat::zeros(0, 0)));
    }
    let evd = sys.A.eigen().map_err(|e| {
        Error::numerical(
            "Lyapunov equation",
            format!("eigen-solution did not converge ({e:?})"),
        )
    })?;
    let V = evd.U().to_owned();
    let lam: Vec<c64> = (0..n).map(|i| evd.S()[i]).collect();
    if let Some(l) = lam.iter().find(|l| l.re >= 0.0) {
        return Err(Error::numerical(
            "Lyapunov equation",
            format!(
                "the elastic part has a pole at {:.4e} + {:.4e} i, not in the open left half plane",
                l.re, l.im
            ),
        ));
    }
    let lu = V.partial_piv_lu();
    let Vinv = lu.inverse();
    let Bc = Mat::<c64>::from_fn(n, sys.B.ncols(), |i, j| c64::new(sys.B[(i, j)], 0.0));
    let Cc = Mat::<c64>::from_fn(sys.C.nrows(), n, |i, j| c64::new(sys.C[(i, j)], 0.0));
    let F = &Vinv * &Bc;
    let Gm = &Cc * &V;
    let FF = &F * F.adjoint();
    let GG = Gm.adjoint() * &Gm;
    let X = Mat::<c64>::from_fn(n, n, |i, j| -FF[(i, j)] / (lam[i] + lam[j].conj()));
    let Y = Mat::<c64>::from_fn(n, n, |i, j| -GG[(i, j)] / (lam[i].conj() + lam[j]));
    let Pc = &V * &X * V.adjoint();
    let Qc = Vinv.adjoint() * &Y * &Vinv;
    let P = Mat::from_fn(n, n, |i, j| 0.5 * (Pc[(i, j)].re + Pc[(j, i)].re));
    let Q = Mat::from_fn(n, n, |i, j| 0.5 * (Qc[(i, j)].re + Qc[(j, i)].re));
    Ok((P, Q))
}

/// Relative residuals `|A P + P A^T + B B^T|_F / (2 |A|_F |P|_F + |B|_F^2)`
/// and the same for `Q`.
pub(crate) fn lyapunov_residuals(sys: &Realization, P: &Mat<f64>, Q: &Mat<f64>) -> (f64, f64) {
    let AP = &sys.A * P;
    let rp = &AP + AP.transpose() + &sys.B * sys.B.transpose();
    let QA = Q * &sys.A;
    let rq = &QA + QA.transpose() + sys.C.transpose() * &sys.C;
    let na = sys.A.norm_l2();
    let rel = |r: f64, x: f64, b: f64| {
        let d = 2.0 * na * x + b * b;
        if d > 0.0 {
            r / d
        } else {
            0.0
        }
    };
    (
        rel(rp.norm_l2(), P.norm_l2(), sys.B.norm_l2()),
        rel(rq.norm_l2(), Q.norm_l2(), sys.C.norm_l2()),
    )
}

/// A factor `S` with `S S^T = P` (n x k): Cholesky, or, when `P` is
/// semidefinite to round-off, `U sqrt(Lambda)` over eigenvalues above
/// `n eps max(Lambda)`.
pub(crate) fn factor(P: &Mat<f64>) -> Result<Mat<f64>> {
    let n = P.nrows();
    if n == 0 {
        return Ok(Mat::zeros(0, 0));
    }
    if let Ok(llt) = P.llt(Side::Lower) {
        let L = llt.L();
        let dmin = (0..n).map(|i| L[(i, i)]).fold(f64::INFINITY, f64::min);
        let dmax = (0..n).map(|i| L[(i, i)]).fold(0.0, f64::max);
        if dmin > 1e-7 * dmax {
            return Ok(L.to_owned());
        }
    }
    let evd = P
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| Error::numerical("Gramian factor", format!("{e:?}")))?;
    let s = evd.S();
    let lmax = (0..n).map(|i| s[i]).fold(0.0, f64::max);
    let keep: Vec<usize> = (0..n)
        .filter(|&i| s[i] > (n as f64) * f64::EPSILON * lmax)
        .collect();
    let U = evd.U();
    Ok(Mat::from_fn(n, keep.len(), |i, c| {
        U[(i, keep[c])] * s[keep[c]].sqrt()
    }))
}

/// The square-root balancing of a stable realization: Hankel values and the
/// pieces of the projections.
#[derive(Debug, Clone)]
pub(crate) struct Balancing {
    /// Hankel singular values, descending, one per state (round-off ones as 0).
    pub hsv: Vec<f64>,
    /// `S` (P = S S^T).
    S: Mat<f64>,
    /// `R` (Q = R R^T).
    R: Mat<f64>,
    /// Left singular vectors of `R^T S`.
    U: Mat<f64>,
    /// Right singular vectors of `R^T S`.
    V: Mat<f64>,
    /// Number of numerically non-zero Hankel values.
    pub rank: usize,
    /// Relative Lyapunov residuals of `P` and `Q`.
    pub residuals: (f64, f64),
}

/// Balance `sys`, whose Gramians are `(P, Q)`.
pub(crate) fn balance(sys: &Realization, P: &Mat<f64>, Q: &Mat<f64>) -> Result<Balancing> {
    let n = sys.A.nrows();
    let residuals = lyapunov_residuals(sys, P, Q);
    let S = factor(P)?;
    let R = factor(Q)?;
    let M = R.transpose() * &S;
    let (hs, U, V) = if M.nrows() == 0 || M.ncols() == 0 {
        (vec![], Mat::zeros(M.nrows(), 0), Mat::zeros(M.ncols(), 0))
    } else {
        let svd = M.thin_svd().map_err(|e| {
            Error::numerical(
                "Hankel singular values",
                format!("SVD did not converge ({e:?})"),
            )
        })?;
        let k = svd.S().dim();
        let mut idx: Vec<usize> = (0..k).collect();
        let sv: Vec<f64> = (0..k).map(|i| svd.S()[i]).collect();
        idx.sort_by(|&a, &b| sv[b].total_cmp(&sv[a]));
        let U = Mat::from_fn(M.nrows(), k, |i, c| svd.U()[(i, idx[c])]);
        let V = Mat::from_fn(M.ncols(), k, |i, c| svd.V()[(i, idx[c])]);
        (idx.iter().map(|&i| sv[i]).collect::<Vec<_>>(), U, V)
    };
    let smax = hs.first().copied().unwrap_or(0.0);
    let rank = hs.iter().filter(|&&s| s > 1e-13 * smax && s > 0.0).count();
    let mut hsv = hs;
    hsv.resize(n, 0.0);
    Ok(Balancing {
        hsv,
        S,
        R,
        U,
        V,
        rank,
        residuals,
    })
}

impl Balancing {
    /// Projections `(T_L (k x n), T_R (n x k))` onto balanced states `range`.
    fn projections(&self, range: std::ops::Range<usize>) -> (Mat<f64>, Mat<f64>) {
        let k = range.len();
        let s: Vec<f64> = range.clone().map(|i| 1.0 / self.hsv[i].sqrt()).collect();
        let U1 = Mat::from_fn(self.U.nrows(), k, |i, c| {
            self.U[(i, range.start + c)] * s[c]
        });
        let V1 = Mat::from_fn(self.V.nrows(), k, |i, c| {
            self.V[(i, range.start + c)] * s[c]
        });
        let TL = U1.transpose() * self.R.transpose();
        let TR = &self.S * V1;
        (TL, TR)
    }

    /// The projections `(T_L, T_R)` onto the first `r` balanced states
    /// (`r` at most the rank): `T_L T_R = I_r`, the reduced model is
    /// `(T_L A T_R, T_L B, C T_R, D)`.
    pub fn projection(&self, r: usize) -> (Mat<f64>, Mat<f64>) {
        self.projections(0..r.min(self.rank))
    }

    /// Which of `n_modes` modes (pairs of states) dominates each balanced state
    /// `0..k` (largest share of `T_R`'s column).
    pub fn dominant_modes(&self, k: usize) -> Vec<usize> {
        let k = k.min(self.rank);
        let (_, TR) = self.projections(0..k);
        (0..k)
            .map(|c| {
                let nm = TR.nrows() / 2;
                (0..nm)
                    .max_by(|&a, &b| {
                        let ea = TR[(2 * a, c)].powi(2) + TR[(2 * a + 1, c)].powi(2);
                        let eb = TR[(2 * b, c)].powi(2) + TR[(2 * b + 1, c)].powi(2);
                        ea.total_cmp(&eb)
                    })
                    .unwrap_or(0)
            })
            .collect()
    }

    /// The reduced model of order `r`: truncation, or singular-perturbation
    /// approximation (`residualize`, exact static gain) over the
    /// numerically non-zero discarded states.
    pub fn reduce(&self, sys: &Realization, r: usize, residualize: bool) -> Result<Realization> {
        let r = r.min(self.rank);
        let (TL, TR) = self.projections(0..r);
        let AT = &sys.A * &TR;
        let mut out = Realization {
            A: &TL * &AT,
            B: &TL * &sys.B,
            C: &sys.C * &TR,
            D: sys.D.clone(),
        };
        // residualise over states with sigma above 1e-10 sigma_1 (the rest add < n 1e-10 sigma_1)
        let smax = self.hsv.first().copied().unwrap_or(0.0);
        let r2 = self
            .hsv
            .iter()
            .take(self.rank)
            .filter(|&&s| s > 1e-10 * smax)
            .count();
        if residualize && r2 > r {
            let (TL2, TR2) = self.projections(r..r2);
            let A12 = &TL * (&sys.A * &TR2);
            let A21 = &TL2 * &AT;
            let A22 = &TL2 * (&sys.A * &TR2);
            let B2 = &TL2 * &sys.B;
            let C2 = &sys.C * &TR2;
            let lu = A22.partial_piv_lu();
            let X_A = lu.solve(&A21); // A22^-1 A21
            let X_B = lu.solve(&B2); // A22^-1 B2
            if !(X_A.norm_l2().is_finite() && X_B.norm_l2().is_finite()) {
                return Err(Error::numerical(
                    "residualisation",
                    "the discarded balanced block A22 is singular",
                ));
            }
            out.A = &out.A - &A12 * &X_A;
            out.B = &out.B - &A12 * &X_B;
            out.C = &out.C - &C2 * &X_A;
            out.D = &out.D - &C2 * &X_B;
        }
        Ok(out)
    }
}
