//! The scenario file of `dasfa simulate` (`docs/simulation.md` lists every key).
#![allow(non_snake_case)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::Deserialize;

use super::control::{PdController, Slew};
use super::dynamics::Equations;
use super::integrate::Integrator;
use super::profile::{HingeProfile, Profile};
use crate::error::{Error, Result};
use crate::frame::euler_intrinsic;
use crate::model::{spec_from, TomlSpans};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Doc {
    #[serde(default)]
    name: Option<String>,
    duration: f64,
    #[serde(default)]
    equations: Option<String>,
    #[serde(default)]
    log_interval: Option<f64>,
    #[serde(default)]
    scene_interval: Option<f64>,
    #[serde(default)]
    integrator: Option<IntegratorSec>,
    #[serde(default)]
    initial: Option<InitialSec>,
    #[serde(default)]
    input: Vec<InputSec>,
    #[serde(default)]
    hinge: Vec<HingeSec>,
    #[serde(default)]
    controller: Option<ControllerSec>,
    #[serde(default)]
    outputs: Vec<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct IntegratorSec {
    #[serde(default)]
    method: Option<String>,
    #[serde(default)]
    step: Option<f64>,
    #[serde(default)]
    rtol: Option<f64>,
    #[serde(default)]
    atol: Option<f64>,
    #[serde(default)]
    max_step: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct InitialSec {
    #[serde(default)]
    quaternion: Option<[f64; 4]>,
    #[serde(default)]
    euler_deg: Option<[f64; 3]>,
    #[serde(default)]
    sequence: Option<String>,
    #[serde(default)]
    rate_deg_s: Option<[f64; 3]>,
    #[serde(default)]
    velocity: Option<[f64; 3]>,
    #[serde(default)]
    position: Option<[f64; 3]>,
    #[serde(default)]
    hinge_angles_deg: BTreeMap<String, f64>,
    #[serde(default)]
    hinge_rates_deg_s: BTreeMap<String, f64>,
    #[serde(default)]
    modes: BTreeMap<String, Vec<f64>>,
    #[serde(default)]
    mode_rates: BTreeMap<String, Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct InputSec {
    channel: String,
    profile: String,
    #[serde(default)]
    value: Option<f64>,
    #[serde(default)]
    amplitude: Option<f64>,
    #[serde(default)]
    start: Option<f64>,
    #[serde(default)]
    duration: Option<f64>,
    #[serde(default)]
    frequency_hz: Option<f64>,
    #[serde(default)]
    phase_deg: Option<f64>,
    #[serde(default)]
    offset: Option<f64>,
    #[serde(default)]
    times: Option<Vec<f64>>,
    #[serde(default)]
    values: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct HingeSec {
    name: String,
    profile: String,
    #[serde(default)]
    rate_deg_s: Option<f64>,
    #[serde(default)]
    times: Option<Vec<f64>>,
    #[serde(default)]
    angles_deg: Option<Vec<f64>>,
    #[serde(default)]
    angle_deg: Option<f64>,
    #[serde(default)]
    start: Option<f64>,
    #[serde(default)]
    duration: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ControllerSec {
    #[serde(default)]
    kind: Option<String>,
    kp: toml::Value,
    kd: toml::Value,
    #[serde(default)]
    torque_limit: Option<f64>,
    #[serde(default)]
    sample_interval: Option<f64>,
    #[serde(default)]
    target_quaternion: Option<[f64; 4]>,
    #[serde(default)]
    slew: Option<SlewSec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SlewSec {
    axis: [f64; 3],
    angle_deg: f64,
    #[serde(default)]
    start: f64,
    duration: f64,
}

/// An input profile on a named linear-model input channel.
#[derive(Debug, Clone)]
pub struct InputProfile {
    /// Channel name (`torque_z`, `hinge_torque:array_py`, `force_x@array_py:1012`).
    pub channel: String,
    /// Its profile.
    pub profile: Profile,
}

/// Initial state.
#[derive(Debug, Clone)]
pub struct Initial {
    /// Attitude `q_NB`.
    pub attitude: UnitQuaternion<f64>,
    /// Body rate `omega`, rad/s, B.
    pub rate: Vector3<f64>,
    /// Velocity of `O`, m/s, B.
    pub velocity: Vector3<f64>,
    /// Position of `O`, m, N.
    pub position: Vector3<f64>,
    /// Hinge angles, rad, by appendage name (the model's when absent).
    pub hinge_angles: BTreeMap<String, f64>,
    /// Hinge rates, rad/s, by appendage name.
    pub hinge_rates: BTreeMap<String, f64>,
    /// Modal coordinates by component name (leading modes; the rest zero).
    pub modes: BTreeMap<String, Vec<f64>>,
    /// Modal rates by component name.
    pub mode_rates: BTreeMap<String, Vec<f64>>,
}

impl Default for Initial {
    fn default() -> Self {
        Initial {
            attitude: UnitQuaternion::identity(),
            rate: Vector3::zeros(),
            velocity: Vector3::zeros(),
            position: Vector3::zeros(),
            hinge_angles: BTreeMap::new(),
            hinge_rates: BTreeMap::new(),
            modes: BTreeMap::new(),
            mode_rates: BTreeMap::new(),
        }
    }
}

/// A parsed scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The file (empty when built in code).
    pub path: PathBuf,
    /// Name for the log.
    pub name: String,
    /// Duration, s.
    pub duration: f64,
    /// Equations.
    pub equations: Equations,
    /// Integrator.
    pub method: Integrator,
    /// Log interval, s.
    pub log_interval: f64,
    /// Interval of the log's Foxglove 3D scene (`/tf`, `/scene`), s: `None`
    /// at every log sample (the default), `Some(0.0)` no scene topics,
    /// `Some(h)` the first sample and then every `h` s (at most one per log
    /// sample). Drawing only: no effect on the run or its input hash.
    pub scene_interval: Option<f64>,
    /// Initial state.
    pub initial: Initial,
    /// Input profiles.
    pub inputs: Vec<InputProfile>,
    /// Driven-hinge profiles by appendage name (a driven hinge without one
    /// turns at its model rate).
    pub hinges: BTreeMap<String, HingeProfile>,
    /// The PD controller, if any.
    pub controller: Option<PdController>,
    /// Its sample interval, s (`[controller] sample_interval`: sampled with a
    /// zero-order hold; `None`: continuous).
    pub control_interval: Option<f64>,
    /// Node outputs logged on `/nodes` (`vel@array_py:1012`, `rate@module:21`, `disp@...`, `acc@...`).
    pub outputs: Vec<String>,
}

impl Scenario {
    /// A scenario with defaults: `duration` s, "full" equations, Dormand-Prince
    /// with `rtol = 1e-8`, `atol = 1e-10`, logging 100 times.
    pub fn new(duration: f64) -> Scenario {
        Scenario {
            path: PathBuf::new(),
            name: "scenario".into(),
            duration,
            equations: Equations::Full,
            method: Integrator::Dopri5 {
                rtol: 1e-8,
                atol: 1e-10,
                initial_step: 0.0,
                max_step: 0.0,
            },
            log_interval: duration / 100.0,
            scene_interval: None,
            initial: Initial::default(),
            inputs: vec![],
            hinges: BTreeMap::new(),
            controller: None,
            control_interval: None,
            outputs: vec![],
        }
    }
}

/// The error for key path `key`.
fn err(key: &str, message: String) -> Error {
    Error::spec(key, message)
}

/// `x` when it is finite and > 0.
fn pos(x: f64, key: &str) -> Result<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(err(key, format!("is {x}, expected a finite number > 0")))
    }
}

/// A number (all three components) or three numbers.
fn vec3(a: &toml::Value, key: &str) -> Result<Vector3<f64>> {
    let num = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    match a {
        toml::Value::Array(x) if x.len() == 3 => {
            let mut out = Vector3::zeros();
            for (i, v) in x.iter().enumerate() {
                out[i] = num(v).ok_or_else(|| err(key, "expected three numbers".into()))?;
            }
            Ok(out)
        }
        v => num(v)
            .map(Vector3::repeat)
            .ok_or_else(|| err(key, "expected a number or three numbers".into())),
    }
}

impl std::str::FromStr for Equations {
    type Err = String;
    /// `"full"` or `"paper"` (the one parser of the scenario's `equations`
    /// and of `dasfa simulate --equations`).
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "full" => Ok(Equations::Full),
            "paper" => Ok(Equations::Paper),
            x => Err(format!("`{x}`: expected \"full\" or \"paper\"")),
        }
    }
}

/// Read a scenario file.
pub fn load_scenario(path: &Path) -> Result<Scenario> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_scenario(&text, path)
}

/// Parse scenario `text` (from `path`, for messages): errors name the
/// file, the line and the key.
pub fn parse_scenario(text: &str, path: &Path) -> Result<Scenario> {
    let (spans, table) = TomlSpans::parse(path, text)?;
    scenario_from_table(table, Some(path)).map_err(|e| spans.locate(e))
}

/// A scenario from its keys (a scenario file's table, or Python's keyword
/// arguments); `path` is the file it came from, if any (the default name is
/// its stem). Errors are [`Error::Spec`] naming the key path
/// (`input[0].channel`). The sections are read in file order: the top-level
/// keys, `[integrator]`, `[initial]`, `[[input]]`, `[[hinge]]`,
/// `[controller]`, `outputs`.
pub fn scenario_from_table(table: toml::Table, path: Option<&Path>) -> Result<Scenario> {
    let doc: Doc = spec_from(toml::Value::Table(table))?;
    let mut sc = top_level(&doc, path)?;
    if let Some(i) = doc.integrator {
        sc.method = integrator_of(&i)?;
    }
    sc.initial = initial_of(doc.initial.unwrap_or_default())?;
    for (k, inp) in doc.input.into_iter().enumerate() {
        sc.inputs.push(input_of(k, inp)?);
    }
    for (k, h) in doc.hinge.into_iter().enumerate() {
        let p = hinge_of(k, &h)?;
        if sc.hinges.insert(h.name.clone(), p).is_some() {
            return Err(err(
                &format!("hinge[{k}].name"),
                format!("hinge `{}` has two profiles", h.name),
            ));
        }
    }
    if let Some(c) = doc.controller {
        let (controller, interval) = controller_of(&c, sc.log_interval)?;
        sc.controller = Some(controller);
        sc.control_interval = interval;
    }
    check_outputs(&doc.outputs)?;
    sc.outputs = doc.outputs;
    Ok(sc)
}

/// The top-level keys: `duration`, `name` (default: the file's stem),
/// `equations`, `log_interval` (at most the duration), `scene_interval`.
fn top_level(doc: &Doc, path: Option<&Path>) -> Result<Scenario> {
    let duration = pos(doc.duration, "duration")?;
    let mut sc = Scenario::new(duration);
    sc.path = path.map(Path::to_path_buf).unwrap_or_default();
    sc.name = doc.name.clone().unwrap_or_else(|| {
        path.and_then(Path::file_stem)
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    });
    sc.equations = match doc.equations.as_deref() {
        None => Equations::Full,
        Some(x) => x.parse().map_err(|m| err("equations", m))?,
    };
    if let Some(l) = doc.log_interval {
        sc.log_interval = pos(l, "log_interval")?;
        if sc.log_interval > duration {
            return Err(err(
                "log_interval",
                format!("is {l} s, longer than the duration ({duration} s): expected at most the duration"),
            ));
        }
    }
    if let Some(h) = doc.scene_interval {
        if !(h.is_finite() && h >= 0.0) {
            return Err(err(
                "scene_interval",
                format!("is {h}, expected a finite number >= 0 (s; 0 writes no 3D scene)"),
            ));
        }
        sc.scene_interval = Some(h);
    }
    Ok(sc)
}

/// `[integrator]`: `dopri5` (the default), `rosw`, `expo` or `rk4` (which needs a
/// `step` and takes no tolerances).
fn integrator_of(i: &IntegratorSec) -> Result<Integrator> {
    // rtol, atol, initial and largest step (0: chosen by the integrator)
    let adaptive = || -> Result<(f64, f64, f64, f64)> {
        let step = |v: Option<f64>, key: &str| v.map_or(Ok(0.0), |s| pos(s, key));
        Ok((
            pos(i.rtol.unwrap_or(1e-8), "integrator.rtol")?,
            pos(i.atol.unwrap_or(1e-10), "integrator.atol")?,
            step(i.step, "integrator.step")?,
            step(i.max_step, "integrator.max_step")?,
        ))
    };
    Ok(match i.method.as_deref() {
        Some("rosw") => {
            let (rtol, atol, initial_step, max_step) = adaptive()?;
            Integrator::Rosw {
                rtol,
                atol,
                initial_step,
                max_step,
            }
        }
        Some("expo") => {
            let (rtol, atol, initial_step, max_step) = adaptive()?;
            Integrator::Expo {
                rtol,
                atol,
                initial_step,
                max_step,
            }
        }
        None | Some("dopri5") => {
            let (rtol, atol, initial_step, max_step) = adaptive()?;
            Integrator::Dopri5 {
                rtol,
                atol,
                initial_step,
                max_step,
            }
        }
        Some("rk4") => {
            let s = i
                .step
                .ok_or_else(|| err("integrator.step", "rk4 needs a step, s".into()))?;
            if i.rtol.is_some() || i.atol.is_some() {
                return Err(err(
                    "integrator",
                    "rtol / atol apply to dopri5, rosw and expo only".into(),
                ));
            }
            Integrator::Rk4 {
                step: pos(s, "integrator.step")?,
            }
        }
        Some(x) => {
            return Err(err(
                "integrator.method",
                format!("`{x}`: expected \"dopri5\", \"rosw\", \"expo\" or \"rk4\""),
            ))
        }
    })
}

/// `[initial]`: the attitude (a quaternion or Euler angles in a sequence),
/// rates, velocity and position, hinge angles and rates (degrees in the
/// file, radians here), modal coordinates and rates.
fn initial_of(ini: InitialSec) -> Result<Initial> {
    let mut init = Initial::default();
    match (ini.quaternion, ini.euler_deg) {
        (Some(_), Some(_)) => {
            return Err(err(
                "initial",
                "give quaternion or euler_deg, not both".into(),
            ))
        }
        (Some(q), None) => init.attitude = quat(q).map_err(|m| err("initial.quaternion", m))?,
        (None, Some(a)) => {
            let seq = ini.sequence.as_deref().unwrap_or("ZYX");
            let R = euler_intrinsic(
                seq,
                [a[0].to_radians(), a[1].to_radians(), a[2].to_radians()],
            )
            .map_err(|m| err("initial.sequence", m))?;
            init.attitude = UnitQuaternion::from_matrix(&R);
        }
        (None, None) => {}
    }
    let v3 = |a: Option<[f64; 3]>, key: &str| -> Result<Vector3<f64>> {
        let v = Vector3::from(a.unwrap_or([0.0; 3]));
        if v.iter().all(|x| x.is_finite()) {
            Ok(v)
        } else {
            Err(err(key, "expected finite numbers".into()))
        }
    };
    init.rate = v3(ini.rate_deg_s, "initial.rate_deg_s")?.map(f64::to_radians);
    init.velocity = v3(ini.velocity, "initial.velocity")?;
    init.position = v3(ini.position, "initial.position")?;
    init.hinge_angles = ini
        .hinge_angles_deg
        .into_iter()
        .map(|(k, v)| (k, v.to_radians()))
        .collect();
    init.hinge_rates = ini
        .hinge_rates_deg_s
        .into_iter()
        .map(|(k, v)| (k, v.to_radians()))
        .collect();
    init.modes = ini.modes;
    init.mode_rates = ini.mode_rates;
    Ok(init)
}

/// `[[input]]` number `k`: a profile (constant, step, pulse, sine, table)
/// on a linear-model input channel.
fn input_of(k: usize, inp: InputSec) -> Result<InputProfile> {
    let key = |s: &str| format!("input[{k}].{s}");
    let need = |v: Option<f64>, s: &str| {
        v.ok_or_else(|| err(&key(s), format!("profile `{}` needs `{s}`", inp.profile)))
    };
    let start = inp.start.unwrap_or(0.0);
    let profile = match inp.profile.as_str() {
        "constant" => Profile::Constant(need(inp.value, "value")?),
        "step" => Profile::Step {
            value: need(inp.value, "value")?,
            start,
        },
        "pulse" => Profile::Pulse {
            value: need(inp.value, "value")?,
            start,
            duration: pos(need(inp.duration, "duration")?, &key("duration"))?,
        },
        "sine" => Profile::Sine {
            amplitude: need(inp.amplitude, "amplitude")?,
            frequency_hz: pos(
                need(inp.frequency_hz, "frequency_hz")?,
                &key("frequency_hz"),
            )?,
            phase: inp.phase_deg.unwrap_or(0.0).to_radians(),
            offset: inp.offset.unwrap_or(0.0),
            start,
        },
        "table" => Profile::table(
            inp.times
                .clone()
                .ok_or_else(|| err(&key("times"), "profile `table` needs `times`".into()))?,
            inp.values
                .clone()
                .ok_or_else(|| err(&key("values"), "profile `table` needs `values`".into()))?,
            &key("times"),
        )
        .map_err(|m| err(&key("times"), m.to_string()))?,
        x => {
            return Err(err(
                &key("profile"),
                format!("`{x}`: expected constant, step, pulse, sine or table"),
            ))
        }
    };
    crate::linear::InputSpec::parse(&inp.channel)
        .map_err(|m| err(&key("channel"), m.to_string()))?;
    Ok(InputProfile {
        channel: inp.channel,
        profile,
    })
}

/// `[[hinge]]` number `k`: a driven hinge's profile (rate, slew or table;
/// degrees in the file, radians here).
fn hinge_of(k: usize, h: &HingeSec) -> Result<HingeProfile> {
    let key = |s: &str| format!("hinge[{k}].{s}");
    Ok(match h.profile.as_str() {
        "rate" => HingeProfile::Rate {
            theta0: f64::NAN, // filled from the initial angle
            rate: h
                .rate_deg_s
                .ok_or_else(|| err(&key("rate_deg_s"), "profile `rate` needs rate_deg_s".into()))?
                .to_radians(),
        },
        "table" => {
            let t = h
                .times
                .clone()
                .ok_or_else(|| err(&key("times"), "profile `table` needs times".into()))?;
            let a = h.angles_deg.as_ref().ok_or_else(|| {
                err(
                    &key("angles_deg"),
                    "profile `table` needs angles_deg".into(),
                )
            })?;
            match Profile::table(t, a.iter().map(|x| x.to_radians()).collect(), &key("times"))
                .map_err(|m| err(&key("times"), m.to_string()))?
            {
                Profile::Table { times, values } => HingeProfile::Table {
                    times,
                    angles: values,
                },
                _ => unreachable!("Profile::table returns a table"),
            }
        }
        "slew" => HingeProfile::Slew {
            theta0: f64::NAN,
            angle: h
                .angle_deg
                .ok_or_else(|| err(&key("angle_deg"), "profile `slew` needs angle_deg".into()))?
                .to_radians(),
            start: h.start.unwrap_or(0.0),
            duration: pos(
                h.duration
                    .ok_or_else(|| err(&key("duration"), "profile `slew` needs duration".into()))?,
                &key("duration"),
            )?,
        },
        x => {
            return Err(err(
                &key("profile"),
                format!("`{x}`: expected rate, slew or table"),
            ))
        }
    })
}

/// `[controller]`: the quaternion PD (gains, target, slew, torque limit)
/// and its sample interval, s, which must divide the log interval
/// `log_interval` (s) into a whole number.
fn controller_of(c: &ControllerSec, log_interval: f64) -> Result<(PdController, Option<f64>)> {
    if let Some(k) = c.kind.as_deref() {
        if k != "quaternion_pd" {
            return Err(err(
                "controller.kind",
                format!("`{k}`: expected \"quaternion_pd\""),
            ));
        }
    }
    let kp = vec3(&c.kp, "controller.kp")?;
    let kd = vec3(&c.kd, "controller.kd")?;
    let target = match c.target_quaternion {
        Some(q) => quat(q).map_err(|m| err("controller.target_quaternion", m))?,
        None => PdController::DEFAULT_TARGET,
    };
    let slew = match &c.slew {
        None => None,
        Some(s) => {
            let ax = Vector3::from(s.axis);
            if !(ax.norm() > 0.0 && ax.norm().is_finite()) {
                return Err(err(
                    "controller.slew.axis",
                    "expected a non-zero axis".into(),
                ));
            }
            Some(Slew {
                axis: ax.normalize(),
                angle: s.angle_deg.to_radians(),
                start: s.start,
                duration: if s.duration >= 0.0 {
                    s.duration
                } else {
                    return Err(err("controller.slew.duration", "must be >= 0".into()));
                },
            })
        }
    };
    if let Some(l) = c.torque_limit {
        pos(l, "controller.torque_limit")?;
    }
    let mut interval = None;
    if let Some(h) = c.sample_interval {
        pos(h, "controller.sample_interval")?;
        let ratio = (log_interval / h).round();
        if ratio < 1.0 || (ratio * h - log_interval).abs() > 1e-9 * log_interval {
            return Err(err(
                "controller.sample_interval",
                format!(
                    "is {h} s: expected a whole fraction of the log interval ({log_interval} s)"
                ),
            ));
        }
        interval = Some(h);
    }
    let controller = PdController {
        kp,
        kd,
        torque_limit: c.torque_limit,
        target,
        slew,
    };
    Ok((controller, interval))
}

/// `outputs`: node outputs only (`disp` / `vel` / `acc` / `rate@COMPONENT:GRID`);
/// the log holds the rest already.
fn check_outputs(outputs: &[String]) -> Result<()> {
    for (k, o) in outputs.iter().enumerate() {
        let spec = crate::linear::OutputSpec::parse(o)
            .map_err(|m| err(&format!("outputs[{k}]"), m.to_string()))?;
        use crate::linear::OutputKind as K;
        if !matches!(
            spec.kind,
            K::NodeDisp(_) | K::NodeVel(_) | K::NodeAcc(_) | K::NodeRate(_)
        ) {
            return Err(err(&format!("outputs[{k}]"), format!("`{o}`: the log already holds this; list node outputs (disp/vel/acc/rate@COMPONENT:GRID)")));
        }
    }
    Ok(())
}

fn quat(q: [f64; 4]) -> std::result::Result<UnitQuaternion<f64>, String> {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if !(n.is_finite() && (n - 1.0).abs() < 1e-6) {
        return Err(format!(
            "norm {n:.9}, expected a unit quaternion [w, x, y, z]"
        ));
    }
    Ok(UnitQuaternion::from_quaternion(Quaternion::new(
        q[0], q[1], q[2], q[3],
    )))
}
