//! The nonlinear equations of motion (docs/theory.md section 4) in a form whose
//! cost is linear in the number of modes.
//!
//! The kinetic energy is `T = 1/2 |etadot|^2 + 1/2 xi^T Q(theta) xi`, where
//! `xi = W^T nu` stacks the rigid/hinge velocities `rho = [v, omega, thetadot]`
//! and a few fixed projections of the modal rates: `P_0 etadot_b` (the body's
//! `[L_b; H_b]` about `O`), per body-mounted appendage `[U_i; Psi_i] etadot_b`
//! (the body motion of its hinge frame), and per appendage `[L_i; H_i] etadot_ai`.
//! `W` does not depend on the hinge angles; `Q` is small and is built in
//! closed form from each component's 6x6 rigid mass and `C_i(theta_i)`. So
//!
//! ```text
//! M(theta) = I + W Sigma W^T,   Sigma = Q - blockdiag(I_rho, 0)
//! ```
//!
//! (a bordered identity) and `M x = b` is solved by the small system
//! `(I + Sigma G) z = Sigma W^T b`, `x = b - W z`, with `G = W^T W`
//! computed once: O(n r) per evaluation, `r` = rho plus 6 per projection,
//! never a factorisation of an n x n matrix. `dM/dtheta_i = W (dQ/dtheta_i) W^T`
//! likewise.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Matrix6xX, Vector3, Vector6};

use crate::assembly::{Assembler, SystemModel};
use crate::error::{Error, Result};
use crate::frame::{rotation_about, skew};
use crate::model::{HingeKind, Mount};

/// Which equations to integrate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Equations {
    /// All terms of docs/theory.md section 4: `dM/dtheta`, `omega~ p`, `v~ p`, `dT/dtheta`.
    #[default]
    Full,
    /// The paper's form (P 11-15): `M nudot + D nu + K q = Q - [0; omega~ I_s omega; 0]`.
    Paper,
}

#[derive(Debug, Clone)]
struct AppDyn {
    C0: Matrix3<f64>,
    h: Vector3<f64>,
    /// hinge point from O, m, B
    r: Vector3<f64>,
    m_A: f64,
    s_A: Vector3<f64>,
    J_A: Matrix3<f64>,
    hJh: f64,
    /// `C0 h~` and `C0 h~ h~` (the rotation's Rodrigues terms)
    C0k: Matrix3<f64>,
    C0kk: Matrix3<f64>,
    /// nu (= xi) index of the hinge, if a DOF
    hinge: Option<usize>,
    kind: HingeKind,
    /// fixed angle, rad (fixed hinges), and the spring's neutral angle
    angle0: f64,
    /// xi offset and [U; Psi] (6 x nb)
    beta: Option<(usize, Matrix6xX<f64>)>,
    /// xi offset, [L; H] (6 x na), start row of its modes in nu
    alpha: Option<(usize, Matrix6xX<f64>, usize)>,
}

/// Precomputed structure of the equations of motion.
#[derive(Debug, Clone)]
pub struct Dynamics {
    /// The assembled model at the initial angles (layout, names, `O`, placements).
    pub model: SystemModel,
    /// Equations.
    pub equations: Equations,
    n: usize,
    m: usize,
    k: usize,
    R0: Matrix6<f64>,
    p0: Option<(usize, Matrix6xX<f64>)>,
    body_start: usize,
    apps: Vec<AppDyn>,
    G: DMatrix<f64>,
    /// Diagonal stiffness, per nu index (hinge springs, Omega^2).
    pub k_diag: DVector<f64>,
    /// Diagonal damping, per nu index.
    pub c_diag: DVector<f64>,
    fast: Option<FastPath>,
    arch: pulp::Arch,
}

/// Everything one evaluation of the equations gives.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// `nudot`.
    pub nudot: DVector<f64>,
    /// Generalised momentum `M nu` (`p` rows 0-2, `h` rows 3-5).
    pub momentum: DVector<f64>,
    /// Drive torque of each driven hinge, N m, in appendage order (0 for others).
    pub drive_torque: Vec<f64>,
    /// Kinetic energy `1/2 nu^T M nu`, J.
    pub kinetic: f64,
}

fn rigid6(m: f64, s: &Vector3<f64>, J: &Matrix3<f64>) -> Matrix6<f64> {
    let mut R = Matrix6::zeros();
    R.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(m * Matrix3::identity()));
    R.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(s)));
    R.fixed_view_mut::<3, 3>(3, 0).copy_from(&skew(s));
    R.fixed_view_mut::<3, 3>(3, 3).copy_from(J);
    R
}

fn stack(a: &nalgebra::Matrix3xX<f64>, b: &nalgebra::Matrix3xX<f64>) -> Matrix6xX<f64> {
    let n = a.ncols();
    let mut P = Matrix6xX::zeros(n);
    P.fixed_rows_mut::<3>(0).copy_from(a);
    P.fixed_rows_mut::<3>(3).copy_from(b);
    P
}

impl Dynamics {
    /// Precompute from the assembler's invariants (no pass over mode shapes
    /// beyond the hinge rows) and the model at the initial hinge angles,
    /// whose reference point `O` stays fixed in B.
    pub fn new(asm: &Assembler, model: &SystemModel, equations: Equations) -> Result<Dynamics> {
        let sc = &asm.spacecraft;
        let lay = &model.layout;
        let n = lay.n;
        let k = lay.hinge.iter().filter(|h| h.is_some()).count();
        let m = 6 + k;
        let nb = lay.body.len();
        let O = model.reference_point;
        // core + body about O
        let c = &sc.core;
        let d = c.center_of_mass - O;
        let mut mass = c.mass;
        let mut s = c.mass * d;
        let mut J = c.inertia + c.mass * (d.dot(&d) * Matrix3::identity() - d * d.transpose());
        let mut r = m;
        let mut p0 = None;
        if let Some(b) = &asm.body {
            let bo = b.about(&O);
            mass += bo.m;
            s += bo.s;
            J += bo.J;
            if nb > 0 {
                p0 = Some((r, stack(&bo.L, &bo.H)));
                r += 6;
            }
        }
        let R0 = rigid6(mass, &s, &J);
        let mut apps = Vec::new();
        for (i, (a, inv)) in sc.appendages.iter().zip(&asm.appendages).enumerate() {
            let pl = &model.placements[i];
            let beta = if nb > 0 && matches!(a.mount, Mount::BodyGrid(_)) {
                let o = r;
                r += 6;
                Some((o, stack(&pl.U, &pl.Psi)))
            } else {
                None
            };
            let na = inv.n_modes();
            let alpha = if na > 0 {
                let o = r;
                r += 6;
                Some((o, stack(&inv.L, &inv.H), lay.appendages[i].start))
            } else {
                None
            };
            let hk = skew(&a.hinge.axis.normalize());
            apps.push(AppDyn {
                C0k: a.R_BA0 * hk,
                C0kk: a.R_BA0 * (hk * hk),
                C0: a.R_BA0,
                h: a.hinge.axis.normalize(),
                r: pl.r,
                m_A: inv.m,
                s_A: inv.s,
                J_A: inv.J,
                hJh: (a.hinge.axis.normalize().transpose() * inv.J * a.hinge.axis.normalize())
                    [(0, 0)],
                hinge: lay.hinge[i],
                kind: a.hinge.kind,
                angle0: a.hinge.angle,
                beta,
                alpha,
            });
        }
        let mut dy = Dynamics {
            model: model.clone(),
            equations,
            n,
            m,
            k,
            R0,
            p0,
            body_start: lay.body.start,
            apps,
            G: DMatrix::zeros(r, r),
            k_diag: model.stiffness_matrix.diagonal(),
            c_diag: model.damping_matrix.diagonal(),
            fast: None,
            arch: pulp::Arch::new(),
        };
        // G = W^T W, column by column (once).
        let mut G = DMatrix::zeros(r, r);
        let mut e = DVector::zeros(r);
        let mut col = DVector::zeros(n);
        for j in 0..r {
            e.fill(0.0);
            e[j] = 1.0;
            col.fill(0.0);
            dy.apply_W(&e, &mut col);
            let mut g = DVector::zeros(r);
            dy.apply_Wt(&col, &mut g);
            G.set_column(j, &g);
        }
        dy.G = (&G + G.transpose()) * 0.5;
        if !dy.G.iter().all(|x| x.is_finite()) {
            return Err(Error::numerical(
                "simulation setup",
                "non-finite coupling terms",
            ));
        }
        dy.fast = dy.build_fast();
        Ok(dy)
    }

    /// Number of generalised velocities `n`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Size of the small system `m + r` solved per evaluation.
    pub fn small_size(&self) -> usize {
        self.G.nrows()
    }

    /// Number of hinge DOFs.
    pub fn n_hinge_dofs(&self) -> usize {
        self.k
    }

    /// `xi = W^T nu`.
    fn apply_Wt(&self, nu: &DVector<f64>, xi: &mut DVector<f64>) {
        xi.fill(0.0);
        for i in 0..self.m {
            xi[i] = nu[i];
        }
        let nb = self.model.layout.body.len();
        let eb = nu.rows(self.body_start, nb);
        if let Some((o, P)) = &self.p0 {
            xi.rows_mut(*o, 6).copy_from(&(P * eb));
        }
        for a in &self.apps {
            if let Some((o, UP)) = &a.beta {
                xi.rows_mut(*o, 6).copy_from(&(UP * eb));
            }
            if let Some((o, P, s)) = &a.alpha {
                xi.rows_mut(*o, 6).copy_from(&(P * nu.rows(*s, P.ncols())));
            }
        }
    }

    /// `out += W z`.
    fn apply_W(&self, z: &DVector<f64>, out: &mut DVector<f64>) {
        for i in 0..self.m {
            out[i] += z[i];
        }
        let nb = self.model.layout.body.len();
        if let Some((o, P)) = &self.p0 {
            let mut eb = out.rows_mut(self.body_start, nb);
            eb.gemv_tr(1.0, P, &z.rows(*o, 6), 1.0);
        }
        for a in &self.apps {
            if let Some((o, UP)) = &a.beta {
                let mut eb = out.rows_mut(self.body_start, nb);
                eb.gemv_tr(1.0, UP, &z.rows(*o, 6), 1.0);
            }
            if let Some((o, P, s)) = &a.alpha {
                let mut ea = out.rows_mut(*s, P.ncols());
                ea.gemv_tr(1.0, P, &z.rows(*o, 6), 1.0);
            }
        }
    }

    /// Appendage rotation `C_i = C_i0 Rot(h_i, theta_i)` for each appendage at `theta` (rad, one per appendage).
    pub fn rotations(&self, theta: &[f64]) -> Vec<Matrix3<f64>> {
        self.apps
            .iter()
            .zip(theta)
            .map(|(a, t)| a.C0 * rotation_about(&a.h, *t))
            .collect()
    }

    /// Add one appendage's blocks to `Q` (or, with `deriv`, to `dQ/dtheta_i`).
    fn add_app(&self, Q: &mut DMatrix<f64>, a: &AppDyn, C: &Matrix3<f64>, deriv: bool) {
        let AppBlocks {
            GRG,
            GR,
            GR_e,
            R,
            RT_e,
            GX,
            X,
        } = app_blocks(a, C, deriv);
        add6(Q, 0, 0, &GRG);
        if let Some(j) = a.hinge {
            let v = GR_e;
            for i in 0..6 {
                Q[(i, j)] += v[i];
                Q[(j, i)] += v[i];
            }
            if !deriv {
                Q[(j, j)] += a.hJh;
            }
        }
        if let Some((b, _)) = &a.beta {
            add6_sym(Q, 0, *b, &GR);
            add6(Q, *b, *b, &R);
            if let Some(j) = a.hinge {
                let v = RT_e;
                for i in 0..6 {
                    Q[(j, b + i)] += v[i];
                    Q[(b + i, j)] += v[i];
                }
            }
        }
        if let Some((al, _, _)) = &a.alpha {
            add6_sym(Q, 0, *al, &GX);
            if let (Some(j), false) = (a.hinge, deriv) {
                for i in 0..3 {
                    Q[(j, al + 3 + i)] += a.h[i];
                    Q[(al + 3 + i, j)] += a.h[i];
                }
            }
            if let Some((b, _)) = &a.beta {
                add6_sym(Q, *b, *al, &X);
            }
        }
    }
    /// `Q(theta)` ((m + r) square) at hinge angles `theta` (one per appendage).
    pub fn q_matrix(&self, Cs: &[Matrix3<f64>]) -> DMatrix<f64> {
        let r = self.G.nrows();
        let mut Q = DMatrix::zeros(r, r);
        add6(&mut Q, 0, 0, &self.R0);
        if let Some((o, _)) = &self.p0 {
            add6_sym(&mut Q, 0, *o, &Matrix6::identity());
        }
        for (a, C) in self.apps.iter().zip(Cs) {
            self.add_app(&mut Q, a, C, false);
        }
        Q
    }

    /// The dense mass matrix `M = I + W Sigma W^T` (for tests and linear
    /// checks; the simulation never forms it).
    pub fn mass_matrix(&self, theta: &[f64]) -> DMatrix<f64> {
        let Cs = self.rotations(theta);
        let mut S = self.q_matrix(&Cs);
        for i in 0..self.m {
            S[(i, i)] -= 1.0;
        }
        let n = self.n;
        let mut M = DMatrix::identity(n, n);
        let r = S.nrows();
        let mut col = DVector::zeros(n);
        let mut xi = DVector::zeros(r);
        for j in 0..n {
            let mut e = DVector::zeros(n);
            e[j] = 1.0;
            self.apply_Wt(&e, &mut xi);
            let z = &S * &xi;
            col.fill(0.0);
            self.apply_W(&z, &mut col);
            for i in 0..n {
                M[(i, j)] += col[i];
            }
        }
        M
    }

    /// Hinge angle of each appendage from the DOF angles `pos_theta` (by nu
    /// index) or its fixed angle.
    pub fn angles(&self, theta_dof: impl Fn(usize) -> f64) -> Vec<f64> {
        self.apps
            .iter()
            .map(|a| match a.hinge {
                Some(j) => theta_dof(j),
                None => a.angle0,
            })
            .collect()
    }

    /// Neutral angle of each appendage's hinge spring (its model angle), rad.
    pub fn neutral_angle(&self, i: usize) -> f64 {
        self.apps.get(i).map_or(0.0, |a| a.angle0)
    }

    /// Evaluate the equations: given the hinge angles (per appendage), the
    /// elastic coordinates' restoring force already folded into `f`
    /// (generalised forces per nu index, including `-K q - D nu` and inputs),
    /// `nu`, and the accelerations of the driven hinges `(nu index, thetaddot)`,
    /// return `nudot`, the momentum and the drive torques.
    pub fn evaluate(
        &self,
        theta: &[f64],
        nu: &DVector<f64>,
        f: &DVector<f64>,
        driven: &[(usize, f64)],
    ) -> Result<Evaluation> {
        let n = self.n;
        let m = self.m;
        let r = self.G.nrows();
        let Cs = self.rotations(theta);
        let Q = self.q_matrix(&Cs);
        let mut Sigma = Q.clone();
        for i in 0..m {
            Sigma[(i, i)] -= 1.0;
        }
        let mut xi = DVector::zeros(r);
        self.apply_Wt(nu, &mut xi);
        // momentum pi = nu + W Sigma xi
        let mut pi = nu.clone();
        self.apply_W(&(&Sigma * &xi), &mut pi);
        let kinetic = 0.5 * nu.dot(&pi);
        let mut f = f.clone();
        let v = Vector3::new(nu[0], nu[1], nu[2]);
        let w = Vector3::new(nu[3], nu[4], nu[5]);
        let p = Vector3::new(pi[0], pi[1], pi[2]);
        let h = Vector3::new(pi[3], pi[4], pi[5]);
        match self.equations {
            Equations::Full => {
                let fv = w.cross(&p);
                let fw = w.cross(&h) + v.cross(&p);
                for i in 0..3 {
                    f[i] -= fv[i];
                    f[3 + i] -= fw[i];
                }
                // -Mdot nu + dT/dtheta
                let mut mdot_xi = DVector::zeros(r);
                for (i, a) in self.apps.iter().enumerate() {
                    let Some(j) = a.hinge else { continue };
                    let mut dQ = DMatrix::zeros(r, r);
                    self.add_app(&mut dQ, a, &Cs[i], true);
                    let dq_xi = &dQ * &xi;
                    mdot_xi.axpy(nu[j], &dq_xi, 1.0);
                    f[j] += 0.5 * xi.dot(&dq_xi);
                }
                let mut md = DVector::zeros(n);
                self.apply_W(&mdot_xi, &mut md);
                f -= md;
            }
            Equations::Paper => {
                let Is = Q.fixed_view::<3, 3>(3, 3).into_owned();
                let fw = w.cross(&(Is * w));
                for i in 0..3 {
                    f[3 + i] -= fw[i];
                }
            }
        }
        // known accelerations of driven hinges
        let mut a_known = DVector::zeros(n);
        for &(j, acc) in driven {
            a_known[j] = acc;
        }
        let mut b = f.clone();
        if !driven.is_empty() {
            let ma = self.mul_M(&Sigma, &a_known);
            b -= ma;
            for &(j, _) in driven {
                b[j] = 0.0;
            }
        }
        let mut wtb = DVector::zeros(r);
        self.apply_Wt(&b, &mut wtb);
        let mut x;
        if self.apps.iter().all(|a| a.beta.is_none()) {
            // Sigma_gg = 0: the modal block of M is the identity; Schur
            // complement on rho: (Q_rr - S_rg G_gg S_gr) x_r = b_r - S_rg W_e^T b_e,
            // x_e = b_e - W_e S_gr x_r.
            let rg = r - m;
            let Srg = Sigma.view((0, m), (m, rg));
            let Ggg = self.G.view((m, m), (rg, rg));
            let mut S: DMatrix<f64> = Q.view((0, 0), (m, m)) - Srg * (Ggg * Srg.transpose());
            let mut rhs: DVector<f64> = wtb.rows(0, m) - Srg * wtb.rows(m, rg);
            for &(j, _) in driven {
                S.row_mut(j).fill(0.0);
                S.column_mut(j).fill(0.0);
                S[(j, j)] = 1.0;
                rhs[j] = 0.0;
            }
            let xr = solve_small(S, rhs).ok_or_else(|| {
                Error::numerical("equations of motion", "the mass matrix became singular")
            })?;
            let mut z = DVector::zeros(r);
            z.rows_mut(m, rg).copy_from(&(Srg.transpose() * &xr));
            x = b;
            x.rows_mut(0, m).copy_from(&xr);
            self.apply_W(&(-z), &mut x);
        } else {
            // general: (I + Sigma G_u) z = Sigma W^T b, x = b - W z
            let mut Gu = self.G.clone();
            for &(j, _) in driven {
                Gu[(j, j)] -= 1.0;
            }
            let rhs = &Sigma * wtb;
            let mut S = &Sigma * &Gu;
            for i in 0..r {
                S[(i, i)] += 1.0;
            }
            let z = solve_small(S, rhs).ok_or_else(|| {
                Error::numerical("equations of motion", "the mass matrix became singular")
            })?;
            x = b;
            self.apply_W(&(-z), &mut x);
        }
        for &(j, acc) in driven {
            x[j] = acc;
        }
        let mut drive_torque = vec![0.0; self.apps.len()];
        if !driven.is_empty() {
            let mx = self.mul_M(&Sigma, &x);
            for (i, a) in self.apps.iter().enumerate() {
                if let (Some(j), HingeKind::Driven) = (a.hinge, a.kind) {
                    drive_torque[i] = mx[j] - f[j];
                }
            }
        }
        Ok(Evaluation {
            nudot: x,
            momentum: pi,
            drive_torque,
            kinetic,
        })
    }

    fn mul_M(&self, Sigma: &DMatrix<f64>, x: &DVector<f64>) -> DVector<f64> {
        let mut xi = DVector::zeros(Sigma.nrows());
        self.apply_Wt(x, &mut xi);
        let mut out = x.clone();
        self.apply_W(&(Sigma * xi), &mut out);
        out
    }
}

/// One appendage's blocks of `Q` (or of `dQ/dtheta_i` with `deriv`) at its
/// rotation `C` (3 x 3 blocks of the 6 x 6 matrices below):
///
/// `R = C^ R_A C^T = [[m I, -S~], [S~, J_B]]` (`S = C s`, `J_B = C J C^T`); its
/// derivative is `[[0, -(k x S)~], [(k x S)~, k~ J_B - J_B k~]]` with `k = C h`;
/// `X = C^` (or `k~ C^`); `Gamma = [[I, -r~], [0, I]]`.
#[derive(Debug, Clone, Copy)]
struct AppBlocks {
    /// `Gamma^T R Gamma`: rho (v, omega) with itself.
    GRG: Matrix6<f64>,
    /// `Gamma^T R`: rho with the hinge frame's body motion (beta).
    GR: Matrix6<f64>,
    /// `Gamma^T R e_h` (`e_h = [0; C h]`): rho with the hinge rate.
    GR_e: Vector6<f64>,
    /// `R`: the hinge frame's body motion (beta) with itself.
    R: Matrix6<f64>,
    /// `R^T e_h`: beta with the hinge rate.
    RT_e: Vector6<f64>,
    /// `Gamma^T X`: rho with the appendage's `[L; H] etadot` (alpha).
    GX: Matrix6<f64>,
    /// `X`: beta with alpha.
    X: Matrix6<f64>,
}

fn app_blocks(a: &AppDyn, C: &Matrix3<f64>, deriv: bool) -> AppBlocks {
    let Ch = C * a.h;
    let S0 = C * a.s_A;
    let JB = C * a.J_A * C.transpose();
    let (mm, S, D, Xc) = if deriv {
        let k = skew(&Ch);
        (0.0, Ch.cross(&S0), k * JB - JB * k, k * C)
    } else {
        (a.m_A, S0, JB, *C)
    };
    let St = skew(&S);
    let Xr = -skew(&a.r);
    let Xrt = Xr.transpose();
    let I3 = Matrix3::identity();
    let g11 = I3 * mm;
    let g12 = -St;
    let g21 = Xrt * mm + St;
    let g22 = Xrt * g12 + D;
    let mut R = Matrix6::zeros();
    R.fixed_view_mut::<3, 3>(0, 0).copy_from(&g11);
    R.fixed_view_mut::<3, 3>(0, 3).copy_from(&g12);
    R.fixed_view_mut::<3, 3>(3, 0).copy_from(&St);
    R.fixed_view_mut::<3, 3>(3, 3).copy_from(&D);
    let mut GR = Matrix6::zeros();
    GR.fixed_view_mut::<3, 3>(0, 0).copy_from(&g11);
    GR.fixed_view_mut::<3, 3>(0, 3).copy_from(&g12);
    GR.fixed_view_mut::<3, 3>(3, 0).copy_from(&g21);
    GR.fixed_view_mut::<3, 3>(3, 3).copy_from(&g22);
    let mut GRG = Matrix6::zeros();
    GRG.fixed_view_mut::<3, 3>(0, 0).copy_from(&g11);
    GRG.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(g11 * Xr + g12));
    GRG.fixed_view_mut::<3, 3>(3, 0).copy_from(&g21);
    GRG.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(g21 * Xr + g22));
    let mut eB = Vector6::zeros();
    eB.fixed_rows_mut::<3>(3).copy_from(&Ch);
    let mut X = Matrix6::zeros();
    X.fixed_view_mut::<3, 3>(0, 0).copy_from(&Xc);
    X.fixed_view_mut::<3, 3>(3, 3).copy_from(&Xc);
    let mut GX = X;
    GX.fixed_view_mut::<3, 3>(3, 0).copy_from(&(Xrt * Xc));
    AppBlocks {
        GRG,
        GR_e: GR * eB,
        RT_e: R.transpose() * eB,
        GR,
        R,
        GX,
        X,
    }
}

fn add6(Q: &mut DMatrix<f64>, r0: usize, c0: usize, B: &Matrix6<f64>) {
    for i in 0..6 {
        for j in 0..6 {
            Q[(r0 + i, c0 + j)] += B[(i, j)];
        }
    }
}

/// `Q[r0.., c0..] += B` and the transpose block.
fn add6_sym(Q: &mut DMatrix<f64>, r0: usize, c0: usize, B: &Matrix6<f64>) {
    for i in 0..6 {
        for j in 0..6 {
            Q[(r0 + i, c0 + j)] += B[(i, j)];
            Q[(c0 + j, r0 + i)] += B[(i, j)];
        }
    }
}

/// Gaussian elimination with partial pivoting on a small dense system.
fn solve_small(mut A: DMatrix<f64>, mut b: DVector<f64>) -> Option<DVector<f64>> {
    let n = A.nrows();
    for c in 0..n {
        let mut p = c;
        for i in c + 1..n {
            if A[(i, c)].abs() > A[(p, c)].abs() {
                p = i;
            }
        }
        if A[(p, c)] == 0.0 || !A[(p, c)].is_finite() {
            return None;
        }
        if p != c {
            A.swap_rows(p, c);
            b.swap_rows(p, c);
        }
        let d = A[(c, c)];
        for i in c + 1..n {
            let l = A[(i, c)] / d;
            if l != 0.0 {
                for j in c..n {
                    A[(i, j)] -= l * A[(c, j)];
                }
                b[i] -= l * b[c];
            }
        }
    }
    for c in (0..n).rev() {
        let mut s = b[c];
        for j in c + 1..n {
            s -= A[(c, j)] * b[j];
        }
        b[c] = s / A[(c, c)];
    }
    Some(b)
}

/// One projection block of `xi` in the fast path: `P = [L; H]` (6 x len)
/// of the body (`P_0`) or of one appendage, over the modal rates
/// `nu[start..start + len]`.
#[derive(Debug, Clone)]
struct FastBlock {
    start: usize,
    len: usize,
    /// `P` row by row (6 rows of `len`).
    Pr: Vec<f64>,
    /// `G_b = P P^T`, its 3 x 3 blocks and, with the appendage's hinge axis
    /// `h`, `G12 h` and `G22 h`.
    G: Matrix6<f64>,
    G11: Matrix3<f64>,
    G12: Matrix3<f64>,
    G22: Matrix3<f64>,
    G12h: Vector3<f64>,
    G22h: Vector3<f64>,
    /// The appendage whose `[L; H]` this is (`None`: the body's `P_0`).
    app: Option<usize>,
}

/// The structure used when no appendage hangs on the flexible body: then
/// `Sigma_gg = 0`, `G_gg` is block diagonal and the Schur complement on
/// `rho` is assembled from 6 x 6 blocks.
#[derive(Debug, Clone)]
struct FastPath {
    blocks: Vec<FastBlock>,
    /// Block index of each appendage's `[L; H]`.
    app_block: Vec<Option<usize>>,
}

/// The blocks of [`AppBlocks`] the fast path needs.
#[derive(Debug, Clone, Copy)]
struct FastApp {
    GRG: Matrix6<f64>,
    GR_e: Vector6<f64>,
    GX: Matrix6<f64>,
}

/// [`app_blocks`] without the blocks of a body-mounted appendage (same
/// formulas) into `q`, and with `dq` the derivative's blocks too.
#[inline(always)]
fn fast_blocks(a: &AppDyn, C: &Matrix3<f64>, q: &mut FastApp, dq: Option<&mut FastApp>) {
    let Ch = C * a.h;
    let S0 = C * a.s_A;
    let JB = C * (a.J_A * C.transpose());
    let Xr = -skew(&a.r);
    fast_fill(q, a.m_A, &S0, &JB, C, &Ch, &Xr);
    if let Some(dq) = dq {
        let k = skew(&Ch);
        fast_fill(
            dq,
            0.0,
            &Ch.cross(&S0),
            &(k * JB - JB * k),
            &(k * C),
            &Ch,
            &Xr,
        );
    }
}

#[inline(always)]
fn fast_fill(
    out: &mut FastApp,
    mm: f64,
    S: &Vector3<f64>,
    D: &Matrix3<f64>,
    Xc: &Matrix3<f64>,
    Ch: &Vector3<f64>,
    Xr: &Matrix3<f64>,
) {
    let Xrt = Xr.transpose();
    let St = skew(S);
    let g11 = Matrix3::identity() * mm;
    let g12 = -St;
    let g21 = Xrt * mm + St;
    let g22 = Xrt * g12 + D;
    let GRG = &mut out.GRG;
    GRG.fixed_view_mut::<3, 3>(0, 0).copy_from(&g11);
    GRG.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(g11 * Xr + g12));
    GRG.fixed_view_mut::<3, 3>(3, 0).copy_from(&g21);
    GRG.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(g21 * Xr + g22));
    let top = g12 * Ch;
    let bot = g22 * Ch;
    out.GR_e = Vector6::new(top[0], top[1], top[2], bot[0], bot[1], bot[2]);
    let GX = &mut out.GX;
    GX.fixed_view_mut::<3, 3>(0, 0).copy_from(Xc);
    GX.fixed_view_mut::<3, 3>(3, 3).copy_from(Xc);
    GX.fixed_view_mut::<3, 3>(3, 0).copy_from(&(Xrt * Xc));
}

/// An appendage's angle-dependent blocks, kept until its hinge angle changes.
#[derive(Debug, Clone)]
struct AppCache {
    /// The angle they were made at (NaN: not yet).
    theta: f64,
    q: FastApp,
    dq: FastApp,
    /// Schur terms of its `[L; H]` block: `GX G GX^T`, `GX G e_h`, `e_h^T G e_h`.
    SGS: Matrix6<f64>,
    SGe: Vector6<f64>,
    eGe: f64,
}

/// Work buffers for [`Dynamics::accelerations`], made once by
/// [`Dynamics::workspace`] so that an evaluation allocates nothing.
#[derive(Debug, Clone)]
pub struct Workspace {
    apps: Vec<AppCache>,
    xi: Vec<Vector6<f64>>,
    wf: Vec<Vector6<f64>>,
    u: Vec<Vector6<f64>>,
    /// `Q_rr` and the Schur complement's part from the fixed hinges (constant).
    Qc: Vec<f64>,
    Sc: Vec<f64>,
    constant_ready: bool,
    Qrr: Vec<f64>,
    S: Vec<f64>,
    b: Vec<f64>,
    inv_diag: Vec<f64>,
}

/// The six rows of `P` stored row by row, each of length `len`.
#[inline(always)]
fn rows6(Pr: &[f64], len: usize) -> [&[f64]; 6] {
    let (p0, rest) = Pr.split_at(len);
    let (p1, rest) = rest.split_at(len);
    let (p2, rest) = rest.split_at(len);
    let (p3, rest) = rest.split_at(len);
    let (p4, p5) = rest.split_at(len);
    [p0, p1, p2, p3, p4, &p5[..len]]
}

/// `(P a, P b)` for `P` stored as 6 rows of `a.len()`; four partial sums per
/// row so that the loop vectorises across modes.
#[inline(always)]
fn project2(Pr: &[f64], a: &[f64], b: &[f64]) -> (Vector6<f64>, Vector6<f64>) {
    let len = a.len();
    let b = &b[..len];
    let rows = rows6(Pr, len);
    let mut sa = [[0.0f64; 4]; 6];
    let mut sb = [[0.0f64; 4]; 6];
    let nc = len - len % 4;
    let mut i = 0;
    while i < nc {
        let x = &a[i..i + 4];
        let y = &b[i..i + 4];
        for r in 0..6 {
            let p = &rows[r][i..i + 4];
            for l in 0..4 {
                sa[r][l] += p[l] * x[l];
                sb[r][l] += p[l] * y[l];
            }
        }
        i += 4;
    }
    let mut pa = Vector6::zeros();
    let mut pb = Vector6::zeros();
    for r in 0..6 {
        let mut ta = (sa[r][0] + sa[r][1]) + (sa[r][2] + sa[r][3]);
        let mut tb = (sb[r][0] + sb[r][1]) + (sb[r][2] + sb[r][3]);
        for k in nc..len {
            ta += rows[r][k] * a[k];
            tb += rows[r][k] * b[k];
        }
        pa[r] = ta;
        pb[r] = tb;
    }
    (pa, pb)
}

/// `out = f - P^T y` for `P` stored as 6 rows of `out.len()`.
#[inline(always)]
fn back2(Pr: &[f64], y: &Vector6<f64>, f: &[f64], out: &mut [f64]) {
    let len = out.len();
    if len == 0 {
        return;
    }
    let f = &f[..len];
    let [p0, p1, p2, p3, p4, p5] = rows6(Pr, len);
    let (y0, y1, y2, y3, y4, y5) = (y[0], y[1], y[2], y[3], y[4], y[5]);
    for i in 0..len {
        out[i] = f[i]
            - (((p0[i] * y0 + p1[i] * y1) + (p2[i] * y2 + p3[i] * y3)) + (p4[i] * y4 + p5[i] * y5));
    }
}

/// Solve `A x = b` in place (`A` SPD, `m x m` column-major, overwritten by
/// its `L D L^T` factors; `inv` gets `1 / D`); `false` when `A` is not
/// positive definite.
#[inline(always)]
fn ldlt_solve(A: &mut [f64], b: &mut [f64], inv: &mut [f64], m: usize) -> bool {
    for j in 0..m {
        let (done, rest) = A.split_at_mut(j * m);
        let col = &mut rest[..m];
        // col[i] -= L_ik D_k L_jk over the finished columns k < j
        for k in 0..j {
            let ck = &done[k * m..(k + 1) * m];
            let w = ck[j] * ck[k];
            for i in j..m {
                col[i] -= ck[i] * w;
            }
        }
        let d = col[j];
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let r = 1.0 / d;
        inv[j] = r;
        for x in &mut col[j + 1..m] {
            *x *= r;
        }
    }
    for i in 0..m {
        let s = b[i];
        let ci = &A[i * m..(i + 1) * m];
        for k in i + 1..m {
            b[k] -= ci[k] * s;
        }
    }
    for i in (0..m).rev() {
        let ci = &A[i * m..(i + 1) * m];
        let mut s = b[i] * inv[i];
        for k in i + 1..m {
            s -= ci[k] * b[k];
        }
        b[i] = s;
    }
    true
}

fn e_h(a: &AppDyn) -> Vector6<f64> {
    Vector6::new(0.0, 0.0, 0.0, a.h[0], a.h[1], a.h[2])
}

/// `M[.., ..] += s * B` on the 6 x 6 top-left block of the `m x m` column-major `M`.
#[inline(always)]
fn add_top6(M: &mut [f64], m: usize, B: &Matrix6<f64>, s: f64) {
    for c in 0..6 {
        let col = &mut M[c * m..c * m + 6];
        for r in 0..6 {
            col[r] += s * B[(r, c)];
        }
    }
}

/// [`Dynamics::accelerations`]'s arguments, so that pulp compiles the fast
/// path inline at each SIMD level.
struct FastCall<'a> {
    dy: &'a Dynamics,
    fp: &'a FastPath,
    theta: &'a [f64],
    nu: &'a [f64],
    f: &'a mut [f64],
    driven: &'a [(usize, f64)],
    work: &'a mut Workspace,
    nudot: &'a mut [f64],
}

impl pulp::WithSimd for FastCall<'_> {
    type Output = Result<()>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Result<()> {
        let c = self;
        c.dy.fast_accelerations(c.fp, c.theta, c.nu, c.f, c.driven, c.work, c.nudot)
    }
}

impl Dynamics {
    fn build_fast(&self) -> Option<FastPath> {
        if self.apps.iter().any(|a| a.beta.is_some()) {
            return None;
        }
        let mut blocks = Vec::new();
        let rows = |P: &Matrix6xX<f64>| -> Vec<f64> {
            let n = P.ncols();
            let mut v = Vec::with_capacity(6 * n);
            for r in 0..6 {
                v.extend((0..n).map(|c| P[(r, c)]));
            }
            v
        };
        let g6 = |o: usize| -> Matrix6<f64> { self.G.fixed_view::<6, 6>(o, o).into_owned() };
        let block = |start: usize, P: &Matrix6xX<f64>, o: usize, app: Option<usize>| {
            let G = g6(o);
            let h = app.map_or_else(Vector3::zeros, |i| self.apps[i].h);
            let G11 = G.fixed_view::<3, 3>(0, 0).into_owned();
            let G12 = G.fixed_view::<3, 3>(0, 3).into_owned();
            let G22 = G.fixed_view::<3, 3>(3, 3).into_owned();
            FastBlock {
                start,
                len: P.ncols(),
                Pr: rows(P),
                G,
                G11,
                G12,
                G22,
                G12h: G12 * h,
                G22h: G22 * h,
                app,
            }
        };
        if let Some((o, P)) = &self.p0 {
            blocks.push(block(self.body_start, P, *o, None));
        }
        let mut app_block = Vec::new();
        for (i, a) in self.apps.iter().enumerate() {
            app_block.push(a.alpha.as_ref().map(|(o, P, s)| {
                blocks.push(block(*s, P, *o, Some(i)));
                blocks.len() - 1
            }));
        }
        Some(FastPath { blocks, app_block })
    }

    /// Work buffers for [`Dynamics::accelerations`].
    pub fn workspace(&self) -> Workspace {
        let nb = self.fast.as_ref().map_or(0, |f| f.blocks.len());
        let m = self.m;
        let z = FastApp {
            GRG: Matrix6::zeros(),
            GR_e: Vector6::zeros(),
            GX: Matrix6::zeros(),
        };
        Workspace {
            apps: vec![
                AppCache {
                    theta: f64::NAN,
                    q: z,
                    dq: z,
                    SGS: Matrix6::zeros(),
                    SGe: Vector6::zeros(),
                    eGe: 0.0,
                };
                self.apps.len()
            ],
            xi: vec![Vector6::zeros(); nb],
            wf: vec![Vector6::zeros(); nb],
            u: vec![Vector6::zeros(); nb],
            Qc: vec![0.0; m * m],
            Sc: vec![0.0; m * m],
            constant_ready: false,
            Qrr: vec![0.0; m * m],
            S: vec![0.0; m * m],
            b: vec![0.0; m],
            inv_diag: vec![0.0; m],
        }
    }

    /// Refresh the cached blocks of appendage `i` at angle `th`.
    #[inline(always)]
    fn refresh(&self, fp: &FastPath, i: usize, th: f64, c: &mut AppCache) {
        let a = &self.apps[i];
        // C = C0 Rot(h, th) = C0 + sin(th) C0 h~ + (1 - cos(th)) C0 h~ h~
        let (sn, cs) = th.sin_cos();
        let C = a.C0 + a.C0k * sn + a.C0kk * (1.0 - cs);
        let deriv = self.equations == Equations::Full && a.hinge.is_some();
        fast_blocks(a, &C, &mut c.q, deriv.then_some(&mut c.dq));
        if let Some(bi) = fp.app_block[i] {
            // GX G GX^T = Gamma^T (X G X^T) Gamma by 3 x 3 blocks, X = diag(C, C),
            // Gamma = [[I, Xr], [0, I]], Xr = -r~
            let blk = &fp.blocks[bi];
            let Ct = C.transpose();
            let A11 = C * (blk.G11 * Ct);
            let A12 = C * (blk.G12 * Ct);
            let A22 = C * (blk.G22 * Ct);
            let Xr = -skew(&a.r);
            let Xrt = Xr.transpose();
            let B21 = Xrt * A11 + A12.transpose();
            let B22 = Xrt * A12 + A22;
            c.SGS.fixed_view_mut::<3, 3>(0, 0).copy_from(&A11);
            c.SGS
                .fixed_view_mut::<3, 3>(0, 3)
                .copy_from(&(A11 * Xr + A12));
            c.SGS.fixed_view_mut::<3, 3>(3, 0).copy_from(&B21);
            c.SGS
                .fixed_view_mut::<3, 3>(3, 3)
                .copy_from(&(B21 * Xr + B22));
            // GX G e_h = Gamma^T X [G12 h; G22 h]
            let c1 = C * blk.G12h;
            let c2 = C * blk.G22h + Xrt * c1;
            c.SGe = Vector6::new(c1[0], c1[1], c1[2], c2[0], c2[1], c2[2]);
            c.eGe = a.h.dot(&blk.G22h);
        }
        c.theta = th;
    }

    /// `nudot` from the same inputs as [`Dynamics::evaluate`] into `nudot`
    /// (length `n`), without allocating when no appendage hangs on the
    /// flexible body (otherwise through [`Dynamics::evaluate`]). `f` is
    /// overwritten with the total generalised force (gyroscopic and
    /// `dT/dtheta` terms added). Cost: two passes over the six projection
    /// rows of the modes plus 6 x 6 block algebra per turning hinge; the
    /// blocks of fixed hinges are computed once and kept in `work`.
    pub fn accelerations(
        &self,
        theta: &[f64],
        nu: &[f64],
        f: &mut [f64],
        driven: &[(usize, f64)],
        work: &mut Workspace,
        nudot: &mut [f64],
    ) -> Result<()> {
        let n = self.n;
        let Some(fp) = &self.fast else {
            let ev = self.evaluate(
                theta,
                &DVector::from_column_slice(nu),
                &DVector::from_column_slice(f),
                driven,
            )?;
            nudot[..n].copy_from_slice(ev.nudot.as_slice());
            return Ok(());
        };
        // compiled for the best SIMD level this CPU has (AVX2/AVX-512 when
        // present), chosen at run time
        self.arch.dispatch(FastCall {
            dy: self,
            fp,
            theta,
            nu,
            f,
            driven,
            work,
            nudot,
        })
    }

    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn fast_accelerations(
        &self,
        fp: &FastPath,
        theta: &[f64],
        nu: &[f64],
        f: &mut [f64],
        driven: &[(usize, f64)],
        work: &mut Workspace,
        nudot: &mut [f64],
    ) -> Result<()> {
        let m = self.m;
        // Q_rr and S from the fixed hinges and the body, once
        if !work.constant_ready {
            let Qc = &mut work.Qc;
            Qc.fill(0.0);
            add_top6(Qc, m, &self.R0, 1.0);
            for (i, a) in self.apps.iter().enumerate() {
                if a.hinge.is_none() {
                    self.refresh(fp, i, a.angle0, &mut work.apps[i]);
                    add_top6(Qc, m, &work.apps[i].q.GRG, 1.0);
                }
            }
            work.Sc.copy_from_slice(Qc);
            for blk in &fp.blocks {
                match blk.app {
                    None => add_top6(&mut work.Sc, m, &blk.G, -1.0),
                    Some(i) if self.apps[i].hinge.is_none() => {
                        add_top6(&mut work.Sc, m, &work.apps[i].SGS, -1.0)
                    }
                    Some(_) => {}
                }
            }
            work.constant_ready = true;
        }
        // the turning hinges: Q_rr = Q_c + sum Q_a, S = S_c + sum (Q_a - Sigma_ra G_a Sigma_ar)
        work.Qrr.copy_from_slice(&work.Qc);
        work.S.copy_from_slice(&work.Sc);
        for (i, a) in self.apps.iter().enumerate() {
            let Some(j) = a.hinge else { continue };
            let th = theta[i];
            if work.apps[i].theta.to_bits() != th.to_bits() {
                self.refresh(fp, i, th, &mut work.apps[i]);
            }
            let c = &work.apps[i];
            let (Qrr, S) = (&mut work.Qrr, &mut work.S);
            add_top6(Qrr, m, &c.q.GRG, 1.0);
            add_top6(S, m, &c.q.GRG, 1.0);
            add_top6(S, m, &c.SGS, -1.0);
            for r in 0..6 {
                let v = c.q.GR_e[r];
                Qrr[r + j * m] += v;
                Qrr[j + r * m] += v;
                S[r + j * m] += v - c.SGe[r];
                S[j + r * m] += v - c.SGe[r];
            }
            Qrr[j + j * m] += a.hJh;
            S[j + j * m] += a.hJh - c.eGe;
        }
        // first pass over the modes: xi_b = P_b etadot_b, P_b f_b
        for (k, b) in fp.blocks.iter().enumerate() {
            let r = b.start..b.start + b.len;
            let (x, w) = project2(&b.Pr, &nu[r.clone()], &f[r]);
            work.xi[k] = x;
            work.wf[k] = w;
            work.u[k] = Vector6::zeros();
        }
        let Qrr = &work.Qrr;
        let nu6 = Vector6::from_column_slice(&nu[0..6]);
        let v = Vector3::new(nu[0], nu[1], nu[2]);
        let w = Vector3::new(nu[3], nu[4], nu[5]);
        match self.equations {
            Equations::Full => {
                // momentum rows 0-5: Q_rr nu_r + sum_b Sigma_rb xi_b
                let mut pi6 = Vector6::zeros();
                for (c, x) in nu[..m].iter().enumerate() {
                    let col = &Qrr[c * m..c * m + 6];
                    for r in 0..6 {
                        pi6[r] += col[r] * x;
                    }
                }
                for (k, b) in fp.blocks.iter().enumerate() {
                    match b.app {
                        None => pi6 += work.xi[k],
                        Some(i) => pi6 += work.apps[i].q.GX * work.xi[k],
                    }
                }
                let p = Vector3::new(pi6[0], pi6[1], pi6[2]);
                let h = Vector3::new(pi6[3], pi6[4], pi6[5]);
                let fv = w.cross(&p);
                let fw = w.cross(&h) + v.cross(&p);
                for i in 0..3 {
                    f[i] -= fv[i];
                    f[3 + i] -= fw[i];
                }
                // -Mdot nu + dT/dtheta, hinge by hinge
                for (i, a) in self.apps.iter().enumerate() {
                    let Some(j) = a.hinge else { continue };
                    let d = &work.apps[i].dq;
                    let rate = nu[j];
                    let dn = d.GRG * nu6;
                    let mut r6 = dn + d.GR_e * rate;
                    let rj = d.GR_e.dot(&nu6);
                    let mut quad = nu6.dot(&dn) + 2.0 * rate * rj;
                    if let Some(bi) = fp.app_block[i] {
                        let gx = d.GX * work.xi[bi];
                        r6 += gx;
                        quad += 2.0 * nu6.dot(&gx);
                        work.u[bi] += (d.GX.transpose() * nu6) * rate;
                    }
                    for k in 0..6 {
                        f[k] -= rate * r6[k];
                    }
                    f[j] -= rate * rj;
                    f[j] += 0.5 * quad;
                }
            }
            Equations::Paper => {
                let mut Is = Matrix3::zeros();
                for c in 0..3 {
                    for r in 0..3 {
                        Is[(r, c)] = Qrr[3 + r + (3 + c) * m];
                    }
                }
                let fw = w.cross(&(Is * w));
                for i in 0..3 {
                    f[3 + i] -= fw[i];
                }
            }
        }
        // b_r = f_r - Q_rr a (driven accelerations a), u_b += Sigma_br a
        let b = &mut work.b;
        b.copy_from_slice(&f[..m]);
        for &(j, acc) in driven {
            for (r, x) in b.iter_mut().enumerate() {
                *x -= Qrr[r + j * m] * acc;
            }
            for (i, a) in self.apps.iter().enumerate() {
                if let (true, Some(bi)) = (a.hinge == Some(j), fp.app_block[i]) {
                    work.u[bi] += e_h(a) * acc;
                }
            }
        }
        // right side of the Schur complement: b_r - sum_b Sigma_rb W_b^T b_e
        for (k, blk) in fp.blocks.iter().enumerate() {
            let wtb = work.wf[k] - blk.G * work.u[k];
            match blk.app {
                None => {
                    for c in 0..6 {
                        b[c] -= wtb[c];
                    }
                }
                Some(i) => {
                    let s6 = work.apps[i].q.GX * wtb;
                    for c in 0..6 {
                        b[c] -= s6[c];
                    }
                    if let Some(j) = self.apps[i].hinge {
                        b[j] -= e_h(&self.apps[i]).dot(&wtb);
                    }
                }
            }
        }
        let S = &mut work.S;
        for &(j, _) in driven {
            for r in 0..m {
                S[r + j * m] = 0.0;
                S[j + r * m] = 0.0;
            }
            S[j + j * m] = 1.0;
            b[j] = 0.0;
        }
        if !ldlt_solve(S, b, &mut work.inv_diag, m) {
            return Err(Error::numerical(
                "equations of motion",
                "the mass matrix became singular",
            ));
        }
        // second pass over the modes: x_e = f_e - P_b^T (u_b + Sigma_br x_r)
        let x6 = Vector6::from_column_slice(&b[0..6]);
        for (k, blk) in fp.blocks.iter().enumerate() {
            let mut y = work.u[k];
            match blk.app {
                None => y += x6,
                Some(i) => {
                    y += work.apps[i].q.GX.transpose() * x6;
                    if let Some(j) = self.apps[i].hinge {
                        y += e_h(&self.apps[i]) * b[j];
                    }
                }
            }
            let r = blk.start..blk.start + blk.len;
            back2(&blk.Pr, &y, &f[r.clone()], &mut nudot[r]);
        }
        nudot[..m].copy_from_slice(b);
        for &(j, acc) in driven {
            nudot[j] = acc;
        }
        Ok(())
    }
}
