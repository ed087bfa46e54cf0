//! Nonlinear time simulation (docs/theory.md section 4): equations of motion in
//! quasi-coordinates with quaternion attitude, hinges fixed / free / driven
//! with the coupling updated as they turn, RK4, Dormand-Prince 5(4) and the
//! linearly implicit Rosenbrock-W ROS34PW2, one control loop for every
//! controller ([`Controller`]: continuous or sampled with a zero-order
//! hold), and MCAP logs. `docs/simulation.md` is the user's reference.
//!
//! State `y = [X_N (3), q_NB (4, w first), theta (DOF hinges), eta, nu]`:
//! `X_N` the position of `O` in N (m), `q_NB` the attitude (B to N),
//! `nu = [v, omega, thetadot, etadot]` in B components.
#![allow(non_snake_case)]

mod control;
mod controller;
mod dynamics;
mod integrate;
pub mod metrics;
mod plant;
mod profile;
mod scenario;

/// The MCAP log (writer and reader) lives with the other outputs in [`crate::io::mcap_log`].
pub use crate::io::mcap_log::{
    input_hash, run_metadata, work_metadata, McapSink, RunStatus, SCHEMAS,
};
pub use control::{PdController, Slew};
pub use controller::{Controller, FnController, Pd, PD_ACTUATORS, PD_SENSORS};
pub use dynamics::{Dynamics, Equations, Evaluation, Workspace};
pub use integrate::{
    integrate, integrate_with, Flow, Integrator, ModalBlock, OdeSystem, Stats, MAX_STEPS,
    MIN_STEP_FACTOR,
};
pub use metrics::{Metrics, MetricsSink, MetricsSpec};
pub use plant::Plant;
pub use profile::{HingeProfile, Profile};
pub use scenario::{
    load_scenario, parse_scenario, scenario_from_table, Initial, InputProfile, Scenario,
};

use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::{DVector, Matrix3, Quaternion, UnitQuaternion, Vector3};

use crate::assembly::Assembler;
use crate::error::{Error, Result};
use crate::linear::{InputKind, InputSpec, NodeRef, OutputKind, OutputSpec};
use crate::model::{HingeKind, Spacecraft};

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

impl Channel {
    /// Add `u` times this channel's generalised-force direction to `f`. A
    /// node channel's Jacobian row is taken at the hinge angles `theta`,
    /// with the appendage rotations `cs` computed on first need and shared
    /// by every channel of one evaluation.
    fn add_to(
        &self,
        u: f64,
        dy: &Dynamics,
        theta: &[f64],
        cs: &mut Option<Vec<Matrix3<f64>>>,
        f: &mut [f64],
    ) {
        match self {
            Channel::Fixed(c) => {
                for &(j, v) in c {
                    f[j] += u * v;
                }
            }
            Channel::Node(nd, row) => {
                let cs = cs.get_or_insert_with(|| dy.rotations(theta));
                let J = nd.jacobian_with(&dy.model, cs);
                for j in 0..dy.n() {
                    f[j] += u * J[(*row, j)];
                }
            }
        }
    }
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
    /// The scenario's PD controller wired to its sensors and actuators.
    pd_wiring: Option<Wiring>,
    /// Where the right-hand side jumps (inputs' edges, driven hinges' and
    /// the PD slew's ends), s: increasing, inside the run.
    breakpoints: Vec<f64>,
}

/// One sensor of a [`Controller`], resolved (see `controller.rs` for the names).
#[derive(Debug, Clone)]
enum Sensor {
    /// `q_NB` component (w, x, y, z).
    Quat(usize),
    /// `nu` component (v, omega).
    Nu(usize),
    /// Position of `O`, N.
    Position(usize),
    /// Rotation vector of `q_NB`.
    Attitude(usize),
    /// Hinge angle of an appendage.
    HingeAngle(usize),
    /// Hinge rate (nu index; `None`: a fixed hinge, 0).
    HingeRate(Option<usize>),
    /// Modal coordinate / rate (nu index).
    Coord(usize),
    CoordRate(usize),
    /// Node output of `kind` on `axis`.
    Node(NodeRef, OutputKind, usize),
}

/// One actuator of a [`Controller`].
#[derive(Debug, Clone)]
enum Actuator {
    /// A generalised-force channel and, for a torque about `O`, its axis
    /// (logged as `control_torque`).
    Force {
        channel: Channel,
        torque_axis: Option<usize>,
    },
    /// `hinge_rate_command:NAME`: the rate of a driven hinge (entry of
    /// `Simulation::driven`), rad/s, held between samples.
    HingeRate(usize),
}

/// A controller's sensors and actuators resolved on the model.
#[derive(Debug, Clone)]
struct Wiring {
    sensors: Vec<Sensor>,
    actuators: Vec<Actuator>,
    needs_acceleration: bool,
    /// Per entry of `Simulation::driven`: its rate is commanded (an
    /// [`Actuator::HingeRate`]), so its angle and rate are states.
    commanded: Vec<bool>,
}

/// A [`Controller`] wired to a [`Simulation`] (made by [`ControlLoop::new`],
/// run by [`Simulation::run_with`]).
pub struct ControlLoop {
    wiring: Wiring,
    ctl: RefCell<Box<dyn Controller>>,
    interval: Option<f64>,
    /// The command held since the last sample (sampled controllers).
    held: RefCell<Vec<f64>>,
    sensors_buf: RefCell<Vec<f64>>,
    name: String,
}

impl std::fmt::Debug for ControlLoop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ControlLoop")
            .field("controller", &self.name)
            .field("interval", &self.interval)
            .finish()
    }
}

impl ControlLoop {
    /// Wire `controller`'s sensors and actuators (names: `controller.rs`)
    /// to `sim`, whose spacecraft is `asm`'s. Errors name the unknown
    /// sensor or actuator.
    pub fn new(
        asm: &Assembler,
        sim: &Simulation,
        controller: Box<dyn Controller>,
    ) -> Result<ControlLoop> {
        let interval = controller.sample_interval();
        if let Some(h) = interval {
            if !(h.is_finite() && h > 0.0) {
                return Err(Error::invalid(
                    "controller",
                    format!("sample interval {h} s: expected a finite interval > 0"),
                ));
            }
        }
        let wiring = sim.wire(
            &asm.spacecraft,
            &controller.sensors(),
            &controller.actuators(),
        )?;
        if wiring.needs_acceleration && interval.is_none() {
            return Err(Error::invalid(
                "controller",
                "acc@NODE sensors need a sampled controller (a sample interval): a continuous one would make an algebraic loop",
            ));
        }
        if wiring.commanded.contains(&true) && interval.is_none() {
            return Err(Error::invalid(
                "controller",
                "hinge_rate_command:NAME actuators need a sampled controller (a sample interval): the commanded rate is held between samples",
            ));
        }
        let na = wiring.actuators.len();
        let ns = wiring.sensors.len();
        Ok(ControlLoop {
            name: controller.describe(),
            wiring,
            ctl: RefCell::new(controller),
            interval,
            held: RefCell::new(vec![0.0; na]),
            sensors_buf: RefCell::new(vec![0.0; ns]),
        })
    }

    /// The controller's name and sampling, for the log metadata.
    pub fn describe(&self) -> String {
        self.name.clone()
    }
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
    /// Sensor and actuator values of a continuous controller.
    sens: Vec<f64>,
    act: Vec<f64>,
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
            let (channel, _, name) = resolve_input(sc, &model, &ip.channel)?;
            inputs.push(SimInput {
                name,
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
        if let Integrator::Rk4 { step } = scenario.method {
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
        let mut sim = Simulation {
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
            pd_wiring: None,
            breakpoints: Vec::new(),
        };
        sim.breakpoints = sim.find_breakpoints();
        if scenario.controller.is_some() {
            let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
            sim.pd_wiring = Some(sim.wire(sc, &names(&PD_SENSORS), &names(&PD_ACTUATORS))?);
        }
        Ok(sim)
    }

    /// The times where the scenario's inputs, driven-hinge profiles or PD
    /// slew jump, s (increasing, without repeats, inside `(0, duration)`).
    fn find_breakpoints(&self) -> Vec<f64> {
        let mut b = Vec::new();
        for i in &self.inputs {
            i.profile.breakpoints(&mut b);
        }
        for (_, _, p) in &self.driven {
            p.breakpoints(&mut b);
        }
        if let Some(sl) = self
            .scenario
            .controller
            .as_ref()
            .and_then(|c| c.slew.as_ref())
        {
            b.extend([sl.start, sl.start + sl.duration]);
        }
        let end = self.scenario.duration;
        b.retain(|t| t.is_finite() && *t > 0.0 && *t < end);
        b.sort_by(f64::total_cmp);
        b.dedup();
        b
    }

    /// Resolve sensor and actuator names (see `controller.rs`).
    fn wire(&self, sc: &Spacecraft, sensors: &[String], actuators: &[String]) -> Result<Wiring> {
        let model = &self.dynamics.model;
        let lay = &model.layout;
        let axis_of = |c: Option<char>| match c {
            Some('x') => Some(0),
            Some('y') => Some(1),
            Some('z') => Some(2),
            _ => None,
        };
        let mut out = Vec::new();
        let mut needs_acceleration = false;
        for name in sensors {
            let bad =
                |why: &str| Error::invalid(format!("controller sensor `{name}`"), why.to_string());
            let app = |a: &str| {
                sc.appendage_index(a)
                    .ok_or_else(|| bad(&format!("no appendage named `{a}`")))
            };
            let simple = name
                .rsplit_once('_')
                .and_then(|(b, a)| Some((b, axis_of(a.chars().next()).filter(|_| a.len() == 1)?)));
            let s = match (name.as_str(), simple) {
                ("q_w", _) => Sensor::Quat(0),
                ("q_x", _) => Sensor::Quat(1),
                ("q_y", _) => Sensor::Quat(2),
                ("q_z", _) => Sensor::Quat(3),
                (_, Some(("omega" | "rate", a))) => Sensor::Nu(3 + a),
                (_, Some(("velocity", a))) => Sensor::Nu(a),
                (_, Some(("position", a))) => Sensor::Position(a),
                (_, Some(("attitude", a))) => Sensor::Attitude(a),
                _ => {
                    if let Some(a) = name.strip_prefix("hinge_angle:") {
                        Sensor::HingeAngle(app(a)?)
                    } else if let Some(a) = name.strip_prefix("hinge_rate:") {
                        Sensor::HingeRate(lay.hinge[app(a)?])
                    } else if let Some((rate, rest)) = name
                        .strip_prefix("modes:")
                        .map(|r| (false, r))
                        .or_else(|| name.strip_prefix("mode_rates:").map(|r| (true, r)))
                    {
                        let (comp, k) = rest.rsplit_once(':').ok_or_else(|| {
                            bad("expected modes:COMPONENT:K (K = 1 for the first kept mode)")
                        })?;
                        let k: usize = k.parse().map_err(|_| {
                            bad("expected modes:COMPONENT:K with K a mode number from 1")
                        })?;
                        let (_, r) = self
                            .components
                            .iter()
                            .find(|(c, _)| c == comp)
                            .ok_or_else(|| bad(&format!("no flexible component named `{comp}`")))?;
                        if k == 0 || k > r.len() {
                            return Err(bad(&format!(
                                "`{comp}` keeps {} modes, expected K in 1..={}",
                                r.len(),
                                r.len()
                            )));
                        }
                        let j = r.start + k - 1;
                        if rate {
                            Sensor::CoordRate(j)
                        } else {
                            Sensor::Coord(j)
                        }
                    } else {
                        let spec = OutputSpec::parse(name)?;
                        let node = match &spec.kind {
                            OutputKind::NodeDisp(s)
                            | OutputKind::NodeVel(s)
                            | OutputKind::NodeAcc(s)
                            | OutputKind::NodeRate(s) => s.clone(),
                            _ => return Err(bad("expected one of the sensors listed in docs/simulation.md (q_w, omega_x, hinge_angle:NAME, modes:COMPONENT:K, rate_x@NODE, ...)")),
                        };
                        if spec.axes.len() != 1 {
                            return Err(bad("name one axis, e.g. rate_z@COMPONENT:GRID"));
                        }
                        needs_acceleration |= matches!(spec.kind, OutputKind::NodeAcc(_));
                        Sensor::Node(
                            NodeRef::resolve(sc, &node)?,
                            spec.kind.clone(),
                            spec.axes[0],
                        )
                    }
                }
            };
            out.push(s);
        }
        let mut acts = Vec::new();
        let mut commanded = vec![false; self.driven.len()];
        for name in actuators {
            if let Some(a) = name.strip_prefix("hinge_rate_command:") {
                let bad =
                    |why: String| Error::invalid(format!("controller actuator `{name}`"), why);
                let i = sc
                    .appendage_index(a)
                    .ok_or_else(|| bad(format!("no appendage named `{a}`")))?;
                let k = self
                    .driven
                    .iter()
                    .position(|(d, _, _)| *d == i)
                    .ok_or_else(|| {
                        bad(format!(
                            "`{a}` is not a driven hinge (model.toml: hinge.kind = \"driven\")"
                        ))
                    })?;
                if commanded[k] {
                    return Err(bad("named twice".to_string()));
                }
                if self.scenario.hinges.contains_key(a) {
                    return Err(bad(format!(
                        "the scenario also gives `{a}` a profile ([hinges.{a}]): a hinge follows either its profile or the command"
                    )));
                }
                commanded[k] = true;
                acts.push(Actuator::HingeRate(k));
                continue;
            }
            let (channel, kind, _) = resolve_input(sc, model, name)?;
            let torque_axis = match (&kind, name.as_str()) {
                (InputKind::Torque, n) => axis_of(n.chars().last()),
                _ => None,
            };
            acts.push(Actuator::Force {
                channel,
                torque_axis,
            });
        }
        Ok(Wiring {
            sensors: out,
            actuators: acts,
            needs_acceleration,
            commanded,
        })
    }

    /// Sensor values at `(t, y)` with `nu` (driven rates imposed), the hinge
    /// angles and, for node accelerations, `nudot`.
    #[allow(clippy::too_many_arguments)]
    fn read_sensors(
        &self,
        y: &[f64],
        nu: &[f64],
        theta: &[f64],
        nudot: Option<&[f64]>,
        sensors: &[Sensor],
        out: &mut [f64],
    ) {
        let dy = &self.dynamics;
        let n = dy.n();
        let mut Cs: Option<Vec<Matrix3<f64>>> = None;
        for (o, s) in out.iter_mut().zip(sensors) {
            *o = match s {
                Sensor::Quat(i) => y[3 + i],
                Sensor::Nu(i) => nu[*i],
                Sensor::Position(i) => y[*i],
                Sensor::Attitude(i) => {
                    let sg = if y[3] < 0.0 { -2.0 } else { 2.0 };
                    sg * y[4 + i]
                }
                Sensor::HingeAngle(i) => theta[*i],
                Sensor::HingeRate(j) => j.map_or(0.0, |j| nu[j]),
                Sensor::Coord(j) => y[j + 1],
                Sensor::CoordRate(j) => nu[*j],
                Sensor::Node(nd, kind, a) => {
                    let cs = Cs.get_or_insert_with(|| dy.rotations(theta));
                    let J = nd.jacobian_with(&dy.model, cs);
                    let row = |r: usize, x: &[f64]| (0..n).map(|j| J[(r, j)] * x[j]).sum::<f64>();
                    match kind {
                        OutputKind::NodeVel(_) => row(*a, nu),
                        OutputKind::NodeRate(_) => row(3 + a, nu),
                        OutputKind::NodeAcc(_) => {
                            let acc = nudot.map_or(0.0, |nd| row(*a, nd));
                            let vel = Vector3::new(row(0, nu), row(1, nu), row(2, nu));
                            let w = Vector3::new(nu[3], nu[4], nu[5]);
                            acc + w.cross(&vel)[*a]
                        }
                        _ => (dy.model.layout.body.start..n)
                            .map(|j| J[(*a, j)] * y[j + 1])
                            .sum(),
                    }
                }
            };
        }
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
            sens: Vec::new(),
            act: Vec::new(),
        }
    }

    /// Fill `w` at `(t, y)`: `nu` (driven rates imposed), the hinge angles,
    /// the driven accelerations and the generalised forces
    /// `-K (q - q0) - D nu + inputs + controller`; returns the controller torque.
    #[inline(always)]
    fn forces(
        &self,
        t: f64,
        y: &[f64],
        w: &mut RhsWork,
        lp: Option<&ControlLoop>,
    ) -> Result<Vector3<f64>> {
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
        let commanded = lp.map(|l| l.wiring.commanded.as_slice());
        for (k, (i, j, p)) in self.driven.iter().enumerate() {
            // a commanded hinge turns at the rate held in its state slot
            // (set by `apply_rate_commands`); the others follow their profile
            let (th, rate, acc) = match commanded {
                Some(c) if c[k] => (y[j + 1], y[nu0 + j], 0.0),
                _ => p.at(t),
            };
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
            inp.channel.add_to(u, dy, &w.theta, &mut Cs, &mut w.f);
        }
        let mut control = Vector3::zeros();
        if let Some(lp) = lp {
            let na = lp.wiring.actuators.len();
            w.act.resize(na, 0.0);
            if lp.interval.is_none() {
                w.sens.resize(lp.wiring.sensors.len(), 0.0);
                self.read_sensors(y, &w.nu, &w.theta, None, &lp.wiring.sensors, &mut w.sens);
                lp.ctl.borrow_mut().update(t, &w.sens, &mut w.act)?;
            } else {
                w.act.copy_from_slice(&lp.held.borrow());
            }
            for (a, &u) in lp.wiring.actuators.iter().zip(&w.act) {
                let Actuator::Force {
                    channel,
                    torque_axis,
                } = a
                else {
                    continue;
                };
                if let Some(ax) = torque_axis {
                    control[*ax] += u;
                }
                if u == 0.0 {
                    continue;
                }
                channel.add_to(u, dy, &w.theta, &mut Cs, &mut w.f);
            }
        }
        Ok(control)
    }

    /// The hinge angle of each appendage at `(t, y)`, rad: free and
    /// commanded hinges from the state, driven ones from their profile,
    /// fixed ones at their model angle.
    fn hinge_angles(&self, t: f64, y: &[f64], lp: Option<&ControlLoop>, out: &mut [f64]) {
        let dy = &self.dynamics;
        for (i, th) in out.iter_mut().enumerate() {
            *th = match dy.model.layout.hinge[i] {
                Some(j) => y[j + 1],
                None => dy.neutral_angle(i),
            };
        }
        let commanded = lp.map(|l| l.wiring.commanded.as_slice());
        for (k, (i, _, p)) in self.driven.iter().enumerate() {
            if !commanded.is_some_and(|c| c[k]) {
                out[*i] = p.at(t).0;
            }
        }
    }

    /// Put the held `hinge_rate_command:NAME` values of `lp` into the state
    /// `y` at `t`: each commanded driven hinge turns at its new rate from
    /// `t` on, and the velocities of the other coordinates jump so that their
    /// generalised momentum `(M nu)_F` is continuous: the rate change is the
    /// work of an impulsive drive torque on the hinge alone (the limit of a
    /// stiff rate loop), so the spacecraft's linear and angular momentum are
    /// conserved across it. `M` is the mass matrix at the hinge angles of
    /// `(t, y)`; `F` every coordinate but the driven hinges. With `initial`
    /// (the first command, at the start of the run) the rates are set
    /// without a jump: the initial state is the one the scenario gives, with
    /// the hinge turning at its first commanded rate.
    pub(crate) fn apply_rate_commands(
        &self,
        lp: &ControlLoop,
        t: f64,
        y: &mut [f64],
        initial: bool,
    ) -> Result<()> {
        let dy = &self.dynamics;
        let n = dy.n();
        let nu0 = n + 1;
        let held = lp.held.borrow();
        let mut delta = vec![0.0; n];
        let mut new_rates = Vec::new();
        for (a, act) in lp.wiring.actuators.iter().enumerate() {
            if let Actuator::HingeRate(k) = act {
                let j = self.driven[*k].1;
                let d = held[a] - y[nu0 + j];
                if d != 0.0 {
                    delta[j] = d;
                    new_rates.push((j, held[a]));
                }
            }
        }
        let set_rates = |y: &mut [f64]| {
            for &(j, r) in &new_rates {
                y[nu0 + j] = r;
            }
        };
        if new_rates.is_empty() {
            return Ok(());
        }
        if initial {
            set_rates(y);
            return Ok(());
        }
        let mut angles = vec![0.0; self.names.len()];
        self.hinge_angles(t, y, Some(lp), &mut angles);
        let mut is_driven = vec![false; n];
        for (_, j, _) in &self.driven {
            is_driven[*j] = true;
        }
        let free: Vec<usize> = (0..n).filter(|j| !is_driven[*j]).collect();
        let M = dy.mass_matrix(&angles);
        let nf = free.len();
        let Mff = nalgebra::DMatrix::from_fn(nf, nf, |r, c| M[(free[r], free[c])]);
        let b = DVector::from_fn(nf, |r, _| {
            (0..n).map(|c| M[(free[r], c)] * delta[c]).sum::<f64>()
        });
        let x = nalgebra::linalg::Cholesky::new(Mff)
            .ok_or_else(|| {
                Error::numerical(
                    "hinge rate command",
                    format!("the mass matrix is not positive definite at t = {t:.6} s"),
                )
            })?
            .solve(&b);
        for (r, &j) in free.iter().enumerate() {
            y[nu0 + j] -= x[r];
        }
        set_rates(y);
        Ok(())
    }

    /// Call a sampled controller at `(t, y)` and hold its command.
    fn sample_controller(
        &self,
        lp: &ControlLoop,
        t: f64,
        y: &[f64],
        w: &mut RhsWork,
    ) -> Result<()> {
        // sensors see the command held until now
        self.forces(t, y, w, Some(lp))?;
        let nudot = if lp.wiring.needs_acceleration {
            Some(self.nudot(w)?)
        } else {
            None
        };
        let mut sens = lp.sensors_buf.borrow_mut();
        self.read_sensors(
            y,
            &w.nu,
            &w.theta,
            nudot.as_deref(),
            &lp.wiring.sensors,
            &mut sens,
        );
        let mut held = lp.held.borrow_mut();
        lp.ctl.borrow_mut().update(t, &sens, &mut held)?;
        if let Some(i) = held.iter().position(|u| !u.is_finite()) {
            return Err(Error::numerical(
                "controller",
                format!(
                    "actuator {i} command {} at t = {t:.6} s is not finite",
                    held[i]
                ),
            ));
        }
        Ok(())
    }

    /// `nudot` at the state [`Simulation::forces`] left in `w`, by the
    /// fast kernel with `w`'s workspace (`w.f` becomes the total
    /// generalised force).
    fn nudot(&self, w: &mut RhsWork) -> Result<Vec<f64>> {
        let mut nudot = vec![0.0; self.dynamics.n()];
        self.dynamics.accelerations(
            &w.theta,
            &w.nu,
            &mut w.f,
            &w.driven,
            &mut w.dynamics,
            &mut nudot,
        )?;
        Ok(nudot)
    }

    fn eval(&self, t: f64, y: &[f64], lp: Option<&ControlLoop>, w: &mut RhsWork) -> Result<Extras> {
        let control = self.forces(t, y, w, lp)?;
        let nudot = DVector::from_vec(self.nudot(w)?);
        let nu = DVector::from_column_slice(&w.nu);
        let eval = self
            .dynamics
            .evaluation_of(&w.theta, &nu, nudot, &w.f, &w.driven);
        Ok(Extras {
            theta: w.theta.clone(),
            nu,
            input_values: w.input_values.clone(),
            control,
            eval,
        })
    }

    /// The sample at `(t, y)`, with the scenario's PD controller (if any)
    /// evaluated at `(t, y)`.
    pub fn sample(&self, t: f64, y: &[f64]) -> Result<Sample> {
        let lp = self.scenario_loop(false)?;
        self.sample_with(t, y, lp.as_ref(), &mut self.work())
    }

    /// The scenario's PD controller as a control loop (continuous, or
    /// sampled at `[controller] sample_interval` when `sampled`).
    pub(crate) fn scenario_loop(&self, sampled: bool) -> Result<Option<ControlLoop>> {
        let (Some(pd), Some(wiring)) = (&self.scenario.controller, &self.pd_wiring) else {
            return Ok(None);
        };
        let c = Pd {
            pd: pd.clone(),
            sample_interval: if sampled {
                self.scenario.control_interval
            } else {
                None
            },
        };
        Ok(Some(ControlLoop {
            name: c.describe(),
            interval: c.sample_interval,
            wiring: wiring.clone(),
            ctl: RefCell::new(Box::new(c)),
            held: RefCell::new(vec![0.0; 3]),
            sensors_buf: RefCell::new(vec![0.0; PD_SENSORS.len()]),
        }))
    }

    /// The sample at `(t, y)` under control loop `lp`, with the work
    /// buffers `w` (kept over a run's samples).
    fn sample_with(
        &self,
        t: f64,
        y: &[f64],
        lp: Option<&ControlLoop>,
        w: &mut RhsWork,
    ) -> Result<Sample> {
        let ex = self.eval(t, y, lp, w)?;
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
            let qj = match self.driven.iter().find(|(_, k, _)| *k == j) {
                // the driven angle of the evaluation (profile or command)
                Some((i, _, _)) => ex.theta[*i],
                None => y[j + 1],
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
    /// to it have been sent. The scenario's PD controller (if any) closes the
    /// loop, continuously or sampled (`[controller] sample_interval`).
    pub fn run(
        &mut self,
        sink: &mut dyn Sink,
        progress: &mut dyn FnMut(f64, f64),
    ) -> Result<Stats> {
        let lp = self.scenario_loop(true)?;
        self.run_with(sink, progress, lp)
    }

    /// [`Simulation::run`] with a cancel flag (the CLI sets it from SIGINT /
    /// SIGTERM): `cancel` is polled after each log sample has been sent,
    /// and once it is set the run stops there with [`RunEnd::Cancelled`]
    /// and the work so far. The flag only decides where to stop; the
    /// integration up to that sample is the one [`Simulation::run`] does.
    pub fn run_cancellable(
        &mut self,
        sink: &mut dyn Sink,
        progress: &mut dyn FnMut(f64, f64),
        cancel: &AtomicBool,
    ) -> Result<(Stats, RunEnd)> {
        let lp = self.scenario_loop(true)?;
        self.run_loop(sink, progress, lp, cancel)
    }

    /// [`Simulation::run`] with `control` (a [`ControlLoop`]; `None`: open
    /// loop) instead of the scenario's controller. A sampled controller is
    /// called once per sample `t = 0, h, 2h, ...` (the log interval must be
    /// a whole multiple of `h`), its command held in between; the integrator
    /// stops on every sample and goes on with its step size (only the
    /// derivative at the sample is evaluated anew).
    pub fn run_with(
        &mut self,
        sink: &mut dyn Sink,
        progress: &mut dyn FnMut(f64, f64),
        control: Option<ControlLoop>,
    ) -> Result<Stats> {
        let never = AtomicBool::new(false);
        self.run_loop(sink, progress, control, &never)
            .map(|(stats, _)| stats)
    }

    /// The run loop of [`Simulation::run_with`], polling `cancel` after
    /// each log sample ([`Simulation::run_cancellable`]).
    pub(crate) fn run_loop(
        &mut self,
        sink: &mut dyn Sink,
        progress: &mut dyn FnMut(f64, f64),
        control: Option<ControlLoop>,
        cancel: &AtomicBool,
    ) -> Result<(Stats, RunEnd)> {
        let y0 = self.y0.clone();
        let method = self.scenario.method;
        let (dur, dt) = (self.scenario.duration, self.scenario.log_interval);
        let sampled = control.as_ref().and_then(|c| c.interval);
        let (dt_out, ratio) = match sampled {
            None => (dt, 1u64),
            Some(h) => {
                let ratio = (dt / h).round();
                if ratio < 1.0 || (ratio * h - dt).abs() > 1e-9 * dt {
                    return Err(Error::invalid(
                        "controller",
                        format!("sample interval {h} s: the log interval ({dt} s) must be a whole multiple of it"),
                    ));
                }
                (h, ratio as u64)
            }
        };
        let me: &Simulation = self;
        let lp = control.as_ref();
        let mut sys = Rhs::new(me);
        sys.control = lp;
        let mut k = 0u64;
        let mut stopped = None;
        // the samples' and the sampled controller's buffers (the kernel's
        // workspace keeps its once-per-run elimination)
        let mut w = me.work();
        let mut out = |t: f64, y: &mut [f64]| -> Result<Flow> {
            let mut flow = Flow::Continue;
            if let Some(l) = lp.filter(|l| l.interval.is_some()) {
                me.sample_controller(l, t, y, &mut w)?;
                me.apply_rate_commands(l, t, y, k == 0)?;
                flow = Flow::InputChanged;
            }
            if k.is_multiple_of(ratio) || t >= dur {
                let s = me.sample_with(t, y, lp, &mut w)?;
                sink.sample(&s)?;
                progress(t, dur);
                if cancel.load(Ordering::Relaxed) {
                    stopped = Some(t);
                    return Ok(Flow::Stop);
                }
            }
            k += 1;
            Ok(flow)
        };
        let stats = integrate_with(&mut sys, method, &y0, 0.0, dur, dt_out, &mut out)?;
        Ok(match stopped {
            Some(t) => (stats, RunEnd::Cancelled { t }),
            None => (stats, RunEnd::Completed),
        })
    }
}

/// How [`Simulation::run_cancellable`] ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunEnd {
    /// At the scenario's end time.
    Completed,
    /// On the cancel flag, after the sample at `t` (s).
    Cancelled {
        /// Time of the last sample sent, s.
        t: f64,
    },
}

/// An input channel by name: its generalised-force direction, kind and
/// the channel's full name (with its axis).
fn resolve_input(
    sc: &Spacecraft,
    model: &crate::assembly::SystemModel,
    name: &str,
) -> Result<(Channel, InputKind, String)> {
    let spec = InputSpec::parse(name)?;
    if spec.axes.len() > 1 {
        return Err(Error::invalid(
            format!("input `{name}`"),
            "name one channel with its axis, e.g. torque_z",
        ));
    }
    let ch = crate::linear::input_channels(sc, model, std::slice::from_ref(&spec))?;
    let c = ch
        .into_iter()
        .next()
        .ok_or_else(|| Error::invalid(format!("input `{name}`"), "no channel"))?;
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
    Ok((channel, c.kind.clone(), c.name))
}

/// The right-hand side as an ODE system (for benches and custom drivers),
/// with its work buffers: an evaluation allocates nothing (unless an input
/// acts at a node).
pub struct Rhs<'a> {
    /// The simulation.
    pub sim: &'a Simulation,
    work: RhsWork,
    arch: pulp::Arch,
    implicit: Option<Implicit>,
    expo: Option<ExpoPart>,
    /// The control loop its forces include (set by [`Simulation::run_with`]).
    control: Option<&'a ControlLoop>,
}

impl<'a> Rhs<'a> {
    /// The right-hand side of `sim`.
    pub fn new(sim: &'a Simulation) -> Rhs<'a> {
        Rhs {
            sim,
            work: sim.work(),
            arch: pulp::Arch::new(),
            implicit: None,
            expo: None,
            control: None,
        }
    }
}

/// The linear stiff part of the equations for the linearly implicit
/// integrator: with `M(theta)` at recent hinge angles, `K`, `D` diagonal,
/// `J = [[0, E], [-M^-1 K, -M^-1 D]]` on the hinge / modal coordinates and
/// their rates (`E` picks the rates of the position rows), zero elsewhere
/// (attitude, position, the driven hinges, whose motion is prescribed).
/// `(I - g J) x = r` is then `x_v = (M + g D + g^2 K)^-1 (M r_v - g K r_p)`,
/// `x_p = r_p + g x_v` on the free coordinates, `x = r` on the rest.
struct Implicit {
    /// The hinge angles `M` was formed at and the driven hinges.
    frozen: FrozenMass,
    /// `M + g D + g^2 K` (`n x n`, column-major), its Cholesky factor and
    /// inverse `Sinv` when `factored`.
    S: Vec<f64>,
    chol: dynamics::la::Cholesky,
    /// `M(theta)` with the rows and columns of driven hinges replaced by the
    /// identity, and `S^-1`: columns padded to `ld` rows (a multiple of 8,
    /// zeros below `n`) for [`dynamics::la::matvec8`].
    Mp: Vec<f64>,
    Sinv: Vec<f64>,
    ld: usize,
    /// `x_v` (`ld` long).
    xv: Vec<f64>,
    factored: bool,
    g: f64,
    b: Vec<f64>,
}

/// `M(theta)` at recent hinge angles, with the rows and columns of the
/// driven hinges (whose motion is prescribed) replaced by the identity: the
/// mass matrix of the linear parts of rosw ([`Implicit`]) and expo
/// ([`ExpoPart`]), formed anew when a hinge has turned by more than their
/// tolerance.
struct FrozenMass {
    /// Hinge angles `M` was formed at, rad (one per appendage; empty: none yet).
    theta: Vec<f64>,
    /// The hinge angles at the last call, rad.
    angles: Vec<f64>,
    /// Whether each DOF is a driven hinge.
    driven: Vec<bool>,
}

impl FrozenMass {
    fn new(sim: &Simulation) -> FrozenMass {
        let mut driven = vec![false; sim.dynamics.n()];
        for (_, j, _) in &sim.driven {
            driven[*j] = true;
        }
        FrozenMass {
            theta: Vec::new(),
            angles: vec![0.0; sim.names.len()],
            driven,
        }
    }

    /// `M` at the hinge angles of `(t, y)` when one of them has turned by
    /// more than `tol` (rad) since `M` was last formed (or it never was),
    /// else `None`.
    fn refresh(
        &mut self,
        sim: &Simulation,
        t: f64,
        y: &[f64],
        control: Option<&ControlLoop>,
        tol: f64,
    ) -> Option<nalgebra::DMatrix<f64>> {
        sim.hinge_angles(t, y, control, &mut self.angles);
        let stale = self.theta.len() != self.angles.len()
            || self
                .theta
                .iter()
                .zip(&self.angles)
                .any(|(a, b)| (a - b).abs() > tol);
        if !stale {
            return None;
        }
        let mut M = sim.dynamics.mass_matrix(&self.angles);
        for (j, d) in self.driven.iter().enumerate() {
            if *d {
                M.row_mut(j).fill(0.0);
                M.column_mut(j).fill(0.0);
                M[(j, j)] = 1.0;
            }
        }
        self.theta.clone_from(&self.angles);
        Some(M)
    }
}

/// `M(theta)` is formed anew when a hinge has turned by more than this, rad
/// (the Jacobian only has to be close for stability; the order does not
/// depend on it).
const JACOBIAN_ANGLE_TOLERANCE: f64 = 0.01;

impl Rhs<'_> {
    fn implicit_prepare(&mut self, t: f64, y: &[f64], g: f64) -> Result<()> {
        let sim = self.sim;
        let dy = &sim.dynamics;
        let n = dy.n();
        let im = self.implicit.get_or_insert_with(|| Implicit {
            frozen: FrozenMass::new(sim),
            S: vec![0.0; n * n],
            chol: Default::default(),
            Mp: vec![0.0; n.div_ceil(8) * 8 * n],
            Sinv: vec![0.0; n.div_ceil(8) * 8 * n],
            ld: n.div_ceil(8) * 8,
            xv: vec![0.0; n.div_ceil(8) * 8],
            factored: false,
            g: 0.0,
            b: vec![0.0; n.div_ceil(8) * 8],
        });
        let M = im
            .frozen
            .refresh(sim, t, y, self.control, JACOBIAN_ANGLE_TOLERANCE);
        if let Some(M) = M {
            for (c, col) in im.Mp.chunks_exact_mut(im.ld).zip(M.column_iter()) {
                c[..n].copy_from_slice(col.as_slice());
            }
        }
        for (s, m) in im.S.chunks_exact_mut(n).zip(im.Mp.chunks_exact(im.ld)) {
            s.copy_from_slice(&m[..n]);
        }
        for j in 6..n {
            if !im.frozen.driven[j] {
                im.S[j * n + j] += g * dy.c_diag[j] + g * g * dy.k_diag[j];
            }
        }
        im.factored = self.arch.dispatch(ImplicitFactor { im, n });
        if !im.factored {
            return Err(Error::numerical(
                "time integration (rosw)",
                format!("M + g D + g^2 K is not positive definite at t = {t:.6} s (g = {g:.3e} s)"),
            ));
        }
        im.g = g;
        Ok(())
    }

    fn implicit_solve(&mut self, r: &mut [f64]) -> Result<()> {
        let dy = &self.sim.dynamics;
        let Some(im) = self.implicit.as_mut() else {
            return Ok(());
        };
        if !im.factored {
            return Ok(());
        }
        // compiled for the CPU's SIMD level like the right-hand side
        self.arch.dispatch(ImplicitSolve {
            im,
            k: dy.k_diag.as_slice(),
            r,
        });
        Ok(())
    }
}

/// The frozen linear modal part for the exponential integrator `expo`:
/// with `M0 = M(theta0)` at recent hinge angles (driven hinges' rows and
/// columns replaced by the identity, as in [`Implicit`]), `K`, `D` the
/// diagonal stiffness and damping (zero on the rigid DOFs and the driven
/// hinges), the undamped modes `K phi = w^2 M0 phi`, `M0`-orthonormal
/// (`Phi^T M0 Phi = I`), by a Cholesky factor of `M0` and the symmetric
/// eigenproblem of `L^-1 K L^-T`. The exponential coordinates are
/// `z = [X_N, q_NB, s, sdot]` with `x = Phi s`, `nu = Phi sdot`, `x` the
/// DOF positions from their springs' neutral positions (the rigid DOFs
/// have none in the state: a fictitious 0, which no other coordinate sees
/// since `K`'s rigid columns are zero). Each mode is a block
/// `s'' = -w^2 s - d s'` with `d` the diagonal of `Phi^T D Phi`; the
/// remainder `f - A z` (the off-diagonal damping, `M(theta) - M0`, the
/// gyroscopic terms, the inputs) is left to the method's explicit part.
struct ExpoPart {
    /// `M0`'s hinge angles and the driven hinges.
    frozen: FrozenMass,
    /// `T = Phi^-1 = Phi^T M0` and `Phi`, column-major, columns padded to
    /// `ld` rows for [`dynamics::la::matvec8`].
    T: Vec<f64>,
    P: Vec<f64>,
    blocks: Vec<ModalBlock>,
    xin: Vec<f64>,
    xout: Vec<f64>,
}

/// `M0` and the modal basis of `expo` are formed anew when a hinge has
/// turned by more than this, rad. Any `M0` is exact (the remainder takes
/// `f - A z` as it is), but the remainder's stiffness grows with
/// `M(theta) - M0` (about `|dM / M| w^2` on a mode of `w`), which the
/// explicit part has to follow.
const EXPO_ANGLE_TOLERANCE: f64 = 0.01;

impl Rhs<'_> {
    fn expo_prepare(&mut self, t: f64, y: &[f64]) -> Result<bool> {
        let sim = self.sim;
        let dy = &sim.dynamics;
        let n = dy.n();
        let ld = n.div_ceil(8) * 8;
        let ep = self.expo.get_or_insert_with(|| ExpoPart {
            frozen: FrozenMass::new(sim),
            T: vec![0.0; ld * n],
            P: vec![0.0; ld * n],
            blocks: Vec::new(),
            xin: vec![0.0; n],
            xout: vec![0.0; ld],
        });
        let Some(M) = ep
            .frozen
            .refresh(sim, t, y, self.control, EXPO_ANGLE_TOLERANCE)
        else {
            return Ok(false);
        };
        let mut k = vec![0.0; n];
        let mut c = vec![0.0; n];
        for j in 6..n {
            if !ep.frozen.driven[j] {
                k[j] = dy.k_diag[j];
                c[j] = dy.c_diag[j];
            }
        }
        // (linalg::generalized_eigen solves the same problem, about 2.7 ms
        // per 39 x 39 solve against 0.1 ms here: too slow for a refresh)
        let bad = || {
            Error::numerical(
                "time integration (expo)",
                format!("the mass matrix is not positive definite at t = {t:.6} s"),
            )
        };
        let L = nalgebra::linalg::Cholesky::new(M).ok_or_else(bad)?.l();
        let Linv = L
            .solve_lower_triangular(&nalgebra::DMatrix::identity(n, n))
            .ok_or_else(bad)?;
        // L^-1 K L^-T
        let mut Kt = nalgebra::DMatrix::zeros(n, n);
        for a in 0..n {
            for b in 0..=a {
                let mut s = 0.0;
                for j in 6..n {
                    s += Linv[(a, j)] * k[j] * Linv[(b, j)];
                }
                Kt[(a, b)] = s;
                Kt[(b, a)] = s;
            }
        }
        let eig = nalgebra::linalg::SymmetricEigen::new(Kt);
        let Phi = &(Linv.transpose() * &eig.eigenvectors);
        let T = eig.eigenvectors.transpose() * L.transpose();
        let wmax2 = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
        ep.blocks.clear();
        for (m, &w2) in eig.eigenvalues.iter().enumerate() {
            // rigid and free motions: numerically zero eigenvalues
            let w = if w2 > 1e-12 * wmax2 { w2.sqrt() } else { 0.0 };
            let d: f64 = (6..n).map(|j| c[j] * Phi[(j, m)] * Phi[(j, m)]).sum();
            ep.blocks.push(ModalBlock {
                p: 7 + m,
                v: 7 + n + m,
                omega: w,
                damping: d,
            });
        }
        for (dst, src) in [(&mut ep.T, &T), (&mut ep.P, Phi)] {
            for (col, s) in dst.chunks_exact_mut(ld).zip(src.column_iter()) {
                col[..n].copy_from_slice(s.as_slice());
            }
        }
        Ok(true)
    }

    fn expo_to(&mut self, y: &[f64], z: &mut [f64], state: bool) {
        let sim = self.sim;
        let n = sim.dynamics.n();
        let Some(ep) = self.expo.as_mut() else {
            z.copy_from_slice(y);
            return;
        };
        z[..7].copy_from_slice(&y[..7]);
        ep.xin[..6].fill(0.0);
        for j in 6..n {
            ep.xin[j] = y[j + 1] - if state { sim.pos0[j] } else { 0.0 };
        }
        self.arch.dispatch(MatVec {
            a: &ep.T,
            x: &ep.xin,
            y: &mut ep.xout,
        });
        z[7..7 + n].copy_from_slice(&ep.xout[..n]);
        self.arch.dispatch(MatVec {
            a: &ep.T,
            x: &y[n + 1..2 * n + 1],
            y: &mut ep.xout,
        });
        z[7 + n..7 + 2 * n].copy_from_slice(&ep.xout[..n]);
    }

    fn expo_from(&mut self, z: &[f64], y: &mut [f64], state: bool) {
        let sim = self.sim;
        let n = sim.dynamics.n();
        let Some(ep) = self.expo.as_mut() else {
            y.copy_from_slice(z);
            return;
        };
        y[..7].copy_from_slice(&z[..7]);
        self.arch.dispatch(MatVec {
            a: &ep.P,
            x: &z[7..7 + n],
            y: &mut ep.xout,
        });
        for j in 6..n {
            y[j + 1] = ep.xout[j] + if state { sim.pos0[j] } else { 0.0 };
        }
        self.arch.dispatch(MatVec {
            a: &ep.P,
            x: &z[7 + n..7 + 2 * n],
            y: &mut ep.xout,
        });
        y[n + 1..2 * n + 1].copy_from_slice(&ep.xout[..n]);
    }
}

/// `y = A x` by [`dynamics::la::matvec8`], compiled by pulp for each SIMD level.
struct MatVec<'a> {
    a: &'a [f64],
    x: &'a [f64],
    y: &'a mut [f64],
}

impl pulp::WithSimd for MatVec<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        dynamics::la::matvec8(self.a, self.x, self.y);
    }
}

/// The Cholesky factor and inverse of [`Implicit`]'s `S`, compiled by pulp
/// for each SIMD level; `false` when `S` is not positive definite.
struct ImplicitFactor<'a> {
    im: &'a mut Implicit,
    n: usize,
}

impl pulp::WithSimd for ImplicitFactor<'_> {
    type Output = bool;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> bool {
        let ImplicitFactor { im, n } = self;
        use dynamics::la::SpdFactor;
        if !im.chol.factor(&im.S, n) {
            return false;
        }
        // the solves (four per step) are then products with the inverse;
        // S is free again and holds L^-1 meanwhile
        im.chol.inverse(&mut im.Sinv, im.ld, &mut im.S);
        true
    }
}

/// One solve of [`Implicit`], compiled by pulp for each SIMD level.
struct ImplicitSolve<'a> {
    im: &'a mut Implicit,
    k: &'a [f64],
    r: &'a mut [f64],
}

impl pulp::WithSimd for ImplicitSolve<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let ImplicitSolve { im, k, r } = self;
        let n = k.len();
        let g = im.g;
        // b = M r_v - g K r_p
        dynamics::la::matvec8(&im.Mp, &r[n + 1..2 * n + 1], &mut im.b);
        for j in 6..n {
            if !im.frozen.driven[j] {
                im.b[j] -= g * k[j] * r[j + 1];
            }
        }
        // x_v = S^-1 b
        dynamics::la::matvec8(&im.Sinv, &im.b[..n], &mut im.xv);
        r[n + 1..2 * n + 1].copy_from_slice(&im.xv[..n]);
        for j in 6..n {
            if !im.frozen.driven[j] {
                r[j + 1] += g * r[n + 1 + j];
            }
        }
    }
}

/// One right-hand-side evaluation, compiled by pulp for each SIMD level.
struct RhsCall<'a, 'b> {
    sim: &'a Simulation,
    control: Option<&'a ControlLoop>,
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
            control,
            work: w,
            t,
            y,
            out,
        } = self;
        let dy = &sim.dynamics;
        let n = dy.n();
        sim.forces(t, y, w, control)?;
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
            control: self.control,
            work: &mut self.work,
            t,
            y,
            out,
        })
    }

    fn prepare_implicit(&mut self, t: f64, y: &[f64], g: f64) -> Result<()> {
        self.implicit_prepare(t, y, g)
    }

    fn solve_implicit(&mut self, r: &mut [f64]) -> Result<()> {
        self.implicit_solve(r)
    }

    fn breakpoints(&self) -> &[f64] {
        &self.sim.breakpoints
    }

    fn prepare_exponential(&mut self, t: f64, y: &[f64]) -> Result<bool> {
        self.expo_prepare(t, y)
    }

    fn exponential_dim(&self, n: usize) -> usize {
        n + 6
    }

    fn exponential_blocks(&self) -> &[ModalBlock] {
        self.expo.as_ref().map_or(&[], |e| &e.blocks)
    }

    fn to_exponential(&mut self, y: &[f64], z: &mut [f64], state: bool) {
        self.expo_to(y, z, state);
    }

    fn back_from_exponential(&mut self, z: &[f64], y: &mut [f64], state: bool) {
        self.expo_from(z, y, state);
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
