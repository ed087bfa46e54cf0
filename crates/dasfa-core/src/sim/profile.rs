//! Time profiles of inputs and driven hinges.

use crate::error::{Error, Result};

/// A scalar input profile `u(t)`.
#[derive(Debug, Clone, PartialEq)]
pub enum Profile {
    /// `u = value`.
    Constant(f64),
    /// `u = value` for `t >= start`, else 0.
    Step {
        /// Level.
        value: f64,
        /// Start time, s.
        start: f64,
    },
    /// `u = value` for `start <= t < start + duration`, else 0.
    Pulse {
        /// Level.
        value: f64,
        /// Start time, s.
        start: f64,
        /// Duration, s.
        duration: f64,
    },
    /// `u = offset + amplitude sin(2 pi f (t - start) + phase)` for `t >= start`, else 0.
    Sine {
        /// Amplitude.
        amplitude: f64,
        /// Frequency, Hz.
        frequency_hz: f64,
        /// Phase, rad.
        phase: f64,
        /// Offset.
        offset: f64,
        /// Start time, s.
        start: f64,
    },
    /// Piecewise-linear through `(times, values)`, held constant outside.
    Table {
        /// Strictly increasing times, s.
        times: Vec<f64>,
        /// Values.
        values: Vec<f64>,
    },
}

impl Profile {
    /// Check a table: equal lengths, at least one point, strictly increasing times.
    pub fn table(times: Vec<f64>, values: Vec<f64>, what: &str) -> Result<Profile> {
        if times.is_empty() || times.len() != values.len() {
            return Err(Error::invalid(
                what,
                format!(
                    "table has {} times and {} values; need equal, non-zero lengths",
                    times.len(),
                    values.len()
                ),
            ));
        }
        if times
            .windows(2)
            .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
            || !times.iter().chain(&values).all(|x| x.is_finite())
        {
            return Err(Error::invalid(
                what,
                "table times must be finite and strictly increasing",
            ));
        }
        Ok(Profile::Table { times, values })
    }

    /// `u(t)`.
    pub fn value(&self, t: f64) -> f64 {
        match self {
            Profile::Constant(v) => *v,
            Profile::Step { value, start } => {
                if t >= *start {
                    *value
                } else {
                    0.0
                }
            }
            Profile::Pulse {
                value,
                start,
                duration,
            } => {
                if t >= *start && t < start + duration {
                    *value
                } else {
                    0.0
                }
            }
            Profile::Sine {
                amplitude,
                frequency_hz,
                phase,
                offset,
                start,
            } => {
                if t >= *start {
                    offset
                        + amplitude
                            * (2.0 * std::f64::consts::PI * frequency_hz * (t - start) + phase)
                                .sin()
                } else {
                    0.0
                }
            }
            Profile::Table { times, values } => table_at(times, values, t).0,
        }
    }
}

impl Profile {
    /// The times where `u` or its slope jumps, s (a step's start, a
    /// pulse's edges, a sine's start, a table's knots), appended to `out`.
    pub fn breakpoints(&self, out: &mut Vec<f64>) {
        match self {
            Profile::Constant(_) => {}
            Profile::Step { start, .. } | Profile::Sine { start, .. } => out.push(*start),
            Profile::Pulse {
                start, duration, ..
            } => out.extend([*start, start + duration]),
            Profile::Table { times, .. } => out.extend(times),
        }
    }
}

/// Piecewise-linear value and slope at `t`.
pub fn table_at(times: &[f64], values: &[f64], t: f64) -> (f64, f64) {
    let n = times.len();
    if n == 0 {
        return (0.0, 0.0);
    }
    if t <= times[0] {
        return (values[0], 0.0);
    }
    if t >= times[n - 1] {
        return (values[n - 1], 0.0);
    }
    let k = times.partition_point(|x| *x <= t).clamp(1, n - 1);
    let (t0, t1, v0, v1) = (times[k - 1], times[k], values[k - 1], values[k]);
    let s = (v1 - v0) / (t1 - t0);
    (v0 + s * (t - t0), s)
}

/// The cycloidal ramp from 0 to 1 over `[start, start + duration]`:
/// value, rate (1/s) and acceleration (1/s^2) at `t`; all continuous.
pub fn cycloid(t: f64, start: f64, duration: f64) -> (f64, f64, f64) {
    if duration <= 0.0 {
        return (if t >= start { 1.0 } else { 0.0 }, 0.0, 0.0);
    }
    let s = ((t - start) / duration).clamp(0.0, 1.0);
    let tp = 2.0 * std::f64::consts::PI;
    (
        s - (tp * s).sin() / tp,
        (1.0 - (tp * s).cos()) / duration,
        tp * (tp * s).sin() / (duration * duration),
    )
}

/// A driven hinge's prescribed motion.
#[derive(Debug, Clone, PartialEq)]
pub enum HingeProfile {
    /// `theta = theta0 + rate t`, rad and rad/s.
    Rate {
        /// Angle at t = 0, rad.
        theta0: f64,
        /// Rate, rad/s.
        rate: f64,
    },
    /// A smooth turn by `angle` rad along a cycloid:
    /// `theta = theta0 + angle (s - sin(2 pi s) / (2 pi))`, `s = (t - start) / duration`
    /// clamped to [0, 1]: rate and acceleration are continuous and zero at both ends.
    Slew {
        /// Angle at the start, rad.
        theta0: f64,
        /// Turn, rad.
        angle: f64,
        /// Start time, s.
        start: f64,
        /// Duration, s.
        duration: f64,
    },
    /// Piecewise-linear angle table (rad); the rate is piecewise constant and
    /// the acceleration zero between knots.
    Table {
        /// Strictly increasing times, s.
        times: Vec<f64>,
        /// Angles, rad.
        angles: Vec<f64>,
    },
}

impl HingeProfile {
    /// `(theta, thetadot, thetaddot)` at `t`.
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        match self {
            HingeProfile::Rate { theta0, rate } => (theta0 + rate * t, *rate, 0.0),
            HingeProfile::Table { times, angles } => {
                let (a, r) = table_at(times, angles, t);
                (a, r, 0.0)
            }
            HingeProfile::Slew {
                theta0,
                angle,
                start,
                duration,
            } => {
                let (a, r, acc) = cycloid(t, *start, *duration);
                (theta0 + angle * a, angle * r, angle * acc)
            }
        }
    }
}

impl HingeProfile {
    /// The times where the prescribed motion's acceleration (a slew's ends)
    /// or rate (a table's knots) jumps, s, appended to `out`.
    pub fn breakpoints(&self, out: &mut Vec<f64>) {
        match self {
            HingeProfile::Rate { .. } => {}
            HingeProfile::Slew {
                start, duration, ..
            } => out.extend([*start, start + duration]),
            HingeProfile::Table { times, .. } => out.extend(times),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles() {
        assert_eq!(
            Profile::Step {
                value: 2.0,
                start: 1.0
            }
            .value(0.5),
            0.0
        );
        assert_eq!(
            Profile::Pulse {
                value: 2.0,
                start: 1.0,
                duration: 1.0
            }
            .value(1.5),
            2.0
        );
        assert_eq!(
            Profile::Pulse {
                value: 2.0,
                start: 1.0,
                duration: 1.0
            }
            .value(2.0),
            0.0
        );
        let t = Profile::table(vec![0.0, 2.0], vec![0.0, 4.0], "t").unwrap();
        assert!((t.value(0.5) - 1.0).abs() < 1e-15);
        assert_eq!(t.value(5.0), 4.0);
        assert!(Profile::table(vec![1.0, 1.0], vec![0.0, 1.0], "t").is_err());
    }
}
