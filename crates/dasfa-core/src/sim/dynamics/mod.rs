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

mod kernel;
pub(crate) mod la;
mod reference;

use kernel::FastPath;
pub use kernel::Workspace;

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
    fast: FastPath,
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
        let mut rigid = sc.core.about(&O);
        let mut r = m;
        let mut p0 = None;
        if let Some(b) = &asm.body {
            let bo = b.about(&O);
            rigid += bo.rigid();
            if nb > 0 {
                p0 = Some((r, stack(&bo.L, &bo.H)));
                r += 6;
            }
        }
        let R0 = rigid.matrix6();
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
            fast: FastPath::default(),
            arch: simd_arch(),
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

impl AppBlocks {
    /// `self += a o` (every block).
    fn axpy(&mut self, a: f64, o: &AppBlocks) {
        self.GRG += o.GRG * a;
        self.GR += o.GR * a;
        self.GR_e += o.GR_e * a;
        self.R += o.R * a;
        self.RT_e += o.RT_e * a;
        self.GX += o.GX * a;
        self.X += o.X * a;
    }

    fn zeros() -> AppBlocks {
        let z = Matrix6::zeros();
        let e = Vector6::zeros();
        AppBlocks {
            GRG: z,
            GR: z,
            GR_e: e,
            R: z,
            RT_e: e,
            GX: z,
            X: z,
        }
    }
}

#[inline(always)]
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

/// The instruction set of the fast kernel: the best the CPU has (pulp's
/// runtime detection), or portable scalar code when the environment
/// variable `DASFA_SIMD` is `scalar`. The CI regression bench sets it:
/// valgrind 3.19 (Debian 12) does not decode every AVX encoding the
/// compiler may pick for the SIMD kernel, and its instruction counts must
/// not depend on the build directory's code layout.
fn simd_arch() -> pulp::Arch {
    match std::env::var("DASFA_SIMD") {
        Ok(v) if v == "scalar" => pulp::Arch::Scalar,
        _ => pulp::Arch::new(),
    }
}
