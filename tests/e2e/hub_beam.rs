//! docs/theory.md section 7 item 3, second half: a rigid hub with a cantilevered
//! Euler-Bernoulli beam, free in space, against the analytical solution.
//!
//! Hub: mass `m_h`, inertia `I_h` about the bending-plane normal through its
//! centre of mass. Beam: root at radius `R`, length `L`, `EI`, `rho A`. With
//! `W(s)` the absolute transverse displacement, `beta^4 = rho A omega^2 / EI`
//! and `X = a1 cosh + a2 sinh + a3 cos + a4 sin (beta s)`, the free-free
//! frequencies are the roots of the 6x6 determinant of
//!   X(0) = Y + R Phi,  X'(0) = Phi,  X''(L) = 0,  X'''(L) = 0,
//!   -m_h omega^2 Y = -EI X'''(0),  -I_h omega^2 Phi = EI X''(0) - R EI X'''(0).
#![allow(non_snake_case)]

use dasfa_core::assembly::{system_modes, Assembler};
use dasfa_core::modal::GridId;
use dasfa_core::model::{Appendage, Hinge, ModeSelection, Mount, Reference, RigidCore, Spacecraft};
use dasfa_tests::{BeamProps, FeModel};
use nalgebra::{Matrix3, Matrix6, Vector3};

const L: f64 = 2.0;
const RHO_A: f64 = 2.0;
const R: f64 = 0.5;
const M_HUB: f64 = 10.0;
const E: f64 = 7.0e10;

fn det(omega: f64, ei: f64, ih: f64) -> f64 {
    let b = (RHO_A * omega * omega / ei).powf(0.25);
    let (ch, sh, c, s) = ((b * L).cosh(), (b * L).sinh(), (b * L).cos(), (b * L).sin());
    let w2 = omega * omega;
    // unknowns a1..a4, Y, Phi
    #[rustfmt::skip]
    let m = Matrix6::new(
        1.0, 0.0, 1.0, 0.0, -1.0, -R,
        0.0, b, 0.0, b, 0.0, -1.0,
        ch, sh, -c, -s, 0.0, 0.0,
        sh, ch, s, -c, 0.0, 0.0,
        0.0, ei * b.powi(3), 0.0, -ei * b.powi(3), -M_HUB * w2, 0.0,
        -ei * b * b, R * ei * b.powi(3), ei * b * b, -R * ei * b.powi(3), 0.0, -ih * w2,
    );
    m.determinant() / ch.max(1.0)
}

/// The first `n` roots of the frequency determinant, rad/s.
fn analytical_roots(ei: f64, ih: f64, n: usize) -> Vec<f64> {
    let mut roots = Vec::new();
    let mut w0 = 0.5;
    let dw = 0.05;
    let mut f0 = det(w0, ei, ih);
    while roots.len() < n {
        let w1 = w0 + dw;
        let f1 = det(w1, ei, ih);
        if f0.signum() != f1.signum() {
            let (mut a, mut b, mut fa) = (w0, w1, f0);
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                let fm = det(m, ei, ih);
                if fm.signum() == fa.signum() {
                    a = m;
                    fa = fm;
                } else {
                    b = m;
                }
            }
            roots.push(0.5 * (a + b));
        }
        w0 = w1;
        f0 = f1;
    }
    roots
}

fn hub_beam_model(n_el: usize, ei_z: f64, ei_y: f64, ih: [f64; 3]) -> Spacecraft {
    let p = BeamProps {
        E,
        G: E / 2.6,
        A: 1e-3,
        Iy: ei_y / E,
        Iz: ei_z / E,
        J: 1e-7,
        rho_A: RHO_A,
    };
    let mut fe = FeModel::new();
    let c = fe.add_node(1, Vector3::zeros());
    fe.add_chain(c, Vector3::new(L, 0.0, 0.0), n_el, 2, &p, &Vector3::y());
    let data = fe.clamped_modes("beam", &[0]);
    let n = data.n_modes();
    Spacecraft {
        name: "hub-beam".into(),
        hinge_rotation: true,
        reference: Reference::CenterOfMass,
        core: RigidCore {
            mass: M_HUB,
            center_of_mass: Vector3::zeros(),
            inertia: Matrix3::from_diagonal(&Vector3::new(ih[0], ih[1], ih[2])),
        },
        body: None,
        appendages: vec![Appendage {
            name: "beam".into(),
            data,
            clamp: GridId(1),
            mount: Mount::Core(Vector3::new(R, 0.0, 0.0)),
            R_BA0: Matrix3::identity(),
            hinge: Hinge::locked(),
            damping: vec![0.0; n],
            selection: ModeSelection::default(),
        }],
    }
}

/// Relative error of the nearest dasfa frequency to each analytical one.
fn errors(n_el: usize, roots_xy: &[f64], roots_xz: &[f64]) -> Vec<f64> {
    let sc = hub_beam_model(n_el, 2000.0, 500.0, [3.0, 2.5, 2.0]);
    let asm = Assembler::new(&sc).unwrap();
    let model = asm.assemble().unwrap();
    let kinds: Vec<_> = sc.appendages.iter().map(|a| a.hinge.kind).collect();
    let modes = system_modes(&model, &kinds).unwrap();
    assert_eq!(modes.n_rigid, 6);
    let f: Vec<f64> = modes.frequencies_hz[6..]
        .iter()
        .map(|x| x * 2.0 * std::f64::consts::PI)
        .collect();
    roots_xy
        .iter()
        .chain(roots_xz)
        .map(|w| {
            let near = f
                .iter()
                .copied()
                .min_by(|a, b| (a - w).abs().total_cmp(&(b - w).abs()))
                .unwrap();
            (near - w).abs() / w
        })
        .collect()
}

#[test]
fn hub_beam_matches_the_analytical_solution_with_second_order_convergence() {
    let xy = analytical_roots(2000.0, 2.0, 3);
    let xz = analytical_roots(500.0, 2.5, 3);
    // Cantilever check of the root finder: with an infinitely heavy hub the
    // roots tend to beta L = 1.8751; here the hub is light, so they are higher.
    let cantilever = 1.875104068711961f64.powi(2) / (L * L) * (2000.0f64 / RHO_A).sqrt();
    assert!(
        xy[0] > cantilever,
        "a free hub raises the first frequency: {} vs {cantilever}",
        xy[0]
    );
    let e1 = errors(16, &xy, &xz);
    let e2 = errors(32, &xy, &xz);
    println!("analytical in-plane omega {xy:?}, out-of-plane {xz:?} rad/s");
    println!("relative errors with 16 elements {e1:?}, with 32 {e2:?}");
    for (k, (a, b)) in e1.iter().zip(&e2).enumerate() {
        assert!(*b < 4e-3, "root {k}: error {b:.2e} with 32 elements");
        let rate = (a / b).log2();
        assert!(
            rate > 1.6 && rate < 2.6,
            "root {k}: convergence rate {rate:.2} (errors {a:.2e}, {b:.2e}), expected ~2"
        );
    }
}

#[test]
fn heavy_hub_tends_to_the_cantilever() {
    // m_h, I_h -> infinity: beta_1 L = 1.8751 (Euler-Bernoulli cantilever)
    let w = {
        let ei = 2000.0;
        let b = 1.875104068711961 / L;
        b * b * (ei / RHO_A).sqrt()
    };
    let sc = {
        let mut s = hub_beam_model(32, 2000.0, 500.0, [3e9, 2.5e9, 2e9]);
        s.core.mass = 1e10;
        s
    };
    let asm = Assembler::new(&sc).unwrap();
    let model = asm.assemble().unwrap();
    let modes = system_modes(&model, &[dasfa_core::model::HingeKind::Fixed]).unwrap();
    let f: Vec<f64> = modes.frequencies_hz[6..]
        .iter()
        .map(|x| x * 2.0 * std::f64::consts::PI)
        .collect();
    let near = f
        .iter()
        .copied()
        .min_by(|a, b| (a - w).abs().total_cmp(&(b - w).abs()))
        .unwrap();
    assert!((near - w).abs() / w < 1e-3, "{near} vs cantilever {w}");
}
