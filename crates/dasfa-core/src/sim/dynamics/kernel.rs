//! The allocation-free right-hand side: a nested block elimination of
//! `M(theta) x = b`, `M = I + W Sigma W^T`, in two passes over the modes,
//! compiled per SIMD level (pulp).
//!
//! The generalised velocities split into `rho` (rigid body and hinges, `m`),
//! the body's modes `e_b` and each appendage's modes `e_i`. `M`'s blocks:
//!
//! ```text
//! M_rr = Q_rr            M_r,b = W_b A_b            M_r,i = P_i^T A_i   (transposed)
//! M_bb = I + sum_i U_i^T R_i U_i                    M_b,i = U_i^T X_i P_i
//! M_ii = I               M_i,j = 0
//! ```
//!
//! with `P_i = [L_i; H_i]` (6 x n_i), the body's projections `W_b^T =
//! [P_0; U_1; ...]` (`U_i = [U; Psi]` of each appendage hinged on the body,
//! 6 rows each), and the slot couplings `A_s = Sigma_{s, rho}`: `[I 0]` for
//! `P_0`, `[GR_i^T, R_i^T e_h]` for `U_i`, `[GX_i^T, e_h]` for `P_i`.
//!
//! 1. The appendage modes go first (`M_ii = I`): each leaves the residual
//!    mass `R~_i = R_i - X_i G_i X_i^T` at its hinge frame, the coupling
//!    `A~_i = A_{U_i} - X_i G_i A_i`, `Q_rr - A_i^T G_i A_i` on `rho`, and
//!    `X_i w_i` (`w_i = P_i b_i`) on the body's right side.
//! 2. The body modes: `M~_bb = I + U^T R~ U` is inverted by Woodbury through
//!    the `6 n_c` square `K = (I + R~ G_UU)^{-1} R~` (`n_c` appendages on the
//!    body: the 12 x 12 blocks `[[R_i, X_i], [X_i^T, 0]]` of `Sigma` that tie
//!    an appendage's hinge to the node it hangs on become one 6 x 6 `R~_i`
//!    each), leaving `S = Q~_rr - A~^T G_b A~ + Y_U^T K Y_U` (`Y = G_b A~`).
//! 3. `S x_r = rhs` (m x m, LDL^T), then the modes back in reverse order:
//!    `x_b = f_b - W_b y_b`, `x_i = f_i - P_i^T y_i`.
//!
//! Cost per evaluation: two passes over `6 (1 + n_c)` body rows and 6 rows
//! per appendage (linear in the number of modes), 6 x 6 block algebra per
//! appendage whose hinge turned, and an LU of the `6 n_c` square.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, Matrix3, Matrix6, Matrix6xX, Vector3, Vector6};

use super::la::{back2, back_acc, ldlt_solve, lu_solve, project2};
use super::{app_blocks, AppBlocks, AppDyn, Dynamics, Equations};
use crate::error::{Error, Result};

/// Modal coordinates `nu[start..start + len]` with `slots` projections of
/// 6 rows each, and their Gram matrix.
#[derive(Debug, Clone, Default)]
struct Group {
    start: usize,
    len: usize,
    slots: usize,
    /// The projections row by row (`6 slots` rows of `len`).
    Pr: Vec<f64>,
    /// `G = P P^T` (`6 slots` square, column-major).
    G: Vec<f64>,
    /// `G` by 6 x 6 blocks, `(s, t)` at `s + slots t`.
    Gb: Vec<Matrix6<f64>>,
}

impl Group {
    fn rows(&self, s: usize) -> &[f64] {
        &self.Pr[6 * s * self.len..6 * (s + 1) * self.len]
    }
    /// The 6 x 6 block `(s, t)` of `G`.
    #[inline(always)]
    fn g(&self, s: usize, t: usize) -> &Matrix6<f64> {
        &self.Gb[s + self.slots * t]
    }
}

/// The structure of the kernel (made once by [`Dynamics::new`]).
#[derive(Debug, Clone, Default)]
pub(super) struct FastPath {
    /// The body's modes: slot 0 `P_0`, slot `1 + c` the `[U; Psi]` of the
    /// `c`-th appendage hinged on the body.
    body: Option<Group>,
    /// Appendage of each body slot `1..`.
    body_apps: Vec<usize>,
    /// Per appendage: its body slot, if it hangs on the body.
    slot: Vec<Option<usize>>,
    /// Per appendage: its own modes (one slot, `[L_i; H_i]`).
    own: Vec<Option<Group>>,
}

/// An appendage's angle-dependent blocks, kept until its hinge angle changes.
#[derive(Debug, Clone)]
struct AppCache {
    /// The angle they were made at (NaN: not yet).
    theta: f64,
    q: AppBlocks,
    dq: AppBlocks,
    /// `A_i^T G_i A_i` of its modes: `GX G GX^T`, `GX G e_h`, `e_h^T G e_h`.
    SGS: Matrix6<f64>,
    SGe: Vector6<f64>,
    eGe: f64,
    /// With its modes eliminated: `A~` (`[Atr | Ate]`) and `R~`.
    Atr: Matrix6<f64>,
    Ate: Vector6<f64>,
    Rt: Matrix6<f64>,
}

/// Work buffers for [`Dynamics::accelerations`], made once by
/// [`Dynamics::workspace`] so that an evaluation allocates nothing.
#[derive(Debug, Clone)]
pub struct Workspace {
    apps: Vec<AppCache>,
    /// Per body slot: `xi`, `P f`, `w~ = P f - G (u + c)`, `u` (modal
    /// force corrections), `c`, `y`.
    bx: Vec<Vector6<f64>>,
    bf: Vec<Vector6<f64>>,
    bw: Vec<Vector6<f64>>,
    bu: Vec<Vector6<f64>>,
    bc: Vec<Vector6<f64>>,
    by: Vec<Vector6<f64>>,
    /// Per appendage: `xi`, `P f`, `u` of its own modes.
    ax: Vec<Vector6<f64>>,
    af: Vec<Vector6<f64>>,
    au: Vec<Vector6<f64>>,
    /// `A~` of the body (`6 slots x m`), `Y = G_b A~`, `K [Y_U | w_U]`, `I + R~ G_UU`.
    A: Vec<f64>,
    Y: Vec<f64>,
    Z: Vec<f64>,
    L: Vec<f64>,
    Qrr: Vec<f64>,
    S: Vec<f64>,
    b: Vec<f64>,
    inv_diag: Vec<f64>,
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

/// `M[0..6, j] += s v`, `M[j, 0..6] += s v`, `M[j, j] += s d`.
#[inline(always)]
fn add_hinge(M: &mut [f64], m: usize, j: usize, v: &Vector6<f64>, d: f64, s: f64) {
    for r in 0..6 {
        M[r + j * m] += s * v[r];
        M[j + r * m] += s * v[r];
    }
    M[j + j * m] += s * d;
}

/// [`Dynamics::accelerations`]'s arguments, so that pulp compiles the kernel
/// inline at each SIMD level.
struct FastCall<'a> {
    dy: &'a Dynamics,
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
        c.dy.fast_accelerations(c.theta, c.nu, c.f, c.driven, c.work, c.nudot)
    }
}

fn group(start: usize, Ps: &[&Matrix6xX<f64>], offsets: &[usize], G: &DMatrix<f64>) -> Group {
    let len = Ps.first().map_or(0, |P| P.ncols());
    let mut Pr = Vec::with_capacity(6 * Ps.len() * len);
    for P in Ps {
        for r in 0..6 {
            Pr.extend((0..len).map(|c| P[(r, c)]));
        }
    }
    let rb = 6 * Ps.len();
    let mut g = vec![0.0; rb * rb];
    for (s, &os) in offsets.iter().enumerate() {
        for (t, &ot) in offsets.iter().enumerate() {
            for i in 0..6 {
                for j in 0..6 {
                    g[6 * s + i + (6 * t + j) * rb] = G[(os + i, ot + j)];
                }
            }
        }
    }
    let ns = Ps.len();
    let Gb = (0..ns * ns)
        .map(|k| {
            let (s, t) = (k % ns, k / ns);
            Matrix6::from_fn(|i, j| g[6 * s + i + (6 * t + j) * rb])
        })
        .collect();
    Group {
        start,
        len,
        slots: ns,
        Pr,
        G: g,
        Gb,
    }
}

impl Dynamics {
    pub(super) fn build_fast(&self) -> FastPath {
        let mut fp = FastPath {
            slot: vec![None; self.apps.len()],
            ..FastPath::default()
        };
        if let Some((o, P0)) = &self.p0 {
            let mut Ps = vec![P0];
            let mut offs = vec![*o];
            for (i, a) in self.apps.iter().enumerate() {
                if let Some((ob, UP)) = &a.beta {
                    fp.slot[i] = Some(Ps.len());
                    fp.body_apps.push(i);
                    Ps.push(UP);
                    offs.push(*ob);
                }
            }
            fp.body = Some(group(self.body_start, &Ps, &offs, &self.G));
        }
        fp.own = self
            .apps
            .iter()
            .map(|a| {
                a.alpha
                    .as_ref()
                    .map(|(o, P, s)| group(*s, &[P], &[*o], &self.G))
            })
            .collect();
        fp
    }

    /// Work buffers for [`Dynamics::accelerations`].
    pub fn workspace(&self) -> Workspace {
        let fp = &self.fast;
        let ns = fp.body.as_ref().map_or(0, |g| g.slots);
        let nu = 6 * ns.saturating_sub(1);
        let m = self.m;
        let na = self.apps.len();
        let z6 = Matrix6::zeros();
        let zb = AppBlocks::zeros();
        Workspace {
            apps: vec![
                AppCache {
                    theta: f64::NAN,
                    q: zb,
                    dq: zb,
                    SGS: z6,
                    SGe: Vector6::zeros(),
                    eGe: 0.0,
                    Atr: z6,
                    Ate: Vector6::zeros(),
                    Rt: z6,
                };
                na
            ],
            bx: vec![Vector6::zeros(); ns],
            bf: vec![Vector6::zeros(); ns],
            bw: vec![Vector6::zeros(); ns],
            bu: vec![Vector6::zeros(); ns],
            bc: vec![Vector6::zeros(); ns],
            by: vec![Vector6::zeros(); ns],
            ax: vec![Vector6::zeros(); na],
            af: vec![Vector6::zeros(); na],
            au: vec![Vector6::zeros(); na],
            A: vec![0.0; 6 * ns * m],
            Y: vec![0.0; 6 * ns * m],
            Z: vec![0.0; nu * (m + 1)],
            L: vec![0.0; nu * nu],
            Qrr: vec![0.0; m * m],
            S: vec![0.0; m * m],
            b: vec![0.0; m],
            inv_diag: vec![0.0; m],
        }
    }

    /// Refresh the cached blocks of appendage `i` at angle `th`.
    #[inline(always)]
    fn refresh(&self, i: usize, th: f64, c: &mut AppCache) {
        let a = &self.apps[i];
        // C = C0 Rot(h, th) = C0 + sin(th) C0 h~ + (1 - cos(th)) C0 h~ h~
        let (sn, cs) = th.sin_cos();
        let C = a.C0 + a.C0k * sn + a.C0kk * (1.0 - cs);
        c.q = app_blocks(a, &C, false);
        if self.equations == Equations::Full && a.hinge.is_some() {
            c.dq = app_blocks(a, &C, true);
        }
        let q = &c.q;
        let eh = e_h(a);
        match &self.fast.own[i] {
            Some(g) => {
                let G = g.g(0, 0);
                let GXG = q.GX * G;
                c.SGS = GXG * q.GX.transpose();
                c.SGe = GXG * eh;
                c.eGe = eh.dot(&(G * eh));
                let XG = q.X * G;
                c.Atr = q.GR.transpose() - XG * q.GX.transpose();
                c.Ate = q.RT_e - XG * eh;
                c.Rt = q.R - XG * q.X.transpose();
            }
            None => {
                c.Atr = q.GR.transpose();
                c.Ate = q.RT_e;
                c.Rt = q.R;
            }
        }
        c.theta = th;
    }

    /// `nudot` from the same inputs as [`Dynamics::evaluate`] into `nudot`
    /// (length `n`), without allocating, for every configuration (appendages
    /// on the core or on the flexible body; fixed, free and driven hinges;
    /// both equation forms). `f` is overwritten with the total generalised
    /// force (gyroscopic and `dT/dtheta` terms added). The blocks of hinges
    /// that did not turn since the last call are kept in `work`.
    pub fn accelerations(
        &self,
        theta: &[f64],
        nu: &[f64],
        f: &mut [f64],
        driven: &[(usize, f64)],
        work: &mut Workspace,
        nudot: &mut [f64],
    ) -> Result<()> {
        // compiled for the best SIMD level this CPU has (AVX2/AVX-512 when
        // present), chosen at run time
        self.arch.dispatch(FastCall {
            dy: self,
            theta,
            nu,
            f,
            driven,
            work,
            nudot,
        })
    }

    #[inline(always)]
    fn fast_accelerations(
        &self,
        theta: &[f64],
        nu: &[f64],
        f: &mut [f64],
        driven: &[(usize, f64)],
        work: &mut Workspace,
        nudot: &mut [f64],
    ) -> Result<()> {
        let m = self.m;
        let fp = &self.fast;
        for (i, a) in self.apps.iter().enumerate() {
            let th = if a.hinge.is_some() {
                theta[i]
            } else {
                a.angle0
            };
            if work.apps[i].theta.to_bits() != th.to_bits() {
                self.refresh(i, th, &mut work.apps[i]);
            }
        }
        // Q_rr, and S = Q_rr - sum_i A_i^T G_i A_i
        let (Qrr, S) = (&mut work.Qrr, &mut work.S);
        Qrr.fill(0.0);
        add_top6(Qrr, m, &self.R0, 1.0);
        for (i, a) in self.apps.iter().enumerate() {
            let c = &work.apps[i];
            add_top6(Qrr, m, &c.q.GRG, 1.0);
            if let Some(j) = a.hinge {
                add_hinge(Qrr, m, j, &c.q.GR_e, a.hJh, 1.0);
            }
        }
        S.copy_from_slice(Qrr);
        for (i, a) in self.apps.iter().enumerate() {
            if fp.own[i].is_none() {
                continue;
            }
            let c = &work.apps[i];
            add_top6(S, m, &c.SGS, -1.0);
            if let Some(j) = a.hinge {
                add_hinge(S, m, j, &c.SGe, c.eGe, -1.0);
            }
        }
        // first pass over the modes: xi_s = P_s nu, P_s f per slot
        if let Some(g) = &fp.body {
            let r = g.start..g.start + g.len;
            for s in 0..g.slots {
                let (x, w) = project2(g.rows(s), &nu[r.clone()], &f[r.clone()]);
                work.bx[s] = x;
                work.bf[s] = w;
                work.bu[s] = Vector6::zeros();
                work.bc[s] = Vector6::zeros();
            }
        }
        for (i, g) in fp.own.iter().enumerate() {
            if let Some(g) = g {
                let r = g.start..g.start + g.len;
                let (x, w) = project2(g.rows(0), &nu[r.clone()], &f[r]);
                work.ax[i] = x;
                work.af[i] = w;
            }
            work.au[i] = Vector6::zeros();
        }
        let nu6 = Vector6::from_column_slice(&nu[0..6]);
        let v = Vector3::new(nu[0], nu[1], nu[2]);
        let w = Vector3::new(nu[3], nu[4], nu[5]);
        let Qrr = &work.Qrr;
        match self.equations {
            Equations::Full => {
                // momentum rows 0-5: Q_rr nu_r + sum_s Sigma_{rho, s} xi_s
                let mut pi6 = Vector6::zeros();
                for (c, x) in nu[..m].iter().enumerate() {
                    let col = &Qrr[c * m..c * m + 6];
                    for r in 0..6 {
                        pi6[r] += col[r] * x;
                    }
                }
                if fp.body.is_some() {
                    pi6 += work.bx[0];
                }
                for (i, c) in work.apps.iter().enumerate() {
                    if let Some(s) = fp.slot[i] {
                        pi6 += c.q.GR * work.bx[s];
                    }
                    if fp.own[i].is_some() {
                        pi6 += c.q.GX * work.ax[i];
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
                // -Mdot nu + dT/dtheta, hinge by hinge: (dQ_i xi) by blocks
                for (i, a) in self.apps.iter().enumerate() {
                    let Some(j) = a.hinge else { continue };
                    let d = &work.apps[i].dq;
                    let rate = nu[j];
                    let xb = fp.slot[i].map_or_else(Vector6::zeros, |s| work.bx[s]);
                    let xa = if fp.own[i].is_some() {
                        work.ax[i]
                    } else {
                        Vector6::zeros()
                    };
                    let r6 = d.GRG * nu6 + d.GR_e * rate + d.GR * xb + d.GX * xa;
                    let rj = d.GR_e.dot(&nu6) + d.RT_e.dot(&xb);
                    let mut quad = nu6.dot(&r6) + rate * rj;
                    if let Some(s) = fp.slot[i] {
                        let bp = d.GR.transpose() * nu6 + d.RT_e * rate + d.R * xb + d.X * xa;
                        quad += xb.dot(&bp);
                        work.bu[s] += bp * rate;
                    }
                    if fp.own[i].is_some() {
                        let ap = d.GX.transpose() * nu6 + d.X.transpose() * xb;
                        quad += xa.dot(&ap);
                        work.au[i] += ap * rate;
                    }
                    for k in 0..6 {
                        f[k] -= rate * r6[k];
                    }
                    f[j] += 0.5 * quad - rate * rj;
                }
            }
            Equations::Paper => {
                let Is = Matrix3::from_fn(|r, c| Qrr[3 + r + (3 + c) * m]);
                let fw = w.cross(&(Is * w));
                for i in 0..3 {
                    f[3 + i] -= fw[i];
                }
            }
        }
        // b_r = f_r - Q_rr a (driven accelerations a), u_s += Sigma_{s, j} a
        let b = &mut work.b;
        b.copy_from_slice(&f[..m]);
        for &(j, acc) in driven {
            for (r, x) in b.iter_mut().enumerate() {
                *x -= Qrr[r + j * m] * acc;
            }
            for (i, a) in self.apps.iter().enumerate() {
                if a.hinge != Some(j) {
                    continue;
                }
                if let Some(s) = fp.slot[i] {
                    work.bu[s] += work.apps[i].q.RT_e * acc;
                }
                work.au[i] += e_h(a) * acc;
            }
        }
        // 1. the appendages' modes: b_r -= A_i^T w_i, w_i = P_i f_i - G_i u_i;
        //    c = X_i w_i on the body slot of appendage i
        for (i, a) in self.apps.iter().enumerate() {
            let Some(g) = &fp.own[i] else { continue };
            let c = &work.apps[i];
            let wi = work.af[i] - g.g(0, 0) * work.au[i];
            work.af[i] = wi;
            let s6 = c.q.GX * wi;
            for k in 0..6 {
                b[k] -= s6[k];
            }
            if let Some(j) = a.hinge {
                b[j] -= e_h(a).dot(&wi);
            }
            if let Some(s) = fp.slot[i] {
                work.bc[s] = c.q.X * wi;
            }
        }
        // 2. the body's modes
        let S = &mut work.S;
        if let Some(g) = &fp.body {
            let ns = g.slots;
            let rb = 6 * ns;
            let nc = ns - 1;
            let nuu = 6 * nc;
            // A~ (rb x m)
            let A = &mut work.A;
            A.fill(0.0);
            for k in 0..6 {
                A[k + k * rb] = 1.0;
            }
            for (c, &i) in fp.body_apps.iter().enumerate() {
                let s = 1 + c;
                let ac = &work.apps[i];
                for col in 0..6 {
                    for r in 0..6 {
                        A[6 * s + r + col * rb] = ac.Atr[(r, col)];
                    }
                }
                if let Some(j) = self.apps[i].hinge {
                    for r in 0..6 {
                        A[6 * s + r + j * rb] = ac.Ate[r];
                    }
                }
            }
            // Y = G_b A~; w~ = P f - G_b (u + c) (kept in bf)
            let Y = &mut work.Y;
            Y.fill(0.0);
            for col in 0..m {
                for t in 0..rb {
                    let a = A[t + col * rb];
                    if a != 0.0 {
                        let gc = &g.G[t * rb..(t + 1) * rb];
                        let yc = &mut Y[col * rb..(col + 1) * rb];
                        for (y, x) in yc.iter_mut().zip(gc) {
                            *y += x * a;
                        }
                    }
                }
            }
            for s in 0..ns {
                let mut acc = work.bf[s];
                for t in 0..ns {
                    acc -= g.g(s, t) * (work.bu[t] + work.bc[t]);
                }
                work.bw[s] = acc;
            }
            // S -= A~^T Y, b -= A~^T w~
            for c in 0..m {
                for r in 0..m {
                    let mut acc = 0.0;
                    for t in 0..rb {
                        acc += A[t + r * rb] * Y[t + c * rb];
                    }
                    S[r + c * m] -= acc;
                }
                let mut acc = 0.0;
                for s in 0..ns {
                    for k in 0..6 {
                        acc += A[6 * s + k + c * rb] * work.bw[s][k];
                    }
                }
                b[c] -= acc;
            }
            if nc > 0 {
                // Z = K [Y_U | w~_U], K = (I + R~ G_UU)^{-1} R~
                let (Z, Lm) = (&mut work.Z, &mut work.L);
                for (c, &i) in fp.body_apps.iter().enumerate() {
                    let Rt = &work.apps[i].Rt;
                    for col in 0..=m {
                        let src = Vector6::from_fn(|k, _| {
                            if col < m {
                                Y[6 * (1 + c) + k + col * rb]
                            } else {
                                work.bw[1 + c][k]
                            }
                        });
                        let z = Rt * src;
                        for k in 0..6 {
                            Z[6 * c + k + col * nuu] = z[k];
                        }
                    }
                    // rows of R~_c G_{c, U}
                    for d in 0..nc {
                        let RG = Rt * g.g(1 + c, 1 + d);
                        for col in 0..6 {
                            for r in 0..6 {
                                let id = if c == d && r == col { 1.0 } else { 0.0 };
                                Lm[6 * c + r + (6 * d + col) * nuu] = id + RG[(r, col)];
                            }
                        }
                    }
                }
                if !lu_solve(Lm, nuu, Z, m + 1) {
                    return Err(Error::numerical(
                        "equations of motion",
                        "the body's modal mass matrix became singular",
                    ));
                }
                // S += Y_U^T K Y_U, b += Y_U^T K w~_U
                for c in 0..=m {
                    for r in 0..m {
                        let mut acc = 0.0;
                        for k in 0..nuu {
                            acc += Y[6 + k + r * rb] * Z[k + c * nuu];
                        }
                        if c < m {
                            S[r + c * m] += acc;
                        } else {
                            b[r] += acc;
                        }
                    }
                }
            }
        }
        // 3. rho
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
        let x6 = Vector6::from_column_slice(&b[0..6]);
        // the body's modes back: y_s = u_s + A~_s x_r (+ c_s + K(w~_U - Y_U x_r))
        if let Some(g) = &fp.body {
            let ns = g.slots;
            let rb = 6 * ns;
            let nuu = 6 * (ns - 1);
            let A = &work.A;
            let Z = &work.Z;
            for s in 0..ns {
                let mut y = work.bu[s] + work.bc[s];
                for k in 0..6 {
                    let mut acc = 0.0;
                    for c in 0..m {
                        acc += A[6 * s + k + c * rb] * b[c];
                    }
                    if s > 0 {
                        let kk = 6 * (s - 1) + k;
                        acc += Z[kk + m * nuu];
                        for c in 0..m {
                            acc -= Z[kk + c * nuu] * b[c];
                        }
                    }
                    y[k] += acc;
                }
                work.by[s] = y;
            }
            let r = g.start..g.start + g.len;
            back2(g.rows(0), &work.by[0], &f[r.clone()], &mut nudot[r.clone()]);
            for s in 1..ns {
                back_acc(g.rows(s), &work.by[s], &mut nudot[r.clone()]);
            }
        }
        // the appendages' modes: y_i = u_i + A_i x_r + X_i^T U_i x_b,
        // U_i x_b = P f - G_b y (its slot's rows)
        for (i, a) in self.apps.iter().enumerate() {
            let Some(gi) = &fp.own[i] else { continue };
            let c = &work.apps[i];
            let mut y = work.au[i] + c.q.GX.transpose() * x6;
            if let Some(j) = a.hinge {
                y += e_h(a) * b[j];
            }
            if let (Some(s), Some(g)) = (fp.slot[i], &fp.body) {
                let mut ux = work.bf[s];
                for t in 0..g.slots {
                    ux -= g.g(s, t) * work.by[t];
                }
                y += c.q.X.transpose() * ux;
            }
            let r = gi.start..gi.start + gi.len;
            back2(gi.rows(0), &y, &f[r.clone()], &mut nudot[r]);
        }
        nudot[..m].copy_from_slice(b);
        for &(j, acc) in driven {
            nudot[j] = acc;
        }
        Ok(())
    }
}
