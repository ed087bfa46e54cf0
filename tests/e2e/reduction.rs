//! Reduction end to end: component completeness on FE-model modes (all
//! modes -> 1, targets reached or a clear error), system-level methods on
//! an assembled spacecraft (bounds, static gain, model.json), and the
//! dense-frequency model where cluster balancing beats the O(n) formula.
#![allow(non_snake_case, clippy::needless_range_loop)]

use dasfa_core::assembly::{system_modes, Assembler};
use dasfa_core::io::reduction_json::reduction_json;
use dasfa_core::linear::{
    frequency_response, InputSpec, LinearOptions, OutputSpec, SecondOrderModel, Translation,
};
use dasfa_core::model::{select_modes, selection_report, HingeKind, ModeCriterion};
use dasfa_core::reduction::{
    modal_system, parse_options, reduce, reduce_assembled, Cut, Method, ModalSystem, ReductionSpec,
};
use dasfa_tests::spacecraft::{array_fe, composite_spacecraft};
use nalgebra::{Complex, DMatrix, Vector3};

fn spec(method: Method, cut: Cut, residualize: bool) -> ReductionSpec {
    ReductionSpec {
        method,
        cut,
        cluster_tolerance: None,
        residualize,
    }
}

#[test]
fn completeness_of_all_modes_is_one() {
    // docs/theory.md section 7 item 1, on a lumped-mass FE beam with all its modes.
    let data = array_fe(3.0, 8, 2.0).clamped_modes("array", &[0]);
    let crit = ModeCriterion::default();
    let kept = select_modes(&data, &crit, &Vector3::zeros()).unwrap();
    assert_eq!(kept.len(), data.n_modes());
    let rep = selection_report(&data, &kept, &crit, &Vector3::zeros());
    let all = rep.completeness_all_modes.unwrap();
    for (a, c) in all.iter().enumerate() {
        assert!(
            (c - 1.0).abs() < 1e-10,
            "axis {a}: completeness of all modes {c}"
        );
    }
    assert_eq!(rep.kept_effective_mass_fraction.len(), data.n_modes());
}

#[test]
fn completeness_targets_are_reached_with_an_irreducible_set() {
    let data = array_fe(3.0, 8, 2.0).clamped_modes("array", &[0]);
    let n = data.n_modes();
    for (t, r) in [(0.9, 0.9), (0.95, 0.90), (0.99, 0.95)] {
        let crit = ModeCriterion {
            completeness: Some((t, r)),
            ..Default::default()
        };
        let kept = select_modes(&data, &crit, &Vector3::zeros()).unwrap();
        let rep = selection_report(&data, &kept, &crit, &Vector3::zeros());
        let reached = rep.completeness_reached.unwrap();
        let frac = rep.kept_effective_mass_fraction.clone();
        let target = |a: usize| if a < 3 { t } else { r };
        for a in 0..6 {
            assert!(
                reached[a] >= target(a) - 1e-12,
                "axis {a}: {} < {}",
                reached[a],
                target(a)
            );
        }
        // no kept mode can be dropped
        for (i, f) in frac.iter().enumerate() {
            let fails = (0..6).any(|a| reached[a] - f[a] < target(a) - 1e-12);
            assert!(fails, "mode {} is not needed for ({t}, {r})", kept[i] + 1);
        }
        // and no axis alone needs more than we keep
        let all = selection_report(
            &data,
            &(0..n).collect::<Vec<_>>(),
            &ModeCriterion::default(),
            &Vector3::zeros(),
        );
        for a in 0..6 {
            let mut v: Vec<f64> = all
                .kept_effective_mass_fraction
                .iter()
                .map(|f| f[a])
                .collect();
            v.sort_by(|x, y| y.total_cmp(x));
            let (mut acc, mut need) = (0.0, 0);
            while acc < target(a) - 1e-12 {
                acc += v[need];
                need += 1;
            }
            assert!(kept.len() >= need);
        }
        eprintln!(
            "completeness ({t}, {r}): {} of {n} modes, reached {:.4?}",
            kept.len(),
            reached
        );
    }
}

#[test]
fn unreachable_completeness_names_the_axis() {
    let data = array_fe(3.0, 8, 2.0).clamped_modes("array", &[0]);
    let few = data.select_modes(&[0, 1, 2]);
    let crit = ModeCriterion {
        completeness: Some((0.99, 0.0)),
        ..Default::default()
    };
    let e = select_modes(&few, &crit, &Vector3::zeros()).unwrap_err();
    assert!(
        e.contains("translation axis")
            && e.contains("all 3 modes give")
            && e.contains("extract more modes"),
        "{e}"
    );
}

fn damped_spacecraft(zeta: f64) -> dasfa_core::model::Spacecraft {
    let mut sc = composite_spacecraft(true).spacecraft;
    if let Some(b) = &mut sc.body {
        b.damping = vec![zeta; b.damping.len()];
    }
    for a in &mut sc.appendages {
        a.damping = vec![zeta; a.damping.len()];
    }
    sc
}

#[test]
fn assembled_spacecraft_all_methods() {
    let sc = damped_spacecraft(0.005);
    let asm = Assembler::new(&sc).unwrap();
    let model = asm.assemble().unwrap();
    // no [reduction] channels and no [linear]: torque at O in, attitude and rate out
    let opts = parse_options(None, None, &dasfa_core::model::SpecOrigin::Memory).unwrap();
    let som = SecondOrderModel::from_system(&sc, &model, &opts).unwrap();
    assert_eq!(som.n_rigid, 3);
    assert_eq!(som.input_names, ["torque_x", "torque_y", "torque_z"]);
    assert_eq!(
        som.output_names,
        [
            "attitude_x",
            "attitude_y",
            "attitude_z",
            "rate_x",
            "rate_y",
            "rate_z"
        ]
    );
    let sys = modal_system(&som).unwrap();
    for method in Method::ALL {
        for residualize in [false, true] {
            let s = spec(method, Cut::Order(6 + 20), residualize);
            let (_, red) = reduce_assembled(&sc, &model, &opts, &s).unwrap();
            let m = red.report.measured.as_ref().unwrap();
            assert_eq!(red.model.n_states(), 26);
            if red.report.bound_kind == "rigorous" && sys.coupling.is_none() {
                assert!(m.hinf_error <= red.report.error_bound.unwrap() * (1.0 + 1e-9));
            }
            if residualize {
                assert!(
                    m.dc_gain_error < 1e-7,
                    "{method:?}: static-gain error {:e}",
                    m.dc_gain_error
                );
            }
            // relative error per pair exists for the 3 x 6 channels that are not identically zero
            assert_eq!(m.pairs.len(), 18);
            let json = reduction_json(&red);
            assert_eq!(json["reduced_model"]["A"].as_array().unwrap().len(), 26);
            assert_eq!(
                json["states"].as_array().unwrap().len(),
                red.report.n_full_states - 6
            );
            eprintln!(
                "{:<20} res {residualize:<5} bound {:>10.3e} measured {:.3e} max rel {:.3e} dc {:.2e}",
                method.name(),
                red.report.error_bound.unwrap_or(f64::NAN),
                m.hinf_error,
                m.pairs.iter().filter_map(|p| p.max_relative_error).fold(0.0, f64::max),
                m.dc_gain_error
            );
        }
    }
    // the exact balanced bound holds on the model with its (non-proportional) damping
    let (_, red) = reduce_assembled(
        &sc,
        &model,
        &opts,
        &spec(Method::Balanced, Cut::Order(16), false),
    )
    .unwrap();
    let m = red.report.measured.as_ref().unwrap();
    assert!(m.hinf_error <= red.report.error_bound.unwrap());
    assert!(red.report.lyapunov_residual.unwrap() < 1e-12);
}

/// The damped spacecraft with array_py's hinge free, with a spring and a
/// damper (an elastic coordinate).
fn sprung_hinge_spacecraft() -> dasfa_core::model::Spacecraft {
    let mut sc = damped_spacecraft(0.005);
    sc.appendages[0].hinge.kind = HingeKind::Free;
    sc.appendages[0].hinge.stiffness = 40.0;
    sc.appendages[0].hinge.damping = 0.8;
    sc
}

#[test]
fn free_hinge_with_a_spring_is_elastic_and_a_springless_one_rigid() {
    // array_my: free, no spring, no damper (a rigid-body coordinate).
    let mut sc = sprung_hinge_spacecraft();
    sc.appendages[1].hinge.kind = HingeKind::Free;
    let asm = Assembler::new(&sc).unwrap();
    let model = asm.assemble().unwrap();
    let opts = parse_options(None, None, &dasfa_core::model::SpecOrigin::Memory).unwrap();
    let som = SecondOrderModel::from_system(&sc, &model, &opts).unwrap();
    assert_eq!(som.n_rigid, 4, "attitude and the spring-less hinge");
    assert_eq!(som.dof_names[3], "theta_array_my");
    assert_eq!(som.dof_names[4], "theta_array_py");
    let sys = modal_system(&som).unwrap();
    assert_eq!(sys.n_rigid, 4);
    // the elastic frequencies are the assembler's free-free ones (6 rigid-body
    // modes plus the spring-less hinge; translation has no elastic effect)
    let kinds: Vec<_> = sc.appendages.iter().map(|a| a.hinge.kind).collect();
    let modes = system_modes(&model, &kinds).unwrap();
    assert_eq!(modes.n_rigid, 7);
    let reference = &modes.frequencies_hz[7..];
    let f = sys.frequencies_hz();
    assert_eq!(f.len(), reference.len());
    for (a, b) in f.iter().zip(reference) {
        assert!((a - b).abs() <= 1e-8 * b, "{a} Hz vs {b} Hz");
    }
    let opts = LinearOptions {
        inputs: vec![InputSpec::parse("hinge_torque:array_py").unwrap()],
        outputs: vec![OutputSpec::parse("hinge_angle:array_py").unwrap()],
        ..opts
    };
    let (sys, red) = reduce_assembled(
        &sc,
        &model,
        &opts,
        &spec(Method::Balanced, Cut::Order(8 + 10), true),
    )
    .unwrap();
    let m = red.report.measured.as_ref().unwrap();
    assert!(
        m.dc_gain_error < 1e-8,
        "static-gain error {:e}",
        m.dc_gain_error
    );
    // the hinge angle under a constant hinge torque settles (spring): its
    // elastic static gain is finite and nonzero
    assert!(sys.flex_dc_gain()[(0, 0)].abs() > 0.0);
    // a spring-less free hinge with a damper is refused, naming the hinge
    sc.appendages[1].hinge.damping = 0.3;
    let model = Assembler::new(&sc).unwrap().assemble().unwrap();
    let e = reduce_assembled(
        &sc,
        &model,
        &opts,
        &spec(Method::Balanced, Cut::Order(18), false),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("theta_array_my") && e.contains("damping") && e.contains("spring"),
        "{e}"
    );
}

/// `G(jw) = C (jw I - A)^-1 B + D` of a (small) state-space model.
fn ss_response(ss: &dasfa_core::linear::StateSpace, w: f64) -> DMatrix<Complex<f64>> {
    let n = ss.n_states();
    let Z = DMatrix::from_fn(n, n, |i, j| {
        let d = if i == j {
            Complex::new(0.0, w)
        } else {
            Complex::new(0.0, 0.0)
        };
        d - Complex::new(ss.A[(i, j)], 0.0)
    });
    let X = Z.lu().solve(&ss.B.map(|x| Complex::new(x, 0.0))).unwrap();
    ss.C.map(|x| Complex::new(x, 0.0)) * X + ss.D.map(|x| Complex::new(x, 0.0))
}

/// The static gain of the elastic part of `so`, from its own matrices:
/// `X = Phi_f Omega^-2 Phi_f^T B_u` solves `K X = (I - M Phi_r Phi_r^T) B_u`,
/// `Phi_r^T M X = 0`, with `Phi_r` spanning the first `n_rigid` coordinates
/// (mass-normalised); the gain is `C_q X` (no acceleration outputs).
fn elastic_static_gain(so: &SecondOrderModel) -> DMatrix<f64> {
    let (n, nr, m) = (so.n_dof(), so.n_rigid, so.B_u.ncols());
    let Mrr = so.M.view((0, 0), (nr, nr)).into_owned();
    let Linv = Mrr.cholesky().unwrap().l().try_inverse().unwrap();
    let mut Phi_r = DMatrix::zeros(n, nr);
    Phi_r
        .view_mut((0, 0), (nr, nr))
        .copy_from(&Linv.transpose());
    let MPr = &so.M * &Phi_r;
    let rhs_top = &so.B_u - &MPr * (Phi_r.transpose() * &so.B_u);
    let mut S = DMatrix::zeros(n + nr, n + nr);
    S.view_mut((0, 0), (n, n)).copy_from(&so.K);
    S.view_mut((0, n), (n, nr)).copy_from(&MPr);
    S.view_mut((n, 0), (nr, n)).copy_from(&MPr.transpose());
    let mut rhs = DMatrix::zeros(n + nr, m);
    rhs.view_mut((0, 0), (n, m)).copy_from(&rhs_top);
    let sol = S.lu().solve(&rhs).unwrap();
    &so.C_q * sol.rows(0, n)
}

#[test]
fn node_channels_error_within_bound_and_exact_static_gain() {
    // a gyro and a displacement sensor at the tip of array_py (grid 108), a
    // hinge torque at array_py's hinge (free, with a spring: elastic) and a
    // force at the tip of array_my
    let sc = sprung_hinge_spacecraft();
    let model = Assembler::new(&sc).unwrap().assemble().unwrap();
    let opts = LinearOptions {
        inputs: ["hinge_torque:array_py", "force_z@array_my:108"]
            .iter()
            .map(|s| InputSpec::parse(s).unwrap())
            .collect(),
        outputs: ["disp@array_py:108", "rate@array_py:108"]
            .iter()
            .map(|s| OutputSpec::parse(s).unwrap())
            .collect(),
        translation: Translation::Eliminate,
    };
    let so = SecondOrderModel::from_system(&sc, &model, &opts).unwrap();
    assert_eq!(so.n_rigid, 3);
    let G0 = elastic_static_gain(&so);
    let g0 = G0.amax();
    assert!(g0 > 0.0);
    let (p, m) = (so.output_names.len(), so.input_names.len());
    let pairs: Vec<(usize, usize)> = (0..m).flat_map(|i| (0..p).map(move |o| (i, o))).collect();
    for (method, residualize) in [
        (Method::Balanced, false),
        (Method::Balanced, true),
        (Method::SubsystemBalanced, true),
        (Method::ModalBalanced, true),
        (Method::ModalCost, true),
    ] {
        let s = spec(method, Cut::Order(6 + 14), residualize);
        let (sys, red) = reduce_assembled(&sc, &model, &opts, &s).unwrap();
        assert_eq!(red.model.n_states(), 20);
        let nr2 = 2 * sys.n_rigid;
        // static gain of the reduced elastic part: -C_f A_f^-1 B_f + D
        let k = red.model.n_states() - nr2;
        let Af = red.model.A.view((nr2, nr2), (k, k)).into_owned();
        let Bf = red.model.B.rows(nr2, k).into_owned();
        let Cf = red.model.C.columns(nr2, k).into_owned();
        let Gr0 = -(&Cf * Af.lu().solve(&Bf).unwrap()) + &red.model.D;
        let dc = (&Gr0 - &G0).amax() / g0;
        let m_err = red.report.measured.as_ref().unwrap();
        if residualize {
            assert!(m_err.dc_gain_error < 1e-10, "{:e}", m_err.dc_gain_error);
            assert!(
                dc < 1e-8,
                "{method:?}: static gain off by {dc:e} of its largest entry"
            );
        } else {
            assert!(
                dc > 1e-6,
                "{method:?}: truncation should change the static gain ({dc:e})"
            );
        }
        if method == Method::Balanced {
            // the error, from the linear model's own frequency response
            // (`K + jwD - w^2 M`) against the reduced A, B, C, D, on a log
            // grid and at every elastic frequency, stays within the bound
            let f_top = m_err.f_max_hz;
            let mut grid = dasfa_core::linear::log_grid(0.05, f_top, 120);
            grid.extend(sys.frequencies_hz().into_iter().filter(|f| *f < f_top));
            let fr = frequency_response(&so, &pairs, &grid).unwrap();
            let mut worst = 0.0f64;
            for (j, f) in grid.iter().enumerate() {
                let Gr = ss_response(&red.model, 2.0 * std::f64::consts::PI * f);
                let mut dG = DMatrix::from_element(p, m, Complex::new(0.0, 0.0));
                for (kk, &(i, o)) in pairs.iter().enumerate() {
                    dG[(o, i)] = fr.gain[kk][j] - Gr[(o, i)];
                }
                worst = worst.max(dG.singular_values().max());
            }
            let bound = red.report.error_bound.unwrap();
            eprintln!(
                "node channels, balanced, residualize {residualize}: H-inf error {worst:.4e} (independent, {} points), {:.4e} (report), bound {bound:.4e}; static gain off by {dc:.2e}",
                grid.len(),
                m_err.hinf_error
            );
            assert!(worst <= bound * (1.0 + 1e-9), "{worst:e} > bound {bound:e}");
            assert!(m_err.hinf_error <= bound * (1.0 + 1e-9));
            // and above the lower limit sigma_(r+1) of any order-r approximation
            // (half of it: the grid may miss the peak)
            let next = red.report.states[red.report.cut_after].value;
            assert!(worst > 0.5 * next, "{worst:e} vs sigma_(r+1) = {next:e}");
        } else {
            eprintln!(
                "node channels, {}, residualize: static gain off by {dc:.2e}",
                method.name()
            );
        }
    }
}

/// Pairs of modes 0.5 % apart, damping 0.002, pairs 12-25 % apart, 2x2 MIMO.
fn dense_model() -> ModalSystem {
    let mut x = 0x9e3779b97f4a7c15u64;
    let mut rnd = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut omega = Vec::new();
    let mut f = 1.0;
    for _ in 0..12 {
        omega.push(2.0 * std::f64::consts::PI * f);
        omega.push(2.0 * std::f64::consts::PI * f * 1.005);
        f *= 1.12 + 0.13 * (0.5 + 0.5 * rnd());
    }
    let n = omega.len();
    let zeta = vec![0.002; n];
    let b = DMatrix::from_fn(n, 2, |_, _| rnd());
    let cq = DMatrix::from_fn(2, n, |_, _| 10.0 * rnd());
    let cv = DMatrix::from_fn(2, n, |_, _| rnd());
    ModalSystem::from_modes(omega, zeta, b, cq, cv).unwrap()
}

#[test]
fn dense_frequencies_cluster_balancing_is_closer_to_exact_than_modal_balancing() {
    let sys = dense_model();
    let r = 16;
    let exact = reduce(&sys, &spec(Method::Balanced, Cut::Order(r), false)).unwrap();
    let mut cs = spec(Method::SubsystemBalanced, Cut::Order(r), false);
    cs.cluster_tolerance = Some(0.02);
    let cluster = reduce(&sys, &cs).unwrap();
    let modal = reduce(&sys, &spec(Method::ModalBalanced, Cut::Order(r), false)).unwrap();
    assert_eq!(cluster.report.clusters.len(), 12, "one cluster per pair");
    let top = 20;
    let hsv_err = |v: &[f64]| -> f64 {
        let e = exact.values();
        (0..top)
            .map(|k| (v[k] - e[k]).abs() / e[k])
            .fold(0.0, f64::max)
    };
    let e_cluster = hsv_err(&cluster.values());
    let e_modal = hsv_err(&modal.values());
    let mut h = Vec::new();
    for red in [&exact, &cluster, &modal] {
        let mut red = red.clone();
        let m = red.measure(&sys, None).unwrap();
        h.push(m.hinf_error);
    }
    eprintln!(
        "dense model ({} modes, pairs 0.5 % apart, zeta 0.002), r = {r}: largest Hankel-value error over the top {top}: subsystem_balanced {:.3e}, modal_balanced {:.3e}; H-infinity error: balanced {:.4e}, subsystem_balanced {:.4e}, modal_balanced {:.4e}",
        sys.n_flex(),
        e_cluster,
        e_modal,
        h[0],
        h[1],
        h[2]
    );
    assert!(
        e_cluster < 0.05 && e_modal > 10.0 * e_cluster,
        "cluster {e_cluster:e}, modal {e_modal:e}"
    );
    assert!(
        (h[1] - h[0]).abs() < (h[2] - h[0]).abs(),
        "H-infinity errors {h:?}"
    );
    assert!(
        h[1] <= cluster.report.error_bound.unwrap() && h[0] <= exact.report.error_bound.unwrap()
    );
}
