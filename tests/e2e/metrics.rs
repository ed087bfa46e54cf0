//! Closed-loop metrics of a run (`sim::metrics`) against analytical
//! responses: a rigid spacecraft under the quaternion PD is the second-order
//! system `J phi'' + K_d phi' + K_p 2 sin(phi/2) = 0`; a driven paddle on a
//! rigid core has the drive torque and the body's counter-rotation of the
//! two-body solution.
#![allow(non_snake_case)]

use std::sync::atomic::AtomicBool;

use dasfa_core::model::{HingeKind, Spacecraft};
use dasfa_core::sim::{
    HingeProfile, Integrator, Metrics, MetricsSink, MetricsSpec, PdController, Sample, Scenario,
    Sink,
};
use dasfa_core::workflow::Study;
use dasfa_tests::spacecraft::{two_body_paddle, PADDLE_CORE_J, PADDLE_J};
use nalgebra::{UnitQuaternion, Vector3};

use dasfa_tests::spacecraft::memory_study as study;

/// Run `scenario` on `study` into a [`MetricsSink`] and a sample vector.
fn run(study: &Study, scenario: Scenario, spec: &MetricsSpec) -> (Metrics, Vec<Sample>) {
    struct Both<'a>(&'a mut MetricsSink, &'a mut Vec<Sample>);
    impl Sink for Both<'_> {
        fn sample(&mut self, s: &Sample) -> dasfa_core::Result<()> {
            self.0.sample(s)?;
            self.1.sample(s)
        }
    }
    let mut setup = study.simulation(scenario, None).unwrap();
    let mut sink = MetricsSink::new(spec, &setup).unwrap();
    let mut samples = Vec::new();
    study
        .simulate(
            &mut setup,
            None,
            &mut Both(&mut sink, &mut samples),
            &mut |_, _| {},
            &AtomicBool::new(false),
        )
        .unwrap();
    (sink.finish(), samples)
}

/// The rigid paddle spacecraft (hinge fixed): principal inertia about z
/// `J = PADDLE_CORE_J + PADDLE_J` (80 kg m^2) at the reference point.
fn rigid() -> Spacecraft {
    let mut sc = two_body_paddle();
    sc.appendages[0].hinge.kind = HingeKind::Fixed;
    sc
}

/// The linear closed loop `phi'' + 2 zeta w phi' + w^2 phi = 0` from
/// `phi(0) = phi0`, `phi'(0) = 0` (underdamped): `(phi, phi', phi'')`.
fn second_order(t: f64, phi0: f64, w: f64, zeta: f64) -> (f64, f64, f64) {
    let s = zeta * w;
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let (c, sn) = ((wd * t).cos(), (wd * t).sin());
    let e = (-s * t).exp();
    let phi = phi0 * e * (c + s / wd * sn);
    let dphi = -phi0 * e * (w * w / wd) * sn;
    let ddphi = -2.0 * s * dphi - w * w * phi;
    (phi, dphi, ddphi)
}

/// A rigid spacecraft 1 deg off its target about a principal axis under the
/// PD with `K_p = J w^2`, `K_d = 2 zeta w J`: the settling time into a
/// 0.02 deg band and the error at four times match the analytical
/// second-order response to the sampling resolution (the `2 sin(phi/2)` of
/// the law differs from `phi` by `phi^2 / 24` = 1.3e-5 relative); the peak
/// torque is `K_p e(0) = K_p 2 sin(phi0 / 2)` at t = 0, on z alone.
#[test]
fn rigid_pd_metrics_match_the_second_order_response() {
    let J = PADDLE_CORE_J + PADDLE_J;
    let (w, zeta) = (0.5, 0.6);
    let (kp, kd) = (J * w * w, 2.0 * zeta * w * J);
    let phi0 = 1f64.to_radians();
    let h = 0.01;
    let mut s = Scenario::new(20.0);
    s.log_interval = h;
    s.method = Integrator::Dopri5 {
        rtol: 1e-11,
        atol: 1e-13,
        initial_step: 0.0,
        max_step: 0.0,
    };
    s.initial.attitude = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), phi0);
    s.controller = Some(PdController {
        kp: Vector3::repeat(kp),
        kd: Vector3::repeat(kd),
        torque_limit: None,
        target: PdController::DEFAULT_TARGET,
        slew: None,
    });
    s.outputs = vec!["acc@paddle:2".into()];
    let band = 0.02;
    let times = vec![1.0, 2.5, 4.0, 7.3];
    let spec = MetricsSpec {
        settle_band_deg: Some(band),
        error_at_s: times.clone(),
        peak_nodes: vec!["acc@paddle:2".into()],
    };
    let (m, samples) = run(&study(rigid()), s, &spec);
    assert_eq!(m.samples, 2001);

    // analytical settling time: the last crossing of |phi| = band, by a scan
    // and bisection on the closed form
    let err = |t: f64| second_order(t, phi0, w, zeta).0.abs().to_degrees();
    let mut t_last = 0.0;
    let dt = 1e-3;
    let mut t = 0.0;
    while t < 20.0 {
        if (err(t) - band) * (err(t + dt) - band) <= 0.0 {
            t_last = t;
        }
        t += dt;
    }
    let (mut a, mut b) = (t_last, t_last + dt);
    for _ in 0..60 {
        let c = 0.5 * (a + b);
        if (err(a) - band) * (err(c) - band) <= 0.0 {
            b = c;
        } else {
            a = c;
        }
    }
    let t_settle = 0.5 * (a + b);
    // the crossing is well conditioned: |phi'| there, deg/s
    let slope = second_order(t_settle, phi0, w, zeta).1.abs().to_degrees();
    eprintln!(
        "PD settling: {:.5} s (analytical {t_settle:.5} s, |phi'| {slope:.3e} deg/s)",
        m.settling_time_s
    );
    assert!(slope > 1e-3, "ill-conditioned crossing: {slope}");
    assert!(
        (m.settling_time_s - t_settle).abs() < 0.1 * h,
        "{} vs {t_settle}",
        m.settling_time_s
    );
    for (t, got) in times.iter().zip(&m.attitude_error_at_deg) {
        let want = err(*t);
        assert!((got - want).abs() < 3e-5, "t = {t}: {got} vs {want} deg");
    }
    assert!((m.attitude_error_peak_deg - 1.0).abs() < 1e-9);
    assert!((m.attitude_error_final_deg - err(20.0)).abs() < 3e-5);
    // peak torque: at t = 0 (the closed form's |J phi''| is largest there; the
    // next peak, half a period later, is 6e-4 lower for zeta = 0.6)
    let tau0 = kp * 2.0 * (phi0 / 2.0).sin();
    let tau_max = (1..20000)
        .map(|k| (J * second_order(k as f64 * 1e-3, phi0, w, zeta).2).abs())
        .fold(0.0, f64::max);
    assert!(tau_max < tau0 * (1.0 - 1e-4), "{tau_max} vs {tau0}");
    assert!(
        (m.control_torque_peak_nm[2] - tau0).abs() < 1e-12 * tau0,
        "{:?} vs {tau0}",
        m.control_torque_peak_nm
    );
    assert!((m.control_torque_peak_norm_nm - tau0).abs() < 1e-12 * tau0);
    assert!(m.control_torque_peak_nm[0] < 1e-12 && m.control_torque_peak_nm[1] < 1e-12);
    assert!(m.hinge_torque_peak_nm.is_nan(), "no driven hinge");
    // node at r = (1, 0, 0) m on the rigid body: |a| = |alpha x r + w x (w x r)|
    // = sqrt(phi''^2 + phi'^4), largest over the sample times
    let acc_max = samples
        .iter()
        .map(|s| {
            let (_, d, dd) = second_order(s.t, phi0, w, zeta);
            (dd * dd + d.powi(4)).sqrt()
        })
        .fold(0.0, f64::max);
    assert!(
        (m.node_peak[0] - acc_max).abs() < 1e-4 * acc_max,
        "{} vs {acc_max}",
        m.node_peak[0]
    );
    // the columns: names and values in order
    let cols = m.columns();
    assert_eq!(cols.len(), spec.column_names().len());
    assert_eq!(cols[0], ("settling_time_s".to_string(), m.settling_time_s));
    assert_eq!(cols[3].0, "attitude_error_deg@1s");
    assert_eq!(cols[6].0, "attitude_error_deg@7.3s");
    assert_eq!(cols[9].1, m.control_torque_peak_nm[2]);
    assert!(cols[11].1.is_nan());
    assert_eq!(
        cols[12],
        ("peak_norm:acc@paddle:2".to_string(), m.node_peak[0])
    );
}

/// A rigid paddle turned 90 deg by its drive on a rigid core, no
/// controller: the peak drive torque is `J_a J_c / (J_a + J_c)` times the
/// cycloid's peak acceleration `angle 2 pi / T^2` (at a sample time), and the
/// body ends turned back by `J_a / (J_a + J_c)` of the turn (the error from
/// the identity attitude, the target without a controller): not settled.
#[test]
fn driven_hinge_metrics_match_the_two_body_solution() {
    let (Ja, Jc) = (PADDLE_J, PADDLE_CORE_J);
    let mut s = Scenario::new(12.0);
    s.log_interval = 0.25;
    s.method = Integrator::Rk4 { step: 0.01 };
    let turn = 90f64.to_radians();
    s.hinges.insert(
        "paddle".into(),
        HingeProfile::Slew {
            theta0: 0.0,
            angle: turn,
            start: 1.0,
            duration: 10.0,
        },
    );
    let spec = MetricsSpec {
        error_at_s: vec![0.0, 12.0],
        ..Default::default()
    };
    let (m, _) = run(&study(two_body_paddle()), s, &spec);
    let tau = Ja * Jc / (Ja + Jc) * turn * 2.0 * std::f64::consts::PI / 100.0;
    assert!(
        (m.hinge_torque_peak_nm - tau).abs() < 1e-9 * tau,
        "{} vs {tau}",
        m.hinge_torque_peak_nm
    );
    let back = (Ja / (Ja + Jc) * turn).to_degrees();
    assert!((m.attitude_error_final_deg - back).abs() < 1e-9, "{m:?}");
    assert!((m.attitude_error_at_deg[1] - back).abs() < 1e-9);
    assert_eq!(m.attitude_error_at_deg[0], 0.0);
    assert!(m.settling_time_s.is_nan());
    assert_eq!(m.control_torque_peak_norm_nm, 0.0);
}

/// A peak node not among the scenario's outputs, or an error time after the
/// end, is refused with the node / time and the scenario named.
#[test]
fn metrics_refuse_unknown_nodes_and_late_times() {
    let st = study(rigid());
    let mut s = Scenario::new(2.0);
    s.name = "short_run".into();
    s.outputs = vec!["vel@paddle:2".into()];
    let setup = st.simulation(s, None).unwrap();
    let spec = MetricsSpec {
        peak_nodes: vec!["acc@paddle:2".into()],
        ..Default::default()
    };
    let e = MetricsSink::new(&spec, &setup).unwrap_err().to_string();
    assert!(
        e.contains("metrics.peak_nodes[0]")
            && e.contains("`acc@paddle:2`")
            && e.contains("short_run")
            && e.contains("vel@paddle:2"),
        "{e}"
    );
    let spec = MetricsSpec {
        error_at_s: vec![1.0, 3.0],
        ..Default::default()
    };
    let e = MetricsSink::new(&spec, &setup).unwrap_err().to_string();
    assert!(
        e.contains("metrics.error_at_s[1]") && e.contains("short_run") && e.contains("2 s"),
        "{e}"
    );
}
