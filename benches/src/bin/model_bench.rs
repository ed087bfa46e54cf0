//! The cost of building a model from an in-memory spec (what Python's
//! `Model.from_dict` does with `ModalData` objects) against `Assembler::new`
//! + `assemble` alone, on the DASFA 2.0 example.
//!
//! Usage: model_bench [REPEATS] (default 20); run from the repository root:
//!
//!     cargo run --release -p dasfa-benches --bin model_bench
//!
//! Prints the median wall time of each and their ratio, then the medians of
//! the spec path's four stages. The spec path is
//! model.toml's table with every `modal` key given as in-memory data
//! (`ModalInput::Memory`), deserialised into `ModelSpec`, validated into a
//! `Spacecraft`, then `Study::new` (invariants) and the assembly at the
//! model's angles: no file is read or written inside the timed part.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use dasfa_core::assembly::Assembler;
use dasfa_core::io::{read_modal, ModalSource};
use dasfa_core::modal::ModalData;
use dasfa_core::model::{
    load_model, spec_from_fn, ModalInput, ModelDocument, ModelSpec, SpecOrigin,
};
use dasfa_core::workflow::{Stage, Study};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let repeats: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let dir = Path::new("examples/dasfa2");
    let text = std::fs::read_to_string(dir.join("model.toml")).expect("examples/dasfa2/model.toml");
    let mut table: toml::Table = toml::from_str(&text).expect("model.toml");
    // The components' modal data, read once (as a Python user holds ModalData objects).
    let mut memory: Vec<(Option<usize>, Arc<ModalData>)> = Vec::new();
    let mut take = |t: &mut toml::Table, at: Option<usize>| {
        if let Some(toml::Value::String(p)) = t.remove("modal") {
            let src = ModalSource {
                path: dir.join(p),
                ..Default::default()
            };
            memory.push((at, Arc::new(read_modal(&src).expect("modal file"))));
        }
    };
    if let Some(toml::Value::Table(b)) = table.get_mut("body") {
        take(b, None);
    }
    if let Some(toml::Value::Array(apps)) = table.get_mut("appendage") {
        for (i, a) in apps.iter_mut().enumerate() {
            if let toml::Value::Table(a) = a {
                take(a, Some(i));
            }
        }
    }
    let sc = load_model(&dir.join("model.toml"))
        .expect("model")
        .spacecraft;

    // The spec path, timed by stage: [spec_from, from_spec, Study::new, at_angles].
    let spec_path = |memory: &[(Option<usize>, Arc<ModalData>)]| -> ([f64; 4], usize) {
        let tt = Instant::now();
        let mut spec: ModelSpec = spec_from_fn(|| toml::Value::Table(table.clone())).expect("spec");
        let d_spec = tt.elapsed().as_secs_f64();
        for (at, d) in memory {
            let slot = match at {
                None => &mut spec.body.as_mut().expect("body").modal,
                Some(i) => &mut spec.appendage[*i].modal,
            };
            *slot = Some(ModalInput::Memory(d.clone()));
        }
        let tt = Instant::now();
        let doc = ModelDocument::from_spec(&spec, dir, SpecOrigin::Memory).expect("valid");
        let d_doc = tt.elapsed().as_secs_f64();
        let tt = Instant::now();
        let study = Study::new(doc).expect("study");
        let d_study = tt.elapsed().as_secs_f64();
        let tt = Instant::now();
        let m = study
            .at_angles(&study.angles(Stage::Build, &[]).expect("angles"))
            .expect("assembly");
        let d_asm = tt.elapsed().as_secs_f64();
        ([d_spec, d_doc, d_study, d_asm], m.layout.n)
    };

    let mut cold: Vec<[f64; 4]> = Vec::new();
    let mut warm: Vec<[f64; 4]> = Vec::new();
    let mut t_asm = Vec::new();
    let mut n = 0;
    for _ in 0..repeats {
        // first build from new ModalData objects (copies made untimed)
        let fresh: Vec<(Option<usize>, Arc<ModalData>)> = memory
            .iter()
            .map(|(at, d)| (*at, Arc::new((**d).clone())))
            .collect();
        let (t, k) = spec_path(&fresh);
        cold.push(t);
        n = k;
        drop(fresh);
        // a later build from the same objects (model/memo.rs remembers
        // their mode selections)
        let (t, k) = spec_path(&memory);
        warm.push(t);
        assert_eq!(k, n);

        let t0 = Instant::now();
        let asm = Assembler::new(&sc).expect("assembler");
        let m = asm.assemble().expect("assembly");
        t_asm.push(t0.elapsed().as_secs_f64());
        assert_eq!(m.layout.n, n);
    }
    let total = |v: &[[f64; 4]]| median(v.iter().map(|x| x.iter().sum()).collect());
    let (a, w, b) = (total(&cold), total(&warm), median(t_asm));
    println!("model_bench: DASFA 2.0 example ({n} DOFs), median of {repeats}");
    println!(
        "  Assembler::new + assemble                      : {:9.3} ms",
        1e3 * b
    );
    println!(
        "  in-memory spec -> Study + assemble, first build : {:9.3} ms  ratio {:.3}",
        1e3 * a,
        a / b
    );
    println!(
        "  the same, ModalData objects built from before   : {:9.3} ms  ratio {:.3}",
        1e3 * w,
        w / b
    );
    // where the spec path's time goes (medians of each stage)
    let names = [
        "spec_from (table -> ModelSpec)",
        "ModelDocument::from_spec",
        "Study::new (Assembler::new)",
        "at_angles (assemble)",
    ];
    println!("    stage (first build / later builds)");
    for (k, name) in names.iter().enumerate() {
        let c: Vec<f64> = cold.iter().map(|x| x[k]).collect();
        let w: Vec<f64> = warm.iter().map(|x| x[k]).collect();
        println!(
            "    {name:<34}: {:9.4} / {:9.4} ms",
            1e3 * median(c),
            1e3 * median(w)
        );
    }
}
