//! Nonlinear time simulation (docs/theory.md section 4): equations of motion in
//! quasi-coordinates with quaternion attitude, hinges fixed / free / driven
//! with the coupling updated as they turn, RK4 and Dormand-Prince 5(4), and
//! MCAP logs. `docs/simulation.md` is the user's reference.
//!
//! State `y = [X_N (3), q_NB (4, w first), theta (DOF hinges), eta, nu]`:
//! `X_N` the position of `O` in N (m), `q_NB` the attitude (B to N),
//! `nu = [v, omega, thetadot, etadot]` in B components.
#![allow(non_snake_case)]

mod control;
mod dynamics;
mod integrate;
mod log;
mod profile;
mod scenario;

pub use control::{PdController, Slew};
pub use dynamics::{Dynamics, Equations, Evaluation, Workspace};
pub use integrate::{integrate, Method, OdeSystem, Stats};
pub use log::{input_hash, run_metadata, work_metadata, McapSink, SCHEMAS};
pub use profile::{HingeProfile, Profile};
pub use scenario::{
    load_scenario, parse_scenario, scenario_from_table, Initial, InputProfile, Scenario,
};

use nalgebra::{DVector, Matrix3, Quaternion, UnitQuaternion, Vector3};

use crate::assembly::Assembler;
use crate::error::{Error, Result};
use crate::linear::{InputKind, InputSpec, NodeRef, OutputKind, OutputSpec};
use crate::model::HingeKind;

/// One logged sample.
#[derive(Debug, Clone, Default)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Attitude `q_NB` (w, x, y, z).
    pub quaternion: [f64; 4],
    /// Body rate `omega`, rad/s, B.
    pub omega: [f64; 3],
    /// Velocity of `O`, m/s, B.
    pub velocity: [f64; 3],
    /// Position of `O`, m, N.
    pub position: [f64; 3],
    /// Per appendage: (name, angle rad, rate rad/s, drive torque N m (driven hinges, else 0), kind).
    pub hinges: Vec<(String, f64, f64, f64, HingeKind)>,
    /// Per component: (name, eta, etadot).
    pub modes: Vec<(String, Vec<f64>, Vec<f64>)>,
    /// Input channel values (name, value).
    pub inputs: Vec<(String, f64)>,
    /// Controller torque, N m, B (zero without a controller).
    pub control_torque: [f64; 3],
    /// Node outputs (name, 3 values).
    pub nodes: Vec<(String, [f64; 3])>,
    /// Kinetic energy, J.
    pub kinetic: f64,
    /// Elastic + hinge-spring energy, J.
    pub potential: f64,
    /// Linear momentum in N, kg m/s.
    pub momentum_n: [f64; 3],
    /// Angular momentum about the inertial origin in N, kg m^2/s.
    pub angular_momentum_n: [f64; 3],
}

/// Where samples go (an MCAP log, a vector in tests).
pub trait Sink {
    /// Record one sample.
    fn sample(&mut self, s: &Sample) -> Result<()>;
}

impl Sink for Vec<Sample> {
    fn sample(&mut self, s: &Sample) -> Result<()> {
        self.push(s.clone());
        Ok(())
    }
}

#[derive(Debug, Clone)]
enum Channel {
    /// A fixed generalised-force direction (force / torque at O, hinge
    /// torque): its non-zero entries `(nu index, value)`.
    Fixed(Vec<(usize, f64)>),
    /// A node force / torque: row of the node Jacobian (updated with the hinge angles).
    Node(NodeRef, usize),
}

#[derive(Debug, Clone)]
struct SimInput {
    name: String,
    profile: Profile,
    channel: Channel,
}

/// A simulation ready to run: dynamics, inputs, hinge profiles, controller.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The equations.
    pub dynamics: Dynamics,
    /// The scenario.
    pub scenario: Scenario,
    names: Vec<String>,
    kinds: Vec<HingeKind>,
    inputs: Vec<SimInput>,
    /// (appendage, nu index, profile)
    driven: Vec<(usize, usize, HingeProfile)>,
    pos0: DVector<f64>,
    nodes: Vec<(String, NodeRef, OutputKind)>,
    components: Vec<(String, std::ops::Range<usize>)>,
    y0: Vec<f64>,
    /// The highest natural frequency of the assembled model at the initial angles, Hz.
    pub max_frequency_hz: f64,
    /// A torque about `O`, N m, B components, added to the controller's (zero
    /// unless set): the hold of an external, sampled controller (the Python
    /// module's `controller=` callable) between its steps. Logged in
    /// `control_torque`.
    pub external_torque: Vector3<f64>,
}

/// Buffers of one right-hand-side evaluation.
#[derive(Debug, Clone)]
struct RhsWork {
    nu: Vec<f64>,
    f: Vec<f64>,
    theta: Vec<f64>,
    driven: Vec<(usize, f64)>,
    input_values: Vec<f64>,
    dynamics: dynamics::Workspace,
}

struct Extras {
    theta: Vec<f64>,
    nu: DVector<f64>,
    input_values: Vec<f64>,
    control: Vector3<f64>,
    eval: Evaluation,
}

fn q_of(y: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(y[3], y[4], y[5], y[6]))
}

impl Simulation {
    /// Set up `scenario` on the spacecraft of `asm` (invariants reused; the
    /// model is assembled once at the initial hinge angles).
    pub fn new(asm: &Assembler, scenario: &Scenario) -> Result<Simulation> {
        let sc = &asm.spacecraft;
        let ini = &scenario.initial;
        let mut angles = sc.default_angles();
        for (name, a) in &ini.hinge_angles {
            let i = sc.appendage_index(name).ok_or_else(|| {
                Error::invalid(
                    "initial.hinge_angles_deg",
                    format!("no appendage named `{name}`"),
                )
            })?;
            angles[i] = *a;
        }
        for name in scenario.hinges.keys() {
            let i = sc
                .appendage_index(name)
                .ok_or_else(|| Error::invalid("hinge", format!("no appendage named `{name}`")))?;
            if sc.appendages[i].hinge.kind != HingeKind::Driven {
                return Err(Error::invalid(
                    format!("hinge `{name}`"),
                    "has a profile but is not a driven hinge (model.toml: hinge.kind = \"driven\")",
                ));
            }
        }
        let model = asm.assemble_at(&angles)?;
        let dynamics = Dynamics::new(asm, &model, scenario.equations)?;
        let lay = &model.layout;
        let n = lay.n;
        // neutral positions: hinge springs at the model angle
        let mut pos0 = DVector::zeros(n);
        let mut driven = Vec::new();
        for (i, a) in sc.appendages.iter().enumerate() {
            if let Some(j) = lay.hinge[i] {
                pos0[j] = a.hinge.angle;
                if a.hinge.kind == HingeKind::Driven {
                    let p = match scenario.hinges.get(&a.name) {
                        Some(HingeProfile::Rate { rate, .. }) => HingeProfile::Rate {
                            theta0: angles[i],
                            rate: *rate,
                        },
                        Some(HingeProfile::Slew {
                            angle,
                            start,
                            duration,
                            ..
                        }) => HingeProfile::Slew {
                            theta0: angles[i],
                            angle: *angle,
                            start: *start,
                            duration: *duration,
                        },
                        Some(p) => p.clone(),
                        None => HingeProfile::Rate {
                            theta0: angles[i],
                            rate: a.hinge.rate,
                        },
                    };
                    driven.push((i, j, p));
                }
            }
        }
        for name in ini.hinge_rates.keys() {
            let i = sc.appendage_index(name).ok_or_else(|| {
                Error::invalid(
                    "initial.hinge_rates_deg_s",
                    format!("no appendage named `{name}`"),
                )
            })?;
            if sc.appendages[i].hinge.kind != HingeKind::Free {
                return Err(Error::invalid(
                    "initial.hinge_rates_deg_s",
                    format!("`{name}` is not a free hinge (driven hinges follow their profile)"),
                ));
            }
        }
        // inputs
        let mut inputs = Vec::new();
        for ip in &scenario.inputs {
            let spec = InputSpec::parse(&ip.channel)?;
            if spec.axes.len() > 1 {
                return Err(Error::invalid(
                    format!("input `{}`", ip.channel),
                    "name one channel with its axis, e.g. torque_z",
                ));
            }
            let ch = crate::linear::input_channels(sc, &model, std::slice::from_ref(&spec))?;
            let c = ch
                .into_iter()
                .next()
                .ok_or_else(|| Error::invalid(format!("input `{}`", ip.channel), "no channel"))?;
            let channel = match (&c.kind, &c.node, c.axis) {
                (InputKind::NodeForce(_), Some(nd), Some(a)) => Channel::Node(nd.clone(), a),
                (InputKind::NodeTorque(_), Some(nd), Some(a)) => Channel::Node(nd.clone(), 3 + a),
                _ => Channel::Fixed(
                    c.column
                        .iter()
                        .enumerate()
                        .filter(|(_, v)| **v != 0.0)
                        .map(|(j, v)| (j, *v))
                        .collect(),
                ),
            };
            inputs.push(SimInput {
                name: c.name,
                profile: ip.profile.clone(),
                channel,
            });
        }
        let mut nodes = Vec::new();
        for o in &scenario.outputs {
            let spec = OutputSpec::parse(o)?;
            let nd = match &spec.kind {
                OutputKind::NodeDisp(s)
                | OutputKind::NodeVel(s)
                | OutputKind::NodeAcc(s)
                | OutputKind::NodeRate(s) => s.clone(),
                _ => {
                    return Err(Error::invalid(
                        format!("output `{o}`"),
                        "only node outputs (disp/vel/acc/rate@NODE) are logged separately",
                    ))
                }
            };
            nodes.push((o.clone(), NodeRef::resolve(sc, &nd)?, spec.kind.clone()));
        }
        let mut components = Vec::new();
        if let Some(b) = &sc.body {
            components.push((b.name.clone(), lay.body.clone()));
        }
        for (a, r) in sc.appendages.iter().zip(&lay.appendages) {
            components.push((a.name.clone(), r.clone()));
        }
        // initial state
        let mut y = vec![0.0; 2 * n + 1];
        y[0..3].copy_from_slice(ini.position.as_slice());
        let q = ini.attitude.quaternion();
        y[3..7].copy_from_slice(&[q.w, q.i, q.j, q.k]);
        let nu0 = n + 1;
        for d in 0..3 {
            y[nu0 + d] = ini.velocity[d];
            y[nu0 + 3 + d] = ini.rate[d];
        }
        for (i, a) in sc.appendages.iter().enumerate() {
            if let Some(j) = lay.hinge[i] {
                y[j + 1] = angles[i];
                if let Some(r) = ini.hinge_rates.get(&a.name) {
                    y[nu0 + j] = *r;
                }
            }
        }
        for (which, map) in [(0usize, &ini.modes), (1, &ini.mode_rates)] {
            for (name, vals) in map {
                let (_, r) = components.iter().find(|(c, _)| c == name).ok_or_else(|| {
                    Error::invalid("initial.modes", format!("no component named `{name}`"))
                })?;
                if vals.len() > r.len() {
                    return Err(Error::invalid(
                        "initial.modes",
                        format!(
                            "`{name}` has {} modes, {} values given",
                            r.len(),
                            vals.len()
                        ),
                    ));
                }
                for (k, v) in vals.iter().enumerate() {
                    let j = r.start + k;
                    if which == 0 {
                        y[j + 1] = *v;
                    } else {
                        y[nu0 + j] = *v;
                    }
                }
            }
        }
        for (_, j, p) in &driven {
            let (th, rate, _) = p.at(0.0);
            y[j + 1] = th;
            y[nu0 + j] = rate;
        }
        let kinds: Vec<HingeKind> = sc.appendages.iter().map(|a| a.hinge.kind).collect();
        let modes = crate::assembly::system_modes(&model, &kinds)?;
        let max_frequency_hz = modes.frequencies_hz.iter().cloned().fold(0.0, f64::max);
        if let Method::Rk4 { step } = scenario.method {
            let w = 2.0 * std::f64::consts::PI * max_frequency_hz;
            if w * step > 2.8 {
                return Err(Error::invalid(
                    "integrator.step",
                    format!(
                        "the model has a mode at {max_frequency_hz:.4} Hz, above what RK4 with step {step} s can follow (Nyquist frequency {:.4} Hz; RK4 is unstable for omega h > 2.83): use step <= {:.3e} s (about 20 steps per period: {:.3e} s) or the adaptive dopri5 integrator",
                        0.5 / step,
                        2.8 / w,
                        1.0 / (20.0 * max_frequency_hz)
                    ),
                ));
            }
        }
        Ok(Simulation {
            dynamics,
            scenario: scenario.clone(),
            names: sc.appendages.iter().map(|a| a.name.clone()).collect(),
            kinds,
            inputs,
            driven,
            pos0,
            nodes,
            components,
            y0: y,
            max_frequency_hz,
            external_torque: Vector3::zeros(),
        })
    }

    /// The initial state vector.
    pub fn initial_state(&self) -> &[f64] {
        &self.y0
    }

    /// Work buffers for [`Simulation::forces`] and the fast right-hand side.
    fn work(&self) -> RhsWork {
        let n = self.dynamics.n();
        RhsWork {
            nu: vec![0.0; n],
            f: vec![0.0; n],
            theta: vec![0.0; self.names.len()],
            driven: Vec::with_capacity(self.driven.len()),
            input_values: Vec::with_capacity(self.inputs.len()),
            dynamics: self.dynamics.workspace(),
        }
    }

    /// Fill `w` at `(t, y)`: `nu` (driven rates imposed), the hinge angles,
    /// the driven accelerations and the generalised forces
    /// `-K (q - q0) - D nu + inputs + controller`; returns the controller torque.
    #[inline(always)]
    fn forces(&self, t: f64, y: &[f64], w: &mut RhsWork) -> Vector3<f64> {
        let dy = &self.dynamics;
        let n = dy.n();
        let nu0 = n + 1;
        w.nu.copy_from_slice(&y[nu0..nu0 + n]);
        for (i, th) in w.theta.iter_mut().enumerate() {
            *th = match dy.model.layout.hinge[i] {
                Some(j) => y[j + 1],
                None => dy.neutral_angle(i),
            };
        }
        // generalised forces: -K (q - q0) - D nu
        w.f[..6.min(n)].fill(0.0);
        for ((((f, k), c), (q, q0)), v) in w.f[6..]
            .iter_mut()
            .zip(&dy.k_diag.as_slice()[6..])
            .zip(&dy.c_diag.as_slice()[6..])
            .zip(y[7..n + 1].iter().zip(&self.pos0.as_slice()[6..]))
            .zip(&w.nu[6..])
        {
            *f = -k * (q - q0) - c * v;
        }
        w.driven.clear();
        for (i, j, p) in &self.driven {
            let (th, rate, acc) = p.at(t);
            w.nu[*j] = rate;
            w.theta[*i] = th;
            w.driven.push((*j, acc));
            w.f[*j] = -dy.k_diag[*j] * (th - self.pos0[*j]) - dy.c_diag[*j] * rate;
        }
        // inputs
        w.input_values.clear();
        let mut Cs: Option<Vec<Matrix3<f64>>> = None;
        for inp in &self.inputs {
            let u = inp.profile.value(t);
            w.input_values.push(u);
            if u == 0.0 {
                continue;
            }
            match &inp.channel {
                Channel::Fixed(c) => {
                    for &(j, v) in c {
                        w.f[j] += u * v;
                    }
                }
                Channel::Node(nd, row) => {
                    let cs = Cs.get_or_insert_with(|| dy.rotations(&w.theta));
                    let J = nd.jacobian_with(&dy.model, cs);
                    for j in 0..n {
                        w.f[j] += u * J[(*row, j)];
                    }
                }
            }
        }
        let mut control = Vector3::zeros();
        if let Some(c) = &self.scenario.controller {
            let om = Vector3::new(w.nu[3], w.nu[4], w.nu[5]);
            control = c.torque(t, [y[3], y[4], y[5], y[6]], &om);
            for d in 0..3 {
                w.f[3 + d] += control[d];
            }
        }
        if self.external_torque != Vector3::zeros() {
            control += self.external_torque;
            for d in 0..3 {
                w.f[3 + d] += self.external_torque[d];
            }
        }
        control
    }

    fn eval(&self, t: f64, y: &[f64]) -> Result<Extras> {
        let mut w = self.work();
        let control = self.forces(t, y, &mut w);
        let nu = DVector::from_column_slice(&w.nu);
        let f = DVector::from_column_slice(&w.f);
        let eval = self.dynamics.evaluate(&w.theta, &nu, &f, &w.driven)?;
        Ok(Extras {
            theta: w.theta,
            nu,
            input_values: w.input_values,
            control,
            eval,
        })
    }

    /// The sample at `(t, y)`.
    pub fn sample(&self, t: f64, y: &[f64]) -> Result<Sample> {
        let ex = self.eval(t, y)?;
        let dy = &self.dynamics;
        let n = dy.n();
        let nu = &ex.nu;
        let q = q_of(y);
        let R = q.to_rotation_matrix().into_inner();
        let X = Vector3::new(y[0], y[1], y[2]);
        let pi = &ex.eval.momentum;
        let p = R * Vector3::new(pi[0], pi[1], pi[2]);
        let h = R * Vector3::new(pi[3], pi[4], pi[5]) + X.cross(&p);
        let mut potential = 0.0;
        for j in 6..n {
            let qj = if let Some((_, _, pr)) = self.driven.iter().find(|(_, k, _)| *k == j) {
                pr.at(t).0
            } else {
                y[j + 1]
            };
            potential += 0.5 * dy.k_diag[j] * (qj - self.pos0[j]).powi(2);
        }
        let lay = &dy.model.layout;
        let hinges = (0..self.names.len())
            .map(|i| {
                let (rate, _) = match lay.hinge[i] {
                    Some(j) => (nu[j], 0),
                    None => (0.0, 0),
                };
                (
                    self.names[i].clone(),
                    ex.theta[i],
                    rate,
                    ex.eval.drive_torque[i],
                    self.kinds[i],
                )
            })
            .collect();
        let modes = self
            .components
            .iter()
            .map(|(name, r)| {
                (
                    name.clone(),
                    r.clone().map(|j| y[j + 1]).collect(),
                    r.clone().map(|j| nu[j]).collect(),
                )
            })
            .collect();
        let mut nodes = Vec::new();
        if !self.nodes.is_empty() {
            let Cs = dy.rotations(&ex.theta);
            let w = Vector3::new(nu[3], nu[4], nu[5]);
            for (name, nd, kind) in &self.nodes {
                let J = nd.jacobian_with(&dy.model, &Cs);
                let vel = J.rows(0, 3) * nu;
                let v = match kind {
                    OutputKind::NodeVel(_) => vel,
                    OutputKind::NodeRate(_) => J.rows(3, 3) * nu,
                    OutputKind::NodeAcc(_) => {
                        let a = J.rows(0, 3) * &ex.eval.nudot;
                        let c = w.cross(&Vector3::new(vel[0], vel[1], vel[2]));
                        DVector::from_fn(3, |r, _| a[r] + c[r])
                    }
                    _ => {
                        // elastic displacement: the modal columns times eta
                        let mut d = DVector::zeros(3);
                        for j in lay.body.start..n {
                            for r in 0..3 {
                                d[r] += J[(r, j)] * y[j + 1];
                            }
                        }
                        d
                    }
                };
                nodes.push((name.clone(), [v[0], v[1], v[2]]));
            }
        }
        Ok(Sample {
            t,
            quaternion: [y[3], y[4], y[5], y[6]],
            omega: [nu[3], nu[4], nu[5]],
            velocity: [nu[0], nu[1], nu[2]],
            position: [X.x, X.y, X.z],
            hinges,
            modes,
            inputs: self
                .inputs
                .iter()
                .map(|i| i.name.clone())
                .zip(ex.input_values.iter().cloned())
                .collect(),
            control_torque: [ex.control.x, ex.control.y, ex.control.z],
            nodes,
            kinetic: ex.eval.kinetic,
            potential,
            momentum_n: [p.x, p.y, p.z],
            angular_momentum_n: [h.x, h.y, h.z],
        })
    }

    /// Run the scenario, sending a sample every log interval to `sink` and
    /// calling `progress(t, duration)` after each. On an error the samples up
    /// to it have been sent.
    pub fn run(
        &mut self,
        sink: &mut dyn Sink,
        progress: &mut dyn FnMut(f64, f64),
    ) -> Result<Stats> {
        let y0 = self.y0.clone();
        let method = self.scenario.method;
        let (dur, dt) = (self.scenario.duration, self.scenario.log_interval);
        let me: &Simulation = self;
        let mut sys = Rhs::new(me);
        let mut out = |t: f64, y: &[f64]| -> Result<bool> {
            let s = me.sample(t, y)?;
            sink.sample(&s)?;
            progress(t, dur);
            Ok(true)
        };
        integrate(&mut sys, method, &y0, 0.0, dur, dt, &mut out)
    }
}

/// The right-hand side as an ODE system (for benches and custom drivers),
/// with its work buffers: an evaluation allocates nothing (unless an input
/// acts at a node, or an appendage hangs on the flexible body).
pub struct Rhs<'a> {
    /// The simulation.
    pub sim: &'a Simulation,
    work: RhsWork,
    arch: pulp::Arch,
}

impl<'a> Rhs<'a> {
    /// The right-hand side of `sim`.
    pub fn new(sim: &'a Simulation) -> Rhs<'a> {
        Rhs {
            sim,
            work: sim.work(),
            arch: pulp::Arch::new(),
        }
    }
}

/// One right-hand-side evaluation, compiled by pulp for each SIMD level.
struct RhsCall<'a, 'b> {
    sim: &'a Simulation,
    work: &'b mut RhsWork,
    t: f64,
    y: &'b [f64],
    out: &'b mut [f64],
}

impl pulp::WithSimd for RhsCall<'_, '_> {
    type Output = Result<()>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Result<()> {
        let RhsCall {
            sim,
            work: w,
            t,
            y,
            out,
        } = self;
        let dy = &sim.dynamics;
        let n = dy.n();
        sim.forces(t, y, w);
        dy.accelerations(
            &w.theta,
            &w.nu,
            &mut w.f,
            &w.driven,
            &mut w.dynamics,
            &mut out[n + 1..2 * n + 1],
        )?;
        let nu = &w.nu;
        // Xdot = R_NB v
        let (qw, qx, qy, qz) = (y[3], y[4], y[5], y[6]);
        let q = q_of(y);
        let v = q.transform_vector(&Vector3::new(nu[0], nu[1], nu[2]));
        out[0..3].copy_from_slice(v.as_slice());
        // qdot = 1/2 q (x) [0, omega]
        let (p, qq, r) = (nu[3], nu[4], nu[5]);
        out[3] = 0.5 * (-qx * p - qy * qq - qz * r);
        out[4] = 0.5 * (qw * p + qy * r - qz * qq);
        out[5] = 0.5 * (qw * qq + qz * p - qx * r);
        out[6] = 0.5 * (qw * r + qx * qq - qy * p);
        out[7..n + 1].copy_from_slice(&nu[6..n]);
        Ok(())
    }
}

impl OdeSystem for Rhs<'_> {
    fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) -> Result<()> {
        self.arch.dispatch(RhsCall {
            sim: self.sim,
            work: &mut self.work,
            t,
            y,
            out,
        })
    }

    fn project(&mut self, y: &mut [f64]) {
        let nq = (y[3] * y[3] + y[4] * y[4] + y[5] * y[5] + y[6] * y[6]).sqrt();
        if nq > 0.0 && nq.is_finite() {
            for v in &mut y[3..7] {
                *v /= nq;
            }
        }
    }
}
