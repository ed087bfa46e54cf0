//! LPV model sets and Campbell diagrams (docs/lpv.md): a set's point is the
//! single model at that angle, in one basis; the reduced set is one
//! projection; the linear-interpolation error vanishes where the model
//! cannot depend on the angle (an axisymmetric appendage turning about its
//! axis) and falls as h^2 where it does; mode tracking follows the shape
//! through a crossing of two branches (a torsion mode whose frequency is
//! known in closed form crossing a bending mode that turns with the hinge).
#![allow(non_snake_case)]

use std::path::{Path, PathBuf};

use dasfa_core::campbell::{mac, track, CampbellDiagram};
use dasfa_core::linear::log_grid;
use dasfa_core::lpv::{grid_at, LpvOptions, LpvSet};
use dasfa_core::modal::{GridId, ModalData, ModeShapes};
use dasfa_core::model::{
    parse_model, Appendage, Hinge, HingeKind, ModeSelection, Mount, Reference, RigidCore,
    Spacecraft,
};
use dasfa_core::workflow::{AngleGrid, AngleOverride, Stage, Study};
use dasfa_tests::spacecraft::reduced_composite;
use nalgebra::{DMatrix, Matrix3, Vector3};

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples")
}

use dasfa_tests::spacecraft::memory_study as study;

fn grid(name: &str, deg: &[f64]) -> AngleGrid {
    AngleGrid {
        name: name.into(),
        angles: deg.iter().map(|d| d.to_radians()).collect(),
    }
}

fn options(n_freq: usize) -> LpvOptions {
    LpvOptions {
        frequencies_hz: log_grid(0.01, 100.0, n_freq),
        ..Default::default()
    }
}

/// Torsion frequency of the boom clamped, Hz.
const F_TORSION: f64 = 1.5;
/// Bending frequency of the boom clamped, Hz.
const F_BENDING: f64 = 1.0;
/// The boom's nodal rotary inertia about its axis, kg m^2 (the other two axes 0.1).
const J_AXIS: f64 = 0.4;
/// Core inertia about x (the hinge axis), kg m^2.
const CORE_IXX: f64 = 100.0;

/// A rigid core (principal axes along B, centre of mass at the origin,
/// `I_zz` much smaller than `I_yy`) with a boom along B's x axis on a driven
/// hinge about that axis. The boom: two nodes of 5 kg at 1 and 2 m on the
/// axis, rotary inertia `diag(J_AXIS, 0.1, 0.1)` each, so its mass is
/// invariant under the hinge rotation; a torsion mode (rotation about the
/// axis) and, with `bending`, a bending mode along A's y.
///
/// Torsion couples only to the core's rotation about x, which no turn of
/// the hinge changes: its free-free frequency is
/// `f = f_t / sqrt(1 - Gamma^2 / I_xx)` with `Gamma = sum J_axis phi_rx`
/// and `I_xx` the whole spacecraft's moment about the axis. Bending along
/// B's y reacts on the small `I_zz`, along B's z on the large `I_yy`, so its
/// frequency falls as the hinge turns from 0 to 90 deg, through the torsion
/// frequency.
fn boom(bending: bool) -> Spacecraft {
    let a = 1.0 / (J_AXIS * 0.25 + J_AXIS).sqrt(); // torsion: Rx = a/2, a
    let b = 1.0 / (5.0f64 * 0.25 + 5.0).sqrt(); // bending: Ty = b/2, b
    let nm = if bending { 2 } else { 1 };
    let mut shapes = vec![0.0; nm * 3 * 6];
    // data[(k * n_nodes + j) * 6 + d]
    shapes[6 + 3] = 0.5 * a;
    shapes[2 * 6 + 3] = a;
    if bending {
        shapes[(3 + 1) * 6 + 1] = 0.5 * b;
        shapes[(3 + 2) * 6 + 1] = b;
    }
    let rot = Matrix3::from_diagonal(&Vector3::new(J_AXIS, 0.1, 0.1));
    let mut freqs = vec![F_TORSION];
    if bending {
        freqs.push(F_BENDING);
    }
    let data = ModalData {
        name: "boom".into(),
        origin: "test".into(),
        node_ids: vec![GridId(1), GridId(2), GridId(3)],
        positions: vec![
            Vector3::zeros(),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(2.0, 0.0, 0.0),
        ],
        masses: Some(vec![0.0, 5.0, 5.0]),
        rotary_inertia: Some(vec![Matrix3::zeros(), rot, rot]),
        clamped: vec![GridId(1)],
        mode_ids: (1..=nm as u32).collect(),
        frequencies_hz: freqs,
        shapes: Some(ModeShapes::new(nm, 3, shapes).unwrap()),
        ..Default::default()
    };
    Spacecraft {
        name: "boom".into(),
        hinge_rotation: true,
        reference: Reference::CenterOfMass,
        core: RigidCore {
            mass: 100.0,
            center_of_mass: Vector3::zeros(),
            inertia: Matrix3::from_diagonal(&Vector3::new(CORE_IXX, 110.0, 15.0)),
        },
        body: None,
        appendages: vec![Appendage {
            name: "boom".into(),
            data,
            clamp: GridId(1),
            mount: Mount::Core(Vector3::new(0.5, 0.0, 0.0)),
            R_BA0: Matrix3::identity(),
            hinge: Hinge {
                axis: Vector3::x(),
                kind: HingeKind::Driven,
                angle: 0.0,
                stiffness: 0.0,
                damping: 0.0,
                rate: 0.0,
            },
            damping: vec![0.01; nm],
            selection: ModeSelection::default(),
        }],
    }
}

/// The torsion mode's free-free frequency in closed form, Hz (see [`boom`]).
fn torsion_free_free_hz() -> f64 {
    let a = 1.0 / (J_AXIS * 0.25 + J_AXIS).sqrt();
    let gamma = J_AXIS * (0.5 * a + a);
    let ixx = CORE_IXX + 2.0 * J_AXIS; // the boom's masses lie on the axis
    F_TORSION / (1.0 - gamma * gamma / ixx).sqrt()
}

fn max_rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    let s = a.amax().max(b.amax()).max(1e-300);
    (a - b).amax() / s
}

/// dasfa1 with `[linear].angles` for array_my, so that the set's other
/// hinges must come from the linear angle rule.
fn dasfa1_study() -> Study {
    let path = examples().join("dasfa1/model.toml");
    let text = std::fs::read_to_string(&path).unwrap()
        + "\n[linear]\nangles = { array_my = 10.0 }\ninputs = [\"torque\"]\noutputs = [\"attitude\", \"rate\"]\n";
    Study::new(parse_model(&text, &path).unwrap()).unwrap()
}

#[test]
fn a_set_point_is_the_single_model_in_one_basis_and_the_reduced_set_is_one_projection() {
    let study = dasfa1_study();
    let opts = study.linear_config().unwrap().options;
    let base = study.angles(Stage::Linearize, &[]).unwrap();
    let g = grid_at(&study, &base, &[grid("array_py", &[0.0, 30.0, 60.0])]);
    let lpv = LpvOptions {
        reduce_order: Some(16),
        ..options(40)
    };
    let set = LpvSet::new(&study, &g, &opts, &lpv).unwrap();
    assert_eq!(set.len(), 3);
    let ip = study.spacecraft().appendage_index("array_py").unwrap();
    let im = study.spacecraft().appendage_index("array_my").unwrap();
    for (k, deg) in [0.0f64, 30.0, 60.0].iter().enumerate() {
        assert!((set.angles[k][ip].to_degrees() - deg).abs() < 1e-12);
        assert!(
            (set.angles[k][im].to_degrees() - 10.0).abs() < 1e-12,
            "[linear].angles"
        );
        // `dasfa linearize --angle array_py=DEG`: the angle rule with one override
        let o = AngleOverride {
            name: "array_py".into(),
            angle: deg.to_radians(),
        };
        let a = study.angles(Stage::Linearize, &[o]).unwrap();
        let single = study.linearize(&a, &opts, None).unwrap().state_space;
        let m = &set.models[k];
        assert_eq!(m.state_names, single.state_names, "one basis");
        assert_eq!(m.input_names, single.input_names);
        assert_eq!(m.output_names, single.output_names);
        for (x, y, what) in [
            (&m.A, &single.A, "A"),
            (&m.B, &single.B, "B"),
            (&m.C, &single.C, "C"),
            (&m.D, &single.D, "D"),
        ] {
            assert!(max_rel(x, y) <= 1e-12, "point {k} {what}");
        }
    }
    // the model does change with the angle (else the test above proves little)
    assert!(max_rel(&set.models[0].A, &set.models[2].A) > 1e-4);

    // the reduced set: states [xi; xi'; T_L z] with one T_L, T_R for all points
    let r = set.reduced.as_ref().unwrap();
    assert_eq!(r.order, 16);
    let nr = set.n_rigid;
    let (TL, TR) = (&r.projection_left, &r.projection_right);
    let k_el = TL.nrows();
    assert_eq!(k_el, 16 - 2 * nr);
    let I = TL * TR;
    assert!(
        max_rel(&I, &DMatrix::identity(k_el, k_el)) < 1e-8,
        "T_L T_R = I"
    );
    let E = &r.elastic_states;
    for (k, (full, red)) in set.models.iter().zip(&r.models).enumerate() {
        assert_eq!(red.state_names, r.models[0].state_names);
        let Aee = DMatrix::from_fn(E.len(), E.len(), |i, j| full.A[(E[i], E[j])]);
        let Be = DMatrix::from_fn(E.len(), full.n_inputs(), |i, j| full.B[(E[i], j)]);
        let o = 2 * nr;
        let Ar = red.A.view((o, o), (k_el, k_el)).into_owned();
        let Br = red.B.rows(o, k_el).into_owned();
        assert!(
            max_rel(&Ar, &(TL * &Aee * TR)) < 1e-9,
            "point {k}: A_r = T_L A T_R"
        );
        assert!(max_rel(&Br, &(TL * &Be)) < 1e-9, "point {k}: B_r = T_L B");
        // the elastic states do not see the rigid ones in the full model
        for &i in E {
            for j in (0..nr).chain(full.n_states() / 2..full.n_states() / 2 + nr) {
                assert_eq!(full.A[(i, j)], 0.0);
            }
        }
        let e = &r.errors[k];
        assert!(e.hinf_error.is_finite() && e.relative < 1.0, "{e:?}");
        let poles = red
            .A
            .view((o, o), (k_el, k_el))
            .into_owned()
            .complex_eigenvalues();
        let re = poles.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(e.max_real_pole, re);
    }
}

#[test]
fn the_reduced_set_of_full_order_is_exact() {
    let study = study(boom(true));
    let opts = study.linear_config().unwrap().options;
    let n = 2 * (3 + 2);
    let lpv = LpvOptions {
        reduce_order: Some(n),
        ..options(60)
    };
    let set = LpvSet::new(&study, &[grid("boom", &[0.0, 45.0, 90.0])], &opts, &lpv).unwrap();
    let r = set.reduced.unwrap();
    assert_eq!(r.order, n);
    for e in &r.errors {
        assert!(e.relative < 1e-8, "{e:?}");
    }
}

/// The axisymmetric torsion boom turning about its own axis: its masses lie
/// on the axis, its rotary inertia `diag(J, 0.1, 0.1)` and its only mode
/// (a rotation about the axis) are unchanged by `Rot(x, theta)`, so `M`,
/// `K`, `B` and `C` do not depend on the angle and the interpolated model
/// is the model: zero error up to round-off. With the bending mode (whose
/// direction turns) the error is not zero: the measure can fail.
#[test]
fn interpolation_error_is_zero_where_the_model_cannot_depend_on_the_angle() {
    let g = [grid("boom", &[0.0, 30.0, 60.0, 90.0])];
    let s = study(boom(false));
    let opts = s.linear_config().unwrap().options;
    let set = LpvSet::new(&s, &g, &opts, &options(60)).unwrap();
    assert_eq!(set.midpoints.len(), 3);
    for p in &set.midpoints {
        assert!(p.matrix_errors.iter().all(|e| *e < 1e-12), "{p:?}");
        assert!(p.response_error < 1e-10, "{p:?}");
        assert!(p.second_order_error < 1e-10, "{p:?}");
    }
    let s = study(boom(true));
    let set = LpvSet::new(&s, &g, &opts, &options(60)).unwrap();
    let worst = set
        .midpoints
        .iter()
        .map(|p| p.matrix_errors[0])
        .fold(0.0, f64::max);
    assert!(
        worst > 1e-3,
        "the bending boom depends on the angle: {worst:e}"
    );
}

/// Linear interpolation of a smooth `A(theta)` errs by `h^2/8 |A''|` at the
/// midpoint: halving the step divides the worst midpoint error by 4.
#[test]
fn interpolation_error_falls_as_h_squared() {
    let mut sc = reduced_composite(2, None);
    for a in &mut sc.appendages {
        a.damping = vec![0.02; a.damping.len()];
    }
    if let Some(b) = &mut sc.body {
        b.damping = vec![0.02; b.damping.len()];
    }
    let s = study(sc);
    let opts = s.linear_config().unwrap().options;
    let mut a_err = Vec::new();
    let mut g_err = Vec::new();
    for h in [20.0, 10.0, 5.0] {
        let n = (40.0 / h) as usize;
        let deg: Vec<f64> = (0..=n).map(|i| i as f64 * h).collect();
        let set = LpvSet::new(&s, &[grid("array_py", &deg)], &opts, &options(80)).unwrap();
        assert_eq!(set.midpoints.len(), n);
        a_err.push(
            set.midpoints
                .iter()
                .map(|p| p.matrix_errors[0])
                .fold(0.0, f64::max),
        );
        g_err.push(
            set.midpoints
                .iter()
                .map(|p| p.response_error)
                .fold(0.0, f64::max),
        );
    }
    for w in a_err.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (3.0..5.0).contains(&ratio),
            "A errors {a_err:?}: ratio {ratio}"
        );
    }
    assert!(g_err[2] < g_err[0], "response errors {g_err:?}");
    assert!(a_err[0] > 1e-8, "{a_err:?}");
}

#[test]
fn mac_of_a_mode_with_itself_is_one() {
    let s = study(boom(true));
    let m = s.modes(&s.at_angles(&[0.3]).unwrap()).unwrap();
    for k in m.n_rigid..m.frequencies_hz.len() {
        let v = m.shapes.column(k);
        assert!((mac(v.as_slice(), v.as_slice()) - 1.0).abs() < 1e-14);
        let w: Vec<f64> = v.iter().map(|x| -2.5 * x).collect();
        assert!(
            (mac(v.as_slice(), &w) - 1.0).abs() < 1e-14,
            "scale and sign free"
        );
    }
    let (a, b) = (m.shapes.column(m.n_rigid), m.shapes.column(m.n_rigid + 1));
    assert!(
        mac(a.as_slice(), b.as_slice()) < 1e-20,
        "torsion vs bending"
    );
    assert_eq!(mac(&[1.0, 0.0], &[0.0, 1.0]), 0.0);
    assert_eq!(mac(&[0.0, 0.0], &[0.0, 1.0]), 0.0);
    // tracking a swap: the columns of point 1 are those of point 0 reversed
    let p0 = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 0.1, 0.2]);
    let p1 = DMatrix::from_row_slice(3, 2, &[0.0, 1.0, 1.0, 0.0, 0.2, 0.1]);
    let t = track(&[p0, p1]).unwrap();
    assert_eq!(t.mode, vec![vec![0, 1], vec![1, 0]]);
    assert!(t.mac[0][0].is_nan() && (t.mac[1][0] - 1.0).abs() < 1e-15);
}

#[test]
fn tracking_follows_the_shape_through_a_crossing() {
    let s = study(boom(true));
    let deg: Vec<f64> = (0..=9).map(|i| 10.0 * i as f64).collect();
    let base = s.angles(Stage::Build, &[]).unwrap();
    let c = CampbellDiagram::new(&s, &base, &grid("boom", &deg)).unwrap();
    assert_eq!(c.n_branches(), 2);
    let nr = 6; // free-free: three translations, three rotations (the driven hinge is held)
    let last = deg.len() - 1;
    let ft = torsion_free_free_hz();
    // the crossing: at 0 deg the torsion mode is the lower one, at 90 deg the higher
    assert!(c.frequencies_hz[0][0] < c.frequencies_hz[0][1]);
    assert!(c.frequencies_hz[last][0] > c.frequencies_hz[last][1]);
    assert_eq!(c.mode[0], vec![nr + 1, nr + 2]);
    assert_eq!(
        c.mode[last],
        vec![nr + 2, nr + 1],
        "branches swap places in frequency order"
    );
    for (k, d) in deg.iter().enumerate() {
        // branch 1 is the torsion mode at every angle: the closed-form frequency
        let f = c.frequencies_hz[k][0];
        assert!((f - ft).abs() < 1e-6 * ft, "{d} deg: {f} vs {ft}");
        if k > 0 {
            assert!(
                c.mac_to_previous[k][0] > 1.0 - 1e-9,
                "{:?}",
                c.mac_to_previous[k]
            );
            assert!(c.mac_to_previous[k][1] > 0.9, "{:?}", c.mac_to_previous[k]);
        }
    }
    // the bending branch sweeps through it
    let fb: Vec<f64> = c.frequencies_hz.iter().map(|f| f[1]).collect();
    assert!(fb[0] > 1.2 * ft && fb[last] < 0.9 * ft, "{fb:?}");

    // campbell.csv parses: header, one row per angle and branch
    let csv = c.csv();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("angle_deg,branch,frequency_hz,mac_to_previous,mode")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), deg.len() * 2);
    for (i, r) in rows.iter().enumerate() {
        let (k, b) = (i / 2, i % 2);
        assert_eq!(r.len(), 5);
        assert!((r[0] - deg[k]).abs() < 1e-9);
        assert_eq!(r[1], (b + 1) as f64);
        assert!((r[2] - c.frequencies_hz[k][b]).abs() <= 1e-8 * r[2]);
        assert_eq!(k == 0, r[3].is_nan());
        assert_eq!(r[4], c.mode[k][b] as f64);
    }
}
