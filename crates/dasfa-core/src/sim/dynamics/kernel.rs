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
//! 2. The body modes: `M~_bb = I + U^T R~ U` (`U` the `6 n_c` rows of the
//!    `n_c` appendages on the body: the 12 x 12 blocks `[[R_i, X_i], [X_i^T,
//!    0]]` of `Sigma` that tie an appendage's hinge to the node it hangs on
//!    become one 6 x 6 `R~_i` each) is inverted by two nested Woodbury
//!    steps. The *static* slots (appendages without a hinge DOF: their `R~_s`
//!    and `A~_s` never change) go first, once per workspace: `K_s = (I + R~_s
//!    G_ss)^{-1} R~_s` and the body's Gram with them eliminated, `H_0 = G_b -
//!    G_{.s} K_s G_{s.}`, with `A_c^T H_0 A_c` of the constant rows `A_c` of
//!    `A~`. Per evaluation only the *moving* slots (a hinge DOF) remain:
//!    `K_p = (I + R~_p H_0,pp)^{-1} R~_p` (`6 n_p` square; 6 x 6 for the one
//!    turning array of DASFA 2.0), `V = (H_0 A~)_p`, and
//!    `S = Q~_rr - A~^T H_0 A~ + V^T K_p V`. When `H_0,pp` is positive
//!    definite (the body's modes move each moving slot's node in all six
//!    directions; checked once per workspace), `E = H_0,pp^-1` gives
//!    `K_p = (R~_p^-1 + H_0,pp)^-1 = E - E N^-1 E` with `N = E + R~_p =
//!    L L^T`, and with `Y = E (H_0 A_c)_p + A~_p`, `W = L^-1 Y`:
//!    `S = Q~_rr - A_c^T H_0 A_c + (H_0 A_c)_p^T E (H_0 A_c)_p - W^T W`
//!    (the first three constant), one Cholesky factorisation of `N` and no
//!    LU, `V` or `Z`; the moving slots' parts of the right side and of the
//!    modes' back substitution follow the same way (`moving_spd`). With one
//!    moving slot (DASFA 2.0's turning array) `N` is 6 x 6 and its factor a
//!    fixed-size [`CholN`]: every loop of that part has a length known at
//!    compile time (unrolled, no bounds checks).
//! 3. `S x_r = rhs` (m x m, LDL^T on the lower triangle; the rigid body's
//!    6 x 6 alone, unrolled, when every hinge DOF is driven), then the modes back
//!    in reverse order: `x_b = f_b - W_b^T y_b`, `x_i = f_i - P_i^T y_i`.
//!
//! The blocks of an appendage with a hinge DOF are trigonometric polynomials
//! of degree 2 in its angle (`C(theta)` is of degree 1 and `C h` constant):
//! they are kept as the coefficients of `1, cos, sin, cos 2, sin 2` (exact
//! from five equispaced angles) and evaluated by five multiply-adds per
//! entry when the hinge turned.
//!
//! Cost per evaluation: two passes over `6 (1 + n_c)` body rows and 6 rows
//! per appendage (linear in the number of modes; the first reads the
//! projections column by column, the second row by row, so that both run
//! along the modes without reductions), 6 x 6 block algebra per
//! slot and per appendage whose hinge turned, and the solve of the
//! `6 n_p` square.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, Matrix3, Matrix6, Matrix6xX, Vector3, Vector6};

use super::la::{
    back2, back_acc, ldlt6_solve, ldlt_solve, lu_solve, project2, solve6, CholN, Cholesky,
    SpdFactor,
};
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
    /// The same column by column, slot by slot (slot `s`'s `len` columns at
    /// `s len ..`, each padded with zeros to 8 entries).
    Pc: Vec<[f64; 8]>,
    /// `G = P P^T` (`6 slots` square, column-major).
    G: Vec<f64>,
    /// `G` by 6 x 6 blocks, `(s, t)` at `s + slots t`.
    Gb: Vec<Matrix6<f64>>,
}

impl Group {
    fn rows(&self, s: usize) -> &[f64] {
        &self.Pr[6 * s * self.len..6 * (s + 1) * self.len]
    }
    /// Slot `s`'s projection column by column (padded to 8).
    fn cols(&self, s: usize) -> &[[f64; 8]] {
        &self.Pc[s * self.len..(s + 1) * self.len]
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
    /// Body slots of the appendages whose angle never changes (no hinge
    /// DOF): their part of the body's Woodbury is made once.
    stat: Vec<usize>,
    /// Body slots of the appendages with a hinge DOF.
    mov: Vec<usize>,
    /// Per appendage: its body slot, if it hangs on the body.
    slot: Vec<Option<usize>>,
    /// Per appendage: its own modes (one slot, `[L_i; H_i]`).
    own: Vec<Option<Group>>,
    /// Per appendage with a hinge DOF: its cached blocks' coefficients of
    /// `1, cos theta, sin theta, cos 2 theta, sin 2 theta`.
    trig: Vec<Option<Box<[AppCache; 5]>>>,
}

/// The sampling step of the trigonometric coefficients, rad (`2 pi / 5`).
const TRIG_ANGLE: f64 = 2.0 * std::f64::consts::PI / 5.0;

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

impl AppCache {
    fn zeros() -> AppCache {
        let z6 = Matrix6::zeros();
        AppCache {
            theta: f64::NAN,
            q: AppBlocks::zeros(),
            dq: AppBlocks::zeros(),
            SGS: z6,
            SGe: Vector6::zeros(),
            eGe: 0.0,
            Atr: z6,
            Ate: Vector6::zeros(),
            Rt: z6,
        }
    }

    /// `self += a o` (every block).
    fn axpy(&mut self, a: f64, o: &AppCache) {
        self.q.axpy(a, &o.q);
        self.dq.axpy(a, &o.dq);
        self.SGS += o.SGS * a;
        self.SGe += o.SGe * a;
        self.eGe += o.eGe * a;
        self.Atr += o.Atr * a;
        self.Ate += o.Ate * a;
        self.Rt += o.Rt * a;
    }

    /// `self = t_0 + sum_k w_k t_{k+1}` (every block).
    #[inline(always)]
    fn set_trig(&mut self, t: &[AppCache; 5], w: &[f64; 4]) {
        self.q = trig_blocks(t, w, |c| &c.q);
        self.dq = trig_blocks(t, w, |c| &c.dq);
        self.SGS = trig(t, w, |c| &c.SGS);
        self.SGe = trig(t, w, |c| &c.SGe);
        self.eGe = t[0].eGe + w.iter().zip(&t[1..]).map(|(wk, c)| wk * c.eGe).sum::<f64>();
        self.Atr = trig(t, w, |c| &c.Atr);
        self.Ate = trig(t, w, |c| &c.Ate);
        self.Rt = trig(t, w, |c| &c.Rt);
    }
}

/// `m(t_0) + sum_k w_k m(t_{k+1})`: a block of a trigonometric polynomial
/// from its coefficients `t` and the weights `w` (`cos, sin, cos 2, sin 2`).
#[inline(always)]
fn trig<T>(t: &[AppCache; 5], w: &[f64; 4], m: impl Fn(&AppCache) -> &T) -> T
where
    T: Copy + std::ops::AddAssign + std::ops::Mul<f64, Output = T>,
{
    let mut x = *m(&t[0]);
    for (k, wk) in w.iter().enumerate() {
        x += *m(&t[k + 1]) * *wk;
    }
    x
}

/// [`trig`] on every block of the [`AppBlocks`] that `b` picks.
#[inline(always)]
fn trig_blocks(t: &[AppCache; 5], w: &[f64; 4], b: impl Fn(&AppCache) -> &AppBlocks) -> AppBlocks {
    AppBlocks {
        GRG: trig(t, w, |c| &b(c).GRG),
        GR: trig(t, w, |c| &b(c).GR),
        GR_e: trig(t, w, |c| &b(c).GR_e),
        R: trig(t, w, |c| &b(c).R),
        RT_e: trig(t, w, |c| &b(c).RT_e),
        GX: trig(t, w, |c| &b(c).GX),
        X: trig(t, w, |c| &b(c).X),
    }
}

/// Work buffers for [`Dynamics::accelerations`], made once by
/// [`Dynamics::workspace`] so that an evaluation allocates nothing.
#[derive(Debug, Clone)]
pub struct Workspace {
    apps: Vec<AppCache>,
    /// Per body slot: `xi`, `P f`, `u` (modal force corrections), `c`, `y`.
    bx: Vec<Vector6<f64>>,
    bf: Vec<Vector6<f64>>,
    bu: Vec<Vector6<f64>>,
    bc: Vec<Vector6<f64>>,
    by: Vec<Vector6<f64>>,
    /// Per appendage: `xi`, `P f`, `u` of its own modes.
    ax: Vec<Vector6<f64>>,
    af: Vec<Vector6<f64>>,
    au: Vec<Vector6<f64>>,
    /// `Q_rr` and `S` of the parts whose angles never change (the core, the
    /// body, the appendages without a hinge DOF), made at the first
    /// evaluation with the static slots' part below (`st_ready`).
    Qrr0: Vec<f64>,
    S0: Vec<f64>,
    /// The static slots' part (made at the first evaluation, `st_ready`):
    /// `K_s = (I + R~_s G_ss)^-1 R~_s` (`6 n_s` square), `G_{.s} K_s`
    /// (`6 slots x 6 n_s`), `H_0 = G_b - G_{.s} K_s G_{s.}` (the body's Gram
    /// with the static slots eliminated), `H_0 A_c` (`6 slots x 6`, `A_c`
    /// the constant rows of `A~`: `P_0` and the static slots) and
    /// `A_c^T H_0 A_c`; flat (column-major) while they are made, then by
    /// 6 x 6 blocks (`Ksb` `(a, b)` at `a + n_s b`, `GKb` `(s, a)` at
    /// `s + slots a`, `H0b` `(s, t)` at `s + slots t`, `HAb` per slot).
    st_ready: bool,
    Ks: Vec<f64>,
    GK: Vec<f64>,
    H0: Vec<f64>,
    HA: Vec<f64>,
    Ksb: Vec<Matrix6<f64>>,
    GKb: Vec<Matrix6<f64>>,
    H0b: Vec<Matrix6<f64>>,
    HAb: Vec<Matrix6<f64>>,
    C0: Matrix6<f64>,
    /// Per evaluation, per slot: `phi = T_s(P f) - H_0 (u + c)`; in the
    /// general form of the moving slots' elimination (`spd` off), per moving
    /// slot `c` and column `j` of `rho` (at `c + n_p j`): the rows `A_p` of
    /// `A~` and `V = (H_0 A~)_p`, and `Z = K_p [V | phi_p]` (column `m`:
    /// `phi_p`) with `K_p = (I + R~_p H_0,pp)^-1 R~_p` (`L` its matrix,
    /// `Kp` flat, `Kpb` by blocks).
    phi: Vec<Vector6<f64>>,
    Ap: Vec<Vector6<f64>>,
    V: Vec<Vector6<f64>>,
    Z: Vec<Vector6<f64>>,
    L: Vec<f64>,
    Kp: Vec<f64>,
    Kpb: Vec<Matrix6<f64>>,
    /// The moving slots' part in its positive definite form, and the
    /// Cholesky factor of its `N` (`chol6` for one moving slot, `chol` for
    /// more: a fixed-size 12 x 12 factor for two took fewer instructions but
    /// more time, `slew_bench --modes` 4.2 against 3.8 us at 20 modes).
    spd: Spd,
    chol: Cholesky,
    chol6: CholN<6>,
    Qrr: Vec<f64>,
    S: Vec<f64>,
    b: Vec<f64>,
    inv_diag: Vec<f64>,
}

/// The moving slots' part of the body's elimination when `H_0,pp` is
/// positive definite (`on`, decided with the static part): `E = H_0,pp^-1`
/// and `E (H_0 A_c)_p` (made once; `6 n_p` square and `6 n_p x 6`,
/// column-major; `YE` as `W`), and per evaluation `N = E + R~_p` (its
/// Cholesky factor `L` in the workspace), `W = L^-1 Y` with `Y = E (H_0 A_c)_p + A_p`
/// (`6 n_p` rows of `m` stored by `nl` blocks of four columns, `4 nl >= m`,
/// as [`at`] reads them: the substitution and `W^T W` run on the lanes of
/// a block, whose `6 n_p` rows have a length known where it is fixed),
/// and vectors of `6 n_p`: `psi = E phi_p`, `t = L^-1 psi`, `q` (work).
/// Then `K_p = E - E N^-1 E`, and the moving slots add `-W^T W` to `S`
/// (`(H_0 A_c)_p^T E (H_0 A_c)_p` is in `S0`).
#[derive(Debug, Clone)]
struct Spd {
    on: bool,
    nl: usize,
    E: Vec<f64>,
    YE: Vec<Lane>,
    N: Vec<f64>,
    W: Vec<Lane>,
    psi: Vec<f64>,
    t: Vec<f64>,
    q: Vec<f64>,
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
    let mut Pc = Vec::with_capacity(Ps.len() * len);
    for P in Ps {
        Pc.extend((0..len).map(|c| {
            let mut col = [0.0; 8];
            col[..6].copy_from_slice(P.column(c).as_slice());
            col
        }));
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
        Pc,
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
                    if a.hinge.is_some() {
                        fp.mov.push(Ps.len());
                    } else {
                        fp.stat.push(Ps.len());
                    }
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
        // the blocks of a hinge DOF's appendage as trigonometric polynomials
        // of degree 2 (`C` is of degree 1, `C h` constant, every block at
        // most quadratic in `C`): exact from five equispaced angles
        fp.trig = (0..self.apps.len())
            .map(|i| {
                self.apps[i].hinge?;
                let own = fp.own[i].as_ref();
                let samples: Vec<AppCache> = (0..5)
                    .map(|k| {
                        let mut c = AppCache::zeros();
                        self.blocks_at(i, TRIG_ANGLE * k as f64, own, &mut c);
                        c
                    })
                    .collect();
                let mut t: [AppCache; 5] = std::array::from_fn(|_| AppCache::zeros());
                for (k, c) in samples.iter().enumerate() {
                    let th = TRIG_ANGLE * k as f64;
                    let w = [
                        0.2,
                        0.4 * th.cos(),
                        0.4 * th.sin(),
                        0.4 * (2.0 * th).cos(),
                        0.4 * (2.0 * th).sin(),
                    ];
                    for (tj, wj) in t.iter_mut().zip(w) {
                        tj.axpy(wj, c);
                    }
                }
                Some(Box::new(t))
            })
            .collect();
        fp
    }

    /// Work buffers for [`Dynamics::accelerations`].
    pub fn workspace(&self) -> Workspace {
        let fp = &self.fast;
        let ns = fp.body.as_ref().map_or(0, |g| g.slots);
        let rb = 6 * ns;
        let (ds, dp) = (6 * fp.stat.len(), 6 * fp.mov.len());
        let m = self.m;
        // blocks of four columns of m (the moving slots' W)
        let nl = m.div_ceil(4);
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
            bu: vec![Vector6::zeros(); ns],
            bc: vec![Vector6::zeros(); ns],
            by: vec![Vector6::zeros(); ns],
            ax: vec![Vector6::zeros(); na],
            af: vec![Vector6::zeros(); na],
            au: vec![Vector6::zeros(); na],
            st_ready: false,
            Qrr0: vec![0.0; m * m],
            S0: vec![0.0; m * m],
            Ks: vec![0.0; ds * ds],
            GK: vec![0.0; rb * ds],
            H0: vec![0.0; rb * rb],
            HA: vec![0.0; rb * 6],
            Ksb: vec![z6; (ds / 6) * (ds / 6)],
            GKb: vec![z6; ns * (ds / 6)],
            H0b: vec![z6; ns * ns],
            HAb: vec![z6; ns],
            C0: z6,
            phi: vec![Vector6::zeros(); ns],
            Ap: vec![Vector6::zeros(); (dp / 6) * m],
            V: vec![Vector6::zeros(); (dp / 6) * m],
            Z: vec![Vector6::zeros(); (dp / 6) * (m + 1)],
            L: vec![0.0; dp.max(ds) * dp.max(ds)],
            Kp: vec![0.0; dp * dp],
            Kpb: vec![z6; (dp / 6) * (dp / 6)],
            spd: Spd {
                on: false,
                nl,
                E: vec![0.0; dp * dp],
                YE: vec![[0.0; 4]; dp * nl],
                N: vec![0.0; dp * dp],
                W: vec![[0.0; 4]; dp * nl],
                psi: vec![0.0; dp],
                t: vec![0.0; dp],
                q: vec![0.0; dp],
            },
            chol: Cholesky::default(),
            chol6: CholN::default(),
            Qrr: vec![0.0; m * m],
            S: vec![0.0; m * m],
            b: vec![0.0; m],
            inv_diag: vec![0.0; m],
        }
    }

    /// The cached blocks of appendage `i` at angle `th` from their
    /// definitions (`own`: its modes' group).
    #[inline(always)]
    fn blocks_at(&self, i: usize, th: f64, own: Option<&Group>, c: &mut AppCache) {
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
        match own {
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

    /// Refresh the cached blocks of appendage `i` at angle `th`: from its
    /// trigonometric coefficients when its hinge is a DOF, else from the
    /// definitions.
    #[inline(always)]
    fn refresh(&self, i: usize, th: f64, c: &mut AppCache) {
        match &self.fast.trig[i] {
            Some(t) => {
                let (sn, cs) = th.sin_cos();
                let w = [cs, sn, cs * cs - sn * sn, 2.0 * sn * cs];
                c.set_trig(t, &w);
                c.theta = th;
            }
            None => self.blocks_at(i, th, self.fast.own[i].as_ref(), c),
        }
    }

    /// The static slots' part of the body's elimination ([`Workspace`]'s
    /// `Ks`, `GK`, `H0`, `HA`, `C0`), from their appendages' cached blocks
    /// (made once: their angles never change).
    #[inline(always)]
    fn static_body(&self, g: &Group, work: &mut Workspace) -> Result<()> {
        let fp = &self.fast;
        let rb = 6 * g.slots;
        let ds = 6 * fp.stat.len();
        let srow = |k: usize| 6 * fp.stat[k / 6] + k % 6;
        let G = &g.G;
        let (Lm, Ks) = (&mut work.L, &mut work.Ks);
        Ks.fill(0.0);
        woodbury_system(
            &fp.stat,
            |s| &work.apps[fp.body_apps[s - 1]].Rt,
            |s, t| g.g(s, t),
            Lm,
            Ks,
        );
        if ds > 0 && !lu_solve(Lm, ds, Ks, ds) {
            return Err(Error::numerical(
                "equations of motion",
                "the body's modal mass matrix is singular",
            ));
        }
        // G_{.s} K_s
        let GK = &mut work.GK;
        for c in 0..ds {
            for r in 0..rb {
                let mut acc = 0.0;
                for k in 0..ds {
                    acc += G[r + srow(k) * rb] * Ks[k + c * ds];
                }
                GK[r + c * rb] = acc;
            }
        }
        // H_0 = G - G_{.s} K_s G_{s.} (symmetric: K_s = (R~_s^-1 + G_ss)^-1)
        let H0 = &mut work.H0;
        for c in 0..rb {
            for r in 0..rb {
                let mut acc = G[r + c * rb];
                for k in 0..ds {
                    acc -= GK[r + k * rb] * G[srow(k) + c * rb];
                }
                H0[r + c * rb] = acc;
            }
        }
        for c in 0..rb {
            for r in 0..c {
                let x = 0.5 * (H0[r + c * rb] + H0[c + r * rb]);
                H0[r + c * rb] = x;
                H0[c + r * rb] = x;
            }
        }
        // H_0 A_c, A_c^T H_0 A_c (A_c: I on slot 0, A~_s on the static slots)
        let HA = &mut work.HA;
        for j in 0..6 {
            for r in 0..rb {
                let mut acc = H0[r + j * rb];
                for &s in &fp.stat {
                    let Atr = &work.apps[fp.body_apps[s - 1]].Atr;
                    for k in 0..6 {
                        acc += H0[r + (6 * s + k) * rb] * Atr[(k, j)];
                    }
                }
                HA[r + j * rb] = acc;
            }
        }
        let mut C0 = Matrix6::from_fn(|i, j| HA[i + j * rb]);
        for &s in &fp.stat {
            let Atr = &work.apps[fp.body_apps[s - 1]].Atr;
            let Hs = Matrix6::from_fn(|k, j| HA[6 * s + k + j * rb]);
            C0 += Atr.transpose() * Hs;
        }
        work.C0 = (C0 + C0.transpose()) * 0.5;
        let (ns, na) = (g.slots, fp.stat.len());
        let blk = |M: &[f64], ld: usize, r0: usize, c0: usize| {
            Matrix6::from_fn(|i, j| M[r0 + i + (c0 + j) * ld])
        };
        for a in 0..na {
            for d in 0..na {
                work.Ksb[a + na * d] = blk(&work.Ks, ds, 6 * a, 6 * d);
            }
            for s in 0..ns {
                work.GKb[s + ns * a] = blk(&work.GK, rb, 6 * s, 6 * a);
            }
        }
        for s in 0..ns {
            for t in 0..ns {
                work.H0b[s + ns * t] = blk(&work.H0, rb, 6 * s, 6 * t);
            }
            work.HAb[s] = blk(&work.HA, rb, 6 * s, 0);
        }
        Ok(())
    }

    /// The constant part of the moving slots' elimination in its positive
    /// definite form (made once, after [`Dynamics::static_body`]): when
    /// `H_0,pp` is positive definite, `E = H_0,pp^-1`, `E (H_0 A_c)_p`, and
    /// `(H_0 A_c)_p^T E (H_0 A_c)_p` added to `S0`; else `spd` stays false
    /// and every evaluation takes the general form (`K_p` by an LU).
    fn moving_inverse(&self, g: &Group, work: &mut Workspace) {
        let fp = &self.fast;
        let (ns, np) = (g.slots, fp.mov.len());
        let dp = 6 * np;
        work.spd.on = false;
        if np == 0 {
            return;
        }
        // H_0,pp, and its Cholesky factor (positive definite when the body's
        // modes move each moving slot's node in all six directions)
        let H = &mut work.spd.N;
        for (c, &s) in fp.mov.iter().enumerate() {
            for (d, &t) in fp.mov.iter().enumerate() {
                let B = &work.H0b[s + ns * t];
                for col in 0..6 {
                    for r in 0..6 {
                        H[6 * c + r + (6 * d + col) * dp] = B[(r, col)];
                    }
                }
            }
        }
        let big = (0..dp).fold(0.0f64, |a, i| a.max(H[i + i * dp]));
        let mut ch = Cholesky::default();
        if !ch.factor(H, dp) || ch.min_pivot().powi(2) <= 1e-8 * big {
            return;
        }
        // E = H^-1 (symmetric)
        let E = &mut work.spd.E;
        ch.inverse(E, dp, &mut vec![0.0; dp * dp]);
        // E HA_p, and HA_p^T E HA_p into S0
        let ha = |r: usize, col: usize| work.HAb[fp.mov[r / 6]][(r % 6, col)];
        for col in 0..6 {
            for r in 0..dp {
                *at_mut(&mut work.spd.YE, dp, r, col) =
                    (0..dp).map(|k| E[r + k * dp] * ha(k, col)).sum();
            }
        }
        let m = self.m;
        let mut SE = Matrix6::zeros();
        for col in 0..6 {
            for r in 0..6 {
                SE[(r, col)] = (0..dp)
                    .map(|k| ha(k, r) * at(&work.spd.YE, dp, k, col))
                    .sum();
            }
        }
        add_top6(&mut work.S0, m, &((SE + SE.transpose()) * 0.5), 1.0);
        work.spd.on = true;
    }

    /// The moving slots' part of `S` and `b` in the positive definite form:
    /// `N = E + R~_p = L L^T`, `W = L^-1 Y`, `S -= W^T W`; `psi = E phi_p`,
    /// `t = L^-1 psi`, `b += (H_0 A_c)_p^T psi - W^T t` (`HAb`, `phi`: the
    /// workspace's), `chol` the factor of `N`: [`CholN`] for one moving
    /// slot (every loop then has fixed bounds), [`Cholesky`] for any number.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn moving_spd<C: SpdFactor>(
        &self,
        sp: &mut Spd,
        chol: &mut C,
        apps: &[AppCache],
        phi: &[Vector6<f64>],
        HAb: &[Matrix6<f64>],
        driven: &[(usize, f64)],
        S: &mut [f64],
        b: &mut [f64],
    ) -> Result<()> {
        let fp = &self.fast;
        let m = self.m;
        let dp = C::size(6 * fp.mov.len());
        let (nl, mov) = (sp.nl, &fp.mov[..dp / 6]);
        let E = &sp.E[..dp * dp];
        let (N, W) = (&mut sp.N[..dp * dp], &mut sp.W[..dp * nl]);
        N.copy_from_slice(E);
        W.copy_from_slice(&sp.YE[..dp * nl]);
        for (c, &s) in mov.iter().enumerate() {
            let i = fp.body_apps[s - 1];
            let ac = &apps[i];
            for col in 0..6 {
                let Nc = &mut N[(6 * c + col) * dp + 6 * c..][..6];
                let Wc = &mut W[(col / 4) * dp + 6 * c..][..6];
                for r in 0..6 {
                    Nc[r] += ac.Rt[(r, col)];
                    Wc[r][col % 4] += ac.Atr[(r, col)];
                }
            }
            if let Some(j) = self.apps[i].hinge {
                let Wj = &mut W[(j / 4) * dp + 6 * c..][..6];
                for (w, a) in Wj.iter_mut().zip(ac.Ate.iter()) {
                    w[j % 4] = *a;
                }
            }
        }
        if !chol.factor(N, dp) {
            return Err(Error::numerical(
                "equations of motion",
                "the body's modal mass matrix became singular",
            ));
        }
        chol.forward_rows(W, dp, nl);
        // S -= W^T W by columns, four rows at a time from the diagonal's
        // (the LDL^T reads the lower triangle; the driven hinges' columns
        // are replaced later)
        for col in 0..m {
            if driven.iter().any(|&(j, _)| j == col) {
                continue;
            }
            let (wc, cl) = (&W[(col / 4) * dp..][..dp], col % 4);
            let rows = S[col * m..(col + 1) * m].chunks_mut(4).enumerate();
            for (l, out) in rows.skip(col / 4) {
                let wl = &W[l * dp..][..dp];
                let mut acc = [0.0; 4];
                for (u, w) in wc.iter().zip(wl) {
                    for (a, x) in acc.iter_mut().zip(w) {
                        *a += u[cl] * x;
                    }
                }
                for (x, a) in out.iter_mut().zip(acc) {
                    *x -= a;
                }
            }
        }
        let (psi, t) = (&mut sp.psi[..dp], &mut sp.t[..dp]);
        for (c, &s) in mov.iter().enumerate() {
            t[6 * c..6 * c + 6].copy_from_slice(phi[s].as_slice());
        }
        for (r, p) in psi.iter_mut().enumerate() {
            *p = t.iter().enumerate().map(|(k, tk)| E[r + k * dp] * tk).sum();
        }
        t.copy_from_slice(psi);
        chol.forward(t);
        // b -= W^T t, four rows at a time
        for (l, out) in b.chunks_mut(4).enumerate() {
            let mut acc = [0.0; 4];
            for (tk, w) in t.iter().zip(&W[l * dp..][..dp]) {
                for (a, x) in acc.iter_mut().zip(w) {
                    *a += tk * x;
                }
            }
            for (x, a) in out.iter_mut().zip(acc) {
                *x -= a;
            }
        }
        for (c, &s) in mov.iter().enumerate() {
            let hp = HAb[s].tr_mul(&Vector6::from_column_slice(&psi[6 * c..6 * c + 6]));
            for k in 0..6 {
                b[k] += hp[k];
            }
        }
        Ok(())
    }

    /// The moving slots' `y` in the positive definite form, added to `by`:
    /// `y_p = E (phi_p - (H_0 A_c)_p x_6 - L^-T (t - W x))` (`chol` as in
    /// [`Dynamics::moving_spd`]).
    #[inline(always)]
    fn moving_spd_back<C: SpdFactor>(
        &self,
        sp: &mut Spd,
        chol: &C,
        phi: &[Vector6<f64>],
        HAb: &[Matrix6<f64>],
        x: &[f64],
        by: &mut [Vector6<f64>],
    ) {
        let fp = &self.fast;
        let dp = C::size(6 * fp.mov.len());
        let (nl, mov) = (sp.nl, &fp.mov[..dp / 6]);
        let (E, W, t) = (&sp.E[..dp * dp], &sp.W[..dp * nl], &sp.t[..dp]);
        let x6 = Vector6::from_column_slice(&x[..6]);
        let q = &mut sp.q[..dp];
        // q = t - W x, by blocks of four columns
        q.copy_from_slice(t);
        for (l, xs) in x.chunks(4).enumerate() {
            let mut xl = [0.0; 4];
            xl[..xs.len()].copy_from_slice(xs);
            for (qk, w) in q.iter_mut().zip(&W[l * dp..][..dp]) {
                *qk -= (w[0] * xl[0] + w[1] * xl[1]) + (w[2] * xl[2] + w[3] * xl[3]);
            }
        }
        chol.backward(q);
        for (c, &s) in mov.iter().enumerate() {
            let r = phi[s] - HAb[s] * x6;
            for k in 0..6 {
                q[6 * c + k] = r[k] - q[6 * c + k];
            }
        }
        for (c, &s) in mov.iter().enumerate() {
            let mut y = Vector6::zeros();
            for k in 0..6 {
                let r = 6 * c + k;
                y[k] = (0..dp).map(|l| E[r + l * dp] * q[l]).sum();
            }
            by[s] += y;
        }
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
        if !work.st_ready {
            // the part of Q_rr and S = Q_rr - sum_i A_i^T G_i A_i of the
            // core, the body and the appendages without a hinge DOF (their
            // angles never change), and the static slots of the body
            let (Q0, S0) = (&mut work.Qrr0, &mut work.S0);
            Q0.fill(0.0);
            add_top6(Q0, m, &self.R0, 1.0);
            for (i, a) in self.apps.iter().enumerate() {
                if a.hinge.is_none() {
                    add_top6(Q0, m, &work.apps[i].q.GRG, 1.0);
                }
            }
            S0.copy_from_slice(Q0);
            for (i, a) in self.apps.iter().enumerate() {
                if a.hinge.is_none() && fp.own[i].is_some() {
                    add_top6(S0, m, &work.apps[i].SGS, -1.0);
                }
            }
            if let Some(g) = &fp.body {
                self.static_body(g, work)?;
                add_top6(&mut work.S0, m, &work.C0, -1.0);
                self.moving_inverse(g, work);
            }
            work.st_ready = true;
        }
        // the moving slots that the general form of their elimination takes
        // (none when the positive definite one does)
        let general_mov: &[usize] = if work.spd.on { &[] } else { &fp.mov };
        // Q_rr, and S = Q_rr - sum_i A_i^T G_i A_i: the hinge DOFs' terms
        let (Qrr, S) = (&mut work.Qrr, &mut work.S);
        Qrr.copy_from_slice(&work.Qrr0);
        S.copy_from_slice(&work.S0);
        for (i, a) in self.apps.iter().enumerate() {
            let Some(j) = a.hinge else { continue };
            let c = &work.apps[i];
            add_top6(Qrr, m, &c.q.GRG, 1.0);
            add_hinge(Qrr, m, j, &c.q.GR_e, a.hJh, 1.0);
            add_top6(S, m, &c.q.GRG, 1.0);
            add_hinge(S, m, j, &c.q.GR_e, a.hJh, 1.0);
            if fp.own[i].is_some() {
                add_top6(S, m, &c.SGS, -1.0);
                add_hinge(S, m, j, &c.SGe, c.eGe, -1.0);
            }
        }
        // first pass over the modes: xi_s = P_s nu, P_s f per slot
        if let Some(g) = &fp.body {
            let r = g.start..g.start + g.len;
            for s in 0..g.slots {
                let (x, w) = project2(g.cols(s), &nu[r.clone()], &f[r.clone()]);
                work.bx[s] = x;
                work.bf[s] = w;
                work.bu[s] = Vector6::zeros();
                work.bc[s] = Vector6::zeros();
            }
        }
        for (i, g) in fp.own.iter().enumerate() {
            if let Some(g) = g {
                let r = g.start..g.start + g.len;
                let (x, w) = project2(g.cols(0), &nu[r.clone()], &f[r]);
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
        // 2. the body's modes: the static slots' elimination is kept (H_0,
        //    made once), the moving slots' goes by Woodbury through the
        //    `6 n_p` square K_p
        let S = &mut work.S;
        if let Some(g) = &fp.body {
            let ns = g.slots;
            let np = fp.mov.len();
            let H0b = &work.H0b;
            // u + c (kept in bc); phi = T_s(P f) - H_0 (u + c), T_s(v) = v - G_{.s} K_s v_s
            for s in 0..ns {
                work.bc[s] += work.bu[s];
            }
            for s in 0..ns {
                let mut acc = work.bf[s];
                for (a, &t) in fp.stat.iter().enumerate() {
                    acc -= work.GKb[s + ns * a] * work.bf[t];
                }
                for t in 0..ns {
                    acc -= H0b[s + ns * t] * work.bc[t];
                }
                work.phi[s] = acc;
            }
            // b -= A~^T phi; S -= A_c^T H_0 A_c
            let phi = &work.phi;
            let mut b6 = phi[0];
            // (the moving slots' part cancels in the positive definite form)
            for &s in fp.stat.iter().chain(general_mov) {
                let i = fp.body_apps[s - 1];
                let ac = &work.apps[i];
                b6 += ac.Atr.tr_mul(&phi[s]);
                if let Some(j) = self.apps[i].hinge {
                    b[j] -= ac.Ate.dot(&phi[s]);
                }
            }
            for k in 0..6 {
                b[k] -= b6[k];
            }
            if np > 0 && work.spd.on {
                let (sp, apps, phi, HAb) = (&mut work.spd, &work.apps, &work.phi, &work.HAb);
                if np == 1 {
                    self.moving_spd(sp, &mut work.chol6, apps, phi, HAb, driven, S, b)?;
                } else {
                    self.moving_spd(sp, &mut work.chol, apps, phi, HAb, driven, S, b)?;
                }
            } else if np > 0 {
                let (Ap, V, Z) = (&mut work.Ap, &mut work.V, &mut work.Z);
                let HAb = &work.HAb;
                // A_p: the moving slots' rows of A~, by columns of rho
                Ap.fill(Vector6::zeros());
                for (c, &s) in fp.mov.iter().enumerate() {
                    let i = fp.body_apps[s - 1];
                    let ac = &work.apps[i];
                    for col in 0..6 {
                        Ap[c + np * col] = ac.Atr.column(col).into_owned();
                    }
                    if let Some(j) = self.apps[i].hinge {
                        Ap[c + np * j] = ac.Ate;
                    }
                }
                // V_c = (H_0 A_c)_c + sum_d H_0,cd A_p,d
                for col in 0..m {
                    for (c, &s) in fp.mov.iter().enumerate() {
                        let mut v = if col < 6 {
                            HAb[s].column(col).into_owned()
                        } else {
                            Vector6::zeros()
                        };
                        for (d, &t) in fp.mov.iter().enumerate() {
                            v += H0b[s + ns * t] * Ap[d + np * col];
                        }
                        V[c + np * col] = v;
                    }
                }
                // K_p = (I + R~_p H_0,pp)^-1 R~_p
                if np == 1 {
                    let s = fp.mov[0];
                    let Rt = &work.apps[fp.body_apps[s - 1]].Rt;
                    let Lp = Matrix6::identity() + Rt * H0b[s + ns * s];
                    work.Kpb[0] = solve6(&Lp, Rt).ok_or_else(|| {
                        Error::numerical(
                            "equations of motion",
                            "the body's modal mass matrix became singular",
                        )
                    })?;
                } else {
                    let dp = 6 * np;
                    let (Lm, Kp) = (&mut work.L, &mut work.Kp);
                    Kp.fill(0.0);
                    woodbury_system(
                        &fp.mov,
                        |s| &work.apps[fp.body_apps[s - 1]].Rt,
                        |s, t| &H0b[s + ns * t],
                        Lm,
                        Kp,
                    );
                    if !lu_solve(Lm, dp, Kp, dp) {
                        return Err(Error::numerical(
                            "equations of motion",
                            "the body's modal mass matrix became singular",
                        ));
                    }
                    for c in 0..np {
                        for d in 0..np {
                            work.Kpb[c + np * d] =
                                Matrix6::from_fn(|i, j| Kp[6 * c + i + (6 * d + j) * dp]);
                        }
                    }
                }
                // Z = K_p [V | phi_p]
                let Kpb = &work.Kpb;
                for col in 0..=m {
                    for c in 0..np {
                        let mut z = Vector6::zeros();
                        for (d, &t) in fp.mov.iter().enumerate() {
                            let src = if col < m { &V[d + np * col] } else { &phi[t] };
                            z += Kpb[c + np * d] * src;
                        }
                        Z[c + np * col] = z;
                    }
                }
                // S -= A_p^T V + (H_0 A_c)_p^T A_p - V^T K_p V (the rest of
                // A~^T H_0 A~, and the moving slots' Woodbury term; the lower
                // triangle, which is all the LDL^T reads), b += V^T K_p phi_p
                for col in 0..=m {
                    for r in (if col == m { 0 } else { col })..m {
                        let mut acc = 0.0;
                        for c in 0..np {
                            acc += V[c + np * r].dot(&Z[c + np * col]);
                        }
                        if col == m {
                            b[r] += acc;
                            continue;
                        }
                        for (c, &s) in fp.mov.iter().enumerate() {
                            acc -= Ap[c + np * r].dot(&V[c + np * col]);
                            if r < 6 {
                                acc -= HAb[s].column(r).dot(&Ap[c + np * col]);
                            }
                        }
                        S[r + col * m] += acc;
                    }
                }
            }
        }
        // 3. rho (the driven hinges' x zero here: their accelerations are
        // set at the end); when every hinge DOF is driven, the rigid body's
        // 6 x 6 alone
        let rigid_only = m == 6 + driven.len()
            && driven
                .iter()
                .enumerate()
                .all(|(k, &(j, _))| j >= 6 && driven[..k].iter().all(|&(i, _)| i != j));
        for &(j, _) in driven {
            b[j] = 0.0;
            if rigid_only {
                continue;
            }
            for r in 0..m {
                S[r + j * m] = 0.0;
                S[j + r * m] = 0.0;
            }
            S[j + j * m] = 1.0;
        }
        let solved = if rigid_only {
            ldlt6_solve(S, m, b)
        } else {
            ldlt_solve(S, b, &mut work.inv_diag, m)
        };
        if !solved {
            return Err(Error::numerical(
                "equations of motion",
                "the mass matrix became singular",
            ));
        }
        let x6 = Vector6::from_column_slice(&b[0..6]);
        // the body's modes back: x_b = f_b - W_b^T y, y = q + E_s K_s (P f -
        // G_b q)_s, q = u + c + A~ x_r + E_p K_p (phi_p - V x_r)
        if let Some(g) = &fp.body {
            let ns = g.slots;
            let np = fp.mov.len();
            let nst = fp.stat.len();
            let Z = &work.Z;
            for s in 0..ns {
                work.by[s] = work.bc[s];
            }
            work.by[0] += x6;
            for &s in &fp.stat {
                work.by[s] += work.apps[fp.body_apps[s - 1]].Atr * x6;
            }
            if work.spd.on {
                let (sp, phi, HAb, by) = (&mut work.spd, &work.phi, &work.HAb, &mut work.by);
                if np == 1 {
                    self.moving_spd_back(sp, &work.chol6, phi, HAb, b, by);
                } else {
                    self.moving_spd_back(sp, &work.chol, phi, HAb, b, by);
                }
            }
            for (c, &s) in general_mov.iter().enumerate() {
                let i = fp.body_apps[s - 1];
                let ac = &work.apps[i];
                let mut y = ac.Atr * x6 + Z[c + np * m];
                if let Some(j) = self.apps[i].hinge {
                    y += ac.Ate * b[j];
                }
                for (col, x) in b.iter().enumerate() {
                    y -= Z[c + np * col] * *x;
                }
                work.by[s] += y;
            }
            if nst > 0 {
                // e = (P f - G_b q)_s (in phi), y_s += K_s e
                for (a, &t) in fp.stat.iter().enumerate() {
                    let mut e = work.bf[t];
                    for u in 0..ns {
                        e -= g.g(t, u) * work.by[u];
                    }
                    work.phi[a] = e;
                }
                for (a, &t) in fp.stat.iter().enumerate() {
                    let mut d = Vector6::zeros();
                    for l in 0..nst {
                        d += work.Ksb[a + nst * l] * work.phi[l];
                    }
                    work.by[t] += d;
                }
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

/// Four columns of a row (the moving slots' `W` and `YE`, by blocks of
/// four columns: [`at`]).
type Lane = [f64; 4];

/// Entry `(k, col)` of `n` rows stored by blocks of four columns (block
/// `l`, columns `4 l .. 4 l + 4`: the `n` rows' lanes at `l n ..`).
#[inline(always)]
fn at(x: &[Lane], n: usize, k: usize, col: usize) -> f64 {
    x[(col / 4) * n + k][col % 4]
}

/// [`at`], to write.
#[inline(always)]
fn at_mut(x: &mut [Lane], n: usize, k: usize, col: usize) -> &mut f64 {
    &mut x[(col / 4) * n + k][col % 4]
}

/// The system `(I + R~ B) K = R~` of a Woodbury elimination over the body
/// slots `slots` (`R~ = blockdiag(rt(s))`, `B` of 6 x 6 blocks `blk(s, t)`),
/// column-major and `6 slots.len()` square, into `l` and `k` (`k` zero on
/// entry), for `lu_solve`.
#[inline(always)]
fn woodbury_system<'a>(
    slots: &[usize],
    rt: impl Fn(usize) -> &'a Matrix6<f64>,
    blk: impl Fn(usize, usize) -> &'a Matrix6<f64>,
    l: &mut [f64],
    k: &mut [f64],
) {
    let n = 6 * slots.len();
    for (a, &s) in slots.iter().enumerate() {
        let Rt = rt(s);
        for (d, &t) in slots.iter().enumerate() {
            let RB = Rt * blk(s, t);
            for col in 0..6 {
                for r in 0..6 {
                    let id = if a == d && r == col { 1.0 } else { 0.0 };
                    l[6 * a + r + (6 * d + col) * n] = id + RB[(r, col)];
                }
            }
        }
        for col in 0..6 {
            for r in 0..6 {
                k[6 * a + r + (6 * a + col) * n] = Rt[(r, col)];
            }
        }
    }
}
