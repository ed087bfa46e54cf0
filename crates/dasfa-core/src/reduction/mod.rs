//! Model reduction (docs/theory.md sections 6 and 8).
//!
//! Component level (before assembly) lives in [`crate::model`]
//! (`modes = {...}` per component). System level, here, works on a linear
//! model split exactly into rigid-body modes (always kept) and elastic modes
//! ([`modal::modal_system`]), with four methods ([`Method`]):
//!
//! - `modal_cost` (Skelton): each mode's share of the output energy
//!   `V = tr(C P C^T)`, from the exact controllability Gramian `P`;
//! - `balanced`: exact square-root balanced truncation of the elastic part,
//!   bound `|G - G_r|_inf <= 2 sum_(k>r) sigma_k`;
//! - `modal_balanced`: the O(n) diagonal Gramians of lightly damped modes,
//!   `gamma_i = |b_i| |C_i|_F / (4 zeta_i omega_i)`;
//! - `subsystem_balanced`: modes grouped by frequency closeness, each group
//!   balanced exactly, Hankel values ranked across groups.
//!
//! The cut never splits a mode's pair of states; `residualize` keeps the
//! elastic static gain (singular perturbation for the balanced methods, static
//! correction for the modal ones). Every reduction comes with a
//! [`ReductionReport`]: the value of every state with the cut marked, the
//! bound, and the error measured from frequency responses.
//!
//! [`completeness`] checks the component-level selection against the usual
//! 90 % per-axis target and says which modes (or which FE run) would raise it.
#![allow(non_snake_case)]

pub mod completeness;
mod gramian;
mod methods;
pub mod modal;
mod response;
mod spec;

pub use completeness::{completeness_shortfalls, CompletenessShortfall, COMPLETENESS_TARGET};
pub(crate) use gramian::{balance, gramians_dense};
pub use methods::{CLUSTER_CAP, KAPPA_TOL};
pub use modal::{modal_system, ModalSystem};
pub use response::{frequency_grid, MeasuredError, PairError};
pub use spec::{parse_options, parse_spec};

use std::fmt::Write as _;

use nalgebra::DMatrix;
use serde::Serialize;

use crate::error::Result;
use crate::linear::StateSpace;

/// A system-level reduction method (model.toml `[reduction] method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Modal cost (Skelton): rank modes by their share of the output energy.
    ModalCost,
    /// Exact square-root balanced truncation of the elastic part.
    Balanced,
    /// Approximate (diagonal-Gramian) balancing of lightly damped modes, O(n).
    ModalBalanced,
    /// Exact balancing of groups of close modes, ranked across groups.
    SubsystemBalanced,
}

impl Method {
    /// All methods, in the order of the comparison table.
    pub const ALL: [Method; 4] = [
        Method::ModalCost,
        Method::Balanced,
        Method::ModalBalanced,
        Method::SubsystemBalanced,
    ];

    /// The model.toml spelling.
    pub fn name(self) -> &'static str {
        match self {
            Method::ModalCost => "modal_cost",
            Method::Balanced => "balanced",
            Method::ModalBalanced => "modal_balanced",
            Method::SubsystemBalanced => "subsystem_balanced",
        }
    }

    /// Parse the model.toml spelling.
    pub fn from_name(s: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == s)
    }
}

/// Where to cut.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cut {
    /// Total order of the reduced model (states, the rigid-body ones included),
    /// rounded up to keep mode pairs whole.
    Order(usize),
    /// Keep mode pairs whose leading value (Hankel value, approximate Hankel
    /// value or modal cost) exceeds `tolerance` times the largest.
    Tolerance(f64),
}

/// A validated `[reduction]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct ReductionSpec {
    /// The method.
    pub method: Method,
    /// Order or tolerance.
    pub cut: Cut,
    /// `subsystem_balanced`: link neighbouring modes whose relative frequency
    /// gap `(w_j - w_i) / w_i` is at most this; `None`: link when
    /// `w_j - w_i <= KAPPA_TOL (zeta_i w_i + zeta_j w_j)`.
    pub cluster_tolerance: Option<f64>,
    /// Keep the elastic static gain.
    pub residualize: bool,
}

/// One elastic state in the ranking.
#[derive(Debug, Clone, Serialize)]
pub struct StateValue {
    /// Hankel singular value, approximate Hankel value, or modal cost (per state).
    pub value: f64,
    /// Kept by the cut.
    pub kept: bool,
    /// The elastic mode (1-based, ascending frequency) that dominates the state.
    pub mode: Option<usize>,
    /// That mode's frequency, Hz.
    pub frequency_hz: Option<f64>,
    /// The cluster (1-based), for `subsystem_balanced`.
    pub cluster: Option<usize>,
}

/// One elastic mode's modal cost (Skelton), `modal_cost` only.
#[derive(Debug, Clone, Serialize)]
pub struct ModeCost {
    /// The elastic mode (1-based, ascending frequency).
    pub mode: usize,
    /// Its frequency, Hz.
    pub frequency_hz: f64,
    /// Its cost `V_i = sum over its two states s of [P C^T C]_ss`, in
    /// (output unit)^2 per (input unit)^2 per second (the H2 norm squared of
    /// its share of the output energy, unit output weights).
    pub cost: f64,
    /// `V_i / tr(C P C^T)`: its share of the elastic part's output energy.
    pub fraction: f64,
    /// Kept by the cut.
    pub kept: bool,
}

/// One group of `subsystem_balanced`.
#[derive(Debug, Clone, Serialize)]
pub struct ClusterInfo {
    /// Elastic modes (1-based).
    pub modes: Vec<usize>,
    /// Lowest frequency, Hz.
    pub f_min_hz: f64,
    /// Highest frequency, Hz.
    pub f_max_hz: f64,
    /// Balanced states kept from it.
    pub states_kept: usize,
    /// A piece of a band of linked modes larger than [`CLUSTER_CAP`], split at
    /// its widest gaps.
    pub split_from_band: bool,
}

/// What the ranked values of a reduction are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ValueKind {
    /// Hankel singular values of the (exact) Gramians.
    HankelSingularValue,
    /// Hankel singular values of the modal (approximate) Gramians.
    ApproximateHankelSingularValue,
    /// Modal costs (Skelton).
    ModalCost,
}

/// How far the reduction's H-infinity error bound can be trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundKind {
    /// `2 sum` of the discarded exact Hankel values: a proven bound.
    Rigorous,
    /// From approximate Hankel values: an estimate.
    Estimate,
    /// No bound (modal cost truncation).
    None,
}

/// The `as_str` / `Display` / `== "text"` of a unit enum, by its JSON name.
macro_rules! named_kind {
    ($t:ty, $($v:ident => $s:literal),+ $(,)?) => {
        impl $t {
            /// The name written in the JSON outputs.
            pub fn as_str(self) -> &'static str {
                match self { $(Self::$v => $s),+ }
            }
        }
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.pad(self.as_str())
            }
        }
        impl PartialEq<&str> for $t {
            fn eq(&self, other: &&str) -> bool {
                self.as_str() == *other
            }
        }
    };
}
named_kind!(ValueKind,
    HankelSingularValue => "hankel_singular_value",
    ApproximateHankelSingularValue => "approximate_hankel_singular_value",
    ModalCost => "modal_cost",
);
named_kind!(BoundKind, Rigorous => "rigorous", Estimate => "estimate", None => "none");

/// What a reduction did and what it cost.
#[derive(Debug, Clone, Serialize)]
pub struct ReductionReport {
    /// The method.
    pub method: Method,
    /// What the values are: `hankel_singular_value`,
    /// `approximate_hankel_singular_value` or `modal_cost`.
    pub value_kind: ValueKind,
    /// Order asked for, if any.
    pub order_requested: Option<usize>,
    /// Tolerance asked for, if any.
    pub tolerance: Option<f64>,
    /// Static correction applied.
    pub residualize: bool,
    /// States of the full model.
    pub n_full_states: usize,
    /// Rigid-body states (2 per rigid mode), always kept.
    pub n_rigid_states: usize,
    /// States of the reduced model.
    pub order: usize,
    /// The rigid-body modes (dominant coordinate of each).
    pub rigid_modes: Vec<String>,
    /// Every elastic state, ranked (descending value), cut marked by `kept`.
    /// For `modal_cost` the states come in their mode's rank (descending
    /// mode cost) and each `value` is the state's own diagonal entry of
    /// `P C^T C`, so the pair sums are the `mode_costs`.
    pub states: Vec<StateValue>,
    /// `modal_cost`: every elastic mode's cost, ranked as the cut ranks them
    /// (descending cost); empty for the other methods.
    pub mode_costs: Vec<ModeCost>,
    /// Elastic states kept (the cut is after this many in `states`).
    pub cut_after: usize,
    /// Bound on the H-infinity error: `2 sum` of discarded Hankel values.
    pub error_bound: Option<f64>,
    /// `rigorous` (exact Hankel values), `estimate` (approximate ones) or `none`.
    pub bound_kind: BoundKind,
    /// Largest relative Lyapunov residual of the Gramians used.
    pub lyapunov_residual: Option<f64>,
    /// The groups of `subsystem_balanced`.
    pub clusters: Vec<ClusterInfo>,
    /// Measured error.
    pub measured: Option<MeasuredError>,
    /// Wall time of the reduction (without the error measurement), s.
    pub seconds: f64,
    /// Remarks (rounding of the order, ignored couplings, ...).
    pub notes: Vec<String>,
}

impl ReductionReport {
    /// The value of the first dropped item in the ranking: for `modal_cost`
    /// the largest cost among the dropped modes ([`ModeCost::cost`]), for
    /// the balanced methods the largest dropped (approximate) Hankel value
    /// (output unit per input unit). `None` when nothing is dropped.
    pub fn largest_dropped_value(&self) -> Option<f64> {
        if self.method == Method::ModalCost {
            self.mode_costs.iter().find(|m| !m.kept).map(|m| m.cost)
        } else {
            self.states.get(self.cut_after).map(|s| s.value)
        }
    }

    /// Notes about the order: rounded up to keep a mode's pair of states,
    /// or above the model's states (all kept).
    pub fn order_notes(&self) -> impl Iterator<Item = &String> {
        self.notes.iter().filter(|n| n.starts_with("order "))
    }
}

/// A reduced model and its report.
#[derive(Debug, Clone)]
pub struct Reduction {
    /// The reduced model: rigid-body states `[eta_r; eta_r']` first, then the
    /// reduced elastic states.
    pub model: StateSpace,
    /// The report.
    pub report: ReductionReport,
    flex: modal::Realization,
}

impl Reduction {
    /// Measure the error against `sys` (on `[f_min, f_max]` Hz, or the default
    /// grid 0.01 Hz to 10x the highest kept mode) and store it in the report.
    pub fn measure(
        &mut self,
        sys: &ModalSystem,
        grid: Option<(f64, f64)>,
    ) -> Result<&MeasuredError> {
        let m = response::measure(sys, &self.flex, grid)?;
        Ok(self.report.measured.insert(m))
    }

    /// `sigma_max` of `G(jw) - G_r(jw)` at `w` rad/s (tests).
    pub fn error_at(&self, sys: &ModalSystem, w: f64) -> Result<f64> {
        let full = response::flex_response(sys, w)?;
        let red = response::realization_response(&self.flex, w);
        let d = &full - &red;
        Ok(d.singular_values()
            .map(|v| v.into_iter().fold(0.0, f64::max))
            .unwrap_or(f64::NAN))
    }

    /// The Hankel values (or approximate values / costs) in ranked order.
    pub fn values(&self) -> Vec<f64> {
        self.report.states.iter().map(|s| s.value).collect()
    }
}

/// Reduce `sys` as `spec` says (no error measurement; see [`Reduction::measure`]).
pub fn reduce(sys: &ModalSystem, spec: &ReductionSpec) -> Result<Reduction> {
    let t0 = std::time::Instant::now();
    let fr = methods::run(sys, spec)?;
    let seconds = t0.elapsed().as_secs_f64();
    let nr = sys.n_rigid;
    let (p, m) = (sys.n_outputs(), sys.n_inputs());
    let k = fr.realization.A.nrows();
    let n = 2 * nr + k;
    let mut A = DMatrix::zeros(n, n);
    let mut B = DMatrix::zeros(n, m);
    let mut C = DMatrix::zeros(p, n);
    let mut D = DMatrix::from_fn(p, m, |i, j| sys.d[(i, j)] + fr.realization.D[(i, j)]);
    for i in 0..nr {
        A[(i, nr + i)] = 1.0;
        for u in 0..m {
            B[(nr + i, u)] = sys.rigid_b[(i, u)];
        }
        for y in 0..p {
            C[(y, i)] = sys.rigid_cq[(y, i)];
            C[(y, nr + i)] = sys.rigid_cv[(y, i)];
        }
    }
    let o = 2 * nr;
    for i in 0..k {
        for j in 0..k {
            A[(o + i, o + j)] = fr.realization.A[(i, j)];
        }
        for u in 0..m {
            B[(o + i, u)] = fr.realization.B[(i, u)];
        }
        for y in 0..p {
            C[(y, o + i)] = fr.realization.C[(y, i)];
        }
    }
    for x in D.iter_mut() {
        if x.abs() < f64::MIN_POSITIVE {
            *x = 0.0;
        }
    }
    let mut state_names: Vec<String> = sys.rigid_names.iter().map(|s| format!("q:{s}")).collect();
    state_names.extend(sys.rigid_names.iter().map(|s| format!("qdot:{s}")));
    state_names.extend(fr.state_names);
    let (order_requested, tolerance) = match spec.cut {
        Cut::Order(o) => (Some(o), None),
        Cut::Tolerance(t) => (None, Some(t)),
    };
    let cut_after = fr.states.iter().filter(|s| s.kept).count();
    let report = ReductionReport {
        method: spec.method,
        value_kind: match spec.method {
            Method::ModalCost => ValueKind::ModalCost,
            Method::ModalBalanced => ValueKind::ApproximateHankelSingularValue,
            _ => ValueKind::HankelSingularValue,
        },
        order_requested,
        tolerance,
        residualize: spec.residualize,
        n_full_states: 2 * (nr + sys.n_flex()),
        n_rigid_states: 2 * nr,
        order: n,
        rigid_modes: sys.rigid_names.clone(),
        states: fr.states,
        mode_costs: fr.mode_costs,
        cut_after,
        // a model without discarded states has bound 0, not an empty sum's -0
        error_bound: fr.error_bound.map(methods::plus_zero),
        bound_kind: fr.bound_kind,
        lyapunov_residual: fr.lyapunov_residual,
        clusters: fr.clusters,
        measured: None,
        seconds,
        notes: fr.notes,
    };
    Ok(Reduction {
        model: StateSpace {
            A,
            B,
            C,
            D,
            input_names: sys.input_names.clone(),
            output_names: sys.output_names.clone(),
            state_names,
        },
        report,
        flex: fr.realization,
    })
}

/// Reduce the assembled `model` of `sc` on the channels `opts` (inputs,
/// outputs, translation; [`parse_options`] reads them from model.toml) and
/// measure the error on the default grid. The second-order model is
/// [`crate::linear::SecondOrderModel::from_system`]'s: attitude, translation
/// when kept and spring-less free hinges are the rigid-body coordinates;
/// driven and fixed hinges are locked. Returns the modal system too (for
/// comparisons).
pub fn reduce_assembled(
    sc: &crate::model::Spacecraft,
    model: &crate::assembly::SystemModel,
    opts: &crate::linear::LinearOptions,
    spec: &ReductionSpec,
) -> Result<(ModalSystem, Reduction)> {
    let som = crate::linear::SecondOrderModel::from_system(sc, model, opts)?;
    let sys = modal_system(&som)?;
    let mut red = reduce(&sys, spec)?;
    red.measure(&sys, None)?;
    Ok((sys, red))
}

/// The legend under the per-pair error table of [`format_report`].
pub const PAIR_COLUMNS: &str = "err / peak = max |dG_ij| / max |G_ij| (the figure to read); pointwise rel = max |dG_ij| / |G_ij| at the frequency given, large near the pair's anti-resonances";

fn opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.3e}")).unwrap_or_else(|| "-".into())
}

/// The ranked elastic states with the cut (the balanced methods).
fn format_states(s: &mut String, r: &ReductionReport) {
    let _ = writeln!(s, "   rank  {:<34}  mode  freq [Hz]  cluster", r.value_kind);
    for (k, st) in r.states.iter().enumerate() {
        if k == r.cut_after {
            let _ = writeln!(
                s,
                "   ----- cut: {} elastic states kept, {} dropped -----",
                r.cut_after,
                r.states.len() - r.cut_after
            );
        }
        if k >= r.cut_after + 10 && k + 1 < r.states.len() {
            let _ = writeln!(s, "   ... {} more dropped", r.states.len() - k);
            break;
        }
        let _ = writeln!(
            s,
            "   {:>4}  {:<34.6e}  {:>4}  {:>9}  {}",
            k + 1,
            st.value,
            st.mode.map(|m| m.to_string()).unwrap_or_default(),
            st.frequency_hz
                .map(|f| format!("{f:.4}"))
                .unwrap_or_default(),
            st.cluster.map(|c| c.to_string()).unwrap_or_default()
        );
    }
    if r.cut_after == r.states.len() {
        let _ = writeln!(
            s,
            "   ----- cut: all {} elastic states kept -----",
            r.cut_after
        );
    }
}

/// The ranked mode costs with the cut (`modal_cost`: the cut keeps or drops
/// a mode's two states together, so the ranking is by mode).
fn format_mode_costs(s: &mut String, r: &ReductionReport) {
    let _ = writeln!(
        s,
        "   rank  modal cost (sum of the mode's 2 states)  share of energy  mode  freq [Hz]"
    );
    let kept = r.mode_costs.iter().filter(|m| m.kept).count();
    let n = r.mode_costs.len();
    for (k, m) in r.mode_costs.iter().enumerate() {
        if k == kept {
            let _ = writeln!(
                s,
                "   ----- cut: {kept} modes ({} elastic states) kept, {} dropped -----",
                2 * kept,
                n - kept
            );
        }
        if k >= kept + 10 && k + 1 < n {
            let _ = writeln!(s, "   ... {} more dropped", n - k);
            break;
        }
        let _ = writeln!(
            s,
            "   {:>4}  {:<39.6e}  {:>15.3e}  {:>4}  {:>9.4}",
            k + 1,
            m.cost,
            m.fraction,
            m.mode,
            m.frequency_hz
        );
    }
    if kept == n {
        let _ = writeln!(s, "   ----- cut: all {n} modes kept -----");
    }
}

/// The readable report (what `dasfa build` and `dasfa reduce` print).
pub fn format_report(r: &ReductionReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "reduction `{}`: {} -> {} states ({} rigid-body, always kept){}",
        r.method.name(),
        r.n_full_states,
        r.order,
        r.n_rigid_states,
        if r.residualize { ", residualized" } else { "" }
    );
    if r.states.is_empty() {
        let _ = writeln!(s, "   no elastic modes: the model is its rigid-body part");
    } else if r.method == Method::ModalCost {
        format_mode_costs(&mut s, r);
    } else {
        format_states(&mut s, r);
    }
    let _ = writeln!(
        s,
        "   error bound (H-infinity, {}): {}",
        r.bound_kind,
        opt(r.error_bound)
    );
    if let Some(res) = r.lyapunov_residual {
        let _ = writeln!(s, "   Lyapunov residual (relative): {res:.2e}");
    }
    if !r.clusters.is_empty() {
        let _ = writeln!(
            s,
            "   {} clusters, largest {} modes",
            r.clusters.len(),
            r.clusters.iter().map(|c| c.modes.len()).max().unwrap_or(0)
        );
    }
    if let Some(m) = &r.measured {
        let _ = writeln!(
            s,
            "   measured on {} points, {:.3} to {:.3} Hz: H-infinity error {:.3e} at {:.4} Hz (elastic part peak {:.3e}); static-gain error {:.3e}",
            m.n_points, m.f_min_hz, m.f_max_hz, m.hinf_error, m.hinf_at_hz, m.hinf_flex, m.dc_gain_error
        );
        let _ = writeln!(
            s,
            "   {:<16} {:<16} {:>12} {:>14} {:>11} {:>12} {:>12}",
            "input",
            "output",
            "err / peak",
            "pointwise rel",
            "at [Hz]",
            "max abs err",
            "DC-gain err"
        );
        for p in &m.pairs {
            let _ = writeln!(
                s,
                "   {:<16} {:<16} {:>12} {:>14} {:>11.4} {:>12.3e} {:>12}",
                p.input,
                p.output,
                opt(p.peak_relative_error),
                opt(p.max_relative_error),
                p.at_hz,
                p.max_abs_error,
                opt(p.dc_gain_error)
            );
        }
        let _ = writeln!(s, "   {PAIR_COLUMNS}");
    }
    for n in &r.notes {
        let _ = writeln!(s, "   note: {n}");
    }
    s
}

#[cfg(test)]
mod tests;
