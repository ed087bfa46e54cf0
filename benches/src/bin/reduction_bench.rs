//! Times dasfa's system-level reduction methods on a modal model read from a
//! JSON file (written by `benches/reduction/bench_balred.py`), and prints one
//! JSON line per method: seconds (best of `reps`) and the leading values.
//!
//! Usage: reduction_bench MODEL.json ORDER REPS METHOD[,METHOD...]
#![allow(non_snake_case)]

use std::time::Instant;

use dasfa_core::reduction::{reduce, Cut, Method, ModalSystem, ReductionSpec};
use nalgebra::DMatrix;
use serde_json::Value;

fn mat(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v
        .as_array()
        .expect("matrix rows")
        .iter()
        .map(|r| {
            r.as_array()
                .expect("row")
                .iter()
                .map(|x| x.as_f64().expect("number"))
                .collect()
        })
        .collect();
    let (n, m) = (rows.len(), rows.first().map_or(0, |r| r.len()));
    DMatrix::from_fn(n, m, |i, j| rows[i][j])
}

fn vec(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 5 {
        eprintln!("usage: reduction_bench MODEL.json ORDER REPS METHOD[,METHOD...]");
        std::process::exit(2);
    }
    let text = std::fs::read_to_string(&a[1]).expect("model file");
    let doc: Value = serde_json::from_str(&text).expect("JSON");
    let order: usize = a[2].parse().expect("order");
    let reps: usize = a[3].parse().expect("reps");
    let sys = ModalSystem::from_modes(
        vec(&doc["omega"]),
        vec(&doc["zeta"]),
        mat(&doc["b"]),
        mat(&doc["cq"]),
        mat(&doc["cv"]),
    )
    .expect("modal system");
    for name in a[4].split(',') {
        let method = Method::from_name(name).expect("method name");
        let spec = ReductionSpec {
            method,
            cut: Cut::Order(order),
            cluster_tolerance: None,
            residualize: false,
        };
        let mut best = f64::INFINITY;
        let mut values = Vec::new();
        for _ in 0..reps.max(1) {
            let t = Instant::now();
            let r = reduce(&sys, &spec).expect("reduction");
            best = best.min(t.elapsed().as_secs_f64());
            values = r.values().into_iter().take(order).collect();
        }
        println!(
            "{}",
            serde_json::json!({"method": name, "seconds": best, "values": values})
        );
    }
}
