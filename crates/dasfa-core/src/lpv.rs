//! LPV model sets: the linear models over a hinge-angle grid in one state
//! basis (docs/lpv.md).
//!
//! **Full order.** The hybrid coordinates `q = [phi, (x), theta_free, eta]`
//! (docs/theory.md section 5) do not depend on the hinge angles: `eta` are
//! the components' own modal coordinates, `phi` the attitude of B. The
//! angles enter only the coefficients (`M(theta)`, the node Jacobians), so
//! the models `x = [q; qdot]` of every grid point share one state vector:
//! state `j` is the same coordinate at every point ([`LpvSet::new`] checks
//! the names). Outputs read at `O` in B (`attitude`, `rate`) and the modal
//! outputs have the same `C` rows at every point; the inputs `B = [0; M^-1 B_u]`
//! change with the inertia.
//!
//! **Reduced.** One projection for the whole grid. Per point the model splits
//! exactly into its rigid part and its elastic part (as
//! [`crate::reduction::modal_system`] does), here written in
//! angle-independent coordinates: with `q = [q_r; q_e]` (the `n_rigid`
//! rigid-body coordinates, then the elastic ones) and
//! `G = M_rr^-1 M_re`, the rigid coordinate `xi = q_r + G q_e` obeys
//! `xi'' = M_rr^-1 B_r u` and the elastic part, in `z = [q_e; q_e']`,
//!
//! ```text
//! M_s q_e'' + D_ee q_e' + K_ee q_e = B_s u,   M_s = M_ee - M_re^T G,   B_s = B_e - G^T B_r
//! y = C_q,r xi + C_v,r xi' + Ce_q q_e + Ce_v q_e' + C_a q''   (Ce_. = C_.,e - C_.,r G)
//! ```
//!
//! The Gramians `P_k`, `Q_k` of each point's elastic realization (exact,
//! Bartels-Stewart) are summed over the grid, `P = sum P_k`, `Q = sum Q_k`,
//! and balanced once (square root method, docs/theory.md section 8.2):
//! `T_L`, `T_R` project every point's elastic part, so the reduced states
//! `[xi; xi'; T_L z]` mean the same at every point. The rigid part is kept
//! exactly (in `xi`, not in the per-point Cholesky-scaled rigid modes of
//! `dasfa reduce`). Each point's error is measured on the frequency grid
//! (the Bode grid plus every elastic mode frequency of every point in range):
//! `max_f sigma_max(G_k - G_r,k)` (the elastic parts: the rigid part is
//! exact), reported absolute and relative to the point's elastic peak
//! `max_f sigma_max(G_flex,k)`, beside the per-point balanced truncation of the
//! same order (its bound `2 sum sigma_discarded` and its error on the grid).
//!
//! **Interpolation.** At the midpoint of each pair of neighbours along each
//! grid axis, the model assembled there vs the entrywise average of the two
//! neighbours' `A, B, C, D`: the relative Frobenius error of each matrix and
//! `max_f sigma_max(G_mid - G_interp) / max_f sigma_max(G_mid)` on the Bode
//! grid (full models, rigid part included; the pointwise ratio beside it).
#![allow(non_snake_case)]

use faer::Mat;
use nalgebra::{Complex, DMatrix};
use serde_json::{json, Value};

use crate::error::{Error, Result};
use crate::io::json::matrix;
use crate::io::mat::{mat_bytes, MatValue};
use crate::linear::{LinearOptions, SecondOrderModel, StateSpace};
use crate::reduction::modal::Realization;
use crate::reduction::{balance, gramians_dense, modal_system, reduce, Cut, Method, ReductionSpec};
use crate::workflow::{AngleGrid, Study};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// The `schema` value of lpv.json.
pub const SCHEMA: &str = "dasfa-lpv";

/// What to compute besides the full-order set.
#[derive(Debug, Clone, PartialEq)]
pub struct LpvOptions {
    /// Order of the reduced set (states, the rigid-body ones included;
    /// rounded up to an even number of elastic states); `None`: no reduced set.
    pub reduce_order: Option<usize>,
    /// Residualise the discarded balanced states (exact static gain) in the reduced set.
    pub residualize: bool,
    /// The frequency grid of the errors, Hz (e.g. the `--bode-range` grid).
    pub frequencies_hz: Vec<f64>,
    /// Measure the interpolation error at the midpoints.
    pub midpoints: bool,
}

impl Default for LpvOptions {
    fn default() -> Self {
        LpvOptions {
            reduce_order: None,
            residualize: false,
            frequencies_hz: crate::linear::log_grid(0.01, 100.0, 200),
            midpoints: true,
        }
    }
}

/// The linear-interpolation error at one midpoint.
#[derive(Debug, Clone, PartialEq)]
pub struct MidpointError {
    /// The grid axis (appendage) along which the two neighbours differ.
    pub axis: String,
    /// The two neighbours (indices into the set).
    pub neighbours: (usize, usize),
    /// The midpoint's hinge angles, rad (one per appendage).
    pub angles: Vec<f64>,
    /// `max_f sigma_max(G_mid - G_interp) / max_f sigma_max(G_mid)` on the grid.
    pub response_error: f64,
    /// The frequency of the largest `sigma_max(G_mid - G_interp)`, Hz.
    pub at_hz: f64,
    /// `max_f sigma_max(G_mid - G_interp) / sigma_max(G_mid)` (pointwise in
    /// frequency: large where `G_mid` is small, near anti-resonances).
    pub pointwise_error: f64,
    /// `|X_mid - X_interp|_F / |X_mid|_F` for `X` = A, B, C, D (0 when `X_mid` is zero).
    pub matrix_errors: [f64; 4],
    /// As `response_error` for the model built from the interpolated
    /// second-order matrices (`M`, `D`, `K`, `B_u`, `C_q`, `C_v`, `C_a`
    /// averaged, then [`SecondOrderModel::to_state_space`]): interpolating
    /// `M` rather than `M^-1` keeps the rigid-body inertia to `O(h^2)`.
    pub second_order_error: f64,
}

/// The error of one grid point of the reduced set.
#[derive(Debug, Clone, PartialEq)]
pub struct ReducedPointError {
    /// `max_f sigma_max(G_flex - G_r,flex)` on the grid (output unit per input unit).
    pub hinf_error: f64,
    /// Frequency of it, Hz.
    pub at_hz: f64,
    /// `max_f sigma_max(G_flex)` on the grid.
    pub hinf_flex: f64,
    /// `hinf_error / hinf_flex`.
    pub relative: f64,
    /// The point's own balanced truncation at the same order: its bound `2 sum sigma_discarded`.
    pub pointwise_bound: f64,
    /// ... and its error `max_f sigma_max` on the same grid.
    pub pointwise_error: f64,
    /// The largest real part of the reduced elastic part's poles, 1/s: a
    /// projection common to the grid does not guarantee each point's
    /// stability (its own balanced truncation does), so check it is `< 0`.
    pub max_real_pole: f64,
}

/// The reduced set: one projection for every grid point.
#[derive(Debug, Clone)]
pub struct ReducedSet {
    /// The reduced models, states `[xi; xi'; balanced_1..r]` (module doc).
    pub models: Vec<StateSpace>,
    /// States of each reduced model.
    pub order: usize,
    /// Hankel values of the summed Gramians, descending (`sqrt(eig(P Q))`).
    pub hankel_values: Vec<f64>,
    /// The one projection of every point: `T_L` (r x 2 n_e), balanced states
    /// `= T_L z`, `z = [q_e; q_e']` the elastic states of the full models
    /// (the rows of [`ReducedSet::elastic_states`]).
    pub projection_left: DMatrix<f64>,
    /// `T_R` (2 n_e x r): `z ~ T_R (balanced states)`; `T_L T_R = I`.
    pub projection_right: DMatrix<f64>,
    /// Indices (0-based) of the full models' states that make `z`, in order.
    pub elastic_states: Vec<usize>,
    /// Per grid point.
    pub errors: Vec<ReducedPointError>,
    /// Remarks (order rounding).
    pub notes: Vec<String>,
}

/// Linear models over a hinge-angle grid in one state basis (module doc).
#[derive(Debug, Clone)]
pub struct LpvSet {
    /// Model name.
    pub model: String,
    /// Every appendage, in model order (the columns of `angles`).
    pub hinge_names: Vec<String>,
    /// The grid axes in order (the first varies slowest).
    pub grid: Vec<AngleGrid>,
    /// Hinge angles of each point, rad (K x hinges).
    pub angles: Vec<Vec<f64>>,
    /// The full-order models, one per point, same names.
    pub models: Vec<StateSpace>,
    /// Natural frequencies of each point, Hz.
    pub frequencies_hz: Vec<Vec<f64>>,
    /// Rigid-body coordinates `n_rigid` of the second-order models.
    pub n_rigid: usize,
    /// The frequency grid of the errors, Hz.
    pub grid_hz: Vec<f64>,
    /// The interpolation errors (empty when not asked).
    pub midpoints: Vec<MidpointError>,
    /// The reduced set, when asked.
    pub reduced: Option<ReducedSet>,
}

/// `G(jw) = C (jw I - A)^-1 B + D`.
fn response(
    A: &DMatrix<f64>,
    B: &DMatrix<f64>,
    C: &DMatrix<f64>,
    D: &DMatrix<f64>,
    w: f64,
) -> Result<DMatrix<Complex<f64>>> {
    let n = A.nrows();
    let c = |x: f64| Complex::new(x, 0.0);
    let mut G = D.map(c);
    if n == 0 {
        return Ok(G);
    }
    let Z = DMatrix::from_fn(n, n, |i, j| {
        let d = if i == j { Complex::new(0.0, w) } else { c(0.0) };
        d - c(A[(i, j)])
    });
    let X = Z.lu().solve(&B.map(c)).ok_or_else(|| {
        Error::numerical(
            "LPV frequency response",
            format!("singular at {:.6} Hz (a pole on the grid)", w / TWO_PI),
        )
    })?;
    G += C.map(c) * X;
    Ok(G)
}

fn sigma_max(G: &DMatrix<Complex<f64>>) -> f64 {
    if G.is_empty() {
        return 0.0;
    }
    G.clone()
        .singular_values()
        .iter()
        .fold(0.0, |a, &b| a.max(b))
}

fn to_faer(A: &DMatrix<f64>) -> Mat<f64> {
    Mat::from_fn(A.nrows(), A.ncols(), |i, j| A[(i, j)])
}

fn to_na(A: &Mat<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(A.nrows(), A.ncols(), |i, j| A[(i, j)])
}

/// A point's rigid part (`xi'' = M_rr^-1 B_r u`, outputs `C_q,r`, `C_v,r`)
/// and elastic realization in `z = [q_e; q_e']` (module doc; the
/// feedthrough of acceleration outputs in its `D`).
struct Split {
    rigid_b: DMatrix<f64>,
    rigid_cq: DMatrix<f64>,
    rigid_cv: DMatrix<f64>,
    flex: Realization,
}

fn split(so: &SecondOrderModel) -> Result<Split> {
    let n = so.n_dof();
    let nr = so.n_rigid;
    let ne = n - nr;
    let (p, m) = (so.C_q.nrows(), so.B_u.ncols());
    let blk = |X: &DMatrix<f64>, r0: usize, nr_: usize, c0: usize, nc: usize| {
        X.view((r0, c0), (nr_, nc)).into_owned()
    };
    let Mrr = blk(&so.M, 0, nr, 0, nr);
    let Mre = blk(&so.M, 0, nr, nr, ne);
    let Mee = blk(&so.M, nr, ne, nr, ne);
    let Kee = blk(&so.K, nr, ne, nr, ne);
    let Dee = blk(&so.D, nr, ne, nr, ne);
    // the split needs rigid-body coordinates without stiffness or damping
    let (kmax, dmax) = (so.K.amax(), so.D.amax());
    for i in 0..n {
        for j in 0..nr {
            let (k, d) = (
                so.K[(i, j)].abs().max(so.K[(j, i)].abs()),
                so.D[(i, j)].abs().max(so.D[(j, i)].abs()),
            );
            if k > 1e-12 * kmax || d > 1e-12 * dmax {
                return Err(Error::numerical(
                    "LPV reduced set",
                    format!(
                        "rigid-body coordinate `{}` has stiffness or damping to `{}`: expected none",
                        so.dof_names[j], so.dof_names[i]
                    ),
                ));
            }
        }
    }
    let Br = so.B_u.rows(0, nr).into_owned();
    let Be = so.B_u.rows(nr, ne).into_owned();
    let (G, Rb) = if nr > 0 {
        let chol = Mrr.clone().cholesky().ok_or_else(|| {
            Error::numerical(
                "LPV set",
                "the rigid-body mass block is not positive definite",
            )
        })?;
        (chol.solve(&Mre), chol.solve(&Br))
    } else {
        (DMatrix::zeros(0, ne), DMatrix::zeros(0, m))
    };
    let Ms = &Mee - Mre.transpose() * &G;
    let Ms = (&Ms + Ms.transpose()) * 0.5;
    let Bs = &Be - G.transpose() * &Br;
    let ce = |C: &DMatrix<f64>| C.columns(nr, ne).into_owned() - C.columns(0, nr).into_owned() * &G;
    let (Ceq, Cev, Cea) = (ce(&so.C_q), ce(&so.C_v), ce(&so.C_a));
    let chol = Ms.clone().cholesky().ok_or_else(|| {
        Error::numerical(
            "LPV set",
            "the elastic mass (Schur complement) is not positive definite",
        )
    })?;
    let MiK = chol.solve(&Kee);
    let MiD = chol.solve(&Dee);
    let MiB = chol.solve(&Bs);
    let mut A = DMatrix::zeros(2 * ne, 2 * ne);
    A.view_mut((0, ne), (ne, ne)).fill_with_identity();
    A.view_mut((ne, 0), (ne, ne)).copy_from(&(-&MiK));
    A.view_mut((ne, ne), (ne, ne)).copy_from(&(-&MiD));
    let mut B = DMatrix::zeros(2 * ne, m);
    B.view_mut((ne, 0), (ne, m)).copy_from(&MiB);
    let mut C = DMatrix::zeros(p, 2 * ne);
    C.view_mut((0, 0), (p, ne)).copy_from(&(&Ceq - &Cea * &MiK));
    C.view_mut((0, ne), (p, ne))
        .copy_from(&(&Cev - &Cea * &MiD));
    let D = so.C_a.columns(0, nr).into_owned() * &Rb + &Cea * &MiB;
    Ok(Split {
        rigid_b: Rb,
        rigid_cq: so.C_q.columns(0, nr).into_owned(),
        rigid_cv: so.C_v.columns(0, nr).into_owned(),
        flex: Realization {
            A: to_faer(&A),
            B: to_faer(&B),
            C: to_faer(&C),
            D: to_faer(&D),
        },
    })
}

/// The reduced state space of a point: `[xi; xi'; elastic]`.
fn assemble(
    sp: &Split,
    flex: &Realization,
    names: (&[String], &[String]),
    rigid_names: &[String],
) -> StateSpace {
    let nr = sp.rigid_b.nrows();
    let k = flex.A.nrows();
    let (p, m) = (sp.rigid_cq.nrows(), sp.rigid_b.ncols());
    let n = 2 * nr + k;
    let mut A = DMatrix::zeros(n, n);
    let mut B = DMatrix::zeros(n, m);
    let mut C = DMatrix::zeros(p, n);
    for i in 0..nr {
        A[(i, nr + i)] = 1.0;
        for u in 0..m {
            B[(nr + i, u)] = sp.rigid_b[(i, u)];
        }
        for y in 0..p {
            C[(y, i)] = sp.rigid_cq[(y, i)];
            C[(y, nr + i)] = sp.rigid_cv[(y, i)];
        }
    }
    let o = 2 * nr;
    for i in 0..k {
        for j in 0..k {
            A[(o + i, o + j)] = flex.A[(i, j)];
        }
        for u in 0..m {
            B[(o + i, u)] = flex.B[(i, u)];
        }
        for y in 0..p {
            C[(y, o + i)] = flex.C[(y, i)];
        }
    }
    let mut state_names: Vec<String> = rigid_names.iter().map(|s| format!("xi:{s}")).collect();
    state_names.extend(rigid_names.iter().map(|s| format!("xidot:{s}")));
    state_names.extend((1..=k).map(|i| format!("balanced_{i}")));
    StateSpace {
        A,
        B,
        C,
        D: to_na(&flex.D),
        input_names: names.0.to_vec(),
        output_names: names.1.to_vec(),
        state_names,
    }
}

fn rel_fro(x: &DMatrix<f64>, y: &DMatrix<f64>) -> f64 {
    let n = x.norm();
    if n == 0.0 {
        (x - y).norm()
    } else {
        (x - y).norm() / n
    }
}

/// `grid` completed with one-point grids for the appendages it does not
/// name whose angle in `base` (rad, one per appendage, e.g. [`Study::angles`]
/// with [`crate::workflow::Stage::Linearize`]) differs from the hinge's
/// `angle_deg`, so that [`Study::angle_grid`] (which starts from `angle_deg`)
/// puts them at `base`.
pub fn grid_at(study: &Study, base: &[f64], grid: &[AngleGrid]) -> Vec<AngleGrid> {
    let mut out = grid.to_vec();
    for (a, t) in study.spacecraft().appendages.iter().zip(base) {
        if !grid.iter().any(|g| g.name == a.name) && *t != a.hinge.angle {
            out.push(AngleGrid {
                name: a.name.clone(),
                angles: vec![*t],
            });
        }
    }
    out
}

impl LpvSet {
    /// The set of `study` over `grid` (tensor product, [`Study::angle_grid`];
    /// the other appendages at their model angles) on the channels `options`.
    pub fn new(
        study: &Study,
        grid: &[AngleGrid],
        options: &LinearOptions,
        lpv: &LpvOptions,
    ) -> Result<LpvSet> {
        let angles = study.angle_grid(grid)?;
        if let Some(f) = lpv
            .frequencies_hz
            .iter()
            .find(|f| !(f.is_finite() && **f > 0.0))
        {
            return Err(Error::invalid(
                "LPV set",
                format!("frequency {f} Hz: expected > 0"),
            ));
        }
        let mut lins = Vec::with_capacity(angles.len());
        for a in &angles {
            lins.push(study.linearize(a, options, None)?);
        }
        let first = &lins[0].state_space;
        for (k, l) in lins.iter().enumerate() {
            let s = &l.state_space;
            if s.state_names != first.state_names
                || s.input_names != first.input_names
                || s.output_names != first.output_names
                || l.second_order.n_rigid != lins[0].second_order.n_rigid
            {
                return Err(Error::numerical(
                    "LPV set",
                    format!("grid point {k} has other states or channels than point 0: the set would have no common basis"),
                ));
            }
        }
        let models: Vec<StateSpace> = lins.iter().map(|l| l.state_space.clone()).collect();
        let frequencies_hz = lins
            .iter()
            .map(|l| l.second_order.frequencies_hz())
            .collect::<Result<Vec<_>>>()?;
        let mut set = LpvSet {
            model: study.spacecraft().name.clone(),
            hinge_names: study
                .spacecraft()
                .appendages
                .iter()
                .map(|a| a.name.clone())
                .collect(),
            grid: grid.to_vec(),
            angles,
            models,
            frequencies_hz,
            n_rigid: lins[0].second_order.n_rigid,
            grid_hz: lpv.frequencies_hz.clone(),
            midpoints: vec![],
            reduced: None,
        };
        if lpv.midpoints {
            let sos: Vec<&SecondOrderModel> = lins.iter().map(|l| &l.second_order).collect();
            set.midpoints = set.interpolation_errors(study, options, &sos)?;
        }
        if let Some(order) = lpv.reduce_order {
            let sos: Vec<&SecondOrderModel> = lins.iter().map(|l| &l.second_order).collect();
            set.reduced = Some(set.reduce(&sos, order, lpv.residualize)?);
        }
        Ok(set)
    }

    /// Number of grid points `K`.
    pub fn len(&self) -> usize {
        self.models.len()
    }

    /// True for an empty set (never: a grid has at least one point).
    pub fn is_empty(&self) -> bool {
        self.models.is_empty()
    }

    /// The grid's shape (points per axis, first axis slowest).
    pub fn shape(&self) -> Vec<usize> {
        self.grid.iter().map(|g| g.angles.len()).collect()
    }

    fn interpolation_errors(
        &self,
        study: &Study,
        options: &LinearOptions,
        sos: &[&SecondOrderModel],
    ) -> Result<Vec<MidpointError>> {
        let shape = self.shape();
        let mut out = Vec::new();
        let hinge = |name: &str| self.hinge_names.iter().position(|h| h == name);
        for (axis, g) in self.grid.iter().enumerate() {
            let stride: usize = shape[axis + 1..].iter().product();
            let Some(h) = hinge(&g.name) else { continue };
            for k in 0..self.len() {
                let i = (k / stride) % shape[axis];
                if i + 1 >= shape[axis] {
                    continue;
                }
                let k2 = k + stride;
                let mut mid = self.angles[k].clone();
                mid[h] = 0.5 * (self.angles[k][h] + self.angles[k2][h]);
                let lin = study.linearize(&mid, options, None)?;
                let sm = &lin.state_space;
                let (a, b) = (&self.models[k], &self.models[k2]);
                let avg = |x: &DMatrix<f64>, y: &DMatrix<f64>| (x + y) * 0.5;
                let (Ai, Bi, Ci, Di) = (
                    avg(&a.A, &b.A),
                    avg(&a.B, &b.B),
                    avg(&a.C, &b.C),
                    avg(&a.D, &b.D),
                );
                let (sa, sb) = (sos[k], sos[k2]);
                let so = SecondOrderModel {
                    M: avg(&sa.M, &sb.M),
                    D: avg(&sa.D, &sb.D),
                    K: avg(&sa.K, &sb.K),
                    B_u: avg(&sa.B_u, &sb.B_u),
                    C_q: avg(&sa.C_q, &sb.C_q),
                    C_v: avg(&sa.C_v, &sb.C_v),
                    C_a: avg(&sa.C_a, &sb.C_a),
                    ..sa.clone()
                }
                .to_state_space()?;
                let matrix_errors = [
                    rel_fro(&sm.A, &Ai),
                    rel_fro(&sm.B, &Bi),
                    rel_fro(&sm.C, &Ci),
                    rel_fro(&sm.D, &Di),
                ];
                let (mut peak, mut err, mut at, mut pointwise) = (0.0f64, 0.0f64, f64::NAN, 0.0f64);
                let mut err_so = 0.0f64;
                for &f in &self.grid_hz {
                    let w = TWO_PI * f;
                    let G = response(&sm.A, &sm.B, &sm.C, &sm.D, w)?;
                    let Gi = response(&Ai, &Bi, &Ci, &Di, w)?;
                    let (g, d) = (sigma_max(&G), sigma_max(&(&G - &Gi)));
                    let Gs = response(&so.A, &so.B, &so.C, &so.D, w)?;
                    err_so = err_so.max(sigma_max(&(&G - &Gs)));
                    peak = peak.max(g);
                    if d > err {
                        err = d;
                        at = f;
                    }
                    if g > 0.0 {
                        pointwise = pointwise.max(d / g);
                    }
                }
                out.push(MidpointError {
                    axis: g.name.clone(),
                    neighbours: (k, k2),
                    angles: mid,
                    response_error: if peak > 0.0 { err / peak } else { 0.0 },
                    at_hz: at,
                    pointwise_error: pointwise,
                    matrix_errors,
                    second_order_error: if peak > 0.0 { err_so / peak } else { 0.0 },
                });
            }
        }
        Ok(out)
    }

    fn reduce(
        &self,
        sos: &[&SecondOrderModel],
        order: usize,
        residualize: bool,
    ) -> Result<ReducedSet> {
        let splits = sos.iter().map(|so| split(so)).collect::<Result<Vec<_>>>()?;
        let nr = self.n_rigid;
        let mut notes = Vec::new();
        if order < 2 * nr {
            return Err(Error::invalid(
                "LPV reduced set",
                format!(
                    "order = {order} is below the {} rigid-body states, which are always kept",
                    2 * nr
                ),
            ));
        }
        let nflex = splits[0].flex.A.nrows();
        let mut r = order - 2 * nr;
        if r % 2 == 1 {
            r += 1;
            notes.push(format!(
                "order {order} rounded up to {} (an even number of elastic states)",
                order + 1
            ));
        }
        if r > nflex {
            notes.push(format!(
                "order {order} exceeds the {} states of the model; all kept",
                2 * nr + nflex
            ));
            r = nflex;
        }
        // the summed Gramians, balanced once
        let mut P = Mat::<f64>::zeros(nflex, nflex);
        let mut Q = Mat::<f64>::zeros(nflex, nflex);
        for sp in &splits {
            let (p, q) = gramians_dense(&sp.flex)?;
            P = &P + &p;
            Q = &Q + &q;
        }
        let bal = balance(&splits[0].flex, &P, &Q)?;
        if r > bal.rank {
            notes.push(format!(
                "{} elastic states kept: the summed Gramians have rank {}",
                bal.rank, bal.rank
            ));
            r = bal.rank;
        }
        let (TL, TR) = bal.projection(r);
        let n = self.models[0].n_states() / 2;
        let elastic_states: Vec<usize> = (nr..n).chain(n + nr..2 * n).collect();
        let rigid_names: Vec<String> = self.models[0].state_names[..nr]
            .iter()
            .map(|s| s.trim_start_matches("q:").to_string())
            .collect();
        let m0 = &self.models[0];
        let mut models = Vec::new();
        let mut errors = Vec::new();
        // the error grid: the Bode grid plus every elastic mode in range
        let (fmin, fmax) = (
            self.grid_hz.iter().cloned().fold(f64::INFINITY, f64::min),
            self.grid_hz.iter().cloned().fold(0.0, f64::max),
        );
        let mut grid = self.grid_hz.clone();
        for fs in &self.frequencies_hz {
            grid.extend(
                fs.iter()
                    .filter(|f| **f >= fmin && **f <= fmax && **f > 1e-9),
            );
        }
        grid.sort_by(f64::total_cmp);
        grid.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs());
        for ((sp, so), full) in splits.iter().zip(sos).zip(&self.models) {
            let red = bal.reduce(&sp.flex, r, residualize)?;
            let ss = assemble(sp, &red, (&m0.input_names, &m0.output_names), &rigid_names);
            // the per-point balanced truncation of the same order, for reference
            let sys = modal_system(so)?;
            let spec = ReductionSpec {
                method: Method::Balanced,
                cut: Cut::Order(2 * nr + r),
                cluster_tolerance: None,
                residualize,
            };
            let own = reduce(&sys, &spec)?;
            let (Af, Bf, Cf, Df) = (
                to_na(&sp.flex.A),
                to_na(&sp.flex.B),
                to_na(&sp.flex.C),
                to_na(&sp.flex.D),
            );
            let mut e = ReducedPointError {
                hinf_error: 0.0,
                at_hz: f64::NAN,
                hinf_flex: 0.0,
                relative: f64::NAN,
                pointwise_bound: own.report.error_bound.unwrap_or(f64::NAN),
                pointwise_error: 0.0,
                max_real_pole: to_na(&red.A)
                    .complex_eigenvalues()
                    .iter()
                    .map(|l| l.re)
                    .fold(f64::NEG_INFINITY, f64::max),
            };
            let o = &own.model;
            for &f in &grid {
                let w = TWO_PI * f;
                // full minus reduced, rigid parts included (they cancel exactly)
                let G = response(&full.A, &full.B, &full.C, &full.D, w)?;
                let Gr = response(&ss.A, &ss.B, &ss.C, &ss.D, w)?;
                let Go = response(&o.A, &o.B, &o.C, &o.D, w)?;
                let d = sigma_max(&(&G - &Gr));
                if d > e.hinf_error {
                    e.hinf_error = d;
                    e.at_hz = f;
                }
                e.pointwise_error = e.pointwise_error.max(sigma_max(&(&G - &Go)));
                e.hinf_flex = e
                    .hinf_flex
                    .max(sigma_max(&response(&Af, &Bf, &Cf, &Df, w)?));
            }
            e.relative = if e.hinf_flex > 0.0 {
                e.hinf_error / e.hinf_flex
            } else {
                f64::NAN
            };
            models.push(ss);
            errors.push(e);
        }
        Ok(ReducedSet {
            order: 2 * nr + r,
            models,
            hankel_values: bal.hsv.clone(),
            projection_left: to_na(&TL),
            projection_right: to_na(&TR),
            elastic_states,
            errors,
            notes,
        })
    }

    /// Hinge angles, deg (K x hinges).
    pub fn angles_deg(&self) -> DMatrix<f64> {
        DMatrix::from_fn(self.len(), self.hinge_names.len(), |k, h| {
            self.angles[k][h].to_degrees()
        })
    }

    /// The `.mat` variables (docs/lpv.md): `A` (n x n x K), `B` (n x m x K),
    /// `C` (p x n x K), `D` (p x m x K), `angles_deg` (K x hinges),
    /// `hinge_names`, `grid_names`, `grid_shape`, `input_names`, `output_names`,
    /// `state_names`, `frequencies` (modes x K, Hz); with the reduced set
    /// `Ar`, `Br`, `Cr`, `Dr`, `reduced_state_names`, `reduced_errors` (K x 7:
    /// the columns of [`ReducedPointError`] in order), `hankel_values`, the
    /// one projection `Tl` (r x 2 n_e), `Tr` (2 n_e x r) and
    /// `elastic_states` (2 n_e x 1, 1-based indices of the full states `z`); the
    /// midpoints as `midpoint_angles_deg` (M x hinges), `midpoint_neighbours`
    /// (M x 2, 1-based), `midpoint_errors` (M x 7: response, pointwise, A, B, C, D, second-order).
    pub fn mat_bytes(&self) -> Result<Vec<u8>> {
        let stack =
            |f: &dyn Fn(&StateSpace) -> &DMatrix<f64>, ms: &[StateSpace]| MatValue::Array3 {
                dims: [f(&ms[0]).nrows(), f(&ms[0]).ncols(), ms.len()],
                data: ms.iter().flat_map(|m| f(m).iter().copied()).collect(),
            };
        let m = &self.models;
        let nf = self.frequencies_hz[0].len();
        let freqs = DMatrix::from_fn(nf, self.len(), |i, k| self.frequencies_hz[k][i]);
        let shape: Vec<f64> = self.shape().iter().map(|&s| s as f64).collect();
        let mut vars: Vec<(&str, MatValue)> = vec![
            ("A", stack(&|s| &s.A, m)),
            ("B", stack(&|s| &s.B, m)),
            ("C", stack(&|s| &s.C, m)),
            ("D", stack(&|s| &s.D, m)),
            ("angles_deg", MatValue::Matrix(self.angles_deg())),
            ("hinge_names", MatValue::Strings(self.hinge_names.clone())),
            (
                "grid_names",
                MatValue::Strings(self.grid.iter().map(|g| g.name.clone()).collect()),
            ),
            (
                "grid_shape",
                MatValue::Matrix(DMatrix::from_row_slice(1, shape.len(), &shape)),
            ),
            ("input_names", MatValue::Strings(m[0].input_names.clone())),
            ("output_names", MatValue::Strings(m[0].output_names.clone())),
            ("state_names", MatValue::Strings(m[0].state_names.clone())),
            ("frequencies", MatValue::Matrix(freqs)),
        ];
        if !self.midpoints.is_empty() {
            let mp = &self.midpoints;
            vars.push((
                "midpoint_angles_deg",
                MatValue::Matrix(DMatrix::from_fn(
                    mp.len(),
                    self.hinge_names.len(),
                    |i, h| mp[i].angles[h].to_degrees(),
                )),
            ));
            vars.push((
                "midpoint_neighbours",
                MatValue::Matrix(DMatrix::from_fn(mp.len(), 2, |i, c| {
                    (if c == 0 {
                        mp[i].neighbours.0
                    } else {
                        mp[i].neighbours.1
                    } + 1) as f64
                })),
            ));
            vars.push((
                "midpoint_errors",
                MatValue::Matrix(DMatrix::from_fn(mp.len(), 7, |i, c| match c {
                    0 => mp[i].response_error,
                    1 => mp[i].pointwise_error,
                    6 => mp[i].second_order_error,
                    _ => mp[i].matrix_errors[c - 2],
                })),
            ));
        }
        if let Some(r) = &self.reduced {
            let rm = &r.models;
            vars.push(("Ar", stack(&|s| &s.A, rm)));
            vars.push(("Br", stack(&|s| &s.B, rm)));
            vars.push(("Cr", stack(&|s| &s.C, rm)));
            vars.push(("Dr", stack(&|s| &s.D, rm)));
            vars.push((
                "reduced_state_names",
                MatValue::Strings(rm[0].state_names.clone()),
            ));
            vars.push((
                "reduced_errors",
                MatValue::Matrix(DMatrix::from_fn(rm.len(), 7, |k, c| {
                    let e = &r.errors[k];
                    [
                        e.hinf_error,
                        e.at_hz,
                        e.hinf_flex,
                        e.relative,
                        e.pointwise_bound,
                        e.pointwise_error,
                        e.max_real_pole,
                    ][c]
                })),
            ));
            vars.push(("Tl", MatValue::Matrix(r.projection_left.clone())));
            vars.push(("Tr", MatValue::Matrix(r.projection_right.clone())));
            let es: Vec<f64> = r.elastic_states.iter().map(|&i| (i + 1) as f64).collect();
            vars.push((
                "elastic_states",
                MatValue::Matrix(DMatrix::from_column_slice(es.len(), 1, &es)),
            ));
            vars.push((
                "hankel_values",
                MatValue::Matrix(DMatrix::from_column_slice(
                    r.hankel_values.len(),
                    1,
                    &r.hankel_values,
                )),
            ));
        }
        mat_bytes(&vars)
    }

    /// lpv.json (docs/lpv.md): the same content as the `.mat`, matrices as
    /// lists of rows, one per grid point.
    pub fn to_json(&self) -> Value {
        let mats = |ms: &[StateSpace], f: &dyn Fn(&StateSpace) -> &DMatrix<f64>| {
            Value::Array(ms.iter().map(|s| matrix(f(s))).collect())
        };
        let m = &self.models;
        let mut v = json!({
            "schema": SCHEMA,
            "schema_version": 1,
            "dasfa_version": crate::VERSION,
            "model": self.model,
            "hinge_names": self.hinge_names,
            "grid": self.grid.iter().map(|g| json!({
                "name": g.name,
                "angles_deg": g.angles.iter().map(|a| a.to_degrees()).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "angles_deg": self.angles.iter().map(|a| a.iter().map(|t| t.to_degrees()).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "n_rigid": self.n_rigid,
            "state_names": m[0].state_names,
            "input_names": m[0].input_names,
            "output_names": m[0].output_names,
            "frequencies_hz": self.frequencies_hz,
            "A": mats(m, &|s| &s.A),
            "B": mats(m, &|s| &s.B),
            "C": mats(m, &|s| &s.C),
            "D": mats(m, &|s| &s.D),
            "error_grid_hz": { "min": self.grid_hz.first(), "max": self.grid_hz.last(), "n": self.grid_hz.len() },
            "midpoints": self.midpoints.iter().map(|p| json!({
                "axis": p.axis,
                "neighbours": [p.neighbours.0, p.neighbours.1],
                "angles_deg": p.angles.iter().map(|t| t.to_degrees()).collect::<Vec<_>>(),
                "response_error": p.response_error,
                "at_hz": p.at_hz,
                "pointwise_error": p.pointwise_error,
                "A_error": p.matrix_errors[0],
                "B_error": p.matrix_errors[1],
                "C_error": p.matrix_errors[2],
                "D_error": p.matrix_errors[3],
                "second_order_error": p.second_order_error,
            })).collect::<Vec<_>>(),
        });
        if let (Some(r), Value::Object(o)) = (&self.reduced, &mut v) {
            o.insert(
                "reduced".into(),
                json!({
                    "order": r.order,
                    "method": "balanced truncation of the Gramians summed over the grid (one projection)",
                    "state_names": r.models[0].state_names,
                    "hankel_values": r.hankel_values,
                    "projection_left": matrix(&r.projection_left),
                    "projection_right": matrix(&r.projection_right),
                    "elastic_states": r.elastic_states,
                    "A": mats(&r.models, &|s| &s.A),
                    "B": mats(&r.models, &|s| &s.B),
                    "C": mats(&r.models, &|s| &s.C),
                    "D": mats(&r.models, &|s| &s.D),
                    "errors": r.errors.iter().map(|e| json!({
                        "hinf_error": e.hinf_error,
                        "at_hz": e.at_hz,
                        "hinf_flex": e.hinf_flex,
                        "relative": e.relative,
                        "pointwise_bound": e.pointwise_bound,
                        "pointwise_error": e.pointwise_error,
                        "max_real_pole": e.max_real_pole,
                    })).collect::<Vec<_>>(),
                    "notes": r.notes,
                }),
            );
        }
        v
    }
}
