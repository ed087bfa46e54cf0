//! Time integrators: fixed-step classical Runge-Kutta 4 and adaptive
//! Dormand-Prince 5(4) (Hairer, Norsett, Wanner, "Solving ODEs I", II.5) with
//! error control on `atol + rtol |y|`. Both stop exactly on the output times.

use crate::error::{Error, Result};

/// Which integrator, with its settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Classical RK4 with a fixed step, s.
    Rk4 {
        /// Step, s.
        step: f64,
    },
    /// Dormand-Prince 5(4) with error control.
    Dopri5 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
        /// Initial step, s (0: chosen automatically).
        initial_step: f64,
        /// Largest step, s (infinite when 0).
        max_step: f64,
    },
}

/// Work done by an integration.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stats {
    /// Right-hand-side evaluations.
    pub rhs_evaluations: u64,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps (adaptive only).
    pub rejected: u64,
}

/// The system: `ydot = f(t, y)`, with a projection applied after each step
/// (quaternion renormalisation).
pub trait OdeSystem {
    /// Evaluate `dy = f(t, y)`.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<()>;
    /// Project the state after an accepted step (default: nothing).
    fn project(&mut self, _y: &mut [f64]) {}
}

const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// 5th-order minus embedded 4th-order weights.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

fn check_finite(y: &[f64], t: f64) -> Result<()> {
    if let Some(i) = y.iter().position(|x| !x.is_finite()) {
        return Err(Error::numerical(
            "time integration",
            format!("state component {i} became non-finite at t = {t:.6} s (the step is too large for the fastest mode, or the model is unstable)"),
        ));
    }
    Ok(())
}

/// Integrate from `t0` to `t_end`, calling `output(t, y)` at `t0` and every
/// `dt_out` (and at `t_end`); `output` returns `false` to stop early.
/// `progress(t)` is called after each output.
pub fn integrate(
    sys: &mut dyn OdeSystem,
    method: Method,
    y0: &[f64],
    t0: f64,
    t_end: f64,
    dt_out: f64,
    output: &mut dyn FnMut(f64, &[f64]) -> Result<bool>,
) -> Result<Stats> {
    if !(dt_out > 0.0 && t_end >= t0) {
        return Err(Error::invalid(
            "integration",
            format!("bad time span [{t0}, {t_end}] or output interval {dt_out}"),
        ));
    }
    let n = y0.len();
    let mut y = y0.to_vec();
    let mut stats = Stats::default();
    if !output(t0, &y)? {
        return Ok(stats);
    }
    let n_out = ((t_end - t0) / dt_out - 1e-9).ceil().max(0.0) as u64;
    let mut t = t0;
    let mut k: Vec<Vec<f64>> = vec![vec![0.0; n]; 7];
    let mut ytmp = vec![0.0; n];
    let mut h_adapt = 0.0;
    let mut fsal = false;
    for i in 1..=n_out {
        let t_next = (t0 + i as f64 * dt_out).min(t_end);
        match method {
            Method::Rk4 { step } => {
                let m = ((t_next - t) / step - 1e-9).ceil().max(1.0) as u64;
                let h = (t_next - t) / m as f64;
                for s in 0..m {
                    let ts = t + s as f64 * h;
                    rk4_step(sys, ts, h, &mut y, &mut k, &mut ytmp)?;
                    stats.rhs_evaluations += 4;
                    stats.steps += 1;
                    sys.project(&mut y);
                    check_finite(&y, ts + h)?;
                }
                t = t_next;
            }
            Method::Dopri5 {
                rtol,
                atol,
                initial_step,
                max_step,
            } => {
                let hmax = if max_step > 0.0 {
                    max_step
                } else {
                    f64::INFINITY
                };
                if h_adapt == 0.0 {
                    h_adapt = if initial_step > 0.0 {
                        initial_step
                    } else {
                        first_step(sys, t, &y, rtol, atol, &mut k, &mut ytmp, &mut stats)?
                    };
                    fsal = false;
                }
                while t < t_next {
                    let mut h = h_adapt.min(hmax);
                    let last = t + h >= t_next - 1e-12 * t_next.abs().max(1.0);
                    if last {
                        h = t_next - t;
                    }
                    if !fsal {
                        sys.rhs(t, &y, &mut k[0])?;
                        stats.rhs_evaluations += 1;
                    }
                    let err = dopri_stages(sys, t, h, &y, &mut k, &mut ytmp, rtol, atol)?;
                    stats.rhs_evaluations += 6;
                    if err <= 1.0 {
                        t = if last { t_next } else { t + h };
                        std::mem::swap(&mut y, &mut ytmp);
                        sys.project(&mut y);
                        check_finite(&y, t)?;
                        k.swap(0, 6);
                        fsal = true;
                        stats.steps += 1;
                        let fac = if err == 0.0 {
                            5.0
                        } else {
                            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                        };
                        if !last {
                            h_adapt = h * fac;
                        } else {
                            h_adapt = h_adapt.max(h);
                        }
                    } else {
                        stats.rejected += 1;
                        h_adapt = h * (0.9 * err.powf(-0.2)).clamp(0.1, 0.9);
                        fsal = true; // k[0] still valid at (t, y)
                        if h_adapt < 1e-14 * t.abs().max(1.0) {
                            return Err(Error::numerical(
                                "time integration",
                                format!("step size fell to {h_adapt:.3e} s at t = {t:.6} s: the tolerances cannot be met (an unstable or very stiff model)"),
                            ));
                        }
                    }
                }
            }
        }
        if !output(t, &y)? {
            break;
        }
    }
    Ok(stats)
}

fn rk4_step(
    sys: &mut dyn OdeSystem,
    t: f64,
    h: f64,
    y: &mut [f64],
    k: &mut [Vec<f64>],
    ytmp: &mut [f64],
) -> Result<()> {
    let n = y.len();
    sys.rhs(t, y, &mut k[0])?;
    for i in 0..n {
        ytmp[i] = y[i] + 0.5 * h * k[0][i];
    }
    sys.rhs(t + 0.5 * h, ytmp, &mut k[1])?;
    for i in 0..n {
        ytmp[i] = y[i] + 0.5 * h * k[1][i];
    }
    sys.rhs(t + 0.5 * h, ytmp, &mut k[2])?;
    for i in 0..n {
        ytmp[i] = y[i] + h * k[2][i];
    }
    sys.rhs(t + h, ytmp, &mut k[3])?;
    for i in 0..n {
        y[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
    }
    Ok(())
}

/// Stages 2-7 (k[0] given); the 5th-order solution goes to `ynew`; returns the scaled error norm.
#[allow(clippy::too_many_arguments)]
fn dopri_stages(
    sys: &mut dyn OdeSystem,
    t: f64,
    h: f64,
    y: &[f64],
    k: &mut [Vec<f64>],
    ynew: &mut [f64],
    rtol: f64,
    atol: f64,
) -> Result<f64> {
    let n = y.len();
    for s in 1..7 {
        // ynew = y + h sum_j A[s][j] k_j, one contiguous pass per stage
        let (head, tail) = k.split_at_mut(s);
        let ynew = &mut ynew[..n];
        ynew.copy_from_slice(&y[..n]);
        for (j, kj) in head.iter().enumerate() {
            let a = h * A[s][j];
            if a != 0.0 {
                for (yi, ki) in ynew.iter_mut().zip(&kj[..n]) {
                    *yi += a * ki;
                }
            }
        }
        sys.rhs(t + C[s] * h, ynew, &mut tail[0])?;
    }
    // ynew holds the stage-7 argument = the 5th-order solution (FSAL)
    let mut sum = 0.0;
    let (k0, k2, k3, k4, k5, k6) = (
        &k[0][..n],
        &k[2][..n],
        &k[3][..n],
        &k[4][..n],
        &k[5][..n],
        &k[6][..n],
    );
    let ynew = &ynew[..n];
    for i in 0..n {
        // E[1] = 0
        let e =
            E[0] * k0[i] + E[2] * k2[i] + E[3] * k3[i] + E[4] * k4[i] + E[5] * k5[i] + E[6] * k6[i];
        let sc = atol + rtol * y[i].abs().max(ynew[i].abs());
        let r = h * e / sc;
        sum += r * r;
    }
    let err = (sum / n.max(1) as f64).sqrt();
    if !err.is_finite() {
        return Ok(f64::INFINITY);
    }
    Ok(err)
}

#[allow(clippy::too_many_arguments)]
fn first_step(
    sys: &mut dyn OdeSystem,
    t: f64,
    y: &[f64],
    rtol: f64,
    atol: f64,
    k: &mut [Vec<f64>],
    ytmp: &mut [f64],
    stats: &mut Stats,
) -> Result<f64> {
    // Hairer's initial step heuristic
    let n = y.len();
    sys.rhs(t, y, &mut k[0])?;
    stats.rhs_evaluations += 1;
    let sc: Vec<f64> = y.iter().map(|x| atol + rtol * x.abs()).collect();
    let d0 = (y.iter().zip(&sc).map(|(a, s)| (a / s).powi(2)).sum::<f64>() / n as f64).sqrt();
    let d1 = (k[0]
        .iter()
        .zip(&sc)
        .map(|(a, s)| (a / s).powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt();
    // (tolerances near the underflow limit make d0, d1 overflow: fall back to 1e-6 s)
    let h0 = if d0 < 1e-5 || d1 < 1e-5 || !(d0 / d1).is_finite() {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    for i in 0..n {
        ytmp[i] = y[i] + h0 * k[0][i];
    }
    sys.rhs(t + h0, ytmp, &mut k[1])?;
    stats.rhs_evaluations += 1;
    let d2 = (k[1]
        .iter()
        .zip(&k[0])
        .zip(&sc)
        .map(|((a, b), s)| ((a - b) / s).powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt()
        / h0;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(0.2)
    };
    let h = (100.0 * h0).min(h1);
    Ok(if h > 0.0 && h.is_finite() { h } else { h0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y'' = -w^2 y
    struct Osc(f64);
    impl OdeSystem for Osc {
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
            dy[0] = y[1];
            dy[1] = -self.0 * self.0 * y[0];
            Ok(())
        }
    }

    fn run(m: Method) -> (f64, Stats) {
        let mut last = 0.0;
        let st = integrate(
            &mut Osc(2.0),
            m,
            &[1.0, 0.0],
            0.0,
            10.0,
            1.0,
            &mut |_t, y| {
                last = y[0];
                Ok(true)
            },
        )
        .unwrap();
        (last, st)
    }

    #[test]
    fn oscillator_matches_cosine() {
        let exact = (20.0f64).cos();
        let (y, _) = run(Method::Dopri5 {
            rtol: 1e-10,
            atol: 1e-12,
            initial_step: 0.0,
            max_step: 0.0,
        });
        assert!((y - exact).abs() < 1e-8, "{y} vs {exact}");
        // RK4 converges at order 4: halving the step divides the error by ~16
        let (a, _) = run(Method::Rk4 { step: 0.02 });
        let (b, _) = run(Method::Rk4 { step: 0.01 });
        let ratio = (a - exact).abs() / (b - exact).abs();
        assert!((ratio - 16.0).abs() < 1.5, "ratio {ratio}");
    }
}
