//! Nonlinear simulation (docs/theory.md section 4): conservation in the "full"
//! form, agreement with the linear model for small inputs, a driven hinge
//! against the analytical two-body solution, MCAP logs read back in Python.
#![allow(non_snake_case)]

use std::collections::BTreeMap;

use dasfa_core::assembly::Assembler;
use dasfa_core::linear::{SecondOrderModel, Translation};
use dasfa_core::model::{HingeKind, Mount};
use dasfa_core::sim::{
    integrate, Equations, HingeProfile, Integrator, McapSink, OdeSystem, Profile, Sample, Scenario,
    Simulation, Sink,
};
use dasfa_tests::python::python;
use dasfa_tests::spacecraft::{
    composite_spacecraft, linear_options, reduced_composite, two_body_paddle, PADDLE_CORE_J,
    PADDLE_J,
};
use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};

fn rel(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    d / (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt()
}

struct Drift {
    h: f64,
    p: f64,
    e: f64,
    hinge_turn: f64,
}

fn drift(samples: &[Sample]) -> Drift {
    let s0 = &samples[0];
    let e0 = s0.kinetic + s0.potential;
    let mut d = Drift {
        h: 0.0,
        p: 0.0,
        e: 0.0,
        hinge_turn: 0.0,
    };
    for s in samples {
        d.h = d.h.max(rel(&s.angular_momentum_n, &s0.angular_momentum_n));
        d.p = d.p.max(rel(&s.momentum_n, &s0.momentum_n));
        d.e = d.e.max(((s.kinetic + s.potential) - e0).abs() / e0);
        d.hinge_turn = d.hinge_turn.max((s.hinges[0].1 - s0.hinges[0].1).abs());
    }
    d
}

fn conservation_case(eq: Equations, duration: f64, rtol: f64) -> (Drift, u64) {
    let method = Integrator::Dopri5 {
        rtol,
        atol: rtol * 1e-3,
        initial_step: 0.0,
        max_step: 0.0,
    };
    conservation_case_with(eq, duration, method)
}

fn conservation_case_with(eq: Equations, duration: f64, method: Integrator) -> (Drift, u64) {
    let f = |c: usize, m: usize| 0.05 + 0.04 * c as f64 + 0.07 * m as f64;
    let mut sc = reduced_composite(2, Some(&f));
    sc.appendages[0].hinge.kind = HingeKind::Free;
    // the other two appendages rigid (one on the flexible body, one on the
    // core): every coupling term stays, the small system shrinks from 43 to 31
    for a in &mut sc.appendages[1..] {
        a.data = a.data.select_modes(&[]);
        a.damping.clear();
    }
    let asm = Assembler::new(&sc).unwrap();
    let mut s = Scenario::new(duration);
    s.equations = eq;
    s.method = method;
    s.log_interval = duration / 50.0;
    s.initial.rate = Vector3::new(0.02, -0.035, 0.05);
    s.initial.velocity = Vector3::new(0.1, -0.05, 0.02);
    s.initial.position = Vector3::new(3.0, 1.0, -2.0);
    s.initial.attitude = UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5);
    s.initial.hinge_rates.insert("array_py".into(), 0.08);
    s.initial.modes.insert("array_py".into(), vec![0.02, -0.01]);
    s.initial.modes.insert("module".into(), vec![0.01]);
    s.initial
        .mode_rates
        .insert("module".into(), vec![0.0, 0.01]);
    let mut sim = Simulation::new(&asm, &s).unwrap();
    let mut out: Vec<Sample> = Vec::new();
    let st = sim.run(&mut out, &mut |_, _| {}).unwrap();
    (drift(&out), st.rhs_evaluations)
}

/// Torque-free, undamped, "full" form, a free hinge turning: angular momentum
/// about the inertial origin, linear momentum and energy are conserved to
/// 1e-9 relative over 1000 s with the adaptive integrator. The "paper" form
/// on the same case is reported beside it.
#[test]
fn full_form_conserves_momentum_and_energy() {
    let (d, n_rhs) = conservation_case(Equations::Full, 1000.0, 1e-11);
    let (p, _) = conservation_case(Equations::Paper, 1000.0, 1e-9);
    eprintln!(
        "full form, 1000 s, rtol 1e-11: |dH_N|/|H_N| = {:.2e}, |dP_N|/|P_N| = {:.2e}, |dE|/E = {:.2e}, hinge turned {:.2} rad, {} RHS evaluations",
        d.h, d.p, d.e, d.hinge_turn, n_rhs
    );
    eprintln!(
        "paper form, same case: |dH_N|/|H_N| = {:.2e}, |dP_N|/|P_N| = {:.2e}, |dE|/E = {:.2e}",
        p.h, p.p, p.e
    );
    assert!(d.hinge_turn > 1.0, "the hinge must turn: {}", d.hinge_turn);
    assert!(
        d.h < 1e-9 && d.p < 1e-9 && d.e < 1e-9,
        "drift H {:.2e} P {:.2e} E {:.2e}",
        d.h,
        d.p,
        d.e
    );
    assert!(
        p.h > 1e3 * d.h.max(1e-15) || p.e > 1e3 * d.e.max(1e-15),
        "the paper form should drift visibly"
    );
}

/// Linear ODE xdot = A x + B u(t) for the check below.
struct LinSys<'a> {
    A: &'a DMatrix<f64>,
    B: &'a DMatrix<f64>,
    u: &'a dyn Fn(f64) -> DVector<f64>,
}

impl OdeSystem for LinSys<'_> {
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> dasfa_core::Result<()> {
        let x = DVector::from_column_slice(y);
        let d = self.A * x + self.B * (self.u)(t);
        dy.copy_from_slice(d.as_slice());
        Ok(())
    }
}

/// Small inputs: the nonlinear response equals the linear model's
/// (attitude, a gyro on the module, a free hinge, modal coordinates).
#[test]
fn small_inputs_match_the_linear_model() {
    let mut sc = reduced_composite(3, None);
    sc.appendages[1].hinge.kind = HingeKind::Free;
    sc.appendages[1].hinge.stiffness = 40.0;
    let asm = Assembler::new(&sc).unwrap();
    let model = asm.assemble().unwrap();
    let inputs = [
        "torque_x",
        "torque_z",
        "force_y@array_py:108",
        "hinge_torque:array_my",
    ];
    let outputs = [
        "attitude",
        "rate@module:22",
        "hinge_angle:array_my",
        "modes:array_py",
    ];
    let opts = linear_options(&inputs, &outputs, Translation::Eliminate);
    let so = SecondOrderModel::from_system(&sc, &model, &opts).unwrap();
    let ss = so.to_state_space().unwrap();
    let amp = [2e-3, -1e-3, 5e-4, 1e-3];
    let prof = |k: usize| Profile::Pulse {
        value: amp[k],
        start: 0.5 * k as f64,
        duration: 2.0,
    };
    let duration = 12.0;
    let mut s = Scenario::new(duration);
    s.method = Integrator::Dopri5 {
        rtol: 1e-10,
        atol: 1e-14,
        initial_step: 0.0,
        max_step: 0.05,
    };
    s.log_interval = 0.25;
    for (k, c) in inputs.iter().enumerate() {
        s.inputs.push(dasfa_core::sim::InputProfile {
            channel: c.to_string(),
            profile: prof(k),
        });
    }
    s.outputs = vec!["rate@module:22".into()];
    let mut sim = Simulation::new(&asm, &s).unwrap();
    let mut out: Vec<Sample> = Vec::new();
    sim.run(&mut out, &mut |_, _| {}).unwrap();
    // linear response
    let u = |t: f64| DVector::from_fn(4, |k, _| prof(k).value(t));
    let mut lin = LinSys {
        A: &ss.A,
        B: &ss.B,
        u: &u,
    };
    let mut ys: Vec<DVector<f64>> = Vec::new();
    let x0 = vec![0.0; ss.n_states()];
    integrate(
        &mut lin,
        Integrator::Dopri5 {
            rtol: 1e-10,
            atol: 1e-14,
            initial_step: 0.0,
            max_step: 0.05,
        },
        &x0,
        0.0,
        duration,
        0.25,
        &mut |t, x| {
            let x = DVector::from_column_slice(x);
            ys.push(&ss.C * x + &ss.D * u(t));
            Ok(true)
        },
    )
    .unwrap();
    assert_eq!(ys.len(), out.len());
    let idx = |name: &str| ss.output_names.iter().position(|x| x == name).unwrap();
    let mut worst: BTreeMap<&str, (f64, f64)> = BTreeMap::new();
    for (s, y) in out.iter().zip(&ys) {
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            s.quaternion[0],
            s.quaternion[1],
            s.quaternion[2],
            s.quaternion[3],
        ));
        let phi = q.scaled_axis();
        let hinge = s.hinges[1].1 - sc.appendages[1].hinge.angle;
        let gyro = s.nodes[0].1;
        let eta = &s.modes.iter().find(|m| m.0 == "array_py").unwrap().1;
        let pairs: Vec<(&str, f64, f64)> = vec![
            ("attitude", phi.x, y[idx("attitude_x")]),
            ("attitude", phi.y, y[idx("attitude_y")]),
            ("attitude", phi.z, y[idx("attitude_z")]),
            ("gyro", gyro[0], y[idx("rate_x@module:22")]),
            ("gyro", gyro[2], y[idx("rate_z@module:22")]),
            ("hinge", hinge, y[idx("hinge_angle:array_my")]),
            (
                "eta",
                eta[0],
                y[idx(&model.dof_names[model.layout.appendages[0].start])],
            ),
        ];
        for (name, a, b) in pairs {
            let w = worst.entry(name).or_insert((0.0, 0.0));
            w.0 = w.0.max((a - b).abs());
            w.1 = w.1.max(b.abs());
        }
    }
    for (name, (err, scale)) in &worst {
        eprintln!(
            "small inputs, {name}: max |nonlinear - linear| = {err:.3e} (signal {scale:.3e})"
        );
        assert!(*scale > 0.0);
        assert!(err / scale < 2e-3, "{name}: {err:e} of {scale:e}");
    }
}

/// A rigid appendage turned by its drive on a rigid core, all on one axis
/// through both centres of mass: the drive torque is
/// `J_a J_c / (J_a + J_c) thetaddot`, the body turns back at
/// `omega = -J_a thetadot / (J_a + J_c)`, and the angular momentum stays zero.
#[test]
fn driven_hinge_torque_balances_the_body() {
    let sc = two_body_paddle();
    let (Ja, Jc) = (PADDLE_J, PADDLE_CORE_J);
    let asm = Assembler::new(&sc).unwrap();
    let mut s = Scenario::new(12.0);
    s.log_interval = 0.25;
    s.method = Integrator::Rk4 { step: 0.01 };
    let turn = 90f64.to_radians();
    let prof = HingeProfile::Slew {
        theta0: 0.0,
        angle: turn,
        start: 1.0,
        duration: 10.0,
    };
    s.hinges.insert("paddle".into(), prof.clone());
    let mut sim = Simulation::new(&asm, &s).unwrap();
    let mut out: Vec<Sample> = Vec::new();
    sim.run(&mut out, &mut |_, _| {}).unwrap();
    let mut worst = (0.0f64, 0.0f64);
    for smp in &out {
        let (_, rate, acc) = prof.at(smp.t);
        let tau = Ja * Jc / (Ja + Jc) * acc;
        let w = -Ja * rate / (Ja + Jc);
        worst.0 = worst.0.max((smp.hinges[0].3 - tau).abs());
        worst.1 = worst.1.max((smp.omega[2] - w).abs());
        let h = smp.angular_momentum_n;
        assert!(h[0].abs() + h[1].abs() + h[2].abs() < 1e-10, "H_N = {h:?}");
    }
    let tau_max = Ja * Jc / (Ja + Jc) * turn * 2.0 * std::f64::consts::PI / 100.0;
    eprintln!("driven hinge: max drive torque error {:.2e} N m (peak {tau_max:.3e}), max rate error {:.2e} rad/s", worst.0, worst.1);
    assert!(
        worst.0 < 1e-9 * tau_max.max(1.0),
        "drive torque error {:e}",
        worst.0
    );
    // RK4 with h = 0.01 s on a 10 s cycloid: quadrature error ~1e-12
    assert!(worst.1 < 1e-9, "body rate error {:e}", worst.1);
}

/// RK4 with a step too long for the fastest mode is refused with a message
/// naming the mode and the Nyquist limit.
#[test]
fn rk4_refuses_a_mode_above_nyquist() {
    let sc = reduced_composite(3, None);
    let asm = Assembler::new(&sc).unwrap();
    let mut s = Scenario::new(1.0);
    s.method = Integrator::Rk4 { step: 0.5 };
    let e = Simulation::new(&asm, &s).unwrap_err().to_string();
    assert!(e.contains("Nyquist") && e.contains("Hz"), "{e}");
}

/// A sink that fails after `n` samples (to check that the log of a failed run is complete).
struct FailAfter<'a> {
    inner: &'a mut McapSink,
    n: usize,
}

impl Sink for FailAfter<'_> {
    fn sample(&mut self, s: &Sample) -> dasfa_core::Result<()> {
        if self.n == 0 {
            return Err(dasfa_core::Error::numerical("test", "stopped on purpose"));
        }
        self.n -= 1;
        self.inner.sample(s)
    }
}

/// The MCAP log read back with the `mcap` Python package: channels, JSON
/// schemas, message counts, monotone time, metadata; also for a run that
/// stopped on an error.
#[test]
fn mcap_log_reads_back_in_python() {
    let Some(py) = python("mcap_log_reads_back_in_python", "mcap.reader") else {
        return;
    };
    let mut sc = reduced_composite(2, None);
    sc.appendages[0].hinge.kind = HingeKind::Driven;
    sc.appendages[0].hinge.rate = 0.01;
    let asm = Assembler::new(&sc).unwrap();
    let mut s = Scenario::new(2.0);
    s.log_interval = 0.1;
    s.inputs.push(dasfa_core::sim::InputProfile {
        channel: "torque_z".into(),
        profile: Profile::Sine {
            amplitude: 0.1,
            frequency_hz: 0.5,
            phase: 0.0,
            offset: 0.0,
            start: 0.0,
        },
    });
    s.outputs = vec!["vel@array_py:108".into(), "acc@array_py:108".into()];
    let dir = tempfile::tempdir().unwrap();
    let run = |path: &std::path::Path, fail: Option<usize>| {
        let mut sim = Simulation::new(&asm, &s).unwrap();
        let mut md = BTreeMap::new();
        md.insert("model".to_string(), sc.name.clone());
        md.insert("dasfa_version".to_string(), dasfa_core::VERSION.to_string());
        // with the Foxglove scene at every sample, as `dasfa simulate` writes it
        let geometry = dasfa_core::report::scene::log_scene(&sc, &sim.dynamics.model).unwrap();
        let mut sink = McapSink::create(path, md)
            .unwrap()
            .with_scene(geometry, 0.0);
        let r = match fail {
            None => sim.run(&mut sink, &mut |_, _| {}).map(|_| ()),
            Some(n) => sim
                .run(
                    &mut FailAfter {
                        inner: &mut sink,
                        n,
                    },
                    &mut |_, _| {},
                )
                .map(|_| ()),
        };
        let msg = r.err().map(|e| e.to_string());
        sink.finish(msg.as_deref(), BTreeMap::new()).unwrap();
    };
    let good = dir.path().join("good.mcap");
    let bad = dir.path().join("bad.mcap");
    run(&good, None);
    run(&bad, Some(7));
    let script = r#"
import json, sys
from mcap.reader import make_reader
def read(path):
    with open(path, "rb") as f:
        r = make_reader(f)
        summ = r.get_summary()
        topics = {c.topic: c for c in summ.channels.values()}
        schemas = {s.id: s for s in summ.schemas.values()}
        counts, last, msgs = {}, {}, {}
        for schema, channel, message in r.iter_messages():
            t = channel.topic
            counts[t] = counts.get(t, 0) + 1
            assert message.log_time >= last.get(t, -1), (t, "time not monotone")
            last[t] = message.log_time
            if t in foxglove:  # protobuf: tests/e2e/sim.rs foxglove_*, tests/test_foxglove.py
                assert channel.message_encoding == "protobuf" and schema.name == foxglove[t], t
                assert schema.encoding == "protobuf", t
                continue
            d = json.loads(message.data)
            assert abs(d["t"] * 1e9 - message.log_time) < 2, (t, d["t"])
            sch = json.loads(schemas[channel.schema_id].data)
            assert schemas[channel.schema_id].encoding == "jsonschema"
            assert channel.message_encoding == "json"
            for k in sch["required"]:
                assert k in d, (t, k)
            msgs.setdefault(t, []).append(d)
        md = {m.name: m.metadata for m in r.iter_metadata()}
        return topics, counts, msgs, md
foxglove = {"/tf": "foxglove.FrameTransforms", "/scene": "foxglove.SceneUpdate"}
expected = ["/attitude", "/rates", "/hinges", "/modes", "/inputs", "/nodes", "/energy", "/status"]
topics, counts, msgs, md = read(sys.argv[1])
# the JSON topics and the Foxglove scene (no controller: no /target)
assert sorted(topics) == sorted(expected + list(foxglove)), sorted(topics)
for t in expected[:-1] + list(foxglove):
    assert counts[t] == 21, (t, counts[t])
assert counts["/status"] == 1 and msgs["/status"][0]["level"] == "ok"
assert md["dasfa"]["model"] == "composite", md
assert md["result"]["status"] == "ok"
h = msgs["/hinges"][-1]["array_py"]
assert h["kind"] == "driven" and abs(h["rate_deg_s"] - 0.5729577951308232) < 1e-9, h
assert len(msgs["/nodes"][0]["vel@array_py:108"]) == 3
topics, counts, msgs, md = read(sys.argv[2])
assert counts["/attitude"] == 7 and counts["/tf"] == 7 and counts["/scene"] == 7, counts
st = msgs["/status"][0]
assert st["level"] == "error" and "stopped on purpose" in st["message"], st
assert md["result"]["status"] == "error"
print("ok")
"#;
    py.run(script, [&good, &bad]);
}

/// `fast == reference` for one solve of `M(theta) nudot = f`: the backward
/// difference `|M (fast - reference)|` on the rows solved (driven rows are
/// imposed) within `1e-13 |M| |reference|`, and the forward difference within
/// `tol |reference|`, `tol = max(1e-13, 8 kappa(M) eps)` unless given.
fn assert_same_solution(
    dy: &dasfa_core::sim::Dynamics,
    theta: &[f64],
    driven: &[(usize, f64)],
    reference: &DVector<f64>,
    fast: &[f64],
    tol: Option<f64>,
    what: &str,
) {
    let M = dy.mass_matrix(theta);
    let d = DVector::from_iterator(
        fast.len(),
        fast.iter().zip(reference.iter()).map(|(a, b)| a - b),
    );
    let md = &M * &d;
    let back = md
        .iter()
        .enumerate()
        .filter(|(i, _)| !driven.iter().any(|(j, _)| j == i))
        .map(|(_, x)| x.abs())
        .fold(0.0, f64::max);
    let m_norm = M.row_iter().map(|r| r.abs().sum()).fold(0.0, f64::max);
    let scale = reference.amax();
    assert!(
        back <= 1e-13 * m_norm * scale,
        "{what}: |M (fast - reference)| = {back:e} of |M| |x| = {:e}",
        m_norm * scale
    );
    let tol = tol.unwrap_or_else(|| {
        let e = M.symmetric_eigenvalues();
        (8.0 * e.max() / e.min() * f64::EPSILON).max(1e-13)
    });
    let err = d.amax();
    assert!(
        err <= tol * scale,
        "{what}: |fast - reference| = {err:e} of {scale:e} (tolerance {tol:e})"
    );
}

/// The allocation-free right-hand side (`Dynamics::accelerations`, block
/// Schur complement) equals the dense reference (`Dynamics::evaluate`) on
/// random states, for both equation forms, with free, driven and fixed
/// hinges and a flexible body, appendages on the core and on the body.
///
/// This fixture keeps every mode of its small arrays (48 of 48), so their
/// residual mass at the hinge is zero and `M` is nearly singular with arrays
/// on the body (condition number ~5e7): there two correct solves agree only
/// to `kappa(M) eps` forward (1e-12 relative measured), so the forward
/// tolerance is `1e-13` with the appendages on the core and `8 kappa(M) eps`
/// on the body, and the backward difference `|M (fast - reference)|` is
/// held to 1e-13 in both ([`assert_same_solution`]).
#[test]
fn fast_right_hand_side_equals_reference() {
    for on_core in [true, false] {
        let mut sc = composite_spacecraft(true).spacecraft;
        if on_core {
            sc.appendages[0].mount = Mount::Core(Vector3::new(0.3, 1.1, 0.4));
            sc.appendages[1].mount = Mount::Core(Vector3::new(-0.2, -1.0, 0.5));
        }
        sc.appendages[0].hinge.kind = HingeKind::Free;
        sc.appendages[0].hinge.stiffness = 3.0;
        sc.appendages[1].hinge.kind = HingeKind::Driven;
        let asm = Assembler::new(&sc).unwrap();
        let model = asm.assemble().unwrap();
        for eq in [Equations::Full, Equations::Paper] {
            let dy = dasfa_core::sim::Dynamics::new(&asm, &model, eq).unwrap();
            let n = dy.n();
            let mut work = dy.workspace();
            let mut seed = 12345u64;
            let mut rnd = move || {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
            };
            let jd = model.layout.hinge[1].unwrap();
            for trial in 0..6 {
                let theta = [rnd() * 3.0, rnd() * 3.0, sc.appendages[2].hinge.angle];
                let nu: Vec<f64> = (0..n).map(|_| 0.3 * rnd()).collect();
                let f: Vec<f64> = (0..n).map(|_| 2.0 * rnd()).collect();
                let driven = if trial % 2 == 0 {
                    vec![(jd, 0.7 * rnd())]
                } else {
                    vec![]
                };
                let reference = dy
                    .evaluate(
                        &theta,
                        &DVector::from_column_slice(&nu),
                        &DVector::from_column_slice(&f),
                        &driven,
                    )
                    .unwrap()
                    .nudot;
                let mut ff = f.clone();
                let mut fast = vec![0.0; n];
                dy.accelerations(&theta, &nu, &mut ff, &driven, &mut work, &mut fast)
                    .unwrap();
                assert_same_solution(
                    &dy,
                    &theta,
                    &driven,
                    &reference,
                    &fast,
                    on_core.then_some(1e-13),
                    &format!("on_core {on_core}, {eq:?}, trial {trial}"),
                );
            }
        }
    }
}

/// The DASFA 2.0 example (examples/dasfa2) and its README slew scenario,
/// cut to `duration` s and run with `method`.
fn dasfa2_slew(method: Integrator, duration: f64) -> (Vec<Sample>, dasfa_core::sim::Stats) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/dasfa2");
    let doc = dasfa_core::model::load_model(&root.join("model.toml")).unwrap();
    let mut s = dasfa_core::sim::load_scenario(&root.join("slew.toml")).unwrap();
    s.duration = duration;
    s.method = method;
    let asm = Assembler::new(&doc.spacecraft).unwrap();
    let mut sim = Simulation::new(&asm, &s).unwrap();
    let mut out: Vec<Sample> = Vec::new();
    let st = sim.run(&mut out, &mut |_, _| {}).unwrap();
    (out, st)
}

/// Largest differences of two runs of the slew: attitude (deg), body rate
/// (rad/s), node acceleration (of its peak) and hinge drive torque (of its peak).
fn slew_errors(a: &[Sample], r: &[Sample]) -> [f64; 4] {
    assert_eq!(a.len(), r.len());
    let mut e = [0.0f64; 4];
    let (mut acc_peak, mut tau_peak) = (0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(r) {
        assert!((x.t - y.t).abs() < 1e-12);
        let qa = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            x.quaternion[0],
            x.quaternion[1],
            x.quaternion[2],
            x.quaternion[3],
        ));
        let qr = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            y.quaternion[0],
            y.quaternion[1],
            y.quaternion[2],
            y.quaternion[3],
        ));
        e[0] = e[0].max(qa.angle_to(&qr).to_degrees());
        for d in 0..3 {
            e[1] = e[1].max((x.omega[d] - y.omega[d]).abs());
        }
        // acc@array_py:106 is the third node output of slew.toml
        let (na, nr) = (x.nodes[2].1, y.nodes[2].1);
        for d in 0..3 {
            e[2] = e[2].max((na[d] - nr[d]).abs());
            acc_peak = acc_peak.max(nr[d].abs());
        }
        e[3] = e[3].max((x.hinges[0].3 - y.hinges[0].3).abs());
        tau_peak = tau_peak.max(y.hinges[0].3.abs());
    }
    e[2] /= acc_peak;
    e[3] /= tau_peak;
    e
}

/// The adaptive `method` (`rosw`, `expo`, else dopri5) at `rtol`, with
/// `atol = 1e-2 rtol` and no initial or largest step.
fn adaptive(method: &str, rtol: f64) -> Integrator {
    let (rtol, atol, initial_step, max_step) = (rtol, rtol * 1e-2, 0.0, 0.0);
    match method {
        "rosw" => Integrator::Rosw {
            rtol,
            atol,
            initial_step,
            max_step,
        },
        "expo" => Integrator::Expo {
            rtol,
            atol,
            initial_step,
            max_step,
        },
        _ => Integrator::Dopri5 {
            rtol,
            atol,
            initial_step,
            max_step,
        },
    }
}

/// Accuracy stated per method on the DASFA 2.0 slew (the README scenario's
/// first 25 s: the slew starts at 5 s), against dopri5 at rtol 1e-10: the
/// scenario's dopri5 (rtol 1e-7) and rosw at the same tolerance agree with
/// it to 1e-6 deg in attitude and 1e-3 of the peak node acceleration and
/// drive torque; rosw takes a fraction of dopri5's right-hand sides (its
/// step is not bound by the 57 Hz mode).
#[test]
fn rosw_matches_tight_dopri5_on_the_dasfa2_slew() {
    let T = 25.0;
    let adaptive = |rosw: bool, rtol: f64| adaptive(if rosw { "rosw" } else { "dopri5" }, rtol);
    let (r, rs) = dasfa2_slew(adaptive(false, 1e-10), T);
    let (d, ds) = dasfa2_slew(adaptive(false, 1e-7), T);
    let (w, ws) = dasfa2_slew(adaptive(true, 1e-7), T);
    let (w6, ws6) = dasfa2_slew(adaptive(true, 1e-6), T);
    let (k4, ks) = dasfa2_slew(Integrator::Rk4 { step: 0.002 }, T);
    let ed = slew_errors(&d, &r);
    let ew = slew_errors(&w, &r);
    let ew6 = slew_errors(&w6, &r);
    let ek = slew_errors(&k4, &r);
    for (name, e, st) in [
        ("dopri5 1e-7", ed, ds),
        ("rosw 1e-7", ew, ws),
        ("rosw 1e-6", ew6, ws6),
        ("rk4 2 ms", ek, ks),
        ("dopri5 1e-10", [0.0; 4], rs),
    ] {
        eprintln!(
            "{name}: attitude {:.2e} deg, rate {:.2e} rad/s, node acc {:.2e} of peak, drive torque {:.2e} of peak; {} steps, {} rejected, {} RHS",
            e[0], e[1], e[2], e[3], st.steps, st.rejected, st.rhs_evaluations
        );
    }
    // rosw at rtol 1e-6 is reported, not held to the bounds: its largest
    // attitude difference over the log is 2.2e-6 deg (final: 1.7e-7)
    for (name, e) in [("dopri5", ed), ("rosw", ew), ("rk4", ek)] {
        assert!(e[0] < 1e-6, "{name}: attitude error {:e} deg", e[0]);
        assert!(
            e[2] < 1e-3,
            "{name}: node acceleration error {:e} of peak",
            e[2]
        );
        assert!(e[3] < 1e-3, "{name}: drive torque error {:e} of peak", e[3]);
    }
    assert!(
        ws.rhs_evaluations * 5 < ds.rhs_evaluations,
        "rosw {} RHS, dopri5 {}",
        ws.rhs_evaluations,
        ds.rhs_evaluations
    );
}

/// Conservation per method (torque-free, free hinge, full form, 100 s):
/// rosw at rtol 1e-8 keeps momentum and energy to 1e-7 (it is not a
/// conservative scheme; the drift is reported beside dopri5's).
#[test]
fn conservation_per_method() {
    let (d, nd) = conservation_case(Equations::Full, 100.0, 1e-8);
    let (w, nw) = conservation_case_with(
        Equations::Full,
        100.0,
        Integrator::Rosw {
            rtol: 1e-8,
            atol: 1e-11,
            initial_step: 0.0,
            max_step: 0.0,
        },
    );
    for (name, x, n) in [("dopri5", &d, nd), ("rosw", &w, nw)] {
        eprintln!(
            "{name} rtol 1e-8, 100 s: |dH_N|/|H_N| = {:.2e}, |dP_N|/|P_N| = {:.2e}, |dE|/E = {:.2e}, {n} RHS",
            x.h, x.p, x.e
        );
    }
    assert!(w.hinge_turn > 0.1, "the hinge must turn: {}", w.hinge_turn);
    assert!(
        w.h < 1e-7 && w.p < 1e-7 && w.e < 1e-7,
        "rosw drift H {:.2e} P {:.2e} E {:.2e}",
        w.h,
        w.p,
        w.e
    );
}

/// expo (exponential Runge-Kutta, the modal part exact) on the DASFA 2.0
/// slew's first 25 s against dopri5 at rtol 1e-10, as
/// `rosw_matches_tight_dopri5_on_the_dasfa2_slew`: attitude within 1e-6 deg,
/// node acceleration and drive torque within 1e-3 of their peaks (the
/// issue's bounds) at rtol 1e-6 and 1e-7, the body rate reported; a
/// fraction of dopri5's right-hand sides; the log metadata names it.
#[test]
fn expo_matches_tight_dopri5_on_the_dasfa2_slew() {
    let T = 25.0;
    let m = |expo: bool, rtol: f64| adaptive(if expo { "expo" } else { "dopri5" }, rtol);
    let (r, _) = dasfa2_slew(m(false, 1e-10), T);
    let (_, ds) = dasfa2_slew(m(false, 1e-7), T);
    let mut worst_rate = 0.0f64;
    for rtol in [1e-6, 1e-7] {
        let (x, st) = dasfa2_slew(m(true, rtol), T);
        let e = slew_errors(&x, &r);
        eprintln!(
            "expo {rtol:e}: attitude {:.2e} deg, rate {:.2e} rad/s, node acc {:.2e} of peak, drive torque {:.2e} of peak; {} steps, {} rejected, {} RHS, {} modal bases",
            e[0], e[1], e[2], e[3], st.steps, st.rejected, st.rhs_evaluations, st.factorizations
        );
        assert!(e[0] < 1e-6, "expo {rtol:e}: attitude error {:e} deg", e[0]);
        assert!(
            e[2] < 1e-3,
            "expo {rtol:e}: node acceleration error {:e}",
            e[2]
        );
        assert!(e[3] < 1e-3, "expo {rtol:e}: drive torque error {:e}", e[3]);
        assert!(
            st.rhs_evaluations * 5 < ds.rhs_evaluations,
            "expo {} RHS, dopri5 {}",
            st.rhs_evaluations,
            ds.rhs_evaluations
        );
        worst_rate = worst_rate.max(e[1]);
    }
    // the body rate peaks near 0.019 rad/s in the slew
    assert!(worst_rate < 1e-7, "body rate error {worst_rate:e} rad/s");
    assert!(m(true, 1e-6).describe().starts_with("expo (exponential RK"));
}

/// expo on the conservation case of `conservation_per_method` (torque-free,
/// free hinge, full form, 100 s, rtol 1e-8): momentum and energy drift
/// reported and kept below 1e-7 (it is not a conservative scheme either).
#[test]
fn expo_conservation() {
    let (x, n) = conservation_case_with(
        Equations::Full,
        100.0,
        Integrator::Expo {
            rtol: 1e-8,
            atol: 1e-11,
            initial_step: 0.0,
            max_step: 0.0,
        },
    );
    eprintln!(
        "expo rtol 1e-8, 100 s: |dH_N|/|H_N| = {:.2e}, |dP_N|/|P_N| = {:.2e}, |dE|/E = {:.2e}, {n} RHS",
        x.h, x.p, x.e
    );
    assert!(x.hinge_turn > 0.1, "the hinge must turn: {}", x.hinge_turn);
    assert!(
        x.h < 1e-7 && x.p < 1e-7 && x.e < 1e-7,
        "expo drift H {:.2e} P {:.2e} E {:.2e}",
        x.h,
        x.p,
        x.e
    );
}

/// The built-in PD (continuous, then sampled at 50 ms) and an equivalent
/// trait-object controller give the same log to 1e-12 with equal gains.
#[test]
fn trait_object_controller_equals_the_built_in_pd() {
    use dasfa_core::sim::{ControlLoop, FnController, PdController, PD_ACTUATORS, PD_SENSORS};
    let sc = reduced_composite(2, None);
    let asm = Assembler::new(&sc).unwrap();
    let mut s = Scenario::new(4.0);
    s.log_interval = 0.1;
    s.method = Integrator::Rosw {
        rtol: 1e-8,
        atol: 1e-10,
        initial_step: 0.0,
        max_step: 0.0,
    };
    s.initial.attitude = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.2);
    let (kp, kd) = (60.0, 400.0);
    let pd = PdController {
        kp: Vector3::repeat(kp),
        kd: Vector3::repeat(kd),
        torque_limit: Some(5.0),
        target: UnitQuaternion::identity(),
        slew: None,
    };
    for interval in [None, Some(0.05)] {
        let mut s = s.clone();
        s.controller = Some(pd.clone());
        s.control_interval = interval;
        let mut sim = Simulation::new(&asm, &s).unwrap();
        let mut builtin: Vec<Sample> = Vec::new();
        sim.run(&mut builtin, &mut |_, _| {}).unwrap();
        // the same law, written out: e = 2 sign(q_w) q_xyz, tau = sat(-kp e - kd w)
        let f = move |_t: f64, y: &[f64], u: &mut [f64]| {
            let sg = if y[0] < 0.0 { -2.0 } else { 2.0 };
            for d in 0..3 {
                u[d] = (-kp * (sg * y[1 + d]) - kd * y[4 + d]).clamp(-5.0, 5.0);
            }
            Ok(())
        };
        let c = FnController::new(&PD_SENSORS, &PD_ACTUATORS, interval, f);
        let mut s2 = s.clone();
        s2.controller = None;
        let mut sim2 = Simulation::new(&asm, &s2).unwrap();
        let lp = ControlLoop::new(&asm, &sim2, Box::new(c)).unwrap();
        let mut other: Vec<Sample> = Vec::new();
        sim2.run_with(&mut other, &mut |_, _| {}, Some(lp)).unwrap();
        assert_eq!(builtin.len(), other.len());
        assert_eq!(builtin.len(), 41);
        let mut worst = 0.0f64;
        for (a, b) in builtin.iter().zip(&other) {
            for d in 0..4 {
                worst = worst.max((a.quaternion[d] - b.quaternion[d]).abs());
            }
            for d in 0..3 {
                worst = worst.max((a.omega[d] - b.omega[d]).abs());
                worst = worst.max((a.control_torque[d] - b.control_torque[d]).abs() / 5.0);
            }
        }
        assert!(worst < 1e-12, "{interval:?}: differ by {worst:e}");
        // the loop closed: the attitude error shrinks
        let last = builtin.last().unwrap();
        assert!(
            last.quaternion[3].abs() < 0.9 * 0.1f64.sin(),
            "{:?}",
            last.quaternion
        );
    }
}

/// A sampled controller reads named sensors (a node gyro, a modal
/// coordinate, a hinge angle) equal to the logged values, and commands a
/// hinge torque; unknown names are refused with the name.
#[test]
fn sampled_controller_reads_named_sensors() {
    use dasfa_core::sim::{ControlLoop, FnController};
    use std::sync::{Arc, Mutex};
    let mut sc = reduced_composite(2, None);
    sc.appendages[1].hinge.kind = HingeKind::Free;
    let asm = Assembler::new(&sc).unwrap();
    let mut s = Scenario::new(2.0);
    s.log_interval = 0.5;
    s.initial.rate = Vector3::new(0.01, 0.02, -0.01);
    s.initial.modes.insert("module".into(), vec![0.01]);
    s.outputs = vec!["rate@module:22".into()];
    type Seen = Vec<(f64, Vec<f64>)>;
    let seen: Arc<Mutex<Seen>> = Arc::default();
    let log = seen.clone();
    let names = [
        "rate_z@module:22",
        "modes:module:1",
        "hinge_angle:array_my",
        "omega_x",
    ];
    let c = FnController::new(
        &names,
        &["hinge_torque:array_my"],
        Some(0.25),
        move |t, y, u| {
            log.lock().unwrap().push((t, y.to_vec()));
            u[0] = -0.5 * y[2];
            Ok(())
        },
    );
    let mut sim = Simulation::new(&asm, &s).unwrap();
    let lp = ControlLoop::new(&asm, &sim, Box::new(c)).unwrap();
    let mut out: Vec<Sample> = Vec::new();
    sim.run_with(&mut out, &mut |_, _| {}, Some(lp)).unwrap();
    let seen = seen.lock().unwrap();
    assert_eq!(seen.len(), 9);
    assert_eq!(out.len(), 5);
    for smp in &out {
        let (_, y) = seen
            .iter()
            .find(|(t, _)| (t - smp.t).abs() < 1e-12)
            .unwrap();
        assert!((y[0] - smp.nodes[0].1[2]).abs() < 1e-12, "{y:?}");
        assert!((y[1] - smp.modes[0].1[0]).abs() < 1e-15);
        assert!((y[2] - smp.hinges[1].1).abs() < 1e-15);
        assert!((y[3] - smp.omega[0]).abs() < 1e-15);
    }
    let bad = FnController::new(&["rate_q@module:22"], &[], Some(0.25), |_, _, _| Ok(()));
    let e = ControlLoop::new(&asm, &sim, Box::new(bad))
        .unwrap_err()
        .to_string();
    assert!(e.contains("rate_q@module:22"), "{e}");
    let bad = FnController::new(&["modes:module:9"], &[], Some(0.25), |_, _, _| Ok(()));
    let e = ControlLoop::new(&asm, &sim, Box::new(bad))
        .unwrap_err()
        .to_string();
    assert!(e.contains("modes:module:9") && e.contains("keeps"), "{e}");
}

/// Regression (issue 10): a 1e300 N m pulse under dopri5 used to shrink the
/// step without end; it stops with an error naming the time, the step size
/// and the likely cause, after the samples before it.
#[test]
fn huge_pulse_stops_dopri5_with_a_message() {
    let sc = reduced_composite(2, None);
    let asm = Assembler::new(&sc).unwrap();
    for value in [1e300, 1e6] {
        let mut s = Scenario::new(10.0);
        s.log_interval = 0.5;
        s.inputs.push(dasfa_core::sim::InputProfile {
            channel: "torque_x".into(),
            profile: Profile::Pulse {
                value,
                start: 1.0,
                duration: 1.0,
            },
        });
        let mut sim = Simulation::new(&asm, &s).unwrap();
        let mut out: Vec<Sample> = Vec::new();
        let e = sim.run(&mut out, &mut |_, _| {});
        if value == 1e6 {
            // large but finite: either it runs or it stops with the message
            if let Err(e) = e {
                let m = e.to_string();
                assert!(m.contains("at t = ") && m.contains("step"), "{m}");
            }
            continue;
        }
        let m = e.unwrap_err().to_string();
        eprintln!("1e300 N m pulse under dopri5: {m}");
        assert!(m.contains("at t = 1.0") || m.contains("at t = 0.99"), "{m}");
        assert!(
            m.contains("step size") || m.contains("step budget") || m.contains("non-finite"),
            "{m}"
        );
        assert!(m.contains("likely") || m.contains("too large"), "{m}");
        // the pulse's start is a breakpoint: the step onto t = 1 s sees the
        // input from the left, so the sample at 1 s is logged, and the first
        // step into the pulse fails: samples at 0, 0.5 and 1 s
        assert_eq!(out.len(), 3);
    }
}

/// Regression (issue 10): a log interval longer than the duration is refused.
#[test]
fn log_interval_longer_than_duration_is_refused() {
    let p = std::path::Path::new("sim.toml");
    let e = dasfa_core::sim::parse_scenario("duration = 1.0\nlog_interval = 2.0\n", p)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("log_interval")
            && e.contains("longer than the duration (1 s)")
            && e.contains("sim.toml"),
        "{e}"
    );
}

/// `fast == reference` on the DASFA 2.0 example (examples/dasfa2: two arrays
/// on the flexible module, an antenna on the core), each array's hinge fixed,
/// free or driven, both equation forms, random states: backward to 1e-13,
/// forward to `8 kappa(M) eps` (`kappa` ~1e6 here, from the 0.85
/// translation completeness of array_my: little residual mass at its hinge).
#[test]
fn fast_right_hand_side_equals_reference_dasfa2() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/dasfa2");
    let doc = dasfa_core::model::load_model(&root.join("model.toml")).unwrap();
    let kinds = [HingeKind::Fixed, HingeKind::Free, HingeKind::Driven];
    let mut seed = 2026u64;
    let mut rnd = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    // the body with four modes too: they cannot move an array's node in
    // all six directions, so the kernel eliminates a turning array's node by
    // its general (LU) form instead of the positive definite one
    let cases = [false, true].into_iter().flat_map(|few| {
        kinds
            .into_iter()
            .flat_map(move |k0| kinds.map(|k1| (few, k0, k1)))
    });
    for (few, k0, k1) in cases {
        let mut sc = doc.spacecraft.clone();
        sc.appendages[0].hinge.kind = k0;
        sc.appendages[1].hinge.kind = k1;
        if few {
            let body = sc.body.as_mut().unwrap();
            body.data = body.data.select_modes(&[0, 1, 2, 3]);
            body.damping.truncate(4);
        }
        let asm = Assembler::new(&sc).unwrap();
        let model = asm.assemble().unwrap();
        for eq in [Equations::Full, Equations::Paper] {
            let dy = dasfa_core::sim::Dynamics::new(&asm, &model, eq).unwrap();
            let n = dy.n();
            let mut work = dy.workspace();
            for trial in 0..4 {
                let theta: Vec<f64> = (0..3)
                    .map(|i| match model.layout.hinge[i] {
                        Some(_) => rnd() * 3.0,
                        None => dy.neutral_angle(i),
                    })
                    .collect();
                let nu: Vec<f64> = (0..n).map(|_| 0.3 * rnd()).collect();
                let f: Vec<f64> = (0..n).map(|_| 2.0 * rnd()).collect();
                let driven: Vec<(usize, f64)> = (0..2)
                    .filter(|&i| sc.appendages[i].hinge.kind == HingeKind::Driven)
                    .map(|i| (model.layout.hinge[i].unwrap(), 0.7 * rnd()))
                    .collect();
                let full = dy
                    .evaluate(
                        &theta,
                        &DVector::from_column_slice(&nu),
                        &DVector::from_column_slice(&f),
                        &driven,
                    )
                    .unwrap();
                let reference = full.nudot.clone();
                let mut ff = f.clone();
                let mut fast = vec![0.0; n];
                dy.accelerations(&theta, &nu, &mut ff, &driven, &mut work, &mut fast)
                    .unwrap();
                let what = format!("{k0:?}/{k1:?}, {eq:?}, trial {trial}, few {few}");
                assert_same_solution(&dy, &theta, &driven, &reference, &fast, None, &what);
                // a log sample's momentum, energy and drive torques from
                // the kernel's accelerations and total force
                let sample = dy.evaluation_of(
                    &theta,
                    &DVector::from_column_slice(&nu),
                    DVector::from_column_slice(&fast),
                    &ff,
                    &driven,
                );
                let pm = full.momentum.amax();
                assert!(
                    (&sample.momentum - &full.momentum).amax() <= 1e-13 * pm,
                    "{what}: momentum"
                );
                assert!(
                    (sample.kinetic - full.kinetic).abs() <= 1e-13 * full.kinetic,
                    "{what}: kinetic energy"
                );
                let tm = full
                    .drive_torque
                    .iter()
                    .fold(1e-300f64, |a, t| a.max(t.abs()));
                // (M nudot)_j - f_j of two accelerations that agree to
                // assert_same_solution's tolerance (~1e-13 of cond M)
                for (a, b) in sample.drive_torque.iter().zip(&full.drive_torque) {
                    assert!(
                        (a - b).abs() <= 1e-11 * tm,
                        "{what}: drive torque {a} against {b}"
                    );
                }
            }
        }
    }
}

/// Run the README slew of examples/dasfa2 cut to `duration` s (log every
/// 0.1 s) through `Study::log`, as both fronts do, with `extra` scenario
/// keys; returns the log's path (in `dir`).
fn dasfa2_log(dir: &std::path::Path, duration: f64, extra: &str, name: &str) -> std::path::PathBuf {
    use dasfa_core::workflow::Study;
    let root = root_dasfa2();
    let text = std::fs::read_to_string(root.join("slew.toml")).unwrap();
    assert!(text.contains("duration = 120.0"));
    let scen_path = dir.join(format!("{name}.toml"));
    std::fs::write(
        &scen_path,
        format!(
            "{extra}\n{}",
            text.replace("duration = 120.0", &format!("duration = {duration}"))
        ),
    )
    .unwrap();
    let study = Study::load(&root.join("model.toml")).unwrap();
    let scen = dasfa_core::sim::load_scenario(&scen_path).unwrap();
    let mut setup = study.simulation(scen, None).unwrap();
    let path = dir.join(format!("{name}.mcap"));
    let mut sink = study.log(&setup, &path, setup.metadata.clone()).unwrap();
    let never = std::sync::atomic::AtomicBool::new(false);
    study
        .simulate(&mut setup, None, &mut sink, &mut |_, _| {}, &never)
        .unwrap();
    sink.finish(None, BTreeMap::new()).unwrap();
    path
}

/// Per topic of a log: (schema name, schema encoding, message encoding, message count).
fn log_outline(path: &std::path::Path) -> BTreeMap<String, (String, String, String, u64)> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let stats = summary.stats.as_ref().unwrap();
    summary
        .channels
        .iter()
        .map(|(id, ch)| {
            let s = ch.schema.as_ref().unwrap();
            (
                ch.topic.clone(),
                (
                    s.name.clone(),
                    s.encoding.clone(),
                    ch.message_encoding.clone(),
                    stats.channel_message_counts.get(id).copied().unwrap_or(0),
                ),
            )
        })
        .collect()
}

/// The log of `Study::log` (both fronts) holds the JSON topics, the PD
/// controller's `/target` and the Foxglove scene: `/tf` as
/// `foxglove.FrameTransforms` and `/scene` as `foxglove.SceneUpdate`,
/// protobuf with a protobuf schema, one message per log sample by default,
/// one per `scene_interval`, none with `scene_interval = 0`. The target is
/// the slew's cycloid about z (docs/simulation.md, from its formula here)
/// and the error angle is the angle from it to the logged attitude.
/// `read_log` skips the protobuf topics.
#[test]
fn foxglove_scene_topics_schemas_and_rates() {
    use dasfa_core::io::mcap_log::read_log;
    use dasfa_core::workflow::Study;
    let dir = tempfile::tempdir().unwrap();
    let every = log_outline(&dasfa2_log(dir.path(), 8.0, "", "every"));
    let json = [
        "/attitude",
        "/rates",
        "/hinges",
        "/modes",
        "/inputs",
        "/nodes",
        "/energy",
        "/status",
    ];
    for t in json {
        let (name, se, me, _) = &every[t];
        assert_eq!(
            (name.as_str(), se.as_str(), me.as_str()),
            (
                format!("dasfa{}", t.replace('/', ".")).as_str(),
                "jsonschema",
                "json"
            )
        );
    }
    let n = every["/attitude"].3;
    assert_eq!(n, 81);
    let row = |t: &str| {
        let (a, b, c, d) = &every[t];
        (a.as_str(), b.as_str(), c.as_str(), *d)
    };
    assert_eq!(row("/target"), ("dasfa.target", "jsonschema", "json", n));
    assert_eq!(
        row("/tf"),
        ("foxglove.FrameTransforms", "protobuf", "protobuf", n)
    );
    assert_eq!(
        row("/scene"),
        ("foxglove.SceneUpdate", "protobuf", "protobuf", n)
    );
    assert_eq!(every.len(), json.len() + 3, "{:?}", every.keys());

    // every 0.5 s: t = 0, 0.5, ..., 8
    let half = log_outline(&dasfa2_log(dir.path(), 8.0, "scene_interval = 0.5", "half"));
    assert_eq!(
        (half["/tf"].3, half["/scene"].3, half["/attitude"].3),
        (17, 17, n)
    );
    // off
    let off_path = dasfa2_log(dir.path(), 2.0, "scene_interval = 0", "off");
    let off = log_outline(&off_path);
    assert!(
        !off.contains_key("/tf") && !off.contains_key("/scene"),
        "{:?}",
        off.keys()
    );
    assert!(off.contains_key("/target"));
    let log = read_log(&off_path).unwrap();
    assert!(log.meta("dasfa", "scene").unwrap().starts_with("off"));

    // read_log reads the JSON topics of a log with a scene and skips the rest
    let log = read_log(&dir.path().join("every.mcap")).unwrap();
    let topics: Vec<&str> = log.topics.keys().map(|s| s.as_str()).collect();
    let mut want = json.to_vec();
    want.push("/target");
    want.sort();
    assert_eq!(topics, want);
    assert!(log.meta("dasfa", "scene").unwrap().contains(
        "frames N (inertial), B (body axes, origin O), truss_module, array_py, array_my, antenna"
    ));
    // the target: slew.toml's 30 deg about z from 5 s over 60 s, a cycloid
    let tg = &log.topics["/target"];
    let att = &log.topics["/attitude"];
    let t = tg["t"].numbers().unwrap();
    let q = tg["quaternion"].numbers().unwrap();
    let err = tg["error_angle_deg"].numbers().unwrap();
    let qa = att["quaternion"].numbers().unwrap();
    assert_eq!(t, att["t"].numbers().unwrap());
    let mut slewed = 0.0f64;
    for (k, &tk) in t.iter().enumerate() {
        let s = ((tk - 5.0) / 60.0).clamp(0.0, 1.0);
        let a = 30f64.to_radians()
            * (s - (2.0 * std::f64::consts::PI * s).sin() / (2.0 * std::f64::consts::PI));
        let want = [(a / 2.0).cos(), 0.0, 0.0, (a / 2.0).sin()];
        for d in 0..4 {
            assert!(
                (q[4 * k + d] - want[d]).abs() < 1e-12,
                "t = {tk}: {:?}",
                &q[4 * k..4 * k + 4]
            );
        }
        let uq = |v: &[f64]| {
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(v[0], v[1], v[2], v[3]))
        };
        let angle = uq(&qa[4 * k..4 * k + 4]).angle_to(&uq(&want)).to_degrees();
        assert!(
            (err[k] - angle).abs() < 1e-9,
            "t = {tk}: {} vs {angle}",
            err[k]
        );
        slewed = slewed.max(a);
    }
    // the target has begun to turn: a(8 s) = 30 deg (s - sin(2 pi s) / 2 pi) at s = 3/60, 4.28e-4 rad
    assert!(slewed > 4e-4, "{slewed}");

    // the report's time histories plot the attitude with its target (dashed,
    // in the legend) and the error angle, read from /target
    let study = Study::load(&root_dasfa2().join("model.toml")).unwrap();
    let doc = dasfa_core::report::html::study_report(
        &study,
        &[],
        Some(&dir.path().join("every.mcap")),
        "model.toml",
    )
    .unwrap();
    let fig = |name: &str| {
        doc.figures
            .iter()
            .find(|f| f.0 == name)
            .unwrap_or_else(|| panic!("no {name}"))
            .1
            .clone()
    };
    let att = fig("log-attitude.svg");
    for leg in [
        "phi_z",
        "target phi_x",
        "target phi_y",
        "target phi_z",
        "angle [deg]",
        "time [s]",
    ] {
        assert!(att.contains(leg), "log-attitude.svg has no {leg}");
    }
    assert!(att.contains("and its target q_NT (dashed)"));
    let err = fig("log-attitude-error.svg");
    assert!(err.contains("angle from q_NT to q_NB") && err.contains("angle [deg]"));
}

fn root_dasfa2() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/dasfa2")
}
