//! Regenerates the modal files of `examples/` from the test beam FE
//! assembler: `cargo run -p dasfa-tests --bin gen-examples`.
//! The files are committed; this documents how they were made.
#![allow(non_snake_case)]

use std::path::Path;

use dasfa_core::io::open::write_open;
use dasfa_core::modal::ModalData;
use dasfa_tests::{BeamProps, FeModel};
use nalgebra::{Matrix3, Vector3};

/// A solar array in its own frame: a yoke from the hinge (grid 1, origin)
/// along +x, then a 4 m x 2 m panel frame with distributed cell mass.
fn solar_array() -> FeModel {
    let yoke = BeamProps::rod(0.025, 7.0e10, 2700.0);
    let mut frame = BeamProps::rod(0.02, 1.2e11, 1600.0);
    frame.Iz *= 4.0;
    let mut fe = FeModel::new();
    let h = fe.add_node(1, Vector3::zeros());
    let y = fe.add_chain(h, Vector3::new(0.8, 0.0, 0.0), 2, 2, &yoke, &Vector3::y());
    let root = *y.last().unwrap();
    let n_x = 6;
    let mut left = Vec::new();
    let mut right = Vec::new();
    for i in 0..=n_x {
        let x = 0.8 + 4.0 * i as f64 / n_x as f64;
        left.push(fe.add_node(100 + i as u32, Vector3::new(x, 1.0, 0.0)));
        right.push(fe.add_node(200 + i as u32, Vector3::new(x, -1.0, 0.0)));
    }
    // yoke root to the panel's first cross member
    fe.add_beam(root, left[0], &yoke, &Vector3::z());
    fe.add_beam(root, right[0], &yoke, &Vector3::z());
    for i in 0..n_x {
        fe.add_beam(left[i], left[i + 1], &frame, &Vector3::z());
        fe.add_beam(right[i], right[i + 1], &frame, &Vector3::z());
    }
    for i in 1..=n_x {
        fe.add_beam(left[i], right[i], &frame, &Vector3::z());
    }
    // cells: 1.2 kg/m^2 over 8 m^2 on the frame nodes
    let per_node = 1.2 * 8.0 / (2.0 * (n_x + 1) as f64);
    for &j in left.iter().chain(&right) {
        fe.add_mass(j, per_node, Matrix3::identity() * 1e-3);
    }
    fe
}

/// An antenna: a 1.5 m boom with a 12 kg reflector at its tip.
fn antenna() -> FeModel {
    let boom = BeamProps::rod(0.03, 7.0e10, 2700.0);
    let mut fe = FeModel::new();
    let h = fe.add_node(1, Vector3::zeros());
    let c = fe.add_chain(h, Vector3::new(1.5, 0.0, 0.0), 5, 2, &boom, &Vector3::y());
    fe.add_mass(
        *c.last().unwrap(),
        12.0,
        Matrix3::from_diagonal(&Vector3::new(1.2, 0.7, 0.7)),
    );
    fe
}

/// A truss module (the DASFA 2.0 flexible body), in B: a 3 m mast from the
/// core interface (grid 1 at z = 1.0) with a 5 m cross-boom at its top; the
/// arrays hang on grids 120 (+y tip) and 220 (-y tip).
fn module() -> FeModel {
    let mast = BeamProps::rod(0.06, 7.0e10, 2700.0);
    let boom = BeamProps::rod(0.04, 7.0e10, 2700.0);
    let mut fe = FeModel::new();
    let i = fe.add_node(1, Vector3::new(0.0, 0.0, 1.0));
    let m = fe.add_chain(i, Vector3::new(0.0, 0.0, 4.0), 6, 2, &mast, &Vector3::x());
    let top = *m.last().unwrap();
    fe.add_mass(
        top,
        35.0,
        Matrix3::from_diagonal(&Vector3::new(2.0, 2.0, 3.0)),
    );
    let py = fe.add_chain(
        top,
        Vector3::new(0.0, 2.5, 4.0),
        5,
        116,
        &boom,
        &Vector3::z(),
    );
    let my = fe.add_chain(
        top,
        Vector3::new(0.0, -2.5, 4.0),
        5,
        216,
        &boom,
        &Vector3::z(),
    );
    fe.add_mass(*py.last().unwrap(), 8.0, Matrix3::identity() * 0.2);
    fe.add_mass(*my.last().unwrap(), 8.0, Matrix3::identity() * 0.2);
    fe
}

fn write(data: ModalData, n: usize, path: &Path) {
    let n = n.min(data.n_modes());
    let mut d = data.select_modes(&(0..n).collect::<Vec<_>>());
    d.origin = String::new();
    write_open(&d, path, false).expect("write example");
    println!(
        "wrote {} ({} nodes, {} modes, first {:.3} Hz)",
        path.display(),
        d.n_nodes(),
        n,
        d.frequencies_hz[0]
    );
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
    let sa = solar_array();
    let ant = antenna();
    let md = module();
    for dir in ["dasfa1", "dasfa2"] {
        std::fs::create_dir_all(root.join(dir)).unwrap();
    }
    write(
        sa.clamped_modes("solar_array", &[0]),
        40,
        &root.join("dasfa1/solar_array.json"),
    );
    write(
        ant.clamped_modes("antenna", &[0]),
        20,
        &root.join("dasfa1/antenna.json"),
    );
    write(
        sa.clamped_modes("solar_array", &[0]),
        40,
        &root.join("dasfa2/solar_array.json"),
    );
    write(
        ant.clamped_modes("antenna", &[0]),
        20,
        &root.join("dasfa2/antenna.json"),
    );
    write(
        md.clamped_modes("truss_module", &[0]),
        40,
        &root.join("dasfa2/truss_module.json"),
    );
}
