//! Wall-clock benches (divan): `cargo bench -p dasfa-benches --bench wallclock`.
//!
//! Throughput is printed as `item/s` where one item is one node-mode (one
//! node's six DOFs in one mode): the invariants cost is linear in that count.
//! Pick sizes by name, e.g. `... --bench wallclock -- invariants 20000x100`.
use dasfa_benches::{assemble, synthetic_component, synthetic_spacecraft, SpacecraftSize};
use divan::counter::ItemsCount;
use divan::{black_box, Bencher};
use nalgebra::Vector3;

fn main() {
    divan::main();
}

/// `NODESxMODES` of the invariants bench.
const INVARIANT_SIZES: &[&str] = &[
    "1000x10",
    "1000x100",
    "5000x50",
    "5000x200",
    "20000x10",
    "20000x100",
    "20000x200",
];

/// Invariants `m, s, J, L, H` of one component (with rotary inertia, as a
/// CONM2-bearing NASTRAN model has), about its clamp node.
#[divan::bench(args = INVARIANT_SIZES, sample_count = 20)]
fn invariants(bencher: Bencher, size: &str) {
    let (n, k) = parse(size);
    let data = synthetic_component("c", n, k, 50.0, 5.0, true, 42);
    let p = Vector3::zeros();
    bencher.counter(ItemsCount::new(n * k)).bench(|| {
        black_box(&data)
            .invariants_lumped(black_box(&p))
            .expect("invariants")
    });
}

/// The same without rotary inertias (translational masses only).
#[divan::bench(args = INVARIANT_SIZES, sample_count = 20)]
fn invariants_no_rotary(bencher: Bencher, size: &str) {
    let (n, k) = parse(size);
    let data = synthetic_component("c", n, k, 50.0, 5.0, false, 42);
    let p = Vector3::zeros();
    bencher.counter(ItemsCount::new(n * k)).bench(|| {
        black_box(&data)
            .invariants_lumped(black_box(&p))
            .expect("invariants")
    });
}

/// `bodyNODESxMODES+APPENDAGESxNODESxMODES` of the assembly bench.
const SPACECRAFT_SIZES: &[&str] = &[
    "body1000x20+2x500x10",
    "body5000x50+2x2000x30",
    "body5000x50+4x2000x30",
    "body20000x100+4x5000x50",
];

/// Full assembly: `Assembler::new` (all invariants, checks, hinge rows) and
/// `assemble` (M, K, D, coefficients) of a core + body + appendages.
#[divan::bench(args = SPACECRAFT_SIZES, sample_count = 10)]
fn assembly(bencher: Bencher, size: &str) {
    let (body, apps) = size
        .trim_start_matches("body")
        .split_once('+')
        .expect("body+appendages");
    let (bn, bk) = parse(body);
    let (na, rest) = apps.split_once('x').expect("appendages");
    let (an, ak) = parse(rest);
    let size = SpacecraftSize {
        body_nodes: bn,
        body_modes: bk,
        n_appendages: na.parse().expect("appendage count"),
        appendage_nodes: an,
        appendage_modes: ak,
    };
    let sc = synthetic_spacecraft(size, 42);
    bencher
        .counter(ItemsCount::new(size.node_modes()))
        .bench(|| assemble(black_box(&sc)));
}

fn parse(size: &str) -> (usize, usize) {
    let (n, k) = size.split_once('x').expect("NxK");
    (n.parse().expect("nodes"), k.parse().expect("modes"))
}
