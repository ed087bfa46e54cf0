//! The README's DASFA 2.0 slew (examples/dasfa2: model.toml + slew.toml) as
//! JSON for `benches/sim/compare_dasfa2.py`, through the public API only:
//! everything a numpy implementation of the same equations needs (the state
//! layout, `K`, `D`, the springs' rest positions, the driven hinge and its
//! profile, the input channels and profiles, the PD controller, the dense
//! mass matrix at five angles of the driven hinge: `M(theta)` is a
//! trigonometric polynomial of degree 2 in that angle), check triples
//! `(t, y, dy)` of dasfa's right-hand side with and without the PD torque at
//! states of a dasfa run, and dasfa's own runs (dopri5, rosw and expo at several
//! tolerances, and a dopri5 rtol 1e-10 reference): steps, right-hand sides,
//! CPU time of the run (logging at the scenario's 0.1 s included), final
//! attitude and the attitude at every log sample.
//!
//! Usage: `dasfa2_dump OUT.json [--duration SECONDS] [--no-runs]`
//!
//! CPU time is this thread's (`/proc/thread-self/schedstat`).
#![allow(non_snake_case)]

use std::path::Path;

use dasfa_benches::run;
use dasfa_core::assembly::Assembler;
use dasfa_core::linear::{input_channels, InputSpec};
use dasfa_core::model::HingeKind;
use dasfa_core::sim::{
    load_scenario, Equations, HingeProfile, InputProfile, Integrator, OdeSystem, Profile, Rhs,
    Sample, Simulation,
};
use serde_json::{json, Value};

fn profile_json(p: &Profile) -> Value {
    match p {
        Profile::Constant(v) => json!({"kind": "constant", "value": v}),
        Profile::Step { value, start } => json!({"kind": "step", "value": value, "start": start}),
        Profile::Pulse {
            value,
            start,
            duration,
        } => json!({"kind": "pulse", "value": value, "start": start, "duration": duration}),
        other => panic!("input profile {other:?}: not supported by compare_dasfa2.py"),
    }
}

/// The full state `y` from a logged sample (the inverse of the sample's
/// fields: position, quaternion, velocity, rate, hinge angles and rates,
/// modal coordinates and rates per component).
fn state_of(sim: &Simulation, asm: &Assembler, s: &Sample) -> Vec<f64> {
    let lay = &sim.dynamics.model.layout;
    let n = lay.n;
    let nu0 = n + 1;
    let mut y = vec![0.0; 2 * n + 1];
    y[0..3].copy_from_slice(&s.position);
    y[3..7].copy_from_slice(&s.quaternion);
    y[nu0..nu0 + 3].copy_from_slice(&s.velocity);
    y[nu0 + 3..nu0 + 6].copy_from_slice(&s.omega);
    for (i, h) in s.hinges.iter().enumerate() {
        if let Some(j) = lay.hinge[i] {
            y[j + 1] = h.1;
            y[nu0 + j] = h.2;
        }
    }
    let sc = &asm.spacecraft;
    for (name, eta, etadot) in &s.modes {
        let r = match &sc.body {
            Some(b) if &b.name == name => lay.body.clone(),
            _ => lay.appendages[sc.appendage_index(name).expect("component")].clone(),
        };
        for (k, j) in r.enumerate() {
            y[j + 1] = eta[k];
            y[nu0 + j] = etadot[k];
        }
    }
    y
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let out_path = args
        .get(1)
        .filter(|a| !a.starts_with("--"))
        .expect("usage: dasfa2_dump OUT.json [--duration SECONDS] [--no-runs]")
        .clone();
    let duration: Option<f64> = args
        .iter()
        .position(|a| a == "--duration")
        .map(|i| args[i + 1].parse().expect("--duration SECONDS"));
    let runs = !args.iter().any(|a| a == "--no-runs");

    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/dasfa2");
    let doc = dasfa_core::model::load_model(&root.join("model.toml")).expect("model");
    let mut scen = load_scenario(&root.join("slew.toml")).expect("scenario");
    if let Some(d) = duration {
        scen.duration = d;
    }
    assert_eq!(scen.equations, Equations::Full, "full-form equations only");
    assert!(
        scen.hinges.is_empty(),
        "driven hinges at their model rate only"
    );
    let asm = Assembler::new(&doc.spacecraft).expect("assembler");
    let sc = &asm.spacecraft;
    let sim = Simulation::new(&asm, &scen).expect("simulation");
    let dy = &sim.dynamics;
    let lay = &dy.model.layout;
    let n = dy.n();
    let nu0 = n + 1;

    // hinge DOFs: exactly one, driven at a constant rate
    let dofs: Vec<(usize, usize)> = lay
        .hinge
        .iter()
        .enumerate()
        .filter_map(|(i, h)| h.map(|j| (i, j)))
        .collect();
    assert_eq!(dofs.len(), 1, "one hinge DOF (the driven array) expected");
    let (ia, jd) = dofs[0];
    let app = &sc.appendages[ia];
    assert_eq!(app.hinge.kind, HingeKind::Driven, "the hinge DOF is driven");
    let y0 = sim.initial_state().to_vec();
    // Simulation::new: a driven hinge without a scenario profile turns at
    // the model rate from its initial angle
    let profile = HingeProfile::Rate {
        theta0: y0[jd + 1],
        rate: app.hinge.rate,
    };
    let (th0, rate0, _) = profile.at(0.0);
    assert_eq!((th0, rate0), (y0[jd + 1], y0[nu0 + jd]));

    // springs' rest positions: hinge DOFs at the model angle, modes at 0
    let mut pos0 = vec![0.0; n];
    pos0[jd] = app.hinge.angle;

    // M at five equispaced angles of the driven hinge
    let angles: Vec<f64> = (0..5)
        .map(|k| 2.0 * std::f64::consts::PI * k as f64 / 5.0)
        .collect();
    let mats: Vec<Vec<Vec<f64>>> = angles
        .iter()
        .map(|&th| {
            let M = dy.mass_matrix(&dy.angles(|_| th));
            (0..n)
                .map(|r| (0..n).map(|c| M[(r, c)]).collect())
                .collect()
        })
        .collect();
    // and at one more angle, to check the recovered polynomial
    let check_angle = 0.3;
    let Mc = dy.mass_matrix(&dy.angles(|_| check_angle));
    let M_check: Vec<Vec<f64>> = (0..n)
        .map(|r| (0..n).map(|c| Mc[(r, c)]).collect())
        .collect();

    // inputs: channel columns and profiles
    let inputs: Vec<Value> = scen
        .inputs
        .iter()
        .map(|ip| {
            let spec = InputSpec::parse(&ip.channel).expect("input channel");
            let ch = input_channels(sc, &dy.model, std::slice::from_ref(&spec)).expect("channel");
            assert_eq!(ch.len(), 1, "one channel per input");
            assert!(ch[0].node.is_none(), "inputs at nodes are not supported");
            json!({
                "channel": ip.channel,
                "column": ch[0].column.as_slice(),
                "profile": profile_json(&ip.profile),
            })
        })
        .collect();
    let pd = scen
        .controller
        .clone()
        .expect("the scenario's PD controller");
    let tq = pd.target.quaternion();
    let controller = json!({
        "kp": pd.kp.as_slice(),
        "kd": pd.kd.as_slice(),
        "torque_limit": pd.torque_limit,
        "target": [tq.w, tq.i, tq.j, tq.k],
        "slew": pd.slew.as_ref().map(|s| json!({
            "axis": s.axis.as_slice(), "angle": s.angle, "start": s.start, "duration": s.duration
        })),
    });
    // PD torque columns (the controller's actuators torque_x, _y, _z)
    let torque_columns: Vec<Vec<f64>> = ["torque_x", "torque_y", "torque_z"]
        .iter()
        .map(|c| {
            let spec = InputSpec::parse(c).expect("torque channel");
            input_channels(sc, &dy.model, std::slice::from_ref(&spec)).expect("channel")[0]
                .column
                .as_slice()
                .to_vec()
        })
        .collect();

    // check triples at states of a dasfa run (dopri5 rtol 1e-8)
    let method = |rtol: f64, ros: bool| {
        if ros {
            Integrator::Rosw {
                rtol,
                atol: rtol * 1e-2,
                initial_step: 0.0,
                max_step: 0.0,
            }
        } else {
            Integrator::Dopri5 {
                rtol,
                atol: rtol * 1e-2,
                initial_step: 0.0,
                max_step: 0.0,
            }
        }
    };
    let expo = |rtol: f64| Integrator::Expo {
        rtol,
        atol: rtol * 1e-2,
        initial_step: 0.0,
        max_step: 0.0,
    };
    let with = |m: Integrator| {
        let mut s = scen.clone();
        s.method = m;
        s
    };
    let (samples, _, _) = run(&asm, &with(method(1e-8, false)));
    let ns = samples.len();
    let picks = [0.0, 0.0275, 0.17, 0.39, 0.555, 0.675, 0.8, 0.995];
    let mut checks = Vec::new();
    for f in picks {
        let s = &samples[((f * (ns - 1) as f64).round() as usize).min(ns - 1)];
        let t = s.t;
        let mut y = state_of(&sim, &asm, s);
        // off the logged state a little, so that the modes are not at rest
        for (k, v) in y.iter_mut().enumerate().skip(nu0 + 6) {
            *v += 1e-5 * (1.0 + (k % 5) as f64);
        }
        let mut open = vec![0.0; y.len()];
        Rhs::new(&sim).rhs(t, &y, &mut open).expect("rhs");
        let tau = pd.torque(
            t,
            [y[3], y[4], y[5], y[6]],
            &nalgebra::Vector3::new(y[nu0 + 3], y[nu0 + 4], y[nu0 + 5]),
        );
        // dasfa's closed-loop right-hand side at (t, y): the same scenario
        // without the controller, its torque added as constant inputs
        let mut s2 = scen.clone();
        s2.controller = None;
        for (a, c) in ["torque_x", "torque_y", "torque_z"].iter().enumerate() {
            s2.inputs.push(InputProfile {
                channel: c.to_string(),
                profile: Profile::Constant(tau[a]),
            });
        }
        let sim2 = Simulation::new(&asm, &s2).expect("simulation");
        let mut closed = vec![0.0; y.len()];
        Rhs::new(&sim2).rhs(t, &y, &mut closed).expect("rhs");
        checks.push(json!({
            "t": t, "y": y, "dy_open": open, "tau": tau.as_slice(), "dy": closed,
            "control_torque_logged": s.control_torque,
        }));
    }

    // dasfa's runs
    let mut run_list = Vec::new();
    if runs {
        let cases: Vec<(&str, Integrator)> = vec![
            ("dopri5 rtol 1e-10 (reference)", method(1e-10, false)),
            ("dopri5 rtol 1e-6", method(1e-6, false)),
            ("dopri5 rtol 1e-8", method(1e-8, false)),
            ("rosw rtol 1e-5", method(1e-5, true)),
            ("rosw rtol 1e-6", method(1e-6, true)),
            ("rosw rtol 1e-7", method(1e-7, true)),
            ("rosw rtol 1e-8", method(1e-8, true)),
            ("expo rtol 2e-7", expo(2e-7)),
            ("expo rtol 1e-8", expo(1e-8)),
        ];
        for (name, m) in cases {
            let (a, st, c) = run(&asm, &with(m));
            let (rtol, atol) = match m {
                Integrator::Dopri5 { rtol, atol, .. }
                | Integrator::Rosw { rtol, atol, .. }
                | Integrator::Expo { rtol, atol, .. } => (rtol, atol),
                _ => (f64::NAN, f64::NAN),
            };
            eprintln!(
                "{name}: {} steps ({} rejected), {} RHS, {c:.3} s CPU",
                st.steps, st.rejected, st.rhs_evaluations
            );
            run_list.push(json!({
                "name": name, "rtol": rtol, "atol": atol,
                "steps": st.steps, "rejected": st.rejected, "rhs": st.rhs_evaluations,
                "factorizations": st.factorizations, "cpu": c,
                "t": a.iter().map(|s| s.t).collect::<Vec<_>>(),
                "q": a.iter().map(|s| s.quaternion).collect::<Vec<_>>(),
            }));
        }
    }

    let doc = json!({
        "model": "examples/dasfa2/model.toml",
        "scenario": "examples/dasfa2/slew.toml",
        "duration": scen.duration,
        "log_interval": scen.log_interval,
        "n": n,
        "driven": {"nu": jd, "appendage": app.name, "profile": "rate", "theta0": th0, "rate": app.hinge.rate},
        "k": dy.k_diag.as_slice(),
        "c": dy.c_diag.as_slice(),
        "pos0": pos0,
        "y0": y0,
        "M_angles": angles,
        "M": mats,
        "M_check_angle": check_angle,
        "M_check": M_check,
        "inputs": inputs,
        "controller": controller,
        "torque_columns": torque_columns,
        "checks": checks,
        "runs": run_list,
    });
    std::fs::write(&out_path, serde_json::to_string(&doc).expect("json")).expect("write");
    eprintln!("wrote {out_path}");
}
