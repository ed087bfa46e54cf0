//! The built-in quaternion PD attitude controller.
//!
//! With `q` the attitude `q_NB` and `q_T(t)` the target (`q_NT`), the error
//! `q_e = q_T^-1 (x) q` (B relative to the target) gives the error vector
//! `e = 2 sign(q_e,w) q_e,xyz` (rad, B components, the rotation vector for
//! small errors) and the torque about `O`, B components,
//! `tau = sat(-K_p e - K_d (omega - omega_T,B))`, each axis clipped to the
//! torque limit. A slew turns the target from `q_0` about a fixed axis by
//! `angle (s - sin(2 pi s) / (2 pi))`, `s = (t - start) / duration` in [0, 1]
//! (a cycloid: commanded rate and acceleration start and end at zero).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// A slew of the target attitude.
#[derive(Debug, Clone, PartialEq)]
pub struct Slew {
    /// Unit axis, in the initial target frame (= B at the start).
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
    /// Target attitude `q_NT` at the start (w, x, y, z).
    pub target: UnitQuaternion<f64>,
    /// Optional slew from `target`.
    pub slew: Option<Slew>,
}

impl PdController {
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
