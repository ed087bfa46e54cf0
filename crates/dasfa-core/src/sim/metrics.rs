//! Closed-loop metrics of one run, accumulated from its samples without a
//! log ([`MetricsSink`], a [`Sink`]): what a sweep computes per case.
//!
//! With `q = q_NB` the attitude of a sample and `q_T(t)` the controller's
//! target at its time (`[controller] target_quaternion` and `slew`,
//! [`super::PdController::target_at`]; the identity attitude when the
//! scenario has no `[controller]`, the PD's default target), the **attitude
//! error** is the angle of `q_e = q_T^-1 (x) q`,
//! `phi = 2 atan2(|q_e,xyz|, |q_e,w|)` in degrees, in [0, 180]. From it:
//!
//! - **settling time** (s): the time after which `phi` stays within the band
//!   `settle_band_deg` (default [`DEFAULT_SETTLE_BAND_DEG`]): the crossing of
//!   the band, interpolated linearly between the last sample outside it and
//!   the next one; 0 when every sample is inside, NaN when the last sample is
//!   outside (the run has not settled);
//! - **the error at given times** (deg): `phi` interpolated linearly between
//!   the two samples around each time (the sample's value at a sample time;
//!   NaN for a time the run did not reach);
//! - the peak and the final error (deg).
//!
//! Peaks over the samples: `|tau_x|`, `|tau_y|`, `|tau_z|` and `|tau|` of the
//! controller torque about `O` (N m, B, as logged: zero without a
//! controller), the largest drive torque of the driven hinges (N m; NaN
//! without a driven hinge) and, per named node output (one of the
//! scenario's `outputs`), the largest Euclidean norm of its three values
//! (m/s^2 for `acc@NODE`, m/s for `vel@`, rad/s for `rate@`, m for `disp@`).
//! Peaks are over the logged samples: the log interval is the resolution.

use serde::{Deserialize, Serialize};

use super::{Sample, Sink};
use crate::error::{Error, Result};
use nalgebra::{Quaternion, UnitQuaternion};

/// The settling band without `settle_band_deg`, deg (an absolute pointing
/// band: 0.1 deg).
pub const DEFAULT_SETTLE_BAND_DEG: f64 = 0.1;

/// What closed-loop metrics to compute (serde; TOML table `[sweep.metrics]`
/// or `metrics = {...}`; unknown keys are refused, see [`MetricsSpec::from_value`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct MetricsSpec {
    /// Settling band on the attitude error, deg (default
    /// [`DEFAULT_SETTLE_BAND_DEG`]).
    pub settle_band_deg: Option<f64>,
    /// Times at which to report the attitude error, s.
    pub error_at_s: Vec<f64>,
    /// Node output names (as in the scenario's `outputs`, e.g.
    /// "acc@array_py:1012") whose peak magnitude to report.
    pub peak_nodes: Vec<String>,
}

impl MetricsSpec {
    /// The spec of a TOML / JSON value (a table `{ settle_band_deg, error_at_s,
    /// peak_nodes }`), checked ([`MetricsSpec::check`]); errors are
    /// [`Error::Spec`] naming the key (`metrics.error_at_s[1]`) under `prefix`
    /// (e.g. `"sweep.metrics"`; empty for none).
    pub fn from_value(v: toml::Value, prefix: &str) -> Result<MetricsSpec> {
        let key = |k: &str| {
            if prefix.is_empty() {
                k.to_string()
            } else if k.is_empty() {
                prefix.to_string()
            } else {
                format!("{prefix}.{k}")
            }
        };
        let spec: MetricsSpec = crate::model::spec_from(v).map_err(|e| match e {
            Error::Spec { key: k, message } => Error::Spec {
                key: key(&k),
                message,
            },
            e => e,
        })?;
        spec.check().map_err(|e| match e {
            Error::Spec { key: k, message } => Error::Spec {
                key: key(&k),
                message,
            },
            e => e,
        })?;
        Ok(spec)
    }

    /// Check the values (band finite and > 0, times finite and >= 0, node
    /// names not repeated); errors are [`Error::Spec`] naming the key.
    pub fn check(&self) -> Result<()> {
        if let Some(b) = self.settle_band_deg {
            if !(b.is_finite() && b > 0.0) {
                return Err(Error::spec(
                    "settle_band_deg",
                    format!("is {b}, expected a finite number of degrees > 0"),
                ));
            }
        }
        for (i, t) in self.error_at_s.iter().enumerate() {
            if !(t.is_finite() && *t >= 0.0) {
                return Err(Error::spec(
                    format!("error_at_s[{i}]"),
                    format!("is {t}, expected a finite time >= 0 s"),
                ));
            }
        }
        for (i, n) in self.peak_nodes.iter().enumerate() {
            if self.peak_nodes[..i].contains(n) {
                return Err(Error::spec(
                    format!("peak_nodes[{i}]"),
                    format!("`{n}` is named twice"),
                ));
            }
        }
        Ok(())
    }

    /// The settling band, deg (the default when not given).
    pub fn band_deg(&self) -> f64 {
        self.settle_band_deg.unwrap_or(DEFAULT_SETTLE_BAND_DEG)
    }

    /// The column names of [`Metrics::columns`] for this spec, in order
    /// (known before any run, e.g. for a table's schema):
    /// `settling_time_s`, `attitude_error_peak_deg`,
    /// `attitude_error_final_deg`, `attitude_error_deg@{t}s` per time (`t`
    /// as given, Rust's shortest round-trip form: `10`, `2.5`),
    /// `control_torque_peak_x_nm`, `_y_nm`, `_z_nm`, `control_torque_peak_norm_nm`,
    /// `hinge_torque_peak_nm`, `peak_norm:{node output}` per node.
    pub fn column_names(&self) -> Vec<String> {
        let mut c = vec![
            "settling_time_s".to_string(),
            "attitude_error_peak_deg".to_string(),
            "attitude_error_final_deg".to_string(),
        ];
        for t in &self.error_at_s {
            c.push(format!("attitude_error_deg@{t}s"));
        }
        for a in ["x", "y", "z", "norm"] {
            c.push(format!("control_torque_peak_{a}_nm"));
        }
        c.push("hinge_torque_peak_nm".to_string());
        for n in &self.peak_nodes {
            c.push(format!("peak_norm:{n}"));
        }
        c
    }
}

/// The metrics of one run (module doc for the definitions).
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// The spec they were computed for.
    pub spec: MetricsSpec,
    /// Samples seen.
    pub samples: usize,
    /// Time of the last sample, s (NaN without samples).
    pub end_time_s: f64,
    /// Settling time into the band, s (NaN if the run ends outside it).
    pub settling_time_s: f64,
    /// Largest attitude error `phi`, deg.
    pub attitude_error_peak_deg: f64,
    /// `phi` at the last sample, deg.
    pub attitude_error_final_deg: f64,
    /// `phi` at each of `spec.error_at_s`, deg (interpolated; NaN after the last sample).
    pub attitude_error_at_deg: Vec<f64>,
    /// Peak `|tau_x|`, `|tau_y|`, `|tau_z|` of the controller torque, N m.
    pub control_torque_peak_nm: [f64; 3],
    /// Peak `|tau|` of the controller torque, N m.
    pub control_torque_peak_norm_nm: f64,
    /// Peak `|drive torque|` over the driven hinges, N m (NaN without one).
    pub hinge_torque_peak_nm: f64,
    /// Peak Euclidean norm of each of `spec.peak_nodes` (SI unit of its kind).
    pub node_peak: Vec<f64>,
}

impl Metrics {
    /// Flat named scalars for a results table (NaN where undefined), stable
    /// names and order for a given spec ([`MetricsSpec::column_names`]).
    pub fn columns(&self) -> Vec<(String, f64)> {
        let mut v = vec![
            self.settling_time_s,
            self.attitude_error_peak_deg,
            self.attitude_error_final_deg,
        ];
        v.extend(&self.attitude_error_at_deg);
        v.extend(self.control_torque_peak_nm);
        v.push(self.control_torque_peak_norm_nm);
        v.push(self.hinge_torque_peak_nm);
        v.extend(&self.node_peak);
        self.spec.column_names().into_iter().zip(v).collect()
    }
}

/// The attitude error angle of `q` (w, x, y, z) from the target `qt`, deg.
pub fn attitude_error_deg(qt: &UnitQuaternion<f64>, q: [f64; 4]) -> f64 {
    let q = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
    let qe = qt.inverse() * q;
    let v = (qe.i * qe.i + qe.j * qe.j + qe.k * qe.k).sqrt();
    (2.0 * v.atan2(qe.w.abs())).to_degrees()
}

/// A [`Sink`] that accumulates the [`Metrics`] of one run from its samples; no log.
#[derive(Debug, Clone)]
pub struct MetricsSink {
    spec: MetricsSpec,
    band: f64,
    target: Option<super::PdController>,
    /// Index of each peak node in `Sample::nodes` and its name.
    nodes: Vec<(usize, String)>,
    /// Previous sample's (t, phi).
    prev: Option<(f64, f64)>,
    /// Settling time so far (None: outside the band at the last sample).
    settled: Option<f64>,
    m: Metrics,
}

impl MetricsSink {
    /// A sink for the run of `setup` (its scenario's controller target and
    /// node outputs). A node of `spec.peak_nodes` that is not among the
    /// scenario's `outputs`, or an invalid spec, is an error naming it.
    pub fn new(
        spec: &MetricsSpec,
        setup: &crate::workflow::SimulationSetup,
    ) -> Result<MetricsSink> {
        spec.check()
            .map_err(|e| Error::invalid("metrics", e.to_string()))?;
        let sc = &setup.scenario;
        let scen_name = if sc.path.as_os_str().is_empty() {
            format!("scenario `{}`", sc.name)
        } else {
            format!("scenario `{}` ({})", sc.name, sc.path.display())
        };
        let mut nodes = Vec::new();
        for (i, n) in spec.peak_nodes.iter().enumerate() {
            let k = sc.outputs.iter().position(|o| o == n).ok_or_else(|| {
                Error::invalid(
                    format!("metrics.peak_nodes[{i}]"),
                    format!(
                        "node output `{n}` is not among the outputs of {scen_name}: {:?}; add it to its `outputs`",
                        sc.outputs
                    ),
                )
            })?;
            nodes.push((k, n.clone()));
        }
        for (i, t) in spec.error_at_s.iter().enumerate() {
            if *t > sc.duration {
                return Err(Error::invalid(
                    format!("metrics.error_at_s[{i}]"),
                    format!("{t} s is after the end of {scen_name} ({} s)", sc.duration),
                ));
            }
        }
        Ok(MetricsSink {
            band: spec.band_deg(),
            target: sc.controller.clone(),
            nodes,
            prev: None,
            settled: None,
            m: Metrics {
                spec: spec.clone(),
                samples: 0,
                end_time_s: f64::NAN,
                settling_time_s: f64::NAN,
                attitude_error_peak_deg: f64::NAN,
                attitude_error_final_deg: f64::NAN,
                attitude_error_at_deg: vec![f64::NAN; spec.error_at_s.len()],
                control_torque_peak_nm: [0.0; 3],
                control_torque_peak_norm_nm: 0.0,
                hinge_torque_peak_nm: f64::NAN,
                node_peak: vec![0.0; spec.peak_nodes.len()],
            },
            spec: spec.clone(),
        })
    }

    /// The metrics of the samples seen (all NaN / zero without samples).
    pub fn finish(self) -> Metrics {
        let mut m = self.m;
        m.settling_time_s = match (m.samples, self.settled) {
            (0, _) | (_, None) => f64::NAN,
            (_, Some(t)) => t,
        };
        if m.samples == 0 {
            m.control_torque_peak_nm = [f64::NAN; 3];
            m.control_torque_peak_norm_nm = f64::NAN;
            m.node_peak.iter_mut().for_each(|v| *v = f64::NAN);
        }
        m
    }
}

impl Sink for MetricsSink {
    fn sample(&mut self, s: &Sample) -> Result<()> {
        let qt = match &self.target {
            Some(pd) => pd.target_at(s.t).0,
            None => super::PdController::DEFAULT_TARGET,
        };
        let phi = attitude_error_deg(&qt, s.quaternion);
        let m = &mut self.m;
        m.samples += 1;
        m.end_time_s = s.t;
        m.attitude_error_final_deg = phi;
        m.attitude_error_peak_deg = if m.attitude_error_peak_deg.is_nan() {
            phi
        } else {
            m.attitude_error_peak_deg.max(phi)
        };
        // the band: entering it between the previous sample and this one
        let inside = phi <= self.band;
        self.settled = match (inside, self.settled, self.prev) {
            (false, _, _) => None,
            (true, Some(t), _) => Some(t),
            (true, None, None) => Some(s.t),
            (true, None, Some((t0, p0))) => {
                let f = if p0 > phi {
                    ((p0 - self.band) / (p0 - phi)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                Some(t0 + f * (s.t - t0))
            }
        };
        // the error at given times
        for (t, v) in self
            .spec
            .error_at_s
            .iter()
            .zip(&mut m.attitude_error_at_deg)
        {
            if *t == s.t {
                *v = phi;
            } else if let Some((t0, p0)) = self.prev {
                if t0 < *t && *t < s.t {
                    *v = p0 + (phi - p0) * (t - t0) / (s.t - t0);
                }
            }
        }
        self.prev = Some((s.t, phi));
        let tau = s.control_torque;
        for (p, x) in m.control_torque_peak_nm.iter_mut().zip(tau) {
            *p = p.max(x.abs());
        }
        let norm = (tau[0] * tau[0] + tau[1] * tau[1] + tau[2] * tau[2]).sqrt();
        m.control_torque_peak_norm_nm = m.control_torque_peak_norm_nm.max(norm);
        for h in &s.hinges {
            if h.4 == crate::model::HingeKind::Driven {
                let a = h.3.abs();
                m.hinge_torque_peak_nm = if m.hinge_torque_peak_nm.is_nan() {
                    a
                } else {
                    m.hinge_torque_peak_nm.max(a)
                };
            }
        }
        for ((k, name), p) in self.nodes.iter().zip(&mut m.node_peak) {
            let (n, v) = s.nodes.get(*k).ok_or_else(|| {
                Error::invalid(
                    "metrics",
                    format!("the sample at t = {} s has no node output `{name}`", s.t),
                )
            })?;
            debug_assert_eq!(n, name);
            let a = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            *p = p.max(a);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_parses_with_defaults_and_names_bad_keys() {
        let v: toml::Value =
            toml::from_str("error_at_s = [10, 2.5]\npeak_nodes = [\"acc@a:1\"]").unwrap();
        let s = MetricsSpec::from_value(v, "sweep.metrics").unwrap();
        assert_eq!(s.error_at_s, vec![10.0, 2.5]);
        assert_eq!(s.band_deg(), DEFAULT_SETTLE_BAND_DEG);
        assert_eq!(
            s.column_names(),
            [
                "settling_time_s",
                "attitude_error_peak_deg",
                "attitude_error_final_deg",
                "attitude_error_deg@10s",
                "attitude_error_deg@2.5s",
                "control_torque_peak_x_nm",
                "control_torque_peak_y_nm",
                "control_torque_peak_z_nm",
                "control_torque_peak_norm_nm",
                "hinge_torque_peak_nm",
                "peak_norm:acc@a:1",
            ]
        );
        let v: toml::Value = toml::from_str("settle_band = 1.0").unwrap();
        let e = MetricsSpec::from_value(v, "sweep.metrics")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sweep.metrics.settle_band") && e.contains("unknown field"),
            "{e}"
        );
        let v: toml::Value = toml::from_str("error_at_s = [1.0, -2.0]").unwrap();
        let e = MetricsSpec::from_value(v, "sweep.metrics")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sweep.metrics.error_at_s[1]") && e.contains("-2"),
            "{e}"
        );
        let v: toml::Value = toml::from_str("settle_band_deg = 0").unwrap();
        let e = MetricsSpec::from_value(v, "").unwrap_err().to_string();
        assert!(e.contains("`settle_band_deg`"), "{e}");
        let v: toml::Value = toml::from_str("error_at_s = \"x\"").unwrap();
        let e = MetricsSpec::from_value(v, "m").unwrap_err().to_string();
        assert!(e.contains("m.error_at_s"), "{e}");
    }

    #[test]
    fn attitude_error_is_the_rotation_angle_whatever_the_sign() {
        let t = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let q = t * UnitQuaternion::from_axis_angle(&nalgebra::Vector3::y_axis(), 0.25);
        let c = q.quaternion();
        let e = attitude_error_deg(&t, [c.w, c.i, c.j, c.k]);
        assert!((e - 0.25f64.to_degrees()).abs() < 1e-12, "{e}");
        let e = attitude_error_deg(&t, [-c.w, -c.i, -c.j, -c.k]);
        assert!((e - 0.25f64.to_degrees()).abs() < 1e-12, "{e}");
    }
}
