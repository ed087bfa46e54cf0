//! The four system-level methods on a [`ModalSystem`]: each ranks the
//! elastic states, cuts at a mode-pair boundary and builds the reduced
//! elastic realization.
#![allow(non_snake_case)]

use faer::linalg::solvers::Solve;
use faer::Mat;

use super::gramian::{balance, gramians_dense, gramians_modal, Balancing};
use super::modal::{ModalSystem, Realization};
use super::{Cut, Method, ReductionSpec, StateValue};
use crate::error::{Error, Result};

/// Largest group balanced as one in `subsystem_balanced`, modes. A band of
/// linked modes above it (single linkage can chain most of a dense spectrum)
/// is split at its widest relative frequency gaps into groups of at most
/// this size, so the cost stays O(n CLUSTER_CAP^2); the interaction across
/// such a split is ignored and the report says how many bands were split.
pub const CLUSTER_CAP: usize = 40;
/// Default coupling criterion of `subsystem_balanced` without
/// `cluster_tolerance`: link neighbours with `|w_i - w_j| <= KAPPA_TOL (z_i w_i + z_j w_j)`.
pub const KAPPA_TOL: f64 = 10.0;

/// What a method produced for the elastic part.
pub(crate) struct FlexReduction {
    pub realization: Realization,
    pub state_names: Vec<String>,
    pub states: Vec<StateValue>,
    pub mode_costs: Vec<super::ModeCost>,
    pub error_bound: Option<f64>,
    pub bound_kind: super::BoundKind,
    pub lyapunov_residual: Option<f64>,
    pub clusters: Vec<super::ClusterInfo>,
    pub notes: Vec<String>,
}

/// Number of elastic mode pairs to keep: from the order (total states, the
/// rigid ones included) or the tolerance on the leading value of each pair
/// relative to the largest. `pair_values` descending.
fn pairs_to_keep(
    spec: &ReductionSpec,
    n_rigid_states: usize,
    pair_values: &[f64],
    notes: &mut Vec<String>,
) -> Result<usize> {
    let np = pair_values.len();
    match spec.cut {
        Cut::Order(order) => {
            if order < n_rigid_states {
                return Err(Error::invalid(
                    "[reduction] order",
                    format!("order = {order} is below the {n_rigid_states} rigid-body states, which are always kept"),
                ));
            }
            let flex = order - n_rigid_states;
            let mut k = flex.div_ceil(2);
            if flex % 2 == 1 {
                notes.push(format!(
                    "order {order} rounded up to {} so that no mode's pair of states is split",
                    order + 1
                ));
            }
            if k > np {
                notes.push(format!(
                    "order {order} exceeds the {} states of the model; all kept",
                    n_rigid_states + 2 * np
                ));
                k = np;
            }
            Ok(k)
        }
        Cut::Tolerance(tol) => {
            let top = pair_values.first().copied().unwrap_or(0.0);
            Ok(pair_values.iter().filter(|&&v| v > tol * top).count())
        }
    }
}

/// `x`, with an empty sum's `-0.0` (Rust's `f64` sum starts there) made `+0.0`.
pub(crate) fn plus_zero(x: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        x
    }
}

fn freq_hz(sys: &ModalSystem, i: usize) -> f64 {
    sys.omega[i] / (2.0 * std::f64::consts::PI)
}

/// Balance the modes `modes` exactly.
fn balance_modes(sys: &ModalSystem, modes: &[usize]) -> Result<(Realization, Balancing)> {
    let real = sys.realization(modes);
    let (P, Q) = if sys.decoupled(modes) {
        gramians_modal(sys, modes)?
    } else {
        gramians_dense(&real)?
    };
    let bal = balance(&real, &P, &Q)?;
    Ok((real, bal))
}

/// Exact square-root balanced truncation of the whole elastic part.
pub(crate) fn balanced(sys: &ModalSystem, spec: &ReductionSpec) -> Result<FlexReduction> {
    sys.check_stable()?;
    let all: Vec<usize> = (0..sys.n_flex()).collect();
    let (real, bal) = balance_modes(sys, &all)?;
    let mut notes = Vec::new();
    let pair_values: Vec<f64> = bal.hsv.chunks(2).map(|c| c[0]).collect();
    let kp = pairs_to_keep(spec, 2 * sys.n_rigid, &pair_values, &mut notes)?;
    let r = (2 * kp).min(bal.rank);
    let reduced = bal.reduce(&real, r, spec.residualize)?;
    let dom = bal.dominant_modes(bal.hsv.len());
    let states = bal
        .hsv
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            let mode = dom.get(k).copied();
            StateValue {
                value: v,
                kept: k < r,
                mode: mode.map(|m| m + 1),
                frequency_hz: mode.map(|m| freq_hz(sys, m)),
                cluster: None,
            }
        })
        .collect();
    let bound = 2.0 * bal.hsv.iter().skip(r).sum::<f64>();
    if sys.coupling.is_some() {
        notes.push("non-proportional damping: Gramians by Bartels-Stewart in the eigenbasis of the coupled elastic part".into());
    }
    Ok(FlexReduction {
        realization: reduced,
        state_names: (1..=r).map(|k| format!("balanced_{k}")).collect(),
        states,
        mode_costs: vec![],
        error_bound: Some(bound),
        bound_kind: super::BoundKind::Rigorous,
        lyapunov_residual: Some(bal.residuals.0.max(bal.residuals.1)),
        clusters: vec![],
        notes,
    })
}

/// Modal truncation of the modes `keep` (ascending), each scaled by its
/// approximate balancing factor `(w_o / w_c)^(1/4)`; with `residualize`, the
/// discarded modes' static gain `c_q Omega^-2 b` becomes feedthrough.
fn modal_truncation(
    sys: &ModalSystem,
    keep: &[usize],
    residualize: bool,
) -> (Realization, Vec<String>) {
    let mut real = sys.realization(keep);
    for (a, &i) in keep.iter().enumerate() {
        let (wc, wo) = approx_gramians(sys, i);
        let s = if wc > 0.0 && wo > 0.0 {
            (wo / wc).powf(0.25)
        } else {
            1.0
        };
        if s.is_finite() && s > 0.0 {
            for st in [2 * a, 2 * a + 1] {
                for u in 0..real.B.ncols() {
                    real.B[(st, u)] *= s;
                }
                for y in 0..real.C.nrows() {
                    real.C[(y, st)] /= s;
                }
            }
        }
    }
    if residualize {
        let kept: std::collections::HashSet<usize> = keep.iter().copied().collect();
        for i in (0..sys.n_flex()).filter(|i| !kept.contains(i)) {
            let w2 = sys.omega[i] * sys.omega[i];
            for y in 0..sys.n_outputs() {
                for u in 0..sys.n_inputs() {
                    real.D[(y, u)] += sys.cq[(y, i)] * sys.b[(i, u)] / w2;
                }
            }
        }
    }
    let names = keep
        .iter()
        .flat_map(|&i| [format!("mode_{}_q", i + 1), format!("mode_{}_v", i + 1)])
        .collect();
    (real, names)
}

/// Diagonal (single-mode) Gramians `(w_c, w_o)` of mode `i` (docs/theory.md
/// section 8.1, eq. 5.21).
pub(crate) fn approx_gramians(sys: &ModalSystem, i: usize) -> (f64, f64) {
    let w = sys.omega[i];
    let zw4 = 4.0 * sys.zeta[i] * w;
    let b2: f64 = (0..sys.n_inputs()).map(|u| sys.b[(i, u)].powi(2)).sum();
    let c2: f64 = (0..sys.n_outputs())
        .map(|y| (sys.cq[(y, i)] / w).powi(2) + sys.cv[(y, i)].powi(2))
        .sum();
    (b2 / zw4, c2 / zw4)
}

/// Approximate modal balancing: `gamma_i = |b_i| |C_i|_F / (4 zeta_i omega_i)`, O(n).
pub(crate) fn modal_balanced(sys: &ModalSystem, spec: &ReductionSpec) -> Result<FlexReduction> {
    sys.check_stable()?;
    let n = sys.n_flex();
    let gamma: Vec<f64> = (0..n)
        .map(|i| {
            let (wc, wo) = approx_gramians(sys, i);
            (wc * wo).sqrt()
        })
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| gamma[b].total_cmp(&gamma[a]));
    let vals: Vec<f64> = order.iter().map(|&i| gamma[i]).collect();
    let mut notes = Vec::new();
    let kp = pairs_to_keep(spec, 2 * sys.n_rigid, &vals, &mut notes)?;
    let mut keep: Vec<usize> = order[..kp].to_vec();
    keep.sort_unstable();
    let (real, names) = modal_truncation(sys, &keep, spec.residualize);
    let states = order
        .iter()
        .enumerate()
        .flat_map(|(rank, &i)| {
            let s = StateValue {
                value: gamma[i],
                kept: rank < kp,
                mode: Some(i + 1),
                frequency_hz: Some(freq_hz(sys, i)),
                cluster: None,
            };
            [s.clone(), s]
        })
        .collect();
    // |G_i|_inf ~ 2 gamma_i per discarded mode (triangle inequality)
    let bound = 2.0 * order[kp..].iter().map(|&i| gamma[i]).sum::<f64>();
    notes.push("approximate Hankel values (diagonal Gramians of lightly damped modes); the bound 2 sum(gamma_i) over discarded modes is an estimate".into());
    if let Some(Z) = &sys.coupling {
        let _ = Z;
        let groups: Vec<usize> = (0..n).collect();
        notes.push(format!(
            "damping coupling between modes (largest off-diagonal term {:.2e} of the largest diagonal) is ignored by the ranking",
            sys.cross_coupling(&groups)
        ));
    }
    Ok(FlexReduction {
        realization: real,
        state_names: names,
        states,
        mode_costs: vec![],
        error_bound: Some(bound),
        bound_kind: super::BoundKind::Estimate,
        lyapunov_residual: None,
        clusters: vec![],
        notes,
    })
}

/// Modal cost (Skelton): `V_i = sum over mode i's states s of [P C^T C]_ss`.
pub(crate) fn modal_cost(sys: &ModalSystem, spec: &ReductionSpec) -> Result<FlexReduction> {
    sys.check_stable()?;
    let n = sys.n_flex();
    let all: Vec<usize> = (0..n).collect();
    let real = sys.realization(&all);
    let P = if sys.decoupled(&all) {
        gramians_modal(sys, &all)?.0
    } else {
        gramians_dense(&real)?.0
    };
    let CP = &real.C * &P; // p x 2n
    let state_cost = |s: usize| -> f64 {
        (0..real.C.nrows())
            .map(|y| real.C[(y, s)] * CP[(y, s)])
            .sum()
    };
    let cost: Vec<[f64; 2]> = (0..n)
        .map(|i| [state_cost(2 * i), state_cost(2 * i + 1)])
        .collect();
    let total: Vec<f64> = cost.iter().map(|c| c[0] + c[1]).collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| total[b].total_cmp(&total[a]));
    let vals: Vec<f64> = order.iter().map(|&i| total[i]).collect();
    let mut notes = Vec::new();
    let kp = pairs_to_keep(spec, 2 * sys.n_rigid, &vals, &mut notes)?;
    let mut keep: Vec<usize> = order[..kp].to_vec();
    keep.sort_unstable();
    let (realization, names) = modal_truncation(sys, &keep, spec.residualize);
    let states = order
        .iter()
        .enumerate()
        .flat_map(|(rank, &i)| (0..2).map(move |h| (rank, i, h)))
        .map(|(rank, i, h)| StateValue {
            value: cost[i][h],
            kept: rank < kp,
            mode: Some(i + 1),
            frequency_hz: Some(freq_hz(sys, i)),
            cluster: None,
        })
        .collect();
    let v_all = plus_zero(total.iter().sum());
    let v_drop = plus_zero(order[kp..].iter().map(|&i| total[i]).sum());
    let mode_costs = order
        .iter()
        .enumerate()
        .map(|(rank, &i)| super::ModeCost {
            mode: i + 1,
            frequency_hz: freq_hz(sys, i),
            cost: total[i],
            fraction: if v_all != 0.0 { total[i] / v_all } else { 0.0 },
            kept: rank < kp,
        })
        .collect();
    notes.push(format!(
        "output energy (H2 norm squared of the elastic part, unit output weights) {v_all:.4e}; discarded modes' share {:.3e}; modal cost gives no H-infinity bound",
        if v_all != 0.0 { v_drop / v_all } else { 0.0 }
    ));
    Ok(FlexReduction {
        realization,
        state_names: names,
        states,
        mode_costs,
        error_bound: None,
        bound_kind: super::BoundKind::None,
        lyapunov_residual: None,
        clusters: vec![],
        notes,
    })
}

/// Groups of modes (ascending frequency) for `subsystem_balanced`.
pub(crate) fn clusters(sys: &ModalSystem, tol: Option<f64>) -> (Vec<(Vec<usize>, bool)>, usize) {
    let n = sys.n_flex();
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for i in 0..n {
        let linked = i > 0 && {
            let (wa, wb) = (sys.omega[i - 1], sys.omega[i]);
            match tol {
                Some(t) => (wb - wa) <= t * wa,
                None => (wb - wa) <= KAPPA_TOL * (sys.zeta[i - 1] * wa + sys.zeta[i] * wb),
            }
        };
        match groups.last_mut() {
            Some(g) if linked => g.push(i),
            _ => groups.push(vec![i]),
        }
    }
    // bands above CLUSTER_CAP: split at the widest relative gaps
    let mut out = Vec::new();
    let mut split = 0;
    for band in groups {
        if band.len() <= CLUSTER_CAP {
            out.push((band, false));
            continue;
        }
        split += 1;
        let mut stack = vec![band];
        while let Some(g) = stack.pop() {
            if g.len() <= CLUSTER_CAP {
                out.push((g, true));
                continue;
            }
            let cut = (1..g.len())
                .max_by(|&a, &b| {
                    let ga = sys.omega[g[a]] / sys.omega[g[a - 1]];
                    let gb = sys.omega[g[b]] / sys.omega[g[b - 1]];
                    ga.total_cmp(&gb)
                })
                .unwrap_or(g.len() / 2);
            let (lo, hi) = g.split_at(cut);
            stack.push(hi.to_vec());
            stack.push(lo.to_vec());
        }
    }
    out.sort_by_key(|(g, _)| g[0]);
    (out, split)
}

/// Subsystem (cluster) balancing: each group balanced exactly, Hankel values
/// pooled and ranked across groups.
pub(crate) fn subsystem_balanced(sys: &ModalSystem, spec: &ReductionSpec) -> Result<FlexReduction> {
    sys.check_stable()?;
    let (groups, split) = clusters(sys, spec.cluster_tolerance);
    let from_split: Vec<bool> = groups.iter().map(|g| g.1).collect();
    let groups: Vec<Vec<usize>> = groups.into_iter().map(|g| g.0).collect();
    let mut bals = Vec::with_capacity(groups.len());
    let mut resid = 0.0f64;
    for g in &groups {
        let (real, bal) = balance_modes(sys, g)?;
        resid = resid.max(bal.residuals.0.max(bal.residuals.1));
        bals.push((real, bal));
    }
    // pooled pairs: (leading value, group, pair index)
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (c, (_, bal)) in bals.iter().enumerate() {
        for (k, ch) in bal.hsv.chunks(2).enumerate() {
            pairs.push((ch[0], c, k));
        }
    }
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
    let vals: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    let mut notes = Vec::new();
    let kp = pairs_to_keep(spec, 2 * sys.n_rigid, &vals, &mut notes)?;
    let mut r_c = vec![0usize; groups.len()];
    for p in &pairs[..kp] {
        r_c[p.1] += 2;
    }
    let mut blocks = Vec::new();
    let mut names = Vec::new();
    let mut bound = 0.0;
    let mut states = Vec::new();
    let mut infos = Vec::new();
    for (c, (real, bal)) in bals.iter().enumerate() {
        let r = r_c[c].min(bal.rank);
        r_c[c] = r;
        blocks.push(bal.reduce(real, r, spec.residualize)?);
        names.extend((1..=r).map(|k| format!("cluster_{}_balanced_{k}", c + 1)));
        bound += 2.0 * bal.hsv.iter().skip(r).sum::<f64>();
        let dom = bal.dominant_modes(bal.hsv.len());
        for (k, &v) in bal.hsv.iter().enumerate() {
            let m = dom.get(k).map(|&d| groups[c][d]);
            states.push(StateValue {
                value: v,
                kept: k < r,
                mode: m.map(|m| m + 1),
                frequency_hz: m.map(|m| freq_hz(sys, m)),
                cluster: Some(c + 1),
            });
        }
        let g = &groups[c];
        infos.push(super::ClusterInfo {
            modes: g.iter().map(|i| i + 1).collect(),
            f_min_hz: freq_hz(sys, g[0]),
            f_max_hz: freq_hz(sys, *g.last().unwrap_or(&g[0])),
            states_kept: r,
            split_from_band: from_split[c],
        });
    }
    states.sort_by(|a, b| b.value.total_cmp(&a.value));
    if split > 0 {
        notes.push(format!(
            "{split} band(s) of linked modes exceeded the cluster cap of {CLUSTER_CAP} modes and were split at their widest frequency gaps; the interaction across a split is ignored"
        ));
    }
    let group_of = {
        let mut g = vec![0; sys.n_flex()];
        for (c, grp) in groups.iter().enumerate() {
            for &i in grp {
                g[i] = c;
            }
        }
        g
    };
    let cc = sys.cross_coupling(&group_of);
    if cc > 0.0 {
        notes.push(format!(
            "damping coupling between clusters (largest {cc:.2e} of the largest diagonal term) is ignored: the bound holds for the cluster-decoupled model"
        ));
    }
    Ok(FlexReduction {
        realization: block_diag(&blocks, sys.n_outputs(), sys.n_inputs()),
        state_names: names,
        states,
        mode_costs: vec![],
        error_bound: Some(bound),
        bound_kind: super::BoundKind::Rigorous,
        lyapunov_residual: Some(resid),
        clusters: infos,
        notes,
    })
}

/// Parallel connection of realizations (block-diagonal `A`).
pub(crate) fn block_diag(blocks: &[Realization], p: usize, m: usize) -> Realization {
    let n: usize = blocks.iter().map(|b| b.A.nrows()).sum();
    let mut out = Realization {
        A: Mat::zeros(n, n),
        B: Mat::zeros(n, m),
        C: Mat::zeros(p, n),
        D: Mat::zeros(p, m),
    };
    let mut o = 0;
    for b in blocks {
        let k = b.A.nrows();
        out.A.as_mut().submatrix_mut(o, o, k, k).copy_from(&b.A);
        out.B.as_mut().submatrix_mut(o, 0, k, m).copy_from(&b.B);
        out.C.as_mut().submatrix_mut(0, o, p, k).copy_from(&b.C);
        out.D = &out.D + &b.D;
        o += k;
    }
    out
}

/// Dispatch on the method; with `residualize`, make the static gain exact.
pub(crate) fn run(sys: &ModalSystem, spec: &ReductionSpec) -> Result<FlexReduction> {
    let mut fr = match spec.method {
        Method::ModalCost => modal_cost(sys, spec),
        Method::Balanced => balanced(sys, spec),
        Method::ModalBalanced => modal_balanced(sys, spec),
        Method::SubsystemBalanced => subsystem_balanced(sys, spec),
    }?;
    if spec.residualize {
        exact_static_gain(sys, &mut fr)?;
    }
    Ok(fr)
}

/// Residualisation keeps the static gain in exact arithmetic; in floating
/// point, singular perturbation in balanced coordinates loses it on channels
/// much smaller than the largest (balanced states below `1e-10 sigma_1` are
/// truncated, and the balancing projections are ill-conditioned for small
/// Hankel values). Correct the feedthrough by the remainder
/// `delta = G_flex(0) - G_r(0)`, with `G_flex(0) = c_q Omega^-2 b` (exact) and
/// `G_r(0) = D_r - C_r A_r^-1 B_r`, and widen the bound by `|delta|_2`
/// (`|G - G_r - delta|_inf <= |G - G_r|_inf + |delta|_2`).
fn exact_static_gain(sys: &ModalSystem, fr: &mut FlexReduction) -> Result<()> {
    let (p, m) = (sys.n_outputs(), sys.n_inputs());
    let r = &fr.realization;
    let target = sys.flex_dc_gain();
    let mut Gr = r.D.clone();
    if r.A.nrows() > 0 {
        let X = r.A.partial_piv_lu().solve(&r.B);
        Gr -= &r.C * &X;
    }
    let delta = Mat::<f64>::from_fn(p, m, |i, j| target[(i, j)] - Gr[(i, j)]);
    if delta.norm_l2().is_nan() {
        return Err(Error::numerical(
            "residualisation",
            "the reduced elastic state matrix is singular",
        ));
    }
    let d2 = delta
        .singular_values()
        .map(|v| v.into_iter().fold(0.0, f64::max))
        .unwrap_or(f64::NAN);
    fr.realization.D = &fr.realization.D + &delta;
    if let Some(b) = &mut fr.error_bound {
        *b += d2;
    }
    let gmax = (0..p)
        .flat_map(|i| (0..m).map(move |j| (i, j)))
        .map(|(i, j)| target[(i, j)].abs())
        .fold(0.0, f64::max);
    if d2 > 1e-12 * gmax {
        fr.notes.push(format!(
            "static gain made exact: feedthrough corrected by {d2:.3e} (2-norm; {:.1e} of the largest static gain), added to the bound",
            d2 / gmax.max(f64::MIN_POSITIVE)
        ));
    }
    Ok(())
}
