//! The one control loop's interface: a [`Controller`] reads a named sensor
//! vector and commands named actuator inputs, continuously (evaluated with
//! every right-hand side) or sampled with a zero-order hold. The built-in
//! quaternion PD ([`Pd`]), a Rust closure ([`FnController`]) and the Python
//! module's callable all drive [`super::Simulation::run_with`].
//!
//! Sensor names (each one number):
//!
//! - `q_w`, `q_x`, `q_y`, `q_z`: attitude `q_NB`;
//! - `omega_x` (= `rate_x`), ...: body rate, rad/s, B; `velocity_x`: velocity
//!   of `O`, m/s, B; `position_x`: position of `O`, m, N; `attitude_x`: the
//!   rotation vector `2 sign(q_w) q_xyz` of `q_NB`, rad;
//! - `hinge_angle:NAME`, `hinge_rate:NAME`: rad, rad/s (free and driven hinges);
//! - `modes:COMPONENT:K`, `mode_rates:COMPONENT:K`: the K-th kept mode (from 1)
//!   of a component, `eta` and `etadot`;
//! - node outputs of the linear model with one axis: `rate_z@truss_module:120`
//!   (a gyro, rad/s, B), `vel_x@NODE` (m/s, B), `disp_y@NODE` (m, B) and, for
//!   sampled controllers only, `acc_x@NODE` (an accelerometer, m/s^2, B).
//!
//! Actuator names: the input channels of the linear model with one axis
//! (`torque_x` about `O`, `force_y`, `hinge_torque:NAME`, `force_z@NODE`,
//! `torque_x@NODE`), N or N m, B components; and, for sampled controllers,
//! `hinge_rate_command:NAME`, the rate of a driven hinge, rad/s, held between
//! samples (a change is a momentum-conserving jump; docs/simulation.md).

use nalgebra::Vector3;

use super::control::PdController;
use crate::error::Result;

/// A controller closing the loop.
pub trait Controller: Send {
    /// The sensors it reads, in the order of `update`'s `sensors` (module docs).
    fn sensors(&self) -> Vec<String>;
    /// The actuator input channels it commands, in the order of `update`'s `actuators`.
    fn actuators(&self) -> Vec<String>;
    /// Sample period, s: `update` is called at `t = 0, h, 2h, ...` and its
    /// command held until the next sample. `None`: continuous, called at every
    /// right-hand-side evaluation (then `update` must be a function of `t`
    /// and the sensors only: the integrator also evaluates rejected steps).
    fn sample_interval(&self) -> Option<f64>;
    /// Compute the actuator values (N, N m) from the sensor values at time `t`, s.
    fn update(&mut self, t: f64, sensors: &[f64], actuators: &mut [f64]) -> Result<()>;
    /// Name for the log metadata.
    fn describe(&self) -> String;
}

/// The PD controller's sensors: attitude quaternion and body rate.
pub const PD_SENSORS: [&str; 7] = ["q_w", "q_x", "q_y", "q_z", "omega_x", "omega_y", "omega_z"];
/// The PD controller's actuators: torque about `O`, B components.
pub const PD_ACTUATORS: [&str; 3] = ["torque_x", "torque_y", "torque_z"];

/// The built-in quaternion PD ([`PdController`]) as a [`Controller`],
/// continuous or sampled.
#[derive(Debug, Clone)]
pub struct Pd {
    /// Gains, limit, target.
    pub pd: PdController,
    /// Sample period, s (`None`: continuous).
    pub sample_interval: Option<f64>,
}

impl Controller for Pd {
    fn sensors(&self) -> Vec<String> {
        PD_SENSORS.iter().map(|s| s.to_string()).collect()
    }
    fn actuators(&self) -> Vec<String> {
        PD_ACTUATORS.iter().map(|s| s.to_string()).collect()
    }
    fn sample_interval(&self) -> Option<f64> {
        self.sample_interval
    }
    #[inline]
    fn update(&mut self, t: f64, s: &[f64], a: &mut [f64]) -> Result<()> {
        let tau = self
            .pd
            .torque(t, [s[0], s[1], s[2], s[3]], &Vector3::new(s[4], s[5], s[6]));
        a[..3].copy_from_slice(tau.as_slice());
        Ok(())
    }
    fn describe(&self) -> String {
        match self.sample_interval {
            None => "quaternion_pd (continuous)".to_string(),
            Some(h) => format!("quaternion_pd (sampled every {h} s, zero-order hold)"),
        }
    }
}

/// A closure `f(t, sensors, actuators)` as a [`Controller`].
pub struct FnController<F> {
    sensors: Vec<String>,
    actuators: Vec<String>,
    interval: Option<f64>,
    f: F,
}

impl<F> FnController<F>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<()> + Send,
{
    /// A controller reading `sensors`, commanding `actuators`, sampled every
    /// `interval` s (`None`: continuous).
    pub fn new(sensors: &[&str], actuators: &[&str], interval: Option<f64>, f: F) -> Self {
        FnController {
            sensors: sensors.iter().map(|s| s.to_string()).collect(),
            actuators: actuators.iter().map(|s| s.to_string()).collect(),
            interval,
            f,
        }
    }
}

impl<F> Controller for FnController<F>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<()> + Send,
{
    fn sensors(&self) -> Vec<String> {
        self.sensors.clone()
    }
    fn actuators(&self) -> Vec<String> {
        self.actuators.clone()
    }
    fn sample_interval(&self) -> Option<f64> {
        self.interval
    }
    fn update(&mut self, t: f64, s: &[f64], a: &mut [f64]) -> Result<()> {
        (self.f)(t, s, a)
    }
    fn describe(&self) -> String {
        "Rust closure".to_string()
    }
}
