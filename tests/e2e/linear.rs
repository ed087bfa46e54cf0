//! Linear models (docs/theory.md section 5): frequencies against the full FE
//! model, node Jacobians against the lumped masses, MAT export read back by
//! scipy, frequency response against numpy.
#![allow(non_snake_case)]

use dasfa_core::assembly::Assembler;
use dasfa_core::linear::{
    frequency_response, write_state_space_mat, LinearOptions, NodeRef, SecondOrderModel,
    Translation,
};
use dasfa_core::model::{HingeKind, Reference};
use dasfa_core::sim::{Dynamics, Equations};
use dasfa_tests::python::python;
use dasfa_tests::spacecraft::{composite_spacecraft, linear_options};
use nalgebra::{DMatrix, Matrix3};

fn opts(inputs: &[&str], outputs: &[&str], t: Translation) -> LinearOptions {
    linear_options(inputs, outputs, t)
}

/// With translation eliminated, the linear model's frequencies are the free
/// spacecraft's: they equal the full FE model's free-free frequencies
/// (all modes kept, hinge_rotation = true), three rigid rotations aside.
#[test]
fn eliminated_translation_keeps_the_free_free_frequencies() {
    let fs = composite_spacecraft(true);
    let sc = &fs.spacecraft;
    let asm = Assembler::new(sc).unwrap();
    let model = asm.assemble().unwrap();
    let so = SecondOrderModel::from_system(
        sc,
        &model,
        &opts(&["torque"], &["attitude"], Translation::Eliminate),
    )
    .unwrap();
    let f = so.frequencies_hz().unwrap();
    let reference: Vec<f64> = fs
        .reference_hz
        .iter()
        .copied()
        .filter(|x| *x > 1e-3)
        .collect();
    let flex: Vec<f64> = f.iter().copied().filter(|x| *x > 1e-3).collect();
    assert_eq!(f.len() - flex.len(), 3, "three rigid rotations");
    for (a, b) in flex.iter().zip(&reference).take(20) {
        assert!((a - b).abs() <= 1e-6 * b, "{a} vs FE {b}");
    }
    // keeping translation adds three rigid coordinates and changes nothing else
    let sk = SecondOrderModel::from_system(
        sc,
        &model,
        &opts(&["torque"], &["attitude"], Translation::Keep),
    )
    .unwrap();
    let fk = sk.frequencies_hz().unwrap();
    assert_eq!(fk.iter().filter(|x| **x < 1e-3).count(), 6);
    for (a, b) in fk.iter().filter(|x| **x > 1e-3).zip(&flex) {
        assert!((a - b).abs() <= 1e-8 * b);
    }
}

/// Summing the lumped masses over every node through its Jacobian rebuilds
/// the assembled mass matrix: sum_j J_j^T diag(m_j I, J_j) J_j + core = M.
#[test]
fn node_jacobians_rebuild_the_mass_matrix() {
    let mut fs = composite_spacecraft(true);
    fs.spacecraft.appendages[0].hinge.kind = HingeKind::Free;
    let sc = &fs.spacecraft;
    let asm = Assembler::new(sc).unwrap();
    let model = asm.assemble_at(&[0.4, -0.2, 0.3]).unwrap();
    let n = model.layout.n;
    let mut M = DMatrix::zeros(n, n);
    // core: rigid, at its centre of mass
    let c = &sc.core;
    let d = c.center_of_mass - model.reference_point;
    let mut Jc = DMatrix::zeros(6, n);
    for k in 0..3 {
        Jc[(k, k)] = 1.0;
        Jc[(3 + k, 3 + k)] = 1.0;
    }
    let dt = dasfa_tests::skew(&d);
    for a in 0..3 {
        for b in 0..3 {
            Jc[(a, 3 + b)] = -dt[(a, b)];
        }
    }
    let mut W = DMatrix::zeros(6, 6);
    for k in 0..3 {
        W[(k, k)] = c.mass;
    }
    W.view_mut((3, 3), (3, 3)).copy_from(&c.inertia);
    M += Jc.transpose() * &W * &Jc;
    let mut comps: Vec<(String, &dasfa_core::modal::ModalData, Option<Matrix3<f64>>)> = vec![];
    let b = sc.body.as_ref().unwrap();
    comps.push((b.name.clone(), &b.data, None));
    for (i, a) in sc.appendages.iter().enumerate() {
        comps.push((a.name.clone(), &a.data, Some(model.placements[i].C)));
    }
    for (name, data, C) in comps {
        let masses = data.masses.as_ref().unwrap();
        let rot = data.rotary_inertia.as_ref().unwrap();
        for (j, g) in data.node_ids.iter().enumerate() {
            let node = NodeRef::resolve(sc, &format!("{name}:{}", g.0)).unwrap();
            let J = node.jacobian(&model);
            let R = C.unwrap_or_else(Matrix3::identity);
            let mut W = DMatrix::zeros(6, 6);
            for k in 0..3 {
                W[(k, k)] = masses[j];
            }
            W.view_mut((3, 3), (3, 3))
                .copy_from(&(R * rot[j] * R.transpose()));
            M += J.transpose() * &W * &J;
        }
    }
    let err = (&M - &model.mass_matrix).amax() / model.mass_matrix.amax();
    assert!(
        err < 1e-12,
        "node-sum M differs from assembled M by {err:e}"
    );
}

/// The simulation's bordered-identity mass matrix `I + W Sigma W^T` equals
/// the assembler's `M` at hinge angles away from the assembly angles.
#[test]
fn simulation_mass_matrix_equals_assembled() {
    let mut fs = composite_spacecraft(true);
    fs.spacecraft.reference = Reference::Point(nalgebra::Vector3::new(0.05, 0.02, 0.3));
    fs.spacecraft.appendages[0].hinge.kind = HingeKind::Free;
    fs.spacecraft.appendages[2].hinge.kind = HingeKind::Driven;
    let sc = &fs.spacecraft;
    let asm = Assembler::new(sc).unwrap();
    let m0 = asm.assemble().unwrap();
    let dy = Dynamics::new(&asm, &m0, Equations::Full).unwrap();
    for th in [[0.0, 0.0, 0.0], [1.1, -0.4, 2.5]] {
        let m = asm.assemble_at(&th).unwrap();
        let M = dy.mass_matrix(&th);
        let err = (&M - &m.mass_matrix).amax() / m.mass_matrix.amax();
        assert!(err < 1e-13, "angles {th:?}: {err:e}");
    }
    // small system: rho (6 + 2 hinges) + body (6) + 2 x beta + 3 x alpha
    assert_eq!(dy.small_size(), 8 + 6 + 12 + 18);
}

/// A rigid spacecraft's attitude response to torque is `J^-1 / s^2`: check
/// the state space against the inertia about the centre of mass.
#[test]
fn rigid_low_frequency_gain_is_inverse_inertia() {
    let fs = composite_spacecraft(false);
    let sc = &fs.spacecraft;
    let asm = Assembler::new(sc).unwrap();
    let model = asm.assemble().unwrap();
    let so = SecondOrderModel::from_system(
        sc,
        &model,
        &opts(&["torque"], &["attitude"], Translation::Eliminate),
    )
    .unwrap();
    // static inertia about the CoM: the omega-omega block of the translation-free rigid M
    let Ms = &model.mass_matrix;
    let m = model.total_mass;
    let Ivv = Ms.view((3, 3), (3, 3)).into_owned()
        - Ms.view((3, 0), (3, 3)) * Ms.view((0, 3), (3, 3)) / m;
    let Iinv = Ivv.try_inverse().unwrap();
    let f = 1e-5; // far below the first mode
    let pairs: Vec<(usize, usize)> = (0..3).flat_map(|i| (0..3).map(move |o| (i, o))).collect();
    let fr = frequency_response(&so, &pairs, &[f]).unwrap();
    let w = 2.0 * std::f64::consts::PI * f;
    for (k, &(i, o)) in pairs.iter().enumerate() {
        let g = fr.gain[k][0];
        let expect = -Iinv[(o, i)] / (w * w);
        // the flexible modes add their static compliance, 1e-9 relative here
        assert!(
            (g.re - expect).abs() <= 1e-6 * Iinv.amax() / (w * w),
            "({i},{o}) {g} vs {expect}"
        );
    }
}

/// The MAT-file read back by scipy.io.loadmat gives the same matrices and
/// names; numpy's frequency response of (A, B, C, D) equals ours from the
/// second-order form.
#[test]
fn mat_export_reads_back_in_scipy() {
    let Some(py) = python("mat_export_reads_back_in_scipy", "scipy.io, numpy") else {
        return;
    };
    let mut fs = composite_spacecraft(true);
    fs.spacecraft.appendages[1].hinge.kind = HingeKind::Free;
    fs.spacecraft.appendages[1].hinge.damping = 0.3;
    for a in &mut fs.spacecraft.appendages {
        a.damping.iter_mut().for_each(|z| *z = 0.01);
    }
    let sc = &fs.spacecraft;
    let asm = Assembler::new(sc).unwrap();
    let model = asm.assemble_at(&[0.5, 0.1, 0.2]).unwrap();
    let so = SecondOrderModel::from_system(
        sc,
        &model,
        &opts(
            &["torque", "hinge_torque:array_my", "force_z@array_py:108"],
            &[
                "attitude",
                "rate_z",
                "hinge_angle",
                "acc@array_py:108",
                "rate@module:22",
                "modes:antenna",
            ],
            Translation::Eliminate,
        ),
    )
    .unwrap();
    let ss = so.to_state_space().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mat = dir.path().join("lin.mat");
    let freqs = so.frequencies_hz().unwrap();
    write_state_space_mat(&mat, &ss, &freqs).unwrap();
    let grid = [0.03, 0.7, 2.1, 9.0];
    let pairs: Vec<(usize, usize)> = (0..ss.n_inputs())
        .flat_map(|i| (0..ss.n_outputs()).map(move |o| (i, o)))
        .collect();
    let fr = frequency_response(&so, &pairs, &grid).unwrap();
    let reference = serde_json::json!({
        "A": dasfa_core::io::json::matrix(&ss.A), "B": dasfa_core::io::json::matrix(&ss.B),
        "C": dasfa_core::io::json::matrix(&ss.C), "D": dasfa_core::io::json::matrix(&ss.D),
        "inputs": ss.input_names, "outputs": ss.output_names, "freqs": freqs,
        "grid": grid, "pairs": pairs,
        "re": fr.gain.iter().map(|g| g.iter().map(|c| c.re).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "im": fr.gain.iter().map(|g| g.iter().map(|c| c.im).collect::<Vec<_>>()).collect::<Vec<_>>(),
    });
    let rj = dir.path().join("ref.json");
    std::fs::write(&rj, serde_json::to_string(&reference).unwrap()).unwrap();
    let script = r#"
import json, sys
import numpy as np, scipy.io
m = scipy.io.loadmat(sys.argv[1])
r = json.load(open(sys.argv[2]))
for k in "ABCD":
    a = np.array(r[k], dtype=float).reshape(m[k].shape)
    assert m[k].dtype == np.float64, (k, m[k].dtype)
    assert np.array_equal(m[k], a), k
names = lambda v: [str(x[0]) for x in v.ravel()]
assert names(m["input_names"]) == r["inputs"], names(m["input_names"])
assert names(m["output_names"]) == r["outputs"]
assert np.array_equal(m["frequencies"].ravel(), np.array(r["freqs"]))
A, B, C, D = (m[k] for k in "ABCD")
n = A.shape[0]
worst = 0.0
for fi, f in enumerate(r["grid"]):
    s = 2j * np.pi * f
    G = C @ np.linalg.solve(s * np.eye(n) - A, B) + D
    for k, (i, o) in enumerate(r["pairs"]):
        g = r["re"][k][fi] + 1j * r["im"][k][fi]
        scale = np.abs(G[o, :]).max() + 1e-300
        worst = max(worst, abs(G[o, i] - g) / scale)
assert worst < 1e-8, worst
print("ok", worst)
"#;
    py.run(script, [&mat, &rj]);
}

/// A gyro on the flexible module sees `omega + Psi etadot`: the rate output at
/// a module node differs from the body rate by the module's local rotation.
#[test]
fn node_rate_includes_local_rotation() {
    let fs = composite_spacecraft(true);
    let sc = &fs.spacecraft;
    let asm = Assembler::new(sc).unwrap();
    let model = asm.assemble().unwrap();
    let node = NodeRef::resolve(sc, "module:22").unwrap();
    let J = node.jacobian(&model);
    let b = sc.body.as_ref().unwrap();
    let j = b.data.node_index(dasfa_core::modal::GridId(22)).unwrap();
    let shapes = b.data.shapes.as_ref().unwrap();
    for k in 0..model.layout.body.len() {
        let v = shapes.at(k, j);
        for d in 0..3 {
            assert_eq!(J[(3 + d, model.layout.body.start + k)], v[3 + d]);
            assert_eq!(J[(d, model.layout.body.start + k)], v[d]);
        }
    }
    assert!(NodeRef::resolve(sc, "module:99999").is_err());
    assert!(NodeRef::resolve(sc, "nosuch:1").is_err());
}
