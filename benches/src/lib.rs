//! dasfa benchmarks: seeded synthetic components and spacecraft of any size.
//!
//! The wall-clock benches (`benches/wallclock.rs`, divan), the CI
//! instruction-count bench (`benches/ci_regression.rs`, gungraun) and the
//! numpy comparison (`compare_numpy.py` with the `invariants_npy` binary) all
//! measure [`ModalData::invariants_lumped`] and
//! [`Assembler::new`] + [`Assembler::assemble_at`](dasfa_core::assembly::Assembler::assemble_at)
//! on data made here (or, for the numpy comparison, by numpy and read from
//! `.npy` files), never on data that depends on the clock or the machine.
#![allow(non_snake_case)]

pub mod before;

use dasfa_core::assembly::Assembler;
use dasfa_core::modal::{GridId, ModalData, ModeShapes};
use dasfa_core::model::{
    Appendage, FlexBody, Hinge, HingeKind, ModeSelection, Mount, Reference, RigidCore, Spacecraft,
};
use nalgebra::{Matrix3, Vector3};

/// SplitMix64: a small, fast, seeded generator (the same stream on every
/// machine and run), enough for benchmark data.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator started at `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

/// A synthetic component of `n_nodes` nodes and `n_modes` modes, seeded.
///
/// Nodes are scattered in a `length` m cube starting at the origin, node 0
/// (grid 1) at the origin is the clamped node; masses are uniform in
/// `[0.5, 1.5] * total_mass / n_nodes` kg; with `rotary`, each node gets a
/// diagonal rotary inertia. Shapes are random, then scaled to unit generalised
/// mass (mass-normalised w.r.t. the lumped masses), frequencies `1..` Hz
/// increasing. The numbers mean nothing physically; the sizes, layout and
/// memory traffic are those of a real FE component.
pub fn synthetic_component(
    name: &str,
    n_nodes: usize,
    n_modes: usize,
    total_mass: f64,
    length: f64,
    rotary: bool,
    seed: u64,
) -> ModalData {
    let mut rng = SplitMix64::new(seed);
    let node_ids: Vec<GridId> = (1..=n_nodes as u32).map(GridId).collect();
    let positions: Vec<Vector3<f64>> = (0..n_nodes)
        .map(|j| {
            if j == 0 {
                Vector3::zeros()
            } else {
                Vector3::new(
                    rng.range(0.0, length),
                    rng.range(-0.1 * length, 0.1 * length),
                    rng.range(0.0, 0.02 * length),
                )
            }
        })
        .collect();
    let mean = total_mass / n_nodes as f64;
    let masses: Vec<f64> = (0..n_nodes).map(|_| mean * rng.range(0.5, 1.5)).collect();
    let rotary_inertia = rotary.then(|| {
        (0..n_nodes)
            .map(|_| {
                Matrix3::from_diagonal(&Vector3::new(
                    rng.range(0.5, 1.5),
                    rng.range(0.5, 1.5),
                    rng.range(0.5, 1.5),
                )) * (1e-4 * mean)
            })
            .collect::<Vec<_>>()
    });
    let mut shapes = ModeShapes::zeros(n_modes, n_nodes);
    for k in 0..n_modes {
        let mut gm = 0.0;
        for j in 0..n_nodes {
            let mut v = [0.0; 6];
            for x in v.iter_mut() {
                *x = rng.range(-1.0, 1.0);
            }
            let t = Vector3::new(v[0], v[1], v[2]);
            gm += masses[j] * t.norm_squared();
            if let Some(ri) = &rotary_inertia {
                let w = Vector3::new(v[3], v[4], v[5]);
                gm += w.dot(&(ri[j] * w));
            }
            shapes.set(k, j, v);
        }
        let f = 1.0 / gm.sqrt();
        for j in 0..n_nodes {
            let v = shapes.at(k, j).map(|x| x * f);
            shapes.set(k, j, v);
        }
    }
    ModalData {
        name: name.to_string(),
        origin: format!("synthetic (seed {seed})"),
        node_ids,
        positions,
        masses: Some(masses),
        rotary_inertia,
        clamped: vec![GridId(1)],
        mode_ids: (1..=n_modes as u32).collect(),
        frequencies_hz: (0..n_modes).map(|k| 1.0 + 0.5 * k as f64).collect(),
        damping: None,
        shapes: Some(shapes),
        rigid_mass: None,
        participation: None,
        notes: Vec::new(),
        edges: Vec::new(),
    }
}

/// Size of a synthetic spacecraft: a flexible body and `n_appendages`
/// appendages of the same size.
#[derive(Debug, Clone, Copy)]
pub struct SpacecraftSize {
    /// Nodes of the body model.
    pub body_nodes: usize,
    /// Kept modes of the body.
    pub body_modes: usize,
    /// Number of appendages (at most 4 sit on distinct body grids).
    pub n_appendages: usize,
    /// Nodes of each appendage.
    pub appendage_nodes: usize,
    /// Kept modes of each appendage.
    pub appendage_modes: usize,
}

impl SpacecraftSize {
    /// Total node-modes of the model: `sum nodes_c * modes_c`, the size the
    /// invariants' cost is linear in.
    pub fn node_modes(&self) -> usize {
        self.body_nodes * self.body_modes
            + self.n_appendages * self.appendage_nodes * self.appendage_modes
    }
}

/// A synthetic spacecraft (seeded): rigid core, flexible body clamped at grid
/// 1, appendages hung on body grids 2, 3, ... with free hinges about their z
/// axes, the body's rotation at the hinges coupled.
pub fn synthetic_spacecraft(size: SpacecraftSize, seed: u64) -> Spacecraft {
    let body = synthetic_component(
        "body",
        size.body_nodes,
        size.body_modes,
        400.0,
        2.0,
        true,
        seed,
    );
    let appendages = (0..size.n_appendages)
        .map(|i| {
            let data = synthetic_component(
                &format!("array{}", i + 1),
                size.appendage_nodes,
                size.appendage_modes,
                40.0,
                6.0,
                true,
                seed.wrapping_add(1 + i as u64),
            );
            let angle = std::f64::consts::FRAC_PI_2 * i as f64;
            Appendage {
                name: data.name.clone(),
                damping: vec![0.005; size.appendage_modes],
                data,
                clamp: GridId(1),
                mount: Mount::BodyGrid(GridId(
                    2 + (i % size.body_nodes.saturating_sub(1).max(1)) as u32,
                )),
                R_BA0: Matrix3::new(
                    angle.cos(),
                    -angle.sin(),
                    0.0,
                    angle.sin(),
                    angle.cos(),
                    0.0,
                    0.0,
                    0.0,
                    1.0,
                ),
                hinge: Hinge {
                    kind: HingeKind::Free,
                    angle: 0.1 * i as f64,
                    stiffness: 10.0,
                    damping: 1.0,
                    ..Hinge::locked()
                },
                selection: ModeSelection::default(),
            }
        })
        .collect();
    Spacecraft {
        name: format!("synthetic-{seed}"),
        hinge_rotation: true,
        reference: Reference::CenterOfMass,
        core: RigidCore {
            mass: 800.0,
            center_of_mass: Vector3::new(0.0, 0.0, -0.5),
            inertia: Matrix3::from_diagonal(&Vector3::new(400.0, 450.0, 300.0)),
        },
        body: Some(FlexBody {
            name: "body".into(),
            interface: GridId(1),
            damping: vec![0.01; size.body_modes],
            selection: ModeSelection::default(),
            data: body,
        }),
        appendages,
    }
}

/// Full assembly of `sc` at its own hinge angles: invariants of every
/// component, then `M`, `K`, `D` and the coefficients. Returns the number of
/// DOFs and the trace of `M` (so that nothing is optimised away).
pub fn assemble(sc: &Spacecraft) -> (usize, f64) {
    let asm = Assembler::new(sc).expect("synthetic spacecraft assembles");
    let model = asm.assemble().expect("synthetic spacecraft assembles");
    (model.layout.n, model.mass_matrix.trace())
}

/// CPU time of the calling thread, s (`/proc/thread-self/schedstat`; NaN
/// where it cannot be read): the simulation benches' clock, unaffected by
/// other processes on a shared machine.
pub fn cpu_time() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap_or_default();
    s.split_whitespace()
        .next()
        .and_then(|x| x.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

/// Run scenario `s` of the spacecraft `asm` assembles, keeping every log
/// sample: the samples, the integrator's work counts and the run's CPU
/// time, s ([`cpu_time`]).
pub fn run(
    asm: &Assembler,
    s: &dasfa_core::sim::Scenario,
) -> (Vec<dasfa_core::sim::Sample>, dasfa_core::sim::Stats, f64) {
    let mut sim = dasfa_core::sim::Simulation::new(asm, s).expect("simulation");
    let mut out: Vec<dasfa_core::sim::Sample> = Vec::new();
    let c0 = cpu_time();
    let st = sim.run(&mut out, &mut |_, _| {}).expect("run");
    (out, st, cpu_time() - c0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthetic_component_is_valid_and_mass_normalised() {
        let d = synthetic_component("c", 50, 4, 10.0, 1.0, true, 7);
        d.validate().unwrap();
        let inv = d.invariants_lumped(&Vector3::zeros()).unwrap();
        for gm in &inv.generalized_mass {
            assert!((gm - 1.0).abs() < 1e-12, "{gm}");
        }
        assert!((inv.m - d.masses.as_ref().unwrap().iter().sum::<f64>()).abs() < 1e-12);
    }

    #[test]
    fn synthetic_spacecraft_assembles_to_a_positive_definite_mass_matrix() {
        let size = SpacecraftSize {
            body_nodes: 40,
            body_modes: 5,
            n_appendages: 3,
            appendage_nodes: 30,
            appendage_modes: 4,
        };
        let sc = synthetic_spacecraft(size, 3);
        let model = Assembler::new(&sc).unwrap().assemble().unwrap();
        assert_eq!(model.layout.n, 6 + 3 + 5 + 3 * 4);
        assert!(model.mass_matrix.clone().cholesky().is_some());
    }

    #[test]
    fn same_seed_same_data() {
        let a = synthetic_component("c", 20, 3, 1.0, 1.0, false, 11);
        let b = synthetic_component("c", 20, 3, 1.0, 1.0, false, 11);
        assert_eq!(a.shapes, b.shapes);
        assert_eq!(a.positions, b.positions);
    }
}
