//! The modal form the system-level methods work on (docs/theory.md section 8.1).
//!
//! A [`SecondOrderModel`] `M q'' + D q' + K q = B_u u` whose first `n_rigid`
//! coordinates carry no stiffness and no damping splits exactly into rigid
//! modes `Phi_r` (spanning those coordinates) and elastic modes `Phi_f`, with
//! `Phi^T M Phi = I`, `Phi_f^T K Phi_f = Omega^2` and `Phi_r^T D = 0`, so that
//! `G(s) = G_rb(s) + G_flex(s)` with no coupling term. The elastic part, per
//! mode `i`, in the scaled states `x_i = [omega_i eta_i; eta_i']`:
//!
//! ```text
//! A_i = [[0, omega_i], [-omega_i, -Z_ii]]   (and -Z_ij between modes' rate states)
//! B_i = [0; b_i],   C_i = [c_qi / omega_i, c_vi]
//! ```
//!
//! Accelerations are folded in at construction: `y_a = C_a q''` adds
//! `-C_a Phi_f Omega^2` to `c_q`, `-C_a Phi_f Z` to `c_v` and `C_a M^-1 B_u` to `D`.
#![allow(non_snake_case)]

use faer::Mat;
use nalgebra::DMatrix;

use crate::error::{Error, Result};
use crate::linalg::generalized_eigen;
use crate::linear::SecondOrderModel;

/// A model split into exact rigid-body and elastic modal parts.
#[derive(Debug, Clone)]
pub struct ModalSystem {
    /// Number of rigid-body modes `n_r` (double integrators, always kept).
    pub n_rigid: usize,
    /// Rigid modal inputs `Phi_r^T B_u` (n_r x m).
    pub rigid_b: DMatrix<f64>,
    /// Rigid modal displacement outputs `C_q Phi_r` (p x n_r).
    pub rigid_cq: DMatrix<f64>,
    /// Rigid modal velocity outputs `C_v Phi_r` (p x n_r).
    pub rigid_cv: DMatrix<f64>,
    /// Elastic natural frequencies `omega_i`, rad/s, ascending.
    pub omega: Vec<f64>,
    /// Modal damping ratios `zeta_i = Z_ii / (2 omega_i)`.
    pub zeta: Vec<f64>,
    /// The full modal damping `Z = Phi_f^T D Phi_f` (1/s) when it has
    /// off-diagonal terms (non-proportional damping); `None` when diagonal.
    pub coupling: Option<DMatrix<f64>>,
    /// Elastic modal inputs `b_i` as rows, `Phi_f^T B_u` (n_f x m).
    pub b: DMatrix<f64>,
    /// Elastic displacement outputs `c_qi` as columns (p x n_f).
    pub cq: DMatrix<f64>,
    /// Elastic velocity outputs `c_vi` as columns (p x n_f).
    pub cv: DMatrix<f64>,
    /// Feedthrough `D` (p x m), from acceleration outputs.
    pub d: DMatrix<f64>,
    /// Input names.
    pub input_names: Vec<String>,
    /// Output names.
    pub output_names: Vec<String>,
    /// Name of each rigid mode's dominant coordinate.
    pub rigid_names: Vec<String>,
}

/// A dense real state-space realization (internal currency of the methods).
#[derive(Debug, Clone)]
pub(crate) struct Realization {
    pub A: Mat<f64>,
    pub B: Mat<f64>,
    pub C: Mat<f64>,
    pub D: Mat<f64>,
}

impl ModalSystem {
    /// A purely elastic system already in modal form: frequencies `omega`
    /// (rad/s), damping ratios `zeta`, inputs `b` (n_f x m), displacement and
    /// velocity outputs `cq`, `cv` (p x n_f). Channels are named `u1..`, `y1..`.
    pub fn from_modes(
        omega: Vec<f64>,
        zeta: Vec<f64>,
        b: DMatrix<f64>,
        cq: DMatrix<f64>,
        cv: DMatrix<f64>,
    ) -> Result<ModalSystem> {
        let n = omega.len();
        let (m, p) = (b.ncols(), cq.nrows());
        if zeta.len() != n || b.nrows() != n || cq.ncols() != n || cv.shape() != (p, n) {
            return Err(Error::invalid("modal system", format!("{n} frequencies need {n} damping ratios, b with {n} rows, cq and cv with {n} columns")));
        }
        if let Some(w) = omega.iter().find(|w| !(w.is_finite() && **w > 0.0)) {
            return Err(Error::invalid(
                "modal system",
                format!("frequency {w} rad/s: expected > 0"),
            ));
        }
        Ok(ModalSystem {
            n_rigid: 0,
            rigid_b: DMatrix::zeros(0, m),
            rigid_cq: DMatrix::zeros(p, 0),
            rigid_cv: DMatrix::zeros(p, 0),
            omega,
            zeta,
            coupling: None,
            b,
            cq,
            cv,
            d: DMatrix::zeros(p, m),
            input_names: (1..=m).map(|k| format!("u{k}")).collect(),
            output_names: (1..=p).map(|k| format!("y{k}")).collect(),
            rigid_names: vec![],
        })
    }

    /// Number of elastic modes `n_f`.
    pub fn n_flex(&self) -> usize {
        self.omega.len()
    }

    /// Number of inputs `m`.
    pub fn n_inputs(&self) -> usize {
        self.b.ncols()
    }

    /// Number of outputs `p`.
    pub fn n_outputs(&self) -> usize {
        self.cq.nrows()
    }

    /// Elastic frequencies, Hz.
    pub fn frequencies_hz(&self) -> Vec<f64> {
        self.omega
            .iter()
            .map(|w| w / (2.0 * std::f64::consts::PI))
            .collect()
    }

    /// Modal damping `Z_ij` between elastic modes `i` and `j`, 1/s.
    pub fn z(&self, i: usize, j: usize) -> f64 {
        match &self.coupling {
            Some(Z) => Z[(i, j)],
            None if i == j => 2.0 * self.zeta[i] * self.omega[i],
            None => 0.0,
        }
    }

    /// Every elastic mode must be damped and underdamped for the Gramians to exist.
    pub(crate) fn check_stable(&self) -> Result<()> {
        for (i, (&z, &w)) in self.zeta.iter().zip(&self.omega).enumerate() {
            if !(z > 0.0 && z.is_finite()) {
                return Err(Error::numerical(
                    "model reduction",
                    format!(
                        "elastic mode {} ({:.6} Hz) has damping ratio {z}: the Gramians of an undamped mode do not exist; set `damping` for the components in model.toml",
                        i + 1,
                        w / (2.0 * std::f64::consts::PI)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The dense scaled-modal realization of the elastic modes `modes`
    /// (pairs of states `[omega eta, eta']`, interleaved in the order given),
    /// with the damping coupling among these modes.
    pub(crate) fn realization(&self, modes: &[usize]) -> Realization {
        let k = modes.len();
        let (m, p) = (self.n_inputs(), self.n_outputs());
        let mut A = Mat::zeros(2 * k, 2 * k);
        let mut B = Mat::zeros(2 * k, m);
        let mut C = Mat::zeros(p, 2 * k);
        for (a, &i) in modes.iter().enumerate() {
            let w = self.omega[i];
            A[(2 * a, 2 * a + 1)] = w;
            A[(2 * a + 1, 2 * a)] = -w;
            for (c, &j) in modes.iter().enumerate() {
                A[(2 * a + 1, 2 * c + 1)] = -self.z(i, j);
            }
            for u in 0..m {
                B[(2 * a + 1, u)] = self.b[(i, u)];
            }
            for y in 0..p {
                C[(y, 2 * a)] = self.cq[(y, i)] / w;
                C[(y, 2 * a + 1)] = self.cv[(y, i)];
            }
        }
        Realization {
            A,
            B,
            C,
            D: Mat::zeros(p, m),
        }
    }

    /// True when the modes `modes` have no damping coupling among them.
    pub(crate) fn decoupled(&self, modes: &[usize]) -> bool {
        match &self.coupling {
            None => true,
            Some(Z) => modes
                .iter()
                .all(|&i| modes.iter().all(|&j| i == j || Z[(i, j)] == 0.0)),
        }
    }

    /// Largest off-diagonal damping term between modes of different groups,
    /// relative to the largest diagonal term (0 when damping is diagonal).
    pub(crate) fn cross_coupling(&self, group_of: &[usize]) -> f64 {
        let Some(Z) = &self.coupling else {
            return 0.0;
        };
        let dmax = (0..Z.nrows()).map(|i| Z[(i, i)].abs()).fold(0.0, f64::max);
        let mut off = 0.0f64;
        for i in 0..Z.nrows() {
            for j in 0..Z.ncols() {
                if group_of[i] != group_of[j] {
                    off = off.max(Z[(i, j)].abs());
                }
            }
        }
        if dmax > 0.0 {
            off / dmax
        } else {
            0.0
        }
    }

    /// Static gain of the elastic part, `c_q Omega^-2 b` (p x m); damping
    /// does not enter it.
    pub fn flex_dc_gain(&self) -> DMatrix<f64> {
        let mut G = DMatrix::zeros(self.n_outputs(), self.n_inputs());
        for i in 0..self.n_flex() {
            let w2 = self.omega[i] * self.omega[i];
            for y in 0..self.n_outputs() {
                let c = self.cq[(y, i)] / w2;
                for u in 0..self.n_inputs() {
                    G[(y, u)] += c * self.b[(i, u)];
                }
            }
        }
        G
    }
}

/// Split `model` into rigid and elastic modes (module docs). The first
/// `n_rigid` coordinates must have no stiffness and no damping; every other
/// direction must have stiffness.
pub fn modal_system(model: &SecondOrderModel) -> Result<ModalSystem> {
    let n = model.M.nrows();
    let nr = model.n_rigid;
    let p = model.C_q.nrows();
    let bad = |msg: String| Err(Error::invalid("linear model", msg));
    if model.M.ncols() != n || model.K.shape() != (n, n) || model.D.shape() != (n, n) {
        return bad(format!("M, K and D must be {n} x {n}"));
    }
    if model.B_u.nrows() != n
        || model.C_q.ncols() != n
        || model.C_v.shape() != (p, n)
        || model.C_a.shape() != (p, n)
    {
        return bad(format!("B_u must be {n} x m and C_q, C_v, C_a p x {n}"));
    }
    if nr > n {
        return bad(format!("n_rigid = {nr} exceeds the {n} coordinates"));
    }
    let all_finite = [
        &model.M, &model.K, &model.D, &model.B_u, &model.C_q, &model.C_v, &model.C_a,
    ]
    .iter()
    .all(|x| x.iter().all(|v| v.is_finite()));
    if !all_finite {
        return bad("the model has non-finite entries".into());
    }
    let name = |i: usize| {
        model
            .dof_names
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("q{i}"))
    };
    for (what, X) in [("stiffness", &model.K), ("damping", &model.D)] {
        let scale = X.amax();
        for i in 0..nr {
            for j in 0..n {
                if X[(i, j)].abs() > 1e-12 * scale || X[(j, i)].abs() > 1e-12 * scale {
                    return bad(format!(
                        "coordinate `{}` is rigid (among the first n_rigid = {nr}) but has {what} {:.3e} with `{}`; the exact rigid/elastic split needs rigid coordinates free of springs and dampers (give a hinge a spring, or no damper)",
                        name(i),
                        X[(i, j)].abs().max(X[(j, i)].abs()),
                        name(j)
                    ));
                }
            }
        }
    }
    let ne = n - nr;
    let r: Vec<usize> = (0..nr).collect();
    let e: Vec<usize> = (nr..n).collect();
    let sub = |A: &DMatrix<f64>, ri: &[usize], ci: &[usize]| {
        DMatrix::from_fn(ri.len(), ci.len(), |i, j| A[(ri[i], ci[j])])
    };
    let Mrr = sub(&model.M, &r, &r);
    let Mre = sub(&model.M, &r, &e);
    let Mee = sub(&model.M, &e, &e);
    let Kee = sub(&model.K, &e, &e);
    let Dee = sub(&model.D, &e, &e);
    // Rigid modes Phi_r = [L^-T; 0] with M_rr = L L^T; elastic modes from the
    // Schur complement, Phi_f = [-M_rr^-1 M_re X; X].
    let (Phi_r, G, Ms) = if nr > 0 {
        let chol = Mrr.clone().cholesky().ok_or_else(|| {
            Error::numerical(
                "modal form",
                "the rigid-body mass block is not positive definite",
            )
        })?;
        let Linv = chol
            .l()
            .try_inverse()
            .ok_or_else(|| Error::numerical("modal form", "singular rigid-body mass block"))?;
        let mut Phi_r = DMatrix::zeros(n, nr);
        Phi_r
            .view_mut((0, 0), (nr, nr))
            .copy_from(&Linv.transpose());
        let G = chol.solve(&Mre);
        let Ms = &Mee - Mre.transpose() * &G;
        (Phi_r, G, (&Ms + Ms.transpose()) * 0.5)
    } else {
        (DMatrix::zeros(n, 0), DMatrix::zeros(0, ne), Mee.clone())
    };
    // Fast path: already modal (M_s = I, K_ee diagonal).
    let modal_already = {
        let kmax = Kee.amax();
        (0..ne).all(|i| {
            (0..ne).all(|j| {
                let mi = if i == j { 1.0 } else { 0.0 };
                (Ms[(i, j)] - mi).abs() <= 1e-14 && (i == j || Kee[(i, j)].abs() <= 1e-14 * kmax)
            })
        })
    };
    let (lam, X) = if modal_already {
        let mut idx: Vec<usize> = (0..ne).collect();
        idx.sort_by(|&a, &b| Kee[(a, a)].total_cmp(&Kee[(b, b)]));
        let mut X = DMatrix::zeros(ne, ne);
        for (c, &i) in idx.iter().enumerate() {
            X[(i, c)] = 1.0;
        }
        (idx.iter().map(|&i| Kee[(i, i)]).collect::<Vec<_>>(), X)
    } else {
        let ge = generalized_eigen(&Kee, &Ms, "modal form of the linear model")?;
        (ge.eigenvalues, ge.vectors)
    };
    let lmax = lam.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if let Some((k, l)) = lam
        .iter()
        .enumerate()
        .find(|(_, l)| **l <= 1e-12 * lmax.max(f64::MIN_POSITIVE))
    {
        return bad(format!(
            "elastic mode {} has eigenvalue {l:.3e} (no stiffness): a zero-stiffness direction must be counted in n_rigid",
            k + 1
        ));
    }
    let mut Phi_f = DMatrix::zeros(n, ne);
    if nr > 0 {
        Phi_f.view_mut((0, 0), (nr, ne)).copy_from(&(-(&G * &X)));
    }
    Phi_f.view_mut((nr, 0), (ne, ne)).copy_from(&X);
    let omega: Vec<f64> = lam.iter().map(|l| l.sqrt()).collect();
    let Z = X.transpose() * &Dee * &X;
    let zmax = (0..ne).map(|i| Z[(i, i)].abs()).fold(0.0, f64::max);
    let coupled = (0..ne).any(|i| (0..ne).any(|j| i != j && Z[(i, j)].abs() > 1e-13 * zmax));
    let zeta: Vec<f64> = (0..ne).map(|i| Z[(i, i)] / (2.0 * omega[i])).collect();
    let rigid_b = Phi_r.transpose() * &model.B_u;
    let b = Phi_f.transpose() * &model.B_u;
    let ca_r = &model.C_a * &Phi_r;
    let ca_f = &model.C_a * &Phi_f;
    let d = &ca_r * &rigid_b + &ca_f * &b;
    let W2 = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(ne, lam.iter().copied()));
    let cq = &model.C_q * &Phi_f - &ca_f * &W2;
    let cv = &model.C_v * &Phi_f - &ca_f * &Z;
    let rigid_names = (0..nr)
        .map(|k| {
            let col = Phi_r.column(k);
            name(col.iamax())
        })
        .collect();
    Ok(ModalSystem {
        n_rigid: nr,
        rigid_cq: &model.C_q * &Phi_r,
        rigid_cv: &model.C_v * &Phi_r,
        rigid_b,
        omega,
        zeta,
        coupling: if coupled { Some(Z) } else { None },
        b,
        cq,
        cv,
        d,
        input_names: model.input_names.clone(),
        output_names: model.output_names.clone(),
        rigid_names,
    })
}
