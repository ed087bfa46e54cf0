//! CI regression bench: instruction counts (callgrind via gungraun) of a
//! fixed, seeded, single-threaded assembly, the invariants kernel and the
//! DASFA 2.0 simulation right-hand side. Run it through
//! `benches/ci_regression.sh`, which compares the counts with the committed
//! baseline `benches/baseline/ci_regression.json` and fails on a rise.
use std::hint::black_box;

use dasfa_benches::{assemble, synthetic_component, synthetic_spacecraft, SpacecraftSize};
use dasfa_core::assembly::Assembler;
use dasfa_core::modal::ModalData;
use dasfa_core::model::Spacecraft;
use dasfa_core::sim::{load_scenario, OdeSystem, Rhs, Simulation};
use gungraun::{library_benchmark, library_benchmark_group, main, LibraryBenchmarkConfig};
use nalgebra::Vector3;

/// One rayon thread, and it is this one: the parallel loops then run inline
/// on the benchmarked thread, so callgrind counts all of their work (a pool
/// thread's work would fall outside the measured function) and the count does
/// not depend on how the work was split.
fn single_thread() {
    // An error means the pool exists already (a second setup in this process).
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .use_current_thread()
        .build_global();
}

/// The fixed CI case: body 600 nodes x 20 modes, 3 appendages of 300 nodes x
/// 12 modes, seed 2026.
pub const CI_SIZE: SpacecraftSize = SpacecraftSize {
    body_nodes: 600,
    body_modes: 20,
    n_appendages: 3,
    appendage_nodes: 300,
    appendage_modes: 12,
};

fn spacecraft() -> Spacecraft {
    single_thread();
    synthetic_spacecraft(CI_SIZE, 2026)
}

fn component() -> ModalData {
    single_thread();
    synthetic_component("c", 2_000, 30, 50.0, 5.0, true, 2026)
}

// Full assembly: invariants of every component, M, K, D, coefficients.
#[library_benchmark]
#[bench::ci_case(spacecraft())]
fn assembly(sc: Spacecraft) -> (usize, f64) {
    black_box(assemble(&sc))
}

// The hot loop alone: invariants of one 2000-node x 30-mode component.
#[library_benchmark]
#[bench::ci_case(component())]
fn invariants(data: ModalData) -> f64 {
    let inv = data
        .invariants_lumped(&Vector3::zeros())
        .expect("invariants");
    black_box(inv.L.sum() + inv.H.sum())
}

/// The DASFA 2.0 example (examples/dasfa2: two arrays on the flexible
/// module, one driven, an antenna on the core) and its slew scenario.
fn dasfa2() -> Simulation {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/dasfa2");
    let doc = dasfa_core::model::load_model(&root.join("model.toml")).expect("model");
    let scen = load_scenario(&root.join("slew.toml")).expect("scenario");
    let asm = Assembler::new(&doc.spacecraft).expect("assembler");
    Simulation::new(&asm, &scen).expect("simulation")
}

// The simulation's right-hand side: 100 evaluations of the DASFA 2.0 slew at
// fixed states and times (the drive angle changes every call).
#[library_benchmark]
#[bench::dasfa2(dasfa2())]
fn dasfa2_rhs(sim: Simulation) -> f64 {
    let y0 = sim.initial_state().to_vec();
    let mut y1 = y0.clone();
    for (k, v) in y1.iter_mut().enumerate().skip(7) {
        *v += 1e-4 * (1.0 + (k % 5) as f64);
    }
    let mut rhs = Rhs::new(&sim);
    let mut dy = vec![0.0; y0.len()];
    let mut acc = 0.0;
    for i in 0..100 {
        let y = if i % 2 == 0 { &y0 } else { &y1 };
        rhs.rhs(1.0 + 1e-3 * i as f64, y, &mut dy).expect("rhs");
        acc += dy[dy.len() - 1];
    }
    black_box(acc)
}

library_benchmark_group!(name = ci; benchmarks = assembly, invariants, dasfa2_rhs);

// The simulation kernel's portable scalar path (`DASFA_SIMD=scalar`,
// sim/dynamics/mod.rs): valgrind 3.19 (Debian 12) stops with SIGILL on a
// register-to-register VMOVQ encoding that the compiler may or may not pick
// in the AVX2 kernel, depending on the build's code layout.
main!(
    config = LibraryBenchmarkConfig::default().env("DASFA_SIMD", "scalar"),
    library_benchmark_groups = ci
);
