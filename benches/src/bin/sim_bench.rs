//! Simulation throughput at a given number of modes, for benches/sim/compare.py:
//! right-hand-side evaluations per second and Dormand-Prince steps per second
//! on a rigid core with two beam arrays on the core (one on a free hinge),
//! and the model data the Python side needs to run the same equations.
//!
//! Usage: sim_bench MODES DUMP.json [DURATION_S] [RTOL]
//!
//! Rates are given per wall-clock second and per CPU second of the thread.
#![allow(non_snake_case)]

use std::time::Instant;

use dasfa_core::assembly::Assembler;
use dasfa_core::modal::GridId;
use dasfa_core::model::{Appendage, Hinge, HingeKind, ModeSelection, Mount, Reference, Spacecraft};
use dasfa_core::sim::{integrate, Integrator, OdeSystem, Rhs, Scenario, Simulation};
use dasfa_tests::spacecraft::{array_fe, core};
use nalgebra::{Matrix3, Vector3};
use serde_json::json;

fn spacecraft(n_modes: usize) -> Spacecraft {
    let half = [n_modes / 2, n_modes - n_modes / 2];
    let mut apps = Vec::new();
    for (i, &k) in half.iter().enumerate() {
        let n_el = k.div_ceil(6).max(1);
        let mut data =
            array_fe(3.0 - 0.5 * i as f64, n_el, 2.0).clamped_modes(&format!("array{i}"), &[0]);
        data = data.select_modes(&(0..k).collect::<Vec<_>>());
        // low frequencies (0.1 .. ~5 Hz) so both sides integrate the same span cheaply
        data.frequencies_hz = (0..k)
            .map(|m| 0.1 + 0.01 * m as f64 + 0.03 * i as f64)
            .collect();
        apps.push(Appendage {
            name: format!("array{i}"),
            data,
            clamp: GridId(100),
            mount: Mount::Core(Vector3::new(0.0, if i == 0 { 0.8 } else { -0.8 }, 0.3)),
            R_BA0: if i == 0 {
                Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)
            } else {
                Matrix3::new(0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0)
            },
            hinge: Hinge {
                axis: Vector3::x(),
                kind: if i == 0 {
                    HingeKind::Free
                } else {
                    HingeKind::Fixed
                },
                angle: 0.3,
                stiffness: 0.0,
                damping: 0.0,
                rate: 0.0,
            },
            damping: vec![0.002; k],
            selection: ModeSelection::default(),
        });
    }
    Spacecraft {
        name: format!("bench{n_modes}"),
        hinge_rotation: true,
        reference: Reference::Point(Vector3::zeros()),
        core: core(),
        body: None,
        appendages: apps,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: sim_bench MODES DUMP.json [DURATION_S] [RTOL]");
        std::process::exit(2);
    }
    let n_modes: usize = args[1].parse().expect("MODES");
    let duration: f64 = args
        .get(3)
        .map(|s| s.parse().expect("DURATION"))
        .unwrap_or(20.0);
    let rtol: f64 = args
        .get(4)
        .map(|s| s.parse().expect("RTOL"))
        .unwrap_or(1e-8);
    let sc = spacecraft(n_modes);
    let asm = Assembler::new(&sc).expect("assembler");
    let mut scen = Scenario::new(duration);
    scen.method = Integrator::Dopri5 {
        rtol,
        atol: rtol * 1e-2,
        initial_step: 0.0,
        max_step: 0.0,
    };
    scen.log_interval = duration;
    scen.initial.rate = Vector3::new(0.01, -0.02, 0.03);
    scen.initial.hinge_rates.insert("array0".into(), 0.05);
    scen.initial
        .modes
        .insert("array0".into(), vec![0.01; 3.min(n_modes / 2)]);
    scen.initial
        .modes
        .insert("array1".into(), vec![-0.01; 2.min(n_modes - n_modes / 2)]);
    let sim = Simulation::new(&asm, &scen).expect("simulation");
    let y0 = sim.initial_state().to_vec();
    let mut rhs = Rhs::new(&sim);
    // RHS evaluations per second, alternating between two states whose free
    // hinge angles differ (so no angle-dependent term is reused between calls)
    let mut y1 = y0.clone();
    for (k, v) in y1.iter_mut().enumerate().skip(7) {
        *v += 1e-3 * (1.0 + (k % 7) as f64);
    }
    let mut dy = vec![0.0; y0.len()];
    // SIM_BENCH_RHS_ONLY=N: exactly N evaluations, then exit (for `perf stat`)
    if let Some(k) = std::env::var("SIM_BENCH_RHS_ONLY")
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
    {
        for _ in 0..k / 2 {
            rhs.rhs(0.1, &y0, &mut dy).expect("rhs");
            rhs.rhs(0.1, &y1, &mut dy).expect("rhs");
        }
        return;
    }
    let mut count = 0u64;
    let t0 = Instant::now();
    let c0 = cpu_time();
    while t0.elapsed().as_secs_f64() < 1.0 {
        for _ in 0..50 {
            rhs.rhs(0.1, &y0, &mut dy).expect("rhs");
            rhs.rhs(0.1, &y1, &mut dy).expect("rhs");
        }
        count += 100;
    }
    let rhs_per_s = count as f64 / t0.elapsed().as_secs_f64();
    let rhs_per_cpu_s = cpu_time().zip(c0).map(|(a, b)| count as f64 / (a - b));
    let dy0 = {
        let mut d = vec![0.0; y0.len()];
        rhs.rhs(0.1, &y0, &mut d).expect("rhs");
        d
    };
    // whole integrations, repeated for at least 0.5 s
    let mut last = Vec::new();
    let mut st = Default::default();
    let mut runs = 0u64;
    let t1 = Instant::now();
    let c1 = cpu_time();
    while runs == 0 || t1.elapsed().as_secs_f64() < 0.5 {
        st = integrate(
            &mut rhs,
            scen.method,
            &y0,
            0.0,
            duration,
            duration,
            &mut |_t, y| {
                last = y.to_vec();
                Ok(true)
            },
        )
        .expect("integrate");
        runs += 1;
    }
    let st: dasfa_core::sim::Stats = st;
    let wall = t1.elapsed().as_secs_f64() / runs as f64;
    let cpu = cpu_time().zip(c1).map(|(a, b)| (a - b) / runs as f64);
    let model = &sim.dynamics.model;
    let apps: Vec<_> = asm
        .appendages
        .iter()
        .zip(&sc.appendages)
        .zip(&model.placements)
        .map(|((inv, a), p)| {
            json!({
                "m": inv.m, "s": inv.s.as_slice(), "J": dasfa_core::io::json::matrix(&inv.J),
                "L": (0..3).map(|r| inv.L.row(r).iter().cloned().collect::<Vec<_>>()).collect::<Vec<_>>(),
                "H": (0..3).map(|r| inv.H.row(r).iter().cloned().collect::<Vec<_>>()).collect::<Vec<_>>(),
                "R_BA0": (0..3).map(|r| (0..3).map(|c| a.R_BA0[(r, c)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
                "h": a.hinge.axis.as_slice(), "r": p.r.as_slice(), "free": a.hinge.kind == HingeKind::Free,
                "angle0": a.hinge.angle, "zeta": a.damping, "omega": inv.omega,
            })
        })
        .collect();
    let c = &sc.core;
    let dump = json!({
        "n_modes": n_modes,
        "core": {"m": c.mass, "c": (c.center_of_mass - model.reference_point).as_slice(),
                 "I": (0..3).map(|r| (0..3).map(|k| c.inertia[(r, k)]).collect::<Vec<_>>()).collect::<Vec<_>>()},
        "appendages": apps,
        "n": model.layout.n,
        "y0": y0, "dy0": dy0, "duration": duration, "rtol": rtol, "atol": rtol * 1e-2,
        "y_end": last,
        "rust": {"rhs_per_s": rhs_per_s, "steps": st.steps, "rhs_evaluations": st.rhs_evaluations,
                 "wall_s": wall, "steps_per_s": st.steps as f64 / wall,
                 "rhs_per_cpu_s": rhs_per_cpu_s, "steps_per_cpu_s": cpu.map(|c| st.steps as f64 / c), "small_system": sim.dynamics.small_size()},
    });
    std::fs::write(&args[2], serde_json::to_string(&dump).expect("json")).expect("write dump");
    println!(
        "{n_modes} modes: {rhs_per_s:.3e} RHS/s ({:.3e} per CPU second), {} steps in {wall:.3e} s ({:.3e} steps/s, {:.3e} per CPU second)",
        rhs_per_cpu_s.unwrap_or(f64::NAN),
        st.steps,
        st.steps as f64 / wall,
        cpu.map_or(f64::NAN, |c| st.steps as f64 / c)
    );
}

/// CPU time of this thread, s (Linux: `/proc/thread-self/schedstat`), so that
/// figures on a shared machine are not diluted by other processes.
fn cpu_time() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}
