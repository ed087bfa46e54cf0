//! model.toml: the files reproduce the in-code model, frame and unit
//! invariance (docs/theory.md section 7 item 7), and validation errors that name
//! the key and the line.
#![allow(non_snake_case)]

use std::path::Path;

use dasfa_core::assembly::{system_modes, Assembler};
use dasfa_core::io::open::write_open;
use dasfa_core::model::{load_model, parse_model, Mount, Spacecraft};
use dasfa_tests::spacecraft::composite_spacecraft;
use nalgebra::{DMatrix, Matrix3, Vector3};
use serde_json::Value;

fn fmt3(v: &Vector3<f64>) -> String {
    format!("[{:.17e}, {:.17e}, {:.17e}]", v.x, v.y, v.z)
}

fn fmt33(m: &Matrix3<f64>) -> String {
    let r = |i: usize| {
        format!(
            "[{:.17e}, {:.17e}, {:.17e}]",
            m[(i, 0)],
            m[(i, 1)],
            m[(i, 2)]
        )
    };
    format!("[{}, {}, {}]", r(0), r(1), r(2))
}

/// Write `sc` as model.toml + open-format files into `dir` (SI).
fn write_model(sc: &Spacecraft, dir: &Path) -> std::path::PathBuf {
    let mut t = format!(
        "[model]\nname = \"{}\"\nhinge_rotation = {}\nreference = \"center_of_mass\"\n\n[core]\nmass = {:.17e}\ncenter_of_mass = {}\ninertia = {}\n",
        sc.name,
        sc.hinge_rotation,
        sc.core.mass,
        fmt3(&sc.core.center_of_mass),
        fmt33(&sc.core.inertia)
    );
    if let Some(b) = &sc.body {
        write_open(&b.data, &dir.join("body.json"), false).unwrap();
        t += &format!(
            "\n[body]\nname = \"{}\"\nmodal = \"body.json\"\ninterface_grid = {}\n",
            b.name, b.interface.0
        );
    }
    for a in &sc.appendages {
        let f = format!("{}.json", a.name);
        write_open(&a.data, &dir.join(&f), true).unwrap();
        let attach = match a.mount {
            Mount::Core(p) => format!("{{ core = {} }}", fmt3(&p)),
            Mount::BodyGrid(g) => format!("{{ body_grid = {} }}", g.0),
        };
        t += &format!(
            "\n[[appendage]]\nname = \"{}\"\nmodal = \"{f}\"\nclamp_grid = {}\nattach = {attach}\norientation = {{ dcm = {} }}\nhinge = {{ axis = {}, kind = \"fixed\", angle_deg = {:.17e} }}\n",
            a.name,
            a.clamp.0,
            fmt33(&a.R_BA0),
            fmt3(&a.hinge.axis),
            a.hinge.angle.to_degrees()
        );
    }
    let p = dir.join("model.toml");
    std::fs::write(&p, t).unwrap();
    p
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / a.amax().max(b.amax())
}

/// A 3 x n block as a `DMatrix`.
fn dm3x(m: &nalgebra::Matrix3xX<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(3, m.ncols(), |i, j| m[(i, j)])
}

#[test]
fn model_toml_and_open_files_reproduce_the_in_code_model() {
    let sc = composite_spacecraft(true).spacecraft;
    let dir = tempfile::tempdir().unwrap();
    let p = write_model(&sc, dir.path());
    let doc = load_model(&p).unwrap();
    let a = Assembler::new(&sc).unwrap().assemble().unwrap();
    let b = Assembler::new(&doc.spacecraft).unwrap().assemble().unwrap();
    assert_eq!(a.dof_names, b.dof_names);
    assert!(
        rel(&a.mass_matrix, &b.mass_matrix) < 1e-13,
        "{:.2e}",
        rel(&a.mass_matrix, &b.mass_matrix)
    );
}

/// Rewrite an SI open-format file in mm / t (shapes stay mass-normalised).
fn to_mm_t(src: &Path, dst: &Path) {
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(src).unwrap()).unwrap();
    let scale = |x: &mut Value, f: f64| {
        fn walk(x: &mut Value, f: f64) {
            match x {
                Value::Array(a) => a.iter_mut().for_each(|y| walk(y, f)),
                Value::Number(n) => *x = Value::from(n.as_f64().unwrap() * f),
                _ => {}
            }
        }
        walk(x, f)
    };
    v["units"] = serde_json::json!({"length": "mm", "mass": "t"});
    scale(&mut v["nodes"]["positions"], 1e3);
    scale(&mut v["masses"]["mass"], 1e-3);
    scale(&mut v["masses"]["rotary_inertia"], 1e-3 * 1e6);
    // t_file = t_SI sqrt(f_m); r_file = r_SI f_l sqrt(f_m), with f_m = 1000, f_l = 1e-3
    if let Value::Array(modes) = &mut v["modes"]["shapes"] {
        for m in modes {
            for node in m.as_array_mut().unwrap() {
                for (d, x) in node.as_array_mut().unwrap().iter_mut().enumerate() {
                    let f = if d < 3 {
                        1000f64.sqrt()
                    } else {
                        1e-3 * 1000f64.sqrt()
                    };
                    *x = Value::from(x.as_f64().unwrap() * f);
                }
            }
        }
    }
    std::fs::write(dst, serde_json::to_string(&v).unwrap()).unwrap();
}

#[test]
fn unit_invariance_mm_tonne_equals_si() {
    let mut sc = composite_spacecraft(true).spacecraft;
    sc.appendages.truncate(1);
    let dir = tempfile::tempdir().unwrap();
    let b = sc.body.as_ref().unwrap();
    let a = &sc.appendages[0];
    write_open(&b.data, &dir.path().join("body_si.json"), false).unwrap();
    write_open(&a.data, &dir.path().join("app_si.json"), false).unwrap();
    to_mm_t(
        &dir.path().join("body_si.json"),
        &dir.path().join("body_mm.json"),
    );
    to_mm_t(
        &dir.path().join("app_si.json"),
        &dir.path().join("app_mm.json"),
    );
    let core = &sc.core;
    let model = |units: &str, lf: f64, mf: f64, suffix: &str| {
        format!(
            "[model]\nname = \"u\"\nunits = {units}\n[core]\nmass = {}\ncenter_of_mass = {}\ninertia = {}\n[body]\nmodal = \"body_{suffix}.json\"\ninterface_grid = 1\n[[appendage]]\nname = \"a\"\nmodal = \"app_{suffix}.json\"\nclamp_grid = 100\nattach = {{ body_grid = 22 }}\norientation = {{ dcm = {} }}\nhinge = {{ axis = [1.0, 0.0, 0.0], kind = \"free\", angle_deg = 30.0, stiffness = {} }}\n",
            core.mass * mf,
            fmt3(&(core.center_of_mass * lf)),
            fmt33(&(core.inertia * mf * lf * lf)),
            fmt33(&a.R_BA0),
            250.0 * mf * lf * lf,
        )
    };
    let psi = dir.path().join("si.toml");
    let pmm = dir.path().join("mm.toml");
    std::fs::write(
        &psi,
        model("{ length = \"m\", mass = \"kg\" }", 1.0, 1.0, "si"),
    )
    .unwrap();
    std::fs::write(
        &pmm,
        model("{ length = \"mm\", mass = \"t\" }", 1e3, 1e-3, "mm"),
    )
    .unwrap();
    let m1 = Assembler::new(&load_model(&psi).unwrap().spacecraft)
        .unwrap()
        .assemble()
        .unwrap();
    let m2 = Assembler::new(&load_model(&pmm).unwrap().spacecraft)
        .unwrap()
        .assemble()
        .unwrap();
    assert!(
        rel(&m1.mass_matrix, &m2.mass_matrix) < 1e-12,
        "M differs by {:.2e}",
        rel(&m1.mass_matrix, &m2.mass_matrix)
    );
    assert!(rel(&m1.stiffness_matrix, &m2.stiffness_matrix) < 1e-12);
    assert!(
        (m1.stiffness_matrix[(6, 6)] - 250.0).abs() < 1e-9,
        "hinge stiffness in N m/rad"
    );
}

#[test]
fn frame_invariance_rotating_the_whole_model() {
    let sc = composite_spacecraft(true).spacecraft;
    let R = dasfa_core::frame::euler_intrinsic("ZXZ", [0.3, -1.1, 2.0]).unwrap();
    let mut rot = sc.clone();
    rot.core.center_of_mass = R * sc.core.center_of_mass;
    rot.core.inertia = R * sc.core.inertia * R.transpose();
    let b = rot.body.as_mut().unwrap();
    b.data = b.data.transformed(&R, &Vector3::zeros());
    for a in &mut rot.appendages {
        a.R_BA0 = R * a.R_BA0;
        if let Mount::Core(p) = a.mount {
            a.mount = Mount::Core(R * p);
        }
    }
    let asm1 = Assembler::new(&sc).unwrap();
    let asm2 = Assembler::new(&rot).unwrap();
    let m1 = asm1.assemble().unwrap();
    let m2 = asm2.assemble().unwrap();
    // M' = Q M Q^T with Q = blockdiag(R, R, I)
    let n = m1.layout.n;
    let mut Q = DMatrix::identity(n, n);
    Q.view_mut((0, 0), (3, 3)).copy_from(&R);
    Q.view_mut((3, 3), (3, 3)).copy_from(&R);
    let expect = &Q * &m1.mass_matrix * Q.transpose();
    assert!(
        rel(&expect, &m2.mass_matrix) < 1e-12,
        "{:.2e}",
        rel(&expect, &m2.mass_matrix)
    );
    let k = |a: &Assembler, m| {
        system_modes(
            m,
            &a.spacecraft
                .appendages
                .iter()
                .map(|x| x.hinge.kind)
                .collect::<Vec<_>>(),
        )
        .unwrap()
    };
    let f1 = k(&asm1, &m1).frequencies_hz;
    let f2 = k(&asm2, &m2).frequencies_hz;
    // A dense symmetric eigen-solution is accurate to about eps * lambda_max
    // absolute, i.e. ~1e-9 relative on the lowest modes of this stiff model.
    for (a, b) in f1.iter().zip(&f2).skip(6) {
        assert!((a - b).abs() < 1e-8 * a, "{a} vs {b}");
    }
    let F1 = &dm3x(&m1.coefficients.appendages[0].F_tai);
    let F2 = &dm3x(&m2.coefficients.appendages[0].F_tai);
    let RF1 = DMatrix::from_fn(3, 3, |i, j| R[(i, j)]) * F1;
    assert!(rel(&RF1, F2) < 1e-12);
}

fn err_of(toml: &str, files: &[(&str, &str)]) -> String {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    let p = dir.path().join("model.toml");
    std::fs::write(&p, toml).unwrap();
    match load_model(&p) {
        Ok(_) => panic!("expected an error for\n{toml}"),
        Err(e) => e.to_string(),
    }
}

const CORE: &str = "[model]\nname = \"t\"\n[core]\nmass = 10.0\ninertia = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n";

const BEAM: &str = r#"{"format": "dasfa-modal", "version": 1,
 "nodes": {"ids": [1, 2], "positions": [[0, 0, 0], [1, 0, 0]]},
 "masses": [{"node": 2, "mass": 2.0}],
 "clamped": [1],
 "modes": {"frequencies_hz": [1.5], "shapes": [[[0,0,0,0,0,0],[0,0.7071067811865476,0,0,0,0]]]}}"#;

fn app(extra: &str) -> String {
    format!("{CORE}\n[[appendage]]\nname = \"a\"\nmodal = \"beam.json\"\nclamp_grid = 1\nattach = {{ core = [1.0, 0.0, 0.0] }}\n{extra}")
}

#[test]
fn errors_name_the_key_and_the_line() {
    let e = err_of(&format!("{CORE}colour = \"red\"\n"), &[]);
    assert!(e.contains("colour") && e.contains("line 6"), "{e}");
    let e = err_of(&CORE.replace("mass = 10.0", "mass = -1.0"), &[]);
    assert!(e.contains("core.mass") && e.contains("line 4"), "{e}");
    let e = err_of(&CORE.replace("[0.0, 0.0, 1.0]]", "[0.0, 0.0, -1.0]]"), &[]);
    assert!(
        e.contains("core.inertia") && e.contains("positive definite"),
        "{e}"
    );
    let e = err_of(
        &app("orientation = { dcm = [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] }\n"),
        &[("beam.json", BEAM)],
    );
    assert!(
        e.contains("appendage[0].orientation.dcm")
            && e.contains("orthonormal")
            && e.contains("line 12"),
        "{e}"
    );
    let e = err_of(
        &app("hinge = { axis = [0.0, 0.0, 1.0], kind = \"spinning\" }\n"),
        &[("beam.json", BEAM)],
    );
    assert!(
        e.contains("appendage[0].hinge.kind") && e.contains("spinning"),
        "{e}"
    );
    let e = err_of(
        &app("").replace("clamp_grid = 1", "clamp_grid = 7"),
        &[("beam.json", BEAM)],
    );
    assert!(e.contains("clamp_grid") && e.contains("grid 7"), "{e}");
    let e = err_of(
        &app("").replace("clamp_grid = 1", "clamp_grid = 2"),
        &[("beam.json", BEAM)],
    );
    assert!(e.contains("not among the clamped nodes"), "{e}");
    let e = err_of(
        &app("").replace(
            "attach = { core = [1.0, 0.0, 0.0] }",
            "attach = { body_grid = 3 }",
        ),
        &[("beam.json", BEAM)],
    );
    assert!(e.contains("has no [body]"), "{e}");
    let e = err_of(
        &CORE.replace(
            "name = \"t\"",
            "name = \"t\"\nunits = { length = \"furlong\" }",
        ),
        &[],
    );
    assert!(
        e.contains("model.units.length") && e.contains("furlong") && e.contains("line 3"),
        "{e}"
    );
    let e = err_of(
        &app("modes = { max_frequency_hz = 1.0 }\n"),
        &[("beam.json", BEAM)],
    );
    assert!(e.contains("keeps no mode"), "{e}");
    let e = err_of(&app("damping = [0.01, 0.02]\n"), &[("beam.json", BEAM)]);
    assert!(
        e.contains("appendage[0].damping") && e.contains("2 values for the 1 kept modes"),
        "{e}"
    );
    let e = err_of(&app(""), &[]);
    assert!(
        e.contains("beam.json") && e.contains("does not exist"),
        "{e}"
    );
}

#[test]
fn bad_open_format_files_are_rejected_with_the_key() {
    let cases = [
        (BEAM.replace("1.5]", "-1.5]"), "frequency"),
        (
            BEAM.replace("\"clamped\": [1]", "\"clamped\": [9]"),
            "clamped[0]",
        ),
        (
            BEAM.replace(
                "[0,0.7071067811865476,0,0,0,0]]]",
                "[0,0.7071067811865476,0,0,0]]]",
            ),
            "modes.shapes",
        ),
        (BEAM.replace("\"mass\": 2.0", "\"mass\": -2.0"), "mass"),
        (BEAM.replace("\"version\": 1", "\"version\": 7"), "version"),
        (
            BEAM.replace("[1, 0, 0]]", "[1, 0, null]]"),
            "nodes.positions",
        ),
        (BEAM.replace("\"clamped\"", "\"clampd\""), "line"),
        (BEAM[..BEAM.len() / 2].to_string(), "line"),
    ];
    for (text, expect) in cases {
        let e = err_of(&app(""), &[("beam.json", &text)]);
        assert!(
            e.contains("beam.json") && e.contains(expect),
            "expected `{expect}` in: {e}"
        );
    }
}

#[test]
fn parse_model_resolves_paths_relative_to_the_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    std::fs::write(dir.path().join("sub/beam.json"), BEAM).unwrap();
    let text = app("").replace("beam.json", "sub/beam.json");
    let doc = parse_model(&text, &dir.path().join("model.toml")).unwrap();
    let inv = &Assembler::new(&doc.spacecraft).unwrap().appendages[0];
    // L = m T = 2 * 0.7071 (the one mass-normalised mode of a 2 kg point mass)
    assert!((inv.L[(1, 0)] - 2.0 * std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-15);
    assert!((inv.H[(2, 0)] - 2.0 * std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-15);
}
