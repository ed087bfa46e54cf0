//! The README's DASFA 2.0 slew (examples/dasfa2: model.toml + slew.toml,
//! 120 s) per integrator, in one run on one machine: steps, rejected steps,
//! right-hand sides, CPU time of the whole run (logging included), and the
//! errors against a dopri5 rtol 1e-10 reference (final attitude, deg; peak
//! node acceleration `acc@array_py:106` and hinge drive torque, of their
//! peak); the right-hand side's cost alone; the PD sampled at 20 Hz and one
//! orbit (5400 s) with rosw and expo.
//!
//! Usage: `cargo run --release -p dasfa-benches --bin slew_bench [-- --no-orbit | --rhs-only [--calls N] | --rosw-only | --expo-one RTOL | --expo-only | --modes]`
//! (`--rhs-only`: the right-hand side's cost alone; `--rosw-only`: one rosw
//! rtol 1e-6 run, e.g. under `perf record`; `--expo-one RTOL`: one expo
//! run; `--expo-only`: the reference and the expo rows, the sampled PD and
//! the orbit with expo only)
//!
//! CPU time is this thread's (`/proc/thread-self/schedstat`), so figures on
//! a shared machine are not diluted by other processes.
#![allow(non_snake_case)]

use std::path::Path;

use dasfa_benches::{cpu_time, run};
use dasfa_core::assembly::Assembler;
use dasfa_core::sim::{load_scenario, Integrator, OdeSystem, Rhs, Sample, Simulation};
use nalgebra::{Quaternion, UnitQuaternion};

fn q(s: &Sample) -> UnitQuaternion<f64> {
    let x = s.quaternion;
    UnitQuaternion::from_quaternion(Quaternion::new(x[0], x[1], x[2], x[3]))
}

/// (final attitude error deg, peak node acceleration error of peak, drive torque error of peak)
fn errors(a: &[Sample], r: &[Sample]) -> (f64, f64, f64) {
    let att = q(a.last().unwrap())
        .angle_to(&q(r.last().unwrap()))
        .to_degrees();
    let peak = |v: &[Sample], f: &dyn Fn(&Sample) -> f64| v.iter().map(f).fold(0.0f64, f64::max);
    let acc = |s: &Sample| {
        let n = s.nodes[2].1;
        (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
    };
    let tau = |s: &Sample| s.hinges[0].3.abs();
    let pa = peak(r, &acc);
    let pt = peak(r, &tau);
    let ea = (peak(a, &acc) - pa).abs() / pa;
    let et = a
        .iter()
        .zip(r)
        .map(|(x, y)| (x.hinges[0].3 - y.hinges[0].3).abs())
        .fold(0.0f64, f64::max)
        / pt;
    (att, ea, et)
}

fn main() {
    if std::env::args().any(|a| a == "--modes") {
        modes_scaling();
        return;
    }
    let orbit = !std::env::args().any(|a| a == "--no-orbit");
    let rhs_only = std::env::args().any(|a| a == "--rhs-only");
    // calls per timing of `--rhs-only` (`--calls N`: fewer under valgrind)
    let calls = std::env::args()
        .skip_while(|a| a != "--calls")
        .nth(1)
        .and_then(|r| r.parse::<usize>().ok())
        .unwrap_or(1_000_000);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/dasfa2");
    let doc = dasfa_core::model::load_model(&root.join("model.toml")).expect("model");
    let scen = load_scenario(&root.join("slew.toml")).expect("scenario");
    let asm = Assembler::new(&doc.spacecraft).expect("assembler");
    let with = |m: Integrator| {
        let mut s = scen.clone();
        s.method = m;
        s
    };
    let dop = |rtol: f64| Integrator::Dopri5 {
        rtol,
        atol: rtol * 1e-2,
        initial_step: 0.0,
        max_step: 0.0,
    };
    let ros = |rtol: f64| Integrator::Rosw {
        rtol,
        atol: rtol * 1e-2,
        initial_step: 0.0,
        max_step: 0.0,
    };
    let expo = |rtol: f64| Integrator::Expo {
        rtol,
        atol: rtol * 1e-2,
        initial_step: 0.0,
        max_step: 0.0,
    };
    let expo_only = std::env::args().any(|a| a == "--expo-only");
    if let Some(r) = std::env::args()
        .skip_while(|a| a != "--expo-one")
        .nth(1)
        .and_then(|r| r.parse::<f64>().ok())
    {
        // one expo run at rtol r (e.g. under `perf record`)
        let (_, st, c) = run(&asm, &with(expo(r)));
        println!(
            "expo rtol {r:e}: {} steps ({} rejected), {} RHS, {} modal bases, {c:.3} s CPU",
            st.steps, st.rejected, st.rhs_evaluations, st.factorizations
        );
        return;
    }
    // right-hand side alone, at the initial state
    {
        let sim = Simulation::new(&asm, &scen).expect("simulation");
        let y0 = sim.initial_state().to_vec();
        let mut y1 = y0.clone();
        for (k, v) in y1.iter_mut().enumerate().skip(7) {
            *v += 1e-4 * (1.0 + (k % 5) as f64);
        }
        let n = if rhs_only { calls } else { 20_000 };
        let us = time_rhs(&sim, &y0, &y1, n);
        println!(
            "DASFA 2.0 right-hand side: {us:.2} us per evaluation ({} DOFs, small system {})",
            sim.dynamics.n(),
            sim.dynamics.small_size()
        );
    }
    if std::env::args().any(|a| a == "--rosw-only") {
        // one rosw rtol 1e-6 run (e.g. under `perf record`)
        let (_, st, c) = run(&asm, &with(ros(1e-6)));
        println!(
            "rosw rtol 1e-6: {} steps ({} rejected), {} RHS, {} factorisations, {c:.3} s CPU",
            st.steps, st.rejected, st.rhs_evaluations, st.factorizations
        );
        return;
    }
    if rhs_only {
        // the kernel alone (Dynamics::accelerations), the driven hinge
        // turning between calls as in the integration
        let sim = Simulation::new(&asm, &scen).expect("simulation");
        let m = calls;
        let us = time_accelerations(&sim.dynamics, 0.5, &[0], m);
        println!("of which Dynamics::accelerations: {us:.2} us per evaluation");
        // rosw's linear solve with (M + g D + g^2 K) at a 2 ms step, and
        // its preparation (factor and inverse) as at a step-size change
        let mut rhs = Rhs::new(&sim);
        let y0 = sim.initial_state().to_vec();
        let g = 0.435_866_521_508_459 * 2e-3;
        rhs.prepare_implicit(0.0, &y0, g).expect("prepare");
        let mut r: Vec<f64> = (0..y0.len()).map(|k| 1e-3 * (k % 11) as f64).collect();
        let r0 = r.clone();
        let c0 = cpu_time();
        for _ in 0..m {
            r.copy_from_slice(&r0);
            rhs.solve_implicit(&mut r).expect("solve");
        }
        let us = (cpu_time() - c0) / m as f64 * 1e6;
        let p = 20_000;
        let c0 = cpu_time();
        for i in 0..p {
            rhs.prepare_implicit(0.0, &y0, g * (1.0 + 1e-6 * (1 + i % 2) as f64))
                .expect("prepare");
        }
        let up = (cpu_time() - c0) / p as f64 * 1e6;
        println!(
            "rosw linear solve: {us:.2} us per stage; preparation at a new step size: {up:.1} us"
        );
        return;
    }
    let (r, rs, rc) = run(&asm, &with(dop(1e-10)));
    println!("| method | steps (rejected) | RHS | factorisations | CPU s | final attitude error, deg | peak node acc error | drive torque error |");
    println!("|---|---|---|---|---|---|---|---|");
    println!(
        "| dopri5 rtol 1e-10 (reference) | {} ({}) | {} | 0 | {rc:.3} | - | - | - |",
        rs.steps, rs.rejected, rs.rhs_evaluations
    );
    let mut cases = vec![
        ("dopri5 rtol 1e-7", dop(1e-7)),
        ("rk4 step 2 ms", Integrator::Rk4 { step: 0.002 }),
        ("rosw rtol 1e-7 (slew.toml)", ros(1e-7)),
        ("rosw rtol 1e-5", ros(1e-5)),
        ("rosw rtol 1e-6", ros(1e-6)),
        ("rosw rtol 1e-8", ros(1e-8)),
    ];
    if expo_only {
        cases.clear();
    }
    cases.extend([
        ("expo rtol 1e-4", expo(1e-4)),
        ("expo rtol 1e-5", expo(1e-5)),
        ("expo rtol 1e-6", expo(1e-6)),
        ("expo rtol 5e-7", expo(5e-7)),
        ("expo rtol 3e-7", expo(3e-7)),
        ("expo rtol 2e-7", expo(2e-7)),
        ("expo rtol 1e-7", expo(1e-7)),
        ("expo rtol 1e-8", expo(1e-8)),
    ]);
    for (name, m) in cases {
        let (a, st, c) = run(&asm, &with(m));
        let (ea, en, et) = errors(&a, &r);
        println!(
            "| {name} | {} ({}) | {} | {} | {c:.3} | {ea:.2e} | {en:.2e} | {et:.2e} |",
            st.steps, st.rejected, st.rhs_evaluations, st.factorizations
        );
    }
    let expo_rtol = 2e-7;
    let mut loops = vec![("rosw rtol 1e-6", ros(1e-6))];
    if expo_only {
        loops.clear();
    }
    loops.push(("expo rtol 2e-7", expo(expo_rtol)));
    for (name, m) in &loops {
        // the scenario's PD sampled at 20 Hz (a controller held between
        // samples, as a Python controller is called): steps end on samples
        let mut s = with(*m);
        s.control_interval = Some(0.05);
        s.log_interval = 0.1;
        let (_, st, c) = run(&asm, &s);
        println!(
            "sampled PD at 20 Hz (2400 samples), {name}: {} steps ({} rejected), {} RHS, {} factorisations, {c:.3} s CPU",
            st.steps, st.rejected, st.rhs_evaluations, st.factorizations
        );
    }
    for (name, m) in loops.iter().filter(|_| orbit) {
        let mut s = with(*m);
        s.duration = 5400.0;
        s.log_interval = 1.0;
        let (_, st, c) = run(&asm, &s);
        println!(
            "orbit (5400 s, drive turning, log every 1 s), {name}: {} steps ({} rejected), {} RHS, {} factorisations, {c:.3} s CPU",
            st.steps, st.rejected, st.rhs_evaluations, st.factorizations
        );
    }
}

/// `--modes`: the kernel's cost against the number of modes per component,
/// with appendages on the flexible body (the DASFA 2.0 configuration): a
/// synthetic spacecraft (benches/src/lib.rs) with a body and two
/// appendages of `k` modes each, hung on body grids by free hinges that
/// both turn between calls; us per call and per mode.
fn modes_scaling() {
    use dasfa_benches::{synthetic_spacecraft, SpacecraftSize};
    use dasfa_core::sim::{Dynamics, Equations};
    println!("| modes per component | DOFs | Dynamics::accelerations, us | us per mode |");
    println!("|---|---|---|---|");
    for k in [20usize, 50, 100, 200, 500] {
        let size = SpacecraftSize {
            body_nodes: 600,
            body_modes: k,
            n_appendages: 2,
            appendage_nodes: 600,
            appendage_modes: k,
        };
        let sc = synthetic_spacecraft(size, 7);
        let asm = Assembler::new(&sc).expect("assembler");
        let model = asm.assemble().expect("assembly");
        let dy = Dynamics::new(&asm, &model, Equations::Full).expect("dynamics");
        let n = dy.n();
        let turning: Vec<usize> = (0..dy.angles(|_| 0.0).len()).collect();
        let us = time_accelerations(&dy, 0.3, &turning, (20_000_000 / (3 * k)).max(10_000));
        println!("| {k} | {n} | {us:.2} | {:.4} |", us / (3 * k) as f64);
    }
}

/// `Rhs::rhs` alone, us per call over `calls` calls at `t = 1 + 1e-3 k`,
/// alternating between the states `y0` and `y1` (a function of its own, so
/// that `valgrind --tool=callgrind --toggle-collect='*time_rhs*'` counts
/// these calls alone).
#[inline(never)]
fn time_rhs(sim: &Simulation, y0: &[f64], y1: &[f64], calls: usize) -> f64 {
    let mut rhs = Rhs::new(sim);
    let mut dy = vec![0.0; y0.len()];
    let c0 = cpu_time();
    for i in 0..calls {
        rhs.rhs(
            1.0 + 1e-3 * i as f64,
            if i % 2 == 0 { y0 } else { y1 },
            &mut dy,
        )
        .expect("rhs");
    }
    (cpu_time() - c0) / calls as f64 * 1e6
}

/// `Dynamics::accelerations` alone, us per call over `calls` calls: every
/// hinge angle at `theta0` rad, those of the appendages in `turning`
/// changed a little between calls (as a driven hinge turns during an
/// integration, so that their blocks are evaluated each time).
fn time_accelerations(
    dy: &dasfa_core::sim::Dynamics,
    theta0: f64,
    turning: &[usize],
    calls: usize,
) -> f64 {
    let n = dy.n();
    let mut work = dy.workspace();
    let mut theta = dy.angles(|_| theta0);
    let nu: Vec<f64> = (0..n).map(|k| 1e-3 * (1.0 + (k % 7) as f64)).collect();
    let f0: Vec<f64> = (0..n).map(|k| 1e-2 * (1.0 + (k % 3) as f64)).collect();
    let mut f = f0.clone();
    let mut nudot = vec![0.0; n];
    let c0 = cpu_time();
    for i in 0..calls {
        for &a in turning {
            theta[a] = theta0 + 1e-9 * i as f64;
        }
        f.copy_from_slice(&f0);
        dy.accelerations(&theta, &nu, &mut f, &[], &mut work, &mut nudot)
            .expect("accelerations");
    }
    (cpu_time() - c0) / calls as f64 * 1e6
}
