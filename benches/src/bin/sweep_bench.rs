//! The sweep engine's cost (issue 15, docs/scale.md), on the DASFA 2.0
//! example (examples/dasfa2), in one run on one machine:
//!
//! - `mc [N]` (default 10 000): Monte Carlo cases of `sweep.toml`'s
//!   perturbations at the model's angles, each case building the system
//!   model, its free-free modes (and their kinetic-energy shares) and one
//!   linear model, written as Parquet: cases/s with `--jobs 1` and `2`,
//!   against two plain loops doing the same computation without the sweep
//!   (no perturbation, no table): on the loaded model (`at_angles + modes +
//!   linearize`) and rebuilding the model from model.toml each time (what a
//!   user's loop over `dasfa build` or `dasfa.build` does). The per-case
//!   overhead is the sweep's time per case over the first loop's.
//! - `slews [N]` (default 1 000): closed-loop cases of `slews.toml` (the
//!   README slew, 120 s, rosw, on perturbed models; metrics only, no log;
//!   chunks of 16) on 2 jobs: cases/s, CPU s per case, and the peak resident memory
//!   (VmHWM) at the end, to compare across N (run under
//!   `/usr/bin/time -v` for the kernel's figure).
//!
//! Usage: `cargo run --release -p dasfa-benches --bin sweep_bench -- mc 10000`
//! (and `-- slews 1000`). Output directories are temporary and removed.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use dasfa_core::sweep::{Plan, SweepSpec};
use dasfa_core::workflow::Study;

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/dasfa2")
}

/// This process's user + system CPU time, s (`/proc/self/stat`, 100 Hz ticks).
fn cpu_s() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = s.rsplit_once(')').map_or("", |x| x.1);
    let f: Vec<&str> = after.split_whitespace().collect();
    let tick = |i: usize| {
        f.get(i)
            .and_then(|x| x.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    // fields 14 and 15 of stat(5); index 0 here is field 3
    (tick(11) + tick(12)) / 100.0
}

/// Peak resident set size so far, MiB (`VmHWM`).
fn peak_rss_mib() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn run_plan(plan: &Plan, jobs: usize) -> (f64, f64, u64) {
    let dir = tempfile_dir();
    let (w0, c0) = (Instant::now(), cpu_s());
    let s = plan
        .run(&dir, jobs, true, &|_| {}, &AtomicBool::new(false))
        .expect("sweep");
    let (wall, cpu) = (w0.elapsed().as_secs_f64(), cpu_s() - c0);
    std::fs::remove_dir_all(&dir).ok();
    (wall, cpu, s.failed)
}

fn tempfile_dir() -> PathBuf {
    let base = std::env::temp_dir().join(format!("dasfa-sweep-bench-{}", std::process::id()));
    std::fs::create_dir_all(&base).expect("temp dir");
    base
}

fn mc(n: u64) {
    let model = examples().join("model.toml");
    let (t0, study) = {
        let t = Instant::now();
        let s = Study::load(&model).expect("model");
        (t.elapsed().as_secs_f64(), s)
    };
    let (mut spec, source) = SweepSpec::load(&examples().join("sweep.toml")).expect("sweep.toml");
    spec.angles.clear();
    spec.cases = Some(n);
    spec.chunk = None;
    let plan = Plan::new(&study, spec.clone(), &source).expect("plan");
    let opts = {
        let mut o = study.linear_config().expect("linear").options;
        // the sweep's `linear` channels, as the plan applies them
        let t = spec.linear.clone().unwrap_or_default();
        for (k, v) in &t {
            dasfa_core::linear::apply_channel_key(&mut o, k, v, &|key, msg| {
                dasfa_core::Error::spec(key, msg)
            })
            .expect("channels");
        }
        o
    };
    let angles = study.spacecraft().default_angles();
    // the plain loops, one thread
    let n_loop = n.min(2000);
    let (w0, c0) = (Instant::now(), cpu_s());
    for _ in 0..n_loop {
        let m = study.at_angles(&angles).expect("model");
        let modes = study.modes(&m).expect("modes");
        let lin = study.linearize(&angles, &opts, Some(&m)).expect("linear");
        std::hint::black_box((modes, lin));
    }
    let (direct_w, direct_c) = (w0.elapsed().as_secs_f64(), cpu_s() - c0);
    let n_reload = n.min(500);
    let w0 = Instant::now();
    for _ in 0..n_reload {
        let s = Study::load(&model).expect("model");
        let m = s.at_angles(&angles).expect("model");
        let modes = s.modes(&m).expect("modes");
        let lin = s.linearize(&angles, &opts, Some(&m)).expect("linear");
        std::hint::black_box((modes, lin));
    }
    let reload_w = w0.elapsed().as_secs_f64();
    // the sweep on 1 job, the loop's case count
    let mut one = spec.clone();
    one.cases = Some(n_loop);
    let p1 = Plan::new(&study, one, &source).expect("plan");
    let (w1, c1, f1) = run_plan(&p1, 1);
    // the same cases in memory (Plan::run_case: copy, perturb, compute,
    // collect the arrays), no table written
    let (w0, c0) = (Instant::now(), cpu_s());
    for k in 0..n_loop {
        std::hint::black_box(p1.run_case(k).expect("case"));
    }
    let (mem_w, mem_c) = (w0.elapsed().as_secs_f64(), cpu_s() - c0);
    // the same, storing the scalars and the modal arrays only (`arrays =
    // ["frequencies_hz", "participation"]`: no linear.A .. D, 4 900 + 140
    // values per case less)
    let mut small = spec.clone();
    small.cases = Some(n_loop);
    small.arrays = Some(vec!["frequencies_hz".into(), "participation".into()]);
    let ps = Plan::new(&study, small, &source).expect("plan");
    let (ws, cs, _) = run_plan(&ps, 1);
    let (w2, c2, f2) = run_plan(&plan, 2);
    let per = |w: f64, k: u64| 1e3 * w / k as f64;
    println!(
        "DASFA 2.0 example, Monte Carlo of sweep.toml's 6 perturbations at the model's angles"
    );
    println!(
        "outputs modes (+ kinetic-energy shares) and linear ({} in, {} out)",
        opts.inputs.len(),
        opts.outputs.len()
    );
    println!("Study::load (once): {:.3} ms", 1e3 * t0);
    println!(
        "plain loop on the loaded model, 1 thread, {n_loop} cases: {:.3} ms/case wall, {:.3} ms/case CPU, {:.0} cases/s",
        per(direct_w, n_loop),
        per(direct_c, n_loop),
        n_loop as f64 / direct_w
    );
    println!(
        "plain loop reloading model.toml each case, 1 thread, {n_reload} cases: {:.3} ms/case, {:.0} cases/s",
        per(reload_w, n_reload),
        n_reload as f64 / reload_w
    );
    println!(
        "sweep --jobs 1, {n_loop} cases: {:.3} ms/case wall, {:.3} ms/case CPU, {:.0} cases/s, {f1} failed; overhead over the plain loop {:+.1} % (wall), {:+.1} % (CPU)",
        per(w1, n_loop),
        per(c1, n_loop),
        n_loop as f64 / w1,
        100.0 * (w1 / direct_w - 1.0),
        100.0 * (c1 / direct_c - 1.0)
    );
    println!(
        "the same cases in memory (Plan::run_case, no table), 1 thread: {:.3} ms/case wall, {:.3} ms/case CPU; over the plain loop {:+.1} % (CPU); the tables {:.3} ms/case CPU",
        per(mem_w, n_loop),
        per(mem_c, n_loop),
        100.0 * (mem_c / direct_c - 1.0),
        per(c1 - mem_c, n_loop)
    );
    println!(
        "sweep --jobs 1, {n_loop} cases, arrays = [frequencies_hz, participation]: {:.3} ms/case wall, {:.3} ms/case CPU; overhead over the plain loop {:+.1} % (CPU)",
        per(ws, n_loop),
        per(cs, n_loop),
        100.0 * (cs / direct_c - 1.0)
    );
    println!(
        "sweep --jobs 2, {n} cases: {:.2} s wall, {:.2} s CPU, {:.0} cases/s, {:.3} ms CPU/case, {f2} failed",
        w2,
        c2,
        n as f64 / w2,
        per(c2, n)
    );
    println!("peak RSS {:.1} MiB", peak_rss_mib());
}

fn slews(n: u64) {
    let study = Study::load(&examples().join("model.toml")).expect("model");
    let (mut spec, source) = SweepSpec::load(&examples().join("slews.toml")).expect("slews.toml");
    spec.cases = Some(n);
    // a chunk is the unit of parallel work: 16 slews (a few s) per chunk
    // keep both jobs busy to the end for N = 100 too
    spec.chunk = Some(16);
    let plan = Plan::new(&study, spec, &source).expect("plan");
    let (w, c, failed) = run_plan(&plan, 2);
    println!("DASFA 2.0 README slew (120 s, rosw 1e-7), slews.toml's perturbations, metrics only");
    println!(
        "{n} cases on 2 jobs: {:.2} s wall, {:.2} s CPU, {:.2} cases/s, {:.1} ms CPU/case, {failed} failed, peak RSS {:.1} MiB",
        w,
        c,
        n as f64 / w,
        1e3 * c / n as f64,
        peak_rss_mib()
    );
}

/// `Plan::run` alone on `n` Monte Carlo cases, one job, and the same cases
/// in memory: for a profiler (`perf record ./target/release/sweep_bench plan 4000`).
fn plan_only(n: u64) {
    let study = Study::load(&examples().join("model.toml")).expect("model");
    let (mut spec, source) = SweepSpec::load(&examples().join("sweep.toml")).expect("sweep.toml");
    spec.angles.clear();
    spec.cases = Some(n);
    spec.chunk = None;
    let plan = Plan::new(&study, spec, &source).expect("plan");
    let (w, c, failed) = run_plan(&plan, 1);
    let (w0, c0) = (Instant::now(), cpu_s());
    for k in 0..n {
        std::hint::black_box(plan.run_case(k).expect("case"));
    }
    let (mw, mc) = (w0.elapsed().as_secs_f64(), cpu_s() - c0);
    println!(
        "Plan::run, 1 job, {n} cases: {:.3} ms/case wall, {:.3} ms/case CPU, {failed} failed; in memory {:.3} ms/case wall, {:.3} CPU",
        1e3 * w / n as f64,
        1e3 * c / n as f64,
        1e3 * mw / n as f64,
        1e3 * mc / n as f64
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n = |d: u64| args.get(1).and_then(|x| x.parse().ok()).unwrap_or(d);
    match args.first().map(String::as_str) {
        Some("mc") => mc(n(10_000)),
        Some("slews") => slews(n(1_000)),
        Some("plan") => plan_only(n(4_000)),
        _ => {
            eprintln!("usage: sweep_bench mc [N] | slews [N] | plan [N]");
            std::process::exit(2);
        }
    }
}
