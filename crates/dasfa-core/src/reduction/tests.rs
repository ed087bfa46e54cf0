//! Unit tests of the reduction module against independent references:
//! closed forms, a brute-force Kronecker Lyapunov solve (nalgebra LU), the
//! Lyapunov residuals, and the physical model's own frequency response.
#![allow(non_snake_case)]

use faer::Mat;
use nalgebra::DMatrix;

use super::gramian::{balance, gramians_dense, gramians_modal, lyapunov_residuals, sylvester2};
use super::*;
use crate::io::reduction_json::reduction_json;
use crate::linear::SecondOrderModel;

/// Seeded xorshift in [-1, 1).
pub(crate) struct Rng(u64);
impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

fn random_modal(
    n: usize,
    m: usize,
    p: usize,
    seed: u64,
    f0: f64,
    spread: f64,
    zeta: f64,
) -> ModalSystem {
    let mut r = Rng(seed);
    let mut omega: Vec<f64> = (0..n)
        .map(|k| {
            2.0 * std::f64::consts::PI * f0 * (1.0 + spread * k as f64 * (1.0 + 0.3 * r.next()))
        })
        .collect();
    omega.sort_by(|a, b| a.total_cmp(b));
    let zeta = (0..n).map(|_| zeta * (1.0 + 0.5 * r.next())).collect();
    let b = DMatrix::from_fn(n, m, |_, _| r.next());
    let cq = DMatrix::from_fn(p, n, |_, _| r.next() * 10.0);
    let cv = DMatrix::from_fn(p, n, |_, _| r.next());
    ModalSystem::from_modes(omega, zeta, b, cq, cv).unwrap()
}

fn spec(method: Method, cut: Cut) -> ReductionSpec {
    ReductionSpec {
        method,
        cut,
        cluster_tolerance: None,
        residualize: false,
    }
}

fn to_na(a: &Mat<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)])
}

/// Brute force: (I (x) A + A (x) I) vec P = -vec(B B^T), by nalgebra LU.
fn lyap_kron(A: &DMatrix<f64>, W: &DMatrix<f64>) -> DMatrix<f64> {
    let n = A.nrows();
    let I = DMatrix::<f64>::identity(n, n);
    let K = I.kronecker(A) + A.kronecker(&I);
    let rhs = -DMatrix::from_column_slice(n * n, 1, W.as_slice());
    let x = K.lu().solve(&rhs).unwrap();
    DMatrix::from_column_slice(n, n, x.as_slice())
}

fn hsv_from_gramians(P: &DMatrix<f64>, Q: &DMatrix<f64>) -> Vec<f64> {
    // sigma^2 = eig(P Q) = eig(L^T Q L), P = L L^T
    let L = P.clone().cholesky().unwrap().l();
    let Mx = L.transpose() * Q * &L;
    let mut e: Vec<f64> = nalgebra::SymmetricEigen::new((&Mx + Mx.transpose()) * 0.5)
        .eigenvalues
        .iter()
        .map(|x| x.max(0.0).sqrt())
        .collect();
    e.sort_by(|a, b| b.total_cmp(a));
    e
}

#[test]
fn sylvester2_solves() {
    let E = [[0.3, 1.0], [-2.0, -0.1]];
    let F = [[-0.5, 0.2], [0.0, -1.5]];
    let G = [[1.0, 2.0], [3.0, 4.0]];
    let X = sylvester2(&E, &F, &G).unwrap();
    for r in 0..2 {
        for c in 0..2 {
            let mut v = G[r][c];
            for k in 0..2 {
                v += E[r][k] * X[k][c] + X[r][k] * F[k][c];
            }
            assert!(v.abs() < 1e-14, "{v}");
        }
    }
}

#[test]
fn controllability_blocks_match_closed_form() {
    // docs/theory.md section 8.1: Wc_ij in [q; q'] coordinates; ours are in
    // [w q; q'], i.e. diag(w_i, 1) Wc_ij diag(w_j, 1).
    let sys = random_modal(6, 2, 2, 7, 1.0, 0.05, 0.01);
    let all: Vec<usize> = (0..6).collect();
    let (P, _) = gramians_modal(&sys, &all).unwrap();
    for i in 0..6 {
        for j in 0..6 {
            let (wi, wj, zi, zj) = (sys.omega[i], sys.omega[j], sys.zeta[i], sys.zeta[j]);
            let bb: f64 = (0..2).map(|u| sys.b[(i, u)] * sys.b[(j, u)]).sum();
            let D = (wi * wi - wj * wj).powi(2)
                + 4.0 * zi * zj * wi * wj * (wi * wi + wj * wj)
                + 4.0 * (zi * zi + zj * zj) * wi * wi * wj * wj;
            let W = [
                [2.0 * (zi * wi + zj * wj), wi * wi - wj * wj],
                [-(wi * wi - wj * wj), 2.0 * wi * wj * (zj * wi + zi * wj)],
            ];
            let s = [[wi * wj, wi], [wj, 1.0]];
            for r in 0..2 {
                for c in 0..2 {
                    let want = bb / D * W[r][c] * s[r][c];
                    let got = P[(2 * i + r, 2 * j + c)];
                    assert!(
                        (got - want).abs() <= 1e-12 * P.norm_max(),
                        "P[{i},{j}][{r},{c}] = {got}, closed form {want}"
                    );
                }
            }
        }
    }
}

#[test]
fn single_mode_rate_output_closed_form() {
    // G(s) = c b s / (s^2 + 2 z w s + w^2): both Hankel values |b||c| / (4 z w).
    let (w, z, b, c) = (2.0 * std::f64::consts::PI * 3.0, 0.02, 1.7, 0.6);
    let sys = ModalSystem::from_modes(
        vec![w],
        vec![z],
        DMatrix::from_element(1, 1, b),
        DMatrix::zeros(1, 1),
        DMatrix::from_element(1, 1, c),
    )
    .unwrap();
    let red = reduce(&sys, &spec(Method::Balanced, Cut::Order(2))).unwrap();
    let want = b * c / (4.0 * z * w);
    for v in red.values() {
        assert!((v - want).abs() < 1e-12 * want, "{v} vs {want}");
    }
    // the O(n) approximation is exact for rate outputs
    let red = reduce(&sys, &spec(Method::ModalBalanced, Cut::Order(2))).unwrap();
    assert!((red.values()[0] - want).abs() < 1e-12 * want);
}

#[test]
fn gramians_match_kronecker_solve_with_coupled_damping() {
    let mut sys = random_modal(4, 2, 3, 11, 0.8, 0.3, 0.02);
    let mut Z = DMatrix::from_fn(4, 4, |i, j| {
        if i == j {
            2.0 * sys.zeta[i] * sys.omega[i]
        } else {
            0.0
        }
    });
    Z[(0, 1)] = 0.02;
    Z[(1, 0)] = 0.02;
    Z[(2, 3)] = -0.05;
    Z[(3, 2)] = -0.05;
    sys.coupling = Some(Z);
    let all: Vec<usize> = (0..4).collect();
    let real = sys.realization(&all);
    let (P, Q) = gramians_dense(&real).unwrap();
    let A = to_na(&real.A);
    let B = to_na(&real.B);
    let C = to_na(&real.C);
    let Pk = lyap_kron(&A, &(&B * B.transpose()));
    let Qk = lyap_kron(&A.transpose(), &(C.transpose() * &C));
    assert!(
        (to_na(&P) - &Pk).amax() < 1e-10 * Pk.amax(),
        "P differs by {:e}",
        (to_na(&P) - &Pk).amax()
    );
    assert!((to_na(&Q) - &Qk).amax() < 1e-10 * Qk.amax());
    let want = hsv_from_gramians(&Pk, &Qk);
    let red = reduce(&sys, &spec(Method::Balanced, Cut::Order(4))).unwrap();
    let got = red.values();
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() < 1e-9 * want[0], "{g} vs {w}");
    }
}

#[test]
fn larger_model_lyapunov_residuals() {
    // 100 modes (200 states), decoupled and with damping coupling.
    let sys = random_modal(100, 3, 4, 3, 0.5, 0.04, 0.01);
    let all: Vec<usize> = (0..100).collect();
    let real = sys.realization(&all);
    let (P, Q) = gramians_modal(&sys, &all).unwrap();
    let (rp, rq) = lyapunov_residuals(&real, &P, &Q);
    assert!(rp < 1e-14 && rq < 1e-14, "{rp:e} {rq:e}");
    let (P2, Q2) = gramians_dense(&real).unwrap();
    assert!((&P2 - &P).norm_max() < 1e-9 * P.norm_max());
    assert!((&Q2 - &Q).norm_max() < 1e-9 * Q.norm_max());
    let mut c = sys.clone();
    let mut Z = DMatrix::from_fn(100, 100, |i, j| {
        if i == j {
            2.0 * sys.zeta[i] * sys.omega[i]
        } else {
            0.0
        }
    });
    let mut r = Rng(5);
    for i in 0..100 {
        for j in 0..i {
            let v = 0.002 * r.next() * (Z[(i, i)] * Z[(j, j)]).sqrt();
            Z[(i, j)] = v;
            Z[(j, i)] = v;
        }
    }
    c.coupling = Some(Z);
    let real = c.realization(&all);
    let (P, Q) = gramians_dense(&real).unwrap();
    let (rp, rq) = lyapunov_residuals(&real, &P, &Q);
    assert!(rp < 1e-11 && rq < 1e-11, "{rp:e} {rq:e}");
    let bal = balance(&real, &P, &Q).unwrap();
    assert!(bal.hsv.windows(2).all(|w| w[0] >= w[1]));
}

/// Measured H-infinity error on a grid dense around every mode.
fn hinf_on_dense_grid(sys: &ModalSystem, red: &Reduction) -> f64 {
    let mut e = 0.0f64;
    for &w in &sys.omega {
        for k in -20..=20 {
            let ww = w * (1.0 + 0.0005 * k as f64);
            e = e.max(red.error_at(sys, ww).unwrap());
        }
    }
    for k in 0..400 {
        let ww = 0.01 * 10f64.powf(k as f64 / 80.0);
        e = e.max(red.error_at(sys, ww).unwrap());
    }
    e
}

#[test]
fn balanced_error_within_bound_and_above_next_value() {
    let sys = random_modal(30, 2, 2, 21, 0.3, 0.15, 0.01);
    for r in [4usize, 10, 20, 40] {
        for residualize in [false, true] {
            let mut s = spec(Method::Balanced, Cut::Order(r));
            s.residualize = residualize;
            let red = reduce(&sys, &s).unwrap();
            let bound = red.report.error_bound.unwrap();
            let e = hinf_on_dense_grid(&sys, &red);
            let next = red.values()[red.report.cut_after];
            assert!(
                e <= bound * (1.0 + 1e-9),
                "r {r} res {residualize}: error {e:e} > bound {bound:e}"
            );
            assert!(
                e >= next * (1.0 - 1e-3),
                "r {r}: error {e:e} below sigma_r+1 {next:e}"
            );
            if residualize {
                let dc = response::dc_gain(&red.flex).unwrap();
                let full = sys.flex_dc_gain();
                assert!(
                    (dc - &full).amax() < 1e-8 * full.amax(),
                    "static gain not kept"
                );
            }
        }
    }
}

#[test]
fn subsystem_bound_holds_and_modal_methods_run() {
    let sys = random_modal(40, 2, 2, 33, 0.5, 0.02, 0.005);
    for m in Method::ALL {
        let red = reduce(&sys, &spec(m, Cut::Order(16))).unwrap();
        assert_eq!(red.model.n_states(), 16, "{m:?}");
        if m == Method::SubsystemBalanced {
            let e = hinf_on_dense_grid(&sys, &red);
            let b = red.report.error_bound.unwrap();
            assert!(e <= b * (1.0 + 1e-9), "{e:e} > {b:e}");
        }
    }
    // modal costs add up to the output energy tr(C P C^T)
    let all: Vec<usize> = (0..40).collect();
    let real = sys.realization(&all);
    let (P, _) = gramians_modal(&sys, &all).unwrap();
    let v = (&real.C * &P * real.C.transpose())
        .diagonal()
        .column_vector()
        .iter()
        .sum::<f64>();
    let red = reduce(&sys, &spec(Method::ModalCost, Cut::Order(16))).unwrap();
    let s: f64 = red.values().iter().sum();
    assert!((s - v).abs() < 1e-10 * v.abs());
}

#[test]
fn rigid_split_reproduces_physical_response() {
    // a free body (1 rotation) with two coupled appendage-like coordinates.
    let M = DMatrix::from_row_slice(3, 3, &[10.0, 1.2, -0.7, 1.2, 1.0, 0.0, -0.7, 0.0, 1.0]);
    let K = DMatrix::from_row_slice(3, 3, &[0.0, 0.0, 0.0, 0.0, 40.0, 0.0, 0.0, 0.0, 90.0]);
    let D = DMatrix::from_row_slice(3, 3, &[0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.3]);
    let som = SecondOrderModel {
        M: M.clone(),
        D: D.clone(),
        K: K.clone(),
        B_u: DMatrix::from_row_slice(3, 1, &[1.0, 0.0, 0.0]),
        C_q: DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        C_v: DMatrix::from_row_slice(2, 3, &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]),
        C_a: DMatrix::from_row_slice(2, 3, &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        dof_names: vec!["phi".into(), "eta1".into(), "eta2".into()],
        input_names: vec!["torque".into()],
        output_names: vec!["attitude".into(), "rate".into()],
        n_rigid: 1,
    };
    let sys = modal_system(&som).unwrap();
    assert_eq!(sys.n_rigid, 1);
    assert!(sys.coupling.is_some(), "non-proportional damping expected");
    let full = reduce(&sys, &spec(Method::Balanced, Cut::Order(6))).unwrap();
    for w in [0.3, 2.0, 6.5, 9.4, 30.0] {
        // physical, in real arithmetic: [[K - w^2 M, -w D], [w D, K - w^2 M]] [x_re; x_im] = [B; 0]
        let s = nalgebra::Complex::new(0.0, w);
        let Kd = &K - &M * (w * w);
        let mut big = DMatrix::zeros(6, 6);
        big.view_mut((0, 0), (3, 3)).copy_from(&Kd);
        big.view_mut((3, 3), (3, 3)).copy_from(&Kd);
        big.view_mut((0, 3), (3, 3)).copy_from(&(-&D * w));
        big.view_mut((3, 0), (3, 3)).copy_from(&(&D * w));
        let mut rhs = DMatrix::zeros(6, 1);
        rhs[(0, 0)] = 1.0;
        let x = big.lu().solve(&rhs).unwrap();
        let q0 = nalgebra::Complex::new(x[0], x[3]);
        let g_att = q0;
        let g_rate = q0 * s;
        // ours: full-order reduced model evaluated by its state space
        let ss = &full.model;
        let n = ss.n_states();
        let Ai = DMatrix::from_fn(n, n, |i, j| if i == j { s } else { nalgebra::Complex::new(0.0, 0.0) } - nalgebra::Complex::new(ss.A[(i, j)], 0.0));
        let x = Ai
            .lu()
            .solve(&ss.B.map(|v| nalgebra::Complex::new(v, 0.0)))
            .unwrap();
        let y = ss.C.map(|v| nalgebra::Complex::new(v, 0.0)) * x
            + ss.D.map(|v| nalgebra::Complex::new(v, 0.0));
        assert!(
            (y[0] - g_att).norm() < 1e-9 * g_att.norm(),
            "w {w}: {} vs {}",
            y[0],
            g_att
        );
        assert!(
            (y[1] - g_rate).norm() < 1e-9 * g_rate.norm(),
            "w {w}: {} vs {}",
            y[1],
            g_rate
        );
    }
    // a damped rigid coordinate is refused with a clear message
    let mut bad = som.clone();
    bad.D[(0, 0)] = 0.1;
    let e = modal_system(&bad).unwrap_err().to_string();
    assert!(e.contains("`phi`") && e.contains("damping"), "{e}");
}

#[test]
fn undamped_mode_is_a_clear_error() {
    let sys = ModalSystem::from_modes(
        vec![1.0, 2.0],
        vec![0.01, 0.0],
        DMatrix::from_element(2, 1, 1.0),
        DMatrix::from_element(1, 2, 1.0),
        DMatrix::zeros(1, 2),
    )
    .unwrap();
    let e = reduce(&sys, &spec(Method::Balanced, Cut::Order(2)))
        .unwrap_err()
        .to_string();
    assert!(e.contains("elastic mode 2") && e.contains("damping"), "{e}");
}

#[test]
fn order_rules() {
    let sys = random_modal(10, 1, 1, 2, 1.0, 0.3, 0.02);
    let red = reduce(&sys, &spec(Method::Balanced, Cut::Order(5))).unwrap();
    assert_eq!(
        red.model.n_states(),
        6,
        "odd order rounds up to keep the pair"
    );
    assert!(red.report.notes.iter().any(|n| n.contains("rounded up")));
    let red = reduce(&sys, &spec(Method::Balanced, Cut::Tolerance(1e-2))).unwrap();
    let v = red.values();
    let kept = red.report.cut_after;
    assert!(kept.is_multiple_of(2) && v[kept - 2] > 1e-2 * v[0]);
}

#[test]
fn clusters_respect_the_cap_and_one_cluster_is_exact_balancing() {
    // heavy overlap: single linkage would chain everything
    let sys = random_modal(300, 2, 2, 9, 1.0, 0.002, 0.02);
    let (groups, split) = super::methods::clusters(&sys, None);
    assert!(split >= 1);
    let mut seen = vec![0; 300];
    for (g, _) in &groups {
        assert!(g.len() <= CLUSTER_CAP && !g.is_empty());
        for &i in g {
            seen[i] += 1;
        }
    }
    assert!(
        seen.iter().all(|&c| c == 1),
        "every mode in exactly one group"
    );
    // all modes in one group (<= cap): subsystem balancing is exact balancing
    let sys = random_modal(20, 2, 2, 4, 1.0, 0.05, 0.01);
    let mut s = spec(Method::SubsystemBalanced, Cut::Order(12));
    s.cluster_tolerance = Some(10.0);
    let c = reduce(&sys, &s).unwrap();
    assert_eq!(c.report.clusters.len(), 1);
    let e = reduce(&sys, &spec(Method::Balanced, Cut::Order(12))).unwrap();
    for (a, b) in c.values().iter().zip(e.values()).take(20) {
        assert!((a - b).abs() <= 1e-10 * e.values()[0]);
    }
}

/// Regression (issue 10): `modal_cost` printed one state's diagonal entry of
/// `P C^T C` as "largest dropped value" and ranked its states out of order.
/// Mode costs are the pair sums, ranked as the cut ranks them.
#[test]
fn modal_cost_reports_mode_costs_ranked_as_the_cut() {
    let sys = random_modal(30, 2, 3, 11, 0.4, 0.3, 0.01);
    let red = reduce(&sys, &spec(Method::ModalCost, Cut::Order(12))).unwrap();
    let r = &red.report;
    assert_eq!(r.mode_costs.len(), 30);
    // each mode's cost is the sum of its two states' entries, independently
    // summed here from the per-state list
    for mc in &r.mode_costs {
        let s: f64 = r
            .states
            .iter()
            .filter(|st| st.mode == Some(mc.mode))
            .map(|st| st.value)
            .sum();
        assert!(
            (s - mc.cost).abs() <= 1e-12 * mc.cost.abs(),
            "mode {}",
            mc.mode
        );
    }
    // descending, kept first: 6 modes for order 12 (no rigid modes here)
    assert!(r.mode_costs.windows(2).all(|w| w[0].cost >= w[1].cost));
    let kept: Vec<bool> = r.mode_costs.iter().map(|m| m.kept).collect();
    assert_eq!(kept.iter().filter(|k| **k).count(), 6);
    assert!(kept[..6].iter().all(|k| *k) && kept[6..].iter().all(|k| !*k));
    // the largest dropped value is the 7th mode's cost, not a state entry
    let seventh = r.mode_costs[6].cost;
    assert_eq!(r.largest_dropped_value(), Some(seventh));
    let dropped_max = r
        .mode_costs
        .iter()
        .filter(|m| !m.kept)
        .map(|m| m.cost)
        .fold(f64::MIN, f64::max);
    assert_eq!(seventh, dropped_max);
    // shares add up to 1
    let share: f64 = r.mode_costs.iter().map(|m| m.fraction).sum();
    assert!((share - 1.0).abs() < 1e-12);
    // the printed ranking is the mode ranking, in decreasing order
    let text = format_report(r);
    let printed: Vec<f64> = text
        .lines()
        .filter_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w.len() == 5 && w[0].parse::<usize>().is_ok())
                .then(|| w[1].parse::<f64>().ok())
                .flatten()
        })
        .collect();
    assert!(printed.len() >= 7, "{text}");
    assert!(printed.windows(2).all(|w| w[0] >= w[1]), "{text}");
    assert!(
        text.contains("----- cut: 6 modes (12 elastic states) kept, 24 dropped -----"),
        "{text}"
    );
    // model.json carries them
    let j = reduction_json(&red);
    assert_eq!(j["mode_costs"].as_array().unwrap().len(), 30);
    assert_eq!(j["mode_costs"][6]["cost"].as_f64(), Some(seventh));
}

/// Regression (issue 10): a model without elastic modes reported a bound of
/// `-0.000e0` (an empty sum is -0.0) and cut `order` silently.
#[test]
fn no_elastic_modes_bound_is_zero_and_the_order_cut_is_noted() {
    let sys = ModalSystem::from_modes(
        vec![],
        vec![],
        DMatrix::zeros(0, 1),
        DMatrix::zeros(2, 0),
        DMatrix::zeros(2, 0),
    )
    .unwrap();
    for m in Method::ALL {
        let red = reduce(&sys, &spec(m, Cut::Order(4))).unwrap();
        let r = &red.report;
        assert_eq!(r.order, 0, "{m:?}");
        if let Some(b) = r.error_bound {
            assert!(b == 0.0 && b.is_sign_positive(), "{m:?}: {b:e}");
        }
        let text = format_report(r);
        assert!(!text.contains("-0.000e0"), "{text}");
        assert!(
            text.contains("no elastic modes: the model is its rigid-body part"),
            "{text}"
        );
        let notes: Vec<&String> = r.order_notes().collect();
        assert_eq!(
            notes,
            vec!["order 4 exceeds the 0 states of the model; all kept"],
            "{m:?}"
        );
    }
}
