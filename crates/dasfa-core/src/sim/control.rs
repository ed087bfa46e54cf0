//! The built-in quaternion PD attitude controller.
//!
//! With `q` the attitude `q_NB` and `q_T(t)` the target (`q_NT`), the error
//! `q_e = q_T^-1 (x) q` (B relative to the target) gives the error vector
//! `e = 2 sign(q_e,w) q_e,xyz` (rad, B components, the rotation vector for
//! small errors) and the torque about `O`, B components,
//! `tau = sat(-K_p e - K_d (omega - omega_T,B))`, each axis clipped to the
//! torque limit. The target without `target_quaternion` is the identity
//! attitude ([`PdController::DEFAULT_TARGET`], B aligned with N), whatever
//! the initial attitude. A slew turns the target from `q_T(0)` about a fixed axis by
//! `angle (s - sin(2 pi s) / (2 pi))`, `s = (t - start) / duration` in [0, 1]
//! (a cycloid: commanded rate and acceleration start and end at zero).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// A slew of the target attitude.
#[derive(Debug, Clone, PartialEq)]
pub struct Slew {
    /// Unit axis, in the initial target frame `T(0)` (N for the default
    /// identity target).
    pub axis: Vector3<f64>,
    /// Angle, rad.
    pub angle: f64,
    /// Start time, s.
    pub start: f64,
    /// Duration, s.
    pub duration: f64,
}

/// Controller settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PdController {
    /// Proportional gain per axis, N m / rad.
    pub kp: Vector3<f64>,
    /// Derivative gain per axis, N m s / rad.
    pub kd: Vector3<f64>,
    /// Torque limit per axis, N m (infinite when `None`).
    pub torque_limit: Option<f64>,
    /// Target attitude `q_NT` at the start (w, x, y, z);
    /// [`PdController::DEFAULT_TARGET`] unless the scenario gives one.
    pub target: UnitQuaternion<f64>,
    /// Optional slew from `target`.
    pub slew: Option<Slew>,
}

impl PdController {
    /// The target without `target_quaternion`: the identity attitude
    /// `q_NT = [1, 0, 0, 0]` (B aligned with N), for a scenario file and for
    /// the Python module's `controller=` dict alike.
    pub const DEFAULT_TARGET: UnitQuaternion<f64> =
        UnitQuaternion::new_unchecked(Quaternion::new(1.0, 0.0, 0.0, 0.0));

    /// One line for the log metadata (`controller`): law, gains (N m/rad,
    /// N m s/rad), torque limit (N m), target `q_NT` (w, x, y, z) and slew.
    pub fn describe(&self) -> String {
        let v = |x: &Vector3<f64>| format!("[{}, {}, {}]", x.x, x.y, x.z);
        let q = self.target.quaternion();
        let mut s = format!(
            "quaternion_pd kp={} kd={} torque_limit={} target_quaternion=[{}, {}, {}, {}]{}",
            v(&self.kp),
            v(&self.kd),
            self.torque_limit
                .map(|l| l.to_string())
                .unwrap_or_else(|| "none".into()),
            q.w,
            q.i,
            q.j,
            q.k,
            if self.target == Self::DEFAULT_TARGET {
                " (identity, the default)"
            } else {
                ""
            }
        );
        if let Some(sl) = &self.slew {
            s.push_str(&format!(
                " slew axis={} angle_deg={} start={} duration={}",
                v(&sl.axis),
                sl.angle.to_degrees(),
                sl.start,
                sl.duration
            ));
        }
        s
    }

    /// Target attitude and its rate (in the target frame, rad/s) at `t`.
    pub fn target_at(&self, t: f64) -> (UnitQuaternion<f64>, Vector3<f64>) {
        match &self.slew {
            None => (self.target, Vector3::zeros()),
            Some(s) => {
                let (x, r, _) = super::profile::cycloid(t, s.start, s.duration);
                let a = s.angle * x;
                let rate = s.angle * r;
                let ax = nalgebra::Unit::new_normalize(s.axis);
                (
                    self.target * UnitQuaternion::from_axis_angle(&ax, a),
                    ax.into_inner() * rate,
                )
            }
        }
    }

    /// Torque about `O` (B components, N m) at attitude `q` (w, x, y, z) and rate `omega` (rad/s, B).
    pub fn torque(&self, t: f64, q: [f64; 4], omega: &Vector3<f64>) -> Vector3<f64> {
        let q = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
        let (qt, wt) = self.target_at(t);
        let qe = qt.inverse() * q;
        let s = if qe.w < 0.0 { -2.0 } else { 2.0 };
        let e = Vector3::new(qe.i, qe.j, qe.k) * s;
        // target rate in B components: R_BT wt = qe^-1 wt
        let wt_b = qe.inverse_transform_vector(&wt);
        let mut tau = -self.kp.component_mul(&e) - self.kd.component_mul(&(omega - wt_b));
        if let Some(l) = self.torque_limit {
            tau = tau.map(|x| x.clamp(-l, l));
        }
        tau
    }
}
