//! docs/theory.md section 7 items 1-4: Hughes identities, named coefficients,
//! free-free frequencies against a full FE model, M symmetric positive definite.
#![allow(non_snake_case)]

use dasfa_core::assembly::{paper_coefficients, system_modes, Assembler, SystemModel};
use dasfa_core::linalg::{asymmetry, min_eigenvalue};
use dasfa_core::model::HingeKind;
use dasfa_tests::spacecraft::composite_spacecraft;
use nalgebra::{DMatrix, Matrix3, Vector3};

/// A matrix of any shape and storage as a `DMatrix` (the named coefficients
/// are fixed-size where their size is fixed).
fn dm<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

fn rel<R, C, S, R2, C2, S2>(
    a: &nalgebra::Matrix<f64, R, C, S>,
    b: &nalgebra::Matrix<f64, R2, C2, S2>,
) -> f64
where
    R: nalgebra::Dim,
    C: nalgebra::Dim,
    S: nalgebra::RawStorage<f64, R, C>,
    R2: nalgebra::Dim,
    C2: nalgebra::Dim,
    S2: nalgebra::RawStorage<f64, R2, C2>,
{
    let (a, b) = (dm(a), dm(b));
    let scale = a.amax().max(b.amax()).max(1e-300);
    (a - b).amax() / scale
}

fn kinds(asm: &Assembler) -> Vec<HingeKind> {
    asm.spacecraft
        .appendages
        .iter()
        .map(|a| a.hinge.kind)
        .collect()
}

#[test]
fn free_free_frequencies_match_full_fe_model_with_all_modes() {
    let fs = composite_spacecraft(true);
    let asm = Assembler::new(&fs.spacecraft).unwrap();
    let model = asm.assemble().unwrap();
    let modes = system_modes(&model, &kinds(&asm)).unwrap();
    assert_eq!(
        modes.frequencies_hz.len(),
        fs.reference_hz.len(),
        "same number of DOFs"
    );
    assert_eq!(modes.n_rigid, 6);
    let mut worst: f64 = 0.0;
    for (k, (a, b)) in modes
        .frequencies_hz
        .iter()
        .zip(&fs.reference_hz)
        .enumerate()
        .skip(6)
    {
        let r = (a - b).abs() / b;
        worst = worst.max(r);
        assert!(
            r < 1e-8,
            "mode {k}: dasfa {a} Hz vs full FE {b} Hz (rel {r:.2e})"
        );
    }
    println!(
        "hinge_rotation = true: worst relative frequency error {worst:.2e} over {} elastic modes",
        fs.reference_hz.len() - 6
    );
    for k in 0..6 {
        assert!(
            modes.frequencies_hz[k].abs() < 1e-4 * fs.reference_hz[6],
            "rigid mode {k}: {}",
            modes.frequencies_hz[k]
        );
    }
}

#[test]
fn hinge_rotation_false_reproduces_the_paper_and_differs_from_the_fe_model() {
    let fs = composite_spacecraft(false);
    let asm = Assembler::new(&fs.spacecraft).unwrap();
    let model = asm.assemble().unwrap();
    let modes = system_modes(&model, &kinds(&asm)).unwrap();
    let mut worst: f64 = 0.0;
    let mut first = Vec::new();
    for (a, b) in modes.frequencies_hz.iter().zip(&fs.reference_hz).skip(6) {
        worst = worst.max((a - b).abs() / b);
        if first.len() < 5 {
            first.push(format!("{a:.4}/{b:.4}"));
        }
    }
    println!("hinge_rotation = false: worst relative frequency difference {worst:.3e}; first modes (paper/FE) {}", first.join(" "));
    // Neglecting the module's rotation at the hinges must show on this model.
    assert!(
        worst > 1e-4,
        "the paper's coupling should differ from the FE model, got {worst:.2e}"
    );
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    for hr in [true, false] {
        let fs = composite_spacecraft(hr);
        let asm = Assembler::new(&fs.spacecraft).unwrap();
        let m = asm.assemble().unwrap();
        assert!(asymmetry(&m.mass_matrix) < 1e-15);
        let lmin = min_eigenvalue(&m.mass_matrix).unwrap();
        assert!(lmin > 0.0, "smallest eigenvalue of M: {lmin}");
        assert_eq!(m.mass_matrix.nrows(), m.dof_names.len());
    }
}

#[test]
fn hughes_identities_all_modes() {
    let fs = composite_spacecraft(true);
    let asm = Assembler::new(&fs.spacecraft).unwrap();
    for (name, c) in asm.completeness() {
        for a in 0..3 {
            assert!(
                (c.translation[a] - 1.0).abs() < 1e-10,
                "{name} translation axis {a}: {}",
                c.translation[a]
            );
            assert!(
                (c.rotation[a] - 1.0).abs() < 1e-10,
                "{name} rotation axis {a}: {}",
                c.rotation[a]
            );
        }
    }
    // The full matrix identities: sum L L^T = m_free I, sum H H^T = J_free,
    // sum L H^T = -(s_free)~ about the clamp.
    for (a, inv) in fs.spacecraft.appendages.iter().zip(&asm.appendages) {
        let LLt = &inv.L * inv.L.transpose();
        let HHt = &inv.H * inv.H.transpose();
        assert!(
            (LLt - Matrix3::identity() * inv.m_free).abs().max() < 1e-10 * inv.m_free,
            "{}",
            a.name
        );
        assert!(
            (HHt - inv.J_free).abs().max() < 1e-10 * inv.J_free.abs().max(),
            "{}",
            a.name
        );
        let masses = a.data.masses.as_ref().unwrap();
        let jc = a.data.node_index(a.clamp).unwrap();
        let p = a.data.positions[jc];
        let mut s_free = Vector3::zeros();
        for (j, m) in masses.iter().enumerate() {
            if j != jc {
                s_free += *m * (a.data.positions[j] - p);
            }
        }
        let LHt = &inv.L * inv.H.transpose();
        let expect = -dasfa_core::frame::skew(&s_free);
        assert!(
            (LHt - expect).abs().max() < 1e-10 * s_free.norm(),
            "{}",
            a.name
        );
    }
}

fn block(m: &SystemModel, r: std::ops::Range<usize>, c: std::ops::Range<usize>) -> DMatrix<f64> {
    m.mass_matrix
        .view((r.start, c.start), (r.len(), c.len()))
        .into_owned()
}

#[test]
#[allow(clippy::op_ref)] // the S_vw check, written for DMatrix, reads the same on Matrix3
fn named_coefficients_equal_the_paper_formulas_without_hinge_rotation() {
    let fs = composite_spacecraft(false);
    let asm = Assembler::new(&fs.spacecraft).unwrap();
    let model = asm.assemble().unwrap();
    // the central body's invariants about O (core + module)
    let sc = &asm.spacecraft;
    let O = model.reference_point;
    let mut b = asm.body.as_ref().unwrap().about(&O);
    let d = sc.core.center_of_mass - O;
    b.m += sc.core.mass;
    b.s += sc.core.mass * d;
    b.J += sc.core.inertia + sc.core.mass * (d.dot(&d) * Matrix3::identity() - d * d.transpose());
    let paper = paper_coefficients(&b, &asm.appendages, &model.placements);
    let c = &model.coefficients;
    let pairs = [
        ("m_s", dm(&c.system.m_s), dm(&paper.system.m_s)),
        ("I_s", dm(&c.system.I_s), dm(&paper.system.I_s)),
        ("F_tb", dm(&c.system.F_tb), dm(&paper.system.F_tb)),
        ("F_sb", dm(&c.system.F_sb), dm(&paper.system.F_sb)),
        ("F_b", dm(&c.system.F_b), dm(&paper.system.F_b)),
    ];
    for (name, a, p) in pairs {
        let (a, p) = (&a, &p);
        assert!(rel(a, p) < 1e-12, "{name}: rel diff {:.2e}", rel(a, p));
    }
    for (i, (a, p)) in c.appendages.iter().zip(&paper.appendages).enumerate() {
        for (name, x, y) in [
            ("F_tai", dm(&a.F_tai), dm(&p.F_tai)),
            ("F_sai", dm(&a.F_sai), dm(&p.F_sai)),
            ("R_sai", dm(&a.R_sai), dm(&p.R_sai)),
            ("I_ai", dm(&a.I_ai), dm(&p.I_ai)),
            ("F_ai", dm(&a.F_ai), dm(&p.F_ai)),
            ("F_aib", dm(&a.F_aib), dm(&p.F_aib)),
            ("F_fai", dm(&a.F_fai), dm(&p.F_fai)),
        ] {
            let (x, y) = (&x, &y);
            assert!(
                rel(x, y) < 1e-12,
                "appendage {i} {name}: rel diff {:.2e}",
                rel(x, y)
            );
        }
    }
    // O is the centre of mass: the v-omega block vanishes in both.
    let m_scale = c.system.m_s.amax();
    assert!((&c.system.S_vw - &paper.system.S_vw).amax() < 1e-12 * m_scale);
    assert!(paper.system.S_vw.amax() < 1e-9 * m_scale);
    assert!(c.system.S_vw.amax() < 1e-9 * c.system.m_s.amax());
    // and the blocks are those of M
    assert_eq!(block(&model, 3..6, 3..6), c.system.I_s);
}

#[test]
fn hinge_rotation_changes_only_the_psi_terms() {
    let t = composite_spacecraft(true);
    let f = composite_spacecraft(false);
    let mt = Assembler::new(&t.spacecraft).unwrap().assemble().unwrap();
    let mf = Assembler::new(&f.spacecraft).unwrap().assemble().unwrap();
    for (a, b) in mt
        .coefficients
        .appendages
        .iter()
        .zip(&mf.coefficients.appendages)
    {
        // terms that do not involve the body's modes are identical
        assert!(rel(&a.F_tai, &b.F_tai) < 1e-12);
        assert!(rel(&a.R_sai, &b.R_sai) < 1e-12);
        assert!(rel(&a.I_ai, &b.I_ai) < 1e-12);
        assert!(rel(&a.F_ai, &b.F_ai) < 1e-12);
    }
    // F_b gains the Psi^T C J C^T Psi terms
    assert!(rel(&mt.coefficients.system.F_b, &mf.coefficients.system.F_b) > 1e-6);
}

#[test]
fn free_hinge_adds_one_rigid_mode_and_driven_hinge_is_held() {
    let mut fs = composite_spacecraft(true);
    fs.spacecraft.appendages[0].hinge.kind = HingeKind::Free;
    fs.spacecraft.appendages[1].hinge.kind = HingeKind::Driven;
    let asm = Assembler::new(&fs.spacecraft).unwrap();
    let model = asm.assemble().unwrap();
    assert!(model.dof_names.contains(&"theta_array_py".to_string()));
    assert!(model.dof_names.contains(&"theta_array_my".to_string()));
    let modes = system_modes(&model, &kinds(&asm)).unwrap();
    assert_eq!(modes.n_rigid, 7, "six rigid-body modes plus the free hinge");
    assert_eq!(
        modes.dofs.len(),
        model.layout.n - 1,
        "the driven hinge is held"
    );
    // named hinge terms are blocks of M for the rotating appendage
    let h = model.layout.hinge[0].unwrap();
    let R = block(&model, 3..6, h..h + 1);
    assert!(rel(&R, &model.coefficients.appendages[0].R_sai) < 1e-15);
    let r = model.layout.appendages[0].clone();
    assert!(
        rel(
            &block(&model, h..h + 1, r),
            &model.coefficients.appendages[0].F_ai
        ) < 1e-15
    );
}

#[test]
fn core_fixed_effective_masses_sum_to_the_flexible_mass() {
    let fs = composite_spacecraft(true);
    let asm = Assembler::new(&fs.spacecraft).unwrap();
    let model = asm.assemble().unwrap();
    let modes = system_modes(&model, &kinds(&asm)).unwrap();
    // With all modes, the effective masses per translation axis add up to the
    // mass that is not rigidly attached to the core: everything but the core,
    // the module's interface node and the clamp nodes of core-mounted appendages.
    let sc = &asm.spacecraft;
    let node_mass =
        |d: &dasfa_core::modal::ModalData, g| d.masses.as_ref().unwrap()[d.node_index(g).unwrap()];
    let body = sc.body.as_ref().unwrap();
    let mut held = sc.core.mass + node_mass(&body.data, body.interface);
    for a in &sc.appendages {
        if matches!(a.mount, dasfa_core::model::Mount::Core(_)) {
            held += node_mass(&a.data, a.clamp);
        }
    }
    let free_mass = model.total_mass - held;
    let eff = &modes.constrained.effective_mass;
    for a in 0..3 {
        let s: f64 = (0..eff.nrows()).map(|k| eff[(k, a)]).sum();
        assert!(
            (s - free_mass).abs() < 1e-8 * free_mass,
            "axis {a}: {s} vs {free_mass}"
        );
    }
}
