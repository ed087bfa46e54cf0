//! Time integrators: fixed-step classical Runge-Kutta 4, adaptive
//! Dormand-Prince 5(4) (Hairer, Norsett, Wanner, "Solving ODEs I", II.5) and
//! the adaptive Rosenbrock-W method ROS34PW2 (Rang and Angermann, BIT 45
//! (2005) 761-787: 4 stages, order 3, embedded order 2, L-stable, stiffly
//! accurate), linearly implicit on the system's stiff linear part
//! ([`OdeSystem::prepare_implicit`]). The adaptive methods control the error
//! on `atol + rtol |y|`, stop with an error below a minimum step or past a
//! step budget. rk4 and dopri5 stop exactly on the output times; rosw steps
//! across them and gives the output from a cubic Hermite dense output (`y`
//! and `f` at both ends of the step, which it has anyway), except after an
//! output at which the inputs changed (a sampled controller's samples are
//! discontinuities: there its steps end on the output times too).

use crate::error::{Error, Result};

/// Which integrator, with its settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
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
    /// Rosenbrock-W ROS34PW2 with error control: each stage solves
    /// `(I - gamma h J) u = ...` with the system's approximate Jacobian `J` of
    /// its stiff linear part, so the step follows the requested accuracy,
    /// not the stability limit of the stiffest mode.
    Rosw {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
        /// Initial step, s (0: chosen automatically).
        initial_step: f64,
        /// Largest step, s (infinite when 0).
        max_step: f64,
    },
    /// Exponential Runge-Kutta (Hochbruck and Ostermann, SIAM J. Numer.
    /// Anal. 43 (2005) 1069-1090, their 5-stage method of stiff order 4)
    /// with an embedded order-3 solution for the error control: the
    /// system's linear modal part ([`OdeSystem::exponential_blocks`]) is
    /// propagated exactly (closed-form 2 x 2 exponential and phi functions
    /// per mode), the rest of `f` explicitly, so the step follows the
    /// accuracy of the slow remainder, not the frequency of the modes.
    Expo {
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

impl Integrator {
    /// The method and its settings in one line, as the log metadata names it
    /// (`rk4 step=0.01`, `dopri5 rtol=1e-8 atol=1e-10`, `rosw (ROS34PW2) rtol=... atol=...`,
    /// `expo (exponential RK 4(3), ...) rtol=... atol=...`).
    pub fn describe(&self) -> String {
        match *self {
            Integrator::Rk4 { step } => format!("rk4 step={step}"),
            Integrator::Dopri5 { rtol, atol, .. } => format!("dopri5 rtol={rtol} atol={atol}"),
            Integrator::Rosw { rtol, atol, .. } => {
                format!("rosw (ROS34PW2 Rosenbrock-W) rtol={rtol} atol={atol}")
            }
            Integrator::Expo { rtol, atol, .. } => {
                format!("expo (exponential RK 4(3), modal part exact) rtol={rtol} atol={atol}")
            }
        }
    }
}

/// Limits of the adaptive integrators: the run stops with an error when
/// the step falls below `min_step_factor * max(1, |t_end|)` s or after
/// `max_steps` steps (accepted plus rejected).
pub const MAX_STEPS: u64 = 20_000_000;
/// See [`MAX_STEPS`].
pub const MIN_STEP_FACTOR: f64 = 1e-12;

/// Work done by an integration.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stats {
    /// Right-hand-side evaluations.
    pub rhs_evaluations: u64,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps (adaptive only).
    pub rejected: u64,
    /// Preparations of the implicit solve (`rosw`: one per step-size
    /// change) or of the modal basis (`expo`: one per refresh).
    pub factorizations: u64,
}

impl std::ops::AddAssign for Stats {
    fn add_assign(&mut self, o: Stats) {
        self.rhs_evaluations += o.rhs_evaluations;
        self.steps += o.steps;
        self.rejected += o.rejected;
        self.factorizations += o.factorizations;
    }
}

/// The system: `ydot = f(t, y)`, with a projection applied after each step
/// (quaternion renormalisation) and, for the linearly implicit method, an
/// approximate Jacobian `J` of its stiff part.
pub trait OdeSystem {
    /// Evaluate `dy = f(t, y)`.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<()>;
    /// Project the state after an accepted step (default: nothing).
    fn project(&mut self, _y: &mut [f64]) {}
    /// Prepare solves with `I - g J` at `(t, y)` (`g = gamma h`, s), `J` any
    /// approximation of `df/dy` (a W-method keeps its order for any `J`; a
    /// good one keeps it stable at long steps). Default: `J = 0`.
    fn prepare_implicit(&mut self, _t: f64, _y: &[f64], _g: f64) -> Result<()> {
        Ok(())
    }
    /// Solve `(I - g J) x = r` in place, with the `g` and `J` of the last
    /// [`OdeSystem::prepare_implicit`]. Default (`J = 0`): `x = r`.
    fn solve_implicit(&mut self, _r: &mut [f64]) -> Result<()> {
        Ok(())
    }
    /// The times where `f` jumps (an input's step or pulse edge, a table's
    /// knot), s, increasing. The adaptive methods end a step on each and
    /// start the next there, instead of stepping across it by rejections;
    /// the step that ends on one sees `f` from the left (its last stages are
    /// evaluated at the time just below), the next from the right. Default:
    /// none.
    fn breakpoints(&self) -> &[f64] {
        &[]
    }
    /// Prepare the linear part of `expo` at `(t, y)`: the system may keep
    /// its modal basis from an earlier call or form it anew (e.g. when the
    /// mass matrix has changed enough); `true` when it was formed anew (the
    /// integrator then takes [`OdeSystem::exponential_blocks`] again).
    /// Default: no linear part (`expo` is then the explicit Runge-Kutta
    /// method under it), `false`.
    fn prepare_exponential(&mut self, _t: f64, _y: &[f64]) -> Result<bool> {
        Ok(false)
    }
    /// The length of the exponential coordinates `z` (default: the state's, `n`).
    fn exponential_dim(&self, n: usize) -> usize {
        n
    }
    /// The linear part in the exponential coordinates `z`: each block is
    /// `z[p]' = z[v]`, `z[v]' = -omega^2 z[p] - damping z[v]`; the entries
    /// of `z` in no block have no linear part. Default: none.
    fn exponential_blocks(&self) -> &[ModalBlock] {
        &[]
    }
    /// `z` of the state `y` (`state`: with the system's offset, e.g. the
    /// springs' neutral positions) or of a derivative / difference (linear,
    /// no offset). Default: `z = y`.
    fn to_exponential(&mut self, y: &[f64], z: &mut [f64], _state: bool) {
        z.copy_from_slice(y);
    }
    /// The inverse of [`OdeSystem::to_exponential`]. Default: `y = z`.
    fn back_from_exponential(&mut self, z: &[f64], y: &mut [f64], _state: bool) {
        y.copy_from_slice(z);
    }
}

/// One mode of the linear part of [`Integrator::Expo`] in exponential
/// coordinates `z`: `z[p]' = z[v]`, `z[v]' = -omega^2 z[p] - damping z[v]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModalBlock {
    /// Index of the modal coordinate in `z`.
    pub p: usize,
    /// Index of its rate in `z`.
    pub v: usize,
    /// Natural frequency, rad/s (0: a rigid or free motion).
    pub omega: f64,
    /// Damping coefficient `2 zeta omega`, 1/s (the method keeps at most
    /// `zeta = 0.9` in the linear part, the excess goes to the remainder).
    pub damping: f64,
}

/// The next breakpoint after `t` (`INFINITY`: none); `ib` is the index of
/// the first breakpoint not yet passed, moved on as `t` advances.
fn next_breakpoint(bp: &[f64], ib: &mut usize, t: f64) -> f64 {
    let eps = 1e-12 * t.abs().max(1.0);
    while *ib < bp.len() && bp[*ib] <= t + eps {
        *ib += 1;
    }
    bp.get(*ib).copied().unwrap_or(f64::INFINITY)
}

/// An adaptive step from `t` of at most `h` that does not pass `stop` or
/// the next breakpoint `tb` (a breakpoint within rounding of `stop` is taken
/// as `stop`).
struct Bounded {
    /// The step, s.
    h: f64,
    /// Whether it ends on `end` (shortened to reach it).
    last: bool,
    /// `stop` or `tb`, whichever comes first, s.
    end: f64,
    /// The latest time its stages may be evaluated at: `end` from the left
    /// when the step ends on a breakpoint, else `INFINITY`.
    tlim: f64,
}

fn bounded_step(t: f64, h: f64, stop: f64, tb: f64) -> Bounded {
    let eps = 1e-12 * stop.abs().max(1.0);
    let (end, tlim) = if tb > stop + eps {
        (stop, f64::INFINITY)
    } else if tb >= stop - eps {
        (stop, stop.next_down())
    } else {
        (tb, tb.next_down())
    };
    let last = t + h >= end - 1e-12 * end.abs().max(1.0);
    Bounded {
        h: if last { end - t } else { h },
        last,
        end,
        tlim: if last { tlim } else { f64::INFINITY },
    }
}

/// What the output callback of [`integrate_with`] tells the integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    Continue,
    /// Go on; the system's inputs changed at this output time (a sampled
    /// controller's new command), so no derivative from before is reused.
    /// The step size is kept: no restart.
    InputChanged,
    /// Stop here.
    Stop,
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
pub fn integrate(
    sys: &mut dyn OdeSystem,
    method: Integrator,
    y0: &[f64],
    t0: f64,
    t_end: f64,
    dt_out: f64,
    output: &mut dyn FnMut(f64, &[f64]) -> Result<bool>,
) -> Result<Stats> {
    integrate_with(sys, method, y0, t0, t_end, dt_out, &mut |t, y| {
        Ok(if output(t, &*y)? {
            Flow::Continue
        } else {
            Flow::Stop
        })
    })
}

/// [`integrate`] with an output callback that can also say the system's
/// inputs changed at the output time ([`Flow::InputChanged`]: a sampled
/// controller). The adaptive step size carries over output times; only the
/// derivative at the output time is evaluated anew after an input change.
/// With [`Flow::InputChanged`] the callback may also change the state it is
/// given (a jump at the output time, e.g. a driven hinge's new commanded
/// rate); the integration goes on from the changed state. Changes with
/// another flow are not kept.
pub fn integrate_with(
    sys: &mut dyn OdeSystem,
    method: Integrator,
    y0: &[f64],
    t0: f64,
    t_end: f64,
    dt_out: f64,
    output: &mut dyn FnMut(f64, &mut [f64]) -> Result<Flow>,
) -> Result<Stats> {
    if !(dt_out > 0.0 && t_end >= t0 && dt_out.is_finite() && t_end.is_finite()) {
        return Err(Error::invalid(
            "integration",
            format!("bad time span [{t0}, {t_end}] or output interval {dt_out}"),
        ));
    }
    let n = y0.len();
    let mut y = y0.to_vec();
    let mut stats = Stats::default();
    let mut fsal = false;
    let mut stop_rosw = match output(t0, &mut y)? {
        Flow::Stop => return Ok(stats),
        Flow::InputChanged => true,
        Flow::Continue => false,
    };
    let n_out = ((t_end - t0) / dt_out - 1e-9).ceil().max(0.0) as u64;
    let mut t = t0;
    let mut k: Vec<Vec<f64>> = vec![vec![0.0; n]; 7];
    let mut ytmp = vec![0.0; n];
    let mut h_adapt = 0.0;
    let h_min = MIN_STEP_FACTOR * t_end.abs().max(t0.abs()).max(1.0);
    let mut ros = match method {
        Integrator::Rosw { .. } => Some(RosState::new(n)),
        _ => None,
    };
    let mut expo = match method {
        Integrator::Expo { .. } => Some(ExpState::new()),
        _ => None,
    };
    let mut yout = vec![0.0; n];
    let mut ib = 0;
    for i in 1..=n_out {
        let t_next = (t0 + i as f64 * dt_out).min(t_end);
        match method {
            Integrator::Rk4 { step } => {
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
            Integrator::Dopri5 {
                rtol,
                atol,
                initial_step,
                max_step,
            } => {
                let start = AdaptiveStart {
                    rtol,
                    atol,
                    initial_step,
                    max_step,
                    order: 5,
                };
                let (hmax, started) =
                    start.step(sys, t, &y, &mut h_adapt, &mut k, &mut ytmp, &mut stats)?;
                if started {
                    fsal = false;
                }
                while t < t_next {
                    let tb = next_breakpoint(sys.breakpoints(), &mut ib, t);
                    let Bounded { h, last, end, tlim } =
                        bounded_step(t, h_adapt.min(hmax), t_next, tb);
                    if !fsal {
                        sys.rhs(t, &y, &mut k[0])?;
                        stats.rhs_evaluations += 1;
                    }
                    let err = dopri_stages(sys, t, h, &y, &mut k, &mut ytmp, rtol, atol, tlim)?;
                    stats.rhs_evaluations += 6;
                    if err <= 1.0 {
                        t = if last { end } else { t + h };
                        std::mem::swap(&mut y, &mut ytmp);
                        sys.project(&mut y);
                        check_finite(&y, t)?;
                        k.swap(0, 6);
                        // the last stage saw f from the left of a breakpoint
                        fsal = tlim == f64::INFINITY;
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
                    }
                    check_limits(h_adapt, h_min, t, t0, t_end, &y, &stats, "dopri5")?;
                }
            }
            Integrator::Rosw {
                rtol,
                atol,
                initial_step,
                max_step,
            }
            | Integrator::Expo {
                rtol,
                atol,
                initial_step,
                max_step,
            } => {
                let run = EmbeddedRun {
                    rtol,
                    atol,
                    initial_step,
                    max_step,
                    // steps cross output times (dense output) unless the
                    // inputs changed at the last output (a sampled
                    // controller: its samples are discontinuities) or the
                    // run ends
                    stop_at: if stop_rosw || i == n_out {
                        t_next
                    } else {
                        t_end
                    },
                    t_next,
                    limits: (h_min, t0, t_end),
                };
                let state = (t, &mut y, &mut ytmp);
                t = match (ros.as_mut(), expo.as_mut()) {
                    (Some(rs), _) => {
                        run.steps(rs, sys, state, &mut h_adapt, &mut k, &mut ib, &mut stats)?
                    }
                    (None, Some(es)) => {
                        run.steps(es, sys, state, &mut h_adapt, &mut k, &mut ib, &mut stats)?
                    }
                    (None, None) => unreachable!("the rosw / expo state is made with the method"),
                };
            }
        }
        let beyond = t > t_next + 1e-12 * t_next.abs().max(1.0);
        if beyond {
            // rosw or expo stepped past the output time: their dense output there
            if let Some(rs) = ros.as_ref() {
                rs.interpolate(t, &y, t_next, &mut yout);
            } else if let Some(es) = expo.as_mut() {
                es.interpolate(sys, t_next, &mut yout);
            }
            sys.project(&mut yout);
        }
        let flow = if beyond {
            output(t_next, &mut yout)?
        } else {
            output(t, &mut y)?
        };
        match flow {
            Flow::Stop => break,
            Flow::InputChanged => {
                fsal = false;
                stop_rosw = true;
                if let Some(rs) = ros.as_mut() {
                    rs.f0_t = f64::NAN;
                }
                if beyond {
                    // the system changed at the output time: restart there
                    t = t_next;
                    y.copy_from_slice(&yout);
                }
            }
            Flow::Continue => stop_rosw = false,
        }
    }
    Ok(stats)
}

/// The step-size settings of an adaptive method (dopri5: order 5, rosw: 3).
struct AdaptiveStart {
    rtol: f64,
    atol: f64,
    initial_step: f64,
    max_step: f64,
    order: i32,
}

/// The one-step states of the embedded adaptive methods (rosw, expo) as
/// their common step loop ([`EmbeddedRun::steps`]) drives them.
trait EmbeddedStep {
    /// The order of the local error estimate: the step changes by
    /// `err^(-1 / ORDER)`.
    const ORDER: f64;
    /// The method's name in error messages.
    const NAME: &'static str;
    /// One step of `h` from `(t, y)` into `ynew`; the scaled error norm.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        h: f64,
        y: &[f64],
        ynew: &mut [f64],
        rtol: f64,
        atol: f64,
        tlim: f64,
        stats: &mut Stats,
    ) -> Result<f64>;
    /// The step from `(t, y)` to `(t1, y1)` (projected, finite) was accepted.
    #[allow(clippy::too_many_arguments)]
    fn accept(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        y: &[f64],
        t1: f64,
        y1: &[f64],
        tlim: f64,
        stats: &mut Stats,
    ) -> Result<()>;
}

impl EmbeddedStep for RosState {
    const ORDER: f64 = 3.0;
    const NAME: &'static str = "rosw";

    /// One step of `h` from `(t, y)` into `ynew`; the scaled error norm.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        h: f64,
        y: &[f64],
        ynew: &mut [f64],
        rtol: f64,
        atol: f64,
        tlim: f64,
        stats: &mut Stats,
    ) -> Result<f64> {
        let n = y.len();
        let g = ROS_GAMMA * h;
        // the system decides whether its Jacobian is still good; the shift
        // changes with the step
        // (a relative change below 1e-9, the rounding of evened steps, is
        // the same matrix for a W-method)
        if (g / self.g - 1.0).abs() > 1e-9 {
            sys.prepare_implicit(t, y, g)?;
            stats.factorizations += 1;
            self.g = g;
        }
        for i in 0..4 {
            let (done, rest) = self.u.split_at_mut(i);
            let ui = &mut rest[0];
            ynew[..n].copy_from_slice(&y[..n]);
            for (j, uj) in done.iter().enumerate() {
                let a = self.a[i][j];
                if a != 0.0 {
                    for (yi, x) in ynew.iter_mut().zip(&uj[..n]) {
                        *yi += a * x;
                    }
                }
            }
            let f = if i == 0 {
                // f(t, y): kept from the previous step's end when it is there
                if self.f0_t.to_bits() != t.to_bits() {
                    sys.rhs(t, ynew, &mut self.f0)?;
                    stats.rhs_evaluations += 1;
                    self.f0_t = t;
                }
                &self.f0
            } else {
                sys.rhs((t + self.ci[i] * h).min(tlim), ynew, &mut self.f)?;
                stats.rhs_evaluations += 1;
                &self.f
            };
            for (o, x) in ui.iter_mut().zip(f) {
                *o = g * x;
            }
            for (j, uj) in done.iter().enumerate() {
                let c = g * self.c[i][j] / h;
                for (o, x) in ui.iter_mut().zip(&uj[..n]) {
                    *o += c * x;
                }
            }
            sys.solve_implicit(ui)?;
        }
        let mut sum = 0.0;
        for i in 0..n {
            let mut d = 0.0;
            let mut e = 0.0;
            for s in 0..4 {
                d += self.m[s] * self.u[s][i];
                e += (self.m[s] - self.mhat[s]) * self.u[s][i];
            }
            ynew[i] = y[i] + d;
            let sc = atol + rtol * y[i].abs().max(ynew[i].abs());
            let r = e / sc;
            sum += r * r;
        }
        let err = (sum / n.max(1) as f64).sqrt();
        Ok(if err.is_finite() { err } else { f64::INFINITY })
    }

    /// After an accepted step from `(t, y)` to `(t1, y1)` (`y1` projected):
    /// keep `(t, y, f0)` for the dense output and evaluate `f(t1, y1)`, the
    /// next step's first stage (no extra evaluation over the run). A step
    /// that ended on a breakpoint (`tlim < t1`) takes the end slope from the
    /// left (at `tlim`), and the next step evaluates its first stage anew.
    #[allow(clippy::too_many_arguments)]
    fn accept(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        y: &[f64],
        t1: f64,
        y1: &[f64],
        tlim: f64,
        stats: &mut Stats,
    ) -> Result<()> {
        self.tp = t;
        self.yp.copy_from_slice(y);
        std::mem::swap(&mut self.fp, &mut self.f0);
        let te = t1.min(tlim);
        sys.rhs(te, y1, &mut self.f0)?;
        stats.rhs_evaluations += 1;
        self.f0_t = te;
        Ok(())
    }
}

impl EmbeddedStep for ExpState {
    const ORDER: f64 = 4.0;
    const NAME: &'static str = "expo";

    /// One step of `h` from `(t, y)` into `ynew`; the scaled error norm.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        h: f64,
        y: &[f64],
        ynew: &mut [f64],
        rtol: f64,
        atol: f64,
        tlim: f64,
        stats: &mut Stats,
    ) -> Result<f64> {
        let n = y.len();
        if !self.start_valid {
            if sys.prepare_exponential(t, y)? || self.nz == 0 {
                self.take_blocks(sys, n);
                stats.factorizations += 1;
            }
            let mut z0 = std::mem::take(&mut self.z0);
            sys.to_exponential(y, &mut z0, true);
            self.z0 = z0;
            self.stage(sys, t, 0, Some(y), stats)?;
            self.start_valid = true;
        }
        self.set_step(h);
        self.t_step = t;
        self.h_step = h;
        let ts = |i: usize| (t + EXP_C[i] * h).min(tlim);
        // the stages: U_i from z0 (source 0) and G_j (source j + 1)
        let stages: [&[(usize, usize)]; 4] = [
            &[(X_EH, 0), (X_A21, 1)],
            &[(X_EH, 0), (X_A31, 1), (X_A32, 2)],
            &[(X_E1, 0), (X_A41, 1), (X_A42, 2), (X_A42, 3)],
            &[(X_EH, 0), (X_A51, 1), (X_A52, 2), (X_A52, 3), (X_A54, 4)],
        ];
        for (i, terms) in stages.iter().enumerate() {
            let mut u = std::mem::take(&mut self.u);
            self.combine_sources(terms, &mut u);
            self.u = u;
            self.stage(sys, ts(i + 1), i + 1, None, stats)?;
        }
        let mut z1 = std::mem::take(&mut self.z1);
        self.combine_sources(&[(X_E1, 0), (X_B1, 1), (X_B4, 4), (X_B5, 5)], &mut z1);
        sys.back_from_exponential(&z1, ynew, true);
        // the error: 2 h phi_3(hA) (G_2 + G_3 - 2 G_5), in y
        let mut d = std::mem::take(&mut self.u);
        for (((o, a), b), c) in d.iter_mut().zip(&self.g[1]).zip(&self.g[2]).zip(&self.g[4]) {
            *o = a + b - 2.0 * c;
        }
        self.combine(&[(X_EST, &d)], &mut z1);
        self.u = d;
        sys.back_from_exponential(&z1, &mut self.ys, false);
        self.z1 = z1;
        let mut sum = 0.0;
        for i in 0..n {
            let sc = atol + rtol * y[i].abs().max(ynew[i].abs());
            let r = self.ys[i] / sc;
            sum += r * r;
        }
        let err = (sum / n.max(1) as f64).sqrt();
        Ok(if err.is_finite() { err } else { f64::INFINITY })
    }

    fn accept(
        &mut self,
        _sys: &mut dyn OdeSystem,
        _t: f64,
        _y: &[f64],
        _t1: f64,
        _y1: &[f64],
        _tlim: f64,
        _stats: &mut Stats,
    ) -> Result<()> {
        // the next step starts from its own `y` (projected, and perhaps
        // changed by an output): `z0` and `G_1` are formed anew there
        self.start_valid = false;
        Ok(())
    }
}

/// One output interval of an embedded adaptive method: its tolerances and
/// step limits, where its steps must stop (`stop_at`) and the output time
/// `t_next` they run to, s; `limits` = (`h_min`, `t0`, `t_end`) for
/// [`check_limits`].
struct EmbeddedRun {
    rtol: f64,
    atol: f64,
    initial_step: f64,
    max_step: f64,
    stop_at: f64,
    t_next: f64,
    limits: (f64, f64, f64),
}

impl EmbeddedRun {
    /// Step `st` from `(t, y)` (`ytmp` scratch) until `t_next` is reached
    /// or passed; `h_adapt` is the step carried from interval to interval.
    /// Steps end on breakpoints and on `stop_at`, are evened within 16
    /// steps of it ([`even_step`]), and are kept while they would change by
    /// less than 20 % (a method's factorisation or coefficients are then
    /// reused). Returns the time reached.
    #[allow(clippy::too_many_arguments)]
    fn steps<S: EmbeddedStep>(
        &self,
        st: &mut S,
        sys: &mut dyn OdeSystem,
        (mut t, y, ytmp): (f64, &mut Vec<f64>, &mut Vec<f64>),
        h_adapt: &mut f64,
        k: &mut [Vec<f64>],
        ib: &mut usize,
        stats: &mut Stats,
    ) -> Result<f64> {
        let (rtol, atol, t_next) = (self.rtol, self.atol, self.t_next);
        let (h_min, t0, t_end) = self.limits;
        let start = AdaptiveStart {
            rtol,
            atol,
            initial_step: self.initial_step,
            max_step: self.max_step,
            order: S::ORDER as i32,
        };
        let (hmax, _) = start.step(sys, t, y, h_adapt, k, ytmp, stats)?;
        let expo = -1.0 / S::ORDER;
        while t < t_next - 1e-12 * t_next.abs().max(1.0) {
            let tb = next_breakpoint(sys.breakpoints(), ib, t);
            let Bounded { h, last, end, tlim } =
                bounded_step(t, h_adapt.min(hmax), self.stop_at, tb);
            let h = if last { h } else { even_step(end - t, h) };
            let err = st.step(sys, t, h, y, ytmp, rtol, atol, tlim, stats)?;
            if err <= 1.0 {
                let t1 = if last { end } else { t + h };
                sys.project(ytmp);
                check_finite(ytmp, t1)?;
                st.accept(sys, t, y, t1, ytmp, tlim, stats)?;
                t = t1;
                std::mem::swap(y, ytmp);
                stats.steps += 1;
                let fac = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(expo)).clamp(0.2, 5.0)
                };
                let h_new = if (0.9..=1.2).contains(&fac) {
                    h
                } else {
                    h * fac
                };
                if !last {
                    *h_adapt = h_new;
                } else {
                    *h_adapt = h_adapt.max(h_new);
                }
            } else {
                stats.rejected += 1;
                *h_adapt = h * (0.9 * err.powf(expo)).clamp(0.1, 0.9);
            }
            check_limits(*h_adapt, h_min, t, t0, t_end, y, stats, S::NAME)?;
        }
        Ok(t)
    }
}

impl AdaptiveStart {
    /// The largest step, s (`max_step <= 0`: none) and, when `h` is still 0
    /// (the run's start), `h` set to the first step: `initial_step` when
    /// given, else estimated ([`first_step`]); `true` when it was set.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &self,
        sys: &mut dyn OdeSystem,
        t: f64,
        y: &[f64],
        h: &mut f64,
        k: &mut [Vec<f64>],
        ytmp: &mut [f64],
        stats: &mut Stats,
    ) -> Result<(f64, bool)> {
        let hmax = if self.max_step > 0.0 {
            self.max_step
        } else {
            f64::INFINITY
        };
        if *h != 0.0 {
            return Ok((hmax, false));
        }
        *h = if self.initial_step > 0.0 {
            self.initial_step
        } else {
            first_step(sys, t, y, self.rtol, self.atol, self.order, k, ytmp, stats)?
        };
        Ok((hmax, true))
    }
}

/// rosw's step `h` shortened so that the `k` steps left to a stop at
/// distance `rem` (a sample of a sampled controller, a breakpoint, the
/// end) are equal, when `k <= EVEN_STEPS`: the steps that end on stops then
/// repeat one size from stop to stop and keep their factorisation, instead
/// of a shortened last step with a new one each time.
fn even_step(rem: f64, h: f64) -> f64 {
    let k = (rem / h - 1e-9).ceil();
    if k <= EVEN_STEPS {
        rem / k
    } else {
        h
    }
}

/// Within how many steps of a stop rosw evens its steps ([`even_step`]).
const EVEN_STEPS: f64 = 16.0;

/// The minimum step and the step budget of the adaptive methods.
#[allow(clippy::too_many_arguments)]
fn check_limits(
    h: f64,
    h_min: f64,
    t: f64,
    t0: f64,
    t_end: f64,
    y: &[f64],
    stats: &Stats,
    name: &str,
) -> Result<()> {
    let ymax = y.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if h.is_nan() || h < h_min {
        return Err(Error::numerical(
            "time integration",
            format!("{name}: the step size fell to {h:.3e} s at t = {t:.6} s, below the minimum step {h_min:.1e} s: the error tolerances cannot be met there; likely an input or initial state far too large for the model (largest state component {ymax:.3e}), an unstable model, or tolerances too tight"),
        ));
    }
    let total = stats.steps + stats.rejected;
    if total >= MAX_STEPS {
        let done = if t_end > t0 {
            100.0 * (t - t0) / (t_end - t0)
        } else {
            100.0
        };
        return Err(Error::numerical(
            "time integration",
            format!("{name}: step budget of {MAX_STEPS} steps used up at t = {t:.6} s ({done:.1} % of the run, step size {h:.3e} s): likely an input or initial state far too large for the model (largest state component {ymax:.3e}), or a stiff model for an explicit method (use [integrator] method = \"rosw\")"),
        ));
    }
    Ok(())
}

/// ROS34PW2 (Rang and Angermann 2005) in its original form:
/// `(I - gamma h J) k_i = h f(y + sum_j alpha_ij k_j) + h J sum_j gamma_ij k_j`,
/// `y1 = y + sum b_i k_i`, the embedded solution with `bhat`.
#[allow(clippy::excessive_precision)] // the published digits
const ROS_GAMMA: f64 = 4.358_665_215_084_590e-1;
#[allow(clippy::excessive_precision)] // the published digits
const ROS_ALPHA: [[f64; 4]; 4] = [
    [0.0; 4],
    [8.717_330_430_169_180_1e-1, 0.0, 0.0, 0.0],
    [
        8.445_706_001_536_942_3e-1,
        -1.129_906_423_648_418_5e-1,
        0.0,
        0.0,
    ],
    [0.0, 0.0, 1.0, 0.0],
];
#[allow(clippy::excessive_precision)] // the published digits
const ROS_GAMMA_OFF: [[f64; 4]; 4] = [
    [0.0; 4],
    [-8.717_330_430_169_180_1e-1, 0.0, 0.0, 0.0],
    [
        -9.033_805_701_304_408_2e-1,
        5.418_067_238_809_532_6e-2,
        0.0,
        0.0,
    ],
    [
        2.421_238_070_609_534_6e-1,
        -1.223_250_583_904_514_7,
        5.452_602_553_351_021_4e-1,
        0.0,
    ],
];
#[allow(clippy::excessive_precision)] // the published digits
const ROS_B: [f64; 4] = [
    2.421_238_070_609_534_6e-1,
    -1.223_250_583_904_514_7,
    1.545_260_255_335_102_0,
    4.358_665_215_084_590_0e-1,
];
#[allow(clippy::excessive_precision)] // the published digits
const ROS_BHAT: [f64; 4] = [
    3.781_090_314_581_936_9e-1,
    -9.604_229_221_242_317_8e-2,
    0.5,
    2.179_332_607_542_295_0e-1,
];

/// The method in the variables `u_i = sum_j Gamma_ij k_i` (Hairer and
/// Wanner, "Solving ODEs II", IV.7), which need no product with `J`:
/// `(I - gamma h J) u_i = gamma h (f(y + sum_j a_ij u_j) + sum_j c_ij / h u_j)`,
/// `y1 = y + sum m_i u_i`: `a = alpha Gamma^-1`, `c = diag(1/gamma) - Gamma^-1`,
/// `m = b Gamma^-1`.
struct RosState {
    a: [[f64; 4]; 4],
    c: [[f64; 4]; 4],
    m: [f64; 4],
    mhat: [f64; 4],
    ci: [f64; 4],
    u: Vec<Vec<f64>>,
    f: Vec<f64>,
    /// `f(t0, y)` at the start of the step, valid while `f0_t` is the step's
    /// start time (NaN: not evaluated); the accepted step's end value is the
    /// next step's first stage and the dense output's end slope.
    f0: Vec<f64>,
    f0_t: f64,
    /// The previous accepted step's start `(t, y, f)` for the dense output.
    tp: f64,
    yp: Vec<f64>,
    fp: Vec<f64>,
    /// `g = gamma h` of the current preparation (0: none).
    g: f64,
}

impl RosState {
    fn new(n: usize) -> RosState {
        // Gamma (lower triangular, gamma on the diagonal) and its inverse
        let mut G = [[0.0; 4]; 4];
        for (i, row) in G.iter_mut().enumerate() {
            row[..i].copy_from_slice(&ROS_GAMMA_OFF[i][..i]);
            row[i] = ROS_GAMMA;
        }
        let mut Gi = [[0.0; 4]; 4];
        for i in 0..4 {
            Gi[i][i] = 1.0 / G[i][i];
            for j in (0..i).rev() {
                let mut s = 0.0;
                for k in j..i {
                    s += G[i][k] * Gi[k][j];
                }
                Gi[i][j] = -s / G[i][i];
            }
        }
        let mut a = [[0.0; 4]; 4];
        let mut c = [[0.0; 4]; 4];
        let mut m = [0.0; 4];
        let mut mhat = [0.0; 4];
        let mut ci = [0.0; 4];
        for i in 0..4 {
            for j in 0..4 {
                for k in 0..4 {
                    a[i][j] += ROS_ALPHA[i][k] * Gi[k][j];
                }
                if j < i {
                    c[i][j] = -Gi[i][j];
                }
                m[j] += ROS_B[i] * Gi[i][j];
                mhat[j] += ROS_BHAT[i] * Gi[i][j];
            }
            ci[i] = ROS_ALPHA[i].iter().sum();
        }
        RosState {
            a,
            c,
            m,
            mhat,
            ci,
            u: vec![vec![0.0; n]; 4],
            f: vec![0.0; n],
            f0: vec![0.0; n],
            f0_t: f64::NAN,
            tp: 0.0,
            yp: vec![0.0; n],
            fp: vec![0.0; n],
            g: 0.0,
        }
    }
}

impl RosState {
    /// The dense output at `tau` in the last accepted step `[tp, t1]`: the
    /// cubic Hermite interpolant of `y` and `f` at both ends (local error
    /// `O(h^4)`, the order of the step's own local error).
    fn interpolate(&self, t1: f64, y1: &[f64], tau: f64, out: &mut [f64]) {
        let h = t1 - self.tp;
        let s = (tau - self.tp) / h;
        let (s2, s3) = (s * s, s * s * s);
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = (s3 - 2.0 * s2 + s) * h;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = (s3 - s2) * h;
        for i in 0..out.len() {
            out[i] = h00 * self.yp[i] + h10 * self.fp[i] + h01 * y1[i] + h11 * self.f0[i];
        }
    }
}

/// The coefficients of [`ExpState`]: `e^{hA/2}`, `e^{hA}`, then `h a_ij`
/// and `h b_i` of Hochbruck and Ostermann's method (c = 0, 1/2, 1/2, 1, 1/2).
const X_EH: usize = 0;
const X_E1: usize = 1;
const X_A21: usize = 2;
const X_A31: usize = 3;
const X_A32: usize = 4;
const X_A41: usize = 5;
const X_A42: usize = 6;
const X_A51: usize = 7;
const X_A52: usize = 8;
const X_A54: usize = 9;
const X_B1: usize = 10;
const X_B4: usize = 11;
const X_B5: usize = 12;
/// `2 h phi_3(hA)`, the error estimate's weight.
const X_EST: usize = 13;
const N_COEF: usize = 14;
/// The stage times of [`ExpState`], in steps.
const EXP_C: [f64; 5] = [0.0, 0.5, 0.5, 1.0, 0.5];
/// The largest damping ratio [`ExpState`] keeps in the linear part of a
/// mode (the rest goes to the remainder: the closed form stays away from
/// critical damping, where its two eigenvalues meet).
pub(crate) const EXP_MAX_ZETA: f64 = 0.9;

/// `1 / k!`, `k = 0..4`: `phi_k(0)`.
const INV_FACT: [f64; 5] = [1.0, 1.0, 0.5, 1.0 / 6.0, 1.0 / 24.0];

/// `phi_k(0) = 1/k!`, `k = 0..3`, as the `(p, q)` pairs of [`block_phi`]
/// (`q = 0`): the coefficients of the entries of `z` in no block.
const PHI_AT_ZERO: [(f64, f64); 4] = [
    (INV_FACT[0], 0.0),
    (INV_FACT[1], 0.0),
    (INV_FACT[2], 0.0),
    (INV_FACT[3], 0.0),
];

/// `1 / (j + 4)!`, `j = 0..20`.
const INV_FACT_4: [f64; 20] = {
    let mut t = [0.0; 20];
    let mut f = 24.0;
    let mut j = 0;
    while j < 20 {
        t[j] = 1.0 / f;
        f *= (j + 5) as f64;
        j += 1;
    }
    t
};

/// `phi_k(z)`, `k = 0..4` (`phi_0 = e^z`, `phi_{k+1}(z) = (phi_k(z) - 1/k!) / z`):
/// the Taylor series of `phi_4` and the recurrence down for `|z| < 1`, the
/// recurrence up from `e^z` beyond (stable there; it loses at most about
/// three digits in `phi_3` near `|z| = 1`, far below any tolerance: the
/// exact propagation is `phi_0`).
pub(crate) fn phi_functions(z: nalgebra::Complex<f64>) -> [nalgebra::Complex<f64>; 5] {
    use nalgebra::Complex;
    let one = |x: f64| Complex::new(x, 0.0);
    let mut p = [one(0.0); 5];
    if z.norm_sqr() < 1.0 {
        // phi_4(z) = sum_j z^j / (j + 4)!, 20 terms (1 / 24! < 1e-23)
        let mut s = one(0.0);
        for f in INV_FACT_4.iter().rev() {
            s = s * z + one(*f);
        }
        p[4] = s;
        for k in (0..4).rev() {
            p[k] = one(INV_FACT[k]) + z * p[k + 1];
        }
    } else {
        p[0] = z.exp();
        let zi = z.inv();
        for k in 0..4 {
            p[k + 1] = (p[k] - one(INV_FACT[k])) * zi;
        }
    }
    p
}

/// `phi_k(tau A)`, `k = 0..3`, of one mode's `A = [[0, 1], [-w^2, -d]]`
/// as `p I + q (A - mu I)`: for `w > 0` (`d < 2 w`), `mu = -d/2` and with
/// `lambda = mu + i beta` an eigenvalue, `p = Re phi_k(tau lambda)`,
/// `q = Im phi_k(tau lambda) / beta`; for `w = 0` (eigenvalues 0 and `-d`),
/// `mu = 0`, `p = 1/k!`, `q = tau phi_{k+1}(-tau d)` (the divided difference).
pub(crate) fn block_phi(tau: f64, w: f64, d: f64) -> (f64, [(f64, f64); 4]) {
    use nalgebra::Complex;
    let mut out = [(0.0, 0.0); 4];
    if w > 0.0 {
        let mu = -0.5 * d;
        let beta = (w * w - mu * mu).sqrt();
        let p = phi_functions(Complex::new(tau * mu, tau * beta));
        for k in 0..4 {
            out[k] = (p[k].re, p[k].im / beta);
        }
        (mu, out)
    } else {
        let p = phi_functions(Complex::new(-tau * d, 0.0));
        for k in 0..4 {
            out[k] = (INV_FACT[k], tau * p[k + 1].re);
        }
        (0.0, out)
    }
}

/// `sum_k c_k (p_k, q_k)` of the `(c, (p, q))` terms: a linear combination
/// of coefficients in the `p I + q (A - mu I)` form of [`block_phi`].
fn lin(terms: &[(f64, (f64, f64))]) -> (f64, f64) {
    let mut o = (0.0, 0.0);
    for (c, (p, q)) in terms {
        o.0 += c * p;
        o.1 += c * q;
    }
    o
}

/// The weights `h b_1, h b_4, h b_5` of the step's solution at `s = theta h`
/// into it from `phi_k(s A)` (`f`): `theta = 1` for the step's end,
/// [`ExpState::interpolate`]'s dense output between
/// (`b_1 = theta phi_1 - 3 theta^2 phi_2 + 4 theta^3 phi_3`,
/// `b_4 = -theta^2 phi_2 + 4 theta^3 phi_3`, `b_5 = 4 theta^2 phi_2 - 8 theta^3 phi_3`
/// with `phi_k = phi_k(s A)`, scaled by `h`).
fn b_weights(s: f64, th: f64, f: &[(f64, f64); 4]) -> [(f64, f64); 3] {
    [
        lin(&[(s, f[1]), (-3.0 * s * th, f[2]), (4.0 * s * th * th, f[3])]),
        lin(&[(-s * th, f[2]), (4.0 * s * th * th, f[3])]),
        lin(&[(4.0 * s * th, f[2]), (-8.0 * s * th * th, f[3])]),
    ]
}

/// `(p I + q (A - mu I)) x` on one mode's `(x_p, x_v)`, `A = [[0, 1],
/// [-w^2, -d]]`.
#[inline(always)]
fn block_term((p, q): (f64, f64), mu: f64, w2: f64, d: f64, (xp, xv): (f64, f64)) -> (f64, f64) {
    let mp = xv - mu * xp;
    let mv = -w2 * xp - (d + mu) * xv;
    (p * xp + q * mp, p * xv + q * mv)
}

/// The coefficients of one step `h` from `phi_k(h A / 2)` (`f2`) and
/// `phi_k(h A)` (`f1`), each a value `x` of any linear combination form
/// (`p, q` pairs combine entry by entry).
fn exp_coefficients(h: f64, f2: &[(f64, f64); 4], f1: &[(f64, f64); 4]) -> [(f64, f64); N_COEF] {
    let mut x = [(0.0, 0.0); N_COEF];
    x[X_EH] = f2[0];
    x[X_E1] = f1[0];
    x[X_A21] = lin(&[(0.5 * h, f2[1])]);
    x[X_A31] = lin(&[(0.5 * h, f2[1]), (-h, f2[2])]);
    x[X_A32] = lin(&[(h, f2[2])]);
    x[X_A41] = lin(&[(h, f1[1]), (-2.0 * h, f1[2])]);
    x[X_A42] = lin(&[(h, f1[2])]);
    // a52 = a53 = phi2(1/2)/2 - phi3 + phi2/4 - phi3(1/2)/2, a54 = phi2(1/2)/4 - a52,
    // a51 = phi1(1/2)/2 - 2 a52 - a54
    let a52 = lin(&[
        (0.5 * h, f2[2]),
        (-h, f1[3]),
        (0.25 * h, f1[2]),
        (-0.5 * h, f2[3]),
    ]);
    let a54 = lin(&[(0.25 * h, f2[2]), (-1.0, a52)]);
    x[X_A52] = a52;
    x[X_A54] = a54;
    x[X_A51] = lin(&[(0.5 * h, f2[1]), (-2.0, a52), (-1.0, a54)]);
    [x[X_B1], x[X_B4], x[X_B5]] = b_weights(h, 1.0, f1);
    x[X_EST] = lin(&[(2.0 * h, f1[3])]);
    x
}

/// One mode of [`ExpState`] with its coefficients at the current step.
#[derive(Debug, Clone, Copy)]
struct ExpBlock {
    p: usize,
    v: usize,
    w2: f64,
    d: f64,
    mu: f64,
    x: [(f64, f64); N_COEF],
}

/// The exponential Runge-Kutta method of [`Integrator::Expo`] on
/// `y' = A y + g(t, y)` in the system's exponential coordinates `z`, `A`
/// block diagonal (the system's modes), `g = f - A y`:
/// `U_i = e^{c_i h A} z_0 + h sum_j a_ij(hA) G_j`, `G_i = g(t + c_i h, U_i)`,
/// `z_1 = e^{hA} z_0 + h sum_i b_i(hA) G_i` (Hochbruck and Ostermann 2005,
/// their method of stiff order 4, 5 stages). The embedded solution has the
/// weights `b + beta (0, 1, 1, 0, -2)` with `beta = 2 phi_3(hA)`: the three
/// stages at `c = 1/2` traded so that every condition of stiff order 3
/// still holds (the sums of `b`, `b c`, `b c^2 / 2` do not change, and
/// `psi_2` of stages 2 and 3 are opposite), so the error estimate
/// `2 h phi_3(hA) (G_2 + G_3 - 2 G_5)` is `O(h^4)`, measured on `y`. (Taking
/// `G_3` for `G_5` alone, the first version, gives an `O(h^3)` estimate:
/// stage 3 approximates the solution at `c = 1/2` only to `O(h^2)`.)
struct ExpState {
    /// Length of `z`.
    nz: usize,
    blocks: Vec<ExpBlock>,
    /// Entries of `z` in no block (their `A` is 0: the coefficients at 0).
    free: Vec<usize>,
    x0: [f64; N_COEF],
    /// The step the coefficients are for (NaN: none).
    h: f64,
    z0: Vec<f64>,
    u: Vec<f64>,
    z1: Vec<f64>,
    /// `G_1 .. G_5`.
    g: Vec<Vec<f64>>,
    ys: Vec<f64>,
    f: Vec<f64>,
    /// `z0` and `G_1` are those of the step's start (after a rejection).
    start_valid: bool,
    /// Start and length of the last step taken (for the dense output), s.
    t_step: f64,
    h_step: f64,
}

impl ExpState {
    /// The dense output at `tau` in the last step `[t0, t0 + h]` (after it
    /// was accepted, before the next one): `e^{s A} z_0 + h sum_i b_i(theta) G_i`
    /// with `s = theta h = tau - t0` and the weights of the step with
    /// `phi_k(h A)` replaced by `theta^k phi_k(s A)`:
    /// `b_1 = theta phi_1 - 3 theta^2 phi_2 + 4 theta^3 phi_3`,
    /// `b_4 = -theta^2 phi_2 + 4 theta^3 phi_3`, `b_5 = 4 theta^2 phi_2 - 8 theta^3 phi_3`.
    /// That is the exact solution of `z' = A z + p(t)` with `p` the
    /// quadratic through `G_1, G_5, G_4` (at `c = 0, 1/2, 1`): stiff order
    /// 3, local error `O(h^4)`, the order of the error estimate.
    fn interpolate(&mut self, sys: &mut dyn OdeSystem, tau: f64, out: &mut [f64]) {
        let s = tau - self.t_step;
        let th = s / self.h_step;
        let dense = |f: &[(f64, f64); 4]| {
            let [b1, b4, b5] = b_weights(s, th, f);
            [f[0], b1, b4, b5]
        };
        let x0 = dense(&PHI_AT_ZERO);
        let mut z = std::mem::take(&mut self.z1);
        let g = &self.g;
        let terms: [&[f64]; 4] = [&self.z0, &g[0], &g[3], &g[4]];
        for &i in &self.free {
            z[i] = (0..4).map(|k| x0[k].0 * terms[k][i]).sum();
        }
        for b in &self.blocks {
            let (mu, f) = block_phi(s, b.w2.sqrt(), b.d);
            let x = dense(&f);
            let (mut op, mut ov) = (0.0, 0.0);
            for (k, v) in terms.iter().enumerate() {
                let (tp, tv) = block_term(x[k], mu, b.w2, b.d, (v[b.p], v[b.v]));
                op += tp;
                ov += tv;
            }
            z[b.p] = op;
            z[b.v] = ov;
        }
        sys.back_from_exponential(&z, out, true);
        self.z1 = z;
    }

    fn new() -> ExpState {
        ExpState {
            nz: 0,
            blocks: Vec::new(),
            free: Vec::new(),
            x0: [0.0; N_COEF],
            h: f64::NAN,
            z0: Vec::new(),
            u: Vec::new(),
            z1: Vec::new(),
            g: Vec::new(),
            ys: Vec::new(),
            f: Vec::new(),
            start_valid: false,
            t_step: f64::NAN,
            h_step: f64::NAN,
        }
    }

    /// Take the system's blocks (after a new modal basis).
    fn take_blocks(&mut self, sys: &dyn OdeSystem, n: usize) {
        let nz = sys.exponential_dim(n);
        if nz != self.nz {
            self.nz = nz;
            self.z0 = vec![0.0; nz];
            self.u = vec![0.0; nz];
            self.z1 = vec![0.0; nz];
            self.g = vec![vec![0.0; nz]; 5];
        }
        self.ys = vec![0.0; n];
        self.f = vec![0.0; n];
        let mut in_block = vec![false; nz];
        self.blocks.clear();
        for b in sys.exponential_blocks() {
            in_block[b.p] = true;
            in_block[b.v] = true;
            let w = if b.omega.is_finite() && b.omega > 0.0 {
                b.omega
            } else {
                0.0
            };
            let d = if w > 0.0 {
                b.damping.min(2.0 * EXP_MAX_ZETA * w)
            } else {
                b.damping
            };
            self.blocks.push(ExpBlock {
                p: b.p,
                v: b.v,
                w2: w * w,
                d,
                mu: 0.0,
                x: [(0.0, 0.0); N_COEF],
            });
        }
        self.free = (0..nz).filter(|i| !in_block[*i]).collect();
        self.h = f64::NAN;
        self.start_valid = false;
    }

    /// The coefficients at step `h`.
    fn set_step(&mut self, h: f64) {
        // (a relative change below 1e-10, the rounding of steps that end on
        // stops, keeps the coefficients: a time error below 1e-10 h)
        if (h / self.h - 1.0).abs() <= 1e-10 {
            return;
        }
        let x0 = exp_coefficients(h, &PHI_AT_ZERO, &PHI_AT_ZERO);
        for (a, b) in self.x0.iter_mut().zip(x0) {
            *a = b.0;
        }
        for b in &mut self.blocks {
            let w = b.w2.sqrt();
            let (mu, f2) = block_phi(0.5 * h, w, b.d);
            let (_, f1) = block_phi(h, w, b.d);
            b.mu = mu;
            b.x = exp_coefficients(h, &f2, &f1);
        }
        self.h = h;
    }

    /// `out = sum_k X_k(hA) x_k` over `terms` `(k, x_k)`.
    fn combine(&self, terms: &[(usize, &[f64])], out: &mut [f64]) {
        for &i in &self.free {
            let mut s = 0.0;
            for (k, x) in terms {
                s += self.x0[*k] * x[i];
            }
            out[i] = s;
        }
        for b in &self.blocks {
            let (mut op, mut ov) = (0.0, 0.0);
            for (k, x) in terms {
                let (tp, tv) = block_term(b.x[*k], b.mu, b.w2, b.d, (x[b.p], x[b.v]));
                op += tp;
                ov += tv;
            }
            out[b.p] = op;
            out[b.v] = ov;
        }
    }

    /// [`ExpState::combine`] of `(coefficient, source)` terms, source 0
    /// being `z0` and `j + 1` being `G_j`.
    fn combine_sources(&self, terms: &[(usize, usize)], out: &mut [f64]) {
        let mut t: [(usize, &[f64]); 5] = [(0, &[]); 5];
        for (o, &(k, src)) in t.iter_mut().zip(terms) {
            *o = (k, if src == 0 { &self.z0 } else { &self.g[src - 1] });
        }
        self.combine(&t[..terms.len()], out);
    }

    /// `G = F - A U` in place (`g` holds `F`).
    fn remainder(&self, u: &[f64], g: &mut [f64]) {
        for b in &self.blocks {
            g[b.p] -= u[b.v];
            g[b.v] += b.w2 * u[b.p] + b.d * u[b.v];
        }
    }

    /// `G_i` at `(t, U)`, `U = self.u` (`first`: `U` is `y`, given in `y`).
    fn stage(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        i: usize,
        y: Option<&[f64]>,
        stats: &mut Stats,
    ) -> Result<()> {
        match y {
            Some(y) => sys.rhs(t, y, &mut self.f)?,
            None => {
                sys.back_from_exponential(&self.u, &mut self.ys, true);
                sys.rhs(t, &self.ys, &mut self.f)?;
            }
        }
        stats.rhs_evaluations += 1;
        let mut g = std::mem::take(&mut self.g[i]);
        sys.to_exponential(&self.f, &mut g, false);
        let u = if i == 0 { &self.z0 } else { &self.u };
        self.remainder(u, &mut g);
        self.g[i] = g;
        Ok(())
    }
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

/// Stages 2-7 (k[0] given), at times no later than `tlim`; the 5th-order
/// solution goes to `ynew`; returns the scaled error norm.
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
    tlim: f64,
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
        sys.rhs((t + C[s] * h).min(tlim), ynew, &mut tail[0])?;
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
    order: i32,
    k: &mut [Vec<f64>],
    ytmp: &mut [f64],
    stats: &mut Stats,
) -> Result<f64> {
    // Hairer's initial step heuristic (for a method of `order`)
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
        (0.01 / d1.max(d2)).powf(1.0 / order as f64)
    };
    let h = (100.0 * h0).min(h1);
    Ok(if h > 0.0 && h.is_finite() { h } else { h0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `y0` stepped from t = 0 to `t_end` by `step(t, y, ynew)` with the
    /// fixed step `h` (`t_end / h` steps, rounded).
    fn fixed_steps(
        y0: &[f64],
        h: f64,
        t_end: f64,
        mut step: impl FnMut(f64, &[f64], &mut [f64]),
    ) -> Vec<f64> {
        let mut y = y0.to_vec();
        let mut ynew = vec![0.0; y.len()];
        for i in 0..(t_end / h).round() as usize {
            step(i as f64 * h, &y, &mut ynew);
            y.copy_from_slice(&ynew);
        }
        y
    }

    /// y'' = -w^2 y
    struct Osc(f64);
    impl OdeSystem for Osc {
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
            dy[0] = y[1];
            dy[1] = -self.0 * self.0 * y[0];
            Ok(())
        }
    }

    fn run(m: Integrator) -> (f64, Stats) {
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

    /// `x'' = -k x - c x'` with its exact Jacobian, or `scale` times it
    /// (`scale = 0`: `J = 0`), solved by Cramer's rule.
    struct Damped {
        k: f64,
        c: f64,
        scale: f64,
        g: f64,
    }
    impl OdeSystem for Damped {
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
            dy[0] = y[1];
            dy[1] = -self.k * y[0] - self.c * y[1];
            Ok(())
        }
        fn prepare_implicit(&mut self, _t: f64, _y: &[f64], g: f64) -> Result<()> {
            self.g = g;
            Ok(())
        }
        fn solve_implicit(&mut self, r: &mut [f64]) -> Result<()> {
            // I - g J = [[1, -g s], [g s k, 1 + g s c]]
            let (g, s) = (self.g, self.scale);
            let (a, b, c, d) = (1.0, -g * s, g * s * self.k, 1.0 + g * s * self.c);
            let det = a * d - b * c;
            let (x0, x1) = ((d * r[0] - b * r[1]) / det, (a * r[1] - c * r[0]) / det);
            r[0] = x0;
            r[1] = x1;
            Ok(())
        }
    }

    /// ROS34PW2 converges at order 3 with the exact Jacobian, with half of
    /// it and with none (a W-method: the order does not depend on `J`):
    /// halving the step divides the error at t = 2 by about 8.
    #[test]
    fn rosw_converges_at_order_three_for_any_jacobian() {
        let (k, c) = (4.0f64, 0.1f64);
        // exact solution of x'' + c x' + k x = 0, x(0) = 1, x'(0) = 0
        let wd = (k - c * c / 4.0).sqrt();
        let exact =
            |t: f64| (-c * t / 2.0).exp() * ((wd * t).cos() + c / (2.0 * wd) * (wd * t).sin());
        for scale in [1.0, 0.5, 0.0] {
            let run = |h: f64| {
                let mut sys = Damped {
                    k,
                    c,
                    scale,
                    g: 0.0,
                };
                let mut rs = RosState::new(2);
                let mut st = Stats::default();
                let y = fixed_steps(&[1.0, 0.0], h, 2.0, |t, y, ynew| {
                    rs.step(&mut sys, t, h, y, ynew, 1.0, 1.0, f64::INFINITY, &mut st)
                        .unwrap();
                });
                (y[0] - exact(2.0)).abs()
            };
            let (e1, e2) = (run(0.02), run(0.01));
            let ratio = e1 / e2;
            assert!(
                (6.5..9.5).contains(&ratio),
                "J scale {scale}: errors {e1:e}, {e2:e}, ratio {ratio}"
            );
        }
    }

    /// A stiff mode (1 kHz, lightly damped) does not limit the
    /// step of `rosw` with its Jacobian: the slow response is followed to the
    /// tolerance in far fewer steps than dopri5 needs for stability alone.
    #[test]
    fn rosw_steps_over_a_stiff_mode() {
        let k = (2.0 * std::f64::consts::PI * 1000.0f64).powi(2);
        // a slow forced response: x'' + c x' + k x = k sin(t) (quasi-static x = sin t)
        struct Forced(Damped);
        impl OdeSystem for Forced {
            fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
                self.0.rhs(t, y, dy)?;
                dy[1] += self.0.k * t.sin();
                Ok(())
            }
            fn prepare_implicit(&mut self, t: f64, y: &[f64], g: f64) -> Result<()> {
                self.0.prepare_implicit(t, y, g)
            }
            fn solve_implicit(&mut self, r: &mut [f64]) -> Result<()> {
                self.0.solve_implicit(r)
            }
        }
        let run = |m: Integrator| {
            let mut sys = Forced(Damped {
                k,
                c: 10.0,
                scale: 1.0,
                g: 0.0,
            });
            let mut last = 0.0;
            let st = integrate(&mut sys, m, &[0.0, 1.0], 0.0, 10.0, 1.0, &mut |_t, y| {
                last = y[0];
                Ok(true)
            })
            .unwrap();
            (last, st)
        };
        let tol = Integrator::Rosw {
            rtol: 1e-6,
            atol: 1e-8,
            initial_step: 0.0,
            max_step: 0.0,
        };
        let (x, st) = run(tol);
        let (xd, sd) = run(Integrator::Dopri5 {
            rtol: 1e-6,
            atol: 1e-8,
            initial_step: 0.0,
            max_step: 0.0,
        });
        // quasi-static response sin(t) minus the dynamic correction sin(t) / k
        let exact = 10.0f64.sin() * (1.0 + 1.0 / k);
        assert!((x - exact).abs() < 1e-5, "rosw {x} vs {exact}");
        assert!((xd - exact).abs() < 1e-5, "dopri5 {xd} vs {exact}");
        assert!(
            st.steps * 5 < sd.steps, // measured: 4584 against 49796
            "rosw {} steps, dopri5 {}",
            st.steps,
            sd.steps
        );
    }

    /// The adaptive integrator stops with an error (time, step, cause) when
    /// the tolerances cannot be met instead of shrinking the step forever.
    #[test]
    fn dopri5_stops_below_the_minimum_step() {
        struct Blow;
        impl OdeSystem for Blow {
            fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
                // finite-time blow-up at t = 1: y = 1 / (1 - t)
                dy[0] = y[0] * y[0];
                let _ = t;
                Ok(())
            }
        }
        let m = Integrator::Dopri5 {
            rtol: 1e-8,
            atol: 1e-10,
            initial_step: 0.0,
            max_step: 0.0,
        };
        let e = integrate(&mut Blow, m, &[1.0], 0.0, 2.0, 0.5, &mut |_, _| Ok(true)).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("step size fell to") && msg.contains("below the minimum step"),
            "{msg}"
        );
        assert!(msg.contains("largest state component"), "{msg}");
    }

    #[test]
    fn oscillator_matches_cosine() {
        let exact = (20.0f64).cos();
        let (y, _) = run(Integrator::Dopri5 {
            rtol: 1e-10,
            atol: 1e-12,
            initial_step: 0.0,
            max_step: 0.0,
        });
        assert!((y - exact).abs() < 1e-8, "{y} vs {exact}");
        // RK4 converges at order 4: halving the step divides the error by ~16
        let (a, _) = run(Integrator::Rk4 { step: 0.02 });
        let (b, _) = run(Integrator::Rk4 { step: 0.01 });
        let ratio = (a - exact).abs() / (b - exact).abs();
        assert!((ratio - 16.0).abs() < 1.5, "ratio {ratio}");
    }

    /// rosw's dense output: with outputs every 2 ms it takes far fewer
    /// steps than outputs and every output follows the exact solution to
    /// the tolerance's order; when the inputs change at each output (a
    /// sampled controller) its steps end on the output times instead.
    #[test]
    fn rosw_dense_output_between_steps() {
        let (k, c) = (4.0f64, 0.1f64);
        let wd = (k - c * c / 4.0).sqrt();
        let exact =
            |t: f64| (-c * t / 2.0).exp() * ((wd * t).cos() + c / (2.0 * wd) * (wd * t).sin());
        let m = Integrator::Rosw {
            rtol: 1e-6,
            atol: 1e-8,
            initial_step: 0.0,
            max_step: 0.0,
        };
        for changed in [false, true] {
            let mut sys = Damped {
                k,
                c,
                scale: 1.0,
                g: 0.0,
            };
            let mut worst = 0.0f64;
            let mut n_out = 0;
            let st = integrate_with(&mut sys, m, &[1.0, 0.0], 0.0, 10.0, 0.002, &mut |t, y| {
                worst = worst.max((y[0] - exact(t)).abs());
                n_out += 1;
                Ok(if changed {
                    Flow::InputChanged
                } else {
                    Flow::Continue
                })
            })
            .unwrap();
            assert_eq!(n_out, 5001);
            // rtol 1e-6: 2.8e-6 measured with the dense output (1079 steps),
            // 1.9e-8 with a step ending on every output (5002 steps)
            assert!(
                worst < 1e-5,
                "changed {changed}: worst output error {worst:e}"
            );
            if changed {
                assert!(st.steps >= 5000, "{} steps", st.steps);
            } else {
                assert!(st.steps < 1500, "{} steps for 5000 outputs", st.steps);
            }
        }
    }

    /// `sum_j (tau A)^j / (j + k)!` of a 2 x 2 `A`, by its series (the oracle).
    fn phi_series(tau: f64, a: [[f64; 2]; 2], k: usize) -> [[f64; 2]; 2] {
        let mul = |x: [[f64; 2]; 2], y: [[f64; 2]; 2]| {
            let mut o = [[0.0; 2]; 2];
            for i in 0..2 {
                for j in 0..2 {
                    o[i][j] = x[i][0] * y[0][j] + x[i][1] * y[1][j];
                }
            }
            o
        };
        let ta = [
            [tau * a[0][0], tau * a[0][1]],
            [tau * a[1][0], tau * a[1][1]],
        ];
        let mut pw = [[1.0, 0.0], [0.0, 1.0]];
        let mut out = [[0.0; 2]; 2];
        let mut fact: f64 = (1..=k).map(|i| i as f64).product();
        for j in 0..80 {
            for r in 0..2 {
                for c in 0..2 {
                    out[r][c] += pw[r][c] / fact;
                }
            }
            pw = mul(pw, ta);
            fact *= (j + k + 1) as f64;
        }
        out
    }

    /// The closed-form `phi_k(tau A)` of one mode (underdamped, rigid with
    /// and without damping) equals the series of the 2 x 2 matrix, for
    /// `|tau lambda|` below and above the switch between the Taylor and the
    /// recurrence branches.
    #[test]
    fn block_phi_matches_the_series() {
        for (w, d) in [(3.0, 0.4), (40.0, 0.02), (0.0, 0.5), (0.0, 0.0), (2.0, 3.2)] {
            let a = [[0.0, 1.0], [-w * w, -d]];
            for tau in [1e-3, 0.2, 0.7, 1.3] {
                let (mu, f) = block_phi(tau, w, d);
                // the series (the oracle) of tau A at 2^-s, for phi_0 squared
                // back s times; phi_k, k > 0, by the series where it is
                // accurate (|tau A| < 6), else by the recurrence
                // tau A phi_{k+1}(tau A) = phi_k(tau A) - I / k!
                let big = tau * (w + d) > 6.0;
                let m = [[-mu, 1.0], [-w * w, -d - mu]];
                let mat = |(p, q): (f64, f64)| {
                    [
                        [p + q * m[0][0], q * m[0][1]],
                        [q * m[1][0], p + q * m[1][1]],
                    ]
                };
                if big {
                    let sq = 12;
                    let mut e = phi_series(tau / f64::from(1 << sq), a, 0);
                    for _ in 0..sq {
                        let x = e;
                        for r in 0..2 {
                            for c in 0..2 {
                                e[r][c] = x[r][0] * x[0][c] + x[r][1] * x[1][c];
                            }
                        }
                    }
                    let got = mat(f[0]);
                    for r in 0..2 {
                        for c in 0..2 {
                            let scale = w.max(1.0);
                            assert!(
                                (got[r][c] - e[r][c]).abs() <= 1e-10 * scale,
                                "w {w} d {d} tau {tau} exp[{r}][{c}]: {:e} vs {:e}",
                                got[r][c],
                                e[r][c]
                            );
                        }
                    }
                    let inv = [1.0, 1.0, 0.5];
                    for k in 0..3 {
                        let (pk, pk1) = (mat(f[k]), mat(f[k + 1]));
                        for r in 0..2 {
                            for c in 0..2 {
                                let lhs = tau * (a[r][0] * pk1[0][c] + a[r][1] * pk1[1][c]);
                                let id = if r == c { inv[k] } else { 0.0 };
                                let rhs = pk[r][c] - id;
                                assert!(
                                    (lhs - rhs).abs() <= 1e-12 * w * w,
                                    "w {w} d {d} tau {tau} k {k} [{r}][{c}]: {lhs:e} vs {rhs:e}"
                                );
                            }
                        }
                    }
                    continue;
                }
                for (k, &(p, q)) in f.iter().enumerate() {
                    let want = phi_series(tau, a, k);
                    let scale = want.iter().flatten().fold(1.0f64, |m, x| m.max(x.abs()));
                    for r in 0..2 {
                        for c in 0..2 {
                            let id = if r == c { 1.0 } else { 0.0 };
                            let got = p * id + q * m[r][c];
                            assert!(
                                (got - want[r][c]).abs() <= 1e-12 * scale,
                                "w {w} d {d} tau {tau} phi_{k}[{r}][{c}]: {got:e} vs {:e}",
                                want[r][c]
                            );
                        }
                    }
                }
            }
        }
    }

    /// `phi_k` of a complex argument: `phi_0 = e^z` and the recurrence
    /// `z phi_{k+1} = phi_k - 1/k!` hold on both branches.
    #[test]
    fn phi_functions_satisfy_their_recurrence() {
        use nalgebra::Complex;
        for z in [
            Complex::new(1e-8, 0.0),
            Complex::new(-0.3, 0.8),
            Complex::new(0.0, 0.99),
            Complex::new(-0.01, 1.01),
            Complex::new(-2.0, 35.0),
            Complex::new(-40.0, 0.0),
        ] {
            let p = phi_functions(z);
            assert!(
                (p[0] - z.exp()).norm() <= 1e-15 * z.exp().norm().max(1.0),
                "{z}"
            );
            let inv = [1.0, 1.0, 0.5, 1.0 / 6.0];
            for k in 0..4 {
                let r = z * p[k + 1] - (p[k] - Complex::new(inv[k], 0.0));
                assert!(r.norm() <= 1e-13 * p[k].norm().max(1.0), "{z} k {k}: {r}");
            }
        }
    }

    /// `x'' + 2 zeta w x' + w^2 x = F`: a stiff mode (50 Hz, with and
    /// without damping) under a constant force, with the mode as `expo`'s
    /// linear part. The remainder is the constant force, which the method
    /// integrates exactly: its steps grow to the output interval (0.5 s,
    /// 25 periods) and every output is the exact solution to rounding.
    #[test]
    fn expo_is_exact_on_a_forced_mode_with_steps_over_many_periods() {
        struct Mode {
            w: f64,
            d: f64,
            f: f64,
            b: [ModalBlock; 1],
        }
        impl OdeSystem for Mode {
            fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
                dy[0] = y[1];
                dy[1] = -self.w * self.w * y[0] - self.d * y[1] + self.f;
                Ok(())
            }
            fn exponential_blocks(&self) -> &[ModalBlock] {
                &self.b
            }
        }
        for zeta in [0.0, 0.02] {
            let w = 2.0 * std::f64::consts::PI * 50.0;
            let (d, f) = (2.0 * zeta * w, 3.0);
            let mut sys = Mode {
                w,
                d,
                f,
                b: [ModalBlock {
                    p: 0,
                    v: 1,
                    omega: w,
                    damping: d,
                }],
            };
            // x(0) = 0.01, x'(0) = 0: x = xs + e^{-zeta w t} (a cos wd t + b sin wd t)
            let xs = f / (w * w);
            let wd = w * (1.0 - zeta * zeta).sqrt();
            let a = 0.01 - xs;
            let b = zeta * w * a / wd;
            let exact =
                |t: f64| xs + (-zeta * w * t).exp() * (a * (wd * t).cos() + b * (wd * t).sin());
            let m = Integrator::Expo {
                rtol: 1e-8,
                atol: 1e-12,
                initial_step: 0.0,
                max_step: 0.0,
            };
            let mut worst = 0.0f64;
            let st = integrate(&mut sys, m, &[0.01, 0.0], 0.0, 5.0, 0.5, &mut |t, y| {
                worst = worst.max((y[0] - exact(t)).abs());
                Ok(true)
            })
            .unwrap();
            assert!(worst < 1e-14, "zeta {zeta}: worst error {worst:e}");
            assert!(st.steps < 40, "zeta {zeta}: {} steps", st.steps);
        }
    }

    /// A slow forced response over a stiff mode, as `rosw_steps_over_a_stiff_mode`
    /// (1 kHz, `x'' + c x' + k x = k sin t`): `expo` follows it to the
    /// tolerance in a few hundred steps.
    #[test]
    fn expo_steps_over_a_stiff_mode() {
        let k = (2.0 * std::f64::consts::PI * 1000.0f64).powi(2);
        struct Forced {
            k: f64,
            c: f64,
            b: [ModalBlock; 1],
        }
        impl OdeSystem for Forced {
            fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
                dy[0] = y[1];
                dy[1] = -self.k * y[0] - self.c * y[1] + self.k * t.sin();
                Ok(())
            }
            fn exponential_blocks(&self) -> &[ModalBlock] {
                &self.b
            }
        }
        let mut sys = Forced {
            k,
            c: 10.0,
            b: [ModalBlock {
                p: 0,
                v: 1,
                omega: k.sqrt(),
                damping: 10.0,
            }],
        };
        let m = Integrator::Expo {
            rtol: 1e-6,
            atol: 1e-8,
            initial_step: 0.0,
            max_step: 0.0,
        };
        let mut last = 0.0;
        let st = integrate(&mut sys, m, &[0.0, 1.0], 0.0, 10.0, 1.0, &mut |_t, y| {
            last = y[0];
            Ok(true)
        })
        .unwrap();
        let exact = 10.0f64.sin() * (1.0 + 1.0 / k);
        assert!((last - exact).abs() < 1e-6, "expo {last} vs {exact}");
        // rosw takes 4584 steps here, dopri5 49796
        assert!(st.steps < 1000, "{} steps", st.steps);
    }

    /// Order 4: `x'' = -w^2 x - eps x^3` (the cubic in the remainder,
    /// `w h` 0.1 ... 0.4) with fixed steps: halving the step divides
    /// the error by about 16.
    #[test]
    fn expo_converges_at_order_four() {
        struct Duffing {
            w: f64,
            b: [ModalBlock; 1],
        }
        impl OdeSystem for Duffing {
            fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
                dy[0] = y[1];
                dy[1] = -self.w * self.w * y[0] - 30.0 * y[0].powi(3);
                Ok(())
            }
            fn exponential_blocks(&self) -> &[ModalBlock] {
                &self.b
            }
        }
        let w = 40.0;
        let run = |h: f64| {
            let mut sys = Duffing {
                w,
                b: [ModalBlock {
                    p: 0,
                    v: 1,
                    omega: w,
                    damping: 0.0,
                }],
            };
            let mut es = ExpState::new();
            let mut st = Stats::default();
            let y = fixed_steps(&[0.5, 0.0], h, 1.0, |t, y, ynew| {
                es.step(&mut sys, t, h, y, ynew, 1.0, 1.0, f64::INFINITY, &mut st)
                    .unwrap();
                es.start_valid = false;
            });
            y[0]
        };
        let reference = run(1.0 / 6400.0);
        let e: Vec<f64> = [0.01, 0.005, 0.0025]
            .iter()
            .map(|h| (run(*h) - reference).abs())
            .collect();
        for i in 0..2 {
            let ratio = e[i] / e[i + 1];
            assert!((12.0..20.0).contains(&ratio), "errors {e:?}, ratio {ratio}");
        }
    }

    /// A step input at a breakpoint between output times: both adaptive
    /// methods end a step on it and integrate `y' = u(t)` exactly (a
    /// piecewise-constant right-hand side), with no rejected step; the
    /// step that ends on it sees the input from the left.
    #[test]
    fn adaptive_steps_end_on_breakpoints() {
        struct StepInput {
            at: [f64; 1],
            left_seen: bool,
        }
        impl OdeSystem for StepInput {
            fn rhs(&mut self, t: f64, _y: &[f64], dy: &mut [f64]) -> Result<()> {
                if t < self.at[0] && t > self.at[0] - 1e-9 {
                    self.left_seen = true;
                }
                dy[0] = if t >= self.at[0] { 1.0 } else { 0.0 };
                Ok(())
            }
            fn breakpoints(&self) -> &[f64] {
                &self.at
            }
        }
        for m in [
            Integrator::Dopri5 {
                rtol: 1e-8,
                atol: 1e-10,
                initial_step: 0.0,
                max_step: 0.0,
            },
            Integrator::Rosw {
                rtol: 1e-8,
                atol: 1e-10,
                initial_step: 0.0,
                max_step: 0.0,
            },
            Integrator::Expo {
                rtol: 1e-8,
                atol: 1e-10,
                initial_step: 0.0,
                max_step: 0.0,
            },
        ] {
            let mut sys = StepInput {
                at: [0.37],
                left_seen: false,
            };
            let mut last = 0.0;
            let st = integrate_with(&mut sys, m, &[0.0], 0.0, 1.0, 0.5, &mut |_, y| {
                last = y[0];
                Ok(Flow::Continue)
            })
            .unwrap();
            assert!((last - 0.63).abs() <= 1e-14, "{m:?}: y(1) = {last}");
            assert_eq!(st.rejected, 0, "{m:?}");
            assert!(sys.left_seen, "{m:?}");
        }
    }
}
