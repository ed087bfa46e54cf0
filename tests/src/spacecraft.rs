//! Test spacecraft built from the beam FE assembler, with their full FE
//! reference models.
#![allow(non_snake_case, missing_docs, clippy::needless_range_loop)]

use std::collections::HashMap;

use dasfa_core::frame::{euler_intrinsic, rotation_about};
use dasfa_core::linear::{InputSpec, LinearOptions, OutputSpec, Translation};
use dasfa_core::modal::{GridId, ModalData, ModeShapes};
use dasfa_core::model::{
    Appendage, FlexBody, Hinge, HingeKind, ModeSelection, ModelDocument, Mount, Reference,
    RigidCore, Spacecraft, SpecOrigin,
};
use dasfa_core::workflow::Study;
use nalgebra::{Matrix3, Vector3};

use crate::{BeamProps, FeModel, Merge};

/// The body (module) FE model: a mast from the interface up, with a
/// cross-arm at the top; the interface node (id 1) is node 0.
pub fn body_fe() -> FeModel {
    let p = BeamProps::rod(0.05, 7.0e10, 2700.0);
    let mut fe = FeModel::new();
    let i = fe.add_node(1, Vector3::new(0.0, 0.0, 0.6));
    let mast = fe.add_chain(i, Vector3::new(0.0, 0.0, 2.6), 6, 2, &p, &Vector3::x());
    let top = *mast.last().unwrap();
    fe.add_chain(top, Vector3::new(0.0, 1.5, 2.6), 3, 20, &p, &Vector3::z());
    fe.add_chain(top, Vector3::new(0.0, -1.5, 2.6), 3, 30, &p, &Vector3::z());
    fe.add_mass(
        top,
        20.0,
        Matrix3::from_diagonal(&Vector3::new(0.4, 0.5, 0.6)),
    );
    fe
}

/// An appendage FE model in its own frame A: a beam along A's x from the
/// clamp node (id 100, at the origin) with a tip mass; unequal bending
/// stiffnesses so that a rotation about its axis matters.
pub fn array_fe(length: f64, n_el: usize, tip_mass: f64) -> FeModel {
    let mut p = BeamProps::rod(0.03, 7.0e10, 2700.0);
    p.Iz *= 3.0;
    let mut fe = FeModel::new();
    let c = fe.add_node(100, Vector3::zeros());
    fe.add_mass(c, 0.7, Matrix3::identity() * 1e-3);
    let chain = fe.add_chain(
        c,
        Vector3::new(length, 0.0, 0.0),
        n_el,
        101,
        &p,
        &Vector3::new(0.0, 1.0, 0.2).normalize(),
    );
    let tip = *chain.last().unwrap();
    fe.add_mass(
        tip,
        tip_mass,
        Matrix3::from_diagonal(&Vector3::new(0.05, 0.02, 0.03)),
    );
    fe
}

pub struct FeSpacecraft {
    pub spacecraft: Spacecraft,
    /// free-free frequencies of the full FE model, Hz
    pub reference_hz: Vec<f64>,
}

pub fn core() -> RigidCore {
    RigidCore {
        mass: 500.0,
        center_of_mass: Vector3::new(0.1, -0.05, 0.02),
        inertia: Matrix3::new(300.0, 5.0, -3.0, 5.0, 350.0, 7.0, -3.0, 7.0, 400.0),
    }
}

fn fixed(axis: Vector3<f64>, deg: f64) -> Hinge {
    Hinge {
        axis,
        kind: HingeKind::Fixed,
        angle: deg.to_radians(),
        stiffness: 0.0,
        damping: 0.0,
        rate: 0.0,
    }
}

/// A DASFA 2.0 spacecraft: core + flexible module + two arrays on the module
/// (rotated, hinge angles 30 and -20 deg) + an antenna on the core; and the
/// same spacecraft as one FE model.
pub fn composite_spacecraft(hinge_rotation: bool) -> FeSpacecraft {
    let body = body_fe();
    let a1 = array_fe(3.0, 8, 2.0);
    let a2 = array_fe(2.5, 8, 1.5);
    let a3 = array_fe(1.2, 6, 3.0);
    let body_data = body.clamped_modes("module", &[0]);
    let app = |fe: &FeModel, name: &str| fe.clamped_modes(name, &[0]);
    let R1 = euler_intrinsic("ZYX", [90f64.to_radians(), 0.0, 0.0]).unwrap();
    let R2 = Matrix3::new(0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0); // A x -> -y
    let R3 = euler_intrinsic(
        "ZYX",
        [10f64.to_radians(), -30f64.to_radians(), 5f64.to_radians()],
    )
    .unwrap();
    let h = Vector3::x();
    let h3 = Vector3::new(0.0, 1.0, 1.0).normalize();
    let apps = vec![
        (
            a1,
            "array_py",
            Mount::BodyGrid(GridId(22)),
            R1,
            fixed(h, 30.0),
        ),
        (
            a2,
            "array_my",
            Mount::BodyGrid(GridId(32)),
            R2,
            fixed(h, -20.0),
        ),
        (
            a3,
            "antenna",
            Mount::Core(Vector3::new(0.8, 0.0, 0.1)),
            R3,
            fixed(h3, 15.0),
        ),
    ];
    let core = core();
    // full FE model: node 0 = core master node at the B origin
    let nb = body.n_nodes();
    let n_app_nodes: usize = apps.iter().map(|a| a.0.n_nodes()).sum();
    let mut merge = Merge::new(1 + nb + n_app_nodes);
    merge.add_rigid(0, core.mass, &core.center_of_mass, &core.inertia);
    let body_map: Vec<usize> = (0..nb).map(|j| 1 + j).collect();
    merge.add(&body, &body_map, &Matrix3::identity(), &Vector3::zeros());
    let mut links = HashMap::new();
    links.insert(1usize, 0usize); // interface node follows the core
    let mut next = 1 + nb;
    let mut appendages = Vec::new();
    for (fe, name, mount, R0, hinge) in apps {
        let C = R0 * rotation_about(&hinge.axis, hinge.angle);
        let (P, clamp_global) = match mount {
            Mount::BodyGrid(g) => {
                let j = body.index(g.0);
                (body.pos[j], Some(1 + j))
            }
            Mount::Core(p) => (p, None),
        };
        let map: Vec<usize> = (0..fe.n_nodes())
            .map(|j| {
                if j == 0 {
                    if let Some(g) = clamp_global {
                        return g;
                    }
                }
                let g = next;
                next += 1;
                g
            })
            .collect();
        if clamp_global.is_none() {
            links.insert(map[0], 0);
        }
        merge.add(&fe, &map, &C, &P);
        let data = app(&fe, name);
        let n = data.n_modes();
        appendages.push(Appendage {
            name: name.into(),
            data,
            clamp: GridId(100),
            mount,
            R_BA0: R0,
            hinge,
            damping: vec![0.0; n],
            selection: ModeSelection::default(),
        });
    }
    // body-mounted clamp nodes are shared: drop the unused trailing nodes
    let merge = Merge {
        pos: merge.pos[..next].to_vec(),
        K: merge.K.view((0, 0), (6 * next, 6 * next)).into_owned(),
        M: merge.M.view((0, 0), (6 * next, 6 * next)).into_owned(),
    };
    let reference_hz = merge.frequencies_hz(&links);
    let nbm = body_data.n_modes();
    let spacecraft = Spacecraft {
        name: "composite".into(),
        hinge_rotation,
        reference: Reference::CenterOfMass,
        core,
        body: Some(FlexBody {
            name: "module".into(),
            data: body_data,
            interface: GridId(1),
            damping: vec![0.0; nbm],
            selection: ModeSelection::default(),
        }),
        appendages,
    };
    FeSpacecraft {
        spacecraft,
        reference_hz,
    }
}

/// The composite test spacecraft (hinge rotation on) with the first `k`
/// modes of each component, undamped, their frequencies replaced by
/// `freq(component, mode)` (Hz; component 0 is the body, then the
/// appendages) when given.
pub fn reduced_composite(k: usize, freq: Option<&dyn Fn(usize, usize) -> f64>) -> Spacecraft {
    let mut sc = composite_spacecraft(true).spacecraft;
    let keep: Vec<usize> = (0..k).collect();
    if let Some(b) = &mut sc.body {
        b.data = b.data.select_modes(&keep);
        if let Some(f) = freq {
            b.data.frequencies_hz = (0..k).map(|m| f(0, m)).collect();
        }
        b.damping = vec![0.0; k];
    }
    for (i, a) in sc.appendages.iter_mut().enumerate() {
        a.data = a.data.select_modes(&keep);
        if let Some(f) = freq {
            a.data.frequencies_hz = (0..k).map(|m| f(i + 1, m)).collect();
        }
        a.damping = vec![0.0; k];
    }
    sc
}

/// Linear-model options from channel strings (`docs/linear.md`).
pub fn linear_options(inputs: &[&str], outputs: &[&str], t: Translation) -> LinearOptions {
    LinearOptions {
        inputs: inputs
            .iter()
            .map(|s| InputSpec::parse(s).unwrap())
            .collect(),
        outputs: outputs
            .iter()
            .map(|s| OutputSpec::parse(s).unwrap())
            .collect(),
        translation: t,
    }
}

/// Polar moments about z of [`two_body_paddle`]: the paddle (two 5 kg
/// masses 1 m either side of the hinge) and the core, kg m^2.
pub const PADDLE_J: f64 = 10.0;
pub const PADDLE_CORE_J: f64 = 70.0;

/// A rigid paddle on a driven hinge about z through the centre of mass of a
/// rigid core, everything on one axis: the analytical two-body case.
pub fn two_body_paddle() -> Spacecraft {
    let data = ModalData {
        name: "paddle".into(),
        origin: "test".into(),
        node_ids: vec![GridId(1), GridId(2), GridId(3)],
        positions: vec![
            Vector3::zeros(),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(-1.0, 0.0, 0.0),
        ],
        masses: Some(vec![0.0, 5.0, 5.0]),
        clamped: vec![GridId(1)],
        shapes: Some(ModeShapes::zeros(0, 3)),
        ..Default::default()
    };
    Spacecraft {
        name: "two-body".into(),
        hinge_rotation: true,
        reference: Reference::Point(Vector3::zeros()),
        core: RigidCore {
            mass: 100.0,
            center_of_mass: Vector3::zeros(),
            inertia: Matrix3::from_diagonal(&Vector3::new(50.0, 60.0, PADDLE_CORE_J)),
        },
        body: None,
        appendages: vec![Appendage {
            name: "paddle".into(),
            data,
            clamp: GridId(1),
            mount: Mount::Core(Vector3::zeros()),
            R_BA0: Matrix3::identity(),
            hinge: Hinge {
                axis: Vector3::z(),
                kind: HingeKind::Driven,
                angle: 0.0,
                stiffness: 0.0,
                damping: 0.0,
                rate: 0.0,
            },
            damping: vec![],
            selection: ModeSelection::default(),
        }],
    }
}

/// The study of a spacecraft built in code: no file, no `[reduction]`,
/// `[linear]` or `[sweep]` table.
pub fn memory_study(sc: Spacecraft) -> Study {
    Study::new(ModelDocument {
        path: std::path::PathBuf::new(),
        spacecraft: sc,
        description: None,
        reduction: None,
        linear: None,
        sweep: None,
        origin: SpecOrigin::Memory,
        invariants: None,
    })
    .expect("a valid spacecraft")
}
